//! `Blimp`: the MuJoCo model plus the plugin pipeline, one physics step at a
//! time:
//!
//! 1. `step1` (MuJoCo): kinematics and velocities at time t.
//! 2. actuators: slew-limited servo setpoints -> ctrl, motor lag -> thrust.
//! 3. wind: mean + Dryden gust (world frame), the gust low-passed over the
//!    vehicle's length (gust penetration), and its acceleration.
//! 4. forces -> qfrc_applied: buoyancy at the centre of buoyancy; hull axial
//!    drag and viscous cross-flow along the axis; appendage drag; fin/flap
//!    lift and drag at their sites from the velocity relative to the air;
//!    the gust's inertial force (Froude-Krylov plus the added mass of the
//!    accelerating air); thrust along the thruster sites' z axes, falling
//!    with the propellers' inflow.
//! 5. `fwd_actuation` (MuJoCo): the servo forces.
//! 6. added mass: the exact solve (added_mass.rs) -> qfrc_applied.
//! 7. `step2` (MuJoCo): integrates exactly that acceleration.
//!
//! Here: construction, reset and the step pipeline; the wind stage in
//! `wind.rs`, the force stage in `forces.rs`, the state snapshot and
//! read-only views in `readout.rs`.

mod forces;
mod readout;
mod wind;

use wind::check_wind;

use super::actuators::{clamp_command, ActuatorState, Targets};
use super::added_mass::{AddedMassSolver, AddedMassTerms};
use super::dryden::{Dryden, DrydenParams};
use super::frames::BodyToWorld;
use super::gazebo::LiftDragForce;
use super::lamb::{spheroid_volume_m3, AddedMass};
use super::params::{check_solver_preconditions, BlimpParams, PartIds};
use super::terms::{MotorForm, ServoForm};
use super::{BlimpConfig, BuoyancyRule, PhysicsError, WindConfig};
use crate::mujoco::{Data, Model};
use serde::Serialize;
use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::Arc;

/// Beyond these the state is treated as diverged (the blimp does 2 m/s).
const MAX_SPEED_MPS: f64 = 200.0;
const MAX_RATE_RAD_S: f64 = 100.0;

/// A snapshot of the blimp. World frame: x forward/east, y north/port, z up.
/// Body frame: x to the nose, y to port, z up.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BlimpState {
    pub time_s: f64,
    /// Envelope centre (= centre of buoyancy), m.
    pub position_m: [f64; 3],
    /// Where the vehicle's navigation measures its position (the model's
    /// `position_sensor` site; without one, the envelope centre), m.
    pub sensor_position_m: [f64; 3],
    /// The velocity of that point, m/s.
    pub sensor_velocity_world_mps: [f64; 3],
    /// Body -> world rotation, w x y z.
    pub quat_wxyz: [f64; 4],
    /// Z-Y-X Tait-Bryan angles: roll right-hand about the body x axis
    /// (positive = starboard side down), pitch positive = nose up (elevation
    /// of the body x axis), yaw about world z, counter-clockwise from +x
    /// seen from above (positive = nose to port).
    pub roll_rad: f64,
    pub pitch_rad: f64,
    pub yaw_rad: f64,
    /// Velocity of the envelope centre, m/s.
    pub velocity_world_mps: [f64; 3],
    /// Angular velocity in body axes, rad/s.
    pub angular_velocity_body_rad_s: [f64; 3],
    /// Velocity of the envelope centre relative to the air, body axes, m/s
    /// ([0] is the forward airspeed).
    pub airspeed_body_mps: [f64; 3],
    /// Air velocity (mean + gust) at the envelope centre, m/s.
    pub wind_world_mps: [f64; 3],
    /// Measured flap angles [top, bottom, left, right], rad (rudder flaps:
    /// positive trailing edge to starboard; elevator flaps: positive
    /// trailing edge up).
    pub flap_angles_rad: [f64; 4],
    /// Measured stick tilt, rad, positive = thrust tilted backward (0 = up).
    pub stick_angle_rad: f64,
    /// Thrust of the last physics step [left main, right main, tail rotor],
    /// N (signed; the mains after the inflow lapse).
    pub thrusts_n: [f64; 3],
    /// The command being held [zeta, eta, epsilon, delta], clamped.
    pub command: [f64; 4],
}

/// The simulated blimp.
#[derive(Clone)]
pub struct Blimp {
    model: Arc<Model>,
    data: Data,
    params: BlimpParams,
    ids: PartIds,
    solver: AddedMassSolver,
    buoyancy_level: f64,
    buoyancy_rule: BuoyancyRule,
    wind: WindConfig,
    command: [f64; 4],
    /// The command the actuators act on: `command` once the model's
    /// actuator latency has passed; the commands still on their way, with
    /// the physics step at which each arrives.
    applied_command: [f64; 4],
    in_flight: VecDeque<(u64, [f64; 4])>,
    actuators: ActuatorState,
    dryden: Dryden,
    /// Unit-variance gust samples bracketing the current time: (t0, n0), (t1, n1).
    gust_samples: [(f64, [f64; 3]); 2],
    reset_seed: u64,
    /// Gust low-passed over the vehicle's length (world frame) and its rate.
    gust_filtered_world: [f64; 3],
    gust_accel_world: [f64; 3],
    /// Mass of the displaced air, rho V, kg (Froude-Krylov).
    displaced_air_kg: f64,
    wind_world: [f64; 3],
    thrusts_n: [f64; 3],
    /// Motor speeds the force stage turns into thrust: this step's (the
    /// physical motors) or the previous step's (rotors' motor model reads
    /// the joint velocity before it filters the command).
    thrust_speed: [f64; 3],
    /// What each finliftdrag instance computed in the last force stage
    /// (gazebo aerodynamics; `PartIds::liftdrag` order).
    liftdrag_out: [LiftDragForce; 10],
    /// Axial inflow of the two main propellers in the last step, m/s.
    inflow_mps: [f64; 2],
    /// (time, reason) of a divergence, repeated until the next reset.
    diverged: Option<(f64, String)>,
    last_added_mass: AddedMassTerms,
}

impl std::fmt::Debug for Blimp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Blimp")
            .field("model", &self.model)
            .field("time_s", &self.data.time_s())
            .field("buoyancy_level", &self.buoyancy_level)
            .field("wind", &self.wind)
            .finish()
    }
}

/// The bundled model: `models/blimp.xml` under CARGO_MANIFEST_DIR, else
/// under the working directory.
pub fn default_model_path() -> PathBuf {
    let built = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/blimp.xml");
    if built.is_file() {
        built
    } else {
        PathBuf::from("models/blimp.xml")
    }
}

fn check_buoyancy(b: f64) -> Result<(), PhysicsError> {
    if !(b.is_finite() && b > 0.0 && b <= 2.0) {
        return Err(PhysicsError::InvalidConfig(format!("buoyancy_level must be in (0, 2], got {b}")));
    }
    Ok(())
}

impl Blimp {
    /// Builds a blimp on a loaded model, checking that the model has every
    /// part and coefficient the plugin needs and that the config is sane.
    /// It starts as after `reset([0, 0, 100], 0, 0)`.
    pub fn new(model: Arc<Model>, config: &BlimpConfig) -> Result<Blimp, PhysicsError> {
        check_buoyancy(config.buoyancy_level)?;
        check_wind(&config.wind)?;
        let model = match config.physics_dt_s {
            None => model,
            Some(dt) => {
                if !(dt.is_finite() && dt > 0.0 && dt <= 0.05) {
                    return Err(PhysicsError::InvalidConfig(format!("physics_dt_s must be in (0, 0.05] s, got {dt}")));
                }
                Arc::new(model.with_timestep(dt)?)
            }
        };
        let dt = model.timestep_s();
        if !(dt > 0.0 && dt <= 0.05) {
            return Err(PhysicsError::InvalidModel(format!("option timestep must be in (0, 0.05] s, is {dt}")));
        }
        check_solver_preconditions(&model)?;
        let params = BlimpParams::from_model(&model)?;
        let ids = PartIds::from_model(&model, &params.terms)?;
        let [a_m, b_m] = params.hull_semi_axes_m;
        let added = AddedMass::spheroid(a_m, b_m, params.density_kg_m3)?;
        let solver = AddedMassSolver::new(added, model.nv());
        let displaced_air_kg = params.density_kg_m3 * spheroid_volume_m3(a_m, b_m);
        let data = Data::new(Arc::clone(&model))?;
        let actuators = ActuatorState::settled(&params.actuators, [0.0; 4]);
        let dryden = Dryden::new(
            DrydenParams::low_altitude(100.0, 0.0, params.dryden_min_airspeed_mps, params.dryden_altitude_range_m),
            params.dryden_sample_s,
            0,
        );
        let mut blimp = Blimp {
            model,
            data,
            params,
            ids,
            solver,
            buoyancy_level: config.buoyancy_level,
            buoyancy_rule: config.buoyancy_rule,
            wind: config.wind.clone(),
            command: [0.0; 4],
            applied_command: [0.0; 4],
            in_flight: VecDeque::new(),
            actuators,
            dryden,
            gust_samples: [(0.0, [0.0; 3]); 2],
            reset_seed: 0,
            gust_filtered_world: [0.0; 3],
            gust_accel_world: [0.0; 3],
            displaced_air_kg,
            wind_world: [0.0; 3],
            thrusts_n: [0.0; 3],
            thrust_speed: [0.0; 3],
            liftdrag_out: [LiftDragForce::default(); 10],
            inflow_mps: [0.0; 2],
            diverged: None,
            last_added_mass: AddedMassTerms::default(),
        };
        blimp.reset([0.0, 0.0, 100.0], 0.0, 0)?;
        Ok(blimp)
    }

    /// The bundled `models/blimp.xml` with the nominal configuration.
    pub fn load_default() -> Result<Blimp, PhysicsError> {
        let model = Model::from_xml_path(default_model_path())?;
        Blimp::new(Arc::new(model), &BlimpConfig::default())
    }

    /// At rest at `position_m` (envelope centre) heading `yaw_rad`, level,
    /// actuators settled at the neutral command [0, 0, 0, 0] (flaps 0, stick
    /// up, motors stopped), time 0, turbulence restarted from `seed` (mixed
    /// with the wind's seed) with the Dryden scale lengths of this altitude.
    pub fn reset(&mut self, position_m: [f64; 3], yaw_rad: f64, seed: u64) -> Result<(), PhysicsError> {
        self.reset_with_command(position_m, yaw_rad, seed, [0.0; 4])
    }

    /// Like [`Blimp::reset`] with the servos and motors already settled at
    /// the targets of `command` (e.g. the ascend trim [0, 0, -1, 0.5]).
    pub fn reset_with_command(
        &mut self,
        position_m: [f64; 3],
        yaw_rad: f64,
        seed: u64,
        command: [f64; 4],
    ) -> Result<(), PhysicsError> {
        if position_m.iter().chain([&yaw_rad]).any(|x| !x.is_finite()) {
            return Err(PhysicsError::InvalidConfig(format!(
                "reset needs a finite position and yaw, got {position_m:?}, {yaw_rad}"
            )));
        }
        let command = clamp_command(command)?;
        self.data.reset();
        self.diverged = None;
        self.command = command;
        self.applied_command = command;
        self.in_flight.clear();
        self.actuators = ActuatorState::settled(&self.params.actuators, command);
        {
            let qpos = self.data.qpos_mut();
            qpos[..3].copy_from_slice(&position_m);
            qpos[3..7].copy_from_slice(&[(yaw_rad / 2.0).cos(), 0.0, 0.0, (yaw_rad / 2.0).sin()]);
        }
        self.write_servo_setpoints(true);
        self.reset_seed = seed;
        // The gusts' time scale uses the airspeed: start it from the mean
        // wind alone, whatever the previous episode left behind.
        self.wind_world = self.wind.mean_mps;
        self.restart_turbulence();
        self.data.forward()?;
        self.start_gust_filter();
        self.thrusts_n = self.params.actuators.static_thrust_n(self.actuators.motor_speed);
        self.thrust_speed = self.actuators.motor_speed;
        self.last_added_mass = AddedMassTerms::default();
        Ok(())
    }

    /// Sets the buoyancy level, read by the rule the blimp was built with
    /// (0.93 heavy, 1.00 nominal, 1.07 light).
    pub fn set_buoyancy_level(&mut self, b: f64) -> Result<(), PhysicsError> {
        check_buoyancy(b)?;
        self.buoyancy_level = b;
        Ok(())
    }

    /// Sets the buoyancy level and what it means.
    pub fn set_buoyancy(&mut self, b: f64, rule: BuoyancyRule) -> Result<(), PhysicsError> {
        self.set_buoyancy_level(b)?;
        self.buoyancy_rule = rule;
        Ok(())
    }

    pub fn buoyancy_level(&self) -> f64 {
        self.buoyancy_level
    }

    pub fn buoyancy_rule(&self) -> BuoyancyRule {
        self.buoyancy_rule
    }

    /// Holds the 4 commands [rudder zeta, elevator eta, servo epsilon,
    /// thrust delta] (each clamped to [-1, 1]; NaN/inf is an error) for
    /// `duration_s` of physics steps; `duration_s` must be a whole number
    /// of physics steps (0.1 s at 10 Hz is). With the model's
    /// `actuator_latency_s` the actuators take each command up that much
    /// later, at a physics step (the previous commands act until then).
    pub fn step_control(&mut self, command: [f64; 4], duration_s: f64) -> Result<(), PhysicsError> {
        let command = clamp_command(command)?;
        let dt = self.model.timestep_s();
        let n = (duration_s / dt).round();
        if !(duration_s.is_finite() && n >= 1.0 && (n * dt - duration_s).abs() <= 1e-9 * duration_s.max(1.0)) {
            return Err(PhysicsError::InvalidDuration { duration_s, dt_s: dt });
        }
        self.command = command;
        // Without a latency the command arrives at step 0 of this call,
        // the same path as a delayed one, so both plants share one loop.
        let lag_steps = (self.params.actuator_latency_s / dt).round() as u64;
        let now = (self.data.time_s() / dt).round() as u64;
        self.in_flight.push_back((now + lag_steps, command));
        let mut targets = self.params.actuators.targets(self.applied_command);
        for k in 0..n as u64 {
            while let Some(&(at, c)) = self.in_flight.front() {
                if at > now + k {
                    break;
                }
                self.applied_command = c;
                targets = self.params.actuators.targets(c);
                self.in_flight.pop_front();
            }
            self.physics_step(&targets)?;
        }
        Ok(())
    }

    /// One physics step holding `targets`; errors leave the blimp diverged
    /// until the next reset.
    pub fn physics_step(&mut self, targets: &Targets) -> Result<(), PhysicsError> {
        if let Some((time_s, reason)) = &self.diverged {
            return Err(PhysicsError::Diverged {
                time_s: *time_s,
                reason: format!("{reason} (reset the blimp to go on)"),
            });
        }
        let result = self.physics_step_inner(targets);
        if let Err(e) = &result {
            let time_s = match e {
                PhysicsError::Diverged { time_s, .. } => *time_s,
                _ => self.data.time_s(),
            };
            self.diverged = Some((time_s, e.to_string()));
        }
        result
    }

    fn physics_step_inner(&mut self, targets: &Targets) -> Result<(), PhysicsError> {
        let dt = self.model.timestep_s();
        let terms = self.params.terms;
        let speed_before = self.actuators.motor_speed;
        let kinematic = terms.servos == ServoForm::Kinematic;
        if kinematic {
            // ros_control's position interface sets the joints to the
            // slewed command before the physics runs; their own motion is
            // not integrated.
            self.actuators.advance(&self.params.actuators, targets, dt);
            self.set_servo_joints();
        }
        self.data.step1()?;
        if self.data.nefc() != 0 {
            return Err(PhysicsError::InvalidModel(format!(
                "{} constraint rows became active (a joint limit or contact): the exact added-mass solve \
                 assumes none",
                self.data.nefc()
            )));
        }
        if !kinematic {
            self.actuators.advance(&self.params.actuators, targets, dt);
        }
        self.thrust_speed = match terms.motors {
            MotorForm::InflowLapse => self.actuators.motor_speed,
            MotorForm::Gazebo => speed_before,
        };
        self.write_servo_setpoints(false);
        self.advance_gust_filter(dt);
        self.apply_forces();
        self.data.fwd_actuation()?;
        if terms.added_mass {
            let rot = BodyToWorld::from_matrix(self.data.xmat(self.ids.hull_body));
            self.last_added_mass = self.solver.apply(&mut self.data, &rot, self.wind_world)?;
        }
        self.data.step2()?;
        self.check_state()
    }

    /// Puts the servo joints at their setpoints, at rest relative to the
    /// hull (the kinematic servos).
    fn set_servo_joints(&mut self) {
        self.write_servo_setpoints(true);
        let qvel = self.data.qvel_mut();
        for &dof in &self.ids.servo_dof {
            qvel[dof] = 0.0;
        }
    }

    /// The command the actuators act on now (the held one once the model's
    /// actuator latency has passed).
    pub fn applied_command(&self) -> [f64; 4] {
        self.applied_command
    }

    /// Targets of a command (for callers driving `physics_step` directly).
    pub fn targets(&self, command: [f64; 4]) -> Result<Targets, PhysicsError> {
        Ok(self.params.actuators.targets(clamp_command(command)?))
    }

    fn check_state(&self) -> Result<(), PhysicsError> {
        let qvel = self.data.qvel();
        let qpos = self.data.qpos();
        if qpos.iter().chain(qvel).any(|x| !x.is_finite()) {
            return Err(PhysicsError::Diverged { time_s: self.data.time_s(), reason: "state is not finite".into() });
        }
        let speed = (qvel[0] * qvel[0] + qvel[1] * qvel[1] + qvel[2] * qvel[2]).sqrt();
        let rate = (qvel[3] * qvel[3] + qvel[4] * qvel[4] + qvel[5] * qvel[5]).sqrt();
        if speed > MAX_SPEED_MPS || rate > MAX_RATE_RAD_S {
            return Err(PhysicsError::Diverged {
                time_s: self.data.time_s(),
                reason: format!(
                    "speed {speed:.1} m/s or rotation rate {rate:.1} rad/s is beyond any physical blimp motion"
                ),
            });
        }
        Ok(())
    }

    fn write_servo_setpoints(&mut self, also_joints: bool) {
        let sp = [
            self.actuators.flap_setpoint_rad[0],
            self.actuators.flap_setpoint_rad[1],
            self.actuators.flap_setpoint_rad[2],
            self.actuators.flap_setpoint_rad[3],
            self.actuators.stick_setpoint_rad,
        ];
        let ctrl = self.data.ctrl_mut();
        for (i, &a) in self.ids.servo_actuators.iter().enumerate() {
            ctrl[a] = sp[i];
        }
        if also_joints {
            let qpos = self.data.qpos_mut();
            for (i, &q) in self.ids.servo_qpos.iter().enumerate() {
                qpos[q] = sp[i];
            }
        }
    }
}

fn add3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm3(a: [f64; 3]) -> f64 {
    dot3(a, a).sqrt()
}

/// (roll, pitch nose-up positive, yaw) from a w x y z quaternion.
pub(crate) fn euler_zyx(q: [f64; 4]) -> (f64, f64, f64) {
    let [w, x, y, z] = q;
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let sin_theta = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0);
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    // Right-hand rotation about +y with z up tips the nose down: negate.
    (roll, -sin_theta.asin(), yaw)
}

#[cfg(test)]
mod tests {
    use super::forces::generalised_forces;
    use super::wind::mix_seed;
    use super::*;
    use crate::physics::added_mass::{cross, sub};

    #[test]
    fn euler_angles_have_the_documented_signs() {
        let about = |axis: [f64; 3], a: f64| {
            let s = (a / 2.0).sin();
            [(a / 2.0).cos(), axis[0] * s, axis[1] * s, axis[2] * s]
        };
        let (r, p, y) = euler_zyx(about([0.0, 0.0, 1.0], 0.3));
        assert!(r.abs() < 1e-12 && p.abs() < 1e-12 && (y - 0.3).abs() < 1e-12);
        // Rotating about +y by +0.2 takes the nose (x) towards -z: nose down.
        let q = about([0.0, 1.0, 0.0], 0.2);
        let nose = BodyToWorld::from_quat_wxyz(q).to_world([1.0, 0.0, 0.0]);
        assert!(nose[2] < 0.0, "nose z component {}", nose[2]);
        let (_, p, _) = euler_zyx(q);
        assert!((p + 0.2).abs() < 1e-12);
        // Rotating about +x by +0.1 lifts the port side (y) up: starboard down.
        let (r, _, _) = euler_zyx(about([1.0, 0.0, 0.0], 0.1));
        assert!((r - 0.1).abs() < 1e-12);
    }

    /// Our mapping of point forces to generalised forces agrees with
    /// MuJoCo's mj_applyFT on every dof, in a tilted pose with deflected
    /// flaps and stick.
    #[test]
    fn generalised_forces_match_mujoco() {
        let mut b = Blimp::load_default().unwrap();
        b.reset_with_command([1.0, -2.0, 50.0], 0.7, 0, [0.5, -0.4, 0.3, 0.0]).unwrap();
        {
            let q = b.data.qpos_mut();
            let n = (0.9f64 * 0.9 + 0.1 + 0.04 + 0.01).sqrt();
            q[3..7].copy_from_slice(&[0.9 / n, 0.1f64.sqrt() / n, 0.2 / n, 0.1 / n]);
        }
        b.data.forward().unwrap();
        let ids = b.ids.clone();
        let bodies = [
            ids.hull_body,
            ids.flap_bodies[0],
            ids.flap_bodies[1],
            ids.flap_bodies[2],
            ids.flap_bodies[3],
            ids.stick_body,
        ];
        let origin = b.data.xpos(ids.hull_body);
        let mut acc = [[0.0f64; 6]; 6];
        let mut reference = vec![0.0; b.model.nv()];
        for (part, &body) in bodies.iter().enumerate() {
            let xp = b.data.xpos(body);
            for k in 0..2 {
                let s = (part * 2 + k) as f64;
                let point = [xp[0] + 0.3 * s.sin(), xp[1] + 0.2 * s.cos(), xp[2] - 0.1 * s];
                let force = [1.0 + s, -0.5 * s, 2.0 - s * s * 0.1];
                let t = cross(sub(point, origin), force);
                for i in 0..3 {
                    acc[part][i] += force[i];
                    acc[part][3 + i] += t[i];
                }
                b.data.qfrc_applied_mut().iter_mut().for_each(|x| *x = 0.0);
                b.data.apply_force_at(force, [0.0; 3], point, body);
                for (r, q) in reference.iter_mut().zip(b.data.qfrc_applied()) {
                    *r += q;
                }
            }
        }
        let (free, hinge) = generalised_forces(&b.data, &ids, &acc);
        for i in 0..6 {
            assert!((free[i] - reference[i]).abs() < 1e-9, "dof {i}: {} vs {}", free[i], reference[i]);
        }
        for (k, &dof) in ids.servo_dof.iter().enumerate() {
            assert!((hinge[k] - reference[dof]).abs() < 1e-9, "hinge {k}: {} vs {}", hinge[k], reference[dof]);
        }
    }

    #[test]
    fn seed_mixing_separates_streams() {
        assert_ne!(mix_seed(1, 0), mix_seed(0, 1));
        assert_ne!(mix_seed(0, 1), mix_seed(0, 2));
        assert_eq!(mix_seed(5, 9), mix_seed(5, 9));
    }
}
