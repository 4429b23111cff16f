//! Reference results: the numbers and outcomes the notes print (a frequency table, "mass fell
//! off the edge"), each set beside the suite's value from the named run that reproduces it.
//!
//! A system declares them in its data file, one `[[reference]]` table each:
//! ```toml
//! [[reference]]
//! quantity = "mass oscillation frequency, n = 0.5"
//! seed_lines = "10442-10456"
//! printed = 0.92            # a number, or the notes' words ("mass fell off the edge")
//! unit = "Hz"
//! run = "pc_n050"
//! measure = { kind = "crossing_frequency", signal = "y" }
//! tolerance = { value = 0.0055, why = "..." }   # relative; numbers only
//! ```
//! The measure is evaluated on the engine's trajectory of the run at its own timestep (the
//! suite's value) and on each stage's same-h RK4 trajectory. A number is `reproduced` when the
//! suite's value is within the claim's relative tolerance of it, a printed event when the
//! engine's run ends at that event; otherwise the claim is `not_reproduced`, with the suite's
//! number. A qualitative claim measured by a number (`amplitude`) is `measured`: the number is
//! reported, no judgement is made.

use crate::config::{RunConfig, Tol};
use crate::report::sign_changes;
use crate::traj::Trajectory;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What the notes print.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(untagged)]
pub enum Printed {
    Number(f64),
    Text(String),
}

/// How the suite measures a claim on a trajectory.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Measure {
    /// Oscillation frequency from the sign changes of a state component (`y`): the changes are
    /// located by linear interpolation between output samples, and over the N_c of them
    /// f = (N_c - 1) / (2 (t_last - t_first)) (half a period between successive changes).
    CrossingFrequency { signal: String },
    /// The raw count: f = N_c / (2 T_run), T_run the run's length (to its stop, if it stopped).
    CrossingCount { signal: String },
    /// The time of the run's event `event` (a stop or a switch, located where the system locates
    /// it); a printed text claim is that the run reaches this event.
    EventTime { event: String },
    /// Largest |signal| over the run (for a qualitative claim about the size of a motion).
    Amplitude { signal: String },
    /// Growth rate of an oscillation: the least-squares slope of ln(peak |signal|) against the
    /// peak times, one peak (largest |signal| at an output point) per half-cycle between
    /// successive sign changes (the first and last, partial half-cycles left out). Positive for a
    /// growing (unstable) motion, negative for a decaying one; reported, not judged, for a
    /// printed stability claim (qualitative: "stable", "unstable").
    PeakGrowth { signal: String },
    /// Largest |value| of one of the system's monitors (a force, an acceleration) over the
    /// engine's recorded points; on the hand side, over the same points of each stage's same-h
    /// RK4 (the stage's L2 monitor range, filled in by [`fill_hand_peaks`]).
    PeakMonitor { monitor: String },
}

/// How a printed number is read.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Relation {
    /// The printed value itself, within the claim's relative tolerance.
    #[default]
    Equals,
    /// An upper bound ("remained below half a millimetre"): reproduced when the suite's value
    /// is at most the printed one.
    AtMost,
}

impl Measure {
    /// The estimator in words (reports print it beside the number).
    pub fn describe(&self) -> String {
        match self {
            Measure::CrossingFrequency { signal } => format!(
                "sign changes of `{signal}` (linear interpolation between output samples), f = (N_c - 1) / (2 (t_last - t_first))"
            ),
            Measure::CrossingCount { signal } => format!("sign changes of `{signal}`, f = N_c / (2 T_run)"),
            Measure::EventTime { event } => format!("time of the event \"{event}\""),
            Measure::Amplitude { signal } => format!("max abs({signal}) over the run"),
            Measure::PeakGrowth { signal } => format!("slope of ln(peak abs({signal})) per half-cycle between sign changes [1/s]"),
            Measure::PeakMonitor { monitor } => format!("max abs({monitor}) over the engine's output points"),
        }
    }
}

/// One printed result and how the suite reproduces it.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Claim {
    pub quantity: String,
    pub seed_lines: String,
    pub printed: Printed,
    #[serde(default)]
    pub unit: String,
    /// The named run that reproduces it.
    pub run: String,
    pub measure: Measure,
    /// Relative difference within which a printed number counts as reproduced, with why.
    #[serde(default)]
    pub tolerance: Option<Tol>,
    /// Where the run's inputs depart from what the notes used (placeholder parameters).
    #[serde(default)]
    pub note: String,
    #[serde(default)]
    pub relation: Relation,
}

impl Claim {
    pub fn check(&self, runs: &BTreeMap<String, RunConfig>) -> Result<(), String> {
        if !runs.contains_key(&self.run) {
            return Err(format!("unknown run `{}`", self.run));
        }
        match (&self.printed, &self.measure) {
            (Printed::Number(v), m) => {
                if !v.is_finite() {
                    return Err("printed value must be finite".into());
                }
                if !matches!(m, Measure::Amplitude { .. } | Measure::PeakGrowth { .. }) && self.relation == Relation::Equals {
                    let t = self.tolerance.as_ref().ok_or("a printed number needs a `tolerance` (relative, with `why`)")?;
                    if !(t.value.is_finite() && t.value >= 0.0) || t.why.trim().is_empty() {
                        return Err("tolerance must be a non-negative number with a `why`".into());
                    }
                }
            }
            (Printed::Text(_), Measure::EventTime { .. } | Measure::Amplitude { .. } | Measure::PeakGrowth { .. }) => {}
            (Printed::Text(_), _) => return Err("a printed text is an event (`event_time`), a qualitative size (`amplitude`) or a stability claim (`peak_growth`)".into()),
        }
        Ok(())
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Reproduced,
    NotReproduced,
    /// A qualitative claim: the suite's number is reported, not judged.
    Measured,
}

/// The measure on one stage's hand trajectory.
#[derive(Debug, Clone, Serialize)]
pub struct HandValue {
    pub stage: String,
    pub value: Option<f64>,
}

/// A printed result beside the suite's.
#[derive(Debug, Clone, Serialize)]
pub struct ReferenceRow {
    pub system: String,
    pub quantity: String,
    pub seed_lines: String,
    pub run: String,
    pub unit: String,
    pub printed: Printed,
    pub estimator: String,
    /// The suite's value: the measure on the engine's trajectory of the run (None: the measure
    /// has no value there, e.g. no sign change or no such event).
    pub suite: Option<f64>,
    /// (suite - printed) / |printed|, for printed numbers.
    pub rel_diff: Option<f64>,
    pub tolerance: Option<f64>,
    pub status: Status,
    /// How the engine's run ended.
    pub engine_stop: Option<(f64, String)>,
    pub hand: Vec<HandValue>,
    pub note: String,
    pub relation: Relation,
    /// The claim's place in the data file (rows are reported in that order).
    #[serde(skip)]
    pub order: usize,
    /// The monitor a `peak_monitor` claim reads (its hand values come from the stages' L2).
    #[serde(skip)]
    pub monitor: Option<String>,
}

/// The hand side of `peak_monitor` claims: each stage's largest |monitor| over the run's output
/// points, from that stage's L2 monitor range on the same run (the hand trajectories carry no
/// monitors; L2 evaluates them along each stage's RK4).
pub fn fill_hand_peaks(refs: &mut [ReferenceRow], rows: &[crate::report::ResultRow]) {
    for r in refs.iter_mut() {
        let Some(monitor) = r.monitor.clone() else { continue };
        for h in r.hand.iter_mut().filter(|h| h.value.is_none()) {
            let row = rows.iter().find(|x| x.system == r.system && x.run == r.run && x.stage == h.stage);
            let m = row.and_then(|x| x.l2.as_ref()).and_then(|l2| l2.monitors.iter().find(|m| m.name == monitor));
            h.value = m.map(|m| m.hand_range[0].abs().max(m.hand_range[1].abs())).filter(|v| v.is_finite());
        }
    }
}

/// The measure on a trajectory whose components are named `names` (and whose monitors, where
/// recorded, are named `monitors`); None where it has no value.
pub fn measure(m: &Measure, names: &[String], monitors: &[&str], traj: &Trajectory, horizon: f64) -> Option<f64> {
    let column = |signal: &str| -> Option<Vec<f64>> {
        let i = names.iter().position(|n| n == signal)?;
        Some((0..traj.len()).map(|k| traj.state(k)[i]).collect())
    };
    match m {
        Measure::CrossingFrequency { signal } => {
            let c = sign_changes(&traj.t, &column(signal)?);
            (c.len() >= 2).then(|| (c.len() - 1) as f64 / (2.0 * (c[c.len() - 1] - c[0])))
        }
        Measure::CrossingCount { signal } => {
            let c = sign_changes(&traj.t, &column(signal)?);
            let t_run = traj.stop.map(|s| s.0).unwrap_or(horizon);
            (t_run > 0.0).then(|| c.len() as f64 / (2.0 * t_run))
        }
        Measure::EventTime { event } => traj.switched.filter(|s| s.1 == event).or(traj.stop.filter(|s| s.1 == event)).map(|s| s.0),
        Measure::Amplitude { signal } => Some(column(signal)?.iter().fold(0.0, |a: f64, v| a.max(v.abs()))),
        Measure::PeakGrowth { signal } => peak_growth(&traj.t, &column(signal)?),
        Measure::PeakMonitor { monitor } => {
            let i = monitors.iter().position(|n| n == monitor)?;
            let m = monitors.len();
            if traj.monitors.is_empty() {
                return None;
            }
            Some(traj.monitors.chunks(m).map(|r| r[i].abs()).fold(0.0, f64::max))
        }
    }
}

/// [`Measure::PeakGrowth`] on samples (t, x): None with fewer than two whole half-cycles.
pub fn peak_growth(t: &[f64], x: &[f64]) -> Option<f64> {
    let mut peaks: Vec<(f64, f64)> = vec![];
    let mut cur: Option<(f64, f64)> = None;
    let mut started = false;
    for k in 0..x.len() {
        if k > 0 && (x[k] > 0.0) != (x[k - 1] > 0.0) {
            if started {
                if let Some(p) = cur {
                    peaks.push(p);
                }
            }
            started = true;
            cur = None;
        }
        if started && x[k].is_finite() && x[k] != 0.0 && cur.is_none_or(|c| x[k].abs() > c.1) {
            cur = Some((t[k], x[k].abs()));
        }
    }
    let lt: Vec<f64> = peaks.iter().map(|p| p.0).collect();
    let lx: Vec<f64> = peaks.iter().map(|p| p.1).collect();
    (peaks.len() >= 2).then(|| crate::linearise::growth_rate(&lt, &lx, f64::NEG_INFINITY)).flatten()
}

/// A claim measured on the engine's trajectory and each stage's hand trajectory.
#[allow(clippy::too_many_arguments)]
pub fn evaluate(system: &str, order: usize, c: &Claim, names: &[String], monitors: &[&str], horizon: f64, engine: &Trajectory, hands: &[(&str, &Trajectory)]) -> ReferenceRow {
    let suite = if engine.failure.is_some() { None } else { measure(&c.measure, names, monitors, engine, horizon) };
    let tolerance = c.tolerance.as_ref().map(|t| t.value);
    let (rel_diff, status) = match (&c.printed, &c.measure) {
        (Printed::Number(_) | Printed::Text(_), Measure::Amplitude { .. } | Measure::PeakGrowth { .. }) => (None, Status::Measured),
        (Printed::Number(p), _) => {
            let rel = suite.map(|s| (s - p) / p.abs());
            let ok = match c.relation {
                Relation::Equals => rel.is_some_and(|r| r.abs() <= tolerance.unwrap_or(0.0)),
                Relation::AtMost => suite.is_some_and(|s| s <= *p),
            };
            (rel, if ok { Status::Reproduced } else { Status::NotReproduced })
        }
        (Printed::Text(_), _) => (None, if suite.is_some() { Status::Reproduced } else { Status::NotReproduced }),
    };
    ReferenceRow {
        system: system.into(),
        quantity: c.quantity.clone(),
        seed_lines: c.seed_lines.clone(),
        run: c.run.clone(),
        unit: c.unit.clone(),
        printed: c.printed.clone(),
        estimator: c.measure.describe(),
        suite,
        rel_diff,
        tolerance,
        status,
        engine_stop: engine.stop.map(|(t, e)| (t, e.to_string())),
        hand: hands
            .iter()
            .map(|(stage, t)| HandValue { stage: stage.to_string(), value: if t.failure.is_some() { None } else { measure(&c.measure, names, monitors, t, horizon) } })
            .collect(),
        note: c.note.clone(),
        relation: c.relation,
        order,
        monitor: match &c.measure {
            Measure::PeakMonitor { monitor } => Some(monitor.clone()),
            _ => None,
        },
    }
}

/// `summary.md`'s section: one row per claim, printed beside the suite's value.
pub fn markdown(rows: &[ReferenceRow]) -> String {
    use std::fmt::Write as _;
    let mut o = String::new();
    if rows.is_empty() {
        return o;
    }
    let _ = writeln!(o, "\n## Reference results: what the notes print beside the suite's value\n");
    let _ = writeln!(o, "The suite's value is the measure on MuJoCo's trajectory of the named run at its timestep; `hand` gives each stage's same-h RK4 value (min..max over the stages).\n");
    let _ = writeln!(o, "| system | quantity | seed lines | run | printed | suite | rel. difference | status | hand (stages) | estimator |\n|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let printed = match &r.printed {
            Printed::Number(v) => format!("{v} {}", r.unit),
            Printed::Text(t) => format!("\"{t}\""),
        };
        let suite = match (r.suite, &r.measure_is_event()) {
            (Some(v), true) => format!("event at t = {v:.6} s"),
            (Some(v), false) => format!("{} {}", num(v), r.unit),
            (None, _) => match &r.engine_stop {
                Some((t, e)) => format!("none (run stopped at t = {t:.4} s: {e})"),
                None => "none".into(),
            },
        };
        let rel = match (r.rel_diff, r.relation) {
            (Some(d), Relation::AtMost) => format!("{:+.2}% (printed is an upper bound)", 100.0 * d),
            (Some(d), Relation::Equals) => format!("{:+.2}% (tol {:.2}%)", 100.0 * d, 100.0 * r.tolerance.unwrap_or(0.0)),
            (None, _) => "-".into(),
        };
        let status = match r.status {
            Status::Reproduced => "reproduced",
            Status::NotReproduced => "**not reproduced**",
            Status::Measured => "measured (qualitative)",
        };
        let vals: Vec<f64> = r.hand.iter().filter_map(|h| h.value).collect();
        let hand = if vals.is_empty() {
            "none".to_string()
        } else {
            let (lo, hi) = vals.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(*v), h.max(*v)));
            format!("{}..{} ({} of {})", num(lo), num(hi), vals.len(), r.hand.len())
        };
        let cell = |s: &str| s.replace('|', "/");
        let _ = writeln!(o, "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |", r.system, cell(&r.quantity), r.seed_lines, r.run, cell(&printed), suite, rel, status, hand, cell(&r.estimator));
    }
    o
}

/// Six significant digits, in exponent form for small numbers.
fn num(v: f64) -> String {
    if v != 0.0 && v.abs() < 1e-2 {
        format!("{v:.5e}")
    } else {
        format!("{v:.6}")
    }
}

impl ReferenceRow {
    fn measure_is_event(&self) -> bool {
        self.estimator.starts_with("time of the event")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(f: f64, t_end: f64, dt: f64) -> Trajectory {
        let mut t = Trajectory::with_capacity(1, 0);
        let n = (t_end / dt).round() as usize;
        for k in 0..=n {
            let tk = k as f64 * dt;
            // A phase keeps the samples off the zeros.
            t.push(tk, &[(2.0 * std::f64::consts::PI * f * tk + 0.3).sin()]);
        }
        t
    }

    #[test]
    fn crossing_frequency_of_a_sine() {
        let names = vec!["y".to_string()];
        let t = sine(0.8, 10.0, 1e-3);
        let f = measure(&Measure::CrossingFrequency { signal: "y".into() }, &names, &[], &t, 10.0).unwrap();
        assert!((f - 0.8).abs() < 1e-6, "{f}");
        // 16 sign changes in 10 s: the raw count reads 0.8 too.
        let c = measure(&Measure::CrossingCount { signal: "y".into() }, &names, &[], &t, 10.0).unwrap();
        assert!((c - 0.8).abs() < 1e-12, "{c}");
        assert!(measure(&Measure::CrossingFrequency { signal: "x".into() }, &names, &[], &t, 10.0).is_none());
    }

    #[test]
    fn peak_growth_of_growing_and_decaying_oscillations() {
        let t: Vec<f64> = (0..=20000).map(|k| k as f64 * 1e-3).collect();
        for s in [0.15, -0.3] {
            let x: Vec<f64> = t.iter().map(|t| 0.03 * (s * t).exp() * (7.0 * t + 0.2).cos()).collect();
            let g = peak_growth(&t, &x).unwrap();
            assert!((g - s).abs() < 2e-3, "{s}: {g}");
        }
        assert!(peak_growth(&t[..100], &vec![1.0; 100]).is_none(), "no sign change: no value");
        let c = Claim { quantity: "q".into(), seed_lines: "1".into(), printed: Printed::Text("unstable".into()), unit: "1/s".into(), run: "r".into(), measure: Measure::PeakGrowth { signal: "y".into() }, tolerance: None, note: String::new(), relation: Relation::Equals };
        let mut runs = BTreeMap::new();
        runs.insert("r".to_string(), toml::from_str::<RunConfig>("params = \"p\"\nsource = \"s\"\nhorizon = 1.0\ntimestep = 0.1").unwrap());
        assert!(c.check(&runs).is_ok());
    }

    #[test]
    fn claims_are_judged() {
        let names = vec!["y".to_string()];
        let mut t = sine(0.8, 10.0, 1e-3);
        let tol = Some(Tol { value: 0.01, why: "test".into() });
        let c = Claim { quantity: "f".into(), seed_lines: "1".into(), printed: Printed::Number(0.805), unit: "Hz".into(), run: "r".into(), measure: Measure::CrossingFrequency { signal: "y".into() }, tolerance: tol.clone(), note: String::new(), relation: Relation::Equals };
        assert_eq!(evaluate("s", 0, &c, &names, &[], 10.0, &t, &[]).status, Status::Reproduced);
        let far = Claim { printed: Printed::Number(0.9), ..c.clone() };
        let r = evaluate("s", 0, &far, &names, &[], 10.0, &t, &[("st", &t)]);
        assert_eq!(r.status, Status::NotReproduced);
        assert!((r.rel_diff.unwrap() + 0.1 / 0.9).abs() < 1e-5 && r.hand[0].value.is_some());
        let fell = Claim { printed: Printed::Text("fell".into()), measure: Measure::EventTime { event: "fell".into() }, tolerance: None, ..c };
        assert_eq!(evaluate("s", 0, &fell, &names, &[], 10.0, &t, &[]).status, Status::NotReproduced);
        t.stop = Some((4.5, "fell"));
        let r = evaluate("s", 0, &fell, &names, &[], 10.0, &t, &[]);
        assert_eq!((r.status, r.suite), (Status::Reproduced, Some(4.5)));
    }
}
