//! Between Python values and the Rust env's: actions in, observations and
//! info dicts out.

use blimpsim::env::api::{Event, StepInfo};
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::task::Summary;

/// An action as f64s: a 1-D NumPy array of float32 or float64 without a
/// copy through Python, anything else through `numpy.asarray`.
pub fn action_of(py: Python<'_>, a: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if let Ok(arr) = a.cast::<PyArray1<f32>>() {
        let r = arr.readonly();
        return Ok(r.as_array().iter().map(|v| f64::from(*v)).collect());
    }
    if let Ok(arr) = a.cast::<PyArray1<f64>>() {
        let r = arr.readonly();
        return Ok(r.as_array().to_vec());
    }
    let np = py.import(intern!(py, "numpy"))?;
    let arr = np.call_method1(intern!(py, "asarray"), (a, intern!(py, "float64"))).map_err(|_| {
        crate::errors::error(
            py,
            "ActionError",
            format!("action must be an array of numbers, got {}", a.repr().map(|r| r.to_string()).unwrap_or_default()),
        )
    })?;
    match arr.cast::<PyArray1<f64>>() {
        Ok(arr) => Ok(arr.readonly().as_array().to_vec()),
        Err(_) => {
            let ndim = arr.cast::<numpy::PyUntypedArray>().map(|a| a.ndim()).unwrap_or(0);
            Err(crate::errors::error(py, "ActionError", format!("action must be a 1-D array, got {ndim} dimensions")))
        }
    }
}

pub fn f32_array<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f32>> {
    PyArray1::from_iter(py, v.iter().map(|x| *x as f32))
}

pub fn f64_array<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, v)
}

/// The info of one step: reward terms as `reward_<name>`, the base
/// controller's command, q, the mixed command, hits, the failure reason,
/// and at the end of an episode the `fly --json` figures.
pub fn step_info<'py>(
    py: Python<'py>,
    info: &StepInfo,
    hits: usize,
    blimp: bool,
    summary: Option<&Summary>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for t in &info.reward_terms {
        let key = match t.name.as_str() {
            "success" => intern!(py, "reward_success").clone(),
            "track" => intern!(py, "reward_track").clone(),
            "penalty" => intern!(py, "reward_penalty").clone(),
            "failure" => intern!(py, "reward_failure").clone(),
            other => pyo3::types::PyString::new(py, &format!("reward_{other}")),
        };
        d.set_item(key, t.value)?;
    }
    d.set_item(intern!(py, "step"), info.step)?;
    d.set_item(intern!(py, "time_s"), info.time_s)?;
    d.set_item(intern!(py, "q"), info.q)?;
    d.set_item(intern!(py, "base_command"), f64_array(py, info.base_command.clone()))?;
    d.set_item(intern!(py, "mixed_command"), f64_array(py, info.mixed_command.clone()))?;
    d.set_item(intern!(py, "distance_m"), info.distance_m)?;
    d.set_item(intern!(py, "position_m"), f64_array(py, info.pose.position_m.to_vec()))?;
    let hit = info.events.iter().any(|e| matches!(e, Event::WaypointHit { .. } | Event::GoalReached { .. }));
    d.set_item(intern!(py, "hit"), hit)?;
    d.set_item(if blimp { intern!(py, "hits") } else { intern!(py, "goals") }, hits)?;
    if let Some(reason) = info.failure() {
        d.set_item(intern!(py, "failure"), reason.to_string())?;
    }
    if let Some(s) = summary {
        add_summary(py, &d, s)?;
    }
    Ok(d)
}

/// The `fly --json` names of an episode's figures, plus Gymnasium's `is_success`.
pub fn add_summary(py: Python<'_>, d: &Bound<'_, PyDict>, s: &Summary) -> PyResult<()> {
    d.set_item(intern!(py, "is_success"), s.success)?;
    d.set_item(intern!(py, "success"), s.success)?;
    d.set_item(intern!(py, "fail_reason"), s.fail_reason.as_deref())?;
    if let Some(h) = s.hits {
        d.set_item(intern!(py, "hits"), h)?;
    }
    if let Some(g) = s.goals {
        d.set_item(intern!(py, "goals"), g)?;
    }
    if let Some(g) = s.goals_of {
        d.set_item(intern!(py, "goals_of"), g)?;
    }
    d.set_item(intern!(py, "T_steps"), s.t_steps)?;
    d.set_item(intern!(py, "L_m"), s.l_m)?;
    d.set_item(intern!(py, "E"), s.e)?;
    d.set_item(intern!(py, "sim_time_s"), s.sim_time_s)?;
    d.set_item(intern!(py, "episode_steps"), s.steps)?;
    d.set_item(intern!(py, "episode_return"), s.episode_return)?;
    Ok(())
}
