//! The authors' sign conventions on the simulated blimp: what each command
//! channel does at the ascend trim, measured by flying it (no linear model).

use blimpsim::physics::{Blimp, BlimpState};

const TRIM: [f64; 4] = [0.0, 0.0, -0.75, 0.5];

/// Settles 60 s at `TRIM`, then holds `command` for 30 s: the last state.
fn after(command: [f64; 4]) -> BlimpState {
    let mut b = Blimp::load_default().unwrap();
    b.reset_with_command([0.0, 0.0, 100.0], 0.0, 0, TRIM).unwrap();
    for _ in 0..600 {
        b.step_control(TRIM, 0.1).unwrap();
    }
    let z0 = b.state().position_m[2];
    for _ in 0..300 {
        b.step_control(command, 0.1).unwrap();
    }
    let mut s = b.state();
    s.position_m[2] -= z0;
    s
}

fn climb_m(command: [f64; 4]) -> f64 {
    after(command).position_m[2]
}

#[test]
fn positive_elevator_climbs() {
    let (up, trim, down) = (climb_m([0.0, 0.5, -0.75, 0.5]), climb_m(TRIM), climb_m([0.0, -0.5, -0.75, 0.5]));
    assert!(up > trim + 1.0 && trim > down + 1.0, "climb over 30 s: up {up}, trim {trim}, down {down}");
}

/// The paper's ascend model: a steeper stick (epsilon from -1 toward -0.5)
/// with forward thrust climbs more.
#[test]
fn steeper_stick_climbs_more() {
    let (steep, flat) = (climb_m([0.0, 0.0, -0.55, 0.5]), climb_m([0.0, 0.0, -0.95, 0.5]));
    assert!(steep > flat + 1.0, "steep {steep}, flat {flat}");
}

/// Reverse thrust with the stick tilted back and the elevator down (the
/// descend mode's saturated state) sinks.
#[test]
fn descend_window_sinks() {
    let s = climb_m([0.0, -1.0, 0.6, -0.5]);
    assert!(s < -3.0, "{s}");
}

/// Positive rudder turns the nose to port (left, yaw rate > 0), as the
/// authors' logged flights show.
#[test]
fn positive_rudder_turns_left() {
    let left = after([0.5, 0.0, -0.75, 0.5]);
    let right = after([-0.5, 0.0, -0.75, 0.5]);
    let (l, r) = (left.angular_velocity_body_rad_s[2], right.angular_velocity_body_rad_s[2]);
    assert!(l > 0.05 && r < -0.05, "yaw rates {l}, {r} rad/s");
}
