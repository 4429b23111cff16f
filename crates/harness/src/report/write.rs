//! Writing files that may sit among a user's own: never through a name another process could
//! have planted, never losing the old file to an interrupted write.
//!
//! - A temporary file is created exclusively (`O_CREAT | O_EXCL`, which follows no link) under
//!   a name with random letters and this process's id: `.<name>.tmp<pid>.<random>`. The id lets
//!   a later run remove what a crashed one left ([`remove_stale_temps`]); the random part means
//!   no one can plant a link there in advance.
//! - A file that is a symbolic link is written at its target, which keeps its mode; a new file
//!   gets 0644.
//! - The temporary files this process has open are listed, so the interrupt handler removes them
//!   ([`remove_live_temps`]) before it exits.

use std::io::{self, Write};
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The temporary files of this process not yet renamed into place.
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The mode a new file gets: what `File::create` gives under the usual umask 022.
const NEW_MODE: u32 = 0o644;

/// The prefix of `name`'s temporary files made by process `pid`.
fn temp_prefix(name: &str, pid: u32) -> String {
    format!(".{name}.tmp{pid}.")
}

/// Where a write to `path` lands: `path` itself, or the file a symbolic link at `path` points
/// to (followed to its end; a link whose target does not exist yet is written at that target).
pub fn resolve(path: &Path) -> io::Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let t = std::fs::read_link(&p)?;
                p = match t.is_absolute() {
                    true => t,
                    false => p.parent().unwrap_or(Path::new(".")).join(t),
                };
            }
            _ => return Ok(p),
        }
    }
    Err(io::Error::other(format!("{}: too many levels of symbolic links", path.display())))
}

/// Writes `bytes` to `path` through an exclusive temporary file in the same folder and a rename,
/// so an interrupted run leaves the previous file whole (module doc: names, links, modes). No
/// fsync: the rename alone is what keeps an interrupted run (Ctrl-C, a kill, an error) from
/// leaving a partial file; fsync would add durability across a power loss, which reports that a
/// rerun regenerates do not need, and it cost 0.45 s per 120 MB of CSV here (measured), about
/// 1 % of a suite run.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let target = resolve(path)?;
    let dir = target.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = target.file_name().and_then(|n| n.to_str()).unwrap_or("report");
    let mode = std::fs::metadata(&target).map(|m| m.permissions().mode() & 0o7777).unwrap_or(NEW_MODE);
    let mut tmp = tempfile::Builder::new().prefix(&temp_prefix(name, std::process::id())).rand_bytes(8).tempfile_in(dir)?;
    let path_tmp = tmp.path().to_path_buf();
    LIVE.lock().unwrap_or_else(|p| p.into_inner()).push(path_tmp.clone());
    let res = (|| {
        tmp.write_all(bytes)?;
        tmp.as_file().set_permissions(std::fs::Permissions::from_mode(mode))?;
        tmp.persist(&target).map(|_| ()).map_err(|e| e.error)
    })();
    // Renamed or removed (a NamedTempFile not persisted removes itself): no longer ours to clean.
    LIVE.lock().unwrap_or_else(|p| p.into_inner()).retain(|p| *p != path_tmp);
    res
}

/// Makes a symbolic link to `target` under a fresh exclusive name in `dir` (`.<stem>.tmp<pid>.<random>`)
/// and renames it over `dir/name`: the swap of one name, atomic on POSIX.
pub fn replace_with_link(dir: &Path, name: &str, target: &Path) -> io::Result<()> {
    let tmp = tempfile::Builder::new()
        .prefix(&temp_prefix(name, std::process::id()))
        .rand_bytes(8)
        .make_in(dir, |p| std::os::unix::fs::symlink(target, p))?;
    tmp.persist(dir.join(name)).map(|_| ()).map_err(|e| e.error)
}

/// Removes the temporary files this process has open (the interrupt handler, before it exits).
pub fn remove_live_temps() {
    let live = LIVE.lock().unwrap_or_else(|p| p.into_inner());
    for p in live.iter() {
        let _ = std::fs::remove_file(p);
    }
}

/// The process id in a temporary file's name (`.summary.json.tmp123.Ab3dEf9Q`), if it is one.
pub fn temp_owner(name: &str) -> Option<u32> {
    let rest = name.strip_prefix('.')?;
    let (_, after) = rest.rsplit_once(".tmp")?;
    let (pid, random) = after.split_once('.')?;
    (!pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()) && !random.is_empty()).then(|| pid.parse().ok()).flatten()
}

/// Whether process `pid` is running.
fn alive(pid: u32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
}

/// Removes the temporary files of `name` in `dir` that processes no longer running left (a
/// crash, a kill -9): only files, only under `name`'s own temporary prefix.
pub fn remove_stale_temps(dir: &Path, name: &str) {
    let prefix = format!(".{name}.tmp");
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        if !n.starts_with(&prefix) {
            continue;
        }
        if let Some(pid) = temp_owner(&n) {
            let plain = e.file_type().is_ok_and(|t| t.is_file() || t.is_symlink());
            if plain && !alive(pid) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// Whether a file can be created in `dir`: an unnamed temporary file (`O_TMPFILE`, or a random
/// name removed at once), so the probe leaves nothing and follows no planted link.
pub fn writable(dir: &Path) -> io::Result<()> {
    tempfile::tempfile_in(dir).map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_whole_file_and_leaves_no_temp() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("summary.json");
        write_atomic(&p, b"old").unwrap();
        write_atomic(&p, b"new").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
        assert_eq!(std::fs::metadata(&p).unwrap().permissions().mode() & 0o777, NEW_MODE);
    }

    #[test]
    fn a_link_is_written_at_its_target_which_keeps_its_mode() {
        let d = tempfile::tempdir().unwrap();
        let target = d.path().join("real.json");
        std::fs::write(&target, "old").unwrap();
        std::fs::set_permissions(&target, std::fs::Permissions::from_mode(0o600)).unwrap();
        let link = d.path().join("baseline.json");
        std::os::unix::fs::symlink("real.json", &link).unwrap();
        write_atomic(&link, b"new").unwrap();
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link stays a link");
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        assert_eq!(std::fs::metadata(&target).unwrap().permissions().mode() & 0o777, 0o600);
    }

    #[test]
    fn a_planted_link_at_the_old_temporary_name_is_not_followed() {
        let d = tempfile::tempdir().unwrap();
        let victim = d.path().join("victim");
        std::fs::write(&victim, "mine").unwrap();
        // The names earlier versions used: the process id alone.
        let pid = std::process::id();
        for n in [format!(".summary.json.tmp{pid}"), format!(".validate-probe{pid}")] {
            std::os::unix::fs::symlink(&victim, d.path().join(n)).unwrap();
        }
        write_atomic(&d.path().join("summary.json"), b"report").unwrap();
        writable(d.path()).unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"mine");
    }

    #[test]
    fn temporaries_are_recognised_by_their_owner_and_dead_ones_removed() {
        assert_eq!(temp_owner(".summary.json.tmp123.Ab3dEf9Q"), Some(123));
        assert_eq!(temp_owner(".summary.json.tmp123"), None, "no random part: not one of ours");
        assert_eq!(temp_owner("summary.json"), None);
        assert_eq!(temp_owner(".reports"), None);
        let d = tempfile::tempdir().unwrap();
        let dead = d.path().join(".baseline.json.tmp4294967295.AAAAAAAA");
        let live = d.path().join(format!(".baseline.json.tmp{}.BBBBBBBB", std::process::id()));
        let other = d.path().join(".notes.txt.tmp4294967295.CCCCCCCC");
        for p in [&dead, &live, &other] {
            std::fs::write(p, "").unwrap();
        }
        remove_stale_temps(d.path(), "baseline.json");
        assert!(!dead.exists() && live.exists() && other.exists());
    }
}
