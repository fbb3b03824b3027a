//! `study`: runs the studies of the clutch model. The binary is glue: the physics lives in the
//! `clutch` crate; this crate reads study files, runs them and writes charts, CSV and JSON.
//!
//! Exit codes: 0 success, 1 a robustness gate failed, 2 any error (bad study file, I/O).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod config;
mod launch_study;
mod output;
mod plot;
mod statics;
mod study;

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
    },
    /// Check a study file without running it.
    Check {
        /// The study file (TOML).
        file: PathBuf,
    },
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Check { file } => {
            let s = Study::load(&file)?;
            println!("{}: ok ({:?} study `{}`)", file.display(), s.kind, s.name);
            Ok(ExitCode::SUCCESS)
        }
        Command::Run { file, out } => {
            let s = Study::load(&file)?;
            let out = output::OutDir::create(&out.unwrap_or_else(|| PathBuf::from("reports").join(&s.name)))?;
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
            }
            eprintln!("{}: wrote {}", file.display(), out.path().display());
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn main() -> ExitCode {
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
