//! Recorded trajectories on a common output grid, shared by both sides.

use serde::Serialize;

use crate::data::metrics::{ComponentError, ErrorAcc};

/// Equally spaced output times `k * dt`, `k = 0..=n`; every ladder timestep divides `dt`.
#[derive(Debug, Clone, Copy)]
pub struct Grid {
    pub dt: f64,
    pub n: usize,
}

impl Grid {
    /// The grid for a horizon and a ladder: about `target` points, spaced by a whole number of
    /// the coarsest timestep (so every rung lands on every point), or an error if the horizon
    /// is not a whole number of that spacing.
    pub fn new(horizon: f64, ladder: &[f64], target: usize) -> Result<Grid, String> {
        let coarse = ladder.iter().cloned().fold(0.0, f64::max);
        let per = ((horizon / coarse) / target as f64).ceil().max(1.0);
        Grid::with_dt(horizon, ladder, per * coarse)
    }
    /// The grid with a given spacing, which every timestep must divide.
    pub fn with_dt(horizon: f64, hs: &[f64], dt: f64) -> Result<Grid, String> {
        for h in hs {
            let r = dt / h;
            if !(r >= 1.0) || (r - r.round()).abs() > 1e-9 * r {
                return Err(format!("timestep {h} does not divide the output interval {dt}"));
            }
        }
        let n = (horizon / dt).round();
        if n < 1.0 || (n * dt - horizon).abs() > 1e-9 * horizon {
            return Err(format!("horizon {horizon} s is not a whole number of output intervals of {dt} s"));
        }
        Ok(Grid { dt, n: n as usize })
    }
    /// Number of points, both ends included.
    pub fn len(&self) -> usize {
        self.n + 1
    }
    pub fn is_empty(&self) -> bool {
        false
    }
    pub fn time(&self, k: usize) -> f64 {
        k as f64 * self.dt
    }
    pub fn t_end(&self) -> f64 {
        self.n as f64 * self.dt
    }
    pub fn steps_per_point(&self, h: f64) -> usize {
        (self.dt / h).round() as usize
    }
    /// The coarsest-needed grid for a ladder: the smallest whole multiple of this grid's spacing
    /// that every ladder timestep divides and that divides the horizon.
    pub fn coarsen(&self, ladder: &[f64]) -> Result<Grid, String> {
        let coarse = ladder.iter().cloned().fold(self.dt, f64::max);
        let whole = |a: f64, b: f64| {
            let r = a / b;
            r >= 1.0 - 1e-9 && (r - r.round()).abs() <= 1e-9 * r
        };
        let base = (coarse / self.dt).ceil() as usize;
        for m in base..=self.n.max(base) {
            let dt = m as f64 * self.dt;
            if self.n.is_multiple_of(m) && ladder.iter().all(|h| whole(dt, *h)) {
                return Ok(Grid { dt, n: self.n / m });
            }
        }
        Err(format!(
            "no output interval that is a multiple of {} s divides the horizon and is a whole number of every ladder timestep {ladder:?}",
            self.dt
        ))
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    Hand,
    Engine,
}

/// A run that could not go on: which side, when, and why.
#[derive(Debug, Clone, Serialize)]
pub struct Failure {
    pub side: Side,
    pub time: f64,
    pub message: String,
}

/// States `[q, q']` at grid points (flat, `nx` per point), and how the run ended.
#[derive(Debug, Clone, Default)]
pub struct Trajectory {
    pub nx: usize,
    pub t: Vec<f64>,
    pub y: Vec<f64>,
    /// MuJoCo's [potential, kinetic] energy at each point, where recorded.
    pub energy: Vec<[f64; 2]>,
    /// Constraint violation at each point, where the model has constraints.
    pub violation: Vec<f64>,
    /// The system's monitors at each point (flat, one row per point), where it has any.
    pub monitors: Vec<f64>,
    /// The system's invariants at each point (flat, one row per point), where it declares any.
    pub invariants: Vec<f64>,
    /// The system's raw quantity readings at each point (flat, one row per point), where it
    /// declares quantity channels (see [`crate::model::quantity`]).
    pub readings: Vec<f64>,
    pub steps: u64,
    /// Smallest and largest value of each component over every step (not only grid points,
    /// which can alias a fast oscillation), where the side tracks it.
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    pub stop: Option<(f64, &'static str)>,
    /// A located switch event the run went through (its inputs changed there), if any.
    pub switched: Option<(f64, &'static str)>,
    pub failure: Option<Failure>,
}

impl Trajectory {
    pub fn with_capacity(nx: usize, points: usize) -> Self {
        Trajectory { nx, t: Vec::with_capacity(points), y: Vec::with_capacity(points * nx), ..Default::default() }
    }
    pub fn push(&mut self, t: f64, y: &[f64]) {
        self.t.push(t);
        self.y.extend_from_slice(y);
    }
    pub fn len(&self) -> usize {
        self.t.len()
    }
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
    pub fn state(&self, k: usize) -> &[f64] {
        &self.y[k * self.nx..(k + 1) * self.nx]
    }
    /// Every `every`-th point (for a grid that is a multiple of this one's).
    pub fn subsample(&self, every: usize) -> Trajectory {
        let mut t = Trajectory::with_capacity(self.nx, self.len() / every.max(1) + 1);
        for k in (0..self.len()).step_by(every.max(1)) {
            t.push(self.t[k], self.state(k));
        }
        t.steps = self.steps;
        t.stop = self.stop;
        t.switched = self.switched;
        t.failure = self.failure.clone();
        t.lo = self.lo.clone();
        t.hi = self.hi.clone();
        t
    }
    /// The same trajectory restricted to its first `n` components (a second-order stage of a
    /// first-order state integrates `[x, x']` and is compared on `x`).
    pub fn head(&self, n: usize) -> Trajectory {
        if n >= self.nx {
            return self.clone();
        }
        let mut t = Trajectory::with_capacity(n, self.len());
        for k in 0..self.len() {
            t.push(self.t[k], &self.state(k)[..n]);
        }
        t.steps = self.steps;
        t.stop = self.stop;
        t.failure = self.failure.clone();
        t.lo = self.lo.get(..n).map(|v| v.to_vec()).unwrap_or_default();
        t.hi = self.hi.get(..n).map(|v| v.to_vec()).unwrap_or_default();
        t
    }
    /// Widens the tracked range by one state.
    pub fn track(&mut self, y: &[f64]) {
        if self.lo.is_empty() {
            self.lo = y.to_vec();
            self.hi = y.to_vec();
        }
        for (i, v) in y.iter().enumerate() {
            self.lo[i] = self.lo[i].min(*v);
            self.hi[i] = self.hi[i].max(*v);
        }
    }
    /// Each component's range over the run, or its magnitude where it hardly moves.
    pub fn scales(&self) -> Vec<f64> {
        (0..self.nx)
            .map(|i| {
                let (lo, hi) = if self.lo.is_empty() {
                    (0..self.len()).map(|k| self.state(k)[i]).fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)))
                } else {
                    (self.lo[i], self.hi[i])
                };
                crate::data::metrics::signal_scale([lo, hi].into_iter(), 0.0)
            })
            .collect()
    }
    pub fn last_time(&self) -> f64 {
        self.t.last().copied().unwrap_or(0.0)
    }
}

/// Component errors of `a - b` over their common points, each relative to `scales[i]`: the one
/// trajectory comparison (L2 against the engine, L3 and the penalty ladder against a stage's
/// truth). `keep` keeps every error for the first exceedance and the RMS.
pub fn compare(names: &[String], a: &Trajectory, b: &Trajectory, scales: &[f64], abs: f64, rel: f64, keep: bool) -> Vec<ComponentError> {
    let m = a.len().min(b.len());
    names
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let mut acc = ErrorAcc::with_capacity(if keep { m } else { 0 });
            for k in 0..m {
                acc.add(b.t[k], a.state(k)[i] - b.state(k)[i]);
            }
            acc.finish(name, scales[i], abs, rel)
        })
        .collect()
}

/// One rung of a ladder (a timestep, a penalty value) against a truth: the worst component's
/// largest error relative to its scale, or infinity where either run is incomplete. Two runs
/// that end at the same stop event may end on neighbouring output points (the event falls on
/// either side of one): they are compared on the points they share.
pub fn rung_distance(names: &[String], rung: &Trajectory, truth: &Trajectory, scales: &[f64]) -> (f64, Option<String>) {
    let comps = compare(names, rung, truth, scales, 0.0, 0.0, false);
    let worst = comps.iter().max_by(|a, b| a.max_rel.total_cmp(&b.max_rel));
    let same_stop = rung.stop.is_some() && rung.stop.map(|s| s.1) == truth.stop.map(|s| s.1) && rung.len().abs_diff(truth.len()) <= 1;
    let complete = rung.failure.is_none() && truth.failure.is_none() && (rung.len() == truth.len() || same_stop);
    (if complete { worst.map(|w| w.max_rel).unwrap_or(0.0) } else { f64::INFINITY }, worst.map(|w| w.component.clone()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids_for_l2_and_the_ladder() {
        let g = Grid::new(3.0, &[1e-3], 1000).unwrap();
        assert_eq!((g.dt, g.n), (3e-3, 1000));
        let c = g.coarsen(&[0.02, 0.01, 0.005]).unwrap();
        assert!((c.dt - 0.06).abs() < 1e-12 && c.n == 50, "{c:?}");
        assert!(Grid::new(1.0, &[0.3], 10).is_err(), "0.3 s does not divide 1 s");
        assert!(g.coarsen(&[0.007]).is_err());
        let t = Trajectory { nx: 1, t: vec![0.0, 1.0, 2.0, 3.0, 4.0], y: vec![0.0, 1.0, 2.0, 3.0, 4.0], ..Default::default() };
        assert_eq!(t.subsample(2).y, vec![0.0, 2.0, 4.0]);
    }

    #[test]
    fn head_keeps_the_leading_components() {
        let t = Trajectory { nx: 2, t: vec![0.0, 1.0], y: vec![1.0, 10.0, 2.0, 20.0], ..Default::default() };
        let h = t.head(1);
        assert_eq!((h.nx, h.y.clone()), (1, vec![1.0, 2.0]));
        assert_eq!(t.head(2).y, t.y);
    }
}
