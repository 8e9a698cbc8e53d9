//! The command line's arguments: clap definitions of every subcommand and
//! the parsers for the library's named choices.

use anyhow::Result;
use blimpsim::eval::controllers::{ControllerKind, EnvKind};
use blimpsim::eval::fly::{Protocol, TrajectoryKind};
use blimpsim::physics::plant::PlantSpec;
use clap::Subcommand;
use std::path::PathBuf;

/// The model file of `--plant` (default: the physical plant).
pub fn model_path(plant: Option<PlantSpec>) -> PathBuf {
    plant.unwrap_or_default().model_path()
}

#[derive(Subcommand)]
pub enum Command {
    /// Print the MuJoCo version and a summary of a model.
    Info {
        /// Plant: physical (models/blimp.xml, the default), gazebo (models/blimp-gazebo.xml,
        /// the authors' Gazebo vehicle) or an MJCF model file; `--model` is an alias.
        #[arg(long = "plant", alias = "model", value_name = "PLANT")]
        model: Option<PlantSpec>,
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
        /// Plant: physical (models/blimp.xml, the default), gazebo (models/blimp-gazebo.xml,
        /// the authors' Gazebo vehicle) or an MJCF model file; `--model` is an alias.
        #[arg(long = "plant", alias = "model", value_name = "PLANT")]
        model: Option<PlantSpec>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Also report the linearised response around the paper's trims.
        #[arg(long)]
        linearised: bool,
    },
    /// Measure speed: physics, environments, synthesis (best of rounds).
    Bench {
        /// Plant: physical (models/blimp.xml, the default), gazebo (models/blimp-gazebo.xml,
        /// the authors' Gazebo vehicle) or an MJCF model file; `--model` is an alias.
        #[arg(long = "plant", alias = "model", value_name = "PLANT")]
        model: Option<PlantSpec>,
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
    /// Fly one test episode (default: the coil with H-infinity-PPO at q = 0.5).
    Fly(FlyArgs),
    /// Compare our model with the authors' logged Gazebo coil flights: the
    /// identification figures (ground speed, climb rate by altitude error,
    /// course rate at saturated rudder, T) side by side (exit 1 if a
    /// criterion is missed).
    Identify {
        /// Plant: physical (models/blimp.xml, the default), gazebo (models/blimp-gazebo.xml,
        /// the authors' Gazebo vehicle) or an MJCF model file; `--model` is an alias.
        #[arg(long = "plant", alias = "model", value_name = "PLANT")]
        model: Option<PlantSpec>,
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
        /// thrust: what any controller can get out of the model (~40 s).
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

/// `blimpsim` parses these for its help and usage errors, then hands the
/// command line to `blimpsim-train`, which reads them.
#[derive(clap::Args)]
#[allow(dead_code)]
pub struct TrainArgs {
    #[arg(long, value_parser = choice(EnvKind::ALL, EnvKind::as_str, |_| None))]
    pub env: EnvKind,
    /// Base controller: hinf, pid or none.
    #[arg(long, value_parser = choice(ControllerKind::ALL, ControllerKind::as_str, |_| None))]
    pub base: ControllerKind,
    /// Training distribution of q: const:Q, uniform:A,B (or A:B) or beta:A,B.
    #[arg(long = "q-dist")]
    pub q_dist: String,
    /// Parallel environments [default: the preset's, 7 blimp / 8 turtle].
    #[arg(long)]
    pub envs: Option<usize>,
    /// Steps per environment [default: the preset's; blimp 864000 (original, default) or 86400 (paper), turtle 50000].
    #[arg(long)]
    pub steps_per_env: Option<u64>,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// PPO config (TOML): any key of the preset overridden (docs/training.md).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The values a config starts from: original (the authors' code as it ran),
    /// paper (the paper's text) or default (what learns best here).
    #[arg(long, value_parser = ["original", "paper", "default"])]
    pub preset: Option<String>,
    /// Run directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Continue the run in --out from its checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Plant: physical (models/blimp.xml, the default), gazebo (models/blimp-gazebo.xml,
    /// the authors' Gazebo vehicle) or an MJCF model file; `--model` is an alias.
    #[arg(long = "plant", alias = "model", value_name = "PLANT")]
    pub model: Option<PlantSpec>,
    /// Stop with an error (exit 1) at the first epoch the critic is dead or the
    /// hits fall while the return rises (docs/training.md); every output is kept.
    #[arg(long)]
    pub strict: bool,
}

#[derive(clap::Args)]
pub struct RenderArgs {
    /// The run log (.mcap) written by `fly --log`.
    pub file: PathBuf,
    /// PATH.mp4 (video through the system ffmpeg), PATH.png (one still of the end of the range), else a folder of numbered PNG frames.
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub view: RenderView,
}

#[derive(clap::Args)]
pub struct RenderView {
    #[arg(long, default_value_t = 640)]
    pub width: u32,
    #[arg(long, default_value_t = 480)]
    pub height: u32,
    /// Frames per second of the video [and of the frame spacing without --frames: real time].
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    pub fps: f64,
    /// Spread this many frames evenly over the time range (a time-lapse).
    #[arg(long)]
    pub frames: Option<usize>,
    /// follow, orbit, top or side.
    #[arg(long, default_value = "follow")]
    pub camera: String,
    /// Start of the time range, s of run time [default: the start].
    #[arg(long = "from", allow_negative_numbers = true)]
    pub from_s: Option<f64>,
    /// End of the time range, s [default: the end].
    #[arg(long = "to", allow_negative_numbers = true)]
    pub to_s: Option<f64>,
    /// Shadows (slow on a software renderer: see README, Rendering).
    #[arg(long)]
    pub shadows: bool,
    /// Multisample anti-aliasing samples [default: 0 = off, for speed; 4 looks smoother].
    #[arg(long)]
    pub samples: Option<u32>,
    /// Leave out the text overlay.
    #[arg(long)]
    pub no_overlay: bool,
    /// Plant: physical (models/blimp.xml, the default), gazebo (models/blimp-gazebo.xml,
    /// the authors' Gazebo vehicle) or an MJCF model file; `--model` is an alias.
    #[arg(long = "plant", alias = "model", value_name = "PLANT")]
    pub model: Option<PlantSpec>,
}

impl RenderView {
    pub fn options(&self) -> Result<blimpsim::render::RenderOptions> {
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
            model: self.model.as_ref().map(PlantSpec::model_path),
        };
        opts.validate()?;
        Ok(opts)
    }
}

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub merge: Option<SweepCommand>,
    /// The sweep file.
    #[arg(required = true, value_name = "CONFIG.toml")]
    pub config: Option<PathBuf>,
    /// Output directory (results.csv, table.csv, table.md, plots); re-running resumes it.
    #[arg(long, required = true)]
    pub out: Option<PathBuf>,
    /// Worker threads [default: the number of cores].
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run shard I of N (1-based): every N-th trial.
    #[arg(long, value_name = "I/N", value_parser = |s: &str| s.parse::<blimpsim::eval::sweep::config::Shard>())]
    pub shard: Option<blimpsim::eval::sweep::config::Shard>,
    /// Trials per cell (overrides the file's `trials`).
    #[arg(long)]
    pub trials: Option<usize>,
    /// Write an MCAP run log per trial into this directory.
    #[arg(long)]
    pub log_dir: Option<PathBuf>,
    /// Where trained policies are cached [default: OUT/policies].
    #[arg(long)]
    pub policy_cache: Option<PathBuf>,
    /// Run only these controllers of the file (comma-separated names; a
    /// comma inside parentheses, as in "q=U(0,1)", belongs to the name).
    #[arg(long, value_parser = controller_names)]
    pub controllers: Option<ControllerNames>,
    /// Train the policies the sweep needs, then stop.
    #[arg(long)]
    pub train_only: bool,
    /// Check the sweep file and print what would run; write nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Fly the sweep on this plant instead of the file's (physical,
    /// gazebo or an MJCF file).
    #[arg(long, value_name = "PLANT")]
    pub plant: Option<PlantSpec>,
}

#[derive(Subcommand)]
pub enum SweepCommand {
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
pub struct FlyArgs {
    #[arg(long, value_parser = choice(EnvKind::ALL, EnvKind::as_str, |_| None), default_value = "blimp")]
    pub env: EnvKind,
    #[arg(long, value_parser = choice(ControllerKind::ALL, ControllerKind::as_str, |_| None), default_value = "hinf-ppo")]
    pub controller: ControllerKind,
    /// Trained policy (for hinf-ppo, pid-ppo, none) [default: the bundled
    /// models/policies/{env}-{controller}].
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// Constant mixing factor q in [0, 1] [default: 0.5 with an agent, 1 for a
    /// base controller alone, 0 for the agent alone].
    #[arg(long, allow_negative_numbers = true)]
    pub q: Option<f64>,
    #[arg(
        long,
        value_parser = choice(TrajectoryKind::ALL, TrajectoryKind::as_str, |t| Some(t.description())),
        default_value = "coil"
    )]
    pub trajectory: TrajectoryKind,
    /// Test protocol: paper (the original test: mean wind drawn per trial
    /// within +-w, applied thrust |delta| <= 0.4) or strict (fixed wind
    /// direction, full thrust).
    #[arg(
        long,
        value_parser = choice(Protocol::ALL, Protocol::as_str, |p| Some(p.description())),
        default_value = "paper"
    )]
    pub protocol: Protocol,
    /// Mean wind speed, m/s.
    #[arg(long = "wind", default_value_t = 0.0, allow_negative_numbers = true)]
    pub wind_mps: f64,
    /// Direction the wind blows toward, degrees counter-clockwise from +x.
    #[arg(long = "wind-dir", default_value_t = 0.0, allow_negative_numbers = true)]
    pub wind_dir_deg: f64,
    /// Turn off the Dryden turbulence around the mean wind.
    #[arg(long)]
    pub no_turbulence: bool,
    /// Buoyancy level (1 = neutral; the paper tests 0.93 and 1.07).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub buoyancy: f64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write the run to this MCAP file.
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Plant: physical (models/blimp.xml, the default), gazebo (models/blimp-gazebo.xml,
    /// the authors' Gazebo vehicle) or an MJCF model file; `--model` is an alias.
    #[arg(long = "plant", alias = "model", value_name = "PLANT")]
    pub model: Option<PlantSpec>,
    /// Length of a random-waypoint flight in control steps [default: 2400] (needs --trajectory random).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Render the flight just flown to this path (as `render --out`; an .mp4 or frames folder is a 60 s time-lapse at 30 fps, follow camera).
    #[arg(long, value_name = "PATH")]
    pub render: Option<PathBuf>,
}

/// A clap parser for one of the library's named choices: clap lists the
/// possible values and rejects others (usage error, exit 2); the library's
/// `FromStr` does the conversion.
pub fn choice<T, const N: usize>(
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

/// Splits `--controllers` on the commas outside parentheses.
#[derive(Clone, Debug)]
pub struct ControllerNames(pub Vec<String>);

pub fn controller_names(s: &str) -> Result<ControllerNames, String> {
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
