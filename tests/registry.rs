//! Every registered system, wired in from the registry: its files load, its layout is sound,
//! and the full ladder yields a verdict for every stage and run.

use std::collections::BTreeSet;
use xval::config::SystemConfig;
use xval::report::Verdict;
use xval::{Sources, StageKind};

fn sources() -> Sources {
    Sources { mjcf_dir: xval_systems::mjcf_dir(), data_dir: xval_systems::data_dir() }
}

#[test]
fn every_system_has_a_sound_layout_and_loadable_files() {
    let src = sources();
    for s in xval_systems::all() {
        xval::system::check_layout(s).unwrap();
        let cfg = SystemConfig::load(&src.toml(s.id())).unwrap();
        let model = mujoco::Model::from_xml_file(src.mjcf(s.id())).unwrap();
        xval::engine::EngineMap::new(s, &model).unwrap_or_else(|e| panic!("{}: {e}", s.id()));
        assert_eq!(model.integrator(), mujoco::Integrator::RK4, "{}: validation models use RK4", s.id());
        assert!(model.energy_enabled(), "{}: energy flag", s.id());
        for (set, table) in &cfg.params {
            s.bind(set, table).unwrap_or_else(|e| panic!("{}: {e}", s.id()));
        }
        let names = s.stage_names();
        let unique: BTreeSet<_> = names.iter().collect();
        assert_eq!(unique.len(), names.len(), "{}: stage names must be unique", s.id());
    }
}

/// The full ladder on every system (this is `validate all` without the CLI).
#[test]
fn every_stage_and_run_gets_a_verdict_and_project_stages_agree() {
    let src = sources();
    let systems = xval_systems::all();
    let summary = xval::validate(&systems, &src, &|_, _| {});
    assert!(summary.errors.is_empty(), "input errors: {:?}", summary.errors);
    for s in &systems {
        let cfg = SystemConfig::load(&src.toml(s.id())).unwrap();
        for stage in s.stage_names() {
            for run in cfg.runs.keys() {
                let rows: Vec<_> = summary.results.iter().filter(|r| r.system == s.id() && r.stage == stage && &r.run == run).collect();
                assert_eq!(rows.len(), 1, "{} {stage} {run}", s.id());
                let r = rows[0];
                assert!(r.l1.is_some() && r.l2.is_some() && r.l3.is_some(), "{} {stage} {run}: every level measured", s.id());
                assert!(r.engine_steps > 0);
                if r.verdict == Verdict::Disagrees {
                    assert!(r.level.is_some() && r.component.is_some(), "{} {stage} {run}: a disagreement names level and component", s.id());
                }
                if r.kind == StageKind::Project {
                    assert_eq!(r.verdict, Verdict::Agrees, "{} {stage} {run}: the project's own derivation must agree: {:?}", s.id(), r.reason);
                }
            }
        }
        let chain = summary.systems.iter().find(|c| c.system == s.id()).unwrap();
        assert_eq!(chain.chain.iter().map(|c| c.stage.as_str()).collect::<Vec<_>>(), s.stage_names());
    }
    // What the ladder measures on the notes (a change here is a change of verdict, not noise):
    let row = |sys: &str, st: &str, run: &str| {
        summary.results.iter().find(|r| r.system.starts_with(sys) && r.stage == st && r.run == run).unwrap().clone()
    };
    let m = row("lab1", "state.matrix", "run_d");
    assert_eq!((m.verdict, m.component.as_deref()), (Verdict::Disagrees, Some("th''")), "eq. (3)'s sign of (g/r) sin x3");
    let c = row("lab1", "code", "run_d");
    assert_eq!((c.verdict, c.component.as_deref()), (Verdict::Disagrees, Some("r''")), "the listing's abs(temp<2*eps)");
    let n = row("hw_p1", "newton.state", "run_a");
    assert_eq!((n.verdict, n.component.as_deref()), (Verdict::Disagrees, Some("x''")), "sin x1 in the x3' row");
    for st in ["newton.explicit", "lagrange.energy", "lagrange.coupled"] {
        assert_eq!(row("hw_p1", st, "run_b").verdict, Verdict::Agrees, "{st}");
    }
    let mid = row("mid_p1", "coupled.numbered", "run_a");
    assert_eq!((mid.verdict, mid.component.as_deref()), (Verdict::Disagrees, Some("ph''")), "(2) as numbered ends in - L th''");
    assert_eq!(row("mid_p1", "coupled", "run_a").verdict, Verdict::Agrees);
    let n = &row("mid_p1", "project", "run_a").l2.unwrap().monitors[0];
    assert!(!n.engine_sign_changes.is_empty(), "the normal force changes sign in run_a: {n:?}");
    assert_eq!(n.hand_sign_changes.len(), n.engine_sign_changes.len());
    for (h, e) in n.hand_sign_changes.iter().zip(&n.engine_sign_changes) {
        assert!((h - e).abs() < 1e-3, "hand and engine place N's sign changes alike: {n:?}");
    }
    let m2 = row("mid_p2", "lagrange.coupled.th_eom", "run_a");
    assert_eq!((m2.verdict, m2.component.as_deref()), (Verdict::Disagrees, Some("th''")), "827's + m g x sin th");
    assert_eq!(row("mid_p2", "lagrange.explicit", "run_a").verdict, Verdict::Agrees);
    let p4 = row("hw_p4", "lagrange.energy", "run_a");
    assert_eq!((p4.verdict, p4.component.as_deref()), (Verdict::Disagrees, Some("T")), "vertical velocity x' - L th' in T");
    let p5 = row("hw_p5", "project", "run_a").l2.unwrap().violation.unwrap();
    assert!(p5.pass && p5.max_abs > 0.0, "the soft rolling constraint's violation is measured: {p5:?}");
    let l3 = row("lab1", "explicit", "run_b").l3.unwrap();
    assert!(l3.order.unwrap() > 3.5, "the engine converges to eq. (1)-(2) at RK4's order: {l3:?}");
    let l3 = row("lab1", "state.matrix", "run_b").l3.unwrap();
    assert!(l3.order.unwrap().abs() < 0.5, "and plateaus against eq. (3): {l3:?}");
    // lab4_half_car: the printed moment equation without the lever arm a (12745, 12759-12765).
    for st in ["coupled", "explicit"] {
        let r = row("lab4", st, "run_a");
        assert_eq!((r.verdict, r.level, r.component.as_deref()), (Verdict::Disagrees, Some(xval::report::Level::L1), Some("r'")), "{st}: Iz r' = Yf cos(delta) - b Yr");
    }
    for run in ["run_a", "run_b", "run_c", "run_d", "run_e", "notes_ku09_m09", "notes_ku09_m10", "notes_ku09_m11", "notes_ku10_60mph", "notes_ku11_60mph"] {
        for st in ["state_nonlinear", "code.rhsNONLINEAR", "project"] {
            assert_eq!(row("lab4", st, run).verdict, Verdict::Agrees, "lab4 {st} {run}");
        }
    }
    assert_eq!(row("lab4", "state_linear", "run_a").verdict, Verdict::Agrees, "small amplitude: the linear model within its amplitude-scaled tolerance");
    let e = row("lab4", "state_linear", "run_e");
    assert_eq!((e.verdict, e.component.as_deref()), (Verdict::Disagrees, Some("r'")), "run_e grows out of the linear model's range");
    let l5 = e.l5.unwrap();
    assert!(l5.pass && l5.hand_max_re.unwrap() > 0.0 && l5.engine_matched_max_re.unwrap() > 0.0, "1.15 Ucrit is unstable on both sides: {l5:?}");
    let sw = summary.sweeps.iter().find(|s| s.name == "critical_speed_notes_gui_linear").unwrap();
    assert!(sw.pass && sw.thresholds.len() == 2, "{sw:?}");
    for t in &sw.thresholds {
        assert!((t.value - 13.457).abs() < 1e-3 && t.matches_printed == Some(true), "the printed 13.46 mph: {t:?}");
    }

}
