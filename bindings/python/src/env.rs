//! `_core.Env`: one environment (what `gymnasium.make` wraps).
//!
//! Each reset starts an episode with exactly the given seed (`fly --seed`),
//! so a Python episode replays a CLI flight. With `log_path` every episode
//! is written as the MCAP log `fly --log` writes (see [`EpisodeLog`]).

use crate::convert::{action_of, f32_array, step_info};
use crate::errors::{chain, env_error, error, run};
use crate::spec::{Spec, Task};
use crate::task::{Inner, TaskEnv};
use blimpsim::env::api::{Env as _, EnvError, Event, Observation, StepResult};
use blimpsim::eval::logged;
use blimpsim::log::{EventRecord, LogError, RecordBuilder, RunLogWriter, RunMetadata};
use blimpsim::render::FrameState;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// The log file of episode `k`: `{episode}` in the path is replaced by k;
/// without it, episode 0 writes the path itself and episode k > 0 writes
/// `stem-k.ext` beside it (nothing written is overwritten by a later episode).
pub fn episode_log_path(path: &Path, k: u64) -> PathBuf {
    let text = path.to_string_lossy();
    if text.contains("{episode}") {
        return PathBuf::from(text.replace("{episode}", &k.to_string()));
    }
    if k == 0 {
        return path.to_path_buf();
    }
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}-{k}.{}", ext.to_string_lossy()),
        None => format!("{stem}-{k}"),
    };
    path.with_file_name(name)
}

/// One episode's log, written as `eval::logged::fly_logged` writes a flight:
/// the episode-start event goes out with the first step, the end event with
/// the last, so a base-controller episode of the coil or the turtle test is
/// the same log as `fly --log` and passes `blimpsim replay --verify`.
struct EpisodeLog {
    writer: Option<RunLogWriter>,
    builder: RecordBuilder,
    pending: Vec<EventRecord>,
    error: Option<LogError>,
}

impl EpisodeLog {
    fn start(path: &Path, meta: &RunMetadata, spec: &Spec) -> Result<Self, LogError> {
        let writer = RunLogWriter::create(path, meta)?;
        let mut builder = RecordBuilder::new(spec.task.env_kind());
        let pending = vec![builder.start_episode()];
        Ok(EpisodeLog { writer: Some(writer), builder, pending, error: None })
    }

    fn record(&mut self, r: &StepResult, observation: &[f64], waypoints: Option<&[[f64; 3]]>) {
        let (record, events) = self.builder.record(&r.info, observation, waypoints);
        self.pending.extend(events);
        if r.done() {
            self.pending.push(self.builder.end_episode());
        }
        if let (Some(w), None) = (self.writer.as_mut(), &self.error) {
            let written = w.write_step(&record).and_then(|_| self.pending.iter().try_for_each(|e| w.write_event(e)));
            if let Err(e) = written {
                self.error = Some(e);
            }
        }
        self.pending.clear();
    }

    /// Finishes the file; the first error of the episode wins.
    fn finish(mut self) -> Result<PathBuf, LogError> {
        let done = self.writer.take().map(|w| w.finish());
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        done.unwrap_or_else(|| Err(LogError::Finished))
    }
}

/// The flown path and the waypoints hit, for `render()`.
#[derive(Default)]
struct Track {
    trail_m: Vec<[f64; 3]>,
    hit: Vec<bool>,
    hits: u64,
}

const TRAIL_SPACING_M: f64 = 0.5;
const TRAIL_MAX_POINTS: usize = 4000;

impl Track {
    fn add(&mut self, r: &StepResult) {
        let p = r.info.pose.position_m;
        let far = self.trail_m.last().is_none_or(|q| {
            let d2: f64 = (0..3).map(|i| (p[i] - q[i]).powi(2)).sum();
            d2 >= TRAIL_SPACING_M * TRAIL_SPACING_M
        });
        if far {
            if self.trail_m.len() >= TRAIL_MAX_POINTS {
                // Halve the resolution of the whole path rather than lose its start.
                self.trail_m = self.trail_m.iter().step_by(2).copied().collect();
            }
            self.trail_m.push(p);
        }
        for e in &r.info.events {
            if let Event::WaypointHit { waypoint_index, .. } = e {
                self.hits += 1;
                if let Some(h) = self.hit.get_mut(*waypoint_index) {
                    *h = true;
                }
            }
        }
    }
}

pub struct State {
    pub env: TaskEnv,
    /// The observation the agent acts on (logs record it with the step).
    obs: Observation,
    ready: bool,
    /// Episodes started (the log file of the next one is numbered by it).
    episodes: u64,
    seed: u64,
    log: Option<EpisodeLog>,
    track: Track,
    command_line: Vec<String>,
}

/// One blimpsim environment. Use it through `blimpsim.BlimpEnv` /
/// `gymnasium.make`; the methods here take and give plain values.
#[pyclass(module = "blimpsim._core", name = "Env")]
pub struct Env {
    pub state: Mutex<State>,
    spec: Arc<Spec>,
    obs_low: Vec<f64>,
    obs_high: Vec<f64>,
    act_low: Vec<f64>,
    act_high: Vec<f64>,
}

impl Env {
    /// The state, for a call from Python. try_lock: waiting here while
    /// holding the GIL could deadlock with a thread that holds the lock
    /// (stepping, GIL released) and waits for the GIL. A panic while
    /// stepping is re-raised as PanicException and leaves `ready` false.
    pub fn lock(&self, py: Python<'_>) -> PyResult<std::sync::MutexGuard<'_, State>> {
        match self.state.try_lock() {
            Ok(g) => Ok(g),
            Err(std::sync::TryLockError::Poisoned(p)) => Ok(p.into_inner()),
            Err(std::sync::TryLockError::WouldBlock) => {
                Err(error(py, "BlimpError", "the environment is in use by another thread"))
            }
        }
    }

    pub fn spec(&self) -> &Spec {
        &self.spec
    }
}

fn log_error(py: Python<'_>, path: &Path, e: &LogError) -> PyErr {
    error(py, "BlimpError", format!("writing the log {}: {}", path.display(), chain(e)))
}

impl State {
    fn metadata(&self, spec: &Spec, seed: u64) -> Result<RunMetadata, String> {
        let q = self.env.current_q();
        match spec.fly_options(seed, q) {
            // `fly` flies this episode: its own metadata, so `replay --verify` re-flies it.
            Some(opts) => logged::metadata(&opts, self.command_line.clone()).map_err(|e| chain(&e)),
            None => {
                let opts = spec.base_fly_options(seed, q);
                let mut m = logged::metadata(&opts, self.command_line.clone()).map_err(|e| chain(&e))?;
                m.q = spec.q_text.clone();
                let mut config = spec.to_json();
                config["seed"] = seed.into();
                m.config = config;
                Ok(m)
            }
        }
    }

    fn finish_log(&mut self, py: Python<'_>) -> PyResult<()> {
        if let Some(log) = self.log.take() {
            let path = log.writer.as_ref().map(|w| w.path().to_path_buf()).unwrap_or_default();
            log.finish().map_err(|e| log_error(py, &path, &e))?;
        }
        Ok(())
    }
}

#[pymethods]
impl Env {
    /// `Env(task, kwargs, command_line)`: task "coil", "waypoints" or
    /// "turtle"; kwargs as the registered envs document them.
    #[new]
    #[pyo3(signature = (task, kwargs, command_line = None))]
    fn new(
        py: Python<'_>,
        task: &str,
        kwargs: &Bound<'_, PyDict>,
        command_line: Option<Vec<String>>,
    ) -> PyResult<Self> {
        let spec = Arc::new(Spec::from_kwargs(Task::parse(task)?, kwargs)?);
        let s = Arc::clone(&spec);
        let env = run(py, move || TaskEnv::new(s, None))?;
        let (o, a) = (env.observation_space(), env.action_space());
        let obs = vec![0.0; o.dim()];
        Ok(Env {
            state: Mutex::new(State {
                env,
                obs,
                ready: false,
                episodes: 0,
                seed: 0,
                log: None,
                track: Track::default(),
                command_line: command_line.unwrap_or_else(|| vec!["python".into(), spec.task.id().into()]),
            }),
            spec,
            obs_low: o.low,
            obs_high: o.high,
            act_low: a.low,
            act_high: a.high,
        })
    }

    /// (low, high) of the observation space, float64.
    fn observation_bounds<'py>(&self, py: Python<'py>) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        (PyArray1::from_slice(py, &self.obs_low), PyArray1::from_slice(py, &self.obs_high))
    }

    /// (low, high) of the action space, float64.
    fn action_bounds<'py>(&self, py: Python<'py>) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        (PyArray1::from_slice(py, &self.act_low), PyArray1::from_slice(py, &self.act_high))
    }

    /// The environment's configuration as JSON-able values.
    fn config(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let json = py.import("json")?;
        Ok(json.call_method1("loads", (self.spec.to_json().to_string(),))?.unbind())
    }

    /// Starts an episode with exactly `seed`; returns (observation, info).
    fn reset<'py>(&self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyTuple>> {
        let mut st = self.lock(py)?;
        st.finish_log(py)?;
        st.ready = false;
        let obs = {
            let env = &mut st.env;
            run(py, || env.reset(seed))?
        };
        st.seed = seed;
        st.obs = obs;
        let k = st.episodes;
        st.episodes += 1;
        st.track = Track::default();
        let waypoints = st.env.waypoints();
        if let Some(w) = &waypoints {
            st.track.hit = vec![false; w.len()];
        }
        if let Some(path) = &self.spec.log_path {
            let path = episode_log_path(path, k);
            let meta =
                st.metadata(&self.spec, seed).map_err(|m| log_error(py, &path, &LogError::BadMetadataValue(m)))?;
            st.log = Some(EpisodeLog::start(&path, &meta, &self.spec).map_err(|e| log_error(py, &path, &e))?);
        }
        st.ready = true;
        let info = PyDict::new(py);
        info.set_item(intern!(py, "seed"), seed)?;
        info.set_item(intern!(py, "q"), st.env.current_q())?;
        if let Some(plant) = st.env.plant() {
            info.set_item(intern!(py, "plant"), plant)?;
        }
        if let Some(w) = waypoints {
            let flat: Vec<f64> = w.iter().flatten().copied().collect();
            let n = w.len();
            info.set_item(intern!(py, "waypoints_m"), PyArray1::from_vec(py, flat).reshape([n, 3])?)?;
        }
        PyTuple::new(py, [f32_array(py, &st.obs).into_any(), info.into_any()])
    }

    /// One control step: (observation, reward, terminated, truncated, info).
    fn step<'py>(&self, py: Python<'py>, action: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyTuple>> {
        let action = action_of(py, action)?;
        let mut st = self.lock(py)?;
        if !st.ready {
            return Err(env_error(py, &EnvError::NeedsReset));
        }
        let r = {
            let env = &mut st.env;
            py.detach(|| env.step(&action))
        };
        let r = match r {
            Ok(r) => r,
            // A bad action changed nothing: the episode goes on.
            Err(e @ (EnvError::ActionShape { .. } | EnvError::NonFiniteAction { .. })) => {
                return Err(env_error(py, &e))
            }
            Err(e) => {
                // A simulator error ends the episode; the log keeps what was written.
                st.ready = false;
                let _ = st.finish_log(py);
                return Err(env_error(py, &e));
            }
        };
        st.track.add(&r);
        if st.log.is_some() {
            let waypoints = st.env.waypoints();
            let obs = std::mem::take(&mut st.obs);
            if let Some(log) = st.log.as_mut() {
                log.record(&r, &obs, waypoints.as_deref());
            }
        }
        let done = r.done();
        let blimp = self.spec.task != Task::Turtle;
        let summary = if done { st.env.last_summary() } else { None };
        let info = step_info(py, &r.info, st.env.hits(), blimp, summary)?;
        if done {
            st.ready = false;
            st.finish_log(py)?;
        }
        let obs = f32_array(py, &r.observation);
        st.obs = r.observation;
        PyTuple::new(
            py,
            [
                obs.into_any(),
                r.reward.into_pyobject(py)?.into_any(),
                pyo3::types::PyBool::new(py, r.terminated).to_owned().into_any(),
                pyo3::types::PyBool::new(py, r.truncated).to_owned().into_any(),
                info.into_any(),
            ],
        )
    }

    /// Finishes the log of the running episode (it stays readable).
    fn close(&self, py: Python<'_>) -> PyResult<()> {
        self.lock(py)?.finish_log(py)
    }

    /// The seed of the current episode.
    #[getter]
    fn seed(&self, py: Python<'_>) -> PyResult<u64> {
        Ok(self.lock(py)?.seed)
    }
}

impl Env {
    /// What a rendered frame shows now (blimp only).
    pub fn frame(&self, py: Python<'_>) -> PyResult<Option<FrameState>> {
        let st = self.lock(py)?;
        let Inner::Blimp(env) = st.env.inner() else { return Ok(None) };
        let nav = env.task();
        let s = nav.state();
        let waypoints = nav.waypoints().to_vec();
        let active = nav.active_waypoint();
        let c = nav.conditions();
        let mut trail_m = st.track.trail_m.clone();
        trail_m.push(s.position_m);
        Ok(Some(FrameState {
            time_s: s.time_s,
            step_index: 0,
            position_m: s.position_m,
            quat_wxyz: s.quat_wxyz,
            servo_angles: s.servo_angles.unwrap_or_default(),
            q: env.current_q(),
            wind_world_mps: c.wind_mean_mps,
            buoyancy_level: Some(c.buoyancy),
            active_waypoint: waypoints.iter().position(|w| *w == active).unwrap_or(0),
            waypoints_m: waypoints,
            hit: st.track.hit.clone(),
            hits: st.track.hits,
            // A live frame is drawn before the episode's end is known.
            ended: None,
            trail_m,
        }))
    }
}

impl Drop for Env {
    fn drop(&mut self) {
        // Dropping without close(): finish the file so it stays readable.
        let st = self.state.get_mut().unwrap_or_else(|p| p.into_inner());
        if let Some(log) = st.log.take() {
            let _ = log.finish();
        }
    }
}
