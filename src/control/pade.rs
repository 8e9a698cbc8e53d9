//! Pade approximation of a pure time delay e^{-T s}.

use super::lti::StateSpace;
use super::{ControlError, Result};
use nalgebra::DMatrix;

/// Highest order accepted: beyond it the coefficients span more than the
/// double-precision range that a companion realisation can carry.
pub const MAX_PADE_ORDER: usize = 20;

/// Coefficients (numerator, denominator), lowest power of s first, of the
/// order-`n` Pade approximant of e^{-T s}:
/// den_k = (2n-k)! n! / ((2n)! k! (n-k)!) T^k, num_k = (-1)^k den_k.
pub fn pade_coefficients(delay_s: f64, order: usize) -> Result<(Vec<f64>, Vec<f64>)> {
    if !(delay_s.is_finite() && delay_s >= 0.0) {
        return Err(ControlError::InvalidArgument(format!("delay must be finite and >= 0 s, got {delay_s}")));
    }
    if order > MAX_PADE_ORDER {
        return Err(ControlError::InvalidArgument(format!("Pade order {order} exceeds {MAX_PADE_ORDER}")));
    }
    let n = order as f64;
    let mut den = vec![1.0];
    for k in 1..=order {
        let kf = k as f64;
        let prev = den[k - 1];
        den.push(prev * (n - kf + 1.0) / ((2.0 * n - kf + 1.0) * kf) * delay_s);
    }
    let num = den.iter().enumerate().map(|(k, v)| if k % 2 == 1 { -v } else { *v }).collect();
    Ok((num, den))
}

/// State-space realisation of the order-`order` Pade approximant of a
/// `delay_s` second delay (all-pass, unit DC gain). Order 0 or zero delay
/// give the unit gain.
pub fn pade(delay_s: f64, order: usize) -> Result<StateSpace> {
    let (num, den) = pade_coefficients(delay_s, order)?;
    if order == 0 || delay_s == 0.0 {
        return StateSpace::gain(DMatrix::from_element(1, 1, 1.0));
    }
    let num_hi: Vec<f64> = num.iter().rev().copied().collect();
    let den_hi: Vec<f64> = den.iter().rev().copied().collect();
    StateSpace::from_tf(&num_hi, &den_hi)
}
