//! The MuJoCo side: loading a system's MJCF with a parameter set, mapping the notes' state to
//! `qpos/qvel`, stepping with the inputs set at every RK4 stage, and the model facts (L0).

use crate::data::config::Waveform;
use crate::data::traj::{Failure, Grid, Side, Trajectory};
use crate::data::HarnessError;
use crate::model::engine_map::{EngineMap, MAX_ENGINE_STATE};
use crate::model::quantity::MAX_CHANNELS;
use crate::model::system::{check_layout, invariant_width, BoundParams, DynSystem, MAX_INPUTS, MAX_INVARIANT_WIDTH, MAX_MONITORS, MAX_X};
use crate::sim::events::{self, MAX_EVENTS};
use crate::sim::integrate::{inputs_at, StopFn};
use mujoco::{Data, JointType, Model};
use std::path::Path;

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
    /// Quantity channels the system reads at every output point (see [`crate::model::quantity`]).
    pub channels: usize,
}

impl<'b> Engine<'b> {
    pub fn load(sys: &dyn DynSystem, bound: &'b dyn BoundParams, mjcf: &Path, h: f64) -> Result<Engine<'b>, HarnessError> {
        let bad = |message: String| HarnessError::Input { file: mjcf.to_path_buf(), message };
        let mut model = parsed(mjcf).map_err(bad)?;
        let map = EngineMap::new(sys.layout(), &model).map_err(bad)?;
        crate::model::engine_map::configure_checked(&mut model, |m| bound.configure_model(m).map_err(|e| e.to_string())).map_err(bad)?;
        model.set_timestep(h);
        model.set_const().map_err(|e| bad(e.to_string()))?;
        check_layout(sys).map_err(bad)?;
        let invariants = invariant_width(sys.invariants());
        Ok(Engine { model, map, bound, monitors: sys.monitors().len(), invariants, channels: sys.quantity_channels().len() })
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
                let mut u = [0.0; MAX_INPUTS];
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
                let mut u = [0.0; MAX_INPUTS];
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
            let mut out = [0.0; MAX_MONITORS];
            self.bound.monitor_engine(&self.model, data, &mut out[..self.monitors]);
            traj.monitors.extend_from_slice(&out[..self.monitors]);
        }
    }

    fn record_invariants(&self, data: &Data, traj: &mut Trajectory) {
        if self.invariants > 0 {
            let mut out = [0.0; MAX_INVARIANT_WIDTH];
            self.bound.invariant_values(&self.model, data, &mut out[..self.invariants]);
            traj.invariants.extend_from_slice(&out[..self.invariants]);
        }
    }

    fn record_readings(&self, data: &Data, traj: &mut Trajectory) {
        if self.channels > 0 {
            let mut out = [0.0; MAX_CHANNELS];
            self.bound.quantity_reading(&self.model, data, &mut out[..self.channels]);
            traj.readings.extend_from_slice(&out[..self.channels]);
        }
    }

    pub fn violation(&self, data: &Data) -> Option<f64> {
        self.bound.violation(&self.map, data.qpos(), data.qvel())
    }

    /// Steps the model from `y0` over the grid at its timestep, recording states and energies
    /// (and the system's monitors, invariants and quantity readings) at every output point: the
    /// one engine stepping loop of the suite.
    pub fn simulate(&self, waves: &[Waveform], y0: &[f64], grid: &Grid, stop: StopFn) -> Result<Trajectory, HarnessError> {
        let nx = y0.len();
        let h = self.model.timestep();
        let mut data = self.data(waves)?;
        let mut traj = Trajectory::with_capacity(nx, grid.len());
        traj.energy.reserve(grid.len());
        traj.violation.reserve(grid.len());
        traj.monitors.reserve(grid.len() * self.monitors);
        traj.invariants.reserve(grid.len() * self.invariants);
        traj.readings.reserve(grid.len() * self.channels);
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
        self.record_readings(&data, &mut traj);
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
                self.record_readings(&data, &mut traj);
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

/// Advances `qpos` by `dt` at velocity `qvel`, joint by joint, as MuJoCo's `mj_integratePos`
/// does (a ball or free joint's quaternion turns about its body-frame angular velocity).
pub fn integrate_pos(model: &Model, qpos: &mut [f64], qvel: &[f64], dt: f64) {
    for j in 0..model.njnt() {
        let (a, d) = (model.jnt_qposadr(j), model.jnt_dofadr(j));
        match model.jnt_type(j) {
            JointType::Slide | JointType::Hinge => qpos[a] += dt * qvel[d],
            JointType::Ball => quat_integrate(&mut qpos[a..a + 4], &qvel[d..d + 3], dt),
            JointType::Free => {
                for i in 0..3 {
                    qpos[a + i] += dt * qvel[d + i];
                }
                quat_integrate(&mut qpos[a + 3..a + 7], &qvel[d + 3..d + 6], dt);
            }
        }
    }
}

/// q <- q * exp(w dt / 2) (w in the body frame), normalised.
fn quat_integrate(q: &mut [f64], w: &[f64], dt: f64) {
    let norm = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    let angle = norm * dt;
    if angle == 0.0 {
        return;
    }
    let (s, c) = (0.5 * angle).sin_cos();
    let r = [c, s * w[0] / norm, s * w[1] / norm, s * w[2] / norm];
    let p = [q[0], q[1], q[2], q[3]];
    let m = [
        p[0] * r[0] - p[1] * r[1] - p[2] * r[2] - p[3] * r[3],
        p[0] * r[1] + p[1] * r[0] + p[2] * r[3] - p[3] * r[2],
        p[0] * r[2] - p[1] * r[3] + p[2] * r[0] + p[3] * r[1],
        p[0] * r[3] + p[1] * r[2] - p[2] * r[1] + p[3] * r[0],
    ];
    let len = m.iter().map(|v| v * v).sum::<f64>().sqrt();
    for i in 0..4 {
        q[i] = m[i] / len;
    }
}

/// The engine's x'' at the data's current state (after `mj_forward`): x' read at the state
/// advanced by +-eps along the engine's own (qvel, qacc), differenced. Leaves the data at the
/// last perturbed state.
pub fn engine_second_derivative(e: &Engine, data: &mut Data, t: f64, eps: f64, n: usize, out: &mut [f64]) -> Result<(), mujoco::Error> {
    let (nq, nv) = (e.model.nq(), e.model.nv());
    let (mut qpos0, mut qvel0, mut qacc0) = ([0.0; MAX_ENGINE_STATE], [0.0; MAX_ENGINE_STATE], [0.0; MAX_ENGINE_STATE]);
    qpos0[..nq].copy_from_slice(data.qpos());
    qvel0[..nv].copy_from_slice(data.qvel());
    qacc0[..nv].copy_from_slice(data.qacc());
    let mut ends = [[0.0; MAX_X]; 2];
    for (side, s) in [1.0f64, -1.0].iter().enumerate() {
        let mut qpos = qpos0;
        integrate_pos(&e.model, &mut qpos[..nq], &qvel0[..nv], s * eps);
        let mut qvel = qvel0;
        for i in 0..nv {
            qvel[i] += s * eps * qacc0[i];
        }
        data.set_time(t + s * eps);
        data.qpos_mut().copy_from_slice(&qpos[..nq]);
        data.qvel_mut().copy_from_slice(&qvel[..nv]);
        data.forward()?;
        e.read_acc(data, &mut ends[side][..n]);
    }
    for i in 0..n {
        out[i] = (ends[0][i] - ends[1][i]) / (2.0 * eps);
    }
    Ok(())
}

/// Steps the engine for `settle` seconds (whole steps at its timestep) from the data's state,
/// reads the notes' state there into `x` and runs `mj_forward` (see `Sampling::settle`).
pub fn settle_state(e: &Engine, data: &mut Data, settle: f64, x: &mut [f64]) -> Result<(), mujoco::Error> {
    let steps = (settle / e.model.timestep()).round() as usize;
    for _ in 0..steps {
        data.step()?;
    }
    e.read(data, x);
    data.forward()
}

#[cfg(test)]
mod tests {
    use super::{parsed, quat_integrate};

    #[test]
    fn quaternion_integration_turns_about_the_body_axis() {
        // A quarter turn about z from identity, then a quarter turn about the body's x.
        let mut q = [1.0, 0.0, 0.0, 0.0];
        quat_integrate(&mut q, &[0.0, 0.0, std::f64::consts::FRAC_PI_2], 1.0);
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!((q[0] - h).abs() < 1e-15 && (q[3] - h).abs() < 1e-15);
        quat_integrate(&mut q, &[std::f64::consts::FRAC_PI_2, 0.0, 0.0], 1.0);
        // q = qz * qx: (1/2)(1, 1, 1, 1)
        for v in q {
            assert!((v - 0.5).abs() < 1e-15, "{q:?}");
        }
    }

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
