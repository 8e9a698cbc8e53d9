//! What flies a trial: a controller kind, its q and, for the PPO kinds, a
//! trained policy. [`resolve`] is the one place that decides whether a
//! spec can fly in this build.

use super::SweepError;
use crate::eval::controllers::ControllerKind;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerSpec {
    pub kind: ControllerKind,
    pub q: f64,
    pub policy: Option<PathBuf>,
}

/// A spec checked to be flyable: the three `FlyOptions` fields it sets.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    pub controller: ControllerKind,
    pub q: f64,
    pub policy: Option<PathBuf>,
}

/// Checks a spec before any trial flies, so a sweep that cannot run its
/// PPO rows fails at the start, not after hours of base-controller trials.
pub fn resolve(spec: &ControllerSpec) -> Result<Resolved, SweepError> {
    let name = spec.kind.as_str();
    if !spec.kind.needs_policy() {
        if spec.policy.is_some() {
            return Err(SweepError::Controller(format!("'{name}' is a base controller alone and takes no policy")));
        }
        // q < 1 with no agent: the residual mixer with a zero agent action.
        return Ok(Resolved { controller: spec.kind, q: spec.q, policy: None });
    }
    let Some(policy) = &spec.policy else {
        return Err(SweepError::Controller(format!("'{name}' needs a policy directory")));
    };
    if !policy.exists() {
        return Err(SweepError::Controller(format!("'{name}': policy {} does not exist", policy.display())));
    }
    Ok(Resolved { controller: spec.kind, q: spec.q, policy: Some(policy.clone()) })
}
