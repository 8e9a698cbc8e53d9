//! Small local controllers and a kinematic blimp stand-in for the env tests
//! (the real base controllers and physics live in other modules).
#![allow(dead_code, clippy::needless_range_loop)]

use blimpsim::env::blimp_errors as be;
use blimpsim::env::turtle_errors as te;
use blimpsim::env::{turtle_actions, BaseController, BlimpDynamics, DynamicsError, DynamicsState, WindSpec};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// Always returns the same command; counts resets.
pub struct ConstController {
    pub command: Vec<f64>,
    pub resets: Arc<AtomicUsize>,
}

impl ConstController {
    pub fn boxed(command: &[f64]) -> (Box<dyn BaseController>, Arc<AtomicUsize>) {
        let resets = Arc::new(AtomicUsize::new(0));
        (Box::new(Self { command: command.to_vec(), resets: resets.clone() }), resets)
    }
}

impl BaseController for ConstController {
    fn name(&self) -> &str {
        "const"
    }
    fn reset(&mut self) {
        self.resets.fetch_add(1, Ordering::SeqCst);
    }
    fn command(&mut self, _errors: &[f64]) -> Vec<f64> {
        self.command.clone()
    }
}

/// Turtle proportional controller on the raw errors (distance, heading).
pub struct TurtleP {
    pub k_v: f64,
    pub k_w: f64,
}

impl BaseController for TurtleP {
    fn name(&self) -> &str {
        "turtle-p"
    }
    fn reset(&mut self) {}
    fn command(&mut self, e: &[f64]) -> Vec<f64> {
        let v = (self.k_v * e[te::DISTANCE_M]).clamp(0.5, turtle_actions::V_MAX_MPS);
        // Slow down while the goal is far off the nose.
        let v = v * e[te::HEADING_ERROR_RAD].cos().max(0.0);
        let w = (self.k_w * e[te::HEADING_ERROR_RAD])
            .clamp(-turtle_actions::OMEGA_MAX_RAD_S, turtle_actions::OMEGA_MAX_RAD_S);
        vec![turtle_actions::v_to_normalised(v), turtle_actions::omega_to_normalised(w)]
    }
}

/// Blimp pursuit controller for the kinematic stand-in.
pub struct BlimpPursuit;

impl BaseController for BlimpPursuit {
    fn name(&self) -> &str {
        "pursuit"
    }
    fn reset(&mut self) {}
    fn command(&mut self, e: &[f64]) -> Vec<f64> {
        vec![
            (2.0 * e[be::YAW_ERROR_RAD]).clamp(-1.0, 1.0),
            (0.3 * e[be::ALTITUDE_ERROR_M]).clamp(-1.0, 1.0),
            0.0,
            (e[be::PLANAR_DISTANCE_M] / 10.0).clamp(0.3, 1.0),
        ]
    }
}

/// A kinematic blimp: yaw rate 0.5 rudder rad/s, forward speed lags toward
/// 2 thrust m/s (1 s), climb rate 0.5 elevator m/s plus a buoyancy term
/// 10 (b - 1) m/s, drift with the mean wind. Optionally diverges after a
/// number of control steps.
pub struct KinematicBlimp {
    pub s: DynamicsState,
    pub speed_mps: f64,
    pub wind: [f64; 3],
    pub buoyancy: f64,
    pub diverge_after: Option<u64>,
    pub steps: u64,
    pub last_seed: u64,
}

impl KinematicBlimp {
    pub fn new() -> Self {
        Self {
            s: DynamicsState::default(),
            speed_mps: 0.0,
            wind: [0.0; 3],
            buoyancy: 1.0,
            diverge_after: None,
            steps: 0,
            last_seed: 0,
        }
    }
}

impl BlimpDynamics for KinematicBlimp {
    fn reset(&mut self, position_m: [f64; 3], yaw_rad: f64, seed: u64) -> Result<(), DynamicsError> {
        self.s = DynamicsState { position_m, yaw_rad, ..DynamicsState::default() };
        self.s.quat_wxyz = [(0.5 * yaw_rad).cos(), 0.0, 0.0, (0.5 * yaw_rad).sin()];
        self.speed_mps = 0.0;
        self.steps = 0;
        self.last_seed = seed;
        Ok(())
    }
    fn set_buoyancy(&mut self, b: f64, _rule: blimpsim::physics::BuoyancyRule) -> Result<(), DynamicsError> {
        self.buoyancy = b;
        Ok(())
    }
    fn set_wind(&mut self, wind: WindSpec) -> Result<(), DynamicsError> {
        self.wind = wind.mean_mps;
        Ok(())
    }
    fn step_control(&mut self, c: [f64; 4], dt_s: f64) -> Result<(), DynamicsError> {
        if c.iter().any(|v| !v.is_finite() || v.abs() > 1.0) {
            return Err(DynamicsError::Invalid(format!("command out of range: {c:?}")));
        }
        self.steps += 1;
        if self.diverge_after.is_some_and(|n| self.steps > n) {
            self.s.position_m = [f64::NAN; 3];
            return Err(DynamicsError::Diverged("stand-in diverged on purpose".into()));
        }
        let n = 10;
        let h = dt_s / n as f64;
        for _ in 0..n {
            let yaw_rate = 0.5 * c[0];
            self.s.yaw_rad += yaw_rate * h;
            self.speed_mps += (2.0 * c[3] - self.speed_mps) * h;
            let vz = 0.5 * c[1] + 10.0 * (self.buoyancy - 1.0);
            let v = [
                self.speed_mps * self.s.yaw_rad.cos() + self.wind[0],
                self.speed_mps * self.s.yaw_rad.sin() + self.wind[1],
                vz + self.wind[2],
            ];
            for i in 0..3 {
                self.s.position_m[i] += v[i] * h;
            }
            self.s.velocity_world_mps = v;
            self.s.angular_velocity_body_rad_s = [0.0, 0.0, yaw_rate];
        }
        self.s.time_s += dt_s;
        let y = self.s.yaw_rad;
        self.s.quat_wxyz = [(0.5 * y).cos(), 0.0, 0.0, (0.5 * y).sin()];
        Ok(())
    }
    fn state(&self) -> DynamicsState {
        self.s
    }
}
