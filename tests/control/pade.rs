//! Pade approximation of a delay.

use crate::common::control::*;
use blimpsim::control::pade::{pade, pade_coefficients, MAX_PADE_ORDER};

#[test]
fn first_and_second_order_coefficients() {
    let t = 0.65;
    // (2 - T s)/(2 + T s) normalised: num [1, -T/2], den [1, T/2].
    let (n, d) = pade_coefficients(t, 1).unwrap();
    assert_close(n[1], -t / 2.0, 1e-15, "num1");
    assert_close(d[1], t / 2.0, 1e-15, "den1");
    // (12 - 6 T s + T^2 s^2)/(12 + 6 T s + T^2 s^2).
    let (n, d) = pade_coefficients(t, 2).unwrap();
    assert_close(d[1], t / 2.0, 1e-15, "den s");
    assert_close(d[2], t * t / 12.0, 1e-15, "den s^2");
    assert_close(n[1], -t / 2.0, 1e-15, "num s");
    assert_close(n[2], t * t / 12.0, 1e-15, "num s^2");
    let p = pade(t, 2).unwrap();
    let s = c(0.2, 1.5);
    let expect = (s * s * (t * t) - s * (6.0 * t) + 12.0) / (s * s * (t * t) + s * (6.0 * t) + 12.0);
    assert_close_c(p.eval_at(s).unwrap()[(0, 0)], expect, 1e-13, "order 2");
}

#[test]
fn allpass_unit_dc_and_phase_converges_to_delay() {
    let t = 0.65;
    let w = 2.0; // w T = 1.3 rad
    let mut prev_err = f64::INFINITY;
    for order in 1..=8 {
        let p = pade(t, order).unwrap();
        assert_eq!(p.nstates(), order);
        assert!(p.is_stable().unwrap(), "order {order} stable");
        assert_close(p.dcgain().unwrap()[(0, 0)], 1.0, 1e-12, "unit DC gain");
        for wk in [0.01, 0.5, 3.0, 50.0, 1e4] {
            assert_close(p.freqresp(wk).unwrap()[(0, 0)].norm(), 1.0, 1e-10, "all-pass");
        }
        let g = p.freqresp(w).unwrap()[(0, 0)];
        let err = (g - C64::from_polar(1.0, -w * t)).norm();
        assert!(err < prev_err, "order {order}: error {err} not below {prev_err}");
        prev_err = err;
    }
    assert!(prev_err < 1e-9, "order 8 matches e^(-jwT) at wT = 1.3: {prev_err}");
}

#[test]
fn zero_order_and_bad_arguments() {
    assert_eq!(pade(0.65, 0).unwrap().nstates(), 0);
    assert_eq!(pade(0.0, 3).unwrap().nstates(), 0);
    assert!(pade(-0.1, 2).is_err());
    assert!(pade(f64::INFINITY, 2).is_err());
    assert!(pade(0.65, MAX_PADE_ORDER + 1).is_err());
}

use blimpsim::control::lti::C64;
