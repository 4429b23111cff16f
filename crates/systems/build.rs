//! Embeds every system's data file (`src/<id>.toml`) and MJCF model (`mjcf/<id>.xml` at the
//! workspace root) into the crate, so the installed binary carries its defaults and needs no
//! source tree (`validate --data-dir/--mjcf-dir` override them). Only the contents are embedded,
//! never a path.

use std::path::Path;

fn main() {
    let manifest = std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it");
    let dirs = [("DATA_FILES", Path::new(&manifest).join("src"), "toml"), ("MJCF_FILES", Path::new(&manifest).join("../../mjcf"), "xml")];
    let mut out = String::new();
    for (name, dir, ext) in dirs {
        println!("cargo:rerun-if-changed={}", dir.display());
        let mut files: Vec<_> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == ext))
            .collect();
        files.sort();
        out.push_str(&format!("/// Every `*.{ext}` the suite ships: (file name, contents).\npub static {name}: &[(&str, &[u8])] = &[\n"));
        for f in files {
            println!("cargo:rerun-if-changed={}", f.display());
            let file = f.file_name().unwrap().to_string_lossy().into_owned();
            out.push_str(&format!("    ({file:?}, include_bytes!({:?})),\n", f.canonicalize().unwrap().display().to_string()));
        }
        out.push_str("];\n");
    }
    std::fs::write(Path::new(&std::env::var("OUT_DIR").unwrap()).join("embedded.rs"), out).unwrap();
}
