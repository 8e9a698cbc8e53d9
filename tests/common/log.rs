//! Test support for the log tests: a deterministic synthetic "flight" that
//! exercises every field of the log without a simulator (kinematics only,
//! not physics). Each test binary uses part of it.
#![allow(dead_code)]

use blimpsim::env::waypoints::coil_waypoints;
use blimpsim::log::{
    EnvKind, EventKind, EventRecord, LogError, LogOptions, RewardTerms, RunLog, RunLogWriter, RunMetadata, ServoAngles,
    StepRecord,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use std::path::Path;

const LAPS: u64 = 5;

/// Generates synthetic steps and events, deterministic in the seed.
pub struct SyntheticRun {
    env: EnvKind,
    seed: u64,
    rng: ChaCha8Rng,
    step: u64,
    dt_s: f64,
    pos: [f64; 3],
    yaw: f64,
    waypoints: Vec<[f64; 3]>,
    active: usize,
    hits: u64,
    laps: u64,
    q: f64,
    wind: [f64; 3],
    started: bool,
}

impl SyntheticRun {
    pub fn new(env: EnvKind, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (dt_s, pos, waypoints) = match env {
            EnvKind::Blimp => (0.1, [0.0, 0.0, 100.0], coil_waypoints()),
            EnvKind::Turtle => {
                (0.01, [5.55, 5.55, 0.0], vec![[rng.random_range(0.0..11.1), rng.random_range(0.0..11.1), 0.0]])
            }
        };
        let wind = match env {
            EnvKind::Blimp => [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), 0.0],
            EnvKind::Turtle => [0.0; 3],
        };
        let q = (seed % 3) as f64 * 0.5;
        SyntheticRun {
            env,
            seed,
            rng,
            step: 0,
            dt_s,
            pos,
            yaw: 0.0,
            waypoints,
            active: 0,
            hits: 0,
            laps: 0,
            q,
            wind,
            started: false,
        }
    }

    /// The metadata a run with this generator would log.
    pub fn metadata(&self) -> RunMetadata {
        let mut m = RunMetadata::new(
            vec!["blimpsim".into(), "__log-synthetic".into(), "--seed".into(), self.seed.to_string()],
            self.seed,
            self.env,
            "synthetic",
        );
        m.q = format!("{}", self.q);
        m.trajectory = match self.env {
            EnvKind::Blimp => "coil".into(),
            EnvKind::Turtle => "random-goal".into(),
        };
        if self.env == EnvKind::Blimp {
            m.wind_mean_mps = Some((self.wind[0].powi(2) + self.wind[1].powi(2)).sqrt());
            m.buoyancy_level = Some(1.0);
        }
        m.config = serde_json::json!({
            "generator": "synthetic",
            "seed": self.seed,
            "env": self.env.as_str(),
            "dt_s": self.dt_s,
            "laps": LAPS,
            "nested": { "list": [1, 2.5, "three"], "flag": true },
        });
        m
    }

    fn hit_radius_m(&self) -> f64 {
        match self.env {
            EnvKind::Blimp => 10.0,
            EnvKind::Turtle => 0.1,
        }
    }

    fn speed_mps(&self) -> f64 {
        match self.env {
            EnvKind::Blimp => 2.0,
            EnvKind::Turtle => 5.0,
        }
    }

    /// The next step and the events that belong to it (written before the step).
    pub fn next_step(&mut self) -> (StepRecord, Vec<EventRecord>) {
        let k = self.step;
        let t = k as f64 * self.dt_s;
        let mut events = Vec::new();
        if !self.started {
            self.started = true;
            events.push(EventRecord { step: k, time_s: t, kind: EventKind::EpisodeStart });
        }

        let target = self.waypoints[self.active];
        let d: Vec<f64> = (0..3).map(|i| target[i] - self.pos[i]).collect();
        let dist = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let bearing = d[1].atan2(d[0]);
        let yaw_err = (bearing - self.yaw + PI).rem_euclid(2.0 * PI) - PI;
        let noise: f64 = self.rng.random_range(-0.05..0.05);

        // Agent, base controller and their mix, all in [-1, 1].
        let base: Vec<f64> = match self.env {
            EnvKind::Blimp => vec![(yaw_err / PI).clamp(-1.0, 1.0), (d[2] / 10.0).clamp(-1.0, 1.0), -0.75, 0.5],
            EnvKind::Turtle => vec![(dist * 8.0 / 5.0 - 1.0).clamp(-1.0, 1.0), (8.0 * yaw_err / 20.0).clamp(-1.0, 1.0)],
        };
        let action: Vec<f64> =
            base.iter().map(|u| (-u * 0.3 + self.rng.random_range(-0.5..0.5)).clamp(-1.0, 1.0)).collect();
        let mixed: Vec<f64> =
            base.iter().zip(&action).map(|(u, a)| (self.q * u + (1.0 - self.q) * a).clamp(-1.0, 1.0)).collect();

        let speed = self.speed_mps() * (1.0 + noise);
        self.yaw += yaw_err.clamp(-0.3, 0.3);
        let step_len = (speed * self.dt_s).min(dist);
        let dir = if dist > 0.0 { [d[0] / dist, d[1] / dist, d[2] / dist] } else { [0.0; 3] };
        let vel = [dir[0] * speed + self.wind[0] * 0.1, dir[1] * speed + self.wind[1] * 0.1, dir[2] * speed];
        for ((p, d), w) in self.pos.iter_mut().zip(dir).zip(self.wind) {
            *p += d * step_len + w * 0.1 * self.dt_s;
        }
        let half = self.yaw / 2.0;
        let roll = noise * 0.1;
        let quat = {
            let (cr, sr) = ((roll / 2.0).cos(), (roll / 2.0).sin());
            let (cy, sy) = (half.cos(), half.sin());
            [cr * cy, sr * cy, -sr * sy, cr * sy]
        };

        let observation: Vec<f64> = match self.env {
            EnvKind::Blimp => {
                let mut o = vec![d[2] / 100.0, dist / (100.0 * 3f64.sqrt()), yaw_err / PI];
                o.extend(&base);
                o.push(self.q);
                o
            }
            EnvKind::Turtle => vec![dist / 11.1, yaw_err / PI, base[0], base[1], self.q],
        };
        let waypoints_m = self.waypoints.clone();
        let active_waypoint = self.active;

        // Waypoint logic after the move.
        let new_dist = (0..3).map(|i| (target[i] - self.pos[i]).powi(2)).sum::<f64>().sqrt();
        let mut success_term = 0.0;
        if new_dist < self.hit_radius_m() {
            self.hits += 1;
            success_term = 1.0;
            match self.env {
                EnvKind::Blimp => {
                    events.push(EventRecord {
                        step: k,
                        time_s: t,
                        kind: EventKind::WaypointHit { index: self.active, hit_count: self.hits },
                    });
                    self.active += 1;
                    if self.active == self.waypoints.len() {
                        self.active = 0;
                        self.laps += 1;
                        if self.laps == LAPS {
                            events.push(EventRecord { step: k, time_s: t, kind: EventKind::Success });
                            events.push(EventRecord { step: k, time_s: t, kind: EventKind::EpisodeEnd });
                            self.laps = 0;
                            self.started = false;
                        }
                    }
                }
                EnvKind::Turtle => {
                    events.push(EventRecord {
                        step: k,
                        time_s: t,
                        kind: EventKind::GoalReached { index: self.hits as usize - 1, hit_count: self.hits },
                    });
                    self.waypoints = vec![[self.rng.random_range(0.0..11.1), self.rng.random_range(0.0..11.1), 0.0]];
                    if self.hits.is_multiple_of(7) {
                        events.push(EventRecord {
                            step: k,
                            time_s: t,
                            kind: EventKind::Failure { reason: "synthetic \"timeout\", with comma".into() },
                        });
                    }
                }
            }
        }
        let track = -dist / 100.0;
        let penalty = -mixed.iter().map(|m| m * m).sum::<f64>() / mixed.len() as f64;
        let reward =
            RewardTerms { success: success_term, track, penalty, total: 500.0 * success_term + track + 10.0 * penalty };

        // Servo angles that follow the base command, as the servos do.
        let servo_angles = (self.env == EnvKind::Blimp).then(|| {
            let c = |i: usize| base.get(i).copied().unwrap_or(0.0);
            ServoAngles {
                flap_angles_rad: [0.7 * c(0), 0.7 * c(0), 0.6 * c(1), 0.6 * c(1)],
                stick_angle_rad: 1.5 * c(2),
            }
        });
        let s = StepRecord {
            step: k,
            time_s: t,
            position_m: self.pos,
            quat_wxyz: quat,
            velocity_world_mps: vel,
            observation,
            action,
            base_command: base,
            q: self.q,
            mixed,
            reward,
            wind_world_mps: self.wind,
            buoyancy_level: (self.env == EnvKind::Blimp).then_some(1.0 + 0.01 * noise),
            active_waypoint,
            active_waypoint_m: target,
            distance_to_waypoint_m: dist,
            waypoints_m,
            servo_angles,
        };
        self.step += 1;
        (s, events)
    }
}

/// The log that writing `steps` synthetic steps should read back as.
pub fn synthetic_log(env: EnvKind, seed: u64, steps: u64) -> RunLog {
    let mut g = SyntheticRun::new(env, seed);
    let metadata = g.metadata();
    let mut log = RunLog::new(metadata);
    for _ in 0..steps {
        let (s, ev) = g.next_step();
        log.events.extend(ev);
        log.steps.push(s);
    }
    log
}

/// Writes a synthetic run to `path`: `steps` steps, or until the process is
/// killed when `steps` is None. Every `progress_every` steps (0: never) the
/// writer is flushed, so those steps are on disk, and `progress` is called
/// with the number of steps written; returning false stops the run early
/// (the file is then finished normally).
pub fn write_synthetic(
    path: &Path,
    env: EnvKind,
    seed: u64,
    steps: Option<u64>,
    options: LogOptions,
    progress_every: u64,
    mut progress: impl FnMut(u64) -> bool,
) -> Result<(), LogError> {
    let mut g = SyntheticRun::new(env, seed);
    let mut w = RunLogWriter::create_with_options(path, &g.metadata(), options)?;
    let mut n = 0u64;
    while steps.is_none_or(|s| n < s) {
        let (s, ev) = g.next_step();
        // As `fly --log` does: a step's events after it, in its chunk.
        w.write_step(&s)?;
        for e in &ev {
            w.write_event(e)?;
        }
        n += 1;
        if progress_every > 0 && n.is_multiple_of(progress_every) {
            w.flush()?;
            if !progress(n) {
                break;
            }
        }
    }
    w.finish()?;
    Ok(())
}
