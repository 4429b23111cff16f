//! `hw_p2_cart_spring_bar`: a cart of mass M on a wall spring k, carrying an inverted rigid bar
//! (mass m, centroidal inertia Ig, centre of gravity at distance a from the pin O), pushed by
//! F(t) (notes §3.1.2, lines 4010–4704, and §3.2.3, lines 6789–7268; spec
//! `hw_p2_cart_spring_bar.md`).
//!
//! Coordinates: x, the cart's displacement from the relaxed spring, and th, the bar's angle from
//! the upward vertical, positive toward +x (centre of gravity at (x + a sin th, a cos th)). The
//! notes' state is x1 = x, x2 = th, x3 = x', x4 = th'. Stage prefixes: `newton.*` the first HW
//! set, `set1_lagrange.*` its Lagrangian check, `lagrange.*` the second HW set. Io = m a^2 + Ig.
//!
//! Both sets decouple (4)/(5) (resp. (1)/(2)) with the x'' denominator printed
//! `Io (M + m) - m^2 a^2 cos th` (4298–4303, 4359, 7103–7108, 7160, and in both state forms),
//! where collecting `m^2 a^2 x'' cos th cos th` gives `cos^2 th`, as the th'' row's own
//! denominator has it. The coupled and energy stages are right; `project` is the suite's own
//! Lagrangian.

use serde::Deserialize;
use xval::edit;
use xval::{form, At, Coord, Energy, Form, HarnessError, Input, JointKind, Layout, Lit, Num, Slot, Stage, System};

pub struct HwP2;
pub static SYSTEM: HwP2 = HwP2;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct Params<N = f64> {
    /// Cart mass [kg].
    pub M: N,
    /// Bar mass [kg].
    pub m: N,
    /// Pivot O to the bar's centre of gravity [m].
    pub a: N,
    /// Bar moment of inertia about its centre of gravity [kg m^2].
    pub Ig: N,
    /// Wall spring stiffness [N/m].
    pub k: N,
    pub g: N,
}

impl<N: Num> Params<N>
where
    f64: Lit<N>,
{
    /// Io = m a^2 + Ig (4286–4291, 7091–7096).
    #[allow(non_snake_case)]
    fn Io(&self) -> N {
        self.m * self.a * self.a + self.Ig
    }
}

static COORDS: [Coord; 2] = [
    Coord { name: "x", joint: "x", kind: JointKind::Slide, unit: "m", axis: [1.0, 0.0, 0.0] },
    Coord { name: "th", joint: "th", kind: JointKind::Hinge, unit: "rad", axis: [0.0, 1.0, 0.0] },
];
static STATE: [Slot; 4] = [Slot::Pos(0), Slot::Pos(1), Slot::Vel(0), Slot::Vel(1)];
static INPUTS: [Input; 1] = [Input { name: "F", actuator: "F" }];

impl System for HwP2 {
    type Params = Params;
    const ID: &'static str = "hw_p2_cart_spring_bar";
    const TITLE: &'static str = "Spring-restrained cart carrying an inverted rigid bar (HW 1 problem 2, HW 2 problem 2)";
    const LAYOUT: Layout = Layout::coords(&COORDS, &STATE).inputs(&INPUTS);
    // M + m and Io = m a^2 + Ig divide the coupled stages; the printed explicit denominator
    // Io (M + m) - m^2 a^2 cos th >= Ig (M + m) + M m a^2 > 0 needs M, m, a, Ig positive.
    const POSITIVE: &'static [&'static str] = &["M", "m", "a", "Ig"];
    fn configure_model(&self, p: &Params, m: &mut mujoco::Model) -> Result<(), HarnessError> {
        edit::body_mass(m, "cart", p.M)?;
        edit::body_mass(m, "bar", p.m)?;
        edit::body_ipos(m, "bar", [0.0, 0.0, p.a])?;
        edit::body_inertia(m, "bar", [p.Ig, p.Ig, p.Ig])?;
        edit::joint_spring(m, "x", p.k, 0.0)?;
        edit::gravity(m, p.g);
        Ok(())
    }
    fn stages(&self) -> Vec<Stage<Params>> {
        vec![
            Stage::printed(
                "newton.coupled",
                "4090-4267 (final EQM 4, 5 at 4255-4267)",
                "Newton's laws on cart and bar, H and V eliminated: the final EQM (4), (5)",
                form!(Coupled, newton_coupled),
            ),
            Stage::printed("newton.explicit", "4269-4364 (4A, 5A)", "\"Decouple the ODE's\": (4A), (5A)", form!(Explicit, newton_explicit)),
            Stage::printed(
                "newton.state",
                "4366-4467 (rows at 4457-4465)",
                "the state-space form in the state variables x1..x4",
                form!(State, newton_state),
            ),
            Stage::printed(
                "set1_lagrange.energy",
                "4468-4580",
                "T, U and Q = (F, 0) of the Lagrangian verification",
                Form::energy(LagrangeEnergy),
            ),
            Stage::printed(
                "set1_lagrange.coupled",
                "4582-4701 (4C, 5C)",
                "Lagrange's equations as printed, (4C) and (5C)",
                form!(Coupled, set1_lagrange_coupled),
            ),
            Stage::printed("lagrange.energy", "6844-6951", "T, V and Q = (F, 0) of the second HW set", Form::energy(LagrangeEnergy)),
            Stage::printed(
                "lagrange.coupled",
                "6953-7073 (1, 2)",
                "Lagrange's equations as printed, (1) and (2)",
                form!(Coupled, lagrange_coupled),
            ),
            Stage::printed("lagrange.explicit", "7074-7165 (3, 4)", "\"Decouple the ODE's\": (3), (4)", form!(Explicit, lagrange_explicit)),
            Stage::printed(
                "lagrange.state",
                "7167-7268 (rows at 7258-7266)",
                "the first-order form in the state variables x1..x4",
                form!(State, lagrange_state),
            ),
            Stage::project(
                "project",
                "4010-4064, 6255-6267 (geometry and figure labels)",
                "the suite's own Lagrangian from the cart's and the bar's Cartesian motion",
                Form::energy(ProjectEnergy),
            ),
        ]
    }
}

/// "Therefore, the final EQM are" (4255):
/// ```text
/// x''  = (F(t) - k x - m a th'' cos th + m a (th')^2 sin th) / (M + m)      (4)  4257-4261
/// th'' = (m a g sin th - m a x'' cos th) / (m a^2 + Ig)                     (5)  4263-4267
/// ```
fn newton_coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, a, ig, k, g) = (p.M, p.m, p.a, p.Ig, p.k, p.g);
    let (x, th, thd, f) = (s.q[0], s.q[1], s.qd[1], s.u[0]);
    let (xdd, thdd) = (qdd[0], qdd[1]);
    r[0] = xdd - (f - k * x - m * a * thdd * th.cos() + m * a * thd.powi(2) * th.sin()) / (mm + m);
    r[1] = thdd - (m * a * g * th.sin() - m * a * xdd * th.cos()) / (m * a * a + ig);
}

/// "Decouple the ODE's", with Io = m a^2 + Ig (4286–4291); note `cos th`, not `cos^2 th`, in the
/// x'' denominator (from 4298 on):
/// ```text
/// x''  = (Io F(t) - Io k x - m^2 a^2 g sin th cos th + Io m a (th')^2 sin th)
///        / (Io (M + m) - m^2 a^2 cos th)                                                  (4A)  4300-4304
/// th'' = ((M + m) m a g sin th - m a F(t) cos th + m a k x cos th - m^2 a^2 (th')^2 sin th cos th)
///        / (Io (M + m) - m^2 a^2 cos^2 th)                                                (5A)  4344-4348
/// ```
/// repeated as the final EQM at 4354–4364.
fn newton_explicit<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    explicit_rows(p, s, qdd);
}

/// (4A)/(5A) = (3)/(4): both sets print the same decoupled pair.
fn explicit_rows<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, a, k, g, io) = (p.M, p.m, p.a, p.k, p.g, p.Io());
    let (x, th, thd, f) = (s.q[0], s.q[1], s.qd[1], s.u[0]);
    let m2a2 = m * m * a * a;
    qdd[0] =
        (io * f - io * k * x - m2a2 * g * th.sin() * th.cos() + io * m * a * thd.powi(2) * th.sin()) / (io * (mm + m) - m2a2 * th.cos());
    qdd[1] = ((mm + m) * m * a * g * th.sin() - m * a * f * th.cos() + m * a * k * x * th.cos() - m2a2 * thd.powi(2) * th.sin() * th.cos())
        / (io * (mm + m) - m2a2 * th.cos().powi(2));
}

/// The state-variable rows as printed (4441–4467; `x4^2` split across lines in the extraction):
/// ```text
/// x1' = x3
/// x2' = x4
/// x3' = (Io F(t) - Io k x1 - m^2 a^2 g sin x2 cos x2 + Io m a x4^2 sin x2) / (Io (M + m) - m^2 a^2 cos x2)      4457-4460
/// x4' = ((M + m) m a g sin x2 - m a F(t) cos x2 + m a k x cos x2 - m^2 a^2 x4^2 sin x2 cos x2)
///       / (Io (M + m) - m^2 a^2 cos^2 x2)                                                                    4462-4465
/// ```
/// (`x` in the x4' row is x1.)
fn newton_state<N: Num>(p: &Params<N>, _t: N, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    state_rows(p, x, u, dx);
}

/// The rows both sets print in the state variables (4457–4465 and 7258–7266, identical).
fn state_rows<N: Num>(p: &Params<N>, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, a, k, g, io, f) = (p.M, p.m, p.a, p.k, p.g, p.Io(), u[0]);
    let m2a2 = m * m * a * a;
    let (s2, c2) = (x[1].sin(), x[1].cos());
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = (io * f - io * k * x[0] - m2a2 * g * s2 * c2 + io * m * a * x[3].powi(2) * s2) / (io * (mm + m) - m2a2 * c2);
    dx[3] = ((mm + m) * m * a * g * s2 - m * a * f * c2 + m * a * k * x[0] * c2 - m2a2 * x[3].powi(2) * s2 * c2)
        / (io * (mm + m) - m2a2 * c2.powi(2));
}

/// T as both sets print it (4475–4501, 6848–6874).
fn printed_kinetic<N: Num>(p: &Params<N::Const>, q: &[N], qd: &[N]) -> N
where
    f64: Lit<N::Const>,
{
    let (th, xd, thd) = (q[1], qd[0], qd[1]);
    xd * xd * (0.5 * p.M)
        + thd * thd * (0.5 * p.Ig)
        + (xd * xd + (thd * p.a) * (thd * p.a) + xd * thd * th.cos() * (2.0 * p.a)) * (0.5 * p.m)
}

/// U = V = 1/2 k x^2 + m g a cos th as both sets print it (4504–4511, 6877–6880).
fn printed_potential<N: Num>(p: &Params<N::Const>, q: &[N]) -> N
where
    f64: Lit<N::Const>,
{
    q[0] * q[0] * (0.5 * p.k) + q[1].cos() * (p.m * p.g * p.a)
}

/// ```text
/// x''  = (F - k x - m a th'' cos th + m a th'^2 sin th) / (M + m)                          (4C)  4608-4612
/// th'' = (m g a sin th - m x'' a cos th) / (Ig + m a^2)
///      = (m a g sin th - m a x'' cos th) / (m a^2 + Ig)                                    (5C)  4692-4701
/// ```
fn set1_lagrange_coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, a, ig, k, g) = (p.M, p.m, p.a, p.Ig, p.k, p.g);
    let (x, th, thd, f) = (s.q[0], s.q[1], s.qd[1], s.u[0]);
    let (xdd, thdd) = (qdd[0], qdd[1]);
    r[0] = xdd - (f - k * x - m * a * thdd * th.cos() + m * a * thd.powi(2) * th.sin()) / (mm + m);
    r[1] = thdd - (m * g * a * th.sin() - m * xdd * a * th.cos()) / (ig + m * a * a);
}

/// Both sets print the same energies and forces (identical texts, one transcription):
/// ```text
/// first set:   T = 1/2 M x'^2 + 1/2 Ig th'^2 + 1/2 m (x'^2 + (a th')^2 + 2 x' a th' cos th)     4475-4501
///              U_M = 1/2 k x^2                                                                   4504-4507
///              U_m = m g a cos th                                                                4511
///              d/dt (dLag/dx') - dLag/dx = F ;  d/dt (dLag/dth') - dLag/dth = 0             (1A), (2A)  4549-4580
/// second set:  T = 1/2 M x'^2 + 1/2 Ig th'^2 + 1/2 m (x'^2 + (a th')^2 + 2 x' a th' cos th)     6848-6874
///              V = 1/2 k x^2 + m g a cos th                                                      6877-6880
///              d/dt (dLag/dx') - dLag/dx = F ;  d/dt (dLag/dth') - dLag/dth = 0                  6920-6951
/// ```
struct LagrangeEnergy;

impl Energy for LagrangeEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        printed_kinetic(p, q, qd)
    }
    fn potential<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        printed_potential(p, q)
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
/// x''  = (F - k x - m a th'' cos th + m a th'^2 sin th) / (M + m)                          (1)  6980-6984
/// th'' = (m g a sin th - m x'' a cos th) / (Ig + m a^2)
///      = (m a g sin th - m a x'' cos th) / (m a^2 + Ig)                                    (2)  7064-7073
/// ```
fn lagrange_coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    set1_lagrange_coupled(p, s, qdd, r);
}

/// "Decouple the ODE's", the same pair as (4A)/(5A), `cos th` in the x'' denominator included:
/// ```text
/// x''  = (Io F(t) - Io k x - m^2 a^2 g sin th cos th + Io m a (th')^2 sin th)
///        / (Io (M + m) - m^2 a^2 cos th)                                                  (3)  7105-7109
/// th'' = ((M + m) m a g sin th - m a F(t) cos th + m a k x cos th - m^2 a^2 (th')^2 sin th cos th)
///        / (Io (M + m) - m^2 a^2 cos^2 th)                                                (4)  7149-7153
/// ```
/// repeated as the final EQM at 7155–7165.
fn lagrange_explicit<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    explicit_rows(p, s, qdd);
}

/// The second set prints the same rows (7258–7266) as the first (4457–4465).
fn lagrange_state<N: Num>(p: &Params<N>, _t: N, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    state_rows(p, x, u, dx);
}

/// The suite's derivation. The cart at (x, 0) translates; the bar's centre of gravity is at
/// (x + a sin th, a cos th) and the bar turns at th'. So T = 1/2 M x'^2 + 1/2 m |v_cg|^2 +
/// 1/2 Ig th'^2, with v_cg differentiated from that position, V = 1/2 k x^2 + m g a cos th,
/// and F does virtual work F dx, so Q = (F, 0). Lagrange's equations are formed by the harness.
/// It agrees with the printed T and U; it is kept as the reference for the decoupled stages,
/// whose x'' denominator prints `cos th` for `cos^2 th`.
struct ProjectEnergy;

impl Energy for ProjectEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let th = q[1];
        let vx = qd[0] + th.cos() * qd[1] * p.a;
        let vy = -(th.sin() * qd[1] * p.a);
        qd[0] * qd[0] * (0.5 * p.M) + (vx * vx + vy * vy) * (0.5 * p.m) + qd[1] * qd[1] * (0.5 * p.Ig)
    }
    fn potential<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        q[0] * q[0] * (0.5 * p.k) + q[1].cos() * (p.m * p.g * p.a)
    }
    fn generalized_force<N: Num>(&self, _p: &Params<N>, s: &At<N>, qf: &mut [N])
    where
        f64: Lit<N>,
    {
        qf[0] = s.u[0];
        qf[1] = N::from(0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> Params {
        Params { M: 1.8, m: 0.6, a: 0.35, Ig: 0.0245, k: 15.0, g: 9.81 }
    }

    /// (4A)'s numerator and (5A) are (4), (5) decoupled exactly; only (4A)'s denominator
    /// differs, `cos th` where the algebra gives `cos^2 th`.
    #[test]
    fn decoupled_rows_differ_from_the_coupled_pair_only_in_the_x_denominator() {
        let p = p();
        let (q, qd, u) = ([0.1, 2.0], [0.3, -4.0], [1.2]);
        let s = At { t: 0.0, q: &q, qd: &qd, u: &u };
        // (4), (5) are linear in (x'', th''): solve them.
        let mut r0 = [0.0; 2];
        let mut rx = [0.0; 2];
        let mut rt = [0.0; 2];
        newton_coupled(&p, &s, &[0.0, 0.0], &mut r0);
        newton_coupled(&p, &s, &[1.0, 0.0], &mut rx);
        newton_coupled(&p, &s, &[0.0, 1.0], &mut rt);
        let (a11, a12, a21, a22) = (rx[0] - r0[0], rt[0] - r0[0], rx[1] - r0[1], rt[1] - r0[1]);
        let det = a11 * a22 - a12 * a21;
        let xdd = (-r0[0] * a22 + a12 * r0[1]) / det;
        let thdd = (-a11 * r0[1] + a21 * r0[0]) / det;
        let mut e = [0.0; 2];
        newton_explicit(&p, &s, &mut e);
        assert!((e[1] - thdd).abs() < 1e-12 * thdd.abs().max(1.0));
        let (c, base, m2a2) = (q[1].cos(), p.Io() * (p.M + p.m), (p.m * p.a).powi(2));
        assert!((e[0] * (base - m2a2 * c) - xdd * (base - m2a2 * c * c)).abs() < 1e-12);
        assert!((e[0] - xdd).abs() > 1e-3 * xdd.abs());
    }
}
