//! Output files, written atomically: each file goes to a temporary name in the same folder and is
//! renamed into place, so a reader never sees half a file and a crash leaves the old one intact.

use std::path::{Path, PathBuf};

use crate::{Error, Result, refuse};

/// An output folder.
pub struct OutDir {
    dir: PathBuf,
}

impl OutDir {
    /// Creates the folder (and its parents) if needed.
    pub fn create(dir: &Path) -> Result<OutDir> {
        std::fs::create_dir_all(dir).map_err(Error::io(dir, "cannot create the output folder"))?;
        Ok(OutDir { dir: dir.to_path_buf() })
    }

    /// Takes the folder for this process: `.study.lock` holds the writer's pid, created
    /// exclusively. A second run on the same folder is refused while the first lives; a lock left
    /// by a killed run (its pid gone) is taken over. Released when the guard drops.
    pub fn lock(&self) -> Result<Lock> {
        let path = self.dir.join(".study.lock");
        for _ in 0..2 {
            match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    use std::io::Write;
                    write!(f, "{}", std::process::id()).map_err(Error::io(&path, "cannot write"))?;
                    return Ok(Lock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let pid = std::fs::read_to_string(&path).unwrap_or_default();
                    let pid = pid.trim();
                    let alive = !pid.is_empty() && Path::new("/proc").join(pid).exists();
                    if alive {
                        refuse!(
                            "{}: another study run (pid {pid}) is writing this folder; wait for it or choose another --out",
                            self.dir.display()
                        );
                    }
                    // Stale: its writer is gone.
                    std::fs::remove_file(&path).ok();
                }
                Err(e) => return Err(Error::io(&path, "cannot create")(e)),
            }
        }
        refuse!("{}: cannot take the output folder's lock", self.dir.display())
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Path of a file in the folder.
    pub fn file(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Writes `name` atomically, streaming: `fill` writes into a buffered temporary file that is
    /// renamed into place once complete (large files are never held in memory).
    pub fn write_with(
        &self,
        name: &str,
        fill: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> Result<()>,
    ) -> Result<()> {
        let path = self.file(name);
        let tmp = self.dir.join(format!(".{name}.tmp{}", std::process::id()));
        let result = (|| -> Result<()> {
            let io = |e| Error::io(&path, "cannot write")(e);
            let mut w = std::io::BufWriter::new(std::fs::File::create(&tmp).map_err(io)?);
            fill(&mut w).map_err(|e| Error::Write { path: path.clone(), source: Box::new(e) })?;
            use std::io::Write;
            w.flush().map_err(io)?;
            Ok(())
        })();
        if let Err(e) = result {
            std::fs::remove_file(&tmp).ok();
            return Err(e);
        }
        std::fs::rename(&tmp, &path).map_err(Error::io(&path, "cannot rename into place"))
    }

    /// Writes `name` atomically.
    pub fn write(&self, name: &str, bytes: impl AsRef<[u8]>) -> Result<()> {
        let path = self.file(name);
        let tmp = self.dir.join(format!(".{name}.tmp{}", std::process::id()));
        if let Err(e) = std::fs::write(&tmp, bytes) {
            // A full disk leaves no half-written temporary behind.
            std::fs::remove_file(&tmp).ok();
            return Err(Error::io(&path, "cannot write")(e));
        }
        std::fs::rename(&tmp, &path).map_err(Error::io(&path, "cannot rename into place"))
    }
}

/// The output folder's lock; removed on drop.
pub struct Lock {
    path: PathBuf,
}

impl Drop for Lock {
    fn drop(&mut self) {
        std::fs::remove_file(&self.path).ok();
    }
}
