//! What a Python environment is: the registered task plus its keyword
//! arguments, read from Python and checked here, so that `gym.make` and
//! `make_vec` share one validation. Every error names the keyword.

use blimpsim::env::blimp::BlimpNavConfig;
use blimpsim::env::mixer::{QDistribution, QMode};
use blimpsim::env::turtle::TurtleConfig;
use blimpsim::eval::controllers::{ControllerKind, EnvKind};
use blimpsim::eval::fly::{blimp_nav_config, FlyOptions, Protocol, TrajectoryKind};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};
use std::path::PathBuf;

/// The three registered tasks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Task {
    /// `blimpsim/BlimpCoil-v0`: the coil test (`blimpsim fly`).
    Coil,
    /// `blimpsim/BlimpWaypoints-v0`: the training task of `blimpsim train`.
    Waypoints,
    /// `blimpsim/Turtle-v0`: TurtleSim, training or test episodes.
    Turtle,
}

impl Task {
    pub fn parse(s: &str) -> PyResult<Task> {
        match s {
            "coil" => Ok(Task::Coil),
            "waypoints" => Ok(Task::Waypoints),
            "turtle" => Ok(Task::Turtle),
            other => {
                Err(PyValueError::new_err(format!("task must be one of 'coil', 'waypoints', 'turtle', got {other:?}")))
            }
        }
    }

    pub fn env_kind(self) -> EnvKind {
        match self {
            Task::Coil | Task::Waypoints => EnvKind::Blimp,
            Task::Turtle => EnvKind::Turtle,
        }
    }

    pub fn id(self) -> &'static str {
        match self {
            Task::Coil => "blimpsim/BlimpCoil-v0",
            Task::Waypoints => "blimpsim/BlimpWaypoints-v0",
            Task::Turtle => "blimpsim/Turtle-v0",
        }
    }
}

/// The environment settings the bundled blimp agents trained with (the
/// old default of `blimpsim train`, before its presets): cyclic
/// waypoints, -100 on failure, the 173.2 m envelope. The presets train
/// with neither penalty nor envelope (docs/training.md, Presets). Kept here as numbers because `rl` is behind the
/// libtorch feature that this crate leaves out.
pub const TRAIN_FAILURE_PENALTY: f64 = -100.0;
pub const TRAIN_ENVELOPE_M: f64 = 173.2;

/// A fully checked environment specification.
#[derive(Debug, Clone)]
pub struct Spec {
    pub task: Task,
    pub controller: ControllerKind,
    pub q: QDistribution,
    /// The q as given (for logs and `repr`).
    pub q_text: String,
    pub q_mode: QMode,
    pub wind_mps: f64,
    pub wind_dir_deg: f64,
    pub turbulence: bool,
    pub buoyancy: f64,
    pub protocol: Protocol,
    /// The plant as given: "physical", "gazebo" or an MJCF path.
    pub plant: String,
    /// The MJCF the blimp is built from (resolved from `plant` in Python,
    /// where the package data lives).
    pub model: PathBuf,
    /// Blimp waypoints: end the episode at the first hit (the paper's mode);
    /// false flies the list cyclically (`train`'s default).
    pub terminate_on_hit: bool,
    pub failure_penalty: f64,
    pub envelope_m: Option<f64>,
    /// Episode length in control steps (waypoints: 2400; turtle training: 2000).
    pub episode_steps: Option<u64>,
    /// Turtle: the 100-goal test episode of `fly --env turtle` instead of training.
    pub turtle_test: bool,
    /// Blimp: the observation after step t shows the base command u and q
    /// that step t was mixed with (one step old), as the `original` and
    /// default training presets do; off shows the coming step's.
    pub observe_previous_command: bool,
    pub log_path: Option<PathBuf>,
}

fn type_name(v: &Bound<'_, PyAny>) -> String {
    v.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into())
}

fn get<'py>(kw: &Bound<'py, PyDict>, key: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
    Ok(kw.get_item(key)?.filter(|v| !v.is_none()))
}

fn string(kw: &Bound<'_, PyDict>, key: &str, default: &str) -> PyResult<String> {
    match get(kw, key)? {
        None => Ok(default.to_string()),
        Some(v) if v.is_instance_of::<PyString>() => Ok(v.extract()?),
        Some(v) => Err(PyTypeError::new_err(format!("{key} must be a str, got {}", type_name(&v)))),
    }
}

/// A real number (int or float, not bool), finite.
fn number(kw: &Bound<'_, PyDict>, key: &str, default: f64) -> PyResult<f64> {
    let v = match get(kw, key)? {
        None => return Ok(default),
        Some(v) => v,
    };
    let x = number_of(&v, key)?;
    if !x.is_finite() {
        return Err(PyValueError::new_err(format!("{key} must be finite, got {x}")));
    }
    Ok(x)
}

pub fn number_of(v: &Bound<'_, PyAny>, key: &str) -> PyResult<f64> {
    // int, float and NumPy's number scalars (anything with __float__), but
    // not bools or strings, which Python would convert silently.
    let numeric = v.is_instance_of::<PyFloat>() || v.is_instance_of::<PyInt>() || v.hasattr("__float__")?;
    let excluded = v.is_instance_of::<PyBool>() || v.is_instance_of::<PyString>() || type_name(v) == "bool_";
    let not_a_number = || PyTypeError::new_err(format!("{key} must be a number, got {}", type_name(v)));
    if !numeric || excluded {
        return Err(not_a_number());
    }
    v.extract::<f64>().map_err(|_| not_a_number())
}

fn boolean(kw: &Bound<'_, PyDict>, key: &str, default: bool) -> PyResult<bool> {
    match get(kw, key)? {
        None => Ok(default),
        Some(v) if v.is_instance_of::<PyBool>() => Ok(v.extract()?),
        Some(v) => Err(PyTypeError::new_err(format!("{key} must be a bool, got {}", type_name(&v)))),
    }
}

fn steps(kw: &Bound<'_, PyDict>, key: &str, default: Option<u64>) -> PyResult<Option<u64>> {
    match get(kw, key)? {
        None => Ok(default),
        Some(v)
            if (v.is_instance_of::<PyInt>() || v.hasattr("__index__")?)
                && !v.is_instance_of::<PyBool>()
                && type_name(&v) != "bool_" =>
        {
            let n: i128 = v.extract()?;
            if n < 1 || n > u64::MAX as i128 {
                return Err(PyValueError::new_err(format!("{key} must be a whole number >= 1, got {n}")));
            }
            Ok(Some(n as u64))
        }
        Some(v) => Err(PyTypeError::new_err(format!("{key} must be an int, got {}", type_name(&v)))),
    }
}

fn path(kw: &Bound<'_, PyDict>, key: &str) -> PyResult<Option<PathBuf>> {
    match get(kw, key)? {
        None => Ok(None),
        Some(v) => v
            .extract::<PathBuf>()
            .map(Some)
            .map_err(|_| PyTypeError::new_err(format!("{key} must be a str or os.PathLike, got {}", type_name(&v)))),
    }
}

/// `q`: a number in [0, 1] or a distribution "const:Q", "uniform:A,B", "beta:A,B".
fn q_of(kw: &Bound<'_, PyDict>, default: &str) -> PyResult<(QDistribution, String)> {
    let text = match get(kw, "q")? {
        None => default.to_string(),
        Some(v) if v.is_instance_of::<PyString>() => v.extract::<String>()?,
        Some(v) => {
            let q = number_of(&v, "q").map_err(|_| {
                PyTypeError::new_err(format!("q must be a number or a distribution string, got {}", type_name(&v)))
            })?;
            return QDistribution::constant(q)
                .map(|d| (d, q.to_string()))
                .map_err(|e| PyValueError::new_err(format!("q must be in [0, 1]: {e}")));
        }
    };
    let d = match text.trim().parse::<f64>() {
        Ok(q) => QDistribution::constant(q),
        Err(_) => text.parse::<QDistribution>(),
    }
    .map_err(|e| PyValueError::new_err(format!("q: {e}")))?;
    Ok((d, text))
}

const KNOWN: &[&str] = &[
    "controller",
    "q",
    "q_mode",
    "wind",
    "wind_dir",
    "turbulence",
    "buoyancy",
    "protocol",
    "plant",
    "model",
    "terminate_on_hit",
    "failure_penalty",
    "envelope_m",
    "episode_steps",
    "episode",
    "observe_previous_command",
    "log_path",
];

const BLIMP_ONLY: &[&str] = &[
    "wind",
    "wind_dir",
    "turbulence",
    "buoyancy",
    "protocol",
    "plant",
    "model",
    "failure_penalty",
    "envelope_m",
    "observe_previous_command",
];

impl Spec {
    /// Reads `kwargs` (None values mean the default) for `task`.
    pub fn from_kwargs(task: Task, kw: &Bound<'_, PyDict>) -> PyResult<Spec> {
        for (k, v) in kw.iter() {
            let k: String = k.extract()?;
            if !KNOWN.contains(&k.as_str()) {
                return Err(PyTypeError::new_err(format!("unexpected keyword argument {k:?}")));
            }
            if v.is_none() {
                continue;
            }
            if task == Task::Turtle && BLIMP_ONLY.contains(&k.as_str()) {
                return Err(PyValueError::new_err(format!("{k} applies to the blimp environments only")));
            }
            if task != Task::Turtle && k == "episode" {
                return Err(PyValueError::new_err("episode applies to blimpsim/Turtle-v0 only".to_string()));
            }
            if task == Task::Coil && matches!(k.as_str(), "terminate_on_hit" | "failure_penalty" | "envelope_m") {
                return Err(PyValueError::new_err(format!(
                    "{k} applies to blimpsim/BlimpWaypoints-v0 (the coil test has its own run rules)"
                )));
            }
            if task == Task::Coil && k == "episode_steps" {
                return Err(PyValueError::new_err(
                    "episode_steps does not apply to the coil test (19 hits within 1200 s)".to_string(),
                ));
            }
        }
        let controller_text = string(kw, "controller", "hinf")?;
        let controller = match controller_text.as_str() {
            "hinf" => ControllerKind::Hinf,
            "pid" => ControllerKind::Pid,
            "none" => ControllerKind::None,
            other => {
                return Err(PyValueError::new_err(format!(
                    "controller must be one of 'hinf', 'pid', 'none', got {other:?} (the agent is yours: a \
                     residual policy acts through the action)"
                )))
            }
        };
        let turtle_test = match string(kw, "episode", "train")?.as_str() {
            "train" => false,
            "test" => true,
            other => return Err(PyValueError::new_err(format!("episode must be 'train' or 'test', got {other:?}"))),
        };
        // Tests fly one q per episode (0.5: the paper's residual setting);
        // training draws q every step from U(0, 1) (the bundled agents').
        let testing = task == Task::Coil || turtle_test;
        let default_q = match (controller, testing) {
            (ControllerKind::None, _) => "0",
            (_, true) => "0.5",
            (_, false) => "uniform:0,1",
        };
        let (q, q_text) = q_of(kw, default_q)?;
        let q_mode = match string(kw, "q_mode", if testing { "episode" } else { "step" })?.as_str() {
            "episode" => QMode::PerEpisode,
            "step" => QMode::PerStep,
            other => return Err(PyValueError::new_err(format!("q_mode must be 'episode' or 'step', got {other:?}"))),
        };
        let wind_mps = number(kw, "wind", 0.0)?;
        if wind_mps < 0.0 {
            return Err(PyValueError::new_err(format!("wind must be a speed >= 0 m/s, got {wind_mps}")));
        }
        let wind_dir_deg = number(kw, "wind_dir", 0.0)?;
        let turbulence = boolean(kw, "turbulence", true)?;
        let buoyancy = number(kw, "buoyancy", 1.0)?;
        if !(buoyancy > 0.0 && buoyancy <= 2.0) {
            return Err(PyValueError::new_err(format!("buoyancy must be in (0, 2], got {buoyancy}")));
        }
        // The coil test flies the paper's protocol by default (as `fly`);
        // the training task has full thrust (as `train`), i.e. strict.
        let protocol_default = if task == Task::Coil { "paper" } else { "strict" };
        let protocol = match string(kw, "protocol", protocol_default)?.as_str() {
            "paper" => Protocol::Paper,
            "strict" => Protocol::Strict,
            other => return Err(PyValueError::new_err(format!("protocol must be 'paper' or 'strict', got {other:?}"))),
        };
        let plant = string(kw, "plant", "physical")?;
        let model = path(kw, "model")?.unwrap_or_default();
        if task != Task::Turtle && !model.is_file() {
            return Err(PyValueError::new_err(format!(
                "plant {plant:?}: the model file {} does not exist",
                model.display()
            )));
        }
        // `train`'s episode modes: the blimp flies its list cyclically, the
        // turtle's episode ends at the first goal (the paper's).
        let terminate_on_hit = boolean(kw, "terminate_on_hit", task == Task::Turtle)?;
        let failure_penalty = number(kw, "failure_penalty", TRAIN_FAILURE_PENALTY)?;
        if failure_penalty > 0.0 {
            return Err(PyValueError::new_err(format!("failure_penalty must be <= 0, got {failure_penalty}")));
        }
        let envelope_m = match get(kw, "envelope_m")? {
            None => Some(TRAIN_ENVELOPE_M),
            Some(v) => {
                let e = number_of(&v, "envelope_m")?;
                if !(e.is_finite() && e > 0.0) {
                    return Err(PyValueError::new_err(format!("envelope_m must be a distance > 0 m, got {e}")));
                }
                Some(e)
            }
        };
        let default_steps = match task {
            Task::Coil => None,
            Task::Waypoints => BlimpNavConfig::training().episode_steps,
            Task::Turtle => {
                if turtle_test {
                    None
                } else {
                    TurtleConfig::training().episode_steps
                }
            }
        };
        let episode_steps = steps(kw, "episode_steps", default_steps)?;
        if turtle_test && episode_steps.is_some() {
            return Err(PyValueError::new_err(
                "episode_steps does not apply to the turtle test (100 goals of 2000 steps each)".to_string(),
            ));
        }
        let observe_previous_command = boolean(kw, "observe_previous_command", false)?;
        let log_path = path(kw, "log_path")?;
        Ok(Spec {
            task,
            controller,
            q,
            q_text,
            q_mode,
            wind_mps,
            wind_dir_deg,
            turbulence,
            buoyancy,
            protocol,
            plant,
            model,
            terminate_on_hit,
            failure_penalty,
            envelope_m,
            episode_steps,
            turtle_test,
            observe_previous_command,
            log_path,
        })
    }

    /// The `fly` options of one episode, when `fly` flies exactly this
    /// episode (then a log of it passes `blimpsim replay --verify`): the coil
    /// or the turtle test, a base controller, one q per episode. `q` is
    /// the episode's q.
    pub fn fly_options(&self, seed: u64, q: f64) -> Option<FlyOptions> {
        let flyable = match self.task {
            Task::Coil => true,
            Task::Turtle => self.turtle_test,
            Task::Waypoints => false,
        };
        let base_only = matches!(self.controller, ControllerKind::Hinf | ControllerKind::Pid);
        let const_q = matches!(self.q, QDistribution::Const(_)) || self.q_mode == QMode::PerEpisode;
        // `fly` shows one-step-old u and q only to a policy trained so; its
        // base-controller flight shows the coming step's, so a log observing
        // the previous command is not the one `fly` would write.
        if !(flyable && base_only && const_q) || self.observe_previous_command {
            return None;
        }
        Some(self.base_fly_options(seed, q))
    }

    /// The `fly` options that share this spec's conditions.
    pub fn base_fly_options(&self, seed: u64, q: f64) -> FlyOptions {
        let blimp = self.task != Task::Turtle;
        FlyOptions {
            env: self.task.env_kind(),
            controller: self.controller,
            policy: None,
            q: Some(q),
            trajectory: if self.task == Task::Waypoints { TrajectoryKind::Random } else { TrajectoryKind::Coil },
            wind_mps: if blimp { self.wind_mps } else { 0.0 },
            wind_dir_deg: self.wind_dir_deg,
            turbulence: self.turbulence,
            buoyancy: if blimp { self.buoyancy } else { 1.0 },
            seed,
            model: if blimp { self.model.clone() } else { blimpsim::physics::default_model_path() },
            protocol: self.protocol,
            // The rest as `fly` defaults them (steps, start pose, ...).
            ..FlyOptions::default()
        }
    }

    /// The blimp task's configuration: `fly`'s for the coil, `train`'s
    /// (paper preset) for the waypoints.
    pub fn blimp_config(&self) -> BlimpNavConfig {
        let mut cfg = blimp_nav_config(&self.base_fly_options(0, 0.0));
        if self.task == Task::Waypoints {
            cfg.episode_steps = self.episode_steps;
            cfg.terminate_on_hit = self.terminate_on_hit;
            cfg.failure_penalty = self.failure_penalty;
            cfg.max_waypoint_distance_m = self.envelope_m;
        }
        cfg
    }

    pub fn turtle_config(&self) -> TurtleConfig {
        if self.turtle_test {
            TurtleConfig::testing()
        } else {
            TurtleConfig {
                terminate_on_success: self.terminate_on_hit,
                episode_steps: self.episode_steps,
                ..TurtleConfig::training()
            }
        }
    }

    /// The configuration as JSON, for logs that `fly` cannot re-run.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "python_env": self.task.id(),
            "controller": self.controller.as_str(),
            "q": self.q_text,
            "q_mode": match self.q_mode { QMode::PerEpisode => "episode", QMode::PerStep => "step" },
            "wind": self.wind_mps,
            "wind_dir": self.wind_dir_deg,
            "turbulence": self.turbulence,
            "buoyancy": self.buoyancy,
            "protocol": self.protocol.as_str(),
            "plant": self.plant,
            "model": self.model.display().to_string(),
            "terminate_on_hit": self.terminate_on_hit,
            "failure_penalty": self.failure_penalty,
            "envelope_m": self.envelope_m,
            "episode_steps": self.episode_steps,
            "episode": if self.turtle_test { "test" } else { "train" },
            "observe_previous_command": self.observe_previous_command,
        })
    }
}
