//! Dev probe: `tune_probe CONTROLLER WIND BUOYANCY [EVERY_S]` flies the coil
//! through `eval::fly` and prints the state every EVERY_S seconds.
use blimpsim::eval::controllers::ControllerKind;
use blimpsim::eval::fly::{fly, FlyOptions};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let controller = if a.get(1).map(|s| s.as_str()) == Some("pid") { ControllerKind::Pid } else { ControllerKind::Hinf };
    let wind_mps = a.get(2).map(|s| s.parse().unwrap()).unwrap_or(0.0);
    let buoyancy = a.get(3).map(|s| s.parse().unwrap()).unwrap_or(1.0);
    let every = a.get(4).map(|s| s.parse::<f64>().unwrap()).unwrap_or(10.0);
    let seed = std::env::var("SEED").ok().map(|v| v.parse().unwrap()).unwrap_or(0);
    let opts = FlyOptions { controller, wind_mps, buoyancy, seed, ..FlyOptions::default() };
    let n = (every * 10.0).round() as u64;
    let r = fly(&opts, &mut |r| {
        let i = &r.result.info;
        if i.step % n == 0 {
            let p = i.pose.position_m;
            let v = i.velocity_world_mps;
            let u: Vec<f64> = i.base_command.iter().map(|v| (v * 100.0).round() / 100.0).collect();
            println!(
                "t={:5.0} pos=({:6.1},{:6.1},{:6.1}) v=({:5.2},{:5.2},{:5.2}) yaw={:4.0} pitch={:5.1} goal={:2} d={:5.1} dz={:5.1} u={:?}",
                i.time_s, p[0], p[1], p[2], v[0], v[1], v[2], i.pose.yaw_rad.to_degrees(), i.pose.pitch_rad.to_degrees(),
                i.goal_index, i.distance_m, i.goal_position_m[2] - p[2], u
            );
        }
    })
    .unwrap();
    println!("{r}");
}
