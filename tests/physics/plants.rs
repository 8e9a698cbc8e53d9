//! The two plants: selection by name, the Gazebo terms against the authors'
//! numbers through the whole pipeline, and the buoyancy rules.

use blimpsim::mujoco::Model;
use blimpsim::physics::plant::PlantSpec;
use blimpsim::physics::terms::{AeroForm, BuoyancyForm, MotorForm, PlantTerms, ServoForm, WindForm};
use blimpsim::physics::{check, gazebo, Blimp, BlimpConfig, BuoyancyRule};
use std::sync::Arc;

fn model(plant: PlantSpec) -> Arc<Model> {
    Arc::new(Model::from_xml_path(plant.model_path()).unwrap())
}

fn blimp(plant: PlantSpec, b: f64, rule: BuoyancyRule) -> Blimp {
    Blimp::new(model(plant), &BlimpConfig { buoyancy_level: b, buoyancy_rule: rule, ..Default::default() }).unwrap()
}

#[test]
fn each_plant_selects_its_terms_and_names_itself() {
    let p = blimp(PlantSpec::Physical, 1.0, BuoyancyRule::LiftRatio);
    assert_eq!(p.params().plant, "physical");
    assert_eq!(p.params().terms, PlantTerms::PHYSICAL);
    let g = blimp(PlantSpec::Gazebo, 1.0, BuoyancyRule::LiftRatio);
    assert_eq!(g.params().plant, "gazebo");
    let t = g.params().terms;
    assert_eq!(t.buoyancy, BuoyancyForm::GazeboDynamicvolume);
    assert_eq!(t.aero, AeroForm::GazeboLiftdrag);
    assert!(!t.added_mass);
    assert_eq!((t.motors, t.servos, t.wind), (MotorForm::Gazebo, ServoForm::Kinematic, WindForm::GazeboNormwind));
    assert_eq!(g.liftdrag_forces().len(), 10);
    assert!(p.liftdrag_forces().is_empty());
    // g = 9.8 and 150 Hz, as the coil test's world.
    assert_eq!(g.model().gravity(), [0.0, 0.0, -9.8]);
    assert!((g.timestep_s() - 1.0 / 150.0).abs() < 1e-15);
}

/// Every Gazebo scenario of physics-check passes: the composite mass and
/// CG, the hull points, elevator, motors and buoyancy against the plugin
/// formulas worked by hand.
#[test]
fn gazebo_physics_check_passes() {
    let report = check::run_all(&model(PlantSpec::Gazebo), |_| {}).unwrap();
    assert_eq!(report.model.plant, "gazebo");
    assert_eq!(report.scenarios.len(), blimpsim::physics::check_gazebo::GAZEBO_SCENARIOS.len());
    for s in &report.scenarios {
        assert!(s.pass, "{}: measured {} expected {} +- {}", s.name, s.measured, s.expected, s.tolerance);
    }
}

/// The composite inertia about the CG, from MuJoCo's own mass matrix of the
/// free joint at rest: gv 2.1's effective values (ODE's 1 kg m^2 per
/// lift-point link included).
#[test]
fn gazebo_composite_inertia_is_the_authors() {
    let b = blimp(PlantSpec::Gazebo, 1.0, BuoyancyRule::LiftRatio);
    // The free joint's rotational block is the composite inertia about the
    // hull origin (level: body axes = world axes); move it to the CG.
    let nv = b.model().nv();
    let m_full = b.data().full_mass_matrix();
    let mass = b.model().total_mass_kg();
    let cg = b.centre_of_gravity_m();
    let o = b.state().position_m;
    let r = [cg[0] - o[0], cg[1] - o[1], cg[2] - o[2]];
    let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    let i: Vec<Vec<f64>> = (0..3)
        .map(|a| {
            (0..3)
                .map(|c| {
                    let parallel = mass * (if a == c { r2 } else { 0.0 } - r[a] * r[c]);
                    m_full[(3 + a) * nv + 3 + c] - parallel
                })
                .collect()
        })
        .collect();
    // MuJoCo's tensor element xz is -sum m x z, gv's "+3.44".
    for (k, want) in [(0, 10.11), (1, 27.20), (2, 24.54)] {
        assert!((i[k][k] - want).abs() < 0.02, "I[{k}][{k}] = {} (want {want})", i[k][k]);
    }
    assert!((i[0][2] - 3.44).abs() < 0.02, "Ixz = {}", i[0][2]);
}

/// The paper protocol's buoyancy: the gazebo plant applies the authors'
/// net force, the physical plant the same fraction of its weight; strict
/// keeps the lift ratio.
#[test]
fn buoyancy_rules_on_both_plants() {
    for (b, net) in [(0.93, -7.30), (1.0, -1.61), (1.07, 4.07)] {
        let mut g = blimp(PlantSpec::Gazebo, b, BuoyancyRule::AuthorsTest);
        g.reset([0.0, 0.0, 101.15], 0.0, 0).unwrap();
        assert!((g.lift_n() - g.weight_n() - net).abs() < 0.01, "gazebo {b}: {}", g.lift_n() - g.weight_n());
        let p = blimp(PlantSpec::Physical, b, BuoyancyRule::AuthorsTest);
        let frac = (p.lift_n() - p.weight_n()) / p.weight_n();
        assert!((frac - gazebo::authors_test_net_fraction(b)).abs() < 1e-4, "physical {b}: {frac}");
        assert!((frac - net / (11.2795 * 9.8)).abs() < 2e-4);
        let strict = blimp(PlantSpec::Physical, b, BuoyancyRule::LiftRatio);
        assert!(
            (strict.lift_n() / blimp(PlantSpec::Physical, 1.0, BuoyancyRule::LiftRatio).lift_n() - b).abs() < 1e-12
        );
        let gs = blimp(PlantSpec::Gazebo, b, BuoyancyRule::LiftRatio);
        assert!((gs.lift_n() / gs.weight_n() - b).abs() < 1e-12);
    }
    // The dynamicvolume lift falls with altitude (V and rho both fall with T).
    let mut g = blimp(PlantSpec::Gazebo, 1.0, BuoyancyRule::AuthorsTest);
    g.reset([0.0, 0.0, 101.15], 0.0, 0).unwrap();
    let low = g.lift_n();
    g.reset([0.0, 0.0, 143.15], 0.0, 0).unwrap();
    assert!((g.lift_n() - low + 0.24).abs() < 0.03, "{}", g.lift_n() - low);
}

/// At rest, the authors' vehicle hangs nose-down: its CG is 0.032 m ahead of
/// the CB (gv 2.1: 5.7 deg). Let it settle with the flaps' own damping.
#[test]
fn gazebo_blimp_hangs_nose_down() {
    let mut g = blimp(PlantSpec::Gazebo, 1.0, BuoyancyRule::LiftRatio);
    let mut pitch = Vec::new();
    for _ in 0..600 {
        g.step_control([0.0; 4], 0.1).unwrap();
        pitch.push(g.state().pitch_rad.to_degrees());
    }
    // Undamped at rest: the pendulum swings about its equilibrium; the mean
    // over whole swings is the equilibrium.
    let mean = pitch.iter().sum::<f64>() / pitch.len() as f64;
    assert!((mean + 5.71).abs() < 0.6, "mean pitch {mean} deg");
}

#[test]
fn a_misspelt_plant_is_an_error() {
    let e = "gazeboo".parse::<PlantSpec>().unwrap_err();
    assert!(e.contains("unknown plant 'gazeboo'"), "{e}");
}

/// The gazebo vehicle measures its position at the top fixed fin's link
/// origin (the authors' odometry sensor "tail"), base (-2.50, 0, 1.98), i.e.
/// hull (-1.50, 0, 0.83) from the hull link at base (-1.00, 0, 1.15). The
/// task starts that point where it is told, level, and reports it; the
/// physical plant has no such sensor and reports its envelope centre.
#[test]
fn gazebo_position_is_measured_at_the_top_fin() {
    use blimpsim::env::blimp::BlimpDynamics;
    let mut g = blimp(PlantSpec::Gazebo, 1.0, BuoyancyRule::AuthorsTest);
    let r = g.position_sensor_offset_m().expect("gazebo has a position sensor");
    let hand = [-2.50 - -1.00, 0.0, 1.98 - 1.15];
    assert!(r.iter().zip(hand).all(|(a, b)| (a - b).abs() < 1e-12), "{r:?}");
    // Heading north (yaw 90 deg): the fin is 1.5 m south of the centre and
    // 0.83 m above it, so the centre starts 1.5 m north and 0.83 m below.
    let p = [10.0, -20.0, 100.0];
    BlimpDynamics::reset(&mut g, p, std::f64::consts::FRAC_PI_2, 0).unwrap();
    let centre = g.state().position_m;
    for (c, want) in centre.iter().zip([10.0, -18.5, 99.17]) {
        assert!((c - want).abs() < 1e-9, "centre {centre:?}");
    }
    let s = BlimpDynamics::state(&g);
    assert!(s.position_m.iter().zip(p).all(|(a, b)| (a - b).abs() < 1e-9), "{:?}", s.position_m);
    // Turning (full rudder and thrust for 20 s), the reported velocity is
    // the fin's: the reported position's displacement over one physics step.
    for _ in 0..200 {
        BlimpDynamics::step_control(&mut g, [1.0, 0.0, -1.0, 0.6], 0.1).unwrap();
    }
    let (a, dt) = (BlimpDynamics::state(&g), g.timestep_s());
    assert!(g.state().angular_velocity_body_rad_s[2] > 0.1, "not turning");
    BlimpDynamics::step_control(&mut g, [1.0, 0.0, -1.0, 0.6], dt).unwrap();
    let b = BlimpDynamics::state(&g);
    let centre_v = g.state().velocity_world_mps;
    let mut off = 0.0_f64;
    for (k, c) in centre_v.iter().enumerate() {
        let fd = (b.position_m[k] - a.position_m[k]) / dt;
        assert!((fd - b.velocity_world_mps[k]).abs() < 5e-3, "axis {k}: {fd} vs {}", b.velocity_world_mps[k]);
        off = off.max((b.velocity_world_mps[k] - c).abs());
    }
    // r x 1.5 m at the yaw rate: the fin's velocity is not the centre's.
    assert!(off > 0.1, "fin and centre velocities differ by {off} m/s only");
    let mut p = blimp(PlantSpec::Physical, 1.0, BuoyancyRule::LiftRatio);
    assert!(p.position_sensor_offset_m().is_none());
    BlimpDynamics::reset(&mut p, [1.0, 2.0, 50.0], 0.3, 0).unwrap();
    assert_eq!(BlimpDynamics::state(&p).position_m, p.state().position_m);
}

/// The gazebo model with an actuator latency of `latency_s` (numeric
/// `actuator_latency_s`), or the model file's own.
fn gazebo_with_latency(latency_s: Option<f64>) -> Blimp {
    let xml = std::fs::read_to_string(PlantSpec::Gazebo.model_path()).unwrap();
    let xml = match latency_s {
        None => xml,
        Some(l) => {
            let xml = regex_free_remove(&xml, "<numeric name=\"actuator_latency_s\"");
            xml.replacen("</custom>", &format!("  <numeric name=\"actuator_latency_s\" data=\"{l}\"/>\n  </custom>"), 1)
        }
    };
    let model = Arc::new(Model::from_xml_str(&xml, "blimp-gazebo-latency").unwrap());
    Blimp::new(model, &BlimpConfig { buoyancy_rule: BuoyancyRule::AuthorsTest, ..Default::default() }).unwrap()
}

/// Drops the line holding `needle` (the model's own latency, if any).
fn regex_free_remove(xml: &str, needle: &str) -> String {
    xml.lines().filter(|l| !l.contains(needle)).map(|l| format!("{l}\n")).collect()
}

/// An actuator latency delays the command by whole physics steps: the
/// elevator flaps (kinematic servos, 2 rad/s slew toward 45 deg x eta) under
/// a step to eta = 1 held 0.5 s move for 0.5 - L s, i.e. 2 (0.5 - L) rad,
/// and not at all until L has passed; without latency they reach 45 deg.
#[test]
fn actuator_latency_delays_the_command_by_whole_steps() {
    let flap = |b: &Blimp| b.state().flap_angles_rad[2].abs();
    let mut none = gazebo_with_latency(Some(0.0));
    none.step_control([0.0, 1.0, 0.0, 0.0], 0.5).unwrap();
    // Within a physics step a kinematic joint still moves by the step's
    // own forces (the flap's weight behind its hinge): a few microradians.
    assert!((flap(&none) - 45f64.to_radians()).abs() < 1e-5, "{}", flap(&none));
    let mut late = gazebo_with_latency(Some(0.2));
    late.step_control([0.0, 1.0, 0.0, 0.0], 0.1).unwrap();
    assert!(flap(&late) < 1e-5, "{}", flap(&late));
    assert_eq!(late.applied_command(), [0.0; 4]);
    late.step_control([0.0, 1.0, 0.0, 0.0], 0.4).unwrap();
    assert!((flap(&late) - 2.0 * 0.3).abs() < 1e-5, "{}", flap(&late));
    assert_eq!(late.applied_command(), [0.0, 1.0, 0.0, 0.0]);
    // A command issued at t is taken up at t + L even when the next one
    // comes first: 0.1 s pulses through a 0.2 s latency arrive in order.
    let mut pulses = gazebo_with_latency(Some(0.2));
    for eta in [1.0, -1.0, 0.0] {
        pulses.step_control([0.0, eta, 0.0, 0.0], 0.1).unwrap();
    }
    assert_eq!(pulses.applied_command(), [0.0, 1.0, 0.0, 0.0]);
    pulses.step_control([0.0, 0.0, 0.0, 0.0], 0.1).unwrap();
    assert_eq!(pulses.applied_command(), [0.0, -1.0, 0.0, 0.0]);
    // Not a whole number of 1/150 s steps: refused, naming the numeric.
    let xml = std::fs::read_to_string(PlantSpec::Gazebo.model_path()).unwrap();
    let xml = regex_free_remove(&xml, "<numeric name=\"actuator_latency_s\"");
    let bad = xml.replacen("</custom>", "  <numeric name=\"actuator_latency_s\" data=\"0.01\"/>\n  </custom>", 1);
    let model = Arc::new(Model::from_xml_str(&bad, "bad-latency").unwrap());
    let e = Blimp::new(model, &BlimpConfig::default()).unwrap_err().to_string();
    assert!(e.contains("actuator_latency_s"), "{e}");
}
