//! `fin_p4_disk_rolling_around_post`: a uniform disk (M, R, thickness h) on a massless horizontal
//! axle of length L pivoted at point 0 on a vertical post, rolling without slip on level ground in
//! a circle about the post (final exam problem 4, parts (a)–(f), lines 2281–3330; spec
//! `fin_p4_disk_rolling_around_post.md`).
//!
//! Coordinates: psi, the axle's precession angle about world +z (axle along world +y at psi = 0),
//! w0 = psi'; phi, the disk's spin about the axle's +y, so phi' = -wdisk. Frame xyz rotates with
//! the axle: x = (cos psi, sin psi, 0), y = (-sin psi, cos psi, 0), z = (0, 0, 1). Rolling ties
//! phi to psi, leaving one DOF: the suite's state is (psi, psi').
//!
//! # What the notes print
//!
//! No equation of motion: for steady precession they print six quantities, (a) the inertia
//! matrices, (b) the no-slip relation, (c) the kinetic energy, (d) the angular momentum about 0,
//! (e) its rate of change and (f) the torque about 0, each in several forms (before and after
//! substituting (b)). Each printed form is a quantity stage ([`xval::model::quantity`]), transcribed as
//! printed beside its seed lines, evaluated at the engine's instantaneous state (w0 = the engine's
//! psi', wdisk = the engine's -phi' in the forms printed before (b); w0 only after it) and
//! compared with the engine's own reading:
//! - (a) `body_inertia` of `disk` rotated by `body_iquat` into the disk frame ([Icg]); the
//!   `mj_fullM` entries pitch–pitch, phi–phi, psi–psi (moments about x, y, z through 0, [I0]);
//! - (b) the engine's spin -phi' against the printed wdisk from the engine's psi';
//! - (c) `d->energy[1]` after `mj_forward`;
//! - (d) H0 = `subtreeangmom(disk)` + r × M v (`subtreecom`, `subtreelinvel`), r from 0, rotated
//!   into xyz with the instant's psi;
//! - (e), (f) in the steady runs only (constant w0, l. 2881): three engine readings of d/dt H0,
//!   (1) second-order finite differences of the world-frame H0 along the run (every output point,
//!   1 ms), rotated into xyz; (2) the `torque` sensor at 0 on `axle` (the moment the world exerts on
//!   the axle–disk assembly about 0, in xyz) plus the weight's moment about 0, r_cg × (0, 0, -M g);
//!   (3) the pitch hinge's `qfrc_bias` (the generalized force about x that gives zero pitch
//!   acceleration at the state) plus the weight's moment about x. The sensor's sign (MuJoCo
//!   documents force/torque sensors as pointing from the child toward the parent) was fixed once
//!   in a static configuration: [`tests::torque_sensor_sign_in_a_static_configuration`].
//!
//! # The MJCF
//!
//! As the spec's notes prescribe: body `axle` at 0 with hinge `psi` about world z (mass 1e-9 kg,
//! inertia 1e-12 kg m^2, a model fact); a massless intermediate body with the optional pitch hinge
//! about the axle's x at 0; body `disk` at (0, L, 0) with hinge `phi` about y, carrying a cylinder
//! geom (radius R, half-length h/2, axis y, mass M) from which MuJoCo computes the inertia (so M,
//! R, h live in the MJCF: [`System::configure_model`] checks the parameter set against them and
//! writes L and g). Rolling is the joint equality phi = a0 + c1 psi, c1 from `mj_jac` at the
//! contact point (0, L, -R) in the axle frame at the run's initial configuration (the ratio
//! phi'/psi' that zeroes its velocity), a0 = phi(0) - c1 psi(0). The pitch hinge is locked by a
//! second joint equality, pitch = 0 (the pivot holds the axle horizontal). That is a departure from
//! the spec, which uses the pitch hinge "only at single states, not in runs": one model serves
//! the runs and the single-state readings, and the lock's cost is measured (the `pitch` monitor
//! and the quantity tolerances). Both equalities: solimp d = 0.9999 (MuJoCo's largest), solref
//! time constant 2 x timestep (refsafe's least), critically damped.
//!
//! What the softness costs (the TOML's `why` texts): with d = 0.9999, Rc = (1 - d)/d · diagApprox,
//! diagApprox = dof_invweight0(phi) + dof_invweight0(psi) = 1/Iyg + 1/Iz0 = 3.718 (M^-1 is diagonal:
//! the disk's principal axes are the joint axes), A = J M^-1 J^T = c1^2/Iz0 + 1/Iyg = 4.904 with
//! J = [-c1, 1] on (psi, phi): eps = Rc/(A + Rc) = 7.6e-5. In the steady runs no constraint force
//! is needed (T does not depend on psi or phi: qacc = 0 is exact), so the rolling equality carries
//! only round-off. In `run_c` the torque's relative acceleration J a0 = -c1 tau/Iz0 <= 0.70 rad/s^2
//! drives the constraint's critically damped mode: a transient O(eps tc a_rel) ~ 1e-7 rad/s in the
//! spin and a settled violation eps tc^2 a_rel ~ 2e-10 rad. The pitch lock holds the gyroscopic
//! moment (up to M R L w0^2 / 2 = 18.4 N m in run_b, plus the weight's 28.4 N m): its own eps is
//! 1e-4 (A = diagApprox = 1/Ix0), a settled pitch of eps tc^2 a ~ 1e-8 rad.
//!
//! # What the notes get wrong (derived before the first run; the suite shows it)
//!
//! - (a), (b), (d) and (e) are right: I0 = Icg + M diag(L^2, 0, L^2), wdisk = (L/R) w0 (the contact
//!   point's velocity is (-R phi' - L psi', 0, 0) in xyz), H0 = I0 ω with ω = (0, -wdisk, w0) (0 is
//!   fixed; I0 is constant in xyz because the disk is symmetric about y), and d/dt H0 = ω0 z × H0
//!   = (w0 (M R^2/2) wdisk, 0, 0) = (M R L w0^2 / 2, 0, 0) in steady motion.
//! - (c): the first form (2494–2514) is König's theorem with the c.g. moment I3 = Izg and is
//!   right; the second (2516–2546) replaces I3 by the moment about 0, M (R^2/4 + h^2/12 + L^2),
//!   counting 1/2 M L^2 w0^2 twice; every later form carries that (2605:
//!   (M w0^2/24)(h^2 + 30 L^2 + 3 R^2), where the kinetic energy is (M w0^2/24)(h^2 + 18 L^2 + 3 R^2)).
//! - (f): the centripetal argument (3124–3136: tau = M L R w0^2, the centripetal force's moment
//!   about the contact height) and the transport theorem as applied (3176–3328: (e)'s rate added
//!   to ω × H0, which is that same rate) both give M R L w0^2, twice d/dt H0 = M R L w0^2 / 2.
//!
//! # What the suite finds (measured, `validate fin_p4`)
//!
//! As derived above, at every sample of every run for (a)–(d) and in the steady runs for (e), (f):
//! - agree: (a) all four forms (body_inertia to round-off, 3e-17; mj_fullM 7.7e-13 of Iz0, the
//!   massless bodies' 2e-12 kg m^2), (b) both (2.6e-10 rad/s in run_c, the rolling equality's
//!   velocity violation), (c) 2494 (2.3e-9 of T, the pitch lock's tilt), (d) all six forms (H0's x
//!   component is the lock's Ix0 pitch', 3.4e-6 N m s; |H0| 1.8e-10), (e) all three forms against all
//!   three readings (torque sensor 1.07e-3 of the rate in run_a, the lock's start-up leak, the
//!   derived bound; differences of H0 9.0e-4; pitch bias 2.7e-8), and both project variants;
//! - disagree at level Q: (c) 2516, 2552, 2585, 2605 by 0.64 of T (= 1/2 M L^2 w0^2 over T), and
//!   every form of (f) by 1.0 of the rate (M R L w0^2 against M R L w0^2 / 2), on every reading;
//! - the project EOM agrees on L1–L4 in every run (violation 2.1e-10 rad in run_c; L3 order 2.0, the
//!   softness's O(tc^2) in the positions; in the steady runs psi' stays within 1.2e-8 rad/s of its
//!   start and the spin within 2.5e-8 rad/s, the lock's coupling; the contact point's speed from
//!   mj_jac peaks at 1.2e-6 m/s, the lock's pitch' times the contact's distance from 0).
//!
//! The project variants: `energy.project` (T after (b), from the first form, which is right) and
//! `torque.project` (tau0 = (d/dt H0)_xyz + ω0 z × H0 with (d/dt H0)_xyz = 0 in steady motion),
//! and the 1-DOF equation of motion [`ProjectEnergy`] for the ladder.

use serde::Deserialize;
use std::sync::OnceLock;
use xval::EngineJoint;
use xval::EngineMap;
use xval::{At, Coord, Energy, Form, HarnessError, Input, JointKind, Layout, Lit, Num, Slot, Stage, StageKind, System};
use xval::{Comparison, QuantityStage, Window};

pub struct FinP4;
pub static SYSTEM: FinP4 = FinP4;

/// The rolling equality as the engine gives it: phi = a0 + c1 psi.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rolling {
    pub c1: f64,
    pub a0: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct Params<N = f64> {
    /// Disk mass [kg] (must match the MJCF's cylinder geom).
    pub M: N,
    /// Disk radius, also the height of 0 above the ground [m] (must match the MJCF).
    pub R: N,
    /// Disk thickness [m] (must match the MJCF: twice the cylinder's half-length).
    pub h: N,
    /// Axle length, 0 to the disk's c.g. [m].
    pub L: N,
    /// Gravitational acceleration [m/s^2] (not in the notes' quantities).
    pub g: N,
    /// psi(0) and phi(0) of the run that uses this set [rad]: they fix a0 = phi(0) - c1 psi(0).
    pub psi0: N,
    pub phi0: N,
    /// c1 and a0 as `configure_model` takes them from the engine (`mj_jac`).
    #[serde(skip)]
    pub rolling: OnceLock<Rolling>,
}

impl<N: Num> Params<N>
where
    f64: Lit<N>,
{
    /// The c.g. moments of a uniform solid disk: about a diameter (x, z) and the axle (y).
    fn icg(&self) -> (N, N) {
        (self.M * (3.0 * self.R * self.R + self.h * self.h) / 12.0, self.M * self.R * self.R / 2.0)
    }
}

impl Params {
    fn rolling(&self) -> Rolling {
        self.rolling.get().copied().unwrap_or(Rolling { c1: f64::NAN, a0: f64::NAN })
    }
}

static COORDS: [Coord; 1] = [Coord { name: "psi", joint: "psi", kind: JointKind::Hinge, unit: "rad", axis: [0.0, 0.0, 1.0] }];
/// The pitch hinge (locked at 0) and the spin, tied to psi by the rolling equality.
static EXTRA: [EngineJoint; 2] =
    [EngineJoint { joint: "pitch", kind: JointKind::Hinge }, EngineJoint { joint: "phi", kind: JointKind::Hinge }];
static STATE: [Slot; 2] = [Slot::Pos(0), Slot::Vel(0)];
static INPUTS: [Input; 1] = [Input { name: "tau_z", actuator: "tau_z" }];
static MONITORS: [&str; 4] = ["psi'", "phi'", "contact_speed", "pitch"];

/// The raw engine readings at each output point (see [`System::quantity_reading`]).
mod ch {
    pub const PSI: usize = 0;
    pub const PSI_D: usize = 1;
    pub const PHI_D: usize = 2;
    pub const PITCH: usize = 3;
    pub const T: usize = 4;
    /// H0 of the disk about 0, world axes (3).
    pub const H0W: usize = 5;
    /// Torque sensor at 0 in the site (xyz) frame (3).
    pub const SENSOR: usize = 8;
    pub const BIAS_PITCH: usize = 11;
    pub const M_PSI: usize = 12;
    pub const M_PITCH: usize = 13;
    pub const M_PHI: usize = 14;
    /// body_inertia in the disk body frame: xx, yy, zz, largest |off-diagonal| (4).
    pub const ICG: usize = 15;
    /// The disk's c.g., world (3).
    pub const COM: usize = 19;
    /// The contact point's velocity (mj_jac), xyz (3).
    pub const VC: usize = 22;
    pub const N: usize = 25;
}
static CHANNELS: [&str; ch::N] = [
    "psi",
    "psi'",
    "phi'",
    "pitch",
    "T",
    "H0w_x",
    "H0w_y",
    "H0w_z",
    "sensor_x",
    "sensor_y",
    "sensor_z",
    "bias_pitch",
    "M_psi_psi",
    "M_pitch_pitch",
    "M_phi_phi",
    "Icg_xx",
    "Icg_yy",
    "Icg_zz",
    "Icg_offdiag",
    "com_x",
    "com_y",
    "com_z",
    "vc_x",
    "vc_y",
    "vc_z",
];

/// World vector into xyz at precession angle psi.
fn to_xyz(psi: f64, v: [f64; 3]) -> [f64; 3] {
    let (s, c) = psi.sin_cos();
    [c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]]
}

fn cross<N: Num>(a: [N; 3], b: [N; 3]) -> [N; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn model_err(m: String) -> HarnessError {
    HarnessError::Model(m)
}

/// c1 from the engine: `mj_jac` of the contact point (0, L, -R) in the axle frame, attached to the
/// disk, at the configuration (psi0, pitch 0, phi0); the ratio phi'/psi' that zeroes its velocity.
fn rolling_from_engine(p: &Params, m: &mujoco::Model) -> Result<Rolling, HarnessError> {
    let j = |n: &str| m.joint_id(n).ok_or_else(|| model_err(format!("no joint `{n}` in the model")));
    let (psi, pitch, phi) = (j("psi")?, j("pitch")?, j("phi")?);
    let disk = m.body_id("disk").ok_or_else(|| model_err("no body `disk` in the model".into()))?;
    let mut d = mujoco::Data::new(m)?;
    d.qpos_mut()[m.jnt_qposadr(psi)] = p.psi0;
    d.qpos_mut()[m.jnt_qposadr(pitch)] = 0.0;
    d.qpos_mut()[m.jnt_qposadr(phi)] = p.phi0;
    d.qvel_mut().fill(0.0);
    d.forward()?;
    let nv = m.nv();
    let (mut jp, mut jr) = (vec![0.0; 3 * nv], vec![0.0; 3 * nv]);
    let (s, c) = p.psi0.sin_cos();
    // (0, L, -R) in the axle frame, world axes: L y_axle - R z.
    let point = [-s * p.L, c * p.L, -p.R];
    d.jac_point(disk, point, &mut jp, &mut jr)?;
    let (a, b) = (m.jnt_dofadr(psi), m.jnt_dofadr(phi));
    let col = |k: usize| [jp[k], jp[nv + k], jp[2 * nv + k]];
    let (jpsi, jphi) = (col(a), col(b));
    let dot = |u: [f64; 3], v: [f64; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    let c1 = -dot(jpsi, jphi) / dot(jphi, jphi);
    let res = norm([jpsi[0] + c1 * jphi[0], jpsi[1] + c1 * jphi[1], jpsi[2] + c1 * jphi[2]]);
    if !(c1.is_finite() && res <= 1e-9 * norm(jpsi).max(1e-300)) {
        return Err(model_err(format!("the contact point's velocity cannot be zeroed by the spin (c1 = {c1}, residual {res:e})")));
    }
    Ok(Rolling { c1, a0: p.phi0 - c1 * p.psi0 })
}

impl System for FinP4 {
    type Params = Params;
    const ID: &'static str = "fin_p4_disk_rolling_around_post";
    const TITLE: &'static str = "Disk on an axle pivoted at a post, rolling in a circle (final problem 4, steady precession quantities)";
    const LAYOUT: Layout =
        Layout::coords(&COORDS, &STATE).inputs(&INPUTS).extra_joints(&EXTRA).monitors(&MONITORS).quantity_channels(&CHANNELS);
    const POSITIVE: &'static [&'static str] = &["M", "R", "h", "L"];
    fn configure_model(&self, p: &Params, m: &mut mujoco::Model) -> Result<(), HarnessError> {
        let disk = m.body_id("disk").ok_or_else(|| model_err("no body `disk` in the model".into()))?;
        let geom = m.geom_id("disk").ok_or_else(|| model_err("no geom `disk` in the model".into()))?;
        // M, R, h define MuJoCo's own inertia (computed from the geom when the MJCF compiles), which
        // stage (a) compares with: they are checked here, not written.
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
        let size = m.geom_size()[geom];
        let mass = m.body_mass()[disk];
        if !(close(size[0], p.R) && close(2.0 * size[1], p.h) && close(mass, p.M)) {
            return Err(model_err(format!(
                "the parameter set gives M = {}, R = {}, h = {}, but the MJCF's disk has mass {mass}, radius {}, thickness {}: the disk's \
                 inertia is MuJoCo's own (from the cylinder geom), so M, R and h must be changed in the MJCF",
                p.M,
                p.R,
                p.h,
                size[0],
                2.0 * size[1]
            )));
        }
        m.body_pos_mut()[disk] = [0.0, p.L, 0.0];
        xval::edit::gravity(m, p.g);
        let r = rolling_from_engine(p, m)?;
        let e = m.equality_id("rolling").ok_or_else(|| model_err("no equality `rolling` in the model".into()))?;
        m.eq_data_mut()[e][..5].copy_from_slice(&[r.a0, r.c1, 0.0, 0.0, 0.0]);
        // Every rung computes the same c1 (same geometry); the first is kept.
        let _ = p.rolling.set(r);
        Ok(())
    }
    /// psi to its hinge, pitch at its lock (0), phi on the rolling equality at position and
    /// velocity level: phi = a0 + c1 psi, phi' = c1 psi'.
    fn to_engine(&self, p: &Params, map: &EngineMap, y: &[f64], qpos: &mut [f64], qvel: &mut [f64]) {
        let r = p.rolling();
        map.write_coords(y, qpos, qvel);
        qpos[map.extra_qpos[0]] = 0.0;
        qvel[map.extra_dof[0]] = 0.0;
        qpos[map.extra_qpos[1]] = r.a0 + r.c1 * y[0];
        qvel[map.extra_dof[1]] = r.c1 * y[1];
    }
    /// The rolling equality's violation phi - a0 - c1 psi [rad].
    fn violation(&self, p: &Params, map: &EngineMap, qpos: &[f64], _qvel: &[f64]) -> Option<f64> {
        let r = p.rolling();
        Some(qpos[map.extra_qpos[1]] - r.a0 - r.c1 * qpos[map.qpos[0]])
    }
    /// The rolling system's psi' and spin c1 psi'; its contact point is at rest and its pitch 0.
    fn monitor_hand(&self, p: &Params, y: &[f64], _qdd: &[f64], out: &mut [f64]) {
        out[0] = y[1];
        out[1] = p.rolling().c1 * y[1];
        out[2] = 0.0;
        out[3] = 0.0;
    }
    fn monitor_engine(&self, p: &Params, model: &mujoco::Model, data: &mujoco::Data, out: &mut [f64]) {
        let mut r = [0.0; ch::N];
        self.quantity_reading(p, model, data, &mut r);
        out[0] = r[ch::PSI_D];
        out[1] = r[ch::PHI_D];
        out[2] = norm([r[ch::VC], r[ch::VC + 1], r[ch::VC + 2]]);
        out[3] = r[ch::PITCH];
    }
    fn quantity_reading(&self, p: &Params, m: &mujoco::Model, d: &mujoco::Data, out: &mut [f64]) {
        out[..ch::N].fill(f64::NAN);
        let (Some(psi), Some(pitch), Some(phi), Some(disk)) =
            (m.joint_id("psi"), m.joint_id("pitch"), m.joint_id("phi"), m.body_id("disk"))
        else {
            return;
        };
        let (qpsi, dpsi, dpitch, dphi) = (m.jnt_qposadr(psi), m.jnt_dofadr(psi), m.jnt_dofadr(pitch), m.jnt_dofadr(phi));
        let psi_v = d.qpos()[qpsi];
        out[ch::PSI] = psi_v;
        out[ch::PSI_D] = d.qvel()[dpsi];
        out[ch::PHI_D] = d.qvel()[dphi];
        out[ch::PITCH] = d.qpos()[m.jnt_qposadr(pitch)];
        out[ch::T] = d.energy()[1];
        let sensor = |name: &str| m.sensor_id(name).map(|s| m.sensor_adr(s));
        let sd = d.sensordata();
        let v3 = |a: usize| [sd[a], sd[a + 1], sd[a + 2]];
        if let (Some(l), Some(c), Some(v)) = (sensor("disk_angmom"), sensor("disk_com"), sensor("disk_linvel")) {
            let (lcg, com, vel) = (v3(l), v3(c), v3(v));
            let mv = [p.M * vel[0], p.M * vel[1], p.M * vel[2]];
            let rxmv = cross(com, mv);
            for i in 0..3 {
                out[ch::H0W + i] = lcg[i] + rxmv[i];
                out[ch::COM + i] = com[i];
            }
        }
        if let Some(t) = sensor("post_torque") {
            out[ch::SENSOR..ch::SENSOR + 3].copy_from_slice(&v3(t));
        }
        out[ch::BIAS_PITCH] = d.qfrc_bias()[dpitch];
        let nv = m.nv();
        if nv <= 8 {
            let mut full = [0.0; 64];
            if d.full_inertia(&mut full[..nv * nv]).is_ok() {
                out[ch::M_PSI] = full[dpsi * nv + dpsi];
                out[ch::M_PITCH] = full[dpitch * nv + dpitch];
                out[ch::M_PHI] = full[dphi * nv + dphi];
            }
            // The contact point (0, L, -R) in the axle frame, attached to the disk.
            let (s, c) = psi_v.sin_cos();
            let point = [-s * p.L, c * p.L, -p.R];
            let (mut jp, mut jr) = ([0.0; 24], [0.0; 24]);
            if d.jac_point(disk, point, &mut jp[..3 * nv], &mut jr[..3 * nv]).is_ok() {
                let mut v = [0.0; 3];
                for (i, vi) in v.iter_mut().enumerate() {
                    *vi = (0..nv).map(|k| jp[i * nv + k] * d.qvel()[k]).sum();
                }
                out[ch::VC..ch::VC + 3].copy_from_slice(&to_xyz(psi_v, v));
            }
        }
        // body_inertia in the disk body frame: R diag(I) R^T with R from body_iquat.
        let q = m.body_iquat()[disk];
        let di = m.body_inertia()[disk];
        let rot = quat_to_mat(q);
        let mut i_b = [[0.0; 3]; 3];
        for (a, row) in i_b.iter_mut().enumerate() {
            for (b, e) in row.iter_mut().enumerate() {
                *e = (0..3).map(|k| rot[a][k] * di[k] * rot[b][k]).sum();
            }
        }
        out[ch::ICG] = i_b[0][0];
        out[ch::ICG + 1] = i_b[1][1];
        out[ch::ICG + 2] = i_b[2][2];
        out[ch::ICG + 3] = i_b[0][1].abs().max(i_b[0][2].abs()).max(i_b[1][2].abs());
    }
    fn stages(&self) -> Vec<Stage<Params>> {
        vec![Stage::project(
            "project",
            "2447-2476 (rolling), 2625-2627 (0 fixed, axle massless)",
            "the suite's 1-DOF Lagrangian of the rolling disk in (psi, psi') with tau_z (the notes derive no equation of motion)",
            Form::energy(ProjectEnergy),
        )]
    }
    fn quantities(&self) -> Vec<QuantityStage<Params>> {
        use StageKind::{Project as P, Quantity as Q};
        let st = |name, kind, seed_lines, note, comparisons, eval| QuantityStage {
            name,
            kind,
            seed_lines,
            note,
            comparisons,
            eval,
            record: None,
            derivation: Default::default(),
        };
        vec![
            st("inertia.cg", Q, "2311-2349", "[Icg] = diag(I1, I2, I3) \"from tables\"", &CMP_ICG, q_icg).terms(q_icg),
            st("inertia.0.parallel_axes", Q, "2351-2367", "[I0] = [Icg] + M diag(L^2, 0, L^2)", &CMP_I0, q_i0_parallel)
                .terms(q_i0_parallel),
            st("inertia.0.substituted", Q, "2369-2400", "[I0] with [Icg]'s entries written out", &CMP_I0, q_i0_substituted)
                .terms(q_i0_substituted),
            st(
                "inertia.0",
                Q,
                "2402-2445",
                "[I0] = diag(M (R^2/4 + h^2/12 + L^2), M R^2/2, M (R^2/4 + h^2/12 + L^2))",
                &CMP_I0,
                q_i0_final,
            )
            .terms(q_i0_final),
            st("kinematics.no_slip", Q, "2462-2467", "R wdisk = L w0", &CMP_SPIN, q_no_slip).terms(q_no_slip),
            st("kinematics.ratio", Q, "2469-2475", "wdisk = (L/R) w0", &CMP_SPIN, q_ratio).terms(q_ratio),
            st("energy.2494", Q, "2479-2514", "T = 1/2 M (L w0)^2 + 1/2 I2 wdisk^2 + 1/2 I3 w0^2", &CMP_T, q_t_2494).terms(q_t_2494),
            st(
                "energy.2516",
                Q,
                "2516-2546",
                "T = 1/2 M L^2 w0^2 + 1/2 (M R^2/2) wdisk^2 + 1/2 M (R^2/4 + h^2/12 + L^2) w0^2",
                &CMP_T,
                q_t_2516,
            )
            .terms(q_t_2516),
            st("energy.2552", Q, "2548-2583", "T with wdisk = (L/R) w0", &CMP_T_NS, q_t_2552).terms(q_t_2552),
            st(
                "energy.2585",
                Q,
                "2585-2603",
                "T = h^2 M w0^2/24 + M L^2 w0^2 + 1/8 M R^2 w0^2 + L^2 M R^2 w0^2/(4 R^2)",
                &CMP_T_NS,
                q_t_2585,
            )
            .terms(q_t_2585),
            st("energy.2605", Q, "2605-2615", "T = (M w0^2/24)(h^2 + 30 L^2 + 3 R^2)", &CMP_T_NS, q_t_2605).terms(q_t_2605),
            st(
                "energy.project",
                P,
                "2494-2514, 2548-2550",
                "the first form with wdisk = (L/R) w0: T = (M w0^2/24)(h^2 + 18 L^2 + 3 R^2)",
                &CMP_T_NS,
                q_t_project,
            )
            .terms(q_t_project),
            st(
                "angular_momentum.2631",
                Q,
                "2617-2692",
                "H0 = I0 ω = (0, -(M R^2/2) wdisk, M (R^2/4 + h^2/12 + L^2) w0)",
                &CMP_H0,
                q_h0_2631,
            )
            .terms(q_h0_2631),
            st(
                "angular_momentum.2694",
                Q,
                "2694-2717",
                "H0 = 0 i - ((M R^2/2) wdisk) j + M (R^2/4 + h^2/12 + L^2) w0 k",
                &CMP_H0,
                q_h0_2694,
            )
            .terms(q_h0_2694),
            st(
                "angular_momentum.2719",
                Q,
                "2719-2748",
                "|H0| = sqrt(((M R^2/2) wdisk)^2 + (M (R^2/4 + h^2/12 + L^2) w0)^2)",
                &CMP_H0_NORM,
                q_h0n_2719,
            )
            .terms(q_h0n_2719),
            st("angular_momentum.2754", Q, "2749-2784", "|H0| with wdisk = (L/R) w0", &CMP_H0_NORM_NS, q_h0n_2754).terms(q_h0n_2754),
            st(
                "angular_momentum.2785",
                Q,
                "2785-2807",
                "|H0| = sqrt(M^2 R^2 L^2 w0^2/4 + M^2 (R^2/4 + h^2/12 + L^2)^2 w0^2)",
                &CMP_H0_NORM_NS,
                q_h0n_2785,
            )
            .terms(q_h0n_2785),
            st(
                "angular_momentum.2809",
                Q,
                "2809-2827",
                "|H0| = M w0 sqrt(R^2 L^2/4 + (R^2/4 + h^2/12 + L^2)^2)",
                &CMP_H0_NORM_NS,
                q_h0n_2809,
            )
            .terms(q_h0n_2809),
            st("rate_of_change.2964", Q, "2879-2975", "DeltaH0/Deltat = Hy w0 i, Hy = (M R^2/2) wdisk", &CMP_RATE, q_rate_2964)
                .terms(q_rate_2964),
            st("rate_of_change.2980", Q, "2977-3011", "= ((M R^2/2 wdisk) w0, 0, 0)", &CMP_RATE, q_rate_2980).terms(q_rate_2980),
            st("rate_of_change.3056", Q, "3052-3099", "= ((M R/2) L w0^2, 0, 0)", &CMP_RATE, q_rate_3056).terms(q_rate_3056),
            st(
                "torque.centripetal",
                Q,
                "3115-3136",
                "F = M L w0^2 with moment arm R: tau = M L R w0^2 (magnitude)",
                &CMP_RATE_NORM,
                q_tau_centripetal,
            )
            .terms(q_tau_centripetal),
            st("torque.transport.3194", Q, "3170-3226", "tau0 = ((M R/2) L w0^2, 0, 0) + ω × H0 (the determinant)", &CMP_RATE, q_tau_3194)
                .terms(q_tau_3194),
            st("torque.transport.3227", Q, "3227-3250", "= ((M R/2) L w0^2, 0, 0) + (w0 (M R^2/2) wdisk, 0, 0)", &CMP_RATE, q_tau_3227)
                .terms(q_tau_3227),
            st("torque.transport.3257", Q, "3252-3283", "= ((M R/2) L w0^2, 0, 0) + (w0 (M R^2/2)(L/R) w0, 0, 0)", &CMP_RATE, q_tau_3257)
                .terms(q_tau_3257),
            st("torque.transport.3284", Q, "3284-3306", "= ((M R/2) L w0^2, 0, 0) + ((M R/2) L w0^2, 0, 0)", &CMP_RATE, q_tau_3284)
                .terms(q_tau_3284),
            st("torque.transport.3308", Q, "3308-3318", "= (M R L w0^2, 0, 0)", &CMP_RATE, q_tau_3308).terms(q_tau_3308),
            st("torque.transport.3320", Q, "3320-3323", "tau0 = M R L w0^2 i + 0 j + 0 k", &CMP_RATE, q_tau_3320).terms(q_tau_3320),
            st("torque.magnitude.3325", Q, "3325-3330", "tau = M R L w0^2 (magnitude)", &CMP_RATE_NORM, q_tau_3325).terms(q_tau_3325),
            st(
                "torque.project",
                P,
                "3176-3192",
                "tau0 = (d/dt H0)_xyz + ω0 z × H0 with (d/dt H0)_xyz = 0 in steady motion",
                &CMP_RATE,
                q_tau_project,
            )
            .terms(q_tau_project),
        ]
    }
}

fn quat_to_mat(q: [f64; 4]) -> [[f64; 3]; 3] {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let (w, x, y, z) = (q[0] / n, q[1] / n, q[2] / n, q[3] / n);
    [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ]
}

// ---- comparisons --------------------------------------------------------------------------

static XYZ: [&str; 3] = ["x", "y", "z"];
static CMP_ICG: [Comparison; 1] =
    [Comparison { name: "body_inertia", unit: "kg m^2", tolerance: "inertia_cg", components: &["xx", "yy", "zz", "offdiag"] }];
static CMP_I0: [Comparison; 1] = [Comparison { name: "fullM", unit: "kg m^2", tolerance: "inertia_0", components: &XYZ }];
static CMP_SPIN: [Comparison; 1] = [Comparison { name: "spin", unit: "rad/s", tolerance: "no_slip", components: &["wdisk"] }];
static CMP_T: [Comparison; 1] = [Comparison { name: "mj_energy", unit: "J", tolerance: "energy", components: &["T"] }];
static CMP_T_NS: [Comparison; 1] = [Comparison { name: "mj_energy", unit: "J", tolerance: "energy_no_slip", components: &["T"] }];
static CMP_H0: [Comparison; 1] = [Comparison { name: "subtree", unit: "kg m^2/s", tolerance: "h0", components: &XYZ }];
static CMP_H0_NORM: [Comparison; 1] = [Comparison { name: "subtree", unit: "kg m^2/s", tolerance: "h0_norm", components: &["norm"] }];
static CMP_H0_NORM_NS: [Comparison; 1] = [Comparison { name: "subtree", unit: "kg m^2/s", tolerance: "h0_no_slip", components: &["norm"] }];
static CMP_RATE: [Comparison; 3] = [
    Comparison { name: "fd_H0", unit: "N m", tolerance: "rate_fd", components: &XYZ },
    Comparison { name: "torque_sensor", unit: "N m", tolerance: "rate_sensor", components: &XYZ },
    Comparison { name: "pitch_bias", unit: "N m", tolerance: "rate_bias", components: &["x"] },
];
static CMP_RATE_NORM: [Comparison; 3] = [
    Comparison { name: "fd_H0", unit: "N m", tolerance: "rate_fd", components: &["norm"] },
    Comparison { name: "torque_sensor", unit: "N m", tolerance: "rate_sensor", components: &["norm"] },
    Comparison { name: "pitch_bias", unit: "N m", tolerance: "rate_bias", components: &["norm"] },
];

/// The engine's instantaneous state as the printed forms use it.
struct Now<N> {
    w0: N,
    wdisk: N,
}

/// The readings as the formula's numbers ([`Window::get`]: named leaves when recorded).
fn now<N: Num>(w: &Window) -> Now<N> {
    Now { w0: w.get(ch::PSI_D), wdisk: -w.get::<N>(ch::PHI_D) }
}

/// The engine's three readings of d/dt H0 in xyz: finite differences of H0 (world) rotated, the
/// torque sensor plus the weight's moment, the pitch bias plus the weight's moment about x.
fn engine_rate<N: Num>(p: &Params<N>, w: &Window) -> ([f64; 3], [f64; 3], f64) {
    let r = w.cur();
    let psi = r[ch::PSI];
    let fd = to_xyz(psi, [w.derivative(ch::H0W), w.derivative(ch::H0W + 1), w.derivative(ch::H0W + 2)]);
    let com = to_xyz(psi, [r[ch::COM], r[ch::COM + 1], r[ch::COM + 2]]);
    let weight = cross(com, [0.0, 0.0, -p.M.value() * p.g.value()]);
    let s = [r[ch::SENSOR], r[ch::SENSOR + 1], r[ch::SENSOR + 2]];
    let sensor = [TORQUE_SENSOR_SIGN * s[0] + weight[0], TORQUE_SENSOR_SIGN * s[1] + weight[1], TORQUE_SENSOR_SIGN * s[2] + weight[2]];
    let bias = r[ch::BIAS_PITCH] + weight[0];
    (fd, sensor, bias)
}

/// MuJoCo 2.2.2's torque sensor at 0 on `axle` reads the moment the world exerts on the axle-disk
/// assembly (cfrc_int of `axle`, in the site frame), as measured once in a static configuration
/// ([`tests::torque_sensor_sign_in_a_static_configuration`]: +M g L about x at rest).
const TORQUE_SENSOR_SIGN: f64 = 1.0;

fn write_rate<N: Num>(p: &Params<N>, w: &Window, printed: [N; 3], a: &mut [N], b: &mut [f64]) {
    let (fd, sensor, bias) = engine_rate(p, w);
    a[..3].copy_from_slice(&printed);
    b[..3].copy_from_slice(&fd);
    a[3..6].copy_from_slice(&printed);
    b[3..6].copy_from_slice(&sensor);
    a[6] = printed[0];
    b[6] = bias;
}

fn write_rate_norm<N: Num>(p: &Params<N>, w: &Window, printed: N, a: &mut [N], b: &mut [f64]) {
    let (fd, sensor, bias) = engine_rate(p, w);
    a[..3].fill(printed);
    b[0] = norm(fd);
    b[1] = norm(sensor);
    // The bias gives the moment about x alone (the others vanish in steady motion, as the
    // sensor's and the differences' y, z components show).
    b[2] = bias.abs();
}

fn h0_engine(w: &Window) -> [f64; 3] {
    let r = w.cur();
    to_xyz(r[ch::PSI], [r[ch::H0W], r[ch::H0W + 1], r[ch::H0W + 2]])
}

// ---- (a) inertia ----------------------------------------------------------------------------

/// l. 2314–2349: `[Icg] = diag(I1, I2, I3) = diag( 1/12*M*(3*R^2 + h^2) , M*R^2/2 , 1/12*M*(3*R^2 + h^2) )`
fn printed_icg<N: Num>(p: &Params<N>) -> [N; 3]
where
    f64: Lit<N>,
{
    let (m, r, h) = (p.M, p.R, p.h);
    [TWELFTH * m * (3.0 * r * r + h * h), m * r * r / 2.0, TWELFTH * m * (3.0 * r * r + h * h)]
}

/// `1/12` and `1/8` as printed, hoisted: in a form over `Num`, `1.0 / 12.0 * m` would read the
/// literals as numbers of the form's type.
const TWELFTH: f64 = 1.0 / 12.0;
const EIGHTH: f64 = 1.0 / 8.0;

fn q_icg<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let i = printed_icg(p);
    a[..3].copy_from_slice(&i);
    a[3] = N::from(0.0);
    b[..4].copy_from_slice(&w.cur()[ch::ICG..ch::ICG + 4]);
}

fn i0_engine(w: &Window, b: &mut [f64]) {
    let r = w.cur();
    b[0] = r[ch::M_PITCH];
    b[1] = r[ch::M_PHI];
    b[2] = r[ch::M_PSI];
}

/// l. 2354–2367: `[I0] = [Icg] + M*diag( L^2, 0, L^2 )`
fn q_i0_parallel<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let icg = printed_icg(p);
    let l2 = p.L * p.L;
    let shift = [p.M * l2, N::from(0.0), p.M * l2];
    for i in 0..3 {
        a[i] = icg[i] + shift[i];
    }
    i0_engine(w, b);
}

/// l. 2369–2400: `= diag( 1/12*M*(3*R^2 + h^2) , M*R^2/2 , 1/12*M*(3*R^2 + h^2) ) + diag( M*L^2, 0, M*L^2 )`
fn q_i0_substituted<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let (m, r, h, l) = (p.M, p.R, p.h, p.L);
    a[0] = TWELFTH * m * (3.0 * r * r + h * h) + m * l * l;
    a[1] = m * r * r / 2.0 + 0.0;
    a[2] = TWELFTH * m * (3.0 * r * r + h * h) + m * l * l;
    i0_engine(w, b);
}

/// l. 2402–2445: `[I0] = diag(Ix, Iy, Iz) = diag( M*(R^2/4 + h^2/12 + L^2) , M*R^2/2 , M*(R^2/4 + h^2/12 + L^2) )`
fn q_i0_final<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let (m, r, h, l) = (p.M, p.R, p.h, p.L);
    a[0] = m * (r * r / 4.0 + h * h / 12.0 + l * l);
    a[1] = m * r * r / 2.0;
    a[2] = m * (r * r / 4.0 + h * h / 12.0 + l * l);
    i0_engine(w, b);
}

// ---- (b) kinematics -------------------------------------------------------------------------

/// l. 2467: `R*wdisk = L*w0`, solved for wdisk at the engine's w0.
fn q_no_slip<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let n = now::<N>(w);
    a[0] = p.L * n.w0 / p.R;
    b[0] = now::<f64>(w).wdisk;
}

/// l. 2469–2475: `wdisk = (L/R)*w0`
fn q_ratio<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let n = now::<N>(w);
    a[0] = (p.L / p.R) * n.w0;
    b[0] = now::<f64>(w).wdisk;
}

// ---- (c) kinetic energy ---------------------------------------------------------------------

fn t_engine(w: &Window) -> f64 {
    w.cur()[ch::T]
}

/// l. 2494–2514: `T = 1/2*M*(L*w0)^2 + 1/2*I2*wdisk^2 + 1/2*I3*w0^2` (I2, I3 the c.g. moments of [Icg]).
fn q_t_2494<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let Now { w0, wdisk } = now::<N>(w);
    let [_, i2, i3] = printed_icg(p);
    a[0] = 0.5 * p.M * (p.L * w0).powi(2) + 0.5 * i2 * wdisk * wdisk + 0.5 * i3 * w0 * w0;
    b[0] = t_engine(w);
}

/// l. 2516–2546: `= 1/2*M*L^2*w0^2 + 1/2*(M*R^2/2)*wdisk^2 + 1/2*M*( R^2/4 + h^2/12 + L^2 )*w0^2`
fn q_t_2516<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let Now { w0, wdisk } = now::<N>(w);
    let (m, r, h, l) = (p.M, p.R, p.h, p.L);
    a[0] = 0.5 * m * l * l * w0 * w0 + 0.5 * (m * r * r / 2.0) * wdisk * wdisk + 0.5 * m * (r * r / 4.0 + h * h / 12.0 + l * l) * w0 * w0;
    b[0] = t_engine(w);
}

/// l. 2552–2583: `T = 1/2*M*L^2*w0^2 + (M*R^2/4)*(L^2/R^2)*w0^2 + 1/2*M*( R^2/4 + h^2/12 + L^2 )*w0^2`
fn q_t_2552<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let w0 = now::<N>(w).w0;
    let (m, r, h, l) = (p.M, p.R, p.h, p.L);
    a[0] = 0.5 * m * l * l * w0 * w0
        + (m * r * r / 4.0) * (l * l / (r * r)) * w0 * w0
        + 0.5 * m * (r * r / 4.0 + h * h / 12.0 + l * l) * w0 * w0;
    b[0] = t_engine(w);
}

/// l. 2585–2603: `= h^2*M*w0^2/24 + M*L^2*w0^2 + 1/8*M*R^2*w0^2 + L^2*M*R^2*w0^2/(4*R^2)`
fn q_t_2585<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let w0 = now::<N>(w).w0;
    let (m, r, h, l) = (p.M, p.R, p.h, p.L);
    a[0] = h * h * m * w0 * w0 / 24.0 + m * l * l * w0 * w0 + EIGHTH * m * r * r * w0 * w0 + l * l * m * r * r * w0 * w0 / (4.0 * r * r);
    b[0] = t_engine(w);
}

/// l. 2605–2615: `T = (M*w0^2/24)*( h^2 + 30*L^2 + 3*R^2 )`
fn q_t_2605<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let w0 = now::<N>(w).w0;
    let (m, r, h, l) = (p.M, p.R, p.h, p.L);
    a[0] = (m * w0 * w0 / 24.0) * (h * h + 30.0 * l * l + 3.0 * r * r);
    b[0] = t_engine(w);
}

/// The project's T after (b): the first printed form (2494, König: the c.g.'s translation at
/// L w0 plus the rotation about the c.g. with the c.g. moments I2 = M R^2/2, I3 = M (R^2/4 +
/// h^2/12)) with wdisk = (L/R) w0: 1/2 M L^2 w0^2 + 1/4 M L^2 w0^2 + 1/2 M (R^2/4 + h^2/12) w0^2
/// = (M w0^2/24)(h^2 + 18 L^2 + 3 R^2). Equivalently 1/2 ω·I0 ω about the fixed point 0.
fn q_t_project<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let w0 = now::<N>(w).w0;
    let (m, r, h, l) = (p.M, p.R, p.h, p.L);
    a[0] = (m * w0 * w0 / 24.0) * (h * h + 18.0 * l * l + 3.0 * r * r);
    b[0] = t_engine(w);
}

// ---- (d) angular momentum about 0 ----------------------------------------------------------

/// l. 2631–2692: `H0 = diag( M*(R^2/4 + h^2/12 + L^2) , M*R^2/2 , M*(R^2/4 + h^2/12 + L^2) ) * (0, -wdisk, w0)
/// = ( 0 , -(M*R^2/2)*wdisk , M*(R^2/4 + h^2/12 + L^2)*w0 )`
fn q_h0_2631<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let Now { w0, wdisk } = now::<N>(w);
    let (m, r, h, l) = (p.M, p.R, p.h, p.L);
    let i0 = [m * (r * r / 4.0 + h * h / 12.0 + l * l), m * r * r / 2.0, m * (r * r / 4.0 + h * h / 12.0 + l * l)];
    let om = [N::from(0.0), -wdisk, w0];
    for i in 0..3 {
        a[i] = i0[i] * om[i];
    }
    b[..3].copy_from_slice(&h0_engine(w));
}

/// l. 2694–2717: `H0 = 0 i - ( (M*R^2/2)*wdisk ) j + M*( R^2/4 + h^2/12 + L^2 )*w0 k`
fn q_h0_2694<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let Now { w0, wdisk } = now::<N>(w);
    let (m, r, h, l) = (p.M, p.R, p.h, p.L);
    a[0] = N::from(0.0);
    a[1] = -((m * r * r / 2.0) * wdisk);
    a[2] = m * (r * r / 4.0 + h * h / 12.0 + l * l) * w0;
    b[..3].copy_from_slice(&h0_engine(w));
}

fn h0n_engine(w: &Window) -> f64 {
    norm(h0_engine(w))
}

/// l. 2719–2748: `|H0| = sqrt( ( (M*R^2/2)*wdisk )^2 + ( M*(R^2/4 + h^2/12 + L^2)*w0 )^2 )`
fn q_h0n_2719<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let Now { w0, wdisk } = now::<N>(w);
    let (m, r, h, l) = (p.M, p.R, p.h, p.L);
    a[0] = (((m * r * r / 2.0) * wdisk).powi(2) + (m * (r * r / 4.0 + h * h / 12.0 + l * l) * w0).powi(2)).sqrt();
    b[0] = h0n_engine(w);
}

/// l. 2754–2784: `|H0| = sqrt( ( (M*R^2/2)*(L/R)*w0 )^2 + ( M*(R^2/4 + h^2/12 + L^2)*w0 )^2 )`
fn q_h0n_2754<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let w0 = now::<N>(w).w0;
    let (m, r, h, l) = (p.M, p.R, p.h, p.L);
    a[0] = (((m * r * r / 2.0) * (l / r) * w0).powi(2) + (m * (r * r / 4.0 + h * h / 12.0 + l * l) * w0).powi(2)).sqrt();
    b[0] = h0n_engine(w);
}

/// l. 2785–2807: `|H0| = sqrt( M^2*R^2*L^2*w0^2/4 + M^2*( R^2/4 + h^2/12 + L^2 )^2*w0^2 )`
fn q_h0n_2785<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let w0 = now::<N>(w).w0;
    let (m, r, h, l) = (p.M, p.R, p.h, p.L);
    a[0] = (m * m * r * r * l * l * w0 * w0 / 4.0 + m * m * (r * r / 4.0 + h * h / 12.0 + l * l).powi(2) * w0 * w0).sqrt();
    b[0] = h0n_engine(w);
}

/// l. 2809–2827: `= M*w0*sqrt( R^2*L^2/4 + ( R^2/4 + h^2/12 + L^2 )^2 )`
fn q_h0n_2809<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let w0 = now::<N>(w).w0;
    let (m, r, h, l) = (p.M, p.R, p.h, p.L);
    a[0] = m * w0 * (r * r * l * l / 4.0 + (r * r / 4.0 + h * h / 12.0 + l * l).powi(2)).sqrt();
    b[0] = h0n_engine(w);
}

// ---- (e) rate of change of H0 (steady runs) -------------------------------------------------

/// l. 2964–2969 with 2971–2975: `DeltaH0/Deltat = Hy*w0 i`, `Hy = (M*R^2/2)*wdisk`.
fn q_rate_2964<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let Now { w0, wdisk } = now::<N>(w);
    let hy = (p.M * p.R * p.R / 2.0) * wdisk;
    write_rate(p, w, [hy * w0, N::from(0.0), N::from(0.0)], a, b);
}

/// l. 2980–3011: `H0 = ( Hy*w0, 0, 0 ) = ( (M*R^2/2*wdisk)*w0, 0, 0 )`
fn q_rate_2980<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let Now { w0, wdisk } = now::<N>(w);
    write_rate(p, w, [(p.M * p.R * p.R / 2.0 * wdisk) * w0, N::from(0.0), N::from(0.0)], a, b);
}

/// l. 3056–3099: `= ( (M*R^2/2*(L/R)*w0)*w0, 0, 0 ) = ( (M*R/2)*L*w0^2, 0, 0 )`
fn q_rate_3056<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let w0 = now::<N>(w).w0;
    write_rate(p, w, [(p.M * p.R / 2.0) * p.L * w0 * w0, N::from(0.0), N::from(0.0)], a, b);
}

// ---- (f) torque about 0 (steady runs) -------------------------------------------------------

/// l. 3124–3136: `F = M*ac`, `ac = L*w0^2`, `tau = M*L*R*w0^2` ("the torque magnitude").
fn q_tau_centripetal<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let w0 = now::<N>(w).w0;
    let ac = p.L * w0 * w0;
    let f = p.M * ac;
    write_rate_norm(p, w, f * p.R, a, b);
}

/// l. 3194–3226: `tau0 = ( (M*R/2)*L*w0^2, 0, 0 ) + det| i j k ; 0 0 w0 ; 0 -(M*R^2/2)*wdisk M*(R^2/4 + h^2/12 + L^2)*w0 |`
fn q_tau_3194<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let Now { w0, wdisk } = now::<N>(w);
    let (m, r, h, l) = (p.M, p.R, p.h, p.L);
    let det =
        cross([N::from(0.0), N::from(0.0), w0], [N::from(0.0), -(m * r * r / 2.0) * wdisk, m * (r * r / 4.0 + h * h / 12.0 + l * l) * w0]);
    let first = (m * r / 2.0) * l * w0 * w0;
    write_rate(p, w, [first + det[0], det[1], det[2]], a, b);
}

/// l. 3227–3250: `= ( (M*R/2)*L*w0^2, 0, 0 ) + ( w0*(M*R^2/2)*wdisk, 0, 0 )`
fn q_tau_3227<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let Now { w0, wdisk } = now::<N>(w);
    let (m, r, l) = (p.M, p.R, p.L);
    write_rate(p, w, [(m * r / 2.0) * l * w0 * w0 + w0 * (m * r * r / 2.0) * wdisk, N::from(0.0), N::from(0.0)], a, b);
}

/// l. 3257–3283: `tau0 = ( (M*R/2)*L*w0^2, 0, 0 ) + ( w0*(M*R^2/2)*(L/R)*w0, 0, 0 )`
fn q_tau_3257<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let w0 = now::<N>(w).w0;
    let (m, r, l) = (p.M, p.R, p.L);
    write_rate(p, w, [(m * r / 2.0) * l * w0 * w0 + w0 * (m * r * r / 2.0) * (l / r) * w0, N::from(0.0), N::from(0.0)], a, b);
}

/// l. 3284–3306: `= ( (M*R/2)*L*w0^2, 0, 0 ) + ( (M*R/2)*L*w0^2, 0, 0 )`
fn q_tau_3284<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let w0 = now::<N>(w).w0;
    let (m, r, l) = (p.M, p.R, p.L);
    write_rate(p, w, [(m * r / 2.0) * l * w0 * w0 + (m * r / 2.0) * l * w0 * w0, N::from(0.0), N::from(0.0)], a, b);
}

/// l. 3308–3318: `= ( M*R*L*w0^2, 0, 0 )`
fn q_tau_3308<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let w0 = now::<N>(w).w0;
    write_rate(p, w, [p.M * p.R * p.L * w0 * w0, N::from(0.0), N::from(0.0)], a, b);
}

/// l. 3320–3323: `tau0 = M*R*L*w0^2 i + 0 j + 0 k`
fn q_tau_3320<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let w0 = now::<N>(w).w0;
    write_rate(p, w, [p.M * p.R * p.L * w0 * w0, N::from(0.0), N::from(0.0)], a, b);
}

/// l. 3325–3328: `tau = M*R*L*w0^2` ("the magnitude of the torque").
fn q_tau_3325<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let w0 = now::<N>(w).w0;
    write_rate_norm(p, w, p.M * p.R * p.L * w0 * w0, a, b);
}

/// The project's torque: tau0 = d/dt H0 = (d/dt H0)_xyz + Ω × H0 (transport theorem, Ω = w0 z the
/// rate of the frame xyz). In steady motion H0 = (0, -(M R^2/2) wdisk, Iz0 w0) is constant in xyz,
/// so the first term vanishes and tau0 = Ω × H0 = (w0 (M R^2/2) wdisk, 0, 0), which with
/// wdisk = (L/R) w0 is (M R L w0^2 / 2, 0, 0): (e)'s rate, counted once.
fn q_tau_project<N: Num>(p: &Params<N>, w: &Window, a: &mut [N], b: &mut [f64])
where
    f64: Lit<N>,
{
    let Now { w0, wdisk } = now::<N>(w);
    let (m, r, h, l) = (p.M, p.R, p.h, p.L);
    let tau =
        cross([N::from(0.0), N::from(0.0), w0], [N::from(0.0), -(m * r * r / 2.0) * wdisk, m * (r * r / 4.0 + h * h / 12.0 + l * l) * w0]);
    write_rate(p, w, tau, a, b);
}

// ---- the project's equation of motion -------------------------------------------------------

/// The suite's 1-DOF Lagrangian of the rolling disk. 0 is fixed, the axle massless; the disk turns
/// with ω = psi' z + phi' y (xyz), so about the fixed point T = 1/2 ω·I0 ω with
/// I0 = diag(Ixg + M L^2, Iyg, Izg + M L^2), Ixg = Izg = M (3 R^2 + h^2)/12, Iyg = M R^2/2:
/// T = 1/2 (Izg + M L^2) psi'^2 + 1/2 Iyg phi'^2. The contact point (0, L, -R) moves at
/// ω × r = (-R phi' - L psi', 0, 0), so rolling without slip is phi' = -(L/R) psi' (the holonomic
/// phi = a0 - (L/R) psi) and T = 1/2 (Izg + M L^2 + Iyg L^2/R^2) psi'^2. The c.g. stays at the
/// height of 0 (V constant: taken 0). Virtual work: tau_z dpsi (the ground's force acts at the
/// contact point, at rest; the pivot's at 0, fixed). Q = tau_z. Lagrange's equations by the
/// harness: psi'' = tau_z / (Izg + M L^2 + M L^2/2).
struct ProjectEnergy;

impl Energy for ProjectEnergy {
    type Params<C> = Params<C>;
    fn kinetic<N: Num>(&self, p: &Params<N::Const>, _t: N, _q: &[N], qd: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        let (izg, iyg) = p.icg();
        let c1 = -p.L / p.R;
        let phid = qd[0] * c1;
        qd[0] * qd[0] * (0.5 * (izg + p.M * p.L * p.L)) + phid * phid * (0.5 * iyg)
    }
    fn potential<N: Num>(&self, _p: &Params<N::Const>, _t: N, q: &[N]) -> N
    where
        f64: Lit<N::Const>,
    {
        q[0] * 0.0
    }
    fn generalized_force<N: Num>(&self, _p: &Params<N>, s: &At<N>, qf: &mut [N])
    where
        f64: Lit<N>,
    {
        qf[0] = s.u[0];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use xval::data::config::SystemConfig;

    fn cfg() -> SystemConfig {
        SystemConfig::load(&crate::data_dir().join("fin_p4_disk_rolling_around_post.toml")).unwrap()
    }

    fn params(set: &str) -> Params {
        cfg().params[set].clone().try_into().unwrap()
    }

    fn model(p: &Params) -> mujoco::Model {
        let mut m = mujoco::Model::from_xml_file(crate::mjcf_dir().join("fin_p4_disk_rolling_around_post.xml")).unwrap();
        SYSTEM.configure_model(p, &mut m).unwrap();
        m.set_const().unwrap();
        m
    }

    /// Each run's parameter set carries the run's own psi(0) (it fixes a0).
    #[test]
    fn each_run_names_its_own_initial_angles() {
        let c = cfg();
        for (name, r) in &c.runs {
            let p: Params = c.params[&r.params].clone().try_into().unwrap();
            assert_eq!(p.psi0, r.q0["psi"], "{name}");
        }
    }

    /// At rest with gravity the world holds the weight's moment about 0, r_cg × (-M g z) =
    /// (-M g L, 0, 0): it must exert (+M g L, 0, 0), and the sensor reads +M g L (times 1 - eps:
    /// at a single state on the constraint the soft pitch lock, eps = 1e-4, lets the assembly
    /// start to pitch, and the world's moment is short by eps of it).
    #[test]
    fn torque_sensor_sign_in_a_static_configuration() {
        let p = params("run_a");
        let m = model(&p);
        let mut d = mujoco::Data::new(&m).unwrap();
        d.forward().unwrap();
        let mut r = [0.0; ch::N];
        SYSTEM.quantity_reading(&p, &m, &d, &mut r);
        let mgl = p.M * p.g * p.L;
        assert!((TORQUE_SENSOR_SIGN * r[ch::SENSOR] - mgl).abs() < 2e-4 * mgl, "sensor x {} vs M g L {mgl}", r[ch::SENSOR]);
        // The pitch hinge's bias is the generalized force that holds the weight: + M g L.
        assert!((r[ch::BIAS_PITCH] - mgl).abs() < 1e-6 * mgl, "bias {}", r[ch::BIAS_PITCH]);
    }

    /// The engine's c1 is the rolling ratio -L/R of the project's derivation.
    #[test]
    fn c1_from_mj_jac_is_minus_l_over_r() {
        let p = params("run_b");
        let _ = model(&p);
        let r = p.rolling.get().unwrap();
        assert!((r.c1 + p.L / p.R).abs() < 1e-12, "{r:?}");
        assert!((r.a0 - (p.phi0 - r.c1 * p.psi0)).abs() < 1e-15);
    }

    /// The project's psi'' is tau_z over the effective inertia Izg + M L^2 + M L^2/2.
    #[test]
    fn project_stage_is_tau_over_the_rolling_inertia() {
        let p = params("run_c");
        let f = Form::energy(ProjectEnergy).bind(&p, 1, &STATE);
        let mut dy = [0.0; 2];
        f.eval(0.0, &[0.3, 2.0], &[0.7], &mut dy).unwrap();
        let (izg, _) = p.icg();
        let ieff = izg + p.M * p.L * p.L + p.M * p.L * p.L / 2.0;
        assert!((dy[1] - 0.7 / ieff).abs() < 1e-14, "{dy:?}");
        assert_eq!(dy[0], 2.0);
    }

    /// The printed energies after (b) all equal (M w0^2/24)(h^2 + 30 L^2 + 3 R^2): the defect is
    /// the second form's I3 (the moment about 0 for the c.g.'s), 1/2 M L^2 w0^2 more than the
    /// project's (and the first form's) energy.
    #[test]
    fn printed_energy_forms_after_b_are_the_first_forms_plus_half_m_l2_w02() {
        let p = params("run_a");
        let w0 = 2.2;
        let rows = [0.0, w0, -(p.L / p.R) * w0, 0.0, 0.0];
        let mut raw = [0.0; ch::N];
        raw[..5].copy_from_slice(&rows);
        let t = [0.0];
        let w = Window { t: &t, rows: &raw, n: ch::N, k: 0 };
        let ev = |f: fn(&Params, &Window, &mut [f64], &mut [f64])| {
            let (mut a, mut b) = ([0.0; 8], [0.0; 8]);
            f(&p, &w, &mut a, &mut b);
            a[0]
        };
        let extra = 0.5 * p.M * p.L * p.L * w0 * w0;
        for f in [q_t_2516 as fn(&Params, &Window, &mut [f64], &mut [f64]), q_t_2552, q_t_2585, q_t_2605] {
            assert!((ev(f) - ev(q_t_2494) - extra).abs() < 1e-12, "{} vs {}", ev(f), ev(q_t_2494));
        }
        assert!((ev(q_t_project) - ev(q_t_2494)).abs() < 1e-12);
        // (f)'s printed torque is twice (e)'s rate.
        let (mut a, mut b, mut c, mut d) = ([0.0; 8], [0.0; 8], [0.0; 8], [0.0; 8]);
        q_tau_3308(&p, &w, &mut a, &mut b);
        q_rate_3056(&p, &w, &mut c, &mut d);
        assert!((a[0] - 2.0 * c[0]).abs() < 1e-12);
    }
}
