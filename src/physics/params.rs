//! Reading and validating the blimp's coefficients and named parts from the
//! MJCF model. The model's `<custom><numeric>` fields are the one place the
//! coefficients live; this module names whatever is missing or wrong.

use super::actuators::{ActuatorParams, FLAP_NAMES};
use super::aero::LiftDrag;
use super::table::Table;
use super::PhysicsError;
use crate::mujoco::{Model, ObjType};

/// All physics coefficients, SI units.
#[derive(Clone, Debug)]
pub struct BlimpParams {
    /// Air density, kg/m^3.
    pub density: f64,
    /// Lift at buoyancy level 1 as a fraction of the total weight.
    pub buoyancy_lift_per_weight: f64,
    /// Envelope semi-axes (along the axis, radius), m.
    pub hull_semi_axes_m: [f64; 2],
    pub hull_cd0: f64,
    pub hull_frontal_area_m2: f64,
    pub hull: LiftDrag,
    pub fin: LiftDrag,
    pub flap: LiftDrag,
    pub actuators: ActuatorParams,
    pub dryden_airspeed_mps: f64,
    pub dryden_altitude_range_m: [f64; 2],
    /// Fixed sampling interval of the gust filters, s.
    pub dryden_sample_s: f64,
}

/// Ids of the named parts the plugin acts on.
#[derive(Clone, Debug)]
pub struct PartIds {
    pub hull_body: usize,
    pub flap_bodies: [usize; 4],
    pub stick_body: usize,
    pub cb_site: usize,
    pub hull_point_sites: [usize; 2],
    pub fin_sites: [usize; 4],
    pub flap_sites: [usize; 4],
    /// prop_left, prop_right, tail_rotor.
    pub thruster_sites: [usize; 3],
    /// Servo actuators: 4 flaps (FLAP_NAMES order: rudder_top, rudder_bottom,
    /// elevator_left, elevator_right), then the stick.
    pub servo_actuators: [usize; 5],
    /// qpos addresses of the 4 flap hinges and the stick hinge.
    pub servo_qpos: [usize; 5],
    pub servo_dof: [usize; 5],
    /// Joint ids of the 4 flap hinges and the stick hinge (each the only
    /// joint of its body).
    pub servo_joints: [usize; 5],
}

fn scalar(model: &Model, name: &str) -> Result<f64, PhysicsError> {
    let v = numeric(model, name, 1)?;
    Ok(v[0])
}

fn numeric<'a>(model: &'a Model, name: &str, len: usize) -> Result<&'a [f64], PhysicsError> {
    let v = model
        .numeric(name)
        .map_err(|_| PhysicsError::InvalidModel(format!("missing <custom><numeric name=\"{name}\">")))?;
    if v.len() != len {
        return Err(PhysicsError::InvalidModel(format!("numeric '{name}' needs {len} value(s), has {}", v.len())));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(PhysicsError::InvalidModel(format!("numeric '{name}' is not finite: {v:?}")));
    }
    Ok(v)
}

fn positive(model: &Model, name: &str) -> Result<f64, PhysicsError> {
    let v = scalar(model, name)?;
    if v <= 0.0 {
        return Err(PhysicsError::InvalidModel(format!("numeric '{name}' must be > 0, is {v}")));
    }
    Ok(v)
}

fn table(model: &Model, name: &str) -> Result<Table, PhysicsError> {
    let v = model
        .numeric(name)
        .map_err(|_| PhysicsError::InvalidModel(format!("missing <custom><numeric name=\"{name}\">")))?;
    Table::from_deg_pairs(name, v)
}

fn id(model: &Model, kind: ObjType, name: &str) -> Result<usize, PhysicsError> {
    model.id(kind, name).map_err(|_| {
        let label = match kind {
            ObjType::Body => "body",
            ObjType::Site => "site",
            ObjType::Joint => "joint",
            ObjType::Actuator => "actuator",
            ObjType::Geom => "geom",
            _ => "object",
        };
        PhysicsError::InvalidModel(format!("the blimp model needs a {label} named '{name}'"))
    })
}

impl BlimpParams {
    pub fn from_model(model: &Model) -> Result<BlimpParams, PhysicsError> {
        let envelope = id(model, ObjType::Geom, "envelope")?;
        let size = model.geom_size(envelope);
        if (size[1] - size[2]).abs() > 1e-9 || size[0] < size[1] {
            return Err(PhysicsError::InvalidModel(format!(
                "geom 'envelope' must be a prolate ellipsoid with size 'a b b', a >= b; got {size:?}"
            )));
        }
        let density = scalar(model, "air_density")?;
        if density < 0.0 {
            return Err(PhysicsError::InvalidModel(format!("numeric 'air_density' must be >= 0, is {density}")));
        }
        if model.density() != 0.0 || model.viscosity() != 0.0 {
            return Err(PhysicsError::InvalidModel(
                "option density and viscosity must be 0: MuJoCo's fluid forces would act on top of the plugin's \
                 (the air density belongs in numeric 'air_density')"
                    .into(),
            ));
        }
        let range = numeric(model, "dryden_altitude_range_m", 2)?;
        if !(range[0] > 0.0 && range[1] > range[0]) {
            return Err(PhysicsError::InvalidModel(format!(
                "numeric 'dryden_altitude_range_m' must be 0 < low < high, is {range:?}"
            )));
        }
        let hull_cd0 = scalar(model, "hull_cd0")?;
        if hull_cd0 < 0.0 {
            return Err(PhysicsError::InvalidModel(format!("numeric 'hull_cd0' must be >= 0, is {hull_cd0}")));
        }
        Ok(BlimpParams {
            density,
            buoyancy_lift_per_weight: positive(model, "buoyancy_lift_per_weight")?,
            hull_semi_axes_m: [size[0], size[1]],
            hull_cd0,
            hull_frontal_area_m2: std::f64::consts::PI * size[1] * size[1],
            hull: LiftDrag { area_m2: positive(model, "hull_point_area")?, cl: table(model, "hull_cl")?, cd: table(model, "hull_cd")? },
            fin: LiftDrag { area_m2: positive(model, "fin_area")?, cl: table(model, "fin_cl")?, cd: table(model, "fin_cd")? },
            flap: LiftDrag { area_m2: positive(model, "flap_area")?, cl: table(model, "flap_cl")?, cd: table(model, "flap_cd")? },
            actuators: ActuatorParams {
                flap_max_rad: positive(model, "flap_max_rad")?,
                flap_rate_rad_s: positive(model, "flap_rate_rad_s")?,
                stick_max_rad: positive(model, "stick_max_rad")?,
                stick_rate_rad_s: positive(model, "stick_rate_rad_s")?,
                stick_exponent: {
                    let v = numeric(model, "stick_exponent", 2)?;
                    if !(v[0] > 0.0 && v[1] > 0.0) {
                        return Err(PhysicsError::InvalidModel(format!(
                            "numeric 'stick_exponent' (forward, backward) must be > 0, is {v:?}"
                        )));
                    }
                    [v[0], v[1]]
                },
                main_thrust_max_n: positive(model, "main_thrust_max_n")?,
                tail_thrust_max_n: positive(model, "tail_thrust_max_n")?,
                motor_tau_s: positive(model, "motor_tau_s")?,
            },
            dryden_airspeed_mps: positive(model, "dryden_airspeed_mps")?,
            dryden_altitude_range_m: [range[0], range[1]],
            dryden_sample_s: positive(model, "dryden_sample_s")?,
        })
    }
}

const SERVO_JOINTS: [&str; 5] = ["rudder_top", "rudder_bottom", "elevator_left", "elevator_right", "stick"];

impl PartIds {
    pub fn from_model(model: &Model) -> Result<PartIds, PhysicsError> {
        let body = |n: &str| id(model, ObjType::Body, n);
        let site = |n: &str| id(model, ObjType::Site, n);
        let hull_body = body("hull")?;
        let root = id(model, ObjType::Joint, "root")?;
        if model.jnt_qposadr(root) != 0 || model.jnt_dofadr(root) != 0 || model.joint_body(root) != hull_body {
            return Err(PhysicsError::InvalidModel(
                "joint 'root' must be the first joint (qpos 0..7, dof 0..6) and belong to body 'hull'".into(),
            ));
        }
        if !model.joint_is_free(root) {
            return Err(PhysicsError::InvalidModel("joint 'root' of body 'hull' must be a free joint".into()));
        }
        let envelope = id(model, ObjType::Geom, "envelope")?;
        if model.geom_body(envelope) != hull_body {
            return Err(PhysicsError::InvalidModel("geom 'envelope' must belong to body 'hull'".into()));
        }
        let flap_bodies = [body(FLAP_NAMES[0])?, body(FLAP_NAMES[1])?, body(FLAP_NAMES[2])?, body(FLAP_NAMES[3])?];
        let stick_body = body("stick")?;
        for (&b, name) in flap_bodies.iter().zip(FLAP_NAMES).chain([(&stick_body, "stick")]) {
            if model.body_parent(b) != hull_body {
                return Err(PhysicsError::InvalidModel(format!("body '{name}' must be a child of body 'hull'")));
            }
        }
        let mut servo_actuators = [0; 5];
        let mut servo_qpos = [0; 5];
        let mut servo_dof = [0; 5];
        let mut servo_joints = [0; 5];
        let servo_bodies = [flap_bodies[0], flap_bodies[1], flap_bodies[2], flap_bodies[3], stick_body];
        for (i, name) in SERVO_JOINTS.iter().enumerate() {
            let j = id(model, ObjType::Joint, name)?;
            if model.joint_body(j) != servo_bodies[i] || model.joint_is_free(j) {
                return Err(PhysicsError::InvalidModel(format!(
                    "joint '{name}' must be the hinge of body '{}'",
                    model.name(ObjType::Body, servo_bodies[i]).unwrap_or_default()
                )));
            }
            servo_joints[i] = j;
            servo_qpos[i] = model.jnt_qposadr(j);
            servo_dof[i] = model.jnt_dofadr(j);
            let a = id(model, ObjType::Actuator, name)?;
            if model.actuator_joint(a) != Some(j) {
                return Err(PhysicsError::InvalidModel(format!("actuator '{name}' must drive joint '{name}'")));
            }
            servo_actuators[i] = a;
        }
        if model.njnt() != 6 {
            return Err(PhysicsError::InvalidModel(format!(
                "the blimp model must have exactly 6 joints (root and {SERVO_JOINTS:?}), has {}",
                model.njnt()
            )));
        }
        if model.nu() != 5 {
            return Err(PhysicsError::InvalidModel(format!(
                "the blimp model must have exactly the 5 servo actuators {SERVO_JOINTS:?}, has {}",
                model.nu()
            )));
        }
        let ids = PartIds {
            hull_body,
            flap_bodies,
            stick_body,
            cb_site: site("cb")?,
            hull_point_sites: [site("hull_cp_front")?, site("hull_cp_rear")?],
            fin_sites: [site("fin_top")?, site("fin_bottom")?, site("fin_left")?, site("fin_right")?],
            flap_sites: [site(FLAP_NAMES[0])?, site(FLAP_NAMES[1])?, site(FLAP_NAMES[2])?, site(FLAP_NAMES[3])?],
            thruster_sites: [site("prop_left")?, site("prop_right")?, site("tail_rotor")?],
            servo_actuators,
            servo_qpos,
            servo_dof,
            servo_joints,
        };
        let on = |s: usize, b: usize, what: &str| {
            if model.site_body(s) != b {
                Err(PhysicsError::InvalidModel(format!("site '{what}' is on the wrong body")))
            } else {
                Ok(())
            }
        };
        on(ids.cb_site, hull_body, "cb")?;
        for (&s, n) in ids.hull_point_sites.iter().zip(["hull_cp_front", "hull_cp_rear"]) {
            on(s, hull_body, n)?;
        }
        for i in 0..4 {
            on(ids.fin_sites[i], hull_body, ["fin_top", "fin_bottom", "fin_left", "fin_right"][i])?;
            on(ids.flap_sites[i], flap_bodies[i], FLAP_NAMES[i])?;
        }
        on(ids.thruster_sites[0], stick_body, "prop_left")?;
        on(ids.thruster_sites[1], stick_body, "prop_right")?;
        on(ids.thruster_sites[2], hull_body, "tail_rotor")?;
        if model.site_pos(ids.cb_site).iter().any(|x| x.abs() > 1e-9) {
            return Err(PhysicsError::InvalidModel(
                "site 'cb' must sit at the hull body origin (the envelope centre)".into(),
            ));
        }
        Ok(ids)
    }
}
