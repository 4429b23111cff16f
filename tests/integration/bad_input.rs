//! The bad-input corpus (issue 8). Every case runs the real `validate` binary on temporary copies
//! of `mjcf/` and of the systems' data files (`crates/systems/src/*.toml`) with ONE file broken,
//! and asserts:
//!
//! * the exit code (2 when an input could not be validated);
//! * that the `summary.json` `errors[]` row names the file (`file`), the system (`system`) and the
//!   problem (`message`);
//! * that every other system, and every other run of the broken one where the defect is local to
//!   a run, is still validated and present in `results`;
//! * that nothing is left behind: no `MUJOCO_LOG.TXT` and no temporary file in the working
//!   directory (a fresh empty folder per case), the report folder, the copied inputs or the
//!   repository.
//!
//! Cost: a broken system fails before MuJoCo steps anything and the hw systems validate in well
//! under a second each, so most cases break hw_p1 and run `validate hw_p1 hw_p4`, with hw_p4 as
//! the system that must survive; lab1 (the expensive one, ~8 s) survives in two cases only
//! (`validate hw_p1 lab1`, and a lab1 parameter set that ends one of its runs).

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use xval::DynSystem;

const LAB1: &str = "lab1_spring_pendulum";
const HW: &str = "hw_p1_cart_spring_pendulum";
/// The cheapest system: the survivor of most cases.
const HW4: &str = "hw_p4_vertical_slider_pendulum";

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn system(id: &str) -> &'static dyn DynSystem {
    *xval_systems::all().iter().find(|s| s.id() == id).unwrap_or_else(|| panic!("{id} is not registered"))
}

/// The run names of a system's real data file (`[runs.<name>]` headers), in file order.
fn real_runs(id: &str) -> Vec<String> {
    let text = std::fs::read_to_string(repo().join("crates/systems/src").join(format!("{id}.toml"))).unwrap();
    text.lines().filter_map(|l| l.trim().strip_prefix("[runs.").and_then(|r| r.strip_suffix(']'))).map(str::to_string).collect()
}

/// The runs of `id` whose parameter set is `set` (hw_p1's `nominal` runs; its `generic` run,
/// issue 16's run without coincidences, has a set of its own and survives a broken `nominal`).
fn runs_of_set(id: &str, set: &str) -> Vec<String> {
    let text = std::fs::read_to_string(repo().join("crates/systems/src").join(format!("{id}.toml"))).unwrap();
    let doc: toml::Table = text.parse().unwrap();
    doc["runs"].as_table().unwrap().iter().filter(|(_, r)| r["params"].as_str() == Some(set)).map(|(k, _)| k.clone()).collect()
}

/// The runs of `id` whose parameter set is not `set`.
fn runs_not_of_set(id: &str, set: &str) -> Vec<String> {
    let of = runs_of_set(id, set);
    real_runs(id).into_iter().filter(|r| !of.contains(r)).collect()
}

/// Names in a folder (empty if it does not exist).
fn names(dir: &Path) -> Vec<String> {
    match std::fs::read_dir(dir) {
        Ok(rd) => {
            let mut v: Vec<String> = rd.map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
            v.sort();
            v
        }
        Err(_) => vec![],
    }
}

/// Every file under a folder, as paths relative to it (links are listed, not followed: the
/// report set's names are links into `.reports/`).
fn walk(dir: &Path) -> Vec<String> {
    let mut v = vec![];
    for n in names(dir) {
        let p = dir.join(&n);
        if p.is_dir() && !p.is_symlink() {
            v.extend(walk(&p).into_iter().map(|x| format!("{n}/{x}")));
        } else {
            v.push(n);
        }
    }
    v
}

/// A stray file: MuJoCo's log, or a temporary file of the binary (all start with a dot; the
/// report folder's mark `.xval-reports` is no stray).
fn is_stray(name: &str) -> bool {
    name != ".xval-reports" && (name == "MUJOCO_LOG.TXT" || name.starts_with('.') || name.contains(".tmp"))
}

/// The names of a report set, each a link into `.reports/` (`xval::report::folder`).
const SET: [&str; 5] = ["summary.json", "summary.md", "index.html", "junit.xml", "csv"];

/// A report folder holds at most one report set: the set's names, each a link into `.reports`,
/// which links to the one set folder `.reports.<stamp>`, holding the whole set and nothing
/// stray. Returns the set folder's name, or `None` where no set was ever written.
fn one_set(out: &Path) -> Option<String> {
    set_in(out, false)
}

/// [`one_set`], where a killed run may have left its staging folder (`.reports.<stamp>`, not
/// linked; the next run removes it).
fn set_in(out: &Path, after_kill: bool) -> Option<String> {
    let Ok(set) = std::fs::read_link(out.join(".reports")) else {
        for n in names(out) {
            assert!(!is_stray(&n) && !SET.contains(&n.as_str()), "{n} in a report folder with no report set");
        }
        return None;
    };
    let set = set.to_string_lossy().into_owned();
    for n in names(out) {
        if SET.contains(&n.as_str()) {
            assert_eq!(std::fs::read_link(out.join(&n)).unwrap(), Path::new(".reports").join(&n), "{n} is not a link into the set");
        } else {
            let leftover = after_kill && n.starts_with(".reports.") && out.join(&n).is_dir();
            assert!(n == ".reports" || n == set || leftover || !is_stray(&n), "stray {n} in the report folder");
        }
    }
    for n in &SET {
        assert!(out.join(".reports").join(n).exists(), "the set has no {n}");
    }
    for n in walk(&out.join(&set)) {
        assert!(!is_stray(n.rsplit('/').next().unwrap()), "stray file {n} in the report set");
    }
    Some(set)
}

/// No MuJoCo log in the repository's folders that a run could write to, and no temporary or
/// probe file of the run with process id `pid` (`.summary.json.tmp<pid>`, `.validate-probe<pid>`;
/// matching the pid keeps a concurrent `make validate` in `reports/` from failing the check).
fn assert_repo_clean(pid: u32) {
    let r = repo();
    for dir in [r.clone(), r.join("mjcf"), r.join("crates/systems/src"), r.join("reports")] {
        for n in names(&dir) {
            let ours = n.starts_with('.') && n.contains(&format!(".tmp{pid}."));
            assert!(n != "MUJOCO_LOG.TXT" && !ours, "stray file {} in the repository", dir.join(&n).display());
        }
    }
}

/// One case: temporary copies of the inputs, a report folder and an empty working directory.
struct Case {
    _root: tempfile::TempDir,
    mjcf: PathBuf,
    data: PathBuf,
    out: PathBuf,
    cwd: PathBuf,
}

struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    summary: Option<Value>,
    wall: Duration,
}

impl Case {
    fn new() -> Case {
        let root = tempfile::Builder::new().prefix("xval-bad-input-").tempdir().unwrap();
        let (mjcf, data, out, cwd) = (root.path().join("mjcf"), root.path().join("data"), root.path().join("out"), root.path().join("cwd"));
        for d in [&mjcf, &data, &cwd] {
            std::fs::create_dir(d).unwrap();
        }
        let copy = |from: &Path, ext: &str, to: &Path| {
            for n in names(from).into_iter().filter(|n| n.ends_with(ext)) {
                std::fs::copy(from.join(&n), to.join(&n)).unwrap();
            }
        };
        copy(&repo().join("mjcf"), ".xml", &mjcf);
        copy(&repo().join("crates/systems/src"), ".toml", &data);
        for s in xval_systems::all() {
            assert!(mjcf.join(format!("{}.xml", s.id())).is_file(), "{}: no MJCF copied", s.id());
            assert!(data.join(format!("{}.toml", s.id())).is_file(), "{}: no data file copied", s.id());
        }
        Case { _root: root, mjcf, data, out, cwd }
    }

    fn inputs(&self) -> Vec<String> {
        let mut v = names(&self.mjcf);
        v.extend(names(&self.data));
        v
    }

    fn xml(&self, id: &str) -> PathBuf {
        self.mjcf.join(format!("{id}.xml"))
    }

    fn toml(&self, id: &str) -> PathBuf {
        self.data.join(format!("{id}.toml"))
    }

    /// Replaces the first `from` in a copied file (which must hold it) by `to`.
    fn edit(&self, file: &Path, from: &str, to: &str) {
        let s = std::fs::read_to_string(file).unwrap();
        assert!(s.contains(from), "{} does not contain {from:?}", file.display());
        std::fs::write(file, s.replacen(from, to, 1)).unwrap();
    }

    fn write(&self, file: &Path, text: &str) {
        std::fs::write(file, text).unwrap();
    }

    /// Runs `validate ARGS --out OUT --mjcf-dir MJCF --data-dir DATA` in the empty working
    /// directory, then checks that nothing stray was left anywhere.
    fn run(&self, args: &[&str]) -> Run {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_validate"));
        cmd.args(args).arg("--out").arg(&self.out);
        self.run_cmd(cmd)
    }

    fn run_cmd(&self, cmd: Command) -> Run {
        self.run_closing(cmd, false, false)
    }

    /// Like [`Case::run_cmd`], with the reading end of stdout and/or stderr closed as soon as
    /// the binary starts (`validate ... | true`): whatever it writes there meets a broken pipe.
    fn run_closing(&self, mut cmd: Command, close_stdout: bool, close_stderr: bool) -> Run {
        cmd.arg("--mjcf-dir").arg(&self.mjcf).arg("--data-dir").arg(&self.data).current_dir(&self.cwd);
        let inputs = self.inputs();
        let t0 = Instant::now();
        let mut child = cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("validate starts");
        if close_stdout {
            drop(child.stdout.take());
        }
        if close_stderr {
            drop(child.stderr.take());
        }
        let pid = child.id();
        let o = child.wait_with_output().expect("validate runs");
        let wall = t0.elapsed();
        let run = Run {
            code: o.status.code(),
            stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
            stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
            summary: std::fs::read(self.out.join("summary.json")).ok().map(|b| serde_json::from_slice(&b).expect("summary.json is JSON")),
            wall,
        };
        assert!(!run.stderr.contains("panicked") && run.code != Some(101), "the binary panicked:\n{}", run.stderr);
        assert_ne!(run.code, None, "killed by a signal:\n{}", run.stderr);
        assert_eq!(names(&self.cwd), Vec::<String>::new(), "files left in the working directory");
        one_set(&self.out);
        assert_eq!(self.inputs(), inputs, "files appeared beside the inputs");
        assert_repo_clean(pid);
        run
    }
}

impl Run {
    fn summary(&self) -> &Value {
        self.summary.as_ref().unwrap_or_else(|| panic!("no summary.json (exit {:?}); stderr:\n{}", self.code, self.stderr))
    }

    fn errors(&self) -> &Vec<Value> {
        self.summary()["errors"].as_array().expect("errors[]")
    }

    fn rows<'a>(&'a self, system: &'a str) -> impl Iterator<Item = &'a Value> + 'a {
        self.summary()["results"].as_array().expect("results[]").iter().filter(move |r| r["system"] == system)
    }

    /// Exit 2, and every `errors[]` row is `system`'s and names `file`; one of them holds every
    /// needle (the problem, and the run where it is local to one). Returns that message.
    fn input_error(&self, system: &str, file: &Path, needles: &[&str]) -> String {
        assert_eq!(self.code, Some(2), "exit code; stderr:\n{}", self.stderr);
        let errs = self.errors();
        assert!(!errs.is_empty(), "no errors[] row");
        for e in errs {
            assert_eq!(e["system"], system, "an error for another system: {e}");
            assert_eq!(e["file"], file.display().to_string(), "the error does not name the broken file: {e}");
        }
        let hit = errs.iter().filter_map(|e| e["message"].as_str()).find(|m| needles.iter().all(|n| m.contains(n)));
        let msg = hit.unwrap_or_else(|| panic!("no error message holds {needles:?}: {errs:#?}"));
        assert!(!msg.trim().is_empty() && msg == msg.trim_end(), "message {msg:?}");
        println!("exit {:?}; {system}: {}: {msg}", self.code, file.display());
        msg.to_string()
    }

    /// `system` was validated on exactly `runs`: one row per (stage, run), each with a verdict.
    fn validated(&self, system: &str, runs: &[String]) {
        let stages = system_stages(system);
        let rows: Vec<&Value> = self.rows(system).collect();
        assert_eq!(rows.len(), stages.len() * runs.len(), "{system}: rows for {runs:?}");
        for run in runs {
            for st in &stages {
                let r = rows
                    .iter()
                    .find(|r| r["run"] == run.as_str() && r["stage"] == *st)
                    .unwrap_or_else(|| panic!("{system}: no result for stage {st}, run {run}"));
                assert!(["agrees", "approximates", "disagrees", "not_comparable"].contains(&r["verdict"].as_str().unwrap()), "{r}");
            }
        }
        let info: Vec<&Value> = self.summary()["runs"].as_array().unwrap().iter().filter(|r| r["system"] == system).collect();
        assert_eq!(info.len(), runs.len(), "{system}: runs[] entries");
        assert!(self.summary()["systems"].as_array().unwrap().iter().any(|s| s["system"] == system), "{system}: no chain");
    }

    /// Each of `systems` was validated on all its runs.
    fn survived(&self, systems: &[&str]) {
        for s in systems {
            self.validated(s, &real_runs(s));
        }
    }

    fn not_validated(&self, system: &str) {
        assert_eq!(self.rows(system).count(), 0, "{system} has results although its input is broken");
    }

    /// Exit 2 before any work: the message on stderr, no report written.
    fn refused(&self, case: &Case, needle: &str) {
        assert_eq!(self.code, Some(2), "exit code; stderr:\n{}", self.stderr);
        assert!(self.stderr.contains(needle), "stderr does not say {needle:?}:\n{}", self.stderr);
        println!("exit {:?}; stderr: {}", self.code, self.stderr.trim_end());
        assert!(!case.out.join("summary.json").exists(), "a report was written");
    }
}

fn system_stages(id: &str) -> Vec<&'static str> {
    system(id).stage_names()
}

/// Breaks hw_p1's MJCF, runs `hw_p1 hw_p4`: hw_p1 fails with `needles`, hw_p4 is validated.
fn broken_mjcf(break_it: impl FnOnce(&Case, &Path), needles: &[&str]) -> String {
    let c = Case::new();
    let f = c.xml(HW);
    break_it(&c, &f);
    let r = c.run(&["hw_p1", "hw_p4"]);
    let msg = r.input_error(HW, &f, needles);
    r.not_validated(HW);
    r.survived(&[HW4]);
    msg
}

/// Breaks hw_p1's data file, runs `hw_p1 hw_p4`: hw_p1 fails with `needles`, hw_p4 is validated.
fn broken_toml(from: &str, to: &str, needles: &[&str]) -> String {
    let c = Case::new();
    let f = c.toml(HW);
    c.edit(&f, from, to);
    let r = c.run(&["hw_p1", "hw_p4"]);
    let msg = r.input_error(HW, &f, needles);
    r.not_validated(HW);
    r.survived(&[HW4]);
    msg
}

/// Breaks hw_p1's `nominal` parameter set: every run of that set ends with `needles`; the run with
/// a set of its own (`generic`) and hw_p4 are validated.
fn broken_nominal(from: &str, to: &str, needles: &[&str]) -> String {
    let c = Case::new();
    let f = c.toml(HW);
    c.edit(&f, from, to);
    let r = c.run(&["hw_p1", "hw_p4"]);
    let msg = r.input_error(HW, &f, needles);
    r.validated(HW, &runs_not_of_set(HW, "nominal"));
    r.survived(&[HW4]);
    msg
}

// ---------------------------------------------------------------------------------------------
// MJCF files

#[test]
fn mjcf_missing() {
    broken_mjcf(|_, f| std::fs::remove_file(f).unwrap(), &["MJCF file not found"]);
}

#[test]
fn mjcf_empty() {
    broken_mjcf(|c, f| c.write(f, ""), &["cannot load model", "EMPTY_DOCUMENT"]);
}

#[test]
fn mjcf_not_xml() {
    broken_mjcf(|c, f| c.write(f, "this is { not XML\n"), &["cannot load model", "XML parse error"]);
}

#[test]
fn mjcf_unknown_attribute() {
    broken_mjcf(
        |c, f| c.edit(f, r#"<joint name="x" type="slide""#, r#"<joint name="x" springiness="3" type="slide""#),
        &["unrecognized attribute", "springiness", "joint"],
    );
}

#[test]
fn mjcf_negative_mass() {
    broken_mjcf(
        |c, f| c.edit(f, r#"mass="1.5""#, r#"mass="-1.5""#),
        &["mass and inertia of moving bodies must be larger than mjMINVAL", "cart"],
    );
}

#[test]
fn mjcf_inertia_violates_triangle_inequality() {
    broken_mjcf(
        |c, f| c.edit(f, r#"diaginertia="1e-10 1e-10 1e-10""#, r#"diaginertia="1e-10 1e-10 1""#),
        &["inertia must satisfy A + B >= C", "pendulum"],
    );
}

#[test]
fn mjcf_extra_joint() {
    broken_mjcf(
        |c, f| c.edit(f, r#"<joint name="th" "#, "<joint name=\"wobble\" type=\"hinge\" axis=\"1 0 0\"/>\n        <joint name=\"th\" "),
        &["3 degrees of freedom", "state map has 2 coordinates"],
    );
}

#[test]
fn mjcf_wrong_joint_name() {
    broken_mjcf(|c, f| c.edit(f, r#"<joint name="th" "#, r#"<joint name="theta" "#), &["no joint `th`", "`theta`"]);
}

#[test]
fn mjcf_slide_made_hinge() {
    broken_mjcf(
        |c, f| c.edit(f, r#"<joint name="x" type="slide""#, r#"<joint name="x" type="hinge""#),
        &["joint `x` is a hinge joint", "needs a slide joint"],
    );
}

#[test]
fn mjcf_hinge_made_slide() {
    broken_mjcf(
        |c, f| c.edit(f, r#"<joint name="th" type="hinge""#, r#"<joint name="th" type="slide""#),
        &["joint `th` is a slide joint", "needs a hinge joint"],
    );
}

#[test]
fn mjcf_missing_actuator() {
    broken_mjcf(|c, f| c.edit(f, r#"<motor name="F""#, r#"<motor name="push""#), &["no actuator `F`"]);
}

// ---------------------------------------------------------------------------------------------
// Data files

#[test]
fn toml_missing() {
    let c = Case::new();
    let f = c.toml(HW);
    std::fs::remove_file(&f).unwrap();
    let r = c.run(&["hw_p1", "hw_p4"]);
    r.input_error(HW, &f, &["data file not found"]);
    r.not_validated(HW);
    r.survived(&[HW4]);
}

#[test]
fn toml_malformed() {
    broken_toml("[params.nominal]", "[params.nominal", &["TOML parse error at line", "unclosed table"]);
}

#[test]
fn toml_missing_field() {
    broken_toml("horizon = 4.0\n", "", &["[runs.run_b]", "missing field `horizon`"]);
}

#[test]
fn toml_mistyped_field() {
    broken_toml("horizon = 3.0", "horizon = \"three\"", &["horizon = \"three\"", "invalid type: string \"three\", expected f64"]);
}

#[test]
fn toml_unknown_parameter_set() {
    broken_toml("params = \"nominal\"", "params = \"nominl\"", &["run `run_a`", "unknown parameter set `nominl`"]);
}

#[test]
fn toml_negative_horizon() {
    broken_toml("horizon = 3.0", "horizon = -3.0", &["run `run_a`", "horizon must be a positive number of seconds, got -3"]);
}

#[test]
fn toml_negative_timestep() {
    broken_toml("timestep = 1e-3", "timestep = -1e-3", &["run `run_a`", "timestep must be positive", "got -0.001"]);
}

#[test]
fn toml_zero_timestep() {
    broken_toml("timestep = 1e-3", "timestep = 0.0", &["run `run_a`", "timestep must be positive", "got 0"]);
}

#[test]
fn toml_absurd_horizon_is_refused_not_a_panic() {
    // 1e300 s overflowed the step count (a panic that lost every report); 3e6 s ran for hours.
    broken_toml(
        "horizon = 3.0",
        "horizon = 1e300",
        &["run `run_a`", "horizon 1e300 s at timestep", "steps, more than the 1e7 a run may take"],
    );
}

#[test]
fn toml_absurd_sample_count_is_refused() {
    broken_toml("samples = 64", "samples = 10000000000", &["sampling.samples = 10000000000 is more than the"]);
}

#[test]
fn mjcf_renamed_body() {
    // The joints match, but the parameter set cannot be written into the model.
    broken_mjcf(|c, f| c.edit(f, r#"<body name="cart""#, r#"<body name="trolley""#), &["no body `cart` in the model"]);
}

#[test]
fn toml_zero_output_interval() {
    broken_toml("horizon = 3.0", "horizon = 3.0\noutput_dt = 0.0", &["run `run_a`", "output_dt must be positive"]);
}

#[test]
fn toml_zero_mass() {
    let msg = broken_nominal("M = 1.5", "M = 0.0", &["run `run_a`", "parameter set `nominal`", "M must be positive, got 0"]);
    assert!(!msg.contains('\n'), "{msg:?}");
}

#[test]
fn toml_mistyped_parameter() {
    // A string for a number inside a parameter set is found when the set is bound (per run).
    let msg = broken_nominal("k = 12.0", "k = \"12\"", &["parameter set `nominal`", "invalid type: string \"12\", expected f64", "`k`"]);
    assert!(!msg.contains('\n'), "one line: {msg:?}");
}

#[test]
fn toml_zero_length_and_lab1_survives() {
    // One of the two cases that let lab1 (the expensive system) survive.
    let c = Case::new();
    let f = c.toml(HW);
    c.edit(&f, "L = 0.6", "L = 0.0");
    let r = c.run(&["hw_p1", "lab1"]);
    r.input_error(HW, &f, &["run `run_a`", "parameter set `nominal`", "L must be positive, got 0"]);
    r.input_error(HW, &f, &["run `run_b`", "L must be positive, got 0"]);
    r.validated(HW, &runs_not_of_set(HW, "nominal"));
    r.survived(&[LAB1]);
}

#[test]
fn toml_zero_mass_ends_only_its_runs() {
    // `stiff` is used by run_a only: run_a fails, runs b to d and every other system go on.
    let c = Case::new();
    let f = c.toml(LAB1);
    c.edit(&f, "[params.stiff]\nm = 5.0", "[params.stiff]\nm = 0.0");
    let r = c.run(&["lab1", "hw_p4"]);
    r.input_error(LAB1, &f, &["run `run_a`", "parameter set `stiff`", "m must be positive, got 0"]);
    assert_eq!(r.errors().len(), 1, "only run_a fails");
    let rest: Vec<String> = real_runs(LAB1).into_iter().filter(|n| n != "run_a").collect();
    r.validated(LAB1, &rest);
    r.survived(&[HW4]);
}

#[test]
fn toml_first_order_state_missing_component_ends_only_its_run() {
    // A first-order system (body rates (q, r)): run_b's x0 lacks r, run_c gives q0 instead.
    const SPIN: &str = "text_p7_2e_torque_free_spin";
    let c = Case::new();
    let f = c.toml(SPIN);
    c.edit(&f, "x0 = { q = 0.5714285714285714, r = 0.0 }", "x0 = { q = 0.5714285714285714 }");
    c.edit(&f, "x0 = { q = 0.13043478260869565, r = 0.0 }", "q0 = { q = 0.13043478260869565, r = 0.0 }");
    let r = c.run(&["text_p7", "hw_p4"]);
    r.input_error(SPIN, &f, &["run `run_b`", "x0 has no value for `r`"]);
    r.input_error(SPIN, &f, &["run `run_c`", "this system's state is first order: give `x0`"]);
    assert_eq!(r.errors().len(), 2, "only run_b and run_c fail");
    r.validated(SPIN, &["run_a".to_string()]);
    r.survived(&[HW4]);
}

// ---------------------------------------------------------------------------------------------
// Blow-ups: reported with time and side, never as agreement

/// `reason` = "engine failed at t = T s: ..." with the time parsed out.
fn engine_failure_time(reason: &str) -> f64 {
    let rest =
        reason.strip_prefix("engine failed at t = ").unwrap_or_else(|| panic!("reason {reason:?} does not name the engine and the time"));
    rest.split_whitespace().next().unwrap().parse().unwrap()
}

#[test]
fn engine_badqacc_from_a_huge_stiffness() {
    // k = 1e12 N/m: q'' = k x / M = 2.6e10 > MuJoCo's 1e10 at the first mj_forward.
    let c = Case::new();
    let f = c.toml(HW);
    c.edit(&f, "k = 12.0", "k = 1e12");
    let r = c.run(&["hw_p1"]);
    assert_eq!(r.code, Some(0), "a blow-up is a verdict, not an input error; stderr:\n{}", r.stderr);
    r.validated(HW, &real_runs(HW));
    let nominal = runs_of_set(HW, "nominal");
    for row in r.rows(HW).filter(|row| nominal.iter().any(|n| row["run"] == n.as_str())) {
        assert_eq!(row["verdict"], "not_comparable", "{}", row["stage"]);
        let reason = row["reason"].as_str().expect("a reason");
        assert_eq!(engine_failure_time(reason), 0.0, "{reason}");
        assert!(reason.contains("BADQACC"), "{reason}");
        println!("exit {:?}; {} {} {}: {reason}", r.code, row["stage"], row["run"], row["verdict"]);
    }
    for info in r.summary()["runs"].as_array().unwrap().iter().filter(|i| nominal.iter().any(|n| i["run"] == n.as_str())) {
        assert_eq!(info["engine_failure"]["side"], "engine", "{info}");
        assert_eq!(info["engine_failure"]["time"], 0.0);
    }
}

#[test]
fn engine_blow_up_mid_run_from_an_absurd_timestep() {
    // run_a at h = 2 s: RK4 on the inverted pendulum (4.6 1/s) grows ~1e3 per step and MuJoCo
    // stops it with a BADQ* warning a few steps in; run_b is untouched and still validated.
    let c = Case::new();
    let f = c.toml(HW);
    c.edit(&f, "horizon = 3.0", "horizon = 100.0");
    c.edit(&f, "timestep = 1e-3", "timestep = 2.0");
    c.edit(&f, "ladder = [0.02, 0.01, 0.005]", "ladder = [4.0, 2.0]");
    let r = c.run(&["hw_p1"]);
    assert_eq!(r.code, Some(0), "stderr:\n{}", r.stderr);
    r.validated(HW, &real_runs(HW));
    let mut t_fail = None;
    for row in r.rows(HW).filter(|r| r["run"] == "run_a") {
        assert_eq!(row["verdict"], "not_comparable", "{}", row["stage"]);
        let reason = row["reason"].as_str().expect("a reason");
        let t = engine_failure_time(reason);
        assert!(t > 0.0 && t < 100.0, "{reason}");
        assert!(reason.contains("MuJoCo warning BADQ"), "{reason}");
        println!("exit {:?}; {} {} {}: {reason}", r.code, row["stage"], row["run"], row["verdict"]);
        assert!(*t_fail.get_or_insert(t) == t, "every stage reports the same engine failure");
    }
    assert!(t_fail.is_some());
    let info = r.summary()["runs"].as_array().unwrap().iter().find(|i| i["system"] == HW && i["run"] == "run_a").unwrap();
    assert_eq!(info["engine_failure"]["side"], "engine");
    assert!(info["engine_failure"]["time"].as_f64().unwrap() > 0.0);
    for row in r.rows(HW).filter(|r| r["run"] == "run_b") {
        assert_ne!(row["verdict"], "not_comparable", "run_b is sound: {}", row["stage"]);
    }
}

#[test]
fn hand_side_non_finite_is_never_agreement() {
    // L = 1e-300 m passes `L > 0` but the printed forms divide by it: their q'' overflows
    // (the coupled and Lagrangian matrices are singular), while MuJoCo's point mass keeps its
    // tiny inertia and steps on.
    let c = Case::new();
    let f = c.toml(HW);
    c.edit(&f, "L = 0.6", "L = 1e-300");
    let r = c.run(&["hw_p1"]);
    assert_eq!(r.code, Some(0), "stderr:\n{}", r.stderr);
    r.validated(HW, &real_runs(HW));
    let mut hand_failures = 0;
    let nominal = runs_of_set(HW, "nominal");
    for row in r.rows(HW).filter(|row| nominal.iter().any(|n| row["run"] == n.as_str())) {
        assert_ne!(row["verdict"], "agrees", "{} {}: {row}", row["stage"], row["run"]);
        assert!(!row["level"].is_null() || row["verdict"] == "not_comparable", "{row}");
        let hf = &row["l2"]["hand_failure"];
        if !hf.is_null() {
            hand_failures += 1;
            assert_eq!(hf["side"], "hand", "{hf}");
            assert!(hf["time"].as_f64().is_some(), "{hf}");
            assert!(hf["message"].as_str().is_some_and(|m| m.contains("non-finite") || m.contains("singular")), "{hf}");
            assert_eq!(row["l2"]["pass"], false);
            println!("exit {:?}; {} {} {} {}: hand failure {hf}", r.code, row["stage"], row["run"], row["verdict"], row["level"]);
        }
    }
    assert!(hand_failures > 0, "no hand-side failure recorded");
}

// ---------------------------------------------------------------------------------------------
// Command line

#[test]
fn unknown_system_id() {
    let c = Case::new();
    let r = c.run(&["hw_p1", "no_such_system"]);
    assert_eq!(r.code, Some(2));
    assert!(r.stderr.contains("no system id starts with `no_such_system`"), "{}", r.stderr);
    println!("exit {:?}; stderr: {}; errors[0]: {}", r.code, r.stderr.trim_end(), r.errors()[0]);
    let errs = r.errors();
    assert_eq!(errs.len(), 1, "{errs:?}");
    assert_eq!(errs[0]["system"], "no_such_system");
    assert_eq!(errs[0]["file"], "(command line)");
    assert!(errs[0]["message"].as_str().unwrap().contains("see `validate list`"));
    r.validated(HW, &real_runs(HW));
}

#[test]
fn jobs_zero() {
    let c = Case::new();
    c.run(&["hw_p1", "--jobs", "0"]).refused(&c, "--jobs must be at least 1");
}

#[test]
fn list_with_other_ids() {
    let c = Case::new();
    c.run(&["list", "hw_p1"]).refused(&c, "`list` takes no other arguments");
    c.run(&["hw_p1", "list"]).refused(&c, "`list` takes no other arguments");
}

#[test]
fn unknown_and_malformed_flags() {
    let c = Case::new();
    c.run(&["hw_p1", "--no-such-flag"]).refused(&c, "unexpected argument '--no-such-flag'");
    c.run(&["hw_p1", "--jobs", "many"]).refused(&c, "invalid value 'many' for '--jobs");
    c.run(&["hw_p1", "--quiet", "--quiet"]).refused(&c, "cannot be used multiple times");
    c.run(&[]).refused(&c, "required arguments were not provided");
}

#[test]
fn out_is_a_file() {
    let c = Case::new();
    let root = c.out.parent().unwrap().to_path_buf();
    let file = root.join("report.txt");
    std::fs::write(&file, "keep me").unwrap();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_validate"));
    cmd.args(["hw_p1", "--out"]).arg(&file);
    let r = c.run_cmd(cmd);
    assert_eq!(r.code, Some(2));
    assert!(r.stderr.contains(&format!("--out {}: not a directory", file.display())), "{}", r.stderr);
    println!("exit {:?}; stderr: {}", r.code, r.stderr.trim_end());
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me");
}

#[test]
fn out_cannot_be_created_or_written() {
    let c = Case::new();
    let root = c.out.parent().unwrap().to_path_buf();
    let file = root.join("plain-file");
    std::fs::write(&file, "x").unwrap();
    let mut targets = vec![(file.join("reports"), "cannot create")];
    // A folder nobody can write to (as root, every folder is writable: use procfs instead).
    let ro = root.join("read-only");
    std::fs::create_dir(&ro).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
        if std::fs::write(ro.join("probe"), "").is_err() {
            targets.push((ro.clone(), "cannot mark it as a report folder"));
        }
    }
    if cfg!(target_os = "linux") {
        // Not empty and not marked: refused as a folder that is not the suite's own.
        targets.push((PathBuf::from("/proc/self"), "not a report folder of this suite"));
    }
    for (out, why) in &targets {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_validate"));
        cmd.args(["hw_p1", "--out"]).arg(out);
        let r = c.run_cmd(cmd);
        assert_eq!(r.code, Some(2), "--out {}: {}", out.display(), r.stderr);
        assert!(r.stderr.contains(&format!("--out {}: {why}", out.display())), "{}", r.stderr);
        println!("exit {:?}; stderr: {}", r.code, r.stderr.trim_end());
        assert!(r.wall < Duration::from_secs(5), "refused before any work");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    assert!(names(&ro).iter().all(|n| n == "probe"), "{:?}", names(&ro));
}

// ---------------------------------------------------------------------------------------------
// Known defects outside the files this corpus may fix: each test states the fix it needs.

#[test]

fn input_errors_are_printed_on_stderr() {
    for quiet in [false, true] {
        let c = Case::new();
        let f = c.xml(HW);
        std::fs::remove_file(&f).unwrap();
        let args: &[&str] = if quiet { &["hw_p1", "hw_p4", "--quiet"] } else { &["hw_p1", "hw_p4"] };
        let r = c.run(args);
        assert_eq!(r.code, Some(2));
        assert!(
            r.stderr.contains(HW) && r.stderr.contains(&f.display().to_string()) && r.stderr.contains("MJCF file not found"),
            "quiet = {quiet}: stderr does not name the system, the file and the problem:\n{}",
            r.stderr
        );
    }
}

#[test]
fn a_system_without_agreement_is_not_summarised_as_agreeing() {
    // Not validated at all (missing MJCF) ...
    let c = Case::new();
    std::fs::remove_file(c.xml(HW)).unwrap();
    let r = c.run(&["hw_p1"]);
    assert_eq!(r.code, Some(2));
    let md = std::fs::read_to_string(c.out.join("summary.md")).unwrap();
    assert!(!md.contains("Every stage agrees"), "summary.md:\n{md}");
    assert!(!r.stdout.contains("every stage agrees"), "stdout:\n{}", r.stdout);
    // ... and blown up on the engine side on every run.
    let c = Case::new();
    c.edit(&c.toml(HW), "k = 12.0", "k = 1e12");
    let r = c.run(&["hw_p1"]);
    let nominal = runs_of_set(HW, "nominal");
    assert!(r.rows(HW).filter(|row| nominal.iter().any(|n| row["run"] == n.as_str())).all(|r| r["verdict"] == "not_comparable"));
    let md = std::fs::read_to_string(c.out.join("summary.md")).unwrap();
    assert!(!md.contains("Every stage agrees"), "summary.md:\n{md}");
    assert!(!r.stdout.contains("every stage agrees"), "stdout:\n{}", r.stdout);
}

#[test]
fn list_with_nonsensical_flags() {
    let c = Case::new();
    c.run(&["list", "--jobs", "0"]).refused(&c, "--jobs must be at least 1");
}

#[test]

fn a_stiff_blow_up_is_reported_promptly() {
    let c = Case::new();
    c.edit(&c.toml(HW), "k = 12.0", "k = 1e8");
    let mut child = Command::new(env!("CARGO_BIN_EXE_validate"))
        .args(["hw_p1", "--quiet", "--out"])
        .arg(&c.out)
        .arg("--mjcf-dir")
        .arg(&c.mjcf)
        .arg("--data-dir")
        .arg(&c.data)
        .current_dir(&c.cwd)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let limit = Duration::from_secs(30);
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if t0.elapsed() > limit {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let s: Value = serde_json::from_slice(&std::fs::read(c.out.join("summary.json")).unwrap()).unwrap();
    let nominal = runs_of_set(HW, "nominal");
    for row in s["results"].as_array().unwrap().iter().filter(|row| nominal.iter().any(|n| row["run"] == n.as_str())) {
        assert_eq!(row["verdict"], "not_comparable");
    }
}

// ---------------------------------------------------------------------------------------------
// State-feedback inputs, switch events and printed results in the data file

/// Breaks hw_p1's run_b only: run_b fails with `needles`, run_a and hw_p4 are validated.
fn broken_run_b(from: &str, to: &str, needles: &[&str]) {
    let c = Case::new();
    let f = c.toml(HW);
    c.edit(&f, from, to);
    let r = c.run(&["hw_p1", "hw_p4"]);
    r.input_error(HW, &f, needles);
    assert_eq!(r.errors().len(), 1, "only run_b fails");
    r.validated(HW, &real_runs(HW).into_iter().filter(|n| n != "run_b").collect::<Vec<_>>());
    r.survived(&[HW4]);
}

#[test]
fn toml_feedback_on_an_unknown_state_component() {
    broken_run_b(
        "inputs = { F = { kind = \"sine\", amplitude = 3.0, omega = 2.0 } }",
        "inputs = { F = { kind = \"proportional\", gain = 1.0, setpoint = 0.0, of = \"z'\" } }",
        &["run `run_b`", "input `F`", "`of = \"z'\"` is not a state component (the state: x, th, x', th')"],
    );
}

#[test]
fn toml_switch_on_a_system_without_switch_events() {
    broken_run_b(
        "inputs = { F = { kind = \"sine\", amplitude = 3.0, omega = 2.0 } }",
        "inputs = { F = { kind = \"sine\", amplitude = 3.0, omega = 2.0 } }\nswitch = { event = \"lift-off\", inputs = {} }",
        &["run `run_b`", "\"lift-off\" is not a switch event of this system (its switch events: none)"],
    );
}

#[test]
fn toml_reference_result_naming_an_unknown_run() {
    broken_toml(
        "\n[sampling]",
        "\n[[reference]]\nquantity = \"period\"\nseed_lines = \"1\"\nprinted = 1.0\nrun = \"run_z\"\nmeasure = { kind = \"crossing_frequency\", signal = \"x\" }\ntolerance = { value = 0.01, why = \"test\" }\n\n[sampling]",
        &["reference `period`", "unknown run `run_z`"],
    );
}

// ---------------------------------------------------------------------------------------------
// Closed output streams (`validate ... | true`): the run, the gate and the exit code stand

#[test]
fn closed_stdout_still_updates_the_baseline_and_keeps_the_gate() {
    let c = Case::new();
    let b = c.out.parent().unwrap().join("b.json");
    let run = |args: &[&str], close_stderr: bool| {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_validate"));
        cmd.args(args).arg("--baseline").arg(&b).arg("--out").arg(&c.out);
        c.run_closing(cmd, true, close_stderr)
    };
    // `--update-baseline | true`: the baseline is written and the exit code is the run's.
    let r = run(&["hw_p1", "--update-baseline"], false);
    assert_eq!(r.code, Some(0), "stderr:\n{}", r.stderr);
    r.validated(HW, &real_runs(HW));
    let written: Value = serde_json::from_slice(&std::fs::read(&b).expect("the baseline was written")).unwrap();
    let entries = written["entries"].as_array().unwrap();
    assert_eq!(entries.len(), r.rows(HW).count(), "one entry per (stage, run)");
    println!("exit {:?}; {} written with {} entries, stdout closed", r.code, b.display(), entries.len());
    // The gate with both streams closed: a changed verdict is still exit 1, no change exit 0.
    assert_eq!(run(&["hw_p1"], true).code, Some(0));
    let mut altered = written.clone();
    let e = altered["entries"].as_array_mut().unwrap().iter_mut().find(|e| e["stage"] == "newton.state").unwrap();
    e["verdict"] = "agrees".into();
    e["level"] = Value::Null;
    e["component"] = Value::Null;
    // As a record of an agreeing stage reads: within its tolerances (the baseline is refused otherwise).
    for k in ["l1_usage", "l2_usage", "l4_usage"] {
        if e.get(k).is_some_and(|v| v.is_number()) {
            e[k] = 0.5.into();
        }
    }
    std::fs::write(&b, serde_json::to_string(&altered).unwrap()).unwrap();
    let r = run(&["hw_p1"], true);
    assert_eq!(r.code, Some(1), "a changed verdict with stdout and stderr closed");
    println!("exit {:?}; the gate against an altered {}, stdout and stderr closed", r.code, b.display());
}

#[test]
fn closed_stderr_keeps_the_input_error_exit_code() {
    // The input error's line on stderr meets a closed pipe (it used to panic inside a worker).
    let c = Case::new();
    let f = c.xml(HW);
    std::fs::remove_file(&f).unwrap();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_validate"));
    cmd.args(["hw_p1", "hw_p4", "--out"]).arg(&c.out);
    let r = c.run_closing(cmd, true, true);
    r.input_error(HW, &f, &["MJCF file not found"]);
    r.not_validated(HW);
    r.survived(&[HW4]);
}

// ---------------------------------------------------------------------------------------------
// Reliability, second round (issue 18): one case or more per class, each on the real binary.

/// Exit 2 before any work, within a few seconds: the message on stderr, no report written.
fn refused_early(r: &Run, c: &Case, needles: &[&str]) {
    assert_eq!(r.code, Some(2), "exit code; stderr:\n{}", r.stderr);
    for n in needles {
        assert!(r.stderr.contains(n), "stderr does not say {n:?}:\n{}", r.stderr);
    }
    assert!(!c.out.join("summary.json").exists(), "a report was written");
    assert!(r.wall < Duration::from_secs(5), "refused only after {:?}: checked before any work?", r.wall);
    println!("exit {:?}; stderr: {}", r.code, r.stderr.trim_end());
}

fn validate_cmd(c: &Case, args: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_validate"));
    cmd.args(args).arg("--out").arg(&c.out);
    cmd
}

// 4: ids are non-empty and well formed.
#[test]
fn malformed_ids_select_nothing() {
    for bad in ["", "hw_p1/../x", "HW_P1", "hw p1"] {
        let c = Case::new();
        let r = c.run(&[bad, "hw_p4"]);
        assert_eq!(r.code, Some(2), "{bad:?}: {}", r.stderr);
        let errs = r.errors();
        assert_eq!(errs.len(), 1, "{bad:?}: {errs:?}");
        assert_eq!(errs[0]["file"], "(command line)");
        let msg = errs[0]["message"].as_str().unwrap();
        assert!(msg.contains("empty system id") || msg.contains("is not a system id"), "{bad:?}: {msg}");
        println!("exit {:?}; {bad:?}: {msg}", r.code);
        r.survived(&[HW4]);
        assert_eq!(r.summary()["systems"].as_array().unwrap().len(), 1, "{bad:?} selected a system");
    }
}

// 5: a data file or model that is not a regular file, or too large, is refused by what it is.
#[test]
fn inputs_that_are_not_regular_files() {
    let fifo = |p: &Path| {
        std::fs::remove_file(p).unwrap();
        assert!(Command::new("mkfifo").arg(p).status().unwrap().success());
    };
    let zero = |p: &Path| {
        std::fs::remove_file(p).unwrap();
        std::os::unix::fs::symlink("/dev/zero", p).unwrap();
    };
    let dir = |p: &Path| {
        std::fs::remove_file(p).unwrap();
        std::fs::create_dir(p).unwrap();
    };
    let huge = |p: &Path| {
        let mut s = std::fs::read_to_string(p).unwrap();
        s.push_str(&format!("# {}\n", "x".repeat(1 << 20)));
        std::fs::write(p, s).unwrap();
    };
    type Break<'a> = (&'a str, &'a dyn Fn(&Path), &'a str);
    let cases: [Break; 6] = [
        ("toml", &fifo, "data file is not a regular file (it is a named pipe)"),
        ("toml", &zero, "data file is not a regular file (it is a character device)"),
        ("toml", &huge, "more than the 1048576 bytes such a file may have"),
        ("xml", &fifo, "MJCF file is not a regular file (it is a named pipe)"),
        ("xml", &dir, "MJCF file is not a regular file (it is a directory)"),
        ("xml", &zero, "MJCF file is not a regular file (it is a character device)"),
    ];
    for (kind, break_it, needle) in cases {
        let c = Case::new();
        let f = if kind == "toml" { c.toml(HW) } else { c.xml(HW) };
        break_it(&f);
        let r = c.run(&["hw_p1", "hw_p4"]);
        r.input_error(HW, &f, &[needle]);
        r.not_validated(HW);
        r.survived(&[HW4]);
        assert!(r.wall < Duration::from_secs(60), "a FIFO must not block the run");
    }
}

// 6: every number of a data file is checked the same way.
#[test]
fn non_finite_numbers_anywhere_in_a_data_file() {
    for (from, to, key) in [
        ("omega = 2.0", "omega = nan", "`runs.run_b.inputs.F.omega` is NaN"),
        ("amplitude = 3.0", "amplitude = -inf", "`runs.run_b.inputs.F.amplitude` is -inf"),
        ("M = 1.5", "M = inf", "`params.nominal.M` is inf"),
        ("seed = 121", "seed = 121\nspare = [1.0, nan]", ""),
    ] {
        let c = Case::new();
        let f = c.toml(HW);
        c.edit(&f, from, to);
        let r = c.run(&["hw_p1", "hw_p4"]);
        let needles: Vec<&str> = [key, "every number of a data file must be finite"].into_iter().filter(|n| !n.is_empty()).collect();
        // An unknown key is refused by name before its value is looked at.
        let needles = if key.is_empty() { vec!["unknown field `spare`"] } else { needles };
        r.input_error(HW, &f, &needles);
        r.not_validated(HW);
        r.survived(&[HW4]);
    }
}

// 7: the model's own settings that the comparison assumes.
#[test]
fn model_settings_the_comparison_depends_on() {
    for (from, to, needle) in [
        (r#"integrator="RK4""#, r#"integrator="Euler""#, r#"<option integrator="Euler">"#),
        (r#"integrator="RK4""#, r#"integrator="implicit""#, r#"<option integrator="Implicit">"#),
        (
            r#"<flag energy="enable" contact="disable"/>"#,
            r#"<flag energy="enable" contact="disable" gravity="disable"/>"#,
            r#"<flag gravity="disable"/>"#,
        ),
        (
            r#"<flag energy="enable" contact="disable"/>"#,
            r#"<flag energy="enable" contact="disable" passive="disable"/>"#,
            r#"<flag passive="disable"/>"#,
        ),
        (r#"<flag energy="enable" contact="disable"/>"#, r#"<flag contact="disable"/>"#, r#"<flag energy="enable"/> is missing"#),
        (r#"ctrllimited="false""#, r#"ctrllimited="true" ctrlrange="-1 1""#, r#"<actuator name="F" ctrllimited="true">"#),
        // A flipped hinge flips th's sign: the map's sign convention, not the notes, is wrong.
        (
            r#"name="th" type="hinge" axis="0 1 0""#,
            r#"name="th" type="hinge" axis="0 -1 0""#,
            r#"<joint name="th" axis="0 -1 0">: the system's coordinate `th` is along axis="0 1 0""#,
        ),
        (r#"name="x" type="slide" axis="1 0 0""#, r#"name="x" type="slide" axis="0 0 1""#, r#"<joint name="x" axis="0 0 1">"#),
        // Masses and inertias from the geoms instead of the spec's <inertial>.
        (
            r#"<inertial pos="0 0 0.6" mass="0.4" diaginertia="1e-10 1e-10 1e-10"/>"#,
            "",
            r#"<body name="pendulum"> has no <inertial> and its geom 2 no mass"#,
        ),
        (r#"<compiler angle="radian"/>"#, r#"<compiler angle="radian" inertiafromgeom="true"/>"#, r#"<compiler inertiafromgeom="true">"#),
    ] {
        let msg = broken_mjcf(|c, f| c.edit(f, from, to), &[needle]);
        assert!(!msg.contains("disagree"), "{msg}");
    }
}

// 8: what can be checked before the first step is.
#[test]
fn late_failures_are_caught_before_any_work() {
    let c = Case::new();
    let root = c.out.parent().unwrap().to_path_buf();
    let missing = root.join("no-such-baseline.json");
    let r = c.run_cmd(validate_cmd(&c, &["hw_p1", "--baseline", missing.to_str().unwrap()]));
    refused_early(&r, &c, &[&format!("baseline {}: file not found", missing.display())]);
    let corrupt = root.join("corrupt.json");
    std::fs::write(&corrupt, "{\"schema_version\": 1, \"entries\": [").unwrap();
    let r = c.run_cmd(validate_cmd(&c, &["hw_p1", "--baseline", corrupt.to_str().unwrap()]));
    refused_early(&r, &c, &[&format!("baseline {}: not JSON", corrupt.display())]);
    let nowhere = root.join("no-such-folder/b.json");
    let r = c.run_cmd(validate_cmd(&c, &["hw_p1", "--update-baseline", "--baseline", nowhere.to_str().unwrap()]));
    refused_early(&r, &c, &["--update-baseline", "does not exist"]);
    // An --out whose deepest CSV path would pass PATH_MAX (4096 bytes).
    let mut deep = root.clone();
    // About 4,030 bytes: the folder itself is fine, its deepest CSV (~120 bytes more) is not.
    while deep.as_os_str().len() < 4030 {
        let room = 4030 - deep.as_os_str().len();
        deep.push("d".repeat(room.clamp(1, 200)));
    }
    std::fs::create_dir_all(&deep).unwrap();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_validate"));
    cmd.args(["hw_p1", "--out"]).arg(&deep);
    let r = c.run_cmd(cmd);
    assert_eq!(r.code, Some(2), "{}", r.stderr);
    assert!(r.stderr.contains("more than PATH_MAX (4096)") && r.stderr.contains("choose a shorter --out"), "{}", r.stderr);
    assert!(r.wall < Duration::from_secs(5));
    assert!(names(&deep).is_empty(), "nothing written under the deep --out");
    println!("exit {:?}; --out of {} bytes: {}", r.code, deep.as_os_str().len(), r.stderr.trim_end());
}

// 9 and 14: a baseline that is not one, or that holds two different entries for one comparison.
#[test]
fn baselines_that_cannot_be_gated_against() {
    let c = Case::new();
    let b = c.out.parent().unwrap().join("b.json");
    let r = c.run_cmd(validate_cmd(&c, &["hw_p4", "--quiet", "--update-baseline", "--baseline", b.to_str().unwrap()]));
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let good: Value = serde_json::from_slice(&std::fs::read(&b).unwrap()).unwrap();
    let mut dup = good.clone();
    let mut e = dup["entries"][0].clone();
    dup["entries"].as_array_mut().unwrap().push(e.clone());
    std::fs::write(&b, serde_json::to_string(&dup).unwrap()).unwrap();
    let r = c.run_cmd(validate_cmd(&c, &["hw_p4", "--quiet", "--baseline", b.to_str().unwrap()]));
    assert_eq!(r.code, Some(0), "an identical duplicate is harmless: {}", r.stderr);
    e["verdict"] = if e["verdict"] == "agrees" { "disagrees".into() } else { "agrees".into() };
    dup["entries"].as_array_mut().unwrap().push(e);
    std::fs::write(&b, serde_json::to_string(&dup).unwrap()).unwrap();
    std::fs::remove_dir_all(&c.out).unwrap();
    let r = c.run_cmd(validate_cmd(&c, &["hw_p4", "--quiet", "--baseline", b.to_str().unwrap()]));
    refused_early(&r, &c, &[&format!("baseline {}: two different comparison entries for", b.display())]);
    for (text, needle) in
        [("[1,2,3]", "the top level is an array"), ("\"x\"", "the top level is a string"), ("{}", "not a baseline: missing field")]
    {
        std::fs::write(&b, text).unwrap();
        let r = c.run_cmd(validate_cmd(&c, &["hw_p4", "--quiet", "--baseline", b.to_str().unwrap()]));
        refused_early(&r, &c, &[needle]);
    }
}

// 10: off a terminal, one plain line per (system, stage, run) on stdout.
#[test]
fn plain_progress_lines_off_a_terminal() {
    let c = Case::new();
    let r = c.run(&["hw_p4"]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let rows = r.rows(HW4).count();
    let lines = r.stdout.lines().filter(|l| l.starts_with(&format!("{HW4} "))).count();
    assert_eq!(lines, rows, "one line per (stage, run):\n{}", r.stdout);
    println!("exit {:?}; {lines} progress lines for {rows} results, stdout a pipe", r.code);
}

// 11: input errors are errors in junit.xml, the command line's too.
#[test]
fn junit_counts_every_input_error() {
    let c = Case::new();
    let f = c.toml(HW);
    c.edit(&f, "M = 1.5", "M = -1.5");
    let r = c.run(&["hw_p1", "hw_p4", "no_such_system"]);
    assert_eq!(r.code, Some(2));
    let x = std::fs::read_to_string(c.out.join("junit.xml")).unwrap();
    let errors: usize = x.split("<error").count() - 1;
    assert_eq!(errors, r.errors().len(), "one <error> per input error:\n{x}");
    assert!(errors >= 2 && x.contains("no_such_system") && x.contains(&f.display().to_string()), "{x}");
    let top = x.lines().find(|l| l.contains("<testsuites")).unwrap();
    assert!(top.contains(&format!("errors=\"{errors}\"")), "{top}");
    println!("exit {:?}; junit.xml: {top}", r.code);
}

// 12: resource caps.
#[test]
fn resource_caps_are_refused_with_the_limit() {
    broken_toml("horizon = 3.0", "horizon = 20000.0", &["run `run_a`", "steps, more than the 1e7 a run may take"]);
    let c = Case::new();
    let f = c.toml(HW);
    c.edit(&f, "timestep = 1e-3", "timestep = 1e-4\noutput_dt = 1e-4");
    let r = c.run(&["hw_p1", "hw_p4"]);
    r.input_error(HW, &f, &["run `run_a`", "3.000e4 output points, more than the 1e4 a run may write"]);
    r.survived(&[HW4]);
    let c = Case::new();
    let r = c.run(&["hw_p1", "--jobs", "30000"]);
    refused_early(&r, &c, &["--jobs 30000: more than the 256 worker threads"]);
}

// 13: the folder holds exactly what its summary describes; a killed run's leftovers go.
#[test]
fn stale_reports_and_temporaries_are_removed() {
    let c = Case::new();
    assert_eq!(c.run(&["hw_p1", "--quiet"]).code, Some(0));
    assert!(c.out.join("csv").join(HW).is_dir());
    // What a kill -9 leaves: a half-written set and a temporary file of a process long gone.
    std::fs::create_dir(c.out.join(".reports.1-4294967295")).unwrap();
    std::fs::write(c.out.join(".reports.1-4294967295/summary.json"), "half").unwrap();
    std::fs::write(c.out.join(".baseline.json.tmp4294967295.AAAAAAAA"), "half").unwrap();
    let r = c.run(&["hw_p4", "--quiet"]);
    assert_eq!(r.code, Some(0));
    let csv = names(&c.out.join("csv"));
    assert_eq!(csv, vec![HW4.to_string()], "only the CSVs of the systems in summary.json");
    // Each CSV is one result's, and summary.json lists every file of the set.
    let files: Vec<&str> = r.summary()["files"].as_array().unwrap().iter().map(|f| f.as_str().unwrap()).collect();
    for f in walk(&c.out.join("csv").join(HW4)) {
        assert!(
            r.rows(HW4).any(|x| format!("{}__{}.csv.gz", x["stage"].as_str().unwrap(), x["run"].as_str().unwrap()) == f),
            "stale CSV {f}"
        );
        assert!(files.contains(&format!("csv/{HW4}/{f}").as_str()), "{f} is not listed in summary.json");
    }
    assert!(!c.out.join(".reports.1-4294967295").exists() && !c.out.join(".baseline.json.tmp4294967295.AAAAAAAA").exists());
    println!("exit {:?}; after hw_p1 then hw_p4: csv/ holds {csv:?}; the stale set and temporary are gone", r.code);
}

// 14: messages that said the wrong thing.
#[test]
fn messages_say_what_is_wrong_once() {
    let c = Case::new();
    let f = c.toml(HW);
    c.edit(&f, "[params.nominal", "[params.nominal.");
    let r = c.run(&["hw_p1", "hw_p4"]);
    assert_eq!(r.code, Some(2));
    let line = r.stderr.lines().find(|l| l.contains(HW)).unwrap();
    assert_eq!(line.matches(&f.display().to_string()).count(), 1, "the path once: {line}");
    // The count line, then the report path, end the output.
    let lines: Vec<&str> = r.stdout.lines().collect();
    let (count, path) = (lines[lines.len() - 2], lines[lines.len() - 1]);
    assert!(count.contains("1 system not validated"), "{count}");
    assert!(path.starts_with("reports: ") && path.ends_with("index.html"), "{path}");
    assert!(r.stdout.contains(&format!("{HW}: not validated")), "{}", r.stdout);
    println!("exit {:?}; {line}; {count}", r.code);
}

/// The names of the systems a report set describes, read from each of its files: the
/// summary's chains, the junit suites, the markdown's system headings and the CSV folders.
fn set_systems(out: &Path) -> [Vec<String>; 3] {
    let s: Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let summary: Vec<String> = s["systems"].as_array().unwrap().iter().map(|x| x["system"].as_str().unwrap().to_string()).collect();
    let junit = std::fs::read_to_string(out.join("junit.xml")).unwrap();
    let suites: Vec<String> = junit.split("<testsuite name=\"").skip(1).map(|x| x.split('"').next().unwrap().to_string()).collect();
    let csv = names(&out.join("csv"));
    [summary, suites, csv]
}

// 3: two runs on one --out: one whole set at the end, from one of them.
#[test]
fn two_runs_on_one_out_leave_one_whole_set() {
    for round in 0..3 {
        let c = Case::new();
        let spawn = |id: &str| {
            let mut cmd = validate_cmd(&c, &[id, "--quiet"]);
            cmd.arg("--mjcf-dir").arg(&c.mjcf).arg("--data-dir").arg(&c.data).current_dir(&c.cwd);
            cmd.env("XVAL_TEST_WRITE_DELAY_MS", "10").stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap()
        };
        let (a, b) = (spawn("hw_p1"), spawn("hw_p4"));
        let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
        assert_eq!((a.status.code(), b.status.code()), (Some(0), Some(0)));
        one_set(&c.out).expect("a report set");
        let [summary, suites, csv] = set_systems(&c.out);
        assert_eq!(summary.len(), 1, "{summary:?}");
        assert_eq!(suites, summary, "junit.xml and summary.json from one run");
        assert_eq!(csv, summary, "csv/ and summary.json from one run");
        let waited = [&a, &b].iter().any(|o| String::from_utf8_lossy(&o.stderr).contains("waiting for another run"));
        println!("round {round}: both exit 0; the set is {summary:?}'s; one waited for the other's write: {waited}");
    }
}

// 2: a signal or a kill at any point of the write phase leaves one whole set, old or new.
#[test]
fn write_phase_interrupted_anywhere_leaves_one_whole_set() {
    use std::io::BufRead;
    let c = Case::new();
    assert_eq!(c.run(&["hw_p4", "--quiet"]).code, Some(0));
    let mut old_set = one_set(&c.out).unwrap();
    let mut old_summary = std::fs::read(c.out.join("summary.json")).unwrap();
    // The second run writes hw_p1 and hw_p4: 7 reports (two system pages) and the CSVs of the
    // disagreeing comparisons (8 of hw_p4's alone), then the swap.
    for (signal, after) in [("INT", 1), ("INT", 6), ("KILL", 1), ("KILL", 9), ("INT", usize::MAX), ("KILL", usize::MAX)] {
        let mut cmd = validate_cmd(&c, &["hw_p1", "hw_p4", "--quiet"]);
        cmd.arg("--mjcf-dir").arg(&c.mjcf).arg("--data-dir").arg(&c.data).current_dir(&c.cwd);
        let mut child = cmd.env("XVAL_TEST_WRITE_DELAY_MS", "100").stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
        let mut lines = std::io::BufReader::new(child.stderr.take().unwrap()).lines();
        let mut seen = 0;
        for l in lines.by_ref() {
            let l = l.unwrap();
            if l.starts_with("write-hook:") {
                seen += 1;
                if seen == after || (after == usize::MAX && l.contains("(swapped)")) {
                    break;
                }
            }
        }
        assert!(Command::new("kill").args([&format!("-{signal}"), &child.id().to_string()]).status().unwrap().success());
        let rest: Vec<String> = lines.map_while(Result::ok).collect();
        let status = child.wait().unwrap();
        let set = set_in(&c.out, signal == "KILL").expect("a report set");
        let swapped = after == usize::MAX;
        if swapped {
            assert_ne!(set, old_set, "{signal} after the swap: the new set");
            let [summary, suites, csv] = set_systems(&c.out);
            assert_eq!(summary, vec![HW.to_string(), HW4.to_string()]);
            assert_eq!((&suites, &csv), (&summary, &summary), "every file of the new set");
        } else {
            assert_eq!(set, old_set, "{signal} after {after} files: the old set");
            assert_eq!(std::fs::read(c.out.join("summary.json")).unwrap(), old_summary);
        }
        if signal == "INT" {
            assert_eq!(status.code(), Some(130), "{rest:?}");
            let said = rest.iter().find(|l| l.contains("interrupted")).cloned().unwrap_or_default();
            assert!(said.contains(if swapped { "after the new reports were written" } else { "are unchanged" }), "{said}");
        }
        println!(
            "{signal} after {}: exit {:?}; the {} set stands whole",
            if swapped { "the swap".into() } else { format!("{after} files") },
            status.code(),
            if swapped { "new" } else { "old" }
        );
        // After a swap, a plain hw_p4 run writes the "old" set of the next point.
        if swapped {
            assert_eq!(c.run(&["hw_p4", "--quiet"]).code, Some(0));
            old_set = one_set(&c.out).unwrap();
            old_summary = std::fs::read(c.out.join("summary.json")).unwrap();
        }
    }
    // A clean run removes what the kills left (staging folders).
    assert_eq!(c.run(&["hw_p4", "--quiet"]).code, Some(0));
    let hidden: Vec<String> = names(&c.out).into_iter().filter(|n| n.starts_with(".reports.")).collect();
    assert_eq!(hidden.len(), 1, "one set folder after a clean run: {hidden:?}");
}

// ---- Issue 27: an installed tool that never touches what is not its own. ----

/// Runs the binary on `c`'s inputs with `--out out` and the environment given, with none of
/// [`Case::run`]'s checks of the folder (these cases leave it in states of their own).
fn raw(c: &Case, args: &[&str], out: &Path, env: &[(&str, &str)]) -> Run {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_validate"));
    cmd.args(args).arg("--out").arg(out).arg("--mjcf-dir").arg(&c.mjcf).arg("--data-dir").arg(&c.data).current_dir(&c.cwd);
    for (k, v) in env {
        cmd.env(k, v);
    }
    let t0 = Instant::now();
    let o = cmd.output().expect("validate runs");
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!stderr.contains("panicked") && o.status.code() != Some(101), "the binary panicked:\n{stderr}");
    assert_ne!(o.status.code(), None, "killed by a signal:\n{stderr}");
    Run {
        code: o.status.code(),
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr,
        summary: std::fs::read(out.join("summary.json")).ok().and_then(|b| serde_json::from_slice(&b).ok()),
        wall: t0.elapsed(),
    }
}

/// Every file and link under `dir` with its content (a link as its target), to compare a
/// folder before and after.
fn snapshot(dir: &Path) -> Vec<(String, String)> {
    walk(dir)
        .into_iter()
        .map(|n| {
            let p = dir.join(&n);
            let what = match std::fs::read_link(&p) {
                Ok(t) => format!("-> {}", t.display()),
                Err(_) => String::from_utf8_lossy(&std::fs::read(&p).unwrap_or_default()).into_owned(),
            };
            (n, what)
        })
        .collect()
}

// 27.1: a folder of the user's own as --out is refused before any work, and left whole.
#[test]
fn a_user_folder_as_out_is_refused_and_left_whole() {
    let c = Case::new();
    for files in [
        vec!["systems/hw_p4.rs", "csv/data.csv", "index.html", "details.md", ".reports.mine/notes", "summary.json"],
        vec!["notes.txt"],
        vec![".hidden"],
    ] {
        let mine = c.cwd.parent().unwrap().join("mine");
        let _ = std::fs::remove_dir_all(&mine);
        for f in &files {
            let p = mine.join(f);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(&p, format!("my {f}")).unwrap();
        }
        let before = snapshot(&mine);
        let r = raw(&c, &["hw_p4", "--quiet"], &mine, &[]);
        assert_eq!(r.code, Some(2), "{files:?}: {}", r.stderr);
        assert!(r.stderr.contains("not a report folder of this suite") && r.stderr.contains("choose another --out"), "{}", r.stderr);
        assert!(r.wall < Duration::from_secs(5), "refused before any work");
        assert_eq!(snapshot(&mine), before, "{files:?}: nothing added, changed or removed");
        println!("exit 2; {}", r.stderr.trim_end());
    }
    // A folder the suite wrote is its own: a second run there is fine.
    let r = c.run(&["hw_p4", "--quiet"]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(c.out.join(".xval-reports").is_file(), "the folder is marked");
    assert_eq!(c.run(&["hw_p4", "--quiet"]).code, Some(0));
}

/// The pids the next few processes are likely to get (Linux hands them out in order).
fn next_pids(n: u32) -> std::ops::Range<u32> {
    let p = Command::new("true").spawn().unwrap();
    let id = p.id();
    let _ = p.wait_with_output();
    id + 1..id + 1 + n
}

// 27.2: links planted at temporary names are never followed; a baseline that is a link is
// updated at its target, keeping its mode.
#[test]
fn planted_links_are_not_followed_and_a_linked_baseline_keeps_its_target() {
    use std::os::unix::fs::PermissionsExt;
    let c = Case::new();
    assert_eq!(c.run(&["hw_p4", "--quiet"]).code, Some(0));
    let victim = c.cwd.parent().unwrap().join("victim.txt");
    std::fs::write(&victim, "precious").unwrap();
    let bdir = c.cwd.parent().unwrap().join("b");
    std::fs::create_dir(&bdir).unwrap();
    for pid in next_pids(300) {
        for (dir, n) in [
            (&c.out, format!(".validate-probe{pid}")),
            (&c.out, format!(".summary.json.tmp{pid}")),
            (&bdir, format!(".baseline.json.tmp{pid}")),
        ] {
            std::os::unix::fs::symlink(&victim, dir.join(n)).unwrap();
        }
    }
    // The baseline itself a link to a file of mode 0600.
    let real = bdir.join("real.json");
    std::fs::write(&real, "{\"schema_version\": 1, \"entries\": []}").unwrap();
    std::fs::set_permissions(&real, std::fs::Permissions::from_mode(0o600)).unwrap();
    let link = bdir.join("baseline.json");
    std::os::unix::fs::symlink("real.json", &link).unwrap();
    let r = raw(&c, &["hw_p4", "--quiet", "--update-baseline", "--baseline", link.to_str().unwrap()], &c.out, &[]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious", "the victim is untouched");
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the baseline link stays a link");
    assert!(std::fs::read_to_string(&real).unwrap().contains(HW4), "the update went to the link's target");
    assert_eq!(std::fs::metadata(&real).unwrap().permissions().mode() & 0o777, 0o600, "the target keeps its mode");
    println!("exit 0; 900 planted links not followed; the linked baseline updated at its target, mode 0600 kept");
}

// 27.3: names from a data file are checked before they become paths or terminal text.
#[test]
fn unsafe_run_names_are_input_errors() {
    for (name, shown) in
        [("\"x/../../elsewhere/pwn\"", "x/../../elsewhere/pwn"), ("\"a\\u001b[31mred\"", "a\\u{1b}[31mred"), ("\"..\"", "..")]
    {
        let c = Case::new();
        let f = c.toml(HW);
        c.edit(&f, "[runs.run_a]", &format!("[runs.{name}]"));
        let r = c.run(&["hw_p1", "hw_p4"]);
        let msg = r.input_error(HW, &f, &["run name", "letters, digits"]);
        assert!(msg.contains(shown), "{msg}");
        assert!(!r.stderr.contains('\u{1b}') && !r.stdout.contains('\u{1b}'), "an escape reached the terminal");
        assert!(!c.cwd.parent().unwrap().join("elsewhere").exists(), "nothing written outside --out");
        r.survived(&[HW4]);
    }
}

// 27.4 and 27.5: concurrent updates keep both; what a run did not carry out is kept.
#[test]
fn baseline_updates_keep_what_they_did_not_measure() {
    let c = Case::new();
    let b = c.cwd.parent().unwrap().join("baseline.json");
    let bs = b.to_str().unwrap();
    let count = |system: &str| -> usize {
        let v: Value = serde_json::from_slice(&std::fs::read(&b).unwrap()).unwrap();
        v["entries"].as_array().unwrap().iter().filter(|e| e["system"] == system).count()
    };
    for round in 0..2 {
        let _ = std::fs::remove_file(&b);
        let spawn = |id: &str, out: &str| {
            let mut cmd = Command::new(env!("CARGO_BIN_EXE_validate"));
            cmd.args([id, "--quiet", "--update-baseline", "--baseline", bs, "--out"]).arg(c.cwd.parent().unwrap().join(out));
            cmd.arg("--mjcf-dir").arg(&c.mjcf).arg("--data-dir").arg(&c.data).current_dir(&c.cwd);
            cmd.stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap()
        };
        let (x, y) = (spawn("hw_p1", "o1"), spawn("hw_p4", "o2"));
        let (x, y) = (x.wait_with_output().unwrap(), y.wait_with_output().unwrap());
        assert_eq!((x.status.code(), y.status.code()), (Some(0), Some(0)));
        assert!(count(HW) > 0 && count(HW4) > 0, "round {round}: both updates kept ({} and {})", count(HW), count(HW4));
    }
    let (n1, n4) = (count(HW), count(HW4));
    // hw_p1 broken: its entries stay, and the run says so.
    let f = c.toml(HW);
    c.edit(&f, "M = 1.5", "M = -1.5");
    let r = raw(&c, &["hw_p1", "hw_p4", "--quiet", "--update-baseline", "--baseline", bs], &c.out, &[]);
    assert_eq!(r.code, Some(2));
    assert_eq!((count(HW), count(HW4)), (n1, n4), "an input error erases nothing");
    assert!(r.stderr.contains("keeps the entries of what this run did not carry out") && r.stderr.contains(HW), "{}", r.stderr);
    // One bad run of hw_p1: that run's entries stay, the others are the new run's.
    c.edit(&f, "M = -1.5", "M = 1.5");
    c.edit(&f, "horizon = 3.0", "horizon = -3.0");
    let r = raw(&c, &["hw_p1", "--quiet", "--update-baseline", "--baseline", bs], &c.out, &[]);
    assert_eq!(r.code, Some(2));
    assert_eq!(count(HW), n1, "the bad run's entries are kept");
    println!("exit 2; {}", r.stderr.lines().last().unwrap_or_default());
}

// 27.8: states a copy or a user leaves the folder in are recovered.
#[test]
fn a_copied_or_damaged_report_folder_is_recovered() {
    let c = Case::new();
    assert_eq!(c.run(&["hw_p4", "--quiet"]).code, Some(0));
    let copy = c.cwd.parent().unwrap().join("copy");
    assert!(Command::new("cp").arg("-rL").arg(&c.out).arg(&copy).status().unwrap().success());
    let r = raw(&c, &["hw_p4", "--quiet"], &copy, &[]);
    assert_eq!(r.code, Some(0), "after cp -rL: {}", r.stderr);
    one_set(&copy).expect("one whole set");
    let set = std::fs::read_link(copy.join(".reports")).unwrap();
    std::fs::remove_dir_all(copy.join(set)).unwrap();
    let r = raw(&c, &["hw_p4", "--quiet"], &copy, &[]);
    assert_eq!(r.code, Some(0), "after the set folder was deleted: {}", r.stderr);
    one_set(&copy).expect("one whole set");
    println!("exit 0 after cp -rL, and after the current set folder was deleted by hand");
}

// 27.11: results are shown whatever TERM says.
#[test]
fn results_show_on_a_dumb_terminal() {
    let c = Case::new();
    let cmd = format!(
        "{} hw_p4 --out {} --mjcf-dir {} --data-dir {}",
        env!("CARGO_BIN_EXE_validate"),
        c.out.display(),
        c.mjcf.display(),
        c.data.display()
    );
    // `script` gives the binary a terminal on stdout and stderr.
    let o = Command::new("script").args(["-qec", &cmd, "/dev/null"]).env("TERM", "dumb").current_dir(&c.cwd).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    let lines = text.lines().filter(|l| l.starts_with(&format!("{HW4} "))).count();
    assert!(lines > 0, "no result line under TERM=dumb:\n{text}");
    println!("TERM=dumb on a terminal: {lines} result lines");
}

// 27.12: a baseline whose figures could not come from a run is refused; a missing figure is a change.
#[test]
fn baseline_figures_are_checked() {
    let c = Case::new();
    let b = c.cwd.parent().unwrap().join("baseline.json");
    let bs = b.to_str().unwrap();
    assert_eq!(raw(&c, &["hw_p4", "--quiet", "--update-baseline", "--baseline", bs], &c.out, &[]).code, Some(0));
    let mut v: Value = serde_json::from_slice(&std::fs::read(&b).unwrap()).unwrap();
    let original = v.clone();
    for e in v["entries"].as_array_mut().unwrap() {
        for k in ["l1_usage", "l2_usage"] {
            if e.get(k).is_some_and(|x| x.is_number()) {
                e[k] = 1e308.into();
            }
        }
    }
    std::fs::write(&b, serde_json::to_string(&v).unwrap()).unwrap();
    let r = raw(&c, &["hw_p4", "--quiet", "--baseline", bs], &c.out, &[]);
    assert_eq!(r.code, Some(2), "{}", r.stderr);
    assert!(r.stderr.contains("an agreeing comparison is within its tolerance there"), "{}", r.stderr);
    println!("exit 2; {}", r.stderr.trim_end());
    let mut v = original;
    for e in v["entries"].as_array_mut().unwrap() {
        for k in ["l1_usage", "l2_usage", "l4_usage"] {
            if e.get(k).is_some() {
                e[k] = Value::Null;
            }
        }
    }
    std::fs::write(&b, serde_json::to_string(&v).unwrap()).unwrap();
    let r = raw(&c, &["hw_p4", "--quiet", "--baseline", bs], &c.out, &[]);
    assert_eq!(r.code, Some(1), "a figure the baseline lacks is a change: {}", r.stderr);
    assert!(r.stderr.contains("null in the baseline"), "{}", r.stderr);
}

// 27.13 and 27.14: a signal while a large baseline is read; a crashed run's temporary file.
#[test]
fn early_signals_and_old_temporaries() {
    let c = Case::new();
    let b = c.cwd.parent().unwrap().join("baseline.json");
    let bs = b.to_str().unwrap();
    // 60 MB of valid JSON: reading and checking it takes a while.
    let entry = r#"{"system":"zz","stage":"s","run":"r","verdict":"agrees","level":null,"component":null}"#;
    let mut text = String::from("{\"schema_version\": 1, \"entries\": [");
    for i in 0..600_000 {
        text.push_str(&entry.replace("\"r\"", &format!("\"r{i}\"")));
        text.push(',');
    }
    text.pop();
    text.push_str("]}");
    std::fs::write(&b, &text).unwrap();
    let stale = c.cwd.parent().unwrap().join(".baseline.json.tmp4294967295.AAAAAAAA");
    std::fs::write(&stale, "half").unwrap();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_validate"));
    cmd.args(["hw_p4", "--quiet", "--baseline", bs, "--out"]).arg(&c.out).current_dir(&c.cwd);
    let child = cmd.stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    std::thread::sleep(Duration::from_millis(30));
    assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("interrupted"));
    assert!(!stale.exists(), "a dead process's temporary file beside the baseline is removed");
    println!("SIGINT 30 ms in: exit 130; the stale temporary file is gone");
}

// 27.15: the small ones.
#[test]
fn small_ones_say_what_is_wrong() {
    let c = Case::new();
    // A symbolic link loop as --out.
    let a = c.cwd.parent().unwrap().join("loop_a");
    let bb = c.cwd.parent().unwrap().join("loop_b");
    std::os::unix::fs::symlink(&bb, &a).unwrap();
    std::os::unix::fs::symlink(&a, &bb).unwrap();
    let r = raw(&c, &["hw_p4"], &a, &[]);
    assert_eq!(r.code, Some(2));
    assert!(r.stderr.contains("a loop of symbolic links"), "{}", r.stderr);
    // A prefix of a teaching example's id.
    let r = c.run(&["example"]);
    assert_eq!(r.code, Some(2));
    assert!(r.stderr.contains("example_pendulum") && r.stderr.contains("whole id"), "{}", r.stderr);
    // A refused --baseline leaves no --out behind.
    let fresh = c.cwd.parent().unwrap().join("never");
    let r = raw(&c, &["hw_p4", "--baseline", "/nonexistent/baseline.json"], &fresh, &[]);
    assert_eq!(r.code, Some(2));
    assert!(!fresh.exists(), "--out created although the run was refused");
    // A sampling key naming no coordinate.
    let c = Case::new();
    let f = c.toml(HW);
    c.edit(&f, "qd = { x = [-2.0, 2.0], th = [-6.0, 6.0] }", "qd = { x = [-2.0, 2.0], th = [-6.0, 6.0], thetaa = [0.0, 1.0] }");
    let r = c.run(&["hw_p1", "hw_p4"]);
    r.input_error(HW, &f, &["sampling.qd names `thetaa`"]);
    r.survived(&[HW4]);
    // A 200 KB line of a broken data file is not echoed whole.
    let c = Case::new();
    let f = c.toml(HW);
    c.edit(&f, "[sampling]", &format!("junk = {}\n[sampling]", "x".repeat(200_000)));
    let r = c.run(&["hw_p1", "hw_p4"]);
    let msg = r.input_error(HW, &f, &[]);
    assert!(msg.len() < 2000 && r.stderr.lines().all(|l| l.len() < 2000), "{} bytes", msg.len());
    assert!(msg.contains("more characters"), "{msg}");
}

// 27.6: every file a model loads goes through the guards.
#[test]
fn files_a_model_loads_are_guarded() {
    // A named pipe as an include: refused at once, not a hang.
    let msg = broken_mjcf(
        |c, f| {
            assert!(Command::new("mkfifo").arg(c.mjcf.join("pipe.xml")).status().unwrap().success());
            c.edit(f, "</mujoco>", "<include file=\"pipe.xml\"/></mujoco>");
        },
        &["<include file=\"pipe.xml\">", "not a regular file"],
    );
    println!("{msg}");
    // A 2 MB include: over the model's limit.
    broken_mjcf(
        |c, f| {
            std::fs::write(c.mjcf.join("big.xml"), format!("<mujoco>{}</mujoco>", " ".repeat(2 << 20))).unwrap();
            c.edit(f, "</mujoco>", "<include file=\"big.xml\"/></mujoco>");
        },
        &["<include file=\"big.xml\">", "more than the 1048576 bytes"],
    );
    // A mesh outside the models folder.
    broken_mjcf(
        |c, f| {
            std::fs::write(c.cwd.parent().unwrap().join("outside.stl"), "solid x\nendsolid x\n").unwrap();
            c.edit(f, "</mujoco>", "<asset><mesh name=\"m\" file=\"../outside.stl\"/></asset></mujoco>");
        },
        &["<mesh file=\"../outside.stl\">", "outside the models folder"],
    );
}

// 27.9: dynamics settings the system does not declare are refused, on the element or in a default.
#[test]
fn undeclared_dynamics_settings_are_refused() {
    broken_mjcf(
        |c, f| c.edit(f, "stiffness=\"12\"", "stiffness=\"12\" damping=\"0.3\""),
        &["<joint name=\"x\" damping=\"0.3\">", "remove it"],
    );
    broken_mjcf(
        |c, f| c.edit(f, "stiffness=\"12\"", "stiffness=\"12\" frictionloss=\"0.2\""),
        &["<joint name=\"x\" frictionloss=\"0.2\">"],
    );
    let msg = broken_mjcf(
        |c, f| c.edit(f, "<worldbody>", "<default><joint armature=\"0.1\"/></default><worldbody>"),
        &["armature=\"0.1\"", "default class"],
    );
    println!("{msg}");
    broken_mjcf(|c, f| c.edit(f, "<option ", "<option density=\"1.2\" "), &["density=\"1.2\"", "fluid forces"]);
    // A joint limit.
    broken_mjcf(
        |c, f| c.edit(f, "stiffness=\"12\"", "stiffness=\"12\" limited=\"true\" range=\"-1 1\""),
        &["<joint name=\"x\" limited=\"true\">"],
    );
    // The input's actuator as a servo (a spring at zero control), with a gear, or one no input drives.
    broken_mjcf(
        |c, f| {
            c.edit(
                f,
                "<motor name=\"F\" joint=\"x\" gear=\"1\" ctrllimited=\"false\"/>",
                "<position name=\"F\" joint=\"x\" kp=\"50\" ctrllimited=\"false\"/>",
            )
        },
        &["<actuator name=\"F\">", "must be applied as a force"],
    );
    broken_mjcf(|c, f| c.edit(f, "gear=\"1\" ctrllimited", "gear=\"2\" ctrllimited"), &["<actuator name=\"F\">", "gear [2.0"]);
    broken_mjcf(
        |c, f| c.edit(f, "</actuator>", "<position name=\"hold\" joint=\"th\" kp=\"5\"/></actuator>"),
        &["<actuator name=\"hold\">", "no input of the system drives it"],
    );
}

// 27.7: a data file with more runs than the cap is refused before any run starts.
#[test]
fn too_many_runs_are_refused() {
    let c = Case::new();
    let f = c.toml(HW);
    let text = std::fs::read_to_string(&f).unwrap();
    let (a, b) = (text.find("[runs.run_a]").unwrap(), text.find("[runs.run_b]").unwrap());
    let block = &text[a..b];
    let extra: String = (0..300).map(|i| block.replace("[runs.run_a]", &format!("[runs.r{i}]"))).collect();
    c.write(&f, &format!("{}{extra}{}", &text[..b], &text[b..]));
    let r = c.run(&["hw_p1", "hw_p4"]);
    let msg = r.input_error(HW, &f, &["runs: at most 256 are supported in one data file"]);
    assert!(msg.starts_with("303 runs") || msg.contains("303 runs"), "{msg}");
    r.not_validated(HW);
    r.survived(&[HW4]);
}

// 27.15: a file-size limit (SIGXFSZ) fails the write with a message, never a silent kill.
#[test]
fn a_file_size_limit_is_an_error_not_a_kill() {
    let c = Case::new();
    let cmd = format!(
        "ulimit -f 40; exec {} hw_p4 --quiet --out {} --mjcf-dir {} --data-dir {}",
        env!("CARGO_BIN_EXE_validate"),
        c.out.display(),
        c.mjcf.display(),
        c.data.display()
    );
    let o = Command::new("bash").args(["-c", &cmd]).current_dir(&c.cwd).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "exit code (None: killed by a signal): {err}");
    assert!(err.contains("File too large") && err.contains("writing the reports"), "{err}");
    assert!(!c.out.join("summary.json").exists(), "no half-written set is swapped in");
    println!("exit 2; {}", err.trim_end());
}
