//! `index.html` as a person sees it: the real binary writes it, headless Chromium (Debian's
//! `chromium`, installed by `make test`) renders it from disk, and the screenshot must show the page
//! and its plots. The page's structure is checked against what `summary.json` implies.

use std::collections::BTreeSet;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const CHROMIUM: &str = "/usr/bin/chromium";
const WIDTH: u32 = 1400;
const HEIGHT: u32 = 3000;

/// `file://` URL of an absolute path, bytes outside the unreserved set percent-encoded.
fn file_url(p: &Path) -> String {
    let mut u = String::from("file://");
    for b in p.to_str().expect("UTF-8 path").bytes() {
        if b.is_ascii_alphanumeric() || b"/-._~".contains(&b) {
            u.push(b as char);
        } else {
            u.push_str(&format!("%{b:02X}"));
        }
    }
    u
}

/// Every value of `attr="..."` in the page.
fn attr_values(html: &str, attr: &str) -> Vec<String> {
    let pat = format!(" {attr}=\"");
    html.match_indices(&pat)
        .map(|(i, _)| {
            let rest = &html[i + pat.len()..];
            rest[..rest.find('"').expect("closed attribute")].to_string()
        })
        .collect()
}

fn screenshot(html: &Path, png: &Path, profile: &Path) {
    let mut child = Command::new(CHROMIUM)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", png.display()))
        .arg(format!("--window-size={WIDTH},{HEIGHT}"))
        .arg(file_url(html))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("chromium starts");
    let deadline = Instant::now() + Duration::from_secs(90);
    loop {
        if let Some(status) = child.try_wait().expect("wait for chromium") {
            let o = child.wait_with_output().expect("chromium output");
            assert!(status.success(), "chromium failed ({status}): {}", String::from_utf8_lossy(&o.stderr));
            return;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium took more than 90 s to screenshot {}", html.display());
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Every `href` of a page lands: `#id` on the page itself, `page#id` on that page of the set.
fn links_land(dir: &Path, page: &str) {
    let html = std::fs::read_to_string(dir.join(page)).unwrap();
    let base = Path::new(page).parent().unwrap_or(Path::new(""));
    for h in attr_values(&html, "href") {
        let (file, id) = h.split_once('#').unwrap_or((h.as_str(), ""));
        assert!(!file.contains("://"), "{page}: a link off the set: {h}");
        let target = if file.is_empty() { dir.join(page) } else { dir.join(base).join(file) };
        let text = std::fs::read_to_string(&target).unwrap_or_else(|_| panic!("{page}: link to a missing file {h}"));
        if !id.is_empty() {
            assert!(text.contains(&format!(" id=\"{id}\"")), "{page}: link to a missing anchor {h}");
        }
    }
}

#[test]
fn index_html_renders_its_table_chains_and_plots_in_headless_chromium() {
    assert!(
        Path::new(CHROMIUM).exists(),
        "{CHROMIUM} is missing: run `make test`, which installs Debian's `chromium` for this screenshot test of index.html"
    );
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("reports");
    let o = Command::new(env!("CARGO_BIN_EXE_validate"))
        .args(["hw_p1", "--quiet", "--out", out.to_str().unwrap()])
        .output()
        .expect("validate runs");
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(out.join("index.html")).expect("index.html written");
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let results = s["results"].as_array().unwrap();
    assert!(!results.is_empty());
    let system = s["systems"][0]["system"].as_str().unwrap();
    let page_name = format!("systems/{system}.html");
    let page = out.join(&page_name);
    let sys_html = std::fs::read_to_string(&page).expect("the system's page written");

    // The overview draws no plot: it links each row to its system page.
    assert_eq!(html.matches("<svg").count(), 0, "the overview holds no plot");
    for r in results {
        let link = format!("href=\"{page_name}#cmp-{system}-{}-{}\"", r["stage"].as_str().unwrap(), r["run"].as_str().unwrap());
        assert!(html.contains(&link), "the table links {} to its comparison", r["stage"]);
    }
    // The system page: a collapsible section per comparison; full plots where it does not
    // agree (L2, and L3 where a rung is finite), a thumbnail where it does.
    let full: Vec<&serde_json::Value> = results.iter().filter(|r| r["verdict"] != "agrees").collect();
    let agree = results.len() - full.len();
    assert!(!full.is_empty() && agree > 0);
    let l3 = full.iter().filter(|r| r["l3"]["rungs"].as_array().is_some_and(|g| g.iter().any(|g| g["max_rel_error"].is_number()))).count();
    assert_eq!(sys_html.matches("<details class=\"cmp").count(), results.len());
    assert_eq!(sys_html.matches("data-plot=\"l2\"").count(), full.len());
    assert_eq!(sys_html.matches("data-plot=\"l3\"").count(), l3);
    assert_eq!(sys_html.matches("<svg class=\"thumb\"").count(), agree);
    assert_eq!(
        sys_html.matches("<details class=\"cmp").count() - sys_html.matches("\" open>").count(),
        agree,
        "agreeing sections start closed"
    );
    let signals = results[0]["l2"]["components"].as_array().unwrap().len();
    assert!(sys_html.matches("<polyline").count() >= full.len() * signals * 4);
    assert!(sys_html.contains("L3 ladder: fitted order"));
    // Navigation: filters, anchors on the system and every stage, back to top.
    for p in [&html, &sys_html] {
        assert!(p.contains("onchange=\"xvalFilter()\"") && p.contains("back to top"));
        assert!(!p.contains("Some(") && !p.contains("None"), "a Rust Debug form leaked into the page");
        let without_ns = p.replace("xmlns=\"http://www.w3.org/2000/svg\"", "");
        for bad in ["http://", "https://", "<script src", "<link", "@import", "url("] {
            assert!(!without_ns.contains(bad), "the page refers to something outside it: {bad}");
        }
    }
    assert!(html.contains(&format!("id=\"sys-{system}\"")));
    assert!(html.contains(&format!("id=\"stage-{system}-newton.state\"")), "an anchor on every stage");
    // Units on the axes, from the system's declared units (hw_p1: x in m, th in rad).
    for axis in ["x [m]", "th [rad]", "x&apos; [m/s]", "|hand - engine| [rad/s]", "t [s]"] {
        assert!(sys_html.contains(axis), "no axis reads {axis}");
    }
    links_land(&out, "index.html");
    links_land(&out, &page_name);
    // The chain lists the stages in derivation order and marks the first departing one.
    let chain_html = &html[html.find("<ol class=\"chain\">").unwrap()..];
    let chain_html = &chain_html[..chain_html.find("</ol>").unwrap()];
    let mut at = 0;
    for link in s["systems"][0]["chain"].as_array().unwrap() {
        let needle = format!("><code>{}</code></a>", link["stage"].as_str().unwrap());
        let i = chain_html[at..].find(&needle).unwrap_or_else(|| panic!("chain lacks {needle} after byte {at}"));
        at += i + needle.len();
    }
    assert!(html.contains("chip disagrees first"), "first departing stage marked");

    // Rendered: a PNG of the window's size, not blank, with the plots' colours in it.
    let shot = d.path().join("system.png");
    screenshot(&page, &shot, &d.path().join("chromium-profile"));
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).expect("screenshot written")));
    let mut reader = dec.read_info().expect("a valid PNG");
    let mut buf = vec![0; reader.output_buffer_size().expect("buffer size")];
    let info = reader.next_frame(&mut buf).expect("PNG decodes");
    assert_eq!((info.width, info.height), (WIDTH, HEIGHT), "screenshot of the window size");
    let channels = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        c => panic!("unexpected PNG colour type {c:?}"),
    };
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    let px: Vec<[u8; 3]> = buf[..info.buffer_size()].chunks_exact(channels).map(|p| [p[0], p[1], p[2]]).collect();
    let non_white = px.iter().filter(|p| p.iter().any(|&c| c < 235)).count();
    let colours: BTreeSet<[u8; 3]> = px.iter().copied().collect();
    assert!(non_white > px.len() / 50, "the page looks blank: {non_white} of {} pixels not white", px.len());
    assert!(colours.len() > 200, "only {} distinct colours: the plots did not render", colours.len());
    let near = |c: [u8; 3]| px.iter().filter(|p| p.iter().zip(c).all(|(&a, b)| a.abs_diff(b) <= 12)).count();
    for (what, c) in [("engine", [255, 158, 74]), ("hand", [31, 90, 180]), ("error", [84, 39, 143]), ("tolerance", [214, 39, 40])] {
        let n = near(c);
        assert!(n > 300, "the {what} curves are not in the screenshot ({n} pixels of their colour)");
    }
    if let Ok(dir) = std::env::var("XVAL_SCREENSHOT_DIR") {
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::copy(&shot, Path::new(&dir).join("system.png")).unwrap();
        let overview = d.path().join("index.png");
        screenshot(&out.join("index.html"), &overview, &d.path().join("chromium-profile-2"));
        std::fs::copy(&overview, Path::new(&dir).join("index.png")).unwrap();
    }
}

/// CPU seconds (user + system, every process of the browser) and peak memory (MB, the largest
/// process) of headless Chromium opening `page`, laying it out and painting a screenshot of
/// the window, by GNU time.
fn browser_cost(page: &Path, profile: &Path) -> (f64, f64) {
    let o = Command::new("/usr/bin/time")
        .args([
            "-f",
            "xval-cost %U %S %M",
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
        ])
        .arg(format!("--window-size={WIDTH},{HEIGHT}"))
        .arg(format!("--screenshot={}", profile.with_extension("png").display()))
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(file_url(page))
        .stdin(Stdio::null())
        .output()
        .expect("/usr/bin/time runs chromium (Debian's `time`, installed by `make test`)");
    assert!(o.status.success(), "chromium failed: {}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    let line = err.lines().find(|l| l.starts_with("xval-cost ")).expect("GNU time's line");
    let v: Vec<f64> = line.split_whitespace().skip(1).map(|x| x.parse().unwrap()).collect();
    (v[0] + v[1], v[2] / 1024.0)
}

/// The browser budget on a full run's reports (issue 19): the overview opens in at most 3 s of
/// CPU and 300 MB, the largest system page in at most 5 s and 500 MB. `make test` runs it on
/// the gate's `validate all` reports (`XVAL_REPORTS=target/ci-reports`); it needs a full run,
/// so it is ignored in a plain `cargo test`.
#[test]
#[ignore = "needs a full run's reports: XVAL_REPORTS=<dir> (make test sets it)"]
fn a_full_runs_pages_open_within_the_browser_budget() {
    let dir = std::path::PathBuf::from(std::env::var("XVAL_REPORTS").expect("XVAL_REPORTS: a folder of a full run's reports"));
    let d = tempfile::tempdir().unwrap();
    let (cpu, mb) = browser_cost(&dir.join("index.html"), &d.path().join("p0"));
    println!("overview: {cpu:.2} s CPU, {mb:.0} MB peak");
    assert!(cpu <= 3.0 && mb <= 300.0, "the overview costs {cpu:.2} s and {mb:.0} MB (budget 3 s, 300 MB)");
    let mut pages: Vec<std::path::PathBuf> = std::fs::read_dir(dir.join("systems")).unwrap().map(|e| e.unwrap().path()).collect();
    pages.sort_by_key(|p| std::cmp::Reverse(std::fs::metadata(p).unwrap().len()));
    let largest = &pages[0];
    let (cpu, mb) = browser_cost(largest, &d.path().join("p1"));
    println!(
        "largest system page {} ({} bytes): {cpu:.2} s CPU, {mb:.0} MB peak",
        largest.display(),
        std::fs::metadata(largest).unwrap().len()
    );
    assert!(cpu <= 5.0 && mb <= 500.0, "{} costs {cpu:.2} s and {mb:.0} MB (budget 5 s, 500 MB)", largest.display());
    // The size budget: 30 MB for the 716 comparisons the suite had when issue 16 added its
    // generic runs, i.e. 41.9 kB per comparison (a comparison's CSV, plots and rows); the set may
    // grow with the comparisons it reports, not per comparison.
    let set = std::fs::canonicalize(dir.join(".reports")).unwrap();
    let total: u64 = walk_size(&set);
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    let n = summary["results"].as_array().map_or(0, |r| r.len());
    let budget = 30_000_000 * n.max(716) as u64 / 716;
    println!("report set: {:.1} MB for {n} comparisons (budget {:.1} MB)", total as f64 / 1e6, budget as f64 / 1e6);
    assert!(
        total <= budget,
        "the report set is {:.1} MB (budget {:.1} MB: 41.9 kB x {n} comparisons)",
        total as f64 / 1e6,
        budget as f64 / 1e6
    );
}

fn walk_size(p: &Path) -> u64 {
    std::fs::read_dir(p)
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| if p.is_dir() { walk_size(&p) } else { std::fs::metadata(&p).unwrap().len() })
        .sum()
}

#[test]
fn index_html_is_the_same_bytes_for_the_same_summary() {
    let d = tempfile::tempdir().unwrap();
    let run = |name: &str, jobs: &str| {
        let out = d.path().join(name);
        let o = Command::new(env!("CARGO_BIN_EXE_validate"))
            .args(["hw_p1", "--quiet", "--jobs", jobs, "--out", out.to_str().unwrap()])
            .output()
            .expect("validate runs");
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read(out.join("index.html")).unwrap()
    };
    assert!(run("a", "1") == run("b", "2"), "index.html differs between two runs");
}
