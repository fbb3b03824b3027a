//! The seeded attack campaign: every numeric parameter path of the model (read off the defaults,
//! so a new parameter joins by itself) set to each of the extreme values below, in a `launch`
//! study and (for the manoeuvre, solver and launch settings, which size what a robustness run
//! allocates) in a small `robustness` study. Each case runs `check` then `run` in a fresh folder,
//! under a 4 GiB address-space limit and a 30 s time limit, and must:
//! - exit with 0, 1 or 2, print no panic, within the limits;
//! - write nothing outside its output folder, and leave no lock or temporary in it;
//! - on exit 2, leave no output folder; `check` and `run` agree on whether the file is valid.
//!
//! A failure names the path and the value. The figures (cases, exits, worst time) are printed
//! (`--nocapture`) and quoted in RELIABILITY.md.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_study");

/// The values every path takes, as TOML.
const VALUES: [&str; 11] =
    ["nan", "inf", "-inf", "1e308", "-1e308", "5e-324", "1e-300", "0.0", "-0.0", "1e12", "1e-12"];

/// Address-space limit of a case \[KiB\] (4 GiB) and its time limit.
const MEMORY_KIB: u64 = 4 << 20;
const TIME_LIMIT: Duration = Duration::from_secs(30);

/// Every numeric leaf of a TOML table, as dotted paths under `prefix`.
fn numeric_paths(prefix: &str, v: &toml::Value, out: &mut Vec<String>) {
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                numeric_paths(&format!("{prefix}.{k}"), v, out);
            }
        }
        toml::Value::Float(_) | toml::Value::Integer(_) => out.push(prefix.to_string()),
        _ => {}
    }
}

/// The model's numeric parameter paths, from the defaults of each section.
fn paths() -> Vec<String> {
    let mut out = Vec::new();
    let sections: [(&str, toml::Value); 5] = [
        ("clutch", toml::Value::try_from(clutch::ClutchParams::default()).unwrap()),
        ("driveline", toml::Value::try_from(clutch::Driveline::default()).unwrap()),
        ("controller", toml::Value::try_from(clutch::Decoupling::default()).unwrap()),
        ("manoeuvre", toml::Value::try_from(clutch::Manoeuvre::default()).unwrap()),
        ("solver", toml::Value::try_from(clutch::Solver::default()).unwrap()),
    ];
    for (name, v) in &sections {
        numeric_paths(name, v, &mut out);
    }
    out
}

/// A study file setting `path = value`: the key goes in its table (`[a.b]` then `c = v`).
fn study(kind: &str, path: &str, value: &str) -> String {
    let (table, key) = path.rsplit_once('.').unwrap();
    let head = match kind {
        "launch" => "name = \"case\"\nkind = \"launch\"\n".to_string(),
        _ => "name = \"case\"\nkind = \"robustness\"\nsamples = 4\nseed = 1\n\n[[uncertain]]\npath = \"clutch.mu\"\nalso = [\"clutch.mu_s\"]\ndist = { kind = \"uniform\", low = 0.26, high = 0.30 }\n\n[[gate]]\nmetric = \"slip_time_s\"\nstatistic = \"p95\"\nat_most = 3.0\n".to_string(),
    };
    format!("{head}\n[{table}]\n{key} = {value}\n")
}

struct Outcome {
    code: Option<i32>,
    stderr: String,
    elapsed: Duration,
    /// Peak resident memory \[KiB\] (GNU time's %M), where /usr/bin/time exists.
    peak_kib: u64,
}

/// Runs the binary in `cwd` under the memory limit; kills it at the time limit. `report` is a
/// file outside `cwd` for the peak memory.
fn run(cwd: &Path, args: &[&str], report: &Path) -> Outcome {
    let time = Path::new("/usr/bin/time").exists();
    let script = if time {
        format!("ulimit -v {MEMORY_KIB}; exec /usr/bin/time -q -f %M -o '{}' \"$0\" \"$@\"", report.display())
    } else {
        format!("ulimit -v {MEMORY_KIB}; exec \"$0\" \"$@\"")
    };
    let t0 = Instant::now();
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(script)
        .arg(BIN)
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut stderr, &mut s).ok();
        s
    });
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let peak_kib =
                std::fs::read_to_string(report).ok().and_then(|t| t.trim().parse().ok()).unwrap_or(0);
            std::fs::remove_file(report).ok();
            return Outcome {
                code: status.code(),
                stderr: reader.join().unwrap(),
                elapsed: t0.elapsed(),
                peak_kib,
            };
        }
        if t0.elapsed() > TIME_LIMIT {
            child.kill().ok();
            child.wait().ok();
            return Outcome { code: None, stderr: "timed out".into(), elapsed: t0.elapsed(), peak_kib: 0 };
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// One case: `check` then `run`; the failures found, as sentences.
fn case(
    root: &Path,
    n: usize,
    kind: &str,
    path: &str,
    value: &str,
    worst: &mut (Duration, u64),
) -> (Option<i32>, Vec<String>) {
    let dir: PathBuf = root.join(format!("c{n}"));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("study.toml"), study(kind, path, value)).unwrap();
    let what = format!("{kind} {path} = {value}");
    let mut bad = Vec::new();
    let report = root.join(format!("c{n}.peak"));
    let check = run(&dir, &["check", "study.toml"], &report);
    let ran = run(&dir, &["run", "study.toml", "--out", "out", "--quiet"], &report);
    for (name, o) in [("check", &check), ("run", &ran)] {
        worst.0 = worst.0.max(o.elapsed);
        worst.1 = worst.1.max(o.peak_kib);
        if !matches!(o.code, Some(0..=2)) {
            bad.push(format!(
                "{what}: {name} exited {:?}: {}",
                o.code,
                o.stderr.lines().next().unwrap_or("")
            ));
        }
        if o.stderr.contains("panicked") {
            bad.push(format!("{what}: {name} panicked: {}", o.stderr));
        }
    }
    if (check.code == Some(2)) != (ran.code == Some(2)) {
        bad.push(format!("{what}: check exited {:?} but run {:?}: {}", check.code, ran.code, ran.stderr));
    }
    let left = entries(&dir);
    let expected: Vec<String> = if dir.join("out").exists() {
        vec!["out".into(), "study.toml".into()]
    } else {
        vec!["study.toml".into()]
    };
    if left != expected {
        bad.push(format!("{what}: files outside the output folder: {left:?}"));
    }
    if ran.code == Some(2) && dir.join("out").exists() {
        bad.push(format!("{what}: exit 2 left the output folder: {:?}", entries(&dir.join("out"))));
    }
    if dir.join("out").exists() {
        for name in entries(&dir.join("out")) {
            if name == ".study.lock" || name.contains(".tmp") || name.starts_with("samples.journal") {
                bad.push(format!("{what}: left {name} in the output folder"));
            }
        }
    }
    std::fs::remove_dir_all(&dir).ok();
    (ran.code, bad)
}

#[test]
fn every_numeric_parameter_at_every_extreme_runs_to_a_verdict() {
    let root = std::env::temp_dir().join(format!("study-campaign-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let paths = paths();
    assert!(paths.len() > 40, "the defaults give the parameter paths: {paths:?}");
    let mut cases: Vec<(&str, String, &str)> = Vec::new();
    for p in &paths {
        for v in VALUES {
            cases.push(("launch", p.clone(), v));
        }
    }
    let mut sized: Vec<String> =
        paths.iter().filter(|p| p.starts_with("manoeuvre.") || p.starts_with("solver.")).cloned().collect();
    sized.push("launch.output_dt".into());
    for p in &sized {
        for v in VALUES {
            cases.push(("robustness", p.clone(), v));
        }
    }
    for v in VALUES {
        cases.push(("launch", "launch.output_dt".into(), v));
    }
    // Two workers: the cases are independent.
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new((
        BTreeMap::<String, usize>::new(),
        Vec::<String>::new(),
        (Duration::ZERO, 0u64),
    ));
    let t0 = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some((kind, path, value)) = cases.get(i) else { break };
                    let mut worst = (Duration::ZERO, 0);
                    let (code, bad) = case(&root, i, kind, path, value, &mut worst);
                    let mut r = results.lock().unwrap();
                    *r.0.entry(format!("exit {code:?}")).or_default() += 1;
                    r.1.extend(bad);
                    r.2 = (r.2.0.max(worst.0), r.2.1.max(worst.1));
                }
            });
        }
    });
    let (exits, bad, worst) = results.into_inner().unwrap();
    println!(
        "campaign: {} cases ({} paths × {} values, launch and robustness), exits {exits:?}, worst command {:.2} s, largest peak memory {:.0} MiB, all in {:.1} s",
        cases.len(),
        paths.len() + 1,
        VALUES.len(),
        worst.0.as_secs_f64(),
        worst.1 as f64 / 1024.0,
        t0.elapsed().as_secs_f64()
    );
    std::fs::remove_dir_all(&root).ok();
    assert!(bad.is_empty(), "{} failures:\n{}", bad.len(), bad.join("\n"));
    assert!(exits.len() > 1, "the campaign saw more than one outcome: {exits:?}");
}
