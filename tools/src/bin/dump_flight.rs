//! Flies a base controller on the coil from where a logged flight started
//! (as `blimpsim identify` does) and writes every control step as CSV in
//! the logs' columns (NED) plus the state the logs lack (pitch, roll, body
//! airspeed, vertical speed, applied command), so that a logged and a
//! simulated flight can be compared sample by sample.
//!
//! cargo run --release -p blimpsim-tools --bin dump_flight -- \
//!     PLANT(gazebo|physical|x.xml) hinf|pid LOG.csv SEED OUT.csv [BUOYANCY]

use anyhow::{bail, Context, Result};
use blimpsim::eval::controllers::ControllerKind;
use blimpsim::eval::fly::{fly, FlyOptions, Protocol};
use blimpsim::eval::identify::read_gazebo_csv;
use blimpsim::physics::plant::PlantSpec;
use std::io::Write;

fn main() -> Result<()> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 6 {
        bail!("usage: dump_flight PLANT hinf|pid LOG.csv SEED OUT.csv [BUOYANCY [WIND]]");
    }
    let plant: PlantSpec = a[1].parse().map_err(anyhow::Error::msg)?;
    let controller: ControllerKind = a[2].parse().map_err(|e| anyhow::anyhow!("{e}"))?;
    let seed: u64 = a[4].parse().context("SEED")?;
    let buoyancy: f64 = a.get(6).map(|s| s.parse()).transpose().context("BUOYANCY")?.unwrap_or(1.0);
    // "-": the coil test's own start; a log: where that flight started.
    let start = if a[3] == "-" {
        None
    } else {
        let logged = read_gazebo_csv(std::path::Path::new(&a[3]))?;
        let (p0, p1) = (logged[0].position_m, logged[10].position_m);
        Some((p0, (p1[1] - p0[1]).atan2(p1[0] - p0[0])))
    };
    let wind_mps: f64 = a.get(7).map(|s| s.parse()).transpose().context("WIND")?.unwrap_or(0.0);
    let opts = FlyOptions {
        wind_mps,
        controller,
        seed,
        model: plant.model_path(),
        protocol: Protocol::Paper,
        start_pose: start,
        buoyancy,
        ..FlyOptions::default()
    };
    let mut out = std::io::BufWriter::new(std::fs::File::create(&a[5]).with_context(|| a[5].clone())?);
    writeln!(
        out,
        "step,x_north_m,y_east_m,z_down_m,goal_x_north_m,goal_y_east_m,goal_z_down_m,zeta,eta,epsilon,delta,\
         applied_delta,pitch_deg,roll_deg,yaw_deg,vz_mps,u_air_mps,v_air_mps,w_air_mps,stick_deg,elev_deg"
    )?;
    let mut k = 0;
    let mut err = None;
    let report = fly(&opts, &mut |step| {
        let i = &step.result.info;
        let p = i.pose.position_m;
        let g = i.goal_position_m;
        let c = &i.mixed_command;
        let r = i.pose.quat_wxyz;
        // World velocity to body axes (x nose, y port, z up).
        let v = i.velocity_world_mps;
        let rot = blimpsim::physics::frames::BodyToWorld::from_quat_wxyz(r);
        let vb = rot.to_body(v);
        let sa = i.servo_angles.as_ref();
        let res = writeln!(
            out,
            "{k},{:.4},{:.4},{:.4},{:.3},{:.3},{:.3},{:.5},{:.5},{:.5},{:.5},{:.5},{:.3},{:.3},{:.3},{:.4},{:.4},{:.4},{:.4},{:.2},{:.2}",
            p[1], p[0], -p[2], g[1], g[0], -g[2], c[0], c[1], c[2], c[3], i.applied_command[3],
            i.pose.pitch_rad.to_degrees(), i.pose.roll_rad.to_degrees(), i.pose.yaw_rad.to_degrees(), v[2],
            vb[0], vb[1], vb[2],
            sa.map(|s| s.stick_angle_rad.to_degrees()).unwrap_or(f64::NAN),
            sa.map(|s| s.flap_angles_rad[2].to_degrees()).unwrap_or(f64::NAN),
        );
        if let Err(e) = res {
            err = Some(e);
        }
        k += 1;
    })?;
    if let Some(e) = err {
        return Err(e.into());
    }
    eprintln!("{} steps, success {}", k, report.success);
    Ok(())
}
