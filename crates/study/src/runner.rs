//! Running a robustness study: samples in parallel, a journal for `--resume`, shards and merge.
//!
//! Sample i's parameters come from point i of the design (its own stream of the study seed), so
//! a sample's result does not depend on which thread, chunk or shard computed it. Chunks of
//! samples run in parallel on rayon and are appended, in index order, to the journal
//! `samples.journal.csv` in the output folder, flushed after every chunk (a chunk's rows are
//! written while the next chunk simulates, so at most two chunks are in flight). A killed run leaves the
//! journal; `--resume` reads the complete rows back (a torn last row is dropped and recomputed)
//! and computes only what is missing. At the end `samples.csv`, `summary.json` and `junit.xml` are
//! written atomically and the journal is removed.
//!
//! A shard K/N runs the contiguous index block [K·n/N, (K+1)·n/N) and writes its `samples.csv` and
//! `shard.json`; `study merge` checks that the shards come from the same study file, seed and
//! sample count and cover every index once, and writes exactly the unsharded outputs.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde_json::json;

use clutch::Metrics;

use crate::output::OutDir;
use crate::report::{FAN_DT, Fan};
use crate::study::Study;
use crate::summary::{self, SampleResult};

/// Time spent per phase \[ns\] and right-hand-side evaluations, summed over a process (for
/// `study bench`; they never enter a result).
pub mod phase {
    use std::sync::atomic::{AtomicU64, Ordering};
    /// Simulating the launches (wall time of the parallel chunks, the journal of the previous
    /// chunk running beside them).
    pub static SIMULATE: AtomicU64 = AtomicU64::new(0);
    /// Appending the journal (inside the simulation's wall time, on one of its threads).
    pub static JOURNAL: AtomicU64 = AtomicU64::new(0);
    /// Statistics and gates.
    pub static STATISTICS: AtomicU64 = AtomicU64::new(0);
    /// Writing samples.csv, summary.json, junit.xml, charts and index.html.
    pub static REPORT: AtomicU64 = AtomicU64::new(0);
    /// Right-hand-side evaluations of all launches.
    pub static RHS_EVALS: AtomicU64 = AtomicU64::new(0);
    /// Adds the time since `t0` to a phase.
    pub fn add(p: &AtomicU64, t0: std::time::Instant) {
        p.fetch_add(t0.elapsed().as_nanos() as u64, Ordering::Relaxed);
    }
}

/// Wall time between saves of the journal's fan counts.
const FAN_SAVE: std::time::Duration = std::time::Duration::from_secs(2);

/// Samples per chunk between journal flushes.
const CHUNK: u64 = 256;

/// Journal file name.
pub const JOURNAL: &str = "samples.journal.csv";
/// The fan-chart counts of the journal's rows.
const JOURNAL_FAN: &str = "samples.journal.fan";

/// The fan grid of a study: from 0 to the nominal horizon plus settling window.
fn new_fan(study: &Study) -> Fan {
    let m = &study.nominal.manoeuvre;
    Fan::new(m.horizon + m.settle)
}

/// Command-line choices of a run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Sample count (overrides the file).
    pub samples: u64,
    /// Seed (overrides the file).
    pub seed: u64,
    /// Shard (k, n).
    pub shard: Option<(u64, u64)>,
    /// Continue from the journal.
    pub resume: bool,
    /// No progress bar.
    pub quiet: bool,
}

/// FNV-1a 64 of the study text: identifies a study file in journals and shards.
pub fn fingerprint(text: &str) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

/// The samples.csv header for these parameter names.
pub fn header(params: &[String]) -> Vec<String> {
    let mut h = vec!["index".to_string()];
    h.extend(params.iter().cloned());
    h.extend(Metrics::NAMES.iter().map(|s| s.to_string()));
    h.push("status".into());
    h.push("reason".into());
    h
}

fn fmt(v: f64) -> String {
    if v.is_nan() { String::new() } else { format!("{v}") }
}

/// One CSV record of a result.
fn record(r: &SampleResult) -> Vec<String> {
    let mut rec = vec![r.index.to_string()];
    rec.extend(r.values.iter().map(|v| fmt(*v)));
    rec.extend(r.metrics.iter().map(|v| fmt(*v)));
    rec.push(r.status.to_string());
    rec.push(r.reason.to_string());
    rec
}

fn to_csv(header: &[String], results: &[SampleResult]) -> anyhow::Result<Vec<u8>> {
    let mut out = Vec::new();
    write_csv(&mut out, header, results)?;
    Ok(out)
}

/// Writes the header and the rows as CSV into `w`.
fn write_csv(w: impl std::io::Write, header: &[String], results: &[SampleResult]) -> anyhow::Result<()> {
    let mut w = csv::Writer::from_writer(w);
    w.write_record(header)?;
    for r in results {
        w.write_record(record(r))?;
    }
    w.flush()?;
    Ok(())
}

/// Parses result rows (after the header); rows that do not parse are dropped (a torn last row).
fn parse_rows(text: &str, params: usize) -> (Vec<String>, Vec<SampleResult>) {
    let mut rdr = csv::ReaderBuilder::new().flexible(true).from_reader(text.as_bytes());
    let header: Vec<String> = rdr.headers().map(|h| h.iter().map(String::from).collect()).unwrap_or_default();
    let mut out = Vec::new();
    let want = 1 + params + 9 + 2;
    for rec in rdr.records() {
        let Ok(rec) = rec else { break };
        if rec.len() != want {
            continue;
        }
        let f = |s: &str| if s.is_empty() { Some(f64::NAN) } else { s.parse::<f64>().ok() };
        let Ok(index) = rec[0].parse::<u64>() else { continue };
        let values: Option<Vec<f64>> = (1..1 + params).map(|i| f(&rec[i])).collect();
        let metrics: Option<Vec<f64>> = (1 + params..1 + params + 9).map(|i| f(&rec[i])).collect();
        let (Some(values), Some(metrics)) = (values, metrics) else { continue };
        let Some(status) = summary::STATUSES.iter().copied().find(|s| *s == &rec[want - 2]) else { continue };
        out.push(SampleResult {
            index,
            values: values.into(),
            status,
            reason: rec[want - 1].into(),
            metrics: metrics.try_into().expect("nine metrics"),
        });
    }
    (header, out)
}

/// Runs sample i: its result, and its values on the `points` of the fan-chart grid.
pub fn run_sample(
    study: &Study,
    sampler: &crate::design::Sampler,
    i: u64,
    points: usize,
) -> (SampleResult, Vec<[f64; 4]>) {
    let r = &study.robust;
    let values: Box<[f64]> = r.values(sampler, i).into();
    // Only the fan-chart values of the grid points are kept (32 bytes a point, not a Sample).
    let mut grid = Vec::with_capacity(points);
    let res = match r.launch(study, &values) {
        Err(e) => SampleResult {
            index: i,
            values,
            status: "failed",
            reason: format!("invalid parameters: {e}").into(),
            metrics: [f64::NAN; 9],
        },
        Ok(l) => {
            // A panic inside the model must not abort the study: it becomes this sample's failure.
            let sim = || l.simulate_signals(FAN_DT, |s| grid.extend(Fan::grid_point(s)));
            match std::panic::catch_unwind(std::panic::AssertUnwindSafe(sim)) {
                Ok(o) => SampleResult {
                    index: i,
                    values,
                    status: {
                        phase::RHS_EVALS
                            .fetch_add(o.counters.rhs_evals, std::sync::atomic::Ordering::Relaxed);
                        o.status.name()
                    },
                    reason: o.reason.into(),
                    metrics: o.metrics.values(),
                },
                Err(_) => SampleResult {
                    index: i,
                    values,
                    status: "failed",
                    reason: "the simulation panicked".into(),
                    metrics: [f64::NAN; 9],
                },
            }
        }
    };
    Fan::hold(&mut grid, points);
    (res, grid)
}

/// The meta data that a journal and a shard record.
fn meta(study: &Study, opts: &RunOptions, path: &Path) -> serde_json::Value {
    json!({
        "study": study.name,
        "file": std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf()),
        "fingerprint": fingerprint(&study.source.text),
        "samples": opts.samples,
        "seed": opts.seed,
        "shard": opts.shard.map(|(k, n)| json!([k, n])),
    })
}

/// Runs a robustness study. Returns whether every gate passed (always true for a shard).
pub fn run(study: &Study, study_path: &Path, out: &OutDir, opts: &RunOptions) -> anyhow::Result<bool> {
    let n = opts.samples;
    let (lo, hi) = match opts.shard {
        None => (0, n),
        Some((k, m)) => (k * n / m, (k + 1) * n / m),
    };
    let sampler = study.robust.sampler(n, opts.seed)?;
    let params = study.robust.parameter_names();
    let header = header(&params);
    let meta = meta(study, opts, study_path);
    let journal = out.file(JOURNAL);
    let meta_file = out.file("samples.journal.json");
    let fan_file = out.file(JOURNAL_FAN);
    let mut fan = new_fan(study);

    let mut done: Vec<SampleResult> = Vec::new();
    if opts.resume && journal.exists() {
        let m: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(&meta_file).unwrap_or_default(),
        )
        .context("the journal's samples.journal.json is missing or unreadable: run without --resume")?;
        if m != meta {
            bail!(
                "{}: the journal was written for another run (study file, samples, seed or shard differ): run without --resume",
                journal.display()
            );
        }
        let mut text = std::fs::read_to_string(&journal)
            .with_context(|| format!("{}: cannot read", journal.display()))?;
        // Rows are appended whole: anything after the last newline is a row torn by the kill.
        text.truncate(text.rfind('\n').map_or(0, |i| i + 1));
        let (h, rows) = parse_rows(&text, params.len());
        if h != header {
            bail!("{}: unexpected header: run without --resume", journal.display());
        }
        // Every journal row is kept. The fan counts were saved with the first n rows (every
        // FAN_SAVE); the rows after those have their trajectories re-simulated for the fan only
        // (deterministic, so the counts are those of an uninterrupted run).
        let saved = std::fs::read(&fan_file).ok().and_then(|b| Fan::from_bytes(&b, fan.points));
        let counted = match saved {
            Some((n_rows, f)) if n_rows as usize <= rows.len() => {
                fan = f;
                n_rows as usize
            }
            _ => 0,
        };
        let extra: Vec<Vec<[f64; 4]>> =
            rows[counted..].par_iter().map(|r| run_sample(study, &sampler, r.index, fan.points).1).collect();
        for grid in &extra {
            fan.add_values(grid);
        }
        done = rows.into_iter().filter(|r| r.index >= lo && r.index < hi).collect();
        done.sort_by_key(|r| r.index);
        done.dedup_by_key(|r| r.index);
    } else if journal.exists() && !opts.resume {
        // A fresh run replaces an earlier, unfinished one.
        std::fs::remove_file(&journal).ok();
    }
    // Rewrite the journal with exactly the complete rows, then append.
    std::fs::write(&meta_file, serde_json::to_string_pretty(&meta)?)
        .with_context(|| format!("{}: cannot write", meta_file.display()))?;
    std::fs::write(&journal, to_csv(&header, &done)?)
        .with_context(|| format!("{}: cannot write", journal.display()))?;
    let mut jf = std::fs::OpenOptions::new()
        .append(true)
        .open(&journal)
        .with_context(|| format!("{}: cannot open", journal.display()))?;

    let have: std::collections::HashSet<u64> = done.iter().map(|r| r.index).collect();
    let todo: Vec<u64> = (lo..hi).filter(|i| !have.contains(i)).collect();
    // Room for every result at once: growing by doubling would hold two copies at the end.
    done.reserve_exact(todo.len());
    let bar = if opts.quiet || !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(hi - lo)
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} launches  {per_sec}  eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(done.len() as u64);
    let fan_tmp = out.file(".samples.journal.fan.tmp");
    save_fan(&fan, done.len(), &fan_tmp, &fan_file)?;
    let mut last_fan_save = std::time::Instant::now();
    // The journal work of a chunk (its rows, its fan counts, the append and flush) runs beside
    // the simulation of the next chunk (rayon::join; first, so that one thread appends before it
    // simulates), so no core waits on it; a kill loses at most the two chunks in flight.
    let points = fan.points;
    let mut chunks = todo.chunks(CHUNK as usize);
    let mut pending: Vec<(SampleResult, Vec<[f64; 4]>)> = Vec::new();
    loop {
        let next = chunks.next();
        let t0 = std::time::Instant::now();
        let rows = std::mem::take(&mut pending);
        let (journaled, simulated) = rayon::join(
            || -> anyhow::Result<()> {
                if rows.is_empty() {
                    return Ok(());
                }
                let t0 = std::time::Instant::now();
                let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(Vec::new());
                for (r, grid) in &rows {
                    w.write_record(record(r))?;
                    fan.add_values(grid);
                }
                jf.write_all(&w.into_inner()?)
                    .with_context(|| format!("{}: cannot append", journal.display()))?;
                jf.flush().with_context(|| format!("{}: cannot append", journal.display()))?;
                bar.inc(rows.len() as u64);
                done.extend(rows.into_iter().map(|(r, _)| r));
                phase::add(&phase::JOURNAL, t0);
                Ok(())
            },
            || {
                next.map(|c| {
                    c.par_iter().map(|&i| run_sample(study, &sampler, i, points)).collect::<Vec<_>>()
                })
            },
        );
        journaled?;
        // The fan counts (2–3 MB) are saved every FAN_SAVE of wall time, not every chunk; a resume
        // keeps the journal rows the saved counts include and recomputes the rest, so a kill
        // costs at most that much work.
        if last_fan_save.elapsed() >= FAN_SAVE {
            save_fan(&fan, done.len(), &fan_tmp, &fan_file)?;
            last_fan_save = std::time::Instant::now();
        }
        match simulated {
            Some(r) => {
                phase::add(&phase::SIMULATE, t0);
                pending = r;
            }
            None => break,
        }
    }
    bar.finish_and_clear();
    done.sort_by_key(|r| r.index);

    out.write_with("samples.csv", |w| write_csv(w, &header, &done))?;
    let passed = match opts.shard {
        Some(_) => {
            out.write("fan.bin", fan.to_bytes(done.len() as u64))?;
            out.write("shard.json", serde_json::to_string_pretty(&meta)? + "\n")?;
            true
        }
        None => finish(study, study_path, &done, &fan, out)?,
    };
    for f in [&journal, &meta_file, &fan_file] {
        std::fs::remove_file(f).ok();
    }
    Ok(passed)
}

/// Saves the journal's fan counts atomically (temporary file, then rename).
fn save_fan(fan: &Fan, rows: usize, tmp: &Path, file: &Path) -> anyhow::Result<()> {
    if let Err(e) = std::fs::write(tmp, fan.to_bytes(rows as u64)) {
        std::fs::remove_file(tmp).ok();
        return Err(e).with_context(|| format!("{}: cannot write", file.display()));
    }
    std::fs::rename(tmp, file).with_context(|| format!("{}: cannot rename into place", file.display()))
}

/// Writes summary.json, junit.xml and the report from complete results; returns whether all
/// gates passed.
pub fn finish(
    study: &Study,
    study_path: &Path,
    results: &[SampleResult],
    fan: &Fan,
    out: &OutDir,
) -> anyhow::Result<bool> {
    let t0 = std::time::Instant::now();
    let verdicts = summary::verdicts(&study.robust, results);
    let json = summary::summary_json(&study.name, &study.robust, results, &verdicts);
    phase::add(&phase::STATISTICS, t0);
    let t0 = std::time::Instant::now();
    out.write("summary.json", serde_json::to_string_pretty(&json)? + "\n")?;
    out.write("junit.xml", summary::junit_xml(&study.name, &verdicts))?;
    let mut nominal = Vec::new();
    // Recorded as the samples are, so the nominal line and the bands read the same jerk.
    study.nominal.simulate_signals(FAN_DT, |s| nominal.push(*s));
    let path = study_path.display().to_string();
    crate::report::write(study, &path, results, &verdicts, &json, Some((fan, &nominal)), out)?;
    phase::add(&phase::REPORT, t0);
    for v in &verdicts {
        eprintln!("{} gate: {} — {}", if v.passed { "PASS" } else { "FAIL" }, v.name, v.detail);
    }
    let failed = results.iter().filter(|r| r.failed()).count();
    eprintln!("{} samples, {} failed", results.len(), failed);
    Ok(verdicts.iter().all(|v| v.passed))
}

/// Merges shard folders into `out`. Returns the study (for reports) and whether all gates passed.
pub fn merge(dirs: &[PathBuf], out: &Path) -> anyhow::Result<bool> {
    if dirs.is_empty() {
        bail!("merge needs at least one shard folder");
    }
    let mut metas = Vec::new();
    for d in dirs {
        let p = d.join("shard.json");
        let m: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(&p)
                .with_context(|| format!("{}: cannot read (is this a shard folder?)", p.display()))?,
        )
        .with_context(|| format!("{}: not valid JSON", p.display()))?;
        metas.push(m);
    }
    let first = &metas[0];
    let file = PathBuf::from(first["file"].as_str().unwrap_or_default());
    let shards = first["shard"][1].as_u64().unwrap_or(0);
    for (d, m) in dirs.iter().zip(&metas) {
        for key in ["fingerprint", "samples", "seed", "file"] {
            if m[key] != first[key] {
                bail!(
                    "{}: `{key}` differs from {}: the shards are not of one run",
                    d.display(),
                    dirs[0].display()
                );
            }
        }
        if m["shard"][1].as_u64() != Some(shards) {
            bail!("{}: shard count differs from {}", d.display(), dirs[0].display());
        }
    }
    let mut ks: Vec<u64> = metas.iter().filter_map(|m| m["shard"][0].as_u64()).collect();
    ks.sort();
    if ks != (0..shards).collect::<Vec<_>>() {
        bail!("the shards given are {ks:?}; a merge needs every shard 0..{shards} exactly once");
    }
    let mut study =
        Study::load(&file).with_context(|| format!("{}: the shards' study file", file.display()))?;
    study.robust.samples = first["samples"].as_u64().unwrap_or(0);
    study.robust.seed = first["seed"].as_u64().unwrap_or(0);
    if fingerprint(&study.source.text) != first["fingerprint"].as_str().unwrap_or_default() {
        bail!("{}: the study file changed since the shards ran", file.display());
    }
    let params = study.robust.parameter_names();
    let header = header(&params);
    let mut all = Vec::new();
    let mut fan = new_fan(&study);
    for d in dirs {
        let fp = d.join("fan.bin");
        let bytes = std::fs::read(&fp).with_context(|| format!("{}: cannot read", fp.display()))?;
        let (_, f) = Fan::from_bytes(&bytes, fan.points)
            .with_context(|| format!("{}: not a fan file of this study", fp.display()))?;
        fan.merge(&f);
        let p = d.join("samples.csv");
        let text = std::fs::read_to_string(&p).with_context(|| format!("{}: cannot read", p.display()))?;
        let (h, rows) = parse_rows(&text, params.len());
        if h != header {
            bail!("{}: unexpected header", p.display());
        }
        all.extend(rows);
    }
    all.sort_by_key(|r| r.index);
    let n = first["samples"].as_u64().unwrap_or(0);
    if all.len() as u64 != n || all.iter().enumerate().any(|(i, r)| r.index != i as u64) {
        bail!("the shards hold {} rows for {n} samples: some samples are missing or repeated", all.len());
    }
    // The output folder is made only once the shards are known to be complete and consistent.
    let out = OutDir::create(out)?;
    let _lock = out.lock()?;
    out.write_with("samples.csv", |w| write_csv(w, &header, &all))?;
    finish(&study, &file, &all, &fan, &out)
}
