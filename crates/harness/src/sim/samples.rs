//! L1's engine side: the engine at a run's seeded states, measured once per run (and per
//! amplitude rung) before any check runs, and shared by every stage that samples the state space.
//!
//! The run's seed draws the same states for every stage, so the engine is evaluated there once:
//! in the same order on one `Data` as each stage's own loop would (constraint warm starts
//! included), so the figures are those of a loop per stage. A closed form or a second-order stage
//! of a first-order state has samples of its own (along its own curve, or the engine's x'' by a
//! central difference), which L1 measures for that stage.

use crate::data::config::{Sampling, Waveform};
use crate::data::traj::{Failure, Side};
use crate::model::forms::StageFn;
use crate::model::layout::{StateLayout, MAX_INPUTS, MAX_X};
use crate::model::system::BoundStage;
use crate::sim::engine::{settle_state, Engine};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A sampled state of a `[q, q']` run with MuJoCo's y' and energies there.
pub struct Sample {
    pub t: f64,
    pub y: [f64; MAX_X],
    pub eng: [f64; MAX_X],
    /// `[potential, kinetic]` as `Data::energy` gives them.
    pub energy: [f64; 2],
}

/// A sampled state of a first-order run (after the engine has settled it, for a penalty run:
/// `sampling.settle`), with the engine's x' there.
pub struct Settled {
    pub t: f64,
    pub y: [f64; MAX_X],
    pub eng: [f64; MAX_X],
}

/// The engine side of a run's shared L1 samples: `[q, q']` runs have `samples`, first-order runs
/// `settled` (where any stage samples the state space); an engine failure there is the failure
/// of every stage that reads them.
#[derive(Default)]
pub struct L1Samples {
    pub samples: Option<Result<Vec<Sample>, Failure>>,
    pub settled: Option<Result<Vec<Settled>, Failure>>,
}

/// Where a run's samples are drawn and what the engine runs under there.
pub struct Draw<'a> {
    pub engine: &'a Engine<'a>,
    pub layout: StateLayout,
    pub sampling: &'a Sampling,
    pub waves: &'a [Waveform],
    pub horizon: f64,
    pub x0: &'a [f64],
}

/// Whether a bound stage of a first-order state samples the state space: not a closed form and
/// not a second-order form (those have samples of their own).
pub fn samples_the_state(f: &dyn StageFn, x0: &[f64], n_inputs: usize) -> bool {
    let n = x0.len();
    let mut probe = [0.0; MAX_X];
    let closed = f.closed_form(0.0, x0, &mut probe[..n], &mut [0.0; MAX_X][..n]).is_some();
    let second = f.augmented_initial(0.0, x0, &[0.0; MAX_INPUTS][..n_inputs]).is_some();
    !closed && !second
}

/// The run's shared samples, for the stages given.
pub fn measure(d: &Draw, stages: &[BoundStage]) -> L1Samples {
    match d.layout.is_first_order() {
        false => L1Samples { samples: Some(engine_samples(d)), settled: None },
        true => {
            let needed = stages.iter().any(|st| samples_the_state(&*st.f, d.x0, d.waves.len()));
            L1Samples { samples: None, settled: needed.then(|| settle_samples(d, d.sampling.settle.as_ref().map(|v| v.value))) }
        }
    }
}

fn failure(time: f64, message: String) -> Failure {
    Failure { side: Side::Engine, time, message }
}

/// The engine at the run's seeded L1 states (box `sampling.q`, `sampling.qd`, time in the horizon).
pub fn engine_samples(d: &Draw) -> Result<Vec<Sample>, Failure> {
    let nx = d.layout.len();
    let n = d.layout.n();
    let s = d.sampling;
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let mut data = d.engine.data(d.waves).map_err(|e| failure(0.0, e.to_string()))?;
    (0..s.samples)
        .map(|_| {
            let t = rng.random_range(0.0..d.horizon);
            let mut y = [0.0; MAX_X];
            d.layout.draw(&mut rng, s, &mut y[..nx]);
            d.engine.forward_at(&mut data, t, &y[..nx]).map_err(|e| failure(t, e.to_string()))?;
            let mut eng = [0.0; MAX_X];
            eng[..n].copy_from_slice(&y[n..nx]);
            d.engine.read_acc(&data, &mut eng[n..nx]);
            Ok(Sample { t, y, eng, energy: data.energy() })
        })
        .collect()
}

/// The sampled states of a first-order run, each settled for `settle` s if given, in turn on
/// one `Data`.
pub fn settle_samples(d: &Draw, settle: Option<f64>) -> Result<Vec<Settled>, Failure> {
    let n = d.x0.len();
    let s = d.sampling;
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let mut data = d.engine.data(d.waves).map_err(|e| failure(0.0, e.to_string()))?;
    (0..s.samples)
        .map(|_| {
            let t = rng.random_range(0.0..d.horizon);
            let mut y = [0.0; MAX_X];
            d.layout.draw(&mut rng, s, &mut y[..n]);
            d.engine.forward_at(&mut data, t, &y[..n]).map_err(|e| failure(t, e.to_string()))?;
            let mut t = t;
            if let Some(settle) = settle {
                settle_state(d.engine, &mut data, settle, &mut y[..n]).map_err(|e| failure(t, e.to_string()))?;
                t = data.time();
            }
            let mut eng = [0.0; MAX_X];
            d.engine.read_acc(&data, &mut eng[..n]);
            Ok(Settled { t, y, eng })
        })
        .collect()
}
