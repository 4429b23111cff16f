//! Threshold sweeps' measurements (judged by [`crate::checks::sweeps`]): one parameter swept
//! across a stability threshold, per point the largest real eigenvalue of a hand stage's
//! linearisation and of the engine's matched to it, then each side's sign switch located by
//! bisection between adjacent points whose signs differ. Every point rebinds the parameter set
//! and loads the engine with it; the bisection is driven by each side's own sign.

use crate::data::config::{block_indices, override_params, ParamTable, SweepConfig, SystemConfig};
use crate::data::results::{Eig, SweepPoint, SweepResult, Threshold};
use crate::math::match_eigenvalues;
use crate::model::layout::StateLayout;
use crate::model::system::DynSystem;
use crate::sim::engine::Engine;
use crate::sim::linearise::{engine_side, hand_side_block};
use std::path::Path;

/// What the simulation measured of a system as a whole, for the checks' system hooks.
#[derive(Default)]
pub struct SystemSim {
    /// Every sweep, in name order, unjudged (`pass` false, `matches_printed` none).
    pub sweeps: Vec<SweepResult>,
}

/// The system's sweeps, measured.
pub fn measure_all(sys: &dyn DynSystem, sc: &SystemConfig, mjcf: &Path) -> SystemSim {
    let timed = |(n, c): (&String, &SweepConfig)| {
        let t = std::time::Instant::now();
        let mut s = measure(sys, sc, n, c, mjcf);
        s.seconds = t.elapsed().as_secs_f64();
        s
    };
    SystemSim { sweeps: sc.sweeps.iter().map(timed).collect() }
}

/// Bisection of a predicate's switch on [lo, hi] (f(lo) != f(hi)) down to width `tol`:
/// returns the final bracket and the number of halvings; errors propagate.
pub fn bisect<E>(mut f: impl FnMut(f64) -> Result<bool, E>, mut lo: f64, mut hi: f64, tol: f64) -> Result<(f64, f64, usize), E> {
    let flo = f(lo)?;
    let mut k = 0;
    while (hi - lo).abs() > tol && k < 200 {
        let mid = 0.5 * (lo + hi);
        if f(mid)? == flo {
            lo = mid;
        } else {
            hi = mid;
        }
        k += 1;
    }
    Ok((lo, hi, k))
}

/// Indices i where the sign switches between point i and i + 1.
pub fn switches(unstable: &[bool]) -> Vec<usize> {
    unstable.windows(2).enumerate().filter(|(_, w)| w[0] != w[1]).map(|(i, _)| i).collect()
}

fn point_table(base: &ParamTable, cfg: &SweepConfig, value: f64) -> Result<ParamTable, String> {
    let set = cfg.set.iter().map(|(k, v)| (k.as_str(), *v));
    override_params(base, set.chain([(cfg.param.as_str(), value)])).map_err(|e| format!("sweep: {e}"))
}

pub fn max_re(v: &[Eig]) -> f64 {
    v.iter().map(|e| e[0]).fold(f64::NEG_INFINITY, f64::max)
}

/// Largest real parts (hand, engine-matched) at one point.
fn evaluate(sys: &dyn DynSystem, sc: &SystemConfig, cfg: &SweepConfig, mjcf: &Path, value: f64) -> Result<(f64, f64), String> {
    let base = sc.params.get(&cfg.params).ok_or_else(|| format!("no parameter set `{}`", cfg.params))?;
    let table = point_table(base, cfg, value)?;
    let bound = sys.bind(&cfg.params, &table).map_err(|m| format!("{} = {value}: {m}", cfg.param))?;
    let names = StateLayout::of(sys.layout()).names();
    let x_op: Vec<f64> =
        names.iter().map(|n| cfg.x_op.get(n).copied().ok_or_else(|| format!("x_op has no value for `{n}`"))).collect::<Result<_, _>>()?;
    let block = block_indices(&cfg.block, &names)?;
    let stages = bound.stages();
    let st = stages.iter().find(|s| s.name == cfg.stage).ok_or_else(|| format!("no stage `{}`", cfg.stage))?;
    let hand = hand_side_block(&*st.f, &x_op, cfg.eps, &block)?;
    let selector = match &cfg.engine_modes {
        Some(name) => {
            let sel = stages.iter().find(|s| s.name == name.as_str()).ok_or_else(|| format!("engine_modes: no stage `{name}`"))?;
            hand_side_block(&*sel.f, &x_op, cfg.eps, &block)?
        }
        None => hand.clone(),
    };
    let engine = Engine::load(sys, &*bound, mjcf, cfg.timestep).map_err(|e| e.to_string())?;
    let e5 = engine_side(&engine, &x_op, cfg.eps);
    if let Some(e) = e5.error {
        return Err(format!("mjd_transitionFD: {e}"));
    }
    Ok((max_re(&hand), max_re(&engine_modes(&selector, &e5.eigenvalues))))
}

/// The engine's eigenvalues matched one to one to the selecting stage's (see
/// `SweepConfig::engine_modes`).
pub fn engine_modes(selector: &[Eig], engine: &[Eig]) -> Vec<Eig> {
    match_eigenvalues(selector, engine).into_iter().map(|(_, j)| engine[j]).collect()
}

/// Measures one sweep (module doc): its points and each side's bracketed thresholds.
pub fn measure(sys: &dyn DynSystem, sc: &SystemConfig, name: &str, cfg: &SweepConfig, mjcf: &Path) -> SweepResult {
    let mut out = SweepResult {
        system: sys.id().into(),
        name: name.into(),
        params: cfg.params.clone(),
        param: cfg.param.clone(),
        unit: cfg.unit.clone(),
        stage: cfg.stage.clone(),
        points: vec![],
        thresholds: vec![],
        printed: cfg.printed.clone(),
        claim: cfg.claim.clone(),
        pass: false,
        error: None,
        seconds: 0.0,
    };
    let res = (|| -> Result<(), String> {
        if cfg.values.len() < 2 || cfg.values.windows(2).any(|w| !(w[1] > w[0])) {
            return Err("values must be at least two, increasing".into());
        }
        if !(cfg.bisect_tol > 0.0) {
            return Err("bisect_tol must be positive".into());
        }
        for v in &cfg.values {
            let (h, e) = evaluate(sys, sc, cfg, mjcf, *v)?;
            out.points.push(SweepPoint { value: *v, hand_max_re: h, engine_max_re: e, hand_unstable: h > 0.0, engine_unstable: e > 0.0 });
        }
        for side in ["hand", "engine"] {
            let signs: Vec<bool> = out.points.iter().map(|p| if side == "hand" { p.hand_unstable } else { p.engine_unstable }).collect();
            for i in switches(&signs) {
                let f = |v: f64| evaluate(sys, sc, cfg, mjcf, v).map(|(h, e)| if side == "hand" { h > 0.0 } else { e > 0.0 });
                let (lo, hi, iterations) = bisect(f, cfg.values[i], cfg.values[i + 1], cfg.bisect_tol)?;
                let value = 0.5 * (lo + hi);
                out.thresholds.push(Threshold { side: side.into(), lo, hi, value, iterations, matches_printed: None });
            }
        }
        Ok(())
    })();
    if let Err(e) = res {
        out.error = Some(e);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bisection_finds_a_known_threshold() {
        let x_star = 0.373_105_2;
        let (lo, hi, k) = bisect::<()>(|x| Ok(x > x_star), 0.0, 1.0, 1e-9).unwrap();
        assert!(lo <= x_star && x_star <= hi && hi - lo <= 1e-9, "[{lo}, {hi}]");
        assert_eq!(k, 30);
        // Decreasing switch (unstable below): the bracket still holds the threshold.
        let (lo, hi, _) = bisect::<()>(|x| Ok(x < x_star), 0.0, 1.0, 1e-9).unwrap();
        assert!(lo <= x_star && x_star <= hi);
        // The critical speed of a linear bicycle model, U* = sqrt(K): sign of the largest real
        // part of det-driven instability, unstable iff U^2 > K.
        let k_crit = 389.52;
        let (lo, hi, _) = bisect::<()>(|u| Ok(u * u > k_crit), 1.0, 40.0, 1e-10).unwrap();
        assert!((0.5 * (lo + hi) - k_crit.sqrt()).abs() < 1e-10);
    }

    /// The engine has a mode at +0.45 that is not the notes' dynamics and its pair at -0.2 +- 2.9i
    /// and a fast mode at -6000. A wrong swept stage (+0.5 +- 3i and a real +0.4) picks the +0.45
    /// mode by its own +0.4: the engine would read unstable. Picked by the correct stage's
    /// eigenvalues (-0.21 +- 2.9i, -5000), the engine's pair and fast mode are read: stable.
    #[test]
    fn engine_modes_are_picked_by_the_selecting_stage() {
        let engine = [[0.45, 0.0], [-0.2, 2.9], [-0.2, -2.9], [-6000.0, 0.0]];
        let wrong = [[0.5, 3.0], [0.5, -3.0], [0.4, 0.0]];
        let right = [[-0.21, 2.9], [-0.21, -2.9], [-5000.0, 0.0]];
        assert!(max_re(&engine_modes(&wrong, &engine)) > 0.0);
        let picked = engine_modes(&right, &engine);
        assert_eq!(picked.len(), 3);
        assert!((max_re(&picked) + 0.2).abs() < 1e-15, "{picked:?}");
    }

    #[test]
    fn sign_switches_are_found_between_points() {
        assert_eq!(switches(&[false, false, true, true, false]), vec![1, 3]);
        assert!(switches(&[false, false]).is_empty());
    }
}
