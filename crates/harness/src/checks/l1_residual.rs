//! L1, the acceleration residual: at seeded states of the run's sampling box (states that satisfy
//! the constraints), each stage's y' against MuJoCo's after `mj_forward`. It needs no
//! integration, is immune to chaos and instability, and names the state component that is off.
//!
//! First-order systems (notes' state is first order (body rates x, no positions), and closed-form stages):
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

use crate::checks::check::{Check, Figure, Finding, RunCx, StageCx};
use crate::data::config::{Sampling, Tolerances, Waveform};
use crate::data::metrics::{usage, ComponentError, ErrorAcc};
use crate::data::results::{Level, Reason, ResultRow, L1};
use crate::data::traj::Failure;
use crate::model::forms::{EvalError, StageFn};
use crate::model::layout::StateLayout;
use crate::model::system::{Var, MAX_INPUTS, MAX_X};
use crate::sim::integrate::inputs_at;
use crate::sim::samples::{first_order_kind, samples_the_state, Curve, FirstOrderKind, L1Samples, Sample};

/// L1 (module doc).
pub struct L1Residual;

impl Check for L1Residual {
    fn exact_dynamics_only(&self) -> bool {
        true
    }
    fn name(&self) -> &'static str {
        "L1"
    }
    fn stage(&self, cx: &StageCx, row: &mut ResultRow) -> Finding {
        let l1 = level1_any(&L1Run::of(cx.run), &*cx.stage.f, cx.run.sim.l1.curve(cx.index));
        let finding = match &l1.engine_error {
            Some(f) => Finding::NotComparable(Reason::EngineFailed { time: f.time, message: f.message.clone() }),
            None if !l1.pass => Finding::Fail { level: Level::L1, component: l1.failing_component(), reason: l1.reason() },
            None => Finding::Pass,
        };
        row.l1 = Some(l1);
        finding
    }
    fn figures(&self, row: &ResultRow, out: &mut Vec<(&'static str, Figure)>) {
        out.push(("l1_usage", Figure::Usage(row.l1.as_ref().and_then(|l| usage(&l.components)))));
    }
}

/// One shared L1 sample: time, state, and the engine's rate there.
pub struct SampleRef<'c> {
    pub t: f64,
    pub y: &'c [f64],
    pub eng: &'c [f64],
}

/// The run's shared L1 samples (as [`level1_any`] reads them for a stage that samples the state
/// space), measured by the simulation ([`crate::sim::samples`]); `None` for a first-order stage
/// that is a closed form or second order (its samples are its own).
pub fn shared_samples<'c>(c: &'c L1Run, f: &dyn StageFn) -> Option<Result<Vec<SampleRef<'c>>, Failure>> {
    let nx = c.layout.len();
    if !c.layout.is_first_order() {
        return Some(match c.shared.samples.as_ref().expect("measured for every [q, q'] run") {
            Ok(v) => Ok(v.iter().map(|s| SampleRef { t: s.t, y: &s.y[..nx], eng: &s.eng[..nx] }).collect()),
            Err(e) => Err(e.clone()),
        });
    }
    let n = c.x0.len();
    if !samples_the_state(f, c.x0, c.waves.len()) {
        return None;
    }
    Some(match c.shared.settled.as_ref().expect("measured where a stage samples the state") {
        Ok(v) => Ok(v.iter().map(|s| SampleRef { t: s.t, y: &s.y[..n], eng: &s.eng[..n] }).collect()),
        Err(e) => Err(e.clone()),
    })
}

/// L1 of either layout; `curve` is the engine along a closed form's own curve (none for any
/// other stage).
pub fn level1_any(c: &L1Run, f: &dyn StageFn, curve: Option<&Curve>) -> L1 {
    match c.layout.is_first_order() {
        true => level1_first_order(c, f, curve),
        false => level1(c, f),
    }
}

/// L1: the stage's y' against MuJoCo's at seeded states in the sampling box.
fn level1(c: &L1Run, f: &dyn StageFn) -> L1 {
    let nx = c.layout.len();
    let s = c.sampling;
    let mut names = c.layout.derivative_names();
    let samples = match c.shared.samples.as_ref().expect("measured for every [q, q'] run") {
        Ok(v) => v,
        Err(e) => return L1::engine_failed(s.samples, e.clone()),
    };
    let with_energy = c.shared.energy && f.energy(0.0, c.x0).is_some();
    if with_energy {
        names.push("T".into());
        names.push("V".into());
    }
    let mut acc: Vec<ErrorAcc> = names.iter().map(|_| ErrorAcc::default()).collect();
    let mut scale = vec![0.0f64; names.len()];
    let mut deviation = vec![0.0f64; names.len()];
    let mut dy = [0.0; MAX_X];
    let mut u = [0.0; MAX_INPUTS];
    let mut v0: Option<(f64, f64)> = None;
    let mut error = None;
    for Sample { t, y, eng, energy: [pe, ke] } in samples {
        let t = *t;
        inputs_at(c.waves, t, &y[..nx], &mut u[..c.waves.len()]);
        if let Err(e) = f.eval(t, &y[..nx], &u[..c.waves.len()], &mut dy[..nx]) {
            let at = c.names.iter().cloned().zip(y[..nx].iter().copied()).collect();
            error = Some(Reason::Unevaluable { time: t, at, non_finite: None, message: e.to_string() });
            dy[..nx].fill(f64::NAN);
        }
        for i in 0..nx {
            acc[i].add(t, dy[i] - eng[i]);
            scale[i] = scale[i].max(eng[i].abs());
            deviation[i] = deviation[i].max((eng[i] - c.offset.get(i).copied().unwrap_or(0.0)).abs());
        }
        if with_energy {
            let (tk, vk) = f.energy(t, &y[..nx]).expect("energy stage");
            let (pe, ke) = (*pe, *ke);
            let (v_ref, pe_ref) = *v0.get_or_insert((vk, pe));
            acc[nx].add(t, tk - ke);
            acc[nx + 1].add(t, (vk - v_ref) - (pe - pe_ref));
            scale[nx] = scale[nx].max(ke.abs());
            scale[nx + 1] = scale[nx + 1].max((pe - pe_ref).abs());
            deviation[nx] = scale[nx];
            deviation[nx + 1] = scale[nx + 1];
        }
    }
    let components: Vec<ComponentError> =
        names.iter().zip(&acc).zip(&scale).map(|((name, a), sc)| a.finish(name, *sc, c.tol.l1_abs.value, c.tol.l1_rel.value)).collect();
    let pass = error.is_none() && components.iter().all(|c| c.pass);
    L1 { samples: s.samples, seed: s.seed, components, pass, error, engine_error: None, deviation }
}

/// What L1 needs of a run: the inputs, the box and the state, and the engine's readings at its
/// samples (the run's own, or an amplitude rung's), measured before any check runs.
pub struct L1Run<'a> {
    pub layout: StateLayout,
    pub waves: &'a [Waveform],
    pub sampling: &'a Sampling,
    pub horizon: f64,
    pub timestep: f64,
    pub tol: &'a Tolerances,
    pub x0: &'a [f64],
    /// The engine at the run's samples (measured by the simulation, for every stage).
    pub shared: &'a L1Samples,
    /// The state's component names.
    pub names: &'a [String],
    /// The engine's rate at the operating point, subtracted for [`L1::deviation`] (empty: 0).
    pub offset: &'a [f64],
}

impl<'a> L1Run<'a> {
    /// The run's own L1.
    pub fn of(c: &'a RunCx<'a>) -> L1Run<'a> {
        L1Run {
            layout: c.layout,
            waves: c.waves,
            sampling: c.sampling,
            horizon: c.run.horizon,
            timestep: c.run.timestep,
            tol: c.tol,
            x0: c.y0,
            shared: &c.sim.l1,
            names: &c.names,
            offset: &[],
        }
    }
}

/// L1 for a stage of a first-order system (module doc comment: what is compared, per form), at
/// the engine readings the simulation made: the shared settled samples, the second-order
/// samples, or (a closed form) `curve`, the engine along the stage's own curve.
pub fn level1_first_order(c: &L1Run, f: &dyn StageFn, curve: Option<&Curve>) -> L1 {
    let n = c.x0.len();
    let s = c.sampling;
    let StateLayout::FirstOrder(vars) = c.layout else { unreachable!("a first-order state") };
    let kind = first_order_kind(f, c.x0, c.waves.len());
    let suffix = if kind == FirstOrderKind::Second { "''" } else { "'" };
    let names: Vec<String> = vars.iter().map(|v| format!("{}{suffix}", v.name)).collect();
    let mut acc: Vec<ErrorAcc> = names.iter().map(|_| ErrorAcc::default()).collect();
    let mut scale = vec![0.0f64; n];
    let mut deviation = vec![0.0f64; n];
    // A second-order stage's x'' is compared: the operating points are steady motions, x'' = 0.
    let offset = if kind == FirstOrderKind::Second { &[][..] } else { c.offset };
    let (mut y, mut dy, mut eng) = ([0.0; MAX_X], [0.0; MAX_X], [0.0; MAX_X]);
    let mut u = [0.0; MAX_INPUTS];
    let u = &mut u[..c.waves.len()];
    let mut error = None;
    let measured = "measured by the simulation for every stage of its kind";
    // The engine side, by kind; an engine failure there is this stage's.
    let fail = |e: &Failure| L1::engine_failed(s.samples, e.clone());
    let (settled, second, curve) = match kind {
        FirstOrderKind::SamplesTheState => match c.shared.settled.as_ref().expect(measured) {
            Ok(v) => (Some(v), None, None),
            Err(e) => return fail(e),
        },
        FirstOrderKind::Second => match c.shared.second.as_ref().expect(measured) {
            Ok(v) => (None, Some(v), None),
            Err(e) => return fail(e),
        },
        FirstOrderKind::Closed => match curve.expect(measured) {
            Ok(v) => (None, None, Some(v)),
            Err(e) => return fail(e),
        },
    };
    for k in 0..s.samples {
        let t;
        let mut stage_err = None;
        if let Some(v) = settled {
            let smp = &v[k];
            t = smp.t;
            y[..n].copy_from_slice(&smp.y[..n]);
            eng[..n].copy_from_slice(&smp.eng[..n]);
            inputs_at(c.waves, t, &y[..n], u);
            if let Err(e) = f.eval(t, &y[..n], u, &mut dy[..n]) {
                stage_err = Some(name_component(&e, vars));
            }
        } else if let Some(v) = second {
            // The stage's x'' at (x, x'_engine); the engine's x'' along its flow.
            let smp = &v[k];
            t = smp.t;
            y[..n].copy_from_slice(&smp.y[..n]);
            y[n..2 * n].copy_from_slice(&smp.rate[..n]);
            eng[..n].copy_from_slice(&smp.eng[..n]);
            inputs_at(c.waves, t, &y[..n], u);
            if let Err(e) = f.eval(t, &y[..2 * n], u, &mut dy[..2 * n]) {
                stage_err = Some(name_component(&e, vars));
            }
            dy.copy_within(n..2 * n, 0);
        } else {
            // Along the closed form's own curve: x(t), and its x'(t) as the stage's value.
            let smp = &curve.expect("one kind")[k];
            if let Some(Err(e)) = f.closed_form(smp.t0, c.x0, &mut y[..n], &mut dy[..n]) {
                stage_err = Some(name_component(&e, vars));
            }
            match &smp.reading {
                // The closed form has no finite state here: nothing was written into the engine.
                None => {
                    t = smp.t0;
                    stage_err.get_or_insert_with(|| (None, "no finite state where the simulation read the engine".into()));
                    eng[..n].fill(0.0);
                }
                Some(r) => {
                    t = r.t;
                    eng[..n].copy_from_slice(&r.eng[..n]);
                    if s.settle.is_some() {
                        // The closed form's rate at the settled state: its x'(0) from x(0) = that state.
                        y[..n].copy_from_slice(&r.y[..n]);
                        let mut x = [0.0; MAX_X];
                        if let Some(Err(e)) = f.closed_form(0.0, &y[..n], &mut x[..n], &mut dy[..n]) {
                            stage_err = Some(name_component(&e, vars));
                        }
                    }
                }
            }
        }
        if let Some(e) = stage_err {
            if error.is_none() {
                // Along a closed form's curve the state is the stage's own: not shown.
                let at = match kind {
                    FirstOrderKind::Closed => vec![],
                    _ => vars.iter().map(|v| v.name.to_string()).zip(y[..n].iter().copied()).collect(),
                };
                let (non_finite, message) = e;
                error = Some(Reason::Unevaluable { time: t, at, non_finite, message });
            }
            dy[..n].fill(f64::NAN);
        }
        for i in 0..n {
            acc[i].add(t, dy[i] - eng[i]);
            scale[i] = scale[i].max(eng[i].abs());
            deviation[i] = deviation[i].max((eng[i] - offset.get(i).copied().unwrap_or(0.0)).abs());
        }
    }
    let components: Vec<ComponentError> =
        names.iter().zip(&acc).zip(&scale).map(|((name, a), sc)| a.finish(name, *sc, c.tol.l1_abs.value, c.tol.l1_rel.value)).collect();
    let pass = error.is_none() && components.iter().all(|c| c.pass);
    L1 { samples: s.samples, seed: s.seed, components, pass, error, engine_error: None, deviation }
}

/// An evaluation error in the notes' names: the component it makes non-finite (component k of
/// x, or of x' for a second-order stage's `[x, x']`), else the error's own message.
fn name_component(e: &EvalError, vars: &[Var]) -> (Option<String>, String) {
    match e {
        EvalError::NonFinite { component } => {
            let n = vars.len();
            let name = match vars.get(component % n.max(1)) {
                Some(v) if *component >= n => format!("{}'", v.name),
                Some(v) => v.name.to_string(),
                None => format!("component {component}"),
            };
            (Some(name), e.to_string())
        }
        other => (None, other.to_string()),
    }
}
