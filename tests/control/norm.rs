//! H-infinity norm by the level-set iteration against closed forms and a sweep.

use crate::common::control::*;
use blimpsim::control::c2d::{c2d, Method};
use blimpsim::control::linalg::mat;
use blimpsim::control::lti::StateSpace;
use blimpsim::control::norm::{hinf_norm, sweep_peak};
use blimpsim::control::ControlError;

#[test]
fn first_order_and_biproper() {
    let r = hinf_norm(&tf(&[1.0], &[1.0, 0.5])).unwrap();
    assert_close(r.norm, 2.0, 1e-9, "1/(s+0.5)");
    assert!(r.peak_rad_s < 1e-9, "peak at DC");
    // (s+2)/(s+1): 2 at DC; (s+1)/(s+2): 1 at infinity (the feedthrough).
    assert_close(hinf_norm(&tf(&[1.0, 2.0], &[1.0, 1.0])).unwrap().norm, 2.0, 1e-9, "lead");
    assert_close(hinf_norm(&tf(&[1.0, 1.0], &[1.0, 2.0])).unwrap().norm, 1.0, 1e-9, "lag");
}

#[test]
fn resonant_second_order() {
    for zeta in [0.3, 0.1, 0.01] {
        let wn = 4.0;
        let g = tf(&[wn * wn], &[1.0, 2.0 * zeta * wn, wn * wn]);
        let r = hinf_norm(&g).unwrap();
        let peak = 1.0 / (2.0 * zeta * (1.0 - zeta * zeta).sqrt());
        assert_close(r.norm, peak, 1e-7, "resonance peak");
        assert_close(r.peak_rad_s, wn * (1.0 - 2.0 * zeta * zeta).sqrt(), 1e-3, "resonance frequency");
    }
}

#[test]
fn mimo_and_sweep_agree() {
    let g = tf(&[1.0], &[1.0, 1.0]).append(&tf(&[3.0], &[1.0, 2.0])).unwrap();
    assert_close(hinf_norm(&g).unwrap().norm, 1.5, 1e-9, "diag");
    // A coupled 4-state MIMO system with two resonances.
    let m = StateSpace::new(
        mat(&[&[0.0, 1.0, 0.0, 0.0], &[-4.0, -0.2, 0.5, 0.0], &[0.0, 0.0, 0.0, 1.0], &[0.3, 0.0, -100.0, -1.0]]),
        mat(&[&[0.0, 0.0], &[1.0, 0.2], &[0.0, 0.0], &[0.1, 1.0]]),
        mat(&[&[1.0, 0.0, 0.5, 0.0], &[0.0, 0.3, 1.0, 0.0]]),
        mat(&[&[0.0, 0.1], &[0.05, 0.0]]),
    )
    .unwrap();
    let r = hinf_norm(&m).unwrap();
    let (sw, _) = sweep_max(|w| m.sigma_max(w).unwrap(), 1e-3, 1e3);
    assert!(r.norm >= sw * (1.0 - 1e-9), "level set {} below sweep {sw}", r.norm);
    assert!(r.norm <= sw * (1.0 + 1e-6), "level set {} above sweep {sw}", r.norm);
    let coarse = sweep_peak(&m, 1e-3, 1e3, 50).unwrap();
    assert!(coarse.norm <= r.norm * (1.0 + 1e-9));
}

#[test]
fn discrete_norm() {
    // 0.5/(z + 0.5): peak 1 at z = -1 (Nyquist); 0.5/(z - 0.5): 1 at z = 1.
    let a = StateSpace::new_discrete(mat(&[&[-0.5]]), mat(&[&[1.0]]), mat(&[&[0.5]]), mat(&[&[0.0]]), 0.1).unwrap();
    let r = hinf_norm(&a).unwrap();
    assert_close(r.norm, 1.0, 1e-9, "Nyquist peak");
    assert_close(r.peak_rad_s, std::f64::consts::PI / 0.1, 1e-6, "at Nyquist");
    // A sampled resonance: level set vs sweep of the discrete response.
    let g = tf(&[25.0], &[1.0, 1.0, 25.0]);
    let d = c2d(&g, 0.05, Method::Zoh).unwrap();
    let r = hinf_norm(&d).unwrap();
    let (sw, _) = sweep_max(|w| d.sigma_max(w).unwrap(), 1e-2, std::f64::consts::PI / 0.05);
    assert_close(r.norm, sw, 1e-6, "discrete resonance");
}

#[test]
fn unstable_system_is_an_error() {
    assert!(matches!(hinf_norm(&tf(&[1.0], &[1.0, -1.0])), Err(ControlError::Unstable(_))));
    // An integrator has an infinite norm too.
    assert!(matches!(hinf_norm(&tf(&[1.0], &[1.0, 0.0])), Err(ControlError::Unstable(_))));
}
