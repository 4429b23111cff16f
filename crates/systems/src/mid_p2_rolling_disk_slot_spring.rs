//! `mid_p2_rolling_disk_slot_spring`: a disk (M, I, R) rolling without slip on horizontal ground,
//! with a straight frictionless slot along a diameter in which a point slider m moves, held to the
//! disk centre by a spring k relaxed at x = 0; a torque tau(t) drives the disk; vertical plane
//! (midterm problem 2, Newton, lines 367–598, and problem 3, Lagrange, lines 599–872; spec
//! `mid_p2_rolling_disk_slot_spring.md`).
//!
//! Coordinates: th, the disk's rotation, clockwise as drawn (centre at (R th, R)); x, the slider's
//! signed distance from the centre along the slot, which at th = 0 points up: slot direction
//! e = (sin th, cos th), slider at (R th + x sin th, R + x cos th). The notes' state is x1 = th,
//! x2 = x, x3 = th', x4 = x' (488–531). In the Newton balances T is the slot's normal force on the
//! slider (-T e_n, e_n = (cos th, -sin th)), Ff the ground friction (positive backward), N the
//! ground's normal force. Stage prefixes: `newton.*` problem 2 with its first form §2.1.5,
//! `lagrange.*` problem 3.
//!
//! The Newton balances (1)–(5) have five unknowns th'', x'', T, N, Ff (421): `newton.coupled`
//! solves (2) for T and (3) for Ff at each state (both linear in th'', x'') and puts them into
//! (5), which with (1) gives the two residuals the harness solves; N appears in (4) alone and
//! does not enter the accelerations (the elimination the 5x5 linear solve performs). The
//! Lagrange x and th equations are each printed in several forms; every form is a variant: an
//! x-equation form is paired with the th equation as it follows from its printed derivatives
//! (783–823), a th-equation form with the x equation as numbered, (1) (768–772), which is the
//! pair the notes themselves decouple (843).
//!
//! # The MJCF and what the soft constraint costs
//!
//! As the spec's MuJoCo notes prescribe: the disk body carries a slide `xc` along world x (the
//! centre's translation) and then a hinge `th`; the slider is a child body with a slide `x` along
//! the body's z (the slot, e), whose joint stiffness k with springref 0 is the spring. Rolling
//! without slip is the joint equality `xc = R th` (`joint1="xc" joint2="th"`,
//! `polycoef="0 R 0 0 0"`), stiffened to `solimp` d = 0.9999 (MuJoCo's largest impedance) and
//! `solref` time constant 2 x timestep (critically damped; refsafe raises any smaller time
//! constant to 2 h, so on every L3 rung tc = 2 h). `to_engine` writes qpos[xc] = R th,
//! qvel[xc] = R th', so every L1 sample and initial state satisfies the constraint at position
//! and velocity level; th, th', th'' are read from the hinge; [`System::violation`] is xc - R th.
//!
//! As in hw_p5, MuJoCo's force for the one equality row is f = -(A + Rc)^-1 (J a0 - aref),
//! A = J M^-1 J^T, Rc = (1 - d)/d * diagApprox, so on the constraint the accelerations differ
//! from the rolling system's by eps = Rc/(A + Rc) times the constraint force's share of them
//! (along M^-1 J^T). MuJoCo 2.2.2 takes diagApprox as dof_invweight0(xc) + dof_invweight0(th)
//! = 1/(M + m) + 1/I = 3.73 (M^-1's diagonal at qpos0, slot vertical, slider at the centre),
//! without the polycoef's R^2, while with J = [1, -R, 0] on (xc, th, x) A = 0.85..1.01 over the
//! L1 box: eps = 3.7e-4..4.4e-4, the L1 floor in th'' (x'' is about 30 times less affected: J has
//! no x entry). The other way round, `joint1="th" joint2="xc" polycoef="0 1/R 0 0 0"`, the same
//! constraint has J = [-1/R, 1, 0], A = 4.2..5.0 against the same diagApprox and
//! eps = 7.5e-5..8.9e-5, five times better conditioned (computed with the model described in the
//! TOML header, not measured in MuJoCo). It is not used: the spec's notes prescribe
//! polycoef (0, R, 0, 0, 0), which makes xc joint1, and the MJCF is not tuned toward agreement.
//!
//! Along a trajectory the leak drives the constraint's own critically damped mode (tc = 2h):
//! a start-up transient O(eps tc) = O(h) in th', then a settled violation eps tc^2 J a0,
//! O(h^2) in the positions. Both are far above RK4's O(h^4) on the finer rungs, so the L3 ladder
//! reads the softness's order (about 1 to 2), not RK4's; the TOML's `why` texts derive each
//! tolerance, from the start with hw_p5's revised L3 criterion.
//!
//! # What the notes get wrong
//!
//! The Newton balances (1)–(5), the explicit rows (460–485, 845–870), both first forms, the
//! three kinetic energies, V, the generalized forces, every printed derivative (724–741,
//! 774–809) and the x equation in all its forms (758, 762–772) are right. The th equation is not:
//! - 827: `+ m g x sin th`, where d/dt dLag/dth' (804) minus dLag/dth (806–809, which carries
//!   `+ m g x sin th`) gives `- m g x sin th`. (827 also drops 804's `3 m R x' th' cos th` to the
//!   correct `2 m th' x' R cos th`, and the th'^2 terms to `- m th'^2 x R sin th`: right.)
//! - 830–835 moves the terms of 827 to the right side but flips only `m R x'' sin th`: the terms
//!   `m th'' R^2`, `m th'' x^2`, `2 m th' x x'`, `2 m th' x' R cos th`, `- m th'^2 x R sin th` and
//!   `m g x sin th` keep their signs (so th'' stays on both sides). 837–841 (2) divides 830–835
//!   by its bracket and carries the same terms.
//!
//! The decoupled rows that follow (845–870) are nonetheless right (they are the Newton rows,
//! 460–485), so "These are the same equations found in part (2)" (872) holds for them, though
//! they do not follow from (1) and (2) as printed.
//!
//! # What the ladder finds
//!
//! Every stage but the three that carry 827–841 agrees on both runs: L1 at the softness floor
//! (th'' 4.0e-4 run_a, 3.8e-4 run_b, x'' 1.3e-5; T 9e-11, the slider's 1e-10 kg m^2), L2 9.2e-7
//! and 3.6e-7 (th'), violation 8.6e-10 m and 5.6e-9 m, L3 orders 1.22 and 1.95 (th' on the finer
//! rungs, the softness's O(tc)), L4 8e-13, the figures the TOML's outside-harness model
//! predicted. `lagrange.coupled.th_eom` departs at L1 in th'' (0.15 of it: the residual is
//! 2 m g x sin th); `th_solved` and `numbered` at L1 in th'' (0.8 of it); all three plateau at L3.
//!
//! The `project` stage is the suite's own Lagrangian (see [`ProjectEnergy`]).

use serde::Deserialize;
use xval::EngineJoint;
use xval::{edit, form, EngineMap};
use xval::{At, Coord, Energy, Form, HarnessError, Input, JointKind, Layout, Lit, Num, Slot, Stage, System};

pub struct MidP2;
pub static SYSTEM: MidP2 = MidP2;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct Params<N = f64> {
    /// Disk mass [kg].
    pub M: N,
    /// Disk's moment of inertia about its centre [kg m^2].
    pub I: N,
    /// Disk radius [m].
    pub R: N,
    /// Slider mass (point mass) [kg].
    pub m: N,
    /// Spring stiffness along the slot, relaxed at x = 0 [N/m].
    pub k: N,
    /// Gravitational acceleration [m/s^2].
    pub g: N,
}

static COORDS: [Coord; 2] = [
    Coord { name: "th", joint: "th", kind: JointKind::Hinge, unit: "rad", axis: [0.0, 1.0, 0.0] },
    Coord { name: "x", joint: "x", kind: JointKind::Slide, unit: "m", axis: [0.0, 0.0, 1.0] },
];
/// The disk centre's slide, tied to `th` by the rolling constraint xc = R th.
static EXTRA: [EngineJoint; 1] = [EngineJoint { joint: "xc", kind: JointKind::Slide }];
static STATE: [Slot; 4] = [Slot::Pos(0), Slot::Pos(1), Slot::Vel(0), Slot::Vel(1)];
static INPUTS: [Input; 1] = [Input { name: "tau", actuator: "tau" }];

impl System for MidP2 {
    type Params = Params;
    const ID: &'static str = "mid_p2_rolling_disk_slot_spring";
    const TITLE: &'static str = "Rolling disk with a spring-loaded slider in a diametral slot (midterm problems 2 and 3)";
    const LAYOUT: Layout = Layout::coords(&COORDS, &STATE).inputs(&INPUTS).extra_joints(&EXTRA);
    const POSITIVE: &'static [&'static str] = &["M", "I", "R", "m"];
    fn configure_model(&self, p: &Params, m: &mut mujoco::Model) -> Result<(), HarnessError> {
        edit::body_mass(m, "disk", p.M)?;
        edit::body_inertia(m, "disk", [p.I; 3])?;
        edit::body_mass(m, "slider", p.m)?;
        // The centre R above the ground (gravity's constant M g R only).
        let disk = m.body_id("disk").ok_or_else(|| HarnessError::Model("no body `disk` in the model".into()))?;
        m.body_pos_mut()[disk] = [0.0, 0.0, p.R];
        edit::joint_spring(m, "x", p.k, 0.0)?;
        // Rolling without slip: xc = 0 + R th (polycoef in eq_data[0..5]).
        let e = m.equality_id("rolling").ok_or_else(|| HarnessError::Model("no equality `rolling` in the model".into()))?;
        let data = &mut m.eq_data_mut()[e];
        data[..5].copy_from_slice(&[0.0, p.R, 0.0, 0.0, 0.0]);
        edit::gravity(m, p.g);
        Ok(())
    }
    /// th to the hinge, x to the slot's slide, and the centre's slide on the constraint at
    /// position and velocity level: xc = R th, xc' = R th'.
    fn to_engine(&self, p: &Params, map: &EngineMap, y: &[f64], qpos: &mut [f64], qvel: &mut [f64]) {
        map.write_coords(y, qpos, qvel);
        qpos[map.extra_qpos[0]] = p.R * y[0];
        qvel[map.extra_dof[0]] = p.R * y[2];
    }
    /// The rolling constraint's violation xc - R th [m].
    fn violation(&self, p: &Params, map: &EngineMap, qpos: &[f64], _qvel: &[f64]) -> Option<f64> {
        Some(qpos[map.extra_qpos[0]] - p.R * qpos[map.qpos[0]])
    }
    fn stages(&self) -> Vec<Stage<Params>> {
        vec![
            Stage::printed(
                "newton.coupled",
                "419-456 (balances 1-5 at 425-456)",
                "Newton's balances (1)-(5) in th'', x'', T, N, Ff: T from (2), Ff from (3) into (5), with (1)",
                form!(Coupled, newton_coupled),
            ),
            Stage::printed("newton.explicit", "458-485", "\"Solving for th'', x'' gives\"", form!(Explicit, newton_explicit)),
            Stage::printed(
                "newton.state",
                "486-574 (rows in the original symbols at 534-574)",
                "the first form in the original symbols",
                form!(State, newton_state),
            ),
            Stage::printed("newton.state.vars", "575-598", "the first form in the state variables x1..x4", form!(State, newton_state_vars)),
            Stage::printed(
                "lagrange.energy",
                "601-630, 681-686, 756-760, 825",
                "T as first printed (slider velocity along and across the slot), V, Qx = 0, Qth = tau",
                Form::energy(LagrangeEnergy),
            ),
            Stage::printed(
                "lagrange.energy.expanded",
                "631-653, 681-686, 756-760, 825",
                "T with the slider's square expanded, V, Qx = 0, Qth = tau",
                Form::energy(LagrangeEnergyExpanded),
            ),
            Stage::printed(
                "lagrange.energy.collected",
                "654-680, 681-721, 756-760, 825",
                "T collected in th'^2 (as in Lag = T - V, 690-721), V, Qx = 0, Qth = tau",
                Form::energy(LagrangeEnergyCollected),
            ),
            Stage::printed(
                "lagrange.coupled.derivatives",
                "723-756 (x), 773-801, 806-823 (th)",
                "d/dt dLag/dq' - dLag/dq = Q from the printed derivatives (729-741; 783-801, 806-809)",
                form!(Coupled, lagrange_derivatives),
            ),
            Stage::printed(
                "lagrange.coupled.x_eom",
                "758 (x), 783-801, 806-823 (th)",
                "the x equation of motion as printed at 758, with the th equation from its derivatives",
                form!(Coupled, lagrange_x_eom),
            ),
            Stage::printed(
                "lagrange.coupled.x_solved",
                "760-766 (x), 783-801, 806-823 (th)",
                "x'' solved, first form (762-766), with the th equation from its derivatives",
                form!(Coupled, lagrange_x_solved),
            ),
            Stage::printed(
                "lagrange.coupled.x_numbered",
                "768-772 (x), 783-801, 806-823 (th)",
                "x'' as numbered, (1) (768-772), with the th equation from its derivatives",
                form!(Coupled, lagrange_x_numbered),
            ),
            Stage::printed(
                "lagrange.coupled.th_expanded",
                "768-772 (x), 802, 806-823 (th)",
                "d/dt dLag/dth' expanded (802) minus dLag/dth (806-809) = tau, with (1)",
                form!(Coupled, lagrange_th_expanded),
            ),
            Stage::printed(
                "lagrange.coupled.th_collected",
                "768-772 (x), 804, 806-823 (th)",
                "d/dt dLag/dth' collected (804) minus dLag/dth (806-809) = tau, with (1)",
                form!(Coupled, lagrange_th_collected),
            ),
            Stage::printed(
                "lagrange.coupled.th_eom",
                "768-772 (x), 825-827 (th)",
                "the th equation of motion as printed at 827, with (1)",
                form!(Coupled, lagrange_th_eom),
            ),
            Stage::printed(
                "lagrange.coupled.th_solved",
                "768-772 (x), 829-835 (th)",
                "th''(I + 2 x m R cos th + M R^2) = ... as printed at 830-835, with (1)",
                form!(Coupled, lagrange_th_solved),
            ),
            Stage::printed(
                "lagrange.coupled.numbered",
                "768-772 (1), 837-841 (2)",
                "(1) and (2) as numbered, the pair the notes decouple",
                form!(Coupled, lagrange_numbered),
            ),
            Stage::printed(
                "lagrange.explicit",
                "843-870",
                "\"substitute (1) into (2), and then (2) into (1) to obtain\"",
                form!(Explicit, lagrange_explicit),
            ),
            Stage::project(
                "project",
                "369-371 (caption), 373-417 (figure labels), 419-456 (free-body forces)",
                "the suite's own Lagrangian from the disk's and the slider's Cartesian positions and the disk's rotation",
                Form::energy(ProjectEnergy),
            ),
        ]
    }
}

// ---------------------------------------------------------------------------------------------
// Problem 2: Newton
// ---------------------------------------------------------------------------------------------

/// The five balances as printed (421: "There are 5 unknowns θ, x, T, N, Ff"):
/// ```text
/// -k x - m g cos th = m (x'' - x th'^2 + R th'' sin th)            (1)  425-430  [slider, along the slot, +up]
/// m g sin th - T = m (R th'' cos th + x th'' + 2 x' th')           (2)  434-439  [slider, tangential to x]
/// -Ff + T cos th + k x sin th = M (R th'')                         (3)  443-448  [disk, horizontal, +right]
/// -M g + N - T sin th + k x cos th = 0                             (4)  452      [disk, vertical, +up]
/// tau + Ff R + T x = I th''                                        (5)  456      [disk, moments about c.g.]
/// ```
/// T is solved from (2) and Ff from (3) (both linear in th'', x'') and put into (5); with (1)
/// these are the two residuals. N, from (4), enters neither.
fn newton_coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, i, rr, m, k, g) = (p.M, p.I, p.R, p.m, p.k, p.g);
    let (th, x, thd, xd, tau) = (s.q[0], s.q[1], s.qd[0], s.qd[1], s.u[0]);
    let (thdd, xdd) = (qdd[0], qdd[1]);
    let t_slot = m * g * th.sin() - m * (rr * thdd * th.cos() + x * thdd + 2.0 * xd * thd); // (2)
    let ff = t_slot * th.cos() + k * x * th.sin() - mm * (rr * thdd); // (3)
    let _n = mm * g + t_slot * th.sin() - k * x * th.cos(); // (4): N, not needed for th'', x''
    r[0] = -k * x - m * g * th.cos() - m * (xdd - x * thd * thd + rr * thdd * th.sin()); // (1)
    r[1] = tau + ff * rr + t_slot * x - i * thdd; // (5)
}

/// The printed decoupled rows, as printed at 460–485 (and identically at 845–870):
/// ```text
/// th''(t) = ( tau + g m R cos th sin th + (g m + R k) x sin th - 2 m (R cos th + x) x' th' )
///           / ( I + M R^2 + m R^2 cos^2 th + m x (2 R cos th + x) )
/// x''(t)  = -g cos th + x (th'^2 - k/m)
///           - R sin th ( tau + k R x sin th + m (R cos th + x) (g sin th - 2 x' th') )
///             / ( I + M R^2 + m R^2 cos^2 th + m x (2 R cos th + x) )
/// ```
/// (The second fraction's numerator is the whole product `R sin th (...)`.)
fn printed_rows<N: Num>(p: &Params<N>, th: N, x: N, thd: N, xd: N, tau: N) -> [N; 2]
where
    f64: Lit<N>,
{
    let (mm, i, rr, m, k, g) = (p.M, p.I, p.R, p.m, p.k, p.g);
    let (s, c) = (th.sin(), th.cos()); // f64::sin_cos is (self.sin(), self.cos())
    let den = i + mm * rr * rr + m * rr * rr * c * c + m * x * (2.0 * rr * c + x);
    let thdd = (tau + g * m * rr * c * s + (g * m + rr * k) * x * s - 2.0 * m * (rr * c + x) * xd * thd) / den;
    let xdd = -g * c + x * (thd * thd - k / m) - rr * s * (tau + k * rr * x * s + m * (rr * c + x) * (g * s - 2.0 * xd * thd)) / den;
    [thdd, xdd]
}

/// "Now we have 5 equations and 5 unknowns. Solving for Üθ, Üx gives" (458): 460–463 and
/// 465–485, see [`printed_rows`].
fn newton_explicit<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let [thdd, xdd] = printed_rows(p, s.q[0], s.q[1], s.qd[0], s.qd[1], s.u[0]);
    qdd[0] = thdd;
    qdd[1] = xdd;
}

/// §2.1.5, in the original symbols (534–574), with (x1, x2, x3, x4) = (th, x, th', x') (488–531):
/// ```text
/// x1' = x3
/// x2' = x4
/// x3' = ( tau + g m R cos th sin th + (g m + R k) x sin th - 2 m (R cos th + x) x' th' )
///       / ( I + M R^2 + m R^2 cos^2 th + m x (2 R cos th + x) )                              551-553
/// x4' = -g cos th + x (th'^2 - k/m)
///       - R sin th ( tau + k R x sin th + m (R cos th + x) (g sin th - 2 x' th') )
///         / ( I + M R^2 + m R^2 cos^2 th + m x (2 R cos th + x) )                            555-572
/// ```
fn newton_state<N: Num>(p: &Params<N>, _t: N, xs: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let (th, x, thd, xd) = (xs[0], xs[1], xs[2], xs[3]);
    let [thdd, xdd] = printed_rows(p, th, x, thd, xd, u[0]);
    dx[0] = thd;
    dx[1] = xd;
    dx[2] = thdd;
    dx[3] = xdd;
}

/// §2.1.5, in the state variables (575–598):
/// ```text
/// x1' = x3
/// x2' = x4
/// x3' = ( tau + g m R cos x1 sin x1 + (g m + R k) x2 sin x1 - 2 m (R cos x1 + x2) x4 x3 )
///       / ( I + M R^2 + m R^2 cos^2 x1 + m x (2 R cos x1 + x2) )                             581-583
/// x4' = -g cos x1 + x2 (x3^2 - k/m)
///       - R sin x1 (tau + k R x2 sin x1 + m (R cos x1 + x2) (g sin x1 - 2 x4 x3))
///         / ( I + M R^2 + m R^2 cos^2 x1 + m x2 (2 R cos x1 + x2) )                          585-596
/// ```
/// 583 prints `m x` in x3''s denominator, where x = x2; 587's raw `x23` is read as x3^2 (the
/// spec's reading: the extraction prints the exponent before the subscript).
fn newton_state_vars<N: Num>(p: &Params<N>, _t: N, xs: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, i, rr, m, k, g) = (p.M, p.I, p.R, p.m, p.k, p.g);
    let (x1, x2, x3, x4, tau) = (xs[0], xs[1], xs[2], xs[3], u[0]);
    let x = x2; // 583's `x`
    dx[0] = x3;
    dx[1] = x4;
    dx[2] = (tau + g * m * rr * x1.cos() * x1.sin() + (g * m + rr * k) * x2 * x1.sin() - 2.0 * m * (rr * x1.cos() + x2) * x4 * x3)
        / (i + mm * rr * rr + m * rr * rr * x1.cos().powi(2) + m * x * (2.0 * rr * x1.cos() + x2));
    dx[3] = -g * x1.cos() + x2 * (x3.powi(2) - k / m)
        - rr * x1.sin() * (tau + k * rr * x2 * x1.sin() + m * (rr * x1.cos() + x2) * (g * x1.sin() - 2.0 * x4 * x3))
            / (i + mm * rr * rr + m * rr * rr * x1.cos().powi(2) + m * x2 * (2.0 * rr * x1.cos() + x2));
}

// ---------------------------------------------------------------------------------------------
// Problem 3: Lagrange
// ---------------------------------------------------------------------------------------------

/// V as printed (683–686): `V = 1/2 k x^2 + m g x cos th`.
fn printed_potential<N: Num>(p: &Params<N::Const>, q: &[N]) -> N
where
    f64: Lit<N::Const>,
{
    let (th, x) = (q[0], q[1]);
    x * x * (0.5 * p.k) + x * th.cos() * (p.m * p.g)
}

/// "Since generalized force is zero for x" (760) and "since Qθ = τ" (825): Q = (tau, 0) on (th, x).
fn printed_forces<N: Num>(s: &At<N>, qf: &mut [N])
where
    f64: Lit<N>,
{
    qf[0] = s.u[0];
    qf[1] = N::from(0.0);
}

/// `lagrange.energy`: T as first printed (603–630),
/// ```text
/// T = 1/2 M (R th')^2 + 1/2 I th'^2 + 1/2 m [ (x' + R th' sin th)^2 + (R th' cos th + x th')^2 ]
/// ```
/// with V (683–686) and Q (756–760, 825).
struct LagrangeEnergy;

impl Energy for LagrangeEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let (th, x, thd, xd) = (q[0], q[1], qd[0], qd[1]);
        let rthd = thd * p.R;
        let along = xd + rthd * th.sin();
        let across = rthd * th.cos() + x * thd;
        rthd * rthd * (0.5 * p.M) + thd * thd * (0.5 * p.I) + (along * along + across * across) * (0.5 * p.m)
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
        printed_forces(s, qf);
    }
}

/// `lagrange.energy.expanded`: T as printed at 631–653,
/// ```text
/// T = 1/2 M (R th')^2 + 1/2 I th'^2 + 1/2 m [ x'^2 + 2 R x' th' sin th + R^2 th'^2 + x^2 th'^2 + 2 x th'^2 R cos th ]
/// ```
struct LagrangeEnergyExpanded;

impl Energy for LagrangeEnergyExpanded {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let (th, x, thd, xd) = (q[0], q[1], qd[0], qd[1]);
        let rr = p.R;
        let rthd = thd * rr;
        let bracket =
            xd * xd + xd * thd * th.sin() * (2.0 * rr) + thd * thd * (rr * rr) + x * x * thd * thd + x * thd * thd * th.cos() * (2.0 * rr);
        rthd * rthd * (0.5 * p.M) + thd * thd * (0.5 * p.I) + bracket * (0.5 * p.m)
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
        printed_forces(s, qf);
    }
}

/// `lagrange.energy.collected`: T as printed at 654–680 (and in Lag = T - V, 690–721),
/// ```text
/// T = 1/2 M (R th')^2 + 1/2 I th'^2 + 1/2 m x'^2 + m R x' th' sin th + 1/2 m th'^2 (R^2 + x^2 + 2 x R cos th)
/// Lag = T - 1/2 k x^2 - m g x cos th
/// ```
struct LagrangeEnergyCollected;

impl Energy for LagrangeEnergyCollected {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let (th, x, thd, xd) = (q[0], q[1], qd[0], qd[1]);
        let rr = p.R;
        let rthd = thd * rr;
        rthd * rthd * (0.5 * p.M)
            + thd * thd * (0.5 * p.I)
            + xd * xd * (0.5 * p.m)
            + xd * thd * th.sin() * (p.m * rr)
            + thd * thd * (x * x + x * th.cos() * (2.0 * rr) + rr * rr) * (0.5 * p.m)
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
        printed_forces(s, qf);
    }
}

/// The x equation from its printed derivatives, "d/dt dLag/dx' - dLag/dx = Qx" (745–756), Qx = 0:
/// ```text
/// dLag/dx'       = m x' + m R th' sin th                                  724-727
/// d/dt dLag/dx'  = m x'' + m R th'' sin th + m R th'^2 cos th             729-736
/// dLag/dx        = m th'^2 (x + R cos th) - k x - m g cos th              738-741
/// ```
fn x_from_derivatives<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N]) -> N
where
    f64: Lit<N>,
{
    let (rr, m, k, g) = (p.R, p.m, p.k, p.g);
    let (th, x, thd) = (s.q[0], s.q[1], s.qd[0]);
    let (thdd, xdd) = (qdd[0], qdd[1]);
    let ddt = m * xdd + m * rr * thdd * th.sin() + m * rr * thd * thd * th.cos();
    let dldx = m * thd * thd * (x + rr * th.cos()) - k * x - m * g * th.cos();
    ddt - dldx - 0.0
}

/// x equation of motion as printed (758):
/// ```text
/// m x'' + m R th'' sin th + m R th'^2 cos th - m th'^2 (x + R cos th) + k x + m g cos th = 0
/// ```
fn x_eom_758<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N]) -> N
where
    f64: Lit<N>,
{
    let (rr, m, k, g) = (p.R, p.m, p.k, p.g);
    let (th, x, thd) = (s.q[0], s.q[1], s.qd[0]);
    let (thdd, xdd) = (qdd[0], qdd[1]);
    m * xdd + m * rr * thdd * th.sin() + m * rr * thd * thd * th.cos() - m * thd * thd * (x + rr * th.cos()) + k * x + m * g * th.cos()
}

/// x'' solved, first form (762–766):
/// ```text
/// x'' = -R th'' sin th - R th'^2 cos th + th'^2 (x + R cos th) - (k/m) x - g cos th
/// ```
fn x_solved_762<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N]) -> N
where
    f64: Lit<N>,
{
    let (rr, m, k, g) = (p.R, p.m, p.k, p.g);
    let (th, x, thd) = (s.q[0], s.q[1], s.qd[0]);
    let (thdd, xdd) = (qdd[0], qdd[1]);
    xdd - (-rr * thdd * th.sin() - rr * thd * thd * th.cos() + thd * thd * (x + rr * th.cos()) - (k / m) * x - g * th.cos())
}

/// x'' as numbered, (1) (768–772):
/// ```text
/// x'' = -R th'' sin th + th'^2 x - (k/m) x - g cos th                        (1)
/// ```
fn x_numbered_1<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N]) -> N
where
    f64: Lit<N>,
{
    let (rr, m, k, g) = (p.R, p.m, p.k, p.g);
    let (th, x, thd) = (s.q[0], s.q[1], s.qd[0]);
    let (thdd, xdd) = (qdd[0], qdd[1]);
    xdd - (-rr * thdd * th.sin() + thd * thd * x - (k / m) * x - g * th.cos())
}

/// dLag/dth as printed (806–809): `m R x' th' cos th - m th'^2 x R sin th + m g x sin th`.
fn dlag_dth_809<N: Num>(p: &Params<N>, s: &At<N>) -> N
where
    f64: Lit<N>,
{
    let (rr, m, g) = (p.R, p.m, p.g);
    let (th, x, thd, xd) = (s.q[0], s.q[1], s.qd[0], s.qd[1]);
    m * rr * xd * thd * th.cos() - m * thd * thd * x * rr * th.sin() + m * g * x * th.sin()
}

/// The th equation from its printed derivatives, "d/dt dLag/dth' - dLag/dth = Qth" (812–823),
/// Qth = tau (825):
/// ```text
/// dLag/dth'      = M R^2 th' + I th' + m R x' sin th + m th' (R^2 + x^2 + 2 x R cos th)                 774-782
/// d/dt dLag/dth' = M R^2 th'' + I th'' + m R x'' sin th + m R x' th' cos th + m th'' (R^2 + x^2 + 2 x R cos th)
///                  + m th' (2 x x' + 2 x' R cos th - 2 x R th' sin th)                                  783-801
/// dLag/dth       = m R x' th' cos th - m th'^2 x R sin th + m g x sin th                                806-809
/// ```
fn th_from_derivatives<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N]) -> N
where
    f64: Lit<N>,
{
    let (mm, i, rr, m) = (p.M, p.I, p.R, p.m);
    let (th, x, thd, xd, tau) = (s.q[0], s.q[1], s.qd[0], s.qd[1], s.u[0]);
    let (thdd, xdd) = (qdd[0], qdd[1]);
    let ddt = mm * rr * rr * thdd
        + i * thdd
        + m * rr * xdd * th.sin()
        + m * rr * xd * thd * th.cos()
        + m * thdd * (rr * rr + x * x + 2.0 * x * rr * th.cos())
        + m * thd * (2.0 * x * xd + 2.0 * xd * rr * th.cos() - 2.0 * x * rr * thd * th.sin());
    ddt - dlag_dth_809(p, s) - tau
}

/// d/dt dLag/dth' expanded (802):
/// ```text
/// M R^2 th'' + I th'' + m R x'' sin th + m R x' th' cos th + m th'' R^2 + m th'' x^2 + 2 m th'' x R cos th
///   + 2 m th' x x' + 2 m th' x' R cos th - 2 m x R th'^2 sin th
/// ```
/// minus dLag/dth (806–809) = tau.
fn th_expanded_802<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N]) -> N
where
    f64: Lit<N>,
{
    let (mm, i, rr, m) = (p.M, p.I, p.R, p.m);
    let (th, x, thd, xd, tau) = (s.q[0], s.q[1], s.qd[0], s.qd[1], s.u[0]);
    let (thdd, xdd) = (qdd[0], qdd[1]);
    let ddt = mm * rr * rr * thdd
        + i * thdd
        + m * rr * xdd * th.sin()
        + m * rr * xd * thd * th.cos()
        + m * thdd * rr * rr
        + m * thdd * x * x
        + 2.0 * m * thdd * x * rr * th.cos()
        + 2.0 * m * thd * x * xd
        + 2.0 * m * thd * xd * rr * th.cos()
        - 2.0 * m * x * rr * thd * thd * th.sin();
    ddt - dlag_dth_809(p, s) - tau
}

/// d/dt dLag/dth' collected (804):
/// ```text
/// M R^2 th'' + I th'' + m R x'' sin th + 3 m R x' th' cos th + m th'' R^2 + m th'' x^2 + 2 m th'' x R cos th
///   + 2 m th' x x' - 2 m x R th'^2 sin th
/// ```
/// minus dLag/dth (806–809) = tau.
fn th_collected_804<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N]) -> N
where
    f64: Lit<N>,
{
    let (mm, i, rr, m) = (p.M, p.I, p.R, p.m);
    let (th, x, thd, xd, tau) = (s.q[0], s.q[1], s.qd[0], s.qd[1], s.u[0]);
    let (thdd, xdd) = (qdd[0], qdd[1]);
    let ddt = mm * rr * rr * thdd
        + i * thdd
        + m * rr * xdd * th.sin()
        + 3.0 * m * rr * xd * thd * th.cos()
        + m * thdd * rr * rr
        + m * thdd * x * x
        + 2.0 * m * thdd * x * rr * th.cos()
        + 2.0 * m * thd * x * xd
        - 2.0 * m * x * rr * thd * thd * th.sin();
    ddt - dlag_dth_809(p, s) - tau
}

/// The th equation of motion as printed (827), "Hence, since Qθ = τ then":
/// ```text
/// M R^2 th'' + I th'' + m R x'' sin th + m th'' R^2 + m th'' x^2 + 2 x m th'' R cos th + 2 m th' x x'
///   + 2 m th' x' R cos th - m th'^2 x R sin th + m g x sin th = tau
/// ```
/// (804 minus 806–809 gives `- m g x sin th`.)
fn th_eom_827<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N]) -> N
where
    f64: Lit<N>,
{
    let (mm, i, rr, m, g) = (p.M, p.I, p.R, p.m, p.g);
    let (th, x, thd, xd, tau) = (s.q[0], s.q[1], s.qd[0], s.qd[1], s.u[0]);
    let (thdd, xdd) = (qdd[0], qdd[1]);
    mm * rr * rr * thdd
        + i * thdd
        + m * rr * xdd * th.sin()
        + m * thdd * rr * rr
        + m * thdd * x * x
        + 2.0 * x * m * thdd * rr * th.cos()
        + 2.0 * m * thd * x * xd
        + 2.0 * m * thd * xd * rr * th.cos()
        - m * thd * thd * x * rr * th.sin()
        + m * g * x * th.sin()
        - tau
}

/// The right side printed at 835 and in (2)'s numerator (838):
/// ```text
/// tau - m R x'' sin th + m th'' R^2 + m th'' x^2 + 2 m th' x x' + 2 m th' x' R cos th - m th'^2 x R sin th + m g x sin th
/// ```
fn rhs_835<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N]) -> N
where
    f64: Lit<N>,
{
    let (rr, m, g) = (p.R, p.m, p.g);
    let (th, x, thd, xd, tau) = (s.q[0], s.q[1], s.qd[0], s.qd[1], s.u[0]);
    let (thdd, xdd) = (qdd[0], qdd[1]);
    tau - m * rr * xdd * th.sin() + m * thdd * rr * rr + m * thdd * x * x + 2.0 * m * thd * x * xd + 2.0 * m * thd * xd * rr * th.cos()
        - m * thd * thd * x * rr * th.sin()
        + m * g * x * th.sin()
}

/// The bracket printed at 832 and as (2)'s denominator (840): `I + 2 x m R cos th + M R^2`.
fn bracket_832<N: Num>(p: &Params<N>, s: &At<N>) -> N
where
    f64: Lit<N>,
{
    let (th, x) = (s.q[0], s.q[1]);
    p.I + 2.0 * x * p.m * p.R * th.cos() + p.M * p.R * p.R
}

/// 830–835, "or":
/// ```text
/// th'' (I + 2 x m R cos th + M R^2)
///   = tau - m R x'' sin th + m th'' R^2 + m th'' x^2 + 2 m th' x x' + 2 m th' x' R cos th - m th'^2 x R sin th + m g x sin th
/// ```
fn th_solved_830<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N]) -> N
where
    f64: Lit<N>,
{
    qdd[0] * bracket_832(p, s) - rhs_835(p, s, qdd)
}

/// (2) as numbered (837–841):
/// ```text
/// th'' = ( tau - m R x'' sin th + m th'' R^2 + m th'' x^2 + 2 m th' x x' + 2 m th' x' R cos th
///          - m th'^2 x R sin th + m g x sin th ) / ( I + 2 x m R cos th + M R^2 )          (2)
/// ```
fn th_numbered_2<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N]) -> N
where
    f64: Lit<N>,
{
    qdd[0] - rhs_835(p, s, qdd) / bracket_832(p, s)
}

/// x (745–756 from 729–741) with th (812–823 from 783–801, 806–809).
fn lagrange_derivatives<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    r[0] = th_from_derivatives(p, s, qdd);
    r[1] = x_from_derivatives(p, s, qdd);
}

/// x: 758 ([`x_eom_758`]); th from its derivatives ([`th_from_derivatives`]).
fn lagrange_x_eom<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    r[0] = th_from_derivatives(p, s, qdd);
    r[1] = x_eom_758(p, s, qdd);
}

/// x: 762–766 ([`x_solved_762`]); th from its derivatives.
fn lagrange_x_solved<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    r[0] = th_from_derivatives(p, s, qdd);
    r[1] = x_solved_762(p, s, qdd);
}

/// x: (1) at 768–772 ([`x_numbered_1`]); th from its derivatives.
fn lagrange_x_numbered<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    r[0] = th_from_derivatives(p, s, qdd);
    r[1] = x_numbered_1(p, s, qdd);
}

/// th: 802 minus 806–809 ([`th_expanded_802`]); x: (1).
fn lagrange_th_expanded<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    r[0] = th_expanded_802(p, s, qdd);
    r[1] = x_numbered_1(p, s, qdd);
}

/// th: 804 minus 806–809 ([`th_collected_804`]); x: (1).
fn lagrange_th_collected<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    r[0] = th_collected_804(p, s, qdd);
    r[1] = x_numbered_1(p, s, qdd);
}

/// th: 827 ([`th_eom_827`]); x: (1).
fn lagrange_th_eom<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    r[0] = th_eom_827(p, s, qdd);
    r[1] = x_numbered_1(p, s, qdd);
}

/// th: 830–835 ([`th_solved_830`]); x: (1).
fn lagrange_th_solved<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    r[0] = th_solved_830(p, s, qdd);
    r[1] = x_numbered_1(p, s, qdd);
}

/// (1) (768–772) and (2) (837–841), "To decouple Eqs. (1) and (2)" (843).
fn lagrange_numbered<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    r[0] = th_numbered_2(p, s, qdd);
    r[1] = x_numbered_1(p, s, qdd);
}

/// "To decouple Eqs. (1) and (2), substitute (1) into (2), and then (2) into (1) to obtain"
/// (843): 845–848 and 850–870, the same expressions as the Newton rows (see [`printed_rows`]).
fn lagrange_explicit<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let [thdd, xdd] = printed_rows(p, s.q[0], s.q[1], s.qd[0], s.qd[1], s.u[0]);
    qdd[0] = thdd;
    qdd[1] = xdd;
}

/// The suite's derivation, from the spec's geometry (drawing plane, x right, y up): the disk
/// centre at c = (R th, R) (rolling without slip, clockwise th carries it to +x), the slider at
/// p = c + x e, e = (sin th, cos th), the disk turning at th'. Velocities by the chain rule:
/// c' = (R th', 0), p' = (R th' + x' sin th + x th' cos th, x' cos th - x th' sin th).
/// T = 1/2 M |c'|^2 + 1/2 I th'^2 + 1/2 m |p'|^2 (a point slider: no rotational inertia).
/// V = 1/2 k x^2 (the spring between the slider and the centre, relaxed at x = 0) + M g c_y +
/// m g p_y. Virtual work: tau dth (the torque on the disk); the ground's friction and normal
/// force act at the contact point, whose velocity is zero when rolling without slip, and the
/// slot's normal force does no net work (equal and opposite on slider and disk at the same
/// point, zero relative velocity across the slot). Hence Q = (tau, 0) on (th, x). Lagrange's
/// equations by the harness.
struct ProjectEnergy;

impl Energy for ProjectEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let (th, x, thd, xd) = (q[0], q[1], qd[0], qd[1]);
        let (s, c) = (th.sin(), th.cos());
        let vc_x = thd * p.R;
        let vp_x = thd * p.R + xd * s + x * thd * c;
        let vp_y = xd * c - x * thd * s;
        vc_x * vc_x * (0.5 * p.M) + thd * thd * (0.5 * p.I) + (vp_x * vp_x + vp_y * vp_y) * (0.5 * p.m)
    }
    fn potential<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let (th, x) = (q[0], q[1]);
        let py = x * th.cos() + p.R;
        x * x * (0.5 * p.k) + py * (p.m * p.g) + p.M * p.g * p.R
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
    use xval::data::config::SystemConfig;

    fn nominal() -> Params {
        let path = crate::data_dir().join("mid_p2_rolling_disk_slot_spring.toml");
        let cfg = SystemConfig::load(&path).unwrap();
        cfg.params["nominal"].clone().try_into().unwrap()
    }

    const STATES: [[f64; 5]; 4] = [
        // th, x, th', x', tau
        [0.25, 0.07, 0.0, 0.0, 0.0],
        [0.8, -0.15, 1.3, 0.4, 0.5],
        [-2.0, 0.3, -5.0, 2.0, -0.8],
        [3.0, -0.3, 4.0, -1.5, 0.2],
    ];

    fn accel(f: Form<Params>, p: &Params, st: &[f64; 5]) -> [f64; 2] {
        let f = f.bind(p, 2, &STATE);
        let y = [st[0], st[1], st[2], st[3]];
        let mut dy = [0.0; 4];
        f.eval(0.0, &y, &[st[4]], &mut dy).unwrap();
        [dy[2], dy[3]]
    }

    /// The project's Lagrangian gives the accelerations of the notes' five Newton balances, and
    /// the printed explicit rows; the Newton balances solved as a 5x5 system (th'', x'', T, N,
    /// Ff) by elimination here give the same.
    #[test]
    fn project_agrees_with_the_newton_balances_and_the_explicit_rows() {
        let p = nominal();
        for st in &STATES {
            let proj = accel(Form::energy(ProjectEnergy), &p, st);
            let newton = accel(Form::Coupled(newton_coupled), &p, st);
            let rows = printed_rows(&p, st[0], st[1], st[2], st[3], st[4]);
            for i in 0..2 {
                let sc = proj[i].abs().max(1.0);
                assert!((proj[i] - newton[i]).abs() <= 1e-11 * sc, "{st:?}: project {proj:?} vs newton {newton:?}");
                assert!((proj[i] - rows[i]).abs() <= 1e-11 * sc, "{st:?}: project {proj:?} vs rows {rows:?}");
            }
        }
    }

    /// 827's `+ m g x sin th` is the only difference between 827 and the th equation from its
    /// own derivatives (804 minus 806-809): their residuals differ by exactly 2 m g x sin th.
    #[test]
    fn eq_827_differs_from_its_derivatives_by_twice_the_gravity_term() {
        let p = nominal();
        for st in &STATES {
            let (q, qd, u) = ([st[0], st[1]], [st[2], st[3]], [st[4]]);
            let s = At { t: 0.0, q: &q, qd: &qd, u: &u };
            let qdd = [1.7, -0.4];
            let d = th_eom_827(&p, &s, &qdd) - th_collected_804(&p, &s, &qdd);
            let expect = 2.0 * p.m * p.g * st[1] * st[0].sin();
            assert!((d - expect).abs() <= 1e-12, "{d} vs {expect}");
        }
    }
}
