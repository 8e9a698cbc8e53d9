//! TurtleSim: unicycle motion against the analytic solution, reward terms,
//! reset on success, the random-walk disturbance, and the test episode.

use crate::common::env::{ConstController, TurtleP};
use blimpsim::env::turtle::{turtle_energy, TurtleTestAccumulator};
use blimpsim::env::{turtle_actions as ta, turtle_env, Env, Event, QDistribution, QMode, TurtleConfig, TurtleEnv};
use std::f64::consts::PI;
use std::sync::atomic::Ordering;

fn quiet() -> TurtleConfig {
    TurtleConfig { disturbance_bound: 0.0, ..TurtleConfig::training() }
}

/// A turtle env whose commands come only from a constant base controller.
fn driven(cfg: TurtleConfig, v_mps: f64, w_rad_s: f64) -> TurtleEnv {
    let (ctl, _) = ConstController::boxed(&[ta::v_to_normalised(v_mps), ta::omega_to_normalised(w_rad_s)]);
    turtle_env(cfg, ctl, QDistribution::Const(1.0), QMode::PerEpisode).unwrap()
}

fn park_goal_far(env: &mut TurtleEnv, x: f64, y: f64) {
    // A goal far from the test path, so no success interferes.
    env.task_mut().set_goal([x, y]);
}

#[test]
fn constant_turn_follows_the_analytic_circle() {
    let (v, w) = (5.0, 2.0);
    let mut env = driven(quiet(), v, w);
    env.reset(3).unwrap();
    let (x0, y0, th0) = (5.55, 5.55, 0.3);
    env.task_mut().set_pose(x0, y0, th0);
    park_goal_far(&mut env, 0.2, 0.2);
    let r = v / w;
    let (cx, cy) = (x0 - r * th0.sin(), y0 + r * th0.cos());
    for k in 1..=700 {
        let s = env.step(&[0.0, 0.0]).unwrap();
        let t = k as f64 * 0.01;
        let th = th0 + w * t;
        let (x, y) = (cx + r * th.sin(), cy - r * th.cos());
        let p = s.info.pose.position_m;
        assert!((p[0] - x).abs() < 1e-9 && (p[1] - y).abs() < 1e-9, "step {k}: {p:?} vs ({x}, {y})");
        let dth = (s.info.pose.yaw_rad - th).rem_euclid(2.0 * PI);
        assert!(dth < 1e-9 || 2.0 * PI - dth < 1e-9, "heading at step {k}");
        assert!((s.info.time_s - t).abs() < 1e-12);
        assert_eq!(s.info.applied_command, vec![v, w]);
        // Quaternion of the planar pose.
        let q = s.info.pose.quat_wxyz;
        assert!(
            (2.0 * q[3].atan2(q[0]) - s.info.pose.yaw_rad)
                .rem_euclid(2.0 * PI)
                .min(2.0 * PI - (2.0 * q[3].atan2(q[0]) - s.info.pose.yaw_rad).rem_euclid(2.0 * PI))
                < 1e-9
        );
    }
}

#[test]
fn straight_line_and_wall() {
    let mut env = driven(quiet(), 2.0, 0.0);
    env.reset(4).unwrap();
    env.task_mut().set_pose(2.0, 3.0, 0.5);
    park_goal_far(&mut env, 10.5, 0.5);
    for k in 1..=100 {
        let s = env.step(&[0.0, 0.0]).unwrap();
        let d = 2.0 * 0.01 * k as f64;
        let p = s.info.pose.position_m;
        assert!((p[0] - (2.0 + d * 0.5f64.cos())).abs() < 1e-12);
        assert!((p[1] - (3.0 + d * 0.5f64.sin())).abs() < 1e-12);
    }
    // Full speed into the +x wall stops at the arena edge.
    let mut env = driven(quiet(), 10.0, 0.0);
    env.reset(4).unwrap();
    env.task_mut().set_pose(9.0, 5.0, 0.0);
    park_goal_far(&mut env, 1.0, 1.0);
    for _ in 0..100 {
        env.step(&[0.0, 0.0]).unwrap();
    }
    let (x, y, _) = env.task().pose();
    assert_eq!(x, 11.1);
    assert!((y - 5.0).abs() < 1e-12);
}

#[test]
fn reward_terms_success_and_new_goal() {
    let (ctl, resets) = ConstController::boxed(&[ta::v_to_normalised(5.0), 0.0]);
    let mut env = turtle_env(quiet(), ctl, QDistribution::Const(1.0), QMode::PerEpisode).unwrap();
    env.reset(8).unwrap();
    let resets_after_reset = resets.load(Ordering::SeqCst);
    // Heading +x, goal 0.32 m ahead: 5 m/s covers 0.05 m per step.
    env.task_mut().set_pose(3.0, 4.0, 0.0);
    env.task_mut().set_goal([3.32, 4.0]);
    for k in 1..=6 {
        let s = env.step(&[0.0, 0.0]).unwrap();
        let l = 0.32 - 0.05 * k as f64;
        assert!((s.info.distance_m - l).abs() < 1e-12);
        let track = &s.info.reward_terms[1];
        assert_eq!((track.name.as_str(), track.weight), ("track", 0.1));
        assert!((track.value + 0.1 * l).abs() < 1e-12);
        let success = &s.info.reward_terms[0];
        assert_eq!((success.name.as_str(), success.weight), ("success", 500.0));
        if l > 0.1 {
            assert_eq!(success.raw, 0.0, "step {k}");
            assert!(s.info.events.is_empty());
            assert!((s.reward + 0.1 * l).abs() < 1e-12);
        } else {
            // l = 0.07 m after the 5th step: success.
            assert_eq!(k, 5);
            assert_eq!(success.raw, 1.0);
            assert!((s.reward - (500.0 - 0.1 * l)).abs() < 1e-9);
            assert_eq!(s.info.events, vec![Event::GoalReached { goal_index: 0, reached: 1 }]);
            assert!(!s.terminated && !s.truncated, "success does not end a training episode");
            let g = env.task().goal();
            assert!(g != [3.32, 4.0], "a new goal is drawn");
            assert_eq!(resets.load(Ordering::SeqCst), resets_after_reset + 1, "base controller reset");
            assert_eq!(env.task().goals_reached(), 1);
            break;
        }
    }
    // Info refers to the new goal from now on.
    let s = env.step(&[0.0, 0.0]).unwrap();
    assert_eq!(s.info.goal_index, 1);
}

#[test]
fn random_walk_disturbance_enters_in_physical_units() {
    let long = |c: TurtleConfig| TurtleConfig { episode_steps: Some(5000), goal_timeout_steps: None, ..c };
    for (cfg, bound) in [(long(TurtleConfig::training()), 1.0), (long(TurtleConfig::testing()), 5.0)] {
        let (v, w) = (5.0, 0.0);
        let mut env = driven(cfg.clone(), v, w);
        env.reset(12).unwrap();
        let mut prev = [0.0f64, 0.0];
        let mut max_abs: f64 = 0.0;
        let mut incs = Vec::new();
        for _ in 0..4000 {
            // Keep the turtle away from walls and goals: only the command matters here.
            env.task_mut().set_pose(5.5, 5.5, 0.0);
            env.task_mut().set_goal([0.5, 10.5]);
            let s = env.step(&[0.0, 0.0]).unwrap();
            let d = [s.info.disturbance[0], s.info.disturbance[1]];
            for i in 0..2 {
                assert!(d[i].abs() <= bound);
                if d[i].abs() < bound && prev[i].abs() < bound {
                    incs.push(d[i] - prev[i]);
                }
                max_abs = max_abs.max(d[i].abs());
            }
            assert_eq!(s.info.applied_command[0], (v + d[0]).clamp(0.0, 10.0));
            assert_eq!(s.info.applied_command[1], (w + d[1]).clamp(-20.0, 20.0));
            prev = d;
        }
        assert_eq!(max_abs, bound, "the walk reaches its bound");
        // Unclamped increments are N(0, 1) (truncation near the bounds
        // shrinks the spread a little).
        let n = incs.len() as f64;
        let var = incs.iter().map(|x| x * x).sum::<f64>() / n;
        assert!(var > 0.3 && var < 1.1, "increment variance {var} (bound {bound})");
    }
}

#[test]
fn test_episode_counts_100_goals_and_energy() {
    let base = Box::new(TurtleP { k_v: 4.0, k_w: 20.0 });
    let mut env = turtle_env(TurtleConfig::testing(), base, QDistribution::Const(1.0), QMode::PerEpisode).unwrap();
    env.reset(2024).unwrap();
    let mut acc = TurtleTestAccumulator::default();
    let mut events = (0, 0);
    let last;
    let (mut sum_v, mut sum_w, mut n) = (0.0, 0.0, 0.0);
    loop {
        let s = env.step(&[0.0, 0.0]).unwrap();
        acc.record(&s.info);
        sum_v += ta::normalised_to_v(s.info.mixed_command[0]).abs();
        sum_w += ta::normalised_to_omega(s.info.mixed_command[1]).abs();
        n += 1.0;
        for e in &s.info.events {
            match e {
                Event::GoalReached { .. } => events.0 += 1,
                Event::GoalTimedOut { .. } => events.1 += 1,
                _ => {}
            }
        }
        assert!(!s.truncated);
        if s.terminated {
            last = Some(s);
            break;
        }
    }
    let sum = acc.summary();
    eprintln!("turtle P test episode: {sum:?}");
    assert_eq!(sum.goals_attempted, 100);
    assert_eq!((sum.goals_reached, sum.goals_attempted - sum.goals_reached), events);
    assert_eq!(sum.t_steps as f64, n);
    assert!((sum.mean_abs_v_mps - sum_v / n).abs() < 1e-9);
    assert!((sum.energy - (0.25 * sum_v / n + 0.75 * sum_w / n)).abs() < 1e-9);
    assert_eq!(turtle_energy(5.58, 4.72), 0.25 * 5.58 + 0.75 * 4.72);
    let last = last.unwrap();
    let success = last.info.has_event(|e| *e == Event::Success);
    assert_eq!(success, sum.goals_reached == 100);
    // A saturated P controller copes with the +-5 test disturbance.
    assert!(sum.goals_reached >= 95, "reached only {}", sum.goals_reached);
    assert!(matches!(env.step(&[0.0, 0.0]), Err(blimpsim::env::EnvError::NeedsReset)));
}

#[test]
fn training_episode_truncates_at_2000_steps() {
    let mut env = driven(TurtleConfig::training(), 0.0, 0.0);
    env.reset(1).unwrap();
    for k in 1..=2000 {
        let s = env.step(&[0.0, 0.0]).unwrap();
        assert_eq!(s.truncated, k == 2000);
        assert!(!s.terminated);
    }
}

#[test]
fn observation_scaling() {
    let mut env = driven(quiet(), 0.0, 0.0);
    env.reset(1).unwrap();
    env.task_mut().set_pose(1.0, 1.0, 0.0);
    env.task_mut().set_goal([1.0, 4.0]);
    let obs = env.step(&[0.0, 0.0]).unwrap().observation;
    // Goal straight left: theta = pi/2 -> 0.5; l = 3 m on the diagonal scale.
    let diag = 11.1 * 2f64.sqrt();
    assert!((obs[0] - 0.5).abs() < 1e-12);
    assert!((obs[1] - (2.0 * 3.0 - diag) / diag).abs() < 1e-12);
    assert_eq!(obs.len(), 5);
    assert_eq!(obs[4], 1.0);
}
