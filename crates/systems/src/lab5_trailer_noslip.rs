//! `lab5_trailer_noslip`: the car trailer of [`crate::lab5_trailer`] with a rear tire that does
//! not slip sideways (notes 15213–15274, "Part A. Extra"; the Mathematica `noslip == True` branch,
//! 15462–15474; spec `lab5_trailer.md`). A system of its own because its state has no V: "The
//! no-slip condition implies V = br" (15216), and the state is x = (r, th, delta_s) (15264–15272,
//! Mathematica unknowns 15472). Parameters, MJCF layout and the engine map are lab5_trailer's.
//!
//! Engine (spec "No-slip stage"): the knife edge v_lat = 0 is non-holonomic, which no MJCF
//! equality expresses, so it is a penalty in the slip model: the tire is replaced by a lateral
//! damper at the axle, `Ft = -(N Ct / U) v_lat` (through [`System::passive`] at every RK4 stage,
//! the same generalized forces (Ft cos th, -L Ft) as the slip tire), with
//! `v_lat = -U sin th + y' cos th - L r`. As N grows the motion tends to the constrained one at
//! order 1/N (the penalty ladder `[runs.X.penalty]` in N). The penalty's fast mode has the rate
//! c / m_eff, c = N Ct / U, m_eff = m Ig / (Ig + m b^2). Map: r = qvel[yaw], th = qpos[yaw],
//! delta_s = -qpos[hitch_y]; back, on the constraint: qvel[hitch_y] = (U sin th + L r)/cos th
//! (V0 = b r0). The violation signal is v_lat [m/s].
//!
//! Stages, in derivation order (V = b r and V' = b r' substituted where the notes write V, V'):
//! - `coupled.15228` (15219–15246): Ft = m (V' + r U) - k delta_s from (2A), put into (3A):
//!   r' = -(m (V' + r U) - k delta_s) b / Ig + k delta_s a / Ig.
//! - `coupled.15248` (15248–15253): the same multiplied out as printed,
//!   `r' Ig = - m b (V' + r U) - b k delta_s + k delta_s a`: the sign of b k delta_s is the
//!   opposite of 15228's (-(-k delta_s) b = + b k delta_s).
//! - `coupled.15257` (15255–15262): `r' (Ig + m b^2) + r (m b U) - (b + a) k delta_s = 0`, which
//!   follows from 15228 (not from 15248 as printed).
//! - `state_noslip` (15264–15272): (1B)–(3B).
//! - `code.process` (15462–15474, `noslip == True`) with `process`'s data.
//! - `project`: the suite's derivation, the constrained motion without small angles: Lagrange's
//!   equations of lab5_trailer's `project` (q = (y, th)) with the tire force as the multiplier of
//!   the constraint v_lat = -U s + y' c - L r = 0, whose gradient in q' is J = (c, -L) (the same
//!   vector the tire force's generalized force has). Projecting on J's null space n = (L, c)
//!   eliminates the multiplier: n^T (M q'' + velocity terms - Q_spring) = 0, and the derivative
//!   of the constraint gives y'' = (L r' + U c r + y' s r)/c. At th = 0 this is (1B) exactly.
//!   delta_s' = -y' = -(U s + L r)/c.

use crate::lab5_common::{axle_qfrc, axle_velocity, configure, engine_state, Data, Params, JOINTS};
use xval::EngineMap;
use xval::{form, Approx, ApproxKind, CodeValue, HarnessError, Layout, Lit, Num, Stage, System, Var};

pub struct TrailerNoSlip;
pub static SYSTEM: TrailerNoSlip = TrailerNoSlip;

static STATE: [Var; 3] = [Var { name: "r", unit: "rad/s" }, Var { name: "th", unit: "rad" }, Var { name: "delta_s", unit: "m" }];

/// The penalty damper's coefficient N Ct / U [N s/m].
pub fn damper(p: &Params, d: &Data) -> f64 {
    p.n.unwrap_or(f64::NAN) * d.ct / d.u
}

/// The penalty's generalized forces at an engine state (module doc).
pub fn penalty_qfrc(p: &Params, d: &Data, th: f64, yd: f64, r: f64) -> [f64; 2] {
    let (v_lat, _) = axle_velocity(d, th, yd, r);
    axle_qfrc(d, th, -damper(p, d) * v_lat)
}

/// The no-slip equations (15215-15272) keep the slip model's small-angle assumptions
/// (14970-14978) with V = b r: linear in (r, th, delta_s). The trailer is odd about straight
/// towing, so the neglected terms are cubic: relative error O(eps^2).
const LINEAR: Approx = Approx {
    kind: ApproxKind::Linear,
    seed_lines: "14970-14978 (assumptions), 15215-15216 (V = b r)",
    order: 2.0,
    why: "odd about straight towing (mirror symmetry): every neglected term is cubic",
};

impl System for TrailerNoSlip {
    type Params = Params;
    const ID: &'static str = "lab5_trailer_noslip";
    const TITLE: &'static str = "Car trailer with a lateral hitch spring, no-slip rear tire (penalty in the engine)";
    const LAYOUT: Layout = Layout::first_order(&STATE).extra_joints(&JOINTS);
    // Every slip angle divides by U; m, L, ab, the gain, Ct and f scale every printed term.
    const POSITIVE: &'static [&'static str] = &["U", "m", "L", "ab", "gain", "Ct", "f"];
    fn check_params(&self, p: &Params) -> Result<(), String> {
        p.check()?;
        match p.n {
            Some(n) if n.is_finite() && n > 0.0 => Ok(()),
            _ => Err(format!("N (the no-slip penalty factor, damper N Ct / U) must be given and positive, got {:?}", p.n)),
        }
    }
    fn configure_model(&self, p: &Params, m: &mut mujoco::Model) -> Result<(), HarnessError> {
        configure(&p.physical(), m)
    }
    fn to_engine(&self, p: &Params, map: &EngineMap, x: &[f64], qpos: &mut [f64], qvel: &mut [f64]) {
        let d = p.physical();
        let (r, th, ds) = (x[0], x[1], x[2]);
        qpos[map.extra_qpos[0]] = -ds;
        qpos[map.extra_qpos[1]] = th;
        qvel[map.extra_dof[0]] = (d.u * th.sin() + d.l * r) / th.cos();
        qvel[map.extra_dof[1]] = r;
    }
    fn from_engine(&self, _p: &Params, map: &EngineMap, qpos: &[f64], qvel: &[f64], x: &mut [f64]) {
        let (y, th, _, r) = engine_state(map, qpos, qvel);
        x[0] = r;
        x[1] = th;
        x[2] = -y;
    }
    fn acc_from_engine(&self, _p: &Params, map: &EngineMap, qpos: &[f64], qvel: &[f64], qacc: &[f64], dx: &mut [f64]) {
        let (_, _, yd, r) = engine_state(map, qpos, qvel);
        dx[0] = qacc[map.extra_dof[1]];
        dx[1] = r;
        dx[2] = -yd;
    }
    /// The axle's lateral velocity over the ground, v_lat [m/s].
    fn violation(&self, p: &Params, map: &EngineMap, qpos: &[f64], qvel: &[f64]) -> Option<f64> {
        let (_, th, yd, r) = engine_state(map, qpos, qvel);
        Some(axle_velocity(&p.physical(), th, yd, r).0)
    }
    fn has_passive(&self) -> bool {
        true
    }
    fn passive(&self, p: &Params, map: &EngineMap, hook: &mujoco::Hook<'_>, qfrc: &mut [f64]) {
        let (_, th, yd, r) = engine_state(map, hook.qpos(), hook.qvel());
        let f = penalty_qfrc(p, &p.physical(), th, yd, r);
        qfrc[map.extra_dof[0]] = f[0];
        qfrc[map.extra_dof[1]] = f[1];
    }
    fn code_values(&self, p: &Params) -> Vec<CodeValue> {
        p.code_values()
    }
    fn stages(&self) -> Vec<Stage<Params>> {
        vec![
            Stage::printed(
                "coupled.15228",
                "15215-15246, 15255 (V' = b r'), 15272 (3B)",
                "r' = -(m (V' + r U) - k delta_s) b/Ig + k delta_s a/Ig with V = b r",
                form!(FirstOrderCoupled, coupled_15228),
            )
            .approximates(LINEAR),
            Stage::printed(
                "coupled.15248",
                "15248-15255, 15272 (3B)",
                "r' Ig = -m b (V' + r U) - b k delta_s + k delta_s a (as printed: - b k delta_s)",
                form!(FirstOrderCoupled, coupled_15248),
            )
            .approximates(LINEAR),
            Stage::printed(
                "coupled.15257",
                "15255-15262, 15272 (3B)",
                "r' (Ig + m b^2) + r (m b U) - (b + a) k delta_s = 0",
                form!(FirstOrderCoupled, coupled_15257),
            )
            .approximates(LINEAR),
            Stage::printed(
                "state_noslip",
                "15264-15272 (1B)-(3B), 15216 (V = b r)",
                "the 3 no-slip equations; judged where the linearisation holds",
                form!(FirstOrder, state_noslip),
            )
            .approximates(LINEAR),
            Stage::code(
                "code.process",
                "15437-15450 (process), 15462-15474 (noslip == True branch)",
                "Mathematica no-slip branch with process's b = 1./(1 + abRatio)",
                form!(FirstOrder, code_process),
            )
            .approximates(LINEAR),
            Stage::project(
                "project",
                "derived (module doc comment); no side slip 14888, 15216",
                "constrained Lagrange (multiplier eliminated), exact kinematics, in (r, th, delta_s)",
                form!(FirstOrder, project),
            ),
        ]
    }
}

/// (3B) `delta_s' = -(V + U th + a r)` (15272) with V = b r (15216).
fn delta_rate_3b<N: Num>(d: &Data<N>, r: N, th: N) -> N
where
    f64: Lit<N>,
{
    let v = d.b * r;
    -(v + d.u * th + d.a * r)
}

/// ```text
/// m (V' + r U) - k delta_s = Ft                                    (15219-15224)
/// r' = - ( m (V' + r U) - k delta_s ) b / Ig + k delta_s a / Ig    (15228-15246)
/// "But V' = b r'" (15255); V = b r (15216); th' = r (2B); (3B) (15272)
/// ```
fn coupled_15228<N: Num>(p: &Params<N>, _t: N, x: &[N], dx: &[N], _u: &[N], res: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.data();
    let (m, a, b, ig, k, u) = (d.m, d.a, d.b, d.ig, d.k, d.u);
    let (r, th, ds) = (x[0], x[1], x[2]);
    let v_dot = b * dx[0];
    res[0] = dx[0] - (-(m * (v_dot + r * u) - k * ds) * b / ig + k * ds * a / ig);
    res[1] = dx[1] - r;
    res[2] = dx[2] - delta_rate_3b(&d, r, th);
}

/// ```text
/// r' Ig = - m b (V' + r U) - b k delta_s + k delta_s a             (15248-15253)
/// "But V' = b r'" (15255); th' = r (2B); (3B) (15272)
/// ```
fn coupled_15248<N: Num>(p: &Params<N>, _t: N, x: &[N], dx: &[N], _u: &[N], res: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.data();
    let (m, a, b, ig, k, u) = (d.m, d.a, d.b, d.ig, d.k, d.u);
    let (r, th, ds) = (x[0], x[1], x[2]);
    let v_dot = b * dx[0];
    res[0] = dx[0] * ig - (-m * b * (v_dot + r * u) - b * k * ds + k * ds * a);
    res[1] = dx[1] - r;
    res[2] = dx[2] - delta_rate_3b(&d, r, th);
}

/// ```text
/// r' (Ig + m b^2) + r (m b U) - (b + a) k delta_s = 0              (15257-15262)
/// th' = r (2B); (3B) (15272)
/// ```
fn coupled_15257<N: Num>(p: &Params<N>, _t: N, x: &[N], dx: &[N], _u: &[N], res: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.data();
    let (m, a, b, ig, k, u) = (d.m, d.a, d.b, d.ig, d.k, d.u);
    let (r, th, ds) = (x[0], x[1], x[2]);
    res[0] = dx[0] * (ig + m * b * b) + r * (m * b * u) - (b + a) * k * ds;
    res[1] = dx[1] - r;
    res[2] = dx[2] - delta_rate_3b(&d, r, th);
}

/// ```text
/// (1B) r' = ( -r (m b U) + (b + a) k delta_s ) / (Ig + m b^2)      (15265-15269)
/// (2B) th' = r                                                     (15271)
/// (3B) delta_s' = -(V + U th + a r)                                (15272), V = b r (15216)
/// ```
fn state_noslip<N: Num>(p: &Params<N>, _t: N, x: &[N], _u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.data();
    let (m, a, b, ig, k, u) = (d.m, d.a, d.b, d.ig, d.k, d.u);
    let (r, th, ds) = (x[0], x[1], x[2]);
    dx[0] = (-r * (m * b * u) + (b + a) * k * ds) / (ig + m * b * b);
    dx[1] = r;
    dx[2] = delta_rate_3b(&d, r, th);
}

/// ```mathematica
/// eq1 = r'[t] == (-r[t] (m b u0) + (b + a) k \[Delta][t])/(Ig + m b^2);
/// eq2 = \[Theta]'[t] == r[t];
/// eq3 = \[Delta]'[t] == -(b r[t] + u0 \[Theta][t] + a r[t]);
/// sol = First@DSolve[{eq1, eq2, eq3, r[0] == r0, \[Theta][0] == \[Theta]0, \[Delta][0] == \[Delta]0},
///   {r[t], \[Theta][t], \[Delta][t]}, t]                           (15462-15474)
/// ```
/// with `process`'s b, a, k, u0, Ig (15437-15450); DSolve's exact solution is stood in for by
/// the harness's reference integrator.
fn code_process<N: Num>(p: &Params<N>, _t: N, x: &[N], _u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let Data { u: u0, m, a, b, ig, k, .. } = p.process();
    let (r, theta, delta) = (x[0], x[1], x[2]);
    dx[0] = (-r * (m * b * u0) + (b + a) * k * delta) / (ig + m * b.powi(2));
    dx[1] = r;
    dx[2] = -(b * r + u0 * theta + a * r);
}

/// r' of the constrained exact model at (r, th, y) (module doc).
pub fn constrained_r_dot<N: Num>(d: &Data<N>, r: N, th: N, y: N) -> N
where
    f64: Lit<N>,
{
    let (s, c) = (th.sin(), th.cos());
    let (m, a, l) = (d.m, d.a, d.l);
    let yd = (d.u * s + l * r) / c;
    let (m11, m12, m22) = (m, -m * a * c, m * a * a + d.ig);
    // n^T (M q'' - R) = 0 with n = (L, c), R = (-k y - m a s r^2, 0) (the tire term drops).
    let (p1, p2) = (l * m11 + c * m12, l * m12 + c * m22);
    let g = d.u * c * r + yd * s * r;
    let rhs = l * (-d.k * y - m * a * s * r * r);
    (rhs - p1 * g / c) / (p1 * l / c + p2)
}

/// The suite's derivation (module doc comment).
fn project<N: Num>(p: &Params<N>, _t: N, x: &[N], _u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let d = p.data();
    let (r, th, ds) = (x[0], x[1], x[2]);
    dx[0] = constrained_r_dot(&d, r, th, -ds);
    dx[1] = r;
    dx[2] = -(d.u * th.sin() + d.l * r) / th.cos();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lab5_common::tests::{code, handout};

    fn eval(name: &str, p: &Params, x: &[f64; 3]) -> [f64; 3] {
        let st = SYSTEM.stages().into_iter().find(|s| s.name == name).unwrap();
        let f = st.form.bind(p, 3, &[]);
        let mut dx = [0.0; 3];
        f.eval(0.0, x, &[], &mut dx).unwrap();
        dx
    }

    /// 15228, 15257, (1B) and the code agree with each other on the code set; 15248 differs in r'
    /// by exactly 2 b k delta_s / (Ig + m b^2); the project equals (1B) at th = 0.
    #[test]
    fn printed_forms_and_the_sign_of_b_k_delta_s() {
        let p = Params { n: Some(1000.0), ..code(1.1) };
        let d = p.data();
        let x = [0.2, 0.1, 0.01];
        let st = eval("state_noslip", &p, &x);
        for n in ["coupled.15228", "coupled.15257", "code.process"] {
            let o = eval(n, &p, &x);
            for i in 0..3 {
                assert!((o[i] - st[i]).abs() < 1e-12 * (1.0 + st[i].abs()), "{n}[{i}]: {o:?} vs {st:?}");
            }
        }
        let w = eval("coupled.15248", &p, &x);
        let expect = -2.0 * d.b * d.k * x[2] / (d.ig + d.m * d.b * d.b);
        assert!((w[0] - st[0] - expect).abs() < 1e-9 * expect.abs(), "{w:?} {st:?} {expect}");
        let x0 = [0.2, 0.0, 0.01];
        let (pr, st0) = (eval("project", &p, &x0), eval("state_noslip", &p, &x0));
        for i in 0..3 {
            assert!((pr[i] - st0[i]).abs() < 1e-12 * (1.0 + st0[i].abs()), "{pr:?} vs {st0:?}");
        }
    }

    /// The constrained model's multiplier: with the engine's Lagrange accelerations
    /// (lab5_common::lagrange_acc) under the tire force that keeps v_lat' = 0, the yaw
    /// acceleration is `constrained_r_dot` (the null-space elimination is the multiplier's).
    #[test]
    fn null_space_elimination_is_the_multiplier() {
        let d = handout(1.2).data();
        let (r, th, y): (f64, f64, f64) = (0.3, 0.4, -0.02);
        let (s, c) = th.sin_cos();
        let yd = (d.u * s + d.l * r) / c;
        let vlat_dot = |ft: f64| {
            let (ydd, rd) = crate::lab5_common::lagrange_acc(&d, y, th, r, ft);
            -d.u * c * r + ydd * c - yd * s * r - d.l * rd
        };
        // v_lat' is affine in Ft: solve it for zero.
        let (f0, f1) = (vlat_dot(0.0), vlat_dot(1.0));
        let ft = -f0 / (f1 - f0);
        let (_, rd) = crate::lab5_common::lagrange_acc(&d, y, th, r, ft);
        let rd2 = constrained_r_dot(&d, r, th, y);
        assert!((rd - rd2).abs() < 1e-10 * (1.0 + rd.abs()), "{rd} vs {rd2}");
    }
}
