//! `scaffold <id>`: writes the three files of a new system, copied from the teaching example
//! `example_pendulum` under the new id (CONTRIBUTING.md).
//!
//! The template is the example system's own files, embedded at build time, so what it writes is
//! known to compile and to validate (`tests/integration/example_system.rs`) until the newcomer edits it. It
//! never overwrites: if any of the three files exists it writes none and exits 2.

use clap::Parser;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

const TEMPLATE_ID: &str = "example_pendulum";
const TEMPLATE_STRUCT: &str = "ExamplePendulum";
const MJCF: &str = include_str!("../../mjcf/example_pendulum.xml");
const MODULE: &str = include_str!("../../crates/systems/src/example_pendulum.rs");
const DATA: &str = include_str!("../../crates/systems/src/example_pendulum.toml");

/// Exit code when nothing was written: a bad id, a file that exists, an unwritable folder
/// (usage errors from clap exit 2 as well).
const EXIT_REFUSED: u8 = 2;

/// Write mjcf/<id>.xml, crates/systems/src/<id>.rs and crates/systems/src/<id>.toml for a new
/// system, copied from the example pendulum, then print the lines to add to
/// crates/systems/src/lib.rs. Exit codes: 0 written, 2 refused (nothing written).
#[derive(Parser)]
#[command(name = "scaffold")]
struct Cli {
    /// The new system's id: the module name and the file stem (`[a-z][a-z0-9_]*`).
    id: String,
    /// The workspace root to write into.
    #[arg(long, default_value = env!("CARGO_MANIFEST_DIR"))]
    root: PathBuf,
}

/// Rust's keywords (strict and reserved, 2021 and 2024 editions) that the id pattern admits:
/// `pub mod fn;` would not compile.
const KEYWORDS: &[&str] = &[
    "abstract", "as", "async", "await", "become", "box", "break", "const", "continue", "crate", "do", "dyn", "else", "enum", "extern",
    "false", "final", "fn", "for", "gen", "if", "impl", "in", "let", "loop", "macro", "match", "mod", "move", "mut", "override", "priv",
    "pub", "ref", "return", "self", "static", "struct", "super", "trait", "true", "try", "type", "typeof", "unsafe", "unsized", "use",
    "virtual", "where", "while", "yield",
];

/// Prelude names a struct of the new module must not shadow.
const PRELUDE: &[&str] =
    &["Box", "Clone", "Copy", "Default", "Err", "None", "Ok", "Option", "Result", "Send", "Some", "String", "Sync", "Vec"];

fn check_id(id: &str) -> Result<(), String> {
    let mut chars = id.chars();
    match chars.next() {
        None => return Err("the id is empty".into()),
        Some(c) if !c.is_ascii_lowercase() => return Err(format!("`{id}`: an id starts with a lowercase letter (a-z)")),
        _ => {}
    }
    if let Some(c) = chars.find(|c| !(c.is_ascii_lowercase() || c.is_ascii_digit() || *c == '_')) {
        return Err(format!("`{id}`: `{c}` is not allowed; an id is lowercase letters, digits and `_` ([a-z][a-z0-9_]*)"));
    }
    if KEYWORDS.contains(&id) {
        return Err(format!("`{id}` is a Rust keyword and cannot name a module"));
    }
    Ok(())
}

/// Whether `word` occurs in `text` as a whole identifier.
fn has_word(text: &str, word: &str) -> bool {
    let ident = |c: char| c.is_ascii_alphanumeric() || c == '_';
    text.match_indices(word)
        .any(|(i, _)| !text[..i].chars().next_back().is_some_and(ident) && !text[i + word.len()..].chars().next().is_some_and(ident))
}

/// The system's struct name: the id in CamelCase (`hw_p1_cart` -> `HwP1Cart`), with `System`
/// appended where that would clash with a name the module already uses (`energy` -> `Energy`,
/// the trait it imports).
fn struct_name(id: &str) -> String {
    let camel: String = id
        .split('_')
        .map(|w| {
            let mut c = w.chars();
            c.next().map(|f| f.to_ascii_uppercase().to_string() + c.as_str()).unwrap_or_default()
        })
        .collect();
    if PRELUDE.contains(&camel.as_str()) || has_word(&MODULE.replace(TEMPLATE_STRUCT, ""), &camel) {
        camel + "System"
    } else {
        camel
    }
}

/// The three files: (path under the root, contents). Each starts with a note of where it came from.
fn files(id: &str) -> Vec<(PathBuf, String)> {
    let name = struct_name(id);
    let subst = |t: &str| t.replace(TEMPLATE_ID, id).replace(TEMPLATE_STRUCT, &name);
    let note = format!("scaffolded from {TEMPLATE_ID}: the example pendulum under the id `{id}`; replace its physics, values and docs with the spec's (CONTRIBUTING.md)");
    vec![
        (Path::new("mjcf").join(format!("{id}.xml")), format!("<!-- {note} -->\n{}", subst(MJCF))),
        (Path::new("crates/systems/src").join(format!("{id}.rs")), format!("//! ({note})\n{}", subst(MODULE))),
        (Path::new("crates/systems/src").join(format!("{id}.toml")), format!("# {note}\n{}", subst(DATA))),
    ]
}

fn scaffold(cli: &Cli) -> Result<Vec<PathBuf>, String> {
    check_id(&cli.id)?;
    let files = files(&cli.id);
    for (rel, _) in &files {
        let dir = cli.root.join(rel.parent().expect("a folder"));
        if !dir.is_dir() {
            return Err(format!("{}: no such folder; is {} the workspace root? (--root)", dir.display(), cli.root.display()));
        }
    }
    // Check all three before writing any, so a refusal leaves no partial scaffold.
    for (rel, _) in &files {
        let path = cli.root.join(rel);
        if path.exists() {
            return Err(format!("{}: already exists; refusing to overwrite it (nothing written)", path.display()));
        }
    }
    let mut written = vec![];
    for (rel, text) in &files {
        let path = cli.root.join(rel);
        // create_new: a file that appeared since the check is still not overwritten.
        let res = std::fs::OpenOptions::new().write(true).create_new(true).open(&path).and_then(|mut f| {
            use std::io::Write;
            f.write_all(text.as_bytes())
        });
        if let Err(e) = res {
            for w in &written {
                let _ = std::fs::remove_file(w);
            }
            return Err(format!("{}: cannot write: {e} (nothing written)", path.display()));
        }
        written.push(path);
    }
    Ok(written)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // Written with errors ignored: a closed stdout or stderr (`scaffold x | head`) must not turn
    // the files already written into a panic and exit 101.
    use std::io::Write as _;
    match scaffold(&cli) {
        Ok(written) => {
            let mut o = std::io::stdout().lock();
            for w in &written {
                let _ = writeln!(o, "wrote {}", w.display());
            }
            let id = &cli.id;
            let _ = writeln!(
                o,
                "\nNow register it in crates/systems/src/lib.rs, beside the other modules:\n\npub mod {id};\n\n\
                 and in `all()`, at its place in report order:\n\n        &{id}::SYSTEM,\n\n\
                 then run `cargo run --release --bin validate -- {id}` (CONTRIBUTING.md)."
            );
            ExitCode::SUCCESS
        }
        Err(m) => {
            let _ = writeln!(std::io::stderr().lock(), "scaffold: error: {m}");
            ExitCode::from(EXIT_REFUSED)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn struct_names() {
        assert_eq!(struct_name("hw_p1_cart"), "HwP1Cart");
        assert_eq!(struct_name("a__b"), "AB");
        // Names the template already uses get a suffix.
        assert_eq!(struct_name("energy"), "EnergySystem");
        assert_eq!(struct_name("project_energy"), "ProjectEnergySystem");
        assert_eq!(struct_name("system"), "SystemSystem");
        assert_eq!(struct_name("vec"), "VecSystem");
    }

    #[test]
    fn ids() {
        for ok in ["a", "hw_p9_new", "x2_"] {
            assert!(check_id(ok).is_ok(), "{ok}");
        }
        for bad in ["", "1a", "_a", "Ab", "a-b", "a b", "é", "fn", "type"] {
            assert!(check_id(bad).is_err(), "{bad}");
        }
    }
}
