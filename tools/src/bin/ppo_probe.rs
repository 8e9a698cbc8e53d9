//! Maintenance probe: the PPO network figures of `blimpsim bench` (wall clock) and
//! the same work per CPU second of this process (what a quiet machine would
//! give when the shared one is loaded).
//! Usage: cargo run --release -p blimpsim-tools --bin ppo_probe [TORCH_THREADS]
use rand::SeedableRng;

fn cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<f64> = after.split_whitespace().map(|x| x.parse().unwrap_or(0.0)).collect();
    (f[11] + f[12]) / 100.0 // utime + stime, clock ticks
}

fn main() {
    let threads: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let (inf, upd, upd2) = blimpsim::rl::bench::network_rates(3, threads).expect("bench");
    println!(
        "wall: threads {threads}: inference {inf:.0} env-steps/s, update {upd:.0} samples/s \
         ({upd2:.0} with two update threads)"
    );
    let mut ppo = blimpsim::rl::bench::blimp_learner(7).expect("learner");
    let obs: Vec<f32> = (0..56).map(|i| ((i % 7) as f32 - 3.0) * 0.1).collect();
    let mut state = ppo.zero_state(7);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let (c0, n) = (cpu_s(), 20_000);
    for _ in 0..n {
        std::hint::black_box(ppo.policy_step(&obs, &mut state, Some(&mut rng)));
    }
    let c1 = cpu_s();
    let (samples, _) = ppo.bench_update(128, 200, 1, 1).expect("update");
    let c2 = cpu_s();
    println!(
        "per CPU second: inference {:.0} env-steps/s, update {:.0} samples/s",
        (n * 7) as f64 / (c1 - c0),
        samples as f64 / (c2 - c1)
    );
    // Rollout: 7 blimp environments (H-infinity base, q ~ U(0, 1)) with the policy.
    use blimpsim::env::EnvKind;
    let cfg = blimpsim::rl::PpoConfig::paper(EnvKind::Blimp);
    let envs = blimpsim::eval::train::training_envs(
        EnvKind::Blimp,
        blimpsim::eval::controllers::ControllerKind::Hinf,
        blimpsim::env::QDistribution::Uniform { low: 0.0, high: 1.0 },
        &cfg,
        &blimpsim::physics::default_model_path(),
    )
    .expect("envs");
    let mut vec = blimpsim::env::VecEnv::new(envs, 0).expect("vec");
    let c3 = cpu_s();
    let t = std::time::Instant::now();
    let wall = blimpsim::rl::bench::rollout_rate(&mut vec, 1000, 0).expect("rollout");
    let (c4, w) = (cpu_s(), t.elapsed().as_secs_f64());
    println!(
        "rollout: {wall:.0} env-steps/s wall, {:.0} per CPU second ({:.2} cores busy)",
        7000.0 / (c4 - c3),
        (c4 - c3) / w
    );
}
