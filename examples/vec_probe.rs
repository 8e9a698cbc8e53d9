//! Dev probe: vectorised-runner throughput for N blimp environments, and the
//! per-step dispatch cost with (almost free) turtle environments.
use blimpsim::env::blimp::{blimp_nav_env, BlimpNavConfig};
use blimpsim::env::mixer::{QDistribution, QMode};
use blimpsim::env::turtle::{turtle_env, TurtleConfig};
use blimpsim::env::vector::{measure_step_rate, VecEnv};
use blimpsim::eval::controllers::{base_controller, ControllerKind, EnvKind};
use blimpsim::physics::Blimp;
fn main() {
    for threads in [1usize, 2] {
        let envs = (0..2).map(|_| turtle_env(TurtleConfig::training(), base_controller(EnvKind::Turtle, ControllerKind::Pid).unwrap(), QDistribution::Const(1.0), QMode::PerEpisode).unwrap()).collect();
        let mut v = VecEnv::new(envs, threads).unwrap();
        let best = (0..3).map(|r| measure_step_rate(&mut v, r, 20000).unwrap()).fold(0.0, f64::max);
        println!("turtle, 2 envs, {threads} threads: {:.1} us per vector step", 2.0e6 / best);
    }
    for n in [2usize, 8] {
        for threads in [1usize, 2] {
            let envs = (0..n).map(|_| blimp_nav_env(BlimpNavConfig::training(), Blimp::load_default().unwrap(), base_controller(EnvKind::Blimp, ControllerKind::Hinf).unwrap(), QDistribution::Const(1.0), QMode::PerEpisode).unwrap()).collect();
            let mut v = VecEnv::new(envs, threads).unwrap();
            let best = (0..3).map(|r| measure_step_rate(&mut v, r, 300).unwrap()).fold(0.0, f64::max);
            println!("blimp, {n} envs, {threads} threads: {best:.0} env steps/s");
        }
    }
}
