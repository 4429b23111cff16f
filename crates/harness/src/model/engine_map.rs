//! The map between the notes' state and MuJoCo's `qpos/qvel/ctrl`: which joint realises each
//! coordinate and which actuator each input, checked against the compiled model.

use crate::model::layout::{Coord, JointKind, Layout};
use mujoco::{JointType, Model};

/// Where each notes coordinate (and each extra joint) lives in `qpos`/`qvel`, and each input
/// in `ctrl`.
#[derive(Debug, Clone)]
pub struct EngineMap {
    pub qpos: Vec<usize>,
    pub dof: Vec<usize>,
    /// `qpos`/`qvel` addresses of the system's extra joints, in its declared order.
    pub extra_qpos: Vec<usize>,
    pub extra_dof: Vec<usize>,
    pub ctrl: Vec<usize>,
}

/// Largest `nq`/`nv` the map's fixed scratch space holds (no allocation per step).
pub const MAX_ENGINE_STATE: usize = 64;

fn kind_of(t: JointType) -> JointKind {
    match t {
        JointType::Slide => JointKind::Slide,
        JointType::Hinge => JointKind::Hinge,
        JointType::Ball => JointKind::Ball,
        JointType::Free => JointKind::Free,
    }
}

fn find_joint(model: &Model, joint: &str, kind: JointKind, what: &str) -> Result<(usize, usize), String> {
    let j = model.joint_id(joint).ok_or_else(|| {
        let names: Vec<String> = (0..model.njnt()).map(|j| format!("`{}`", model.joint_name(j))).collect();
        let have = if names.is_empty() { "none".to_string() } else { names.join(", ") };
        format!("no joint `{joint}` ({what}); the model's joints: {have}")
    })?;
    let found = kind_of(model.jnt_type(j));
    if found != kind {
        return Err(format!(
            "joint `{joint}` is a {} joint, {what} needs a {} joint",
            format!("{found:?}").to_lowercase(),
            format!("{kind:?}").to_lowercase()
        ));
    }
    Ok((model.jnt_qposadr(j), model.jnt_dofadr(j)))
}

/// `<flag>` settings the comparison may meet away from MuJoCo's default, and why each is
/// harmless: contacts off is the validation models' policy (DESIGN.md: "contacts disabled unless
/// the system needs them"); energy on is required, below; collision filtering and the solver's
/// warm start do not change a contact-free model's dynamics, and solver statistics are only
/// recorded.
const HARMLESS_FLAGS: &[(&str, &str)] =
    &[("contact", "disable"), ("energy", "enable"), ("filterparent", "disable"), ("warmstart", "disable"), ("fwdinv", "enable")];

/// The model's own settings that the comparison depends on, checked before any step, so that a
/// model set up otherwise is an input error naming the attribute, not a verdict on the notes:
/// - `integrator="RK4"`: L3 fits the engine's order against 4, and the hand side is stepped by
///   the same RK4 stages (the inputs are written at every RK4 stage). The `timestep` attribute is
///   not checked: the harness sets it from each run's ladder.
/// - every `<flag>` at MuJoCo's default but those in [`HARMLESS_FLAGS`]: disabling gravity,
///   passive forces (the springs, dampers and the system's force callback), actuation (the
///   inputs), equality constraints, limits or sensors changes the physics the notes describe;
///   contact override and sensor noise do too.
/// - `energy="enable"`: L1 and L4 compare the notes' energies with MuJoCo's `d->energy`, which
///   is all zeros without it.
/// - no input's actuator clamps its control (`ctrllimited`): the notes' inputs are applied as
///   printed, and a clamp would cut them off unseen.
pub fn check_settings(sys: &Layout, model: &Model) -> Result<(), String> {
    let (density, viscosity, wind) = model.fluid();
    if density != 0.0 || viscosity != 0.0 || wind != [0.0; 3] {
        return Err(format!(
            "<option density=\"{density}\" viscosity=\"{viscosity}\" wind=\"{} {} {}\">: MuJoCo would add fluid forces the notes do not have; the course systems move in vacuum",
            wind[0], wind[1], wind[2]
        ));
    }
    if model.integrator() != mujoco::Integrator::RK4 {
        return Err(format!(
            "<option integrator=\"{:?}\">: the harness compares against MuJoCo's RK4 (L3 expects order 4 and the inputs are set at every RK4 stage); set integrator=\"RK4\"",
            model.integrator()
        ));
    }
    let flags = model.nondefault_flags();
    if let Some((name, how)) = flags.iter().find(|f| !HARMLESS_FLAGS.contains(f)) {
        return Err(format!(
            "<flag {name}=\"{how}\"/>: the comparison assumes MuJoCo's default for `{name}` (this setting changes the dynamics or the readings the notes are compared with)"
        ));
    }
    if !flags.contains(&("energy", "enable")) {
        return Err("<flag energy=\"enable\"/> is missing: L1 and L4 compare the notes' energies with MuJoCo's, which it computes only when enabled".into());
    }
    // Every actuator is an input's, and applies it as a force: gain 1 along a unit gear, no
    // activation dynamics and no bias (a `<position>` or `<velocity>` servo is a spring or a
    // damper the notes do not have, acting even at zero control).
    // A limit acts only once reached, so a run inside it agrees and one past it is blamed on the
    // notes: the notes' coordinates are unlimited.
    if let Some(j) = (0..model.njnt()).find(|j| model.jnt_limited(*j)) {
        return Err(format!(
            "<joint name=\"{}\" limited=\"true\">: a joint limit adds constraint forces once reached, which the notes do not have; remove it",
            model.joint_name(j)
        ));
    }
    if let Some(t) = (0..model.ntendon()).find(|t| model.tendon_limited(*t)) {
        return Err(format!(
            "<tendon name=\"{}\" limited=\"true\">: a tendon limit adds constraint forces once reached, which the notes do not have; remove it",
            model.tendon_name(t)
        ));
    }
    // (A missing input's actuator is said below, by name: a renamed one is not "undriven".)
    let inputs_present = sys.inputs.iter().all(|i| model.actuator_id(i.actuator).is_some());
    for a in 0..model.nu() {
        let name = model.actuator_name(a).to_string();
        let Some(input) = sys.inputs.iter().find(|i| i.actuator == name) else {
            if !inputs_present {
                continue;
            }
            return Err(format!(
                "<actuator name=\"{name}\">: no input of the system drives it, and an actuator adds forces (a servo's bias) the notes do not have; remove it"
            ));
        };
        let gear = model.actuator_gear()[a];
        let unit = gear[0].abs() == 1.0 && gear[1..].iter().all(|g| *g == 0.0);
        let mut wrong = vec![];
        if !model.actuator_is_plain(a) {
            wrong.push("a bias or activation dynamics (it is not a <motor>)".to_string());
        }
        if model.actuator_gain(a) != 1.0 {
            wrong.push(format!("gain {}", model.actuator_gain(a)));
        }
        if !unit {
            wrong.push(format!("gear {gear:?}"));
        }
        if !wrong.is_empty() {
            return Err(format!(
                "<actuator name=\"{name}\">: the input `{}` must be applied as a force as the notes write it, by a <motor> with gear=\"1\" (or -1 for a sign convention); it has {}",
                input.name,
                wrong.join(", ")
            ));
        }
    }
    for i in sys.inputs {
        if let Some(a) = model.actuator_id(i.actuator) {
            if model.actuator_ctrllimited(a) {
                return Err(format!(
                    "<actuator name=\"{}\" ctrllimited=\"true\">: the notes' input `{}` would be clamped to ctrlrange; the comparison applies inputs unclamped",
                    i.actuator, i.name
                ));
            }
        }
    }
    Ok(())
}

/// The coordinate's joint has the axis the system declares (both normalised; MuJoCo's compiler
/// normalises `axis`), to 1e-9: the axes are exact small numbers in both files.
fn check_axis(model: &Model, c: &Coord) -> Result<(), String> {
    let Some(j) = model.joint_id(c.joint) else { return Ok(()) };
    let got = model.jnt_axis(j);
    let norm = |a: [f64; 3]| {
        let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        a.map(|x| x / n)
    };
    let want = norm(c.axis);
    let dot: f64 = got.iter().zip(&want).map(|(a, b)| a * b).sum();
    if !(dot > 1.0 - 1e-9) {
        let show = |a: [f64; 3]| format!("\"{} {} {}\"", a[0], a[1], a[2]);
        return Err(format!(
            "<joint name=\"{}\" axis={}>: the system's coordinate `{}` is along axis={} (its sign convention, in the body's frame)",
            c.joint,
            show(got),
            c.name,
            show(want)
        ));
    }
    Ok(())
}

impl EngineMap {
    /// Checks the model against the system's coordinates and extra joints: every joint
    /// present, of the declared type, and no degree of freedom the system does not account for.
    pub fn new(sys: &Layout, model: &Model) -> Result<EngineMap, String> {
        check_settings(sys, model)?;
        let mut map = EngineMap { qpos: vec![], dof: vec![], extra_qpos: vec![], extra_dof: vec![], ctrl: vec![] };
        let mut dofs = 0;
        for c in sys.coords {
            let (q, d) = find_joint(model, c.joint, c.kind, &format!("the system's coordinate `{}`", c.name))?;
            check_axis(model, c)?;
            map.qpos.push(q);
            map.dof.push(d);
            dofs += c.kind.dofs();
        }
        for e in sys.extra_joints {
            let (q, d) = find_joint(model, e.joint, e.kind, "the system's extra joint")?;
            map.extra_qpos.push(q);
            map.extra_dof.push(d);
            dofs += e.kind.dofs();
        }
        if model.nq() > MAX_ENGINE_STATE || model.nv() > MAX_ENGINE_STATE {
            return Err(format!("the model has nq = {}, nv = {}: at most {MAX_ENGINE_STATE} are supported", model.nq(), model.nv()));
        }
        if model.nv() != dofs {
            return Err(format!(
                "the model has {} degrees of freedom, the system's state map has {} coordinates and {} extra joints ({dofs} degrees of freedom)",
                model.nv(),
                sys.coords.len(),
                sys.extra_joints.len()
            ));
        }
        for i in sys.inputs {
            let a = model.actuator_id(i.actuator).ok_or_else(|| format!("no actuator `{}` (the notes' input `{}`)", i.actuator, i.name))?;
            map.ctrl.push(a);
        }
        Ok(map)
    }

    pub fn n(&self) -> usize {
        self.qpos.len()
    }

    /// Each coordinate into its joint (`y = [q, q']`).
    pub fn write_coords(&self, y: &[f64], qpos: &mut [f64], qvel: &mut [f64]) {
        let n = self.n();
        for i in 0..n {
            qpos[self.qpos[i]] = y[i];
            qvel[self.dof[i]] = y[n + i];
        }
    }

    pub fn read_coords(&self, qpos: &[f64], qvel: &[f64], y: &mut [f64]) {
        let n = self.n();
        for i in 0..n {
            y[i] = qpos[self.qpos[i]];
            y[n + i] = qvel[self.dof[i]];
        }
    }

    pub fn read_coords_acc(&self, qacc: &[f64], qdd: &mut [f64]) {
        for (i, d) in self.dof.iter().enumerate() {
            qdd[i] = qacc[*d];
        }
    }
}

/// The per-element dynamics settings a system may set from its parameters in
/// `configure_model` (a spring's stiffness, a damper's coefficient), and nothing else may:
/// (what MJCF calls it, the element kind, the model array).
type Setting = (&'static str, &'static str, fn(&mut Model) -> &mut [f64]);
const SETTINGS: [Setting; 7] = [
    ("stiffness", "joint", Model::jnt_stiffness_mut),
    ("damping", "joint", Model::dof_damping_mut),
    ("armature", "joint", Model::dof_armature_mut),
    ("frictionloss", "joint", Model::dof_frictionloss_mut),
    ("stiffness", "tendon", Model::tendon_stiffness_mut),
    ("damping", "tendon", Model::tendon_damping_mut),
    ("frictionloss", "tendon", Model::tendon_frictionloss_mut),
];

/// Runs the system's `configure_model` so that every dynamics setting of [`SETTINGS`] is either
/// the system's (set from the parameter set, as the spec defines it) or zero: each is poisoned
/// (NaN) first, and one the configuration leaves poisoned takes back the MJCF's value, which
/// must be zero. A damper, armature or friction written into the MJCF, on the element or
/// through a default class (the compiled model holds either), is an input error naming the
/// element, instead of a force the notes are blamed for. A system that means such a force
/// sets it from its parameters (hw_p5's damper, lab3's link).
pub fn configure_checked(model: &mut Model, configure: impl FnOnce(&mut Model) -> Result<(), String>) -> Result<(), String> {
    let saved: Vec<Vec<f64>> = SETTINGS.iter().map(|(_, _, f)| f(model).to_vec()).collect();
    for (_, _, f) in SETTINGS {
        f(model).fill(f64::NAN);
    }
    let res = configure(model);
    let mut bad = None;
    for ((attr, kind, f), old) in SETTINGS.iter().zip(&saved) {
        for (i, v) in f(model).iter_mut().enumerate() {
            if v.is_nan() {
                *v = old[i];
                if old[i] != 0.0 && bad.is_none() {
                    bad = Some((*attr, *kind, i, old[i]));
                }
            }
        }
    }
    res?;
    match bad {
        None => Ok(()),
        Some((attr, kind, i, v)) => {
            let name = match kind {
                "joint" => {
                    // Dof i's joint (the course models have one dof per joint that carries these).
                    (0..model.njnt()).rev().find(|j| model.jnt_dofadr(*j) <= i).map(|j| model.joint_name(j).to_string()).unwrap_or_default()
                }
                _ => model.tendon_name(i).to_string(),
            };
            Err(format!(
                "<{kind} name=\"{name}\" {attr}=\"{v}\">: the system does not set this {kind}'s {attr} from its parameters (the \
                 spec's physical description has none), so the engine would carry a force the notes do not have; remove it from \
                 the model (on the element or its default class)"
            ))
        }
    }
}
