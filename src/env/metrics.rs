//! Run metrics (T, L, E), the window they are measured over, and the
//! paper's relative score b_score.
//!
//! This is the one definition: the coil run, `fly` (every trajectory and
//! the turtle) and `replay` (from a log) all feed [`WindowedMetrics`].

use super::blimp_task::blimp_energy;
use super::turtle::turtle_energy;
use super::{turtle_actions, EnvKind};
use serde::{Deserialize, Serialize};

/// Which control steps T, L and E measure: from the step of the
/// `from_hit`-th waypoint hit (or goal reached) on, that step included;
/// `from_hit = 0` measures every step. With fewer hits the window is empty
/// (T = 0, and L and E have no value: see [`RunMetrics::measured_l_m`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct MeasuredWindow {
    pub from_hit: usize,
}

impl MeasuredWindow {
    /// The blimp tests (coil and random waypoints): from the 5th hit on. The
    /// approach from the start position to the first waypoints is not
    /// tracking and would dominate L otherwise.
    pub const BLIMP: Self = Self { from_hit: 5 };
    /// The turtle test: the whole episode.
    pub const TURTLE: Self = Self { from_hit: 0 };

    pub fn for_env(env: EnvKind) -> Self {
        match env {
            EnvKind::Blimp => Self::BLIMP,
            EnvKind::Turtle => Self::TURTLE,
        }
    }
}

/// T, L and E over a run's [`MeasuredWindow`]: fed every control step in order.
#[derive(Debug, Clone)]
pub struct WindowedMetrics {
    env: EnvKind,
    window: MeasuredWindow,
    hits: usize,
    acc: MetricsAccumulator,
}

impl WindowedMetrics {
    pub fn new(env: EnvKind, window: MeasuredWindow) -> Self {
        let channels = match env {
            EnvKind::Blimp => 4,
            EnvKind::Turtle => 2,
        };
        Self { env, window, hits: 0, acc: MetricsAccumulator::new(channels) }
    }

    /// The environment's own window.
    pub fn for_env(env: EnvKind) -> Self {
        Self::new(env, MeasuredWindow::for_env(env))
    }

    /// One control step: the distance to the waypoint (goal) active during
    /// it, the normalised mixed command, and whether that waypoint was hit
    /// (goal reached) in it.
    pub fn add(&mut self, distance_m: f64, mixed: &[f64], hit: bool) {
        if hit {
            self.hits += 1;
        }
        if self.hits < self.window.from_hit {
            return;
        }
        match self.env {
            EnvKind::Blimp => self.acc.add(distance_m, mixed),
            EnvKind::Turtle => {
                // The turtle's E is in physical units (m/s, rad/s).
                let v = turtle_actions::normalised_to_v(mixed.first().copied().unwrap_or(0.0));
                let w = turtle_actions::normalised_to_omega(mixed.get(1).copied().unwrap_or(0.0));
                self.acc.add(distance_m, &[v, w]);
            }
        }
    }

    /// Hits (goals reached) so far.
    pub fn hits(&self) -> usize {
        self.hits
    }

    /// T, L, E of the window (zeros while it is empty; see [`RunMetrics::is_empty`]).
    pub fn metrics(&self) -> RunMetrics {
        let mut m = self.acc.metrics();
        m.energy = match (self.env, m.t_steps) {
            (_, 0) => 0.0,
            (EnvKind::Blimp, _) => m.energy,
            (EnvKind::Turtle, _) => turtle_energy(m.mean_abs_command[0], m.mean_abs_command[1]),
        };
        m
    }
}

/// T, L, E of a measured stretch of a blimp run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct RunMetrics {
    /// Control steps measured (T).
    pub t_steps: u64,
    /// Mean 3-D distance to the active waypoint (L), m.
    pub l_m: f64,
    /// The paper's blimp energy penalty (E) of the mixed command.
    pub energy: f64,
    /// Mean |command| per channel: blimp (zeta, eta, epsilon, delta),
    /// normalised; turtle (v in m/s, omega in rad/s).
    pub mean_abs_command: Vec<f64>,
}

impl RunMetrics {
    /// No step was measured (fewer hits than the window starts at).
    pub fn is_empty(&self) -> bool {
        self.t_steps == 0
    }

    /// L, or None when the window is empty (a mean over no steps has no value).
    pub fn measured_l_m(&self) -> Option<f64> {
        (!self.is_empty()).then_some(self.l_m)
    }

    /// E, or None when the window is empty.
    pub fn measured_energy(&self) -> Option<f64> {
        (!self.is_empty()).then_some(self.energy)
    }
}

/// How a test run ended, as its terminal event says: the task's success
/// (coil: 19 hits in time; turtle test: every goal reached), a failure
/// (time limit, ground, divergence, goals missed), or neither.
#[derive(Debug, Clone, PartialEq)]
pub enum RunEnd {
    Success,
    Failure(String),
    /// The run stopped at its step limit without either: random waypoints
    /// have no completion criterion.
    StepLimit,
}

/// The one outcome rule of a test run, shared by `fly`, `replay` and the
/// sweeps: the terminal event decides; without one (random waypoints at
/// their step limit) the run succeeds when its measured window was reached
/// and fails otherwise, so a success always has T, L and E. Ok is success,
/// Err the failure's reason.
pub fn run_outcome(end: &RunEnd, window: MeasuredWindow, hits: usize, metrics: &RunMetrics) -> Result<(), String> {
    match end {
        RunEnd::Success => Ok(()),
        RunEnd::Failure(reason) => Err(reason.clone()),
        RunEnd::StepLimit if !metrics.is_empty() => Ok(()),
        RunEnd::StepLimit => Err(format!(
            "{hits} hits at the step limit, fewer than the {} the measured window starts at: nothing measured",
            window.from_hit
        )),
    }
}

/// Running sums for [`RunMetrics`].
#[derive(Debug, Clone)]
pub struct MetricsAccumulator {
    steps: u64,
    sum_distance_m: f64,
    sum_abs: Vec<f64>,
}

impl MetricsAccumulator {
    pub fn new(channels: usize) -> Self {
        Self { steps: 0, sum_distance_m: 0.0, sum_abs: vec![0.0; channels] }
    }

    pub fn add(&mut self, distance_m: f64, command: &[f64]) {
        self.steps += 1;
        self.sum_distance_m += distance_m;
        for (s, c) in self.sum_abs.iter_mut().zip(command) {
            *s += c.abs();
        }
    }

    pub fn metrics(&self) -> RunMetrics {
        let n = self.steps.max(1) as f64;
        let mean_abs: Vec<f64> = self.sum_abs.iter().map(|s| s / n).collect();
        let energy = if mean_abs.len() == 4 && self.steps > 0 {
            blimp_energy(&[mean_abs[0], mean_abs[1], mean_abs[2], mean_abs[3]])
        } else {
            0.0
        };
        RunMetrics {
            t_steps: self.steps,
            l_m: if self.steps > 0 { self.sum_distance_m / n } else { 0.0 },
            energy,
            mean_abs_command: mean_abs,
        }
    }
}

/// One trial of a controller for b_score (L is ignored by the turtle weights).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    pub success: bool,
    pub t_steps: f64,
    pub l_m: f64,
    pub energy: f64,
}

/// Weights of the b_score terms.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BScoreWeights {
    pub t: f64,
    pub e: f64,
    pub l: f64,
}

impl BScoreWeights {
    /// Turtle: 100 (1 - T_i / sum T - E_i / sum E).
    pub const TURTLE: Self = Self { t: 1.0, e: 1.0, l: 0.0 };
    /// Blimp: 100 (1 - 3 T_i / sum T - E_i / sum E - L_i / sum L).
    pub const BLIMP: Self = Self { t: 3.0, e: 1.0, l: 1.0 };
}

/// One controller's row of a b_score table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BScoreRow {
    pub name: String,
    pub successes: usize,
    pub failures: usize,
    /// Means over the successful trials (None when there are none).
    pub mean_t_steps: Option<f64>,
    pub mean_l_m: Option<f64>,
    pub mean_energy: Option<f64>,
    pub b_score: Option<f64>,
}

/// The paper's b_score of each controller against the others.
///
/// Failed trials are excluded and counted. T_i, L_i, E_i are the controller's
/// means over its successful trials; the sums run over **all successful
/// trials of all controllers compared**. With these sums the formula
/// reproduces the paper's wind and buoyancy tables to 0.01 (summing the
/// controllers' means instead does not).
pub fn b_scores(controllers: &[(&str, &[Trial])], w: BScoreWeights) -> Vec<BScoreRow> {
    let ok = |t: &&Trial| t.success;
    let (mut st, mut sl, mut se) = (0.0, 0.0, 0.0);
    for (_, trials) in controllers {
        for t in trials.iter().filter(ok) {
            st += t.t_steps;
            sl += t.l_m;
            se += t.energy;
        }
    }
    let frac = |x: f64, sum: f64, weight: f64| {
        if weight == 0.0 || sum == 0.0 {
            0.0
        } else {
            weight * x / sum
        }
    };
    controllers
        .iter()
        .map(|(name, trials)| {
            let good: Vec<&Trial> = trials.iter().filter(ok).collect();
            let n = good.len();
            let mean = |f: fn(&Trial) -> f64| (n > 0).then(|| good.iter().map(|t| f(t)).sum::<f64>() / n as f64);
            let (mt, ml, me) = (mean(|t| t.t_steps), mean(|t| t.l_m), mean(|t| t.energy));
            let b = match (mt, ml, me) {
                (Some(t), Some(l), Some(e)) => {
                    Some(100.0 * (1.0 - frac(t, st, w.t) - frac(e, se, w.e) - frac(l, sl, w.l)))
                }
                _ => None,
            };
            BScoreRow {
                name: name.to_string(),
                successes: n,
                failures: trials.len() - n,
                mean_t_steps: mt,
                mean_l_m: ml,
                mean_energy: me,
                b_score: b,
            }
        })
        .collect()
}
