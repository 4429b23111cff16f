//! `Data`: simulation state for one `Model`, guarded stepping, and per-thread callbacks.
use std::cell::Cell;
use std::marker::PhantomData;
use std::os::raw::{c_char, c_int};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr::{null_mut, NonNull};
use std::sync::Once;

use mujoco_sys as sys;

use crate::error::{c_msg, Error, Result, Warning};
use crate::model::Model;
use crate::raw::{rows, rows_mut};

/// A control or passive-force callback. See [`Data::set_control`].
pub type HookFn<'m> = Box<dyn FnMut(&mut Hook<'_>) + Send + 'm>;

/// The closures of one `Data`, plus a panic caught while running them.
#[derive(Default)]
struct Callbacks<'m> {
    control: Option<HookFn<'m>>,
    passive: Option<HookFn<'m>>,
    panic: Option<String>,
}

thread_local! {
    /// Callbacks of the `Data` currently inside a guarded call on this thread (null: none).
    static ACTIVE: Cell<*mut Callbacks<'static>> = const { Cell::new(null_mut()) };
}

/// Sets `ACTIVE` for the duration of one guarded call; restores the previous value on drop.
/// (No longjmp crosses Rust frames, so the drop always runs, also on error.)
struct Active<'a> {
    prev: *mut Callbacks<'static>,
    _borrow: PhantomData<&'a mut ()>,
}

impl<'a> Active<'a> {
    fn set(cb: &'a mut Callbacks<'_>) -> Self {
        let p = (cb as *mut Callbacks<'_>).cast::<Callbacks<'static>>();
        Active { prev: ACTIVE.with(|a| a.replace(p)), _borrow: PhantomData }
    }
}

impl Drop for Active<'_> {
    fn drop(&mut self) {
        ACTIVE.with(|a| a.set(self.prev));
    }
}

/// `mjcb_control`/`mjcb_passive` are process-global C pointers: install the trampolines once.
static INSTALL: Once = Once::new();

fn install_trampolines() {
    INSTALL.call_once(|| unsafe {
        sys::mjcb_control = Some(control_trampoline);
        sys::mjcb_passive = Some(passive_trampoline);
    });
}

unsafe extern "C" fn control_trampoline(m: *const sys::mjModel, d: *mut sys::mjData) {
    dispatch(m, d, |cb| &mut cb.control);
}

unsafe extern "C" fn passive_trampoline(m: *const sys::mjModel, d: *mut sys::mjData) {
    dispatch(m, d, |cb| &mut cb.passive);
}

/// Runs the selected closure of the active `Data`, if any. Never unwinds into C: a panic is
/// stored, and later callbacks of the same call are skipped.
fn dispatch(m: *const sys::mjModel, d: *mut sys::mjData, pick: for<'a> fn(&'a mut Callbacks<'static>) -> &'a mut Option<HookFn<'static>>) {
    let cb = ACTIVE.try_with(|a| a.get()).unwrap_or(null_mut());
    if cb.is_null() || m.is_null() || d.is_null() {
        return;
    }
    // SAFETY: ACTIVE points into the `Data` that the running guarded call borrows mutably.
    let cb = unsafe { &mut *cb };
    if cb.panic.is_some() {
        return;
    }
    let Some(f) = pick(cb).as_mut() else { return };
    let mut hook = Hook { m, d, _life: PhantomData };
    if let Err(payload) = catch_unwind(AssertUnwindSafe(|| f(&mut hook))) {
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "non-string panic payload".to_string());
        cb.panic = Some(message);
    }
}

/// The in-progress `mjData`, as seen by a callback.
///
/// Under RK4 the callbacks run at every stage (4 per step) with `time()` at the stage time
/// (t, t+h/2, t+h/2, t+h) and `qpos()`/`qvel()` at the stage state; MuJoCo holds `ctrl`,
/// `qfrc_applied`, `xfrc_applied` over the whole step.
///
/// Callbacks run inside MuJoCo's call stack, between Rust and the C error guard: they must not
/// call MuJoCo functions that can raise `mju_error` (the longjmp would cross Rust frames).
/// Everything offered here is safe in that sense.
pub struct Hook<'a> {
    m: *const sys::mjModel,
    d: *mut sys::mjData,
    _life: PhantomData<&'a mut sys::mjData>,
}

impl Hook<'_> {
    fn m(&self) -> &sys::mjModel {
        unsafe { &*self.m }
    }
    fn d(&self) -> &sys::mjData {
        unsafe { &*self.d }
    }
    fn nbody(&self) -> usize {
        self.m().nbody as usize
    }
    pub fn nq(&self) -> usize {
        self.m().nq as usize
    }
    pub fn nv(&self) -> usize {
        self.m().nv as usize
    }
    pub fn nu(&self) -> usize {
        self.m().nu as usize
    }
    /// Stage time (`d->time`).
    pub fn time(&self) -> f64 {
        self.d().time
    }
    pub fn qpos(&self) -> &[f64] {
        unsafe { rows(self.d().qpos, self.nq()) }
    }
    pub fn qvel(&self) -> &[f64] {
        unsafe { rows(self.d().qvel, self.nv()) }
    }
    pub fn ctrl(&self) -> &[f64] {
        unsafe { rows(self.d().ctrl, self.nu()) }
    }
    pub fn ctrl_mut(&mut self) -> &mut [f64] {
        unsafe { rows_mut(self.d().ctrl, self.nu()) }
    }
    pub fn qfrc_passive(&self) -> &[f64] {
        unsafe { rows(self.d().qfrc_passive, self.nv()) }
    }
    /// Add state-dependent generalized forces here (passive callback).
    pub fn qfrc_passive_mut(&mut self) -> &mut [f64] {
        unsafe { rows_mut(self.d().qfrc_passive, self.nv()) }
    }
    pub fn qfrc_applied_mut(&mut self) -> &mut [f64] {
        unsafe { rows_mut(self.d().qfrc_applied, self.nv()) }
    }
    /// Body frame position (world). Panics if `body` is out of range.
    pub fn xpos(&self, body: usize) -> [f64; 3] {
        let r: &[[f64; 3]] = unsafe { rows(self.d().xpos, self.nbody()) };
        r[body]
    }
    /// Body frame orientation, row-major 3x3. Panics if `body` is out of range.
    pub fn xmat(&self, body: usize) -> [f64; 9] {
        let r: &[[f64; 9]] = unsafe { rows(self.d().xmat, self.nbody()) };
        r[body]
    }
    /// `mj_objectVelocity` of a body frame, [angular; linear], in body coordinates if `local`,
    /// else world-oriented; evaluated at the current (RK4 stage) state. Panics if out of range.
    pub fn object_velocity(&self, body: usize, local: bool) -> [f64; 6] {
        assert!(body < self.nbody(), "body index {body} out of range");
        let mut res = [0.0; 6];
        unsafe { sys::mj_objectVelocity(self.m, self.d, sys::mjOBJ_BODY as c_int, body as c_int, res.as_mut_ptr(), local as c_int) };
        res
    }
}

/// Simulation state for one model. Dropping it frees the `mjData`.
///
/// After any `Err` from `step`/`forward` the state is whatever MuJoCo left (for `BadQacc`,
/// MuJoCo's own reset); call `reset()` or `set_state()` before continuing.
pub struct Data<'m> {
    model: &'m Model,
    ptr: NonNull<sys::mjData>,
    callbacks: Callbacks<'m>,
}

// SAFETY: mjData is owned memory used by one thread at a time (stepping needs &mut); the model
// is Sync and the closures are Send.
unsafe impl Send for Data<'_> {}

impl Drop for Data<'_> {
    fn drop(&mut self) {
        unsafe { sys::mj_deleteData(self.ptr.as_ptr()) }
    }
}

/// Sized slice accessors over `mjData` arrays: `rw` gives read and `_mut`, `ro` read only.
macro_rules! data_array {
    ($($(#[$doc:meta])* rw $name:ident, $name_mut:ident: $field:ident: $ty:ty, $len:ident;)*) => {$(
        $(#[$doc])*
        pub fn $name(&self) -> &[$ty] {
            unsafe { rows(self.d().$field, self.model.$len()) }
        }
        $(#[$doc])*
        pub fn $name_mut(&mut self) -> &mut [$ty] {
            unsafe { rows_mut(self.d().$field, self.model.$len()) }
        }
    )*};
    ($($(#[$doc:meta])* ro $name:ident: $field:ident: $ty:ty, $len:ident;)*) => {$(
        $(#[$doc])*
        pub fn $name(&self) -> &[$ty] {
            unsafe { rows(self.d().$field, self.model.$len()) }
        }
    )*};
}

impl<'m> Data<'m> {
    /// `mj_makeData` for `model` (guarded).
    pub fn new(model: &'m Model) -> Result<Data<'m>> {
        install_trampolines();
        let mut out = null_mut();
        let mut err = [0 as c_char; sys::XVAL_MSG];
        let rc = unsafe { sys::xval_make_data(model.as_ptr(), &mut out, err.as_mut_ptr(), err.len() as c_int) };
        match NonNull::new(out) {
            Some(ptr) if rc == 0 => Ok(Data { model, ptr, callbacks: Callbacks::default() }),
            _ => Err(Error::Engine { message: c_msg(&err) }),
        }
    }

    pub fn model(&self) -> &'m Model {
        self.model
    }

    /// Raw pointer, for calls this wrapper does not cover (unguarded: careful).
    pub fn as_ptr(&self) -> *const sys::mjData {
        self.ptr.as_ptr()
    }

    pub fn as_mut_ptr(&mut self) -> *mut sys::mjData {
        self.ptr.as_ptr()
    }

    fn d(&self) -> &sys::mjData {
        unsafe { self.ptr.as_ref() }
    }

    fn d_mut(&mut self) -> &mut sys::mjData {
        unsafe { self.ptr.as_mut() }
    }

    data_array! {
        /// Generalized positions (nq).
        rw qpos, qpos_mut: qpos: f64, nq;
        /// Generalized velocities (nv).
        rw qvel, qvel_mut: qvel: f64, nv;
        /// Actuator controls (nu), held over a step.
        rw ctrl, ctrl_mut: ctrl: f64, nu;
        /// Actuator activations (na).
        rw act, act_mut: act: f64, na;
        /// Applied generalized forces (nv), held over a step.
        rw qfrc_applied, qfrc_applied_mut: qfrc_applied: f64, nv;
        /// Applied Cartesian wrenches [force; torque] at the body CoM (nbody x 6), held over a step.
        rw xfrc_applied, xfrc_applied_mut: xfrc_applied: [f64; 6], nbody;
    }

    data_array! {
        /// Generalized accelerations (nv), from the last forward/step.
        ro qacc: qacc: f64, nv;
        /// Passive forces: springs, dampers, passive callback (nv).
        ro qfrc_passive: qfrc_passive: f64, nv;
        /// Actuator forces in generalized coordinates (nv).
        ro qfrc_actuator: qfrc_actuator: f64, nv;
        /// Constraint forces (nv).
        ro qfrc_constraint: qfrc_constraint: f64, nv;
        /// Sensor outputs (nsensordata); see `Model::sensor_adr`.
        ro sensordata: sensordata: f64, nsensordata;
        /// Bias forces C(q, q') q' + gravity (nv): the generalized force that gives zero
        /// acceleration, from the last forward/step.
        ro qfrc_bias: qfrc_bias: f64, nv;
    }

    pub fn time(&self) -> f64 {
        self.d().time
    }

    pub fn set_time(&mut self, t: f64) {
        self.d_mut().time = t;
    }

    /// [potential, kinetic] energy, filled only if `Model::energy_enabled()`. MuJoCo computes
    /// it inside the forward pass, so after `step()` it is not the energy of the new state;
    /// call `forward()` first.
    pub fn energy(&self) -> [f64; 2] {
        self.d().energy
    }

    /// Body frame position (world). Panics if `body` is out of range.
    pub fn xpos(&self, body: usize) -> [f64; 3] {
        let r: &[[f64; 3]] = unsafe { rows(self.d().xpos, self.model.nbody()) };
        r[body]
    }

    /// Body frame orientation, row-major 3x3. Panics if `body` is out of range.
    pub fn xmat(&self, body: usize) -> [f64; 9] {
        let r: &[[f64; 9]] = unsafe { rows(self.d().xmat, self.model.nbody()) };
        r[body]
    }

    /// The joint-space inertia matrix M (nv x nv, row-major) from the last forward, into `out`
    /// (`mj_fullM` on `d->qM`, which only reads and raises no error). `Error::Size` unless
    /// `out.len() == nv * nv` (nothing written).
    pub fn full_inertia(&self, out: &mut [f64]) -> Result<()> {
        let nv = self.model.nv();
        if out.len() != nv * nv {
            return Err(Error::Size { what: "full inertia", expected: nv * nv, got: out.len() });
        }
        if nv > 0 {
            unsafe { sys::mj_fullM(self.model.as_ptr(), out.as_mut_ptr(), self.d().qM) };
        }
        Ok(())
    }

    /// `mj_jac` into `jacp`, `jacr` (3 x nv each, row-major): the translational and rotational
    /// Jacobians of a point given in world coordinates and attached to `body`, at the kinematics
    /// of the last forward. `Error::Size` for a wrong length, `Error::NotFound` for a body out of
    /// range (MuJoCo would read out of bounds); `mj_jac` itself raises no error. Allocates
    /// nothing.
    pub fn jac_point(&self, body: usize, point: [f64; 3], jacp: &mut [f64], jacr: &mut [f64]) -> Result<()> {
        let nv = self.model.nv();
        if body >= self.model.nbody() {
            return Err(Error::NotFound { kind: "body", name: format!("index {body}") });
        }
        for (what, j) in [("jacp", &*jacp), ("jacr", &*jacr)] {
            if j.len() != 3 * nv {
                return Err(Error::Size { what, expected: 3 * nv, got: j.len() });
            }
        }
        if nv > 0 {
            unsafe {
                sys::mj_jac(self.model.as_ptr(), self.ptr.as_ptr(), jacp.as_mut_ptr(), jacr.as_mut_ptr(), point.as_ptr(), body as c_int)
            };
        }
        Ok(())
    }

    /// Set qpos and qvel; lengths must be nq and nv (`Error::Size` otherwise, nothing written).
    pub fn set_state(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<()> {
        let (nq, nv) = (self.model.nq(), self.model.nv());
        if qpos.len() != nq {
            return Err(Error::Size { what: "qpos", expected: nq, got: qpos.len() });
        }
        if qvel.len() != nv {
            return Err(Error::Size { what: "qvel", expected: nv, got: qvel.len() });
        }
        self.qpos_mut().copy_from_slice(qpos);
        self.qvel_mut().copy_from_slice(qvel);
        Ok(())
    }

    /// Warnings counted since creation or the last `reset()`, indexed by `Warning::index()`.
    pub fn warning_counts(&self) -> [i32; Warning::COUNT] {
        std::array::from_fn(|i| self.d().warning[i].number)
    }

    /// Control callback (`mjcb_control`), run for this `Data` only. Setting it allocates (the
    /// Box); stepping does not.
    pub fn set_control(&mut self, f: HookFn<'m>) {
        self.callbacks.control = Some(f);
    }

    /// Passive-force callback (`mjcb_passive`): add state-dependent forces to
    /// `Hook::qfrc_passive_mut()`.
    pub fn set_passive(&mut self, f: HookFn<'m>) {
        self.callbacks.passive = Some(f);
    }

    pub fn clear_callbacks(&mut self) {
        self.callbacks.control = None;
        self.callbacks.passive = None;
    }

    /// `mj_step` (guarded). Fails on a trapped engine error, a panicking callback, or any
    /// warning raised during the step (`Error::Warning`, with the time at the step's start).
    pub fn step(&mut self) -> Result<()> {
        self.guarded(|m, d, e, n| unsafe { sys::xval_step(m, d, e, n) })
    }

    /// `n` plain `mj_step` calls under one guard, with this `Data`'s callbacks active: the
    /// engine's own stepping and nothing else (the benchmark's bare loop). An engine error ends
    /// the loop; a warning anywhere in it is reported once, at the end (its time is the loop's
    /// start), and after a BADQACC MuJoCo has reset the state and stepped on.
    pub fn step_n(&mut self, n: u64) -> Result<()> {
        self.guarded(|m, d, e, k| unsafe { sys::xval_step_n(m, d, n, e, k) })
    }

    /// `mj_forward` (guarded), with the same failure rules as `step`.
    pub fn forward(&mut self) -> Result<()> {
        self.guarded(|m, d, e, n| unsafe { sys::xval_forward(m, d, e, n) })
    }

    /// `mj_resetData`: model defaults, time 0, warning counts cleared. Callbacks are kept.
    pub fn reset(&mut self) -> Result<()> {
        let mut err = [0 as c_char; sys::XVAL_MSG];
        let (m, d) = (self.model.as_ptr(), self.ptr.as_ptr());
        match unsafe { sys::xval_reset_data(m, d, err.as_mut_ptr(), err.len() as c_int) } {
            0 => Ok(()),
            _ => Err(Error::Engine { message: c_msg(&err) }),
        }
    }

    /// `mjd_transitionFD`: A ((2nv+na) x (2nv+na)) and B ((2nv+na) x nu), row-major as MuJoCo
    /// returns them. MuJoCo steps internally (callbacks run) and restores the state, except that
    /// 2.2.2 does not restore `time`: each internal step starts h later than the previous one, so
    /// time-dependent callbacks see shifted times (use it for time-invariant dynamics only). This
    /// wrapper restores `time` afterwards.
    pub fn transition_fd(&mut self, eps: f64, centered: bool) -> Result<(Vec<f64>, Vec<f64>)> {
        let t0 = self.time();
        let n = 2 * self.model.nv() + self.model.na();
        let mut a = vec![0.0; n * n];
        let mut b = vec![0.0; n * self.model.nu()];
        let pa = if a.is_empty() { null_mut() } else { a.as_mut_ptr() };
        let pb = if b.is_empty() { null_mut() } else { b.as_mut_ptr() };
        let result = self
            .guarded(|m, d, e, k| unsafe { sys::xval_transition_fd(m, d, eps, centered as c_int, pa, pb, null_mut(), null_mut(), e, k) });
        self.set_time(t0);
        result.map(|()| (a, b))
    }

    /// Runs one shim call with this Data's callbacks active and turns its outcome (engine
    /// error, callback panic, new warning) into a Result. Allocates only on the error path.
    ///
    /// Warning detection: the counters are zeroed before the call and added back after it. A
    /// plain before/after comparison is not enough: on BADQACC, 2.2.2 calls mj_resetData (which
    /// clears all counters) and then sets BADQACC to 1, so a second blow-up would look like "no
    /// change". Zeroing also makes MuJoCo pass every warning's text to the shim (it only prints a
    /// warning whose counter was 0).
    fn guarded(&mut self, call: impl FnOnce(*const sys::mjModel, *mut sys::mjData, *mut c_char, c_int) -> c_int) -> Result<()> {
        let (m, d) = (self.model.as_ptr(), self.ptr.as_ptr());
        let t0 = self.d().time;
        let before = self.warning_counts();
        for w in self.d_mut().warning.iter_mut() {
            w.number = 0;
        }
        let seq0 = unsafe { sys::xval_warning_seq() };
        let mut err = [0 as c_char; sys::XVAL_MSG];
        let rc = {
            let _active = Active::set(&mut self.callbacks);
            call(m, d, err.as_mut_ptr(), err.len() as c_int)
        };
        let panic = self.callbacks.panic.take();

        let mut first_new = None;
        for (i, w) in self.d_mut().warning.iter_mut().enumerate() {
            if w.number > 0 && first_new.is_none() {
                first_new = Some((Warning::ALL[i], w.lastinfo));
            }
            w.number = before[i].saturating_add(w.number);
        }

        if rc != 0 {
            // The longjmp skipped MuJoCo's stack releases; nothing on the mjData stack is live now.
            self.d_mut().pstack = 0;
            return Err(Error::Engine { message: c_msg(&err) });
        }
        if let Some(message) = panic {
            return Err(Error::Callback { message });
        }
        if let Some((kind, info)) = first_new {
            let message = if unsafe { sys::xval_warning_seq() } != seq0 {
                let mut buf = [0 as c_char; sys::XVAL_MSG];
                unsafe { sys::xval_last_warning(buf.as_mut_ptr(), buf.len() as c_int) };
                c_msg(&buf)
            } else {
                format!("{kind} warning")
            };
            return Err(Error::Warning { kind, time: t0, info, message });
        }
        Ok(())
    }
}
