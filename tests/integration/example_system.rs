//! The teaching example (`example_pendulum`, CONTRIBUTING.md) through the full ladder: the
//! stages that hold agree on every run, the planted sign error is caught at L1 in `th''`, and
//! the stage chain names it as the first departing stage.

use xval::{Level, Sources, Summary, Verdict};

fn validate_examples() -> Summary {
    let src = Sources { mjcf_dir: xval_systems::mjcf_dir(), data_dir: xval_systems::data_dir() };
    let systems = xval_systems::examples();
    for s in &systems {
        xval::model::system::check_layout(*s).unwrap();
    }
    xval::validate(&systems, &src, &Default::default(), &|_, _| {})
}

#[test]
fn the_example_pendulum_is_validated_and_its_planted_error_is_found() {
    let summary = validate_examples();
    assert!(summary.errors.is_empty(), "input errors: {:?}", summary.errors);
    let id = "example_pendulum";
    let runs = ["large_swing", "small_swing"];
    let rows = |stage: &str| -> Vec<_> { summary.results.iter().filter(|r| r.system == id && r.stage == stage).collect() };
    for stage in ["printed.explicit", "planted.sign_error", "project.energy"] {
        let mut got: Vec<&str> = rows(stage).iter().map(|r| r.run.as_str()).collect();
        got.sort();
        assert_eq!(got, runs, "{stage}: one result per run");
    }

    for stage in ["printed.explicit", "project.energy"] {
        for r in rows(stage) {
            assert_eq!(r.verdict, Verdict::Agrees, "{stage} {}: {:?}", r.run, r.reason);
            // Agreement that is RK4's own: the engine converges to the stage at RK4's order
            // (measured 3.99 on the small swing, 4.39 on the large), never a plateau.
            let l3 = r.l3.as_ref().unwrap();
            let order = l3.order.unwrap_or_else(|| panic!("{stage} {}: no order fitted: {l3:?}", r.run));
            assert!((3.5..5.0).contains(&order), "{stage} {}: fitted order {order}", r.run);
            assert!(r.l4.as_ref().is_some_and(|l4| l4.pass), "{stage} {}: energy conserved on the hand trajectory", r.run);
        }
    }
    // The energy stage's T and V are also compared with MuJoCo's own energies at L1.
    for r in rows("project.energy") {
        let l1 = r.l1.as_ref().unwrap();
        for c in ["T", "V"] {
            assert!(l1.components.iter().any(|x| x.component == c && x.pass), "{}: {c} compared and within tolerance", r.run);
        }
    }

    for r in rows("planted.sign_error") {
        assert_eq!(
            (r.verdict, r.level, r.component.as_deref()),
            (Verdict::Disagrees, Some(Level::L1), Some("th''")),
            "{}: the planted sign error is caught in th'': {:?}",
            r.run,
            r.reason
        );
        // Not a near miss: the residual is of the size of th'' itself (2 (g/L) sin th against (g/L) sin th).
        let c = r.l1.as_ref().unwrap().components.iter().find(|c| c.component == "th''").unwrap();
        assert!(c.max_rel > 1.0, "{}: {c:?}", r.run);
    }

    // The chain is in derivation order and the first stage agrees, so the first departing stage
    // is the planted one, not merely the first in the list.
    let sys = summary.systems.iter().find(|s| s.system == id).unwrap();
    let chain: Vec<(&str, Verdict)> = sys.chain.iter().map(|c| (c.stage.as_str(), c.verdict)).collect();
    assert_eq!(
        chain,
        [
            ("printed.explicit", Verdict::Agrees),
            ("planted.sign_error", Verdict::Disagrees),
            ("printed.small_angle", Verdict::Approximates),
            ("planted.small_angle_coefficient", Verdict::Disagrees),
            ("project.energy", Verdict::Agrees)
        ]
    );
    let first = sys.first_departing.as_ref().expect("a departing stage");
    assert_eq!((first.stage.as_str(), first.level, first.component.as_deref()), ("planted.sign_error", Some(Level::L1), Some("th''")));
}

/// The amplitude ladder on a system whose exact model (th'' = -(g/L) sin th) and small-angle
/// form (th'' = -(g/L) th) are known in closed form: the relative error of sin th ~ th is
/// th^2/6 + ..., so the fitted order is 2, and a coefficient 5 % off leaves an error that does
/// not shrink (order about 0).
#[test]
fn the_amplitude_ladder_tells_a_small_angle_form_from_a_wrong_coefficient() {
    let summary = validate_examples();
    let row = |stage: &str, run: &str| {
        summary.results.iter().find(|r| r.system == "example_pendulum" && r.stage == stage && r.run == run).unwrap()
    };
    let sound = row("printed.small_angle", "small_swing");
    assert_eq!(sound.verdict, Verdict::Approximates, "{:?}", sound.reason);
    let a = sound.amplitude.as_ref().unwrap();
    for (what, order) in [("L1", a.l1_order), ("L2", a.l2_order)] {
        let order = order.unwrap_or_else(|| panic!("{what}: no order fitted: {a:?}"));
        assert!(
            (order - 2.0).abs() < a.margin,
            "{what}: fitted order {order} against the predicted 2: {}",
            xval::report::text::reason(&a.note)
        );
    }
    // The error at the run's amplitude (th up to 0.12 rad) is about th^2/6 of th'' (L1, at the
    // box's corner 0.13 rad: 2.8e-3), and the amplitude is reported beside it.
    let at = &a.rungs[0];
    assert!((1e-3..5e-3).contains(&at.l1_rel), "{at:?}");
    assert!(a.amplitude.iter().any(|(n, v, u)| n == "th" && (v - 0.12).abs() < 1e-3 && u == "rad"), "{:?}", a.amplitude);
    // Never `agrees`: a declared approximation is judged by its ladder, on every run.
    for run in ["small_swing", "large_swing"] {
        for stage in ["printed.small_angle", "planted.small_angle_coefficient"] {
            assert_ne!(row(stage, run).verdict, Verdict::Agrees, "{stage} {run}");
        }
    }
    // On the swing of 1.9 rad (box +-3.1 rad) the small-angle form is still sound, its error
    // shrinking at order 2 toward an eighth of the box, but at the run's own amplitude it is off
    // by more than the deviation itself: the accuracy beside the verdict says where it stops being
    // good.
    let large = row("printed.small_angle", "large_swing");
    assert_eq!(large.verdict, Verdict::Approximates, "{:?}", large.reason);
    assert!(large.amplitude.as_ref().unwrap().rungs[0].l2_rel > 0.5, "{:?}", large.amplitude);
    for run in ["small_swing", "large_swing"] {
        assert_eq!(row("planted.small_angle_coefficient", run).verdict, Verdict::Disagrees, "{run}");
    }

    let wrong = row("planted.small_angle_coefficient", "small_swing");
    assert_eq!(wrong.verdict, Verdict::Disagrees, "{:?}", wrong.reason);
    let a = wrong.amplitude.as_ref().unwrap();
    assert!(!a.pass && a.l1_order.is_some_and(|o| o.abs() < 0.2), "order about 0: {}", xval::report::text::reason(&a.note));
    // Still 5 % at an eighth of the amplitude.
    assert!((0.04..0.06).contains(&a.rungs[3].l1_rel), "{:?}", a.rungs[3]);
}

/// The examples are not course systems: they stay out of `all()`, so `validate all`'s reports
/// and the committed baseline do not change.
#[test]
fn examples_are_kept_out_of_the_course_systems() {
    let course: Vec<&str> = xval_systems::all().iter().map(|s| s.id()).collect();
    for e in xval_systems::examples() {
        assert!(!course.contains(&e.id()), "{} is listed in all()", e.id());
    }
}

/// CONTRIBUTING.md's sample output is what the binary prints for the teaching example now (the
/// run's seconds aside): the block between its `sample-output` markers.
#[test]
fn contributing_shows_the_examples_real_output() {
    let d = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_validate"))
        .args(["example_pendulum", "--out", "reports", "--jobs", "1"])
        .current_dir(d.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The seconds on the count line are a measurement: shown as they were when the block was made.
    let seconds = |t: &str| -> String {
        t.lines()
            .map(|l| match l.rfind("; ").filter(|_| l.ends_with(" s") && l.contains("input errors")) {
                Some(k) => format!("{}; N.N s", &l[..k]),
                None => l.trim_end().to_string(),
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    let printed = seconds(&String::from_utf8(o.stdout).unwrap());
    let doc = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("CONTRIBUTING.md")).unwrap();
    let (a, b) = (doc.find("<!-- sample-output:begin -->").unwrap(), doc.find("<!-- sample-output:end -->").unwrap());
    let block = &doc[a..b];
    let inner = block.split("```text\n").nth(1).and_then(|t| t.split("\n```").next()).unwrap_or_default();
    assert_eq!(seconds(inner), printed, "CONTRIBUTING.md's sample output is stale; the binary prints:\n{printed}");
}

/// The ladder rule (xval::checks::ladder) on the large swing, whose asymptotic range starts
/// below the first rungs: sin th ~ th is off by more than the deviation at the run's amplitude
/// (2.08 rad), and its relative error has local slopes far from 2 at the top rungs (L1 falls
/// toward 2 from above, L2 climbs toward it from below). The ladder must add rungs past 1/8
/// until the slopes settle, and judge the order there; the planted 5 % coefficient must still
/// disagree, with an order about 0, on the same rungs.
#[test]
fn the_amplitude_ladder_climbs_to_its_asymptotic_range_before_judging() {
    let summary = validate_examples();
    let row = |stage: &str| {
        summary.results.iter().find(|r| r.system == "example_pendulum" && r.stage == stage && r.run == "large_swing").unwrap()
    };
    let sound = row("printed.small_angle");
    let a = sound.amplitude.as_ref().unwrap();
    let words = xval::report::text::reason(&a.note);
    assert_eq!(sound.verdict, Verdict::Approximates, "{words}");
    assert!(a.rungs.len() > 4, "the ladder went past eps = 1/8: {words}");
    // On the first four rungs alone the slopes had not settled.
    let first: Vec<xval::checks::ladder::Point> =
        a.rungs[..4].iter().map(|r| xval::checks::ladder::Point { x: r.eps, err: r.l1_rel, within: r.l1_within }).collect();
    assert_ne!(xval::checks::ladder::shape(&first), xval::checks::ladder::Shape::Settled, "{words}");
    for (what, order) in [("L1", a.l1_order), ("L2", a.l2_order)] {
        assert!(order.is_some_and(|o| (o - 2.0).abs() < 0.1), "{what}: {words}");
    }

    let wrong = row("planted.small_angle_coefficient");
    let a = wrong.amplitude.as_ref().unwrap();
    let words = xval::report::text::reason(&a.note);
    assert_eq!(wrong.verdict, Verdict::Disagrees, "{words}");
    assert!(a.l1_order.is_some_and(|o| o.abs() < 0.2) && a.l2_order.is_some_and(|o| o.abs() < 0.2), "order about 0: {words}");
}
