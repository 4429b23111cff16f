//! What a course system provides: its coordinates, its MJCF map, its parameters and its stages.
//!
//! A system module implements [`System`] with its own typed parameter struct; the harness only sees
//! the type-erased [`DynSystem`], so adding a system never touches the harness.

use crate::data::config::ParamTable;
use crate::data::results::StageKind;
use crate::data::HarnessError;
use crate::model::bind::{Form, Twinned};
pub use crate::model::derivation::Derivation;
use crate::model::engine_map::EngineMap;
use crate::model::events::EventSpec;
use crate::model::forms::{StageFn, TermsFn};
pub use crate::model::layout::{
    invariant_width, Coord, EngineJoint, Input, Invariant, JointKind, Layout, Slot, Var, MAX_DOF, MAX_INPUTS, MAX_INVARIANT_WIDTH,
    MAX_MONITORS, MAX_X,
};
use crate::model::quantity::{BoundQuantity, QuantityStage};
use crate::model::sym::Lifted;
pub use crate::model::terms::RecordFn;
use crate::model::terms::Recorded;
use mujoco::Model;
use serde::de::DeserializeOwned;

/// What an approximate stage neglects (see [`Approx`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "kind", content = "in")]
pub enum ApproxKind {
    /// Linear about the run's operating point (every term of second order and above dropped).
    Linear,
    /// Small in the named components (sin th ~ th, cos th ~ 1).
    SmallIn(&'static [&'static str]),
    /// Products of small quantities dropped, the rest kept.
    ProductsDropped,
}

/// A stage the notes print as an approximation on purpose (linearised, "th is small", products
/// dropped). It is judged by the amplitude ladder ([`crate::checks::amplitude`]): its error
/// relative to the deviation from the operating point must shrink at `order` in the amplitude.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Approx {
    pub kind: ApproxKind,
    /// Where the notes say that the stage is approximate.
    pub seed_lines: &'static str,
    /// The predicted order in amplitude of the relative error: 1 where quadratic terms are
    /// neglected, 2 where the system is odd about the operating point (the neglected terms are
    /// cubic, as in sin th ~ th).
    pub order: f64,
    /// Why the order is what it is.
    pub why: &'static str,
}

/// A printed stage of a derivation: its name (`newton.coupled`), kind, seed lines and dynamics.
///
/// Declared in one line with [`Stage::printed`], [`Stage::code`] or [`Stage::project`]; the
/// kind of a printed stage follows from its form. An approximate stage says so with
/// [`Stage::approximates`].
pub struct Stage<P> {
    pub name: &'static str,
    pub kind: StageKind,
    /// Line ranges in `000_9f2a18086cddd9a3.txt` the stage transcribes.
    pub seed_lines: &'static str,
    /// One line on what the stage is (shown in reports).
    pub note: &'static str,
    pub form: Form<P>,
    /// The approximation the stage makes on purpose, if it makes one.
    pub approx: Option<Approx>,
    /// The form's recording twin, where the form is written over `Num` ([`crate::form!`], or
    /// brought by the form itself: an energy form's, [`Form::twin`]).
    pub terms: Option<Box<dyn TermsFn<P>>>,
    /// The stage it is derived from ([`Derivation`]).
    pub derivation: Derivation,
}

impl<P> Stage<P> {
    /// A stage the notes print as equations; its kind is the form's ([`Form::kind`]).
    pub fn printed(name: &'static str, seed_lines: &'static str, note: &'static str, form: impl Into<Twinned<P>>) -> Self {
        let Twinned { form, twin } = form.into();
        Stage { name, kind: form.kind(), seed_lines, note, terms: twin, form, approx: None, derivation: Derivation::Branch }
    }
    /// The notes' Matlab/Mathematica right-hand side, transcribed.
    pub fn code(name: &'static str, seed_lines: &'static str, note: &'static str, form: impl Into<Twinned<P>>) -> Self {
        let Twinned { form, twin } = form.into();
        Stage { name, kind: StageKind::Code, seed_lines, note, terms: twin, form, approx: None, derivation: Derivation::Branch }
    }
    /// The suite's own derivation (its module doc says how it was derived).
    pub fn project(name: &'static str, seed_lines: &'static str, note: &'static str, form: impl Into<Twinned<P>>) -> Self {
        let Twinned { form, twin } = form.into();
        Stage { name, kind: StageKind::Project, seed_lines, note, terms: twin, form, approx: None, derivation: Derivation::Branch }
    }
    /// A printed stage whose printed kind differs from its form's: equations the notes print
    /// coupled but that the transcription solves in the order printed (`Form::FirstOrder`).
    pub fn as_kind(mut self, kind: StageKind) -> Self {
        self.kind = kind;
        self
    }
    /// Declares the stage an approximation: the amplitude ladder judges it instead of the
    /// exact-dynamics tolerances of L1, L2, L3, L4 and the penalty ladder.
    pub fn approximates(mut self, approx: Approx) -> Self {
        self.approx = Some(approx);
        self
    }
    /// Derives the stage from the named earlier stage, where the one before it in its branch
    /// is not its parent.
    pub fn derived_from(mut self, parent: &'static str) -> Self {
        self.derivation = Derivation::From(parent);
        self
    }
}

/// An eigenvalue the notes print, evaluated at a parameter set (see
/// [`System::printed_eigenvalues`]).
#[derive(Debug, Clone, Copy)]
pub struct PrintedEigenvalue {
    /// The notes' name for it (`s`).
    pub name: &'static str,
    pub seed_lines: &'static str,
    /// [re, im] [1/s].
    pub value: [f64; 2],
}

/// A value the notes' own code derives from a parameter set (a lever arm, an inertia, a speed),
/// beside the value the engine takes for the same physical quantity, which engine-side code
/// computes from the spec's physical parameters ([`System::code_values`]). The engine never
/// takes a number the notes' code computes, so an error in that code shows here (and in the
/// stages that use it) instead of moving the model with it.
#[derive(Debug, Clone, Copy)]
pub struct CodeValue {
    /// The quantity and the code's name for it (`a (data.a)`).
    pub name: &'static str,
    /// Where the code computes it.
    pub seed_lines: &'static str,
    pub unit: &'static str,
    /// The notes' code's value.
    pub code: f64,
    /// The value it is compared with: the engine's, from the spec (or what `against` says).
    pub spec: f64,
    /// What `spec` is where it is not the engine's value of the same quantity (a ratio the
    /// parameter set gives); `None`: the engine's value.
    pub against: Option<&'static str>,
}

/// The hooks a system may override, declared once: from this one list the macro makes
/// [`System`]'s methods (each taking the system's parameter set, with its default),
/// [`BoundParams`]' (the set bound) and the forwarding from one to the other, in [`Bound`] and
/// in [`Restaged`]. A new hook is one entry here.
macro_rules! hooks {
    ($( $(#[$doc:meta])* fn $name:ident(&self, $p:ident $(, $arg:ident: $ty:ty)*) $(-> $ret:ty)? $body:block )*) => {
        /// A system, written once per course problem in `xval-systems`, typed by its parameters.
        ///
        /// It says what it is in constants (id, title, layout, the parameters that must be positive)
        /// and its stages, one line each; the engine-side hooks below have defaults that fit a system
        /// whose coordinates are its MJCF joints.
        pub trait System: Send + Sync + 'static {
        type Params: DeserializeOwned + Send + Sync + 'static;
        /// The id, which is also the module name and the MJCF/TOML file stem.
        const ID: &'static str;
        const TITLE: &'static str;
        /// The state and its map onto the engine (see [`Layout`]).
        const LAYOUT: Layout;
        /// Parameters (by their TOML names) that must be positive; the harness checks them, and
        /// that every number of a parameter set is finite, before [`System::check_params`].
        const POSITIVE: &'static [&'static str] = &[];
        /// Checks a parameter set for what the common checks do not cover (a ratio, a triangle
        /// inequality): values that would make a stage singular or the model unphysical.
        fn check_params(&self, _p: &Self::Params) -> Result<(), String> {
            Ok(())
        }
        /// Writes a parameter set into the compiled model (masses, stiffnesses, lengths, gravity).
        fn configure_model(&self, p: &Self::Params, model: &mut Model) -> Result<(), HarnessError>;
        /// The stages in derivation order.
        fn stages(&self) -> Vec<Stage<Self::Params>>;
        /// Whether the system adds state-dependent engine forces through [`System::passive`]
        /// (penalty constraints, tire forces). When true, the engine's `Data` installs a passive
        /// callback that calls `passive` at every force evaluation (each RK4 stage).
        fn has_passive(&self) -> bool {
            false
        }
        /// Printed quantities compared with the engine's readings, in derivation order (after the
        /// dynamics stages in the stage chain).
        fn quantities(&self) -> Vec<QuantityStage<Self::Params>> {
            vec![]
        }
            $( $(#[$doc])* fn $name(&self, $p: &Self::Params $(, $arg: $ty)*) $(-> $ret)? $body )*
        }

        /// A system with one parameter set bound.
        pub trait BoundParams: Send + Sync {
            fn configure_model(&self, model: &mut Model) -> Result<(), HarnessError>;
            fn stages(&self) -> Vec<BoundStage<'_>>;
            fn quantities(&self) -> Vec<BoundQuantity<'_>>;
            fn has_passive(&self) -> bool;
            $( $(#[$doc])* fn $name(&self $(, $arg: $ty)*) $(-> $ret)?; )*
        }

        impl<S: System> BoundParams for Bound<'_, S> {
            fn configure_model(&self, model: &mut Model) -> Result<(), HarnessError> {
                self.sys.configure_model(&self.p, model)
            }
            fn stages(&self) -> Vec<BoundStage<'_>> {
                self.bound_stages()
            }
            fn quantities(&self) -> Vec<BoundQuantity<'_>> {
                self.sys.quantities().into_iter().map(|q| q.bind(&self.p, &self.lifted)).collect()
            }
            fn has_passive(&self) -> bool {
                self.sys.has_passive()
            }
            $( fn $name(&self $(, $arg: $ty)*) $(-> $ret)? { self.sys.$name(&self.p $(, $arg)*) } )*
        }

        impl BoundParams for Restaged<'_> {
            fn configure_model(&self, model: &mut Model) -> Result<(), HarnessError> {
                self.inner.configure_model(model)
            }
            fn stages(&self) -> Vec<BoundStage<'_>> {
                (self.restage)(self.inner.stages())
            }
            fn quantities(&self) -> Vec<BoundQuantity<'_>> {
                self.inner.quantities()
            }
            fn has_passive(&self) -> bool {
                self.inner.has_passive()
            }
            $( fn $name(&self $(, $arg: $ty)*) $(-> $ret)? { self.inner.$name($($arg),*) } )*
        }
    };
}

hooks! {
    /// A stop event checked after every step on both sides (the notes' own run termination).
    /// For a first-order system `q` is empty and `qd` is x.
    fn stop_event(&self, _p, _q: &[f64], _qd: &[f64]) -> Option<&'static str> {
        None
    }
    /// g of located event `i` at the notes' state (negative before the event).
    fn event_value(&self, _p, _i: usize, _q: &[f64], _qd: &[f64]) -> f64 {
        f64::NAN
    }
    /// The invariants' values at an engine state after `mj_forward` (flat, in declared order).
    /// Must not call MuJoCo functions that can fail.
    fn invariant_values(&self, _p, _model: &Model, _data: &mujoco::Data, _out: &mut [f64]) {}
    /// Writes the notes' state `[q, q']` into `qpos`/`qvel`. By default each coordinate goes to
    /// its joint; a system with extra joints sets them consistently with its constraints, at
    /// position and velocity level.
    fn to_engine(&self, _p, map: &EngineMap, y: &[f64], qpos: &mut [f64], qvel: &mut [f64]) {
        map.write_coords(y, qpos, qvel);
    }
    /// Reads the notes' state back from `qpos`/`qvel`.
    #[allow(clippy::wrong_self_convention)]
    fn from_engine(&self, _p, map: &EngineMap, qpos: &[f64], qvel: &[f64], y: &mut [f64]) {
        map.read_coords(qpos, qvel, y);
    }
    /// Reads the notes' accelerations q'' from MuJoCo's `qacc`.
    fn acc_from_engine(&self, _p, map: &EngineMap, _qpos: &[f64], _qvel: &[f64], qacc: &[f64], qdd: &mut [f64]) {
        map.read_coords_acc(qacc, qdd);
    }
    /// The constraint violation of an engine state, for models with constraints (reported as a
    /// signal of its own, with the `violation` tolerance).
    fn violation(&self, _p, _map: &EngineMap, _qpos: &[f64], _qvel: &[f64]) -> Option<f64> {
        None
    }
    /// The monitors on the hand side, from the notes' state and a stage's accelerations q''.
    fn monitor_hand(&self, _p, _y: &[f64], _qdd: &[f64], _out: &mut [f64]) {}
    /// The monitors on the engine side, read after `mj_forward` at a recorded state (sensors,
    /// constraint forces). Must not call MuJoCo functions that can fail.
    fn monitor_engine(&self, _p, _model: &Model, _data: &mujoco::Data, _out: &mut [f64]) {}
    /// State-dependent generalized forces the MJCF cannot express (a no-side-slip penalty, tire
    /// slip forces), computed from the callback's stage state (`hook`: `qpos`, `qvel`, time,
    /// body poses and velocities) and written into `qfrc` (nv entries, zeroed before the call),
    /// which the harness adds to `qfrc_passive`. Runs inside `mjcb_passive` at every RK4 stage,
    /// so it must not allocate, and must not call MuJoCo functions that can fail; a panic is
    /// caught and fails the step.
    fn passive(&self, _p, _map: &EngineMap, _hook: &mujoco::Hook<'_>, _qfrc: &mut [f64]) {}
    /// Eigenvalues the notes print for this parameter set, each with its seed lines in its
    /// name: judged by the printed-results check against the engine's linearisation (runs
    /// with a `linearise` section), never as part of a stage.
    fn printed_eigenvalues(&self, _p) -> Vec<PrintedEigenvalue> {
        vec![]
    }
    /// The values the notes' code derives for this parameter set, each beside the engine's value
    /// for the same quantity (see [`CodeValue`]): a system whose runs are defined through the
    /// notes' code lists them; the printed-results check reports each.
    fn code_values(&self, _p) -> Vec<CodeValue> {
        vec![]
    }
    /// The raw readings after `mj_forward` at a state of the engine's run (sensors, energies,
    /// `mj_fullM`, `mj_jac`, `qfrc_bias`). Must not call MuJoCo functions that can fail.
    fn quantity_reading(&self, _p, _model: &Model, _data: &mujoco::Data, _out: &mut [f64]) {}
}

/// A bound parameter set whose stages are rewritten on the way out (the diagnosis's tests plant
/// an edit this way: [`crate::model::system::DynSystem`] wrappers bind the inner system and
/// restage it); every other hook is the inner set's.
pub struct Restaged<'a> {
    pub inner: Box<dyn BoundParams + 'a>,
    pub restage: RestageFn<'a>,
}

/// How [`Restaged`] rewrites the stages of its inner set.
pub type RestageFn<'a> = Box<dyn for<'b> Fn(Vec<BoundStage<'b>>) -> Vec<BoundStage<'b>> + Send + Sync + 'a>;

/// A stage with its parameters bound, ready to evaluate `y' = f(t, y, u)` on `y = [q, q']`.
pub struct BoundStage<'a> {
    pub name: &'static str,
    pub kind: StageKind,
    pub seed_lines: &'static str,
    pub note: &'static str,
    pub form_name: &'static str,
    pub f: Box<dyn StageFn + 'a>,
    pub approx: Option<Approx>,
    /// Records the stage at a canonical state (t, y, u), where it has a recording twin.
    pub terms: Option<RecordFn<'a>>,
    pub derivation: Derivation,
}

/// The type-erased view of a [`System`] the harness works with.
pub trait DynSystem: Send + Sync {
    fn id(&self) -> &'static str;
    fn title(&self) -> &'static str;
    fn layout(&self) -> &'static Layout;
    fn stage_names(&self) -> Vec<&'static str>;
    /// The names of the system's quantity stages (none for most systems).
    fn quantity_names(&self) -> Vec<&'static str>;
    /// The parameters the common checks require positive.
    fn positive(&self) -> &'static [&'static str];
    /// Parses and checks one parameter set, returning a handle the other calls take.
    fn bind(&self, set: &str, table: &ParamTable) -> Result<Box<dyn BoundParams + '_>, String>;
    fn coords(&self) -> &'static [Coord] {
        self.layout().coords
    }
    fn state_order(&self) -> &'static [Slot] {
        self.layout().state_order
    }
    fn first_order_state(&self) -> &'static [Var] {
        self.layout().first_order
    }
    fn inputs(&self) -> &'static [Input] {
        self.layout().inputs
    }
    fn extra_joints(&self) -> &'static [EngineJoint] {
        self.layout().extra_joints
    }
    fn monitors(&self) -> &'static [&'static str] {
        self.layout().monitors
    }
    fn invariants(&self) -> &'static [Invariant] {
        self.layout().invariants
    }
    fn events(&self) -> &'static [EventSpec] {
        self.layout().events
    }
    fn quantity_channels(&self) -> &'static [&'static str] {
        self.layout().quantity_channels
    }
}

struct Bound<'s, S: System> {
    sys: &'s S,
    p: S::Params,
    /// The set's numbers as named leaves, for the stages' recording twins.
    lifted: Lifted,
}

impl<S: System> Bound<'_, S> {
    /// The system's stages bound to the set: each form with its parameters, and its recording
    /// twin's tape recorder.
    fn bound_stages(&self) -> Vec<BoundStage<'_>> {
        // A first-order state of n components is bound as n "coordinates" of its own forms.
        let n = S::LAYOUT.coords.len().max(S::LAYOUT.first_order.len());
        let order = S::LAYOUT.state_order;
        self.sys
            .stages()
            .into_iter()
            .map(|s| {
                let record = s.terms.map(|tf| -> RecordFn<'_> {
                    let lifted = &self.lifted;
                    Box::new(move |t: f64, y: &[f64], u: &[f64]| {
                        let tape = tf.trace(lifted, n, order, t, y, u)?;
                        Ok(Recorded::new(tf.kind(), n, order, tape, lifted.params()))
                    })
                });
                let form_name = s.form.name();
                let f = s.form.bind(&self.p, n, order);
                BoundStage {
                    name: s.name,
                    kind: s.kind,
                    seed_lines: s.seed_lines,
                    note: s.note,
                    form_name,
                    approx: s.approx,
                    f,
                    terms: record,
                    derivation: s.derivation,
                }
            })
            .collect()
    }
}

impl<S: System> DynSystem for S {
    fn id(&self) -> &'static str {
        S::ID
    }
    fn title(&self) -> &'static str {
        S::TITLE
    }
    fn layout(&self) -> &'static Layout {
        const { &S::LAYOUT }
    }
    fn stage_names(&self) -> Vec<&'static str> {
        System::stages(self).iter().map(|s| s.name).collect()
    }
    fn quantity_names(&self) -> Vec<&'static str> {
        System::quantities(self).iter().map(|q| q.name).collect()
    }
    fn positive(&self) -> &'static [&'static str] {
        S::POSITIVE
    }
    fn bind(&self, set: &str, table: &ParamTable) -> Result<Box<dyn BoundParams + '_>, String> {
        let p: S::Params = table.clone().try_into().map_err(|e| format!("parameter set `{set}`: {}", one_line(&e.to_string())))?;
        common_checks(table, S::POSITIVE).map_err(|e| format!("parameter set `{set}`: {e}"))?;
        self.check_params(&p).map_err(|e| format!("parameter set `{set}`: {e}"))?;
        let lifted = Lifted::of(table)?;
        Ok(Box::new(Bound { sys: self, p, lifted }))
    }
}

/// The checks every system declares rather than writes: every number of the set is finite
/// (a parameter is a physical value; inf or NaN is never one), and each of `positive` is > 0.
fn common_checks(table: &ParamTable, positive: &[&str]) -> Result<(), String> {
    fn numbers(prefix: String, v: &toml::Value, out: &mut Vec<(String, f64)>) {
        match v {
            toml::Value::Float(f) => out.push((prefix, *f)),
            toml::Value::Array(a) => a.iter().enumerate().for_each(|(i, x)| numbers(format!("{prefix}[{i}]"), x, out)),
            toml::Value::Table(t) => t.iter().for_each(|(k, x)| numbers(format!("{prefix}.{k}"), x, out)),
            _ => {}
        }
    }
    let mut all = vec![];
    for (k, v) in table {
        numbers(k.clone(), v, &mut all);
    }
    if let Some((name, v)) = all.iter().find(|(_, v)| !v.is_finite()) {
        return Err(format!("{name} must be finite, got {v}"));
    }
    for name in positive {
        let v = match table.get(*name) {
            Some(toml::Value::Float(f)) => *f,
            Some(toml::Value::Integer(i)) => *i as f64,
            _ => continue,
        };
        if !(v > 0.0) {
            return Err(format!("{name} must be positive, got {v}"));
        }
    }
    Ok(())
}

/// A deserializer's message on one line (toml ends it with a newline and puts "in `m`" on its own).
fn one_line(m: &str) -> String {
    m.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Checks that a system's declared layout is consistent (used by the registry test).
pub fn check_layout(sys: &dyn DynSystem) -> Result<(), String> {
    let limits = [
        ("inputs", sys.inputs().len(), MAX_INPUTS),
        ("monitors", sys.monitors().len(), MAX_MONITORS),
        ("invariant components", invariant_width(sys.invariants()), MAX_INVARIANT_WIDTH),
        ("located events", sys.events().len(), crate::model::events::MAX_EVENTS),
    ];
    for (what, n, max) in limits {
        if n > max {
            return Err(format!("{}: {n} {what}: at most {max} are supported", sys.id()));
        }
    }
    let x = sys.first_order_state();
    if !x.is_empty() {
        if !sys.coords().is_empty() || !sys.state_order().is_empty() {
            return Err(format!("{}: a first-order state excludes coordinates and a state order", sys.id()));
        }
        if x.len() > MAX_DOF {
            return Err(format!("{}: {} first-order components (1..={MAX_DOF} supported)", sys.id(), x.len()));
        }
        for (i, v) in x.iter().enumerate() {
            if x[..i].iter().any(|w| w.name == v.name) {
                return Err(format!("{}: first-order component `{}` declared twice", sys.id(), v.name));
            }
        }
        return Ok(());
    }
    let n = sys.coords().len();
    if n == 0 || n > MAX_DOF {
        return Err(format!("{}: {} coordinates (1..={MAX_DOF} supported)", sys.id(), n));
    }
    let order = sys.state_order();
    if order.len() != 2 * n {
        return Err(format!("{}: state order has {} slots for {} coordinates", sys.id(), order.len(), n));
    }
    for i in 0..n {
        for slot in [Slot::Pos(i), Slot::Vel(i)] {
            if order.iter().filter(|s| **s == slot).count() != 1 {
                return Err(format!("{}: state order must hold {slot:?} exactly once", sys.id()));
            }
        }
    }
    Ok(())
}
