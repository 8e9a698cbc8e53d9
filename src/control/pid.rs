//! The PID baseline of the original code, as [`BaseController`]s.
//!
//! u = gain (Kp e + Ki int e + Kd de/dt) + offset, integral clipped to +-1,
//! output clipped to the channel range, dt 0.1 s. Like the original, the
//! blimp PID reads the scaled, noisy observation (a fresh N(0, 0.02) draw on
//! s_z, s_l, s_theta, separate from the agent's):
//! - yaw: e = s_theta (bearing minus heading over pi), de/dt = the gyro z
//!   rate in deg/s, NED (the original reads uav_pose.angVelocity, which the
//!   LibrePilot bridge fills with its GyroState in deg/s);
//! - elevator and servo: e = s_z (goal minus blimp altitude over 100 m);
//! - thrust: e = -(s_l + 1) = -2 d3D / (100 sqrt 3), so
//!   delta = 0.2 + 0.01848 d3D, 0.4 at 10.8 m and saturating at 0.6 beyond
//!   21.7 m.
//!
//! It has no descend mode: below the waypoint it keeps thrusting forward in
//! the ascend window and comes down on the elevator alone.

use crate::env::{blimp_channels, blimp_errors, turtle_actions, turtle_errors, BaseController};

/// Blimp PID period, s.
pub const PID_DT_S: f64 = 0.1;

/// One PID channel.
#[derive(Debug, Clone, PartialEq)]
pub struct Pid {
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
    pub gain: f64,
    pub offset: f64,
    pub lo: f64,
    pub hi: f64,
    pub dt_s: f64,
    integral: f64,
}

impl Pid {
    #[allow(clippy::too_many_arguments)]
    pub fn new(kp: f64, ki: f64, kd: f64, gain: f64, offset: f64, lo: f64, hi: f64, dt_s: f64) -> Self {
        Self { kp, ki, kd, gain, offset, lo, hi, dt_s, integral: 0.0 }
    }
    pub fn reset(&mut self) {
        self.integral = 0.0;
    }
    pub fn integral(&self) -> f64 {
        self.integral
    }
    /// `e` the error, `de` its rate. Non-finite inputs leave the integral
    /// untouched and are treated as zero.
    pub fn step(&mut self, e: f64, de: f64) -> f64 {
        let e = if e.is_finite() { e } else { 0.0 };
        let de = if de.is_finite() { de } else { 0.0 };
        self.integral = (self.integral + e * self.dt_s).clamp(-1.0, 1.0);
        (self.gain * (self.kp * e + self.ki * self.integral + self.kd * de) + self.offset).clamp(self.lo, self.hi)
    }
}

/// The blimp PID baseline: the original's gains, offsets and clamps.
#[derive(Debug, Clone)]
pub struct PidBlimp {
    pub yaw: Pid,
    pub altitude: Pid,
    pub servo: Pid,
    pub velocity: Pid,
}

impl Default for PidBlimp {
    fn default() -> Self {
        Self::new()
    }
}

impl PidBlimp {
    pub fn new() -> Self {
        Self {
            yaw: Pid::new(10.0, 0.001, 0.01, 0.5, 0.0, -1.0, 1.0, PID_DT_S),
            altitude: Pid::new(6.0, 0.02, 0.0, 2.0, 0.005, -1.0, 1.0, PID_DT_S),
            servo: Pid::new(3.0, 0.01, 0.0, 2.0, -1.0, -1.0, -0.5, PID_DT_S),
            velocity: Pid::new(1.6, 0.0, 0.0, -1.0, 0.2, 0.4, 0.6, PID_DT_S),
        }
    }
}

impl BaseController for PidBlimp {
    fn name(&self) -> &str {
        "pid"
    }
    fn reset(&mut self) {
        self.yaw.reset();
        self.altitude.reset();
        self.servo.reset();
        self.velocity.reset();
    }
    fn command(&mut self, errors: &[f64]) -> Vec<f64> {
        assert!(errors.len() >= blimp_errors::LEN, "blimp error vector needs {} entries", blimp_errors::LEN);
        let s_z = errors[blimp_errors::OBS_ALTITUDE];
        let s_l = errors[blimp_errors::OBS_DISTANCE];
        let s_theta = errors[blimp_errors::OBS_YAW];
        let mut out = vec![0.0; blimp_channels::LEN];
        // The original's derivative is uav_pose.angVelocity.z, which the
        // LibrePilot bridge fills with GyroState in deg/s (its odometry
        // message converts the same value with pi/180).
        let yaw_rate_ned_deg_s = -errors[blimp_errors::YAW_RATE_RAD_S].to_degrees();
        out[blimp_channels::RUDDER] = self.yaw.step(s_theta, yaw_rate_ned_deg_s);
        out[blimp_channels::ELEVATOR] = self.altitude.step(s_z, 0.0);
        out[blimp_channels::SERVO] = self.servo.step(s_z, 0.0);
        out[blimp_channels::THRUST] = self.velocity.step(-(s_l + 1.0), 0.0);
        out.iter_mut().for_each(|v| *v = v.clamp(-1.0, 1.0));
        out
    }
}

/// The turtle PID baseline: v = 8 d clipped to [1, 10] m/s, omega = 8 heading
/// error clipped to [-20, 20] rad/s; outputs normalised.
#[derive(Debug, Clone, Default)]
pub struct PidTurtle;

impl PidTurtle {
    pub const GAIN: f64 = 8.0;
    pub const V_MIN_MPS: f64 = 1.0;
}

impl BaseController for PidTurtle {
    fn name(&self) -> &str {
        "pid"
    }
    fn reset(&mut self) {}
    fn command(&mut self, errors: &[f64]) -> Vec<f64> {
        assert!(errors.len() >= turtle_errors::LEN, "turtle error vector needs {} entries", turtle_errors::LEN);
        let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
        let v =
            (Self::GAIN * finite(errors[turtle_errors::DISTANCE_M])).clamp(Self::V_MIN_MPS, turtle_actions::V_MAX_MPS);
        let w = (Self::GAIN * finite(errors[turtle_errors::HEADING_ERROR_RAD]))
            .clamp(-turtle_actions::OMEGA_MAX_RAD_S, turtle_actions::OMEGA_MAX_RAD_S);
        vec![turtle_actions::v_to_normalised(v), turtle_actions::omega_to_normalised(w)]
    }
}
