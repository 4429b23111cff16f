//! Raw FFI to MuJoCo 2.2.2 (bindgen over the installed `mujoco.h`) plus the `xval_*` C shim.
//!
//! Everything here is `unsafe`; use the `mujoco` crate. The shim (csrc/shim.c) traps
//! `mju_error` with setjmp/longjmp so no MuJoCo error can `exit()` the process or write
//! `MUJOCO_LOG.TXT`. The guarded `xval_*` wrappers return 0 on success, or 1 with MuJoCo's
//! message copied (NUL-terminated, truncated) into `err[..errsz]`.
//!
//! A longjmp must never cross Rust frames. `mjcb_control` / `mjcb_passive` run Rust code from
//! inside `mj_step`, so those callbacks must not call MuJoCo functions that can raise `mju_error`.
#![allow(non_upper_case_globals, non_camel_case_types, non_snake_case, dead_code)]
#![allow(clippy::all)]

include!(concat!(env!("OUT_DIR"), "/bindings.rs"));

use std::os::raw::{c_char, c_int, c_ulong};

/// Size the shim uses for its message buffers; caller buffers of this size never truncate.
pub const XVAL_MSG: usize = 1024;

extern "C" {
    /// Installs the process-global error/warning handlers once (thread-safe, idempotent).
    pub fn xval_init();
    /// The shim's error handler: longjmps to the calling thread's guard; aborts if none.
    pub fn xval_error_handler(msg: *const c_char);
    /// The shim's warning handler: records the text in a thread-local buffer.
    pub fn xval_warning_handler(msg: *const c_char);
    /// Number of warnings this thread's handler has seen (a sequence number).
    pub fn xval_warning_seq() -> c_ulong;
    /// Copies this thread's most recent warning text.
    pub fn xval_last_warning(buf: *mut c_char, bufsz: c_int);

    pub fn xval_load_xml(file: *const c_char, out: *mut *mut mjModel, err: *mut c_char, errsz: c_int) -> c_int;
    pub fn xval_make_data(m: *const mjModel, out: *mut *mut mjData, err: *mut c_char, errsz: c_int) -> c_int;
    pub fn xval_step(m: *const mjModel, d: *mut mjData, err: *mut c_char, errsz: c_int) -> c_int;
    pub fn xval_step_n(m: *const mjModel, d: *mut mjData, n: u64, err: *mut c_char, errsz: c_int) -> c_int;
    pub fn xval_forward(m: *const mjModel, d: *mut mjData, err: *mut c_char, errsz: c_int) -> c_int;
    pub fn xval_reset_data(m: *const mjModel, d: *mut mjData, err: *mut c_char, errsz: c_int) -> c_int;
    /// `mj_setConst` on a scratch `mjData` that the shim frees.
    pub fn xval_set_const(m: *mut mjModel, err: *mut c_char, errsz: c_int) -> c_int;
    /// `mjd_transitionFD`; any of A, B, C, D may be null.
    pub fn xval_transition_fd(
        m: *const mjModel,
        d: *mut mjData,
        eps: mjtNum,
        centered: c_int,
        A: *mut mjtNum,
        B: *mut mjtNum,
        C: *mut mjtNum,
        D: *mut mjtNum,
        err: *mut c_char,
        errsz: c_int,
    ) -> c_int;
    /// Calls `mju_error("forced error for tests")` inside a guard.
    pub fn xval_force_error(err: *mut c_char, errsz: c_int) -> c_int;

    pub fn _mjPRIVATE__get_tls_error_fn() -> Option<unsafe extern "C" fn(*const c_char)>;
    pub fn _mjPRIVATE__set_tls_error_fn(h: Option<unsafe extern "C" fn(*const c_char)>);
    pub fn _mjPRIVATE__get_tls_warning_fn() -> Option<unsafe extern "C" fn(*const c_char)>;
    pub fn _mjPRIVATE__set_tls_warning_fn(h: Option<unsafe extern "C" fn(*const c_char)>);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_and_library_agree() {
        assert_eq!(mjVERSION_HEADER, 222);
        assert_eq!(unsafe { mj_version() }, mjVERSION_HEADER as i32);
    }

    #[test]
    fn forced_error_is_trapped() {
        let mut buf = [0 as c_char; XVAL_MSG];
        let rc = unsafe { xval_force_error(buf.as_mut_ptr(), buf.len() as c_int) };
        assert_eq!(rc, 1);
        let msg = unsafe { std::ffi::CStr::from_ptr(buf.as_ptr()) }.to_string_lossy();
        assert_eq!(msg, "forced error for tests");
        // The thread's handler is ours from the first guard on (set once, not per call), and
        // a second error after the guard was left is trapped as the first was.
        assert!(unsafe { _mjPRIVATE__get_tls_error_fn() }.is_some());
        let rc = unsafe { xval_force_error(buf.as_mut_ptr(), buf.len() as c_int) };
        assert_eq!(rc, 1);
    }
}
