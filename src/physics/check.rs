//! `blimpsim physics-check`: validation scenarios of the blimp physics
//! against analytic values. Each scenario is a plain function so tests can
//! call it; the report serialises to the documented JSON shape.
//!
//! Over 500 lines as a catalogue: thirteen short, independent scenarios,
//! each with its analytic expectation beside it.

use super::added_mass::AddedMassSolver;
use super::frames::BodyToWorld;
use super::lamb::{spheroid_volume_m3, AddedMass};
use super::params::PhysicalAero;
use super::terms::{AeroForm, PlantTerms};
use super::{Blimp, BlimpConfig, BlimpState, PhysicsError, WindConfig};
use crate::mujoco::{Data, Model, ObjType};
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::Arc;

/// One validation result. `pass` = |measured - expected| <= tolerance.
#[derive(Clone, Debug, Serialize)]
pub struct Scenario {
    pub name: String,
    pub measured: f64,
    pub expected: f64,
    pub unit: String,
    pub tolerance: f64,
    pub pass: bool,
    /// Scenario inputs and side results (force_n, body_mass_kg, ...).
    #[serde(flatten)]
    pub extra: BTreeMap<String, f64>,
}

impl Scenario {
    pub(crate) fn new(name: &str, measured: f64, expected: f64, unit: &str, tolerance: f64) -> Scenario {
        let pass = measured.is_finite() && (measured - expected).abs() <= tolerance;
        Scenario { name: name.into(), measured, expected, unit: unit.into(), tolerance, pass, extra: BTreeMap::new() }
    }
    pub(crate) fn with(mut self, key: &str, value: f64) -> Scenario {
        self.extra.insert(key.into(), value);
        self
    }
}

/// The vehicle figures in the report header.
#[derive(Clone, Debug, Serialize)]
pub struct ModelFigures {
    /// The plant the model declares.
    pub plant: String,
    pub mass_kg: f64,
    pub hull_length_m: f64,
    pub hull_diameter_m: f64,
    pub hull_volume_m3: f64,
    pub air_density: f64,
    pub cg_below_cb_m: f64,
    pub physics_dt_s: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct CheckReport {
    pub model: ModelFigures,
    pub scenarios: Vec<Scenario>,
}

impl CheckReport {
    pub fn all_pass(&self) -> bool {
        self.scenarios.iter().all(|s| s.pass)
    }
}

impl std::fmt::Display for CheckReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let m = &self.model;
        writeln!(
            f,
            "plant {}: {:.3} kg, hull {:.2} m x {:.2} m, {:.3} m^3, air {:.4} kg/m^3, CG {:.3} m below CB, dt {} s",
            m.plant,
            m.mass_kg,
            m.hull_length_m,
            m.hull_diameter_m,
            m.hull_volume_m3,
            m.air_density,
            m.cg_below_cb_m,
            m.physics_dt_s
        )?;
        writeln!(
            f,
            "{:<26} {:>12} {:>12} {:<8} {:>11}  pass",
            "scenario", "measured", "expected", "unit", "tolerance"
        )?;
        for s in &self.scenarios {
            writeln!(
                f,
                "{:<26} {:>12.5} {:>12.5} {:<8} {:>11.5}  {}",
                s.name,
                s.measured,
                s.expected,
                s.unit,
                s.tolerance,
                if s.pass { "yes" } else { "NO" }
            )?;
        }
        let failed = self.scenarios.iter().filter(|s| !s.pass).count();
        write!(f, "{} of {} scenarios pass", self.scenarios.len() - failed, self.scenarios.len())
    }
}

/// The scenario groups, in report order ("dt_convergence" gives two
/// scenarios, dt_convergence_position and dt_convergence_yaw).
pub const SCENARIOS: [&str; 12] = [
    "hover_drift",
    "sink_terminal_velocity",
    "climb_terminal_velocity",
    "payload_sink",
    "sway_crossflow_drag",
    "surge_added_mass",
    "sway_added_mass",
    "yaw_added_inertia",
    "added_mass_energy",
    "thrust_inflow_lapse",
    "wind_drift",
    "dt_convergence",
];

/// Runs every scenario on `model`, calling `progress` with each name first.
/// The scenario groups that check the terms `model` selects: the
/// physical ones, or the Gazebo plugins' (`check_gazebo`).
pub fn scenarios_for(model: &Model) -> Result<&'static [&'static str], PhysicsError> {
    Ok(match PlantTerms::from_model(model)?.aero {
        AeroForm::Physical => &SCENARIOS,
        AeroForm::GazeboLiftdrag => &super::check_gazebo::GAZEBO_SCENARIOS,
    })
}

/// Runs every scenario on `model`, calling `progress` with each name first.
pub fn run_all(model: &Arc<Model>, mut progress: impl FnMut(&str)) -> Result<CheckReport, PhysicsError> {
    let mut scenarios = Vec::new();
    for name in scenarios_for(model)? {
        progress(name);
        scenarios.extend(run_one(model, name)?);
    }
    Ok(CheckReport { model: model_figures(model)?, scenarios })
}

/// One scenario group by name.
pub fn run_one(model: &Arc<Model>, name: &str) -> Result<Vec<Scenario>, PhysicsError> {
    if PlantTerms::from_model(model)?.aero == AeroForm::GazeboLiftdrag {
        return super::check_gazebo::run_one(model, name);
    }
    Ok(match name {
        "hover_drift" => vec![hover_drift(model)?],
        "sink_terminal_velocity" => vec![terminal_velocity(model, 0.93)?],
        "climb_terminal_velocity" => vec![terminal_velocity(model, 1.07)?],
        "payload_sink" => vec![payload_sink(model)?],
        "sway_crossflow_drag" => vec![sway_crossflow_drag(model)?],
        "surge_added_mass" => vec![envelope_added_mass(model, Axis::Surge)?],
        "sway_added_mass" => vec![envelope_added_mass(model, Axis::Sway)?],
        "yaw_added_inertia" => vec![envelope_added_mass(model, Axis::Yaw)?],
        "added_mass_energy" => vec![added_mass_energy(model)?],
        "thrust_inflow_lapse" => vec![thrust_inflow_lapse(model)?],
        "wind_drift" => vec![wind_drift(model)?],
        "dt_convergence" => {
            let (position, yaw) = dt_convergence(model)?;
            vec![position, yaw]
        }
        other => return Err(PhysicsError::InvalidConfig(format!("unknown scenario '{other}'; known: {SCENARIOS:?}"))),
    })
}

pub fn model_figures(model: &Arc<Model>) -> Result<ModelFigures, PhysicsError> {
    let blimp = Blimp::new(Arc::clone(model), &BlimpConfig::default())?;
    let [a, b] = blimp.params().hull_semi_axes_m;
    let cg = blimp.centre_of_gravity_m();
    let cb = blimp.state().position_m;
    Ok(ModelFigures {
        plant: blimp.params().plant.clone(),
        mass_kg: model.total_mass_kg(),
        hull_length_m: 2.0 * a,
        hull_diameter_m: 2.0 * b,
        hull_volume_m3: spheroid_volume_m3(a, b),
        air_density: blimp.params().density_kg_m3,
        cg_below_cb_m: cb[2] - cg[2],
        physics_dt_s: model.timestep_s(),
    })
}

const START: [f64; 3] = [0.0, 0.0, 100.0];

pub(crate) fn blimp_with(model: &Arc<Model>, buoyancy: f64, wind: WindConfig) -> Result<Blimp, PhysicsError> {
    let mut b = Blimp::new(Arc::clone(model), &BlimpConfig { buoyancy_level: buoyancy, wind, ..Default::default() })?;
    b.reset(START, 0.0, 0)?;
    Ok(b)
}

/// Holds `command` for `secs`, returns the states at 10 Hz.
pub(crate) fn fly(b: &mut Blimp, command: [f64; 4], secs: f64) -> Result<Vec<BlimpState>, PhysicsError> {
    let n = (secs / 0.1).round() as usize;
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        b.step_control(command, 0.1)?;
        out.push(b.state());
    }
    Ok(out)
}

pub(crate) fn mean_of(states: &[BlimpState], f: impl Fn(&BlimpState) -> f64) -> f64 {
    states.iter().map(&f).sum::<f64>() / states.len() as f64
}

/// |altitude change| over 60 s at b = 1 with no commands.
pub fn hover_drift(model: &Arc<Model>) -> Result<Scenario, PhysicsError> {
    let mut b = blimp_with(model, 1.0, WindConfig::default())?;
    let states = fly(&mut b, [0.0; 4], 60.0)?;
    let drift = (states.last().unwrap().position_m[2] - START[2]).abs();
    Ok(Scenario::new("hover_drift", drift, 0.0, "m", 0.01).with("duration_s", 60.0).with("buoyancy_level", 1.0))
}

/// Drag area (m^2) of the blimp moving broadside, level, along body z
/// (`vertical`) or body y: the hull's viscous cross-flow over its stations,
/// the surfaces facing that flow at 90 deg (the horizontal fins and
/// elevator flaps for vertical flow, the vertical ones for sideways flow)
/// and every appendage.
pub fn broadside_drag_area_m2(blimp: &Blimp) -> Result<f64, PhysicsError> {
    let p = blimp.params();
    let a = physical_aero(blimp)?;
    let plan: f64 = p.hull_stations().map(|s| 2.0 * s.radius_m * s.dx_m).sum();
    let right = std::f64::consts::FRAC_PI_2;
    let items: f64 = blimp.drag_items().iter().map(|i| i.cda_m2).sum();
    Ok(a.hull_crossflow_cd * plan
        + 2.0 * a.fin.area_m2 * a.fin.cd.eval(right)
        + 2.0 * a.flap.area_m2 * a.flap.cd.eval(right)
        + items)
}

/// The physical aerodynamics these analytic values are written for.
fn physical_aero(blimp: &Blimp) -> Result<&PhysicalAero, PhysicsError> {
    blimp.params().physical_aero().ok_or_else(|| {
        PhysicsError::InvalidModel(format!(
            "this scenario checks the physical aerodynamics; plant '{}' selects aero=gazebo_liftdrag",
            blimp.params().plant
        ))
    })
}

/// Terminal vertical speed for a blimp moving straight up or down, level:
/// |b L - W| = 1/2 rho w^2 CdA_broadside.
pub fn analytic_terminal_velocity(blimp: &Blimp) -> Result<(f64, f64), PhysicsError> {
    let drag_area = broadside_drag_area_m2(blimp)?;
    let net_n = blimp.lift_n() - blimp.weight_n();
    let w = (2.0 * net_n.abs() / (blimp.params().density_kg_m3 * drag_area)).sqrt();
    Ok((w.copysign(net_n), drag_area))
}

/// Steady vertical speed at b = 0.93 (sink) or 1.07 (climb), no commands,
/// mean over 50..60 s, against the analytic value (5 %: the blimp also
/// pitches slightly and drifts).
pub fn terminal_velocity(model: &Arc<Model>, buoyancy_level: f64) -> Result<Scenario, PhysicsError> {
    let b = blimp_with(model, buoyancy_level, WindConfig::default())?;
    let name = if buoyancy_level < 1.0 { "sink_terminal_velocity" } else { "climb_terminal_velocity" };
    Ok(settled_vertical_speed(b, name)?.with("buoyancy_level", buoyancy_level))
}

fn settled_vertical_speed(mut b: Blimp, name: &str) -> Result<Scenario, PhysicsError> {
    let (expected, drag_area) = analytic_terminal_velocity(&b)?;
    let lift = b.lift_n();
    let weight = b.weight_n();
    let states = fly(&mut b, [0.0; 4], 60.0)?;
    let tail = &states[states.len() - 100..];
    let w = mean_of(tail, |s| s.velocity_world_mps[2]);
    Ok(Scenario::new(name, w, expected, "m/s", 0.05 * expected.abs())
        .with("lift_n", lift)
        .with("weight_n", weight)
        .with("drag_area_m2", drag_area)
        .with("pitch_deg", mean_of(tail, |s| s.pitch_rad.to_degrees()))
        .with("horizontal_speed_mps", mean_of(tail, |s| s.velocity_world_mps[0].hypot(s.velocity_world_mps[1]))))
}

/// Payload mass of the payload scenario, kg.
pub const PAYLOAD_KG: f64 = 0.5;

/// The model with a payload body at the centre of gravity (no trim
/// change): it must make the blimp heavier (the lift is a fixed force, not
/// a fraction of the mass).
pub fn with_payload(model: &Arc<Model>, payload_kg: f64) -> Result<Arc<Model>, PhysicsError> {
    let path = model.source();
    let xml = std::fs::read_to_string(path).map_err(|e| {
        PhysicsError::InvalidConfig(format!("payload scenario needs the model's XML file {}: {e}", path.display()))
    })?;
    let anchor = "<freejoint name=\"root\"/>";
    if !xml.contains(anchor) {
        return Err(PhysicsError::InvalidConfig(format!("payload scenario: no '{anchor}' in {}", path.display())));
    }
    let payload = format!(
        "{anchor}\n      <body name=\"payload\" pos=\"0 0 -0.34\"><geom type=\"sphere\" size=\"0.05\" mass=\"{payload_kg}\"/></body>"
    );
    let patched = xml.replacen(anchor, &payload, 1);
    Ok(Arc::new(Model::from_xml_str(&patched, "blimp-with-payload")?))
}

/// b = 1 with a 0.5 kg payload: the blimp sinks at the terminal velocity of
/// its new weight.
pub fn payload_sink(model: &Arc<Model>) -> Result<Scenario, PhysicsError> {
    let heavy = with_payload(model, PAYLOAD_KG)?;
    let b = blimp_with(&heavy, 1.0, WindConfig::default())?;
    Ok(settled_vertical_speed(b, "payload_sink")?.with("payload_kg", PAYLOAD_KG))
}

/// The plugin's side force on a blimp moving sideways at 1 m/s (level, no
/// rotation, still air) against 1/2 rho v^2 CdA_broadside: the viscous
/// cross-flow's formula, exactly.
pub fn sway_crossflow_drag(model: &Arc<Model>) -> Result<Scenario, PhysicsError> {
    let mut b = blimp_with(model, 1.0, WindConfig::default())?;
    let v = 1.0;
    let force = b.plugin_force_at_velocity([0.0, v, 0.0], [0.0; 3])?;
    let area = broadside_drag_area_m2(&b)?;
    let expected = 0.5 * b.params().density_kg_m3 * v * v * area;
    Ok(Scenario::new("sway_crossflow_drag", -force[1], expected, "N", 1e-9 * expected)
        .with("speed_mps", v)
        .with("drag_area_m2", area))
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Axis {
    Surge,
    Sway,
    Yaw,
}

/// The envelope alone (centre of mass at its centre, helium + fabric mass,
/// no gravity), with the same semi-axes and air density as `model`.
pub fn envelope_model(model: &Arc<Model>, dt_s: f64) -> Result<(Arc<Model>, AddedMass), PhysicsError> {
    let blimp = Blimp::new(Arc::clone(model), &BlimpConfig::default())?;
    let [a, b] = blimp.params().hull_semi_axes_m;
    let rho = blimp.params().density_kg_m3;
    let xml = format!(
        r#"<mujoco model="envelope-alone">
  <option timestep="{dt_s}" gravity="0 0 0" density="0" integrator="Euler"><flag contact="disable"/></option>
  <custom><numeric name="air_density" data="{rho}"/></custom>
  <worldbody>
    <body name="hull" pos="0 0 100">
      <freejoint name="root"/>
      <geom name="envelope" type="ellipsoid" size="{a} {b} {b}" mass="4.62" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>"#
    );
    let m = Model::from_xml_str(&xml, "envelope-alone")?;
    Ok((Arc::new(m), AddedMass::spheroid(a, b, rho)?))
}

/// One plugin step of a lone envelope: `wrench_body` = [force; moment] in
/// body axes at its centre, through qfrc_applied, then the exact
/// added-mass solve.
fn envelope_step(data: &mut Data, solver: &mut AddedMassSolver, wrench_body: [f64; 6]) -> Result<(), PhysicsError> {
    data.step1()?;
    let rot = BodyToWorld::from_matrix(data.xmat(1));
    let f = rot.to_world([wrench_body[0], wrench_body[1], wrench_body[2]]);
    {
        let q = data.qfrc_applied_mut();
        q[..3].copy_from_slice(&f);
        q[3..6].copy_from_slice(&wrench_body[3..6]);
    }
    data.fwd_actuation()?;
    solver.apply(data, &rot, [0.0; 3])?;
    data.step2()?;
    Ok(())
}

/// A known force (or yaw moment) on the lone envelope from rest, in an
/// oblique attitude so the frame changes are exercised: the initial
/// acceleration (velocity after one step / dt) against F / (m + k rho V).
pub fn envelope_added_mass(model: &Arc<Model>, axis: Axis) -> Result<Scenario, PhysicsError> {
    let dt = 1e-3;
    let (env, am) = envelope_model(model, dt)?;
    let hull = env.id(ObjType::Body, "hull")?;
    let mass = env.body_mass_kg(hull);
    let izz = env.body_inertia(hull)[2];
    let mut data = Data::new(Arc::clone(&env))?;
    // Yaw 30 deg, pitch 10 deg, roll 5 deg.
    let q = quat_zyx(30f64.to_radians(), 10f64.to_radians(), 5f64.to_radians());
    data.qpos_mut()[3..7].copy_from_slice(&q);
    let mut solver = AddedMassSolver::new(am, env.nv());
    let (force_n, torque_nm) = (10.0, 2.0);
    let wrench = match axis {
        Axis::Surge => [force_n, 0.0, 0.0, 0.0, 0.0, 0.0],
        Axis::Sway => [0.0, force_n, 0.0, 0.0, 0.0, 0.0],
        Axis::Yaw => [0.0, 0.0, 0.0, 0.0, 0.0, torque_nm],
    };
    envelope_step(&mut data, &mut solver, wrench)?;
    let rot = BodyToWorld::from_quat_wxyz(q);
    let qvel = data.qvel();
    let a_body = rot.to_body([qvel[0] / dt, qvel[1] / dt, qvel[2] / dt]);
    let alpha = qvel[5] / dt;
    let rho_v = am.fluid_mass_kg;
    let k = am.factors;
    Ok(match axis {
        Axis::Surge => {
            let expected = force_n / (mass + k.k1 * rho_v);
            Scenario::new("surge_added_mass", a_body[0], expected, "m/s^2", 1e-9 * expected)
                .with("force_n", force_n)
                .with("body_mass_kg", mass)
                .with("added_mass_kg", k.k1 * rho_v)
                .with("k1", k.k1)
        }
        Axis::Sway => {
            let expected = force_n / (mass + k.k2 * rho_v);
            Scenario::new("sway_added_mass", a_body[1], expected, "m/s^2", 1e-9 * expected)
                .with("force_n", force_n)
                .with("body_mass_kg", mass)
                .with("added_mass_kg", k.k2 * rho_v)
                .with("k2", k.k2)
        }
        Axis::Yaw => {
            let added = k.k_rot * am.fluid_inertia_kgm2;
            let expected = torque_nm / (izz + added);
            Scenario::new("yaw_added_inertia", alpha, expected, "rad/s^2", 1e-9 * expected)
                .with("torque_nm", torque_nm)
                .with("body_izz_kgm2", izz)
                .with("added_inertia_kgm2", added)
                .with("k_rot", k.k_rot)
        }
    })
}

fn quat_zyx(yaw: f64, pitch_nose_down: f64, roll: f64) -> [f64; 4] {
    let (cy, sy) = ((yaw / 2.0).cos(), (yaw / 2.0).sin());
    let (cp, sp) = ((pitch_nose_down / 2.0).cos(), (pitch_nose_down / 2.0).sin());
    let (cr, sr) = ((roll / 2.0).cos(), (roll / 2.0).sin());
    [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy]
}

/// The lone envelope coasting at an angle of attack with no force: the
/// Munk moment makes it tumble towards broadside, but body + fluid kinetic
/// energy 1/2 nu^T (M_RB + M_A) nu must stay constant. Euler integration
/// drifts the energy in proportion to dt, so the relative change after 20 s
/// is measured at dt = 1 ms and 0.5 ms and extrapolated to dt -> 0
/// (Richardson, 2 E(dt/2) - E(dt)); a wrong Munk/Coriolis term would leave
/// a drift that does not vanish.
pub fn added_mass_energy(model: &Arc<Model>) -> Result<Scenario, PhysicsError> {
    let (coarse, rate) = energy_change(model, 1e-3)?;
    let (fine, _) = energy_change(model, 5e-4)?;
    let extrapolated = 2.0 * fine - coarse;
    Ok(Scenario::new("added_mass_energy", extrapolated, 0.0, "1", 1e-4)
        .with("energy_change_dt_1ms", coarse)
        .with("energy_change_dt_0_5ms", fine)
        .with("max_pitch_rate_rad_s", rate)
        .with("duration_s", 20.0))
}

/// Relative kinetic-energy change of the coasting envelope after 20 s at
/// step `dt`, and the largest pitch rate on the way (rad/s).
pub fn energy_change(model: &Arc<Model>, dt: f64) -> Result<(f64, f64), PhysicsError> {
    let (env, am) = envelope_model(model, dt)?;
    let hull = env.id(ObjType::Body, "hull")?;
    let mass = env.body_mass_kg(hull);
    let inertia = env.body_inertia(hull);
    let mut data = Data::new(Arc::clone(&env))?;
    data.qvel_mut()[..6].copy_from_slice(&[2.0, 0.0, 0.4, 0.0, 0.0, 0.05]);
    let mut solver = AddedMassSolver::new(am, env.nv());
    let d = am.diag;
    let energy = |data: &Data| {
        let q = &data.qpos()[3..7];
        let rot = BodyToWorld::from_quat_wxyz([q[0], q[1], q[2], q[3]]);
        let v = data.qvel();
        let vb = rot.to_body([v[0], v[1], v[2]]);
        (0..3)
            .map(|i| 0.5 * (mass + d[i]) * vb[i] * vb[i] + 0.5 * (inertia[i] + d[3 + i]) * v[3 + i] * v[3 + i])
            .sum::<f64>()
    };
    let e0 = energy(&data);
    let mut max_rate: f64 = 0.0;
    for _ in 0..(20.0 / dt).round() as usize {
        envelope_step(&mut data, &mut solver, [0.0; 6])?;
        max_rate = max_rate.max(data.qvel()[4].abs());
    }
    Ok((energy(&data) / e0 - 1.0, max_rate))
}

/// Axial drag area at zero incidence, m^2: the hull's CD0 on its frontal
/// area, the four fixed fins' zero-angle drag and every appendage.
pub fn axial_drag_area_m2(blimp: &Blimp) -> Result<f64, PhysicsError> {
    let p = blimp.params();
    let a = physical_aero(blimp)?;
    let items: f64 = blimp.drag_items().iter().map(|i| i.cda_m2).sum();
    Ok(a.hull_cd0 * p.hull_frontal_area_m2 + 4.0 * a.fin.area_m2 * a.fin.cd.eval(0.0) + items)
}

/// Thrust falls with inflow: in cruise at full speed, the thrust the
/// plugin applies against T_max (1 - u/V0) at the propellers' own inflow.
pub fn thrust_inflow_lapse(model: &Arc<Model>) -> Result<Scenario, PhysicsError> {
    let mut b = blimp_with(model, 1.0, WindConfig::default())?;
    let states = fly(&mut b, [0.0, 0.0, -1.0, 1.0], 60.0)?;
    let last = states.last().unwrap();
    let a = b.params().actuators;
    let inflow = b.propeller_inflow_mps()[0];
    let expected = a.main_thrust_max_n * (1.0 - inflow / a.prop_zero_thrust_inflow_mps);
    Ok(Scenario::new("thrust_inflow_lapse", last.thrusts_n[0], expected, "N", 1e-6 * expected)
        .with("inflow_mps", inflow)
        .with("static_thrust_n", a.main_thrust_max_n))
}

/// No commands in a steady 1 m/s wind: the ground speed after 300 s
/// against the wind speed less the analytic lag of pure quadratic axial
/// drag from rest, 1 / (1/w + k t / m_eff) (it closes only like 1/t).
pub fn wind_drift(model: &Arc<Model>) -> Result<Scenario, PhysicsError> {
    let wind_mps = 1.0;
    let secs = 300.0;
    let wind = WindConfig { mean_mps: [wind_mps, 0.0, 0.0], ..WindConfig::default() };
    let mut b = blimp_with(model, 1.0, wind)?;
    let m_eff = model.total_mass_kg() + b.added_mass().diag[0];
    let k = 0.5 * b.params().density_kg_m3 * axial_drag_area_m2(&b)?;
    let states = fly(&mut b, [0.0; 4], secs)?;
    let v = states.last().unwrap().velocity_world_mps;
    let ground = v[0].hypot(v[1]);
    let lag = 1.0 / (1.0 / wind_mps + k * secs / m_eff);
    Ok(Scenario::new("wind_drift", ground, wind_mps - lag, "m/s", 0.03)
        .with("wind_mps", wind_mps)
        .with("duration_s", secs)
        .with("analytic_lag_mps", lag))
}

/// The 40 s manoeuvre of the dt convergence test: every channel, servo
/// sweeps across both trims, forward and reverse thrust, in gusty wind.
pub const CONVERGENCE_SCHEDULE: [[f64; 4]; 4] =
    [[0.0, 0.0, -1.0, 1.0], [0.3, 0.5, -0.5, 0.6], [-0.3, -0.5, 0.75, -0.5], [0.0, 0.0, 0.0, 0.0]];

/// Flies the convergence manoeuvre at physics step `dt_s`.
pub fn convergence_run(model: &Arc<Model>, dt_s: f64) -> Result<Vec<BlimpState>, PhysicsError> {
    let wind = WindConfig { mean_mps: [0.5, 0.3, 0.0], turbulence: true, turbulence_w20_mps: None, seed: 1 };
    let mut b = Blimp::new(Arc::clone(model), &BlimpConfig { wind, physics_dt_s: Some(dt_s), ..Default::default() })?;
    b.reset(START, 0.0, 0)?;
    let mut out = Vec::new();
    for command in CONVERGENCE_SCHEDULE {
        out.extend(fly(&mut b, command, 10.0)?);
    }
    Ok(out)
}

/// Largest position gap (m), yaw gap (deg) and roll/pitch gap (deg)
/// between two runs, and the path length of the first (m).
pub fn trajectory_gap(a: &[BlimpState], b: &[BlimpState]) -> (f64, f64, f64, f64) {
    let wrap = |x: f64| (x + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    let (mut pos, mut yaw, mut tilt, mut path) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        let d = (0..3).map(|i| (x.position_m[i] - y.position_m[i]).powi(2)).sum::<f64>().sqrt();
        pos = pos.max(d);
        yaw = yaw.max(wrap(x.yaw_rad - y.yaw_rad).abs().to_degrees());
        tilt = tilt.max((x.pitch_rad - y.pitch_rad).abs().max((x.roll_rad - y.roll_rad).abs()).to_degrees());
        if k > 0 {
            path += (0..3).map(|i| (x.position_m[i] - a[k - 1].position_m[i]).powi(2)).sum::<f64>().sqrt();
        }
    }
    (pos, yaw, tilt, path)
}

/// The model's step against half of it on the convergence manoeuvre:
/// position within 0.5 % of the distance flown, yaw within 1 deg.
pub fn dt_convergence(model: &Arc<Model>) -> Result<(Scenario, Scenario), PhysicsError> {
    let dt = model.timestep_s();
    let full = convergence_run(model, dt)?;
    let half = convergence_run(model, dt / 2.0)?;
    let (pos, yaw, tilt, path) = trajectory_gap(&full, &half);
    let position = Scenario::new("dt_convergence_position", pos, 0.0, "m", 0.005 * path)
        .with("dt_s", dt)
        .with("path_m", path)
        .with("roll_pitch_gap_deg", tilt);
    let yaw = Scenario::new("dt_convergence_yaw", yaw, 0.0, "deg", 1.0).with("dt_s", dt);
    Ok((position, yaw))
}
