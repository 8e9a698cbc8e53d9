//! `physics-check` on a plant with the Gazebo terms: each of the authors'
//! plugin terms, run through the whole force stage, against the plugin's
//! formula worked by hand here (or gazebo-vehicle.md's table, "gv"), and
//! the model's mass properties against the authors' composite.

use super::check::Scenario;
use super::gazebo::authors_test;
use super::{Blimp, BlimpConfig, BuoyancyRule, PhysicsError};
use crate::mujoco::Model;
use std::sync::Arc;

/// The scenario names, in report order.
pub const GAZEBO_SCENARIOS: [&str; 8] = [
    "gz_mass_kg",
    "gz_cg_below_cb_m",
    "gz_cg_ahead_of_cb_m",
    "gz_hull_normal_force",
    "gz_elevator_force",
    "gz_motor_thrust",
    "gz_buoyancy_heavy",
    "gz_buoyancy_light",
];

const HULL_Z_M: f64 = 100.0;

fn blimp(model: &Arc<Model>, b: f64, rule: BuoyancyRule) -> Result<Blimp, PhysicsError> {
    Blimp::new(Arc::clone(model), &BlimpConfig { buoyancy_level: b, buoyancy_rule: rule, ..Default::default() })
}

fn deg(d: f64) -> f64 {
    d.to_radians()
}

/// finliftdrag's thinned density at a link altitude.
fn rho_alt(z_m: f64) -> f64 {
    1.2041 / (1.0 + 0.02 * z_m / 304.8)
}

pub fn run_one(model: &Arc<Model>, name: &str) -> Result<Vec<Scenario>, PhysicsError> {
    Ok(vec![match name {
        "gz_mass_kg" => Scenario::new("gz_mass_kg", model.total_mass_kg(), authors_test::VEHICLE_MASS_KG, "kg", 1e-3),
        "gz_cg_below_cb_m" | "gz_cg_ahead_of_cb_m" => {
            let b = blimp(model, 1.0, BuoyancyRule::LiftRatio)?;
            let cg = b.centre_of_gravity_m();
            let cb = b.state().position_m;
            // gv 2.1: 0.032 m ahead of and 0.320 m below the hull centre.
            if name == "gz_cg_below_cb_m" {
                Scenario::new(name, cb[2] - cg[2], 0.320, "m", 1e-3)
            } else {
                Scenario::new(name, cg[0] - cb[0], 0.032, "m", 1e-3)
            }
        }
        "gz_hull_normal_force" => hull_normal_force(model)?,
        "gz_elevator_force" => elevator_force(model)?,
        "gz_motor_thrust" => motor_thrust(model)?,
        "gz_buoyancy_heavy" => buoyancy(model, "gz_buoyancy_heavy", 0.93, -7.30)?,
        "gz_buoyancy_light" => buoyancy(model, "gz_buoyancy_light", 1.07, 4.07)?,
        other => {
            return Err(PhysicsError::InvalidConfig(format!(
                "unknown scenario '{other}' for a Gazebo plant; known: {GAZEBO_SCENARIOS:?}"
            )))
        }
    }])
}

/// Both radial hull points at 10 deg of crossflow and 3 m/s, level: the
/// force normal to the hull axis against cl q A cos(a) + cd q A sin(a) per
/// point, with the plugin's cl = cla a, cd = cw0 + cda a (a below stall) and
/// its derived slopes (gv 5.3: 9.94 N at 101 m).
fn hull_normal_force(model: &Arc<Model>) -> Result<Scenario, PhysicsError> {
    let mut b = blimp(model, 1.0, BuoyancyRule::LiftRatio)?;
    b.reset([0.0, 0.0, HULL_Z_M], 0.0, 0)?;
    let (a, v) = (deg(10.0), 3.0);
    b.plugin_force_at_velocity([v * a.cos(), 0.0, -v * a.sin()], [0.0; 3])?;
    let forces = b.liftdrag_forces();
    let normal: f64 = forces.iter().filter(|(n, _)| n.starts_with("hull_lift")).map(|(_, f)| f.force_n[2]).sum::<f64>();
    let q = 0.5 * rho_alt(HULL_Z_M) * v * v;
    let stall = deg(22.0);
    let cla = 1.2 / stall;
    let per_point = |cw0: f64| {
        let cda = (0.6 - cw0) / stall;
        (cla * a * a.cos() + (cw0 + cda * a) * a.sin()) * q * 1.57
    };
    let expected = per_point(0.08) + per_point(0.0);
    Ok(Scenario::new("gz_hull_normal_force", normal, expected, "N", 1e-6).with("alpha_deg", 10.0).with("speed_mps", v))
}

/// The elevator flaps deflected 22 deg (eta = 22/45) in level flight at
/// 3 m/s: the tail's vertical force against 2 cl1 q A (each flap at its
/// stall angle, no sweep; gv 5.3: 3.44 N), pushing the tail down.
fn elevator_force(model: &Arc<Model>) -> Result<Scenario, PhysicsError> {
    let mut b = blimp(model, 1.0, BuoyancyRule::LiftRatio)?;
    b.reset_with_command([0.0, 0.0, HULL_Z_M], 0.0, 0, [0.0, 22.0 / 45.0, 0.0, 0.0])?;
    let v = 3.0;
    b.plugin_force_at_velocity([v, 0.0, 0.0], [0.0; 3])?;
    let down: f64 = -b
        .liftdrag_forces()
        .iter()
        .filter(|(n, _)| *n == "flap_left" || *n == "flap_right")
        .map(|(_, f)| f.force_n[2])
        .sum::<f64>();
    let expected = 2.0 * 2.0 * 0.5 * rho_alt(HULL_Z_M) * v * v * 0.16;
    Ok(Scenario::new("gz_elevator_force", down, expected, "N", 1e-3).with("flap_deg", 22.0))
}

/// Both main motors settled at delta = 0.4: k (50 delta)^2 each with
/// rotors' motorConstant 3.71178707e-3 (gv 3.2: 2.97 N together).
fn motor_thrust(model: &Arc<Model>) -> Result<Scenario, PhysicsError> {
    let mut b = blimp(model, 1.0, BuoyancyRule::LiftRatio)?;
    b.reset_with_command([0.0, 0.0, HULL_Z_M], 0.0, 0, [0.0, 0.0, 0.0, 0.4])?;
    b.step_control([0.0, 0.0, 0.0, 0.4], 0.1)?;
    let t = b.state().thrusts_n;
    let expected = 2.0 * 3.71178707e-3 * (50.0f64 * 0.4).powi(2);
    Ok(Scenario::new("gz_motor_thrust", t[0] + t[1], expected, "N", 1e-6).with("delta", 0.4))
}

/// The authors' test at buoyancy level `b`, base_link at 100 m: lift minus
/// weight against gv 4's table (the dynamicvolume formula with m_He =
/// 10 - 8.277 b and the double-counted helium).
fn buoyancy(model: &Arc<Model>, name: &str, level: f64, net_n: f64) -> Result<Scenario, PhysicsError> {
    let mut b = blimp(model, level, BuoyancyRule::AuthorsTest)?;
    // The hull centre sits 1.15 m above base_link.
    b.reset([0.0, 0.0, 101.15], 0.0, 0)?;
    Ok(Scenario::new(name, b.lift_n() - b.weight_n(), net_n, "N", 0.01).with("buoyancy_level", level))
}
