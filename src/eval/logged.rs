//! Flights recorded as run logs: `fly --log` and the re-run behind
//! `replay --verify`.
//!
//! The log's metadata carries the resolved [`FlyOptions`] as its `config`,
//! so a log alone is enough to fly the same run again; determinism by seed
//! makes that re-run reproduce every message bit for bit.

use super::controllers::EnvKind;
use super::fly::{fly, FlyError, FlyOptions, FlyReport, FlyStep};
use crate::log::{self, FileDigest, RecordBuilder, RunLog, RunLogWriter, RunMetadata};
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum LoggedFlyError {
    #[error(transparent)]
    Fly(#[from] FlyError),
    #[error(transparent)]
    Log(#[from] log::LogError),
    #[error("the log's configuration is not a blimpsim fly run (config: {config})")]
    Config { config: String, source: serde_json::Error },
    /// Checked before the log is created, so the message names the model and
    /// not the log it would have been digested into.
    #[error("cannot load MuJoCo model {}: file not found", .0.display())]
    ModelNotFound(std::path::PathBuf),
}

/// The metadata record of a flight: the command line and the whole options.
pub fn metadata(opts: &FlyOptions, command_line: Vec<String>) -> Result<RunMetadata, LoggedFlyError> {
    let mut m = RunMetadata::new(command_line, opts.seed, opts.env, opts.controller.as_str());
    m.q = opts.q().to_string();
    m.trajectory = match opts.env {
        EnvKind::Blimp => {
            serde_json::to_value(opts.trajectory).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default()
        }
        EnvKind::Turtle => "random-goals".into(),
    };
    if opts.env == EnvKind::Blimp {
        m.wind_mean_mps = Some(opts.wind_mps);
        m.buoyancy_level = Some(opts.buoyancy);
        m.model = Some(FileDigest::of_file(&opts.model)?);
        m.plant = Some(opts.plant_name()?);
    }
    m.config =
        serde_json::to_value(opts).map_err(|source| LoggedFlyError::Config { config: format!("{opts:?}"), source })?;
    Ok(m)
}

/// Where a flight's records go.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Keep {
    /// Return the whole run log (for `--verify` and tests).
    InMemory,
    /// Only write the file (the returned log holds the metadata alone).
    FileOnly,
}

/// Flies `opts`, returning the report and the run log; writes the log to
/// `path` as it goes when given. On a failure mid-run the file is finished
/// (everything already written stays readable) before the error returns.
pub fn fly_logged(
    opts: &FlyOptions,
    command_line: Vec<String>,
    path: Option<&Path>,
    keep: Keep,
) -> Result<(FlyReport, RunLog), LoggedFlyError> {
    if opts.env == EnvKind::Blimp && !opts.model.is_file() {
        return Err(LoggedFlyError::ModelNotFound(opts.model.clone()));
    }
    let meta = metadata(opts, command_line)?;
    let mut writer = match path {
        Some(p) => Some(RunLogWriter::create(p, &meta)?),
        None => None,
    };
    let mut builder = RecordBuilder::new(opts.env);
    let mut run = RunLog::new(meta);
    let mut pending = vec![builder.start_episode()];
    let mut write_error: Option<log::LogError> = None;
    let result = fly(opts, &mut |step: &FlyStep<'_>| {
        let (record, events) = builder.record(&step.result.info, step.observation, step.waypoints);
        pending.extend(events);
        if step.result.done() {
            pending.push(builder.end_episode());
        }
        if let (Some(w), None) = (writer.as_mut(), &write_error) {
            let written = w.write_step(&record).and_then(|_| pending.iter().try_for_each(|e| w.write_event(e)));
            if let Err(e) = written {
                write_error = Some(e);
            }
        }
        if keep == Keep::InMemory {
            run.steps.push(record);
            run.events.append(&mut pending);
        } else {
            pending.clear();
        }
    });
    let finished = writer.map(|w| w.finish());
    let report = result?;
    if let Some(e) = write_error {
        return Err(e.into());
    }
    if let Some(done) = finished {
        done?;
    }
    Ok((report, run))
}

/// The re-run for `replay --verify`: flies the logged configuration again.
pub fn rerun(meta: &RunMetadata) -> Result<RunLog, LoggedFlyError> {
    let opts: FlyOptions = serde_json::from_value(meta.config.clone())
        .map_err(|source| LoggedFlyError::Config { config: meta.config.to_string(), source })?;
    let (_, run) = fly_logged(&opts, meta.command_line.clone(), None, Keep::InMemory)?;
    Ok(run)
}
