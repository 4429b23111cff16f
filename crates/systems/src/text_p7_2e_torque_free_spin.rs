//! `text_p7_2e_torque_free_spin`: a rigid body spinning steadily about principal axis 1 at rate
//! Omega receives an angular impulse Imp about axis 2 at t = 0 and then moves torque-free (notes
//! §3.3 "Problem 7.2 part (e) in Textbook", lines 8697–8857; spec
//! `text_p7_2e_torque_free_spin.md`).
//!
//! State: the notes' model is first order in the body rates (q, r) about principal axes 2 and 3
//! (eqs. (1), (2)); the axis-1 rate is held at the constant Omega. The MJCF is one body on a
//! frictionless ball joint at its centre of mass, whose `qvel` is the body-frame angular velocity
//! (p, q, r). `to_engine` writes (Omega, q, r) and the initial orientation (body axes along the
//! world axes: the notes' state holds no orientation); `from_engine` reads (q, r) and
//! `acc_from_engine` (q', r') from `qacc`.
//!
//! Stages, in derivation order:
//! - `coupled`: eqs. (1), (2) as printed (first order in (q, r)).
//! - `explicit`: eqs. (3), (4), q'' + k q = 0 and r'' + k r = 0, with k as printed,
//!   k = ((I1 - I3)(I2 - I2)/(I2 I3)) Omega^2 (8718–8721), which is identically 0; integrated from
//!   the notes' own initial rates, (1) and (2) at t = 0 (8761–8767, 8794–8815).
//! - `closed_form`: (5)–(8) with B = C = 0 and the printed A and D (8723–8850), with the printed k.
//! - `project.explicit`, `project.closed_form`: the same with k derived anew (below).
//!
//! The project's derivation of k (the notes' own step, "take derivatives and substituting back",
//! 8713): differentiate (1), q'' = -((I1 - I3)/I2) Omega r', and substitute r' from (2),
//! r' = -((I2 - I1)/I3) Omega q, so q'' = ((I1 - I3)(I2 - I1)/(I2 I3)) Omega^2 q, that is
//! q'' + k q = 0 with
//! ```text
//! k = (I1 - I3)(I1 - I2) Omega^2 / (I2 I3)
//! ```
//! and the same for r. The printed (I2 - I2) should be (I1 - I2) with the sign of the product
//! turned, i.e. (I1 - I3)(I1 - I2): k > 0 exactly when axis 1 is the largest or the smallest
//! principal axis, the notes' "for stability k > 0" (8721). Everything else in (5)–(8) then
//! holds as printed: A = Imp/Iyy, B = 0, C = 0 and D = -((I2 - I1)/(I3 sqrt(k))) Omega Imp/Iyy.
//!
//! Linearisation: (1), (2) are Euler's equations I2 q' = (I3 - I1) p r, I3 r' = (I1 - I2) p q
//! with p held at Omega. MuJoCo integrates the full Euler equations, in which
//! I1 p' = (I2 - I3) q r. At a state of the notes (p = Omega), (1) and (2) are exact; only p's
//! change is neglected. The two exact invariants 2T and |H|^2 give
//! p^2 = Omega^2 + I2 (I3 - I2)(q^2 - q0^2) / (I1 (I3 - I1)) (r0 = 0), and since the full
//! equations are the linear ones with Omega replaced by p(t), the exact (q, r) is the linear
//! solution run on the warped time tau(t) = integral of p/Omega. The tolerances in the TOML follow
//! from this (its header).
//!
//! Invariants (L4): `H_world`, the world-frame angular momentum R I w of the engine run (the
//! notes' state has no orientation, so this one is the engine's only); `2I1T-|H|^2`,
//! 2 I1 T - |H|^2 = I2 (I1 - I2) q^2 + I3 (I1 - I3) r^2 from MuJoCo's kinetic energy and the
//! angular momentum of the mapped state, which is independent of p and conserved exactly both by
//! the full motion and by (1), (2): it is checked on the hand trajectory mapped into the engine.

use serde::Deserialize;
use xval::ClosedForm;
use xval::EngineJoint;
use xval::{edit, form, EngineMap};
use xval::{Approx, ApproxKind, At, Form, HarnessError, Invariant, JointKind, Layout, Lit, Num, Stage, System, Var};

pub struct TorqueFreeSpin;
pub static SYSTEM: TorqueFreeSpin = TorqueFreeSpin;

/// One parameter set (spec table "Parameters"). Imp is per run: it enters through
/// q(0) = Imp/I2 (8736–8740), so a run gives q(0) and the closed forms read Imp = Iyy q(0).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params<N = f64> {
    /// Principal moment about axis 1, the spin axis [kg m^2].
    #[serde(rename = "I1")]
    pub i1: N,
    /// Principal moment about axis 2, the impulse axis; the notes' Iyy [kg m^2].
    #[serde(rename = "I2")]
    pub i2: N,
    /// Principal moment about axis 3 [kg m^2].
    #[serde(rename = "I3")]
    pub i3: N,
    /// Steady spin rate about axis 1 [rad/s].
    #[serde(rename = "Omega")]
    pub omega: N,
    /// Body mass (MuJoCo only; enters no equation) [kg].
    pub mass: N,
}

impl<N: Num> Params<N>
where
    f64: Lit<N>,
{
    /// k as printed (8718–8721): `k = (I1−I3)(I2−I2)` / `I2I3` / `Ω2`.
    #[allow(clippy::eq_op)] // (I2 - I2) is what the notes print
    pub fn k_printed(&self) -> N {
        let (i1, i2, i3, om) = (self.i1, self.i2, self.i3, self.omega);
        ((i1 - i3) * (i2 - i2) / (i2 * i3)) * om.powi(2)
    }
    /// k derived anew from (1) and (2) (module doc comment).
    pub fn k_project(&self) -> N {
        let (i1, i2, i3, om) = (self.i1, self.i2, self.i3, self.omega);
        (i1 - i3) * (i1 - i2) * om.powi(2) / (i2 * i3)
    }
}

static STATE: [Var; 2] = [Var { name: "q", unit: "rad/s" }, Var { name: "r", unit: "rad/s" }];

static JOINTS: [EngineJoint; 1] = [EngineJoint { joint: "ball", kind: JointKind::Ball }];

static INVARIANTS: [Invariant; 2] =
    [Invariant { name: "H_world", dim: 3, on_hand: false }, Invariant { name: "2I1T-|H|^2", dim: 1, on_hand: true }];

/// Eqs. (1), (2) (8699-8711) hold the axis-1 rate at Omega: q and r are small. Euler's
/// I1 p' = (I2 - I3) q r moves p by O(q^2) (even in the amplitude), which multiplies the
/// odd terms of (1), (2): the neglected terms are cubic, relative error O(eps^2) (the bound of
/// the data file's header, sqrt(k) eps T / 2 with eps ~ (q0/Omega)^2).
const SMALL_RATES: Approx = Approx {
    kind: ApproxKind::SmallIn(&["q", "r"]),
    seed_lines: "8699-8711 (eqs. 1, 2 with the axis-1 rate held at Omega)",
    order: 2.0,
    why: "p - Omega = O(q^2) multiplies odd terms: the neglected terms are cubic",
};

impl System for TorqueFreeSpin {
    type Params = Params;
    const ID: &'static str = "text_p7_2e_torque_free_spin";
    const TITLE: &'static str = "Torque-free spinning rigid body after an angular impulse (textbook 7.2 e)";
    const LAYOUT: Layout = Layout::first_order(&STATE).extra_joints(&JOINTS).invariants(&INVARIANTS);
    const POSITIVE: &'static [&'static str] = &["I1", "I2", "I3", "mass"];
    fn check_params(&self, p: &Params) -> Result<(), String> {
        if !(p.omega.is_finite() && p.omega != 0.0) {
            return Err(format!("Omega must be finite and nonzero, got {}", p.omega));
        }
        // MuJoCo rejects principal moments that violate A + B >= C.
        let (a, b, c) = (p.i1, p.i2, p.i3);
        if a + b < c || b + c < a || c + a < b {
            return Err(format!("I1, I2, I3 = {a}, {b}, {c} violate the triangle inequality of principal moments"));
        }
        // The notes' solution needs k > 0 ("for stability k > 0", 8721): a spin about the
        // intermediate axis makes sqrt(k) of the derived k imaginary.
        let k = p.k_project();
        if !(k.is_finite() && k > 0.0) {
            return Err(format!(
                "the spin axis 1 is the intermediate principal axis (derived k = {k:.6} <= 0): the notes' solution (k > 0, 8721) does not apply"
            ));
        }
        Ok(())
    }
    fn configure_model(&self, p: &Params, m: &mut mujoco::Model) -> Result<(), HarnessError> {
        edit::body_mass(m, "body", p.mass)?;
        edit::body_inertia(m, "body", [p.i1, p.i2, p.i3])?;
        edit::gravity(m, 0.0);
        Ok(())
    }
    /// qvel = (Omega, q, r): the axis-1 rate is the notes' constant Omega; the orientation is the
    /// initial one (identity quaternion), since the notes' state holds none.
    fn to_engine(&self, p: &Params, map: &EngineMap, x: &[f64], qpos: &mut [f64], qvel: &mut [f64]) {
        let (a, d) = (map.extra_qpos[0], map.extra_dof[0]);
        qpos[a..a + 4].copy_from_slice(&[1.0, 0.0, 0.0, 0.0]);
        qvel[d] = p.omega;
        qvel[d + 1] = x[0];
        qvel[d + 2] = x[1];
    }
    fn from_engine(&self, _p: &Params, map: &EngineMap, _qpos: &[f64], qvel: &[f64], x: &mut [f64]) {
        let d = map.extra_dof[0];
        x[0] = qvel[d + 1];
        x[1] = qvel[d + 2];
    }
    /// (q', r') from the body-frame angular acceleration.
    fn acc_from_engine(&self, _p: &Params, map: &EngineMap, _qpos: &[f64], _qvel: &[f64], qacc: &[f64], dx: &mut [f64]) {
        let d = map.extra_dof[0];
        dx[0] = qacc[d + 1];
        dx[1] = qacc[d + 2];
    }
    /// H_world = R I w (R = the body's xmat, I its principal inertia, w = qvel), and
    /// 2 I1 T - |H|^2 with T MuJoCo's kinetic energy.
    fn invariant_values(&self, p: &Params, model: &mujoco::Model, data: &mujoco::Data, out: &mut [f64]) {
        let b = model.body_id("body").expect("configure_model found the body");
        let j = model.joint_id("ball").expect("the map found the joint");
        let d = model.jnt_dofadr(j);
        let inertia = model.body_inertia()[b];
        let w = &data.qvel()[d..d + 3];
        let hb = [inertia[0] * w[0], inertia[1] * w[1], inertia[2] * w[2]];
        let r = data.xmat(b);
        for i in 0..3 {
            out[i] = r[3 * i] * hb[0] + r[3 * i + 1] * hb[1] + r[3 * i + 2] * hb[2];
        }
        let h2 = out[0] * out[0] + out[1] * out[1] + out[2] * out[2];
        out[3] = 2.0 * p.i1 * data.energy()[1] - h2;
    }
    fn stages(&self) -> Vec<Stage<Params>> {
        vec![
            Stage::printed(
                "coupled",
                "8699-8711 (eqs. 1, 2)",
                "eqs. (1) and (2), first order in (q, r), axis-1 rate held at Omega",
                form!(FirstOrderCoupled, coupled),
            )
            .approximates(SMALL_RATES),
            Stage::printed(
                "explicit",
                "8713-8721 (eqs. 3, 4 and k), 8761-8815 (q'(0), r'(0))",
                "q'' + k q = 0, r'' + k r = 0 with the printed k = (I1-I3)(I2-I2)/(I2 I3) Omega^2",
                form!(SecondOrder, explicit_printed, initial_rates),
            )
            .approximates(SMALL_RATES),
            Stage::printed(
                "closed_form",
                "8721-8850 (eqs. 5-8, A, B, C, D), with the printed k (8718-8721)",
                "q = (Imp/Iyy) cos(sqrt(k) t), r = -((I2-I1)/(I3 sqrt(k))) Omega (Imp/Iyy) sin(sqrt(k) t), printed k",
                Form::closed(ClosedPrinted { k: K::Printed }),
            )
            .approximates(SMALL_RATES),
            Stage::project(
                "project.explicit",
                "8713 (the notes' step: differentiate (1), substitute (2)); 8761-8815",
                "eqs. (3), (4) with k derived anew: k = (I1-I3)(I1-I2) Omega^2/(I2 I3)",
                form!(SecondOrder, explicit_project, initial_rates),
            )
            .approximates(SMALL_RATES),
            Stage::project(
                "project.closed_form",
                "8721-8850 as printed, with k derived anew",
                "the printed closed form with k = (I1-I3)(I1-I2) Omega^2/(I2 I3)",
                Form::closed(ClosedPrinted { k: K::Project }),
            )
            .approximates(SMALL_RATES),
        ]
    }
}

/// ```text
/// q'(t) + ((I1 - I3) / I2) Omega r(t) = 0                 (1)  8701-8705
/// r'(t) + ((I2 - I1) / I3) Omega q(t) = 0                 (2)  8707-8711
/// ```
fn coupled<N: Num>(p: &Params<N>, _t: N, x: &[N], dx: &[N], _u: &[N], res: &mut [N])
where
    f64: Lit<N>,
{
    let (i1, i2, i3, om) = (p.i1, p.i2, p.i3, p.omega);
    let (q, r) = (x[0], x[1]);
    let (qd, rd) = (dx[0], dx[1]);
    res[0] = qd + ((i1 - i3) / i2) * om * r;
    res[1] = rd + ((i2 - i1) / i3) * om * q;
}

/// The notes' initial rates: "Eq (1), at t = 0, gives q'(0) + ((I1 - I3)/I2) Omega r(0) = 0"
/// (8761–8767) and "Eq (2), at t = 0, gives r'(0) + ((I2 - I1)/I3) Omega q(0) = 0"
/// (8794–8801), so q'(0) = -((I1 - I3)/I2) Omega r(0), r'(0) = -((I2 - I1)/I3) Omega q(0)
/// (8803–8815).
fn initial_rates(p: &Params, _t: f64, x: &[f64], _u: &[f64], dx: &mut [f64]) {
    let (i1, i2, i3, om) = (p.i1, p.i2, p.i3, p.omega);
    dx[0] = -((i1 - i3) / i2) * om * x[1];
    dx[1] = -((i2 - i1) / i3) * om * x[0];
}

/// ```text
/// q''(t) + k q(t) = 0                                      (3)  8715
/// r''(t) + k r(t) = 0                                      (4)  8716
/// Where k = ((I1 - I3)(I2 - I2) / (I2 I3)) Omega^2              8718-8721
/// ```
fn explicit_printed<N: Num>(p: &Params<N>, s: &At<N>, xdd: &mut [N])
where
    f64: Lit<N>,
{
    let k = p.k_printed();
    xdd[0] = -k * s.q[0];
    xdd[1] = -k * s.q[1];
}

/// (3), (4) with k derived anew (module doc comment).
fn explicit_project<N: Num>(p: &Params<N>, s: &At<N>, xdd: &mut [N])
where
    f64: Lit<N>,
{
    let k = p.k_project();
    xdd[0] = -k * s.q[0];
    xdd[1] = -k * s.q[1];
}

/// Which k a closed form uses.
#[derive(Clone, Copy)]
enum K {
    Printed,
    Project,
}

/// ```text
/// q(t) = A cos(sqrt(k) t) + B sin(sqrt(k) t)                (5)  8723-8728
/// r(t) = C cos(sqrt(k) t) + D sin(sqrt(k) t)                (6)  8730-8735
/// q(0) = Imp/Iyy, hence A = Imp/Iyy                              8736-8740
/// B = 0 (q'(0) = 0 from (1) with r(0) = 0)                        8769
/// q(t) = (Imp/Iyy) cos(sqrt(k) t)                                 8771-8777
/// C = 0 since r(0) = 0: r(t) = D sin(sqrt(k) t)                   8779-8783
/// D = -((I2 - I1) / (I3 sqrt(k))) Omega (Imp/Iyy)                 8819-8828
/// r(t) = (-((I2 - I1) / (I3 sqrt(k))) Omega (Imp/Iyy)) sin(sqrt(k) t)   8832-8850
/// ```
/// Imp is the run's impulse: Imp = Iyy q(0) by 8736 (the runs give q(0) = Imp/I2). The radicals
/// are read as sqrt(k) t (spec, "Extraction ambiguous for the radicals").
struct ClosedPrinted {
    k: K,
}

impl ClosedForm for ClosedPrinted {
    type Params<C> = Params<C>;
    fn solution<N: Num>(&self, p: &Params<N::Const>, t: N, x0: &[N], x: &mut [N])
    where
        f64: Lit<N::Const>,
    {
        let (i1, i2, i3, om) = (p.i1, p.i2, p.i3, p.omega);
        let k = match self.k {
            K::Printed => p.k_printed(),
            K::Project => p.k_project(),
        };
        let iyy = i2;
        let imp = x0[0] * iyy;
        let sk = k.sqrt();
        let d = (imp / iyy) * (-((i2 - i1) / (i3 * sk)) * om);
        x[0] = (t * sk).cos() * (imp / iyy);
        x[1] = (t * sk).sin() * d;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn major() -> Params {
        Params { i1: 0.32, i2: 0.21, i3: 0.26, omega: 6.0, mass: 2.5 }
    }

    #[test]
    fn printed_k_is_identically_zero_and_the_derived_one_positive_for_both_sets() {
        assert_eq!(major().k_printed(), 0.0);
        assert!((major().k_project() - 0.06 * 0.11 * 36.0 / (0.21 * 0.26)).abs() < 1e-12);
        let minor = Params { i1: 0.14, i2: 0.23, i3: 0.29, omega: 4.5, mass: 2.5 };
        assert!(minor.k_project() > 0.0 && SYSTEM.check_params(&minor).is_ok());
        let middle = Params { i1: 0.25, i2: 0.21, i3: 0.29, omega: 4.5, mass: 2.5 };
        assert!(SYSTEM.check_params(&middle).unwrap_err().contains("intermediate"));
    }

    /// The project's closed form satisfies (1), (2) and the initial conditions, and the
    /// project's (3), (4) follow from (1), (2): the derivation in the module doc comment.
    #[test]
    fn project_stages_agree_with_eqs_1_and_2() {
        let p = major();
        let x0 = [0.025 / 0.21, 0.0];
        let form = Form::closed(ClosedPrinted { k: K::Project });
        let f = form.bind(&p, 2, &[]);
        let rates = Form::FirstOrderCoupled(coupled).bind(&p, 2, &[]);
        let second = Form::SecondOrder { f: explicit_project, rates0: initial_rates }.bind(&p, 2, &[]);
        for t in [0.0, 0.37, 1.9, 4.2] {
            let (mut x, mut dx) = ([0.0; 2], [0.0; 2]);
            f.closed_form(t, &x0, &mut x, &mut dx).unwrap().unwrap();
            let mut dx1 = [0.0; 2];
            rates.eval(t, &x, &[], &mut dx1).unwrap();
            for i in 0..2 {
                assert!((dx[i] - dx1[i]).abs() < 1e-14, "t = {t}: {dx:?} vs {dx1:?}");
            }
            // x'' from (3), (4) equals (1), (2) differentiated: d/dt x' = A x' = A^2 x.
            let mut dy = [0.0; 4];
            second.eval(t, &[x[0], x[1], dx[0], dx[1]], &[], &mut dy).unwrap();
            let mut ddx = [0.0; 2];
            rates.eval(t, &dx, &[], &mut ddx).unwrap();
            for i in 0..2 {
                assert!((dy[2 + i] - ddx[i]).abs() < 1e-13, "t = {t}: {dy:?} vs {ddx:?}");
            }
        }
        let (mut x, mut dx) = ([0.0; 2], [0.0; 2]);
        f.closed_form(0.0, &x0, &mut x, &mut dx).unwrap().unwrap();
        assert_eq!(x, x0);
        assert_eq!(second.augmented_initial(0.0, &x0, &[]).unwrap()[2..], dx);
    }

    #[test]
    fn printed_closed_form_is_not_finite() {
        let p = major();
        let f = Form::closed(ClosedPrinted { k: K::Printed }).bind(&p, 2, &[]);
        let (mut x, mut dx) = ([0.0; 2], [0.0; 2]);
        assert!(f.closed_form(1.0, &[0.1, 0.0], &mut x, &mut dx).unwrap().is_err(), "D = .../(I3 sqrt(0))");
    }
}
