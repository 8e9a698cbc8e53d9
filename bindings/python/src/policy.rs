//! `_core.Policy`: a trained agent (a `train --out` folder or its
//! `policy.pt`, as `fly --policy` takes it) acting from Python through the
//! core's plain-Rust forward pass, so the package flies the bundled agents
//! without libtorch (issue 21). The action is the one `fly` takes: the
//! actor's mean, clamped to [-1, 1], its LSTM state kept across the episode.
//!
//! A policy trained with `observe_previous_command` (the `original` and
//! default presets) acts on one-step-old u and q; `fly` switches its env to
//! show them, and from Python the user makes the env with
//! `observe_previous_command=policy.observes_previous_command`.
//! `check_env` catches an env made otherwise, since `act` sees only numbers.

use crate::convert::action_of;
use crate::errors::{chain, error};
use blimpsim::policy::{Policy as RustPolicy, PolicyAgent};
use numpy::PyArray1;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;

#[pyclass(module = "blimpsim._core", name = "Policy")]
pub struct Policy {
    agent: PolicyAgent,
}

#[pymethods]
impl Policy {
    /// `Policy(path)`: the folder `train --out` wrote, or a `policy.pt`.
    #[new]
    fn new(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let policy = RustPolicy::load(&path).map_err(|e| error(py, "ConfigError", chain(&e)))?;
        Ok(Policy { agent: PolicyAgent::new(Arc::new(policy)) })
    }

    /// The action for `obs` (the env's observation); advances the LSTM state.
    fn act<'py>(&mut self, py: Python<'py>, obs: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x = action_of(py, obs).map_err(|_| error(py, "ActionError", "obs must be a 1-D array of numbers"))?;
        let want = self.agent.policy().obs_dim();
        if x.len() != want {
            return Err(error(py, "ActionError", format!("obs has {} elements, this policy takes {want}", x.len())));
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(error(py, "ActionError", format!("obs element {i} is not finite ({})", x[i])));
        }
        Ok(PyArray1::from_vec(py, self.agent.act(&x)))
    }

    /// Zeroes the LSTM state: call at each new episode (`fly` does).
    fn reset(&mut self) {
        self.agent.reset();
    }

    /// "blimp" or "turtle": the env the agent was trained in.
    #[getter]
    fn env(&self) -> String {
        self.agent.policy().run.env.clone()
    }

    /// The base controller it was trained over: "hinf", "pid" or "none".
    #[getter]
    fn base(&self) -> String {
        self.agent.policy().run.base.clone()
    }

    /// True when trained with `observe_previous_command`: the env must show
    /// the u and q of the step just taken (make it with
    /// `observe_previous_command=policy.observes_previous_command`).
    #[getter]
    fn observes_previous_command(&self) -> bool {
        self.agent.policy().observes_previous_command()
    }

    /// Raises ConfigError when `env` (a blimpsim env, as `gymnasium.make`
    /// wraps it or not, or a blimpsim vector env) does not show what this
    /// policy was trained on: its observation length, and the u and q of
    /// the coming step or of the step just taken. Returns None otherwise.
    fn check_env(&self, py: Python<'_>, env: &Bound<'_, PyAny>) -> PyResult<()> {
        let not_ours = || {
            let name = env.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into());
            PyTypeError::new_err(format!("env must be a blimpsim environment, got {name}"))
        };
        let e = if env.hasattr("unwrapped")? { env.getattr("unwrapped")? } else { env.clone() };
        let shows_previous: bool =
            e.getattr("observe_previous_command").and_then(|v| v.extract()).map_err(|_| not_ours())?;
        let space = match e.getattr("single_observation_space") {
            Ok(s) => s,
            Err(_) => e.getattr("observation_space").map_err(|_| not_ours())?,
        };
        let shape: Vec<usize> = space.getattr("shape").and_then(|s| s.extract()).map_err(|_| not_ours())?;
        let policy = self.agent.policy();
        if shape != [policy.obs_dim()] {
            return Err(error(
                py,
                "ConfigError",
                format!(
                    "the env's observations have shape {shape:?}, this policy ({} env) takes {} numbers",
                    policy.run.env,
                    policy.obs_dim()
                ),
            ));
        }
        let wanted = policy.observes_previous_command();
        if shows_previous != wanted {
            let what = |on: bool| if on { "the step just taken" } else { "the coming step" };
            return Err(error(
                py,
                "ConfigError",
                format!(
                    "this policy was trained on the base command and q of {}, the env shows those of {}: make \
                     it with observe_previous_command={}",
                    what(wanted),
                    what(shows_previous),
                    if wanted { "True" } else { "False" }
                ),
            ));
        }
        Ok(())
    }

    #[getter]
    fn obs_dim(&self) -> usize {
        self.agent.policy().obs_dim()
    }

    #[getter]
    fn act_dim(&self) -> usize {
        self.agent.policy().act_dim()
    }
}
