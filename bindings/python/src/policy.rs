//! `_core.Policy`: a trained agent (a `train --out` folder or its
//! `policy.pt`, as `fly --policy` takes it) acting from Python through the
//! core's plain-Rust forward pass, so the package flies the bundled agents
//! without libtorch (issue 21). The action is the one `fly` takes: the
//! actor's mean, clamped to [-1, 1], its LSTM state kept across the episode.

use crate::convert::action_of;
use crate::errors::{chain, error};
use blimpsim::policy::{Policy as RustPolicy, PolicyAgent};
use numpy::PyArray1;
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
        // The envs here show the base command of the step to come; an agent
        // trained on the previous step's would act on the wrong inputs.
        if policy.observes_previous_command() {
            return Err(error(
                py,
                "ConfigError",
                format!(
                    "policy {}: trained with observe_previous_command, which the Python envs do not show",
                    path.display()
                ),
            ));
        }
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

    #[getter]
    fn obs_dim(&self) -> usize {
        self.agent.policy().obs_dim()
    }

    #[getter]
    fn act_dim(&self) -> usize {
        self.agent.policy().act_dim()
    }
}
