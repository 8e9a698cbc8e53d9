//! The residual-control wrapper: a task (turtle, blimp) plus a base controller
//! plus the mixer make one [`Env`] in the paper's sense.
//!
//! Per step t the agent sees s_t = (task observation, u_t, q_t) and answers
//! a_t; the wrapper mixes a_t with the same u_t and q_t it showed, hands the
//! mixed command to the task, then queries the base controller for u_{t+1}
//! on the new errors and draws q_{t+1}. With
//! [`MixedEnv::set_observe_previous_command`] the observation after step t
//! shows u_t and q_t instead, the ones the step was mixed with, as the
//! authors' code did (PNE:722-749): the agent is mixed with u and q it has
//! not seen.

use super::api::{check_action, BoxSpace, Env, EnvError, Event, Observation, RewardTerm, StepInfo, StepResult};
use super::mixer::{mix, QDistribution, QMode};
use super::BaseController;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What the wrapper hands a task for one control step.
#[derive(Debug, Clone)]
pub struct MixedStep<'a> {
    /// The agent action a, clamped to [-1, 1].
    pub action: &'a [f64],
    /// The base command u.
    pub base_command: &'a [f64],
    pub q: f64,
    /// clip((1 - q) a + q u, -1, 1).
    pub mixed: &'a [f64],
}

/// A task's answer to one control step.
#[derive(Debug, Clone, Default)]
pub struct TaskOutcome {
    pub reward_terms: Vec<RewardTerm>,
    pub events: Vec<Event>,
    pub terminated: bool,
    pub truncated: bool,
    /// The active goal/waypoint changed: the base controller is reset.
    pub goal_changed: bool,
}

/// A navigation task seen through normalised commands in [-1, 1].
pub trait ResidualTask: Send {
    fn name(&self) -> &'static str;
    /// Number of command channels (turtle 2, blimp 4).
    fn command_dim(&self) -> usize;
    /// Bounds of the task part of the observation.
    fn task_observation_space(&self) -> BoxSpace;
    /// New episode; all randomness of the task derives from `seed`.
    fn reset(&mut self, seed: u64) -> Result<(), EnvError>;
    /// Raw error vector for the base controller (layouts in `env`).
    fn errors(&self) -> Vec<f64>;
    /// Task part of the observation (scaled, with observation noise).
    fn observe(&mut self) -> Vec<f64>;
    /// Applies one mixed command and advances the task by one control step.
    fn advance(&mut self, step: &MixedStep<'_>) -> Result<TaskOutcome, EnvError>;
    /// Fills pose, goal, time, applied command etc. into `info`.
    fn describe(&self, info: &mut StepInfo);
}

/// The residual RL environment: observation = task observation ++ u ++ [q],
/// action = the agent's a in [-1, 1]^command_dim.
pub struct MixedEnv<T: ResidualTask> {
    task: T,
    base: Box<dyn BaseController>,
    q_dist: QDistribution,
    q_mode: QMode,
    q_rng: ChaCha8Rng,
    u: Vec<f64>,
    q: f64,
    step: u64,
    ready: bool,
    /// Observe the u and q of the step just taken (see the module doc).
    observe_previous: bool,
    /// The u and q the last step was mixed with (shown when `observe_previous`).
    previous: Option<(Vec<f64>, f64)>,
}

/// Stream of the q sampler inside a seed, separate from the task's streams so
/// that the same seed gives the same waypoints/noise for every q setting.
const Q_STREAM: u64 = 0x71;

impl<T: ResidualTask> MixedEnv<T> {
    pub fn new(task: T, base: Box<dyn BaseController>, q_dist: QDistribution, q_mode: QMode) -> Self {
        let n = task.command_dim();
        Self {
            task,
            base,
            q_dist,
            q_mode,
            q_rng: ChaCha8Rng::seed_from_u64(0),
            u: vec![0.0; n],
            q: 0.0,
            step: 0,
            ready: false,
            observe_previous: false,
            previous: None,
        }
    }

    /// Shows the agent the u and q of the step just taken rather than those
    /// its next action is mixed with (the authors' one-step-old u and q).
    pub fn set_observe_previous_command(&mut self, on: bool) {
        self.observe_previous = on;
    }

    pub fn task(&self) -> &T {
        &self.task
    }
    pub fn task_mut(&mut self) -> &mut T {
        &mut self.task
    }
    pub fn base_controller_name(&self) -> &str {
        self.base.name()
    }
    pub fn q_distribution(&self) -> QDistribution {
        self.q_dist
    }
    /// The base command u the agent currently observes.
    pub fn current_base_command(&self) -> &[f64] {
        &self.u
    }
    /// The q the agent currently observes.
    pub fn current_q(&self) -> f64 {
        self.q
    }

    fn query_base(&mut self) -> Result<(), EnvError> {
        let errors = self.task.errors();
        let u = self.base.command(&errors);
        let n = self.task.command_dim();
        if u.len() != n {
            return Err(EnvError::BaseCommandShape { name: self.base.name().to_string(), expected: n, got: u.len() });
        }
        if let Some((index, &value)) = u.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(EnvError::NonFiniteBaseCommand { name: self.base.name().to_string(), index, value });
        }
        // The trait promises [-1, 1]; clipping guards against rounding.
        self.u = u.into_iter().map(|v| v.clamp(-1.0, 1.0)).collect();
        Ok(())
    }

    fn observation(&mut self) -> Observation {
        let mut obs = self.task.observe();
        match (&self.previous, self.observe_previous) {
            (Some((u, q)), true) => {
                obs.extend_from_slice(u);
                obs.push(*q);
            }
            _ => {
                obs.extend_from_slice(&self.u);
                obs.push(self.q);
            }
        }
        obs
    }
}

impl<T: ResidualTask> Env for MixedEnv<T> {
    fn observation_space(&self) -> BoxSpace {
        let n = self.task.command_dim();
        self.task
            .task_observation_space()
            .concat(&BoxSpace::uniform(n, -1.0, 1.0))
            .concat(&BoxSpace::uniform(1, 0.0, 1.0))
    }

    fn action_space(&self) -> BoxSpace {
        BoxSpace::uniform(self.task.command_dim(), -1.0, 1.0)
    }

    fn reset(&mut self, seed: u64) -> Result<Observation, EnvError> {
        self.ready = false;
        self.task.reset(seed)?;
        self.base.reset();
        self.q_rng = ChaCha8Rng::seed_from_u64(seed);
        self.q_rng.set_stream(Q_STREAM);
        self.q = self.q_dist.sample(&mut self.q_rng);
        self.query_base()?;
        self.step = 0;
        self.ready = true;
        self.previous = None;
        Ok(self.observation())
    }

    fn step(&mut self, action: &[f64]) -> Result<StepResult, EnvError> {
        if !self.ready {
            return Err(EnvError::NeedsReset);
        }
        check_action(action, self.task.command_dim())?;
        // The agent's action space is [-1, 1]: a Gaussian sample beyond it is
        // clamped before mixing and before the task's Delta rules (as the
        // original code did); `info.action` keeps the raw sample, whose
        // log-probability the trainer needs.
        let clamped: Vec<f64> = action.iter().map(|a| a.clamp(-1.0, 1.0)).collect();
        let mixed = mix(&clamped, &self.u, self.q);
        let outcome =
            self.task.advance(&MixedStep { action: &clamped, base_command: &self.u, q: self.q, mixed: &mixed })?;
        self.step += 1;

        let mut info = StepInfo {
            step: self.step,
            action: action.to_vec(),
            base_command: self.u.clone(),
            q: self.q,
            mixed_command: mixed,
            reward_terms: outcome.reward_terms,
            events: outcome.events,
            ..StepInfo::default()
        };
        self.task.describe(&mut info);
        let reward = info.reward();

        let done = outcome.terminated || outcome.truncated;
        if self.observe_previous {
            self.previous = Some((self.u.clone(), self.q));
        }
        if done {
            self.ready = false;
        } else {
            if outcome.goal_changed {
                self.base.reset();
            }
            if self.q_mode == QMode::PerStep {
                self.q = self.q_dist.sample(&mut self.q_rng);
            }
            self.query_base()?;
        }
        // After the last step the observation still carries the last u and q
        // (there is no next action to mix them with).
        let observation = self.observation();
        Ok(StepResult { observation, reward, terminated: outcome.terminated, truncated: outcome.truncated, info })
    }
}
