//! The report folder (`--out`): one report set that changes as one unit, all old or all new.
//!
//! A run writes its whole set into a fresh hidden folder, `.reports.<stamp>`, and then swaps it
//! in with one `rename` of the link `.reports` (atomic on POSIX). The names a person opens
//! (`summary.json`, `index.html`, `csv/`, ...) are fixed links into `.reports/`, so at every
//! instant, even across a `kill -9`, they all show one run's set. The previous set is removed
//! after the swap, so the folder holds exactly what its `summary.json` describes: CSVs of
//! earlier runs (other systems, renamed runs) go with their set.
//!
//! Two runs on one folder: the write phase holds an exclusive `flock` on the folder itself (no
//! lock file), so a second run waits there, saying so, for the few seconds the first takes to
//! write; the computation before it runs in parallel. Under the lock, whatever an earlier run
//! left (a staging folder of a killed run, a temporary file of a dead process) is removed.
//!
//! **The folder is the suite's own.** A run writes only into a folder that is missing, empty,
//! or marked as a report folder by an earlier run (the file [`MARK`]; report folders of older
//! versions, which have the `.reports` link, are marked on first use). Any other folder is
//! refused before the work starts ([`claim`]), so a mistyped `--out` never loses a user's
//! files. Inside a marked folder, the entries the suite removes or replaces are its own: set
//! folders (`.reports.*`), the names its sets link, and temporary files of dead processes.
//! Other files there (the committed `reports/baseline.json` and `README.md`) are not part of
//! the set and are never touched.
//!
//! **States a user or a copy leaves** are recovered under the lock before the new set is staged:
//! a folder copied with `cp -rL` (the `.reports` link became a folder, the names plain files), a
//! current set folder deleted by hand, a `--out` removed while the run computed (made again).

use crate::report::write::{replace_with_link, temp_owner};
use std::fs::File;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The names every report set has, each a link into [`CURRENT`]; a set may have more (every
/// top-level entry of the set folder gets its link).
pub const SET: [&str; 5] = ["summary.json", "summary.md", "index.html", "junit.xml", "csv"];
/// The link to the current set's folder.
pub const CURRENT: &str = ".reports";
/// Every set folder is named `.reports.<stamp>`.
const SET_PREFIX: &str = ".reports.";
/// The file that marks a folder as a report folder of this suite.
pub const MARK: &str = ".xval-reports";
const MARK_TEXT: &str = "This folder is a report folder of eme121-xval (`validate --out`). Each run replaces the report set \
in it (the `.reports` link and the names linked into it); other files here are never touched.\n";

/// Makes `dir` a report folder of the suite, or says why it cannot be one (module doc): a
/// missing folder is created, an empty one or an older version's report folder is marked, a
/// marked one is taken as it is, anything else is refused with the entries that are not ours.
pub fn claim(dir: &Path) -> Result<(), String> {
    match std::fs::symlink_metadata(dir) {
        // Missing (or under a path that cannot hold it: a file on the way): made, or why not.
        Err(_) => {
            std::fs::create_dir_all(dir).map_err(|e| format!("cannot create: {e}"))?;
        }
        Ok(_) => match std::fs::metadata(dir) {
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                return Err("a symbolic link whose target does not exist".into());
            }
            Err(e) if e.raw_os_error() == Some(40) => return Err("a loop of symbolic links".into()),
            Err(e) => return Err(e.to_string()),
            Ok(m) if !m.is_dir() => return Err("not a directory".into()),
            Ok(_) => {}
        },
    }
    if dir.join(MARK).is_file() {
        return Ok(());
    }
    let entries: Vec<String> = std::fs::read_dir(dir)
        .map_err(|e| format!("cannot read: {e}"))?
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    // A report folder of a version before the mark: its `.reports` links to a set folder.
    let older = std::fs::read_link(dir.join(CURRENT)).is_ok_and(|t| t.to_string_lossy().starts_with(SET_PREFIX));
    if !entries.is_empty() && !older {
        let mut shown: Vec<String> = entries.iter().take(3).map(|e| format!("`{}`", e.escape_debug())).collect();
        if entries.len() > 3 {
            shown.push(format!("and {} more", entries.len() - 3));
        }
        return Err(format!(
            "not a report folder of this suite: it holds {} (no `{MARK}` from an earlier run). The suite writes only into a new or \
             empty folder, or one it wrote before, so it never removes a file of yours: choose another --out",
            shown.join(", ")
        ));
    }
    std::fs::write(dir.join(MARK), MARK_TEXT).map_err(|e| format!("cannot mark it as a report folder: {e}"))
}

/// Where the write phase stands, for an interrupt: the handler takes this lock, so a swap is
/// either done or not started when it reports which set the folder holds.
#[derive(Debug)]
enum Phase {
    Computing,
    Staging(PathBuf),
    Swapped,
}

static PHASE: Mutex<Phase> = Mutex::new(Phase::Computing);

/// What an interrupt leaves: called by the signal handler, which exits right after. It removes
/// this run's staging folder (best effort: the next run removes what is left) and says whether
/// the new set was already swapped in. The phase stays locked, so no swap can start after it.
pub fn on_interrupt() -> bool {
    // Writers check this before each file ([`interrupted`]), so none starts after it is set.
    STOPPED.store(true, std::sync::atomic::Ordering::SeqCst);
    let guard = PHASE.lock().unwrap_or_else(|p| p.into_inner());
    let swapped = matches!(*guard, Phase::Swapped);
    if let Phase::Staging(dir) = &*guard {
        // A writer that passed its check just before the flag may still create a folder or a
        // file while the staging folder is removed (a rayon renderer): remove until it stays
        // gone for a few milliseconds (a file write is far shorter).
        let mut gone = 0;
        for _ in 0..100 {
            let _ = std::fs::remove_dir_all(dir);
            gone = if dir.exists() { 0 } else { gone + 1 };
            if gone == 3 {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
    }
    std::mem::forget(guard);
    swapped
}

static STOPPED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether an interrupt is being handled: a writer then writes nothing more.
pub fn interrupted() -> bool {
    STOPPED.load(std::sync::atomic::Ordering::SeqCst)
}

/// A locked report folder.
pub struct Folder {
    dir: PathBuf,
    _lock: File,
}

/// A set being written: files go under [`Staged::path`]; nothing is visible until
/// [`Staged::commit`].
pub struct Staged<'f> {
    folder: &'f Folder,
    name: String,
    swapped: bool,
}

impl Folder {
    /// Takes the folder's exclusive lock, calling `waiting` first if another run holds it. The
    /// folder is claimed again ([`claim`]): a folder removed while the run computed is made
    /// again, so the run's results are not lost to it.
    pub fn lock(dir: &Path, waiting: impl FnOnce()) -> io::Result<Folder> {
        claim(dir).map_err(io::Error::other)?;
        let f = File::open(dir)?;
        match f.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                waiting();
                f.lock()?;
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(e),
        }
        let folder = Folder { dir: dir.to_path_buf(), _lock: f };
        folder.remove_stale();
        Ok(folder)
    }

    /// Removes what earlier runs left: every set folder but the current one, a `.reports` that
    /// is a folder (a `cp -rL` copy of a set, which the link to the new set could not replace),
    /// a `.reports` link to a set folder that is gone, and the temporary files of processes that
    /// no longer run.
    fn remove_stale(&self) {
        let here = self.dir.join(CURRENT);
        match std::fs::symlink_metadata(&here) {
            Ok(m) if m.is_dir() => {
                let _ = std::fs::remove_dir_all(&here);
            }
            Ok(m) if m.file_type().is_symlink() && !here.exists() => {
                let _ = std::fs::remove_file(&here);
            }
            _ => {}
        }
        let current = std::fs::read_link(&here).ok();
        for e in std::fs::read_dir(&self.dir).into_iter().flatten().flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let p = e.path();
            if name.starts_with(SET_PREFIX) && current.as_deref() != Some(Path::new(&name)) {
                let _ = if p.is_dir() && !p.is_symlink() { std::fs::remove_dir_all(&p) } else { std::fs::remove_file(&p) };
            } else if let Some(pid) = temp_owner(&name) {
                if !Path::new(&format!("/proc/{pid}")).exists() && !p.is_dir() {
                    let _ = std::fs::remove_file(&p);
                }
            }
        }
    }

    /// A new, empty set folder.
    pub fn stage(&self) -> io::Result<Staged<'_>> {
        let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0);
        let name = format!("{SET_PREFIX}{nanos}-{}", std::process::id());
        let path = self.dir.join(&name);
        std::fs::create_dir(&path)?;
        *PHASE.lock().unwrap_or_else(|p| p.into_inner()) = Phase::Staging(path);
        Ok(Staged { folder: self, name, swapped: false })
    }

    /// The path a set's file `csv/<system>/<name>` will have under this folder, with the
    /// longest stamp a set folder can get, checked before any work against the system's limits.
    pub fn longest_path(dir: &Path, system: &str, name: &str) -> PathBuf {
        dir.join(format!("{SET_PREFIX}{}-{}", u128::MAX, u32::MAX)).join("csv").join(system).join(name)
    }
}

impl Staged<'_> {
    pub fn path(&self) -> PathBuf {
        self.folder.dir.join(&self.name)
    }

    /// Swaps the staged set in (one rename), points every name of [`SET`] into it, and removes
    /// the previous set.
    pub fn commit(mut self) -> io::Result<()> {
        let dir = &self.folder.dir;
        let previous = std::fs::read_link(dir.join(CURRENT)).ok();
        // Names that are not yet links into `.reports/`: absent ones are linked before the swap
        // (so a first set appears at once); anything else (the plain files and `csv/` folder of a
        // report folder written by an older version) is replaced after it.
        let mut legacy = vec![];
        let mut names: Vec<String> =
            std::fs::read_dir(self.path())?.map(|e| e.map(|e| e.file_name().to_string_lossy().into_owned())).collect::<io::Result<_>>()?;
        names.sort();
        for n in &names {
            let target = Path::new(CURRENT).join(n);
            match std::fs::symlink_metadata(dir.join(n)) {
                Ok(m) if m.file_type().is_symlink() && std::fs::read_link(dir.join(n))? == target => {}
                Err(e) if e.kind() == io::ErrorKind::NotFound => replace_with_link(dir, n, &target)?,
                Ok(m) => legacy.push((n.as_str(), m.is_dir())),
                Err(e) => return Err(e),
            }
        }
        {
            let mut phase = PHASE.lock().unwrap_or_else(|p| p.into_inner());
            replace_with_link(dir, CURRENT, Path::new(&self.name))?;
            *phase = Phase::Swapped;
            self.swapped = true;
        }
        for (n, is_dir) in legacy {
            if is_dir {
                let aside = dir.join(format!("{SET_PREFIX}legacy-{n}-{}", std::process::id()));
                std::fs::rename(dir.join(n), &aside)?;
                replace_with_link(dir, n, &Path::new(CURRENT).join(n))?;
                std::fs::remove_dir_all(aside)?;
            } else {
                replace_with_link(dir, n, &Path::new(CURRENT).join(n))?;
            }
        }
        // Links into `.reports/` of names the new set does not have (a file an earlier version
        // of the set had) would dangle: removed.
        for e in std::fs::read_dir(dir)?.flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            let ours = std::fs::read_link(e.path()).is_ok_and(|t| t.parent() == Some(Path::new(CURRENT)));
            if ours && !names.contains(&n) {
                std::fs::remove_file(e.path())?;
            }
        }
        if let Some(p) = previous.filter(|p| p != Path::new(&self.name)) {
            // Only a set folder of ours: `.reports` pointing elsewhere is not removed.
            // Already gone (deleted by hand) is as good as removed.
            if p.components().count() == 1 && p.to_string_lossy().starts_with(SET_PREFIX) {
                match std::fs::remove_dir_all(dir.join(p)) {
                    Err(e) if e.kind() != io::ErrorKind::NotFound => return Err(e),
                    _ => {}
                }
            }
        }
        Ok(())
    }
}

impl Drop for Staged<'_> {
    /// A set that was not committed (a write failed) is removed, leaving the previous one.
    fn drop(&mut self) {
        if self.swapped {
            return;
        }
        let mut phase = PHASE.lock().unwrap_or_else(|p| p.into_inner());
        let _ = std::fs::remove_dir_all(self.path());
        if matches!(&*phase, Phase::Staging(p) if *p == self.path()) {
            *phase = Phase::Computing;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set_of(dir: &Path, tag: &str) {
        let f = Folder::lock(dir, || panic!("nobody else holds it")).unwrap();
        let s = f.stage().unwrap();
        for n in &SET[..4] {
            std::fs::write(s.path().join(n), tag).unwrap();
        }
        std::fs::create_dir(s.path().join("csv")).unwrap();
        std::fs::write(s.path().join("csv").join(format!("{tag}.csv")), tag).unwrap();
        s.commit().unwrap();
    }

    #[test]
    fn a_set_replaces_the_previous_one_whole() {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join(MARK), MARK_TEXT).unwrap();
        std::fs::write(d.path().join("baseline.json"), "kept").unwrap();
        // A marked folder holding plain files and a csv folder with a stale CSV (what `cp -rL`
        // of a report folder leaves, and what versions before the links wrote).
        std::fs::write(d.path().join("summary.json"), "legacy").unwrap();
        std::fs::create_dir(d.path().join("csv")).unwrap();
        std::fs::write(d.path().join("csv/stale.csv"), "legacy").unwrap();
        set_of(d.path(), "one");
        set_of(d.path(), "two");
        for n in &SET[..4] {
            assert_eq!(std::fs::read_to_string(d.path().join(n)).unwrap(), "two");
        }
        let csvs: Vec<_> = std::fs::read_dir(d.path().join("csv")).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(csvs, vec!["two.csv"], "the earlier sets' CSVs are gone");
        let mut names: Vec<String> =
            std::fs::read_dir(d.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        let set = std::fs::read_link(d.path().join(CURRENT)).unwrap().to_string_lossy().into_owned();
        let mut want: Vec<String> =
            ["baseline.json", MARK, CURRENT, &set].iter().map(|s| s.to_string()).chain(SET.iter().map(|s| s.to_string())).collect();
        want.sort();
        assert_eq!(names, want, "one set, the links, and the files that are not reports");
    }

    #[test]
    fn an_uncommitted_set_and_dead_processes_temporaries_are_removed() {
        let d = tempfile::tempdir().unwrap();
        set_of(d.path(), "one");
        {
            let f = Folder::lock(d.path(), || {}).unwrap();
            let s = f.stage().unwrap();
            std::fs::write(s.path().join("summary.json"), "half").unwrap();
            // Dropped without commit (a failed write): removed, the previous set stands.
        }
        assert_eq!(std::fs::read_to_string(d.path().join("summary.json")).unwrap(), "one");
        // What a kill -9 leaves: a staging folder and a temporary file of a process that is gone.
        std::fs::create_dir(d.path().join(".reports.1-1")).unwrap();
        std::fs::write(d.path().join(".baseline.json.tmp4294967295.AAAAAAAA"), "").unwrap();
        std::fs::write(d.path().join(format!(".baseline.json.tmp{}.BBBBBBBB", std::process::id())), "").unwrap();
        drop(Folder::lock(d.path(), || {}).unwrap());
        assert!(!d.path().join(".reports.1-1").exists());
        assert!(!d.path().join(".baseline.json.tmp4294967295.AAAAAAAA").exists());
        assert!(d.path().join(format!(".baseline.json.tmp{}.BBBBBBBB", std::process::id())).exists(), "a live process's file stays");
        assert_eq!(std::fs::read_to_string(d.path().join("summary.json")).unwrap(), "one");
    }

    fn listing(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = walk(dir, dir);
        v.sort();
        v
    }

    fn walk(root: &Path, dir: &Path) -> Vec<String> {
        let mut out = vec![];
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            out.push(p.strip_prefix(root).unwrap().display().to_string());
            if p.is_dir() && !p.is_symlink() {
                out.extend(walk(root, &p));
            }
        }
        out
    }

    #[test]
    fn a_folder_of_someone_elses_files_is_refused_and_left_whole() {
        let d = tempfile::tempdir().unwrap();
        for n in ["systems/a.rs", "csv/data.csv", "index.html", "details.md", ".reports.mine/x", "notes.txt"] {
            let p = d.path().join(n);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(&p, n).unwrap();
        }
        let before = listing(d.path());
        let e = claim(d.path()).unwrap_err();
        assert!(e.contains("not a report folder") && e.contains("choose another --out"), "{e}");
        assert!(Folder::lock(d.path(), || {}).is_err());
        assert_eq!(listing(d.path()), before, "nothing added, nothing removed");
        // A new or an empty folder is taken and marked.
        let fresh = d.path().join("new/reports");
        claim(&fresh).unwrap();
        assert!(fresh.join(MARK).is_file());
        let empty = tempfile::tempdir().unwrap();
        claim(empty.path()).unwrap();
        assert!(empty.path().join(MARK).is_file());
    }

    #[test]
    fn a_link_that_leads_nowhere_is_said_to() {
        let d = tempfile::tempdir().unwrap();
        let a = d.path().join("a");
        std::os::unix::fs::symlink(d.path().join("b"), &a).unwrap();
        std::os::unix::fs::symlink(&a, d.path().join("b")).unwrap();
        assert_eq!(claim(&a).unwrap_err(), "a loop of symbolic links");
        let dangling = d.path().join("c");
        std::os::unix::fs::symlink(d.path().join("missing"), &dangling).unwrap();
        assert_eq!(claim(&dangling).unwrap_err(), "a symbolic link whose target does not exist");
    }

    #[test]
    fn the_states_a_copy_or_a_user_leaves_are_recovered() {
        // `cp -rL`: the links became plain files and `.reports` a folder.
        let d = tempfile::tempdir().unwrap();
        let src = d.path().join("src");
        set_of(&src, "one");
        let copy = d.path().join("copy");
        let st = std::process::Command::new("cp").arg("-rL").arg(&src).arg(&copy).status().unwrap();
        assert!(st.success());
        assert!(std::fs::symlink_metadata(copy.join(CURRENT)).unwrap().is_dir());
        set_of(&copy, "two");
        assert_eq!(std::fs::read_to_string(copy.join("summary.json")).unwrap(), "two");
        assert!(std::fs::symlink_metadata(copy.join(CURRENT)).unwrap().file_type().is_symlink());
        // The current set folder deleted by hand: the next set goes in, and says nothing failed.
        let set = std::fs::read_link(copy.join(CURRENT)).unwrap();
        std::fs::remove_dir_all(copy.join(&set)).unwrap();
        set_of(&copy, "three");
        assert_eq!(std::fs::read_to_string(copy.join("summary.json")).unwrap(), "three");
        // The folder removed while a run computes: made again at the write.
        std::fs::remove_dir_all(&copy).unwrap();
        set_of(&copy, "four");
        assert_eq!(std::fs::read_to_string(copy.join("summary.json")).unwrap(), "four");
    }
}
