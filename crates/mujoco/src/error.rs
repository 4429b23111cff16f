//! Error types. Every MuJoCo failure mode comes back as one of these, never as exit()/abort.
use std::path::PathBuf;

/// Result alias for this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// What went wrong in a MuJoCo call.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The loaded libmujoco is not the version the bindings were generated for.
    #[error("MuJoCo version {found} found, {required} required")]
    Version { found: i32, required: i32 },
    /// Model loading failed; `message` is MuJoCo's own text (it names file and line).
    #[error("cannot load model {}: {message}", path.display())]
    Load { path: PathBuf, message: String },
    /// A trapped `mju_error`.
    #[error("MuJoCo error: {message}")]
    Engine { message: String },
    /// A warning was raised during a step/forward. `time` is the simulation time at the start of
    /// that call: for `BadQacc` MuJoCo has already reset the state (and time) when this returns.
    #[error("MuJoCo warning {kind} at t = {time} (info {info}): {message}")]
    Warning { kind: Warning, time: f64, info: i32, message: String },
    /// A Rust callback panicked during a step; the panic was caught at the FFI boundary.
    #[error("callback panicked: {message}")]
    Callback { message: String },
    /// An input slice had the wrong length.
    #[error("{what}: expected length {expected}, got {got}")]
    Size { what: &'static str, expected: usize, got: usize },
    /// A named object does not exist in the model.
    #[error("no {kind} named {name:?} in the model")]
    NotFound { kind: &'static str, name: String },
}

/// MuJoCo's warning kinds (`mjtWarning`), in `d->warning[]` order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Warning {
    Inertia,
    ContactFull,
    CnstrFull,
    VgeomFull,
    BadQpos,
    BadQvel,
    BadQacc,
    BadCtrl,
}

impl Warning {
    /// Number of warning kinds (`mjNWARNING`).
    pub const COUNT: usize = mujoco_sys::mjNWARNING as usize;
    /// All kinds, indexed like `d->warning[]`.
    pub const ALL: [Warning; Self::COUNT] = [
        Warning::Inertia,
        Warning::ContactFull,
        Warning::CnstrFull,
        Warning::VgeomFull,
        Warning::BadQpos,
        Warning::BadQvel,
        Warning::BadQacc,
        Warning::BadCtrl,
    ];

    /// The `mjtWarning` index.
    pub fn index(self) -> usize {
        self as usize
    }

    /// MuJoCo's name without the `mjWARN_` prefix, e.g. `"BADQACC"`.
    pub fn name(self) -> &'static str {
        match self {
            Warning::Inertia => "INERTIA",
            Warning::ContactFull => "CONTACTFULL",
            Warning::CnstrFull => "CNSTRFULL",
            Warning::VgeomFull => "VGEOMFULL",
            Warning::BadQpos => "BADQPOS",
            Warning::BadQvel => "BADQVEL",
            Warning::BadQacc => "BADQACC",
            Warning::BadCtrl => "BADCTRL",
        }
    }
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Turn a NUL-terminated C buffer into a String (lossy, trailing whitespace trimmed).
pub(crate) fn c_msg(buf: &[std::os::raw::c_char]) -> String {
    let bytes: Vec<u8> = buf.iter().take_while(|&&c| c != 0).map(|&c| c as u8).collect();
    String::from_utf8_lossy(&bytes).trim_end().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warning_order_matches_mjtwarning() {
        use mujoco_sys as s;
        assert_eq!(Warning::Inertia.index(), s::mjWARN_INERTIA as usize);
        assert_eq!(Warning::ContactFull.index(), s::mjWARN_CONTACTFULL as usize);
        assert_eq!(Warning::CnstrFull.index(), s::mjWARN_CNSTRFULL as usize);
        assert_eq!(Warning::VgeomFull.index(), s::mjWARN_VGEOMFULL as usize);
        assert_eq!(Warning::BadQpos.index(), s::mjWARN_BADQPOS as usize);
        assert_eq!(Warning::BadQvel.index(), s::mjWARN_BADQVEL as usize);
        assert_eq!(Warning::BadQacc.index(), s::mjWARN_BADQACC as usize);
        assert_eq!(Warning::BadCtrl.index(), s::mjWARN_BADCTRL as usize);
        for (i, w) in Warning::ALL.iter().enumerate() {
            assert_eq!(w.index(), i);
        }
        assert_eq!(Warning::BadQacc.to_string(), "BADQACC");
    }

    #[test]
    fn c_msg_stops_at_nul() {
        let buf = [b'h' as _, b'i' as _, b'\n' as _, 0, b'x' as _];
        assert_eq!(c_msg(&buf), "hi");
    }
}
