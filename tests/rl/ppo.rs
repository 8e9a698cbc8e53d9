//! The PPO agent: GAE and the clipped loss against hand-computed cases, the
//! per-environment LSTM reset, learning on the turtle, exact resume,
//! determinism, and clear errors for bad configs and checkpoints.

use blimpsim::env::{EnvKind, QDistribution};
use blimpsim::eval::controllers::ControllerKind;
use blimpsim::eval::train::{train, TrainError, TrainOptions};
use blimpsim::rl::ppo::{clipped_surrogate, gae, Ppo, PpoConfig, RunInfo};
use std::path::{Path, PathBuf};
use tch::Tensor;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

#[test]
fn gae_matches_a_hand_computed_case() {
    // gamma 0.9, lambda 0.8: gamma * lambda = 0.72.
    let r = [1.0, 2.0, 3.0];
    let v = [0.5, 1.0, 1.5];
    // One episode ending in a termination (next value 0).
    let (a, ret) = gae(&r, &v, &[1.0, 1.5, 0.0], &[false, false, true], 0.9, 0.8);
    // delta2 = 3 - 1.5 = 1.5; delta1 = 2 + 0.9 * 1.5 - 1 = 2.35; delta0 = 1 + 0.9 - 0.5 = 1.4
    assert!(close(a[2], 1.5) && close(a[1], 2.35 + 0.72 * 1.5) && close(a[0], 1.4 + 0.72 * 3.43), "{a:?}");
    assert!(close(ret[0], a[0] + 0.5) && close(ret[2], 3.0));
    // A truncation after step 1 bootstraps V = 2 and cuts the lambda-chain.
    let (a, _) = gae(&r, &v, &[1.0, 2.0, 0.0], &[false, true, true], 0.9, 0.8);
    assert!(close(a[1], 2.0 + 0.9 * 2.0 - 1.0) && close(a[2], 1.5), "{a:?}");
    assert!(close(a[0], 1.4 + 0.72 * 2.8), "{a:?}");
}

#[test]
fn clipped_surrogate_matches_a_hand_case() {
    let ratio = Tensor::of_slice(&[0.5f32, 1.5, 1.0]);
    let adv = Tensor::of_slice(&[1.0f32, 1.0, -2.0]);
    // min(0.5, 0.8) = 0.5; min(1.5, 1.2) = 1.2; min(-2, -2) = -2: mean -0.1.
    let (loss, frac) = clipped_surrogate(&ratio, &adv, 0.2);
    assert!((loss.double_value(&[]) - 0.1).abs() < 1e-6, "{}", loss.double_value(&[]));
    assert!((frac.double_value(&[]) - 2.0 / 3.0).abs() < 1e-6);
    // A negative advantage with a large ratio is not clipped (pessimistic bound).
    let (loss, _) = clipped_surrogate(&Tensor::of_slice(&[2.0f32]), &Tensor::of_slice(&[-1.0f32]), 0.2);
    assert!((loss.double_value(&[]) - 2.0).abs() < 1e-6);
}

fn turtle_run() -> RunInfo {
    RunInfo { env: "turtle".into(), base: "none".into(), q_dist: "const:0".into(), seed: 3, obs_dim: 5, act_dim: 2 }
}

#[test]
fn lstm_state_resets_per_environment() {
    let ppo = Ppo::new(PpoConfig::paper(EnvKind::Turtle), turtle_run()).unwrap();
    let obs: Vec<f32> = vec![0.3, -0.2, 0.1, 0.5, 0.0, -0.4, 0.6, -0.1, 0.2, 0.0];
    let mut state = ppo.zero_state(2);
    let first = ppo.policy_step(&obs, &mut state, None);
    let second = ppo.policy_step(&obs, &mut state, None);
    // The state carries: the same observation gives another action.
    assert!(first.mean[2..] != second.mean[2..]);
    let before = state.h_pi.clone();
    state.reset_env(1);
    let h = ppo.cfg.actor_lstm;
    assert_eq!(state.h_pi[..h], before[..h], "environment 0 keeps its state");
    assert!(state.h_pi[h..].iter().all(|&v| v == 0.0) && state.c_v.iter().skip(ppo.cfg.critic_lstm).all(|&v| v == 0.0));
    let third = ppo.policy_step(&obs, &mut state, None);
    // Environment 1 starts over (its first action again); environment 0 goes on.
    assert_eq!(third.mean[2..], first.mean[2..]);
    assert!(third.mean[..2] != first.mean[..2] && third.mean[..2] != second.mean[..2]);
}

fn tmp(name: &str) -> PathBuf {
    crate::common::fresh_dir("blimpsim-rl", name)
}

fn write_config(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("ppo.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn opts(out: &Path, config: Option<PathBuf>, steps: u64) -> TrainOptions {
    TrainOptions {
        env: EnvKind::Turtle,
        base: ControllerKind::None,
        q_dist: QDistribution::Const(0.0),
        envs: None,
        steps_per_env: Some(steps),
        seed: 5,
        config,
        out: out.to_path_buf(),
        resume: false,
        model: blimpsim::physics::default_model_path(),
        preset: None,
        strict: false,
    }
}

const SMALL: &str =
    "num_envs = 2\nepoch_steps = 64\nupdate_epochs = 2\nminibatch_size = 32\nnormalize_observations = true\n";

/// metrics.csv without its wall-clock column.
fn metrics_without_time(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join("metrics.csv"))
        .unwrap()
        .lines()
        .map(|l| l.rsplit_once(',').unwrap().0.to_string())
        .collect()
}

#[test]
fn resume_continues_exactly_and_same_seed_repeats() {
    let root = tmp("resume");
    let cfg = write_config(&root, SMALL);
    let straight = root.join("straight");
    train(&opts(&straight, Some(cfg.clone()), 192), |_, _, _| {}).unwrap();
    let again = root.join("again");
    train(&opts(&again, Some(cfg.clone()), 192), |_, _, _| {}).unwrap();
    assert_eq!(metrics_without_time(&straight), metrics_without_time(&again), "same seed, same metrics");

    let split = root.join("split");
    train(&opts(&split, Some(cfg.clone()), 64), |_, _, _| {}).unwrap();
    let mut o = opts(&split, Some(cfg.clone()), 192);
    o.resume = true;
    train(&o, |_, _, _| {}).unwrap();
    let m = metrics_without_time(&split);
    assert_eq!(m.len(), 4, "header + 3 epochs");
    assert_eq!(m, metrics_without_time(&straight), "resumed run equals the straight run");
    let a = std::fs::read(straight.join("policy.pt")).unwrap();
    let b = std::fs::read(split.join("policy.pt")).unwrap();
    let pa = blimpsim::policy::Policy::load(&straight).unwrap();
    let pb = blimpsim::policy::Policy::load(&split).unwrap();
    let mut ga = blimpsim::policy::PolicyAgent::new(std::sync::Arc::new(pa));
    let mut gb = blimpsim::policy::PolicyAgent::new(std::sync::Arc::new(pb));
    assert_eq!(ga.act(&[0.1, 0.2, 0.3, 0.4, 0.5]), gb.act(&[0.1, 0.2, 0.3, 0.4, 0.5]));
    assert!(!a.is_empty() && !b.is_empty());

    // Any other change of config is refused, naming the key.
    let changed = write_config(&root, &format!("{SMALL}clip_coef = 0.3\n"));
    let mut o = opts(&split, Some(changed), 256);
    o.resume = true;
    let e = train(&o, |_, _, _| {}).unwrap_err().to_string();
    assert!(e.contains("clip_coef") && e.contains("cannot resume"), "{e}");
    // A new run into a used directory is refused, not overwritten.
    let e = train(&opts(&split, Some(cfg), 192), |_, _, _| {}).unwrap_err().to_string();
    assert!(e.contains("--resume"), "{e}");
    let _ = std::fs::remove_dir_all(&root);
}

/// The actor's update beside the critic's (`update_threads = 2`), or with
/// both networks in Rust each critic minibatch split between the threads,
/// gives the one-thread run's numbers bit for bit: with the KL stop firing,
/// with the KL skip firing, and with advantages recomputed between passes.
#[test]
fn two_update_threads_train_exactly_as_one() {
    let root = tmp("update-threads");
    let mut actor_steps = Vec::new();
    let stop = "kl_rule = \"stop_epoch\"\ntarget_kl = 0.0005\npi_lr = 0.003\n";
    let skip = "kl_rule = \"skip_minibatch\"\ntarget_kl = 0.0005\npi_lr = 0.003\n";
    let recompute = "preset = \"original\"\nrecompute_advantages = true\nadvantage = \"gae\"\n";
    // The default preset: both networks' steps in Rust, each critic
    // minibatch split between the threads.
    let recompute_rust = "recompute_advantages = true\n";
    for (name, extra) in [("stop", stop), ("skip", skip), ("recompute", recompute), ("recompute-rust", recompute_rust)]
    {
        let mut runs = Vec::new();
        for threads in [1, 2] {
            let text = format!(
                "num_envs = 2\nepoch_steps = 64\nupdate_epochs = 4\nminibatch_size = 32\nupdate_threads = {threads}\n{extra}"
            );
            let dir = root.join(format!("{name}-{threads}"));
            let cfg = write_config(&root, &text);
            let mut o = opts(&dir, Some(cfg), 128);
            o.env = EnvKind::Blimp;
            o.base = ControllerKind::Hinf;
            o.q_dist = QDistribution::Uniform { low: 0.0, high: 1.0 };
            train(&o, |_, _, _| {}).unwrap();
            runs.push(dir);
        }
        let (one, two) = (metrics_without_time(&runs[0]), metrics_without_time(&runs[1]));
        assert_eq!(one, two, "{name}: metrics");
        let agent = |d: &PathBuf| {
            blimpsim::policy::PolicyAgent::new(std::sync::Arc::new(blimpsim::policy::Policy::load(d).unwrap()))
        };
        let (mut a, mut b) = (agent(&runs[0]), agent(&runs[1]));
        for k in 0..5 {
            let obs: Vec<f64> = (0..8).map(|i| ((i * 7 + k * 3) as f64 * 0.37).sin()).collect();
            assert_eq!(a.act(&obs), b.act(&obs), "{name}: the trained actors differ");
        }
        // 4 passes x 4 minibatches = 16 actor steps unless the KL rule fired.
        let col = one[0].split(',').position(|c| c == "actor_steps").unwrap();
        let steps: Vec<u64> = one[1..].iter().map(|l| l.split(',').nth(col).unwrap().parse().unwrap()).collect();
        actor_steps.push(steps.clone());
        if !name.starts_with("recompute") {
            assert!(steps.iter().any(|&s| s < 16), "{name}: the KL rule must fire: actor steps {steps:?}");
        }
    }
    // The skip goes on past a minibatch over the threshold; the stop does not.
    let (stop, skip) = (actor_steps[0].iter().sum::<u64>(), actor_steps[1].iter().sum::<u64>());
    assert!(skip > stop, "skip {skip} steps, stop {stop}");
    let _ = std::fs::remove_dir_all(&root);
}

/// One blimp training environment (H-infinity base) of a paper config
/// changed by `edit`, reset with `seed`.
fn one_training_env(edit: impl FnOnce(&mut PpoConfig), q: QDistribution, seed: u64) -> Box<dyn blimpsim::env::Env> {
    let mut cfg = PpoConfig::paper(EnvKind::Blimp);
    cfg.num_envs = 1;
    edit(&mut cfg);
    let mut envs = blimpsim::eval::train::training_envs(
        EnvKind::Blimp,
        ControllerKind::Hinf,
        q,
        &cfg,
        &blimpsim::physics::default_model_path(),
    )
    .unwrap();
    let mut env = envs.remove(0);
    env.reset(seed).unwrap();
    env
}

/// `training_thrust_max` caps what reaches the plant in the training
/// environments (full thrust asked, noise included), and only there.
#[test]
fn the_training_thrust_cap_reaches_the_plant() {
    let applied_thrust = |cap: f64| {
        let mut env = one_training_env(|c| c.training_thrust_max = cap, QDistribution::Const(0.0), 1);
        (0..20).map(|_| env.step(&[0.0, 0.0, -1.0, 1.0]).unwrap().info.applied_command[3].abs()).fold(0.0f64, f64::max)
    };
    let full = applied_thrust(1.0);
    let capped = applied_thrust(0.4);
    assert!(full > 0.9, "uncapped training applies (nearly) full thrust: {full}");
    assert!((capped - 0.4).abs() < 1e-12, "the cap holds: {capped}");
}

/// `agreement_bonus` from the trainer config reaches the training reward:
/// the same actions earn Delta rule 4 with the paper's value and nothing
/// without it.
#[test]
fn the_agreement_bonus_reaches_the_training_reward() {
    let penalties = |bonus: f64| {
        let mut env = one_training_env(|c| c.agreement_bonus = bonus, QDistribution::Const(0.5), 4);
        let mut action = vec![0.0; 4];
        (0..30)
            .map(|_| {
                let r = env.step(&action).unwrap();
                // Copy the controller's command: its servo sign agrees next step.
                action = r.info.base_command.clone();
                r.info.reward_terms.iter().find(|t| t.name == "penalty").unwrap().raw
            })
            .collect::<Vec<f64>>()
    };
    let (paper, none) = (penalties(1.0), penalties(0.0));
    let diff: Vec<f64> = paper.iter().zip(&none).map(|(p, n)| p - n).collect();
    assert!(diff.iter().all(|d| *d == 0.0 || *d == 1.0), "{diff:?}");
    assert!(diff.iter().filter(|d| **d == 1.0).count() > 20, "rule 4 fires on agreeing steps: {diff:?}");
}

#[test]
fn bad_configs_give_clear_errors() {
    let root = tmp("badcfg");
    let err = |text: &str| PpoConfig::from_toml_str(EnvKind::Blimp, text, "x.toml").unwrap_err().to_string();
    let e = err("clip_ratio = 0.5\n");
    assert!(e.contains("x.toml") && e.contains("clip_ratio"), "unknown key named: {e}");
    let e = err("gamma = \"high\"\n");
    assert!(e.contains("gamma") || e.contains("invalid type"), "{e}");
    let e = err("preset = \"fancy\"\n");
    assert!(e.contains("preset = \"fancy\"") && e.contains("original, paper, default"), "{e}");
    let e = err("minibatch_size = 0\n");
    assert!(e.contains("minibatch_size"), "{e}");
    let e = err("gamma = [1\n");
    assert!(e.contains("x.toml"), "{e}");
    let e = err("training_thrust_max = 1.5\n");
    assert!(e.contains("training_thrust_max") && e.contains("(0, 1]"), "{e}");
    let e = err("agreement_bonus = inf\n");
    assert!(e.contains("agreement_bonus"), "{e}");
    let e = err("update_threads = 3\n");
    assert!(e.contains("update_threads = 3") && e.contains("1 or 2"), "{e}");
    let e = err("randomize_conditions = \"gusts\"\n");
    assert!(e.contains("randomize_conditions") && e.contains("\"wind\""), "{e}");
    // The old boolean form still reads; the named forms round-trip.
    let both = PpoConfig::from_toml_str(EnvKind::Blimp, "randomize_conditions = true\n", "b.toml").unwrap();
    assert!(both.randomize_conditions.random_wind() && both.randomize_conditions.random_buoyancy());
    let wind = PpoConfig::from_toml_str(EnvKind::Blimp, "randomize_conditions = \"wind\"\n", "w.toml").unwrap();
    assert!(wind.randomize_conditions.random_wind() && !wind.randomize_conditions.random_buoyancy());
    assert!(wind.to_toml().contains("randomize_conditions = \"wind\""));
    // The original preset carries the authors' stored values.
    let o = PpoConfig::from_toml_str(EnvKind::Blimp, "preset = \"original\"\n", "o.toml").unwrap();
    assert_eq!((o.clip_coef, o.target_kl), (0.5, 0.02));
    let p = PpoConfig::from_toml_str(EnvKind::Blimp, "", "p.toml").unwrap();
    assert_eq!(p, PpoConfig::default_preset(EnvKind::Blimp), "no preset key: the default");
    // Through `train`: the error names the file.
    let cfg = write_config(&root, "learning_rate = 1\n");
    let e = train(&opts(&root.join("run"), Some(cfg), 64), |_, _, _| {}).unwrap_err();
    assert!(matches!(e, TrainError::Ppo(_)) && e.to_string().contains("ppo.toml"), "{e}");
    // Training conditions are the blimp's; the turtle refuses them.
    let cfg = write_config(&root, "randomize_conditions = \"wind\"\nepoch_steps = 64\n");
    let e = train(&opts(&root.join("run-wind"), Some(cfg), 64), |_, _, _| {}).unwrap_err();
    assert!(e.to_string().contains("blimp only"), "{e}");
    let cfg = write_config(&root, "training_thrust_max = 0.4\nepoch_steps = 64\n");
    let e = train(&opts(&root.join("run-cap"), Some(cfg), 64), |_, _, _| {}).unwrap_err();
    assert!(e.to_string().contains("training_thrust_max and agreement_bonus apply to the blimp only"), "{e}");
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn bad_checkpoints_give_clear_errors() {
    let root = tmp("badckpt");
    let missing = Ppo::load_checkpoint(&root.join("none.pt")).err().unwrap().to_string();
    assert!(missing.contains("none.pt") && missing.contains("no such file"), "{missing}");
    let junk = root.join("junk.pt");
    std::fs::write(&junk, b"this is not a checkpoint").unwrap();
    let e = Ppo::load_checkpoint(&junk).err().unwrap().to_string();
    assert!(e.contains("junk.pt") && e.contains("not a readable checkpoint"), "{e}");
    // A real checkpoint cut in half.
    let cfg = write_config(&root, SMALL);
    let run = root.join("run");
    train(&opts(&run, Some(cfg.clone()), 64), |_, _, _| {}).unwrap();
    let bytes = std::fs::read(run.join("checkpoint.pt")).unwrap();
    let cut = root.join("cut.pt");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let e = Ppo::load_checkpoint(&cut).err().unwrap().to_string();
    assert!(e.contains("cut.pt"), "{e}");
    // A resume without a checkpoint says so.
    let mut o = opts(&root.join("empty"), Some(cfg), 64);
    o.resume = true;
    let e = train(&o, |_, _, _| {}).unwrap_err().to_string();
    assert!(e.contains("checkpoint.pt") && e.contains("no such file"), "{e}");
    let _ = std::fs::remove_dir_all(&root);
}

/// Five epochs of the paper's turtle setup (8 x 1000 steps per epoch, pure
/// agent) with the learning rates of the first epochs of a 50-epoch run
/// (`lr_final = 5e-5`: a 5-epoch run would otherwise decay them 10x faster),
/// the PPO of CleanRL (clip 0.2, Adam kept, GAE normalised per minibatch,
/// lambda-return targets): the mean return goes from about -640 (epochs
/// 0-1) to about -430 (epochs 3-4). (Five epochs are too few to rank the
/// presets on the turtle: their returns move by +-200 from epoch to epoch.)
#[test]
fn a_short_turtle_run_improves_its_return() {
    let root = tmp("learn");
    let cfg = write_config(
        &root,
        "lr_final = 5e-5\nclip_coef = 0.2\nreset_optimizer_each_epoch = false\nadv_norm_scope = \"minibatch\"\n\
         value_norm = \"off\"\nadvantage = \"gae\"\nvalue_target = \"lambda_return\"\ncritic_head_gain = 0.6\n\
         actor_hidden = [24, 24]\n",
    );
    let mut o = opts(&root.join("run"), Some(cfg), 5000);
    o.seed = 0;
    let s = train(&o, |_, _, _| {}).unwrap();
    assert_eq!(s.epochs, 5);
    let text = std::fs::read_to_string(root.join("run/metrics.csv")).unwrap();
    let ret: Vec<f64> = text.lines().skip(1).map(|l| l.split(',').nth(2).unwrap().parse().unwrap()).collect();
    let first = (ret[0] + ret[1]) / 2.0;
    let last = (ret[3] + ret[4]) / 2.0;
    assert!(last > first + 100.0, "returns {ret:?}");
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn flat_adam_matches_libtorch_adam_and_clips_the_gradient_norm() {
    use blimpsim::rl::adam::Adam;
    use tch::nn::{self, OptimizerConfig};
    // Minimise sum((p - t)^2 * w) with both optimisers from the same start.
    let start = [0.3f32, -1.2, 2.0, 0.05, -0.7];
    let target = Tensor::of_slice(&[1.0f32, 0.5, -0.5, 0.0, 2.0]);
    let weight = Tensor::of_slice(&[1.0f32, 3.0, 0.2, 10.0, 0.5]);
    let vs = nn::VarStore::new(tch::Device::Cpu);
    let p_ref = vs.root().var_copy("p", &Tensor::of_slice(&start));
    let mut reference = nn::Adam::default().build(&vs, 0.05).unwrap();
    let mut flat = Tensor::of_slice(&start);
    let mut ours = Adam::new(start.len());
    for _ in 0..25 {
        let loss = ((&p_ref - &target).square() * &weight).sum(tch::Kind::Float);
        reference.backward_step(&loss);
        let mut grad = tch::no_grad(|| (&flat - &target) * &weight * 2.0);
        let norm = ours.step(&mut flat, &mut grad, 0.05, 1e9);
        assert!(norm.is_finite() && norm > 0.0);
    }
    let (a, b) = (Vec::<f32>::from(&flat), Vec::<f32>::from(&p_ref.detach()));
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() < 1e-5, "ours {a:?} libtorch {b:?}");
    }
    // A clipped first step: Adam's first step is lr * sign(g) whatever the
    // scale, so the norm reported must be the unclipped one and the moment
    // the clipped gradient's.
    let mut flat = Tensor::zeros(&[2], (tch::Kind::Float, tch::Device::Cpu));
    let mut adam = Adam::new(2);
    let mut grad = Tensor::of_slice(&[3.0f32, 4.0]);
    let norm = adam.step(&mut flat, &mut grad, 0.1, 1.0);
    assert!((norm - 5.0).abs() < 1e-6, "{norm}");
    let m = Vec::<f32>::from(&adam.m);
    assert!((m[0] - 0.1 * 0.6).abs() < 1e-6 && (m[1] - 0.1 * 0.8).abs() < 1e-6, "{m:?}");
    let p = Vec::<f32>::from(&flat);
    assert!((p[0] + 0.1).abs() < 1e-6 && (p[1] + 0.1).abs() < 1e-6, "{p:?}");
}

/// A parameter whose gradient stops leaves no subnormal moment behind (its
/// moments decay to zero instead of sticking at the smallest subnormal),
/// and the parameter itself ends where plain Adam leaves it.
#[test]
fn adam_moments_of_a_stopped_gradient_flush_to_zero() {
    use blimpsim::rl::adam::{Adam, ADAM_BETAS};
    let mut flat = Tensor::of_slice(&[0.5f32, -0.25]);
    let mut adam = Adam::new(2);
    let mut grad = Tensor::of_slice(&[1e-3f32, 2e-3]);
    adam.step(&mut flat, &mut grad, 1e-4, 1e9);
    let after_first = Vec::<f32>::from(&flat);
    // Plain f32 decay of m with no flush: it sticks at the smallest subnormal.
    let (mut m, mut stuck) = (1e-4f32, false);
    for _ in 0..3000 {
        m *= ADAM_BETAS.0 as f32;
        stuck |= m.is_subnormal() && m == m * ADAM_BETAS.0 as f32;
    }
    assert!(stuck && m.is_subnormal(), "without a flush m sticks subnormal: {m:e}");
    for _ in 0..3000 {
        let mut zero = Tensor::zeros(&[2], (tch::Kind::Float, tch::Device::Cpu));
        adam.step(&mut flat, &mut zero, 1e-4, 1e9);
    }
    for t in [&adam.m, &adam.v] {
        let v = Vec::<f32>::from(t);
        assert!(v.iter().all(|x| !x.is_subnormal()), "moments {v:?}");
    }
    assert_eq!(Vec::<f32>::from(&adam.m), vec![0.0, 0.0], "m has decayed to zero");
    // The decaying moments kept moving the parameters; they stay finite and
    // moved on past the first step.
    let p = Vec::<f32>::from(&flat);
    assert!(p.iter().zip(&after_first).all(|(a, b)| a.is_finite() && a != b), "{p:?} vs {after_first:?}");
}

/// The critic's steps in plain Rust (`critic_update = "rust"`) train as
/// libtorch's do, to rounding: the same value losses and returns to 1e-3
/// over three epochs of a blimp run (the rollouts see slightly different
/// critics, so the figures drift apart by rounding only), the same run
/// twice for the same seed, and a resume continues it exactly (constant
/// learning rates: the schedule depends on the run's length).
#[test]
fn the_rust_critic_steps_train_as_libtorch_does() {
    // The actor on libtorch in both, so only the critic's arithmetic differs.
    rust_steps_train_as_libtorch_does(
        "critic",
        "actor_update = \"libtorch\"\n",
        &["value_loss", "return", "explained_variance"],
    );
}

/// The same for the actor's steps (`actor_update = "rust"`, the critic's
/// in Rust in both): the policy loss, KL, entropy, clip fraction and
/// return agree to 1e-3 over three epochs.
#[test]
fn the_rust_actor_steps_train_as_libtorch_does() {
    rust_steps_train_as_libtorch_does(
        "actor",
        "critic_update = \"rust\"\n",
        &["policy_loss", "approx_kl", "entropy", "clip_fraction", "return", "value_loss"],
    );
}

/// Three epochs with `{network}_update` libtorch and rust (over `fixed`):
/// `columns` of metrics.csv within 1e-3; the rust run reproduced by the
/// same seed and by a resume.
fn rust_steps_train_as_libtorch_does(network: &str, fixed: &str, columns: &[&str]) {
    const CONSTANT_LR: &str = "pi_lr = 1e-4\nv_lr = 1e-4\nlr_final = 1e-4\n";
    let root = tmp(&format!("{network}-update"));
    let run = |name: &str, backend: &str, steps: u64, resume: bool| {
        let text = format!(
            "preset = \"default\"\nnum_envs = 2\nepoch_steps = 64\nupdate_epochs = 4\nminibatch_size = 32\n{network}_update = \"{backend}\"\n{fixed}{CONSTANT_LR}"
        );
        let dir = root.join(name);
        let cfg_dir = root.join(format!("{name}-{backend}-cfg"));
        std::fs::create_dir_all(&cfg_dir).unwrap();
        let cfg = write_config(&cfg_dir, &text);
        let mut o = opts(&dir, Some(cfg), steps);
        o.env = EnvKind::Blimp;
        o.base = ControllerKind::Hinf;
        o.q_dist = QDistribution::Uniform { low: 0.0, high: 1.0 };
        o.resume = resume;
        train(&o, |_, _, _| {}).unwrap();
        dir
    };
    let column = |dir: &Path, name: &str| -> Vec<f64> {
        let text = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
        let mut lines = text.lines();
        let col = lines.next().unwrap().split(',').position(|c| c == name).unwrap();
        lines.map(|l| l.split(',').nth(col).unwrap().parse().unwrap()).collect()
    };
    let torch = run("libtorch", "libtorch", 192, false);
    let rust = run("rust", "rust", 192, false);
    let again = run("rust-again", "rust", 192, false);
    for &name in columns {
        let (a, b) = (column(&torch, name), column(&rust, name));
        assert_eq!(a.len(), 3);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() <= 1e-3 * x.abs().max(1.0), "{name}: libtorch {a:?}, rust {b:?}");
        }
    }
    assert_eq!(metrics_without_time(&rust), metrics_without_time(&again), "same seed, same run");
    let _ = std::fs::remove_dir_all(root.join("half"));
    run("half", "rust", 128, false);
    let resumed = run("half", "rust", 192, true);
    assert_eq!(metrics_without_time(&rust), metrics_without_time(&resumed), "resume");
}
