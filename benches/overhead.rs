//! `make bench`: the suite's wall time on one and two jobs against a bare `mj_step` loop over the
//! same models for the same number of steps, measured in one run. The last two lines are the
//! harness overhead ratio (suite on one job / bare stepping) and the parallel speed-up.

use std::process::Command;
use std::time::Instant;
use xval::config::SystemConfig;
use xval::engine::Engine;
use xval::Sources;

fn suite(jobs: &str, out: &std::path::Path) -> f64 {
    let t = Instant::now();
    let st = Command::new(env!("CARGO_BIN_EXE_validate"))
        .args(["all", "--quiet", "--jobs", jobs, "--out", out.to_str().unwrap()])
        .status()
        .expect("validate runs");
    assert!(st.success(), "validate all --jobs {jobs} failed: {st}");
    t.elapsed().as_secs_f64()
}

/// Steps each run's own model with raw `mj_step` (no callbacks, no checks) for exactly the
/// number of steps the suite took on that run (`runs[].engine_steps`: its timestep ladder and
/// penalty rungs, which stop early at a run's stop event), so both sides count the same steps.
fn bare(src: &Sources, summary: &serde_json::Value) -> (f64, u64) {
    let mut steps = 0u64;
    let mut secs = 0.0;
    let systems = xval_systems::all();
    for r in summary["runs"].as_array().expect("runs[]") {
        let (id, name) = (r["system"].as_str().unwrap(), r["run"].as_str().unwrap());
        let n = r["engine_steps"].as_u64().unwrap();
        let sys = *systems.iter().find(|s| s.id() == id).expect("a registered system");
        let cfg = SystemConfig::load(&src.toml(id)).expect("data file");
        let run = &cfg.runs[name];
        let bound = sys.bind(&run.params, &cfg.params[&run.params]).expect("params");
        let engine = Engine::load(sys, &*bound, &src.mjcf(id), run.timestep).expect("model");
        let mut data = mujoco::Data::new(&engine.model).expect("data");
        let (m, d) = (engine.model.as_ptr(), data.as_mut_ptr());
        let t = Instant::now();
        for _ in 0..n {
            // SAFETY: m and d are valid for the loop; a well-posed model does not error.
            unsafe { mujoco::sys::mj_step(m, d) };
        }
        secs += t.elapsed().as_secs_f64();
        steps += n;
    }
    (secs, steps)
}

fn main() {
    // `cargo bench` passes --bench; nothing to filter.
    let src = Sources { mjcf_dir: xval_systems::mjcf_dir(), data_dir: xval_systems::data_dir() };
    let dir = tempfile::tempdir().expect("temp dir");
    let t1 = suite("1", &dir.path().join("j1"));
    let t2 = suite("2", &dir.path().join("j2"));
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("j1/summary.json")).expect("summary")).expect("json");
    let suite_steps: u64 = summary["runs"].as_array().unwrap().iter().map(|r| r["engine_steps"].as_u64().unwrap()).sum();
    let (tb, bare_steps) = bare(&src, &summary);
    println!("machine: {} cores", std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    println!("validate all --jobs 1: {t1:.2} s");
    println!("validate all --jobs 2: {t2:.2} s");
    println!("engine steps: suite {suite_steps}, bare loop {bare_steps}");
    println!("bare mj_step loop: {tb:.2} s ({:.2} us/step)", tb / bare_steps as f64 * 1e6);
    println!("overhead ratio (suite on 1 job / bare stepping): {:.2}", t1 / tb);
    println!("parallel speed-up (jobs 1 / jobs 2): {:.2}", t1 / t2);
}
