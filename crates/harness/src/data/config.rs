//! A system's data file (`<id>.toml`): parameter sets, named runs, L1 sampling and tolerances.
//!
//! Every tolerance carries the reason for its value (`why`), which the reports print beside it.
//!
//! The printed results' claims (`[[reference]]`) and the threshold sweeps (`[sweeps.<name>]`)
//! are declared here too: a data file is read in one place.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

pub type ParamTable = toml::Table;

/// Most MuJoCo steps one rung of a run may take (horizon / timestep): ten times the largest
/// rung of the course systems (lab 1's run_a, 1e6). A rung costs the engine run, the hand-side
/// integration and the DOP853 truth; at 1e8 steps hw_p1 alone took about 2 hours, so at this
/// limit a run stays within minutes.
pub const MAX_STEPS: f64 = 1e7;

/// Most output points a run may ask for (horizon / output_dt): 2.5 times the densest course run
/// (4,000). Every comparison writes one CSV row per point (up to about 800 bytes with 8
/// components), so a run's CSVs stay within tens of MB; a dense `output_dt` would otherwise mean
/// tens of GB.
pub const MAX_OUTPUT_POINTS: f64 = 1e4;

/// Most L1 samples a sampling box may ask for (the course systems take 64).
pub const MAX_SAMPLES: usize = 100_000;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemConfig {
    /// Unit of every parameter, by name.
    pub units: BTreeMap<String, String>,
    /// Named parameter sets (the system's Rust module parses each into its typed struct).
    pub params: BTreeMap<String, ParamTable>,
    pub runs: BTreeMap<String, RunConfig>,
    pub sampling: Sampling,
    pub tolerances: Tolerances,
    /// Tolerances of the quantity comparisons (see [`crate::model::quantity`]), by the key each
    /// comparison names; systems without quantities leave it out.
    #[serde(default)]
    pub quantities: BTreeMap<String, QuantityTol>,
    /// Results the notes print (a frequency, "fell off the edge"), each with the run that
    /// reproduces it and how the suite measures it (see [`crate::checks::printed`]).
    #[serde(default)]
    pub reference: Vec<Claim>,
    /// Threshold sweeps (module `sweep`), by name.
    #[serde(default)]
    pub sweeps: BTreeMap<String, SweepConfig>,
    /// What the amplitude ladder scales besides the state (see [`crate::checks::amplitude`]);
    /// a run may give its own.
    #[serde(default)]
    pub amplitude: Option<Amplitude>,
}

/// `[amplitude]`: the parameters and inputs that drive the deviation from the operating point
/// (a steering amplitude), scaled by the amplitude ladder with the state. A parameter is scaled
/// about its operating value (the run's `linearise.params` value, else 0), an input's waveform
/// about its offset (its amplitude, or a constant's value).
#[derive(Debug, Clone, Default, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Amplitude {
    #[serde(default)]
    pub params: Vec<String>,
    #[serde(default)]
    pub inputs: Vec<String>,
    pub why: String,
}

/// The tolerance of one quantity comparison: |printed - engine| <= abs + rel * scale, with the
/// scale the engine reading's largest magnitude over the run; `runs` limits the comparison to
/// the runs named (default: every run), e.g. the steady runs for a steady-motion formula.
#[derive(Debug, Clone, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct QuantityTol {
    pub rel: Tol,
    pub abs: Tol,
    #[serde(default)]
    pub runs: Option<Vec<String>>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Which parameter set the run uses.
    pub params: String,
    /// Initial coordinates and velocities, by coordinate name (systems with coordinates).
    #[serde(default)]
    pub q0: BTreeMap<String, f64>,
    #[serde(default)]
    pub qd0: BTreeMap<String, f64>,
    /// Initial first-order state, by component name (systems that declare a first-order state,
    /// such as body rates; see `System::first_order_state`).
    #[serde(default)]
    pub x0: BTreeMap<String, f64>,
    /// Horizon [s].
    pub horizon: f64,
    /// The run's MuJoCo timestep [s] (same-h L2 is judged here).
    pub timestep: f64,
    /// Timesteps of the L3 ladder, coarsest first; default `[4h, 2h, h]`.
    #[serde(default)]
    pub ladder: Option<Vec<f64>>,
    /// Output interval [s] (a whole number of every timestep); default: about 1000 points.
    #[serde(default)]
    pub output_dt: Option<f64>,
    /// No input, no dissipation: L4 (energy) applies.
    #[serde(default)]
    pub conservative: bool,
    /// Inputs by name; missing inputs are zero.
    #[serde(default)]
    pub inputs: BTreeMap<String, Waveform>,
    /// Where the run comes from (the notes' table, or chosen for the suite).
    pub source: String,
    /// Per-run sampling box for L1 (replaces the system's).
    #[serde(default)]
    pub sampling: Option<Sampling>,
    /// Per-run tolerances (replace the system's, each with its own reason).
    #[serde(default)]
    pub tolerances: TolOverrides,
    /// A ladder in a penalty parameter (models where a stiff force stands in for a constraint
    /// the MJCF cannot express); see [`crate::checks::penalty`].
    #[serde(default)]
    pub penalty: Option<PenaltyLadder>,
    /// L5: eigenvalues at an operating point and the trajectory's growth rate; see
    /// [`crate::checks::l5_linearisation`].
    #[serde(default)]
    pub linearise: Option<Linearise>,
    /// Inputs that replace the run's at a located switch event (see [`crate::sim::events`]).
    #[serde(default)]
    pub switch: Option<SwitchConfig>,
    /// The run's own `[amplitude]` (replaces the system's).
    #[serde(default)]
    pub amplitude: Option<Amplitude>,
    /// Units of state components where this run's differ from those the system declares, by
    /// component name: a parameter set in other units (lab 4's `notes_gui`, in ft and ft/s).
    #[serde(default)]
    pub state_units: BTreeMap<String, String>,
}

/// `[runs.<name>.switch]`: at the event, the named inputs change (the others stay).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SwitchConfig {
    pub event: String,
    pub inputs: BTreeMap<String, Waveform>,
}

/// A ladder in a penalty parameter: the engine run repeated with `params` set to each value, its
/// distance to the stage's (constrained) reference measured, and the order fitted in 1/value.
#[derive(Debug, Clone, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct PenaltyLadder {
    /// Parameters of the run's set that take each rung's value (all the same value).
    pub params: Vec<String>,
    /// Rung values, increasing (a geometric ladder).
    pub values: Vec<f64>,
    /// MuJoCo timestep of each rung (each inside RK4's stability bound for its penalty; each
    /// must divide the run's output interval).
    pub timesteps: Vec<f64>,
    /// Least fitted order of the distance in 1/value.
    pub min_order: Tol,
    /// Why the ladder has these values and timesteps.
    pub why: String,
}

/// L5: the stage's linearisation and the engine's `mjd_transitionFD` at an operating point, and
/// the growth rate of a trajectory component.
#[derive(Debug, Clone, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Linearise {
    /// The operating point in the notes' state, by component name (`q`, `q'` names for
    /// `[q, q']` systems, the first-order components otherwise).
    pub x_op: BTreeMap<String, f64>,
    /// Finite-difference step of both sides' Jacobians.
    pub eps: f64,
    /// Relative tolerance on each matched eigenvalue (|lambda_hand - lambda_engine| / |lambda_hand|)
    /// and on the printed eigenvalues against the engine's.
    pub tolerance: Tol,
    /// The exponential growth rate of one component along the trajectories (optional).
    #[serde(default)]
    pub growth: Option<GrowthFit>,
    /// Components whose block of the hand Jacobian is compared (optional; default: the whole
    /// state). For a state whose other components do not feed back into the block (positions
    /// and a heading the lateral dynamics do not depend on), the block's eigenvalues are the
    /// dynamics' own, without the zero modes that would decide the largest real part.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub block: Option<Vec<String>>,
    /// Parameter values replaced for L5 only, on both sides (optional): the operating point's
    /// own parameters, e.g. a time-dependent input's amplitude set to 0 for a linearisation
    /// about the unforced motion (MuJoCo 2.2.2's `mjd_transitionFD` lets `d->time` advance over
    /// its perturbed steps, so a force that depends on time enters its differences).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub params: Option<BTreeMap<String, f64>>,
    /// Absolute floor on |lambda_hand - lambda_engine| (optional): a match within it passes, and
    /// a largest real part within it counts as zero for the sign check (a marginal eigenvalue,
    /// whose relative error and sign are rounding).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub abs: Option<Tol>,
}

/// Least-squares slope of ln|x_k(t)| over t in [t_from, horizon].
#[derive(Debug, Clone, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct GrowthFit {
    pub component: String,
    pub t_from: f64,
    /// Relative tolerance of the engine's rate against the printed eigenvalue (and the stage's).
    pub tolerance: Tol,
}

/// Tolerances a run sets for itself.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TolOverrides {
    pub l1_rel: Option<Tol>,
    pub l1_abs: Option<Tol>,
    pub l2_rel: Option<Tol>,
    pub l2_abs: Option<Tol>,
    pub l3_min_order: Option<Tol>,
    pub l3_floor: Option<Tol>,
    pub l4_rel: Option<Tol>,
    pub violation: Option<Tol>,
    /// Per-invariant L4 tolerances (replace the system's of the same name).
    #[serde(default)]
    pub invariants: BTreeMap<String, Tol>,
    pub event_time: Option<Tol>,
}

/// An input law u(t) or u(t, state), evaluated at every RK4 stage (its time and its state) on
/// both sides: on the hand side from the stage's state, on the engine side inside
/// `mjcb_control` from the stage's `qpos/qvel`.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Waveform {
    Constant {
        value: f64,
    },
    Sine {
        amplitude: f64,
        omega: f64,
        #[serde(default)]
        phase: f64,
    },
    /// A constant plus a sine, `offset + amplitude sin(omega t + phase)` (a drive about a
    /// static load, e.g. a weight).
    OffsetSine {
        offset: f64,
        amplitude: f64,
        omega: f64,
        #[serde(default)]
        phase: f64,
    },
    /// State feedback, `gain (setpoint - s)`, where `s` is the component of the state `[q, q']`
    /// named `of` as the reports name it (`th` for a coordinate, `th'` for its rate): a
    /// proportional controller (Lab 2's `tau = Kp (w_des - w)`).
    Proportional {
        gain: f64,
        setpoint: f64,
        of: String,
        /// Index of `of` in `[q, q']`, set by [`Waveform::resolve`] when the run is prepared.
        #[serde(skip)]
        index: usize,
    },
}

impl Waveform {
    /// The law's value at time t for a law of time only; a state-dependent law needs
    /// [`Waveform::at_state`].
    pub fn at(&self, t: f64) -> f64 {
        match *self {
            Waveform::Constant { value } => value,
            Waveform::Sine { amplitude, omega, phase } => amplitude * (omega * t + phase).sin(),
            Waveform::OffsetSine { offset, amplitude, omega, phase } => offset + amplitude * (omega * t + phase).sin(),
            Waveform::Proportional { .. } => f64::NAN,
        }
    }
    /// The law's value at time t and state `y = [q, q']`.
    pub fn at_state(&self, t: f64, y: &[f64]) -> f64 {
        match *self {
            Waveform::Proportional { gain, setpoint, index, .. } => gain * (setpoint - y[index]),
            _ => self.at(t),
        }
    }
    /// The law with its deviation from its offset scaled by `eps` (the amplitude ladder): a
    /// constant's value and a sine's amplitude; a feedback law has no amplitude of its own.
    pub fn scaled(&self, eps: f64) -> Result<Waveform, String> {
        Ok(match self.clone() {
            Waveform::Constant { value } => Waveform::Constant { value: eps * value },
            Waveform::Sine { amplitude, omega, phase } => Waveform::Sine { amplitude: eps * amplitude, omega, phase },
            Waveform::OffsetSine { offset, amplitude, omega, phase } => {
                Waveform::OffsetSine { offset, amplitude: eps * amplitude, omega, phase }
            }
            Waveform::Proportional { .. } => return Err("a feedback law has no amplitude to scale".into()),
        })
    }
    /// Whether the law reads the state (the engine then maps each RK4 stage's state back).
    pub fn depends_on_state(&self) -> bool {
        matches!(self, Waveform::Proportional { .. })
    }
    /// Binds a state-dependent law to the state's component names (`names[i]` is `[q, q']`'s
    /// i-th); the error names the unknown component and the known ones.
    pub fn resolve(&mut self, names: &[String]) -> Result<(), String> {
        if let Waveform::Proportional { gain, setpoint, of, index } = self {
            if !(gain.is_finite() && setpoint.is_finite()) {
                return Err("proportional law: gain and setpoint must be finite".into());
            }
            *index = names
                .iter()
                .position(|n| n == of)
                .ok_or_else(|| format!("proportional law: `of = \"{of}\"` is not a state component (the state: {})", names.join(", ")))?;
        }
        Ok(())
    }
}

/// The box L1 samples states from (coordinate and velocity ranges by coordinate name).
#[derive(Debug, Clone, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Sampling {
    pub samples: usize,
    pub seed: u64,
    #[serde(default)]
    pub q: BTreeMap<String, [f64; 2]>,
    #[serde(default)]
    pub qd: BTreeMap<String, [f64; 2]>,
    /// Ranges of a first-order state's components (systems that declare one).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub x: BTreeMap<String, [f64; 2]>,
    pub why: String,
    /// First-order systems with a penalty constraint: the engine runs this long [s] from each
    /// sampled state before the comparison, so that the penalty's fast mode has decayed and the
    /// state lies on the penalty model's slow manifold (a state exactly on the constraint carries
    /// no penalty force); the stage is then evaluated at the settled state.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settle: Option<Tol>,
}

/// A tolerance and the reason for its value.
#[derive(Debug, Clone, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Tol {
    pub value: f64,
    pub why: String,
}

#[derive(Debug, Clone, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerances {
    /// L1: |q''_stage - q''_engine| / scale of the engine's q'' component.
    pub l1_rel: Tol,
    /// L1: absolute floor [units of q''].
    pub l1_abs: Tol,
    /// L2 (same-h): max error relative to the signal's range over the run.
    pub l2_rel: Tol,
    /// L2: absolute floor.
    pub l2_abs: Tol,
    /// L3: the least fitted order of engine-versus-reference error in h.
    pub l3_min_order: Tol,
    /// L3: relative error below which a rung is at the round-off floor and no order is fitted.
    pub l3_floor: Tol,
    /// L4: energy drift of the hand trajectory in MuJoCo's energy, relative to the energy scale.
    pub l4_rel: Tol,
    /// Largest constraint violation the engine may show (models with constraints only; units of
    /// the system's violation signal).
    #[serde(default)]
    pub violation: Option<Tol>,
    /// L4 on the system's declared invariants (angular momentum, ...), by invariant name: the
    /// largest drift relative to the invariant's magnitude, on the engine run and on the hand
    /// trajectory mapped into the engine.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub invariants: BTreeMap<String, Tol>,
    /// Largest difference between the two sides' located event times [s] (systems with
    /// located events only, see [`crate::sim::events`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub event_time: Option<Tol>,
}

impl SystemConfig {
    /// Reads and checks a data file (a regular file of at most
    /// [`MAX_DATA_BYTES`](crate::data::input::MAX_DATA_BYTES)); the message is the problem
    /// alone, since every caller names the file beside it.
    pub fn load(path: &Path) -> Result<SystemConfig, String> {
        let text = crate::data::input::read_text(path, crate::data::input::MAX_DATA_BYTES).map_err(|e| format!("data file {e}"))?;
        Self::parse(&text)
    }

    /// Parses and checks a data file's text. Every number in it is checked to be finite before
    /// any other check, wherever it sits (a parameter, an initial state, an input waveform, a
    /// tolerance): TOML accepts `nan` and `inf`, and no number of a data file has a meaning
    /// there. The text is parsed twice, typed (whose errors carry the line and column) and as a
    /// plain table (to walk every number); a data file is 63 KB at most, so that costs
    /// microseconds.
    pub fn parse(text: &str) -> Result<SystemConfig, String> {
        let cfg: SystemConfig = toml::from_str(text).map_err(|e| clip_lines(e.to_string().trim_end()))?;
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| clip_lines(e.to_string().trim_end()))?;
        if let Some((key, v)) = non_finite(&toml::Value::Table(table), String::new()) {
            return Err(format!("`{key}` is {v}: every number of a data file must be finite"));
        }
        cfg.check()?;
        Ok(cfg)
    }

    fn check(&self) -> Result<(), String> {
        if self.runs.is_empty() {
            return Err("no runs".into());
        }
        if self.runs.len() > MAX_RUNS {
            return Err(format!(
                "{} runs: at most {MAX_RUNS} are supported in one data file (each run's results stay in memory until the reports are \
                 written); put the others in a copy of the data folder and validate it with --data-dir",
                self.runs.len()
            ));
        }
        for name in self.runs.keys() {
            safe_name("run", name)?;
        }
        for name in self.params.keys() {
            safe_name("parameter set", name)?;
        }
        for name in self.sweeps.keys() {
            safe_name("sweep", name)?;
        }
        for (name, r) in &self.runs {
            if !self.params.contains_key(&r.params) {
                return Err(format!("run `{name}`: unknown parameter set `{}`", r.params));
            }
            let pos = |v: f64| v.is_finite() && v > 0.0;
            if !pos(r.horizon) {
                return Err(format!("run `{name}`: horizon must be a positive number of seconds, got {}", num(r.horizon)));
            }
            if !pos(r.timestep) || r.timestep > r.horizon {
                return Err(format!("run `{name}`: timestep must be positive and at most the horizon, got {}", num(r.timestep)));
            }
            for h in r.ladder() {
                if !pos(h) || h > r.horizon {
                    return Err(format!("run `{name}`: ladder timestep {} must be positive and at most the horizon", num(h)));
                }
            }
            let lad = r.ladder();
            if lad.len() < 2 || lad.windows(2).any(|w| w[1] >= w[0]) {
                return Err(format!("run `{name}`: the ladder needs at least two decreasing timesteps"));
            }
            // A horizon of 1e300 s (or one a timestep makes billions of steps) would overflow the
            // step count or run for days: refuse it here, naming the numbers.
            for h in lad.iter().chain([&r.timestep]) {
                let steps = r.horizon / h;
                if !(steps <= MAX_STEPS) {
                    return Err(format!(
                        "run `{name}`: horizon {} s at timestep {} s is {steps:.3e} steps, more than the {MAX_STEPS:e} a run may take",
                        num(r.horizon),
                        num(*h)
                    ));
                }
            }
            if let Some(dt) = r.output_dt {
                if !(pos(dt) && dt <= r.horizon) {
                    return Err(format!("run `{name}`: output_dt must be positive and at most the horizon, got {}", num(dt)));
                }
                let points = r.horizon / dt;
                if !(points <= MAX_OUTPUT_POINTS) {
                    return Err(format!(
                        "run `{name}`: horizon {} s at output_dt {} s is {points:.3e} output points, more than the {MAX_OUTPUT_POINTS:e} a run may write",
                        num(r.horizon),
                        num(dt)
                    ));
                }
            }
        }
        check_samples(&self.sampling)?;
        for c in &self.reference {
            c.check(&self.runs).map_err(|e| format!("reference `{}`: {e}", c.quantity))?;
        }
        for (name, r) in &self.runs {
            if let Some(sm) = &r.sampling {
                check_samples(sm).map_err(|e| format!("run `{name}`: {e}"))?;
            }
        }
        for (name, r) in &self.runs {
            let t = r.tolerances(&self.tolerances);
            check_tolerances(&t).map_err(|e| format!("run `{name}`: {e}"))?;
        }
        for (key, q) in &self.quantities {
            for (k, v) in [("rel", &q.rel), ("abs", &q.abs)] {
                if !(v.value.is_finite() && v.value >= 0.0) || v.why.trim().is_empty() {
                    return Err(format!("quantities.{key}.{k} must be a non-negative number with a `why`"));
                }
            }
            if let Some(r) = q.runs.iter().flatten().find(|r| !self.runs.contains_key(r.as_str())) {
                return Err(format!("quantities.{key}.runs names `{r}`, which is not a run of this file"));
            }
        }
        check_tolerances(&self.tolerances)
    }
}

/// The first non-finite float of a TOML value, with its dotted key (`runs.a.q0[1]`).
fn non_finite(v: &toml::Value, key: String) -> Option<(String, f64)> {
    match v {
        toml::Value::Float(f) if !f.is_finite() => Some((key, *f)),
        toml::Value::Table(t) => t.iter().find_map(|(k, v)| non_finite(v, if key.is_empty() { k.clone() } else { format!("{key}.{k}") })),
        toml::Value::Array(a) => a.iter().enumerate().find_map(|(i, v)| non_finite(v, format!("{key}[{i}]"))),
        _ => None,
    }
}

/// A number as a person reads it: plain, or in exponent form when it is very large or small
/// (`{}` prints 1e300 with three hundred digits).
fn num(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

fn check_samples(s: &Sampling) -> Result<(), String> {
    if s.samples > MAX_SAMPLES {
        return Err(format!("sampling.samples = {} is more than the {MAX_SAMPLES} L1 may take", s.samples));
    }
    Ok(())
}

fn check_tolerances(t: &Tolerances) -> Result<(), String> {
    {
        for (k, v) in [
            ("l1_rel", &t.l1_rel),
            ("l1_abs", &t.l1_abs),
            ("l2_rel", &t.l2_rel),
            ("l2_abs", &t.l2_abs),
            ("l3_floor", &t.l3_floor),
            ("l4_rel", &t.l4_rel),
            ("l3_min_order", &t.l3_min_order),
        ] {
            if !(v.value.is_finite() && v.value >= 0.0) {
                return Err(format!("tolerance {k} must be a non-negative number"));
            }
            if v.why.trim().is_empty() {
                return Err(format!("tolerance {k} has no `why`"));
            }
        }
        if let Some(v) = &t.violation {
            if !(v.value.is_finite() && v.value >= 0.0) || v.why.trim().is_empty() {
                return Err("tolerance violation must be a non-negative number with a `why`".into());
            }
        }
        for (k, v) in &t.invariants {
            if !(v.value.is_finite() && v.value >= 0.0) || v.why.trim().is_empty() {
                return Err(format!("tolerance invariants.{k} must be a non-negative number with a `why`"));
            }
        }
        if let Some(v) = &t.event_time {
            if !(v.value.is_finite() && v.value >= 0.0) || v.why.trim().is_empty() {
                return Err("tolerance event_time must be a non-negative number with a `why`".into());
            }
        }
        Ok(())
    }
}

impl RunConfig {
    pub fn ladder(&self) -> Vec<f64> {
        self.ladder.clone().unwrap_or_else(|| vec![4.0 * self.timestep, 2.0 * self.timestep, self.timestep])
    }
    /// The system's tolerances with this run's replacements.
    pub fn tolerances(&self, base: &Tolerances) -> Tolerances {
        let o = &self.tolerances;
        let pick = |a: &Option<Tol>, b: &Tol| a.clone().unwrap_or_else(|| b.clone());
        Tolerances {
            l1_rel: pick(&o.l1_rel, &base.l1_rel),
            l1_abs: pick(&o.l1_abs, &base.l1_abs),
            l2_rel: pick(&o.l2_rel, &base.l2_rel),
            l2_abs: pick(&o.l2_abs, &base.l2_abs),
            l3_min_order: pick(&o.l3_min_order, &base.l3_min_order),
            l3_floor: pick(&o.l3_floor, &base.l3_floor),
            l4_rel: pick(&o.l4_rel, &base.l4_rel),
            violation: o.violation.clone().or_else(|| base.violation.clone()),
            invariants: {
                let mut m = base.invariants.clone();
                m.extend(o.invariants.clone());
                m
            },
            event_time: o.event_time.clone().or_else(|| base.event_time.clone()),
        }
    }
}

/// A parameter set with some of its values replaced: the one way a run's rungs, L5's own
/// parameters and a sweep's points change a set. Every name must already be in the set (an
/// override never adds a parameter the system would not read).
pub fn override_params<'a>(table: &ParamTable, values: impl IntoIterator<Item = (&'a str, f64)>) -> Result<ParamTable, String> {
    let mut t = table.clone();
    for (k, v) in values {
        if !t.contains_key(k) {
            return Err(format!("`{k}` is not in the run's parameter set"));
        }
        t.insert(k.to_string(), toml::Value::Float(v));
    }
    Ok(t)
}

/// What the notes print.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(untagged)]
pub enum Printed {
    Number(f64),
    Text(String),
}

/// How the suite measures a claim on a trajectory.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Measure {
    /// Oscillation frequency from the sign changes of a state component (`y`): the changes are
    /// located by linear interpolation between output samples, and over the N_c of them
    /// f = (N_c - 1) / (2 (t_last - t_first)) (half a period between successive changes).
    CrossingFrequency { signal: String },
    /// The raw count: f = N_c / (2 T_run), T_run the run's length (to its stop, if it stopped).
    CrossingCount { signal: String },
    /// The time of the run's event `event` (a stop or a switch, located where the system locates
    /// it); a printed text claim is that the run reaches this event.
    EventTime { event: String },
    /// Largest |signal| over the run (for a qualitative claim about the size of a motion).
    Amplitude { signal: String },
    /// Growth rate of an oscillation: the least-squares slope of ln(peak |signal|) against the
    /// peak times, one peak (largest |signal| at an output point) per half-cycle between
    /// successive sign changes (the first and last, partial half-cycles left out). Positive for a
    /// growing (unstable) motion, negative for a decaying one; reported, not judged, for a
    /// printed stability claim (qualitative: "stable", "unstable").
    PeakGrowth { signal: String },
    /// Largest |value| of one of the system's monitors (a force, an acceleration) over the
    /// engine's recorded points; on the hand side, over the same points of each stage's same-h
    /// RK4 (the stage's L2 monitor range, filled in by [`fill_hand_peaks`]).
    PeakMonitor { monitor: String },
}

/// How a printed number is read.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Relation {
    /// The printed value itself, within the claim's relative tolerance.
    #[default]
    Equals,
    /// An upper bound ("remained below half a millimetre"): reproduced when the suite's value
    /// is at most the printed one.
    AtMost,
}

impl Measure {
    /// The estimator in words (reports print it beside the number).
    pub fn describe(&self) -> String {
        match self {
            Measure::CrossingFrequency { signal } => {
                format!("sign changes of `{signal}` (linear interpolation between output samples), f = (N_c - 1) / (2 (t_last - t_first))")
            }
            Measure::CrossingCount { signal } => format!("sign changes of `{signal}`, f = N_c / (2 T_run)"),
            Measure::EventTime { event } => format!("time of the event \"{event}\""),
            Measure::Amplitude { signal } => format!("max abs({signal}) over the run"),
            Measure::PeakGrowth { signal } => format!("slope of ln(peak abs({signal})) per half-cycle between sign changes [1/s]"),
            Measure::PeakMonitor { monitor } => format!("max abs({monitor}) over the engine's output points"),
        }
    }
}

/// One printed result and how the suite reproduces it.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Claim {
    pub quantity: String,
    pub seed_lines: String,
    pub printed: Printed,
    #[serde(default)]
    pub unit: String,
    /// The named run that reproduces it.
    pub run: String,
    pub measure: Measure,
    /// Relative difference within which a printed number counts as reproduced, with why.
    #[serde(default)]
    pub tolerance: Option<Tol>,
    /// Where the run's inputs depart from what the notes used (placeholder parameters).
    #[serde(default)]
    pub note: String,
    #[serde(default)]
    pub relation: Relation,
}

impl Claim {
    pub fn check(&self, runs: &BTreeMap<String, RunConfig>) -> Result<(), String> {
        if !runs.contains_key(&self.run) {
            return Err(format!("unknown run `{}`", self.run));
        }
        match (&self.printed, &self.measure) {
            (Printed::Number(v), m) => {
                if !v.is_finite() {
                    return Err("printed value must be finite".into());
                }
                if !matches!(m, Measure::Amplitude { .. } | Measure::PeakGrowth { .. }) && self.relation == Relation::Equals {
                    let t = self.tolerance.as_ref().ok_or("a printed number needs a `tolerance` (relative, with `why`)")?;
                    if !(t.value.is_finite() && t.value >= 0.0) || t.why.trim().is_empty() {
                        return Err("tolerance must be a non-negative number with a `why`".into());
                    }
                }
            }
            (Printed::Text(_), Measure::EventTime { .. } | Measure::Amplitude { .. } | Measure::PeakGrowth { .. }) => {}
            (Printed::Text(_), _) => {
                return Err(
                    "a printed text is an event (`event_time`), a qualitative size (`amplitude`) or a stability claim (`peak_growth`)"
                        .into(),
                )
            }
        }
        Ok(())
    }
}

/// A printed threshold the sweep is read against.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PrintedThreshold {
    pub value: f64,
    /// Absolute tolerance on |threshold - printed| (how many digits the notes print).
    pub tolerance: Tol,
    pub source: String,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SweepConfig {
    /// The base parameter set.
    pub params: String,
    /// The swept parameter (a key of the set).
    pub param: String,
    /// Its unit, for the report.
    pub unit: String,
    /// Sweep points, increasing.
    pub values: Vec<f64>,
    /// Other parameter values replaced at every point (e.g. an input amplitude set to 0).
    #[serde(default)]
    pub set: BTreeMap<String, f64>,
    /// The hand stage whose Jacobian is taken.
    pub stage: String,
    /// The stage whose eigenvalues select the engine's modes (optional; default `stage`). The
    /// engine's largest real part is taken over its eigenvalues matched one to one to this
    /// stage's, so that a swept printed stage that is wrong does not pick the engine's modes by
    /// its own wrong eigenvalues (the project's derivation, which L5 checks against the engine,
    /// picks them instead); the engine's modes outside the notes' dynamics (positions, a
    /// penalty's fast mode) stay out either way.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub engine_modes: Option<String>,
    pub x_op: BTreeMap<String, f64>,
    /// Components of the Jacobian block (see `Linearise::block`).
    pub block: Vec<String>,
    pub eps: f64,
    /// The engine's timestep for `mjd_transitionFD`.
    pub timestep: f64,
    /// Bisection width at which a threshold is located.
    pub bisect_tol: f64,
    /// The notes' printed threshold (optional: a claim without a number has none).
    #[serde(default)]
    pub printed: Option<PrintedThreshold>,
    /// The notes' claim, quoted, with its lines.
    pub claim: String,
    pub why: String,
}

impl Linearise {
    /// The operating point from the data file, in the state's order.
    pub fn operating_point(&self, names: &[String]) -> Result<Vec<f64>, String> {
        let x: Vec<f64> = names
            .iter()
            .map(|n| self.x_op.get(n).copied().ok_or_else(|| format!("linearise.x_op has no value for `{n}`")))
            .collect::<Result<_, _>>()?;
        if let Some(k) = self.x_op.keys().find(|k| !names.contains(k)) {
            return Err(format!("linearise.x_op names `{k}`, which is not a component of the state"));
        }
        if let Some(b) = &self.block {
            if b.is_empty() {
                return Err("linearise.block is empty".into());
            }
            block_indices(b, names)?;
        }
        if !(self.eps.is_finite() && self.eps > 0.0) {
            return Err("linearise.eps must be positive".into());
        }
        Ok(x)
    }
}

/// Indices of a `block`'s components in the state's names.
pub fn block_indices(block: &[String], names: &[String]) -> Result<Vec<usize>, String> {
    block
        .iter()
        .map(|b| {
            names.iter().position(|n| n == b).ok_or_else(|| format!("linearise.block names `{b}`, which is not a component of the state"))
        })
        .collect()
}

/// Most runs in one data file. The course's largest has 70; each run's comparisons, with their
/// series, are held until the reports are written (252 runs of hw_p4 peaked at 631 MB, about
/// 2.5 MB a run; issue 27 saw 3.6 GB for 1,000), so 256 runs stay under a gigabyte while leaving
/// room for more than three times the largest course file.
pub const MAX_RUNS: usize = 256;

/// Longest name of a run, parameter set or sweep: it becomes part of a file name
/// (`<stage>__<run>.csv.gz`, within `NAME_MAX` with the longest stage name).
pub const MAX_NAME: usize = 64;

/// A name from a data file that becomes part of a path or a terminal line: letters, digits,
/// `_`, `-` and `.`, not first a `.` (no `/`, no `..`, no control characters), at most
/// [`MAX_NAME`] bytes.
pub fn safe_name(what: &str, name: &str) -> Result<(), String> {
    let ok = !name.is_empty()
        && name.len() <= MAX_NAME
        && !name.starts_with('.')
        && name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-' || b == b'.');
    match ok {
        true => Ok(()),
        false => Err(format!(
            "{what} name `{}`: names are 1 to {MAX_NAME} letters, digits, `_`, `-` or `.` (not first), since they become file names",
            name.chars().take(80).collect::<String>().escape_debug()
        )),
    }
}

/// A parser's message with each over-long line cut (a data file's 200 KB line is echoed whole
/// by the TOML parser): the first 160 characters and how many were left out.
pub fn clip_lines(msg: &str) -> String {
    const KEEP: usize = 160;
    msg.lines()
        .map(|l| {
            let n = l.chars().count();
            match n > KEEP + 40 {
                true => format!("{}... ({} more characters)", l.chars().take(KEEP).collect::<String>(), n - KEEP),
                false => l.to_string(),
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantity_tolerances_are_checked() {
        let base = r#"
units = {}
[params.p]
[runs.a]
params = "p"
source = "t"
q0 = { x = 0.0 }
qd0 = { x = 0.0 }
horizon = 1.0
timestep = 0.1
[sampling]
samples = 1
seed = 1
q = { x = [0.0, 0.0] }
qd = { x = [0.0, 0.0] }
why = "t"
[tolerances]
l1_rel = { value = 0.0, why = "t" }
l1_abs = { value = 0.0, why = "t" }
l2_rel = { value = 0.0, why = "t" }
l2_abs = { value = 0.0, why = "t" }
l3_min_order = { value = 0.0, why = "t" }
l3_floor = { value = 0.0, why = "t" }
l4_rel = { value = 0.0, why = "t" }
"#;
        let ok =
            format!("{base}[quantities.k]\nrel = {{ value = 1e-3, why = \"t\" }}\nabs = {{ value = 1e-9, why = \"t\" }}\nruns = [\"a\"]\n");
        assert_eq!(SystemConfig::parse(&ok).unwrap().quantities["k"].runs.as_deref(), Some(&["a".to_string()][..]));
        let bad_run = ok.replace("runs = [\"a\"]", "runs = [\"zz\"]");
        assert!(SystemConfig::parse(&bad_run).unwrap_err().contains("quantities.k.runs names `zz`"));
        let no_why = ok.replace("abs = { value = 1e-9, why = \"t\" }", "abs = { value = 1e-9, why = \" \" }");
        assert!(SystemConfig::parse(&no_why).unwrap_err().contains("quantities.k.abs"));
        assert!(SystemConfig::parse(base).unwrap().quantities.is_empty(), "systems without quantities leave the table out");
    }

    #[test]
    fn waveforms() {
        let s = Waveform::Sine { amplitude: 3.0, omega: 2.0, phase: 0.0 };
        assert!((s.at(0.25) - 3.0 * 0.5f64.sin()).abs() < 1e-15);
        assert_eq!(Waveform::Constant { value: 1.5 }.at(7.0), 1.5);
    }

    #[test]
    fn waveform_parses_from_toml() {
        #[derive(Deserialize)]
        struct W {
            f: Waveform,
        }
        let w: W = toml::from_str("f = { kind = \"sine\", amplitude = 3.0, omega = 2.0 }").unwrap();
        assert_eq!(w.f, Waveform::Sine { amplitude: 3.0, omega: 2.0, phase: 0.0 });
        assert!(toml::from_str::<W>("f = { kind = \"square\", amplitude = 3.0 }").is_err());
    }
}
