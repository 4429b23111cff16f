//! Layer 4: the checks. Each is one unit behind [`Check`], and all are registered in [`CHECKS`]:
//! the verdict of a (system, stage, run) is the first finding that fails, in that list's order.
//! A check measures and records plain data ([`crate::data::results`]); it never renders.
//!
//! A check may work at three scopes, each with a default that does nothing:
//! - per stage of a run ([`Check::stage`]): L1 to L5 and the penalty ladder, on what the run
//!   simulated once for every stage ([`RunCx`]);
//! - per run ([`Check::run`]): rows and results that are not a stage's (printed quantities,
//!   the notes' printed results);
//! - per system ([`Check::system`]): threshold sweeps, and what needs every run's rows.
//!
//! The baseline records and gates every check's figures ([`Check::figures`]).

pub mod amplitude;
pub mod attribution;
pub mod check;
pub mod diagnosis;
pub mod l1_residual;
pub mod l2_trajectory;
pub mod l3_convergence;
pub mod l4_invariants;
pub mod l5_linearisation;
pub mod ladder;
pub mod penalty;
pub mod printed;
pub mod quantities;
pub mod sweeps;

pub use check::{Check, EngineRan, Figure, Finding, Options, RunCx, StageCx};

/// Every check, in the order that decides the verdict. The engine's own run comes first: a
/// stage whose engine failed is not comparable, whatever else it shows.
pub static CHECKS: &[&dyn Check] = &[
    &EngineRan,
    &l1_residual::L1Residual,
    &l2_trajectory::L2Trajectory,
    &amplitude::AmplitudeLadder,
    &l3_convergence::L3Convergence,
    &l4_invariants::L4Invariants,
    &penalty::PenaltyLadder,
    &l5_linearisation::L5Linearisation,
    &quantities::Quantities,
    &diagnosis::Diagnose,
    &printed::PrintedResults,
    &sweeps::Sweeps,
];
