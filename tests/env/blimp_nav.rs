//! BlimpNavEnv on a kinematic stand-in for the physics: coil runs, failures,
//! training episodes, noise and determinism.
#![allow(clippy::needless_range_loop)]

use crate::common::env::{BlimpPursuit, ConstController, KinematicBlimp};
use blimpsim::env::blimp::wind_from_speed_direction;
use blimpsim::env::blimp_task::{blimp_energy, relative, scaled_task_state};
use blimpsim::env::{
    blimp_nav_env, BlimpNavConfig, BlimpNavEnv, BuoyancySetting, Env, EnvError, Event, FailureReason, QDistribution,
    QMode, StepResult, Trajectory, VecEnv, WindSetting,
};
use std::sync::atomic::Ordering;

fn coil_env(cfg: BlimpNavConfig, q: f64) -> BlimpNavEnv<KinematicBlimp> {
    blimp_nav_env(cfg, KinematicBlimp::new(), Box::new(BlimpPursuit), QDistribution::Const(q), QMode::PerEpisode)
        .unwrap()
}

fn run(env: &mut BlimpNavEnv<KinematicBlimp>, seed: u64, action: [f64; 4], max: usize) -> Vec<StepResult> {
    env.reset(seed).unwrap();
    let mut out = Vec::new();
    for _ in 0..max {
        let r = env.step(&action).unwrap();
        let done = r.done();
        out.push(r);
        if done {
            break;
        }
    }
    out
}

#[test]
fn base_controller_completes_the_coil() {
    let mut env = coil_env(BlimpNavConfig::coil_test(), 1.0);
    let steps = run(&mut env, 7, [0.0; 4], 20_000);
    let last = steps.last().unwrap();
    assert!(last.terminated && !last.truncated);
    assert!(last.info.has_event(|e| *e == Event::Success));
    let rep = env.task().coil_report().unwrap();
    assert!(rep.success, "{rep:?}");
    assert_eq!(rep.hits, 19);
    assert!(rep.sim_time_s < 1200.0);
    // Hits come in coil order, repeating after waypoint 14.
    let hits: Vec<usize> = steps
        .iter()
        .flat_map(|s| s.info.events.iter())
        .filter_map(|e| match e {
            Event::WaypointHit { waypoint_index, .. } => Some(*waypoint_index),
            _ => None,
        })
        .collect();
    let expect: Vec<usize> = (0..19).map(|i| i % 15).collect();
    assert_eq!(hits, expect);
    // Every hit was within 10 m of the waypoint active during that step.
    for s in &steps {
        if s.info.has_event(|e| matches!(e, Event::WaypointHit { .. })) {
            assert!(s.info.distance_m <= 10.0);
        }
    }
    // T, L, E recomputed independently from the infos, from the 5th hit on.
    let mut hits_so_far = 0;
    let (mut t, mut l, mut abs) = (0u64, 0.0, [0.0; 4]);
    for s in &steps {
        if s.info.has_event(|e| matches!(e, Event::WaypointHit { .. })) {
            hits_so_far += 1;
        }
        if hits_so_far >= 5 {
            t += 1;
            l += s.info.distance_m;
            for i in 0..4 {
                abs[i] += s.info.mixed_command[i].abs();
            }
        }
    }
    assert_eq!(rep.metrics.t_steps, t);
    assert!((rep.metrics.l_m - l / t as f64).abs() < 1e-9);
    let e = blimp_energy(&abs.map(|a| a / t as f64));
    assert!((rep.metrics.energy - e).abs() < 1e-12);
    assert_eq!(rep.total_steps as usize, steps.len());
    eprintln!(
        "stand-in coil: T {} L {:.2} m E {:.4} time {:.1} s",
        t, rep.metrics.l_m, rep.metrics.energy, rep.sim_time_s
    );
}

#[test]
fn coil_fails_past_1200_s() {
    // q = 0 with a zero agent: the blimp hovers at the start.
    let mut env = coil_env(BlimpNavConfig::coil_test(), 0.0);
    let steps = run(&mut env, 1, [0.0; 4], 20_000);
    let last = steps.last().unwrap();
    assert_eq!(steps.len(), 12_000);
    assert!(last.truncated && !last.terminated);
    assert_eq!(last.info.failure(), Some(&FailureReason::TimeLimit { limit_s: 1200.0 }));
    let rep = env.task().coil_report().unwrap();
    assert!(!rep.success && rep.hits == 0);
}

#[test]
fn divergence_is_a_failure_not_an_error() {
    let mut dynamics = KinematicBlimp::new();
    dynamics.diverge_after = Some(30);
    let mut env = blimp_nav_env(
        BlimpNavConfig::coil_test(),
        dynamics,
        Box::new(BlimpPursuit),
        QDistribution::Const(1.0),
        QMode::PerEpisode,
    )
    .unwrap();
    env.reset(3).unwrap();
    for k in 1..=31 {
        let r = env.step(&[0.0; 4]).unwrap();
        if k < 31 {
            assert!(!r.done());
        } else {
            assert!(r.terminated);
            assert!(matches!(r.info.failure(), Some(FailureReason::Diverged { .. })));
            assert!(r.reward.is_finite() && r.reward < 0.0);
            assert!(r.observation.iter().all(|v| v.is_finite()), "{:?}", r.observation);
            assert!(r.info.pose.position_m.iter().all(|v| v.is_finite()));
        }
    }
    let rep = env.task().coil_report().unwrap();
    assert!(!rep.success && rep.fail_reason.unwrap().contains("diverged"));
    assert!(matches!(env.step(&[0.0; 4]).unwrap_err(), EnvError::NeedsReset));
}

#[test]
fn sinking_below_the_floor_fails() {
    let cfg = BlimpNavConfig {
        min_altitude_m: Some(95.0),
        buoyancy: BuoyancySetting::Fixed { level: 0.99 },
        ..BlimpNavConfig::training()
    };
    let (ctl, _) = ConstController::boxed(&[0.0; 4]);
    let mut env = blimp_nav_env(cfg, KinematicBlimp::new(), ctl, QDistribution::Const(1.0), QMode::PerStep).unwrap();
    let steps = run(&mut env, 2, [0.0; 4], 2400);
    let last = steps.last().unwrap();
    // 0.1 m/s sink from 100 m: below 95 m after ~50 s (the action noise
    // on the commands moves the stand-in by a few tenths of a second).
    assert!(last.terminated);
    assert!(matches!(last.info.failure(), Some(FailureReason::Ground { .. })));
    assert!((last.info.time_s - 50.0).abs() < 1.0, "{}", last.info.time_s);
}

#[test]
fn training_episode_hits_advance_and_truncate_at_2400() {
    let cfg = BlimpNavConfig::training();
    let mut env = blimp_nav_env(
        cfg,
        KinematicBlimp::new(),
        Box::new(BlimpPursuit),
        "uniform:0,1".parse().unwrap(),
        QMode::PerStep,
    )
    .unwrap();
    let steps = run(&mut env, 11, [0.0; 4], 5000);
    assert_eq!(steps.len(), 2400);
    assert!(steps.last().unwrap().truncated);
    let n_wp = env.task().waypoints().len();
    assert!((4..=7).contains(&n_wp));
    let mut hits = 0;
    for s in &steps {
        let hit = s.info.has_event(|e| matches!(e, Event::WaypointHit { .. }));
        let success = &s.info.reward_terms[0];
        assert_eq!(success.raw, if hit { 1.0 } else { 0.0 });
        if hit {
            assert!(s.info.distance_m <= 5.0);
            assert_eq!(s.info.goal_index, hits % n_wp);
            hits += 1;
        }
        assert!(env.observation_space().contains(&s.observation));
        assert_eq!(s.info.conditions.unwrap().buoyancy, 1.0);
    }
    // q in (0, 1) per step: the pursuit controller is diluted but still gets there.
    assert!(hits >= 3, "hits {hits}");
}

#[test]
fn waypoint_change_resets_the_base_controller() {
    let (ctl, resets) = ConstController::boxed(&[0.0; 4]);
    let mut env = blimp_nav_env(
        BlimpNavConfig::coil_test(),
        KinematicBlimp::new(),
        ctl,
        QDistribution::Const(0.0),
        QMode::PerEpisode,
    )
    .unwrap();
    env.reset(0).unwrap();
    let after_reset = resets.load(Ordering::SeqCst);
    // The agent flies (q = 0): straight toward waypoint 0 at (50, 0, 100);
    // here we just place the blimp next to it.
    env.task_mut().dynamics_mut().s.position_m = [45.0, 0.0, 100.0];
    let r = env.step(&[0.0; 4]).unwrap();
    assert!(r.info.has_event(|e| matches!(e, Event::WaypointHit { waypoint_index: 0, hits: 1 })));
    assert_eq!(resets.load(Ordering::SeqCst), after_reset + 1);
    assert_eq!(
        env.task().active_waypoint(),
        [50.0 * (std::f64::consts::PI / 4.0).cos(), 50.0 * (std::f64::consts::PI / 4.0).sin(), 103.0]
    );
}

#[test]
fn observation_and_action_noise() {
    let (ctl, _) = ConstController::boxed(&[0.3, -0.2, -0.7, 0.5]);
    let mut env = blimp_nav_env(
        BlimpNavConfig::coil_test(),
        KinematicBlimp::new(),
        ctl,
        QDistribution::Const(0.5),
        QMode::PerEpisode,
    )
    .unwrap();
    let obs = env.reset(4).unwrap();
    assert_eq!(obs.len(), 8);
    assert_eq!(&obs[3..7], &[0.3, -0.2, -0.7, 0.5]);
    assert_eq!(obs[7], 0.5);
    let mut obs_dev = Vec::new();
    let mut act_dev = Vec::new();
    for _ in 0..3000 {
        let r = env.step(&[0.1, 0.2, -0.3, 0.4]).unwrap();
        let st = env.task().state();
        let clean = scaled_task_state(&relative(st.position_m, st.yaw_rad, env.task().active_waypoint()));
        for i in 0..3 {
            obs_dev.push(r.observation[i] - clean[i]);
        }
        for i in 0..4 {
            let d = r.info.applied_command[i] - r.info.mixed_command[i];
            assert!((d - r.info.disturbance[i]).abs() < 1e-12, "applied = mixed + noise (no clipping here)");
            act_dev.push(d);
        }
    }
    let sd = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    assert!((sd(&obs_dev) - 0.02).abs() < 0.002, "obs noise sd {}", sd(&obs_dev));
    assert!((sd(&act_dev) - 0.05).abs() < 0.003, "action noise sd {}", sd(&act_dev));
}

fn randomised() -> BlimpNavConfig {
    BlimpNavConfig {
        wind: WindSetting::Random { max_horizontal_mps: 1.0, max_vertical_mps: 0.1, turbulence: true },
        buoyancy: BuoyancySetting::Random { low: 0.99, high: 1.01 },
        ..BlimpNavConfig::training()
    }
}

#[test]
fn same_seed_same_trajectory_and_randomised_conditions() {
    let mk = || {
        blimp_nav_env(
            randomised(),
            KinematicBlimp::new(),
            Box::new(BlimpPursuit),
            "beta:2,8".parse().unwrap(),
            QMode::PerStep,
        )
        .unwrap()
    };
    let (mut a, mut b) = (mk(), mk());
    let ra = run(&mut a, 99, [0.2, -0.1, 0.0, 0.3], 300);
    let rb = run(&mut b, 99, [0.2, -0.1, 0.0, 0.3], 300);
    assert_eq!(ra, rb);
    let rc = run(&mut b, 100, [0.2, -0.1, 0.0, 0.3], 300);
    assert_ne!(ra[10].info.pose, rc[10].info.pose);
    // Conditions are drawn per episode within their bounds.
    let mut winds = Vec::new();
    for seed in 0..20 {
        let s = run(&mut a, seed, [0.0; 4], 1);
        let c = s[0].info.conditions.unwrap();
        assert!(c.wind_mean_mps[0].abs() <= 1.0 && c.wind_mean_mps[2].abs() <= 0.1);
        assert!((0.99..=1.01).contains(&c.buoyancy) && c.turbulence);
        winds.push(c.wind_mean_mps[0]);
    }
    winds.dedup();
    assert_eq!(winds.len(), 20);
}

#[test]
fn same_waypoints_for_different_q() {
    // The q stream is separate: changing q does not change the episode setup.
    let mk = |q: &str| {
        blimp_nav_env(
            BlimpNavConfig::training(),
            KinematicBlimp::new(),
            Box::new(BlimpPursuit),
            q.parse().unwrap(),
            QMode::PerStep,
        )
        .unwrap()
    };
    let (mut a, mut b) = (mk("const:0.3"), mk("uniform:0,1"));
    a.reset(5).unwrap();
    b.reset(5).unwrap();
    assert_eq!(a.task().waypoints(), b.task().waypoints());
}

#[test]
fn vectorised_blimp_is_identical_for_1_and_2_threads() {
    let mk = |threads| {
        let envs: Vec<_> = (0..3)
            .map(|_| {
                blimp_nav_env(
                    randomised(),
                    KinematicBlimp::new(),
                    Box::new(BlimpPursuit),
                    "uniform:0,1".parse().unwrap(),
                    QMode::PerStep,
                )
                .unwrap()
            })
            .collect();
        VecEnv::new(envs, threads).unwrap()
    };
    let roll = |threads| {
        let mut v = mk(threads);
        let mut obs = v.reset(42).unwrap();
        let mut log = Vec::new();
        for _ in 0..2600 {
            let acts: Vec<Vec<f64>> = obs.iter().map(|o| vec![-o[2], o[0], -0.5 * o[1], 0.4]).collect();
            let r = v.step(&acts).unwrap();
            obs = r.iter().map(|s| s.observation.clone()).collect();
            log.push(r);
        }
        (log, v.episodes())
    };
    let (l1, e1) = roll(1);
    let (l2, e2) = roll(2);
    assert_eq!(e1, vec![1, 1, 1], "every env truncated once at 2400 steps");
    assert_eq!(e1, e2);
    assert!(l1 == l2, "trajectories differ between 1 and 2 threads");
}

#[test]
fn wind_direction_helper() {
    let w = wind_from_speed_direction(1.0, 90.0);
    assert!(w[0].abs() < 1e-12 && (w[1] - 1.0).abs() < 1e-12 && w[2] == 0.0);
    assert_eq!(wind_from_speed_direction(0.5, 0.0), [0.5, 0.0, 0.0]);
}

#[test]
fn invalid_configs_are_rejected() {
    let bad = [
        BlimpNavConfig { trigger_radius_m: 0.0, ..BlimpNavConfig::coil_test() },
        BlimpNavConfig { control_dt_s: f64::NAN, ..BlimpNavConfig::coil_test() },
        BlimpNavConfig { buoyancy: BuoyancySetting::Random { low: 1.1, high: 0.9 }, ..BlimpNavConfig::training() },
        BlimpNavConfig {
            wind: WindSetting::Fixed { mean_mps: [f64::INFINITY, 0.0, 0.0], turbulence: false },
            ..BlimpNavConfig::training()
        },
        BlimpNavConfig {
            trajectory: Trajectory::Coil(blimpsim::env::CoilRunConfig { time_limit_s: -1.0, ..Default::default() }),
            ..BlimpNavConfig::coil_test()
        },
        BlimpNavConfig { obs_noise_std: -0.1, ..BlimpNavConfig::training() },
    ];
    for cfg in bad {
        let r = blimp_nav_env(
            cfg.clone(),
            KinematicBlimp::new(),
            Box::new(BlimpPursuit),
            QDistribution::Const(1.0),
            QMode::PerEpisode,
        );
        match r {
            Err(EnvError::Config(m)) => assert!(!m.is_empty()),
            Err(e) => panic!("unexpected error {e}"),
            Ok(_) => panic!("accepted {cfg:?}"),
        }
    }
}

#[test]
fn coil_ground_failure_counts_the_step_once() {
    let cfg = BlimpNavConfig { min_altitude_m: Some(99.0), ..BlimpNavConfig::coil_test() };
    let (ctl, _) = ConstController::boxed(&[0.0, -1.0, 0.0, 0.0]);
    let mut env = blimp_nav_env(cfg, KinematicBlimp::new(), ctl, QDistribution::Const(1.0), QMode::PerEpisode).unwrap();
    let steps = run(&mut env, 0, [0.0; 4], 1000);
    let last = steps.last().unwrap();
    assert!(last.terminated && matches!(last.info.failure(), Some(FailureReason::Ground { .. })));
    let rep = env.task().coil_report().unwrap();
    assert_eq!(rep.total_steps as usize, steps.len());
    assert!(rep.fail_reason.unwrap().contains("ground"));
}

#[test]
fn dynamics_errors_stay_typed_in_the_env_error_chain() {
    use blimpsim::env::blimp::DynamicsError;
    use std::error::Error;
    let e = EnvError::from(DynamicsError::Invalid("command out of range".into()));
    let source = e.source().expect("the dynamics error is the source");
    assert!(
        matches!(source.downcast_ref::<DynamicsError>(), Some(DynamicsError::Invalid(m)) if m == "command out of range")
    );
    let vec_err = EnvError::InVector { index: 3, source: Box::new(e) };
    // Each level says its own part once; the cause is one `source()` away.
    assert_eq!(vec_err.to_string(), "environment 3");
    assert_eq!(vec_err.source().unwrap().to_string(), "simulation error");
}

#[test]
fn physics_errors_stay_typed_under_the_dynamics_error() {
    use blimpsim::env::{BlimpDynamics, DynamicsError};
    use blimpsim::physics::{Blimp, PhysicsError};
    let mut b = Blimp::load_default().unwrap();
    let e = BlimpDynamics::set_buoyancy(&mut b, 5.0, blimpsim::physics::BuoyancyRule::LiftRatio).unwrap_err();
    assert!(matches!(e, DynamicsError::Simulation(_)), "{e:?}");
    let source = std::error::Error::source(&e).expect("the physics error is the source");
    assert!(
        matches!(source.downcast_ref::<PhysicsError>(), Some(PhysicsError::InvalidConfig(m)) if m.contains("buoyancy_level")),
        "{source}"
    );
}
