//! The cost of logging, for `blimpsim bench`.

use super::synthetic::SyntheticRun;
use super::types::EnvKind;
use super::writer::{LogOptions, RunLogWriter};
use super::LogError;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// What [`bench_logging_overhead`] measured.
#[derive(Debug, Clone, Serialize)]
pub struct LoggingBench {
    pub env: EnvKind,
    pub steps: u64,
    /// Wall time per logged step (write_step + its events, flushes and the
    /// final summary included), microseconds.
    pub per_step_us: f64,
    /// File size per step, bytes.
    pub bytes_per_step: f64,
}

/// Logs `steps` synthetic steps of `env` to a file in `dir` (removed
/// afterwards) and reports the per-step cost. The steps are generated before
/// the clock starts, so only the writer is timed. Compare `per_step_us` with
/// the simulation's time per control step.
pub fn bench_logging_overhead(dir: &Path, env: EnvKind, steps: u64) -> Result<LoggingBench, LogError> {
    let mut g = SyntheticRun::new(env, 1);
    let metadata = g.metadata();
    let records: Vec<_> = (0..steps).map(|_| g.next_step()).collect();
    let path = dir.join(format!("blimpsim-log-bench-{}-{}.mcap", env.as_str(), std::process::id()));

    let start = Instant::now();
    let mut w = RunLogWriter::create_with_options(&path, &metadata, LogOptions::default())?;
    for (s, events) in &records {
        for e in events {
            w.write_event(e)?;
        }
        w.write_step(s)?;
    }
    w.finish()?;
    let elapsed = start.elapsed().as_secs_f64();

    let bytes = std::fs::metadata(&path).map_err(|source| LogError::Io { path: path.clone(), source })?.len();
    let _ = std::fs::remove_file(&path);
    let n = steps.max(1) as f64;
    Ok(LoggingBench { env, steps, per_step_us: elapsed * 1e6 / n, bytes_per_step: bytes as f64 / n })
}
