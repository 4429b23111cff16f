//! `lab3_crank_piston`: an in-line slider-crank whose massless rod drives a piston through a
//! Karnopp–Margolis spring/damper link (notes §4.3, lines 10473–12589; spec `lab3_crank_piston.md`).
//!
//! Coordinates: th, the flywheel angle (pin at (R sin th, R cos th), so th = 0 puts the crank
//! perpendicular to the axis), and x, the piston's absolute position along the axis from O. The
//! rod end is at f(th) = R sin th + sqrt(L^2 - R^2 cos^2 th) (10622–10627) and the link's
//! extension is Delta = x - f(th). The notes' state is x = [th, x, th', x'] (11064–11085).
//!
//! Stages: the notes' energies (T, V, Q, 10622–10981), the coupled EQM (4) and (8) with (5) and
//! (6) substituted, the explicit eqs. (7) and (9), the two state displays and the listing's `rhs`.
//! Eq. (7) prints the spring term's factor as `( sqrt(L^2 - R^2 cos^2 th) - R sin th + x )`
//! (10876–10926), which is x - R sin th + sqrt(..); the energy and eq. (4) give k (x - f(th)) f'
//! with x - f(th) = x - R sin th - sqrt(..). The listing's `rhs` has `(-y-R*sin(x(1)) + x(2))`.
//! The `project` stage is eq. (7) re-derived from eq. (4): I th'' = tau + k (x - f) f' + F_d f',
//! with f' = R cos th (1 + R sin th / sqrt(..)) (eq. 5) and F_d = b (x' - f' th') (eq. 6), and
//! eq. (9) for x'', which the suite re-derives the same way and finds as printed.
//!
//! The engine model carries an EPS = 1e-5 kg rod and slider and a stiff but soft `connect`
//! (see the MJCF file). Its difference from the notes' rigid massless linkage has three parts
//! (TOML header): the EPS inertia (order EPS), the connect's compliance
//! C = (1 - d) diagApprox tc^2 in series with the link spring (order tc^2/EPS, since MuJoCo's
//! diagApprox is 7/(12 EPS); 1e-2 of the link force at 1000 Hz) and its lag d tc^2 J'q' (order
//! tc^2). [`violation_model`] is the linkage error they give; the `refine` parameter divides
//! EPS and tc together, so that the model ladder (`[runs.X.penalty]`, rungs at h = tc/2) shows
//! the engine converging to the notes' dynamics, which the timestep ladder alone cannot (it
//! refines RK4 on a fixed model, and plateaus at the model difference). The torque cut-off at 5000 rpm is a located switch event (see
//! `xval::sim::events`): `A_soft` and `B_stiff` switch tau to 0 there and run the full second, on
//! the fixed-step sides from the step after the one holding the crossing (MuJoCo changes its
//! inputs between steps only), in the reference at the located time. The `*_spinup` runs have
//! no switch and end at the event, which is what the notes' "5000 RPM was reached at about 0.5
//! seconds" needs.

use serde::Deserialize;
use xval::EngineJoint;
use xval::{edit, form, EngineMap};
use xval::{At, CodeValue, Coord, Energy, Form, HarnessError, Input, JointKind, Layout, Lit, Num, Slot, Stage, System};
use xval::{EventAction, EventSpec};

pub struct Lab3;
pub static SYSTEM: Lab3 = Lab3;

/// Mass of the engine model's rod and of its slider (the notes' massless rod end) [kg], at
/// `refine` = 1.
pub const EPS: f64 = 1e-5;

/// The connect's solref time constant at `refine` = 1 [s]: 2 x the runs' timestep 1e-5 s,
/// MuJoCo 2.2.2's refsafe floor (the MJCF writes the same value).
pub const TC: f64 = 2e-5;

/// The connect's solimp impedance d (d0 = dmax = 0.9999, MuJoCo's largest; the MJCF's).
pub const D_IMP: f64 = 0.9999;

/// One parameter set: the listing's inputs (11596–11628); everything else is derived as it does.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)] // the notes' symbols
#[serde(bound(deserialize = "N: Deserialize<'de> + From<f64>"))]
pub struct Params<N = f64> {
    /// Cylinder volume [m^3] (`500*0.000001`).
    pub V: N,
    /// Piston diameter [m] (`3*.0254`).
    pub D_p: N,
    /// L / R (the listing's `data.L=3*data.R`; the handout's R/L = 0.75 gives 1/0.75).
    pub L_over_R: N,
    /// Flywheel mass [kg] (GUI `mfwTag`).
    pub M: N,
    /// Spring frequency [Hz] (GUI `fTag`).
    pub f_n: N,
    /// Damping ratio (GUI `zetaTag`).
    pub zeta: N,
    /// Cut-off speed [rpm] (GUI `rpmTag`).
    pub max_rpm: N,
    /// The engine model's refinement (not the notes'): the rod and slider masses are
    /// `EPS / refine` and the connect's solref time constant `TC / refine`. 1 in every
    /// run; the model ladder (`[runs.X.penalty]`, params = ["refine"]) raises it, each rung at
    /// h = 1e-5 / refine so that tc = 2 h, refsafe's floor. The hand stages do not read it.
    #[serde(default = "one")]
    pub refine: N,
}

fn one<N: From<f64>>() -> N {
    N::from(1.0)
}

/// The derived quantities, as the listing computes them (11602–11623).
#[allow(non_snake_case)]
#[derive(Debug, Clone, Copy)]
pub struct Derived<N = f64> {
    pub R: N,
    pub L: N,
    pub I: N,
    pub m: N,
    pub k: N,
    pub b: N,
}

impl<N: Num> Params<N>
where
    f64: Lit<N>,
{
    pub fn derived(&self) -> Derived<N> {
        let ap = PI_OVER_4 * self.D_p.powi(2);
        let stroke = self.V / ap;
        let r = stroke / 2.0;
        let l = self.L_over_R * r;
        let i = self.M * r * r / 2.0;
        let m = 0.25 * i / r.powi(2);
        let omega = TWO_PI * self.f_n;
        Derived { R: r, L: l, I: i, m, k: m * omega.powi(2), b: 2.0 * self.zeta * omega * m }
    }
}

impl Params {
    /// The engine side's values, from the spec's relations ("Parameters": A_p = pi D_p^2/4,
    /// R = stroke/2 = V/(2 A_p), L = (L/R) R, I = M R^2/2, m R^2 = 0.25 I, k = m w_n^2,
    /// b = 2 zeta w_n m), computed apart from the listing's `data` lines ([`Params::derived`],
    /// which the stages use) in expressions of their own, so an error there shows in the stages
    /// and in the code values instead of moving the model with it.
    pub fn physical(&self) -> Derived {
        let r = 2.0 * self.V / (std::f64::consts::PI * self.D_p * self.D_p);
        let i = 0.5 * self.M * r * r;
        // m R^2 = 0.25 I = M R^2 / 8.
        let m = self.M / 8.0;
        let w = 2.0 * std::f64::consts::PI * self.f_n;
        Derived { R: r, L: self.L_over_R * r, I: i, m, k: m * w * w, b: 2.0 * self.zeta * w * m }
    }

    /// The listing's derived values beside the engine's.
    pub fn code_values(&self) -> Vec<CodeValue> {
        let (d, e) = (self.derived(), self.physical());
        vec![
            CodeValue { name: "R (data.R)", seed_lines: "11602-11604", unit: "m", code: d.R, spec: e.R, against: None },
            CodeValue { name: "L (data.L)", seed_lines: "11605", unit: "m", code: d.L, spec: e.L, against: None },
            CodeValue { name: "I (data.I)", seed_lines: "11606", unit: "kg m^2", code: d.I, spec: e.I, against: None },
            CodeValue { name: "m (data.m)", seed_lines: "11609", unit: "kg", code: d.m, spec: e.m, against: None },
            CodeValue { name: "k (data.k)", seed_lines: "11620", unit: "N/m", code: d.k, spec: e.k, against: None },
            CodeValue { name: "b (data.b)", seed_lines: "11623", unit: "N s/m", code: d.b, spec: e.b, against: None },
        ]
    }
}

/// `pi/4` and `2*pi`, typed once: inside a form over `N`, `f64 * f64` would resolve to `f64 * N`.
const PI_OVER_4: f64 = std::f64::consts::PI / 4.0;
const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// MuJoCo 2.2.2's `diagApprox` of each connect row, body_invweight0(rod) + body_invweight0(slider)
/// (translational, at qpos0: th = phi = 0), for rod and slider masses `eps`: the trace of
/// J_c M^-1 J_c^T over 3 at the rod's centre of mass (dofs th, phi; the z row is zero), plus
/// 1/(3 eps) for the slider (one x dof). 58333.8 for the `code` sets with eps = 1e-5 (MuJoCo
/// reports 25000.5 + 33333.3).
pub fn connect_diag_approx(d: &Derived, eps: f64) -> f64 {
    let s = (d.L.powi(2) - d.R.powi(2)).sqrt();
    // Rod centre of mass at qpos0: pin (0, R) + (s/2, -R/2); about -z, dp/dq = (r_y, -r_x).
    let (cx, cy) = (s / 2.0, d.R / 2.0);
    let j = [[cy, cy - d.R], [-cx, -(cx - 0.0)]];
    let ir = eps * d.L.powi(2) / 12.0;
    let col = |a: usize, b: usize| j[0][a] * j[0][b] + j[1][a] * j[1][b];
    let m = [[d.I + eps * col(0, 0) + ir, eps * col(0, 1) + ir], [eps * col(0, 1) + ir, eps * col(1, 1) + ir]];
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let mi = [[m[1][1] / det, -m[0][1] / det], [-m[1][0] / det, m[0][0] / det]];
    let mut tr = 0.0;
    for row in j {
        for a in 0..2 {
            for b in 0..2 {
                tr += row[a] * mi[a][b] * row[b];
            }
        }
    }
    tr / 3.0 + 1.0 / (3.0 * eps)
}

/// The connect's linkage error x_e - f(th) [m] as MuJoCo 2.2.2's soft constraint sets it
/// (TOML `violation`). The solver gives J q'' = a_ref - R f with a_ref = -B e' - K d e,
/// K = 1/(d^2 tc^2), B = 2/(d tc), R = (1 - d)/d diagApprox; the error's own acceleration is
/// e'' = J q'' + J' q', so (critically damped, time constant tc) e settles at
/// e = d tc^2 J'q' - C f, with C = (1 - d) diagApprox tc^2 [m/N]. Only e along the rod, u,
/// moves the slider off f(th), by -(u.e)/cos(alpha) (sin alpha = R cos th / L). With a
/// near-massless rod and slider, f = -P/cos(alpha) along u (P the tendon's force on the piston,
/// the slider's inertia neglected), and u.J'q' = -th'^2 (R sin(th - alpha) + R^2 sin^2 th /
/// (L cos^2 alpha)) (the pin's centripetal acceleration and the rod's own rotation). Hence
/// x_e - f(th) = d tc^2 th'^2 g(th) - C P / cos^2(alpha), g = (R sin(th - alpha) +
/// R^2 sin^2 th/(L cos^2 alpha)) / cos(alpha).
pub fn violation_model(d: &Derived, diag_a: f64, tc: f64, th: f64, thd: f64, piston_force: f64) -> f64 {
    let sa = d.R * th.cos() / d.L;
    let ca2 = 1.0 - sa * sa;
    let g = (d.R * (th - sa.asin()).sin() + d.R.powi(2) * th.sin().powi(2) / (d.L * ca2)) / ca2.sqrt();
    let c = (1.0 - D_IMP) * diag_a * tc * tc;
    D_IMP * tc * tc * thd * thd * g - c * piston_force / ca2
}

/// f(th) and f'(th) (10625–10627, eq. 5).
fn f_and_df<N: Num>(d: &Derived<N>, th: N) -> (N, N)
where
    f64: Lit<N>,
{
    let y = (d.L.powi(2) - d.R.powi(2) * th.cos().powi(2)).sqrt();
    (d.R * th.sin() + y, d.R * th.cos() + d.R.powi(2) * th.cos() * th.sin() / y)
}

static COORDS: [Coord; 2] = [
    Coord { name: "th", joint: "th", kind: JointKind::Hinge, unit: "rad", axis: [0.0, 0.0, -1.0] },
    Coord { name: "x", joint: "x", kind: JointKind::Slide, unit: "m", axis: [1.0, 0.0, 0.0] },
];

/// x1 = th, x2 = x, x3 = th', x4 = x' (11064–11085).
static STATE: [Slot; 4] = [Slot::Pos(0), Slot::Pos(1), Slot::Vel(0), Slot::Vel(1)];

static INPUTS: [Input; 1] = [Input { name: "tau", actuator: "tau" }];

static EXTRA: [EngineJoint; 2] =
    [EngineJoint { joint: "phi", kind: JointKind::Hinge }, EngineJoint { joint: "xe", kind: JointKind::Slide }];

/// The cut-off: a switch (the run's `switch` turns the torque off); a run without one stops here.
/// The listing's g for the acceleration in g (12140).
const G_LISTING: f64 = 9.8;

static MONITORS: [&str; 3] = ["Delta [mm]", "piston force [N]", "piston acceleration [g]"];

static EVENTS: [EventSpec; 1] = [EventSpec { name: "5000 rpm reached", action: EventAction::Switch }];

impl System for Lab3 {
    type Params = Params;
    const ID: &'static str = "lab3_crank_piston";
    const TITLE: &'static str = "Slider-crank with a Karnopp-Margolis spring/damper piston link (Lab 3)";
    const LAYOUT: Layout = Layout::coords(&COORDS, &STATE).inputs(&INPUTS).extra_joints(&EXTRA).monitors(&MONITORS).events(&EVENTS);
    const POSITIVE: &'static [&'static str] = &["V", "D_p", "M", "f_n", "max_rpm"];
    fn check_params(&self, p: &Params) -> Result<(), String> {
        if !(p.L_over_R.is_finite() && p.L_over_R > 1.0) {
            return Err(format!("L_over_R must exceed 1 (the rod must reach the axis at every angle), got {}", p.L_over_R));
        }
        if !(p.zeta.is_finite() && p.zeta >= 0.0) {
            return Err(format!("zeta must be non-negative, got {}", p.zeta));
        }
        if !(p.refine.is_finite() && p.refine >= 1.0) {
            return Err(format!("refine must be at least 1 (it only shrinks EPS and the connect's time constant), got {}", p.refine));
        }
        Ok(())
    }
    fn configure_model(&self, p: &Params, m: &mut mujoco::Model) -> Result<(), HarnessError> {
        let d = p.physical();
        let s = (d.L.powi(2) - d.R.powi(2)).sqrt();
        let missing = |what: &str| HarnessError::Model(format!("no {what} in the model"));
        edit::body_mass(m, "flywheel", p.M)?;
        edit::body_inertia(m, "flywheel", [d.I / 2.0, d.I / 2.0, d.I])?;
        let eps = EPS / p.refine;
        edit::body_mass(m, "rod", eps)?;
        edit::body_ipos(m, "rod", [s / 2.0, -d.R / 2.0, 0.0])?;
        let ir = eps * d.L.powi(2) / 12.0;
        edit::body_inertia(m, "rod", [ir, ir, ir])?;
        edit::body_mass(m, "slider", eps)?;
        edit::body_mass(m, "piston", d.m)?;
        // The reference configuration th = phi = 0 for this geometry.
        for (body, pos) in [("rod", [0.0, d.R, 0.0]), ("slider", [s, 0.0, 0.0]), ("piston", [s, 0.0, 0.0])] {
            let b = m.body_id(body).ok_or_else(|| missing(&format!("body `{body}`")))?;
            m.body_pos_mut()[b] = pos;
        }
        for j in ["xe", "x"] {
            let id = m.joint_id(j).ok_or_else(|| missing(&format!("joint `{j}`")))?;
            let adr = m.jnt_qposadr(id);
            m.qpos0_mut()[adr] = s;
        }
        let e = m.equality_id("rod_end").ok_or_else(|| missing("equality `rod_end`"))?;
        let data = &mut m.eq_data_mut()[e];
        data[..6].copy_from_slice(&[s, -d.R, 0.0, 0.0, 0.0, 0.0]);
        // Critically damped, time constant TC / refine (= 2 h on the model ladder's rungs).
        m.eq_solref_mut()[e][..2].copy_from_slice(&[TC / p.refine, 1.0]);
        edit::tendon_spring(m, "link", d.k, 0.0)?;
        let t = m.tendon_id("link").ok_or_else(|| missing("tendon `link`"))?;
        m.tendon_damping_mut()[t] = d.b;
        edit::gravity(m, 0.0);
        Ok(())
    }
    /// The rod angle and rod end from th, at position and velocity level (spec "Initial state").
    fn to_engine(&self, p: &Params, map: &EngineMap, y: &[f64], qpos: &mut [f64], qvel: &mut [f64]) {
        let d = p.physical();
        map.write_coords(y, qpos, qvel);
        let (th, thd) = (y[0], y[2]);
        let root = (d.L.powi(2) - d.R.powi(2) * th.cos().powi(2)).sqrt();
        let (f, df) = f_and_df(&d, th);
        qpos[map.extra_qpos[0]] = (d.R * th.cos() / d.L).asin() - (d.R / d.L).asin() - th;
        qvel[map.extra_dof[0]] = -(1.0 + d.R * th.sin() / root) * thd;
        qpos[map.extra_qpos[1]] = f;
        qvel[map.extra_dof[1]] = df * thd;
    }
    /// The linkage error x_e - f(th) [m].
    fn violation(&self, p: &Params, map: &EngineMap, qpos: &[f64], _qvel: &[f64]) -> Option<f64> {
        let (f, _) = f_and_df(&p.physical(), qpos[map.qpos[0]]);
        Some(qpos[map.extra_qpos[1]] - f)
    }
    /// The listing's outputs (12053-12140): the link's extension in mm, the force on the piston
    /// and its acceleration in g.
    /// `1000*(x(2)-D)`, `-(currentFs + currentFd)` and the piston's x'' / 9.8 from the stage.
    fn monitor_hand(&self, p: &Params, y: &[f64], qdd: &[f64], out: &mut [f64]) {
        let d = p.derived();
        let (f, df) = f_and_df(&d, y[0]);
        out[0] = 1000.0 * (y[1] - f);
        out[1] = -(d.k * (y[1] - f) + d.b * (y[3] - df * y[2]));
        out[2] = qdd[1] / G_LISTING;
    }
    /// Delta from MuJoCo's th, the tendon's passive force on the piston's dof, and qacc / 9.8.
    fn monitor_engine(&self, p: &Params, model: &mujoco::Model, data: &mujoco::Data, out: &mut [f64]) {
        let at = |j: &str| model.joint_id(j).map(|j| (model.jnt_qposadr(j), model.jnt_dofadr(j)));
        let (Some((th, _)), Some((x, xdof))) = (at("th"), at("x")) else {
            out[..3].fill(f64::NAN);
            return;
        };
        let (f, _) = f_and_df(&p.physical(), data.qpos()[th]);
        out[0] = 1000.0 * (data.qpos()[x] - f);
        out[1] = data.qfrc_passive()[xdof];
        out[2] = data.qacc()[xdof] / G_LISTING;
    }
    /// `x(3)/(2*pi)*60>data.maxRPM` (12004): g = th' 60 / (2 pi) - maxRPM.
    fn event_value(&self, p: &Params, _i: usize, _q: &[f64], qd: &[f64]) -> f64 {
        qd[0] / (2.0 * std::f64::consts::PI) * 60.0 - p.max_rpm
    }
    fn code_values(&self, p: &Params) -> Vec<CodeValue> {
        p.code_values()
    }
    fn stages(&self) -> Vec<Stage<Params>> {
        vec![
            Stage::printed(
                "energy",
                "10622-10703 (T, V), 10755-10783 (Q_th), 10964-10981 (Q_x), eqs. 2, 5, 6",
                "T = I th'^2/2 + m x'^2/2, V = k (x - f(th))^2/2, Q_th = tau + F_d f', Q_x = -F_d",
                Form::energy(NotesEnergy),
            ),
            Stage::printed(
                "coupled",
                "10836-10875 (eq. 4 with 5, 6), 10995-11025 (eq. 8 with f, f')",
                "the EQM for th and x with f and df/dth substituted",
                form!(Coupled, coupled),
            ),
            Stage::printed(
                "explicit",
                "10876-10926 (eq. 7), 11026-11058 (eq. 9)",
                "the final EQM (7) and (9) as printed",
                form!(Explicit, explicit),
            ),
            Stage::printed("state.original", "11112-11182", "the state form's first display, in th and x", form!(State, state_original)),
            Stage::printed(
                "state",
                "11184-11249",
                "the state form's second display, in x1..x4 (b R / I read as in eq. 7)",
                form!(State, state),
            ),
            Stage::code(
                "code",
                "11991-12022 (rhs), 12332-12337 (f), 11596-11628 (data)",
                "the listing's `rhs`, with `tao` the run's torque",
                form!(State, code),
            ),
            Stage::project(
                "project",
                "10790-10796 (eq. 4), 10798-10834 (eqs. 5, 6); 11026-11058 (eq. 9)",
                "eq. (7) re-derived from eq. (4): the spring factor is x - R sin th - sqrt(L^2 - R^2 cos^2 th)",
                form!(Explicit, project),
            ),
        ]
    }
}

/// ```text
/// f(th) = R sin(th) + sqrt(L^2 - R^2 cos^2(th))                           10625-10627
/// T = 1/2 I th'^2 + 1/2 m x'^2                                            10667-10674
/// V = 1/2 k (x - f(th))^2                                                 10678-10686
/// F_d = b ( x' - (d f(th)/d th) th' )                                     (2), (6)
/// d f(th)/dth = R cos(th) + R^2 cos(th) sin(th) / sqrt(L^2 - R^2 cos^2(th))   (5)
/// Q_th = tau + F_d d f(th)/dth                                            10755-10783
/// Q_x = -b ( x' - (d f(th)/dth) th' )                                     10971-10981
/// ```
struct NotesEnergy;

impl Energy for NotesEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, _q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let d = p.derived();
        qd[0] * qd[0] * (0.5 * d.I) + qd[1] * qd[1] * (0.5 * d.m)
    }
    fn potential<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let d = p.derived();
        let f = q[0].sin() * d.R + (q[0].cos() * q[0].cos() * (-d.R * d.R) + d.L * d.L).sqrt();
        let delta = q[1] - f;
        delta * delta * (0.5 * d.k)
    }
    fn generalized_force<N: Num>(&self, p: &Params<N>, s: &At<N>, qf: &mut [N])
    where
        f64: Lit<N>,
    {
        let d = p.derived();
        let (_, df) = f_and_df(&d, s.q[0]);
        let fd = d.b * (s.qd[1] - df * s.qd[0]);
        qf[0] = s.u[0] + fd * df;
        qf[1] = -fd;
    }
}

/// ```text
/// I th'' - k (x - f(th)) ( R cos(th) + R^2 cos(th) sin(th) / sqrt(L^2 - R^2 cos^2(th)) )
///     = tau + ( b ( x' - ( R cos(th) + R^2 cos(th) sin(th) / sqrt(..) ) th' ) ) ( R cos(th) + R^2 cos(th) sin(th) / sqrt(..) )
///                                                                           10836-10875
/// m x'' + k ( x - ( R sin(th) + sqrt(L^2 - R^2 cos^2(th)) ) )
///     = -b ( x' - ( R cos(th) + R^2 cos(th) sin(th) / sqrt(..) ) th' )     10995-11025
/// ```
fn coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.derived();
    let (rr, l, i, m, k, b) = (d.R, d.L, d.I, d.m, d.k, d.b);
    let (th, x, thd, xd, tau) = (s.q[0], s.q[1], s.qd[0], s.qd[1], s.u[0]);
    let root = (l.powi(2) - rr.powi(2) * th.cos().powi(2)).sqrt();
    let df = rr * th.cos() + rr.powi(2) * th.cos() * th.sin() / root;
    let f = rr * th.sin() + root;
    r[0] = i * qdd[0] - k * (x - f) * df - (tau + (b * (xd - df * thd)) * df);
    r[1] = m * qdd[1] + k * (x - (rr * th.sin() + root)) + b * (xd - df * thd);
}

/// ```text
/// th'' = tau/I
///      + (k R / I) cos(th) ( 1 + R sin(th) / sqrt(..) ) ( sqrt(..) - R sin(th) + x )
///      + (b R / I) cos(th) ( 1 + R sin(th) / sqrt(..) ) ( x' - R cos(th) ( 1 + R sin(th) / sqrt(..) ) th' )   (7)
/// x'' = k sqrt(..) / m + k R sin(th) / m - k x / m - b x' / m + b R th' cos(th) / m
///     + b th' R^2 cos(th) sin(th) / ( m sqrt(..) )                                                          (9)
/// ```
fn explicit<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.derived();
    let (rr, l, i, k, b) = (d.R, d.L, d.I, d.k, d.b);
    let (th, x, thd, xd, tau) = (s.q[0], s.q[1], s.qd[0], s.qd[1], s.u[0]);
    let root = (l.powi(2) - rr.powi(2) * th.cos().powi(2)).sqrt();
    let g = 1.0 + rr * th.sin() / root;
    qdd[0] =
        tau / i + (k * rr / i) * th.cos() * g * (root - rr * th.sin() + x) + (b * rr / i) * th.cos() * g * (xd - rr * th.cos() * g * thd);
    qdd[1] = eq9(&d, th, x, thd, xd);
}

/// Eq. (9) as printed (11026–11058), shared by the stages that print it the same way.
fn eq9<N: Num>(d: &Derived<N>, th: N, x: N, thd: N, xd: N) -> N
where
    f64: Lit<N>,
{
    let (rr, l, m, k, b) = (d.R, d.L, d.m, d.k, d.b);
    let root = (l.powi(2) - rr.powi(2) * th.cos().powi(2)).sqrt();
    k * root / m + k * rr * th.sin() / m - k * x / m - b * xd / m
        + b * rr * thd * th.cos() / m
        + b * thd * rr.powi(2) * th.cos() * th.sin() / (m * root)
}

/// ```text
/// x3' = tau/I + (k R / I) cos(th) ( 1 + R sin(th) / sqrt(..) ) ( sqrt(..) - R sin(th) + x )
///       + (b R / I) cos(th) ( 1 + R sin(th) / sqrt(..) ) ( x' - R cos(th) ( 1 + R sin(th) / sqrt(..) ) th' )
/// x4' = (9)                                                                  11112-11182
/// ```
fn state_original<N: Num>(p: &Params<N>, _t: N, xs: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.derived();
    let (rr, l, i, k, b) = (d.R, d.L, d.I, d.k, d.b);
    let (th, x, thd, xd, tau) = (xs[0], xs[1], xs[2], xs[3], u[0]);
    let root = (l.powi(2) - rr.powi(2) * th.cos().powi(2)).sqrt();
    dx[0] = xs[2];
    dx[1] = xs[3];
    dx[2] = tau / i
        + (k * rr / i) * th.cos() * (1.0 + rr * th.sin() / root) * (root - rr * th.sin() + x)
        + (b * rr / i) * th.cos() * (1.0 + rr * th.sin() / root) * (xd - rr * th.cos() * (1.0 + rr * th.sin() / root) * thd);
    dx[3] = eq9(&d, th, x, thd, xd);
}

/// ```text
/// x3' = tau/I + (k R / I) cos(x1) ( 1 + R sin(x1) / sqrt(L^2 - R^2 cos^2(x1)) ) ( sqrt(..) - R sin(x1) + x2 )
///       + (b R / I) cos(x1) ( 1 + R sin(x1) / sqrt(..) ) ( x4 - R cos(x1) ( 1 + R sin(x1) / sqrt(..) ) x3 )
/// x4' = k sqrt(..) / m + k R sin(x1) / m - k x2 / m - b x4 / m + b R x3 cos(x1) / m
///       + b x3 R^2 cos(x1) sin(x1) / ( m sqrt(..) )                          11184-11249
/// ```
fn state<N: Num>(p: &Params<N>, _t: N, xs: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.derived();
    let (rr, l, i, m, k, b) = (d.R, d.L, d.I, d.m, d.k, d.b);
    let tau = u[0];
    let root = (l.powi(2) - rr.powi(2) * xs[0].cos().powi(2)).sqrt();
    dx[0] = xs[2];
    dx[1] = xs[3];
    dx[2] = tau / i
        + (k * rr / i) * xs[0].cos() * (1.0 + rr * xs[0].sin() / root) * (root - rr * xs[0].sin() + xs[1])
        + (b * rr / i)
            * xs[0].cos()
            * (1.0 + rr * xs[0].sin() / root)
            * (xs[3] - rr * xs[0].cos() * (1.0 + rr * xs[0].sin() / root) * xs[2]);
    dx[3] = k * root / m + k * rr * xs[0].sin() / m - k * xs[1] / m - b * xs[3] / m
        + b * rr * xs[2] * xs[0].cos() / m
        + b * xs[2] * rr.powi(2) * xs[0].cos() * xs[0].sin() / (m * root);
}

/// ```matlab
/// tao=data.torque;
/// y=sqrt(L^2-R^2*(cos(x(1)))^2);
/// dx=[x(3);
/// x(4);
/// tao/I + (k*R/I)*cos(x(1)) * ( 1+R*sin(x(1))/y )* ...
/// (-y-R*sin(x(1)) + x(2) ) + ...
/// b*R/I * cos(x(1)) * ( 1 + (R*sin(x(1))/y) ) *...
/// ( x(4) - R*cos(x(1)) * (1 + (R*sin(x(1))/y) ) * x(3) );
/// k*y/m + k*R*sin(x(1))/m - k*x(2)/m - b*x(4)/m ...
/// + b*R*x(3)*cos(x(1))/m + b*x(3)*R^2*cos(x(1))*sin(x(1))/(m*y)
/// ];                                                                          11991-12022
/// ```
/// The latch `if x(3)/(2*pi)*60>data.maxRPM, data.torque=0; end` is the run's switch event,
/// applied by the harness to every stage alike, so `tao` is the run's current torque.
fn code<N: Num>(p: &Params<N>, _t: N, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.derived();
    let (k, rr, l, i, b, m) = (d.k, d.R, d.L, d.I, d.b, d.m);
    let tao = u[0];
    let y = (l.powi(2) - rr.powi(2) * (x[0].cos()).powi(2)).sqrt();
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = tao / i
        + (k * rr / i) * x[0].cos() * (1.0 + rr * x[0].sin() / y) * (-y - rr * x[0].sin() + x[1])
        + b * rr / i * x[0].cos() * (1.0 + (rr * x[0].sin() / y)) * (x[3] - rr * x[0].cos() * (1.0 + (rr * x[0].sin() / y)) * x[2]);
    dx[3] = k * y / m + k * rr * x[0].sin() / m - k * x[1] / m - b * x[3] / m
        + b * rr * x[2] * x[0].cos() / m
        + b * x[2] * rr.powi(2) * x[0].cos() * x[0].sin() / (m * y);
}

/// Eq. (7) re-derived from eq. (4): I th'' = tau + k (x - f) f' + F_d f' with f' = R cos th g,
/// g = 1 + R sin th / sqrt(..), F_d = b (x' - f' th'); x - f = x - R sin th - sqrt(..).
/// Eq. (9) re-derived from eq. (8), m x'' = -k (x - f) - F_d, is as printed.
fn project<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.derived();
    let (th, x, thd, xd, tau) = (s.q[0], s.q[1], s.qd[0], s.qd[1], s.u[0]);
    let (f, df) = f_and_df(&d, th);
    let fd = d.b * (xd - df * thd);
    qdd[0] = (tau + d.k * (x - f) * df + fd * df) / d.I;
    qdd[1] = (-d.k * (x - f) - fd) / d.m;
}

#[cfg(test)]
mod tests {
    use super::*;
    use xval::data::config::{SystemConfig, Waveform};
    use xval::sim::engine::Engine;
    use xval::DynSystem;

    fn cfg() -> SystemConfig {
        SystemConfig::load(&crate::data_dir().join("lab3_crank_piston.toml")).unwrap()
    }

    fn mjcf() -> std::path::PathBuf {
        crate::mjcf_dir().join("lab3_crank_piston.xml")
    }

    /// The model ladder's parameter: `refine` divides the rod's and slider's masses and the
    /// connect's time constant, and MuJoCo's diagApprox (from body_invweight0 after set_const)
    /// is the one `connect_diag_approx` computes.
    #[test]
    fn refine_scales_eps_and_the_connect_time_constant() {
        let c = cfg();
        for (set, refine) in [("code_B", 1.0), ("code_B", 4.0), ("handout_A", 2.0), ("code_numeral_A", 1.0)] {
            let t = xval::data::config::override_params(&c.params[set], [("refine", refine)]).unwrap();
            let p: Params = t.clone().try_into().unwrap();
            let bound = SYSTEM.bind(set, &t).unwrap();
            let e = Engine::load(&SYSTEM, &*bound, &mjcf(), 1e-5 / refine).unwrap();
            let m = &e.model;
            let (rod, slider) = (m.body_id("rod").unwrap(), m.body_id("slider").unwrap());
            assert_eq!(m.body_mass()[rod], EPS / refine);
            assert_eq!(m.body_mass()[slider], EPS / refine);
            let eq = m.equality_id("rod_end").unwrap();
            assert_eq!(m.eq_solref()[eq][..2], [TC / refine, 1.0]);
            assert_eq!(m.eq_solimp()[eq][..2], [D_IMP, D_IMP]);
            let mj = m.body_invweight0()[rod][0] + m.body_invweight0()[slider][0];
            let ours = connect_diag_approx(&p.derived(), EPS / refine);
            assert!((mj / ours - 1.0).abs() < 1e-4, "{set} refine {refine}: MuJoCo {mj}, formula {ours}");
        }
        let t = xval::data::config::override_params(&c.params["code_A"], [("refine", 0.5)]).unwrap();
        match SYSTEM.bind("code_A", &t) {
            Err(e) => assert!(e.contains("refine"), "{e}"),
            Ok(_) => panic!("refine < 1 accepted"),
        }
    }

    /// The linkage error the engine produces is the soft connect's quasi-static error
    /// (`violation_model`, the TOML's `violation` derivation), step by step along B_stiff's
    /// spin-up (the stiff link: both the lag term and the compliance term matter), read from
    /// the engine's own th, th' and tendon force.
    #[test]
    fn violation_follows_the_soft_connect_model() {
        let c = cfg();
        for (set, steps) in [("code_B", 11_000), ("code_A", 12_800)] {
            let p: Params = c.params[set].clone().try_into().unwrap();
            let bound = SYSTEM.bind(set, &c.params[set]).unwrap();
            let e = Engine::load(&SYSTEM, &*bound, &mjcf(), 1e-5).unwrap();
            let d = p.derived();
            let diag_a = connect_diag_approx(&d, EPS);
            let mut data = e.data(&[Waveform::Constant { value: 7.0 }]).unwrap();
            let y0 = [0.008726646259971648, 0.15553391471321784, 0.0, 0.0];
            e.forward_at(&mut data, 0.0, &y0).unwrap();
            let xdof = e.model.jnt_dofadr(e.model.joint_id("x").unwrap());
            let (mut vmax, mut dmax) = (0.0f64, 0.0f64);
            for _ in 0..steps {
                data.step().unwrap();
                data.forward().unwrap();
                let (th, thd) = (data.qpos()[e.map.qpos[0]], data.qvel()[e.map.dof[0]]);
                let v = e.violation(&data).unwrap();
                let pred = violation_model(&d, diag_a, TC, th, thd, data.qfrc_passive()[xdof]);
                vmax = vmax.max(v.abs());
                dmax = dmax.max((v - pred).abs());
            }
            println!("{set}: max |x_e - f| = {vmax:e} m, model off by at most {dmax:e} m");
            assert!(vmax > 5e-6, "{set}: a linkage error to explain ({vmax:e} m)");
            assert!(dmax < 0.05 * vmax, "{set}: model off by {dmax:e} m of {vmax:e} m");
        }
    }
}
