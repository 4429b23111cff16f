//! `Model`: an owned, compiled `mjModel`.
use std::ffi::CString;
use std::io::Write;
use std::os::raw::{c_char, c_int};
use std::os::unix::ffi::OsStrExt;
use std::path::{Path, PathBuf};
use std::ptr::NonNull;

use mujoco_sys as sys;

use crate::error::{c_msg, Error, Result};
use crate::raw::{rows, rows_mut};

/// Numerical integrator (`mjtIntegrator`; 2.2.2 has exactly these three).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Integrator {
    Euler,
    RK4,
    Implicit,
}

/// Joint type (`mjtJoint`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointType {
    Free,
    Ball,
    Slide,
    Hinge,
}

/// Object kinds for name lookups (a subset of `mjtObj`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Obj {
    Body,
    Joint,
    Geom,
    Site,
    Actuator,
    Sensor,
    Equality,
    Tendon,
}

impl Obj {
    fn raw(self) -> c_int {
        (match self {
            Obj::Body => sys::mjOBJ_BODY,
            Obj::Joint => sys::mjOBJ_JOINT,
            Obj::Geom => sys::mjOBJ_GEOM,
            Obj::Site => sys::mjOBJ_SITE,
            Obj::Actuator => sys::mjOBJ_ACTUATOR,
            Obj::Sensor => sys::mjOBJ_SENSOR,
            Obj::Equality => sys::mjOBJ_EQUALITY,
            Obj::Tendon => sys::mjOBJ_TENDON,
        }) as c_int
    }

    /// Lower-case name, as used in `Error::NotFound`.
    pub fn name(self) -> &'static str {
        match self {
            Obj::Body => "body",
            Obj::Joint => "joint",
            Obj::Geom => "geom",
            Obj::Site => "site",
            Obj::Actuator => "actuator",
            Obj::Sensor => "sensor",
            Obj::Equality => "equality",
            Obj::Tendon => "tendon",
        }
    }
}

/// A compiled MuJoCo model. Dropping it frees the `mjModel`.
///
/// Editing parameters needs `&mut Model`, so no `Data` can be borrowing it at the time.
pub struct Model {
    ptr: NonNull<sys::mjModel>,
}

// SAFETY: mjModel is plain owned memory; MuJoCo only reads it during simulation, and all
// mutation here goes through &mut self.
unsafe impl Send for Model {}
unsafe impl Sync for Model {}

impl Drop for Model {
    fn drop(&mut self) {
        unsafe { sys::mj_deleteModel(self.ptr.as_ptr()) }
    }
}

impl Clone for Model {
    /// `mj_copyModel`. Not guarded: it can only fail on out-of-memory, which aborts (as Rust does).
    fn clone(&self) -> Self {
        unsafe { sys::xval_init() };
        let p = unsafe { sys::mj_copyModel(std::ptr::null_mut(), self.ptr.as_ptr()) };
        Model { ptr: NonNull::new(p).expect("mj_copyModel returned NULL") }
    }
}

impl std::fmt::Debug for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Model").field("nq", &self.nq()).field("nv", &self.nv()).field("nu", &self.nu()).finish()
    }
}

/// Generates `usize` size accessors from the `int` counts in `mjModel`.
macro_rules! sizes {
    ($($(#[$doc:meta])* $name:ident),* $(,)?) => {$(
        $(#[$doc])*
        pub fn $name(&self) -> usize {
            self.raw().$name as usize
        }
    )*};
}

/// Generates `<kind>_id(name)` and `<kind>_name(i)` for one object kind.
macro_rules! lookups {
    ($($id:ident, $name:ident: $kind:ident;)*) => {$(
        /// `mj_name2id` for this kind; `None` if absent.
        pub fn $id(&self, name: &str) -> Option<usize> {
            self.id(Obj::$kind, name)
        }
        /// `mj_id2name` for this kind; `""` if unnamed. Panics if out of range.
        pub fn $name(&self, i: usize) -> &str {
            self.name(Obj::$kind, i)
        }
    )*};
}

/// Generates read and `_mut` slice accessors for a model array of `$len` rows of `$ty`.
macro_rules! model_array {
    ($($(#[$doc:meta])* $name:ident, $name_mut:ident, $field:ident: $ty:ty, $len:ident;)*) => {$(
        $(#[$doc])*
        pub fn $name(&self) -> &[$ty] {
            unsafe { rows(self.raw().$field, self.$len()) }
        }
        $(#[$doc])*
        pub fn $name_mut(&mut self) -> &mut [$ty] {
            unsafe { rows_mut(self.raw().$field, self.$len()) }
        }
    )*};
}

impl Model {
    /// Load and compile an MJCF file. Checks the library version first.
    pub fn from_xml_file(path: impl AsRef<Path>) -> Result<Model> {
        crate::check_version()?;
        let path = path.as_ref();
        let load_err = |message: String| Error::Load { path: path.to_path_buf(), message };
        if let Err(e) = std::fs::metadata(path) {
            return Err(load_err(format!("cannot read model file: {e}")));
        }
        let cpath = CString::new(path.as_os_str().as_bytes()).map_err(|_| load_err("path contains a NUL byte".into()))?;
        let mut out = std::ptr::null_mut();
        let mut err = [0 as c_char; sys::XVAL_MSG];
        let rc = unsafe { sys::xval_load_xml(cpath.as_ptr(), &mut out, err.as_mut_ptr(), err.len() as c_int) };
        match NonNull::new(out) {
            Some(ptr) if rc == 0 => Ok(Model { ptr }),
            _ => Err(load_err(c_msg(&err))),
        }
    }

    /// Load and compile MJCF text. It is written to a temporary file in `std::env::temp_dir()`
    /// (removed afterwards), so relative asset paths would resolve there: use `from_xml_file`
    /// for models with assets. Errors report the path as `<xml string>`.
    pub fn from_xml_str(xml: &str) -> Result<Model> {
        let load_err = |message: String| Error::Load { path: PathBuf::from("<xml string>"), message };
        let mut file = tempfile::Builder::new()
            .prefix("xval-mjcf-")
            .suffix(".xml")
            .tempfile_in(std::env::temp_dir())
            .map_err(|e| load_err(format!("cannot create temporary file: {e}")))?;
        file.write_all(xml.as_bytes()).and_then(|_| file.flush()).map_err(|e| load_err(format!("cannot write temporary file: {e}")))?;
        Model::from_xml_file(file.path()).map_err(|e| match e {
            Error::Load { message, .. } => load_err(message),
            other => other,
        })
        // `file` is removed here.
    }

    /// Raw pointer, for calls this wrapper does not cover.
    pub fn as_ptr(&self) -> *const sys::mjModel {
        self.ptr.as_ptr()
    }

    /// Raw mutable pointer. The caller keeps the model consistent.
    pub fn as_mut_ptr(&mut self) -> *mut sys::mjModel {
        self.ptr.as_ptr()
    }

    pub(crate) fn raw(&self) -> &sys::mjModel {
        unsafe { self.ptr.as_ref() }
    }

    fn raw_mut(&mut self) -> &mut sys::mjModel {
        unsafe { self.ptr.as_mut() }
    }

    /// Recompute derived constants (`mj_setConst`, on a scratch `mjData`): needed after
    /// editing masses, inertias or `qpos0`.
    pub fn set_const(&mut self) -> Result<()> {
        let mut err = [0 as c_char; sys::XVAL_MSG];
        match unsafe { sys::xval_set_const(self.ptr.as_ptr(), err.as_mut_ptr(), err.len() as c_int) } {
            0 => Ok(()),
            _ => Err(Error::Engine { message: c_msg(&err) }),
        }
    }

    // ---- sizes ---------------------------------------------------------------------------
    sizes! {
        /// Generalized coordinates (dim qpos).
        nq,
        /// Degrees of freedom (dim qvel).
        nv,
        /// Actuators (dim ctrl).
        nu,
        /// Activation states (dim act).
        na,
        /// Bodies, including the world body 0.
        nbody,
        njnt, ngeom, nsite, neq, nsensor, ntendon,
        /// Scalars in `Data::sensordata()`.
        nsensordata,
    }

    // ---- options -------------------------------------------------------------------------
    pub fn timestep(&self) -> f64 {
        self.raw().opt.timestep
    }
    pub fn set_timestep(&mut self, h: f64) {
        self.raw_mut().opt.timestep = h;
    }

    pub fn integrator(&self) -> Integrator {
        match self.raw().opt.integrator as u32 {
            sys::mjINT_EULER => Integrator::Euler,
            sys::mjINT_RK4 => Integrator::RK4,
            _ => Integrator::Implicit,
        }
    }

    pub fn set_integrator(&mut self, i: Integrator) {
        self.raw_mut().opt.integrator = (match i {
            Integrator::Euler => sys::mjINT_EULER,
            Integrator::RK4 => sys::mjINT_RK4,
            Integrator::Implicit => sys::mjINT_IMPLICIT,
        }) as c_int;
    }

    pub fn gravity(&self) -> [f64; 3] {
        self.raw().opt.gravity
    }
    pub fn set_gravity(&mut self, g: [f64; 3]) {
        self.raw_mut().opt.gravity = g;
    }

    /// The medium's `<option density viscosity wind>`: nonzero, MuJoCo adds fluid forces.
    pub fn fluid(&self) -> (f64, f64, [f64; 3]) {
        let o = &self.raw().opt;
        (o.density, o.viscosity, o.wind)
    }

    /// `<flag energy="enable"/>`: MuJoCo fills `d->energy`.
    pub fn energy_enabled(&self) -> bool {
        self.raw().opt.enableflags & sys::mjENBL_ENERGY as c_int != 0
    }

    /// `<flag contact="disable"/>`.
    pub fn contact_disabled(&self) -> bool {
        self.raw().opt.disableflags & sys::mjDSBL_CONTACT as c_int != 0
    }

    /// The `<flag>` attributes set away from MuJoCo's default: `(name, "disable")` for each
    /// set bit of `disableflags`, `(name, "enable")` for each set bit of `enableflags`, in
    /// MuJoCo's order (mjmodel.h).
    pub fn nondefault_flags(&self) -> Vec<(&'static str, &'static str)> {
        const DISABLE: [&str; 13] = [
            "constraint",
            "equality",
            "frictionloss",
            "limit",
            "contact",
            "passive",
            "gravity",
            "clampctrl",
            "warmstart",
            "filterparent",
            "actuation",
            "refsafe",
            "sensor",
        ];
        const ENABLE: [&str; 5] = ["override", "energy", "fwdinv", "sensornoise", "multiccd"];
        let (d, e) = (self.raw().opt.disableflags as u32, self.raw().opt.enableflags as u32);
        let set = |bits: u32, names: &'static [&'static str], how: &'static str| {
            names.iter().enumerate().filter(move |(k, _)| bits & (1 << k) != 0).map(move |(_, n)| (*n, how))
        };
        set(d, &DISABLE, "disable").chain(set(e, &ENABLE, "enable")).collect()
    }

    // ---- names ---------------------------------------------------------------------------
    /// `mj_name2id`; `None` if absent (or the name contains a NUL).
    pub fn id(&self, kind: Obj, name: &str) -> Option<usize> {
        let c = CString::new(name).ok()?;
        let id = unsafe { sys::mj_name2id(self.as_ptr(), kind.raw(), c.as_ptr()) };
        usize::try_from(id).ok()
    }

    /// Like [`Model::id`], but a missing name is `Error::NotFound`.
    pub fn require(&self, kind: Obj, name: &str) -> Result<usize> {
        self.id(kind, name).ok_or_else(|| Error::NotFound { kind: kind.name(), name: name.to_string() })
    }

    /// `mj_id2name`; `""` for an unnamed object. Panics if `i` is out of range.
    pub fn name(&self, kind: Obj, i: usize) -> &str {
        let n = match kind {
            Obj::Body => self.nbody(),
            Obj::Joint => self.njnt(),
            Obj::Geom => self.ngeom(),
            Obj::Site => self.nsite(),
            Obj::Actuator => self.nu(),
            Obj::Sensor => self.nsensor(),
            Obj::Equality => self.neq(),
            Obj::Tendon => self.ntendon(),
        };
        assert!(i < n, "{} index {i} out of range (count {n})", kind.name());
        let p = unsafe { sys::mj_id2name(self.as_ptr(), kind.raw(), i as c_int) };
        if p.is_null() {
            return "";
        }
        // Names live in m->names for the model's lifetime.
        unsafe { std::ffi::CStr::from_ptr(p) }.to_str().unwrap_or("")
    }

    lookups! {
        body_id, body_name: Body;
        joint_id, joint_name: Joint;
        actuator_id, actuator_name: Actuator;
        equality_id, equality_name: Equality;
        site_id, site_name: Site;
        geom_id, geom_name: Geom;
        sensor_id, sensor_name: Sensor;
        tendon_id, tendon_name: Tendon;
    }

    // ---- joint and sensor facts (panic if out of range, like slice indexing) -------------
    pub fn jnt_type(&self, i: usize) -> JointType {
        let types: &[c_int] = unsafe { rows(self.raw().jnt_type, self.njnt()) };
        match types[i] as u32 {
            sys::mjJNT_FREE => JointType::Free,
            sys::mjJNT_BALL => JointType::Ball,
            sys::mjJNT_SLIDE => JointType::Slide,
            _ => JointType::Hinge,
        }
    }
    pub fn jnt_qposadr(&self, i: usize) -> usize {
        self.int_at(self.raw().jnt_qposadr, self.njnt(), i)
    }
    pub fn jnt_dofadr(&self, i: usize) -> usize {
        self.int_at(self.raw().jnt_dofadr, self.njnt(), i)
    }
    pub fn jnt_bodyid(&self, i: usize) -> usize {
        self.int_at(self.raw().jnt_bodyid, self.njnt(), i)
    }
    /// Joint axis in the body frame.
    pub fn jnt_axis(&self, i: usize) -> [f64; 3] {
        let r: &[_] = unsafe { rows::<[f64; 3], _>(self.raw().jnt_axis, self.njnt()) };
        r[i]
    }
    /// Joint anchor in the body frame.
    pub fn jnt_pos(&self, i: usize) -> [f64; 3] {
        let r: &[_] = unsafe { rows::<[f64; 3], _>(self.raw().jnt_pos, self.njnt()) };
        r[i]
    }
    pub fn body_parentid(&self, i: usize) -> usize {
        self.int_at(self.raw().body_parentid, self.nbody(), i)
    }
    /// Start of sensor `i` in `Data::sensordata()`.
    pub fn sensor_adr(&self, i: usize) -> usize {
        self.int_at(self.raw().sensor_adr, self.nsensor(), i)
    }
    pub fn sensor_dim(&self, i: usize) -> usize {
        self.int_at(self.raw().sensor_dim, self.nsensor(), i)
    }

    /// Whether actuator `i` clamps its control to `ctrlrange` (`ctrllimited`).
    pub fn actuator_ctrllimited(&self, i: usize) -> bool {
        let r: &[u8] = unsafe { rows(self.raw().actuator_ctrllimited, self.nu()) };
        r[i] != 0
    }

    /// Whether actuator `i` applies its control as a plain force: no activation dynamics
    /// (`dyntype` none), a fixed gain and no bias (`gaintype` fixed, `biastype` none), as a
    /// `<motor>` is. Its force along its transmission is then `gainprm[0] * ctrl`.
    pub fn actuator_is_plain(&self, i: usize) -> bool {
        self.int_at(self.raw().actuator_dyntype, self.nu(), i) == sys::mjDYN_NONE as usize
            && self.int_at(self.raw().actuator_gaintype, self.nu(), i) == sys::mjGAIN_FIXED as usize
            && self.int_at(self.raw().actuator_biastype, self.nu(), i) == sys::mjBIAS_NONE as usize
    }

    /// Whether joint `i` has a range limit (`limited`), which adds constraint forces when reached.
    pub fn jnt_limited(&self, i: usize) -> bool {
        let r: &[u8] = unsafe { rows(self.raw().jnt_limited, self.njnt()) };
        r[i] != 0
    }

    /// Whether tendon `i` has a length limit (`limited`).
    pub fn tendon_limited(&self, i: usize) -> bool {
        let r: &[u8] = unsafe { rows(self.raw().tendon_limited, self.ntendon()) };
        r[i] != 0
    }

    /// Actuator `i`'s fixed gain (`gainprm[0]`).
    pub fn actuator_gain(&self, i: usize) -> f64 {
        let r: &[[f64; sys::mjNGAIN as usize]] = unsafe { rows(self.raw().actuator_gainprm, self.nu()) };
        r[i][0]
    }

    fn int_at(&self, p: *mut c_int, n: usize, i: usize) -> usize {
        let r: &[c_int] = unsafe { rows(p, n) };
        r[i] as usize
    }

    // ---- editable parameter arrays (call `set_const` after mass/inertia/qpos0 edits) -----
    model_array! {
        /// Body masses (nbody).
        body_mass, body_mass_mut, body_mass: f64, nbody;
        /// Principal inertias in the inertial frame (nbody).
        body_inertia, body_inertia_mut, body_inertia: [f64; 3], nbody;
        /// Inertial frame orientation in the body frame, quaternion (w, x, y, z) (nbody).
        body_iquat, body_iquat_mut, body_iquat: [f64; 4], nbody;
        /// Inertial frame (centre of mass) position in the body frame (nbody).
        body_ipos, body_ipos_mut, body_ipos: [f64; 3], nbody;
        /// Body frame position in the parent frame (nbody).
        body_pos, body_pos_mut, body_pos: [f64; 3], nbody;
        /// Mean inverse inertia at qpos0, translational and rotational (nbody; `set_const`
        /// recomputes it): MuJoCo 2.2.2's `diagApprox` of a connect row is the sum of its two
        /// bodies' translational values.
        body_invweight0, body_invweight0_mut, body_invweight0: [f64; 2], nbody;
        /// Joint stiffness (njnt).
        jnt_stiffness, jnt_stiffness_mut, jnt_stiffness: f64, njnt;
        /// Spring reference configuration (nq).
        qpos_spring, qpos_spring_mut, qpos_spring: f64, nq;
        /// Reference configuration (nq).
        qpos0, qpos0_mut, qpos0: f64, nq;
        /// Viscous damping per dof (nv).
        dof_damping, dof_damping_mut, dof_damping: f64, nv;
        /// Armature inertia per dof (nv).
        dof_armature, dof_armature_mut, dof_armature: f64, nv;
        /// Actuator gear (nu x 6).
        actuator_gear, actuator_gear_mut, actuator_gear: [f64; 6], nu;
        /// Equality solref (neq x mjNREF).
        eq_solref, eq_solref_mut, eq_solref: [f64; sys::mjNREF as usize], neq;
        /// Equality solimp (neq x mjNIMP).
        eq_solimp, eq_solimp_mut, eq_solimp: [f64; sys::mjNIMP as usize], neq;
        /// Equality data (neq x mjNEQDATA).
        eq_data, eq_data_mut, eq_data: [f64; sys::mjNEQDATA as usize], neq;
        /// Geom size (ngeom x 3).
        geom_size, geom_size_mut, geom_size: [f64; 3], ngeom;
        /// Site position in its body's frame (nsite x 3).
        site_pos, site_pos_mut, site_pos: [f64; 3], nsite;
        /// Tendon stiffness (ntendon).
        tendon_stiffness, tendon_stiffness_mut, tendon_stiffness: f64, ntendon;
        /// Tendon spring rest length (ntendon; 2.2.2 has a single value).
        tendon_lengthspring, tendon_lengthspring_mut, tendon_lengthspring: f64, ntendon;
        /// Tendon damping (ntendon).
        tendon_damping, tendon_damping_mut, tendon_damping: f64, ntendon;
        /// Dry friction per dof (nv).
        dof_frictionloss, dof_frictionloss_mut, dof_frictionloss: f64, nv;
        /// Tendon dry friction (ntendon).
        tendon_frictionloss, tendon_frictionloss_mut, tendon_frictionloss: f64, ntendon;
    }
}
