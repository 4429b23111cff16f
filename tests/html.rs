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
    let page = out.join("index.html");
    let html = std::fs::read_to_string(&page).expect("index.html written");
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let results = s["results"].as_array().unwrap();
    assert!(!results.is_empty());

    // One L2 figure per comparison with a trajectory, one L3 figure per ladder with a finite rung.
    let l2 = results.iter().filter(|r| r["l2"]["points"].as_u64().unwrap_or(0) >= 2).count();
    let l3 = results
        .iter()
        .filter(|r| r["l3"]["rungs"].as_array().is_some_and(|g| g.iter().any(|g| g["max_rel_error"].is_number())))
        .count();
    assert_eq!(l2, results.len(), "every hw_p1 comparison has a trajectory");
    assert!(l3 > 0);
    assert_eq!(html.matches("<svg").count(), l2 + l3, "one <svg> per plot the summary implies");
    assert_eq!(html.matches("</svg>").count(), l2 + l3);
    assert_eq!(html.matches("data-plot=\"l2\"").count(), l2);
    assert_eq!(html.matches("data-plot=\"l3\"").count(), l3);
    // Each L2 figure has a panel per signal for both sides and the error: 3 curves + tolerance each.
    let signals = results[0]["l2"]["components"].as_array().unwrap().len();
    assert!(html.matches("<polyline").count() >= l2 * signals * 4);
    // The L3 figure prints the fitted order.
    assert!(html.contains("L3 ladder: fitted order"));

    // A section per comparison; every link on the page lands on an id that exists.
    assert_eq!(html.matches("<section class=\"cmp").count(), results.len());
    let ids: BTreeSet<String> = attr_values(&html, "id").into_iter().collect();
    let hrefs = attr_values(&html, "href");
    assert!(hrefs.len() > results.len() * 2, "the table links each row (stage and run) to its comparison");
    for h in &hrefs {
        let target = h.strip_prefix('#').unwrap_or_else(|| panic!("a link off the page: {h}"));
        assert!(ids.contains(target), "link to a missing anchor #{target}");
    }
    for r in results {
        let row = format!("<code>{}</code></a></td><td><a href=\"#", r["stage"].as_str().unwrap());
        assert!(html.contains(&row), "the table has a linked row for {}", r["stage"]);
    }
    // The chain lists the stages in derivation order.
    let chain_html = &html[html.find("<ol class=\"chain\">").unwrap()..];
    let chain_html = &chain_html[..chain_html.find("</ol>").unwrap()];
    let mut at = 0;
    for link in s["systems"][0]["chain"].as_array().unwrap() {
        let needle = format!("><code>{}</code></a>", link["stage"].as_str().unwrap());
        let i = chain_html[at..].find(&needle).unwrap_or_else(|| panic!("chain lacks {needle} after byte {at}"));
        at += i + needle.len();
    }
    assert!(!html.contains("Some(") && !html.contains("None"), "a Rust Debug form leaked into the page");
    // The first departing stage is marked in the chain.
    let dep = s["systems"][0]["first_departing"]["stage"].as_str().expect("hw_p1 has a departing stage");
    assert!(html.contains("chip disagrees first"), "first departing stage {dep} marked");

    // Self-contained: nothing fetched from anywhere.
    let without_ns = html.replace("xmlns=\"http://www.w3.org/2000/svg\"", "");
    for bad in ["http://", "https://", "<script", "<link", "@import", "url("] {
        assert!(!without_ns.contains(bad), "the page refers to something outside it: {bad}");
    }

    // Rendered: a PNG of the window's size, not blank, with the plots' colours in it.
    let shot = d.path().join("index.png");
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
    // The curves' own colours (engine orange, hand blue, error purple, tolerance red) are drawn.
    let near = |c: [u8; 3]| px.iter().filter(|p| p.iter().zip(c).all(|(&a, b)| a.abs_diff(b) <= 12)).count();
    for (what, c) in [("engine", [255, 158, 74]), ("hand", [31, 90, 180]), ("error", [84, 39, 143]), ("tolerance", [214, 39, 40])] {
        let n = near(c);
        assert!(n > 300, "the {what} curves are not in the screenshot ({n} pixels of their colour)");
    }
    // Kept for a person to look at when the test is run by hand.
    if let Ok(dir) = std::env::var("XVAL_SCREENSHOT_DIR") {
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::copy(&shot, Path::new(&dir).join("index.png")).unwrap();
        std::fs::copy(&page, Path::new(&dir).join("index.html")).unwrap();
    }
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
