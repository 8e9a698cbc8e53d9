//! What defines a test flight: the options (trajectory, protocol, controller,
//! conditions, policy), their validation, and the flight's errors.

use crate::env::api::EnvError;
use crate::eval::controllers::{ControllerKind, EnvKind};
use crate::text::number;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrajectoryKind {
    /// The paper's coil test: 15 waypoints, 19 hits within 1200 s.
    Coil,
    /// Random training-style waypoints (4-7, 5 m trigger), 2400 steps.
    Random,
}

/// How the wind and the applied thrust of a blimp test are set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Protocol {
    /// The original test (test.py), which produced the paper's numbers: the
    /// mean wind drawn once per trial, x, y ~ U(-w, w), z ~ U(-w/10, w/10)
    /// (`--wind-dir` unused), and the applied thrust clamped to
    /// |delta| <= 0.4.
    #[default]
    Paper,
    /// A fixed-direction mean wind of exactly `--wind` m/s toward
    /// `--wind-dir`, full thrust range.
    Strict,
}

impl Protocol {
    pub fn as_str(self) -> &'static str {
        match self {
            Protocol::Paper => "paper",
            Protocol::Strict => "strict",
        }
    }
}

impl TrajectoryKind {
    pub const ALL: [TrajectoryKind; 2] = [TrajectoryKind::Coil, TrajectoryKind::Random];

    pub fn as_str(self) -> &'static str {
        match self {
            TrajectoryKind::Coil => "coil",
            TrajectoryKind::Random => "random",
        }
    }

    /// One line for `--help`.
    pub fn description(self) -> &'static str {
        match self {
            TrajectoryKind::Coil => "The paper's coil test: 15 waypoints, 19 hits within 1200 s",
            TrajectoryKind::Random => "Random training-style waypoints (4-7, 5 m trigger), 2400 steps",
        }
    }
}

impl std::str::FromStr for TrajectoryKind {
    type Err = crate::env::ParseKindError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        crate::env::parse_kind("trajectory", s, &Self::ALL, Self::as_str)
    }
}

impl std::fmt::Display for TrajectoryKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl Protocol {
    pub const ALL: [Protocol; 2] = [Protocol::Paper, Protocol::Strict];

    /// One line for `--help`.
    pub fn description(self) -> &'static str {
        match self {
            Protocol::Paper => "The original test: mean wind drawn per trial within +-w, applied thrust |delta| <= 0.4",
            Protocol::Strict => "Fixed wind direction and speed, full thrust range",
        }
    }
}

impl std::str::FromStr for Protocol {
    type Err = crate::env::ParseKindError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        crate::env::parse_kind("protocol", s, &Self::ALL, Self::as_str)
    }
}

impl std::fmt::Display for Protocol {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The original test's clamp on the applied thrust.
pub const PAPER_APPLIED_THRUST_MAX: f64 = 0.4;

/// Everything that defines a test flight; with the seed it fixes the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlyOptions {
    pub env: EnvKind,
    pub controller: ControllerKind,
    pub policy: Option<PathBuf>,
    /// Mixing factor; None = the controller's default (base alone: 1).
    pub q: Option<f64>,
    pub trajectory: TrajectoryKind,
    /// Mean horizontal wind speed, m/s.
    pub wind_mps: f64,
    /// Direction the wind blows toward, degrees counter-clockwise from +x.
    pub wind_dir_deg: f64,
    /// Dryden turbulence around the mean wind.
    pub turbulence: bool,
    pub buoyancy: f64,
    pub seed: u64,
    pub model: PathBuf,
    #[serde(default)]
    pub protocol: Protocol,
    /// Length of a random-waypoint flight in control steps (None: 2400).
    /// Also what makes a flight long enough to kill in the log's crash test.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps: Option<u64>,
    /// Blimp: start here (envelope centre, m) heading this way (rad)
    /// instead of the task's start at rest (`identify` starts where the
    /// logged flight started).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_pose: Option<([f64; 3], f64)>,
}

impl Default for FlyOptions {
    fn default() -> Self {
        Self {
            env: EnvKind::Blimp,
            controller: ControllerKind::Hinf,
            policy: None,
            q: None,
            trajectory: TrajectoryKind::Coil,
            wind_mps: 0.0,
            wind_dir_deg: 0.0,
            turbulence: true,
            buoyancy: 1.0,
            seed: 0,
            model: crate::physics::default_model_path(),
            protocol: Protocol::Paper,
            steps: None,
            start_pose: None,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum FlyError {
    #[error("invalid option: {0}")]
    Option(String),
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error(transparent)]
    Physics(#[from] crate::physics::PhysicsError),
    #[error(transparent)]
    Mujoco(#[from] crate::mujoco::MjError),
    #[error(transparent)]
    Controller(#[from] crate::eval::controllers::ControllerError),
    #[error("loading the PPO policy {path} (train one with `blimpsim train` or pass --policy)")]
    Policy {
        path: PathBuf,
        #[source]
        source: crate::policy::PolicyError,
    },
    #[error(
        "no bundled {controller} policy for plant '{plant}' ({} is missing): train one with `blimpsim train \
         --plant {plant}` and pass --policy DIR",
        dir.display()
    )]
    NoBundledPolicy { plant: String, controller: String, dir: PathBuf },
    #[error("policy {path} was trained for --env {env} --base {base}, not for {wanted_env} with controller {wanted}")]
    PolicyMismatch { path: PathBuf, env: String, base: String, wanted_env: String, wanted: String },
}

impl FlyOptions {
    /// The plant the model declares (`physical`, `gazebo`, or "custom").
    pub fn plant_name(&self) -> Result<String, FlyError> {
        let model = crate::mujoco::Model::from_xml_path(&self.model)?;
        Ok(crate::physics::terms::plant_name(&model))
    }

    /// What the buoyancy level means under this protocol: the authors' test
    /// setting (paper) or the lift ratio (strict).
    pub fn buoyancy_rule(&self) -> crate::physics::BuoyancyRule {
        match self.protocol {
            Protocol::Paper => crate::physics::BuoyancyRule::AuthorsTest,
            Protocol::Strict => crate::physics::BuoyancyRule::LiftRatio,
        }
    }

    pub fn q(&self) -> f64 {
        self.q.unwrap_or_else(|| self.controller.default_q())
    }

    pub fn validate(&self) -> Result<(), FlyError> {
        let bad = |m: String| Err(FlyError::Option(m));
        if let Some(n) = self.steps {
            if self.env != EnvKind::Blimp || self.trajectory != TrajectoryKind::Random {
                return bad("--steps sets the length of a random-waypoint flight: it needs --trajectory random".into());
            }
            if n == 0 {
                return bad("--steps must be at least 1".into());
            }
        }
        let q = self.q();
        if !(q.is_finite() && (0.0..=1.0).contains(&q)) {
            return bad(format!("--q must be in [0, 1], got {}", number(q)));
        }
        if !(self.wind_mps.is_finite() && self.wind_mps >= 0.0) {
            return bad(format!("--wind must be a speed >= 0 m/s, got {}", number(self.wind_mps)));
        }
        if !self.wind_dir_deg.is_finite() {
            return bad(format!("--wind-dir must be finite, got {}", number(self.wind_dir_deg)));
        }
        if !(self.buoyancy.is_finite() && self.buoyancy > 0.0 && self.buoyancy <= 2.0) {
            return bad(format!("--buoyancy must be in (0, 2], got {}", number(self.buoyancy)));
        }
        if self.env == EnvKind::Turtle {
            if self.wind_mps != 0.0 || self.buoyancy != 1.0 {
                return bad("--wind and --buoyancy apply to the blimp only".into());
            }
            if self.trajectory != TrajectoryKind::Coil {
                return bad("--trajectory applies to the blimp only".into());
            }
        }
        if self.policy.is_some() && !self.controller.needs_policy() {
            return bad("--policy goes with a PPO controller (hinf-ppo, pid-ppo, none)".into());
        }
        Ok(())
    }
}
