//! `make bench`: the suite's wall time on one and two jobs against a bare `mj_step` loop over the
//! same models for the same number of steps (the same runs: initial states, inputs, force
//! callbacks), measured in one run. The last two lines are the harness overhead ratio and the
//! parallel speed-up.
//!
//! This 2-core KVM guest drifts: identical work took 90-114 s from one minute to the next, more
//! than the overhead target's margin. So the overhead ratio of record is paired: each system's
//! `validate <id> --jobs 1` is timed next to the bare stepping of that system's runs, seconds
//! apart, so drift falls on both alike, and the sums are compared. The sum of per-system runs is
//! the whole run's work plus a process start, data-file parse and report set per system, so it
//! can only overstate the overhead. `validate all --jobs 1` and `--jobs 2` are timed whole as
//! well: the speed-up is theirs, and the whole run's own ratio is printed beside the paired one.
//! Every measurement is repeated; the best (least) time of each counts, since noise only adds time.
//! `validate all --jobs 2 --no-diagnosis` runs right after each `--jobs 2` run: their difference is
//! the diagnosis's cost; the run's own `diagnosis_seconds` (thread time inside the diagnosis) is
//! printed beside it as a share of the run's thread time. `XVAL_BENCH=diagnosis make bench` runs
//! only that part.

use std::process::Command;
use std::time::Instant;
use xval::data::config::SystemConfig;
use xval::sim::engine::Engine;
use xval::Sources;

/// Seconds of `validate <which> --quiet --jobs <jobs> --out <out>`.
fn suite(which: &str, jobs: &str, out: &std::path::Path) -> f64 {
    suite_with(which, jobs, out, &[])
}

/// [`suite`] with extra flags.
fn suite_with(which: &str, jobs: &str, out: &std::path::Path, extra: &[&str]) -> f64 {
    let t = Instant::now();
    let st = Command::new(env!("CARGO_BIN_EXE_validate"))
        .args([which, "--quiet", "--jobs", jobs, "--out", out.to_str().unwrap()])
        .args(extra)
        .status()
        .expect("validate runs");
    assert!(st.success(), "validate {which} --jobs {jobs} failed: {st}");
    t.elapsed().as_secs_f64()
}

fn summary(out: &std::path::Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(out.join("summary.json")).expect("summary")).expect("json")
}

fn engine_steps(summary: &serde_json::Value) -> u64 {
    summary["runs"].as_array().unwrap().iter().map(|r| r["engine_steps"].as_u64().unwrap()).sum()
}

/// Between measurements, untimed: a suite run's 350 MB of reports are removed and the dirty
/// pages written back (`sync`), so the kernel's writeback of one measurement's files does not
/// run on this 2-core machine's cores during the next.
fn settle(dir: &std::path::Path) {
    let _ = std::fs::remove_dir_all(dir);
    let _ = Command::new("sync").status();
}

/// The engine's own stepping of the suite's runs: for every engine run the suite made (each
/// entry of `runs[].engine_rungs`: the run's own, L3, penalty and amplitude rungs), the same model at the same
/// timestep, from the run's initial state, with the run's inputs and the system's force
/// callbacks installed (they are the model's physics: lab 4's tire forces), stepped exactly as
/// many steps with plain `mj_step` under one error guard (`Data::step_n`): no recording, no
/// checks, no hand side. A run's input switch is not replayed (it changes ctrl, not the work
/// per step). Returns the seconds of stepping (model loads and set-up untimed).
fn bare(src: &Sources, summary: &serde_json::Value) -> f64 {
    let mut secs = 0.0;
    let systems = xval_systems::all();
    for r in summary["runs"].as_array().expect("runs[]") {
        let (id, name) = (r["system"].as_str().unwrap(), r["run"].as_str().unwrap());
        let sys = *systems.iter().find(|s| s.id() == id).expect("a registered system");
        let cfg = SystemConfig::load(&src.toml(id)).expect("data file");
        let p = xval::pipeline::prepare(sys, &cfg, name).expect("the suite ran this run");
        let table = &cfg.params[&p.run.params];
        for rung in r["engine_rungs"].as_array().expect("engine_rungs[]") {
            let (h, n) = (rung["timestep"].as_f64().unwrap(), rung["steps"].as_u64().unwrap());
            let (kind, value) = (rung["kind"].as_str().unwrap(), rung["value"].as_f64());
            // An amplitude rung is its own run: its scaled state, inputs and (where scaled) parameters.
            let amp = (kind == "amplitude").then(|| {
                let plan = p.amp.as_ref().expect("an amplitude rung has a plan");
                plan.rungs.iter().find(|a| Some(a.eps) == value).expect("the rung's eps is in the plan")
            });
            let bound = match (kind, value) {
                ("penalty", Some(v)) => {
                    let l = p.run.penalty.as_ref().expect("a penalty rung has a ladder");
                    let t = xval::data::config::override_params(table, l.params.iter().map(|p| (p.as_str(), v))).expect("rung params");
                    sys.bind(&p.run.params, &t).expect("rung params")
                }
                _ => sys.bind(&p.run.params, table).expect("params"),
            };
            let bound: &dyn xval::model::system::BoundParams = match amp {
                Some(a) => a.bound(&*bound),
                None => &*bound,
            };
            let (waves, y0) = match amp {
                Some(a) => (&a.waves[..], &a.y0[..]),
                None => (&p.waves[..], &p.y0[..]),
            };
            let engine = Engine::load(sys, bound, &src.mjcf(id), h).expect("model");
            let mut data = engine.data(waves).expect("data");
            engine.forward_at(&mut data, 0.0, y0).expect("initial state");
            let t = Instant::now();
            // A blow-up ends the suite's run at the same step, so none happens within n steps.
            data.step_n(n).expect("the suite stepped this run as far without error");
            let dt = t.elapsed().as_secs_f64();
            secs += dt;
        }
    }
    secs
}

/// Repetitions of each measurement; the bench reports the best (least) time of each, so a
/// stall of this shared VM in one repetition does not count (noise only adds time).
const REPS: usize = 2;

/// One system's measurements: its `validate <id> --jobs 1` and its bare stepping, per repetition.
struct Pair {
    id: &'static str,
    suite: Vec<f64>,
    bare: Vec<f64>,
    steps: u64,
}

/// `XVAL_BENCH=diagnosis`: only the diagnosis's cost, `validate all --jobs 2` with and without it,
/// REPS times (a few minutes instead of the whole bench's half hour).
fn diagnosis_only(dir: &std::path::Path) {
    let (mut with, mut without, mut inside) = (vec![], vec![], vec![]);
    for rep in 0..REPS {
        let j2 = dir.join(format!("j2-{rep}"));
        with.push(suite("all", "2", &j2));
        inside.push(summary(&j2)["diagnosis_seconds"].as_f64().unwrap_or(f64::NAN));
        settle(&j2);
        let nd = dir.join(format!("nd-{rep}"));
        without.push(suite_with("all", "2", &nd, &["--no-diagnosis"]));
        settle(&nd);
    }
    report_diagnosis(&with, &without, &inside);
}

/// The diagnosis's cost, two ways: the difference of whole runs with and without it (back to
/// back; on this drifting guest it moves by more than the cost itself), and its own thread time
/// inside each run (`diagnosis_seconds`) as a share of the run's thread time (2 workers x wall).
fn report_diagnosis(with: &[f64], without: &[f64], inside: &[f64]) {
    let best = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let all = |v: &[f64]| v.iter().map(|t| format!("{t:.2}")).collect::<Vec<_>>().join(", ");
    let (t2b, t2n) = (best(with), best(without));
    println!("repetitions: validate all --jobs 2 [{}] s; --no-diagnosis [{}] s", all(with), all(without));
    println!(
        "diagnosis cost (validate all --jobs 2 with / without it, back to back): {:.2} s of {t2b:.2} s, {:.1} %",
        t2b - t2n,
        100.0 * (t2b - t2n) / t2n
    );
    let shares: Vec<f64> = inside.iter().zip(with).map(|(d, w)| 100.0 * d / (2.0 * w)).collect();
    println!("diagnosis inside each run: [{}] thread-s, [{}] % of its thread time (2 x wall)", all(inside), all(&shares));
}

fn main() {
    // `cargo bench` passes --bench; nothing to filter.
    if std::env::var("XVAL_BENCH").as_deref() == Ok("diagnosis") {
        let dir = tempfile::tempdir().expect("temp dir");
        diagnosis_only(dir.path());
        return;
    }
    let src = Sources { mjcf_dir: xval_systems::mjcf_dir(), data_dir: xval_systems::data_dir() };
    let dir = tempfile::tempdir().expect("temp dir");
    let mut pairs: Vec<Pair> = xval_systems::all().iter().map(|s| Pair { id: s.id(), suite: vec![], bare: vec![], steps: 0 }).collect();
    let mut summaries: Vec<Option<serde_json::Value>> = vec![None; pairs.len()];
    let (mut t1, mut t2, mut t2_nodiag, mut inside) = (vec![], vec![], vec![], vec![]);
    let mut whole_steps = 0;
    for rep in 0..REPS {
        let j1 = dir.path().join(format!("j1-{rep}"));
        t1.push(suite("all", "1", &j1));
        whole_steps = engine_steps(&summary(&j1));
        settle(&j1);
        // Each system's pair back to back; the order within a pair alternates between
        // repetitions, so a steady drift favours neither side.
        for (p, sm) in pairs.iter_mut().zip(summaries.iter_mut()) {
            let out = dir.path().join(format!("{}-{rep}", p.id));
            let bare_first = rep % 2 == 1 && sm.is_some();
            if bare_first {
                p.bare.push(bare(&src, sm.as_ref().unwrap()));
            }
            p.suite.push(suite(p.id, "1", &out));
            let s = summary(&out);
            settle(&out);
            if !bare_first {
                p.bare.push(bare(&src, &s));
            }
            p.steps = engine_steps(&s);
            *sm = Some(s);
        }
        let j2 = dir.path().join(format!("j2-{rep}"));
        t2.push(suite("all", "2", &j2));
        inside.push(summary(&j2)["diagnosis_seconds"].as_f64().unwrap_or(f64::NAN));
        settle(&j2);
        // The diagnosis's cost (issue 16: at most 10 %): the same run without it, right after.
        let nd = dir.path().join(format!("nd-{rep}"));
        t2_nodiag.push(suite_with("all", "2", &nd, &["--no-diagnosis"]));
        settle(&nd);
        let sum = |f: fn(&Pair) -> &Vec<f64>| pairs.iter().map(|p| f(p)[rep]).sum::<f64>();
        eprintln!(
            "repetition {}: jobs 1 {:.2} s, by system {:.2} s against bare {:.2} s, jobs 2 {:.2} s",
            rep + 1,
            t1[rep],
            sum(|p| &p.suite),
            sum(|p| &p.bare),
            t2[rep]
        );
    }
    let best = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let all = |v: &[f64]| v.iter().map(|t| format!("{t:.2}")).collect::<Vec<_>>().join(", ");
    let (t1b, t2b) = (best(&t1), best(&t2));
    let suite_by: f64 = pairs.iter().map(|p| best(&p.suite)).sum();
    let bare_b: f64 = pairs.iter().map(|p| best(&p.bare)).sum();
    let bare_steps: u64 = pairs.iter().map(|p| p.steps).sum();
    assert_eq!(bare_steps, whole_steps, "the systems' runs together take validate all's steps");
    println!("machine: {} cores", std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    println!("per system, best of {REPS} each: validate <id> --jobs 1 s, bare stepping s, ratio, steps, bare us/step [repetitions]:");
    for p in &pairs {
        let (s, b) = (best(&p.suite), best(&p.bare));
        println!(
            "  {:40} {s:7.2} {b:7.2} {:5.2} {:9} {:6.2}  [{}] [{}]",
            p.id,
            s / b,
            p.steps,
            b / p.steps as f64 * 1e6,
            all(&p.suite),
            all(&p.bare)
        );
    }
    println!("repetitions: validate all --jobs 1 [{}] s; --jobs 2 [{}] s", all(&t1), all(&t2));
    println!("validate all --jobs 1: {t1b:.2} s (best of {REPS})");
    println!("validate all --jobs 2: {t2b:.2} s (best of {REPS})");
    println!("validate <id> --jobs 1, summed over the systems: {suite_by:.2} s");
    println!("engine steps: validate all {whole_steps}, bare loop {bare_steps}");
    println!("bare mj_step loop, summed over the systems: {bare_b:.2} s ({:.2} us/step)", bare_b / bare_steps as f64 * 1e6);
    println!("overhead ratio of the whole run (validate all --jobs 1 / bare stepping, minutes apart): {:.2}", t1b / bare_b);
    println!(
        "overhead ratio (validate <id> --jobs 1 / its bare stepping, back to back, summed over the systems): {:.2}",
        suite_by / bare_b
    );
    println!("parallel speed-up (validate all --jobs 1 / --jobs 2): {:.2}", t1b / t2b);
    report_diagnosis(&t2, &t2_nodiag, &inside);
    breakdown(summaries.iter().flatten());
}

/// Where the steps and the thread time went, from the per-system runs' summaries (one
/// repetition): engine steps per rung kind; thread seconds per part of the simulation, per
/// check and for the sweeps; and the hand side's share of the simulation's thread time.
fn breakdown<'a>(summaries: impl Iterator<Item = &'a serde_json::Value>) {
    use std::collections::BTreeMap;
    let (mut steps, mut parts, mut checks, mut sweeps) =
        (BTreeMap::<String, u64>::new(), BTreeMap::<String, f64>::new(), BTreeMap::<String, f64>::new(), 0.0);
    // A summary leaves out an empty list (a system with no sweeps has no `sweeps`).
    let list = |v: &'a serde_json::Value| v.as_array().map(|a| a.as_slice()).unwrap_or(&[]);
    for s in summaries {
        for r in list(&s["runs"]) {
            for g in list(&r["engine_rungs"]) {
                *steps.entry(g["kind"].as_str().unwrap_or("?").to_string()).or_default() += g["steps"].as_u64().unwrap_or(0);
            }
            for (field, into) in [("seconds", &mut parts), ("check_seconds", &mut checks)] {
                for kv in list(&r[field]) {
                    *into.entry(kv[0].as_str().unwrap_or("?").to_string()).or_default() += kv[1].as_f64().unwrap_or(0.0);
                }
            }
        }
        sweeps += list(&s["sweeps"]).iter().map(|w| w["seconds"].as_f64().unwrap_or(0.0)).sum::<f64>();
    }
    let total: u64 = steps.values().sum();
    println!("engine steps by rung kind (total {total}):");
    for (k, v) in &steps {
        println!("  {k:10} {v:10} ({:.1} %)", 100.0 * *v as f64 / total as f64);
    }
    let sim: f64 = parts.values().sum::<f64>() + sweeps;
    println!("thread seconds of the simulation by part (total {sim:.2}):");
    for (k, v) in parts.iter().map(|(k, v)| (k.as_str(), *v)).chain([("sweeps", sweeps)]) {
        println!("  {k:10} {v:8.2} ({:.1} %)", 100.0 * v / sim);
    }
    let hand = parts.get("hand").copied().unwrap_or(0.0) + parts.get("truth").copied().unwrap_or(0.0);
    println!("hand side's share (RK4 and DOP853 references) of the simulation's thread time: {:.1} %", 100.0 * hand / sim);
    println!("thread seconds per check (judging and explaining; L3 and the amplitude ladder include the rungs they stepped on demand):");
    for (k, v) in &checks {
        println!("  {k:12} {v:8.2}");
    }
}
