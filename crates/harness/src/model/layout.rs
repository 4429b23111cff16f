//! The state layout: the one place that knows what a system's state vector is, `[q, q']` over
//! its coordinates or a first-order x of its own components: its names, its initial value from
//! a run, its sampling box, how a sample is drawn, and how it splits into (q, q') for the
//! system's own hooks (a first-order state is all "q'": q is empty, as [`crate::System`] says);
//! and the declarations it is read from ([`Layout`], [`Coord`], [`Var`], [`Slot`], ...), which a
//! system states as constants.

use crate::data::config::{RunConfig, Sampling};
use crate::model::events::EventSpec;
use rand::Rng;

/// Largest number of generalized coordinates a system may have; fixed-size scratch space keeps
/// every evaluation allocation-free.
pub const MAX_DOF: usize = crate::math::MAX_N;

/// Largest first-order state (positions and velocities).
pub const MAX_X: usize = 2 * MAX_DOF;

/// Most inputs, monitors and invariant components a system may declare: fixed scratch space, so
/// no evaluation allocates; [`check_layout`] refuses a system that declares more.
pub const MAX_INPUTS: usize = 8;
pub const MAX_MONITORS: usize = 8;
pub const MAX_INVARIANT_WIDTH: usize = 16;

/// Total number of invariant components a system declares.
pub fn invariant_width(inv: &[Invariant]) -> usize {
    inv.iter().map(|i| i.dim).sum()
}

/// The MuJoCo joint type a coordinate maps onto.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    Slide,
    Hinge,
    Ball,
    Free,
}

impl JointKind {
    /// Degrees of freedom (entries of `qvel`).
    pub fn dofs(self) -> usize {
        match self {
            JointKind::Slide | JointKind::Hinge => 1,
            JointKind::Ball => 3,
            JointKind::Free => 6,
        }
    }
}

/// An MJCF joint that is not one of the notes' coordinates: a degree of freedom a constraint
/// removes (rolling), or one the notes describe with other variables (a ball joint's
/// quaternion for Euler angles). The system's `to_engine`/`from_engine` fill and read it.
#[derive(Debug, Clone, Copy)]
pub struct EngineJoint {
    pub joint: &'static str,
    pub kind: JointKind,
}

/// One generalized coordinate of the notes and the one-DOF MJCF joint that realises it.
#[derive(Debug, Clone, Copy)]
pub struct Coord {
    /// The notes' name (`x`, `th`, `r`).
    pub name: &'static str,
    /// The joint's name in the MJCF file.
    pub joint: &'static str,
    pub kind: JointKind,
    /// Unit of the coordinate (`m`, `rad`).
    pub unit: &'static str,
    /// The joint's axis in its body's frame, as the spec's sign convention puts it (a hinge
    /// turns positively about it, a slide moves along it). The map refuses a model whose joint
    /// has another axis: a flipped axis would flip the coordinate's sign and every stage would
    /// "disagree", blaming the notes for the model.
    pub axis: [f64; 3],
}

/// One component of a first-order state (a body rate): the notes' name and its unit.
#[derive(Debug, Clone, Copy)]
pub struct Var {
    pub name: &'static str,
    pub unit: &'static str,
}

/// A quantity conserved by the system's dynamics (world-frame angular momentum of a
/// torque-free body), computed from MuJoCo's state after `mj_forward`; L4 reports its drift.
#[derive(Debug, Clone, Copy)]
pub struct Invariant {
    pub name: &'static str,
    /// Number of components (3 for a vector); the drift is measured on the vector's norm.
    pub dim: usize,
    /// Whether it is determined by the notes' state alone, so that it is meaningful on a hand
    /// trajectory mapped into the engine (`false`: the engine run only, e.g. a world-frame
    /// vector that needs an orientation the notes' state does not hold).
    pub on_hand: bool,
}

/// One input of the notes (an applied force, a torque) and the MJCF actuator that applies it.
#[derive(Debug, Clone, Copy)]
pub struct Input {
    pub name: &'static str,
    pub actuator: &'static str,
}

/// Which slot of the canonical state `[q, q']` a component of the notes' state vector is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    Pos(usize),
    Vel(usize),
}

impl Slot {
    /// The slot's index in the canonical state `y = [q, q']` of `n` coordinates.
    pub fn index(n: usize, s: Slot) -> usize {
        match s {
            Slot::Pos(i) => i,
            Slot::Vel(i) => n + i,
        }
    }
}

/// What a system's state is and how it meets the engine: static data, declared once.
///
/// A system's state is either `[q, q']` over its coordinates ([`Layout::coords`]) or a
/// first-order state x of its own components ([`Layout::first_order`]).
#[derive(Debug, Clone, Copy)]
pub struct Layout {
    /// The notes' generalized coordinates, in the harness's order.
    pub coords: &'static [Coord],
    /// The notes' first-order state vector, as slots of `[q, q']`.
    pub state_order: &'static [Slot],
    /// The notes' state when it is first order (body rates, no positions): its components in
    /// order. A system that declares one has no `coords` and no `state_order`; its MJCF joints
    /// are all `extra_joints`, its `to_engine`/`from_engine` write and read x itself (`y` is x),
    /// and its `acc_from_engine` gives x' from `qacc` (the slice it fills has x's length).
    /// Its runs give `x0`, its sampling box `x`; its stages are first-order forms
    /// (`Form::FirstOrderCoupled`, `Form::FirstOrder`), second-order ones (`Form::SecondOrder`)
    /// or closed forms.
    pub first_order: &'static [Var],
    pub inputs: &'static [Input],
    /// MJCF joints beyond the coordinates' own (see [`EngineJoint`]).
    pub extra_joints: &'static [EngineJoint],
    /// Names of quantities watched along both sides' runs whose sign matters (a unilateral
    /// contact's normal force): the times each changes sign are reported; they decide no verdict.
    pub monitors: &'static [&'static str],
    /// Conserved quantities L4 checks on conservative runs (see [`Invariant`]).
    pub invariants: &'static [Invariant],
    /// Located events (see [`crate::sim::events`]): each happens where its `event_value` crosses
    /// zero from below, found to within the step on both sides.
    pub events: &'static [EventSpec],
    /// Names of the raw engine readings a system's quantity comparisons use (see
    /// [`crate::model::quantity`]): recorded at every output point of the run's own engine
    /// trajectory.
    pub quantity_channels: &'static [&'static str],
}

impl Layout {
    const EMPTY: Layout = Layout {
        coords: &[],
        state_order: &[],
        first_order: &[],
        inputs: &[],
        extra_joints: &[],
        monitors: &[],
        invariants: &[],
        events: &[],
        quantity_channels: &[],
    };
    /// State `[q, q']` over `coords`; the notes' state vector is `state_order`.
    pub const fn coords(coords: &'static [Coord], state_order: &'static [Slot]) -> Layout {
        Layout { coords, state_order, ..Layout::EMPTY }
    }
    /// A first-order state x of the components `vars`.
    pub const fn first_order(vars: &'static [Var]) -> Layout {
        Layout { first_order: vars, ..Layout::EMPTY }
    }
    pub const fn inputs(self, inputs: &'static [Input]) -> Layout {
        Layout { inputs, ..self }
    }
    pub const fn extra_joints(self, extra_joints: &'static [EngineJoint]) -> Layout {
        Layout { extra_joints, ..self }
    }
    pub const fn monitors(self, monitors: &'static [&'static str]) -> Layout {
        Layout { monitors, ..self }
    }
    pub const fn invariants(self, invariants: &'static [Invariant]) -> Layout {
        Layout { invariants, ..self }
    }
    pub const fn events(self, events: &'static [EventSpec]) -> Layout {
        Layout { events, ..self }
    }
    pub const fn quantity_channels(self, quantity_channels: &'static [&'static str]) -> Layout {
        Layout { quantity_channels, ..self }
    }
}

/// A system's state vector.
#[derive(Debug, Clone, Copy)]
pub enum StateLayout {
    /// `y = [q, q']` over the coordinates.
    SecondOrder(&'static [Coord]),
    /// `y = x`, the notes' first-order state.
    FirstOrder(&'static [Var]),
}

impl StateLayout {
    pub fn of(layout: &Layout) -> StateLayout {
        match layout.first_order {
            [] => StateLayout::SecondOrder(layout.coords),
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
    /// The sampling box must give a finite range for every component, and name no other (a
    /// misspelt component would otherwise leave its range unused without a word, as `q0`
    /// refuses it).
    pub fn check_sampling(self, s: &Sampling) -> Result<(), String> {
        let names: Vec<&str> = match self {
            StateLayout::SecondOrder(coords) => coords.iter().map(|c| c.name).collect(),
            StateLayout::FirstOrder(vars) => vars.iter().map(|v| v.name).collect(),
        };
        let parts: [(&str, &std::collections::BTreeMap<String, [f64; 2]>); 3] = [("q", &s.q), ("qd", &s.qd), ("x", &s.x)];
        for (part, map) in parts {
            let own = matches!((self, part), (StateLayout::SecondOrder(_), "q" | "qd") | (StateLayout::FirstOrder(_), "x"));
            if let Some(k) = map.keys().find(|k| !own || !names.contains(&k.as_str())) {
                let what = if own { "is not a component of this system's state" } else { "is not part of this system's sampling box" };
                return Err(format!("sampling.{part} names `{}`, which {what} ({})", k.escape_debug(), names.join(", ")));
            }
        }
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
