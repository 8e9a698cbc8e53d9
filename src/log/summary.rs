//! The run summary recomputed from a log: the paper's T, L, E (through
//! `env::metrics`, as `fly` computes them), hits, outcome and integrity.
//! The CSV export and the comparison live in [`super::csv`] and [`super::diff`]
//! (re-exported here).

pub use super::csv::{write_csv, write_csv_to};
pub use super::diff::{first_difference, prefix};
use super::types::{Damage, EnvKind, EventKind, Integrity, RunLog, StepRecord};
use crate::env::metrics::{run_outcome, MeasuredWindow, RunEnd, WindowedMetrics};
use crate::text::value as fmt_value;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt;

/// How a run ended, as far as the log says: `fly`'s outcome
/// ([`run_outcome`], the one rule), or unknown when the log was cut before
/// the run's end.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Outcome {
    Success,
    Failure {
        reason: String,
    },
    /// The log is truncated and holds no success or failure event.
    Truncated,
    /// The log is damaged and what survived holds no success or failure
    /// event (it may have been in a skipped chunk).
    Damaged,
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Outcome::Success => f.write_str("success"),
            Outcome::Failure { reason } => write!(f, "failure ({reason})"),
            Outcome::Truncated => f.write_str("unknown (log truncated)"),
            Outcome::Damaged => f.write_str("unknown (log damaged)"),
        }
    }
}

/// The run summary recomputed from a log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplaySummary {
    pub env: EnvKind,
    pub controller: String,
    pub seed: u64,
    pub q: String,
    pub trajectory: String,
    /// Control steps in the log.
    pub steps: u64,
    /// The paper's T: control steps in the measured window
    /// ([`MeasuredWindow`]: blimp from the 5th hit on, turtle all), as `fly` reports it.
    pub t_steps: u64,
    /// Simulated time of the last step, s.
    pub sim_time_s: f64,
    /// L: mean distance to the active waypoint over the window, m (None
    /// when the window is empty: fewer hits than it starts at).
    pub mean_distance_m: Option<f64>,
    /// E: the paper's energy penalty of the mixed commands over the window (None when empty).
    pub energy: Option<f64>,
    /// Waypoint hits plus goals reached.
    pub hits: u64,
    pub outcome: Outcome,
    pub truncated: bool,
    /// Complete, truncated or damaged; a damaged log's figures are partial
    /// (computed over the steps that survived).
    pub integrity: Integrity,
    /// What was skipped, for a damaged log.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damage: Option<Damage>,
}

impl ReplaySummary {
    /// True when the figures cover only part of the run (chunks were skipped).
    pub fn partial(&self) -> bool {
        self.integrity == Integrity::Damaged
    }
}

impl fmt::Display for ReplaySummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let rows: [(&str, String); 12] = [
            ("env", self.env.to_string()),
            ("controller", self.controller.clone()),
            ("seed", self.seed.to_string()),
            ("q", self.q.clone()),
            ("trajectory", self.trajectory.clone()),
            ("T (control steps)", self.t_steps.to_string()),
            ("logged steps", self.steps.to_string()),
            ("sim time [s]", format!("{:.2}", self.sim_time_s)),
            (
                "L (mean distance) [m]",
                match self.mean_distance_m {
                    Some(_) => fmt_value(self.mean_distance_m, 3),
                    None => format!(
                        "{} (fewer than {} hits)",
                        fmt_value(None, 0),
                        MeasuredWindow::for_env(self.env).from_hit
                    ),
                },
            ),
            ("E (energy penalty)", fmt_value(self.energy, 4)),
            ("hits", self.hits.to_string()),
            ("outcome", self.outcome.to_string()),
        ];
        let w = rows.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
        for (k, v) in rows {
            writeln!(f, "{k:<w$}  {v}")?;
        }
        let state = match (self.integrity, self.truncated) {
            (Integrity::Complete, _) => "complete",
            (Integrity::Truncated, _) => "TRUNCATED (read up to the last complete chunk)",
            (Integrity::Damaged, false) => "DAMAGED (the summary is PARTIAL: computed over the steps that survived)",
            (Integrity::Damaged, true) => {
                "DAMAGED and TRUNCATED (the summary is PARTIAL: computed over the steps that survived)"
            }
        };
        write!(f, "{:<w$}  {state}", "log")?;
        if let Some(d) = &self.damage {
            for c in &d.skipped_chunks {
                write!(f, "\n{:<w$}  offset {}: {}", "skipped chunk", c.offset, c.reason)?;
            }
            if !d.missing_steps.is_empty() {
                let r: Vec<String> = d.missing_steps.iter().map(|r| r.to_string()).collect();
                write!(f, "\n{:<w$}  {}", "missing steps", r.join(", "))?;
            }
            for o in &d.other {
                write!(f, "\n{:<w$}  {o}", "damage")?;
            }
        }
        Ok(())
    }
}

/// The paper's energy penalty of the mixed commands, averaged over `steps`
/// (every one of them; see [`WindowedMetrics`] for the definitions). None without steps.
pub fn paper_energy(env: EnvKind, steps: &[StepRecord]) -> Option<f64> {
    let mut w = WindowedMetrics::new(env, MeasuredWindow { from_hit: 0 });
    for s in steps {
        w.add(s.distance_to_waypoint_m, &s.mixed, false);
    }
    w.metrics().measured_energy()
}

/// The run summary recomputed from a log: T, L and E through
/// [`WindowedMetrics`] over the environment's [`MeasuredWindow`], exactly as
/// `fly` measures them; hits, outcome and the log's integrity.
pub fn summarize(log: &RunLog) -> ReplaySummary {
    let mut hit_steps: BTreeMap<u64, usize> = BTreeMap::new();
    let mut hits = 0u64;
    let mut end = RunEnd::StepLimit;
    for e in &log.events {
        match &e.kind {
            EventKind::WaypointHit { .. } | EventKind::GoalReached { .. } => {
                hits += 1;
                *hit_steps.entry(e.step).or_default() += 1;
            }
            EventKind::Success => end = RunEnd::Success,
            EventKind::Failure { reason } => end = RunEnd::Failure(reason.clone()),
            _ => {}
        }
    }
    let m = &log.metadata;
    let measured_window = MeasuredWindow::for_env(m.env);
    let mut window = WindowedMetrics::new(m.env, measured_window);
    for s in &log.steps {
        window.add(s.distance_to_waypoint_m, &s.mixed, hit_steps.contains_key(&s.step));
    }
    let metrics = window.metrics();
    // A complete log without a terminal event is a run that stopped at its
    // step limit; a truncated or damaged one may have lost its end.
    let outcome = match (&end, log.truncated, log.damage.is_damaged()) {
        (RunEnd::StepLimit, true, _) => Outcome::Truncated,
        (RunEnd::StepLimit, false, true) => Outcome::Damaged,
        _ => match run_outcome(&end, measured_window, hits as usize, &metrics) {
            Ok(()) => Outcome::Success,
            Err(reason) => Outcome::Failure { reason },
        },
    };
    ReplaySummary {
        t_steps: metrics.t_steps,
        env: m.env,
        controller: m.controller.clone(),
        seed: m.seed,
        q: m.q.clone(),
        trajectory: m.trajectory.clone(),
        steps: log.steps.len() as u64,
        sim_time_s: log.steps.last().map(|s| s.time_s).unwrap_or(0.0),
        mean_distance_m: metrics.measured_l_m(),
        energy: metrics.measured_energy(),
        hits,
        outcome,
        truncated: log.truncated,
        integrity: log.integrity(),
        damage: log.damage.is_damaged().then(|| log.damage.clone()),
    }
}
