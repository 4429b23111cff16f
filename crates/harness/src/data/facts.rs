//! L0: the model as MuJoCo compiled it, read back from `mjModel` into the report.

use mujoco::Model;
use serde::Serialize;

/// L0: what the compiled model holds, read back from `mjModel`.
#[derive(Debug, Clone, Serialize)]
pub struct ModelFacts {
    pub timestep: f64,
    pub integrator: String,
    pub gravity: [f64; 3],
    pub energy_enabled: bool,
    pub contact_disabled: bool,
    pub bodies: Vec<BodyFact>,
    pub joints: Vec<JointFact>,
    pub equalities: Vec<EqualityFact>,
    pub tendons: Vec<TendonFact>,
}

#[derive(Debug, Clone, Serialize)]
pub struct TendonFact {
    pub name: String,
    pub stiffness: f64,
    pub rest_length: f64,
    pub damping: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct BodyFact {
    pub name: String,
    pub mass: f64,
    pub inertia: [f64; 3],
    pub ipos: [f64; 3],
}

#[derive(Debug, Clone, Serialize)]
pub struct JointFact {
    pub name: String,
    pub kind: String,
    pub axis: [f64; 3],
    pub stiffness: f64,
    pub springref: f64,
    pub damping: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct EqualityFact {
    pub name: String,
    pub solref: [f64; 2],
    pub solimp: [f64; 5],
}

impl ModelFacts {
    pub fn read(m: &Model) -> ModelFacts {
        let bodies = (1..m.nbody())
            .map(|b| BodyFact {
                name: m.body_name(b).to_string(),
                mass: m.body_mass()[b],
                inertia: m.body_inertia()[b],
                ipos: m.body_ipos()[b],
            })
            .collect();
        let joints = (0..m.njnt())
            .map(|j| JointFact {
                name: m.joint_name(j).to_string(),
                kind: format!("{:?}", m.jnt_type(j)).to_lowercase(),
                axis: m.jnt_axis(j),
                stiffness: m.jnt_stiffness()[j],
                springref: m.qpos_spring()[m.jnt_qposadr(j)],
                damping: m.dof_damping()[m.jnt_dofadr(j)],
            })
            .collect();
        let equalities = (0..m.neq())
            .map(|e| EqualityFact { name: m.equality_name(e).to_string(), solref: m.eq_solref()[e], solimp: m.eq_solimp()[e] })
            .collect();
        let tendons = (0..m.ntendon())
            .map(|t| TendonFact {
                name: m.tendon_name(t).to_string(),
                stiffness: m.tendon_stiffness()[t],
                rest_length: m.tendon_lengthspring()[t],
                damping: m.tendon_damping()[t],
            })
            .collect();
        ModelFacts {
            timestep: m.timestep(),
            integrator: format!("{:?}", m.integrator()),
            gravity: m.gravity(),
            energy_enabled: m.energy_enabled(),
            contact_disabled: m.contact_disabled(),
            bodies,
            joints,
            equalities,
            tendons,
        }
    }
}
