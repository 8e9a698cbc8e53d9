//! `blimpsim replay`: summary, CSV export and bit-exact verification of a log.

use super::reader::read_log;
use super::summary::{first_difference, prefix, summarize, write_csv, ReplaySummary};
use super::types::{RunLog, RunMetadata};
use super::LogError;
use serde::Serialize;
use std::fmt;
use std::path::{Path, PathBuf};

/// Re-runs a logged configuration and returns the log the re-run produced.
/// The simulation lives above this module, so the CLI hands it in.
pub type Rerun<'a> = &'a dyn Fn(&RunMetadata) -> anyhow::Result<RunLog>;

#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error(transparent)]
    Log(#[from] LogError),
    #[error("--verify needs to re-run the simulation, and re-running is not available in this build yet (no re-run function is wired into `replay`); nothing was verified")]
    RerunUnavailable,
    #[error("re-running the logged configuration failed: {0}")]
    Rerun(String),
}

/// The result of `--verify`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "result", rename_all = "snake_case")]
pub enum Verification {
    /// Every step and event of the log was reproduced bit for bit.
    Identical { steps: usize, events: usize, prefix_of_rerun: bool },
    /// The first message that differs.
    Differs { first_difference: String },
}

#[derive(Debug, Clone, Serialize)]
pub struct ReplayReport {
    pub path: PathBuf,
    pub summary: ReplaySummary,
    /// Where the CSV went and how many rows it has.
    pub csv: Option<(PathBuf, usize)>,
    pub verification: Option<Verification>,
}

impl ReplayReport {
    /// The first difference, when verification failed.
    pub fn verify_failure(&self) -> Option<&str> {
        match &self.verification {
            Some(Verification::Differs { first_difference }) => Some(first_difference),
            _ => None,
        }
    }
}

impl fmt::Display for ReplayReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "replay of {}", self.path.display())?;
        write!(f, "{}", self.summary)?;
        if let Some((p, rows)) = &self.csv {
            write!(f, "\ncsv: {rows} rows written to {}", p.display())?;
        }
        match &self.verification {
            None => {}
            Some(Verification::Identical { steps, events, prefix_of_rerun }) => {
                write!(f, "\nverify: OK, {steps} steps and {events} events reproduced bit-exactly")?;
                if *prefix_of_rerun {
                    write!(f, " (the log is truncated: compared with the same prefix of the re-run)")?;
                }
            }
            Some(Verification::Differs { first_difference }) => {
                write!(f, "\nverify: FAILED, first difference: {first_difference}")?;
            }
        }
        Ok(())
    }
}

/// Reads the log at `path`, recomputes its summary, optionally writes the
/// CSV, and with `verify` re-runs it through `rerun` and compares every
/// message. `verify` without a `rerun` is an error, never a silent pass.
/// Before re-running, the model and policy files are checked against the
/// logged SHA-256.
pub fn run(path: &Path, csv: Option<&Path>, verify: bool, rerun: Option<Rerun>) -> Result<ReplayReport, ReplayError> {
    if verify && rerun.is_none() {
        return Err(ReplayError::RerunUnavailable);
    }
    let log = read_log(path)?;
    let summary = summarize(&log);
    let csv = match csv {
        Some(p) => {
            write_csv(&log, p)?;
            Some((p.to_path_buf(), log.steps.len()))
        }
        None => None,
    };
    let verification = match (verify, rerun) {
        (true, Some(rerun)) => Some(verify_log(&log, rerun)?),
        _ => None,
    };
    Ok(ReplayReport { path: path.to_path_buf(), summary, csv, verification })
}

/// Re-runs `log`'s configuration and compares the result message by message.
pub fn verify_log(log: &RunLog, rerun: Rerun) -> Result<Verification, ReplayError> {
    let m = &log.metadata;
    for f in m.model.iter().chain(m.policy.iter()) {
        f.check_unchanged()?;
    }
    let again = rerun(m).map_err(|e| ReplayError::Rerun(format!("{e:#}")))?;
    let (again, prefix_of_rerun) = if log.truncated && again.steps.len() > log.steps.len() {
        (prefix(&again, log.steps.len()), true)
    } else {
        (again, false)
    };
    Ok(match first_difference(log, &again) {
        None => Verification::Identical { steps: log.steps.len(), events: log.events.len(), prefix_of_rerun },
        Some(d) => Verification::Differs { first_difference: d },
    })
}
