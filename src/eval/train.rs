//! `blimpsim train`: builds the training environments of a run, drives the
//! PPO learner epoch by epoch and writes the run directory:
//! `checkpoint.pt` (every epoch, atomically), `config.toml`, `metrics.csv`,
//! `curve.png`, `training.json` and the deployable `policy.pt`.

use super::controllers::{base_controller, ControllerKind, EnvKind};
use crate::env::api::Env;
use crate::env::blimp::{blimp_nav_env, BlimpNavConfig, BuoyancySetting, WindSetting};
use crate::env::blimp_task::Rule5Form;
use crate::env::mixer::{QDistribution, QMode};
use crate::env::turtle::{turtle_env, TurtleConfig};
use crate::env::vector::VecEnv;
use crate::mujoco::Model;
use crate::physics::{Blimp, BlimpConfig};
use crate::rl::health::{assess, HealthIssue, HealthReport};
use crate::rl::ppo::{EpisodeMode, EpochMetrics, Ppo, PpoConfig, PpoError, Rule5Choice, RunInfo};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub const CHECKPOINT_FILE: &str = "checkpoint.pt";

/// Everything `blimpsim train` was asked for.
#[derive(Debug, Clone)]
pub struct TrainOptions {
    pub env: EnvKind,
    /// hinf, pid or none.
    pub base: ControllerKind,
    pub q_dist: QDistribution,
    pub envs: Option<usize>,
    pub steps_per_env: Option<u64>,
    pub seed: u64,
    pub config: Option<PathBuf>,
    pub out: PathBuf,
    pub resume: bool,
    pub model: PathBuf,
    /// The preset (`original`, `paper`, `default`): the values a config's
    /// keys override; a config's own `preset` key must agree with it.
    pub preset: Option<String>,
    /// Stop at the first epoch a learning-health rule fires
    /// ([`crate::rl::health`]) and fail, once every output is written.
    pub strict: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error("invalid option: {0}")]
    Option(String),
    #[error(transparent)]
    Ppo(#[from] PpoError),
    #[error(transparent)]
    Env(#[from] crate::env::EnvError),
    #[error(transparent)]
    Physics(#[from] crate::physics::PhysicsError),
    #[error(transparent)]
    Mujoco(#[from] crate::mujoco::MjError),
    #[error(transparent)]
    Controller(#[from] crate::eval::controllers::ControllerError),
    #[error("{what} {path}: {source}")]
    Io { what: &'static str, path: String, source: std::io::Error },
    #[error("plotting {path}: {message}")]
    Plot { path: String, message: String },
    #[error("--strict: {message} (the run in {dir} is kept: metrics.csv, curve.png, training.json, checkpoint.pt, policy.pt)")]
    Unhealthy { dir: String, message: String },
}

fn io<'a>(what: &'static str, path: &'a Path) -> impl FnOnce(std::io::Error) -> TrainError + 'a {
    move |source| TrainError::Io { what, path: path.display().to_string(), source }
}

/// `training.json`.
#[derive(Debug, Clone, Serialize)]
pub struct TrainingSummary {
    pub env: String,
    /// Blimp: the plant trained on (what its model declares).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plant: Option<String>,
    pub base: String,
    pub q_dist: String,
    pub steps_total: u64,
    pub wall_s: f64,
    pub sps: f64,
    pub peak_rss_mb: f64,
    pub seed: u64,
    pub sim_s: f64,
    pub update_s: f64,
    pub epochs: usize,
    pub preset: String,
    pub episode_mode: EpisodeMode,
    pub reward_variant: crate::env::blimp_task::RewardVariant,
    pub blas: Option<String>,
    /// `OPENBLAS_NUM_THREADS` as the run saw it (the CLI pins it to 1).
    pub blas_threads: Option<String>,
    /// `OMP_NUM_THREADS` as the run saw it (the CLI pins it to 1 as well).
    pub omp_threads: Option<String>,
    pub torch_threads: usize,
    /// 2: the actor's update pass ran beside the critic's next one.
    pub update_threads: usize,
    pub final_return: f64,
    pub final_success_rate: f64,
    /// The learning-health verdict ([`crate::rl::health`]).
    pub health: HealthReport,
    /// `--strict` stopped the run after this epoch (0-based).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stopped_at_epoch: Option<usize>,
    /// Every hyperparameter of the run as TOML (what config.toml holds;
    /// `PpoConfig::from_toml_str` reads it back, infinities included).
    pub config_toml: String,
}

/// The config of a run: the file's (or the paper's) with the CLI overrides.
pub fn resolve_config(opts: &TrainOptions) -> Result<PpoConfig, TrainError> {
    let mut cfg = match &opts.config {
        Some(p) => PpoConfig::load_with_preset(opts.env, p, opts.preset.as_deref())?,
        None => {
            let name = opts.preset.as_deref().unwrap_or("default");
            PpoConfig::preset(name, opts.env).ok_or_else(|| {
                TrainError::Option(format!("--preset {name}: expected one of {}", PpoConfig::PRESETS.join(", ")))
            })?
        }
    };
    if let Some(n) = opts.envs {
        cfg.num_envs = n;
    }
    if let Some(s) = opts.steps_per_env {
        cfg.steps_per_env = s;
    }
    cfg.validate().map_err(TrainError::Option)?;
    Ok(cfg)
}

fn base_name(b: ControllerKind) -> Result<&'static str, TrainError> {
    match b {
        ControllerKind::Hinf | ControllerKind::Pid | ControllerKind::None => Ok(b.as_str()),
        other => Err(TrainError::Option(format!("--base takes hinf, pid or none, not '{}'", other.as_str()))),
    }
}

/// Whether a training episode ends at its first hit (goal) under `mode`
/// with `base` ([`EpisodeMode::ByBase`]: not under PID, as the authors'
/// PID agent trained).
pub fn terminates_on_hit(mode: EpisodeMode, base: ControllerKind) -> bool {
    match mode {
        EpisodeMode::TerminateOnHit => true,
        EpisodeMode::Cyclic => false,
        EpisodeMode::ByBase => base != ControllerKind::Pid,
    }
}

/// The blimp task a run trains on: the training task with the config's
/// episode rule, reward options, failure penalty, envelope, thrust cap and
/// conditions (the agent's command lag is the wrapper's, set per env).
pub fn blimp_training_config(cfg: &PpoConfig, base: ControllerKind) -> BlimpNavConfig {
    let mut nav = BlimpNavConfig::training();
    nav.terminate_on_hit = terminates_on_hit(cfg.episode_mode, base);
    nav.reward_variant = cfg.reward_variant;
    nav.failure_penalty = cfg.failure_penalty;
    nav.max_waypoint_distance_m = cfg.envelope_m.is_finite().then_some(cfg.envelope_m);
    nav.applied_thrust_max = (cfg.training_thrust_max < 1.0).then_some(cfg.training_thrust_max);
    nav.reward.agreement_bonus = cfg.agreement_bonus;
    nav.buoyancy_rule = cfg.training_buoyancy;
    nav.tracking_on_observation = cfg.tracking_on_observation;
    nav.reward.rule5 = match (cfg.rule5, base) {
        (Rule5Choice::ByBase, ControllerKind::Pid) => Rule5Form::Pid,
        _ => Rule5Form::Hinf,
    };
    if cfg.randomize_conditions.random_wind() {
        nav.wind = WindSetting::Random { max_horizontal_mps: 1.0, max_vertical_mps: 0.1, turbulence: true };
    }
    if cfg.randomize_conditions.random_buoyancy() {
        nav.buoyancy = BuoyancySetting::Random { low: 0.9, high: 1.1 };
    }
    nav
}

/// The training environments of a run (q drawn every step).
pub fn training_envs(
    env: EnvKind,
    base: ControllerKind,
    q: QDistribution,
    cfg: &PpoConfig,
    model: &Path,
) -> Result<Vec<Box<dyn Env>>, TrainError> {
    let mut out: Vec<Box<dyn Env>> = Vec::new();
    let terminate = terminates_on_hit(cfg.episode_mode, base);
    match env {
        EnvKind::Blimp => {
            let model = Arc::new(Model::from_xml_path(model)?);
            let nav = blimp_training_config(cfg, base);
            for _ in 0..cfg.num_envs {
                let blimp = Blimp::new(Arc::clone(&model), &BlimpConfig::default())?;
                let b = base_controller(env, base)?;
                let mut e = blimp_nav_env(nav.clone(), blimp, b, q, QMode::PerStep)?;
                e.set_observe_previous_command(cfg.observe_previous_command);
                out.push(Box::new(e));
            }
        }
        EnvKind::Turtle => {
            if cfg.randomize_conditions != crate::env::blimp_task::TrainingConditions::Nominal {
                return Err(TrainError::Option("randomize_conditions applies to the blimp only".into()));
            }
            if cfg.training_thrust_max != 1.0 || cfg.agreement_bonus != 1.0 {
                return Err(TrainError::Option(
                    "training_thrust_max and agreement_bonus apply to the blimp only".into(),
                ));
            }
            let tc = TurtleConfig { terminate_on_success: terminate, ..TurtleConfig::training() };
            for _ in 0..cfg.num_envs {
                let b = base_controller(env, base)?;
                let mut e = turtle_env(tc.clone(), b, q, QMode::PerStep)?;
                e.set_observe_previous_command(cfg.observe_previous_command);
                out.push(Box::new(e));
            }
        }
    }
    Ok(out)
}

/// Peak resident memory of this process (VmHWM), MB.
pub fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse::<f64>().ok()))
        })
        .map(|kb| kb / 1024.0)
        .unwrap_or(f64::NAN)
}

/// The differences between two configs that a resume refuses (all but a
/// raised `steps_per_env` and `update_threads`, which gives the same
/// numbers either way).
fn config_changes(old: &PpoConfig, new: &PpoConfig) -> Vec<String> {
    let a = toml::Table::try_from(old).unwrap_or_default();
    let b = toml::Table::try_from(new).unwrap_or_default();
    let mut out = Vec::new();
    for (k, va) in &a {
        let vb = b.get(k);
        // Neither changes a number of the training.
        if k == "update_threads" || k == "health" {
            continue;
        }
        if k == "steps_per_env" {
            if new.steps_per_env < old.steps_per_env {
                out.push(format!("steps_per_env {} < {} already configured", new.steps_per_env, old.steps_per_env));
            }
            continue;
        }
        if vb != Some(va) {
            out.push(format!("{k}: {va} -> {}", vb.map(|v| v.to_string()).unwrap_or_else(|| "(none)".into())));
        }
    }
    out
}

/// Runs (or resumes) a training run; `progress(done, total, last)` after
/// every vector step and epoch; a learning-health warning goes to stderr.
pub fn train(
    opts: &TrainOptions,
    progress: impl FnMut(u64, u64, Option<&EpochMetrics>),
) -> Result<TrainingSummary, TrainError> {
    train_with(opts, progress, |w| eprintln!("warning: {w}"))
}

/// [`train`] with the learning-health warnings (each rule's first firing)
/// handed to `warn`.
pub fn train_with(
    opts: &TrainOptions,
    mut progress: impl FnMut(u64, u64, Option<&EpochMetrics>),
    mut warn: impl FnMut(&str),
) -> Result<TrainingSummary, TrainError> {
    let base = base_name(opts.base)?;
    let cfg = resolve_config(opts)?;
    crate::rl::set_torch_threads(cfg.torch_threads);
    std::fs::create_dir_all(&opts.out).map_err(io("creating", &opts.out))?;
    let ckpt = opts.out.join(CHECKPOINT_FILE);
    let envs = training_envs(opts.env, opts.base, opts.q_dist, &cfg, &opts.model)?;
    let (obs_dim, act_dim) = (envs[0].observation_space().dim(), envs[0].action_space().dim());
    let run = RunInfo {
        env: opts.env.as_str().into(),
        base: base.into(),
        q_dist: opts.q_dist.to_string(),
        seed: opts.seed,
        obs_dim,
        act_dim,
    };
    let mut ppo = if opts.resume {
        let dir = opts.out.display().to_string();
        let mut p = Ppo::load_checkpoint(&ckpt)?;
        if p.run != run {
            return Err(PpoError::Resume {
                dir,
                message: format!(
                    "the run differs: checkpoint {} / {} / {} / seed {}, asked {} / {} / {} / seed {}",
                    p.run.env, p.run.base, p.run.q_dist, p.run.seed, run.env, run.base, run.q_dist, run.seed
                ),
            }
            .into());
        }
        let changes = config_changes(&p.cfg, &cfg);
        if !changes.is_empty() {
            return Err(PpoError::Resume {
                dir,
                message: format!("the config changed ({}); only --steps-per-env may be raised", changes.join("; ")),
            }
            .into());
        }
        p.cfg.steps_per_env = cfg.steps_per_env;
        p
    } else {
        if ckpt.exists() {
            return Err(TrainError::Option(format!(
                "{} already holds a run; pass --resume to continue it or choose another --out",
                opts.out.display()
            )));
        }
        Ppo::new(cfg.clone(), run)?
    };
    let cfg_text = format!(
        "# blimpsim train --env {} --base {} --q-dist {} --seed {}\n{}",
        opts.env,
        base,
        opts.q_dist,
        opts.seed,
        ppo.cfg.to_toml()
    );
    let cfg_path = opts.out.join("config.toml");
    std::fs::write(&cfg_path, cfg_text).map_err(io("writing", &cfg_path))?;

    let mut vec = VecEnv::new(envs, ppo.cfg.env_threads)?;
    let per_epoch = (ppo.cfg.epoch_steps * ppo.cfg.num_envs) as u64;
    let total = ppo.cfg.epochs() as u64 * per_epoch;
    let mut done = ppo.epochs_done as u64 * per_epoch;
    progress(done, total, ppo.metrics.last());
    let mut warned: Vec<HealthIssue> = Vec::new();
    let mut health = assess(&ppo.metrics, &ppo.cfg.health);
    let mut stopped_at_epoch = None;
    loop {
        for f in &health.flags {
            if !warned.contains(&f.issue) {
                warned.push(f.issue);
                warn(&f.message);
            }
        }
        if opts.strict && !health.healthy {
            stopped_at_epoch = ppo.epochs_done.checked_sub(1);
            break;
        }
        if ppo.epochs_done >= ppo.cfg.epochs() {
            break;
        }
        let m = ppo.train_epoch(&mut vec, |n| {
            done += n;
            progress(done, total, None);
        })?;
        progress(done, total, Some(&m));
        write_metrics(&opts.out, &ppo.metrics)?;
        ppo.save_checkpoint(&ckpt)?;
        health = assess(&ppo.metrics, &ppo.cfg.health);
    }
    write_metrics(&opts.out, &ppo.metrics)?;
    crate::rl::policy::save_policy(&ppo, &opts.out)?;
    let title = format!("{} / {} / q ~ {}", opts.env, base, opts.q_dist);
    plot_curve(&opts.out.join("curve.png"), &ppo.metrics, &title, ppo.cfg.health.ev_threshold)?;
    let last = ppo.metrics.last();
    let plant = match opts.env {
        EnvKind::Blimp => Some(crate::physics::terms::plant_name(&Model::from_xml_path(&opts.model)?)),
        EnvKind::Turtle => None,
    };
    let summary = TrainingSummary {
        env: opts.env.as_str().into(),
        plant,
        base: base.into(),
        q_dist: opts.q_dist.to_string(),
        steps_total: ppo.epochs_done as u64 * per_epoch,
        wall_s: ppo.wall_s,
        sps: (ppo.epochs_done as u64 * per_epoch) as f64 / ppo.wall_s.max(1e-9),
        peak_rss_mb: peak_rss_mb(),
        seed: opts.seed,
        sim_s: ppo.sim_s,
        update_s: ppo.update_s,
        epochs: ppo.epochs_done,
        preset: ppo.cfg.preset.clone(),
        episode_mode: ppo.cfg.episode_mode,
        reward_variant: ppo.cfg.reward_variant,
        blas: crate::rl::blas::live_blas(),
        blas_threads: std::env::var("OPENBLAS_NUM_THREADS").ok(),
        omp_threads: std::env::var("OMP_NUM_THREADS").ok(),
        torch_threads: ppo.cfg.torch_threads,
        update_threads: ppo.cfg.update_threads,
        final_return: last.map(|m| m.episode_return).unwrap_or(f64::NAN),
        final_success_rate: last.map(|m| m.success_rate).unwrap_or(f64::NAN),
        health,
        stopped_at_epoch,
        config_toml: ppo.cfg.to_toml(),
    };
    let path = opts.out.join("training.json");
    let text = serde_json::to_string_pretty(&summary).unwrap_or_default() + "\n";
    std::fs::write(&path, text).map_err(io("writing", &path))?;
    if opts.strict && !summary.health.healthy {
        let message = summary.health.flags.iter().map(|f| f.message.as_str()).collect::<Vec<_>>().join("; ");
        return Err(TrainError::Unhealthy { dir: opts.out.display().to_string(), message });
    }
    Ok(summary)
}

fn write_metrics(dir: &Path, rows: &[EpochMetrics]) -> Result<(), TrainError> {
    let mut text = String::from(EpochMetrics::HEADER);
    text.push('\n');
    for r in rows {
        text.push_str(&r.csv_row());
        text.push('\n');
    }
    let path = dir.join("metrics.csv");
    let tmp = dir.join("metrics.csv.tmp");
    std::fs::write(&tmp, text).map_err(io("writing", &tmp))?;
    std::fs::rename(&tmp, &path).map_err(io("renaming", &path))
}

fn register_font() -> bool {
    static DONE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *DONE.get_or_init(|| {
        let candidates = ["/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", "/usr/share/fonts/TTF/DejaVuSans.ttf"];
        for c in candidates {
            if let Ok(bytes) = std::fs::read(c) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

/// The learning curve over environment steps: the episode return, the
/// waypoint hits (goals) per epoch, the critic's explained variance (with
/// the dead-critic threshold `ev_threshold` dashed) and the success rate.
pub fn plot_curve(path: &Path, rows: &[EpochMetrics], title: &str, ev_threshold: f64) -> Result<(), TrainError> {
    use plotters::prelude::*;
    let err = |e: String| TrainError::Plot { path: path.display().to_string(), message: e };
    let text = register_font();
    let root = BitMapBackend::new(path, (900, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let (top, rest) = root.split_vertically(310);
    let mut areas = vec![top];
    areas.extend(rest.split_evenly((3, 1)));
    let x_max = rows.last().map(|r| r.steps as f64).unwrap_or(1.0).max(1.0);
    let series = |f: &dyn Fn(&EpochMetrics) -> f64| -> Vec<(f64, f64)> {
        rows.iter().filter_map(|r| Some(f(r)).filter(|v| v.is_finite()).map(|y| (r.steps as f64, y))).collect()
    };
    // y range of a series with 5 % padding (a flat or empty one gets +-1).
    let span = |pts: &[(f64, f64)], floor: Option<f64>| {
        let (lo, hi) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
        let (lo, hi) = if lo.is_finite() && hi > lo { (lo, hi) } else { (lo.min(0.0) - 1.0, hi.max(0.0) + 1.0) };
        let pad = 0.05 * (hi - lo);
        (floor.map_or(lo - pad, |f| f.min(lo - pad).max(f)), hi + pad)
    };
    let ret = series(&|r| r.episode_return);
    let hits = series(&|r| r.hits as f64);
    // Explained variance far below 0 (early epochs) is drawn at -1.
    let ev: Vec<(f64, f64)> = series(&|r| r.explained_variance).into_iter().map(|(x, y)| (x, y.max(-1.0))).collect();
    let success = series(&|r| r.success_rate);
    let ev_lo = ev.iter().map(|p| p.1).fold(0.0f64, f64::min);
    type Panel<'a> = (Vec<(f64, f64)>, (f64, f64), &'a str, Option<f64>);
    let panels: [Panel; 4] = [
        (ret.clone(), span(&ret, None), "episode return", None),
        (hits.clone(), (0.0, span(&hits, Some(0.0)).1.max(1.0)), "hits per epoch", None),
        (ev, (ev_lo.min(-0.05) - 0.05, 1.05), "explained variance", Some(ev_threshold)),
        (success, (0.0, 1.05), "success rate", None),
    ];
    for (area, (pts, (y0, y1), label, line)) in areas.iter().zip(panels) {
        let mut b = ChartBuilder::on(area);
        b.margin(12);
        if text {
            b.x_label_area_size(35).y_label_area_size(60);
            if label == "episode return" {
                b.caption(title, ("sans-serif", 20));
            }
        }
        let mut chart = b.build_cartesian_2d(0.0..x_max, y0..y1).map_err(|e| err(e.to_string()))?;
        if text {
            chart.configure_mesh().x_desc("environment steps").y_desc(label).draw().map_err(|e| err(e.to_string()))?;
        }
        if let Some(y) = line {
            let dashes = (0..40).map(|k| {
                let x0 = x_max * k as f64 / 40.0;
                PathElement::new(vec![(x0, y), (x0 + x_max / 80.0, y)], RED.stroke_width(1))
            });
            chart.draw_series(dashes).map_err(|e| err(e.to_string()))?;
        }
        chart.draw_series(LineSeries::new(pts, BLUE.stroke_width(2))).map_err(|e| err(e.to_string()))?;
    }
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(())
}
