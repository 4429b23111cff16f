//! The ladder in a penalty parameter (DESIGN "L3 ... and, for penalty models, of penalty
//! stiffness").
//!
//! Where the MJCF cannot express a constraint (a nonholonomic no-side-slip axle), a stiff force
//! stands in for it: a damper of coefficient c on the constraint's velocity. The penalty model
//! tends to the constrained one as c grows, with a distance that shrinks like (1/c)^p. The ladder
//! repeats the engine run with the penalty parameters set to each rung value (at a timestep of
//! the rung's own, inside RK4's stability bound for its fast mode), measures each run's largest
//! distance to the stage's reference (the constrained model the notes derive), relative to the
//! run's own signal ranges as L3 does, and fits p by least squares on (ln 1/c, ln distance). A
//! stage that describes the constrained dynamics shows the penalty's order; one that does not
//! shows a plateau (p near 0) at its own error.

use crate::checks::check::{Check, Figure, Finding, StageCx};
use crate::data::config::PenaltyLadder as Ladder;
use crate::data::metrics::fit_order;
use crate::data::results::{Level, PenaltyL, PenaltyRung, Reason, ResultRow};
use crate::data::traj::{rung_distance, Grid, Trajectory};

/// The penalty ladder (module doc): runs with a `penalty` section. It fails at level L3, the
/// ladder of the model beside the ladder of the timestep.
pub struct PenaltyLadder;

impl Check for PenaltyLadder {
    fn exact_dynamics_only(&self) -> bool {
        true
    }
    fn name(&self) -> &'static str {
        "penalty"
    }
    fn stage(&self, cx: &StageCx, row: &mut ResultRow) -> Finding {
        let c = cx.run;
        let (Some(l), Some(runs)) = (&c.run.penalty, &c.sim.penalty) else { return Finding::Skipped };
        let p = judge(l, &c.names, &cx.hand.truth, &runs.trajs, &c.engine_traj().scales());
        let finding = match p.pass {
            true => Finding::Pass,
            false => Finding::Fail { level: Level::L3, component: p.component.clone(), reason: Some(p.note.clone()) },
        };
        row.penalty = Some(p);
        finding
    }
    fn figures(&self, row: &ResultRow, out: &mut Vec<(&'static str, Figure)>) {
        if let Some(p) = &row.penalty {
            out.push(("penalty_order", Figure::Order(p.order)));
        }
    }
}

/// Checks a ladder's shape against its run's grid (the part that needs no model).
pub fn check(l: &Ladder, grid: &Grid) -> Result<(), String> {
    if l.params.is_empty() {
        return Err("penalty.params is empty".into());
    }
    if l.values.len() < 2 || l.values.len() != l.timesteps.len() {
        return Err("penalty needs at least two values and one timestep per value".into());
    }
    if l.values.iter().any(|v| !(v.is_finite() && *v > 0.0)) || l.values.windows(2).any(|w| w[1] <= w[0]) {
        return Err("penalty.values must be positive and increasing".into());
    }
    if l.timesteps.iter().any(|h| !(h.is_finite() && *h > 0.0)) {
        return Err("penalty.timesteps must be positive".into());
    }
    Grid::with_dt(grid.t_end(), &l.timesteps, grid.dt).map(|_| ()).map_err(|e| format!("penalty: {e}"))
}

/// Judges a stage's reference against the rungs' engine runs.
pub fn judge(l: &Ladder, names: &[String], refr: &Trajectory, trajs: &[Trajectory], scales: &[f64]) -> PenaltyL {
    let rungs: Vec<PenaltyRung> = l
        .values
        .iter()
        .zip(&l.timesteps)
        .zip(trajs)
        .map(|((v, h), t)| {
            let (max_rel_error, component) = rung_distance(names, t, refr, scales);
            PenaltyRung { value: *v, timestep: *h, max_rel_error, component, engine_steps: t.steps }
        })
        .collect();
    let inv: Vec<f64> = rungs.iter().map(|r| 1.0 / r.value).collect();
    let errs: Vec<f64> = rungs.iter().map(|r| r.max_rel_error).collect();
    let order = fit_order(&inv, &errs);
    let min_order = l.min_order.value;
    let (pass, note) = if rungs.iter().any(|r| !r.max_rel_error.is_finite()) {
        (false, Reason::PenaltyIncomplete)
    } else {
        match order {
            None => (false, Reason::PenaltyNoOrder),
            Some(p) => {
                let pass = p >= min_order;
                (pass, Reason::PenaltyOrder { order: p, params: l.params.clone(), least: min_order, pass })
            }
        }
    };
    let component = if pass { None } else { rungs.last().and_then(|r| r.component.clone()) };
    PenaltyL { params: l.params.clone(), rungs, order, min_order, prediction: l.min_order.why.clone(), pass, component, note }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::config::Tol;

    fn traj(f: impl Fn(f64) -> f64) -> Trajectory {
        let mut t = Trajectory::with_capacity(1, 101);
        for k in 0..=100 {
            let x = k as f64 * 0.01;
            t.push(x, &[f(x)]);
        }
        t
    }

    fn ladder() -> Ladder {
        Ladder {
            params: vec!["c".into()],
            values: vec![1e3, 1e4, 1e5],
            timesteps: vec![1e-3; 3],
            min_order: Tol { value: 0.9, why: "test".into() },
            why: "test".into(),
        }
    }

    /// A synthetic penalty model: x_c(t) = exp(s_c t) with s_c = s (1 - k/c), the constrained
    /// model exp(s t). The distance is ~ s t k/c: order 1 in 1/c.
    #[test]
    fn first_order_penalty_bias_fits_order_one() {
        let s = 0.8;
        let refr = traj(|t| (s * t).exp());
        let l = ladder();
        let trajs: Vec<Trajectory> = l.values.iter().map(|c| traj(move |t| (s * (1.0 - 7.7 / c) * t).exp())).collect();
        let r = judge(&l, &["r".into()], &refr, &trajs, &[1.0]);
        let p = r.order.unwrap();
        assert!((p - 1.0).abs() < 0.01, "{p}");
        assert!(r.pass && r.prediction == "test");
    }

    /// A stage with other dynamics: the distance plateaus at the stage's own error.
    #[test]
    fn plateau_fails() {
        let refr = traj(|t| (0.5 * t).exp());
        let l = ladder();
        let trajs: Vec<Trajectory> = l.values.iter().map(|c| traj(move |t| (0.8 * (1.0 - 7.7 / c) * t).exp())).collect();
        let r = judge(&l, &["r".into()], &refr, &trajs, &[1.0]);
        assert!(r.order.unwrap().abs() < 0.05 && !r.pass && r.component.as_deref() == Some("r"));
    }

    /// A run that ends at a stop event: a rung that stops one output point before the reference
    /// (the event between two points, on either side) is compared on the points both have; a
    /// rung that stops at another event, or none, did not complete.
    #[test]
    fn a_shared_stop_event_compares_the_common_points() {
        let s = 0.8;
        let mut refr = traj(|t| (s * t).exp());
        refr.stop = Some((1.0, "ev"));
        let l = ladder();
        let mut trajs: Vec<Trajectory> = l
            .values
            .iter()
            .map(|c| {
                let full = traj(move |t| (s * (1.0 - 7.7 / c) * t).exp());
                let mut t = Trajectory::with_capacity(1, 100);
                for k in 0..100 {
                    t.push(full.t[k], full.state(k));
                }
                t.stop = Some((0.995, "ev"));
                t
            })
            .collect();
        let r = judge(&l, &["r".into()], &refr, &trajs, &[1.0]);
        assert!(r.pass && (r.order.unwrap() - 1.0).abs() < 0.01, "{r:?}");
        trajs[1].stop = Some((0.995, "other"));
        let r = judge(&l, &["r".into()], &refr, &trajs, &[1.0]);
        assert!(!r.pass && r.rungs[1].max_rel_error.is_infinite(), "{r:?}");
    }

    #[test]
    fn rung_table_names_a_missing_parameter() {
        let t: crate::data::config::ParamTable = toml::from_str("c = 1.0\nm = 2.0").unwrap();
        assert_eq!(crate::data::config::override_params(&t, [("c", 5.0)]).unwrap()["c"].as_float(), Some(5.0));
        assert!(crate::data::config::override_params(&t, [("kv", 5.0)]).unwrap_err().contains("kv"));
    }
}
