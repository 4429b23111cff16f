//! Every sentence a report shows, written here from plain data: the diagnosis in one sentence,
//! every check's reason and note ([`reason`]), the amplitude ladder's accuracy, a departure, the
//! console's lines and the counts. The
//! renderers (terminal, markdown, HTML, JUnit, JSON) call these, so each reads the same.

use crate::data::results::{
    AfterL1, Ambiguity, AmplitudeL, Attribution, AttributionKind, Because, ChainLink, Cond, Counts, Departure, Diagnosis, L5Note,
    LadderWords, Level, Reason, Region, Repair, ResultRow, Searched, Summary, Verdict,
};
use serde::{Serialize, Serializer};
use std::fmt::Write as _;

/// The diagnosis in one sentence, as the reports show it beside the stage chain:
/// "`th''` at 9009-9045: `+ g/x1 sin(x3)` -> `- g/x1 sin(x3)` (negate): L1 1.8e0 -> 1.9e-9; L2 agrees".
pub fn sentence(d: &Diagnosis) -> String {
    // The step from the parent is said where a single edit repairs it: a best partial there
    // would be one more guess beside the stage's own.
    match &d.step {
        Some(step) if !step.repairs.is_empty() => {
            format!("{}; the step from its parent: {}", searched_sentence(d), searched_sentence(step))
        }
        _ => searched_sentence(d),
    }
}

/// [`sentence`] without the step from the parent.
fn searched_sentence(d: &Diagnosis) -> String {
    if let Some(a) = &d.after_l1 {
        return after_l1(a);
    }
    let edit = |r: &Repair| {
        let l2 = match &r.l2 {
            Some(v) => format!("; L2 {v}"),
            None => String::new(),
        };
        let after = if r.l1_after.is_nan() { "(not measured)".to_string() } else { format!("{:.1e}", r.l1_after) };
        let (term, repl) = elide_pair(&r.term, &r.replacement);
        format!(
            "`{}` at {}: `{term}` -> `{repl}` ({}): {} {:.1e} -> {after}{l2}",
            r.component,
            r.seed_lines,
            r.edit,
            d.figure.as_deref().unwrap_or("L1"),
            r.l1_before
        )
    };
    let region = d.residual_region.as_ref().map(|r| format!("; the residual lives {}", region(r))).unwrap_or_default();
    match (d.repairs.first(), &d.partial) {
        (Some(r), _) => {
            let more = match d.repairs.len() {
                1 => String::new(),
                2 => " (1 other repair, see the diagnosis)".to_string(),
                n => format!(" ({} other repairs, see the diagnosis)", n - 1),
            };
            format!("{}{more}", edit(r))
        }
        (None, Some(p)) => format!(
            "no single edit repairs it ({} tried); the best, {}, removes {:.0} % of the residual{region}",
            d.candidates,
            edit(p),
            100.0 * p.removes
        ),
        (None, None) if d.search == Searched::Searched => format!("no single edit repairs it ({} tried){region}", d.candidates),
        (None, None) => format!("{}{region}", searched(&d.search)),
    }
}

/// Where a disagreeing result's departure comes from along the derivation: "carries the
/// departure of `newton.coupled` (through `newton.explicit`, which it agrees with to 3.1e-12 of
/// the scale in `x''`)", or "introduces a departure: it departs from `lagrange.energy` by 2.0e0 of
/// the scale in `th''`".
pub fn attribution(a: &Attribution) -> String {
    let parent = a.parent.as_deref().unwrap_or("-");
    let by = |f: &crate::data::results::HandVsHand| format!("{:.1e} of the scale in `{}`", f.max_rel, f.component);
    match (a.kind, a.because, &a.figures) {
        (AttributionKind::Carries, _, f) => {
            let origin = a.origin.as_deref().unwrap_or(parent);
            let through = if origin == parent { String::new() } else { format!(" through `{parent}`") };
            let agrees = f.as_ref().map(|f| format!(", which it agrees with to {}", by(f))).unwrap_or_default();
            match through.is_empty() {
                true => format!("carries the departure of `{origin}`{agrees}"),
                false => format!("carries the departure of `{origin}`{through}{agrees}"),
            }
        }
        (_, Because::NoParent, _) => "introduces a departure: the first stage of its branch".into(),
        (_, Because::ParentHolds, _) => format!("introduces a departure: `{parent}`, which it is derived from, holds on this run"),
        (_, Because::DepartsFromParent, Some(f)) => format!("introduces a departure: it departs from `{parent}` by {}", by(f)),
        (_, Because::ParentNotComparable, _) => {
            format!("introduces a departure, as far as can be told: `{parent}`, which it is derived from, could not be compared")
        }
        (_, _, _) => format!(
            "introduces a departure, as far as can be told: it cannot be compared with `{parent}` ({})",
            a.not_comparable.as_deref().unwrap_or("no sample both can be evaluated at")
        ),
    }
}

/// What a chain shows beside a disagreeing stage: the departure it carries, or that it
/// introduces one, with its diagnosis.
pub fn chain_note(c: &ChainLink) -> Option<String> {
    match (&c.attribution, &c.diagnosis) {
        (Some(a), _) if a.kind == AttributionKind::Carries => Some(attribution(a)),
        (Some(a), Some(d)) => Some(format!("{}; {}", attribution(a), sentence(d))),
        (Some(a), None) => Some(attribution(a)),
        (None, Some(d)) => Some(sentence(d)),
        (None, None) => None,
    }
}

/// Where a stage that holds L1 departs instead.
pub fn after_l1(a: &AfterL1) -> String {
    match a.level {
        Some(l) => format!(
            "the L1 residual is within tolerance at every sample; the stage departs at {l:?}{}{}",
            a.component.as_ref().map(|c| format!(" in {c}")).unwrap_or_default(),
            a.reason.as_ref().map(|r| format!(": {}", reason(r))).unwrap_or_default()
        ),
        None => "departs after L1".into(),
    }
}

/// A residual's region: "only where th > 0", "mostly where x - l < 0 (85 % of samples)".
pub fn region(r: &Region) -> String {
    let t = match &r.cond {
        Cond::EverySample => "everywhere (every sample)".to_string(),
        Cond::EveryPoint => "everywhere (every point of the run)".to_string(),
        Cond::Sign { expr, positive } => {
            let op = if *positive { "> 0" } else { "< 0" };
            match r.exact() {
                true => format!("only where {expr} {op}"),
                false => format!("mostly where {expr} {op} ({:.0} % of samples)", r.fraction * 100.0),
            }
        }
    };
    match &r.on_run {
        Some(run) => format!("{t} (on run {run})"),
        None => t,
    }
}

/// What a diagnosis cannot tell apart, in a sentence (with `code` spans).
pub fn ambiguity(a: &Ambiguity) -> String {
    match a {
        Ambiguity::SameDynamics(v) => {
            let what: Vec<String> = v.iter().map(|(t, r, e)| format!("`{t}` -> `{r}` ({e})")).collect();
            format!("these repairs leave the same residual and are one edit of the dynamics written differently: {}", what.join("; "))
        }
        Ambiguity::Distinct(n) => format!("{n} distinct repairs: the samples do not single out one culprit"),
        Ambiguity::ResidualSign => {
            "the equations are residuals (= 0): negating one summand is the same edit as negating all the others of its equation".into()
        }
    }
}

/// `summary.json` holds each of these as the sentence the reports show.
macro_rules! as_sentence {
    ($($t:ty => $f:path),*) => {$(
        impl Serialize for $t {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(&$f(self))
            }
        }
    )*};
}
as_sentence!(AfterL1 => after_l1, Region => region, Ambiguity => ambiguity, Reason => reason, Searched => searched);

/// Whether the diagnosis searched, or why not.
pub fn searched(s: &Searched) -> String {
    match s {
        Searched::Searched => "searched".into(),
        Searched::L1Holds => "not searched: L1 holds".into(),
        Searched::NoL1 => "no L1 figures".into(),
        Searched::NoSamples => "no samples".into(),
        Searched::EngineFailed(m) => format!("engine failed at the samples: {m}"),
        Searched::FormNotRecorded(form) => format!("the {form} form is not recorded (not written over Num)"),
        Searched::StageNotRecorded(kind) => format!("the {kind} stage is not recorded (its formula is not written over Num): not searched"),
        Searched::DoesNotReproduce => {
            "the recorded terms do not reproduce the stage's L1 (a code branch goes the other way along the run): not searched".into()
        }
        Searched::DiffersAtSamples { differ, of } => {
            format!("the recorded terms differ from the stage at {differ} of {of} samples (a code branch goes the other way there): not searched")
        }
        Searched::DiffersAtPoints { differ, of } => {
            format!("the recorded terms differ from the formula at {differ} of {of} points (a code branch goes the other way there): not searched")
        }
        Searched::Message(m) => m.clone(),
    }
}

/// Why a comparison departs, could not be compared, or what a check found, in a sentence.
pub fn reason(r: &Reason) -> String {
    match r {
        Reason::Message(m) => m.clone(),
        Reason::EngineFailed { time, message } => format!("engine failed at t = {time:.6} s: {message}"),
        Reason::RungEngineFailed { eps, time, message } => format!("amplitude rung eps = {eps}: engine failed at t = {time:.6} s: {message}"),
        Reason::OperatingPoint(e) => format!("amplitude ladder: the engine at the operating point: {e}"),
        Reason::NoLadder => "a declared approximation without an amplitude ladder".into(),
        Reason::Unevaluable { time, at, non_finite, message } => {
            let at: Vec<String> = at.iter().map(|(k, v)| format!(", {k} = {v:.6}")).collect();
            let problem = match non_finite {
                Some(name) => format!("non-finite value of {name}"),
                None => message.clone(),
            };
            format!("stage cannot be evaluated at t = {time:.6}{}: {problem}", at.concat())
        }
        Reason::HandReferenceFailed { time, message } => format!("the hand reference failed at t = {time:.6} s: {message}"),
        Reason::Residual { component, max_abs, max_rel, scale, tolerance, samples } => format!(
            "{component}: residual {max_abs:.3e} ({max_rel:.2e} of the engine's {scale:.3e}) > tolerance {tolerance:.3e} at {samples} sampled states"
        ),
        Reason::HandBlewUp { time, message } => format!("hand side blew up at t = {time:.6} s: {message}"),
        Reason::Violation { max_abs, tolerance: Some(t) } => format!("constraint violation {max_abs:.3e} > tolerance {t:.3e}"),
        Reason::Violation { tolerance: None, .. } => {
            "the model reports a constraint violation but the data file gives no `violation` tolerance".into()
        }
        Reason::EventTime { name, hand, engine, difference, tolerance } => {
            format!("event \"{name}\": hand t = {hand:?}, engine t = {engine:?}, difference {difference:?} s > tolerance {tolerance:?} s")
        }
        Reason::Trajectory { component, max_abs, tolerance, first } => format!(
            "{component}: max error {max_abs:.3e} > tolerance {tolerance:.3e}, first exceeded at t = {:.6} s",
            first.unwrap_or(f64::NAN)
        ),
        Reason::StopsDiffer { hand, engine } => format!("stop events differ: hand {hand:?}, engine {engine:?}"),
        Reason::EnergyDrift { rel } => format!("energy drift {rel:.3e} of its scale"),
        Reason::NoInvariantTolerance { name } => format!("the data file gives no tolerance for invariant `{name}`"),
        Reason::InvariantDrift { name, engine_rel, hand_rel, tolerance } => format!(
            "{name} drift: engine {engine_rel:.3e}, hand {} of its size > tolerance {tolerance:.3e}",
            hand_rel.map(|h| format!("{h:.3e}")).unwrap_or_else(|| "n/a".into())
        ),
        Reason::Quantity { component, max_abs, max_rel, scale, tolerance, points } => format!(
            "{component}: printed minus engine {max_abs:.3e} ({max_rel:.2e} of the engine's {scale:.3e}) > tolerance {tolerance:.3e} over {points} points"
        ),
        Reason::ReferenceFailed { message, time } => format!("the reference could not be integrated: {message} at t = {time:.6} s"),
        Reason::RungIncomplete => "a rung did not complete".into(),
        Reason::RoundOffFloor { floor, floored, rungs } => {
            format!("errors at the round-off floor ({floor:e}) on {floored} of {rungs} rungs; no order fitted")
        }
        Reason::Order { order, least, converges } => {
            // Settled slopes of a plateau lie within the ladder's SETTLE of 0; an order clearly
            // above that, below the least, is the engine converging slowly (its integrator, a
            // constraint's softness), not a stage it misses.
            let what = match (*converges, *order >= 2.0 * crate::checks::ladder::SETTLE) {
                (true, _) => "converges",
                (false, true) => "the engine converges to this stage, but slower than its integrator's order: an engine-side error of order (its integrator, a constraint's softness)",
                (false, false) => "plateau: the engine does not converge to this stage",
            };
            // A plateau fitted a hair below zero reads 0.00, as the plot's title does.
            let shown = match format!("{order:.2}") {
                z if z == "-0.00" => "0.00".to_string(),
                x => x,
            };
            format!("fitted order {shown} (least {least}): {what}")
        }
        Reason::NotAsymptotic { slopes, least } => format!(
            "local slopes {} still climb below the least order {least} at the ladder's last rung: not yet in its asymptotic range",
            slopes.iter().map(|s| format!("{s:.2}")).collect::<Vec<_>>().join(" ")
        ),
        Reason::PenaltyIncomplete => "a penalty rung did not complete".into(),
        Reason::PenaltyNoOrder => "no order could be fitted (fewer than two nonzero distances)".into(),
        Reason::PenaltyOrder { order, params, least, pass: true } => {
            format!("distance to the stage shrinks at order {order:.3} in 1/{} (least {least})", params.join(","))
        }
        Reason::PenaltyOrder { order, params, least, pass: false } => {
            format!("penalty plateau: order {order:.3} in 1/{} (least {least}): the penalty limit is not this stage", params.join(","))
        }
        Reason::L5(notes) => notes.iter().map(l5_note).collect::<Vec<_>>().join("; "),
        Reason::Amplitude { error, approximation, order, margin, l1, l2, pass } => {
            let note = format!(
                "amplitude ladder ({approximation}, predicted order {order} - {margin}): L1 {}; L2 {}: {}",
                ladder_words(l1),
                ladder_words(l2),
                match (*pass, l1.unresolved || l2.unresolved) {
                    (true, _) => "approximates",
                    (false, true) => "not yet in its asymptotic range at the ladder's last rung: its local slopes still climb",
                    (false, false) => "does not shrink as its order predicts",
                }
            );
            // A stage that cannot be evaluated says so first: that is no approximation's doing.
            match error {
                Some(e) => format!("{}; {note}", reason(e)),
                None => note,
            }
        }
    }
}

fn l5_note(n: &L5Note) -> String {
    match n {
        L5Note::NotLinearised(e) => format!("the stage cannot be linearised at the operating point: {e}"),
        L5Note::TransitionFailed(e) => format!("mjd_transitionFD failed: {e}"),
        L5Note::Eigenvalue { hand, engine, rel, tolerance } => format!(
            "eigenvalue {:.6}{:+.6}i of the stage against the engine's {:.6}{:+.6}i: {rel:.3e} > {tolerance:.1e}",
            hand[0], hand[1], engine[0], engine[1]
        ),
        L5Note::OtherSign => "the largest real part has the other sign in the engine".into(),
        L5Note::Growth { component, engine_rate, expected, rel, tolerance } => {
            format!("growth rate of {component} on the engine run {engine_rate:.6} against {expected:.6}: {rel:.3e} > {tolerance:.1e}")
        }
        L5Note::Matched { n, max_re } => {
            format!("{n} eigenvalue(s) matched, largest real part {}", max_re.map(|x| format!("{x:.6}")).unwrap_or_else(|| "-".into()))
        }
    }
}

/// One amplitude-ladder measure's rungs: "2.1e-1 5.4e-2 ... at eps 1..1/8, order 2.01".
fn ladder_words(l: &LadderWords) -> String {
    let figures: Vec<String> = l.figures.iter().map(|(v, within)| format!("{v:.2e}{}", if *within { "*" } else { "" })).collect();
    let order_words = match l.order {
        Some(o) => format!("order {o:.2}"),
        None if l.within => "within the exact tolerance (*) from the second rung on".to_string(),
        None => "no order".to_string(),
    };
    let smallest = l.smallest.map(|(v, allowed)| format!(", smallest rung {v:.2e} > {allowed:.2e} allowed")).unwrap_or_default();
    let slopes = match l.slopes.len() >= 2 {
        true => format!(", local slopes {}", l.slopes.iter().map(|s| format!("{s:.2}")).collect::<Vec<_>>().join(" ")),
        false => String::new(),
    };
    let last = 1u64 << l.figures.len().saturating_sub(1);
    format!("{} at eps 1..1/{last}, {order_words}{slopes}{smallest}", figures.join(" "))
}

/// A long term and its replacement as the sentence shows them: what differs, with a little of
/// what is common around it (`...sin(x1)/(M...` -> `...sin(x2)/(M...`); `summary.json` has both whole.
fn elide_pair(a: &str, b: &str) -> (String, String) {
    const LONG: usize = 90;
    const CONTEXT: usize = 24;
    if a.chars().count() <= LONG && b.chars().count() <= LONG {
        return (a.to_string(), b.to_string());
    }
    let (ac, bc): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    let pre = ac.iter().zip(&bc).take_while(|(x, y)| x == y).count();
    let max_suf = ac.len().min(bc.len()) - pre;
    let suf = ac.iter().rev().zip(bc.iter().rev()).take(max_suf).take_while(|(x, y)| x == y).count();
    let cut = |c: &[char]| {
        let from = pre.saturating_sub(CONTEXT);
        let to = (c.len() - suf + CONTEXT).min(c.len());
        let mid: String = c[from..to].iter().collect();
        let mid = if mid.chars().count() > 2 * LONG { format!("{}...", mid.chars().take(2 * LONG).collect::<String>()) } else { mid };
        format!("{}{mid}{}", if from > 0 { "..." } else { "" }, if to < c.len() { "..." } else { "" })
    };
    (cut(&ac), cut(&bc))
}

/// The accuracy at the run's own amplitude, in words: "L1 3.2e-1, L2 1.1e-2 of the deviation
/// at th up to 0.035 rad".
pub fn accuracy(a: &AmplitudeL) -> String {
    let Some(r) = a.rungs.first() else { return String::new() };
    let amp: Vec<String> = a.amplitude.iter().take(2).map(|(n, v, u)| format!("{n} up to {} {u}", sig(*v))).collect();
    format!("error {} (L1), {} (L2) of the deviation at the run's amplitude ({})", pct(r.l1_rel), pct(r.l2_rel), amp.join(", "))
}

/// A relative figure as a percentage with two significant digits.
fn pct(x: f64) -> String {
    if !x.is_finite() {
        return "inf".into();
    }
    format!("{} %", sig(100.0 * x))
}

fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let d = (1 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.d$}")
}

/// A figure in scientific notation with two significant digits and a two-digit exponent
/// (`1.9e-09`, `4.3e+01`), as the tables show it.
pub fn sci(x: f64) -> String {
    if x.is_nan() {
        return "NaN".into();
    }
    let t = format!("{x:.1e}");
    let Some(k) = t.find('e') else { return t };
    let (m, e) = (&t[..k], &t[k + 1..]);
    let (sign, digits) = match e.strip_prefix('-') {
        Some(d) => ("-", d),
        None => ("+", e),
    };
    format!("{m}e{sign}{digits:0>2}")
}

/// Where a departure is: "run run_a, L1, `th''`".
pub fn departure_at(d: &Departure) -> String {
    let mut o = format!("run {}, {}", d.run, d.level.unwrap_or(Level::L0).name());
    if let Some(c) = &d.component {
        let _ = write!(o, ", `{c}`");
    }
    o
}

/// The count line: "12 agree, 3 approximate, 5 disagree, 0 not comparable".
pub fn counts(c: &Counts) -> String {
    format!(
        "{} agree, {} approximate, {} disagree, {} not comparable{}",
        c.agrees,
        c.approximates,
        c.disagrees,
        c.not_comparable,
        unresolved(c)
    )
}

/// ", 2 unresolved" where a ladder left results unresolved; nothing otherwise.
pub fn unresolved(c: &Counts) -> String {
    match c.unresolved {
        0 => String::new(),
        n => format!(", {n} unresolved"),
    }
}

/// A sentence without its markdown: code spans' backticks dropped (JUnit messages and
/// properties are plain text, shown as they are by CI viewers).
pub fn plain(s: &str) -> String {
    s.replace('`', "")
}

/// One (system, stage, run) as the terminal prints it while the run goes on.
pub fn progress_line(system: &str, r: &ResultRow) -> String {
    format!(
        "{:<28} {:<22} {:<6} {:<14} {}",
        system,
        r.stage,
        r.run,
        r.verdict.word(),
        r.level.map(|l| format!("{} {}", l.name(), r.component.clone().unwrap_or_default())).unwrap_or_default()
    )
}

/// The terminal's closing lines: each system's stage chain with its first departing stage (the
/// first that introduces a departure) and that stage's diagnosis, each other disagreeing stage's
/// attribution (and diagnosis where it introduces), then the counts.
pub fn console(s: &Summary) -> Vec<String> {
    let mut out = vec![String::new()];
    for sys in &s.systems {
        // A system stopped by an input error has no results: its stages were not compared at
        // all, which the chain's `[not_comparable]` would misstate.
        if !s.results.iter().any(|r| r.system == sys.system) && s.errors.iter().any(|e| e.system == sys.system) {
            out.push(format!("{}: not validated (input error, see above)", sys.system));
            continue;
        }
        let chain: Vec<String> = sys.chain.iter().map(|c| format!("{} [{}]", c.stage, c.verdict.word())).collect();
        out.push(format!("{}: {}", sys.system, chain.join(" -> ")));
        let all_agree = !sys.chain.is_empty() && sys.chain.iter().all(|c| c.verdict.holds());
        match &sys.first_departing {
            None if !all_agree => out.push("  not every stage could be compared (see the errors and reasons)".into()),
            Some(dep) => {
                out.push(format!(
                    "  first departing stage: {} (run {}, {:?}, {})",
                    dep.stage,
                    dep.run,
                    dep.level.unwrap_or(Level::L0),
                    dep.component.clone().unwrap_or_default()
                ));
                if let Some(d) = sys.chain.iter().find(|c| c.stage == dep.stage).and_then(|c| c.diagnosis.as_ref()) {
                    out.push(format!("  diagnosis: {}", plain(&sentence(d))));
                }
                // Every other disagreeing stage: the departure it carries, or the one it
                // introduces with its diagnosis.
                for c in sys.chain.iter().filter(|c| c.stage != dep.stage) {
                    if let Some(n) = (c.verdict == Verdict::Disagrees).then(|| chain_note(c)).flatten() {
                        out.push(format!("  {}: {}", c.stage, plain(&n)));
                    }
                }
            }
            None if sys.chain.iter().all(|c| c.verdict == Verdict::Agrees) => out.push("  every stage agrees".into()),
            None => out.push("  every stage agrees or approximates".into()),
        }
    }
    let c = &s.counts;
    let systems = if c.not_validated == 1 { "system" } else { "systems" };
    out.push(format!(
        "{}; {} {systems} not validated; {} input errors; {:.1} s",
        counts(c),
        c.not_validated,
        s.errors.len(),
        s.wall_seconds
    ));
    out
}

/// The anchor of a comparison: `cmp-<system>-<stage>-<run>`, each part with every byte outside
/// `[A-Za-z0-9._]` written `~hh`, so distinct comparisons get distinct ids that need no URL escaping.
pub fn anchor(system: &str, stage: &str, run: &str) -> String {
    let mut o = String::from("cmp");
    for part in [system, stage, run] {
        o.push('-');
        for b in part.bytes() {
            if b.is_ascii_alphanumeric() || b == b'.' || b == b'_' {
                o.push(b as char);
            } else {
                let _ = write!(o, "~{b:02x}");
            }
        }
    }
    o
}

/// A system's page, relative to the report folder.
pub fn system_page(system: &str) -> String {
    format!("systems/{system}.html")
}

/// A fitted order with two decimals (`-0.00` read as `0.00`).
pub fn order(p: f64) -> String {
    let s = format!("{p:.2}");
    if s == "-0.00" {
        "0.00".into()
    } else {
        s
    }
}

/// L3's order as a table cell: `-` where L3 did not run, `floor` where every rung was at the
/// rounding floor. A declared approximation's L3 order measures its neglected terms, not the
/// engine's convergence (the amplitude ladder judges it), so it is not shown as an order.
pub fn l3_order(r: &ResultRow) -> String {
    match &r.l3 {
        None => "-".into(),
        Some(_) if r.amplitude.is_some() => "n/a (approximation)".into(),
        Some(l) => l.order.map(order).unwrap_or_else(|| "floor".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_order_below_the_least_is_a_plateau_near_zero_and_the_engines_above_it() {
        let r = |order: f64| reason(&Reason::Order { order, least: 3.5, converges: false });
        assert!(r(-0.001).contains("plateau") && r(-0.001).contains("0.00"), "{}", r(-0.001));
        assert!(r(1.0).contains("engine-side error of order") && !r(1.0).contains("plateau"), "{}", r(1.0));
        let s = reason(&Reason::NotAsymptotic { slopes: vec![0.7, 1.4], least: 1.5 });
        assert!(s.contains("0.70 1.40") && s.contains("not yet in its asymptotic range"), "{s}");
    }
}
