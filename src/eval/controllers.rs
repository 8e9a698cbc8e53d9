//! Choosing the base controller (and, later, the agent) of a run by name.

use crate::env::BaseController;
use clap::ValueEnum;
use serde::{Deserialize, Serialize};

/// Which vehicle/task a run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EnvKind {
    Blimp,
    Turtle,
}

impl EnvKind {
    pub fn as_str(self) -> &'static str {
        match self {
            EnvKind::Blimp => "blimp",
            EnvKind::Turtle => "turtle",
        }
    }
}

/// The controller of a run: a base controller alone, no base controller, or
/// a residual agent on top of one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    Hinf,
    Pid,
    None,
    HinfPpo,
    PidPpo,
}

impl ControllerKind {
    pub fn as_str(self) -> &'static str {
        match self {
            ControllerKind::Hinf => "hinf",
            ControllerKind::Pid => "pid",
            ControllerKind::None => "none",
            ControllerKind::HinfPpo => "hinf-ppo",
            ControllerKind::PidPpo => "pid-ppo",
        }
    }

    /// Whether the run needs a trained policy.
    pub fn needs_policy(self) -> bool {
        matches!(self, ControllerKind::None | ControllerKind::HinfPpo | ControllerKind::PidPpo)
    }

    /// The q a test uses when none is given: the base controller alone
    /// (q = 1), the paper's conservative residual setting, or the pure agent.
    pub fn default_q(self) -> f64 {
        match self {
            ControllerKind::Hinf | ControllerKind::Pid => 1.0,
            ControllerKind::HinfPpo | ControllerKind::PidPpo => 0.5,
            ControllerKind::None => 0.0,
        }
    }
}

/// A base controller that commands nothing: the pure-agent case.
pub struct NoBase {
    channels: usize,
}

impl NoBase {
    pub fn new(channels: usize) -> Self {
        Self { channels }
    }
}

impl BaseController for NoBase {
    fn name(&self) -> &str {
        "none"
    }
    fn reset(&mut self) {}
    fn command(&mut self, _errors: &[f64]) -> Vec<f64> {
        vec![0.0; self.channels]
    }
}

/// The base controller of a run, synthesised now (H-infinity) or built
/// from its gains (PID).
pub fn base_controller(env: EnvKind, kind: ControllerKind) -> Result<Box<dyn BaseController>, String> {
    let channels = match env {
        EnvKind::Blimp => crate::env::blimp_channels::LEN,
        EnvKind::Turtle => 2,
    };
    match kind {
        ControllerKind::None => Ok(Box::new(NoBase::new(channels))),
        other => Err(format!("base controller '{}' is not available yet", other.as_str())),
    }
}
