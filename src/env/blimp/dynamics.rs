//! The plant interface of the blimp task: what [`super::BlimpNav`] needs
//! from a blimp simulation (the MuJoCo blimp, or a stand-in in tests).

use crate::physics::BuoyancyRule;
use serde::{Deserialize, Serialize};

/// The state a navigation task needs from the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DynamicsState {
    pub time_s: f64,
    /// Where the vehicle's navigation measures it (the MuJoCo blimp: its
    /// model's `position_sensor` site, else the envelope centre), m; the
    /// velocity below is that point's.
    pub position_m: [f64; 3],
    pub quat_wxyz: [f64; 4],
    pub roll_rad: f64,
    pub pitch_rad: f64,
    pub yaw_rad: f64,
    pub velocity_world_mps: [f64; 3],
    pub angular_velocity_body_rad_s: [f64; 3],
    /// Measured flap and stick angles, when the dynamics have servos.
    #[serde(default)]
    pub servo_angles: Option<crate::env::api::ServoAngles>,
}

/// A wind setting handed to the dynamics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WindSpec {
    pub mean_mps: [f64; 3],
    pub turbulence: bool,
    pub seed: u64,
}

#[derive(Debug, thiserror::Error)]
pub enum DynamicsError {
    /// The simulation diverged; the episode fails.
    #[error("{0}")]
    Diverged(String),
    /// Bad input or setup; an error for the caller.
    #[error("{0}")]
    Invalid(String),
    /// An error of the simulation underneath (e.g. a `PhysicsError`), kept
    /// whole as the source so its own chain survives across the layers.
    #[error("the blimp simulation failed")]
    Simulation(#[source] Box<dyn std::error::Error + Send + Sync>),
}

/// What [`BlimpNav`] needs from a blimp simulation.
///
/// `crate::physics::Blimp` implements it with a thin adapter (its `reset`,
/// `set_buoyancy`, `set_wind`, `step_control`, `state`).
pub trait BlimpDynamics: Send {
    fn reset(&mut self, position_m: [f64; 3], yaw_rad: f64, seed: u64) -> Result<(), DynamicsError>;
    /// The buoyancy level `b` and what it means (`BuoyancyRule`).
    fn set_buoyancy(&mut self, b: f64, rule: BuoyancyRule) -> Result<(), DynamicsError>;
    fn set_wind(&mut self, wind: WindSpec) -> Result<(), DynamicsError>;
    /// Holds `commands` (each in [-1, 1]) for `dt_s` of simulated time.
    fn step_control(&mut self, commands: [f64; 4], dt_s: f64) -> Result<(), DynamicsError>;
    fn state(&self) -> DynamicsState;
}

impl<D: BlimpDynamics + ?Sized> BlimpDynamics for Box<D> {
    fn reset(&mut self, p: [f64; 3], y: f64, s: u64) -> Result<(), DynamicsError> {
        (**self).reset(p, y, s)
    }
    fn set_buoyancy(&mut self, b: f64, rule: BuoyancyRule) -> Result<(), DynamicsError> {
        (**self).set_buoyancy(b, rule)
    }
    fn set_wind(&mut self, w: WindSpec) -> Result<(), DynamicsError> {
        (**self).set_wind(w)
    }
    fn step_control(&mut self, c: [f64; 4], dt: f64) -> Result<(), DynamicsError> {
        (**self).step_control(c, dt)
    }
    fn state(&self) -> DynamicsState {
        (**self).state()
    }
}
