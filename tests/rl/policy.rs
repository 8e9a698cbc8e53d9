//! The torch-free policy reader and forward pass against libtorch on every
//! bundled checkpoint: the same weights bit for bit, and the same actions
//! and LSTM states to 1e-6 over a long batched sequence.

use blimpsim::policy::{Policy, Scratch, POLICY_FILE};
use blimpsim::rl::nets::Net;
use blimpsim::rl::ppo::{read_checkpoint, PpoConfig, RunInfo};
use tch::Tensor;

fn bundled() -> Vec<std::path::PathBuf> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/policies");
    let mut dirs: Vec<_> = std::fs::read_dir(&root).unwrap().map(|e| e.unwrap().path()).collect();
    dirs.sort();
    assert!(dirs.len() >= 5, "the bundled policies: {dirs:?}");
    dirs
}

fn rows(v: &[f32], cols: usize) -> Tensor {
    Tensor::of_slice(v).view([(v.len() / cols) as i64, cols as i64])
}

fn max_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

#[test]
fn rust_forward_pass_matches_libtorch_on_every_bundled_policy() {
    for dir in bundled() {
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        let file = dir.join(POLICY_FILE);
        let ours = Policy::load(&dir).unwrap();
        let (meta, tensors) = read_checkpoint(&file).unwrap();
        let env = if meta.run.env == "blimp" { blimpsim::env::EnvKind::Blimp } else { blimpsim::env::EnvKind::Turtle };
        let cfg = PpoConfig::from_toml_str(env, &meta.config_toml, &name).unwrap();
        let shape = cfg.actor_shape(meta.run.obs_dim, meta.run.act_dim);
        let flat = Vec::<f32>::from(&tensors.iter().find(|(k, _)| k == "actor").unwrap().1);
        assert_eq!(ours.actor().shape(), &shape, "{name}");
        let theirs = Net::from_flat(shape.clone(), &flat).unwrap();
        // The same parameters, bit for bit.
        let again = blimpsim::policy::Network::from_flat(shape.clone(), &flat).unwrap();
        assert!(&again == ours.actor(), "{name}: the reader's weights differ from libtorch's");

        let (n, d, hn, a) = (7, shape.input, shape.lstm, shape.output);
        let (mut h, mut c) = (vec![0.0f32; n * hn], vec![0.0f32; n * hn]);
        let (mut ht, mut ct) = (rows(&h, hn), rows(&c, hn));
        let mut mean = vec![0.0f32; n * a];
        let mut scratch = Scratch::default();
        let mut worst = 0.0f32;
        for t in 0..300 {
            // Observations in the range the environments give ([-1, 1], some
            // saturated), different per row.
            let x: Vec<f32> =
                (0..n * d).map(|i| (((i * 13 + t * 7) as f32 * 0.31).sin() * 1.3).clamp(-1.0, 1.0)).collect();
            ours.actor().step(&x, &mut h, &mut c, &mut mean, &mut scratch);
            let (mu, h2, c2) = tch::no_grad(|| theirs.forward(&rows(&x, d), &ht, &ct));
            let (mu_v, h_v, c_v) =
                (Vec::<f32>::from(&mu.view([-1])), Vec::<f32>::from(&h2.view([-1])), Vec::<f32>::from(&c2.view([-1])));
            let diff = max_diff(&mean, &mu_v).max(max_diff(&h, &h_v)).max(max_diff(&c, &c_v));
            worst = worst.max(diff);
            assert!(diff <= 1e-6, "{name} step {t}: Rust and libtorch differ by {diff:e}");
            (ht, ct) = (h2, c2);
        }
        assert!(mean.iter().any(|m| m.abs() > 1e-3), "{name}: the actions are not all zero");
        eprintln!("{name}: largest difference over 300 steps x 7 rows {worst:e}");
    }
}

/// The rollouts' two forward passes agree (means, values and recurrent
/// states to 1e-6) from the start and after an update, which the plain-Rust
/// copies must follow.
#[test]
fn rust_and_libtorch_rollouts_agree_before_and_after_an_update() {
    use blimpsim::rl::ppo::{Ppo, RolloutForward};
    let run = blimp_hinf_run("const:0.5", 2);
    let mut cfg = PpoConfig::paper(blimpsim::env::EnvKind::Blimp);
    cfg.num_envs = 3;
    let mut ppo = Ppo::new(cfg, run).unwrap();
    let close = |a: &[f32], b: &[f32], what: &str| {
        let d = max_diff(a, b);
        assert!(d <= 1e-6, "{what}: {d:e}");
    };
    for round in 0..2 {
        if round == 1 {
            // Moves both networks' parameters well away from their start.
            ppo.bench_update(32, 4, 3, 1).unwrap();
        }
        let mut states = [ppo.zero_state(3), ppo.zero_state(3)];
        for t in 0..50 {
            let obs: Vec<f32> = (0..24).map(|i| ((i * 3 + t * 5) as f32 * 0.29).sin()).collect();
            let mut steps = Vec::new();
            for (mode, state) in [RolloutForward::Rust, RolloutForward::Libtorch].into_iter().zip(states.iter_mut()) {
                ppo.cfg.rollout_forward = mode;
                steps.push(ppo.policy_step(&obs, state, None));
            }
            close(&steps[0].mean, &steps[1].mean, &format!("round {round} step {t}: means"));
            let (v0, v1): (Vec<f32>, Vec<f32>) = (
                steps[0].values.iter().map(|&v| v as f32).collect(),
                steps[1].values.iter().map(|&v| v as f32).collect(),
            );
            let scale = v1.iter().fold(1.0f32, |m, v| m.max(v.abs()));
            assert!(max_diff(&v0, &v1) <= 1e-6 * scale, "round {round} step {t}: values {v0:?} {v1:?}");
            close(&states[0].h_pi, &states[1].h_pi, "actor h");
            close(&states[0].c_v, &states[1].c_v, "critic c");
        }
    }
}

/// `fly --policy run/checkpoint.pt` flies a run before it ends: a training
/// checkpoint reads as the same actor as its `policy.pt`. libtorch deflates
/// the checkpoint's TorchScript source (seven tensors make it long enough),
/// which the reader once refused.
#[test]
fn a_training_checkpoint_reads_as_its_policy_file() {
    use blimpsim::rl::ppo::Ppo;
    let run = blimp_hinf_run("uniform:0,1", 5);
    let mut cfg = PpoConfig::default_preset(blimpsim::env::EnvKind::Blimp);
    cfg.num_envs = 2;
    let ppo = Ppo::new(cfg, run).unwrap();
    let dir = std::env::temp_dir().join(format!("blimpsim-ckpt-policy-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let ckpt = dir.join("checkpoint.pt");
    ppo.save_checkpoint(&ckpt).unwrap();
    blimpsim::rl::policy::save_policy(&ppo, &dir).unwrap();
    // The case that matters: some entry of the checkpoint is deflated.
    let bytes = std::fs::read(&ckpt).unwrap();
    let deflated = bytes
        .windows(4)
        .enumerate()
        .filter(|(_, w)| *w == b"PK\x01\x02")
        .any(|(i, _)| u16::from_le_bytes([bytes[i + 10], bytes[i + 11]]) == 8);
    assert!(deflated, "no deflated entry in the checkpoint: the test no longer covers the case");
    let from_ckpt = Policy::load(&ckpt).unwrap();
    let from_policy = Policy::load(&dir).unwrap();
    assert!(from_ckpt.actor() == from_policy.actor(), "the checkpoint's actor differs from policy.pt's");
    assert_eq!(from_ckpt.run.seed, 5);
    assert_eq!(from_ckpt.config_toml, from_policy.config_toml);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The run description of a blimp H-infinity-PPO agent (8 observations, 4 actions).
fn blimp_hinf_run(q_dist: &str, seed: u64) -> RunInfo {
    RunInfo { env: "blimp".into(), base: "hinf".into(), q_dist: q_dist.into(), seed, obs_dim: 8, act_dim: 4 }
}
