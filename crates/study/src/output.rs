//! Output files, written atomically: each file goes to a temporary name in the same folder and is
//! renamed into place, so a reader never sees half a file and a crash leaves the old one intact.

use std::path::{Path, PathBuf};

use anyhow::Context;

/// An output folder.
pub struct OutDir {
    dir: PathBuf,
}

impl OutDir {
    /// Creates the folder (and its parents) if needed.
    pub fn create(dir: &Path) -> anyhow::Result<OutDir> {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create the output folder", dir.display()))?;
        Ok(OutDir { dir: dir.to_path_buf() })
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Path of a file in the folder.
    pub fn file(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Writes `name` atomically.
    pub fn write(&self, name: &str, bytes: impl AsRef<[u8]>) -> anyhow::Result<()> {
        let path = self.file(name);
        let tmp = self.dir.join(format!(".{name}.tmp{}", std::process::id()));
        std::fs::write(&tmp, bytes).with_context(|| format!("{}: cannot write", tmp.display()))?;
        std::fs::rename(&tmp, &path)
            .with_context(|| format!("{}: cannot rename into place", path.display()))?;
        Ok(())
    }
}
