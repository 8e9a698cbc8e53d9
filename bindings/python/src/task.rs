//! The environment behind every Python env: the blimp or turtle residual
//! env of `blimpsim::env`, built as `fly` (coil, turtle test) or `train`
//! (waypoints, turtle training) builds it, plus the tally of an episode
//! that gives its `fly --json` figures when it ends.
//!
//! [`TaskEnv`] is an [`Env`], so the vector env runs it inside
//! `blimpsim::env::VecEnv` unchanged (same threads, same seeds). The
//! vector auto-resets an env inside `step`, so a finished episode's
//! summary is left in a shared slot that the binding reads after the step.

use crate::spec::{Spec, Task};
use blimpsim::env::api::{BoxSpace, Env, EnvError, Event, Observation, StepInfo, StepResult};
use blimpsim::env::blimp::{blimp_nav_env, BlimpNavEnv};
use blimpsim::env::metrics::WindowedMetrics;
use blimpsim::env::turtle::{turtle_env, TurtleEnv, TurtleTestAccumulator};
use blimpsim::env::EnvKind;
use blimpsim::eval::controllers::base_controller;
use blimpsim::eval::fly::{paper_thrust_cap, Protocol};
use blimpsim::mujoco::Model;
use blimpsim::physics::{Blimp, BlimpConfig};
use std::sync::{Arc, Mutex};

pub enum Inner {
    Blimp(Box<BlimpNavEnv<Blimp>>),
    Turtle(Box<TurtleEnv>),
}

/// An episode's figures, named as `blimpsim fly --json` names them.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    pub success: bool,
    pub fail_reason: Option<String>,
    /// Blimp: waypoint hits.
    pub hits: Option<usize>,
    /// Turtle: goals reached of `goals_of` (test: 100).
    pub goals: Option<usize>,
    pub goals_of: Option<usize>,
    pub t_steps: u64,
    /// None when the measured window is empty (fly's null).
    pub l_m: Option<f64>,
    pub e: Option<f64>,
    pub sim_time_s: f64,
    pub steps: u64,
    pub episode_return: f64,
}

/// What an episode has done so far (the `fly` loop's counters).
#[derive(Debug, Clone)]
struct Tally {
    metrics: WindowedMetrics,
    turtle: TurtleTestAccumulator,
    hits: usize,
    failure: Option<String>,
    sim_time_s: f64,
    steps: u64,
    episode_return: f64,
}

impl Tally {
    fn new(kind: EnvKind) -> Self {
        Tally {
            metrics: WindowedMetrics::for_env(kind),
            turtle: TurtleTestAccumulator::default(),
            hits: 0,
            failure: None,
            sim_time_s: 0.0,
            steps: 0,
            episode_return: 0.0,
        }
    }

    fn add(&mut self, kind: EnvKind, info: &StepInfo, reward: f64) {
        self.steps += 1;
        self.sim_time_s = info.time_s;
        self.episode_return += reward;
        match kind {
            EnvKind::Blimp => {
                let hit = info.events.iter().any(|e| matches!(e, Event::WaypointHit { .. }));
                self.metrics.add(info.distance_m, &info.mixed_command, hit);
            }
            EnvKind::Turtle => self.turtle.record(info),
        }
        for e in &info.events {
            match e {
                Event::WaypointHit { .. } | Event::GoalReached { .. } => self.hits += 1,
                Event::Failure { reason } => self.failure = Some(reason.to_string()),
                _ => {}
            }
        }
    }
}

pub type SummarySlot = Arc<Mutex<Option<Summary>>>;

pub struct TaskEnv {
    spec: Arc<Spec>,
    inner: Inner,
    /// The plant the blimp's model declares (`physical`, `gazebo`, `custom`).
    plant: Option<String>,
    tally: Tally,
    /// Where a finished episode's summary goes (read by the vector env).
    slot: Option<SummarySlot>,
    last_summary: Option<Summary>,
}

impl TaskEnv {
    /// Builds the env of `spec`; `model` is shared by the envs of a vector.
    pub fn new(spec: Arc<Spec>, model: Option<&Arc<Model>>) -> Result<TaskEnv, EnvError> {
        let kind = spec.task.env_kind();
        let base = base_controller(kind, spec.controller).map_err(|e| EnvError::Config(crate::errors::chain(&e)))?;
        let mut plant = None;
        let inner = match spec.task {
            Task::Coil | Task::Waypoints => {
                let model = match model {
                    Some(m) => Arc::clone(m),
                    None => Arc::new(load_model(&spec)?),
                };
                plant = Some(blimpsim::physics::terms::plant_name(&model));
                let config_error = |m: String| EnvError::Config(format!("plant {:?}: {m}", spec.plant));
                // As `fly` builds its blimp (eval::fly::fly_blimp): the
                // paper protocol's thrust cap is the model's, the buoyancy
                // level means what the protocol says.
                let mut cfg = spec.blimp_config();
                if spec.protocol == Protocol::Paper {
                    cfg.applied_thrust_max =
                        paper_thrust_cap(&model).map_err(|e| config_error(crate::errors::chain(&e)))?;
                }
                let physics = BlimpConfig {
                    buoyancy_level: spec.buoyancy,
                    buoyancy_rule: cfg.buoyancy_rule,
                    ..Default::default()
                };
                let blimp = Blimp::new(model, &physics).map_err(|e| config_error(crate::errors::chain(&e)))?;
                let mut env = blimp_nav_env(cfg, blimp, base, spec.q, spec.q_mode)?;
                env.set_observe_previous_command(spec.observe_previous_command);
                Inner::Blimp(Box::new(env))
            }
            Task::Turtle => Inner::Turtle(Box::new(turtle_env(spec.turtle_config(), base, spec.q, spec.q_mode)?)),
        };
        Ok(TaskEnv { tally: Tally::new(kind), spec, inner, plant, slot: None, last_summary: None })
    }

    pub fn with_slot(mut self, slot: SummarySlot) -> Self {
        self.slot = Some(slot);
        self
    }

    pub fn spec(&self) -> &Spec {
        &self.spec
    }
    pub fn inner(&self) -> &Inner {
        &self.inner
    }
    pub fn plant(&self) -> Option<&str> {
        self.plant.as_deref()
    }

    /// The summary of the episode that ended last (None until one ends).
    pub fn last_summary(&self) -> Option<&Summary> {
        self.last_summary.as_ref()
    }

    /// Waypoint hits / goals reached in this episode so far.
    pub fn hits(&self) -> usize {
        self.tally.hits
    }

    /// The blimp's waypoint list of this episode.
    pub fn waypoints(&self) -> Option<Vec<[f64; 3]>> {
        match &self.inner {
            Inner::Blimp(e) => Some(e.task().waypoints().to_vec()),
            Inner::Turtle(_) => None,
        }
    }

    /// The q the agent observes now.
    pub fn current_q(&self) -> f64 {
        match &self.inner {
            Inner::Blimp(e) => e.current_q(),
            Inner::Turtle(e) => e.current_q(),
        }
    }

    fn summary(&self) -> Summary {
        let t = &self.tally;
        let from_tally = |success: bool, fail_reason: Option<String>, m: blimpsim::env::RunMetrics| Summary {
            success,
            fail_reason,
            hits: Some(t.hits),
            goals: None,
            goals_of: None,
            t_steps: m.t_steps,
            l_m: m.measured_l_m(),
            e: m.measured_energy(),
            sim_time_s: t.sim_time_s,
            steps: t.steps,
            episode_return: t.episode_return,
        };
        match &self.inner {
            // Exactly what `fly` reports (eval::fly::fly_blimp).
            Inner::Blimp(env) => match env.task().coil_report() {
                Some(coil) => Summary {
                    success: coil.success,
                    fail_reason: coil.fail_reason,
                    hits: Some(coil.hits),
                    t_steps: coil.metrics.t_steps,
                    l_m: coil.metrics.measured_l_m(),
                    e: coil.metrics.measured_energy(),
                    sim_time_s: coil.sim_time_s,
                    ..from_tally(false, None, Default::default())
                },
                None => {
                    // fly's one outcome rule (env::metrics::run_outcome).
                    use blimpsim::env::metrics::{run_outcome, MeasuredWindow, RunEnd};
                    let m = t.metrics.metrics();
                    let end = t.failure.clone().map_or(RunEnd::StepLimit, RunEnd::Failure);
                    let window = MeasuredWindow::for_env(blimpsim::env::EnvKind::Blimp);
                    match run_outcome(&end, window, t.hits, &m) {
                        Ok(()) => from_tally(true, None, m),
                        Err(reason) => from_tally(false, Some(reason), m),
                    }
                }
            },
            Inner::Turtle(env) => {
                let s = t.turtle.summary();
                let goals_of = env.task().config().goals_per_episode;
                let (success, fail_reason) = match goals_of {
                    // The test: fly's rule.
                    Some(of) => (
                        s.goals_reached == of,
                        (s.goals_reached != of)
                            .then(|| format!("{} of {of} goals not reached in time", of - s.goals_reached)),
                    ),
                    // Training: the episode reached a goal and nothing failed.
                    None => match &t.failure {
                        Some(f) => (false, Some(f.clone())),
                        None if s.goals_reached > 0 => (true, None),
                        None => (false, Some("no goal reached".into())),
                    },
                };
                Summary {
                    success,
                    fail_reason,
                    hits: None,
                    goals: Some(s.goals_reached),
                    goals_of,
                    t_steps: s.t_steps,
                    // As fly's turtle report: no value over no measured step.
                    l_m: (s.t_steps > 0).then_some(s.mean_distance_m),
                    e: (s.t_steps > 0).then_some(s.energy),
                    sim_time_s: t.sim_time_s,
                    steps: t.steps,
                    episode_return: t.episode_return,
                }
            }
        }
    }
}

pub fn load_model(spec: &Spec) -> Result<Model, EnvError> {
    Model::from_xml_path(&spec.model)
        .map_err(|e| EnvError::Config(format!("plant {:?}: {}", spec.plant, crate::errors::chain(&e))))
}

impl Env for TaskEnv {
    fn observation_space(&self) -> BoxSpace {
        match &self.inner {
            Inner::Blimp(e) => e.observation_space(),
            Inner::Turtle(e) => e.observation_space(),
        }
    }

    fn action_space(&self) -> BoxSpace {
        match &self.inner {
            Inner::Blimp(e) => e.action_space(),
            Inner::Turtle(e) => e.action_space(),
        }
    }

    fn reset(&mut self, seed: u64) -> Result<Observation, EnvError> {
        self.tally = Tally::new(self.spec.task.env_kind());
        match &mut self.inner {
            Inner::Blimp(e) => e.reset(seed),
            Inner::Turtle(e) => e.reset(seed),
        }
    }

    fn step(&mut self, action: &[f64]) -> Result<StepResult, EnvError> {
        let r = match &mut self.inner {
            Inner::Blimp(e) => e.step(action)?,
            Inner::Turtle(e) => e.step(action)?,
        };
        self.tally.add(self.spec.task.env_kind(), &r.info, r.reward);
        if r.done() {
            let s = self.summary();
            if let Some(slot) = &self.slot {
                *slot.lock().unwrap_or_else(|p| p.into_inner()) = Some(s.clone());
            }
            self.last_summary = Some(s);
        }
        Ok(r)
    }
}

impl TaskEnv {
    /// The env without the episode tally (what `train` and `fly` step).
    pub fn into_plain(self) -> Box<dyn Env> {
        match self.inner {
            Inner::Blimp(e) => e,
            Inner::Turtle(e) => e,
        }
    }
}
