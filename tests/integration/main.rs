//! The integration tests, linked as one binary (as large Rust workspaces do): each module was
//! its own test crate, and each crate linked the whole workspace again. One binary links once.
//!
//! Run one module with `cargo test --test integration <module>::`, e.g. `html::`.

// `!(a <= b)` is deliberate, as in the harness: it is true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod alloc;
mod approximations;
mod bad_input;
mod cli;
mod diagnosis;
mod example_system;
mod full_run;
mod fuzz_inputs;
mod generic_runs;
mod html;
mod install;
mod layers;
mod registry;
mod scaffold;
