//! Every registered system, wired in from the registry: its files load, its layout is sound,
//! and the full ladder yields a verdict for every stage and run.

use std::collections::BTreeSet;
use xval::data::config::SystemConfig;
use xval::data::results::{Level, Verdict};
use xval::{Sources, StageKind};

fn sources() -> Sources {
    Sources { mjcf_dir: xval_systems::mjcf_dir(), data_dir: xval_systems::data_dir() }
}

#[test]
fn every_system_has_a_sound_layout_and_loadable_files() {
    let src = sources();
    for s in xval_systems::all() {
        xval::model::system::check_layout(s).unwrap();
        let cfg = SystemConfig::load(&src.toml(s.id())).unwrap();
        let model = mujoco::Model::from_xml_file(src.mjcf(s.id())).unwrap();
        xval::EngineMap::new(s.layout(), &model).unwrap_or_else(|e| panic!("{}: {e}", s.id()));
        assert_eq!(model.integrator(), mujoco::Integrator::RK4, "{}: validation models use RK4", s.id());
        assert!(model.energy_enabled(), "{}: energy flag", s.id());
        for (set, table) in &cfg.params {
            s.bind(set, table).unwrap_or_else(|e| panic!("{}: {e}", s.id()));
        }
        // Each declared positive parameter is a parameter of the data file, and the common check
        // refuses it at zero (a name that matched no parameter would check nothing).
        let (set, table) = cfg.params.iter().next().unwrap();
        for name in s.positive() {
            assert!(table.contains_key(*name), "{}: POSITIVE names `{name}`, not a parameter of set `{set}`", s.id());
            let zero = xval::data::config::override_params(table, [(*name, 0.0)]).unwrap();
            let e = s.bind(set, &zero).err().unwrap_or_else(|| panic!("{}: {name} = 0 accepted", s.id()));
            assert!(e.contains(&format!("{name} must be positive")), "{}: {e}", s.id());
        }
        let names: Vec<&str> = s.stage_names().into_iter().chain(s.quantity_names()).collect();
        let unique: BTreeSet<_> = names.iter().collect();
        assert_eq!(unique.len(), names.len(), "{}: stage names must be unique", s.id());
    }
}

/// The full ladder on every system (this is `validate all` without the CLI).
#[test]
fn every_stage_and_run_gets_a_verdict_and_project_stages_agree() {
    let src = sources();
    let systems = xval_systems::all();
    let summary = xval::validate(&systems, &src, &Default::default(), &|_, _| {});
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
                    assert!(
                        r.level.is_some() && r.component.is_some(),
                        "{} {stage} {run}: a disagreement names level and component",
                        s.id()
                    );
                }
                // The project's own derivation must hold: agree, or approximate where it keeps a
                // declared approximation of the notes (7.2e's linearisation, with k derived anew).
                if r.kind == StageKind::Project {
                    let want = if r.amplitude.is_some() { Verdict::Approximates } else { Verdict::Agrees };
                    assert_eq!(r.verdict, want, "{} {stage} {run}: the project's own derivation must hold: {:?}", s.id(), r.reason);
                }
            }
        }
        // Quantity stages: one row per run in which the data file makes a comparison, judged at
        // level Q; the project's own quantities agree.
        for stage in s.quantity_names() {
            let rows: Vec<_> = summary.results.iter().filter(|r| r.system == s.id() && r.stage == stage).collect();
            assert!(!rows.is_empty(), "{} {stage}: no run compares it", s.id());
            for r in rows {
                let q = r.quantity.as_ref().unwrap_or_else(|| panic!("{} {stage} {}: no quantity result", s.id(), r.run));
                assert!(q.points > 0 && !q.comparisons.is_empty());
                if r.verdict == Verdict::Disagrees {
                    assert_eq!(r.level, Some(xval::Level::Q), "{} {stage} {}", s.id(), r.run);
                    assert!(r.component.is_some());
                }
                if r.kind == StageKind::Project {
                    assert_eq!(
                        r.verdict,
                        Verdict::Agrees,
                        "{} {stage} {}: the project's own quantity must agree: {:?}",
                        s.id(),
                        r.run,
                        r.reason
                    );
                }
            }
        }
        let chain = summary.systems.iter().find(|c| c.system == s.id()).unwrap();
        let names: Vec<&str> = s.stage_names().into_iter().chain(s.quantity_names()).collect();
        assert_eq!(chain.chain.iter().map(|c| c.stage.as_str()).collect::<Vec<_>>(), names);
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
    // fin_p4: (a), (b), (d), (e) hold as printed; (c) from its second form on counts 1/2 M L^2 w0^2
    // twice; (f) gives twice d/dt H0; (e), (f) are compared in the steady runs only.
    for st in ["inertia.cg", "inertia.0", "kinematics.ratio", "energy.2494", "angular_momentum.2631", "angular_momentum.2809"] {
        for run in ["run_a", "run_b", "run_c"] {
            assert_eq!(row("fin_p4", st, run).verdict, Verdict::Agrees, "fin_p4 {st} {run}");
        }
    }
    let t = row("fin_p4", "energy.2605", "run_c");
    assert_eq!((t.verdict, t.component.as_deref()), (Verdict::Disagrees, Some("mj_energy.T")), "30 L^2 for 18 L^2");
    assert_eq!(row("fin_p4", "rate_of_change.3056", "run_b").verdict, Verdict::Agrees);
    let f = row("fin_p4", "torque.transport.3308", "run_b");
    assert_eq!((f.verdict, f.level), (Verdict::Disagrees, Some(xval::Level::Q)), "M R L w0^2 is twice the rate");
    assert!(
        !summary.results.iter().any(|r| r.system.starts_with("fin_p4") && r.stage.starts_with("torque") && r.run == "run_c"),
        "(f) only in the steady runs"
    );
    let p4 = row("fin_p4", "project", "run_c").l2.unwrap().violation.unwrap();
    assert!(p4.pass && p4.max_abs > 0.0, "the rolling equality's violation is measured: {p4:?}");
    // lab2: every printed F = ma stage agrees; the P-controlled n = 0.99 run leaves the disk, located on both
    // sides (the event time is its own compared signal), and the printed results sit beside the suite's.
    for st in ["coupled", "coupled.substituted", "explicit", "explicit.decoupled", "state.original", "state", "project"] {
        for run in ["free_spin", "torque_sine", "stiff_sine", "pc_n050", "pc_n099"] {
            assert_eq!(row("lab2", st, run).verdict, Verdict::Agrees, "lab2 {st} {run}");
        }
    }
    let ev = row("lab2", "state", "pc_n099").l2.unwrap().event.expect("pc_n099 ends at the edge event");
    assert!(ev.pass && ev.difference.unwrap() < 1e-9, "hand and engine locate the edge alike: {ev:?}");
    assert!((ev.reference.unwrap() - ev.engine.unwrap()).abs() < 1e-6, "and the reference agrees: {ev:?}");
    assert!(row("lab2", "state", "pc_n095").l2.unwrap().event.is_none(), "n = 0.95 stays on the disk");
    let refs: Vec<_> = summary.printed.iter().filter(|r| r.system.starts_with("lab2")).collect();
    assert_eq!(refs.len(), 15, "six printed frequencies (two estimators), the edge row and two qualitative rows");
    let fell = refs.iter().find(|r| r.run == "pc_n099").unwrap();
    assert_eq!(fell.status, xval::data::results::Status::Reproduced);
    let f: Vec<f64> = refs.iter().filter(|r| r.quantity.contains("zero crossings")).map(|r| r.suite.unwrap()).collect();
    assert!(f.windows(2).all(|w| w[1] < w[0]), "the frequency falls as w_des grows (10433-10437): {f:?}");
    // lab3: eq. (7) prints the spring factor as sqrt(..) - R sin th + x; the energies, eq. (4)/(8) and the listing agree.
    for run in ["A_soft_spinup", "B_stiff_spinup", "C_coast"] {
        for st in ["explicit", "state.original", "state"] {
            let r = row("lab3", st, run);
            assert_eq!(
                (r.verdict, r.level, r.component.as_deref()),
                (Verdict::Disagrees, Some(xval::Level::L1), Some("th''")),
                "lab3 {st} {run}"
            );
        }
        for st in ["energy", "coupled", "code", "project"] {
            assert_eq!(row("lab3", st, run).verdict, Verdict::Agrees, "lab3 {st} {run}");
        }
    }
    // lab3's model ladder (EPS and the connect's tc divided by `refine`, h = tc/2): the stages that
    // agree converge to the notes' rigid massless linkage, eq. (7) as printed plateaus.
    for (run, lo, hi) in [("A_soft_spinup", 1.0, 1.3), ("B_stiff_spinup", 1.0, 1.5), ("B_stiff", 2.0, 3.2), ("C_coast", 0.9, 1.1)] {
        for st in ["energy", "coupled", "code", "project"] {
            let p = row("lab3", st, run).penalty.unwrap_or_else(|| panic!("lab3 {st} {run}: a model ladder"));
            let o = p.order.unwrap();
            assert!(p.pass && o > lo && o < hi, "lab3 {st} {run}: model-ladder order {o} (measured 1.12, 1.18, 2.64, 0.93): {p:?}");
        }
        let r = row("lab3", "project", run);
        let v = r.l2.unwrap().violation.unwrap();
        assert!(v.pass, "lab3 {run}: the linkage error within the soft connect's derived bound: {v:?}");
    }
    // The peak-force and peak-acceleration claims carry the hand side's value (each stage's L2 monitor range).
    for q in ["largest force on the piston", "acceleration of almost 1000g"] {
        let r = summary.printed.iter().find(|r| r.system.starts_with("lab3") && r.quantity.contains(q)).unwrap();
        let hand =
            r.hand.iter().find(|h| h.stage == "project").and_then(|h| h.value).unwrap_or_else(|| panic!("{q}: no hand value: {r:?}"));
        let suite = r.suite.unwrap();
        assert!((hand / suite - 1.0).abs() < 0.01, "{q}: hand {hand}, engine {suite} (the connect's 1e-2 model difference)");
    }
    let p = row("lab3", "explicit", "B_stiff").penalty.unwrap();
    assert!(!p.pass && p.order.unwrap().abs() < 0.1, "eq. (7) is not the limit of the engine model: {p:?}");
    let ev = row("lab3", "code", "A_soft_spinup").l2.unwrap().event.expect("the spin-up ends at 5000 rpm");
    assert!(ev.pass, "{ev:?}");
    // The full runs switch the torque off at 5000 rpm and coast to 1 s on both sides.
    for run in ["A_soft", "B_stiff"] {
        let r = row("lab3", "project", run);
        assert_eq!(r.verdict, Verdict::Agrees, "lab3 project {run}: {:?}", r.reason);
        let l2 = r.l2.unwrap();
        let ev = l2.event.expect("the cut-off is a located switch");
        assert!(ev.pass && l2.hand_stop.is_none() && l2.engine_stop.is_none(), "{run}: {ev:?}");
        assert!((ev.reference.unwrap() - ev.hand.unwrap()).abs() < 1e-6, "{run}: the reference switches at the same time: {ev:?}");
    }
    let l3 = row("lab1", "explicit", "run_b").l3.unwrap();
    assert!(l3.order.unwrap() > 3.5, "the engine converges to eq. (1)-(2) at RK4's order: {l3:?}");
    let l3 = row("lab1", "state.matrix", "run_b").l3.unwrap();
    assert!(l3.order.unwrap().abs() < 0.5, "and plateaus against eq. (3): {l3:?}");
    // 7.2 e: the printed k = (I1 - I3)(I2 - I2)/(I2 I3) Omega^2 is identically 0.
    for run in ["run_a", "run_b", "run_c"] {
        let e = row("text_p7", "explicit", run);
        assert_eq!((e.verdict, e.level), (Verdict::Disagrees, Some(Level::L1)), "{run}: (3), (4) with the printed k = 0");
        let c = row("text_p7", "closed_form", run);
        assert_eq!((c.verdict, c.level), (Verdict::Disagrees, Some(Level::L1)), "{run}: D = .../(I3 sqrt(0))");
        assert!(
            c.reason.as_ref().map(xval::report::text::reason).unwrap_or_default().contains("non-finite value of r"),
            "{run}: {:?}",
            c.reason
        );
        // Linearised in the impulse (p held at Omega), and sound: their error shrinks as
        // (q0/Omega)^2, order 2 in the amplitude.
        for st in ["coupled", "project.explicit", "project.closed_form"] {
            let r = row("text_p7", st, run);
            assert_eq!(r.verdict, Verdict::Approximates, "{st} {run}: {:?}", r.reason);
            let order = r.amplitude.as_ref().unwrap().l2_order.unwrap();
            assert!((order - 2.0).abs() < 0.1, "{st} {run}: L2 order {order}");
        }
    }
    let l4 = row("text_p7", "coupled", "run_a").l4.unwrap();
    let h = l4.invariants.iter().find(|i| i.name == "H_world").unwrap();
    assert!(h.pass && h.engine_rel > 0.0 && h.hand_rel.is_none(), "the engine's world-frame angular momentum is measured: {h:?}");
    let c = l4.invariants.iter().find(|i| i.name == "2I1T-|H|^2").unwrap();
    assert!(c.pass && c.hand_rel.is_some(), "2 I1 T - |H|^2 on the hand trajectory: {c:?}");
    let e = row("text_p7", "explicit", "run_a").l4.unwrap();
    assert!(!e.invariants.iter().find(|i| i.name == "2I1T-|H|^2").unwrap().pass, "k = 0 lets r grow: {e:?}");
    // fin_p3: every printed form holds; the penalty distance falls at order 1 in 1/c; the engine's
    // slow eigenvalue and r(t)'s growth rate have the printed s's sign in both directions.
    for run in ["run_a", "run_b", "run_c"] {
        let r = row("fin_p3", "eom.5", run);
        assert_eq!(r.verdict, Verdict::Agrees, "{run}: {:?}", r.reason);
        let p = r.penalty.unwrap().order.unwrap();
        assert!((p - 1.0).abs() < 0.1, "{run}: penalty order {p}");
        let l5 = r.l5.unwrap();
        let g = l5.growth.unwrap();
        assert_eq!(g.engine_rate.signum(), if run == "run_c" { -1.0 } else { 1.0 }, "{run}: {g:?}");
        assert!(l5.sign_agrees);
        // The printed s is a printed result of its own, against the engine's slow eigenvalue.
        let s = summary.printed.iter().find(|p| p.system.starts_with("fin_p3") && p.run == run && p.quantity == "eigenvalue s").unwrap();
        assert_eq!(s.status, xval::data::results::Status::Reproduced, "{run}: {s:?}");
    }
    // lab4_half_car: the printed moment equation without the lever arm a (12745, 12759-12765).
    for st in ["coupled", "explicit"] {
        let r = row("lab4", st, "run_a");
        assert_eq!(
            (r.verdict, r.level, r.component.as_deref()),
            (Verdict::Disagrees, Some(xval::Level::L1), Some("r'")),
            "{st}: Iz r' = Yf cos(delta) - b Yr"
        );
    }
    for run in [
        "run_a",
        "run_b",
        "run_c",
        "run_d",
        "run_e",
        "notes_ku09_m09",
        "notes_ku09_m10",
        "notes_ku09_m11",
        "notes_ku10_60mph",
        "notes_ku11_60mph",
    ] {
        for st in ["state_nonlinear", "code.rhsNONLINEAR", "project"] {
            assert_eq!(row("lab4", st, run).verdict, Verdict::Agrees, "lab4 {st} {run}");
        }
    }
    // The linear stages are declared approximations: on the stable runs (and notes_ku09_m11, whose
    // growth is slow) their error shrinks at order 2 in the amplitude (the car is odd about
    // straight running).
    for run in
        ["run_a", "run_b", "run_c", "run_d", "notes_ku09_m09", "notes_ku09_m10", "notes_ku09_m11", "notes_ku10_60mph", "notes_ku11_60mph"]
    {
        for st in ["state_linear", "code.rhsLINEAR"] {
            let r = row("lab4", st, run);
            assert_eq!(r.verdict, Verdict::Approximates, "lab4 {st} {run}: {:?}", r.reason);
            let a = r.amplitude.unwrap();
            assert!((a.l1_order.unwrap() - 2.0).abs() < 0.1, "lab4 {st} {run}: {}", xval::report::text::reason(&a.note));
        }
    }
    // run_e's L1 box is a spinning car's (th over 52 rad, |r| up to 33 rad/s): at eps 1..1/8 the
    // box still spans turns, and L1's local slopes fall and rise (1.30 0.98 0.60 0.83) while L2,
    // on the run's first quarter (th < 0.5 rad), shows 2.00 on every rung. The ladder climbs on
    // (th within 0.8 rad at 1/64) until L1's slopes rise toward 2 as well: the linear stages
    // approximate, and the former `disagrees` was a ladder stopped outside its asymptotic range.
    let e = row("lab4", "state_linear", "run_e");
    assert_eq!(e.verdict, Verdict::Approximates, "{:?}", e.reason);
    let a = e.amplitude.as_ref().unwrap();
    assert!(a.rungs.len() > 4 && a.l2_order.is_some_and(|o| (o - 2.0).abs() < 0.05), "{}", xval::report::text::reason(&a.note));
    let l5 = e.l5.unwrap();
    assert!(
        l5.pass && l5.hand_max_re.unwrap() > 0.0 && l5.engine_matched_max_re.unwrap() > 0.0,
        "1.15 Ucrit is unstable on both sides: {l5:?}"
    );
    let row5 =
        |sys: &str, st: &str, run: &str| summary.results.iter().find(|r| r.system == sys && r.stage == st && r.run == run).unwrap().clone();
    // lab5_trailer (slip): every printed stage is a declared approximation (the small-angle
    // assumptions 14970-14978) and approximates at order 2 (the trailer is odd about straight
    // towing), the small-th set (15117-15135) included, except the code's process on the handout
    // set (b = 1./(1 + abRatio), 15440: another trailer, order about 0). On the no-slip side the
    // printed 15248 (- b k delta_s) does not shrink either. run_b (th0 = 0.15 rad) is the large
    // amplitude: the slip stages reach their order by eps = 1/8, the no-slip ones only below it
    // (L1's slopes 0.74 1.43 1.87 still rising at 1/8; within the exact tolerance at 1/16).
    let gain_runs = [
        "code_g080",
        "code_g090",
        "code_g100",
        "code_g110",
        "code_g120",
        "code_g130",
        "handout_g080",
        "handout_g090",
        "handout_g100",
        "handout_g110",
        "handout_g120",
        "handout_g130",
    ];
    let approximates = |r: &xval::data::results::ResultRow, what: &str| {
        assert_eq!(r.verdict, Verdict::Approximates, "{what}: {:?}", r.reason);
        let a = r.amplitude.as_ref().unwrap();
        assert!(
            a.l1_order.is_none_or(|o| (o - 2.0).abs() < 0.5) && a.l2_order.is_none_or(|o| (o - 2.0).abs() < 0.5),
            "{what}: {}",
            xval::report::text::reason(&a.note)
        );
    };
    let stays_wrong = |r: &xval::data::results::ResultRow, what: &str| {
        assert_eq!((r.verdict, r.level, r.component.as_deref()), (Verdict::Disagrees, Some(Level::L1), Some("r'")), "{what}");
        let o = r.amplitude.as_ref().unwrap().l1_order.unwrap();
        assert!(o.abs() < 0.3, "{what}: a wrong term gives order about 0, got {o}");
    };
    for run in gain_runs.iter().chain(&["run_a"]) {
        for st in ["coupled", "coupled.small_th", "coupled.products_dropped", "state_slip"] {
            approximates(&row5("lab5_trailer", st, run), &format!("lab5 {st} {run}"));
        }
        let c = row5("lab5_trailer", "code.process", run);
        if run.starts_with("code") {
            approximates(&c, &format!("lab5 code.process {run}"));
        } else {
            stays_wrong(&c, &format!("lab5 code.process {run}: process's b"));
        }
        stays_wrong(&row5("lab5_trailer_noslip", "coupled.15248", run), &format!("{run}: 15248's - b k delta_s"));
        for st in ["coupled.15228", "coupled.15257", "state_noslip"] {
            approximates(&row5("lab5_trailer_noslip", st, run), &format!("lab5 noslip {st} {run}"));
        }
        let p = row5("lab5_trailer_noslip", "project", run).penalty.unwrap().order.unwrap();
        assert!((p - 1.0).abs() < 0.1, "{run}: the penalty distance to the constrained model falls at order 1 in 1/N: {p}");
    }
    for st in ["coupled", "state_slip", "code.process"] {
        approximates(&row5("lab5_trailer", st, "run_b"), &format!("run_b {st}"));
    }
    for st in ["coupled.15228", "coupled.15257", "state_noslip"] {
        let r = row5("lab5_trailer_noslip", st, "run_b");
        approximates(&r, &format!("noslip {st} run_b"));
        assert!(r.amplitude.as_ref().unwrap().rungs.len() > 4, "noslip {st} run_b: the ladder went past 1/8");
    }
    stays_wrong(&row5("lab5_trailer_noslip", "coupled.15248", "run_b"), "run_b: 15248's - b k delta_s");
    assert_eq!(row5("lab5_trailer", "project", "run_b").verdict, Verdict::Agrees);
    for (run, unstable) in [("handout_g090", false), ("handout_g110", true), ("code_g130", true)] {
        let l5 = row5("lab5_trailer", "state_slip", run).l5.unwrap();
        assert!(l5.pass && l5.matches.len() == 4, "{run}: {l5:?}");
        assert_eq!(l5.engine_matched_max_re.unwrap() > 0.0, unstable, "{run}: {l5:?}");
        let l5 = row5("lab5_trailer_noslip", "state_noslip", run).l5.unwrap();
        assert!(
            l5.pass && l5.matches.len() == 3 && l5.engine.eigenvalues.len() == 4,
            "{run}: the penalty's fast mode is left unmatched: {l5:?}"
        );
    }
    let sweep = |n: &str| summary.sweeps.iter().find(|s| s.name == n).unwrap_or_else(|| panic!("sweep {n}"));
    let t: Vec<f64> = sweep("gain_handout_slip").thresholds.iter().filter(|t| t.side == "engine").map(|t| t.value).collect();
    assert!(
        t.len() == 2 && (t[0] - 1.0).abs() < 1e-5 && (t[1] - 1.5243).abs() < 1e-3,
        "slip, handout: unstable only for 1 < Ig/mab < 1.52: {t:?}"
    );
    for n in ["gain_code_slip", "gain_handout_noslip", "gain_code_noslip"] {
        let s = sweep(n);
        assert!(s.pass && s.thresholds.len() == 2, "{n}: {s:?}");
        assert!(s.thresholds.iter().all(|t| (t.value - 1.0).abs() < 1e-5), "{n}: Ig = m a b on both sides: {s:?}");
    }
    let w = sweep("gain_handout_noslip_15248");
    assert!(
        !w.pass && w.points.iter().all(|p| p.hand_unstable) && w.thresholds.iter().all(|t| t.side == "engine"),
        "15248 is unstable at every gain: {w:?}"
    );
    // index.html carries the printed results and the sweeps beside the suite's values.
    let page = xval::report::html::index_html(&summary);
    let from = page.find("<h2 id=\"printed\">").expect("a printed-results section");
    let printed = &page[from..from + page[from..].find("<p><a href=\"#top\">back to top</a>").unwrap()];
    assert!(
        printed.contains("mass fell off the edge") && printed.contains("critical_speed_notes_gui_linear"),
        "printed results and sweeps in index.html"
    );
    assert_eq!(printed.matches("<tr>").count(), 2 + summary.printed.len() + summary.sweeps.len(), "one row per printed result and sweep");
    // Each printed result carries the hand side's value too (lab3's cut-off time: the project stage's located event).
    assert!(printed.contains("hand (stages)") && printed.contains("project: 0.1"), "hand values beside the suite's in index.html");
    let sw = summary.sweeps.iter().find(|s| s.name == "critical_speed_notes_gui_linear").unwrap();
    assert!(sw.pass && sw.thresholds.len() == 2, "{sw:?}");
    for t in &sw.thresholds {
        assert!((t.value - 13.457).abs() < 1e-3 && t.matches_printed == Some(true), "the printed 13.46 mph: {t:?}");
    }
}
