//! Environment support for training: terminate-on-hit (blimp) and
//! terminate-on-success (turtle), the original reward variant, the failure
//! penalty, and the agent action clamped before the Delta rules.

use crate::common::env::{ConstController, KinematicBlimp};
use blimpsim::env::blimp::{blimp_nav_env, BlimpNavConfig};
use blimpsim::env::blimp_task::{relative, tracking_reward_of, BlimpRewardWeights, RewardVariant};
use blimpsim::env::mixer::QMode;
use blimpsim::env::turtle::{turtle_env, TurtleConfig};
use blimpsim::env::{Env, Event, FailureReason, QDistribution};

#[test]
fn original_reward_has_the_plus_14_offset() {
    let w = BlimpRewardWeights::default();
    let at = relative([0.0, 0.0, 100.0], 0.0, [0.0, 0.0, 100.0]);
    assert_eq!(tracking_reward_of(RewardVariant::Original, &at, &w), 14.0);
    assert_eq!(tracking_reward_of(RewardVariant::Paper, &at, &w), 0.0);
    // 86.6 m straight ahead: l = 0.5 of the range, (s_l + 1) = 1.
    let mid = relative([0.0, 0.0, 100.0], 0.0, [86.602_540_378_443_86, 0.0, 100.0]);
    assert!((tracking_reward_of(RewardVariant::Original, &mid, &w) - 9.0).abs() < 1e-9);
    assert!((tracking_reward_of(RewardVariant::Paper, &mid, &w) + 2.5).abs() < 1e-9);
}

#[test]
fn blimp_terminates_on_the_first_hit_and_penalises_failure() {
    let (ctl, _) = ConstController::boxed(&[0.0; 4]);
    let cfg = BlimpNavConfig { terminate_on_hit: true, failure_penalty: -100.0, ..BlimpNavConfig::training() };
    let mut env =
        blimp_nav_env(cfg.clone(), KinematicBlimp::new(), ctl, QDistribution::Const(0.0), QMode::PerEpisode).unwrap();
    env.reset(1).unwrap();
    let wp = env.task().active_waypoint();
    env.task_mut().dynamics_mut().s.position_m = [wp[0] + 1.0, wp[1], wp[2]];
    let r = env.step(&[0.0; 4]).unwrap();
    assert!(r.terminated && !r.truncated, "the hit ends the episode");
    assert!(r.info.has_event(|e| matches!(e, Event::WaypointHit { .. })));
    assert!(r.info.reward_terms.iter().all(|t| t.name != "failure"));
    // Leaving the envelope fails with the penalty.
    let (ctl, _) = ConstController::boxed(&[0.0; 4]);
    let far = BlimpNavConfig { max_waypoint_distance_m: Some(150.0), ..cfg };
    let mut env = blimp_nav_env(far, KinematicBlimp::new(), ctl, QDistribution::Const(0.0), QMode::PerEpisode).unwrap();
    env.reset(1).unwrap();
    let wp = env.task().active_waypoint();
    env.task_mut().dynamics_mut().s.position_m = [wp[0] + 160.0, wp[1], wp[2]];
    let r = env.step(&[0.0; 4]).unwrap();
    assert!(r.terminated);
    assert!(matches!(r.info.failure(), Some(FailureReason::OutOfEnvelope { .. })));
    let pen = r.info.reward_terms.iter().find(|t| t.name == "failure").unwrap();
    assert_eq!(pen.value, -100.0);
}

#[test]
fn delta_rules_see_the_clamped_action() {
    // u_servo = 0.5; a_servo = -3 clamps to -1: rule 4 (same sign) not fired,
    // rule 3 (a_eps a_delta > 0) sees -1 * -2 -> clamped -1 * -1 > 0: fired.
    let (ctl, _) = ConstController::boxed(&[0.0, 0.0, 0.5, 0.0]);
    let mut env = blimp_nav_env(
        BlimpNavConfig::training(),
        KinematicBlimp::new(),
        ctl,
        QDistribution::Const(0.5),
        QMode::PerEpisode,
    )
    .unwrap();
    env.reset(2).unwrap();
    let r = env.step(&[0.0, 0.0, -3.0, -2.0]).unwrap();
    let pen = r.info.reward_terms.iter().find(|t| t.name == "penalty").unwrap();
    assert_eq!(pen.raw, -0.5);
    assert_eq!(r.info.action, vec![0.0, 0.0, -3.0, -2.0], "the raw sample is kept");
    // Mixed with the clamped action: 0.5 * -1 + 0.5 * 0.5 = -0.25 (not -1.25 -> -1).
    assert!((r.info.mixed_command[2] + 0.25).abs() < 1e-12);
}

/// Delta rule 4 is worth `agreement_bonus`: +1 (the paper's) by default, 0
/// drops it, and the rest of Delta is unchanged.
#[test]
fn the_agreement_bonus_sets_delta_rule_four() {
    let penalty_of = |bonus: f64, action: &[f64]| {
        let (ctl, _) = ConstController::boxed(&[0.0, 0.0, 0.5, 0.0]);
        let mut cfg = BlimpNavConfig::training();
        cfg.reward.agreement_bonus = bonus;
        let mut env =
            blimp_nav_env(cfg, KinematicBlimp::new(), ctl, QDistribution::Const(0.5), QMode::PerEpisode).unwrap();
        env.reset(2).unwrap();
        let r = env.step(action).unwrap();
        r.info.reward_terms.iter().find(|t| t.name == "penalty").unwrap().raw
    };
    // Servo 0.8 with u_servo 0.5: rule 4 fires; thrust -0.5 keeps rule 3 quiet.
    let agree = [0.0, 0.0, 0.8, -0.5];
    assert_eq!(penalty_of(1.0, &agree), 1.0);
    assert_eq!(penalty_of(0.0, &agree), 0.0);
    assert_eq!(penalty_of(2.5, &agree), 2.5);
    // Rule 3 alone (a_eps a_delta > 0, servo against u): the bonus does not enter.
    assert_eq!(penalty_of(0.0, &[0.0, 0.0, -0.8, -0.5]), -0.5);
    assert_eq!(penalty_of(1.0, &[0.0, 0.0, -0.8, -0.5]), -0.5);
}

#[test]
fn turtle_terminates_on_success() {
    let (ctl, _) = ConstController::boxed(&[0.0, 0.0]);
    let cfg = TurtleConfig { terminate_on_success: true, disturbance_bound: 0.0, ..TurtleConfig::training() };
    let mut env = turtle_env(cfg, ctl, QDistribution::Const(0.0), QMode::PerEpisode).unwrap();
    env.reset(3).unwrap();
    let g = env.task().goal();
    env.task_mut().set_pose(g[0] - 0.05, g[1], 0.0);
    // a_v = -1: v = 0, the turtle stays 5 cm from the goal.
    let r = env.step(&[-1.0, 0.0]).unwrap();
    assert!(r.terminated, "reaching the goal ends the episode");
    assert!(r.info.has_event(|e| matches!(e, Event::GoalReached { .. })));
}
