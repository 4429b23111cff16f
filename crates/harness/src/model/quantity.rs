//! Quantity comparisons: printed quantities (an inertia matrix, a kinetic energy, an angular
//! momentum, a torque) evaluated at the engine's own states and compared with the engine's own
//! reading of the same quantity.
//!
//! Some derivations print no equation of motion but quantities of a motion. A system declares
//! them as [`QuantityStage`]s, each a printed form (or the project's own, `StageKind::Project`)
//! with one or more [`Comparison`]s against an engine reading, each comparison with its own
//! tolerance from the data file's `[quantities.<key>]` table (`rel`, `abs`, each with its `why`,
//! and optionally the `runs` it applies to).
//!
//! For every run the harness steps the run's engine once more (the same model, timestep and
//! inputs as the ladder's engine trajectory, so the same states bit for bit) and records the
//! system's raw readings ([`crate::System::quantity_reading`], named by
//! [`crate::System::quantity_channels`]) after `mj_forward` at every output point. Each stage then
//! evaluates, at every point, its printed form from those readings (the engine's instantaneous
//! state) and the engine's value, through a [`Window`] that also gives time derivatives of a
//! channel along the run (finite differences). Per comparison component the largest
//! |printed - engine| is judged against `abs + rel * scale`, the scale being the engine value's
//! largest magnitude over the run. The verdict is one row per (system, quantity stage, run),
//! level `Q`, with the failing comparison component; the series (printed as `hand`, the engine
//! reading as `engine`) goes into the CSV and plots like an L2 series.

use crate::data::results::StageKind;
use crate::model::forms::{trace_lifted, TermsKind};
use crate::model::sym::{Lifted, Num, Sym, Tape};
use crate::model::terms::Recorded;
use serde::Deserialize;

/// Most raw channels a system may record per point.
pub const MAX_CHANNELS: usize = 64;

/// Most compared values (components over a stage's comparisons) per stage.
pub const MAX_VALUES: usize = 32;

/// One engine reading a printed quantity is compared with: its name (`sensor`, `fd`), the key
/// of its tolerance in the data file, and its components.
#[derive(Debug, Clone, Copy)]
pub struct Comparison {
    pub name: &'static str,
    /// Unit of every component (`kg m^2`, `J`).
    pub unit: &'static str,
    pub tolerance: &'static str,
    pub components: &'static [&'static str],
}

/// `eval(p, w, printed, engine)`: at point `w.k`, the printed form's value and the engine's, one
/// pair per component of each comparison in order (flattened).
pub type QuantityFn<P> = fn(p: &P, w: &Window, printed: &mut [f64], engine: &mut [f64]);

/// A printed quantity (or the project's own, `StageKind::Project`) and its comparisons.
pub struct QuantityStage<P> {
    pub name: &'static str,
    /// `Quantity` for a printed form, `Project` for the suite's own.
    pub kind: StageKind,
    pub seed_lines: &'static str,
    pub note: &'static str,
    pub comparisons: &'static [Comparison],
    pub eval: QuantityFn<P>,
    /// The printed side's recording twin, where the formula is written over `Num` (reading the
    /// engine's channels with [`Window::get`]): the diagnosis sees its terms.
    pub record: Option<Box<dyn QuantityTerms<P>>>,
    /// The quantity stage it is derived from ([`crate::model::derivation::Derivation`]).
    pub derivation: crate::model::derivation::Derivation,
}

/// The recording twin of a quantity formula (made by [`QuantityStage::terms`]).
pub trait QuantityTerms<P>: Send + Sync {
    /// Records the printed side at point `w` (`nv` values; the engine side is not recorded).
    fn trace(&self, l: &Lifted, w: &Window, nv: usize) -> Result<Tape, String>;
}

struct QTwin<PV>(fn(&PV, &Window, &mut [Sym], &mut [f64]));

impl<P, PV: for<'de> Deserialize<'de> + 'static> QuantityTerms<P> for QTwin<PV> {
    fn trace(&self, l: &Lifted, w: &Window, nv: usize) -> Result<Tape, String> {
        trace_lifted(l, |p: PV| {
            let mut a = vec![Sym::from(0.0); nv];
            let mut b = vec![0.0; nv];
            (self.0)(&p, w, &mut a, &mut b);
            a
        })
    }
}

impl<P: Send + Sync + 'static> QuantityStage<P> {
    /// The stage's printed formula recorded too: `f` is the same generic function as `eval`,
    /// instantiated at [`Sym`].
    pub fn terms<PV: for<'de> Deserialize<'de> + 'static>(mut self, f: fn(&PV, &Window, &mut [Sym], &mut [f64])) -> Self {
        self.record = Some(Box::new(QTwin(f)));
        self
    }
    pub fn bind<'a>(self, p: &'a P, lifted: &'a Lifted) -> BoundQuantity<'a> {
        let f = self.eval;
        let nv = self.values();
        let record = self.record.map(|r| -> BoundRecord<'a> {
            Box::new(move |w: &Window| {
                let tape = r.trace(lifted, w, nv)?;
                // A quantity's "coordinates" are the raw channels its formula may read.
                Ok(Recorded::new(TermsKind::Quantity, w.n, &[], tape, lifted.params()))
            })
        });
        BoundQuantity {
            name: self.name,
            kind: self.kind,
            seed_lines: self.seed_lines,
            note: self.note,
            comparisons: self.comparisons,
            eval: Box::new(move |w: &Window, a: &mut [f64], b: &mut [f64]| f(p, w, a, b)),
            record,
            derivation: self.derivation,
        }
    }
    /// Number of compared values (components over the comparisons).
    pub fn values(&self) -> usize {
        self.comparisons.iter().map(|c| c.components.len()).sum()
    }
}

type BoundEval<'a> = Box<dyn Fn(&Window, &mut [f64], &mut [f64]) + Send + Sync + 'a>;
/// Records a bound quantity's printed side at a point.
pub type BoundRecord<'a> = Box<dyn Fn(&Window) -> Result<Recorded, String> + Send + Sync + 'a>;

/// A quantity stage with its parameters bound.
pub struct BoundQuantity<'a> {
    pub name: &'static str,
    pub kind: StageKind,
    pub seed_lines: &'static str,
    pub note: &'static str,
    pub comparisons: &'static [Comparison],
    pub eval: BoundEval<'a>,
    pub record: Option<BoundRecord<'a>>,
    pub derivation: crate::model::derivation::Derivation,
}

/// The raw readings of a run around one point: `rows` holds `n` channels per point at the
/// times `t` (equally spaced), `k` is the current point.
#[derive(Debug, Clone, Copy)]
pub struct Window<'a> {
    pub t: &'a [f64],
    pub rows: &'a [f64],
    pub n: usize,
    pub k: usize,
}

impl<'a> Window<'a> {
    pub fn time(&self) -> f64 {
        self.t[self.k]
    }
    /// The readings at the current point.
    pub fn cur(&self) -> &'a [f64] {
        self.at(self.k)
    }
    pub fn at(&self, k: usize) -> &'a [f64] {
        &self.rows[k * self.n..(k + 1) * self.n]
    }
    pub fn len(&self) -> usize {
        self.t.len()
    }
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
    /// Channel `ch` at the current point as a form's number: the reading, or a named leaf
    /// when the formula is recorded ([`Num::channel`]).
    pub fn get<N: Num>(&self, ch: usize) -> N {
        N::channel(ch, self.cur()[ch])
    }
    /// Output spacing.
    pub fn dt(&self) -> f64 {
        if self.t.len() < 2 {
            f64::NAN
        } else {
            self.t[1] - self.t[0]
        }
    }
    /// d/dt of channel `ch` at the current point by second-order finite differences: central
    /// inside the run, one-sided (-3 f0 + 4 f1 - f2)/(2 dt) at its ends. Its error is
    /// f'''·dt²/6 inside and f'''·dt²/3 at the ends. NaN for fewer than three points.
    pub fn derivative(&self, ch: usize) -> f64 {
        let m = self.len();
        if m < 3 {
            return f64::NAN;
        }
        let dt = self.dt();
        let f = |k: usize| self.at(k)[ch];
        let k = self.k;
        if k == 0 {
            (-3.0 * f(0) + 4.0 * f(1) - f(2)) / (2.0 * dt)
        } else if k == m - 1 {
            (3.0 * f(k) - 4.0 * f(k - 1) + f(k - 2)) / (2.0 * dt)
        } else {
            (f(k + 1) - f(k - 1)) / (2.0 * dt)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivative_is_second_order_inside_and_at_the_ends() {
        let t: Vec<f64> = (0..6).map(|k| k as f64 * 0.5).collect();
        // f = t^2 on channel 1 (channel 0 is noise): exact for second-order differences.
        let rows: Vec<f64> = t.iter().flat_map(|t| [7.0, t * t]).collect();
        for k in 0..t.len() {
            let w = Window { t: &t, rows: &rows, n: 2, k };
            assert!((w.derivative(1) - 2.0 * t[k]).abs() < 1e-12, "k = {k}: {}", w.derivative(1));
            assert_eq!(w.cur()[0], 7.0);
        }
        let short = Window { t: &t[..2], rows: &rows[..4], n: 2, k: 0 };
        assert!(short.derivative(1).is_nan());
    }
}
