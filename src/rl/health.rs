//! Is the learner learning? Two rules over the per-epoch metrics that tell
//! a dead or dying learner from a slow one, judged after every epoch.
//!
//! - **Dead critic**: from epoch `ev_from_epoch` (0-based) on, the mean
//!   explained variance of the last `ev_window` epochs is below
//!   `ev_threshold` (a NaN explained variance, i.e. constant targets,
//!   counts as 0). A critic that explains less than 30 % of the variance of
//!   its own targets after ten epochs credits an action with little more
//!   than the rewards of the next 1 / (1 - gamma lambda) steps (about nine
//!   on the blimp), and the actor learns only the immediate reward terms.
//! - **Hits fall while the return rises**: with W = `hits_window`, from
//!   epoch 2W - 1 on, compare the last W epochs (L) with the earlier
//!   W-epoch window of most waypoint hits (P, ending at least W epochs
//!   before the last one). The rule fires when L's mean hits are below P's
//!   by more than both `hits_min_drop` of P's mean and `hits_sigmas`
//!   standard errors of the difference of two W-epoch means of Poisson
//!   counts, sqrt((mean_P + mean_L) / W), while L's mean return is above
//!   P's. The return then rewards something other than the task: on the
//!   blimp, the per-step servo-agreement bonus of a learner that cannot
//!   see the hits.
//!
//! The bundled blimp H-infinity-PPO run of the old paper preset (45
//! epochs, explained variance 0.000 from epoch 23) fires both: the critic
//! from epoch 10 (0.074 over epochs 8-10), the hits from epoch 30 (21.5 an
//! epoch over epochs 21-30 against 25.9 over 6-15, the return 57 % up). Its
//! PID-PPO run (explained variance 0.88-0.98) fires only the hits rule, at
//! epochs 41-43 (1.8 hits an epoch against 3.4).

use super::metrics::EpochMetrics;
use serde::{Deserialize, Serialize};

/// The thresholds of the two rules (TOML table `[health]` of a config;
/// any key may be left out).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HealthRules {
    /// Dead critic: the mean explained variance of the last `ev_window`
    /// epochs below this...
    pub ev_threshold: f64,
    /// ...at any epoch from this one (0-based) on.
    pub ev_from_epoch: usize,
    pub ev_window: usize,
    /// Hits fall while the return rises: windows of this many epochs...
    pub hits_window: usize,
    /// ...a fall of more than this fraction of the best window's mean hits...
    pub hits_min_drop: f64,
    /// ...and more than this many standard errors.
    pub hits_sigmas: f64,
}

impl Default for HealthRules {
    fn default() -> Self {
        Self {
            ev_threshold: 0.3,
            ev_from_epoch: 10,
            ev_window: 3,
            hits_window: 10,
            hits_min_drop: 0.15,
            hits_sigmas: 2.0,
        }
    }
}

impl HealthRules {
    pub fn validate(&self) -> Result<(), String> {
        if !self.ev_threshold.is_finite() || !self.hits_min_drop.is_finite() || !self.hits_sigmas.is_finite() {
            return Err("health: ev_threshold, hits_min_drop and hits_sigmas must be finite".into());
        }
        if self.ev_window == 0 || self.hits_window == 0 {
            return Err("health: ev_window and hits_window must be at least 1".into());
        }
        Ok(())
    }
}

/// Which rule fired.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HealthIssue {
    CriticDead,
    HitsFallReturnRises,
}

/// One rule's verdict over a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HealthFlag {
    pub issue: HealthIssue,
    /// The first epoch (0-based) at which it fired.
    pub first_epoch: usize,
    /// How many epochs it held at.
    pub epochs: usize,
    /// It still held at the last epoch.
    pub at_end: bool,
    /// What it saw at its first epoch.
    pub message: String,
}

/// The `health` entry of training.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HealthReport {
    /// No rule fired at any epoch.
    pub healthy: bool,
    pub flags: Vec<HealthFlag>,
    pub rules: HealthRules,
}

/// The rules judged at every epoch of `rows` (a run's metrics in order).
pub fn assess(rows: &[EpochMetrics], rules: &HealthRules) -> HealthReport {
    let mut flags: Vec<HealthFlag> = Vec::new();
    for k in 0..rows.len() {
        let seen = &rows[..=k];
        for (issue, message) in [critic_dead(seen, rules), hits_fall(seen, rules)].into_iter().flatten() {
            match flags.iter_mut().find(|f| f.issue == issue) {
                Some(f) => {
                    f.epochs += 1;
                    f.at_end = k + 1 == rows.len();
                }
                None => flags.push(HealthFlag {
                    issue,
                    first_epoch: rows[k].epoch,
                    epochs: 1,
                    at_end: k + 1 == rows.len(),
                    message,
                }),
            }
        }
    }
    HealthReport { healthy: flags.is_empty(), flags, rules: rules.clone() }
}

fn mean_of(rows: &[EpochMetrics], f: impl Fn(&EpochMetrics) -> f64) -> f64 {
    rows.iter().map(f).sum::<f64>() / rows.len().max(1) as f64
}

/// The dead-critic rule at the last epoch of `rows`.
fn critic_dead(rows: &[EpochMetrics], r: &HealthRules) -> Option<(HealthIssue, String)> {
    let last = rows.last()?;
    if last.epoch < r.ev_from_epoch {
        return None;
    }
    let window = &rows[rows.len().saturating_sub(r.ev_window)..];
    let ev = mean_of(window, |m| if m.explained_variance.is_finite() { m.explained_variance } else { 0.0 });
    (ev < r.ev_threshold).then(|| {
        (
            HealthIssue::CriticDead,
            format!(
                "critic dead at epoch {}: explained variance {:.3} over the last {} epochs (threshold {}); \
                 value std {:.2} against a target std of {:.2}",
                last.epoch,
                ev,
                window.len(),
                r.ev_threshold,
                last.value_std,
                last.target_std
            ),
        )
    })
}

/// The hits-fall-while-the-return-rises rule at the last epoch of `rows`.
fn hits_fall(rows: &[EpochMetrics], r: &HealthRules) -> Option<(HealthIssue, String)> {
    let w = r.hits_window;
    let n = rows.len();
    if n < 2 * w {
        return None;
    }
    let hits = |s: &[EpochMetrics]| mean_of(s, |m| m.hits as f64);
    let ret = |s: &[EpochMetrics]| mean_of(s, |m| m.episode_return);
    let last = &rows[n - w..];
    // The earlier window of most hits (the first on a tie), ending before `last` starts.
    let best = (0..=n - 2 * w).map(|start| &rows[start..start + w]).fold(None::<&[EpochMetrics]>, |b, s| match b {
        Some(b) if hits(b) >= hits(s) => Some(b),
        _ => Some(s),
    })?;
    let (hp, hl) = (hits(best), hits(last));
    let margin = (r.hits_min_drop * hp).max(r.hits_sigmas * ((hp + hl) / w as f64).sqrt());
    (hp - hl > margin && ret(last) > ret(best)).then(|| {
        (
            HealthIssue::HitsFallReturnRises,
            format!(
                "hits fall while the return rises at epoch {}: {:.1} hits an epoch over epochs {}-{} against {:.1} \
                 over {}-{}, while the mean return rose from {:.1} to {:.1}",
                rows[n - 1].epoch,
                hl,
                last[0].epoch,
                rows[n - 1].epoch,
                hp,
                best[0].epoch,
                best[w - 1].epoch,
                ret(best),
                ret(last)
            ),
        )
    })
}
