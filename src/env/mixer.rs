//! The residual mixer a_mixed = clip((1 - q) a + q u, -1, 1) and the
//! distributions the mixing factor q is drawn from.
//!
//! q = 1 recovers the base controller, q = 0 the pure agent. In training q is
//! drawn every step so the agent sees the whole range; in testing it is held
//! constant ([`QMode`]).

use rand::Rng;
use rand_distr::{Beta, Distribution};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
use thiserror::Error;

/// Mixes the agent action `a` and the base command `u` with factor `q`,
/// channel by channel, clipping each result to [-1, 1].
///
/// Panics only on a programming error (different lengths); callers validate
/// user input first.
pub fn mix(a: &[f64], u: &[f64], q: f64) -> Vec<f64> {
    assert_eq!(a.len(), u.len(), "mix: action and base command lengths differ");
    a.iter().zip(u).map(|(ai, ui)| ((1.0 - q) * ai + q * ui).clamp(-1.0, 1.0)).collect()
}

/// When q is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QMode {
    /// Training: a fresh q every control step.
    PerStep,
    /// Testing: one q per episode (constant within it; with `const:Q` the
    /// same in every episode).
    PerEpisode,
}

/// A distribution of the mixing factor q on [0, 1].
///
/// Parsed from `const:Q`, `uniform:A,B` or `beta:A,B`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum QDistribution {
    Const(f64),
    /// Uniform on [low, high], 0 <= low <= high <= 1.
    Uniform {
        low: f64,
        high: f64,
    },
    /// Beta(alpha, beta), alpha > 0, beta > 0.
    Beta {
        alpha: f64,
        beta: f64,
    },
}

#[derive(Debug, Error, Clone, PartialEq)]
pub enum QSpecError {
    #[error("q spec '{0}' has no ':'; expected const:Q, uniform:A,B or beta:A,B")]
    MissingColon(String),
    #[error("unknown q distribution '{kind}' in '{spec}'; expected const, uniform or beta")]
    UnknownKind { kind: String, spec: String },
    #[error("q spec '{spec}': {kind} takes {expected} parameter(s), got {got}")]
    ParamCount { spec: String, kind: &'static str, expected: usize, got: usize },
    #[error("q spec '{spec}': '{param}' is not a finite number")]
    NotANumber { spec: String, param: String },
    #[error("q spec '{spec}': {reason}")]
    OutOfRange { spec: String, reason: String },
}

impl QDistribution {
    /// Validated constructor for a constant.
    pub fn constant(q: f64) -> Result<Self, QSpecError> {
        Self::validate(Self::Const(q), &format!("const:{}", crate::text::number(q)))
    }

    fn validate(d: Self, spec: &str) -> Result<Self, QSpecError> {
        let bad = |reason: String| QSpecError::OutOfRange { spec: spec.to_string(), reason };
        let n = crate::text::number;
        match d {
            QDistribution::Const(q) => {
                if !(0.0..=1.0).contains(&q) {
                    return Err(bad(format!("Q = {} is outside [0, 1]", n(q))));
                }
            }
            QDistribution::Uniform { low, high } => {
                if !(0.0..=1.0).contains(&low) || !(0.0..=1.0).contains(&high) {
                    return Err(bad(format!("bounds {}, {} must lie in [0, 1]", n(low), n(high))));
                }
                if low > high {
                    return Err(bad(format!("lower bound {} exceeds upper bound {}", n(low), n(high))));
                }
            }
            QDistribution::Beta { alpha, beta } => {
                if !(alpha > 0.0 && beta > 0.0) {
                    return Err(bad(format!("beta parameters must be positive, got {}, {}", n(alpha), n(beta))));
                }
            }
        }
        Ok(d)
    }

    /// Analytic mean.
    pub fn mean(&self) -> f64 {
        match *self {
            QDistribution::Const(q) => q,
            QDistribution::Uniform { low, high } => 0.5 * (low + high),
            QDistribution::Beta { alpha, beta } => alpha / (alpha + beta),
        }
    }

    /// Analytic variance.
    pub fn variance(&self) -> f64 {
        match *self {
            QDistribution::Const(_) => 0.0,
            QDistribution::Uniform { low, high } => (high - low).powi(2) / 12.0,
            QDistribution::Beta { alpha, beta } => {
                let s = alpha + beta;
                alpha * beta / (s * s * (s + 1.0))
            }
        }
    }

    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        match *self {
            QDistribution::Const(q) => q,
            QDistribution::Uniform { low, high } => {
                if high > low {
                    rng.random_range(low..=high)
                } else {
                    low
                }
            }
            QDistribution::Beta { alpha, beta } => {
                // Parameters were validated, so construction cannot fail.
                let d = Beta::new(alpha, beta).expect("validated beta parameters");
                d.sample(rng).clamp(0.0, 1.0)
            }
        }
    }
}

impl FromStr for QDistribution {
    type Err = QSpecError;

    fn from_str(spec: &str) -> Result<Self, Self::Err> {
        let s = spec.trim();
        let (kind, params) = s.split_once(':').ok_or_else(|| QSpecError::MissingColon(spec.to_string()))?;
        let kind_lc = kind.trim().to_ascii_lowercase();
        let parse = |expected: usize, name: &'static str| -> Result<Vec<f64>, QSpecError> {
            let parts: Vec<&str> = params.split(',').map(str::trim).collect();
            let parts: Vec<&str> = if parts == [""] { vec![] } else { parts };
            if parts.len() != expected {
                return Err(QSpecError::ParamCount { spec: spec.to_string(), kind: name, expected, got: parts.len() });
            }
            parts
                .iter()
                .map(|p| {
                    p.parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| QSpecError::NotANumber { spec: spec.to_string(), param: p.to_string() })
                })
                .collect()
        };
        let d = match kind_lc.as_str() {
            "const" => QDistribution::Const(parse(1, "const")?[0]),
            "uniform" => {
                let p = parse(2, "uniform")?;
                QDistribution::Uniform { low: p[0], high: p[1] }
            }
            "beta" => {
                let p = parse(2, "beta")?;
                QDistribution::Beta { alpha: p[0], beta: p[1] }
            }
            _ => return Err(QSpecError::UnknownKind { kind: kind.to_string(), spec: spec.to_string() }),
        };
        Self::validate(d, spec)
    }
}

impl fmt::Display for QDistribution {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            QDistribution::Const(q) => write!(f, "const:{q}"),
            QDistribution::Uniform { low, high } => write!(f, "uniform:{low},{high}"),
            QDistribution::Beta { alpha, beta } => write!(f, "beta:{alpha},{beta}"),
        }
    }
}

impl Serialize for QDistribution {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for QDistribution {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_each_kind_and_round_trips() {
        for (spec, d) in [
            ("const:0.5", QDistribution::Const(0.5)),
            ("uniform:0,0.4", QDistribution::Uniform { low: 0.0, high: 0.4 }),
            ("beta:2,8", QDistribution::Beta { alpha: 2.0, beta: 8.0 }),
            (" Beta: 5 , 5 ", QDistribution::Beta { alpha: 5.0, beta: 5.0 }),
        ] {
            let parsed: QDistribution = spec.parse().unwrap();
            assert_eq!(parsed, d, "{spec}");
            assert_eq!(parsed.to_string().parse::<QDistribution>().unwrap(), d);
        }
    }

    #[test]
    fn malformed_specs_give_named_errors() {
        let err = |s: &str| s.parse::<QDistribution>().unwrap_err();
        assert!(matches!(err("0.5"), QSpecError::MissingColon(_)));
        assert!(matches!(err("gauss:0,1"), QSpecError::UnknownKind { .. }));
        assert!(matches!(err("const:"), QSpecError::ParamCount { got: 0, .. }));
        assert!(matches!(err("uniform:0.1"), QSpecError::ParamCount { got: 1, .. }));
        assert!(matches!(err("beta:1,2,3"), QSpecError::ParamCount { got: 3, .. }));
        assert!(matches!(err("const:abc"), QSpecError::NotANumber { .. }));
        assert!(matches!(err("const:NaN"), QSpecError::NotANumber { .. }));
        assert!(matches!(err("const:1.5"), QSpecError::OutOfRange { .. }));
        assert!(matches!(err("const:-0.1"), QSpecError::OutOfRange { .. }));
        assert!(matches!(err("uniform:0.6,0.4"), QSpecError::OutOfRange { .. }));
        assert!(matches!(err("uniform:-1,0.4"), QSpecError::OutOfRange { .. }));
        assert!(matches!(err("beta:0,2"), QSpecError::OutOfRange { .. }));
        assert!(matches!(err("beta:2,-1"), QSpecError::OutOfRange { .. }));
        // The message names the offending spec.
        assert!(err("const:1.5").to_string().contains("const:1.5"));
    }

    #[test]
    fn mix_is_convex_combination_then_clip() {
        let a = [1.0, -1.0, 0.4, 1.0];
        let u = [-1.0, -1.0, 0.0, 1.0];
        assert_eq!(mix(&a, &u, 0.0), a.to_vec());
        assert_eq!(mix(&a, &u, 1.0), u.to_vec());
        let m = mix(&a, &u, 0.25);
        let expect = [0.5, -1.0, 0.3, 1.0];
        for (x, e) in m.iter().zip(expect) {
            assert!((x - e).abs() < 1e-15);
        }
        // Out-of-range agent actions are clipped after mixing, not before.
        let m = mix(&[3.0, -3.0], &[0.0, 0.0], 0.5);
        assert_eq!(m, vec![1.0, -1.0]);
        let m = mix(&[1.6], &[0.0], 0.5);
        assert!((m[0] - 0.8).abs() < 1e-15);
    }
}
