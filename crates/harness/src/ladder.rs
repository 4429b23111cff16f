//! The validation ladder for one (system, run): the engine is stepped once per timestep and shared
//! by every stage; each stage then goes through L1 (accelerations at sampled states), L2 (same-h
//! RK4 trajectory), L3 (timestep ladder against the stage's DOP853 reference, fitted order) and
//! L4 (MuJoCo's energy on the hand trajectory, conservative runs only).

use crate::config::{RunConfig, Sampling, SystemConfig, Tolerances, Waveform};
use crate::engine::{Engine, ModelFacts};
use crate::first_order::{self, is_first_order};
use crate::forms::StageFn;
use crate::integrate::{inputs_at, reference, rk4};
use crate::metrics::{fit_order, ComponentError, ErrorAcc};
use crate::report::{Level, EngineRung, Monitor, ResultRow, Rung, RunInfo, Series, Verdict, Violation, L1, L2, L3, L4};
use crate::system::{BoundParams, BoundStage, DynSystem, MAX_X};
use crate::traj::{Failure, Grid, Side, Trajectory};
use crate::HarnessError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::path::Path;

/// Output points per run: enough to locate a first exceedance to 0.1 % of the horizon.
pub const GRID_POINTS: usize = 1000;

/// What one run yields: its facts and one row per stage.
pub struct RunOutcome {
    pub info: RunInfo,
    pub rows: Vec<ResultRow>,
    /// The printed results this run reproduces (see [`crate::reference`]).
    pub references: Vec<crate::reference::ReferenceRow>,
}

/// Names of the canonical state's components: `q` then `q'`.
pub fn state_names(sys: &dyn DynSystem) -> Vec<String> {
    if is_first_order(sys) {
        return first_order::state_names(sys);
    }
    let c = sys.coords();
    c.iter().map(|c| c.name.to_string()).chain(c.iter().map(|c| format!("{}'", c.name))).collect()
}

fn derivative_names(sys: &dyn DynSystem) -> Vec<String> {
    state_names(sys).into_iter().map(|s| format!("{s}'")).collect()
}

fn initial_state(sys: &dyn DynSystem, run: &RunConfig) -> Result<Vec<f64>, String> {
    if is_first_order(sys) {
        return first_order::initial_state(sys, run);
    }
    if let Some(k) = run.x0.keys().next() {
        return Err(format!("x0 names `{k}`, but this system's state is [q, q']: give q0 and qd0"));
    }
    let n = sys.coords().len();
    let mut y = vec![0.0; 2 * n];
    for (part, map, off) in [("q0", &run.q0, 0), ("qd0", &run.qd0, n)] {
        for (k, c) in sys.coords().iter().enumerate() {
            y[off + k] = *map.get(c.name).ok_or_else(|| format!("{part} has no value for `{}`", c.name))?;
        }
        if let Some(extra) = map.keys().find(|k| !sys.coords().iter().any(|c| c.name == k.as_str())) {
            return Err(format!("{part} names `{extra}`, which is not a coordinate of this system"));
        }
    }
    if y.iter().any(|v| !v.is_finite()) {
        return Err("initial state is not finite".into());
    }
    Ok(y)
}

fn waveforms(sys: &dyn DynSystem, run: &RunConfig) -> Result<Vec<Waveform>, String> {
    if let Some(extra) = run.inputs.keys().find(|k| !sys.inputs().iter().any(|i| i.name == k.as_str())) {
        return Err(format!("input `{extra}` is not an input of this system"));
    }
    let names = state_names(sys);
    sys.inputs()
        .iter()
        .map(|i| {
            let mut w = run.inputs.get(i.name).cloned().unwrap_or(Waveform::Constant { value: 0.0 });
            w.resolve(&names).map_err(|e| format!("input `{}`: {e}", i.name))?;
            Ok(w)
        })
        .collect()
}

fn check_sampling(sys: &dyn DynSystem, s: &Sampling) -> Result<(), String> {
    if is_first_order(sys) {
        return first_order::check_sampling(sys, s);
    }
    for c in sys.coords() {
        for (part, m) in [("q", &s.q), ("qd", &s.qd)] {
            let r = m.get(c.name).ok_or_else(|| format!("sampling.{part} has no range for `{}`", c.name))?;
            if !(r[0].is_finite() && r[1].is_finite() && r[0] <= r[1]) {
                return Err(format!("sampling.{part}.{} must be [low, high] with low <= high", c.name));
            }
        }
    }
    if s.samples == 0 {
        return Err("sampling.samples must be positive".into());
    }
    Ok(())
}

/// Everything a run needs before any model is stepped, checked: a bad data file fails here with
/// a message, never later.
pub struct Prepared<'s> {
    pub run: &'s RunConfig,
    pub tol: Tolerances,
    pub bound: Box<dyn BoundParams + 's>,
    pub y0: Vec<f64>,
    pub waves: Vec<Waveform>,
    pub sampling: &'s Sampling,
    pub ladder: Vec<f64>,
    pub grid: Grid,
    pub coarse: Grid,
    /// The run's timestep first, then the other ladder rungs.
    pub hs: Vec<f64>,
}

/// Checks a run of a data file against its system (the part of `validate_run` that needs no
/// model); the error is the problem in words.
pub fn prepare<'s>(sys: &'s dyn DynSystem, cfg: &'s SystemConfig, run_name: &str) -> Result<Prepared<'s>, String> {
    let run = cfg.runs.get(run_name).ok_or_else(|| "no such run".to_string())?;
    let tol = run.tolerances(&cfg.tolerances);
    let table = cfg.params.get(&run.params).ok_or_else(|| format!("unknown parameter set `{}`", run.params))?;
    let bound = sys.bind(&run.params, table)?;
    let y0 = initial_state(sys, run)?;
    let waves = waveforms(sys, run)?;
    let sampling = run.sampling.as_ref().unwrap_or(&cfg.sampling);
    check_sampling(sys, sampling)?;
    let ladder = run.ladder();
    // L2 is judged on a grid of the run's own timestep; the L3 rungs on a coarser grid that
    // every rung lands on, a whole multiple of the L2 grid (so the reference serves both).
    let grid = match run.output_dt {
        Some(dt) => Grid::with_dt(run.horizon, &[run.timestep], dt),
        None => Grid::new(run.horizon, &[run.timestep], GRID_POINTS),
    }?;
    let coarse = grid.coarsen(&ladder)?;
    if let Some(l) = &run.penalty {
        crate::penalty::check(l, &grid)?;
    }
    if let Some(l) = &run.linearise {
        crate::linearise::operating_point(l, &state_names(sys))?;
    }
    let mut hs = vec![run.timestep];
    hs.extend(ladder.iter().filter(|h| **h != run.timestep));
    Ok(Prepared { run, tol, bound, y0, waves, sampling, ladder, grid, coarse, hs })
}

/// Runs every stage of a system on one named run.
pub fn validate_run(
    sys: &dyn DynSystem,
    cfg: &SystemConfig,
    toml: &Path,
    mjcf: &Path,
    run_name: &str,
) -> Result<RunOutcome, HarnessError> {
    let bad = |message: String| HarnessError::Input { file: toml.to_path_buf(), message: format!("run `{run_name}`: {message}") };
    let Prepared { run, tol, bound, y0, waves, sampling, ladder, grid, coarse, hs } = prepare(sys, cfg, run_name).map_err(bad)?;
    let engines = hs
        .iter()
        .map(|h| Engine::load(sys, &*bound, mjcf, *h))
        .collect::<Result<Vec<_>, _>>()?;
    let n = sys.coords().len();
    // A second-order stage of a first-order state integrates [x, x']: the events see x.
    let nx0 = y0.len();
    let switch = crate::events::run_switch(sys, run, &waves).map_err(bad)?;
    let stop = crate::events::SystemStops { bound: &*bound, events: sys.events(), n, nx: nx0, switch };
    let stages = bound.stages();
    // The hand integrations need nothing from the engine: run both sides at once, so the cores
    // stay busy while the longest engine rung steps.
    let ((trajs, penalty_rungs), hands) = rayon::join(
        || {
            rayon::join(
                || {
                    engines
                        .par_iter()
                        .enumerate()
                        .map(|(i, e)| e.simulate(&waves, &y0, if i == 0 { &grid } else { &coarse }, &stop))
                        .collect::<Result<Vec<_>, _>>()
                },
                // The penalty ladder's engine runs, shared by the stages.
                || run.penalty.as_ref().map(|l| crate::penalty::simulate(sys, run, &cfg.params[&run.params], l, mjcf, &waves, &y0, &grid, &stop)),
            )
        },
        || {
            stages
                .par_iter()
                .map(|st| {
                    if st.f.closed_form(0.0, &y0, &mut vec![0.0; nx0], &mut vec![0.0; nx0]).is_some() {
                        // A closed form is exact on the grid: its own RK4 and reference.
                        let exact = first_order::closed_trajectory(&*st.f, &y0, &grid, &stop);
                        return Hand { rk4: exact.clone(), reference: exact };
                    }
                    let mut u0 = [0.0; 8];
                    inputs_at(&waves, 0.0, &y0, &mut u0[..waves.len()]);
                    let ys = st.f.augmented_initial(0.0, &y0, &u0[..waves.len()]).unwrap_or_else(|| y0.clone());
                    let (hand, refr) = rayon::join(
                        || rk4(&*st.f, &waves, &ys, &grid, run.timestep, &stop),
                        || reference(&*st.f, &waves, &ys, &grid, run.timestep, &stop),
                    );
                    // Compared on the system's state (x of a second-order stage's [x, x']).
                    Hand { rk4: hand.head(nx0), reference: refr.head(nx0) }
                })
                .collect::<Vec<_>>()
        },
    );
    let trajs = trajs?;
    let i_run = 0;
    let (penalty_trajs, penalty_reused) = match penalty_rungs.transpose()? {
        Some(r) => {
            let (t, reused) = crate::penalty::share(r, &trajs[i_run]);
            (Some(t), reused)
        }
        None => (None, vec![]),
    };
    let names = state_names(sys);
    // L5 with its own parameter values (`linearise.params`): a model and stages bound to them.
    let l5_bound = match run.linearise.as_ref().and_then(|l| l.params.as_ref()) {
        Some(over) => {
            let mut t = cfg.params[&run.params].clone();
            for (k, v) in over {
                if !t.contains_key(k) {
                    return Err(bad(format!("linearise.params names `{k}`, which is not in the run's parameter set")));
                }
                t.insert(k.clone(), toml::Value::Float(*v));
            }
            Some(sys.bind(&run.params, &t).map_err(|m| bad(format!("linearise.params: {m}")))?)
        }
        None => None,
    };
    let l5_engine_model = match &l5_bound {
        Some(b) => Some(Engine::load(sys, &**b, mjcf, run.timestep)?),
        None => None,
    };
    let l5_stages = l5_bound.as_ref().map(|b| b.stages());
    let l5_engine = run.linearise.as_ref().map(|l| {
        let x_op = crate::linearise::operating_point(l, &names).expect("checked in prepare");
        let e = crate::linearise::engine_side(l5_engine_model.as_ref().unwrap_or(&engines[i_run]), &x_op, l.eps);
        (x_op, e)
    });
    let printed = bound.printed_eigenvalues();
    // Every MuJoCo step the run took: its timestep ladder and its penalty ladder.
    // (A penalty rung that is the run's own model reuses its trajectory and takes no steps.)
    let penalty_steps: u64 = penalty_trajs.iter().flatten().zip(&penalty_reused).filter(|(_, r)| !**r).map(|(t, _)| t.steps).sum();
    let engine_steps: u64 = trajs.iter().map(|t| t.steps).sum::<u64>() + penalty_steps;
    let ctx = Ctx { sys, run, tol: &tol, sampling, grid, coarse, waves: &waves, y0: &y0, engine: &engines[i_run], settled: Default::default(), samples: Default::default() };
    let names = state_names(sys);
    let hand_trajs: Vec<(&str, &Trajectory)> = stages.iter().zip(&hands).map(|(st, h)| (st.name, &h.rk4)).collect();
    let references = cfg
        .reference
        .iter()
        .enumerate()
        .filter(|(_, c)| c.run == run_name)
        .map(|(k, c)| crate::reference::evaluate(sys.id(), k, c, &names, sys.monitors(), run.horizon, &trajs[i_run], &hand_trajs))
        .collect();
    let mut rows: Vec<ResultRow> = stages
        .par_iter()
        .zip(&hands)
        .enumerate()
        .map(|(i_stage, (st, hand))| {
            let mut row = judge(&ctx, st, hand, &trajs[i_run], &ladder, &hs, &trajs);
            if let (Some(l), Some(pt)) = (&run.penalty, &penalty_trajs) {
                row.penalty = Some(crate::penalty::judge(l, &names, &hand.reference, pt, &trajs[i_run].scales()));
            }
            if let (Some(l), Some((x_op, e))) = (&run.linearise, &l5_engine) {
                let c5 = crate::linearise::L5Inputs { cfg: l, names: &names, x_op, engine: e, printed: &printed, eng_traj: &trajs[i_run] };
                let f5 = l5_stages.as_ref().map(|s| &*s[i_stage].f).unwrap_or(&*st.f);
                row.l5 = Some(crate::linearise::judge(&c5, f5, &hand.reference));
            }
            // The penalty ladder is judged with L3 (a ladder of the model), L5 after every level.
            if row.verdict == Verdict::Agrees {
                if let Some(p) = row.penalty.as_ref().filter(|p| !p.pass) {
                    let (c, n) = (p.component.clone(), Some(p.note.clone()));
                    row.fail(Level::L3, c, n);
                } else if let Some(l5) = row.l5.as_ref().filter(|l| !l.pass) {
                    let (c, n) = (l5.growth.as_ref().map(|g| g.component.clone()).or_else(|| Some("eigenvalues".into())), Some(l5.note.clone()));
                    row.fail(Level::L5, c, n);
                }
            }
            row.run = run_name.to_string();
            row.params = run.params.clone();
            row.engine_steps = engine_steps;
            row
        })
        .collect();
    // Printed quantities against the engine's readings (systems that declare any).
    let channels = sys.quantity_channels().len();
    rows.extend(crate::quantities::validate_run(&engines[i_run], sys.id(), channels, cfg, run_name, &run.params, &waves, &y0, &grid).map_err(bad)?);
    let energy_drift = hs
        .iter()
        .zip(&trajs)
        .map(|(h, t)| (*h, energy_drift(&t.energy)))
        .collect();
    let info = RunInfo {
        system: sys.id().to_string(),
        run: run_name.to_string(),
        params: run.params.clone(),
        source: run.source.clone(),
        horizon: run.horizon,
        timestep: run.timestep,
        ladder,
        grid_dt: grid.dt,
        ladder_grid_dt: coarse.dt,
        conservative: run.conservative,
        inputs: sys.inputs().iter().map(|i| i.name.to_string()).zip(waves.iter().cloned()).collect(),
        engine_steps,
        engine_rungs: hs
            .iter()
            .zip(&trajs)
            .map(|(h, t)| EngineRung { timestep: *h, steps: t.steps, penalty: None })
            .chain(run.penalty.iter().zip(&penalty_trajs).flat_map(|(l, pt)| {
                l.values
                    .iter()
                    .zip(&l.timesteps)
                    .zip(pt.iter().zip(&penalty_reused))
                    .filter(|(_, (_, reused))| !**reused)
                    .map(|((v, h), (t, _))| EngineRung { timestep: *h, steps: t.steps, penalty: Some(*v) })
            }))
            .collect(),
        facts: ModelFacts::read(&engines[i_run].model),
        engine_energy_drift: if run.conservative { energy_drift } else { vec![] },
        engine_stop: trajs[i_run].stop.map(|(t, e)| (t, e.to_string())),
        engine_failure: trajs.iter().find_map(|t| t.failure.clone()),
        tolerances: tol.clone(),
    };
    Ok(RunOutcome { info, rows, references })
}

/// Relative energy drift of a recorded engine trajectory: max |E - E0| over the energy scale.
fn energy_drift(e: &[[f64; 2]]) -> f64 {
    if e.is_empty() {
        return 0.0;
    }
    let e0 = e[0][0] + e[0][1];
    let drift = e.iter().map(|x| (x[0] + x[1] - e0).abs()).fold(0.0, f64::max);
    drift / energy_scale(e)
}

/// Largest kinetic energy plus the range of the potential: the energy that moves in the run.
fn energy_scale(e: &[[f64; 2]]) -> f64 {
    let kmax = e.iter().map(|x| x[1]).fold(0.0, f64::max);
    let (lo, hi) = e.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| (l.min(x[0]), h.max(x[0])));
    (kmax + (hi - lo)).max(f64::MIN_POSITIVE)
}

struct Ctx<'a> {
    sys: &'a dyn DynSystem,
    run: &'a RunConfig,
    tol: &'a Tolerances,
    sampling: &'a Sampling,
    grid: Grid,
    /// The L3 grid: a whole multiple of `grid`.
    coarse: Grid,
    waves: &'a [Waveform],
    y0: &'a [f64],
    engine: &'a Engine<'a>,
    /// L1's settled samples of a first-order penalty run, shared by its stages.
    settled: first_order::SettledCache,
    /// L1's engine side of a second-order run, shared by its stages ([`Sample`]).
    samples: SampleCache,
}

/// A sampled state with MuJoCo's y' and energies there. The run's seed draws the same states for
/// every stage, so the engine is evaluated there once per run, for all its stages: in the same
/// order on one `Data`, as each stage's own loop did (constraint warm starts included), so the
/// figures are those of a loop per stage.
struct Sample {
    t: f64,
    y: [f64; MAX_X],
    eng: [f64; MAX_X],
    /// `[potential, kinetic]` as `Data::energy` gives them.
    energy: [f64; 2],
}

/// Filled by the first stage to reach L1; an engine failure is every stage's failure.
type SampleCache = std::sync::OnceLock<Result<Vec<Sample>, Failure>>;

/// The engine at the run's seeded L1 states (box `sampling.q`, `sampling.qd`, time in the horizon).
fn engine_samples(c: &Ctx) -> Result<Vec<Sample>, Failure> {
    let sys = c.sys;
    let n = sys.coords().len();
    let nx = 2 * n;
    let s = c.sampling;
    let failure = |time: f64, message: String| Failure { side: Side::Engine, time, message };
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let mut data = c.engine.data(c.waves).map_err(|e| failure(0.0, e.to_string()))?;
    (0..s.samples)
        .map(|_| {
            let t = rng.random_range(0.0..c.run.horizon);
            let mut y = [0.0; MAX_X];
            for (i, co) in sys.coords().iter().enumerate() {
                let [lo, hi] = s.q[co.name];
                y[i] = if lo < hi { rng.random_range(lo..hi) } else { lo };
                let [lo, hi] = s.qd[co.name];
                y[n + i] = if lo < hi { rng.random_range(lo..hi) } else { lo };
            }
            c.engine.forward_at(&mut data, t, &y[..nx]).map_err(|e| failure(t, e.to_string()))?;
            let mut eng = [0.0; MAX_X];
            eng[..n].copy_from_slice(&y[n..nx]);
            c.engine.read_acc(&data, &mut eng[n..nx]);
            Ok(Sample { t, y, eng, energy: data.energy() })
        })
        .collect()
}

/// A stage's own integrations: RK4 at the run's timestep and the DOP853 reference.
struct Hand {
    rk4: Trajectory,
    reference: Trajectory,
}

fn judge(c: &Ctx, st: &BoundStage, hand: &Hand, eng: &Trajectory, ladder: &[f64], hs: &[f64], trajs: &[Trajectory]) -> ResultRow {
    let mut row = ResultRow::new(c.sys.id(), st);
    let l1 = if is_first_order(c.sys) {
        let run = first_order::L1Run {
            sys: c.sys,
            engine: c.engine,
            waves: c.waves,
            sampling: c.sampling,
            horizon: c.run.horizon,
            timestep: c.run.timestep,
            tol: c.tol,
            x0: c.y0,
            settled: &c.settled,
        };
        first_order::level1(&run, &*st.f)
    } else {
        level1(c, &*st.f)
    };
    if let Some(f) = &eng.failure {
        // Nothing to compare a trajectory with.
        row.verdict = Verdict::NotComparable;
        row.reason = Some(format!("engine failed at t = {:.6} s: {}", f.time, f.message));
        row.l1 = Some(l1);
        return row;
    }
    let refr = &hand.reference;
    let hand = &hand.rk4;
    let mut l2 = level2(c, hand, eng);
    l2.monitors = monitors(c, &*st.f, hand, eng);
    l2.event = crate::events::compare(
        c.sys.events(),
        hand.switched.or(hand.stop),
        eng.switched.or(eng.stop),
        refr.switched.or(refr.stop),
        c.tol.event_time.as_ref().map(|t| t.value),
    );
    if l2.event.as_ref().is_some_and(|e| !e.pass) {
        l2.pass = false;
    }
    row.series = Some(series(c, hand, eng, &l2));
    let l3 = level3(c, refr, ladder, hs, trajs, &eng.scales());
    let l4 = if c.run.conservative {
        let mut l4 = level4(c, refr);
        l4.invariants = first_order::invariant_drifts(c.sys, c.engine, c.tol, eng, refr);
        Some(l4)
    } else {
        None
    };
    let failing_invariant = l4.as_ref().and_then(|l| l.invariants.iter().find(|i| !i.pass));
    // The first level that fails decides; an engine failure makes the run not comparable.
    if let Some(f) = l2.engine_failure.as_ref().or(l1.engine_error.as_ref()) {
        row.verdict = Verdict::NotComparable;
        row.reason = Some(format!("engine failed at t = {:.6} s: {}", f.time, f.message));
    } else if !l1.pass {
        row.fail(Level::L1, l1.failing_component(), l1.reason());
    } else if !l2.pass {
        row.fail(Level::L2, l2.failing_component(), l2.reason());
    } else if !l3.pass {
        row.fail(Level::L3, l3.component.clone(), Some(l3.note.clone()));
    } else if let Some(l4) = l4.as_ref().filter(|l| !l.pass) {
        row.fail(Level::L4, Some("energy".into()), Some(format!("energy drift {:.3e} of its scale", l4.rel)));
    } else if let Some(i) = failing_invariant {
        let reason = match (&i.error, i.tolerance) {
            (Some(e), _) => e.clone(),
            (None, None) => format!("the data file gives no tolerance for invariant `{}`", i.name),
            (None, Some(t)) => format!(
                "{} drift: engine {:.3e}, hand {} of its size > tolerance {t:.3e}",
                i.name,
                i.engine_rel,
                i.hand_rel.map(|h| format!("{h:.3e}")).unwrap_or_else(|| "n/a".into())
            ),
        };
        row.fail(Level::L4, Some(i.name.clone()), Some(reason));
    } else {
        row.verdict = Verdict::Agrees;
    }
    row.l1 = Some(l1);
    row.l2 = Some(l2);
    row.l3 = Some(l3);
    row.l4 = l4;
    row
}

/// L1: the stage's y' against MuJoCo's at seeded states in the sampling box.
fn level1(c: &Ctx, f: &dyn StageFn) -> L1 {
    let sys = c.sys;
    let n = sys.coords().len();
    let nx = 2 * n;
    let s = c.sampling;
    let mut names = derivative_names(sys);
    let samples = match c.samples.get_or_init(|| engine_samples(c)) {
        Ok(v) => v,
        Err(e) => return L1::engine_failed(s.samples, e.clone()),
    };
    let with_energy = c.engine.model.energy_enabled() && f.energy(0.0, c.y0).is_some();
    if with_energy {
        names.push("T".into());
        names.push("V".into());
    }
    let mut acc: Vec<ErrorAcc> = names.iter().map(|_| ErrorAcc::default()).collect();
    let mut scale = vec![0.0f64; names.len()];
    let mut dy = [0.0; MAX_X];
    let mut u = [0.0; 8];
    let mut v0: Option<(f64, f64)> = None;
    let mut error = None;
    for Sample { t, y, eng, energy: [pe, ke] } in samples {
        let t = *t;
        inputs_at(c.waves, t, &y[..nx], &mut u[..c.waves.len()]);
        if let Err(e) = f.eval(t, &y[..nx], &u[..c.waves.len()], &mut dy[..nx]) {
            let at: Vec<String> = state_names(sys).iter().zip(&y[..nx]).map(|(k, v)| format!("{k} = {v:.6}")).collect();
            error = Some(format!("stage cannot be evaluated at t = {t:.6}, {}: {e}", at.join(", ")));
            dy[..nx].fill(f64::NAN);
        }
        for i in 0..nx {
            acc[i].add(t, dy[i] - eng[i]);
            scale[i] = scale[i].max(eng[i].abs());
        }
        if with_energy {
            let (tk, vk) = f.energy(t, &y[..nx]).expect("energy stage");
            let (pe, ke) = (*pe, *ke);
            let (v_ref, pe_ref) = *v0.get_or_insert((vk, pe));
            acc[nx].add(t, tk - ke);
            acc[nx + 1].add(t, (vk - v_ref) - (pe - pe_ref));
            scale[nx] = scale[nx].max(ke.abs());
            scale[nx + 1] = scale[nx + 1].max((pe - pe_ref).abs());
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

/// Component errors between two trajectories over their common points, relative to `scales`.
fn compare(names: &[String], a: &Trajectory, b: &Trajectory, scales: &[f64], abs: f64, rel: f64, keep: bool) -> Vec<ComponentError> {
    let m = a.len().min(b.len());
    names
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let mut acc = ErrorAcc::with_capacity(if keep { m } else { 0 });
            for k in 0..m {
                acc.add(b.t[k], a.state(k)[i] - b.state(k)[i]);
            }
            acc.finish(name, scales[i], abs, rel)
        })
        .collect()
}

/// L2: our RK4 and MuJoCo's at the same h over the run.
fn level2(c: &Ctx, hand: &Trajectory, eng: &Trajectory) -> L2 {
    let names = state_names(c.sys);
    let components = compare(&names, hand, eng, &eng.scales(), c.tol.l2_abs.value, c.tol.l2_rel.value, true);
    let stop_mismatch = hand.stop.map(|s| s.1) != eng.stop.map(|s| s.1);
    let violation = (!eng.violation.is_empty()).then(|| {
        let max_abs = eng.violation.iter().map(|v| v.abs()).fold(0.0, |a: f64, b| if b.is_nan() { f64::INFINITY } else { a.max(b) });
        let tolerance = c.tol.violation.as_ref().map(|t| t.value);
        Violation { max_abs, tolerance, pass: tolerance.is_some_and(|t| max_abs <= t) }
    });
    let pass = hand.failure.is_none()
        && eng.failure.is_none()
        && !stop_mismatch
        && components.iter().all(|c| c.pass)
        && violation.as_ref().is_none_or(|v| v.pass);
    L2 {
        timestep: c.run.timestep,
        points: hand.len().min(eng.len()),
        hand_steps: hand.steps,
        components,
        pass,
        hand_stop: hand.stop.map(|(t, e)| (t, e.to_string())),
        engine_stop: eng.stop.map(|(t, e)| (t, e.to_string())),
        hand_failure: hand.failure.clone(),
        engine_failure: eng.failure.clone(),
        violation,
        monitors: vec![],
        event: None,
    }
}

/// The system's monitors along the hand RK4 trajectory (with the stage's own accelerations)
/// and the engine's, and when each changes sign.
fn monitors(c: &Ctx, f: &dyn StageFn, hand: &Trajectory, eng: &Trajectory) -> Vec<Monitor> {
    let names = c.sys.monitors();
    let m = names.len();
    if m == 0 {
        return vec![];
    }
    let (n, nx) = (c.sys.coords().len(), hand.nx);
    let points = hand.len().min(eng.len()).min(eng.monitors.len() / m);
    let mut vals = Vec::with_capacity(points * m);
    let (mut dy, mut u, mut out) = ([0.0; MAX_X], [0.0; 8], [0.0; 8]);
    for k in 0..points {
        inputs_at(c.waves, hand.t[k], hand.state(k), &mut u[..c.waves.len()]);
        if f.eval(hand.t[k], hand.state(k), &u[..c.waves.len()], &mut dy[..nx]).is_err() {
            dy[..nx].fill(f64::NAN);
        }
        c.engine.bound.monitor_hand(hand.state(k), &dy[n..nx], &mut out[..m]);
        vals.extend_from_slice(&out[..m]);
    }
    names
        .iter()
        .enumerate()
        .map(|(i, name)| Monitor::new(name, &hand.t[..points], &vals, &eng.monitors[..points * m], m, i))
        .collect()
}

fn series(c: &Ctx, hand: &Trajectory, eng: &Trajectory, l2: &L2) -> Series {
    let m = hand.len().min(eng.len());
    let nx = hand.nx;
    Series {
        names: state_names(c.sys),
        t: eng.t[..m].to_vec(),
        hand: hand.y[..m * nx].to_vec(),
        engine: eng.y[..m * nx].to_vec(),
        tolerance: l2.components.iter().map(|c| c.tolerance).collect(),
        violation: eng.violation.get(..m).map(|v| v.to_vec()).unwrap_or_default(),
    }
}

/// L3: MuJoCo at each ladder timestep against the stage's DOP853 reference; the fitted order.
/// Every rung is measured against the same scales (the engine's ranges at the run's timestep), so
/// the fitted slope is the order of the error itself.
fn level3(c: &Ctx, refr: &Trajectory, ladder: &[f64], hs: &[f64], trajs: &[Trajectory], scales: &[f64]) -> L3 {
    let names = state_names(c.sys);
    let floor = c.tol.l3_floor.value;
    let min_order = c.tol.l3_min_order.value;
    let every = (c.coarse.dt / c.grid.dt).round() as usize;
    let refr = refr.subsample(every);
    let rungs: Vec<Rung> = ladder
        .iter()
        .map(|h| {
            let i = hs.iter().position(|x| x == h).expect("rung simulated");
            // The run's own timestep was simulated on the fine grid: take every `every`-th point.
            let sub;
            let t = if i == 0 {
                sub = trajs[0].subsample(every);
                &sub
            } else {
                &trajs[i]
            };
            let comps = compare(&names, t, &refr, scales, 0.0, 0.0, false);
            let worst = comps.iter().max_by(|a, b| a.max_rel.total_cmp(&b.max_rel));
            // A run both sides end at the same stop event may end on neighbouring output points
            // (the event falls on either side of one): compare the points they share.
            let same_stop = t.stop.is_some() && t.stop.map(|s| s.1) == refr.stop.map(|s| s.1) && t.len().abs_diff(refr.len()) <= 1;
            let complete = t.failure.is_none() && refr.failure.is_none() && (t.len() == refr.len() || same_stop);
            Rung {
                h: *h,
                max_rel_error: if complete { worst.map(|w| w.max_rel).unwrap_or(0.0) } else { f64::INFINITY },
                component: worst.map(|w| w.component.clone()),
                engine_steps: t.steps,
            }
        })
        .collect();
    let above: Vec<&Rung> = rungs.iter().filter(|r| !(r.max_rel_error <= floor)).collect();
    let order = fit_order(
        &above.iter().map(|r| r.h).collect::<Vec<_>>(),
        &above.iter().map(|r| r.max_rel_error).collect::<Vec<_>>(),
    );
    let finest_component = rungs.last().and_then(|r| r.component.clone());
    let (pass, note) = if let Some(f) = &refr.failure {
        (false, format!("the reference could not be integrated: {} at t = {:.6} s", f.message, f.time))
    } else if rungs.iter().any(|r| r.max_rel_error.is_infinite()) {
        (false, "a rung did not complete".to_string())
    } else if above.len() < 2 {
        (true, format!("errors at the round-off floor ({floor:e}) on {} of {} rungs; no order fitted", rungs.len() - above.len(), rungs.len()))
    } else {
        let p = order.unwrap_or(0.0);
        let ok = p >= min_order;
        let what = if ok { "converges" } else { "plateau: the engine does not converge to this stage" };
        (ok, format!("fitted order {p:.2} (least {min_order}): {what}"))
    };
    L3 {
        rungs,
        order,
        min_order,
        floor,
        pass,
        component: if pass { None } else { finest_component },
        note,
    }
}

/// L4: MuJoCo's own energy evaluated along the stage's reference trajectory.
fn level4(c: &Ctx, refr: &Trajectory) -> L4 {
    let mut data = match c.engine.data(&[]) {
        Ok(d) => d,
        Err(e) => return L4::failed(e.to_string()),
    };
    let mut e = Vec::with_capacity(refr.len());
    for k in 0..refr.len() {
        if let Err(err) = c.engine.forward_at(&mut data, refr.t[k], refr.state(k)) {
            return L4::failed(err.to_string());
        }
        e.push(data.energy());
    }
    let scale = energy_scale(&e);
    let rel = energy_drift(&e);
    let pass = rel <= c.tol.l4_rel.value && refr.failure.is_none();
    L4 { points: e.len(), rel, scale, tolerance: c.tol.l4_rel.value, pass, error: None, invariants: vec![] }
}

/// Runs every run of a system, in the data file's order.
pub fn validate_system(sys: &dyn DynSystem, cfg: &SystemConfig, toml: &Path, mjcf: &Path) -> Vec<Result<RunOutcome, HarnessError>> {
    let names: Vec<&String> = cfg.runs.keys().collect();
    names.par_iter().map(|r| validate_run(sys, cfg, toml, mjcf, r)).collect()
}
