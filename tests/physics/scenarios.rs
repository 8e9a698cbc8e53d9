//! Every `blimpsim physics-check` scenario as a test, plus the side figures
//! each one reports.

use crate::common::blimp_model as model;
use blimpsim::physics::check::{self, Scenario};

fn assert_pass(s: &Scenario) {
    assert!(
        s.pass,
        "{}: measured {} {} vs expected {} +- {} ({:?})",
        s.name, s.measured, s.unit, s.expected, s.tolerance, s.extra
    );
}

#[test]
fn hover_drift() {
    let s = check::hover_drift(&model()).unwrap();
    assert_pass(&s);
}

#[test]
fn sink_terminal_velocity() {
    let s = check::terminal_velocity(&model(), 0.93).unwrap();
    assert_pass(&s);
    assert!(s.measured < 0.0 && s.expected < 0.0);
    // The analytic drag area, written out independently: the hull's plan
    // area pi a b = pi 2.5 1 m^2 with eta c_dc 0.66, two side fins and two
    // elevator flaps (0.16 m^2, cd 1.2) facing the flow, and the three
    // appendages (0.034 + 0.059 + 0.0064 m^2). The model's 20 stations
    // integrate the plan area to within 0.5 %.
    let expected = 0.66 * std::f64::consts::PI * 2.5 + 4.0 * 0.16 * 1.2 + 0.0994;
    assert!((s.extra["drag_area_m2"] / expected - 1.0).abs() < 0.005, "{} vs {expected}", s.extra["drag_area_m2"]);
    // The lift is the model's numeric, independent of its mass.
    assert!((s.extra["lift_n"] - 0.93 * 110.815145).abs() < 1e-9);
}

#[test]
fn climb_terminal_velocity() {
    let s = check::terminal_velocity(&model(), 1.07).unwrap();
    assert_pass(&s);
    assert!(s.measured > 0.0);
}

#[test]
fn surge_sway_yaw_added_mass() {
    let m = model();
    for axis in [check::Axis::Surge, check::Axis::Sway, check::Axis::Yaw] {
        let s = check::envelope_added_mass(&m, axis).unwrap();
        assert_pass(&s);
        // The added mass matters: without it the acceleration would be
        // F / m, far from what was measured.
        let (without, name) = match axis {
            check::Axis::Yaw => (s.extra["torque_nm"] / s.extra["body_izz_kgm2"], "yaw"),
            _ => (s.extra["force_n"] / s.extra["body_mass_kg"], "linear"),
        };
        assert!(s.measured < 0.9 * without, "{name}: {} vs {without}", s.measured);
    }
    let sway = check::envelope_added_mass(&m, check::Axis::Sway).unwrap();
    // k2 rho V for the 5 m x 2 m spheroid: 0.762 * 1.2041 * 10.472 kg.
    assert!((sway.extra["added_mass_kg"] - 9.607).abs() < 0.01, "{:?}", sway.extra);
}

#[test]
fn added_mass_energy_is_conserved() {
    let s = check::added_mass_energy(&model()).unwrap();
    assert_pass(&s);
    // The envelope really tumbled (the Munk moment acted) ...
    assert!(s.extra["max_pitch_rate_rad_s"] > 0.3, "{:?}", s.extra);
    // ... and the raw drift halves with the step (first-order integration).
    let ratio = s.extra["energy_change_dt_1ms"] / s.extra["energy_change_dt_0_5ms"];
    assert!((ratio - 2.0).abs() < 0.05, "{ratio}");
}

/// A payload makes the blimp heavier: the weight grows by m g, the lift
/// stays, and it sinks at the terminal velocity of the difference.
#[test]
fn payload_makes_the_blimp_heavier() {
    let s = check::payload_sink(&model()).unwrap();
    assert_pass(&s);
    assert!((s.extra["weight_n"] - (11.3 + check::PAYLOAD_KG) * 9.80665).abs() < 1e-6, "{:?}", s.extra);
    assert!((s.extra["lift_n"] - 110.815145).abs() < 1e-9);
    assert!(s.measured < -0.5, "a 0.5 kg payload must sink the blimp: {}", s.measured);
}

#[test]
fn sway_crossflow_drag_matches_its_formula() {
    let s = check::sway_crossflow_drag(&model()).unwrap();
    assert_pass(&s);
    assert!(s.measured > 0.5, "{}", s.measured);
}

/// In cruise the propellers' inflow is several m/s and the thrust has
/// fallen well below the static value.
#[test]
fn thrust_falls_with_inflow() {
    let s = check::thrust_inflow_lapse(&model()).unwrap();
    assert_pass(&s);
    assert!(s.extra["inflow_mps"] > 2.0, "{:?}", s.extra);
    assert!(s.measured < 0.85 * s.extra["static_thrust_n"], "{:?}", s.extra);
}

#[test]
fn wind_drift() {
    let s = check::wind_drift(&model()).unwrap();
    assert_pass(&s);
    // The remaining lag follows the analytic 1/t tail of quadratic axial
    // drag (within 0.03 m/s: the appendages below the centre pitch the
    // blimp a little, which the axial-only formula ignores).
    let lag = s.extra["wind_mps"] - s.measured;
    assert!(
        lag > 0.05 && (lag - s.extra["analytic_lag_mps"]).abs() < 0.03,
        "lag {lag} vs {}",
        s.extra["analytic_lag_mps"]
    );
}

#[test]
fn dt_convergence() {
    let m = model();
    let (position, yaw) = check::dt_convergence(&m).unwrap();
    assert_pass(&position);
    assert_pass(&yaw);
    assert!(position.extra["path_m"] > 30.0, "the manoeuvre must go somewhere: {:?}", position.extra);
    // A step twice as long is measurably worse (first-order integrator):
    // the test can tell steps apart.
    let coarse = check::convergence_run(&m, 2.0 * m.timestep_s()).unwrap();
    let fine = check::convergence_run(&m, m.timestep_s()).unwrap();
    let (gap, _, _, _) = check::trajectory_gap(&coarse, &fine);
    assert!(gap > 1.5 * position.measured, "{gap} vs {}", position.measured);
}

#[test]
fn run_all_reports_every_scenario() {
    let m = model();
    let mut seen = Vec::new();
    let report = check::run_all(&m, |n| seen.push(n.to_string())).unwrap();
    assert_eq!(seen.len(), check::SCENARIOS.len());
    assert!(report.all_pass(), "{report}");
    let json = serde_json::to_value(&report).unwrap();
    for key in ["mass_kg", "hull_length_m", "hull_diameter_m", "hull_volume_m3", "air_density", "cg_below_cb_m"] {
        assert!(json["model"][key].is_number(), "model.{key}");
    }
    assert!((json["model"]["mass_kg"].as_f64().unwrap() - 11.3).abs() < 1e-9);
    assert!((json["model"]["cg_below_cb_m"].as_f64().unwrap() - 0.34).abs() < 0.005);
    let names: Vec<&str> = json["scenarios"].as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    for n in [
        "hover_drift",
        "sink_terminal_velocity",
        "climb_terminal_velocity",
        "surge_added_mass",
        "sway_added_mass",
        "yaw_added_inertia",
        "payload_sink",
        "sway_crossflow_drag",
        "thrust_inflow_lapse",
        "wind_drift",
    ] {
        assert!(names.contains(&n), "{n} missing from {names:?}");
    }
    let surge = json["scenarios"].as_array().unwrap().iter().find(|s| s["name"] == "surge_added_mass").unwrap();
    for key in ["measured", "expected", "unit", "tolerance", "pass", "force_n", "body_mass_kg"] {
        assert!(!surge[key].is_null(), "surge_added_mass.{key}");
    }
    let wind = json["scenarios"].as_array().unwrap().iter().find(|s| s["name"] == "wind_drift").unwrap();
    assert_eq!(wind["wind_mps"], 1.0);
}

/// The bound behind the buoyancy-1.07 failures: with the paper protocol's
/// thrust limit no held command brings a 7 % light blimp down faster than a
/// few cm/s (the coil's wrap from 142 m back to 100 m would take over
/// 1200 s), while the full thrust range or neutral buoyancy come down at
/// more than 1 m/s.
#[test]
fn descent_authority_bounds_the_light_blimp() {
    use blimpsim::physics::authority::{descent_authority, hold};
    let m = model();
    let light = descent_authority(&m, 1.07, 0.4).unwrap();
    assert!((light.excess_lift_n - 0.07 * 110.815145).abs() < 1e-6, "{light}");
    assert_eq!(light.commands_tried, 225);
    assert!(light.best.climb_rate_mps > -0.1, "{light}");
    assert!(light.best.climb_rate_mps <= light.best_reverse.climb_rate_mps + 1e-12);
    // Reverse thrust tilted down-forward with the nose pushed down is the
    // best the grid finds; the blimp then flies at ~3 m/s.
    assert!(light.best.command[3] < 0.0 && light.best.airspeed_mps > 2.0, "{light}");
    let full = hold(&m, 1.07, [0.0, -1.0, 0.5, -1.0]).unwrap();
    assert!(full.climb_rate_mps < -1.0, "{full:?}");
    let neutral = hold(&m, 1.0, [0.0, 0.0, 0.0, -0.4]).unwrap();
    assert!(neutral.climb_rate_mps < -1.0, "{neutral:?}");
    assert!(descent_authority(&m, 1.0, 1.5).is_err());
}
