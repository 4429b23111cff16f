//! The forms a printed stage comes in, and how the harness turns each into `y' = f(t, y, u)`.
//!
//! Every form is reduced to the canonical first-order state `y = [q, q']`:
//! - `Energy`: T, V and Q; Lagrange's equations are formed here by automatic differentiation
//!   (hyper-dual numbers give exact second derivatives), never by hand.
//! - `Coupled`: residuals linear in q''; the harness extracts the matrix and solves.
//! - `Explicit`: q'' directly.
//! - `State`: x' = F(t, x) in the notes' own state order, permuted to and from `y`.
//!
//! A system whose state is first order (body rates x, no positions; `System::first_order_state`)
//! has `y = x` and its own forms:
//! - `FirstOrderCoupled`: residuals r(t, x, x') = 0 linear in x' (a printed coupled first-order
//!   system).
//! - `FirstOrder`: x' = F(t, x) directly.
//! - `SecondOrder`: x'' = f(t, x, x'), the printed equations differentiated once more; the stage
//!   integrates `[x, x']` from x'(0) given by its own printed rule (`rates0`), and is compared on x.
//! - `Closed`: a printed closed-form solution x(t) from x(0); the harness differentiates it in t
//!   (dual numbers) for L1.

use crate::math::{Mat, Singular, Vector};
use crate::model::layout::Slot;
use crate::model::sym::{lift, trace, Lifted, Lit, Num, Sym, Tape};
use serde::Deserialize;

/// The point a stage is evaluated at: time, coordinates, velocities and inputs.
#[derive(Debug, Clone, Copy)]
///
/// Generic over the number type for forms written over [`crate::model::sym::Num`] (`At<N>`).
pub struct At<'a, N = f64> {
    pub t: N,
    pub q: &'a [N],
    pub qd: &'a [N],
    pub u: &'a [N],
}

/// `q'' = f(t, q, q', u)`.
pub type ExplicitFn<P> = fn(p: &P, at: &At, qdd: &mut [f64]);
/// `r(t, q, q', q'', u) = 0`, linear in q'' (one residual per coordinate).
pub type CoupledFn<P> = fn(p: &P, at: &At, qdd: &[f64], r: &mut [f64]);
/// `x' = F(t, x, u)` in the notes' state order.
pub type StateFn<P> = fn(p: &P, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]);

/// `r(t, x, x', u) = 0`, linear in x' (first-order state; one residual per component).
pub type FirstOrderCoupledFn<P> = fn(p: &P, t: f64, x: &[f64], dx: &[f64], u: &[f64], r: &mut [f64]);

/// A printed closed-form solution x(t) of a first-order state, from its initial value x(0).
///
/// Written over [`Num`] so the harness can differentiate it in t (x'(t) for L1, dual numbers
/// whose parameters are plain `f64`) and record it ([`Sym`]: the diagnosis sees its terms).
/// Write parameters on the right of a product (`x0[0] * p.a`): num-dual offers `D * f64`.
pub trait ClosedForm: Send + Sync + 'static {
    /// The system's parameter set over a number type (`type Params<C> = Params<C>;`).
    type Params<C>;
    fn solution<N: Num>(&self, p: &Self::Params<N::Const>, t: N, x0: &[N], x: &mut [N])
    where
        f64: Lit<N::Const>;
}

/// A stage written as the notes' energies: T(t, q, q'), V(t, q) and generalized forces Q.
///
/// Written over [`Num`] so the harness can differentiate T and V (hyper-dual numbers, whose
/// parameters are plain `f64`: [`Num::Const`]) and record all three ([`Sym`], whose parameters
/// are named leaves: the diagnosis sees the terms of T, V and Q). Write constants and
/// parameters on the right of a product (`qd * qd * (0.5 * p.m)`): num-dual offers `D * f64`.
pub trait Energy: Send + Sync + 'static {
    /// The system's parameter set over a number type (`type Params<C> = Params<C>;`).
    type Params<C>;
    fn kinetic<N: Num>(&self, p: &Self::Params<N::Const>, t: N, q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>;
    fn potential<N: Num>(&self, p: &Self::Params<N::Const>, t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>;
    /// Non-conservative generalized forces; zero by default.
    fn generalized_force<N: Num>(&self, _p: &Self::Params<N>, _at: &At<N>, q_force: &mut [N])
    where
        f64: Lit<N>,
    {
        q_force.fill(N::from(0.0));
    }
}

/// Why a stage could not be evaluated at a state.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvalError {
    #[error("the {what} matrix is singular at this state")]
    Singular { what: &'static str },
    #[error("non-finite value in component {component}")]
    NonFinite { component: usize },
    #[error("a closed-form stage has no right-hand side to integrate")]
    ClosedForm,
}

impl From<Singular> for EvalError {
    fn from(s: Singular) -> EvalError {
        EvalError::Singular { what: s.what }
    }
}

/// [`crate::math::solve`] with the stages' error.
pub(crate) fn solve(a: Mat, b: Vector, n: usize, what: &'static str, out: &mut [f64]) -> Result<(), EvalError> {
    crate::math::solve(a, b, n, what, out).map_err(EvalError::from)
}

/// A bound stage: the right-hand side on the canonical state.
pub trait StageFn: Send + Sync {
    fn eval(&self, t: f64, y: &[f64], u: &[f64], dy: &mut [f64]) -> Result<(), EvalError>;
    /// (T, V) at a state, for energy-form stages (compared with MuJoCo's own energy).
    fn energy(&self, _t: f64, _y: &[f64]) -> Option<(f64, f64)> {
        None
    }
    /// A second-order stage of a first-order state integrates `[x, x']`: its initial state from
    /// the system's x(0) by the stage's own rule. `None`: the stage integrates the state as is.
    fn augmented_initial(&self, _t0: f64, _x0: &[f64], _u: &[f64]) -> Option<Vec<f64>> {
        None
    }
    /// A closed-form stage: x(t) and x'(t) from x(0). `None`: the stage is integrated.
    fn closed_form(&self, _t: f64, _x0: &[f64], _x: &mut [f64], _dx: &mut [f64]) -> Option<Result<(), EvalError>> {
        None
    }
}

/// What a stage's outputs are, and so how the harness turns them into y'.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TermsKind {
    /// res(t, q, q', q'', u) = 0, linear in q''.
    Coupled,
    /// q'' = f(t, q, q', u).
    Explicit,
    /// x' = F(t, x, u) in the notes' state order.
    State,
    /// x' = F(t, x, u) of a first-order state.
    FirstOrder,
    /// res(t, x, x', u) = 0, linear in x'.
    FirstOrderCoupled,
    /// The energies: outputs T, V, then Q per coordinate; Lagrange's equations are formed from
    /// the (edited) tape by hyper-dual sweeps ([`lagrange_accel`]).
    Energy,
    /// A closed form: outputs x(t) from leaves t and x(0); x'(t) by a dual sweep.
    Closed,
    /// A printed quantity's values from the engine's readings at a point (leaves `Ch`).
    Quantity,
}

impl TermsKind {
    /// Residual forms: an equation's overall sign is free (negating one summand is the same
    /// edit as negating the rest of its equation).
    pub fn residual(self) -> bool {
        matches!(self, TermsKind::Coupled | TermsKind::FirstOrderCoupled)
    }
}

/// The recording twin of a stage's form (object-safe; made by the [`Terms`] constructors).
pub trait TermsFn<P>: Send + Sync {
    fn kind(&self) -> TermsKind;
    /// Records the form at canonical state `y` (`[q, q']`, or x), with q'' (or x') = 0.
    fn trace(&self, l: &Lifted, n: usize, order: &[Slot], t: f64, y: &[f64], u: &[f64]) -> Result<Tape, String>;
}

/// Traces `f` on a fresh tape with the parameter set lifted to named leaves (`PV` is the
/// system's `Params<Sym>`); a set that does not lift is an error, not a tape.
pub fn trace_lifted<PV: for<'de> Deserialize<'de>>(l: &Lifted, f: impl FnOnce(PV) -> Vec<Sym>) -> Result<Tape, String> {
    let mut err = None;
    let tape = trace(|| match lift::<PV>(l) {
        Ok(p) => f(p),
        Err(e) => {
            err = Some(e);
            vec![]
        }
    });
    err.map_or(Ok(tape), Err)
}
