//! One function per subcommand: read the arguments, call the library,
//! print the result.

use super::args::*;
use anyhow::{Context, Result};
use blimpsim::eval::controllers::EnvKind;
use blimpsim::eval::fly::FlyOptions;
use blimpsim::mujoco::Model;
use std::path::PathBuf;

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

/// `blimpsim train ...` is `blimpsim-train train ...`: the same command
/// line, run by the binary that links libtorch.
pub fn train(_args: TrainArgs) -> Result<()> {
    super::launch::exec(std::env::args_os().skip(1))
}

/// A sweep's trainer: `blimpsim-train train` for each variant, quiet unless it fails.
fn train_in_child(spec: &blimpsim::eval::sweep::training::TrainingSpec, out: &std::path::Path) -> Result<(), String> {
    let request = blimpsim::eval::sweep::training::TrainRequest::prepare(spec, out)?;
    let mut c = super::launch::command(request.args()).map_err(|e| format!("{e:#}"))?;
    let output = c.output().map_err(|e| format!("running {}: {e}", c.get_program().to_string_lossy()))?;
    if output.status.success() {
        return Ok(());
    }
    let stderr = String::from_utf8_lossy(&output.stderr);
    Err(stderr.trim().strip_prefix("error: ").unwrap_or(stderr.trim()).to_string())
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
                trainer: &train_in_child,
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
    blimpsim::eval::bench::policy_figures(&mut report, rounds).context("policy forward-pass benchmark")?;
    let exe = std::env::current_exe().context("locating the blimpsim executable")?;
    report.add("startup_s", blimpsim::eval::bench::startup_s(&exe, 9).context("timing blimpsim --version")?, "s");
    torch_figures(&mut report, &model, rounds)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report.to_json()).context("serialising the report")?);
    } else {
        println!("{report}");
    }
    Ok(())
}

/// The libtorch figures, measured by `blimpsim-train bench` (this binary
/// never loads libtorch), and the Rust forward pass's speed-up over tch's.
/// Skipped with a note when the training binary is not there.
fn torch_figures(report: &mut blimpsim::eval::bench::BenchReport, model: &Model, rounds: usize) -> Result<()> {
    let args = ["bench", "--records", "--rounds", &rounds.to_string(), "--model"].map(std::ffi::OsString::from);
    let mut c = match super::launch::command(args.into_iter().chain([model.source().as_os_str().to_owned()])) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("note: no libtorch figures: {e:#}");
            return Ok(());
        }
    };
    let bar = progress_bar(1, "bench PPO (blimpsim-train)");
    let output = c.output().context("running blimpsim-train bench")?;
    bar.finish_and_clear();
    if !output.status.success() {
        anyhow::bail!("blimpsim-train bench failed: {}", String::from_utf8_lossy(&output.stderr).trim());
    }
    let torch: blimpsim::eval::bench::BenchReport =
        serde_json::from_slice(&output.stdout).context("reading blimpsim-train bench's figures")?;
    report.figures.extend(torch.figures);
    report.ratios.extend(torch.ratios);
    if let (Some(rust), Some(tch)) = (report.get("policy_forward_rust_us"), report.get("policy_forward_tch_us")) {
        report.add_ratio("policy_forward_rust_speedup_over_tch", tch / rust);
    }
    Ok(())
}

pub fn info(model: &std::path::Path, json: bool) -> Result<()> {
    let model = Model::from_xml_path(model)?;
    let summary = blimpsim::info::summarize(&model);
    let blas = blimpsim::info::blas_library();
    if json {
        let mut v = serde_json::to_value(&summary).context("serialising summary")?;
        if let Some(o) = v.as_object_mut() {
            o.insert("torch_blas".into(), serde_json::json!(blas));
        }
        println!("{}", serde_json::to_string_pretty(&v).context("serialising summary")?);
    } else {
        println!("{summary}");
        match &blas {
            Some(p) => println!("torch BLAS  {} ({p})", blimpsim::info::describe_blas(p)),
            None => println!("torch BLAS  no libblas.so.3 found"),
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
