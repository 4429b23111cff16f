//! `lab1_spring_pendulum`: a point mass on a linear spring pinned at O, swinging in a vertical
//! plane (notes §4.1, lines 8864–9968; spec `lab1_spring_pendulum.md`).
//!
//! Coordinates: r, the distance O to mass, and th, the spring's angle from the downward vertical
//! (mass at x = r sin th, y = -r cos th). The notes' state is x = [r, r', th, th'] (8969–8977).
//! The notes derive by F = ma and print no energies, so there is no `energy` stage; the
//! `project` stage is the suite's own Lagrangian.

use serde::Deserialize;
use xval::edit;
use xval::{form, At, Coord, Energy, Form, HarnessError, JointKind, Layout, Lit, Num, Slot, Stage, System};

pub struct Lab1;
pub static SYSTEM: Lab1 = Lab1;

/// One parameter set (spec table "Parameters"); k is derived as the GUI derives it.
/// Generic over the number type so the diagnosis sees each number as a named leaf.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params<N = f64> {
    /// Bob mass `data.mass` [kg].
    pub m: N,
    /// The GUI's "natural frequency" `data.f` [Hz].
    pub f: N,
    /// Spring free length `data.L` [m].
    pub l0: N,
    /// `data.g` [m/s^2].
    pub g: N,
}

impl<N: Num> Params<N>
where
    f64: Lit<N>,
{
    /// `data.k = data.mass*(2*pi*data.f)^2;` (9452)
    pub fn k(&self) -> N {
        self.m * (TWO_PI * self.f).powi(2)
    }
}

/// `2*pi`, typed once: inside a form over `N`, `f64 * f64` would resolve to `f64 * N`.
const TWO_PI: f64 = 2.0 * std::f64::consts::PI;
/// MATLAB's `2*eps` (eps = 2^-52).
const TWO_EPS: f64 = 2.0 * f64::EPSILON;

static COORDS: [Coord; 2] = [
    Coord { name: "r", joint: "r", kind: JointKind::Slide, unit: "m", axis: [0.0, 0.0, -1.0] },
    Coord { name: "th", joint: "th", kind: JointKind::Hinge, unit: "rad", axis: [0.0, -1.0, 0.0] },
];

/// x1 = r, x2 = r', x3 = th, x4 = th' (8969–8977).
static STATE: [Slot; 4] = [Slot::Pos(0), Slot::Vel(0), Slot::Pos(1), Slot::Vel(1)];

impl System for Lab1 {
    type Params = Params;
    const ID: &'static str = "lab1_spring_pendulum";
    const TITLE: &'static str = "Spring pendulum (Lab 1)";
    const LAYOUT: Layout = Layout::coords(&COORDS, &STATE);
    // The GUI requires m, f, l0 positive (9356–9447); g must be finite.
    const POSITIVE: &'static [&'static str] = &["m", "f", "l0"];
    fn configure_model(&self, p: &Params, m: &mut mujoco::Model) -> Result<(), HarnessError> {
        edit::body_mass(m, "bob", p.m)?;
        edit::joint_spring(m, "r", p.k(), p.l0)?;
        edit::gravity(m, p.g);
        Ok(())
    }
    /// "spring over stretched": `x(1,end)>10*data.L` (9659–9663), applied to every run.
    fn stop_event(&self, p: &Params, q: &[f64], _qd: &[f64]) -> Option<&'static str> {
        (q[0] > 10.0 * p.l0).then_some("spring over stretched (r > 10 l0)")
    }
    fn stages(&self) -> Vec<Stage<Params>> {
        vec![
            Stage::printed("coupled", "8939-8953", "F = ma along and across the spring, with T = k (r - l0)", form!(Coupled, coupled)),
            Stage::printed("explicit", "8943-8964 (eqs. 1, 2)", "eqs. (1) and (2) solved for r'' and th''", form!(Explicit, explicit)),
            Stage::printed("state.components", "8969-9006", "the component list x1'..x4'", form!(State, state_components)),
            Stage::printed(
                "state.matrix",
                "9009-9045 (eq. 3)",
                "the state-space matrix form, eq. (3), rows as printed",
                form!(State, state_matrix),
            ),
            Stage::code(
                "code",
                "9615-9637 (rhs), 9336, 9452",
                "the Matlab right-hand side `rhs` of process_eme_121_lab1",
                form!(State, code),
            ),
            Stage::project(
                "project",
                "8887-8888, 8943 (coordinates, T = k (r - l0))",
                "the suite's own Lagrangian from the bob's Cartesian position",
                Form::energy(ProjectEnergy),
            ),
        ]
    }
}

/// ```text
/// -T + m g cos(th) = m (r'' - r (th')^2)                 (8941)
/// T = k (r - l0)                                         (8943)
/// -m g sin(th) = m (r th'' + 2 r' th')                   (8953)
/// ```
fn coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], res: &mut [N])
where
    f64: Lit<N>,
{
    let (m, g, k, l0) = (p.m, p.g, p.k(), p.l0);
    let (r, th, rd, thd) = (s.q[0], s.q[1], s.qd[0], s.qd[1]);
    let (rdd, thdd) = (qdd[0], qdd[1]);
    let t = k * (r - l0);
    res[0] = -t + m * g * th.cos() - m * (rdd - r * thd.powi(2));
    res[1] = -m * g * th.sin() - m * (r * thdd + 2.0 * rd * thd);
}

/// ```text
/// r''  = r (th')^2 + g cos(th) - (k/m) (r - l0)          (1)
/// th'' = -(g/r) sin(th) - 2 r' th' / r                   (2)
/// ```
fn explicit<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let (m, g, k, l0) = (p.m, p.g, p.k(), p.l0);
    let (r, th, rd, thd) = (s.q[0], s.q[1], s.qd[0], s.qd[1]);
    qdd[0] = r * thd.powi(2) + g * th.cos() - (k / m) * (r - l0);
    qdd[1] = -(g / r) * th.sin() - 2.0 * rd * thd / r;
}

/// ```text
/// x1' = x2
/// x2' = x1 x4^2 + g cos(x3) - (k/m) (x1 - l0)
/// x3' = x4
/// x4' = -(g/r) sin(x3) - 2 x2 x4 / x1                    (8984-9006; r = x1 by 8969)
/// ```
fn state_components<N: Num>(p: &Params<N>, _t: N, x: &[N], _u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let (m, g, k, l0) = (p.m, p.g, p.k(), p.l0);
    let r = x[0];
    dx[0] = x[1];
    dx[1] = x[0] * x[3].powi(2) + g * x[2].cos() - (k / m) * (x[0] - l0);
    dx[2] = x[3];
    dx[3] = -(g / r) * x[2].sin() - 2.0 * x[1] * x[3] / x[0];
}

/// Eq. (3), rows as printed; the last row is printed without the leading minus of (2):
/// ```text
/// x4' = (g/r) sin(x3) - 2 x2 x4 / x1                     (9009-9045)
/// ```
fn state_matrix<N: Num>(p: &Params<N>, _t: N, x: &[N], _u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let (m, g, k, l0) = (p.m, p.g, p.k(), p.l0);
    let r = x[0];
    dx[0] = x[1];
    dx[1] = x[0] * x[3].powi(2) + g * x[2].cos() - (k / m) * (x[0] - l0);
    dx[2] = x[3];
    dx[3] = (g / r) * x[2].sin() - 2.0 * x[1] * x[3] / x[0];
}

/// The listing's `rhs` (9615–9637), line for line:
/// ```matlab
/// temp = x(1)-data.L;
/// if abs(temp<2*eps)
/// term = 0;
/// else
/// term = data.k/data.mass*temp;
/// end
/// dx=[x(2);
/// x(1)*x(4)^2+data.g*cos(x(3))-term;
/// x(4);
/// -2*x(2)*x(4)/x(1)- data.g/x(1)*sin(x(3))
/// ];
/// ```
/// `abs(temp<2*eps)` is `abs` of a logical: true whenever `temp < 2 eps`, so the spring force
/// is dropped whenever the spring is at or below its free length. The `max_y` update that
/// follows only sets plot limits (9694–9695) and is left out.
fn code<N: Num>(p: &Params<N>, _t: N, x: &[N], _u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let temp = x[0] - p.l0;
    let logical = if temp < TWO_EPS { 1.0f64 } else { 0.0 };
    let term = if logical.abs() != 0.0 { N::from(0.0) } else { p.k() / p.m * temp };
    dx[0] = x[1];
    dx[1] = x[0] * x[3].powi(2) + p.g * x[2].cos() - term;
    dx[2] = x[3];
    dx[3] = -2.0 * x[1] * x[3] / x[0] - p.g / x[0] * x[2].sin();
}

/// The suite's derivation: the bob at (r sin th, -r cos th) in the plane, so
/// T = 1/2 m (r'^2 + r^2 th'^2) from differentiating that position, and
/// V = 1/2 k (r - l0)^2 + m g y = 1/2 k (r - l0)^2 - m g r cos th; no other forces act.
/// Lagrange's equations are formed by the harness.
struct ProjectEnergy;

impl Energy for ProjectEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let (r, th) = (q[0], q[1]);
        // velocity of (r sin th, -r cos th)
        let vx = qd[0] * th.sin() + r * th.cos() * qd[1];
        let vy = -(qd[0] * th.cos()) + r * th.sin() * qd[1];
        (vx * vx + vy * vy) * (0.5 * p.m)
    }
    fn potential<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let ext = q[0] - p.l0;
        ext * ext * (0.5 * p.k()) - q[0] * q[1].cos() * (p.m * p.g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> Params {
        Params { m: 2.3, f: 0.8, l0: 0.75, g: 9.8 }
    }

    #[test]
    fn k_is_the_gui_formula() {
        assert!((p().k() - 58.1122307).abs() < 1e-6);
    }

    #[test]
    fn code_drops_the_spring_when_compressed() {
        let mut dx = [0.0; 4];
        // r below l0: the printed code's logical test is true, so no spring term.
        code(&p(), 0.0, &[0.5, 0.0, 0.0, 0.0], &[], &mut dx);
        assert_eq!(dx[1], 9.8);
        code(&p(), 0.0, &[1.0, 0.0, 0.0, 0.0], &[], &mut dx);
        assert!((dx[1] - (9.8 - p().k() / 2.3 * 0.25)).abs() < 1e-12);
    }
}
