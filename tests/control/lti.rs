//! State-space building blocks against pointwise transfer-function algebra.

use crate::common::control::*;
use blimpsim::control::eig::eigenvalues;
use blimpsim::control::linalg::mat;
use blimpsim::control::lti::{lft_lower, StateSpace, C64};
use blimpsim::control::ControlError;
use nalgebra::DMatrix;

const POINTS: [(f64, f64); 4] = [(0.0, 0.3), (0.5, 2.0), (-0.2, 7.0), (1.0, 0.0)];

#[test]
fn from_tf_matches_polynomial_ratio() {
    let num = [2.0, -1.0, 3.0];
    let den = [1.0, 4.0, 5.0, 6.0];
    let g = tf(&num, &den);
    assert_eq!(g.nstates(), 3);
    for (re, im) in POINTS {
        let s = c(re, im);
        assert_close_c(g.eval_at(s).unwrap()[(0, 0)], polyval(&num, s) / polyval(&den, s), 1e-12, "tf");
    }
    // Biproper with a non-monic denominator: D = 3/2.
    let h = tf(&[3.0, 1.0], &[2.0, 5.0]);
    assert_close(h.d[(0, 0)], 1.5, 1e-15, "feedthrough");
    let s = c(0.1, 1.3);
    assert_close_c(h.eval_at(s).unwrap()[(0, 0)], (s * 3.0 + 1.0) / (s * 2.0 + 5.0), 1e-13, "biproper");
}

#[test]
fn from_tf_rejects_bad_input() {
    assert_eq!(
        StateSpace::from_tf(&[1.0, 0.0, 1.0], &[1.0, 1.0]).unwrap_err(),
        ControlError::NotProper { num: 2, den: 1 }
    );
    assert!(matches!(StateSpace::from_tf(&[1.0], &[0.0, 0.0]), Err(ControlError::InvalidArgument(_))));
    assert!(matches!(StateSpace::from_tf(&[f64::NAN], &[1.0, 1.0]), Err(ControlError::NonFinite(_))));
}

#[test]
fn constructor_checks_dimensions_and_nan() {
    let e = StateSpace::new(DMatrix::zeros(2, 2), DMatrix::zeros(3, 1), DMatrix::zeros(1, 2), DMatrix::zeros(1, 1));
    assert!(matches!(e, Err(ControlError::Dimension(_))));
    let e = StateSpace::new(mat(&[&[f64::NAN]]), mat(&[&[1.0]]), mat(&[&[1.0]]), mat(&[&[0.0]]));
    assert!(matches!(e, Err(ControlError::NonFinite(_))));
    assert!(StateSpace::new_discrete(mat(&[&[0.5]]), mat(&[&[1.0]]), mat(&[&[1.0]]), mat(&[&[0.0]]), 0.0).is_err());
}

#[test]
fn series_parallel_feedback_append() {
    let (n1, d1) = ([1.0, 2.0], [1.0, 3.0, 1.0]);
    let (n2, d2) = ([4.0], [1.0, 5.0]);
    let g1 = tf(&n1, &d1);
    let g2 = tf(&n2, &d2);
    let ser = g1.series(&g2).unwrap();
    let par = g1.parallel(&g2).unwrap();
    let fbn = g1.feedback(&g2, -1.0).unwrap();
    let fbp = g1.feedback(&g2, 1.0).unwrap();
    let app = g1.append(&g2).unwrap();
    for (re, im) in POINTS {
        let s = c(re, im);
        let a = polyval(&n1, s) / polyval(&d1, s);
        let b = polyval(&n2, s) / polyval(&d2, s);
        assert_close_c(ser.eval_at(s).unwrap()[(0, 0)], a * b, 1e-12, "series");
        assert_close_c(par.eval_at(s).unwrap()[(0, 0)], a + b, 1e-12, "parallel");
        assert_close_c(fbn.eval_at(s).unwrap()[(0, 0)], a / (c(1.0, 0.0) + a * b), 1e-12, "negative feedback");
        assert_close_c(fbp.eval_at(s).unwrap()[(0, 0)], a / (c(1.0, 0.0) - a * b), 1e-12, "positive feedback");
        let m = app.eval_at(s).unwrap();
        assert_close_c(m[(0, 0)], a, 1e-12, "append 11");
        assert_close_c(m[(1, 1)], b, 1e-12, "append 22");
        assert!(m[(0, 1)].norm() == 0.0 && m[(1, 0)].norm() == 0.0, "append is block diagonal");
    }
    // Feedback with feedthrough on both paths (algebraic loop), MIMO.
    let h1 = StateSpace::new(
        mat(&[&[-1.0, 0.5], &[0.0, -2.0]]),
        mat(&[&[1.0, 0.0], &[0.3, 1.0]]),
        mat(&[&[1.0, 0.0], &[0.2, 1.0]]),
        mat(&[&[0.5, 0.1], &[0.0, 0.2]]),
    )
    .unwrap();
    let h2 = StateSpace::gain(mat(&[&[0.7, -0.2], &[0.1, 0.4]])).unwrap();
    let fb = h1.feedback(&h2, -1.0).unwrap();
    let s = c(0.3, 1.1);
    let a = h1.eval_at(s).unwrap();
    let k = h2.eval_at(s).unwrap();
    let expect = inv_c(&(DMatrix::<C64>::identity(2, 2) + &a * &k)) * &a;
    assert_mat_close(&fb.eval_at(s).unwrap(), &expect, 1e-12, "MIMO feedback");
    // Incompatible shapes are errors, not panics.
    assert!(matches!(h1.series(&g1), Err(ControlError::Dimension(_))));
}

#[test]
fn lft_lower_matches_formula() {
    // P: 2 states, inputs [w1, w2, u], outputs [z1, y1, y2]... use 1 control, 2 measurements.
    let p = StateSpace::new(
        mat(&[&[-1.0, 2.0], &[-0.5, -3.0]]),
        mat(&[&[1.0, 0.0, 1.0], &[0.0, 1.0, 0.5]]),
        mat(&[&[1.0, 1.0], &[0.0, 1.0], &[1.0, -1.0]]),
        mat(&[&[0.1, 0.0, 0.3], &[0.0, 1.0, 0.2], &[1.0, 0.0, -0.4]]),
    )
    .unwrap();
    let k = StateSpace::new(mat(&[&[-4.0]]), mat(&[&[1.0, -1.0]]), mat(&[&[2.0]]), mat(&[&[0.5, 0.25]])).unwrap();
    let cl = lft_lower(&p, &k).unwrap();
    for (re, im) in POINTS {
        let s = c(re, im);
        let pj = p.eval_at(s).unwrap();
        let kj = k.eval_at(s).unwrap();
        let p11 = pj.view((0, 0), (1, 2)).into_owned();
        let p12 = pj.view((0, 2), (1, 1)).into_owned();
        let p21 = pj.view((1, 0), (2, 2)).into_owned();
        let p22 = pj.view((1, 2), (2, 1)).into_owned();
        let expect = &p11 + &p12 * &kj * inv_c(&(DMatrix::<C64>::identity(2, 2) - &p22 * &kj)) * &p21;
        assert_mat_close(&cl.eval_at(s).unwrap(), &expect, 1e-12, "lft");
    }
}

#[test]
fn poles_of_known_polynomials() {
    // (s+1)(s+2)(s^2+2s+5) = s^4 + 5s^3 + 13s^2 + 19s + 10
    let g = tf(&[1.0], &[1.0, 5.0, 13.0, 19.0, 10.0]);
    let expect = [c(-2.0, 0.0), c(-1.0, -2.0), c(-1.0, 0.0), c(-1.0, 2.0)];
    assert_same_set(&g.poles().unwrap(), &expect, 1e-10, "poles");
    assert!(g.is_stable().unwrap());
    assert!(!tf(&[1.0], &[1.0, -1.0]).is_stable().unwrap());
}

fn sorted(mut v: Vec<C64>) -> Vec<C64> {
    v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    v
}

#[test]
fn eigenvalues_hard_cases() {
    // Zero matrix and a nilpotent Jordan block: all eigenvalues 0.
    for m in [DMatrix::<f64>::zeros(4, 4), mat(&[&[0.0, 1.0, 0.0], &[0.0, 0.0, 1.0], &[0.0, 0.0, 0.0]])] {
        let ev = eigenvalues(&m).unwrap();
        assert_eq!(ev.len(), m.nrows());
        assert!(ev.iter().all(|l| l.norm() < 1e-5), "{ev:?}");
    }
    // Tiny and huge scales, spread 1e-3 .. 2e5, via a fixed similarity.
    let t = mat(&[&[1.0, 0.3, -0.2, 0.1], &[0.0, 1.0, 0.5, -0.4], &[0.2, 0.0, 1.0, 0.3], &[-0.1, 0.2, 0.0, 1.0]]);
    let ti = t.clone().try_inverse().unwrap();
    for scale in [1e-90, 1.0, 1e90] {
        let d = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![-1e-3, -2e5, 3.0, -7.0]));
        let m = &t * d * &ti * scale;
        let ev = sorted(eigenvalues(&m).unwrap());
        let expect = [-2e5, -7.0, -1e-3, 3.0];
        for (l, e) in ev.iter().zip(expect) {
            assert!(
                (l.re - e * scale).abs() <= 1e-9 * (e * scale).abs() + 1e-9 * 2e5 * scale * 1e-6,
                "{l} vs {}",
                e * scale
            );
            assert!(l.im.abs() <= 1e-9 * 2e5 * scale);
        }
    }
    // Complex pairs from rotation blocks.
    let r = mat(&[&[0.0, -2.0, 0.0, 0.0], &[2.0, 0.0, 0.0, 0.0], &[0.0, 0.0, -1.0, 5.0], &[0.0, 0.0, -5.0, -1.0]]);
    let m = &t * r * &ti;
    let expect = [c(-1.0, -5.0), c(-1.0, 5.0), c(0.0, -2.0), c(0.0, 2.0)];
    assert_same_set(&eigenvalues(&m).unwrap(), &expect, 1e-10, "rotation blocks");
}

#[test]
fn discrete_frequency_response_and_dcgain() {
    // y[k+1] = 0.5 y[k] + u[k]: H(z) = 1/(z - 0.5), H(1) = 2.
    let h = StateSpace::new_discrete(mat(&[&[0.5]]), mat(&[&[1.0]]), mat(&[&[1.0]]), mat(&[&[0.0]]), 0.1).unwrap();
    assert_close(h.dcgain().unwrap()[(0, 0)], 2.0, 1e-14, "dc");
    let w = 3.0;
    let z = C64::from_polar(1.0, w * 0.1);
    assert_close_c(h.freqresp(w).unwrap()[(0, 0)], c(1.0, 0.0) / (z - 0.5), 1e-14, "H(e^jwT)");
    let g = tf(&[1.0], &[1.0, 1.0]);
    assert!(matches!(h.series(&g), Err(ControlError::TimeBase(_))));
}

#[test]
fn balancing_preserves_transfer_function() {
    let g = StateSpace::new(
        mat(&[&[-2e5, 0.0], &[1.0, -1e-3]]),
        mat(&[&[1.0], &[0.0]]),
        mat(&[&[-2e7, 1.0]]),
        mat(&[&[100.0]]),
    )
    .unwrap();
    let b = g.balanced();
    for w in [1e-4, 1.0, 1e3, 1e6] {
        assert_close_c(b.freqresp(w).unwrap()[(0, 0)], g.freqresp(w).unwrap()[(0, 0)], 1e-12, "balanced");
    }
    let spread = |m: &DMatrix<f64>| {
        m.iter().filter(|v| **v != 0.0).map(|v| v.abs()).fold(0.0, f64::max)
            / m.iter().filter(|v| **v != 0.0).map(|v| v.abs()).fold(f64::INFINITY, f64::min)
    };
    assert!(spread(&b.c) < spread(&g.c), "balancing narrows the range of C");
}

#[test]
fn eigenvalues_satisfy_trace_and_determinant_on_random_matrices() {
    let mut seed = 0x2545F4914F6CDD1Du64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for n in [2usize, 3, 5, 8, 13, 21, 36] {
        let m = DMatrix::from_fn(n, n, |_, _| rnd());
        let ev = eigenvalues(&m).unwrap();
        let sum: C64 = ev.iter().sum();
        let prod: C64 = ev.iter().product();
        assert!((sum.re - m.trace()).abs() < 1e-9 * n as f64, "trace n={n}");
        assert!(sum.im.abs() < 1e-9 * n as f64, "conjugate pairs n={n}");
        let det = m.clone().determinant();
        assert!((prod.re - det).abs() < 1e-8 * det.abs().max(1.0), "det n={n}: {} vs {det}", prod.re);
        // Each eigenvalue makes M - lambda I singular.
        for l in &ev {
            let mc = m.map(|v| C64::new(v, 0.0)) - DMatrix::<C64>::identity(n, n) * *l;
            let smin = mc.svd(false, false).singular_values.min();
            assert!(smin < 1e-8 * n as f64, "n={n}: sigma_min(M - {l} I) = {smin}");
        }
    }
}

/// Cross-check of the own eigen solver against nalgebra's Schur form where
/// nalgebra is reliable: well-scaled random matrices (entries uniform in
/// [-1, 1], sizes 1..=24, seeded). Eigenvalues are matched greedily.
#[test]
fn eigenvalues_agree_with_nalgebra_on_well_scaled_matrices() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut complex_pairs = 0;
    for trial in 0..60 {
        let n = 1 + trial % 24;
        let m = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
        let ours = eigenvalues(&m).unwrap();
        let schur = nalgebra::Schur::try_new(m.clone(), f64::EPSILON, 10_000).expect("nalgebra converges here");
        let mut theirs: Vec<C64> = schur.complex_eigenvalues().iter().copied().collect();
        assert_eq!(ours.len(), n);
        for z in &ours {
            let (i, d) =
                theirs.iter().enumerate().map(|(i, w)| (i, (z - w).norm())).min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
            assert!(d < 1e-8 * (1.0 + z.norm()), "n = {n}: {z} has no match in nalgebra's (closest {d:e})");
            theirs.swap_remove(i);
            if z.im.abs() > 1e-6 {
                complex_pairs += 1;
            }
        }
    }
    assert!(complex_pairs > 50, "the sample must exercise complex eigenvalues ({complex_pairs})");
}
