//! The cost of logging, for `blimpsim bench`.

use super::synthetic::SyntheticRun;
use super::types::{EnvKind, EventRecord, StepRecord};
use super::writer::{LogOptions, RunLogWriter};
use super::LogError;
use serde::Serialize;
use std::path::Path;
use std::time::{Duration, Instant};

/// What [`bench_logging_overhead`] measured.
#[derive(Debug, Clone, Serialize)]
pub struct LoggingBench {
    pub env: EnvKind,
    pub steps: u64,
    /// All the work of logging a step on one thread (validation, JSON,
    /// zstd, I/O, flushes and the final summary), microseconds: the CPU cost.
    pub encode_us_per_step: f64,
    /// Time the simulation thread spends in `write_step`/`write_event` with
    /// the default background writer, microseconds per step, while it does
    /// `sim_step_us` of other work per step (as a simulation would), the
    /// final `finish` included.
    pub caller_us_per_step: f64,
    /// The simulated step time used for `caller_us_per_step`, microseconds.
    pub sim_step_us: f64,
    /// File size per step, bytes.
    pub bytes_per_step: f64,
}

fn log_all(
    path: &Path,
    records: &[(StepRecord, Vec<EventRecord>)],
    meta: &super::types::RunMetadata,
    options: LogOptions,
    sim_work: Duration,
) -> Result<Duration, LogError> {
    let mut spent = Duration::ZERO;
    let t = Instant::now();
    let mut w = RunLogWriter::create_with_options(path, meta, options)?;
    spent += t.elapsed();
    for (s, events) in records {
        // Stand-in for the simulation step: the background writer runs meanwhile.
        let busy = Instant::now();
        while busy.elapsed() < sim_work {
            std::hint::spin_loop();
        }
        let t = Instant::now();
        for e in events {
            w.write_event(e)?;
        }
        w.write_step(s)?;
        spent += t.elapsed();
    }
    let t = Instant::now();
    w.finish()?;
    Ok(spent + t.elapsed())
}

/// Logs `steps` synthetic steps of `env` to files in `dir` (removed
/// afterwards): once on the caller's thread to get the full CPU cost per
/// step, once with the background writer and `sim_step_us` of busy work per
/// step to get the time the simulation loop loses. The steps are generated
/// before the clock starts. Compare both with the simulation's time per
/// control step.
pub fn bench_logging_overhead(dir: &Path, env: EnvKind, steps: u64, sim_step_us: f64) -> Result<LoggingBench, LogError> {
    let mut g = SyntheticRun::new(env, 1);
    let meta = g.metadata();
    let records: Vec<_> = (0..steps).map(|_| g.next_step()).collect();
    let path = dir.join(format!("blimpsim-log-bench-{}-{}.mcap", env.as_str(), std::process::id()));
    let n = steps.max(1) as f64;

    let inline = LogOptions { background: false, ..LogOptions::default() };
    let encode = log_all(&path, &records, &meta, inline, Duration::ZERO)?;
    let bytes = std::fs::metadata(&path).map_err(|source| LogError::Io { path: path.clone(), source })?.len();

    let sim_work = Duration::from_secs_f64(sim_step_us.max(0.0) * 1e-6);
    let caller = log_all(&path, &records, &meta, LogOptions::default(), sim_work)?;
    let _ = std::fs::remove_file(&path);

    Ok(LoggingBench {
        env,
        steps,
        encode_us_per_step: encode.as_secs_f64() * 1e6 / n,
        caller_us_per_step: caller.as_secs_f64() * 1e6 / n,
        sim_step_us,
        bytes_per_step: bytes as f64 / n,
    })
}
