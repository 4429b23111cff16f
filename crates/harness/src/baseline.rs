//! The regression gate: a committed record of every verdict and figure, and the comparison that
//! says what changed.
//!
//! A `disagrees` the baseline expects is not a failure: the baseline records what the notes get
//! wrong. What fails the gate is a change: a verdict, a first failing level or component, a
//! comparison that appears or disappears, or an agreeing comparison whose figure worsens by more
//! than a tenth of its tolerance (so a drift is caught before it flips the verdict, while
//! last-digit differences between machines are not).

use crate::report::{Level, ResultRow, Summary, Verdict};
use serde::{Deserialize, Serialize};

pub const BASELINE_SCHEMA: u32 = 1;
/// How much of its tolerance an agreeing figure may grow before the gate reports it.
pub const FIGURE_SLACK: f64 = 0.1;
/// How far the fitted L3 order may fall (its tolerance's reason: within 0.5 of 4).
pub const ORDER_SLACK: f64 = 0.5;

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Entry {
    pub system: String,
    pub stage: String,
    pub run: String,
    pub verdict: Verdict,
    pub level: Option<Level>,
    pub component: Option<String>,
    /// Largest error over tolerance among L1's components.
    pub l1_usage: Option<f64>,
    pub l2_usage: Option<f64>,
    pub l3_order: Option<f64>,
    pub l4_usage: Option<f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Baseline {
    pub schema_version: u32,
    pub entries: Vec<Entry>,
}

fn usage(c: &[crate::metrics::ComponentError]) -> Option<f64> {
    c.iter()
        .map(|c| if c.tolerance > 0.0 { c.max_abs / c.tolerance } else { f64::INFINITY })
        .reduce(f64::max)
        .map(|u| if u.is_finite() { u } else { f64::MAX })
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
            l1_usage: r.l1.as_ref().and_then(|l| usage(&l.components)),
            l2_usage: r.l2.as_ref().and_then(|l| usage(&l.components)),
            l3_order: r.l3.as_ref().and_then(|l| l.order),
            l4_usage: r.l4.as_ref().map(|l| if l.tolerance > 0.0 { (l.rel / l.tolerance).min(f64::MAX) } else { f64::MAX }),
        }
    }
    fn key(&self) -> (&str, &str, &str) {
        (&self.system, &self.stage, &self.run)
    }
}

impl Baseline {
    pub fn of(s: &Summary) -> Baseline {
        Baseline { schema_version: BASELINE_SCHEMA, entries: s.results.iter().map(Entry::of).collect() }
    }

    /// Keeps the other systems' entries and replaces those of the systems just validated.
    pub fn merged(old: Option<Baseline>, s: &Summary) -> Baseline {
        let validated: Vec<&str> = s.systems.iter().map(|x| x.system.as_str()).collect();
        let mut entries: Vec<Entry> = old
            .map(|b| b.entries.into_iter().filter(|e| !validated.contains(&e.system.as_str())).collect())
            .unwrap_or_default();
        entries.extend(s.results.iter().map(Entry::of));
        Baseline { schema_version: BASELINE_SCHEMA, entries }
    }

    pub fn from_json(text: &str) -> Result<Baseline, String> {
        let b: Baseline = serde_json::from_str(text).map_err(|e| e.to_string())?;
        if b.schema_version != BASELINE_SCHEMA {
            return Err(format!("baseline schema {} (this build reads {BASELINE_SCHEMA})", b.schema_version));
        }
        Ok(b)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("baseline serialises") + "\n"
    }

    /// What differs between this baseline and a summary, for the systems the summary holds.
    pub fn changes(&self, s: &Summary) -> Vec<String> {
        let validated: Vec<&str> = s.systems.iter().map(|x| x.system.as_str()).collect();
        let mut out = vec![];
        for r in &s.results {
            let now = Entry::of(r);
            let name = format!("{} {} {}", now.system, now.stage, now.run);
            let Some(was) = self.entries.iter().find(|e| e.key() == now.key()) else {
                out.push(format!("{name}: not in the baseline (new comparison; --update-baseline records it)"));
                continue;
            };
            if (was.verdict, was.level, &was.component) != (now.verdict, now.level, &now.component) {
                out.push(format!("{name}: {} -> {}", describe(was), describe(&now)));
                continue;
            }
            if now.verdict == Verdict::Agrees {
                for (what, a, b) in [("L1", was.l1_usage, now.l1_usage), ("L2", was.l2_usage, now.l2_usage), ("L4", was.l4_usage, now.l4_usage)] {
                    if let (Some(a), Some(b)) = (a, b) {
                        if b > a + FIGURE_SLACK {
                            out.push(format!("{name}: {what} figure worsened from {a:.3} to {b:.3} of its tolerance"));
                        }
                    }
                }
                if let (Some(a), Some(b)) = (was.l3_order, now.l3_order) {
                    if b < a - ORDER_SLACK {
                        out.push(format!("{name}: L3 fitted order fell from {a:.2} to {b:.2}"));
                    }
                }
            }
        }
        for e in self.entries.iter().filter(|e| validated.contains(&e.system.as_str())) {
            if !s.results.iter().any(|r| (r.system.as_str(), r.stage.as_str(), r.run.as_str()) == e.key()) {
                out.push(format!("{} {} {}: in the baseline but no longer produced", e.system, e.stage, e.run));
            }
        }
        out
    }
}

fn describe(e: &Entry) -> String {
    let v = match e.verdict {
        Verdict::Agrees => "agrees",
        Verdict::Disagrees => "disagrees",
        Verdict::NotComparable => "not_comparable",
    };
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
