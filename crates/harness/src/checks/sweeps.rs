//! Threshold sweeps: where the notes state a stability threshold (a critical speed, a stability
//! claim for a parameter range), the simulation sweeps one parameter across it
//! ([`crate::sim::sweeps`]: per point, the sign of the largest real eigenvalue of a hand stage's
//! linearisation and of the engine's, and each side's threshold by bisection); this check judges
//! the signs against each other and each threshold against the notes' printed value.
//!
//! A sweep is data (`[sweeps.<name>]` in the system's TOML, [`crate::data::config::SweepConfig`]).
//! Sweeps are reported (summary.json `sweeps`, summary.md "Threshold sweeps"); they decide no
//! verdict of a stage.

use crate::checks::check::{Check, Options};
use crate::data::config::SystemConfig;
use crate::data::results::{SweepResult, SystemOutcome};
use crate::model::system::DynSystem;
use crate::sim::sweeps::SystemSim;

/// The system's threshold sweeps (module doc).
pub struct Sweeps;

impl Check for Sweeps {
    fn name(&self) -> &'static str {
        "sweep"
    }
    fn system(&self, _sys: &dyn DynSystem, cfg: &SystemConfig, sim: &SystemSim, _opts: &Options, out: &mut SystemOutcome) {
        out.sweeps = sim.sweeps.iter().map(|s| judge(cfg, s.clone())).collect();
    }
}

/// A measured sweep judged: each threshold against the printed value (within its tolerance),
/// and the sweep passes where both sides agree on every point's sign and no threshold misses the
/// printed one. A sweep that could not be measured does not pass.
pub fn judge(cfg: &SystemConfig, mut s: SweepResult) -> SweepResult {
    let printed = cfg.sweeps.get(&s.name).and_then(|c| c.printed.as_ref());
    for t in &mut s.thresholds {
        t.matches_printed = printed.map(|p| (t.value - p.value).abs() <= p.tolerance.value);
    }
    let signs = s.points.iter().all(|p| p.hand_unstable == p.engine_unstable);
    s.pass = s.error.is_none() && signs && s.thresholds.iter().all(|t| t.matches_printed != Some(false));
    s
}
