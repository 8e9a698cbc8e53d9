//! The PID baseline of the original code (facts §4), as [`BaseController`]s.
//!
//! u = gain (Kp e + Ki int e + Kd de/dt) + offset, integral clipped to +-1,
//! output clipped to the channel range. The original feeds scaled
//! observations; the scalings and signs used here (our decision, since the
//! original's are implicit in its observation code) are chosen so that each
//! loop is stabilising on the paper's plant models and matches the stated
//! offsets and clamps:
//! - yaw: e = -(yaw error)/pi, de/dt = yaw rate/pi (from the gyro);
//! - altitude (elevator and servo): e = -(altitude error)/100 m, i.e. the
//!   blimp's height above the waypoint on the observation's +-100 m scale;
//! - distance (thrust): e = -(planar distance)/(100 sqrt 3) m, so thrust
//!   grows from 0.4 at 21.6 m to 0.6 at 43.3 m.
//!
//! Two additions for this project's simulated blimp, both off in
//! [`PidBlimp::original`]:
//! - the same [`PlantAdaptation`] as the H-infinity controller: yaw error
//!   scaled, and the servo loop's error negated (the original's offset -1
//!   and clamp [-1, -0.5] assume, like the paper's ascend model, that
//!   eps = -1 climbs most; here -0.5 does), so the stick tilts up from
//!   horizontal as the blimp falls below the waypoint;
//! - a descend mode: the original only has the ascend window (thrust
//!   forward), and in the simulation its least-climbing setting still
//!   climbs ~0.3 m/s (forward thrust under the centre of gravity holds the
//!   nose ~12 deg up, and the elevator moves the pitch by ~1 deg at
//!   1.2 m/s), so it can never come down to a waypoint. Below zero
//!   relative altitude the servo and thrust commands are mirrored (eps ->
//!   -eps, delta -> -delta), the paper's own rule for its descend
//!   controller ("ascend and descend differ by the sign of rows 2-3"); the
//!   elevator keeps its sign, as in the paper's models.

use super::runtime::PlantAdaptation;
use crate::env::{blimp_channels, blimp_errors, turtle_actions, turtle_errors, BaseController};

/// Scale of the blimp's altitude observation, metres.
pub const ALTITUDE_SCALE_M: f64 = 100.0;
/// Scale of the blimp's distance observation, metres (100 sqrt 3).
pub const DISTANCE_SCALE_M: f64 = 173.205_080_756_887_72;
/// Blimp PID period.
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

/// The blimp PID baseline (facts §4).
#[derive(Debug, Clone)]
pub struct PidBlimp {
    pub yaw: Pid,
    pub altitude: Pid,
    pub servo: Pid,
    pub velocity: Pid,
    yaw_sign: f64,
    adaptation: PlantAdaptation,
    descend_mode: bool,
}

impl Default for PidBlimp {
    fn default() -> Self {
        Self::new()
    }
}

impl PidBlimp {
    /// The original gains with this project's adaptation and descend mode
    /// (module docs).
    pub fn new() -> Self {
        Self { adaptation: PlantAdaptation::BLIMPSIM, descend_mode: true, ..Self::original() }
    }

    /// The original code's PID exactly: ascend window only, no adaptation.
    pub fn original() -> Self {
        Self {
            yaw: Pid::new(10.0, 0.001, 0.01, 0.5, 0.0, -1.0, 1.0, PID_DT_S),
            altitude: Pid::new(6.0, 0.02, 0.0, 2.0, 0.005, -1.0, 1.0, PID_DT_S),
            servo: Pid::new(3.0, 0.01, 0.0, 2.0, -1.0, -1.0, -0.5, PID_DT_S),
            velocity: Pid::new(1.6, 0.0, 0.0, -1.0, 0.2, 0.4, 0.6, PID_DT_S),
            yaw_sign: 1.0,
            adaptation: PlantAdaptation::PAPER,
            descend_mode: false,
        }
    }

    pub fn with_adaptation(mut self, adaptation: PlantAdaptation) -> Self {
        self.adaptation = adaptation;
        self
    }

    pub fn with_descend_mode(mut self, on: bool) -> Self {
        self.descend_mode = on;
        self
    }

    /// See [`super::HinfBlimp::with_yaw_rate_per_rudder_sign`].
    pub fn with_yaw_rate_per_rudder_sign(mut self, sign: f64) -> Self {
        self.yaw_sign = if sign > 0.0 { -1.0 } else { 1.0 };
        self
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
        let pi = std::f64::consts::PI;
        let k = self.yaw_sign * self.adaptation.yaw_error_scale;
        let e_yaw = -k * errors[blimp_errors::YAW_ERROR_RAD] / pi;
        let de_yaw = k * errors[blimp_errors::YAW_RATE_RAD_S] / pi;
        let e_alt = -errors[blimp_errors::ALTITUDE_ERROR_M] / ALTITUDE_SCALE_M;
        let e_dist = -errors[blimp_errors::PLANAR_DISTANCE_M] / DISTANCE_SCALE_M;
        let mut out = vec![0.0; blimp_channels::LEN];
        out[blimp_channels::RUDDER] = self.yaw.step(e_yaw, de_yaw);
        out[blimp_channels::ELEVATOR] = self.altitude.step(e_alt, 0.0);
        let descend = self.descend_mode && errors[blimp_errors::ALTITUDE_ERROR_M] < 0.0;
        // The adaptation's servo sign belongs to the ascend window; the
        // descend mode mirrors the original loop (whose signs agree there).
        let servo_sign = if descend { 1.0 } else { self.adaptation.ascend_servo_sign };
        out[blimp_channels::SERVO] = self.servo.step(servo_sign * e_alt, 0.0);
        out[blimp_channels::THRUST] = self.velocity.step(e_dist, 0.0);
        if descend {
            out[blimp_channels::SERVO] = -out[blimp_channels::SERVO];
            out[blimp_channels::THRUST] = -out[blimp_channels::THRUST];
        }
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
        let v = (Self::GAIN * finite(errors[turtle_errors::DISTANCE_M])).clamp(Self::V_MIN_MPS, turtle_actions::V_MAX_MPS);
        let w = (Self::GAIN * finite(errors[turtle_errors::HEADING_ERROR_RAD]))
            .clamp(-turtle_actions::OMEGA_MAX_RAD_S, turtle_actions::OMEGA_MAX_RAD_S);
        vec![turtle_actions::v_to_normalised(v), turtle_actions::omega_to_normalised(w)]
    }
}
