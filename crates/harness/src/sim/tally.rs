//! Where a run's thread time goes, by part of the simulation: measured where the work is done
//! (on whichever thread does it, a ladder's rung stepped on demand included) and summed into
//! `runs[].seconds` for `make bench`. Atomic adds of a few per rung, never per step.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// A part of a run's simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// The run's own model at its timestep.
    Main,
    /// L3's other timestep rungs.
    L3,
    Penalty,
    Amplitude,
    /// The engine at the L1 samples (the run's and the amplitude rungs').
    L1Samples,
    /// L5's engine side (the transition matrix at the operating point).
    L5,
    /// The engine along each stage's reference (L4).
    Along,
    /// The stages' own RK4 at the run's timestep (the amplitude rungs' included).
    Hand,
    /// The stages' DOP853 references.
    Truth,
}

impl Part {
    pub const ALL: [Part; 9] =
        [Part::Main, Part::L3, Part::Penalty, Part::Amplitude, Part::L1Samples, Part::L5, Part::Along, Part::Hand, Part::Truth];
    pub fn name(self) -> &'static str {
        match self {
            Part::Main => "main",
            Part::L3 => "l3",
            Part::Penalty => "penalty",
            Part::Amplitude => "amplitude",
            Part::L1Samples => "l1_samples",
            Part::L5 => "l5",
            Part::Along => "along",
            Part::Hand => "hand",
            Part::Truth => "truth",
        }
    }
}

/// Thread nanoseconds per [`Part`].
#[derive(Debug, Default)]
pub struct Tally([AtomicU64; 9]);

impl Tally {
    /// Runs `f`, adding its time to `part`.
    pub fn timed<T>(&self, part: Part, f: impl FnOnce() -> T) -> T {
        let t = Instant::now();
        let out = f();
        self.add(part, t.elapsed().as_secs_f64());
        out
    }
    pub fn add(&self, part: Part, secs: f64) {
        let i = Part::ALL.iter().position(|p| *p == part).expect("every part is listed");
        self.0[i].fetch_add((secs * 1e9) as u64, Ordering::Relaxed);
    }
    /// Seconds per part, in [`Part::ALL`]'s order.
    pub fn seconds(&self) -> Vec<(&'static str, f64)> {
        Part::ALL.iter().zip(&self.0).map(|(p, n)| (p.name(), n.load(Ordering::Relaxed) as f64 * 1e-9)).collect()
    }
}
