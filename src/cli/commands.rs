//! One function per subcommand: read the arguments, call the library,
//! print the result.

use super::args::*;
use anyhow::{Context, Result};
use blimpsim::eval::controllers::EnvKind;
use blimpsim::eval::fly::FlyOptions;
use blimpsim::mujoco::Model;
use std::path::PathBuf;

/// The model file of `--plant` (default: the physical plant).
pub fn model_path(plant: Option<blimpsim::physics::plant::PlantSpec>) -> PathBuf {
    plant.unwrap_or_default().model_path()
}

pub fn identify(model: &std::path::Path, logs: Option<PathBuf>, seed: u64, json: bool, descent: bool) -> Result<()> {
    use blimpsim::eval::identify;
    let logs = logs.unwrap_or_else(identify::default_logs_dir);
    let report = identify::identify(model, &logs, seed)?;
    let authority = if descent {
        let m = std::sync::Arc::new(Model::from_xml_path(model)?);
        let mut rows = Vec::new();
        for (b, limit) in [(1.0, 0.4), (1.07, 0.4), (1.07, 1.0)] {
            rows.push(blimpsim::physics::authority::descent_authority(&m, b, limit)?);
        }
        rows
    } else {
        Vec::new()
    };
    if json {
        let mut v = serde_json::to_value(&report).context("serialising the report")?;
        if descent {
            v["descent_authority"] = serde_json::to_value(&authority).context("serialising the descent search")?;
        }
        println!("{}", serde_json::to_string_pretty(&v).context("serialising the report")?);
    } else {
        println!("{report}");
        if descent {
            println!("\ndescent authority (best held command, calm air):");
            for a in &authority {
                println!("{a}");
            }
        }
    }
    if !report.all_pass() {
        anyhow::bail!("the model misses identification criteria against the logged flights");
    }
    Ok(())
}

pub fn synth(json: bool) -> Result<()> {
    use std::io::Write;
    let designs = blimpsim::control::synthesize_all().context("synthesising the H-infinity controllers")?;
    let text = if json {
        let report = blimpsim::control::paper::SynthReport::new(&designs);
        serde_json::to_string_pretty(&report).context("serialising synthesis report")? + "\n"
    } else {
        designs.to_string()
    };
    std::io::stdout().lock().write_all(text.as_bytes()).context("writing to stdout")?;
    Ok(())
}

pub fn fly(args: FlyArgs) -> Result<()> {
    let opts = FlyOptions {
        env: args.env,
        controller: args.controller,
        policy: args.policy,
        q: args.q,
        trajectory: args.trajectory,
        wind_mps: args.wind_mps,
        wind_dir_deg: args.wind_dir_deg,
        turbulence: !args.no_turbulence,
        buoyancy: args.buoyancy,
        seed: args.seed,
        model: model_path(args.model),
        protocol: args.protocol,
        steps: args.steps,
        start_pose: None,
    };
    let command_line: Vec<String> = std::env::args().collect();
    let render_opts = match &args.render {
        Some(_) => Some(fly_render_options(&opts)?),
        None => None,
    };
    // Rendering needs the steps: kept in memory unless they are in the log file.
    let keep = if args.render.is_some() && args.log.is_none() {
        blimpsim::eval::logged::Keep::InMemory
    } else {
        blimpsim::eval::logged::Keep::FileOnly
    };
    let (report, run_log) = blimpsim::eval::logged::fly_logged(&opts, command_line, args.log.as_deref(), keep)?;
    if let Some(path) = &args.log {
        eprintln!("log written to {}", path.display());
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report).context("serialising the report")?);
    } else {
        println!("{report}");
    }
    if let (Some(out), Some(ropts)) = (&args.render, render_opts) {
        let (log, warnings) = match &args.log {
            Some(p) => blimpsim::render::read_for_render(p)?,
            None => (run_log, Vec::new()),
        };
        render_with_bar(out, |warn, progress| {
            blimpsim::render::render_log(&log, out, &ropts, warnings, warn, progress)
        })?;
    }
    Ok(())
}

/// `fly --render`: a one-minute time-lapse of the whole flight at 30 fps.
pub fn fly_render_options(opts: &FlyOptions) -> Result<blimpsim::render::RenderOptions> {
    if opts.env != EnvKind::Blimp {
        anyhow::bail!("--render draws blimp flights only");
    }
    let ropts = blimpsim::render::RenderOptions { frames: Some(1800), ..Default::default() };
    ropts.validate()?;
    Ok(ropts)
}

pub fn render(args: RenderArgs) -> Result<()> {
    let opts = args.view.options()?;
    render_with_bar(&args.out, |warn, progress| {
        blimpsim::render::render_file(&args.file, &args.out, &opts, warn, progress)
    })
}

pub fn render_with_bar(
    out: &std::path::Path,
    call: impl FnOnce(
        &mut dyn FnMut(&str),
        &mut dyn FnMut(usize, usize),
    ) -> Result<blimpsim::render::RenderReport, blimpsim::render::RenderError>,
) -> Result<()> {
    let bar = indicatif::ProgressBar::new(0);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("render [{bar:30}] {pos}/{len} frames, {per_sec}, ETA {eta}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    let report = call(&mut |w: &str| bar.suspend(|| eprintln!("warning: {w}")), &mut |done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })
    .with_context(|| format!("rendering {}", out.display()))?;
    bar.finish_and_clear();
    eprintln!("{report}");
    Ok(())
}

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
    };
    let bar = indicatif::ProgressBar::new(1);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "train [{bar:30}] {human_pos}/{human_len} steps {per_sec} ETA {eta} {msg}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    let summary = blimpsim::eval::train::train(&opts, |done, total, last| {
        bar.set_length(total);
        bar.set_position(done);
        if let Some(m) = last {
            bar.set_message(format!(
                "epoch {} return {:.1} success {:.2}",
                m.epoch + 1,
                m.episode_return,
                m.success_rate
            ));
        }
    })?;
    bar.finish_and_clear();
    println!("{}", serde_json::to_string_pretty(&summary).context("serialising the summary")?);
    Ok(())
}

pub fn sweep(args: SweepArgs) -> Result<()> {
    use blimpsim::eval::sweep;
    let note = |m: &str| eprintln!("{m}");
    let (summary, out) = match args.merge {
        Some(SweepCommand::Merge { dirs, out }) => (sweep::merge(&dirs, &out, &note)?, out),
        None => {
            let (Some(config), Some(out)) = (args.config, args.out) else {
                anyhow::bail!("sweep needs CONFIG.toml and --out DIR");
            };
            let mut plan = sweep::config::Sweep::load_on(&config, args.trials, args.plant.as_ref())?;
            if let Some(ControllerNames(names)) = &args.controllers {
                sweep::restrict(&mut plan, names)?;
            }
            if args.dry_run {
                let cache = args.policy_cache.clone().unwrap_or_else(|| out.join("policies"));
                print!("{}", sweep::describe_plan(&plan, args.shard, &cache));
                return Ok(());
            }
            let jobs = args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
            if jobs == 0 {
                anyhow::bail!("--jobs must be at least 1");
            }
            let opts = sweep::SweepOptions {
                out: out.clone(),
                jobs,
                shard: args.shard,
                log_dir: args.log_dir,
                policy_cache: args.policy_cache,
                train_only: args.train_only,
                progress: true,
                trainer: &sweep::training::train_policy,
                note: &note,
            };
            (sweep::run(&plan, &opts)?, out)
        }
    };
    if summary.ran == 0 && summary.trials == 0 && summary.sweep_trials > 0 && args.train_only {
        eprintln!("policies ready; {} trials to fly", summary.sweep_trials);
        return Ok(());
    }
    let table = std::fs::read_to_string(out.join("table.md")).context("reading table.md")?;
    println!("{table}");
    eprintln!(
        "{} trials ({} already done, {} flown now, {} failed{}) in {:.1} s; results in {}",
        summary.trials,
        summary.already_done,
        summary.ran,
        summary.failed,
        if summary.missing > 0 { format!(", {} of the sweep missing", summary.missing) } else { String::new() },
        summary.elapsed_s,
        out.display()
    );
    Ok(())
}

pub fn progress_bar(len: u64, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) = indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(what.to_string());
    bar
}

pub fn physics_check(model: &std::path::Path, json: bool, linearised: bool) -> Result<()> {
    use blimpsim::eval::linearised as linear;
    use blimpsim::physics::check;
    let model = std::sync::Arc::new(Model::from_xml_path(model)?);
    let bar = progress_bar(check::SCENARIOS.len() as u64, "physics-check");
    let report = check::run_all(&model, |name| {
        bar.set_message(name.to_string());
        bar.inc(1);
    })
    .context("running the physics scenarios")?;
    bar.finish_and_clear();
    let lin = if linearised { Some(linear::report(&model).context("linearising around the trims")?) } else { None };
    if json {
        let mut value = serde_json::to_value(&report).context("serialising the report")?;
        if let (Some(l), Some(obj)) = (&lin, value.as_object_mut()) {
            obj.insert("linearised".into(), serde_json::to_value(l).context("serialising the linearisation")?);
        }
        println!("{}", serde_json::to_string_pretty(&value).context("serialising the report")?);
    } else {
        println!("{report}");
        if let Some(l) = &lin {
            println!("\n{l}");
        }
    }
    let failed: Vec<&str> = report.scenarios.iter().filter(|s| !s.pass).map(|s| s.name.as_str()).collect();
    if !failed.is_empty() {
        anyhow::bail!("{} physics scenario(s) failed: {}", failed.len(), failed.join(", "));
    }
    Ok(())
}

pub fn bench(model: &std::path::Path, json: bool, rounds: usize) -> Result<()> {
    if rounds == 0 {
        anyhow::bail!("--rounds must be at least 1");
    }
    let model = std::sync::Arc::new(Model::from_xml_path(model)?);
    let mut report = blimpsim::eval::bench::BenchReport::default();
    let options = blimpsim::eval::bench::BenchOptions { rounds, ..Default::default() };
    let bar = progress_bar(rounds as u64, "bench physics");
    blimpsim::eval::bench::physics_figures(&mut report, &model, options, || bar.inc(1)).context("physics benchmark")?;
    bar.finish_and_clear();
    let bar = progress_bar((rounds + rounds.min(3)) as u64, "bench env/log");
    blimpsim::eval::bench::env_figures(&mut report, &model, options, || bar.inc(1)).context("environment benchmark")?;
    bar.finish_and_clear();
    let bar = progress_bar(rounds.min(2) as u64, "bench render");
    let render = blimpsim::render::bench::figures(&model, rounds.min(2), || bar.inc(1)).context("render benchmark")?;
    bar.finish_and_clear();
    for (name, value, unit) in render {
        report.add(&name, value, unit);
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&report.to_json()).context("serialising the report")?);
    } else {
        println!("{report}");
    }
    Ok(())
}

pub fn info(model: &std::path::Path, json: bool) -> Result<()> {
    let model = Model::from_xml_path(model)?;
    let summary = blimpsim::info::summarize(&model);
    let blas = blimpsim::rl::blas::live_blas();
    if json {
        let mut v = serde_json::to_value(&summary).context("serialising summary")?;
        if let Some(o) = v.as_object_mut() {
            o.insert("torch_blas".into(), serde_json::json!(blas));
        }
        println!("{}", serde_json::to_string_pretty(&v).context("serialising summary")?);
    } else {
        println!("{summary}");
        match &blas {
            Some(p) => println!("torch BLAS  {} ({p})", blimpsim::rl::blas::describe(p)),
            None => println!("torch BLAS  none found mapped"),
        }
    }
    Ok(())
}

pub fn replay(file: &std::path::Path, csv: Option<&std::path::Path>, verify: bool, json: bool) -> Result<()> {
    let rerun = |m: &blimpsim::log::RunMetadata| blimpsim::eval::logged::rerun(m).map_err(Into::into);
    let report = blimpsim::log::replay::run(file, csv, verify, Some(&rerun))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report).context("serialising report")?);
    } else {
        println!("{report}");
    }
    if let Some(d) = report.verify_failure() {
        anyhow::bail!("verification failed: {d}");
    }
    if let Some(damage) = &report.summary.damage {
        anyhow::bail!("{}: damaged log ({damage}); the summary is partial", file.display());
    }
    Ok(())
}
