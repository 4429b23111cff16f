//! Reading an input file (a data file, an MJCF model, a baseline) safely: it must be a regular
//! file (a FIFO would block the run forever, a link to `/dev/zero` would read until memory runs
//! out), readable, and no larger than its kind's limit. Every message says what the file is,
//! never just "not found".

use std::io::Read;
use std::path::Path;

/// Largest data file (`<id>.toml`) read: the largest of the 17 is 63 KB; 1 MiB is 16 times that.
pub const MAX_DATA_BYTES: u64 = 1 << 20;
/// Largest MJCF model read: the largest of the 17 is 4 KB; 1 MiB leaves room for any
/// hand-written model of a course system.
pub const MAX_MJCF_BYTES: u64 = 1 << 20;
/// Largest baseline read: the committed one is 0.26 MB for 716 comparisons (about 360 bytes
/// each); 64 MiB holds 180,000 comparisons.
pub const MAX_BASELINE_BYTES: u64 = 64 << 20;

/// Checks that `path` names a readable regular file of at most `limit` bytes (following links)
/// and reads it. The error is a predicate (`not found`, `is not a regular file (it is a named
/// pipe)`) that the caller puts after what the file is (`MJCF file not found`).
pub fn read(path: &Path, limit: u64) -> Result<Vec<u8>, String> {
    let meta = std::fs::metadata(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => "not found".to_string(),
        std::io::ErrorKind::PermissionDenied => "cannot be read: permission denied".to_string(),
        _ => format!("cannot be read: {e}"),
    })?;
    let ft = meta.file_type();
    if !ft.is_file() {
        return Err(format!("is not a regular file (it is {})", kind(&ft)));
    }
    if meta.len() > limit {
        return Err(format!("is {} bytes, more than the {limit} bytes such a file may have", meta.len()));
    }
    let f = std::fs::File::open(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::PermissionDenied => "cannot be read: permission denied".to_string(),
        _ => format!("cannot be read: {e}"),
    })?;
    // The size is read again through the open file: a file that grew since the check is still
    // cut at the limit, and one over it refused.
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    f.take(limit + 1).read_to_end(&mut bytes).map_err(|e| format!("cannot be read: {e}"))?;
    if bytes.len() as u64 > limit {
        return Err(format!("is more than the {limit} bytes such a file may have"));
    }
    Ok(bytes)
}

/// [`read`], as UTF-8 text.
pub fn read_text(path: &Path, limit: u64) -> Result<String, String> {
    String::from_utf8(read(path, limit)?).map_err(|e| format!("is not UTF-8 text (byte {} is invalid)", e.utf8_error().valid_up_to()))
}

fn kind(ft: &std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if ft.is_dir() {
        "a directory"
    } else if ft.is_fifo() {
        "a named pipe"
    } else if ft.is_char_device() {
        "a character device"
    } else if ft.is_block_device() {
        "a block device"
    } else if ft.is_socket() {
        "a socket"
    } else {
        "not a file"
    }
}

/// Largest file an MJCF model may load besides itself (a mesh, texture, height field or skin):
/// the course models load none; 16 MiB holds a detailed mesh of a course part.
pub const MAX_ASSET_BYTES: u64 = 16 << 20;
/// Deepest chain of `<include>`s followed (MuJoCo refuses a cycle; this bounds the scan).
const MAX_INCLUDE_DEPTH: usize = 16;

/// The MJCF elements whose `file` attribute MuJoCo opens, with the limit for that kind of file
/// and the `<compiler>` attribute that names their folder (`None`: the model's own folder).
const FILE_ELEMENTS: [(&str, u64, Option<&str>); 5] = [
    ("include", MAX_MJCF_BYTES, None),
    ("mesh", MAX_ASSET_BYTES, Some("meshdir")),
    ("skin", MAX_ASSET_BYTES, Some("meshdir")),
    ("texture", MAX_ASSET_BYTES, Some("texturedir")),
    ("hfield", MAX_ASSET_BYTES, Some("assetdir")),
];

/// Checks every file an MJCF model would make MuJoCo open (its `<include>`s, followed, and its
/// meshes, skins, textures and height fields) through the same guards as the model itself
/// ([`read`]: a regular file within its kind's limit, so a named pipe cannot hang the run), and
/// that each lies inside `models` (the models folder): a model that reaches outside it would be
/// checked against files the suite does not ship. The message names the element and the path.
/// Also that every body's mass is stated, by an `<inertial>` or by its geoms' own `mass` (fin_p4's
/// disk: the inertia of the spec's shape), and that the compiler does not override an
/// `<inertial>` from the geoms: the spec's masses are the physics, and a geom's default density
/// would put another in their place without a word.
pub fn check_mjcf_files(model: &Path, models: &Path) -> Result<(), String> {
    let root = std::fs::canonicalize(models).map_err(|e| format!("the models folder {}: {e}", models.display()))?;
    scan(model, &root, 0)
}

fn scan(file: &Path, root: &Path, depth: usize) -> Result<(), String> {
    use quick_xml::events::Event;
    let text = read_text(file, MAX_MJCF_BYTES).map_err(|e| format!("{}: {e}", file.display()))?;
    let dir = file.parent().unwrap_or(Path::new("."));
    let mut reader = quick_xml::Reader::from_str(&text);
    let mut dirs: std::collections::BTreeMap<&str, String> = std::collections::BTreeMap::new();
    let mut found: Vec<(String, String)> = vec![];
    // The open <body> elements: each one's name, whether it states an <inertial>, and its own
    // geoms that state no mass (MuJoCo gives those 1000 kg/m^3 of their volume).
    let mut bodies: Vec<(String, bool, usize, Vec<String>)> = vec![];
    loop {
        let event = reader.read_event();
        let attr = |e: &quick_xml::events::BytesStart, k: &[u8]| {
            e.attributes().flatten().find(|a| a.key.as_ref() == k).map(|a| String::from_utf8_lossy(&a.value).into_owned())
        };
        match &event {
            Ok(Event::Start(e)) if e.name().as_ref() == b"body" => bodies.push((attr(e, b"name").unwrap_or_default(), false, 0, vec![])),
            Ok(Event::Start(e) | Event::Empty(e)) if e.name().as_ref() == b"geom" => {
                if let Some(b) = bodies.last_mut() {
                    b.2 += 1;
                    if attr(e, b"mass").is_none() {
                        // An unnamed geom by its place among the body's own.
                        b.3.push(
                            attr(e, b"name")
                                .map(|n| format!("<geom name=\"{}\">", n.escape_debug()))
                                .unwrap_or_else(|| format!("geom {}", b.2)),
                        );
                    }
                }
            }
            Ok(Event::End(e)) if e.name().as_ref() == b"body" => {
                if let Some((name, false, _, unmassed)) = bodies.pop() {
                    if let Some(g) = unmassed.first() {
                        return Err(format!(
                            "<body name=\"{}\"> has no <inertial> and its {g} no mass: MuJoCo would give the body the geom's volume at 1000 kg/m^3 (or its density), not the spec's mass; give the geom the spec's mass=\"...\" or the body an <inertial>",
                            name.escape_debug()
                        ));
                    }
                }
            }
            _ => {}
        }
        match event {
            Ok(Event::Start(e) | Event::Empty(e)) => {
                let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                if name == "inertial" {
                    if let Some(b) = bodies.last_mut() {
                        b.1 = true;
                    }
                }
                for a in e.attributes().flatten() {
                    let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
                    let value = a.normalized_value(quick_xml::XmlVersion::Implicit1_0).map(|v| v.into_owned()).unwrap_or_default();
                    if name == "compiler" && key == "inertiafromgeom" && value == "true" {
                        return Err("<compiler inertiafromgeom=\"true\">: MuJoCo would replace every body's <inertial> by its geoms' mass and inertia, not the spec's; leave it at \"auto\"".into());
                    }
                    if name == "compiler" {
                        for d in ["meshdir", "texturedir", "assetdir"] {
                            if key == d {
                                dirs.insert(d, value.clone());
                            }
                        }
                    } else if key == "file" && FILE_ELEMENTS.iter().any(|(el, _, _)| *el == name) {
                        found.push((name.clone(), value));
                    }
                }
            }
            Ok(Event::Eof) => break,
            // A model that is not well-formed XML is MuJoCo's to report, with its line.
            Err(_) => return Ok(()),
            Ok(_) => {}
        }
    }
    for (element, value) in found {
        let (_, limit, dir_attr) = FILE_ELEMENTS.iter().find(|(el, _, _)| *el == element).expect("listed");
        let base = match dir_attr.and_then(|d| dirs.get(d)) {
            Some(sub) => dir.join(sub),
            None => dir.to_path_buf(),
        };
        let path = base.join(&value);
        let what = format!("<{element} file=\"{}\"> ({})", value.escape_debug(), path.display());
        let bytes_ok = read(&path, *limit).map(|_| ()).map_err(|e| format!("{what}: the file {e}"));
        bytes_ok?;
        let real = std::fs::canonicalize(&path).map_err(|e| format!("{what}: {e}"))?;
        if !real.starts_with(root) {
            return Err(format!("{what} is outside the models folder {}: a model loads only files shipped beside it", root.display()));
        }
        if element == "include" {
            if depth >= MAX_INCLUDE_DEPTH {
                return Err(format!("{what}: includes nest deeper than {MAX_INCLUDE_DEPTH}"));
            }
            scan(&path, root, depth + 1)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_what_is_not_a_small_regular_file() {
        let d = tempfile::tempdir().unwrap();
        let f = d.path().join("a.toml");
        std::fs::write(&f, "x = 1").unwrap();
        assert_eq!(read_text(&f, 100).unwrap(), "x = 1");
        assert_eq!(read(&f, 4).unwrap_err(), "is 5 bytes, more than the 4 bytes such a file may have");
        assert_eq!(read(&d.path().join("none"), 9).unwrap_err(), "not found");
        assert!(read(d.path(), 9).unwrap_err().contains("a directory"));
        let zero = d.path().join("zero");
        std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
        assert!(read(&zero, 9).unwrap_err().contains("a character device"));
        std::fs::write(&f, [0xff, 0xfe]).unwrap();
        assert!(read_text(&f, 9).unwrap_err().contains("not UTF-8"));
    }
}
