//! The binary is an installable tool: it carries its data files and models, and holds no path of
//! the tree it was built in. Copied to a temporary folder and run from another working
//! directory, with no `--data-dir` or `--mjcf-dir`, it gives the `summary.json` that the source
//! tree's inputs give.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A summary without what differs from run to run (the measured seconds).
fn steady(mut v: Value) -> Value {
    fn strip(v: &mut Value) {
        match v {
            Value::Object(m) => {
                m.retain(|k, _| !k.ends_with("seconds"));
                m.values_mut().for_each(strip);
            }
            Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    strip(&mut v);
    v
}

fn summary(out: &Path) -> Value {
    steady(serde_json::from_slice(&std::fs::read(out.join("summary.json")).expect("summary.json")).unwrap())
}

#[test]
fn the_binary_holds_no_path_of_its_build_tree() {
    let bytes = std::fs::read(env!("CARGO_BIN_EXE_validate")).unwrap();
    let tree = std::fs::canonicalize(repo()).unwrap();
    for p in [tree.display().to_string(), repo().display().to_string()] {
        let hit = bytes.windows(p.len()).position(|w| w == p.as_bytes());
        assert!(hit.is_none(), "the binary holds the build tree's path {p} at byte {hit:?}");
    }
}

#[test]
fn a_copied_binary_runs_without_the_source_tree() {
    let tmp = tempfile::tempdir().unwrap();
    let (bin, cwd) = (tmp.path().join("bin"), tmp.path().join("elsewhere"));
    std::fs::create_dir_all(&bin).unwrap();
    std::fs::create_dir_all(&cwd).unwrap();
    let copy = bin.join("validate");
    std::fs::copy(env!("CARGO_BIN_EXE_validate"), &copy).unwrap();
    let child = Command::new(&copy)
        .args(["hw_p4", "lab1", "--quiet", "--out"])
        .arg(tmp.path().join("a"))
        .current_dir(&cwd)
        .env("HOME", tmp.path())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let installed = child.wait_with_output().unwrap();
    assert_eq!(installed.status.code(), Some(0), "{}", String::from_utf8_lossy(&installed.stderr));
    let from_tree = Command::new(env!("CARGO_BIN_EXE_validate"))
        .args(["hw_p4", "lab1", "--quiet", "--out"])
        .arg(tmp.path().join("b"))
        .arg("--data-dir")
        .arg(repo().join("crates/systems/src"))
        .arg("--mjcf-dir")
        .arg(repo().join("mjcf"))
        .output()
        .unwrap();
    assert_eq!(from_tree.status.code(), Some(0), "{}", String::from_utf8_lossy(&from_tree.stderr));
    assert!(summary(&tmp.path().join("a")) == summary(&tmp.path().join("b")), "the installed binary's summary.json differs");
    assert_eq!(std::fs::read_dir(&cwd).unwrap().count(), 0, "nothing written to the working directory");
    let left: Vec<_> = std::fs::read_dir(std::env::temp_dir())
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&format!("xval-inputs-{pid}-")))
        .collect();
    assert!(left.is_empty(), "the built-in inputs' folder is removed at the end: {left:?}");
}
