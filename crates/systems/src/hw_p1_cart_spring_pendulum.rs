//! `hw_p1_cart_spring_pendulum`: a cart of mass M on a wall spring k, carrying an inverted
//! pendulum (massless rod L, point mass m), pushed by F(t) (notes §3.1.1, lines 3357–4009, and
//! §3.2.1–3.2.2, lines 6317–6788; spec `hw_p1_cart_spring_pendulum.md`).
//!
//! Coordinates: x, the cart's displacement from the relaxed spring, and th, the rod's angle from
//! the upward vertical, positive toward +x (mass at (x + L sin th, L cos th)). The notes' state
//! is x1 = x, x2 = th, x3 = x', x4 = th'. Stage prefixes: `newton.*` the first HW set,
//! `set1_lagrange.*` its Lagrangian check, `lagrange.*` the second HW set.

use serde::Deserialize;
use xval::edit;
use xval::{form, At, Coord, Energy, Form, HarnessError, Input, JointKind, Layout, Lit, Num, Slot, Stage, System};

pub struct HwP1;
pub static SYSTEM: HwP1 = HwP1;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct Params<N = f64> {
    /// Cart mass [kg].
    pub M: N,
    /// Point mass at the rod tip [kg].
    pub m: N,
    /// Rod length O to m [m].
    pub L: N,
    /// Wall spring stiffness [N/m].
    pub k: N,
    pub g: N,
}

static COORDS: [Coord; 2] = [
    Coord { name: "x", joint: "x", kind: JointKind::Slide, unit: "m", axis: [1.0, 0.0, 0.0] },
    Coord { name: "th", joint: "th", kind: JointKind::Hinge, unit: "rad", axis: [0.0, 1.0, 0.0] },
];
static STATE: [Slot; 4] = [Slot::Pos(0), Slot::Pos(1), Slot::Vel(0), Slot::Vel(1)];
static INPUTS: [Input; 1] = [Input { name: "F", actuator: "F" }];

impl System for HwP1 {
    type Params = Params;
    const ID: &'static str = "hw_p1_cart_spring_pendulum";
    const TITLE: &'static str = "Spring-restrained cart carrying an inverted point pendulum (HW 1 problem 1, HW 2 problem 1)";
    const LAYOUT: Layout = Layout::coords(&COORDS, &STATE).inputs(&INPUTS);
    // M + m - m cos^2 th >= M and L divide every printed stage.
    const POSITIVE: &'static [&'static str] = &["M", "m", "L"];
    fn configure_model(&self, p: &Params, m: &mut mujoco::Model) -> Result<(), HarnessError> {
        edit::body_mass(m, "cart", p.M)?;
        edit::body_mass(m, "pendulum", p.m)?;
        edit::body_ipos(m, "pendulum", [0.0, 0.0, p.L])?;
        edit::joint_spring(m, "x", p.k, 0.0)?;
        edit::gravity(m, p.g);
        Ok(())
    }
    fn stages(&self) -> Vec<Stage<Params>> {
        vec![
            Stage::printed(
                "newton.coupled",
                "3447-3577 (final EQM 4, 5 at 3565-3577)",
                "Newton's laws on cart and mass, H and V eliminated: the final EQM (4), (5)",
                form!(Coupled, newton_coupled),
            ),
            Stage::printed("newton.explicit", "3578-3642 (4A, 5A)", "\"Decouple the ODE's\": (4A), (5A)", form!(Explicit, newton_explicit)),
            Stage::printed("newton.state", "3719-3745", "the state-space form in the state variables x1..x4", form!(State, newton_state)),
            Stage::printed(
                "set1_lagrange.energy",
                "3746-3904",
                "T, U and Q = (F, 0) of the Lagrangian verification",
                Form::energy(LagrangeEnergy),
            ),
            Stage::printed(
                "set1_lagrange.coupled",
                "3906-4006 (4C, 5C)",
                "Lagrange's equations as printed, (4C) and (5C)",
                form!(Coupled, set1_lagrange_coupled),
            ),
            Stage::printed("lagrange.energy", "6383-6519", "T, V and Qx = F, Qth = 0 of the second HW set", Form::energy(LagrangeEnergy)),
            Stage::printed(
                "lagrange.coupled",
                "6519-6621 (1, 2)",
                "Lagrange's equations as printed, (1) and (2)",
                form!(Coupled, lagrange_coupled),
            ),
            Stage::printed("lagrange.explicit", "6622-6686 (3, 4)", "\"Decouple the ODE's\": (3), (4)", form!(Explicit, lagrange_explicit)),
            Stage::printed(
                "lagrange.state",
                "6762-6788",
                "the first-order form in the state variables x1..x4",
                form!(State, lagrange_state),
            ),
            Stage::project(
                "project",
                "3357-3400, 6239-6253 (geometry and figure labels)",
                "the suite's own Lagrangian from the two masses' Cartesian positions",
                Form::energy(ProjectEnergy),
            ),
        ]
    }
}

/// ```text
/// x''  = (F(t) - k x - m L th'' cos th + m L (th')^2 sin th) / (M + m)      (4)  3567-3571
/// th'' = (g sin th - x'' cos th) / L                                        (5)  3573-3577
/// ```
fn newton_coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, k, g) = (p.M, p.m, p.L, p.k, p.g);
    let (x, th, thd, f) = (s.q[0], s.q[1], s.qd[1], s.u[0]);
    let (xdd, thdd) = (qdd[0], qdd[1]);
    r[0] = xdd - (f - k * x - m * l * thdd * th.cos() + m * l * thd.powi(2) * th.sin()) / (mm + m);
    r[1] = thdd - (g * th.sin() - xdd * th.cos()) / l;
}

/// ```text
/// x''  = (F(t) - k x - m g sin th cos th + m L (th')^2 sin th) / (M + m - m cos^2 th)                        (4A)
/// th'' = (g sin th (M + m) - F(t) cos th + k x cos th - m L (th')^2 sin th cos th) / (L (M + m - m cos^2 th))  (5A)
/// ```
fn newton_explicit<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, k, g) = (p.M, p.m, p.L, p.k, p.g);
    let (x, th, thd, f) = (s.q[0], s.q[1], s.qd[1], s.u[0]);
    let den = mm + m - m * th.cos().powi(2);
    qdd[0] = (f - k * x - m * g * th.sin() * th.cos() + m * l * thd.powi(2) * th.sin()) / den;
    qdd[1] = (g * th.sin() * (mm + m) - f * th.cos() + k * x * th.cos() - m * l * thd.powi(2) * th.sin() * th.cos()) / (l * den);
}

/// The state-variable rows as printed (3735–3743); note `sin x1` in the x3' numerator, where
/// (4A) has `sin th`:
/// ```text
/// x1' = x3
/// x2' = x4
/// x3' = (F(t) - k x1 - m g sin x2 cos x2 + m L x4^2 sin x1) / (M + m - m cos^2 x2)
/// x4' = (g sin x2 (M + m) - F(t) cos x2 + k x1 cos x2 - m L x4^2 sin x2 cos x2) / (L (M + m - m cos^2 x2))
/// ```
fn newton_state<N: Num>(p: &Params<N>, _t: N, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    state_rows(p, x, u, dx);
}

/// The second set prints the same rows (6778–6786), `sin x1` included.
fn lagrange_state<N: Num>(p: &Params<N>, _t: N, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    state_rows(p, x, u, dx);
}

/// The rows both sets print in the state variables (3735–3743 and 6778–6786, identical).
fn state_rows<N: Num>(p: &Params<N>, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, k, g, f) = (p.M, p.m, p.L, p.k, p.g, u[0]);
    let den = mm + m - m * x[1].cos().powi(2);
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = (f - k * x[0] - m * g * x[1].sin() * x[1].cos() + m * l * x[3].powi(2) * x[0].sin()) / den;
    dx[3] =
        (g * x[1].sin() * (mm + m) - f * x[1].cos() + k * x[0] * x[1].cos() - m * l * x[3].powi(2) * x[1].sin() * x[1].cos()) / (l * den);
}

/// Both sets print the same energies and forces (identical texts, one transcription):
/// ```text
/// first set:   T = 1/2 M x'^2 + 1/2 m (x'^2 + (L th')^2 + 2 x' L th' cos th)       3811-3830
///              U_M = 1/2 k x^2 ;  U_m = m g L cos th                                3833-3840
///              d/dt (dLag/dx') - dLag/dx = F ;  d/dt (dLag/dth') - dLag/dth = 0     (1), (2) 3873-3904
/// second set:  T = 1/2 M x'^2 + 1/2 m (x'^2 + (L th')^2 + 2 x' L th' cos th)       6408-6446
///              V = 1/2 k x^2 + m g L cos th                                        6449-6452
///              Qx = F ,  Qth = 0                                                   6519
/// ```
struct LagrangeEnergy;

impl Energy for LagrangeEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let (th, xd, thd) = (q[1], qd[0], qd[1]);
        xd * xd * (0.5 * p.M) + (xd * xd + (thd * p.L) * (thd * p.L) + xd * thd * th.cos() * (2.0 * p.L)) * (0.5 * p.m)
    }
    fn potential<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        q[0] * q[0] * (0.5 * p.k) + q[1].cos() * (p.m * p.g * p.L)
    }
    fn generalized_force<N: Num>(&self, _p: &Params<N>, s: &At<N>, qf: &mut [N])
    where
        f64: Lit<N>,
    {
        qf[0] = s.u[0];
        qf[1] = N::from(0.0);
    }
}

/// ```text
/// x''  = (F - m L th'' cos th + m L th'^2 sin th - k x) / (M + m)     (4C)  3933-3937
/// th'' = (g sin th - x'' cos th) / L                                  (5C)  4002-4006
/// ```
fn set1_lagrange_coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, k, g) = (p.M, p.m, p.L, p.k, p.g);
    let (x, th, thd, f) = (s.q[0], s.q[1], s.qd[1], s.u[0]);
    let (xdd, thdd) = (qdd[0], qdd[1]);
    r[0] = xdd - (f - m * l * thdd * th.cos() + m * l * thd.powi(2) * th.sin() - k * x) / (mm + m);
    r[1] = thdd - (g * th.sin() - xdd * th.cos()) / l;
}

/// ```text
/// x''  = (F - m L th'' cos th + m L th'^2 sin th - k x) / (M + m)     (1)  6547-6551
/// th'' = (g sin th - x'' cos th) / L                                  (2)  6617-6621
/// ```
fn lagrange_coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    set1_lagrange_coupled(p, s, qdd, r);
}

/// ```text
/// x''  = (F(t) - k x - m g sin th cos th + m L (th')^2 sin th) / (M + m - m cos^2 th)                        (3)
/// th'' = (g sin th (M + m) - F(t) cos th + k x cos th - m L (th')^2 sin th cos th) / (L (M + m - m cos^2 th))  (4)
/// ```
fn lagrange_explicit<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    newton_explicit(p, s, qdd);
}

/// The suite's derivation: cart at (x, 0), mass at (x + L sin th, L cos th); T is half of each
/// mass times the squared velocity of its position, V = 1/2 k x^2 + m g (L cos th), and the
/// applied force F does virtual work F dx, so Q = (F, 0). Lagrange's equations by the harness.
struct ProjectEnergy;

impl Energy for ProjectEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let th = q[1];
        let vx = qd[0] + th.cos() * qd[1] * p.L;
        let vy = -(th.sin() * qd[1] * p.L);
        qd[0] * qd[0] * (0.5 * p.M) + (vx * vx + vy * vy) * (0.5 * p.m)
    }
    fn potential<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        q[0] * q[0] * (0.5 * p.k) + q[1].cos() * (p.m * p.g * p.L)
    }
    fn generalized_force<N: Num>(&self, _p: &Params<N>, s: &At<N>, qf: &mut [N])
    where
        f64: Lit<N>,
    {
        qf[0] = s.u[0];
        qf[1] = N::from(0.0);
    }
}
