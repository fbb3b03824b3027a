//! The function kind and the Sobol' indices through the `study` binary: Ishigami and a G function
//! with exact indices, every index inside its interval and within 0.02 of the exact value at
//! N = 2^13; byte-identical outputs across thread counts, shards + merge and a resume; a Sobol'
//! robustness study's A rows compared with the same study without indices; failed runs counted
//! per block; the file rules of the new keys.

mod common;

use common::{Dir, study, text};

const PI: &str = "3.141592653589793";

fn ishigami(samples: u64, extra: &str) -> String {
    let u = format!("dist = {{ kind = \"uniform\", low = -{PI}, high = {PI} }}");
    format!(
        "name = \"ishi\"\nkind = \"function\"\nsamples = {samples}\nseed = 4\nsobol_indices = true\n{extra}\n[function]\nname = \"ishigami\"\n\n[[uncertain]]\npath = \"x1\"\n{u}\n\n[[uncertain]]\npath = \"x2\"\n{u}\n\n[[uncertain]]\npath = \"x3\"\n{u}\n\n[[gate]]\nmetric = \"y\"\nstatistic = \"p95\"\nat_most = 12.0\n"
    )
}

fn g_function(a: &[f64], samples: u64, seed: u64) -> String {
    let mut s = format!(
        "name = \"g\"\nkind = \"function\"\nsamples = {samples}\nseed = {seed}\nsobol_indices = true\n\n[function]\nname = \"sobol-g\"\na = {a:?}\n"
    );
    for i in 1..=a.len() {
        s.push_str(&format!(
            "\n[[uncertain]]\npath = \"x{i}\"\ndist = {{ kind = \"uniform\", low = 0.0, high = 1.0 }}\n"
        ));
    }
    s
}

fn summary(d: &Dir, out: &str) -> serde_json::Value {
    serde_json::from_str(&d.read(&format!("{out}/summary.json"))).unwrap()
}

fn run(d: &Dir, file: &str, out: &str, more: &[&str]) {
    let mut args = vec!["run", file, "--out", out, "--quiet"];
    args.extend_from_slice(more);
    let o = study(&d.0, &args);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
}

/// Every index of metric `y` within its interval and within `tol` of the exact value.
fn check_indices(s: &serde_json::Value, first: &[f64], total: &[f64], tol: f64) {
    let ix = &s["sobol"]["y"];
    for (kind, exact) in [("first", first), ("total", total)] {
        for (i, x) in exact.iter().enumerate() {
            let e = &ix[kind][format!("x{}", i + 1)];
            let (est, lo, hi) = (
                e["estimate"].as_f64().unwrap(),
                e["ci95"][0].as_f64().unwrap(),
                e["ci95"][1].as_f64().unwrap(),
            );
            assert!((est - x).abs() < tol, "{kind} x{}: {est} against exact {x}", i + 1);
            assert!(lo <= *x && *x <= hi, "{kind} x{}: exact {x} outside [{lo}, {hi}]", i + 1);
        }
    }
}

#[test]
fn ishigami_indices_match_the_exact_values_through_the_cli() {
    let d = Dir::new("sobol-ishigami");
    d.write("i.toml", &ishigami(8192, ""));
    run(&d, "i.toml", "out", &[]);
    let s = summary(&d, "out");
    assert_eq!((s["samples"].as_u64(), s["runs"].as_u64()), (Some(8192), Some(8192 * 5)));
    check_indices(&s, &[0.3139, 0.4424, 0.0], &[0.5576, 0.4424, 0.2437], 0.02);
    // The exact values are on the page beside the estimates.
    let html = d.read("out/index.html");
    assert!(
        html.contains("exact S_i")
            && html.contains("sobol_y.svg")
            && html.contains("sobol_convergence_y.svg")
    );
    // The gate's convergence sentence.
    assert!(html.contains("samples would halve it"), "no convergence sentence");
}

#[test]
fn g_functions_of_other_coefficients_match_their_exact_values() {
    let d = Dir::new("sobol-g");
    for (k, a) in [
        vec![0.0, 1.0, 4.5, 9.0, 99.0, 99.0, 99.0, 99.0],
        vec![0.5, 2.0, 3.0, 20.0, 50.0],
        vec![0.2, 0.2, 6.0],
    ]
    .iter()
    .enumerate()
    {
        let file = format!("g{k}.toml");
        d.write(&file, &g_function(a, 8192, 20 + k as u64));
        let out = format!("out{k}");
        run(&d, &file, &out, &[]);
        let vi: Vec<f64> = a.iter().map(|ai| 1.0 / (3.0 * (1.0 + ai) * (1.0 + ai))).collect();
        let prod: f64 = vi.iter().map(|v| 1.0 + v).product();
        let v = prod - 1.0;
        let first: Vec<f64> = vi.iter().map(|x| x / v).collect();
        let total: Vec<f64> = vi.iter().map(|x| x * prod / (1.0 + x) / v).collect();
        check_indices(&summary(&d, &out), &first, &total, 0.02);
    }
}

#[test]
fn threads_shards_merge_and_resume_give_the_same_bytes() {
    let d = Dir::new("sobol-bytes");
    d.write("i.toml", &ishigami(1000, "replicates = 8\n"));
    // The pages name the study file as given; a merge names it by its canonical path.
    let file = std::fs::canonicalize(d.0.join("i.toml")).unwrap();
    let file = file.to_str().unwrap();
    run(&d, file, "one", &["--threads", "1"]);
    run(&d, file, "two", &["--threads", "2"]);
    // Three shards of 5000 runs cut blocks apart (5000 / 3 is not a multiple of 5).
    let mut dirs = Vec::new();
    for k in 0..3 {
        let out = format!("shard{k}");
        run(&d, file, &out, &["--shard", &format!("{k}/3")]);
        dirs.push(out);
    }
    let mut args = vec!["merge"];
    args.extend(dirs.iter().map(|s| s.as_str()));
    args.extend(["--out", "merged"]);
    let o = study(&d.0, &args);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    // (kill -9 and --resume with Sobol' indices: tests/cli.rs, killed_sobol_run_resumes_…)
    for f in
        ["summary.json", "samples.csv", "index.html", "junit.xml", "sobol_y.svg", "convergence_gate_0.svg"]
    {
        let a = d.read(&format!("one/{f}"));
        for other in ["two", "merged"] {
            assert!(a == d.read(&format!("{other}/{f}")), "{f} differs in {other}");
        }
    }
}

#[test]
fn a_robustness_study_with_indices_compares_with_one_without_on_its_a_rows() {
    let d = Dir::new("sobol-compare");
    let base = "name = \"plain\"\nkind = \"robustness\"\nsamples = 16\nseed = 3\n[solver]\nrtol = 1e-5\natol = 1e-7\n\n[[uncertain]]\npath = \"clutch.mu\"\nalso = [\"clutch.mu_s\"]\ndist = { kind = \"uniform\", low = 0.25, high = 0.31 }\n\n[[uncertain]]\npath = \"clutch.spring.wear.wear\"\ndist = { kind = \"uniform\", low = 0.0, high = 0.001 }\n";
    d.write("plain.toml", base);
    d.write("indices.toml", &base.replace("name = \"plain\"", "name = \"indices\"\nsobol_indices = true"));
    d.write("c.toml", "name = \"c\"\nbaseline = \"plain.toml\"\ncandidate = \"indices.toml\"\n");
    let o = study(&d.0, &["compare", "c.toml", "--out", "cmp", "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let s: serde_json::Value = serde_json::from_str(&d.read("cmp/summary.json")).unwrap();
    assert_eq!(s["samples"], 16);
    // The same launches: no change in any statistic.
    for (_, m) in s["metrics"].as_object().unwrap() {
        for (_, st) in m["statistics"].as_object().unwrap() {
            assert_eq!(st["change"].as_f64(), Some(0.0), "{st}");
        }
    }
    assert!(s["intervals"].as_str().unwrap().contains("replicates"));
    let ind: serde_json::Value = serde_json::from_str(&d.read("cmp/candidate/summary.json")).unwrap();
    assert_eq!((ind["samples"].as_u64(), ind["runs"].as_u64()), (Some(16), Some(64)));
    assert_eq!(ind["sobol"]["slip_time_s"]["dropped"], 0);
}

#[test]
fn failed_runs_drop_their_blocks_and_are_counted() {
    // Failures from an Ishigami input sampled from a lognormal so wide that x⁴ overflows to ∞
    // in some runs (ln x > 177.8, z > 2.2 for sigma = 80: 1.3 % of the runs), y = ±∞: a failed
    // sample.
    let d = Dir::new("sobol-failed");
    let text_ = ishigami(256, "").replacen(
        &format!("path = \"x3\"\ndist = {{ kind = \"uniform\", low = -{PI}, high = {PI} }}"),
        "path = \"x3\"\ndist = { kind = \"lognormal\", mu = 0.0, sigma = 80.0 }",
        1,
    );
    d.write("f.toml", &text_);
    let o = study(&d.0, &["run", "f.toml", "--out", "out", "--quiet"]);
    // The p95 gate sees failures as +∞ and fails: exit 1, every output written.
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let s = summary(&d, "out");
    let csv = d.read("out/samples.csv");
    let failed_runs: Vec<u64> = csv
        .lines()
        .skip(1)
        .filter(|l| l.contains(",failed,"))
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert!(!failed_runs.is_empty(), "the lognormal's tail must overflow x⁴ somewhere");
    let mut blocks: Vec<u64> = failed_runs.iter().map(|i| i / 5).collect();
    blocks.dedup();
    assert_eq!(s["sobol"]["y"]["dropped"].as_u64(), Some(blocks.len() as u64));
    assert_eq!(s["sobol"]["y"]["blocks"].as_u64(), Some(256 - blocks.len() as u64));
    // The A rows that failed are the distribution's failed samples.
    let a_failed = failed_runs.iter().filter(|i| *i % 5 == 0).count();
    assert_eq!(s["failed"].as_u64(), Some(a_failed as u64));
    assert!(d.read("out/index.html").contains(&format!("{} dropped", blocks.len())));
}

#[test]
fn the_new_keys_are_checked() {
    let d = Dir::new("sobol-rules");
    let cases = [
        (ishigami(8, "replicates = 1\n"), "`replicates`: must lie in [2, 1024]"),
        (ishigami(4, "replicates = 8\n"), "`replicates`: must be at most samples = 4"),
        (
            ishigami(8, "").replace("path = \"x2\"", "path = \"x7\""),
            "`uncertain[1].path`: `x7`: the ishigami function's inputs are x1, x2, x3",
        ),
        (
            ishigami(8, "").replace(
                "[function]\nname = \"ishigami\"",
                "[function]\nname = \"ishigami\"\n\n[clutch]\nmu = 0.3",
            ),
            "a function study has no clutch model: remove the [clutch] section",
        ),
        (g_function(&[-1.0, 2.0], 8, 1), "`function.a`: must be >= 0"),
        (
            "name = \"f\"\nkind = \"function\"\n".to_string(),
            "`function`: a function study needs a [function] section",
        ),
    ];
    for (i, (file, want)) in cases.iter().enumerate() {
        let name = format!("bad{i}.toml");
        d.write(&name, file);
        let o = study(&d.0, &["check", &name]);
        assert_eq!(o.status.code(), Some(2), "{name} accepted:\n{file}");
        let err = text(&o.stderr);
        assert!(err.contains(want), "{name}: {err} does not say {want}");
    }
}

/// The review's cases: a probability gate at confidence ≤ 1/2; one stratified parameter (every
/// replicate holds the same count below the median: no spread, the independent-sample interval
/// instead of a zero-width one); more shards than samples but not than runs; the default
/// replicates follow `--samples`; a replay cannot use fewer samples than replicates; the fan
/// charts count the A rows only; compare's replay commands name each side's own run.
#[test]
fn the_reviews_cases_hold() {
    let d = Dir::new("sobol-review");
    let one = "name = \"one\"\nkind = \"function\"\nsamples = 256\n\n[function]\nname = \"linear\"\na = [1.0]\n\n[[uncertain]]\npath = \"x1\"\ndist = { kind = \"uniform\", low = 0.0, high = 1.0 }\n\n[[gate]]\nmetric = \"y\"\nexceeds = 0.9\nprobability_at_most = 0.5\nconfidence = 0.3\n";
    d.write("one.toml", one);
    run(&d, "one.toml", "one", &[]);
    let s = summary(&d, "one");
    let ci = &s["metrics"]["y"]["ci95"]["p50"];
    let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
    assert!(lo < 0.5 && 0.5 < hi, "the median's interval [{lo}, {hi}] must hold 0.5 and have a width");
    // At 30 % confidence the bound lies below the estimate: no panic, a verdict.
    assert!(s["gates"][0]["value"].as_f64().unwrap() <= s["gates"][0]["estimate"].as_f64().unwrap());
    // 17 shards of 16 samples (80 runs) merge.
    d.write("i16.toml", &ishigami(16, ""));
    let mut dirs = Vec::new();
    for k in 0..17 {
        let out = format!("s{k}");
        run(&d, "i16.toml", &out, &["--shard", &format!("{k}/17")]);
        dirs.push(out);
    }
    let mut args = vec!["merge"];
    args.extend(dirs.iter().map(|s| s.as_str()));
    args.extend(["--out", "m16"]);
    let o = study(&d.0, &args);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    // The default replicates follow the run's sample count.
    run(&d, "one.toml", "four", &["--samples", "4"]);
    assert_eq!(summary(&d, "four")["replicates"], 4);
    d.write("eight.toml", &one.replace("samples = 256", "samples = 256\nreplicates = 8"));
    let o = study(&d.0, &["run", "eight.toml", "--samples", "4", "--out", "x", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("replicates = 8, and each replicate needs a sample"));
    let o = study(&d.0, &["replay", "eight.toml", "--sample", "1", "--samples", "4", "--out", "r"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(!d.0.join("r").exists());
    // Second review: `--samples 1` on a sobol design (replicates 1) is refused like the file's.
    let o = study(&d.0, &["run", "one.toml", "--samples", "1", "--out", "x1", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("needs at least 2 samples and 2 replicates"), "{}", text(&o.stderr));
    // Equal counts over unequal replicates (260 samples in 8: 33 or 32 each, 3 above 0.9 in
    // each) have no spread: the bound is Clopper–Pearson's, above the exact 0.1.
    d.write(
        "uneq.toml",
        &one.replace("samples = 256", "samples = 260\nseed = 74\nreplicates = 8")
            .replace("confidence = 0.3\n", ""),
    );
    run(&d, "uneq.toml", "uneq", &[]);
    let s = summary(&d, "uneq");
    assert!(s["gates"][0]["value"].as_f64().unwrap() >= 0.1, "{}", s["gates"][0]["detail"]);
    // Replicate means equal to rounding (two discrete inputs): the mean's interval holds the
    // exact 0.8 with a width.
    let disc = "name = \"disc\"\nkind = \"function\"\nsamples = 256\n\n[function]\nname = \"linear\"\na = [1.0, 1.0]\n\n[[uncertain]]\npath = \"x1\"\ndist = { kind = \"discrete\", values = [0.1, 0.7] }\n\n[[uncertain]]\npath = \"x2\"\ndist = { kind = \"discrete\", values = [0.1, 0.7] }\n";
    d.write("disc.toml", disc);
    run(&d, "disc.toml", "disc", &[]);
    let ci = &summary(&d, "disc")["metrics"]["y"]["ci95"]["mean"];
    let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
    assert!(lo < 0.8 && 0.8 < hi, "[{lo}, {hi}]");
}

#[test]
fn the_fan_counts_the_a_rows_and_compare_replays_each_sides_run() {
    let d = Dir::new("sobol-fan");
    let base = "name = \"plain\"\nkind = \"robustness\"\nsamples = 16\nseed = 3\n[solver]\nrtol = 1e-5\natol = 1e-7\n\n[[uncertain]]\npath = \"clutch.mu\"\nalso = [\"clutch.mu_s\"]\ndist = { kind = \"uniform\", low = 0.25, high = 0.34 }\n\n[[uncertain]]\npath = \"clutch.spring.wear.wear\"\ndist = { kind = \"uniform\", low = 0.0, high = 0.001 }\n";
    d.write("plain.toml", base);
    d.write("indices.toml", &base.replace("name = \"plain\"", "name = \"indices\"\nsobol_indices = true"));
    run(&d, "plain.toml", "plain", &[]);
    run(&d, "indices.toml", "indices", &[]);
    assert!(d.read("plain/fan.csv") == d.read("indices/fan.csv"), "the fan must count the A rows only");
    // A candidate that changes the launches: halved engine-speed gain.
    d.write(
        "tuned.toml",
        &base
            .replace("name = \"plain\"", "name = \"tuned\"")
            .replace("[solver]", "[controller]\nengine_kp = 4.0\n\n[solver]"),
    );
    d.write("c.toml", "name = \"c\"\nbaseline = \"indices.toml\"\ncandidate = \"tuned.toml\"\n");
    let o = study(&d.0, &["compare", "c.toml", "--out", "cmp", "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    // Every replay command on the page runs: each side's own run index.
    let html = d.read("cmp/index.html");
    let mut seen = 0;
    for cmd in html.split("<code>study replay ").skip(1) {
        let cmd = &cmd[..cmd.find("</code>").unwrap()];
        let words: Vec<&str> = cmd.split_whitespace().collect();
        let sample: u64 = words[words.iter().position(|w| *w == "--sample").unwrap() + 1].parse().unwrap();
        let file = words[0].trim_matches('\'');
        let limit = if file.ends_with("indices.toml") { 16 * 4 } else { 16 };
        assert!(file.ends_with("indices.toml") || file.ends_with("tuned.toml"), "{cmd}");
        assert!(sample < limit, "{cmd}");
        if file.ends_with("indices.toml") {
            assert_eq!(sample % 4, 0, "an A row: {cmd}");
        }
        seen += 1;
    }
    assert!(seen > 0, "no replay command on the page");
}
