//! Dev probe: holds a command and prints the motion.
use blimpsim::physics::Blimp;
fn main() {
    let a: Vec<f64> = std::env::args().skip(1).map(|s| s.parse().unwrap()).collect();
    let cmd = [a[0], a[1], a[2], a[3]];
    let mut b = Blimp::load_default().unwrap();
    b.reset_with_command([0.0, 0.0, 100.0], 0.0, 0, cmd).unwrap();
    for k in 0..=12 {
        let s = b.state();
        println!("t={:.0} pos=({:.1},{:.1},{:.1}) v=({:.2},{:.2},{:.2}) rpy=({:.1},{:.1},{:.1}) air=({:.2},{:.2},{:.2}) thr={:?}", s.time_s, s.position_m[0], s.position_m[1], s.position_m[2], s.velocity_world_mps[0], s.velocity_world_mps[1], s.velocity_world_mps[2], s.roll_rad.to_degrees(), s.pitch_rad.to_degrees(), s.yaw_rad.to_degrees(), s.airspeed_body_mps[0], s.airspeed_body_mps[1], s.airspeed_body_mps[2], s.thrusts_n.map(|x| (x*100.0).round()/100.0));
        if k < 12 { b.step_control(cmd, 2.5).unwrap(); }
    }
}
