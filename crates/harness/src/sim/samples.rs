//! L1's engine side: the engine at a run's seeded states, measured once per run (and per
//! amplitude rung) before any check runs, and shared by every stage that samples the state space.
//!
//! The run's seed draws the same states for every stage, so the engine is evaluated there once:
//! in the same order on one `Data` as each stage's own loop would (constraint warm starts
//! included), so the figures are those of a loop per stage. A first-order state has two more
//! kinds (the L1 check's module doc says what each compares):
//! - second-order stages (x'' = f(x, x')): the engine's x' and its x'' by a central difference at
//!   the same seeded states, once for all of them (on a `Data` of their own);
//! - closed forms: the engine along each closed form's own curve x(t), per stage, since the curve
//!   is the stage's. A closed form the diagnosis edits moves its curve, so the search asks for
//!   the readings along the edited curve through [`CurveProbe`]: the one measurement made after
//!   the checks start, by this module's code, and the checks never hold the engine.

use crate::data::config::{Sampling, Waveform};
use crate::data::traj::{Failure, Side};
use crate::model::forms::StageFn;
use crate::model::layout::{StateLayout, MAX_INPUTS, MAX_X};
use crate::model::system::BoundStage;
use crate::sim::engine::{engine_second_derivative, settle_state, Engine};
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

/// A sampled state of a first-order run (settled as [`Settled`]) for the second-order stages:
/// the engine's x' there (which the stage is evaluated with) and its x'' along its own flow.
pub struct Second {
    pub t: f64,
    pub y: [f64; MAX_X],
    pub rate: [f64; MAX_X],
    pub eng: [f64; MAX_X],
}

/// One L1 sample along a closed form's curve: the drawn time `t0`, and where the closed form has
/// a finite state there, the engine's reading: at x(t0), or (`sampling.settle`) at the state the
/// engine settles to from it, at the settled time `t`.
pub struct OnCurve {
    pub t0: f64,
    pub reading: Option<Settled>,
}

/// The engine along one closed form's curve, or the engine's failure there.
pub type Curve = Result<Vec<OnCurve>, Failure>;

/// The engine side of a run's L1 samples: `[q, q']` runs have `samples`; first-order runs
/// `settled` (where any stage samples the state space), `second` (where a stage is second
/// order) and, by stage, the closed forms' `curves`. An engine failure there is the failure of
/// every stage that reads them.
#[derive(Default)]
pub struct L1Samples {
    pub samples: Option<Result<Vec<Sample>, Failure>>,
    pub settled: Option<Result<Vec<Settled>, Failure>>,
    pub second: Option<Result<Vec<Second>, Failure>>,
    /// By stage index: `Some` for a closed form that was measured.
    pub curves: Vec<Option<Curve>>,
    /// Whether the model computes its energy (`mjENBL_ENERGY`): L1 then compares T and V.
    pub energy: bool,
}

impl L1Samples {
    /// The engine along stage `index`'s curve, where it is a closed form.
    pub fn curve(&self, index: usize) -> Option<&Curve> {
        self.curves.get(index).and_then(|c| c.as_ref())
    }
}

/// Where a run's samples are drawn and what the engine runs under there.
pub struct Draw<'a> {
    pub engine: &'a Engine<'a>,
    pub layout: StateLayout,
    pub sampling: &'a Sampling,
    pub waves: &'a [Waveform],
    pub horizon: f64,
    /// The run's timestep: the second derivative's difference step is a hundredth of it.
    pub timestep: f64,
    pub x0: &'a [f64],
}

/// The engine's readings along a closed form's curve, asked for while the checks run (the
/// diagnosis's edited closed forms; module doc).
pub trait CurveProbe: Sync {
    fn curve(&self, f: &dyn StageFn) -> Curve;
}

impl CurveProbe for Draw<'_> {
    fn curve(&self, f: &dyn StageFn) -> Curve {
        closed_curve(self, f)
    }
}

/// What a first-order stage's L1 is judged on (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FirstOrderKind {
    /// x' = f(x) at the shared settled samples.
    SamplesTheState,
    /// x'' = f(x, x') at the second-order samples.
    Second,
    /// Along its own curve.
    Closed,
}

/// Which kind a bound stage of a first-order state is.
pub fn first_order_kind(f: &dyn StageFn, x0: &[f64], n_inputs: usize) -> FirstOrderKind {
    let n = x0.len();
    let mut probe = [0.0; MAX_X];
    if f.closed_form(0.0, x0, &mut probe[..n], &mut [0.0; MAX_X][..n]).is_some() {
        FirstOrderKind::Closed
    } else if f.augmented_initial(0.0, x0, &[0.0; MAX_INPUTS][..n_inputs]).is_some() {
        FirstOrderKind::Second
    } else {
        FirstOrderKind::SamplesTheState
    }
}

/// Whether a bound stage of a first-order state samples the state space: not a closed form and
/// not a second-order form (those have samples of their own).
pub fn samples_the_state(f: &dyn StageFn, x0: &[f64], n_inputs: usize) -> bool {
    first_order_kind(f, x0, n_inputs) == FirstOrderKind::SamplesTheState
}

/// The run's L1 samples, for the stages `wanted` picks (by index).
pub fn measure(d: &Draw, stages: &[BoundStage], wanted: impl Fn(usize) -> bool) -> L1Samples {
    let energy = d.engine.model.energy_enabled();
    if !d.layout.is_first_order() {
        return L1Samples { samples: Some(engine_samples(d)), energy, ..Default::default() };
    }
    let kinds: Vec<Option<FirstOrderKind>> =
        stages.iter().enumerate().map(|(i, st)| wanted(i).then(|| first_order_kind(&*st.f, d.x0, d.waves.len()))).collect();
    let any = |k: FirstOrderKind| kinds.contains(&Some(k));
    let settle = d.sampling.settle.as_ref().map(|v| v.value);
    L1Samples {
        samples: None,
        settled: any(FirstOrderKind::SamplesTheState).then(|| settle_samples(d, settle)),
        second: any(FirstOrderKind::Second).then(|| second_samples(d, settle)),
        curves: stages.iter().zip(&kinds).map(|(st, k)| (*k == Some(FirstOrderKind::Closed)).then(|| closed_curve(d, &*st.f))).collect(),
        energy,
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

/// Writes `y` at time `t` into the engine (`mj_forward`) and, with `settle`, lets the engine run
/// that long from there (`y` becomes the settled state): the time the engine is then at.
fn settled(d: &Draw, data: &mut mujoco::Data, t: f64, y: &mut [f64], settle: Option<f64>) -> Result<f64, Failure> {
    d.engine.forward_at(data, t, y).map_err(|e| failure(t, e.to_string()))?;
    match settle {
        Some(settle) => {
            settle_state(d.engine, data, settle, y).map_err(|e| failure(t, e.to_string()))?;
            Ok(data.time())
        }
        None => Ok(t),
    }
}

/// The seeded states of a first-order run (time in the horizon, x in the box), each
/// [`settled`] in turn on one `Data`, with `read`'s readings of the engine there.
fn each_state<T>(
    d: &Draw,
    settle: Option<f64>,
    mut read: impl FnMut(&mut mujoco::Data, f64, [f64; MAX_X]) -> Result<T, Failure>,
) -> Result<Vec<T>, Failure> {
    let n = d.x0.len();
    let s = d.sampling;
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let mut data = d.engine.data(d.waves).map_err(|e| failure(0.0, e.to_string()))?;
    (0..s.samples)
        .map(|_| {
            let t = rng.random_range(0.0..d.horizon);
            let mut y = [0.0; MAX_X];
            d.layout.draw(&mut rng, s, &mut y[..n]);
            let t = settled(d, &mut data, t, &mut y[..n], settle)?;
            read(&mut data, t, y)
        })
        .collect()
}

/// The sampled states of a first-order run, each settled for `settle` s if given, with the
/// engine's x' there.
pub fn settle_samples(d: &Draw, settle: Option<f64>) -> Result<Vec<Settled>, Failure> {
    let n = d.x0.len();
    each_state(d, settle, |data, t, y| {
        let mut eng = [0.0; MAX_X];
        d.engine.read_acc(data, &mut eng[..n]);
        Ok(Settled { t, y, eng })
    })
}

/// The second-order stages' samples: the states [`settle_samples`] draws, with the engine's x''
/// along its flow by a central difference of x' over +-eps, eps = h/100 (the L1 check's module
/// doc: the truncation and rounding errors at that eps).
pub fn second_samples(d: &Draw, settle: Option<f64>) -> Result<Vec<Second>, Failure> {
    let n = d.x0.len();
    let eps = d.timestep / 100.0;
    each_state(d, settle, |data, t, y| {
        let (mut rate, mut eng) = ([0.0; MAX_X], [0.0; MAX_X]);
        d.engine.read_acc(data, &mut rate[..n]);
        engine_second_derivative(d.engine, data, t, eps, n, &mut eng[..n]).map_err(|e| failure(t, e.to_string()))?;
        Ok(Second { t, y, rate, eng })
    })
}

/// The engine along a closed form's own curve: at seeded times t0 in the horizon, x(t0) written
/// into the engine (settled, with `sampling.settle`) and the engine's x' read there. Where the
/// closed form has no finite state, nothing is written.
pub fn closed_curve(d: &Draw, f: &dyn StageFn) -> Curve {
    let n = d.x0.len();
    let s = d.sampling;
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let mut data = d.engine.data(d.waves).map_err(|e| failure(0.0, e.to_string()))?;
    (0..s.samples)
        .map(|_| {
            let t0 = rng.random_range(0.0..d.horizon);
            let mut y = [0.0; MAX_X];
            if let Some(Err(_)) = f.closed_form(t0, d.x0, &mut y[..n], &mut [0.0; MAX_X][..n]) {
                return Ok(OnCurve { t0, reading: None });
            }
            let t = settled(d, &mut data, t0, &mut y[..n], s.settle.as_ref().map(|v| v.value))?;
            let mut eng = [0.0; MAX_X];
            d.engine.read_acc(&data, &mut eng[..n]);
            Ok(OnCurve { t0, reading: Some(Settled { t, y, eng }) })
        })
        .collect()
}
