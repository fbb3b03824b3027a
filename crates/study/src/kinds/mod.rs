//! Stage 6: the study kinds, each composing the stages before it (computing kept apart from
//! drawing): [`characteristic`] (the static model, Figs. 5–10), [`launch`] (one start-up, nominal
//! and perturbed, Fig. 11) and [`robustness`] (sampled start-ups: statistics, gates, report;
//! shards, merge, replay, bench).

pub mod characteristic;
pub mod launch;
pub mod robustness;

use std::path::Path;

use crate::exec::{OutDir, RunOptions};
use crate::spec::{Kind, Study};
use crate::{Error, Result, refuse};

/// Most worker threads a run takes (`--threads`): far more than any machine this runs on has
/// cores, few enough that creating them is instant.
pub const MAX_THREADS: usize = 256;

/// The worker pool of `threads` threads (None or 0: one per core).
pub fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let n = threads.unwrap_or(0);
    if n > MAX_THREADS {
        refuse!("--threads {n}: must lie in [0, {MAX_THREADS}] (0: one per core)");
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| Error::Refused(format!("--threads {n}: {e}")))
}

/// Refuses an output folder that holds one of the study's input files (the study file, its
/// Belleville CSV): the outputs could overwrite them.
pub fn check_out(study: &Study, out: &Path) -> Result<()> {
    let Ok(out) = std::fs::canonicalize(out) else { return Ok(()) };
    for input in &study.inputs {
        if let Ok(p) = std::fs::canonicalize(input)
            && p.parent() == Some(out.as_path())
        {
            refuse!(
                "--out {}: the output folder holds the study's input {}; choose another folder",
                out.display(),
                input.display()
            );
        }
    }
    Ok(())
}

/// `study run`: checks everything the run needs, then creates and locks the output folder and
/// runs the study's kind into it (robustness: with these options; `opts.samples` and
/// `opts.seed` are the run's). On an error, what this run created is removed; on success, the
/// files an earlier run left that this one did not write. Returns whether every gate passed.
pub fn run(
    study: &Study,
    file: &Path,
    out: &Path,
    threads: Option<usize>,
    opts: &RunOptions,
) -> Result<bool> {
    let pool = pool(threads)?;
    check_out(study, out)?;
    if study.kind == Kind::Robustness {
        robustness::check_run(study, opts)?;
    }
    let out = OutDir::create(out)?;
    let ran = out.lock().and_then(|_lock| {
        let passed = pool.install(|| match study.kind {
            Kind::Characteristic => characteristic::run(study, &out).map(|()| true),
            Kind::Launch => launch::run(study, &out).map(|()| true),
            Kind::Robustness => robustness::run(study, file, &out, opts),
        })?;
        out.finish()?;
        Ok(passed)
    });
    if ran.is_err() {
        out.discard();
    }
    ran
}
