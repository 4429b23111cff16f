//! `example_pendulum`: a simple pendulum, the suite's teaching example. It is not a course
//! system and transcribes nothing from the notes; it shows every piece a system needs, and
//! `cargo run --bin scaffold -- <id>` copies it as the start of a new one (see CONTRIBUTING.md).
//!
//! A point bob of mass m on a massless rod of length L, pinned at O, swings in a vertical plane
//! under gravity g. Coordinate: th, the rod's angle from the downward vertical, positive toward
//! +x, so the bob is at (L sin th, -L cos th) with y up (MuJoCo's x-z plane: the hinge turns
//! about -y, see `mjcf/example_pendulum.xml`). The state is x1 = th, x2 = th'.
//!
//! Stages, in derivation order: `printed.explicit` plays a printed equation that holds,
//! `planted.sign_error` one with a deliberate sign error (so the example shows a disagreement
//! and the chain's first departing stage), `printed.small_angle` a printed approximation
//! (sin th ~ th, declared with [`Stage::approximates`] and judged by the amplitude ladder),
//! `planted.small_angle_coefficient` the same with one coefficient off (the ladder finds that its
//! error does not shrink), and `project.energy` the suite's own derivation.

use serde::Deserialize;
use xval::edit;
use xval::{form, Approx, ApproxKind, At, Coord, Energy, Form, HarnessError, JointKind, Layout, Lit, Num, Slot, Stage, System};

pub struct ExamplePendulum;
pub static SYSTEM: ExamplePendulum = ExamplePendulum;

/// One parameter set, by its TOML names (`deny_unknown_fields`: a misspelt name is an error).
/// Generic over the number type (`Params` alone is `Params<f64>`), so that the forms can also be
/// traced with every parameter a named leaf (`form!` makes each stage's form and its twin).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct Params<N = f64> {
    /// Bob mass [kg].
    pub m: N,
    /// Rod length, pivot to bob [m].
    pub L: N,
    /// Gravitational acceleration [m/s^2].
    pub g: N,
}

/// The notes' coordinate and the MJCF joint that realises it.
static COORDS: [Coord; 1] = [Coord { name: "th", joint: "th", kind: JointKind::Hinge, unit: "rad", axis: [0.0, -1.0, 0.0] }];
/// x1 = th, x2 = th'.
static STATE: [Slot; 2] = [Slot::Pos(0), Slot::Vel(0)];

impl System for ExamplePendulum {
    type Params = Params;
    const ID: &'static str = "example_pendulum";
    const TITLE: &'static str = "Simple pendulum (teaching example, not from the notes)";
    const LAYOUT: Layout = Layout::coords(&COORDS, &STATE);
    // L divides the explicit stages; m L^2 is the energy stage's mass matrix.
    const POSITIVE: &'static [&'static str] = &["m", "L"];
    fn configure_model(&self, p: &Params, model: &mut mujoco::Model) -> Result<(), HarnessError> {
        edit::body_mass(model, "bob", p.m)?;
        edit::body_ipos(model, "bob", [0.0, 0.0, -p.L])?;
        edit::gravity(model, p.g);
        Ok(())
    }
    fn stages(&self) -> Vec<Stage<Params>> {
        vec![
            Stage::printed(
                "printed.explicit",
                "example (not from the notes)",
                "th'' = -(g/L) sin th, as a printed explicit form would give it",
                form!(Explicit, printed_explicit),
            ),
            Stage::printed(
                "planted.sign_error",
                "example (not from the notes)",
                "the same equation with a deliberately planted sign error",
                form!(Explicit, planted_sign_error),
            )
            // Derived from `printed.explicit`, not from the stage before it in its branch.
            .derived_from("printed.explicit"),
            Stage::printed(
                "printed.small_angle",
                "example (not from the notes)",
                "th'' = -(g/L) th: sin th ~ th, as a printed small-angle form would give it",
                form!(Explicit, printed_small_angle),
            )
            .approximates(SMALL_ANGLE),
            Stage::printed(
                "planted.small_angle_coefficient",
                "example (not from the notes)",
                "the small-angle equation with a coefficient 5 % off",
                form!(Explicit, planted_small_angle_coefficient),
            )
            .approximates(SMALL_ANGLE)
            .derived_from("printed.small_angle"),
            Stage::project(
                "project.energy",
                "example (not from the notes)",
                "the suite's own Lagrangian from the bob's Cartesian position",
                Form::energy(ProjectEnergy),
            ),
        ]
    }
}

/// ```text
/// th'' = -(g/L) sin th
/// ```
fn printed_explicit<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    qdd[0] = -(p.g / p.L) * s.q[0].sin();
}

/// A deliberately planted sign error, so that the example shows a disagreement: this is a
/// teaching example, not a transcription of the notes. It turns the restoring torque into an
/// overturning one; L1 names `th''` as the equation that is off.
/// ```text
/// th'' = +(g/L) sin th
/// ```
fn planted_sign_error<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    qdd[0] = (p.g / p.L) * s.q[0].sin();
}

/// The pendulum is odd about th = 0 (th -> -th mirrors the swing), so what sin th ~ th
/// neglects, -th^3/6 + ..., is cubic: the relative error shrinks as eps^2 with the amplitude.
const SMALL_ANGLE: Approx = Approx {
    kind: ApproxKind::SmallIn(&["th"]),
    seed_lines: "example (not from the notes): sin th ~ th",
    order: 2.0,
    why: "odd about th = 0: sin th - th = -th^3/6 + ... is cubic",
};

/// ```text
/// th'' = -(g/L) th
/// ```
fn printed_small_angle<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    qdd[0] = -(p.g / p.L) * s.q[0];
}

/// A deliberately planted coefficient error in the small-angle equation (a teaching example):
/// the ladder sees its error stay near 5 % as the amplitude shrinks, where a sound small-angle
/// form's falls as eps^2.
/// ```text
/// th'' = -1.05 (g/L) th
/// ```
fn planted_small_angle_coefficient<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    qdd[0] = -1.05 * (p.g / p.L) * s.q[0];
}

/// The suite's derivation: the bob at (L sin th, -L cos th) moves with speed L th', so
/// T = 1/2 m L^2 th'^2; its height is -L cos th, so V = -m g L cos th (zero at the pivot's
/// height); no other force does work. Lagrange's equations are formed by the harness.
/// ```text
/// T = 1/2 m L^2 th'^2
/// V = -m g L cos th
/// ```
struct ProjectEnergy;

impl Energy for ProjectEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, _q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        qd[0] * qd[0] * (0.5 * p.m * p.L * p.L)
    }
    fn potential<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        -(q[0].cos() * (p.m * p.g * p.L))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> Params {
        Params { m: 0.73, L: 0.61, g: 9.81 }
    }

    fn explicit(f: fn(&Params, &At, &mut [f64]), th: f64) -> f64 {
        let mut qdd = [0.0];
        f(&p(), &At { t: 0.0, q: &[th], qd: &[0.3], u: &[] }, &mut qdd);
        qdd[0]
    }

    #[test]
    fn example_explicit_restores_and_the_planted_stage_is_its_negation() {
        assert_eq!(explicit(printed_explicit, 0.0), 0.0, "the bob hangs at rest at th = 0");
        assert!((explicit(printed_explicit, std::f64::consts::FRAC_PI_2) + 9.81 / 0.61).abs() < 1e-12);
        for th in [-2.5, -0.4, 0.1, 1.3, 3.0] {
            assert!(explicit(printed_explicit, th) * th.signum() < 0.0, "restoring at th = {th}");
            assert_eq!(explicit(planted_sign_error, th), -explicit(printed_explicit, th), "th = {th}");
        }
    }

    /// The energy stage's Lagrange equations, formed by the harness, give the explicit stage's
    /// th'' (so `project.energy` and `printed.explicit` describe the same dynamics).
    #[test]
    fn example_energy_stage_gives_the_explicit_equation() {
        let params = p();
        let stages = SYSTEM.stages();
        let energy = stages.into_iter().find(|s| s.name == "project.energy").unwrap();
        let f = energy.form.bind(&params, 1, &STATE);
        for (th, thd) in [(0.0, 0.0), (0.7, -1.9), (-2.9, 4.2)] {
            let mut dy = [0.0; 2];
            f.eval(0.0, &[th, thd], &[], &mut dy).unwrap();
            assert_eq!(dy[0], thd);
            assert!((dy[1] - explicit(printed_explicit, th)).abs() < 1e-12, "th = {th}: {dy:?}");
            let (t, v) = f.energy(0.0, &[th, thd]).unwrap();
            assert!((t - 0.5 * 0.73 * 0.61f64.powi(2) * thd * thd).abs() < 1e-15);
            assert!((v + 0.73 * 9.81 * 0.61 * th.cos()).abs() < 1e-15);
        }
    }
}
