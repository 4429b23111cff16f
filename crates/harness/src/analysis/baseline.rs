//! The regression gate: a committed record of every verdict and figure, and the comparison that
//! says what changed.
//!
//! A `disagrees` the baseline expects is not a failure: the baseline records what the notes get
//! wrong. What fails the gate is a change: a verdict, a first failing level or component, a
//! comparison that appears or disappears, or an agreeing comparison whose figure worsens by more
//! than a tenth of its tolerance (so a drift is caught before it flips the verdict, while
//! last-digit differences between machines are not). Every check's figures are recorded (each
//! check names its own, [`crate::checks::Check::figures`]), and so are the printed results and
//! the threshold sweeps, each as its own entry.

use crate::checks::{Figure, CHECKS};
use crate::data::results::{Against, BaselineRun, Level, PrintedResult, ResultRow, Status, Summary, SweepResult, Verdict};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

pub const BASELINE_SCHEMA: u32 = 1;
/// How much of its tolerance an agreeing figure may grow before the gate reports it.
pub const FIGURE_SLACK: f64 = 0.1;
/// How far a fitted order may fall (L3's tolerance's reason: within 0.5 of 4; the penalty
/// ladder's least order sits as far below its predicted order).
pub const ORDER_SLACK: f64 = 0.5;
/// The usages whose check passes only within its tolerance (largest error over tolerance at
/// most 1): L1's, L2's and L4's components and a quantity's values. L5's usage also counts
/// eigenvalues it does not judge, so it is not bounded by an agreeing verdict.
pub const WITHIN_TOLERANCE: [&str; 4] = ["l1_usage", "l2_usage", "l4_usage", "q_usage"];

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Entry {
    pub system: String,
    pub stage: String,
    pub run: String,
    pub verdict: Verdict,
    pub level: Option<Level>,
    pub component: Option<String>,
    /// Each check's figures by the name the check gives them (`l1_usage`: the largest error
    /// over tolerance among L1's components; `l3_order`: L3's fitted order; ...).
    #[serde(flatten)]
    pub figures: BTreeMap<String, Option<f64>>,
}

/// A printed result: its status and, for a number, |relative difference| over its tolerance.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PrintedEntry {
    pub system: String,
    pub quantity: String,
    pub run: String,
    pub status: Status,
    pub usage: Option<f64>,
}

/// A threshold sweep: whether hand and engine agree, and each side's located threshold with the
/// width of its bisection bracket (the resolution it is gated at).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SweepEntry {
    pub system: String,
    pub name: String,
    pub pass: bool,
    /// (side, value, bracket width).
    pub thresholds: Vec<(String, f64, f64)>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Baseline {
    pub schema_version: u32,
    pub entries: Vec<Entry>,
    #[serde(default)]
    pub printed: Vec<PrintedEntry>,
    #[serde(default)]
    pub sweeps: Vec<SweepEntry>,
}

/// A row's figures from every check, with their kinds.
fn figures(r: &ResultRow) -> Vec<(&'static str, Figure)> {
    let mut out = vec![];
    for c in CHECKS {
        c.figures(r, &mut out);
    }
    out
}

impl Entry {
    pub fn of(r: &ResultRow) -> Entry {
        Entry {
            system: r.system.clone(),
            stage: r.stage.clone(),
            run: r.run.clone(),
            verdict: r.verdict,
            level: r.level,
            component: r.component.clone(),
            figures: figures(r)
                .into_iter()
                .map(|(k, f)| match f {
                    Figure::Usage(v) | Figure::Order(v) => (k.to_string(), v),
                })
                .collect(),
        }
    }
    fn key(&self) -> (&str, &str, &str) {
        (&self.system, &self.stage, &self.run)
    }
}

impl PrintedEntry {
    pub fn of(r: &PrintedResult) -> PrintedEntry {
        let usage = r.rel_diff.zip(r.tolerance).map(|(d, t)| if t > 0.0 { (d.abs() / t).min(f64::MAX) } else { f64::MAX });
        PrintedEntry { system: r.system.clone(), quantity: r.quantity.clone(), run: r.run.clone(), status: r.status, usage }
    }
    fn key(&self) -> (&str, &str, &str) {
        (&self.system, &self.quantity, &self.run)
    }
}

impl SweepEntry {
    pub fn of(s: &SweepResult) -> SweepEntry {
        SweepEntry {
            system: s.system.clone(),
            name: s.name.clone(),
            pass: s.pass,
            thresholds: s.thresholds.iter().map(|t| (t.side.clone(), t.value, t.hi - t.lo)).collect(),
        }
    }
}

impl Baseline {
    pub fn of(s: &Summary) -> Baseline {
        Baseline {
            schema_version: BASELINE_SCHEMA,
            entries: s.results.iter().map(Entry::of).collect(),
            printed: s.printed.iter().map(PrintedEntry::of).collect(),
            sweeps: s.sweeps.iter().map(SweepEntry::of).collect(),
        }
    }

    /// Keeps the other systems' entries and replaces those of the systems just validated.
    /// The baseline rewritten from a run. The entries of each run the summary carried out are
    /// the run's (a stage that is gone leaves with them); the entries of systems and runs it did
    /// not carry out (not selected, an input error, a run that could not start) are kept as they
    /// were, and named in the second value, so an update never erases what it did not measure.
    /// A system whose every run was carried out is the run's whole, sweeps included.
    pub fn merged(old: Option<Baseline>, s: &Summary) -> (Baseline, Vec<String>) {
        let carried: std::collections::BTreeSet<(&str, &str)> = s.runs.iter().map(|r| (r.system.as_str(), r.run.as_str())).collect();
        let failed: std::collections::BTreeSet<&str> = s.errors.iter().map(|e| e.system.as_str()).collect();
        let whole = |system: &str| s.systems.iter().any(|x| x.system == system) && !failed.contains(system);
        let ours = |system: &str, run: &str| whole(system) || carried.contains(&(system, run));
        let mut b = Baseline::of(s);
        let mut kept = std::collections::BTreeSet::new();
        if let Some(old) = old {
            let mut entries: Vec<Entry> = old.entries.into_iter().filter(|e| !ours(&e.system, &e.run)).collect();
            let mut printed: Vec<PrintedEntry> = old.printed.into_iter().filter(|e| !ours(&e.system, &e.run)).collect();
            // A sweep belongs to its system: kept unless the system was carried out whole, or
            // the run measured it again.
            let measured = |e: &SweepEntry| b.sweeps.iter().any(|w| (&w.system, &w.name) == (&e.system, &e.name));
            let mut sweeps: Vec<SweepEntry> = old.sweeps.into_iter().filter(|e| !whole(&e.system) && !measured(e)).collect();
            kept.extend(entries.iter().map(|e| format!("{} {}", e.system, e.run)));
            kept.extend(printed.iter().map(|e| format!("{} {}", e.system, e.run)));
            kept.extend(sweeps.iter().map(|e| format!("{} sweep {}", e.system, e.name)));
            entries.append(&mut b.entries);
            printed.append(&mut b.printed);
            sweeps.append(&mut b.sweeps);
            b = Baseline { schema_version: BASELINE_SCHEMA, entries, printed, sweeps };
        }
        // Only what concerns the systems the run selected is worth saying.
        let selected = |k: &String| {
            s.systems.iter().any(|x| k.starts_with(&format!("{} ", x.system))) || failed.iter().any(|f| k.starts_with(&format!("{f} ")))
        };
        (b, kept.into_iter().filter(selected).collect())
    }

    /// Reads a baseline. Two entries for one comparison (system, stage, run) are refused unless
    /// identical: the gate would otherwise follow whichever comes first.
    pub fn from_json(text: &str) -> Result<Baseline, String> {
        let v: serde_json::Value = serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
        if !v.is_object() {
            let what = match v {
                serde_json::Value::Array(_) => "an array",
                serde_json::Value::String(_) => "a string",
                serde_json::Value::Number(_) => "a number",
                serde_json::Value::Bool(_) => "a boolean",
                _ => "null",
            };
            return Err(format!(
                "not a baseline: the top level is {what}, not an object with `schema_version` and `entries` (--update-baseline writes one)"
            ));
        }
        let b: Baseline = serde_json::from_value(v).map_err(|e| format!("not a baseline: {e}"))?;
        if b.schema_version != BASELINE_SCHEMA {
            return Err(format!("baseline schema {} (this build reads {BASELINE_SCHEMA})", b.schema_version));
        }
        fn conflict<'a, T: PartialEq, K: Ord + std::fmt::Debug>(
            items: &'a [T],
            key: impl Fn(&'a T) -> K,
            what: &str,
        ) -> Result<(), String> {
            let mut seen: BTreeMap<K, &T> = BTreeMap::new();
            for e in items {
                let k = key(e);
                match seen.get(&k) {
                    Some(first) if *first != e => {
                        return Err(format!(
                            "two different {what} entries for {k:?}: a baseline holds one per comparison (--update-baseline rewrites it)"
                        ));
                    }
                    _ => {
                        seen.insert(k, e);
                    }
                }
            }
            Ok(())
        }
        conflict(&b.entries, Entry::key, "comparison")?;
        conflict(&b.printed, PrintedEntry::key, "printed-result")?;
        conflict(&b.sweeps, |e: &SweepEntry| (e.system.as_str(), e.name.as_str()), "sweep")?;
        b.check_figures()?;
        Ok(b)
    }

    /// A figure the gate compares with must be one a run can produce: a usage is at least 0, and
    /// for an agreeing comparison the usages of the checks that decide by it ([`WITHIN_TOLERANCE`])
    /// are at most 1 (that is what agreeing means). A baseline with inflated figures would let
    /// any drift pass, so it is refused, naming the entry.
    fn check_figures(&self) -> Result<(), String> {
        for e in &self.entries {
            for (k, v) in &e.figures {
                let Some(v) = *v else { continue };
                let bad =
                    |why: &str| Err(format!("{} {} {}: {k} = {v:e}: {why} (--update-baseline rewrites it)", e.system, e.stage, e.run));
                if k.ends_with("_usage") && !(v >= 0.0) {
                    return bad("a usage is an error over its tolerance, never negative");
                }
                if e.verdict == Verdict::Agrees && WITHIN_TOLERANCE.contains(&k.as_str()) && v > 1.0 {
                    return bad("an agreeing comparison is within its tolerance there, so its usage is at most 1");
                }
            }
        }
        for e in &self.printed {
            if e.usage.is_some_and(|u| !(u >= 0.0)) {
                return Err(format!("{} printed \"{}\" ({}): usage {:?} is negative", e.system, e.quantity, e.run, e.usage));
            }
        }
        for e in &self.sweeps {
            if let Some((side, _, w)) = e.thresholds.iter().find(|(_, _, w)| !(*w >= 0.0)) {
                return Err(format!("{} sweep {}: {side} threshold's bracket width {w} is negative", e.system, e.name));
            }
        }
        Ok(())
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("baseline serialises") + "\n"
    }

    /// What differs between this baseline and a summary, for the systems the summary holds.
    pub fn changes(&self, s: &Summary) -> Vec<String> {
        self.changes_by(s).into_iter().map(|(_, m)| m).collect()
    }

    /// Marks every result and printed result with what this baseline expects of it and what
    /// changed (the reports show known disagreements apart from new ones), records the run in
    /// `s.baseline`, and returns every change, as [`Baseline::changes`] does.
    pub fn annotate(&self, s: &mut Summary, file: &str) -> Vec<String> {
        let by = self.changes_by(s);
        let of = |t: Target| by.iter().filter(|(w, _)| *w == t).map(|(_, m)| m.clone()).collect::<Vec<_>>();
        for (i, r) in s.results.iter_mut().enumerate() {
            let expected = self.entries.iter().find(|e| e.key() == (r.system.as_str(), r.stage.as_str(), r.run.as_str())).map(describe);
            r.baseline = Some(Against { expected, changes: of(Target::Result(i)) });
        }
        for (i, r) in s.printed.iter_mut().enumerate() {
            let key = (r.system.as_str(), r.quantity.as_str(), r.run.as_str());
            let expected = self.printed.iter().find(|e| e.key() == key).map(|e| status_word(e.status).to_string());
            r.baseline = Some(Against { expected, changes: of(Target::Printed(i)) });
        }
        let all: Vec<String> = by.into_iter().map(|(_, m)| m).collect();
        s.baseline = Some(BaselineRun { file: file.to_string(), changes: all.clone() });
        all
    }

    /// Every change, with the result it belongs to.
    fn changes_by(&self, s: &Summary) -> Vec<(Target, String)> {
        let validated: Vec<&str> = s.systems.iter().map(|x| x.system.as_str()).collect();
        let mine = |system: &str| validated.contains(&system);
        let mut out: Vec<(Target, String)> = vec![];
        for (i, r) in s.results.iter().enumerate() {
            let now = Entry::of(r);
            let name = format!("{} {} {}", now.system, now.stage, now.run);
            let Some(was) = self.entries.iter().find(|e| e.key() == now.key()) else {
                out.push((Target::Result(i), format!("{name}: not in the baseline (new comparison; --update-baseline records it)")));
                continue;
            };
            if (was.verdict, was.level, &was.component) != (now.verdict, now.level, &now.component) {
                out.push((Target::Result(i), format!("{name}: {} -> {}", describe(was), describe(&now))));
                continue;
            }
            // The figures of a result that holds (agrees or approximates) are gated.
            if !now.verdict.holds() {
                continue;
            }
            for (what, f) in figures(r) {
                let Some(recorded) = was.figures.get(what) else {
                    out.push((Target::Result(i), format!("{name}: figure {what} is not in the baseline (--update-baseline records it)")));
                    continue;
                };
                match (f, *recorded) {
                    // A usage the run measures is gated: the baseline must have it too.
                    (Figure::Usage(Some(b)), None) => {
                        out.push((Target::Result(i), format!("{name}: {what} is {b:.3} of its tolerance, but null in the baseline")));
                    }
                    (Figure::Usage(Some(b)), Some(a)) if b > a + FIGURE_SLACK => {
                        out.push((Target::Result(i), format!("{name}: {what} worsened from {a:.3} to {b:.3} of its tolerance")));
                    }
                    (Figure::Order(Some(b)), Some(a)) if b < a - ORDER_SLACK => {
                        out.push((Target::Result(i), format!("{name}: {what} fell from {a:.2} to {b:.2}")));
                    }
                    _ => {}
                }
            }
        }
        for e in self.entries.iter().filter(|e| mine(&e.system)) {
            if !s.results.iter().any(|r| (r.system.as_str(), r.stage.as_str(), r.run.as_str()) == e.key()) {
                out.push((Target::Other, format!("{} {} {}: in the baseline but no longer produced", e.system, e.stage, e.run)));
            }
        }
        for (i, r) in s.printed.iter().enumerate() {
            let now = PrintedEntry::of(r);
            let name = format!("{} printed \"{}\" ({})", now.system, now.quantity, now.run);
            match self.printed.iter().find(|e| e.key() == now.key()) {
                None => out.push((Target::Printed(i), format!("{name}: not in the baseline (--update-baseline records it)"))),
                Some(was) if was.status != now.status => {
                    out.push((Target::Printed(i), format!("{name}: {:?} -> {:?}", was.status, now.status)))
                }
                Some(was) => {
                    if let (Some(a), Some(b)) = (was.usage, now.usage) {
                        if now.status == Status::Reproduced && b > a + FIGURE_SLACK {
                            out.push((Target::Printed(i), format!("{name}: difference worsened from {a:.3} to {b:.3} of its tolerance")));
                        }
                    }
                }
            }
        }
        for e in self.printed.iter().filter(|e| mine(&e.system)) {
            if !s.printed.iter().any(|r| PrintedEntry::of(r).key() == e.key()) {
                out.push((
                    Target::Other,
                    format!("{} printed \"{}\" ({}): in the baseline but no longer produced", e.system, e.quantity, e.run),
                ));
            }
        }
        for w in &s.sweeps {
            let now = SweepEntry::of(w);
            let name = format!("{} sweep {}", now.system, now.name);
            match self.sweeps.iter().find(|e| (&e.system, &e.name) == (&now.system, &now.name)) {
                None => out.push((Target::Other, format!("{name}: not in the baseline (--update-baseline records it)"))),
                Some(was) if was.pass != now.pass || was.thresholds.len() != now.thresholds.len() => {
                    out.push((
                        Target::Other,
                        format!(
                            "{name}: pass {} with {} threshold(s) -> pass {} with {}",
                            was.pass,
                            was.thresholds.len(),
                            now.pass,
                            now.thresholds.len()
                        ),
                    ));
                }
                Some(was) => {
                    for ((side, a, wa), (side_now, b, wb)) in was.thresholds.iter().zip(&now.thresholds) {
                        // The bisection locates a threshold to within its bracket.
                        if side != side_now || (a - b).abs() > wa.max(*wb) {
                            out.push((Target::Other, format!("{name}: {side} threshold moved from {a} to {b} ({side_now})")));
                        }
                    }
                }
            }
        }
        for e in self.sweeps.iter().filter(|e| mine(&e.system)) {
            if !s.sweeps.iter().any(|w| (&w.system, &w.name) == (&e.system, &e.name)) {
                out.push((Target::Other, format!("{} sweep {}: in the baseline but no longer produced", e.system, e.name)));
            }
        }
        out
    }
}

/// What a change belongs to.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Target {
    Result(usize),
    Printed(usize),
    Other,
}

fn status_word(s: Status) -> &'static str {
    match s {
        Status::Reproduced => "reproduced",
        Status::NotReproduced => "not_reproduced",
        Status::Measured => "measured",
    }
}

fn describe(e: &Entry) -> String {
    let v = e.verdict.word();
    match (e.level, &e.component) {
        (Some(l), Some(c)) => format!("{v} ({l:?} {c})"),
        (Some(l), None) => format!("{v} ({l:?})"),
        _ => v.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn schema_is_checked() {
        assert!(Baseline::from_json(r#"{"schema_version": 9, "entries": []}"#).is_err());
        assert!(Baseline::from_json("not json").is_err());
        assert!(Baseline::from_json(r#"{"schema_version": 1, "entries": []}"#).is_ok());
    }
}
