//! Native figures for the Python benchmark (`bindings/python/bench.py`):
//! the same environments stepped by `blimpsim::env::VecEnv` from Rust,
//! with uniform random actions drawn in Rust, so that the Python figures
//! measured in the same run can be divided by them.

use crate::errors::env_error;
use crate::spec::{Spec, Task};
use crate::task::{load_model, TaskEnv};
use blimpsim::env::api::Env;
use blimpsim::env::{EnvError, VecEnv};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;
use std::time::Instant;

fn plain_envs(spec: &Arc<Spec>, n: usize) -> Result<Vec<Box<dyn Env>>, EnvError> {
    let model = match spec.task {
        Task::Turtle => None,
        _ => Some(Arc::new(load_model(spec)?)),
    };
    (0..n).map(|_| TaskEnv::new(Arc::clone(spec), model.as_ref()).map(TaskEnv::into_plain)).collect()
}

fn random_actions(rng: &mut ChaCha8Rng, n: usize, d: usize) -> Vec<Vec<f64>> {
    (0..n).map(|_| (0..d).map(|_| rng.random_range(-1.0..=1.0)).collect()).collect()
}

/// Env steps per second of `num_envs` envs of `task` in the native
/// `VecEnv` on `threads` threads, over `steps` vector steps.
#[pyfunction]
#[pyo3(signature = (task, kwargs, num_envs, threads, steps, seed = 0))]
pub fn native_vec_steps_per_s(
    py: Python<'_>,
    task: &str,
    kwargs: &Bound<'_, PyDict>,
    num_envs: usize,
    threads: usize,
    steps: usize,
    seed: u64,
) -> PyResult<f64> {
    let spec = Arc::new(Spec::from_kwargs(Task::parse(task)?, kwargs)?);
    py.detach(move || -> Result<f64, EnvError> {
        let mut vec = VecEnv::new(plain_envs(&spec, num_envs)?, threads)?;
        let d = vec.action_space().dim();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        vec.reset(seed)?;
        let t0 = Instant::now();
        for _ in 0..steps {
            let a = random_actions(&mut rng, num_envs, d);
            vec.step(&a)?;
        }
        Ok((steps * num_envs) as f64 / t0.elapsed().as_secs_f64().max(1e-9))
    })
    .map_err(|e| env_error(py, &e))
}

/// Seconds per `step` of one env of `task` called from Rust (random
/// actions, reset when an episode ends), over `steps` steps.
#[pyfunction]
#[pyo3(signature = (task, kwargs, steps, seed = 0))]
pub fn native_step_s(py: Python<'_>, task: &str, kwargs: &Bound<'_, PyDict>, steps: usize, seed: u64) -> PyResult<f64> {
    let spec = Arc::new(Spec::from_kwargs(Task::parse(task)?, kwargs)?);
    py.detach(move || -> Result<f64, EnvError> {
        let mut env = plain_envs(&spec, 1)?.pop().expect("one env");
        let d = env.action_space().dim();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        env.reset(seed)?;
        let mut episode = 0;
        let mut spent = 0.0;
        for _ in 0..steps {
            let a = random_actions(&mut rng, 1, d).pop().expect("one action");
            let t0 = Instant::now();
            let r = env.step(&a)?;
            spent += t0.elapsed().as_secs_f64();
            if r.done() {
                episode += 1;
                env.reset(seed + episode)?;
            }
        }
        Ok(spent / steps.max(1) as f64)
    })
    .map_err(|e| env_error(py, &e))
}
