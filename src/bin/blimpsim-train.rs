//! `blimpsim-train`: the training half of the command line and the one
//! binary that links libtorch (feature `rl`). `blimpsim train ARGS` runs
//! `blimpsim-train train ARGS`; `blimpsim bench` runs `blimpsim-train
//! bench` for the figures that need libtorch.

#![deny(unsafe_code)]

// blimpsim's arguments; only `train`'s are read here.
#[allow(dead_code)]
#[path = "../cli/args.rs"]
mod args;
#[path = "../cli/train.rs"]
mod train;

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "blimpsim-train", version, about = "PPO training for blimpsim (links libtorch)")]
struct Cli {
    #[command(subcommand)]
    command: TrainCommand,
}

#[derive(Subcommand)]
enum TrainCommand {
    /// Train a residual PPO agent (writes checkpoints, metrics.csv, curve.png, training.json, policy.pt).
    Train(args::TrainArgs),
    /// Measure the PPO figures on libtorch: networks, rollout, the actor's forward pass.
    Bench {
        /// Plant: physical (the default), gazebo or an MJCF model file; `--model` is an alias.
        #[arg(long = "plant", alias = "model", value_name = "PLANT")]
        model: Option<blimpsim::physics::plant::PlantSpec>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Measuring rounds per figure (the best counts).
        #[arg(long, default_value_t = 5)]
        rounds: usize,
        /// Print the figures with their units as JSON records (for `blimpsim bench`).
        #[arg(long, hide = true)]
        records: bool,
    },
}

/// OpenBLAS (pthread) starts its own thread pool when libtorch loads it,
/// before `main`, sized from `OPENBLAS_NUM_THREADS` or the core count;
/// libtorch's thread setting does not reach it. On the small matrices of the
/// paper's networks those threads only spin: a training epoch spent 40 % of
/// its time in the kernel. OpenMP's team size is likewise read from the
/// environment, and libtorch's thread setting reaches only the thread that
/// makes it: two threads each running the critic's minibatch (ops large
/// enough to go parallel) with a team of two ran 10x slower than with one.
/// So this binary re-executes itself once with one thread for each, unless
/// `OPENBLAS_NUM_THREADS` is set (`blimpsim` sets both when it runs it).
fn pin_blas_threads() {
    use std::os::unix::process::CommandExt;
    if std::env::var_os("OPENBLAS_NUM_THREADS").is_some() {
        return;
    }
    let Ok(exe) = std::env::current_exe() else { return };
    let mut args = std::env::args_os();
    let arg0 = args.next().unwrap_or_else(|| exe.clone().into_os_string());
    let mut c = std::process::Command::new(&exe);
    c.arg0(arg0).args(args).env("OPENBLAS_NUM_THREADS", "1");
    if std::env::var_os("OMP_NUM_THREADS").is_none() {
        c.env("OMP_NUM_THREADS", "1");
    }
    let err = c.exec();
    eprintln!("warning: could not re-run with OPENBLAS_NUM_THREADS=1 ({err}); continuing");
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        TrainCommand::Train(a) => train::train(a),
        TrainCommand::Bench { model, json, rounds, records } => {
            train::bench(&args::model_path(model), json, rounds, records)
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    pin_blas_threads();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
