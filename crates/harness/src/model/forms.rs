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

use crate::data::results::StageKind;
use crate::model::sym::{Lit, Num, Sym};
use crate::model::system::{Slot, MAX_DOF, MAX_X};
use crate::model::terms::TermsFn;
use nalgebra::{SMatrix, SVector};
use num_dual::{Dual64, HyperDual64};
use serde::Deserialize;
use std::sync::Arc;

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

/// Object-safe face of a [`ClosedForm`]: x(t) and its exact time derivative.
pub trait ClosedFormDyn<P>: Send + Sync {
    fn eval(&self, p: &P, t: f64, x0: &[f64], x: &mut [f64], dx: &mut [f64]);
    /// The form's recording twin: x(t) recorded over [`Sym`].
    fn twin(&self) -> Box<dyn TermsFn<P>>;
}

struct Closed<C>(Arc<C>);

impl<P: 'static, C: ClosedForm<Params<f64> = P>> ClosedFormDyn<P> for Closed<C>
where
    C::Params<Sym>: for<'de> Deserialize<'de>,
{
    fn eval(&self, p: &P, t: f64, x0: &[f64], x: &mut [f64], dx: &mut [f64]) {
        let n = x.len();
        let mut xd = [Dual64::from(0.0); MAX_DOF];
        let mut x0d = [Dual64::from(0.0); MAX_DOF];
        for (a, b) in x0d.iter_mut().zip(x0) {
            *a = Dual64::from(*b);
        }
        self.0.solution(p, Dual64::new(t, 1.0), &x0d[..n], &mut xd[..n]);
        for i in 0..n {
            x[i] = xd[i].re;
            dx[i] = xd[i].eps;
        }
    }
    fn twin(&self) -> Box<dyn TermsFn<P>> {
        crate::model::terms::Terms::closed::<P, C>(self.0.clone())
    }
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

/// Object-safe face of an [`Energy`] implementation.
pub trait LagrangeForm<P>: Send + Sync {
    fn accel(&self, p: &P, at: &At, qdd: &mut [f64]) -> Result<(), EvalError>;
    fn energies(&self, p: &P, t: f64, q: &[f64], qd: &[f64]) -> (f64, f64);
    /// The form's recording twin: T, V and Q recorded over [`Sym`].
    fn twin(&self) -> Box<dyn TermsFn<P>>;
}

/// The form of a stage.
pub enum Form<P> {
    Energy(Box<dyn LagrangeForm<P>>),
    Coupled(CoupledFn<P>),
    Explicit(ExplicitFn<P>),
    State(StateFn<P>),
    /// First-order state: residuals linear in x'.
    FirstOrderCoupled(FirstOrderCoupledFn<P>),
    /// First-order state: x' directly.
    FirstOrder(StateFn<P>),
    /// First-order state: x'' = f(t, x, x', u) (written with `At { q: x, qd: x' }`), integrated
    /// from x'(0) = `rates0(x(0))`, the stage's own printed rule for the initial rates.
    SecondOrder {
        f: ExplicitFn<P>,
        rates0: StateFn<P>,
    },
    /// First-order state: a closed-form solution.
    Closed(Box<dyn ClosedFormDyn<P>>),
}

impl<P> Form<P> {
    /// The kind of a printed stage in this form: a first-order x' = F is the notes' state form,
    /// and x'' = f of a first-order state their explicit one.
    pub fn kind(&self) -> StageKind {
        match self {
            Form::Energy(_) => StageKind::Energy,
            Form::Coupled(_) | Form::FirstOrderCoupled(_) => StageKind::Coupled,
            Form::Explicit(_) | Form::SecondOrder { .. } => StageKind::Explicit,
            Form::State(_) | Form::FirstOrder(_) => StageKind::State,
            Form::Closed(_) => StageKind::ClosedForm,
        }
    }
    /// The recording twin a form brings itself (an energy form's T, V and Q, a closed form's
    /// x(t)); other forms are
    /// given theirs with [`crate::model::system::Stage::terms`].
    pub fn twin(&self) -> Option<Box<dyn TermsFn<P>>> {
        match self {
            Form::Energy(l) => Some(l.twin()),
            Form::Closed(c) => Some(c.twin()),
            _ => None,
        }
    }
}

impl<P: Send + Sync + 'static> Form<P> {
    /// An energy-form stage from its T, V and Q (recorded too: [`Form::twin`]).
    pub fn energy<E>(e: E) -> Self
    where
        E: Energy<Params<f64> = P>,
        E::Params<Sym>: for<'de> Deserialize<'de>,
    {
        Form::Energy(Box::new(Lagrange(Arc::new(e))))
    }
    /// A closed-form stage from its solution (recorded too: [`Form::twin`]).
    pub fn closed<C>(c: C) -> Self
    where
        C: ClosedForm<Params<f64> = P>,
        C::Params<Sym>: for<'de> Deserialize<'de>,
    {
        Form::Closed(Box::new(Closed(Arc::new(c))))
    }
    /// The form's name in `summary.json` (`rates`/`rate` are the first-order forms' names
    /// there, kept for the schema).
    pub fn name(&self) -> &'static str {
        match self {
            Form::Energy(_) => "energy",
            Form::Coupled(_) => "coupled",
            Form::Explicit(_) => "explicit",
            Form::State(_) => "state",
            Form::FirstOrderCoupled(_) => "rates",
            Form::FirstOrder(_) => "rate",
            Form::SecondOrder { .. } => "second_order",
            Form::Closed(_) => "closed_form",
        }
    }
    /// Binds the stage to a parameter set.
    pub fn bind<'a>(self, p: &'a P, n: usize, order: &'static [Slot]) -> Box<dyn StageFn + 'a> {
        Box::new(Bound { p, n, order, form: self })
    }
}

struct Bound<'a, P> {
    p: &'a P,
    n: usize,
    order: &'static [Slot],
    form: Form<P>,
}

fn slot_index(n: usize, s: Slot) -> usize {
    match s {
        Slot::Pos(i) => i,
        Slot::Vel(i) => n + i,
    }
}

impl<P: Send + Sync> StageFn for Bound<'_, P> {
    fn eval(&self, t: f64, y: &[f64], u: &[f64], dy: &mut [f64]) -> Result<(), EvalError> {
        let n = self.n;
        match &self.form {
            Form::FirstOrderCoupled(f) => {
                solve_rates(*f, self.p, t, &y[..n], u, &mut dy[..n])?;
                return finite(&dy[..n]);
            }
            Form::FirstOrder(f) => {
                f(self.p, t, &y[..n], u, &mut dy[..n]);
                return finite(&dy[..n]);
            }
            Form::Closed(_) => return Err(EvalError::ClosedForm),
            _ => {}
        }
        let (q, qd) = y[..2 * n].split_at(n);
        let at = At { t, q, qd, u };
        match &self.form {
            Form::FirstOrderCoupled(_) | Form::FirstOrder(_) | Form::Closed(_) => unreachable!("handled above"),
            Form::SecondOrder { f, .. } => {
                dy[..n].copy_from_slice(qd);
                f(self.p, &at, &mut dy[n..2 * n]);
            }
            Form::State(f) => {
                let mut x = [0.0; MAX_X];
                let mut dx = [0.0; MAX_X];
                for (k, s) in self.order.iter().enumerate() {
                    x[k] = y[slot_index(n, *s)];
                }
                f(self.p, t, &x[..2 * n], u, &mut dx[..2 * n]);
                for (k, s) in self.order.iter().enumerate() {
                    dy[slot_index(n, *s)] = dx[k];
                }
            }
            Form::Explicit(f) => {
                dy[..n].copy_from_slice(qd);
                f(self.p, &at, &mut dy[n..2 * n]);
            }
            Form::Coupled(f) => {
                dy[..n].copy_from_slice(qd);
                solve_coupled(*f, self.p, &at, &mut dy[n..2 * n])?;
            }
            Form::Energy(e) => {
                dy[..n].copy_from_slice(qd);
                e.accel(self.p, &at, &mut dy[n..2 * n])?;
            }
        }
        finite(&dy[..2 * n])
    }
    fn energy(&self, t: f64, y: &[f64]) -> Option<(f64, f64)> {
        match &self.form {
            Form::Energy(e) => Some(e.energies(self.p, t, &y[..self.n], &y[self.n..2 * self.n])),
            _ => None,
        }
    }
    fn augmented_initial(&self, t0: f64, x0: &[f64], u: &[f64]) -> Option<Vec<f64>> {
        match &self.form {
            Form::SecondOrder { rates0, .. } => {
                let n = self.n;
                let mut y = vec![0.0; 2 * n];
                y[..n].copy_from_slice(&x0[..n]);
                rates0(self.p, t0, &x0[..n], u, &mut y[n..]);
                Some(y)
            }
            _ => None,
        }
    }
    fn closed_form(&self, t: f64, x0: &[f64], x: &mut [f64], dx: &mut [f64]) -> Option<Result<(), EvalError>> {
        match &self.form {
            Form::Closed(c) => {
                let n = self.n;
                c.eval(self.p, t, &x0[..n], &mut x[..n], &mut dx[..n]);
                Some(finite(&x[..n]).and_then(|_| finite(&dx[..n])))
            }
            _ => None,
        }
    }
}

fn finite(v: &[f64]) -> Result<(), EvalError> {
    // x * 0 is 0 for a finite x and NaN otherwise: one branch per call, not per component.
    if !v.iter().fold(0.0, |a, x| a + x * 0.0).is_nan() {
        return Ok(());
    }
    match v.iter().position(|v| !v.is_finite()) {
        Some(component) => Err(EvalError::NonFinite { component }),
        None => Ok(()),
    }
}

/// First-order residuals linear in x': `r(x') = A x' + r(0)`, solved as [`solve_coupled`] does.
fn solve_rates<P>(f: FirstOrderCoupledFn<P>, p: &P, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<(), EvalError> {
    let n = x.len();
    let mut r0 = [0.0; MAX_DOF];
    let mut rj = [0.0; MAX_DOF];
    let mut e = [0.0; MAX_DOF];
    f(p, t, x, &e[..n], u, &mut r0[..n]);
    let mut a = Mat::zeros();
    let mut b = Vector::zeros();
    for j in 0..n {
        e[j] = 1.0;
        f(p, t, x, &e[..n], u, &mut rj[..n]);
        e[j] = 0.0;
        for i in 0..n {
            a[(i, j)] = rj[i] - r0[i];
        }
    }
    for i in 0..n {
        b[i] = -r0[i];
    }
    solve(a, b, n, "first-order residual", dx)
}

type Mat = SMatrix<f64, MAX_DOF, MAX_DOF>;
type Vector = SVector<f64, MAX_DOF>;

/// Solves `A x = b` for the leading `n` unknowns by Gaussian elimination with partial (row)
/// pivoting, in place: nothing allocates. Written out because nalgebra's generic LU on these
/// 1x1 .. 8x8 systems, with the copies into fixed-size matrices, took 12 % of a lab 5 run
/// (perf); this is the same algorithm. A pivot at or below 1e-14 of the largest entry of A means
/// the equations do not determine the unknowns.
///
/// Dispatched to a copy of the matrix of the system's own size ([`solve_sized`]), whose loops the
/// compiler unrolls without bounds checks: on the padded 8x8 matrix the elimination was 2.4 % of
/// a suite run (perf). The operations and their order are those of [`solve_generic`] (kept as
/// the test's reference), so the results are bit-identical.
/// [`solve`] for the recorded stages ([`crate::model::terms`]).
pub(crate) fn solve_pub(a: Mat, b: Vector, n: usize, what: &'static str, out: &mut [f64]) -> Result<(), EvalError> {
    solve(a, b, n, what, out)
}

fn solve(a: Mat, b: Vector, n: usize, what: &'static str, out: &mut [f64]) -> Result<(), EvalError> {
    const _: () = assert!(MAX_DOF == 8, "the dispatch below lists every size up to MAX_DOF");
    match n {
        1 => solve_sized::<1>(&a, &b, what, out),
        2 => solve_sized::<2>(&a, &b, what, out),
        3 => solve_sized::<3>(&a, &b, what, out),
        4 => solve_sized::<4>(&a, &b, what, out),
        5 => solve_sized::<5>(&a, &b, what, out),
        6 => solve_sized::<6>(&a, &b, what, out),
        7 => solve_sized::<7>(&a, &b, what, out),
        _ => solve_sized::<8>(&a, &b, what, out),
    }
}

#[allow(clippy::needless_range_loop)] // rows and columns of one matrix are indexed together
fn solve_sized<const N: usize>(a0: &Mat, b0: &Vector, what: &'static str, out: &mut [f64]) -> Result<(), EvalError> {
    let mut a = [[0.0; N]; N];
    let mut b = [0.0; N];
    let mut scale = 0.0f64;
    for j in 0..N {
        for i in 0..N {
            a[i][j] = a0[(i, j)];
            scale = scale.max(a[i][j].abs());
        }
    }
    for i in 0..N {
        b[i] = b0[i];
    }
    let tiny = 1e-14 * scale.max(f64::MIN_POSITIVE);
    for k in 0..N {
        let mut p = k;
        for i in k + 1..N {
            if a[i][k].abs() > a[p][k].abs() {
                p = i;
            }
        }
        // `!(>)` also catches a NaN pivot.
        if !(a[p][k].abs() > tiny) {
            return Err(EvalError::Singular { what });
        }
        if p != k {
            a.swap(k, p); // columns before k are not read again
            b.swap(k, p);
        }
        let inv = 1.0 / a[k][k];
        for i in k + 1..N {
            let f = a[i][k] * inv;
            if f != 0.0 {
                for j in k + 1..N {
                    a[i][j] -= f * a[k][j];
                }
                b[i] -= f * b[k];
            }
        }
    }
    let out = &mut out[..N];
    for k in (0..N).rev() {
        let mut x = b[k];
        for j in k + 1..N {
            x -= a[k][j] * out[j];
        }
        out[k] = x / a[k][k];
    }
    Ok(())
}

/// The unspecialised elimination on the padded matrix: [`solve`]'s reference in the tests.
#[cfg(test)]
#[allow(clippy::needless_range_loop)]
fn solve_generic(mut a: Mat, mut b: Vector, n: usize, what: &'static str, out: &mut [f64]) -> Result<(), EvalError> {
    let mut scale = 0.0f64;
    for j in 0..n {
        for i in 0..n {
            scale = scale.max(a[(i, j)].abs());
        }
    }
    let tiny = 1e-14 * scale.max(f64::MIN_POSITIVE);
    for k in 0..n {
        let mut p = k;
        for i in k + 1..n {
            if a[(i, k)].abs() > a[(p, k)].abs() {
                p = i;
            }
        }
        // `!(>)` also catches a NaN pivot.
        if !(a[(p, k)].abs() > tiny) {
            return Err(EvalError::Singular { what });
        }
        if p != k {
            for j in k..n {
                a.swap((k, j), (p, j));
            }
            b.swap_rows(k, p);
        }
        let inv = 1.0 / a[(k, k)];
        for i in k + 1..n {
            let f = a[(i, k)] * inv;
            if f != 0.0 {
                for j in k + 1..n {
                    a[(i, j)] -= f * a[(k, j)];
                }
                b[i] -= f * b[k];
            }
        }
    }
    for k in (0..n).rev() {
        let mut x = b[k];
        for j in k + 1..n {
            x -= a[(k, j)] * out[j];
        }
        out[k] = x / a[(k, k)];
    }
    Ok(())
}

/// Residuals linear in q'': `r(q'') = A q'' + r(0)`, so column j of A is `r(e_j) - r(0)`.
fn solve_coupled<P>(f: CoupledFn<P>, p: &P, at: &At, qdd: &mut [f64]) -> Result<(), EvalError> {
    let n = at.q.len();
    let mut r0 = [0.0; MAX_DOF];
    let mut rj = [0.0; MAX_DOF];
    let mut e = [0.0; MAX_DOF];
    f(p, at, &e[..n], &mut r0[..n]);
    let mut a = Mat::zeros();
    let mut b = Vector::zeros();
    for j in 0..n {
        e[j] = 1.0;
        f(p, at, &e[..n], &mut rj[..n]);
        e[j] = 0.0;
        for i in 0..n {
            a[(i, j)] = rj[i] - r0[i];
        }
    }
    for i in 0..n {
        b[i] = -r0[i];
    }
    solve(a, b, n, "coupled-residual", qdd)
}

struct Lagrange<E>(Arc<E>);

/// What Lagrange's equations read at a seed: T alone, or L = T - V.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Part {
    Kinetic,
    Lagrangian,
}

fn hd(re: f64, e1: f64, e2: f64) -> HyperDual64 {
    HyperDual64::new(re, e1, e2, 0.0)
}

/// Lagrange's equations d/dt(dL/dq') - dL/dq = Q at `at`, solved for q'': expanded as
/// M q'' = Q + dL/dq - (d2L/dq'dq) q' - d2L/dq'dt with M = d2L/dq'2. Each second derivative is
/// the eps1*eps2 part of one hyper-dual evaluation `eval(t, q, q', part)` (of T alone where
/// the eps1 seed is on q', which V cannot see). The seeds come in a fixed order, so a caller
/// may evaluate them from stored sweeps (the diagnosis does).
#[allow(clippy::needless_range_loop)] // q, qd and the seeds are indexed together
pub(crate) fn lagrange_accel(
    at: &At,
    qf: &[f64],
    mut eval: impl FnMut(HyperDual64, &[HyperDual64], &[HyperDual64], Part) -> HyperDual64,
    qdd: &mut [f64],
) -> Result<(), EvalError> {
    let n = at.q.len();
    let mut q = [HyperDual64::from(0.0); MAX_DOF];
    let mut qd = [HyperDual64::from(0.0); MAX_DOF];
    let reset = |q: &mut [HyperDual64], qd: &mut [HyperDual64]| {
        for k in 0..n {
            q[k] = hd(at.q[k], 0.0, 0.0);
            qd[k] = hd(at.qd[k], 0.0, 0.0);
        }
    };
    let t0 = hd(at.t, 0.0, 0.0);
    let mut m = Mat::zeros();
    for i in 0..n {
        for j in i..n {
            reset(&mut q, &mut qd);
            qd[i].eps1 = 1.0;
            qd[j].eps2 += 1.0;
            // V has no q' dependence: d2L/dq'2 is d2T/dq'2 exactly (V's eps1 part is 0).
            let v = eval(t0, &q[..n], &qd[..n], Part::Kinetic).eps1eps2;
            m[(i, j)] = v;
            m[(j, i)] = v;
        }
    }
    let mut rhs = Vector::zeros();
    for i in 0..n {
        // Mixed term along the motion: q -> q + q' eps2, t -> t + eps2.
        reset(&mut q, &mut qd);
        qd[i].eps1 = 1.0;
        for k in 0..n {
            q[k].eps2 = at.qd[k];
        }
        // As for M: the eps1 (q') part of V is 0, so L's mixed term is T's.
        let mixed = eval(hd(at.t, 0.0, 1.0), &q[..n], &qd[..n], Part::Kinetic).eps1eps2;
        rhs[i] = qf[i] - mixed;
    }
    for i in (0..n).step_by(2) {
        reset(&mut q, &mut qd);
        q[i].eps1 = 1.0;
        if i + 1 < n {
            q[i + 1].eps2 = 1.0;
        }
        let l = eval(t0, &q[..n], &qd[..n], Part::Lagrangian);
        rhs[i] += l.eps1;
        if i + 1 < n {
            rhs[i + 1] += l.eps2;
        }
    }
    solve(m, rhs, n, "Lagrangian mass", qdd)
}

impl<P: Send + Sync + 'static, E: Energy<Params<f64> = P>> LagrangeForm<P> for Lagrange<E>
where
    E::Params<Sym>: for<'de> Deserialize<'de>,
{
    fn accel(&self, p: &P, at: &At, qdd: &mut [f64]) -> Result<(), EvalError> {
        let n = at.q.len();
        let mut qf = [0.0; MAX_DOF];
        self.0.generalized_force(p, at, &mut qf[..n]);
        let e = &*self.0;
        lagrange_accel(
            at,
            &qf[..n],
            |t, q, qd, part| match part {
                Part::Kinetic => e.kinetic(p, t, q, qd),
                Part::Lagrangian => e.kinetic(p, t, q, qd) - e.potential(p, t, q),
            },
            qdd,
        )
    }

    fn energies(&self, p: &P, t: f64, q: &[f64], qd: &[f64]) -> (f64, f64) {
        (self.0.kinetic(p, t, q, qd), self.0.potential(p, t, q))
    }

    fn twin(&self) -> Box<dyn TermsFn<P>> {
        crate::model::terms::Terms::energy::<P, E>(self.0.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finite_names_the_first_non_finite_component() {
        assert!(finite(&[1.0, -2.0, 0.0, 1e308]).is_ok());
        assert!(finite(&[]).is_ok());
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(matches!(finite(&[1.0, bad, bad]), Err(EvalError::NonFinite { component: 1 })));
        }
    }

    /// A pendulum whose T depends on q, with a time-dependent V: every AD term is exercised.
    struct Pend;
    #[derive(serde::Deserialize)]
    struct PP<C = f64> {
        m: C,
        l: C,
        g: C,
    }
    impl Energy for Pend {
        type Params<C> = PP<C>;
        fn kinetic<N: Num>(&self, p: &PP<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
        where
            f64: Lit<N::Const>,
        {
            // A cart (mass 2) with a pendulum: T = 1/2 (M+m) x'^2 + m l x' th' cos th + 1/2 m l^2 th'^2
            qd[0] * qd[0] * (0.5 * (2.0 + p.m)) + qd[0] * qd[1] * q[1].cos() * (p.m * p.l) + qd[1] * qd[1] * (0.5 * p.m * p.l * p.l)
        }
        fn potential<N: Num>(&self, p: &PP<N::Const>, t: N, q: &[N]) -> N
        where
            f64: Lit<N::Const>,
        {
            -(q[1].cos() * (p.m * p.g * p.l)) + q[0] * q[0] * t * 0.5
        }
    }

    #[test]
    fn lagrange_by_ad_matches_hand_derivation() {
        let p = PP { m: 0.7, l: 1.3, g: 9.81 };
        let form: Form<PP> = Form::energy(Pend);
        let f = form.bind(&p, 2, &[Slot::Pos(0), Slot::Pos(1), Slot::Vel(0), Slot::Vel(1)]);
        let (t, x, th, xd, thd) = (0.4, 0.3, 0.9, -0.2, 1.7);
        let mut dy = [0.0; 4];
        f.eval(t, &[x, th, xd, thd], &[], &mut dy).unwrap();
        // Hand: (M+m) x'' + m l cos th th'' - m l sin th th'^2 + t x = 0
        //       m l cos th x'' + m l^2 th'' + m g l sin th = 0
        let (mt, ml) = (2.7, 0.7 * 1.3);
        let a = nalgebra::Matrix2::new(mt, ml * th.cos(), ml * th.cos(), 0.7 * 1.3 * 1.3);
        let b = nalgebra::Vector2::new(ml * th.sin() * thd * thd - t * x, -0.7 * 9.81 * 1.3 * th.sin());
        let s = a.lu().solve(&b).unwrap();
        assert_eq!(dy[0], xd);
        assert_eq!(dy[1], thd);
        assert!((dy[2] - s[0]).abs() < 1e-13, "{} vs {}", dy[2], s[0]);
        assert!((dy[3] - s[1]).abs() < 1e-13, "{} vs {}", dy[3], s[1]);
    }

    fn coupled(_: &(), at: &At, qdd: &[f64], r: &mut [f64]) {
        r[0] = 2.0 * qdd[0] + qdd[1] - at.q[0];
        r[1] = qdd[0] + 3.0 * qdd[1] - 1.0;
    }

    #[test]
    fn coupled_residuals_are_solved() {
        let f = Form::Coupled(coupled).bind(&(), 2, &[Slot::Pos(0), Slot::Pos(1), Slot::Vel(0), Slot::Vel(1)]);
        let mut dy = [0.0; 4];
        f.eval(0.0, &[1.0, 0.0, 0.0, 0.0], &[], &mut dy).unwrap();
        // 2a + b = 1, a + 3b = 1 -> a = 0.4, b = 0.2
        assert!((dy[2] - 0.4).abs() < 1e-15 && (dy[3] - 0.2).abs() < 1e-15);
    }

    fn singular(_: &(), _at: &At, qdd: &[f64], r: &mut [f64]) {
        r[0] = qdd[0] + qdd[1];
        r[1] = 2.0 * qdd[0] + 2.0 * qdd[1] - 1.0;
    }

    #[test]
    fn singular_coupled_system_is_an_error() {
        let f = Form::Coupled(singular).bind(&(), 2, &[Slot::Pos(0), Slot::Pos(1), Slot::Vel(0), Slot::Vel(1)]);
        let mut dy = [0.0; 4];
        assert!(matches!(f.eval(0.0, &[0.0; 4], &[], &mut dy), Err(EvalError::Singular { .. })));
    }

    fn state(_: &(), _t: f64, x: &[f64], _u: &[f64], dx: &mut [f64]) {
        // x = [r, r', th, th']
        dx[0] = x[1];
        dx[1] = 10.0;
        dx[2] = x[3];
        dx[3] = 20.0;
    }

    fn rates(_: &(), _t: f64, x: &[f64], dx: &[f64], _u: &[f64], r: &mut [f64]) {
        // x0' + 2 x1 = 0, 3 x1' - x0' - x0 = 0
        r[0] = dx[0] + 2.0 * x[1];
        r[1] = 3.0 * dx[1] - dx[0] - x[0];
    }

    #[test]
    fn first_order_residuals_are_solved_on_x_alone() {
        let f = Form::FirstOrderCoupled(rates).bind(&(), 2, &[]);
        let mut dx = [0.0; 2];
        f.eval(0.0, &[1.0, 0.5], &[], &mut dx).unwrap();
        // x0' = -1, x1' = (x0' + x0)/3 = 0
        assert_eq!(dx, [-1.0, 0.0]);
        assert!(f.augmented_initial(0.0, &[1.0, 0.5], &[]).is_none());
    }

    fn osc(_: &(), at: &At, xdd: &mut [f64]) {
        xdd[0] = -4.0 * at.q[0];
    }
    fn osc_rate0(_: &(), _t: f64, x: &[f64], _u: &[f64], dx: &mut [f64]) {
        dx[0] = 3.0 * x[0];
    }

    #[test]
    fn second_order_stage_integrates_x_and_its_rate_from_its_own_rule() {
        let f = Form::SecondOrder { f: osc, rates0: osc_rate0 }.bind(&(), 1, &[]);
        assert_eq!(f.augmented_initial(0.0, &[2.0], &[]), Some(vec![2.0, 6.0]));
        let mut dy = [0.0; 2];
        f.eval(0.0, &[2.0, 6.0], &[], &mut dy).unwrap();
        assert_eq!(dy, [6.0, -8.0]);
    }

    struct Cosine;
    impl ClosedForm for Cosine {
        type Params<C> = C;
        fn solution<N: Num>(&self, w: &N::Const, t: N, x0: &[N], x: &mut [N])
        where
            f64: Lit<N::Const>,
        {
            x[0] = (t * *w).cos() * x0[0];
        }
    }

    #[test]
    fn closed_form_is_differentiated_exactly() {
        let w = 1.7;
        let f = Form::closed(Cosine).bind(&w, 1, &[]);
        let (mut x, mut dx) = ([0.0], [0.0]);
        f.closed_form(0.3, &[2.0], &mut x, &mut dx).unwrap().unwrap();
        assert!((x[0] - 2.0 * (0.51f64).cos()).abs() < 1e-15);
        assert!((dx[0] + 2.0 * w * (0.51f64).sin()).abs() < 1e-15);
        assert_eq!(f.eval(0.0, &[1.0], &[], &mut dx), Err(EvalError::ClosedForm));
    }

    #[test]
    fn state_form_is_permuted_into_canonical_order() {
        let order = &[Slot::Pos(0), Slot::Vel(0), Slot::Pos(1), Slot::Vel(1)];
        let f = Form::State(state).bind(&(), 2, order);
        let mut dy = [0.0; 4];
        f.eval(0.0, &[1.0, 2.0, 3.0, 4.0], &[], &mut dy).unwrap();
        assert_eq!(dy, [3.0, 4.0, 10.0, 20.0]);
    }

    /// The elimination against nalgebra's LU on every size, a row swap forced by a zero leading
    /// entry, and a singular matrix refused.
    #[test]
    fn solve_matches_lu_and_refuses_singular_systems() {
        for n in 1..=MAX_DOF {
            let mut a = Mat::identity();
            let mut b = Vector::zeros();
            for i in 0..n {
                b[i] = 1.0 + i as f64;
                for j in 0..n {
                    a[(i, j)] = ((i * 3 + j * 5) as f64).cos() + if i == j { 10.0 } else { 0.0 };
                }
            }
            if n > 1 {
                a[(0, 0)] = 0.0;
            }
            let mut x = [0.0; MAX_DOF];
            solve(a, b, n, "test", &mut x).unwrap();
            let lu = a.lu().solve(&b).unwrap();
            for i in 0..n {
                assert!((x[i] - lu[i]).abs() < 1e-13 * (1.0 + lu[i].abs()), "n = {n}: {x:?} vs {lu}");
            }
        }
        let mut a = Mat::zeros();
        a[(0, 0)] = 1.0;
        a[(0, 1)] = 2.0;
        a[(1, 0)] = 2.0;
        a[(1, 1)] = 4.0;
        assert!(matches!(solve(a, Vector::zeros(), 2, "test", &mut [0.0; 2]), Err(EvalError::Singular { .. })));
    }

    /// The size-specialised elimination is the generic one, bit for bit, on pivoting systems of
    /// every size (zero diagonal entries force row swaps).
    #[test]
    fn sized_solve_is_bit_identical_to_the_generic_one() {
        for n in 1..=MAX_DOF {
            for seed in 0..50u32 {
                let mut a = Mat::zeros();
                let mut b = Vector::zeros();
                for i in 0..n {
                    b[i] = ((seed * 7 + i as u32) as f64 * 0.37).sin();
                    for j in 0..n {
                        let v = ((seed * 13 + (i * 11 + j * 3) as u32) as f64 * 0.91).sin();
                        a[(i, j)] = if (i + j + seed as usize).is_multiple_of(5) { 0.0 } else { v };
                    }
                }
                let (mut x, mut y) = ([0.0; MAX_DOF], [0.0; MAX_DOF]);
                let r1 = solve(a, b, n, "test", &mut x);
                let r2 = solve_generic(a, b, n, "test", &mut y);
                assert_eq!(r1, r2, "n = {n}, seed {seed}");
                for i in 0..n {
                    assert_eq!(x[i].to_bits(), y[i].to_bits(), "n = {n}, seed {seed}: {x:?} vs {y:?}");
                }
            }
        }
    }
}
