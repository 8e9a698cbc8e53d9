//! The blimp under MuJoCo 2.2.2: the MJCF model `models/blimp.xml` plus a
//! plugin that applies, every physics step, what MuJoCo 2.2.2 cannot:
//! buoyancy, the envelope's full added mass (exact, including the
//! acceleration term) with its Munk/Coriolis terms, hull/fin/flap lift and
//! drag with stall, thrust vectoring with motor lag and servo rate limits,
//! and mean wind with seeded Dryden turbulence.
//!
//! Units are SI throughout (m, s, kg, N, rad). World frame: x forward/east,
//! z up. Body frame: x to the nose, y to port, z up. Command channels and
//! their meaning: [`actuators`] (the authors' vehicle: rudder zeta > 0 turns
//! the nose to port, elevator eta > 0 pitches the nose up, servo epsilon:
//! -1 thrust forward, 0 up, +1 backward; thrust delta reversible).
//!
//! Stages, one concept each: [`table`] (coefficients), [`aero`] (surface
//! forces), [`lamb`] (added-mass matrix), [`added_mass`] (the exact solve),
//! [`dryden`] (turbulence), [`actuators`] (commands -> servo/motor state),
//! [`params`] (reading the model), [`blimp`] (the pipeline), [`check`]
//! (validation scenarios), [`authority`] (what held commands can do). The trim/linearised response against the paper's
//! plants is analysis and lives in `eval::linearised`.

pub mod actuators;
pub mod added_mass;
pub mod aero;
pub mod authority;
pub mod blimp;
pub mod check;
pub mod check_gazebo;
pub mod dryden;
pub mod frames;
pub mod gazebo;
pub mod lamb;
pub mod params;
pub mod plant;
pub mod table;
pub mod terms;

pub use blimp::{default_model_path, Blimp, BlimpState};

use crate::mujoco::MjError;

/// Wind: a steady mean plus optional Dryden turbulence.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WindConfig {
    /// Mean wind, world frame (x forward/east, z up), m/s.
    pub mean_mps: [f64; 3],
    /// Dryden gusts on/off. Their intensity follows MIL-F-8785C from W20
    /// (sigma_w = 0.1 W20).
    pub turbulence: bool,
    /// W20, the turbulence severity (wind at 20 ft), m/s; None = the
    /// horizontal mean wind speed, the original's rule (so no mean wind, no
    /// gusts). MIL-F-8785C: 7.7 / 15.4 / 23.1 m/s light / moderate / severe.
    #[serde(default)]
    pub turbulence_w20_mps: Option<f64>,
    /// Seed of the gust stream (combined with the reset seed).
    pub seed: u64,
}

impl Default for WindConfig {
    fn default() -> Self {
        WindConfig { mean_mps: [0.0; 3], turbulence: false, turbulence_w20_mps: None, seed: 0 }
    }
}

/// What a buoyancy level b means.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BuoyancyRule {
    /// b is lift over nominal lift (1.0 = neutrally buoyant on the physical
    /// plant; the gazebo plant: lift over weight). `--protocol strict`.
    #[default]
    LiftRatio,
    /// b is the authors' test setting: the helium mass m_He = 10 - 8.277 b
    /// their test gave the dynamicvolume plugin, so the net vertical force
    /// is -7.30 / -1.61 / +4.07 N at 0.93 / 1.00 / 1.07 on their vehicle.
    /// The gazebo plant applies exactly that; other plants apply the same
    /// net force as a fraction of their weight. `--protocol paper`.
    AuthorsTest,
}

impl BuoyancyRule {
    pub fn as_str(self) -> &'static str {
        match self {
            BuoyancyRule::LiftRatio => "lift_ratio",
            BuoyancyRule::AuthorsTest => "authors_test",
        }
    }
}

/// How to build a [`Blimp`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BlimpConfig {
    /// The buoyancy level (the paper tests 0.93, 1.00 and 1.07), read by
    /// `buoyancy_rule`. In (0, 2].
    pub buoyancy_level: f64,
    #[serde(default)]
    pub buoyancy_rule: BuoyancyRule,
    pub wind: WindConfig,
    /// Physics step, s; None = the model's `<option timestep>` (0.01 s in
    /// the bundled model).
    pub physics_dt_s: Option<f64>,
}

impl Default for BlimpConfig {
    fn default() -> Self {
        BlimpConfig {
            buoyancy_level: 1.0,
            buoyancy_rule: BuoyancyRule::LiftRatio,
            wind: WindConfig::default(),
            physics_dt_s: None,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum PhysicsError {
    #[error("invalid command on channel {channel} ({}): {value} is not a finite number", channel_name(*channel))]
    InvalidCommand { channel: usize, value: f64 },
    #[error(
        "invalid control duration {duration_s} s: it must be a positive whole number of physics steps of {dt_s} s"
    )]
    InvalidDuration { duration_s: f64, dt_s: f64 },
    #[error("invalid blimp configuration: {0}")]
    InvalidConfig(String),
    #[error("the model is not a usable blimp: {0}")]
    InvalidModel(String),
    #[error("blimp simulation diverged at t = {time_s:.3} s: {reason}")]
    Diverged { time_s: f64, reason: String },
    #[error(transparent)]
    Mujoco(MjError),
}

fn channel_name(channel: usize) -> &'static str {
    ["rudder zeta", "elevator eta", "servo epsilon", "thrust delta"].get(channel).copied().unwrap_or("unknown")
}

impl From<MjError> for PhysicsError {
    fn from(e: MjError) -> Self {
        match e {
            MjError::Diverged { time_s, warning } => {
                PhysicsError::Diverged { time_s, reason: format!("MuJoCo: {warning} (MuJoCo reset the state)") }
            }
            other => PhysicsError::Mujoco(other),
        }
    }
}
