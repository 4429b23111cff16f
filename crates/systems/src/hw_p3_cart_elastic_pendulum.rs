//! `hw_p3_cart_elastic_pendulum`: a cart of mass M on a wall spring k, carrying a hanging spring
//! pendulum (point mass m on a massless spring kp of free length l0, pinned at O on the cart),
//! pushed by F(t) (notes §3.1.3, lines 4705–5246, and §3.2.4, lines 7269–7842; spec
//! `hw_p3_cart_elastic_pendulum.md`).
//!
//! Coordinates: x, the cart's displacement from the relaxed wall spring; th, the angle of the
//! line O–m from the downward vertical, positive toward +x; r, the distance O to m (mass at
//! (x + r sin th, -r cos th)). The notes' state is x1 = x, x2 = th, x3 = r, x4 = x', x5 = th',
//! x6 = r'. Stage prefixes: `newton.*` the first HW set, `lagrange.*` the second.
//!
//! The Newton set's cart equation (1) (4808) prints the spring's pull on the cart as
//! `- kp (r - l0) sin th`. The spring, stretched, pulls O toward the mass, which sits on the +x
//! side for sin th > 0, so the pull on the cart is `+ kp (r - l0) sin th`; eqs. (2), (3) for the
//! mass are right. Every decoupled form substitutes (1A), so the sign error reaches all three
//! rows of both sets' explicit and state forms: the second set's own Lagrange equations (1)–(3)
//! are right (they decouple to M x'' = F - k x + kp (r - l0) sin th), but it prints the first
//! set's decoupled rows instead of decoupling them. `project` is the suite's own Lagrangian.

use serde::Deserialize;
use xval::edit;
use xval::{form, At, Coord, Energy, Form, HarnessError, Input, JointKind, Layout, Lit, Num, Slot, Stage, System};

pub struct HwP3;
pub static SYSTEM: HwP3 = HwP3;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct Params<N = f64> {
    /// Cart mass [kg].
    pub M: N,
    /// Pendulum point mass [kg].
    pub m: N,
    /// Wall spring stiffness [N/m].
    pub k: N,
    /// Pendulum spring stiffness [N/m].
    pub kp: N,
    /// Pendulum spring free length [m].
    pub l0: N,
    pub g: N,
}

static COORDS: [Coord; 3] = [
    Coord { name: "x", joint: "x", kind: JointKind::Slide, unit: "m", axis: [1.0, 0.0, 0.0] },
    Coord { name: "th", joint: "th", kind: JointKind::Hinge, unit: "rad", axis: [0.0, -1.0, 0.0] },
    Coord { name: "r", joint: "r", kind: JointKind::Slide, unit: "m", axis: [0.0, 0.0, -1.0] },
];
/// x1 = x, x2 = th, x3 = r, x4 = x', x5 = th', x6 = r' (5064–5095, 7660–7691).
static STATE: [Slot; 6] = [Slot::Pos(0), Slot::Pos(1), Slot::Pos(2), Slot::Vel(0), Slot::Vel(1), Slot::Vel(2)];
static INPUTS: [Input; 1] = [Input { name: "F", actuator: "F" }];

impl System for HwP3 {
    type Params = Params;
    const ID: &'static str = "hw_p3_cart_elastic_pendulum";
    const TITLE: &'static str = "Spring-restrained cart with a hanging spring pendulum (HW 1 problem 3, HW 2 problem 3)";
    const LAYOUT: Layout = Layout::coords(&COORDS, &STATE).inputs(&INPUTS);
    // M and m divide every printed stage (r divides th'' and is a state, kept positive by
    // the runs); l0 > 0 is the physical free length.
    const POSITIVE: &'static [&'static str] = &["M", "m", "l0"];
    fn configure_model(&self, p: &Params, m: &mut mujoco::Model) -> Result<(), HarnessError> {
        edit::body_mass(m, "cart", p.M)?;
        edit::body_mass(m, "bob", p.m)?;
        edit::joint_spring(m, "x", p.k, 0.0)?;
        edit::joint_spring(m, "r", p.kp, p.l0)?;
        edit::gravity(m, p.g);
        Ok(())
    }
    fn stages(&self) -> Vec<Stage<Params>> {
        vec![
            Stage::printed(
                "newton.coupled",
                "4799-4879 (1, 2, 3 at 4808-4835)",
                "Newton's laws on the cart and on the mass (radial and th directions), eqs. (1)-(3)",
                form!(Coupled, newton_coupled),
            ),
            Stage::printed(
                "newton.explicit",
                "4880-5058 (final EQM at 4993-5058)",
                "\"Decouple the ODE's\": (1A) substituted into (2A), (3A)",
                form!(Explicit, newton_explicit),
            ),
            Stage::printed(
                "newton.state",
                "5060-5246 (rows at 5208-5244)",
                "the state-space form in the state variables x1..x6",
                form!(State, newton_state),
            ),
            Stage::printed(
                "lagrange.energy",
                "7347-7437, 7467-7471, 7526, 7572",
                "T, V and Qx = F, Qr = Qth = 0 of the second HW set",
                Form::energy(LagrangeEnergy),
            ),
            Stage::printed(
                "lagrange.coupled",
                "7439-7588 (1, 2, 3)",
                "Lagrange's equations as printed, (1), (2) and (3)",
                form!(Coupled, lagrange_coupled),
            ),
            Stage::printed(
                "lagrange.explicit",
                "7590-7654",
                "the decoupled equations printed after \"we need to decouple the above equations\"",
                form!(Explicit, lagrange_explicit),
            ),
            Stage::printed(
                "lagrange.state",
                "7656-7842 (rows at 7804-7840)",
                "the first-order form in the state variables x1..x6",
                form!(State, lagrange_state),
            ),
            Stage::project(
                "project",
                "4709-4797, 6269-6281 (coordinates and figure labels)",
                "the suite's own Lagrangian from the two masses' Cartesian positions",
                Form::energy(ProjectEnergy),
            ),
        ]
    }
}

/// The three force balances as printed; note `- kp (r - l0) sin th` in (1):
/// ```text
/// F(t) - k x - kp (r - l0) sin th = M x''                                  (1)  4808
/// m g cos th - kp (r - l0) = m (r'' + x'' sin th - th'^2 r)                (2)  4820-4826
/// -m g sin th = m (th'' r + 2 r' th' + x'' cos th)                          (3)  4835
/// ```
/// "Now we simplify them" (4837) gives (1A)–(3A) (4839–4879), the same equations divided by
/// M, m and m r:
/// ```text
/// x''  = F(t)/M - (k/M) x - (kp/M) (r - l0) sin th                         (1A)
/// r''  = g cos th - (kp/m) (r - l0) - x'' sin th + th'^2 r                  (2A)
/// th'' = -(g/r) sin th - (2 r'/r) th' - (x''/r) cos th                      (3A)
/// ```
/// Residuals in the coordinates' order (x, th, r): (1), (3), (2).
fn newton_coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], res: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, k, kp, l0, g) = (p.M, p.m, p.k, p.kp, p.l0, p.g);
    let (x, th, r, f) = (s.q[0], s.q[1], s.q[2], s.u[0]);
    let (thd, rd) = (s.qd[1], s.qd[2]);
    let (xdd, thdd, rdd) = (qdd[0], qdd[1], qdd[2]);
    res[0] = f - k * x - kp * (r - l0) * th.sin() - mm * xdd;
    res[1] = -m * g * th.sin() - m * (thdd * r + 2.0 * rd * thd + xdd * th.cos());
    res[2] = m * g * th.cos() - kp * (r - l0) - m * (rdd + xdd * th.sin() - thd.powi(2) * r);
}

/// "Therefore, the final EQM are" (4993):
/// ```text
/// x''  = F(t)/M - (k/M) x - (kp/M) (r - l0) sin th                                                         4995-5009
/// r''  = g cos th - (kp/m) (r - l0) - (F(t)/M) sin th + (k/M) x sin th + (kp/M) (r - l0) sin^2 th + th'^2 r  5011-5032
/// th'' = -(g/r) sin th - (2 r'/r) th' - (F(t)/(r M)) cos th + (k/(r M)) x cos th
///        + (kp/(r M)) (r - l0) sin th cos th                                                                5034-5058
/// ```
fn newton_explicit<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    explicit_rows(p, s, qdd);
}

/// The decoupled rows both sets print (4995–5058 and 7592–7654, identical), in the
/// coordinates' order (x'', th'', r'').
fn explicit_rows<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, k, kp, l0, g) = (p.M, p.m, p.k, p.kp, p.l0, p.g);
    let (x, th, r, f) = (s.q[0], s.q[1], s.q[2], s.u[0]);
    let (thd, rd) = (s.qd[1], s.qd[2]);
    let (sn, cs) = (th.sin(), th.cos());
    qdd[0] = f / mm - (k / mm) * x - (kp / mm) * (r - l0) * sn;
    qdd[2] = g * cs - (kp / m) * (r - l0) - (f / mm) * sn + (k / mm) * x * sn + (kp / mm) * (r - l0) * sn.powi(2) + thd.powi(2) * r;
    qdd[1] = -(g / r) * sn - (2.0 * rd / r) * thd - (f / (r * mm)) * cs + (k / (r * mm)) * x * cs + (kp / (r * mm)) * (r - l0) * sn * cs;
}

/// The state-variable rows as printed (5184–5246; the last term of x6' is raw `x25x3`, 5244,
/// read as x5^2 x3):
/// ```text
/// x1' = x4
/// x2' = x5
/// x3' = x6
/// x4' = F(t)/M - (k/M) x1 - (kp/M) (x3 - l0) sin x2                                                      5208-5213
/// x5' = -(g/r) sin x2 - (2 x6/x3) x5 - (F(t)/(x3 M)) cos x2 + (k/(x3 M)) x1 cos x2
///       + (kp/(x3 M)) (x3 - l0) sin x2 cos x2                                                             5215-5233
/// x6' = g cos x2 - (kp/m) (x3 - l0) - (F(t)/M) sin x2 + (k/M) x1 sin x2 + (kp/M) (x3 - l0) sin^2 x2
///       + x5^2 x3                                                                                         5235-5244
/// ```
/// (`r` in the x5' row is x3.)
fn newton_state<N: Num>(p: &Params<N>, _t: N, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    state_rows(p, x, u, dx);
}

/// The rows both sets print in the state variables (5208–5244 and 7804–7840, identical).
fn state_rows<N: Num>(p: &Params<N>, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, k, kp, l0, g, f) = (p.M, p.m, p.k, p.kp, p.l0, p.g, u[0]);
    let r = x[2];
    let (s2, c2) = (x[1].sin(), x[1].cos());
    dx[0] = x[3];
    dx[1] = x[4];
    dx[2] = x[5];
    dx[3] = f / mm - (k / mm) * x[0] - (kp / mm) * (x[2] - l0) * s2;
    dx[4] = -(g / r) * s2 - (2.0 * x[5] / x[2]) * x[4] - (f / (x[2] * mm)) * c2
        + (k / (x[2] * mm)) * x[0] * c2
        + (kp / (x[2] * mm)) * (x[2] - l0) * s2 * c2;
    dx[5] =
        g * c2 - (kp / m) * (x[2] - l0) - (f / mm) * s2 + (k / mm) * x[0] * s2 + (kp / mm) * (x[2] - l0) * s2.powi(2) + x[4].powi(2) * x[2];
}

/// ```text
/// T = 1/2 M x'^2 + 1/2 m ((x' cos th + th' r)^2 + (x' sin th + r')^2)          7349-7364
/// V = 1/2 k x^2 + 1/2 kp (r - l0)^2 - m g r cos th                              7365-7375
/// deltaW = F deltax, hence Qx = F(t) ;  Qr = 0 ;  Qth = 0                       7467-7471, 7526, 7572
/// ```
/// (The expanded Lagrangians at 7379–7437 are the same T and V multiplied out.)
struct LagrangeEnergy;

impl Energy for LagrangeEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let (th, r) = (q[1], q[2]);
        let (xd, thd, rd) = (qd[0], qd[1], qd[2]);
        let u = xd * th.cos() + thd * r;
        let w = xd * th.sin() + rd;
        xd * xd * (0.5 * p.M) + (u * u + w * w) * (0.5 * p.m)
    }
    fn potential<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let (x, th, r) = (q[0], q[1], q[2]);
        let ext = r - p.l0;
        x * x * (0.5 * p.k) + ext * ext * (0.5 * p.kp) - r * th.cos() * (p.m * p.g)
    }
    fn generalized_force<N: Num>(&self, _p: &Params<N>, s: &At<N>, qf: &mut [N])
    where
        f64: Lit<N>,
    {
        qf[0] = s.u[0];
        qf[1] = N::from(0.0);
        qf[2] = N::from(0.0);
    }
}

/// Lagrange's equations as printed, solved for each acceleration:
/// ```text
/// x''  = (F - k x - m sin th (-r th'^2 + r'') - m cos th (2 r' th' + r th'')) / (m + M)   (1)  7487-7502
/// r''  = (kp l0 + g m cos th - r (kp - m th'^2) - m x'' sin th) / m                       (2)  7538-7548
/// th'' = (-g sin th - 2 r' th' - x'' cos th) / r                                          (3)  7583-7588
/// ```
fn lagrange_coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], res: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, k, kp, l0, g) = (p.M, p.m, p.k, p.kp, p.l0, p.g);
    let (x, th, r, f) = (s.q[0], s.q[1], s.q[2], s.u[0]);
    let (thd, rd) = (s.qd[1], s.qd[2]);
    let (xdd, thdd, rdd) = (qdd[0], qdd[1], qdd[2]);
    res[0] = xdd - (f - k * x - m * th.sin() * (-r * thd.powi(2) + rdd) - m * th.cos() * (2.0 * rd * thd + r * thdd)) / (m + mm);
    res[1] = thdd - (-g * th.sin() - 2.0 * rd * thd - xdd * th.cos()) / r;
    res[2] = rdd - (kp * l0 + g * m * th.cos() - r * (kp - m * thd.powi(2)) - m * xdd * th.sin()) / m;
}

/// "To be able to convert to first order form, we need to decouple the above equations. This
/// results in" (7590): the first set's decoupled rows, the sign of (1A) included:
/// ```text
/// x''  = F(t)/M - (k/M) x - (kp/M) (r - l0) sin th                                                         7592-7606
/// r''  = g cos th - (kp/m) (r - l0) - (F(t)/M) sin th + (k/M) x sin th + (kp/M) (r - l0) sin^2 th + th'^2 r  7608-7629
/// th'' = -(g/r) sin th - (2 r'/r) th' - (F(t)/(r M)) cos th + (k/(r M)) x cos th
///        + (kp/(r M)) (r - l0) sin th cos th                                                                7631-7654
/// ```
fn lagrange_explicit<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    explicit_rows(p, s, qdd);
}

/// The second set prints the same rows (7804–7840; `x25x3` at 7840 read as x5^2 x3) as the
/// first (5208–5244).
fn lagrange_state<N: Num>(p: &Params<N>, _t: N, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    state_rows(p, x, u, dx);
}

/// The suite's derivation. The cart is at (x, 0), the mass at (x + r sin th, -r cos th); T is
/// half of each mass times the squared velocity of its position, V = 1/2 k x^2 +
/// 1/2 kp (r - l0)^2 - m g r cos th, and F does virtual work F dx, so Q = (F, 0, 0).
/// Lagrange's equations are formed by the harness. Its T and V equal the second set's printed
/// ones; it is kept as the reference for the decoupled stages, which carry the sign of (1).
struct ProjectEnergy;

impl Energy for ProjectEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let (th, r) = (q[1], q[2]);
        let vx = qd[0] + qd[2] * th.sin() + r * th.cos() * qd[1];
        let vy = -(qd[2] * th.cos()) + r * th.sin() * qd[1];
        qd[0] * qd[0] * (0.5 * p.M) + (vx * vx + vy * vy) * (0.5 * p.m)
    }
    fn potential<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let ext = q[2] - p.l0;
        q[0] * q[0] * (0.5 * p.k) + ext * ext * (0.5 * p.kp) - q[2] * q[1].cos() * (p.m * p.g)
    }
    fn generalized_force<N: Num>(&self, _p: &Params<N>, s: &At<N>, qf: &mut [N])
    where
        f64: Lit<N>,
    {
        qf[0] = s.u[0];
        qf[1] = N::from(0.0);
        qf[2] = N::from(0.0);
    }
}
