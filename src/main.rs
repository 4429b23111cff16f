//! `validate`: runs the EME 121 course derivations against MuJoCo and writes the reports.

use anyhow::{bail, Context, Result};
use clap::Parser;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;
use xval::data::results::{InputError, Level, Summary, Verdict};
use xval::report::{write_atomic, RENDERERS};
use xval::{DynSystem, Sources, SystemOutcome};

/// Every verdict was produced (until a baseline exists, that is success).
const EXIT_OK: i32 = 0;
/// A verdict or figure changed against the baseline (`--baseline`).
const EXIT_REGRESSED: i32 = 1;
/// The validation could not be carried out: bad input, unreadable file, MuJoCo error, bad flags.
const EXIT_INPUT: i32 = 2;
/// Interrupted by SIGINT or SIGTERM: the previous reports are left whole (the shell's 128 + 2).
const EXIT_INTERRUPTED: i32 = 130;

#[derive(Parser, Debug)]
#[command(
    name = "validate",
    version,
    about = "Cross-validate the EME 121 notes' equations of motion against MuJoCo 2.2.2",
    after_help = "Exit codes: 0 every run completed (and, with --baseline, nothing changed); 1 a verdict or figure changed against the baseline; \
                  2 the validation could not be carried out (bad input, unreadable file, MuJoCo error, bad flags); \
                  130 interrupted by SIGINT or SIGTERM (the previous reports are left whole). \
                  Reports are written even when some systems fail: the others are still validated."
)]
struct Cli {
    /// `all`, `list`, or system ids (an exact id selects that system; a prefix every id that starts with it).
    #[arg(required = true)]
    systems: Vec<String>,
    /// Folder for the reports.
    #[arg(long, default_value = "reports")]
    out: PathBuf,
    /// Worker threads (default: the number of cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Print nothing but errors.
    #[arg(long)]
    quiet: bool,
    /// Compare with a committed baseline: exit 1 when a verdict changes or an agreeing figure worsens.
    #[arg(long, value_name = "FILE")]
    baseline: Option<PathBuf>,
    /// Rewrite the baseline (the --baseline file, default reports/baseline.json) from this run.
    #[arg(long)]
    update_baseline: bool,
    /// Folder of the MJCF models (default: the workspace's `mjcf/`).
    #[arg(long)]
    mjcf_dir: Option<PathBuf>,
    /// Folder of the systems' data files (default: the systems crate's sources).
    #[arg(long)]
    data_dir: Option<PathBuf>,
}

fn main() {
    let code = match run() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("validate: error: {e:#}");
            EXIT_INPUT
        }
    };
    std::process::exit(code);
}

fn select(args: &[String]) -> (Vec<&'static dyn DynSystem>, Vec<String>) {
    let all = xval_systems::all();
    if args.iter().any(|a| a == "all") {
        return (all, vec![]);
    }
    let mut chosen: Vec<&'static dyn DynSystem> = vec![];
    let mut unknown = vec![];
    // The teaching examples (`xval_systems::examples`) are selected by their exact id only: they
    // are not course systems, so `all` and prefixes leave them out.
    let examples = xval_systems::examples();
    for a in args {
        // An exact id selects that system alone (`lab5_trailer` is also a prefix of
        // `lab5_trailer_noslip`); anything else selects every id it is a prefix of. An empty
        // id is a prefix of every id and selects nothing.
        let exact: Vec<_> = all.iter().chain(&examples).filter(|s| s.id() == a.as_str()).collect();
        let m: Vec<_> = match (exact.is_empty(), a.is_empty()) {
            (false, _) => exact,
            (true, true) => vec![],
            (true, false) => all.iter().filter(|s| s.id().starts_with(a.as_str())).collect(),
        };
        if m.is_empty() {
            unknown.push(a.clone());
        }
        for s in m {
            if !chosen.iter().any(|c| c.id() == s.id()) {
                chosen.push(*s);
            }
        }
    }
    // Report order is registry order (the examples after), whatever order the ids were given in.
    chosen.sort_by_key(|c| all.iter().chain(&examples).position(|s| s.id() == c.id()));
    (chosen, unknown)
}

fn run() -> Result<i32> {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { EXIT_INPUT } else { EXIT_OK };
            let _ = e.print();
            return Ok(code);
        }
    };
    check_flags(&cli)?;
    if cli.systems.len() == 1 && cli.systems[0] == "list" {
        for s in xval_systems::all() {
            println!("{}  {}", s.id(), s.title());
        }
        for s in xval_systems::examples() {
            println!("{}  {} (teaching example, by exact id only)", s.id(), s.title());
        }
        return Ok(EXIT_OK);
    }

    mujoco::check_version().context("MuJoCo")?;
    prepare_out(&cli.out)?;
    on_interrupt(&cli.out)?;
    if let Some(j) = cli.jobs {
        rayon::ThreadPoolBuilder::new().num_threads(j).build_global().context("thread pool")?;
    }
    let (systems, unknown) = select(&cli.systems);
    let src = Sources {
        mjcf_dir: cli.mjcf_dir.clone().unwrap_or_else(xval_systems::mjcf_dir),
        data_dir: cli.data_dir.clone().unwrap_or_else(xval_systems::data_dir),
    };
    let start = Instant::now();
    let pb = ProgressBar::new(systems.len() as u64);
    if cli.quiet || !std::io::stderr().is_terminal() {
        pb.set_draw_target(ProgressDrawTarget::hidden());
    }
    pb.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} systems {elapsed}").expect("template"));
    let quiet = cli.quiet;
    let done = |s: &dyn DynSystem, o: &SystemOutcome| {
        if !quiet {
            for r in &o.rows {
                pb.println(format!(
                    "{:<28} {:<22} {:<6} {:<14} {}",
                    s.id(),
                    r.stage,
                    r.run,
                    r.verdict.word(),
                    r.level.map(|l| format!("{l:?} {}", r.component.clone().unwrap_or_default())).unwrap_or_default()
                ));
            }
        }
        // Errors go to stderr whether or not the bar is drawn (a hidden bar prints nothing).
        pb.suspend(|| {
            for e in &o.errors {
                eprintln!("validate: {}: {}: {}", e.system, e.file, e.message);
            }
        });
        pb.inc(1);
    };
    let mut summary = xval::validate(&systems, &src, &done);
    pb.finish_and_clear();
    for u in &unknown {
        summary.errors.push(InputError {
            system: u.clone(),
            file: "(command line)".into(),
            message: unknown_id(u),
        });
        eprintln!("validate: {}", unknown_id(u));
    }
    summary.wall_seconds = start.elapsed().as_secs_f64();
    write_reports(&cli.out, &summary)?;
    if !quiet {
        print_table(&summary);
    }
    let gate = gate(&cli, &summary)?;
    Ok(if !summary.errors.is_empty() { EXIT_INPUT } else { gate })
}

fn unknown_id(u: &str) -> String {
    match u {
        "" => "an empty system id selects no system (see `validate list`)".into(),
        _ => format!("no system id starts with `{u}` (see `validate list`)"),
    }
}

/// The baseline gate: rewrite it deliberately, or compare and print what changed.
fn gate(cli: &Cli, s: &Summary) -> Result<i32> {
    use xval::report::baseline::Baseline;
    let path = cli.baseline.clone().unwrap_or_else(|| PathBuf::from("reports/baseline.json"));
    let read = |p: &PathBuf| -> Result<Baseline> {
        let text = std::fs::read_to_string(p).with_context(|| format!("baseline {}: cannot read", p.display()))?;
        Baseline::from_json(&text).map_err(|e| anyhow::anyhow!("baseline {}: {e}", p.display()))
    };
    if cli.update_baseline {
        let old = if path.exists() { Some(read(&path)?) } else { None };
        let b = Baseline::merged(old, s);
        write_atomic(&path, b.to_json().as_bytes()).with_context(|| format!("writing {}", path.display()))?;
        if !cli.quiet {
            println!("baseline {} updated ({} comparisons)", path.display(), b.entries.len());
        }
        return Ok(EXIT_OK);
    }
    let Some(p) = &cli.baseline else { return Ok(EXIT_OK) };
    let changes = read(p)?.changes(s);
    for c in &changes {
        eprintln!("changed: {c}");
    }
    if changes.is_empty() {
        if !cli.quiet {
            println!("baseline {}: no change", p.display());
        }
        Ok(EXIT_OK)
    } else {
        eprintln!("validate: {} change(s) against the baseline {}", changes.len(), p.display());
        Ok(EXIT_REGRESSED)
    }
}

/// Flag combinations that make no sense, refused before any work.
fn check_flags(cli: &Cli) -> Result<()> {
    if cli.jobs == Some(0) {
        bail!("--jobs must be at least 1");
    }
    if cli.systems.iter().any(|s| s == "list") && cli.systems.len() > 1 {
        bail!("`list` takes no other arguments");
    }
    if cli.systems.iter().any(|s| s == "list")
        && (cli.baseline.is_some() || cli.update_baseline || cli.jobs.is_some() || cli.mjcf_dir.is_some() || cli.data_dir.is_some())
    {
        bail!("`list` takes no run options (--baseline, --update-baseline, --jobs, --mjcf-dir, --data-dir)");
    }
    Ok(())
}

/// SIGINT/SIGTERM: every report is written to a temporary file and renamed, so the previous
/// reports are whole at any instant; the handler removes this process's temporary files and
/// exits with EXIT_INTERRUPTED.
fn on_interrupt(out: &std::path::Path) -> Result<()> {
    let out = out.to_path_buf();
    let mine = format!(".tmp{}", std::process::id());
    ctrlc::set_handler(move || {
        let dirs = std::iter::once(out.clone()).chain(
            std::fs::read_dir(out.join("csv")).into_iter().flatten().flatten().map(|e| e.path()),
        );
        for d in dirs {
            for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
                if e.file_name().to_string_lossy().ends_with(&mine) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
        eprintln!("validate: interrupted; the previous reports in {} are unchanged", out.display());
        std::process::exit(EXIT_INTERRUPTED);
    })
    .context("installing the interrupt handler")
}

/// The output folder must exist (or be creatable) and be writable before any work starts.
fn prepare_out(out: &PathBuf) -> Result<()> {
    if out.exists() && !out.is_dir() {
        bail!("--out {}: not a directory", out.display());
    }
    std::fs::create_dir_all(out).with_context(|| format!("--out {}: cannot create", out.display()))?;
    let probe = out.join(format!(".validate-probe{}", std::process::id()));
    std::fs::write(&probe, b"").with_context(|| format!("--out {}: not writable", out.display()))?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}

/// Writes every report file, each atomically. The files are independent, so they are made and
/// written in parallel on the run's `--jobs` threads (the per-comparison CSVs are most of the
/// 350 MB); the first error is returned.
fn write_reports(out: &std::path::Path, s: &Summary) -> Result<()> {
    use rayon::prelude::*;
    let (a, b) = rayon::join(
        || {
            RENDERERS.par_iter().try_for_each(|r| {
                let path = out.join(r.file());
                write_atomic(&path, r.render(s).as_bytes()).with_context(|| format!("writing {}", path.display()))
            })
        },
        || {
            s.results.par_iter().try_for_each(|r| {
                let Some(series) = &r.series else { return Ok(()) };
                let dir = out.join("csv").join(&r.system);
                std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
                let bytes = series.to_csv().with_context(|| format!("CSV of {} {} {}", r.system, r.stage, r.run))?;
                write_atomic(&dir.join(r.csv_name()), &bytes).with_context(|| format!("writing {}", dir.display()))
            })
        },
    );
    a.and(b)
}

fn print_table(s: &Summary) {
    let (mut a, mut d, mut n) = (0, 0, 0);
    for r in &s.results {
        match r.verdict {
            Verdict::Agrees => a += 1,
            Verdict::Disagrees => d += 1,
            Verdict::NotComparable => n += 1,
        }
    }
    println!();
    for sys in &s.systems {
        let chain: Vec<String> = sys.chain.iter().map(|c| format!("{} [{}]", c.stage, c.verdict.word())).collect();
        println!("{}: {}", sys.system, chain.join(" -> "));
        let all_agree = !sys.chain.is_empty() && sys.chain.iter().all(|c| c.verdict == Verdict::Agrees);
        match &sys.first_departing {
            None if !all_agree => println!("  not every stage could be compared (see the errors and reasons)"),
            Some(dep) => println!(
                "  first departing stage: {} (run {}, {:?}, {})",
                dep.stage,
                dep.run,
                dep.level.unwrap_or(Level::L0),
                dep.component.clone().unwrap_or_default()
            ),
            None => println!("  every stage agrees"),
        }
    }
    println!("{a} agree, {d} disagree, {n} not comparable; {} input errors; {:.1} s", s.errors.len(), s.wall_seconds);
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const WORDS: &[&str] = &[
        "all", "list", "lab1", "hw_p1", "hw", "no_such", "", "--out", "--jobs", "0", "1", "2", "-1", "99999999999999999999",
        "--quiet", "--baseline", "--update-baseline", "--mjcf-dir", "--data-dir", "/nonexistent", "--", "-", "--help", "--version",
        "--jobs=0", "--out=", "\u{0}", "é", "--format",
    ];

    proptest! {
        #![proptest_config(ProptestConfig { cases: 10_000, failure_persistence: None, ..ProptestConfig::default() })]
        /// Any argument list parses to a clear error or a plan; nothing panics.
        #[test]
        fn argument_lists_never_panic(idx in proptest::collection::vec(0..WORDS.len(), 0..8)) {
            let args: Vec<&str> = std::iter::once("validate").chain(idx.iter().map(|i| WORDS[*i])).collect();
            if let Ok(cli) = Cli::try_parse_from(&args) {
                let ok = check_flags(&cli).is_ok();
                if cli.jobs == Some(0) {
                    prop_assert!(!ok);
                }
                let (chosen, unknown) = select(&cli.systems);
                prop_assert!(chosen.len() <= xval_systems::all().len());
                prop_assert!(unknown.iter().all(|u| cli.systems.contains(u)));
            }
        }
    }
}
