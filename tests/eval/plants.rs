//! Plants from the command line down: `--plant` selection, the per-plant
//! policy lookup, the plant in the MCAP metadata and `replay --verify`
//! re-flying the logged plant, and the identification on the gazebo plant.

use crate::common::blimpsim;
use blimpsim::eval::controllers::{ControllerKind, EnvKind};
use blimpsim::eval::fly::{default_policy_name, fly, FlyError, FlyOptions, TrajectoryKind};
use blimpsim::eval::logged::{fly_logged, rerun, Keep};
use blimpsim::log::read_log;
use blimpsim::log::replay::{self, Verification};
use blimpsim::physics::plant::PlantSpec;

fn gazebo_flight(controller: ControllerKind, seed: u64) -> FlyOptions {
    FlyOptions {
        controller,
        seed,
        trajectory: TrajectoryKind::Random,
        steps: Some(600),
        model: PlantSpec::Gazebo.model_path(),
        ..FlyOptions::default()
    }
}

#[test]
fn fly_reports_the_plant_and_its_net_lift() {
    let out = blimpsim().args(["fly", "--plant", "gazebo", "--controller", "hinf", "--json"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["plant"], "gazebo");
    // The authors' b = 1: 0.16 kg heavy (their test's helium mass).
    assert!((v["net_vertical_force_n"].as_f64().unwrap() + 1.61).abs() < 0.02, "{v}");
    let out = blimpsim().args(["fly", "--controller", "hinf", "--json", "--buoyancy", "1.07"]).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["plant"], "physical");
    assert!((v["net_vertical_force_n"].as_f64().unwrap() - 4.08).abs() < 0.02, "{v}");
    let strict = blimpsim()
        .args(["fly", "--controller", "hinf", "--json", "--buoyancy", "1.07", "--protocol", "strict"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&strict.stdout).unwrap();
    assert!((v["net_vertical_force_n"].as_f64().unwrap() - 0.07 * 110.815).abs() < 0.02, "{v}");
}

#[test]
fn a_bad_plant_is_a_usage_error_naming_the_choices() {
    let out = blimpsim().args(["fly", "--plant", "gazeb"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("unknown plant 'gazeb'") && err.contains("physical, gazebo"), "{err}");
    let out = blimpsim().args(["physics-check", "--plant", "/nonexistent/blimp.xml"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/blimp.xml"));
}

/// The bundled agents are looked up per plant; a plant with none is an
/// error that names the plant and the missing folder, not another plant's
/// agent flown silently.
#[test]
fn policies_are_looked_up_per_plant() {
    assert_eq!(default_policy_name(EnvKind::Blimp, ControllerKind::HinfPpo, "physical"), "physical-blimp-hinf-ppo");
    assert_eq!(default_policy_name(EnvKind::Blimp, ControllerKind::None, "gazebo"), "gazebo-blimp-ppo");
    assert_eq!(default_policy_name(EnvKind::Turtle, ControllerKind::PidPpo, "physical"), "turtle-pid-ppo");
    let physical = FlyOptions { steps: Some(50), trajectory: TrajectoryKind::Random, ..FlyOptions::default() };
    assert!(fly(&physical, &mut |_| {}).is_ok());
    // No plant has a bundled blimp agent without a base controller.
    match fly(&gazebo_flight(ControllerKind::None, 0), &mut |_| {}) {
        Err(e @ FlyError::NoBundledPolicy { .. }) => {
            let m = e.to_string();
            assert!(m.contains("plant 'gazebo'") && m.contains("gazebo-blimp-ppo"), "{m}");
        }
        other => panic!("expected NoBundledPolicy, got {other:?}"),
    }
    // A bundled gazebo agent is the one `fly --plant gazebo` picks: the
    // flight equals the one given its folder, and differs from the one
    // given the physical plant's agent of the same controller.
    let gazebo_dir = blimpsim::policy::default_policy_dir("gazebo-blimp-hinf-ppo");
    if gazebo_dir.is_dir() {
        let picked = fly(&gazebo_flight(ControllerKind::HinfPpo, 0), &mut |_| {}).unwrap();
        let given = |dir| FlyOptions { policy: Some(dir), ..gazebo_flight(ControllerKind::HinfPpo, 0) };
        assert_eq!(picked, fly(&given(gazebo_dir), &mut |_| {}).unwrap());
        let physical_dir = blimpsim::policy::default_policy_dir("physical-blimp-hinf-ppo");
        assert_ne!(picked, fly(&given(physical_dir), &mut |_| {}).unwrap());
    }
}

/// The log names its plant, and `replay --verify` re-flies that plant: a
/// gazebo log re-flown on the physical model would differ at once.
#[test]
fn the_plant_round_trips_through_the_log() {
    let path = crate::common::tmp_in("blimpsim-eval-plants", "gazebo.mcap");
    let opts = gazebo_flight(ControllerKind::Pid, 3);
    let (_, kept) = fly_logged(&opts, vec!["test".into()], Some(&path), Keep::InMemory).unwrap();
    let log = read_log(&path).unwrap();
    assert_eq!(log, kept);
    assert_eq!(log.metadata.plant.as_deref(), Some("gazebo"));
    let rerun_fn = |m: &blimpsim::log::RunMetadata| rerun(m).map_err(Into::into);
    let r = replay::run(&path, None, true, Some(&rerun_fn)).unwrap();
    assert!(matches!(r.verification, Some(Verification::Identical { .. })), "{r}");
    let mut on_physical = log.metadata.clone();
    on_physical.config["model"] = serde_json::json!(PlantSpec::Physical.model_path());
    let again = rerun(&on_physical).unwrap();
    assert!(blimpsim::log::first_difference(&log, &again).is_some(), "the plant changes the flight");
}

/// What `identify --plant gazebo` meets today (README, "Two plants"):
/// the speeds, T, H-infinity's descents and the PID's climb through the
/// bands around the waypoint (measured at the fin, as the authors did).
#[test]
fn gazebo_identification_meets_what_the_readme_reports() {
    let r = blimpsim::eval::identify::identify(
        &PlantSpec::Gazebo.model_path(),
        &blimpsim::eval::identify::default_logs_dir(),
        0,
    )
    .unwrap();
    assert_eq!(r.completed, vec![("hinf".to_string(), true), ("pid".to_string(), true)], "{r}");
    let met = |ctrl: &str, fig: &str| r.criteria.iter().any(|c| c.controller == ctrl && c.figure == fig && c.pass);
    for (ctrl, fig) in [
        ("hinf", "mean ground speed, m/s"),
        ("hinf", "T (steps from the 5th hit)"),
        ("hinf", "climb rate at altitude error [-inf, -12) m, m/s"),
        ("hinf", "climb rate at altitude error [-12, -4) m, m/s"),
        ("pid", "mean ground speed, m/s"),
        ("pid", "climb rate at altitude error [-4, -1) m, m/s"),
        ("pid", "climb rate at altitude error [-1, 1) m, m/s"),
        ("pid", "climb rate at altitude error [4, inf) m, m/s"),
    ] {
        assert!(met(ctrl, fig), "{ctrl}: {fig} not met\n{r}");
    }
}

/// The H-infinity yaw loop as the authors' test ran it (four times the
/// stored design on degrees, identified from their logged rudder): like the
/// logged flight, the rudder is saturated 0.5-1.5 s after each waypoint hit
/// of the coil (the stored design gave about 0.2 there).
#[test]
fn gazebo_hinf_rudder_after_hits_is_the_logged_one() {
    use blimpsim::eval::identify::{default_logs_dir, fly_samples, read_gazebo_csv};
    let logged = read_gazebo_csv(&default_logs_dir().join("Hinf1_W0_B1.csv")).unwrap();
    let (p0, p1) = (logged[0].position_m, logged[10].position_m);
    let start = (p0, (p1[1] - p0[1]).atan2(p1[0] - p0[0]));
    let (flown, done) = fly_samples(&PlantSpec::Gazebo.model_path(), ControllerKind::Hinf, 0, Some(start)).unwrap();
    assert!(done);
    let after_hits = |s: &[blimpsim::eval::identify::Sample]| -> f64 {
        let hits: Vec<usize> = (1..s.len()).filter(|&i| s[i].goal_m != s[i - 1].goal_m).skip(1).take(12).collect();
        let v: Vec<f64> = hits.iter().flat_map(|&h| h + 5..h + 15).map(|k| s[k].command[0].abs()).collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (ours, theirs) = (after_hits(&flown), after_hits(&logged));
    assert!(theirs > 0.9, "logged {theirs}");
    assert!(ours > 0.85, "mean |rudder| 0.5-1.5 s after a hit: ours {ours}, logged {theirs}");
}

/// The authors' light blimp (b = 1.07, 4.07 N light) under the paper
/// protocol in calm air: their H-infinity completed the coil there, and so
/// does ours on the gazebo plant (with the stored yaw design it circled
/// 4.8 m above the bottom waypoint until the time limit).
#[test]
fn gazebo_hinf_completes_the_light_coil() {
    let opts = FlyOptions {
        controller: ControllerKind::Hinf,
        buoyancy: 1.07,
        model: PlantSpec::Gazebo.model_path(),
        ..FlyOptions::default()
    };
    let r = fly(&opts, &mut |_| {}).unwrap();
    assert!(r.success, "{r:?}");
}
