//! The paper's controllers: stability and achieved norm on the true plants,
//! checked by an independent pointwise frequency sweep; structure; q bounds.

use crate::common::control::*;
use blimpsim::control::lti::lft_lower;
use blimpsim::control::mixsyn::augw;
use blimpsim::control::paper::{self, Design, Regularisation, SynthOptions, SynthReport};
use blimpsim::control::synthesize_all_with;
use blimpsim::control::weights;
use nalgebra::DMatrix;

fn sweep_norm(d: &Design) -> (f64, f64) {
    sweep_max(|w| sigma_max_c(&mixed_sensitivity_at(&d.plant, &d.k, &d.w_s, &d.w_ks, &d.w_t, w)), 1e-6, 1e6)
}

fn check_design(d: &Design) {
    // The true plant has exact integrators.
    assert!(d.plant.poles().unwrap().iter().filter(|p| p.norm() < 1e-12).count() >= 1, "{}: exact integrators", d.name);
    // Internal stability of the weighted loop on the true plant, rebuilt here.
    let cl = lft_lower(&augw(&d.plant, Some(&d.w_s), Some(&d.w_ks), Some(&d.w_t)).unwrap(), &d.k).unwrap();
    assert!(cl.poles().unwrap().iter().all(|p| p.re < 0.0), "{}: unstable closed loop", d.name);
    assert!(d.closed_loop_poles.iter().all(|p| p.re < 0.0), "{}", d.name);
    assert!(d.discrete_spectral_radius < 1.0, "{}: sampled loop", d.name);
    let (peak, w) = sweep_norm(d);
    assert!(d.achieved_norm < 1.3, "{}: achieved norm {}", d.name, d.achieved_norm);
    assert!(peak <= d.achieved_norm * (1.0 + 1e-6), "{}: sweep {peak} above reported {}", d.name, d.achieved_norm);
    assert!(
        peak >= d.achieved_norm * (1.0 - 1e-4),
        "{}: sweep {peak} at {w} below reported {}",
        d.name,
        d.achieved_norm
    );
    assert!(d.gamma_opt <= d.gamma && d.gamma <= 1.1 * d.gamma_opt, "{}: margin", d.name);
    assert!(
        (d.achieved_norm - d.gamma).abs() < 0.1 * d.gamma,
        "{}: achieved {} far from gamma {}",
        d.name,
        d.achieved_norm,
        d.gamma
    );
}

#[test]
fn every_controller_stabilises_its_true_plant_within_the_norm_target() {
    for d in designs().all() {
        check_design(d);
    }
}

#[test]
fn orders_and_rates() {
    let d = designs();
    assert_eq!(d.turtle_v.k.nstates(), 4);
    assert_eq!(d.turtle_omega.k.nstates(), 4);
    assert_eq!(d.yaw.k.nstates(), 6);
    assert_eq!(d.ascend.k.nstates(), 9);
    assert_eq!(d.descend.k.nstates(), 9);
    assert_eq!(d.yaw.pade_order, Some(2));
    assert_eq!(d.turtle_v.kd.dt_s(), Some(0.01));
    assert_eq!(d.yaw.kd.dt_s(), Some(0.1));
    assert_eq!(d.ascend.kd.dt_s(), Some(0.1));
    assert_eq!((d.ascend.k.ninputs(), d.ascend.k.noutputs()), (2, 3));
    // The discrete controller is the ZOH image: same DC gain, poles e^{p dt}.
    for x in d.all() {
        let kc = x.k.freqresp(1e-2).unwrap();
        let kd = x.kd.freqresp(1e-2).unwrap();
        assert_mat_close(&kd, &kc, 2e-2, &x.name);
    }
}

#[test]
fn pade_order_is_a_parameter() {
    for order in [1usize, 3] {
        let o = SynthOptions { pade_order: order, ..SynthOptions::default() };
        let yaw = paper::design_yaw(&o).unwrap();
        assert_eq!(yaw.k.nstates(), 4 + order);
        assert_eq!(yaw.pade_order, Some(order));
        check_design(&yaw);
    }
}

#[test]
fn structural_symmetries() {
    let d = designs();
    // B_descend = B_ascend diag(1, -1, -1) => K_descend = diag(1, -1, -1) K_ascend.
    let flip = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, -1.0, -1.0]));
    let flipped = d.ascend.k.premul(&flip).unwrap();
    // G_v = -G_omega with identical weights => K_v = -K_omega.
    for w in [1e-4, 0.1, 1.0, 10.0, 1e3] {
        assert_mat_close(&d.descend.k.freqresp(w).unwrap(), &flipped.freqresp(w).unwrap(), 1e-6, "descend vs ascend");
        assert_mat_close(
            &d.turtle_v.k.freqresp(w).unwrap(),
            &d.turtle_omega.k.neg().freqresp(w).unwrap(),
            1e-6,
            "v vs omega",
        );
    }
}

#[test]
fn weight_table_is_consistent() {
    // Each weight: high-frequency gain 1/hf, low-frequency gain 1/lf (this
    // checks the transcription: w_p = w_z lf / hf for every column).
    for w in [weights::turtle_weights(), weights::yaw_weights(), weights::altitude_weights()] {
        let pairs = [
            (w.w_s().unwrap(), w.s_max, w.s_min),
            (w.w_ks().unwrap(), w.ks_min, w.ks_max),
            (w.w_t().unwrap(), w.t_min, w.t_max),
        ];
        for (ws, hf, lf) in pairs {
            assert_close(ws.dcgain().unwrap()[(0, 0)], 1.0 / lf, 1e-9, "low-frequency gain");
            assert_close(ws.freqresp(1e12).unwrap()[(0, 0)].norm(), 1.0 / hf, 1e-5, "high-frequency gain");
        }
    }
}

#[test]
fn q_bounds_reproduce_the_paper() {
    let q = &designs().q_bound;
    assert_eq!(q.len(), 2);
    let t = q.iter().find(|b| b.name == "turtle").unwrap();
    let b = q.iter().find(|b| b.name == "blimp").unwrap();
    assert_eq!((t.omega_rad_s, b.omega_rad_s), (100.0, 10.0));
    assert_eq!(format!("{:.2}", t.wt_gain), "1.84");
    assert_eq!(format!("{:.2}", b.wt_gain), "33.34");
    assert_eq!(format!("{:.2}", t.q_min_worst), "0.08");
    assert_eq!(b.q_min_worst, 0.0);
    assert_eq!((t.q_min_average, b.q_min_average), (0.0, 0.0));
}

#[test]
fn input_disturbance_regularisation_also_verifies() {
    let o = SynthOptions { regularisation: Regularisation::InputDisturbance { rho: 1e-3 }, ..SynthOptions::default() };
    let d = synthesize_all_with(&o).unwrap();
    for x in d.all() {
        check_design(x);
        assert!(x.regularisation.contains("input-disturbance"));
    }
    // Its controllers keep low-frequency gain where the pole shift cancels it.
    let shift = designs();
    assert!(d.turtle_v.k.dcgain().unwrap()[(0, 0)].abs() > 5.0 * shift.turtle_v.k.dcgain().unwrap()[(0, 0)].abs());
}

#[test]
fn bad_options_are_errors() {
    let o = SynthOptions { regularisation: Regularisation::PoleShift { eps_rad_s: 0.0 }, ..SynthOptions::default() };
    assert!(synthesize_all_with(&o).is_err());
    let o = SynthOptions { pade_order: 99, ..SynthOptions::default() };
    assert!(synthesize_all_with(&o).is_err());
}

#[test]
fn json_report_has_the_specified_shape() {
    let v = serde_json::to_value(SynthReport::new(designs())).unwrap();
    let obj = v.as_object().unwrap();
    assert_eq!(obj.keys().collect::<Vec<_>>(), vec!["controllers", "q_bound"]);
    let names: Vec<&str> = v["controllers"].as_array().unwrap().iter().map(|c| c["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["turtle_v", "turtle_omega", "yaw", "ascend", "descend"]);
    for c in v["controllers"].as_array().unwrap() {
        let mut keys: Vec<&str> = c.as_object().unwrap().keys().map(|k| k.as_str()).collect();
        keys.sort();
        let mut expect = vec![
            "name",
            "gamma_opt",
            "gamma",
            "achieved_norm",
            "continuous",
            "discrete",
            "controller_poles",
            "closed_loop_poles",
        ];
        if c["name"] == "yaw" {
            expect.push("pade_order");
        }
        expect.sort();
        assert_eq!(keys, expect);
        for m in ["A", "B", "C", "D"] {
            assert!(c["continuous"][m].is_array() && c["discrete"][m].is_array());
        }
        assert!(c["continuous"].get("dt").is_none());
        assert!(c["discrete"]["dt"].as_f64().unwrap() > 0.0);
        let n = c["continuous"]["A"].as_array().unwrap().len();
        assert_eq!(c["controller_poles"].as_array().unwrap().len(), n);
    }
    for q in v["q_bound"].as_array().unwrap() {
        for k in ["name", "omega_rad_s", "wt_gain", "q_min_worst", "q_min_average"] {
            assert!(q.get(k).is_some(), "{k}");
        }
    }
    let text = designs().to_string();
    assert!(text.contains("q_min_worst") && text.contains("integrators shifted"));
}
