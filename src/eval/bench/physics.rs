//! The physics figures of `blimpsim bench`: a bare MuJoCo step loop against
//! the plugin's physics and control steps on the same model.

use super::{rate, BenchOptions, BenchReport};
use crate::control::paper::BLIMP_DT_S;
use crate::env::waypoints::START_POSITION_M;
use crate::mujoco::{Data, Model};
use crate::physics::{Blimp, BlimpConfig, PhysicsError, WindConfig};
use std::sync::Arc;

/// The physics figures: `raw_mj_step_per_s` (a bare mj_step loop on the
/// same model), `plugin_step_per_s` (one physics step with every plugin
/// force), `control_step_per_s` (one 10 Hz control step with its physics
/// steps), `realtime_factor` (simulated s per wall s, one core) and the
/// ratio `plugin_over_raw`. `progress` is called once per round.
pub fn physics_figures(
    report: &mut BenchReport,
    model: &Arc<Model>,
    options: BenchOptions,
    mut progress: impl FnMut(),
) -> Result<(), PhysicsError> {
    let wind = WindConfig { mean_mps: [1.0, 0.0, 0.0], turbulence: true, turbulence_w20_mps: None, seed: 1 };
    let config = BlimpConfig { wind, ..Default::default() };
    let mut blimp = Blimp::new(Arc::clone(model), &config)?;
    let model = Arc::clone(blimp.model());
    let dt = model.timestep_s();
    // A command that exercises every actuator and force.
    let command = [0.2, 0.1, -0.8, 0.6];
    let targets = blimp.targets(command)?;
    let mut raw = Data::new(Arc::clone(&model))?;
    let raw_start = raw.clone();
    let mut raw_steps = 0usize;
    let mut sim_time = 0.0;
    let (mut best_raw, mut best_plugin, mut best_control) = (0.0f64, 0.0f64, 0.0f64);
    let s = options.seconds_per_round;
    for _ in 0..options.rounds {
        let r = rate(s, 1000, || -> Result<(), PhysicsError> {
            // Without buoyancy the raw model falls: restart it now and then.
            raw_steps += 1;
            if raw_steps.is_multiple_of(20_000) {
                raw = raw_start.clone();
            }
            raw.step()?;
            Ok(())
        })?;
        let p = rate(s, 1000, || {
            sim_time += dt;
            if sim_time > 600.0 {
                sim_time = 0.0;
                blimp.reset(START_POSITION_M, 0.0, 1)?;
            }
            blimp.physics_step(&targets)
        })?;
        blimp.reset(START_POSITION_M, 0.0, 2)?;
        let mut control_time = 0.0;
        let c = rate(s, 10, || {
            control_time += BLIMP_DT_S;
            if control_time > 600.0 {
                control_time = 0.0;
                blimp.reset(START_POSITION_M, 0.0, 3)?;
            }
            blimp.step_control(command, BLIMP_DT_S)
        })?;
        best_raw = best_raw.max(r);
        best_plugin = best_plugin.max(p);
        best_control = best_control.max(c);
        progress();
    }
    report.add("raw_mj_step_per_s", best_raw, "steps/s");
    report.add("plugin_step_per_s", best_plugin, "steps/s");
    report.add("control_step_per_s", best_control, "steps/s");
    report.add("realtime_factor", best_control * BLIMP_DT_S, "sim s / wall s");
    report.add("physics_dt_s", dt, "s");
    report.add_ratio("plugin_over_raw", best_plugin / best_raw);
    Ok(())
}
