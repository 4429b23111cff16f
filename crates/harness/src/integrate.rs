//! The hand side's integrators: fixed-step RK4 (the exact discrete counterpart of MuJoCo's RK4,
//! inputs evaluated at the same stage times) and a DOP853 reference with dense output.

use crate::config::Waveform;
use crate::forms::{EvalError, StageFn};
use crate::system::MAX_X;
use crate::traj::{Failure, Grid, Side, Trajectory};
use nalgebra::SVector;
use std::cell::Cell;

/// Inputs by index, evaluated at time t into a fixed buffer.
pub fn inputs_at(w: &[Waveform], t: f64, u: &mut [f64]) {
    for (ui, wi) in u.iter_mut().zip(w) {
        *ui = wi.at(t);
    }
}

/// A stop event check on the canonical state `[q, q']`.
pub type StopFn<'a> = &'a (dyn Fn(&[f64]) -> Option<&'static str> + Sync);

/// Classical RK4 at step h, recording on `grid`; the input is evaluated at each stage time, as
/// MuJoCo's control callback is.
pub fn rk4(f: &dyn StageFn, w: &[Waveform], y0: &[f64], grid: &Grid, h: f64, stop: StopFn) -> Trajectory {
    let nx = y0.len();
    let mut traj = Trajectory::with_capacity(nx, grid.len());
    let mut y = [0.0; MAX_X];
    y[..nx].copy_from_slice(y0);
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = ([0.0; MAX_X], [0.0; MAX_X], [0.0; MAX_X], [0.0; MAX_X], [0.0; MAX_X]);
    let mut u = [0.0; 8];
    let u = &mut u[..w.len()];
    traj.push(0.0, &y[..nx]);
    let per = grid.steps_per_point(h);
    let nsteps = per * (grid.len() - 1);
    let fail = |t: f64, e: EvalError| Failure { side: Side::Hand, time: t, message: e.to_string() };
    for step in 0..nsteps {
        let t = step as f64 * h;
        let mut stage = |ts: f64, ys: &[f64], k: &mut [f64]| -> Result<(), EvalError> {
            inputs_at(w, ts, u);
            f.eval(ts, ys, u, k)
        };
        let r = (|| {
            stage(t, &y[..nx], &mut k1[..nx])?;
            for i in 0..nx {
                tmp[i] = y[i] + 0.5 * h * k1[i];
            }
            stage(t + 0.5 * h, &tmp[..nx], &mut k2[..nx])?;
            for i in 0..nx {
                tmp[i] = y[i] + 0.5 * h * k2[i];
            }
            stage(t + 0.5 * h, &tmp[..nx], &mut k3[..nx])?;
            for i in 0..nx {
                tmp[i] = y[i] + h * k3[i];
            }
            stage(t + h, &tmp[..nx], &mut k4[..nx])
        })();
        if let Err(e) = r {
            traj.failure = Some(fail(t, e));
            return traj;
        }
        for i in 0..nx {
            y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        let tn = (step + 1) as f64 * h;
        traj.steps += 1;
        if let Some(component) = y[..nx].iter().position(|v| !v.is_finite()) {
            traj.failure = Some(fail(tn, EvalError::NonFinite { component }));
            return traj;
        }
        if (step + 1) % per == 0 {
            traj.push(tn, &y[..nx]);
        }
        if let Some(ev) = stop(&y[..nx]) {
            traj.stop = Some((tn, ev));
            return traj;
        }
    }
    traj
}

type V = SVector<f64, MAX_X>;

struct Rhs<'a> {
    f: &'a dyn StageFn,
    w: &'a [Waveform],
    nx: usize,
    err: Cell<Option<(f64, EvalError)>>,
}

/// The solver owns its system, so it gets a reference and the error stays readable here.
struct RhsRef<'a, 'b>(&'b Rhs<'a>);

impl ode_solvers::System<f64, V> for RhsRef<'_, '_> {
    fn system(&self, t: f64, y: &V, dy: &mut V) {
        let s = self.0;
        let mut u = [0.0; 8];
        let u = &mut u[..s.w.len()];
        inputs_at(s.w, t, u);
        if let Err(e) = s.f.eval(t, &y.as_slice()[..s.nx], u, &mut dy.as_mut_slice()[..s.nx]) {
            let first = s.err.take().unwrap_or((t, e));
            s.err.set(Some(first));
            dy.fill(f64::NAN);
        }
    }
}

/// Tolerances of the reference: far below the smallest L3 rung error the ladders measure, and
/// above DOP853's own round-off limit (about 1e-14 relative in double precision).
pub const REF_RTOL: f64 = 1e-12;
pub const REF_ATOL: f64 = 1e-12;

/// The DOP853 reference of a stage on `grid` (dense output, order 7 interpolation), stopped
/// at the first grid point where the stop event holds.
pub fn reference(f: &dyn StageFn, w: &[Waveform], y0: &[f64], grid: &Grid, stop: StopFn) -> Trajectory {
    let nx = y0.len();
    let mut yv = V::zeros();
    yv.as_mut_slice()[..nx].copy_from_slice(y0);
    let rhs = Rhs { f, w, nx, err: Cell::new(None) };
    let t_end = grid.t_end();
    let mut solver = ode_solvers::Dop853::from_param(
        RhsRef(&rhs),
        0.0,
        t_end,
        grid.dt,
        yv,
        REF_RTOL,
        REF_ATOL,
        0.9,
        0.0,
        0.333,
        6.0,
        t_end,
        0.0,
        u32::MAX,
        u32::MAX, // stiffness detection off: a stiff spring here is oscillatory, not stiff
        ode_solvers::dop_shared::OutputType::Dense,
    );
    let res = solver.integrate();
    let mut traj = Trajectory::with_capacity(nx, grid.len());
    if let Ok(stats) = &res {
        traj.steps = stats.accepted_steps as u64;
    }
    let (ts, ys) = solver.results().get();
    for (k, (t, y)) in ts.iter().zip(ys).enumerate() {
        if k >= grid.len() {
            break;
        }
        let ys = &y.as_slice()[..nx];
        if ys.iter().any(|v| !v.is_finite()) {
            break;
        }
        debug_assert!((t - grid.time(k)).abs() < 1e-9 * grid.t_end());
        traj.push(grid.time(k), ys);
        if k > 0 {
            if let Some(ev) = stop(ys) {
                traj.stop = Some((grid.time(k), ev));
                break;
            }
        }
    }
    drop(solver);
    if let Some((t, e)) = rhs.err.take() {
        traj.failure = Some(Failure { side: Side::Hand, time: t, message: e.to_string() });
    } else if let Err(e) = res {
        traj.failure = Some(Failure { side: Side::Hand, time: traj.last_time(), message: format!("DOP853: {e}") });
    } else if traj.stop.is_none() && traj.len() < grid.len() {
        traj.failure = Some(Failure {
            side: Side::Hand,
            time: traj.last_time(),
            message: "reference stopped early (non-finite state)".into(),
        });
    }
    traj
}
