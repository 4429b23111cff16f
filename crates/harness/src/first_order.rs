//! Systems whose notes' state is first order (body rates x, no positions), and closed-form stages.
//!
//! Such a system declares `System::first_order_state` (the components of x) instead of
//! coordinates; its runs give `x0`, its sampling box `x`. The ladder is the same as for
//! `[q, q']` systems, with these differences, all decided here:
//! - L1, first-order stage (`Form::FirstOrderCoupled`, `Form::FirstOrder`): at seeded states x of the box, the
//!   stage's x' against the engine's x' (the system's `acc_from_engine`, from `qacc` after
//!   `mj_forward`).
//! - L1, second-order stage (`Form::SecondOrder`, x'' = f(x, x')): at seeded x, with x' taken
//!   from the engine at that state (so the stage is judged on the engine's own state manifold),
//!   the stage's x'' against the engine's x'', the derivative of x' along the engine's flow by a
//!   central difference: the state is advanced by +-eps along (qvel, qacc) (positions through the
//!   joints' own integration, quaternions included) and x' read at both ends. eps = h/100 puts
//!   the truncation error at (omega eps)^2/6 (6e-10 relative at omega h = 0.006) and the rounding
//!   error at 1e-16/eps of x', far below any tolerance a course system uses.
//! - L1, closed form (`Form::Closed`): a closed form defines x only along its own curve, so the
//!   samples are seeded times t in [0, T): x(t) is written into the engine and the closed form's
//!   exact x'(t) (dual numbers) is compared with the engine's x' there. A closed form that
//!   satisfies the dynamics passes at every t; one that does not fails where it departs.
//! - L1 with `sampling.settle` (penalty models of a constraint): the engine runs from each
//!   sampled state for the settle time, and both sides are compared at the settled state (and
//!   time); a state exactly on the constraint carries no penalty force, the settled one lies on
//!   the penalty model's slow manifold. A closed form is then judged by its rate at the settled
//!   state, x'(0) of the closed form started there (time-invariant closed forms).
//! - L2/L3: a second-order stage integrates `[x, x']` from its own printed x'(0) and is compared
//!   on x; a closed form is evaluated exactly on the grid and serves as its own reference (L3
//!   then measures the engine's convergence to the closed form).
//! - L4: the system's declared invariants (world-frame angular momentum, ...) on the engine run
//!   and, where they depend on the notes' state alone, on the hand reference mapped into the
//!   engine; MuJoCo's energy as for every system.

use crate::config::{RunConfig, Sampling, Tolerances, Waveform};
use crate::engine::{Engine, MAX_ENGINE_STATE};
use crate::forms::StageFn;
use crate::integrate::{inputs_at, StopFn};
use crate::metrics::{ComponentError, ErrorAcc};
use crate::report::{InvariantDrift, L1};
use crate::system::{DynSystem, Invariant, MAX_X};
use crate::traj::{Failure, Grid, Side, Trajectory};
use mujoco::{Data, JointType, Model};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Whether the system's state is first order.
pub fn is_first_order(sys: &dyn DynSystem) -> bool {
    !sys.first_order_state().is_empty()
}

/// Names of x's components.
pub fn state_names(sys: &dyn DynSystem) -> Vec<String> {
    sys.first_order_state().iter().map(|v| v.name.to_string()).collect()
}

/// x(0) from a run's `x0`.
pub fn initial_state(sys: &dyn DynSystem, run: &RunConfig) -> Result<Vec<f64>, String> {
    if let Some(k) = run.q0.keys().chain(run.qd0.keys()).next() {
        return Err(format!("q0/qd0 name `{k}`, but this system's state is first order: give `x0`"));
    }
    let vars = sys.first_order_state();
    let mut x = vec![0.0; vars.len()];
    for (k, v) in vars.iter().enumerate() {
        x[k] = *run.x0.get(v.name).ok_or_else(|| format!("x0 has no value for `{}`", v.name))?;
    }
    if let Some(extra) = run.x0.keys().find(|k| !vars.iter().any(|v| v.name == k.as_str())) {
        return Err(format!("x0 names `{extra}`, which is not a component of this system's state"));
    }
    if x.iter().any(|v| !v.is_finite()) {
        return Err("initial state is not finite".into());
    }
    Ok(x)
}

/// The sampling box must give a range for every component of x.
pub fn check_sampling(sys: &dyn DynSystem, s: &Sampling) -> Result<(), String> {
    for v in sys.first_order_state() {
        let r = s.x.get(v.name).ok_or_else(|| format!("sampling.x has no range for `{}`", v.name))?;
        if !(r[0].is_finite() && r[1].is_finite() && r[0] <= r[1]) {
            return Err(format!("sampling.x.{} must be [low, high] with low <= high", v.name));
        }
    }
    if s.samples == 0 {
        return Err("sampling.samples must be positive".into());
    }
    Ok(())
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

/// Advances `qpos` by `dt` at velocity `qvel`, joint by joint, as MuJoCo's `mj_integratePos`
/// does (a ball or free joint's quaternion turns about its body-frame angular velocity).
pub fn integrate_pos(model: &Model, qpos: &mut [f64], qvel: &[f64], dt: f64) {
    for j in 0..model.njnt() {
        let (a, d) = (model.jnt_qposadr(j), model.jnt_dofadr(j));
        match model.jnt_type(j) {
            JointType::Slide | JointType::Hinge => qpos[a] += dt * qvel[d],
            JointType::Ball => quat_integrate(&mut qpos[a..a + 4], &qvel[d..d + 3], dt),
            JointType::Free => {
                for i in 0..3 {
                    qpos[a + i] += dt * qvel[d + i];
                }
                quat_integrate(&mut qpos[a + 3..a + 7], &qvel[d + 3..d + 6], dt);
            }
        }
    }
}

/// q <- q * exp(w dt / 2) (w in the body frame), normalised.
fn quat_integrate(q: &mut [f64], w: &[f64], dt: f64) {
    let norm = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    let angle = norm * dt;
    if angle == 0.0 {
        return;
    }
    let (s, c) = (0.5 * angle).sin_cos();
    let r = [c, s * w[0] / norm, s * w[1] / norm, s * w[2] / norm];
    let p = [q[0], q[1], q[2], q[3]];
    let m = [
        p[0] * r[0] - p[1] * r[1] - p[2] * r[2] - p[3] * r[3],
        p[0] * r[1] + p[1] * r[0] + p[2] * r[3] - p[3] * r[2],
        p[0] * r[2] - p[1] * r[3] + p[2] * r[0] + p[3] * r[1],
        p[0] * r[3] + p[1] * r[2] - p[2] * r[1] + p[3] * r[0],
    ];
    let len = m.iter().map(|v| v * v).sum::<f64>().sqrt();
    for i in 0..4 {
        q[i] = m[i] / len;
    }
}

/// The engine's x'' at the data's current state (after `mj_forward`): x' read at the state
/// advanced by +-eps along the engine's own (qvel, qacc), differenced. Leaves the data at the
/// last perturbed state.
fn engine_second_derivative(e: &Engine, data: &mut Data, t: f64, eps: f64, n: usize, out: &mut [f64]) -> Result<(), mujoco::Error> {
    let (nq, nv) = (e.model.nq(), e.model.nv());
    let (mut qpos0, mut qvel0, mut qacc0) = ([0.0; MAX_ENGINE_STATE], [0.0; MAX_ENGINE_STATE], [0.0; MAX_ENGINE_STATE]);
    qpos0[..nq].copy_from_slice(data.qpos());
    qvel0[..nv].copy_from_slice(data.qvel());
    qacc0[..nv].copy_from_slice(data.qacc());
    let mut ends = [[0.0; MAX_X]; 2];
    for (side, s) in [1.0f64, -1.0].iter().enumerate() {
        let mut qpos = qpos0;
        integrate_pos(&e.model, &mut qpos[..nq], &qvel0[..nv], s * eps);
        let mut qvel = qvel0;
        for i in 0..nv {
            qvel[i] += s * eps * qacc0[i];
        }
        data.set_time(t + s * eps);
        data.qpos_mut().copy_from_slice(&qpos[..nq]);
        data.qvel_mut().copy_from_slice(&qvel[..nv]);
        data.forward()?;
        e.read_acc(data, &mut ends[side][..n]);
    }
    for i in 0..n {
        out[i] = (ends[0][i] - ends[1][i]) / (2.0 * eps);
    }
    Ok(())
}

/// Steps the engine for `settle` seconds (whole steps at its timestep) from the data's state,
/// reads the notes' state there into `x` and runs `mj_forward` (see `Sampling::settle`).
fn settle_state(e: &Engine, data: &mut Data, settle: f64, x: &mut [f64]) -> Result<(), mujoco::Error> {
    let steps = (settle / e.model.timestep()).round() as usize;
    for _ in 0..steps {
        data.step()?;
    }
    e.read(data, x);
    data.forward()
}

/// What L1 needs of a run, for a first-order system.
pub struct L1Run<'a> {
    pub sys: &'a dyn DynSystem,
    pub engine: &'a Engine<'a>,
    pub waves: &'a [Waveform],
    pub sampling: &'a Sampling,
    pub horizon: f64,
    pub timestep: f64,
    pub tol: &'a Tolerances,
    pub x0: &'a [f64],
    /// The run's settled samples, shared by its stages (see [`Settled`]).
    pub settled: &'a SettledCache,
}

/// A sampled state (after the engine has settled it, for a penalty run: `sampling.settle`), with
/// the engine's x' there. The same seed draws the same states for every stage that samples the
/// state space, so the run evaluates (and settles) them once, for all of them: on one `Data`, in
/// the order each stage's own loop took (warm starts included), so the figures are the same.
pub struct Settled {
    t: f64,
    y: [f64; MAX_X],
    eng: [f64; MAX_X],
}

/// Filled by the first stage that needs it; an engine failure is every such stage's failure.
pub type SettledCache = std::sync::OnceLock<Result<Vec<Settled>, Failure>>;

/// The sampled states, each settled for `settle` s if given, in turn on one `Data`.
fn settle_samples(c: &L1Run, settle: Option<f64>) -> Result<Vec<Settled>, Failure> {
    let n = c.x0.len();
    let s = c.sampling;
    let vars = c.sys.first_order_state();
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let failure = |time: f64, message: String| Failure { side: Side::Engine, time, message };
    let mut data = c.engine.data(c.waves).map_err(|e| failure(0.0, e.to_string()))?;
    (0..s.samples)
        .map(|_| {
            let t = rng.random_range(0.0..c.horizon);
            let mut y = [0.0; MAX_X];
            for (i, v) in vars.iter().enumerate() {
                let [lo, hi] = s.x[v.name];
                y[i] = if lo < hi { rng.random_range(lo..hi) } else { lo };
            }
            c.engine.forward_at(&mut data, t, &y[..n]).map_err(|e| failure(t, e.to_string()))?;
            let mut t = t;
            if let Some(settle) = settle {
                settle_state(c.engine, &mut data, settle, &mut y[..n]).map_err(|e| failure(t, e.to_string()))?;
                t = data.time();
            }
            let mut eng = [0.0; MAX_X];
            c.engine.read_acc(&data, &mut eng[..n]);
            Ok(Settled { t, y, eng })
        })
        .collect()
}

/// L1 for a stage of a first-order system (module doc comment: what is compared, per form).
pub fn level1(c: &L1Run, f: &dyn StageFn) -> L1 {
    let n = c.x0.len();
    let s = c.sampling;
    let vars = c.sys.first_order_state();
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let mut probe = [0.0; MAX_X];
    let closed = f.closed_form(0.0, c.x0, &mut probe[..n], &mut [0.0; MAX_X][..n]).is_some();
    let second = f.augmented_initial(0.0, c.x0, &[0.0; 8][..c.waves.len()]).is_some();
    let suffix = if second { "''" } else { "'" };
    let names: Vec<String> = vars.iter().map(|v| format!("{}{suffix}", v.name)).collect();
    let mut acc: Vec<ErrorAcc> = names.iter().map(|_| ErrorAcc::default()).collect();
    let mut scale = vec![0.0f64; n];
    let (mut y, mut dy, mut eng) = ([0.0; MAX_X], [0.0; MAX_X], [0.0; MAX_X]);
    let mut u = [0.0; 8];
    let u = &mut u[..c.waves.len()];
    let eps = c.timestep / 100.0;
    let mut error = None;
    // A stage that samples the state space (not a closed form, not a second-order form) is judged
    // at the run's shared samples.
    let shared = match !closed && !second {
        true => match c.settled.get_or_init(|| settle_samples(c, s.settle.as_ref().map(|v| v.value))) {
            Ok(v) => Some(v),
            Err(e) => return L1::engine_failed(s.samples, e.clone()),
        },
        false => None,
    };
    // Shared samples need no engine of the stage's own.
    let mut data = match shared {
        Some(_) => None,
        None => match c.engine.data(c.waves) {
            Ok(d) => Some(d),
            Err(e) => return L1::engine_failed(s.samples, Failure { side: Side::Engine, time: 0.0, message: e.to_string() }),
        },
    };
    for k in 0..s.samples {
        let mut t;
        let mut stage_err = None;
        if let Some(v) = shared {
            let smp = &v[k];
            t = smp.t;
            y[..n].copy_from_slice(&smp.y[..n]);
            eng[..n].copy_from_slice(&smp.eng[..n]);
            inputs_at(c.waves, t, &y[..n], u);
            if let Err(e) = f.eval(t, &y[..n], u, &mut dy[..n]) {
                stage_err = Some(name_component(&e, vars));
            }
        } else {
            let data = data.as_mut().expect("made where the samples are not shared");
            t = rng.random_range(0.0..c.horizon);
            if closed {
                // Along the closed form's own curve: x(t), and its x'(t) as the stage's value.
                if let Some(Err(e)) = f.closed_form(t, c.x0, &mut y[..n], &mut dy[..n]) {
                    stage_err = Some(name_component(&e, vars));
                }
            } else {
                for (i, v) in vars.iter().enumerate() {
                    let [lo, hi] = s.x[v.name];
                    y[i] = if lo < hi { rng.random_range(lo..hi) } else { lo };
                }
            }
            if stage_err.is_some() {
                // The closed form has no finite state here: nothing to write into the engine.
                dy[..n].fill(f64::NAN);
                eng[..n].fill(0.0);
            } else {
                if let Err(e) = c.engine.forward_at(data, t, &y[..n]) {
                    return L1::engine_failed(s.samples, Failure { side: Side::Engine, time: t, message: e.to_string() });
                }
                if let Some(settle) = &s.settle {
                    // A penalty model: let the fast mode decay, then judge at the settled state.
                    if let Err(e) = settle_state(c.engine, data, settle.value, &mut y[..n]) {
                        return L1::engine_failed(s.samples, Failure { side: Side::Engine, time: t, message: e.to_string() });
                    }
                    t = data.time();
                    if closed {
                        // The closed form's rate at the settled state: its x'(0) from x(0) = that state.
                        let mut x = [0.0; MAX_X];
                        if let Some(Err(e)) = f.closed_form(0.0, &y[..n], &mut x[..n], &mut dy[..n]) {
                            stage_err = Some(name_component(&e, vars));
                        }
                    }
                }
                // The engine's x' at x.
                c.engine.read_acc(data, &mut eng[..n]);
                inputs_at(c.waves, t, &y[..n], u);
                if second {
                    // The stage's x'' at (x, x'_engine); the engine's x'' along its flow.
                    y[n..2 * n].copy_from_slice(&eng[..n]);
                    if let Err(e) = f.eval(t, &y[..2 * n], u, &mut dy[..2 * n]) {
                        stage_err = Some(name_component(&e, vars));
                    }
                    dy.copy_within(n..2 * n, 0);
                    if let Err(e) = engine_second_derivative(c.engine, data, t, eps, n, &mut eng[..n]) {
                        return L1::engine_failed(s.samples, Failure { side: Side::Engine, time: t, message: e.to_string() });
                    }
                } else if !closed {
                    if let Err(e) = f.eval(t, &y[..n], u, &mut dy[..n]) {
                        stage_err = Some(name_component(&e, vars));
                    }
                }
            }
        }
        if let Some(e) = stage_err {
            if error.is_none() {
                let at: Vec<String> = vars.iter().zip(&y[..n]).map(|(v, x)| format!("{} = {x:.6}", v.name)).collect();
                let at = if closed { String::new() } else { format!(", {}", at.join(", ")) };
                error = Some(format!("stage cannot be evaluated at t = {t:.6}{at}: {e}"));
            }
            dy[..n].fill(f64::NAN);
        }
        for i in 0..n {
            acc[i].add(t, dy[i] - eng[i]);
            scale[i] = scale[i].max(eng[i].abs());
        }
    }
    let components: Vec<ComponentError> = names
        .iter()
        .zip(&acc)
        .zip(&scale)
        .map(|((name, a), sc)| a.finish(name, *sc, c.tol.l1_abs.value, c.tol.l1_rel.value))
        .collect();
    let pass = error.is_none() && components.iter().all(|c| c.pass);
    L1 { samples: s.samples, seed: s.seed, components, pass, error, engine_error: None }
}

/// An evaluation error in the notes' names (component k of x, or of x' for a second-order
/// stage's `[x, x']`).
fn name_component(e: &crate::forms::EvalError, vars: &[crate::system::Var]) -> String {
    match e {
        crate::forms::EvalError::NonFinite { component } => {
            let n = vars.len();
            let name = match vars.get(component % n.max(1)) {
                Some(v) if *component >= n => format!("{}'", v.name),
                Some(v) => v.name.to_string(),
                None => format!("component {component}"),
            };
            format!("non-finite value of {name}")
        }
        other => other.to_string(),
    }
}

/// Total number of invariant components a system declares.
pub fn invariant_width(inv: &[Invariant]) -> usize {
    inv.iter().map(|i| i.dim).sum()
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
pub fn invariant_drifts(sys: &dyn DynSystem, engine: &Engine, tol: &Tolerances, eng: &Trajectory, hand: &Trajectory) -> Vec<InvariantDrift> {
    let inv = sys.invariants();
    let width = invariant_width(inv);
    if width == 0 {
        return vec![];
    }
    let engine_rel = drifts(inv, &eng.invariants, width);
    let mut hand_rows = Vec::with_capacity(hand.len() * width);
    let mut hand_error = None;
    match engine.data(&[]) {
        Ok(mut data) => {
            let mut out = [0.0; 16];
            for k in 0..hand.len() {
                if let Err(e) = engine.forward_at(&mut data, hand.t[k], hand.state(k)) {
                    hand_error = Some(e.to_string());
                    break;
                }
                engine.bound.invariant_values(&engine.model, &data, &mut out[..width]);
                hand_rows.extend_from_slice(&out[..width]);
            }
        }
        Err(e) => hand_error = Some(e.to_string()),
    }
    let hand_rel = drifts(inv, &hand_rows, width);
    let hand_failure = hand.failure.as_ref().map(|f| format!("the hand reference failed at t = {:.6} s: {}", f.time, f.message));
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
    fn quaternion_integration_turns_about_the_body_axis() {
        // A quarter turn about z from identity, then a quarter turn about the body's x.
        let mut q = [1.0, 0.0, 0.0, 0.0];
        quat_integrate(&mut q, &[0.0, 0.0, std::f64::consts::FRAC_PI_2], 1.0);
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!((q[0] - h).abs() < 1e-15 && (q[3] - h).abs() < 1e-15);
        quat_integrate(&mut q, &[std::f64::consts::FRAC_PI_2, 0.0, 0.0], 1.0);
        // q = qz * qx: (1/2)(1, 1, 1, 1)
        for v in q {
            assert!((v - 0.5).abs() < 1e-15, "{q:?}");
        }
    }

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
