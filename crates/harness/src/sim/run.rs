//! Every rung of one (system, run), simulated once and shared by every check: the engine at
//! each timestep of the ladder, the penalty ladder's engine runs, L5's model where the run
//! gives L5 parameters of its own, and each stage's hand integrations (RK4 at the run's
//! timestep and the DOP853 truth). The hand side needs nothing from the engine, so both sides
//! run at once and the cores stay busy while the longest engine rung steps.

use crate::data::config::{RunConfig, Sampling, SystemConfig, Tolerances, Waveform};
use crate::data::traj::{Grid, Trajectory};
use crate::data::HarnessError;
use crate::model::events::EventSpec;
use crate::model::layout::StateLayout;
use crate::model::system::{BoundParams, BoundStage, DynSystem, MAX_INPUTS};
use crate::sim::engine::Engine;
use crate::sim::events::SystemStops;
use crate::sim::integrate::{closed_trajectory, inputs_at, rk4, truth};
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
    /// Every MuJoCo step the run took: its timestep ladder and its penalty ladder.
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
    let nx0 = y0.len();
    let ((trajs, penalty_rungs), hands) = rayon::join(
        || {
            rayon::join(
                || {
                    engines
                        .par_iter()
                        .enumerate()
                        .map(|(i, e)| e.simulate(waves, y0, if i == 0 { grid } else { &p.coarse }, &stop))
                        .collect::<Result<Vec<_>, _>>()
                },
                || p.run.penalty.as_ref().map(|l| crate::sim::penalty::simulate(sys, p.run, &cfg.params[&p.run.params], l, mjcf, waves, y0, grid, &stop)),
            )
        },
        || {
            stages
                .par_iter()
                .map(|st| {
                    if st.f.closed_form(0.0, y0, &mut vec![0.0; nx0], &mut vec![0.0; nx0]).is_some() {
                        // A closed form is exact on the grid: its own RK4 and truth.
                        let exact = closed_trajectory(&*st.f, y0, grid, &stop);
                        return Hand { rk4: exact.clone(), truth: exact };
                    }
                    let mut u0 = [0.0; MAX_INPUTS];
                    inputs_at(waves, 0.0, y0, &mut u0[..waves.len()]);
                    let ys = st.f.augmented_initial(0.0, y0, &u0[..waves.len()]).unwrap_or_else(|| y0.clone());
                    let (hand, exact) = rayon::join(
                        || rk4(&*st.f, waves, &ys, grid, p.run.timestep, &stop),
                        || truth(&*st.f, waves, &ys, grid, p.run.timestep, &stop),
                    );
                    // Compared on the system's state (x of a second-order stage's [x, x']).
                    Hand { rk4: hand.head(nx0), truth: exact.head(nx0) }
                })
                .collect::<Vec<_>>()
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
    // A penalty rung that is the run's own model reuses its trajectory and takes no steps.
    let penalty_steps: u64 = penalty.iter().flat_map(|r| r.trajs.iter().zip(&r.reused)).filter(|(_, r)| !**r).map(|(t, _)| t.steps).sum();
    let engine_steps = trajs.iter().map(|t| t.steps).sum::<u64>() + penalty_steps;
    Ok(RunSim { engines, trajs, penalty, stages, hands, l5_engine, l5_stages, engine_steps })
}
