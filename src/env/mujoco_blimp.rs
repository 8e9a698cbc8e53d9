//! The MuJoCo blimp of `crate::physics` as the dynamics of [`BlimpNav`](super::blimp::BlimpNav).

use super::blimp::{BlimpDynamics, DynamicsError, DynamicsState, WindSpec};
use crate::physics::{Blimp, PhysicsError, WindConfig};

fn to_dynamics_error(e: PhysicsError) -> DynamicsError {
    match e {
        PhysicsError::Diverged { .. } => DynamicsError::Diverged(e.to_string()),
        other => DynamicsError::Simulation(Box::new(other)),
    }
}

impl BlimpDynamics for Blimp {
    /// The task's positions are the vehicle's measured ones: a model with
    /// a `position_sensor` site starts with that point (level, heading
    /// `yaw_rad`) at `position_m`, and reports it.
    fn reset(&mut self, position_m: [f64; 3], yaw_rad: f64, seed: u64) -> Result<(), DynamicsError> {
        let centre = match self.position_sensor_offset_m() {
            None => position_m,
            Some(r) => {
                let (c, s) = (yaw_rad.cos(), yaw_rad.sin());
                [position_m[0] - (c * r[0] - s * r[1]), position_m[1] - (s * r[0] + c * r[1]), position_m[2] - r[2]]
            }
        };
        Blimp::reset(self, centre, yaw_rad, seed).map_err(to_dynamics_error)
    }

    fn set_buoyancy(&mut self, b: f64, rule: crate::physics::BuoyancyRule) -> Result<(), DynamicsError> {
        Blimp::set_buoyancy(self, b, rule).map_err(to_dynamics_error)
    }

    fn set_wind(&mut self, wind: WindSpec) -> Result<(), DynamicsError> {
        Blimp::set_wind(
            self,
            WindConfig {
                mean_mps: wind.mean_mps,
                turbulence: wind.turbulence,
                turbulence_w20_mps: None,
                seed: wind.seed,
            },
        )
        .map_err(to_dynamics_error)
    }

    fn step_control(&mut self, commands: [f64; 4], dt_s: f64) -> Result<(), DynamicsError> {
        Blimp::step_control(self, commands, dt_s).map_err(to_dynamics_error)
    }

    fn state(&self) -> DynamicsState {
        let s = Blimp::state(self);
        DynamicsState {
            time_s: s.time_s,
            position_m: s.sensor_position_m,
            quat_wxyz: s.quat_wxyz,
            roll_rad: s.roll_rad,
            pitch_rad: s.pitch_rad,
            yaw_rad: s.yaw_rad,
            velocity_world_mps: s.sensor_velocity_world_mps,
            angular_velocity_body_rad_s: s.angular_velocity_body_rad_s,
            servo_angles: Some(crate::env::api::ServoAngles {
                flap_angles_rad: s.flap_angles_rad,
                stick_angle_rad: s.stick_angle_rad,
            }),
        }
    }
}
