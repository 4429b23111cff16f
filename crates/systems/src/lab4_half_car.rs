//! `lab4_half_car`: half car (bicycle model) under sinusoidal steering at constant forward speed,
//! linear and non-linear tire-slip models (notes §4.4 "Lab 4, Simulation of half car, stability",
//! lines 12590–14861; spec `lab4_half_car.md`).
//!
//! State (14215, 14245: "order is V,r,theta,X,Y"): x = (V, r, th, X, Y), V the lateral velocity
//! of the c.g. along body y, r = th' the yaw rate, th the heading from world X, (X, Y) the c.g.
//! The forward speed u (body x) is held at U (12714–12715).
//!
//! Engine (spec "MuJoCo model notes"): one body `car` on slides `X`, `Y` and hinge `th` (all extra
//! joints of a first-order state). `to_engine` writes qpos = (X, Y, th) and qvel = (U c - V s,
//! U s + V c, r); `from_engine` reads V = -s X' + c Y'; `acc_from_engine` gives
//! V' = -s X'' + c Y'' - r u (the derivative of V = -s X' + c Y' with th' = r), r' = qacc[th] and
//! the kinematic rates from qvel. Forces through [`System::passive`] (mjcb_passive, at every RK4
//! stage, at the stage time and state; [`tire_qfrc`]): with u = c X' + s Y', V = -s X' + c Y',
//! - slip angles from the axle velocities, alpha_f = delta - atan2(V + a r, u),
//!   alpha_r = atan2(b r - V, u), delta = delta0 sin(2 pi f t);
//! - Yf = Cf alpha_f along the steered wheel's left normal (-sin(th+delta), cos(th+delta)) at site
//!   `front`, Yr = Cr alpha_r along body +y at site `rear` (linear at every amplitude);
//! - the speed hold Fx = Yf sin(delta) - m r V + m k_u (U - u) along body x at the c.g.: body-x
//!   Newton m (u' - r V) = Fx - Yf sin(delta) then reads u' = k_u (U - u), so u = U is kept
//!   exactly in continuous time and the feedback only pulls back integration round-off.
//!   The violation signal is u - U.
//!
//! Parameters (spec "Parameters"): each set gives the GUI's inputs; [`CodeData::run_tag_callback`]
//! transcribes the code's computations (13472–13522), with the GUI-entry conversions applied for
//! `units = "gui"` (set `notes_gui`) and not for `units = "si"` (set `nominal_si`). The notes'
//! own table relations (12805–12828: Cr = ku (a/b) Cf, Iz = m a b/2, Ucrit^2 =
//! (a+b)^2 Cf Cr/(m (a Cf - b Cr)), U = lambda Ucrit) are the same expressions; every stage uses
//! these numbers.
//!
//! Stages, in derivation order:
//! - `coupled` (12687–12745): slip angles with atan, m (V' + r U) = Yr + Yf cos(delta) and the
//!   printed `Iz r' = Yf cos(delta) - b Yr` (12745), which lacks the lever arm a of the front force.
//! - `explicit` (12747–12773): the same equations solved, `r' = Yf cos(delta)/Iz - b Yr/Iz`
//!   (12759–12765), again without a.
//! - `state_linear` (12830–12870) and `state_nonlinear` (12872–12921): the two printed first-order
//!   lists; the non-linear one has `a Yf cos(delta)/Iz`.
//! - `code.rhsNONLINEAR`, `code.rhsLINEAR` (14214–14262): the Matlab right-hand sides, line by line.
//! - `project`: the suite's derivation, because `coupled` and `explicit` disagree with the engine.
//!   Newton–Euler for the car in its body frame, from the force vectors of the physical description:
//!   the axle velocities (u, V + a r) and (u, V - b r) give the slip angles by atan2; the front
//!   force Yf (-sin delta, cos delta) at (a, 0) and the rear force Yr (0, 1) at (-b, 0) give the
//!   body-y force and the moment about the c.g. by the planar cross product p_x F_y - p_y F_x;
//!   with u' = 0 (the hold), m (V' + r U) = F_y and Iz r' = M_z. It is the non-linear model, with
//!   the moment a Yf cos(delta) - b Yr that 12745 and 12759 print without a.
//!
//! L5: the linear stages' Jacobian about straight-line motion (V = r = 0, delta = 0) equals the
//! non-linear stages' there; the (V, r) block (the run's `linearise.block`) is compared with
//! `mjd_transitionFD`. The threshold sweep (`[sweeps]` in the TOML, module `xval::checks::sweeps`) locates
//! the critical speed on each side and the stability of each ku at 60 mph.

use serde::Deserialize;
use std::f64::consts::PI;
use xval::EngineJoint;
use xval::{edit, form, EngineMap};
use xval::{Approx, ApproxKind, CodeValue, HarnessError, JointKind, Layout, Lit, Num, Stage, StageKind, System, Var};

pub struct HalfCar;
pub static SYSTEM: HalfCar = HalfCar;

/// Units of a parameter set: `si` values go to the code's `data` as they stand; `gui` values are
/// the GUI's entries, converted as 13472–13522 do.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Units {
    Si,
    Gui,
}

/// The code's two branches (13491–13504).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// `underSteerBtn`: U entered.
    Understeer,
    /// U = criticalMultiplier * Ucrit.
    Oversteer,
}

/// One parameter set: the GUI's inputs (spec tables `nominal_si`, `notes_gui`). Read-only once
/// made: [`Params::data`] caches the code's derived `data` fields (a clone starts a fresh cache).
/// Generic over the number type so the diagnosis sees each number as a named leaf.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[serde(bound(deserialize = "N: Deserialize<'de>"))]
pub struct Params<N = f64> {
    pub units: Units,
    pub mode: Mode,
    /// Wheelbase a + b (`lenTag`).
    #[serde(rename = "L")]
    pub l: N,
    /// a/b (`abRatioTag`).
    #[serde(rename = "abRatio")]
    pub ab_ratio: N,
    /// Mass (`mTag`).
    pub m: N,
    /// Front cornering coefficient (`CFTag`; lb/deg entered for `gui`).
    #[serde(rename = "Cf")]
    pub cf: N,
    /// Steering frequency [Hz] (`fTag`).
    pub f: N,
    /// Steering amplitude (`deltaZeroTag`; deg entered for `gui`).
    #[serde(rename = "deltaZero")]
    pub delta_zero: N,
    /// Steering-mode parameter (`kuStableTag` / `unstableKuTag`).
    pub ku: N,
    /// Forward speed, understeer mode (`UTag`; mph entered for `gui`).
    #[serde(rename = "U", default)]
    pub u: Option<N>,
    /// Speed multiplier, oversteer mode (`criticalMultiplierTag`).
    #[serde(rename = "criticalMultiplier", default)]
    pub critical_multiplier: Option<N>,
    /// Feedback gain of the engine's speed hold [1/s] (engine only).
    pub k_u: N,
    /// `run_tag_callback(self)`, made on first use: the stages and the tire callback ask for it
    /// at every evaluation (six times per `coupled` evaluation), 0.6 % of a suite run (perf).
    #[serde(skip)]
    cache: std::sync::OnceLock<CodeData<N>>,
    /// [`Physical::of`], made on first use (the tire callback asks for it at every RK4 stage).
    #[serde(skip)]
    physical: std::sync::OnceLock<Physical>,
}

impl<N: Num> Clone for Params<N> {
    fn clone(&self) -> Params<N> {
        let Params { units, mode, l, ab_ratio, m, cf, f, delta_zero, ku, u, critical_multiplier, k_u, cache: _, physical: _ } = *self;
        Params {
            units,
            mode,
            l,
            ab_ratio,
            m,
            cf,
            f,
            delta_zero,
            ku,
            u,
            critical_multiplier,
            k_u,
            cache: Default::default(),
            physical: Default::default(),
        }
    }
}

/// The code's `data` fields after `runTag_Callback` (13472–13522).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CodeData<N = f64> {
    pub l: N,
    pub ab_ratio: N,
    pub m: N,
    pub cf: N,
    pub f: N,
    pub b: N,
    pub a: N,
    pub ic: N,
    pub ku: N,
    pub u: N,
    pub cr: N,
    /// Set in the oversteer branch only.
    pub ucrit: Option<N>,
    pub delta_zero: N,
}

/// `MPH=(60*60)/5280;` (13489).
pub const MPH: f64 = (60.0 * 60.0) / 5280.0;
/// `FTS=1/MPH;` (13490).
pub const FTS: f64 = 1.0 / MPH;
/// `2*pi`, typed once: inside a form over `N`, `f64 * f64` would resolve to `f64 * N`.
const TWO_PI: f64 = 2.0 * PI;

impl<N: Num> CodeData<N>
where
    f64: Lit<N>,
{
    /// `runTag_Callback`, 13472–13522, line by line (the GUI reads replaced by the set's values;
    /// the entry conversions only for `units = "gui"`).
    pub fn run_tag_callback(p: &Params<N>) -> CodeData<N> {
        let gui = p.units == Units::Gui;
        let l = p.l; // data.L=str2num(get(handles.lenTag,'String'));
        let ab_ratio = p.ab_ratio; // data.abRatio=...
        let m = p.m; // data.m=...
        let mut cf = p.cf; // data.Cf=...
        if gui {
            cf = cf * 180.0 / PI; // data.Cf=data.Cf*180/pi; %read as lb/degree, convert to lb/radian
        }
        let f = p.f; // data.f=...
        let b = l / (1.0 + ab_ratio); // data.b= data.L/(1+data.abRatio);
        let a = l - b; // data.a= data.L-data.b;
        let ic = m * a * b / 2.0; // data.Ic = data.m*data.a*data.b/2;
        let (ku, u, cr, ucrit);
        match p.mode {
            Mode::Understeer => {
                ku = p.ku; // data.ku=get(handles.kuStableTag,'Value');
                let mut uu = p.u.unwrap_or(N::from(f64::NAN)); // data.U=str2num(get(handles.UTag,'String'));
                if gui {
                    uu = uu * FTS; // data.U=data.U*FTS; %ft/sec
                }
                u = uu;
                cr = ku * (a / b) * cf; // data.Cr = data.ku*(data.a/data.b)*data.Cf;
                ucrit = None;
            }
            Mode::Oversteer => {
                ku = p.ku; // data.ku=get(handles.unstableKuTag,'Value');
                cr = ku * (a / b) * cf; // data.Cr = data.ku*(data.a/data.b)*data.Cf;
                                        // data.Ucrit = sqrt( (data.a+data.b)^2*(data.Cf*data.Cr)/(data.m*(data.a*data.Cf-data.b*data.Cr)));
                let uc = ((a + b).powi(2) * (cf * cr) / (m * (a * cf - b * cr))).sqrt();
                ucrit = Some(uc);
                u = p.critical_multiplier.unwrap_or(N::from(f64::NAN)) * uc; // data.U=data.criticalMultipler*data.Ucrit ;
            }
        }
        let mut delta_zero = p.delta_zero; // data.deltaZero=str2num(get(handles.deltaZeroTag,'String'));
        if gui {
            delta_zero = delta_zero * PI / 180.0; // data.deltaZero=data.deltaZero*pi/180;
        }
        CodeData { l, ab_ratio, m, cf, f, b, a, ic, ku, u, cr, ucrit, delta_zero }
    }

    /// `delta(t) = delta0 sin(2 pi f t)` (12787, 12834).
    pub fn delta(&self, t: N) -> N {
        self.delta_zero * (TWO_PI * self.f * t).sin()
    }

    /// `Ucrit^2 = (a+b)^2 Cf Cr / ( m (a Cf - b Cr) )` (12816–12825), whatever the branch.
    pub fn ucrit_printed(&self) -> N {
        let (a, b, cf, cr, m) = (self.a, self.b, self.cf, self.cr, self.m);
        ((a + b).powi(2) * cf * cr / (m * (a * cf - b * cr))).sqrt()
    }
}

impl<N: Num> Params<N>
where
    f64: Lit<N>,
{
    pub fn data(&self) -> CodeData<N> {
        *self.cache.get_or_init(|| CodeData::run_tag_callback(self))
    }
}

/// The engine side's values, from the spec's physical description ("The system": L = a + b with
/// a/b = abRatio, Iz = m a b / 2, Cr = ku (a/b) Cf, delta(t) = delta0 sin(2 pi f t), the
/// GUI entries' units converted: lb/deg to lb/rad, mph to ft/s, deg to rad), written apart from
/// the notes' code ([`CodeData`]) in expressions of its own. Every value the engine takes
/// (`configure_model`, the tire forces, the map of the state) comes from here, so an error in the
/// code's computation shows in the stages that use it and in the code values
/// ([`System::code_values`]) instead of moving the model with it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Physical {
    pub m: f64,
    pub a: f64,
    pub b: f64,
    pub iz: f64,
    pub cf: f64,
    pub cr: f64,
    pub u: f64,
    pub delta_zero: f64,
    pub f: f64,
    /// The critical speed of the linear model (oversteer sets only, where U is a multiple of it).
    pub ucrit: Option<f64>,
}

impl Physical {
    pub fn of(p: &Params) -> Physical {
        let gui = p.units == Units::Gui;
        // The GUI's entries in the units the code works in (spec, "Set notes_gui").
        let cf = if gui { p.cf * (180.0 / PI) } else { p.cf }; // lb/deg x deg/rad
        let delta_zero = if gui { p.delta_zero.to_radians() } else { p.delta_zero };
        // L = a + b, a/b = abRatio.
        let b = p.l / (1.0 + p.ab_ratio);
        let a = p.ab_ratio * b;
        let iz = 0.5 * p.m * a * b;
        let cr = p.ku * p.ab_ratio * cf;
        let (u, ucrit) = match p.mode {
            Mode::Understeer => {
                let u = p.u.unwrap_or(f64::NAN);
                (if gui { u * 5280.0 / 3600.0 } else { u }, None)
            }
            Mode::Oversteer => {
                let uc = critical_speed(p.m, a, b, cf, cr);
                (p.critical_multiplier.unwrap_or(f64::NAN) * uc, Some(uc))
            }
        };
        Physical { m: p.m, a, b, iz, cf, cr, u, delta_zero, f: p.f, ucrit }
    }

    /// `delta(t) = delta0 sin(2 pi f t)` (spec "Steering").
    pub fn delta(&self, t: f64) -> f64 {
        self.delta_zero * (2.0 * PI * self.f * t).sin()
    }
}

/// The speed at which the linear model's (V, r) system loses stability, derived here from the
/// spec's force model rather than taken from the notes (12816): with the slip angles linear,
/// m (V' + U r) = -(Cf + Cr) V/U + (b Cr - a Cf) r/U and Iz r' = (b Cr - a Cf) V/U -
/// (a^2 Cf + b^2 Cr) r/U; the determinant of that system vanishes where
/// U^2 = ((Cf + Cr)(a^2 Cf + b^2 Cr) - (b Cr - a Cf)^2) / (m (a Cf - b Cr)), independent of Iz.
fn critical_speed(m: f64, a: f64, b: f64, cf: f64, cr: f64) -> f64 {
    (((cf + cr) * (a * a * cf + b * b * cr) - (b * cr - a * cf).powi(2)) / (m * (a * cf - b * cr))).sqrt()
}

/// The code's derived values beside the engine's (the notes' runTag_Callback against the spec).
pub fn code_values(d: &CodeData, e: &Physical, gui: bool) -> Vec<CodeValue> {
    // The set's own units: SI, or the code's feet and pounds for the GUI's entries.
    let (m, kg_m2, n_rad, m_s) = if gui { ("ft", "ft^2 x the mass as entered", "lb/rad", "ft/s") } else { ("m", "kg m^2", "N/rad", "m/s") };
    let mut v = vec![
        CodeValue { name: "b (data.b)", seed_lines: "13480", unit: m, code: d.b, spec: e.b, against: None },
        CodeValue { name: "a (data.a)", seed_lines: "13481", unit: m, code: d.a, spec: e.a, against: None },
        CodeValue { name: "Iz (data.Ic)", seed_lines: "13482", unit: kg_m2, code: d.ic, spec: e.iz, against: None },
        CodeValue { name: "Cf (data.Cf)", seed_lines: "13476", unit: n_rad, code: d.cf, spec: e.cf, against: None },
        CodeValue { name: "Cr (data.Cr)", seed_lines: "13496, 13500", unit: n_rad, code: d.cr, spec: e.cr, against: None },
        CodeValue { name: "U (data.U)", seed_lines: "13493-13495, 13504", unit: m_s, code: d.u, spec: e.u, against: None },
        CodeValue {
            name: "deltaZero (data.deltaZero)",
            seed_lines: "13511-13520",
            unit: "rad",
            code: d.delta_zero,
            spec: e.delta_zero,
            against: None,
        },
    ];
    if let (Some(c), Some(s)) = (d.ucrit, e.ucrit) {
        v.push(CodeValue { name: "Ucrit (data.Ucrit)", seed_lines: "13501-13503", unit: m_s, code: c, spec: s, against: None });
    }
    v
}

impl Params {
    /// The engine side's values ([`Physical`]), computed once.
    pub fn physical(&self) -> Physical {
        *self.physical.get_or_init(|| Physical::of(self))
    }
}

static STATE: [Var; 5] = [
    // The `nominal_si` runs' units; the `notes_gui` runs give ft and ft/s (`state_units`).
    Var { name: "V", unit: "m/s" },
    Var { name: "r", unit: "rad/s" },
    Var { name: "th", unit: "rad" },
    Var { name: "X", unit: "m" },
    Var { name: "Y", unit: "m" },
];

static JOINTS: [EngineJoint; 3] = [
    EngineJoint { joint: "X", kind: JointKind::Slide },
    EngineJoint { joint: "Y", kind: JointKind::Slide },
    EngineJoint { joint: "th", kind: JointKind::Hinge },
];

/// Body-frame velocities (u, V), yaw rate r and heading th of an engine state.
fn body_velocity(map: &EngineMap, qpos: &[f64], qvel: &[f64]) -> (f64, f64, f64, f64) {
    let th = qpos[map.extra_qpos[2]];
    let (xd, yd, r) = (qvel[map.extra_dof[0]], qvel[map.extra_dof[1]], qvel[map.extra_dof[2]]);
    let (s, c) = th.sin_cos();
    (c * xd + s * yd, -s * xd + c * yd, r, th)
}

/// The engine's generalized forces on (X, Y, th) at a state and time (module doc comment):
/// the tire forces from the axle velocities and the speed hold, each a world force at its site,
/// with the moment (p - x_cg) x F about the hinge.
pub fn tire_qfrc(d: &Physical, k_u: f64, map: &EngineMap, qpos: &[f64], qvel: &[f64], t: f64) -> [f64; 3] {
    let (u, v, r, th) = body_velocity(map, qpos, qvel);
    let (s, c) = th.sin_cos();
    let delta = d.delta(t);
    let alpha_f = delta - (v + d.a * r).atan2(u);
    let alpha_r = (d.b * r - v).atan2(u);
    let (yf, yr) = (d.cf * alpha_f, d.cr * alpha_r);
    let (sd, cd) = (th + delta).sin_cos();
    let ff = [-sd * yf, cd * yf];
    let fr = [-s * yr, c * yr];
    let fx = yf * delta.sin() - d.m * r * v + d.m * k_u * (d.u - u);
    let fc = [c * fx, s * fx];
    let pf = [d.a * c, d.a * s];
    let pr = [-d.b * c, -d.b * s];
    let torque = (pf[0] * ff[1] - pf[1] * ff[0]) + (pr[0] * fr[1] - pr[1] * fr[0]);
    [ff[0] + fr[0] + fc[0], ff[1] + fr[1] + fc[1], torque]
}

/// The linear model (12830-12870) and the code's rhsLINEAR (14239-14262) linearise the slip
/// angles and drop cos(delta). The car is odd about straight running at U when the steering is
/// scaled with the state ((V, r, delta) -> -(V, r, delta) mirrors the motion), so what they
/// neglect, atan z - z and Yf (cos delta - 1), is cubic in the amplitude: relative error O(eps^2).
const LINEAR: Approx = Approx {
    kind: ApproxKind::Linear,
    seed_lines: "12668, 12684 (small slip angles), 12830-12832 (linear equations), 12875-12876",
    order: 2.0,
    why: "odd about straight running (mirror symmetry with the steering scaled): the neglected terms are cubic",
};

impl System for HalfCar {
    type Params = Params;
    const ID: &'static str = "lab4_half_car";
    const TITLE: &'static str = "Half car (bicycle model) under sinusoidal steering: linear and non-linear tire-slip models";
    const LAYOUT: Layout = Layout::first_order(&STATE).extra_joints(&JOINTS);
    const POSITIVE: &'static [&'static str] = &["L", "abRatio", "m", "Cf", "ku", "k_u"];
    fn check_params(&self, p: &Params) -> Result<(), String> {
        if !(p.f.is_finite() && p.f >= 0.0 && p.delta_zero.is_finite()) {
            return Err(format!("f must be finite and >= 0 and deltaZero finite, got f = {}, deltaZero = {}", p.f, p.delta_zero));
        }
        match p.mode {
            Mode::Understeer if p.u.is_none() || p.critical_multiplier.is_some() => {
                return Err("mode = \"understeer\" takes U (and no criticalMultiplier)".into())
            }
            Mode::Oversteer if p.u.is_some() || p.critical_multiplier.is_none() => {
                return Err("mode = \"oversteer\" takes criticalMultiplier (and no U)".into())
            }
            _ => {}
        }
        let d = p.data();
        let margin = d.a * d.cf - d.b * d.cr;
        if p.mode == Mode::Oversteer && (margin.is_nan() || margin <= 0.0) {
            return Err(format!("oversteer mode needs a Cf > b Cr (ku < 1) for Ucrit to be real, got ku = {}", p.ku));
        }
        if !(d.u.is_finite() && d.u > 0.0) {
            return Err(format!("the forward speed U must be positive (every slip angle divides by it), got {}", d.u));
        }
        Ok(())
    }
    fn configure_model(&self, p: &Params, m: &mut mujoco::Model) -> Result<(), HarnessError> {
        let d = p.physical();
        edit::body_mass(m, "car", d.m)?;
        edit::body_inertia(m, "car", [d.iz, d.iz, d.iz])?;
        edit::site_pos(m, "front", [d.a, 0.0, 0.0])?;
        edit::site_pos(m, "rear", [-d.b, 0.0, 0.0])?;
        Ok(())
    }
    fn to_engine(&self, p: &Params, map: &EngineMap, x: &[f64], qpos: &mut [f64], qvel: &mut [f64]) {
        let u = p.physical().u;
        let (v, r, th) = (x[0], x[1], x[2]);
        let (s, c) = th.sin_cos();
        qpos[map.extra_qpos[0]] = x[3];
        qpos[map.extra_qpos[1]] = x[4];
        qpos[map.extra_qpos[2]] = th;
        qvel[map.extra_dof[0]] = u * c - v * s;
        qvel[map.extra_dof[1]] = u * s + v * c;
        qvel[map.extra_dof[2]] = r;
    }
    fn from_engine(&self, _p: &Params, map: &EngineMap, qpos: &[f64], qvel: &[f64], x: &mut [f64]) {
        let (_, v, r, th) = body_velocity(map, qpos, qvel);
        x[0] = v;
        x[1] = r;
        x[2] = th;
        x[3] = qpos[map.extra_qpos[0]];
        x[4] = qpos[map.extra_qpos[1]];
    }
    fn acc_from_engine(&self, _p: &Params, map: &EngineMap, qpos: &[f64], qvel: &[f64], qacc: &[f64], dx: &mut [f64]) {
        let (u, _, r, th) = body_velocity(map, qpos, qvel);
        let (s, c) = th.sin_cos();
        dx[0] = -s * qacc[map.extra_dof[0]] + c * qacc[map.extra_dof[1]] - r * u;
        dx[1] = qacc[map.extra_dof[2]];
        dx[2] = r;
        dx[3] = qvel[map.extra_dof[0]];
        dx[4] = qvel[map.extra_dof[1]];
    }
    /// The speed hold's violation u - U [m/s or ft/s].
    fn violation(&self, p: &Params, map: &EngineMap, qpos: &[f64], qvel: &[f64]) -> Option<f64> {
        let (u, ..) = body_velocity(map, qpos, qvel);
        Some(u - p.physical().u)
    }
    fn has_passive(&self) -> bool {
        true
    }
    fn passive(&self, p: &Params, map: &EngineMap, hook: &mujoco::Hook<'_>, qfrc: &mut [f64]) {
        let f = tire_qfrc(&p.physical(), p.k_u, map, hook.qpos(), hook.qvel(), hook.time());
        for (k, v) in f.iter().enumerate() {
            qfrc[map.extra_dof[k]] = *v;
        }
    }
    fn code_values(&self, p: &Params) -> Vec<CodeValue> {
        code_values(&p.data(), &p.physical(), p.units == Units::Gui)
    }
    fn stages(&self) -> Vec<Stage<Params>> {
        vec![
            Stage::printed(
                "coupled",
                "12689-12708 (slip angles, Yf, Yr), 12737-12745 (F = ma, moment); 12770-12773 (th', X', Y')",
                "m (V' + r U) = Yr + Yf cos(delta), Iz r' = Yf cos(delta) - b Yr (as printed, no a), atan slip angles",
                form!(FirstOrderCoupled, coupled),
            ),
            Stage::printed(
                "explicit",
                "12747-12773, with 12787 (delta), 12805-12828 (Cr, Iz)",
                "V' = Yf cos(delta)/m + Yr/m - r U, r' = Yf cos(delta)/Iz - b Yr/Iz (as printed, no a)",
                form!(FirstOrder, explicit),
            )
            .as_kind(StageKind::Explicit),
            Stage::printed(
                "state_linear",
                "12830-12870",
                "linear model: small-angle slip angles, no cos(delta); judged on small-amplitude runs",
                form!(FirstOrder, state_linear),
            )
            .approximates(LINEAR),
            Stage::printed(
                "state_nonlinear",
                "12872-12921",
                "non-linear model: atan slip angles, Yf cos(delta), r' = a Yf cos(delta)/Iz - Yr b/Iz",
                form!(FirstOrder, state_nonlinear),
            )
            .derived_from("explicit"),
            Stage::code(
                "code.rhsNONLINEAR",
                "14214-14232 (rhsNONLINEAR), 13472-13522 (runTag_Callback)",
                "lab4Main.m rhsNONLINEAR with the data fields of runTag_Callback",
                form!(FirstOrder, rhs_nonlinear),
            ),
            Stage::code(
                "code.rhsLINEAR",
                "14239-14262 (rhsLINEAR), 13472-13522 (runTag_Callback)",
                "lab4Main.m rhsLINEAR with the data fields of runTag_Callback; judged on small-amplitude runs",
                form!(FirstOrder, rhs_linear),
            )
            .approximates(LINEAR)
            .derived_from("state_linear"),
            Stage::project(
                "project",
                "derived (module doc comment); physical description 12706-12715",
                "Newton-Euler from the force vectors: moment a Yf cos(delta) - b Yr, atan2 slip angles",
                form!(FirstOrder, project),
            ),
        ]
    }
}

/// ```text
/// alpha_f(t) = delta(t) - atan( (V(t) + a r(t)) / U )          (12689-12695)
/// alpha_r(t) = atan( (b r(t) - V(t)) / U )                      (12696-12703)
/// Yf(t) = Cf alpha_f(t)                                          (12706)
/// Yr(t) = Cr alpha_r(t)                                          (12708)
/// m (V' + r U) = Yr + Yf cos(delta(t))                           (12737-12742)
/// Iz r' = Yf cos(delta) - b Yr                                   (12745)
/// th'(t) = r(t);  X'(t) = U cos(th) - V sin(th);  Y'(t) = U sin(th) + V cos(th)   (12770-12773)
/// ```
fn coupled<N: Num>(p: &Params<N>, t: N, x: &[N], dx: &[N], _u: &[N], res: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.data();
    let (a, b, m, iz, cf, cr, u) = (d.a, d.b, d.m, d.ic, d.cf, d.cr, d.u);
    let (v, r, th) = (x[0], x[1], x[2]);
    let delta = d.delta(t);
    let alpha_f = delta - ((v + a * r) / u).atan();
    let alpha_r = ((b * r - v) / u).atan();
    let yf = cf * alpha_f;
    let yr = cr * alpha_r;
    res[0] = m * (dx[0] + r * u) - (yr + yf * delta.cos());
    res[1] = iz * dx[1] - (yf * delta.cos() - b * yr);
    res[2] = dx[2] - r;
    res[3] = dx[3] - (u * th.cos() - v * th.sin());
    res[4] = dx[4] - (u * th.sin() + v * th.cos());
}

/// ```text
/// V' = Yf cos(delta(t)) / m + Yr / m - r U                       (12749-12757)
/// r' = Yf cos(delta(t)) / Iz - b Yr / Iz                          (12759-12765)
/// th'(t) = r(t)                                                   (12770)
/// X'(t) = U cos(th(t)) - V(t) sin(th(t))                          (12772)
/// Y'(t) = U sin(th(t)) + V(t) cos(th(t))                          (12773)
/// ```
/// Yf, Yr and the slip angles as in `coupled` (12689-12708); delta (12787), Cr = ku (a/b) Cf
/// (12805-12808), Iz = m a b / 2 (12826-12828).
fn explicit<N: Num>(p: &Params<N>, t: N, x: &[N], _u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.data();
    let (a, b, m, cf, u) = (d.a, d.b, d.m, d.cf, d.u);
    let cr = d.ku * (a / b) * cf;
    let iz = m * a * b / 2.0;
    let (v, r, th) = (x[0], x[1], x[2]);
    let delta = d.delta_zero * (TWO_PI * d.f * t).sin();
    let alpha_f = delta - ((v + a * r) / u).atan();
    let alpha_r = ((b * r - v) / u).atan();
    let (yf, yr) = (cf * alpha_f, cr * alpha_r);
    dx[0] = yf * delta.cos() / m + yr / m - r * u;
    dx[1] = yf * delta.cos() / iz - b * yr / iz;
    dx[2] = r;
    dx[3] = u * th.cos() - v * th.sin();
    dx[4] = u * th.sin() + v * th.cos();
}

/// ```text
/// delta(t)   = delta0 sin(2 pi f t)                               (12834)
/// alpha_f(t) = delta(t) - (V(t) + a r(t)) / U                     (12836-12839)
/// alpha_r(t) = (b r(t) - V(t)) / U                                (12841-12844)
/// Yf(t) = Cf alpha_f(t)                                           (12845)
/// Yr(t) = Cr alpha_r(t)                                           (12847)
/// V'(t) = Yf(t)/m + Yr(t)/m - U r(t)                              (12849-12857)
/// r'(t) = a Yf(t)/Iz - Yr(t) b / Iz                               (12859-12866)
/// th'(t) = r(t)                                                   (12867)
/// X'(t) = U cos(th(t)) - V(t) sin(th(t))                          (12869)
/// Y'(t) = U sin(th(t)) + V(t) cos(th(t))                          (12870)
/// ```
fn state_linear<N: Num>(p: &Params<N>, t: N, x: &[N], _u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.data();
    let (a, b, m, cf, u) = (d.a, d.b, d.m, d.cf, d.u);
    let cr = d.ku * (a / b) * cf;
    let iz = m * a * b / 2.0;
    let (v, r, th) = (x[0], x[1], x[2]);
    let delta = d.delta_zero * (TWO_PI * d.f * t).sin();
    let alpha_f = delta - (v + a * r) / u;
    let alpha_r = (b * r - v) / u;
    let yf = cf * alpha_f;
    let yr = cr * alpha_r;
    dx[0] = yf / m + yr / m - u * r;
    dx[1] = a * yf / iz - yr * b / iz;
    dx[2] = r;
    dx[3] = u * th.cos() - v * th.sin();
    dx[4] = u * th.sin() + v * th.cos();
}

/// ```text
/// delta(t)   = delta0 sin(2 pi f t)                               (12878)
/// alpha_f(t) = delta(t) - atan( (V(t) + a r(t)) / U )             (12880-12886)
/// alpha_r(t) = atan( (b r(t) - V(t)) / U )                        (12887-12894)
/// Yf(t) = Cf alpha_f(t)                                           (12895)
/// Yr(t) = Cr alpha_r(t)                                           (12897)
/// V'(t) = (Yf(t)/m) cos(delta(t)) + Yr(t)/m - U r(t)              (12899-12908)
/// r'(t) = a Yf(t) cos(delta(t)) / Iz - Yr(t) b / Iz               (12910-12917)
/// th'(t) = r(t)                                                   (12918)
/// X'(t) = U cos(th(t)) - V(t) sin(th(t))                          (12920)
/// Y'(t) = U sin(th(t)) + V(t) cos(th(t))                          (12921)
/// ```
fn state_nonlinear<N: Num>(p: &Params<N>, t: N, x: &[N], _u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.data();
    let (a, b, m, cf, u) = (d.a, d.b, d.m, d.cf, d.u);
    let cr = d.ku * (a / b) * cf;
    let iz = m * a * b / 2.0;
    let (v, r, th) = (x[0], x[1], x[2]);
    let delta = d.delta_zero * (TWO_PI * d.f * t).sin();
    let alpha_f = delta - ((v + a * r) / u).atan();
    let alpha_r = ((b * r - v) / u).atan();
    let yf = cf * alpha_f;
    let yr = cr * alpha_r;
    dx[0] = (yf / m) * delta.cos() + yr / m - u * r;
    dx[1] = a * yf * delta.cos() / iz - yr * b / iz;
    dx[2] = r;
    dx[3] = u * th.cos() - v * th.sin();
    dx[4] = u * th.sin() + v * th.cos();
}

/// ```matlab
/// function dy=rhsNONLINEAR(t,y)
/// %order is V,r,theta,X,Y
/// theta = y(3);
/// r = y(2);
/// v = y(1);
/// steering = data.deltaZero*sin(2*pi*data.f*t);
/// alphaf = steering-atan ( (v+data.a*r) / data.U );
/// alphar = atan ( (data.b*r-v) / data.U );
/// Yf = data.Cf*alphaf;
/// Yr = data.Cr*alphar;
/// dy = zeros(5,1);
/// dy(1) = (Yf/data.m)*cos(steering)+Yr/data.m-data.U * r; %V
/// dy(2) = (data.a*Yf/data.Ic)*cos(steering)-data.b*Yr/data.Ic; %r
/// dy(3) = r; %theta
/// dy(4) = data.U*cos(theta)-v*sin(theta); %X
/// dy(5) = data.U*sin(theta)+v*cos(theta); %Y
/// end
/// ```
fn rhs_nonlinear<N: Num>(p: &Params<N>, t: N, y: &[N], _u: &[N], dy: &mut [N])
where
    f64: Lit<N>,
{
    let data = p.data();
    let theta = y[2];
    let r = y[1];
    let v = y[0];
    let steering = data.delta_zero * (TWO_PI * data.f * t).sin();
    let alphaf = steering - ((v + data.a * r) / data.u).atan();
    let alphar = ((data.b * r - v) / data.u).atan();
    let yf = data.cf * alphaf;
    let yr = data.cr * alphar;
    dy[0] = (yf / data.m) * steering.cos() + yr / data.m - data.u * r;
    dy[1] = (data.a * yf / data.ic) * steering.cos() - data.b * yr / data.ic;
    dy[2] = r;
    dy[3] = data.u * theta.cos() - v * theta.sin();
    dy[4] = data.u * theta.sin() + v * theta.cos();
}

/// ```matlab
/// function dy=rhsLINEAR(t,y)
/// %order is V,r,theta,X,Y
/// alphaf=data.deltaZero*sin(2*pi*data.f*t)-...
/// (y(1)+data.a*y(2))/data.U ;
///  alphar=(data.b*y(2)-y(1))/data.U;
/// Yf = data.Cf*alphaf;
/// Yr= data.Cr*alphar;
/// dy=zeros(5,1);
/// dy(1)=Yf/data.m + Yr/data.m - data.U * y(2); %V
/// dy(2)=data.a*Yf/data.Ic - data.b*Yr/data.Ic; %r
/// dy(3)=y(2); %theta
/// dy(4)=data.U*cos(y(3))-y(1)*sin(y(3)); %X
/// dy(5)=data.U*sin(y(3))+y(1)*cos(y(3)); %Y
/// end
/// ```
fn rhs_linear<N: Num>(p: &Params<N>, t: N, y: &[N], _u: &[N], dy: &mut [N])
where
    f64: Lit<N>,
{
    let data = p.data();
    let alphaf = data.delta_zero * (TWO_PI * data.f * t).sin() - (y[0] + data.a * y[1]) / data.u;
    let alphar = (data.b * y[1] - y[0]) / data.u;
    let yf = data.cf * alphaf;
    let yr = data.cr * alphar;
    dy[0] = yf / data.m + yr / data.m - data.u * y[1];
    dy[1] = data.a * yf / data.ic - data.b * yr / data.ic;
    dy[2] = y[1];
    dy[3] = data.u * y[2].cos() - y[0] * y[2].sin();
    dy[4] = data.u * y[2].sin() + y[0] * y[2].cos();
}

/// The suite's derivation (module doc comment): Newton–Euler in the body frame from the force
/// vectors, with u = U held (u' = 0).
fn project<N: Num>(p: &Params<N>, t: N, x: &[N], _u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.data();
    let (v, r, th) = (x[0], x[1], x[2]);
    let u = d.u;
    let delta = d.delta(t);
    // Axle points and their velocities in the body frame: v_P = (u, V) + r z x p.
    let (pf, pr) = ([d.a, N::from(0.0)], [-d.b, N::from(0.0)]);
    let vel = |p: [N; 2]| [u - r * p[1], v + r * p[0]];
    let (vf, vr) = (vel(pf), vel(pr));
    // Slip angle: wheel heading minus the direction of the axle's velocity (counter-clockwise).
    let alpha_f = delta - vf[1].atan2(vf[0]);
    let alpha_r = 0.0 - vr[1].atan2(vr[0]);
    // Forces along each wheel's left normal.
    let ff = [-delta.sin() * d.cf * alpha_f, delta.cos() * d.cf * alpha_f];
    let fr = [N::from(0.0), d.cr * alpha_r];
    let cross = |p: [N; 2], f: [N; 2]| p[0] * f[1] - p[1] * f[0];
    let fy = ff[1] + fr[1];
    let mz = cross(pf, ff) + cross(pr, fr);
    // Body-frame Newton: m (V' + r u) = F_y; Iz r' = M_z.
    dx[0] = fy / d.m - r * u;
    dx[1] = mz / d.ic;
    let (s, c) = (th.sin(), th.cos());
    dx[2] = r;
    dx[3] = u * c - v * s;
    dx[4] = u * s + v * c;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn si(ku: f64, mode: Mode) -> Params {
        Params {
            units: Units::Si,
            mode,
            l: 2.7,
            ab_ratio: 0.8,
            m: 1520.0,
            cf: 88000.0,
            f: 0.4,
            delta_zero: 0.021,
            ku,
            u: (mode == Mode::Understeer).then_some(24.5),
            critical_multiplier: (mode == Mode::Oversteer).then_some(1.15),
            k_u: 50.0,
            cache: Default::default(),
            physical: Default::default(),
        }
    }

    /// The engine side is computed apart from the notes' code: on every parameter set of the
    /// data file the two agree to rounding, and a geometry error planted in the code's values
    /// (`a = L + b` for `a = L - b`, the case that once went unseen) leaves the model's values as
    /// they were and shows as a code value that is not reproduced.
    #[test]
    fn a_geometry_error_in_the_code_moves_the_code_values_not_the_model() {
        let cfg = xval::data::config::SystemConfig::load(&crate::data_dir().join("lab4_half_car.toml")).unwrap();
        for (name, table) in &cfg.params {
            let p: Params = table.clone().try_into().unwrap();
            for v in code_values(&p.data(), &p.physical(), p.units == Units::Gui) {
                assert!((v.code - v.spec).abs() <= 1e-12 * v.spec.abs(), "{name}: {v:?}");
            }
        }
        let p = si(1.1, Mode::Understeer);
        let engine = p.physical();
        let mut planted = CodeData::run_tag_callback(&p);
        planted.a = planted.l + planted.b;
        // Planted into the cache the stages and the hooks read: the hooks read the engine side.
        p.cache.set(planted).unwrap();
        assert_eq!(p.physical(), engine, "the engine's values do not move with the code's");
        let off: Vec<&str> = code_values(&p.data(), &p.physical(), p.units == Units::Gui)
            .iter()
            .filter(|v| (v.code - v.spec).abs() > 1e-12 * v.spec.abs())
            .map(|v| v.name)
            .collect();
        assert_eq!(off, ["a (data.a)"], "the planted value is the one reported");
        // And a stage that uses it moves (L1 then sees it against the unmoved engine).
        let x = [0.3, 0.2, 0.1, 0.0, 0.0];
        let (mut planted_dx, mut clean_dx) = ([0.0; 5], [0.0; 5]);
        state_nonlinear(&p, 0.3, &x, &[], &mut planted_dx);
        state_nonlinear(&si(1.1, Mode::Understeer), 0.3, &x, &[], &mut clean_dx);
        assert!((planted_dx[1] - clean_dx[1]).abs() > 1e-3 * clean_dx[1].abs(), "{planted_dx:?} {clean_dx:?}");
    }

    #[test]
    fn code_data_follows_run_tag_callback() {
        let d = si(1.1, Mode::Understeer).data();
        assert!((d.b - 1.5).abs() < 1e-15 && (d.a - 1.2).abs() < 1e-15 && (d.ic - 1368.0).abs() < 1e-9, "{d:?}");
        assert!((d.cr - 77440.0).abs() < 1e-8);
        let d = si(0.9, Mode::Oversteer).data();
        assert!((d.cr - 63360.0).abs() < 1e-8);
        assert!((d.u - 1.15 * d.ucrit.unwrap()).abs() < 1e-12);
        let gui = Params {
            units: Units::Gui,
            l: 8.5,
            m: 3200.0,
            cf: 158.0,
            f: 0.3,
            delta_zero: 1.5,
            ku: 0.9,
            critical_multiplier: Some(1.0),
            ..si(0.9, Mode::Oversteer)
        };
        let d = gui.data();
        // The printed critical speed 13.46 mph (12951-12952), written by the code as Ucrit*MPH.
        assert!((d.ucrit.unwrap() * MPH - 13.46).abs() < 5e-3, "{}", d.ucrit.unwrap() * MPH);
        assert!((d.delta_zero - 1.5 * PI / 180.0).abs() < 1e-15);
    }

    /// Every non-linear form gives the same x'; `coupled` and `explicit` differ in r' only, by
    /// (1 - a) Yf cos(delta)/Iz; the linear forms agree with each other.
    #[test]
    fn stages_agree_where_the_printed_equations_do() {
        let p = si(1.1, Mode::Understeer);
        let x = [0.3, -0.1, 0.4, 5.0, -2.0];
        let eval = |name: &str| {
            let st = SYSTEM.stages().into_iter().find(|s| s.name == name).unwrap();
            let f = st.form.bind(&p, 5, &[]);
            let mut dx = [0.0; 5];
            f.eval(0.7, &x, &[], &mut dx).unwrap();
            dx
        };
        let nl = eval("state_nonlinear");
        for n in ["code.rhsNONLINEAR", "project"] {
            let o = eval(n);
            for k in 0..5 {
                assert!((o[k] - nl[k]).abs() < 1e-12 * (1.0 + nl[k].abs()), "{n}[{k}]: {o:?} vs {nl:?}");
            }
        }
        let (lin, code_lin) = (eval("state_linear"), eval("code.rhsLINEAR"));
        for k in 0..5 {
            assert!((lin[k] - code_lin[k]).abs() < 1e-12 * (1.0 + lin[k].abs()));
        }
        for n in ["coupled", "explicit"] {
            let o = eval(n);
            assert!((o[0] - nl[0]).abs() < 1e-12 * (1.0 + nl[0].abs()), "{n}: {o:?}");
            assert!((o[1] - nl[1]).abs() > 1e-3, "{n} r' should differ: {o:?} vs {nl:?}");
        }
    }

    #[test]
    fn parameters_are_checked() {
        let p = si(1.1, Mode::Oversteer);
        assert!(SYSTEM.check_params(&p).unwrap_err().contains("a Cf > b Cr"));
        assert!(SYSTEM.check_params(&si(0.9, Mode::Oversteer)).is_ok());
        let mut p = si(1.1, Mode::Understeer);
        p.u = Some(0.0);
        assert!(SYSTEM.check_params(&p).unwrap_err().contains("positive"));
    }

    /// Required check (1): forces written once per `mj_step` (into `qfrc_applied`, held over the
    /// four RK4 stages, as MuJoCo holds it) integrate a different system from forces evaluated at
    /// every RK4 stage (the passive hook). Both engines start from run_b's state with run_b's
    /// set (delta0 = 0.09 rad, f = 0.3 Hz, U = 20 m/s) and are compared at T = 2 s with the printed
    /// non-linear model (`state_nonlinear`, which L1 shows to be the engine's dynamics to 1e-14)
    /// integrated by RK4 at h/16 as the reference; the measured errors and their orders over
    /// h = 4e-3 .. 2.5e-4 s are printed (`--nocapture`) and checked: per stage at RK4's order
    /// (about 4), once per step at first order, and the latter larger by orders of magnitude.
    #[test]
    fn forces_once_per_step_integrate_a_different_system() {
        use xval::sim::engine::Engine;
        use xval::DynSystem;
        let p = Params { f: 0.3, delta_zero: 0.09, u: Some(20.0), ..si(1.1, Mode::Understeer) };
        let cfg = xval::data::config::SystemConfig::load(&crate::data_dir().join("lab4_half_car.toml")).unwrap();
        let table = cfg.params["run_b"].clone();
        let bound = SYSTEM.bind("run_b", &table).unwrap();
        let mjcf = crate::mjcf_dir().join("lab4_half_car.xml");
        let x0 = [-0.4, 0.12, -0.45, 0.0, 0.0];
        let t_end: f64 = 2.0;
        // Reference: the printed non-linear model, RK4 at h/16 of the finest rung.
        let st = SYSTEM.stages().into_iter().find(|s| s.name == "state_nonlinear").unwrap();
        let f = st.form.bind(&p, 5, &[]);
        let href = 2.5e-4 / 16.0;
        let mut x = x0;
        let n = (t_end / href).round() as usize;
        for k in 0..n {
            xval::sim::integrate::rk4_step(|t, x, d| f.eval(t, x, &[], d), k as f64 * href, href, &mut x, &mut [0.0; 5]).unwrap();
        }
        let reference = x;
        let err = |y: &[f64]| (0..5).map(|i| (y[i] - reference[i]).abs()).fold(0.0, f64::max);
        let (mut per_stage, mut per_step) = (vec![], vec![]);
        let hs = [4.0e-3, 2.0e-3, 1.0e-3, 5.0e-4, 2.5e-4];
        for h in hs {
            let e = Engine::load(&SYSTEM as &dyn DynSystem, &*bound, &mjcf, h).unwrap();
            let steps = (t_end / h).round() as usize;
            let mut y = [0.0; 5];
            // Every RK4 stage: the engine's own data with the passive hook.
            let mut data = e.data(&[]).unwrap();
            e.forward_at(&mut data, 0.0, &x0).unwrap();
            for _ in 0..steps {
                data.step().unwrap();
            }
            e.read(&data, &mut y);
            per_stage.push(err(&y));
            // Once per step: no hook; the same forces from the state at the step's start.
            let mut data = mujoco::Data::new(&e.model).unwrap();
            e.forward_at(&mut data, 0.0, &x0).unwrap();
            for _ in 0..steps {
                let q = tire_qfrc(&p.physical(), p.k_u, &e.map, data.qpos(), data.qvel(), data.time());
                for (k, v) in q.iter().enumerate() {
                    data.qfrc_applied_mut()[e.map.extra_dof[k]] = *v;
                }
                data.step().unwrap();
            }
            e.read(&data, &mut y);
            per_step.push(err(&y));
        }
        let order = |v: &[f64]| (0..v.len() - 1).map(|i| (v[i] / v[i + 1]).log2()).collect::<Vec<_>>();
        let sci = |v: &[f64]| v.iter().map(|x| format!("{x:.3e}")).collect::<Vec<_>>().join(", ");
        eprintln!(
            "h = {hs:?}\nper RK4 stage: max |x - x_ref| = [{}], orders {:.3?}\nonce per step: max |x - x_ref| = [{}], orders {:.3?}",
            sci(&per_stage),
            order(&per_stage),
            sci(&per_step),
            order(&per_step)
        );
        for o in order(&per_step) {
            assert!((0.8..1.3).contains(&o), "once per step converges at first order: {per_step:?}");
        }
        // Per stage: RK4's order until the error reaches rounding (~4e-13 on |X| ~ 40 m).
        assert!(order(&per_stage)[0] > 3.5, "per stage converges at RK4's order: {per_stage:?}");
        assert!(per_step[3] > 1e6 * per_stage[3], "at h = 5e-4 s: {per_step:?} vs {per_stage:?}");
    }
}
