//! The paper's four command channels -> servo setpoints and motor speeds,
//! with the servo slew-rate limits and the first-order motor lag.
//!
//! Mapping (each command clamped to [-1, 1]; sign conventions in body axes,
//! x forward, y to port, z up):
//! - rudder zeta: both rudder flaps to zeta * flap_max (positive swings the
//!   trailing edges to starboard) and the tail rotor to zeta; positive zeta
//!   yaws the nose to starboard (negative yaw rate about z up), matching the
//!   paper's yaw model d(theta)/dt = -20 u_zeta.
//! - elevator eta: both elevator flaps to -eta * flap_max (positive lowers
//!   the trailing edges); positive eta pitches the nose down and sinks in
//!   forward flight, matching the sign of the paper's ascend/descend models
//!   (dz/dt = -0.4 u_eta).
//! - servo epsilon: stick tilt sigma = stick_max sign(eps) |eps|^p, with
//!   p = p_fwd for eps < 0 and p_back for eps > 0 (model numeric
//!   `stick_exponent`, default 1 and 2); positive tilts the thrust
//!   backward. A positive thrust then pushes along (-sin sigma, 0, cos sigma):
//!   epsilon = -1 straight forward, -0.5 forward and up at 45 deg, 0 straight
//!   up, +0.5 backward and up at 22.5 deg from vertical, +1 straight
//!   backward. So the ascend window (epsilon in [-1, -0.5], delta > 0) pushes
//!   forward and up, and the descend window (epsilon in [0.5, 1], delta < 0)
//!   pushes forward and down (straight forward only at epsilon = 1).
//!   Why the backward half is quadratic: the paper's controllers hold
//!   |delta| <= 0.6 (11.2 N) in both windows and are tested at +-7 % lift
//!   (+-7.8 N). Climbing, the forward thrust under the centre of gravity
//!   pitches the nose up ~25 deg (measured), so the stick at 45 deg already
//!   points the thrust ~70 deg up; descending on reverse thrust the blimp
//!   stays level, and a 45 deg stick gives only 7.9 N down, about the
//!   offset with nothing left to steer. The quadratic half puts the descend
//!   window's steep edge at 22.5 deg (10.3 N down) and keeps +-1 horizontal
//!   (the 2 m/s calibration) and 0 vertical.
//! - thrust delta: both main motors. The command sets the motor speed
//!   w = sign(delta) sqrt(|delta|) (normalised), the speed follows with the
//!   motor lag, and thrust = T_max w |w|: reversible k w|w| propellers whose
//!   steady thrust is linear in the command, T_max * delta, as the paper's
//!   linear plant models assume. The tail rotor works the same way on zeta.

use super::PhysicsError;

/// Actuator limits and time constants (from the MJCF numerics).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActuatorParams {
    pub flap_max_rad: f64,
    pub flap_rate_rad_s: f64,
    pub stick_max_rad: f64,
    pub stick_rate_rad_s: f64,
    /// Exponents [p_fwd, p_back] of the servo map (module docs).
    pub stick_exponent: [f64; 2],
    pub main_thrust_max_n: f64,
    pub tail_thrust_max_n: f64,
    pub motor_tau_s: f64,
}

/// Channel indices, as in `env::blimp_channels`.
pub const RUDDER: usize = 0;
pub const ELEVATOR: usize = 1;
pub const SERVO: usize = 2;
pub const THRUST: usize = 3;

/// Flap order in every per-flap array.
pub const FLAP_NAMES: [&str; 4] = ["flap_top", "flap_bottom", "flap_left", "flap_right"];
/// Thruster order in every per-thruster array.
pub const THRUSTER_NAMES: [&str; 3] = ["prop_left", "prop_right", "tail_rotor"];

/// Where the actuators are heading for a command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Targets {
    pub flap_rad: [f64; 4],
    pub stick_rad: f64,
    /// Normalised motor speeds, [-1, 1].
    pub motor_speed: [f64; 3],
}

/// Checks a command (NaN/inf is an error) and clamps it to [-1, 1].
pub fn clamp_command(command: [f64; 4]) -> Result<[f64; 4], PhysicsError> {
    for (channel, &value) in command.iter().enumerate() {
        if !value.is_finite() {
            return Err(PhysicsError::InvalidCommand { channel, value });
        }
    }
    Ok(command.map(|c| c.clamp(-1.0, 1.0)))
}

fn speed_for(command: f64) -> f64 {
    command.signum() * command.abs().sqrt()
}

impl ActuatorParams {
    pub fn targets(&self, command: [f64; 4]) -> Targets {
        let rudder = command[RUDDER] * self.flap_max_rad;
        let elevator = -command[ELEVATOR] * self.flap_max_rad;
        let main = speed_for(command[THRUST]);
        Targets {
            flap_rad: [rudder, rudder, elevator, elevator],
            stick_rad: self.stick_angle_rad(command[SERVO]),
            motor_speed: [main, main, speed_for(command[RUDDER])],
        }
    }

    /// Stick tilt for a servo command in [-1, 1], rad (positive backward).
    pub fn stick_angle_rad(&self, epsilon: f64) -> f64 {
        let p = if epsilon < 0.0 { self.stick_exponent[0] } else { self.stick_exponent[1] };
        epsilon.signum() * epsilon.abs().powf(p) * self.stick_max_rad
    }

    pub fn thrust_n(&self, motor_speed: [f64; 3]) -> [f64; 3] {
        let t = |w: f64, max: f64| max * w * w.abs();
        [
            t(motor_speed[0], self.main_thrust_max_n),
            t(motor_speed[1], self.main_thrust_max_n),
            t(motor_speed[2], self.tail_thrust_max_n),
        ]
    }
}

/// The plugin-side actuator state: servo setpoints after the slew limit and
/// motor speeds after the lag. MuJoCo's position servos track the setpoints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActuatorState {
    pub flap_setpoint_rad: [f64; 4],
    pub stick_setpoint_rad: f64,
    pub motor_speed: [f64; 3],
}

impl ActuatorState {
    /// Settled at the targets of `command`.
    pub fn settled(params: &ActuatorParams, command: [f64; 4]) -> Self {
        let t = params.targets(command);
        ActuatorState { flap_setpoint_rad: t.flap_rad, stick_setpoint_rad: t.stick_rad, motor_speed: t.motor_speed }
    }

    /// One step of `dt_s` towards the targets.
    pub fn advance(&mut self, params: &ActuatorParams, targets: &Targets, dt_s: f64) {
        let slew = |from: f64, to: f64, max_step: f64| from + (to - from).clamp(-max_step, max_step);
        for (s, &t) in self.flap_setpoint_rad.iter_mut().zip(&targets.flap_rad) {
            *s = slew(*s, t, params.flap_rate_rad_s * dt_s);
        }
        self.stick_setpoint_rad = slew(self.stick_setpoint_rad, targets.stick_rad, params.stick_rate_rad_s * dt_s);
        // Exact first-order lag over the step for a held target.
        let k = 1.0 - (-dt_s / params.motor_tau_s).exp();
        for (w, &t) in self.motor_speed.iter_mut().zip(&targets.motor_speed) {
            *w += (t - *w) * k;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> ActuatorParams {
        ActuatorParams {
            flap_max_rad: 45f64.to_radians(),
            flap_rate_rad_s: 2.0,
            stick_max_rad: 90f64.to_radians(),
            stick_rate_rad_s: 2.0,
            stick_exponent: [1.0, 2.0],
            main_thrust_max_n: 9.3,
            tail_thrust_max_n: 0.84,
            motor_tau_s: 1.0,
        }
    }

    #[test]
    fn clamps_and_rejects_nan() {
        assert_eq!(clamp_command([2.0, -3.0, 0.5, -0.25]).unwrap(), [1.0, -1.0, 0.5, -0.25]);
        match clamp_command([0.0, 0.0, f64::NAN, 0.0]) {
            Err(PhysicsError::InvalidCommand { channel: 2, value }) => assert!(value.is_nan()),
            other => panic!("{other:?}"),
        }
        assert!(clamp_command([0.0, f64::INFINITY, 0.0, 0.0]).is_err());
    }

    #[test]
    fn steady_thrust_is_linear_in_the_command() {
        let p = params();
        for d in [-1.0, -0.5, 0.0, 0.3, 1.0] {
            let s = ActuatorState::settled(&p, [0.0, 0.0, 0.0, d]);
            let t = p.thrust_n(s.motor_speed);
            assert!((t[0] - 9.3 * d).abs() < 1e-12 && (t[1] - 9.3 * d).abs() < 1e-12);
        }
        let s = ActuatorState::settled(&p, [-0.5, 0.0, 0.0, 0.0]);
        assert!((p.thrust_n(s.motor_speed)[2] + 0.42).abs() < 1e-12);
    }

    #[test]
    fn servo_map_keeps_the_windows_meaning() {
        let p = params();
        let deg = |e: f64| p.stick_angle_rad(e).to_degrees();
        assert!((deg(-1.0) + 90.0).abs() < 1e-3 && (deg(1.0) - 90.0).abs() < 1e-3 && deg(0.0) == 0.0);
        assert!((deg(-0.5) + 45.0).abs() < 1e-3 && (deg(0.5) - 22.5).abs() < 1e-3);
        // Monotonic over the whole range.
        let mut last = f64::NEG_INFINITY;
        for k in -100..=100 {
            let a = deg(k as f64 / 100.0);
            assert!(a > last);
            last = a;
        }
    }

    #[test]
    fn servo_slew_rate_limit() {
        let p = params();
        let mut s = ActuatorState::settled(&p, [0.0; 4]);
        let target = p.targets([1.0, 0.0, 1.0, 0.0]);
        let dt = 0.02;
        // 45 deg at 2 rad/s takes 0.3927 s: 19 steps of 0.02 s are not enough, 20 are.
        for _ in 0..19 {
            s.advance(&p, &target, dt);
        }
        assert!((s.flap_setpoint_rad[0] - 19.0 * 2.0 * dt).abs() < 1e-12);
        assert!((s.stick_setpoint_rad - 19.0 * 2.0 * dt).abs() < 1e-12);
        s.advance(&p, &target, dt);
        assert_eq!(s.flap_setpoint_rad[0], target.flap_rad[0]);
        assert!(s.stick_setpoint_rad < target.stick_rad);
    }

    #[test]
    fn motor_lag_is_first_order() {
        let p = params();
        let mut s = ActuatorState::settled(&p, [0.0; 4]);
        let target = p.targets([0.0, 0.0, 0.0, 1.0]);
        for _ in 0..50 {
            s.advance(&p, &target, 0.02);
        }
        // After one time constant the speed is 1 - 1/e of the way.
        assert!((s.motor_speed[0] - (1.0 - (-1.0f64).exp())).abs() < 1e-12);
        assert_eq!(s.motor_speed[2], 0.0);
    }
}
