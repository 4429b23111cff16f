//! Writing a parameter set into a compiled model: the helpers a system's `configure_model` calls.

use crate::data::HarnessError;
use mujoco::Model;

fn missing(kind: &str, name: &str) -> HarnessError {
    HarnessError::Model(format!("no {kind} `{name}` in the model"))
}
fn body(m: &Model, name: &str) -> Result<usize, HarnessError> {
    m.body_id(name).ok_or_else(|| missing("body", name))
}
fn joint(m: &Model, name: &str) -> Result<usize, HarnessError> {
    m.joint_id(name).ok_or_else(|| missing("joint", name))
}
pub fn body_mass(m: &mut Model, name: &str, mass: f64) -> Result<(), HarnessError> {
    let b = body(m, name)?;
    m.body_mass_mut()[b] = mass;
    Ok(())
}
/// The body's centre of mass in its frame.
pub fn body_ipos(m: &mut Model, name: &str, pos: [f64; 3]) -> Result<(), HarnessError> {
    let b = body(m, name)?;
    m.body_ipos_mut()[b] = pos;
    Ok(())
}
pub fn body_inertia(m: &mut Model, name: &str, diag: [f64; 3]) -> Result<(), HarnessError> {
    let b = body(m, name)?;
    m.body_inertia_mut()[b] = diag;
    Ok(())
}
/// Joint spring: stiffness and the position where it is relaxed.
pub fn joint_spring(m: &mut Model, name: &str, stiffness: f64, springref: f64) -> Result<(), HarnessError> {
    let j = joint(m, name)?;
    let adr = m.jnt_qposadr(j);
    m.jnt_stiffness_mut()[j] = stiffness;
    m.qpos_spring_mut()[adr] = springref;
    Ok(())
}
/// A site's position in its body's frame.
pub fn site_pos(m: &mut Model, name: &str, pos: [f64; 3]) -> Result<(), HarnessError> {
    let s = m.site_id(name).ok_or_else(|| missing("site", name))?;
    m.site_pos_mut()[s] = pos;
    Ok(())
}
/// A tendon spring: stiffness and rest length.
pub fn tendon_spring(m: &mut Model, name: &str, stiffness: f64, length: f64) -> Result<(), HarnessError> {
    let t = m.tendon_id(name).ok_or_else(|| missing("tendon", name))?;
    m.tendon_stiffness_mut()[t] = stiffness;
    m.tendon_lengthspring_mut()[t] = length;
    Ok(())
}
/// Gravity g acting along -z.
pub fn gravity(m: &mut Model, g: f64) {
    m.set_gravity([0.0, 0.0, -g]);
}
