//! The output folder. Rules:
//!
//! - **All or nothing**: a run's outputs are written into a staging folder inside the output
//!   folder (`.study.staging`) and moved over their names only when the run has finished
//!   ([`OutDir::finish`]); a run that fails ([`OutDir::discard`]) removes the staging folder, the
//!   journal files it created and the folders it made (if empty), so the folder holds the earlier
//!   run's files unmixed. Only the journal (which a resume reads) is written in place.
//! - **Never through a link**: every file is first written to a temporary created with
//!   create-new semantics (`O_CREAT | O_EXCL`: an existing name, link or not, makes the open fail,
//!   so nothing is written through a planted link) and renamed over its name (a rename replaces a
//!   link, never its target); files opened again (the lock, the journal for appending) are opened
//!   with `O_NOFOLLOW`. A folder holding a symlink under a name the runner writes is refused before
//!   anything is written. A link given as `--out` itself, or among its parents, is the user's
//!   choice and is followed.
//! - **One writer**: an advisory lock (`flock`, `std::fs::File::try_lock`) on `.study.lock`, held
//!   for the run's life, on a file checked to be the one at that name once locked. The kernel
//!   releases it when the process dies, so a killed run's lock is free at once, and a live one is
//!   never broken (whatever pid the file names, even our own).
//! - **No stale outputs**: a finished run removes the output files an earlier run listed in
//!   `.study.files` that this one did not write (old charts of parameters no longer sampled); only
//!   names of the runner's output kinds are ever removed.

use std::collections::{BTreeMap, BTreeSet};
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::{Error, Result, refuse};

/// The lock file's name.
const LOCK: &str = ".study.lock";
/// The list of the files the last finished run wrote.
const MANIFEST: &str = ".study.files";
/// Where a run's outputs wait until it has finished.
const STAGING: &str = ".study.staging";

/// Whether the runner may write a file of this name (its outputs, journals, lock, staging,
/// temporaries): such a name must not be a symlink in an output folder.
fn runner_owned(name: &str) -> bool {
    name.starts_with('.')
        || name.starts_with("samples.journal")
        || name == "best.toml"
        || [".svg", ".csv", ".json", ".xml", ".html", ".bin"].iter().any(|e| name.ends_with(e))
}

/// Whether a name is one of the runner's output files (the only names a stale-file sweep removes).
fn output_name(name: &str) -> bool {
    const FIXED: [&str; 14] = [
        "samples.csv",
        "candidates.csv",
        "best.toml",
        "subset.csv",
        "fan.csv",
        "summary.json",
        "junit.xml",
        "index.html",
        "metrics.json",
        "trajectory.csv",
        "sample_trajectory.csv",
        "characteristic.csv",
        "fan.bin",
        "shard.json",
    ];
    const CHARTS: [&str; 13] = [
        "hist_", "ecdf_", "tornado_", "scatter_", "fan_", "fig", "status", "torques", "position", "jerk",
        "diff_", "subset_", "tuning_",
    ];
    let plain = !name.contains(['/', '\\']) && !name.starts_with('.');
    plain && (FIXED.contains(&name) || (name.ends_with(".svg") && CHARTS.iter().any(|c| name.starts_with(c))))
}

/// An output folder.
pub struct OutDir {
    dir: PathBuf,
    /// The folders this run created, deepest first.
    created_dirs: Vec<PathBuf>,
    /// Output names staged by this run.
    staged: Mutex<BTreeSet<String>>,
    /// Journal names this run wrote in place, and whether each is new (did not exist before).
    in_place: Mutex<BTreeMap<String, bool>>,
}

fn locked<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl OutDir {
    /// Creates the folder (and its parents) if needed; refuses one that holds a symlink under a
    /// name the runner writes.
    pub fn create(dir: &Path) -> Result<OutDir> {
        // One folder at a time along the path as given (`..` included), each recorded, so that
        // a failure part of the way removes exactly those made.
        let mut created_dirs: Vec<PathBuf> = Vec::new();
        let mut at = PathBuf::new();
        for part in dir.components() {
            at.push(part);
            if at.symlink_metadata().is_ok() {
                continue;
            }
            if let Err(e) = std::fs::create_dir(&at) {
                remove_empty(&created_dirs);
                return Err(Error::io(dir, "cannot create the output folder")(e));
            }
            created_dirs.insert(0, at.clone());
        }
        let out = OutDir {
            dir: dir.to_path_buf(),
            created_dirs,
            staged: Mutex::new(BTreeSet::new()),
            in_place: Mutex::new(BTreeMap::new()),
        };
        if let Err(e) = out.check_links() {
            out.discard();
            return Err(e);
        }
        Ok(out)
    }

    /// Refuses symlinks under runner-owned names.
    fn check_links(&self) -> Result<()> {
        let entries =
            std::fs::read_dir(&self.dir).map_err(Error::io(&self.dir, "cannot read the output folder"))?;
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if runner_owned(&name) && e.file_type().is_ok_and(|t| t.is_symlink()) {
                refuse!(
                    "{}: a symbolic link where the runner writes its files; remove it or choose another --out",
                    e.path().display()
                );
            }
        }
        Ok(())
    }

    /// Takes the folder for this process: an exclusive advisory lock on `.study.lock` (which
    /// then holds the writer's pid, for the message a second run gets), held until the guard
    /// drops. Once the lock is held, what a killed run left (its staging folder, journal
    /// temporaries) is removed.
    pub fn lock(&self) -> Result<Lock> {
        let path = self.file(LOCK);
        for _ in 0..16 {
            let file = OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .custom_flags(libc::O_NOFOLLOW)
                .open(&path)
                .map_err(Error::io(&path, "cannot create"))?;
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    let pid = std::fs::read_to_string(&path).unwrap_or_default();
                    let pid = pid.trim();
                    let who = if pid.is_empty() { String::new() } else { format!(" (pid {pid})") };
                    refuse!(
                        "{}: another study run{who} is writing this folder; wait for it or choose another --out",
                        self.dir.display()
                    );
                }
                Err(std::fs::TryLockError::Error(e)) => return Err(Error::io(&path, "cannot lock")(e)),
            }
            // The file locked must still be the one at the name: a run that finished meanwhile
            // removed it (then another may have made a new one): try again.
            let (held, named) = (file.metadata(), path.symlink_metadata());
            let same = matches!((&held, &named), (Ok(h), Ok(n)) if h.dev() == n.dev() && h.ino() == n.ino());
            if !same {
                continue;
            }
            let mut f = &file;
            f.set_len(0)
                .and_then(|()| write!(f, "{}", std::process::id()))
                .map_err(Error::io(&path, "cannot write"))?;
            self.sweep();
            return Ok(Lock { path, _file: file });
        }
        refuse!("{}: cannot take the output folder's lock", self.dir.display())
    }

    /// Removes what a killed run left: its staging folder and journal temporaries.
    fn sweep(&self) {
        // `remove_dir_all` removes a link itself, never what it points to.
        std::fs::remove_dir_all(self.file(STAGING)).ok();
        if let Ok(entries) = std::fs::read_dir(&self.dir) {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if (name.starts_with(".samples.journal") || name.starts_with(".tuning.journal"))
                    && name.contains(".tmp")
                {
                    std::fs::remove_file(e.path()).ok();
                }
            }
        }
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Path of a file in the folder.
    pub fn file(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// A scratch folder `name` inside the staging folder (made, emptied first), removed with it
    /// when the run finishes or fails: for the files a run reads back (its result columns, rank
    /// files), never an output.
    pub fn scratch(&self, name: &str) -> Result<PathBuf> {
        let d = self.staging()?.join(format!(".{name}"));
        std::fs::remove_dir_all(&d).ok();
        std::fs::create_dir(&d).map_err(Error::io(&d, "cannot create"))?;
        Ok(d)
    }

    /// Where the output `name` is staged ([`OutDir::write_with`] puts it there).
    pub fn staged(&self, name: &str) -> Result<PathBuf> {
        Ok(self.staging()?.join(name))
    }

    /// The staging folder, made on first use.
    fn staging(&self) -> Result<PathBuf> {
        let s = self.file(STAGING);
        match std::fs::create_dir(&s) {
            Ok(()) => Ok(s),
            Err(e)
                if e.kind() == std::io::ErrorKind::AlreadyExists
                    && s.symlink_metadata().is_ok_and(|m| m.is_dir()) =>
            {
                Ok(s)
            }
            Err(e) => Err(Error::io(&s, "cannot create")(e)),
        }
    }

    /// A new temporary file in `dir` for `name`, created exclusively (never through a link).
    fn temporary(&self, dir: &Path, name: &str) -> Result<(PathBuf, File)> {
        let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
        // A leftover of this pid (a killed run whose pid came back) goes first; removing a link
        // removes the link, not its target.
        std::fs::remove_file(&tmp).ok();
        let f = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .map_err(Error::io(self.file(name), "cannot write"))?;
        Ok((tmp, f))
    }

    /// Writes `name` into `dir` atomically (temporary, then rename), streaming from `fill`.
    fn put(
        &self,
        dir: &Path,
        name: &str,
        fill: impl FnOnce(&mut std::io::BufWriter<File>) -> Result<()>,
    ) -> Result<()> {
        let path = self.file(name);
        let (tmp, f) = self.temporary(dir, name)?;
        let result = (|| -> Result<()> {
            let mut w = std::io::BufWriter::new(f);
            fill(&mut w)?;
            w.flush().map_err(Error::io(&path, "cannot write"))?;
            Ok(())
        })();
        if let Err(e) = result {
            std::fs::remove_file(&tmp).ok();
            return Err(e);
        }
        std::fs::rename(&tmp, dir.join(name)).map_err(|e| {
            std::fs::remove_file(&tmp).ok();
            Error::io(&path, "cannot rename into place")(e)
        })
    }

    /// Writes the output `name`, streaming: `fill` writes into a buffered temporary file (large
    /// files are never held in memory). It takes its name when the run finishes.
    pub fn write_with(
        &self,
        name: &str,
        fill: impl FnOnce(&mut std::io::BufWriter<File>) -> Result<()>,
    ) -> Result<()> {
        let path = self.file(name);
        let staging = self.staging()?;
        self.put(&staging, name, |w| fill(w).map_err(|e| Error::Write { path, source: Box::new(e) }))?;
        locked(&self.staged).insert(name.to_string());
        Ok(())
    }

    /// Writes the output `name`; it takes its name when the run finishes.
    pub fn write(&self, name: &str, bytes: impl AsRef<[u8]>) -> Result<()> {
        let path = self.file(name);
        let staging = self.staging()?;
        self.put(&staging, name, |w| w.write_all(bytes.as_ref()).map_err(Error::io(&path, "cannot write")))?;
        locked(&self.staged).insert(name.to_string());
        Ok(())
    }

    /// Writes the journal file `name` in place, atomically (a resume reads it there).
    pub fn write_now(&self, name: &str, bytes: impl AsRef<[u8]>) -> Result<()> {
        let path = self.file(name);
        let new = path.symlink_metadata().is_err();
        self.put(&self.dir, name, |w| w.write_all(bytes.as_ref()).map_err(Error::io(&path, "cannot write")))?;
        locked(&self.in_place).entry(name.to_string()).or_insert(new);
        Ok(())
    }

    /// Cuts the journal file `name` (an interrupted run's) back to its first `len` bytes and
    /// opens it for appending, never through a link. It stays if this run fails.
    pub fn truncate_now(&self, name: &str, len: u64) -> Result<File> {
        let f = self.append(name)?;
        f.set_len(len).map_err(Error::io(self.file(name), "cannot truncate"))?;
        locked(&self.in_place).entry(name.to_string()).or_insert(false);
        Ok(f)
    }

    /// Opens the journal file `name` (written with [`OutDir::write_now`]) for appending, never
    /// through a link.
    pub fn append(&self, name: &str) -> Result<File> {
        let path = self.file(name);
        OpenOptions::new()
            .append(true)
            .custom_flags(libc::O_NOFOLLOW)
            .open(&path)
            .map_err(Error::io(&path, "cannot open"))
    }

    /// Keeps the journal file `name` if the run fails after this (a failed run otherwise removes
    /// the journal files it created); a finished run removes it as every journal.
    pub fn keep(&self, name: &str) {
        if let Some(new) = locked(&self.in_place).get_mut(name) {
            *new = false;
        }
    }

    /// Removes a journal file (an earlier run's, that this run replaces).
    pub fn remove(&self, name: &str) {
        std::fs::remove_file(self.file(name)).ok();
        locked(&self.in_place).remove(name);
    }

    /// After an error: removes the staged outputs, the journal files this run created and the
    /// folders it made (those left empty). The files that were there before are as they were.
    pub fn discard(&self) {
        std::fs::remove_dir_all(self.file(STAGING)).ok();
        for (name, new) in locked(&self.in_place).iter() {
            if *new {
                std::fs::remove_file(self.file(name)).ok();
            }
        }
        // Called after the lock is released (its file removed): only empty folders go.
        remove_empty(&self.created_dirs);
    }

    /// Runs `f` holding the folder's lock and then moves its outputs into place
    /// ([`OutDir::finish`]); on an error removes what this run created ([`OutDir::discard`])
    /// once the lock is released. A refused lock removes only the folders this call made, if
    /// still empty (the run holding the lock may be writing into them).
    pub fn transaction<T>(&self, f: impl FnOnce() -> Result<T>) -> Result<T> {
        let lock = self.lock().inspect_err(|_| remove_empty(&self.created_dirs))?;
        let done = f().and_then(|v| self.finish().map(|()| v));
        drop(lock);
        if done.is_err() {
            self.discard();
        }
        done
    }

    /// After a finished run: moves the staged outputs over their names, removes the journal
    /// (only once every output is in place: a run that fails keeps it for `--resume`), removes
    /// the output files the previous finished run listed and this one did not write, and lists
    /// this run's.
    pub fn finish(&self) -> Result<()> {
        let staged = locked(&self.staged).clone();
        let staging = self.file(STAGING);
        if !staging.symlink_metadata().is_ok_and(|m| m.is_dir()) && !staged.is_empty() {
            refuse!("{}: the staging folder was replaced while the run worked", staging.display());
        }
        // Every name must take its file before any does: a folder (or a link, planted since the
        // check) in the way fails the run with the earlier files all in place.
        for name in &staged {
            let path = self.file(name);
            if path.symlink_metadata().is_ok_and(|m| !m.is_file()) {
                refuse!("{}: not a regular file where the run writes its output; remove it", path.display());
            }
        }
        for name in &staged {
            let path = self.file(name);
            std::fs::rename(staging.join(name), &path)
                .map_err(Error::io(&path, "cannot rename into place"))?;
        }
        if let Ok(old) = std::fs::read_to_string(self.file(MANIFEST)) {
            for name in old.lines().filter(|n| !staged.contains(*n) && output_name(n)) {
                std::fs::remove_file(self.file(name)).ok();
            }
        }
        let list: String = staged.iter().map(|n| format!("{n}\n")).collect();
        self.put(&self.dir, MANIFEST, |w| {
            w.write_all(list.as_bytes()).map_err(Error::io(self.file(MANIFEST), "cannot write"))
        })?;
        std::fs::remove_dir_all(&staging).ok();
        let journal = std::mem::take(&mut *locked(&self.in_place));
        for name in journal.keys() {
            std::fs::remove_file(self.file(name)).ok();
        }
        Ok(())
    }
}

/// Removes folders (deepest first) while they are empty.
fn remove_empty(dirs: &[PathBuf]) {
    for d in dirs {
        if std::fs::remove_dir(d).is_err() {
            break;
        }
    }
}

/// The output folder's lock: released when dropped (and by the kernel if the process dies).
pub struct Lock {
    path: PathBuf,
    _file: File,
}

impl Drop for Lock {
    fn drop(&mut self) {
        // Removed while still locked; a run that locked the old file meanwhile sees that it is no
        // longer the one at the name and tries again (`OutDir::lock`).
        std::fs::remove_file(&self.path).ok();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("study-out-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn a_second_lock_is_refused_and_a_lock_file_alone_is_not_a_lock() {
        let d = temp("lock");
        let out = OutDir::create(&d).unwrap();
        // A lock file naming our own pid, but no process holds the lock: taken.
        std::fs::write(d.join(LOCK), std::process::id().to_string()).unwrap();
        let held = out.lock().unwrap();
        let e = out.lock().err().expect("a second lock is refused").to_string();
        assert!(e.contains("another study run (pid"), "{e}");
        drop(held);
        assert!(!d.join(LOCK).exists(), "the lock file goes with the lock");
        let _again = out.lock().unwrap();
        std::fs::remove_dir_all(&d).ok();
    }

    #[test]
    fn writes_never_follow_planted_links() {
        let d = temp("links");
        std::fs::create_dir_all(&d).unwrap();
        let target = d.with_extension("target");
        std::fs::write(&target, "keep").unwrap();
        // A link under an output name: the folder is refused, nothing written through it.
        std::os::unix::fs::symlink(&target, d.join("summary.json")).unwrap();
        let e = OutDir::create(&d).err().expect("refused").to_string();
        assert!(e.contains("symbolic link"), "{e}");
        std::fs::remove_file(d.join("summary.json")).unwrap();
        // A link planted at the lock's name after the check: the lock is not taken through it.
        let out = OutDir::create(&d).unwrap();
        std::os::unix::fs::symlink(&target, d.join(LOCK)).unwrap();
        assert!(out.lock().is_err());
        std::fs::remove_file(d.join(LOCK)).unwrap();
        // A link planted where a temporary goes: removed first, the target untouched.
        let _lock = out.lock().unwrap();
        let tmp = d.join(STAGING).join(format!(".junit.xml.tmp{}", std::process::id()));
        std::fs::create_dir_all(d.join(STAGING)).unwrap();
        std::os::unix::fs::symlink(&target, &tmp).unwrap();
        out.write("junit.xml", "new").unwrap();
        out.finish().unwrap();
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep");
        assert_eq!(std::fs::read_to_string(d.join("junit.xml")).unwrap(), "new");
        std::fs::remove_dir_all(&d).ok();
        std::fs::remove_file(&target).ok();
    }

    #[test]
    fn a_failed_run_leaves_the_folder_as_it_was() {
        let d = temp("discard");
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("samples.csv"), "old").unwrap();
        std::fs::write(d.join("mine.txt"), "user's").unwrap();
        let out = OutDir::create(&d).unwrap();
        out.write("samples.csv", "new").unwrap();
        out.write("summary.json", "{}").unwrap();
        out.write_now("samples.journal.csv", "rows").unwrap();
        out.discard();
        assert_eq!(
            std::fs::read_to_string(d.join("samples.csv")).unwrap(),
            "old",
            "not mixed with the failed run"
        );
        assert!(!d.join("summary.json").exists() && !d.join("samples.journal.csv").exists());
        assert!(d.join("mine.txt").exists() && !d.join(STAGING).exists());
        // Folders this run made go if empty; a file someone else put there keeps them.
        let out = OutDir::create(&d.join("a/b/c")).unwrap();
        out.write("x.svg", "x").unwrap();
        std::fs::write(d.join("a/notes.txt"), "someone's").unwrap();
        out.discard();
        assert!(!d.join("a/b").exists() && d.join("a/notes.txt").exists());
        std::fs::remove_dir_all(&d).ok();
    }

    #[test]
    fn a_finished_run_removes_the_previous_runs_stale_outputs_only() {
        let d = temp("stale");
        let out = OutDir::create(&d).unwrap();
        out.write("scatter_a.svg", "a").unwrap();
        out.write("summary.json", "1").unwrap();
        out.finish().unwrap();
        std::fs::write(d.join("notes.csv"), "user's").unwrap();
        std::fs::write(d.join(".env"), "user's").unwrap();
        // A manifest that lists files the runner never writes: they stay.
        let mut list = std::fs::read_to_string(d.join(MANIFEST)).unwrap();
        list.push_str("notes.csv\n.env\n../x.svg\n");
        std::fs::write(d.join(MANIFEST), list).unwrap();
        let out = OutDir::create(&d).unwrap();
        out.write("summary.json", "2").unwrap();
        out.finish().unwrap();
        assert!(!d.join("scatter_a.svg").exists(), "the old chart is gone");
        assert!(d.join("summary.json").exists() && d.join("notes.csv").exists() && d.join(".env").exists());
        std::fs::remove_dir_all(&d).ok();
    }
}
