//! The penalty ladder's engine runs (see [`crate::checks::penalty`] for what it measures).

use crate::data::config::{override_params, ParamTable, PenaltyLadder, RunConfig, Waveform};
use crate::data::traj::{Grid, Trajectory};
use crate::data::HarnessError;
use crate::model::system::DynSystem;
use crate::sim::engine::Engine;
use crate::sim::integrate::StopFn;
use crate::sim::tally::{Part, Tally};
use std::path::Path;

/// Simulates the engine at every rung (one model per rung, loaded with the rung's parameters).
/// A rung that is the run's own model (the same parameters, at the run's timestep) is the run's
/// engine trajectory itself, bit for bit: it is not stepped again but left `None`, for [`share`]
/// to fill in. It needs nothing else from the run's own engine run, so the ladder starts
/// alongside it (lab 3's longest runs otherwise stepped their penalty rungs after their
/// timestep ladder, idling a core at the end of a two-job run).
#[allow(clippy::too_many_arguments)]
pub fn simulate(
    sys: &dyn DynSystem,
    run: &RunConfig,
    table: &ParamTable,
    l: &PenaltyLadder,
    mjcf: &Path,
    waves: &[Waveform],
    y0: &[f64],
    grid: &Grid,
    stop: StopFn,
    tally: &Tally,
) -> Result<Vec<Option<Trajectory>>, HarnessError> {
    use rayon::prelude::*;
    let bad = |message: String| HarnessError::Input { file: mjcf.to_path_buf(), message: format!("run penalty ladder: {message}") };
    l.values
        .par_iter()
        .zip(&l.timesteps)
        .map(|(v, h)| {
            let t = override_params(table, l.params.iter().map(|p| (p.as_str(), *v))).map_err(|e| bad(format!("penalty parameter {e}")))?;
            if t == *table && *h == run.timestep {
                return Ok(None);
            }
            let bound = sys.bind(&run.params, &t).map_err(bad)?;
            let e = Engine::load(sys, &*bound, mjcf, *h)?;
            Ok(Some(tally.timed(Part::Penalty, || e.simulate(waves, y0, grid, stop))?))
        })
        .collect()
}

/// The rungs' trajectories, the run's own engine trajectory `base` in the rungs [`simulate`] left
/// to it, and which rungs those were.
pub fn share(rungs: Vec<Option<Trajectory>>, base: &Trajectory) -> (Vec<Trajectory>, Vec<bool>) {
    rungs
        .into_iter()
        .map(|r| match r {
            Some(t) => (t, false),
            None => (base.clone(), true),
        })
        .unzip()
}
