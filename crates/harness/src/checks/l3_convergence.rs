//! L3, convergence: MuJoCo over the timestep ladder against the stage's DOP853 truth, and the
//! fitted order. Agreement that shrinks at the integrator's order means the derivation and the
//! engine describe the same dynamics; a plateau means they do not.

use crate::checks::check::{Check, Figure, Finding, RunCx, StageCx};
use crate::checks::ladder::{self, Outcome, Point, Shape};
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
        let l3 = level3(c, &cx.hand.truth, &eng.scales());
        let finding = match (l3.pass, l3.unresolved) {
            (true, _) => Finding::Pass,
            (false, true) => Finding::Unresolved(l3.note.clone()),
            (false, false) => Finding::Fail { level: Level::L3, component: l3.component.clone(), reason: Some(l3.note.clone()) },
        };
        row.l3 = Some(l3);
        finding
    }
    fn figures(&self, row: &ResultRow, out: &mut Vec<(&'static str, Figure)>) {
        out.push(("l3_order", Figure::Order(row.l3.as_ref().and_then(|l| l.order))));
    }
}

/// L3: MuJoCo at the ladder's timesteps against the stage's DOP853 reference, and the fitted
/// order, by [`crate::checks::ladder`]'s rule. Every rung is measured against the same scales
/// (the engine's ranges at the run's timestep), so the slope is the order of the error itself.
///
/// The rungs are taken cheapest first ([`crate::sim::run::L3Rungs::by_cost`]), and the ladder
/// stops as soon as its rungs decide:
/// - two rungs at the floor: nothing to fit;
/// - the stage farther from the finest rung than the engine's own remaining error there: a
///   plateau, and the order fitted so far is below the least. The engine's rungs h_c > h_f
///   differ by d; an engine converging at any order of at least 1 is within
///   d h_f / (h_c - h_f) of its limit at h_f, so a stage more than twice that away cannot be the
///   limit (the factor 2 for an engine not yet in its asymptotic range);
/// - three rungs or more whose order has settled ([`ladder::wants_more`]).
fn level3(c: &RunCx, refr: &Trajectory, scales: &[f64]) -> L3 {
    let floor = c.tol.l3_floor.value;
    let min_order = c.tol.l3_min_order.value;
    let rungs_sim = &c.sim.l3;
    let every = (c.coarse.dt / c.grid.dt).round() as usize;
    let refr = refr.subsample(every);
    let mut taken: Vec<usize> = vec![];
    let mut engine_difference = None;
    let points = |taken: &[usize]| -> Vec<(usize, Rung)> {
        let mut v: Vec<(usize, Rung)> = taken
            .iter()
            .map(|i| {
                let t = rungs_sim.get(*i);
                let (max_rel_error, component) = rung_distance(&c.names, t, &refr, scales);
                (*i, Rung { h: rungs_sim.hs[*i], max_rel_error, component, engine_steps: t.steps })
            })
            .collect();
        v.sort_by(|a, b| b.1.h.total_cmp(&a.1.h));
        v
    };
    let as_points = |r: &[(usize, Rung)]| -> Vec<Point> {
        r.iter().map(|(_, r)| Point { x: r.h, err: r.max_rel_error, within: r.max_rel_error <= floor }).collect()
    };
    let mut rungs = vec![];
    for i in rungs_sim.by_cost() {
        taken.push(i);
        if taken.len() < 2 {
            continue;
        }
        // The finer rung is stepped only where the declared ones leave the order open.
        if i >= rungs_sim.declared && !ladder::wants_more(&as_points(&rungs), min_order) {
            taken.pop();
            break;
        }
        rungs = points(&taken);
        let pts = as_points(&rungs);
        if pts.iter().any(|p| !p.err.is_finite()) || ladder::shape(&pts) == Shape::Floor {
            break;
        }
        let (fine, coarse) = (&rungs[rungs.len() - 1], &rungs[rungs.len() - 2]);
        let (d, _) = rung_distance(&c.names, rungs_sim.get(fine.0), rungs_sim.get(coarse.0), scales);
        engine_difference = Some(d);
        let limit = d * fine.1.h / (coarse.1.h - fine.1.h);
        let below = ladder::order(&pts).is_none_or(|o| o < min_order);
        if fine.1.max_rel_error > floor && fine.1.max_rel_error > 2.0 * limit && below {
            break;
        }
        if taken.len() >= 3 && !ladder::wants_more(&pts, min_order) {
            break;
        }
    }
    let rungs: Vec<Rung> = rungs.into_iter().map(|(_, r)| r).collect();
    let pts: Vec<Point> = rungs.iter().map(|r| Point { x: r.h, err: r.max_rel_error, within: r.max_rel_error <= floor }).collect();
    let (outcome, order) = ladder::judge(&pts, min_order);
    let above = pts.iter().filter(|p| !p.within).count();
    let finest_component = rungs.last().and_then(|r| r.component.clone());
    let (pass, unresolved, note) = if let Some(f) = &refr.failure {
        (false, false, Reason::ReferenceFailed { message: f.message.clone(), time: f.time })
    } else if rungs.iter().any(|r| r.max_rel_error.is_infinite()) {
        (false, false, Reason::RungIncomplete)
    } else if above < 2 {
        (true, false, Reason::RoundOffFloor { floor, floored: rungs.len() - above, rungs: rungs.len() })
    } else if outcome == Outcome::Unresolved {
        (false, true, Reason::NotAsymptotic { slopes: ladder::slopes(&pts), least: min_order })
    } else {
        let p = order.unwrap_or(0.0);
        let ok = outcome == Outcome::Pass;
        (ok, false, Reason::Order { order: p, least: min_order, converges: ok })
    };
    L3 {
        rungs,
        order,
        min_order,
        floor,
        pass,
        unresolved,
        engine_difference,
        component: if pass { None } else { finest_component },
        note,
    }
}
