//! The output folder. Rules:
//!
//! - **Atomic writes that never follow a link**: each file goes to a temporary name in the same
//!   folder, created with create-new semantics (`O_CREAT | O_EXCL`: a planted symlink there makes
//!   the open fail instead of being followed), and is renamed over its name (a rename replaces a
//!   symlink itself, never its target). A reader never sees half a file; a crash leaves the old one.
//! - **No planted links**: a folder holding a symlink under a name the runner writes (its outputs,
//!   journals, lock and temporaries) is refused before anything is written.
//! - **One writer**: an advisory lock (`flock`, `std::fs::File::try_lock`) on `.study.lock`, held
//!   for the run's life. The kernel releases it when the process dies, so a killed run's lock is
//!   free at once, and a live one is never broken (whatever pid the file names, even our own).
//! - **Nothing left on error**: [`OutDir::discard`] removes every file this run created, and the
//!   folder (with the parents) if this run created it; files that existed before are left alone.
//! - **No stale outputs**: a finished run removes the files an earlier run wrote in the folder that
//!   this one did not (the earlier run's list: `.study.files`).

use std::collections::BTreeSet;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::{Error, Result, refuse};

/// The lock file's name.
const LOCK: &str = ".study.lock";
/// The list of the files the last finished run wrote.
const MANIFEST: &str = ".study.files";

/// Whether the runner may write a file of this name (its outputs, journals, lock, temporaries).
fn runner_owned(name: &str) -> bool {
    name.starts_with('.')
        || name.starts_with("samples.journal")
        || [".svg", ".csv", ".json", ".xml", ".html", ".bin"].iter().any(|e| name.ends_with(e))
}

/// An output folder.
pub struct OutDir {
    dir: PathBuf,
    /// The top-most folder this run created (the output folder or one of its parents).
    created_root: Option<PathBuf>,
    /// Names this run wrote, and whether each is new (did not exist before).
    written: Mutex<Vec<(String, bool)>>,
}

impl OutDir {
    /// Creates the folder (and its parents) if needed; refuses one that holds a symlink under a
    /// name the runner writes, and removes temporaries that a killed run left.
    pub fn create(dir: &Path) -> Result<OutDir> {
        let mut created_root = None;
        let mut up = Some(dir);
        while let Some(d) = up {
            if d.as_os_str().is_empty() || d.symlink_metadata().is_ok() {
                break;
            }
            created_root = Some(d.to_path_buf());
            up = d.parent();
        }
        std::fs::create_dir_all(dir).map_err(Error::io(dir, "cannot create the output folder"))?;
        let out = OutDir { dir: dir.to_path_buf(), created_root, written: Mutex::new(Vec::new()) };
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
    /// drops. Temporaries of a killed run are removed once the lock is held.
    pub fn lock(&self) -> Result<Lock> {
        let path = self.file(LOCK);
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(Error::io(&path, "cannot create"))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let pid = std::fs::read_to_string(&path).unwrap_or_default();
                refuse!(
                    "{}: another study run (pid {}) is writing this folder; wait for it or choose another --out",
                    self.dir.display(),
                    pid.trim()
                );
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(Error::io(&path, "cannot lock")(e)),
        }
        let mut f = &file;
        f.set_len(0)
            .and_then(|()| write!(f, "{}", std::process::id()))
            .map_err(Error::io(&path, "cannot write"))?;
        // Temporaries of a run that was killed (none of a live one: we hold the lock).
        if let Ok(entries) = std::fs::read_dir(&self.dir) {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if name.starts_with('.') && name.contains(".tmp") {
                    std::fs::remove_file(e.path()).ok();
                }
            }
        }
        Ok(Lock { path, _file: file })
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Path of a file in the folder.
    pub fn file(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Notes that this run writes `name` (call before it exists for the first time).
    pub fn note(&self, name: &str) {
        let new = self.file(name).symlink_metadata().is_err();
        let mut w = self.written.lock().unwrap_or_else(|e| e.into_inner());
        if !w.iter().any(|(n, _)| n == name) {
            w.push((name.to_string(), new));
        }
    }

    /// A new temporary file for `name`, created exclusively (never through a link).
    fn temporary(&self, name: &str) -> Result<(PathBuf, File)> {
        let tmp = self.dir.join(format!(".{name}.tmp{}", std::process::id()));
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

    /// Writes `name` atomically, streaming: `fill` writes into a buffered temporary file that is
    /// renamed into place once complete (large files are never held in memory).
    pub fn write_with(
        &self,
        name: &str,
        fill: impl FnOnce(&mut std::io::BufWriter<File>) -> Result<()>,
    ) -> Result<()> {
        let path = self.file(name);
        self.note(name);
        let (tmp, f) = self.temporary(name)?;
        let result = (|| -> Result<()> {
            let mut w = std::io::BufWriter::new(f);
            fill(&mut w).map_err(|e| Error::Write { path: path.clone(), source: Box::new(e) })?;
            w.flush().map_err(Error::io(&path, "cannot write"))?;
            Ok(())
        })();
        if let Err(e) = result {
            std::fs::remove_file(&tmp).ok();
            return Err(e);
        }
        rename(&tmp, &path)
    }

    /// Writes `name` atomically.
    pub fn write(&self, name: &str, bytes: impl AsRef<[u8]>) -> Result<()> {
        let path = self.file(name);
        self.note(name);
        let (tmp, mut f) = self.temporary(name)?;
        if let Err(e) = f.write_all(bytes.as_ref()) {
            // A full disk leaves no half-written temporary behind.
            std::fs::remove_file(&tmp).ok();
            return Err(Error::io(&path, "cannot write")(e));
        }
        drop(f);
        rename(&tmp, &path)
    }

    /// Opens `name` (a regular file this run wrote) for appending; refuses a symlink.
    pub fn append(&self, name: &str) -> Result<File> {
        let path = self.file(name);
        if path.symlink_metadata().is_ok_and(|m| !m.file_type().is_file()) {
            refuse!("{}: not a regular file", path.display());
        }
        OpenOptions::new().append(true).open(&path).map_err(Error::io(&path, "cannot open"))
    }

    /// Removes a file this run wrote (a finished journal).
    pub fn remove(&self, name: &str) {
        std::fs::remove_file(self.file(name)).ok();
        self.written.lock().unwrap_or_else(|e| e.into_inner()).retain(|(n, _)| n != name);
    }

    /// After an error: removes every file this run created, and the folder (with the parents
    /// this run created) if it made it. Files that existed before are left as they are.
    pub fn discard(&self) {
        if let Some(root) = &self.created_root {
            std::fs::remove_dir_all(root).ok();
            return;
        }
        for (name, new) in self.written.lock().unwrap_or_else(|e| e.into_inner()).iter() {
            if *new {
                std::fs::remove_file(self.file(name)).ok();
            }
        }
    }

    /// After a finished run: removes what the previous finished run wrote and this one did not
    /// (old charts of parameters no longer sampled, ...), then records this run's files.
    pub fn finish(&self) -> Result<()> {
        let written: BTreeSet<String> =
            self.written.lock().unwrap_or_else(|e| e.into_inner()).iter().map(|(n, _)| n.clone()).collect();
        if let Ok(old) = std::fs::read_to_string(self.file(MANIFEST)) {
            for name in old.lines().filter(|n| !written.contains(*n)) {
                // Only plain names the runner writes, in this folder.
                if runner_owned(name) && !name.contains(['/', '\\']) && name != ".." && name != "." {
                    std::fs::remove_file(self.file(name)).ok();
                }
            }
        }
        let list: String = written.iter().map(|n| format!("{n}\n")).collect();
        self.write(MANIFEST, list)
    }
}

/// Renames a finished temporary over its name; a failed rename removes the temporary.
fn rename(tmp: &Path, path: &Path) -> Result<()> {
    std::fs::rename(tmp, path).map_err(|e| {
        std::fs::remove_file(tmp).ok();
        Error::io(path, "cannot rename into place")(e)
    })
}

/// The output folder's lock: released when dropped (and by the kernel if the process dies).
pub struct Lock {
    path: PathBuf,
    _file: File,
}

impl Drop for Lock {
    fn drop(&mut self) {
        // Removed while still locked: a run that opens it now gets a new file.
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

    #[cfg(unix)]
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
        // A link planted where the temporary goes: the exclusive create removes the link first,
        // and the rename replaces no target.
        let out = OutDir::create(&d).unwrap();
        let tmp = d.join(format!(".junit.xml.tmp{}", std::process::id()));
        std::os::unix::fs::symlink(&target, &tmp).unwrap();
        out.write("junit.xml", "new").unwrap();
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep");
        assert_eq!(std::fs::read_to_string(d.join("junit.xml")).unwrap(), "new");
        std::fs::remove_dir_all(&d).ok();
        std::fs::remove_file(&target).ok();
    }

    #[test]
    fn discard_removes_what_this_run_created_only() {
        let d = temp("discard");
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("samples.csv"), "old").unwrap();
        std::fs::write(d.join("mine.txt"), "user's").unwrap();
        let out = OutDir::create(&d).unwrap();
        out.write("samples.csv", "new").unwrap();
        out.write("summary.json", "{}").unwrap();
        out.discard();
        assert!(!d.join("summary.json").exists());
        assert!(d.join("samples.csv").exists() && d.join("mine.txt").exists());
        // A folder this run created goes whole, with the parents it created.
        let deep = d.join("a/b/c");
        let out = OutDir::create(&deep).unwrap();
        out.write("x.svg", "x").unwrap();
        out.discard();
        assert!(!d.join("a").exists() && d.exists());
        std::fs::remove_dir_all(&d).ok();
    }

    #[test]
    fn a_finished_run_removes_the_previous_runs_stale_files() {
        let d = temp("stale");
        let out = OutDir::create(&d).unwrap();
        out.write("scatter_a.svg", "a").unwrap();
        out.write("summary.json", "1").unwrap();
        out.finish().unwrap();
        std::fs::write(d.join("notes.txt"), "user's").unwrap();
        let out = OutDir::create(&d).unwrap();
        out.write("summary.json", "2").unwrap();
        out.finish().unwrap();
        assert!(!d.join("scatter_a.svg").exists(), "the old chart is gone");
        assert!(d.join("summary.json").exists() && d.join("notes.txt").exists());
        std::fs::remove_dir_all(&d).ok();
    }
}
