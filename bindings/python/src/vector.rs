//! `_core.VecEnv`: N environments in `blimpsim::env::VecEnv` (persistent
//! worker threads, the calling thread steps the first chunk), stepped with
//! the GIL released and answered in flat NumPy arrays.
//!
//! Seeds: reset(seed) gives env i the seed `episode_seed(seed, i, 0)`, and
//! its k-th auto-reset episode `episode_seed(seed, i, k)`, whatever the
//! thread count, exactly as `blimpsim train` seeds its runner. Auto-reset
//! happens in the same step (Gymnasium's SAME_STEP): the returned
//! observation of a finished env is the new episode's first, the last one
//! is in `info["final_obs"]`.

use crate::errors::{env_error, error};
use crate::spec::{Spec, Task};
use crate::task::{load_model, Summary, SummarySlot, TaskEnv};
use blimpsim::env::api::Event;
use blimpsim::env::{EnvError, VecEnv as RustVecEnv, VecStep};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::sync::{Arc, Mutex};

struct State {
    vec: RustVecEnv<TaskEnv>,
    slots: Vec<SummarySlot>,
    /// Waypoint hits / goals reached in each env's current episode.
    hits: Vec<usize>,
    /// The actions of `send`, waiting for `recv`.
    sent: Option<Vec<Vec<f64>>>,
}

#[pyclass(module = "blimpsim._core", name = "VecEnv")]
pub struct VecEnv {
    state: Mutex<State>,
    spec: Arc<Spec>,
    num_envs: usize,
    threads: usize,
    obs_dim: usize,
    act_dim: usize,
    obs_low: Vec<f64>,
    obs_high: Vec<f64>,
    act_low: Vec<f64>,
    act_high: Vec<f64>,
}

impl VecEnv {
    fn lock(&self, py: Python<'_>) -> PyResult<std::sync::MutexGuard<'_, State>> {
        // try_lock: blocking here while holding the GIL could deadlock with
        // the thread that holds the lock and waits for the GIL.
        match self.state.try_lock() {
            Ok(g) => Ok(g),
            Err(std::sync::TryLockError::Poisoned(p)) => Ok(p.into_inner()),
            Err(std::sync::TryLockError::WouldBlock) => {
                Err(error(py, "BlimpError", "the vector env is in use by another thread"))
            }
        }
    }

    /// Actions as one row per env.
    fn rows(&self, py: Python<'_>, actions: &Bound<'_, PyAny>) -> PyResult<Vec<Vec<f64>>> {
        let (n, d) = (self.num_envs, self.act_dim);
        let flat: Vec<f64> = if let Ok(a) = actions.cast::<PyArray2<f32>>() {
            check_shape(py, a.shape(), n, d)?;
            a.readonly().as_array().iter().map(|v| f64::from(*v)).collect()
        } else if let Ok(a) = actions.cast::<PyArray2<f64>>() {
            check_shape(py, a.shape(), n, d)?;
            a.readonly().as_array().iter().copied().collect()
        } else {
            let np = py.import(intern!(py, "numpy"))?;
            let arr = np.call_method1(intern!(py, "asarray"), (actions, intern!(py, "float64"))).map_err(|_| {
                error(py, "ActionError", "actions must be an array of numbers of shape (num_envs, action_dim)")
            })?;
            let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
            check_shape(py, &shape, n, d)?;
            let a = arr.cast_into::<PyArray2<f64>>().map_err(PyErr::from)?;
            let v: Vec<f64> = a.readonly().as_array().iter().copied().collect();
            v
        };
        Ok(flat.chunks(d.max(1)).map(<[f64]>::to_vec).collect())
    }
}

fn check_shape(py: Python<'_>, shape: &[usize], n: usize, d: usize) -> PyResult<()> {
    if shape != [n, d] {
        return Err(error(py, "ActionError", format!("actions must have shape ({n}, {d}), got {shape:?}")));
    }
    Ok(())
}

/// Gymnasium's info layout: every key has a boolean mask `_key`.
fn put<'py>(
    py: Python<'py>,
    d: &Bound<'py, PyDict>,
    key: &str,
    value: Bound<'py, PyAny>,
    mask: &[bool],
) -> PyResult<()> {
    d.set_item(key, value)?;
    d.set_item(format!("_{key}"), PyArray1::from_slice(py, mask))?;
    Ok(())
}

/// The `final_info` of the envs whose episode ended: their `fly --json` figures.
fn final_info<'py>(
    py: Python<'py>,
    finished: &[Option<Summary>],
    failures: &[Option<String>],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let mask: Vec<bool> = finished.iter().map(Option::is_some).collect();
    let col =
        |f: &dyn Fn(&Summary) -> f64| -> Vec<f64> { finished.iter().map(|s| s.as_ref().map_or(0.0, f)).collect() };
    let ucol = |f: &dyn Fn(&Summary) -> u64| -> Vec<u64> { finished.iter().map(|s| s.as_ref().map_or(0, f)).collect() };
    let bcol =
        |f: &dyn Fn(&Summary) -> bool| -> Vec<bool> { finished.iter().map(|s| s.as_ref().is_some_and(f)).collect() };
    put(py, &d, "is_success", PyArray1::from_vec(py, bcol(&|s| s.success)).into_any(), &mask)?;
    put(py, &d, "success", PyArray1::from_vec(py, bcol(&|s| s.success)).into_any(), &mask)?;
    put(py, &d, "T_steps", PyArray1::from_vec(py, ucol(&|s| s.t_steps)).into_any(), &mask)?;
    // No value (an empty measured window) is NaN in a float batch.
    put(py, &d, "L_m", PyArray1::from_vec(py, col(&|s| s.l_m.unwrap_or(f64::NAN))).into_any(), &mask)?;
    put(py, &d, "E", PyArray1::from_vec(py, col(&|s| s.e.unwrap_or(f64::NAN))).into_any(), &mask)?;
    put(py, &d, "sim_time_s", PyArray1::from_vec(py, col(&|s| s.sim_time_s)).into_any(), &mask)?;
    put(py, &d, "episode_steps", PyArray1::from_vec(py, ucol(&|s| s.steps)).into_any(), &mask)?;
    put(py, &d, "episode_return", PyArray1::from_vec(py, col(&|s| s.episode_return)).into_any(), &mask)?;
    let counts = ucol(&|s| s.hits.or(s.goals).unwrap_or(0) as u64);
    let key = if finished.iter().flatten().any(|s| s.goals.is_some()) { "goals" } else { "hits" };
    put(py, &d, key, PyArray1::from_vec(py, counts).into_any(), &mask)?;
    let reasons = objects(py, finished.iter().map(|s| s.as_ref().and_then(|s| s.fail_reason.clone())))?;
    put(py, &d, "fail_reason", reasons, &mask)?;
    if failures.iter().any(Option::is_some) {
        let fmask: Vec<bool> = failures.iter().map(Option::is_some).collect();
        put(py, &d, "failure", objects(py, failures.iter().cloned())?, &fmask)?;
    }
    Ok(d)
}

/// A NumPy object array of optional strings (None where absent).
fn objects<'py>(py: Python<'py>, items: impl Iterator<Item = Option<String>>) -> PyResult<Bound<'py, PyAny>> {
    let list: Vec<Option<String>> = items.collect();
    let np = py.import(intern!(py, "numpy"))?;
    let arr = np.call_method1(intern!(py, "empty"), (list.len(), intern!(py, "object")))?;
    for (i, v) in list.into_iter().enumerate() {
        arr.set_item(i, v)?;
    }
    Ok(arr)
}

#[pymethods]
impl VecEnv {
    /// `VecEnv(task, kwargs, num_envs, threads)`; threads = 0 uses every core.
    #[new]
    #[pyo3(signature = (task, kwargs, num_envs, threads = 0))]
    fn new(py: Python<'_>, task: &str, kwargs: &Bound<'_, PyDict>, num_envs: i64, threads: i64) -> PyResult<Self> {
        if num_envs < 1 {
            return Err(pyo3::exceptions::PyValueError::new_err(format!("num_envs must be >= 1, got {num_envs}")));
        }
        if threads < 0 {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "threads must be >= 0 (0: every core), got {threads}"
            )));
        }
        let spec = Arc::new(Spec::from_kwargs(Task::parse(task)?, kwargs)?);
        if spec.log_path.is_some() {
            return Err(pyo3::exceptions::PyValueError::new_err(
                "log_path is for single environments (gymnasium.make); the vector env writes no logs",
            ));
        }
        let n = num_envs as usize;
        let s = Arc::clone(&spec);
        let (vec, slots) = py
            .detach(move || -> Result<_, EnvError> {
                let model = match s.task {
                    Task::Turtle => None,
                    _ => Some(Arc::new(load_model(&s)?)),
                };
                let mut envs = Vec::with_capacity(n);
                let mut slots = Vec::with_capacity(n);
                for _ in 0..n {
                    let slot: SummarySlot = Arc::new(Mutex::new(None));
                    envs.push(TaskEnv::new(Arc::clone(&s), model.as_ref())?.with_slot(Arc::clone(&slot)));
                    slots.push(slot);
                }
                Ok((RustVecEnv::new(envs, threads as usize)?, slots))
            })
            .map_err(|e| env_error(py, &e))?;
        let (o, a) = (vec.observation_space(), vec.action_space());
        let threads = vec.threads();
        Ok(VecEnv {
            state: Mutex::new(State { vec, slots, hits: vec![0; n], sent: None }),
            spec,
            num_envs: n,
            threads,
            obs_dim: o.dim(),
            act_dim: a.dim(),
            obs_low: o.low,
            obs_high: o.high,
            act_low: a.low,
            act_high: a.high,
        })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// Threads actually used (capped at num_envs).
    #[getter]
    fn threads(&self) -> usize {
        self.threads
    }

    fn observation_bounds<'py>(&self, py: Python<'py>) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        (PyArray1::from_slice(py, &self.obs_low), PyArray1::from_slice(py, &self.obs_high))
    }

    fn action_bounds<'py>(&self, py: Python<'py>) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        (PyArray1::from_slice(py, &self.act_low), PyArray1::from_slice(py, &self.act_high))
    }

    /// Resets every env (env i: `episode_seed(seed, i, 0)`); returns
    /// (observations (num_envs, obs_dim) float32, info).
    fn reset<'py>(&self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyTuple>> {
        let mut st = self.lock(py)?;
        st.sent = None;
        let obs = {
            let vec = &mut st.vec;
            py.detach(|| vec.reset(seed)).map_err(|e| env_error(py, &e))?
        };
        st.hits.iter_mut().for_each(|h| *h = 0);
        for s in &st.slots {
            *s.lock().unwrap_or_else(|p| p.into_inner()) = None;
        }
        let flat: Vec<f32> = obs.iter().flatten().map(|v| *v as f32).collect();
        let obs = PyArray1::from_vec(py, flat).reshape([self.num_envs, self.obs_dim])?;
        let info = PyDict::new(py);
        let all = vec![true; self.num_envs];
        put(py, &info, "env_id", PyArray1::from_vec(py, (0..self.num_envs as u64).collect()).into_any(), &all)?;
        PyTuple::new(py, [obs.into_any(), info.into_any()])
    }

    /// Hands the actions over; `recv` steps and returns. `step` is both.
    fn send(&self, py: Python<'_>, actions: &Bound<'_, PyAny>) -> PyResult<()> {
        let rows = self.rows(py, actions)?;
        let mut st = self.lock(py)?;
        if st.sent.is_some() {
            return Err(error(py, "BlimpError", "send called twice without recv"));
        }
        st.sent = Some(rows);
        Ok(())
    }

    /// Steps every env with the sent actions:
    /// (observations, rewards, terminated, truncated, info).
    fn recv<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let mut st = self.lock(py)?;
        let Some(actions) = st.sent.take() else {
            return Err(error(py, "BlimpError", "recv called without send"));
        };
        let steps: Vec<VecStep> = {
            let vec = &mut st.vec;
            py.detach(|| vec.step(&actions)).map_err(|e| env_error(py, &e))?
        };
        let n = self.num_envs;
        let mut obs = Vec::with_capacity(n * self.obs_dim);
        let mut rewards = Vec::with_capacity(n);
        let mut terminated = Vec::with_capacity(n);
        let mut truncated = Vec::with_capacity(n);
        let mut q = Vec::with_capacity(n);
        let mut distance = Vec::with_capacity(n);
        let mut time = Vec::with_capacity(n);
        let mut hit = Vec::with_capacity(n);
        let mut base = Vec::with_capacity(n * self.act_dim);
        let mut terms: Vec<(String, Vec<f64>, Vec<bool>)> = Vec::new();
        let mut failures: Vec<Option<String>> = vec![None; n];
        let mut finished: Vec<Option<Summary>> = vec![None; n];
        let mut any_done = false;
        let mut hits_now = Vec::with_capacity(n);
        for (i, s) in steps.iter().enumerate() {
            obs.extend(s.observation.iter().map(|v| *v as f32));
            rewards.push(s.reward);
            terminated.push(s.terminated);
            truncated.push(s.truncated);
            q.push(s.info.q);
            distance.push(s.info.distance_m);
            time.push(s.info.time_s);
            base.extend_from_slice(&s.info.base_command);
            let h = s.info.events.iter().any(|e| matches!(e, Event::WaypointHit { .. } | Event::GoalReached { .. }));
            hit.push(h);
            if h {
                st.hits[i] += 1;
            }
            hits_now.push(st.hits[i] as u64);
            for t in &s.info.reward_terms {
                let k = match terms.iter().position(|(name, _, _)| *name == t.name) {
                    Some(k) => k,
                    None => {
                        terms.push((t.name.clone(), vec![0.0; n], vec![false; n]));
                        terms.len() - 1
                    }
                };
                terms[k].1[i] = t.value;
                terms[k].2[i] = true;
            }
            failures[i] = s.info.failure().map(|r| r.to_string());
            if s.terminated || s.truncated {
                any_done = true;
                finished[i] = st.slots[i].lock().unwrap_or_else(|p| p.into_inner()).take();
                st.hits[i] = 0;
            }
        }
        drop(st);
        let all = vec![true; n];
        let info = PyDict::new(py);
        put(py, &info, "env_id", PyArray1::from_vec(py, (0..n as u64).collect()).into_any(), &all)?;
        for (name, values, mask) in terms {
            put(py, &info, &format!("reward_{name}"), PyArray1::from_vec(py, values).into_any(), &mask)?;
        }
        put(py, &info, "q", PyArray1::from_vec(py, q).into_any(), &all)?;
        put(py, &info, "distance_m", PyArray1::from_vec(py, distance).into_any(), &all)?;
        put(py, &info, "time_s", PyArray1::from_vec(py, time).into_any(), &all)?;
        put(py, &info, "hit", PyArray1::from_vec(py, hit).into_any(), &all)?;
        let hits_key = if self.spec.task == Task::Turtle { "goals" } else { "hits" };
        put(py, &info, hits_key, PyArray1::from_vec(py, hits_now).into_any(), &all)?;
        put(py, &info, "base_command", PyArray1::from_vec(py, base).reshape([n, self.act_dim])?.into_any(), &all)?;
        if failures.iter().any(Option::is_some) {
            let fmask: Vec<bool> = failures.iter().map(Option::is_some).collect();
            put(py, &info, "failure", objects(py, failures.iter().cloned())?, &fmask)?;
        }
        if any_done {
            let mask: Vec<bool> = finished.iter().map(Option::is_some).collect();
            let np = py.import(intern!(py, "numpy"))?;
            let finals = np.call_method1(intern!(py, "empty"), (n, intern!(py, "object")))?;
            for (i, s) in steps.iter().enumerate() {
                if let Some(f) = &s.final_observation {
                    finals.set_item(i, crate::convert::f32_array(py, f))?;
                }
            }
            put(py, &info, "final_obs", finals, &mask)?;
            put(py, &info, "final_info", final_info(py, &finished, &failures)?.into_any(), &mask)?;
        }
        let obs = PyArray1::from_vec(py, obs).reshape([n, self.obs_dim])?;
        PyTuple::new(
            py,
            [
                obs.into_any(),
                PyArray1::from_vec(py, rewards).into_any(),
                PyArray1::from_vec(py, terminated).into_any(),
                PyArray1::from_vec(py, truncated).into_any(),
                info.into_any(),
            ],
        )
    }

    /// `send` then `recv`.
    fn step<'py>(&self, py: Python<'py>, actions: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyTuple>> {
        self.send(py, actions)?;
        self.recv(py)
    }
}
