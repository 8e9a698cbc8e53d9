//! Dev probe: prints a coil flight every 30 s of simulated time.
use blimpsim::env::api::Env;
use blimpsim::env::blimp::{blimp_nav_env, BlimpNavConfig};
use blimpsim::env::mixer::{QDistribution, QMode};
use blimpsim::eval::controllers::{base_controller, ControllerKind, EnvKind};
use blimpsim::physics::Blimp;

fn main() {
    let kind = match std::env::args().nth(1).as_deref() { Some("pid") => ControllerKind::Pid, _ => ControllerKind::Hinf };
    let b = Blimp::load_default().unwrap();
    let base = base_controller(EnvKind::Blimp, kind).unwrap();
    let mut cfg = BlimpNavConfig::coil_test();
    if let Some(b) = std::env::args().nth(2) { cfg.buoyancy = blimpsim::env::blimp::BuoyancySetting::Fixed { level: b.parse().unwrap() }; }
    let mut env = blimp_nav_env(cfg, b, base, QDistribution::Const(1.0), QMode::PerEpisode).unwrap();
    env.reset(1).unwrap();
    for k in 0..12000 {
        let r = env.step(&[0.0; 4]).unwrap();
        if k % 100 == 0 {
            let p = r.info.pose.position_m;
            let v = r.info.velocity_world_mps;
            println!("t={:.0} pos=({:.1},{:.1},{:.1}) v=({:.2},{:.2},{:.2}) yaw={:.0} pitch={:.1} goal={} d={:.1} u={:?}", r.info.time_s, p[0], p[1], p[2], v[0], v[1], v[2], r.info.pose.yaw_rad.to_degrees(), r.info.pose.pitch_rad.to_degrees(), r.info.goal_index, r.info.distance_m, r.info.base_command.iter().map(|v| (v*100.0).round()/100.0).collect::<Vec<_>>());
        }
        if r.done() { println!("done {:?}", env.task().coil_report()); break; }
    }
}
