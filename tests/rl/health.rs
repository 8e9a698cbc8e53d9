//! Learning health: the dead-critic and hits-fall rules on constructed
//! metric series and on the bundled runs' metrics.csv, the saturation
//! measure on a saturated and a fresh network, and `--strict` stopping a
//! run whose critic is constant, with every output kept.

use blimpsim::env::{EnvKind, QDistribution};
use blimpsim::eval::controllers::ControllerKind;
use blimpsim::eval::train::{train, TrainError, TrainOptions};
use blimpsim::rl::health::{assess, HealthIssue, HealthRules};
use blimpsim::rl::metrics::EpochMetrics;
use blimpsim::rl::nets::Net;
use blimpsim::rl::ppo::PpoConfig;
use rand::SeedableRng;
use tch::Tensor;

/// A series of `n` epochs; `f(k)` gives (return, hits, explained variance).
fn series(n: usize, f: impl Fn(usize) -> (f64, u64, f64)) -> Vec<EpochMetrics> {
    (0..n)
        .map(|k| {
            let (ret, hits, ev) = f(k);
            EpochMetrics {
                epoch: k,
                steps: (k as u64 + 1) * 13_440,
                episode_return: ret,
                mean_step_reward: ret / 1920.0,
                success_rate: 1.0,
                hits,
                episodes: 7,
                policy_loss: 0.0,
                value_loss: 0.0,
                approx_kl: 0.01,
                entropy: 1.0,
                clip_fraction: 0.1,
                explained_variance: ev,
                value_mean: 0.0,
                value_std: 1.0,
                target_mean: 0.0,
                target_std: 1.0,
                actor_saturation: 0.0,
                critic_saturation: 0.0,
                actor_steps: 2100,
                pi_lr: 5e-5,
                v_lr: 1e-4,
                steps_per_s: 1000.0,
            }
        })
        .collect()
}

/// A deterministic wobble in [-1, 1].
fn wobble(k: usize) -> f64 {
    ((k as f64) * 2.3).sin()
}

/// What a healthy run looks like: the critic learns within five epochs,
/// the hits climb to a noisy plateau (+-4) and the return rises with them.
fn healthy(k: usize) -> (f64, u64, f64) {
    let ret = 15_000.0 * (1.0 - (-(k as f64) / 8.0).exp()) + 300.0 * wobble(k);
    let hits = (25.0 * (1.0 - (-(k as f64) / 6.0).exp()) + 4.0 * wobble(k + 7)).max(0.0).round() as u64;
    let ev = (0.9 * (k as f64 / 5.0).min(1.0) + 0.05 * wobble(k + 3)).min(0.99);
    (ret, hits, ev)
}

#[test]
fn a_healthy_series_is_not_flagged() {
    let report = assess(&series(60, healthy), &HealthRules::default());
    assert!(report.healthy && report.flags.is_empty(), "{report:?}");
}

#[test]
fn a_dead_critic_is_flagged_from_epoch_10() {
    // The healthy run with a critic that never explains more than 2 %.
    let rows = series(30, |k| {
        let (r, h, _) = healthy(k);
        (r, h, 0.01 + 0.01 * wobble(k))
    });
    let report = assess(&rows, &HealthRules::default());
    assert!(!report.healthy);
    assert_eq!(report.flags.len(), 1, "{report:?}");
    let f = &report.flags[0];
    assert_eq!((f.issue, f.first_epoch, f.epochs, f.at_end), (HealthIssue::CriticDead, 10, 20, true));
    assert!(f.message.contains("critic dead at epoch 10"), "{}", f.message);
    // Before epoch 10 nothing is judged.
    assert!(assess(&rows[..10], &HealthRules::default()).healthy);
    // A critic that comes alive at epoch 20 (0.95) clears the flag there
    // (the last three epochs' mean is 0.317) but the run stays marked.
    let revived = series(30, |k| {
        let (r, h, _) = healthy(k);
        (r, h, if k < 20 { 0.0 } else { 0.95 })
    });
    let report = assess(&revived, &HealthRules::default());
    let f = &report.flags[0];
    assert_eq!((f.first_epoch, f.epochs, f.at_end, report.healthy), (10, 10, false, false), "{report:?}");
    // NaN (constant targets) counts as no explained variance.
    let nan = series(12, |k| (healthy(k).0, healthy(k).1, f64::NAN));
    assert_eq!(assess(&nan, &HealthRules::default()).flags[0].first_epoch, 10);
}

#[test]
fn hits_falling_while_the_return_rises_is_flagged() {
    // Hits 25 +- 3 over epochs 0-19, then 15 +- 3, while the return keeps rising.
    let rows = series(40, |k| {
        let hits = if k < 20 { 25.0 } else { 15.0 } + 3.0 * wobble(k);
        (400.0 * k as f64, hits.round() as u64, 0.9)
    });
    let report = assess(&rows, &HealthRules::default());
    assert_eq!(report.flags.len(), 1, "{report:?}");
    let f = &report.flags[0];
    assert_eq!(f.issue, HealthIssue::HitsFallReturnRises);
    // The last 10-epoch window's mean falls below 25 - 3.7 once it holds
    // enough of the 15s: at epoch 23 it holds 4 (mean about 21).
    assert!((22..=25).contains(&f.first_epoch) && f.at_end, "{f:?}");
    assert!(f.message.contains("hits fall while the return rises"), "{}", f.message);
    // The same hits with a falling return is a learner getting worse, not
    // one rewarded for the wrong thing: not this rule.
    let falling = series(40, |k| (-400.0 * k as f64, rows[k].hits, 0.9));
    assert!(assess(&falling, &HealthRules::default()).healthy);
    // A fall within the counting noise is not flagged: 3 -> 2 hits.
    let small = series(40, |k| (400.0 * k as f64, if k < 20 { 3 } else { 2 }, 0.9));
    assert!(assess(&small, &HealthRules::default()).healthy);
}

/// The bundled paper-preset blimp runs: H-infinity-PPO's critic died
/// (explained variance 0.000 from epoch 23) and its hits fell while the
/// return rose; PID-PPO's critic is alive (review-ppo.md section 3.1).
#[test]
fn the_bundled_runs_are_judged_as_the_review_found() {
    let read = |name: &str| {
        let path = format!("{}/models/policies/{name}/metrics.csv", env!("CARGO_MANIFEST_DIR"));
        EpochMetrics::read_csv(&std::fs::read_to_string(path).unwrap()).unwrap()
    };
    let hinf = assess(&read("physical-blimp-hinf-ppo"), &HealthRules::default());
    let issues: Vec<_> = hinf.flags.iter().map(|f| (f.issue, f.first_epoch, f.at_end)).collect();
    // Epochs 8-10 average 0.074; from epoch 30 the last ten epochs' 21.5
    // hits are below the 25.9 of epochs 6-15, the return 57 % higher.
    let expected = vec![(HealthIssue::CriticDead, 10, true), (HealthIssue::HitsFallReturnRises, 30, true)];
    assert_eq!(issues, expected, "{hinf:?}");
    // PID-PPO: a live critic, but its few hits fell too (3.4 an epoch over
    // epochs 10-19, 1.8 over 32-41), at epochs 41-43.
    let pid = assess(&read("physical-blimp-pid-ppo"), &HealthRules::default());
    let issues: Vec<_> = pid.flags.iter().map(|f| (f.issue, f.first_epoch, f.epochs)).collect();
    assert_eq!(issues, vec![(HealthIssue::HitsFallReturnRises, 41, 3)], "{pid:?}");
}

#[test]
fn saturation_counts_the_hidden_units_beyond_the_limit() {
    let cfg = PpoConfig::paper(EnvKind::Blimp);
    let shape = cfg.critic_shape(8);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let fresh = shape.init(&mut rng, 0.6, 0.0);
    let rows = 64;
    let x = Tensor::of_slice(&(0..rows * 8).map(|i| ((i as f32) * 0.37).sin()).collect::<Vec<_>>()).view([64, 8]);
    let zeros = Tensor::zeros(&[64, 196], (tch::Kind::Float, tch::Device::Cpu));
    let net = Net::from_flat(shape.clone(), &fresh).unwrap();
    let s = net.saturation(&x, &zeros, &zeros, 0.99);
    assert!(s < 0.01, "a fresh network is not saturated: {s}");
    // Every hidden weight 1000 times larger: the tanh units sit at +-1.
    let layout = shape.layout();
    let lstm_len: usize = layout[..2].iter().map(|(r, c)| r * c).sum();
    let hidden_end: usize = layout[..2 + 2 * shape.hidden.len()].iter().map(|(r, c)| r * c).sum();
    let mut big = fresh.clone();
    big[lstm_len..hidden_end].iter_mut().for_each(|w| *w *= 1000.0);
    let s = Net::from_flat(shape, &big).unwrap().saturation(&x, &zeros, &zeros, 0.99);
    assert!(s > 0.8, "scaled weights saturate: {s}");
}

/// A critic that is constant (its last layer zero, a learning rate too
/// small to move it): `--strict` stops at epoch 10 with an error, and the
/// run's outputs are all there, training.json marking the dead critic.
#[test]
fn strict_stops_a_run_with_a_constant_critic_and_keeps_its_outputs() {
    let dir = crate::common::fresh_dir("blimpsim-rl", "strict-dead-critic");
    let cfg = dir.join("ppo.toml");
    std::fs::write(
        &cfg,
        "num_envs = 2\nepoch_steps = 32\nupdate_epochs = 1\nminibatch_size = 32\n\
         critic_head_gain = 0.0\nv_lr = 1e-30\nlr_final = 1e-30\n",
    )
    .unwrap();
    let out = dir.join("run");
    let opts = TrainOptions {
        env: EnvKind::Turtle,
        base: ControllerKind::None,
        q_dist: QDistribution::Const(0.0),
        envs: None,
        steps_per_env: Some(32 * 14),
        seed: 2,
        config: Some(cfg),
        out: out.clone(),
        resume: false,
        model: blimpsim::physics::default_model_path(),
        preset: None,
        strict: true,
    };
    let e = train(&opts, |_, _, _| {}).unwrap_err();
    assert!(matches!(e, TrainError::Unhealthy { .. }), "{e}");
    assert!(e.to_string().contains("critic dead at epoch 10"), "{e}");
    let rows = EpochMetrics::read_csv(&std::fs::read_to_string(out.join("metrics.csv")).unwrap()).unwrap();
    assert_eq!(rows.len(), 11, "stopped after epoch 10 of 14");
    assert!(rows.iter().all(|r| r.value_std < 1e-20 && r.explained_variance.abs() < 1e-9), "V is constant");
    for f in ["curve.png", "policy.pt", "checkpoint.pt", "config.toml"] {
        assert!(out.join(f).is_file(), "{f} kept");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("training.json")).unwrap()).unwrap();
    assert_eq!(json["health"]["healthy"], false);
    assert_eq!(json["health"]["flags"][0]["issue"], "critic_dead");
    assert_eq!(json["stopped_at_epoch"], 10);
    // Without --strict the same run goes to its end, marked.
    let out2 = dir.join("lenient");
    let summary = train(&TrainOptions { out: out2, strict: false, ..opts }, |_, _, _| {}).unwrap();
    assert_eq!((summary.epochs, summary.health.healthy, summary.stopped_at_epoch), (14, false, None));
    assert_eq!(summary.health.flags[0].epochs, 4);
}
