//! The map between the notes' state and MuJoCo's `qpos/qvel/ctrl`: which joint realises each
//! coordinate and which actuator each input, checked against the compiled model.

use crate::model::system::{DynSystem, JointKind};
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

impl EngineMap {
    /// Checks the model against the system's coordinates and extra joints: every joint
    /// present, of the declared type, and no degree of freedom the system does not account for.
    pub fn new(sys: &dyn DynSystem, model: &Model) -> Result<EngineMap, String> {
        let mut map = EngineMap { qpos: vec![], dof: vec![], extra_qpos: vec![], extra_dof: vec![], ctrl: vec![] };
        let mut dofs = 0;
        for c in sys.coords() {
            let (q, d) = find_joint(model, c.joint, c.kind, &format!("the system's coordinate `{}`", c.name))?;
            map.qpos.push(q);
            map.dof.push(d);
            dofs += c.kind.dofs();
        }
        for e in sys.extra_joints() {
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
                sys.coords().len(),
                sys.extra_joints().len()
            ));
        }
        for i in sys.inputs() {
            let a = model
                .actuator_id(i.actuator)
                .ok_or_else(|| format!("no actuator `{}` (the notes' input `{}`)", i.actuator, i.name))?;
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
