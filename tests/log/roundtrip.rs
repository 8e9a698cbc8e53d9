//! Round trip of every field, writer input checks, metrics, CSV, first_difference.

use crate::common::log::{synthetic_log, write_synthetic};
use blimpsim::env::metrics::MeasuredWindow;
use blimpsim::log::replay::{self, ReplayError, Verification};
use blimpsim::log::summary::prefix;
use blimpsim::log::*;
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    crate::common::tmp_in("blimpsim-log-tests", name)
}

fn write_log(path: &PathBuf, log: &RunLog) {
    let mut w = RunLogWriter::create(path, &log.metadata).unwrap();
    let mut events = log.events.iter().peekable();
    for s in &log.steps {
        while let Some(e) = events.next_if(|e| e.step <= s.step) {
            w.write_event(e).unwrap();
        }
        w.write_step(s).unwrap();
    }
    for e in events {
        w.write_event(e).unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn synthetic_runs_round_trip_exactly() {
    for (env, seed, steps) in [(EnvKind::Blimp, 3, 2500), (EnvKind::Turtle, 4, 1500)] {
        let expected = synthetic_log(env, seed, steps);
        assert!(expected.events.len() > 3, "the run should have events to round-trip");
        let path = tmp(&format!("rt-{}.mcap", env.as_str()));
        write_synthetic(&path, env, seed, Some(steps), LogOptions::default(), 0, |_| true).unwrap();
        let got = read_log(&path).unwrap();
        assert!(!got.truncated);
        assert_eq!(got.metadata, expected.metadata);
        assert_eq!(first_difference(&got, &expected), None);
        assert_eq!(got, expected);
    }
}

fn odd_step(k: u64, waypoints: Vec<[f64; 3]>, buoyancy: Option<f64>) -> StepRecord {
    StepRecord {
        step: k,
        time_s: k as f64 * 0.1 + 1e-9,
        position_m: [-0.0, 5e-324, 1.7976931348623157e308],
        quat_wxyz: [0.1 + 0.2, -1.0 / 3.0, std::f64::consts::PI, 2.2250738585072014e-308],
        velocity_world_mps: [1e-300, -1e300, 123_456_789.123_456_79],
        observation: (0..9).map(|i| (i as f64 + k as f64).sin() * 1e-7).collect(),
        action: vec![],
        base_command: vec![1.0, -1.0, 0.999999999999999, -0.0],
        q: 0.30000000000000004,
        mixed: vec![k as f64 / 7.0; 4],
        reward: RewardTerms { success: 500.0, track: -1.0 / 7.0, penalty: -0.0, total: 498.857_142_857_142_83 },
        wind_world_mps: [0.5, -0.25, 1e-17],
        buoyancy_level: buoyancy,
        active_waypoint: (k as usize) % waypoints.len(),
        active_waypoint_m: waypoints[(k as usize) % waypoints.len()],
        distance_to_waypoint_m: 1.0 / (k as f64 + 3.0),
        waypoints_m: waypoints,
        servo_angles: (!k.is_multiple_of(3)).then_some(ServoAngles {
            flap_angles_rad: [0.1 + 0.2, -1.0 / 3.0, -0.0, 5e-324],
            stick_angle_rad: -std::f64::consts::FRAC_PI_2,
        }),
    }
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn awkward_values_and_changing_waypoints_round_trip_bit_exactly() {
    let wa = vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.5]];
    let wb = vec![[-1.0, 0.1, 1e-3]];
    let steps: Vec<StepRecord> = (0..40)
        .map(|k| {
            let w = if (10..25).contains(&k) { wb.clone() } else { wa.clone() };
            odd_step(k, w, if k % 2 == 0 { Some(1.07) } else { None })
        })
        .collect();
    let mut meta = RunMetadata::new(
        vec!["blimpsim".into(), "fly".into(), "--q".into(), "0.5".into()],
        u64::MAX,
        EnvKind::Blimp,
        "hinf-ppo",
    );
    meta.q = "beta(2,8)".into();
    meta.wind_mean_mps = Some(0.1 + 0.2);
    meta.buoyancy_level = Some(0.93);
    meta.trajectory = "coil".into();
    meta.model = Some(FileDigest { path: "models/blimp.xml".into(), sha256: "ab".repeat(32) });
    meta.policy = None;
    meta.config = serde_json::json!({"x": 0.1 + 0.2, "tiny": 5e-324, "s": "quote \" and \\ and ünïcode", "n": null});
    let events = vec![
        EventRecord { step: 0, time_s: 0.0, kind: EventKind::EpisodeStart },
        EventRecord { step: 3, time_s: 0.3, kind: EventKind::WaypointHit { index: 1, hit_count: 1 } },
        EventRecord { step: 3, time_s: 0.3, kind: EventKind::GoalReached { index: 7, hit_count: 2 } },
        EventRecord { step: 4, time_s: 0.4, kind: EventKind::GoalTimedOut { index: 8 } },
        EventRecord {
            step: 20,
            time_s: 2.0,
            kind: EventKind::Failure { reason: "diverged: \"qacc\"\nat step 20".into() },
        },
        EventRecord { step: 39, time_s: 3.9, kind: EventKind::Success },
        EventRecord { step: 39, time_s: 3.9, kind: EventKind::EpisodeEnd },
    ];
    let log = RunLog { metadata: meta, steps, events, truncated: false, damage: Default::default() };
    let path = tmp("odd.mcap");
    write_log(&path, &log);
    let got = read_log(&path).unwrap();
    assert_eq!(got, log);
    assert_eq!(first_difference(&got, &log), None);
    // PartialEq treats -0.0 == 0.0; check the bits too.
    for (a, b) in got.steps.iter().zip(&log.steps) {
        assert_eq!(bits(&a.position_m), bits(&b.position_m));
        assert_eq!(bits(&a.base_command), bits(&b.base_command));
        assert_eq!(a.reward.penalty.to_bits(), b.reward.penalty.to_bits());
    }
    assert_eq!(got.steps[12].waypoints_m, wb);
    assert_eq!(got.steps[30].waypoints_m, wa);
}

#[test]
fn writer_rejects_bad_steps_with_named_fields() {
    let meta = RunMetadata::new(vec![], 1, EnvKind::Blimp, "pid");
    let path = tmp("bad.mcap");
    let mut w = RunLogWriter::create(&path, &meta).unwrap();
    let good = odd_step(0, vec![[0.0; 3]], Some(1.0));
    let mut nan = good.clone();
    nan.mixed[2] = f64::NAN;
    let e = w.write_step(&nan).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("/blimpsim/mixed") && msg.contains("values[2]"), "{msg}");
    let mut inf = good.clone();
    inf.reward.total = f64::INFINITY;
    assert!(w.write_step(&inf).unwrap_err().to_string().contains("total"));

    w.write_step(&good).unwrap();
    let again = w.write_step(&good).unwrap_err().to_string();
    assert!(again.contains("step 0 written after step 0"), "{again}");
    let mut back = odd_step(1, vec![[0.0; 3]], Some(1.0));
    back.time_s = -0.0 + good.time_s / 2.0;
    assert!(w.write_step(&back).unwrap_err().to_string().contains("time went back"));
    let mut out_of_range = odd_step(2, vec![[0.0; 3]], None);
    out_of_range.active_waypoint = 5;
    assert!(w.write_step(&out_of_range).unwrap_err().to_string().contains("active waypoint 5"));
    let bad_event = EventRecord { step: 2, time_s: f64::NAN, kind: EventKind::Success };
    assert!(w.write_event(&bad_event).is_err());
    w.finish().unwrap();
    // Rejected steps left nothing behind.
    let got = read_log(&path).unwrap();
    assert_eq!(got.steps.len(), 1);
    assert!(got.events.is_empty());
}

#[test]
fn first_difference_names_channel_step_and_field() {
    let a = synthetic_log(EnvKind::Blimp, 5, 200);
    assert_eq!(first_difference(&a, &a.clone()), None);

    let mut b = a.clone();
    b.steps[37].mixed[2] = f64::from_bits(b.steps[37].mixed[2].to_bits() ^ 1);
    b.steps[90].reward.total += 1.0;
    let d = first_difference(&a, &b).unwrap();
    assert!(d.contains("/blimpsim/mixed") && d.contains("step 37") && d.contains("values[2]"), "{d}");

    let mut c = a.clone();
    c.steps[50].position_m[1] = -0.0 * c.steps[50].position_m[1].signum();
    let d = first_difference(&a, &c).unwrap();
    assert!(d.contains("/tf") && d.contains("step 50") && d.contains("translation[1]"), "{d}");

    let mut e = a.clone();
    e.events[0].kind = EventKind::Failure { reason: "x".into() };
    let d = first_difference(&a, &e).unwrap();
    assert!(d.contains("/blimpsim/events"), "{d}");

    let short = prefix(&a, 150);
    let d = first_difference(&a, &short).unwrap();
    assert!(d.contains("200") && d.contains("150"), "{d}");
}

fn constant_log(env: EnvKind, mixed: Vec<f64>, n: u64, hits_at: &[u64]) -> RunLog {
    let steps = (0..n)
        .map(|k| StepRecord {
            step: k,
            time_s: k as f64,
            quat_wxyz: [1.0, 0.0, 0.0, 0.0],
            mixed: mixed.clone(),
            distance_to_waypoint_m: k as f64,
            waypoints_m: vec![[0.0; 3]],
            ..Default::default()
        })
        .collect();
    let mut events: Vec<EventRecord> = hits_at
        .iter()
        .enumerate()
        .map(|(i, &k)| EventRecord {
            step: k,
            time_s: k as f64,
            kind: EventKind::WaypointHit { index: 0, hit_count: i as u64 + 1 },
        })
        .collect();
    events.push(EventRecord { step: n - 1, time_s: (n - 1) as f64, kind: EventKind::Success });
    RunLog {
        metadata: RunMetadata::new(vec![], 0, env, "test"),
        steps,
        events,
        truncated: false,
        damage: Default::default(),
    }
}

#[test]
fn summary_recomputes_t_l_e_hits_and_outcome() {
    assert_eq!(MeasuredWindow::BLIMP.from_hit, 5);
    // Hits at steps 2, 4, 6, 8, 10: L is the mean of the distances (= step index) over steps 10..=19.
    let log = constant_log(EnvKind::Blimp, vec![0.5, -1.0, 0.2, -0.4], 20, &[2, 4, 6, 8, 10, 12]);
    let s = summarize(&log);
    assert_eq!(s.steps, 20);
    assert_eq!(s.hits, 6);
    assert_eq!(s.outcome, Outcome::Success);
    assert!((s.mean_distance_m.unwrap() - 14.5).abs() < 1e-12);
    // 0.15*0.5 + 0.05*1 + 0.1*(1-0.2) + 0.7*0.4
    assert!((s.energy.unwrap() - 0.485).abs() < 1e-12, "{:?}", s.energy);

    // T and E over the same window: steps 10..=19.
    assert_eq!(s.t_steps, 10);

    // Fewer than five hits: an empty window, no L or E.
    let few = constant_log(EnvKind::Blimp, vec![0.0; 4], 20, &[3]);
    assert_eq!((summarize(&few).t_steps, summarize(&few).mean_distance_m, summarize(&few).energy), (0, None, None));

    // Turtle in physical units: a = (0, 0.5) -> v = 5 m/s, omega = 10 rad/s.
    let t = constant_log(EnvKind::Turtle, vec![0.0, 0.5], 10, &[]);
    assert!((summarize(&t).energy.unwrap() - (0.25 * 5.0 + 0.75 * 10.0)).abs() < 1e-12);
    // The turtle measures every step: L is the mean of 0..=9.
    assert_eq!(summarize(&t).t_steps, 10);
    assert!((summarize(&t).mean_distance_m.unwrap() - 4.5).abs() < 1e-12);
}

#[test]
fn blimp_energy_matches_the_paper_table() {
    // Robustness-test table rows (mean |a| per channel, E): PID-PPO q=0 and H-inf-PPO q=0.5.
    for (means, e_table) in [([0.83, 0.90, 1.0, 1.0], 0.8705), ([0.44, 0.63, 0.61, 0.76], 0.6665)] {
        // Steps alternating sign with the table's mean magnitudes.
        let steps: Vec<StepRecord> = (0..10)
            .map(|k| {
                let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
                StepRecord { step: k, mixed: means.iter().map(|m| sign * m).collect(), ..Default::default() }
            })
            .collect();
        let e = paper_energy(EnvKind::Blimp, &steps).unwrap();
        assert!((e - e_table).abs() < 0.0025, "E {e} vs table {e_table}");
    }
    // Turtle table: PPO row, mean |v| 5.58, mean |omega| 4.72, E 4.93.
    let steps = vec![StepRecord { mixed: vec![5.58 / 5.0 - 1.0, 4.72 / 20.0], ..Default::default() }];
    let e = paper_energy(EnvKind::Turtle, &steps).unwrap();
    assert!((e - 4.93).abs() < 0.01, "{e}");
}

#[test]
fn truncated_log_without_outcome_says_so() {
    let mut log = constant_log(EnvKind::Blimp, vec![0.0; 4], 5, &[]);
    log.events.clear();
    // Complete without a success or failure event: a run stopped at its
    // step limit, judged by its window (empty here: no hits).
    let s = summarize(&log);
    assert!(matches!(&s.outcome, Outcome::Failure { reason } if reason.contains("0 hits")), "{:?}", s.outcome);
    log.truncated = true;
    assert_eq!(summarize(&log).outcome, Outcome::Truncated);
    assert!(summarize(&log).to_string().contains("TRUNCATED"));
}

#[test]
fn csv_has_one_exact_row_per_step() {
    let log = synthetic_log(EnvKind::Turtle, 9, 800);
    let path = tmp("t.csv");
    write_csv(&log, &path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), log.steps.len());
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    let (c_t, c_m1, c_d, c_ev) = (col("time_s"), col("mixed_1"), col("distance_to_waypoint_m"), col("events"));
    assert_eq!(c_ev, header.len() - 1);
    for (row, s) in rows.iter().zip(&log.steps) {
        // Only the last column can hold quoted text.
        let fields: Vec<&str> = row.splitn(header.len(), ',').collect();
        assert_eq!(fields.len(), header.len());
        assert_eq!(fields[c_t].parse::<f64>().unwrap().to_bits(), s.time_s.to_bits());
        assert_eq!(fields[c_m1].parse::<f64>().unwrap().to_bits(), s.mixed[1].to_bits());
        assert_eq!(fields[c_d].parse::<f64>().unwrap().to_bits(), s.distance_to_waypoint_m.to_bits());
    }
    let goal_steps: Vec<u64> =
        log.events.iter().filter(|e| matches!(e.kind, EventKind::GoalReached { .. })).map(|e| e.step).collect();
    assert!(!goal_steps.is_empty());
    for k in goal_steps {
        assert!(rows[k as usize].contains("goal_reached(index="), "{}", rows[k as usize]);
    }
    // The failure reason holds a comma and quotes: the field is quoted CSV.
    assert!(text.contains(";failure(synthetic \"\"timeout\"\", with comma)\""), "failure reason not quoted");
}

fn rerun_synthetic(m: &RunMetadata) -> Result<RunLog, blimpsim::log::replay::RerunError> {
    let steps = m.config["steps"].as_u64().unwrap_or(600);
    let mut log = synthetic_log(m.env, m.seed, steps);
    log.metadata = m.clone();
    Ok(log)
}

#[test]
fn replay_verify_needs_a_rerun_and_reports_the_first_difference() {
    let path = tmp("verify.mcap");
    let steps = 600;
    write_synthetic(&path, EnvKind::Blimp, 11, Some(steps), LogOptions::default(), 0, |_| true).unwrap();

    // No re-run wired in: a clear error, not a pass.
    match replay::run(&path, None, true, None) {
        Err(ReplayError::NoRerun) => {}
        other => panic!("expected NoRerun, got {other:?}"),
    }
    assert!(ReplayError::NoRerun.to_string().contains("nothing was verified"));

    let ok = replay::run(&path, None, true, Some(&rerun_synthetic)).unwrap();
    assert_eq!(
        ok.verification,
        Some(Verification::Identical {
            steps: 600,
            events: ok.summary.hits as usize + 1,
            prefix_of_rerun: false,
            not_checked: vec![]
        })
    );
    assert!(ok.verify_failure().is_none());

    let perturbed = |m: &RunMetadata| -> Result<RunLog, blimpsim::log::replay::RerunError> {
        let mut l = rerun_synthetic(m)?;
        l.steps[321].observation[4] *= 1.0 + f64::EPSILON;
        Ok(l)
    };
    let bad = replay::run(&path, None, true, Some(&perturbed)).unwrap();
    let d = bad.verify_failure().expect("difference found");
    assert!(d.contains("/blimpsim/observation") && d.contains("step 321") && d.contains("values[4]"), "{d}");

    let failing =
        |_: &RunMetadata| -> Result<RunLog, blimpsim::log::replay::RerunError> { Err("model missing".into()) };
    let err = replay::run(&path, None, true, Some(&failing)).unwrap_err();
    // The re-run's own error is kept as the source, not flattened into text.
    assert!(err.to_string().contains("re-running"), "{err}");
    assert_eq!(std::error::Error::source(&err).map(|s| s.to_string()), Some("model missing".into()));

    // Without --verify, no re-run is needed.
    let plain = replay::run(&path, Some(&tmp("verify.csv")), false, None).unwrap();
    assert!(plain.verification.is_none());
    assert_eq!(plain.csv.as_ref().unwrap().1, 600);
}

#[test]
fn verify_refuses_a_changed_model_file() {
    let model = tmp("model.xml");
    std::fs::write(&model, "<mujoco/>").unwrap();
    let digest = FileDigest::of_file(&model).unwrap();
    // FIPS 180-2 test vectors.
    assert_eq!(
        blimpsim::log::types::sha256_hex(b""),
        "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
    );
    assert_eq!(
        blimpsim::log::types::sha256_hex(b"abc"),
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    );
    let mut log = synthetic_log(EnvKind::Blimp, 2, 50);
    log.metadata.model = Some(digest);
    let path = tmp("model-log.mcap");
    write_log(&path, &log);
    let rerun = |m: &RunMetadata| -> Result<RunLog, blimpsim::log::replay::RerunError> {
        let mut l = synthetic_log(m.env, m.seed, 50);
        l.metadata = m.clone();
        Ok(l)
    };
    assert!(replay::run(&path, None, true, Some(&rerun)).unwrap().verify_failure().is_none());
    std::fs::write(&model, "<mujoco model='changed'/>").unwrap();
    let err = replay::run(&path, None, true, Some(&rerun)).unwrap_err().to_string();
    assert!(err.contains("changed since the log was written"), "{err}");
}

#[test]
fn background_and_inline_writers_produce_identical_files() {
    let a = tmp("bg.mcap");
    let b = tmp("inline.mcap");
    write_synthetic(&a, EnvKind::Blimp, 13, Some(777), LogOptions::default(), 0, |_| true).unwrap();
    let inline = LogOptions { background: false, ..LogOptions::default() };
    write_synthetic(&b, EnvKind::Blimp, 13, Some(777), inline, 0, |_| true).unwrap();
    let (x, y) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert!(x.len() > 10_000);
    assert!(x == y, "the background thread changed the file");
}

#[test]
fn a_dropped_writer_still_completes_its_file() {
    let log = synthetic_log(EnvKind::Turtle, 14, 345);
    for background in [true, false] {
        let path = tmp(&format!("dropped-{background}.mcap"));
        {
            let opts = LogOptions { background, ..LogOptions::default() };
            let mut w = RunLogWriter::create_with_options(&path, &log.metadata, opts).unwrap();
            let mut events = log.events.iter().peekable();
            for s in &log.steps {
                while let Some(e) = events.next_if(|e| e.step <= s.step) {
                    w.write_event(e).unwrap();
                }
                w.write_step(s).unwrap();
            }
            // No finish(): dropped here, e.g. by an error path in the run loop.
        }
        let got = read_log(&path).unwrap();
        assert!(!got.truncated, "background={background}");
        assert_eq!(got, log);
    }
}

#[test]
fn unwritable_destinations_fail_at_create() {
    let meta = RunMetadata::new(vec![], 1, EnvKind::Blimp, "pid");
    let e = RunLogWriter::create(tmp("no-such-dir/x.mcap"), &meta).unwrap_err().to_string();
    assert!(e.contains("no-such-dir"), "{e}");
    // /dev/full accepts the open and fails the first flush (Linux has it; the suite is Linux-only).
    let e = RunLogWriter::create("/dev/full", &meta).unwrap_err().to_string();
    assert!(e.contains("/dev/full"), "{e}");
    let mut bad = meta.clone();
    bad.wind_mean_mps = Some(f64::NAN);
    assert!(RunLogWriter::create(tmp("nan-meta.mcap"), &bad).unwrap_err().to_string().contains("wind_mean_mps"));
    let opts = LogOptions { flush_period_s: 0.0, ..LogOptions::default() };
    assert!(RunLogWriter::create_with_options(tmp("opts.mcap"), &meta, opts)
        .unwrap_err()
        .to_string()
        .contains("flush_period_s"));
}
