//! `blimpsim-train`'s subcommands: `train` (what `blimpsim train` runs)
//! and `bench`, the figures that need libtorch.

use super::args::{model_path, TrainArgs};
use anyhow::{Context, Result};

pub fn train(args: TrainArgs) -> Result<()> {
    // "uniform:0:1" reads as "uniform:0,1".
    let spec = match args.q_dist.split_once(':') {
        Some((k, rest)) => format!("{k}:{}", rest.replace(':', ",")),
        None => args.q_dist.clone(),
    };
    let q_dist: blimpsim::env::QDistribution = spec.parse().context("--q-dist")?;
    let opts = blimpsim::eval::train::TrainOptions {
        env: args.env,
        base: args.base,
        q_dist,
        envs: args.envs,
        steps_per_env: args.steps_per_env,
        seed: args.seed,
        config: args.config,
        out: args.out,
        resume: args.resume,
        model: model_path(args.model),
        preset: args.preset,
        strict: args.strict,
    };
    let bar = indicatif::ProgressBar::new(1);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "train [{bar:30}] {human_pos}/{human_len} steps {per_sec} ETA {eta} {msg}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    let summary = blimpsim::eval::train::train_with(
        &opts,
        |done, total, last| {
            bar.set_length(total);
            bar.set_position(done);
            if let Some(m) = last {
                bar.set_message(format!(
                    "epoch {} return {:.1} hits {} EV {:.2} success {:.2}",
                    m.epoch + 1,
                    m.episode_return,
                    m.hits,
                    m.explained_variance,
                    m.success_rate
                ));
            }
        },
        |warning| bar.suspend(|| eprintln!("warning: {warning}")),
    );
    bar.finish_and_clear();
    let summary = summary?;
    println!("{}", serde_json::to_string_pretty(&summary).context("serialising the summary")?);
    Ok(())
}

/// The PPO figures on libtorch; `records` prints them whole (with units)
/// for `blimpsim bench`, which merges them into its report.
pub fn bench(model: &std::path::Path, json: bool, rounds: usize, records: bool) -> Result<()> {
    if rounds == 0 {
        anyhow::bail!("--rounds must be at least 1");
    }
    let model = std::sync::Arc::new(blimpsim::mujoco::Model::from_xml_path(model)?);
    let mut report = blimpsim::eval::bench::BenchReport::default();
    let options = blimpsim::eval::bench::BenchOptions { rounds, ..Default::default() };
    blimpsim::eval::bench::ppo_figures(&mut report, &model, options).context("PPO benchmark")?;
    if records {
        println!("{}", serde_json::to_string(&report).context("serialising the figures")?);
    } else if json {
        println!("{}", serde_json::to_string_pretty(&report.to_json()).context("serialising the report")?);
    } else {
        println!("{report}");
    }
    Ok(())
}
