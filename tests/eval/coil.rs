//! The paper's coil test through `eval::fly` under the paper protocol
//! (seed 0): the README's results table, pinned with tolerance bands.

use blimpsim::eval::controllers::ControllerKind;
use blimpsim::eval::fly::{fly, FlyOptions, FlyReport};

fn run(controller: ControllerKind, wind_mps: f64, buoyancy: f64) -> FlyReport {
    let opts = FlyOptions { controller, wind_mps, buoyancy, ..FlyOptions::default() };
    fly(&opts, &mut |_| {}).unwrap()
}

/// T within 5 %, L within 0.5 m, E within 0.01 of the README's figures.
fn assert_completes_near(r: &FlyReport, t_steps: u64, l_m: f64, e: f64) {
    assert!(r.success, "{r}");
    assert_eq!(r.hits, Some(19), "{r}");
    assert!(r.sim_time_s <= 1200.0, "{r}");
    assert!((r.t_steps as f64 / t_steps as f64 - 1.0).abs() < 0.05, "T {} vs {t_steps}\n{r}", r.t_steps);
    let (l, en) = (r.l_m.unwrap(), r.e.unwrap());
    assert!((l - l_m).abs() < 0.5, "L {l} vs {l_m}\n{r}");
    assert!((en - e).abs() < 0.01, "E {en} vs {e}\n{r}");
}

/// With the yaw loop as the authors' test ran it (four times the stored
/// design; it was T 2348 / 2351 / 2640 / 2641 with the design alone).
#[test]
fn hinf_completes_the_coil_nominal_and_heavy() {
    assert_completes_near(&run(ControllerKind::Hinf, 0.0, 1.0), 2797, 32.14, 0.490);
    assert_completes_near(&run(ControllerKind::Hinf, 1.0, 1.0), 2785, 31.31, 0.484);
    assert_completes_near(&run(ControllerKind::Hinf, 0.0, 0.93), 2557, 31.68, 0.547);
    assert_completes_near(&run(ControllerKind::Hinf, 1.0, 0.93), 2744, 32.19, 0.543);
}

/// At the authors' light level (b = 1.07: +4.08 N on the physical plant,
/// the authors' +4.07 N as a fraction of the weight) H-infinity climbs the
/// coil but cannot come back down fast enough from its top (142 m) with the
/// paper protocol's |delta| <= 0.4: 15 of 19 hits (README, results).
#[test]
fn hinf_cannot_descend_seven_percent_light() {
    let r = run(ControllerKind::Hinf, 0.0, 1.07);
    assert!((r.net_vertical_force_n.unwrap() - 4.08).abs() < 0.01, "{r}");
    assert!(!r.success, "{r}");
    assert!(r.hits.unwrap() <= 16, "{r}");
    assert!(r.altitude_max_m.unwrap() > 145.0, "{r}");
}

/// The original PID climbs the coil but has no descend mode: after the top
/// waypoint (142 m) its forward thrust keeps climbing and the elevator
/// alone cannot bring it down to the coil's start (100 m).
#[test]
fn original_pid_climbs_but_cannot_descend() {
    let r = run(ControllerKind::Pid, 0.0, 1.0);
    assert!(!r.success, "{r}");
    assert!(r.hits.unwrap() >= 14, "{r}");
    assert!(r.altitude_max_m.unwrap() > 200.0, "{r}");
}
