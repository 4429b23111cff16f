//! Safe wrapper over MuJoCo 2.2.2 for cross-validation runs.
//!
//! * Errors: every MuJoCo call that can raise `mju_error` runs inside the C shim's
//!   setjmp guard (crate `mujoco-sys`), so an engine error is `Err(Error::Engine)`, never
//!   `exit()`. Model loading errors carry MuJoCo's message (file and line).
//! * Warnings: `step()`/`forward()` fail with `Error::Warning` when MuJoCo raises any warning
//!   during the call. This matters for `BADQACC`, after which MuJoCo silently resets the state.
//! * No `MUJOCO_LOG.TXT`: the shim replaces MuJoCo's default error and warning handlers.
//! * Callbacks: `mjcb_control`/`mjcb_passive` dispatch to closures owned by the `Data` that is
//!   stepping on the current thread; panics are caught and returned as `Error::Callback`.
mod data;
mod error;
mod model;
mod raw;

pub use data::{Data, Hook, HookFn};
pub use error::{Error, Result, Warning};
pub use model::{Integrator, JointType, Model, Obj};
pub use mujoco_sys as sys;

/// The MuJoCo version these bindings were generated and validated for (`mj_version()`).
pub const REQUIRED_VERSION: i32 = 222;

const _: () = assert!(sys::mjVERSION_HEADER as i32 == REQUIRED_VERSION, "headers are not MuJoCo 2.2.2");

/// Version of the loaded libmujoco (`mj_version()`, e.g. 222).
pub fn version() -> i32 {
    unsafe { sys::mj_version() }
}

/// Fails with `Error::Version` unless the loaded library is MuJoCo 2.2.2. Also installs the
/// shim's process-global error/warning handlers.
pub fn check_version() -> Result<()> {
    unsafe { sys::xval_init() };
    match version() {
        REQUIRED_VERSION => Ok(()),
        found => Err(Error::Version { found, required: REQUIRED_VERSION }),
    }
}

/// Raises `mju_error` inside the guard; exists so tests can exercise the error trap.
#[doc(hidden)]
pub fn force_error_for_tests() -> Result<()> {
    let mut err = [0 as std::os::raw::c_char; sys::XVAL_MSG];
    match unsafe { sys::xval_force_error(err.as_mut_ptr(), err.len() as _) } {
        0 => Ok(()),
        _ => Err(Error::Engine { message: error::c_msg(&err) }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn version_is_222() {
        assert_eq!(version(), 222);
        assert_eq!(check_version(), Ok(()));
    }

    #[test]
    fn forced_error_is_an_engine_error() {
        let e = force_error_for_tests().unwrap_err();
        assert_eq!(e, Error::Engine { message: "forced error for tests".into() });
    }
}
