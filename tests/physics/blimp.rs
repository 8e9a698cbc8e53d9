//! The `Blimp` API: errors, determinism, actuator dynamics, sign
//! conventions of the four command channels, wind.

use crate::common::blimp_model as model;
use blimpsim::mujoco::Model;
use blimpsim::physics::{default_model_path, Blimp, BlimpConfig, BlimpState, PhysicsError, WindConfig};
use std::sync::Arc;

fn blimp() -> Blimp {
    Blimp::new(model(), &BlimpConfig::default()).unwrap()
}

fn hold(b: &mut Blimp, command: [f64; 4], secs: f64) -> BlimpState {
    for _ in 0..(secs / 0.1).round() as usize {
        b.step_control(command, 0.1).unwrap();
    }
    b.state()
}

fn xml_with(from: &str, to: &str) -> String {
    let xml = std::fs::read_to_string(default_model_path()).unwrap();
    assert!(xml.contains(from), "model text has no '{from}'");
    xml.replace(from, to)
}

#[test]
fn blimp_is_send_and_clone() {
    fn send<T: Send + Clone>() {}
    send::<Blimp>();
}

#[test]
fn nan_commands_are_errors_naming_the_channel() {
    let mut b = blimp();
    let e = b.step_control([0.0, 0.0, f64::NAN, 0.0], 0.1).unwrap_err();
    assert!(matches!(e, PhysicsError::InvalidCommand { channel: 2, .. }), "{e:?}");
    assert!(e.to_string().contains("servo epsilon"), "{e}");
    // Nothing was simulated.
    assert_eq!(b.state().time_s, 0.0);
}

#[test]
fn commands_are_clamped_to_unit_range() {
    let mut a = blimp();
    let mut b = blimp();
    let sa = hold(&mut a, [3.0, -7.0, -2.0, 40.0], 2.0);
    let sb = hold(&mut b, [1.0, -1.0, -1.0, 1.0], 2.0);
    assert_eq!(sa, BlimpState { command: sa.command, ..sb.clone() });
    assert_eq!(sa.command, [1.0, -1.0, -1.0, 1.0]);
}

#[test]
fn bad_durations_are_errors() {
    let mut b = blimp();
    for d in [0.0, -0.1, 0.015, f64::NAN, f64::INFINITY] {
        let e = b.step_control([0.0; 4], d).unwrap_err();
        assert!(matches!(e, PhysicsError::InvalidDuration { .. }), "{d}: {e:?}");
    }
    b.step_control([0.0; 4], 0.03).unwrap();
    assert!((b.state().time_s - 0.03).abs() < 1e-12);
}

#[test]
fn bad_configs_are_errors() {
    let m = model();
    let bad = |c: BlimpConfig| Blimp::new(Arc::clone(&m), &c).unwrap_err();
    for level in [0.0, -1.0, 2.5, f64::NAN] {
        let e = bad(BlimpConfig { buoyancy_level: level, ..Default::default() });
        assert!(e.to_string().contains("buoyancy_level"), "{e}");
    }
    for dt in [0.0, 0.2, f64::NAN] {
        let e = bad(BlimpConfig { physics_dt_s: Some(dt), ..Default::default() });
        assert!(e.to_string().contains("physics_dt_s"), "{e}");
    }
    let e = bad(BlimpConfig {
        wind: WindConfig { mean_mps: [f64::NAN, 0.0, 0.0], ..Default::default() },
        ..Default::default()
    });
    assert!(e.to_string().contains("wind"), "{e}");
    let mut b = blimp();
    assert!(b.set_buoyancy_level(f64::INFINITY).is_err());
    assert!(b.set_wind(WindConfig { mean_mps: [50.0, 0.0, 0.0], ..Default::default() }).is_err());
    assert!(b.reset([f64::NAN, 0.0, 0.0], 0.0, 0).is_err());
}

#[test]
fn models_missing_parts_are_rejected_by_name() {
    let cases = [
        (r#"<site name="fin_top" pos="-1.5 0 0.83" zaxis="0 1 0"/>"#, "", "fin_top"),
        (r#"<numeric name="hull_cd0" data="0.064"/>"#, "", "hull_cd0"),
        (r#"<numeric name="buoyancy_lift_n" data="110.815145"/>"#, "", "buoyancy_lift_n"),
        (
            r#"<numeric name="prop_reverse_ratio" data="0.9"/>"#,
            r#"<numeric name="prop_reverse_ratio" data="1.5"/>"#,
            "prop_reverse_ratio",
        ),
        (r#"density="0" viscosity="0""#, r#"density="1.2" viscosity="0""#, "density"),
        (
            r#"<numeric name="flap_cl" data="0 0  22 2.0  90 0"/>"#,
            r#"<numeric name="flap_cl" data="0 0  22 2.0  80 0"/>"#,
            "flap_cl",
        ),
    ];
    for (from, to, named) in cases {
        let m = Model::from_xml_str(&xml_with(from, to), "broken").unwrap();
        let e = Blimp::new(Arc::new(m), &BlimpConfig::default()).unwrap_err();
        assert!(matches!(e, PhysicsError::InvalidModel(_)), "{e:?}");
        assert!(e.to_string().contains(named), "'{e}' should name {named}");
    }
}

#[test]
fn reset_puts_the_blimp_at_rest_where_asked() {
    let mut b = blimp();
    hold(&mut b, [0.5, 0.5, -1.0, 1.0], 3.0);
    b.reset_with_command([10.0, -5.0, 80.0], 1.0, 7, [0.0, 0.0, -1.0, 0.5]).unwrap();
    let s = b.state();
    assert_eq!(s.time_s, 0.0);
    assert_eq!(s.position_m, [10.0, -5.0, 80.0]);
    assert!((s.yaw_rad - 1.0).abs() < 1e-12 && s.roll_rad.abs() < 1e-12 && s.pitch_rad.abs() < 1e-12);
    assert_eq!(s.velocity_world_mps, [0.0; 3]);
    // Stick already forward (-90 deg), thrust already at 0.5 * 9.3 N per motor.
    assert!((s.stick_angle_rad + std::f64::consts::FRAC_PI_2).abs() < 1e-4, "{}", s.stick_angle_rad);
    assert!((s.thrusts_n[0] - 4.65).abs() < 1e-12 && (s.thrusts_n[1] - 4.65).abs() < 1e-12);
    b.reset([0.0, 0.0, 100.0], 0.0, 0).unwrap();
    let s = b.state();
    assert_eq!((s.stick_angle_rad, s.thrusts_n), (0.0, [0.0; 3]));
}

#[test]
fn deterministic_by_seed() {
    let wind = WindConfig { mean_mps: [1.0, 0.5, 0.0], turbulence: true, turbulence_w20_mps: None, seed: 11 };
    let run = |reset_seed: u64| {
        let mut b = Blimp::new(model(), &BlimpConfig { wind: wind.clone(), ..Default::default() }).unwrap();
        b.reset([0.0, 0.0, 100.0], 0.3, reset_seed).unwrap();
        hold(&mut b, [0.2, 0.1, -0.8, 0.6], 5.0)
    };
    assert_eq!(run(1), run(1));
    assert_ne!(run(1).position_m, run(2).position_m);
}

#[test]
fn actuator_dynamics_show_in_the_state() {
    let mut b = blimp();
    let s = hold(&mut b, [1.0, 0.0, -1.0, 1.0], 0.1);
    // Servo setpoints slew at 2 rad/s: at most 0.2 rad after 0.1 s, and
    // the servos follow a little behind (positive rudder: flaps negative).
    assert!(s.flap_angles_rad[0] < -0.05 && s.flap_angles_rad[0] > -0.2, "{:?}", s.flap_angles_rad);
    assert!(s.stick_angle_rad < -0.05 && s.stick_angle_rad > -0.2, "{}", s.stick_angle_rad);
    let s = hold(&mut b, [1.0, 0.0, -1.0, 1.0], 0.9);
    // After 1 s: flaps settled at their 22 deg limit (servo within a
    // degree), stick still short of -90 deg (0.785 s of slewing plus servo
    // lag), motor speed 1 - e^-1 of the way, thrust its square less the
    // inflow lapse at the speed reached.
    assert!((s.flap_angles_rad[0] + 22f64.to_radians()).abs() < 1f64.to_radians(), "{:?}", s.flap_angles_rad);
    assert!((s.flap_angles_rad[0] - s.flap_angles_rad[1]).abs() < 1e-3, "{:?}", s.flap_angles_rad);
    let w = 1.0 - (-1.0f64).exp();
    let a = b.params().actuators;
    let lapse = w * b.propeller_inflow_mps()[0] / a.prop_zero_thrust_inflow_mps;
    assert!((s.thrusts_n[0] - a.main_thrust_max_n * (w * w - lapse)).abs() < 1e-9, "{:?}", s.thrusts_n);
    assert!(lapse > 0.0 && s.thrusts_n[0] < a.main_thrust_max_n * w * w);
    assert!((s.thrusts_n[2] - a.tail_thrust_max_n * w * w).abs() < 1e-9, "{:?}", s.thrusts_n);
    let s = hold(&mut b, [1.0, 0.0, -1.0, 1.0], 1.0);
    assert!((s.stick_angle_rad + std::f64::consts::FRAC_PI_2).abs() < 1f64.to_radians(), "{}", s.stick_angle_rad);
}

/// Positive rudder yaws the nose to port (positive yaw rate, left), as in
/// the authors' logged flights, at hover (tail rotor) and in forward flight
/// (flaps + rotor).
#[test]
fn rudder_sign() {
    let mut b = blimp();
    let s = hold(&mut b, [0.5, 0.0, 0.0, 0.0], 4.0);
    assert!(s.angular_velocity_body_rad_s[2] > 0.02, "{:?}", s.angular_velocity_body_rad_s);
    let mut b = blimp();
    b.reset_with_command([0.0, 0.0, 100.0], 0.0, 0, [0.0, 0.0, -1.0, 0.5]).unwrap();
    hold(&mut b, [0.0, 0.0, -1.0, 0.5], 20.0);
    let s = hold(&mut b, [-0.5, 0.0, -1.0, 0.5], 3.0);
    assert!(s.angular_velocity_body_rad_s[2] < -0.05, "{:?}", s.angular_velocity_body_rad_s);
}

/// Positive elevator pitches the nose up in forward flight (the original's
/// sign: the paper's z is goal minus blimp altitude, z' = -0.4 u_eta).
#[test]
fn elevator_sign() {
    let cruise = [0.0, 0.0, -1.0, 0.5];
    let pitch_with = |eta: f64| {
        let mut b = blimp();
        b.reset_with_command([0.0, 0.0, 100.0], 0.0, 0, cruise).unwrap();
        hold(&mut b, cruise, 20.0);
        hold(&mut b, [0.0, eta, -1.0, 0.5], 10.0).pitch_rad
    };
    let (positive, level, negative) = (pitch_with(1.0), pitch_with(0.0), pitch_with(-1.0));
    assert!(positive > level + 0.005 && level > negative + 0.005, "{positive} {level} {negative}");
}

/// The servo map: epsilon -1 thrusts forward, 0 up, +1 backward; the
/// ascend trim (epsilon -0.75, delta 0.5) climbs forward, the descend
/// trim (epsilon 0.5, delta -0.5) sinks forward from low airspeed, and
/// keeps sinking with the elevator down (as the H-infinity descend mode
/// flies it: in cruise the hull's lift otherwise levels the path).
#[test]
fn servo_map_and_trims() {
    let from_rest = |cmd: [f64; 4], secs: f64| {
        let mut b = blimp();
        b.reset_with_command([0.0, 0.0, 100.0], 0.0, 0, [0.0, 0.0, cmd[2], 0.0]).unwrap();
        hold(&mut b, cmd, secs)
    };
    let fwd = from_rest([0.0, 0.0, -1.0, 0.5], 3.0);
    assert!(fwd.velocity_world_mps[0] > 0.3, "{:?}", fwd.velocity_world_mps);
    let up = from_rest([0.0, 0.0, 0.0, 0.5], 3.0);
    assert!(up.velocity_world_mps[2] > 0.3 && up.velocity_world_mps[0].abs() < 0.1, "{:?}", up.velocity_world_mps);
    let back = from_rest([0.0, 0.0, 1.0, 0.5], 3.0);
    assert!(back.velocity_world_mps[0] < -0.3, "{:?}", back.velocity_world_mps);
    let reverse = from_rest([0.0, 0.0, 1.0, -0.5], 3.0);
    assert!(reverse.velocity_world_mps[0] > 0.3, "{:?}", reverse.velocity_world_mps);

    let ascend = from_rest([0.0, 0.0, -0.75, 0.5], 3.0);
    assert!(
        ascend.velocity_world_mps[0] > 0.2 && ascend.velocity_world_mps[2] > 0.1,
        "{:?}",
        ascend.velocity_world_mps
    );
    let descend = from_rest([0.0, 0.0, 0.5, -0.5], 3.0);
    assert!(
        descend.velocity_world_mps[0] > 0.2 && descend.velocity_world_mps[2] < -0.1,
        "{:?}",
        descend.velocity_world_mps
    );
    let descend_steady = from_rest([0.0, -1.0, 0.5, -0.5], 40.0);
    assert!(descend_steady.velocity_world_mps[2] < -0.2, "{:?}", descend_steady.velocity_world_mps);
}

#[test]
fn turbulence_is_seeded_and_has_the_dryden_intensity() {
    // Low altitude shortens the scale lengths (L_w = h), so a few minutes
    // hold many correlation times. sigma_w = 0.1 W20 = 0.1 m/s.
    let wind = WindConfig { mean_mps: [1.0, 0.0, 0.0], turbulence: true, turbulence_w20_mps: None, seed: 5 };
    let mut b = Blimp::new(model(), &BlimpConfig { wind, ..Default::default() }).unwrap();
    b.reset([0.0, 0.0, 10.0], 0.0, 0).unwrap();
    let (mut sum, mut sum2, mut n) = (0.0, 0.0, 0.0);
    for _ in 0..6000 {
        b.step_control([0.0; 4], 0.1).unwrap();
        let w = b.state().wind_world_mps[2];
        sum += w;
        sum2 += w * w;
        n += 1.0;
    }
    let sd = (sum2 / n - (sum / n).powi(2)).sqrt();
    assert!((sd - 0.1).abs() < 0.03, "vertical gust sd {sd}");
    let mut calm = Blimp::new(
        model(),
        &BlimpConfig {
            wind: WindConfig { mean_mps: [1.0, 0.0, 0.0], turbulence: false, turbulence_w20_mps: None, seed: 5 },
            ..Default::default()
        },
    )
    .unwrap();
    hold(&mut calm, [0.0; 4], 1.0);
    assert_eq!(calm.state().wind_world_mps, [1.0, 0.0, 0.0]);
}

#[test]
fn added_mass_solve_is_what_mujoco_integrates() {
    let mut b = blimp();
    b.set_wind(WindConfig { mean_mps: [0.5, -0.5, 0.0], turbulence: true, turbulence_w20_mps: None, seed: 2 }).unwrap();
    for command in [[0.3, -0.2, -0.6, 0.8], [-1.0, 1.0, 0.9, -1.0]] {
        for _ in 0..30 {
            b.step_control(command, 0.1).unwrap();
            let solved = b.last_added_mass().qacc;
            let integrated = &b.data().qacc()[..6];
            for i in 0..6 {
                assert!((solved[i] - integrated[i]).abs() < 1e-9, "dof {i}: {} vs {}", solved[i], integrated[i]);
            }
        }
    }
    // And it is not trivially zero: the fluid pushes back while accelerating.
    assert!(b.last_added_mass().qfrc.iter().any(|f| f.abs() > 0.1), "{:?}", b.last_added_mass());
}

#[test]
fn divergence_is_an_error_until_reset() {
    let xml = xml_with(
        r#"<numeric name="main_thrust_max_n" data="9.3"/>"#,
        r#"<numeric name="main_thrust_max_n" data="1e7"/>"#,
    );
    let m = Arc::new(Model::from_xml_str(&xml, "overpowered").unwrap());
    let mut b = Blimp::new(m, &BlimpConfig::default()).unwrap();
    b.reset_with_command([0.0, 0.0, 100.0], 0.0, 0, [0.0, 0.0, -1.0, 1.0]).unwrap();
    let mut err = None;
    for _ in 0..100 {
        if let Err(e) = b.step_control([0.0, 0.0, -1.0, 1.0], 0.1) {
            err = Some(e);
            break;
        }
    }
    let e = err.expect("an absurd thrust must diverge");
    assert!(matches!(e, PhysicsError::Diverged { .. }), "{e:?}");
    let again = b.step_control([0.0; 4], 0.1).unwrap_err();
    assert!(matches!(again, PhysicsError::Diverged { .. }) && again.to_string().contains("reset"), "{again}");
    b.reset([0.0, 0.0, 100.0], 0.0, 0).unwrap();
    b.step_control([0.0; 4], 0.1).unwrap();
}

#[test]
fn physics_step_override() {
    let b = Blimp::new(model(), &BlimpConfig { physics_dt_s: Some(0.005), ..Default::default() }).unwrap();
    assert_eq!(b.timestep_s(), 0.005);
    let mut b = b;
    b.step_control([0.0; 4], 0.1).unwrap();
    assert!((b.state().time_s - 0.1).abs() < 1e-12);
    let d = Blimp::load_default().unwrap();
    assert_eq!(d.timestep_s(), 0.01);
    assert!(d.model().try_id(blimpsim::mujoco::ObjType::Body, "hull").is_some());
}

#[test]
fn buoyancy_level_moves_the_blimp() {
    let mut b = blimp();
    b.set_buoyancy_level(1.07).unwrap();
    assert!(hold(&mut b, [0.0; 4], 5.0).position_m[2] > 101.0);
    b.reset([0.0, 0.0, 100.0], 0.0, 0).unwrap();
    b.set_buoyancy_level(0.93).unwrap();
    assert!(hold(&mut b, [0.0; 4], 5.0).position_m[2] < 99.0);
}
