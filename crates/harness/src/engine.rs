//! The MuJoCo side: loading a system's MJCF with a parameter set, mapping the notes' state to
//! `qpos/qvel`, stepping with the inputs set at every RK4 stage, and the model facts (L0).

use crate::config::Waveform;
use crate::events::{self, MAX_EVENTS};
use crate::integrate::{inputs_at, StopFn};
use crate::system::{BoundParams, DynSystem, JointKind, MAX_X};
use crate::traj::{Failure, Grid, Side, Trajectory};
use crate::HarnessError;
use mujoco::{Data, JointType, Model};
use serde::Serialize;
use std::path::Path;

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

/// The compiled model of an MJCF file: a copy (`mj_copyModel`) of the one compiled the first
/// time these exact bytes were loaded from this path. The sweeps and ladders load the same files
/// hundreds of times, and parsing and compiling XML costs far more than a copy. Keyed by path
/// and content, so an edited file is compiled afresh; the content is read again after the compile
/// and a model is cached only if it is unchanged, since MuJoCo reads the file itself. A file that
/// names others (`<include>`, `file=`) is always loaded from disk, since those could change
/// unseen. Errors are never cached.
fn parsed(mjcf: &Path) -> Result<Model, String> {
    type Cache = std::sync::Mutex<Vec<(std::path::PathBuf, Vec<u8>, Model)>>;
    static CACHE: std::sync::OnceLock<Cache> = std::sync::OnceLock::new();
    let load = || Model::from_xml_file(mjcf).map_err(|e| e.to_string());
    let Ok(bytes) = std::fs::read(mjcf) else { return load() };
    if bytes.windows(5).any(|w| w == b"file=") || bytes.windows(8).any(|w| w == b"<include") {
        return load();
    }
    let cache = CACHE.get_or_init(Default::default);
    let lock = || cache.lock().unwrap_or_else(|p| p.into_inner());
    if let Some((_, _, m)) = lock().iter().find(|(p, b, _)| p == mjcf && *b == bytes) {
        return Ok(m.clone());
    }
    let m = load()?;
    // MuJoCo read the file again: cache only if it still holds the bytes of the key.
    if std::fs::read(mjcf).ok().as_deref() != Some(&bytes[..]) {
        return Ok(m);
    }
    lock().push((mjcf.to_path_buf(), bytes, m.clone()));
    Ok(m)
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

/// A model loaded for one parameter set and timestep, with its map and the bound system that
/// translates between the notes' state and MuJoCo's.
pub struct Engine<'b> {
    pub model: Model,
    pub map: EngineMap,
    pub bound: &'b dyn BoundParams,
    /// How many monitors the system reports (at most 8).
    pub monitors: usize,
    /// Total components of the system's invariants (at most 16).
    pub invariants: usize,
}

impl<'b> Engine<'b> {
    pub fn load(sys: &dyn DynSystem, bound: &'b dyn BoundParams, mjcf: &Path, h: f64) -> Result<Engine<'b>, HarnessError> {
        let bad = |message: String| HarnessError::Input { file: mjcf.to_path_buf(), message };
        let mut model = parsed(mjcf).map_err(bad)?;
        let map = EngineMap::new(sys, &model).map_err(bad)?;
        bound.configure_model(&mut model).map_err(|e| bad(e.to_string()))?;
        model.set_timestep(h);
        model.set_const().map_err(|e| bad(e.to_string()))?;
        if sys.monitors().len() > 8 {
            return Err(bad(format!("{} monitors: at most 8 are supported", sys.monitors().len())));
        }
        let invariants = crate::first_order::invariant_width(sys.invariants());
        if invariants > 16 {
            return Err(bad(format!("{invariants} invariant components: at most 16 are supported")));
        }
        Ok(Engine { model, map, bound, monitors: sys.monitors().len(), invariants })
    }

    /// A data whose control callback writes the inputs at every RK4 stage time (and, for a
    /// state-dependent law, from the stage's own `qpos/qvel`, mapped to the notes' state).
    pub fn data<'m>(&'m self, waves: &[Waveform]) -> Result<Data<'m>, HarnessError> {
        let mut data = Data::new(&self.model)?;
        if self.bound.has_passive() {
            // The system's state-dependent forces, at every force evaluation (RK4 stage).
            let (bound, map, nv) = (self.bound, self.map.clone(), self.model.nv());
            data.set_passive(Box::new(move |hook| {
                let mut q = [0.0; MAX_ENGINE_STATE];
                bound.passive(&map, hook, &mut q[..nv]);
                for (f, add) in hook.qfrc_passive_mut().iter_mut().zip(&q[..nv]) {
                    *f += add;
                }
            }));
        }
        self.set_inputs(&mut data, waves);
        Ok(data)
    }

    /// Installs the control callback that writes `waves` at every RK4 stage (replacing any).
    pub fn set_inputs<'m>(&'m self, data: &mut Data<'m>, waves: &[Waveform]) {
        if waves.iter().any(Waveform::depends_on_state) {
            let waves = waves.to_vec();
            let ctrl = self.map.ctrl.clone();
            let nx = 2 * self.map.n();
            data.set_control(Box::new(move |hook| {
                let mut y = [0.0; MAX_X];
                self.bound.from_engine(&self.map, hook.qpos(), hook.qvel(), &mut y[..nx]);
                let mut u = [0.0; 8];
                inputs_at(&waves, hook.time(), &y[..nx], &mut u[..waves.len()]);
                let c = hook.ctrl_mut();
                for (k, a) in ctrl.iter().enumerate() {
                    c[*a] = u[k];
                }
            }));
        } else if !waves.is_empty() {
            let waves = waves.to_vec();
            let ctrl = self.map.ctrl.clone();
            data.set_control(Box::new(move |hook| {
                let mut u = [0.0; 8];
                inputs_at(&waves, hook.time(), &[], &mut u[..waves.len()]);
                let c = hook.ctrl_mut();
                for (k, a) in ctrl.iter().enumerate() {
                    c[*a] = u[k];
                }
            }));
        }
    }

    /// Sets time and state and runs `mj_forward`.
    pub fn forward_at(&self, data: &mut Data, t: f64, y: &[f64]) -> Result<(), mujoco::Error> {
        data.set_time(t);
        self.write(y, data);
        data.forward()
    }

    /// The notes' state into the data's `qpos`/`qvel` (through the system's map).
    pub fn write(&self, y: &[f64], data: &mut Data) {
        let mut qpos = [0.0; MAX_ENGINE_STATE];
        let mut qvel = [0.0; MAX_ENGINE_STATE];
        let (nq, nv) = (self.model.nq(), self.model.nv());
        qpos[..nq].copy_from_slice(data.qpos());
        qvel[..nv].copy_from_slice(data.qvel());
        self.bound.to_engine(&self.map, y, &mut qpos[..nq], &mut qvel[..nv]);
        data.qpos_mut().copy_from_slice(&qpos[..nq]);
        data.qvel_mut().copy_from_slice(&qvel[..nv]);
    }

    pub fn read(&self, data: &Data, y: &mut [f64]) {
        self.bound.from_engine(&self.map, data.qpos(), data.qvel(), y);
    }

    pub fn read_acc(&self, data: &Data, qdd: &mut [f64]) {
        self.bound.acc_from_engine(&self.map, data.qpos(), data.qvel(), data.qacc(), qdd);
    }

    fn record_monitors(&self, data: &Data, traj: &mut Trajectory) {
        if self.monitors > 0 {
            let mut out = [0.0; 8];
            self.bound.monitor_engine(&self.model, data, &mut out[..self.monitors]);
            traj.monitors.extend_from_slice(&out[..self.monitors]);
        }
    }

    fn record_invariants(&self, data: &Data, traj: &mut Trajectory) {
        if self.invariants > 0 {
            let mut out = [0.0; 16];
            self.bound.invariant_values(&self.model, data, &mut out[..self.invariants]);
            traj.invariants.extend_from_slice(&out[..self.invariants]);
        }
    }

    pub fn violation(&self, data: &Data) -> Option<f64> {
        self.bound.violation(&self.map, data.qpos(), data.qvel())
    }

    /// Steps the model from `y0` over the grid at its timestep, recording states and energies.
    pub fn simulate(&self, waves: &[Waveform], y0: &[f64], grid: &Grid, stop: StopFn) -> Result<Trajectory, HarnessError> {
        let nx = y0.len();
        let h = self.model.timestep();
        let mut data = self.data(waves)?;
        let mut traj = Trajectory::with_capacity(nx, grid.len());
        traj.energy.reserve(grid.len());
        traj.violation.reserve(grid.len());
        traj.monitors.reserve(grid.len() * self.monitors);
        traj.invariants.reserve(grid.len() * self.invariants);
        let mut y = [0.0; MAX_X];
        let fail = |time: f64, e: mujoco::Error| Failure { side: Side::Engine, time, message: e.to_string() };
        if let Err(e) = self.forward_at(&mut data, 0.0, y0) {
            traj.failure = Some(fail(0.0, e));
            return Ok(traj);
        }
        traj.push(0.0, y0);
        traj.track(y0);
        traj.energy.push(data.energy());
        if let Some(v) = self.violation(&data) {
            traj.violation.push(v);
        }
        self.record_monitors(&data, &mut traj);
        self.record_invariants(&data, &mut traj);
        let per = grid.steps_per_point(h);
        let nsteps = per * grid.n;
        let located = !stop.events().is_empty();
        let (mut g0, mut g1) = ([0.0; MAX_EVENTS], [0.0; MAX_EVENTS]);
        let mut y_prev = [0.0; MAX_X];
        let mut done = None;
        if located {
            events::values(stop, y0, &mut g0);
            y_prev[..nx].copy_from_slice(y0);
        }
        for step in 1..=nsteps {
            if let Err(e) = data.step() {
                let t = (step - 1) as f64 * h;
                traj.failure = Some(fail(t, e));
                return Ok(traj);
            }
            traj.steps += 1;
            self.read(&data, &mut y[..nx]);
            traj.track(&y[..nx]);
            if step % per == 0 {
                // mj_step leaves the energy of the state before the step; a forward at the
                // recorded state gives its own (grid points only, so it costs little).
                if let Err(e) = data.forward() {
                    traj.failure = Some(fail(step as f64 * h, e));
                    return Ok(traj);
                }
                traj.push(step as f64 * h, &y[..nx]);
                traj.energy.push(data.energy());
                if let Some(v) = self.violation(&data) {
                    traj.violation.push(v);
                }
                self.record_monitors(&data, &mut traj);
                self.record_invariants(&data, &mut traj);
            }
            if located {
                events::values(stop, &y[..nx], &mut g1);
                if let Some(i) = events::crossed(stop, &g0, &g1, done) {
                    let t0 = (step - 1) as f64 * h;
                    let t1 = step as f64 * h;
                    let (nq, nv) = (self.model.nq(), self.model.nv());
                    let (mut qpos_end, mut qvel_end) = ([0.0; MAX_ENGINE_STATE], [0.0; MAX_ENGINE_STATE]);
                    qpos_end[..nq].copy_from_slice(data.qpos());
                    qvel_end[..nv].copy_from_slice(data.qvel());
                    let (mut f0, mut f1) = ([0.0; MAX_X], [0.0; MAX_X]);
                    // MuJoCo's own derivatives at the step's ends (the data goes back to the
                    // step's end afterwards: a forward changes no state).
                    for (t, ys, f) in [(t0, &y_prev, &mut f0), (t1, &y, &mut f1)] {
                        if let Err(e) = self.forward_at(&mut data, t, &ys[..nx]) {
                            traj.failure = Some(fail(t, e));
                            return Ok(traj);
                        }
                        f[..nx / 2].copy_from_slice(&ys[nx / 2..nx]);
                        self.read_acc(&data, &mut f[nx / 2..nx]);
                    }
                    let s = events::locate(stop, i, &y_prev[..nx], &f0[..nx], &y[..nx], &f1[..nx], h);
                    let at = Some((t0 + s * h, stop.events()[i].name));
                    match stop.after(i) {
                        Some(next) => {
                            // Back to the step's end exactly as MuJoCo left it (the notes' state
                            // maps one to one onto this model's qpos/qvel only through the
                            // system's map, so the full engine state is restored).
                            data.set_state(&qpos_end[..nq], &qvel_end[..nv])?;
                            data.set_time(t1);
                            self.set_inputs(&mut data, next);
                            done = Some(i);
                            traj.switched = at;
                        }
                        None => {
                            traj.stop = at;
                            return Ok(traj);
                        }
                    }
                }
                g0 = g1;
                y_prev[..nx].copy_from_slice(&y[..nx]);
            }
            if let Some(ev) = stop.unlocated(&y[..nx]) {
                traj.stop = Some((step as f64 * h, ev));
                return Ok(traj);
            }
        }
        Ok(traj)
    }
}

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
            .map(|e| EqualityFact {
                name: m.equality_name(e).to_string(),
                solref: m.eq_solref()[e],
                solimp: m.eq_solimp()[e],
            })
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

/// Helpers a system's `configure_model` uses to write a parameter set into the model.
pub mod edit {
    use crate::HarnessError;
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
}

#[cfg(test)]
mod tests {
    use super::parsed;

    const XML: &str = r#"<mujoco><option timestep="0.002"/><worldbody><body><joint type="slide"/><geom size="0.1" mass="1"/></body></worldbody></mujoco>"#;

    #[test]
    fn a_cached_model_is_compiled_afresh_when_its_file_changes_and_errors_are_not_cached() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("m.xml");
        std::fs::write(&f, XML).unwrap();
        assert_eq!(parsed(&f).unwrap().timestep(), 0.002);
        assert_eq!(parsed(&f).unwrap().timestep(), 0.002, "the cached copy");
        std::fs::write(&f, XML.replace("0.002", "0.005")).unwrap();
        assert_eq!(parsed(&f).unwrap().timestep(), 0.005, "the edited file");
        std::fs::write(&f, "not XML").unwrap();
        assert!(parsed(&f).is_err());
        assert!(parsed(&f).is_err(), "an error is reported every time");
        std::fs::write(&f, XML).unwrap();
        assert_eq!(parsed(&f).unwrap().timestep(), 0.002);
        std::fs::remove_file(&f).unwrap();
        assert!(parsed(&f).unwrap_err().contains("m.xml"), "a missing file is an error naming it");
    }
}
