//! Flying trials: the protocol adapter to `FlyOptions`, one trial, and
//! the worker pool.

use super::config::{Sweep, TrialSpec};
use super::controller::{resolve, ControllerSpec};
use super::results::TrialRow;
use super::SweepError;
use crate::eval::controllers::EnvKind;
use crate::eval::fly::{fly, FlyOptions, FlyStep};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

/// The run of one trial.
pub struct TrialPlan {
    pub opts: FlyOptions,
}

/// The protocol adapter: a trial's `FlyOptions`. The fly layer applies the
/// protocol (`paper`: the mean wind drawn from the trial seed, x, y ~
/// U(-w, w), z ~ U(-w/10, w/10), applied thrust |delta| <= 0.4; `strict`:
/// speed w toward `wind_dir_deg`), both with Dryden turbulence around the
/// mean; the wind vector recorded is the report's.
pub fn fly_options(sweep: &Sweep, t: &TrialSpec, policy: Option<PathBuf>) -> Result<TrialPlan, SweepError> {
    let c = &sweep.controllers[t.cell.controller];
    let resolved = resolve(&ControllerSpec { kind: c.kind, q: t.cell.q, policy })?;
    let turtle = sweep.env == EnvKind::Turtle;
    let opts = FlyOptions {
        env: sweep.env,
        controller: resolved.controller,
        policy: resolved.policy,
        q: Some(resolved.q),
        trajectory: sweep.trajectory,
        wind_mps: if turtle { 0.0 } else { t.cell.wind_mps },
        wind_dir_deg: sweep.wind_dir_deg,
        turbulence: true,
        buoyancy: t.cell.buoyancy,
        seed: t.seed,
        model: sweep.model.clone(),
        protocol: sweep.protocol,
        ..FlyOptions::default()
    };
    Ok(TrialPlan { opts })
}

/// A flown trial: its row and, when asked for, its trajectory.
pub struct TrialOutcome {
    pub row: TrialRow,
    /// (time s, position m), one sample a second.
    pub trajectory: Option<Vec<(f64, [f64; 3])>>,
}

/// Horizontal path length over elapsed time, from per-step positions.
pub fn mean_ground_speed(samples: &[(f64, [f64; 3])]) -> f64 {
    let (Some(first), Some(last)) = (samples.first(), samples.last()) else { return 0.0 };
    let dt = last.0 - first.0;
    if dt <= 0.0 {
        return 0.0;
    }
    let path: f64 = samples.windows(2).map(|w| (w[1].1[0] - w[0].1[0]).hypot(w[1].1[1] - w[0].1[1])).sum();
    path / dt
}

/// An error and its causes, joined as `anyhow`'s `{:#}` joins them: a
/// trial's message goes into a `SweepError` by value, and without its causes
/// "loading the PPO policy X" would not say what is wrong with X.
fn with_causes(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text.push_str(": ");
        text.push_str(&c.to_string());
        cause = c.source();
    }
    text
}

/// Flies one trial. `log` writes its MCAP run log; `keep_trajectory`
/// returns positions at 1 Hz for the trajectory plots.
pub fn run_trial(
    sweep: &Sweep,
    t: &TrialSpec,
    policy: Option<PathBuf>,
    log: Option<&Path>,
    keep_trajectory: bool,
) -> Result<TrialOutcome, SweepError> {
    let plan = fly_options(sweep, t, policy)?;
    let fail = |message: String| SweepError::Trial { trial: describe(sweep, t), message };
    let mut samples: Vec<(f64, [f64; 3])> = Vec::new();
    let report = match log {
        None => {
            let mut on_step = |s: &FlyStep<'_>| samples.push((s.result.info.time_s, s.result.info.pose.position_m));
            fly(&plan.opts, &mut on_step).map_err(|e| fail(with_causes(&e)))?
        }
        Some(path) => {
            let cmd = vec!["blimpsim".into(), "sweep".into(), describe(sweep, t)];
            let keep = crate::eval::logged::Keep::InMemory;
            let (report, run) = crate::eval::logged::fly_logged(&plan.opts, cmd, Some(path), keep)
                .map_err(|e| fail(with_causes(&e)))?;
            samples = run.steps.iter().map(|s| (s.time_s, s.position_m)).collect();
            report
        }
    };
    let speed = report.mean_ground_speed_mps.unwrap_or_else(|| mean_ground_speed(&samples));
    let trajectory = keep_trajectory.then(|| {
        // Control steps are 0.1 s (blimp): keep one sample a second and the last.
        let mut keep: Vec<(f64, [f64; 3])> = samples.iter().step_by(10).cloned().collect();
        if let (Some(last), Some(k)) = (samples.last(), keep.last()) {
            if last.0 != k.0 {
                keep.push(*last);
            }
        }
        keep
    });
    let c = &sweep.controllers[t.cell.controller];
    let row = TrialRow {
        plant: report.plant.clone().unwrap_or_else(|| sweep.plant.clone()),
        controller: c.name.clone(),
        q: t.cell.q,
        wind_mps: t.cell.wind_mps,
        wind_vector_mps: report.wind_mean_mps.unwrap_or([0.0; 3]),
        buoyancy: t.cell.buoyancy,
        trial: t.trial,
        seed: t.seed,
        success: report.success,
        fail_reason: report.fail_reason.unwrap_or_default(),
        t_steps: report.t_steps,
        l_m: report.l_m,
        e: report.e,
        mean_ground_speed_mps: speed,
    };
    Ok(TrialOutcome { row, trajectory })
}

/// "controller q=.. wind=.. buoyancy=.. trial=.." for messages.
pub fn describe(sweep: &Sweep, t: &TrialSpec) -> String {
    format!(
        "{} q={} wind={} buoyancy={} trial={} (seed {})",
        sweep.controllers[t.cell.controller].name, t.cell.q, t.cell.wind_mps, t.cell.buoyancy, t.trial, t.seed
    )
}

/// Flies `trials` on `jobs` threads; `on_done` runs on the calling thread
/// for each finished trial, in completion order (it writes results at
/// once). The first error stops new trials; the ones in flight finish and
/// are handed over before the error returns, so nothing flown is lost.
pub fn run_pool(
    trials: &[TrialSpec],
    jobs: usize,
    fly_one: &(dyn Fn(&TrialSpec) -> Result<TrialOutcome, SweepError> + Sync),
    on_done: &mut dyn FnMut(&TrialSpec, TrialOutcome) -> Result<(), SweepError>,
) -> Result<(), SweepError> {
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel::<(usize, Result<TrialOutcome, SweepError>)>();
    let mut first_error: Option<SweepError> = None;
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1).min(trials.len().max(1)) {
            let tx = tx.clone();
            let (next, stop) = (&next, &stop);
            s.spawn(move || loop {
                if stop.load(Ordering::Relaxed) {
                    return;
                }
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(t) = trials.get(i) else { return };
                let r = fly_one(t);
                if tx.send((i, r)).is_err() {
                    return;
                }
            });
        }
        drop(tx);
        for (i, r) in rx {
            let handled = r.and_then(|outcome| on_done(&trials[i], outcome));
            if let Err(e) = handled {
                stop.store(true, Ordering::Relaxed);
                first_error.get_or_insert(e);
            }
        }
    });
    first_error.map_or(Ok(()), Err)
}
