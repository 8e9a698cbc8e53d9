//! Linear control: LTI building blocks, Riccati and H-infinity synthesis, the
//! paper's controllers, and the runtime base controllers the environments use.
//!
//! Pipeline (data flows one way):
//! `linalg`, `eig` (matrix helpers, eigenvalues) -> `lti` (state space,
//! interconnections) -> `c2d`, `norm`, `pade` -> `riccati` -> `hinfsyn` ->
//! `mixsyn` -> `weights`, `qbound` -> `paper` (plants, designs, q-bound
//! table) -> `runtime` / `pid` (discrete controllers implementing
//! [`crate::env::BaseController`]).
//!
//! Every fallible routine returns [`ControlError`]; no routine hands back a
//! matrix containing NaN or infinity.

// `!(x < tol)` is deliberate throughout: a NaN must fail every acceptance test.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod c2d;
pub mod eig;
pub mod hinfsyn;
pub mod linalg;
pub mod lti;
pub mod mixsyn;
pub mod norm;
pub mod pade;
pub mod paper;
pub mod pid;
pub mod qbound;
pub mod riccati;
pub mod runtime;
pub mod weights;

pub use hinfsyn::{hinfsyn, hinfsyn_at, HinfOptions, HinfSolution};
pub use lti::{StateSpace, TimeBase};
pub use mixsyn::{augw, mixsyn};
pub use norm::hinf_norm;
pub use paper::{synthesize_all, synthesize_all_with, time_synthesis_s, PaperDesigns, Regularisation, SynthOptions};
pub use pid::{PidBlimp, PidTurtle};
pub use runtime::{DescendDesign, HinfBlimp, HinfBlimpOptions, HinfTurtle, YawLoop, AS_RUN_YAW_GAIN};

use thiserror::Error;

/// Why a control computation could not produce a trustworthy result.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ControlError {
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    #[error("non-finite value (NaN or infinity) in {0}")]
    NonFinite(String),
    #[error("transfer function is not proper: numerator degree {num} exceeds denominator degree {den}")]
    NotProper { num: usize, den: usize },
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    #[error("time base mismatch: {0}")]
    TimeBase(String),
    #[error("singular matrix: {0}")]
    Singular(String),
    #[error("system is not stable: {0}")]
    Unstable(String),
    #[error("eigenvalues on the imaginary axis: {0}")]
    ImaginaryAxis(String),
    #[error("iteration did not converge: {0}")]
    NoConvergence(String),
    #[error("Riccati solution rejected: {what} (relative residual {residual:.3e})")]
    Residual { what: String, residual: f64 },
    #[error("ill-posed H-infinity problem: {0}")]
    IllPosed(String),
    #[error("H-infinity problem infeasible at gamma = {gamma:.6}: {reason}")]
    Infeasible { gamma: f64, reason: String },
    #[error("verification on the true plant failed for {name}: {reason}")]
    Verification { name: String, reason: String },
}

pub type Result<T> = std::result::Result<T, ControlError>;

pub(crate) fn check_finite(m: &nalgebra::DMatrix<f64>, what: &str) -> Result<()> {
    if m.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ControlError::NonFinite(what.to_string()))
    }
}
