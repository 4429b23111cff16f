//! `lab5_trailer`: 2-DOF car trailer with a lateral hitch spring, **slip** rear tire (notes §4.5
//! "Lab 5, simulation of motion of a 2 degree of freedom car trailer", lines 14862–15515; spec
//! `lab5_trailer.md`). The no-slip model has another state (V is not one) and another engine force
//! (a penalty), so it is its own system, [`crate::lab5_trailer_noslip`], which shares this module's
//! parameters, MJCF layout and engine map.
//!
//! State (15210: "V , r , θ, δs"; Mathematica unknowns 15461): x = (V, r, th, delta_s), V the
//! lateral velocity of the c.g. along trailer body y over the ground, r = th', th the trailer's
//! heading from X, delta_s = Y_carhitch - Y_trailerhitch the spring's extension.
//!
//! Engine (spec "MuJoCo model notes"): the car's frame (inertial, origin at the car's hitch; the
//! ground moves at (-U, 0)). One body `trailer` with its frame at the trailer's hitch, on a slide
//! `hitch_y` (world Y, stiffness k, springref 0: the lateral spring, force -k y = +k delta_s) and a
//! hinge `yaw` about Z through the hitch. No X joint: the tree supplies the hitch force Fh. The
//! inertial sits at (-a, 0, 0) (mass m, Izz = Ig), site `axle` at (-L, 0, 0). The tire force goes
//! through [`System::passive`] (mjcb_passive, every RK4 stage), from the axle's velocity over the
//! ground at the stage's state ([`tire_qfrc`]):
//! `v_lat = -U sin th + y' cos th - L r`, `u_ax = U cos th + y' sin th`,
//! `alpha_t = atan2(-v_lat, u_ax)`, `Ft = Ct alpha_t` along (-sin th, cos th) at the axle, i.e. the
//! generalized forces (Ft cos th, -L Ft) on (hitch_y, yaw) (the axle's Jacobian columns (0, 1) and
//! (L sin th, -L cos th)). The constant forward speed is the ground's velocity in this frame.
//! Map: th = qpos[yaw], r = qvel[yaw], delta_s = -qpos[hitch_y], V = -U sin th + y' cos th - a r;
//! back: qvel[hitch_y] = (V + U sin th + a r)/cos th.
//!
//! Parameters (spec "Parameters"): a set is either the handout's Matlab lines (`set = "handout"`,
//! 14892–14903: b = L/(1+ab), a = L - b, I = gain m a b, k = m (2 pi 2)^2) or the Mathematica
//! panel's entries (`set = "code"`, converted by `process` 15437–15450: u0 = uu0 1000/3600,
//! b = 1./(1 + abRatio), a = L - b, k = m (2 pi f)^2, Ig = IgGain m a b). [`Params::data`] gives the
//! set's own values, which the engine and every stage but `code.process` use; the code stage
//! always computes its data with `process` ([`Params::process`]), from the set's entries in the
//! panel's units (the handout's U in m/s is entered as U x 3.6 km/hr; `f` is the spring frequency
//! both use). `process`'s b = 1./(1 + abRatio) lacks the factor L of the handout's b =
//! L/(1+ab): on the handout runs the code integrates another trailer (the suite shows it); on the
//! code_default runs it is the set's own geometry (the spec takes the set from `process`).
//!
//! Stages, in derivation order:
//! - `coupled` (15096–15115, the numbered set (1)–(5), = the first statement 15053–15094), with
//!   U' = 0 (15159) in (2), which gives Fh, and the tire law of 15160–15167 (atan).
//! - `coupled.small_th` (15117–15135): the set after "θ is small", Fh from its (2).
//! - `coupled.products_dropped` (15137–15167): the set with Fh θ and δs θ dropped, tire by atan.
//! - `state_slip` (15180–15208): the final first-order equations (1A)–(5A), Ft linear.
//! - `code.process` (15437–15474, `noslip == False` branch) with `process`'s data.
//! - `project`: the suite's derivation (the printed stages linearise the geometry, take the
//!   trailer's forward speed as U and drop Fh θ): Lagrange's equations for q = (y, th), y the
//!   hitch's Y (= -delta_s), in the car's inertial frame where the hitch's X is fixed: the c.g. at
//!   (-a cos th, y - a sin th) gives T = m/2 (y'^2 - 2 a cos th y' th' + a^2 th'^2) + Ig/2 th'^2,
//!   hence M = [[m, -m a c], [-m a c, m a^2 + Ig]], velocity terms (m a s th'^2, 0); the spring
//!   -k y on y; the tire force Ft (-s, c) at the axle (-L c, y - L s) gives (Ft c, -L Ft), with Ft
//!   from the axle's velocity over the ground by atan2 (no small angle). Then V = -U s + y' c - a r
//!   is differentiated: V' = -U c r - y' s r + y'' c - a r', and delta_s' = -y'. It is the
//!   engine's model written in the notes' state.
//!
//! L5: every stage's Jacobian at straight towing (x = 0) against `mjd_transitionFD` (4 engine
//! modes, all the notes' dynamics); the gain sweeps (`[sweeps]` in the TOML, module `xval::checks::sweeps`)
//! locate the threshold in Ig/(m a b) on each side.

use crate::lab5_common::{axle_qfrc, axle_velocity, configure, engine_state, lagrange_acc, Data, Params, JOINTS};
use xval::EngineMap;
use xval::{form, Approx, ApproxKind, CodeValue, HarnessError, Layout, Lit, Num, Stage, System, Var};

pub struct TrailerSlip;
pub static SYSTEM: TrailerSlip = TrailerSlip;

static STATE: [Var; 4] =
    [Var { name: "V", unit: "m/s" }, Var { name: "r", unit: "rad/s" }, Var { name: "th", unit: "rad" }, Var { name: "delta_s", unit: "m" }];

/// The slip tire's generalized forces at an engine state (module doc).
pub fn tire_qfrc(d: &Data, th: f64, yd: f64, r: f64) -> [f64; 2] {
    let (v_lat, u_ax) = axle_velocity(d, th, yd, r);
    axle_qfrc(d, th, d.ct * (-v_lat).atan2(u_ax))
}

/// Every printed stage of the slip model rests on the small-angle assumptions (14958-14978). The
/// trailer is odd about straight towing (mirror symmetry: (V, r, th, delta_s) -> -(...)), so a
/// term a stage neglects is cubic in the amplitude: the trailer's forward speed U cos th + ...
/// taken as U (an even factor on odd terms), Fh th and delta_s th (even, they enter only the
/// longitudinal balance), atan z as z: relative error O(eps^2).
const SMALL_ANGLE_WHY: &str = "odd about straight towing (mirror symmetry): every neglected term is cubic";
const FORWARD_SPEED_U: Approx = Approx {
    kind: ApproxKind::SmallIn(&["th"]),
    seed_lines: "14958-14961 (the trailer's forward speed taken as U), 14970-14978 (assumptions 1-5)",
    order: 2.0,
    why: SMALL_ANGLE_WHY,
};
const SMALL_TH: Approx =
    Approx { kind: ApproxKind::SmallIn(&["th"]), seed_lines: "15117 (θ is small), 14970", order: 2.0, why: SMALL_ANGLE_WHY };
const PRODUCTS_DROPPED: Approx = Approx {
    kind: ApproxKind::ProductsDropped,
    seed_lines: "15137-15138 (Fh θ and δs θ dropped), 14972-14974",
    order: 2.0,
    why: SMALL_ANGLE_WHY,
};
const LINEAR_TIRE: Approx =
    Approx { kind: ApproxKind::Linear, seed_lines: "15178 (small slip angle), 14978", order: 2.0, why: SMALL_ANGLE_WHY };

impl System for TrailerSlip {
    type Params = Params;
    const ID: &'static str = "lab5_trailer";
    const TITLE: &'static str = "Car trailer with a lateral hitch spring, slip rear tire (2 DOF)";
    const LAYOUT: Layout = Layout::first_order(&STATE).extra_joints(&JOINTS);
    // Every slip angle divides by U; m, L, ab, the gain, Ct and f scale every printed term.
    const POSITIVE: &'static [&'static str] = &["U", "m", "L", "ab", "gain", "Ct", "f"];
    fn check_params(&self, p: &Params) -> Result<(), String> {
        p.check()?;
        if p.n.is_some() {
            return Err("N is the no-slip penalty factor (lab5_trailer_noslip); the slip model has none".into());
        }
        Ok(())
    }
    fn configure_model(&self, p: &Params, m: &mut mujoco::Model) -> Result<(), HarnessError> {
        configure(&p.physical(), m)
    }
    fn to_engine(&self, p: &Params, map: &EngineMap, x: &[f64], qpos: &mut [f64], qvel: &mut [f64]) {
        let d = p.physical();
        let (v, r, th, ds) = (x[0], x[1], x[2], x[3]);
        qpos[map.extra_qpos[0]] = -ds;
        qpos[map.extra_qpos[1]] = th;
        qvel[map.extra_dof[0]] = (v + d.u * th.sin() + d.a * r) / th.cos();
        qvel[map.extra_dof[1]] = r;
    }
    fn from_engine(&self, p: &Params, map: &EngineMap, qpos: &[f64], qvel: &[f64], x: &mut [f64]) {
        let d = p.physical();
        let (y, th, yd, r) = engine_state(map, qpos, qvel);
        x[0] = -d.u * th.sin() + yd * th.cos() - d.a * r;
        x[1] = r;
        x[2] = th;
        x[3] = -y;
    }
    fn acc_from_engine(&self, p: &Params, map: &EngineMap, qpos: &[f64], qvel: &[f64], qacc: &[f64], dx: &mut [f64]) {
        let d = p.physical();
        let (_, th, yd, r) = engine_state(map, qpos, qvel);
        let (ydd, rd) = (qacc[map.extra_dof[0]], qacc[map.extra_dof[1]]);
        let (s, c) = th.sin_cos();
        dx[0] = -d.u * c * r - yd * s * r + ydd * c - d.a * rd;
        dx[1] = rd;
        dx[2] = r;
        dx[3] = -yd;
    }
    fn has_passive(&self) -> bool {
        true
    }
    fn passive(&self, p: &Params, map: &EngineMap, hook: &mujoco::Hook<'_>, qfrc: &mut [f64]) {
        let (_, th, yd, r) = engine_state(map, hook.qpos(), hook.qvel());
        let f = tire_qfrc(&p.physical(), th, yd, r);
        qfrc[map.extra_dof[0]] = f[0];
        qfrc[map.extra_dof[1]] = f[1];
    }
    fn code_values(&self, p: &Params) -> Vec<CodeValue> {
        p.code_values()
    }
    fn stages(&self) -> Vec<Stage<Params>> {
        vec![
            Stage::printed(
                "coupled",
                "15096-15115 (1)-(5), 15159 (U' = 0), 15160-15167 (Ft = Ct atan)",
                "the numbered set with cos th, sin th and Fh (from (2) with U' = 0); trailer forward speed U",
                form!(FirstOrderCoupled, coupled),
            )
            .approximates(FORWARD_SPEED_U),
            Stage::printed(
                "coupled.small_th",
                "15117-15135, 15159-15167",
                "th small: Fh th and k delta_s th kept, Fh from (2)",
                form!(FirstOrderCoupled, coupled_small_th),
            )
            .approximates(SMALL_TH),
            Stage::printed(
                "coupled.products_dropped",
                "15137-15157, 15160-15167",
                "Fh th and delta_s th dropped; Ft = Ct atan((b r - V)/U)",
                form!(FirstOrderCoupled, coupled_products_dropped),
            )
            .approximates(PRODUCTS_DROPPED),
            Stage::printed(
                "state_slip",
                "15180-15208 (1A)-(5A)",
                "the final linear equations; judged where the linearisation holds",
                form!(FirstOrder, state_slip),
            )
            .approximates(LINEAR_TIRE),
            Stage::code(
                "code.process",
                "15437-15461 (process, noslip == False), 15383-15431 (controls)",
                "Mathematica slip branch with process's b = 1./(1 + abRatio)",
                form!(FirstOrder, code_process),
            )
            .approximates(LINEAR_TIRE),
            Stage::project(
                "project",
                "derived (module doc comment); physical description 14964-15051",
                "Lagrange in (y, th) with the exact kinematics and atan2 slip angle, mapped to (V, r, th, delta_s)",
                form!(FirstOrder, project),
            ),
        ]
    }
}

/// `Ft = Ct alpha_t , alpha_t = atan( (b r - V) / U )` (15160-15167).
fn ft_atan<N: Num>(d: &Data<N>, v: N, r: N) -> N
where
    f64: Lit<N>,
{
    d.ct * ((d.b * r - v) / d.u).atan()
}

/// ```text
/// (1) Ft + k delta_s cos(th) - Fh sin(th) = m (V' + r U)           (15098-15103)
/// (2) k delta_s sin(th) + Fh cos(th) = m (U' - r V)                (15105-15110)
/// (3) (k delta_s cos(th)) a - Ft b - Fh sin(th) a = Ig r'          (15112)
/// (4) r = th'                                                      (15114)
/// (5) delta_s' = -(V cos(th) + U sin(th) + a r)                    (15115)
/// "U is constant, hence U' = 0" (15159); Ft = Ct atan((b r - V)/U) (15160-15167)
/// ```
/// (2) with U' = 0 is solved for Fh, which (1) and (3) then use.
fn coupled<N: Num>(p: &Params<N>, _t: N, x: &[N], dx: &[N], _u: &[N], res: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.data();
    let (m, a, b, ig, k, u) = (d.m, d.a, d.b, d.ig, d.k, d.u);
    let (v, r, th, ds) = (x[0], x[1], x[2], x[3]);
    let (s, c) = (th.sin(), th.cos());
    let ft = ft_atan(&d, v, r);
    let u_dot = 0.0;
    let fh = (m * (u_dot - r * v) - k * ds * s) / c;
    res[0] = ft + k * ds * c - fh * s - m * (dx[0] + r * u);
    res[1] = (k * ds * c) * a - ft * b - fh * s * a - ig * dx[1];
    res[2] = r - dx[2];
    res[3] = dx[3] + (v * c + u * s + a * r);
}

/// ```text
/// (1) Ft + k delta_s - Fh th = m (V' + r U)                        (15118-15123)
/// (2) k delta_s th + Fh = m (U' - r V)                             (15125-15130)
/// (3) k delta_s a - Ft b - Fh th a = Ig r'                         (15132)
/// (4) r = th'                                                      (15134)
/// (5) delta_s' = -(V + U th + a r)                                 (15135)
/// U' = 0 (15159); Ft = Ct atan((b r - V)/U) (15160-15167)
/// ```
fn coupled_small_th<N: Num>(p: &Params<N>, _t: N, x: &[N], dx: &[N], _u: &[N], res: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.data();
    let (m, a, b, ig, k, u) = (d.m, d.a, d.b, d.ig, d.k, d.u);
    let (v, r, th, ds) = (x[0], x[1], x[2], x[3]);
    let ft = ft_atan(&d, v, r);
    let u_dot = 0.0;
    let fh = m * (u_dot - r * v) - k * ds * th;
    res[0] = ft + k * ds - fh * th - m * (dx[0] + r * u);
    res[1] = k * ds * a - ft * b - fh * th * a - ig * dx[1];
    res[2] = r - dx[2];
    res[3] = dx[3] + (v + u * th + a * r);
}

/// ```text
/// (1) Ft + k delta_s = m (V' + r U)                                (15140-15145)
/// (2) Fh = m (U' - r V)                                            (15147-15152; removed, 15159)
/// (3) k delta_s a - Ft b = Ig r'                                   (15154)
/// (4) r = th'                                                      (15156)
/// (5) delta_s' = -(V + U th + a r)                                 (15157)
/// Ft = Ct alpha_t , alpha_t = atan( (b r - V) / U )                (15160-15167)
/// ```
fn coupled_products_dropped<N: Num>(p: &Params<N>, _t: N, x: &[N], dx: &[N], _u: &[N], res: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.data();
    let (m, a, b, ig, k, u) = (d.m, d.a, d.b, d.ig, d.k, d.u);
    let (v, r, th, ds) = (x[0], x[1], x[2], x[3]);
    let ft = ft_atan(&d, v, r);
    res[0] = ft + k * ds - m * (dx[0] + r * u);
    res[1] = k * ds * a - ft * b - ig * dx[1];
    res[2] = r - dx[2];
    res[3] = dx[3] + (v + u * th + a * r);
}

/// ```text
/// (1A) Ft = Ct (b r - V) / U                                       (15182-15186)
/// (2A) V' = Ft/m + k delta_s/m - r U                               (15188-15195)
/// (3A) r' = - Ft b / Ig + k delta_s a / Ig                         (15197-15205)
/// (4A) th' = r                                                     (15207)
/// (5A) delta_s' = -(V + U th + a r)                                (15208)
/// ```
fn state_slip<N: Num>(p: &Params<N>, _t: N, x: &[N], _u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.data();
    let (m, a, b, ig, k, u, ct) = (d.m, d.a, d.b, d.ig, d.k, d.u, d.ct);
    let (v, r, th, ds) = (x[0], x[1], x[2], x[3]);
    let ft = ct * (b * r - v) / u;
    dx[0] = ft / m + k * ds / m - r * u;
    dx[1] = -ft * b / ig + k * ds * a / ig;
    dx[2] = r;
    dx[3] = -(v + u * th + a * r);
}

/// ```mathematica
/// a = L - b;
/// F = c (b r[t] - v[t])/u0;
/// Ig = IgGain m a b;
/// If[noslip == False, {
/// eq1 = v'[t] == F/m + (k \[Delta][t])/m - r[t] u0;
///  eq2 = r'[t] == (k \[Delta][t] a )/Ig - (F b)/Ig;
/// eq3 = \[Theta]'[t] == r[t];
/// eq4 = \[Delta]'[t] == -(v[t] + u0 \[Theta][t] + a r[t]);
/// sol = First@DSolve[{eq1, eq2, eq3, eq4, v[0] == v0, r[0] == r0, \[Theta][0] == \[Theta]0,
///   \[Delta][0] == \[Delta]0}, {v[t], r[t], \[Theta][t], \[Delta][t]}, t]   (15448-15461)
/// ```
/// with `process`'s b, k, u0 (15437-15444). DSolve is the exact solution of these linear
/// equations; the harness's reference integrator (DOP853, tight tolerance) stands in for it.
fn code_process<N: Num>(p: &Params<N>, _t: N, x: &[N], _u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let Data { u: u0, m, a, b, ig, ct: c, k, .. } = p.process();
    let (v, r, theta, delta) = (x[0], x[1], x[2], x[3]);
    let f = c * (b * r - v) / u0;
    dx[0] = f / m + (k * delta) / m - r * u0;
    dx[1] = (k * delta * a) / ig - (f * b) / ig;
    dx[2] = r;
    dx[3] = -(v + u0 * theta + a * r);
}

/// The suite's derivation (module doc comment).
fn project<N: Num>(p: &Params<N>, _t: N, x: &[N], _u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.data();
    let (v, r, th, ds) = (x[0], x[1], x[2], x[3]);
    let (s, c) = (th.sin(), th.cos());
    let y = -ds;
    let yd = (v + d.u * s + d.a * r) / c;
    let (v_lat, u_ax) = axle_velocity(&d, th, yd, r);
    let ft = d.ct * (-v_lat).atan2(u_ax);
    let (ydd, rd) = lagrange_acc(&d, y, th, r, ft);
    dx[0] = -d.u * c * r - yd * s * r + ydd * c - d.a * rd;
    dx[1] = rd;
    dx[2] = r;
    dx[3] = -yd;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lab5_common::tests::{code, handout};
    use crate::lab5_common::Set;

    #[test]
    fn the_sets_follow_their_printed_computations() {
        let d = handout(1.0).data();
        assert!((d.b - 1.153297).abs() < 1e-6 && (d.a - 0.980303).abs() < 1e-6, "{d:?}");
        assert!((d.ct - 53518.84).abs() < 0.01 && (d.k - 129202.09).abs() < 0.01, "{d:?}");
        assert!((d.ig - d.m * d.a * d.b).abs() < 1e-9);
        let c = code(0.8).data();
        assert!((c.u - 22.0).abs() < 1e-12 && (c.b - 0.540541).abs() < 1e-6 && (c.a - 1.593059).abs() < 1e-6, "{c:?}");
        assert!((c.k - 32300.52).abs() < 0.01, "{c:?}");
        // process on the handout's entries: the same speed, process's b.
        let ph = handout(1.0).process();
        assert!((ph.u - 22.5).abs() < 1e-12 && (ph.b - 0.540541).abs() < 1e-6 && (ph.k - d.k).abs() < 1e-9);
    }

    fn eval(name: &str, p: &Params, x: &[f64; 4]) -> [f64; 4] {
        let st = SYSTEM.stages().into_iter().find(|s| s.name == name).unwrap();
        let f = st.form.bind(p, 4, &[]);
        let mut dx = [0.0; 4];
        f.eval(0.0, x, &[], &mut dx).unwrap();
        dx
    }

    /// Every stage has the same Jacobian at straight towing (the printed steps drop only terms of
    /// second order there), except the code on the handout set (process's b).
    #[test]
    fn linearisations_agree_at_straight_towing() {
        let eps = 1e-7;
        for p in [handout(0.9), code(1.2)] {
            let jac = |name: &str| {
                let mut j = [[0.0; 4]; 4];
                for k in 0..4 {
                    let (mut xp, mut xm) = ([0.0; 4], [0.0; 4]);
                    xp[k] = eps;
                    xm[k] = -eps;
                    let (a, b) = (eval(name, &p, &xp), eval(name, &p, &xm));
                    for i in 0..4 {
                        j[i][k] = (a[i] - b[i]) / (2.0 * eps);
                    }
                }
                j
            };
            let reference = jac("state_slip");
            for name in ["coupled", "coupled.small_th", "coupled.products_dropped", "project", "code.process"] {
                let j = jac(name);
                let diff = (0..16)
                    .map(|i| (j[i / 4][i % 4] - reference[i / 4][i % 4]).abs() / (1.0 + reference[i / 4][i % 4].abs()))
                    .fold(0.0, f64::max);
                if name == "code.process" && p.set == Set::Handout {
                    assert!(diff > 1e-2, "process's b on the handout set differs: {diff}");
                } else {
                    assert!(diff < 1e-6, "{name} {:?}: {diff}", p.set);
                }
            }
        }
    }

    /// The axle's velocity over the ground and the tire force's generalized forces against
    /// MuJoCo's own kinematics: `mj_jac` at the axle point (the body's frame origin plus the
    /// rotated (-L, 0, 0)) gives J qvel + (U, 0, 0) = the velocity over the moving ground and
    /// J^T F for the force along (-sin th, cos th): independent of `axle_velocity`/`axle_qfrc`.
    #[test]
    fn axle_kinematics_are_mujocos() {
        use xval::sim::engine::Engine;
        use xval::DynSystem;
        let cfg = xval::data::config::SystemConfig::load(&crate::data_dir().join("lab5_trailer.toml")).unwrap();
        let bound = SYSTEM.bind("run_b", &cfg.params["run_b"]).unwrap();
        let p: Params = cfg.params["run_b"].clone().try_into().unwrap();
        let d = p.data();
        let e = Engine::load(&SYSTEM as &dyn DynSystem, &*bound, &crate::mjcf_dir().join("lab5_trailer.xml"), 1e-3).unwrap();
        let body = e.model.body_id("trailer").unwrap();
        for x in [[0.4, -0.3, 0.5, 0.02], [-1.0, 0.7, -1.1, -0.05]] {
            let mut data = e.data(&[]).unwrap();
            e.forward_at(&mut data, 0.0, &x).unwrap();
            let (_, th, yd, r) = engine_state(&e.map, data.qpos(), data.qvel());
            let (s, c) = th.sin_cos();
            let o = data.xpos(body);
            let pt = [o[0] - d.l * c, o[1] - d.l * s, o[2]];
            let nv = e.model.nv();
            let (mut jp, mut jr) = (vec![0.0; 3 * nv], vec![0.0; 3 * nv]);
            data.jac_point(body, pt, &mut jp, &mut jr).unwrap();
            let qv = data.qvel().to_vec();
            let v: Vec<f64> = (0..3).map(|i| (0..nv).map(|k| jp[i * nv + k] * qv[k]).sum::<f64>()).collect();
            let (vx, vy) = (v[0] + d.u, v[1]);
            let (v_lat, u_ax) = axle_velocity(&d, th, yd, r);
            assert!((v_lat - (-s * vx + c * vy)).abs() < 1e-12 && (u_ax - (c * vx + s * vy)).abs() < 1e-12, "{v:?}: {v_lat} {u_ax}");
            let ft = 1234.5;
            let q = axle_qfrc(&d, th, ft);
            for k in 0..nv {
                let jtf = jp[k] * (-s * ft) + jp[nv + k] * (c * ft);
                let mine = if k == e.map.extra_dof[0] { q[0] } else { q[1] };
                assert!((jtf - mine).abs() < 1e-9 * ft, "dof {k}: J^T F = {jtf}, axle_qfrc {mine}");
            }
        }
    }

    /// The project's rates are the engine's (map and forces): the generalized forces written by
    /// the hook, the Lagrange accelerations and the map of V' agree with MuJoCo's qacc at a state
    /// far from straight towing.
    #[test]
    fn project_is_the_engine_model() {
        use xval::sim::engine::Engine;
        use xval::DynSystem;
        let cfg = xval::data::config::SystemConfig::load(&crate::data_dir().join("lab5_trailer.toml")).unwrap();
        let bound = SYSTEM.bind("handout_g110", &cfg.params["handout_g110"]).unwrap();
        let e = Engine::load(&SYSTEM as &dyn DynSystem, &*bound, &crate::mjcf_dir().join("lab5_trailer.xml"), 1e-3).unwrap();
        let x = [0.4, -0.3, 0.5, 0.02];
        let mut data = e.data(&[]).unwrap();
        e.forward_at(&mut data, 0.0, &x).unwrap();
        let mut dx_e = [0.0; 4];
        e.read_acc(&data, &mut dx_e);
        let p: Params = cfg.params["handout_g110"].clone().try_into().unwrap();
        let dx_p = eval("project", &p, &x);
        for i in 0..4 {
            assert!((dx_e[i] - dx_p[i]).abs() < 1e-12 * (1.0 + dx_p[i].abs()), "{i}: {dx_e:?} vs {dx_p:?}");
        }
        let mut back = [0.0; 4];
        e.read(&data, &mut back);
        for i in 0..4 {
            assert!((back[i] - x[i]).abs() < 1e-14, "map round trip {back:?}");
        }
    }
}

/// Numbers for the TOML headers (`cargo test --release -p xval-systems lab5_derivation --
/// --ignored --nocapture`): eigenvalues of the printed linear models per run, the thresholds.
#[cfg(test)]
mod derivation {
    use super::*;
    use crate::lab5_common::tests::{code, handout};

    fn jac(f: &dyn Fn(&[f64], &mut [f64]), n: usize) -> Vec<f64> {
        let eps = 1e-7;
        let mut j = vec![0.0; n * n];
        for k in 0..n {
            let (mut xp, mut xm) = (vec![0.0; n], vec![0.0; n]);
            xp[k] = eps;
            xm[k] = -eps;
            let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
            f(&xp, &mut a);
            f(&xm, &mut b);
            for i in 0..n {
                j[i * n + k] = (a[i] - b[i]) / (2.0 * eps);
            }
        }
        j
    }

    #[test]
    #[ignore]
    fn lab5_derivation_eigenvalues() {
        for (name, mk) in [("handout", handout as fn(f64) -> Params), ("code", code as fn(f64) -> Params)] {
            for g in [0.5, 0.8, 0.9, 1.0, 1.1, 1.15, 1.2, 1.3, 1.5, 2.0, 3.0] {
                let p = mk(g);
                let slip = jac(&|x, dx| state_slip(&p, 0.0, x, &[], dx), 4);
                let ns = jac(
                    &|x, dx| {
                        let d = p.data();
                        dx[0] = (-x[0] * (d.m * d.b * d.u) + (d.b + d.a) * d.k * x[2]) / (d.ig + d.m * d.b * d.b);
                        dx[1] = x[0];
                        dx[2] = -(d.b * x[0] + d.u * x[1] + d.a * x[0]);
                    },
                    3,
                );
                let es = xval::math::eigenvalues(&slip, 4);
                let en = xval::math::eigenvalues(&ns, 3);
                let d = p.data();
                let meff = d.m * d.ig / (d.ig + d.m * d.b * d.b);
                eprintln!("{name} g={g}: slip {es:.5?}\n      noslip {en:.5?}  fast/N = {:.4}", d.ct / d.u / meff);
            }
        }
    }
}

/// Required check: forces written once per `mj_step` (into `qfrc_applied`, held over the four RK4
/// stages, as MuJoCo holds it) integrate a different system from forces evaluated at every RK4
/// stage (the passive hook). Both engines start from run_b's state with run_b's set (code
/// defaults, gain 1.15, th0 = 0.15 rad) and are compared at T = 2 s with the project's exact model
/// (the engine's model: `project_is_the_engine_model`) integrated by RK4 at h/16 of the finest
/// rung as the reference. The measured errors and their orders over h = 4e-3 .. 5e-4 s are
/// printed (`--nocapture`) and checked: per stage at RK4's order (about 4), once per step at first
/// order, the latter larger by orders of magnitude.
#[cfg(test)]
mod once_per_step {
    use super::*;

    #[test]
    fn tire_forces_once_per_step_integrate_a_different_system() {
        use xval::sim::engine::Engine;
        use xval::DynSystem;
        let cfg = xval::data::config::SystemConfig::load(&crate::data_dir().join("lab5_trailer.toml")).unwrap();
        let table = cfg.params["run_b"].clone();
        let p: Params = table.clone().try_into().unwrap();
        let bound = SYSTEM.bind("run_b", &table).unwrap();
        let mjcf = crate::mjcf_dir().join("lab5_trailer.xml");
        let x0 = [-0.2, 0.1, 0.15, -0.015];
        let t_end: f64 = 2.0;
        let hs = [4.0e-3, 2.0e-3, 1.0e-3, 5.0e-4];
        let href = hs[hs.len() - 1] / 16.0;
        let mut x = x0;
        for _ in 0..(t_end / href).round() as usize {
            let rhs = |_: f64, x: &[f64], d: &mut [f64]| -> Result<(), ()> {
                project(&p, 0.0, x, &[], d);
                Ok(())
            };
            xval::sim::integrate::rk4_step(rhs, 0.0, href, &mut x, &mut [0.0; 4]).unwrap();
        }
        let reference = x;
        let err = |y: &[f64]| (0..4).map(|i| (y[i] - reference[i]).abs()).fold(0.0, f64::max);
        let d = p.data();
        let (mut per_stage, mut per_step) = (vec![], vec![]);
        for h in hs {
            let e = Engine::load(&SYSTEM as &dyn DynSystem, &*bound, &mjcf, h).unwrap();
            let steps = (t_end / h).round() as usize;
            let mut y = [0.0; 4];
            let mut data = e.data(&[]).unwrap();
            e.forward_at(&mut data, 0.0, &x0).unwrap();
            for _ in 0..steps {
                data.step().unwrap();
            }
            e.read(&data, &mut y);
            per_stage.push(err(&y));
            let mut data = mujoco::Data::new(&e.model).unwrap();
            e.forward_at(&mut data, 0.0, &x0).unwrap();
            for _ in 0..steps {
                let (_, th, yd, r) = engine_state(&e.map, data.qpos(), data.qvel());
                let q = tire_qfrc(&d, th, yd, r);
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
        assert!(order(&per_stage)[0] > 3.5, "per stage converges at RK4's order: {per_stage:?}");
        assert!(per_step[3] > 1e3 * per_stage[3], "at h = 5e-4 s: {per_step:?} vs {per_stage:?}");
    }
}
