//! The `blimpsim bench` figures above the physics: environment step rates
//! (one blimp environment, the vectorised runner on 1 and 2 threads), the
//! H-infinity synthesis time and the cost of logging a real flight; with
//! the `rl` feature, the PPO figures on libtorch ([`ppo_figures`]).

use super::{BenchOptions, BenchReport};
use crate::control::paper::BLIMP_DT_S;
use crate::control::ControlError;
use crate::env::blimp::{blimp_nav_env, BlimpNavConfig, BlimpNavEnv};
use crate::env::mixer::{QDistribution, QMode};
use crate::env::vector::{measure_step_rate, VecEnv};
use crate::env::EnvError;
use crate::eval::controllers::{base_controller, ControllerError, ControllerKind, EnvKind};
use crate::eval::fly::{fly, FlyError, FlyOptions};
use crate::eval::logged::{fly_logged, Keep, LoggedFlyError};
use crate::mujoco::Model;
use crate::physics::{Blimp, BlimpConfig, PhysicsError};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// What stopped the environment benchmark, with its cause as the source.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error("building the benchmark blimp")]
    Physics(#[from] PhysicsError),
    #[error("benchmark base controller")]
    Controller(#[from] ControllerError),
    #[error("benchmark environment")]
    Env(#[from] EnvError),
    #[error("timing the synthesis")]
    Synthesis(#[from] ControlError),
    #[error("benchmark coil flight")]
    Fly(#[from] FlyError),
    #[error("benchmark logged coil flight")]
    LoggedFly(#[from] LoggedFlyError),
    #[error("benchmark policy")]
    Policy(#[from] crate::policy::PolicyError),
    #[cfg(feature = "rl")]
    #[error("benchmark PPO agent")]
    Ppo(#[from] crate::rl::PpoError),
    #[error("benchmark scratch directory {path}")]
    Scratch {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

fn blimp_env(model: &Arc<Model>, cfg: BlimpNavConfig) -> Result<BlimpNavEnv<Blimp>, BenchError> {
    let blimp = Blimp::new(Arc::clone(model), &BlimpConfig::default())?;
    let base = base_controller(EnvKind::Blimp, ControllerKind::Hinf)?;
    Ok(blimp_nav_env(cfg, blimp, base, QDistribution::Const(1.0), QMode::PerEpisode)?)
}

/// Adds `env_step_per_s` (one blimp environment, H-infinity, 10 Hz control
/// steps), `env_realtime_factor`, `vec_env_step_per_s_1_thread` /
/// `_2_threads` (two environments), `synthesis_all_s` and the logging
/// figures, each the best of `options.rounds`.
pub fn figures(
    report: &mut BenchReport,
    model: &Arc<Model>,
    options: BenchOptions,
    mut progress: impl FnMut(),
) -> Result<(), BenchError> {
    let training = BlimpNavConfig::training();
    let control_dt_s = training.control_dt_s;
    let steps = ((options.seconds_per_round * 2000.0) as usize).max(200);
    let (mut one, mut vec1, mut vec2, mut synth_s) = (0.0f64, 0.0f64, 0.0f64, f64::INFINITY);
    let mut single = VecEnv::new(vec![blimp_env(model, training.clone())?], 1)?;
    let mut pair1 = VecEnv::new(vec![blimp_env(model, training.clone())?, blimp_env(model, training.clone())?], 1)?;
    let mut pair2 = VecEnv::new(vec![blimp_env(model, training.clone())?, blimp_env(model, training)?], 2)?;
    for round in 0..options.rounds {
        let seed = round as u64;
        one = one.max(measure_step_rate(&mut single, seed, steps)?);
        vec1 = vec1.max(measure_step_rate(&mut pair1, seed, steps)?);
        vec2 = vec2.max(measure_step_rate(&mut pair2, seed, steps)?);
        synth_s = synth_s.min(crate::control::time_synthesis_s()?);
        progress();
    }
    report.add("env_step_per_s", one, "steps/s");
    report.add("env_realtime_factor", one * control_dt_s, "sim s / wall s");
    report.add("vec_env_step_per_s_1_thread", vec1, "steps/s");
    report.add("vec_env_step_per_s_2_threads", vec2, "steps/s");
    report.add("synthesis_all_s", synth_s, "s");
    report.add_ratio("vec_env_2_threads_over_1", vec2 / vec1);

    // Logging: the same coil flight with and without writing its log.
    let opts = FlyOptions { model: model.source().to_path_buf(), ..FlyOptions::default() };
    let dir = std::env::temp_dir().join(format!("blimpsim-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|source| BenchError::Scratch { path: dir.clone(), source })?;
    let path = dir.join("bench.mcap");
    let (mut plain_s, mut logged_s, mut steps_logged) = (f64::INFINITY, f64::INFINITY, 0usize);
    for _ in 0..options.rounds.min(3) {
        let t = Instant::now();
        fly(&opts, &mut |_| {})?;
        plain_s = plain_s.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let (report, _) = fly_logged(&opts, vec!["blimpsim".into(), "bench".into()], Some(&path), Keep::FileOnly)?;
        logged_s = logged_s.min(t.elapsed().as_secs_f64());
        steps_logged = (report.sim_time_s / BLIMP_DT_S).round() as usize;
        progress();
    }
    let bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    let _ = std::fs::remove_dir_all(&dir);
    let n = steps_logged.max(1) as f64;
    report.add("coil_flight_s", plain_s, "s");
    report.add("coil_flight_logged_s", logged_s, "s");
    report.add("log_bytes_per_step", bytes as f64 / n, "bytes");
    report.add_ratio("logging_overhead", (logged_s - plain_s) / plain_s);

    Ok(())
}

/// The PPO figures on libtorch (`rl::bench`): the rollout through 7 blimp
/// environments (the paper's N_env) with the policy in the loop, the
/// networks' inference and update rates, and the bundled blimp actor's
/// forward pass on tch (`policy_forward_tch_us`).
#[cfg(feature = "rl")]
pub fn ppo_figures(report: &mut BenchReport, model: &Arc<Model>, options: BenchOptions) -> Result<(), BenchError> {
    let envs = (0..7).map(|_| blimp_env(model, BlimpNavConfig::training())).collect::<Result<Vec<_>, BenchError>>()?;
    let mut seven = VecEnv::new(envs, 0)?;
    let ppo = crate::rl::bench::figures(&mut seven, options.rounds.min(3))?;
    let rate = |key: &str| ppo.iter().find(|f| f.0 == key).map_or(f64::NAN, |f| f.1);
    let update_ratio = rate("ppo_update_2threads_samples_per_s") / rate("ppo_update_samples_per_s");
    for &(name, value, unit) in &ppo {
        report.add(name, value, unit);
    }
    report.add_ratio("ppo_update_2_threads_over_1", update_ratio);
    // The distance to the machine's limit: the update against one large
    // sgemm through the same BLAS (one thread, two threads at once), and
    // the critic's own gate product against it.
    report.add_ratio("ppo_update_over_sgemm_peak", rate("ppo_update_gflops") / rate("sgemm_peak_gflops"));
    report.add_ratio(
        "ppo_update_2threads_over_sgemm_peak_2threads",
        rate("ppo_update_2threads_gflops") / rate("sgemm_peak_2threads_gflops"),
    );
    report.add_ratio("sgemm_critic_gates_over_peak", rate("sgemm_critic_gates_gflops") / rate("sgemm_peak_gflops"));
    Ok(())
}
