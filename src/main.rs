//! The `blimpsim` command line: a thin layer over the library.

#![deny(unsafe_code)]

use anyhow::{Context, Result};
use blimpsim::mujoco::Model;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

use blimpsim::eval::controllers::{ControllerKind, EnvKind};
use blimpsim::eval::fly::{FlyOptions, Protocol, TrajectoryKind};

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
        /// MJCF model file [default: the bundled models/blimp.xml].
        #[arg(long)]
        model: Option<PathBuf>,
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
    /// Run the blimp physics validation scenarios (exit 1 if any fails).
    PhysicsCheck {
        /// MJCF model file [default: the bundled models/blimp.xml].
        #[arg(long)]
        model: Option<PathBuf>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Also report the linearised response around the paper's trims.
        #[arg(long)]
        linearised: bool,
    },
    /// Measure speed: physics, environments, synthesis (best of rounds).
    Bench {
        /// MJCF model file [default: the bundled models/blimp.xml].
        #[arg(long)]
        model: Option<PathBuf>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Measuring rounds per figure (the best counts).
        #[arg(long, default_value_t = 5)]
        rounds: usize,
    },
    /// Synthesise the paper's H-infinity controllers and print their
    /// verification figures and the q-bound table.
    Synth {
        /// Print JSON instead of tables.
        #[arg(long)]
        json: bool,
    },
    /// Fly one test episode (default: the coil with the H-infinity controller).
    Fly(FlyArgs),
    /// Compare our model with the authors' logged Gazebo coil flights: the
    /// identification figures (ground speed, climb rate by altitude error,
    /// course rate at saturated rudder, T) side by side (exit 1 if a
    /// criterion is missed).
    Identify {
        /// MJCF model file [default: the bundled models/blimp.xml].
        #[arg(long)]
        model: Option<PathBuf>,
        /// Folder with Hinf1_W0_B1.csv and PID1_W0_B1.csv [default: data/gazebo-logs].
        #[arg(long)]
        logs: Option<PathBuf>,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Also search held commands for the fastest steady descent at
        /// buoyancy 1.00 and 1.07 (paper thrust limit 0.4) and 1.07 with full
        /// thrust: what any controller can get out of the model (~20 s).
        #[arg(long)]
        descent: bool,
    },
    /// Train a residual PPO agent (writes checkpoints, metrics.csv, curve.png, training.json, policy.pt).
    Train(TrainArgs),
    /// Render a run log off-screen (OSMesa): an .mp4 (through ffmpeg), one .png still, or a folder of PNG frames.
    Render(RenderArgs),
    /// Run a robustness sweep from a TOML file (see sweeps/), or `sweep merge` shard directories.
    Sweep(SweepArgs),
}

#[derive(clap::Args)]
struct TrainArgs {
    #[arg(long, value_parser = choice(EnvKind::ALL, EnvKind::as_str, |_| None))]
    env: EnvKind,
    /// Base controller: hinf, pid or none.
    #[arg(long, value_parser = choice(ControllerKind::ALL, ControllerKind::as_str, |_| None))]
    base: ControllerKind,
    /// Training distribution of q: const:Q, uniform:A,B (or A:B) or beta:A,B.
    #[arg(long = "q-dist")]
    q_dist: String,
    /// Parallel environments [default: the paper's, 7 blimp / 8 turtle].
    #[arg(long)]
    envs: Option<usize>,
    /// Steps per environment [default: the paper's, 86400 blimp / 50000 turtle].
    #[arg(long)]
    steps_per_env: Option<u64>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// PPO config (TOML; `preset = "original"` for the authors' values).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Run directory.
    #[arg(long)]
    out: PathBuf,
    /// Continue the run in --out from its checkpoint.
    #[arg(long)]
    resume: bool,
    /// MJCF model file [default: the bundled models/blimp.xml].
    #[arg(long)]
    model: Option<PathBuf>,
}

#[derive(clap::Args)]
struct RenderArgs {
    /// The run log (.mcap) written by `fly --log`.
    file: PathBuf,
    /// PATH.mp4 (video through the system ffmpeg), PATH.png (one still of the end of the range), else a folder of numbered PNG frames.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    view: RenderView,
}

#[derive(clap::Args)]
struct RenderView {
    #[arg(long, default_value_t = 640)]
    width: u32,
    #[arg(long, default_value_t = 480)]
    height: u32,
    /// Frames per second of the video [and of the frame spacing without --frames: real time].
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    fps: f64,
    /// Spread this many frames evenly over the time range (a time-lapse).
    #[arg(long)]
    frames: Option<usize>,
    /// follow, orbit, top or side.
    #[arg(long, default_value = "follow")]
    camera: String,
    /// Start of the time range, s of run time [default: the start].
    #[arg(long = "from", allow_negative_numbers = true)]
    from_s: Option<f64>,
    /// End of the time range, s [default: the end].
    #[arg(long = "to", allow_negative_numbers = true)]
    to_s: Option<f64>,
    /// Shadows (slow on a software renderer: see README, Rendering).
    #[arg(long)]
    shadows: bool,
    /// Multisample anti-aliasing samples [default: 0 = off, for speed; 4 looks smoother].
    #[arg(long)]
    samples: Option<u32>,
    /// Leave out the text overlay.
    #[arg(long)]
    no_overlay: bool,
    /// MJCF model to draw [default: the bundled models/blimp.xml].
    #[arg(long)]
    model: Option<PathBuf>,
}

impl RenderView {
    fn options(&self) -> Result<blimpsim::render::RenderOptions> {
        let d = blimpsim::render::Quality::default();
        let quality =
            blimpsim::render::Quality { shadows: self.shadows, samples: self.samples.unwrap_or(d.samples), ..d };
        let opts = blimpsim::render::RenderOptions {
            width: self.width,
            height: self.height,
            fps: self.fps,
            frames: self.frames,
            camera: self.camera.parse()?,
            from_s: self.from_s,
            to_s: self.to_s,
            overlay: !self.no_overlay,
            quality,
            model: self.model.clone(),
        };
        opts.validate()?;
        Ok(opts)
    }
}

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
struct SweepArgs {
    #[command(subcommand)]
    merge: Option<SweepCommand>,
    /// The sweep file.
    #[arg(required = true, value_name = "CONFIG.toml")]
    config: Option<PathBuf>,
    /// Output directory (results.csv, table.csv, table.md, plots); re-running resumes it.
    #[arg(long, required = true)]
    out: Option<PathBuf>,
    /// Worker threads [default: the number of cores].
    #[arg(long)]
    jobs: Option<usize>,
    /// Run shard I of N (1-based): every N-th trial.
    #[arg(long, value_name = "I/N", value_parser = |s: &str| s.parse::<blimpsim::eval::sweep::config::Shard>())]
    shard: Option<blimpsim::eval::sweep::config::Shard>,
    /// Trials per cell (overrides the file's `trials`).
    #[arg(long)]
    trials: Option<usize>,
    /// Write an MCAP run log per trial into this directory.
    #[arg(long)]
    log_dir: Option<PathBuf>,
    /// Where trained policies are cached [default: OUT/policies].
    #[arg(long)]
    policy_cache: Option<PathBuf>,
    /// Run only these controllers of the file (comma-separated names; a
    /// comma inside parentheses, as in "q=U(0,1)", belongs to the name).
    #[arg(long, value_parser = controller_names)]
    controllers: Option<ControllerNames>,
    /// Train the policies the sweep needs, then stop.
    #[arg(long)]
    train_only: bool,
    /// Check the sweep file and print what would run; write nothing.
    #[arg(long)]
    dry_run: bool,
}

#[derive(Subcommand)]
enum SweepCommand {
    /// Merge shard directories into exactly the outputs of one run.
    Merge {
        /// Shard output directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(clap::Args)]
struct FlyArgs {
    #[arg(long, value_parser = choice(EnvKind::ALL, EnvKind::as_str, |_| None), default_value = "blimp")]
    env: EnvKind,
    #[arg(long, value_parser = choice(ControllerKind::ALL, ControllerKind::as_str, |_| None), default_value = "hinf-ppo")]
    controller: ControllerKind,
    /// Trained policy (for hinf-ppo, pid-ppo, none) [default: the bundled
    /// models/policies/{env}-{controller}].
    #[arg(long)]
    policy: Option<PathBuf>,
    /// Constant mixing factor q in [0, 1] [default: 0.5 with an agent, 1 for a
    /// base controller alone, 0 for the agent alone].
    #[arg(long, allow_negative_numbers = true)]
    q: Option<f64>,
    #[arg(
        long,
        value_parser = choice(TrajectoryKind::ALL, TrajectoryKind::as_str, |t| Some(t.description())),
        default_value = "coil"
    )]
    trajectory: TrajectoryKind,
    /// Test protocol: paper (the original test: mean wind drawn per trial
    /// within +-w, applied thrust |delta| <= 0.4) or strict (fixed wind
    /// direction, full thrust).
    #[arg(
        long,
        value_parser = choice(Protocol::ALL, Protocol::as_str, |p| Some(p.description())),
        default_value = "paper"
    )]
    protocol: Protocol,
    /// Mean wind speed, m/s.
    #[arg(long = "wind", default_value_t = 0.0, allow_negative_numbers = true)]
    wind_mps: f64,
    /// Direction the wind blows toward, degrees counter-clockwise from +x.
    #[arg(long = "wind-dir", default_value_t = 0.0, allow_negative_numbers = true)]
    wind_dir_deg: f64,
    /// Turn off the Dryden turbulence around the mean wind.
    #[arg(long)]
    no_turbulence: bool,
    /// Buoyancy level (1 = neutral; the paper tests 0.93 and 1.07).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    buoyancy: f64,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
    /// Write the run to this MCAP file.
    #[arg(long)]
    log: Option<PathBuf>,
    /// MJCF model file [default: the bundled models/blimp.xml].
    #[arg(long)]
    model: Option<PathBuf>,
    /// Length of a random-waypoint flight in control steps [default: 2400] (needs --trajectory random).
    #[arg(long)]
    steps: Option<u64>,
    /// Render the flight just flown to this path (as `render --out`; an .mp4 or frames folder is a 60 s time-lapse at 30 fps, follow camera).
    #[arg(long, value_name = "PATH")]
    render: Option<PathBuf>,
}

/// A clap parser for one of the library's named choices: clap lists the
/// possible values and rejects others (usage error, exit 2); the library's
/// `FromStr` does the conversion.
fn choice<T, const N: usize>(
    all: [T; N],
    name: fn(T) -> &'static str,
    help: fn(T) -> Option<&'static str>,
) -> impl clap::builder::TypedValueParser<Value = T>
where
    T: Copy + std::str::FromStr<Err = blimpsim::env::ParseKindError> + Send + Sync + 'static,
{
    use clap::builder::TypedValueParser as _;
    let values = all.map(|k| {
        let value = clap::builder::PossibleValue::new(name(k));
        match help(k) {
            Some(h) => value.help(h),
            None => value,
        }
    });
    clap::builder::PossibleValuesParser::new(values).try_map(|s| s.parse::<T>())
}

fn model_path(model: Option<PathBuf>) -> PathBuf {
    model.unwrap_or_else(blimpsim::physics::default_model_path)
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Info { model, json } => {
            let model = Model::from_xml_path(model_path(model))?;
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
        }
        Command::Replay { file, csv, verify, json } => {
            let rerun = |m: &blimpsim::log::RunMetadata| blimpsim::eval::logged::rerun(m).map_err(Into::into);
            let report = blimpsim::log::replay::run(&file, csv.as_deref(), verify, Some(&rerun))?;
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
        }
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

fn identify(model: &std::path::Path, logs: Option<PathBuf>, seed: u64, json: bool, descent: bool) -> Result<()> {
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

fn synth(json: bool) -> Result<()> {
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

fn fly(args: FlyArgs) -> Result<()> {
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
fn fly_render_options(opts: &FlyOptions) -> Result<blimpsim::render::RenderOptions> {
    if opts.env != EnvKind::Blimp {
        anyhow::bail!("--render draws blimp flights only");
    }
    let ropts = blimpsim::render::RenderOptions { frames: Some(1800), ..Default::default() };
    ropts.validate()?;
    Ok(ropts)
}

fn render(args: RenderArgs) -> Result<()> {
    let opts = args.view.options()?;
    render_with_bar(&args.out, |warn, progress| {
        blimpsim::render::render_file(&args.file, &args.out, &opts, warn, progress)
    })
}

fn render_with_bar(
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

fn train(args: TrainArgs) -> Result<()> {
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

fn sweep(args: SweepArgs) -> Result<()> {
    use blimpsim::eval::sweep;
    let note = |m: &str| eprintln!("{m}");
    let (summary, out) = match args.merge {
        Some(SweepCommand::Merge { dirs, out }) => (sweep::merge(&dirs, &out, &note)?, out),
        None => {
            let (Some(config), Some(out)) = (args.config, args.out) else {
                anyhow::bail!("sweep needs CONFIG.toml and --out DIR");
            };
            let mut plan = sweep::config::Sweep::load(&config, args.trials)?;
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

fn progress_bar(len: u64, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) = indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(what.to_string());
    bar
}

fn physics_check(model: &std::path::Path, json: bool, linearised: bool) -> Result<()> {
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

fn bench(model: &std::path::Path, json: bool, rounds: usize) -> Result<()> {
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

/// Splits `--controllers` on the commas outside parentheses.
#[derive(Clone, Debug)]
struct ControllerNames(Vec<String>);

fn controller_names(s: &str) -> Result<ControllerNames, String> {
    let (mut names, mut current, mut depth) = (Vec::new(), String::new(), 0i32);
    for c in s.chars() {
        match c {
            '(' => depth += 1,
            ')' => depth -= 1,
            ',' if depth == 0 => {
                names.push(std::mem::take(&mut current));
                continue;
            }
            _ => {}
        }
        if depth < 0 {
            return Err(format!("unbalanced ')' in '{s}'"));
        }
        current.push(c);
    }
    if depth != 0 {
        return Err(format!("unbalanced '(' in '{s}'"));
    }
    names.push(current);
    Ok(ControllerNames(names.into_iter().map(|n| n.trim().to_string()).collect()))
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
