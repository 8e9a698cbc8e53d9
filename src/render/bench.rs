//! Render speed for `blimpsim bench`: frames per second of the whole frame
//! pipeline (pose, scene, markers, render, overlay, read-back; no encoding)
//! on a synthetic coil frame, for the default quality and for each knob
//! changed on its own, so the cost of each is a ratio to the default.

use super::camera::{camera_for, Bounds, CameraKind};
use super::scene::{Quality, Renderer};
use super::timeline::{FrameState, MAX_TRAIL_POINTS};
use super::RenderError;
use crate::env::waypoints::coil_waypoints;
use crate::log::ServoAngles;
use crate::mujoco::Model;
use std::time::Instant;

const WARM_UP_FRAMES: usize = 5;

/// A mid-coil frame: a full-length trail along the coil, the blimp on it
/// banking into the turn, flaps and stick deflected, wind blowing.
pub fn synthetic_frame(progress: f64) -> FrameState {
    let wps = coil_waypoints();
    let n = MAX_TRAIL_POINTS;
    let along = |s: f64| {
        // Piecewise-linear through the waypoints, s in [0, 1].
        let x = s * (wps.len() - 1) as f64;
        let i = (x.floor() as usize).min(wps.len() - 2);
        let f = x - i as f64;
        let (a, b) = (wps[i], wps[i + 1]);
        [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f, a[2] + (b[2] - a[2]) * f]
    };
    let trail_m: Vec<[f64; 3]> = (0..=n).map(|k| along(progress * k as f64 / n as f64)).collect();
    let p = *trail_m.last().expect("non-empty");
    let q = along((progress - 0.01).max(0.0));
    let yaw = (p[1] - q[1]).atan2(p[0] - q[0]);
    let (s, c) = (0.5 * yaw).sin_cos();
    let active = ((progress * (wps.len() - 1) as f64).ceil() as usize).min(wps.len() - 1);
    FrameState {
        time_s: 300.0 * progress,
        step_index: 0,
        position_m: p,
        quat_wxyz: [c, 0.0, 0.0, s],
        servo_angles: ServoAngles { flap_angles_rad: [0.3, 0.3, -0.2, -0.2], stick_angle_rad: -0.8 },
        q: 1.0,
        wind_world_mps: [1.5, 0.5, 0.0],
        buoyancy_level: Some(1.0),
        active_waypoint: active,
        hit: (0..wps.len()).map(|i| i < active).collect(),
        hits: active as u64,
        ended: None,
        waypoints_m: wps,
        trail_m,
    }
}

/// CPU time of this process (all threads), s, from /proc (Linux); None
/// elsewhere. On a shared machine wall-clock rates depend on the load; the
/// CPU time per frame much less.
fn process_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are the
    // 14th and 15th fields overall, in clock ticks (100 per second on Linux).
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// Wall-clock frames per second and CPU seconds per frame drawing `frames` follow-camera frames at `width` x
/// `height` with `quality`, after `WARM_UP_FRAMES` (llvmpipe compiles its
/// shaders on the first frames of each new GL state).
pub fn render_fps(
    model: &Model,
    width: u32,
    height: u32,
    quality: Quality,
    frames: usize,
) -> Result<(f64, Option<f64>), RenderError> {
    let mut r = Renderer::new(model, width, height, quality)?;
    let states: Vec<FrameState> =
        (0..frames.max(1)).map(|k| synthetic_frame(0.5 + 0.3 * k as f64 / frames as f64)).collect();
    let bounds = Bounds::around(states[0].waypoints_m.iter().copied());
    let aspect = width as f64 / height as f64;
    let fovy = r.fovy_deg();
    let cam = |s: &FrameState| camera_for(CameraKind::Follow, &bounds, s, 0.0, aspect, fovy);
    let c0 = cam(&states[0]);
    for _ in 0..WARM_UP_FRAMES {
        r.draw(&states[0], &c0, true)?;
    }
    let cams: Vec<_> = states.iter().map(cam).collect();
    let cpu0 = process_cpu_s();
    let t = Instant::now();
    for (s, c) in states.iter().zip(&cams) {
        r.draw(s, c, true)?;
    }
    let n = states.len() as f64;
    let cpu = match (cpu0, process_cpu_s()) {
        (Some(a), Some(b)) => Some((b - a) / n),
        _ => None,
    };
    Ok((n / t.elapsed().as_secs_f64(), cpu))
}

/// The render figures of `blimpsim bench`: (name, value, unit), best of
/// `rounds`. `render_fps_640x480` is the default quality; the others
/// change one knob each; `render_cpu_ms_per_frame_640x480` is the CPU time
/// of a default frame (all threads).
pub fn figures(
    model: &Model,
    rounds: usize,
    mut progress: impl FnMut(),
) -> Result<Vec<(String, f64, &'static str)>, RenderError> {
    let d = Quality::default();
    let variants: Vec<(&str, Quality)> = vec![
        ("render_fps_640x480", d),
        ("render_fps_640x480_shadows_1024", Quality { shadows: true, shadow_size: 1024, ..d }),
        ("render_fps_640x480_shadows_4096", Quality { shadows: true, shadow_size: 4096, ..d }),
        ("render_fps_640x480_msaa_4", Quality { samples: 4, ..d }),
        ("render_fps_640x480_slices_48", Quality { slices: 48, ..d }),
        ("render_fps_640x480_ground_grid_1m", Quality { ground_grid_m: None, ..d }),
        ("render_fps_640x480_short_trail", Quality { max_geoms: 60, ..d }),
    ];
    let mut best = vec![0.0f64; variants.len()];
    let mut cpu_ms = f64::INFINITY;
    for _ in 0..rounds.max(1) {
        for (i, (_, q)) in variants.iter().enumerate() {
            let (fps, cpu_s) = render_fps(model, 640, 480, *q, 45)?;
            best[i] = best[i].max(fps);
            if i == 0 {
                cpu_ms = cpu_ms.min(cpu_s.map(|s| 1e3 * s).unwrap_or(f64::INFINITY));
            }
        }
        progress();
    }
    let mut out: Vec<(String, f64, &'static str)> =
        variants.iter().zip(best).map(|((n, _), v)| (n.to_string(), v, "frames/s")).collect();
    if cpu_ms.is_finite() {
        out.push(("render_cpu_ms_per_frame_640x480".into(), cpu_ms, "ms"));
    }
    Ok(out)
}
