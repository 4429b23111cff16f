//! Printed results: the numbers and outcomes the notes print (a frequency table, "mass fell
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

use crate::checks::check::{Check, RunCx};
use crate::data::config::{Claim, Measure, Printed, Relation, SystemConfig};
use crate::data::metrics::sign_changes;
use crate::data::results::{HandValue, PrintedResult, ResultRow, RunOutcome, Status, SystemOutcome};
use crate::data::traj::Trajectory;
use crate::math::match_eigenvalues;
use crate::model::system::DynSystem;

/// The notes' printed results (module doc), and the eigenvalues a system prints
/// ([`crate::System::printed_eigenvalues`]): each printed eigenvalue is a result of its own,
/// against the engine's eigenvalue nearest it at the run's operating point (L5's engine side,
/// judged with L5's tolerance), never part of a stage's verdict.
pub struct PrintedResults;

impl Check for PrintedResults {
    fn name(&self) -> &'static str {
        "printed"
    }
    fn run(&self, cx: &RunCx, out: &mut RunOutcome) -> Result<(), String> {
        code_values(cx, out);
        let hands: Vec<(&str, &Trajectory)> = cx.sim.stages.iter().zip(&cx.sim.hands).map(|(st, h)| (st.name, &h.rk4)).collect();
        for (k, c) in cx.cfg.reference.iter().enumerate().filter(|(_, c)| c.run == cx.name) {
            out.printed.push(evaluate(cx.sys.id(), k, c, &cx.names, cx.sys.monitors(), cx.run.horizon, cx.engine_traj(), &hands));
        }
        if let (Some(l), Some((_, engine))) = (&cx.run.linearise, &cx.sim.l5) {
            let printed = cx.prepared.l5_bound.as_ref().unwrap_or(&cx.prepared.bound).printed_eigenvalues();
            let values: Vec<[f64; 2]> = printed.iter().map(|p| p.value).collect();
            let eng = &engine.eigenvalues;
            let matched = match_eigenvalues(&values, eng);
            for (i, p) in printed.iter().enumerate() {
                let e = matched.iter().find(|m| m.0 == i).map(|m| eng[m.1]);
                let rel = e.map(|e| ((e[0] - p.value[0]).hypot(e[1] - p.value[1])) / p.value[0].hypot(p.value[1]));
                let tolerance = l.tolerance.value;
                out.printed.push(PrintedResult {
                    system: cx.sys.id().into(),
                    quantity: format!("eigenvalue {}", p.name),
                    seed_lines: p.seed_lines.into(),
                    run: cx.name.into(),
                    unit: "1/s".into(),
                    printed: Printed::Number(p.value[0]),
                    estimator: "real part of the engine's eigenvalue nearest it (mjd_transitionFD at the operating point, ln(lambda_d)/h); relative difference |s_engine - s| / |s|".into(),
                    suite: e.map(|e| e[0]),
                    rel_diff: rel,
                    tolerance: Some(tolerance),
                    status: if rel.is_some_and(|r| r <= tolerance) { Status::Reproduced } else { Status::NotReproduced },
                    engine_stop: None,
                    hand: vec![],
                    note: format!("L5's tolerance: {}", l.tolerance.why.split_whitespace().collect::<Vec<_>>().join(" ")),
                    relation: Relation::Equals,
                    baseline: None,
                    order: cx.cfg.reference.len() + i,
                    monitor: None,
                    eigenvalue: Some(p.value),
                });
            }
        }
        Ok(())
    }
    fn system(
        &self,
        _sys: &dyn DynSystem,
        _cfg: &SystemConfig,
        _sim: &crate::sim::sweeps::SystemSim,
        _opts: &crate::checks::check::Options,
        out: &mut SystemOutcome,
    ) {
        out.printed.sort_by_key(|r| r.order);
        fill_hand_peaks(&mut out.printed, &out.rows);
        fill_hand_eigenvalues(&mut out.printed, &out.rows);
    }
}

/// Two evaluations of one real number in double precision through different, algebraically equal
/// expressions (the notes' code's and the engine side's) differ by a few units in the last place;
/// 1e-12 relative leaves room for thousands of them, while any error of a formula is far larger.
const CODE_VALUE_REL: f64 = 1e-12;

/// The run's code values ([`crate::model::system::CodeValue`]): each a result of its own, the
/// notes' code's value against the engine's, in the printed results (after the data file's
/// references and the eigenvalues).
fn code_values(cx: &RunCx, out: &mut RunOutcome) {
    for (i, v) in cx.prepared.bound.code_values().iter().enumerate() {
        let rel = (v.code - v.spec).abs() / v.spec.abs();
        let reproduced = rel <= CODE_VALUE_REL || v.code == v.spec;
        out.printed.push(PrintedResult {
            system: cx.sys.id().into(),
            quantity: format!("code value {}", v.name),
            seed_lines: v.seed_lines.into(),
            run: cx.name.into(),
            unit: v.unit.into(),
            printed: Printed::Number(v.code),
            estimator: v
                .against
                .unwrap_or("the engine's value of the same quantity, computed on the engine side from the spec's physical parameters (the model never takes the code's)")
                .into(),
            suite: Some(v.spec),
            rel_diff: Some((v.code - v.spec) / v.spec.abs()),
            tolerance: Some(CODE_VALUE_REL),
            status: if reproduced { Status::Reproduced } else { Status::NotReproduced },
            engine_stop: None,
            hand: vec![],
            note: "a value the notes' code derives for this parameter set; 1e-12 relative: the rounding of two equal expressions".into(),
            relation: Relation::Equals,
            baseline: None,
            order: 10_000 + i,
            monitor: None,
            eigenvalue: None,
        });
    }
}

/// The hand side of a printed eigenvalue: each stage's eigenvalue nearest it (real part), from
/// that stage's L5 on the same run.
fn fill_hand_eigenvalues(refs: &mut [PrintedResult], rows: &[ResultRow]) {
    for r in refs.iter_mut() {
        let Some(p) = r.eigenvalue else { continue };
        r.hand = rows
            .iter()
            .filter(|x| x.system == r.system && x.run == r.run)
            .filter_map(|x| x.l5.as_ref().map(|l| (x, l)))
            .map(|(x, l)| {
                let m = match_eigenvalues(&[p], &l.hand);
                HandValue { stage: x.stage.clone(), value: m.first().map(|m| l.hand[m.1][0]) }
            })
            .collect();
    }
}

/// The hand side of `peak_monitor` claims: each stage's largest |monitor| over the run's output
/// points, from that stage's L2 monitor range on the same run (the hand trajectories carry no
/// monitors; L2 evaluates them along each stage's RK4).
pub fn fill_hand_peaks(refs: &mut [PrintedResult], rows: &[ResultRow]) {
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
    (peaks.len() >= 2).then(|| crate::checks::l5_linearisation::growth_rate(&lt, &lx, f64::NEG_INFINITY)).flatten()
}

/// A claim measured on the engine's trajectory and each stage's hand trajectory.
#[allow(clippy::too_many_arguments)]
pub fn evaluate(
    system: &str,
    order: usize,
    c: &Claim,
    names: &[String],
    monitors: &[&str],
    horizon: f64,
    engine: &Trajectory,
    hands: &[(&str, &Trajectory)],
) -> PrintedResult {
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
    PrintedResult {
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
            .map(|(stage, t)| HandValue {
                stage: stage.to_string(),
                value: if t.failure.is_some() { None } else { measure(&c.measure, names, monitors, t, horizon) },
            })
            .collect(),
        note: c.note.clone(),
        relation: c.relation,
        baseline: None,
        order,
        monitor: match &c.measure {
            Measure::PeakMonitor { monitor } => Some(monitor.clone()),
            _ => None,
        },
        eigenvalue: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::config::{RunConfig, Tol};
    use std::collections::BTreeMap;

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
        let c = Claim {
            quantity: "q".into(),
            seed_lines: "1".into(),
            printed: Printed::Text("unstable".into()),
            unit: "1/s".into(),
            run: "r".into(),
            measure: Measure::PeakGrowth { signal: "y".into() },
            tolerance: None,
            note: String::new(),
            relation: Relation::Equals,
        };
        let mut runs = BTreeMap::new();
        runs.insert("r".to_string(), toml::from_str::<RunConfig>("params = \"p\"\nsource = \"s\"\nhorizon = 1.0\ntimestep = 0.1").unwrap());
        assert!(c.check(&runs).is_ok());
    }

    #[test]
    fn claims_are_judged() {
        let names = vec!["y".to_string()];
        let mut t = sine(0.8, 10.0, 1e-3);
        let tol = Some(Tol { value: 0.01, why: "test".into() });
        let c = Claim {
            quantity: "f".into(),
            seed_lines: "1".into(),
            printed: Printed::Number(0.805),
            unit: "Hz".into(),
            run: "r".into(),
            measure: Measure::CrossingFrequency { signal: "y".into() },
            tolerance: tol.clone(),
            note: String::new(),
            relation: Relation::Equals,
        };
        assert_eq!(evaluate("s", 0, &c, &names, &[], 10.0, &t, &[]).status, Status::Reproduced);
        let far = Claim { printed: Printed::Number(0.9), ..c.clone() };
        let r = evaluate("s", 0, &far, &names, &[], 10.0, &t, &[("st", &t)]);
        assert_eq!(r.status, Status::NotReproduced);
        assert!((r.rel_diff.unwrap() + 0.1 / 0.9).abs() < 1e-5 && r.hand[0].value.is_some());
        let fell =
            Claim { printed: Printed::Text("fell".into()), measure: Measure::EventTime { event: "fell".into() }, tolerance: None, ..c };
        assert_eq!(evaluate("s", 0, &fell, &names, &[], 10.0, &t, &[]).status, Status::NotReproduced);
        t.stop = Some((4.5, "fell"));
        let r = evaluate("s", 0, &fell, &names, &[], 10.0, &t, &[]);
        assert_eq!((r.status, r.suite), (Status::Reproduced, Some(4.5)));
    }
}
