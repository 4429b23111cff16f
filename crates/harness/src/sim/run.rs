//! Every rung of one (system, run), simulated once and shared by every check: the engine at
//! each timestep of the ladder, the penalty ladder's engine runs, L5's model where the run
//! gives L5 parameters of its own, and each stage's hand integrations (RK4 at the run's
//! timestep and the DOP853 truth). The hand side needs nothing from the engine, so both sides
//! run at once and the cores stay busy while the longest engine rung steps.

use crate::data::config::{RunConfig, Sampling, SystemConfig, Tolerances, Waveform};
use crate::data::results::EngineL5;
use crate::data::traj::{Grid, Trajectory};
use crate::data::HarnessError;
use crate::model::events::EventSpec;
use crate::model::layout::StateLayout;
use crate::model::system::{invariant_width, BoundParams, BoundStage, DynSystem, MAX_INPUTS, MAX_INVARIANT_WIDTH};
use crate::sim::engine::Engine;
use crate::sim::events::SystemStops;
use crate::sim::integrate::{closed_trajectory, inputs_at, rk4, truth};
use crate::sim::samples::{Draw, L1Samples};
use crate::sim::tally::{Part, Tally};
use rayon::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

/// A run checked against its system before any model is stepped: a bad data file fails while
/// this is made, never later.
pub struct Prepared<'s> {
    pub name: &'s str,
    pub run: &'s RunConfig,
    pub layout: StateLayout,
    pub tol: Tolerances,
    pub bound: Box<dyn BoundParams + 's>,
    pub y0: Vec<f64>,
    pub waves: Vec<Waveform>,
    pub sampling: &'s Sampling,
    /// The L3 timesteps, coarsest first.
    pub ladder: Vec<f64>,
    /// L2's grid (the run's own timestep) and L3's, a whole multiple of it.
    pub grid: Grid,
    pub coarse: Grid,
    /// The input laws after the run's switch event, with the event's index.
    pub switch: Option<(usize, Vec<Waveform>)>,
    /// L5's own parameter set (`linearise.params`), bound.
    pub l5_bound: Option<Box<dyn BoundParams + 's>>,
    /// The amplitude ladder's rungs (runs of a system with an approximate stage).
    pub amp: Option<AmpPlan<'s>>,
    /// Where the run's simulation spends its thread time (`runs[].seconds`).
    pub tally: Tally,
}

/// The amplitude ladder's scale factors: the run itself, then halving. The first four (over a
/// factor 8) are stepped with the run: three local slopes, enough to tell an order that has
/// settled from one still climbing ([`crate::checks::ladder`]). The ladder adds the finer
/// ones while its slopes still move; 1/64 is its budget: three more rungs on the ladder's
/// window cost three quarters of the run's own steps, and an onset not reached by eps = 1/64
/// (a next term 64 times the leading one at the run's amplitude) is reported as such.
pub const AMP_EPS: [f64; 7] = [1.0, 0.5, 0.25, 0.125, 0.0625, 0.03125, 0.015625];

/// How many rungs of the plan (the operating motion, then eps 1/2, 1/4, 1/8) are stepped with
/// the run.
pub const AMP_BASE: usize = 4;

/// The amplitude ladder's L2 window, as a fraction of the run's grid: its rungs step the engine
/// over the run's first quarter only. An approximation's relative error has the same order in
/// eps on any window that holds its dynamics (a shorter window shows smaller errors, not
/// another order), while the full horizon would cost four more runs of the engine at the run's
/// own timestep (lab 5 no-slip's 5e-5 s over 10-20 s: +64 % of the suite's steps, against the
/// ladder's budget of 20 % of its time). L1 is judged over the whole sampling box.
pub const AMP_WINDOW: usize = 4;

/// The window's grid: the run's first `1/AMP_WINDOW`.
pub fn amp_window(grid: &Grid) -> Grid {
    Grid { dt: grid.dt, n: (grid.n / AMP_WINDOW).max(1) }
}

/// The amplitude ladder of a run: its operating point and, per rung, the scaled run. The run
/// itself (eps = 1) is not repeated; rung 0 is eps = 0, the operating motion, against which
/// every rung's deviation is measured.
pub struct AmpPlan<'s> {
    pub x_op: Vec<f64>,
    /// What the ladder scales, in words (for the reports).
    pub scaled: String,
    /// eps = 0, then `AMP_EPS[1..]`.
    pub rungs: Vec<AmpRung<'s>>,
}

/// One rung: the state, box, inputs and parameters scaled by `eps` about the operating point.
pub struct AmpRung<'s> {
    pub eps: f64,
    pub y0: Vec<f64>,
    pub waves: Vec<Waveform>,
    pub sampling: Sampling,
    /// The run's parameters with the scaled ones set (none scaled: the run's own).
    pub bound: Option<Box<dyn BoundParams + 's>>,
}

impl<'s> AmpRung<'s> {
    /// The parameters the rung binds: its own where it scales some, else the run's.
    pub fn bound<'a>(&'a self, run: &'a dyn BoundParams) -> &'a dyn BoundParams {
        self.bound.as_deref().unwrap_or(run)
    }
}

/// What one amplitude rung simulated: the engine's run, its L1 readings and the declared stages'
/// RK4, all plain data (the rung's stages are its parameter set's, [`AmpRung::stages`]).
pub struct AmpSim {
    pub eps: f64,
    pub traj: Trajectory,
    /// At the operating point (eps = 0) only: the engine's rate there, which L1's deviation is
    /// measured from (the operating points are steady motions, so their rate is constant).
    pub rate: Option<Result<Vec<f64>, String>>,
    /// L1's engine side at the rung's samples (the rungs below the run's own; not the
    /// operating motion, eps = 0).
    pub l1: L1Samples,
    /// The declared stages' RK4 on the rung's window, by stage (the same rungs; `None` for a
    /// stage that declares no approximation).
    pub hands: Vec<Option<Hand>>,
}

/// The engine's readings along a stage's hand reference (its truth), for L4: MuJoCo's energy
/// `[potential, kinetic]` at each point, and the declared invariants' values there (flat rows;
/// empty where the system declares none). An engine error ends the readings and says why.
#[derive(Debug, Clone)]
pub struct Along {
    pub energy: Result<Vec<[f64; 2]>, String>,
    pub invariants: Result<Vec<f64>, String>,
}

impl Default for Along {
    fn default() -> Along {
        Along { energy: Ok(vec![]), invariants: Ok(vec![]) }
    }
}

/// The hand reference written into the engine point by point (after `mj_forward`): its energy
/// and its invariants, each on a `Data` of its own, as L4 measured them.
pub fn along(engine: &Engine, truth: &Trajectory, width: usize) -> Along {
    let energy = (|| {
        let mut data = engine.data(&[]).map_err(|e| e.to_string())?;
        let mut e = Vec::with_capacity(truth.len());
        for k in 0..truth.len() {
            engine.forward_at(&mut data, truth.t[k], truth.state(k)).map_err(|e| e.to_string())?;
            e.push(data.energy());
        }
        Ok(e)
    })();
    let invariants = match width {
        0 => Ok(vec![]),
        _ => (|| {
            let mut data = engine.data(&[]).map_err(|e| e.to_string())?;
            let mut out = [0.0; MAX_INVARIANT_WIDTH];
            let mut rows = Vec::with_capacity(truth.len() * width);
            for k in 0..truth.len() {
                engine.forward_at(&mut data, truth.t[k], truth.state(k)).map_err(|e| e.to_string())?;
                engine.bound.invariant_values(&engine.model, &data, &mut out[..width]);
                rows.extend_from_slice(&out[..width]);
            }
            Ok(rows)
        })(),
    };
    Along { energy, invariants }
}

/// A stage's own integrations: RK4 at the run's timestep and the DOP853 truth.
pub struct Hand {
    pub rk4: Trajectory,
    pub truth: Trajectory,
}

/// The penalty ladder's engine runs: one per rung, and which rungs were the run's own model
/// (their trajectory is the run's own, not stepped again).
pub struct PenaltyRuns {
    pub trajs: Vec<Trajectory>,
    pub reused: Vec<bool>,
}

/// Everything a run simulated.
pub struct RunSim<'p> {
    /// The model at the run's own timestep, and its run.
    pub main: Engine<'p>,
    pub main_traj: Trajectory,
    /// L3's timestep rungs, each stepped once, when first asked for.
    pub l3: L3Rungs<'p>,
    pub penalty: Option<PenaltyRuns>,
    pub stages: Vec<BoundStage<'p>>,
    pub hands: Vec<Hand>,
    /// L5's model and stages where the run binds parameters of its own for L5.
    pub l5_engine: Option<Engine<'p>>,
    pub l5_stages: Option<Vec<BoundStage<'p>>>,
    /// The amplitude ladder's rungs, as `Prepared::amp`'s (none without one): the first
    /// [`AMP_BASE`] stepped with the run, the finer ones when the ladder first asks for them.
    pub amp: Option<AmpRungs<'p>>,
    /// L1's engine side at the run's shared samples.
    pub l1: L1Samples,
    /// The engine's readings along each stage's hand reference (L4, conservative runs), by stage.
    pub along: Vec<Along>,
    /// L5's engine side: the operating point and the engine's eigenvalues there (runs with a
    /// `linearise` section), on L5's own model where it has one.
    pub l5: Option<(Vec<f64>, EngineL5)>,
    /// The steps of the run's own model and its penalty ladder (the ladders' rungs are
    /// counted by [`RunSim::engine_steps`] once the checks are done).
    pub fixed_steps: u64,
}

impl RunSim<'_> {
    /// The engine at the run's own timestep, and its trajectory.
    pub fn engine(&self) -> &Engine<'_> {
        &self.main
    }
    pub fn traj(&self) -> &Trajectory {
        &self.main_traj
    }
    /// Every MuJoCo step the run took so far: its own model, its penalty ladder, and the rungs
    /// of its timestep and amplitude ladders that were stepped.
    pub fn engine_steps(&self) -> u64 {
        let l3: u64 = self.l3.stepped().map(|(_, t)| t.steps).sum();
        let amp: u64 = self.amp.iter().flat_map(|a| a.stepped()).map(|a| a.traj.steps).sum();
        self.fixed_steps + l3 + amp
    }
}

/// L3's rungs: the data file's timesteps, coarsest first, then one finer timestep the ladder may
/// add ([`crate::checks::ladder`]) where it is not below the run's own. Each is stepped once, when a stage first asks for it, and
/// serves every stage of the run; the run's own timestep is its trajectory, not stepped again,
/// and the cheapest other rung is stepped with the run (every stage needs two).
pub struct L3Rungs<'p> {
    pub hs: Vec<f64>,
    /// How many of `hs` the data file names.
    pub declared: usize,
    cells: Vec<OnceLock<Trajectory>>,
    sys: &'p dyn DynSystem,
    p: &'p Prepared<'p>,
    mjcf: &'p Path,
}

impl<'p> L3Rungs<'p> {
    fn new(sys: &'p dyn DynSystem, p: &'p Prepared<'p>, mjcf: &'p Path) -> L3Rungs<'p> {
        let mut hs = p.ladder.clone();
        let finest = hs.iter().copied().fold(f64::INFINITY, f64::min);
        let declared = hs.len();
        // One finer rung, at or above the run's own timestep: below it a model can mean
        // something else (refsafe ties a soft constraint's time constant to the step only down
        // to its solref, hw_p5's and mid_p2's 2e-3 s), so only the data file may go there.
        if finest / 2.0 >= p.run.timestep * (1.0 - 1e-9) && p.run.horizon / (finest / 2.0) <= crate::data::config::MAX_STEPS {
            hs.push(finest / 2.0);
        }
        let cells = hs.iter().map(|_| OnceLock::new()).collect();
        L3Rungs { hs, declared, cells, sys, p, mjcf }
    }
    /// Rung `i`'s run on L3's grid, stepped now if no stage asked for it before. An engine that
    /// cannot be made at that timestep ends the run at t = 0 and says why.
    pub fn get(&self, i: usize) -> &Trajectory {
        self.cells[i].get_or_init(|| self.p.tally.timed(Part::L3, || self.step(i)))
    }
    fn step(&self, i: usize) -> Trajectory {
        let p = self.p;
        let stop = p.stops(self.sys.events());
        let run = Engine::load(self.sys, &*p.bound, self.mjcf, self.hs[i]).and_then(|e| e.simulate(&p.waves, &p.y0, &p.coarse, &stop));
        run.unwrap_or_else(|e| Trajectory {
            nx: p.y0.len(),
            failure: Some(crate::data::traj::Failure { side: crate::data::traj::Side::Engine, time: 0.0, message: e.to_string() }),
            ..Default::default()
        })
    }
    /// The rungs in the order a ladder takes them, cheapest first: the run's own timestep (no
    /// steps), then the data file's others from the coarsest, then the finer one.
    pub fn by_cost(&self) -> Vec<usize> {
        let own = self.hs[..self.declared].iter().position(|h| *h == self.p.run.timestep);
        let mut order: Vec<usize> = own.into_iter().collect();
        order.extend((0..self.declared).filter(|i| Some(*i) != own));
        order.extend(self.declared..self.hs.len());
        order
    }
    /// The rungs stepped so far (the run's own timestep, which took no steps of its own, left out).
    pub fn stepped(&self) -> impl Iterator<Item = (f64, &Trajectory)> {
        let own = self.p.run.timestep;
        self.hs.iter().zip(&self.cells).filter(move |(h, _)| **h != own).filter_map(|(h, c)| c.get().map(|t| (*h, t)))
    }
}

/// The amplitude ladder's rungs ([`AmpPlan`]'s): the first [`AMP_BASE`] stepped with the run,
/// each finer one once, when the ladder first asks for it.
pub struct AmpRungs<'p> {
    base: Vec<AmpSim>,
    finer: Vec<OnceLock<Result<AmpSim, String>>>,
    sys: &'p dyn DynSystem,
    p: &'p Prepared<'p>,
    mjcf: &'p Path,
}

impl<'p> AmpRungs<'p> {
    /// How many rungs the plan has (the operating motion first).
    pub fn len(&self) -> usize {
        self.base.len() + self.finer.len()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Rung `k` of the plan, stepped now where it is a finer one no stage asked for before.
    pub fn get(&self, k: usize) -> Result<&AmpSim, &str> {
        match self.base.get(k) {
            Some(s) => Ok(s),
            None => {
                let plan = self.p.amp.as_ref().expect("rungs of a plan");
                let cell = &self.finer[k - self.base.len()];
                cell.get_or_init(|| amp_rung(self.sys, self.p, self.mjcf, &plan.rungs[k], false).map_err(|e| e.to_string()))
                    .as_ref()
                    .map_err(|e| e.as_str())
            }
        }
    }
    /// The rungs stepped so far.
    pub fn stepped(&self) -> impl Iterator<Item = &AmpSim> {
        self.base.iter().chain(self.finer.iter().filter_map(|c| c.get().and_then(|r| r.as_ref().ok())))
    }
}

impl<'s> Prepared<'s> {
    /// Where the run's L1 samples are drawn, on `engine`.
    pub fn draw<'a>(&'a self, engine: &'a Engine<'a>) -> Draw<'a> {
        Draw {
            engine,
            layout: self.layout,
            sampling: self.sampling,
            waves: &self.waves,
            horizon: self.run.horizon,
            timestep: self.run.timestep,
            x0: &self.y0,
        }
    }
    /// The stop checks both sides run after every step. A second-order stage of a first-order
    /// state integrates [x, x']: the events see x.
    pub fn stops(&self, events: &'static [EventSpec]) -> SystemStops<'_> {
        SystemStops { bound: &*self.bound, events, layout: self.layout, switch: self.switch.as_ref() }
    }
}

/// Simulates a prepared run: its own model, the cheapest other L3 rung, the penalty ladder, the
/// amplitude ladder's first rungs, and each stage's hand integrations. The ladders' other rungs
/// are stepped when a check first asks for them ([`L3Rungs`], [`AmpRungs`]).
pub fn simulate<'p>(sys: &'p dyn DynSystem, cfg: &SystemConfig, p: &'p Prepared<'p>, mjcf: &'p Path) -> Result<RunSim<'p>, HarnessError> {
    let main = Engine::load(sys, &*p.bound, mjcf, p.run.timestep)?;
    let stop = p.stops(sys.events());
    let stages = p.bound.stages();
    let (y0, waves, grid) = (&p.y0, &p.waves[..], &p.grid);
    let draw = p.draw(&main);
    let l3 = L3Rungs::new(sys, p, mjcf);
    let order = l3.by_cost();
    let second = order.get(1).copied();
    let (((main_traj, _), penalty_rungs), ((hands, along), l1)) = rayon::join(
        || {
            rayon::join(
                || rayon::join(|| p.tally.timed(Part::Main, || main.simulate(waves, y0, grid, &stop)), || second.map(|i| l3.get(i))),
                || {
                    p.run.penalty.as_ref().map(|l| {
                        crate::sim::penalty::simulate(sys, p.run, &cfg.params[&p.run.params], l, mjcf, waves, y0, grid, &stop, &p.tally)
                    })
                },
            )
        },
        || {
            rayon::join(
                || {
                    let width = invariant_width(sys.invariants());
                    stages
                        .par_iter()
                        .map(|st| {
                            let h = hand(st, waves, y0, grid, p.run.timestep, &stop, &p.tally);
                            // L4 judges conservative runs only.
                            let a = match p.run.conservative {
                                true => p.tally.timed(Part::Along, || along(&main, &h.truth, width)),
                                false => Along::default(),
                            };
                            (h, a)
                        })
                        .unzip::<_, _, Vec<_>, Vec<_>>()
                },
                || p.tally.timed(Part::L1Samples, || crate::sim::samples::measure(&draw, &stages, |_| true)),
            )
        },
    );
    let main_traj = main_traj?;
    // The run's own timestep on L3's grid: its trajectory, every `every`-th point.
    if let Some(own) = order.first().filter(|i| l3.hs[**i] == p.run.timestep) {
        let every = (p.coarse.dt / p.grid.dt).round() as usize;
        let _ = l3.cells[*own].set(main_traj.subsample(every));
    }
    let penalty = penalty_rungs.transpose()?.map(|r| {
        let (trajs, reused) = crate::sim::penalty::share(r, &main_traj);
        PenaltyRuns { trajs, reused }
    });
    let l5_engine = match &p.l5_bound {
        Some(b) => Some(Engine::load(sys, &**b, mjcf, p.run.timestep)?),
        None => None,
    };
    let l5_stages = p.l5_bound.as_ref().map(|b| b.stages());
    let amp = match &p.amp {
        Some(plan) => {
            let base = plan.rungs[..AMP_BASE.min(plan.rungs.len())]
                .par_iter()
                .map(|r| amp_rung(sys, p, mjcf, r, true))
                .collect::<Result<Vec<_>, HarnessError>>()?;
            let finer = (base.len()..plan.rungs.len()).map(|_| OnceLock::new()).collect();
            Some(AmpRungs { base, finer, sys, p, mjcf })
        }
        None => None,
    };
    // A penalty rung that is the run's own model reuses its trajectory and takes no steps.
    let penalty_steps: u64 = penalty.iter().flat_map(|r| r.trajs.iter().zip(&r.reused)).filter(|(_, r)| !**r).map(|(t, _)| t.steps).sum();
    let fixed_steps = main_traj.steps + penalty_steps;
    let l5 = p.run.linearise.as_ref().map(|l| {
        let x_op = l.operating_point(&p.layout.names()).expect("checked in prepare");
        let e = p.tally.timed(Part::L5, || crate::sim::linearise::engine_side(l5_engine.as_ref().unwrap_or(&main), &x_op, l.eps));
        (x_op, e)
    });
    Ok(RunSim { main, main_traj, l3, penalty, stages, hands, l5_engine, l5_stages, amp, fixed_steps, l1, l5, along })
}

/// One amplitude rung: its own model where parameters are scaled, stepped as the run over the
/// ladder's window; the operating motion (eps = 0) only where it is not steady. `parallel` false
/// keeps the work on the calling thread: a rung stepped on demand runs inside a once-cell,
/// where a thread that stole other work could come back to the same cell.
fn amp_rung<'p>(
    sys: &'p dyn DynSystem,
    p: &'p Prepared<'p>,
    mjcf: &Path,
    r: &'p AmpRung<'p>,
    parallel: bool,
) -> Result<AmpSim, HarnessError> {
    let window = amp_window(&p.grid);
    let stop = p.stops(sys.events());
    let bound = r.bound(&*p.bound);
    let engine = Engine::load(sys, bound, mjcf, p.run.timestep)?;
    let rate = (r.eps == 0.0).then(|| engine_rate(&engine, &r.waves, 0.0, &r.y0, p.layout));
    let steady = match &rate {
        Some(Ok(f0)) => steady_motion(&engine, &r.waves, &r.y0, f0, &window, p.layout),
        _ => None,
    };
    let traj = match steady {
        Some(t) => t,
        None => p.tally.timed(Part::Amplitude, || engine.simulate(&r.waves, &r.y0, &window, &stop))?,
    };
    let stages = bound.stages();
    let (l1, hands) = match r.eps > 0.0 {
        true => {
            let d = Draw { sampling: &r.sampling, waves: &r.waves, x0: &r.y0, ..p.draw(&engine) };
            let one = |st: &BoundStage| {
                st.approx.is_some().then(|| p.tally.timed(Part::Hand, || hand_rk4(st, &r.waves, &r.y0, &window, p.run.timestep, &stop)))
            };
            let hands = match parallel {
                true => stages.par_iter().map(one).collect(),
                false => stages.iter().map(one).collect(),
            };
            let l1 = p.tally.timed(Part::L1Samples, || crate::sim::samples::measure(&d, &stages, |i| stages[i].approx.is_some()));
            (l1, hands)
        }
        false => (L1Samples::default(), vec![]),
    };
    Ok(AmpSim { eps: r.eps, traj, rate, l1, hands })
}

/// The engine's rate y' at state `y` and time `t` after `mj_forward` (`[q', q'']` for a `[q, q']`
/// layout, x' for a first-order one).
pub fn engine_rate(
    engine: &Engine,
    waves: &[Waveform],
    t: f64,
    y: &[f64],
    layout: crate::model::layout::StateLayout,
) -> Result<Vec<f64>, String> {
    let nx = y.len();
    let mut data = engine.data(waves).map_err(|e| e.to_string())?;
    engine.forward_at(&mut data, t, y).map_err(|e| e.to_string())?;
    let mut f = vec![0.0; nx];
    match layout.is_first_order() {
        true => engine.read_acc(&data, &mut f),
        false => {
            let n = layout.n();
            f[..n].copy_from_slice(&y[n..nx]);
            engine.read_acc(&data, &mut f[n..nx]);
        }
    }
    Ok(f)
}

/// The motion from an operating point that is steady (an equilibrium, or lab 4's straight run at
/// U: every rate constant along it), on `grid`, without stepping: x(t) = x_op + t f0, f0 the
/// engine's rate at x_op. It is steady when the engine's rate at the end of that line, at its
/// time, equals f0 to 1e-12 of its size (mj_forward's rounding is ~1e-15 of it; a motion that is
/// not steady changes its rate by far more over the window); otherwise `None` (the operating
/// motion is then stepped).
fn steady_motion(
    engine: &Engine,
    waves: &[Waveform],
    x_op: &[f64],
    f0: &[f64],
    grid: &Grid,
    layout: crate::model::layout::StateLayout,
) -> Option<Trajectory> {
    let nx = x_op.len();
    let t_end = grid.dt * grid.n as f64;
    let end: Vec<f64> = x_op.iter().zip(f0).map(|(x, f)| x + t_end * f).collect();
    let f1 = engine_rate(engine, waves, t_end, &end, layout).ok()?;
    let scale = f0.iter().fold(0.0f64, |a, f| a.max(f.abs()));
    if f0.iter().zip(&f1).any(|(a, b)| !((a - b).abs() <= 1e-12 * (1.0 + scale))) {
        return None;
    }
    let mut t = Trajectory::with_capacity(nx, grid.n + 1);
    for k in 0..=grid.n {
        let tk = k as f64 * grid.dt;
        let y: Vec<f64> = x_op.iter().zip(f0).map(|(x, f)| x + tk * f).collect();
        t.push(tk, &y);
    }
    Some(t)
}

/// Where a stage's integration from `y0` starts.
enum Start {
    /// A closed form: exact on the grid, both of its integrations.
    Exact(Box<Hand>),
    /// The state it integrates (a second-order stage of a first-order state integrates [x, x']).
    From(Vec<f64>),
}

fn start(st: &BoundStage, waves: &[Waveform], y0: &[f64], grid: &Grid, stop: &SystemStops) -> Start {
    let nx0 = y0.len();
    let mut probe = [0.0; crate::model::system::MAX_X];
    let mut probe_d = [0.0; crate::model::system::MAX_X];
    if st.f.closed_form(0.0, y0, &mut probe[..nx0], &mut probe_d[..nx0]).is_some() {
        let exact = closed_trajectory(&*st.f, y0, grid, stop);
        return Start::Exact(Box::new(Hand { rk4: exact.clone(), truth: exact }));
    }
    let mut u0 = [0.0; MAX_INPUTS];
    inputs_at(waves, 0.0, y0, &mut u0[..waves.len()]);
    Start::From(st.f.augmented_initial(0.0, y0, &u0[..waves.len()]).unwrap_or_else(|| y0.to_vec()))
}

/// A stage's own integrations from `y0` on `grid`: RK4 at `h` (the input held as MuJoCo holds
/// it) and the DOP853 truth, compared on the system's state (x of a second-order stage's
/// [x, x']).
pub fn hand(st: &BoundStage, waves: &[Waveform], y0: &[f64], grid: &Grid, h: f64, stop: &SystemStops, tally: &Tally) -> Hand {
    let ys = match start(st, waves, y0, grid, stop) {
        Start::From(ys) => ys,
        Start::Exact(exact) => return *exact,
    };
    let nx0 = y0.len();
    let (rk, exact) = rayon::join(
        || tally.timed(Part::Hand, || rk4(&*st.f, waves, &ys, grid, h, stop)),
        || tally.timed(Part::Truth, || truth(&*st.f, waves, &ys, grid, h, stop)),
    );
    Hand { rk4: rk.head(nx0), truth: exact.head(nx0) }
}

/// A stage's RK4 alone (the amplitude rungs' hand side), on the calling thread; the truth is
/// empty.
pub fn hand_rk4(st: &BoundStage, waves: &[Waveform], y0: &[f64], grid: &Grid, h: f64, stop: &SystemStops) -> Hand {
    let ys = match start(st, waves, y0, grid, stop) {
        Start::From(ys) => ys,
        Start::Exact(exact) => return *exact,
    };
    let nx0 = y0.len();
    Hand { rk4: rk4(&*st.f, waves, &ys, grid, h, stop).head(nx0), truth: Trajectory { nx: nx0, ..Default::default() } }
}
