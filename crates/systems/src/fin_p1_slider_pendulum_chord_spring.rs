//! `fin_p1_slider_pendulum_chord_spring`: a block M on a frictionless straight guide, pushed by
//! F(t), carrying a point pendulum (massless rod L, bob m) and a zero-free-length spring k from the
//! bob to an anchor A fixed on the block where the bob sits at th = 0; horizontal plane, so gravity
//! does no work (final exam problem 1, Newton, lines 877–1375, and problem 2, Lagrange, lines
//! 1377–1845; spec `fin_p1_slider_pendulum_chord_spring.md`).
//!
//! Coordinates: x, the block's displacement along the guide (positive with F), and th, the rod's
//! angle from the line P→A, positive when the bob moves toward +x. Plane frame: X from P toward A,
//! Y along the guide; P = (0, x), bob = (L cos th, x + L sin th), A = (L, x). The notes' state is
//! x1 = x, x2 = th, x3 = x', x4 = th' (1306–1312). The spring's extension is the chord
//! delta = 2 L sin(th/2) (884–887); T is the rod force (tension positive) in problem 1.
//!
//! Stage prefixes: `newton.*` problem 1, `lagrange.*` problem 2. Where the notes print one equation
//! in several forms, each form that changes the arithmetic is its own variant (paired with the th
//! or x equation printed beside it); forms that only rename symbols (the state rows in th' and in
//! x4) or insert (4), (5) verbatim evaluate to the same operations and share a stage.
//!
//! The three unknowns of the Newton balances are x'', th'' and T (1050): a Newton variant that keeps
//! T solves the printed radial balance for T at each state (linear in x'') and puts it into the
//! printed block balance, which is the elimination the linear solve in (x'', th'', T) performs.
//!
//! `project`: the suite's own Lagrangian from the Cartesian positions of block and bob, with the
//! spring's energy 1/2 k |bob - A|^2 from the positions (not from the printed chord formula).
//!
//! What the ladder finds: every printed stage agrees with the engine (L1 at the bob's inertia floor,
//! 5.3e-10), so the notes' statements of equivalence (1693, 1774, 1840, 1842-1843) hold. The only
//! slip is a label: 1744-1755 writes the x equation's right side as `Q_th`, and 1757-1762 uses
//! Q_x = F, which is what is transcribed.

use serde::Deserialize;
use xval::edit;
use xval::{form, At, Coord, Energy, Form, HarnessError, Input, JointKind, Layout, Lit, Num, Slot, Stage, System};

pub struct FinP1;
pub static SYSTEM: FinP1 = FinP1;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct Params<N = f64> {
    /// Block mass [kg].
    pub M: N,
    /// Bob mass, the notes' m_a (point mass) [kg].
    pub m: N,
    /// Rod length P to bob, also P to the anchor A [m].
    pub L: N,
    /// Chord spring stiffness, zero free length [N/m].
    pub k: N,
}

static COORDS: [Coord; 2] = [
    Coord { name: "x", joint: "x", kind: JointKind::Slide, unit: "m", axis: [0.0, 1.0, 0.0] },
    Coord { name: "th", joint: "th", kind: JointKind::Hinge, unit: "rad", axis: [0.0, 0.0, 1.0] },
];
static STATE: [Slot; 4] = [Slot::Pos(0), Slot::Pos(1), Slot::Vel(0), Slot::Vel(1)];
static INPUTS: [Input; 1] = [Input { name: "F", actuator: "F" }];

impl System for FinP1 {
    type Params = Params;
    const ID: &'static str = "fin_p1_slider_pendulum_chord_spring";
    const TITLE: &'static str = "Sliding block with a pendulum and a chord spring (final problems 1 and 2)";
    const LAYOUT: Layout = Layout::coords(&COORDS, &STATE).inputs(&INPUTS);
    // m L and M + m sin^2 th >= M divide the printed stages; L/delta needs L > 0.
    const POSITIVE: &'static [&'static str] = &["M", "m", "L"];
    fn configure_model(&self, p: &Params, m: &mut mujoco::Model) -> Result<(), HarnessError> {
        edit::body_mass(m, "block", p.M)?;
        edit::body_mass(m, "pendulum", p.m)?;
        edit::body_ipos(m, "pendulum", [p.L, 0.0, 0.0])?;
        chord_spring(m, p.L, p.k)
    }
    fn stages(&self) -> Vec<Stage<Params>> {
        vec![
            Stage::printed(
                "newton.coupled",
                "884-887, 1055-1118 (1-5), 1124-1183",
                "the balances (1)-(3) with alpha from (4), (5) and delta = 2 L sin(th/2); T solved from (1)",
                form!(Coupled, newton_coupled),
            ),
            Stage::printed(
                "newton.coupled_a",
                "1139-1145 (1A), 1164-1170 (2A), 1185 (3A), 1192-1214, 1236-1240",
                "(1A)-(3A) without alpha; T = 1192-1198 put into (3A) as printed at 1202-1214",
                form!(Coupled, newton_coupled_a),
            ),
            Stage::printed(
                "newton.eliminated.expanded",
                "1216, 1241",
                "the x equation with T eliminated, expanded (1216); m L th'' from (2A) (1241)",
                form!(Coupled, newton_eliminated_expanded),
            ),
            Stage::printed(
                "newton.eliminated.collected",
                "1218, 1243-1246",
                "the x equation with x'' terms moved right (1218); th'' = (...)/(m L) (1243-1246)",
                form!(Coupled, newton_eliminated_collected),
            ),
            Stage::printed(
                "newton.eliminated.final",
                "1220-1224, 1249-1259 (7)",
                "x'' (M + m sin^2 th) = ... (1220-1224) with th'' = -(k/m) sin th - (x''/L) cos th (7)",
                form!(Coupled, newton_eliminated_final),
            ),
            Stage::printed(
                "newton.explicit",
                "1228-1232 (6), 1249-1259 (7), 1270-1285 (B 1, 2)",
                "x'' from (6), then th'' from (7) (restated as part B's (1), (2))",
                form!(Explicit, newton_explicit),
            ),
            Stage::printed(
                "newton.explicit.decoupled",
                "1270-1274 (B 1), 1289-1303",
                "part B: x'' from (1) and th'' with (1) substituted into (2)",
                form!(Explicit, newton_explicit_decoupled),
            ),
            Stage::printed(
                "newton.state",
                "1304-1374",
                "the first-order form in x1..x4 (in the original symbols 1327-1348 and the state variables 1349-1374)",
                form!(State, newton_state),
            ),
            Stage::printed(
                "lagrange.energy",
                "1411-1426, 1444-1450, 1579-1580, 1714-1723",
                "T from the velocity diagram, V = 1/2 k delta^2 with delta = 2 L sin(th/2), Qx = F, Qth = 0",
                Form::energy(LagrangeEnergy),
            ),
            Stage::printed(
                "lagrange.energy.expanded",
                "1428-1440, 1452-1469, 1473-1491",
                "the expanded Lagrangian Lag = 1/2 m (L^2 th'^2 + x'^2 + 2 L th' x' cos th) + 1/2 M x'^2 - 2 k L^2 sin^2(th/2)",
                Form::energy(LagrangeEnergyExpanded),
            ),
            Stage::printed(
                "lagrange.coupled",
                "1496-1615, 1697-1762",
                "Lagrange's equations assembled from the printed partial derivatives (1595-1615, 1757-1762)",
                form!(Coupled, lagrange_coupled),
            ),
            Stage::printed(
                "lagrange.coupled.expanded",
                "1617-1626, 1766",
                "the th equation expanded (1617-1626); x'' (m + M) = ... (1766)",
                form!(Coupled, lagrange_coupled_expanded),
            ),
            Stage::printed(
                "lagrange.coupled.reduced",
                "1628-1637, 1768-1772 (2)",
                "the th equation with the x' th' terms cancelled (1628-1637); x'' = (...)/(m + M) (2)",
                form!(Coupled, lagrange_coupled_reduced),
            ),
            Stage::printed(
                "lagrange.coupled.solved",
                "1640-1651, 1768-1772 (2)",
                "th'' = -m L x'' cos th/(m L^2) - 2 k L^2 sin(th/2) cos(th/2)/(m L^2) (1640-1651) with (2)",
                form!(Coupled, lagrange_coupled_solved),
            ),
            Stage::printed(
                "lagrange.coupled.grouped",
                "1653-1675, 1768-1772 (2)",
                "th'' = -((x''/L) cos th + (k/m) 2 sin(th/2) cos(th/2)) (1653-1675) with (2)",
                form!(Coupled, lagrange_coupled_grouped),
            ),
            Stage::printed(
                "lagrange.coupled.final",
                "1676-1691 (1), 1768-1772 (2)",
                "\"the equations of motion as given above in Eqs. (1,2)\": (1) th'' = -(x''/L) cos th - (k/m) sin th, (2)",
                form!(Coupled, lagrange_coupled_final),
            ),
            Stage::printed(
                "lagrange.x_subst.bracket",
                "1777-1796, 1682-1691 (1)",
                "(1) substituted into the right side of (2), th'' still bracketed (1777-1796)",
                form!(Coupled, lagrange_x_subst_bracket),
            ),
            Stage::printed(
                "lagrange.x_subst.expanded",
                "1800-1803, 1682-1691 (1)",
                "x'' = (F + m L th'^2 sin th + m x'' cos^2 th + L k sin th cos th)/(m + M) (1800-1803)",
                form!(Coupled, lagrange_x_subst_expanded),
            ),
            Stage::printed(
                "lagrange.x_subst.collected",
                "1805, 1682-1691 (1)",
                "x'' (m + M) - m x'' cos^2 th = F + m L th'^2 sin th + L k sin th cos th (1805)",
                form!(Coupled, lagrange_x_subst_collected),
            ),
            Stage::printed(
                "lagrange.x_subst.factored",
                "1807-1812, 1682-1691 (1)",
                "x'' (m + M - m cos^2 th) = F + m L th'^2 sin th + L k sin th cos th (1807-1812)",
                form!(Coupled, lagrange_x_subst_factored),
            ),
            Stage::printed(
                "lagrange.explicit.cos2",
                "1814-1817, 1682-1691 (1)",
                "x'' = (...)/(m + M - m cos^2 th) (1814-1817), then th'' from (1)",
                form!(Explicit, lagrange_explicit_cos2),
            ),
            Stage::printed(
                "lagrange.explicit",
                "1819-1838 (3), 1682-1691 (1)",
                "\"Eqs. (1,3) above are the equations of motion\": x'' from (3), then th'' from (1)",
                form!(Explicit, lagrange_explicit),
            ),
            Stage::project(
                "project",
                "880-939, 964-973, 1010-1047 (geometry and figure labels)",
                "the suite's own Lagrangian from the Cartesian positions of block, bob and anchor",
                Form::energy(ProjectEnergy),
            ),
        ]
    }
}

/// Writes L and k into the chord spring: the anchor A and the bob site at (L, 0, 0) of their
/// bodies, the tendon's stiffness k and its zero free length.
fn chord_spring(m: &mut mujoco::Model, l: f64, k: f64) -> Result<(), HarnessError> {
    edit::site_pos(m, "A", [l, 0.0, 0.0])?;
    edit::site_pos(m, "bob", [l, 0.0, 0.0])?;
    edit::tendon_spring(m, "chord", k, 0.0)
}

/// The chord, signed as printed (884–887): `delta = 2 L sin(th/2)`.
fn delta<N: Num>(p: &Params<N>, th: N) -> N
where
    f64: Lit<N>,
{
    2.0 * p.L * (th / 2.0).sin()
}

/// Problem 1, part A, with alpha (the stray signs of the figure text aside, as decoded in the spec):
/// ```text
/// T + k delta cos(alpha) = m (L th'^2 - x'' sin th)            (1)  1055-1060  [bob, radial]
/// -k delta sin(alpha)    = m (L th'' + x'' cos th)             (2)  1063-1068  [bob, perpendicular]
/// F + T sin th + k delta sin(alpha) = M x''                    (3)  1072       [block, along the guide]
/// sin(alpha) = (L/delta) sin th                                (4)  1086-1090
/// cos(alpha) = (L/delta) (1 - cos th)                          (5)  1113-1118
/// delta = 2 L sin(th/2)                                             884-887
/// ```
/// The substituted forms at 1124–1138, 1149–1163 and 1174–1183 (`k delta ((L/delta)(1 - cos th))`
/// and so on) are (1)–(3) with (4), (5) inserted verbatim: the same operations as here. T is solved
/// from (1) and put into (3).
fn newton_coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, k) = (p.M, p.m, p.L, p.k);
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    let (xdd, thdd) = (qdd[0], qdd[1]);
    let d = delta(p, th);
    let sin_alpha = (l / d) * th.sin();
    let cos_alpha = (l / d) * (1.0 - th.cos());
    let t_rod = m * (l * thd.powi(2) - xdd * th.sin()) - k * d * cos_alpha; // (1)
    r[0] = f + t_rod * th.sin() + k * d * sin_alpha - mm * xdd; // (3)
    r[1] = -k * d * sin_alpha - m * (l * thdd + xdd * th.cos()); // (2)
}

/// ```text
/// T + k L (1 - cos th) = m (L th'^2 - x'' sin th)                                     (1A)  1139-1145
/// -k L sin th = m (L th'' + x'' cos th)                                               (2A)  1164-1170, 1236-1240
/// F + T sin th + k L sin th = M x''                                                   (3A)  1185
/// T = m (L th'^2 - x'' sin th) - k L (1 - cos th)                                           1192-1198
/// F + ( m (L th'^2 - x'' sin th) - k L (1 - cos th) ) sin th + k L sin th = M x''           1202-1214
/// ```
fn newton_coupled_a<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, k) = (p.M, p.m, p.L, p.k);
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    let (xdd, thdd) = (qdd[0], qdd[1]);
    let t_rod = m * (l * thd.powi(2) - xdd * th.sin()) - k * l * (1.0 - th.cos()); // 1192-1198
    r[0] = f + t_rod * th.sin() + k * l * th.sin() - mm * xdd; // 1202-1214
    r[1] = -k * l * th.sin() - m * (l * thdd + xdd * th.cos()); // (2A)
}

/// ```text
/// F + m L th'^2 sin th - m x'' sin^2 th - k L (1 - cos th) sin th + k L sin th = M x''     1216
/// m L th'' = -k L sin th - m x'' cos th                                                  1241
/// ```
fn newton_eliminated_expanded<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, k) = (p.M, p.m, p.L, p.k);
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    let (xdd, thdd) = (qdd[0], qdd[1]);
    r[0] =
        f + m * l * thd.powi(2) * th.sin() - m * xdd * th.sin().powi(2) - k * l * (1.0 - th.cos()) * th.sin() + k * l * th.sin() - mm * xdd;
    r[1] = m * l * thdd - (-k * l * th.sin() - m * xdd * th.cos());
}

/// ```text
/// F + m L th'^2 sin th - k L sin th + k L cos th sin th + k L sin th = M x'' + m x'' sin^2 th   1218
/// th'' = (-k L sin th - m x'' cos th) / (m L)                                                1243-1246
/// ```
fn newton_eliminated_collected<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, k) = (p.M, p.m, p.L, p.k);
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    let (xdd, thdd) = (qdd[0], qdd[1]);
    r[0] = f + m * l * thd.powi(2) * th.sin() - k * l * th.sin() + k * l * th.cos() * th.sin() + k * l * th.sin()
        - (mm * xdd + m * xdd * th.sin().powi(2));
    r[1] = thdd - (-k * l * th.sin() - m * xdd * th.cos()) / (m * l);
}

/// ```text
/// F + m L th'^2 sin th + k L cos th sin th = x'' (M + m sin^2 th)        1220-1224
/// th'' = -(k/m) sin th - (x''/L) cos th                                  (7)  1249-1259
/// ```
fn newton_eliminated_final<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, k) = (p.M, p.m, p.L, p.k);
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    let (xdd, thdd) = (qdd[0], qdd[1]);
    r[0] = f + m * l * thd.powi(2) * th.sin() + k * l * th.cos() * th.sin() - xdd * (mm + m * th.sin().powi(2));
    r[1] = thdd - (-(k / m) * th.sin() - (xdd / l) * th.cos());
}

/// `x'' = (F + m L th'^2 sin th + k L cos th sin th) / (M + m sin^2 th)`, (6) at 1228–1232 and part
/// B's (1) at 1270–1274.
fn eq6<N: Num>(p: &Params<N>, th: N, thd: N, f: N) -> N
where
    f64: Lit<N>,
{
    (f + p.m * p.L * thd.powi(2) * th.sin() + p.k * p.L * th.cos() * th.sin()) / (p.M + p.m * th.sin().powi(2))
}

/// ```text
/// x''  = (F + m L th'^2 sin th + k L cos th sin th) / (M + m sin^2 th)     (6)  1228-1232, (B 1) 1270-1274
/// th'' = -(k/m) sin th - (x''/L) cos th                                    (7)  1249-1259, (B 2) 1276-1285
/// ```
fn newton_explicit<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    qdd[0] = eq6(p, th, thd, f);
    qdd[1] = -(p.k / p.m) * th.sin() - (qdd[0] / p.L) * th.cos();
}

/// ```text
/// x''  = (F + m L th'^2 sin th + k L cos th sin th) / (M + m sin^2 th)                                (B 1)  1270-1274
/// th'' = -(k/m) sin th - (cos th / L) ( (F + m L th'^2 sin th + k L cos th sin th) / (M + m sin^2 th) )     1289-1303
/// ```
fn newton_explicit_decoupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let (m, l, k) = (p.m, p.L, p.k);
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    qdd[0] = eq6(p, th, thd, f);
    qdd[1] = -(k / m) * th.sin()
        - (th.cos() / l) * ((f + m * l * thd.powi(2) * th.sin() + k * l * th.cos() * th.sin()) / (p.M + m * th.sin().powi(2)));
}

/// Part B's state form (1304–1374). With the accelerations named, x3' = x'', x4' = th''
/// (1315–1324); in the original symbols (1327–1348) and in the state variables (1349–1374):
/// ```text
/// x1' = x3
/// x2' = x4
/// x3' = (F + m L x4^2 sin x2 + k L cos x2 sin x2) / (M + m sin^2 x2)
/// x4' = -(k/m) sin x2 - (cos x2 / L) ( (F + m L x4^2 sin x2 + k L cos x2 sin x2) / (M + m sin^2 x2) )
/// ```
/// (`x4^2` is the raw `mLx24`, exponent before subscript; th' = x4 in the form above it.)
fn newton_state<N: Num>(p: &Params<N>, _t: N, x: &[N], u: &[N], dx: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, k, f) = (p.M, p.m, p.L, p.k, u[0]);
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = (f + m * l * x[3].powi(2) * x[1].sin() + k * l * x[1].cos() * x[1].sin()) / (mm + m * x[1].sin().powi(2));
    dx[3] = -(k / m) * x[1].sin()
        - (x[1].cos() / l) * ((f + m * l * x[3].powi(2) * x[1].sin() + k * l * x[1].cos() * x[1].sin()) / (mm + m * x[1].sin().powi(2)));
}

/// ```text
/// T = 1/2 m ( [L th' + x' cos th]^2 + [x' sin th]^2 ) + 1/2 M x'^2      1411-1426
/// V = 1/2 k delta^2                                                    1444-1447
/// delta = 2 L sin(th/2)                                                1449-1450
/// Q_th = 0                                                             1579-1580
/// Q_x = F                                                              1714-1723
/// ```
struct LagrangeEnergy;

impl Energy for LagrangeEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let (th, xd, thd) = (q[1], qd[0], qd[1]);
        let perp = thd * p.L + xd * th.cos();
        let along = xd * th.sin();
        (perp * perp + along * along) * (0.5 * p.m) + xd * xd * (0.5 * p.M)
    }
    fn potential<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let d = (q[1] * 0.5).sin() * (2.0 * p.L);
        d * d * (0.5 * p.k)
    }
    fn generalized_force<N: Num>(&self, _p: &Params<N>, s: &At<N>, qf: &mut [N])
    where
        f64: Lit<N>,
    {
        qf[0] = s.u[0];
        qf[1] = N::from(0.0);
    }
}

/// ```text
/// T = 1/2 m (L^2 th'^2 + x'^2 + 2 L th' x' cos th) + 1/2 M x'^2                 1428-1440
/// V = 1/2 k (2 L sin(th/2))^2 = 2 k L^2 sin^2(th/2)                              1452-1469
/// Lag = T - V                                                                    1473-1491
/// Q_th = 0 ;  Q_x = F                                                            1579-1580, 1714-1723
/// ```
struct LagrangeEnergyExpanded;

impl Energy for LagrangeEnergyExpanded {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let (th, xd, thd) = (q[1], qd[0], qd[1]);
        (thd * thd * (p.L * p.L) + xd * xd + thd * xd * th.cos() * (2.0 * p.L)) * (0.5 * p.m) + xd * xd * (0.5 * p.M)
    }
    fn potential<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let s = (q[1] * 0.5).sin();
        s * s * (2.0 * p.k * p.L * p.L)
    }
    fn generalized_force<N: Num>(&self, _p: &Params<N>, s: &At<N>, qf: &mut [N])
    where
        f64: Lit<N>,
    {
        qf[0] = s.u[0];
        qf[1] = N::from(0.0);
    }
}

/// Lagrange's equations assembled from the printed partial derivatives:
/// ```text
/// dLag/dth'        = m (L^2 th' + L x' cos th)                                        1496-1504
/// dLag/dth         = 1/2 m (-2 L th' x' sin th) - 4 k L^2 sin(th/2) cos(th/2) 1/2      1507-1536
///                  = -m L th' x' sin th - 2 k L^2 sin(th/2) cos(th/2)                 1540-1548
/// d/dt dLag/dth'   = m (L^2 th'' + L x'' cos th - L x' (sin th) th')                  1551-1563
/// m (L^2 th'' + L x'' cos th - L x' (sin th) th') - (-m L th' x' sin th - 2 k L^2 sin(th/2) cos(th/2)) = 0   1595-1615
/// dLag/dx'         = m (x' + L th' cos th) + M x' ;   dLag/dx = 0                     1697-1712
/// d/dt dLag/dx'    = m (x'' + L th'' cos th - L th'^2 sin th) + M x''                 1727-1740
/// m (x'' + L th'' cos th - L th'^2 sin th) + M x'' = F                               1757-1762
/// ```
/// (1744–1755 labels the x equation's right side `Q_th`; 1757–1762 uses Q_x = F.)
fn lagrange_coupled<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, k) = (p.M, p.m, p.L, p.k);
    let (th, xd, thd, f) = (s.q[1], s.qd[0], s.qd[1], s.u[0]);
    let (xdd, thdd) = (qdd[0], qdd[1]);
    let (sh, ch) = ((th / 2.0).sin(), (th / 2.0).cos());
    let ddt_dl_dthd = m * (l * l * thdd + l * xdd * th.cos() - l * xd * th.sin() * thd);
    let dl_dth = -m * l * thd * xd * th.sin() - 2.0 * k * l * l * sh * ch;
    r[0] = m * (xdd + l * thdd * th.cos() - l * thd.powi(2) * th.sin()) + mm * xdd - f;
    r[1] = ddt_dl_dthd - dl_dth;
}

/// ```text
/// m L^2 th'' + m L x'' cos th - m L x' th' sin th + m L th' x' sin th + 2 k L^2 sin(th/2) cos(th/2) = 0   1617-1626
/// x'' (m + M) = F + m L th'^2 sin th - m L th'' cos th                                                   1766
/// ```
fn lagrange_coupled_expanded<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, k) = (p.M, p.m, p.L, p.k);
    let (th, xd, thd, f) = (s.q[1], s.qd[0], s.qd[1], s.u[0]);
    let (xdd, thdd) = (qdd[0], qdd[1]);
    let (sh, ch) = ((th / 2.0).sin(), (th / 2.0).cos());
    r[0] = xdd * (m + mm) - (f + m * l * thd.powi(2) * th.sin() - m * l * thdd * th.cos());
    r[1] =
        m * l * l * thdd + m * l * xdd * th.cos() - m * l * xd * thd * th.sin() + m * l * thd * xd * th.sin() + 2.0 * k * l * l * sh * ch;
}

/// `x'' = (F + m L th'^2 sin th - m L th'' cos th) / (m + M)`, (2) at 1768–1772.
fn eq2_residual<N: Num>(p: &Params<N>, s: &At<N>, xdd: N, thdd: N) -> N
where
    f64: Lit<N>,
{
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    xdd - (f + p.m * p.L * thd.powi(2) * th.sin() - p.m * p.L * thdd * th.cos()) / (p.m + p.M)
}

/// ```text
/// m L^2 th'' + m L x'' cos th + 2 k L^2 sin(th/2) cos(th/2) = 0          1628-1637
/// x'' = (F + m L th'^2 sin th - m L th'' cos th) / (m + M)               (2)  1768-1772
/// ```
fn lagrange_coupled_reduced<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (m, l, k) = (p.m, p.L, p.k);
    let th = s.q[1];
    let (xdd, thdd) = (qdd[0], qdd[1]);
    let (sh, ch) = ((th / 2.0).sin(), (th / 2.0).cos());
    r[0] = eq2_residual(p, s, xdd, thdd);
    r[1] = m * l * l * thdd + m * l * xdd * th.cos() + 2.0 * k * l * l * sh * ch;
}

/// ```text
/// th'' = -m L x'' cos th / (m L^2) - 2 k L^2 sin(th/2) cos(th/2) / (m L^2)     1640-1651
/// x''  = (F + m L th'^2 sin th - m L th'' cos th) / (m + M)                    (2)  1768-1772
/// ```
fn lagrange_coupled_solved<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (m, l, k) = (p.m, p.L, p.k);
    let th = s.q[1];
    let (xdd, thdd) = (qdd[0], qdd[1]);
    let (sh, ch) = ((th / 2.0).sin(), (th / 2.0).cos());
    r[0] = eq2_residual(p, s, xdd, thdd);
    r[1] = thdd - (-m * l * xdd * th.cos() / (m * l * l) - 2.0 * k * l * l * sh * ch / (m * l * l));
}

/// ```text
/// th'' = -( (x''/L) cos th + (k/m) 2 sin(th/2) cos(th/2) )                 1653-1675
/// x''  = (F + m L th'^2 sin th - m L th'' cos th) / (m + M)                (2)  1768-1772
/// ```
fn lagrange_coupled_grouped<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (m, l, k) = (p.m, p.L, p.k);
    let th = s.q[1];
    let (xdd, thdd) = (qdd[0], qdd[1]);
    let (sh, ch) = ((th / 2.0).sin(), (th / 2.0).cos());
    r[0] = eq2_residual(p, s, xdd, thdd);
    r[1] = thdd + ((xdd / l) * th.cos() + (k / m) * 2.0 * sh * ch);
}

/// `th'' = -(x''/L) cos th - (k/m) sin th`, (1) at 1682–1691 (after "2 sin θ/2 cos θ/2 = sin θ",
/// 1676–1680).
fn eq1<N: Num>(p: &Params<N>, th: N, xdd: N) -> N
where
    f64: Lit<N>,
{
    -(xdd / p.L) * th.cos() - (p.k / p.m) * th.sin()
}

/// ```text
/// th'' = -(x''/L) cos th - (k/m) sin th                                    (1)  1682-1691
/// x''  = (F + m L th'^2 sin th - m L th'' cos th) / (m + M)                (2)  1768-1772
/// ```
fn lagrange_coupled_final<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (xdd, thdd) = (qdd[0], qdd[1]);
    r[0] = eq2_residual(p, s, xdd, thdd);
    r[1] = thdd - eq1(p, s.q[1], xdd);
}

/// ```text
/// x'' = ( F + m L th'^2 sin th - m L ( -(x''/L) cos th - (k/m) sin th ) cos th ) / (m + M)    1777-1796
/// th'' = -(x''/L) cos th - (k/m) sin th                                                      (1)  1682-1691
/// ```
fn lagrange_x_subst_bracket<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, k) = (p.M, p.m, p.L, p.k);
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    let (xdd, thdd) = (qdd[0], qdd[1]);
    r[0] = xdd - (f + m * l * thd.powi(2) * th.sin() - m * l * (-(xdd / l) * th.cos() - (k / m) * th.sin()) * th.cos()) / (m + mm);
    r[1] = thdd - eq1(p, th, xdd);
}

/// ```text
/// x'' = (F + m L th'^2 sin th + m x'' cos^2 th + L k sin th cos th) / (m + M)      1800-1803
/// th'' = -(x''/L) cos th - (k/m) sin th                                           (1)  1682-1691
/// ```
fn lagrange_x_subst_expanded<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, k) = (p.M, p.m, p.L, p.k);
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    let (xdd, thdd) = (qdd[0], qdd[1]);
    r[0] = xdd - (f + m * l * thd.powi(2) * th.sin() + m * xdd * th.cos().powi(2) + l * k * th.sin() * th.cos()) / (m + mm);
    r[1] = thdd - eq1(p, th, xdd);
}

/// ```text
/// x'' (m + M) - m x'' cos^2 th = F + m L th'^2 sin th + L k sin th cos th        1805
/// th'' = -(x''/L) cos th - (k/m) sin th                                         (1)  1682-1691
/// ```
fn lagrange_x_subst_collected<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, k) = (p.M, p.m, p.L, p.k);
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    let (xdd, thdd) = (qdd[0], qdd[1]);
    r[0] = xdd * (m + mm) - m * xdd * th.cos().powi(2) - (f + m * l * thd.powi(2) * th.sin() + l * k * th.sin() * th.cos());
    r[1] = thdd - eq1(p, th, xdd);
}

/// ```text
/// x'' (m + M - m cos^2 th) = F + m L th'^2 sin th + L k sin th cos th            1807-1812
/// th'' = -(x''/L) cos th - (k/m) sin th                                         (1)  1682-1691
/// ```
fn lagrange_x_subst_factored<N: Num>(p: &Params<N>, s: &At<N>, qdd: &[N], r: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, k) = (p.M, p.m, p.L, p.k);
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    let (xdd, thdd) = (qdd[0], qdd[1]);
    r[0] = xdd * (m + mm - m * th.cos().powi(2)) - (f + m * l * thd.powi(2) * th.sin() + l * k * th.sin() * th.cos());
    r[1] = thdd - eq1(p, th, xdd);
}

/// ```text
/// x''  = (F + m L th'^2 sin th + L k sin th cos th) / (m + M - m cos^2 th)     1814-1817
/// th'' = -(x''/L) cos th - (k/m) sin th                                       (1)  1682-1691
/// ```
fn lagrange_explicit_cos2<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, k) = (p.M, p.m, p.L, p.k);
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    qdd[0] = (f + m * l * thd.powi(2) * th.sin() + l * k * th.sin() * th.cos()) / (m + mm - m * th.cos().powi(2));
    qdd[1] = eq1(p, th, qdd[0]);
}

/// ```text
/// m + M - m cos^2 th = m (1 - cos^2 th) + M = m (sin^2 th) + M                 1819-1830
/// x''  = (F + m L th'^2 sin th + L k sin th cos th) / (M + m sin^2 th)         (3)  1834-1838
/// th'' = -(x''/L) cos th - (k/m) sin th                                       (1)  1682-1691
/// ```
fn lagrange_explicit<N: Num>(p: &Params<N>, s: &At<N>, qdd: &mut [N])
where
    f64: Lit<N>,
{
    let (mm, m, l, k) = (p.M, p.m, p.L, p.k);
    let (th, thd, f) = (s.q[1], s.qd[1], s.u[0]);
    qdd[0] = (f + m * l * thd.powi(2) * th.sin() + l * k * th.sin() * th.cos()) / (mm + m * th.sin().powi(2));
    qdd[1] = eq1(p, th, qdd[0]);
}

/// The suite's derivation: in the plane frame (X from P toward A, Y along the guide) the block is at
/// (0, x), the bob at (L cos th, x + L sin th) and the anchor at (L, x). T is half of each mass
/// times the squared velocity of its position; V = 1/2 k |bob - A|^2 (zero free length) from the
/// positions; gravity is normal to the plane and does no work; F does virtual work F dx, so
/// Q = (F, 0). Lagrange's equations by the harness.
struct ProjectEnergy;

impl Energy for ProjectEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let th = q[1];
        let vx = -(th.sin() * qd[1] * p.L);
        let vy = qd[0] + th.cos() * qd[1] * p.L;
        qd[0] * qd[0] * (0.5 * p.M) + (vx * vx + vy * vy) * (0.5 * p.m)
    }
    fn potential<N: Num>(&self, p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let (x, th) = (q[0], q[1]);
        let dx = th.cos() * p.L - p.L;
        let dy = (x + th.sin() * p.L) - x;
        (dx * dx + dy * dy) * (0.5 * p.k)
    }
    fn generalized_force<N: Num>(&self, _p: &Params<N>, s: &At<N>, qf: &mut [N])
    where
        f64: Lit<N>,
    {
        qf[0] = s.u[0];
        qf[1] = N::from(0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: Params = Params { M: 2.6, m: 0.45, L: 0.65, k: 38.0 };

    #[test]
    fn printed_alpha_is_the_base_angle_of_the_isosceles_triangle() {
        // P-bob-A has two sides L and apex th at P, so alpha = (pi - th)/2: (4) and (5) must give
        // sin(alpha) = cos(th/2) and cos(alpha) = sin(th/2) for either sign of th.
        for th in [-2.9, -1.0, -0.2, 0.3, 1.7, 3.0] {
            let d = delta(&P, th);
            let (sin_alpha, cos_alpha) = ((P.L / d) * f64::sin(th), (P.L / d) * (1.0 - f64::cos(th)));
            assert!((sin_alpha - (th / 2.0).cos()).abs() < 1e-12 && (cos_alpha - (th / 2.0).sin()).abs() < 1e-12, "{th}");
        }
    }

    #[test]
    fn newton_and_lagrange_final_forms_give_the_same_accelerations() {
        let (q, qd, u) = ([0.1, 1.2], [0.4, -3.0], [1.5]);
        let s = At { t: 0.0, q: &q, qd: &qd, u: &u };
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        newton_explicit(&P, &s, &mut a);
        lagrange_explicit(&P, &s, &mut b);
        let mut r = [0.0; 2];
        newton_coupled(&P, &s, &a, &mut r);
        assert!((a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12 && r[0].abs() < 1e-12 && r[1].abs() < 1e-12);
    }
}
