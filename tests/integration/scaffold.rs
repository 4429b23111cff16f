//! The `scaffold` binary: writes a new system's three files from the example pendulum into a
//! workspace root, never overwrites, and refuses bad ids; a refusal writes nothing.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const EXAMPLE_RS: &str = include_str!("../../crates/systems/src/example_pendulum.rs");
const EXAMPLE_TOML: &str = include_str!("../../crates/systems/src/example_pendulum.toml");
const EXAMPLE_XML: &str = include_str!("../../mjcf/example_pendulum.xml");

/// A temporary folder laid out like the workspace root (the two folders the scaffold writes into).
fn root() -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(d.path().join("mjcf")).unwrap();
    std::fs::create_dir_all(d.path().join("crates/systems/src")).unwrap();
    d
}

fn scaffold(root: &Path, id: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_scaffold")).arg(id).arg("--root").arg(root).output().unwrap()
}

fn paths(root: &Path, id: &str) -> [PathBuf; 3] {
    [
        root.join(format!("mjcf/{id}.xml")),
        root.join(format!("crates/systems/src/{id}.rs")),
        root.join(format!("crates/systems/src/{id}.toml")),
    ]
}

/// Every file below `root`, for "nothing was written".
fn listing(root: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    let mut todo = vec![root.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                todo.push(p);
            } else {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn writes_the_three_files_from_the_example_under_the_new_id() {
    let d = root();
    let out = scaffold(d.path(), "my_pendulum");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{out:?}");
    let [xml, rs, toml] = paths(d.path(), "my_pendulum");
    let read = |p: &Path| std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let (xml_t, rs_t, toml_t) = (read(&xml), read(&rs), read(&toml));
    assert!(rs_t.contains("const ID: &'static str = \"my_pendulum\";") && rs_t.contains("pub struct MyPendulum;"), "{rs_t}");
    assert!(xml_t.contains("<mujoco model=\"my_pendulum\">") && toml_t.starts_with("# scaffolded from example_pendulum"));
    for t in [&xml_t, &rs_t, &toml_t] {
        assert!(!t.contains("ExamplePendulum"), "the struct is renamed everywhere");
        assert_eq!(t.matches("example_pendulum").count(), 1, "the id is renamed everywhere but the provenance note");
    }
    // Apart from the note, each file is the example's own (which tests/example_system.rs
    // validates), with only the id and the struct name changed.
    let back = |t: &str| t.split_once('\n').unwrap().1.replace("my_pendulum", "example_pendulum").replace("MyPendulum", "ExamplePendulum");
    assert_eq!(back(&xml_t), EXAMPLE_XML);
    assert_eq!(back(&rs_t), EXAMPLE_RS);
    assert_eq!(back(&toml_t), EXAMPLE_TOML);
    // MuJoCo loads the model as written.
    mujoco::Model::from_xml_file(&xml).unwrap();
    // The two lines the newcomer adds to lib.rs.
    assert!(stdout.contains("\npub mod my_pendulum;\n") && stdout.contains("&my_pendulum::SYSTEM,"), "{stdout}");
}

#[test]
fn a_second_run_refuses_with_exit_2_and_leaves_the_files_unchanged() {
    let d = root();
    assert!(scaffold(d.path(), "twice").status.success());
    // Mark each file, so an overwrite with identical text would still be seen.
    let files = paths(d.path(), "twice");
    for p in &files {
        let mut t = std::fs::read_to_string(p).unwrap();
        t.push_str("edited by hand\n");
        std::fs::write(p, t).unwrap();
    }
    let out = scaffold(d.path(), "twice");
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("twice.xml") && err.contains("already exists"), "names the file: {err}");
    for p in &files {
        assert!(std::fs::read_to_string(p).unwrap().ends_with("edited by hand\n"), "{} was overwritten", p.display());
    }
}

#[test]
fn one_existing_file_is_enough_to_refuse_and_nothing_is_written() {
    let d = root();
    let [_, _, toml] = paths(d.path(), "half");
    std::fs::write(&toml, "mine\n").unwrap();
    let out = scaffold(d.path(), "half");
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("half.toml"));
    assert_eq!(listing(d.path()), vec![toml.clone()], "no partial scaffold");
    assert_eq!(std::fs::read_to_string(&toml).unwrap(), "mine\n");
}

#[test]
fn bad_ids_and_a_wrong_root_are_refused_with_exit_2() {
    let d = root();
    for id in ["", "1st", "_x", "My_system", "my-system", "a.b", "../escape", "fn"] {
        let out = scaffold(d.path(), id);
        assert_eq!(out.status.code(), Some(2), "`{id}`: {out:?}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("scaffold: error"), "`{id}`: {out:?}");
    }
    assert!(listing(d.path()).is_empty(), "nothing written for a bad id");
    let bare = tempfile::tempdir().unwrap();
    let out = scaffold(bare.path(), "fine");
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("workspace root"), "{out:?}");
    assert!(listing(bare.path()).is_empty());
}

#[test]
fn the_struct_name_never_shadows_a_name_the_module_uses() {
    let d = root();
    assert!(scaffold(d.path(), "energy").status.success());
    let rs = std::fs::read_to_string(&paths(d.path(), "energy")[1]).unwrap();
    assert!(rs.contains("pub struct EnergySystem;") && rs.contains("impl System for EnergySystem"), "{rs}");
}
