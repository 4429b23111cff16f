//! A stage's terms: its form recorded as a [`Tape`] ([`crate::model::sym`]), split into the
//! summands of each equation. The diagnosis edits and evaluates them
//! (`checks::diagnosis::edit`).
//!
//! A stage opts in with `.terms(Terms::state(f))` beside its `Form::State(f)`: the same
//! generic function, instantiated at [`Sym`]. The forms covered are those whose outputs are
//! the equations themselves: coupled and explicit second-order forms, the notes' state form,
//! and the first-order forms.

pub use crate::model::forms::trace_lifted;
use crate::model::forms::{At, ClosedForm, Energy, TermsFn, TermsKind};
use crate::model::layout::Slot;
use crate::model::sym::{Leaf, Lifted, Node, Sym, Tape};
use serde::Deserialize;
use std::sync::Arc;

/// A bound stage's recorder ([`BoundStage::terms`]).
pub type RecordFn<'a> = Box<dyn Fn(f64, &[f64], &[f64]) -> Result<Recorded, String> + Send + Sync + 'a>;

/// Constructors of a stage's recording twin.
pub struct Terms;

type Sy<'a> = At<'a, Sym>;

struct Tw<PV, F> {
    f: F,
    kind: TermsKind,
    _p: std::marker::PhantomData<fn() -> PV>,
}

fn leaves(mk: impl Fn(usize) -> Leaf, v: &[f64]) -> Vec<Sym> {
    v.iter().enumerate().map(|(i, x)| Sym::leaf(mk(i), *x)).collect()
}

impl Terms {
    pub fn coupled<P, PV: for<'de> Deserialize<'de> + 'static>(f: fn(&PV, &Sy, &[Sym], &mut [Sym])) -> Box<dyn TermsFn<P>> {
        Box::new(Tw { f, kind: TermsKind::Coupled, _p: Default::default() })
    }
    pub fn explicit<P, PV: for<'de> Deserialize<'de> + 'static>(f: fn(&PV, &Sy, &mut [Sym])) -> Box<dyn TermsFn<P>> {
        Box::new(Tw { f, kind: TermsKind::Explicit, _p: Default::default() })
    }
    pub fn state<P, PV: for<'de> Deserialize<'de> + 'static>(f: fn(&PV, Sym, &[Sym], &[Sym], &mut [Sym])) -> Box<dyn TermsFn<P>> {
        Box::new(Tw { f, kind: TermsKind::State, _p: Default::default() })
    }
    pub fn first_order<P, PV: for<'de> Deserialize<'de> + 'static>(f: fn(&PV, Sym, &[Sym], &[Sym], &mut [Sym])) -> Box<dyn TermsFn<P>> {
        Box::new(Tw { f, kind: TermsKind::FirstOrder, _p: Default::default() })
    }
    #[allow(clippy::type_complexity)] // the form's own signature, at Sym
    pub fn first_order_coupled<P, PV: for<'de> Deserialize<'de> + 'static>(
        f: fn(&PV, Sym, &[Sym], &[Sym], &[Sym], &mut [Sym]),
    ) -> Box<dyn TermsFn<P>> {
        Box::new(Tw { f, kind: TermsKind::FirstOrderCoupled, _p: Default::default() })
    }
    /// An energy form's twin (made by [`crate::Form::energy`] itself): T, V and Q recorded.
    pub fn energy<P, E>(e: Arc<E>) -> Box<dyn TermsFn<P>>
    where
        E: Energy,
        E::Params<Sym>: for<'de> Deserialize<'de>,
    {
        Box::new(EnergyTwin(e))
    }
    /// A closed form's twin (made by [`crate::Form::closed`] itself): x(t) recorded.
    pub fn closed<P, C>(c: Arc<C>) -> Box<dyn TermsFn<P>>
    where
        C: ClosedForm,
        C::Params<Sym>: for<'de> Deserialize<'de>,
    {
        Box::new(ClosedTwin(c))
    }
}

struct ClosedTwin<C>(Arc<C>);

impl<P, C: ClosedForm> TermsFn<P> for ClosedTwin<C>
where
    C::Params<Sym>: for<'de> Deserialize<'de>,
{
    fn kind(&self) -> TermsKind {
        TermsKind::Closed
    }
    /// Recorded at time `t` from x(0) = `y`.
    fn trace(&self, l: &Lifted, n: usize, _order: &[Slot], t: f64, y: &[f64], _u: &[f64]) -> Result<Tape, String> {
        trace_lifted(l, |p: C::Params<Sym>| {
            let x0 = leaves(Leaf::X0, &y[..n]);
            let mut x = vec![Sym::from(0.0); n];
            self.0.solution(&p, Sym::leaf(Leaf::T, t), &x0, &mut x);
            x
        })
    }
}

struct EnergyTwin<E>(Arc<E>);

impl<P, E: Energy> TermsFn<P> for EnergyTwin<E>
where
    E::Params<Sym>: for<'de> Deserialize<'de>,
{
    fn kind(&self) -> TermsKind {
        TermsKind::Energy
    }
    fn trace(&self, l: &Lifted, n: usize, _order: &[Slot], t: f64, y: &[f64], u: &[f64]) -> Result<Tape, String> {
        trace_lifted(l, |p: E::Params<Sym>| {
            let (q, qd) = (leaves(Leaf::Q, &y[..n]), leaves(Leaf::Qd, &y[n..2 * n]));
            let (u, t) = (leaves(Leaf::U, u), Sym::leaf(Leaf::T, t));
            let mut out = vec![self.0.kinetic(&p, t, &q, &qd), self.0.potential(&p, t, &q)];
            let mut qf = vec![Sym::from(0.0); n];
            self.0.generalized_force(&p, &At { t, q: &q, qd: &qd, u: &u }, &mut qf);
            out.extend(qf);
            out
        })
    }
}

macro_rules! twin {
    ($fty:ty, |$s:ident, $p:ident, $n:ident, $order:ident, $t:ident, $y:ident, $u:ident| $body:block) => {
        impl<P, PV: for<'de> Deserialize<'de> + 'static> TermsFn<P> for Tw<PV, $fty> {
            fn kind(&self) -> TermsKind {
                self.kind
            }
            fn trace(&self, l: &Lifted, $n: usize, $order: &[Slot], $t: f64, $y: &[f64], $u: &[f64]) -> Result<Tape, String> {
                trace_lifted(l, |$p: PV| {
                    let $s = self;
                    $body
                })
            }
        }
    };
}

twin!(fn(&PV, &Sy, &[Sym], &mut [Sym]), |s, p, n, _o, t, y, u| {
    let (q, qd) = (leaves(Leaf::Q, &y[..n]), leaves(Leaf::Qd, &y[n..2 * n]));
    let (u, t) = (leaves(Leaf::U, u), Sym::leaf(Leaf::T, t));
    let qdd = leaves(Leaf::Qdd, &vec![0.0; n]);
    let mut r = vec![Sym::from(0.0); n];
    (s.f)(&p, &At { t, q: &q, qd: &qd, u: &u }, &qdd, &mut r);
    r
});
twin!(fn(&PV, &Sy, &mut [Sym]), |s, p, n, _o, t, y, u| {
    let (q, qd) = (leaves(Leaf::Q, &y[..n]), leaves(Leaf::Qd, &y[n..2 * n]));
    let (u, t) = (leaves(Leaf::U, u), Sym::leaf(Leaf::T, t));
    let mut r = vec![Sym::from(0.0); n];
    (s.f)(&p, &At { t, q: &q, qd: &qd, u: &u }, &mut r);
    r
});
twin!(fn(&PV, Sym, &[Sym], &[Sym], &mut [Sym]), |s, p, n, order, t, y, u| {
    // The state form in the notes' order; a first-order form in the state's own.
    let x: Vec<f64> = match s.kind {
        TermsKind::State => order.iter().map(|sl| y[Slot::index(n, *sl)]).collect(),
        _ => y[..n].to_vec(),
    };
    let x = leaves(Leaf::X, &x);
    let (u, t) = (leaves(Leaf::U, u), Sym::leaf(Leaf::T, t));
    let mut r = vec![Sym::from(0.0); x.len()];
    (s.f)(&p, t, &x, &u, &mut r);
    r
});
twin!(fn(&PV, Sym, &[Sym], &[Sym], &[Sym], &mut [Sym]), |s, p, n, _o, t, y, u| {
    let x = leaves(Leaf::X, &y[..n]);
    let dx = leaves(Leaf::Dx, &vec![0.0; n]);
    let (u, t) = (leaves(Leaf::U, u), Sym::leaf(Leaf::T, t));
    let mut r = vec![Sym::from(0.0); n];
    (s.f)(&p, t, &x, &dx, &u, &mut r);
    r
});

/// A recorded stage: its tape with every equation split into summands (products and quotients
/// of a sum distributed over it, so `-m (r'' - r th'^2)` is the two summands `-m r''` and
/// `+m r th'^2`; the split terms are appended to the tape as nodes of their own).
#[derive(Debug, Clone)]
pub struct Recorded {
    pub kind: TermsKind,
    pub n: usize,
    pub order: Vec<Slot>,
    pub tape: Tape,
    /// Per equation: (summand node, sign).
    pub summands: Vec<Vec<(u32, f64)>>,
    /// Every parameter of the set by name, for edits that bring in one the form does not use.
    pub params: Vec<(String, f64)>,
}

/// Beyond this many summands an equation is kept as it is written.
const MAX_SUMMANDS: usize = 48;

impl Recorded {
    pub fn new(kind: TermsKind, n: usize, order: &[Slot], mut tape: Tape, params: Vec<(String, f64)>) -> Recorded {
        let outs = tape.outputs.clone();
        let summands = outs
            .iter()
            .map(|&r| {
                let mut v = vec![];
                split(&mut tape, r, 1.0, &mut v);
                if v.len() > MAX_SUMMANDS {
                    v = vec![(r, 1.0)];
                }
                v
            })
            .collect();
        Recorded { kind, n, order: order.to_vec(), tape, summands, params }
    }
}

/// Appends a node to a tape with its value, returning its index.
pub fn push(t: &mut Tape, n: Node) -> u32 {
    let v = n.eval(&t.values, &|_| f64::NAN);
    t.nodes.push(n);
    t.values.push(v);
    (t.nodes.len() - 1) as u32
}

fn is_sum(t: &Tape, i: u32) -> bool {
    matches!(t.nodes[i as usize], Node::Add(..) | Node::Sub(..) | Node::Neg(..))
}

fn split(t: &mut Tape, i: u32, sign: f64, out: &mut Vec<(u32, f64)>) {
    if out.len() > MAX_SUMMANDS {
        return;
    }
    match t.nodes[i as usize].clone() {
        Node::Add(a, b) => {
            split(t, a, sign, out);
            split(t, b, sign, out);
        }
        Node::Sub(a, b) => {
            split(t, a, sign, out);
            split(t, b, -sign, out);
        }
        Node::Neg(a) => split(t, a, -sign, out),
        Node::Lit(0.0) => {}
        Node::Mul(a, b) if is_sum(t, a) || is_sum(t, b) => {
            let (mut sa, mut sb) = (vec![], vec![]);
            split(t, a, 1.0, &mut sa);
            split(t, b, 1.0, &mut sb);
            for (x, s1) in &sa {
                for (y, s2) in &sb {
                    let m = push(t, Node::Mul(*x, *y));
                    out.push((m, sign * s1 * s2));
                }
            }
        }
        Node::Div(a, b) if is_sum(t, a) => {
            let mut sa = vec![];
            split(t, a, 1.0, &mut sa);
            for (x, s1) in sa {
                let m = push(t, Node::Div(x, b));
                out.push((m, sign * s1));
            }
        }
        _ => out.push((i, sign)),
    }
}
