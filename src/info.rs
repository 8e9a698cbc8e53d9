//! `blimpsim info`: what MuJoCo is linked and what a model contains.

use crate::mujoco::{Model, ObjType};
use serde::Serialize;

#[derive(Debug, Serialize)]
pub struct ModelSummary {
    pub mujoco_version: String,
    pub model: String,
    pub bodies: Vec<String>,
    pub joints: Vec<String>,
    pub actuators: Vec<String>,
    pub sites: usize,
    pub nq: usize,
    pub nv: usize,
    pub total_mass_kg: f64,
    pub timestep_s: f64,
}

pub fn summarize(model: &Model) -> ModelSummary {
    ModelSummary {
        mujoco_version: crate::mujoco::version_string(),
        model: model.source().display().to_string(),
        bodies: model.names(ObjType::Body),
        joints: model.names(ObjType::Joint),
        actuators: model.names(ObjType::Actuator),
        sites: model.nsite(),
        nq: model.nq(),
        nv: model.nv(),
        total_mass_kg: model.total_mass_kg(),
        timestep_s: model.timestep_s(),
    }
}

impl std::fmt::Display for ModelSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let list = |v: &[String]| if v.is_empty() { "-".to_string() } else { v.join(", ") };
        writeln!(f, "MuJoCo      {}", self.mujoco_version)?;
        writeln!(f, "model       {}", self.model)?;
        writeln!(f, "bodies      {} ({})", self.bodies.len(), list(&self.bodies))?;
        writeln!(f, "joints      {} ({})", self.joints.len(), list(&self.joints))?;
        writeln!(f, "actuators   {} ({})", self.actuators.len(), list(&self.actuators))?;
        writeln!(f, "sites       {}", self.sites)?;
        writeln!(f, "nq / nv     {} / {}", self.nq, self.nv)?;
        writeln!(f, "total mass  {:.3} kg", self.total_mass_kg)?;
        write!(f, "timestep    {} s", self.timestep_s)
    }
}
