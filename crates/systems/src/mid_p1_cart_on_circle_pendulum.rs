//! `mid_p1_cart_on_circle_pendulum`: a point cart M on a circle of radius R about a fixed centre O,
//! carrying an inverted point pendulum (massless rod L, bob m) hinged at the cart; vertical plane,
//! no inputs (midterm problem 1, lines 93–366; spec `mid_p1_cart_on_circle_pendulum.md`).
//!
//! Coordinates: th, the line O→cart from the upward vertical, clockwise as drawn (cart at
//! (R sin th, R cos th)); ph, the rod from the outward radial line, same sense (bob at
//! (R sin th + L sin(th + ph), R cos th + L cos(th + ph))). The notes' state is x1 = th, x2 = ph,
//! x3 = th', x4 = ph' (324–343). T is the rod force, positive in compression; N the circle's force
//! on the cart along O→cart, positive outward.
//!
//! The notes derive by Newton only and stop at "Using Mathematica the solution is" (320): the four
//! balances (1)–(4) in th'', ph'', T and N are printed, the solution is not. Each `coupled` variant
//! is one choice of printed form for (1) and (2); T is solved from the variant's (1) at each state
//! (linear in th'') and put into (4), which with (2) gives the two residuals the harness solves for
//! th'' and ph''. N appears in (3) alone and does not enter the accelerations; [`reactions`] gives
//! T and N from the printed (1) and (3) at any state. The `state` variants fill the printed first
//! form (x3' = th'', x4' = ph'', 322–365) from each coupled variant, solving the same pair here.
//!
//! `project`: the suite's own solution of the balances (1)–(4) for th'' and ph'' (the step the
//! notes leave to Mathematica), with (2) solved for ph'' as it follows from its own first form (284);
//! `project.energy`: the suite's Lagrangian from the Cartesian positions of cart and bob.
//!
//! What the ladder finds: (2) as numbered (295-310) ends in `- L th''` where dividing its own first
//! form (284-294) by m L gives `- th''`; every variant that uses it departs in ph'' at L1 (the
//! residual is (1 - L) th''). The balances (1) in both forms, (2) as first printed, (3) and (4) agree.

use serde::Deserialize;
use xval::edit;
use xval::{form, At, Coord, Energy, Form, HarnessError, JointKind, Layout, Lit, Num, Slot, Stage, System};

pub struct MidP1;
pub static SYSTEM: MidP1 = MidP1;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct Params<N = f64> {
    /// Cart mass (point mass) [kg].
    pub M: N,
    /// Bob mass (point mass) [kg].
    pub m: N,
    /// Radius of the cart's path, O to the cart and pivot [m].
    pub R: N,
    /// Rod length, pivot to bob [m].
    pub L: N,
    pub g: N,
}

static COORDS: [Coord; 2] = [
    Coord { name: "th", joint: "th", kind: JointKind::Hinge, unit: "rad", axis: [0.0, 1.0, 0.0] },
    Coord { name: "ph", joint: "ph", kind: JointKind::Hinge, unit: "rad", axis: [0.0, 1.0, 0.0] },
];
static STATE: [Slot; 4] = [Slot::Pos(0), Slot::Pos(1), Slot::Vel(0), Slot::Vel(1)];

type CoupledFn<N> = fn(&Params<N>, &At<N>, &[N], &mut [N]);

impl System for MidP1 {
    type Params = Params;
    const ID: &'static str = "mid_p1_cart_on_circle_pendulum";
    const TITLE: &'static str = "Cart on top of a circle carrying an inverted pendulum (midterm problem 1)";
    const LAYOUT: Layout = Layout::coords(&COORDS, &STATE).monitors(&["N"]);
    // L divides (2) and R (M + m sin^2 ph) >= R M the solved th''.
    const POSITIVE: &'static [&'static str] = &["M", "m", "R", "L"];
    fn configure_model(&self, p: &Params, m: &mut mujoco::Model) -> Result<(), HarnessError> {
        edit::body_mass(m, "cart", p.M)?;
        edit::body_ipos(m, "cart", [0.0, 0.0, p.R])?;
        edit::body_mass(m, "pendulum", p.m)?;
        edit::body_ipos(m, "pendulum", [0.0, 0.0, p.L])?;
        // The pivot (the pendulum body's frame) sits at the cart, R along O->cart.
        let b = m.body_id("pendulum").ok_or_else(|| HarnessError::Model("no body `pendulum` in the model".into()))?;
        m.body_pos_mut()[b] = [0.0, 0.0, p.R];
        edit::gravity(m, p.g);
        Ok(())
    }
    /// The circle's normal force on the cart, N > 0 pushing it outward: the contact is
    /// unilateral in reality, so the report gives every time N changes sign on either side.
    /// N from the printed (1) and (3) (see [`reactions`]) with the stage's own q''.
    fn monitor_hand(&self, p: &Params, y: &[f64], qdd: &[f64], out: &mut [f64]) {
        out[0] = reactions(p, &y[..2], &y[2..4], qdd).1;
    }
    /// N from the force sensor at O (world on cart, z along O->cart in the site frame).
    fn monitor_engine(&self, _p: &Params, model: &mujoco::Model, data: &mujoco::Data, out: &mut [f64]) {
        out[0] = model.sensor_id("world_on_cart").map(|s| data.sensordata()[model.sensor_adr(s) + 2]).unwrap_or(f64::NAN);
    }
    fn stages(&self) -> Vec<Stage<Params>> {
        vec![
            Stage::printed(
                "coupled",
                "258-268, 284-294, 314 (3), 318 (4)",
                "the balances as first printed: (1) and (2) before solving, with (3), (4); T from (1)",
                form!(Coupled, coupled),
            ),
            Stage::printed(
                "coupled.1_solved",
                "269-281 (1), 284-294, 314 (3), 318 (4)",
                "(1) solved for T as numbered, (2) before solving, (3), (4)",
                form!(Coupled, coupled_1_solved),
            ),
            Stage::printed(
                "coupled.2_solved",
                "258-268, 295-310 (2), 314 (3), 318 (4)",
                "(1) before solving, (2) solved for ph'' as numbered, (3), (4)",
                form!(Coupled, coupled_2_solved),
            ),
            Stage::printed(
                "coupled.numbered",
                "269-281 (1), 295-310 (2), 314 (3), 318 (4)",
                "the four numbered equations (1)-(4) the notes hand to Mathematica (320)",
                form!(Coupled, coupled_numbered),
            ),
            Stage::printed(
                "state",
                "322-366 with 258-268, 284-294, 318",
                "x' = (x3, x4, th'', ph'') with th'', ph'' from the `coupled` variant",
                form!(State, state),
            ),
            Stage::printed(
                "state.1_solved",
                "322-366 with 269-281, 284-294, 318",
                "x' = (x3, x4, th'', ph'') with th'', ph'' from `coupled.1_solved`",
                form!(State, state_1_solved),
            ),
            Stage::printed(
                "state.2_solved",
                "322-366 with 258-268, 295-310, 318",
                "x' = (x3, x4, th'', ph'') with th'', ph'' from `coupled.2_solved`",
                form!(State, state_2_solved),
            ),
            Stage::printed(
                "state.numbered",
                "322-366 with 269-281, 295-310, 318",
                "x' = (x3, x4, th'', ph'') with th'', ph'' from `coupled.numbered`",
                form!(State, state_numbered),
            ),
            Stage::project(
                "project",
                "258-318 (balances (1)-(4)), 320",
                "the suite's explicit solution of (1), (4) and (2) as first printed (284) for th'', ph''",
                form!(Explicit, project_explicit),
            ),
            Stage::project(
                "project.energy",
                "95-111 (geometry), 174-250 (figure labels)",
                "the suite's own Lagrangian from the Cartesian positions of cart and bob",
                Form::energy(ProjectEnergy),
            ),
        ]
    }
}

/// T from (1) as first printed, solved for T:
/// `m g cos(th + ph) - T = m ( L (ph'^2 + th'^2) + 2 L ph' th' + R th'^2 cos ph - R th'' sin ph )`  258-268
fn rod_force_258<N: Num>(p: &Params<N>, s: &At<N>, thdd: N) -> N
where
    f64: Lit<N>,
{
    let (m, r, l, g) = (p.m, p.R, p.L, p.g);
    let (th, ph, thd, phd) = (s.q[0], s.q[1], s.qd[0], s.qd[1]);
    m * g * (th + ph).cos() - m * (l * (phd.powi(2) + thd.powi(2)) + 2.0 * l * phd * thd + r * thd.powi(2) * ph.cos() - r * thdd * ph.sin())
}

/// (1) as numbered:
/// `T = m [ g cos(th + ph) - L (ph'^2 + th'^2) - 2 L ph' th' - R th'^2 cos ph + R th'' sin ph ]`  (1)  269-281
fn rod_force_269<N: Num>(p: &Params<N>, s: &At<N>, thdd: N) -> N
where
    f64: Lit<N>,
{
    let (m, r, l, g) = (p.m, p.R, p.L, p.g);
    let (th, ph, thd, phd) = (s.q[0], s.q[1], s.qd[0], s.qd[1]);
    m * (g * (th + ph).cos() - l * (phd.powi(2) + thd.powi(2)) - 2.0 * l * phd * thd - r * thd.powi(2) * ph.cos() + r * thdd * ph.sin())
}

/// (2) as first printed, as a residual:
/// `m g sin(th + ph) = m ( L (ph'' + th'') + R th'^2 sin ph + R th'' cos ph )`  284-294
fn tangential_284<N: Num>(p: &Params<N>, s: &At<N>, thdd: N, phdd: N) -> N
where
    f64: Lit<N>,
{
    let (m, r, l, g) = (p.m, p.R, p.L, p.g);
    let (th, ph, thd) = (s.q[0], s.q[1], s.qd[0]);
    m * g * (th + ph).sin() - m * (l * (phdd + thdd) + r * thd.powi(2) * ph.sin() + r * thdd * ph.cos())
}

/// (2) as numbered, as a residual (the last term is printed `L th''`):
/// `ph'' = (g/L) sin(th + ph) - (R/L) ( th'^2 sin ph + th'' cos ph ) - L th''`  (2)  295-310
fn tangential_295<N: Num>(p: &Params<N>, s: &At<N>, thdd: N, phdd: N) -> N
where
    f64: Lit<N>,
{
    let (r, l, g) = (p.R, p.L, p.g);
    let (th, ph, thd) = (s.q[0], s.q[1], s.qd[0]);
    phdd - ((g / l) * (th + ph).sin() - (r / l) * (thd.powi(2) * ph.sin() + thdd * ph.cos()) - l * thdd)
}

/// (4), the cart's tangential balance, as a residual:
/// `M g sin th - T sin ph = M R th''`  (4)  318
fn cart_tangential_318<N: Num>(p: &Params<N>, s: &At<N>, t_rod: N, thdd: N) -> N
where
    f64: Lit<N>,
{
    let (th, ph) = (s.q[0], s.q[1]);
    p.M * p.g * th.sin() - t_rod * ph.sin() - p.M * p.R * thdd
}

/// (3), the cart's radial balance, solved for N:
/// `N - T cos ph - M g cos th = -M R th'^2`  (3)  314
fn normal_force_314(p: &Params, q: &[f64], qd: &[f64], t_rod: f64) -> f64 {
    let (th, ph, thd) = (q[0], q[1], qd[0]);
    t_rod * ph.cos() + p.M * p.g * th.cos() - p.M * p.R * thd.powi(2)
}

/// The reactions (T, N) the notes' balances give at a state `q, q'` with accelerations `q''`:
/// T from (1) as numbered (269–281), N from (3) (314). With `q''` from the `project` stage's solution
/// (or any agreeing stage) this is the hand side's normal force; its sign is the contact flag the
/// spec asks for (N > 0: the circle pushes the cart outward; N < 0: a resting cart would lift off).
pub fn reactions(p: &Params, q: &[f64], qd: &[f64], qdd: &[f64]) -> (f64, f64) {
    let s = At { t: 0.0, q, qd, u: &[] };
    let t_rod = rod_force_269(p, &s, qdd[0]);
    (t_rod, normal_force_314(p, q, qd, t_rod))
}

/// ```text
/// m g cos(th + ph) - T = m ( L (ph'^2 + th'^2) + 2 L ph' th' + R th'^2 cos ph - R th'' sin ph )   258-268
/// m g sin(th + ph) = m ( L (ph'' + th'') + R th'^2 sin ph + R th'' cos ph )                      284-294
/// N - T cos ph - M g cos th = -M R th'^2                                                         (3)  314
/// M g sin th - T sin ph = M R th''                                                               (4)  318
/// ```
fn coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (thdd, phdd) = (qdd[0], qdd[1]);
    let t_rod = rod_force_258(p, s, thdd);
    r[0] = cart_tangential_318(p, s, t_rod, thdd);
    r[1] = tangential_284(p, s, thdd, phdd);
}

/// ```text
/// T = m [ g cos(th + ph) - L (ph'^2 + th'^2) - 2 L ph' th' - R th'^2 cos ph + R th'' sin ph ]   (1)  269-281
/// m g sin(th + ph) = m ( L (ph'' + th'') + R th'^2 sin ph + R th'' cos ph )                      284-294
/// N - T cos ph - M g cos th = -M R th'^2                                                         (3)  314
/// M g sin th - T sin ph = M R th''                                                               (4)  318
/// ```
fn coupled_1_solved<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (thdd, phdd) = (qdd[0], qdd[1]);
    let t_rod = rod_force_269(p, s, thdd);
    r[0] = cart_tangential_318(p, s, t_rod, thdd);
    r[1] = tangential_284(p, s, thdd, phdd);
}

/// ```text
/// m g cos(th + ph) - T = m ( L (ph'^2 + th'^2) + 2 L ph' th' + R th'^2 cos ph - R th'' sin ph )   258-268
/// ph'' = (g/L) sin(th + ph) - (R/L) ( th'^2 sin ph + th'' cos ph ) - L th''                      (2)  295-310
/// N - T cos ph - M g cos th = -M R th'^2                                                         (3)  314
/// M g sin th - T sin ph = M R th''                                                               (4)  318
/// ```
fn coupled_2_solved<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (thdd, phdd) = (qdd[0], qdd[1]);
    let t_rod = rod_force_258(p, s, thdd);
    r[0] = cart_tangential_318(p, s, t_rod, thdd);
    r[1] = tangential_295(p, s, thdd, phdd);
}

/// ```text
/// T = m [ g cos(th + ph) - L (ph'^2 + th'^2) - 2 L ph' th' - R th'^2 cos ph + R th'' sin ph ]   (1)  269-281
/// ph'' = (g/L) sin(th + ph) - (R/L) ( th'^2 sin ph + th'' cos ph ) - L th''                      (2)  295-310
/// N - T cos ph - M g cos th = -M R th'^2                                                         (3)  314
/// M g sin th - T sin ph = M R th''                                                               (4)  318
/// ```
fn coupled_numbered<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (thdd, phdd) = (qdd[0], qdd[1]);
    let t_rod = rod_force_269(p, s, thdd);
    r[0] = cart_tangential_318(p, s, t_rod, thdd);
    r[1] = tangential_295(p, s, thdd, phdd);
}

/// Solves a coupled variant's two residuals (linear in th'', ph'') by Cramer's rule: column j of
/// the matrix is r(e_j) - r(0). A singular pair gives NaN, which the harness reports.
fn solve_pair<N: Num>(f: CoupledFn<N>, p: &Params<N>, s: &At<N>) -> [N; 2]
where
    f64: Lit<N>,
{
    let (mut r0, mut ra, mut rb) = ([N::from(0.0); 2], [N::from(0.0); 2], [N::from(0.0); 2]);
    f(p, s, &[N::from(0.0), N::from(0.0)], &mut r0);
    f(p, s, &[N::from(1.0), N::from(0.0)], &mut ra);
    f(p, s, &[N::from(0.0), N::from(1.0)], &mut rb);
    let (a00, a01, a10, a11) = (ra[0] - r0[0], rb[0] - r0[0], ra[1] - r0[1], rb[1] - r0[1]);
    let det = a00 * a11 - a01 * a10;
    if det == 0.0 {
        return [N::from(f64::NAN); 2];
    }
    [(-r0[0] * a11 + r0[1] * a01) / det, (-r0[1] * a00 + r0[0] * a10) / det]
}

/// The printed first form (322–365):
/// ```text
/// (x1, x2, x3, x4) = (th, ph, th', ph')  ->  (x1', x2', x3', x4') = (x3, x4, th'', ph'')
/// ```
/// "Now since the equations are decoupled, the rest follows." (366): th'', ph'' stay symbolic; they
/// come from the coupled variant named.
fn state_from<N: Num>(f: CoupledFn<N>, p: &Params<N>, t: N, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let s = At { t, q: &x[0..2], qd: &x[2..4], u };
    let [thdd, phdd] = solve_pair(f, p, &s);
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = thdd;
    dx[3] = phdd;
}

/// The first form (322–365) filled from [`coupled`].
fn state<N: Num>(p: &Params<N>, t: N, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    state_from(coupled, p, t, x, u, dx);
}

/// The first form (322–365) filled from [`coupled_1_solved`].
fn state_1_solved<N: Num>(p: &Params<N>, t: N, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    state_from(coupled_1_solved, p, t, x, u, dx);
}

/// The first form (322–365) filled from [`coupled_2_solved`].
fn state_2_solved<N: Num>(p: &Params<N>, t: N, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    state_from(coupled_2_solved, p, t, x, u, dx);
}

/// The first form (322–365) filled from [`coupled_numbered`].
fn state_numbered<N: Num>(p: &Params<N>, t: N, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    state_from(coupled_numbered, p, t, x, u, dx);
}

/// The suite's solution of the balances. T from (1) into (4):
/// `M R th'' = M g sin th - sin ph [ m g cos(th + ph) - m L (th' + ph')^2 - m R th'^2 cos ph + m R th'' sin ph ]`,
/// so
/// ```text
/// th'' = ( M g sin th - m g sin ph cos(th + ph) + m sin ph ( L (th' + ph')^2 + R th'^2 cos ph ) ) / ( R (M + m sin^2 ph) )
/// ph'' = (g/L) sin(th + ph) - (R/L) ( th'^2 sin ph + th'' cos ph ) - th''
/// ```
/// where ph'' is (2)'s first form (284–294) divided by m L: the numbered form (295–310) prints the
/// last term `L th''`, which is not dimensionally an angular acceleration.
fn project_explicit<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, r, l, g) = (p.M, p.m, p.R, p.L, p.g);
    let (th, ph, thd, phd) = (s.q[0], s.q[1], s.qd[0], s.qd[1]);
    let num =
        mm * g * th.sin() - m * g * ph.sin() * (th + ph).cos() + m * ph.sin() * (l * (thd + phd).powi(2) + r * thd.powi(2) * ph.cos());
    let thdd = num / (r * (mm + m * ph.sin().powi(2)));
    qdd[0] = thdd;
    qdd[1] = (g / l) * (th + ph).sin() - (r / l) * (thd.powi(2) * ph.sin() + thdd * ph.cos()) - thdd;
}

/// The suite's Lagrangian: cart at (R sin th, R cos th), bob at (R sin th + L sin(th + ph),
/// R cos th + L cos(th + ph)) in the drawing plane (y up); T is half of each mass times the squared
/// velocity of its position, V = M g y_cart + m g y_bob; the circle's N and the rod's T do no work
/// on the constrained motion, and there are no other loads, so Q = 0. Lagrange's equations by the
/// harness.
struct ProjectEnergy;

impl Energy for ProjectEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let (th, ps) = (q[0], q[0] + q[1]);
        let (thd, psd) = (qd[0], qd[0] + qd[1]);
        let (cx, cy) = (th.cos() * thd * p.R, -(th.sin() * thd * p.R));
        let (bx, by) = (cx + ps.cos() * psd * p.L, cy - ps.sin() * psd * p.L);
        (cx * cx + cy * cy) * (0.5 * p.M) + (bx * bx + by * by) * (0.5 * p.m)
    }
    fn potential<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let (th, ps) = (q[0], q[0] + q[1]);
        let y_cart = th.cos() * p.R;
        let y_bob = y_cart + ps.cos() * p.L;
        y_cart * (p.M * p.g) + y_bob * (p.m * p.g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: Params = Params { M: 2.4, m: 0.65, R: 1.3, L: 0.55, g: 9.81 };

    #[test]
    fn at_rest_on_top_the_circle_carries_both_weights() {
        // th = ph = 0, at rest: th'' = ph'' = 0, T = m g (compression), N = (M + m) g.
        let (t, n) = reactions(&P, &[0.0, 0.0], &[0.0, 0.0], &[0.0, 0.0]);
        assert!((t - P.m * P.g).abs() < 1e-12 && (n - (P.M + P.m) * P.g).abs() < 1e-12, "{t} {n}");
    }

    #[test]
    fn the_project_solution_satisfies_the_first_printed_balances() {
        let (q, qd) = ([0.4, -1.1], [0.7, -2.3]);
        let s = At { t: 0.0, q: &q, qd: &qd, u: &[] };
        let mut qdd = [0.0; 2];
        project_explicit(&P, &s, &mut qdd);
        let mut r = [0.0; 2];
        coupled(&P, &s, &qdd, &mut r);
        assert!(r[0].abs() < 1e-12 && r[1].abs() < 1e-12, "{r:?}");
        let x = [q[0], q[1], qd[0], qd[1]];
        let mut dx = [0.0; 4];
        state(&P, 0.0, &x, &[], &mut dx);
        assert!((dx[2] - qdd[0]).abs() < 1e-12 && (dx[3] - qdd[1]).abs() < 1e-12);
    }
}
