//! The vectorised runner: determinism for any thread count, auto-reset
//! semantics, error propagation.

use crate::common::env::TurtleP;
use blimpsim::env::vector::episode_seed;
use blimpsim::env::{turtle_env, Env, EnvError, QMode, TurtleConfig, TurtleEnv, VecEnv, VecStep};

fn envs(n: usize) -> Vec<TurtleEnv> {
    (0..n)
        .map(|_| {
            turtle_env(
                TurtleConfig::training(),
                Box::new(TurtleP { k_v: 2.0, k_w: 6.0 }),
                "uniform:0,1".parse().unwrap(),
                QMode::PerStep,
            )
            .unwrap()
        })
        .collect()
}

/// A deterministic "agent" so trajectories depend only on the envs.
fn policy(o: &[f64]) -> Vec<f64> {
    vec![(0.8 - o[1]).clamp(-1.5, 1.5), (-2.0 * o[0] + 0.3 * o[4]).clamp(-1.5, 1.5)]
}

fn roll(threads: usize, n_env: usize, steps: usize, seed: u64) -> (Vec<Vec<VecStep>>, Vec<u64>) {
    let mut v = VecEnv::new(envs(n_env), threads).unwrap();
    assert_eq!(v.threads(), threads.min(n_env));
    let mut obs = v.reset(seed).unwrap();
    let mut log = Vec::with_capacity(steps);
    for _ in 0..steps {
        let acts: Vec<Vec<f64>> = obs.iter().map(|o| policy(o)).collect();
        let r = v.step(&acts).unwrap();
        obs = r.iter().map(|s| s.observation.clone()).collect();
        log.push(r);
    }
    (log, v.episodes())
}

#[test]
fn identical_for_1_2_and_3_threads() {
    let (a, ea) = roll(1, 5, 4500, 17);
    let (b, eb) = roll(2, 5, 4500, 17);
    let (c, ec) = roll(3, 5, 4500, 17);
    assert_eq!(ea, vec![2; 5], "episodes of 2000 steps: two resets in 4500 steps");
    assert_eq!(ea, eb);
    assert_eq!(ea, ec);
    assert!(a == b, "1 vs 2 threads differ");
    assert!(a == c, "1 vs 3 threads differ");
    // The environments are not copies of each other.
    assert_ne!(a[100][0].info.pose, a[100][1].info.pose);
    // And another seed gives another run.
    let (d, _) = roll(2, 5, 50, 18);
    assert_ne!(a[49][0].info.pose, d[49][0].info.pose);
}

#[test]
fn auto_reset_follows_gymnasium() {
    let mut v = VecEnv::new(envs(2), 2).unwrap();
    let mut obs = v.reset(3).unwrap();
    // An independent single env replays env 1's episodes from the documented seeds.
    let mut single = envs(1).pop().unwrap();
    let mut sobs = single.reset(episode_seed(3, 1, 0)).unwrap();
    assert_eq!(sobs, obs[1]);
    for k in 1..=2001 {
        let acts: Vec<Vec<f64>> = obs.iter().map(|o| policy(o)).collect();
        let r = v.step(&acts).unwrap();
        let sr = single.step(&policy(&sobs)).unwrap();
        if k == 2000 {
            for s in &r {
                assert!(s.truncated && !s.terminated);
                let fin = s.final_observation.as_ref().expect("final observation on reset");
                assert_ne!(fin, &s.observation);
            }
            assert_eq!(r[1].final_observation.as_ref(), Some(&sr.observation));
            assert!(sr.truncated);
            sobs = single.reset(episode_seed(3, 1, 1)).unwrap();
            assert_eq!(r[1].observation, sobs);
        } else {
            assert!(r.iter().all(|s| s.final_observation.is_none()));
            assert_eq!(r[1].observation, sr.observation);
            assert_eq!(r[1].info, sr.info);
            sobs = sr.observation;
        }
        obs = r.into_iter().map(|s| s.observation).collect();
    }
    assert_eq!(v.episodes(), vec![1, 1]);
}

#[test]
fn errors_name_the_environment() {
    let mut v = VecEnv::new(envs(3), 2).unwrap();
    assert!(matches!(v.step(&vec![vec![0.0, 0.0]; 3]).unwrap_err(), EnvError::NeedsReset));
    v.reset(0).unwrap();
    let acts = vec![vec![0.0, 0.0], vec![0.0, 0.0], vec![f64::NAN, 0.0]];
    match v.step(&acts) {
        Err(EnvError::InVector { index: 2, source }) => {
            assert!(matches!(*source, EnvError::NonFiniteAction { index: 0, .. }))
        }
        other => panic!("unexpected {other:?}"),
    }
    assert!(matches!(v.step(&[vec![0.0, 0.0]]), Err(EnvError::Config(_))));
    assert!(VecEnv::<TurtleEnv>::new(vec![], 1).is_err());
}

#[test]
fn boxed_dyn_envs_work_in_the_runner() {
    let boxed: Vec<Box<dyn Env>> = envs(2).into_iter().map(|e| Box::new(e) as Box<dyn Env>).collect();
    let mut v = VecEnv::new(boxed, 2).unwrap();
    let obs = v.reset(1).unwrap();
    assert_eq!(obs.len(), 2);
    assert_eq!(v.observation_space().dim(), 5);
    assert_eq!(v.action_space().dim(), 2);
}

#[test]
fn run_episode_and_step_rate_helpers() {
    use blimpsim::env::{measure_step_rate, run_episode};
    let mut env = envs(1).pop().unwrap();
    let mut rewards = 0.0;
    let mut n = 0;
    let s = run_episode(&mut env, 4, Some(300), policy, |r| {
        rewards += r.reward;
        n += 1;
    })
    .unwrap();
    assert_eq!((s.steps, n), (300, 300));
    assert!(!s.truncated && !s.terminated);
    assert!((s.total_reward - rewards).abs() < 1e-9);
    let s = run_episode(&mut env, 4, None, policy, |_| {}).unwrap();
    assert_eq!(s.steps, 2000);
    assert!(s.truncated);
    assert_eq!(s.last_info.unwrap().step, 2000);
    let mut v = VecEnv::new(envs(2), 2).unwrap();
    let rate = measure_step_rate(&mut v, 1, 100).unwrap();
    assert!(rate.is_finite() && rate > 0.0);
}
