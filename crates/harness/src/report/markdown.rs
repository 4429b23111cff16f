//! `summary.md`: what a CI job summary shows first (the counts, the changes against the
//! baseline, the first departing stage of each system, the stage chains), and `details.md`:
//! the long tables (one row per (system, stage, run), then one section per check that has data).
//! No line of either is over [`MAX_LINE`] characters and no table is wider than a page: long
//! free text (reasons, estimators, notes) goes in lists below the tables, wrapped.

use crate::data::config::{Printed, Relation};
use crate::data::results::{PrintedResult, ResultRow, Status, Summary, SweepResult, Verdict};
use crate::report::render::{Options, Renderer, Sink};

/// Longest line either file has (a CI job summary and a terminal show it whole).
pub const MAX_LINE: usize = 300;

pub struct Markdown;

impl Renderer for Markdown {
    fn files(&self, _: &Summary, _: &Options) -> Vec<String> {
        vec!["summary.md".into(), "details.md".into()]
    }
    fn render(&self, s: &Summary, _: &Options, sink: &Sink) -> std::io::Result<()> {
        sink("summary.md", to_markdown(s).as_bytes())?;
        sink("details.md", details(s).as_bytes())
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

/// `text` as lines of at most [`MAX_LINE`] characters, broken at spaces; continuation lines
/// start with `indent` (a list item's continuation).
pub fn wrap(text: &str, first: &str, indent: &str) -> String {
    let mut out = String::new();
    let mut line = first.to_string();
    for w in text.split_whitespace() {
        let w: String = if w.chars().count() > MAX_LINE - indent.len() - 1 {
            w.chars().take(MAX_LINE - indent.len() - 2).collect::<String>() + "…"
        } else {
            w.to_string()
        };
        if line.chars().count() + 1 + w.chars().count() > MAX_LINE && !line.trim().is_empty() {
            out.push_str(line.trim_end());
            out.push('\n');
            line = indent.to_string();
        } else if !line.is_empty() && !line.ends_with(' ') {
            line.push(' ');
        }
        line.push_str(&w);
    }
    out.push_str(line.trim_end());
    out.push('\n');
    out
}

/// `summary.md`: the first screen of a CI job summary.
pub fn to_markdown(s: &Summary) -> String {
    use std::fmt::Write as _;
    let mut o = String::new();
    let c = &s.counts;
    let _ = writeln!(o, "# eme121-xval summary\n");
    let _ = writeln!(
        o,
        "**{} agree, {} approximate, {} disagree, {} not comparable{}** of {} comparisons (system, stage, run); {} input error(s); {} of {} printed results not reproduced. MuJoCo {}.{}.{}, schema {}.\n",
        c.agrees,
        c.approximates,
        c.disagrees,
        c.not_comparable,
        crate::report::text::unresolved(c),
        s.results.len(),
        s.errors.len(),
        c.not_reproduced,
        s.printed.len(),
        s.mujoco_version / 100,
        s.mujoco_version / 10 % 10,
        s.mujoco_version % 10,
        s.schema_version
    );
    match &s.baseline {
        None => {
            let _ = writeln!(o, "No baseline given (`--baseline`): every disagreement is listed, known or not.\n");
        }
        Some(b) if b.changes.is_empty() => {
            let _ =
                writeln!(o, "**Against the baseline `{}`: no change.** Every disagreement below is one the baseline expects.\n", b.file);
        }
        Some(b) => {
            let _ = writeln!(o, "**Against the baseline `{}`: {} change(s).**\n", b.file, b.changes.len());
            for c in b.changes.iter().take(30) {
                o.push_str(&wrap(c, "- ", "  "));
            }
            if b.changes.len() > 30 {
                let _ = writeln!(o, "- ... and {} more (stderr lists every one)", b.changes.len() - 30);
            }
            o.push('\n');
        }
    }
    let _ = writeln!(o, "## First departing stage per system\n");
    let _ = writeln!(o, "| system | first departing stage | run | level | component |\n|---|---|---|---|---|");
    for sys in &s.systems {
        match &sys.first_departing {
            Some(d) => {
                let _ = writeln!(
                    o,
                    "| `{}` | **`{}`** | {} | {} | `{}` |",
                    sys.system,
                    d.stage,
                    d.run,
                    d.level.map(|l| format!("{l:?}")).unwrap_or_default(),
                    d.component.clone().unwrap_or_default()
                );
            }
            None if sys.chain.iter().all(|c| c.verdict == Verdict::Agrees) && !sys.chain.is_empty() => {
                let _ = writeln!(o, "| `{}` | none: every stage agrees | | | |", sys.system);
            }
            None if sys.chain.iter().all(|c| c.verdict.holds()) && !sys.chain.is_empty() => {
                let _ = writeln!(o, "| `{}` | none: every stage agrees or approximates | | | |", sys.system);
            }
            None => {
                let _ = writeln!(o, "| `{}` | none, but not every stage could be compared | | | |", sys.system);
            }
        }
    }
    let _ = writeln!(o, "\n## Stage chains (derivation order)\n");
    for sys in &s.systems {
        let chain: Vec<String> = sys.chain.iter().map(|c| format!("`{}` {}", c.stage, verdict_word(c.verdict))).collect();
        o.push_str(&wrap(&format!("**`{}`**: {}", sys.system, chain.join(" → ")), "- ", "  "));
        // Beside the chain, what is wrong with each stage that disagrees.
        for (k, c) in sys.chain.iter().enumerate() {
            if let Some(n) = (c.verdict == Verdict::Disagrees).then(|| crate::report::text::chain_note(c)).flatten() {
                o.push_str(&wrap(&format!("({}) `{}`: {n}", k + 1, c.stage), "  - ", "    "));
            }
        }
    }
    o.push_str(&approximations(s));
    if !s.errors.is_empty() {
        let _ = writeln!(o, "\n## Inputs that could not be validated\n");
        for e in &s.errors {
            o.push_str(&wrap(&format!("`{}`: `{}`: {}", e.system, e.file, e.message), "- ", "  "));
        }
    }
    let _ = writeln!(o, "\nThe full tables (every comparison, quantities, printed results, penalty ladders, L5, sweeps) are in `details.md`; the plots on each system's page, `systems/<id>.html`, linked from `index.html`.");
    o
}

/// The declared approximations, one line per stage over its runs: how many approximate, the
/// fitted orders against the prediction, and the error at the runs' own amplitudes.
fn approximations(s: &Summary) -> String {
    use std::fmt::Write as _;
    let mut o = String::new();
    let mut stages: Vec<(&str, &str)> = vec![];
    for r in s.results.iter().filter(|r| r.amplitude.is_some()) {
        if !stages.contains(&(r.system.as_str(), r.stage.as_str())) {
            stages.push((&r.system, &r.stage));
        }
    }
    if stages.is_empty() {
        return o;
    }
    let margin = s.results.iter().find_map(|r| r.amplitude.as_ref()).map(|a| a.margin).unwrap_or_default();
    let _ = writeln!(o, "\n## Approximations (amplitude ladder)\n");
    o.push_str(&wrap(&format!("Each declared approximation repeated at 1, 1/2, 1/4, 1/8 (and finer, to 1/64, while its local slopes still move) of the run's deviation from its operating point: `approximates` where its error relative to the deviation shrinks at the predicted order (less {margin}); the L2 error at the runs' own amplitude (over the ladder's window, the run's first quarter) beside it."), "", ""));
    o.push('\n');
    let _ = writeln!(o, "| system | stage | approximation | predicted | approximates | L1 order | L2 order | L2 error at the run's amplitude |\n|---|---|---|---|---|---|---|---|");
    let range = |v: Vec<f64>, f: &dyn Fn(f64) -> String| -> String {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        match (v.is_empty(), lo == hi) {
            (true, _) => "-".into(),
            (false, true) => f(lo),
            (false, false) => format!("{}..{}", f(lo), f(hi)),
        }
    };
    for (sys, st) in stages {
        let rows: Vec<&ResultRow> = s.results.iter().filter(|r| r.system == sys && r.stage == st && r.amplitude.is_some()).collect();
        let a = rows[0].amplitude.as_ref().expect("filtered");
        let n = rows.iter().filter(|r| r.verdict == Verdict::Approximates).count();
        let orders = |f: &dyn Fn(&crate::data::results::AmplitudeL) -> Option<f64>| {
            range(rows.iter().filter_map(|r| f(r.amplitude.as_ref()?)).collect(), &|v| format!("{v:.2}"))
        };
        let at = range(rows.iter().filter_map(|r| r.amplitude.as_ref()?.rungs.first().map(|g| g.l2_rel)).collect(), &|v| {
            format!("{:.2} %", 100.0 * v)
        });
        let _ = writeln!(
            o,
            "| `{sys}` | `{st}` | {} | {} | {n} of {} runs | {} | {} | {at} |",
            a.approximation,
            a.predicted_order,
            rows.len(),
            orders(&|a| a.l1_order),
            orders(&|a| a.l2_order)
        );
    }
    o
}

/// `details.md`: the long tables.
pub fn details(s: &Summary) -> String {
    use std::fmt::Write as _;
    let mut o = String::new();
    let _ = writeln!(o, "# eme121-xval details\n\nThe first screen is `summary.md`. Every (system, stage, run), then one section per check that has data.\n");
    let _ = writeln!(o, "## Stage chains (derivation order)\n");
    for sys in &s.systems {
        let _ = writeln!(o, "### `{}`: {}\n", sys.system, sys.title);
        let _ = writeln!(o, "| stage | kind | seed lines | verdict | runs |\n|---|---|---|---|---|");
        for c in &sys.chain {
            let runs: Vec<String> = c.runs.iter().map(|(r, v)| format!("{r}: {}", verdict_word(*v))).collect();
            let kind = c.kind.map(|k| format!("{k:?}")).unwrap_or_else(|| "-".into());
            let row = format!("| `{}` | {} | {} | {} | {} |", c.stage, kind, c.seed_lines, verdict_word(c.verdict), runs.join(", "));
            if row.chars().count() <= MAX_LINE {
                let _ = writeln!(o, "{row}");
            } else {
                let n = c.runs.iter().filter(|(_, v)| *v == Verdict::Disagrees).count();
                let _ = writeln!(
                    o,
                    "| `{}` | {} | {} | {} | {} runs, {n} disagree |",
                    c.stage,
                    kind,
                    c.seed_lines,
                    verdict_word(c.verdict),
                    c.runs.len()
                );
            }
        }
        // Where each disagreeing stage's departure comes from, along the derivation.
        let notes: Vec<(&str, String)> = sys
            .chain
            .iter()
            .filter(|c| c.verdict == Verdict::Disagrees)
            .filter_map(|c| c.attribution.as_ref().map(|a| (c.stage.as_str(), crate::report::text::attribution(a))))
            .collect();
        if !notes.is_empty() {
            let _ = writeln!(o);
        }
        for (stage, n) in notes {
            o.push_str(&wrap(&format!("`{stage}`: {n}"), "- ", "  "));
        }
        let _ = writeln!(o);
    }
    let _ = writeln!(o, "## Results\n");
    let _ = writeln!(o, "L1: largest acceleration residual relative to the engine's; L2: largest same-h trajectory error relative to the signal's range; L3: fitted order of the engine's error against the stage's reference; L4: energy drift of the stage's trajectory in MuJoCo's energy. Reasons follow the table.\n");
    let _ = writeln!(o, "| system | stage | run | verdict | level | component | L1 rel | L2 rel | violation | L3 order | L4 drift |\n|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &s.results {
        let l2 = r.l2.as_ref().map(|l| l.components.iter().map(|c| c.max_rel).fold(0.0, f64::max));
        let violation = r.l2.as_ref().and_then(|l| l.violation.as_ref()).map(|v| match v.tolerance {
            Some(t) => format!("{:.2e} (tol {t:.1e})", v.max_abs),
            None => format!("{:.2e}", v.max_abs),
        });
        let _ = writeln!(
            o,
            "| {} | `{}` | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.system,
            r.stage,
            r.run,
            verdict_word(r.verdict),
            r.level.map(|l| format!("{l:?}")).unwrap_or_else(|| "-".into()),
            r.component.clone().map(|c| format!("`{c}`")).unwrap_or_else(|| "-".into()),
            sci(r.l1.as_ref().map(|l| l.max_rel())),
            sci(l2),
            violation.unwrap_or_else(|| "-".into()),
            crate::report::text::l3_order(r),
            sci(r.l4.as_ref().map(|l| l.rel))
        );
    }
    let reasons: Vec<&ResultRow> = s.results.iter().filter(|r| r.reason.is_some()).collect();
    if !reasons.is_empty() {
        let _ = writeln!(o, "\nReasons:\n");
        for r in reasons {
            o.push_str(&wrap(
                &format!(
                    "{} `{}` {}: {}",
                    r.system,
                    r.stage,
                    r.run,
                    r.reason.as_ref().map(crate::report::text::reason).unwrap_or_default()
                ),
                "- ",
                "  ",
            ));
        }
    }
    let watched: Vec<&ResultRow> = s.results.iter().filter(|r| r.l2.as_ref().is_some_and(|l| !l.monitors.is_empty())).collect();
    if !watched.is_empty() {
        let _ = writeln!(o, "\n## Watched quantities: when they change sign\n\nA unilateral contact's normal force that changes sign means the real system would lift off there.\n");
        let _ = writeln!(o, "| system | stage | run | quantity | engine range | engine sign changes [s] | hand sign changes [s] |\n|---|---|---|---|---|---|---|");
        let times =
            |v: &[f64]| if v.is_empty() { "none".to_string() } else { v.iter().map(|t| format!("{t:.4}")).collect::<Vec<_>>().join(", ") };
        for r in watched {
            for m in &r.l2.as_ref().expect("filtered").monitors {
                let _ = writeln!(
                    o,
                    "| {} | `{}` | {} | {} | [{:.4}, {:.4}] | {} | {} |",
                    r.system,
                    r.stage,
                    r.run,
                    m.name,
                    m.engine_range[0],
                    m.engine_range[1],
                    times(&m.engine_sign_changes),
                    times(&m.hand_sign_changes)
                );
            }
        }
    }
    let laddered: Vec<&ResultRow> = s.results.iter().filter(|r| r.amplitude.is_some()).collect();
    if !laddered.is_empty() {
        let _ = writeln!(o, "\n## Amplitude ladders\n\nEach declared approximation at 1, 1/2, 1/4, 1/8 (and finer while its local slopes still move) of the run's deviation from its operating point: the worst component's error relative to the deviation (L1 over the sampling box, L2 over the run's first quarter; * within the exact tolerance), the fitted orders and the run's amplitude.\n");
        let _ = writeln!(o, "| system | stage | run | verdict | predicted | L1 per rung | L1 order | L2 per rung | L2 order | amplitude |\n|---|---|---|---|---|---|---|---|---|---|");
        let order = |v: Option<f64>| v.map(|v| format!("{v:.2}")).unwrap_or_else(|| "-".into());
        for r in laddered {
            let a = r.amplitude.as_ref().expect("filtered");
            let per = |f: &dyn Fn(&crate::data::results::AmpRungResult) -> (f64, bool)| {
                a.rungs
                    .iter()
                    .map(|g| {
                        let (v, w) = f(g);
                        format!("{v:.1e}{}", if w { "*" } else { "" })
                    })
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            let amp: Vec<String> = a.amplitude.iter().take(2).map(|(n, v, u)| format!("{n} {v:.3} {u}")).collect();
            let _ = writeln!(
                o,
                "| {} | `{}` | {} | {} | {} | {} | {} | {} | {} | {} |",
                r.system,
                r.stage,
                r.run,
                verdict_word(r.verdict),
                a.predicted_order,
                per(&|g| (g.l1_rel, g.l1_within)),
                order(a.l1_order),
                per(&|g| (g.l2_rel, g.l2_within)),
                order(a.l2_order),
                amp.join(", ")
            );
        }
    }
    o.push_str(&quantities(s));
    o.push_str(&printed(&s.printed));
    let laddered: Vec<&ResultRow> = s.results.iter().filter(|r| r.penalty.is_some()).collect();
    if !laddered.is_empty() {
        let _ = writeln!(o, "\n## Penalty ladders\n\nThe engine run repeated over a ladder of the penalty parameter (or of the engine model's own approximation parameter, e.g. lab 3's `refine`, which shrinks the EPS masses and the connect's time constant together); its largest distance to the stage (relative to the signal's range) and the order fitted in 1/value.\n");
        let _ = writeln!(o, "| system | stage | run | parameter | distance per rung | order | least |\n|---|---|---|---|---|---|---|");
        for r in laddered {
            let p = r.penalty.as_ref().expect("filtered");
            let rungs: Vec<String> = p.rungs.iter().map(|g| format!("{:.0e}: {:.3e}", g.value, g.max_rel_error)).collect();
            let _ = writeln!(
                o,
                "| {} | `{}` | {} | {} | {} | {} | {} |",
                r.system,
                r.stage,
                r.run,
                p.params.join(", "),
                rungs.join("; "),
                p.order.map(|x| format!("{x:.3}")).unwrap_or_else(|| "-".into()),
                p.min_order
            );
        }
        // The order each run's ladder was predicted to show (the data file's reason for `least`).
        let mut seen = std::collections::BTreeSet::new();
        let _ = writeln!(o, "\nPredicted orders (the data file's reason for each run's least order):\n");
        for r in s.results.iter().filter(|r| r.penalty.is_some()) {
            if seen.insert((r.system.as_str(), r.run.as_str())) {
                let p = r.penalty.as_ref().expect("filtered");
                o.push_str(&wrap(
                    &format!("{} {}: {} ({})", r.system, r.run, p.prediction, crate::report::text::reason(&p.note)),
                    "- ",
                    "  ",
                ));
            }
        }
    }
    let linearised: Vec<&ResultRow> = s.results.iter().filter(|r| r.l5.is_some()).collect();
    if !linearised.is_empty() {
        let _ = writeln!(o, "\n## L5: linearisation\n\nEigenvalues [1/s] of the stage's linearisation, the engine's matched one (`mjd_transitionFD`, ln(lambda_d)/h), and the growth rate of the trajectories (the eigenvalues the notes print are printed results, above).\n");
        let _ = writeln!(o, "One item per (system, stage, run): stage eigenvalues; engine (matched, relative error); engine (all); growth engine / stage; pass.\n");
        let z = |e: &[f64; 2]| if e[1] == 0.0 { format!("{:.7}", e[0]) } else { format!("{:.6}{:+.6}i", e[0], e[1]) };
        for r in linearised {
            let l = r.l5.as_ref().expect("filtered");
            let hand: Vec<String> = l.hand.iter().map(z).collect();
            let matched: Vec<String> = l.matches.iter().map(|m| format!("{} ({:.2e})", z(&m.engine), m.rel_error)).collect();
            let all: Vec<String> = l.engine.eigenvalues.iter().map(z).collect();
            let growth = l
                .growth
                .as_ref()
                .map(|g| format!("{:.7} / {:.7} ({:.2e})", g.engine_rate, g.hand_rate, g.rel_error))
                .unwrap_or_else(|| "-".into());
            o.push_str(&wrap(
                &format!(
                    "{} `{}` {}: stage {}; engine matched {}; engine all {}; growth {}; pass: {}",
                    r.system,
                    r.stage,
                    r.run,
                    hand.join(", "),
                    matched.join(", "),
                    all.join(", "),
                    growth,
                    if l.pass { "yes" } else { "**no**" }
                ),
                "- ",
                "  ",
            ));
        }
    }
    o.push_str(&sweeps(&s.sweeps));
    if !s.errors.is_empty() {
        let _ = writeln!(o, "\n## Inputs that could not be validated\n");
        for e in &s.errors {
            o.push_str(&wrap(&format!("`{}`: `{}`: {}", e.system, e.file, e.message), "- ", "  "));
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
    let _ = writeln!(
        o,
        "| system | stage | run | comparison | component | max abs | rel | tolerance | pass |\n|---|---|---|---|---|---|---|---|---|"
    );
    for r in rows {
        for c in &r.quantity.as_ref().expect("filtered").comparisons {
            for e in &c.components {
                let _ = writeln!(
                    o,
                    "| {} | `{}` | {} | {} | `{}` | {:.3e} | {:.2e} | {:.2e} | {} |",
                    r.system,
                    r.stage,
                    r.run,
                    c.name,
                    e.component,
                    e.max_abs,
                    e.max_rel,
                    e.tolerance,
                    if e.pass { "yes" } else { "**no**" }
                );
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
    let _ = writeln!(o, "| system | quantity | seed lines | run | printed | suite | rel. difference | status | hand (stages) |\n|---|---|---|---|---|---|---|---|---|");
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
        let _ = writeln!(
            o,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.system,
            cell(&r.quantity),
            r.seed_lines,
            r.run,
            cell(&printed),
            suite,
            rel,
            status,
            hand
        );
    }
    let _ = writeln!(o, "\nEstimators:\n");
    let mut seen = std::collections::BTreeSet::new();
    for r in rows {
        if seen.insert((r.system.as_str(), r.quantity.as_str())) {
            o.push_str(&wrap(&format!("{} {}: {}", r.system, r.quantity, r.estimator), "- ", "  "));
        }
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
        o.push_str(&wrap(&format!("Notes: {}", s.claim), "", ""));
        o.push('\n');
        let _ = writeln!(o, "| {} [{}] | hand max Re | engine max Re | hand | engine |\n|---|---|---|---|---|", s.param, s.unit);
        let word = |u: bool| if u { "unstable" } else { "stable" };
        for p in &s.points {
            let _ = writeln!(
                o,
                "| {} | {:.6e} | {:.6e} | {} | {} |",
                p.value,
                p.hand_max_re,
                p.engine_max_re,
                word(p.hand_unstable),
                word(p.engine_unstable)
            );
        }
        if s.thresholds.is_empty() {
            let _ = writeln!(o, "\nNo sign change over the sweep on either side.");
        }
        for t in &s.thresholds {
            let printed = match (&s.printed, t.matches_printed) {
                (Some(p), Some(m)) => format!(
                    " against the printed {} ({}, tolerance {}): {}",
                    p.value,
                    p.source,
                    p.tolerance.value,
                    if m { "matches" } else { "**differs**" }
                ),
                _ => String::new(),
            };
            o.push('\n');
            o.push_str(&wrap(
                &format!(
                    "Threshold ({}): {} = {:.9} {} (bracket [{:.9}, {:.9}], {} halvings){printed}.",
                    t.side, s.param, t.value, s.unit, t.lo, t.hi, t.iterations
                ),
                "",
                "",
            ));
        }
        if let Some(e) = &s.error {
            o.push('\n');
            o.push_str(&wrap(&format!("Sweep could not be completed: {e}"), "", ""));
        }
        let _ = writeln!(
            o,
            "\nResult: {}\n",
            if s.pass {
                "hand and engine agree at every point"
            } else {
                "**hand and engine differ, or a threshold differs from the printed value**"
            }
        );
    }
    o
}
