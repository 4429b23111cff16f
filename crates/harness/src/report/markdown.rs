//! `summary.md`: the stage chains and one table row per (system, stage, run), then one section
//! per check that has data.

use crate::data::config::{Printed, Relation};
use crate::data::results::{PrintedResult, ResultRow, Status, Summary, SweepResult, Verdict};
use crate::report::Renderer;

pub struct Markdown;

impl Renderer for Markdown {
    fn file(&self) -> &'static str {
        "summary.md"
    }
    fn render(&self, s: &Summary) -> String {
        to_markdown(s)
    }
}

/// The verdict's word, a disagreement in bold.
fn verdict_word(v: Verdict) -> String {
    match v {
        Verdict::Disagrees => format!("**{}**", v.word()),
        _ => v.word().to_string(),
    }
}

fn sci(x: Option<f64>) -> String {
    match x {
        Some(v) if v.is_finite() => format!("{v:.2e}"),
        Some(_) => "inf".into(),
        None => "-".into(),
    }
}

/// `summary.md`: the stage chains and one table row per (system, stage, run).
pub fn to_markdown(s: &Summary) -> String {
    use std::fmt::Write as _;
    let mut o = String::new();
    let _ = writeln!(o, "# eme121-xval summary\n\nMuJoCo {}.{}.{}, schema {}. Verdicts per (system, stage, run); the first failing level and state component name what departs.\n",
        s.mujoco_version / 100, s.mujoco_version / 10 % 10, s.mujoco_version % 10, s.schema_version);
    let _ = writeln!(o, "## Stage chains (derivation order)\n");
    for sys in &s.systems {
        let _ = writeln!(o, "### `{}`: {}\n", sys.system, sys.title);
        match &sys.first_departing {
            Some(d) => {
                let _ = writeln!(o, "First departing stage: **{}** (run `{}`, {}, component `{}`).\n", d.stage, d.run,
                    d.level.map(|l| format!("{l:?}")).unwrap_or_default(), d.component.clone().unwrap_or_default());
            }
            None if sys.chain.iter().all(|c| c.verdict == Verdict::Agrees) && !sys.chain.is_empty() => {
                let _ = writeln!(o, "Every stage agrees with the engine.\n");
            }
            None => {
                let _ = writeln!(o, "No stage departs, but not every stage could be compared: see the reasons and the input errors.\n");
            }
        }
        let _ = writeln!(o, "| stage | kind | seed lines | verdict | runs |\n|---|---|---|---|---|");
        for c in &sys.chain {
            let runs: Vec<String> = c.runs.iter().map(|(r, v)| format!("{r}: {}", verdict_word(*v))).collect();
            let kind = c.kind.map(|k| format!("{k:?}")).unwrap_or_else(|| "-".into());
            let _ = writeln!(o, "| `{}` | {} | {} | {} | {} |", c.stage, kind, c.seed_lines, verdict_word(c.verdict), runs.join(", "));
        }
        let _ = writeln!(o);
    }
    let _ = writeln!(o, "## Results\n");
    let _ = writeln!(o, "L1: largest acceleration residual relative to the engine's; L2: largest same-h trajectory error relative to the signal's range; L3: fitted order of the engine's error against the stage's reference; L4: energy drift of the stage's trajectory in MuJoCo's energy.\n");
    let _ = writeln!(o, "| system | stage | run | verdict | level | component | L1 rel | L2 rel | violation | L3 order | L4 drift | reason |\n|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &s.results {
        let l2 = r.l2.as_ref().map(|l| l.components.iter().map(|c| c.max_rel).fold(0.0, f64::max));
        let violation = r.l2.as_ref().and_then(|l| l.violation.as_ref()).map(|v| match v.tolerance {
            Some(t) => format!("{:.2e} (tol {t:.1e})", v.max_abs),
            None => format!("{:.2e} (no tolerance)", v.max_abs),
        });
        let _ = writeln!(o, "| {} | `{}` | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.system, r.stage, r.run, verdict_word(r.verdict),
            r.level.map(|l| format!("{l:?}")).unwrap_or_else(|| "-".into()),
            r.component.clone().map(|c| format!("`{c}`")).unwrap_or_else(|| "-".into()),
            sci(r.l1.as_ref().map(|l| l.max_rel())), sci(l2), violation.unwrap_or_else(|| "-".into()),
            r.l3.as_ref().map(|l| l.order.map(|p| format!("{p:.2}")).unwrap_or_else(|| "floor".into())).unwrap_or_else(|| "-".into()),
            sci(r.l4.as_ref().map(|l| l.rel)),
            r.reason.clone().unwrap_or_default().replace('|', "/"));
    }
    let watched: Vec<&ResultRow> = s.results.iter().filter(|r| r.l2.as_ref().is_some_and(|l| !l.monitors.is_empty())).collect();
    if !watched.is_empty() {
        let _ = writeln!(o, "\n## Watched quantities: when they change sign\n\nA unilateral contact's normal force that changes sign means the real system would lift off there.\n");
        let _ = writeln!(o, "| system | stage | run | quantity | engine range | engine sign changes [s] | hand sign changes [s] |\n|---|---|---|---|---|---|---|");
        let times = |v: &[f64]| if v.is_empty() { "none".to_string() } else { v.iter().map(|t| format!("{t:.4}")).collect::<Vec<_>>().join(", ") };
        for r in watched {
            for m in &r.l2.as_ref().expect("filtered").monitors {
                let _ = writeln!(o, "| {} | `{}` | {} | {} | [{:.4}, {:.4}] | {} | {} |", r.system, r.stage, r.run, m.name,
                    m.engine_range[0], m.engine_range[1], times(&m.engine_sign_changes), times(&m.hand_sign_changes));
            }
        }
    }
    o.push_str(&quantities(s));
    o.push_str(&printed(&s.printed));
    let laddered: Vec<&ResultRow> = s.results.iter().filter(|r| r.penalty.is_some()).collect();
    if !laddered.is_empty() {
        let _ = writeln!(o, "\n## Penalty ladders\n\nThe engine run repeated over a ladder of the penalty parameter (or of the engine model's own approximation parameter, e.g. lab 3's `refine`, which shrinks the EPS masses and the connect's time constant together); its largest distance to the stage (relative to the signal's range) and the order fitted in 1/value.\n");
        let _ = writeln!(o, "| system | stage | run | parameter | distance per rung | order | least | note |\n|---|---|---|---|---|---|---|---|");
        for r in laddered {
            let p = r.penalty.as_ref().expect("filtered");
            let rungs: Vec<String> = p.rungs.iter().map(|g| format!("{:.0e}: {:.3e}", g.value, g.max_rel_error)).collect();
            let _ = writeln!(o, "| {} | `{}` | {} | {} | {} | {} | {} | {} |", r.system, r.stage, r.run, p.params.join(", "), rungs.join("; "),
                p.order.map(|x| format!("{x:.3}")).unwrap_or_else(|| "-".into()), p.min_order, p.note.replace('|', "/"));
        }
        // The order each run's ladder was predicted to show (the data file's reason for `least`).
        let mut seen = std::collections::BTreeSet::new();
        let _ = writeln!(o, "\nPredicted orders (the data file's reason for each run's least order):\n");
        for r in s.results.iter().filter(|r| r.penalty.is_some()) {
            if seen.insert((r.system.as_str(), r.run.as_str())) {
                let p = r.penalty.as_ref().expect("filtered");
                let _ = writeln!(o, "- {} {}: {}", r.system, r.run, p.prediction.split_whitespace().collect::<Vec<_>>().join(" "));
            }
        }
    }
    let linearised: Vec<&ResultRow> = s.results.iter().filter(|r| r.l5.is_some()).collect();
    if !linearised.is_empty() {
        let _ = writeln!(o, "\n## L5: linearisation\n\nEigenvalues [1/s] of the stage's linearisation, the engine's matched one (`mjd_transitionFD`, ln(lambda_d)/h), and the growth rate of the trajectories (the eigenvalues the notes print are printed results, above).\n");
        let _ = writeln!(o, "| system | stage | run | stage eigenvalues | engine (matched) | engine (all) | growth engine / stage | pass |\n|---|---|---|---|---|---|---|---|");
        let z = |e: &[f64; 2]| if e[1] == 0.0 { format!("{:.7}", e[0]) } else { format!("{:.6}{:+.6}i", e[0], e[1]) };
        for r in linearised {
            let l = r.l5.as_ref().expect("filtered");
            let hand: Vec<String> = l.hand.iter().map(z).collect();
            let matched: Vec<String> = l.matches.iter().map(|m| format!("{} ({:.2e})", z(&m.engine), m.rel_error)).collect();
            let all: Vec<String> = l.engine.eigenvalues.iter().map(z).collect();
            let growth = l.growth.as_ref().map(|g| format!("{:.7} / {:.7} ({:.2e})", g.engine_rate, g.hand_rate, g.rel_error)).unwrap_or_else(|| "-".into());
            let _ = writeln!(o, "| {} | `{}` | {} | {} | {} | {} | {} | {} |", r.system, r.stage, r.run, hand.join(", "), matched.join(", "),
                all.join(", "), growth, if l.pass { "yes" } else { "no" });
        }
    }
    o.push_str(&sweeps(&s.sweeps));
    if !s.errors.is_empty() {
        let _ = writeln!(o, "\n## Inputs that could not be validated\n\n| system | file | problem |\n|---|---|---|");
        for e in &s.errors {
            let _ = writeln!(o, "| {} | {} | {} |", e.system, e.file, e.message.replace('\n', " "));
        }
    }
    o
}

/// `summary.md`'s section on quantity comparisons: each comparison component's largest figure.
fn quantities(s: &Summary) -> String {
    use std::fmt::Write as _;
    let rows: Vec<&ResultRow> = s.results.iter().filter(|r| r.quantity.is_some()).collect();
    let mut o = String::new();
    if rows.is_empty() {
        return o;
    }
    let _ = writeln!(o, "\n## Quantity comparisons\n\nPrinted quantities evaluated at the engine's states against the engine's own reading (level Q): the largest |printed - engine| per component over the run, its share of the engine's largest magnitude, and the tolerance abs + rel * scale.\n");
    let _ = writeln!(o, "| system | stage | run | comparison | component | max abs | rel | tolerance | pass |\n|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        for c in &r.quantity.as_ref().expect("filtered").comparisons {
            for e in &c.components {
                let _ = writeln!(o, "| {} | `{}` | {} | {} | `{}` | {:.3e} | {:.2e} | {:.2e} | {} |", r.system, r.stage, r.run, c.name, e.component, e.max_abs, e.max_rel, e.tolerance, if e.pass { "yes" } else { "**no**" });
            }
        }
    }
    o
}

/// `summary.md`'s section: one row per claim, printed beside the suite's value.
fn printed(rows: &[PrintedResult]) -> String {
    use std::fmt::Write as _;
    let mut o = String::new();
    if rows.is_empty() {
        return o;
    }
    let _ = writeln!(o, "\n## Reference results: what the notes print beside the suite's value\n");
    let _ = writeln!(o, "The suite's value is the measure on MuJoCo's trajectory of the named run at its timestep; `hand` gives each stage's same-h RK4 value (min..max over the stages).\n");
    let _ = writeln!(o, "| system | quantity | seed lines | run | printed | suite | rel. difference | status | hand (stages) | estimator |\n|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let printed = match &r.printed {
            Printed::Number(v) => format!("{v} {}", r.unit),
            Printed::Text(t) => format!("\"{t}\""),
        };
        let suite = match (r.suite, &r.measure_is_event()) {
            (Some(v), true) => format!("event at t = {v:.6} s"),
            (Some(v), false) => format!("{} {}", num(v), r.unit),
            (None, _) => match &r.engine_stop {
                Some((t, e)) => format!("none (run stopped at t = {t:.4} s: {e})"),
                None => "none".into(),
            },
        };
        let rel = match (r.rel_diff, r.relation) {
            (Some(d), Relation::AtMost) => format!("{:+.2}% (printed is an upper bound)", 100.0 * d),
            (Some(d), Relation::Equals) => format!("{:+.2}% (tol {:.2}%)", 100.0 * d, 100.0 * r.tolerance.unwrap_or(0.0)),
            (None, _) => "-".into(),
        };
        let status = match r.status {
            Status::Reproduced => "reproduced",
            Status::NotReproduced => "**not reproduced**",
            Status::Measured => "measured (qualitative)",
        };
        let vals: Vec<f64> = r.hand.iter().filter_map(|h| h.value).collect();
        let hand = if vals.is_empty() {
            "none".to_string()
        } else {
            let (lo, hi) = vals.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(*v), h.max(*v)));
            format!("{}..{} ({} of {})", num(lo), num(hi), vals.len(), r.hand.len())
        };
        let cell = |s: &str| s.replace('|', "/");
        let _ = writeln!(o, "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |", r.system, cell(&r.quantity), r.seed_lines, r.run, cell(&printed), suite, rel, status, hand, cell(&r.estimator));
    }
    o
}

/// Six significant digits, in exponent form for small numbers.
fn num(v: f64) -> String {
    if v != 0.0 && v.abs() < 1e-2 {
        format!("{v:.5e}")
    } else {
        format!("{v:.6}")
    }
}

/// The summary.md section (empty when there are no sweeps).
fn sweeps(sweeps: &[SweepResult]) -> String {
    use std::fmt::Write as _;
    let mut o = String::new();
    if sweeps.is_empty() {
        return o;
    }
    let _ = writeln!(o, "\n## Threshold sweeps\n\nPer point the largest real eigenvalue of the stage's linearisation (hand) and of the engine's `mjd_transitionFD` (matched to the hand's), and the threshold located by bisection on each side, beside the notes' claim.\n");
    for s in sweeps {
        let _ = writeln!(o, "### `{}` / `{}`: `{}` swept, stage `{}`, set `{}`\n", s.system, s.name, s.param, s.stage, s.params);
        let _ = writeln!(o, "Notes: {}\n", s.claim.replace('\n', " "));
        let _ = writeln!(o, "| {} [{}] | hand max Re | engine max Re | hand | engine |\n|---|---|---|---|---|", s.param, s.unit);
        let word = |u: bool| if u { "unstable" } else { "stable" };
        for p in &s.points {
            let _ = writeln!(o, "| {} | {:.6e} | {:.6e} | {} | {} |", p.value, p.hand_max_re, p.engine_max_re, word(p.hand_unstable), word(p.engine_unstable));
        }
        if s.thresholds.is_empty() {
            let _ = writeln!(o, "\nNo sign change over the sweep on either side.");
        }
        for t in &s.thresholds {
            let printed = match (&s.printed, t.matches_printed) {
                (Some(p), Some(m)) => format!(" against the printed {} ({}, tolerance {}): {}", p.value, p.source, p.tolerance.value, if m { "matches" } else { "**differs**" }),
                _ => String::new(),
            };
            let _ = writeln!(o, "\nThreshold ({}): {} = {:.9} {} (bracket [{:.9}, {:.9}], {} halvings){printed}.", t.side, s.param, t.value, s.unit, t.lo, t.hi, t.iterations);
        }
        if let Some(e) = &s.error {
            let _ = writeln!(o, "\nSweep could not be completed: {e}");
        }
        let _ = writeln!(o, "\nResult: {}\n", if s.pass { "hand and engine agree at every point" } else { "**hand and engine differ, or a threshold differs from the printed value**" });
    }
    o
}
