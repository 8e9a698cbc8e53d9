//! `blimpsim fly`: one test episode of a controller, with its summary.

use super::controllers::{base_controller, ControllerKind, EnvKind};
use crate::env::api::{Env, EnvError, Event, StepResult};
use crate::env::blimp::{
    blimp_nav_env, wind_from_speed_direction, BlimpNavConfig, BuoyancySetting, Trajectory, WindSetting,
};
use crate::env::metrics::{run_outcome, MeasuredWindow, RunEnd, WindowedMetrics};
use crate::env::mixer::{QDistribution, QMode};
use crate::env::turtle::{turtle_env, TurtleConfig, TurtleTestAccumulator};
use crate::env::waypoints::TrainingWaypointConfig;
use crate::mujoco::Model;
use crate::physics::{Blimp, BlimpConfig};
use std::sync::Arc;

mod options;
mod report;

pub use options::{FlyError, FlyOptions, Protocol, TrajectoryKind, PAPER_APPLIED_THRUST_MAX};
pub use report::FlyReport;

/// What a run loop hands its observer for each step.
pub struct FlyStep<'a> {
    /// The observation the agent acted on.
    pub observation: &'a [f64],
    pub result: &'a StepResult,
    /// The episode's waypoint list (blimp), indexed by `info.goal_index`.
    pub waypoints: Option<&'a [[f64; 3]]>,
}

/// The bundled policy of a controller: models/policies/{env}-{controller}
/// (pure agent: {env}-ppo), and for the blimp the one trained on the plant
/// flown: models/policies/{plant}-blimp-{controller}.
pub fn default_policy_name(env: EnvKind, controller: ControllerKind, plant: &str) -> String {
    let agent = match controller {
        ControllerKind::None => format!("{}-ppo", env.as_str()),
        c => format!("{}-{}", env.as_str(), c.as_str()),
    };
    match env {
        EnvKind::Blimp => format!("{plant}-{agent}"),
        EnvKind::Turtle => agent,
    }
}

/// The agent of a PPO controller (None for a base controller alone),
/// checked against the run's environment and base controller.
pub fn policy_agent(opts: &FlyOptions) -> Result<Option<crate::policy::PolicyAgent>, FlyError> {
    if !opts.controller.needs_policy() {
        return Ok(None);
    }
    let dir = match &opts.policy {
        Some(dir) => dir.clone(),
        None => {
            let plant = if opts.env == EnvKind::Blimp { opts.plant_name()? } else { String::new() };
            let dir = crate::policy::default_policy_dir(&default_policy_name(opts.env, opts.controller, &plant));
            if !dir.is_dir() {
                return Err(FlyError::NoBundledPolicy { plant, controller: opts.controller.as_str().into(), dir });
            }
            dir
        }
    };
    let agent = crate::policy::load_agent(&dir).map_err(|source| FlyError::Policy { path: dir.clone(), source })?;
    let run = &agent.policy().run;
    let base = match opts.controller {
        ControllerKind::HinfPpo => "hinf",
        ControllerKind::PidPpo => "pid",
        _ => "none",
    };
    if run.env != opts.env.as_str() || run.base != base {
        return Err(FlyError::PolicyMismatch {
            path: dir.clone(),
            env: run.env.clone(),
            base: run.base.clone(),
            wanted_env: opts.env.to_string(),
            wanted: opts.controller.as_str().to_string(),
        });
    }
    Ok(Some(agent))
}

/// Flies one test episode; `on_step` sees every step (logging, progress).
pub fn fly(opts: &FlyOptions, on_step: &mut dyn FnMut(&FlyStep<'_>)) -> Result<FlyReport, FlyError> {
    opts.validate()?;
    match opts.env {
        EnvKind::Blimp => fly_blimp(opts, on_step),
        EnvKind::Turtle => fly_turtle(opts, on_step),
    }
}

/// Steps until the episode ends with the agent's action, or the zero action
/// without one (with q = 1 the base controller flies alone). `waypoints`
/// reads the episode's list after the reset.
fn drive<E: Env>(
    env: &mut E,
    seed: u64,
    mut agent: Option<crate::policy::PolicyAgent>,
    waypoints: impl Fn(&E) -> Option<Vec<[f64; 3]>>,
    on_step: &mut dyn FnMut(&FlyStep<'_>),
) -> Result<(), EnvError> {
    let mut observation = env.reset(seed)?;
    let list = waypoints(env);
    let zero = vec![0.0; env.action_space().dim()];
    if let Some(a) = &agent {
        if a.policy().obs_dim() != observation.len() || a.policy().act_dim() != zero.len() {
            return Err(EnvError::Config(format!(
                "the policy takes {} observations and gives {} actions; this environment has {} and {}",
                a.policy().obs_dim(),
                a.policy().act_dim(),
                observation.len(),
                zero.len()
            )));
        }
    }
    loop {
        let action = match agent.as_mut() {
            Some(a) => a.act(&observation),
            None => zero.clone(),
        };
        let result = env.step(&action)?;
        on_step(&FlyStep { observation: &observation, result: &result, waypoints: list.as_deref() });
        if result.done() {
            return Ok(());
        }
        observation = result.observation;
    }
}

pub fn blimp_nav_config(opts: &FlyOptions) -> BlimpNavConfig {
    let mut cfg = match opts.trajectory {
        TrajectoryKind::Coil => BlimpNavConfig::coil_test(),
        TrajectoryKind::Random => {
            let training = BlimpNavConfig::training();
            BlimpNavConfig {
                trajectory: Trajectory::Random(TrainingWaypointConfig::default()),
                episode_steps: opts.steps.or(training.episode_steps),
                ..training
            }
        }
    };
    cfg.wind = match (opts.wind_mps > 0.0, opts.protocol) {
        (false, _) => WindSetting::Calm,
        (true, Protocol::Paper) => WindSetting::Random {
            max_horizontal_mps: opts.wind_mps,
            max_vertical_mps: opts.wind_mps / 10.0,
            turbulence: opts.turbulence,
        },
        (true, Protocol::Strict) => WindSetting::Fixed {
            mean_mps: wind_from_speed_direction(opts.wind_mps, opts.wind_dir_deg),
            turbulence: opts.turbulence,
        },
    };
    if opts.protocol == Protocol::Paper {
        cfg.applied_thrust_max = Some(PAPER_APPLIED_THRUST_MAX);
    }
    cfg.buoyancy = BuoyancySetting::Fixed { level: opts.buoyancy };
    cfg.buoyancy_rule = opts.buoyancy_rule();
    if let Some((position_m, yaw_rad)) = opts.start_pose {
        cfg.start_position_m = position_m;
        cfg.start_yaw_rad = yaw_rad;
    }
    cfg
}

/// The applied-thrust cap of the paper protocol on a plant: the test's
/// |delta| <= 0.4, unless the model declares how the authors' test acted on
/// it (`<numeric name="paper_thrust_max">`, 1 = no cap): the gazebo plant
/// declares none, identified against the authors' logged flights
/// (docs/physics.md, "The gazebo plant").
pub fn paper_thrust_cap(model: &Model) -> Result<Option<f64>, FlyError> {
    let Ok(v) = model.numeric("paper_thrust_max") else { return Ok(Some(PAPER_APPLIED_THRUST_MAX)) };
    match v {
        [x] if x.is_finite() && *x > 0.0 && *x <= 1.0 => Ok((*x < 1.0).then_some(*x)),
        other => Err(FlyError::Option(format!(
            "model {}: numeric 'paper_thrust_max' must be one value in (0, 1], is {other:?}",
            model.source().display()
        ))),
    }
}

/// Figures of a flown path: mean horizontal ground speed and the altitude
/// range.
#[derive(Debug, Clone)]
pub struct PathFigures {
    speed_sum_mps: f64,
    samples: u64,
    pub altitude_min_m: f64,
    pub altitude_max_m: f64,
}

impl Default for PathFigures {
    fn default() -> Self {
        Self { speed_sum_mps: 0.0, samples: 0, altitude_min_m: f64::INFINITY, altitude_max_m: f64::NEG_INFINITY }
    }
}

impl PathFigures {
    pub fn add(&mut self, position_m: [f64; 3], velocity_world_mps: [f64; 3]) {
        self.speed_sum_mps += velocity_world_mps[0].hypot(velocity_world_mps[1]);
        self.samples += 1;
        self.altitude_min_m = self.altitude_min_m.min(position_m[2]);
        self.altitude_max_m = self.altitude_max_m.max(position_m[2]);
    }
    pub fn mean_ground_speed_mps(&self) -> f64 {
        self.speed_sum_mps / self.samples.max(1) as f64
    }
}

/// The run's end from its terminal event (the last one wins; a run has at
/// most one), [`RunEnd::StepLimit`] while there is none.
fn note_end(end: &mut RunEnd, events: &[Event]) {
    for e in events {
        match e {
            Event::Success => *end = RunEnd::Success,
            Event::Failure { reason } => *end = RunEnd::Failure(reason.to_string()),
            _ => {}
        }
    }
}

fn fly_blimp(opts: &FlyOptions, on_step: &mut dyn FnMut(&FlyStep<'_>)) -> Result<FlyReport, FlyError> {
    let model = Arc::new(Model::from_xml_path(&opts.model)?);
    let plant = crate::physics::terms::plant_name(&model);
    let mut cfg = blimp_nav_config(opts);
    if opts.protocol == Protocol::Paper {
        cfg.applied_thrust_max = paper_thrust_cap(&model)?;
    }
    let mut blimp = Blimp::new(
        model,
        &BlimpConfig { buoyancy_level: opts.buoyancy, buoyancy_rule: cfg.buoyancy_rule, ..Default::default() },
    )?;
    // The net vertical force the condition applies at the start (the
    // episode's reset puts the blimp there again).
    blimp.reset(cfg.start_position_m, cfg.start_yaw_rad, 0)?;
    let net_vertical_force_n = blimp.lift_n() - blimp.weight_n();
    let base = base_controller(opts.env, opts.controller)?;
    let mut env = blimp_nav_env(cfg, blimp, base, QDistribution::Const(opts.q()), QMode::PerEpisode)?;
    let agent = policy_agent(opts)?;
    // An agent trained on one-step-old u and q sees them so here too.
    env.set_observe_previous_command(agent.as_ref().is_some_and(|a| a.policy().observes_previous_command()));
    // Random waypoints: the same window as the coil (env::metrics).
    let window = MeasuredWindow::for_env(crate::env::EnvKind::Blimp);
    let mut metrics = WindowedMetrics::new(crate::env::EnvKind::Blimp, window);
    let mut hits = 0;
    let mut end = RunEnd::StepLimit;
    let mut sim_time_s = 0.0;
    let mut path = PathFigures::default();
    drive(&mut env, opts.seed, agent, |e| Some(e.task().waypoints().to_vec()), &mut |step| {
        let r = step.result;
        let hit = r.info.events.iter().any(|e| matches!(e, Event::WaypointHit { .. }));
        metrics.add(r.info.distance_m, &r.info.mixed_command, hit);
        hits += usize::from(hit);
        sim_time_s = r.info.time_s;
        path.add(r.info.pose.position_m, r.info.velocity_world_mps);
        note_end(&mut end, &r.info.events);
        on_step(step);
    })?;
    // The coil measures its own window (it stops at the run's end); random
    // waypoints measure every step flown.
    let (m, sim_time_s) = match env.task().coil_report() {
        Some(coil) => (coil.metrics, coil.sim_time_s),
        None => (metrics.metrics(), sim_time_s),
    };
    let outcome = run_outcome(&end, window, hits, &m);
    Ok(FlyReport {
        env: "blimp".into(),
        plant: Some(plant),
        net_vertical_force_n: Some(net_vertical_force_n),
        controller: opts.controller.as_str().into(),
        q: opts.q(),
        wind_mps: opts.wind_mps,
        buoyancy: opts.buoyancy,
        seed: opts.seed,
        success: outcome.is_ok(),
        fail_reason: outcome.err(),
        hits: Some(hits),
        goals: None,
        goals_of: None,
        t_steps: m.t_steps,
        l_m: m.measured_l_m(),
        e: m.measured_energy(),
        sim_time_s,
        protocol: Some(opts.protocol),
        wind_mean_mps: Some(env.task().conditions().wind_mean_mps),
        mean_ground_speed_mps: Some(path.mean_ground_speed_mps()),
        altitude_min_m: Some(path.altitude_min_m),
        altitude_max_m: Some(path.altitude_max_m),
        waypoints: Some(env.task().waypoints().to_vec()),
    })
}

fn fly_turtle(opts: &FlyOptions, on_step: &mut dyn FnMut(&FlyStep<'_>)) -> Result<FlyReport, FlyError> {
    let base = base_controller(opts.env, opts.controller)?;
    let cfg = TurtleConfig::testing();
    let goals_of = cfg.goals_per_episode.unwrap_or(0);
    let mut env = turtle_env(cfg, base, QDistribution::Const(opts.q()), QMode::PerEpisode)?;
    let agent = policy_agent(opts)?;
    env.set_observe_previous_command(agent.as_ref().is_some_and(|a| a.policy().observes_previous_command()));
    let mut acc = TurtleTestAccumulator::default();
    let mut end = RunEnd::StepLimit;
    let mut sim_time_s = 0.0;
    drive(&mut env, opts.seed, agent, |_| None, &mut |step| {
        let r = step.result;
        acc.record(&r.info);
        note_end(&mut end, &r.info.events);
        sim_time_s = r.info.time_s;
        on_step(step);
    })?;
    let s = acc.summary();
    let m = acc.metrics();
    let outcome = run_outcome(&end, MeasuredWindow::TURTLE, s.goals_reached, &m);
    Ok(FlyReport {
        env: "turtle".into(),
        plant: None,
        net_vertical_force_n: None,
        controller: opts.controller.as_str().into(),
        q: opts.q(),
        wind_mps: 0.0,
        buoyancy: 1.0,
        seed: opts.seed,
        success: outcome.is_ok(),
        fail_reason: outcome.err(),
        hits: None,
        goals: Some(s.goals_reached),
        goals_of: Some(goals_of),
        t_steps: m.t_steps,
        l_m: m.measured_l_m(),
        e: m.measured_energy(),
        sim_time_s,
        protocol: None,
        wind_mean_mps: None,
        mean_ground_speed_mps: None,
        altitude_min_m: None,
        altitude_max_m: None,
        waypoints: None,
    })
}
