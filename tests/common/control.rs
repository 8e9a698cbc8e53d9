//! Helpers shared by the control tests: complex transfer-function algebra
//! evaluated pointwise, independent of the state-space interconnections.
#![allow(dead_code)]

use blimpsim::control::lti::{StateSpace, C64};
use nalgebra::DMatrix;

pub fn c(re: f64, im: f64) -> C64 {
    C64::new(re, im)
}

/// Polynomial (highest power first) at s.
pub fn polyval(p: &[f64], s: C64) -> C64 {
    p.iter().fold(c(0.0, 0.0), |acc, &k| acc * s + k)
}

pub fn assert_close_c(a: C64, b: C64, rtol: f64, what: &str) {
    let err = (a - b).norm();
    assert!(err <= rtol * b.norm().max(1e-300) + 1e-14, "{what}: {a} vs {b} (err {err:e})");
}

pub fn assert_close(a: f64, b: f64, rtol: f64, what: &str) {
    let err = (a - b).abs();
    assert!(err <= rtol * b.abs().max(1e-300) + 1e-14, "{what}: {a} vs {b} (err {err:e})");
}

pub fn assert_mat_close(a: &DMatrix<C64>, b: &DMatrix<C64>, rtol: f64, what: &str) {
    assert_eq!(a.shape(), b.shape(), "{what}: shapes");
    let scale = b.iter().map(|v| v.norm()).fold(0.0, f64::max).max(1e-300);
    for (x, y) in a.iter().zip(b.iter()) {
        assert!((x - y).norm() <= rtol * scale + 1e-14, "{what}: {x} vs {y}");
    }
}

pub fn inv_c(m: &DMatrix<C64>) -> DMatrix<C64> {
    m.clone().try_inverse().expect("invertible complex matrix")
}

pub fn sigma_max_c(m: &DMatrix<C64>) -> f64 {
    m.clone().svd(false, false).singular_values.max()
}

/// Pointwise [W_S S; W_KS K S; W_T T] at s from G(s), K(s) and the weights,
/// with S = (I + G K)^{-1}, T = G K S: no state-space closed loop involved.
pub fn mixed_sensitivity_at(
    g: &StateSpace,
    k: &StateSpace,
    ws: &StateSpace,
    wks: &StateSpace,
    wt: &StateSpace,
    w_rad_s: f64,
) -> DMatrix<C64> {
    let gj = g.freqresp(w_rad_s).unwrap();
    let kj = k.freqresp(w_rad_s).unwrap();
    let ny = gj.nrows();
    let eye = DMatrix::<C64>::identity(ny, ny);
    let s = inv_c(&(&eye + &gj * &kj));
    let t = &gj * &kj * &s;
    let ks = &kj * &s;
    let top = ws.freqresp(w_rad_s).unwrap() * s;
    let mid = wks.freqresp(w_rad_s).unwrap() * ks;
    let bot = wt.freqresp(w_rad_s).unwrap() * t;
    let mut m = DMatrix::<C64>::zeros(top.nrows() + mid.nrows() + bot.nrows(), ny);
    m.rows_mut(0, top.nrows()).copy_from(&top);
    m.rows_mut(top.nrows(), mid.nrows()).copy_from(&mid);
    m.rows_mut(top.nrows() + mid.nrows(), bot.nrows()).copy_from(&bot);
    m
}

/// Log-spaced frequencies.
pub fn logspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64)).collect()
}

/// Peak of a pointwise function over a log sweep refined around its maximum.
pub fn sweep_max(f: impl Fn(f64) -> f64, lo: f64, hi: f64) -> (f64, f64) {
    let mut best = (0.0, lo);
    for w in logspace(lo, hi, 2000) {
        let v = f(w);
        if v > best.0 {
            best = (v, w);
        }
    }
    for _ in 0..3 {
        let (_, w0) = best;
        for w in logspace(w0 / 1.02, w0 * 1.02, 400) {
            let v = f(w);
            if v > best.0 {
                best = (v, w);
            }
        }
    }
    best
}

/// Every expected value has a distinct computed value within `tol` (absolute).
pub fn assert_same_set(got: &[C64], expect: &[C64], tol: f64, what: &str) {
    assert_eq!(got.len(), expect.len(), "{what}: counts {got:?} vs {expect:?}");
    let mut used = vec![false; got.len()];
    for e in expect {
        let (i, d) = got
            .iter()
            .enumerate()
            .filter(|(i, _)| !used[*i])
            .map(|(i, g)| (i, (g - e).norm()))
            .fold((usize::MAX, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
        assert!(d <= tol, "{what}: no match for {e} in {got:?}");
        used[i] = true;
    }
}

/// A SISO state space from polynomial coefficients (highest power first).
pub fn tf(num: &[f64], den: &[f64]) -> StateSpace {
    StateSpace::from_tf(num, den).unwrap()
}

/// The paper's designs, synthesised once per test binary.
pub fn designs() -> &'static blimpsim::control::paper::PaperDesigns {
    static D: std::sync::OnceLock<blimpsim::control::paper::PaperDesigns> = std::sync::OnceLock::new();
    D.get_or_init(|| blimpsim::control::synthesize_all().expect("synthesis"))
}
