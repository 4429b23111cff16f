//! L3, convergence: MuJoCo over the timestep ladder against the stage's DOP853 truth, and the
//! fitted order. Agreement that shrinks at the integrator's order means the derivation and the
//! engine describe the same dynamics; a plateau means they do not.

use crate::checks::check::{Check, Figure, Finding, RunCx, StageCx};
use crate::data::metrics::fit_order;
use crate::data::results::{Level, Reason, ResultRow, Rung, L3};
use crate::data::traj::{rung_distance, Trajectory};

/// L3 (module doc).
pub struct L3Convergence;

impl Check for L3Convergence {
    fn exact_dynamics_only(&self) -> bool {
        true
    }
    fn name(&self) -> &'static str {
        "L3"
    }
    fn stage(&self, cx: &StageCx, row: &mut ResultRow) -> Finding {
        let c = cx.run;
        let eng = c.engine_traj();
        if eng.failure.is_some() {
            return Finding::Skipped;
        }
        let l3 = level3(c, &cx.hand.truth, &c.prepared.ladder, &c.prepared.hs, &c.sim.trajs, &eng.scales());
        let finding = match l3.pass {
            true => Finding::Pass,
            false => Finding::Fail { level: Level::L3, component: l3.component.clone(), reason: Some(l3.note.clone()) },
        };
        row.l3 = Some(l3);
        finding
    }
    fn figures(&self, row: &ResultRow, out: &mut Vec<(&'static str, Figure)>) {
        out.push(("l3_order", Figure::Order(row.l3.as_ref().and_then(|l| l.order))));
    }
}

/// L3: MuJoCo at each ladder timestep against the stage's DOP853 reference; the fitted order.
/// Every rung is measured against the same scales (the engine's ranges at the run's timestep), so
/// the fitted slope is the order of the error itself.
fn level3(c: &RunCx, refr: &Trajectory, ladder: &[f64], hs: &[f64], trajs: &[Trajectory], scales: &[f64]) -> L3 {
    let floor = c.tol.l3_floor.value;
    let min_order = c.tol.l3_min_order.value;
    let every = (c.coarse.dt / c.grid.dt).round() as usize;
    let refr = refr.subsample(every);
    let rungs: Vec<Rung> = ladder
        .iter()
        .map(|h| {
            let i = hs.iter().position(|x| x == h).expect("rung simulated");
            // The run's own timestep was simulated on the fine grid: take every `every`-th point.
            let sub;
            let t = if i == 0 {
                sub = trajs[0].subsample(every);
                &sub
            } else {
                &trajs[i]
            };
            let (max_rel_error, component) = rung_distance(&c.names, t, &refr, scales);
            Rung { h: *h, max_rel_error, component, engine_steps: t.steps }
        })
        .collect();
    let above: Vec<&Rung> = rungs.iter().filter(|r| !(r.max_rel_error <= floor)).collect();
    let order = fit_order(&above.iter().map(|r| r.h).collect::<Vec<_>>(), &above.iter().map(|r| r.max_rel_error).collect::<Vec<_>>());
    let finest_component = rungs.last().and_then(|r| r.component.clone());
    let (pass, note) = if let Some(f) = &refr.failure {
        (false, Reason::ReferenceFailed { message: f.message.clone(), time: f.time })
    } else if rungs.iter().any(|r| r.max_rel_error.is_infinite()) {
        (false, Reason::RungIncomplete)
    } else if above.len() < 2 {
        (true, Reason::RoundOffFloor { floor, floored: rungs.len() - above.len(), rungs: rungs.len() })
    } else {
        let p = order.unwrap_or(0.0);
        let ok = p >= min_order;
        (ok, Reason::Order { order: p, least: min_order, converges: ok })
    };
    L3 { rungs, order, min_order, floor, pass, component: if pass { None } else { finest_component }, note }
}
