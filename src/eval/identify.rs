//! `blimpsim identify`: the figures the identification matches, computed the
//! same way from the authors' logged Gazebo coil flights
//! (`data/gazebo-logs/`) and from the same controllers flown on our model
//! under the paper protocol, side by side.
//!
//! Figures (10 Hz samples of position, active waypoint and mixed command):
//! - mean horizontal ground speed over the run;
//! - climb rate as a function of the altitude error (goal minus blimp), in
//!   bins;
//! - course rate while the rudder is saturated (|zeta| >= 0.99 for 2 s),
//!   signed so that positive is the way the rudder turns;
//! - T, the control steps from the 5th waypoint hit to the end of the run.
//!
//! Criteria (the fidelity issue's): ground speed within 10 %, each climb-rate
//! bin with enough support within 20 %, course rate within 20 %, H-infinity's
//! T within 15 %.

use super::controllers::ControllerKind;
use super::fly::{fly, FlyError, FlyOptions, Protocol};
use crate::env::BaseController;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Control period of the logs and of our controllers, s.
const DT_S: f64 = 0.1;

/// One control step of a flight, z-up frame (x east, y north).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub position_m: [f64; 3],
    pub goal_m: [f64; 3],
    /// Mixed command [zeta, eta, epsilon, delta].
    pub command: [f64; 4],
}

#[derive(Debug, thiserror::Error)]
pub enum IdentifyError {
    #[error("cannot read logged flight {path}: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("logged flight {path}, line {line}: {message}")]
    Parse { path: PathBuf, line: usize, message: String },
    #[error(transparent)]
    Fly(#[from] FlyError),
}

/// Reads one of the authors' CSV logs (NED positions) into z-up samples.
pub fn read_gazebo_csv(path: &Path) -> Result<Vec<Sample>, IdentifyError> {
    let text = std::fs::read_to_string(path).map_err(|source| IdentifyError::Read { path: path.into(), source })?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let parse_err = |line: usize, message: String| IdentifyError::Parse { path: path.into(), line, message };
    let column =
        |name: &str| header.iter().position(|h| *h == name).ok_or_else(|| parse_err(1, format!("no column '{name}'")));
    let names = [
        "x_north_m",
        "y_east_m",
        "z_down_m",
        "goal_x_north_m",
        "goal_y_east_m",
        "goal_z_down_m",
        "zeta",
        "eta",
        "epsilon",
        "delta",
    ];
    let idx: Vec<usize> = names.iter().map(|n| column(n)).collect::<Result<_, _>>()?;
    let mut out = Vec::new();
    for (k, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(',').collect();
        let v: Vec<f64> = idx
            .iter()
            .map(|&i| {
                cells
                    .get(i)
                    .and_then(|c| c.trim().parse::<f64>().ok())
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| parse_err(k + 2, format!("column {} is not a number", header[i])))
            })
            .collect::<Result<_, _>>()?;
        out.push(Sample {
            position_m: [v[1], v[0], -v[2]],
            goal_m: [v[4], v[3], -v[5]],
            command: [v[6], v[7], v[8], v[9]],
        });
    }
    if out.len() < 100 {
        return Err(parse_err(1, format!("only {} samples; a coil flight has thousands", out.len())));
    }
    Ok(out)
}

/// Climb rate in one altitude-error bin.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ClimbBin {
    /// Goal minus blimp altitude, m, [lo, hi).
    pub altitude_error_lo_m: f64,
    pub altitude_error_hi_m: f64,
    pub samples: usize,
    pub climb_rate_mps: f64,
}

/// The identification figures of one flight.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FlightFigures {
    pub samples: usize,
    pub mean_ground_speed_mps: f64,
    pub altitude_min_m: f64,
    pub altitude_max_m: f64,
    pub climb: Vec<ClimbBin>,
    /// Signed course rate at saturated rudder, deg/s (positive = the way
    /// positive rudder turns, i.e. left), and its support in samples.
    pub course_rate_saturated_deg_s: Option<f64>,
    pub course_rate_samples: usize,
    /// Steps from the 5th waypoint hit to the end of the run.
    pub t_steps: Option<usize>,
    pub hits: usize,
}

/// A base controller's altitude channels (elevator, servo, thrust) driven
/// open loop by a logged flight's own errors, against the logged commands:
/// the rms difference (ours - logged) per coil leg and over the flight.
#[derive(Debug, Clone, PartialEq)]
pub struct CommandReplay {
    /// Per leg (between waypoint hits): steps and rms [elevator, servo, thrust].
    pub legs: Vec<(usize, [f64; 3])>,
    pub all: [f64; 3],
}

/// Feeds `base` the planar distance and altitude error of every logged
/// sample (the logged command of row k from the position of row k - `lag`),
/// resetting it at every hit as the authors' test.py did, and compares its
/// altitude channels with the logged ones. The yaw error is not in the logs
/// (no heading) and is fed as 0: the yaw loop is a separate controller.
/// A check of a runtime against the authors' code on their own data, free
/// of any plant.
pub fn replay_altitude_commands(samples: &[Sample], base: &mut dyn BaseController, lag: usize) -> CommandReplay {
    use crate::env::blimp_errors as be;
    let mut errors = vec![0.0; be::LEN];
    let rms = |s: [f64; 3], n: usize| s.map(|v| (v / n.max(1) as f64).sqrt());
    let (mut legs, mut leg, mut all) = (Vec::new(), ([0.0; 3], 0usize), ([0.0; 3], 0usize));
    base.reset();
    for k in lag..samples.len() {
        if k > lag && samples[k - 1].goal_m != samples[k].goal_m {
            legs.push((leg.1, rms(leg.0, leg.1)));
            leg = ([0.0; 3], 0);
            base.reset();
        }
        let (p, g) = (samples[k - lag].position_m, samples[k].goal_m);
        errors[be::PLANAR_DISTANCE_M] = (g[0] - p[0]).hypot(g[1] - p[1]);
        errors[be::ALTITUDE_ERROR_M] = g[2] - p[2];
        let out = base.command(&errors);
        for c in 0..3 {
            let d = out[c + 1] - samples[k].command[c + 1];
            leg.0[c] += d * d;
            all.0[c] += d * d;
        }
        leg.1 += 1;
        all.1 += 1;
    }
    legs.push((leg.1, rms(leg.0, leg.1)));
    CommandReplay { legs, all: rms(all.0, all.1) }
}

/// Altitude-error bin edges, m (goal minus blimp).
pub const CLIMB_BIN_EDGES_M: [f64; 7] = [f64::NEG_INFINITY, -12.0, -4.0, -1.0, 1.0, 4.0, f64::INFINITY];

fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

pub fn figures(samples: &[Sample]) -> FlightFigures {
    let n = samples.len();
    let speeds: Vec<f64> = samples
        .windows(2)
        .map(|w| (w[1].position_m[0] - w[0].position_m[0]).hypot(w[1].position_m[1] - w[0].position_m[1]) / DT_S)
        .collect();
    let mean_ground_speed_mps = speeds.iter().sum::<f64>() / speeds.len().max(1) as f64;
    let alt = samples.iter().map(|s| s.position_m[2]);
    let altitude_min_m = alt.clone().fold(f64::INFINITY, f64::min);
    let altitude_max_m = alt.fold(f64::NEG_INFINITY, f64::max);
    let climb = CLIMB_BIN_EDGES_M
        .windows(2)
        .map(|e| {
            let rates: Vec<f64> = samples
                .windows(2)
                .filter(|w| {
                    let err = w[0].goal_m[2] - w[0].position_m[2];
                    err >= e[0] && err < e[1]
                })
                .map(|w| (w[1].position_m[2] - w[0].position_m[2]) / DT_S)
                .collect();
            ClimbBin {
                altitude_error_lo_m: e[0],
                altitude_error_hi_m: e[1],
                samples: rates.len(),
                climb_rate_mps: rates.iter().sum::<f64>() / rates.len().max(1) as f64,
            }
        })
        .collect();
    // Course over 1 s, its change over the next 1 s, while the rudder holds
    // one saturated sign throughout the 2 s.
    let k = 10;
    let course = |i: usize| {
        let (a, b) = (samples[i].position_m, samples[i + k].position_m);
        (b[1] - a[1]).atan2(b[0] - a[0])
    };
    let mut rates = Vec::new();
    for i in 0..n.saturating_sub(2 * k) {
        let z = samples[i + k].command[0];
        let saturated = (i..i + 2 * k).all(|j| {
            let c = samples[j].command[0];
            c.abs() >= 0.99 && c * z > 0.0
        });
        if saturated {
            rates.push(z.signum() * wrap(course(i + k) - course(i)).to_degrees() / (k as f64 * DT_S));
        }
    }
    let course_rate_saturated_deg_s = (!rates.is_empty()).then(|| rates.iter().sum::<f64>() / rates.len() as f64);
    let hit_steps: Vec<usize> = (1..n).filter(|&i| samples[i].goal_m != samples[i - 1].goal_m).collect();
    let t_steps = hit_steps.get(4).map(|&h| n - h);
    FlightFigures {
        samples: n,
        mean_ground_speed_mps,
        altitude_min_m,
        altitude_max_m,
        climb,
        course_rate_saturated_deg_s,
        course_rate_samples: rates.len(),
        t_steps,
        hits: hit_steps.len(),
    }
}

/// Flies `controller` on the coil (q = 1, calm, paper protocol) and returns
/// its samples and whether it completed.
pub fn fly_samples(
    model: &Path,
    controller: ControllerKind,
    seed: u64,
    start_pose: Option<([f64; 3], f64)>,
) -> Result<(Vec<Sample>, bool), IdentifyError> {
    let opts = FlyOptions {
        controller,
        seed,
        model: model.to_path_buf(),
        protocol: Protocol::Paper,
        start_pose,
        ..FlyOptions::default()
    };
    let mut samples = Vec::new();
    let report = fly(&opts, &mut |step| {
        let info = &step.result.info;
        let c = &info.mixed_command;
        samples.push(Sample {
            position_m: info.pose.position_m,
            goal_m: info.goal_position_m,
            command: [c[0], c[1], c[2], c[3]],
        });
    })?;
    Ok((samples, report.success))
}

/// One row of the comparison.
#[derive(Debug, Clone, Serialize)]
pub struct Criterion {
    pub controller: String,
    pub figure: String,
    pub logged: f64,
    pub simulated: f64,
    /// Allowed relative error.
    pub tolerance: f64,
    pub pass: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct IdentifyReport {
    pub criteria: Vec<Criterion>,
    pub logged: Vec<(String, FlightFigures)>,
    pub simulated: Vec<(String, FlightFigures)>,
    pub completed: Vec<(String, bool)>,
}

impl IdentifyReport {
    pub fn all_pass(&self) -> bool {
        self.criteria.iter().all(|c| c.pass)
    }
}

/// A climb bin is compared when the log has this many samples in it and a
/// rate of at least this magnitude (a relative criterion on a rate near zero
/// says nothing).
pub const CLIMB_MIN_SAMPLES: usize = 100;
pub const CLIMB_MIN_RATE_MPS: f64 = 0.2;

fn criterion(controller: &str, figure: String, logged: f64, simulated: f64, tolerance: f64) -> Criterion {
    let pass = simulated.is_finite() && ((simulated - logged) / logged).abs() <= tolerance;
    Criterion { controller: controller.into(), figure, logged, simulated, tolerance, pass }
}

/// The default log folder: `data/gazebo-logs` of the source tree.
pub fn default_logs_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/gazebo-logs")
}

/// Logged against simulated, for H-infinity and the original PID.
pub fn identify(model: &Path, logs_dir: &Path, seed: u64) -> Result<IdentifyReport, IdentifyError> {
    let mut report =
        IdentifyReport { criteria: Vec::new(), logged: Vec::new(), simulated: Vec::new(), completed: Vec::new() };
    for (name, file, kind) in
        [("hinf", "Hinf1_W0_B1.csv", ControllerKind::Hinf), ("pid", "PID1_W0_B1.csv", ControllerKind::Pid)]
    {
        let logged_samples = read_gazebo_csv(&logs_dir.join(file))?;
        let logged = figures(&logged_samples);
        // The original test did not reset the blimp between runs: each log
        // starts where the previous run ended (110 m, 76.9 m). Start there,
        // heading along the logged track's first second, so that the
        // altitude-error bins hold the same part of the flight.
        let (p0, p1) = (logged_samples[0].position_m, logged_samples[10].position_m);
        let start = (p0, (p1[1] - p0[1]).atan2(p1[0] - p0[0]));
        let (samples, completed) = fly_samples(model, kind, seed, Some(start))?;
        let sim = figures(&samples);
        let c = &mut report.criteria;
        c.push(criterion(
            name,
            "mean ground speed, m/s".into(),
            logged.mean_ground_speed_mps,
            sim.mean_ground_speed_mps,
            0.10,
        ));
        for (lb, sb) in logged.climb.iter().zip(&sim.climb) {
            if lb.samples >= CLIMB_MIN_SAMPLES && lb.climb_rate_mps.abs() >= CLIMB_MIN_RATE_MPS {
                let label = format!(
                    "climb rate at altitude error [{}, {}) m, m/s",
                    lb.altitude_error_lo_m, lb.altitude_error_hi_m
                );
                c.push(criterion(name, label, lb.climb_rate_mps, sb.climb_rate_mps, 0.20));
            }
        }
        if name == "pid" {
            // The PID log holds the cleaner saturated turns (the H-infinity
            // log's saturated samples mix both turn directions with mode
            // switches); both are printed in the figures.
            if let (Some(l), s) = (logged.course_rate_saturated_deg_s, sim.course_rate_saturated_deg_s) {
                c.push(criterion(
                    name,
                    "course rate at saturated rudder, deg/s".into(),
                    l,
                    s.unwrap_or(f64::NAN),
                    0.20,
                ));
            }
        }
        if name == "hinf" {
            if let Some(l) = logged.t_steps {
                let s = if completed { sim.t_steps.map(|t| t as f64).unwrap_or(f64::NAN) } else { f64::NAN };
                c.push(criterion(name, "T (steps from the 5th hit)".into(), l as f64, s, 0.15));
            }
        }
        report.logged.push((name.into(), logged));
        report.simulated.push((name.into(), sim));
        report.completed.push((name.into(), completed));
    }
    Ok(report)
}

impl std::fmt::Display for IdentifyReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "{:<5} {:<48} {:>9} {:>9} {:>6}  pass", "ctrl", "figure", "logged", "ours", "tol")?;
        for c in &self.criteria {
            writeln!(
                f,
                "{:<5} {:<48} {:>9.3} {:>9.3} {:>5.0}%  {}",
                c.controller,
                c.figure,
                c.logged,
                c.simulated,
                100.0 * c.tolerance,
                if c.pass { "yes" } else { "NO" }
            )?;
        }
        for ((name, l), (_, s)) in self.logged.iter().zip(&self.simulated) {
            let done = self.completed.iter().find(|(n, _)| n == name).map(|(_, d)| *d).unwrap_or(false);
            writeln!(
                f,
                "{name}: altitude {:.1}..{:.1} m logged, {:.1}..{:.1} m ours; waypoint changes {} logged, {} ours \
                 ({}); saturated-rudder course rate {} logged, {} ours",
                l.altitude_min_m,
                l.altitude_max_m,
                s.altitude_min_m,
                s.altitude_max_m,
                l.hits,
                s.hits,
                if done { "completed" } else { "not completed" },
                fmt_opt(l.course_rate_saturated_deg_s),
                fmt_opt(s.course_rate_saturated_deg_s)
            )?;
        }
        let failed = self.criteria.iter().filter(|c| !c.pass).count();
        write!(f, "{} of {} criteria met", self.criteria.len() - failed, self.criteria.len())
    }
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.1} deg/s")).unwrap_or_else(|| "-".into())
}
