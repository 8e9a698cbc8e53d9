//! What the log says at any time of the run: the state of one frame,
//! interpolated between the 10 Hz control steps, and the frame times of a
//! render.

use crate::log::{EventKind, RunLog, ServoAngles};

/// Most trail points kept (each is one line segment in the scene).
pub const MAX_TRAIL_POINTS: usize = 250;
/// Closest spacing of trail points, m.
const MIN_TRAIL_SPACING_M: f64 = 0.25;

/// Everything one frame shows.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameState {
    /// Run time, s.
    pub time_s: f64,
    /// Index of the last logged step at or before `time_s`.
    pub step_index: usize,
    pub position_m: [f64; 3],
    /// World <- body, w x y z.
    pub quat_wxyz: [f64; 4],
    /// Measured servo angles; neutral (zero) when the log has none.
    pub servo_angles: ServoAngles,
    pub q: f64,
    pub wind_world_mps: [f64; 3],
    pub buoyancy_level: Option<f64>,
    pub waypoints_m: Vec<[f64; 3]>,
    pub active_waypoint: usize,
    /// Waypoints hit at least once so far.
    pub hit: Vec<bool>,
    /// Hits so far (a waypoint flown twice counts twice).
    pub hits: u64,
    /// How the run ended, once the frame is at or past its success or
    /// failure event ("success", "failure: ...").
    pub ended: Option<String>,
    /// The flown path up to `time_s`, thinned, ending at `position_m`.
    pub trail_m: Vec<[f64; 3]>,
}

/// A log prepared for sampling at arbitrary times.
#[derive(Debug)]
pub struct Timeline<'a> {
    log: &'a RunLog,
    /// (step, waypoint index) of every waypoint hit, in order.
    hits: Vec<(u64, usize)>,
    /// The step of the run's success or failure event, and what it was.
    end: Option<(u64, String)>,
    /// Thinned flown path: (run time, position).
    trail: Vec<(f64, [f64; 3])>,
    /// Whether every step carries servo angles.
    has_servos: bool,
}

fn lerp(a: f64, b: f64, s: f64) -> f64 {
    a + (b - a) * s
}

fn lerp3(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    [lerp(a[0], b[0], s), lerp(a[1], b[1], s), lerp(a[2], b[2], s)]
}

/// Normalised linear interpolation of unit quaternions along the shorter arc
/// (over a 0.1 s step the rotation is small, where nlerp and slerp agree).
fn nlerp(a: [f64; 4], b: [f64; 4], s: f64) -> [f64; 4] {
    let dot: f64 = (0..4).map(|i| a[i] * b[i]).sum();
    let sign = if dot < 0.0 { -1.0 } else { 1.0 };
    let q: Vec<f64> = (0..4).map(|i| lerp(a[i], sign * b[i], s)).collect();
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if n < 1e-12 || !n.is_finite() {
        return a;
    }
    [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

impl<'a> Timeline<'a> {
    /// Needs at least one step (the caller checks).
    pub fn new(log: &'a RunLog) -> Self {
        let hits = log
            .events
            .iter()
            .filter_map(|e| match e.kind {
                EventKind::WaypointHit { index, .. } => Some((e.step, index)),
                _ => None,
            })
            .collect();
        let end = log.events.iter().find_map(|e| match &e.kind {
            EventKind::Success => Some((e.step, "success".to_string())),
            EventKind::Failure { reason } => Some((e.step, format!("failure: {reason}"))),
            _ => None,
        });
        let length_m: f64 = log.steps.windows(2).map(|w| dist(w[0].position_m, w[1].position_m)).sum();
        let spacing = (length_m / MAX_TRAIL_POINTS as f64).max(MIN_TRAIL_SPACING_M);
        let mut trail: Vec<(f64, [f64; 3])> = Vec::new();
        for s in &log.steps {
            if trail.last().is_none_or(|(_, p)| dist(*p, s.position_m) >= spacing) {
                trail.push((s.time_s, s.position_m));
            }
        }
        let has_servos = log.steps.iter().all(|s| s.servo_angles.is_some());
        Timeline { log, hits, end, trail, has_servos }
    }

    pub fn log(&self) -> &RunLog {
        self.log
    }

    /// Run time of the first and last step, s.
    pub fn span_s(&self) -> (f64, f64) {
        let s = &self.log.steps;
        (s[0].time_s, s[s.len() - 1].time_s)
    }

    pub fn has_servos(&self) -> bool {
        self.has_servos
    }

    /// Every logged position (for framing the whole run).
    pub fn positions(&self) -> impl Iterator<Item = [f64; 3]> + '_ {
        self.log.steps.iter().map(|s| s.position_m)
    }

    /// The state at run time `t_s` (clamped to the run).
    pub fn state_at(&self, t_s: f64) -> FrameState {
        let steps = &self.log.steps;
        let (t0, t1) = self.span_s();
        let t = t_s.clamp(t0, t1);
        let i = steps.partition_point(|s| s.time_s <= t).saturating_sub(1);
        let a = &steps[i];
        let (b, frac) = match steps.get(i + 1) {
            Some(b) if b.time_s > a.time_s => (b, ((t - a.time_s) / (b.time_s - a.time_s)).clamp(0.0, 1.0)),
            _ => (a, 0.0),
        };
        let neutral = ServoAngles::default();
        let sa = a.servo_angles.unwrap_or(neutral);
        let sb = b.servo_angles.unwrap_or(sa);
        let servo_angles = ServoAngles {
            flap_angles_rad: std::array::from_fn(|k| lerp(sa.flap_angles_rad[k], sb.flap_angles_rad[k], frac)),
            stick_angle_rad: lerp(sa.stick_angle_rad, sb.stick_angle_rad, frac),
        };
        let position_m = lerp3(a.position_m, b.position_m, frac);
        let mut hit = vec![false; a.waypoints_m.len()];
        let mut hits = 0u64;
        for &(_, index) in self.hits.iter().take_while(|(step, _)| *step <= a.step) {
            hits += 1;
            if let Some(h) = hit.get_mut(index) {
                *h = true;
            }
        }
        let mut trail_m: Vec<[f64; 3]> = self.trail.iter().take_while(|(ts, _)| *ts <= t).map(|(_, p)| *p).collect();
        trail_m.push(position_m);
        FrameState {
            time_s: t,
            step_index: i,
            position_m,
            quat_wxyz: nlerp(a.quat_wxyz, b.quat_wxyz, frac),
            servo_angles,
            q: a.q,
            wind_world_mps: a.wind_world_mps,
            buoyancy_level: a.buoyancy_level,
            waypoints_m: a.waypoints_m.clone(),
            active_waypoint: a.active_waypoint,
            hit,
            hits,
            ended: self.end.as_ref().filter(|(step, _)| *step <= a.step).map(|(_, what)| what.clone()),
            trail_m,
        }
    }
}

/// Frame times of a render over `[from_s, to_s]`: `frames` of them spread
/// evenly (both ends included) when given, else one every `1/fps` from
/// `from_s` (real time).
pub fn frame_times(from_s: f64, to_s: f64, fps: f64, frames: Option<usize>) -> Vec<f64> {
    let span = (to_s - from_s).max(0.0);
    match frames {
        Some(0) => Vec::new(),
        Some(1) => vec![to_s],
        Some(n) => (0..n).map(|k| from_s + span * k as f64 / (n - 1) as f64).collect(),
        None => {
            let n = (span * fps + 1e-9).floor() as usize + 1;
            (0..n).map(|k| from_s + k as f64 / fps).collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_spread_over_the_range_include_both_ends() {
        let t = frame_times(10.0, 20.0, 30.0, Some(5));
        assert_eq!(t, vec![10.0, 12.5, 15.0, 17.5, 20.0]);
        assert_eq!(frame_times(0.0, 1.0, 10.0, None).len(), 11);
        assert_eq!(frame_times(3.0, 3.0, 30.0, None), vec![3.0]);
        assert_eq!(frame_times(0.0, 5.0, 30.0, Some(1)), vec![5.0]);
    }

    #[test]
    fn nlerp_takes_the_short_way_and_stays_unit() {
        let a = [1.0, 0.0, 0.0, 0.0];
        let b = [-(0.1f64.cos()), 0.0, 0.0, -(0.1f64.sin())];
        let q = nlerp(a, b, 0.5);
        let n: f64 = q.iter().map(|v| v * v).sum();
        assert!((n - 1.0).abs() < 1e-12);
        assert!(q[0] > 0.99, "{q:?}");
    }
}
