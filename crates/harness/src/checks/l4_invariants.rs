//! L4, invariants: on conservative runs, MuJoCo's own energy evaluated along the stage's truth
//! (each state mapped into the engine), and the system's declared invariants (angular momentum)
//! on the engine run and on the stage's truth.

use crate::checks::check::{Check, Figure, Finding, RunCx, StageCx};
use crate::data::config::Tolerances;
use crate::data::metrics::{energy_drift, energy_scale};
use crate::data::results::{InvariantDrift, Level, Reason, ResultRow, L4};
use crate::data::traj::Trajectory;
use crate::model::system::{invariant_width, DynSystem, Invariant};
use crate::sim::run::Along;

/// L4 (module doc): conservative runs only.
pub struct L4Invariants;

impl Check for L4Invariants {
    /// The stage's trajectory conserves the exact energy only as far as its approximation goes.
    fn exact_dynamics_only(&self) -> bool {
        true
    }
    fn name(&self) -> &'static str {
        "L4"
    }
    fn stage(&self, cx: &StageCx, row: &mut ResultRow) -> Finding {
        let c = cx.run;
        let eng = c.engine_traj();
        if eng.failure.is_some() || !c.run.conservative {
            return Finding::Skipped;
        }
        let truth = &cx.hand.truth;
        let along = &c.sim.along[cx.index];
        let mut l4 = level4(c, truth, along);
        l4.invariants = invariant_drifts(c.sys, c.tol, eng, truth, along);
        let finding = if !l4.pass {
            Finding::Fail { level: Level::L4, component: Some("energy".into()), reason: Some(Reason::EnergyDrift { rel: l4.rel }) }
        } else if let Some(i) = l4.invariants.iter().find(|i| !i.pass) {
            let reason = match (&i.error, i.tolerance) {
                (Some(e), _) => e.clone(),
                (None, None) => Reason::NoInvariantTolerance { name: i.name.clone() },
                (None, Some(t)) => {
                    Reason::InvariantDrift { name: i.name.clone(), engine_rel: i.engine_rel, hand_rel: i.hand_rel, tolerance: t }
                }
            };
            Finding::Fail { level: Level::L4, component: Some(i.name.clone()), reason: Some(reason) }
        } else {
            Finding::Pass
        };
        row.l4 = Some(l4);
        finding
    }
    fn figures(&self, row: &ResultRow, out: &mut Vec<(&'static str, Figure)>) {
        let u = row.l4.as_ref().map(|l| if l.tolerance > 0.0 { (l.rel / l.tolerance).min(f64::MAX) } else { f64::MAX });
        out.push(("l4_usage", Figure::Usage(u)));
    }
}

/// L4: MuJoCo's own energy evaluated along the stage's reference trajectory (measured by the
/// simulation, [`Along`]).
fn level4(c: &RunCx, refr: &Trajectory, along: &Along) -> L4 {
    let e = match &along.energy {
        Ok(e) => e,
        Err(err) => return L4::failed(err.clone()),
    };
    let scale = energy_scale(e);
    let rel = energy_drift(e);
    let pass = rel <= c.tol.l4_rel.value && refr.failure.is_none();
    L4 { points: e.len(), rel, scale, tolerance: c.tol.l4_rel.value, pass, error: None, invariants: vec![] }
}

/// Largest drift of each invariant over flat rows of `width` values: max |I(t) - I(0)| over
/// max |I(t)| (norms over the invariant's components).
fn drifts(inv: &[Invariant], rows: &[f64], width: usize) -> Vec<f64> {
    let mut off = 0;
    inv.iter()
        .map(|i| {
            let comp = |k: usize| &rows[k * width + off..k * width + off + i.dim];
            let points = rows.len().checked_div(width).unwrap_or(0);
            let norm = |v: &mut dyn Iterator<Item = f64>| v.map(|x| x * x).sum::<f64>().sqrt();
            let mut worst = 0.0f64;
            let mut size = 0.0f64;
            for k in 0..points {
                let d = norm(&mut comp(k).iter().zip(comp(0)).map(|(a, b)| a - b));
                worst = if d.is_nan() { f64::INFINITY } else { worst.max(d) };
                size = size.max(norm(&mut comp(k).iter().copied()));
            }
            off += i.dim;
            if points == 0 {
                0.0
            } else {
                worst / size.max(f64::MIN_POSITIVE)
            }
        })
        .collect()
}

/// L4 on the declared invariants: the engine run's own drift, and the hand reference's mapped
/// into the engine (invariants `on_hand` only), each against the invariant's tolerance (a missing
/// tolerance fails, as a missing `violation` tolerance does).
pub fn invariant_drifts(sys: &dyn DynSystem, tol: &Tolerances, eng: &Trajectory, hand: &Trajectory, along: &Along) -> Vec<InvariantDrift> {
    let inv = sys.invariants();
    let width = invariant_width(inv);
    if width == 0 {
        return vec![];
    }
    let engine_rel = drifts(inv, &eng.invariants, width);
    let (hand_rows, hand_error) = match &along.invariants {
        Ok(rows) => (&rows[..], None),
        Err(e) => (&[][..], Some(Reason::Message(e.clone()))),
    };
    let hand_rel = drifts(inv, hand_rows, width);
    let hand_failure = hand.failure.as_ref().map(|f| Reason::HandReferenceFailed { time: f.time, message: f.message.clone() });
    inv.iter()
        .enumerate()
        .map(|(i, v)| {
            let t = tol.invariants.get(v.name);
            let hand = (v.on_hand && hand_error.is_none()).then_some(hand_rel[i]);
            let tolerance = t.map(|t| t.value);
            let ok = |d: f64| tolerance.is_some_and(|t| d <= t);
            let hand_ok = !v.on_hand || (hand_error.is_none() && hand_failure.is_none() && hand.is_some_and(ok));
            InvariantDrift {
                name: v.name.to_string(),
                engine_rel: engine_rel[i],
                hand_rel: hand,
                tolerance,
                pass: ok(engine_rel[i]) && hand_ok,
                error: if v.on_hand { hand_error.clone().or_else(|| hand_failure.clone()) } else { None },
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drift_is_measured_on_the_invariant_norm() {
        let inv = [Invariant { name: "H", dim: 2, on_hand: false }, Invariant { name: "C", dim: 1, on_hand: true }];
        let rows = [3.0, 4.0, 1.0, 3.0, 4.5, 1.0, 3.0, 4.0, 1.5];
        let d = drifts(&inv, &rows, 3);
        assert!((d[0] - 0.5 / (3.0f64.powi(2) + 4.5f64.powi(2)).sqrt()).abs() < 1e-15, "{d:?}");
        assert!((d[1] - 0.5 / 1.5).abs() < 1e-15);
        assert_eq!(drifts(&inv, &[], 3), vec![0.0, 0.0]);
    }
}
