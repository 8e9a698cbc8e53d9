//! The paper's H-infinity controllers, synthesised from its plant models and
//! weight table at every start-up (no stored matrices).
//!
//! Plants (paper, section "Robust Hybrid H-infinity-RL"; K maps e = r - y to u):
//! - turtle: two SISO channels, distance l' = -v and heading theta' = omega
//!   (B = diag(-1, 1), y = [l, theta]); one controller per channel.
//! - yaw: theta' = -20 u_zeta followed by a Pade approximation (order
//!   `pade_order`, default 2) of the 0.65 s delay.
//! - ascend/descend: x = [-l, z], y = [l, z] = diag(-1, 1) x, u = [eta, eps, delta],
//!   B_ascend = [0 -5 9.8; -0.4 -0.77 0], B_descend = [0 5 -9.8; -0.4 0.77 0].
//!
//! Regularisation (facts §3): with exact integrators the integrator modes
//! cannot be reached from the reference input, so the filter Riccati
//! equation has Hamiltonian eigenvalues at 0 and the standard problem is
//! ill-posed. We design on the plant with every integrator shifted to
//! `-eps` (`eps` = 1e-4 rad/s by default, ten times below the slowest weight
//! pole, 1.4e-3 rad/s), and then verify, independently of the solver, the
//! closed loop on the TRUE plant (exact integrators): internal stability,
//! its H-infinity norm by the level-set iteration, and the discrete loop at
//! the controller's sample rate. The shifted plant has less low-frequency
//! gain than the true one, so S, KS and T on the true plant are no larger at
//! low frequency than in the design.

use super::c2d::{c2d, Method};
use super::hinfsyn::{hinfsyn, HinfOptions};
use super::lti::{eigenvalues, lft_lower, mat, StateSpace, C64};
use super::mixsyn::{augw, augw_input_disturbance, first_order_weight, mixsyn, tracking_loop};
use super::norm::hinf_norm;
use super::pade::pade;
use super::qbound::{paper_q_bounds, QBound};
use super::{ControlError, Result};
use nalgebra::DMatrix;
use serde::Serialize;
use std::fmt;

/// One column of the paper's weight table. Each weight is
/// W(s) = (1/hf) (s + w_z)/(s + w_p) with low-frequency gain 1/lf:
/// W_S: hf = S_max, lf = S_min; W_T: hf = T_min, lf = T_max;
/// W_KS: hf = KS_min, lf = KS_max.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeightParams {
    pub t_max: f64,
    pub t_min: f64,
    pub ks_max: f64,
    pub ks_min: f64,
    pub s_max: f64,
    pub s_min: f64,
    pub w_ns: f64,
    pub w_zt: f64,
    pub w_nt: f64,
    pub w_zks: f64,
    pub w_nks: f64,
    pub w_zs: f64,
}

const SQRT2: f64 = std::f64::consts::SQRT_2;

/// Column "turtle" of the weight table.
pub fn turtle_weights() -> WeightParams {
    WeightParams {
        t_max: 5f64.sqrt(),
        t_min: 0.01,
        ks_max: 10.0,
        ks_min: 0.01,
        s_max: 2.0 * SQRT2,
        s_min: 0.001,
        w_ns: 0.00625 * SQRT2,
        w_zt: 25.0,
        w_nt: 2500.0 * 5f64.sqrt(),
        w_zks: 200.0,
        w_nks: 2e5,
        w_zs: 25.0,
    }
}

/// Column "blimp, yaw".
pub fn yaw_weights() -> WeightParams {
    WeightParams {
        t_max: 2.2f64.sqrt(),
        t_min: 0.01,
        ks_max: 0.8,
        ks_min: 0.01,
        s_max: SQRT2,
        s_min: 0.01,
        w_ns: 0.001 * SQRT2,
        w_zt: 0.2,
        w_nt: 20.0 * 2.2f64.sqrt(),
        w_zks: 0.8,
        w_nks: 64.0,
        w_zs: 0.2,
    }
}

/// Columns "blimp, as" and "blimp, ds" (identical).
pub fn altitude_weights() -> WeightParams {
    WeightParams {
        t_max: SQRT2,
        t_min: 0.01,
        ks_max: 0.5,
        ks_min: 0.01,
        s_max: SQRT2,
        s_min: 0.01,
        w_ns: 0.001 * SQRT2,
        w_zt: 0.2,
        w_nt: 20.0 * SQRT2,
        w_zks: 0.5,
        w_nks: 25.0,
        w_zs: 0.2,
    }
}

impl WeightParams {
    pub fn w_s(&self) -> Result<StateSpace> {
        first_order_weight(1.0 / self.s_max, self.w_zs, self.w_ns)
    }
    pub fn w_ks(&self) -> Result<StateSpace> {
        first_order_weight(1.0 / self.ks_min, self.w_zks, self.w_nks)
    }
    pub fn w_t(&self) -> Result<StateSpace> {
        first_order_weight(1.0 / self.t_min, self.w_zt, self.w_nt)
    }
}

/// The yaw delay of the paper, seconds.
pub const YAW_DELAY_S: f64 = 0.65;
/// Yaw-rate gain of the paper's yaw model, rad/s per unit rudder command.
pub const YAW_GAIN: f64 = -20.0;
/// Blimp controller period (10 Hz).
pub const BLIMP_DT_S: f64 = 0.1;
/// Turtle controller period (100 Hz).
pub const TURTLE_DT_S: f64 = 0.01;

/// How the exact-integrator plants are made to satisfy the assumptions of
/// the two-Riccati solution (facts §3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Regularisation {
    /// Design on the plant with every integrator moved to -eps_rad_s
    /// (default, eps = 1e-4 rad/s). Gives the orders of the original
    /// controllers (4, 6, 9). The central controller cancels the shifted
    /// pole with a zero, so on the true plant one closed-loop pole sits near
    /// -eps (time constant 1/eps, far beyond an episode) with a small residue.
    PoleShift { eps_rad_s: f64 },
    /// Keep the exact integrators and add an input-disturbance channel
    /// y = G (u + rho d) to the exogenous inputs; gamma_opt and gamma then
    /// refer to that enlarged problem (the achieved norm is always the
    /// original three-block one). Stronger low-frequency gain, higher gamma.
    InputDisturbance { rho: f64 },
}

impl Default for Regularisation {
    fn default() -> Self {
        Regularisation::PoleShift { eps_rad_s: 1e-4 }
    }
}

impl fmt::Display for Regularisation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Regularisation::PoleShift { eps_rad_s } => write!(
                f,
                "integrators shifted to -{eps_rad_s:e} rad/s for the design; verified on the exact integrators"
            ),
            Regularisation::InputDisturbance { rho } => write!(
                f,
                "exact integrators with an input-disturbance channel y = G(u + {rho} d); verified without it"
            ),
        }
    }
}

/// Options of the paper designs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SynthOptions {
    /// Order of the Pade approximation of the yaw delay.
    pub pade_order: usize,
    pub regularisation: Regularisation,
    pub hinf: HinfOptions,
    pub blimp_dt_s: f64,
    pub turtle_dt_s: f64,
}

impl Default for SynthOptions {
    fn default() -> Self {
        Self {
            pade_order: 2,
            regularisation: Regularisation::default(),
            hinf: HinfOptions::default(),
            blimp_dt_s: BLIMP_DT_S,
            turtle_dt_s: TURTLE_DT_S,
        }
    }
}

/// `x' = -eps x + B u`, `y = C x` (eps = 0: the exact integrators).
pub fn integrator_plant(b: DMatrix<f64>, c: DMatrix<f64>, eps_rad_s: f64) -> Result<StateSpace> {
    let n = b.nrows();
    let d = DMatrix::zeros(c.nrows(), b.ncols());
    StateSpace::new(DMatrix::identity(n, n) * (-eps_rad_s), b, c, d)
}

pub fn turtle_v_plant(eps_rad_s: f64) -> Result<StateSpace> {
    integrator_plant(mat(&[&[-1.0]]), mat(&[&[1.0]]), eps_rad_s)
}
pub fn turtle_omega_plant(eps_rad_s: f64) -> Result<StateSpace> {
    integrator_plant(mat(&[&[1.0]]), mat(&[&[1.0]]), eps_rad_s)
}
pub fn yaw_plant(eps_rad_s: f64, pade_order: usize) -> Result<StateSpace> {
    integrator_plant(mat(&[&[YAW_GAIN]]), mat(&[&[1.0]]), eps_rad_s)?.series(&pade(YAW_DELAY_S, pade_order)?)
}
pub fn ascend_plant(eps_rad_s: f64) -> Result<StateSpace> {
    integrator_plant(
        mat(&[&[0.0, -5.0, 9.8], &[-0.4, -0.77, 0.0]]),
        mat(&[&[-1.0, 0.0], &[0.0, 1.0]]),
        eps_rad_s,
    )
}
pub fn descend_plant(eps_rad_s: f64) -> Result<StateSpace> {
    integrator_plant(
        mat(&[&[0.0, 5.0, -9.8], &[-0.4, 0.77, 0.0]]),
        mat(&[&[-1.0, 0.0], &[0.0, 1.0]]),
        eps_rad_s,
    )
}

/// One synthesised and verified controller.
#[derive(Debug, Clone)]
pub struct Design {
    pub name: String,
    pub regularisation: String,
    pub gamma_opt: f64,
    pub gamma: f64,
    /// ||[W_S S; W_KS KS; W_T T]||_inf on the true plant.
    pub achieved_norm: f64,
    pub pade_order: Option<usize>,
    /// The true plant (exact integrators).
    pub plant: StateSpace,
    pub w_s: StateSpace,
    pub w_ks: StateSpace,
    pub w_t: StateSpace,
    /// Continuous controller, e = r - y -> u.
    pub k: StateSpace,
    /// Zero-order-hold discretisation at the loop rate.
    pub kd: StateSpace,
    pub controller_poles: Vec<C64>,
    /// Poles of the continuous loop u = K (r - y) on the true plant.
    pub closed_loop_poles: Vec<C64>,
    /// Largest |z| of the sampled loop (ZOH true plant with `kd`), < 1.
    pub discrete_spectral_radius: f64,
}

fn design(
    name: &str,
    plant: impl Fn(f64) -> Result<StateSpace>,
    w: &WeightParams,
    dt_s: f64,
    pade_order: Option<usize>,
    opts: &SynthOptions,
) -> Result<Design> {
    let true_plant = plant(0.0)?;
    let w_s = w.w_s()?.repeat_diag(true_plant.noutputs())?;
    let w_ks = w.w_ks()?.repeat_diag(true_plant.ninputs())?;
    let w_t = w.w_t()?.repeat_diag(true_plant.noutputs())?;
    let (ny, nu) = (true_plant.noutputs(), true_plant.ninputs());
    let sol = match opts.regularisation {
        Regularisation::PoleShift { eps_rad_s } => {
            if !(eps_rad_s > 0.0 && eps_rad_s.is_finite()) {
                return Err(ControlError::InvalidArgument(format!("integrator shift must be > 0, got {eps_rad_s} rad/s")));
            }
            mixsyn(&plant(eps_rad_s)?, Some(&w_s), Some(&w_ks), Some(&w_t), &opts.hinf)
        }
        Regularisation::InputDisturbance { rho } => {
            let p = augw_input_disturbance(&true_plant, Some(&w_s), Some(&w_ks), Some(&w_t), rho)?.balanced();
            hinfsyn(&p, ny, nu, &opts.hinf)
        }
    }
    .map_err(|e| match e {
        ControlError::Verification { reason, .. } => ControlError::Verification { name: name.into(), reason },
        other => other,
    })?;
    let verr = |reason: String| ControlError::Verification { name: name.to_string(), reason };
    // Independent check on the true plant: stability of the whole weighted
    // loop, then its norm by the level-set iteration (no Riccati involved).
    let cl = lft_lower(&augw(&true_plant, Some(&w_s), Some(&w_ks), Some(&w_t))?, &sol.k)?;
    if let Some(p) = cl.poles()?.iter().find(|p| p.re >= 0.0) {
        return Err(verr(format!("closed loop on the true plant has pole {p}")));
    }
    let achieved = hinf_norm(&cl)?.norm;
    let loop_cl = tracking_loop(&true_plant, &sol.k)?;
    let closed_loop_poles = sort_poles(loop_cl.poles()?);
    let kd = c2d(&sol.k, dt_s, Method::Zoh)?;
    let gd = c2d(&true_plant, dt_s, Method::Zoh)?;
    let dl = tracking_loop(&gd, &kd)?;
    let rho = eigenvalues(&dl.a)?.iter().map(|z| z.norm()).fold(0.0, f64::max);
    if !(rho < 1.0) {
        return Err(verr(format!("sampled loop at {dt_s} s is unstable (spectral radius {rho:.6})")));
    }
    Ok(Design {
        name: name.to_string(),
        regularisation: opts.regularisation.to_string(),
        gamma_opt: sol.gamma_opt,
        gamma: sol.gamma,
        achieved_norm: achieved,
        pade_order,
        plant: true_plant,
        w_s,
        w_ks,
        w_t,
        controller_poles: sort_poles(sol.k.poles()?),
        k: sol.k,
        kd,
        closed_loop_poles,
        discrete_spectral_radius: rho,
    })
}

fn sort_poles(mut p: Vec<C64>) -> Vec<C64> {
    p.sort_by(|a, b| b.re.total_cmp(&a.re).then(a.im.total_cmp(&b.im)));
    p
}

/// All controllers of the paper and the q-bound table.
#[derive(Debug, Clone)]
pub struct PaperDesigns {
    pub turtle_v: Design,
    pub turtle_omega: Design,
    pub yaw: Design,
    pub ascend: Design,
    pub descend: Design,
    pub q_bound: Vec<QBound>,
}

impl PaperDesigns {
    pub fn all(&self) -> [&Design; 5] {
        [&self.turtle_v, &self.turtle_omega, &self.yaw, &self.ascend, &self.descend]
    }
}

pub fn design_turtle_v(opts: &SynthOptions) -> Result<Design> {
    design("turtle_v", turtle_v_plant, &turtle_weights(), opts.turtle_dt_s, None, opts)
}
pub fn design_turtle_omega(opts: &SynthOptions) -> Result<Design> {
    design("turtle_omega", turtle_omega_plant, &turtle_weights(), opts.turtle_dt_s, None, opts)
}
pub fn design_yaw(opts: &SynthOptions) -> Result<Design> {
    let order = opts.pade_order;
    design("yaw", |eps| yaw_plant(eps, order), &yaw_weights(), opts.blimp_dt_s, Some(order), opts)
}
pub fn design_ascend(opts: &SynthOptions) -> Result<Design> {
    design("ascend", ascend_plant, &altitude_weights(), opts.blimp_dt_s, None, opts)
}
pub fn design_descend(opts: &SynthOptions) -> Result<Design> {
    design("descend", descend_plant, &altitude_weights(), opts.blimp_dt_s, None, opts)
}

pub fn synthesize_all_with(opts: &SynthOptions) -> Result<PaperDesigns> {
    Ok(PaperDesigns {
        turtle_v: design_turtle_v(opts)?,
        turtle_omega: design_turtle_omega(opts)?,
        yaw: design_yaw(opts)?,
        ascend: design_ascend(opts)?,
        descend: design_descend(opts)?,
        q_bound: paper_q_bounds()?,
    })
}

/// Synthesises every controller of the paper with the default options
/// (Pade order 2, margin 1.05 above gamma_opt). Runs at start-up.
pub fn synthesize_all() -> Result<PaperDesigns> {
    synthesize_all_with(&SynthOptions::default())
}

/// Wall-clock seconds to synthesise (and verify) all controllers, for
/// `blimpsim bench`.
pub fn time_synthesis_s() -> Result<f64> {
    let t0 = std::time::Instant::now();
    synthesize_all()?;
    Ok(t0.elapsed().as_secs_f64())
}

// ---------------------------------------------------------------- report

#[derive(Debug, Clone, Serialize)]
pub struct MatricesJson {
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    #[serde(rename = "C")]
    pub c: Vec<Vec<f64>>,
    #[serde(rename = "D")]
    pub d: Vec<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct ControllerJson {
    pub name: String,
    pub gamma_opt: f64,
    pub gamma: f64,
    pub achieved_norm: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pade_order: Option<usize>,
    pub continuous: MatricesJson,
    pub discrete: MatricesJson,
    /// [re, im] pairs.
    pub controller_poles: Vec<[f64; 2]>,
    pub closed_loop_poles: Vec<[f64; 2]>,
}

#[derive(Debug, Clone, Serialize)]
pub struct SynthReport {
    pub controllers: Vec<ControllerJson>,
    pub q_bound: Vec<QBound>,
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|i| m.row(i).iter().copied().collect()).collect()
}

fn matrices(s: &StateSpace) -> MatricesJson {
    MatricesJson { a: rows(&s.a), b: rows(&s.b), c: rows(&s.c), d: rows(&s.d), dt: s.dt_s() }
}

fn pairs(p: &[C64]) -> Vec<[f64; 2]> {
    p.iter().map(|z| [z.re, z.im]).collect()
}

impl SynthReport {
    pub fn new(d: &PaperDesigns) -> Self {
        let controllers = d
            .all()
            .iter()
            .map(|x| ControllerJson {
                name: x.name.clone(),
                gamma_opt: x.gamma_opt,
                gamma: x.gamma,
                achieved_norm: x.achieved_norm,
                pade_order: x.pade_order,
                continuous: matrices(&x.k),
                discrete: matrices(&x.kd),
                controller_poles: pairs(&x.controller_poles),
                closed_loop_poles: pairs(&x.closed_loop_poles),
            })
            .collect();
        Self { controllers, q_bound: d.q_bound.clone() }
    }
}

fn fmt_poles(p: &[C64]) -> String {
    p.iter()
        .map(|z| if z.im.abs() < 1e-12 * z.norm().max(1e-300) { format!("{:.4e}", z.re) } else { format!("{:.4e}{:+.4e}j", z.re, z.im) })
        .collect::<Vec<_>>()
        .join(", ")
}

impl fmt::Display for PaperDesigns {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{:<13} {:>10} {:>10} {:>14} {:>6} {:>6} {:>8}",
            "controller", "gamma_opt", "gamma", "achieved_norm", "order", "pade", "dt_s"
        )?;
        for d in self.all() {
            writeln!(
                f,
                "{:<13} {:>10.5} {:>10.5} {:>14.5} {:>6} {:>6} {:>8}",
                d.name,
                d.gamma_opt,
                d.gamma,
                d.achieved_norm,
                d.k.nstates(),
                d.pade_order.map(|o| o.to_string()).unwrap_or_else(|| "-".into()),
                d.kd.dt_s().unwrap_or(0.0)
            )?;
        }
        for d in self.all() {
            writeln!(f, "\n{}: {}", d.name, d.regularisation)?;
            writeln!(f, "  controller poles:  {}", fmt_poles(&d.controller_poles))?;
            writeln!(f, "  closed-loop poles: {}", fmt_poles(&d.closed_loop_poles))?;
            writeln!(f, "  sampled-loop spectral radius: {:.6}", d.discrete_spectral_radius)?;
        }
        writeln!(f, "\nq bound (paper eq. constraint2): q >= 1 - |W_T(jw)| ||u|| / ||u - a||")?;
        writeln!(f, "{:<8} {:>12} {:>10} {:>12} {:>14}", "sim", "omega_rad_s", "|W_T|", "q_min_worst", "q_min_average")?;
        for q in &self.q_bound {
            writeln!(
                f,
                "{:<8} {:>12} {:>10.2} {:>12.2} {:>14.2}",
                q.name, q.omega_rad_s, q.wt_gain, q.q_min_worst, q.q_min_average
            )?;
        }
        Ok(())
    }
}
