//! L2, the trajectory: each stage integrated by RK4 at the run's timestep (the input held as
//! MuJoCo holds it) beside MuJoCo's own run; per signal the largest error, the RMS and the time
//! of first exceedance, the constraint violation, watched quantities and located events.

use crate::checks::check::{Check, Figure, Finding, RunCx, StageCx};
use crate::data::metrics::usage;
use crate::data::results::{Level, Monitor, ResultRow, Series, Violation, L2};
use crate::data::traj::{compare, Trajectory};
use crate::model::forms::StageFn;
use crate::model::system::{MAX_INPUTS, MAX_MONITORS, MAX_X};
use crate::sim::integrate::inputs_at;

/// L2 (module doc).
pub struct L2Trajectory;

impl Check for L2Trajectory {
    fn exact_dynamics_only(&self) -> bool {
        true
    }
    fn name(&self) -> &'static str {
        "L2"
    }
    fn stage(&self, cx: &StageCx, row: &mut ResultRow) -> Finding {
        let c = cx.run;
        let eng = c.engine_traj();
        if eng.failure.is_some() {
            return Finding::Skipped;
        }
        let (hand, truth) = (&cx.hand.rk4, &cx.hand.truth);
        let mut l2 = level2(c, hand, eng);
        l2.monitors = monitors(c, &*cx.stage.f, hand, eng);
        l2.event = crate::sim::events::compare(
            c.sys.events(),
            hand.switched.or(hand.stop),
            eng.switched.or(eng.stop),
            truth.switched.or(truth.stop),
            c.tol.event_time.as_ref().map(|t| t.value),
        );
        if l2.event.as_ref().is_some_and(|e| !e.pass) {
            l2.pass = false;
        }
        row.series = Some(series(c, hand, eng, &l2));
        let finding = match l2.pass {
            true => Finding::Pass,
            false => Finding::Fail { level: Level::L2, component: l2.failing_component(), reason: l2.reason() },
        };
        row.l2 = Some(l2);
        finding
    }
    fn figures(&self, row: &ResultRow, out: &mut Vec<(&'static str, Figure)>) {
        out.push(("l2_usage", Figure::Usage(row.l2.as_ref().and_then(|l| usage(&l.components)))));
    }
}

/// L2: our RK4 and MuJoCo's at the same h over the run.
pub(crate) fn level2(c: &RunCx, hand: &Trajectory, eng: &Trajectory) -> L2 {
    let components = compare(&c.names, hand, eng, &eng.scales(), c.tol.l2_abs.value, c.tol.l2_rel.value, true);
    let stop_mismatch = hand.stop.map(|s| s.1) != eng.stop.map(|s| s.1);
    let violation = (!eng.violation.is_empty()).then(|| {
        let max_abs = eng.violation.iter().map(|v| v.abs()).fold(0.0, |a: f64, b| if b.is_nan() { f64::INFINITY } else { a.max(b) });
        let tolerance = c.tol.violation.as_ref().map(|t| t.value);
        Violation { max_abs, tolerance, pass: tolerance.is_some_and(|t| max_abs <= t) }
    });
    let pass = hand.failure.is_none()
        && eng.failure.is_none()
        && !stop_mismatch
        && components.iter().all(|c| c.pass)
        && violation.as_ref().is_none_or(|v| v.pass);
    L2 {
        timestep: c.run.timestep,
        points: hand.len().min(eng.len()),
        hand_steps: hand.steps,
        components,
        pass,
        hand_stop: hand.stop.map(|(t, e)| (t, e.to_string())),
        engine_stop: eng.stop.map(|(t, e)| (t, e.to_string())),
        hand_failure: hand.failure.clone(),
        engine_failure: eng.failure.clone(),
        violation,
        monitors: vec![],
        event: None,
    }
}

/// The system's monitors along the hand RK4 trajectory (with the stage's own accelerations)
/// and the engine's, and when each changes sign.
fn monitors(c: &RunCx, f: &dyn StageFn, hand: &Trajectory, eng: &Trajectory) -> Vec<Monitor> {
    let names = c.sys.monitors();
    let m = names.len();
    if m == 0 {
        return vec![];
    }
    let (n, nx) = (c.sys.coords().len(), hand.nx);
    let points = hand.len().min(eng.len()).min(eng.monitors.len() / m);
    let mut vals = Vec::with_capacity(points * m);
    let (mut dy, mut u, mut out) = ([0.0; MAX_X], [0.0; MAX_INPUTS], [0.0; MAX_MONITORS]);
    for k in 0..points {
        inputs_at(c.waves, hand.t[k], hand.state(k), &mut u[..c.waves.len()]);
        if f.eval(hand.t[k], hand.state(k), &u[..c.waves.len()], &mut dy[..nx]).is_err() {
            dy[..nx].fill(f64::NAN);
        }
        c.prepared.bound.monitor_hand(hand.state(k), &dy[n..nx], &mut out[..m]);
        vals.extend_from_slice(&out[..m]);
    }
    names.iter().enumerate().map(|(i, name)| Monitor::new(name, &hand.t[..points], &vals, &eng.monitors[..points * m], m, i)).collect()
}

fn series(c: &RunCx, hand: &Trajectory, eng: &Trajectory, l2: &L2) -> Series {
    let m = hand.len().min(eng.len());
    let nx = hand.nx;
    Series {
        names: c.names.clone(),
        units: c.layout.run_units(c.run).expect("checked in prepare"),
        t: eng.t[..m].to_vec(),
        hand: hand.y[..m * nx].to_vec(),
        engine: eng.y[..m * nx].to_vec(),
        tolerance: l2.components.iter().map(|c| c.tolerance).collect(),
        violation: eng.violation.get(..m).map(|v| v.to_vec()).unwrap_or_default(),
    }
}
