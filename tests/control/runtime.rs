//! Runtime base controllers in simple closed loops on the paper's linear
//! plants and the kinematic unicycle.

use crate::common::control::designs;
use blimpsim::control::eig::eigenvalues;
use blimpsim::control::lti::StateSpace;
use blimpsim::control::runtime::{AltitudeMode, SaturatedController, ASCEND_TRIM, DESCEND_TRIM};
use blimpsim::control::{DescendDesign, HinfBlimp, HinfBlimpOptions, HinfTurtle, PidBlimp, PidTurtle, YawLoop};
use blimpsim::env::{blimp_channels as ch, blimp_errors as be, turtle_actions, BaseController};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(2.0 * PI) - PI
}

/// Plain discrete recursion, optionally with the output clipped but the
/// state left alone (what a controller without anti-windup does).
struct Plain {
    k: StateSpace,
    x: DVector<f64>,
}
impl Plain {
    fn new(k: &StateSpace) -> Self {
        Self { k: k.clone(), x: DVector::zeros(k.nstates()) }
    }
    fn step(&mut self, e: &[f64]) -> DVector<f64> {
        let e = DVector::from_column_slice(e);
        let u = &self.k.c * &self.x + &self.k.d * &e;
        self.x = &self.k.a * &self.x + &self.k.b * &e;
        u
    }
}

#[test]
fn unsaturated_controller_is_the_linear_controller() {
    for kd in [&designs().yaw.kd, &designs().ascend.kd, &designs().turtle_omega.kd] {
        let p = kd.noutputs();
        let mut sat = SaturatedController::new(kd, &vec![-1e9; p], &vec![1e9; p]).unwrap();
        let mut plain = Plain::new(kd);
        for k in 0..300 {
            let e: Vec<f64> = (0..kd.ninputs()).map(|i| (0.05 * k as f64 + i as f64).sin()).collect();
            let a = sat.step(&e).to_vec();
            let b = plain.step(&e);
            for i in 0..p {
                assert!((a[i] - b[i]).abs() <= 1e-9 * b[i].abs().max(1e-3), "step {k}: {} vs {}", a[i], b[i]);
            }
        }
    }
}

#[test]
fn anti_windup_observers_are_stable() {
    let d = designs();
    for (kd, p) in [(&d.yaw.kd, 1), (&d.ascend.kd, 3), (&d.descend.kd, 3), (&d.turtle_v.kd, 1)] {
        let c = SaturatedController::new(kd, &vec![-1.0; p], &vec![1.0; p]).unwrap();
        let rho = eigenvalues(c.observer_matrix()).unwrap().iter().map(|z| z.norm()).fold(0.0, f64::max);
        let alpha = (-blimpsim::control::runtime::ANTIWINDUP_RATE_RAD_S * c.dt_s()).exp();
        assert!(rho < alpha, "A - LC spectral radius {rho} not below {alpha}");
    }
}

#[test]
fn anti_windup_bounds_a_pi_integrator() {
    // u = kp e + ki sum(e) dt as a discrete state space: A = 1 (a true
    // integrator), the textbook windup case.
    let (kp, ki, dt) = (2.0, 1.0, 0.1);
    let k = StateSpace::new_discrete(
        DMatrix::from_element(1, 1, 1.0),
        DMatrix::from_element(1, 1, ki * dt),
        DMatrix::from_element(1, 1, 1.0),
        DMatrix::from_element(1, 1, kp),
        dt,
    )
    .unwrap();
    let mut aw = SaturatedController::new(&k, &[-1.0], &[1.0]).unwrap();
    let mut plain = Plain::new(&k);
    for _ in 0..1000 {
        assert_eq!(aw.step(&[5.0])[0], 1.0);
        plain.step(&[5.0]);
    }
    assert!(plain.x[0] > 400.0, "the plain integrator winds up: {}", plain.x[0]);
    // The observer state settles where (I - A + LC) x = B e + L (u_sat - D e).
    let x = aw.state()[0];
    assert!(x.abs() < 50.0, "anti-windup integrator bounded: {x}");
    let turn = |f: &mut dyn FnMut() -> f64| (0..10000).position(|_| f() < 1.0).unwrap_or(10000);
    let n_aw = turn(&mut || aw.step(&[-0.2])[0]);
    let n_plain = turn(&mut || plain.step(&[-0.2])[0].clamp(-1.0, 1.0));
    assert!(n_aw <= 20, "anti-windup recovers in {n_aw} samples");
    assert!(n_plain > 100 * n_aw.max(1), "plain recovers in {n_plain}");
}

#[test]
fn saturated_paper_controllers_stay_bounded_and_recover() {
    // The yaw controller held at its rudder limit for 300 s, then an error
    // of the other sign: the command turns round at once and the state
    // settles at the observer's fixed point instead of drifting.
    let kd = &designs().yaw.kd;
    let mut aw = SaturatedController::new(kd, &[-1.0], &[1.0]).unwrap();
    let big = -1000.0; // u = K e saturates at +1 (K < 0 at low frequency)
    aw.step(&[big]); // strictly proper: the first command is 0
    for _ in 0..3000 {
        assert_eq!(aw.step(&[big])[0], 1.0);
    }
    let before = aw.state().clone();
    aw.step(&[big]);
    let drift = (aw.state() - &before).norm() / before.norm().max(1e-300);
    assert!(drift < 1e-3, "state still drifting after 300 s: {drift}");
    let n = (0..100).position(|_| aw.step(&[0.5])[0] < 1.0).unwrap_or(100);
    assert!(n <= 5, "left saturation after {n} samples");
}

/// Unicycle moved exactly over dt with constant v, omega.
fn unicycle(p: &mut [f64; 3], v: f64, w: f64, dt: f64) {
    if w.abs() < 1e-9 {
        p[0] += v * dt * p[2].cos();
        p[1] += v * dt * p[2].sin();
    } else {
        let th = p[2] + w * dt;
        p[0] += v / w * (th.sin() - p[2].sin());
        p[1] -= v / w * (th.cos() - p[2].cos());
        p[2] = th;
    }
}

fn turtle_errors(p: &[f64; 3], goal: (f64, f64)) -> [f64; 2] {
    let (dx, dy) = (goal.0 - p[0], goal.1 - p[1]);
    [(dx * dx + dy * dy).sqrt(), wrap(dy.atan2(dx) - p[2])]
}

/// Steps (100 Hz) to come within 0.1 m of each goal in turn; None if not within 20 s.
fn fly_turtle(c: &mut dyn BaseController, goals: &[(f64, f64)], omega_disturbance: f64) -> Option<Vec<usize>> {
    let mut p = [0.0, 0.0, 0.0];
    let mut steps = Vec::new();
    for &g in goals {
        c.reset();
        let n = (0..2000).position(|_| {
            let e = turtle_errors(&p, g);
            if e[0] < 0.1 {
                return true;
            }
            let a = c.command(&e);
            assert!(a.iter().all(|v| (-1.0..=1.0).contains(v)), "{a:?}");
            let v = turtle_actions::normalised_to_v(a[0]);
            let w = turtle_actions::normalised_to_omega(a[1]) + omega_disturbance;
            unicycle(&mut p, v, w, 0.01);
            false
        })?;
        steps.push(n);
    }
    Some(steps)
}

#[test]
fn turtle_controllers_reach_goals() {
    let goals = [(3.0, 4.0), (1.0, 5.0), (-2.0, 1.0), (0.0, -5.0), (0.3, -4.9), (5.0, 5.0)];
    let mut hinf = HinfTurtle::new(designs()).unwrap();
    let steps = fly_turtle(&mut hinf, &goals, 0.0).expect("H-infinity turtle reaches every goal");
    assert!(steps.iter().all(|&n| n < 600), "{steps:?}");
    let pid = fly_turtle(&mut PidTurtle, &goals, 0.0).expect("PID turtle reaches every goal");
    assert!(pid.iter().all(|&n| n < 600), "{pid:?}");
    // A constant turn-rate disturbance of 2 rad/s (an input disturbance).
    assert!(fly_turtle(&mut hinf, &goals, 2.0).is_some(), "H-infinity under input disturbance");
}

/// Yaw of the paper's model theta' = -20 deg/s * u(t - 0.65) with the delay exact:
/// 0.65 s is 6.5 samples, so each 0.1 s holds two 0.05 s pieces of delayed input.
fn fly_yaw(c: &mut dyn BaseController, yaw_error0: f64, seconds: f64) -> Vec<f64> {
    let dt = 0.1;
    let mut theta = 0.0;
    let target = yaw_error0;
    let mut history: Vec<f64> = Vec::new();
    let mut errors = Vec::new();
    let mut rate = 0.0;
    let delayed = |history: &Vec<f64>, t: f64| -> f64 {
        let idx = ((t - 0.65) / dt + 1e-9).floor();
        if idx < 0.0 {
            0.0
        } else {
            history[idx as usize]
        }
    };
    for k in 0..(seconds / dt) as usize {
        let err = wrap(target - theta);
        errors.push(err);
        let mut e = [0.0; be::LEN];
        e[be::YAW_ERROR_RAD] = err;
        e[be::YAW_RATE_RAD_S] = rate;
        history.push(c.command(&e)[ch::RUDDER]);
        let t0 = k as f64 * dt;
        let th0 = theta;
        // The paper's plant theta_NED' = -20 deg/s u_zeta, with theta the
        // heading clockwise from above; this project's yaw is counter-
        // clockwise (yaw = -theta_NED), so positive rudder raises it.
        for h in 0..2 {
            theta += (20.0f64).to_radians() * delayed(&history, t0 + 0.05 * h as f64) * 0.05;
        }
        rate = (theta - th0) / dt;
    }
    errors
}

/// The design on the plant it was designed for (the as-run gain is for the
/// authors' vehicle, not this model).
fn design_yaw(d: &blimpsim::control::PaperDesigns) -> HinfBlimp {
    HinfBlimp::with_options(d, HinfBlimpOptions { yaw: YawLoop::Design, ..Default::default() }).unwrap()
}

#[test]
fn yaw_controller_on_the_delayed_integrator() {
    for e0 in [1.0, -2.5] {
        let mut c = design_yaw(designs());
        let errs = fly_yaw(&mut c, e0, 120.0);
        let last = errs[errs.len() - 1].abs();
        assert!(last < 0.01 * e0.abs(), "yaw error after 120 s: {last}");
        let overshoot = errs.iter().map(|e| -e * e0.signum()).fold(0.0, f64::max);
        assert!(overshoot < 0.3 * e0.abs(), "overshoot {overshoot}");
        assert!(errs.iter().all(|e| e.abs() <= e0.abs() * 1.3));
    }
    // A design with a first-order Pade approximation copes with the true delay too.
    let o = blimpsim::control::SynthOptions { pade_order: 1, ..Default::default() };
    let d = blimpsim::control::synthesize_all_with(&o).unwrap();
    let errs = fly_yaw(&mut design_yaw(&d), 1.0, 120.0);
    assert!(errs.last().unwrap().abs() < 0.01);
}

/// The yaw loop as the authors' test ran it is the design with its input
/// scaled by the identified gain: the same error gives AS_RUN_YAW_GAIN times
/// the design's rudder while neither saturates, and saturates sooner.
#[test]
fn as_run_yaw_loop_is_the_design_scaled() {
    let d = designs();
    let (mut run, mut design) = (HinfBlimp::new(d).unwrap(), design_yaw(d));
    assert_eq!(run.options().yaw, YawLoop::AsRun);
    let mut e = [0.0; be::LEN];
    e[be::YAW_ERROR_RAD] = 0.05;
    for _ in 0..5 {
        let (a, b) = (run.command(&e)[ch::RUDDER], design.command(&e)[ch::RUDDER]);
        assert!(a.abs() < 1.0 && (a - blimpsim::control::AS_RUN_YAW_GAIN * b).abs() < 1e-9, "{a} vs {b}");
    }
    e[be::YAW_ERROR_RAD] = 1.0;
    let (mut a, mut b) = (0.0, 0.0);
    for _ in 0..20 {
        (a, b) = (run.command(&e)[ch::RUDDER], design.command(&e)[ch::RUDDER]);
    }
    assert!(a.abs() == 1.0 && b.abs() < 1.0, "as run {a}, design {b}");
}

#[test]
fn altitude_controllers_on_their_linear_plants() {
    // x = [-l, z]: (-l)' = B0 du, z' = B1 du; the controller sees e = r - y = [-l, -z] with
    // y = [l, z] and r = 0 (the waypoint), i.e. [-distance, altitude error].
    let d = designs();
    for (kd, b) in
        [(&d.ascend.kd, [[0.0, -5.0, 9.8], [-0.4, -0.77, 0.0]]), (&d.descend.kd, [[0.0, 5.0, -9.8], [-0.4, 0.77, 0.0]])]
    {
        let mut c = SaturatedController::new(kd, &[-1.0; 3], &[1.0; 3]).unwrap();
        let (mut l, mut z) = (60.0, -20.0); // 60 m to go, 20 m below the waypoint
        let mut saturated = false;
        for _ in 0..1200 {
            let du = c.step(&[-l, -z]).to_vec();
            saturated |= du.iter().any(|u| u.abs() == 1.0);
            let dl = -(b[0][0] * du[0] + b[0][1] * du[1] + b[0][2] * du[2]);
            let dz = b[1][0] * du[0] + b[1][1] * du[1] + b[1][2] * du[2];
            l += dl * 0.1;
            z += dz * 0.1;
        }
        assert!(saturated, "the test exercises saturation");
        // Within 2 % of the initial errors after 120 s; what remains decays
        // with the closed-loop pole near -eps that the pole shift leaves.
        assert!(l.abs() < 1.2 && z.abs() < 0.4, "after 120 s: l = {l}, z = {z}");
    }
}

#[test]
fn blimp_modes_trims_clamps_and_reset() {
    let mut c = HinfBlimp::new(designs()).unwrap();
    let errs = |dz: f64, yaw: f64| {
        let mut e = [0.0; be::LEN];
        e[be::PLANAR_DISTANCE_M] = 30.0;
        e[be::ALTITUDE_ERROR_M] = dz;
        e[be::YAW_ERROR_RAD] = yaw;
        e
    };
    let mut first = Vec::new();
    for k in 0..200 {
        let dz = if k < 100 { 6.0 } else { -6.0 };
        let u = c.command(&errs(dz, 0.3));
        assert!(u.iter().all(|v| (-1.0..=1.0).contains(v)));
        let t = if k < 100 { &ASCEND_TRIM } else { &DESCEND_TRIM };
        assert_eq!(c.mode(), Some(if k < 100 { AltitudeMode::Ascend } else { AltitudeMode::Descend }));
        for (i, v) in u.iter().enumerate() {
            assert!(*v >= t.lo[i] && *v <= t.hi[i], "step {k} channel {i}: {v}");
        }
        if k < 100 {
            assert!(u[ch::SERVO] <= -0.5 && u[ch::THRUST] > 0.0);
        } else {
            assert!(u[ch::SERVO] >= 0.5 && u[ch::THRUST] < 0.0);
        }
        first.push(u);
    }
    // Zero relative altitude counts as ascend.
    c.command(&errs(0.0, 0.0));
    assert_eq!(c.mode(), Some(AltitudeMode::Ascend));
    // reset() clears everything: the same inputs give the same outputs.
    c.reset();
    assert_eq!(c.mode(), None);
    for (k, u0) in first.iter().enumerate() {
        let dz = if k < 100 { 6.0 } else { -6.0 };
        assert_eq!(&c.command(&errs(dz, 0.3)), u0, "step {k} after reset");
    }
    // As in the original, each mode keeps its own state, frozen while the
    // other mode runs: 100 ascend steps, 50 descend steps, then ascend again
    // continues exactly where 100 ascend steps alone left it.
    let mut a = HinfBlimp::new(designs()).unwrap();
    let mut b = HinfBlimp::new(designs()).unwrap();
    for _ in 0..100 {
        a.command(&errs(4.0, 0.0));
        b.command(&errs(4.0, 0.0));
    }
    for _ in 0..50 {
        a.command(&errs(-4.0, 0.0));
    }
    let mut differs_from_fresh = false;
    let mut fresh = HinfBlimp::new(designs()).unwrap();
    for _ in 0..20 {
        let (ua, ub, uf) = (a.command(&errs(4.0, 0.0)), b.command(&errs(4.0, 0.0)), fresh.command(&errs(4.0, 0.0)));
        for i in [ch::ELEVATOR, ch::SERVO, ch::THRUST] {
            assert_eq!(ua[i], ub[i]);
            differs_from_fresh |= ua[i] != uf[i];
        }
    }
    assert!(differs_from_fresh, "the frozen state must matter");
    // Non-finite errors give finite, clamped commands.
    let mut e = errs(f64::NAN, f64::INFINITY);
    e[be::PLANAR_DISTANCE_M] = f64::NAN;
    assert!(c.command(&e).iter().all(|v| v.is_finite() && v.abs() <= 1.0));
}

/// The authors' sign conventions: positive yaw error (target to the left)
/// needs positive rudder (left turn); the blimp below the waypoint (goal
/// above) raises thrust in the ascend mode, the original's sign of the gain
/// from altitude error to thrust (the logs: more thrust when the target is
/// above).
#[test]
fn hinf_signs_are_the_originals() {
    let mut c = HinfBlimp::new(designs()).unwrap();
    let mut e = [0.0; be::LEN];
    e[be::YAW_ERROR_RAD] = 0.2;
    e[be::PLANAR_DISTANCE_M] = 30.0;
    for _ in 0..5 {
        assert!(c.command(&e)[ch::RUDDER] > 0.0);
    }
    // Ascend controller, unclamped: the thrust deviation after a held
    // altitude error, goal 3 m above against level with the goal.
    let run = |dz: f64| {
        let mut k = SaturatedController::without_antiwindup(&designs().ascend.kd, &[-1e9; 3], &[1e9; 3]).unwrap();
        let mut du = vec![0.0; 3];
        for _ in 0..100 {
            // e = [-planar distance, blimp altitude - goal altitude]
            du = k.step(&[-30.0, -dz]).to_vec();
        }
        du
    };
    let (above, level) = (run(3.0), run(0.0));
    assert!(above[2] > level[2], "thrust with the goal 3 m above {} vs level {}", above[2], level[2]);
    // ... and the elevator climbs (positive) and the stick steepens.
    assert!(above[0] > level[0] && above[1] > level[1], "{above:?} vs {level:?}");
}

#[test]
fn descend_design_options() {
    let d = designs();
    let e = {
        let mut e = [0.0; be::LEN];
        e[be::PLANAR_DISTANCE_M] = 30.0;
        e[be::ALTITUDE_ERROR_M] = -6.0;
        e
    };
    let mut authors = HinfBlimp::new(d).unwrap();
    let mut paper =
        HinfBlimp::with_options(d, HinfBlimpOptions { descend: DescendDesign::PaperModel, ..Default::default() })
            .unwrap();
    let (mut ua, mut up) = (Vec::new(), Vec::new());
    for _ in 0..30 {
        (ua, up) = (authors.command(&e), paper.command(&e));
    }
    assert_eq!(authors.mode(), Some(AltitudeMode::Descend));
    assert_ne!(ua, up, "the two descend designs differ");
    for u in [&ua, &up] {
        assert!(u[ch::SERVO] >= 0.5 && u[ch::THRUST] <= -0.4);
    }
}

/// Anti-windup off (the default, the paper's) lets the state run on under
/// saturation; on, the observer keeps it bounded: a held large error gives
/// different commands once the output has been clipped for a while.
#[test]
fn antiwindup_option_changes_saturated_runs() {
    let d = designs();
    let mut e = [0.0; be::LEN];
    e[be::PLANAR_DISTANCE_M] = 80.0;
    e[be::ALTITUDE_ERROR_M] = 30.0;
    e[be::YAW_ERROR_RAD] = 1.5;
    let mut plain = HinfBlimp::new(d).unwrap();
    let mut aw = HinfBlimp::with_options(d, HinfBlimpOptions { antiwindup: true, ..Default::default() }).unwrap();
    let mut differ = false;
    for _ in 0..600 {
        let (a, b) = (plain.command(&e), aw.command(&e));
        differ |= a != b;
    }
    assert!(differ);
    // Back to a small error: the wound-up plain controller needs longer to
    // leave the clamp than the anti-windup one.
    e[be::YAW_ERROR_RAD] = -0.05;
    let first_unsaturated = |c: &mut HinfBlimp| (0..600).position(|_| c.command(&e)[ch::RUDDER].abs() < 1.0);
    let (p, a) = (first_unsaturated(&mut plain), first_unsaturated(&mut aw));
    assert!(a.unwrap_or(600) <= p.unwrap_or(600), "anti-windup {a:?} vs plain {p:?}");
}

#[test]
fn pid_blimp_matches_hand_computation() {
    // The original code's PID on its noisy scaled observation.
    let mut c = PidBlimp::new();
    let mut e = [0.0; be::LEN];
    e[be::PLANAR_DISTANCE_M] = 30.0; // the PID reads only the observation
    e[be::ALTITUDE_ERROR_M] = -5.0;
    e[be::YAW_ERROR_RAD] = 0.4;
    e[be::YAW_RATE_RAD_S] = 0.1;
    e[be::OBS_ALTITUDE] = -0.05; // blimp 5 m above the waypoint
    e[be::OBS_DISTANCE] = 2.0 * 20.0 / (100.0 * 3f64.sqrt()) - 1.0; // 20 m (3-D)
    e[be::OBS_YAW] = 0.4 / PI;
    let u = c.command(&e);
    // The derivative is the NED gyro rate in deg/s (LibrePilot's GyroState).
    let (ey, dey) = (0.4 / PI, -0.1f64.to_degrees());
    let rudder = 0.5 * (10.0 * ey + 0.001 * (ey * 0.1) + 0.01 * dey);
    let ez: f64 = -0.05;
    let elevator = 2.0 * (6.0 * ez + 0.02 * ez * 0.1) + 0.005;
    let servo: f64 = (2.0 * (3.0 * ez + 0.01 * ez * 0.1) - 1.0).max(-1.0);
    let thrust = 0.2 + 0.01848 * 20.0;
    for (got, want) in u.iter().zip([rudder, elevator, servo, thrust]) {
        assert!((got - want).abs() < 1e-4, "{u:?}");
    }
    // The thrust law is 0.2 + 0.01848 d3D: 0.4 at 10.8 m, 0.6 beyond 21.7 m.
    let mut f = PidBlimp::new();
    e[be::OBS_DISTANCE] = 2.0 * 10.8 / (100.0 * 3f64.sqrt()) - 1.0;
    assert!((f.command(&e)[ch::THRUST] - 0.4).abs() < 1e-3);
    e[be::OBS_DISTANCE] = 2.0 * 40.0 / (100.0 * 3f64.sqrt()) - 1.0;
    assert_eq!(f.command(&e)[ch::THRUST], 0.6);
    // No descend mode: above the waypoint it keeps thrusting forward in the
    // ascend window; far below, everything pinned at its clamps.
    e[be::OBS_ALTITUDE] = -0.3;
    let u = f.command(&e);
    assert_eq!((u[ch::SERVO], u[ch::ELEVATOR]), (-1.0, -1.0));
    assert!(u[ch::THRUST] > 0.0);
    e[be::OBS_ALTITUDE] = 0.5;
    let u = f.command(&e);
    assert_eq!((u[ch::ELEVATOR], u[ch::SERVO]), (1.0, -0.5));
    // The integral saturates at +-1.
    for _ in 0..1000 {
        f.command(&e);
    }
    assert_eq!(f.altitude.integral(), 1.0);
    f.reset();
    assert_eq!(f.altitude.integral(), 0.0);
}

#[test]
fn pid_turtle_matches_hand_computation() {
    let mut c = PidTurtle;
    let cases = [([0.05, 0.1], [1.0, 0.8]), ([0.5, -1.0], [4.0, -8.0]), ([2.0, 3.0], [10.0, 20.0])];
    for (e, (v, w)) in cases.iter().map(|(e, p)| (e, (p[0], p[1]))) {
        let a = c.command(e);
        assert!((a[0] - turtle_actions::v_to_normalised(v)).abs() < 1e-12);
        assert!((a[1] - turtle_actions::omega_to_normalised(w)).abs() < 1e-12);
    }
}

#[test]
fn controllers_are_send_trait_objects() {
    fn is_send<T: Send>(_: &T) {}
    let cs: Vec<Box<dyn BaseController>> = vec![
        Box::new(HinfBlimp::new(designs()).unwrap()),
        Box::new(PidBlimp::new()),
        Box::new(HinfTurtle::new(designs()).unwrap()),
        Box::new(PidTurtle),
    ];
    is_send(&cs);
    let names: Vec<&str> = cs.iter().map(|c| c.name()).collect();
    assert_eq!(names, ["hinf", "pid", "hinf", "pid"]);
}
