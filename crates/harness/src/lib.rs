//! The eme121-xval harness: checks each printed stage of a course derivation against MuJoCo.
//!
//! A system (crate `xval-systems`) declares coordinates, parameters and stages; this crate
//! loads its data file and MJCF, runs the validation ladder and assembles the reports.

// `!(a <= b)` is deliberate throughout: it is true for NaN, so a non-finite error never passes.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod baseline;
pub mod config;
pub mod engine;
pub mod first_order;
pub mod events;
pub mod forms;
pub mod html;
pub mod integrate;
pub mod ladder;
pub mod linearise;
pub mod metrics;
pub mod quantities;
pub mod reference;
pub mod penalty;
pub mod report;
pub mod sweep;
pub mod system;
pub mod traj;

pub use forms::{At, ClosedForm, Energy, Form};
pub use num_dual::DualNum;
pub use system::{Coord, DynSystem, EngineJoint, Input, Invariant, JointKind, Layout, Slot, Stage, StageKind, System, Var};
pub use events::{EventAction, EventSpec};
pub use engine::{edit, EngineMap};
pub use report::{Level, Summary, Verdict};

use config::SystemConfig;
use report::{InputError, ResultRow, RunInfo};
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum HarnessError {
    /// A file that cannot be used: the message names the problem.
    #[error("{}: {message}", file.display())]
    Input { file: PathBuf, message: String },
    /// A model edit that failed (mapped to an `Input` error naming the MJCF file by the caller).
    #[error("{0}")]
    Model(String),
    #[error("MuJoCo: {0}")]
    Mujoco(#[from] mujoco::Error),
}

/// Where a system's files are: `<mjcf_dir>/<id>.xml` and `<data_dir>/<id>.toml`.
#[derive(Debug, Clone)]
pub struct Sources {
    pub mjcf_dir: PathBuf,
    pub data_dir: PathBuf,
}

impl Sources {
    pub fn mjcf(&self, id: &str) -> PathBuf {
        self.mjcf_dir.join(format!("{id}.xml"))
    }
    pub fn toml(&self, id: &str) -> PathBuf {
        self.data_dir.join(format!("{id}.toml"))
    }
}

/// Everything one system produced: rows, run facts, and the inputs that failed.
#[derive(Default)]
pub struct SystemOutcome {
    pub rows: Vec<ResultRow>,
    pub runs: Vec<RunInfo>,
    pub errors: Vec<InputError>,
    /// The printed results the system declares, beside the suite's values.
    pub references: Vec<reference::ReferenceRow>,
    pub sweeps: Vec<sweep::SweepResult>,
}

/// Validates one system; a bad input ends only the run (or system) it belongs to, and a panic
/// inside it (a bug) is reported as that system's error instead of losing every report.
pub fn validate_one(sys: &dyn DynSystem, src: &Sources) -> SystemOutcome {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| validate_inner(sys, src))) {
        Ok(o) => o,
        Err(p) => {
            let msg = p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_default();
            SystemOutcome {
                errors: vec![InputError {
                    system: sys.id().into(),
                    file: src.toml(sys.id()).display().to_string(),
                    message: format!("internal error while validating this system (a bug, please report it): {msg}"),
                }],
                ..Default::default()
            }
        }
    }
}

fn validate_inner(sys: &dyn DynSystem, src: &Sources) -> SystemOutcome {
    let mut out = SystemOutcome::default();
    let toml = src.toml(sys.id());
    let mjcf = src.mjcf(sys.id());
    let err = |file: &Path, message: String| InputError { system: sys.id().into(), file: file.display().to_string(), message };
    let cfg = match SystemConfig::load(&toml) {
        Ok(c) => c,
        Err(m) => {
            out.errors.push(err(&toml, m));
            return out;
        }
    };
    if !mjcf.is_file() {
        out.errors.push(err(&mjcf, "MJCF file not found".into()));
        return out;
    }
    for r in ladder::validate_system(sys, &cfg, &toml, &mjcf) {
        match r {
            Ok(o) => {
                out.rows.extend(o.rows);
                out.runs.push(o.info);
                out.references.extend(o.references);
            }
            Err(HarnessError::Input { file, message }) => out.errors.push(err(&file, message)),
            Err(e) => out.errors.push(err(&mjcf, e.to_string())),
        }
    }
    out.references.sort_by_key(|r| r.order);
    reference::fill_hand_peaks(&mut out.references, &out.rows);
    out.sweeps = sweep::run_all(sys, &cfg, &mjcf);
    // A broken model fails every run the same way: say it once.
    let mut seen = std::collections::BTreeSet::new();
    out.errors.retain(|e| seen.insert((e.file.clone(), e.message.clone())));
    out
}

/// Validates systems in parallel, merging in the given order so the summary never depends on
/// the thread count; `done` sees each system's outcome as it finishes.
pub fn validate(systems: &[&dyn DynSystem], src: &Sources, done: &(dyn Fn(&dyn DynSystem, &SystemOutcome) + Sync)) -> Summary {
    use rayon::prelude::*;
    let outcomes: Vec<SystemOutcome> = systems
        .par_iter()
        .map(|s| {
            let o = validate_one(*s, src);
            done(*s, &o);
            o
        })
        .collect();
    let mut summary = Summary {
        schema_version: report::SCHEMA_VERSION,
        mujoco_version: mujoco::version(),
        wall_seconds: 0.0,
        systems: vec![],
        results: vec![],
        runs: vec![],
        errors: vec![],
        references: vec![],
        sweeps: vec![],
    };
    for (s, o) in systems.iter().zip(outcomes) {
        let stages: Vec<&str> = s.stage_names().into_iter().chain(s.quantity_names()).collect();
        summary.systems.push(report::chain(s.id(), s.title(), &stages, &o.rows));
        summary.results.extend(o.rows);
        summary.runs.extend(o.runs);
        summary.errors.extend(o.errors);
        summary.references.extend(o.references);
        summary.sweeps.extend(o.sweeps);
    }
    summary
}
