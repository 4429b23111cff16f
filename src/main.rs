//! `validate`: runs the EME 121 course derivations against MuJoCo and writes the reports.

use anyhow::{bail, Context, Result};
use clap::Parser;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::{IsTerminal, Write as _};
use std::path::{Path, PathBuf};
use std::time::Instant;
use xval::analysis::baseline::Baseline;
use xval::data::results::{InputError, Summary};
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
/// Most worker threads: the work is CPU-bound and splits into at most a few hundred units, so
/// threads beyond the cores add nothing but memory (a stack and MuJoCo data each); 256 is more
/// cores than any machine this suite runs on, and thread start-up stays in milliseconds.
const MAX_JOBS: usize = 256;
/// Longest path (bytes, with the terminating NUL) and file name Linux accepts (`PATH_MAX`,
/// `NAME_MAX`): a report folder whose deepest CSV would pass them is refused before any work.
const PATH_MAX: usize = 4096;
const NAME_MAX: usize = 255;

/// A line to stdout. A closed or broken stdout (`validate ... | head`) loses the line, never the
/// run: `println!` would panic there, before the baseline gate, and exit 101. Control
/// characters are shown escaped ([`printable`]).
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), "{}", printable(&format!($($t)*)));
    }};
}

/// A line to stderr, lost (not a panic) when stderr is closed, like `out!`.
macro_rules! err {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), "{}", printable(&format!($($t)*)));
    }};
}

/// A line as it may reach a terminal: every control character but a newline or tab is written
/// as its escape (`\u{1b}`), so a name or a file's text can never move the cursor, recolour the
/// terminal or hide what follows.
fn printable(s: &str) -> std::borrow::Cow<'_, str> {
    match s.chars().any(|c| c.is_control() && c != '\n' && c != '\t') {
        false => std::borrow::Cow::Borrowed(s),
        true => s
            .chars()
            .map(|c| if c.is_control() && c != '\n' && c != '\t' { c.escape_unicode().to_string() } else { c.to_string() })
            .collect(),
    }
}

#[derive(Parser, Debug)]
#[command(
    name = "validate",
    version,
    about = "Cross-validate the EME 121 notes' equations of motion against MuJoCo 2.2.2",
    after_help = "Exit codes: 0 every run completed (and, with --baseline, nothing changed); 1 a verdict or figure changed against the baseline; \
                  2 the validation could not be carried out (bad input, unreadable file, MuJoCo error, bad flags); \
                  130 interrupted by SIGINT or SIGTERM (the previous reports are left whole, or the new ones if the signal came after they were swapped in). \
                  Reports are written even when some systems fail: the others are still validated. \
                  Limits (exit 2 past them): --jobs at most 256; per run at most 1e7 steps per timestep rung and 1e4 output points; \
                  data files and MJCF models at most 1 MiB, a baseline at most 64 MiB, each a regular file; the deepest report path within PATH_MAX (4096 bytes)."
)]
struct Cli {
    /// `all`, `list`, or system ids (an exact id selects that system; a prefix every id that starts with it).
    #[arg(required = true)]
    systems: Vec<String>,
    /// Folder for the reports.
    #[arg(long, default_value = "reports")]
    out: PathBuf,
    /// Worker threads (default: the number of cores; at most 256).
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
    /// Which comparisons get a CSV (`csv/<system>/<stage>__<run>.csv.gz`): `failing` (default:
    /// those that disagree, are not comparable or changed against the baseline) or `all`.
    #[arg(long, value_name = "WHICH", default_value = "failing", value_parser = ["failing", "all"])]
    csv: String,
    /// Folder of the MJCF models (default: the models built into the binary, the workspace's
    /// `mjcf/` when it was built).
    #[arg(long)]
    mjcf_dir: Option<PathBuf>,
    /// Folder of the systems' data files (default: the data files built into the binary).
    #[arg(long)]
    data_dir: Option<PathBuf>,
    /// Also write `docs/FINDINGS.md`-style findings of this run to FILE (outside the report set;
    /// the text after its generated part is kept).
    #[arg(long, value_name = "FILE")]
    findings: Option<PathBuf>,
    /// Skip the diagnosis of disagreeing stages (no `diagnosis` in the reports): `make bench`
    /// times the suite with and without it.
    #[arg(long)]
    no_diagnosis: bool,
}

fn main() {
    let code = match run() {
        Ok(c) => c,
        Err(e) => {
            err!("validate: error: {e:#}");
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
            out!("{}  {}", s.id(), s.title());
        }
        for s in xval_systems::examples() {
            out!("{}  {} (teaching example, by exact id only)", s.id(), s.title());
        }
        return Ok(EXIT_OK);
    }

    // The handler first: an interrupt while a large baseline is read says so and exits 130.
    on_interrupt(&cli.out)?;
    mujoco::check_version().context("MuJoCo")?;
    // Everything that can fail is checked before the first step: the baseline is read now, and
    // before --out is made, so a refused baseline leaves no folder behind.
    let baseline = early_baseline(&cli)?;
    if let Some(j) = cli.jobs {
        rayon::ThreadPoolBuilder::new().num_threads(j).build_global().context("thread pool")?;
    }
    let (systems, unknown) = select(&cli.systems);
    // The built-in inputs where no folder is given: the binary carries them, so an installed
    // copy needs no source tree.
    let builtin = match (&cli.data_dir, &cli.mjcf_dir) {
        (Some(_), Some(_)) => None,
        _ => Some(builtin_inputs().context("writing the built-in data files and models")?),
    };
    let src = Sources {
        mjcf_dir: cli.mjcf_dir.clone().or_else(|| builtin.as_ref().map(|b| b.mjcf.clone())).expect("one or the other"),
        data_dir: cli.data_dir.clone().or_else(|| builtin.as_ref().map(|b| b.data.clone())).expect("one or the other"),
    };
    check_path_lengths(&cli.out, &systems, &src)?;
    prepare_out(&cli.out)?;
    // A built-in input is named by the file it was built from, not by this run's private copy.
    let builtin_dirs: Vec<(String, &str)> = builtin
        .iter()
        .flat_map(|b| [(b.data.display().to_string(), "crates/systems/src"), (b.mjcf.display().to_string(), "mjcf")])
        .collect();
    let named = |text: &str| -> String {
        builtin_dirs.iter().fold(text.to_string(), |t, (dir, shipped)| t.replace(dir.as_str(), &format!("(built-in) {shipped}")))
    };
    let start = Instant::now();
    let pb = ProgressBar::new(systems.len() as u64);
    // The bar is drawn where indicatif draws (a terminal that is not `TERM=dumb`); anywhere else
    // (a CI log, a pipe, a dumb terminal) each (system, stage, run) is a plain line on stdout.
    let bar = !cli.quiet && std::io::stderr().is_terminal() && !pb.is_hidden();
    if !bar {
        pb.set_draw_target(ProgressDrawTarget::hidden());
    }
    pb.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} systems {elapsed}").expect("template"));
    let quiet = cli.quiet;
    let done = |s: &dyn DynSystem, o: &SystemOutcome| {
        if !quiet {
            let lines: Vec<String> = o.rows.iter().map(|r| xval::report::text::progress_line(s.id(), r)).collect();
            if bar {
                for l in lines {
                    pb.println(printable(&l));
                }
            } else {
                let mut o = std::io::stdout().lock();
                for l in lines {
                    let _ = writeln!(o, "{l}");
                }
            }
        }
        // Errors go to stderr whether or not the bar is drawn (a hidden bar prints nothing).
        pb.suspend(|| {
            for e in &o.errors {
                err!("validate: {}: {}: {}", e.system, named(&e.file), named(&e.message));
            }
        });
        pb.inc(1);
    };
    let opts = xval::checks::Options { diagnosis: !cli.no_diagnosis };
    let mut summary = xval::validate(&systems, &src, &opts, &done);
    pb.finish_and_clear();
    for e in &mut summary.errors {
        (e.file, e.message) = (named(&e.file), named(&e.message));
    }
    for u in &unknown {
        summary.errors.push(InputError { system: u.clone(), file: "(command line)".into(), message: unknown_id(u) });
        err!("validate: {}", unknown_id(u));
    }
    summary.wall_seconds = start.elapsed().as_secs_f64();
    // The summary is made final before anything renders: counted, and under --baseline each
    // result annotated against it (JUnit: a known disagreement passes, a change fails); the gate
    // then prints the same changes.
    let file = cli.baseline.as_ref().map(|p| p.display().to_string());
    let gate_with = match (&baseline, &file, cli.update_baseline) {
        (Some(b), Some(f), false) => Some(xval::analysis::Gate { baseline: b, file: f }),
        _ => None,
    };
    let gated = gate_with.is_some();
    let changes = xval::analysis::finish(&mut summary, gate_with);
    let changes = gated.then_some(changes);
    let opts = xval::report::Options { csv_all: cli.csv == "all" };
    summary.files = xval::report::files(&summary, &opts);
    let summary = summary;
    write_reports(&cli.out, &summary, &opts)?;
    if let Some(f) = &cli.findings {
        let old = std::fs::read_to_string(f).ok();
        let doc = xval::report::findings::document(&summary, old.as_deref().and_then(xval::report::findings::kept));
        write_atomic(f, doc.as_bytes()).with_context(|| format!("--findings {}", f.display()))?;
    }
    if !quiet {
        for line in xval::report::text::console(&summary) {
            out!("{line}");
        }
    }
    let gate = gate(&cli, baseline, changes, &summary)?;
    // The run ends with where its report is, after the gate's lines.
    if !quiet {
        out!("reports: {}", cli.out.join("index.html").display());
    }
    Ok(if !summary.errors.is_empty() { EXIT_INPUT } else { gate })
}

/// The embedded data files and models, written for this run into a private folder of the
/// system's temporary directory (`xval-inputs-<pid>-<random>`, mode 0700), removed when the run
/// ends; one that a killed run left is removed by the next run (its process is gone).
struct Builtin {
    _dir: tempfile::TempDir,
    data: PathBuf,
    mjcf: PathBuf,
}

/// The folder of this run's built-in inputs, for the interrupt handler.
static BUILTIN: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();

fn builtin_inputs() -> std::io::Result<Builtin> {
    let tmp = std::env::temp_dir();
    for e in std::fs::read_dir(&tmp).into_iter().flatten().flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        let pid = n.strip_prefix("xval-inputs-").and_then(|r| r.split_once('-')).and_then(|(p, _)| p.parse::<u32>().ok());
        if let Some(pid) = pid {
            if !Path::new(&format!("/proc/{pid}")).exists() {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
    let dir = tempfile::Builder::new().prefix(&format!("xval-inputs-{}-", std::process::id())).tempdir()?;
    let (data, mjcf) = xval_systems::write_embedded(dir.path())?;
    let _ = BUILTIN.set(dir.path().to_path_buf());
    Ok(Builtin { _dir: dir, data, mjcf })
}

fn unknown_id(u: &str) -> String {
    let well_formed = u.bytes().all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_');
    match u {
        "" => "an empty system id selects no system (see `validate list`)".into(),
        _ if !well_formed => {
            format!("`{}` is not a system id: ids are lowercase letters, digits and `_` (see `validate list`)", u.escape_debug())
        }
        _ => match xval_systems::examples().iter().find(|s| s.id().starts_with(u)) {
            // Examples are selected by their exact id only (they are not course systems).
            Some(e) => format!("no course system id starts with `{u}`; the teaching example `{}` is selected by its whole id", e.id()),
            None => format!("no system id starts with `{u}` (see `validate list`)"),
        },
    }
}

fn baseline_path(cli: &Cli) -> PathBuf {
    cli.baseline.clone().unwrap_or_else(|| PathBuf::from("reports/baseline.json"))
}

/// The baseline the gate will need, read and checked before any work: for the gate, the
/// `--baseline` file (which must exist); for `--update-baseline`, the file it merges into (if
/// it exists) and a writable folder for it.
fn early_baseline(cli: &Cli) -> Result<Option<Baseline>> {
    let path = baseline_path(cli);
    let read = read_baseline;
    if let Ok(target) = xval::report::write::resolve(&path) {
        // What a crashed run's write of this baseline left (its pid no longer runs).
        if let (Some(dir), Some(name)) = (target.parent(), target.file_name()) {
            let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
            xval::report::write::remove_stale_temps(dir, &name.to_string_lossy());
        }
    }
    if cli.update_baseline {
        let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if !dir.is_dir() {
            bail!("--update-baseline {}: the folder {} does not exist", path.display(), dir.display());
        }
        writable(dir).with_context(|| format!("--update-baseline {}: the folder {} is not writable", path.display(), dir.display()))?;
        return match std::fs::symlink_metadata(&path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            _ => read(&path).map(Some),
        };
    }
    cli.baseline.as_deref().map(read).transpose()
}

/// A baseline file, read and checked.
fn read_baseline(p: &Path) -> Result<Baseline> {
    let text = xval::data::input::read_text(p, xval::data::input::MAX_BASELINE_BYTES)
        .map_err(|e| anyhow::anyhow!("baseline {}: file {e}", p.display()))?;
    Baseline::from_json(&text).map_err(|e| anyhow::anyhow!("baseline {}: {e}", p.display()))
}

/// The deepest file a run writes, `<out>/.reports.<stamp>/csv/<system>/<stage>__<run>.csv.gz`,
/// must fit PATH_MAX and each name NAME_MAX, or the run would fail only after all its work. The
/// run names come from the data files (one that cannot be read is reported by the run itself).
fn check_path_lengths(out: &Path, systems: &[&'static dyn DynSystem], src: &Sources) -> Result<()> {
    let out = std::path::absolute(out).unwrap_or_else(|_| out.to_path_buf());
    for s in systems {
        let runs: Vec<String> =
            xval::data::config::SystemConfig::load(&src.toml(s.id())).map(|c| c.runs.into_keys().collect()).unwrap_or_default();
        let stages: Vec<&str> = s.stage_names().into_iter().chain(s.quantity_names()).collect();
        for stage in &stages {
            for run in &runs {
                let name = format!("{stage}__{run}.csv.gz");
                let p = xval::report::folder::Folder::longest_path(&out, s.id(), &name);
                if p.as_os_str().len() + 1 > PATH_MAX || p.file_name().is_some_and(|n| n.len() > NAME_MAX) {
                    bail!(
                        "--out {}: the report file {} would be {} bytes long, more than PATH_MAX ({PATH_MAX}); choose a shorter --out",
                        out.display(),
                        Path::new(&name).display(),
                        p.as_os_str().len() + 1
                    );
                }
            }
        }
    }
    Ok(())
}

/// The baseline gate: rewrite it deliberately, or compare and print what changed.
fn gate(cli: &Cli, baseline: Option<Baseline>, changes: Option<Vec<String>>, s: &Summary) -> Result<i32> {
    let path = baseline_path(cli);
    if cli.update_baseline {
        // Read, merged and written under the lock of the baseline's folder, so two runs that
        // update one baseline keep both's entries: the file is read again under the lock (the
        // copy read before the work was only checked).
        let _ = baseline;
        let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new(".")).to_path_buf();
        let lock = std::fs::File::open(&dir).with_context(|| format!("--update-baseline: opening {}", dir.display()))?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                err!("validate: waiting for another run to finish updating {}", path.display());
                lock.lock().with_context(|| format!("--update-baseline: locking {}", dir.display()))?;
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(e).with_context(|| format!("--update-baseline: locking {}", dir.display())),
        }
        let current = match std::fs::symlink_metadata(&path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            _ => Some(read_baseline(&path)?),
        };
        let (b, kept) = Baseline::merged(current, s);
        write_atomic(&path, b.to_json().as_bytes()).with_context(|| format!("writing {}", path.display()))?;
        if !cli.quiet {
            out!("baseline {} updated ({} comparisons)", path.display(), b.entries.len());
        }
        if !kept.is_empty() {
            err!("validate: the baseline keeps the entries of what this run did not carry out: {}", kept.join(", "));
        }
        return Ok(EXIT_OK);
    }
    let (Some(p), Some(changes)) = (&cli.baseline, changes) else { return Ok(EXIT_OK) };
    for c in &changes {
        err!("changed: {c}");
    }
    if changes.is_empty() {
        if !cli.quiet {
            out!("baseline {}: no change", p.display());
        }
        Ok(EXIT_OK)
    } else {
        err!("validate: {} change(s) against the baseline {}", changes.len(), p.display());
        Ok(EXIT_REGRESSED)
    }
}

/// Flag combinations that make no sense, refused before any work.
fn check_flags(cli: &Cli) -> Result<()> {
    if cli.jobs == Some(0) {
        bail!("--jobs must be at least 1");
    }
    if let Some(j) = cli.jobs.filter(|j| *j > MAX_JOBS) {
        bail!("--jobs {j}: more than the {MAX_JOBS} worker threads a run may use (threads beyond the cores only cost memory)");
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

/// SIGINT/SIGTERM: the report set is swapped in whole (`xval::report::folder`), so the folder
/// holds the previous set or the new one, never a mix. The handler removes this run's staging
/// folder and its temporary files (a baseline being written), says which set the folder holds,
/// and exits with EXIT_INTERRUPTED. SIGXFSZ (a file-size limit) is ignored, so a write past
/// the limit fails with EFBIG and says so instead of killing the process without a word.
fn on_interrupt(out: &std::path::Path) -> Result<()> {
    let out = out.to_path_buf();
    // SAFETY: setting a signal's disposition to SIG_IGN before any thread uses it.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
    ctrlc::set_handler(move || {
        let swapped = xval::report::folder::on_interrupt();
        xval::report::write::remove_live_temps();
        if let Some(d) = BUILTIN.get() {
            let _ = std::fs::remove_dir_all(d);
        }
        if swapped {
            err!("validate: interrupted after the new reports were written to {}; the baseline gate did not finish", out.display());
        } else {
            err!("validate: interrupted; the previous reports in {} are unchanged", out.display());
        }
        std::process::exit(EXIT_INTERRUPTED);
    })
    .context("installing the interrupt handler")
}

/// The output folder must be the suite's own (missing, empty, or marked by an earlier run:
/// `xval::report::folder::claim`) and writable before any work starts.
fn prepare_out(out: &Path) -> Result<()> {
    xval::report::folder::claim(out).map_err(|e| anyhow::anyhow!("--out {}: {e}", out.display()))?;
    writable(out).with_context(|| format!("--out {}: not writable", out.display()))
}

use xval::report::write::writable;

/// Writes the report set into a staging folder and swaps it in whole
/// (`xval::report::folder`), holding the folder's lock meanwhile (a second run on the same
/// `--out` waits here). The renderers run in parallel on the run's `--jobs` threads, each
/// writing its files as it makes them; the first error is returned and leaves the previous set.
/// `summary.json` lists every file of the set.
fn write_reports(out: &std::path::Path, s: &Summary, opts: &xval::report::Options) -> Result<()> {
    use rayon::prelude::*;
    use xval::report::folder::Folder;
    let folder = Folder::lock(out, || err!("validate: waiting for another run to finish writing to {}", out.display()))
        .with_context(|| format!("--out {}: cannot lock", out.display()))?;
    let staged = folder.stage().with_context(|| format!("--out {}: cannot create a staging folder", out.display()))?;
    let dir = staged.path();
    let hook = test_hook();
    let sink = |name: &str, bytes: &[u8]| -> std::io::Result<()> {
        // Interrupted: the handler is removing the staging folder; write nothing into it.
        if xval::report::folder::interrupted() {
            return Err(std::io::Error::new(std::io::ErrorKind::Interrupted, "interrupted"));
        }
        let path = dir.join(name);
        if let Some(p) = path.parent() {
            std::fs::create_dir_all(p)?;
        }
        std::fs::write(&path, bytes).map_err(|e| std::io::Error::new(e.kind(), format!("writing {}: {e}", path.display())))?;
        hook(name);
        Ok(())
    };
    RENDERERS
        .par_iter()
        .try_for_each(|r| r.render(s, opts, &sink))
        .with_context(|| format!("--out {}: writing the reports", out.display()))?;
    std::fs::create_dir_all(dir.join("csv")).with_context(|| format!("creating {}", dir.join("csv").display()))?;
    staged.commit().with_context(|| format!("--out {}: swapping the new reports in", out.display()))?;
    hook("(swapped)");
    Ok(())
}

/// For the fault-injection test only (tests/integration/bad_input.rs): with `XVAL_TEST_WRITE_DELAY_MS` set,
/// each file written says so on stderr and the writer sleeps that long, so the test can
/// interrupt at a known point of the write phase. Unset, it does nothing.
fn test_hook() -> impl Fn(&str) + Sync {
    let delay = std::env::var("XVAL_TEST_WRITE_DELAY_MS").ok().and_then(|v| v.parse::<u64>().ok());
    move |what: &str| {
        if let Some(ms) = delay {
            err!("write-hook: {what}");
            std::thread::sleep(std::time::Duration::from_millis(ms));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const WORDS: &[&str] = &[
        "all",
        "list",
        "lab1",
        "hw_p1",
        "hw",
        "no_such",
        "",
        "--out",
        "--jobs",
        "0",
        "1",
        "2",
        "-1",
        "99999999999999999999",
        "--quiet",
        "--baseline",
        "--update-baseline",
        "--mjcf-dir",
        "--data-dir",
        "/nonexistent",
        "--",
        "-",
        "--help",
        "--version",
        "--jobs=0",
        "--out=",
        "\u{0}",
        "é",
        "--format",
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
