//! Recorded trajectories on a common output grid, shared by both sides.

use serde::Serialize;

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
    pub steps: u64,
    /// Smallest and largest value of each component over every step (not only grid points,
    /// which can alias a fast oscillation), where the side tracks it.
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    pub stop: Option<(f64, &'static str)>,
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
                crate::metrics::signal_scale([lo, hi].into_iter(), 0.0)
            })
            .collect()
    }
    pub fn last_time(&self) -> f64 {
        self.t.last().copied().unwrap_or(0.0)
    }
}
