//! `lab2_slotted_disk`: a horizontal disk pinned at its centre O, with a straight slot at
//! perpendicular distance a from O, in which a particle on a spring slides without friction
//! (notes §4.2, lines 9969–10472; spec `lab2_slotted_disk.md`).
//!
//! Coordinates: th, the disk's angle about the vertical axis (counter-clockwise from above), and
//! y, the particle's position along the slot from the end of the vector a, where the spring is
//! relaxed. The particle is at r = a e1 + y e2 in the disk's frame. The notes' state is
//! x = [th, y, th', y'] (10234–10255). The input is the torque tau on the disk: a time waveform
//! (open loop) or the addendum's proportional speed controller tau = Kp (w_des - th')
//! (9991–9994, 10430), which both sides evaluate from each RK4 stage's own state.
//!
//! The notes derive by F = ma only (10052–10215) and print no Matlab listing, so there is no
//! `energy` and no `code` stage. They announce a Lagrangian derivation (10054–10055) but never
//! print it: the `project` stage is the suite's own Lagrangian, with T from the particle's
//! inertial velocity v = -y th' e1 + (y' + a th') e2 and the disk's Ig th'^2 / 2, V = k y^2 / 2
//! and the generalized force tau on th. It is an independent check of the F = ma stages (which
//! it confirms at L1: every printed stage agrees with it and with MuJoCo).
//!
//! The run ends where the particle leaves the disk, a^2 + y^2 >= R_d^2 ("mass fell off the
//! edge", 10456, 10460–10461): a located event (see `xval::sim::events`) on both sides.

use serde::Deserialize;
use xval::edit;
use xval::{form, At, Coord, Energy, Form, HarnessError, Input, JointKind, Layout, Lit, Num, Slot, Stage, System};
use xval::{EventAction, EventSpec};

pub struct Lab2;
pub static SYSTEM: Lab2 = Lab2;

/// One parameter set (spec table "Parameters"); k is derived from f_n as k = m (2 pi f_n)^2.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)] // the notes' symbols: Ig, R_d
pub struct Params<N = f64> {
    /// Particle mass [kg].
    pub m: N,
    /// Disk moment of inertia about O [kg m^2] (`Iд` in the extraction).
    pub Ig: N,
    /// Perpendicular distance of the slot from O [m].
    pub a: N,
    /// Disk radius (the edge event) [m].
    pub R_d: N,
    /// Natural frequency of the particle on its spring [Hz].
    pub f_n: N,
}

impl<N: Num> Params<N>
where
    f64: Lit<N>,
{
    /// w_n = 2 pi f_n (9996–9997).
    pub fn w_n(&self) -> N {
        TWO_PI * self.f_n
    }
    /// k = m w_n^2 (the spec's relation; the notes give f_n, not k).
    pub fn k(&self) -> N {
        self.m * self.w_n().powi(2)
    }
}

/// `2*pi`, typed once: inside a form over `N`, `f64 * f64` would resolve to `f64 * N`.
const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// The particle's own rotational inertia in the MJCF [kg m^2]; the disk's Izz is Ig less this,
/// so MuJoCo's inertia about O is exactly Ig + m (a^2 + y^2).
pub const PARTICLE_IZZ: f64 = 1e-9;

static COORDS: [Coord; 2] = [
    Coord { name: "th", joint: "th", kind: JointKind::Hinge, unit: "rad", axis: [0.0, 0.0, 1.0] },
    Coord { name: "y", joint: "y", kind: JointKind::Slide, unit: "m", axis: [0.0, 1.0, 0.0] },
];

/// x1 = th, x2 = y, x3 = th', x4 = y' (10234–10255).
static STATE: [Slot; 4] = [Slot::Pos(0), Slot::Pos(1), Slot::Vel(0), Slot::Vel(1)];

static INPUTS: [Input; 1] = [Input { name: "tau", actuator: "tau" }];

static EVENTS: [EventSpec; 1] = [EventSpec { name: "mass fell off the edge", action: EventAction::Stop }];

impl System for Lab2 {
    type Params = Params;
    const ID: &'static str = "lab2_slotted_disk";
    const TITLE: &'static str = "Pinned disk with a spring-held particle in a slot (Lab 2)";
    const LAYOUT: Layout = Layout::coords(&COORDS, &STATE).inputs(&INPUTS).events(&EVENTS);
    const POSITIVE: &'static [&'static str] = &["m", "Ig", "a", "R_d", "f_n"];
    fn check_params(&self, p: &Params) -> Result<(), String> {
        if p.Ig <= PARTICLE_IZZ {
            return Err(format!("Ig = {} must exceed the particle's own inertia {PARTICLE_IZZ} kg m^2", p.Ig));
        }
        if p.a >= p.R_d {
            return Err(format!("the slot (a = {}) must lie inside the disk (R_d = {})", p.a, p.R_d));
        }
        Ok(())
    }
    fn configure_model(&self, p: &Params, m: &mut mujoco::Model) -> Result<(), HarnessError> {
        edit::body_mass(m, "particle", p.m)?;
        edit::body_inertia(m, "particle", [PARTICLE_IZZ; 3])?;
        let disk = m.body_id("disk").ok_or_else(|| HarnessError::Model("no body `disk` in the model".into()))?;
        let izz = p.Ig - PARTICLE_IZZ;
        // A thin disk's Ixx = Iyy = Izz / 2 (with a margin for the triangle inequality); they do
        // not enter the dynamics.
        m.body_inertia_mut()[disk] = [0.5 * izz + 0.01, 0.5 * izz + 0.01, izz];
        let b = m.body_id("particle").ok_or_else(|| HarnessError::Model("no body `particle` in the model".into()))?;
        m.body_pos_mut()[b] = [p.a, 0.0, 0.0];
        edit::joint_spring(m, "y", p.k(), 0.0)?;
        edit::gravity(m, 0.0);
        Ok(())
    }
    /// "The simulation program detects when the mass position is outside the disk and will
    /// terminate the simulation" (10460–10461): g = a^2 + y^2 - R_d^2 crosses zero.
    fn event_value(&self, p: &Params, _i: usize, q: &[f64], _qd: &[f64]) -> f64 {
        p.a * p.a + q[1] * q[1] - p.R_d * p.R_d
    }
    fn stages(&self) -> Vec<Stage<Params>> {
        vec![
            Stage::printed(
                "coupled",
                "10134-10176 (eqs. 1, 3 and the slot equation)",
                "F = ma along a (N, eq. 1) and along the slot, and the disk's moment equation (3), N eliminated by (1)",
                form!(Coupled, coupled),
            ),
            Stage::printed(
                "coupled.substituted",
                "10178-10201, 10151-10165",
                "eq. (1) substituted into eq. (3), expanded as printed, with the slot equation",
                form!(Coupled, coupled_substituted),
            ),
            Stage::printed(
                "explicit",
                "10203-10215 (eqs. 4, 5)",
                "the final EQM: th'' from (5), then y'' from (4) with that th''",
                form!(Explicit, explicit),
            ),
            Stage::printed(
                "explicit.decoupled",
                "10218-10229",
                "eq. (5) substituted into eq. (4): y'' without th''",
                form!(Explicit, explicit_decoupled),
            ),
            Stage::printed(
                "state.original",
                "10281-10323",
                "the state form's first display, in th, y and their rates",
                form!(State, state_original),
            ),
            Stage::printed("state", "10324-10401", "the state form's second display, in x1..x4", form!(State, state)),
            Stage::project(
                "project",
                "10054-10055 (announced Lagrangian, not printed); 10079-10087 (r = a e1 + y e2)",
                "the suite's own Lagrangian: T of the disk and of the particle's inertial velocity, V = k y^2 / 2, Q = (tau, 0)",
                Form::energy(ProjectEnergy),
            ),
        ]
    }
}

/// ```text
/// N = -m ( a (th')^2 + y th'' + 2 th' y' )                    (1)   10143-10149
/// -k y = m ( a th'' + y'' - y (th')^2 )                            10159-10165
/// tau + N y + (k y) a = Ig th''                               (3)   10173-10176
/// ```
/// Residuals: (3) with (1)'s N, and the slot equation.
fn coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (m, ig, a, k) = (p.m, p.Ig, p.a, p.k());
    let (y, thd, yd, tau) = (s.q[1], s.qd[0], s.qd[1], s.u[0]);
    let (thdd, ydd) = (qdd[0], qdd[1]);
    let n = -m * (a * thd.powi(2) + y * thdd + 2.0 * thd * yd);
    r[0] = tau + n * y + (k * y) * a - ig * thdd;
    r[1] = -k * y - m * (a * thdd + ydd - y * thd.powi(2));
}

/// ```text
/// tau - m y a (th')^2 - m y^2 th'' - 2 m th' y y' + k y a = Ig th''      10190-10193
/// -k y = m ( a th'' + y'' - y (th')^2 )                                   10159-10165
/// ```
fn coupled_substituted<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (m, ig, a, k) = (p.m, p.Ig, p.a, p.k());
    let (y, thd, yd, tau) = (s.q[1], s.qd[0], s.qd[1], s.u[0]);
    let (thdd, ydd) = (qdd[0], qdd[1]);
    r[0] = tau - m * y * a * thd.powi(2) - m * y.powi(2) * thdd - 2.0 * m * thd * y * yd + k * y * a - ig * thdd;
    r[1] = -k * y - m * (a * thdd + ydd - y * thd.powi(2));
}

/// ```text
/// y''  = -(k/m) y - a th'' + y (th')^2                                    (4)  10205-10209
/// th'' = ( tau - m y a (th')^2 - 2 m y th' y' + k y a ) / ( m y^2 + Ig )  (5)  10211-10215
/// ```
fn explicit<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let (m, ig, a, k) = (p.m, p.Ig, p.a, p.k());
    let (y, thd, yd, tau) = (s.q[1], s.qd[0], s.qd[1], s.u[0]);
    let thdd = (tau - m * y * a * thd.powi(2) - 2.0 * m * y * thd * yd + k * y * a) / (m * y.powi(2) + ig);
    qdd[0] = thdd;
    qdd[1] = -(k / m) * y - a * thdd + y * thd.powi(2);
}

/// ```text
/// th'' = (5)
/// y'' = -(k/m) y - a ( tau - m y a (th')^2 - 2 m y th' y' + k y a ) / ( m y^2 + Ig ) + y (th')^2
///                                                                          10218-10229
/// ```
fn explicit_decoupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let (m, ig, a, k) = (p.m, p.Ig, p.a, p.k());
    let (y, thd, yd, tau) = (s.q[1], s.qd[0], s.qd[1], s.u[0]);
    let num = tau - m * y * a * thd.powi(2) - 2.0 * m * y * thd * yd + k * y * a;
    qdd[0] = num / (m * y.powi(2) + ig);
    qdd[1] = -(k / m) * y - a * num / (m * y.powi(2) + ig) + y * thd.powi(2);
}

/// ```text
/// x1' = x3
/// x2' = x4
/// x3' = tau/(m y^2 + Ig) - m y a (th')^2/(m y^2 + Ig) - 2 m y th' y'/(m y^2 + Ig) + k y a/(m y^2 + Ig)
/// x4' = -(k/m) y - a ( tau - m y a (th')^2 - 2 m y th' y' + k y a )/(m y^2 + Ig) + y (th')^2
///                                                                          10281-10323
/// ```
fn state_original<N: Num>(p: &Params<N>, _t: N, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let (m, ig, a, k) = (p.m, p.Ig, p.a, p.k());
    let (y, thd, yd, tau) = (x[1], x[2], x[3], u[0]);
    let d = m * y.powi(2) + ig;
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = tau / d - m * y * a * thd.powi(2) / d - 2.0 * m * y * thd * yd / d + k * y * a / d;
    dx[3] = -(k / m) * y - a * (tau - m * y * a * thd.powi(2) - 2.0 * m * y * thd * yd + k * y * a) / d + y * thd.powi(2);
}

/// ```text
/// x1' = x3
/// x2' = x4
/// x3' = tau/(m x2^2 + Ig) - m x2 a x3^2/(m x2^2 + Ig) - 2 m x2 x3 x4/(m x2^2 + Ig) + k x2 a/(m x2^2 + Ig)
/// x4' = -(k/m) x2 - a [ tau/(m x2^2 + Ig) - m x2 a x3^2/(m x2^2 + Ig) - 2 m x2 x3 x4/(m x2^2 + Ig)
///       + k x2 a/(m x2^2 + Ig) ] + x2 x3^2                                 10324-10401
/// ```
fn state<N: Num>(p: &Params<N>, _t: N, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let (m, ig, a, k) = (p.m, p.Ig, p.a, p.k());
    let tau = u[0];
    let d = m * x[1].powi(2) + ig;
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = tau / d - m * x[1] * a * x[2].powi(2) / d - 2.0 * m * x[1] * x[2] * x[3] / d + k * x[1] * a / d;
    dx[3] = -(k / m) * x[1] - a * (tau / d - m * x[1] * a * x[2].powi(2) / d - 2.0 * m * x[1] * x[2] * x[3] / d + k * x[1] * a / d)
        + x[1] * x[2].powi(2);
}

/// The suite's Lagrangian. The particle's inertial velocity in the disk frame is
/// v = w x r + y' e2 with w = th' e3 and r = a e1 + y e2 (10067–10087):
/// v = -y th' e1 + (y' + a th') e2. T = Ig th'^2 / 2 + m |v|^2 / 2, V = k y^2 / 2 (spring
/// relaxed at y = 0), and tau does virtual work tau d th.
struct ProjectEnergy;

impl Energy for ProjectEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let (y, thd, yd) = (q[1], qd[0], qd[1]);
        let v1 = -(y * thd);
        let v2 = yd + thd * p.a;
        thd * thd * (0.5 * p.Ig) + (v1 * v1 + v2 * v2) * (0.5 * p.m)
    }
    fn potential<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        q[1] * q[1] * (0.5 * p.k())
    }
    fn generalized_force<N: Num>(&self, _p: &Params<N>, s: &At<N>, qf: &mut [N])
    where
        f64: Lit<N>,
    {
        qf[0] = s.u[0];
        qf[1] = N::from(0.0);
    }
}
