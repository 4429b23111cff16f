//! How the harness turns each form into `y' = f(t, y, u)` on the canonical state (the forms are
//! declared in [`crate::model::forms`]; see its doc for what each is): the `Form` a stage is
//! written in, bound to a parameter set as a [`StageFn`].

use crate::data::results::StageKind;
use crate::math::{lagrange_accel, Mat, Part, Point, Vector};
use crate::model::forms::{
    solve, At, ClosedForm, CoupledFn, Energy, EvalError, ExplicitFn, FirstOrderCoupledFn, StageFn, StateFn, TermsFn,
};
use crate::model::layout::{Slot, MAX_DOF, MAX_X};
use crate::model::sym::Sym;
use num_dual::Dual64;
use serde::Deserialize;
use std::sync::Arc;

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
    /// The form with the recording twin of its generic function ([`crate::form!`] makes both).
    pub fn with_twin(self, twin: Box<dyn TermsFn<P>>) -> Twinned<P> {
        Twinned { form: self, twin: Some(twin) }
    }
    /// The recording twin a form brings itself (an energy form's T, V and Q, a closed form's
    /// x(t)); the equation forms get theirs from [`crate::form!`].
    pub fn twin(&self) -> Option<Box<dyn TermsFn<P>>> {
        match self {
            Form::Energy(l) => Some(l.twin()),
            Form::Closed(c) => Some(c.twin()),
            _ => None,
        }
    }
}

/// A form and its recording twin, as a stage takes them ([`crate::model::system::Stage::printed`]):
/// from [`crate::form!`], which names the generic function once for both, or from a form that
/// brings its own twin (energy, closed form) or has none (a form not written over `Num`).
pub struct Twinned<P> {
    pub form: Form<P>,
    pub twin: Option<Box<dyn TermsFn<P>>>,
}

impl<P> From<Form<P>> for Twinned<P> {
    fn from(form: Form<P>) -> Twinned<P> {
        let twin = form.twin();
        Twinned { form, twin }
    }
}

/// An equation form and its recording twin from one function written over `Num`, named once:
/// `form!(Coupled, f)` is `Form::Coupled(f)` (f at `f64`) with `Terms::coupled(f)` (f at `Sym`,
/// the diagnosis's recording) as its twin. The kinds: `Coupled`, `Explicit`, `State`,
/// `FirstOrder`, `FirstOrderCoupled`, and `SecondOrder` (with its rule for x'(0): its twin records
/// x'' as an explicit form).
#[macro_export]
macro_rules! form {
    (Coupled, $f:expr) => {
        $crate::model::bind::Form::Coupled($f).with_twin($crate::model::terms::Terms::coupled($f))
    };
    (Explicit, $f:expr) => {
        $crate::model::bind::Form::Explicit($f).with_twin($crate::model::terms::Terms::explicit($f))
    };
    (State, $f:expr) => {
        $crate::model::bind::Form::State($f).with_twin($crate::model::terms::Terms::state($f))
    };
    (FirstOrder, $f:expr) => {
        $crate::model::bind::Form::FirstOrder($f).with_twin($crate::model::terms::Terms::first_order($f))
    };
    (FirstOrderCoupled, $f:expr) => {
        $crate::model::bind::Form::FirstOrderCoupled($f).with_twin($crate::model::terms::Terms::first_order_coupled($f))
    };
    (SecondOrder, $f:expr, $rates0:expr) => {
        $crate::model::bind::Form::SecondOrder { f: $f, rates0: $rates0 }.with_twin($crate::model::terms::Terms::explicit($f))
    };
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
                    x[k] = y[Slot::index(n, *s)];
                }
                f(self.p, t, &x[..2 * n], u, &mut dx[..2 * n]);
                for (k, s) in self.order.iter().enumerate() {
                    dy[Slot::index(n, *s)] = dx[k];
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

impl<P: Send + Sync + 'static, E: Energy<Params<f64> = P>> LagrangeForm<P> for Lagrange<E>
where
    E::Params<Sym>: for<'de> Deserialize<'de>,
{
    fn accel(&self, p: &P, at: &At, qdd: &mut [f64]) -> Result<(), EvalError> {
        let n = at.q.len();
        let mut qf = [0.0; MAX_DOF];
        self.0.generalized_force(p, at, &mut qf[..n]);
        let e = &*self.0;
        Ok(lagrange_accel(
            &Point { t: at.t, q: at.q, qd: at.qd },
            &qf[..n],
            |t, q, qd, part| match part {
                Part::Kinetic => e.kinetic(p, t, q, qd),
                Part::Lagrangian => e.kinetic(p, t, q, qd) - e.potential(p, t, q),
            },
            qdd,
        )?)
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
    use crate::model::sym::{Lit, Num};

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
}
