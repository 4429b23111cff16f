//! What the checks find, as plain data: verdicts, levels, one row per (system, stage, run) with
//! each check's figures, run facts, printed results and sweeps, and the summary they make.
//! Every renderer reads these types; none of them renders anything.

use crate::data::config::{Printed, PrintedThreshold, Relation, Tolerances, Waveform};
use crate::data::facts::ModelFacts;
use crate::data::metrics::{sign_changes, worst_failing, ComponentError};
use crate::data::traj::Failure;
use serde::Serialize;

/// Bumped whenever a field of `summary.json` changes meaning or name.
/// 4: the verdict `approximates`, `results[].amplitude` (the amplitude ladder).
/// 7: `results[].attribution`; `first_departing` is the first stage that introduces.
pub const SCHEMA_VERSION: u32 = 7;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Agrees,
    Disagrees,
    NotComparable,
    /// A declared approximation whose error shrinks at its predicted order in the amplitude
    /// (see [`AmplitudeL`]): a success, like `agrees`.
    Approximates,
    /// A ladder that did not reach its asymptotic range by its last rung: neither a success nor
    /// a departure ([`crate::checks::ladder`]).
    Unresolved,
}

impl Verdict {
    /// The verdict as `summary.json` spells it (the one word every report uses).
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Agrees => "agrees",
            Verdict::Disagrees => "disagrees",
            Verdict::NotComparable => "not_comparable",
            Verdict::Approximates => "approximates",
            Verdict::Unresolved => "unresolved",
        }
    }
    /// Whether the verdict is a success (the exit code and JUnit treat both alike).
    pub fn holds(self) -> bool {
        matches!(self, Verdict::Agrees | Verdict::Approximates)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, serde::Deserialize)]
pub enum Level {
    L0,
    L1,
    L2,
    L3,
    L4,
    L5,
    /// A quantity comparison: a printed quantity against the engine's reading at the engine's
    /// states (see [`crate::model::quantity`]).
    Q,
}

impl Level {
    /// The level as the reports name it (`L1`, `Q`).
    pub fn name(self) -> &'static str {
        match self {
            Level::L0 => "L0",
            Level::L1 => "L1",
            Level::L2 => "L2",
            Level::L3 => "L3",
            Level::L4 => "L4",
            Level::L5 => "L5",
            Level::Q => "Q",
        }
    }
}

/// The kind of a stage: what the notes print (or `Project`, the suite's own derivation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum StageKind {
    Energy,
    Coupled,
    Explicit,
    State,
    Code,
    Project,
    /// A printed closed-form solution x(t) (first-order states; `Form::Closed`).
    #[serde(rename = "closed_form")]
    ClosedForm,
    /// A printed quantity (an inertia, an energy, a momentum) compared with the engine's own
    /// reading at the engine's states (see [`crate::model::quantity`]).
    Quantity,
}

/// One (system, stage, run).
#[derive(Debug, Clone, Serialize)]
pub struct ResultRow {
    pub system: String,
    pub stage: String,
    pub kind: StageKind,
    pub form: String,
    pub seed_lines: String,
    pub run: String,
    pub params: String,
    pub verdict: Verdict,
    /// First failing level, when the verdict is `disagrees`.
    pub level: Option<Level>,
    /// The state component (or signal) that fails first.
    pub component: Option<String>,
    pub reason: Option<Reason>,
    /// MuJoCo steps taken for this run (all timesteps together; shared by the run's stages).
    pub engine_steps: u64,
    pub l1: Option<L1>,
    pub l2: Option<L2>,
    pub l3: Option<L3>,
    pub l4: Option<L4>,
    /// A quantity stage's comparisons (quantity stages only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub quantity: Option<QuantityResult>,
    /// The penalty-stiffness ladder (runs with a `penalty` section only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub penalty: Option<PenaltyL>,
    /// L5: eigenvalues and growth rate (runs with a `linearise` section only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub l5: Option<L5>,
    /// The amplitude ladder (stages that declare an approximation only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub amplitude: Option<AmplitudeL>,
    /// For a result that disagrees: whether it carries its parent stage's departure or
    /// introduces one ([`Attribution`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub attribution: Option<Attribution>,
    /// What is wrong, for a result that disagrees ([`Diagnosis`]); none where it only carries.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diagnosis: Option<Diagnosis>,
    /// This run's part of the stage's diagnosis, merged over its failing runs into `diagnosis`.
    #[serde(skip)]
    pub diag_run: Option<RunDiag>,
    /// Against the baseline (`--baseline` runs only): what it expects and what changed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baseline: Option<Against>,
    /// Thread seconds the diagnosis took on this row (not part of `summary.json`, which sums
    /// them into `diagnosis_seconds`).
    #[serde(skip)]
    pub diagnosis_seconds: f64,
    /// The L2 time series (for CSV and plots; not part of `summary.json`).
    #[serde(skip)]
    pub series: Option<Series>,
    /// Seconds this comparison took: its checks, plus its share of the run's simulation (for
    /// JUnit's `time`; not in `summary.json`, which is the same bytes on every run).
    #[serde(skip)]
    pub seconds: f64,
}

/// Where a disagreeing result's departure comes from, along the derivation: a stage that agrees
/// with its parent (hand against hand, within L1's tolerance) while the parent disagrees only
/// carries the parent's departure, and is not searched; any other introduces one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Attribution {
    pub kind: AttributionKind,
    /// The stage it is derived from; null for the first stage of its branch.
    pub parent: Option<String>,
    /// Where it carries: the stage up its derivation that introduces the departure.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub origin: Option<String>,
    pub because: Because,
    /// The stage against its parent at the L1 samples; null where they cannot be compared.
    pub figures: Option<HandVsHand>,
    /// Why the stage cannot be compared with its parent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub not_comparable: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AttributionKind {
    Carries,
    Introduces,
}

/// Why a result carries or introduces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Because {
    /// Carries: it agrees with its parent, which disagrees with the engine.
    AgreesWithParent,
    /// Introduces: it departs from its parent, which disagrees too.
    DepartsFromParent,
    /// Introduces: its parent agrees (or approximates) on this run.
    ParentHolds,
    /// Introduces as far as can be told: its parent could not be compared with the engine.
    ParentNotComparable,
    /// Introduces: the first stage of its branch.
    NoParent,
    /// Introduces as far as can be told: the two stages cannot be evaluated at one sample.
    NotComparable,
}

/// A stage against its parent, hand against hand, at the L1 samples (or, for a quantity, the
/// run's points), relative to the scales and within the tolerances L1 (or level Q) uses.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HandVsHand {
    /// The component whose difference is largest over its tolerance.
    pub component: String,
    pub max_abs: f64,
    /// `max_abs` over the component's L1 scale.
    pub max_rel: f64,
    pub tolerance: f64,
    /// Every component within its tolerance.
    pub within: bool,
    /// Samples (or points) compared.
    pub samples: usize,
}

/// What is wrong with a disagreeing stage: the single edits of its printed expressions that
/// repair it (simplest first), or the edit that removes the most residual, and where in state
/// space the residual lives. Computed by the diagnosis check (`checks::diagnosis`) from the
/// stage's recorded terms at the L1 samples of every run it fails; the same for each of them.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Diagnosis {
    /// Set when the stage passes L1 (its residual is within tolerance) and departs later: the
    /// departure that failed instead; nothing else is searched then.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub after_l1: Option<AfterL1>,
    /// Whether the terms were searched, or why not.
    pub search: Searched,
    /// The failing runs searched, and the candidate edits tried on each.
    pub runs: Vec<String>,
    pub candidates: usize,
    /// Every edit that repairs the stage on every failing run, simplest first.
    pub repairs: Vec<Repair>,
    /// When no single edit repairs: the one that removes the most residual.
    pub partial: Option<Repair>,
    /// Where the residual lives: a sign condition found from the samples.
    pub residual_region: Option<Region>,
    /// What the list cannot tell apart (equivalent repairs, a residual form's free sign).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub ambiguity: Vec<Ambiguity>,
    /// What the repairs' `l1_before`/`l1_after` measure where it is not L1's figure: `"Q usage"`
    /// for a printed quantity (largest |printed - engine| over its tolerance). Absent: L1's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub figure: Option<String>,
    /// For a stage that departs from a parent that departs too: the same search against the
    /// parent's rates, the step of the derivation that went wrong (`figure` "against its parent").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step: Option<Box<Diagnosis>>,
}

/// Why a comparison departs, could not be compared, or what a check found, as data: the names
/// and figures its sentence needs. `report::text::reason` says it, and `summary.json` holds that
/// sentence, so every sentence a report shows is written in one place.
#[derive(Debug, Clone, PartialEq)]
pub enum Reason {
    /// A message raised below the checks (an evaluation error, an engine error), as raised.
    Message(String),
    /// The engine failed at `time`.
    EngineFailed { time: f64, message: String },
    /// An amplitude rung's engine failed.
    RungEngineFailed { eps: f64, time: f64, message: String },
    /// The engine could not be read at the amplitude ladder's operating point.
    OperatingPoint(String),
    /// A declared approximation on a run with no amplitude ladder.
    NoLadder,
    /// The stage cannot be evaluated at a sample (`at`: the state there, empty along a closed
    /// form's curve): a component it makes non-finite (by the notes' name), or the evaluation's
    /// own message.
    Unevaluable { time: f64, at: Vec<(String, f64)>, non_finite: Option<String>, message: String },
    /// L4: the hand reference (the DOP853 truth) failed.
    HandReferenceFailed { time: f64, message: String },
    /// L1: the first failing component's residual at the sampled states.
    Residual { component: String, max_abs: f64, max_rel: f64, scale: f64, tolerance: f64, samples: usize },
    /// L2: the hand side went non-finite.
    HandBlewUp { time: f64, message: String },
    /// L2: the engine's constraint violation (`None`: the data file gives no tolerance).
    Violation { max_abs: f64, tolerance: Option<f64> },
    /// L2: a located event's times.
    EventTime { name: String, hand: Option<f64>, engine: Option<f64>, difference: Option<f64>, tolerance: Option<f64> },
    /// L2: the worst failing component's error along the run.
    Trajectory { component: String, max_abs: f64, tolerance: f64, first: Option<f64> },
    /// L2: the two sides ended at different stop events.
    StopsDiffer { hand: Option<(f64, String)>, engine: Option<(f64, String)> },
    /// L4: the energy drift relative to its scale.
    EnergyDrift { rel: f64 },
    /// L4: an invariant without a tolerance in the data file.
    NoInvariantTolerance { name: String },
    /// L4: an invariant's drift on each side.
    InvariantDrift { name: String, engine_rel: f64, hand_rel: Option<f64>, tolerance: f64 },
    /// Q: a printed quantity's worst component against the engine's readings.
    Quantity { component: String, max_abs: f64, max_rel: f64, scale: f64, tolerance: f64, points: usize },
    /// L3: the reference could not be integrated.
    ReferenceFailed { message: String, time: f64 },
    /// L3: a rung did not complete.
    RungIncomplete,
    /// L3: errors at the round-off floor on `floored` of `rungs` rungs.
    RoundOffFloor { floor: f64, floored: usize, rungs: usize },
    /// L3: the fitted order against the least.
    Order { order: f64, least: f64, converges: bool },
    /// A ladder whose local slopes still climb below the least order at its last rung: not in
    /// its asymptotic range.
    NotAsymptotic { slopes: Vec<f64>, least: f64 },
    /// The penalty ladder: a rung did not complete.
    PenaltyIncomplete,
    /// The penalty ladder: no order could be fitted.
    PenaltyNoOrder,
    /// The penalty ladder's fitted order in 1/`params`.
    PenaltyOrder { order: f64, params: Vec<String>, least: f64, pass: bool },
    /// L5's findings, in order.
    L5(Vec<L5Note>),
    /// The amplitude ladder: the two measures' rungs against the predicted order, after the
    /// stage's evaluation error where it has one.
    Amplitude { error: Option<Box<Reason>>, approximation: String, order: f64, margin: f64, l1: LadderWords, l2: LadderWords, pass: bool },
}

/// One finding of L5.
#[derive(Debug, Clone, PartialEq)]
pub enum L5Note {
    NotLinearised(String),
    TransitionFailed(String),
    Eigenvalue { hand: Eig, engine: Eig, rel: f64, tolerance: f64 },
    OtherSign,
    Growth { component: String, engine_rate: f64, expected: f64, rel: f64, tolerance: f64 },
    Matched { n: usize, max_re: Option<f64> },
}

/// One amplitude-ladder measure's rungs as the sentence shows them: each rung's relative error
/// and whether it is within the exact tolerance, the fitted order, and the smallest rung's
/// error against what the order allows there where it exceeds it.
#[derive(Debug, Clone, PartialEq)]
pub struct LadderWords {
    pub figures: Vec<(f64, bool)>,
    pub order: Option<f64>,
    /// Fewer than two rungs outside the exact tolerance: no order to fit.
    pub within: bool,
    pub smallest: Option<(f64, f64)>,
    /// The local slopes between the rungs outside the exact tolerance.
    pub slopes: Vec<f64>,
    /// Still climbing below the order at the ladder's last rung.
    pub unresolved: bool,
}

/// Where a stage that passes L1 departs: the level, component and reason of its verdict. The
/// types below hold what the diagnosis found as data; `report::text` says it (and serializes it
/// as its sentence, so `summary.json` reads as the reports do).
#[derive(Debug, Clone, PartialEq)]
pub struct AfterL1 {
    pub level: Option<Level>,
    pub component: Option<String>,
    pub reason: Option<Reason>,
}

/// Where a stage's residual exceeds its tolerance.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    pub cond: Cond,
    /// The fraction of samples it classifies rightly (1: every one).
    pub fraction: f64,
    /// The run it was found on, where it does not hold on every failing run.
    pub on_run: Option<String>,
}

/// A region's condition.
#[derive(Debug, Clone, PartialEq)]
pub enum Cond {
    /// A sign condition on a sub-expression of the recorded terms (with the notes' names):
    /// `expr > 0` where `positive`, else `expr < 0`.
    Sign { expr: String, positive: bool },
    /// At every sample.
    EverySample,
    /// At every point of the run (a printed quantity's residual, compared at each point).
    EveryPoint,
}

impl Region {
    pub fn new(cond: Cond, fraction: f64) -> Region {
        Region { cond, fraction, on_run: None }
    }
    /// Holds at every sample.
    pub fn exact(&self) -> bool {
        self.fraction == 1.0
    }
    /// The same condition, read as the reports show it (a partial one to the whole percent).
    pub fn same(&self, o: &Region) -> bool {
        self.cond == o.cond
            && self.exact() == o.exact()
            && (self.exact() || (self.fraction * 100.0).round() == (o.fraction * 100.0).round())
    }
}

/// What a diagnosis cannot tell apart.
#[derive(Debug, Clone, PartialEq)]
pub enum Ambiguity {
    /// Repairs (term, replacement, edit) that leave the same residual: one edit of the dynamics.
    SameDynamics(Vec<(String, String, String)>),
    /// This many distinct repairs.
    Distinct(usize),
    /// A residual form's overall sign is free.
    ResidualSign,
}

/// Whether the diagnosis searched a stage's terms, or why not.
#[derive(Debug, Clone, PartialEq)]
pub enum Searched {
    Searched,
    /// The stage holds L1 and departs later: nothing to search.
    L1Holds,
    NoL1,
    NoSamples,
    /// The engine failed at the L1 samples.
    EngineFailed(String),
    /// The stage's form (by name) is not written over `Num`.
    FormNotRecorded(String),
    /// A printed quantity's formula (its kind) is not written over `Num`.
    StageNotRecorded(String),
    /// The recording does not give the stage's own L1 (a code branch goes the other way).
    DoesNotReproduce,
    /// The recording differs from the stage at `differ` of `of` samples.
    DiffersAtSamples {
        differ: usize,
        of: usize,
    },
    /// The recording differs from a quantity's formula at `differ` of `of` points.
    DiffersAtPoints {
        differ: usize,
        of: usize,
    },
    /// A message of the recorder, as raised.
    Message(String),
}

impl Default for Searched {
    fn default() -> Searched {
        Searched::Message(String::new())
    }
}

/// One single edit of a stage.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct Repair {
    /// The edited equation, named as `results[].component` names the rate it gives.
    pub component: String,
    /// One of negate, delete, scale, multiply_param, divide_param, replace_leaf, swap_function,
    /// power, multiply_function.
    pub edit: String,
    /// The summand as recorded from the source, with the notes' names.
    pub term: String,
    pub replacement: String,
    pub seed_lines: String,
    /// L1's worst relative residual over the failing runs, before and after the edit (null
    /// where L1 was not run on the edited stage).
    pub l1_before: f64,
    pub l1_after: f64,
    /// The fraction of the squared residual (over tolerance) the edit removes.
    pub removes: f64,
    /// L2 of the edited stage on one failing run (`agrees`/`disagrees`), null where not run.
    pub l2: Option<String>,
    /// The run L2 was integrated on.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub l2_run: Option<String>,
}

/// One run's part of a stage's diagnosis (not serialized: merged into [`Diagnosis`]).
#[derive(Debug, Clone, Default)]
pub struct RunDiag {
    /// Why the terms were not searched (`None`: searched).
    pub search: Option<Searched>,
    /// Worst relative L1 residual of the stage on this run.
    pub l1_before: f64,
    /// Sum over samples and failing components of (residual / tolerance)^2.
    pub sse_before: f64,
    pub candidates: Vec<Candidate>,
    /// Sign conditions that hold exactly where the residual exceeds its tolerance, simplest
    /// first; else the best one.
    pub regions: Vec<Region>,
    /// L2 of this run's simplest repair: (its key, passed).
    pub l2: Option<(String, bool)>,
    /// The stage's equations are residuals (= 0), whose overall sign is free.
    pub residual_form: bool,
    /// [`Diagnosis::figure`].
    pub figure: Option<String>,
    /// [`Diagnosis::step`]: this run's search against the parent's rates.
    pub step: Option<Box<RunDiag>>,
}

/// One candidate edit on one run.
#[derive(Debug, Clone, Default)]
pub struct Candidate {
    /// Identifies the edit across runs: equation, kind, term and replacement.
    pub key: String,
    /// Simplicity: (kind rank, term size).
    pub rank: (u8, usize),
    pub repair: Repair,
    pub repairs: bool,
    pub sse_after: f64,
    /// `repair.replacement` is the edited summand as it reads (else the edit's short form).
    pub full_text: bool,
}

/// A result (or printed result) against the baseline: what the baseline expects (`None`: not
/// in it) and each change the gate found, empty when the result is what it expects.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Against {
    pub expected: Option<String>,
    pub changes: Vec<String>,
}

/// The gate's run against a baseline, for the reports.
#[derive(Debug, Clone, Serialize)]
pub struct BaselineRun {
    /// The baseline file, as given.
    pub file: String,
    /// Every change, as the gate prints it (`changed: ...`).
    pub changes: Vec<String>,
}

/// Both sides' signals on the common grid of a same-h comparison.
#[derive(Debug, Clone, Default)]
pub struct Series {
    pub names: Vec<String>,
    /// Unit of each signal, as the system declares it (`m`, `rad/s`).
    pub units: Vec<String>,
    pub t: Vec<f64>,
    /// Flat, `names.len()` per point.
    pub hand: Vec<f64>,
    pub engine: Vec<f64>,
    /// Per signal.
    pub tolerance: Vec<f64>,
    /// The engine's constraint violation at each point, for models with constraints.
    pub violation: Vec<f64>,
}

impl ResultRow {
    /// A row with no levels measured yet (`not_comparable` until judged): the one place every
    /// result field is listed, for dynamics stages and quantity stages alike.
    pub fn blank(system: &str, stage: &str, kind: StageKind, form: &str, seed_lines: &str) -> Self {
        ResultRow {
            system: system.into(),
            stage: stage.into(),
            kind,
            form: form.into(),
            seed_lines: seed_lines.into(),
            run: String::new(),
            params: String::new(),
            verdict: Verdict::NotComparable,
            level: None,
            component: None,
            reason: None,
            engine_steps: 0,
            l1: None,
            l2: None,
            l3: None,
            l4: None,
            quantity: None,
            penalty: None,
            l5: None,
            amplitude: None,
            attribution: None,
            diagnosis: None,
            diag_run: None,
            diagnosis_seconds: 0.0,
            baseline: None,
            series: None,
            seconds: 0.0,
        }
    }
    /// The file name of this comparison's CSV under `csv/<system>/`.
    pub fn csv_name(&self) -> String {
        format!("{}__{}.csv", self.stage, self.run)
    }
    /// Whether the baseline (`--baseline`) found a change in this result.
    pub fn changed(&self) -> bool {
        self.baseline.as_ref().is_some_and(|b| !b.changes.is_empty())
    }
    pub fn fail(&mut self, level: Level, component: Option<String>, reason: Option<Reason>) {
        self.verdict = Verdict::Disagrees;
        self.level = Some(level);
        self.component = component;
        self.reason = reason;
    }
}

/// L1: acceleration residual at sampled states.
#[derive(Debug, Clone, Serialize)]
pub struct L1 {
    pub samples: usize,
    pub seed: u64,
    pub components: Vec<ComponentError>,
    pub pass: bool,
    pub error: Option<Reason>,
    #[serde(skip)]
    pub engine_error: Option<Failure>,
    /// Per component, the engine's largest deviation from the operating point's rate over the
    /// samples (the amplitude ladder's scale; the plain scale where no offset is given).
    #[serde(skip)]
    pub deviation: Vec<f64>,
}

impl L1 {
    pub fn engine_failed(samples: usize, f: Failure) -> L1 {
        L1 {
            samples,
            seed: 0,
            components: vec![],
            pass: false,
            error: Some(Reason::Message(f.message.clone())),
            engine_error: Some(f),
            deviation: vec![],
        }
    }
    /// The failing component; a failing energy (T, V) comes first, since a kinematic defect is
    /// the cause of the acceleration errors that follow from it.
    fn first_failing(&self) -> Option<&ComponentError> {
        let energies: Vec<ComponentError> = self.components.iter().filter(|c| c.component == "T" || c.component == "V").cloned().collect();
        match worst_failing(&energies) {
            Some(e) => self.components.iter().find(|c| c.component == e.component),
            None => worst_failing(&self.components),
        }
    }
    pub fn failing_component(&self) -> Option<String> {
        self.first_failing().map(|c| c.component.clone())
    }
    pub fn reason(&self) -> Option<Reason> {
        self.error.clone().or_else(|| {
            self.first_failing().map(|c| Reason::Residual {
                component: c.component.clone(),
                max_abs: c.max_abs,
                max_rel: c.max_rel,
                scale: c.scale,
                tolerance: c.tolerance,
                samples: self.samples,
            })
        })
    }
    /// Largest relative residual over the components.
    pub fn max_rel(&self) -> f64 {
        self.components.iter().map(|c| c.max_rel).fold(0.0, f64::max)
    }
}

/// L2: same-h RK4 trajectories.
#[derive(Debug, Clone, Serialize)]
pub struct L2 {
    pub timestep: f64,
    pub points: usize,
    pub hand_steps: u64,
    pub components: Vec<ComponentError>,
    pub pass: bool,
    pub hand_stop: Option<(f64, String)>,
    pub engine_stop: Option<(f64, String)>,
    pub hand_failure: Option<Failure>,
    pub engine_failure: Option<Failure>,
    /// The engine's constraint violation over the run, for models with constraints.
    pub violation: Option<Violation>,
    /// Watched quantities (a contact's normal force) and when each changes sign, on each side.
    pub monitors: Vec<Monitor>,
    /// A located event the run ended at, with both sides' times (systems with events only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub event: Option<EventTimes>,
}

/// A watched quantity along the run: its range and the times it changes sign on each side
/// (linear interpolation between output points).
#[derive(Debug, Clone, Serialize)]
pub struct Monitor {
    pub name: String,
    pub hand_range: [f64; 2],
    pub engine_range: [f64; 2],
    pub hand_sign_changes: Vec<f64>,
    pub engine_sign_changes: Vec<f64>,
}

impl Monitor {
    /// Column `i` of flat rows of `m` values at times `t`.
    pub fn new(name: &str, t: &[f64], hand: &[f64], engine: &[f64], m: usize, i: usize) -> Monitor {
        let col = |v: &[f64]| -> Vec<f64> { v.chunks(m).map(|r| r[i]).collect() };
        let (h, e) = (col(hand), col(engine));
        let range = |v: &[f64]| [v.iter().cloned().fold(f64::INFINITY, f64::min), v.iter().cloned().fold(f64::NEG_INFINITY, f64::max)];
        Monitor {
            name: name.into(),
            hand_range: range(&h),
            engine_range: range(&e),
            hand_sign_changes: sign_changes(t, &h),
            engine_sign_changes: sign_changes(t, &e),
        }
    }
}

/// The largest constraint violation on the engine side, against its tolerance.
#[derive(Debug, Clone, Serialize)]
pub struct Violation {
    pub max_abs: f64,
    /// None when the data file gives no `violation` tolerance (which fails the level).
    pub tolerance: Option<f64>,
    pub pass: bool,
}

impl L2 {
    pub fn failing_component(&self) -> Option<String> {
        if let Some(f) = &self.hand_failure {
            return Some(format!("hand side: {}", f.message));
        }
        if self.violation.as_ref().is_some_and(|v| !v.pass) {
            return Some("violation".into());
        }
        if self.hand_stop.as_ref().map(|s| &s.1) != self.engine_stop.as_ref().map(|s| &s.1) {
            return Some("stop event".into());
        }
        if self.event.as_ref().is_some_and(|e| !e.pass) {
            return Some("event time".into());
        }
        worst_failing(&self.components).map(|c| c.component.clone())
    }
    pub fn reason(&self) -> Option<Reason> {
        if let Some(f) = &self.hand_failure {
            return Some(Reason::HandBlewUp { time: f.time, message: f.message.clone() });
        }
        if let Some(v) = self.violation.as_ref().filter(|v| !v.pass) {
            return Some(Reason::Violation { max_abs: v.max_abs, tolerance: v.tolerance });
        }
        if let Some(e) =
            self.event.as_ref().filter(|e| !e.pass && self.hand_stop.as_ref().map(|s| &s.1) == self.engine_stop.as_ref().map(|s| &s.1))
        {
            return Some(Reason::EventTime {
                name: e.name.clone(),
                hand: e.hand,
                engine: e.engine,
                difference: e.difference,
                tolerance: e.tolerance,
            });
        }
        if let Some(c) = worst_failing(&self.components) {
            return Some(Reason::Trajectory {
                component: c.component.clone(),
                max_abs: c.max_abs,
                tolerance: c.tolerance,
                first: c.first_exceedance,
            });
        }
        Some(Reason::StopsDiffer { hand: self.hand_stop.clone(), engine: self.engine_stop.clone() })
    }
}

/// One rung of the amplitude ladder: the run scaled by `eps` about its operating point.
#[derive(Debug, Clone, Serialize)]
pub struct AmpRungResult {
    pub eps: f64,
    /// L1: the worst component's largest residual over its engine rate's deviation from the
    /// operating point's.
    pub l1_rel: f64,
    pub l1_component: Option<String>,
    /// Every L1 component within the run's own (exact-dynamics) tolerance.
    pub l1_within: bool,
    /// L2: the worst component's largest error over its engine deviation from the operating motion.
    pub l2_rel: f64,
    pub l2_component: Option<String>,
    pub l2_within: bool,
}

/// The amplitude ladder of a declared approximation (see `checks::amplitude`).
#[derive(Debug, Clone, Serialize)]
pub struct AmplitudeL {
    /// What the stage neglects: `linear`, `small in th`, `products dropped`.
    pub approximation: String,
    /// Where the notes say so.
    pub seed_lines: String,
    pub predicted_order: f64,
    pub why: String,
    /// The fitted orders must reach `predicted_order - margin`.
    pub margin: f64,
    /// What the ladder scales (the state about the operating point, parameters, inputs).
    pub scaled: String,
    /// eps = 1 (the run itself), 1/2, 1/4, 1/8, and the finer rungs the ladder added.
    pub rungs: Vec<AmpRungResult>,
    /// Least-squares slope of ln(error) over ln(eps) on the rungs outside the exact tolerance
    /// (null: fewer than two such rungs).
    pub l1_order: Option<f64>,
    pub l2_order: Option<f64>,
    pub l1_pass: bool,
    pub l2_pass: bool,
    pub pass: bool,
    /// The run's own amplitude: each state component's largest deviation from the operating
    /// motion over the engine's run (name, value, unit).
    pub amplitude: Vec<(String, f64, String)>,
    pub note: Reason,
}

/// One rung of the L3 ladder.
#[derive(Debug, Clone, Serialize)]
pub struct Rung {
    pub h: f64,
    /// Largest error over the run relative to the signal's range, worst component.
    pub max_rel_error: f64,
    pub component: Option<String>,
    pub engine_steps: u64,
}

#[derive(Debug, Clone, Serialize)]
pub struct L3 {
    /// The rungs the ladder took, coarsest first ([`crate::checks::ladder`]).
    pub rungs: Vec<Rung>,
    pub order: Option<f64>,
    pub min_order: f64,
    pub floor: f64,
    pub pass: bool,
    /// The ladder's slopes were still climbing below the least order at its last rung.
    pub unresolved: bool,
    /// The engine's own change between its two finest rungs, on the same scales: Richardson's
    /// measure of the engine's error there.
    pub engine_difference: Option<f64>,
    pub component: Option<String>,
    pub note: Reason,
}

#[derive(Debug, Clone, Serialize)]
pub struct L4 {
    pub points: usize,
    /// max |E(t) - E(0)| over the energy scale.
    pub rel: f64,
    pub scale: f64,
    pub tolerance: f64,
    pub pass: bool,
    pub error: Option<String>,
    /// The system's declared invariants (angular momentum, ...), where it declares any.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub invariants: Vec<InvariantDrift>,
}

/// L4 on one declared invariant: its largest drift relative to its magnitude on the engine run
/// (at the run's timestep) and on the stage's reference mapped into the engine.
#[derive(Debug, Clone, Serialize)]
pub struct InvariantDrift {
    pub name: String,
    pub engine_rel: f64,
    /// None where the invariant is not determined by the notes' state (engine run only).
    pub hand_rel: Option<f64>,
    /// None when the data file gives no tolerance for it (which fails the level).
    pub tolerance: Option<f64>,
    pub pass: bool,
    pub error: Option<Reason>,
}

impl L4 {
    pub fn failed(msg: String) -> L4 {
        L4 { points: 0, rel: f64::INFINITY, scale: 0.0, tolerance: 0.0, pass: false, error: Some(msg), invariants: vec![] }
    }
}

/// A complex eigenvalue [re, im] (serialized as a pair for plotting).
pub type Eig = [f64; 2];

#[derive(Debug, Clone, Serialize)]
pub struct EigMatch {
    pub hand: Eig,
    pub engine: Eig,
    pub rel_error: f64,
    pub pass: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct Growth {
    pub component: String,
    pub t_from: f64,
    /// Slope of ln|x_k| on the engine's run at the run's timestep.
    pub engine_rate: f64,
    /// The same on the stage's reference trajectory.
    pub hand_rate: f64,
    /// What the engine's rate is compared with: the stage's own largest real part.
    pub expected: f64,
    pub rel_error: f64,
    pub tolerance: f64,
    pub pass: bool,
}

/// The engine side of L5, shared by a run's stages.
#[derive(Debug, Clone, Serialize)]
pub struct EngineL5 {
    pub timestep: f64,
    /// Continuous-time eigenvalues ln(lambda_d)/h of `mjd_transitionFD`, sorted by real part
    /// (largest first).
    pub eigenvalues: Vec<Eig>,
    pub error: Option<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct L5 {
    pub x_op: Vec<(String, f64)>,
    pub tolerance: f64,
    pub hand: Vec<Eig>,
    pub engine: EngineL5,
    pub matches: Vec<EigMatch>,
    pub hand_max_re: Option<f64>,
    pub engine_matched_max_re: Option<f64>,
    pub sign_agrees: bool,
    pub growth: Option<Growth>,
    pub pass: bool,
    pub note: Reason,
}

/// One rung: the penalty value, its timestep, and its distance to the stage.
#[derive(Debug, Clone, Serialize)]
pub struct PenaltyRung {
    pub value: f64,
    pub timestep: f64,
    /// Largest error over the run relative to the signal's range, worst component.
    pub max_rel_error: f64,
    pub component: Option<String>,
    pub engine_steps: u64,
}

/// The penalty ladder of one (stage, run).
#[derive(Debug, Clone, Serialize)]
pub struct PenaltyL {
    pub params: Vec<String>,
    pub rungs: Vec<PenaltyRung>,
    /// Fitted order of the distance in 1/value (None: fewer than two finite rungs).
    pub order: Option<f64>,
    pub min_order: f64,
    /// The data file's reason for `min_order`: the order predicted from the physics.
    pub prediction: String,
    pub pass: bool,
    pub component: Option<String>,
    pub note: Reason,
}

/// One comparison of a stage on one run.
#[derive(Debug, Clone, Serialize)]
pub struct ComparisonResult {
    pub name: String,
    /// Key of its tolerance in the data file.
    pub tolerance_key: String,
    pub rel: f64,
    pub abs: f64,
    pub why_rel: String,
    pub why_abs: String,
    /// Per component: error statistics (`tolerance` = abs + rel * scale).
    pub components: Vec<ComponentError>,
    pub pass: bool,
}

/// A quantity stage's result on one run.
#[derive(Debug, Clone, Serialize)]
pub struct QuantityResult {
    /// Output points compared (the run's engine trajectory).
    pub points: usize,
    pub comparisons: Vec<ComparisonResult>,
    /// Comparisons of the stage that the data file does not make in this run.
    pub not_in_this_run: Vec<String>,
    pub pass: bool,
}

impl QuantityResult {
    /// Largest |printed - engine| over its tolerance.
    pub fn usage(&self) -> f64 {
        self.comparisons
            .iter()
            .flat_map(|c| &c.components)
            .map(|c| if c.tolerance > 0.0 { c.max_abs / c.tolerance } else { f64::INFINITY })
            .fold(0.0, f64::max)
    }
}

/// A located event on both sides of a same-h comparison: the event time is a compared signal of
/// its own (hand RK4 against the engine at the same timestep), and the stage's DOP853 reference
/// gives the converged time.
#[derive(Debug, Clone, serde::Serialize)]
pub struct EventTimes {
    pub name: String,
    /// Located time on each side; None where that side's run did not end at this event.
    pub hand: Option<f64>,
    pub engine: Option<f64>,
    pub reference: Option<f64>,
    /// |hand - engine| [s].
    pub difference: Option<f64>,
    /// The `event_time` tolerance (None: the data file gives none, which fails the comparison).
    pub tolerance: Option<f64>,
    pub pass: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Reproduced,
    NotReproduced,
    /// A qualitative claim: the suite's number is reported, not judged.
    Measured,
}

/// The measure on one stage's hand trajectory.
#[derive(Debug, Clone, Serialize)]
pub struct HandValue {
    pub stage: String,
    pub value: Option<f64>,
}

/// A printed result beside the suite's.
#[derive(Debug, Clone, Serialize)]
pub struct PrintedResult {
    pub system: String,
    pub quantity: String,
    pub seed_lines: String,
    pub run: String,
    pub unit: String,
    pub printed: Printed,
    pub estimator: String,
    /// The suite's value: the measure on the engine's trajectory of the run (None: the measure
    /// has no value there, e.g. no sign change or no such event).
    pub suite: Option<f64>,
    /// (suite - printed) / |printed|, for printed numbers.
    pub rel_diff: Option<f64>,
    pub tolerance: Option<f64>,
    pub status: Status,
    /// How the engine's run ended.
    pub engine_stop: Option<(f64, String)>,
    pub hand: Vec<HandValue>,
    pub note: String,
    pub relation: Relation,
    /// Against the baseline (`--baseline` runs only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baseline: Option<Against>,
    /// The claim's place in the data file (rows are reported in that order).
    #[serde(skip)]
    pub order: usize,
    /// The monitor a `peak_monitor` claim reads (its hand values come from the stages' L2).
    #[serde(skip)]
    pub monitor: Option<String>,
    /// A printed eigenvalue's value (its hand values come from the stages' L5).
    #[serde(skip)]
    pub eigenvalue: Option<Eig>,
}

impl PrintedResult {
    pub fn measure_is_event(&self) -> bool {
        self.estimator.starts_with("time of the event")
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct SweepPoint {
    pub value: f64,
    pub hand_max_re: f64,
    pub engine_max_re: f64,
    /// Largest real part > 0.
    pub hand_unstable: bool,
    pub engine_unstable: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct Threshold {
    /// "hand" or "engine".
    pub side: String,
    /// Bracket after bisection (stable/unstable sides) and its midpoint.
    pub lo: f64,
    pub hi: f64,
    pub value: f64,
    pub iterations: usize,
    /// |value - printed| within the printed tolerance (None without a printed value).
    pub matches_printed: Option<bool>,
}

#[derive(Debug, Clone, Serialize)]
pub struct SweepResult {
    pub system: String,
    pub name: String,
    pub params: String,
    pub param: String,
    pub unit: String,
    pub stage: String,
    pub points: Vec<SweepPoint>,
    pub thresholds: Vec<Threshold>,
    pub printed: Option<PrintedThreshold>,
    pub claim: String,
    /// Every point's hand and engine signs agree, and every threshold matches the printed value.
    pub pass: bool,
    pub error: Option<String>,
    /// Thread seconds of measuring it (both sides' points and bisections).
    pub seconds: f64,
}

/// One engine run of a run: what it is for, its timestep, the steps it took (fewer than the
/// horizon needs where a stop event or a failure ended it, none for a steady operating motion),
/// and the penalty value of a penalty rung or the eps of an amplitude rung.
#[derive(Debug, Clone, Serialize)]
pub struct EngineRung {
    pub kind: RungKind,
    pub timestep: f64,
    pub steps: u64,
    pub value: Option<f64>,
}

/// What an engine run is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RungKind {
    /// The run's own model at its own timestep.
    Main,
    /// An L3 timestep rung.
    L3,
    Penalty,
    Amplitude,
}

/// Facts of one (system, run), shared by its stages.
#[derive(Debug, Clone, Serialize)]
pub struct RunInfo {
    pub system: String,
    pub run: String,
    pub params: String,
    pub source: String,
    pub horizon: f64,
    pub timestep: f64,
    pub ladder: Vec<f64>,
    /// Output interval of L2 (the run's timestep) and of the L3 ladder.
    pub grid_dt: f64,
    pub ladder_grid_dt: f64,
    pub conservative: bool,
    pub inputs: Vec<(String, Waveform)>,
    pub engine_steps: u64,
    /// Where `engine_steps` went: one entry per engine run (timestep rungs, then penalty rungs).
    pub engine_rungs: Vec<EngineRung>,
    /// L0: the model as MuJoCo compiled it for this run.
    pub facts: ModelFacts,
    /// The engine's own energy drift at each timestep (conservative runs): a check of the MJCF.
    pub engine_energy_drift: Vec<(f64, f64)>,
    pub engine_stop: Option<(f64, String)>,
    pub engine_failure: Option<Failure>,
    pub tolerances: Tolerances,
    /// Thread seconds of the run's simulation by part (`sim::tally::Part`: main, l3, penalty,
    /// amplitude, l1_samples, l5, along, hand, truth), as `[part, seconds]`.
    pub seconds: Vec<(String, f64)>,
    /// Thread seconds per check over the run's stages (a ladder's rungs stepped on demand
    /// included), as `[check, seconds]`.
    pub check_seconds: Vec<(String, f64)>,
}

/// A stage's verdicts over the runs, in derivation order.
#[derive(Debug, Clone, Serialize)]
pub struct ChainLink {
    pub stage: String,
    /// Null when the stage produced no result (its system's inputs could not be used).
    pub kind: Option<StageKind>,
    pub seed_lines: String,
    /// `agrees` only when every run agrees.
    pub verdict: Verdict,
    pub runs: Vec<(String, Verdict)>,
    /// The diagnosis of its first disagreeing result that introduces; `summary.json` shows it
    /// as one sentence (`report::text::sentence`), the renderers as theirs.
    #[serde(skip)]
    pub diagnosis: Option<Diagnosis>,
    /// The attribution of that result (else of its first disagreeing one), as a sentence in
    /// `summary.json`.
    #[serde(skip)]
    pub attribution: Option<Attribution>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Departure {
    pub stage: String,
    pub run: String,
    pub level: Option<Level>,
    pub component: Option<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct SystemSummary {
    pub system: String,
    pub title: String,
    pub chain: Vec<ChainLink>,
    /// The first stage in derivation order that introduces a departure from the engine.
    pub first_departing: Option<Departure>,
}

/// An input that could not be validated: the file, the system and the problem.
#[derive(Debug, Clone, Serialize)]
pub struct InputError {
    pub system: String,
    pub file: String,
    pub message: String,
}

#[derive(Debug, Clone, Default, Serialize)]
pub struct Summary {
    pub schema_version: u32,
    pub mujoco_version: i32,
    pub wall_seconds: f64,
    /// Thread seconds spent in the diagnosis (summed over the worker threads; 0 without it).
    pub diagnosis_seconds: f64,
    pub systems: Vec<SystemSummary>,
    pub results: Vec<ResultRow>,
    pub runs: Vec<RunInfo>,
    pub errors: Vec<InputError>,
    /// The results the notes print beside the suite's (systems that declare them).
    #[serde(rename = "references", skip_serializing_if = "Vec::is_empty")]
    pub printed: Vec<PrintedResult>,
    /// Threshold sweeps (module `sweep`); absent when no system has one.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sweeps: Vec<SweepResult>,
    /// The gate's comparison with `--baseline` (absent without one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baseline: Option<BaselineRun>,
    /// Every file of the report set, relative to the report folder (`summary.json` among them):
    /// the folder holds these and nothing else.
    pub files: Vec<String>,
    /// The verdicts counted once, when the summary is made final (`analysis::finish`); every
    /// renderer reads them from here.
    #[serde(skip)]
    pub counts: Counts,
}

/// How many results have each verdict, and how many systems were not validated at all.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    pub agrees: usize,
    pub approximates: usize,
    pub disagrees: usize,
    pub not_comparable: usize,
    pub unresolved: usize,
    /// Systems stopped by an input error before any result: listed, never compared.
    pub not_validated: usize,
    /// Printed results the run does not reproduce.
    pub not_reproduced: usize,
}

impl Counts {
    pub fn of(s: &Summary) -> Counts {
        let n = |v: Verdict| s.results.iter().filter(|r| r.verdict == v).count();
        let not_validated = s
            .systems
            .iter()
            .filter(|sys| !s.results.iter().any(|r| r.system == sys.system) && s.errors.iter().any(|e| e.system == sys.system))
            .count();
        Counts {
            agrees: n(Verdict::Agrees),
            approximates: n(Verdict::Approximates),
            disagrees: n(Verdict::Disagrees),
            not_comparable: n(Verdict::NotComparable),
            unresolved: n(Verdict::Unresolved),
            not_validated,
            not_reproduced: s.printed.iter().filter(|p| p.status == Status::NotReproduced).count(),
        }
    }
}

/// The stage chain of a system from its rows (stages in derivation order).
pub fn chain(system: &str, title: &str, stages: &[&str], rows: &[ResultRow]) -> SystemSummary {
    let mut links = vec![];
    let mut first = None;
    for st in stages {
        let mine: Vec<&ResultRow> = rows.iter().filter(|r| r.system == system && r.stage == *st).collect();
        let verdict = if mine.iter().any(|r| r.verdict == Verdict::Disagrees) {
            Verdict::Disagrees
        } else if !mine.is_empty() && mine.iter().all(|r| r.verdict == Verdict::Agrees) {
            Verdict::Agrees
        } else if !mine.is_empty() && mine.iter().all(|r| r.verdict.holds()) {
            Verdict::Approximates
        } else {
            Verdict::NotComparable
        };
        // A result without an attribution introduces (nothing shows it carries).
        let disagreeing = || mine.iter().filter(|r| r.verdict == Verdict::Disagrees);
        let introducing = disagreeing().find(|r| r.attribution.as_ref().is_none_or(|a| a.kind == AttributionKind::Introduces));
        if first.is_none() {
            if let Some(r) = introducing {
                first = Some(Departure { stage: st.to_string(), run: r.run.clone(), level: r.level, component: r.component.clone() });
            }
        }
        let shown = introducing.or_else(|| disagreeing().next());
        let (kind, seed_lines) = match mine.first() {
            Some(r) => (Some(r.kind), r.seed_lines.clone()),
            None => (None, String::new()),
        };
        links.push(ChainLink {
            stage: st.to_string(),
            kind,
            seed_lines,
            verdict,
            runs: mine.iter().map(|r| (r.run.clone(), r.verdict)).collect(),
            diagnosis: match introducing {
                Some(r) => r.diagnosis.clone().or_else(|| disagreeing().find_map(|r| r.diagnosis.clone())),
                None => None,
            },
            attribution: shown.and_then(|r| r.attribution.clone()),
        });
    }
    SystemSummary { system: system.into(), title: title.into(), chain: links, first_departing: first }
}

/// What one run yields: its facts, one row per stage (and per quantity stage it compares), and
/// the printed results it reproduces.
pub struct RunOutcome {
    pub info: RunInfo,
    pub rows: Vec<ResultRow>,
    pub printed: Vec<PrintedResult>,
}

/// Everything one system produced: rows, run facts, printed results, sweeps, and the inputs that
/// failed.
#[derive(Default)]
pub struct SystemOutcome {
    pub rows: Vec<ResultRow>,
    pub runs: Vec<RunInfo>,
    pub errors: Vec<InputError>,
    pub printed: Vec<PrintedResult>,
    pub sweeps: Vec<SweepResult>,
    /// Thread seconds the diagnosis took over the runs (merging them), beside the rows' own.
    pub diagnosis_seconds: f64,
}
