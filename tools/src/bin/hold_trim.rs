//! Holds one command from rest for a while on a plant and prints where the
//! vehicle settles (airspeed, pitch, climb) and, at the end, each
//! finliftdrag instance's force in body axes with its pitch moment about
//! the centre of gravity, the thrust's, and the pendulum's.
//!
//! cargo run --release -p blimpsim-tools --bin hold_trim -- MODEL ZETA ETA EPS DELTA [SECONDS] [B]

use anyhow::{bail, Context, Result};
use blimpsim::mujoco::Model;
use blimpsim::physics::frames::BodyToWorld;
use blimpsim::physics::{Blimp, BlimpConfig, BuoyancyRule};
use std::sync::Arc;

fn main() -> Result<()> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 6 {
        bail!("usage: hold_trim MODEL ZETA ETA EPS DELTA [SECONDS] [B]");
    }
    let v: Vec<f64> = a[2..6].iter().map(|s| s.parse().context("number")).collect::<Result<_>>()?;
    let secs: f64 = a.get(6).map(|s| s.parse()).transpose()?.unwrap_or(120.0);
    let b: f64 = a.get(7).map(|s| s.parse()).transpose()?.unwrap_or(1.0);
    let model = Arc::new(Model::from_xml_path(&a[1])?);
    let cfg = BlimpConfig { buoyancy_level: b, buoyancy_rule: BuoyancyRule::AuthorsTest, ..Default::default() };
    let mut blimp = Blimp::new(Arc::clone(&model), &cfg)?;
    let cmd = [v[0], v[1], v[2], v[3]];
    blimp.reset_with_command([0.0, 0.0, 101.15], 0.0, 0, cmd)?;
    let steps = (secs / 0.1).round() as usize;
    for k in 0..steps {
        blimp.step_control(cmd, 0.1)?;
        if (k + 1) % 100 == 0 {
            let s = blimp.state();
            println!(
                "t {:5.0} s  u {:5.2} v {:+5.2} w {:+5.2} m/s  pitch {:+6.2} deg  climb {:+5.2} m/s  speed {:.2}",
                s.time_s,
                s.airspeed_body_mps[0],
                s.airspeed_body_mps[1],
                s.airspeed_body_mps[2],
                s.pitch_rad.to_degrees(),
                s.velocity_world_mps[2],
                s.velocity_world_mps[0].hypot(s.velocity_world_mps[1])
            );
        }
    }
    let s = blimp.state();
    let rot = BodyToWorld::from_quat_wxyz(s.quat_wxyz);
    let cg = rot.to_body({
        let c = blimp.centre_of_gravity_m();
        [c[0] - s.position_m[0], c[1] - s.position_m[1], c[2] - s.position_m[2]]
    });
    // Points of action in the hull frame (models/blimp-gazebo.xml).
    let at = |name: &str| -> [f64; 3] {
        match name {
            "hull_lift_front" => [2.0, 0.0, 0.0],
            "hull_lift_aft" => [-0.3, 0.0, 0.0],
            "fin_top" => [-1.5, 0.0, 0.83],
            "fin_bottom" => [-1.5, 0.0, -0.83],
            "fin_left" => [-1.5, 0.83, 0.0],
            "fin_right" => [-1.5, -0.83, 0.0],
            "flap_top" => [-1.905, 0.0, 0.83],
            "flap_bottom" => [-1.905, 0.0, -0.83],
            "flap_left" => [-1.905, 0.83, 0.0],
            _ => [-1.905, -0.83, 0.0],
        }
    };
    println!("cg in hull frame {:?}; forces body axes (x nose, z up); pitch moment about cg, + = nose up", cg);
    let mut total = [0.0; 3];
    let mut my_total = 0.0;
    for (name, f) in blimp.liftdrag_forces() {
        let fb = rot.to_body(f.force_n);
        let p = at(name);
        let r = [p[0] - cg[0], p[1] - cg[1], p[2] - cg[2]];
        // Moment about body y; nose up is -M_y in this frame (y to port).
        let my = -(r[2] * fb[0] - r[0] * fb[2]);
        println!(
            "  {name:<15} F ({:+6.2}, {:+6.2}, {:+6.2}) N  M_noseup {:+6.2} N m  alpha {:+5.1}",
            fb[0],
            fb[1],
            fb[2],
            my,
            f.alpha_rad.to_degrees()
        );
        for i in 0..3 {
            total[i] += fb[i];
        }
        my_total += my;
    }
    println!("  aero total ({:+.2}, {:+.2}, {:+.2}) N, M_noseup {:+.2} N m", total[0], total[1], total[2], my_total);
    let q = s.stick_angle_rad;
    let t = s.thrusts_n[0] + s.thrusts_n[1];
    let ft = [-t * q.sin(), 0.0, t * q.cos()];
    let r = [0.92 - 0.025 * q.sin() - cg[0], 0.0, -1.12 + 0.025 * q.cos() - cg[2]];
    let my = -(r[2] * ft[0] - r[0] * ft[2]);
    println!(
        "  thrust {:.2} N at stick {:.1} deg: F ({:+.2}, {:+.2}) N, M_noseup {:+.2} N m",
        t,
        q.to_degrees(),
        ft[0],
        ft[2],
        my
    );
    let w = blimp.weight_n();
    println!(
        "  pendulum: W {:.1} N x {:.3} m below the CB: {:.2} N m/rad; lift - weight {:+.2} N",
        w,
        -cg[2],
        w * -cg[2],
        blimp.lift_n() - w
    );
    Ok(())
}
