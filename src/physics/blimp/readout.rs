//! Readout: the state snapshot and read-only views of the model, the
//! parameters and the last step's terms.

use super::{euler_zyx, norm3, Blimp, BlimpState};
use crate::mujoco::{Data, Model};
use crate::physics::actuators::ActuatorState;
use crate::physics::added_mass::{cross, sub, AddedMassTerms};
use crate::physics::frames::BodyToWorld;
use crate::physics::gazebo;
use crate::physics::lamb::AddedMass;
use crate::physics::params::{BlimpParams, BuoyancyParams};
use crate::physics::BuoyancyRule;
use std::sync::Arc;

impl Blimp {
    pub fn state(&self) -> BlimpState {
        let qpos = self.data.qpos();
        let qvel = self.data.qvel();
        let q = [qpos[3], qpos[4], qpos[5], qpos[6]];
        let rot = BodyToWorld::from_quat_wxyz(q);
        let v = [qvel[0], qvel[1], qvel[2]];
        let air = rot.to_body(sub(v, self.wind_world));
        let (roll, pitch, yaw) = euler_zyx(q);
        let sq = &self.ids.servo_qpos;
        let w = [qvel[3], qvel[4], qvel[5]];
        let (sensor_position_m, sensor_velocity_world_mps) = match self.position_sensor_offset_m() {
            None => ([qpos[0], qpos[1], qpos[2]], v),
            Some(r) => {
                let (p, dv) = (rot.to_world(r), rot.to_world(cross(w, r)));
                ([qpos[0] + p[0], qpos[1] + p[1], qpos[2] + p[2]], [v[0] + dv[0], v[1] + dv[1], v[2] + dv[2]])
            }
        };
        BlimpState {
            time_s: self.data.time_s(),
            position_m: [qpos[0], qpos[1], qpos[2]],
            sensor_position_m,
            sensor_velocity_world_mps,
            quat_wxyz: q,
            roll_rad: roll,
            pitch_rad: pitch,
            yaw_rad: yaw,
            velocity_world_mps: v,
            angular_velocity_body_rad_s: [qvel[3], qvel[4], qvel[5]],
            airspeed_body_mps: air,
            wind_world_mps: self.wind_world,
            flap_angles_rad: [qpos[sq[0]], qpos[sq[1]], qpos[sq[2]], qpos[sq[3]]],
            stick_angle_rad: qpos[sq[4]],
            thrusts_n: self.thrusts_n,
            command: self.command,
        }
    }

    /// The model's `position_sensor` site in the hull frame (from the
    /// envelope centre, body axes), m; `None` without one.
    pub fn position_sensor_offset_m(&self) -> Option<[f64; 3]> {
        self.ids.position_sensor_site.map(|s| self.model.site_pos(s))
    }

    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    /// The MuJoCo state, read-only (for renderers and loggers).
    pub fn data(&self) -> &Data {
        &self.data
    }

    pub fn params(&self) -> &BlimpParams {
        &self.params
    }

    pub fn added_mass(&self) -> &AddedMass {
        &self.solver.added_mass
    }

    /// Added-mass terms of the last physics step.
    pub fn last_added_mass(&self) -> &AddedMassTerms {
        &self.last_added_mass
    }

    /// Total weight of the model, m g, N.
    pub fn weight_n(&self) -> f64 {
        let g = self.model.gravity();
        self.model.total_mass_kg() * norm3(g)
    }

    /// Net lift at the current buoyancy level and altitude, N (world up).
    pub fn lift_n(&self) -> f64 {
        let b = self.buoyancy_level;
        match (&self.params.buoyancy, self.buoyancy_rule) {
            (BuoyancyParams::Lift { lift_n }, BuoyancyRule::LiftRatio) => b * lift_n,
            (BuoyancyParams::Lift { lift_n }, BuoyancyRule::AuthorsTest) => {
                lift_n * (1.0 + gazebo::authors_test_net_fraction(b))
            }
            (BuoyancyParams::GazeboDynamicvolume { .. }, BuoyancyRule::LiftRatio) => b * self.weight_n(),
            (
                BuoyancyParams::GazeboDynamicvolume { helium_mass_kg, reference_altitude_m },
                BuoyancyRule::AuthorsTest,
            ) => {
                let z = match self.ids.base_link_site {
                    Some(s) => self.data.site_xpos(s)[2],
                    None => self.data.qpos()[2],
                };
                gazebo::dynamicvolume_lift_n(z, gazebo::helium_mass_kg(*helium_mass_kg, b), *reference_altitude_m)
            }
        }
    }

    /// Each finliftdrag instance's name and what it computed in the last
    /// force stage (gazebo aerodynamics only; empty otherwise).
    pub fn liftdrag_forces(&self) -> Vec<(&'static str, gazebo::LiftDragForce)> {
        self.ids.liftdrag.iter().zip(&self.liftdrag_out).map(|(item, f)| (item.name, *f)).collect()
    }

    /// The appendage drag items of the model.
    pub fn drag_items(&self) -> &[crate::physics::params::DragItem] {
        &self.ids.drag_items
    }

    /// Axial inflow of the main propellers in the last step, m/s.
    pub fn propeller_inflow_mps(&self) -> [f64; 2] {
        self.inflow_mps
    }

    /// Gust acceleration the vehicle feels (filtered), world frame, m/s^2.
    pub fn gust_accel_world_mps2(&self) -> [f64; 3] {
        self.gust_accel_world
    }

    pub fn timestep_s(&self) -> f64 {
        self.model.timestep_s()
    }

    pub fn actuator_state(&self) -> &ActuatorState {
        &self.actuators
    }

    /// Centre of gravity of the whole vehicle, world frame, m.
    pub fn centre_of_gravity_m(&self) -> [f64; 3] {
        let s = self.data.subtree_com_all();
        let h = self.ids.hull_body;
        [s[3 * h], s[3 * h + 1], s[3 * h + 2]]
    }
}
