//! `study`: runs the studies of the clutch model. The binary is glue: the physics lives in the
//! `clutch` crate; this crate reads study files, runs them and writes charts, CSV and JSON.
//!
//! Exit codes: 0 success, 1 a robustness gate failed, 2 any error (bad study file, I/O).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Parser, Subcommand};

mod config;
mod design;
mod dist;
mod launch_study;
mod output;
mod plot;
mod report;
mod robust;
mod runner;
mod statics;
mod stats;
mod study;
mod summary;

use study::{Kind, Study};

/// Robustness studies of dry-clutch engagement controllers.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a study file and write its outputs.
    Run {
        /// The study file (TOML).
        file: PathBuf,
        /// Output folder. Default: reports/<study name>/.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Sample count, overriding the file (robustness studies).
        #[arg(long)]
        samples: Option<u64>,
        /// Seed, overriding the file (robustness studies).
        #[arg(long)]
        seed: Option<u64>,
        /// Worker threads. Default: one per core.
        #[arg(long)]
        threads: Option<usize>,
        /// Run shard K of N (0-based), e.g. `--shard 3/8`, writing partial output for `study merge`.
        #[arg(long)]
        shard: Option<String>,
        /// Continue an interrupted run from its journal in the output folder.
        #[arg(long)]
        resume: bool,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Time a robustness study: launches per second, evaluations per launch, peak memory and
    /// where the time goes. Writes its outputs to a temporary folder.
    Bench {
        /// The study file (TOML).
        file: PathBuf,
        /// Sample count, overriding the file.
        #[arg(long)]
        samples: Option<u64>,
        /// Worker threads. Default: one per core.
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Check a study file without running it.
    Check {
        /// The study file (TOML).
        file: PathBuf,
    },
    /// Merge the output folders of the shards of one run into the unsharded outputs.
    Merge {
        /// Shard output folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Re-run one sample of a robustness study alone, with its trajectory and charts.
    Replay {
        /// The study file (TOML).
        file: PathBuf,
        /// Sample index.
        #[arg(long)]
        sample: u64,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Sample count of the run (if overridden there).
        #[arg(long)]
        samples: Option<u64>,
        /// Seed of the run (if overridden there).
        #[arg(long)]
        seed: Option<u64>,
    },
}

fn parse_shard(s: &str) -> anyhow::Result<(u64, u64)> {
    let (k, n) = s.split_once('/').with_context(|| format!("--shard {s}: expected K/N, e.g. 0/4"))?;
    let (k, n): (u64, u64) = (k.trim().parse()?, n.trim().parse()?);
    if n == 0 || k >= n {
        bail!("--shard {s}: need 0 <= K < N");
    }
    Ok((k, n))
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Check { file } => {
            let s = Study::load(&file)?;
            println!("{}: ok ({:?} study `{}`)", file.display(), s.kind, s.name);
            Ok(ExitCode::SUCCESS)
        }
        Command::Run { file, out, samples, seed, threads, shard, resume, quiet } => {
            let mut s = Study::load(&file)?;
            let shard = shard.as_deref().map(parse_shard).transpose()?;
            let samples = samples.unwrap_or(s.robust.samples);
            let seed = seed.unwrap_or(s.robust.seed);
            // The run's values, for every output that names them.
            s.robust.samples = samples;
            s.robust.seed = seed;
            if s.kind == Kind::Robustness && (samples == 0 || samples > robust::MAX_SAMPLES) {
                bail!("--samples {samples}: must lie in [1, {}]", robust::MAX_SAMPLES);
            }
            let out = output::OutDir::create(&out.unwrap_or_else(|| PathBuf::from("reports").join(&s.name)))?;
            let _lock = out.lock()?;
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build()?;
            let code = pool.install(|| -> anyhow::Result<ExitCode> {
                match s.kind {
                    Kind::Characteristic => statics::run(&s, &out)?,
                    Kind::Launch => {
                        for c in launch_study::run(&s, &out)? {
                            let m = &c.outcome.metrics;
                            eprintln!(
                                "{:>24}: {:<10} slip {:.3} s, lock {:.3} s, jerk {:.2} m/s³, dip {:.0} rpm {}",
                                c.name,
                                c.outcome.status.name(),
                                m.slip_time_s,
                                m.lock_time_s,
                                m.jerk_peak_m_s3,
                                m.engine_dip_rpm,
                                c.outcome.reason
                            );
                        }
                    }
                    Kind::Robustness => {
                        let opts = runner::RunOptions { samples, seed, shard, resume, quiet };
                        if !runner::run(&s, &file, &out, &opts)? {
                            eprintln!("{}: a gate failed; wrote {}", file.display(), out.path().display());
                            return Ok(ExitCode::from(1));
                        }
                    }
                }
                Ok(ExitCode::SUCCESS)
            })?;
            if code == ExitCode::SUCCESS {
                eprintln!("{}: wrote {}", file.display(), out.path().display());
            }
            Ok(code)
        }
        Command::Bench { file, samples, threads } => {
            use std::sync::atomic::Ordering::Relaxed;
            let mut s = Study::load(&file)?;
            if s.kind != Kind::Robustness {
                bail!("{}: bench needs a robustness study", file.display());
            }
            let n = samples.unwrap_or(s.robust.samples);
            s.robust.samples = n;
            let dir = std::env::temp_dir().join(format!("study-bench-{}", std::process::id()));
            let out = output::OutDir::create(&dir)?;
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build()?;
            let threads = pool.current_num_threads();
            let t0 = std::time::Instant::now();
            let sampler = s.robust.sampler(n, s.robust.seed)?;
            for i in 0..n {
                std::hint::black_box(s.robust.values(&sampler, i));
            }
            let sampling = t0.elapsed().as_secs_f64();
            let opts = runner::RunOptions {
                samples: n,
                seed: s.robust.seed,
                shard: None,
                resume: false,
                quiet: true,
            };
            let t1 = std::time::Instant::now();
            pool.install(|| runner::run(&s, &file, &out, &opts))?;
            let wall = t1.elapsed().as_secs_f64();
            std::fs::remove_dir_all(&dir).ok();
            let secs = |p: &std::sync::atomic::AtomicU64| p.load(Relaxed) as f64 * 1e-9;
            let sim = secs(&runner::phase::SIMULATE);
            let evals = runner::phase::RHS_EVALS.load(Relaxed) as f64 / n as f64;
            let peak = std::fs::read_to_string("/proc/self/status")
                .ok()
                .and_then(|t| {
                    t.lines()
                        .find(|l| l.starts_with("VmHWM"))
                        .map(|l| l.split_whitespace().nth(1).unwrap_or("?").to_string())
                })
                .unwrap_or_else(|| "?".into());
            println!("study            {}", s.name);
            println!("samples          {n}  threads {threads}");
            println!("wall (run)       {wall:.3} s   {:.0} launches/s (report included)", n as f64 / wall);
            println!("simulation       {sim:.3} s   {:.0} launches/s", n as f64 / sim);
            println!("evaluations      {evals:.0} right-hand sides per launch");
            println!("peak memory      {peak} kB (VmHWM)");
            println!(
                "phases           sampling {sampling:.3} s (again inside simulation), simulation {sim:.3} s, journal {:.3} s (overlaps the simulation), statistics {:.3} s, report {:.3} s",
                secs(&runner::phase::JOURNAL),
                secs(&runner::phase::STATISTICS),
                secs(&runner::phase::REPORT)
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Merge { dirs, out } => {
            Ok(if runner::merge(&dirs, &out)? { ExitCode::SUCCESS } else { ExitCode::from(1) })
        }
        Command::Replay { file, sample, out, samples, seed } => {
            let s = Study::load(&file)?;
            if s.kind != Kind::Robustness {
                bail!("{}: replay needs a robustness study", file.display());
            }
            let n = samples.unwrap_or(s.robust.samples);
            if sample >= n {
                bail!("--sample {sample}: the study has {n} samples (0..{})", n - 1);
            }
            let sampler = s.robust.sampler(n, seed.unwrap_or(s.robust.seed))?;
            let values = s.robust.values(&sampler, sample);
            let l = s.robust.launch(&s, &values).map_err(|e| anyhow::anyhow!("sample {sample}: {e}"))?;
            let out = output::OutDir::create(&out)?;
            let set: Vec<(String, f64)> = s.robust.parameter_names().into_iter().zip(values).collect();
            let cases = launch_study::replay(&s, &l, &format!("sample {sample}"), set, &out)?;
            let o = &cases[1].outcome;
            eprintln!("sample {sample}: {} {}; wrote {}", o.status.name(), o.reason, out.path().display());
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn main() -> ExitCode {
    refuse_cpu_without_x86_64_v3();
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            ExitCode::from(2)
        }
    }
}

/// A build for x86-64-v3 (.cargo/config.toml) on a CPU without AVX2, FMA or BMI2 (or whose OS has
/// not enabled AVX, CPUID's OSXSAVE) stops here with a message instead of dying on an illegal
/// instruction later. CPUID is read directly: `is_x86_feature_detected!` is folded to `true` in a
/// build that enables the features. The refusal path only calls into the standard library
/// (compiled for baseline x86-64) with a static message, so it runs no AVX instruction itself.
fn refuse_cpu_without_x86_64_v3() {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    {
        use std::arch::x86_64::{__cpuid, __cpuid_count};
        use std::io::Write;
        let (leaf1, leaf7) = (__cpuid(1), __cpuid_count(7, 0));
        let fma = leaf1.ecx & (1 << 12) != 0;
        let osxsave_avx = leaf1.ecx & (1 << 27) != 0 && leaf1.ecx & (1 << 28) != 0;
        let (avx2, bmi2) = (leaf7.ebx & (1 << 5) != 0, leaf7.ebx & (1 << 8) != 0);
        if !(fma && osxsave_avx && avx2 && bmi2) {
            let _ = std::io::stderr().write_all(
                b"error: this build of `study` targets x86-64-v3 (.cargo/config.toml) but this CPU lacks AVX2, FMA or BMI2: rebuild with RUSTFLAGS=\"\" cargo build --release -p study (same results, ~15 % slower)\n",
            );
            std::process::exit(2);
        }
    }
}
