//! Control authority of the vehicle itself: the steadiest climb or descent
//! any held command reaches. It measures the vehicle, not a controller: a
//! controller that must sustain a descent has to beat every steady state
//! on this grid (a time-varying command could in principle, so this is a
//! grid search of steady flight, not a proof).
//!
//! Each trial starts level at rest (physics-check's start), holds one
//! command (rudder 0) for [`HOLD_S`] and measures the mean vertical speed over the last
//! [`MEASURE_S`]: long enough for the motor lag, the servo slew and the
//! pitch pendulum to settle and for the airspeed to build up.

use super::check::{blimp_with, fly, mean_of};
use super::{PhysicsError, WindConfig};
use crate::mujoco::Model;
use serde::Serialize;
use std::sync::Arc;

/// How long each command is held, s.
pub const HOLD_S: f64 = 120.0;
/// The averaging window at the end of the hold, s.
pub const MEASURE_S: f64 = 30.0;
/// Held elevator commands.
pub const ELEVATOR_GRID: [f64; 5] = [-1.0, -0.5, 0.0, 0.5, 1.0];
/// Held servo commands (-1 forward, 0 up, +1 backward).
pub const SERVO_GRID: [f64; 9] = [-1.0, -0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0];
/// Held thrust commands, as fractions of the thrust limit.
pub const THRUST_FRACTIONS: [f64; 5] = [-1.0, -0.5, 0.0, 0.5, 1.0];

/// The settled motion under one held command.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct HeldCommand {
    /// [rudder, elevator, servo, thrust].
    pub command: [f64; 4],
    /// Mean vertical speed (world z up), m/s.
    pub climb_rate_mps: f64,
    /// Mean forward airspeed, m/s.
    pub airspeed_mps: f64,
    /// Mean pitch (nose up positive), deg.
    pub pitch_deg: f64,
}

/// The best descent (most negative climb rate) over the command grid.
#[derive(Clone, Debug, Serialize)]
pub struct DescentAuthority {
    pub buoyancy_level: f64,
    /// |thrust command| limit (0.4 under the paper protocol).
    pub thrust_limit: f64,
    /// Lift minus weight, N (positive: the blimp is light).
    pub excess_lift_n: f64,
    pub best: HeldCommand,
    /// Best descent with the thrust reversed (the H-infinity descend mode's
    /// way down).
    pub best_reverse: HeldCommand,
    pub commands_tried: usize,
}

/// Holds `command` from a level start at rest and measures the settled motion.
pub fn hold(model: &Arc<Model>, buoyancy_level: f64, command: [f64; 4]) -> Result<HeldCommand, PhysicsError> {
    let mut blimp = blimp_with(model, buoyancy_level, WindConfig::default())?;
    let states = fly(&mut blimp, command, HOLD_S)?;
    // `fly` records one state per 0.1 s control step.
    let tail = &states[states.len() - (MEASURE_S / 0.1).round() as usize..];
    Ok(HeldCommand {
        command,
        climb_rate_mps: mean_of(tail, |s| s.velocity_world_mps[2]),
        airspeed_mps: mean_of(tail, |s| s.airspeed_body_mps[0]),
        pitch_deg: mean_of(tail, |s| s.pitch_rad.to_degrees()),
    })
}

/// Searches the command grid (elevator x servo x thrust, rudder 0) for the
/// fastest steady descent at `buoyancy_level` with |thrust| <= `thrust_limit`.
pub fn descent_authority(
    model: &Arc<Model>,
    buoyancy_level: f64,
    thrust_limit: f64,
) -> Result<DescentAuthority, PhysicsError> {
    if !(thrust_limit > 0.0 && thrust_limit <= 1.0) {
        return Err(PhysicsError::InvalidConfig(format!("thrust limit {thrust_limit} is not in (0, 1]")));
    }
    let probe = blimp_with(model, buoyancy_level, WindConfig::default())?;
    let excess_lift_n = probe.lift_n() - probe.weight_n();
    let mut best: Option<HeldCommand> = None;
    let mut best_reverse: Option<HeldCommand> = None;
    let mut tried = 0;
    for elevator in ELEVATOR_GRID {
        for servo in SERVO_GRID {
            for fraction in THRUST_FRACTIONS {
                let held = hold(model, buoyancy_level, [0.0, elevator, servo, fraction * thrust_limit])?;
                tried += 1;
                if best.is_none_or(|b| held.climb_rate_mps < b.climb_rate_mps) {
                    best = Some(held);
                }
                if fraction < 0.0 && best_reverse.is_none_or(|b| held.climb_rate_mps < b.climb_rate_mps) {
                    best_reverse = Some(held);
                }
            }
        }
    }
    Ok(DescentAuthority {
        buoyancy_level,
        thrust_limit,
        excess_lift_n,
        best: best.expect("non-empty grid"),
        best_reverse: best_reverse.expect("grid has reverse thrust"),
        commands_tried: tried,
    })
}

impl std::fmt::Display for DescentAuthority {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let row = |h: &HeldCommand| {
            format!(
                "{:+.2} m/s with elevator {:+.2}, servo {:+.2}, thrust {:+.2} (airspeed {:.2} m/s, pitch {:+.1} deg)",
                h.climb_rate_mps, h.command[1], h.command[2], h.command[3], h.airspeed_mps, h.pitch_deg
            )
        };
        writeln!(
            f,
            "buoyancy {:.2} ({:+.2} N excess lift), |thrust| <= {:.2}, {} held commands:",
            self.buoyancy_level, self.excess_lift_n, self.thrust_limit, self.commands_tried
        )?;
        writeln!(f, "  fastest steady descent      {}", row(&self.best))?;
        write!(f, "  ... with reversed thrust    {}", row(&self.best_reverse))
    }
}
