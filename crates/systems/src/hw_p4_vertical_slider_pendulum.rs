//! `hw_p4_vertical_slider_pendulum`: a block of mass M in a smooth vertical guide, driven by a
//! vertical force F(t), carrying an inverted pendulum (massless rod L, point mass m) hinged at
//! O on the block (notes §3.1.4, lines 5247–5639, and §3.2.5, lines 7843–8147; spec
//! `hw_p4_vertical_slider_pendulum.md`).
//!
//! Coordinates: x, the block's (O's) height, positive up, and th, the rod's angle from the
//! upward vertical, positive toward +x (mass at (L sin th, x + L cos th)). The notes' state is
//! x1 = x, x2 = th, x3 = x', x4 = th'. Stage prefixes: `newton.*` the first HW set (its
//! "Solving using Lagrange" heading, 5639, has no content, so there is no `set1_lagrange`),
//! `lagrange.*` the second.
//!
//! The second set's kinetic energy (7901–7919) takes the mass's vertical velocity as
//! x' - L th' where differentiating x + L cos th gives x' - L th' sin th; its expansion
//! (7936) confirms it (`- 2 x' L th'` and `L^2 th'^2` with no sine), and Lagrange's equations
//! (1), (2) and their decoupled and state forms follow that T consistently. The Newton set is
//! right. `project` is the suite's own Lagrangian from the masses' Cartesian positions.

use serde::Deserialize;
use xval::edit;
use xval::{form, At, Coord, Energy, Form, HarnessError, Input, JointKind, Layout, Lit, Num, Slot, Stage, System};

pub struct HwP4;
pub static SYSTEM: HwP4 = HwP4;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct Params<N = f64> {
    /// Slider (block) mass [kg].
    pub M: N,
    /// Point mass at the rod tip [kg].
    pub m: N,
    /// Rod length O to m [m].
    pub L: N,
    pub g: N,
}

static COORDS: [Coord; 2] = [
    Coord { name: "x", joint: "x", kind: JointKind::Slide, unit: "m", axis: [0.0, 0.0, 1.0] },
    Coord { name: "th", joint: "th", kind: JointKind::Hinge, unit: "rad", axis: [0.0, 1.0, 0.0] },
];
/// x1 = x, x2 = th, x3 = x', x4 = th' (5546–5567, 8048–8069).
static STATE: [Slot; 4] = [Slot::Pos(0), Slot::Pos(1), Slot::Vel(0), Slot::Vel(1)];
static INPUTS: [Input; 1] = [Input { name: "F", actuator: "F" }];

impl System for HwP4 {
    type Params = Params;
    const ID: &'static str = "hw_p4_vertical_slider_pendulum";
    const TITLE: &'static str = "Vertically driven slider carrying an inverted point pendulum (HW 1 problem 4, HW 2 problem 4)";
    const LAYOUT: Layout = Layout::coords(&COORDS, &STATE).inputs(&INPUTS);
    // M + m cos^2 th >= M, M + (M + m) cos^2 th >= M and L divide the printed stages.
    const POSITIVE: &'static [&'static str] = &["M", "m", "L"];
    fn configure_model(&self, p: &Params, m: &mut mujoco::Model) -> Result<(), HarnessError> {
        edit::body_mass(m, "block", p.M)?;
        edit::body_mass(m, "pendulum", p.m)?;
        edit::body_ipos(m, "pendulum", [0.0, 0.0, p.L])?;
        edit::gravity(m, p.g);
        Ok(())
    }
    fn stages(&self) -> Vec<Stage<Params>> {
        vec![
            Stage::printed(
                "newton.coupled",
                "5313-5480 (EQM 5, 4 at 5464-5480)",
                "Newton's laws on block and mass, R eliminated: \"Therefore, the EQM are\" (5), (4)",
                form!(Coupled, newton_coupled),
            ),
            Stage::printed(
                "newton.explicit",
                "5482-5541 (final EQM at 5526-5541)",
                "\"Decouple the ODE's\": (5) substituted into (4)",
                form!(Explicit, newton_explicit),
            ),
            Stage::printed(
                "newton.state",
                "5542-5638 (rows at 5625-5636)",
                "the state-space form in the state variables x1..x4",
                form!(State, newton_state),
            ),
            Stage::printed(
                "lagrange.energy",
                "7899-7939, 7958-7962, 7998",
                "T, V and Qx = F, Qth = 0 of the second HW set",
                Form::energy(LagrangeEnergy),
            ),
            Stage::printed(
                "lagrange.coupled",
                "7941-8024 (1, 2)",
                "Lagrange's equations as printed, (1) and (2)",
                form!(Coupled, lagrange_coupled),
            ),
            Stage::printed("lagrange.explicit", "8026-8042", "(1) and (2) decoupled, as printed", form!(Explicit, lagrange_explicit)),
            Stage::printed(
                "lagrange.state",
                "8044-8147 (rows at 8131-8145)",
                "the first-order form in the state variables x1..x4",
                form!(State, lagrange_state),
            ),
            Stage::project(
                "project",
                "5247-5312, 6282-6293 (coordinates and figure labels)",
                "the suite's own Lagrangian from the two masses' Cartesian positions",
                Form::energy(ProjectEnergy),
            ),
        ]
    }
}

/// The force balances (5313–5347), R eliminated; "Therefore, the EQM are" (5464):
/// ```text
/// F(t) - M g - R cos th = M x''                                              (1)  5324
/// m g sin th = m (-x'' sin th + th'' L)                                      (2)  5333
/// R - m g cos th = m (x'' cos th - (th')^2 L)                                (3)  5342-5347
/// x''  = (F(t) - g M - m g cos^2 th + m cos th (th')^2 L) / (M + m cos^2 th)      (5)  5466-5469
/// th'' = (g/L) sin th + (x''/L) sin th                                            (4)  5471-5480
/// ```
fn newton_coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, g) = (p.M, p.m, p.L, p.g);
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    let (xdd, thdd) = (qdd[0], qdd[1]);
    let c = th.cos();
    r[0] = xdd - (f - g * mm - m * g * c.powi(2) + m * c * thd.powi(2) * l) / (mm + m * c.powi(2));
    r[1] = thdd - ((g / l) * th.sin() + (xdd / l) * th.sin());
}

/// "Therefore, the final EQM are" (5526):
/// ```text
/// x''  = (F(t) - g M - m g cos^2 th + m cos th (th')^2 L) / (M + m cos^2 th)                     5528-5531
/// th'' = (g/L) sin th + (F(t) sin th - g M sin th - m g cos^2 th sin th + m cos th (th')^2 L sin th)
///        / (L (M + m cos^2 th))                                                                  5533-5541
/// ```
fn newton_explicit<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, g) = (p.M, p.m, p.L, p.g);
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    let (sn, c) = (th.sin(), th.cos());
    let den = mm + m * c.powi(2);
    qdd[0] = (f - g * mm - m * g * c.powi(2) + m * c * thd.powi(2) * l) / den;
    qdd[1] = (g / l) * sn + (f * sn - g * mm * sn - m * g * c.powi(2) * sn + m * c * thd.powi(2) * l * sn) / (l * den);
}

/// The state-variable rows as printed (5619–5638; `x4^2` split across lines in the extraction):
/// ```text
/// x1' = x3
/// x2' = x4
/// x3' = (F(t) - g M - m g cos^2 x2 + m cos x2 x4^2 L) / (M + m cos^2 x2)                                 5625-5628
/// x4' = (g/L) sin x2 + (F(t) sin x2 - g M sin x2 - m g cos^2 x2 sin x2 + m cos x2 x4^2 L sin x2)
///       / (L (M + m cos^2 x2))                                                                          5630-5636
/// ```
fn newton_state<N: Num>(p: &Params<N>, _t: N, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, g, f) = (p.M, p.m, p.L, p.g, u[0]);
    let (s2, c2) = (x[1].sin(), x[1].cos());
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = (f - g * mm - m * g * c2.powi(2) + m * c2 * x[3].powi(2) * l) / (mm + m * c2.powi(2));
    dx[3] = (g / l) * s2 + (f * s2 - g * mm * s2 - m * g * c2.powi(2) * s2 + m * c2 * x[3].powi(2) * l * s2) / (l * (mm + m * c2.powi(2)));
}

/// As printed; note `(x' - L th')` where the mass's vertical velocity is x' - L th' sin th:
/// ```text
/// T = 1/2 M x'^2 + 1/2 m ((x' - L th')^2 + (L th' cos th)^2)                 7901-7919
/// V = M g x + m g (L cos th + x)                                             7920
/// deltaW = F deltax, therefore Qx = F ;  Qth = 0                             7958-7962, 7998
/// ```
/// (The expanded Lagrangian, 7924–7939, multiplies out this T.)
struct LagrangeEnergy;

impl Energy for LagrangeEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let (th, xd, thd) = (q[1], qd[0], qd[1]);
        let vert = xd - thd * p.L;
        let horiz = thd * th.cos() * p.L;
        xd * xd * (0.5 * p.M) + (vert * vert + horiz * horiz) * (0.5 * p.m)
    }
    fn potential<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let (x, th) = (q[0], q[1]);
        x * (p.M * p.g) + (th.cos() * p.L + x) * (p.m * p.g)
    }
    fn generalized_force<N: Num>(&self, _p: &Params<N>, s: &At<N>, qf: &mut [N])
    where
        f64: Lit<N>,
    {
        qf[0] = s.u[0];
        qf[1] = N::from(0.0);
    }
}

/// Lagrange's equations as printed, solved for each acceleration:
/// ```text
/// g (m + M) + (m + M) x'' - L m th'' = F                                     7964
/// x''  = (F - g (m + M) + L m th'') / (m + M)                                (1)  7968-7972
/// L m (g sin th + L th'^2 cos th sin th + x'' - L th'' (1 + cos^2 th)) = 0   8001-8009
/// th'' = (g sin th + L th'^2 cos th sin th + x'') / (L (1 + cos^2 th))       (2)  8020-8024
/// ```
fn lagrange_coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, g) = (p.M, p.m, p.L, p.g);
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    let (xdd, thdd) = (qdd[0], qdd[1]);
    let (sn, c) = (th.sin(), th.cos());
    r[0] = xdd - (f - g * (m + mm) + l * m * thdd) / (m + mm);
    r[1] = thdd - (g * sn + l * thd.powi(2) * c * sn + xdd) / (l * (1.0 + c.powi(2)));
}

/// "To convert to first form, Eqs. (1) and (2) are decoupled resulting in" (8026):
/// ```text
/// x''  = ((F - g (m + M)) (1 + cos^2 th) + m g sin th + L m th'^2 cos th sin th) / (M + (M + m) cos^2 th)   8028-8037
/// th'' = (F - g (m + M) + g (m + M) sin th + L (m + M) th'^2 cos th sin th) / (L (M + (M + m) cos^2 th))     8039-8042
/// ```
fn lagrange_explicit<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, g) = (p.M, p.m, p.L, p.g);
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    let (sn, c) = (th.sin(), th.cos());
    let den = mm + (mm + m) * c.powi(2);
    qdd[0] = ((f - g * (m + mm)) * (1.0 + c.powi(2)) + m * g * sn + l * m * thd.powi(2) * c * sn) / den;
    qdd[1] = (f - g * (m + mm) + g * (m + mm) * sn + l * (m + mm) * thd.powi(2) * c * sn) / (l * den);
}

/// The state-variable rows as printed (8125–8147; `x4^2` split across lines in the extraction):
/// ```text
/// x1' = x3
/// x2' = x4
/// x3' = ((F - g (m + M)) (1 + cos^2 x2) + m g sin x2 + L m x4^2 cos x2 sin x2) / (M + (M + m) cos^2 x2)   8131-8140
/// x4' = (F - g (m + M) + g (m + M) sin x2 + L (m + M) x4^2 cos x2 sin x2) / (L (M + (M + m) cos^2 x2))     8142-8145
/// ```
fn lagrange_state<N: Num>(p: &Params<N>, _t: N, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, g, f) = (p.M, p.m, p.L, p.g, u[0]);
    let (s2, c2) = (x[1].sin(), x[1].cos());
    let den = mm + (mm + m) * c2.powi(2);
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = ((f - g * (m + mm)) * (1.0 + c2.powi(2)) + m * g * s2 + l * m * x[3].powi(2) * c2 * s2) / den;
    dx[3] = (f - g * (m + mm) + g * (m + mm) * s2 + l * (m + mm) * x[3].powi(2) * c2 * s2) / (l * den);
}

/// The suite's derivation: the block at (0, x), the mass at (L sin th, x + L cos th); T is half
/// of each mass times the squared velocity of its position, so the mass's velocity is
/// (L th' cos th, x' - L th' sin th); V = M g x + m g (x + L cos th); F does virtual work
/// F dx, so Q = (F, 0). Lagrange's equations by the harness. It replaces the second set's
/// `(x' - L th')` by `(x' - L th' sin th)`; the result is the Newton set's (4), (5).
struct ProjectEnergy;

impl Energy for ProjectEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let th = q[1];
        let vx = th.cos() * qd[1] * p.L;
        let vy = qd[0] - th.sin() * qd[1] * p.L;
        qd[0] * qd[0] * (0.5 * p.M) + (vx * vx + vy * vy) * (0.5 * p.m)
    }
    fn potential<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        q[0] * (p.M * p.g) + (q[0] + q[1].cos() * p.L) * (p.m * p.g)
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

    /// run_b's drive is the nominal set's weight (M + m) g plus 4 sin 3t, as the spec asks.
    #[test]
    fn run_b_drive_is_the_weight_plus_the_sine() {
        let cfg = xval::data::config::SystemConfig::load(&crate::data_dir().join("hw_p4_vertical_slider_pendulum.toml")).unwrap();
        let run = &cfg.runs["run_b"];
        let p: Params = cfg.params[&run.params].clone().try_into().unwrap();
        let w = &run.inputs["F"];
        for t in [0.0, 0.3, 1.7, 2.9] {
            assert!((w.at(t) - ((p.M + p.m) * p.g + 4.0 * (3.0 * t).sin())).abs() < 1e-12, "t = {t}");
        }
    }
}
