//! The course systems. Each module is named by the system's id and holds its stages, each beside
//! the seed lines it transcribes; its parameters, runs and tolerances are in `<id>.toml` beside
//! it, and its MJCF model in `mjcf/<id>.xml` at the workspace root.
//!
//! To add a system: write the module and its TOML and MJCF, and list it in [`all`]
//! (CONTRIBUTING.md walks through it; `cargo run --bin scaffold -- <id>` writes the three files
//! from the teaching example in [`examples`]).

pub mod example_pendulum;
pub mod fin_p1_slider_pendulum_chord_spring;
pub mod fin_p3_shopping_cart_reverse;
pub mod fin_p4_disk_rolling_around_post;
pub mod hw_p1_cart_spring_pendulum;
pub mod hw_p2_cart_spring_bar;
pub mod hw_p3_cart_elastic_pendulum;
pub mod hw_p4_vertical_slider_pendulum;
pub mod hw_p5_cart_rolling_cylinder;
pub mod lab1_spring_pendulum;
pub mod lab2_slotted_disk;
pub mod lab3_crank_piston;
pub mod lab4_half_car;
pub mod lab5_common;
#[cfg(test)]
mod lab5_derivation;
pub mod lab5_trailer;
pub mod lab5_trailer_noslip;
pub mod mid_p1_cart_on_circle_pendulum;
pub mod mid_p2_rolling_disk_slot_spring;
pub mod text_p7_2e_torque_free_spin;

use xval::DynSystem;

/// The data files and models the binary carries (`build.rs`): the defaults of an installed
/// `validate`, written to a private folder at start ([`write_embedded`]).
mod embedded {
    include!(concat!(env!("OUT_DIR"), "/embedded.rs"));
}
pub use embedded::{DATA_FILES, MJCF_FILES};

/// Writes the embedded files into `dir` (which must exist): the data files into `dir/data`, the
/// models into `dir/mjcf`; returns the two folders.
pub fn write_embedded(dir: &std::path::Path) -> std::io::Result<(std::path::PathBuf, std::path::PathBuf)> {
    let (data, mjcf) = (dir.join("data"), dir.join("mjcf"));
    for (sub, files) in [(&data, DATA_FILES), (&mjcf, MJCF_FILES)] {
        std::fs::create_dir(sub)?;
        for (name, bytes) in files {
            std::fs::write(sub.join(name), bytes)?;
        }
    }
    Ok((data, mjcf))
}

/// Every registered system, in report order.
pub fn all() -> Vec<&'static dyn DynSystem> {
    vec![
        &lab1_spring_pendulum::SYSTEM,
        &hw_p1_cart_spring_pendulum::SYSTEM,
        &hw_p2_cart_spring_bar::SYSTEM,
        &hw_p3_cart_elastic_pendulum::SYSTEM,
        &hw_p4_vertical_slider_pendulum::SYSTEM,
        &hw_p5_cart_rolling_cylinder::SYSTEM,
        &mid_p1_cart_on_circle_pendulum::SYSTEM,
        &mid_p2_rolling_disk_slot_spring::SYSTEM,
        &fin_p1_slider_pendulum_chord_spring::SYSTEM,
        &text_p7_2e_torque_free_spin::SYSTEM,
        &fin_p4_disk_rolling_around_post::SYSTEM,
        &lab2_slotted_disk::SYSTEM,
        &lab3_crank_piston::SYSTEM,
        &fin_p3_shopping_cart_reverse::SYSTEM,
        &lab4_half_car::SYSTEM,
        &lab5_trailer::SYSTEM,
        &lab5_trailer_noslip::SYSTEM,
    ]
}

/// The teaching examples (CONTRIBUTING.md): systems that show how one is written, not course
/// systems, so they are kept out of [`all`] and its reports and baseline.
pub fn examples() -> Vec<&'static dyn DynSystem> {
    vec![&example_pendulum::SYSTEM]
}

/// The folder holding the systems' data files in the source tree (tests and tools; the binary
/// uses the embedded copies).
pub fn data_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// The folder holding the MJCF models in the source tree (tests and tools).
pub fn mjcf_dir() -> std::path::PathBuf {
    std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../mjcf")).canonicalize().unwrap_or_else(|_| "mjcf".into())
}
