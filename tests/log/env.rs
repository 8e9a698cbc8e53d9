//! Logging a real environment run (TurtleSim through the residual mixer)
//! with `RecordBuilder`: the log reads back exactly, its recomputed metrics
//! agree with the environment's own accumulator, and a re-run from the
//! logged seed reproduces every message (the `--verify` path) while another
//! seed does not.

use blimpsim::env::api::Env;
use blimpsim::env::mixer::{QDistribution, QMode};
use blimpsim::env::turtle::{turtle_env, TurtleConfig, TurtleTestAccumulator};
use blimpsim::env::{turtle_actions as ta, turtle_errors as te, BaseController};
use blimpsim::log::replay::{self, Verification};
use blimpsim::log::*;
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    crate::common::tmp_in("blimpsim-log-env", name)
}

/// Proportional pursuit of the goal.
struct Pursuit;

impl BaseController for Pursuit {
    fn name(&self) -> &str {
        "pursuit"
    }
    fn reset(&mut self) {}
    fn command(&mut self, e: &[f64]) -> Vec<f64> {
        let v = (4.0 * e[te::DISTANCE_M]).clamp(0.5, ta::V_MAX_MPS) * e[te::HEADING_ERROR_RAD].cos().max(0.0);
        let w = (6.0 * e[te::HEADING_ERROR_RAD]).clamp(-ta::OMEGA_MAX_RAD_S, ta::OMEGA_MAX_RAD_S);
        vec![ta::v_to_normalised(v), ta::omega_to_normalised(w)]
    }
}

fn metadata(seed: u64, q: f64, episodes: u64) -> RunMetadata {
    let mut m = RunMetadata::new(
        vec!["blimpsim".into(), "fly".into(), "--env".into(), "turtle".into()],
        seed,
        EnvKind::Turtle,
        "pursuit",
    );
    m.q = q.to_string();
    m.trajectory = "random-goal".into();
    m.config = serde_json::json!({ "q": q, "episodes": episodes, "steps_per_episode": 600 });
    m
}

/// Runs the configuration in `m` and returns the log it would write, plus
/// the environment's own energy and goal count. Writes the log to `path` if given.
fn fly(m: &RunMetadata, path: Option<&Path>) -> (RunLog, f64, usize) {
    let q = m.config["q"].as_f64().unwrap();
    let episodes = m.config["episodes"].as_u64().unwrap();
    let cfg = TurtleConfig {
        episode_steps: Some(m.config["steps_per_episode"].as_u64().unwrap()),
        disturbance_bound: 0.3,
        ..TurtleConfig::training()
    };
    let mut env = turtle_env(cfg, Box::new(Pursuit), QDistribution::Const(q), QMode::PerEpisode).unwrap();
    let mut writer = path.map(|p| RunLogWriter::create(p, m).unwrap());
    let mut builder = RecordBuilder::new(EnvKind::Turtle);
    let mut log = RunLog::new(m.clone());
    let mut acc = TurtleTestAccumulator::default();
    let mut reached = 0;
    for ep in 0..episodes {
        let mut obs = env.reset(m.seed * 1000 + ep).unwrap();
        let mut events = vec![builder.start_episode()];
        loop {
            // A residual agent that nudges the base command.
            let action = vec![0.1 * (obs[0] - 0.5), -0.05];
            let r = env.step(&action).unwrap();
            acc.record(&r.info);
            let (step, ev) = builder.record(&r.info, &obs, None);
            reached += ev.iter().filter(|e| matches!(e.kind, EventKind::GoalReached { .. })).count();
            events.extend(ev);
            let done = r.terminated || r.truncated;
            if done {
                events.push(EventRecord { step: step.step, time_s: step.time_s, kind: EventKind::EpisodeEnd });
            }
            if let Some(w) = writer.as_mut() {
                w.write_step(&step).unwrap();
                for e in &events {
                    w.write_event(e).unwrap();
                }
            }
            log.steps.push(step);
            log.events.append(&mut events);
            obs = r.observation;
            if done {
                break;
            }
        }
    }
    if let Some(w) = writer {
        w.finish().unwrap();
    }
    (log, acc.summary().energy, reached)
}

#[test]
fn a_logged_turtle_run_reads_back_and_reverifies() {
    let m = metadata(3, 0.8, 3);
    let path = tmp("turtle.mcap");
    let (expected, env_energy, reached) = fly(&m, Some(&path));
    let got = read_log(&path).unwrap();
    assert_eq!(got, expected);
    assert_eq!(got.steps.len(), 1800);
    // Time runs on across episodes.
    assert!(got.steps.windows(2).all(|w| w[1].time_s > w[0].time_s));
    let dmin = got.steps.iter().map(|s| s.distance_to_waypoint_m).fold(f64::INFINITY, f64::min);
    assert!(reached > 0, "the pursuit controller should reach some goals (closest {dmin} m)");

    let s = summarize(&got);
    assert_eq!(s.steps, 1800);
    assert_eq!(s.hits, reached as u64);
    assert!(
        (s.energy.unwrap() - env_energy).abs() < 1e-9 * env_energy.abs().max(1.0),
        "{:?} vs {env_energy}",
        s.energy
    );

    let rerun = |m: &RunMetadata| -> Result<RunLog, blimpsim::log::replay::RerunError> { Ok(fly(m, None).0) };
    let report = replay::run(&path, None, true, Some(&rerun)).unwrap();
    assert!(matches!(report.verification, Some(Verification::Identical { steps: 1800, .. })), "{report}");

    // A re-run with another seed is caught, at the first step.
    let other_seed = |m: &RunMetadata| -> Result<RunLog, blimpsim::log::replay::RerunError> {
        let mut m2 = m.clone();
        m2.seed += 1;
        Ok(fly(&m2, None).0)
    };
    let report = replay::run(&path, None, true, Some(&other_seed)).unwrap();
    let d = report.verify_failure().expect("a different seed must differ");
    assert!(d.contains("step 0"), "{d}");

    // A different q differs too (the base command is mixed differently).
    let other_q = |m: &RunMetadata| -> Result<RunLog, blimpsim::log::replay::RerunError> {
        let mut m2 = m.clone();
        m2.config["q"] = serde_json::json!(0.7);
        Ok(fly(&m2, None).0)
    };
    assert!(replay::run(&path, None, true, Some(&other_q)).unwrap().verify_failure().is_some());
}
