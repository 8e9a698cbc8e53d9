//! Riccati solvers on textbook cases.

use blimpsim::control::eig::eigenvalues;
use blimpsim::control::linalg::mat;
use blimpsim::control::riccati::{care, dare, matrix_sign, residual, ric_hamiltonian};
use blimpsim::control::ControlError;
use nalgebra::DMatrix;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

#[test]
fn care_double_integrator() {
    // LQR of the double integrator with Q = I, R = 1: X = [sqrt 3, 1; 1, sqrt 3].
    let x = care(&mat(&[&[0.0, 1.0], &[0.0, 0.0]]), &mat(&[&[0.0], &[1.0]]), &DMatrix::identity(2, 2), &mat(&[&[1.0]]))
        .unwrap();
    let s3 = 3f64.sqrt();
    for (v, e) in x.iter().zip([s3, 1.0, 1.0, s3]) {
        assert!(close(*v, e, 1e-12), "{x}");
    }
}

#[test]
fn care_scalar_closed_form() {
    // 2 a x - b^2 x^2 / r + q = 0 -> x = r (a + sqrt(a^2 + b^2 q / r)) / b^2.
    for (a, b, q, r) in [(1.0, 1.0, 1.0, 1.0), (-3.0, 0.5, 2.0, 0.1), (1e-3, 2e2, 1e-4, 1.0)] {
        let x = care(&mat(&[&[a]]), &mat(&[&[b]]), &mat(&[&[q]]), &mat(&[&[r]])).unwrap()[(0, 0)];
        let expect = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
        assert!(close(x, expect, 1e-10), "a={a}: {x} vs {expect}");
    }
}

#[test]
fn care_larger_system_residual_and_stability() {
    let a = mat(&[
        &[0.0, 1.0, 0.0, 0.0, 0.0],
        &[0.0, 0.0, 1.0, 0.0, 0.0],
        &[-1.0, -2.0, 0.5, 1.0, 0.0],
        &[0.0, 0.0, 0.0, -1e3, 1.0],
        &[0.0, 0.0, 0.0, 0.0, 1e-3],
    ]);
    let b = mat(&[&[0.0, 0.0], &[0.0, 0.0], &[1.0, 0.0], &[0.0, 0.0], &[0.0, 1.0]]);
    let q = DMatrix::identity(5, 5);
    let r = mat(&[&[1.0, 0.0], &[0.0, 10.0]]);
    let x = care(&a, &b, &q, &r).unwrap();
    let g = &b * r.clone().try_inverse().unwrap() * b.transpose();
    let res = (a.transpose() * &x + &x * &a - &x * &g * &x + &q).norm() / x.norm();
    assert!(res < 1e-10, "residual {res}");
    assert!(residual(&a, &g, &q, &x) < 1e-13);
    assert!(eigenvalues(&(&a - &g * &x)).unwrap().iter().all(|l| l.re < 0.0), "stabilising");
    assert!((&x - x.transpose()).norm() == 0.0, "symmetric");
    let eig = nalgebra::SymmetricEigen::new(x).eigenvalues;
    assert!(eig.iter().all(|l| *l > 0.0), "positive definite for an observable Q");
}

#[test]
fn matrix_sign_of_known_matrix() {
    // [-1 3; 0 2] has eigenvectors [1,0] (-1) and [1,1] (2): sign = [-1 2; 0 1].
    let (s, it) = matrix_sign(&mat(&[&[-1.0, 3.0], &[0.0, 2.0]])).unwrap();
    for (v, e) in s.iter().zip([-1.0, 0.0, 2.0, 1.0]) {
        assert!(close(*v, e, 1e-13), "{s}");
    }
    assert!(it <= 10, "{it} iterations");
    // Widely spread spectrum converges in few iterations thanks to scaling.
    let d = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![-2e5, -1e-3, 3e-3, 7e4]));
    let (s, it) = matrix_sign(&d).unwrap();
    assert!(it <= 12, "{it} iterations");
    for (i, e) in [-1.0, -1.0, 1.0, 1.0].iter().enumerate() {
        assert!(close(s[(i, i)], *e, 1e-12));
    }
}

#[test]
fn imaginary_axis_and_unstabilisable_are_errors() {
    // Hamiltonian with eigenvalues +-j (A = 0, G = -1, Q = 1): no stabilising solution.
    let e = ric_hamiltonian(&mat(&[&[0.0]]), &mat(&[&[-1.0]]), &mat(&[&[1.0]]), "test");
    assert!(matches!(e, Err(ControlError::ImaginaryAxis(_))), "{e:?}");
    // Exact integrator unobservable and uncontrollable: eigenvalue 0 of H.
    let e = care(&mat(&[&[0.0]]), &mat(&[&[0.0]]), &mat(&[&[0.0]]), &mat(&[&[1.0]]));
    assert!(matches!(e, Err(ControlError::ImaginaryAxis(_))), "{e:?}");
    // Unstable mode that no input reaches.
    let e =
        care(&mat(&[&[1.0, 0.0], &[0.0, -1.0]]), &mat(&[&[0.0], &[1.0]]), &DMatrix::identity(2, 2), &mat(&[&[1.0]]));
    assert!(e.is_err(), "unstabilisable pair accepted: {e:?}");
    // R must be positive definite; NaN is rejected.
    assert!(care(&mat(&[&[1.0]]), &mat(&[&[1.0]]), &mat(&[&[1.0]]), &mat(&[&[-1.0]])).is_err());
    assert!(matches!(
        care(&mat(&[&[f64::NAN]]), &mat(&[&[1.0]]), &mat(&[&[1.0]]), &mat(&[&[1.0]])),
        Err(ControlError::NonFinite(_))
    ));
}

#[test]
fn dare_scalar_and_stability() {
    // x = a^2 x - a^2 x^2 b^2 / (r + b^2 x) + q with a = 2, b = q = r = 1: x^2 - 4x - 1 = 0.
    let x = dare(&mat(&[&[2.0]]), &mat(&[&[1.0]]), &mat(&[&[1.0]]), &mat(&[&[1.0]])).unwrap()[(0, 0)];
    assert!(close(x, 2.0 + 5f64.sqrt(), 1e-12), "{x}");
    // A singular A (deadbeat mode) is fine.
    let x = dare(&mat(&[&[0.0, 1.0], &[0.0, 0.0]]), &mat(&[&[0.0], &[1.0]]), &DMatrix::identity(2, 2), &mat(&[&[1.0]]));
    assert!(x.is_ok(), "{x:?}");
}
