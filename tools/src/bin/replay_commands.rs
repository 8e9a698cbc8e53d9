//! Replays one of the authors' logged flights' commands open loop on a
//! plant: the logged command every 0.1 s from a logged step, from rest at
//! the logged altitude and heading, and prints the logged and simulated
//! path length and altitude side by side every 5 s. This is how the gazebo
//! plant's `paper_thrust_max` was identified (docs/physics.md).
//!
//! cargo run --release -p blimpsim-tools --bin replay_commands -- \
//!     models/blimp-gazebo.xml data/gazebo-logs/PID1_W0_B1.csv 600 600 [thrust cap, default 0.4]

use anyhow::{bail, Context, Result};
use blimpsim::mujoco::Model;
use blimpsim::physics::{Blimp, BlimpConfig, BuoyancyRule};
use std::sync::Arc;

const NAMES: [&str; 7] = ["zeta", "eta", "epsilon", "delta", "x_north_m", "y_east_m", "z_down_m"];

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 5 {
        bail!("usage: replay_commands MODEL.xml LOG.csv START_STEP STEPS [THRUST_CAP]");
    }
    let model = Arc::new(Model::from_xml_path(&args[1]).with_context(|| format!("loading {}", args[1]))?);
    let text = std::fs::read_to_string(&args[2]).with_context(|| format!("reading {}", args[2]))?;
    let start: usize = args[3].parse().context("START_STEP")?;
    let n: usize = args[4].parse().context("STEPS")?;
    let cap: f64 = args.get(5).map(|s| s.parse()).transpose().context("THRUST_CAP")?.unwrap_or(0.4);
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().context("empty log")?.split(',').collect();
    let idx: Vec<usize> = NAMES
        .iter()
        .map(|n| header.iter().position(|h| h == n).with_context(|| format!("no column {n}")))
        .collect::<Result<_>>()?;
    let rows: Vec<Vec<f64>> = lines
        .enumerate()
        .map(|(k, l)| {
            let c: Vec<&str> = l.split(',').collect();
            idx.iter()
                .map(|&i| c.get(i).and_then(|v| v.parse().ok()).with_context(|| format!("line {}", k + 2)))
                .collect()
        })
        .collect::<Result<_>>()?;
    if start + n + 11 > rows.len() {
        bail!("the log has {} steps; START_STEP + STEPS is beyond it", rows.len());
    }
    let cmd = |r: &[f64]| [r[0], r[1], r[2], r[3].clamp(-cap, cap)];
    let config = BlimpConfig { buoyancy_rule: BuoyancyRule::AuthorsTest, ..Default::default() };
    let mut b = Blimp::new(model, &config)?;
    // NED log -> ENU world: x east, y north, z up.
    let (r0, r1) = (&rows[start], &rows[start + 10]);
    let yaw = (r1[4] - r0[4]).atan2(r1[5] - r0[5]);
    b.reset_with_command([r0[5], r0[4], -r0[6]], yaw, 0, cmd(r0))?;
    let (mut logged_m, mut sim_m) = (0.0, 0.0);
    let mut last = b.state().position_m;
    println!("  time  logged path   z    |  sim path    z");
    for k in 0..n {
        let r = &rows[start + k];
        b.step_control(cmd(r), 0.1)?;
        let s = b.state();
        sim_m += (s.position_m[0] - last[0]).hypot(s.position_m[1] - last[1]);
        last = s.position_m;
        let next = &rows[start + k + 1];
        logged_m += (next[4] - r[4]).hypot(next[5] - r[5]);
        if (k + 1) % 50 == 0 {
            let t = (k + 1) as f64 * 0.1;
            println!("{t:5.1} s {logged_m:8.1} m {:6.1} | {sim_m:8.1} m {:6.1}", -next[6], s.position_m[2]);
        }
    }
    Ok(())
}
