//! Blimp navigation: the paper's blimp control task on top of a
//! [`BlimpDynamics`] (the MuJoCo blimp of `crate::physics`, or a stand-in).
//!
//! One control step (10 Hz): the mixed command gets N(0, 0.05) action noise
//! and is clipped to [-1, 1], the dynamics advance 0.1 s, the active waypoint
//! is checked (5 m in training, 10 m in the coil test), the reward is
//! computed from the noise-free state relative to the waypoint that was
//! active during the step, and the next observation (with N(0, 0.02) noise
//! on the scaled task states) refers to the then-active waypoint.
//!
//! Training episodes (random waypoint lists, flown cyclically) last 2400
//! steps; a hit gives the success reward, advances the waypoint and resets
//! the base controller but does not end the episode (so the 4-7 waypoints of
//! a list are actually flown). The coil test ends on success (19 hits) or on
//! failure (1200 s of simulated time, divergence, ground).
//!
//! Adapter to the MuJoCo blimp (to add next to `crate::physics` once it has
//! landed; the error mapping depends on `PhysicsError`'s variants):
//!
//! ```ignore
//! impl BlimpDynamics for physics::Blimp {
//!     fn reset(&mut self, p: [f64; 3], yaw: f64, seed: u64) -> Result<(), DynamicsError> {
//!         physics::Blimp::reset(self, p, yaw, seed).map_err(to_dyn)
//!     }
//!     fn set_buoyancy(&mut self, b: f64, rule: BuoyancyRule) -> Result<(), DynamicsError> {
//!         physics::Blimp::set_buoyancy(self, b, rule).map_err(to_dyn)
//!     }
//!     fn set_wind(&mut self, w: WindSpec) -> Result<(), DynamicsError> {
//!         physics::Blimp::set_wind(self, WindConfig { mean_mps: w.mean_mps, turbulence: w.turbulence, seed: w.seed });
//!         Ok(())
//!     }
//!     fn step_control(&mut self, c: [f64; 4], dt_s: f64) -> Result<(), DynamicsError> {
//!         physics::Blimp::step_control(self, c, dt_s).map_err(to_dyn)
//!     }
//!     fn state(&self) -> DynamicsState {
//!         let s = physics::Blimp::state(self);
//!         DynamicsState { time_s: s.time_s, position_m: s.position_m, quat_wxyz: s.quat_wxyz,
//!             roll_rad: s.roll_rad, pitch_rad: s.pitch_rad, yaw_rad: s.yaw_rad,
//!             velocity_world_mps: s.velocity_world_mps,
//!             angular_velocity_body_rad_s: s.angular_velocity_body_rad_s }
//!     }
//! }
//! // to_dyn: divergence -> DynamicsError::Diverged, everything else -> Invalid.
//! ```

use super::api::{BoxSpace, Conditions, EnvError, Event, FailureReason, Pose, RewardTerm, StepInfo};
use super::blimp_task::{
    add_observation_noise, blimp_reward_terms, delta_penalty_of, relative, scaled_task_state, to4,
    tracking_reward_from_scaled, tracking_reward_of, Relative, RewardVariant,
};
use super::mixer::{QDistribution, QMode};
use super::residual::{MixedEnv, MixedStep, ResidualTask, TaskOutcome};
use super::waypoints::{coil_waypoints, training_waypoints, CoilReport, CoilRun, RunStatus, WaypointTracker};
use super::{blimp_channels, blimp_errors, BaseController};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

mod config;
mod dynamics;

pub use config::{wind_from_speed_direction, BlimpNavConfig, BuoyancySetting, Trajectory, WindSetting};
pub use dynamics::{BlimpDynamics, DynamicsError, DynamicsState, WindSpec};

// Random streams inside one episode seed.
const STREAM_SETUP: u64 = 0;
const STREAM_NOISE: u64 = 1;

/// The blimp navigation task (use through [`BlimpNavEnv`]).
pub struct BlimpNav<D: BlimpDynamics> {
    cfg: BlimpNavConfig,
    dyn_: D,
    noise_rng: ChaCha8Rng,
    tracker: WaypointTracker,
    coil: Option<CoilRun>,
    conditions: Conditions,
    step: u64,
    state: DynamicsState,
    last: LastStep,
    /// The base controller's own noisy scaled observation, drawn after
    /// every reset and step.
    controller_obs: [f64; 3],
    /// With `tracking_on_observation`: the observation noise drawn with the
    /// step for its reward, which the next observation then carries.
    pending_obs_noise: Option<[f64; 3]>,
}

#[derive(Debug, Clone, Default)]
struct LastStep {
    goal_m: [f64; 3],
    goal_index: usize,
    distance_m: f64,
    applied: [f64; 4],
    noise: [f64; 4],
}

/// The residual blimp environment: observation (s_z, s_l, s_theta, u_zeta,
/// u_eta, u_eps, u_delta, q), action (a_zeta, a_eta, a_eps, a_delta).
pub type BlimpNavEnv<D> = MixedEnv<BlimpNav<D>>;

/// Builds the residual blimp environment.
pub fn blimp_nav_env<D: BlimpDynamics>(
    cfg: BlimpNavConfig,
    dynamics: D,
    base: Box<dyn BaseController>,
    q: QDistribution,
    q_mode: QMode,
) -> Result<BlimpNavEnv<D>, EnvError> {
    Ok(MixedEnv::new(BlimpNav::new(cfg, dynamics)?, base, q, q_mode))
}

fn dyn_err(e: DynamicsError) -> EnvError {
    EnvError::Dynamics(e)
}

impl<D: BlimpDynamics> BlimpNav<D> {
    pub fn new(cfg: BlimpNavConfig, dynamics: D) -> Result<Self, EnvError> {
        cfg.validate()?;
        let tracker = WaypointTracker::new(coil_waypoints(), cfg.trigger_radius_m)?;
        let state = dynamics.state();
        Ok(Self {
            cfg,
            dyn_: dynamics,
            noise_rng: ChaCha8Rng::seed_from_u64(0),
            tracker,
            coil: None,
            conditions: Conditions::default(),
            step: 0,
            state,
            last: LastStep::default(),
            controller_obs: [0.0; 3],
            pending_obs_noise: None,
        })
    }

    pub fn config(&self) -> &BlimpNavConfig {
        &self.cfg
    }
    pub fn dynamics(&self) -> &D {
        &self.dyn_
    }
    pub fn dynamics_mut(&mut self) -> &mut D {
        &mut self.dyn_
    }
    pub fn state(&self) -> &DynamicsState {
        &self.state
    }
    pub fn waypoints(&self) -> &[[f64; 3]] {
        self.tracker.waypoints()
    }
    pub fn active_waypoint(&self) -> [f64; 3] {
        self.tracker.active()
    }
    pub fn hits(&self) -> usize {
        self.tracker.hits()
    }
    pub fn conditions(&self) -> Conditions {
        self.conditions
    }
    /// The coil run's outcome and metrics (coil trajectory only).
    pub fn coil_report(&self) -> Option<CoilReport> {
        self.coil.as_ref().map(CoilRun::report)
    }

    fn relative(&self) -> Relative {
        relative(self.state.position_m, self.state.yaw_rad, self.tracker.active())
    }

    fn advance_step(&mut self, s: &MixedStep<'_>) -> Result<TaskOutcome, EnvError> {
        let mut noise = [0.0; 4];
        if self.cfg.action_noise_std > 0.0 {
            let n = Normal::new(0.0, self.cfg.action_noise_std).expect("validated std");
            for v in &mut noise {
                *v = n.sample(&mut self.noise_rng);
            }
        }
        let mut applied = [0.0; 4];
        for i in 0..4 {
            applied[i] = (s.mixed[i] + noise[i]).clamp(-1.0, 1.0);
        }
        if let Some(max) = self.cfg.applied_thrust_max {
            applied[blimp_channels::THRUST] = applied[blimp_channels::THRUST].clamp(-max, max);
        }
        let goal_m = self.tracker.active();
        let goal_index = self.tracker.active_index();
        self.step += 1;

        let mut out = TaskOutcome::default();
        let stepped = self.dyn_.step_control(applied, self.cfg.control_dt_s);
        let diverged = match stepped {
            Ok(()) => None,
            Err(DynamicsError::Diverged(m)) => Some(m),
            Err(e) => return Err(dyn_err(e)),
        };
        let new_state = self.dyn_.state();
        let finite = new_state.position_m.iter().all(|v| v.is_finite())
            && new_state.yaw_rad.is_finite()
            && new_state.time_s.is_finite();
        // Keep the last finite state so the final observation and info stay
        // usable (an RL buffer must never see NaN).
        if finite {
            self.state = new_state;
        }
        let diverged = diverged.or_else(|| (!finite).then(|| "non-finite vehicle state".to_string()));

        let rel = relative(self.state.position_m, self.state.yaw_rad, goal_m);
        self.last = LastStep { goal_m, goal_index, distance_m: rel.distance_m, applied, noise };

        if let Some(message) = diverged {
            let reason = FailureReason::Diverged { message };
            if let Some(c) = &mut self.coil {
                c.fail(self.state.time_s, reason.clone());
            }
            out.events.push(Event::Failure { reason });
            out.terminated = true;
            // A diverged state has no meaningful geometry: charge the worst
            // tracking reward so divergence is never attractive.
            let w = &self.cfg.reward;
            out.reward_terms = vec![
                RewardTerm::new("success", w.success, 0.0),
                RewardTerm::new("track", w.track, -(w.track_z + w.track_l + w.track_yaw)),
                RewardTerm::new(
                    "penalty",
                    w.penalty,
                    delta_penalty_of(&to4(s.action), &to4(s.base_command), w.agreement_bonus, w.rule5).total,
                ),
            ];
            if self.cfg.failure_penalty != 0.0 {
                out.reward_terms.push(RewardTerm::new("failure", 1.0, self.cfg.failure_penalty));
            }
            return Ok(out);
        }

        let hit = self.tracker.update(self.state.position_m);
        out.reward_terms =
            blimp_reward_terms(&rel, hit.is_some(), &to4(s.action), &to4(s.base_command), &self.cfg.reward);
        if self.cfg.tracking_on_observation {
            // The observation after this step, relative to the waypoint of
            // the step; the next observation keeps this noise.
            let noise = self.draw_obs_noise();
            let seen = with_noise(scaled_task_state(&rel), noise);
            self.pending_obs_noise = Some(noise);
            out.reward_terms[1].raw = tracking_reward_from_scaled(self.cfg.reward_variant, seen, &self.cfg.reward);
            out.reward_terms[1].value = out.reward_terms[1].weight * out.reward_terms[1].raw;
        } else if self.cfg.reward_variant != RewardVariant::Paper {
            out.reward_terms[1].raw = tracking_reward_of(self.cfg.reward_variant, &rel, &self.cfg.reward);
            out.reward_terms[1].value = out.reward_terms[1].weight * out.reward_terms[1].raw;
        }
        if let Some(h) = hit {
            out.events.push(Event::WaypointHit { waypoint_index: h.waypoint_index, hits: h.hits });
            out.goal_changed = true;
            if self.cfg.terminate_on_hit && self.coil.is_none() {
                out.terminated = true;
                return Ok(out);
            }
        }

        let z = self.state.position_m[2];
        let ground = self.cfg.min_altitude_m.is_some_and(|z_min| z < z_min);
        let away = self.cfg.max_waypoint_distance_m.is_some_and(|d| rel.distance_m > d);
        if ground || away {
            let reason = if ground {
                FailureReason::Ground { altitude_m: z }
            } else {
                FailureReason::OutOfEnvelope { distance_m: rel.distance_m }
            };
            if self.cfg.failure_penalty != 0.0 {
                out.reward_terms.push(RewardTerm::new("failure", 1.0, self.cfg.failure_penalty));
            }
            if let Some(c) = &mut self.coil {
                c.fail(self.state.time_s, reason.clone());
            }
            out.events.push(Event::Failure { reason });
            out.terminated = true;
        } else if let Some(c) = &mut self.coil {
            match c.record(self.state.time_s, rel.distance_m, s.mixed, hit.is_some()) {
                RunStatus::Running => {}
                RunStatus::Succeeded => {
                    out.events.push(Event::Success);
                    out.terminated = true;
                }
                RunStatus::Failed { reason } => {
                    let timeout = matches!(reason, FailureReason::TimeLimit { .. });
                    out.events.push(Event::Failure { reason: reason.clone() });
                    // A time limit is a truncation in Gymnasium's sense.
                    out.truncated = timeout;
                    out.terminated = !timeout;
                }
            }
        }
        if !out.terminated && !out.truncated && self.cfg.episode_steps.is_some_and(|n| self.step >= n) {
            out.truncated = true;
        }
        Ok(out)
    }

    /// N(0, obs_noise_std) for each scaled task state (none at std 0).
    fn draw_obs_noise(&mut self) -> [f64; 3] {
        if self.cfg.obs_noise_std <= 0.0 {
            return [0.0; 3];
        }
        let n = Normal::new(0.0, self.cfg.obs_noise_std).expect("validated std");
        [n.sample(&mut self.noise_rng), n.sample(&mut self.noise_rng), n.sample(&mut self.noise_rng)]
    }

    fn draw_controller_observation(&mut self) {
        let s = scaled_task_state(&self.relative());
        self.controller_obs = add_observation_noise(s, self.cfg.obs_noise_std, &mut self.noise_rng);
    }
}

/// Scaled task states plus noise, clipped to [-1, 1] (as
/// [`add_observation_noise`] adds its draws).
fn with_noise(s: [f64; 3], noise: [f64; 3]) -> [f64; 3] {
    [(s[0] + noise[0]).clamp(-1.0, 1.0), (s[1] + noise[1]).clamp(-1.0, 1.0), (s[2] + noise[2]).clamp(-1.0, 1.0)]
}

impl<D: BlimpDynamics> ResidualTask for BlimpNav<D> {
    fn name(&self) -> &'static str {
        "blimp"
    }

    fn command_dim(&self) -> usize {
        blimp_channels::LEN
    }

    fn task_observation_space(&self) -> BoxSpace {
        BoxSpace::uniform(3, -1.0, 1.0)
    }

    fn reset(&mut self, seed: u64) -> Result<(), EnvError> {
        let mut setup = ChaCha8Rng::seed_from_u64(seed);
        setup.set_stream(STREAM_SETUP);
        self.noise_rng = ChaCha8Rng::seed_from_u64(seed);
        self.noise_rng.set_stream(STREAM_NOISE);

        let (waypoints, coil) = match &self.cfg.trajectory {
            Trajectory::Random(c) => (training_waypoints(&mut setup, c)?, None),
            Trajectory::Coil(c) => (coil_waypoints(), Some(CoilRun::new(*c)?)),
        };
        self.tracker = WaypointTracker::new(waypoints, self.cfg.trigger_radius_m)?;
        self.coil = coil;

        let (wind_mean, turbulence) = match self.cfg.wind {
            WindSetting::Calm => ([0.0; 3], false),
            WindSetting::Fixed { mean_mps, turbulence } => (mean_mps, turbulence),
            WindSetting::Random { max_horizontal_mps: h, max_vertical_mps: v, turbulence } => {
                ([setup.random_range(-h..=h), setup.random_range(-h..=h), setup.random_range(-v..=v)], turbulence)
            }
        };
        let buoyancy = match self.cfg.buoyancy {
            BuoyancySetting::Fixed { level } => level,
            BuoyancySetting::Random { low, high } => setup.random_range(low..=high),
        };
        let physics_seed: u64 = setup.random();
        let wind_seed: u64 = setup.random();

        self.dyn_.reset(self.cfg.start_position_m, self.cfg.start_yaw_rad, physics_seed).map_err(dyn_err)?;
        self.dyn_.set_buoyancy(buoyancy, self.cfg.buoyancy_rule).map_err(dyn_err)?;
        self.dyn_.set_wind(WindSpec { mean_mps: wind_mean, turbulence, seed: wind_seed }).map_err(dyn_err)?;
        self.conditions = Conditions { wind_mean_mps: wind_mean, turbulence, buoyancy };
        self.state = self.dyn_.state();
        self.step = 0;
        let rel = self.relative();
        self.last = LastStep {
            goal_m: self.tracker.active(),
            goal_index: 0,
            distance_m: rel.distance_m,
            ..LastStep::default()
        };
        self.pending_obs_noise = None;
        self.draw_controller_observation();
        Ok(())
    }

    fn errors(&self) -> Vec<f64> {
        let rel = self.relative();
        let mut e = vec![0.0; blimp_errors::LEN];
        e[blimp_errors::PLANAR_DISTANCE_M] = rel.planar_distance_m;
        e[blimp_errors::ALTITUDE_ERROR_M] = rel.altitude_error_m;
        e[blimp_errors::YAW_ERROR_RAD] = rel.yaw_error_rad;
        e[blimp_errors::YAW_RATE_RAD_S] = self.state.angular_velocity_body_rad_s[2];
        e[blimp_errors::OBS_ALTITUDE] = self.controller_obs[0];
        e[blimp_errors::OBS_DISTANCE] = self.controller_obs[1];
        e[blimp_errors::OBS_YAW] = self.controller_obs[2];
        e
    }

    fn observe(&mut self) -> Vec<f64> {
        let s = scaled_task_state(&self.relative());
        match self.pending_obs_noise.take() {
            Some(noise) => with_noise(s, noise).to_vec(),
            None => add_observation_noise(s, self.cfg.obs_noise_std, &mut self.noise_rng).to_vec(),
        }
    }

    fn advance(&mut self, s: &MixedStep<'_>) -> Result<TaskOutcome, EnvError> {
        let out = self.advance_step(s)?;
        self.draw_controller_observation();
        Ok(out)
    }

    fn describe(&self, info: &mut StepInfo) {
        let st = &self.state;
        info.time_s = st.time_s;
        info.pose = Pose {
            position_m: st.position_m,
            quat_wxyz: st.quat_wxyz,
            roll_rad: st.roll_rad,
            pitch_rad: st.pitch_rad,
            yaw_rad: st.yaw_rad,
        };
        info.velocity_world_mps = st.velocity_world_mps;
        info.goal_position_m = self.last.goal_m;
        info.goal_index = self.last.goal_index;
        info.distance_m = self.last.distance_m;
        info.applied_command = self.last.applied.to_vec();
        info.disturbance = self.last.noise.to_vec();
        info.conditions = Some(self.conditions);
        info.servo_angles = st.servo_angles;
    }
}
