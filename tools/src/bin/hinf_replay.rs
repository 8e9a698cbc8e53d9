//! Feeds the altitude errors of one of the authors' logged H-infinity
//! flights (q = 1) to our H-infinity runtime, open loop, and compares its
//! elevator, servo and thrust with the logged commands, per coil leg
//! (`eval::identify::replay_altitude_commands`); or prints the runtime's
//! response to a constant error from a reset.
//!
//! cargo run --release -p blimpsim-tools --bin hinf_replay -- LOG.csv [LAG]
//! cargo run --release -p blimpsim-tools --bin hinf_replay -- step:D:ABOVE
//!
//! LAG (default 0, the best fit): the logged command of row k is computed
//! from the position of row k - LAG. step:D:ABOVE holds the planar distance
//! D and the height above the waypoint ABOVE (m) for 600 s.

use anyhow::{bail, Context, Result};
use blimpsim::control::HinfBlimp;
use blimpsim::env::{blimp_errors, BaseController};
use blimpsim::eval::identify::{read_gazebo_csv, replay_altitude_commands};

fn main() -> Result<()> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 2 {
        bail!("usage: hinf_replay LOG.csv [LAG] | step:D:ABOVE");
    }
    let mut hinf = HinfBlimp::new(&blimpsim::control::synthesize_all()?)?;
    if let Some(step) = a[1].strip_prefix("step:") {
        let v: Vec<f64> = step.split(':').map(|x| x.parse().context("step:D:ABOVE")).collect::<Result<_>>()?;
        if v.len() != 2 {
            bail!("step:D:ABOVE needs two numbers");
        }
        let mut errors = vec![0.0; blimp_errors::LEN];
        errors[blimp_errors::PLANAR_DISTANCE_M] = v[0];
        errors[blimp_errors::ALTITUDE_ERROR_M] = -v[1];
        for k in 0..6000 {
            let out = hinf.command(&errors);
            if k % 100 == 0 {
                println!(
                    "t {:5.0} s  elevator {:+.3}  servo {:+.3}  thrust {:+.3}",
                    k as f64 * 0.1,
                    out[1],
                    out[2],
                    out[3]
                );
            }
        }
        return Ok(());
    }
    let lag: usize = a.get(2).map(|s| s.parse()).transpose().context("LAG")?.unwrap_or(0);
    let log = read_gazebo_csv(std::path::Path::new(&a[1]))?;
    let r = replay_altitude_commands(&log, &mut hinf, lag);
    println!("leg  steps  rms elevator  rms servo  rms thrust  (ours - logged, command units)");
    for (leg, (n, rms)) in r.legs.iter().enumerate() {
        println!("{leg:3} {n:6}  {:12.3}  {:9.3}  {:10.3}", rms[0], rms[1], rms[2]);
    }
    println!("all          {:12.3}  {:9.3}  {:10.3}", r.all[0], r.all[1], r.all[2]);
    Ok(())
}
