//! Layer 1: plain data, shared by every layer above. Nothing here runs a model or a check.

pub mod config;
pub mod facts;
pub mod input;
pub mod metrics;
pub mod results;
pub mod traj;

use std::path::PathBuf;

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
