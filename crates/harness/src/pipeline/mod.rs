//! Layer 5: the pipeline of one system: prepare each run (every input checked before a model
//! is stepped), simulate it once ([`crate::sim::run`]), judge every stage by the checks in
//! [`CHECKS`]' order (the verdict is the first finding that fails), and collect the rows, run
//! facts, printed results and sweeps into the system's outcome. Systems run in parallel and are
//! merged in the given order, so the summary never depends on the thread count.

use crate::checks::{check, Finding, Options, RunCx, StageCx, CHECKS};
use crate::data::config::{override_params, RunConfig, SystemConfig, Waveform};
use crate::data::facts::ModelFacts;
use crate::data::metrics::energy_drift;
use crate::data::results::{self, EngineRung, InputError, ResultRow, RunInfo, RunOutcome, RungKind, Summary, SystemOutcome, Verdict};
use crate::data::traj::Grid;
use crate::data::HarnessError;
use crate::model::layout::StateLayout;
use crate::model::system::DynSystem;
use crate::sim::run::{simulate, AmpPlan, AmpRung, Prepared, RunSim};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Output points per run: enough to locate a first exceedance to 0.1 % of the horizon.
pub const GRID_POINTS: usize = 1000;

/// Where a system's files are: `<mjcf_dir>/<id>.xml` and `<data_dir>/<id>.toml`.
#[derive(Debug, Clone)]
pub struct Sources {
    pub mjcf_dir: PathBuf,
    pub data_dir: PathBuf,
}

impl Sources {
    pub fn mjcf(&self, id: &str) -> PathBuf {
        self.mjcf_dir.join(format!("{id}.xml"))
    }
    pub fn toml(&self, id: &str) -> PathBuf {
        self.data_dir.join(format!("{id}.toml"))
    }
}

fn waveforms(sys: &dyn DynSystem, layout: StateLayout, run: &RunConfig) -> Result<Vec<Waveform>, String> {
    if let Some(extra) = run.inputs.keys().find(|k| !sys.inputs().iter().any(|i| i.name == k.as_str())) {
        return Err(format!("input `{extra}` is not an input of this system"));
    }
    let names = layout.names();
    sys.inputs()
        .iter()
        .map(|i| {
            let mut w = run.inputs.get(i.name).cloned().unwrap_or(Waveform::Constant { value: 0.0 });
            w.resolve(&names).map_err(|e| format!("input `{}`: {e}", i.name))?;
            Ok(w)
        })
        .collect()
}

/// Checks a run of a data file against its system, before any model is loaded; the error is
/// the problem in words.
pub fn prepare<'s>(sys: &'s dyn DynSystem, cfg: &'s SystemConfig, run_name: &'s str) -> Result<Prepared<'s>, String> {
    let run = cfg.runs.get(run_name).ok_or_else(|| "no such run".to_string())?;
    let layout = StateLayout::of(sys.layout());
    let tol = run.tolerances(&cfg.tolerances);
    let table = cfg.params.get(&run.params).ok_or_else(|| format!("unknown parameter set `{}`", run.params))?;
    let bound = sys.bind(&run.params, table)?;
    let y0 = layout.initial_state(run)?;
    layout.run_units(run)?;
    let waves = waveforms(sys, layout, run)?;
    let sampling = run.sampling.as_ref().unwrap_or(&cfg.sampling);
    layout.check_sampling(sampling)?;
    let ladder = run.ladder();
    // L2 is judged on a grid of the run's own timestep; the L3 rungs on a coarser grid that
    // every rung lands on, a whole multiple of the L2 grid (so the truth serves both).
    let grid = match run.output_dt {
        Some(dt) => Grid::with_dt(run.horizon, &[run.timestep], dt),
        None => Grid::new(run.horizon, &[run.timestep], GRID_POINTS),
    }?;
    let coarse = grid.coarsen(&ladder)?;
    if let Some(l) = &run.penalty {
        crate::checks::penalty::check(l, &grid)?;
    }
    let mut l5_bound = None;
    if let Some(l) = &run.linearise {
        l.operating_point(&layout.names())?;
        // L5 with its own parameter values (`linearise.params`): stages bound to them.
        if let Some(over) = &l.params {
            let t = override_params(table, over.iter().map(|(k, v)| (k.as_str(), *v))).map_err(|e| format!("linearise.params: {e}"))?;
            l5_bound = Some(sys.bind(&run.params, &t).map_err(|m| format!("linearise.params: {m}"))?);
        }
    }
    let switch = crate::sim::events::run_switch(sys, run, &waves)?;
    let amp = match bound.stages().iter().any(|s| s.approx.is_some()) {
        true => Some(amp_plan(sys, cfg, run, layout, table, &y0, &waves, sampling)?),
        false => None,
    };
    Ok(Prepared {
        name: run_name,
        run,
        layout,
        tol,
        bound,
        y0,
        waves,
        sampling,
        ladder,
        grid,
        coarse,
        switch,
        l5_bound,
        amp,
        tally: Default::default(),
    })
}

/// The amplitude ladder of a run (see [`crate::checks::amplitude`]): about the operating point
/// (the run's `linearise.x_op`, else the origin), each rung's initial state, sampling box, and
/// the `[amplitude]` parameters and inputs scaled by eps.
#[allow(clippy::too_many_arguments)]
fn amp_plan<'s>(
    sys: &'s dyn DynSystem,
    cfg: &'s SystemConfig,
    run: &'s RunConfig,
    layout: StateLayout,
    table: &crate::data::config::ParamTable,
    y0: &[f64],
    waves: &[Waveform],
    sampling: &crate::data::config::Sampling,
) -> Result<AmpPlan<'s>, String> {
    let names = layout.names();
    let x_op = match &run.linearise {
        Some(l) => l.operating_point(&names)?,
        None => vec![0.0; names.len()],
    };
    let amp = run.amplitude.as_ref().or(cfg.amplitude.as_ref());
    let (params, inputs) = amp.map(|a| (&a.params[..], &a.inputs[..])).unwrap_or_default();
    // Each scaled parameter about its operating value: `linearise.params`' where given, else 0.
    let mut scaled_params = vec![];
    for name in params {
        let value = match table.get(name) {
            Some(toml::Value::Float(v)) => *v,
            Some(toml::Value::Integer(v)) => *v as f64,
            _ => return Err(format!("amplitude.params: `{name}` is not a number of the run's parameter set")),
        };
        let op = run.linearise.as_ref().and_then(|l| l.params.as_ref()).and_then(|p| p.get(name)).copied().unwrap_or(0.0);
        scaled_params.push((name.as_str(), op, value));
    }
    let input_index = |name: &str| {
        sys.inputs().iter().position(|i| i.name == name).ok_or_else(|| format!("amplitude.inputs: `{name}` is not an input of this system"))
    };
    let inputs = inputs.iter().map(|n| input_index(n)).collect::<Result<Vec<_>, _>>()?;
    let mut words =
        vec![format!("the state about ({})", names.iter().zip(&x_op).map(|(n, v)| format!("{n} = {v}")).collect::<Vec<_>>().join(", "))];
    words.extend(scaled_params.iter().map(|(n, op, _)| format!("parameter {n} about {op}")));
    words.extend(inputs.iter().map(|i| format!("input {}", sys.inputs()[*i].name)));
    let eps_list = std::iter::once(0.0).chain(crate::sim::run::AMP_EPS[1..].iter().copied());
    let rungs = eps_list
        .map(|eps| {
            let y0: Vec<f64> = y0.iter().zip(&x_op).map(|(y, op)| op + eps * (y - op)).collect();
            let mut w = waves.to_vec();
            for i in &inputs {
                w[*i] = waves[*i].scaled(eps).map_err(|e| format!("amplitude.inputs: `{}`: {e}", sys.inputs()[*i].name))?;
            }
            let bound = match scaled_params.is_empty() {
                true => None,
                false => {
                    let t = override_params(table, scaled_params.iter().map(|(n, op, v)| (*n, op + eps * (v - op))))?;
                    Some(sys.bind(&run.params, &t).map_err(|m| format!("amplitude rung {eps}: {m}"))?)
                }
            };
            Ok(AmpRung { eps, y0, waves: w, sampling: layout.scale_sampling(sampling, &x_op, eps), bound })
        })
        .collect::<Result<Vec<_>, String>>()?;
    Ok(AmpPlan { x_op, scaled: words.join("; "), rungs })
}

/// One stage of a run through every check; the verdict is the first finding that decides.
/// What the checks explain of it comes after the run's attribution ([`explain`]).
fn judge(cx: &StageCx, clock: &CheckClock) -> ResultRow {
    let st = cx.stage;
    let mut row = ResultRow::blank(cx.run.sys.id(), st.name, st.kind, st.form_name, st.seed_lines);
    let findings: Vec<Finding> = CHECKS.iter().enumerate().map(|(i, check)| clock.timed(i, || check.judge(cx, &mut row))).collect();
    match check::verdict(&findings) {
        Finding::Fail { level, component, reason } => row.fail(level, component, reason),
        Finding::NotComparable(reason) => {
            row.verdict = Verdict::NotComparable;
            row.reason = Some(reason);
        }
        Finding::Unresolved(reason) => {
            row.verdict = Verdict::Unresolved;
            row.reason = Some(reason);
        }
        Finding::Approximates => row.verdict = Verdict::Approximates,
        _ => row.verdict = Verdict::Agrees,
    }
    row
}

/// What every check explains of a judged row, once its attribution is known (a row that only
/// carries its parent's departure is not searched).
fn explain(cx: &StageCx, row: &mut ResultRow, clock: &CheckClock) {
    for (i, check) in CHECKS.iter().enumerate() {
        clock.timed(i, || check.explain(cx, row));
    }
}

/// Thread time per check of [`CHECKS`] over a run's stages (`runs[].check_seconds`): a check's
/// judging and explaining, the ladder rungs it stepped on demand included.
struct CheckClock(Vec<std::sync::atomic::AtomicU64>);

impl CheckClock {
    fn new() -> CheckClock {
        CheckClock(CHECKS.iter().map(|_| Default::default()).collect())
    }
    fn timed<T>(&self, i: usize, f: impl FnOnce() -> T) -> T {
        let t = std::time::Instant::now();
        let out = f();
        self.0[i].fetch_add(t.elapsed().as_nanos() as u64, std::sync::atomic::Ordering::Relaxed);
        out
    }
    fn seconds(&self) -> Vec<(String, f64)> {
        CHECKS
            .iter()
            .zip(&self.0)
            .map(|(c, n)| (c.name().to_string(), n.load(std::sync::atomic::Ordering::Relaxed) as f64 * 1e-9))
            .collect()
    }
}

/// Runs every check of a system on one named run.
pub fn validate_run(
    sys: &dyn DynSystem,
    cfg: &SystemConfig,
    toml: &Path,
    mjcf: &Path,
    run_name: &str,
    opts: &Options,
) -> Result<RunOutcome, HarnessError> {
    let bad = |message: String| HarnessError::Input { file: toml.to_path_buf(), message: format!("run `{run_name}`: {message}") };
    let p = prepare(sys, cfg, run_name).map_err(bad)?;
    let t0 = std::time::Instant::now();
    let sim = simulate(sys, cfg, &p, mjcf)?;
    let cx = RunCx::new(sys, cfg, &p, &sim, *opts);
    let share = t0.elapsed().as_secs_f64() / sim.stages.len().max(1) as f64;
    let clock = CheckClock::new();
    let stage_cx = |index: usize| StageCx { run: &cx, index, stage: &sim.stages[index], hand: &sim.hands[index] };
    let mut rows: Vec<ResultRow> = (0..sim.stages.len())
        .into_par_iter()
        .map(|index| {
            let t = std::time::Instant::now();
            let mut row = judge(&stage_cx(index), &clock);
            row.seconds = share + t.elapsed().as_secs_f64();
            row.run = run_name.to_string();
            row.params = p.run.params.clone();
            row
        })
        .collect();
    let decl: Vec<_> = sim.stages.iter().map(|s| (s.name, s.kind, s.derivation)).collect();
    let parents = crate::model::derivation::parents(&decl).map_err(bad)?;
    crate::checks::attribution::attribute_run(&cx, &parents, &mut rows);
    rows.par_iter_mut().enumerate().for_each(|(index, row)| {
        let t = std::time::Instant::now();
        explain(&stage_cx(index), row, &clock);
        row.seconds += t.elapsed().as_secs_f64();
    });
    // The ladders have stepped what their stages asked for: the run's steps are known now.
    let steps = sim.engine_steps();
    for row in &mut rows {
        row.engine_steps = steps;
    }
    let mut out = RunOutcome { info: run_info(sys, &p, &sim), rows, printed: vec![] };
    out.info.check_seconds = clock.seconds();
    for check in CHECKS {
        check.run(&cx, &mut out).map_err(bad)?;
    }
    Ok(out)
}

/// The facts of a run, shared by its stages.
fn run_info(sys: &dyn DynSystem, p: &Prepared, sim: &RunSim) -> RunInfo {
    let run = p.run;
    // The run's own timestep first, then the L3 rungs that were stepped.
    let own = std::iter::once((run.timestep, sim.traj()));
    let rungs: Vec<(f64, &crate::data::traj::Trajectory)> = own.chain(sim.l3.stepped()).collect();
    let energy_drift = rungs.iter().map(|(h, t)| (*h, energy_drift(&t.energy))).collect();
    let penalty_rungs = run.penalty.iter().zip(&sim.penalty).flat_map(|(l, pr)| {
        l.values
            .iter()
            .zip(&l.timesteps)
            .zip(pr.trajs.iter().zip(&pr.reused))
            .filter(|(_, (_, reused))| !**reused)
            .map(|((v, h), (t, _))| EngineRung { kind: RungKind::Penalty, timestep: *h, steps: t.steps, value: Some(*v) })
    });
    let amp_rungs = sim.amp.iter().flat_map(|a| a.stepped()).filter(|a| a.traj.steps > 0).map(|a| EngineRung {
        kind: RungKind::Amplitude,
        timestep: run.timestep,
        steps: a.traj.steps,
        value: Some(a.eps),
    });
    RunInfo {
        system: sys.id().to_string(),
        run: p.name.to_string(),
        params: run.params.clone(),
        source: run.source.clone(),
        horizon: run.horizon,
        timestep: run.timestep,
        ladder: p.ladder.clone(),
        grid_dt: p.grid.dt,
        ladder_grid_dt: p.coarse.dt,
        conservative: run.conservative,
        inputs: sys.inputs().iter().map(|i| i.name.to_string()).zip(p.waves.iter().cloned()).collect(),
        engine_steps: sim.engine_steps(),
        engine_rungs: rungs
            .iter()
            .enumerate()
            .map(|(i, (h, t))| EngineRung {
                kind: if i == 0 { RungKind::Main } else { RungKind::L3 },
                timestep: *h,
                steps: t.steps,
                value: None,
            })
            .chain(penalty_rungs)
            .chain(amp_rungs)
            .collect(),
        facts: ModelFacts::read(&sim.engine().model),
        engine_energy_drift: if run.conservative { energy_drift } else { vec![] },
        engine_stop: sim.traj().stop.map(|(t, e)| (t, e.to_string())),
        engine_failure: rungs.iter().find_map(|(_, t)| t.failure.clone()),
        tolerances: p.tol.clone(),
        seconds: p.tally.seconds().into_iter().map(|(k, v)| (k.to_string(), v)).collect(),
        check_seconds: vec![],
    }
}

/// Validates one system; a bad input ends only the run (or system) it belongs to, and a panic
/// inside it (a bug) is reported as that system's error instead of losing every report.
pub fn validate_one(sys: &dyn DynSystem, src: &Sources) -> SystemOutcome {
    validate_one_with(sys, src, &Options::default())
}

/// [`validate_one`] with the run's options.
pub fn validate_one_with(sys: &dyn DynSystem, src: &Sources, opts: &Options) -> SystemOutcome {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| validate_system(sys, src, opts))) {
        Ok(o) => o,
        Err(p) => {
            let msg = p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_default();
            SystemOutcome {
                errors: vec![InputError {
                    system: sys.id().into(),
                    file: src.toml(sys.id()).display().to_string(),
                    message: format!("internal error while validating this system (a bug, please report it): {msg}"),
                }],
                ..Default::default()
            }
        }
    }
}

/// Every run of a system (in the data file's order), then the checks' system-wide results.
fn validate_system(sys: &dyn DynSystem, src: &Sources, opts: &Options) -> SystemOutcome {
    let mut out = SystemOutcome::default();
    let toml = src.toml(sys.id());
    let mjcf = src.mjcf(sys.id());
    let err = |file: &Path, message: String| InputError { system: sys.id().into(), file: file.display().to_string(), message };
    let cfg = match SystemConfig::load(&toml) {
        Ok(c) => c,
        Err(m) => {
            out.errors.push(err(&toml, m));
            return out;
        }
    };
    // MuJoCo reads the file itself and says only FILE_NOT_FOUND: check first that it is a
    // readable regular file of a sane size, so a FIFO cannot block the run and the message says
    // what is wrong.
    if let Err(e) = crate::data::input::read(&mjcf, crate::data::input::MAX_MJCF_BYTES) {
        out.errors.push(err(&mjcf, format!("MJCF file {e}")));
        return out;
    }
    // The files the model would make MuJoCo open, through the same guards (a FIFO include would
    // hang every system).
    if let Err(e) = crate::data::input::check_mjcf_files(&mjcf, mjcf.parent().unwrap_or(Path::new("."))) {
        out.errors.push(err(&mjcf, format!("MJCF file: {e}")));
        return out;
    }
    let names: Vec<&String> = cfg.runs.keys().collect();
    let runs: Vec<Result<RunOutcome, HarnessError>> = names.par_iter().map(|r| validate_run(sys, &cfg, &toml, &mjcf, r, opts)).collect();
    for r in runs {
        match r {
            Ok(o) => {
                out.rows.extend(o.rows);
                out.runs.push(o.info);
                out.printed.extend(o.printed);
            }
            Err(HarnessError::Input { file, message }) => out.errors.push(err(&file, message)),
            Err(e) => out.errors.push(err(&mjcf, e.to_string())),
        }
    }
    let whole = crate::sim::sweeps::measure_all(sys, &cfg, &mjcf);
    for check in CHECKS {
        check.system(sys, &cfg, &whole, opts, &mut out);
    }
    // A broken model fails every run the same way: say it once.
    let mut seen = std::collections::BTreeSet::new();
    out.errors.retain(|e| seen.insert((e.file.clone(), e.message.clone())));
    out
}

/// Validates systems in parallel, merging in the given order so the summary never depends on
/// the thread count; `done` sees each system's outcome as it finishes.
pub fn validate(
    systems: &[&dyn DynSystem],
    src: &Sources,
    opts: &Options,
    done: &(dyn Fn(&dyn DynSystem, &SystemOutcome) + Sync),
) -> Summary {
    let outcomes: Vec<SystemOutcome> = systems
        .par_iter()
        .map(|s| {
            let o = validate_one_with(*s, src, opts);
            done(*s, &o);
            o
        })
        .collect();
    let mut summary = Summary {
        schema_version: results::SCHEMA_VERSION,
        mujoco_version: mujoco::version(),
        wall_seconds: 0.0,
        diagnosis_seconds: 0.0,
        systems: vec![],
        results: vec![],
        runs: vec![],
        errors: vec![],
        printed: vec![],
        sweeps: vec![],
        baseline: None,
        files: vec![],
        // Counted when the summary is made final (`analysis::finish`).
        counts: Default::default(),
    };
    for (s, o) in systems.iter().zip(outcomes) {
        let stages: Vec<&str> = s.stage_names().into_iter().chain(s.quantity_names()).collect();
        summary.systems.push(results::chain(s.id(), s.title(), &stages, &o.rows));
        summary.diagnosis_seconds += o.diagnosis_seconds + o.rows.iter().map(|r| r.diagnosis_seconds).sum::<f64>();
        summary.results.extend(o.rows);
        summary.runs.extend(o.runs);
        summary.errors.extend(o.errors);
        summary.printed.extend(o.printed);
        summary.sweeps.extend(o.sweeps);
    }
    summary
}
