//! Running statistics of the value targets, for a critic that regresses
//! standardised targets ([`super::config::ValueNorm`]).

use serde::{Deserialize, Serialize};

/// The targets' running mean and second moment. The identity (mean 0,
/// std 1) until the first update, and for `value_norm = "off"`:
/// normalising and denormalising are then exact no-ops.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ValueStats {
    pub mean: f64,
    pub second_moment: f64,
    /// Updated at least once (the first update takes the targets' moments whole).
    pub updated: bool,
}

/// The smallest std the statistics divide by (constant targets).
const MIN_STD: f64 = 1e-6;

impl Default for ValueStats {
    fn default() -> Self {
        Self { mean: 0.0, second_moment: 1.0, updated: false }
    }
}

impl ValueStats {
    pub fn std(&self) -> f64 {
        (self.second_moment - self.mean * self.mean).max(0.0).sqrt().max(MIN_STD)
    }

    /// Moves the statistics toward the moments of `targets` by `rate`.
    pub fn update(&mut self, targets: &[f64], rate: f64) {
        if targets.is_empty() {
            return;
        }
        let n = targets.len() as f64;
        let m = targets.iter().sum::<f64>() / n;
        let s = targets.iter().map(|t| t * t).sum::<f64>() / n;
        let rate = if self.updated { rate } else { 1.0 };
        self.mean += rate * (m - self.mean);
        self.second_moment += rate * (s - self.second_moment);
        self.updated = true;
    }

    pub fn normalise(&self, target: f64) -> f64 {
        (target - self.mean) / self.std()
    }

    pub fn denormalise(&self, output: f64) -> f64 {
        self.mean + self.std() * output
    }
}
