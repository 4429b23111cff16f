//! Layer 6: what a finished run means, decided once between the pipeline and the reports. The
//! pipeline's [`Summary`] is made final here, before any renderer runs: the verdicts counted,
//! and, under `--baseline`, every result annotated with what the baseline expects and what
//! changed ([`baseline`]). Renderers read the final summary and never change it.

pub mod baseline;

use crate::data::results::{Counts, Summary};
use baseline::Baseline;

/// The gate's comparison: the baseline and its file name as given.
pub struct Gate<'a> {
    pub baseline: &'a Baseline,
    pub file: &'a str,
}

/// Makes `s` final: its counts, and against `gate` its annotations. Returns every change the
/// gate found (empty without a gate), in the order `changed:` lines print them.
pub fn finish(s: &mut Summary, gate: Option<Gate>) -> Vec<String> {
    s.counts = Counts::of(s);
    match gate {
        Some(g) => g.baseline.annotate(s, g.file),
        None => vec![],
    }
}
