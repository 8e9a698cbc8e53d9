//! The mixer inside the environment and the q distributions' moments.

use crate::common::env::ConstController;
use blimpsim::env::mixer::mix;
use blimpsim::env::{turtle_env, Env, EnvError, QDistribution, QMode, TurtleConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Checks sample mean and variance against the analytic values. For a
/// variable in [0, 1], (x - mu)^4 <= (x - mu)^2, so the standard error of
/// both the sample mean and the sample variance is at most sqrt(var / n);
/// 5 of them keep the test from flaking while still catching wrong formulas
/// or wrong parameter order (beta:2,8 vs beta:8,2 differ by 0.6 in mean).
fn check_moments(spec: &str, n: usize, seed: u64) {
    let d: QDistribution = spec.parse().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let xs: Vec<f64> = (0..n).map(|_| d.sample(&mut rng)).collect();
    assert!(xs.iter().all(|x| (0.0..=1.0).contains(x)), "{spec}: sample outside [0, 1]");
    let mean = xs.iter().sum::<f64>() / n as f64;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n as f64 - 1.0);
    let se = (d.variance() / n as f64).sqrt() + 1e-12;
    assert!((mean - d.mean()).abs() < 5.0 * se, "{spec}: mean {mean} vs analytic {} (se {se})", d.mean());
    assert!((var - d.variance()).abs() < 5.0 * se, "{spec}: variance {var} vs analytic {} (se {se})", d.variance());
}

#[test]
fn constant_q_is_constant() {
    check_moments("const:0.2", 1000, 1);
    check_moments("const:0.5", 1000, 2);
    let d: QDistribution = "const:0.5".parse().unwrap();
    assert_eq!((d.mean(), d.variance()), (0.5, 0.0));
}

#[test]
fn uniform_moments_match_analytic() {
    for (spec, lo, hi) in [("uniform:0,1", 0.0, 1.0), ("uniform:0,0.4", 0.0, 0.4), ("uniform:0.3,0.9", 0.3, 0.9)] {
        check_moments(spec, 200_000, 11);
        let d: QDistribution = spec.parse().unwrap();
        assert!((d.mean() - 0.5 * (lo + hi)).abs() < 1e-15);
        assert!((d.variance() - (hi - lo) * (hi - lo) / 12.0).abs() < 1e-15);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        assert!((0..10_000).map(|_| d.sample(&mut rng)).all(|x| x >= lo && x <= hi));
    }
}

#[test]
fn beta_moments_match_analytic() {
    for spec in ["beta:2,8", "beta:5,5", "beta:8,2", "beta:0.5,0.5"] {
        check_moments(spec, 200_000, 21);
    }
    // The analytic values themselves: Beta(2, 8) mean 0.2, var 16/1100.
    let d: QDistribution = "beta:2,8".parse().unwrap();
    assert!((d.mean() - 0.2).abs() < 1e-15);
    assert!((d.variance() - 16.0 / 1100.0).abs() < 1e-15);
}

#[test]
fn env_mixes_the_u_and_q_it_showed() {
    let u = [0.2, -0.6];
    let (ctl, _) = ConstController::boxed(&u);
    let mut env = turtle_env(TurtleConfig::training(), ctl, "uniform:0,1".parse().unwrap(), QMode::PerStep).unwrap();
    let mut obs = env.reset(5).unwrap();
    let mut qs = Vec::new();
    for k in 0..200 {
        let a = [((k as f64) * 0.37).sin() * 1.5, ((k as f64) * 0.11).cos()];
        // The observation is (s_theta, s_l, u_v, u_omega, q).
        assert_eq!(&obs[2..4], &u);
        let q = obs[4];
        let r = env.step(&a).unwrap();
        assert_eq!(r.info.q, q);
        assert_eq!(r.info.base_command, u.to_vec());
        // The raw sample is kept; the agent action is clamped to [-1, 1]
        // before mixing (as the original).
        assert_eq!(r.info.action, a.to_vec());
        let clamped = a.map(|v| v.clamp(-1.0, 1.0));
        for i in 0..2 {
            let expect = ((1.0 - q) * clamped[i] + q * u[i]).clamp(-1.0, 1.0);
            assert!((r.info.mixed_command[i] - expect).abs() < 1e-15);
        }
        assert_eq!(r.info.mixed_command, mix(&clamped, &u, q));
        assert!(env.observation_space().contains(&r.observation), "{:?}", r.observation);
        qs.push(q);
        obs = r.observation;
    }
    // Drawn per step: many distinct values.
    qs.sort_by(f64::total_cmp);
    qs.dedup();
    assert!(qs.len() > 190);
}

#[test]
fn env_per_step_q_follows_its_distribution() {
    let (ctl, _) = ConstController::boxed(&[0.0, 0.0]);
    let d: QDistribution = "beta:2,8".parse().unwrap();
    let mut env = turtle_env(TurtleConfig::training(), ctl, d, QMode::PerStep).unwrap();
    env.reset(9).unwrap();
    let mut qs = Vec::new();
    for _ in 0..1999 {
        qs.push(env.step(&[0.0, 0.0]).unwrap().info.q);
    }
    let n = qs.len() as f64;
    let mean = qs.iter().sum::<f64>() / n;
    assert!((mean - d.mean()).abs() < 5.0 * (d.variance() / n).sqrt(), "mean {mean}");
}

#[test]
fn per_episode_q_is_constant_within_an_episode() {
    let (ctl, _) = ConstController::boxed(&[0.0, 0.0]);
    let mut env = turtle_env(TurtleConfig::training(), ctl, "uniform:0,1".parse().unwrap(), QMode::PerEpisode).unwrap();
    let mut firsts = Vec::new();
    for seed in 0..5 {
        let q0 = env.reset(seed).unwrap()[4];
        for _ in 0..50 {
            assert_eq!(env.step(&[0.3, 0.1]).unwrap().info.q, q0);
        }
        firsts.push(q0);
    }
    firsts.dedup();
    assert_eq!(firsts.len(), 5, "different episodes should draw different q");
}

#[test]
fn q_one_recovers_the_base_controller_and_zero_the_agent() {
    for (spec, expect) in [("const:1", [0.2, -0.6]), ("const:0", [0.9, 0.4])] {
        let (ctl, _) = ConstController::boxed(&[0.2, -0.6]);
        let mut env = turtle_env(TurtleConfig::training(), ctl, spec.parse().unwrap(), QMode::PerEpisode).unwrap();
        env.reset(1).unwrap();
        let r = env.step(&[0.9, 0.4]).unwrap();
        assert_eq!(r.info.mixed_command, expect.to_vec(), "{spec}");
    }
}

#[test]
fn bad_actions_and_controllers_are_errors() {
    let (ctl, _) = ConstController::boxed(&[0.0, 0.0]);
    let mut env = turtle_env(TurtleConfig::training(), ctl, QDistribution::Const(0.5), QMode::PerStep).unwrap();
    assert!(matches!(env.step(&[0.0, 0.0]).unwrap_err(), EnvError::NeedsReset));
    env.reset(0).unwrap();
    assert!(matches!(env.step(&[0.0]), Err(EnvError::ActionShape { expected: 2, got: 1 })));
    assert!(matches!(env.step(&[f64::NAN, 0.0]), Err(EnvError::NonFiniteAction { index: 0, .. })));

    let (ctl, _) = ConstController::boxed(&[0.0, 0.0, 0.0]);
    let mut env = turtle_env(TurtleConfig::training(), ctl, QDistribution::Const(0.5), QMode::PerStep).unwrap();
    let e = env.reset(0).unwrap_err();
    assert!(matches!(e, EnvError::BaseCommandShape { expected: 2, got: 3, .. }), "{e}");

    let (ctl, _) = ConstController::boxed(&[0.0, f64::NAN]);
    let mut env = turtle_env(TurtleConfig::training(), ctl, QDistribution::Const(0.5), QMode::PerStep).unwrap();
    assert!(matches!(env.reset(0), Err(EnvError::NonFiniteBaseCommand { index: 1, .. })));
}
