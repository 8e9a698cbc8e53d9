//! `blimpsim identify`: the figures of the authors' logged flights
//! (computed here from the CSV, independently of the simulation) and the
//! identification criteria the model meets.

use blimpsim::eval::identify::{default_logs_dir, figures, identify, read_gazebo_csv};
use blimpsim::physics::default_model_path;

#[test]
fn logged_figures_are_the_logs() {
    let h = figures(&read_gazebo_csv(&default_logs_dir().join("Hinf1_W0_B1.csv")).unwrap());
    let p = figures(&read_gazebo_csv(&default_logs_dir().join("PID1_W0_B1.csv")).unwrap());
    // data/gazebo-logs/README.md: mean ground speed 2.89 / 3.23 m/s,
    // altitude 96.6-144.0 / 76.5-145.9 m.
    assert!((h.mean_ground_speed_mps - 2.89).abs() < 0.01 && (p.mean_ground_speed_mps - 3.23).abs() < 0.01);
    assert!((h.altitude_min_m - 96.6).abs() < 0.1 && (h.altitude_max_m - 144.0).abs() < 0.1);
    assert!((p.altitude_min_m - 76.5).abs() < 0.1 && (p.altitude_max_m - 145.9).abs() < 0.1);
    assert_eq!(h.samples, 3613);
    // T from the 5th hit of the H-infinity run: 18 waypoint changes, the
    // 19th hit ends the log.
    assert_eq!(h.hits, 18);
    assert!((h.t_steps.unwrap() as i64 - 2541).abs() <= 1, "{:?}", h.t_steps);
    // The PID turns at ~15 deg/s with the rudder saturated.
    let c = p.course_rate_saturated_deg_s.unwrap();
    assert!(c > 13.0 && c < 17.0, "{c}");
}

#[test]
fn bad_log_files_are_clear_errors() {
    let dir = std::env::temp_dir().join(format!("blimpsim-identify-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("bad.csv");
    std::fs::write(&f, "step,x_north_m\n0,1\n").unwrap();
    let e = read_gazebo_csv(&f).unwrap_err().to_string();
    assert!(e.contains("y_east_m") && e.contains("bad.csv"), "{e}");
    let e = read_gazebo_csv(&dir.join("missing.csv")).unwrap_err().to_string();
    assert!(e.contains("missing.csv"), "{e}");
}

/// The criteria the README reports as met stay met; the ones it reports as
/// missed are printed by `blimpsim identify` with their numbers.
#[test]
fn hinf_meets_the_identification_criteria_the_readme_reports() {
    let r = identify(&default_model_path(), &default_logs_dir(), 0).unwrap();
    assert_eq!(r.completed[0], ("hinf".to_string(), true));
    let met: Vec<&str> = r.criteria.iter().filter(|c| c.pass).map(|c| c.figure.as_str()).collect();
    // Under the paper protocol's buoyancy mapping (the authors' b = 1 is
    // 1.46 % heavy) the physical plant meets these; it met the two H-infinity
    // climb bins too when b = 1 meant neutral, and the H-infinity ground
    // speed before the yaw loop ran as the authors' test ran it (2.72 m/s;
    // 2.33 m/s now: the four times stronger rudder weaves on this plant;
    // README, identification).
    for want in [
        "T (steps from the 5th hit)",
        "course rate at saturated rudder, deg/s",
        "climb rate at altitude error [-12, -4) m, m/s",
    ] {
        assert!(met.contains(&want), "{want} not met: {r}");
    }
    let hinf_met = r.criteria.iter().filter(|c| c.controller == "hinf" && c.pass).count();
    assert!(hinf_met >= 2, "{r}");
}
