//! Reading and validating the blimp's coefficients and named parts from the
//! MJCF model. The model's `<custom><numeric>` fields are the one place the
//! coefficients live; this module names whatever is missing or wrong.

use super::actuators::{ActuatorParams, SpeedLaw, FLAP_NAMES};
use super::aero::LiftDrag;
use super::gazebo::LiftDragCoefficients;
use super::table::Table;
use super::terms::{plant_name, AeroForm, BuoyancyForm, MotorForm, PlantTerms, WindForm};
use super::PhysicsError;
use crate::mujoco::{Model, ObjType};

/// All physics coefficients, SI units, with the form of each term the
/// model selects.
#[derive(Clone, Debug)]
pub struct BlimpParams {
    /// The plant the model declares (`<text name="plant">`, else "custom").
    pub plant: String,
    pub terms: PlantTerms,
    /// Air density, kg/m^3.
    pub density_kg_m3: f64,
    /// Envelope semi-axes (along the axis, radius), m.
    pub hull_semi_axes_m: [f64; 2],
    pub hull_frontal_area_m2: f64,
    pub buoyancy: BuoyancyParams,
    pub aero: AeroParams,
    pub actuators: ActuatorParams,
    pub dryden_min_airspeed_mps: f64,
    pub dryden_altitude_range_m: [f64; 2],
    /// Fixed sampling interval of the gust filters, s.
    pub dryden_sample_s: f64,
    /// The turbulence's W20 when the wind form fixes it (the normwind
    /// plugin's 1 m/s); None: from the mean wind.
    pub fixed_turbulence_w20_mps: Option<f64>,
    /// Time from a command to the actuators taking it up (numeric
    /// `actuator_latency_s`, optional, default 0), s: a whole number of
    /// physics steps.
    pub actuator_latency_s: f64,
}

/// Buoyancy coefficients of the selected form.
#[derive(Clone, Debug, PartialEq)]
pub enum BuoyancyParams {
    /// Net lift of the gas at level 1, N, at the centre of buoyancy.
    Lift { lift_n: f64 },
    /// The dynamicvolume plugin: helium mass at b = 0 and b = 1, kg, and
    /// the plugin's reference altitude, m.
    GazeboDynamicvolume { helium_mass_kg: [f64; 2], reference_altitude_m: f64 },
}

/// Aerodynamic coefficients of the selected form.
#[derive(Clone, Debug)]
pub enum AeroParams {
    Physical(PhysicalAero),
    /// finliftdrag families: hull front, hull aft, fixed fin, flap.
    GazeboLiftdrag([LiftDragCoefficients; 4]),
}

/// The physical plant's hull, fin and flap aerodynamics.
#[derive(Clone, Debug)]
pub struct PhysicalAero {
    pub hull_cd0: f64,
    /// eta c_dc of the viscous cross-flow and the number of axial stations.
    pub hull_crossflow_cd: f64,
    pub hull_crossflow_stations: usize,
    /// Body x (m) of the cross-flow separation point: aft of it the
    /// potential-flow (Munk) pressure is not recovered.
    pub hull_separation_x_m: f64,
    pub fin: LiftDrag,
    pub flap: LiftDrag,
}

/// The finliftdrag families in `AeroParams::GazeboLiftdrag` order, and the
/// numerics that carry them.
pub const LIFTDRAG_FAMILIES: [&str; 4] =
    ["gz_liftdrag_hull_front", "gz_liftdrag_hull_aft", "gz_liftdrag_fin", "gz_liftdrag_flap"];

impl BlimpParams {
    /// The physical aerodynamics, when the model selects them.
    pub fn physical_aero(&self) -> Option<&PhysicalAero> {
        match &self.aero {
            AeroParams::Physical(a) => Some(a),
            AeroParams::GazeboLiftdrag(_) => None,
        }
    }
}

/// A bluff appendage: drag area at a site.
#[derive(Clone, Debug, PartialEq)]
pub struct DragItem {
    pub site: usize,
    pub body: usize,
    pub cda_m2: f64,
}

/// Ids of the named parts the plugin acts on.
#[derive(Clone, Debug)]
pub struct PartIds {
    pub hull_body: usize,
    pub flap_bodies: [usize; 4],
    pub stick_body: usize,
    pub cb_site: usize,
    /// Appendage drag items: (site, body, drag area m^2), from the sites
    /// named `drag_*` and their numerics `<site>_cda_m2`.
    pub drag_items: Vec<DragItem>,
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
    /// finliftdrag instances (gazebo aerodynamics only).
    pub liftdrag: Vec<LiftDragItem>,
    /// Where the dynamicvolume plugin reads the altitude (site 'base_link';
    /// gazebo buoyancy only).
    pub base_link_site: Option<usize>,
    /// Where the vehicle's navigation measures its position (site
    /// 'position_sensor' on the hull, optional; none: the envelope centre).
    pub position_sensor_site: Option<usize>,
}

/// One finliftdrag instance: its site (origin = where the plugin takes the
/// velocity; x = forward, z = upward), its body and family.
#[derive(Clone, Debug, PartialEq)]
pub struct LiftDragItem {
    pub name: &'static str,
    pub site: usize,
    pub body: usize,
    /// Index into `AeroParams::GazeboLiftdrag`.
    pub family: usize,
    /// ODE applies a link's force at its centre of mass: a flap's lies
    /// behind its hinge, so its force acts at the flap body's centre of
    /// mass; hull points and fixed fins are their own centres.
    pub force_at_body_com: bool,
}

/// The ten instances of the authors' vehicle (gv 5.1): site, family.
pub const LIFTDRAG_SITES: [(&str, usize); 10] = [
    ("hull_lift_front", 0),
    ("hull_lift_aft", 1),
    ("fin_top", 2),
    ("fin_bottom", 2),
    ("fin_left", 2),
    ("fin_right", 2),
    ("flap_top", 3),
    ("flap_bottom", 3),
    ("flap_left", 3),
    ("flap_right", 3),
];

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

/// The optional `actuator_latency_s`: >= 0, at most 2 s, a whole number of
/// the model's physics steps (the command is taken up at a step).
fn actuator_latency_s(model: &Model) -> Result<f64, PhysicsError> {
    let name = "actuator_latency_s";
    if model.numeric(name).is_err() {
        return Ok(0.0);
    }
    let v = scalar(model, name)?;
    let steps = v / model.timestep_s();
    if !(0.0..=2.0).contains(&v) || (steps - steps.round()).abs() > 1e-6 {
        return Err(PhysicsError::InvalidModel(format!(
            "numeric '{name}' must be in [0, 2] s and a whole number of physics steps ({} s), is {v}",
            model.timestep_s()
        )));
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
        let terms = PlantTerms::from_model(model)?;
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
        let non_negative = |name: &str| -> Result<f64, PhysicsError> {
            let v = scalar(model, name)?;
            if v < 0.0 {
                return Err(PhysicsError::InvalidModel(format!("numeric '{name}' must be >= 0, is {v}")));
            }
            Ok(v)
        };
        let buoyancy = match terms.buoyancy {
            BuoyancyForm::Lift => BuoyancyParams::Lift { lift_n: non_negative("buoyancy_lift_n")? },
            BuoyancyForm::GazeboDynamicvolume => {
                let law = numeric(model, "gz_helium_mass_kg", 2)?;
                if law.iter().any(|&m| m < 0.0) {
                    return Err(PhysicsError::InvalidModel(format!(
                        "numeric 'gz_helium_mass_kg' must be two masses >= 0, is {law:?}"
                    )));
                }
                BuoyancyParams::GazeboDynamicvolume {
                    helium_mass_kg: [law[0], law[1]],
                    reference_altitude_m: scalar(model, "gz_reference_altitude_m")?,
                }
            }
        };
        let aero = match terms.aero {
            AeroForm::Physical => {
                let stations = positive(model, "hull_crossflow_stations")?;
                if stations.fract() != 0.0 || stations > 1000.0 {
                    return Err(PhysicsError::InvalidModel(format!(
                        "numeric 'hull_crossflow_stations' must be a whole number in 1..=1000, is {stations}"
                    )));
                }
                AeroParams::Physical(PhysicalAero {
                    hull_cd0: non_negative("hull_cd0")?,
                    hull_crossflow_cd: non_negative("hull_crossflow_cd")?,
                    hull_crossflow_stations: stations as usize,
                    hull_separation_x_m: scalar(model, "hull_separation_x_m")?,
                    fin: LiftDrag {
                        area_m2: positive(model, "fin_area")?,
                        cl: table(model, "fin_cl")?,
                        cd: table(model, "fin_cd")?,
                    },
                    flap: LiftDrag {
                        area_m2: positive(model, "flap_area")?,
                        cl: table(model, "flap_cl")?,
                        cd: table(model, "flap_cd")?,
                    },
                })
            }
            AeroForm::GazeboLiftdrag => {
                let family = |name: &str| -> Result<LiftDragCoefficients, PhysicsError> {
                    let v = model.numeric(name).map_err(|_| {
                        PhysicsError::InvalidModel(format!("missing <custom><numeric name=\"{name}\">"))
                    })?;
                    LiftDragCoefficients::from_numeric(v)
                        .map_err(|m| PhysicsError::InvalidModel(format!("numeric '{name}' {m}")))
                };
                AeroParams::GazeboLiftdrag([
                    family(LIFTDRAG_FAMILIES[0])?,
                    family(LIFTDRAG_FAMILIES[1])?,
                    family(LIFTDRAG_FAMILIES[2])?,
                    family(LIFTDRAG_FAMILIES[3])?,
                ])
            }
        };
        let (prop_zero_thrust_inflow_mps, prop_reverse_ratio) = match terms.motors {
            MotorForm::InflowLapse => {
                let reverse = positive(model, "prop_reverse_ratio")?;
                if reverse > 1.0 {
                    return Err(PhysicsError::InvalidModel(format!(
                        "numeric 'prop_reverse_ratio' must be in (0, 1] (a reversed propeller is not stronger), \
                         is {reverse}"
                    )));
                }
                (positive(model, "prop_zero_thrust_inflow_mps")?, reverse)
            }
            // rotors' motor model has no inflow and reverses at full strength.
            MotorForm::Gazebo => (f64::INFINITY, 1.0),
        };
        let fixed_turbulence_w20_mps = match terms.wind {
            WindForm::Dryden => None,
            WindForm::GazeboNormwind => Some(positive(model, "gz_turbulence_w20_mps")?),
        };
        Ok(BlimpParams {
            plant: plant_name(model),
            terms,
            density_kg_m3: density,
            hull_semi_axes_m: [size[0], size[1]],
            hull_frontal_area_m2: std::f64::consts::PI * size[1] * size[1],
            buoyancy,
            aero,
            actuators: ActuatorParams {
                flap_max_rad: positive(model, "flap_max_rad")?,
                flap_rate_rad_s: positive(model, "flap_rate_rad_s")?,
                stick_max_rad: positive(model, "stick_max_rad")?,
                stick_rate_rad_s: positive(model, "stick_rate_rad_s")?,
                main_thrust_max_n: positive(model, "main_thrust_max_n")?,
                tail_thrust_max_n: positive(model, "tail_thrust_max_n")?,
                prop_zero_thrust_inflow_mps,
                prop_reverse_ratio,
                motor_tau_s: positive(model, "motor_tau_s")?,
                speed_law: match terms.motors {
                    MotorForm::InflowLapse => SpeedLaw::SqrtCommand,
                    MotorForm::Gazebo => SpeedLaw::LinearCommand,
                },
            },
            dryden_min_airspeed_mps: positive(model, "dryden_min_airspeed_mps")?,
            dryden_altitude_range_m: [range[0], range[1]],
            dryden_sample_s: positive(model, "dryden_sample_s")?,
            fixed_turbulence_w20_mps,
            actuator_latency_s: actuator_latency_s(model)?,
        })
    }
}

/// One axial station of the hull's cross-flow integration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HullStation {
    /// Body x of the station's centre, m.
    pub x_m: f64,
    /// Local radius, m.
    pub radius_m: f64,
    /// Station length, m.
    pub dx_m: f64,
}

impl BlimpParams {
    /// The cross-flow stations: equal lengths over the whole hull, midpoint
    /// rule (none when the model's aerodynamics have no cross-flow).
    pub fn hull_stations(&self) -> impl Iterator<Item = HullStation> + '_ {
        let [a, b] = self.hull_semi_axes_m;
        let n = self.physical_aero().map_or(0, |p| p.hull_crossflow_stations);
        let dx_m = 2.0 * a / n as f64;
        (0..n).map(move |k| {
            let x_m = -a + (k as f64 + 0.5) * dx_m;
            HullStation { x_m, radius_m: b * (1.0 - (x_m / a) * (x_m / a)).max(0.0).sqrt(), dx_m }
        })
    }
}

/// Refuses a model on which the exact added-mass solve would be wrong: it
/// forms M + J^T M_A J from mj_fullM and the smooth force, which is what
/// MuJoCo integrates only when no dof has damping or friction loss (Euler
/// would make damping implicit and change M), the integrator is Euler, and
/// no constraint can become active (contacts, equality constraints).
pub fn check_solver_preconditions(model: &Model) -> Result<(), PhysicsError> {
    let bad = |m: String| Err(PhysicsError::InvalidModel(format!("{m} (the exact added-mass solve needs it)")));
    if !model.integrator_is_euler() {
        return bad("option integrator must be \"Euler\"".into());
    }
    if let Some(dof) = model.dof_damping().iter().position(|&d| d != 0.0) {
        return bad(format!("joint damping must be 0, dof {dof} has {}", model.dof_damping()[dof]));
    }
    if let Some(dof) = model.dof_frictionloss().iter().position(|&d| d != 0.0) {
        return bad(format!("joint frictionloss must be 0, dof {dof} has {}", model.dof_frictionloss()[dof]));
    }
    if model.neq() != 0 {
        return bad(format!("the model must have no equality constraints, has {}", model.neq()));
    }
    if !model.contacts_impossible() {
        return bad("contacts must be impossible (flag contact=\"disable\" or contype/conaffinity 0)".into());
    }
    Ok(())
}

const SERVO_JOINTS: [&str; 5] = ["rudder_top", "rudder_bottom", "elevator_left", "elevator_right", "stick"];

impl PartIds {
    pub fn from_model(model: &Model, terms: &PlantTerms) -> Result<PartIds, PhysicsError> {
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
            drag_items: drag_items(model)?,
            fin_sites: [site("fin_top")?, site("fin_bottom")?, site("fin_left")?, site("fin_right")?],
            flap_sites: [site(FLAP_NAMES[0])?, site(FLAP_NAMES[1])?, site(FLAP_NAMES[2])?, site(FLAP_NAMES[3])?],
            thruster_sites: [site("prop_left")?, site("prop_right")?, site("tail_rotor")?],
            servo_actuators,
            servo_qpos,
            servo_dof,
            servo_joints,
            liftdrag: Vec::new(),
            base_link_site: None,
            position_sensor_site: None,
        };
        let on = |s: usize, b: usize, what: &str| {
            if model.site_body(s) != b {
                Err(PhysicsError::InvalidModel(format!("site '{what}' is on the wrong body")))
            } else {
                Ok(())
            }
        };
        on(ids.cb_site, hull_body, "cb")?;
        for i in 0..4 {
            on(ids.fin_sites[i], hull_body, ["fin_top", "fin_bottom", "fin_left", "fin_right"][i])?;
            on(ids.flap_sites[i], flap_bodies[i], FLAP_NAMES[i])?;
        }
        on(ids.thruster_sites[0], stick_body, "prop_left")?;
        on(ids.thruster_sites[1], stick_body, "prop_right")?;
        on(ids.thruster_sites[2], hull_body, "tail_rotor")?;
        for item in &ids.drag_items {
            let known = item.body == hull_body || item.body == stick_body || flap_bodies.contains(&item.body);
            if !known {
                return Err(PhysicsError::InvalidModel(format!(
                    "drag site '{}' must be on the hull, a flap or the stick",
                    model.name(ObjType::Site, item.site).unwrap_or_default()
                )));
            }
        }
        let mut ids = ids;
        if terms.aero == AeroForm::GazeboLiftdrag {
            for (name, family) in LIFTDRAG_SITES {
                let s = site(name)?;
                let body = model.site_body(s);
                if body != hull_body && !flap_bodies.contains(&body) {
                    return Err(PhysicsError::InvalidModel(format!("site '{name}' must be on the hull or a flap")));
                }
                ids.liftdrag.push(LiftDragItem { name, site: s, body, family, force_at_body_com: body != hull_body });
            }
        }
        if terms.buoyancy == BuoyancyForm::GazeboDynamicvolume {
            let s = site("base_link")?;
            on(s, hull_body, "base_link")?;
            ids.base_link_site = Some(s);
        }
        if let Ok(s) = id(model, ObjType::Site, "position_sensor") {
            on(s, hull_body, "position_sensor")?;
            ids.position_sensor_site = Some(s);
        }
        if model.site_pos(ids.cb_site).iter().any(|x| x.abs() > 1e-9) {
            return Err(PhysicsError::InvalidModel(
                "site 'cb' must sit at the hull body origin (the envelope centre)".into(),
            ));
        }
        Ok(ids)
    }
}

impl PartIds {
    /// The force-accumulation part of a body: 0 hull, 1..=4 flaps, 5 stick.
    pub fn part_of(&self, body: usize) -> usize {
        if body == self.stick_body {
            5
        } else if let Some(i) = self.flap_bodies.iter().position(|&b| b == body) {
            1 + i
        } else {
            0
        }
    }
}

fn drag_items(model: &Model) -> Result<Vec<DragItem>, PhysicsError> {
    let mut items = Vec::new();
    for site in 0..model.nsite() {
        let Some(name) = model.name(ObjType::Site, site) else { continue };
        if !name.starts_with("drag_") {
            continue;
        }
        let key = format!("{name}_cda_m2");
        let cda_m2 = scalar(model, &key)?;
        if cda_m2 < 0.0 {
            return Err(PhysicsError::InvalidModel(format!("numeric '{key}' must be >= 0, is {cda_m2}")));
        }
        items.push(DragItem { site, body: model.site_body(site), cda_m2 });
    }
    Ok(items)
}
