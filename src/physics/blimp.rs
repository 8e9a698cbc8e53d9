//! `Blimp`: the MuJoCo model plus the plugin pipeline, one physics step at a
//! time:
//!
//! 1. `step1` (MuJoCo): kinematics and velocities at time t.
//! 2. actuators: slew-limited servo setpoints -> ctrl, motor lag -> thrust.
//! 3. wind: mean + Dryden gust (world frame).
//! 4. forces -> qfrc_applied: buoyancy at the centre of buoyancy, hull axial
//!    drag, hull/fin/flap lift and drag at their sites from the velocity
//!    relative to the air, thrust along the thruster sites' z axes.
//! 5. `fwd_actuation` (MuJoCo): the servo forces.
//! 6. added mass: the exact solve (added_mass.rs) -> qfrc_applied.
//! 7. `step2` (MuJoCo): integrates exactly that acceleration.

use super::actuators::{clamp_command, ActuatorState, Targets};
use super::added_mass::{cross, mul, mul_t, sub, AddedMassSolver, AddedMassTerms};
use super::aero::axial_drag;
use super::dryden::{Dryden, DrydenParams};
use super::lamb::AddedMass;
use super::params::{BlimpParams, PartIds};
use super::{BlimpConfig, PhysicsError, WindConfig};
use crate::mujoco::{Data, Model};
use serde::Serialize;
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
    /// Current thrust [left main, right main, tail rotor], N (signed).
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
    wind: WindConfig,
    command: [f64; 4],
    actuators: ActuatorState,
    dryden: Dryden,
    /// Unit-variance gust samples bracketing the current time: (t0, n0), (t1, n1).
    gust_samples: [(f64, [f64; 3]); 2],
    reset_seed: u64,
    weight_n: f64,
    wind_world: [f64; 3],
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

fn mix_seed(a: u64, b: u64) -> u64 {
    // splitmix64 of a combination: nearby seeds give unrelated streams.
    let mut z = a ^ b.rotate_left(32) ^ 0x9E37_79B9_7F4A_7C15;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn check_buoyancy(b: f64) -> Result<(), PhysicsError> {
    if !(b.is_finite() && b > 0.0 && b <= 2.0) {
        return Err(PhysicsError::InvalidConfig(format!("buoyancy_level must be in (0, 2], got {b}")));
    }
    Ok(())
}

fn check_wind(w: &WindConfig) -> Result<(), PhysicsError> {
    if w.mean_mps.iter().any(|x| !x.is_finite()) {
        return Err(PhysicsError::InvalidConfig(format!("wind mean_mps must be finite, got {:?}", w.mean_mps)));
    }
    if w.mean_mps.iter().map(|x| x * x).sum::<f64>().sqrt() > 30.0 {
        return Err(PhysicsError::InvalidConfig(format!(
            "wind mean_mps {:?} is beyond 30 m/s: far outside what the blimp model is meant for",
            w.mean_mps
        )));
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
        let params = BlimpParams::from_model(&model)?;
        let ids = PartIds::from_model(&model)?;
        let added = AddedMass::spheroid(params.hull_semi_axes_m[0], params.hull_semi_axes_m[1], params.density)?;
        let solver = AddedMassSolver::new(added, model.nv());
        let g = model.gravity();
        let weight_n = model.total_mass_kg() * (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        let data = Data::new(Arc::clone(&model))?;
        let actuators = ActuatorState::settled(&params.actuators, [0.0; 4]);
        let dryden = Dryden::new(
            DrydenParams::low_altitude(100.0, 0.0, params.dryden_airspeed_mps, params.dryden_altitude_range_m),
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
            wind: config.wind.clone(),
            command: [0.0; 4],
            actuators,
            dryden,
            gust_samples: [(0.0, [0.0; 3]); 2],
            reset_seed: 0,
            weight_n,
            wind_world: [0.0; 3],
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
    pub fn reset_with_command(&mut self, position_m: [f64; 3], yaw_rad: f64, seed: u64, command: [f64; 4]) -> Result<(), PhysicsError> {
        if position_m.iter().chain([&yaw_rad]).any(|x| !x.is_finite()) {
            return Err(PhysicsError::InvalidConfig(format!(
                "reset needs a finite position and yaw, got {position_m:?}, {yaw_rad}"
            )));
        }
        let command = clamp_command(command)?;
        self.data.reset();
        self.diverged = None;
        self.command = command;
        self.actuators = ActuatorState::settled(&self.params.actuators, command);
        {
            let qpos = self.data.qpos_mut();
            qpos[..3].copy_from_slice(&position_m);
            qpos[3..7].copy_from_slice(&[(yaw_rad / 2.0).cos(), 0.0, 0.0, (yaw_rad / 2.0).sin()]);
        }
        self.write_servo_setpoints(true);
        self.reset_seed = seed;
        self.restart_turbulence(position_m[2]);
        self.data.forward()?;
        let gust = self.gust_at(0.0);
        self.wind_world = self.wind_at_centre(gust);
        self.last_added_mass = AddedMassTerms::default();
        Ok(())
    }

    fn restart_turbulence(&mut self, altitude_m: f64) {
        let p = &self.params;
        let dp = DrydenParams::low_altitude(altitude_m, self.w20(), p.dryden_airspeed_mps, p.dryden_altitude_range_m);
        let sample_s = self.params.dryden_sample_s;
        self.dryden = Dryden::new(dp, sample_s, mix_seed(self.wind.seed, self.reset_seed));
        let t = self.data.time_s();
        let g0 = self.dryden.normalized();
        let g1 = self.dryden.step_normalized();
        self.gust_samples = [(t, g0), (t + sample_s, g1)];
    }

    /// The gust at time `t_s` (linear between the fixed-clock samples);
    /// zero when turbulence is off.
    fn gust_at(&mut self, t_s: f64) -> [f64; 3] {
        if !self.wind.turbulence {
            return [0.0; 3];
        }
        let sample_s = self.params.dryden_sample_s;
        while t_s > self.gust_samples[1].0 {
            let next = self.dryden.step_normalized();
            self.gust_samples = [self.gust_samples[1], (self.gust_samples[1].0 + sample_s, next)];
        }
        let [(t0, g0), (t1, g1)] = self.gust_samples;
        let a = ((t_s - t0) / (t1 - t0)).clamp(0.0, 1.0);
        let s = self.dryden.params().sigma_mps;
        std::array::from_fn(|i| s[i] * (g0[i] + a * (g1[i] - g0[i])))
    }

    /// MIL-F-8785C's W20 (wind at 20 ft): the horizontal mean wind speed.
    fn w20(&self) -> f64 {
        self.wind.mean_mps[0].hypot(self.wind.mean_mps[1])
    }

    /// Scales the lift: 1.0 nominal (neutral), 0.93 heavy, 1.07 light.
    pub fn set_buoyancy_level(&mut self, b: f64) -> Result<(), PhysicsError> {
        check_buoyancy(b)?;
        self.buoyancy_level = b;
        Ok(())
    }

    pub fn buoyancy_level(&self) -> f64 {
        self.buoyancy_level
    }

    /// Changes the wind. The turbulence intensity follows the new mean; a
    /// new seed restarts the gust stream, the same seed continues it.
    pub fn set_wind(&mut self, wind: WindConfig) -> Result<(), PhysicsError> {
        check_wind(&wind)?;
        let reseed = wind.seed != self.wind.seed;
        self.wind = wind;
        if reseed {
            let altitude = self.data.qpos()[2];
            self.restart_turbulence(altitude);
        } else {
            // Same stream: only the intensity changes.
            let p = &self.params;
            let dp = DrydenParams::low_altitude(self.data.qpos()[2], self.w20(), p.dryden_airspeed_mps, p.dryden_altitude_range_m);
            self.dryden.set_sigma(dp.sigma_mps);
        }
        let t = self.data.time_s();
        let gust = self.gust_at(t);
        self.wind_world = self.wind_at_centre(gust);
        Ok(())
    }

    pub fn wind(&self) -> &WindConfig {
        &self.wind
    }

    /// Holds the 4 commands [rudder zeta, elevator eta, servo epsilon,
    /// thrust delta] (each clamped to [-1, 1]; NaN/inf is an error) for
    /// `duration_s` of physics steps; `duration_s` must be a whole number
    /// of physics steps (0.1 s at 10 Hz is).
    pub fn step_control(&mut self, command: [f64; 4], duration_s: f64) -> Result<(), PhysicsError> {
        let command = clamp_command(command)?;
        let dt = self.model.timestep_s();
        let n = (duration_s / dt).round();
        if !(duration_s.is_finite() && n >= 1.0 && (n * dt - duration_s).abs() <= 1e-9 * duration_s.max(1.0)) {
            return Err(PhysicsError::InvalidDuration { duration_s, dt_s: dt });
        }
        self.command = command;
        let targets = self.params.actuators.targets(command);
        for _ in 0..n as u64 {
            self.physics_step(&targets)?;
        }
        Ok(())
    }

    /// One physics step holding `targets`; errors leave the blimp diverged
    /// until the next reset.
    pub fn physics_step(&mut self, targets: &Targets) -> Result<(), PhysicsError> {
        if let Some((time_s, reason)) = &self.diverged {
            return Err(PhysicsError::Diverged { time_s: *time_s, reason: format!("{reason} (reset the blimp to go on)") });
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
        self.data.step1()?;
        self.actuators.advance(&self.params.actuators, targets, dt);
        self.write_servo_setpoints(false);
        let gust = self.gust_at(self.data.time_s());
        self.wind_world = self.wind_at_centre(gust);
        self.apply_forces();
        self.data.fwd_actuation()?;
        let rot = self.data.xmat(self.ids.hull_body);
        self.last_added_mass = self.solver.apply(&mut self.data, &rot, self.wind_world)?;
        self.data.step2()?;
        self.check_state()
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
                reason: format!("speed {speed:.1} m/s or rotation rate {rate:.1} rad/s is beyond any physical blimp motion"),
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

    fn wind_at_centre(&self, gust_uvw: [f64; 3]) -> [f64; 3] {
        let m = self.wind.mean_mps;
        let h = m[0].hypot(m[1]);
        // Gust axes: u along the horizontal mean wind, v across it, w up.
        let (ux, uy) = if h > 1e-9 { (m[0] / h, m[1] / h) } else { (1.0, 0.0) };
        [
            m[0] + gust_uvw[0] * ux - gust_uvw[1] * uy,
            m[1] + gust_uvw[0] * uy + gust_uvw[1] * ux,
            m[2] + gust_uvw[2],
        ]
    }

    /// Every plugin force except added mass, as generalised forces in
    /// qfrc_applied. Mapping them ourselves (the tree is a free hull with
    /// five hinged children) keeps MuJoCo from converting xfrc_applied with
    /// a Jacobian per body in both acceleration passes.
    fn apply_forces(&mut self) {
        let d = &self.data;
        let p = &self.params;
        let ids = &self.ids;
        let rho = p.density;
        let hull = ids.hull_body;
        let rot = d.xmat(hull);
        let origin = d.xpos(hull);
        let root_com = {
            let s = d.subtree_com_all();
            [s[3 * hull], s[3 * hull + 1], s[3 * hull + 2]]
        };
        let cvel = d.cvel_all();
        let wind = self.wind_world;
        // Velocity relative to the air of a point fixed to `body`.
        let air_velocity = |body: usize, point: [f64; 3]| -> [f64; 3] {
            let c = &cvel[6 * body..6 * body + 6];
            let r = sub(point, root_com);
            let w = cross([c[0], c[1], c[2]], r);
            [c[3] + w[0] - wind[0], c[4] + w[1] - wind[1], c[5] + w[2] - wind[2]]
        };
        // Force and moment about the hull origin, per part: 0 = hull,
        // 1..=4 flaps, 5 stick.
        let mut acc = [[0.0f64; 6]; 6];
        let mut add = |part: usize, point: [f64; 3], f: [f64; 3]| {
            let t = cross(sub(point, origin), f);
            let w = &mut acc[part];
            for i in 0..3 {
                w[i] += f[i];
                w[3 + i] += t[i];
            }
        };

        let centre = d.site_xpos(ids.cb_site);
        // Buoyancy (world up) and axial drag at the envelope centre.
        add(0, centre, [0.0, 0.0, self.buoyancy_level * p.buoyancy_lift_per_weight * self.weight_n]);
        let v_centre = mul_t(&rot, air_velocity(hull, centre));
        let fx = axial_drag(rho, p.hull_cd0, p.hull_frontal_area_m2, v_centre[0]);
        add(0, centre, mul(&rot, [fx, 0.0, 0.0]));
        // Hull cross-flow lift/drag on the axis.
        for &s in &ids.hull_point_sites {
            let pos = d.site_xpos(s);
            let v_b = mul_t(&rot, air_velocity(hull, pos));
            add(0, pos, mul(&rot, p.hull.axial_point_force(rho, v_b)));
        }
        // Fins (on the hull) and flaps (on their own bodies).
        for &s in &ids.fin_sites {
            let pos = d.site_xpos(s);
            let rs = d.site_xmat(s);
            let v_local = mul_t(&rs, air_velocity(hull, pos));
            add(0, pos, mul(&rs, p.fin.plate_force(rho, v_local)));
        }
        for (i, (&s, &body)) in ids.flap_sites.iter().zip(&ids.flap_bodies).enumerate() {
            let pos = d.site_xpos(s);
            let rs = d.site_xmat(s);
            let v_local = mul_t(&rs, air_velocity(body, pos));
            add(1 + i, pos, mul(&rs, p.flap.plate_force(rho, v_local)));
        }
        // Thrust along each thruster site's z axis.
        let thrust = p.actuators.thrust_n(self.actuators.motor_speed);
        for ((&s, part), t) in ids.thruster_sites.iter().zip([5, 5, 0]).zip(thrust) {
            let rs = d.site_xmat(s);
            add(part, d.site_xpos(s), [t * rs[2], t * rs[5], t * rs[8]]);
        }

        let (free, hinge) = generalised_forces(&self.data, ids, &acc);
        let dofs = ids.servo_dof;
        let out = self.data.qfrc_applied_mut();
        out.iter_mut().for_each(|x| *x = 0.0);
        out[..6].copy_from_slice(&free);
        for (k, &dof) in dofs.iter().enumerate() {
            out[dof] = hinge[k];
        }
    }

    pub fn state(&self) -> BlimpState {
        let qpos = self.data.qpos();
        let qvel = self.data.qvel();
        let q = [qpos[3], qpos[4], qpos[5], qpos[6]];
        let rot = quat_to_mat(q);
        let v = [qvel[0], qvel[1], qvel[2]];
        let air = mul_t(&rot, sub(v, self.wind_world));
        let (roll, pitch, yaw) = euler_zyx(q);
        let sq = &self.ids.servo_qpos;
        BlimpState {
            time_s: self.data.time_s(),
            position_m: [qpos[0], qpos[1], qpos[2]],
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
            thrusts_n: self.params.actuators.thrust_n(self.actuators.motor_speed),
            command: self.command,
        }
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
    /// Total weight m g, N (the nominal lift).
    pub fn weight_n(&self) -> f64 {
        self.weight_n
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

/// Generalised forces of per-part world wrenches `acc` ([force; moment
/// about the hull origin]; part 0 = hull, 1..=4 flaps, 5 stick). The free
/// joint takes the total force (its translational velocity is the origin's,
/// in world axes) and the total moment in body axes; each hinge takes its
/// part's moment about its anchor along its axis.
pub(crate) fn generalised_forces(d: &Data, ids: &PartIds, acc: &[[f64; 6]; 6]) -> ([f64; 6], [f64; 5]) {
    let hull = ids.hull_body;
    let rot = d.xmat(hull);
    let origin = d.xpos(hull);
    let mut free = [0.0f64; 6];
    let mut hinge = [0.0f64; 5];
    for (part, w) in acc.iter().enumerate() {
        for i in 0..6 {
            free[i] += w[i];
        }
        if part > 0 {
            let j = ids.servo_joints[part - 1];
            let axis = &d.xaxis_all()[3 * j..3 * j + 3];
            let anchor = &d.xanchor_all()[3 * j..3 * j + 3];
            let r = sub([anchor[0], anchor[1], anchor[2]], origin);
            let m = sub([w[3], w[4], w[5]], cross(r, [w[0], w[1], w[2]]));
            hinge[part - 1] = axis[0] * m[0] + axis[1] * m[1] + axis[2] * m[2];
        }
    }
    let m_body = mul_t(&rot, [free[3], free[4], free[5]]);
    free[3..6].copy_from_slice(&m_body);
    (free, hinge)
}

pub(crate) fn quat_to_mat(q: [f64; 4]) -> [f64; 9] {
    let [w, x, y, z] = q;
    let n = (w * w + x * x + y * y + z * z).sqrt();
    let (w, x, y, z) = (w / n, x / n, y / n, z / n);
    [
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    ]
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
    use super::*;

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
        let m = quat_to_mat(q);
        assert!(m[6] < 0.0, "nose z component {}", m[6]);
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
        let bodies = [ids.hull_body, ids.flap_bodies[0], ids.flap_bodies[1], ids.flap_bodies[2], ids.flap_bodies[3], ids.stick_body];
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
