//! Run metrics (T, L, E) and the paper's relative score b_score.

use super::blimp_task::blimp_energy;
use serde::{Deserialize, Serialize};

/// T, L, E of a measured stretch of a blimp run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct RunMetrics {
    /// Control steps measured (T).
    pub t_steps: u64,
    /// Mean 3-D distance to the active waypoint (L), m.
    pub l_m: f64,
    /// The paper's blimp energy penalty (E) of the mixed command.
    pub energy: f64,
    /// Mean |command| per channel (zeta, eta, epsilon, delta).
    pub mean_abs_command: Vec<f64>,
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
            let mean = |f: fn(&Trial) -> f64| {
                (n > 0).then(|| good.iter().map(|t| f(t)).sum::<f64>() / n as f64)
            };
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
