//! Generates bindings for the installed MuJoCo 2.2.2 headers and compiles the C error shim.
//!
//! Debian ships no pkg-config file for MuJoCo, so the paths default to the Debian layout and
//! can be overridden with `MUJOCO_INCLUDE_DIR` (the directory that contains `mujoco/mujoco.h`)
//! and `MUJOCO_LIB_DIR` (the directory that contains `libmujoco.so`).
use std::env;
use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-env-changed=MUJOCO_INCLUDE_DIR");
    println!("cargo:rerun-if-env-changed=MUJOCO_LIB_DIR");
    println!("cargo:rerun-if-changed=csrc/shim.c");
    println!("cargo:rerun-if-changed=build.rs");

    let include = PathBuf::from(env::var("MUJOCO_INCLUDE_DIR").unwrap_or_else(|_| "/usr/include".into()));
    let lib = env::var("MUJOCO_LIB_DIR").unwrap_or_else(|_| "/usr/lib/x86_64-linux-gnu".into());
    let header = include.join("mujoco/mujoco.h");
    assert!(header.exists(), "MuJoCo header not found at {} (set MUJOCO_INCLUDE_DIR)", header.display());

    // The shim first, so that its static library precedes -lmujoco on the link line.
    cc::Build::new().file("csrc/shim.c").include(&include).flag_if_supported("-std=c11").warnings(true).compile("xval_mujoco_shim");

    println!("cargo:rustc-link-search=native={lib}");
    println!("cargo:rustc-link-lib=dylib=mujoco");
    println!("cargo:include={}", include.display());

    let bindings = bindgen::Builder::default()
        .header(header.to_string_lossy())
        .clang_arg(format!("-I{}", include.display()))
        .allowlist_function("mj_.*|mju_.*|mjd_.*")
        .allowlist_type("mjt.*|mjModel_?|mjData_?|mjOption_?|mjVFS_?|mjWarningStat_?|mjContact_?|mjSolverStat_?|mjTimerStat_?|mjLROpt_?|mjStatistic_?|mjVisual_?|mjf.*")
        .allowlist_var("mj.*|mjcb_.*|mju_user_.*")
        .default_enum_style(bindgen::EnumVariation::Consts)
        .prepend_enum_name(false)
        .derive_default(true)
        .layout_tests(true)
        .generate_comments(false)
        .parse_callbacks(Box::new(bindgen::CargoCallbacks::new()))
        .generate()
        .expect("bindgen failed on mujoco.h");
    let out = PathBuf::from(env::var("OUT_DIR").unwrap()).join("bindings.rs");
    bindings.write_to_file(out).expect("cannot write bindings");
}
