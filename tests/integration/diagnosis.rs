//! The diagnosis finds planted errors. Edits of every kind are planted into stages that
//! agree, in several systems: here, in the test, never in the transcriptions (`xval::checks::diagnosis::plant::Planted`, a wrapping system,
//! writes the edit into the stage's recorded terms, as a wrong transcription would have it). The
//! search knows nothing of the plant; it must report the planted edit's inverse as a repair, first
//! or tied first, in the planted equation. `delete` and `multiply_function` have no inverse in the
//! vocabulary (nothing re-inserts a term or divides by sin): there the search must not claim a
//! repair and must give the partial edit and the residual's region instead.
//!
//! Energy stages are planted into too (one per system, in T, V or Q: the equation with the most
//! summands): their edited terms reach the rates through Lagrange's equations. And a closed
//! form (fin_p3's), whose L1 samples lie on its own curve: the direct search judges each
//! candidate by L1 itself.
//!
//! Each validation runs one run of the system, cut to a short horizon (a data file written to a
//! temporary folder): the search reads only L1's samples, and the repair's L2 runs on that run.

use std::path::Path;
use xval::checks::diagnosis::edit::{Edit, EditKind, EditOp};
use xval::checks::diagnosis::eq_name;
use xval::checks::diagnosis::plant::{Plant, Planted};
use xval::model::forms::TermsKind;
use xval::model::sym::{Fun, Leaf, Node};
use xval::model::terms::Recorded;
use xval::{DynSystem, Sources, Verdict};

/// The systems planted into, with the run used (its parameters must have no coincidences with
/// the plants: the parameters planted are checked to differ from 1 and from each other).
/// Systems whose L1 tolerance is the rounding floor (1e-6 relative), so a planted edit of any
/// summand that moves with the state is visible.
/// Each with the kinds of recording that must have been planted into (one energy stage of each
/// second-order system, and fin_p3's closed form, whose samples are its own: the direct search).
const CASES: [(&str, &str, &[TermsKind]); 4] = [
    ("lab1_spring_pendulum", "run_d", &[TermsKind::Energy]),
    ("hw_p1_cart_spring_pendulum", "", &[TermsKind::Energy]),
    ("hw_p3_cart_elastic_pendulum", "", &[TermsKind::Energy]),
    ("fin_p3_shopping_cart_reverse", "", &[TermsKind::Closed]),
];

fn sources(dir: &Path, sys: &dyn DynSystem, run: &str) -> (Sources, String) {
    let src = xval_systems::data_dir().join(format!("{}.toml", sys.id()));
    let mut doc: toml::Table = std::fs::read_to_string(&src).unwrap().parse().unwrap();
    let runs = doc["runs"].as_table().unwrap().clone();
    let name = if run.is_empty() { runs.keys().next().unwrap().clone() } else { run.to_string() };
    let mut r = runs[&name].as_table().unwrap().clone();
    // A short horizon: the search needs only L1's samples (drawn in [0, horizon)).
    let h = r["horizon"].as_float().unwrap();
    r.insert("horizon".into(), toml::Value::Float(h.min(1.0)));
    let mut one = toml::Table::new();
    one.insert(name.clone(), toml::Value::Table(r));
    doc.insert("runs".into(), toml::Value::Table(one));
    std::fs::write(dir.join(format!("{}.toml", sys.id())), toml::to_string(&doc).unwrap()).unwrap();
    let mjcf_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("mjcf");
    (Sources { mjcf_dir, data_dir: dir.to_path_buf() }, name)
}

/// The path (operand positions) from `from` to the first node satisfying `want`, depth first.
fn find(nodes: &[Node], from: u32, want: &dyn Fn(&Node) -> bool) -> Option<Vec<u8>> {
    if want(&nodes[from as usize]) {
        return Some(vec![]);
    }
    for (k, a) in nodes[from as usize].args().into_iter().enumerate() {
        if let Some(mut p) = find(nodes, a, want) {
            p.insert(0, k as u8);
            return Some(p);
        }
    }
    None
}

/// One plant: the edit, and what the search must answer (the inverse's kind, or none).
struct Case {
    edit: Edit,
    inverse: Option<&'static str>,
}

/// Plants of every kind in one recorded stage, where it has a site for them.
fn plants(rec: &Recorded, params: &[(String, f64)]) -> Vec<Case> {
    let nodes = &rec.tape.nodes;
    // The equation with the most summands, and its largest summand that depends on the state.
    let state_leaf = |n: &Node| matches!(n, Node::Leaf(Leaf::Q(_) | Leaf::Qd(_) | Leaf::X(_) | Leaf::X0(_)));
    let (eq, _) = rec.summands.iter().enumerate().max_by_key(|(_, s)| s.len()).unwrap();
    let &(s, sign) =
        rec.summands[eq].iter().filter(|(s, _)| find(nodes, *s, &state_leaf).is_some()).max_by_key(|(s, _)| rec.tape.size(*s)).unwrap();
    let at = |op| Edit { eq, summand: s, sign, op };
    // A parameter with a generic value (not 1, unlike every other): the plant is visible.
    let generic: Vec<&(String, f64)> =
        params.iter().filter(|(_, v)| *v != 1.0 && *v != 0.0 && params.iter().filter(|(_, w)| w == v).count() == 1).collect();
    let (pn, pv) = generic[0].clone();
    let mut out = vec![
        Case { edit: at(EditOp::Negate), inverse: Some("negate") },
        Case { edit: at(EditOp::Scale(2.0)), inverse: Some("scale") },
        Case { edit: at(EditOp::Param(true, pn.clone(), pv)), inverse: Some("divide_param") },
        Case { edit: at(EditOp::Param(false, pn, pv)), inverse: Some("multiply_param") },
    ];
    // Delete and multiply_function in a summand free of the unknowns (q'' or x'): deleting the
    // only term that carries one leaves nothing any edit can solve, so no partial exists.
    let unknown = |n: &Node| matches!(n, Node::Leaf(Leaf::Qdd(_) | Leaf::Dx(_)));
    // And only where another summand is non-zero at the recorded state: with none left (a
    // Cramer quotient whose other products carry a literal 0), no edit can reduce anything.
    let nonzero = |s: u32| rec.tape.values[s as usize] != 0.0;
    let free = rec.summands[eq]
        .iter()
        .filter(|(s, _)| nonzero(*s) && find(nodes, *s, &state_leaf).is_some() && find(nodes, *s, &unknown).is_none())
        .max_by_key(|(s, _)| rec.tape.size(*s))
        .copied()
        .unwrap_or((s, sign));
    let others = rec.summands[eq].iter().filter(|(o, _)| *o != free.0 && nonzero(*o)).count();
    let at_free = |op| Edit { eq, summand: free.0, sign: free.1, op };
    let fun_leaf = match rec.kind {
        TermsKind::State => Leaf::X(0),
        TermsKind::Closed => Leaf::X0(0),
        _ => Leaf::Q(0),
    };
    if others > 0 || rec.summands.len() > 1 {
        out.push(Case { edit: at_free(EditOp::Delete), inverse: None });
        out.push(Case { edit: at_free(EditOp::MulFun(Fun::Cos, fun_leaf)), inverse: None });
    }
    if let Some(path) = find(nodes, s, &state_leaf) {
        // The state form's x has 2n components; a first-order state's n.
        let nx = if rec.kind == TermsKind::State { 2 * rec.n } else { rec.n };
        let (from, to) = match &nodes[path_node(nodes, s, &path) as usize] {
            Node::Leaf(Leaf::Q(i)) => (Leaf::Q(*i), Leaf::Q((i + 1) % rec.n)),
            Node::Leaf(Leaf::Qd(i)) => (Leaf::Qd(*i), Leaf::Qd((i + 1) % rec.n)),
            Node::Leaf(Leaf::X(i)) => (Leaf::X(*i), Leaf::X((i + 1) % nx)),
            Node::Leaf(Leaf::X0(i)) => (Leaf::X0(*i), Leaf::X0((i + 1) % rec.n)),
            _ => unreachable!(),
        };
        // (A state of one component has no other leaf of its kind.)
        if from != to {
            out.push(Case { edit: at(EditOp::ReplaceLeaf(path.clone(), to)), inverse: Some("replace_leaf") });
        }
        out.push(Case { edit: at(EditOp::Power(path, 2)), inverse: Some("power") });
    }
    // sin <-> cos: in the largest summand that has one.
    let is_trig = |n: &Node| matches!(n, Node::Fun(Fun::Sin | Fun::Cos, _));
    let site = rec
        .summands
        .iter()
        .enumerate()
        .flat_map(|(e, sums)| sums.iter().map(move |(s, sign)| (e, *s, *sign)))
        .filter_map(|(e, s, sign)| find(nodes, s, &is_trig).map(|p| (e, s, sign, p)))
        .max_by_key(|(_, s, _, _)| rec.tape.size(*s));
    if let Some((e, s, sign, path)) = site {
        let to = match nodes[path_node(nodes, s, &path) as usize] {
            Node::Fun(Fun::Sin, _) => Fun::Cos,
            _ => Fun::Sin,
        };
        out.push(Case { edit: Edit { eq: e, summand: s, sign, op: EditOp::SwapFun(path, to) }, inverse: Some("swap_function") });
    }
    out
}

fn path_node(nodes: &[Node], mut i: u32, path: &[u8]) -> u32 {
    for k in path {
        i = nodes[i as usize].args()[*k as usize];
    }
    i
}

#[test]
fn planted_edits_of_every_kind_are_found_by_their_inverse() {
    let dir = tempfile::tempdir().unwrap();
    let mut kinds = std::collections::BTreeSet::new();
    let mut checked = 0;
    for (id, run, must) in CASES {
        let sys = xval_systems::all().into_iter().find(|s| s.id() == id).unwrap();
        let (src, run) = sources(dir.path(), sys, run);
        // The stages that agree unplanted, and are recorded.
        let clean = xval::validate_one(sys, &src);
        assert!(clean.errors.is_empty(), "{id}: {:?}", clean.errors);
        let cfg = xval::data::config::SystemConfig::load(&src.toml(id)).unwrap();
        let set = &cfg.runs[&run].params;
        let bound = sys.bind(set, &cfg.params[set]).unwrap();
        let layout = xval::model::layout::StateLayout::of(sys.layout());
        let deriv = layout.derivative_names();
        let names = layout.names();
        let y0 = xval::pipeline::prepare(sys, &cfg, &run).unwrap().y0;
        let params: Vec<(String, f64)> = xval::model::sym::Lifted::of(&cfg.params[set]).unwrap().params();
        // The first two agreeing recorded stages of the equation forms, and the first energy
        // and the first closed form.
        let mut stages = 0;
        let mut planted: Vec<TermsKind> = vec![];
        for st in bound.stages() {
            let agrees = clean.rows.iter().any(|r| r.stage == st.name && r.verdict == Verdict::Agrees);
            let Some(record) = st.terms.as_ref().filter(|_| agrees) else { continue };
            let rec = record(0.0, &y0, &[0.0; 8][..sys.inputs().len()]).unwrap();
            let special = matches!(rec.kind, TermsKind::Energy | TermsKind::Closed);
            if special && planted.contains(&rec.kind) || !special && stages == 2 {
                continue;
            }
            if special {
                planted.push(rec.kind);
            } else {
                stages += 1;
            }
            for case in plants(&rec, &params) {
                let what = format!("{id} {} planted {:?}", st.name, case.edit);
                let planted = Planted::new(sys, vec![Plant { system: id.into(), stage: st.name.into(), edit: case.edit.clone() }]);
                let out = xval::validate_one(&planted, &src);
                let row = out.rows.iter().find(|r| r.stage == st.name).unwrap();
                assert_eq!(row.verdict, Verdict::Disagrees, "{what}: the plant is not seen");
                let d = row.diagnosis.as_ref().unwrap_or_else(|| panic!("{what}: no diagnosis"));
                let component = &eq_name(&rec, case.edit.eq, &deriv, &names);
                match case.inverse {
                    Some(inv) => {
                        let pos = d.repairs.iter().position(|r| r.edit == inv && &r.component == component);
                        let pos = pos.unwrap_or_else(|| panic!("{what}: {inv} of {component} not among the repairs: {d:#?}"));
                        // First, or tied first: every repair before it is the same edited dynamics.
                        let it = &d.repairs[pos];
                        for r in &d.repairs[..pos] {
                            assert!(
                                (r.l1_after - it.l1_after).abs() <= 1e-6 * it.l1_after.max(1e-300) || r.edit == it.edit,
                                "{what}: {r:?} ranks before the inverse {it:?}"
                            );
                        }
                        assert!(it.l1_after < it.l1_before, "{what}");
                        kinds.insert(case.edit.op.kind().name());
                    }
                    None => {
                        assert!(d.repairs.is_empty() || d.repairs.iter().all(|r| r.removes > 0.999), "{what}: {d:#?}");
                        assert!(d.repairs.len() + usize::from(d.partial.is_some()) > 0, "{what}: neither a repair nor a partial: {d:#?}");
                        kinds.insert(case.edit.op.kind().name());
                    }
                }
                checked += 1;
            }
        }
        assert!(stages > 0, "{id}: no agreeing recorded stage to plant into");
        for k in must {
            assert!(planted.contains(k), "{id}: no agreeing {k:?} stage to plant into");
        }
    }
    for k in EditKind::ALL.map(EditKind::name) {
        assert!(kinds.contains(k), "no plant of kind {k} was checked ({checked} plants)");
    }
}

/// hw_p3 on one short run, unplanted and with `plant` in `stage` (the largest state-dependent
/// summand of its fullest equation, negated).
fn hw_p3_with(dir: &Path, plant_in: Option<&str>) -> xval::data::results::SystemOutcome {
    let id = "hw_p3_cart_elastic_pendulum";
    let sys = xval_systems::all().into_iter().find(|s| s.id() == id).unwrap();
    let (src, run) = sources(dir, sys, "");
    let Some(stage) = plant_in else { return xval::validate_one(sys, &src) };
    let cfg = xval::data::config::SystemConfig::load(&src.toml(id)).unwrap();
    let set = &cfg.runs[&run].params;
    let bound = sys.bind(set, &cfg.params[set]).unwrap();
    let y0 = xval::pipeline::prepare(sys, &cfg, &run).unwrap().y0;
    let params: Vec<(String, f64)> = xval::model::sym::Lifted::of(&cfg.params[set]).unwrap().params();
    let st = bound.stages().into_iter().find(|s| s.name == stage).unwrap();
    let rec = (st.terms.as_ref().unwrap())(0.0, &y0, &[0.0; 8][..sys.inputs().len()]).unwrap();
    let edit = plants(&rec, &params).into_iter().find(|c| c.edit.op == EditOp::Negate).unwrap().edit;
    let planted = Planted::new(sys, vec![Plant { system: id.into(), stage: stage.into(), edit }]);
    xval::validate_one(&planted, &src)
}

fn row<'a>(out: &'a xval::data::results::SystemOutcome, stage: &str) -> &'a xval::data::results::ResultRow {
    out.rows.iter().find(|r| r.stage == stage).unwrap_or_else(|| panic!("no row for {stage}"))
}

/// hw_p3's `newton.explicit` and `newton.state` are `newton.coupled` solved and rewritten: they
/// carry its departure (the same L1 figures), so neither is searched, and the chain names
/// `newton.coupled` first with its repair.
#[test]
fn a_stage_that_only_carries_its_parents_departure_is_not_searched() {
    use xval::data::results::{AttributionKind, Because};
    let dir = tempfile::tempdir().unwrap();
    let out = hw_p3_with(dir.path(), None);
    let coupled = row(&out, "newton.coupled");
    assert_eq!(coupled.verdict, Verdict::Disagrees);
    let a = coupled.attribution.as_ref().unwrap();
    assert_eq!((a.kind, a.because, a.parent.as_deref()), (AttributionKind::Introduces, Because::NoParent, None));
    assert!(!coupled.diagnosis.as_ref().expect("the stage that introduces is searched").repairs.is_empty());
    for (stage, parent) in [("newton.explicit", "newton.coupled"), ("newton.state", "newton.explicit")] {
        let r = row(&out, stage);
        assert_eq!(r.verdict, Verdict::Disagrees, "{stage}");
        let a = r.attribution.as_ref().unwrap_or_else(|| panic!("{stage}: no attribution"));
        assert_eq!(a.kind, AttributionKind::Carries, "{stage}: {a:?}");
        assert_eq!((a.parent.as_deref(), a.origin.as_deref()), (Some(parent), Some("newton.coupled")), "{stage}");
        let f = a.figures.as_ref().unwrap();
        assert!(f.within && f.max_abs <= f.tolerance && f.samples > 0, "{stage}: {f:?}");
        assert!(r.diagnosis.is_none() && r.diag_run.is_none() && r.diagnosis_seconds == 0.0, "{stage}: searched although it carries");
    }
    let stages: Vec<&str> = xval_systems::all().into_iter().find(|s| s.id() == coupled.system).unwrap().stage_names();
    let chain = xval::data::results::chain(&coupled.system, "", &stages, &out.rows);
    assert_eq!(chain.first_departing.as_ref().unwrap().stage, "newton.coupled");
    let link = chain.chain.iter().find(|l| l.stage == "newton.state").unwrap();
    assert!(link.diagnosis.is_none());
    let said = xval::report::text::chain_note(link).unwrap();
    assert!(said.starts_with("carries the departure of `newton.coupled` through `newton.explicit`"), "{said}");
}

/// An error planted downstream introduces a departure of its own and is searched: in
/// `lagrange.coupled` (its parent agrees), and in `newton.state`, whose parent disagrees too.
#[test]
fn a_planted_error_downstream_introduces_a_departure() {
    use xval::data::results::{AttributionKind, Because, Searched};
    let dir = tempfile::tempdir().unwrap();
    for (stage, because) in [("lagrange.coupled", Because::ParentHolds), ("newton.state", Because::DepartsFromParent)] {
        let out = hw_p3_with(dir.path(), Some(stage));
        let r = row(&out, stage);
        assert_eq!(r.verdict, Verdict::Disagrees, "{stage}: the plant is not seen");
        let a = r.attribution.as_ref().unwrap();
        assert_eq!((a.kind, a.because), (AttributionKind::Introduces, because), "{stage}: {a:?}");
        assert!(!a.figures.as_ref().unwrap().within, "{stage}: {a:?}");
        let d = r.diagnosis.as_ref().unwrap_or_else(|| panic!("{stage}: not searched"));
        assert_eq!(d.search, Searched::Searched, "{stage}");
        assert!(d.candidates > 0, "{stage}");
        // Where the parent departs too, the step from it is searched: undoing the plant (its
        // inverse, a negation) makes the stage its parent again.
        match because {
            Because::DepartsFromParent => {
                let step = d.step.as_ref().unwrap_or_else(|| panic!("{stage}: the step from its parent is not searched"));
                assert!(step.repairs.iter().any(|r| r.edit == "negate" && r.l1_after < 1e-6), "{stage}: {step:#?}");
                assert!(xval::report::text::sentence(d).contains("the step from its parent: "), "{stage}");
            }
            _ => assert!(d.step.is_none(), "{stage}: a step searched from a parent that holds"),
        }
        // Below it, `lagrange.explicit` now disagrees with a parent it no longer agrees with.
        if stage == "lagrange.coupled" {
            let below = row(&out, "lagrange.explicit").attribution.as_ref().unwrap();
            assert_eq!(below.parent.as_deref(), Some("lagrange.coupled"));
        }
    }
}
