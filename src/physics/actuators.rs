//! The paper's four command channels -> servo setpoints and motor speeds,
//! with the servo slew-rate limits, the first-order motor lag and the
//! propellers' thrust curve.
//!
//! Signs are the authors' Gazebo vehicle's, as their logged flights show
//! them (body axes x forward, y to port, z up):
//! - rudder zeta: both rudder flaps to -zeta * flap_max (positive swings the
//!   trailing edges to port) and the tail rotor (thrusting to starboard for
//!   positive zeta): positive zeta turns the nose to port, left, as in the
//!   logs (yaw rate > 0 about z up).
//! - elevator eta: both elevator flaps to +eta * flap_max (positive lifts
//!   the trailing edges): positive eta pitches the nose up and climbs in
//!   forward flight, as the original's controllers assume.
//! - servo epsilon: stick tilt sigma = stick_max * epsilon, positive tilts
//!   the thrust backward. A positive thrust pushes along (-sin sigma, 0,
//!   cos sigma): -1 straight forward, -0.5 forward and up at 45 deg, 0 up,
//!   +0.5 backward and up, +1 straight backward. The ascend window
//!   (epsilon in [-1, -0.5], delta > 0) pushes forward and up, steeper
//!   climbing more; the descend window (epsilon in [0.5, 1], delta < 0)
//!   pushes forward and down.
//! - thrust delta: both main motors. The command sets the motor speed
//!   w = sign(delta) sqrt(|delta|) (normalised), the speed follows with the
//!   motor lag, and the static thrust is T_max w |w| (k w|w| propellers,
//!   steady static thrust linear in the command). In flight the thrust falls
//!   with the axial inflow u (a linear C_T(J) curve): T = T_max (w^2 - |w|
//!   u / V0), never below zero, where V0 is the inflow at which a propeller
//!   at full speed stops thrusting; reversed, a propeller gives
//!   `prop_reverse_ratio` of that (its blades work backwards). The tail rotor
//!   follows zeta the same way, without the inflow term (its inflow, the
//!   tail's sideways speed, stays small).

use super::PhysicsError;

/// Actuator limits and time constants (from the MJCF numerics).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActuatorParams {
    pub flap_max_rad: f64,
    pub flap_rate_rad_s: f64,
    pub stick_max_rad: f64,
    pub stick_rate_rad_s: f64,
    /// Static thrust of one main propeller at full speed, N.
    pub main_thrust_max_n: f64,
    pub tail_thrust_max_n: f64,
    /// Axial inflow at which a main propeller at full speed gives no
    /// thrust (linear C_T(J)), m/s.
    pub prop_zero_thrust_inflow_mps: f64,
    /// Reverse over forward thrust at the same speed and inflow.
    pub prop_reverse_ratio: f64,
    pub motor_tau_s: f64,
    /// How a command sets the normalised motor speed.
    pub speed_law: SpeedLaw,
}

/// Motor speed target of a thrust or rudder command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpeedLaw {
    /// w = sign(c) sqrt(|c|): the static thrust is linear in the command.
    SqrtCommand,
    /// w = c (the authors' gcs_blimp.py: 50 delta rad/s, 15 zeta rad/s):
    /// the static thrust grows as c |c|.
    LinearCommand,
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

impl SpeedLaw {
    fn speed_for(self, command: f64) -> f64 {
        match self {
            SpeedLaw::SqrtCommand => command.signum() * command.abs().sqrt(),
            SpeedLaw::LinearCommand => command,
        }
    }
}

impl ActuatorParams {
    pub fn targets(&self, command: [f64; 4]) -> Targets {
        let rudder = -command[RUDDER] * self.flap_max_rad;
        let elevator = command[ELEVATOR] * self.flap_max_rad;
        let main = self.speed_law.speed_for(command[THRUST]);
        Targets {
            flap_rad: [rudder, rudder, elevator, elevator],
            stick_rad: self.stick_angle_rad(command[SERVO]),
            motor_speed: [main, main, self.speed_law.speed_for(command[RUDDER])],
        }
    }

    /// Stick tilt for a servo command in [-1, 1], rad (positive backward).
    pub fn stick_angle_rad(&self, epsilon: f64) -> f64 {
        epsilon * self.stick_max_rad
    }

    /// Thrust of a main propeller at normalised speed `w`, N, signed along
    /// its site's z axis; `inflow_mps` is the air's speed through the disc
    /// along the direction the propeller pushes (the vehicle's airspeed
    /// component along +z for w > 0, along -z for w < 0).
    pub fn main_thrust_n(&self, w: f64, inflow_mps: f64) -> f64 {
        let ratio = if w < 0.0 { self.prop_reverse_ratio } else { 1.0 };
        // Flow from behind does not add thrust beyond the static value.
        let lapse = w.abs() * inflow_mps.max(0.0) / self.prop_zero_thrust_inflow_mps;
        w.signum() * ratio * self.main_thrust_max_n * (w * w - lapse).max(0.0)
    }

    pub fn tail_thrust_n(&self, w: f64) -> f64 {
        self.tail_thrust_max_n * w * w.abs()
    }

    /// Static thrusts [left main, right main, tail] at zero inflow, N.
    pub fn static_thrust_n(&self, motor_speed: [f64; 3]) -> [f64; 3] {
        [
            self.main_thrust_n(motor_speed[0], 0.0),
            self.main_thrust_n(motor_speed[1], 0.0),
            self.tail_thrust_n(motor_speed[2]),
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
            main_thrust_max_n: 9.3,
            tail_thrust_max_n: 0.84,
            prop_zero_thrust_inflow_mps: 6.0,
            prop_reverse_ratio: 0.6,
            motor_tau_s: 1.0,
            speed_law: SpeedLaw::SqrtCommand,
        }
    }

    /// The authors' motors: thrust 9.28 delta |delta| N per main motor,
    /// reversible at full strength, no inflow lapse; tail 0.835 zeta |zeta|.
    #[test]
    fn gazebo_motor_law_is_quadratic_in_the_command() {
        let p = ActuatorParams {
            main_thrust_max_n: 9.27946768,
            tail_thrust_max_n: 0.83515209,
            prop_zero_thrust_inflow_mps: f64::INFINITY,
            prop_reverse_ratio: 1.0,
            speed_law: SpeedLaw::LinearCommand,
            ..params()
        };
        for d in [-1.0, -0.4, 0.0, 0.4, 1.0] {
            let s = ActuatorState::settled(&p, [0.7, 0.0, 0.0, d]);
            let t = p.static_thrust_n(s.motor_speed);
            // gv 3.2: +-0.4 gives +-2.97 N for both motors together.
            assert!((t[0] - 9.27946768 * d * f64::abs(d)).abs() < 1e-12, "{d}: {t:?}");
            assert!((p.main_thrust_n(s.motor_speed[0], 3.0) - t[0]).abs() < 1e-12);
            assert!((t[2] - 0.83515209 * 0.49).abs() < 1e-12);
        }
        assert!((2.0 * p.main_thrust_n(0.4, 0.0) - 2.969).abs() < 1e-3);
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
    fn static_thrust_is_linear_in_the_command_and_weaker_reversed() {
        let p = params();
        for d in [-1.0, -0.5, 0.0, 0.3, 1.0] {
            let s = ActuatorState::settled(&p, [0.0, 0.0, 0.0, d]);
            let t = p.static_thrust_n(s.motor_speed);
            let expected = if d < 0.0 { 0.6 * 9.3 * d } else { 9.3 * d };
            assert!((t[0] - expected).abs() < 1e-12 && (t[1] - expected).abs() < 1e-12, "{d}: {t:?}");
        }
        let s = ActuatorState::settled(&p, [-0.5, 0.0, 0.0, 0.0]);
        assert!((p.static_thrust_n(s.motor_speed)[2] + 0.42).abs() < 1e-12);
    }

    /// Linear C_T(J): at full speed the thrust falls linearly to zero at the
    /// zero-thrust inflow; at speed w the zero moves to w V0.
    #[test]
    fn thrust_falls_linearly_with_inflow() {
        let p = params();
        assert!((p.main_thrust_n(1.0, 3.0) - 9.3 * 0.5).abs() < 1e-12);
        assert_eq!(p.main_thrust_n(1.0, 6.0), 0.0);
        assert_eq!(p.main_thrust_n(1.0, 9.0), 0.0);
        let w = 0.4f64.sqrt();
        assert!((p.main_thrust_n(w, 0.5 * w * 6.0) - 9.3 * 0.4 * 0.5).abs() < 1e-12);
        // Reversed: same law on the inflow along the reversed direction.
        assert!((p.main_thrust_n(-1.0, 3.0) + 0.6 * 9.3 * 0.5).abs() < 1e-12);
        // Flow from behind adds nothing.
        assert_eq!(p.main_thrust_n(1.0, -2.0), 9.3);
    }

    #[test]
    fn servo_map_keeps_the_windows_meaning() {
        let p = params();
        let deg = |e: f64| p.stick_angle_rad(e).to_degrees();
        assert!((deg(-1.0) + 90.0).abs() < 1e-3 && (deg(1.0) - 90.0).abs() < 1e-3 && deg(0.0) == 0.0);
        assert!((deg(-0.5) + 45.0).abs() < 1e-3 && (deg(0.5) - 45.0).abs() < 1e-3);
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
        // Rudder -1: the rudder flaps swing to +45 deg.
        let target = p.targets([-1.0, 0.0, 1.0, 0.0]);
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
