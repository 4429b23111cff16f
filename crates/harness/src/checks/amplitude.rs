//! The amplitude ladder: a stage the notes print as an approximation on purpose (linearised,
//! "th is small", products dropped; [`crate::model::system::Approx`]) is judged as one.
//!
//! At the notes' own amplitude such a stage differs from the exact engine by the terms it
//! neglects, so the exact-dynamics tolerances of L1, L2, L3 and the penalty ladder cannot tell
//! it from a wrong equation. What can is the test L3 applies to the timestep, applied to the
//! amplitude: the run is repeated with its deviation from the operating point scaled by
//! eps = 1, 1/2, 1/4, 1/8 and finer ([`crate::sim::run::AMP_EPS`]): the initial state, the L1 sampling
//! box, and the parameters and inputs that drive the deviation (`[amplitude]` in the data
//! file). The operating point is the run's `linearise.x_op`, else the origin; each rung's
//! deviation is measured from the operating motion (eps = 0; lab 4's X = U t is the motion, not
//! a deviation), which is stepped only where it is not steady (`sim::run::steady_motion`). Every rung is an exact engine run at the run's own
//! timestep and grid, shared by all the run's declared stages.
//!
//! At each rung, two relative errors, the worst component of each:
//! - L1: the stage's rate against the engine's at the rung's samples (the same seeded draws,
//!   scaled), over the engine rate's largest deviation from its value at the operating point;
//! - L2: the stage's RK4 trajectory against the rung's engine run, over the engine's largest
//!   deviation from the operating motion, on the ladder's window, the run's first quarter
//!   ([`crate::sim::run::AMP_WINDOW`] says why), the run itself (eps = 1) included.
//!
//! A component within the run's own (exact-dynamics) tolerance counts as exact at that rung. The
//! tolerance's absolute part is set for the run's own amplitude, and what it covers (a
//! penalty's softness, lab 5 no-slip's `l1_abs`) is linear in the deviation: at rung eps it is
//! eps times as large (else a wrong stage's error, which shrinks with eps in absolute terms,
//! would fall under an unscaled floor at the small rungs and pass for exact).
//! A consistent approximation of predicted order p has relative error C eps^p (1 + O(eps));
//! a wrong coefficient leaves an error that does not shrink (order about 0). Per measure:
//! - the order (least squares of ln error over ln eps on the last three rungs outside the exact
//!   tolerance, where there are two or more; [`crate::checks::ladder`]) must reach p - [`MARGIN`];
//! - the smallest rung's error must be within the stage's tolerance there: within the exact
//!   tolerance, or no more than the predicted order less the margin allows from the run's own
//!   amplitude, rel(eps) <= rel(1) eps^(p - MARGIN) (a floor that does not shrink fails here
//!   even where the steep upper rungs carry the fit), except where the slopes still rise toward
//!   the order: the top rungs are then outside the asymptotic range.
//!
//! The ladder takes the rungs 1..1/8 and adds finer ones, to 1/64, while either measure's
//! slopes have not settled ([`crate::checks::ladder`]'s rule); one still climbing below the
//! order at 1/64 leaves the stage `unresolved`.
//!
//! Both measures passing is the verdict `approximates`; else the stage `disagrees` at the
//! level whose measure failed. The error at the run's own amplitude is reported beside it.

use crate::checks::check::{Check, Figure, Finding, StageCx};
use crate::checks::l1_residual::{level1_any, L1Run};
use crate::checks::ladder::{self, Outcome, Point, Shape};
use crate::data::config::Tolerances;
use crate::data::metrics::signal_scale;
use crate::data::results::{AmpRungResult, AmplitudeL, LadderWords, Level, Reason, ResultRow};
use crate::data::traj::Trajectory;
use crate::model::system::ApproxKind;
use crate::sim::run::{amp_window, AMP_BASE, AMP_EPS};

/// The margin on the predicted order. The error C eps^p (1 + c eps) has the local slope
/// p + log2((1 + c eps)/(1 + c eps/2)) between eps and eps/2; over the rungs 1..1/8 the
/// least-squares slope stays within 0.5 of p while the next term is below about 60 % of the
/// leading one at the run's amplitude (|c| < 0.6), and a wrong coefficient gives about 0. It is
/// L3's margin on RK4's order 4 (`l3_min_order` 3.5) for the same reason.
pub const MARGIN: f64 = 0.5;

/// The amplitude ladder (module doc).
pub struct AmplitudeLadder;

impl Check for AmplitudeLadder {
    fn name(&self) -> &'static str {
        "amplitude"
    }
    fn stage(&self, cx: &StageCx, row: &mut ResultRow) -> Finding {
        let Some(approx) = cx.stage.approx else { return Finding::Skipped };
        let c = cx.run;
        let (Some(plan), Some(sims)) = (c.prepared.amp.as_ref(), c.sim.amp.as_ref()) else {
            return Finding::Unjudged(Reason::NoLadder);
        };
        if c.engine_traj().failure.is_some() {
            return Finding::Skipped;
        }
        let op_rung = match sims.get(0) {
            Ok(s) => s,
            Err(e) => return Finding::NotComparable(Reason::RungEngineFailed { eps: 0.0, time: 0.0, message: e.to_string() }),
        };
        if let Some(f) = &op_rung.traj.failure {
            return Finding::NotComparable(Reason::RungEngineFailed { eps: 0.0, time: f.time, message: f.message.clone() });
        }
        let offset = match &op_rung.rate {
            Some(Ok(o)) => &o[..],
            Some(Err(e)) => return Finding::NotComparable(Reason::OperatingPoint(e.clone())),
            None => &[][..],
        };
        let op = &op_rung.traj;
        let window = amp_window(&c.grid);
        let points = window.n + 1;
        let p = approx.order;
        let least = p - MARGIN;
        let mut rungs: Vec<AmpRungResult> = vec![];
        let mut amplitude = vec![];
        // The first four rungs always; finer ones while either measure's order is still open
        // (crate::checks::ladder), up to the plan's last.
        for (k, eps) in AMP_EPS.iter().enumerate().take(sims.len()) {
            if k >= AMP_BASE {
                let open = |f: fn(&AmpRungResult) -> Point| ladder::wants_more(&rungs.iter().map(f).collect::<Vec<_>>(), least);
                if !open(l1_point) && !open(l2_point) {
                    break;
                }
            }
            // k = 0 is the run itself; rung k of the plan (0 is the operating motion) is eps k.
            let (l1, l2) = if k == 0 {
                let run = L1Run { offset, ..L1Run::of(c) };
                let l2 = l2_rung(&c.names, &cx.hand.rk4, c.engine_traj(), op, c.tol, *eps, points);
                (level1_any(&run, &*cx.stage.f, c.sim.l1.curve(cx.index)), l2)
            } else {
                let r = &plan.rungs[k];
                let s = match sims.get(k) {
                    Ok(s) => s,
                    Err(e) => return Finding::NotComparable(Reason::RungEngineFailed { eps: *eps, time: 0.0, message: e.to_string() }),
                };
                if let Some(f) = &s.traj.failure {
                    return Finding::NotComparable(Reason::RungEngineFailed { eps: *eps, time: f.time, message: f.message.clone() });
                }
                let run = L1Run { waves: &r.waves, sampling: &r.sampling, x0: &r.y0, shared: &s.l1, offset, ..L1Run::of(c) };
                let stages = r.bound.as_ref().map(|b| b.stages());
                let st = match &stages {
                    Some(v) => &v[cx.index],
                    None => cx.stage,
                };
                let h = s.hands[cx.index].as_ref().expect("integrated by the simulation for every declared stage");
                (level1_any(&run, &*st.f, s.l1.curve(cx.index)), l2_rung(&c.names, &h.rk4, &s.traj, op, c.tol, *eps, points))
            };
            if let Some(f) = &l1.engine_error {
                return Finding::NotComparable(Reason::RungEngineFailed { eps: *eps, time: f.time, message: f.message.clone() });
            }
            let shrink = (1.0 - eps) * c.tol.l1_abs.value;
            let (l1_rel, l1_component, l1_within) = worst(
                l1.components
                    .iter()
                    .zip(&l1.deviation)
                    .map(|(e, d)| (e.component.as_str(), e.max_abs, *d, e.max_abs <= e.tolerance - shrink)),
                l1.error.is_none(),
            );
            if k == 0 {
                let units = c.layout.run_units(c.run).expect("checked in prepare");
                amplitude = c.names.iter().zip(&l2.deviation).zip(units).map(|((n, d), u)| (n.clone(), *d, u)).collect();
            }
            let (l2_rel, l2_component, l2_within) = (l2.rel, l2.component, l2.within);
            rungs.push(AmpRungResult { eps: *eps, l1_rel, l1_component, l1_within, l2_rel, l2_component, l2_within });
        }
        let l1 = judge_ladder(&rungs.iter().map(|r| (r.eps, r.l1_rel, r.l1_within)).collect::<Vec<_>>(), p);
        let l2 = judge_ladder(&rungs.iter().map(|r| (r.eps, r.l2_rel, r.l2_within)).collect::<Vec<_>>(), p);
        let approximation = match approx.kind {
            ApproxKind::Linear => "linear".to_string(),
            ApproxKind::SmallIn(names) => format!("small in {}", names.join(", ")),
            ApproxKind::ProductsDropped => "products dropped".to_string(),
        };
        // Small-angle components first in the amplitude (the reports show the first two).
        if let ApproxKind::SmallIn(names) = approx.kind {
            amplitude.sort_by_key(|(n, _, _)| !names.contains(&n.as_str()));
        }
        let pass = l1.pass && l2.pass;
        let note = Reason::Amplitude {
            error: None,
            approximation: approximation.clone(),
            order: p,
            margin: MARGIN,
            l1: l1.words.clone(),
            l2: l2.words.clone(),
            pass,
        };
        let last = rungs.last().expect("four rungs");
        // A stage that cannot be evaluated says so first: that is no approximation's doing.
        let reason = match (&note, row.l1.as_ref().and_then(|l| l.error.as_ref())) {
            (Reason::Amplitude { approximation, order, margin, l1, l2, pass, .. }, Some(e)) => Reason::Amplitude {
                error: Some(Box::new(e.clone())),
                approximation: approximation.clone(),
                order: *order,
                margin: *margin,
                l1: l1.clone(),
                l2: l2.clone(),
                pass: *pass,
            },
            _ => note.clone(),
        };
        // A measure fails only where its order settled below the prediction (or its smallest
        // rung stayed above what the order allows); one still climbing leaves the stage
        // unresolved.
        let failed = |j: &LadderJudgement| !j.pass && !j.unresolved;
        let finding = match (l1.pass, l2.pass) {
            (true, true) => Finding::Approximates,
            _ if failed(&l1) => Finding::Fail { level: Level::L1, component: last.l1_component.clone(), reason: Some(reason) },
            _ if failed(&l2) => Finding::Fail { level: Level::L2, component: last.l2_component.clone(), reason: Some(reason) },
            _ => Finding::Unresolved(reason),
        };
        row.amplitude = Some(AmplitudeL {
            approximation,
            seed_lines: approx.seed_lines.into(),
            predicted_order: p,
            why: approx.why.into(),
            margin: MARGIN,
            scaled: plan.scaled.clone(),
            rungs,
            l1_order: l1.order,
            l2_order: l2.order,
            l1_pass: l1.pass,
            l2_pass: l2.pass,
            pass,
            amplitude,
            note,
        });
        finding
    }
    fn figures(&self, row: &ResultRow, out: &mut Vec<(&'static str, Figure)>) {
        if let Some(a) = &row.amplitude {
            out.push(("amp_l1_order", Figure::Order(a.l1_order)));
            out.push(("amp_l2_order", Figure::Order(a.l2_order)));
        }
    }
}

/// The worst component of one measure at a rung: (relative error, component, all within the
/// exact tolerance). Components outside the tolerance decide; where all are within, the
/// largest relative figure is still reported. `ok` false (the stage could not be evaluated)
/// makes the error infinite.
fn worst<'a>(comps: impl Iterator<Item = (&'a str, f64, f64, bool)>, ok: bool) -> (f64, Option<String>, bool) {
    let comps: Vec<(&str, f64, bool)> = comps.map(|(n, abs, dev, pass)| (n, relative(abs, dev), pass)).collect();
    let within = ok && comps.iter().all(|c| c.2);
    let pick = comps.iter().filter(|c| within || !c.2).max_by(|a, b| a.1.total_cmp(&b.1));
    match (ok, pick) {
        (false, p) => (f64::INFINITY, p.map(|p| p.0.to_string()), false),
        (true, Some(p)) => (p.1, Some(p.0.to_string()), within),
        (true, None) => (0.0, None, within),
    }
}

/// An error over a deviation; an error where nothing deviates is infinite, none at all is 0.
fn relative(abs: f64, dev: f64) -> f64 {
    match (abs, dev) {
        (a, _) if a.is_nan() => f64::INFINITY,
        (0.0, _) => 0.0,
        (a, d) if d > 0.0 => a / d,
        _ => f64::INFINITY,
    }
}

/// L2 at one rung.
struct L2Rung {
    rel: f64,
    component: Option<String>,
    within: bool,
    /// Per component, the engine's largest deviation from the operating motion.
    deviation: Vec<f64>,
}

/// L2 at rung `eps` over the window's first `points` output points: per component the largest
/// error, the exact tolerance (its absolute part scaled by eps, module doc) on the signal's range
/// over the window, and the engine's largest deviation from the operating motion.
fn l2_rung(names: &[String], hand: &Trajectory, eng: &Trajectory, op: &Trajectory, tol: &Tolerances, eps: f64, points: usize) -> L2Rung {
    let m = points.min(hand.len()).min(eng.len()).min(op.len());
    let max = |v: &mut dyn Iterator<Item = f64>| v.fold(0.0, |a: f64, b| if b.is_nan() { f64::INFINITY } else { a.max(b) });
    let mut comps = vec![];
    let mut deviation = vec![];
    for (i, name) in names.iter().enumerate() {
        let err = max(&mut (0..m).map(|k| (hand.state(k)[i] - eng.state(k)[i]).abs()));
        let range = signal_scale((0..m).map(|k| eng.state(k)[i]), 0.0);
        let dev = max(&mut (0..m).map(|k| (eng.state(k)[i] - op.state(k)[i]).abs()));
        comps.push((name.as_str(), err, dev, err <= eps * tol.l2_abs.value + tol.l2_rel.value * range));
        deviation.push(dev);
    }
    let complete = hand.failure.is_none() && m == points;
    let (rel, component, within) = worst(comps.into_iter(), complete);
    L2Rung { rel, component, within, deviation }
}

/// One measure over the rungs.
#[derive(Debug)]
pub struct LadderJudgement {
    pub order: Option<f64>,
    pub pass: bool,
    /// Still climbing at the ladder's last rung ([`crate::checks::ladder`]).
    pub unresolved: bool,
    pub words: LadderWords,
}

/// A rung's L1 and L2 measures as ladder points.
fn l1_point(r: &AmpRungResult) -> Point {
    Point { x: r.eps, err: r.l1_rel, within: r.l1_within }
}
fn l2_point(r: &AmpRungResult) -> Point {
    Point { x: r.eps, err: r.l2_rel, within: r.l2_within }
}

/// Judges one measure's rungs `(eps, relative error, within the exact tolerance)`, largest eps
/// first, against the predicted order `p`: [`crate::checks::ladder`]'s rule with the least order
/// p - [`MARGIN`], and the smallest rung within what that order allows from the run's own
/// amplitude (module doc). A ladder still climbing at its last rung is unresolved, whatever its
/// smallest rung shows.
pub fn judge_ladder(rungs: &[(f64, f64, bool)], p: f64) -> LadderJudgement {
    let pts: Vec<Point> = rungs.iter().map(|r| Point { x: r.0, err: r.1, within: r.2 }).collect();
    let (outcome, order) = ladder::judge(&pts, p - MARGIN);
    let outside = rungs.iter().filter(|r| !r.2).count();
    let (first, last) = (rungs.first().copied().unwrap_or((1.0, 0.0, true)), rungs.last().copied().unwrap_or((1.0, 0.0, true)));
    let allowed = first.1 * (last.0 / first.0).powf(p - MARGIN);
    // Slopes still rising toward the order: the top rungs are outside the asymptotic range, and
    // the run's own amplitude is no reference for the smallest.
    let rising = ladder::shape(&pts) == Shape::Rising;
    let smallest_ok = last.2 || last.1 <= allowed || rising;
    let unresolved = outcome == Outcome::Unresolved;
    let words = LadderWords {
        figures: rungs.iter().map(|r| (r.1, r.2)).collect(),
        order,
        within: outside < 2,
        smallest: (!smallest_ok && !unresolved).then_some((last.1, allowed)),
        slopes: ladder::slopes(&pts),
        unresolved,
    };
    LadderJudgement { order, pass: outcome == Outcome::Pass && smallest_ok, unresolved, words }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rungs(f: impl Fn(f64) -> f64) -> Vec<(f64, f64, bool)> {
        AMP_EPS[..AMP_BASE].iter().map(|e| (*e, f(*e), false)).collect()
    }

    #[test]
    fn a_consistent_approximation_reaches_its_order() {
        // C eps^2 (1 + 0.3 eps): the next term 30 % of the leading one.
        let j = judge_ladder(&rungs(|e| 0.2 * e * e * (1.0 + 0.3 * e)), 2.0);
        assert!(j.pass, "{j:?}");
        assert!((j.order.unwrap() - 2.0).abs() < 0.25, "{j:?}");
        let j = judge_ladder(&rungs(|e| 0.05 * e), 1.0);
        assert!(j.pass && (j.order.unwrap() - 1.0).abs() < 1e-9, "{j:?}");
    }

    #[test]
    fn a_wrong_coefficient_does_not_shrink() {
        let j = judge_ladder(&rungs(|e| 0.35 + 0.01 * e * e), 2.0);
        assert!(!j.pass && j.order.unwrap().abs() < 0.1, "{j:?}");
        // A floor under a steep top: the fit alone could pass, the smallest rung does not.
        let j = judge_ladder(&[(1.0, 1.0, false), (0.5, 0.2, false), (0.25, 0.06, false), (0.125, 0.05, false)], 2.0);
        assert!(!j.pass, "{j:?}");
    }

    #[test]
    fn errors_that_fall_within_the_exact_tolerance_pass() {
        let j = judge_ladder(&[(1.0, 2e-3, false), (0.5, 1e-4, true), (0.25, 1e-5, true), (0.125, 1e-6, true)], 2.0);
        assert!(j.pass && j.order.is_none(), "{j:?}");
        // Exact on every rung: nothing to fit, and nothing wrong.
        let j = judge_ladder(&[(1.0, 1e-12, true), (0.5, 1e-12, true), (0.25, 1e-12, true), (0.125, 1e-12, true)], 1.0);
        assert!(j.pass, "{j:?}");
        // An error that grows as the amplitude shrinks is not an approximation.
        let j = judge_ladder(&[(1.0, 1e-12, true), (0.5, 1e-12, true), (0.25, 1e-12, true), (0.125, 1e-3, false)], 1.0);
        assert!(!j.pass, "{j:?}");
        assert!(!judge_ladder(&rungs(|_| f64::INFINITY), 1.0).pass);
    }

    #[test]
    fn relative_errors_of_nothing_and_of_no_deviation() {
        assert_eq!(relative(0.0, 0.0), 0.0);
        assert_eq!(relative(1.0, 0.0), f64::INFINITY);
        assert_eq!(relative(f64::NAN, 1.0), f64::INFINITY);
        assert_eq!(relative(1.0, 4.0), 0.25);
    }
}
