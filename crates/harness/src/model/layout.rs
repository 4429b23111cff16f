//! The state layout: the one place that knows what a system's state vector is, `[q, q']` over
//! its coordinates or a first-order x of its own components: its names, its initial value from
//! a run, its sampling box, how a sample is drawn, and how it splits into (q, q') for the
//! system's own hooks (a first-order state is all "q'": q is empty, as [`crate::System`] says).

use crate::data::config::{RunConfig, Sampling};
use crate::model::system::{Coord, DynSystem, Var};
use rand::Rng;

/// A system's state vector.
#[derive(Debug, Clone, Copy)]
pub enum StateLayout {
    /// `y = [q, q']` over the coordinates.
    SecondOrder(&'static [Coord]),
    /// `y = x`, the notes' first-order state.
    FirstOrder(&'static [Var]),
}

impl StateLayout {
    pub fn of(sys: &dyn DynSystem) -> StateLayout {
        match sys.first_order_state() {
            [] => StateLayout::SecondOrder(sys.coords()),
            x => StateLayout::FirstOrder(x),
        }
    }
    pub fn is_first_order(self) -> bool {
        matches!(self, StateLayout::FirstOrder(_))
    }
    /// Number of coordinates (0 for a first-order state: `y` splits at 0).
    pub fn n(self) -> usize {
        match self {
            StateLayout::SecondOrder(c) => c.len(),
            StateLayout::FirstOrder(_) => 0,
        }
    }
    /// Length of the state vector.
    pub fn len(self) -> usize {
        match self {
            StateLayout::SecondOrder(c) => 2 * c.len(),
            StateLayout::FirstOrder(x) => x.len(),
        }
    }
    pub fn is_empty(self) -> bool {
        self.len() == 0
    }
    /// The state `y` as the system's hooks take it: `(q, q')`, or `([], x)`.
    pub fn split(self, y: &[f64]) -> (&[f64], &[f64]) {
        y[..self.len()].split_at(self.n())
    }
    /// Names of the components: `q` then `q'`, or x's.
    pub fn names(self) -> Vec<String> {
        match self {
            StateLayout::SecondOrder(c) => c.iter().map(|c| c.name.to_string()).chain(c.iter().map(|c| format!("{}'", c.name))).collect(),
            StateLayout::FirstOrder(x) => x.iter().map(|v| v.name.to_string()).collect(),
        }
    }
    /// Units of the components, as the system declares them: a coordinate's, then its rate's
    /// (`m`, then `m/s`), or x's.
    pub fn units(self) -> Vec<String> {
        match self {
            StateLayout::SecondOrder(c) => c.iter().map(|c| c.unit.to_string()).chain(c.iter().map(|c| per_second(c.unit))).collect(),
            StateLayout::FirstOrder(x) => x.iter().map(|v| v.unit.to_string()).collect(),
        }
    }
    /// Units of the components on one run: the declared ones, with the run's `state_units`
    /// where it gives them (each must name a component).
    pub fn run_units(self, run: &RunConfig) -> Result<Vec<String>, String> {
        let names = self.names();
        let mut units = self.units();
        for (name, unit) in &run.state_units {
            let i = names
                .iter()
                .position(|n| n == name)
                .ok_or_else(|| format!("state_units: `{name}` is not a state component ({})", names.join(", ")))?;
            units[i] = unit.clone();
        }
        Ok(units)
    }
    /// Names of the components' derivatives (what L1 compares).
    pub fn derivative_names(self) -> Vec<String> {
        self.names().into_iter().map(|s| format!("{s}'")).collect()
    }
    /// The initial state from a run's `q0`/`qd0` (or `x0`), every component given once.
    pub fn initial_state(self, run: &RunConfig) -> Result<Vec<f64>, String> {
        let y = match self {
            StateLayout::SecondOrder(coords) => {
                if let Some(k) = run.x0.keys().next() {
                    return Err(format!("x0 names `{k}`, but this system's state is [q, q']: give q0 and qd0"));
                }
                let n = coords.len();
                let mut y = vec![0.0; 2 * n];
                for (part, map, off) in [("q0", &run.q0, 0), ("qd0", &run.qd0, n)] {
                    for (k, c) in coords.iter().enumerate() {
                        y[off + k] = *map.get(c.name).ok_or_else(|| format!("{part} has no value for `{}`", c.name))?;
                    }
                    if let Some(extra) = map.keys().find(|k| !coords.iter().any(|c| c.name == k.as_str())) {
                        return Err(format!("{part} names `{extra}`, which is not a coordinate of this system"));
                    }
                }
                y
            }
            StateLayout::FirstOrder(vars) => {
                if let Some(k) = run.q0.keys().chain(run.qd0.keys()).next() {
                    return Err(format!("q0/qd0 name `{k}`, but this system's state is first order: give `x0`"));
                }
                let mut x = vec![0.0; vars.len()];
                for (k, v) in vars.iter().enumerate() {
                    x[k] = *run.x0.get(v.name).ok_or_else(|| format!("x0 has no value for `{}`", v.name))?;
                }
                if let Some(extra) = run.x0.keys().find(|k| !vars.iter().any(|v| v.name == k.as_str())) {
                    return Err(format!("x0 names `{extra}`, which is not a component of this system's state"));
                }
                x
            }
        };
        if y.iter().any(|v| !v.is_finite()) {
            return Err("initial state is not finite".into());
        }
        Ok(y)
    }
    /// The sampling box must give a finite range for every component.
    pub fn check_sampling(self, s: &Sampling) -> Result<(), String> {
        let range = |part: &str, name: &str, r: Option<&[f64; 2]>| -> Result<(), String> {
            let r = r.ok_or_else(|| format!("sampling.{part} has no range for `{name}`"))?;
            if !(r[0].is_finite() && r[1].is_finite() && r[0] <= r[1]) {
                return Err(format!("sampling.{part}.{name} must be [low, high] with low <= high"));
            }
            Ok(())
        };
        match self {
            StateLayout::SecondOrder(coords) => {
                for c in coords {
                    range("q", c.name, s.q.get(c.name))?;
                    range("qd", c.name, s.qd.get(c.name))?;
                }
            }
            StateLayout::FirstOrder(vars) => {
                for v in vars {
                    range("x", v.name, s.x.get(v.name))?;
                }
            }
        }
        if s.samples == 0 {
            return Err("sampling.samples must be positive".into());
        }
        Ok(())
    }
    /// Draws one state of the box into `y` (per coordinate its q then its q', or x's components
    /// in order; a range of zero width is its one value).
    /// The sampling box with each range scaled by `eps` about the operating point `x_op` (the
    /// amplitude ladder): the same seed then draws the images of the same states.
    pub fn scale_sampling(self, s: &Sampling, x_op: &[f64], eps: f64) -> Sampling {
        let mut out = s.clone();
        let scale = |r: &mut [f64; 2], op: f64| *r = [op + eps * (r[0] - op), op + eps * (r[1] - op)];
        match self {
            StateLayout::SecondOrder(coords) => {
                let n = coords.len();
                for (i, c) in coords.iter().enumerate() {
                    out.q.get_mut(c.name).into_iter().for_each(|r| scale(r, x_op[i]));
                    out.qd.get_mut(c.name).into_iter().for_each(|r| scale(r, x_op[n + i]));
                }
            }
            StateLayout::FirstOrder(vars) => {
                for (i, v) in vars.iter().enumerate() {
                    out.x.get_mut(v.name).into_iter().for_each(|r| scale(r, x_op[i]));
                }
            }
        }
        out
    }
    pub fn draw(self, rng: &mut impl Rng, s: &Sampling, y: &mut [f64]) {
        let mut pick = |r: [f64; 2]| if r[0] < r[1] { rng.random_range(r[0]..r[1]) } else { r[0] };
        match self {
            StateLayout::SecondOrder(coords) => {
                let n = coords.len();
                for (i, c) in coords.iter().enumerate() {
                    y[i] = pick(s.q[c.name]);
                    y[n + i] = pick(s.qd[c.name]);
                }
            }
            StateLayout::FirstOrder(vars) => {
                for (i, v) in vars.iter().enumerate() {
                    y[i] = pick(s.x[v.name]);
                }
            }
        }
    }
}

/// The unit of a rate of a quantity in `unit` (`m` -> `m/s`, `m/s` -> `m/s^2`, `` -> `1/s`).
pub fn per_second(unit: &str) -> String {
    match unit {
        "" => "1/s".into(),
        u if u.ends_with("/s") => format!("{u}^2"),
        u if u.contains('/') || u.contains(' ') => format!("({u})/s"),
        u => format!("{u}/s"),
    }
}
