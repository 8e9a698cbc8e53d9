use blimpsim::env::api::Env;
use blimpsim::env::blimp::{blimp_nav_env, BlimpNavConfig};
use blimpsim::env::mixer::{QDistribution, QMode};
use blimpsim::env::BaseController;
use blimpsim::physics::Blimp;

struct Probe;
impl BaseController for Probe {
    fn name(&self) -> &str { "probe" }
    fn reset(&mut self) {}
    fn command(&mut self, e: &[f64]) -> Vec<f64> {
        let yaw = e[2];
        let dz = e[1];
        let rudder = (-2.0 * yaw + 1.0 * e[3]).clamp(-1.0, 1.0);
        if dz > 0.0 {
            vec![rudder, (0.1 * dz).clamp(-1.0, 1.0), -0.75, 0.5]
        } else {
            vec![rudder, (0.1 * dz).clamp(-1.0, 1.0), 0.75, -0.5]
        }
    }
}

fn main() {
    let b = Blimp::load_default().unwrap();
    let mut env = blimp_nav_env(BlimpNavConfig::coil_test(), b, Box::new(Probe), QDistribution::Const(1.0), QMode::PerEpisode).unwrap();
    env.reset(1).unwrap();
    let t0 = std::time::Instant::now();
    for k in 0..12000 {
        let r = env.step(&[0.0; 4]).unwrap();
        if k % 300 == 0 {
            let p = r.info.pose.position_m;
            println!("t={:.0} pos=({:.1},{:.1},{:.1}) pitch={:.1} goal={} d={:.1} u={:?}", r.info.time_s, p[0], p[1], p[2], r.info.pose.pitch_rad.to_degrees(), r.info.goal_index, r.info.distance_m, r.info.base_command.iter().map(|v| (v*100.0).round()/100.0).collect::<Vec<_>>());
        }
        if r.done() { println!("done {:?}", env.task().coil_report()); break; }
    }
    println!("wall {:?}", t0.elapsed());
}
