//! Which form of each plugin term a plant uses. A plant is a model file plus
//! the terms its `<custom><text name="plant_terms">` selects; the same
//! pipeline runs every plant.
//!
//! `plant_terms` is a space-separated list of `term=form` pairs; a term the
//! list leaves out takes the physical form, so a model without the text is
//! the physical plant (`models/blimp.xml` spells every term out).

use super::PhysicsError;
use crate::mujoco::Model;
use serde::Serialize;

/// Buoyancy.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BuoyancyForm {
    /// A net lift (`buoyancy_lift_n` at level 1) at the centre of buoyancy.
    Lift,
    /// The authors' dynamicvolume plugin: (rho(T) V(T) - m_He) g, with the
    /// helium mass the test set for the buoyancy level.
    GazeboDynamicvolume,
}

/// Hull, fin and flap aerodynamics.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AeroForm {
    /// Hull axial drag and viscous cross-flow with the separated aft body,
    /// appendage drag, flat-plate fins and flaps from tables.
    Physical,
    /// The authors' finliftdrag plugin at every `liftdrag` instance, bugs
    /// included (physics::gazebo).
    GazeboLiftdrag,
}

/// Main motors and tail rotor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MotorForm {
    /// Motor speed sqrt(|delta|), thrust falling with inflow, weaker in
    /// reverse.
    InflowLapse,
    /// rotors' motor model as the authors ran it: speed linear in the
    /// command, thrust k w|w| from the previous step's speed, reversible
    /// at full strength, no inflow.
    Gazebo,
}

/// Flap and stick servos.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ServoForm {
    /// MuJoCo position servos track the slew-limited setpoints.
    Dynamic,
    /// The joints are set to the slew-limited setpoints every physics step
    /// (ros_control's position interface under Gazebo): no servo lag.
    Kinematic,
}

/// Wind and turbulence.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum WindForm {
    /// Dryden gusts scaled by the mean wind and timed by the airspeed,
    /// averaged over the hull, with their inertial force.
    Dryden,
    /// The normwind plugin: Dryden at a fixed intensity and time scale,
    /// uniform over the vehicle, no inertial force.
    GazeboNormwind,
}

/// The selected form of every term.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct PlantTerms {
    pub buoyancy: BuoyancyForm,
    pub aero: AeroForm,
    /// The envelope's added mass (exact solve) and its Munk terms.
    pub added_mass: bool,
    pub motors: MotorForm,
    pub servos: ServoForm,
    pub wind: WindForm,
}

impl PlantTerms {
    pub const PHYSICAL: PlantTerms = PlantTerms {
        buoyancy: BuoyancyForm::Lift,
        aero: AeroForm::Physical,
        added_mass: true,
        motors: MotorForm::InflowLapse,
        servos: ServoForm::Dynamic,
        wind: WindForm::Dryden,
    };

    /// Parses a `plant_terms` text.
    pub fn parse(text: &str) -> Result<PlantTerms, PhysicsError> {
        let mut t = PlantTerms::PHYSICAL;
        let bad = |m: String| Err(PhysicsError::InvalidModel(format!("text 'plant_terms': {m}")));
        let mut seen: Vec<&str> = Vec::new();
        for pair in text.split_whitespace() {
            let Some((key, value)) = pair.split_once('=') else {
                return bad(format!("'{pair}' is not term=form"));
            };
            if seen.contains(&key) {
                return bad(format!("term '{key}' is given twice"));
            }
            seen.push(key);
            let choices: &[&str] = match key {
                "buoyancy" => &["lift", "gazebo_dynamicvolume"],
                "aero" => &["physical", "gazebo_liftdrag"],
                "added_mass" => &["spheroid", "off"],
                "motors" => &["inflow_lapse", "gazebo"],
                "servos" => &["dynamic", "kinematic"],
                "wind" => &["dryden", "gazebo_normwind"],
                other => {
                    return bad(format!(
                        "unknown term '{other}' (terms: buoyancy, aero, added_mass, motors, servos, wind)"
                    ))
                }
            };
            let Some(k) = choices.iter().position(|c| *c == value) else {
                return bad(format!("term '{key}' has no form '{value}' (forms: {})", choices.join(", ")));
            };
            let first = k == 0;
            match key {
                "buoyancy" => t.buoyancy = if first { BuoyancyForm::Lift } else { BuoyancyForm::GazeboDynamicvolume },
                "aero" => t.aero = if first { AeroForm::Physical } else { AeroForm::GazeboLiftdrag },
                "added_mass" => t.added_mass = first,
                "motors" => t.motors = if first { MotorForm::InflowLapse } else { MotorForm::Gazebo },
                "servos" => t.servos = if first { ServoForm::Dynamic } else { ServoForm::Kinematic },
                _ => t.wind = if first { WindForm::Dryden } else { WindForm::GazeboNormwind },
            }
        }
        Ok(t)
    }

    /// The terms a model selects (its `plant_terms` text; none: physical).
    pub fn from_model(model: &Model) -> Result<PlantTerms, PhysicsError> {
        match model.text("plant_terms") {
            Ok(text) => PlantTerms::parse(&text),
            Err(_) => Ok(PlantTerms::PHYSICAL),
        }
    }
}

/// The plant name a model declares (`<text name="plant">`), or "custom".
pub fn plant_name(model: &Model) -> String {
    model.text("plant").ok().filter(|s| !s.trim().is_empty()).unwrap_or_else(|| "custom".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_form_and_defaults_to_physical() {
        assert_eq!(PlantTerms::parse("").unwrap(), PlantTerms::PHYSICAL);
        let t = PlantTerms::parse(
            "buoyancy=gazebo_dynamicvolume aero=gazebo_liftdrag added_mass=off motors=gazebo servos=kinematic \
             wind=gazebo_normwind",
        )
        .unwrap();
        assert_eq!(t.buoyancy, BuoyancyForm::GazeboDynamicvolume);
        assert_eq!(t.aero, AeroForm::GazeboLiftdrag);
        assert!(!t.added_mass);
        assert_eq!(t.motors, MotorForm::Gazebo);
        assert_eq!(t.servos, ServoForm::Kinematic);
        assert_eq!(t.wind, WindForm::GazeboNormwind);
        let partial = PlantTerms::parse("motors=gazebo").unwrap();
        assert_eq!(partial, PlantTerms { motors: MotorForm::Gazebo, ..PlantTerms::PHYSICAL });
    }

    #[test]
    fn bad_texts_name_the_problem() {
        for (text, needle) in [
            ("buoyancy", "not term=form"),
            ("lift=gazebo", "unknown term 'lift'"),
            ("aero=bogus", "forms: physical, gazebo_liftdrag"),
            ("motors=gazebo motors=gazebo", "given twice"),
        ] {
            let e = PlantTerms::parse(text).unwrap_err().to_string();
            assert!(e.contains(needle) && e.contains("plant_terms"), "{text}: {e}");
        }
    }
}
