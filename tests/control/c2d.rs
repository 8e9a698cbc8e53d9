//! Discretisation against hand-computed cases.

use crate::common::control::*;
use blimpsim::control::c2d::{c2d, Method};
use blimpsim::control::linalg::mat;
use blimpsim::control::lti::StateSpace;
use blimpsim::control::ControlError;

#[test]
fn zoh_first_order() {
    // 3/(s+2), dt = 0.1: Ad = e^{-0.2}, Bd = 3 (1 - e^{-0.2}) / 2 with C = 1.
    let g = StateSpace::new(mat(&[&[-2.0]]), mat(&[&[3.0]]), mat(&[&[1.0]]), mat(&[&[0.0]])).unwrap();
    let d = c2d(&g, 0.1, Method::Zoh).unwrap();
    assert_eq!(d.dt_s(), Some(0.1));
    assert_close(d.a[(0, 0)], (-0.2f64).exp(), 1e-14, "Ad");
    assert_close(d.b[(0, 0)], 3.0 * (1.0 - (-0.2f64).exp()) / 2.0, 1e-14, "Bd");
    assert_close(d.dcgain().unwrap()[(0, 0)], 1.5, 1e-13, "ZOH keeps the DC gain");
}

#[test]
fn zoh_double_integrator_and_integrator() {
    let dt = 0.25;
    let g =
        StateSpace::new(mat(&[&[0.0, 1.0], &[0.0, 0.0]]), mat(&[&[0.0], &[1.0]]), mat(&[&[1.0, 0.0]]), mat(&[&[0.0]]))
            .unwrap();
    let d = c2d(&g, dt, Method::Zoh).unwrap();
    let expect_a = [[1.0, dt], [0.0, 1.0]];
    let expect_b = [dt * dt / 2.0, dt];
    for (i, (row, b)) in expect_a.iter().zip(expect_b).enumerate() {
        for (j, a) in row.iter().enumerate() {
            assert_close(d.a[(i, j)], *a, 1e-14, "Ad");
        }
        assert_close(d.b[(i, 0)], b, 1e-14, "Bd");
    }
    // The paper's yaw integrator -20/s at 10 Hz: x+ = x - 2 u.
    let yaw = StateSpace::new(mat(&[&[0.0]]), mat(&[&[-20.0]]), mat(&[&[1.0]]), mat(&[&[0.0]])).unwrap();
    let d = c2d(&yaw, 0.1, Method::Zoh).unwrap();
    assert_close(d.a[(0, 0)], 1.0, 1e-15, "Ad");
    assert_close(d.b[(0, 0)], -2.0, 1e-14, "Bd");
}

#[test]
fn zoh_oscillator() {
    // x'' = -w^2 x: Ad = [cos wT, sin(wT)/w; -w sin wT, cos wT].
    let (w, dt) = (3.0f64, 0.2f64);
    let g = StateSpace::new(
        mat(&[&[0.0, 1.0], &[-w * w, 0.0]]),
        mat(&[&[0.0], &[1.0]]),
        mat(&[&[1.0, 0.0]]),
        mat(&[&[0.0]]),
    )
    .unwrap();
    let d = c2d(&g, dt, Method::Zoh).unwrap();
    let (cs, sn) = ((w * dt).cos(), (w * dt).sin());
    assert_close(d.a[(0, 0)], cs, 1e-13, "a11");
    assert_close(d.a[(0, 1)], sn / w, 1e-13, "a12");
    assert_close(d.a[(1, 0)], -w * sn, 1e-13, "a21");
    assert_close(d.b[(0, 0)], (1.0 - cs) / (w * w), 1e-12, "b1");
    assert_close(d.b[(1, 0)], sn / w, 1e-13, "b2");
}

#[test]
fn tustin_first_order() {
    // 1/(s+a) -> dt (z+1) / ((2 + a dt) z - (2 - a dt)).
    let (a, dt) = (2.0, 0.1);
    let g = StateSpace::new(mat(&[&[-a]]), mat(&[&[1.0]]), mat(&[&[1.0]]), mat(&[&[0.0]])).unwrap();
    let d = c2d(&g, dt, Method::Tustin).unwrap();
    for z in [c(0.3, 0.4), c(-0.5, 0.1), c(2.0, 0.0)] {
        let expect = (z + 1.0) * dt / (z * (2.0 + a * dt) - (2.0 - a * dt));
        assert_close_c(d.eval_at(z).unwrap()[(0, 0)], expect, 1e-13, "Tustin");
    }
    // The bilinear map sends s = j (2/dt) tan(w dt/2) to z = e^{j w dt}.
    let w = 5.0;
    let wc = 2.0 / dt * (w * dt / 2.0f64).tan();
    assert_close_c(d.freqresp(w).unwrap()[(0, 0)], g.freqresp(wc).unwrap()[(0, 0)], 1e-12, "frequency warping");
}

#[test]
fn c2d_rejects_bad_input() {
    let g = StateSpace::new(mat(&[&[-1.0]]), mat(&[&[1.0]]), mat(&[&[1.0]]), mat(&[&[0.0]])).unwrap();
    assert!(matches!(c2d(&g, 0.0, Method::Zoh), Err(ControlError::InvalidArgument(_))));
    assert!(matches!(c2d(&g, f64::NAN, Method::Tustin), Err(ControlError::InvalidArgument(_))));
    let d = c2d(&g, 0.1, Method::Zoh).unwrap();
    assert!(matches!(c2d(&d, 0.1, Method::Zoh), Err(ControlError::TimeBase(_))));
    // Tustin of a pole exactly at s = 2/dt is singular.
    let p = StateSpace::new(mat(&[&[20.0]]), mat(&[&[1.0]]), mat(&[&[1.0]]), mat(&[&[0.0]])).unwrap();
    assert!(matches!(c2d(&p, 0.1, Method::Tustin), Err(ControlError::Singular(_))));
}
