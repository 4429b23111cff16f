//! `junit.xml`: one test case per (system, stage, run), and one per input error (of a system,
//! or of the command line, such as an unknown id).

use crate::data::results::{Summary, Verdict};
use crate::report::Renderer;

pub struct Junit;

impl Renderer for Junit {
    fn file(&self) -> &'static str {
        "junit.xml"
    }
    fn render(&self, s: &Summary) -> String {
        to_junit(s)
    }
}

/// `junit.xml`: one test case per (system, stage, run); a disagreement is a failure carrying its
/// level, component and figure, a run that could not be compared is an error.
pub fn to_junit(s: &Summary) -> String {
    use quick_junit::{NonSuccessKind, Report, TestCase, TestCaseStatus, TestSuite};
    let mut report = Report::new("eme121-xval");
    for sys in &s.systems {
        let mut suite = TestSuite::new(sys.system.clone());
        for r in s.results.iter().filter(|r| r.system == sys.system) {
            let status = match r.verdict {
                Verdict::Agrees => TestCaseStatus::success(),
                Verdict::Disagrees => {
                    let mut st = TestCaseStatus::non_success(NonSuccessKind::Failure);
                    st.set_message(format!(
                        "{} {}: {}",
                        r.level.map(|l| format!("{l:?}")).unwrap_or_default(),
                        r.component.clone().unwrap_or_default(),
                        r.reason.clone().unwrap_or_default()
                    ));
                    st.set_type(r.level.map(|l| format!("{l:?}")).unwrap_or_default());
                    st
                }
                Verdict::NotComparable => {
                    let mut st = TestCaseStatus::non_success(NonSuccessKind::Error);
                    st.set_message(r.reason.clone().unwrap_or_default());
                    st
                }
            };
            let mut case = TestCase::new(format!("{}/{}", r.stage, r.run), status);
            case.set_classname(r.system.clone());
            suite.add_test_case(case);
        }
        for e in s.errors.iter().filter(|e| e.system == sys.system) {
            let mut st = TestCaseStatus::non_success(NonSuccessKind::Error);
            st.set_message(format!("{}: {}", e.file, e.message));
            let mut case = TestCase::new("input", st);
            case.set_classname(e.system.clone());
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
            suite.add_test_case(case);
        }
        report.add_test_suite(suite);
    }
    report.to_string().unwrap_or_default()
}
