//! TurtleSim: the paper's kinematic turtle (a unicycle on an 11.1 m square
//! arena, 100 Hz) navigating to random goals.
//!
//! - Observation (task part): s_theta = theta / pi and s_l = (2 l - sqrt2 A) /
//!   (sqrt2 A), both in [-1, 1] (A the arena side; the arena diagonal maps to
//!   1). The paper writes [0, 1]; the original code scaled to [-1, 1] as the
//!   blimp does, which we follow. The full observation of
//!   [`TurtleEnv`] is (s_theta, s_l, u_v, u_omega, q).
//! - Actions: normalised (a_v, a_omega) mapped by [`super::turtle_actions`]
//!   to v = (a_v + 1) 5 m/s and omega = 20 a_omega rad/s.
//! - Reward: r = 500 [l <= 0.1 m] + 0.1 (-l), l measured after the step.
//!   On success a new goal is drawn and the episode goes on (the paper's
//!   "resets itself"); the turtle keeps its pose and the disturbance state.
//! - Disturbance: the random walk delta_t = clamp(delta_{t-1} + n, +-bound),
//!   n ~ N(0, I), is added to the mixed command **in physical units** (m/s
//!   and rad/s), then v and omega are clamped to [0, 10] and [-20, 20]. This
//!   is where the original code adds it; in normalised units a +-5 walk
//!   would saturate every command and leave nothing for a controller to do.
//!   Bound 1 in training, 5 in testing.
//! - Energy: E = 0.25 mean|v_mix| + 0.75 mean|omega_mix| over the episode, with
//!   the mixed command before the disturbance in physical units; this is how
//!   the paper's table reports it (E = 0.25 * 5.58 + 0.75 * 4.72 = 4.93).

use super::api::{wrap_angle, BoxSpace, EnvError, Event, FailureReason, Pose, RewardTerm, StepInfo};
use super::metrics::WindowedMetrics;
use super::mixer::{QDistribution, QMode};
use super::residual::{MixedEnv, MixedStep, ResidualTask, TaskOutcome};
use super::{turtle_actions, turtle_errors, BaseController, EnvKind};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, SQRT_2};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TurtleConfig {
    /// Side of the square arena [0, A] x [0, A], m.
    pub arena_m: f64,
    /// Control and integration step (100 Hz), s.
    pub dt_s: f64,
    /// Goal reached when the distance is <= this, m.
    pub success_radius_m: f64,
    pub w_success: f64,
    pub w_track: f64,
    /// Truncate the episode after this many steps (training: 2000).
    pub episode_steps: Option<u64>,
    /// Random-walk disturbance bound in m/s and rad/s (0 disables it).
    pub disturbance_bound: f64,
    /// Standard deviation of the random-walk increment per step.
    pub disturbance_step_std: f64,
    /// Testing: a goal not reached within this many steps is replaced.
    pub goal_timeout_steps: Option<u64>,
    /// Testing: end the episode after this many goals (reached or timed out).
    pub goals_per_episode: Option<usize>,
    /// Training as the original: a reached goal ends the episode
    /// (terminated); false keeps today's cyclic mode (a new goal is drawn).
    #[serde(default)]
    pub terminate_on_success: bool,
}

impl TurtleConfig {
    /// The paper's training setup: disturbance bound 1, 2000-step episodes.
    pub fn training() -> Self {
        Self {
            arena_m: 11.1,
            dt_s: 0.01,
            success_radius_m: 0.1,
            w_success: 500.0,
            w_track: 0.1,
            episode_steps: Some(2000),
            disturbance_bound: 1.0,
            disturbance_step_std: 1.0,
            goal_timeout_steps: None,
            goals_per_episode: None,
            terminate_on_success: false,
        }
    }

    /// The test episode: disturbance bound 5, 100 goals, each with the
    /// training episode length (2000 steps) as its budget, goal radius
    /// 0.2 m (the original test widens it from training's 0.1 m "to
    /// compare with the H-infinity controller").
    pub fn testing() -> Self {
        Self {
            success_radius_m: 0.2,
            episode_steps: None,
            disturbance_bound: 5.0,
            goal_timeout_steps: Some(2000),
            goals_per_episode: Some(100),
            ..Self::training()
        }
    }

    pub fn validate(&self) -> Result<(), EnvError> {
        let pos = |v: f64, name: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(EnvError::Config(format!("turtle {name} must be positive and finite, got {v}")))
            }
        };
        pos(self.arena_m, "arena_m")?;
        pos(self.dt_s, "dt_s")?;
        pos(self.success_radius_m, "success_radius_m")?;
        if self.success_radius_m * 4.0 >= self.arena_m {
            return Err(EnvError::Config("turtle success radius too large for the arena".into()));
        }
        for (v, name) in [
            (self.w_success, "w_success"),
            (self.w_track, "w_track"),
            (self.disturbance_bound, "disturbance_bound"),
            (self.disturbance_step_std, "disturbance_step_std"),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(EnvError::Config(format!("turtle {name} must be >= 0, got {v}")));
            }
        }
        if self.episode_steps == Some(0) || self.goal_timeout_steps == Some(0) || self.goals_per_episode == Some(0) {
            return Err(EnvError::Config("turtle step/goal limits must be at least 1".into()));
        }
        Ok(())
    }
}

/// Exact unicycle motion over `dt_s` with constant v and omega (the arc of
/// radius v / omega, or a straight line).
pub fn unicycle_step(x_m: f64, y_m: f64, theta_rad: f64, v_mps: f64, omega_rad_s: f64, dt_s: f64) -> (f64, f64, f64) {
    let th1 = theta_rad + omega_rad_s * dt_s;
    if (omega_rad_s * dt_s).abs() < 1e-9 {
        // Second-order expansion of the arc avoids dividing by ~0.
        let thm = theta_rad + 0.5 * omega_rad_s * dt_s;
        (x_m + v_mps * dt_s * thm.cos(), y_m + v_mps * dt_s * thm.sin(), wrap_angle(th1))
    } else {
        let r = v_mps / omega_rad_s;
        (x_m + r * (th1.sin() - theta_rad.sin()), y_m - r * (th1.cos() - theta_rad.cos()), wrap_angle(th1))
    }
}

/// The turtle task (use through [`TurtleEnv`] = [`MixedEnv`]`<TurtleSim>`).
pub struct TurtleSim {
    cfg: TurtleConfig,
    setup_rng: ChaCha8Rng,
    noise_rng: ChaCha8Rng,
    x_m: f64,
    y_m: f64,
    theta_rad: f64,
    goal: [f64; 2],
    /// Goals drawn so far minus one (index of the active goal).
    goal_index: usize,
    reached: usize,
    steps_on_goal: u64,
    step: u64,
    delta: [f64; 2],
    // Snapshot of the last step for `describe`.
    last_goal: [f64; 2],
    last_goal_index: usize,
    last_distance_m: f64,
    last_applied: [f64; 2],
}

pub type TurtleEnv = MixedEnv<TurtleSim>;

/// Builds the residual turtle environment.
pub fn turtle_env(
    cfg: TurtleConfig,
    base: Box<dyn BaseController>,
    q: QDistribution,
    q_mode: QMode,
) -> Result<TurtleEnv, EnvError> {
    Ok(MixedEnv::new(TurtleSim::new(cfg)?, base, q, q_mode))
}

impl TurtleSim {
    pub fn new(cfg: TurtleConfig) -> Result<Self, EnvError> {
        cfg.validate()?;
        Ok(Self {
            cfg,
            setup_rng: ChaCha8Rng::seed_from_u64(0),
            noise_rng: ChaCha8Rng::seed_from_u64(0),
            x_m: 0.0,
            y_m: 0.0,
            theta_rad: 0.0,
            goal: [0.0; 2],
            goal_index: 0,
            reached: 0,
            steps_on_goal: 0,
            step: 0,
            delta: [0.0; 2],
            last_goal: [0.0; 2],
            last_goal_index: 0,
            last_distance_m: 0.0,
            last_applied: [0.0; 2],
        })
    }

    pub fn config(&self) -> &TurtleConfig {
        &self.cfg
    }

    /// (x m, y m, heading rad).
    pub fn pose(&self) -> (f64, f64, f64) {
        (self.x_m, self.y_m, self.theta_rad)
    }

    pub fn goal(&self) -> [f64; 2] {
        self.goal
    }

    pub fn goals_reached(&self) -> usize {
        self.reached
    }

    /// Places the turtle (for scripted tests); keeps the goal.
    pub fn set_pose(&mut self, x_m: f64, y_m: f64, theta_rad: f64) {
        self.x_m = x_m;
        self.y_m = y_m;
        self.theta_rad = wrap_angle(theta_rad);
    }

    /// Sets the goal (for scripted tests).
    pub fn set_goal(&mut self, goal: [f64; 2]) {
        self.goal = goal;
    }

    pub fn distance_m(&self) -> f64 {
        (self.goal[0] - self.x_m).hypot(self.goal[1] - self.y_m)
    }

    /// Goal bearing minus heading, in [-pi, pi).
    pub fn heading_error_rad(&self) -> f64 {
        let bearing = (self.goal[1] - self.y_m).atan2(self.goal[0] - self.x_m);
        wrap_angle(bearing - self.theta_rad)
    }

    fn draw_goal(&mut self) {
        let a = self.cfg.arena_m;
        // Redraw goals that would count as reached on the spot.
        loop {
            let g = [self.setup_rng.random_range(0.0..=a), self.setup_rng.random_range(0.0..=a)];
            if (g[0] - self.x_m).hypot(g[1] - self.y_m) > 2.0 * self.cfg.success_radius_m {
                self.goal = g;
                return;
            }
        }
    }

    fn observation(&self) -> [f64; 2] {
        let diag = SQRT_2 * self.cfg.arena_m;
        [(self.heading_error_rad() / PI).clamp(-1.0, 1.0), ((2.0 * self.distance_m() - diag) / diag).clamp(-1.0, 1.0)]
    }
}

impl ResidualTask for TurtleSim {
    fn name(&self) -> &'static str {
        "turtle"
    }

    fn command_dim(&self) -> usize {
        2
    }

    fn task_observation_space(&self) -> BoxSpace {
        BoxSpace::uniform(2, -1.0, 1.0)
    }

    fn reset(&mut self, seed: u64) -> Result<(), EnvError> {
        self.setup_rng = ChaCha8Rng::seed_from_u64(seed);
        self.noise_rng = ChaCha8Rng::seed_from_u64(seed);
        self.noise_rng.set_stream(1);
        let a = self.cfg.arena_m;
        self.x_m = self.setup_rng.random_range(0.0..=a);
        self.y_m = self.setup_rng.random_range(0.0..=a);
        self.theta_rad = self.setup_rng.random_range(-PI..PI);
        self.draw_goal();
        self.goal_index = 0;
        self.reached = 0;
        self.steps_on_goal = 0;
        self.step = 0;
        self.delta = [0.0; 2];
        self.last_goal = self.goal;
        self.last_goal_index = 0;
        self.last_distance_m = self.distance_m();
        self.last_applied = [0.0; 2];
        Ok(())
    }

    fn errors(&self) -> Vec<f64> {
        let mut e = vec![0.0; turtle_errors::LEN];
        e[turtle_errors::DISTANCE_M] = self.distance_m();
        e[turtle_errors::HEADING_ERROR_RAD] = self.heading_error_rad();
        e
    }

    fn observe(&mut self) -> Vec<f64> {
        self.observation().to_vec()
    }

    fn advance(&mut self, s: &MixedStep<'_>) -> Result<TaskOutcome, EnvError> {
        let cfg = &self.cfg;
        if cfg.disturbance_bound > 0.0 {
            for d in &mut self.delta {
                let n: f64 = self.noise_rng.sample(StandardNormal);
                *d = (*d + cfg.disturbance_step_std * n).clamp(-cfg.disturbance_bound, cfg.disturbance_bound);
            }
        }
        let v = (turtle_actions::normalised_to_v(s.mixed[0]) + self.delta[0]).clamp(0.0, turtle_actions::V_MAX_MPS);
        let w = (turtle_actions::normalised_to_omega(s.mixed[1]) + self.delta[1])
            .clamp(-turtle_actions::OMEGA_MAX_RAD_S, turtle_actions::OMEGA_MAX_RAD_S);
        let (x, y, th) = unicycle_step(self.x_m, self.y_m, self.theta_rad, v, w, cfg.dt_s);
        // The arena walls stop the turtle (as ROS turtlesim clamps its pose).
        self.x_m = x.clamp(0.0, cfg.arena_m);
        self.y_m = y.clamp(0.0, cfg.arena_m);
        self.theta_rad = th;
        self.step += 1;
        self.steps_on_goal += 1;

        let l = self.distance_m();
        self.last_goal = self.goal;
        self.last_goal_index = self.goal_index;
        self.last_distance_m = l;
        self.last_applied = [v, w];

        let success = l <= cfg.success_radius_m;
        let mut out = TaskOutcome {
            reward_terms: vec![
                RewardTerm::new("success", cfg.w_success, if success { 1.0 } else { 0.0 }),
                RewardTerm::new("track", cfg.w_track, -l),
            ],
            ..TaskOutcome::default()
        };
        let timed_out = !success && cfg.goal_timeout_steps.is_some_and(|n| self.steps_on_goal >= n);
        if success {
            self.reached += 1;
            out.events.push(Event::GoalReached { goal_index: self.goal_index, reached: self.reached });
        } else if timed_out {
            out.events.push(Event::GoalTimedOut { goal_index: self.goal_index });
        }
        if success && cfg.terminate_on_success {
            out.terminated = true;
        } else if success || timed_out {
            let attempted = self.goal_index + 1;
            if cfg.goals_per_episode.is_some_and(|n| attempted >= n) {
                out.terminated = true;
                if self.reached == attempted {
                    out.events.push(Event::Success);
                } else {
                    out.events.push(Event::Failure {
                        reason: FailureReason::GoalsMissed { missed: attempted - self.reached, of: attempted },
                    });
                }
            } else {
                self.goal_index += 1;
                self.steps_on_goal = 0;
                self.draw_goal();
                out.goal_changed = true;
            }
        }
        if !out.terminated && self.cfg.episode_steps.is_some_and(|n| self.step >= n) {
            out.truncated = true;
        }
        Ok(out)
    }

    fn describe(&self, info: &mut StepInfo) {
        info.time_s = self.step as f64 * self.cfg.dt_s;
        info.pose = Pose::planar(self.x_m, self.y_m, self.theta_rad);
        info.goal_position_m = [self.last_goal[0], self.last_goal[1], 0.0];
        info.goal_index = self.last_goal_index;
        info.distance_m = self.last_distance_m;
        info.applied_command = self.last_applied.to_vec();
        info.disturbance = self.delta.to_vec();
        info.velocity_world_mps =
            [self.last_applied[0] * self.theta_rad.cos(), self.last_applied[0] * self.theta_rad.sin(), 0.0];
    }
}

/// The paper's turtle energy penalty from mean absolute physical commands.
pub fn turtle_energy(mean_abs_v_mps: f64, mean_abs_omega_rad_s: f64) -> f64 {
    0.25 * mean_abs_v_mps + 0.75 * mean_abs_omega_rad_s
}

/// Summary of a turtle test episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct TurtleTestSummary {
    pub goals_reached: usize,
    pub goals_attempted: usize,
    /// Control steps of the episode (T).
    pub t_steps: u64,
    pub mean_abs_v_mps: f64,
    pub mean_abs_omega_rad_s: f64,
    /// E = 0.25 mean|v| + 0.75 mean|omega| of the mixed command.
    pub energy: f64,
    /// L: mean distance to the active goal, m.
    pub mean_distance_m: f64,
    pub total_reward: f64,
}

/// Accumulates a [`TurtleTestSummary`] from the step infos of an episode
/// (T, L and E through [`WindowedMetrics`], the one definition).
#[derive(Debug, Clone)]
pub struct TurtleTestAccumulator {
    metrics: WindowedMetrics,
    reached: usize,
    attempted: usize,
    reward: f64,
}

impl Default for TurtleTestAccumulator {
    fn default() -> Self {
        Self { metrics: WindowedMetrics::for_env(EnvKind::Turtle), reached: 0, attempted: 0, reward: 0.0 }
    }
}

impl TurtleTestAccumulator {
    pub fn record(&mut self, info: &StepInfo) {
        let reached = info.events.iter().any(|e| matches!(e, Event::GoalReached { .. }));
        self.metrics.add(info.distance_m, &info.mixed_command, reached);
        self.reward += info.reward();
        for e in &info.events {
            match e {
                Event::GoalReached { .. } => {
                    self.reached += 1;
                    self.attempted += 1;
                }
                Event::GoalTimedOut { .. } => self.attempted += 1,
                _ => {}
            }
        }
    }

    /// T, L, E of the episode so far.
    pub fn metrics(&self) -> super::metrics::RunMetrics {
        self.metrics.metrics()
    }

    pub fn summary(&self) -> TurtleTestSummary {
        let m = self.metrics.metrics();
        let mean = |i: usize| m.mean_abs_command.get(i).copied().unwrap_or(0.0);
        TurtleTestSummary {
            goals_reached: self.reached,
            goals_attempted: self.attempted,
            t_steps: m.t_steps,
            mean_abs_v_mps: mean(0),
            mean_abs_omega_rad_s: mean(1),
            energy: m.energy,
            mean_distance_m: m.l_m,
            total_reward: self.reward,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unicycle_straight_and_arc_limits_agree() {
        // A tiny omega must give (almost) the straight-line answer.
        let (x0, y0, t0) = unicycle_step(1.0, 2.0, 0.7, 3.0, 0.0, 0.01);
        let (x1, y1, _) = unicycle_step(1.0, 2.0, 0.7, 3.0, 1e-6, 0.01);
        assert!((x0 - (1.0 + 0.03 * 0.7f64.cos())).abs() < 1e-15);
        assert!((y0 - (2.0 + 0.03 * 0.7f64.sin())).abs() < 1e-15);
        assert!((t0 - 0.7).abs() < 1e-15);
        assert!((x0 - x1).abs() < 1e-9 && (y0 - y1).abs() < 1e-9);
    }

    #[test]
    fn config_validation_names_the_field() {
        let mut c = TurtleConfig::training();
        c.dt_s = 0.0;
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("dt_s"), "{e}");
        let mut c = TurtleConfig::testing();
        c.goals_per_episode = Some(0);
        assert!(c.validate().is_err());
        assert!(TurtleConfig::testing().validate().is_ok());
    }
}
