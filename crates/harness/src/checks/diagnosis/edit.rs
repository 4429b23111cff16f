//! The diagnosis's edit algebra: one edit of a recorded stage ([`Edit`], its kinds in the one
//! table [`EditKind`]), the recording evaluated with an edit applied ([`Edited`], a stage like
//! any other), the sweeps that evaluate every edit of a kind at once, and the recording with an
//! edit written in (`Recorded::planted`, as a wrong transcription would have it).

use crate::math::{lagrange_accel, Part, Point};
use crate::model::forms::{solve as solve_pub, EvalError, StageFn, TermsKind};
use crate::model::layout::{Slot, MAX_DOF, MAX_X};
use crate::model::sym::{Fun, Leaf, Node, Num, Tape};
use crate::model::terms::{push, Recorded};
use num_dual::{Dual64, HyperDual64};

/// One edit of a recorded stage, in its tape's node indices.
#[derive(Debug, Clone, PartialEq)]
pub struct Edit {
    /// The equation (output) edited.
    pub eq: usize,
    /// The summand (node) and its sign in the equation.
    pub summand: u32,
    pub sign: f64,
    pub op: EditOp,
}

/// The edit vocabulary (issue 16): on the summand itself, or on one node inside it, reached
/// from the summand by operand positions (`path`).
#[derive(Debug, Clone, PartialEq)]
pub enum EditOp {
    Negate,
    Delete,
    Scale(f64),
    /// Multiply (true) or divide the summand by a parameter (name, value).
    Param(bool, String, f64),
    /// Replace the leaf at `path` by another of its kind (its value is read at evaluation).
    ReplaceLeaf(Vec<u8>, Leaf),
    /// Replace the function at `path`.
    SwapFun(Vec<u8>, Fun),
    /// Raise the node at `path` (a leaf, or the base of an integer power) to this power.
    Power(Vec<u8>, i32),
    /// Multiply the summand by sin or cos of a leaf.
    MulFun(Fun, Leaf),
    /// A `ReplaceLeaf`, `SwapFun` or `Power` inside a sub-expression the recording shares (a
    /// derived value such as a printed k that several equations use): the node `depth` steps
    /// down the edit's path is edited at every use, the whole tape swept again from it
    /// ([`global_sweep`]), so every equation that uses it changes.
    Global(Box<EditOp>, u8),
}

/// The edit vocabulary's kinds, simplest first: the one table of their names (`summary.json`'s
/// `edit`) and their rank (a repair of an earlier kind is listed first).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum EditKind {
    Negate,
    Delete,
    Scale,
    MultiplyParam,
    DivideParam,
    ReplaceLeaf,
    SwapFunction,
    Power,
    MultiplyFunction,
}

impl EditKind {
    pub const ALL: [EditKind; 9] = [
        EditKind::Negate,
        EditKind::Delete,
        EditKind::Scale,
        EditKind::MultiplyParam,
        EditKind::DivideParam,
        EditKind::ReplaceLeaf,
        EditKind::SwapFunction,
        EditKind::Power,
        EditKind::MultiplyFunction,
    ];
    pub fn name(self) -> &'static str {
        match self {
            EditKind::Negate => "negate",
            EditKind::Delete => "delete",
            EditKind::Scale => "scale",
            EditKind::MultiplyParam => "multiply_param",
            EditKind::DivideParam => "divide_param",
            EditKind::ReplaceLeaf => "replace_leaf",
            EditKind::SwapFunction => "swap_function",
            EditKind::Power => "power",
            EditKind::MultiplyFunction => "multiply_function",
        }
    }
}

impl EditOp {
    /// The edit's kind (an edit at every use of a shared node is of its inner edit's kind).
    pub fn kind(&self) -> EditKind {
        match self {
            EditOp::Negate => EditKind::Negate,
            EditOp::Delete => EditKind::Delete,
            EditOp::Scale(_) => EditKind::Scale,
            EditOp::Param(true, ..) => EditKind::MultiplyParam,
            EditOp::Param(false, ..) => EditKind::DivideParam,
            EditOp::ReplaceLeaf(..) => EditKind::ReplaceLeaf,
            EditOp::SwapFun(..) => EditKind::SwapFunction,
            EditOp::Power(..) => EditKind::Power,
            EditOp::MulFun(..) => EditKind::MultiplyFunction,
            EditOp::Global(inner, _) => inner.kind(),
        }
    }
    /// The operand path of an edit inside its summand, where it has one.
    pub fn path(&self) -> Option<&[u8]> {
        match self {
            EditOp::ReplaceLeaf(p, _) | EditOp::SwapFun(p, _) | EditOp::Power(p, _) => Some(p),
            EditOp::Global(op, _) => op.path(),
            _ => None,
        }
    }
}

/// The node a path leads to from node `i`.
pub fn path_node(t: &Tape, mut i: u32, path: &[u8]) -> u32 {
    for k in path {
        i = t.nodes[i as usize].args()[*k as usize];
    }
    i
}

/// The sweep `v` redone with node `j` edited by `op` along `rest` of its path, and every later
/// node recomputed from it, into `w`.
pub fn global_sweep<N: Num>(t: &Tape, v: &[N], j: u32, rest: &[u8], op: &EditOp, leaf: &dyn Fn(&Leaf, f64) -> N, w: &mut Vec<N>) {
    w.clear();
    w.extend_from_slice(v);
    w[j as usize] = edited_node(t, v, j, rest, op, leaf);
    for i in j as usize + 1..t.nodes.len() {
        if !matches!(t.nodes[i], Node::Leaf(_) | Node::Lit(_)) {
            w[i] = t.nodes[i].eval(w, &|_| N::from(f64::NAN));
        }
    }
}

/// The value of node `i` with the operand at `path` changed by `op`, from a sweep's values
/// (`f64`, or hyper-dual numbers for an energy's derivatives).
fn edited_node<N: Num>(t: &Tape, v: &[N], i: u32, path: &[u8], op: &EditOp, leaf: &dyn Fn(&Leaf, f64) -> N) -> N {
    let node = &t.nodes[i as usize];
    if let Some((&k, rest)) = path.split_first() {
        // Operands without a Vec: this runs at every evaluation of an edited stage.
        let (a, b) = match node {
            Node::Add(a, b) | Node::Sub(a, b) | Node::Mul(a, b) | Node::Div(a, b) | Node::Atan2(a, b) => (*a, *b),
            Node::Neg(a) | Node::Powi(a, _) | Node::Powf(a, _) | Node::Fun(_, a) => (*a, *a),
            Node::Lit(_) | Node::Leaf(_) => return v[i as usize],
        };
        let child = if k == 0 { a } else { b };
        let cv = edited_node(t, v, child, rest, op, leaf);
        let mut local = [v[a as usize], v[b as usize]];
        local[k as usize] = cv;
        return apply(node, &local, v[i as usize]);
    }
    edit_at(t, v, i, op, leaf)
}

/// Node `i`'s value with `op` made at it (the end of an edit's path).
fn edit_at<N: Num>(t: &Tape, v: &[N], i: u32, op: &EditOp, leaf: &dyn Fn(&Leaf, f64) -> N) -> N {
    match (op, &t.nodes[i as usize]) {
        (EditOp::ReplaceLeaf(_, to), _) => leaf(to, f64::NAN),
        (EditOp::SwapFun(_, f), Node::Fun(_, a)) => f.apply(v[*a as usize]),
        (EditOp::Power(_, 1), Node::Powi(a, _)) => v[*a as usize],
        (EditOp::Power(_, k), Node::Powi(a, _)) => v[*a as usize].powi(*k),
        (EditOp::Power(_, k), _) => v[i as usize].powi(*k),
        _ => v[i as usize],
    }
}

/// A node's value from its operands' values (`own` for a leaf or literal).
fn apply<N: Num>(node: &Node, a: &[N], own: N) -> N {
    match node {
        Node::Lit(_) | Node::Leaf(_) => own,
        Node::Add(..) => a[0] + a[1],
        Node::Sub(..) => a[0] - a[1],
        Node::Mul(..) => a[0] * a[1],
        Node::Div(..) => a[0] / a[1],
        Node::Atan2(..) => a[0].atan2(a[1]),
        Node::Neg(_) => -a[0],
        Node::Powi(_, n) => a[0].powi(*n),
        Node::Powf(_, e) => a[0].powf(*e),
        Node::Fun(f, _) => f.apply(a[0]),
    }
}

impl Edit {
    /// The edited equation's value, from a sweep `v` of the tape.
    pub fn output<N: Num>(&self, r: &Recorded, v: &[N], leaf: &dyn Fn(&Leaf, f64) -> N) -> N {
        let root = r.tape.outputs[self.eq] as usize;
        let s = v[self.summand as usize];
        let new = match &self.op {
            EditOp::Negate => -s,
            EditOp::Delete => N::from(0.0),
            EditOp::Scale(c) => s * *c,
            EditOp::Param(true, _, p) => s * *p,
            EditOp::Param(false, _, p) => s / *p,
            EditOp::MulFun(f, l) => s * f.apply(leaf(l, f64::NAN)),
            EditOp::ReplaceLeaf(path, _) | EditOp::SwapFun(path, _) | EditOp::Power(path, _) => {
                edited_node(&r.tape, v, self.summand, path, &self.op, leaf)
            }
            EditOp::Global(..) => {
                // Every equation changes: the caller sweeps it ([`Edit::sweep`]); alone, this
                // equation's value from such a sweep.
                let mut w = vec![];
                self.sweep(r, v, leaf, &mut w);
                return w[root];
            }
        };
        v[root] + (new - s) * self.sign
    }
    /// A global edit's sweep: `v` redone from the edited shared node.
    pub fn sweep<N: Num>(&self, r: &Recorded, v: &[N], leaf: &dyn Fn(&Leaf, f64) -> N, w: &mut Vec<N>) {
        let EditOp::Global(op, depth) = &self.op else {
            w.clear();
            w.extend_from_slice(v);
            return;
        };
        let path = op.path().unwrap_or(&[]);
        let d = (*depth as usize).min(path.len());
        let j = path_node(&r.tape, self.summand, &path[..d]);
        global_sweep(&r.tape, v, j, &path[d..], op, leaf, w);
    }
    /// The values every output reads, edited: `v` itself, or a global edit's sweep in `w`.
    pub fn values<'v, N: Num>(&self, r: &Recorded, v: &'v [N], leaf: &dyn Fn(&Leaf, f64) -> N, w: &'v mut Vec<N>) -> Option<&'v [N]> {
        match &self.op {
            EditOp::Global(..) => {
                self.sweep(r, v, leaf, w);
                Some(w)
            }
            _ => None,
        }
    }
}

/// A recorded stage as a [`StageFn`], with an edit or none: what L1 and L2 judge of an edited
/// stage. Allocation-free after construction (the sweep buffer is per call on the stack-held
/// vector reused through a `RefCell`-free path: each call makes one sweep vector).
pub struct Edited<'a> {
    pub rec: std::borrow::Cow<'a, Recorded>,
    pub edit: Option<Edit>,
    /// The stage recorded, for what its tape does not hold: a second-order stage's own rule
    /// for its initial rates ([`StageFn::augmented_initial`]).
    pub like: Option<&'a dyn StageFn>,
}

impl<'a> Edited<'a> {
    pub fn new(rec: &'a Recorded, edit: Option<Edit>) -> Edited<'a> {
        Edited { rec: std::borrow::Cow::Borrowed(rec), edit, like: None }
    }
    /// The edited stage with `f`'s initial-rate rule (a second-order stage's).
    pub fn like(mut self, f: &'a dyn StageFn) -> Edited<'a> {
        self.like = Some(f);
        self
    }
    /// A closed form's x(t) and x'(t) from x(0), edited: one dual sweep in t.
    pub fn closed(&self, t: f64, x0: &[f64], x: &mut [f64], dx: &mut [f64]) -> Result<(), EvalError> {
        let r: &Recorded = &self.rec;
        let leaf = |l: &Leaf, own: f64| match l {
            Leaf::T => Dual64::new(t, 1.0),
            Leaf::X0(i) => Dual64::from(x0[*i]),
            Leaf::Param(_) => Dual64::from(leaf_value(r, t, &[], &[], &[], l, own)),
            _ => Dual64::from(f64::NAN),
        };
        let mut v = DBUF.with(|b| std::mem::take(&mut *b.borrow_mut()));
        sweep_own(&r.tape, &leaf, &mut v);
        let mut w = vec![];
        let global = self.edit.as_ref().is_some_and(|e| e.values(r, &v, &leaf, &mut w).is_some());
        for (k, o) in r.tape.outputs.iter().enumerate() {
            let xk = match &self.edit {
                _ if global => w[*o as usize],
                Some(e) if e.eq == k => e.output(r, &v, &leaf),
                _ => v[*o as usize],
            };
            x[k] = xk.re;
            dx[k] = xk.eps;
        }
        DBUF.with(|b| *b.borrow_mut() = v);
        let n = r.n;
        match x[..n].iter().chain(&dx[..n]).position(|v| !v.is_finite()) {
            Some(c) => Err(EvalError::NonFinite { component: c % n.max(1) }),
            None => Ok(()),
        }
    }
}

impl Edited<'_> {
    /// The outputs at leaf values given by `leaf`, with the edit.
    fn outputs(&self, leaf: &dyn Fn(&Leaf, f64) -> f64, buf: &mut Vec<f64>, out: &mut [f64]) {
        let t = &self.rec.tape;
        sweep_own(t, leaf, buf);
        if let Some(e @ Edit { op: EditOp::Global(..), .. }) = &self.edit {
            let mut w = vec![];
            let w = e.values(&self.rec, buf, leaf, &mut w).unwrap_or(buf);
            for (k, o) in t.outputs.iter().enumerate() {
                out[k] = w[*o as usize];
            }
            return;
        }
        for (k, o) in t.outputs.iter().enumerate() {
            out[k] = buf[*o as usize];
        }
        if let Some(e) = &self.edit {
            out[e.eq] = e.output(&self.rec, buf, leaf);
        }
    }
}

/// Sweeps a tape with leaf values from `leaf` (given each leaf's recorded value), into `v`:
/// no allocation once `v` has the tape's length (L2 integrates an edited stage this way).
pub fn sweep_own<N: Num>(t: &Tape, leaf: &dyn Fn(&Leaf, f64) -> N, v: &mut Vec<N>) {
    v.clear();
    for (node, own) in t.nodes.iter().zip(&t.values) {
        // A leaf reads its value (given its recorded one); an operation is `Node::eval`'s.
        let x = match node {
            Node::Leaf(l) => leaf(l, *own),
            _ => node.eval(v, &|_| N::from(f64::NAN)),
        };
        v.push(x);
    }
}

thread_local! {
    /// The sweep buffer of [`Edited::eval`], reused across calls on a thread.
    static BUF: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
    /// The dual sweep buffer of a closed form's [`Edited`] x(t).
    static DBUF: std::cell::RefCell<Vec<Dual64>> = const { std::cell::RefCell::new(Vec::new()) };
    /// The hyper-dual sweep buffer of an energy's [`Edited::eval`].
    static HBUF: std::cell::RefCell<Vec<HyperDual64>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// A leaf's hyper-dual value at one of Lagrange's seeds (t, q, q'); inputs and parameters are
/// constants there.
pub(crate) fn leaf_hd(r: &Recorded, t: HyperDual64, q: &[HyperDual64], qd: &[HyperDual64], u: &[f64], l: &Leaf, own: f64) -> HyperDual64 {
    match l {
        Leaf::T => t,
        Leaf::Q(i) => q[*i],
        Leaf::Qd(i) => qd[*i],
        Leaf::U(i) => HyperDual64::from(u[*i]),
        Leaf::Param(_) => HyperDual64::from(leaf_value(r, t.re, &[], u, &[], l, own)),
        // An energy records no accelerations or state components.
        Leaf::Qdd(_) | Leaf::Dx(_) | Leaf::X(_) | Leaf::X0(_) | Leaf::Ch(_) => HyperDual64::from(f64::NAN),
    }
}

/// What Lagrange's equations read at one seed's sweep `v` of an energy's tape: T, or
/// L = T - V, with the edit where it is on T or V.
pub(crate) fn energy_part(
    r: &Recorded,
    edit: Option<&Edit>,
    v: &[HyperDual64],
    leaf: &dyn Fn(&Leaf, f64) -> HyperDual64,
    part: Part,
) -> HyperDual64 {
    let out = |k: usize| match edit {
        Some(e) if e.eq == k => e.output(r, v, leaf),
        _ => v[r.tape.outputs[k] as usize],
    };
    match part {
        Part::Kinetic => out(0),
        Part::Lagrangian => out(0) - out(1),
    }
}

/// A leaf's value at state `y` (canonical layout), inputs `u`, time `t`, with the unknowns
/// (q'' or x') set to `trial`; parameters keep their recorded value.
pub fn leaf_value(r: &Recorded, t: f64, y: &[f64], u: &[f64], trial: &[f64], l: &Leaf, own: f64) -> f64 {
    // A leaf the state does not have (an edit naming one past its end) reads NaN: the edited
    // stage then fails at that state instead of the harness panicking.
    let n = r.n;
    let at = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(f64::NAN);
    match l {
        Leaf::T => t,
        Leaf::Q(i) => at(y, *i),
        Leaf::Qd(i) => at(y, n + i),
        Leaf::Qdd(i) | Leaf::Dx(i) => at(trial, *i),
        Leaf::X(k) => match (r.kind, r.order.get(*k)) {
            (TermsKind::State, Some(s)) => at(y, Slot::index(n, *s)),
            (TermsKind::State, None) => f64::NAN,
            _ => at(y, *k),
        },
        Leaf::U(i) => at(u, *i),
        Leaf::Param(p) if own.is_nan() => r.params.iter().find(|(q, _)| q == p).map_or(f64::NAN, |(_, v)| *v),
        Leaf::Param(_) => own,
        // Only a closed form reads x(0), and a quantity the engine's channels, through their own sweeps.
        Leaf::X0(_) | Leaf::Ch(_) => f64::NAN,
    }
}

impl StageFn for Edited<'_> {
    fn augmented_initial(&self, t0: f64, x0: &[f64], u: &[f64]) -> Option<Vec<f64>> {
        self.like.and_then(|f| f.augmented_initial(t0, x0, u))
    }
    fn closed_form(&self, t: f64, x0: &[f64], x: &mut [f64], dx: &mut [f64]) -> Option<Result<(), EvalError>> {
        (self.rec.kind == TermsKind::Closed).then(|| self.closed(t, x0, x, dx))
    }
    fn eval(&self, t: f64, y: &[f64], u: &[f64], dy: &mut [f64]) -> Result<(), EvalError> {
        if self.rec.kind == TermsKind::Closed {
            return Err(EvalError::ClosedForm);
        }
        // The thread's sweep buffer, taken for the call and given back after it.
        let mut buf = BUF.with(|b| std::mem::take(&mut *b.borrow_mut()));
        let res = self.eval_with(t, y, u, dy, &mut buf);
        BUF.with(|b| *b.borrow_mut() = buf);
        res
    }
}

impl Edited<'_> {
    fn eval_with(&self, t: f64, y: &[f64], u: &[f64], dy: &mut [f64], buf: &mut Vec<f64>) -> Result<(), EvalError> {
        let r: &Recorded = &self.rec;
        let n = r.n;
        let mut out = [0.0; MAX_X];
        let zero = [0.0; MAX_DOF];
        let m = r.tape.outputs.len();
        match r.kind {
            TermsKind::Closed => return Err(EvalError::ClosedForm),
            TermsKind::Quantity => return Err(EvalError::NonFinite { component: 0 }),
            TermsKind::State | TermsKind::FirstOrder | TermsKind::Explicit => {
                self.outputs(&|l, own| leaf_value(r, t, y, u, &zero, l, own), buf, &mut out[..m]);
                match r.kind {
                    TermsKind::State => {
                        for (k, s) in r.order.iter().enumerate() {
                            dy[Slot::index(n, *s)] = out[k];
                        }
                    }
                    TermsKind::FirstOrder => dy[..n].copy_from_slice(&out[..n]),
                    _ => {
                        dy[..n].copy_from_slice(&y[n..2 * n]);
                        dy[n..2 * n].copy_from_slice(&out[..n]);
                    }
                }
            }
            TermsKind::Energy => {
                // Q at f64 (outputs 2..), edited where the edit is on it; T and V by hyper-dual
                // sweeps at Lagrange's seeds.
                self.outputs(&|l, own| leaf_value(r, t, y, u, &zero, l, own), buf, &mut out[..m]);
                let (q, qd) = y[..2 * n].split_at(n);
                dy[..n].copy_from_slice(qd);
                let at = Point { t, q, qd };
                let mut hbuf = HBUF.with(|b| std::mem::take(&mut *b.borrow_mut()));
                let edit = self.edit.as_ref();
                let res = lagrange_accel(
                    &at,
                    &out[2..2 + n],
                    |th, qh, qdh, part| {
                        let leaf = |l: &Leaf, own: f64| leaf_hd(r, th, qh, qdh, u, l, own);
                        sweep_own(&r.tape, &leaf, &mut hbuf);
                        energy_part(r, edit, &hbuf, &leaf, part)
                    },
                    &mut dy[n..2 * n],
                );
                HBUF.with(|b| *b.borrow_mut() = hbuf);
                res.map_err(EvalError::from)?;
            }
            TermsKind::Coupled | TermsKind::FirstOrderCoupled => {
                let mut a = nalgebra::SMatrix::<f64, MAX_DOF, MAX_DOF>::zeros();
                let mut b = nalgebra::SVector::<f64, MAX_DOF>::zeros();
                let mut r0 = [0.0; MAX_DOF];
                self.outputs(&|l, own| leaf_value(r, t, y, u, &zero, l, own), buf, &mut r0[..n]);
                let mut e = [0.0; MAX_DOF];
                for j in 0..n {
                    e[j] = 1.0;
                    self.outputs(&|l, own| leaf_value(r, t, y, u, &e, l, own), buf, &mut out[..n]);
                    e[j] = 0.0;
                    for i in 0..n {
                        a[(i, j)] = out[i] - r0[i];
                    }
                }
                for i in 0..n {
                    b[i] = -r0[i];
                }
                let (what, off) = match r.kind {
                    TermsKind::Coupled => ("mass", n),
                    _ => ("first-order residual", 0),
                };
                if off > 0 {
                    dy[..n].copy_from_slice(&y[n..2 * n]);
                }
                solve_pub(a, b, n, what, &mut dy[off..off + n])?;
            }
        }
        let len = if r.kind == TermsKind::FirstOrder || r.kind == TermsKind::FirstOrderCoupled { n } else { 2 * n };
        match dy[..len].iter().position(|v| !v.is_finite()) {
            Some(component) => Err(EvalError::NonFinite { component }),
            None => Ok(()),
        }
    }
}

impl Recorded {
    /// The edited summand built into `t` from new nodes (`None`: deleted).
    pub fn build_edit(&self, t: &mut Tape, e: &Edit) -> Option<u32> {
        let leaf_node = |t: &mut Tape, l: &Leaf| -> u32 {
            let own = match l {
                Leaf::Param(p) => self.params.iter().find(|(q, _)| q == p).map_or(f64::NAN, |(_, v)| *v),
                _ => f64::NAN,
            };
            t.nodes.push(Node::Leaf(l.clone()));
            t.values.push(own);
            (t.nodes.len() - 1) as u32
        };
        fn rebuild(t: &mut Tape, i: u32, path: &[u8], op: &EditOp, leaf_node: &dyn Fn(&mut Tape, &Leaf) -> u32) -> u32 {
            if let Some((&k, rest)) = path.split_first() {
                let child = t.nodes[i as usize].args()[k as usize];
                let c = rebuild(t, child, rest, op, leaf_node);
                let n = t.nodes[i as usize].with_arg(k as usize, c);
                return push(t, n);
            }
            match (op, t.nodes[i as usize].clone()) {
                (EditOp::ReplaceLeaf(_, to), _) => leaf_node(t, to),
                (EditOp::SwapFun(_, f), Node::Fun(_, a)) => push(t, Node::Fun(*f, a)),
                (EditOp::Power(_, 1), Node::Powi(a, _)) => a,
                (EditOp::Power(_, k), Node::Powi(a, _)) => push(t, Node::Powi(a, *k)),
                (EditOp::Power(_, k), _) => push(t, Node::Powi(i, *k)),
                _ => i,
            }
        }
        let s = e.summand;
        match &e.op {
            EditOp::Negate => Some(push(t, Node::Neg(s))),
            EditOp::Delete => None,
            EditOp::Scale(c) => {
                let l = push(t, Node::Lit(*c));
                Some(push(t, Node::Mul(l, s)))
            }
            EditOp::Param(mul, name, _) => {
                let p = leaf_node(t, &Leaf::Param(name.clone()));
                Some(push(t, if *mul { Node::Mul(s, p) } else { Node::Div(s, p) }))
            }
            EditOp::MulFun(f, l) => {
                let a = leaf_node(t, l);
                let fa = push(t, Node::Fun(*f, a));
                Some(push(t, Node::Mul(s, fa)))
            }
            EditOp::ReplaceLeaf(path, _) | EditOp::SwapFun(path, _) | EditOp::Power(path, _) => {
                Some(rebuild(t, s, path, &e.op, &leaf_node))
            }
            // The summand as it reads with the shared node edited (its other uses alike).
            EditOp::Global(op, _) => self.build_edit(t, &Edit { op: (**op).clone(), ..e.clone() }),
        }
    }

    /// The recording with `e` written into its equation, as a wrong transcription would have it:
    /// the edited summand is built from new nodes and the equation re-summed from its summands,
    /// so the edit is part of the terms the diagnosis sees (tests plant errors this way).
    pub fn planted(&self, e: &Edit) -> Recorded {
        let mut t = self.tape.clone();
        let s = e.summand;
        let new = self.build_edit(&mut t, e);
        // The equation re-summed: its summands in order, the edited one replaced.
        let mut acc: Option<u32> = None;
        for &(node, sign) in &self.summands[e.eq] {
            let term = if node == s { new } else { Some(node) };
            let Some(term) = term else { continue };
            acc = Some(match (acc, sign < 0.0) {
                (None, false) => term,
                (None, true) => push(&mut t, Node::Neg(term)),
                (Some(a), false) => push(&mut t, Node::Add(a, term)),
                (Some(a), true) => push(&mut t, Node::Sub(a, term)),
            });
        }
        let out = match acc {
            Some(a) => a,
            None => push(&mut t, Node::Lit(0.0)),
        };
        t.outputs[e.eq] = out;
        Recorded::new(self.kind, self.n, &self.order, t, self.params.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::forms::{At, Energy};
    use crate::model::sym::{render, trace, Lifted, Num, Sym};

    /// `-m (r'' - r th'^2) + g cos(th)` with m = 2: recorded as an explicit-kind tape.
    fn rec() -> Recorded {
        let tape = trace(|| {
            let m = Sym::leaf(Leaf::Param("m".into()), 2.0);
            let (r, th, thd, rdd) =
                (Sym::leaf(Leaf::Q(0), 0.5), Sym::leaf(Leaf::Q(1), 0.3), Sym::leaf(Leaf::Qd(1), -1.2), Sym::leaf(Leaf::Qdd(0), 0.0));
            vec![-m * (rdd - r * thd.powi(2)) + 9.81 * th.cos()]
        });
        Recorded::new(TermsKind::Coupled, 2, &[], tape, vec![("m".into(), 2.0)])
    }

    fn name(l: &Leaf) -> String {
        match l {
            Leaf::Q(0) => "r".into(),
            Leaf::Q(_) => "th".into(),
            Leaf::Qd(_) => "th'".into(),
            Leaf::Qdd(_) => "r''".into(),
            Leaf::Param(p) => p.clone(),
            _ => "?".into(),
        }
    }

    #[test]
    fn a_product_of_a_sum_is_split_into_its_summands() {
        let r = rec();
        let texts: Vec<String> = r.summands[0].iter().map(|(s, sign)| format!("{sign} {}", render(&r.tape.nodes, *s, &name))).collect();
        assert_eq!(texts, ["-1 m r''", "1 m r th'^2", "1 9.81 cos(th)"]);
        // The summands add up to the equation.
        let total: f64 = r.summands[0].iter().map(|(s, sign)| sign * r.tape.values[*s as usize]).sum();
        assert!((total - r.tape.values[r.tape.outputs[0] as usize]).abs() < 1e-12);
    }

    #[test]
    fn an_edit_evaluates_as_its_planted_recording_does() {
        let r = rec();
        let (s, sign) = r.summands[0][2];
        let e = Edit { eq: 0, summand: s, sign, op: EditOp::SwapFun(vec![1], Fun::Sin) };
        let planted = r.planted(&e);
        let mut v = vec![];
        let leaf = |l: &Leaf, own: f64| leaf_value(&r, 0.0, &[0.5, 0.3, 0.0, -1.2], &[], &[0.0, 0.0], l, own);
        r.tape.sweep(&|l| leaf(l, f64::NAN).max(if matches!(l, Leaf::Param(_)) { 2.0 } else { f64::MIN }), &mut v);
        let edited = e.output(&r, &v, &leaf);
        let want = -2.0 * (0.0 - 0.5 * 1.44) + 9.81 * 0.3f64.sin();
        assert!((edited - want).abs() < 1e-12, "{edited} {want}");
        assert!(planted.tape.values.len() > r.tape.values.len());
        let text = render(&planted.tape.nodes, planted.tape.outputs[0], &name);
        assert!(text.ends_with("9.81 sin(th)"), "{text}");
    }

    /// A cart (mass 2) with a pendulum; V depends on t so every Lagrange term is exercised.
    struct Cart;
    #[derive(serde::Deserialize, serde::Serialize)]
    struct Cp<C = f64> {
        m: C,
        l: C,
        g: C,
    }
    impl Energy for Cart {
        type Params<C> = Cp<C>;
        fn kinetic<N: Num>(&self, p: &Cp<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
        where
            f64: crate::model::sym::Lit<N::Const>,
        {
            qd[0] * qd[0] * (0.5 * (2.0 + p.m)) + qd[0] * qd[1] * q[1].cos() * (p.m * p.l) + qd[1] * qd[1] * (0.5 * p.m * p.l * p.l)
        }
        fn potential<N: Num>(&self, p: &Cp<N::Const>, t: N, q: &[N]) -> N
        where
            f64: crate::model::sym::Lit<N::Const>,
        {
            -(q[1].cos() * (p.m * p.g * p.l)) + q[0] * q[0] * t * 0.5
        }
        fn generalized_force<N: Num>(&self, _p: &Cp<N>, at: &At<N>, qf: &mut [N])
        where
            f64: crate::model::sym::Lit<N>,
        {
            qf[0] = at.u[0];
            qf[1] = at.qd[1] * -0.3;
        }
    }

    /// An energy's recording evaluates as the energy form does (Lagrange by hyper-dual sweeps of
    /// the tape), and an edit of V (its gravity term doubled) as the energy with g doubled.
    #[test]
    fn a_recorded_energy_gives_the_energy_forms_rates_and_edits_them() {
        use crate::model::bind::Form;
        let p = Cp { m: 0.7, l: 1.3, g: 9.81 };
        static ORDER: [Slot; 4] = [Slot::Pos(0), Slot::Pos(1), Slot::Vel(0), Slot::Vel(1)];
        let order = &ORDER;
        let (t, y, u) = (0.4, [0.3, 0.9, -0.2, 1.7], [0.6]);
        let form: Form<Cp> = Form::energy(Cart);
        let twin = form.twin().expect("an energy form brings its twin");
        let l = Lifted::of(&p).unwrap();
        let rec = Recorded::new(twin.kind(), 2, order, twin.trace(&l, 2, order, t, &y, &u).unwrap(), l.params());
        assert_eq!(rec.tape.outputs.len(), 4, "T, V, Q_x, Q_th");
        let f = form.bind(&p, 2, order);
        let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
        f.eval(t, &y, &u, &mut a).unwrap();
        Edited::new(&rec, None).eval(t, &y, &u, &mut b).unwrap();
        for i in 0..4 {
            assert!((a[i] - b[i]).abs() <= 1e-13 * (1.0 + a[i].abs()), "{a:?} vs {b:?}");
        }
        // V's first summand is the gravity term: doubled, it is the form with g doubled.
        let (s0, sign) = rec.summands[1][0];
        let e = Edit { eq: 1, summand: s0, sign, op: EditOp::Scale(2.0) };
        let p2 = Cp { g: 2.0 * 9.81, ..p };
        let f2 = Form::energy(Cart).bind(&p2, 2, order);
        f2.eval(t, &y, &u, &mut a).unwrap();
        Edited::new(&rec, Some(e.clone())).eval(t, &y, &u, &mut b).unwrap();
        for i in 0..4 {
            assert!((a[i] - b[i]).abs() <= 1e-12 * (1.0 + a[i].abs()), "{a:?} vs {b:?}");
        }
        // A planted recording carries the edit in its terms and evaluates the same.
        let planted = rec.planted(&e);
        Edited::new(&planted, None).eval(t, &y, &u, &mut a).unwrap();
        for i in 0..4 {
            assert!((a[i] - b[i]).abs() <= 1e-12 * (1.0 + a[i].abs()), "{a:?} vs {b:?}");
        }
    }

    /// An edit inside a shared sub-expression (a k both equations use): made locally it changes
    /// one equation; made at every use ([`EditOp::Global`]) it changes both, as editing the
    /// printed k would.
    #[test]
    fn a_global_edit_changes_every_equation_that_uses_the_shared_node() {
        let tape = trace(|| {
            let (a, b, c) =
                (Sym::leaf(Leaf::Param("a".into()), 0.3), Sym::leaf(Leaf::Param("b".into()), 0.7), Sym::leaf(Leaf::Param("c".into()), 2.0));
            let x = [Sym::leaf(Leaf::X(0), 0.5), Sym::leaf(Leaf::X(1), -1.5)];
            #[allow(clippy::eq_op)] // (a - a): the printed slip the edit repairs
            let k = (b - a) * (a - a) * c;
            vec![-(k * x[0]), -(k * x[1])]
        });
        let params = vec![("a".into(), 0.3), ("b".into(), 0.7), ("c".into(), 2.0)];
        let rec = Recorded::new(TermsKind::FirstOrder, 2, &[], tape, params);
        let (s0, sign) = rec.summands[0][0];
        // The path from summand 0 (k x0) to the first `a` of (a - a): k is operand 0, then
        // (b - a)(a - a) its operand 0, (a - a) operand 1, and `a` its operand 0.
        let path = vec![0, 0, 1, 0];
        assert_eq!(rec.tape.nodes[path_node(&rec.tape, s0, &path) as usize], Node::Leaf(Leaf::Param("a".into())));
        let op = EditOp::ReplaceLeaf(path, Leaf::Param("b".into()));
        let y = [0.5, -1.5];
        let k_fixed = (0.7 - 0.3) * (0.7 - 0.3) * 2.0;
        let mut dy = [0.0; 2];
        Edited::new(&rec, Some(Edit { eq: 0, summand: s0, sign, op: op.clone() })).eval(0.0, &y, &[], &mut dy).unwrap();
        assert!((dy[0] + k_fixed * 0.5).abs() < 1e-15 && dy[1] == 0.0, "{dy:?}");
        // At every use of k: depth 1 is k itself (the summand -k x0 is depth 0, used once).
        let global = Edit { eq: 0, summand: s0, sign, op: EditOp::Global(Box::new(op), 1) };
        Edited::new(&rec, Some(global)).eval(0.0, &y, &[], &mut dy).unwrap();
        assert!((dy[0] + k_fixed * 0.5).abs() < 1e-15 && (dy[1] - k_fixed * 1.5).abs() < 1e-15, "{dy:?}");
    }
}
