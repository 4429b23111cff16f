//! Error statistics, tolerance checks and order fitting.

use serde::Serialize;

/// Error statistics of one compared component (a state component, an energy, a violation).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ComponentError {
    pub component: String,
    /// Largest |hand - engine|.
    pub max_abs: f64,
    pub rms: f64,
    /// The scale the relative figures use (the engine signal's size).
    pub scale: f64,
    /// max_abs / scale.
    pub max_rel: f64,
    /// The allowed |hand - engine|: abs floor + rel * scale.
    pub tolerance: f64,
    pub pass: bool,
    /// Time of the first exceedance, for trajectories.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_exceedance: Option<f64>,
}

/// Accumulates errors of one component; `add` allocates nothing.
#[derive(Debug, Clone, Default)]
pub struct ErrorAcc {
    max_abs: f64,
    sum_sq: f64,
    n: usize,
    errors: Vec<(f64, f64)>,
}

impl ErrorAcc {
    /// Keeps (time, error) pairs for the first-exceedance search when `keep` is set.
    pub fn with_capacity(keep: usize) -> Self {
        ErrorAcc { errors: Vec::with_capacity(keep), ..Default::default() }
    }
    pub fn add(&mut self, t: f64, err: f64) {
        let e = err.abs();
        // NaN compares false: a non-finite error must still count as the largest.
        if !(e <= self.max_abs) {
            self.max_abs = if e.is_nan() { f64::INFINITY } else { e };
        }
        self.sum_sq += e * e;
        self.n += 1;
        if self.errors.capacity() > self.errors.len() {
            self.errors.push((t, e));
        }
    }
    pub fn finish(&self, component: &str, scale: f64, abs_floor: f64, rel: f64) -> ComponentError {
        let tolerance = abs_floor + rel * scale;
        let first_exceedance = self.errors.iter().find(|(_, e)| !(*e <= tolerance)).map(|(t, _)| *t);
        ComponentError {
            component: component.to_string(),
            max_abs: self.max_abs,
            rms: if self.n > 0 { (self.sum_sq / self.n as f64).sqrt() } else { 0.0 },
            scale,
            max_rel: if scale > 0.0 { self.max_abs / scale } else { f64::INFINITY },
            tolerance,
            pass: self.max_abs <= tolerance,
            first_exceedance: if self.errors.capacity() > 0 { first_exceedance } else { None },
        }
    }
}

/// The component that fails first by relative excess (largest max_abs / tolerance), if any fails.
pub fn worst_failing(c: &[ComponentError]) -> Option<&ComponentError> {
    c.iter().filter(|c| !c.pass).max_by(|a, b| excess(a).total_cmp(&excess(b)))
}

fn excess(c: &ComponentError) -> f64 {
    if c.tolerance > 0.0 {
        c.max_abs / c.tolerance
    } else {
        f64::INFINITY
    }
}

/// Least-squares slope of ln(error) against ln(h): the observed order of convergence.
/// Needs at least two points with positive, finite errors.
pub fn fit_order(hs: &[f64], errs: &[f64]) -> Option<f64> {
    let pts: Vec<(f64, f64)> =
        hs.iter().zip(errs).filter(|(h, e)| **h > 0.0 && **e > 0.0 && e.is_finite()).map(|(h, e)| (h.ln(), e.ln())).collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx <= 0.0 {
        return None;
    }
    Some(sxy / sxx)
}

/// The size of a signal for relative errors: its range over the run, or its largest magnitude
/// when it is constant, never below `floor`.
pub fn signal_scale(values: impl Iterator<Item = f64>, floor: f64) -> f64 {
    let (mut lo, mut hi, mut mag) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for v in values {
        lo = lo.min(v);
        hi = hi.max(v);
        mag = mag.max(v.abs());
    }
    let range = hi - lo;
    let s = if range > 1e-12 * mag { range } else { mag };
    if s.is_finite() {
        s.max(floor)
    } else {
        floor
    }
}

/// Times where a sampled signal changes sign, by linear interpolation.
pub fn sign_changes(t: &[f64], v: &[f64]) -> Vec<f64> {
    let mut out = vec![];
    for k in 1..v.len().min(t.len()) {
        let (a, b) = (v[k - 1], v[k]);
        if a != 0.0 && b != 0.0 && (a > 0.0) != (b > 0.0) {
            out.push(t[k - 1] + (t[k] - t[k - 1]) * a / (a - b));
        }
    }
    out
}

/// Relative energy drift of a recorded engine trajectory: max |E - E0| over the energy scale.
pub fn energy_drift(e: &[[f64; 2]]) -> f64 {
    if e.is_empty() {
        return 0.0;
    }
    let e0 = e[0][0] + e[0][1];
    let drift = e.iter().map(|x| (x[0] + x[1] - e0).abs()).fold(0.0, f64::max);
    drift / energy_scale(e)
}

/// Largest kinetic energy plus the range of the potential: the energy that moves in the run.
pub fn energy_scale(e: &[[f64; 2]]) -> f64 {
    let kmax = e.iter().map(|x| x[1]).fold(0.0, f64::max);
    let (lo, hi) = e.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| (l.min(x[0]), h.max(x[0])));
    (kmax + (hi - lo)).max(f64::MIN_POSITIVE)
}

/// Largest error over tolerance among components (the baseline's figure of a level): infinite
/// for a zero tolerance, capped at `f64::MAX` so JSON can hold it.
pub fn usage(c: &[ComponentError]) -> Option<f64> {
    c.iter().map(|c| if c.tolerance > 0.0 { c.max_abs / c.tolerance } else { f64::INFINITY }).reduce(f64::max).map(|u| {
        if u.is_finite() {
            u
        } else {
            f64::MAX
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_changes_are_interpolated() {
        let t = [0.0, 1.0, 2.0, 3.0];
        assert_eq!(sign_changes(&t, &[1.0, -1.0, -2.0, 2.0]), vec![0.5, 2.5]);
        assert!(sign_changes(&t, &[1.0, 2.0, 3.0, 0.5]).is_empty());
    }

    #[test]
    fn order_of_a_power_law_is_recovered() {
        let hs = [0.04, 0.02, 0.01, 0.005];
        let e: Vec<f64> = hs.iter().map(|h: &f64| 3.0 * h.powi(4)).collect();
        assert!((fit_order(&hs, &e).unwrap() - 4.0).abs() < 1e-12);
        let plateau = [1e-3, 1e-3, 1e-3, 1e-3];
        assert!(fit_order(&hs, &plateau).unwrap().abs() < 1e-12);
        assert_eq!(fit_order(&hs[..1], &e[..1]), None);
        assert_eq!(fit_order(&hs, &[0.0; 4]), None);
    }

    #[test]
    fn tolerance_check_and_first_exceedance() {
        let mut a = ErrorAcc::with_capacity(4);
        for (t, e) in [(0.0, 1e-9), (1.0, -2e-6), (2.0, 5e-6), (3.0, 0.0)] {
            a.add(t, e);
        }
        let c = a.finish("x", 2.0, 1e-7, 1e-6);
        assert_eq!(c.max_abs, 5e-6);
        assert!((c.tolerance - 2.1e-6).abs() < 1e-18);
        assert!(!c.pass);
        assert_eq!(c.first_exceedance, Some(2.0));
        assert!((c.max_rel - 2.5e-6).abs() < 1e-18);
        let ok = a.finish("x", 10.0, 0.0, 1e-6);
        assert!(ok.pass && ok.first_exceedance.is_none());
    }

    #[test]
    fn nan_error_never_passes() {
        let mut a = ErrorAcc::default();
        a.add(0.0, f64::NAN);
        assert!(!a.finish("x", 1.0, 1.0, 1.0).pass);
    }

    #[test]
    fn worst_failing_picks_largest_excess() {
        let mk = |n: &str, m: f64, tol: f64| ComponentError {
            component: n.into(),
            max_abs: m,
            rms: m,
            scale: 1.0,
            max_rel: m,
            tolerance: tol,
            pass: m <= tol,
            first_exceedance: None,
        };
        let cs = [mk("a", 2.0, 1.0), mk("b", 30.0, 10.0), mk("c", 0.1, 1.0)];
        assert_eq!(worst_failing(&cs).unwrap().component, "b");
        assert!(worst_failing(&cs[2..]).is_none());
    }

    #[test]
    fn scale_is_range_or_magnitude() {
        assert_eq!(signal_scale([1.0, 3.0, 2.0].into_iter(), 0.0), 2.0);
        assert_eq!(signal_scale([5.0, 5.0].into_iter(), 0.0), 5.0);
        assert_eq!(signal_scale([0.0, 0.0].into_iter(), 1e-3), 1e-3);
    }
}
