//! The pages the binary writes, read as a reader would: the `study replay` commands of a
//! robustness report run as printed (from the folder the study was run from, through a shell,
//! the study file's path holding a space and a quote), and the characteristic and launch kinds
//! write an `index.html` whose every linked file exists and print their key numbers at the end of
//! `study run`, with `--quiet` too.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_study");
const STUDIES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../studies");

struct Temp(PathBuf);

impl Temp {
    fn new(tag: &str) -> Temp {
        let p = std::env::temp_dir().join(format!("study-pages-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        Temp(p)
    }
}

impl Drop for Temp {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("test failed: its files are kept in {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn study(cwd: &Path, args: &[&str]) -> Output {
    Command::new(BIN).args(args).current_dir(cwd).output().expect("spawn the study binary")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// HTML text back to plain text (the entities `write::escape` writes).
fn unescape(s: &str) -> String {
    s.replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", "\"").replace("&amp;", "&")
}

/// Every local file a page links to (`src` and `href`) exists beside it.
fn links_exist(dir: &Path) {
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    let mut rest = html.as_str();
    let mut n = 0;
    while let Some(at) = rest.find(|c| c == 's' || c == 'h') {
        rest = &rest[at..];
        let attr = ["src=\"", "href=\""].into_iter().find(|a| rest.starts_with(a));
        let Some(attr) = attr else {
            rest = &rest[1..];
            continue;
        };
        let value = &rest[attr.len()..];
        let end = value.find('"').unwrap();
        let link = unescape(&value[..end]);
        assert!(!link.contains("://"), "{}: a link off the page's folder: {link}", dir.display());
        assert!(dir.join(&link).is_file(), "{}: links to {link}, which is not there", dir.display());
        n += 1;
        rest = &value[end..];
    }
    assert!(n > 0, "{}: no links", dir.display());
}

const ROBUST: &str = r#"
name = "pages"
kind = "robustness"
samples = 16
seed = 3
design = "sobol"

[[uncertain]]
path = "clutch.mu"
also = ["clutch.mu_s"]
dist = { kind = "uniform", low = 0.25, high = 0.31 }

[[uncertain]]
path = "clutch.spring.wear.wear"
dist = { kind = "uniform", low = 0.0, high = 0.001 }

[[gate]]
metric = "slip_time_s"
statistic = "p95"
at_most = 5.0

[[gate]]
metric = "engine_dip_rpm"
exceeds = 400.0
probability_at_most = 0.5
"#;

#[test]
fn the_replay_commands_of_the_report_run_as_printed() {
    let t = Temp::new("replay");
    std::fs::create_dir_all(t.0.join("my studies")).unwrap();
    let file = "my studies/it's robust.toml";
    std::fs::write(t.0.join(file), ROBUST).unwrap();
    let o = study(&t.0, &["run", file, "--out", "out", "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let html = std::fs::read_to_string(t.0.join("out/index.html")).unwrap();
    let commands: Vec<String> = html
        .split("<code>")
        .skip(1)
        .filter_map(|c| c.split_once("</code>").map(|(c, _)| unescape(c)))
        .filter(|c| c.starts_with("study replay "))
        .collect();
    assert!(commands.len() >= 2, "one command per gated metric: {commands:?}");
    for c in &commands {
        let line = c.replacen("study", &format!("'{BIN}'"), 1);
        let o = Command::new("sh").arg("-c").arg(&line).current_dir(&t.0).output().unwrap();
        assert_eq!(o.status.code(), Some(0), "{line}\n{}", stderr(&o));
        let out = c.rsplit_once("--out ").map(|(_, d)| t.0.join(d.trim())).unwrap();
        for f in ["metrics.json", "sample_trajectory.csv", "index.html"] {
            assert!(out.join(f).is_file(), "{c}: no {f} in {}", out.display());
        }
        links_exist(&out);
    }
    links_exist(&t.0.join("out"));
}

#[test]
fn characteristic_and_launch_studies_write_a_page_and_print_their_key_numbers() {
    let t = Temp::new("kinds");
    for (name, printed, on_page) in [
        ("paper-static", ["kiss point x̄", "pre-charge Fn0(w)", "peak transmissible torque"], "Key numbers"),
        ("paper-launch", ["lock-up time [s]", "peak jerk [m/s³]", "engine dip [rpm]"], "lock-up time [s]"),
    ] {
        let file = format!("{STUDIES}/{name}.toml");
        for quiet in [false, true] {
            let out = t.0.join(format!("{name}-{quiet}"));
            let mut args = vec!["run", file.as_str(), "--out", out.to_str().unwrap()];
            if quiet {
                args.push("--quiet");
            }
            let o = study(&t.0, &args);
            assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
            let err = stderr(&o);
            for p in printed {
                assert!(err.contains(p), "{name} (--quiet {quiet}) does not print {p}:\n{err}");
            }
            let html = std::fs::read_to_string(out.join("index.html")).unwrap();
            assert!(html.contains(on_page) && html.contains(&format!("{name}.toml")), "{name}: {html}");
            links_exist(&out);
        }
    }
    // The launch page lists every case with its status.
    let html = std::fs::read_to_string(t.0.join("paper-launch-true/index.html")).unwrap();
    for case in ["nominal", "R0 = 94.4 mm", "µ = 0.32", "wear 1 mm", "hysteresis × 2"] {
        assert!(html.contains(&format!("<td>{case}</td>")), "case {case} missing");
    }
    assert_eq!(html.matches(">locked</td>").count(), 6);
    // Plant changes in the shown units: R0 in mm, wear in mm.
    assert!(
        html.contains("first-contact radius R0 = 94.4 mm") && html.contains("facing wear w = 1 mm"),
        "{html}"
    );
}
