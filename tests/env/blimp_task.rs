//! Blimp task pieces without physics: observation scaling, reward rules one
//! by one, energy, waypoint generation, coil geometry, triggering, the
//! coil-run bookkeeping and b_score.

use blimpsim::env::blimp_task::*;
use blimpsim::env::metrics::{b_scores, BScoreWeights, Trial};
use blimpsim::env::waypoints::*;
use blimpsim::env::FailureReason;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

#[test]
fn relative_geometry_and_scaling() {
    // Blimp at (10, 0, 90) heading +y; waypoint at (10, 30, 130): 40 m above,
    // 30 m ahead, straight on the nose.
    let r = relative([10.0, 0.0, 90.0], PI / 2.0, [10.0, 30.0, 130.0]);
    assert!((r.altitude_error_m - 40.0).abs() < 1e-12);
    assert!((r.planar_distance_m - 30.0).abs() < 1e-12);
    assert!((r.distance_m - 50.0).abs() < 1e-12);
    assert!(r.yaw_error_rad.abs() < 1e-12);
    let s = scaled_task_state(&r);
    assert!((s[0] - 0.4).abs() < 1e-12);
    assert!((s[1] - (2.0 * 50.0 / (100.0 * 3f64.sqrt()) - 1.0)).abs() < 1e-12);
    assert!(s[2].abs() < 1e-12);
    // Waypoint behind-left: yaw error +3pi/4 -> 0.75; beyond-range values clip.
    let r = relative([0.0, 0.0, 100.0], 0.0, [-100.0, 100.0, -200.0]);
    assert!((r.yaw_error_rad - 0.75 * PI).abs() < 1e-12);
    let s = scaled_task_state(&r);
    assert_eq!(s[0], -1.0);
    assert!((s[2] - 0.75).abs() < 1e-12);
    assert_eq!(scaled_task_state(&relative([0.0; 3], 0.0, [500.0, 0.0, 0.0]))[1], 1.0);
    // Distance 0 maps to -1.
    assert_eq!(scaled_task_state(&relative([1.0, 2.0, 3.0], 0.0, [1.0, 2.0, 3.0]))[1], -1.0);
}

#[test]
fn observation_layout_and_noise() {
    let o = blimp_observation([0.1, -0.2, 0.3], &[0.4, -0.5, -1.0, 0.5], 0.7);
    assert_eq!(o, [0.1, -0.2, 0.3, 0.4, -0.5, -1.0, 0.5, 0.7]);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let n = 50_000;
    let mut sum = [0.0; 3];
    let mut sq = [0.0; 3];
    for _ in 0..n {
        let s = add_observation_noise([0.0, 0.5, -0.5], OBS_NOISE_STD, &mut rng);
        let base = [0.0, 0.5, -0.5];
        for i in 0..3 {
            let d = s[i] - base[i];
            sum[i] += d;
            sq[i] += d * d;
        }
    }
    for i in 0..3 {
        let mean = sum[i] / n as f64;
        let sd = (sq[i] / n as f64 - mean * mean).sqrt();
        assert!(mean.abs() < 5.0 * 0.02 / (n as f64).sqrt());
        assert!((sd - 0.02).abs() < 0.0005, "sd {sd}");
    }
    // Noise never pushes the state out of [-1, 1].
    for _ in 0..1000 {
        let s = add_observation_noise([1.0, -1.0, 0.999], 0.02, &mut rng);
        assert!(s.iter().all(|v| (-1.0..=1.0).contains(v)));
    }
}

#[test]
fn tracking_reward_weights() {
    let w = BlimpRewardWeights::default();
    assert_eq!((w.success, w.track, w.penalty), (500.0, 1.0, 10.0));
    assert_eq!((w.track_z, w.track_l, w.track_yaw), (2.0, 5.0, 2.0));
    let r = Relative {
        altitude_error_m: -50.0,
        distance_m: 86.602_540_378_443_86,
        planar_distance_m: 0.0,
        yaw_error_rad: -PI / 4.0,
    };
    // 2 * 0.5 + 5 * 0.5 + 2 * 0.25 = 4.
    assert!((tracking_reward(&r, &w) + 4.0).abs() < 1e-12);
    let at_goal = Relative { altitude_error_m: 0.0, distance_m: 0.0, planar_distance_m: 0.0, yaw_error_rad: 0.0 };
    assert_eq!(tracking_reward(&at_goal, &w), 0.0);
}

fn rules(a: [f64; 4], u: [f64; 4]) -> (f64, [bool; 5]) {
    let p = delta_penalty(&a, &u);
    (p.total, p.fired)
}

#[test]
fn penalty_rule_1_rudder_against_controller() {
    // Opposite signs and more than 0.4 apart.
    assert_eq!(rules([0.3, 0.0, 0.0, 0.0], [-0.2, 0.0, 0.0, 0.0]), (-0.5, [true, false, false, false, false]));
    // Opposite signs but close: no penalty.
    assert_eq!(rules([0.1, 0.0, 0.0, 0.0], [-0.2, 0.0, 0.0, 0.0]).0, 0.0);
    // Same sign, far apart: no penalty.
    assert_eq!(rules([1.0, 0.0, 0.0, 0.0], [0.1, 0.0, 0.0, 0.0]).0, 0.0);
}

#[test]
fn penalty_rule_2_elevator_against_controller() {
    assert_eq!(rules([0.0, -0.5, 0.0, 0.0], [0.0, 0.5, 0.0, 0.0]), (-0.5, [false, true, false, false, false]));
    assert_eq!(rules([0.0, -0.1, 0.0, 0.0], [0.0, 0.2, 0.0, 0.0]).0, 0.0);
}

#[test]
fn penalty_rule_3_servo_and_thrust_same_sign() {
    // Tilted backward (eps > 0) with forward thrust, and vice versa.
    assert_eq!(rules([0.0, 0.0, 0.5, 0.5], [0.0; 4]), (-0.5, [false, false, true, false, false]));
    assert_eq!(rules([0.0, 0.0, -0.5, -0.5], [0.0; 4]).0, -0.5);
    assert_eq!(rules([0.0, 0.0, -0.5, 0.5], [0.0; 4]).0, 0.0);
}

#[test]
fn penalty_rule_4_servo_agreement_bonus() {
    assert_eq!(rules([0.0, 0.0, -0.8, 0.0], [0.0, 0.0, -0.6, 0.0]), (1.0, [false, false, false, true, false]));
    assert_eq!(rules([0.0, 0.0, 0.8, 0.0], [0.0, 0.0, -0.6, 0.0]).0, 0.0);
}

#[test]
fn penalty_rule_5_extra_backward_tilt_when_descending() {
    // u_eta = -1, u_eps = 0.5 and a_eps > 0.7 fire rule 5; a_eps u_eps > 0 also
    // fires the bonus, and a_eps * a_delta = 0 keeps rule 3 quiet.
    let (t, f) = rules([0.0, -1.0, 0.8, 0.0], [0.0, -1.0, 0.5, -0.5]);
    assert_eq!(f, [false, false, false, true, true]);
    assert_eq!(t, 0.5);
    // a_eps exactly 0.7 is not "more than 0.7".
    assert!(!rules([0.0, -1.0, 0.7, 0.0], [0.0, -1.0, 0.5, -0.5]).1[4]);
    // The controller not at its descend limits: no rule 5.
    assert!(!rules([0.0, -1.0, 0.9, 0.0], [0.0, -0.9, 0.5, -0.5]).1[4]);
    assert!(!rules([0.0, -1.0, 0.9, 0.0], [0.0, -1.0, 0.6, -0.5]).1[4]);
}

#[test]
fn penalties_accumulate_and_reward_terms_weight_them() {
    let a = [0.5, 0.5, 0.5, 0.5];
    let u = [-0.5, -0.5, 0.5, 0.5];
    let (t, f) = rules(a, u);
    assert_eq!(f, [true, true, true, true, false]);
    assert_eq!(t, -0.5);
    let w = BlimpRewardWeights::default();
    let rel = Relative { altitude_error_m: 10.0, distance_m: 4.0, planar_distance_m: 0.0, yaw_error_rad: 0.0 };
    let terms = blimp_reward_terms(&rel, true, &a, &u, &w);
    let names: Vec<_> = terms.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(names, ["success", "track", "penalty"]);
    assert_eq!(terms[0].value, 500.0);
    assert!((terms[1].value - tracking_reward(&rel, &w)).abs() < 1e-15);
    assert_eq!(terms[2].value, -5.0);
}

#[test]
fn blimp_energy_formula() {
    // E = 0.15 |zeta| + 0.05 |eta| + 0.1 (1 - |eps|) + 0.7 |delta|.
    assert!((blimp_energy(&[0.47, 0.43, 0.71, 0.55]) - (0.0705 + 0.0215 + 0.029 + 0.385)).abs() < 1e-12);
    assert!((blimp_energy(&[0.0, 0.0, 1.0, 0.0])).abs() < 1e-15);
    assert!((blimp_energy(&[1.0, 1.0, 0.0, 1.0]) - 1.0).abs() < 1e-15);
}

#[test]
fn training_waypoints_follow_the_original_rules() {
    let cfg = TrainingWaypointConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let mut counts = [0usize; 8];
    for _ in 0..2000 {
        let wps = training_waypoints(&mut rng, &cfg).unwrap();
        counts[wps.len()] += 1;
        let mut prev = [0.0, 0.0, 100.0];
        for wp in &wps {
            assert!((wp[0] - prev[0]).abs() <= 40.0 && (wp[1] - prev[1]).abs() <= 40.0);
            assert!((70.0..=130.0).contains(&wp[2]));
            assert!(dist3(*wp, prev) > 10.0);
            prev = *wp;
        }
    }
    assert_eq!(counts[..4], [0, 0, 0, 0]);
    for c in &counts[4..] {
        assert!(*c > 400 && *c < 600, "counts {counts:?}");
    }
    // Same seed, same list.
    let a = training_waypoints(&mut ChaCha8Rng::seed_from_u64(5), &cfg).unwrap();
    let b = training_waypoints(&mut ChaCha8Rng::seed_from_u64(5), &cfg).unwrap();
    assert_eq!(a, b);
    // Impossible spacing is a clear error, not an endless loop.
    let bad = TrainingWaypointConfig { xy_range_m: 1.0, altitude_min_m: 100.0, altitude_max_m: 100.0, ..cfg };
    let e = training_waypoints(&mut rng, &bad).unwrap_err().to_string();
    assert!(e.contains("min_spacing_m"), "{e}");
}

#[test]
fn coil_geometry() {
    let c = coil_waypoints();
    assert_eq!(c.len(), 15);
    assert_eq!(c[0], [50.0, 0.0, 100.0]);
    // Counter-clockwise seen from above (x east, y north): waypoint 2 is a
    // quarter turn on, due north.
    assert!(c[2][0].abs() < 1e-12 && (c[2][1] - 50.0).abs() < 1e-12 && c[2][2] == 106.0);
    assert!((c[14][2] - 142.0).abs() < 1e-12);
    for (i, wp) in c.iter().enumerate() {
        // Radius 50 m, +3 m per waypoint.
        assert!((wp[0].hypot(wp[1]) - 50.0).abs() < 1e-9);
        assert!((wp[2] - (100.0 + 3.0 * i as f64)).abs() < 1e-12);
        if i > 0 {
            // 45 deg between neighbours, on a 50 m circle: 2 * 50 sin(22.5 deg).
            let p = c[i - 1];
            let chord = (wp[0] - p[0]).hypot(wp[1] - p[1]);
            assert!((chord - 100.0 * (PI / 8.0).sin()).abs() < 1e-9);
            // Counter-clockwise: the polar angle atan2(y, x) grows by 45 deg,
            // and the cross product of successive positions points up.
            let ang = wp[1].atan2(wp[0]) - p[1].atan2(p[0]);
            let ang = (ang + PI).rem_euclid(2.0 * PI) - PI;
            assert!((ang - PI / 4.0).abs() < 1e-12, "angle between {} and {i}", i - 1);
            assert!(p[0] * wp[1] - p[1] * wp[0] > 0.0);
        }
    }
    // Waypoint 8 completes one turn above waypoint 0.
    assert!((c[8][0] - c[0][0]).abs() < 1e-9 && (c[8][1] - c[0][1]).abs() < 1e-9);
}

#[test]
fn triggering_is_3d_inclusive_and_cyclic() {
    let wps = vec![[0.0, 0.0, 100.0], [20.0, 0.0, 100.0]];
    let mut t = WaypointTracker::new(wps, 5.0).unwrap();
    // 4 m horizontally but 4 m above: 5.66 m in 3-D, not triggered.
    assert!(t.update([4.0, 0.0, 104.0]).is_none());
    assert!(t.update([3.0, 0.0, 104.0]).is_some()); // exactly 5 m
    assert_eq!(t.active_index(), 1);
    assert!(t.update([0.0, 0.0, 100.0]).is_none(), "the old waypoint no longer triggers");
    let h = t.update([20.0, 4.9, 100.0]).unwrap();
    assert_eq!((h.waypoint_index, h.hits), (1, 2));
    assert_eq!(t.active_index(), 0, "the list repeats");
    // Coil radius 10 m.
    let mut c = WaypointTracker::new(coil_waypoints(), 10.0).unwrap();
    assert!(c.update([39.9, 0.0, 100.0]).is_none()); // 10.1 m
    assert!(c.update([40.0, 0.0, 100.0]).is_some());
    assert!(WaypointTracker::new(vec![], 5.0).is_err());
    assert!(WaypointTracker::new(vec![[0.0; 3]], 0.0).is_err());
    assert!(WaypointTracker::new(vec![[f64::NAN, 0.0, 0.0]], 1.0).is_err());
}

#[test]
fn coil_run_measures_from_the_fifth_hit_and_succeeds_after_19() {
    let mut run = CoilRun::new(CoilRunConfig::default()).unwrap();
    let mut t = 0.0;
    let mut k = 0u64;
    // 19 hits, every 10 steps; distance d = step index, command (k, ...).
    let mut expected = (0u64, 0.0, [0.0f64; 4]);
    'outer: for hit_no in 1..=19 {
        for j in 0..10 {
            k += 1;
            t += 0.1;
            let hit = j == 9;
            let d = k as f64;
            let cmd = [0.1, -0.2, -0.9, 0.5];
            let st = run.record(t, d, &cmd, hit).clone();
            let measured = if hit { hit_no >= 5 } else { hit_no > 5 };
            if measured {
                expected.0 += 1;
                expected.1 += d;
            }
            if hit_no == 19 && hit {
                assert_eq!(st, RunStatus::Succeeded);
                break 'outer;
            }
            assert_eq!(st, RunStatus::Running);
        }
    }
    let rep = run.report();
    assert!(rep.success && rep.fail_reason.is_none());
    assert_eq!(rep.hits, 19);
    assert_eq!(rep.total_steps, 190);
    // Window: from the step of hit 5 (step 50) to hit 19 (step 190): 141 steps.
    assert_eq!(rep.metrics.t_steps, 141);
    assert_eq!(expected.0, 141);
    assert!((rep.metrics.l_m - expected.1 / 141.0).abs() < 1e-9);
    assert!((rep.metrics.l_m - 120.0).abs() < 1e-9);
    let e = blimp_energy(&[0.1, 0.2, 0.9, 0.5]);
    assert!((rep.metrics.energy - e).abs() < 1e-12);
    // Recording after the end changes nothing.
    run.record(t + 0.1, 1.0, &[1.0; 4], true);
    assert_eq!(run.report(), rep);
}

#[test]
fn coil_run_fails_at_the_time_limit_and_on_divergence() {
    let mut run = CoilRun::new(CoilRunConfig::default()).unwrap();
    let mut st = RunStatus::Running;
    for k in 1..=12_000 {
        st = run.record(k as f64 * 0.1, 30.0, &[0.0; 4], k % 1000 == 0).clone();
        if k < 12_000 {
            assert_eq!(st, RunStatus::Running, "step {k}");
        }
    }
    assert_eq!(st, RunStatus::Failed { reason: FailureReason::TimeLimit { limit_s: 1200.0 } });
    let rep = run.report();
    assert!(!rep.success);
    assert_eq!(rep.hits, 12);
    assert!(rep.fail_reason.unwrap().contains("1200"));

    let mut run = CoilRun::new(CoilRunConfig::default()).unwrap();
    run.record(0.1, 30.0, &[0.0; 4], false);
    run.fail(0.2, FailureReason::Diverged { message: "qacc".into() });
    let rep = run.report();
    assert!(!rep.success && rep.fail_reason.unwrap().contains("diverged"));
    assert!(CoilRun::new(CoilRunConfig { measure_from_hit: 20, ..CoilRunConfig::default() }).is_err());
}

/// The paper's wind-robustness table (T, L, E, fails out of 9) reproduced by
/// b_score with sums over all successful trials.
#[test]
fn b_score_reproduces_the_papers_wind_table() {
    let rows = [
        ("PID-PPO q0", 2996.0, 37.74, 0.7252, 4, 86.50),
        ("PID-PPO q0.5", 4255.0, 70.88, 0.6048, 5, 81.38),
        ("PID-PPO q1", 2464.0, 33.55, 0.4927, 8, 89.15),
        ("Hinf-PPO q0", 2464.0, 35.12, 0.6813, 0, 88.28),
        ("Hinf-PPO q0.5", 2685.0, 38.07, 0.6830, 0, 87.49),
        ("Hinf-PPO q1", 3438.0, 35.98, 0.6739, 0, 85.65),
    ];
    let trials: Vec<Vec<Trial>> = rows
        .iter()
        .map(|&(_, t, l, e, fails, _)| {
            let mut v = vec![Trial { success: true, t_steps: t, l_m: l, energy: e }; 9 - fails];
            v.extend(vec![Trial { success: false, t_steps: 1e9, l_m: 1e9, energy: 1e9 }; fails]);
            v
        })
        .collect();
    let input: Vec<(&str, &[Trial])> = rows.iter().zip(&trials).map(|(r, t)| (r.0, t.as_slice())).collect();
    let out = b_scores(&input, BScoreWeights::BLIMP);
    for (row, r) in out.iter().zip(rows) {
        assert_eq!(row.failures, r.4);
        let b = row.b_score.unwrap();
        assert!((b - r.5).abs() < 0.02, "{}: {b} vs paper {}", r.0, r.5);
    }
    // A controller with only failures gets no score.
    let none = [Trial { success: false, t_steps: 1.0, l_m: 1.0, energy: 1.0 }];
    let one = [Trial { success: true, t_steps: 10.0, l_m: 2.0, energy: 0.5 }];
    let out = b_scores(&[("a", &none), ("b", &one)], BScoreWeights::TURTLE);
    assert_eq!(out[0].b_score, None);
    assert_eq!(out[0].failures, 1);
    // Alone: 100 (1 - 1 - 1) for the turtle weights.
    assert!((out[1].b_score.unwrap() + 100.0).abs() < 1e-12);
}
