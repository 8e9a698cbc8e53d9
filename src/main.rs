//! The `blimpsim` command line: a thin layer over the library.

#![deny(unsafe_code)]

mod cli;

use anyhow::Result;
use clap::Parser;
use cli::args::Command;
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

/// OpenBLAS (pthread) starts its own thread pool when it is loaded, before
/// `main`, sized from `OPENBLAS_NUM_THREADS` or the core count; libtorch's
/// thread setting does not reach it. On the small matrices of the paper's
/// networks those threads only spin: a training epoch spent 40 % of its time
/// in the kernel. The long-running commands therefore re-execute themselves
/// once with one BLAS thread, unless the user has set the variable.
fn pin_blas_threads(cli: &Cli) {
    use std::os::unix::process::CommandExt;
    let heavy = matches!(cli.command, Command::Train(_) | Command::Sweep(_) | Command::Bench { .. });
    if !heavy || std::env::var_os("OPENBLAS_NUM_THREADS").is_some() {
        return;
    }
    let Ok(exe) = std::env::current_exe() else { return };
    let mut args = std::env::args_os();
    let arg0 = args.next().unwrap_or_else(|| exe.clone().into_os_string());
    let err = std::process::Command::new(&exe).arg0(arg0).args(args).env("OPENBLAS_NUM_THREADS", "1").exec();
    eprintln!("warning: could not re-run with OPENBLAS_NUM_THREADS=1 ({err}); continuing");
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    pin_blas_threads(&cli);
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
