//! Value-target normalisation and the reward scale: PopArt's rescaling
//! keeps every value, the statistics follow the targets, a normalised run
//! resumes exactly, and the reward scale reaches the targets but not the
//! reported return.

use blimpsim::env::{EnvKind, QDistribution};
use blimpsim::eval::controllers::ControllerKind;
use blimpsim::eval::train::{train, TrainOptions};
use blimpsim::rl::metrics::EpochMetrics;
use blimpsim::rl::nets::Net;
use blimpsim::rl::ppo::PpoConfig;
use blimpsim::rl::value_norm::ValueStats;
use rand::SeedableRng;
use std::path::Path;
use tch::Tensor;

#[test]
fn statistics_follow_the_targets_at_their_rate() {
    let mut s = ValueStats::default();
    assert_eq!((s.normalise(3.5), s.denormalise(3.5)), (3.5, 3.5), "the identity before any update");
    // Targets 10 +- 2: the first update takes them whole.
    let targets: Vec<f64> = (0..1000).map(|i| 10.0 + if i % 2 == 0 { 2.0 } else { -2.0 }).collect();
    s.update(&targets, 0.25);
    assert!((s.mean - 10.0).abs() < 1e-12 && (s.std() - 2.0).abs() < 1e-12, "{s:?}");
    assert!((s.normalise(14.0) - 2.0).abs() < 1e-12 && (s.denormalise(-1.0) - 8.0).abs() < 1e-12);
    // Then a quarter of the way toward 20 +- 2 (second moment 404).
    let shifted: Vec<f64> = targets.iter().map(|t| t + 10.0).collect();
    s.update(&shifted, 0.25);
    let (mean, second) = (12.5, 0.75 * 104.0 + 0.25 * 404.0);
    assert!((s.mean - mean).abs() < 1e-9 && (s.std() - (second - mean * mean).sqrt()).abs() < 1e-9, "{s:?}");
    // Constant targets: the std is floored, never 0.
    let mut c = ValueStats::default();
    c.update(&[5.0; 10], 1.0);
    assert!(c.std() > 0.0 && c.normalise(5.0) == 0.0);
}

#[test]
fn popart_rescaling_keeps_every_value() {
    let cfg = PpoConfig::paper(EnvKind::Blimp);
    let shape = cfg.critic_shape(8);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let mut net = Net::from_flat(shape.clone(), &shape.init(&mut rng, 0.6, 0.0)).unwrap();
    let x = Tensor::of_slice(&(0..32 * 8).map(|i| ((i as f32) * 0.71).sin()).collect::<Vec<_>>()).view([32, 8]);
    let h =
        Tensor::of_slice(&(0..32 * 196).map(|i| ((i as f32) * 0.13).cos() * 0.3).collect::<Vec<_>>()).view([32, 196]);
    let c = &h * 0.5;
    let values = |net: &Net, s: &ValueStats| -> Vec<f64> {
        let (o, _, _) = tch::no_grad(|| net.forward(&x, &h, &c));
        Vec::<f32>::from(&o.view([-1])).into_iter().map(|v| s.denormalise(f64::from(v))).collect()
    };
    let mut stats = ValueStats::default();
    stats.update(&[100.0, 300.0, 250.0, -40.0], 1.0);
    let before = values(&net, &stats);
    let old = stats;
    stats.update(&[900.0, 1200.0, 1500.0, 700.0], 0.5);
    assert!(stats.mean > old.mean + 300.0, "the statistics moved");
    net.rescale_head(old.std() / stats.std(), (old.mean - stats.mean) / stats.std());
    let after = values(&net, &stats);
    for (a, b) in before.iter().zip(&after) {
        assert!((a - b).abs() < 1e-3 * a.abs().max(1.0), "V {a} became {b}");
    }
    // Without the rescaling (`running`) the same outputs stand for other values.
    let mut plain =
        Net::from_flat(shape.clone(), &shape.init(&mut rand_chacha::ChaCha8Rng::seed_from_u64(4), 0.6, 0.0)).unwrap();
    let moved = values(&plain, &stats);
    assert!(moved.iter().zip(&before).all(|(m, b)| (m - b).abs() > 100.0));
    plain.rescale_head(1.0, 0.0);
    assert_eq!(values(&plain, &stats), moved, "scale 1, shift 0 changes nothing");
}

fn turtle_opts(out: &Path, config: &Path, steps: u64) -> TrainOptions {
    TrainOptions {
        env: EnvKind::Turtle,
        base: ControllerKind::None,
        q_dist: QDistribution::Const(0.0),
        envs: None,
        steps_per_env: Some(steps),
        seed: 9,
        config: Some(config.to_path_buf()),
        out: out.to_path_buf(),
        resume: false,
        model: blimpsim::physics::default_model_path(),
        preset: None,
        strict: false,
    }
}

fn rows(dir: &Path) -> Vec<EpochMetrics> {
    EpochMetrics::read_csv(&std::fs::read_to_string(dir.join("metrics.csv")).unwrap()).unwrap()
}

const SMALL: &str = "num_envs = 2\nepoch_steps = 64\nupdate_epochs = 2\nminibatch_size = 32\n";

/// A PopArt run stopped and resumed equals the straight run: the
/// statistics travel with the checkpoint.
#[test]
fn a_normalised_run_resumes_exactly() {
    let root = crate::common::fresh_dir("blimpsim-rl", "value-norm-resume");
    let cfg = root.join("ppo.toml");
    std::fs::write(&cfg, format!("{SMALL}value_norm = \"popart\"\nvalue_norm_rate = 0.5\n")).unwrap();
    let straight = root.join("straight");
    train(&turtle_opts(&straight, &cfg, 192), |_, _, _| {}).unwrap();
    let split = root.join("split");
    train(&turtle_opts(&split, &cfg, 64), |_, _, _| {}).unwrap();
    train(&TrainOptions { resume: true, ..turtle_opts(&split, &cfg, 192) }, |_, _, _| {}).unwrap();
    let strip =
        |r: Vec<EpochMetrics>| r.into_iter().map(|m| EpochMetrics { steps_per_s: 0.0, ..m }).collect::<Vec<_>>();
    assert_eq!(strip(rows(&straight)), strip(rows(&split)));
    // The checkpoint holds statistics between the epochs' target means.
    let (meta, _) = blimpsim::rl::ppo::read_checkpoint(&split.join("checkpoint.pt")).unwrap();
    let means: Vec<f64> = rows(&split).iter().map(|m| m.target_mean).collect();
    let (lo, hi) = means.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &m| (a.min(m), b.max(m)));
    let s = meta.value_stats;
    assert!(s.updated && s.mean >= lo - 1e-6 && s.mean <= hi + 1e-6 && s.mean != 0.0, "{s:?} {means:?}");
}

/// Halving the reward halves the first epoch's value targets (the critic
/// starts at V = 0) and leaves the reported return alone.
#[test]
fn the_reward_scale_reaches_the_targets_not_the_return() {
    let root = crate::common::fresh_dir("blimpsim-rl", "reward-scale");
    let mut first = Vec::new();
    for scale in [1.0, 0.5] {
        let cfg = root.join(format!("s{scale}.toml"));
        std::fs::write(&cfg, format!("{SMALL}critic_head_gain = 0.0\nreward_scale = {scale}\n")).unwrap();
        let out = root.join(format!("run{scale}"));
        train(&turtle_opts(&out, &cfg, 64), |_, _, _| {}).unwrap();
        first.push(rows(&out).remove(0));
    }
    let (a, b) = (&first[0], &first[1]);
    assert_eq!(a.episode_return, b.episode_return, "the return is in reward units");
    // metrics.csv keeps 7 significant digits.
    assert!(a.target_std > 0.0 && (b.target_mean - 0.5 * a.target_mean).abs() < 1e-6 * a.target_mean.abs().max(1.0));
    assert!((b.target_std - 0.5 * a.target_std).abs() < 1e-6 * a.target_std);
}
