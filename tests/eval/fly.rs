//! `blimpsim fly` and its logs: the JSON summary, determinism by seed,
//! `--log` + `replay --verify` across seeds, controllers and wind, and bad
//! input on the command line.

use crate::common::blimpsim;
use blimpsim::eval::controllers::{ControllerKind, EnvKind};
use blimpsim::eval::fly::{fly, FlyOptions, TrajectoryKind};
use blimpsim::eval::logged::{fly_logged, rerun, Keep};
use blimpsim::log::replay::{self, Verification};
use blimpsim::log::{read_log, summarize};
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    crate::common::tmp_in("blimpsim-eval-fly", name)
}

/// A short blimp run: random waypoints, 2400 control steps.
fn random_flight(controller: ControllerKind, seed: u64, wind_mps: f64) -> FlyOptions {
    FlyOptions { controller, seed, wind_mps, trajectory: TrajectoryKind::Random, ..FlyOptions::default() }
}

#[test]
fn fly_json_has_the_documented_fields() {
    let out = blimpsim().args(["fly", "--json"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "env",
        "plant",
        "net_vertical_force_n",
        "controller",
        "q",
        "wind_mps",
        "buoyancy",
        "seed",
        "success",
        "fail_reason",
        "hits",
        "T_steps",
        "L_m",
        "E",
        "sim_time_s",
        "waypoints",
    ] {
        assert!(v.get(key).is_some(), "missing {key} in {v}");
    }
    assert_eq!(v["env"], "blimp");
    // Plain `fly` is the paper's agent: H-infinity-PPO mixed at q = 0.5.
    assert_eq!(v["controller"], "hinf-ppo");
    assert_eq!(v["q"], 0.5);
    let wps = v["waypoints"].as_array().unwrap();
    assert_eq!(wps.len(), 15);
    // Waypoint 2 of the coil: (50 cos(pi/2), 50 sin(pi/2), 106).
    assert!((wps[2][1].as_f64().unwrap() - 50.0).abs() < 1e-9 && (wps[2][2].as_f64().unwrap() - 106.0).abs() < 1e-9);
    // The bundled agent completes the nominal coil: 19 hits within 1200 s.
    assert_eq!(v["success"], true, "{v}");
    assert_eq!(v["hits"], 19);
    assert!(v["sim_time_s"].as_f64().unwrap() <= 1200.0);
    assert!(v["fail_reason"].is_null());
}

#[test]
fn turtle_json_counts_goals_instead_of_waypoints() {
    let out = blimpsim().args(["fly", "--env", "turtle", "--controller", "pid", "--json"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["goals_of"], 100);
    assert!(v.get("waypoints").is_none() && v.get("hits").is_none(), "{v}");
    assert!(v["goals"].as_u64().unwrap() <= 100);
}

#[test]
fn same_seed_same_log_other_seed_other_log() {
    let opts = random_flight(ControllerKind::Hinf, 4, 0.8);
    let (_, a) = fly_logged(&opts, vec![], None, Keep::InMemory).unwrap();
    let (_, b) = fly_logged(&opts, vec![], None, Keep::InMemory).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.steps.len(), 2400);
    let (_, c) = fly_logged(&FlyOptions { seed: 5, ..opts }, vec![], None, Keep::InMemory).unwrap();
    assert_ne!(a.steps, c.steps, "a different seed draws other waypoints and gusts");
}

#[test]
fn logs_reverify_across_seeds_controllers_and_wind() {
    let cases = [
        random_flight(ControllerKind::Hinf, 1, 0.0),
        random_flight(ControllerKind::Pid, 2, 0.5),
        random_flight(ControllerKind::Hinf, 3, 1.0),
        FlyOptions { env: EnvKind::Turtle, controller: ControllerKind::Hinf, seed: 9, ..FlyOptions::default() },
    ];
    for (k, opts) in cases.iter().enumerate() {
        let path = tmp(&format!("verify-{k}.mcap"));
        let (report, kept) = fly_logged(opts, vec!["test".into()], Some(&path), Keep::InMemory).unwrap();
        let log = read_log(&path).unwrap();
        assert_eq!(log, kept, "case {k}: the file holds exactly what was flown");
        assert!(!log.truncated);
        // The recomputed summary agrees with the flight's own report.
        let s = summarize(&log);
        assert_eq!(s.hits as usize, report.hits.or(report.goals).unwrap(), "case {k}");
        let rerun_fn = |m: &blimpsim::log::RunMetadata| rerun(m).map_err(Into::into);
        let r = replay::run(&path, None, true, Some(&rerun_fn)).unwrap();
        assert!(matches!(r.verification, Some(Verification::Identical { .. })), "case {k}: {r}");
    }
}

#[test]
fn verify_catches_a_log_from_another_configuration() {
    // A log whose configuration says seed 1 but whose steps came from seed 2.
    let a = random_flight(ControllerKind::Hinf, 1, 0.5);
    let path = tmp("tampered.mcap");
    let (_, _) = fly_logged(&FlyOptions { seed: 2, ..a.clone() }, vec![], Some(&path), Keep::FileOnly).unwrap();
    let mut log = read_log(&path).unwrap();
    log.metadata.config["seed"] = serde_json::json!(1);
    log.metadata.seed = 1;
    let again = rerun(&log.metadata).unwrap();
    assert!(blimpsim::log::first_difference(&log, &again).is_some());
}

#[test]
fn fly_and_replay_agree_on_t_l_e() {
    // One definition (env::metrics): the flight's report and the summary
    // recomputed from its log give the same T, L and E.
    let cases = [
        ("coil", FlyOptions::default()),
        ("random waypoints", random_flight(ControllerKind::Hinf, 1, 0.0)),
        ("turtle", FlyOptions { env: EnvKind::Turtle, controller: ControllerKind::Pid, ..FlyOptions::default() }),
    ];
    for (name, opts) in cases {
        let path = tmp(&format!("tle-{}.mcap", name.replace(' ', "-")));
        let (report, _) = fly_logged(&opts, vec![], Some(&path), Keep::FileOnly).unwrap();
        let s = summarize(&read_log(&path).unwrap());
        // The blimp window starts at the 5th hit: these runs get there.
        assert!(report.hits.or(report.goals).unwrap() >= 5, "{name}: {report}");
        assert!(report.t_steps > 100, "{name}: {report}");
        assert_eq!(s.t_steps, report.t_steps, "{name}: T");
        let (l, rl) = (s.mean_distance_m.unwrap(), report.l_m.unwrap());
        assert!((l - rl).abs() < 1e-9, "{name}: L {l} vs {rl}");
        let (e, re) = (s.energy.unwrap(), report.e.unwrap());
        assert!((e - re).abs() < 1e-9, "{name}: E {e} vs {re}");
        assert_eq!(
            s.outcome.to_string(),
            if report.success {
                "success".into()
            } else {
                format!("failure ({})", report.fail_reason.clone().unwrap())
            },
            "{name}"
        );
    }
    // The plain flight (no logging) gives the same report.
    let opts = FlyOptions::default();
    let (logged, _) = fly_logged(&opts, vec![], None, Keep::FileOnly).unwrap();
    assert_eq!(fly(&opts, &mut |_| {}).unwrap(), logged);
}

/// Random waypoints, seed 4, 800 steps: 1 hit, so the window from the 5th
/// hit measures nothing. `fly`, its text, `replay` of its log and a
/// sweep row say the same: a failure, T 0, no L or E (null, n/a, empty).
#[test]
fn fewer_hits_than_the_window_needs_is_a_failure_without_l_or_e() {
    let path = tmp("few-hits.mcap");
    let out = blimpsim()
        .args(["fly", "--trajectory", "random", "--seed", "4", "--steps", "800", "--json", "--log"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let hits = v["hits"].as_u64().unwrap();
    assert!(hits < 5, "seed 4 no longer reaches fewer than 5 hits: {v}");
    assert_eq!((v["success"].as_bool(), v["T_steps"].as_u64()), (Some(false), Some(0)), "{v}");
    assert!(v["L_m"].is_null() && v["E"].is_null(), "{v}");
    let reason = v["fail_reason"].as_str().unwrap().to_string();
    assert!(reason.contains(&format!("{hits} hits")) && reason.contains("measured window"), "{reason}");

    let replayed = blimpsim().args(["replay", "--json"]).arg(&path).output().unwrap();
    assert!(replayed.status.success(), "{}", String::from_utf8_lossy(&replayed.stderr));
    let r: serde_json::Value = serde_json::from_slice(&replayed.stdout).unwrap();
    let s = &r["summary"];
    assert_eq!(s["outcome"], serde_json::json!({"kind": "failure", "reason": reason}), "{r}");
    assert_eq!((s["t_steps"].as_u64(), s["hits"].as_u64()), (Some(0), Some(hits)));
    assert!(s["mean_distance_m"].is_null() && s["energy"].is_null(), "{r}");

    // The text tables print n/a, never a zero.
    let text = blimpsim().args(["fly", "--trajectory", "random", "--seed", "4", "--steps", "800"]).output().unwrap();
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(
        text.contains("FAILED") && text.contains("L            n/a") && text.contains("E            n/a"),
        "{text}"
    );
    let replay_text = blimpsim().arg("replay").arg(&path).output().unwrap();
    let replay_text = String::from_utf8_lossy(&replay_text.stdout);
    assert!(replay_text.contains("n/a (fewer than 5 hits)") && replay_text.contains("failure ("), "{replay_text}");

    // In a sweep's results.csv: empty cells, read back as no value.
    let report: blimpsim::eval::fly::FlyReport = serde_json::from_value(v).unwrap();
    let row = blimpsim::eval::sweep::results::TrialRow {
        plant: "physical".into(),
        controller: "H-infinity".into(),
        q: 1.0,
        wind_mps: 0.0,
        wind_vector_mps: [0.0; 3],
        buoyancy: 1.0,
        trial: 0,
        seed: 4,
        success: report.success,
        fail_reason: report.fail_reason.unwrap(),
        t_steps: report.t_steps,
        l_m: report.l_m,
        e: report.e,
        mean_ground_speed_mps: 1.0,
    };
    let line = row.to_line();
    assert!(line.ends_with(",0,,,1\n"), "{line}");
    assert_eq!(blimpsim::eval::sweep::results::TrialRow::parse(line.trim_end()).unwrap(), row);
}

#[test]
fn out_of_range_numbers_are_echoed_as_typed() {
    for (args, needle) in [
        (&["fly", "--buoyancy", "1e308"][..], "--buoyancy must be in (0, 2], got 1e308"),
        (&["fly", "--wind", "-1e300"], "got -1e300"),
        (&["fly", "--q", "2e200"], "got 2e200"),
        (&["render", "no-such.mcap", "--out", "x.png", "--fps", "1e308"], "got 1e308"),
        (&["render", "no-such.mcap", "--out", "x.png", "--from", "-1e308"], "got -1e308"),
    ] {
        let out = blimpsim().args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(needle) && err.len() < 300, "{args:?}: {err}");
    }
}

#[test]
fn bad_fly_options_fail_cleanly() {
    let cases: &[(&[&str], &str)] = &[
        (&["fly", "--q", "1.5"], "--q"),
        (&["fly", "--buoyancy", "0"], "--buoyancy"),
        (&["fly", "--wind", "-1"], "--wind"),
        (&["fly", "--controller", "pid-ppo", "--policy", "models/policies/turtle-pid-ppo"], "trained for --env turtle"),
        (&["fly", "--controller", "hinf-ppo", "--policy", "/no/such/policy"], "/no/such/policy"),
        (&["fly", "--controller", "warp"], "warp"),
        (&["fly", "--env", "turtle", "--wind", "1"], "blimp only"),
        (&["fly", "--steps", "100"], "--trajectory random"),
        (&["fly", "--model", "/no/such.xml"], "/no/such.xml"),
        (&["fly", "--log", "/no/such/dir/run.mcap"], "/no/such/dir/run.mcap"),
    ];
    for (args, needle) in cases {
        let out = blimpsim().args(*args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} should fail");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
}

/// Where a trained policy only acts, its forward pass is the plain-Rust one
/// (`blimpsim` links no libtorch; issue 21): `replay --verify` re-flies a
/// policy's flight bit for bit, and a sweep cell flying a bundled policy
/// gives every trial exactly the flight `fly` gives that trial's seed.
#[test]
fn policy_flights_verify_and_sweep_exactly_as_fly_flies_them() {
    let policy = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/policies/turtle-hinf-ppo");
    let fly_args = |seed: u64| {
        let mut a: Vec<std::ffi::OsString> =
            ["fly", "--env", "turtle", "--controller", "hinf-ppo", "--q", "0.5", "--protocol", "paper", "--policy"]
                .map(Into::into)
                .to_vec();
        a.push(policy.clone().into());
        a.extend(["--seed".into(), seed.to_string().into()]);
        a
    };
    let path = tmp("turtle-policy.mcap");
    let out = blimpsim().args(fly_args(3)).arg("--log").arg(&path).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = blimpsim().arg("replay").arg(&path).arg("--verify").output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && stdout.contains("verify: OK"), "{stdout}{}", String::from_utf8_lossy(&out.stderr));

    let dir = crate::common::fresh_dir("blimpsim-eval-fly", "policy-sweep");
    let config = dir.join("sweep.toml");
    let text = format!(
        "name = \"policy-sweep\"\nenv = \"turtle\"\nprotocol = \"paper\"\ntrials = 2\nbase_seed = 3\n\n\
         [[controllers]]\nname = \"H-infinity-PPO\"\nkind = \"hinf-ppo\"\nq = [0.5]\npolicy = {:?}\n",
        policy.display().to_string()
    );
    std::fs::write(&config, text).unwrap();
    let out = blimpsim().arg("sweep").arg(&config).arg("--out").arg(dir.join("out")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let results = std::fs::read_to_string(dir.join("out/results.csv")).unwrap();
    let rows: Vec<_> =
        results.lines().skip(1).map(|l| blimpsim::eval::sweep::results::TrialRow::parse(l).unwrap()).collect();
    assert_eq!(rows.len(), 2, "{results}");
    for row in rows {
        let out = blimpsim().args(fly_args(row.seed)).arg("--json").output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["controller"], "hinf-ppo");
        assert_eq!(
            (v["success"].as_bool(), v["T_steps"].as_u64(), v["L_m"].as_f64(), v["E"].as_f64()),
            (Some(row.success), Some(row.t_steps), row.l_m, row.e),
            "trial {} (seed {})",
            row.trial,
            row.seed
        );
        assert!(row.success && row.l_m.is_some(), "a trial that measured nothing proves little: {row:?}");
    }
}

#[test]
fn replay_cli_verifies_and_rejects_garbage() {
    let path = tmp("cli.mcap");
    let out = blimpsim()
        .args(["fly", "--env", "turtle", "--controller", "pid", "--log", path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = blimpsim().args(["replay", path.to_str().unwrap(), "--verify"]).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && stdout.contains("verify: OK"), "{stdout}{}", String::from_utf8_lossy(&out.stderr));

    let garbage = tmp("garbage.mcap");
    std::fs::write(&garbage, b"definitely not an mcap file at all").unwrap();
    let out = blimpsim().args(["replay", garbage.to_str().unwrap()]).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("not an MCAP file") && !stderr.contains("panicked"), "{stderr}");
}

#[test]
fn turtle_hinf_reaches_all_100_goals_under_the_test_disturbance() {
    let opts = FlyOptions { env: EnvKind::Turtle, controller: ControllerKind::Hinf, seed: 0, ..FlyOptions::default() };
    let r = fly(&opts, &mut |_| {}).unwrap();
    assert_eq!((r.goals, r.goals_of), (Some(100), Some(100)), "{r}");
    assert!(r.success);
    // 100 goals in an 11.1 m arena at up to 10 m/s: some thousands of 100 Hz steps.
    assert!(r.t_steps > 2_000 && r.t_steps < 100 * 2000, "{}", r.t_steps);
}

#[test]
fn a_missing_model_is_one_clear_line_and_writes_no_log() {
    let log = tmp("missing-model.mcap");
    let _ = std::fs::remove_file(&log);
    for with_log in [false, true] {
        let mut cmd = blimpsim();
        cmd.args(["fly", "--model", "/nonexistent/blimp-model.xml"]);
        if with_log {
            cmd.arg("--log").arg(&log);
        }
        let out = cmd.output().unwrap();
        assert_eq!(out.status.code(), Some(1));
        let stderr = String::from_utf8_lossy(&out.stderr);
        let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
        assert_eq!(lines, ["error: cannot load MuJoCo model /nonexistent/blimp-model.xml: file not found"], "{stderr}");
    }
    assert!(!log.exists(), "no log file for a flight that never started");
}

#[test]
fn named_choices_parse_print_and_serialise_alike() {
    fn check<T>(all: &[T], name: fn(T) -> &'static str)
    where
        T: Copy + std::fmt::Debug + PartialEq + std::fmt::Display + std::str::FromStr + serde::Serialize,
        T::Err: std::fmt::Display,
    {
        for &k in all {
            let s = name(k);
            assert_eq!(k.to_string(), s);
            assert_eq!(s.parse::<T>().ok(), Some(k), "{s}");
            assert_eq!(serde_json::to_value(k).unwrap(), serde_json::Value::from(s), "config files use the CLI names");
        }
        let err = "no-such-thing".parse::<T>().expect_err("unknown names are rejected");
        let msg = err.to_string();
        assert!(msg.contains("'no-such-thing'") && all.iter().all(|&k| msg.contains(name(k))), "{msg}");
    }
    check(&EnvKind::ALL, EnvKind::as_str);
    check(&ControllerKind::ALL, ControllerKind::as_str);
    check(&TrajectoryKind::ALL, TrajectoryKind::as_str);
}

#[test]
fn unknown_choice_values_are_usage_errors_listing_the_choices() {
    for (flag, listed) in [
        ("--env", "[possible values: blimp, turtle]"),
        ("--controller", "[possible values: hinf, pid, none, hinf-ppo, pid-ppo]"),
        ("--trajectory", "[possible values: coil, random]"),
    ] {
        let out = blimpsim().args(["fly", flag, "bogus"]).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{flag}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(&format!("invalid value 'bogus' for '{flag}")), "{stderr}");
        assert!(stderr.contains(listed), "{stderr}");
    }
}
