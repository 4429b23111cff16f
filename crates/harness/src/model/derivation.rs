//! Which stage a stage is derived from: the parents the attribution compares each stage with
//! (`checks::attribution`), from the stage names' convention or a system's override.

use crate::data::results::StageKind;

/// Which stage a stage is derived from (its parent, against which the attribution compares it,
/// hand against hand: [`crate::checks::attribution`]). The default, [`Derivation::Branch`],
/// fits names that follow the convention ([`parents`]); a system overrides it where a stage is
/// derived from another (`Stage::derived_from`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Derivation {
    /// The stage before it in its branch; none for a branch's first stage.
    #[default]
    Branch,
    /// The named stage, which must come before it.
    From(&'static str),
    /// Derived from no other stage.
    Root,
}

/// The kinds' words a name's first segment may begin with to be a step of the system's main
/// line rather than a branch of its own (`state.matrix`, `state_slip`, `code.process`).
const KIND_WORDS: [&str; 7] = ["energy", "coupled", "explicit", "state", "code", "closed_form", "quantity"];

/// The branch a stage belongs to by its name: the suite's own stages (kind `project`) form one;
/// else the name's first `.`-segment names a branch (`newton.coupled`, `set1_lagrange.energy`)
/// unless it begins with a kind's word, which makes the stage a step of the main line (`""`).
pub fn branch(name: &str, kind: StageKind) -> &str {
    if kind == StageKind::Project {
        return "project";
    }
    let first = name.split('.').next().unwrap_or(name);
    let step = KIND_WORDS.iter().any(|w| first == *w || first.strip_prefix(w).is_some_and(|r| r.starts_with('_')));
    if step {
        ""
    } else {
        first
    }
}

/// Each stage's parent, by index into `stages` (name, kind, declaration), in derivation order:
/// the one before it in its branch by default. An override must name an earlier stage.
pub fn parents(stages: &[(&str, StageKind, Derivation)]) -> Result<Vec<Option<usize>>, String> {
    let mut out = Vec::with_capacity(stages.len());
    for (i, (name, kind, d)) in stages.iter().enumerate() {
        out.push(match d {
            Derivation::Root => None,
            Derivation::Branch => (0..i).rev().find(|j| branch(stages[*j].0, stages[*j].1) == branch(name, *kind)),
            Derivation::From(p) => match stages[..i].iter().position(|s| s.0 == *p) {
                Some(j) => Some(j),
                None => return Err(format!("stage `{name}` is derived from `{p}`, which is not a stage before it")),
            },
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_branch_is_a_name_prefix_unless_it_is_a_kind_word() {
        assert_eq!(branch("newton.coupled", StageKind::Coupled), "newton");
        assert_eq!(branch("set1_lagrange.energy", StageKind::Energy), "set1_lagrange");
        for step in ["coupled", "state.matrix", "state_slip", "code.process", "closed_form", "energy.2516"] {
            assert_eq!(branch(step, StageKind::Coupled), "", "{step}");
        }
        assert_eq!(branch("stateful.x", StageKind::State), "stateful", "a kind word only as a whole word");
        assert_eq!(branch("coupled", StageKind::Project), "project");
    }

    #[test]
    fn the_parent_is_the_stage_before_in_the_branch_unless_declared() {
        use Derivation::*;
        let st = [
            ("newton.coupled", StageKind::Coupled, Branch),
            ("newton.explicit", StageKind::Explicit, Branch),
            ("lagrange.energy", StageKind::Energy, Branch),
            ("newton.state", StageKind::State, Branch),
            ("lagrange.coupled", StageKind::Coupled, From("newton.coupled")),
            ("lagrange.explicit", StageKind::Explicit, Root),
            ("project", StageKind::Project, Branch),
        ];
        assert_eq!(parents(&st).unwrap(), vec![None, Some(0), None, Some(1), Some(0), None, None]);
        let later = [("a", StageKind::Coupled, From("b")), ("b", StageKind::Coupled, Branch)];
        assert!(parents(&later).unwrap_err().contains("`b`"), "an override must name an earlier stage");
    }
}
