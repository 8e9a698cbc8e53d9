//! `blimpsim._core`, the extension module under the `blimpsim` Python
//! package: environments ([`env::Env`], [`vector::VecEnv`]), the renderer,
//! trained agents ([`policy::Policy`], torch-free), the exceptions and the native figures the Python benchmark compares with.
//!
//! A MuJoCo engine error in a step (`mju_error`, e.g. a custom MJCF whose
//! `<size nstack>` is too small) comes back from the core as an error
//! (`blimpsim::mujoco::error`) and is raised as `SimulationError`; no
//! input from Python ends the interpreter.

use pyo3::prelude::*;

mod bench;
mod convert;
mod env;
mod errors;
mod policy;
mod render;
mod spec;
mod task;
mod vector;

/// The seed of episode `episode` of env `index` of a vector reset with `base_seed`.
#[pyfunction]
fn episode_seed(base_seed: u64, index: usize, episode: u64) -> u64 {
    blimpsim::env::vector::episode_seed(base_seed, index, episode)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<env::Env>()?;
    m.add_class::<vector::VecEnv>()?;
    m.add_class::<render::Renderer>()?;
    m.add_class::<policy::Policy>()?;
    m.add_function(wrap_pyfunction!(episode_seed, m)?)?;
    m.add_function(wrap_pyfunction!(bench::native_vec_steps_per_s, m)?)?;
    m.add_function(wrap_pyfunction!(bench::native_step_s, m)?)?;
    errors::register(m)?;
    Ok(())
}
