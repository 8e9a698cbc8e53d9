//! The `blimpsim` command line: a thin layer over the library. It never
//! calls into libtorch, so the linker leaves libtorch out and every command
//! starts in milliseconds; `train` runs `blimpsim-train` ([`cli::launch`]).

#![deny(unsafe_code)]

mod cli;

use anyhow::Result;
use clap::Parser;
use cli::args::{model_path, Command};
use cli::commands::*;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "blimpsim", version, about = "Autonomous-blimp simulator on MuJoCo 2.2.2")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Info { model, json } => info(&model_path(model), json)?,
        Command::Replay { file, csv, verify, json } => replay(&file, csv.as_deref(), verify, json)?,
        Command::PhysicsCheck { model, json, linearised } => physics_check(&model_path(model), json, linearised)?,
        Command::Bench { model, json, rounds } => bench(&model_path(model), json, rounds)?,
        Command::Synth { json } => synth(json)?,
        Command::Fly(args) => fly(args)?,
        Command::Identify { model, logs, seed, json, descent } => {
            identify(&model_path(model), logs, seed, json, descent)?
        }
        Command::Train(args) => train(args)?,
        Command::Render(args) => render(args)?,
        Command::Sweep(args) => sweep(args)?,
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
