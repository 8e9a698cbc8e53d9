//! The three presets: what `original` and `paper` hold (review-ppo.md
//! section 1), their round trip through the TOML config and training.json,
//! `--preset` against a config's own, old complete configs read as what
//! they ran, and the environment options the original needs (one-step-old
//! u and q, the tracking term on the noisy observation, the PID form of
//! rule 5, episodes by base controller) reaching the training environments.

use blimpsim::env::blimp_task::{
    delta_penalty_of, relative, tracking_reward_from_scaled, tracking_reward_of, BlimpRewardWeights, RewardVariant,
    Rule5Form,
};
use blimpsim::env::{EnvKind, QDistribution};
use blimpsim::eval::controllers::ControllerKind;
use blimpsim::eval::train::{blimp_training_config, terminates_on_hit, train, training_envs, TrainOptions};
use blimpsim::rl::ppo::{
    reward_to_go, ActorUpdate, AdvNormScope, Advantage, CriticUpdate, EpisodeMode, KlRule, PpoConfig, Rule5Choice,
    ValueNorm, ValueTarget,
};
use std::path::Path;

#[test]
fn the_original_preset_is_the_authors_code_as_it_ran() {
    let o = PpoConfig::original(EnvKind::Blimp);
    assert_eq!((o.steps_per_env, o.epochs(), o.epoch_steps, o.num_envs), (864_000, 450, 1920, 7));
    assert_eq!((o.clip_coef, o.target_kl * o.kl_factor, o.kl_rule), (0.5, 0.02 * 1.5, KlRule::SkipMinibatch));
    assert_eq!((o.actor_hidden.clone(), o.critic_hidden.clone()), (vec![64, 64], vec![196, 196]));
    assert_eq!((o.advantage, o.value_target), (Advantage::LambdaReturn, ValueTarget::RewardToGo));
    assert!(o.norm_adv && o.adv_norm_scope == AdvNormScope::Buffer && !o.recompute_advantages);
    assert!(o.reset_optimizer_each_epoch && o.value_norm == ValueNorm::Off && o.reward_scale == 1.0);
    assert!(o.reward_variant == RewardVariant::Original && o.tracking_on_observation && o.observe_previous_command);
    assert_eq!((o.episode_mode, o.rule5), (EpisodeMode::ByBase, Rule5Choice::ByBase));
    assert!(o.failure_penalty == 0.0 && o.envelope_m.is_infinite());
    // The critic's head: the authors' N(0, 1/196), Xavier's std for gain g
    // being g 5/3 sqrt(2 / 197).
    let std = o.critic_head_gain * 5.0 / 3.0 * (2.0f64 / 197.0).sqrt();
    assert!((std - 1.0 / 14.0).abs() < 1e-6, "{std}");
    // The paper's text where it differs.
    let p = PpoConfig::paper(EnvKind::Blimp);
    assert_eq!((p.steps_per_env, p.epochs(), p.advantage), (86_400, 45, Advantage::Gae));
    assert_eq!(p.target_kl * p.kl_factor, 0.03);
    assert_eq!(
        (p.episode_mode, p.rule5, p.reward_variant),
        (EpisodeMode::TerminateOnHit, Rule5Choice::Hinf, RewardVariant::Paper)
    );
    assert!(!p.observe_previous_command);
    // and the code where it is silent.
    assert_eq!((p.clip_coef, p.value_target, p.kl_rule), (0.5, ValueTarget::RewardToGo, KlRule::SkipMinibatch));
    assert_eq!((p.actor_hidden.clone(), p.reset_optimizer_each_epoch), (vec![64, 64], true));
}

/// The default is `original` with the departures docs/training.md
/// justifies by measurement (three for both environments, cyclic episodes
/// for the blimp), and nothing else but both networks' steps in plain
/// Rust (compute); the turtle's original ends every episode at its goal
/// and shows the current u (TurtleEnv.py).
#[test]
fn the_default_is_the_original_with_its_measured_departures() {
    for env in [EnvKind::Blimp, EnvKind::Turtle] {
        let d = PpoConfig::default_preset(env);
        assert_eq!(
            (d.value_norm, d.value_target, d.advantage),
            (ValueNorm::Popart, ValueTarget::LambdaReturn, Advantage::Gae)
        );
        let episodes = if env == EnvKind::Blimp { EpisodeMode::Cyclic } else { EpisodeMode::TerminateOnHit };
        assert_eq!(d.episode_mode, episodes, "{env:?}");
        let undone = PpoConfig {
            preset: "original".into(),
            episode_mode: PpoConfig::original(env).episode_mode,
            value_norm: ValueNorm::Off,
            value_target: ValueTarget::RewardToGo,
            advantage: Advantage::LambdaReturn,
            critic_update: CriticUpdate::Libtorch,
            actor_update: ActorUpdate::Libtorch,
            ..d
        };
        assert_eq!(undone, PpoConfig::original(env), "{env:?}");
    }
    let t = PpoConfig::original(EnvKind::Turtle);
    assert_eq!((t.episode_mode, t.observe_previous_command, t.clip_coef), (EpisodeMode::TerminateOnHit, false, 0.25));
}

/// Every preset, both environments: the TOML it writes reads back as
/// itself, and `preset = "NAME"` alone gives it.
#[test]
fn presets_round_trip_through_the_toml_config() {
    for env in [EnvKind::Blimp, EnvKind::Turtle] {
        for name in PpoConfig::PRESETS {
            let cfg = PpoConfig::preset(name, env).unwrap();
            assert_eq!(cfg.preset, name);
            let text = cfg.to_toml();
            assert_eq!(PpoConfig::from_toml_str(env, &text, "written.toml").unwrap(), cfg, "{name} {env:?}");
            let named = PpoConfig::from_toml_str(env, &format!("preset = \"{name}\"\n"), "named.toml").unwrap();
            assert_eq!(named, cfg, "{name} {env:?}");
        }
    }
    assert!(PpoConfig::preset("fancy", EnvKind::Blimp).is_none());
}

fn turtle_opts(out: &Path, config: Option<&Path>, preset: Option<&str>) -> TrainOptions {
    TrainOptions {
        env: EnvKind::Turtle,
        base: ControllerKind::Pid,
        q_dist: QDistribution::Const(0.5),
        envs: Some(2),
        steps_per_env: Some(64),
        seed: 1,
        config: config.map(Path::to_path_buf),
        out: out.to_path_buf(),
        resume: false,
        model: blimpsim::physics::default_model_path(),
        preset: preset.map(str::to_string),
        strict: false,
    }
}

/// A run with `--preset original` and a few keys of a file over it: its
/// training.json holds the config, which reads back as the run's.
#[test]
fn a_runs_preset_round_trips_through_training_json() {
    let root = crate::common::fresh_dir("blimpsim-rl", "preset-json");
    let cfg = root.join("small.toml");
    std::fs::write(&cfg, "epoch_steps = 32\nupdate_epochs = 1\nminibatch_size = 32\n").unwrap();
    let out = root.join("run");
    let summary = train(&turtle_opts(&out, Some(&cfg), Some("original")), |_, _, _| {}).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("training.json")).unwrap()).unwrap();
    let back = PpoConfig::from_toml_str(EnvKind::Turtle, json["config_toml"].as_str().unwrap(), "json").unwrap();
    let mut expected = PpoConfig::original(EnvKind::Turtle);
    (expected.num_envs, expected.steps_per_env, expected.epoch_steps) = (2, 64, 32);
    (expected.update_epochs, expected.minibatch_size) = (1, 32);
    assert_eq!(back, expected);
    assert_eq!((json["preset"].as_str(), summary.preset.as_str()), (Some("original"), "original"));
    // config.toml says the same.
    let written = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert_eq!(PpoConfig::from_toml_str(EnvKind::Turtle, &written, "config.toml").unwrap(), expected);
    // --preset against a file naming another preset is refused, naming both.
    let other = root.join("other.toml");
    std::fs::write(&other, "preset = \"paper\"\n").unwrap();
    let e =
        train(&turtle_opts(&root.join("clash"), Some(&other), Some("original")), |_, _, _| {}).unwrap_err().to_string();
    assert!(e.contains("preset = \"paper\"") && e.contains("--preset original"), "{e}");
    // --preset alone.
    let s = train(&turtle_opts(&root.join("paper"), None, Some("paper")), |_, _, _| {});
    assert!(s.is_err(), "64 steps are less than the paper's 1000-step epoch");
}

/// A bundled run's config.toml (written before these keys existed) reads as
/// what it ran; a hand-written file with a few keys takes the rest from its
/// preset.
#[test]
fn old_complete_configs_read_as_what_they_ran() {
    let path = format!("{}/models/policies/physical-blimp-hinf-ppo/config.toml", env!("CARGO_MANIFEST_DIR"));
    let old = PpoConfig::load(EnvKind::Blimp, Path::new(&path)).unwrap();
    assert_eq!((old.advantage, old.value_target), (Advantage::Gae, ValueTarget::LambdaReturn));
    assert_eq!(
        (old.kl_rule, old.adv_norm_scope, old.value_norm),
        (KlRule::StopEpoch, AdvNormScope::Minibatch, ValueNorm::Off)
    );
    assert_eq!((old.critic_head_gain, old.rule5, old.actor_hidden.clone()), (0.6, Rule5Choice::Hinf, vec![64, 64, 64]));
    assert!(!old.tracking_on_observation && !old.observe_previous_command && old.envelope_m == 173.2);
    assert_eq!(old.training_buoyancy, blimpsim::physics::BuoyancyRule::LiftRatio, "trained neutrally buoyant");
    let partial = PpoConfig::from_toml_str(EnvKind::Blimp, "preset = \"paper\"\nclip_coef = 0.3\n", "p.toml").unwrap();
    assert_eq!(partial, PpoConfig { clip_coef: 0.3, ..PpoConfig::paper(EnvKind::Blimp) });
}

#[test]
fn episodes_rule_5_and_the_tracking_term_follow_the_base_controller() {
    assert!(terminates_on_hit(EpisodeMode::ByBase, ControllerKind::Hinf));
    assert!(!terminates_on_hit(EpisodeMode::ByBase, ControllerKind::Pid));
    assert!(terminates_on_hit(EpisodeMode::TerminateOnHit, ControllerKind::Pid));
    assert!(!terminates_on_hit(EpisodeMode::Cyclic, ControllerKind::Hinf));
    let o = PpoConfig::original(EnvKind::Blimp);
    let (h, p) = (blimp_training_config(&o, ControllerKind::Hinf), blimp_training_config(&o, ControllerKind::Pid));
    assert!(h.terminate_on_hit && !p.terminate_on_hit);
    assert_eq!((h.reward.rule5, p.reward.rule5), (Rule5Form::Hinf, Rule5Form::Pid));
    assert!(h.tracking_on_observation && h.max_waypoint_distance_m.is_none() && h.failure_penalty == 0.0);
    let paper = blimp_training_config(&PpoConfig::paper(EnvKind::Blimp), ControllerKind::Pid);
    assert_eq!((paper.reward.rule5, paper.terminate_on_hit), (Rule5Form::Hinf, true));
    // Rule 5's two forms (PNE:921-928), each on its base's saturated descent command.
    let hinf_descent = [0.0, -1.0, 0.5, 0.0];
    let pid_descent = [0.0, -1.0, -1.0, 0.0];
    let fired = |a_eps: f64, u: &[f64; 4], form| delta_penalty_of(&[0.0, -1.0, a_eps, 0.0], u, 1.0, form).fired[4];
    assert!(fired(0.75, &hinf_descent, Rule5Form::Hinf) && !fired(0.65, &hinf_descent, Rule5Form::Hinf));
    assert!(!fired(0.75, &pid_descent, Rule5Form::Hinf), "the H-infinity form ignores the PID's descent");
    assert!(fired(-0.7, &pid_descent, Rule5Form::Pid) && !fired(-0.9, &pid_descent, Rule5Form::Pid));
    assert!(!fired(0.75, &hinf_descent, Rule5Form::Pid));
    // The tracking term on scaled states agrees with the noise-free one on
    // a noise-free observation (both forms).
    let w = BlimpRewardWeights::default();
    let rel = relative([0.0, 0.0, 100.0], 0.3, [30.0, -20.0, 80.0]);
    let s = blimpsim::env::blimp_task::scaled_task_state(&rel);
    for v in [RewardVariant::Paper, RewardVariant::Original] {
        assert!((tracking_reward_from_scaled(v, s, &w) - tracking_reward_of(v, &rel, &w)).abs() < 1e-12);
    }
}

fn one_env(edit: impl FnOnce(&mut PpoConfig), base: ControllerKind) -> Box<dyn blimpsim::env::Env> {
    let mut cfg = PpoConfig::default_preset(EnvKind::Blimp);
    cfg.num_envs = 1;
    edit(&mut cfg);
    let q = QDistribution::Uniform { low: 0.0, high: 1.0 };
    training_envs(EnvKind::Blimp, base, q, &cfg, &blimpsim::physics::default_model_path()).unwrap().remove(0)
}

/// With `observe_previous_command` the observation after a step shows the
/// u and q that step was mixed with; without it, those the next step is
/// mixed with.
#[test]
fn the_agent_sees_u_and_q_one_step_old_when_asked() {
    for lagged in [true, false] {
        let mut env = one_env(|c| c.observe_previous_command = lagged, ControllerKind::Hinf);
        let mut obs = env.reset(3).unwrap();
        let mut shown_next = 0;
        for t in 0..60 {
            let a = [0.3 * ((t as f64) * 0.7).sin(), 0.2, -0.4, 0.5];
            let r = env.step(&a).unwrap();
            let mixed_with: Vec<f64> = r.info.base_command.iter().copied().chain([r.info.q]).collect();
            if t > 0 && obs[3..8] == mixed_with[..] {
                shown_next += 1;
            }
            if lagged {
                assert_eq!(r.observation[3..8], mixed_with[..], "step {t}: the u and q it was mixed with");
            }
            obs = r.observation;
        }
        // Without the lag every observation showed the next step's u and q
        // (q is redrawn every step, so with the lag they never match).
        assert_eq!(shown_next, if lagged { 0 } else { 59 }, "lagged {lagged}");
    }
}

/// With `tracking_on_observation` the step's tracking term is computed
/// from the noisy observation that follows it; without, from the
/// noise-free state (which that observation does not give).
#[test]
fn the_tracking_term_can_use_the_noisy_observation() {
    for on in [true, false] {
        let mut env = one_env(
            |c| {
                c.tracking_on_observation = on;
                c.reward_variant = RewardVariant::Original;
            },
            ControllerKind::Hinf,
        );
        env.reset(5).unwrap();
        let w = BlimpRewardWeights::default();
        let mut matched = 0;
        for _ in 0..40 {
            let r = env.step(&[0.0, 0.0, 0.0, 0.3]).unwrap();
            let track = r.info.reward_terms.iter().find(|t| t.name == "track").unwrap().raw;
            let s = [r.observation[0], r.observation[1], r.observation[2]];
            if (track - tracking_reward_from_scaled(RewardVariant::Original, s, &w)).abs() < 1e-12 {
                matched += 1;
            }
        }
        assert_eq!(matched, if on { 40 } else { 0 }, "on {on}");
    }
}

#[test]
fn reward_to_go_matches_a_hand_case() {
    // gamma 0.5: a termination after step 1, a truncation bootstrapped with 8 after step 3.
    let r = [1.0, 2.0, 3.0, 4.0];
    let g = reward_to_go(&r, &[9.0, 0.0, 9.0, 8.0], &[false, true, false, true], 0.5);
    assert_eq!(g, vec![1.0 + 0.5 * 2.0, 2.0, 3.0 + 0.5 * 8.0, 4.0 + 0.5 * 8.0]);
}

/// The authors trained at their vehicle's default helium (gazebo-vehicle.md
/// section 9: no buoyancy sampling, b = 1 from the URDF), which is their
/// test's b = 1: the presets train 1.61 N heavy on the gazebo plant, and
/// the same fraction of the weight heavy on the physical one.
#[test]
fn the_presets_train_at_the_authors_helium() {
    use blimpsim::mujoco::Model;
    use blimpsim::physics::plant::PlantSpec;
    use blimpsim::physics::{Blimp, BlimpConfig, BuoyancyRule};
    let net_n = |plant: PlantSpec, rule: BuoyancyRule| {
        let model = std::sync::Arc::new(Model::from_xml_path(plant.model_path()).unwrap());
        let mut b =
            Blimp::new(model, &BlimpConfig { buoyancy_level: 1.0, buoyancy_rule: rule, ..Default::default() }).unwrap();
        b.reset([0.0, 0.0, 100.0], 0.0, 0).unwrap();
        (b.lift_n() - b.weight_n(), b.weight_n())
    };
    for preset in ["original", "paper", "default"] {
        let cfg = PpoConfig::preset(preset, EnvKind::Blimp).unwrap();
        let nav = blimp_training_config(&cfg, ControllerKind::Hinf);
        assert_eq!(nav.buoyancy_rule, BuoyancyRule::AuthorsTest, "{preset}");
    }
    let (gazebo, w_gazebo) = net_n(PlantSpec::Gazebo, BuoyancyRule::AuthorsTest);
    assert!((gazebo + 1.61).abs() < 0.05, "gazebo plant at the authors' helium: {gazebo:.3} N");
    let (physical, w_physical) = net_n(PlantSpec::Physical, BuoyancyRule::AuthorsTest);
    assert!((physical / w_physical - gazebo / w_gazebo).abs() < 1e-3, "{physical} N of {w_physical} N");
    let (neutral, _) = net_n(PlantSpec::Gazebo, BuoyancyRule::LiftRatio);
    assert!(neutral.abs() < 0.05, "lift_ratio b = 1 is neutral: {neutral:.3} N");
}
