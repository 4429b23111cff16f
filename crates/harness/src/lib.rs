//! The eme121-xval harness: checks each printed stage of a course derivation against MuJoCo.
//!
//! A system (crate `xval-systems`) declares its state, parameters and stages; this crate loads
//! its data file and MJCF, runs the checks and renders the reports. It is built in layers whose
//! imports point one way, each module importing only from its own layer or those below
//! (`tests/integration/layers.rs` fails on an import that points up, and on any cycle):
//!
//! 1. [`data`]: plain data: the data file's configuration, trajectories, metrics, and the
//!    verdict and finding types every check fills and every renderer reads;
//! 2. [`math`]: the dense solves and Lagrange's equations by automatic differentiation;
//! 3. [`model`]: what a system is: the [`System`] trait, stages and their forms, the state
//!    layout, the map onto the engine;
//! 4. [`sim`]: the engine side, the hand-side integrators, events, and every rung of a run;
//! 5. [`checks`]: one unit per check behind [`checks::Check`], registered in [`checks::CHECKS`];
//! 6. [`pipeline`]: prepare, simulate, judge, collect;
//! 7. [`analysis`]: the summary made final before anything renders: counts, the baseline gate;
//! 8. [`report`]: one renderer per output behind [`report::Renderer`], every sentence written
//!    in [`report::text`]; no check renders and no renderer changes the summary.

// `!(a <= b)` is deliberate throughout: it is true for NaN, so a non-finite error never passes.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod analysis;
pub mod checks;
pub mod data;
pub mod math;
pub mod model;
pub mod pipeline;
pub mod report;
pub mod sim;

pub use data::results::SystemOutcome;
pub use data::results::{Level, StageKind, Summary, Verdict};
pub use data::HarnessError;
pub use model::bind::Form;
pub use model::edit;
pub use model::engine_map::EngineMap;
pub use model::events::{EventAction, EventSpec};
pub use model::forms::{At, ClosedForm, Energy};
pub use model::quantity::{Comparison, QuantityStage, Window};
pub use model::sym::{Lit, Num, Sym};
pub use model::system::{
    Approx, ApproxKind, CodeValue, Coord, DynSystem, EngineJoint, Input, Invariant, JointKind, Layout, PrintedEigenvalue, Slot, Stage,
    System, Var,
};
pub use model::terms::Terms;
pub use num_dual::DualNum;
pub use pipeline::{validate, validate_one, validate_one_with, Sources};
