//! The `blimpsim` command line: a thin layer over the library.

use anyhow::{Context, Result};
use blimpsim::mujoco::Model;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

const DEFAULT_MODEL: &str = "models/blimp.xml";

#[derive(Parser)]
#[command(name = "blimpsim", version, about = "Autonomous-blimp simulator on MuJoCo 2.2.2")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the MuJoCo version and a summary of a model.
    Info {
        /// MJCF model file.
        #[arg(long, default_value = DEFAULT_MODEL)]
        model: PathBuf,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Summarise a run log (T, L, E, hits, outcome); export it as CSV; verify it by re-running.
    Replay {
        /// The run log (.mcap) written by `fly --log`.
        file: PathBuf,
        /// Write the per-step signals to this CSV file.
        #[arg(long, value_name = "OUT.csv")]
        csv: Option<PathBuf>,
        /// Re-run the logged configuration and check every message is reproduced bit-exactly.
        #[arg(long)]
        verify: bool,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Write a synthetic run log (for the log's crash test); runs until killed without --steps.
    #[command(name = "__log-synthetic", hide = true)]
    LogSynthetic {
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, value_parser = ["blimp", "turtle"], default_value = "blimp")]
        env: String,
        #[arg(long)]
        steps: Option<u64>,
    },
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Info { model, json } => {
            let model = Model::from_xml_path(&model)?;
            let summary = blimpsim::info::summarize(&model);
            if json {
                println!("{}", serde_json::to_string_pretty(&summary).context("serialising summary")?);
            } else {
                println!("{summary}");
            }
        }
        Command::Replay { file, csv, verify, json } => {
            // Re-running needs the fly pipeline; until it is wired in, --verify is refused.
            let report = blimpsim::log::replay::run(&file, csv.as_deref(), verify, None)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&report).context("serialising report")?);
            } else {
                println!("{report}");
            }
            if let Some(d) = report.verify_failure() {
                anyhow::bail!("verification failed: {d}");
            }
        }
        Command::LogSynthetic { out, seed, env, steps } => {
            let env = if env == "turtle" { blimpsim::log::EnvKind::Turtle } else { blimpsim::log::EnvKind::Blimp };
            let mut stdout = std::io::stdout();
            // Progress (steps on disk) for the crash test; a closed pipe (parent gone) ends the run.
            blimpsim::log::synthetic::write_synthetic(&out, env, seed, steps, Default::default(), 100, |n| {
                use std::io::Write;
                writeln!(stdout, "steps {n}").is_ok() && stdout.flush().is_ok()
            })?;
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
