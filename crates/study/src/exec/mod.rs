//! Stage 3: running a robustness study: samples in parallel, a journal for `--resume`, shards and merge.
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
use std::path::Path;

use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

pub mod fan;
pub mod out;
pub mod results;
pub mod shard;

pub use fan::Fan;
pub use out::OutDir;
pub use results::SampleResult;
pub use shard::RunMeta;

use crate::plan::Plan;
use crate::{Error, Result, refuse};
use fan::Signals;
use results::{header, parse_rows, record, to_csv, write_csv};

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
/// The journal's meta data.
const JOURNAL_META: &str = "samples.journal.json";
/// The fan-chart counts of the journal's rows.
const JOURNAL_FAN: &str = "samples.journal.fan";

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

impl RunOptions {
    /// The block of sample indices this run computes: all, or shard k's `[k·n/m, (k+1)·n/m)`.
    pub fn block(&self) -> (u64, u64) {
        let n = self.samples;
        match self.shard {
            None => (0, n),
            Some((k, m)) => (k * n / m, (k + 1) * n / m),
        }
    }
}

/// What a run computed: every sample of its block in index order, and their fan counts.
pub struct Run {
    /// Results in index order.
    pub results: Vec<SampleResult>,
    /// Fan-chart counts of every result.
    pub fan: Fan,
    /// The run's identity.
    pub meta: RunMeta,
}

thread_local! {
    /// Whether this thread is inside [`caught`] (its panics are reported as outcomes, not printed).
    static CATCHING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs one simulation, turning a panic inside the model into a `failed` outcome whose reason
/// is "the simulation panicked: " and the panic's message. Such a panic is not printed (a
/// process-wide panic hook, installed on first use, stays silent inside `caught` and prints as
/// usual everywhere else). Used for every launch a study runs: samples, the nominal, perturbed
/// and replayed launches.
pub fn caught(sim: impl FnOnce() -> clutch::Outcome) -> clutch::Outcome {
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !CATCHING.with(|c| c.get()) {
                default(info);
            }
        }));
    });
    let was = CATCHING.with(|c| c.replace(true));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(sim));
    CATCHING.with(|c| c.set(was));
    result.unwrap_or_else(|payload| {
        let msg = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        clutch::Outcome {
            status: clutch::Status::Failed,
            reason: if msg.is_empty() {
                "the simulation panicked".into()
            } else {
                format!("the simulation panicked: {msg}")
            },
            metrics: clutch::Metrics::undefined(),
            counters: Default::default(),
            t_end: f64::NAN,
            y_end: nalgebra::SVector::repeat(f64::NAN),
        }
    })
}

/// Runs sample i: its result, and its values on the `points` of the fan-chart grid. A sample
/// whose parameters the model rejects, or whose simulation panics, is a `failed` result with
/// the reason; it never aborts the run.
pub fn run_sample(plan: &Plan, i: u64, points: usize) -> (SampleResult, Vec<Signals>) {
    let values: Box<[f64]> = plan.values(i).into();
    // Only the fan-chart values of the grid points are kept (32 bytes a point, not a Sample).
    let mut grid = Vec::with_capacity(points);
    let res = match plan.launch(&values) {
        Err(e) => SampleResult::failure(i, values, format!("invalid parameters: {e}")),
        Ok(l) => {
            // A panic inside the model must not abort the study: it becomes this sample's failure.
            // Only the nominal's grid is kept: a sample with a longer horizon records no more.
            let record = |s: &clutch::Sample| {
                if grid.len() < points {
                    grid.extend(Fan::grid_point(s))
                }
            };
            let o = caught(|| l.simulate_signals(fan::FAN_DT, record));
            phase::RHS_EVALS.fetch_add(o.counters.rhs_evals, std::sync::atomic::Ordering::Relaxed);
            SampleResult {
                index: i,
                values,
                status: o.status,
                reason: o.reason.into(),
                metrics: o.metrics.values(),
            }
        }
    };
    Fan::hold(&mut grid, points);
    (res, grid)
}

/// The journal of a run in its output folder: rows (`samples.journal.csv`), the run's meta data
/// and the fan counts of the first rows.
struct Journal {
    rows: std::path::PathBuf,
    meta: std::path::PathBuf,
    fan: std::path::PathBuf,
    fan_tmp: std::path::PathBuf,
}

impl Journal {
    fn of(out: &OutDir) -> Journal {
        Journal {
            rows: out.file(JOURNAL),
            meta: out.file(JOURNAL_META),
            fan: out.file(JOURNAL_FAN),
            fan_tmp: out.file(".samples.journal.fan.tmp"),
        }
    }

    /// The complete rows of an interrupted run of the same study, samples, seed and shard, with
    /// the fan counts of all of them (the rows after the last saved counts re-simulated for the
    /// fan only: deterministic, so the counts are those of an uninterrupted run).
    fn resume(
        &self,
        plan: &Plan,
        meta: &RunMeta,
        header: &[String],
        (lo, hi): (u64, u64),
        fan: &mut Fan,
    ) -> Result<Vec<SampleResult>> {
        let text = std::fs::read_to_string(&self.meta).unwrap_or_default();
        let m: RunMeta = serde_json::from_str(&text).map_err(|e| Error::Context {
            what: "the journal's samples.journal.json is missing or unreadable: run without --resume".into(),
            source: Box::new(e),
        })?;
        if m != *meta {
            refuse!(
                "{}: the journal was written for another run (study file, samples, seed or shard differ): run without --resume",
                self.rows.display()
            );
        }
        let mut text = std::fs::read_to_string(&self.rows).map_err(Error::io(&self.rows, "cannot read"))?;
        // Rows are appended whole: anything after the last newline is a row torn by the kill.
        text.truncate(text.rfind('\n').map_or(0, |i| i + 1));
        let (h, rows) = parse_rows(&text, plan.study.robust.uncertain.len());
        if h != header {
            refuse!("{}: unexpected header: run without --resume", self.rows.display());
        }
        // Every journal row is kept. The fan counts were saved with the first n rows (every
        // FAN_SAVE); the rows after those are re-simulated for the fan.
        let saved = std::fs::read(&self.fan).ok().and_then(|b| Fan::from_bytes(&b, fan.points));
        let counted = match saved {
            Some((n_rows, f)) if n_rows as usize <= rows.len() => {
                *fan = f;
                n_rows as usize
            }
            _ => 0,
        };
        let extra: Vec<Vec<Signals>> =
            rows[counted..].par_iter().map(|r| run_sample(plan, r.index, fan.points).1).collect();
        for grid in &extra {
            fan.add_values(grid);
        }
        let mut done: Vec<SampleResult> =
            rows.into_iter().filter(|r| r.index >= lo && r.index < hi).collect();
        done.sort_by_key(|r| r.index);
        done.dedup_by_key(|r| r.index);
        Ok(done)
    }

    /// Saves the fan counts of the first `rows` rows atomically (temporary file, then rename).
    fn save_fan(&self, fan: &Fan, rows: usize) -> Result<()> {
        if let Err(e) = std::fs::write(&self.fan_tmp, fan.to_bytes(rows as u64)) {
            std::fs::remove_file(&self.fan_tmp).ok();
            return Err(Error::io(&self.fan, "cannot write")(e));
        }
        std::fs::rename(&self.fan_tmp, &self.fan).map_err(Error::io(&self.fan, "cannot rename into place"))
    }
}

/// Removes a finished run's journal from its output folder (once every output is written, so a
/// run that fails while writing its report can still be resumed).
pub fn remove_journal(out: &OutDir) {
    let j = Journal::of(out);
    for f in [&j.rows, &j.meta, &j.fan] {
        std::fs::remove_file(f).ok();
    }
}

fn progress(quiet: bool, len: u64, at: u64) -> ProgressBar {
    let bar = if quiet || !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(len)
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} launches  {per_sec}  eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(at);
    bar
}

/// Runs the samples of a plan's block, journalled in `out`, and writes `samples.csv` (and, for a
/// shard, `fan.bin` and `shard.json`). `study_path` is the study file as given. The journal stays
/// until the caller has written the rest ([`remove_journal`]).
pub fn run(plan: &Plan, study_path: &Path, out: &OutDir, opts: &RunOptions) -> Result<Run> {
    let study = plan.study;
    let (lo, hi) = opts.block();
    let header = header(&study.robust.parameter_names());
    let meta = RunMeta::new(study, study_path, opts.samples, opts.seed, opts.shard);
    let journal = Journal::of(out);
    let mut fan = Fan::of(study);

    let mut done = if opts.resume && journal.rows.exists() {
        journal.resume(plan, &meta, &header, (lo, hi), &mut fan)?
    } else {
        // A fresh run replaces an earlier, unfinished one.
        std::fs::remove_file(&journal.rows).ok();
        Vec::new()
    };
    // Rewrite the journal with exactly the complete rows, then append.
    std::fs::write(&journal.meta, meta.to_json()?).map_err(Error::io(&journal.meta, "cannot write"))?;
    std::fs::write(&journal.rows, to_csv(&header, &done)?)
        .map_err(Error::io(&journal.rows, "cannot write"))?;
    let mut jf = std::fs::OpenOptions::new()
        .append(true)
        .open(&journal.rows)
        .map_err(Error::io(&journal.rows, "cannot open"))?;

    let have: std::collections::HashSet<u64> = done.iter().map(|r| r.index).collect();
    let todo: Vec<u64> = (lo..hi).filter(|i| !have.contains(i)).collect();
    // Room for every result at once: growing by doubling would hold two copies at the end.
    done.reserve_exact(todo.len());
    let bar = progress(opts.quiet, hi - lo, done.len() as u64);
    journal.save_fan(&fan, done.len())?;
    let mut last_fan_save = std::time::Instant::now();
    // The journal work of a chunk (its rows, its fan counts, the append and flush) runs beside
    // the simulation of the next chunk (rayon::join; first, so that one thread appends before it
    // simulates), so no core waits on it; a kill loses at most the two chunks in flight.
    let points = fan.points;
    let mut chunks = todo.chunks(CHUNK as usize);
    let mut pending: Vec<(SampleResult, Vec<Signals>)> = Vec::new();
    loop {
        let next = chunks.next();
        let t0 = std::time::Instant::now();
        let rows = std::mem::take(&mut pending);
        let (journaled, simulated) = rayon::join(
            || -> Result<()> {
                if rows.is_empty() {
                    return Ok(());
                }
                let t0 = std::time::Instant::now();
                let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(Vec::new());
                for (r, grid) in &rows {
                    w.write_record(record(r))?;
                    fan.add_values(grid);
                }
                let bytes = w.into_inner().map_err(|e| csv::Error::from(e.into_error()))?;
                jf.write_all(&bytes).map_err(Error::io(&journal.rows, "cannot append"))?;
                jf.flush().map_err(Error::io(&journal.rows, "cannot append"))?;
                bar.inc(rows.len() as u64);
                done.extend(rows.into_iter().map(|(r, _)| r));
                phase::add(&phase::JOURNAL, t0);
                Ok(())
            },
            || next.map(|c| c.par_iter().map(|&i| run_sample(plan, i, points)).collect::<Vec<_>>()),
        );
        journaled?;
        // The fan counts (2–3 MB) are saved every FAN_SAVE of wall time, not every chunk; a resume
        // keeps the journal rows the saved counts include and recomputes the rest, so a kill
        // costs at most that much work.
        if last_fan_save.elapsed() >= FAN_SAVE {
            journal.save_fan(&fan, done.len())?;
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
    if opts.shard.is_some() {
        out.write("fan.bin", fan.to_bytes(done.len() as u64))?;
        out.write("shard.json", meta.to_json()? + "\n")?;
    }
    Ok(Run { results: done, fan, meta })
}
