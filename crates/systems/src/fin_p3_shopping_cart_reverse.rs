//! `fin_p3_shopping_cart_reverse`: a shopping cart pushed backward at constant speed U0, its yaw
//! rate r governed by a rigidly mounted rear axle that cannot slip sideways (notes §2.3.3
//! "Problem 3", lines 1847–2279; spec `fin_p3_shopping_cart_reverse.md`).
//!
//! Axes (1849–1852): body x backward (the direction of travel), z up, y = z × x; the rear axle is
//! at body (+b, 0, 0), so it leads while the cart moves backward. r = ωz, counter-clockwise seen
//! from above. State: the notes' equation of motion (5) is first order in r (2244), so the
//! suite's state is x = (r). V follows from the no-slip condition (4), V = -b r, and U = U0 is held.
//!
//! Engine (spec "MuJoCo model notes"): one body `cart` on slides `X`, `Y` and hinge `psi` (all
//! extra joints of a first-order state). `to_engine` writes qpos = (0, 0, psi0) and the velocities
//! on the no-slip constraint at speed U0: X' = U0 cos psi0 - V0 sin psi0, Y' = U0 sin psi0 +
//! V0 cos psi0, psi' = r with V0 = -b r; `from_engine` reads r = qvel[psi] and `acc_from_engine`
//! r' = qacc[psi]. psi0 is a parameter of the run's set (the notes' state holds no heading, and
//! the yaw dynamics do not depend on it).
//!
//! Forces the MJCF cannot express, applied through [`System::passive`] (mjcb_passive, at every
//! RK4 stage), from the stage state's body-frame velocities U = cos psi X' + sin psi Y',
//! V = -sin psi X' + cos psi Y' (those of the c.g., the body origin):
//! - **No side slip, a penalty:** F_lat = -c v_lat along body +y at the rear axle, with v_lat =
//!   V + b r, the velocity of site `rear` along body y (the same quantity MuJoCo's site velocity
//!   gives; its Jacobian is (-sin psi, cos psi, b)). Generalized force: (-F_lat sin psi,
//!   F_lat cos psi, b F_lat). The penalty model tends to the no-slip axle as c → ∞; its distance
//!   is O(1/c) (the penalty ladder; TOML header).
//! - **Speed hold U = U0:** a longitudinal force at the c.g. along body x,
//!   F_x = -m r V - kv (U - U0). The body-frame x equation m (U' - r V) = F_x then reads
//!   U' = -(kv/m)(U - U0): the first term is exactly the force that holding U takes (the spec's
//!   "supplies whatever longitudinal force that takes"), the second pulls back the integrator's
//!   drift. Unlike a bare velocity servo (F_x = -kv (U - U0)), whose speed would lag by
//!   m b r^2 / kv, it leaves no penalty bias in U, so the lateral damper is the only penalty and
//!   the ladder in c measures it alone. F_x acts at the c.g. along x: it has no moment and no
//!   lateral component, so it enters the yaw dynamics only through U.
//!   The notes assert "there is no force in the x direction" (1996); the hold's force at a state
//!   of the notes is m b r^2 (from m (U' - r V) with U' = 0, V = -b r), not zero, but the notes
//!   use only the y and yaw equations, so the claim does not enter (5).
//!
//! Stages, in derivation order (every printed form of the coupled set and of (5)):
//! - `coupled.1_2_4`: (1), (2) and (4) solved as a linear system in V', r', Yr (V' = -b r').
//! - `coupled.3_4`: (3) with V' = -b r' from (4).
//! - `eom.2232`, `eom.2234`, `eom.5`: the three printed forms of (5).
//! - `characteristic.closed_form`: r = r̄ e^{st} (2244) with the printed s (2264–2269).
//!
//! Every printed equation is the constrained dynamics exactly (no linearisation: with U = U0 and
//! V = -b r the body-frame equations are linear in r), so no `project` stage is needed unless
//! the suite finds a printed stage that departs; it finds none (README results). The engine side
//! is judged against the constrained model through the penalty ladder (order in 1/c) and L5
//! (`mjd_transitionFD` eigenvalues and the growth rate of r(t) against the printed s).

use serde::Deserialize;
use xval::EngineJoint;
use xval::{edit, form, EngineMap, PrintedEigenvalue};
use xval::{Form, HarnessError, JointKind, Layout, Lit, Num, Stage, StageKind, System, Var};

pub struct ShoppingCartReverse;
pub static SYSTEM: ShoppingCartReverse = ShoppingCartReverse;

/// One parameter set (spec table "Parameters"; all values chosen for this suite).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params<N = f64> {
    /// Cart mass [kg].
    pub m: N,
    /// Roll and pitch moments of inertia (Ixx, Iyy); not in the planar motion [kg m^2].
    #[serde(rename = "I1")]
    pub i1: N,
    #[serde(rename = "I2")]
    pub i2: N,
    /// Yaw moment of inertia about the c.g. (Izz) [kg m^2].
    #[serde(rename = "I3")]
    pub i3: N,
    /// Distance from the c.g. to the rear axle [m].
    pub b: N,
    /// Longitudinal speed, positive backward [m/s].
    #[serde(rename = "U0")]
    pub u0: N,
    /// Initial heading of body +x from world +X (engine only) [rad].
    pub psi0: N,
    /// Lateral damping coefficient of the no-slip penalty at the rear axle [N s/m].
    pub c: N,
    /// Feedback gain of the speed hold [N s/m].
    pub kv: N,
}

impl<N: Num> Params<N>
where
    f64: Lit<N>,
{
    /// The printed eigenvalue (2264–2269): `s = b*m*U0 / ( I3 + m*b^2 )`.
    pub fn s_printed(&self) -> N {
        let (b, m, u0, i3) = (self.b, self.m, self.u0, self.i3);
        b * m * u0 / (i3 + m * b.powi(2))
    }
}

static STATE: [Var; 1] = [Var { name: "r", unit: "rad/s" }];

static JOINTS: [EngineJoint; 3] = [
    EngineJoint { joint: "X", kind: JointKind::Slide },
    EngineJoint { joint: "Y", kind: JointKind::Slide },
    EngineJoint { joint: "psi", kind: JointKind::Hinge },
];

/// Body-frame velocities (U, V, r) and the heading psi of an engine state.
fn body_velocity(map: &EngineMap, qpos: &[f64], qvel: &[f64]) -> (f64, f64, f64, f64) {
    let psi = qpos[map.extra_qpos[2]];
    let (xd, yd, r) = (qvel[map.extra_dof[0]], qvel[map.extra_dof[1]], qvel[map.extra_dof[2]]);
    let (s, c) = psi.sin_cos();
    (c * xd + s * yd, -s * xd + c * yd, r, psi)
}

impl System for ShoppingCartReverse {
    type Params = Params;
    const ID: &'static str = "fin_p3_shopping_cart_reverse";
    const TITLE: &'static str = "Shopping cart pushed backward: yaw dynamics with a no-side-slip rear axle";
    const LAYOUT: Layout = Layout::first_order(&STATE).extra_joints(&JOINTS);
    const POSITIVE: &'static [&'static str] = &["m", "I1", "I2", "I3", "b", "c", "kv"];
    fn check_params(&self, p: &Params) -> Result<(), String> {
        if !(p.u0.is_finite() && p.u0 != 0.0 && p.psi0.is_finite()) {
            return Err(format!("U0 must be finite and nonzero and psi0 finite, got U0 = {}, psi0 = {}", p.u0, p.psi0));
        }
        let (a, b, c) = (p.i1, p.i2, p.i3);
        if a + b < c || b + c < a || c + a < b {
            return Err(format!("I1, I2, I3 = {a}, {b}, {c} violate the triangle inequality of principal moments"));
        }
        Ok(())
    }
    fn configure_model(&self, p: &Params, m: &mut mujoco::Model) -> Result<(), HarnessError> {
        edit::body_mass(m, "cart", p.m)?;
        edit::body_inertia(m, "cart", [p.i1, p.i2, p.i3])?;
        edit::site_pos(m, "rear", [p.b, 0.0, 0.0])?;
        Ok(())
    }
    /// qpos = (0, 0, psi0); velocities on the no-slip constraint V = -b r at speed U0.
    fn to_engine(&self, p: &Params, map: &EngineMap, x: &[f64], qpos: &mut [f64], qvel: &mut [f64]) {
        let r = x[0];
        let v0 = -p.b * r;
        let (s, c) = p.psi0.sin_cos();
        qpos[map.extra_qpos[0]] = 0.0;
        qpos[map.extra_qpos[1]] = 0.0;
        qpos[map.extra_qpos[2]] = p.psi0;
        qvel[map.extra_dof[0]] = p.u0 * c - v0 * s;
        qvel[map.extra_dof[1]] = p.u0 * s + v0 * c;
        qvel[map.extra_dof[2]] = r;
    }
    fn from_engine(&self, _p: &Params, map: &EngineMap, _qpos: &[f64], qvel: &[f64], x: &mut [f64]) {
        x[0] = qvel[map.extra_dof[2]];
    }
    fn acc_from_engine(&self, _p: &Params, map: &EngineMap, _qpos: &[f64], _qvel: &[f64], qacc: &[f64], dx: &mut [f64]) {
        dx[0] = qacc[map.extra_dof[2]];
    }
    /// The no-slip violation: the rear axle's lateral velocity v_lat = V + b r [m/s].
    fn violation(&self, p: &Params, map: &EngineMap, qpos: &[f64], qvel: &[f64]) -> Option<f64> {
        let (_, v, r, _) = body_velocity(map, qpos, qvel);
        Some(v + p.b * r)
    }
    fn has_passive(&self) -> bool {
        true
    }
    /// The no-slip penalty and the speed hold (module doc comment).
    fn passive(&self, p: &Params, map: &EngineMap, hook: &mujoco::Hook<'_>, qfrc: &mut [f64]) {
        let (u, v, r, psi) = body_velocity(map, hook.qpos(), hook.qvel());
        let (s, c) = psi.sin_cos();
        let f_lat = -p.c * (v + p.b * r);
        let f_x = -p.m * r * v - p.kv * (u - p.u0);
        qfrc[map.extra_dof[0]] = f_x * c - f_lat * s;
        qfrc[map.extra_dof[1]] = f_x * s + f_lat * c;
        qfrc[map.extra_dof[2]] = p.b * f_lat;
    }
    fn printed_eigenvalues(&self, p: &Params) -> Vec<PrintedEigenvalue> {
        vec![PrintedEigenvalue { name: "s", seed_lines: "2264-2269", value: [p.s_printed(), 0.0] }]
    }
    fn stages(&self) -> Vec<Stage<Params>> {
        vec![
            Stage::printed(
                "coupled.1_2_4",
                "2004-2011 (1), 2189-2191 (2), 2226-2229 (4)",
                "Yr = m(V' + r U0), b Yr = I3 r', V = -b r: solved as a linear system in V', r', Yr",
                form!(FirstOrder, coupled_1_2_4),
            )
            .as_kind(StageKind::Coupled),
            Stage::printed(
                "coupled.3_4",
                "2193-2200 (3), 2228-2229 (4)",
                "b m (V' + r U0) = I3 r' with V' = -b r' from (4)",
                form!(FirstOrderCoupled, coupled_3_4),
            ),
            Stage::printed("eom.2232", "2232", "b m (-b r' + r U0) = I3 r'", form!(FirstOrderCoupled, eom_2232)),
            Stage::printed("eom.2234", "2234", "-m b^2 r' + r b m U0 = I3 r'", form!(FirstOrderCoupled, eom_2234)),
            Stage::printed("eom.5", "2236-2242 (5)", "r' (I3 + m b^2) - (b m U0) r = 0", form!(FirstOrderCoupled, eom_5)),
            Stage::printed(
                "characteristic.closed_form",
                "2244 (r = r̄ e^(st)), 2264-2269 (s)",
                "r = r(0) e^(s t) with the printed s = b m U0/(I3 + m b^2)",
                Form::closed(Characteristic),
            ),
        ]
    }
}

/// ```text
/// Yr = m*( V' + r*U0 )                 (1)  2004-2011
/// b*Yr = I3*r'                         (2)  2189-2191
/// V + b*r = 0,  V = -b*r               (4)  2226-2229   (differentiated: V' + b*r' = 0)
/// ```
/// The three rows in the unknowns (V', r', Yr), solved by Cramer's rule.
fn coupled_1_2_4<N: Num>(p: &Params<N>, _t: N, x: &[N], _u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let (m, i3, b, u0) = (p.m, p.i3, p.b, p.u0);
    let r = x[0];
    // rows: [coef V', coef r', coef Yr] = rhs
    let a = [[-m, N::from(0.0), N::from(1.0)], [N::from(0.0), -i3, b], [N::from(1.0), b, N::from(0.0)]];
    let rhs = [m * r * u0, N::from(0.0), N::from(0.0)];
    let det3 = |k: &[[N; 3]; 3]| {
        k[0][0] * (k[1][1] * k[2][2] - k[1][2] * k[2][1]) - k[0][1] * (k[1][0] * k[2][2] - k[1][2] * k[2][0])
            + k[0][2] * (k[1][0] * k[2][1] - k[1][1] * k[2][0])
    };
    let mut ar = a;
    for (row, v) in ar.iter_mut().zip(rhs) {
        row[1] = v;
    }
    dx[0] = det3(&ar) / det3(&a);
}

/// ```text
/// b*m*( V' + r*U0 ) = I3*r'            (3)  2193-2200
/// V = -b*r                             (4)  2228-2229   (V' = -b*r')
/// ```
fn coupled_3_4<N: Num>(p: &Params<N>, _t: N, x: &[N], dx: &[N], _u: &[N], res: &mut [N])
where
    f64: Lit<N>,
{
    let (m, i3, b, u0) = (p.m, p.i3, p.b, p.u0);
    let (r, rd) = (x[0], dx[0]);
    let vd = -b * rd;
    res[0] = b * m * (vd + r * u0) - i3 * rd;
}

/// `b*m*( -b*r' + r*U0 ) = I3*r'` (2232).
fn eom_2232<N: Num>(p: &Params<N>, _t: N, x: &[N], dx: &[N], _u: &[N], res: &mut [N])
where
    f64: Lit<N>,
{
    let (m, i3, b, u0) = (p.m, p.i3, p.b, p.u0);
    let (r, rd) = (x[0], dx[0]);
    res[0] = b * m * (-b * rd + r * u0) - i3 * rd;
}

/// `-m*b^2*r' + r*b*m*U0 = I3*r'` (2234).
fn eom_2234<N: Num>(p: &Params<N>, _t: N, x: &[N], dx: &[N], _u: &[N], res: &mut [N])
where
    f64: Lit<N>,
{
    let (m, i3, b, u0) = (p.m, p.i3, p.b, p.u0);
    let (r, rd) = (x[0], dx[0]);
    res[0] = -m * b.powi(2) * rd + r * b * m * u0 - i3 * rd;
}

/// `r'*( I3 + m*b^2 ) - (b*m*U0)*r = 0` (5), 2236-2242.
fn eom_5<N: Num>(p: &Params<N>, _t: N, x: &[N], dx: &[N], _u: &[N], res: &mut [N])
where
    f64: Lit<N>,
{
    let (m, i3, b, u0) = (p.m, p.i3, p.b, p.u0);
    let (r, rd) = (x[0], dx[0]);
    res[0] = rd * (i3 + m * b.powi(2)) - (b * m * u0) * r;
}

/// ```text
/// r = r̄*e^(s*t)                          2244   ("Assuming the solution is r = r̄est")
/// s = b*m*U0 / ( I3 + m*b^2 )            2264-2269
/// ```
/// r̄ is r(0).
struct Characteristic;

impl xval::ClosedForm for Characteristic {
    type Params<C> = Params<C>;
    fn solution<N: Num>(&self, p: &Params<N::Const>, t: N, x0: &[N], x: &mut [N])
    where
        f64: Lit<N::Const>,
    {
        let s = p.s_printed();
        x[0] = (t * s).exp() * x0[0];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn backward() -> Params {
        Params { m: 18.0, i1: 1.6, i2: 2.05, i3: 2.3, b: 0.35, u0: 0.6, psi0: 0.3, c: 1e5, kv: 1e4 }
    }

    /// Every printed form gives the same r' = s r, with s the printed eigenvalue.
    #[test]
    fn every_printed_form_is_r_dot_equals_s_r() {
        let p = backward();
        let s = p.s_printed();
        assert!((s - 3.78 / 4.505).abs() < 1e-12);
        for st in SYSTEM.stages() {
            if st.kind == StageKind::ClosedForm {
                continue;
            }
            let f = st.form.bind(&p, 1, &[]);
            let mut dx = [0.0];
            f.eval(0.0, &[0.25], &[], &mut dx).unwrap();
            assert!((dx[0] - s * 0.25).abs() < 1e-13, "{}: {dx:?}", st.name);
        }
        let f = Form::closed(Characteristic).bind(&p, 1, &[]);
        let (mut x, mut dx) = ([0.0], [0.0]);
        f.closed_form(1.5, &[0.25], &mut x, &mut dx).unwrap().unwrap();
        assert!((x[0] - 0.25 * (1.5 * s).exp()).abs() < 1e-14 && (dx[0] - s * x[0]).abs() < 1e-13);
    }

    #[test]
    fn parameters_are_checked() {
        let mut p = backward();
        p.u0 = 0.0;
        assert!(SYSTEM.check_params(&p).unwrap_err().contains("U0"));
        // c > 0 is declared (`POSITIVE`): the harness checks it when it binds a parameter set.
        let cfg = xval::data::config::SystemConfig::load(&crate::data_dir().join("fin_p3_shopping_cart_reverse.toml")).unwrap();
        let (set, table) = cfg.params.iter().next().unwrap();
        let bad = xval::data::config::override_params(table, [("c", -1.0)]).unwrap();
        let e = xval::DynSystem::bind(&SYSTEM, set, &bad).err().expect("refused");
        assert!(e.contains("c must be positive"), "{e}");
        let inf = xval::data::config::override_params(table, [("b", f64::INFINITY)]).unwrap();
        assert!(xval::DynSystem::bind(&SYSTEM, set, &inf).err().expect("refused").contains("b must be finite"));
    }
}

/// The measurement behind the TOML header's choice of h: from a state on the constraint, the
/// engine's r'/(s_c r) - 1 after 0..80 steps at h = 1e-4 and 2.5e-5, for r = 0.6 and 3 rad/s (the
/// offset of RK4's own slow manifold from the continuous one). Run with `--ignored --nocapture`.
#[cfg(test)]
mod diag {
    use super::*;
    use xval::DynSystem;
    #[test]
    #[ignore]
    fn rk4_slow_manifold_offset() {
        let cfg = xval::data::config::SystemConfig::load(&crate::data_dir().join("fin_p3_shopping_cart_reverse.toml")).unwrap();
        let mjcf = crate::mjcf_dir().join("fin_p3_shopping_cart_reverse.xml");
        for set in ["run_a", "run_b"] {
            let bound = SYSTEM.bind(set, &cfg.params[set]).unwrap();
            for h in [1e-4, 2.5e-5] {
                let e = xval::sim::engine::Engine::load(&SYSTEM, &*bound, &mjcf, h).unwrap();
                let mut d = e.data(&[]).unwrap();
                let p: Params = cfg.params[set].clone().try_into().unwrap();
                let kappa = 1.0 / p.m + p.b * p.b / p.i3;
                let sc = p.s_printed() * (1.0 - p.b * p.u0 / (p.c * kappa * kappa * p.i3));
                for r in [0.6, 3.0] {
                    e.forward_at(&mut d, 0.0, &[r]).unwrap();
                    for k in 0..=80 {
                        if k % 20 == 0 {
                            let mut x = [0.0];
                            e.read(&d, &mut x);
                            d.forward().unwrap();
                            let mut a = [0.0];
                            e.read_acc(&d, &mut a);
                            let (u, _, _, _) = body_velocity(&e.map, d.qpos(), d.qvel());
                            println!(
                                "{set} h={h:e} r0={r} steps={k} r={:.6} ratio-1={:.4e} U-U0={:.3e}",
                                x[0],
                                a[0] / (sc * x[0]) - 1.0,
                                u - p.u0
                            );
                        }
                        d.step().unwrap();
                    }
                }
            }
        }
    }
}
