//! The coil test of the paper (issue 5's done criterion) through
//! `eval::fly`: H-infinity alone (q = 1) completes it at wind 0, 0.5 and
//! 1.0 m/s and at buoyancy 0.93 and 1.07, each within 1200 s; the PID
//! baseline's present results are guarded as well.

use blimpsim::eval::controllers::ControllerKind;
use blimpsim::eval::fly::{fly, FlyOptions, FlyReport};

fn run(controller: ControllerKind, wind_mps: f64, buoyancy: f64) -> FlyReport {
    let opts = FlyOptions { controller, wind_mps, buoyancy, ..FlyOptions::default() };
    fly(&opts, &mut |_| {}).unwrap()
}

fn assert_completes(r: &FlyReport) {
    assert!(r.success, "{r}");
    assert_eq!(r.hits, Some(19), "{r}");
    assert!(r.sim_time_s <= 1200.0, "{r}");
    // Metrics are measured from the 5th hit on: a real, finite tracking record.
    assert!(r.t_steps > 0 && r.l_m > 0.0 && r.l_m < 50.0 && r.e.is_finite() && r.e > 0.0, "{r}");
}

#[test]
fn hinf_completes_the_coil_in_calm_air_and_wind() {
    for wind in [0.0, 0.5, 1.0] {
        assert_completes(&run(ControllerKind::Hinf, wind, 1.0));
    }
}

#[test]
fn hinf_completes_the_coil_heavy_and_light() {
    for b in [0.93, 1.07] {
        assert_completes(&run(ControllerKind::Hinf, 0.0, b));
    }
}

/// PID: completes the nominal coil and the 0.5 m/s wind; at 1.0 m/s it is
/// too slow but still makes progress (see README, control section).
#[test]
fn pid_baseline_results() {
    assert_completes(&run(ControllerKind::Pid, 0.0, 1.0));
    assert_completes(&run(ControllerKind::Pid, 0.5, 1.0));
    let r = run(ControllerKind::Pid, 1.0, 1.0);
    assert!(r.hits.unwrap() >= 10, "{r}");
}
