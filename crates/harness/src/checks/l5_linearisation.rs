//! L5, linearisation: eigenvalues of the hand stage's linearisation against the engine's, at an
//! operating point, and the growth rate along the trajectories.
//!
//! - Engine: `mjd_transitionFD` (centred differences, the wrapper restores `d->time`, which 2.2.2
//!   does not) at the operating point mapped into `qpos/qvel` gives the discrete transition matrix
//!   A_d of one step h (the whole engine state, 2 nv + na); each eigenvalue is mapped to continuous
//!   time by lambda_c = ln(lambda_d) / h (principal complex logarithm). The engine has modes the
//!   notes' state does not hold (positions the notes drop, a penalty's fast mode, symmetry modes
//!   at 0): they are reported, unmatched.
//! - Hand: the stage's Jacobian dF/dx at the operating point by central differences (first- and
//!   second-order forms, on the state the stage integrates); for a closed form, its flow map over
//!   one step h, differentiated in x(0) and mapped as the engine's (ln(.)/h).
//! - Matching, one to one: repeatedly the (hand, engine) pair with the smallest |lambda_h -
//!   lambda_e| among the unmatched is taken (greedy on the global nearest pair; deterministic,
//!   ties broken by order). Each match is judged on |lambda_h - lambda_e| / |lambda_h| against
//!   the run's tolerance; the largest real part of the hand set and of its matched engine set
//!   must have the same sign (stable or unstable).
//! - Growth: the least-squares slope of ln|x_k(t)| over t in [t_from, T] on the engine's run
//!   and on the stage's reference. For a motion dominated by one real mode x_k ~ A e^{s t} + fast
//!   decaying terms, the slope is s once the fast terms have decayed (t_from after the initial
//!   layer); it is compared with the stage's own largest real part.
//!
//! A stage is judged against the engine only. The eigenvalues the notes print are the
//! printed-results check's ([`crate::checks::printed`]), each a result of its own.

use crate::checks::check::{Check, Figure, Finding, StageCx};
use crate::data::config::{block_indices, Linearise};
use crate::data::results::{Eig, EigMatch, EngineL5, Growth, L5Note, Level, Reason, ResultRow, L5};
use crate::data::traj::Trajectory;
use crate::math::{c, match_eigenvalues};
use crate::model::forms::StageFn;
use crate::sim::linearise::{hand_side, hand_side_block};

/// L5 (module doc): runs with a `linearise` section.
pub struct L5Linearisation;

impl Check for L5Linearisation {
    fn name(&self) -> &'static str {
        "L5"
    }
    fn stage(&self, cx: &StageCx, row: &mut ResultRow) -> Finding {
        let c = cx.run;
        let (Some(l), Some((x_op, engine))) = (&c.run.linearise, &c.sim.l5) else { return Finding::Skipped };
        let c5 = L5Inputs { cfg: l, names: &c.names, x_op, engine, eng_traj: c.engine_traj() };
        // With L5 parameters of its own, the stage bound to them.
        let f = c.sim.l5_stages.as_ref().map(|s| &*s[cx.index].f).unwrap_or(&*cx.stage.f);
        let l5 = judge(&c5, f, &cx.hand.truth);
        let finding = match l5.pass {
            true => Finding::Pass,
            false => Finding::Fail {
                level: Level::L5,
                component: l5.growth.as_ref().map(|g| g.component.clone()).or_else(|| Some("eigenvalues".into())),
                reason: Some(l5.note.clone()),
            },
        };
        row.l5 = Some(l5);
        finding
    }
    fn figures(&self, row: &ResultRow, out: &mut Vec<(&'static str, Figure)>) {
        if let Some(l) = &row.l5 {
            // The worst eigenvalue match and growth rate, each over its tolerance.
            let m = l.matches.iter().map(|m| m.rel_error / l.tolerance);
            let g = l.growth.iter().map(|g| g.rel_error / g.tolerance);
            let u = m.chain(g).map(|u| if u.is_nan() { f64::MAX } else { u.min(f64::MAX) }).reduce(f64::max);
            out.push(("l5_usage", Figure::Usage(u)));
        }
    }
}

fn rel(a: Eig, b: Eig) -> f64 {
    let d = (c(a) - c(b)).norm();
    let s = c(a).norm();
    if s > 0.0 {
        d / s
    } else {
        d
    }
}

/// Least-squares slope of ln|x| against t over the points with t >= t_from and x != 0.
pub fn growth_rate(t: &[f64], x: &[f64], t_from: f64) -> Option<f64> {
    let pts: Vec<(f64, f64)> =
        t.iter().zip(x).filter(|(t, x)| **t >= t_from && **x != 0.0 && x.is_finite()).map(|(t, x)| (*t, x.abs().ln())).collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let mt = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let stt: f64 = pts.iter().map(|p| (p.0 - mt).powi(2)).sum();
    let sty: f64 = pts.iter().map(|p| (p.0 - mt) * (p.1 - my)).sum();
    (stt > 0.0).then(|| sty / stt)
}

/// What the judgement of one stage needs.
pub struct L5Inputs<'a> {
    pub cfg: &'a Linearise,
    pub names: &'a [String],
    pub x_op: &'a [f64],
    pub engine: &'a EngineL5,
    pub eng_traj: &'a Trajectory,
}

/// L5 of one stage (module doc).
pub fn judge(c5: &L5Inputs, f: &dyn StageFn, refr: &Trajectory) -> L5 {
    let tol = c5.cfg.tolerance.value;
    let abs_floor = c5.cfg.abs.as_ref().map(|t| t.value);
    let mut notes = vec![];
    let hand = match &c5.cfg.block {
        Some(b) => block_indices(b, c5.names).and_then(|k| hand_side_block(f, c5.x_op, c5.cfg.eps, &k)),
        None => hand_side(f, c5.x_op, c5.cfg.eps, c5.engine.timestep),
    };
    let hand = match hand {
        Ok(h) => h,
        Err(e) => {
            notes.push(L5Note::NotLinearised(e));
            vec![]
        }
    };
    let eng = &c5.engine.eigenvalues;
    let matches: Vec<EigMatch> = match_eigenvalues(&hand, eng)
        .into_iter()
        .map(|(i, j)| {
            let r = rel(hand[i], eng[j]);
            let near = abs_floor.is_some_and(|a| (c(hand[i]) - c(eng[j])).norm() <= a);
            EigMatch { hand: hand[i], engine: eng[j], rel_error: r, pass: r <= tol || near }
        })
        .collect();
    let maxre = |v: &mut dyn Iterator<Item = f64>| v.fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))));
    let hand_max_re = maxre(&mut hand.iter().map(|e| e[0]));
    let engine_matched_max_re = maxre(&mut matches.iter().map(|m| m.engine[0]));
    let sign_agrees = match (hand_max_re, engine_matched_max_re) {
        (Some(a), Some(b)) if abs_floor.is_some_and(|f| a.abs() <= f && b.abs() <= f) => true,
        (Some(a), Some(b)) => a.signum() == b.signum(),
        _ => true,
    };
    let growth = c5.cfg.growth.as_ref().and_then(|g| {
        let k = c5.names.iter().position(|n| *n == g.component)?;
        let col = |t: &Trajectory| (0..t.len()).map(|i| t.state(i)[k]).collect::<Vec<f64>>();
        let engine_rate = growth_rate(&c5.eng_traj.t, &col(c5.eng_traj), g.t_from).unwrap_or(f64::NAN);
        let hand_rate = growth_rate(&refr.t, &col(refr), g.t_from).unwrap_or(f64::NAN);
        let expected = hand_max_re.unwrap_or(f64::NAN);
        let rel_error = ((engine_rate - expected) / expected).abs();
        let tolerance = g.tolerance.value;
        Some(Growth {
            component: g.component.clone(),
            t_from: g.t_from,
            engine_rate,
            hand_rate,
            expected,
            rel_error,
            tolerance,
            pass: rel_error <= tolerance,
        })
    });
    if let Some(e) = &c5.engine.error {
        notes.push(L5Note::TransitionFailed(e.clone()));
    }
    if let Some(m) = matches.iter().find(|m| !m.pass) {
        notes.push(L5Note::Eigenvalue { hand: m.hand, engine: m.engine, rel: m.rel_error, tolerance: tol });
    }
    if !sign_agrees {
        notes.push(L5Note::OtherSign);
    }
    if let Some(g) = growth.as_ref().filter(|g| !g.pass) {
        notes.push(L5Note::Growth {
            component: g.component.clone(),
            engine_rate: g.engine_rate,
            expected: g.expected,
            rel: g.rel_error,
            tolerance: g.tolerance,
        });
    }
    let pass = notes.is_empty();
    if pass {
        notes.push(L5Note::Matched { n: matches.len(), max_re: hand_max_re });
    }
    L5 {
        x_op: c5.names.iter().cloned().zip(c5.x_op.iter().copied()).collect(),
        tolerance: tol,
        hand,
        engine: c5.engine.clone(),
        matches,
        hand_max_re,
        engine_matched_max_re,
        sign_agrees,
        growth,
        pass,
        note: Reason::L5(notes),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{eigenvalues, to_continuous};

    #[test]
    fn eigenvalues_of_a_rotation_and_a_growth() {
        // [[0, -w], [w, 0]] has +-iw; diag(s, -k).
        let e = eigenvalues(&[0.0, -2.0, 2.0, 0.0], 2);
        assert!((e[0][0]).abs() < 1e-14 && (e[0][1] - 2.0).abs() < 1e-14 && (e[1][1] + 2.0).abs() < 1e-14, "{e:?}");
        let e = eigenvalues(&[0.8, 0.0, 0.0, -5.0], 2);
        assert_eq!(e, vec![[0.8, 0.0], [-5.0, 0.0]]);
    }

    #[test]
    fn discrete_to_continuous() {
        let h = 1e-3;
        let d = [[(0.8f64 * h).exp(), 0.0], [(-5.0f64 * h).exp() * (3.0 * h).cos(), (-5.0f64 * h).exp() * (3.0 * h).sin()]];
        let c = to_continuous(&d, h);
        assert!((c[0][0] - 0.8).abs() < 1e-9 && (c[1][0] + 5.0).abs() < 1e-9 && (c[1][1] - 3.0).abs() < 1e-9, "{c:?}");
    }

    #[test]
    fn matching_is_one_to_one_and_nearest() {
        let hand = [[0.84, 0.0], [-1.0, 0.0]];
        let engine = [[0.0, 0.0], [0.0, 0.0], [0.839, 0.0], [-10880.0, 0.0], [-0.9, 0.0]];
        assert_eq!(match_eigenvalues(&hand, &engine), vec![(0, 2), (1, 4)]);
        // Two hand eigenvalues near one engine eigenvalue: the nearer takes it.
        let m = match_eigenvalues(&[[1.0, 0.0], [1.01, 0.0]], &[[1.009, 0.0], [5.0, 0.0]]);
        assert_eq!(m, vec![(0, 1), (1, 0)]);
    }

    #[test]
    fn growth_of_an_exponential_after_a_layer() {
        let t: Vec<f64> = (0..=300).map(|k| k as f64 * 0.01).collect();
        let x: Vec<f64> = t.iter().map(|t| 0.05 * (0.839 * t).exp() - 0.01 * (-1000.0 * t).exp()).collect();
        let s = growth_rate(&t, &x, 0.05).unwrap();
        assert!((s - 0.839).abs() < 1e-12, "{s}");
        let x: Vec<f64> = t.iter().map(|t| -0.25 * (-0.839 * t).exp()).collect();
        assert!((growth_rate(&t, &x, 0.0).unwrap() + 0.839).abs() < 1e-12);
    }
}
