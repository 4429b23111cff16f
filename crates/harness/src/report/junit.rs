//! `junit.xml`: one test case per (system, stage, run), one per printed result, and one per
//! input error (of a system, or of the command line, such as an unknown id).

use crate::data::results::{ResultRow, Status, Summary, Verdict};
use crate::report::render::{Options, Renderer, Sink};
use crate::report::text::{accuracy, anchor, plain, reason as reason_text, sentence, system_page};

pub struct Junit;

impl Renderer for Junit {
    fn files(&self, _: &Summary, _: &Options) -> Vec<String> {
        vec!["junit.xml".into()]
    }
    fn render(&self, s: &Summary, _: &Options, sink: &Sink) -> std::io::Result<()> {
        sink("junit.xml", to_junit(s).as_bytes())
    }
}

/// When the trajectories first part: the earliest first exceedance among the L2 signals.
fn parts_at(r: &ResultRow) -> Option<(f64, String)> {
    let l2 = r.l2.as_ref()?;
    l2.components.iter().filter_map(|c| c.first_exceedance.map(|t| (t, c.component.clone()))).min_by(|a, b| a.0.total_cmp(&b.0))
}

/// A failure's body: the reason, when the trajectories part, and the link to its section.
fn body(r: &ResultRow) -> String {
    let mut b = String::new();
    if let Some(reason) = &r.reason {
        b.push_str(&format!("reason: {}\n", plain(&reason_text(reason))));
    }
    if let Some(a) = &r.amplitude {
        b.push_str(&format!("{}\n", plain(&format!("{}; {}", reason_text(&a.note), accuracy(a)))));
    }
    if let Some(a) = &r.attribution {
        b.push_str(&format!("along the derivation: {}\n", plain(&crate::report::text::attribution(a))));
    }
    if let Some(d) = &r.diagnosis {
        b.push_str(&format!("diagnosis: {}\n", plain(&sentence(d))));
    }
    match parts_at(r) {
        Some((t, c)) => b.push_str(&format!("the trajectories part at t = {t:.6} s ({c}, first L2 exceedance)\n")),
        None => b.push_str("the same-step trajectories stay within their tolerance (L2)\n"),
    }
    b.push_str(&format!("report: {}#{}\n", system_page(&r.system), anchor(&r.system, &r.stage, &r.run)));
    b
}

/// The level and component, once (`L1 th''`).
fn what(r: &ResultRow) -> String {
    match (r.level, &r.component) {
        (Some(l), Some(c)) => format!("{} {c}", l.name()),
        (Some(l), None) => l.name().to_string(),
        _ => r.verdict.word().to_string(),
    }
}

/// `junit.xml`: one test case per (system, stage, run) and per printed result, every case with
/// its `time`. Without a baseline a disagreement is a failure and a run that could not be
/// compared an error. Under `--baseline` the gate's meaning holds: a result the baseline
/// expects (a known disagreement too) passes, with the expected verdict as a property; a change
/// fails, with the before and after in its body.
pub fn to_junit(s: &Summary) -> String {
    use quick_junit::{NonSuccessKind, Property, Report, TestCase, TestCaseStatus, TestSuite};
    let gated = s.baseline.is_some();
    let mut report = Report::new("eme121-xval");
    for sys in &s.systems {
        let mut suite = TestSuite::new(sys.system.clone());
        for r in s.results.iter().filter(|r| r.system == sys.system) {
            let against = r.baseline.as_ref();
            let status = match (gated, against) {
                (true, Some(b)) if b.changes.is_empty() => TestCaseStatus::success(),
                (true, b) => {
                    let mut st = TestCaseStatus::non_success(NonSuccessKind::Failure);
                    st.set_message(format!("changed against the baseline: now {}", what(r)));
                    let before = b.and_then(|b| b.expected.clone()).unwrap_or_else(|| "not in the baseline".into());
                    let changes = b.map(|b| b.changes.join("\n")).unwrap_or_default();
                    st.set_description(format!("before: {before}\nafter: {}\n{changes}\n{}", what(r), body(r)));
                    st.set_type("changed");
                    st
                }
                (false, _) => match r.verdict {
                    Verdict::Agrees | Verdict::Approximates => TestCaseStatus::success(),
                    Verdict::Disagrees => {
                        let mut st = TestCaseStatus::non_success(NonSuccessKind::Failure);
                        let at = parts_at(r).map(|(t, _)| format!("; the trajectories part at t = {t:.4} s")).unwrap_or_default();
                        // The message carries the diagnosis too: a CI log shows what is wrong.
                        let diag = match (&r.attribution, &r.diagnosis) {
                            (Some(a), _) if a.kind == crate::data::results::AttributionKind::Carries => {
                                format!("; {}", plain(&crate::report::text::attribution(a)))
                            }
                            (_, Some(d)) => format!("; diagnosis: {}", plain(&sentence(d))),
                            _ => String::new(),
                        };
                        st.set_message(format!("{}{at}{diag}", what(r)));
                        st.set_description(body(r));
                        st.set_type(r.level.map(|l| format!("{l:?}")).unwrap_or_default());
                        st
                    }
                    // A ladder that did not reach its asymptotic range says nothing either way.
                    Verdict::Unresolved => {
                        let mut st = TestCaseStatus::skipped();
                        st.set_message(plain(&r.reason.as_ref().map(reason_text).unwrap_or_default()));
                        st
                    }
                    Verdict::NotComparable => {
                        let mut st = TestCaseStatus::non_success(NonSuccessKind::Error);
                        st.set_message(plain(&r.reason.as_ref().map(reason_text).unwrap_or_default()));
                        st.set_description(body(r));
                        st
                    }
                },
            };
            let mut case = TestCase::new(format!("{}/{}", r.stage, r.run), status);
            case.set_classname(r.system.clone());
            case.set_time(std::time::Duration::from_secs_f64(r.seconds.max(0.0)));
            if let Some(e) = against.and_then(|b| b.expected.as_ref()) {
                case.add_property(Property::new("expected_verdict", e.clone()));
            }
            case.add_property(Property::new("verdict", r.verdict.word()));
            if r.level.is_some() {
                case.add_property(Property::new("first_failing", what(r)));
            }
            if let Some(a) = &r.amplitude {
                case.add_property(Property::new("amplitude_ladder", plain(&format!("{}; {}", reason_text(&a.note), accuracy(a)))));
            }
            suite.add_test_case(case);
        }
        for p in s.printed.iter().filter(|p| p.system == sys.system) {
            let against = p.baseline.as_ref();
            let word = match p.status {
                Status::Reproduced => "reproduced",
                Status::NotReproduced => "not reproduced",
                Status::Measured => "measured",
            };
            let failed = match (gated, against) {
                (true, Some(b)) => !b.changes.is_empty(),
                (true, None) => true,
                (false, _) => p.status == Status::NotReproduced,
            };
            let status = if failed {
                let mut st = TestCaseStatus::non_success(NonSuccessKind::Failure);
                let changes = against.map(|b| b.changes.join("; ")).filter(|c| !c.is_empty());
                st.set_message(match changes {
                    Some(c) => format!("changed against the baseline: {c}"),
                    None => format!("the notes' printed result is {word}"),
                });
                st.set_description(format!(
                    "printed at seed lines {}; suite {}; relative difference {}\nreport: index.html#printed\n",
                    p.seed_lines,
                    p.suite.map(|v| format!("{v} {}", p.unit)).unwrap_or_else(|| "none".into()),
                    p.rel_diff.map(|d| format!("{:+.3e}", d)).unwrap_or_else(|| "-".into())
                ));
                st
            } else {
                TestCaseStatus::success()
            };
            let mut case = TestCase::new(format!("printed {} ({})", p.quantity, p.run), status);
            case.set_classname(format!("{}.printed", p.system));
            case.set_time(std::time::Duration::ZERO);
            if let Some(e) = against.and_then(|b| b.expected.as_ref()) {
                case.add_property(Property::new("expected_status", e.clone()));
            }
            suite.add_test_case(case);
        }
        for e in s.errors.iter().filter(|e| e.system == sys.system) {
            let mut st = TestCaseStatus::non_success(NonSuccessKind::Error);
            st.set_message(format!("{}: {}", e.file, e.message));
            let mut case = TestCase::new("input", st);
            case.set_classname(e.system.clone());
            case.set_time(std::time::Duration::ZERO);
            suite.add_test_case(case);
        }
        report.add_test_suite(suite);
    }
    // Errors of no validated system (an unknown id on the command line) are errors too: the
    // exit code is 2, and a CI page must show why.
    let others: Vec<_> = s.errors.iter().filter(|e| !s.systems.iter().any(|x| x.system == e.system)).collect();
    if !others.is_empty() {
        let mut suite = TestSuite::new("input");
        for e in others {
            let mut st = TestCaseStatus::non_success(NonSuccessKind::Error);
            st.set_message(format!("{}: {}", e.file, e.message));
            let mut case = TestCase::new(format!("input {}", e.system), st);
            case.set_classname("input".to_string());
            case.set_time(std::time::Duration::ZERO);
            suite.add_test_case(case);
        }
        report.add_test_suite(suite);
    }
    report.to_string().unwrap_or_default()
}
