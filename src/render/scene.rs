//! One frame: the blimp model at the logged pose with its flaps and stick
//! at the logged angles, the waypoints, the trail, the wind arrow and the
//! text overlay, drawn by MuJoCo's renderer into an off-screen buffer.

use super::timeline::FrameState;
use super::RenderError;
use crate::mujoco::{FreeCamera, Look, Model, ObjType, Offscreen, SceneFlags, Shape, VisualSettings};
use std::sync::Arc;

/// Marker colours. Pure primaries so that a test (or a person) can tell
/// them apart from the model's own colours in any light: lighting only
/// scales a colour, and the emission keeps its strong channels bright.
pub const TRAIL_RGBA: [f32; 4] = [1.0, 0.0, 1.0, 1.0];
pub const WAYPOINT_PENDING_RGBA: [f32; 4] = [1.0, 1.0, 0.0, 1.0];
pub const WAYPOINT_ACTIVE_RGBA: [f32; 4] = [1.0, 0.0, 0.0, 1.0];
pub const WAYPOINT_HIT_RGBA: [f32; 4] = [0.6, 0.6, 0.6, 0.55];
pub const WIND_RGBA: [f32; 4] = [0.0, 1.0, 1.0, 1.0];
/// The background: fog of this colour closes the view beyond 300 m, so the
/// sky and the far edge of the ground plane blend into it.
pub const SKY_RGBA: [f32; 4] = [0.62, 0.74, 0.88, 1.0];
const SKY_DISTANCE_M: f64 = 2000.0;

/// Marker sizes, m.
pub const WAYPOINT_RADIUS_M: f64 = 1.5;
pub const ACTIVE_WAYPOINT_RADIUS_M: f64 = 2.2;
/// Trail line width, pixels.
pub const TRAIL_WIDTH_PX: f64 = 3.0;
/// Wind arrow length per m/s, m, and its limits.
const WIND_ARROW_M_PER_MPS: f64 = 4.0;
const WIND_ARROW_MAX_M: f64 = 16.0;

/// Renderer quality knobs (what `blimpsim bench` measures).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quality {
    pub shadows: bool,
    /// Shadow map side, pixels (only with shadows).
    pub shadow_size: u32,
    /// Multisample anti-aliasing samples (0 = none).
    pub samples: u32,
    /// Slices of round shapes (the envelope, pods, markers).
    pub slices: u32,
    /// Room in the scene for geoms (model + markers); trail points beyond
    /// it are thinned away.
    pub max_geoms: usize,
    /// Grid spacing the ground plane is drawn with, m (None: the model's).
    pub ground_grid_m: Option<f64>,
}

impl Default for Quality {
    fn default() -> Self {
        Quality {
            shadows: false,
            shadow_size: 1024,
            samples: 0,
            slices: 20,
            max_geoms: 1200,
            ground_grid_m: Some(50.0),
        }
    }
}

/// qpos addresses of the joints a frame sets.
#[derive(Debug, Clone)]
struct Joints {
    root: usize,
    flaps: [Option<usize>; 4],
    stick: Option<usize>,
}

/// Draws frames of one model.
pub struct Renderer {
    off: Offscreen,
    joints: Joints,
    qpos0: Vec<f64>,
    fovy_deg: f64,
    /// The model's `position_sensor` site in the root body's frame: a log
    /// records that point, the body origin sits this far from it.
    sensor_offset_m: [f64; 3],
}

const FLAP_JOINTS: [&str; 4] = ["rudder_top", "rudder_bottom", "elevator_left", "elevator_right"];

impl Renderer {
    /// A renderer of `width` x `height` frames of `model` (a copy with an
    /// off-screen buffer of that size is made, so any size up to
    /// [`crate::mujoco::MAX_OFFSCREEN_SIDE`] works).
    pub fn new(model: &Model, width: u32, height: u32, quality: Quality) -> Result<Renderer, RenderError> {
        if width == 0 || height == 0 {
            return Err(RenderError::Option(format!("frame size {width}x{height} has a zero side")));
        }
        let max = crate::mujoco::MAX_OFFSCREEN_SIDE;
        if width > max || height > max {
            return Err(RenderError::Option(format!("frame size {width}x{height} exceeds {max} pixels a side")));
        }
        let settings = VisualSettings {
            offscreen_width: width,
            offscreen_height: height,
            samples: quality.samples,
            shadow_size: quality.shadow_size,
            slices: quality.slices,
            stacks: (quality.slices / 2).max(4),
            znear_m: 0.2,
            zfar_m: 5000.0,
            fog_rgba: SKY_RGBA,
            fog_start_m: 300.0,
            fog_end_m: 700.0,
            plane_grid_m: quality.ground_grid_m,
        };
        let model = Arc::new(model.with_visual(&settings)?);
        let root_joint = (0..model.njnt()).find(|&j| model.joint_is_free(j)).ok_or_else(|| {
            RenderError::Unsupported(format!("{} has no free joint: not a vehicle model", model.source().display()))
        })?;
        let root = model.jnt_qposadr(root_joint);
        let flaps = FLAP_JOINTS.map(|n| model.try_id(ObjType::Joint, n).map(|j| model.jnt_qposadr(j)));
        let stick = model.try_id(ObjType::Joint, "stick").map(|j| model.jnt_qposadr(j));
        let fovy_deg = model.fovy_deg();
        let qpos0 = model.qpos0();
        let sensor_offset_m = model.try_id(ObjType::Site, "position_sensor").map_or([0.0; 3], |s| model.site_pos(s));
        let mut off = Offscreen::new(Arc::clone(&model), width, height, quality.max_geoms)?;
        off.set_flags(SceneFlags {
            shadows: quality.shadows,
            reflection: false,
            skybox: true,
            haze: true,
            fog: true,
            cull_faces: true,
        });
        Ok(Renderer { off, joints: Joints { root, flaps, stick }, qpos0, fovy_deg, sensor_offset_m })
    }

    pub fn width(&self) -> u32 {
        self.off.width()
    }
    pub fn height(&self) -> u32 {
        self.off.height()
    }
    /// Vertical field of view, degrees.
    pub fn fovy_deg(&self) -> f64 {
        self.fovy_deg
    }
    pub fn aspect(&self) -> f64 {
        self.width() as f64 / self.height() as f64
    }
    /// Whether the model has the flap and stick joints the log's angles drive.
    pub fn has_servo_joints(&self) -> bool {
        self.joints.flaps.iter().all(Option::is_some) && self.joints.stick.is_some()
    }

    /// Renders `frame` seen from `cam`, with the text overlay when `overlay`,
    /// and returns the RGB pixels (rows top to bottom). Geoms that did not
    /// fit in the scene are counted in the second value.
    pub fn draw(&mut self, frame: &FrameState, cam: &FreeCamera, overlay: bool) -> Result<(&[u8], usize), RenderError> {
        let mut qpos = self.qpos0.clone();
        let r = self.joints.root;
        let d = crate::physics::frames::BodyToWorld::from_quat_wxyz(frame.quat_wxyz).to_world(self.sensor_offset_m);
        let p = frame.position_m;
        qpos[r..r + 3].copy_from_slice(&[p[0] - d[0], p[1] - d[1], p[2] - d[2]]);
        qpos[r + 3..r + 7].copy_from_slice(&frame.quat_wxyz);
        for (adr, angle) in self.joints.flaps.iter().zip(frame.servo_angles.flap_angles_rad) {
            if let Some(a) = adr {
                qpos[*a] = angle;
            }
        }
        if let Some(a) = self.joints.stick {
            qpos[a] = frame.servo_angles.stick_angle_rad;
        }
        self.off.set_qpos(&qpos)?;
        self.off.update_scene(cam)?;
        self.add_markers(frame);
        self.off.render()?;
        if overlay {
            let (labels, values) = overlay_text(frame);
            self.off.overlay(&labels, &values)?;
        }
        let dropped = self.off.take_dropped();
        Ok((self.off.read_rgb()?, dropped))
    }

    fn add_markers(&mut self, frame: &FrameState) {
        let off = &mut self.off;
        // The sky: five thin slabs far beyond the fog's end, boxing in the
        // view (the model has no skybox texture and MuJoCo clears to black).
        // A slab's faces all point outward, so back-face culling keeps the
        // side that faces the camera.
        let c = frame.position_m;
        let (r, t) = (SKY_DISTANCE_M, 1.0);
        for (size, offset) in [
            ([r, r, t], [0.0, 0.0, r]),
            ([t, r, r], [r, 0.0, 0.0]),
            ([t, r, r], [-r, 0.0, 0.0]),
            ([r, t, r], [0.0, r, 0.0]),
            ([r, t, r], [0.0, -r, 0.0]),
        ] {
            let pos = [c[0] + offset[0], c[1] + offset[1], c[2] + offset[2]];
            off.add_geom(Shape::Box, size, pos, None, Look { rgba: SKY_RGBA, emission: 1.0 });
        }
        for (i, p) in frame.waypoints_m.iter().enumerate() {
            let (radius, rgba, emission) = if i == frame.active_waypoint {
                (ACTIVE_WAYPOINT_RADIUS_M, WAYPOINT_ACTIVE_RGBA, 0.6)
            } else if frame.hit.get(i).copied().unwrap_or(false) {
                (WAYPOINT_RADIUS_M, WAYPOINT_HIT_RGBA, 0.3)
            } else {
                (WAYPOINT_RADIUS_M, WAYPOINT_PENDING_RGBA, 0.6)
            };
            off.add_geom(Shape::Sphere, [radius; 3], *p, None, Look { rgba, emission });
        }
        let speed = frame.wind_world_mps.iter().map(|v| v * v).sum::<f64>().sqrt();
        if speed > 0.05 {
            let len = (speed * WIND_ARROW_M_PER_MPS).min(WIND_ARROW_MAX_M);
            let from = [frame.position_m[0], frame.position_m[1], frame.position_m[2] + 4.0];
            let to: [f64; 3] = std::array::from_fn(|i| from[i] + frame.wind_world_mps[i] / speed * len);
            off.add_connector(Shape::Arrow, 0.25, from, to, Look { rgba: WIND_RGBA, emission: 0.6 });
        }
        // The trail last: when the scene is full the oldest segments are
        // thinned rather than the markers dropped.
        let room = off.free_geoms();
        let pts = &frame.trail_m;
        if pts.len() < 2 || room == 0 {
            return;
        }
        let stride = (pts.len() - 1).div_ceil(room).max(1);
        let last = pts.len() - 1;
        let mut prev = pts[0];
        for k in (stride..last).step_by(stride).chain(std::iter::once(last)) {
            off.add_connector(Shape::Line, TRAIL_WIDTH_PX, prev, pts[k], Look { rgba: TRAIL_RGBA, emission: 1.0 });
            prev = pts[k];
        }
    }
}

/// The overlay's "next" line, counted as the hits line counts: the waypoint
/// list is flown cyclically (the coil's 19 hits are one lap of its 15
/// waypoints and four of the next), so the next hit is numbered after the
/// hits so far, with the waypoint it needs and the lap of the list it is on.
/// Once the run has ended, how it ended.
pub fn next_target(f: &FrameState) -> String {
    if let Some(end) = &f.ended {
        return format!("none, run ended ({end})");
    }
    let n = f.waypoints_m.len();
    if n == 0 {
        return "unknown (no waypoint list)".to_string();
    }
    let lap = f.hits / n as u64 + 1;
    format!("hit {}: waypoint {} of {n}, lap {lap}", f.hits + 1, f.active_waypoint + 1)
}

/// The overlay's two columns: labels and values.
pub fn overlay_text(f: &FrameState) -> (String, String) {
    let w = f.wind_world_mps;
    let speed = (w[0] * w[0] + w[1] * w[1]).sqrt();
    let toward = w[1].atan2(w[0]).to_degrees().rem_euclid(360.0);
    let wind = if speed > 0.005 { format!("{speed:.2} m/s toward {toward:.0} deg") } else { "calm".to_string() };
    let buoyancy = f.buoyancy_level.map(|b| format!("{b:.3}")).unwrap_or_else(|| "-".into());
    let labels = "time\nq\nwind\nbuoyancy\nhits\nnext".to_string();
    let values = format!(
        "{:.1} s\n{:.2}\n{wind}\n{buoyancy}\n{} ({} of {} waypoints)\n{}",
        f.time_s,
        f.q,
        f.hits,
        f.hit.iter().filter(|h| **h).count(),
        f.waypoints_m.len(),
        next_target(f),
    );
    (labels, values)
}
