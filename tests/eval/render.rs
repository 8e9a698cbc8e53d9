//! Off-screen rendering of a real coil flight: what the frames show, where
//! the camera puts it, and the errors for bad input.

use blimpsim::eval::fly::FlyOptions;
use blimpsim::eval::logged::{fly_logged, Keep};
use blimpsim::log::{read_log, RunLog, RunLogWriter};
use blimpsim::mujoco::FreeCamera;
use blimpsim::render::scene::{TRAIL_RGBA, WAYPOINT_ACTIVE_RGBA, WAYPOINT_PENDING_RGBA};
use blimpsim::render::{render_file, CameraKind, FrameState, Job, RenderOptions};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

const W: u32 = 320;
const H: u32 = 240;

fn tmp(name: &str) -> PathBuf {
    crate::common::tmp_in("blimpsim-render-test", name)
}

/// One real coil flight (H-infinity, calm air), logged once per test binary.
fn coil_log() -> &'static (PathBuf, RunLog) {
    static LOG: OnceLock<(PathBuf, RunLog)> = OnceLock::new();
    LOG.get_or_init(|| {
        let path = tmp("coil.mcap");
        let opts = FlyOptions { turbulence: false, ..FlyOptions::default() };
        let (report, _) = fly_logged(&opts, vec!["test".into()], Some(&path), Keep::FileOnly).unwrap();
        assert!(report.success, "the coil flight must succeed for these tests: {report}");
        let log = read_log(&path).unwrap();
        (path, log)
    })
}

fn opts(camera: CameraKind) -> RenderOptions {
    RenderOptions { width: W, height: H, camera, overlay: false, ..RenderOptions::default() }
}

/// Where a MuJoCo free camera puts a world point, pixels from the top-left
/// (x right, y down), computed here from the camera parameters alone.
fn project(cam: &FreeCamera, fovy_deg: f64, p: [f64; 3]) -> Option<(f64, f64)> {
    let (a, e) = (cam.azimuth_deg.to_radians(), cam.elevation_deg.to_radians());
    let fwd = [e.cos() * a.cos(), e.cos() * a.sin(), e.sin()];
    let up = [-e.sin() * a.cos(), -e.sin() * a.sin(), e.cos()];
    let right = [fwd[1] * up[2] - fwd[2] * up[1], fwd[2] * up[0] - fwd[0] * up[2], fwd[0] * up[1] - fwd[1] * up[0]];
    let pos: Vec<f64> = (0..3).map(|i| cam.lookat_m[i] - cam.distance_m * fwd[i]).collect();
    let v: Vec<f64> = (0..3).map(|i| p[i] - pos[i]).collect();
    let dot = |u: [f64; 3]| v[0] * u[0] + v[1] * u[1] + v[2] * u[2];
    let (x, y, z) = (dot(right), dot(up), dot(fwd));
    if z <= 0.0 {
        return None;
    }
    let t = (0.5 * fovy_deg.to_radians()).tan();
    let aspect = W as f64 / H as f64;
    Some((0.5 * W as f64 * (1.0 + x / (z * t * aspect)), 0.5 * H as f64 * (1.0 - y / (z * t))))
}

fn pixel(rgb: &[u8], x: i64, y: i64) -> Option<[u8; 3]> {
    if x < 0 || y < 0 || x >= W as i64 || y >= H as i64 {
        return None;
    }
    let i = 3 * (y as usize * W as usize + x as usize);
    Some([rgb[i], rgb[i + 1], rgb[i + 2]])
}

/// A rendered pixel has the marker colour: its strong channels bright, its
/// zero channels dark (lighting scales a colour, emission keeps it bright).
fn is_colour(px: [u8; 3], rgba: [f32; 4]) -> bool {
    (0..3).all(|c| if rgba[c] > 0.5 { px[c] >= 150 } else { px[c] <= 90 })
}

/// The colour appears within `r` pixels of (x, y).
fn near(rgb: &[u8], at: (f64, f64), r: i64, rgba: [f32; 4]) -> bool {
    let (cx, cy) = (at.0.floor() as i64, at.1.floor() as i64);
    (-r..=r).any(|dy| (-r..=r).any(|dx| pixel(rgb, cx + dx, cy + dy).is_some_and(|p| is_colour(p, rgba))))
}

fn render_frame(job: &Job, t_s: f64) -> (FrameState, FreeCamera, Vec<u8>) {
    let mut r = job.renderer().unwrap();
    let (state, cam) = job.frame_at(t_s, 0.5);
    let (rgb, dropped) = r.draw(&state, &cam, false).unwrap();
    assert_eq!(dropped, 0);
    (state, cam, rgb.to_vec())
}

#[test]
fn the_log_carries_the_servo_angles() {
    let (_, log) = coil_log();
    let angles: Vec<_> = log.steps.iter().map(|s| s.servo_angles.expect("every blimp step has servo angles")).collect();
    // Within the joint ranges of models/blimp.xml, and actually moving.
    assert!(angles.iter().all(|a| a.flap_angles_rad.iter().all(|f| f.abs() <= 0.8727)));
    assert!(angles.iter().all(|a| a.stick_angle_rad.abs() <= 1.7453));
    let max_flap = angles.iter().flat_map(|a| a.flap_angles_rad).fold(0.0f64, |m, f| m.max(f.abs()));
    let max_stick = angles.iter().map(|a| a.stick_angle_rad.abs()).fold(0.0f64, f64::max);
    assert!(max_flap > 0.05 && max_stick > 0.3, "flaps {max_flap} rad, stick {max_stick} rad");
}

#[test]
fn top_view_shows_waypoints_and_trail_where_the_camera_projects_them() {
    let (_, log) = coil_log();
    let job = Job::new(log, &opts(CameraKind::Top)).unwrap();
    // Mid-flight: some waypoints hit, the active one ahead, a long trail.
    let t = log.steps[log.steps.len() / 2].time_s;
    let (state, cam, rgb) = render_frame(&job, t);
    assert_eq!(rgb.len(), (W * H * 3) as usize, "image size");
    let fovy = job.renderer().unwrap().fovy_deg();

    let wps = &state.waypoints_m;
    // From above, a waypoint under a higher one (the coil repeats its
    // circle 24 m up) is hidden.
    let hidden =
        |i: usize| wps.iter().any(|q| (q[0] - wps[i][0]).hypot(q[1] - wps[i][1]) < 3.0 && q[2] > wps[i][2] + 1.0);
    let mut checked = 0;
    for (i, p) in wps.iter().enumerate() {
        if hidden(i) {
            continue;
        }
        let at = project(&cam, fovy, *p).expect("in front of the camera");
        if i == state.active_waypoint {
            assert!(near(&rgb, at, 2, WAYPOINT_ACTIVE_RGBA), "active waypoint {i} not red at {at:?}");
            checked += 1;
        } else if !state.hit[i] {
            assert!(near(&rgb, at, 2, WAYPOINT_PENDING_RGBA), "pending waypoint {i} not yellow at {at:?}");
            checked += 1;
        } else {
            assert!(!near(&rgb, at, 1, WAYPOINT_PENDING_RGBA), "hit waypoint {i} still drawn as pending");
        }
    }
    assert!(checked >= 4, "only {checked} waypoints checked");

    // The trail, away from markers (which may cover it).
    let clear = |p: &[f64; 3]| {
        wps.iter().all(|w| (w[0] - p[0]).hypot(w[1] - p[1]) > 5.0)
            && (state.position_m[0] - p[0]).hypot(state.position_m[1] - p[1]) > 6.0
    };
    let pts: Vec<[f64; 3]> = state.trail_m.iter().copied().filter(clear).collect();
    assert!(pts.len() > 50, "{} trail points", pts.len());
    let sample: Vec<[f64; 3]> = pts.iter().step_by(pts.len() / 40).copied().collect();
    let hits_with = |c: &FreeCamera| {
        sample.iter().filter(|p| project(c, fovy, **p).is_some_and(|at| near(&rgb, at, 2, TRAIL_RGBA))).count()
    };
    let good = hits_with(&cam);
    assert!(good * 100 >= sample.len() * 95, "trail found at {good} of {} projected points", sample.len());
    // The check has power: a camera 15 m off misses the trail.
    let l = cam.lookat_m;
    let turned = FreeCamera { lookat_m: [l[0] + 15.0, l[1] - 10.0, l[2]], ..cam };
    let bad = hits_with(&turned);
    assert!(bad * 100 <= sample.len() * 30, "trail found at {bad} points with a wrong camera");
}

#[test]
fn frames_change_over_time_and_the_overlay_draws_text() {
    let (_, log) = coil_log();
    let job = Job::new(log, &opts(CameraKind::Follow)).unwrap();
    let mut r = job.renderer().unwrap();
    let (s1, c1) = job.frame_at(100.0, 0.0);
    let (s2, c2) = job.frame_at(300.0, 1.0);
    let a = r.draw(&s1, &c1, true).unwrap().0.to_vec();
    let b = r.draw(&s2, &c2, true).unwrap().0.to_vec();
    let changed = a.chunks(3).zip(b.chunks(3)).filter(|(p, q)| p != q).count();
    assert!(changed > (W * H / 20) as usize, "only {changed} pixels changed between t = 100 s and 300 s");

    // The overlay's corner: white text on a dark panel, absent without it.
    let plain = r.draw(&s1, &c1, false).unwrap().0.to_vec();
    let corner = |img: &[u8], f: &dyn Fn([u8; 3]) -> bool| {
        (0..60i64).flat_map(|y| (0..120i64).map(move |x| (x, y))).filter(|&(x, y)| f(pixel(img, x, y).unwrap())).count()
    };
    let white = |p: [u8; 3]| p.iter().all(|c| *c >= 200);
    assert!(corner(&a, &white) > 60, "{} text pixels", corner(&a, &white));
    assert!(corner(&plain, &white) < 10, "white pixels without the overlay: {}", corner(&plain, &white));
    let sum = |p: [u8; 3]| p.iter().map(|c| *c as i32).sum::<i32>();
    let darker = (0..60i64)
        .flat_map(|y| (0..120i64).map(move |x| (x, y)))
        .filter(|&(x, y)| sum(pixel(&a, x, y).unwrap()) + 60 < sum(pixel(&plain, x, y).unwrap()))
        .count();
    assert!(darker > 3000, "only {darker} of 7200 corner pixels darkened by the overlay panel");
}

#[test]
fn the_logged_stick_and_flap_angles_move_the_model() {
    let (_, log) = coil_log();
    let job = Job::new(log, &opts(CameraKind::Follow)).unwrap();
    let mut r = job.renderer().unwrap();
    assert!(r.has_servo_joints());
    let (mut s, cam) = job.frame_at(200.0, 0.0);
    s.servo_angles.stick_angle_rad = 0.0;
    s.servo_angles.flap_angles_rad = [0.0; 4];
    let neutral = r.draw(&s, &cam, false).unwrap().0.to_vec();
    s.servo_angles.stick_angle_rad = 1.4;
    s.servo_angles.flap_angles_rad = [0.7, -0.7, 0.7, -0.7];
    let moved = r.draw(&s, &cam, false).unwrap().0.to_vec();
    let changed = neutral.chunks(3).zip(moved.chunks(3)).filter(|(p, q)| p != q).count();
    assert!(changed > 100, "only {changed} pixels changed with the stick and flaps deflected");
}

fn cli(args: &[&str], envs: &[(&str, &str)]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_blimpsim")).args(args).envs(envs.iter().copied()).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "{stderr}");
    (out.status.code().unwrap_or(-1), stderr)
}

fn png_size(path: &Path) -> (u32, u32) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let r = dec.read_info().unwrap();
    (r.info().width, r.info().height)
}

#[test]
fn cli_writes_a_still_a_frames_folder_and_an_mp4() {
    let (log, _) = coil_log();
    let log = log.to_str().unwrap();
    let still = tmp("still.png");
    let (code, err) = cli(
        &["render", log, "--out", still.to_str().unwrap(), "--width", "160", "--height", "120", "--camera", "side"],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(png_size(&still), (160, 120));

    let dir = tmp("frames");
    let (code, err) = cli(
        &[
            "render",
            log,
            "--out",
            dir.to_str().unwrap(),
            "--width",
            "96",
            "--height",
            "64",
            "--frames",
            "3",
            "--camera",
            "orbit",
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    for k in 0..3 {
        assert_eq!(png_size(&dir.join(format!("frame_{k:05}.png"))), (96, 64));
    }
    assert!(!dir.join("frame_00003.png").exists());

    let mp4 = tmp("clip.mp4");
    let mp4s = mp4.to_str().unwrap();
    // Odd sides: the encoder pads them to even ones.
    let (code, err) = cli(
        &[
            "render", log, "--out", mp4s, "--width", "95", "--height", "63", "--frames", "8", "--from", "50", "--to",
            "60",
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    let bytes = std::fs::read(&mp4).unwrap();
    assert!(bytes.len() > 1000 && &bytes[4..8] == b"ftyp", "not an MP4 ({} bytes)", bytes.len());

    // Without ffmpeg on PATH: a clear error, exit 1.
    let (code, err) = cli(&["render", log, "--out", mp4s, "--frames", "2"], &[("PATH", "/nonexistent")]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("ffmpeg was not found"), "{err}");
}

#[test]
fn bad_input_is_a_clear_error() {
    let (log, _) = coil_log();
    let log = log.to_str().unwrap();
    let out = tmp("bad.png");
    let out = out.to_str().unwrap();
    let not_mcap = tmp("not.mcap");
    std::fs::write(&not_mcap, "hello").unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["render", log, "--out", out, "--camera", "drone"], "unknown camera \"drone\""),
        (vec!["render", log, "--out", out, "--width", "0"], "--width and --height must be at least 1"),
        (vec!["render", log, "--out", out, "--from", "20", "--to", "10"], "--from 20 s is after --to 10 s"),
        (vec!["render", log, "--out", out, "--from", "5000"], "after the end of the run"),
        (vec!["render", log, "--out", out, "--frames", "0"], "--frames must be at least 1"),
        (vec!["render", log, "--out", out, "--fps", "-3"], "--fps"),
        (vec!["render", "/nonexistent/run.mcap", "--out", out], "/nonexistent/run.mcap"),
        (vec!["render", not_mcap.to_str().unwrap(), "--out", out], "not an MCAP file"),
        (vec!["render", log, "--out", "/nonexistent/dir/x.png"], "/nonexistent/dir/x.png"),
    ];
    for (args, want) in cases {
        let (code, err) = cli(&args, &[]);
        assert_eq!(code, 1, "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: expected {want:?} in {err}");
    }
}

#[test]
fn old_damaged_and_foreign_logs_render_with_warnings() {
    let (path, log) = coil_log();
    // An older log: no servo angles; and from another model version.
    let mut old = log.clone();
    for s in &mut old.steps {
        s.servo_angles = None;
    }
    if let Some(m) = old.metadata.model.as_mut() {
        m.sha256 = "0".repeat(64);
    }
    let old_path = tmp("old.mcap");
    let mut w = RunLogWriter::create(&old_path, &old.metadata).unwrap();
    for s in old.steps.iter().take(600) {
        w.write_step(s).unwrap();
    }
    w.finish().unwrap();
    let mut warnings = Vec::new();
    let o = RenderOptions { frames: Some(2), ..opts(CameraKind::Side) };
    let report =
        render_file(&old_path, &tmp("old.png"), &o, &mut |w| warnings.push(w.to_string()), &mut |_, _| {}).unwrap();
    assert_eq!(report.frames, 1);
    let all = warnings.join("\n");
    assert!(all.contains("no flap/stick angles") && all.contains("another model"), "{all}");

    // A log cut in the middle renders what survived.
    let bytes = std::fs::read(path).unwrap();
    let cut = tmp("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let mut warnings = Vec::new();
    let dir = tmp("cut_frames");
    let report = render_file(&cut, &dir, &o, &mut |w| warnings.push(w.to_string()), &mut |_, _| {}).unwrap();
    assert_eq!(report.frames, 2);
    assert!(report.to_s < log.steps.last().unwrap().time_s, "{report}");
    assert!(warnings.iter().any(|w| w.contains("damaged or was cut off")), "{warnings:?}");
}

#[test]
fn fly_renders_the_flight_just_flown() {
    let still = tmp("fly.png");
    let (code, err) = cli(&["fly", "--no-turbulence", "--render", still.to_str().unwrap()], &[]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(png_size(&still), (640, 480));
    assert!(err.contains("rendered 1 frame(s)"), "{err}");
    let (code, err) = cli(&["fly", "--env", "turtle", "--render", still.to_str().unwrap()], &[]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("blimp flights only"), "{err}");
}

#[test]
fn a_still_shows_the_moment_of_from() {
    let (path, log) = coil_log();
    let end = log.steps.last().unwrap().time_s;
    let o = RenderOptions { from_s: Some(50.0), ..opts(CameraKind::Follow) };
    let still = tmp("from-50.png");
    let r = render_file(path, &still, &o, &mut |_| {}, &mut |_, _| {}).unwrap();
    assert_eq!((r.frames, r.from_s, r.to_s), (1, 50.0, 50.0), "end of the run is {end} s");
    // Without --from: the end of the run.
    let r = render_file(path, &tmp("end.png"), &opts(CameraKind::Follow), &mut |_| {}, &mut |_, _| {}).unwrap();
    assert_eq!(r.to_s, end);
    // With --to as well, the still is at --from and says --to is not used.
    let mut warnings = Vec::new();
    let both = RenderOptions { to_s: Some(80.0), ..o.clone() };
    let r = render_file(path, &tmp("both.png"), &both, &mut |w| warnings.push(w.to_string()), &mut |_, _| {}).unwrap();
    assert_eq!(r.from_s, 50.0);
    assert!(warnings.iter().any(|w| w.contains("--to is not used")), "{warnings:?}");

    // Through the command line the pixels are the moment's: `--from 50`
    // draws what `--from 50 --to 50` draws, not the end of the run.
    let pixels = |args: &[&str], name: &str| {
        let out = tmp(name);
        let mut a = vec!["render", path.to_str().unwrap(), "--out", out.to_str().unwrap(), "--width", "160"];
        a.extend_from_slice(&["--height", "120", "--no-overlay"]);
        a.extend_from_slice(args);
        let (code, err) = cli(&a, &[]);
        assert_eq!(code, 0, "{err}");
        let mut dec =
            png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&out).unwrap())).read_info().unwrap();
        let mut buf = vec![0; dec.output_buffer_size().unwrap()];
        dec.next_frame(&mut buf).unwrap();
        buf
    };
    let at_50 = pixels(&["--from", "50"], "cli-from.png");
    assert!(at_50 == pixels(&["--from", "50", "--to", "50"], "cli-from-to.png"));
    assert!(at_50 != pixels(&[], "cli-end.png"), "the still at 50 s looks like the end of the run");
}

#[test]
fn the_overlay_counts_the_next_target_as_the_hits_line_does() {
    let (_, log) = coil_log();
    let timeline = blimpsim::render::Timeline::new(log);
    let hit_step = |n: u64| {
        log.events
            .iter()
            .find_map(|e| match e.kind {
                blimpsim::log::EventKind::WaypointHit { hit_count, .. } if hit_count == n => Some(e.step),
                _ => None,
            })
            .unwrap()
    };
    let time_of = |step: u64| log.steps.iter().find(|s| s.step == step).unwrap().time_s;
    // One step after the 16th hit: the coil's 15 waypoints all hit, the
    // 17th hit needs waypoint 2 again on the second lap.
    let state = timeline.state_at(time_of(hit_step(16) + 1));
    let (_, values) = blimpsim::render::overlay_text(&state);
    assert!(values.contains("16 (15 of 15 waypoints)"), "{values}");
    assert!(values.contains("hit 17: waypoint 2 of 15, lap 2"), "{values}");
    // Early on, the first lap.
    let state = timeline.state_at(time_of(hit_step(3) + 1));
    assert_eq!(blimpsim::render::next_target(&state), "hit 4: waypoint 4 of 15, lap 1");
    // After the 19th hit the run has ended: no target.
    let state = timeline.state_at(log.steps.last().unwrap().time_s);
    assert_eq!(state.hits, 19);
    assert_eq!(blimpsim::render::next_target(&state), "none, run ended (success)");
}
