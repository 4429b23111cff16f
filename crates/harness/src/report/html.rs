//! `index.html`: the report for people, one self-contained page (no network, no external CSS,
//! script or font; it opens from disk).
//!
//! The page: the stage chains of each system in derivation order with the first departing stage
//! marked, the summary table (one row per (system, stage, run), each linked to its comparison), and
//! per comparison its L1 residual table, an L2 figure (per signal: both sides over time, and the
//! error |hand - engine| on a log axis with the tolerance drawn) and an L3 figure (the engine's error
//! against the stage's reference over the timestep ladder, log-log, with the fitted order). L5
//! (eigenvalues) has no data in [`Summary`] yet, so nothing is drawn for it.
//!
//! Plotting: `plotters` with `default-features = false` and only `svg_backend` + `line_series`.
//! Without its `ttf` feature it pulls in no font-kit, so no fontconfig or freetype (nothing a fresh
//! Debian machine lacks): its SVG backend writes text as `<text>` elements that the browser sets
//! in its own sans-serif, and lays labels out with plotters' built-in width estimate. It escapes the
//! text it writes; everything else on the page goes through [`esc`].
//!
//! Size: every plotted series is cut to at most [`MAX_POINTS`] points (per time bucket its smallest
//! and largest value; for errors each bucket's largest, so the worst error is always drawn). The
//! output depends on the summary alone (no dates, no wall time): same summary, same bytes.

use crate::data::results::{
    AmplitudeL, InputError, Level, PrintedResult, ResultRow, RunInfo, Series, Summary, SystemSummary, Verdict, L1, L3, L5,
};
use crate::report::text::{accuracy, anchor, sentence, system_page};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::fmt::Write as _;

/// Most points drawn per plotted series.
/// 200: one per 3 pixels of a 640-pixel panel, with each bucket's extremes kept, so a peak
/// is never lost; 400 made the pages of the disagreeing comparisons 15 MB.
pub const MAX_POINTS: usize = 200;

const HAND: RGBColor = RGBColor(31, 90, 180);
const ENGINE: RGBColor = RGBColor(255, 158, 74);
const ERROR: RGBColor = RGBColor(84, 39, 143);
const TOL: RGBColor = RGBColor(214, 39, 40);
const FLOOR: RGBColor = RGBColor(130, 130, 130);
const REF: RGBColor = RGBColor(44, 160, 44);
const FONT: &str = "sans-serif";

type PlotResult = Result<(), Box<dyn std::error::Error>>;

/// HTML-escapes text for element content and attribute values.
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

fn row_anchor(r: &ResultRow) -> String {
    anchor(&r.system, &r.stage, &r.run)
}

fn sci(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2e}")
    } else if x.is_nan() {
        "NaN".into()
    } else {
        "inf".into()
    }
}

/// A fitted order, `-0.00` (a plateau fitted a hair below zero) shown as `0.00`.
fn order(p: f64) -> String {
    let s = format!("{p:.2}");
    if s == "-0.00" {
        "0.00".into()
    } else {
        s
    }
}

fn level_word(l: Option<Level>) -> String {
    l.map(|l| format!("{l:?}")).unwrap_or_else(|| "-".into())
}

fn verdict_class(v: Verdict) -> &'static str {
    match v {
        Verdict::Agrees => "agrees",
        Verdict::Disagrees => "disagrees",
        Verdict::NotComparable => "nc",
        Verdict::Approximates => "approx",
        Verdict::Unresolved => "unresolved",
    }
}

fn badge(v: Verdict) -> String {
    format!("<span class=\"v {}\">{}</span>", verdict_class(v), v.word())
}

/// Whether a comparison gets an L2 figure: a series of at least two points.
pub fn has_l2_plot(r: &ResultRow) -> bool {
    r.series.as_ref().is_some_and(|s| s.t.len() >= 2 && !s.names.is_empty())
}

/// Whether a comparison gets an L3 figure: at least one rung with a finite error.
pub fn has_l3_plot(r: &ResultRow) -> bool {
    r.l3.as_ref().is_some_and(|l| l.rungs.iter().any(|g| g.h > 0.0 && g.max_rel_error.is_finite()))
}

const STYLE: &str = r#"
body{font-family:sans-serif;margin:0 auto;max-width:1340px;padding:12px 24px;color:#222;line-height:1.4}
h1{font-size:1.6em;margin:.4em 0}h2{border-bottom:2px solid #ccc;margin-top:1.6em}
h3{margin:.3em 0}code{font-size:.95em}
a{color:#1f5ab4}
table{border-collapse:collapse;margin:.4em 0;font-size:.9em}
th,td{border:1px solid #ccc;padding:2px 7px;text-align:left;vertical-align:top}
th{background:#eee}td.num{text-align:right;font-family:monospace}
tr.disagrees td{background:#fdecec}tr.nc td{background:#fff6dd}tr.unresolved td{background:#eeeeee}
.v{display:inline-block;padding:0 6px;border-radius:4px;font-weight:bold;font-size:.9em}
.v.agrees{background:#d8f0d8;color:#185c18}.v.disagrees{background:#f8d0d0;color:#8b1010}.v.nc{background:#f5e3b0;color:#6b4b00}.v.approx{background:#d6e6f8;color:#17457a}.v.unresolved{background:#e4e4e4;color:#444}
ol.chain{list-style:none;padding:0;margin:.4em 0;display:flex;flex-wrap:wrap;align-items:center;gap:4px}
ol.chain li{display:flex;align-items:center}
ol.chain li+li::before{content:"\2192";margin:0 6px;color:#888;font-weight:bold}
.chip{border:2px solid #bbb;border-radius:6px;padding:3px 8px;background:#fafafa}
.chip.agrees{border-color:#6ab56a}.chip.disagrees{border-color:#d66}.chip.nc{border-color:#d9b44a}.chip.approx{border-color:#5a8fd0}.chip.unresolved{border-color:#999}
.chip.first{border-width:3px;border-color:#b00;background:#fff0f0}
ol.chain .kind{color:#666;font-size:.8em;margin-left:4px}ol.chain .runs{font-size:.8em;margin-left:4px}
.mark{color:#b00;font-weight:bold;font-size:.85em;margin-left:4px}
section.cmp{border:1px solid #ddd;border-radius:6px;padding:8px 14px;margin:14px 0}
section.cmp.disagrees{border-left:6px solid #d66}section.cmp.agrees{border-left:6px solid #6ab56a}section.cmp.nc{border-left:6px solid #d9b44a}section.cmp.approx{border-left:6px solid #5a8fd0}section.cmp.unresolved{border-left:6px solid #999}
.meta{color:#555;font-size:.88em;margin:.2em 0}.reason{font-family:monospace;font-size:.88em;background:#f6f6f6;padding:3px 6px}
.diag{font-size:.85em;color:#7a2e00;margin-left:10px}
figure{margin:6px 0}figcaption{font-size:.85em;color:#555}
svg{max-width:100%;height:auto;display:block}
svg text{font-family:sans-serif}svg line.m{stroke:#E1E1E1;stroke-width:1}
.figs{display:flex;flex-wrap:wrap;gap:12px;align-items:flex-start}
.top{font-size:.8em;float:right}
details.cmp{border:1px solid #ddd;border-radius:6px;padding:4px 14px;margin:8px 0}
details.cmp.disagrees{border-left:6px solid #d66}details.cmp.agrees{border-left:6px solid #6ab56a}details.cmp.nc{border-left:6px solid #d9b44a}details.cmp.approx{border-left:6px solid #5a8fd0}details.cmp.unresolved{border-left:6px solid #999}
details.cmp>summary{cursor:pointer;padding:4px 0}
svg.thumb{display:inline-block;vertical-align:middle;border:1px solid #ddd;margin-left:8px}
.changed{color:#b00;font-weight:bold}
form.filters{margin:.4em 0;font-size:.9em}form.filters label{margin-right:10px}
nav{font-size:.9em;margin:.4em 0}
"#;

/// The whole page. Deterministic: the same summary gives the same bytes (wall time is left out).
pub struct Html;

impl crate::report::render::Renderer for Html {
    fn files(&self, s: &Summary, _: &crate::report::render::Options) -> Vec<String> {
        std::iter::once("index.html".to_string()).chain(s.systems.iter().map(|x| system_page(&x.system))).collect()
    }
    fn render(&self, s: &Summary, _: &crate::report::render::Options, sink: &crate::report::render::Sink) -> std::io::Result<()> {
        use rayon::prelude::*;
        sink("index.html", index_html(s).as_bytes())?;
        s.systems.par_iter().try_for_each(|x| sink(&system_page(&x.system), system_html(s, &x.system).as_bytes()))
    }
}

/// The filter bar's script: rows and sections carry `data-verdict` and `data-changed`; the
/// boxes hide what is not wanted. Inline, so the page stays self-contained.
const SCRIPT: &str = r#"
function xvalFilter(){
  var want=[].slice.call(document.querySelectorAll('input[data-v]')).filter(function(c){return c.checked}).map(function(c){return c.getAttribute('data-v')});
  var ch=document.getElementById('only-changed');var only=ch&&ch.checked;
  [].forEach.call(document.querySelectorAll('[data-verdict]'),function(e){
    e.hidden=!(want.indexOf(e.getAttribute('data-verdict'))>=0&&(!only||e.getAttribute('data-changed')==='1'));
  });
}
"#;

fn head(o: &mut String, title: &str) {
    let _ = write!(
        o,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{STYLE}</style>\n<script>{SCRIPT}</script>\n</head>\n<body id=\"top\">\n",
        esc(title)
    );
}

/// The filter bar: one box per verdict, and "changed against the baseline" under `--baseline`.
fn filters(o: &mut String, s: &Summary) {
    o.push_str("<form class=\"filters\" onchange=\"xvalFilter()\">Show: ");
    for v in [Verdict::Agrees, Verdict::Approximates, Verdict::Disagrees, Verdict::NotComparable, Verdict::Unresolved] {
        let _ = write!(o, "<label><input type=\"checkbox\" data-v=\"{}\" checked> {}</label> ", verdict_class(v), v.word());
    }
    if s.baseline.is_some() {
        o.push_str("<label><input type=\"checkbox\" id=\"only-changed\"> only what changed against the baseline</label>");
    }
    o.push_str("</form>\n");
}

/// The overview: counts, the baseline line, the stage chains and the results table, each row
/// linked to its system page. No plot: the pages hold them. Deterministic: the same summary
/// gives the same bytes (wall time is left out).
pub fn index_html(s: &Summary) -> String {
    let mut o = String::with_capacity(1 << 20);
    let v = s.mujoco_version;
    let c = &s.counts;
    let (na, nx, nd, nn) = (c.agrees, c.approximates, c.disagrees, c.not_comparable);
    head(&mut o, "eme121-xval report");
    let _ = writeln!(o, "<h1>eme121-xval: course equations of motion against MuJoCo {}.{}.{}</h1>", v / 100, v / 10 % 10, v % 10);
    let _ = writeln!(
        o,
        "<p>{} comparisons (system, stage, run): <span class=\"v agrees\">{na} agree</span> <span class=\"v approx\">{nx} approximate</span> <span class=\"v disagrees\">{nd} disagree</span> <span class=\"v nc\">{nn} not comparable</span>{}; {} input(s) could not be validated. Schema {}.</p>",
        s.results.len(),
        match c.unresolved {
            0 => String::new(),
            n => format!(" <span class=\"v unresolved\">{n} unresolved</span>"),
        },
        s.errors.len(),
        s.schema_version
    );
    baseline_line(&mut o, s);
    o.push_str(
        "<p class=\"meta\">L1: acceleration residual at sampled states; L2: same-timestep RK4 trajectories (error against the tolerance); \
         L3: the engine over a timestep ladder against the stage's DOP853 reference (fitted order about 4 when both describe the same dynamics, \
         a plateau when not); L4: MuJoCo's energy along the stage's reference. The first level that fails decides the verdict. \
         Each system's page holds its comparisons and plots.</p>\n",
    );
    let printed = if s.printed.is_empty() && s.sweeps.is_empty() { "" } else { " · <a href=\"#printed\">Printed results</a>" };
    let _ = writeln!(
        o,
        "<nav><a href=\"#chains\">Stage chains</a> · <a href=\"#results\">Results</a>{printed} · systems: {}</nav>",
        s.systems
            .iter()
            .map(|x| format!("<a href=\"{}\">{}</a>", esc(&system_page(&x.system)), esc(&x.system)))
            .collect::<Vec<_>>()
            .join(" ")
    );
    chains(&mut o, &s.systems, None);
    o.push_str("<h2 id=\"results\">Results <a class=\"top\" href=\"#top\">back to top</a></h2>\n");
    filters(&mut o, s);
    table(&mut o, s.results.iter(), true);
    printed_results(&mut o, s);
    errors(&mut o, s.errors.iter());
    o.push_str("<p><a href=\"#top\">back to top</a></p>\n</body>\n</html>\n");
    o
}

fn baseline_line(o: &mut String, s: &Summary) {
    match &s.baseline {
        None => o.push_str("<p class=\"meta\">No baseline given: every disagreement is shown, known or not.</p>\n"),
        Some(b) if b.changes.is_empty() => {
            let _ = writeln!(
                o,
                "<p>Against the baseline <code>{}</code>: <b>no change</b>; every disagreement is one it expects.</p>",
                esc(&b.file)
            );
        }
        Some(b) => {
            let _ = writeln!(
                o,
                "<p>Against the baseline <code>{}</code>: <b class=\"changed\">{} change(s)</b>:</p>\n<ul>",
                esc(&b.file),
                b.changes.len()
            );
            for c in &b.changes {
                let _ = writeln!(o, "<li>{}</li>", esc(c));
            }
            o.push_str("</ul>\n");
        }
    }
}

fn errors<'a>(o: &mut String, errors: impl Iterator<Item = &'a InputError>) {
    let errors: Vec<&InputError> = errors.collect();
    if !errors.is_empty() {
        o.push_str(
            "<h2 id=\"errors\">Inputs that could not be validated</h2>\n<table><tr><th>system</th><th>file</th><th>problem</th></tr>\n",
        );
        for e in errors {
            let _ = writeln!(o, "<tr><td>{}</td><td><code>{}</code></td><td>{}</td></tr>", esc(&e.system), esc(&e.file), esc(&e.message));
        }
        o.push_str("</table>\n");
    }
}

/// A link to a comparison: on its system's page from the overview, on the page itself there.
fn href(system: &str, stage: &str, run: &str, page: Option<&str>) -> String {
    let a = anchor(system, stage, run);
    match page {
        Some(p) if p == system => format!("#{a}"),
        _ => format!("{}#{a}", system_page(system)),
    }
}

/// One system's page: its chain, its table, and every comparison, collapsed where it agrees
/// (with a thumbnail of its error against the tolerance) and open with full plots where not.
pub fn system_html(s: &Summary, system: &str) -> String {
    let mut o = String::with_capacity(1 << 20);
    let sys = s.systems.iter().find(|x| x.system == system).expect("a system of the summary");
    head(&mut o, &format!("eme121-xval: {system}"));
    let _ = writeln!(
        o,
        "<p><a href=\"../index.html\">&larr; all systems</a></p>\n<h1 id=\"{}\">{} <span class=\"meta\">{}</span></h1>",
        esc(system),
        esc(system),
        esc(&sys.title)
    );
    baseline_line(&mut o, s);
    chains(&mut o, std::slice::from_ref(sys), Some(system));
    let rows: Vec<&ResultRow> = s.results.iter().filter(|r| r.system == system).collect();
    o.push_str("<h2 id=\"results\">Results</h2>\n");
    filters(&mut o, s);
    table(&mut o, rows.iter().copied(), false);
    o.push_str("<h2 id=\"comparisons\">Comparisons</h2>\n");
    for r in &rows {
        let info = s.runs.iter().find(|i| i.system == r.system && i.run == r.run);
        comparison(&mut o, r, info);
    }
    errors(&mut o, s.errors.iter().filter(|e| e.system == system));
    o.push_str("<p><a href=\"#top\">back to top</a> · <a href=\"../index.html\">all systems</a></p>\n</body>\n</html>\n");
    o
}

/// The claim's measure on the hand side: each project stage's value (the suite's own
/// derivation), then the range over every stage that has one, as summary.md gives it.
fn hand_values(r: &PrintedResult) -> String {
    let unit = if r.unit.is_empty() { String::new() } else { format!(" {}", r.unit) };
    let vals: Vec<f64> = r.hand.iter().filter_map(|h| h.value).collect();
    if vals.is_empty() {
        return "none".into();
    }
    let mut parts: Vec<String> = r
        .hand
        .iter()
        .filter(|h| h.stage.starts_with("project"))
        .filter_map(|h| h.value.map(|v| format!("{}: {v:.6}{unit}", h.stage)))
        .collect();
    let (lo, hi) = vals.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(*v), h.max(*v)));
    parts.push(format!("all stages {lo:.6}..{hi:.6}{unit} ({} of {})", vals.len(), r.hand.len()));
    parts.join("; ")
}

/// The notes' printed results beside the suite's values, and the threshold sweeps (the same
/// rows as summary.md's sections), so the page answers "does the printed number hold?" too.
fn printed_results(o: &mut String, s: &Summary) {
    use crate::data::config::Printed;
    use crate::data::results::Status;
    if s.printed.is_empty() && s.sweeps.is_empty() {
        return;
    }
    o.push_str("<h2 id=\"printed\">Printed results beside the suite's</h2>\n");
    if !s.printed.is_empty() {
        o.push_str("<table><tr><th>system</th><th>what the notes print</th><th>seed lines</th><th>run</th><th>printed</th><th>suite</th><th>rel. difference</th><th>status</th><th>hand (stages)</th></tr>\n");
        for r in &s.printed {
            let printed = match &r.printed {
                Printed::Number(x) => format!("{x} {}", r.unit),
                Printed::Text(t) => format!("\u{201c}{t}\u{201d}"),
            };
            let suite = r.suite.map(|x| format!("{x:.6} {}", r.unit)).unwrap_or_else(|| "-".into());
            let rel = r.rel_diff.map(|x| format!("{:+.2}%", 100.0 * x)).unwrap_or_else(|| "-".into());
            let (class, status) = match r.status {
                Status::Reproduced => ("agrees", "reproduced"),
                Status::NotReproduced => ("disagrees", "not reproduced"),
                Status::Measured => ("nc", "measured"),
            };
            let _ = writeln!(
                o,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td><span class=\"v {class}\">{status}</span></td><td>{}</td></tr>",
                esc(&r.system),
                esc(&r.quantity),
                esc(&r.seed_lines),
                esc(&r.run),
                esc(&printed),
                esc(&suite),
                rel,
                esc(&hand_values(r))
            );
        }
        o.push_str("</table>\n");
    }
    if !s.sweeps.is_empty() {
        o.push_str("<h3>Threshold sweeps</h3>\n<table><tr><th>system</th><th>sweep</th><th>stage</th><th>hand threshold</th><th>engine threshold</th><th>printed</th><th>result</th></tr>\n");
        for w in &s.sweeps {
            let side = |name: &str| {
                w.thresholds
                    .iter()
                    .filter(|t| t.side == name)
                    .map(|t| format!("{} = {:.9} {}", w.param, t.value, w.unit))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let printed = w.printed.as_ref().map(|p| format!("{} {}", p.value, w.unit)).unwrap_or_else(|| w.claim.clone());
            // pass: hand and engine signs agree at every point and each threshold matches a printed value.
            let (class, verdict) = if w.pass { ("agrees", "agrees") } else { ("disagrees", "differs") };
            let _ = writeln!(
                o,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td><span class=\"v {class}\">{verdict}</span></td></tr>",
                esc(&w.system),
                esc(&w.name),
                esc(&w.stage),
                esc(&side("hand")),
                esc(&side("engine")),
                esc(&printed),
            );
        }
        o.push_str("</table>\n");
    }
}

fn chains(o: &mut String, systems: &[SystemSummary], page: Option<&str>) {
    o.push_str("<h2 id=\"chains\">Stage chains (derivation order)</h2>\n");
    for sys in systems {
        let anchor = |stage: &str, run: &str| href(&sys.system, stage, run, page);
        let _ = writeln!(
            o,
            "<h3 id=\"sys-{}\"><a href=\"{}\">{}</a> <span class=\"meta\">{}</span></h3>",
            esc(&sys.system),
            if page.is_some() { "#top".to_string() } else { esc(&system_page(&sys.system)) },
            esc(&sys.system),
            esc(&sys.title)
        );
        match &sys.first_departing {
            Some(d) => {
                let _ = writeln!(
                    o,
                    "<p>First departing stage: <a href=\"{}\"><b><code>{}</code></b></a> (run {}, {}, component <code>{}</code>).</p>",
                    anchor(&d.stage, &d.run),
                    esc(&d.stage),
                    esc(&d.run),
                    level_word(d.level),
                    esc(d.component.as_deref().unwrap_or("-"))
                );
            }
            None => o.push_str("<p>No stage departs from the engine.</p>\n"),
        }
        o.push_str("<ol class=\"chain\">\n");
        for c in &sys.chain {
            let first = sys.first_departing.as_ref().is_some_and(|d| d.stage == c.stage);
            // Every stage has its anchor (`stage-<system>-<stage>`, on the overview and its page).
            let _ = write!(
                o,
                "<li id=\"{}\"><span class=\"chip {}{}\">",
                crate::report::text::anchor(&sys.system, &c.stage, "").replacen("cmp-", "stage-", 1).trim_end_matches('-'),
                verdict_class(c.verdict),
                if first { " first" } else { "" }
            );
            match c.runs.first() {
                Some((run, _)) => {
                    let _ = write!(o, "<a href=\"{}\"><code>{}</code></a>", anchor(&c.stage, run), esc(&c.stage));
                }
                None => {
                    let _ = write!(o, "<code>{}</code>", esc(&c.stage));
                }
            }
            if let Some(kind) = c.kind {
                let _ = write!(o, "<span class=\"kind\">{kind:?}</span>");
            }
            let _ = write!(o, " {}", badge(c.verdict));
            if first {
                o.push_str("<span class=\"mark\">&#9664; first departs</span>");
            }
            o.push_str("<span class=\"runs\">");
            for (run, v) in &c.runs {
                let sym = match v {
                    Verdict::Agrees => "&#10003;",
                    Verdict::Disagrees => "&#10007;",
                    Verdict::NotComparable => "?",
                    Verdict::Approximates => "&#8776;",
                    Verdict::Unresolved => "~",
                };
                let _ = write!(
                    o,
                    " <a href=\"{}\" title=\"{}: {}\">{}&nbsp;{sym}</a>",
                    anchor(&c.stage, run),
                    esc(run),
                    Verdict::word(*v),
                    esc(run)
                );
            }
            o.push_str("</span></span>");
            // Beside the chain: what is wrong with the stage.
            if let Some(n) = (c.verdict == Verdict::Disagrees).then(|| crate::report::text::chain_note(c)).flatten() {
                let _ = write!(o, "<div class=\"diag\">{}</div>", code_spans(&n));
            }
            o.push_str("</li>\n");
        }
        o.push_str("</ol>\n");
    }
}

fn table<'a>(o: &mut String, rows: impl Iterator<Item = &'a ResultRow>, overview: bool) {
    o.push_str("<table class=\"results\">\n<tr><th>system</th><th>stage</th><th>run</th><th>verdict</th><th>first failing level</th><th>component</th><th>L1 rel</th><th>L2 rel</th><th>L3 order</th><th>L4 drift</th></tr>\n");
    for r in rows {
        let l2 = r.l2.as_ref().map(|l| l.components.iter().map(|c| c.max_rel).fold(0.0, f64::max));
        let link = href(&r.system, &r.stage, &r.run, if overview { None } else { Some(&r.system) });
        let _ = writeln!(
            o,
            "<tr class=\"{}\" data-verdict=\"{}\" data-changed=\"{}\"><td>{}</td><td><a href=\"{link}\"><code>{}</code></a></td><td><a href=\"{link}\">{}</a></td><td>{}{}</td><td>{}</td><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td></tr>",
            verdict_class(r.verdict),
            verdict_class(r.verdict),
            if r.changed() { 1 } else { 0 },
            esc(&r.system),
            esc(&r.stage),
            esc(&r.run),
            badge(r.verdict),
            if r.changed() { " <span class=\"changed\">changed</span>" } else { "" },
            level_word(r.level),
            r.component.as_deref().map(|c| format!("<code>{}</code>", esc(c))).unwrap_or_else(|| "-".into()),
            r.l1.as_ref().map(|l| sci(l.max_rel())).unwrap_or_else(|| "-".into()),
            l2.map(sci).unwrap_or_else(|| "-".into()),
            crate::report::text::l3_order(r),
            r.l4.as_ref().map(|l| sci(l.rel)).unwrap_or_else(|| "-".into()),
        );
    }
    o.push_str("</table>\n");
}

fn comparison(o: &mut String, r: &ResultRow, info: Option<&RunInfo>) {
    let full = !r.verdict.holds() || r.changed();
    let _ = writeln!(
        o,
        "<details class=\"cmp {}\" id=\"{}\" data-verdict=\"{}\" data-changed=\"{}\"{}>",
        verdict_class(r.verdict),
        row_anchor(r),
        verdict_class(r.verdict),
        if r.changed() { 1 } else { 0 },
        if full { " open" } else { "" }
    );
    let _ = writeln!(
        o,
        "<summary><code>{}</code> / {} {}{}{} <a class=\"top\" href=\"#top\">back to top</a></summary>",
        esc(&r.stage),
        esc(&r.run),
        badge(r.verdict),
        r.level.map(|l| format!(" {l:?} <code>{}</code>", esc(r.component.as_deref().unwrap_or("-")))).unwrap_or_default(),
        if full { String::new() } else { thumbnail(r) }
    );
    if let Some(b) = &r.baseline {
        match (&b.expected, b.changes.is_empty()) {
            (Some(e), true) => {
                let _ = writeln!(o, "<p class=\"meta\">As the baseline expects: {}.</p>", esc(e));
            }
            (_, false) => {
                let _ = writeln!(o, "<p class=\"changed\">Changed against the baseline: {}</p>", esc(&b.changes.join("; ")));
            }
            (None, true) => {}
        }
    }
    let _ = write!(
        o,
        "<p class=\"meta\">{:?} stage, form {}, seed lines {}; parameters {}",
        r.kind,
        esc(&r.form),
        esc(&r.seed_lines),
        esc(&r.params)
    );
    if let Some(i) = info {
        let _ = write!(o, "; horizon {} s, timestep {} s; source: {}", i.horizon, i.timestep, esc(&i.source));
    }
    let _ = writeln!(o, "; {} engine steps.</p>", r.engine_steps);
    if !r.verdict.holds() {
        let _ = writeln!(
            o,
            "<p>First failing level <b>{}</b>, component <b><code>{}</code></b>.</p>",
            level_word(r.level),
            esc(r.component.as_deref().unwrap_or("-"))
        );
    }
    if let Some(reason) = &r.reason {
        let _ = writeln!(o, "<p class=\"reason\">{}</p>", esc(&crate::report::text::reason(reason)));
    }
    if let Some(a) = &r.amplitude {
        amplitude_table(o, a);
    }
    if let Some(a) = &r.attribution {
        let _ = writeln!(o, "<p class=\"diag\"><b>Along the derivation</b>: {}</p>", code_spans(&crate::report::text::attribution(a)));
    }
    if let Some(d) = &r.diagnosis {
        diagnosis_block(o, d);
    }
    if let Some(l1) = &r.l1 {
        l1_table(o, l1);
    }
    if let Some(l2) = &r.l2 {
        let _ = write!(
            o,
            "<p class=\"meta\"><b>L2</b> {}: timestep {} s, {} grid points",
            if l2.pass { "passes" } else { "fails" },
            l2.timestep,
            l2.points
        );
        if let Some((t, e)) = &l2.hand_stop {
            let _ = write!(o, "; hand side stopped at t = {t:.6} s ({})", esc(e));
        }
        if let Some((t, e)) = &l2.engine_stop {
            let _ = write!(o, "; engine stopped at t = {t:.6} s ({})", esc(e));
        }
        for f in [&l2.hand_failure, &l2.engine_failure].into_iter().flatten() {
            let _ = write!(o, "; {:?} side failed at t = {:.6} s: {}", f.side, f.time, esc(&f.message));
        }
        o.push_str(".</p>\n");
    }
    o.push_str("<div class=\"figs\">\n");
    if full && has_l2_plot(r) {
        let series = r.series.as_ref().expect("checked");
        let fails: Vec<bool> = series
            .names
            .iter()
            .map(|n| r.l2.as_ref().and_then(|l| l.components.iter().find(|c| &c.component == n)).is_some_and(|c| !c.pass))
            .collect();
        let firsts: Vec<Option<f64>> = series
            .names
            .iter()
            .map(|n| r.l2.as_ref().and_then(|l| l.components.iter().find(|c| &c.component == n)).and_then(|c| c.first_exceedance))
            .collect();
        figure(
            o,
            "l2",
            l2_svg(series, &fails, &firsts),
            "L2: each signal from both sides over time (left), and |hand - engine| on a log axis with the tolerance (right; a vertical red line marks the first exceedance).",
        );
    }
    if full && has_l3_plot(r) {
        let l3 = r.l3.as_ref().expect("checked");
        let rungs: Vec<String> = l3.rungs.iter().map(|g| format!("h = {}: {}", g.h, sci(g.max_rel_error))).collect();
        figure(o, "l3", l3_svg(l3), &format!("L3: {}. Rungs: {}.", crate::report::text::reason(&l3.note), rungs.join(", ")));
    } else if let Some(l3) = &r.l3 {
        let _ = writeln!(o, "<p class=\"meta\"><b>L3</b>: {} (nothing to plot).</p>", esc(&crate::report::text::reason(&l3.note)));
    }
    if let Some(l5) = r.l5.as_ref().filter(|_| full) {
        let caption = format!(
            "L5 ({}): eigenvalues in the complex plane, real axis as sign(re) log10(1 + |re|). Stage: {}; engine (mjd_transitionFD, ln(lambda_d)/h): {}. {}",
            if l5.pass { "passes" } else { "fails" },
            l5.hand.iter().map(|e| format!("{:.7}{:+.4}i", e[0], e[1])).collect::<Vec<_>>().join(", "),
            l5.engine.eigenvalues.iter().map(|e| format!("{:.7}{:+.4}i", e[0], e[1])).collect::<Vec<_>>().join(", "),
            crate::report::text::reason(&l5.note)
        );
        figure(o, "l5", l5_svg(l5), &caption);
    }
    if let Some(p) = &r.penalty {
        let rungs: Vec<String> = p.rungs.iter().map(|g| format!("{:.0e}: {}", g.value, sci(g.max_rel_error))).collect();
        let _ = writeln!(
            o,
            "<p class=\"meta\"><b>Penalty ladder</b> in {}: {}. Distance per rung: {}. Least order {}: {}</p>",
            esc(&p.params.join(", ")),
            esc(&crate::report::text::reason(&p.note)),
            esc(&rungs.join(", ")),
            p.min_order,
            esc(&p.prediction)
        );
    }
    o.push_str("</div>\n");
    if let Some(l4) = &r.l4 {
        let _ = writeln!(
            o,
            "<p class=\"meta\"><b>L4</b> {}: energy drift {} of the energy scale {} (tolerance {}){}.</p>",
            if l4.pass { "passes" } else { "fails" },
            sci(l4.rel),
            sci(l4.scale),
            sci(l4.tolerance),
            l4.error.as_deref().map(|e| format!(": {}", esc(e))).unwrap_or_default()
        );
    }
    o.push_str("</details>\n");
}

/// An agreeing comparison's thumbnail: the largest error over tolerance among its signals, in
/// 48 time buckets, on a linear 0..1 axis (it agrees, so it stays below the line at 1). A few
/// hundred bytes, where full plots of the 500 agreeing comparisons were 30 MB.
fn thumbnail(r: &ResultRow) -> String {
    let Some(s) = r.series.as_ref().filter(|s| s.t.len() >= 2 && !s.names.is_empty()) else { return String::new() };
    let (m, n) = (s.names.len(), s.t.len());
    const B: usize = 48;
    let mut pts = String::new();
    for b in 0..B {
        let (lo, hi) = (b * n / B, ((b + 1) * n / B).max(b * n / B + 1).min(n));
        let mut u = 0.0f64;
        for k in lo..hi {
            for i in 0..m {
                let e = (s.hand[k * m + i] - s.engine[k * m + i]).abs() / s.tolerance.get(i).copied().unwrap_or(f64::INFINITY);
                u = if e.is_nan() { 1.0 } else { u.max(e) };
            }
        }
        let _ = write!(pts, "{},{:.0} ", 2 * b, 20.0 - 18.0 * u.min(1.0));
    }
    format!(
        " <svg class=\"thumb\" width=\"96\" height=\"22\" viewBox=\"0 0 96 22\" role=\"img\"><title>largest error over tolerance against time (0 to 1)</title><line x1=\"0\" y1=\"2\" x2=\"96\" y2=\"2\" stroke=\"#d62728\" stroke-width=\"0.5\"/><polyline fill=\"none\" stroke=\"#54278f\" points=\"{}\"/></svg>",
        pts.trim_end()
    )
}

fn figure(o: &mut String, kind: &str, svg: Result<String, String>, caption: &str) {
    match svg {
        Ok(svg) => {
            let _ = writeln!(o, "<figure class=\"plot\" data-plot=\"{kind}\">\n{svg}<figcaption>{}</figcaption></figure>", esc(caption));
        }
        Err(e) => {
            let _ = writeln!(o, "<p class=\"reason\">the {kind} plot could not be drawn: {}</p>", esc(&e));
        }
    }
}

/// The diagnosis of a disagreeing result: the sentence, every repair (simplest first), what the
/// list cannot tell apart, and where the residual lives.
fn diagnosis_block(o: &mut String, d: &crate::data::results::Diagnosis) {
    let _ = writeln!(o, "<p class=\"diag\"><b>Diagnosis</b>: {}</p>", code_spans(&sentence(d)));
    if d.repairs.len() > 1 {
        let _ = writeln!(
            o,
            "<table><tr><th>equation</th><th>edit</th><th>term</th><th>replacement</th><th>{} after</th><th>L2</th></tr>",
            esc(d.figure.as_deref().unwrap_or("L1"))
        );
        for r in d.repairs.iter().take(20) {
            let _ = writeln!(
                o,
                "<tr><td><code>{}</code></td><td>{}</td><td><code>{}</code></td><td><code>{}</code></td><td>{:.1e}</td><td>{}</td></tr>",
                esc(&r.component),
                esc(&r.edit),
                esc(&r.term),
                esc(&r.replacement),
                r.l1_after,
                esc(r.l2.as_deref().unwrap_or("not run"))
            );
        }
        o.push_str("</table>\n");
    }
    for a in &d.ambiguity {
        let _ = writeln!(o, "<p class=\"meta\">{}</p>", code_spans(&crate::report::text::ambiguity(a)));
    }
    if let (Some(r), false) = (&d.residual_region, d.repairs.is_empty()) {
        let _ = writeln!(o, "<p class=\"meta\">The residual lives {}.</p>", esc(&crate::report::text::region(r)));
    }
}

/// Escapes text and renders its `code` spans.
fn code_spans(s: &str) -> String {
    esc(s).split('`').enumerate().map(|(i, p)| if i % 2 == 1 { format!("<code>{p}</code>") } else { p.to_string() }).collect()
}

/// The amplitude ladder of a declared approximation: the rungs, the orders, the accuracy at the
/// run's amplitude.
fn amplitude_table(o: &mut String, a: &AmplitudeL) {
    let order = |v: Option<f64>| v.map(|v| format!("{v:.2}")).unwrap_or_else(|| "-".into());
    let _ = writeln!(
        o,
        "<p class=\"meta\"><b>Amplitude ladder</b> {}: {} (seed lines {}), predicted order {} (fitted orders must reach {}): L1 order {}, L2 order {}; {}. Scaled: {}. <i>{}</i></p>",
        match (a.pass, &a.note) {
            (true, _) => "passes",
            // Still climbing at its last rung: neither a pass nor a failure.
            (false, crate::data::results::Reason::Amplitude { l1, l2, .. }) if l1.unresolved || l2.unresolved => "is unresolved",
            _ => "fails",
        },
        esc(&a.approximation),
        esc(&a.seed_lines),
        a.predicted_order,
        a.predicted_order - a.margin,
        order(a.l1_order),
        order(a.l2_order),
        esc(&accuracy(a)),
        esc(&a.scaled),
        esc(&a.why)
    );
    o.push_str("<table class=\"amp\"><tr><th>eps</th><th>L1 rel</th><th>component</th><th>L2 rel</th><th>component</th></tr>\n");
    for g in &a.rungs {
        let cell = |v: f64, within: bool| format!("{}{}", sci(v), if within { " (exact)" } else { "" });
        let _ = writeln!(
            o,
            "<tr><td class=\"num\">{}</td><td class=\"num\">{}</td><td><code>{}</code></td><td class=\"num\">{}</td><td><code>{}</code></td></tr>",
            g.eps,
            cell(g.l1_rel, g.l1_within),
            esc(g.l1_component.as_deref().unwrap_or("-")),
            cell(g.l2_rel, g.l2_within),
            esc(g.l2_component.as_deref().unwrap_or("-"))
        );
    }
    o.push_str("</table>\n");
}

fn l1_table(o: &mut String, l1: &L1) {
    let _ = writeln!(
        o,
        "<p class=\"meta\"><b>L1</b> {}: acceleration residual at {} sampled states (seed {}){}.</p>",
        if l1.pass { "passes" } else { "fails" },
        l1.samples,
        l1.seed,
        l1.error.as_ref().map(|e| format!("; {}", esc(&crate::report::text::reason(e)))).unwrap_or_default()
    );
    if l1.components.is_empty() {
        return;
    }
    o.push_str("<table class=\"l1\"><tr><th>component</th><th>max |residual|</th><th>rms</th><th>engine scale</th><th>rel</th><th>tolerance</th><th>pass</th></tr>\n");
    for c in &l1.components {
        let _ = writeln!(
            o,
            "<tr class=\"{}\"><td><code>{}</code></td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td>{}</td></tr>",
            if c.pass { "agrees" } else { "disagrees" },
            esc(&c.component),
            sci(c.max_abs),
            sci(c.rms),
            sci(c.scale),
            sci(c.max_rel),
            sci(c.tolerance),
            if c.pass { "yes" } else { "<b>no</b>" }
        );
    }
    o.push_str("</table>\n");
}

// ---------------------------------------------------------------- downsampling

/// At most about `budget` indices of `v`: the first and last point and, per time bucket, the
/// smallest and largest finite value (and the first non-finite one, so a gap stays a gap).
pub fn envelope(v: &[f64], budget: usize) -> Vec<usize> {
    let n = v.len();
    if n <= budget.max(4) {
        return (0..n).collect();
    }
    let buckets = (budget / 2).saturating_sub(1).max(1);
    let mut idx = vec![0, n - 1];
    for b in 0..buckets {
        let (lo, hi) = (b * n / buckets, ((b + 1) * n / buckets).min(n));
        let (mut imin, mut imax, mut bad) = (None::<usize>, None::<usize>, None);
        for k in lo..hi {
            let x = v[k];
            if !x.is_finite() {
                bad.get_or_insert(k);
                continue;
            }
            if imin.is_none_or(|i| x < v[i]) {
                imin = Some(k);
            }
            if imax.is_none_or(|i| x > v[i]) {
                imax = Some(k);
            }
        }
        idx.extend(imin.into_iter().chain(imax).chain(bad));
    }
    idx.sort_unstable();
    idx.dedup();
    idx
}

/// At most about `budget` indices of `v`: the first and last point and each time bucket's largest
/// value (a non-finite value counts as the largest), so the largest error is always kept.
pub fn peaks(v: &[f64], budget: usize) -> Vec<usize> {
    let n = v.len();
    if n <= budget.max(4) {
        return (0..n).collect();
    }
    let buckets = budget.saturating_sub(2).max(1);
    let key = |x: f64| if x.is_nan() { f64::INFINITY } else { x };
    let mut idx = vec![0, n - 1];
    for b in 0..buckets {
        let (lo, hi) = (b * n / buckets, ((b + 1) * n / buckets).min(n));
        if let Some(k) = (lo..hi).max_by(|&i, &j| key(v[i]).total_cmp(&key(v[j])).then(j.cmp(&i))) {
            idx.push(k);
        }
    }
    idx.sort_unstable();
    idx.dedup();
    idx
}

// ---------------------------------------------------------------- plots

/// Tick labels: short, without trailing zeros; a value within a millionth of the axis span of zero
/// is zero (a tick at -5.6e-17 is a rounding of 0).
fn tick(v: f64, span: f64) -> String {
    if v == 0.0 || v.abs() < 1e-6 * span {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.1e}");
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

/// A tick of the eigenvalue plot's symlog axes: 0 where the value is a rounding of it, a short
/// decimal (up to 3 significant digits) in [0.01, 1e4), else a one-digit exponent (-1e3, not
/// -9.99e2).
fn sym_tick(v: f64) -> String {
    let a = v.abs();
    if a < 1e-9 {
        return "0".into();
    }
    if (1e-2..1e4).contains(&a) {
        let digits = (2 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.digits$}");
        let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
        return if s == "-0" { "0".into() } else { s };
    }
    format!("{v:.0e}")
}

fn log_tick(v: f64) -> String {
    format!("{v:.0e}")
}

/// A linear axis range that holds `vals` (and the engine's range, which a diverging hand side may
/// exceed by at most twice its span: the rest is clipped to the frame).
fn lin_range(engine: &[f64], hand: &[f64]) -> (f64, f64) {
    let fin = |v: &[f64]| v.iter().filter(|x| x.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| (l.min(x), h.max(x)));
    let (el, eh) = fin(engine);
    let (hl, hh) = fin(hand);
    let (mut lo, mut hi) = if el.is_finite() {
        let span = (eh - el).max(1e-12 * el.abs().max(eh.abs())).max(1e-300);
        (
            if hl.is_finite() { hl.max(el - 2.0 * span).min(el) } else { el },
            if hh.is_finite() { hh.min(eh + 2.0 * span).max(eh) } else { eh },
        )
    } else if hl.is_finite() {
        (hl, hh)
    } else {
        (-1.0, 1.0)
    };
    if !(hi - lo > 1e-12 * lo.abs().max(hi.abs())) {
        let pad = 0.1 * lo.abs().max(1e-9);
        lo -= pad;
        hi += pad;
    }
    let m = 0.05 * (hi - lo);
    (lo - m, hi + m)
}

/// A log axis range in whole decades holding the positive finite `vals`, at least two decades.
fn log_range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = vals.filter(|x| x.is_finite() && *x > 0.0).fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| (l.min(x), h.max(x)));
    if !lo.is_finite() {
        return (1e-16, 1.0);
    }
    let lo = lo.max(hi * 1e-15);
    let (mut a, mut b) = (lo.log10().floor(), hi.log10().ceil());
    if b - a < 2.0 {
        a = (b - 2.0).min(a);
    }
    if b <= a {
        b = a + 2.0;
    }
    (10f64.powf(a), 10f64.powf(b))
}

/// Polylines through the finite points, broken at non-finite ones, y clipped to `[lo, hi]`.
fn segments(pts: impl Iterator<Item = (f64, f64)>, lo: f64, hi: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out = vec![];
    let mut cur = vec![];
    for (x, y) in pts {
        if y.is_finite() && x.is_finite() {
            cur.push((x, y.clamp(lo, hi)));
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

const PANEL_W: u32 = 640;
const PANEL_H: u32 = 190;
const LEGEND_H: u32 = 30;

fn legend_entry(area: &DrawingArea<SVGBackend, Shift>, x: i32, color: RGBColor, width: u32, label: &str) -> PlotResult {
    area.draw(&PathElement::new(vec![(x, 15), (x + 28, 15)], color.stroke_width(width)))?;
    area.draw(&Text::new(label.to_string(), (x + 34, 9), (FONT, 14).into_font().color(&BLACK)))?;
    Ok(())
}

/// Shrinks plotters' SVG without changing what it draws (a fifth of the page): drops the default
/// `opacity="1"`, rounds font sizes to a tenth of a pixel, and drops the repeated and the exactly
/// collinear points of each polyline (plotters writes whole pixels, so long runs are straight).
fn compact(svg: String) -> String {
    // What every text and mesh line repeats goes to the page's style sheet (`svg text`,
    // `svg line.m`): about a fifth of a plot's bytes.
    let svg = svg
        .replace(" opacity=\"1\"", "")
        .replace(" font-family=\"sans-serif\"", "")
        .replace(" fill=\"#000000\">", ">")
        .replace("<line stroke=\"#E1E1E1\" stroke-width=\"1\" ", "<line class=\"m\" ")
        .replace(" text-anchor=\"start\"", "");
    let mut o = String::with_capacity(svg.len());
    let mut rest = svg.as_str();
    const POINTS: &str = " points=\"";
    const FONT_SIZE: &str = " font-size=\"";
    loop {
        let next = [POINTS, FONT_SIZE].into_iter().filter_map(|k| rest.find(k).map(|i| (i, k))).min();
        let Some((i, key)) = next else { break };
        let start = i + key.len();
        let Some(len) = rest[start..].find('"') else { break };
        o.push_str(&rest[..start]);
        let value = &rest[start..start + len];
        let done = if key == POINTS { simplify_points(value) } else { value.parse::<f64>().ok().map(|f| format!("{f:.1}")) };
        o.push_str(done.as_deref().unwrap_or(value));
        rest = &rest[start + len..];
    }
    o.push_str(rest);
    o
}

/// `x,y x,y ...` in whole pixels without repeated points and without the middle of three points
/// on one straight run; `None` if the list is not whole pixels.
fn simplify_points(v: &str) -> Option<String> {
    let mut out: Vec<(i64, i64)> = vec![];
    for p in v.split_whitespace() {
        let (x, y) = p.split_once(',')?;
        let p = (x.parse::<i64>().ok()?, y.parse::<i64>().ok()?);
        if out.last() == Some(&p) {
            continue;
        }
        if let [.., a, b] = out[..] {
            let (u, w) = ((b.0 - a.0, b.1 - a.1), (p.0 - b.0, p.1 - b.1));
            if u.0 * w.1 - u.1 * w.0 == 0 && u.0 * w.0 + u.1 * w.1 >= 0 {
                *out.last_mut().expect("two points") = p;
                continue;
            }
        }
        out.push(p);
    }
    let mut s = String::with_capacity(v.len());
    for (x, y) in out {
        let _ = write!(s, "{x},{y} ");
    }
    Some(s)
}

/// The L2 figure: one row per signal, both sides over time on the left, the error on the right.
fn l2_svg(s: &Series, fails: &[bool], firsts: &[Option<f64>]) -> Result<String, String> {
    let m = s.names.len();
    let n = s.t.len();
    let (w, h) = (2 * PANEL_W, LEGEND_H + m as u32 * PANEL_H);
    let mut buf = String::new();
    let res: PlotResult = (|| {
        let root = SVGBackend::with_string(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let (top, body) = root.split_vertically(LEGEND_H);
        legend_entry(&top, 70, ENGINE, 5, "engine (MuJoCo)")?;
        legend_entry(&top, 260, HAND, 2, "hand (printed stage)")?;
        legend_entry(&top, PANEL_W as i32 + 70, ERROR, 2, "|hand - engine|")?;
        legend_entry(&top, PANEL_W as i32 + 260, TOL, 2, "tolerance")?;
        let panels = body.split_evenly((m, 2));
        let (t0, t1) = (s.t[0], s.t[n - 1]);
        let t1 = if t1 > t0 { t1 } else { t0 + 1.0 };
        for i in 0..m {
            let hand: Vec<f64> = (0..n).map(|k| s.hand[k * m + i]).collect();
            let eng: Vec<f64> = (0..n).map(|k| s.engine[k * m + i]).collect();
            let err: Vec<f64> = hand.iter().zip(&eng).map(|(a, b)| (a - b).abs()).collect();
            let name = &s.names[i];
            let fail = fails.get(i).copied().unwrap_or(false);

            // Left: the signal from both sides.
            let (lo, hi) = lin_range(&eng, &hand);
            let clipped = hand.iter().any(|x| !(lo..=hi).contains(x));
            let cap = if clipped { format!("{name} (the hand side leaves the frame)") } else { name.to_string() };
            let mut c = ChartBuilder::on(&panels[2 * i])
                .margin_top(4)
                .margin_right(14)
                .caption(cap, (FONT, 15).into_font().color(&BLACK))
                .x_label_area_size(34)
                .y_label_area_size(66)
                .build_cartesian_2d(t0..t1, lo..hi)?;
            c.configure_mesh()
                .max_light_lines(0)
                .x_labels(8)
                .y_labels(5)
                .x_desc("t [s]")
                .y_desc(match s.units.get(i).filter(|u| !u.is_empty()) {
                    Some(u) => format!("{name} [{u}]"),
                    None => name.to_string(),
                })
                .x_label_formatter(&|v| tick(*v, t1 - t0))
                .y_label_formatter(&|v| tick(*v, hi - lo))
                .label_style((FONT, 12))
                .axis_desc_style((FONT, 13))
                .bold_line_style(RGBColor(225, 225, 225))
                .draw()?;
            for (side, color, width) in [(&eng, ENGINE, 5), (&hand, HAND, 2)] {
                let idx = envelope(side, MAX_POINTS);
                for seg in segments(idx.iter().map(|&k| (s.t[k], side[k])), lo, hi) {
                    c.draw_series(LineSeries::new(seg, color.stroke_width(width)))?;
                }
            }

            // Right: the error on a log axis, with the tolerance.
            let tol = s.tolerance.get(i).copied().unwrap_or(f64::NAN);
            let (elo, ehi) = log_range(err.iter().copied().chain([tol]));
            let cap = format!("|error| of {name}{}", if fail { ": exceeds the tolerance" } else { "" });
            let mut c = ChartBuilder::on(&panels[2 * i + 1])
                .margin_top(4)
                .margin_right(14)
                .caption(cap, (FONT, 15).into_font().color(if fail { &TOL } else { &BLACK }))
                .x_label_area_size(34)
                .y_label_area_size(66)
                .build_cartesian_2d(t0..t1, (elo..ehi).log_scale())?;
            c.configure_mesh()
                .max_light_lines(0)
                .x_labels(8)
                .y_labels(6)
                .x_desc("t [s]")
                .y_desc(match s.units.get(i).filter(|u| !u.is_empty()) {
                    Some(u) => format!("|hand - engine| [{u}]"),
                    None => "|hand - engine|".to_string(),
                })
                .x_label_formatter(&|v| tick(*v, t1 - t0))
                .y_label_formatter(&|v| log_tick(*v))
                .label_style((FONT, 12))
                .axis_desc_style((FONT, 13))
                .bold_line_style(RGBColor(225, 225, 225))
                .draw()?;
            // Zero errors sit on the bottom of the frame, non-finite ones on its top.
            let shown: Vec<f64> = err.iter().map(|&e| if e.is_nan() { f64::INFINITY } else { e }).collect();
            let idx = peaks(&shown, MAX_POINTS);
            let pts = idx.iter().map(|&k| (s.t[k], if shown[k].is_infinite() { ehi } else { shown[k] }));
            for seg in segments(pts, elo, ehi) {
                c.draw_series(LineSeries::new(seg, ERROR.stroke_width(2)))?;
            }
            if tol.is_finite() && tol > 0.0 {
                c.draw_series(LineSeries::new(vec![(t0, tol.clamp(elo, ehi)), (t1, tol.clamp(elo, ehi))], TOL.stroke_width(2)))?;
            }
            if let Some(tf) = firsts.get(i).copied().flatten().filter(|t| t.is_finite()) {
                c.draw_series(LineSeries::new(vec![(tf, elo), (tf, ehi)], TOL.mix(0.6).stroke_width(1)))?;
            }
        }
        root.present()?;
        Ok(())
    })();
    res.map_err(|e| e.to_string())?;
    Ok(compact(buf))
}

/// The L3 figure: the engine's error against the stage's reference per ladder timestep, log-log,
/// with the round-off floor and a line of the least accepted order through the coarsest rung.
fn l3_svg(l3: &L3) -> Result<String, String> {
    let rungs: Vec<(f64, f64)> =
        l3.rungs.iter().filter(|g| g.h > 0.0 && g.max_rel_error.is_finite()).map(|g| (g.h, g.max_rel_error)).collect();
    let (w, h) = (720u32, 330u32);
    let mut buf = String::new();
    let res: PlotResult = (|| {
        let root = SVGBackend::with_string(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        // x is log10(h) on a linear axis, so a ladder narrower than a decade still gets ticks;
        // the labels give h itself.
        let lmin = rungs.iter().map(|r| r.0.log10()).fold(f64::INFINITY, f64::min);
        let lmax = rungs.iter().map(|r| r.0.log10()).fold(f64::NEG_INFINITY, f64::max);
        let pad = (0.08 * (lmax - lmin)).max(0.15);
        let (x0, x1) = (lmin - pad, lmax + pad);
        // The line of the least accepted order through the coarsest rung above the floor.
        let anchor = rungs.iter().copied().filter(|r| r.1 > l3.floor).max_by(|a, b| a.0.total_cmp(&b.0));
        let (ylo, yhi) = log_range(rungs.iter().map(|r| r.1).chain([l3.floor]).chain(anchor.map(|a| a.1 * 10.0)));
        let cap = match l3.order {
            Some(p) => format!("L3 ladder: fitted order {} (least {})", order(p), l3.min_order),
            None => "L3 ladder: no order fitted".to_string(),
        };
        let mut c = ChartBuilder::on(&root)
            .margin(10)
            .margin_right(20)
            .caption(cap, (FONT, 16).into_font().color(if l3.pass { &BLACK } else { &TOL }))
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, (ylo..yhi).log_scale())?;
        c.configure_mesh()
            .max_light_lines(0)
            .x_labels(6)
            .y_labels(8)
            .x_desc("timestep h [s]")
            .y_desc("max error / signal range")
            .x_label_formatter(&|v| format!("{:.1e}", 10f64.powf(*v)))
            .y_label_formatter(&|v| log_tick(*v))
            .label_style((FONT, 12))
            .axis_desc_style((FONT, 13))
            .bold_line_style(RGBColor(225, 225, 225))
            .draw()?;
        let clip = |e: f64| e.clamp(ylo, yhi);
        if l3.floor > 0.0 {
            c.draw_series(LineSeries::new(vec![(x0, clip(l3.floor)), (x1, clip(l3.floor))], FLOOR.stroke_width(2)))?
                .label(format!("round-off floor {:.0e}", l3.floor))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], FLOOR.stroke_width(2)));
        }
        if let Some((hc, ec)) = anchor.filter(|_| l3.min_order > 0.0) {
            // Clipped to the frame along its own slope rather than by clamping y.
            let (lc, p) = (hc.log10(), l3.min_order);
            let xa = x0.max(lc + (ylo / ec).log10() / p);
            let xb = x1.min(lc + (yhi / ec).log10() / p);
            let pts: Vec<(f64, f64)> = [xa, xb].iter().map(|&x| (x, clip(ec * 10f64.powf((x - lc) * p)))).collect();
            c.draw_series(LineSeries::new(pts, REF.mix(0.7).stroke_width(2)))?
                .label(format!("slope {} (least accepted order)", l3.min_order))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], REF.stroke_width(2)));
        }
        c.draw_series(LineSeries::new(rungs.iter().map(|&(h, e)| (h.log10(), clip(e))), ERROR.stroke_width(2)))?
            .label("engine vs reference")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], ERROR.stroke_width(2)));
        c.draw_series(rungs.iter().map(|&(h, e)| Circle::new((h.log10(), clip(e)), 4, ERROR.filled())))?;
        // Upper left: the ladder's errors fall toward small h (left) and the floor lies along the
        // bottom, so the legend covers neither.
        c.configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(180, 180, 180))
            .label_font((FONT, 13))
            .draw()?;
        root.present()?;
        Ok(())
    })();
    res.map_err(|e| e.to_string())?;
    Ok(compact(buf))
}

/// sign(x) log10(1 + |x|): eigenvalues from 0.8 to -1e4 on one readable axis.
fn symlog(x: f64) -> f64 {
    x.signum() * x.abs().ln_1p() / std::f64::consts::LN_10
}

/// L5: the stage's and the engine's eigenvalues in the complex plane.
fn l5_svg(l5: &L5) -> Result<String, String> {
    let (w, h) = (720u32, 330u32);
    let pt = |e: &[f64; 2]| (symlog(e[0]), symlog(e[1]));
    let all: Vec<(f64, f64)> =
        l5.hand.iter().chain(&l5.engine.eigenvalues).map(pt).filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
    let (mut x0, mut x1) = all.iter().fold((-0.5f64, 0.5f64), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let (mut y0, mut y1) = all.iter().fold((-0.5f64, 0.5f64), |(a, b), p| (a.min(p.1), b.max(p.1)));
    let (px, py) = (0.08 * (x1 - x0), 0.08 * (y1 - y0));
    x0 -= px;
    x1 += px;
    y0 -= py;
    y1 += py;
    let mut buf = String::new();
    let res: PlotResult = (|| {
        let root = SVGBackend::with_string(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut c = ChartBuilder::on(&root)
            .margin(10)
            .margin_right(20)
            .caption(
                format!("L5 eigenvalues: largest real part {}", l5.hand_max_re.map(|x| format!("{x:.6}")).unwrap_or_else(|| "-".into())),
                (FONT, 16).into_font().color(if l5.pass { &BLACK } else { &TOL }),
            )
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        let inv = |v: f64| v.signum() * (10f64.powf(v.abs()) - 1.0);
        c.configure_mesh()
            .max_light_lines(0)
            .x_labels(8)
            .y_labels(6)
            .x_desc("re [1/s] (symmetric log)")
            .y_desc("im [1/s]")
            .x_label_formatter(&|v| sym_tick(inv(*v)))
            .y_label_formatter(&|v| sym_tick(inv(*v)))
            .label_style((FONT, 12))
            .axis_desc_style((FONT, 13))
            .bold_line_style(RGBColor(225, 225, 225))
            .draw()?;
        c.draw_series(LineSeries::new(vec![(0.0, y0), (0.0, y1)], FLOOR.stroke_width(1)))?;
        c.draw_series(l5.engine.eigenvalues.iter().map(|e| Cross::new(pt(e), 6, ENGINE.stroke_width(2))))?
            .label("engine (mjd_transitionFD)")
            .legend(|(x, y)| Cross::new((x + 12, y), 5, ENGINE.stroke_width(2)));
        c.draw_series(l5.hand.iter().map(|e| Circle::new(pt(e), 6, HAND.stroke_width(2))))?
            .label("stage linearisation")
            .legend(|(x, y)| Circle::new((x + 12, y), 5, HAND.stroke_width(2)));
        c.configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(180, 180, 180))
            .label_font((FONT, 13))
            .draw()?;
        root.present()?;
        Ok(())
    })();
    res.map_err(|e| e.to_string())?;
    Ok(compact(buf))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn l5_plot_draws_every_eigenvalue() {
        use crate::data::results::{EngineL5, L5};
        let l5 = L5 {
            x_op: vec![("r".into(), 0.0)],
            tolerance: 8e-5,
            hand: vec![[0.839, 0.0]],
            engine: EngineL5 {
                timestep: 2.5e-5,
                eigenvalues: vec![[0.839, 0.0], [0.0, 0.0], [-555.6, 0.0], [-10881.0, 0.0], [-3.0, 2.0], [-3.0, -2.0]],
                error: None,
            },
            matches: vec![],
            hand_max_re: Some(0.839),
            engine_matched_max_re: Some(0.839),
            sign_agrees: true,
            growth: None,
            pass: true,
            note: crate::data::results::Reason::L5(vec![]),
        };
        let svg = l5_svg(&l5).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("L5 eigenvalues: largest real part 0.839000"));
        assert!((symlog(-9999.0) + 4.0).abs() < 1e-12 && symlog(0.0) == 0.0);
    }

    #[test]
    fn escapes_markup() {
        assert_eq!(esc("<a href=\"x\">&'</a>"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;&lt;/a&gt;");
    }

    #[test]
    fn anchors_are_distinct_and_url_safe() {
        let a = anchor("sys", "a-b", "c");
        let b = anchor("sys", "a", "b-c");
        assert_ne!(a, b);
        assert!(anchor("s", "x y'<", "r").bytes().all(|c| c.is_ascii_alphanumeric() || b"._-~".contains(&c)));
    }

    #[test]
    fn compacting_keeps_the_drawing() {
        let svg =
            r#"<polyline fill="none" opacity="1" points="1,1 1,1 2,2 3,3 3,5 3,4 7,4 "/><text font-size="10.483870967741936">a</text>"#;
        assert_eq!(compact(svg.into()), r#"<polyline fill="none" points="1,1 3,3 3,5 3,4 7,4 "/><text font-size="10.5">a</text>"#);
        assert_eq!(simplify_points("1.5,2 3,4"), None);
    }

    #[test]
    fn downsampling_keeps_the_extremes_and_the_largest_error() {
        let v: Vec<f64> = (0..100_000).map(|k| ((k as f64) * 0.001).sin() + if k == 77_777 { 5.0 } else { 0.0 }).collect();
        let e = envelope(&v, MAX_POINTS);
        assert!(e.len() <= MAX_POINTS + 2, "{}", e.len());
        assert!(e.contains(&77_777));
        let p = peaks(&v, MAX_POINTS);
        assert!(p.len() <= MAX_POINTS, "{}", p.len());
        assert!(p.contains(&77_777));
        assert!(p.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(envelope(&v[..10], MAX_POINTS), (0..10).collect::<Vec<_>>());
    }
}
