//! Configuration of the blimp task: trajectory, wind, buoyancy, noise and
//! the run rules, with their validation.

use super::super::api::EnvError;
use super::super::blimp_task::{BlimpRewardWeights, RewardVariant, ACTION_NOISE_STD, OBS_NOISE_STD};
use super::super::waypoints::{CoilRunConfig, TrainingWaypointConfig, START_POSITION_M};
use serde::{Deserialize, Serialize};

/// Which waypoints an episode flies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Trajectory {
    /// A fresh random list per episode, flown cyclically.
    Random(TrainingWaypointConfig),
    /// The coil test with its run rules.
    Coil(CoilRunConfig),
}

/// Wind per episode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum WindSetting {
    Calm,
    Fixed {
        mean_mps: [f64; 3],
        turbulence: bool,
    },
    /// Mean wind drawn per episode: x, y uniform in +-max_horizontal_mps, z
    /// uniform in +-max_vertical_mps (the original code used 1.0 and 0.1).
    Random {
        max_horizontal_mps: f64,
        max_vertical_mps: f64,
        turbulence: bool,
    },
}

/// Buoyancy level per episode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum BuoyancySetting {
    Fixed {
        level: f64,
    },
    /// Uniform per episode (the original code used [0.9, 1.1]).
    Random {
        low: f64,
        high: f64,
    },
}

/// Horizontal wind of `speed_mps` blowing toward `direction_deg`, measured
/// counter-clockwise from +x (0 deg: toward +x, the original test's wind).
pub fn wind_from_speed_direction(speed_mps: f64, direction_deg: f64) -> [f64; 3] {
    let a = direction_deg.to_radians();
    [speed_mps * a.cos(), speed_mps * a.sin(), 0.0]
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BlimpNavConfig {
    pub trajectory: Trajectory,
    /// Control period (10 Hz), s.
    pub control_dt_s: f64,
    /// Waypoint trigger radius (3-D), m.
    pub trigger_radius_m: f64,
    /// Truncate after this many control steps (training 2400).
    pub episode_steps: Option<u64>,
    pub start_position_m: [f64; 3],
    pub start_yaw_rad: f64,
    pub obs_noise_std: f64,
    pub action_noise_std: f64,
    pub wind: WindSetting,
    pub buoyancy: BuoyancySetting,
    /// What the buoyancy level means: a lift ratio (the default, and the
    /// strict protocol) or the authors' test setting (the paper protocol).
    #[serde(default)]
    pub buoyancy_rule: crate::physics::BuoyancyRule,
    pub reward: BlimpRewardWeights,
    /// Below this altitude the episode fails (the ground), m.
    pub min_altitude_m: Option<f64>,
    /// Clamp on the applied |thrust| after noise (the original test: 0.4);
    /// None = the full [-1, 1].
    #[serde(default)]
    pub applied_thrust_max: Option<f64>,
    /// Training as the paper: the first waypoint hit ends the episode
    /// (terminated; the next starts at rest at the start pose). False: the
    /// cyclic mode (a hit advances the waypoint).
    #[serde(default)]
    pub terminate_on_hit: bool,
    #[serde(default)]
    pub reward_variant: RewardVariant,
    /// Added to the reward of a step that fails the episode (ground,
    /// divergence, leaving the envelope); <= 0.
    #[serde(default)]
    pub failure_penalty: f64,
    /// The episode fails farther than this from the active waypoint, m.
    #[serde(default)]
    pub max_waypoint_distance_m: Option<f64>,
    /// The tracking reward from the noisy observation the agent sees next
    /// (the authors' code, PNE:893-897), not the noise-free state: the
    /// observation noise is drawn with the step and that observation keeps
    /// it. Not written when false.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub tracking_on_observation: bool,
}

impl BlimpNavConfig {
    /// Training: random waypoints, 5 m triggering, 2400 steps, noise on,
    /// nominal wind and buoyancy (the paper recommends training without
    /// disturbance; set `wind`/`buoyancy` to the `Random` variants to
    /// randomise them per episode).
    pub fn training() -> Self {
        Self {
            trajectory: Trajectory::Random(TrainingWaypointConfig::default()),
            control_dt_s: 0.1,
            trigger_radius_m: 5.0,
            episode_steps: Some(2400),
            start_position_m: START_POSITION_M,
            start_yaw_rad: 0.0,
            obs_noise_std: OBS_NOISE_STD,
            action_noise_std: ACTION_NOISE_STD,
            wind: WindSetting::Calm,
            buoyancy: BuoyancySetting::Fixed { level: 1.0 },
            buoyancy_rule: crate::physics::BuoyancyRule::LiftRatio,
            reward: BlimpRewardWeights::default(),
            min_altitude_m: Some(0.0),
            applied_thrust_max: None,
            terminate_on_hit: false,
            reward_variant: RewardVariant::Paper,
            failure_penalty: 0.0,
            max_waypoint_distance_m: None,
            tracking_on_observation: false,
        }
    }

    /// The coil test: 10 m triggering, 19 hits within 1200 s.
    pub fn coil_test() -> Self {
        Self {
            trajectory: Trajectory::Coil(CoilRunConfig::default()),
            trigger_radius_m: 10.0,
            episode_steps: None,
            ..Self::training()
        }
    }

    pub fn validate(&self) -> Result<(), EnvError> {
        let bad = |m: String| Err(EnvError::Config(format!("blimp navigation: {m}")));
        match &self.trajectory {
            Trajectory::Random(c) => c.validate()?,
            Trajectory::Coil(c) => c.validate()?,
        }
        if !(self.control_dt_s.is_finite() && self.control_dt_s > 0.0) {
            return bad(format!("control_dt_s must be positive, got {}", self.control_dt_s));
        }
        if !(self.trigger_radius_m.is_finite() && self.trigger_radius_m > 0.0) {
            return bad(format!("trigger_radius_m must be positive, got {}", self.trigger_radius_m));
        }
        if let Some(m) = self.applied_thrust_max {
            if !(m.is_finite() && m > 0.0 && m <= 1.0) {
                return bad(format!("applied_thrust_max must be in (0, 1], got {m}"));
            }
        }
        if self.episode_steps == Some(0) {
            return bad("episode_steps must be at least 1".into());
        }
        if !self.start_position_m.iter().all(|v| v.is_finite()) || !self.start_yaw_rad.is_finite() {
            return bad("start pose must be finite".into());
        }
        for (v, n) in [(self.obs_noise_std, "obs_noise_std"), (self.action_noise_std, "action_noise_std")] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(format!("{n} must be >= 0, got {v}"));
            }
        }
        match self.wind {
            WindSetting::Calm => {}
            WindSetting::Fixed { mean_mps, .. } => {
                if !mean_mps.iter().all(|v| v.is_finite()) {
                    return bad("wind must be finite".into());
                }
            }
            WindSetting::Random { max_horizontal_mps: h, max_vertical_mps: v, .. } => {
                if !(h.is_finite() && v.is_finite() && h >= 0.0 && v >= 0.0) {
                    return bad(format!("random wind bounds must be >= 0, got {h}, {v}"));
                }
            }
        }
        match self.buoyancy {
            BuoyancySetting::Fixed { level } => {
                if !(level.is_finite() && level > 0.0) {
                    return bad(format!("buoyancy level must be positive, got {level}"));
                }
            }
            BuoyancySetting::Random { low, high } => {
                if !(low.is_finite() && high.is_finite() && low > 0.0 && low <= high) {
                    return bad(format!("buoyancy range [{low}, {high}] is invalid"));
                }
            }
        }
        Ok(())
    }
}
