//! What the end-to-end tests of the `study` binary share: a fresh folder per test and a way to
//! run the binary in it.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

/// The binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_study");

/// A fresh folder for one test, removed on drop unless the test is failing.
pub struct Dir(pub PathBuf);

impl Dir {
    /// `<tmp>/study-<test>-<pid>`, emptied.
    pub fn new(test: &str) -> Dir {
        let p = std::env::temp_dir().join(format!("study-{test}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).expect("create temp dir");
        Dir(p)
    }

    /// Writes a file into the folder.
    pub fn write(&self, name: &str, text: &str) {
        std::fs::write(self.0.join(name), text).expect("write");
    }

    /// Reads a file of the folder.
    pub fn read(&self, name: &str) -> String {
        std::fs::read_to_string(self.0.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("test failed: its files are kept in {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// Runs the binary in `cwd` to completion (so a forgotten `--out` never writes into the repo).
pub fn study(cwd: &Path, args: &[&str]) -> Output {
    Command::new(BIN).args(args).current_dir(cwd).stdin(Stdio::null()).output().expect("spawn study")
}

/// Bytes as text.
pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Runs the binary in `cwd` with `args` and kills it (SIGKILL) once `journal` holds more than
/// `rows` lines; fails if the run ends first or nothing comes within 120 s. Returns the journal's
/// text at the kill.
pub fn kill_when_journal_has(cwd: &Path, args: &[&str], journal: &Path, rows: usize) -> String {
    let mut child = std::process::Command::new(BIN)
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn study");
    let start = std::time::Instant::now();
    loop {
        assert!(child.try_wait().unwrap().is_none(), "the run ended before it could be killed");
        let text = std::fs::read_to_string(journal).unwrap_or_default();
        if text.lines().count() > rows {
            child.kill().unwrap();
            child.wait().unwrap();
            return std::fs::read_to_string(journal).unwrap_or(text);
        }
        assert!(start.elapsed() < std::time::Duration::from_secs(120), "no journal rows after 120 s");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}
