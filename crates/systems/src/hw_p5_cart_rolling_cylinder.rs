//! `hw_p5_cart_rolling_cylinder`: a cart of mass M on a smooth floor, pushed by F(t), carrying a
//! cylinder (m, R, Ig) that rolls without slip on the cart's top and is tied to a post on the
//! cart by a spring k and a damper b at its axle (notes §3.1.5, lines 5640–6200, and §3.2.6,
//! lines 8148–8551; spec `hw_p5_cart_rolling_cylinder.md`).
//!
//! Coordinates: x, the cart's position, and th, the cylinder's rotation from the spring-relaxed
//! configuration, clockwise as drawn, so that the axle sits R th ahead of the relaxed position
//! relative to the cart. The notes' state is x1 = x, x2 = th, x3 = x', x4 = th'; Io = Ig + m R^2.
//! Stage prefixes: `newton.*` the first HW set, `set1_lagrange.*` its "Solving using Lagrangian
//! method", `lagrange.*` the second HW set.
//!
//! # The MJCF (spec option B) and what the soft constraint costs
//!
//! MuJoCo has no rolling joint. The cylinder body carries a slide `s` (the axle relative to the
//! cart; joint stiffness k and damping b are the spring and the damper, deflection s) and a hinge
//! `phi` (its rotation, the notes' th), tied by the equality `s = R phi`
//! (`polycoef="0 R 0 0 0"`), stiffened to `solimp` d = 0.9999 (MuJoCo's largest impedance) and
//! `solref` time constant 2 x timestep (critically damped; MuJoCo's refsafe raises any smaller
//! time constant to 2 h, so on every L3 rung tc = 2 h: the rungs stiffen the constraint as they
//! shrink the step). `to_engine` writes qpos[s] = R th, qvel[s] = R th', so every L1 sample and
//! every initial state satisfies the constraint at position and velocity level; th, th', th''
//! are read from `phi`; [`System::violation`] is s - R phi.
//!
//! For one equality row MuJoCo's constraint force is f = -(A + Rc)^-1 (J a0 - aref), with
//! A = J M^-1 J^T, Rc = (1 - d)/d * diagApprox and aref = -(2/tc) e' - e/tc^2 (e = s - R phi).
//! At a state on the constraint (e = e' = 0) the relative acceleration is therefore not zero
//! but eps J a0, eps = Rc / (A + Rc), and the accelerations differ from the rolling system's
//! along M^-1 J^T only. Worked out for this model (J = [0, 1, -R] on (x, s, phi)): th'' is off
//! by exactly -eps of itself at every state (Ig A M m = M Io + Ig m), x'' by 0.69 eps of itself
//! when unforced. MuJoCo 2.2.2 takes diagApprox for a joint equality as the sum of the two
//! joints' `dof_invweight0` *without* the polycoef factor R^2: 1.53 + 1/Ig = 155.8 (set solid)
//! against A = (M+m)/(M m) + R^2/Ig = 3.75, so eps = 4.1e-3 (solid) and 3.5e-3 (tube) although
//! 1 - d = 1e-4. That is the L1 floor of every stage that describes the rolling system.
//! (Written the other way round, `joint1="phi" joint2="s" polycoef="0 1/R 0 0 0"`, the same
//! constraint has A = 260 against the same diagApprox, eps = 6.0e-5, and every figure below
//! shrinks 69 times: measured outside the harness, not used, since the spec prescribes the form
//! above and the MJCF is not tuned toward agreement.)
//!
//! Along a trajectory the same leak drives the constraint's own mode, critically damped at tc.
//! From a start on the constraint (e = e' = 0) it rises as e' = eps g t e^(-t/tc), g the
//! unconstrained relative acceleration, so for a few tc the velocities are off by up to
//! (R/Ig)/A eps g tc/e in th' (1.1e-4 rad/s at tc = 2e-3 in run_d); then e settles at
//! eps tc^2 g (about 1e-7 m), which moves phi by (R/Ig) e/A, and the spring acts on
//! s = R phi + e, a relative stiffness change of eps tc^2 (M + m) k/(M m) = 9e-7 at tc = 2e-3,
//! a slow phase drift. Since tc = 2 h on every rung, the engine departs from the rolling system
//! by O(h) in the velocities (the start-up transient) and O(h^2) in the positions, while RK4's
//! own O(h^4) error is far smaller on every rung. Measured outside the harness (MuJoCo with
//! refsafe disabled against an h = 1e-5 RK4 of [`ProjectEnergy`]'s equations, run_d): at a fixed
//! tc the errors are the same to four digits for h = 2e-3..2.5e-4, and at a fixed h halving tc
//! halves the th' error and quarters the th error and the violation. So the L3 ladder converges
//! (fitted order 1 to 3, by where the output grid meets the transient), and its floor at every
//! rung is this softness, not a model mismatch.
//!
//! # What the notes get wrong
//!
//! - Newton set, (4) at 5801–5807: `- Ig th''` where the line before it (5792–5799, from
//!   H = Ig th''/R) gives `+ Ig th''`. The decoupled rows (5837–5898) and the state rows
//!   (5951–5986) follow from it: the x'' numerator's `Ig [k R th + b R th']` should be
//!   `- Ig [...]` and both denominators `M Io - Ig m` should be `M Io + Ig m` (the th''
//!   numerator is right). The second set prints the same rows (8450–8461, 8530–8549), which
//!   are not the decoupling of its own Lagrange equations.
//! - Both Lagrangian derivations: Qx = F + b R th' + k R th (6096–6107, 8344–8355). The spring
//!   and damper act between the cart's post and the axle; their virtual work is
//!   -(k R th + b R th') R dth, with no dx part (the spring's energy is in V already, and the
//!   damper is in Fth). T and V are right, so L1's `T` and `V` agree and the defect is the
//!   generalized force. The th equation is right, and the notes' closing remark "Which is the
//!   same as Eq. (5) above" (6200) holds.
//!
//! The `project` stage is the suite's own Lagrangian (see [`ProjectEnergy`]).

use serde::Deserialize;
use xval::EngineJoint;
use xval::{edit, form, EngineMap};
use xval::{At, Coord, Energy, Form, HarnessError, Input, JointKind, Layout, Lit, Num, Slot, Stage, System};

pub struct HwP5;
pub static SYSTEM: HwP5 = HwP5;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct Params<N = f64> {
    /// Cart mass [kg].
    pub M: N,
    /// Cylinder mass [kg].
    pub m: N,
    /// Cylinder radius [m].
    pub R: N,
    /// Cylinder's centroidal moment of inertia about its axis [kg m^2].
    pub Ig: N,
    /// Spring stiffness, axle to post [N/m].
    pub k: N,
    /// Damper coefficient, axle to post [N s/m].
    pub b: N,
    /// Gravity (sets normal forces only; enters no equation) [m/s^2].
    pub g: N,
}

impl<N: Num> Params<N>
where
    f64: Lit<N>,
{
    /// Io = Ig + m R^2 ("Let Ig + mR2 = Io", 5781).
    fn io(&self) -> N {
        self.Ig + self.m * self.R * self.R
    }
}

static COORDS: [Coord; 2] = [
    Coord { name: "x", joint: "x", kind: JointKind::Slide, unit: "m", axis: [1.0, 0.0, 0.0] },
    Coord { name: "th", joint: "phi", kind: JointKind::Hinge, unit: "rad", axis: [0.0, 1.0, 0.0] },
];
/// The axle's slide relative to the cart, tied to `phi` by the rolling constraint s = R phi.
static EXTRA: [EngineJoint; 1] = [EngineJoint { joint: "s", kind: JointKind::Slide }];
static STATE: [Slot; 4] = [Slot::Pos(0), Slot::Pos(1), Slot::Vel(0), Slot::Vel(1)];
static INPUTS: [Input; 1] = [Input { name: "F", actuator: "F" }];

impl System for HwP5 {
    type Params = Params;
    const ID: &'static str = "hw_p5_cart_rolling_cylinder";
    const TITLE: &'static str =
        "Cart with a cylinder rolling on it, tied to the cart by a spring and damper (HW 1 problem 5, HW 2 problem 5)";
    const LAYOUT: Layout = Layout::coords(&COORDS, &STATE).inputs(&INPUTS).extra_joints(&EXTRA);
    // The printed decoupled rows divide by M Io - Ig m = M Ig + m (M R^2 - Ig).
    const POSITIVE: &'static [&'static str] = &["M", "m", "R", "Ig"];
    fn check_params(&self, p: &Params) -> Result<(), String> {
        let den = p.M * p.io() - p.Ig * p.m;
        if !(den.is_finite() && den > 0.0) {
            return Err(format!("M Io - Ig m must be positive (the printed decoupled rows divide by it), got {den}"));
        }
        Ok(())
    }
    fn configure_model(&self, p: &Params, m: &mut mujoco::Model) -> Result<(), HarnessError> {
        edit::body_mass(m, "cart", p.M)?;
        edit::body_mass(m, "cylinder", p.m)?;
        edit::body_inertia(m, "cylinder", [p.Ig; 3])?;
        // The axle R above the cart's top surface (geometry only: nothing moves vertically).
        let cyl = m.body_id("cylinder").ok_or_else(|| HarnessError::Model("no body `cylinder` in the model".into()))?;
        m.body_pos_mut()[cyl] = [0.0, 0.0, p.R];
        edit::joint_spring(m, "s", p.k, 0.0)?;
        let s = m.joint_id("s").ok_or_else(|| HarnessError::Model("no joint `s` in the model".into()))?;
        let dof = m.jnt_dofadr(s);
        m.dof_damping_mut()[dof] = p.b;
        // Rolling without slip: s = 0 + R phi (polycoef in eq_data[0..5]).
        let e = m.equality_id("rolling").ok_or_else(|| HarnessError::Model("no equality `rolling` in the model".into()))?;
        let data = &mut m.eq_data_mut()[e];
        data[..5].copy_from_slice(&[0.0, p.R, 0.0, 0.0, 0.0]);
        edit::gravity(m, p.g);
        Ok(())
    }
    /// x to the cart's slide, th to the hinge phi, and the axle's slide on the constraint at
    /// position and velocity level: s = R th, s' = R th'.
    fn to_engine(&self, p: &Params, map: &EngineMap, y: &[f64], qpos: &mut [f64], qvel: &mut [f64]) {
        map.write_coords(y, qpos, qvel);
        qpos[map.extra_qpos[0]] = p.R * y[1];
        qvel[map.extra_dof[0]] = p.R * y[3];
    }
    /// The rolling constraint's violation s - R phi [m].
    fn violation(&self, p: &Params, map: &EngineMap, qpos: &[f64], _qvel: &[f64]) -> Option<f64> {
        Some(qpos[map.extra_qpos[0]] - p.R * qpos[map.qpos[1]])
    }
    fn stages(&self) -> Vec<Stage<Params>> {
        vec![
            Stage::printed(
                "newton.coupled",
                "5728-5813 (final EQM 4, 5 at 5801-5813)",
                "Newton's laws on cart and cylinder, H eliminated: the final EQM (4), (5)",
                form!(Coupled, newton_coupled),
            ),
            Stage::printed(
                "newton.explicit",
                "5814-5898 (final EQM at 5885-5898)",
                "\"Decouple the ODE's\": the final EQM",
                form!(Explicit, newton_explicit),
            ),
            Stage::printed(
                "newton.state",
                "5900-5988 (rows in x1..x4 at 5975-5986)",
                "the state-space form in the state variables x1..x4",
                form!(State, newton_state),
            ),
            Stage::printed(
                "set1_lagrange.energy",
                "5989-6068, 6094-6107, 6171-6179",
                "T, V and Qx = F + b R th' + k R th, Fth = -b R^2 th' of the Lagrangian check",
                Form::energy(LagrangeEnergy),
            ),
            Stage::printed(
                "set1_lagrange.coupled",
                "6069-6198 (x'' at 6113-6116, th'' at 6190-6198)",
                "Lagrange's equations as printed, solved for x'' and th''",
                form!(Coupled, set1_lagrange_coupled),
            ),
            Stage::printed(
                "lagrange.energy",
                "8238-8317, 8342-8355, 8419-8427",
                "T, V and Qx = F + b R th' + k R th, Fth = -b R^2 th' of the second HW set",
                Form::energy(LagrangeEnergy),
            ),
            Stage::printed(
                "lagrange.coupled",
                "8319-8446 (x'' at 8361-8364, th'' at 8438-8446)",
                "Lagrange's equations as printed, solved for x'' and th''",
                form!(Coupled, lagrange_coupled),
            ),
            Stage::printed(
                "lagrange.explicit",
                "8448-8461",
                "\"By decoupling the 2 equations of motion we obtain\"",
                form!(Explicit, lagrange_explicit),
            ),
            Stage::printed(
                "lagrange.state",
                "8463-8551 (rows in x1..x4 at 8538-8549)",
                "the first-order form in the state variables x1..x4",
                form!(State, lagrange_state),
            ),
            Stage::project(
                "project",
                "3352-3356, 6297-6316 (caption and figure labels), 5728-5761 (free-body forces)",
                "the suite's own Lagrangian from the cart's and the cylinder's positions and rotation",
                Form::energy(ProjectEnergy),
            ),
        ]
    }
}

/// The final EQM of the Newton set, as printed:
/// ```text
/// x''  = (R F(t) + k R^2 th + b R^2 th' - Ig th'') / (M R)          (4)  5801-5807
/// th'' = -(m R x'' + k R^2 th + b R^2 th') / Io                     (5)  5809-5813
/// ```
/// (4) follows 5792–5799, `x'' = (F(t) + k R th + b R th' + Ig th''/R) / M`, which has `+ Ig th''`.
fn newton_coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, rr, ig, k, b) = (p.M, p.m, p.R, p.Ig, p.k, p.b);
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    let (xdd, thdd) = (qdd[0], qdd[1]);
    r[0] = xdd - (rr * f + k * rr * rr * th + b * rr * rr * thd - ig * thdd) / (mm * rr);
    r[1] = thdd + (m * rr * xdd + k * rr * rr * th + b * rr * rr * thd) / p.io();
}

/// "Therefore, the final EQM are" (5885):
/// ```text
/// x''  = (Io F(t) + k Io R th + b Io R th' + Ig [k R th + b R th']) / (M Io - Ig m)              5887-5893
/// th'' = (-m R F(t) - m k R^2 th - m b R^2 th' - M k R^2 th - M b R^2 th') / (M Io - Ig m)       5895-5898
/// ```
fn newton_explicit<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    decoupled_rows(p, th, thd, f, qdd);
}

/// The printed decoupled rows (5887–5898; 5837–5844 and 5880–5883; 8450–8461; the state rows
/// 5967–5972, 5981–5986, 8530–8535, 8544–8549 print the same expressions, th = x2, th' = x4).
fn decoupled_rows<N: Num>(p: &Params<N>, th: N, thd: N, f: N, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, rr, ig, k, b) = (p.M, p.m, p.R, p.Ig, p.k, p.b);
    let io = p.io();
    let den = mm * io - ig * m;
    qdd[0] = (io * f + k * io * rr * th + b * io * rr * thd + ig * (k * rr * th + b * rr * thd)) / den;
    qdd[1] = (-m * rr * f - m * k * rr * rr * th - m * b * rr * rr * thd - mm * k * rr * rr * th - mm * b * rr * rr * thd) / den;
}

/// The state rows in the state variables (5981–5986):
/// ```text
/// x1' = x3
/// x2' = x4
/// x3' = (Io F(t) + k Io R x2 + b Io R x4 + Ig [k R x2 + b R x4]) / (M Io - Ig m)
/// x4' = (-m R F(t) - m k R^2 x2 - m b R^2 x4 - M k R^2 x2 - M b R^2 x4) / (M Io - Ig m)
/// ```
fn newton_state<N: Num>(p: &Params<N>, _t: N, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    state_rows(p, x, u, dx);
}

/// The second set prints the same rows (8544–8549).
fn lagrange_state<N: Num>(p: &Params<N>, _t: N, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    state_rows(p, x, u, dx);
}

fn state_rows<N: Num>(p: &Params<N>, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    dx[0] = x[2];
    dx[1] = x[3];
    let mut acc = [N::from(0.0); 2];
    decoupled_rows(p, x[1], x[3], u[0], &mut acc);
    dx[2] = acc[0];
    dx[3] = acc[1];
}

/// The energies and generalized forces as printed (both sets print the same):
/// ```text
/// T = 1/2 M x'^2 + 1/2 m (x' + R th')^2 + 1/2 Ig th'^2                       5991-6009, 8240-8258
/// V = 1/2 k (R th)^2                                                         6011-6014, 8260-8263
/// Qx  = (F dx + (k R th) dx + (b R th') dx) / dx = F + b R th' + k R th       6096-6107, 8344-8355
/// Fth = -(b R th') R dth / dth = -b R^2 th'                                   6171-6179, 8419-8427
/// ```
/// (The fraction bars are lost in extraction; these are the values the notes carry forward.)
fn printed_kinetic<N: Num>(p: &Params<N::Const>, qd: &[N]) -> N
where
    f64: Lit<N::Const>,
{
    let (xd, thd) = (qd[0], qd[1]);
    let vc = xd + thd * p.R;
    xd * xd * (0.5 * p.M) + vc * vc * (0.5 * p.m) + thd * thd * (0.5 * p.Ig)
}

fn printed_potential<N: Num>(p: &Params<N::Const>, q: &[N]) -> N
where
    f64: Lit<N::Const>,
{
    let d = q[1] * p.R;
    d * d * (0.5 * p.k)
}

fn printed_forces<N: Num>(p: &Params<N>, s: &At<N>, qf: &mut [N])
where
    f64: Lit<N>,
{
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    qf[0] = f + p.b * p.R * thd + p.k * p.R * th;
    qf[1] = -p.b * p.R * p.R * thd;
}

/// `set1_lagrange.energy` and `lagrange.energy`: T, V, Qx, Fth as the first set prints them
/// (5991–6014, 6096–6107, 6171–6179) and the second set prints them again (8240–8263,
/// 8344–8355, 8419–8427), identical (see [`printed_kinetic`]).
struct LagrangeEnergy;

impl Energy for LagrangeEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, _q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        printed_kinetic(p, qd)
    }
    fn potential<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        printed_potential(p, q)
    }
    fn generalized_force<N: Num>(&self, p: &Params<N>, s: &At<N>, qf: &mut [N])
    where
        f64: Lit<N>,
    {
        printed_forces(p, s, qf);
    }
}

/// Lagrange's equations of the first set, solved as printed:
/// ```text
/// M x'' + m x'' + m th'' R = F(t) + b R th' + k R th                      6109-6111
/// x''  = (F(t) + b R th' + k R th - m th'' R) / (M + m)                    6113-6116
/// m (R^2 th'' + x'' R) + Ig th'' + k R^2 th = -b R^2 th'                   6181-6188
/// th'' = (-b R^2 th' - k R^2 th - m x'' R) / (Ig + m R^2)                  6190-6193
///      = -(b R^2 th' + k R^2 th + m x'' R) / Io                            6195-6198
/// ```
/// The notes then specialise the x'' line to Ig = m R^2/2 (6118–6125, [`x_dd_solid`]); the spec
/// evaluates that line with set `solid` only, where it equals 6113–6116 (the unit test
/// `specialised_x_line_equals_the_symbolic_one_on_set_solid` checks that), so the stage uses the
/// symbolic line, valid for both sets.
fn set1_lagrange_coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, rr, ig, k, b) = (p.M, p.m, p.R, p.Ig, p.k, p.b);
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    let (xdd, thdd) = (qdd[0], qdd[1]);
    r[0] = xdd - (f + b * rr * thd + k * rr * th - m * thdd * rr) / (mm + m);
    r[1] = thdd - (-b * rr * rr * thd - k * rr * rr * th - m * xdd * rr) / (ig + m * rr * rr);
}

/// "Since Ig = mR2/2, then the above can be written as" (6118–6125, and 8366–8373):
/// ```text
/// x'' = (R F(t) + b R^2 th' + k R^2 th - 2 Ig th'') / (R (M + m))
/// ```
#[cfg_attr(not(test), allow(dead_code))]
fn x_dd_solid(p: &Params, th: f64, thd: f64, thdd: f64, f: f64) -> f64 {
    let (mm, m, rr, ig, k, b) = (p.M, p.m, p.R, p.Ig, p.k, p.b);
    (rr * f + b * rr * rr * thd + k * rr * rr * th - 2.0 * ig * thdd) / (rr * (mm + m))
}

/// Lagrange's equations of the second set, as printed (the same as the first set's):
/// ```text
/// M x'' + m x'' + m th'' R = F(t) + b R th' + k R th                      8357-8359
/// x''  = (F(t) + b R th' + k R th - m th'' R) / (M + m)                    8361-8364
/// m (R^2 th'' + x'' R) + Ig th'' + k R^2 th = -b R^2 th'                   8429-8436
/// th'' = (-b R^2 th' - k R^2 th - m x'' R) / (Ig + m R^2)                  8438-8441
///      = -(b R^2 th' + k R^2 th + m x'' R) / Io                            8443-8446
/// ```
/// (specialised x'' line at 8366–8373: see [`set1_lagrange_coupled`].)
fn lagrange_coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    set1_lagrange_coupled(p, s, qdd, r);
}

/// "By decoupling the 2 equations of motion we obtain" (8448):
/// ```text
/// x''  = (Io F(t) + k Io R th + b Io R th' + Ig [k R th + b R th']) / (M Io - Ig m)              8450-8456
/// th'' = (-m R F(t) - m k R^2 th - m b R^2 th' - M k R^2 th - M b R^2 th') / (M Io - Ig m)       8458-8461
/// ```
/// These are the Newton set's rows (5887–5898), not the decoupling of the second set's own
/// Lagrange equations above.
fn lagrange_explicit<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    decoupled_rows(p, th, thd, f, qdd);
}

/// The suite's derivation. Positions in the plane (x right, y up): the cart at (x, 0); the axle
/// at (x + R th + c, R), since rolling without slip on the cart's top carries it R th ahead of its
/// relaxed place relative to the cart (clockwise th); the cylinder turns by th. So
/// T = 1/2 M x'^2 + 1/2 m |v_axle|^2 + 1/2 Ig th'^2 with v_axle = (x' + R th', 0). The spring runs
/// from the post on the cart to the axle, deflected by (x + R th) - x = R th:
/// V = 1/2 k (R th)^2 (+ m g R, constant). Virtual work: F on the cart, F dx; the damper pushes
/// the axle by -b (R th') and the post by +b (R th'), so its work is
/// -b R th' (dx + R dth) + b R th' dx = -b R^2 th' dth. Hence Q = (F, -b R^2 th'). Lagrange's
/// equations by the harness. (This agrees with the Newton balances 5739, 5748 and 5752 when they
/// are combined correctly: their sum gives (M + m) x'' + m R th'' = F.)
struct ProjectEnergy;

impl Energy for ProjectEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, _q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        // The axle's velocity: (x' + R th', 0); the cart's: (x', 0); the cylinder turns at th'.
        let vx_axle = qd[0] + qd[1] * p.R;
        qd[0] * qd[0] * (0.5 * p.M) + vx_axle * vx_axle * (0.5 * p.m) + qd[1] * qd[1] * (0.5 * p.Ig)
    }
    fn potential<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let post = q[0];
        let axle = q[0] + q[1] * p.R;
        let d = axle - post;
        // Gravity: the axle stays at height R, the cart at 0, so m g R is constant.
        d * d * (0.5 * p.k) + p.m * p.g * p.R
    }
    fn generalized_force<N: Num>(&self, p: &Params<N>, s: &At<N>, qf: &mut [N])
    where
        f64: Lit<N>,
    {
        qf[0] = s.u[0];
        qf[1] = -p.b * p.R * p.R * s.qd[1];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use xval::data::config::SystemConfig;

    fn set(name: &str) -> Params {
        let path = crate::data_dir().join("hw_p5_cart_rolling_cylinder.toml");
        let cfg = SystemConfig::load(&path).unwrap();
        cfg.params[name].clone().try_into().unwrap()
    }

    /// The spec evaluates the specialised x'' line (6122–6125, 8370–8373) with set `solid` only,
    /// where Ig = m R^2/2: there it equals the symbolic line 6113–6116.
    #[test]
    fn specialised_x_line_equals_the_symbolic_one_on_set_solid() {
        let p = set("solid");
        assert!((p.Ig - p.m * p.R * p.R / 2.0).abs() <= 1e-15, "set solid has Ig = m R^2/2");
        for (th, thd, thdd, f) in [(0.4, 0.0, -3.0, 0.0), (1.1, -2.5, 20.0, 2.1), (-2.0, 7.0, -50.0, -3.0)] {
            let symbolic = (f + p.b * p.R * thd + p.k * p.R * th - p.m * thdd * p.R) / (p.M + p.m);
            let solid = x_dd_solid(&p, th, thd, thdd, f);
            assert!((solid - symbolic).abs() <= 1e-13 * symbolic.abs().max(1.0), "{solid} vs {symbolic}");
        }
        // On set tube (Ig != m R^2/2) the specialised line is a different equation.
        let t = set("tube");
        let symbolic = (t.b * t.R * 1.0 + t.k * t.R * 1.0 - t.m * 10.0 * t.R) / (t.M + t.m);
        assert!((x_dd_solid(&t, 1.0, 1.0, 10.0, 0.0) - symbolic).abs() > 1e-3);
    }

    /// Solves a 3x3 system by Gaussian elimination with partial pivoting.
    #[allow(clippy::needless_range_loop)]
    fn solve3(mut a: [[f64; 3]; 3], mut r: [f64; 3]) -> [f64; 3] {
        for c in 0..3 {
            let p = (c..3).max_by(|i, j| a[*i][c].abs().total_cmp(&a[*j][c].abs())).unwrap();
            a.swap(c, p);
            r.swap(c, p);
            for i in c + 1..3 {
                let f = a[i][c] / a[c][c];
                for j in c..3 {
                    a[i][j] -= f * a[c][j];
                }
                r[i] -= f * r[c];
            }
        }
        let mut x = [0.0; 3];
        for i in (0..3).rev() {
            x[i] = (r[i] - (i + 1..3).map(|j| a[i][j] * x[j]).sum::<f64>()) / a[i][i];
        }
        x
    }

    /// The project's Lagrangian gives the accelerations of the notes' own free-body balances,
    /// 5739 (cart), 5748 (cylinder) and 5752 (moments), solved with H as the third unknown
    /// ("The unknowns are th'', x'', H", 5729) instead of by the printed algebra.
    #[test]
    fn project_matches_the_printed_free_body_balances_solved_for_x_th_and_h() {
        for set_name in ["solid", "tube"] {
            let p = set(set_name);
            let f = Form::energy(ProjectEnergy).bind(&p, 2, &STATE);
            for (th, thd, xd, force) in [(0.4, 0.0, 0.0, 0.0), (1.1, -2.5, 0.15, 2.1), (-2.0, 7.0, -1.0, -3.0)] {
                let y = [0.3, th, xd, thd];
                let mut dy = [0.0; 4];
                f.eval(0.0, &y, &[force], &mut dy).unwrap();
                let s = p.k * p.R * th + p.b * p.R * thd;
                // unknowns (x'', th'', H):
                //   M x''              - H   = F + k R th + b R th'      5739
                //   m x'' + m R th''   + H   = -k R th - b R th'         5748
                //           Ig th''    - R H = 0   (-H R = -Ig th'')     5752
                let [xdd, thdd, _h] = solve3([[p.M, 0.0, -1.0], [p.m, p.m * p.R, 1.0], [0.0, p.Ig, -p.R]], [force + s, -s, 0.0]);
                assert!((dy[2] - xdd).abs() <= 1e-12 * xdd.abs().max(1.0), "{set_name}: x'' {} vs {xdd}", dy[2]);
                assert!((dy[3] - thdd).abs() <= 1e-12 * thdd.abs().max(1.0), "{set_name}: th'' {} vs {thdd}", dy[3]);
            }
        }
    }
}
