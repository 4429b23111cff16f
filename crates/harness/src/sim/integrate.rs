//! The hand side's integrators: fixed-step RK4 (the exact discrete counterpart of MuJoCo's RK4,
//! inputs evaluated at the same stage times) and the DOP853 truth with dense output (a tight
//! tolerance: what the stage's equations themselves give, against which L3 measures the engine).

use crate::data::config::Waveform;
use crate::data::traj::{Failure, Grid, Side, Trajectory};
use crate::model::forms::{EvalError, StageFn};
use crate::model::system::{MAX_INPUTS, MAX_X};
use crate::sim::events::{self, StopCheck, MAX_EVENTS};
use nalgebra::SVector;
use std::cell::Cell;

/// Inputs by index, evaluated at time t and state `y = [q, q']` into a fixed buffer.
pub fn inputs_at(w: &[Waveform], t: f64, y: &[f64], u: &mut [f64]) {
    for (ui, wi) in u.iter_mut().zip(w) {
        *ui = wi.at_state(t, y);
    }
}

/// The stop checks on the canonical state `[q, q']`: unlocated, and located events (a plain
/// closure `|y: &[f64]| -> Option<&'static str>` is one with no located events).
pub type StopFn<'a> = &'a dyn StopCheck;

/// One classical RK4 step of y' = f(t, y) from (t, y) over h, in place (y is left as it was if
/// an evaluation fails), leaving the derivative at the step's start in `k1`: the one RK4 of the
/// suite, which [`rk4`] steps every stage with and the tests' own references use.
pub fn rk4_step<E>(
    mut f: impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    t: f64,
    h: f64,
    y: &mut [f64],
    k1: &mut [f64],
) -> Result<(), E> {
    let nx = y.len();
    let (mut k2, mut k3, mut k4, mut tmp) = ([0.0; MAX_X], [0.0; MAX_X], [0.0; MAX_X], [0.0; MAX_X]);
    f(t, y, &mut k1[..nx])?;
    for i in 0..nx {
        tmp[i] = y[i] + 0.5 * h * k1[i];
    }
    f(t + 0.5 * h, &tmp[..nx], &mut k2[..nx])?;
    for i in 0..nx {
        tmp[i] = y[i] + 0.5 * h * k2[i];
    }
    f(t + 0.5 * h, &tmp[..nx], &mut k3[..nx])?;
    for i in 0..nx {
        tmp[i] = y[i] + h * k3[i];
    }
    f(t + h, &tmp[..nx], &mut k4[..nx])?;
    for i in 0..nx {
        y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    Ok(())
}

/// Classical RK4 at step h, recording on `grid`; the input is evaluated at each stage time, as
/// MuJoCo's control callback is.
pub fn rk4(f: &dyn StageFn, w: &[Waveform], y0: &[f64], grid: &Grid, h: f64, stop: StopFn) -> Trajectory {
    let nx = y0.len();
    let mut traj = Trajectory::with_capacity(nx, grid.len());
    let mut y = [0.0; MAX_X];
    y[..nx].copy_from_slice(y0);
    let (mut k1, mut k4) = ([0.0; MAX_X], [0.0; MAX_X]);
    let mut u = [0.0; MAX_INPUTS];
    let u = &mut u[..w.len()];
    traj.push(0.0, &y[..nx]);
    let located = !stop.events().is_empty();
    let (mut g0, mut g1) = ([0.0; MAX_EVENTS], [0.0; MAX_EVENTS]);
    let mut y_prev = [0.0; MAX_X];
    if located {
        events::values(stop, &y[..nx], &mut g0);
    }
    let per = grid.steps_per_point(h);
    let nsteps = per * (grid.len() - 1);
    let fail = |t: f64, e: EvalError| Failure { side: Side::Hand, time: t, message: e.to_string() };
    // The input laws in force (a switch event replaces them from the next step on).
    let mut laws = w;
    let mut done = None;
    for step in 0..nsteps {
        let t = step as f64 * h;
        let mut stage = |ts: f64, ys: &[f64], k: &mut [f64]| -> Result<(), EvalError> {
            inputs_at(laws, ts, ys, u);
            f.eval(ts, ys, u, k)
        };
        if located {
            y_prev[..nx].copy_from_slice(&y[..nx]);
        }
        if let Err(e) = rk4_step(&mut stage, t, h, &mut y[..nx], &mut k1[..nx]) {
            traj.failure = Some(fail(t, e));
            return traj;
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
        if located {
            events::values(stop, &y[..nx], &mut g1);
            if let Some(i) = events::crossed(stop, &g0, &g1, done) {
                // k1 is the derivative at the step's start; one more evaluation gives the end's.
                if let Err(e) = stage(tn, &y[..nx], &mut k4[..nx]) {
                    traj.failure = Some(fail(tn, e));
                    return traj;
                }
                let s = events::locate(stop, i, &y_prev[..nx], &k1[..nx], &y[..nx], &k4[..nx], h);
                let at = Some((t + s * h, stop.events()[i].name));
                match stop.after(i) {
                    Some(next) => {
                        laws = next;
                        done = Some(i);
                        traj.switched = at;
                    }
                    None => {
                        traj.stop = at;
                        return traj;
                    }
                }
            }
            g0 = g1;
        }
        if let Some(ev) = stop.unlocated(&y[..nx]) {
            traj.stop = Some((tn, ev));
            return traj;
        }
    }
    traj
}

/// The reference's state: `[y, t]`, of exactly the stage's size (`N = nx + 1`, dispatched in
/// [`reference_pass`]), so the solver never allocates and its RMS error norm is over the stage's
/// own components: padding would dilute the norm by sqrt(N_pad / N) and loosen the tolerance.
///
/// Time is integrated as a state component (t' = 1) and the solver's own time argument is
/// ignored: ode_solvers 0.6.2's DOP853 tableau has c12 = 0 where Hairer's has c12 = 1, so it
/// evaluates stage 12 at the step's start time, and a time-dependent input converges to a wrong
/// answer (a 3e-6 plateau on the forced cart). Integrated, t is exact at every stage.
type V<const N: usize> = SVector<f64, N>;

struct Rhs<'a> {
    f: &'a dyn StageFn,
    w: &'a [Waveform],
    /// A switch of the input laws at a time: from then on `.1` holds.
    switch: Option<(f64, &'a [Waveform])>,
    nx: usize,
    err: Cell<Option<(f64, EvalError)>>,
    /// The run's timestep, which sets the step budget ([`steps_allowed`]).
    h0: f64,
    accepted: Cell<u64>,
    /// Where the budget ran out.
    crawl: Cell<Option<f64>>,
}

/// The solver owns its system, so it gets a reference and the error stays readable here.
struct RhsRef<'a, 'b>(&'b Rhs<'a>);

impl<const N: usize> ode_solvers::System<f64, V<N>> for RhsRef<'_, '_> {
    fn system(&self, _t_solver: f64, y: &V<N>, dy: &mut V<N>) {
        let s = self.0;
        let t = y[s.nx];
        let mut u = [0.0; MAX_INPUTS];
        let laws = match s.switch {
            Some((ts, after)) if t >= ts => after,
            _ => s.w,
        };
        let u = &mut u[..laws.len()];
        inputs_at(laws, t, &y.as_slice()[..s.nx], u);
        if let Err(e) = s.f.eval(t, &y.as_slice()[..s.nx], u, &mut dy.as_mut_slice()[..s.nx]) {
            let first = s.err.take().unwrap_or((t, e));
            s.err.set(Some(first));
            dy.fill(f64::NAN);
        }
        dy[s.nx] = 1.0;
    }
    fn solout(&mut self, _t_solver: f64, y: &V<N>, _dy: &V<N>) -> bool {
        let s = self.0;
        let t = y[s.nx];
        s.accepted.set(s.accepted.get() + 1);
        let out = s.accepted.get() as f64 > steps_allowed(t, s.h0);
        if out {
            s.crawl.set(Some(t));
        }
        out
    }
}

/// Tolerances of the reference: far below the smallest L3 rung error the ladders measure, and
/// above DOP853's own round-off limit (about 1e-14 relative in double precision).
pub const REF_RTOL: f64 = 1e-12;

pub const REF_ATOL: f64 = 1e-12;

/// The reference may take, by any time t, twice the steps RK4 takes at the run's timestep `h0`
/// (at least 1e4): being of order 8 it needs no more where the motion is resolved (the suite's
/// completing references take at most 0.7 steps per `h0`: lab 3's fast spring), so a stage that
/// needs more is stiffer than the run's timestep resolves, or blowing up towards a singularity,
/// and is reported as such where it starts to crawl. The budget counts up to each time, not
/// to the horizon: a printed stage with a wrong sign (lab 5's 15248) otherwise spends the
/// whole horizon's budget in shrinking steps just before it overflows, half of the suite's
/// reference work. Rejected steps count in the solver's own limit, twice RK4's to the horizon.
fn steps_allowed(t: f64, h0: f64) -> f64 {
    (2.0 * t / h0).max(1e4)
}

fn reference_budget(t_end: f64, h0: f64) -> u32 {
    steps_allowed(t_end, h0).min(u32::MAX as f64) as u32
}

/// The DOP853 reference of a stage on `grid` (dense output, order 7 interpolation), stopped
/// at the first grid point where the stop event holds. `h0` is the first trial step (the run's
/// timestep, which resolves the motion): the solver's own guess can land a stiff spring's first
/// trial stages far off the trajectory, at states where a printed stage is singular.
///
/// A switch event (see [`crate::model::crate::model::events::EventAction::Switch`]) is located in a first pass, which
/// stops there; a second pass then switches the input laws at the located time itself.
pub fn truth(f: &dyn StageFn, w: &[Waveform], y0: &[f64], grid: &Grid, h0: f64, stop: StopFn) -> Trajectory {
    let first = reference_pass(f, w, None, y0, grid, h0, stop);
    let Some((ts, name)) = first.switched else { return first };
    let i = stop.events().iter().position(|e| e.name == name).expect("a declared event");
    let after = stop.after(i).expect("a switch event");
    let mut second = reference_pass(f, w, Some((ts, i, after)), y0, grid, h0, stop);
    second.switched = Some((ts, name));
    second
}

/// One reference pass, on a solver state of the stage's own size (see [`V`]).
fn reference_pass(
    f: &dyn StageFn,
    w: &[Waveform],
    switch: Option<(f64, usize, &[Waveform])>,
    y0: &[f64],
    grid: &Grid,
    h0: f64,
    stop: StopFn,
) -> Trajectory {
    const _: () = assert!(MAX_X == 16, "the dispatch below lists every state size up to MAX_X");
    match y0.len() {
        1 => reference_sized::<2>(f, w, switch, y0, grid, h0, stop),
        2 => reference_sized::<3>(f, w, switch, y0, grid, h0, stop),
        3 => reference_sized::<4>(f, w, switch, y0, grid, h0, stop),
        4 => reference_sized::<5>(f, w, switch, y0, grid, h0, stop),
        5 => reference_sized::<6>(f, w, switch, y0, grid, h0, stop),
        6 => reference_sized::<7>(f, w, switch, y0, grid, h0, stop),
        7 => reference_sized::<8>(f, w, switch, y0, grid, h0, stop),
        8 => reference_sized::<9>(f, w, switch, y0, grid, h0, stop),
        9 => reference_sized::<10>(f, w, switch, y0, grid, h0, stop),
        10 => reference_sized::<11>(f, w, switch, y0, grid, h0, stop),
        11 => reference_sized::<12>(f, w, switch, y0, grid, h0, stop),
        12 => reference_sized::<13>(f, w, switch, y0, grid, h0, stop),
        13 => reference_sized::<14>(f, w, switch, y0, grid, h0, stop),
        14 => reference_sized::<15>(f, w, switch, y0, grid, h0, stop),
        15 => reference_sized::<16>(f, w, switch, y0, grid, h0, stop),
        _ => reference_sized::<{ MAX_X + 1 }>(f, w, switch, y0, grid, h0, stop),
    }
}

fn reference_sized<const N: usize>(
    f: &dyn StageFn,
    w: &[Waveform],
    switch: Option<(f64, usize, &[Waveform])>,
    y0: &[f64],
    grid: &Grid,
    h0: f64,
    stop: StopFn,
) -> Trajectory {
    let nx = y0.len();
    debug_assert_eq!(nx + 1, N);
    let mut yv = V::<N>::zeros();
    yv.as_mut_slice()[..nx].copy_from_slice(y0);
    let rhs =
        Rhs { f, w, switch: switch.map(|(t, _, a)| (t, a)), nx, err: Cell::new(None), h0, accepted: Cell::new(0), crawl: Cell::new(None) };
    let done = switch.map(|(_, i, _)| i);
    // ode_solvers 0.6 extrapolates its last dense point with stale coefficients, so integrate one
    // output interval past the horizon and keep the points up to it.
    let t_end = grid.t_end() + grid.dt;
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
        t_end, // no step cap: dense output gives every grid point within a longer step
        h0,
        reference_budget(grid.t_end(), h0),
        u32::MAX, // stiffness detection off: a stiff spring here is oscillatory, not stiff
        ode_solvers::dop_shared::OutputType::Dense,
    );
    let res = solver.integrate();
    let mut traj = Trajectory::with_capacity(nx, grid.len());
    if let Ok(stats) = &res {
        traj.steps = stats.accepted_steps as u64;
    }
    let (ts, ys) = solver.results().get();
    let located = !stop.events().is_empty();
    let (mut g0, mut g1) = ([0.0; MAX_EVENTS], [0.0; MAX_EVENTS]);
    let (mut f0, mut f1) = ([0.0; MAX_X], [0.0; MAX_X]);
    let mut u = [0.0; MAX_INPUTS];
    let u = &mut u[..w.len()];
    // The derivative at an output point (for the Hermite interpolant between output points).
    let deriv = |t: f64, ys: &[f64], u: &mut [f64], out: &mut [f64]| {
        let laws = match switch {
            Some((ts, _, after)) if t >= ts => after,
            _ => w,
        };
        inputs_at(laws, t, ys, u);
        if f.eval(t, ys, u, out).is_err() {
            out.fill(f64::NAN);
        }
    };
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
        if located {
            events::values(stop, ys, &mut g1);
            if k == 0 {
                deriv(0.0, ys, u, &mut f1[..nx]);
            } else if let Some(i) = events::crossed(stop, &g0, &g1, done) {
                // Between output points the reference's own interpolant is replaced by the cubic
                // Hermite one through the points and their derivatives (O(dt^4)).
                deriv(grid.time(k), ys, u, &mut f1[..nx]);
                let prev = traj.state(k - 1).to_vec();
                let s = events::locate(stop, i, &prev, &f0[..nx], ys, &f1[..nx], grid.dt);
                let at = Some((grid.time(k - 1) + s * grid.dt, stop.events()[i].name));
                // A switch event ends this pass; `reference` goes on with a second.
                if stop.after(i).is_some() {
                    traj.switched = at;
                } else {
                    traj.stop = at;
                }
                break;
            } else {
                deriv(grid.time(k), ys, u, &mut f1[..nx]);
            }
            g0 = g1;
            f0 = f1;
        }
        if k > 0 {
            if let Some(ev) = stop.unlocated(ys) {
                traj.stop = Some((grid.time(k), ev));
                break;
            }
        }
    }
    drop(solver);
    if let Some((t, e)) = rhs.err.take() {
        traj.failure = Some(Failure { side: Side::Hand, time: t, message: e.to_string() });
    } else if let Some(t) = rhs.crawl.take() {
        let message = format!("DOP853 needed more than twice RK4's steps at the run's timestep by t = {t:.6} s (stiffer than that timestep resolves, or blowing up)");
        traj.failure = Some(Failure { side: Side::Hand, time: traj.last_time(), message });
    } else if let Err(e) = res {
        traj.failure = Some(Failure { side: Side::Hand, time: traj.last_time(), message: format!("DOP853: {e}") });
    } else if traj.stop.is_none() && traj.switched.is_none() && traj.len() < grid.len() {
        traj.failure =
            Some(Failure { side: Side::Hand, time: traj.last_time(), message: "reference stopped early (non-finite state)".into() });
    }
    traj
}

/// A closed-form stage on the grid: exact values, both its "RK4" and its reference.
pub fn closed_trajectory(f: &dyn StageFn, x0: &[f64], grid: &Grid, stop: StopFn) -> Trajectory {
    let n = x0.len();
    let mut traj = Trajectory::with_capacity(n, grid.len());
    let (mut x, mut dx) = ([0.0; MAX_X], [0.0; MAX_X]);
    for k in 0..grid.len() {
        let t = grid.time(k);
        match f.closed_form(t, x0, &mut x[..n], &mut dx[..n]) {
            Some(Ok(())) => {}
            Some(Err(e)) => {
                traj.failure = Some(Failure { side: Side::Hand, time: t, message: e.to_string() });
                return traj;
            }
            None => {
                traj.failure = Some(Failure { side: Side::Hand, time: t, message: "not a closed-form stage".into() });
                return traj;
            }
        }
        traj.push(t, &x[..n]);
        if k > 0 {
            if let Some(ev) = stop.unlocated(&x[..n]) {
                traj.stop = Some((t, ev));
                return traj;
            }
        }
    }
    traj
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::forms::EvalError;

    /// y'' = cos t (an input-like time dependence), y(0) = 0, y'(0) = 0: y = 1 - cos t.
    struct Forced;
    impl StageFn for Forced {
        fn eval(&self, t: f64, y: &[f64], _u: &[f64], dy: &mut [f64]) -> Result<(), EvalError> {
            dy[0] = y[1];
            dy[1] = t.cos();
            Ok(())
        }
    }

    fn never(_: &[f64]) -> Option<&'static str> {
        None
    }

    /// The located event y = 1 on y = 1 - cos t: it happens at t = pi/2.
    struct ReachesOne;
    static REACHES_ONE: [crate::model::events::EventSpec; 1] =
        [crate::model::events::EventSpec { name: "y reaches 1", action: crate::model::events::EventAction::Stop }];
    impl StopCheck for ReachesOne {
        fn unlocated(&self, _y: &[f64]) -> Option<&'static str> {
            None
        }
        fn events(&self) -> &[crate::model::events::EventSpec] {
            &REACHES_ONE
        }
        fn value(&self, _i: usize, y: &[f64]) -> f64 {
            y[0] - 1.0
        }
    }

    #[test]
    fn located_events_find_the_analytic_crossing_time_on_both_integrators() {
        // 1 - cos t = 1 at t = pi/2 = 1.5707963...; the step holding it (h = 0.01) is
        // [1.57, 1.58]. RK4's state error at h = 0.01 is ~1e-10 and the Hermite interpolant's
        // O(h^4) = 1e-8 / 384 of y'''' = cos t: the located time is within 1e-9 of pi/2.
        let g = Grid::new(4.0, &[0.01], 100).unwrap();
        let t = rk4(&Forced, &[], &[0.0, 0.0], &g, 0.01, &ReachesOne);
        let (ts, ev) = t.stop.unwrap();
        assert_eq!(ev, "y reaches 1");
        assert!((ts - std::f64::consts::FRAC_PI_2).abs() < 1e-9, "rk4: {ts}");
        // The reference locates between output points (dt = 0.04): O(dt^4) / 384 = 7e-9.
        let r = truth(&Forced, &[], &[0.0, 0.0], &g, 0.01, &ReachesOne);
        let (tr, _) = r.stop.unwrap();
        assert!((tr - std::f64::consts::FRAC_PI_2).abs() < 2e-8, "reference: {tr}");
        assert!(r.failure.is_none() && t.failure.is_none());
        // Without a located event the run would end a step later, unlocated.
        let u = rk4(&Forced, &[], &[0.0, 0.0], &g, 0.01, &|y: &[f64]| (y[0] >= 1.0).then_some("y > 1"));
        assert!((u.stop.unwrap().0 - 1.58).abs() < 1e-12);
    }

    /// y'' = u with u = -2 (y' - 1): a proportional speed controller driving y' to 1 from rest,
    /// y' = 1 - exp(-2 t), evaluated from each stage's state.
    struct Driven;
    impl StageFn for Driven {
        fn eval(&self, _t: f64, y: &[f64], u: &[f64], dy: &mut [f64]) -> Result<(), EvalError> {
            dy[0] = y[1];
            dy[1] = u[0];
            Ok(())
        }
    }

    #[test]
    fn state_feedback_inputs_are_evaluated_at_every_stage() {
        let mut w = Waveform::Proportional { gain: 2.0, setpoint: 1.0, of: "x'".into(), index: 0 };
        assert!(w.resolve(&["x".into()]).is_err(), "an unknown component is refused");
        w.resolve(&["x".into(), "x'".into()]).unwrap();
        let g = Grid::new(3.0, &[0.01], 100).unwrap();
        let t = rk4(&Driven, std::slice::from_ref(&w), &[0.0, 0.0], &g, 0.01, &never);
        let r = truth(&Driven, std::slice::from_ref(&w), &[0.0, 0.0], &g, 0.01, &never);
        for k in 0..g.len() {
            let exact = 1.0 - (-2.0 * g.time(k)).exp();
            // RK4 at h = 0.01 on a rate of 2/s: (2h)^4 / 120 = 1.3e-9 per unit time at most.
            assert!((t.state(k)[1] - exact).abs() < 1e-9, "rk4 at {}", g.time(k));
            assert!((r.state(k)[1] - exact).abs() < 1e-10, "reference at {}", g.time(k));
        }
    }

    /// y'' = u with u = 1 until y' reaches 1 (at t = 1), then u = 0: a latch.
    struct Latch(Vec<Waveform>);
    static LATCH: [crate::model::events::EventSpec; 1] =
        [crate::model::events::EventSpec { name: "y' reaches 1", action: crate::model::events::EventAction::Switch }];
    impl StopCheck for Latch {
        fn unlocated(&self, _y: &[f64]) -> Option<&'static str> {
            None
        }
        fn events(&self) -> &[crate::model::events::EventSpec] {
            &LATCH
        }
        fn value(&self, _i: usize, y: &[f64]) -> f64 {
            y[1] - 1.0
        }
        fn after(&self, _i: usize) -> Option<&[Waveform]> {
            Some(&self.0)
        }
    }

    #[test]
    fn switch_events_change_the_inputs_and_the_run_goes_on() {
        let latch = Latch(vec![Waveform::Constant { value: 0.0 }]);
        let on = [Waveform::Constant { value: 1.0 }];
        // h = 0.03: the crossing t = 1 lies inside the step [0.99, 1.02].
        let g = Grid::new(3.0, &[0.03], 100).unwrap();
        let t = rk4(&Driven, &on, &[0.0, 0.0], &g, 0.03, &latch);
        let (ts, name) = t.switched.unwrap();
        assert_eq!(name, "y' reaches 1");
        assert!((ts - 1.0).abs() < 1e-12, "located: {ts}");
        assert!(t.stop.is_none() && t.len() == g.len(), "the run goes on to the horizon");
        // The step holding the crossing ends with the old input: y' = 1.02 from then on.
        assert!((t.state(g.len() - 1)[1] - 1.02).abs() < 1e-12, "{}", t.state(g.len() - 1)[1]);
        // The reference switches at the located time itself: y' = 1, y = 0.5 + (t - 1).
        let r = truth(&Driven, &on, &[0.0, 0.0], &g, 0.03, &latch);
        assert!((r.switched.unwrap().0 - 1.0).abs() < 1e-9);
        let end = r.state(g.len() - 1);
        assert!((end[1] - 1.0).abs() < 1e-9 && (end[0] - 2.5).abs() < 1e-8, "{end:?}");
    }

    #[test]
    fn reference_is_exact_for_time_dependent_right_hand_sides() {
        let g = Grid::new(4.0, &[0.01], 100).unwrap();
        let r = truth(&Forced, &[], &[0.0, 0.0], &g, 0.01, &never);
        assert_eq!(r.len(), g.len());
        for k in 0..r.len() {
            let t = g.time(k);
            assert!((r.state(k)[0] - (1.0 - t.cos())).abs() < 1e-10, "t = {t}: {}", r.state(k)[0]);
        }
    }

    #[test]
    fn rk4_converges_at_fourth_order_with_stage_time_inputs() {
        let g = Grid::new(4.0, &[0.08, 0.04, 0.02], 50).unwrap();
        let err = |h: f64| {
            let t = rk4(&Forced, &[], &[0.0, 0.0], &g, h, &never);
            (0..t.len()).map(|k| (t.state(k)[0] - (1.0 - g.time(k).cos())).abs()).fold(0.0, f64::max)
        };
        let e: Vec<f64> = [0.08, 0.04, 0.02].iter().map(|h| err(*h)).collect();
        let p = crate::data::metrics::fit_order(&[0.08, 0.04, 0.02], &e).unwrap();
        assert!((p - 4.0).abs() < 0.3, "order {p}, errors {e:?}");
    }

    #[test]
    fn stop_event_ends_the_run() {
        let g = Grid::new(4.0, &[0.01], 100).unwrap();
        let t = rk4(&Forced, &[], &[0.0, 0.0], &g, 0.01, &|y: &[f64]| (y[0] > 1.0).then_some("y > 1"));
        let (ts, ev) = t.stop.unwrap();
        // 1 - cos t = 1 at t = pi/2; the step that crosses it ends the run.
        assert!((ts - std::f64::consts::FRAC_PI_2).abs() <= 0.01, "{ts}");
        assert_eq!(ev, "y > 1");
    }

    /// x'' = -e^{8t} x: a frequency growing as e^{4t} with a shrinking amplitude, so DOP853's
    /// steps shrink without the state ever overflowing (lab 5's 15248 in miniature).
    struct Chirp;
    impl StageFn for Chirp {
        fn eval(&self, t: f64, y: &[f64], _u: &[f64], dy: &mut [f64]) -> Result<(), EvalError> {
            dy[0] = y[1];
            dy[1] = -(8.0 * t).exp() * y[0];
            Ok(())
        }
    }

    #[test]
    fn a_crawling_reference_stops_where_its_budget_runs_out() {
        // The horizon's budget would be 4e4 steps; the crawl starts near t = 2 s.
        let (h0, horizon) = (1e-3, 20.0);
        let g = Grid::new(horizon, &[h0], 20000).unwrap();
        let r = truth(&Chirp, &[], &[1.0, 0.0], &g, h0, &never);
        let f = r.failure.as_ref().expect("the budget runs out before the horizon");
        assert!(f.message.contains("twice RK4's steps"), "{}", f.message);
        // The budget is max(2 t / h0, 1e4) accepted steps by time t: 1e4 up to t = 5 s.
        assert!(r.steps <= 10_001, "{} steps", r.steps);
        assert!(f.time > 1.0 && f.time < 5.0, "stopped at {}", f.time);
        // Up to there the reference is still the solution: at t = 0.5 against RK4 at h/64.
        let k = (0.5 / g.dt).round() as usize;
        let fine = rk4(&Chirp, &[], &[1.0, 0.0], &g, h0 / 64.0, &never);
        assert!((r.state(k)[0] - fine.state(k)[0]).abs() < 1e-9, "{} vs {}", r.state(k)[0], fine.state(k)[0]);
    }
}
