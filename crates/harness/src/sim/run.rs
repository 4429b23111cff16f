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
use rayon::prelude::*;
use std::path::Path;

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
    /// The run's timestep first, then the other ladder rungs.
    pub hs: Vec<f64>,
    /// The input laws after the run's switch event, with the event's index.
    pub switch: Option<(usize, Vec<Waveform>)>,
    /// L5's own parameter set (`linearise.params`), bound.
    pub l5_bound: Option<Box<dyn BoundParams + 's>>,
    /// The amplitude ladder's rungs (runs of a system with an approximate stage).
    pub amp: Option<AmpPlan<'s>>,
}

/// The amplitude ladder's scale factors: the run itself, then halving (issue 17's rungs). Four
/// rungs over a factor 8 fit an order to within the margin of [`crate::checks::amplitude`].
pub const AMP_EPS: [f64; 4] = [1.0, 0.5, 0.25, 0.125];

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

/// What one amplitude rung simulated: its engine, the engine's run, and the stages bound to the
/// rung's parameters.
pub struct AmpSim<'p> {
    pub engine: Engine<'p>,
    pub traj: Trajectory,
    pub stages: Vec<BoundStage<'p>>,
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
    /// One model per timestep of `Prepared::hs`, the run's own first.
    pub engines: Vec<Engine<'p>>,
    pub trajs: Vec<Trajectory>,
    pub penalty: Option<PenaltyRuns>,
    pub stages: Vec<BoundStage<'p>>,
    pub hands: Vec<Hand>,
    /// L5's model and stages where the run binds parameters of its own for L5.
    pub l5_engine: Option<Engine<'p>>,
    pub l5_stages: Option<Vec<BoundStage<'p>>>,
    /// The amplitude ladder's rungs, as `Prepared::amp`'s (empty without one).
    pub amp: Vec<AmpSim<'p>>,
    /// L1's engine side at the run's shared samples.
    pub l1: L1Samples,
    /// The engine's readings along each stage's hand reference (L4, conservative runs), by stage.
    pub along: Vec<Along>,
    /// L5's engine side: the operating point and the engine's eigenvalues there (runs with a
    /// `linearise` section), on L5's own model where it has one.
    pub l5: Option<(Vec<f64>, EngineL5)>,
    /// Every MuJoCo step the run took: its timestep ladder, its penalty ladder and its
    /// amplitude ladder.
    pub engine_steps: u64,
}

impl RunSim<'_> {
    /// The engine at the run's own timestep, and its trajectory.
    pub fn engine(&self) -> &Engine<'_> {
        &self.engines[0]
    }
    pub fn traj(&self) -> &Trajectory {
        &self.trajs[0]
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

/// Simulates every rung of a prepared run.
pub fn simulate<'p>(sys: &dyn DynSystem, cfg: &SystemConfig, p: &'p Prepared<'_>, mjcf: &Path) -> Result<RunSim<'p>, HarnessError> {
    let engines = p.hs.iter().map(|h| Engine::load(sys, &*p.bound, mjcf, *h)).collect::<Result<Vec<_>, _>>()?;
    let stop = p.stops(sys.events());
    let stages = p.bound.stages();
    let (y0, waves, grid) = (&p.y0, &p.waves[..], &p.grid);
    let draw = p.draw(&engines[0]);
    let ((trajs, penalty_rungs), ((hands, along), l1)) = rayon::join(
        || {
            rayon::join(
                || {
                    engines
                        .par_iter()
                        .enumerate()
                        .map(|(i, e)| e.simulate(waves, y0, if i == 0 { grid } else { &p.coarse }, &stop))
                        .collect::<Result<Vec<_>, _>>()
                },
                || {
                    p.run
                        .penalty
                        .as_ref()
                        .map(|l| crate::sim::penalty::simulate(sys, p.run, &cfg.params[&p.run.params], l, mjcf, waves, y0, grid, &stop))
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
                            let h = hand(st, waves, y0, grid, p.run.timestep, &stop, true);
                            // L4 judges conservative runs only.
                            let a = if p.run.conservative { along(&engines[0], &h.truth, width) } else { Along::default() };
                            (h, a)
                        })
                        .unzip::<_, _, Vec<_>, Vec<_>>()
                },
                || crate::sim::samples::measure(&draw, &stages, |_| true),
            )
        },
    );
    let trajs = trajs?;
    let penalty = penalty_rungs.transpose()?.map(|r| {
        let (trajs, reused) = crate::sim::penalty::share(r, &trajs[0]);
        PenaltyRuns { trajs, reused }
    });
    let l5_engine = match &p.l5_bound {
        Some(b) => Some(Engine::load(sys, &**b, mjcf, p.run.timestep)?),
        None => None,
    };
    let l5_stages = p.l5_bound.as_ref().map(|b| b.stages());
    // The amplitude rungs: each its own model where parameters are scaled, stepped as the run
    // over the ladder's window; the operating motion (eps = 0) only where it is not steady.
    let window = amp_window(grid);
    let amp = match &p.amp {
        Some(plan) => plan
            .rungs
            .par_iter()
            .map(|r| {
                let bound = r.bound.as_deref().unwrap_or(&*p.bound);
                let engine = Engine::load(sys, bound, mjcf, p.run.timestep)?;
                let rate = (r.eps == 0.0).then(|| engine_rate(&engine, &r.waves, 0.0, &r.y0, p.layout));
                let steady = match &rate {
                    Some(Ok(f0)) => steady_motion(&engine, &r.waves, &r.y0, f0, &window, p.layout),
                    _ => None,
                };
                let traj = match steady {
                    Some(t) => t,
                    None => engine.simulate(&r.waves, &r.y0, &window, &stop)?,
                };
                let stages = bound.stages();
                let (l1, hands) = match r.eps > 0.0 {
                    true => {
                        let d = Draw { sampling: &r.sampling, waves: &r.waves, x0: &r.y0, ..p.draw(&engine) };
                        let hands = stages
                            .iter()
                            .map(|st| st.approx.is_some().then(|| hand(st, &r.waves, &r.y0, &window, p.run.timestep, &stop, false)))
                            .collect();
                        (crate::sim::samples::measure(&d, &stages, |i| stages[i].approx.is_some()), hands)
                    }
                    false => (L1Samples::default(), vec![]),
                };
                Ok(AmpSim { engine, traj, stages, rate, l1, hands })
            })
            .collect::<Result<Vec<_>, HarnessError>>()?,
        None => vec![],
    };
    // A penalty rung that is the run's own model reuses its trajectory and takes no steps.
    let penalty_steps: u64 = penalty.iter().flat_map(|r| r.trajs.iter().zip(&r.reused)).filter(|(_, r)| !**r).map(|(t, _)| t.steps).sum();
    let amp_steps: u64 = amp.iter().map(|a| a.traj.steps).sum();
    let engine_steps = trajs.iter().map(|t| t.steps).sum::<u64>() + penalty_steps + amp_steps;
    let l5 = p.run.linearise.as_ref().map(|l| {
        let x_op = l.operating_point(&p.layout.names()).expect("checked in prepare");
        let e = crate::sim::linearise::engine_side(l5_engine.as_ref().unwrap_or(&engines[0]), &x_op, l.eps);
        (x_op, e)
    });
    Ok(RunSim { engines, trajs, penalty, stages, hands, l5_engine, l5_stages, amp, engine_steps, l1, l5, along })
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

/// A stage's own integration from `y0` on `grid`: RK4 at `h` (the input held as MuJoCo holds
/// it) and, with `with_truth`, the DOP853 truth (else the truth is empty); a closed form is
/// exact on the grid and is both. Compared on the system's state (x of a second-order stage's
/// [x, x']).
pub fn hand(st: &BoundStage, waves: &[Waveform], y0: &[f64], grid: &Grid, h: f64, stop: &SystemStops, with_truth: bool) -> Hand {
    let nx0 = y0.len();
    let mut probe = [0.0; crate::model::system::MAX_X];
    let mut probe_d = [0.0; crate::model::system::MAX_X];
    if st.f.closed_form(0.0, y0, &mut probe[..nx0], &mut probe_d[..nx0]).is_some() {
        let exact = closed_trajectory(&*st.f, y0, grid, stop);
        return Hand { rk4: exact.clone(), truth: exact };
    }
    let mut u0 = [0.0; MAX_INPUTS];
    inputs_at(waves, 0.0, y0, &mut u0[..waves.len()]);
    let ys = st.f.augmented_initial(0.0, y0, &u0[..waves.len()]).unwrap_or_else(|| y0.to_vec());
    let (rk, exact) =
        rayon::join(|| rk4(&*st.f, waves, &ys, grid, h, stop), || with_truth.then(|| truth(&*st.f, waves, &ys, grid, h, stop)));
    Hand { rk4: rk.head(nx0), truth: exact.map(|e| e.head(nx0)).unwrap_or_else(|| Trajectory { nx: nx0, ..Default::default() }) }
}
