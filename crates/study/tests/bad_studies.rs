//! The catalogue of bad study files in `tests/bad-studies/`: every `NN-name.toml` there must be
//! rejected by both `study run` and `study check` with exit code 2, `run` must print exactly the
//! first stderr line recorded in `NN-name.expected`, and it must not create its output folder.
//! Adding a file to the folder adds a case. Also: an output folder that cannot be created.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

const CASES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/bad-studies");
const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
const MIN_CASES: usize = 30;

/// A fresh, empty temporary folder, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> TempDir {
        static COUNT: AtomicUsize = AtomicUsize::new(0);
        let n = COUNT.fetch_add(1, Ordering::Relaxed);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let dir = std::env::temp_dir().join(format!("bad-studies-{tag}-{}-{n}-{nanos}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: cannot create: {e}", dir.display()));
        TempDir(dir)
    }

    fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

/// Runs the `study` binary from the repository root.
fn study(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_study"))
        .current_dir(ROOT)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run study {args:?}: {e}"))
}

fn first_line(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).lines().next().unwrap_or("").to_string()
}

/// The `*.toml` files of the catalogue, sorted, as file names.
fn cases() -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(CASES)
        .unwrap_or_else(|e| panic!("{CASES}: cannot read: {e}"))
        .map(|entry| entry.expect("directory entry").path())
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "toml"))
        .map(|p| p.file_name().expect("file name").to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn every_bad_study_is_rejected_with_its_recorded_message() {
    let names = cases();
    assert!(names.len() >= MIN_CASES, "only {} cases in {CASES}, expected at least {MIN_CASES}", names.len());
    let mut failures = Vec::new();
    for name in &names {
        let rel = format!("tests/bad-studies/{name}");
        let expected_path = Path::new(CASES).join(name.replace(".toml", ".expected"));
        let expected = match fs::read_to_string(&expected_path) {
            Ok(s) => s.trim().to_string(),
            Err(e) => {
                failures.push(format!("{rel}: cannot read {}: {e}", expected_path.display()));
                continue;
            }
        };
        let tmp = TempDir::new("run");
        let out = tmp.path().join("out");
        let out_arg = out.to_str().expect("temporary path is UTF-8");
        let run = study(&["run", &rel, "--out", out_arg]);
        let got = first_line(&run.stderr);
        if run.status.code() != Some(2) {
            failures.push(format!(
                "{rel}: `study run` exited with {:?}, expected 2 (a bad file was accepted?); stderr: {}",
                run.status.code(),
                String::from_utf8_lossy(&run.stderr).trim()
            ));
        }
        if got != expected {
            failures
                .push(format!("{rel}: first stderr line of `study run`\n   got: {got}\n  want: {expected}"));
        }
        if out.exists() {
            failures.push(format!("{rel}: `study run` created its output folder {}", out.display()));
        }
        let check = study(&["check", &rel]);
        if check.status.code() != Some(2) {
            failures.push(format!(
                "{rel}: `study check` exited with {:?}, expected 2; stdout: {}",
                check.status.code(),
                String::from_utf8_lossy(&check.stdout).trim()
            ));
        }
        let got = first_line(&check.stderr);
        if got != expected {
            failures.push(format!(
                "{rel}: first stderr line of `study check`\n   got: {got}\n  want: {expected}"
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} bad-study cases failed:\n{}",
        failures.len(),
        names.len(),
        failures.join("\n")
    );
}

/// An output folder that cannot be created: exit 2, and the message names the folder.
fn assert_unwritable(out: &str) {
    let r = study(&["run", "studies/paper-static.toml", "--out", out]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "--out {out}: stderr: {stderr}");
    let first = first_line(&r.stderr);
    assert!(first.starts_with("error: "), "--out {out}: first line: {first}");
    assert!(first.contains(out), "--out {out}: the message does not name the folder: {first}");
    assert!(!Path::new(out).exists(), "--out {out}: the folder exists after the error");
}

#[test]
fn an_output_folder_that_cannot_be_created_is_an_error_naming_it() {
    // Below a regular file.
    let tmp = TempDir::new("unwritable");
    let file = tmp.path().join("F");
    fs::write(&file, "a regular file\n").expect("write F");
    let out = file.join("sub");
    assert_unwritable(out.to_str().expect("temporary path is UTF-8"));
    // Below /proc, where no folder can be made.
    if Path::new("/proc").is_dir() {
        assert_unwritable("/proc/forbidden/x");
    }
}
