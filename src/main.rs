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
    /// Synthesise the paper's H-infinity controllers and print their
    /// verification figures and the q-bound table.
    Synth {
        /// Print JSON instead of tables.
        #[arg(long)]
        json: bool,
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
        Command::Synth { json } => {
            use std::io::Write;
            let designs = blimpsim::control::synthesize_all().context("synthesising the H-infinity controllers")?;
            let text = if json {
                let report = blimpsim::control::paper::SynthReport::new(&designs);
                serde_json::to_string_pretty(&report).context("serialising synthesis report")? + "\n"
            } else {
                designs.to_string()
            };
            std::io::stdout().lock().write_all(text.as_bytes()).context("writing to stdout")?;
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
