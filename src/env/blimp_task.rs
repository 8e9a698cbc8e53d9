//! The blimp navigation task as pure functions: relative geometry, the
//! paper's 8-D observation, the reward with its Delta(a, u) rules, and the
//! blimp energy penalty.
//!
//! Frames: world z up; yaw about +z from +x. Command channels follow
//! [`super::blimp_channels`]: (zeta rudder, eta elevator, epsilon servo,
//! delta thrust).

use super::api::{scale_to_unit, wrap_angle, RewardTerm};
use super::blimp_channels as ch;
use rand::Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Relative altitude range mapped to [-1, 1], m.
pub const ALTITUDE_RANGE_M: f64 = 100.0;
/// Largest distance of the observation scaling (100 sqrt 3 m) mapped to 1.
pub const DISTANCE_MAX_M: f64 = 173.205_080_756_887_72;
/// Observation noise standard deviation on the scaled task states.
pub const OBS_NOISE_STD: f64 = 0.02;
/// Action noise standard deviation on the mixed command.
pub const ACTION_NOISE_STD: f64 = 0.05;

/// Geometry of the active waypoint relative to the blimp.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Relative {
    /// Waypoint altitude minus blimp altitude, m (> 0: target above).
    pub altitude_error_m: f64,
    /// 3-D distance, m.
    pub distance_m: f64,
    /// Horizontal distance, m.
    pub planar_distance_m: f64,
    /// Bearing to the waypoint minus yaw, wrapped to [-pi, pi), rad.
    pub yaw_error_rad: f64,
}

pub fn relative(position_m: [f64; 3], yaw_rad: f64, waypoint_m: [f64; 3]) -> Relative {
    let d = [waypoint_m[0] - position_m[0], waypoint_m[1] - position_m[1], waypoint_m[2] - position_m[2]];
    let planar = d[0].hypot(d[1]);
    Relative {
        altitude_error_m: d[2],
        distance_m: (planar * planar + d[2] * d[2]).sqrt(),
        planar_distance_m: planar,
        yaw_error_rad: wrap_angle(d[1].atan2(d[0]) - yaw_rad),
    }
}

/// (s_z, s_l, s_theta): z in [-100, 100] m, l in [0, 100 sqrt 3] m and
/// theta in [-pi, pi] mapped affinely to [-1, 1] and clipped.
pub fn scaled_task_state(rel: &Relative) -> [f64; 3] {
    [
        scale_to_unit(rel.altitude_error_m, -ALTITUDE_RANGE_M, ALTITUDE_RANGE_M),
        scale_to_unit(rel.distance_m, 0.0, DISTANCE_MAX_M),
        scale_to_unit(rel.yaw_error_rad, -PI, PI),
    ]
}

/// Adds N(0, std) to each scaled state and clips back to [-1, 1].
pub fn add_observation_noise<R: Rng + ?Sized>(s: [f64; 3], std: f64, rng: &mut R) -> [f64; 3] {
    if std <= 0.0 {
        return s;
    }
    let n = Normal::new(0.0, std).expect("positive finite std");
    s.map(|v| (v + n.sample(rng)).clamp(-1.0, 1.0))
}

/// The paper's 8-D observation (s_z, s_l, s_theta, u_zeta, u_eta, u_eps,
/// u_delta, q); `task` is the (possibly noisy) scaled task state.
pub fn blimp_observation(task: [f64; 3], u: &[f64; 4], q: f64) -> [f64; 8] {
    [task[0], task[1], task[2], u[0], u[1], u[2], u[3], q]
}

/// Weights of the blimp reward.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BlimpRewardWeights {
    pub success: f64,
    pub track: f64,
    pub penalty: f64,
    pub track_z: f64,
    pub track_l: f64,
    pub track_yaw: f64,
    /// The value of Delta rule 4 (agent and controller tilt the servo the
    /// same way): the paper's +1. Not written when it is the paper's, so
    /// logs of paper runs are unchanged.
    #[serde(default = "paper_agreement_bonus", skip_serializing_if = "is_paper_agreement_bonus")]
    pub agreement_bonus: f64,
    /// Which form of Delta rule 5 (extra backward tilt while descending)
    /// applies: the paper's H-infinity form, or the PID form the authors'
    /// code used under the PID base. Not written when it is the paper's.
    #[serde(default, skip_serializing_if = "Rule5Form::is_hinf")]
    pub rule5: Rule5Form,
}

/// The two forms of Delta rule 5 in the authors' code (PNE:921-928): each
/// base controller's saturated descent command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Rule5Form {
    /// -0.5 if u_eta = -1, u_eps = 0.5 and a_eps > 0.7 (the paper's text).
    #[default]
    Hinf,
    /// -0.5 if u_eta = -1, u_eps = -1 and a_eps > -0.8 (the PID form).
    Pid,
}

impl Rule5Form {
    fn is_hinf(&self) -> bool {
        *self == Self::Hinf
    }
}

fn paper_agreement_bonus() -> f64 {
    1.0
}

fn is_paper_agreement_bonus(v: &f64) -> bool {
    *v == 1.0
}

impl Default for BlimpRewardWeights {
    /// (w_success, w_track, w_penalty) = (500, 1, 10), (w_z, w_l, w_theta) = (2, 5, 2).
    fn default() -> Self {
        Self {
            success: 500.0,
            track: 1.0,
            penalty: 10.0,
            track_z: 2.0,
            track_l: 5.0,
            track_yaw: 2.0,
            agreement_bonus: paper_agreement_bonus(),
            rule5: Rule5Form::Hinf,
        }
    }
}

/// r_track = -w_z |z| - w_l |l| - w_theta |theta| on the scaled magnitudes
/// (|z| / 100 m, l / (100 sqrt 3 m), |theta| / pi, each in [0, 1]), from the
/// noise-free state.
pub fn tracking_reward(rel: &Relative, w: &BlimpRewardWeights) -> f64 {
    let z = (rel.altitude_error_m.abs() / ALTITUDE_RANGE_M).min(1.0);
    let l = (rel.distance_m / DISTANCE_MAX_M).min(1.0);
    let th = (rel.yaw_error_rad.abs() / PI).min(1.0);
    -(w.track_z * z + w.track_l * l + w.track_yaw * th)
}

/// The tracking reward of `variant` on scaled task states (s_z, s_l,
/// s_theta) in [-1, 1], as the authors' code computed it from the noisy
/// observation (PNE:893-897): with |z| = |s_z|, l = (s_l + 1) / 2 and
/// |theta| = |s_theta|, the same formulas as [`tracking_reward_of`].
pub fn tracking_reward_from_scaled(variant: RewardVariant, s: [f64; 3], w: &BlimpRewardWeights) -> f64 {
    let (z, l, th) = (s[0].abs(), 0.5 * (s[1] + 1.0), s[2].abs());
    match variant {
        RewardVariant::Paper => -(w.track_z * z + w.track_l * l + w.track_yaw * th),
        RewardVariant::Original => w.track_z * (1.0 - z) + w.track_l * (2.0 - 2.0 * l) + w.track_yaw * (1.0 - th),
    }
}

/// Which tracking reward: the paper's text or the original code's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RewardVariant {
    /// -(w_z |z| + w_l l + w_theta |theta|), l in [0, 1]: never positive.
    #[default]
    Paper,
    /// The original code: (w_z (1 - |z|)) + (w_l (1 - (s_l + 1))) + (w_theta
    /// (1 - |theta|)) with s_l + 1 = 2 l in [0, 2]; +14 at the waypoint.
    Original,
}

/// The tracking reward of `variant` (noise-free state, scaled magnitudes as
/// [`tracking_reward`]).
pub fn tracking_reward_of(variant: RewardVariant, rel: &Relative, w: &BlimpRewardWeights) -> f64 {
    match variant {
        RewardVariant::Paper => tracking_reward(rel, w),
        RewardVariant::Original => {
            let z = (rel.altitude_error_m.abs() / ALTITUDE_RANGE_M).min(1.0);
            let l2 = 2.0 * (rel.distance_m / DISTANCE_MAX_M).min(1.0);
            let th = (rel.yaw_error_rad.abs() / PI).min(1.0);
            w.track_z * (1.0 - z) + w.track_l * (2.0 - l2) + w.track_yaw * (1.0 - th)
        }
    }
}

/// Difference beyond which agent and controller count as disagreeing.
pub const PENALTY_SIMILARITY: f64 = 0.4;
/// Tolerance for the paper's equality tests on clamped commands.
const EQ_TOL: f64 = 1e-9;

/// Delta(a, u) and which of the paper's five rules fired.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Penalty {
    pub total: f64,
    /// [rudder against, elevator against, servo-thrust reverse misuse,
    ///  servo agreement bonus, extra backward tilt while descending].
    pub fired: [bool; 5],
}

/// The paper's Delta(a, u), starting from 0:
/// 1. -0.5 if a_zeta u_zeta < 0 and |a_zeta - u_zeta| > 0.4;
/// 2. -0.5 if a_eta u_eta < 0 and |a_eta - u_eta| > 0.4;
/// 3. -0.5 if a_eps a_delta > 0 (tilt backward with forward thrust or vice versa);
/// 4. +1 if a_eps u_eps > 0;
/// 5. -0.5 if u_eta = -1, u_eps = 0.5 and a_eps > 0.7.
pub fn delta_penalty(a: &[f64; 4], u: &[f64; 4]) -> Penalty {
    delta_penalty_with(a, u, paper_agreement_bonus())
}

/// [`delta_penalty`] with rule 4 worth `agreement_bonus` instead of +1.
pub fn delta_penalty_with(a: &[f64; 4], u: &[f64; 4], agreement_bonus: f64) -> Penalty {
    delta_penalty_of(a, u, agreement_bonus, Rule5Form::Hinf)
}

/// Delta(a, u) with rule 4 worth `agreement_bonus` and rule 5 in `rule5`'s
/// form (the PID form: u_eta = -1, u_eps = -1 and a_eps > -1 + 0.4 / 2).
pub fn delta_penalty_of(a: &[f64; 4], u: &[f64; 4], agreement_bonus: f64, rule5: Rule5Form) -> Penalty {
    let (z, e, s, t) = (ch::RUDDER, ch::ELEVATOR, ch::SERVO, ch::THRUST);
    let rule5_fired = match rule5 {
        Rule5Form::Hinf => (u[e] + 1.0).abs() < EQ_TOL && (u[s] - 0.5).abs() < EQ_TOL && a[s] > 0.7,
        Rule5Form::Pid => (u[e] + 1.0).abs() < EQ_TOL && (u[s] + 1.0).abs() < EQ_TOL && a[s] > -0.8,
    };
    let fired = [
        a[z] * u[z] < 0.0 && (a[z] - u[z]).abs() > PENALTY_SIMILARITY,
        a[e] * u[e] < 0.0 && (a[e] - u[e]).abs() > PENALTY_SIMILARITY,
        a[s] * a[t] > 0.0,
        a[s] * u[s] > 0.0,
        rule5_fired,
    ];
    let values = [-0.5, -0.5, -0.5, agreement_bonus, -0.5];
    let total = fired.iter().zip(values).filter(|(f, _)| **f).map(|(_, v)| v).sum();
    Penalty { total, fired }
}

/// Reward terms of one step: success (1 when the waypoint was triggered),
/// tracking and penalty, each with its weight.
pub fn blimp_reward_terms(
    rel: &Relative,
    triggered: bool,
    a: &[f64; 4],
    u: &[f64; 4],
    w: &BlimpRewardWeights,
) -> Vec<RewardTerm> {
    vec![
        RewardTerm::new("success", w.success, if triggered { 1.0 } else { 0.0 }),
        RewardTerm::new("track", w.track, tracking_reward(rel, w)),
        RewardTerm::new("penalty", w.penalty, delta_penalty_of(a, u, w.agreement_bonus, w.rule5).total),
    ]
}

/// The paper's blimp energy penalty from mean absolute commands
/// (zeta, eta, epsilon, delta):
/// E = 0.15 |zeta| + 0.05 |eta| + 0.1 (1 - |eps|) + 0.7 |delta|.
pub fn blimp_energy(mean_abs: &[f64; 4]) -> f64 {
    0.15 * mean_abs[ch::RUDDER]
        + 0.05 * mean_abs[ch::ELEVATOR]
        + 0.1 * (1.0 - mean_abs[ch::SERVO])
        + 0.7 * mean_abs[ch::THRUST]
}

pub fn to4(v: &[f64]) -> [f64; 4] {
    [v[0], v[1], v[2], v[3]]
}

/// Which flight conditions the blimp's training episodes draw (the paper's
/// wind ablation and beyond). In TOML: `false` (calm, nominal buoyancy),
/// `true` (both), `"wind"` or `"buoyancy"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "ConditionsRepr", into = "ConditionsRepr")]
pub enum TrainingConditions {
    /// Calm air at nominal buoyancy (the paper's recommended training).
    Nominal,
    /// A random mean wind per episode (+-1 m/s horizontal, +-0.1 m/s
    /// vertical) with Dryden turbulence.
    Wind,
    /// A random buoyancy level in [0.9, 1.1] per episode.
    Buoyancy,
    /// Both.
    WindAndBuoyancy,
}

impl TrainingConditions {
    pub fn random_wind(self) -> bool {
        matches!(self, Self::Wind | Self::WindAndBuoyancy)
    }
    pub fn random_buoyancy(self) -> bool {
        matches!(self, Self::Buoyancy | Self::WindAndBuoyancy)
    }
    pub fn from_flags(wind: bool, buoyancy: bool) -> Self {
        match (wind, buoyancy) {
            (false, false) => Self::Nominal,
            (true, false) => Self::Wind,
            (false, true) => Self::Buoyancy,
            (true, true) => Self::WindAndBuoyancy,
        }
    }
}

#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum ConditionsRepr {
    Flag(bool),
    Name(String),
}

impl TryFrom<ConditionsRepr> for TrainingConditions {
    type Error = String;
    fn try_from(r: ConditionsRepr) -> Result<Self, String> {
        match r {
            ConditionsRepr::Flag(b) => Ok(Self::from_flags(b, b)),
            ConditionsRepr::Name(n) => match n.as_str() {
                "wind" => Ok(Self::Wind),
                "buoyancy" => Ok(Self::Buoyancy),
                other => {
                    Err(format!("randomize_conditions = \"{other}\": expected false, true, \"wind\" or \"buoyancy\""))
                }
            },
        }
    }
}

impl From<TrainingConditions> for ConditionsRepr {
    fn from(c: TrainingConditions) -> Self {
        match c {
            TrainingConditions::Nominal => ConditionsRepr::Flag(false),
            TrainingConditions::WindAndBuoyancy => ConditionsRepr::Flag(true),
            TrainingConditions::Wind => ConditionsRepr::Name("wind".into()),
            TrainingConditions::Buoyancy => ConditionsRepr::Name("buoyancy".into()),
        }
    }
}
