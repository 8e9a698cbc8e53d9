//! hinfsyn against problems with known optimal gamma, verified by an
//! independent pointwise frequency sweep of the closed loop.

use crate::common::control::*;
use blimpsim::control::hinfsyn::{gamma_opt, hinfsyn, hinfsyn_at, HinfOptions};
use blimpsim::control::linalg::mat;
use blimpsim::control::lti::{lft_lower, StateSpace, C64};
use blimpsim::control::mixsyn::{augw, first_order_weight, mixsyn};
use blimpsim::control::riccati::care;
use blimpsim::control::ControlError;
use nalgebra::DMatrix;

/// Generalised plant of the normalised-coprime-factor robust stabilisation
/// problem ||[I; K](I - G K)^{-1} [I, G]||: y = G (u + w2) + w1, z = [y; u].
fn coprime_plant(g: &StateSpace) -> StateSpace {
    let (n, p, m) = (g.nstates(), g.noutputs(), g.ninputs());
    let mut b = DMatrix::zeros(n, p + 2 * m);
    b.columns_mut(p, m).copy_from(&g.b);
    b.columns_mut(p + m, m).copy_from(&g.b);
    let mut c = DMatrix::zeros(2 * p + m, n);
    c.rows_mut(0, p).copy_from(&g.c);
    c.rows_mut(p + m, p).copy_from(&g.c);
    let mut d = DMatrix::zeros(2 * p + m, p + 2 * m);
    for r0 in [0, p + m] {
        d.view_mut((r0, 0), (p, p)).copy_from(&DMatrix::identity(p, p));
        d.view_mut((r0, p), (p, m)).copy_from(&g.d);
        d.view_mut((r0, p + m), (p, m)).copy_from(&g.d);
    }
    d.view_mut((p, p + m), (m, m)).copy_from(&DMatrix::identity(m, m));
    StateSpace::new(g.a.clone(), b, c, d).unwrap()
}

/// McFarlane-Glover: gamma_opt = sqrt(1 + lambda_max(X Z)) with the control
/// and filter Riccati equations of G = (A, B, C, D), S = I + D'D, R = I + DD'.
fn coprime_gamma_opt(g: &StateSpace) -> f64 {
    let (p, m) = (g.noutputs(), g.ninputs());
    let s = DMatrix::identity(m, m) + g.d.transpose() * &g.d;
    let r = DMatrix::identity(p, p) + &g.d * g.d.transpose();
    let si = s.clone().try_inverse().unwrap();
    let ri = r.clone().try_inverse().unwrap();
    let ar = &g.a - &g.b * &si * g.d.transpose() * &g.c;
    let x = care(&ar, &g.b, &(g.c.transpose() * &ri * &g.c), &s).unwrap();
    let z = care(&ar.transpose(), &g.c.transpose(), &(&g.b * &si * g.b.transpose()), &r).unwrap();
    let lmax = blimpsim::control::eig::eigenvalues(&(x * z)).unwrap().iter().map(|l| l.re).fold(0.0, f64::max);
    (1.0 + lmax).sqrt()
}

/// Pointwise lower LFT F_l(P(jw), K(jw)) without any state-space closed loop.
fn lft_at(p: &StateSpace, k: &StateSpace, w: f64) -> DMatrix<C64> {
    let pj = p.freqresp(w).unwrap();
    let kj = k.freqresp(w).unwrap();
    let (ny, nu) = (k.ninputs(), k.noutputs());
    let (pz, mw) = (p.noutputs() - ny, p.ninputs() - nu);
    let p11 = pj.view((0, 0), (pz, mw)).into_owned();
    let p12 = pj.view((0, mw), (pz, nu)).into_owned();
    let p21 = pj.view((pz, 0), (ny, mw)).into_owned();
    let p22 = pj.view((pz, mw), (ny, nu)).into_owned();
    p11 + p12 * &kj * inv_c(&(DMatrix::<C64>::identity(ny, ny) - p22 * &kj)) * p21
}

fn check_solution(p: &StateSpace, nmeas: usize, ncon: usize, expect_gamma_opt: f64) {
    let opts = HinfOptions::default();
    let sol = hinfsyn(p, nmeas, ncon, &opts).unwrap();
    assert_close(sol.gamma_opt, expect_gamma_opt, 2e-4, "gamma_opt");
    assert!(sol.gamma_opt >= expect_gamma_opt * (1.0 - 1e-6), "bisection returns a feasible (upper) end");
    assert_close(sol.gamma, opts.margin * sol.gamma_opt, 1e-12, "design margin");
    let cl = lft_lower(p, &sol.k).unwrap();
    assert!(cl.poles().unwrap().iter().all(|l| l.re < 0.0), "internally stable");
    let (peak, _) = sweep_max(|w| sigma_max_c(&lft_at(p, &sol.k, w)), 1e-4, 1e4);
    assert!(peak < sol.gamma, "sweep peak {peak} exceeds gamma {}", sol.gamma);
    assert!(peak >= expect_gamma_opt * (1.0 - 1e-3), "no controller beats the optimum: {peak}");
    assert_close(sol.closed_loop_norm, peak, 1e-4, "level-set norm vs sweep");
    // Just below the optimum the problem is infeasible.
    let e = hinfsyn_at(p, nmeas, ncon, 0.99 * expect_gamma_opt);
    assert!(matches!(e, Err(ControlError::Infeasible { .. })), "{e:?}");
}

#[test]
fn coprime_factor_scalar_known_answers() {
    // b/(s - a), c = 1: X = (a + sqrt(a^2+b^2))/b^2, Z = a + sqrt(a^2+b^2).
    for (a, b) in [(1.0, 1.0), (-1.0, 1.0), (2.0, 0.5)] {
        let g = StateSpace::new(mat(&[&[a]]), mat(&[&[b]]), mat(&[&[1.0]]), mat(&[&[0.0]])).unwrap();
        let r = a + (a * a + b * b).sqrt();
        let expect = (1.0 + r * r / (b * b)).sqrt();
        if a == 1.0 && b == 1.0 {
            assert_close(expect, (4.0 + 2.0 * 2f64.sqrt()).sqrt(), 1e-14, "textbook 1/(s-1)");
        }
        check_solution(&coprime_plant(&g), 1, 1, expect);
    }
}

#[test]
fn coprime_factor_mimo_and_feedthrough() {
    let g = StateSpace::new(
        mat(&[&[0.0, 1.0, 0.0], &[0.5, -0.3, 1.0], &[0.0, 0.0, -2.0]]),
        mat(&[&[0.0, 1.0], &[1.0, 0.0], &[0.5, 1.0]]),
        mat(&[&[1.0, 0.0, 0.0], &[0.0, 0.0, 1.0]]),
        DMatrix::zeros(2, 2),
    )
    .unwrap();
    let expect = coprime_gamma_opt(&g);
    assert!(expect > 1.0);
    check_solution(&coprime_plant(&g), 2, 2, expect);
    // A biproper plant (s+2)/(s-1) makes D22, D11 and the cross terms nonzero.
    let g = StateSpace::from_tf(&[1.0, 2.0], &[1.0, -1.0]).unwrap();
    let p = coprime_plant(&g);
    assert!(p.d[(2, 2)] != 0.0, "D22 present");
    check_solution(&p, 1, 1, coprime_gamma_opt(&g));
}

#[test]
fn ill_posed_problems_are_clear_errors() {
    let g = StateSpace::new(mat(&[&[1.0]]), mat(&[&[1.0]]), mat(&[&[1.0]]), mat(&[&[0.0]])).unwrap();
    let mut p = coprime_plant(&g);
    // u no longer reaches z directly: D12 = 0.
    p.d[(1, 2)] = 0.0;
    let e = hinfsyn(&p, 1, 1, &HinfOptions::default()).unwrap_err();
    assert!(matches!(e, ControlError::IllPosed(ref m) if m.contains("D12")), "{e}");
    // The measurement is noise free: D21 = 0.
    let mut p = coprime_plant(&g);
    p.d[(2, 0)] = 0.0;
    let e = hinfsyn(&p, 1, 1, &HinfOptions::default()).unwrap_err();
    assert!(matches!(e, ControlError::IllPosed(ref m) if m.contains("D21")), "{e}");
    // Dimensions that leave no performance channel.
    assert!(matches!(hinfsyn(&p, 3, 1, &HinfOptions::default()), Err(ControlError::Dimension(_))));
}

#[test]
fn unstabilisable_plant_is_infeasible_not_nan() {
    // An unstable mode (s = 1) that u cannot move but w excites.
    let p = StateSpace::new(
        mat(&[&[1.0, 0.0], &[0.0, -1.0]]),
        mat(&[&[1.0, 0.0], &[0.0, 1.0]]),
        mat(&[&[1.0, 0.0], &[0.0, 0.0], &[1.0, 1.0]]),
        mat(&[&[0.0, 0.0], &[0.0, 1.0], &[1.0, 0.0]]),
    )
    .unwrap();
    let e = hinfsyn(&p, 1, 1, &HinfOptions::default()).unwrap_err();
    match e {
        ControlError::Infeasible { ref reason, .. } => assert!(reason.contains("stabilisable"), "{reason}"),
        other => panic!("expected infeasibility, got {other}"),
    }
    // Undetectable: the unstable mode never shows in y.
    let p = StateSpace::new(
        mat(&[&[1.0, 0.0], &[0.0, -1.0]]),
        mat(&[&[1.0, 0.0, 1.0], &[0.0, 1.0, 1.0]]),
        mat(&[&[1.0, 1.0], &[0.0, 0.0], &[0.0, 1.0]]),
        mat(&[&[0.0, 0.0, 0.0], &[0.0, 0.0, 1.0], &[0.0, 1.0, 0.0]]),
    )
    .unwrap();
    assert!(hinfsyn(&p, 1, 1, &HinfOptions::default()).is_err());
}

#[test]
fn exact_integrator_mixsyn_is_rejected_and_shift_fixes_it() {
    let g0 = StateSpace::new(mat(&[&[0.0]]), mat(&[&[1.0]]), mat(&[&[1.0]]), mat(&[&[0.0]])).unwrap();
    let ws = first_order_weight(0.5, 1.0, 1e-2).unwrap();
    let wks = first_order_weight(10.0, 10.0, 1e3).unwrap();
    let wt = first_order_weight(10.0, 1.0, 100.0).unwrap();
    let e = mixsyn(&g0, Some(&ws), Some(&wks), Some(&wt), &HinfOptions::default()).unwrap_err();
    assert!(e.to_string().contains("imaginary axis"), "{e}");
    let g = StateSpace::new(mat(&[&[-1e-4]]), mat(&[&[1.0]]), mat(&[&[1.0]]), mat(&[&[0.0]])).unwrap();
    let sol = mixsyn(&g, Some(&ws), Some(&wks), Some(&wt), &HinfOptions::default()).unwrap();
    assert!(sol.k.a.iter().chain(sol.k.b.iter()).chain(sol.k.c.iter()).all(|v| v.is_finite()));
    // And it holds on the exact integrator, by a pointwise sweep.
    let p0 = augw(&g0, Some(&ws), Some(&wks), Some(&wt)).unwrap();
    assert!(lft_lower(&p0, &sol.k).unwrap().poles().unwrap().iter().all(|l| l.re < 0.0));
    let (peak, _) = sweep_max(|w| sigma_max_c(&lft_at(&p0, &sol.k, w)), 1e-5, 1e5);
    assert!(peak < 1.02 * sol.gamma, "{peak} vs {}", sol.gamma);
}

#[test]
fn bad_weights_are_rejected() {
    assert!(matches!(StateSpace::from_tf(&[1.0, 0.0], &[1.0]), Err(ControlError::NotProper { num: 1, den: 0 })));
    assert!(first_order_weight(1.0, 1.0, -1.0).is_err(), "unstable weight pole");
    let g = StateSpace::new(mat(&[&[-1.0]]), mat(&[&[1.0]]), mat(&[&[1.0]]), mat(&[&[0.0]])).unwrap();
    let unstable = StateSpace::new(mat(&[&[1.0]]), mat(&[&[1.0]]), mat(&[&[1.0]]), mat(&[&[1.0]])).unwrap();
    assert!(augw(&g, Some(&unstable), None, None).is_err());
    // A strictly proper KS weight leaves D12 = 0: ill-posed, said so.
    let ws = first_order_weight(0.5, 1.0, 1e-2).unwrap();
    let wks = StateSpace::from_tf(&[1.0], &[1.0, 100.0]).unwrap();
    let e = mixsyn(&g, Some(&ws), Some(&wks), None, &HinfOptions::default()).unwrap_err();
    assert!(matches!(e, ControlError::IllPosed(_)), "{e}");
}

#[test]
fn gamma_opt_is_monotone_in_the_weight() {
    // Heavier sensitivity weight cannot lower the optimum.
    let g = StateSpace::new(mat(&[&[-1e-3]]), mat(&[&[1.0]]), mat(&[&[1.0]]), mat(&[&[0.0]])).unwrap();
    let wks = first_order_weight(10.0, 10.0, 1e3).unwrap();
    let mut last = 0.0;
    for k in [0.2, 0.5, 1.0, 2.0] {
        let ws = first_order_weight(k, 1.0, 1e-2).unwrap();
        let p = augw(&g, Some(&ws), Some(&wks), None).unwrap();
        let go = gamma_opt(&p, 1, 1, &HinfOptions::default()).unwrap();
        assert!(go >= last * (1.0 - 2e-4), "{go} < {last}");
        last = go;
    }
}
