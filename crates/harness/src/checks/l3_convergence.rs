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
    let ladder = Ladder { by_cost: rungs_sim.by_cost(), declared: rungs_sim.declared, floor, min_order };
    let (rungs, engine_difference) = ladder.climb(
        |i| {
            let t = rungs_sim.get(i);
            let (max_rel_error, component) = rung_distance(&c.names, t, &refr, scales);
            Rung { h: rungs_sim.hs[i], max_rel_error, component, engine_steps: t.steps }
        },
        |fine, coarse| rung_distance(&c.names, rungs_sim.get(fine), rungs_sim.get(coarse), scales).0,
    );
    judge(rungs, engine_difference, refr.failure.as_ref(), floor, min_order)
}

/// L3's ladder of one run: the order a ladder takes them in, how many the data
/// file names, and the floor and least order it is judged by.
struct Ladder {
    by_cost: Vec<usize>,
    declared: usize,
    floor: f64,
    min_order: f64,
}

impl Ladder {
    /// Takes rungs cheapest first until they decide (the doc of `level3`): `rung(i)` measures
    /// the stage against rung `i`, `engine(fine, coarse)` the engine's own change between two.
    /// Returns the rungs taken, coarsest first, and the engine's change between the two finest.
    fn climb(&self, rung: impl Fn(usize) -> Rung, engine: impl Fn(usize, usize) -> f64) -> (Vec<Rung>, Option<f64>) {
        let (floor, least) = (self.floor, self.min_order);
        let as_points = |r: &[(usize, Rung)]| -> Vec<Point> { r.iter().map(|(_, r)| point(r, floor)).collect() };
        let mut rungs: Vec<(usize, Rung)> = vec![];
        let mut engine_difference = None;
        for &i in &self.by_cost {
            // The finer rung is stepped only where the declared ones leave the order open.
            if i >= self.declared && !ladder::wants_more(&as_points(&rungs), least) {
                break;
            }
            rungs.push((i, rung(i)));
            rungs.sort_by(|a, b| b.1.h.total_cmp(&a.1.h));
            if rungs.len() < 2 {
                continue;
            }
            let pts = as_points(&rungs);
            if pts.iter().any(|p| !p.err.is_finite()) || ladder::shape(&pts) == Shape::Floor {
                break;
            }
            let (fine, coarse) = (&rungs[rungs.len() - 1], &rungs[rungs.len() - 2]);
            let d = engine(fine.0, coarse.0);
            engine_difference = Some(d);
            let limit = d * fine.1.h / (coarse.1.h - fine.1.h);
            let below = ladder::order(&pts).is_none_or(|o| o < least);
            if fine.1.max_rel_error > floor && fine.1.max_rel_error > 2.0 * limit && below {
                break;
            }
            if rungs.len() >= 3 && !ladder::wants_more(&pts, least) {
                break;
            }
        }
        (rungs.into_iter().map(|(_, r)| r).collect(), engine_difference)
    }
}

/// A rung as a ladder point: at the floor where its error is within it.
fn point(r: &Rung, floor: f64) -> Point {
    Point { x: r.h, err: r.max_rel_error, within: r.max_rel_error <= floor }
}

/// L3's verdict on the rungs a ladder took.
fn judge(
    rungs: Vec<Rung>,
    engine_difference: Option<f64>,
    reference: Option<&crate::data::traj::Failure>,
    floor: f64,
    min_order: f64,
) -> L3 {
    let pts: Vec<Point> = rungs.iter().map(|r| point(r, floor)).collect();
    let (outcome, order) = ladder::judge(&pts, min_order);
    let above = pts.iter().filter(|p| !p.within).count();
    let finest_component = rungs.last().and_then(|r| r.component.clone());
    let (pass, unresolved, note) = if let Some(f) = reference {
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
    L3 { rungs, order, min_order, floor, pass, unresolved, engine_difference, component: if pass { None } else { finest_component }, note }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run's ladder as `L3Rungs` gives it: the data file's [4h, 2h, h] with h = 1 the run's
    /// own (taken first), then 4h, 2h; no finer rung.
    fn ladder(min_order: f64) -> (Vec<f64>, Ladder) {
        (vec![4.0, 2.0, 1.0], Ladder { by_cost: vec![2, 0, 1], declared: 3, floor: 1e-9, min_order })
    }

    /// The rungs an engine of error `engine(h)` gives against a stage whose truth is `gap` from
    /// the engine's limit, and L3's verdict on them.
    fn run(engine: impl Fn(f64) -> f64, gap: f64, min_order: f64) -> (L3, usize) {
        let (hs, l) = ladder(min_order);
        let taken = std::cell::Cell::new(0);
        let (rungs, d) = l.climb(
            |i| {
                taken.set(taken.get() + 1);
                Rung { h: hs[i], max_rel_error: engine(hs[i]) + gap, component: Some("x".into()), engine_steps: 0 }
            },
            |f, c| (engine(hs[c]) - engine(hs[f])).abs(),
        );
        (judge(rungs, d, None, 1e-9, min_order), taken.get())
    }

    #[test]
    fn a_sound_engine_converges_at_rk4s_order() {
        let (l3, taken) = run(|h| 1e-5 * h.powi(4), 0.0, 3.5);
        assert!(l3.pass && (l3.order.unwrap() - 4.0).abs() < 0.01, "{l3:?}");
        assert_eq!(taken, 3);
    }

    #[test]
    fn a_stage_beyond_the_engines_remaining_error_is_a_plateau_after_two_rungs() {
        let (l3, taken) = run(|h| 1e-5 * h.powi(4), 0.3, 3.5);
        assert!(!l3.pass && !l3.unresolved && l3.order.unwrap().abs() < 0.01, "{l3:?}");
        assert_eq!(taken, 2, "the third rung is not stepped");
        assert!(matches!(l3.note, Reason::Order { converges: false, order, .. } if order.abs() < 0.01));
    }

    /// An engine-side error of order (an Euler step in place of RK4: error C h) is caught, and
    /// said to be the engine's, not a plateau.
    #[test]
    fn an_engine_of_the_wrong_order_is_caught_and_named() {
        let (l3, taken) = run(|h| 1e-3 * h, 0.0, 3.5);
        assert!(!l3.pass && !l3.unresolved, "{l3:?}");
        assert!((l3.order.unwrap() - 1.0).abs() < 0.01, "{l3:?}");
        assert_eq!(taken, 3);
        assert!(matches!(l3.note, Reason::Order { converges: false, .. }));
    }
}
