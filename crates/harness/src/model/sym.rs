//! The terms of a printed stage: a number type the forms are written over, and a recording
//! implementation of it whose leaves are named.
//!
//! A form written over [`Num`] (`fn state<N: Num>(p: &Params<N>, t: N, x: &[N], ..) where
//! f64: Lit<N>`) runs twice: as `f64` on the hot path (the same machine code as before, so the
//! same figures), and as [`Sym`], which records every operation on a tape ([`trace`]). The
//! tape's leaves are the state components and their derivatives, inputs, time, parameters by
//! their data-file names ([`lift`]) and numeric literals; every value the form derives from
//! parameters (lab 1's k, lab 5's `process`) is recorded as the expression it is computed by.
//!
//! A tape is a straight-line program in evaluation order: sweeping it with other leaf values
//! ([`Tape::sweep`]) evaluates the same expressions elsewhere, as long as no comparison of
//! the form (a code branch) would have gone the other way, which the diagnosis checks
//! against the `f64` form at every sample before it uses a tape.

use num_dual::DualNum;
use serde::de::{self, Deserialize, Deserializer};
use serde::Serialize;
use std::cell::RefCell;
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// The number type a traceable form is written over: `f64`, or [`Sym`] to record it.
pub trait Num:
    Copy
    + Debug
    + Send
    + Sync
    + 'static
    + From<f64>
    + PartialOrd
    + PartialOrd<f64>
    + PartialEq<f64>
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
    + Add<<Self as Num>::Const, Output = Self>
    + Sub<<Self as Num>::Const, Output = Self>
    + Mul<<Self as Num>::Const, Output = Self>
    + Div<<Self as Num>::Const, Output = Self>
{
    /// The number type of the parameters an energy or closed form reads at this number: the
    /// number itself (`f64`, and [`Sym`], whose parameters are named leaves), or `f64` for
    /// the dual numbers the harness differentiates with (parameters are constants there, so
    /// the hot path multiplies by plain `f64`s as it did before the forms were generic).
    type Const: Num<Const = Self::Const>;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    fn tan(self) -> Self;
    fn asin(self) -> Self;
    fn acos(self) -> Self;
    fn atan(self) -> Self;
    fn atan2(self, x: Self) -> Self;
    fn sqrt(self) -> Self;
    fn exp(self) -> Self;
    fn ln(self) -> Self;
    fn abs(self) -> Self;
    fn signum(self) -> Self;
    fn powi(self, n: i32) -> Self;
    fn powf(self, e: f64) -> Self;
    fn tanh(self) -> Self;
    /// The value as `f64` (a recorded number's value at the traced point).
    fn value(self) -> f64;
    /// Engine reading `i` (a quantity channel) of value `v`, as this number: `v` itself, or a
    /// named leaf when recording ([`crate::model::quantity::Window::get`]).
    fn channel(_i: usize, v: f64) -> Self {
        Self::from(v)
    }
    fn max(self, other: Self) -> Self {
        if self.value() >= other.value() {
            self
        } else {
            other
        }
    }
    fn min(self, other: Self) -> Self {
        if self.value() <= other.value() {
            self
        } else {
            other
        }
    }
}

/// Literals on the left of an operator (`2.0 * x`): a bound a form states once,
/// `where f64: Lit<N>`, since a trait cannot require it of `f64` for its implementors.
pub trait Lit<N>: Mul<N, Output = N> + Add<N, Output = N> + Sub<N, Output = N> + Div<N, Output = N> + Copy {}
impl<N> Lit<N> for f64 where f64: Mul<N, Output = N> + Add<N, Output = N> + Sub<N, Output = N> + Div<N, Output = N> {}

impl Num for f64 {
    type Const = f64;
    fn sin(self) -> f64 {
        f64::sin(self)
    }
    fn cos(self) -> f64 {
        f64::cos(self)
    }
    fn tan(self) -> f64 {
        f64::tan(self)
    }
    fn asin(self) -> f64 {
        f64::asin(self)
    }
    fn acos(self) -> f64 {
        f64::acos(self)
    }
    fn atan(self) -> f64 {
        f64::atan(self)
    }
    fn atan2(self, x: f64) -> f64 {
        f64::atan2(self, x)
    }
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    fn exp(self) -> f64 {
        f64::exp(self)
    }
    fn ln(self) -> f64 {
        f64::ln(self)
    }
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    fn signum(self) -> f64 {
        f64::signum(self)
    }
    fn powi(self, n: i32) -> f64 {
        f64::powi(self, n)
    }
    fn powf(self, e: f64) -> f64 {
        f64::powf(self, e)
    }
    fn tanh(self) -> f64 {
        f64::tanh(self)
    }
    fn value(self) -> f64 {
        self
    }
    fn max(self, o: f64) -> f64 {
        f64::max(self, o)
    }
    fn min(self, o: f64) -> f64 {
        f64::min(self, o)
    }
}

/// The dual numbers the harness differentiates energy and closed forms with: parameters stay
/// `f64` ([`Num::Const`]), and constants go on the right of a product (`x * 2.0`: num-dual
/// offers `D * f64`, not `f64 * D`).
macro_rules! dual_num {
    ($t:ty) => {
        impl Num for $t {
            type Const = f64;
            fn sin(self) -> Self {
                DualNum::sin(&self)
            }
            fn cos(self) -> Self {
                DualNum::cos(&self)
            }
            fn tan(self) -> Self {
                DualNum::tan(&self)
            }
            fn asin(self) -> Self {
                DualNum::asin(&self)
            }
            fn acos(self) -> Self {
                DualNum::acos(&self)
            }
            fn atan(self) -> Self {
                DualNum::atan(&self)
            }
            fn atan2(self, x: Self) -> Self {
                DualNum::atan2(&self, x)
            }
            fn sqrt(self) -> Self {
                DualNum::sqrt(&self)
            }
            fn exp(self) -> Self {
                DualNum::exp(&self)
            }
            fn ln(self) -> Self {
                DualNum::ln(&self)
            }
            fn abs(self) -> Self {
                num_traits::Signed::abs(&self)
            }
            fn signum(self) -> Self {
                num_traits::Signed::signum(&self)
            }
            fn powi(self, n: i32) -> Self {
                DualNum::powi(&self, n)
            }
            fn powf(self, e: f64) -> Self {
                DualNum::powf(&self, e)
            }
            fn tanh(self) -> Self {
                DualNum::tanh(&self)
            }
            fn value(self) -> f64 {
                self.re
            }
        }
    };
}
dual_num!(num_dual::Dual64);
dual_num!(num_dual::HyperDual64);

/// A named leaf of a stage's expressions.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Leaf {
    T,
    /// Coordinate i, its rate and its acceleration (second-order forms).
    Q(usize),
    Qd(usize),
    Qdd(usize),
    /// State component i and its rate (state and first-order forms).
    X(usize),
    Dx(usize),
    U(usize),
    /// A parameter by its data-file name.
    Param(String),
    /// State component i's initial value (closed forms: x(t) from x(0)).
    X0(usize),
    /// Raw engine reading (quantity channel) i at the current point (quantity formulas).
    Ch(usize),
}

impl Leaf {
    /// Leaves one may stand for another in a `replace_leaf` edit.
    pub fn same_kind(&self, o: &Leaf) -> bool {
        std::mem::discriminant(self) == std::mem::discriminant(o)
    }
}

/// A function of one argument.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Fun {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Sqrt,
    Exp,
    Ln,
    Abs,
    Signum,
    Tanh,
}

impl Fun {
    /// The function at `a`: an `f64`, or a dual number (an edited energy is differentiated).
    pub fn apply<N: Num>(self, a: N) -> N {
        match self {
            Fun::Sin => a.sin(),
            Fun::Cos => a.cos(),
            Fun::Tan => a.tan(),
            Fun::Asin => a.asin(),
            Fun::Acos => a.acos(),
            Fun::Atan => a.atan(),
            Fun::Sqrt => a.sqrt(),
            Fun::Exp => a.exp(),
            Fun::Ln => a.ln(),
            Fun::Abs => a.abs(),
            Fun::Signum => a.signum(),
            Fun::Tanh => a.tanh(),
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Fun::Sin => "sin",
            Fun::Cos => "cos",
            Fun::Tan => "tan",
            Fun::Asin => "asin",
            Fun::Acos => "acos",
            Fun::Atan => "atan",
            Fun::Sqrt => "sqrt",
            Fun::Exp => "exp",
            Fun::Ln => "ln",
            Fun::Abs => "abs",
            Fun::Signum => "sign",
            Fun::Tanh => "tanh",
        }
    }
}

/// One recorded operation; operands are earlier node indices.
#[derive(Debug, Clone, PartialEq)]
pub enum Node {
    Lit(f64),
    Leaf(Leaf),
    Add(u32, u32),
    Sub(u32, u32),
    Mul(u32, u32),
    Div(u32, u32),
    Neg(u32),
    Powi(u32, i32),
    Powf(u32, f64),
    Atan2(u32, u32),
    Fun(Fun, u32),
}

impl Node {
    /// The node's value from its operands' values (`f64`, or dual numbers: a tape swept to
    /// differentiate what it recorded).
    pub fn eval<N: Num>(&self, v: &[N], leaf: &dyn Fn(&Leaf) -> N) -> N {
        let g = |i: &u32| v[*i as usize];
        match self {
            Node::Lit(x) => N::from(*x),
            Node::Leaf(l) => leaf(l),
            Node::Add(a, b) => g(a) + g(b),
            Node::Sub(a, b) => g(a) - g(b),
            Node::Mul(a, b) => g(a) * g(b),
            Node::Div(a, b) => g(a) / g(b),
            Node::Neg(a) => -g(a),
            Node::Powi(a, n) => g(a).powi(*n),
            Node::Powf(a, e) => g(a).powf(*e),
            Node::Atan2(a, b) => g(a).atan2(g(b)),
            Node::Fun(f, a) => f.apply(g(a)),
        }
    }
    /// The operands.
    pub fn args(&self) -> Vec<u32> {
        match self {
            Node::Lit(_) | Node::Leaf(_) => vec![],
            Node::Add(a, b) | Node::Sub(a, b) | Node::Mul(a, b) | Node::Div(a, b) | Node::Atan2(a, b) => vec![*a, *b],
            Node::Neg(a) | Node::Powi(a, _) | Node::Powf(a, _) | Node::Fun(_, a) => vec![*a],
        }
    }
    /// The node with its operand at position `k` replaced.
    pub fn with_arg(&self, k: usize, to: u32) -> Node {
        let mut n = self.clone();
        match &mut n {
            Node::Add(a, b) | Node::Sub(a, b) | Node::Mul(a, b) | Node::Div(a, b) | Node::Atan2(a, b) => {
                if k == 0 {
                    *a = to
                } else {
                    *b = to
                }
            }
            Node::Neg(a) | Node::Powi(a, _) | Node::Powf(a, _) | Node::Fun(_, a) => *a = to,
            Node::Lit(_) | Node::Leaf(_) => {}
        }
        n
    }
}

/// A recorded program: nodes in evaluation order, their values at the traced point, and the
/// form's outputs.
#[derive(Debug, Clone, Default)]
pub struct Tape {
    pub nodes: Vec<Node>,
    pub values: Vec<f64>,
    /// The form's outputs (one per equation or component), as node indices.
    pub outputs: Vec<u32>,
}

thread_local! {
    static TAPE: RefCell<Option<Tape>> = const { RefCell::new(None) };
}

/// A recorded number: an index into the tape being traced on this thread.
#[derive(Debug, Clone, Copy)]
pub struct Sym {
    id: u32,
    value: f64,
}

impl Sym {
    fn push(node: Node, value: f64) -> Sym {
        TAPE.with(|t| {
            let mut t = t.borrow_mut();
            let t = t.as_mut().expect("a Sym is only made inside xval::model::sym::trace");
            t.nodes.push(node);
            t.values.push(value);
            Sym { id: (t.nodes.len() - 1) as u32, value }
        })
    }
    /// A named leaf with its value at the traced point.
    pub fn leaf(l: Leaf, value: f64) -> Sym {
        Sym::push(Node::Leaf(l), value)
    }
    pub fn id(self) -> u32 {
        self.id
    }
    fn un(self, f: Fun) -> Sym {
        Sym::push(Node::Fun(f, self.id), f.apply(self.value))
    }
}

/// Runs `f` with a fresh tape on this thread and returns it with `f`'s outputs.
pub fn trace(f: impl FnOnce() -> Vec<Sym>) -> Tape {
    TAPE.with(|t| *t.borrow_mut() = Some(Tape::default()));
    // The tape is taken back even if the form panics, so a later trace starts clean.
    struct Take;
    impl Drop for Take {
        fn drop(&mut self) {
            TAPE.with(|t| t.borrow_mut().take());
        }
    }
    let guard = Take;
    let outs = f();
    let mut tape = TAPE.with(|t| t.borrow_mut().take()).expect("tape set above");
    drop(guard);
    tape.outputs = outs.iter().map(|s| s.id).collect();
    tape
}

impl From<f64> for Sym {
    fn from(x: f64) -> Sym {
        Sym::push(Node::Lit(x), x)
    }
}

macro_rules! binop {
    ($tr:ident, $m:ident, $node:ident, $op:tt, $atr:ident, $am:ident) => {
        impl $tr for Sym {
            type Output = Sym;
            fn $m(self, o: Sym) -> Sym {
                Sym::push(Node::$node(self.id, o.id), self.value $op o.value)
            }
        }
        impl $tr<f64> for Sym {
            type Output = Sym;
            fn $m(self, o: f64) -> Sym {
                let o = Sym::from(o);
                Sym::push(Node::$node(self.id, o.id), self.value $op o.value)
            }
        }
        impl $tr<Sym> for f64 {
            type Output = Sym;
            fn $m(self, o: Sym) -> Sym {
                let s = Sym::from(self);
                Sym::push(Node::$node(s.id, o.id), s.value $op o.value)
            }
        }
        impl $atr for Sym {
            fn $am(&mut self, o: Sym) {
                *self = *self $op o;
            }
        }
    };
}
binop!(Add, add, Add, +, AddAssign, add_assign);
binop!(Sub, sub, Sub, -, SubAssign, sub_assign);
binop!(Mul, mul, Mul, *, MulAssign, mul_assign);
binop!(Div, div, Div, /, DivAssign, div_assign);

impl Neg for Sym {
    type Output = Sym;
    fn neg(self) -> Sym {
        Sym::push(Node::Neg(self.id), -self.value)
    }
}

// Comparisons read the value at the traced point: a branch records the side it took.
impl PartialEq for Sym {
    fn eq(&self, o: &Sym) -> bool {
        self.value == o.value
    }
}
impl PartialEq<f64> for Sym {
    fn eq(&self, o: &f64) -> bool {
        self.value == *o
    }
}
impl PartialOrd for Sym {
    fn partial_cmp(&self, o: &Sym) -> Option<std::cmp::Ordering> {
        self.value.partial_cmp(&o.value)
    }
}
impl PartialOrd<f64> for Sym {
    fn partial_cmp(&self, o: &f64) -> Option<std::cmp::Ordering> {
        self.value.partial_cmp(o)
    }
}

impl Num for Sym {
    type Const = Sym;
    fn sin(self) -> Sym {
        self.un(Fun::Sin)
    }
    fn cos(self) -> Sym {
        self.un(Fun::Cos)
    }
    fn tan(self) -> Sym {
        self.un(Fun::Tan)
    }
    fn asin(self) -> Sym {
        self.un(Fun::Asin)
    }
    fn acos(self) -> Sym {
        self.un(Fun::Acos)
    }
    fn atan(self) -> Sym {
        self.un(Fun::Atan)
    }
    fn atan2(self, x: Sym) -> Sym {
        Sym::push(Node::Atan2(self.id, x.id), self.value.atan2(x.value))
    }
    fn sqrt(self) -> Sym {
        self.un(Fun::Sqrt)
    }
    fn exp(self) -> Sym {
        self.un(Fun::Exp)
    }
    fn ln(self) -> Sym {
        self.un(Fun::Ln)
    }
    fn abs(self) -> Sym {
        self.un(Fun::Abs)
    }
    fn signum(self) -> Sym {
        self.un(Fun::Signum)
    }
    fn tanh(self) -> Sym {
        self.un(Fun::Tanh)
    }
    fn powi(self, n: i32) -> Sym {
        Sym::push(Node::Powi(self.id, n), self.value.powi(n))
    }
    fn powf(self, e: f64) -> Sym {
        Sym::push(Node::Powf(self.id, e), self.value.powf(e))
    }
    fn value(self) -> f64 {
        self.value
    }
    fn channel(i: usize, v: f64) -> Sym {
        Sym::leaf(Leaf::Ch(i), v)
    }
}

/// A parameter leaf is deserialized from `[name, value]` ([`lift`] writes those).
impl<'de> Deserialize<'de> for Sym {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Sym, D::Error> {
        let (name, value) = <(String, f64)>::deserialize(d).map_err(de::Error::custom)?;
        Ok(Sym::leaf(Leaf::Param(name), value))
    }
}

/// A parameter set's numbers by their data-file names (`a`, `b.c`, `d[1]`), as `lift` reads
/// them: made once per parameter set.
#[derive(Debug, Clone)]
pub struct Lifted(serde_json::Value);

impl Lifted {
    pub fn of<P: Serialize>(p: &P) -> Result<Lifted, String> {
        let mut v = serde_json::to_value(p).map_err(|e| format!("parameters do not serialize: {e}"))?;
        name_numbers(&mut v, "");
        Ok(Lifted(v))
    }
    /// Every named number, for `multiply_param` and `replace_leaf`.
    pub fn params(&self) -> Vec<(String, f64)> {
        let mut out = vec![];
        collect(&self.0, &mut out);
        out
    }
}

fn name_numbers(v: &mut serde_json::Value, path: &str) {
    use serde_json::Value;
    match v {
        Value::Number(n) => {
            let x = n.as_f64().unwrap_or(f64::NAN);
            *v = serde_json::json!([path, x]);
        }
        Value::Array(a) => a.iter_mut().enumerate().for_each(|(i, e)| name_numbers(e, &format!("{path}[{i}]"))),
        Value::Object(m) => m.iter_mut().for_each(|(k, e)| {
            let p = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
            name_numbers(e, &p)
        }),
        _ => {}
    }
}

fn collect(v: &serde_json::Value, out: &mut Vec<(String, f64)>) {
    use serde_json::Value;
    match v {
        Value::Array(a) if a.len() == 2 && a[0].is_string() && a[1].is_number() => {
            out.push((a[0].as_str().unwrap_or_default().to_string(), a[1].as_f64().unwrap_or(f64::NAN)))
        }
        Value::Array(a) => a.iter().for_each(|e| collect(e, out)),
        Value::Object(m) => m.values().for_each(|e| collect(e, out)),
        _ => {}
    }
}

/// The parameter set with every number a named leaf on the current tape (inside [`trace`]).
pub fn lift<PV: for<'de> Deserialize<'de>>(l: &Lifted) -> Result<PV, String> {
    PV::deserialize(&l.0).map_err(|e| format!("parameters do not lift to named leaves: {e}"))
}

/// Renders node `i` of a tape as an expression, leaves named by `name`.
pub fn render(nodes: &[Node], i: u32, name: &dyn Fn(&Leaf) -> String) -> String {
    render_p(nodes, i, name, 0)
}

fn lit(x: f64) -> String {
    if x == x.trunc() && x.abs() < 1e6 {
        return format!("{}", x as i64);
    }
    // A simple multiple of pi (2 pi, pi/4) reads as the source wrote it.
    let r = x / std::f64::consts::PI;
    if let Some((p, q)) = (1..=12i64).find_map(|q| {
        let p = (r * q as f64).round();
        (p != 0.0 && (r * q as f64 - p).abs() <= 1e-12 * (r * q as f64).abs()).then_some((p as i64, q))
    }) {
        let num = match p {
            1 => "pi".to_string(),
            -1 => "-pi".to_string(),
            p => format!("{p} pi"),
        };
        return if q == 1 { num } else { format!("{num}/{q}") };
    }
    format!("{x:.6}").trim_end_matches('0').to_string()
}

/// Node `i` with one factor `f` taken out of its product chain (`m L th''` less `L` is
/// `m th''`), built into `t`; `None` where `f` is not a factor of it. With `denominator`, the
/// factor is taken out of a quotient's divisor instead (`x/L` times `L` is `x`).
pub fn without_factor(t: &mut Tape, i: u32, f: &Node, denominator: bool) -> Option<u32> {
    let node = t.nodes[i as usize].clone();
    let push = |t: &mut Tape, n: Node| {
        t.nodes.push(n);
        t.values.push(f64::NAN);
        (t.nodes.len() - 1) as u32
    };
    match node {
        Node::Neg(a) => without_factor(t, a, f, denominator).map(|a| push(t, Node::Neg(a))),
        Node::Div(a, b) if denominator => match &t.nodes[b as usize] == f {
            true => Some(a),
            false => without_factor(t, b, f, false).map(|b| push(t, Node::Div(a, b))),
        },
        Node::Div(a, b) => without_factor(t, a, f, false).map(|a| push(t, Node::Div(a, b))),
        Node::Mul(a, b) if !denominator => {
            if &t.nodes[a as usize] == f {
                Some(b)
            } else if &t.nodes[b as usize] == f {
                Some(a)
            } else if let Some(a2) = without_factor(t, a, f, false) {
                Some(push(t, Node::Mul(a2, b)))
            } else {
                without_factor(t, b, f, false).map(|b2| push(t, Node::Mul(a, b2)))
            }
        }
        Node::Mul(a, b) => without_factor(t, a, f, true)
            .map(|a2| push(t, Node::Mul(a2, b)))
            .or_else(|| without_factor(t, b, f, true).map(|b2| push(t, Node::Mul(a, b2)))),
        _ => None,
    }
}

/// `prec`: 0 sum context, 1 product, 2 power/unary operand.
fn render_p(nodes: &[Node], i: u32, name: &dyn Fn(&Leaf) -> String, prec: u8) -> String {
    let r = |j: &u32, p: u8| render_p(nodes, *j, name, p);
    let wrap = |s: String, mine: u8| if mine < prec { format!("({s})") } else { s };
    match &nodes[i as usize] {
        Node::Lit(x) if *x < 0.0 => wrap(lit(*x), 0),
        Node::Lit(x) => lit(*x),
        Node::Leaf(l) => name(l),
        Node::Add(a, b) => {
            let rb = r(b, 0);
            let s = match rb.strip_prefix('-') {
                Some(rest) if !matches!(nodes[*b as usize], Node::Add(..) | Node::Sub(..)) => format!("{} - {rest}", r(a, 0)),
                _ => format!("{} + {}", r(a, 0), r(b, 1)),
            };
            wrap(s, 0)
        }
        Node::Sub(a, b) => wrap(format!("{} - {}", r(a, 0), r(b, 1)), 0),
        // A negative literal leads a product without parentheses: `-2 x`.
        // A product's right factor that is itself a product needs no parentheses.
        Node::Mul(a, b) => {
            let pb = match nodes[*b as usize] {
                Node::Mul(c, _) if !matches!(nodes[c as usize], Node::Lit(x) if x < 0.0) => 1,
                _ => 2,
            };
            match nodes[*a as usize] {
                Node::Lit(x) if x < 0.0 => wrap(format!("{} {}", lit(x), r(b, pb)), 1),
                _ => wrap(format!("{} {}", r(a, 1), r(b, pb)), 1),
            }
        }
        Node::Div(a, b) => wrap(format!("{}/{}", r(a, 1), r(b, 2)), 1),
        Node::Neg(a) => wrap(format!("-{}", r(a, 1)), 0),
        Node::Powi(a, n) => format!("{}^{n}", r(a, 3)),
        Node::Powf(a, e) => format!("{}^{}", r(a, 3), lit(*e)),
        Node::Atan2(a, b) => format!("atan2({}, {})", r(a, 0), r(b, 0)),
        Node::Fun(f, a) => format!("{}({})", f.name(), r(a, 0)),
    }
}

impl Tape {
    /// Re-evaluates every node with the given leaf values (the straight-line program the trace
    /// recorded), into `out` (resized once; no allocation when reused).
    pub fn sweep(&self, leaf: &dyn Fn(&Leaf) -> f64, out: &mut Vec<f64>) {
        out.clear();
        for n in &self.nodes {
            let v = n.eval(out, leaf);
            out.push(v);
        }
    }
    /// The number of nodes node `i` depends on (itself included): a term's size.
    pub fn size(&self, i: u32) -> usize {
        let mut seen = vec![false; self.nodes.len()];
        let mut stack = vec![i];
        let mut n = 0;
        while let Some(j) = stack.pop() {
            if std::mem::replace(&mut seen[j as usize], true) {
                continue;
            }
            n += 1;
            stack.extend(self.nodes[j as usize].args());
        }
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f<N: Num>(k: N, x: &[N]) -> N
    where
        f64: Lit<N>,
    {
        -2.0 * x[0] * x[1].powi(2) + k * x[0].cos() - x[1] / k
    }

    #[test]
    fn a_traced_form_has_the_f64_value_and_sweeps_elsewhere() {
        let want = f(3.0, &[0.5, 2.0]);
        let tape = trace(|| {
            let k = Sym::leaf(Leaf::Param("k".into()), 3.0);
            let x = [Sym::leaf(Leaf::X(0), 0.5), Sym::leaf(Leaf::X(1), 2.0)];
            vec![f(k, &x)]
        });
        assert_eq!(tape.values[tape.outputs[0] as usize], want);
        let mut v = vec![];
        tape.sweep(
            &|l| match l {
                Leaf::X(0) => 0.25,
                Leaf::X(1) => -1.0,
                _ => 3.0,
            },
            &mut v,
        );
        assert_eq!(v[tape.outputs[0] as usize], f(3.0, &[0.25, -1.0]));
        let name = |l: &Leaf| match l {
            Leaf::X(i) => format!("x{}", i + 1),
            Leaf::Param(p) => p.clone(),
            _ => "?".into(),
        };
        assert_eq!(render(&tape.nodes, tape.outputs[0], &name), "-2 x1 x2^2 + k cos(x1) - x2/k");
    }

    #[derive(Serialize, serde::Deserialize)]
    struct P<N = f64> {
        m: N,
        arm: [N; 2],
    }

    #[test]
    fn parameters_lift_to_leaves_named_as_in_the_data_file() {
        let l = Lifted::of(&P { m: 2.0, arm: [0.5, 0.25] }).unwrap();
        assert_eq!(l.params(), vec![("arm[0]".into(), 0.5), ("arm[1]".into(), 0.25), ("m".into(), 2.0)]);
        let tape = trace(|| {
            let p: P<Sym> = lift(&l).unwrap();
            vec![p.m * p.arm[1]]
        });
        assert!(tape.nodes.contains(&Node::Leaf(Leaf::Param("m".into()))));
        assert_eq!(tape.values[tape.outputs[0] as usize], 0.5);
    }
}
