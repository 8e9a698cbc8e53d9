//! Runtime H-infinity base controllers: the discretised designs with
//! saturation and anti-windup, wrapped as [`BaseController`]s.
//!
//! Sign conventions: those of the original code and its Gazebo vehicle.
//! The paper's plants read z as goal altitude minus blimp altitude (its
//! z' = -0.4 eta - 0.77 eps: a positive elevator climbs, a steeper stick
//! climbs) and theta as the NED heading (theta' = -20 u_zeta: a positive
//! rudder turns left); the controllers are fed the original's error vector
//! e = [-planar distance, blimp altitude - goal altitude, -yaw error].

use super::lti::StateSpace;
use super::paper::PaperDesigns;
use super::riccati::dare;
use super::{ControlError, Result};
use crate::env::{blimp_channels, blimp_errors, turtle_actions, turtle_errors, BaseController};
use nalgebra::{DMatrix, DVector};

/// Anti-windup observer weight: Q = I on the balanced controller state and
/// R_ii = ANTIWINDUP_R * ||C_i||^2 per output (invariant to output scaling).
pub const ANTIWINDUP_R: f64 = 0.01;

/// Optional prescribed decay rate of the anti-windup observer (rad/s):
/// solving the Riccati equation for A / alpha, alpha = e^{-w dt}, forces
/// spectral radius(A - L C) < alpha. Default 0 (plain Kalman gain), chosen by
/// closed-loop simulation: the designs pair each slow W_S pole (1.4e-3,
/// 8.8e-3 rad/s) with a zero near the shifted integrator, so the slow mode
/// is a lag that lowers the gain under a persistent error rather than an
/// integrator that winds up. Forcing it fast makes the observer store the
/// saturation deficit in that slow mode, which then holds the command at the
/// opposite limit (in simulation the turtle stalls at v = 0 about a metre
/// short of its goal); the Kalman gain corrects mostly the fast modes and
/// still bounds any true integrator (see the PI test).
pub const ANTIWINDUP_RATE_RAD_S: f64 = 0.0;

/// A discrete controller `x+ = A x + B e, u = C x + D e` with output limits,
/// run in observer form
/// `x+ = (A - L C) x + (B - L D) e + L sat(u)`.
/// When nothing saturates this is exactly the linear controller; when a
/// channel saturates, the state is driven by the command actually applied,
/// so slow (near-integrator) modes do not wind up. L comes from a discrete
/// Riccati equation (see [`ANTIWINDUP_RATE_RAD_S`]), so A - L C is Schur stable.
#[derive(Debug, Clone)]
pub struct SaturatedController {
    a_aw: DMatrix<f64>,
    b_aw: DMatrix<f64>,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    l: DMatrix<f64>,
    c: DMatrix<f64>,
    d: DMatrix<f64>,
    lo: DVector<f64>,
    hi: DVector<f64>,
    x: DVector<f64>,
    xn: DVector<f64>,
    e: DVector<f64>,
    u: DVector<f64>,
    dt_s: f64,
}

impl SaturatedController {
    pub fn new(kd: &StateSpace, lo: &[f64], hi: &[f64]) -> Result<Self> {
        Self::with_antiwindup(kd, lo, hi, ANTIWINDUP_RATE_RAD_S, ANTIWINDUP_R)
    }

    /// The linear controller with its output clipped and its state running
    /// on unaware of the clip (L = 0): how the original ran its designs.
    pub fn without_antiwindup(kd: &StateSpace, lo: &[f64], hi: &[f64]) -> Result<Self> {
        let mut c = Self::with_antiwindup(kd, lo, hi, ANTIWINDUP_RATE_RAD_S, ANTIWINDUP_R)?;
        c.l.fill(0.0);
        c.a_aw = c.a.clone();
        c.b_aw = c.b.clone();
        Ok(c)
    }

    /// As [`Self::new`] with an explicit observer decay rate (rad/s, >= 0)
    /// and output weight.
    pub fn with_antiwindup(kd: &StateSpace, lo: &[f64], hi: &[f64], rate_rad_s: f64, r_weight: f64) -> Result<Self> {
        if !(rate_rad_s >= 0.0 && r_weight > 0.0) {
            return Err(ControlError::InvalidArgument(format!("anti-windup rate {rate_rad_s}, weight {r_weight}")));
        }
        let dt_s =
            kd.dt_s().ok_or_else(|| ControlError::TimeBase("runtime controllers need a discrete system".into()))?;
        let p = kd.noutputs();
        if lo.len() != p || hi.len() != p {
            return Err(ControlError::Dimension(format!("{p} outputs but {} / {} limits", lo.len(), hi.len())));
        }
        if lo.iter().zip(hi).any(|(a, b)| !(a.is_finite() && b.is_finite() && a <= b)) {
            return Err(ControlError::InvalidArgument(format!("invalid output limits {lo:?} .. {hi:?}")));
        }
        let k = kd.balanced();
        let n = k.nstates();
        let r = DMatrix::from_diagonal(&DVector::from_iterator(
            p,
            (0..p).map(|i| r_weight * (k.c.row(i).norm_squared() + f64::MIN_POSITIVE.sqrt())),
        ));
        let alpha = (-rate_rad_s * dt_s).exp();
        let l = if n == 0 {
            DMatrix::zeros(0, p)
        } else {
            // Filter DARE (dual of the control one) for the pair (A/alpha, C).
            let a_s = &k.a / alpha;
            let x = dare(&a_s.transpose(), &k.c.transpose(), &DMatrix::identity(n, n), &r)?;
            let s = &r + &k.c * &x * k.c.transpose();
            let rhs = &k.c * &x * a_s.transpose();
            s.lu().solve(&rhs).ok_or_else(|| ControlError::Singular("anti-windup gain".into()))?.transpose() * alpha
        };
        Ok(Self {
            a_aw: &k.a - &l * &k.c,
            b_aw: &k.b - &l * &k.d,
            a: k.a.clone(),
            b: k.b.clone(),
            l,
            c: k.c.clone(),
            d: k.d.clone(),
            lo: DVector::from_column_slice(lo),
            hi: DVector::from_column_slice(hi),
            x: DVector::zeros(n),
            xn: DVector::zeros(n),
            e: DVector::zeros(k.ninputs()),
            u: DVector::zeros(p),
            dt_s,
        })
    }

    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }
    pub fn ninputs(&self) -> usize {
        self.e.len()
    }
    pub fn reset(&mut self) {
        self.x.fill(0.0);
    }
    pub fn state(&self) -> &DVector<f64> {
        &self.x
    }
    /// A - L C, the state matrix while saturated (Schur stable).
    pub fn observer_matrix(&self) -> &DMatrix<f64> {
        &self.a_aw
    }

    /// One sample: returns the saturated command. Non-finite errors (or a
    /// slice of the wrong length) leave the state untouched and return the
    /// command of a zero error.
    pub fn step(&mut self, e: &[f64]) -> &[f64] {
        let finite = e.len() == self.e.len() && e.iter().all(|v| v.is_finite());
        if finite {
            self.e.copy_from_slice(e);
        } else {
            self.e.fill(0.0);
        }
        self.u.gemv(1.0, &self.c, &self.x, 0.0);
        self.u.gemv(1.0, &self.d, &self.e, 1.0);
        for i in 0..self.u.len() {
            self.u[i] = self.u[i].clamp(self.lo[i], self.hi[i]);
        }
        if finite {
            self.xn.gemv(1.0, &self.a_aw, &self.x, 0.0);
            self.xn.gemv(1.0, &self.b_aw, &self.e, 1.0);
            self.xn.gemv(1.0, &self.l, &self.u, 1.0);
            std::mem::swap(&mut self.x, &mut self.xn);
        }
        self.u.as_slice()
    }
}

/// Lower speed clamp of the H-infinity turtle, m/s (the original's
/// `get_y1(y_max=10, y_min=1)`).
pub const HINF_TURTLE_V_MIN_MPS: f64 = 1.0;

/// The turtle's H-infinity controller: two SISO channels at 100 Hz.
/// Inputs: e_v = -distance (y = l), e_omega = heading error (y = theta is
/// heading minus bearing, theta' = omega). Physical limits v in [1, 10] m/s,
/// omega in [-20, 20] rad/s; outputs normalised with `turtle_actions`.
#[derive(Debug, Clone)]
pub struct HinfTurtle {
    v: SaturatedController,
    omega: SaturatedController,
}

impl HinfTurtle {
    pub fn new(d: &PaperDesigns) -> Result<Self> {
        Ok(Self {
            // The original clamps the speed to [1, 10] m/s: the turtle never
            // stalls short of a goal.
            v: SaturatedController::new(&d.turtle_v.kd, &[HINF_TURTLE_V_MIN_MPS], &[turtle_actions::V_MAX_MPS])?,
            omega: SaturatedController::new(
                &d.turtle_omega.kd,
                &[-turtle_actions::OMEGA_MAX_RAD_S],
                &[turtle_actions::OMEGA_MAX_RAD_S],
            )?,
        })
    }

    /// Physical commands (v m/s, omega rad/s) for the raw errors.
    pub fn physical_command(&mut self, errors: &[f64]) -> (f64, f64) {
        assert!(errors.len() >= turtle_errors::LEN, "turtle error vector needs {} entries", turtle_errors::LEN);
        let v = self.v.step(&[-errors[turtle_errors::DISTANCE_M]])[0];
        let w = self.omega.step(&[errors[turtle_errors::HEADING_ERROR_RAD]])[0];
        (v, w)
    }
}

impl BaseController for HinfTurtle {
    fn name(&self) -> &str {
        "hinf"
    }
    fn reset(&mut self) {
        self.v.reset();
        self.omega.reset();
    }
    fn command(&mut self, errors: &[f64]) -> Vec<f64> {
        let (v, w) = self.physical_command(errors);
        vec![
            turtle_actions::v_to_normalised(v).clamp(-1.0, 1.0),
            turtle_actions::omega_to_normalised(w).clamp(-1.0, 1.0),
        ]
    }
}

/// Altitude mode of the blimp controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AltitudeMode {
    Ascend,
    Descend,
}

/// Trim and clamp of one altitude mode, per command channel
/// (rudder, elevator, servo, thrust), as the original runs them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeTrim {
    pub trim: [f64; 4],
    pub lo: [f64; 4],
    pub hi: [f64; 4],
}

pub const ASCEND_TRIM: ModeTrim =
    ModeTrim { trim: [0.0, 0.0, -1.0, 0.5], lo: [-1.0, -1.0, -1.0, 0.4], hi: [1.0, 1.0, -0.5, 0.6] };
pub const DESCEND_TRIM: ModeTrim =
    ModeTrim { trim: [0.0, 0.0, 1.0, -0.5], lo: [-1.0, -1.0, 0.5, -0.6], hi: [1.0, 1.0, 1.0, -0.4] };

/// Which design the descend mode runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DescendDesign {
    /// The ascend controller, as the authors flew it (their matlab.mat has
    /// Kds = Kas: Hinf_blimp_MIMO_SISO.m synthesises K3 from the ascend
    /// plant): the default.
    #[default]
    Ascend,
    /// The paper's separate design on its descend model B_ds.
    PaperModel,
}

/// The yaw loop's gain as the authors' test ran it, on the stored design
/// K_ya fed the yaw error in degrees. IDENTIFIED from their logged
/// H-infinity coil flight (`Hinf1_W0_B1`, q = 1, on the gazebo plant):
/// flying the logged flight's start with gains 3 .. 5 (seeds 0-4), the
/// mean rudder over the 10 s after each waypoint hit (hits 2-15) is closest
/// to the logged one at 4 (rms 0.142 +- 0.002 of the command range,
/// against 0.454 at gain 1; saturated-rudder fraction of the flight 0.29,
/// logged 0.33; docs/physics.md, "The controllers as the authors' test ran
/// them").
///
/// Why the stored design is not what ran: the original runtime passes the
/// yaw error to its SISO simulation as a one-element array, and numpy
/// broadcasting turns the state update `x = A x + B u` into an n x n
/// matrix whose first column it reads back, i.e. it runs
/// `x+ = A x + 1 b_0 e` (every state driven by B's first entry) on the
/// yaw error in radians. That controller depends on the realisation of
/// the authors' matrices, which we do not have; its logged behaviour is
/// four times K_ya on degrees.
pub const AS_RUN_YAW_GAIN: f64 = 4.0;

/// How the blimp's yaw loop runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum YawLoop {
    /// As the authors' test ran it: K_ya on the yaw error in degrees times
    /// [`AS_RUN_YAW_GAIN`] (the default).
    #[default]
    AsRun,
    /// The design as synthesised on the paper's yaw plant (deg/s), fed the
    /// yaw error in degrees.
    Design,
}

impl YawLoop {
    /// The factor on the yaw error in degrees.
    pub fn gain(self) -> f64 {
        match self {
            YawLoop::AsRun => AS_RUN_YAW_GAIN,
            YawLoop::Design => 1.0,
        }
    }
}

/// How the blimp's H-infinity controllers run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct HinfBlimpOptions {
    pub descend: DescendDesign,
    /// Observer-form anti-windup under saturation. Off by default: the
    /// paper's numbers were produced without it (the original only clips
    /// the output; the state runs on linearly).
    pub antiwindup: bool,
    #[serde(default)]
    pub yaw: YawLoop,
}

/// The blimp's H-infinity controller at 10 Hz, run as the authors ran it:
/// inputs e = [-planar distance, blimp altitude - goal altitude] for the
/// altitude controller and -(yaw error) in degrees for the yaw loop (the
/// paper's yaw plant theta' = -20 u_zeta is in deg/s: full rudder turns the
/// blimp at ~20 deg/s), times the yaw gain the authors' test ran
/// ([`YawLoop`]). The ascend mode runs while the blimp is at or below
/// the waypoint, the descend mode above it; each mode's output is a
/// deviation from its trim, clamped to the mode's window. Each mode keeps
/// its own state, frozen while the other mode runs (as the original);
/// every state resets at a waypoint hit.
#[derive(Debug, Clone)]
pub struct HinfBlimp {
    yaw: SaturatedController,
    ascend: SaturatedController,
    descend: SaturatedController,
    mode: Option<AltitudeMode>,
    options: HinfBlimpOptions,
}

fn deviation_limits(t: &ModeTrim) -> ([f64; 3], [f64; 3]) {
    let ch = [blimp_channels::ELEVATOR, blimp_channels::SERVO, blimp_channels::THRUST];
    let lo = ch.map(|c| t.lo[c] - t.trim[c]);
    let hi = ch.map(|c| t.hi[c] - t.trim[c]);
    (lo, hi)
}

impl HinfBlimp {
    /// The authors' configuration: descend runs the ascend design, no
    /// anti-windup, the yaw loop as it ran.
    pub fn new(d: &PaperDesigns) -> Result<Self> {
        Self::with_options(d, HinfBlimpOptions::default())
    }

    pub fn with_options(d: &PaperDesigns, options: HinfBlimpOptions) -> Result<Self> {
        let make = |kd: &StateSpace, lo: &[f64], hi: &[f64]| {
            if options.antiwindup {
                SaturatedController::new(kd, lo, hi)
            } else {
                SaturatedController::without_antiwindup(kd, lo, hi)
            }
        };
        let (alo, ahi) = deviation_limits(&ASCEND_TRIM);
        let (dlo, dhi) = deviation_limits(&DESCEND_TRIM);
        let descend_design = match options.descend {
            DescendDesign::Ascend => &d.ascend.kd,
            DescendDesign::PaperModel => &d.descend.kd,
        };
        Ok(Self {
            yaw: make(&d.yaw.kd, &[-1.0], &[1.0])?,
            ascend: make(&d.ascend.kd, &alo, &ahi)?,
            descend: make(descend_design, &dlo, &dhi)?,
            mode: None,
            options,
        })
    }

    pub fn options(&self) -> HinfBlimpOptions {
        self.options
    }

    pub fn mode(&self) -> Option<AltitudeMode> {
        self.mode
    }
}

impl BaseController for HinfBlimp {
    fn name(&self) -> &str {
        "hinf"
    }
    fn reset(&mut self) {
        self.yaw.reset();
        self.ascend.reset();
        self.descend.reset();
        self.mode = None;
    }
    fn command(&mut self, errors: &[f64]) -> Vec<f64> {
        assert!(errors.len() >= blimp_errors::LEN, "blimp error vector needs {} entries", blimp_errors::LEN);
        // The original's e2: blimp altitude minus goal altitude.
        let above_m = -errors[blimp_errors::ALTITUDE_ERROR_M];
        let mode = if above_m.is_nan() {
            self.mode.unwrap_or(AltitudeMode::Ascend)
        } else if above_m <= 0.0 {
            AltitudeMode::Ascend
        } else {
            AltitudeMode::Descend
        };
        self.mode = Some(mode);
        let (ctrl, trim) = match mode {
            AltitudeMode::Ascend => (&mut self.ascend, &ASCEND_TRIM),
            AltitudeMode::Descend => (&mut self.descend, &DESCEND_TRIM),
        };
        let du = ctrl.step(&[-errors[blimp_errors::PLANAR_DISTANCE_M], above_m]);
        let mut out = trim.trim.to_vec();
        out[blimp_channels::ELEVATOR] += du[0];
        out[blimp_channels::SERVO] += du[1];
        out[blimp_channels::THRUST] += du[2];
        let yaw_error_deg = errors[blimp_errors::YAW_ERROR_RAD].to_degrees();
        out[blimp_channels::RUDDER] = self.yaw.step(&[-yaw_error_deg * self.options.yaw.gain()])[0];
        for (c, v) in out.iter_mut().enumerate() {
            *v = v.clamp(trim.lo[c], trim.hi[c]).clamp(-1.0, 1.0);
        }
        out
    }
}
