//! Off-screen rendering with MuJoCo's own renderer on an OSMesa context:
//! the safe owner of the GL context, `mjvScene`, `mjrContext`, `mjvCamera`
//! and `mjvOption`, in the call sequence MuJoCo 2.2.2 documents.
//!
//! Over 500 lines as one owner: the context's whole unsafe FFI sequence
//! stays in one file so every `unsafe` block sits beside the invariant it
//! relies on.
//!
//! [`Offscreen`] is deliberately neither `Send` nor `Sync`: a GL context is
//! current on one thread, and MuJoCo's `mjrContext` holds GL object names
//! that only mean something in that context. Create it on the thread that
//! renders and keep it there.
//!
//! MuJoCo's GL loader initialises once per process, on the first
//! `mjr_makeContext`, and if no context is current then it fails for the
//! life of the process. [`Offscreen::new`] always makes its OSMesa context
//! current first, so no safe call can get there without one; a process-wide
//! lock serialises context creation so that two threads never race the
//! loader's one-time initialisation.

use super::error::{install_handlers, MjError, MjResult};
use super::model::Model;
use mujoco_sys as sys;
use std::ffi::CString;
use std::marker::PhantomData;
use std::sync::{Arc, Mutex};

/// Largest off-screen side accepted. llvmpipe's framebuffer limit is 16384;
/// a frame larger than 8192 pixels a side is never what a user meant.
pub const MAX_OFFSCREEN_SIDE: u32 = 8192;

static MAKE_CONTEXT: Mutex<()> = Mutex::new(());

/// Rendering settings that live in the model (`<visual>`) and so are fixed
/// when the GL context is made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VisualSettings {
    /// Off-screen buffer size, pixels (`<global offwidth offheight>`).
    pub offscreen_width: u32,
    pub offscreen_height: u32,
    /// Multisample anti-aliasing samples of the off-screen buffer
    /// (`<quality offsamples>`; 0 = none).
    pub samples: u32,
    /// Shadow map side, pixels (`<quality shadowsize>`).
    pub shadow_size: u32,
    /// Slices and stacks of spheres, capsules, ellipsoids and cylinders
    /// (`<quality numslices numstacks>`): the triangle count of round shapes.
    pub slices: u32,
    pub stacks: u32,
    /// Near and far clipping planes, m (absolute; stored relative to the
    /// model's extent as MuJoCo wants them).
    pub znear_m: f64,
    pub zfar_m: f64,
    /// Fog colour (also the background colour when fog is on, see
    /// [`SceneFlags::fog`]) and where it starts and is complete, m.
    pub fog_rgba: [f32; 4],
    pub fog_start_m: f64,
    pub fog_end_m: f64,
    /// Spacing of the grid that planes are drawn as, m (a plane's third
    /// size; None keeps the model's). MuJoCo draws a plane as up to
    /// 200 x 200 lit quads, a large share of a frame on a software renderer.
    pub plane_grid_m: Option<f64>,
}

impl Model {
    /// The model's `<visual><global offwidth offheight>`, pixels.
    pub fn offscreen_size(&self) -> (u32, u32) {
        let g = &self.raw().vis.global;
        (g.offwidth.max(0) as u32, g.offheight.max(0) as u32)
    }

    /// `<quality offsamples>` as compiled.
    pub fn offscreen_samples(&self) -> u32 {
        self.raw().vis.quality.offsamples.max(0) as u32
    }

    /// Vertical field of view of free cameras, degrees (`<global fovy>`).
    pub fn fovy_deg(&self) -> f64 {
        self.raw().vis.global.fovy as f64
    }

    /// The reference pose (`qpos0`, nq values).
    pub fn qpos0(&self) -> Vec<f64> {
        let n = self.nq();
        if n == 0 {
            return Vec::new();
        }
        // SAFETY: qpos0 holds nq values for a compiled model.
        unsafe { std::slice::from_raw_parts(self.raw().qpos0, n) }.to_vec()
    }

    /// A deep copy of this model with other rendering settings: the way to
    /// get an off-screen buffer larger than the MJCF asks for without
    /// editing the file (the physics are untouched).
    pub fn with_visual(&self, s: &VisualSettings) -> MjResult<Model> {
        for (what, v) in [("width", s.offscreen_width), ("height", s.offscreen_height)] {
            if v == 0 || v > MAX_OFFSCREEN_SIDE {
                return Err(MjError::Engine(format!(
                    "off-screen {what} {v} is out of range (1..={MAX_OFFSCREEN_SIDE} pixels)"
                )));
            }
        }
        if !(s.znear_m > 0.0 && s.zfar_m > s.znear_m && s.zfar_m.is_finite()) {
            return Err(MjError::Engine(format!("bad clipping planes: near {} m, far {} m", s.znear_m, s.zfar_m)));
        }
        let mut copy = self.with_timestep(self.timestep_s())?;
        let ptr = copy.as_ptr() as *mut sys::mjModel;
        // SAFETY: `copy` is a fresh deep copy that nothing else references
        // yet (we hold it by value); writing its visual settings is the same
        // as `set_timestep_s` through `&mut self`.
        unsafe {
            let m = &mut *ptr;
            let extent = if m.stat.extent > 0.0 { m.stat.extent } else { 1.0 };
            m.vis.global.offwidth = s.offscreen_width as i32;
            m.vis.global.offheight = s.offscreen_height as i32;
            m.vis.quality.offsamples = s.samples as i32;
            m.vis.quality.shadowsize = s.shadow_size.max(1) as i32;
            m.vis.quality.numslices = s.slices.max(3) as i32;
            m.vis.quality.numstacks = s.stacks.max(2) as i32;
            m.vis.map.znear = (s.znear_m / extent) as f32;
            m.vis.map.zfar = (s.zfar_m / extent) as f32;
            m.vis.rgba.fog = s.fog_rgba;
            m.vis.map.fogstart = (s.fog_start_m / extent) as f32;
            m.vis.map.fogend = (s.fog_end_m.max(s.fog_start_m) / extent) as f32;
            if let Some(grid) = s.plane_grid_m {
                let n = m.ngeom.max(0) as usize;
                for g in 0..n {
                    if *m.geom_type.add(g) == sys::mjtGeom::mjGEOM_PLANE as i32 {
                        *m.geom_size.add(3 * g + 2) = grid;
                    }
                }
            }
        }
        copy.set_timestep_s(self.timestep_s());
        Ok(copy)
    }
}

/// Shapes that can be added to the scene after `mjv_updateScene`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    Sphere,
    Ellipsoid,
    Box,
    Capsule,
    Cylinder,
    /// An arrow along the connector (only through [`Offscreen::add_connector`]).
    Arrow,
    /// A line `size[0]` pixels wide (only through [`Offscreen::add_connector`]).
    Line,
}

impl Shape {
    fn raw(self) -> i32 {
        (match self {
            Shape::Sphere => sys::mjtGeom::mjGEOM_SPHERE,
            Shape::Ellipsoid => sys::mjtGeom::mjGEOM_ELLIPSOID,
            Shape::Box => sys::mjtGeom::mjGEOM_BOX,
            Shape::Capsule => sys::mjtGeom::mjGEOM_CAPSULE,
            Shape::Cylinder => sys::mjtGeom::mjGEOM_CYLINDER,
            Shape::Arrow => sys::mjtGeom::mjGEOM_ARROW,
            Shape::Line => sys::mjtGeom::mjGEOM_LINE,
        }) as i32
    }
}

/// How an added geom looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Look {
    pub rgba: [f32; 4],
    /// Fraction of the colour emitted regardless of lighting: 1 draws the
    /// colour at full strength whatever the light.
    pub emission: f32,
}

/// A free camera: looks at `lookat_m` from `distance_m` away, at `azimuth_deg`
/// (counter-clockwise from +x, seen from above) and `elevation_deg` (negative
/// looks down). The vertical field of view is the model's `<global fovy>`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeCamera {
    pub lookat_m: [f64; 3],
    pub distance_m: f64,
    pub azimuth_deg: f64,
    pub elevation_deg: f64,
}

/// Scene-wide switches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneFlags {
    pub shadows: bool,
    pub reflection: bool,
    pub skybox: bool,
    pub haze: bool,
    pub fog: bool,
    /// Back-face culling (off lets a geom be seen from inside).
    pub cull_faces: bool,
}

/// The OSMesa context and the buffer it renders its default framebuffer into.
struct OsMesa {
    ctx: sys::OSMesaContext,
    buffer: Vec<u8>,
    width: i32,
    height: i32,
}

impl OsMesa {
    fn new(width: u32, height: u32) -> MjResult<OsMesa> {
        // SAFETY: plain constructor; NULL sharelist.
        let ctx = unsafe { sys::OSMesaCreateContextExt(sys::OSMESA_RGBA, 24, 8, 0, std::ptr::null_mut()) };
        if ctx.is_null() {
            return Err(MjError::Engine("OSMesaCreateContextExt failed (is libosmesa6 installed?)".into()));
        }
        let mut gl = OsMesa {
            ctx,
            buffer: vec![0u8; width as usize * height as usize * 4],
            width: width as i32,
            height: height as i32,
        };
        gl.make_current()?;
        Ok(gl)
    }

    fn make_current(&mut self) -> MjResult<()> {
        // SAFETY: ctx is live (destroyed only in Drop); the buffer outlives
        // the context's use of it (both are dropped together, context first).
        unsafe {
            if sys::OSMesaGetCurrentContext() == self.ctx {
                return Ok(());
            }
            let ok = sys::OSMesaMakeCurrent(
                self.ctx,
                self.buffer.as_mut_ptr() as *mut std::ffi::c_void,
                sys::GL_UNSIGNED_BYTE,
                self.width,
                self.height,
            );
            if ok == 0 {
                return Err(MjError::Engine("OSMesaMakeCurrent failed".into()));
            }
        }
        Ok(())
    }
}

impl Drop for OsMesa {
    fn drop(&mut self) {
        // SAFETY: ctx came from OSMesaCreateContextExt and is destroyed once.
        unsafe { sys::OSMesaDestroyContext(self.ctx) };
    }
}

/// An off-screen renderer of one model: its own `mjData` for the pose to
/// draw, a scene, a GL context. Not `Send`: see the module docs.
pub struct Offscreen {
    model: Arc<Model>,
    data: *mut sys::mjData,
    scene: Box<sys::mjvScene>,
    con: Box<sys::mjrContext>,
    cam: sys::mjvCamera,
    opt: sys::mjvOption,
    gl: OsMesa,
    viewport: sys::mjrRect,
    rgb: Vec<u8>,
    /// Geoms that did not fit in the scene since the last `take_dropped`.
    dropped: usize,
    _not_send: PhantomData<*mut ()>,
}

/// Font scale of the overlay for a frame height: MuJoCo's 100 % font is
/// about 14 pixels high, readable up to 480 lines.
fn font_scale(height: u32) -> i32 {
    (if height <= 480 {
        sys::mjtFontScale::mjFONTSCALE_100
    } else if height <= 900 {
        sys::mjtFontScale::mjFONTSCALE_150
    } else {
        sys::mjtFontScale::mjFONTSCALE_200
    }) as i32
}

impl Offscreen {
    /// A renderer of `width` x `height` pixels with room for `max_geoms`
    /// geoms (the model's plus those added per frame). The model's
    /// off-screen buffer must be at least that large.
    pub fn new(model: Arc<Model>, width: u32, height: u32, max_geoms: usize) -> MjResult<Offscreen> {
        install_handlers();
        let (ow, oh) = model.offscreen_size();
        if width == 0 || height == 0 {
            return Err(MjError::Engine(format!("frame size {width}x{height} has a zero side")));
        }
        if width > ow || height > oh {
            return Err(MjError::Engine(format!(
                "frame {width}x{height} is larger than the model's off-screen buffer {ow}x{oh} \
                 (<visual><global offwidth offheight>); use Model::with_visual"
            )));
        }
        let gl = OsMesa::new(width, height)?;
        let data = unsafe { sys::mj_makeData(model.as_ptr()) };
        if data.is_null() {
            return Err(MjError::Engine("mj_makeData returned NULL (out of memory?)".into()));
        }
        // SAFETY: each struct is plain data (numbers and pointers): all-zero
        // is a valid empty value, which the mj*_default* calls initialise.
        let mut r = Offscreen {
            model,
            data,
            scene: Box::new(unsafe { std::mem::zeroed() }),
            con: Box::new(unsafe { std::mem::zeroed() }),
            cam: unsafe { std::mem::zeroed() },
            opt: unsafe { std::mem::zeroed() },
            gl,
            viewport: sys::mjrRect { left: 0, bottom: 0, width: width as i32, height: height as i32 },
            rgb: vec![0u8; width as usize * height as usize * 3],
            dropped: 0,
            _not_send: PhantomData,
        };
        let m = r.model.as_ptr();
        // From here on Drop frees whatever was made.
        unsafe {
            sys::mjv_defaultScene(r.scene.as_mut());
            sys::mjr_defaultContext(r.con.as_mut());
            sys::mjv_defaultCamera(&mut r.cam);
            sys::mjv_defaultOption(&mut r.opt);
        }
        unsafe { sys::mjv_makeScene(m, r.scene.as_mut(), max_geoms.min(i32::MAX as usize) as i32) };
        if r.scene.maxgeom <= 0 || r.scene.geoms.is_null() {
            return Err(MjError::Engine("mjv_makeScene could not allocate the scene".into()));
        }
        {
            // The GL loader's one-time initialisation must not race.
            let _guard = MAKE_CONTEXT.lock().unwrap_or_else(|p| p.into_inner());
            r.gl.make_current()?;
            unsafe { sys::mjr_makeContext(m, r.con.as_mut(), font_scale(height)) };
        }
        unsafe { sys::mjr_setBuffer(sys::mjtFramebuffer::mjFB_OFFSCREEN as i32, r.con.as_mut()) };
        if r.con.currentBuffer != sys::mjtFramebuffer::mjFB_OFFSCREEN as i32 {
            return Err(MjError::Engine("the off-screen framebuffer is not available".into()));
        }
        let max = unsafe { sys::mjr_maxViewport(r.con.as_ref()) };
        if max.width < width as i32 || max.height < height as i32 {
            return Err(MjError::Engine(format!(
                "off-screen buffer is {}x{}, smaller than the {width}x{height} frame",
                max.width, max.height
            )));
        }
        // Our own frames carry no joint, light or camera decorations.
        r.opt.flags[sys::mjtVisFlag::mjVIS_LIGHT as usize] = 0;
        r.opt.flags[sys::mjtVisFlag::mjVIS_CAMERA as usize] = 0;
        Ok(r)
    }

    pub fn width(&self) -> u32 {
        self.viewport.width as u32
    }
    pub fn height(&self) -> u32 {
        self.viewport.height as u32
    }
    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    /// Geom groups shown (MuJoCo's `mjvOption.geomgroup`, groups 0-5).
    pub fn set_geom_group(&mut self, group: usize, visible: bool) {
        if let Some(g) = self.opt.geomgroup.get_mut(group) {
            *g = visible as u8;
        }
    }

    pub fn set_flags(&mut self, f: SceneFlags) {
        let flags = &mut self.scene.flags;
        flags[sys::mjtRndFlag::mjRND_SHADOW as usize] = f.shadows as u8;
        flags[sys::mjtRndFlag::mjRND_REFLECTION as usize] = f.reflection as u8;
        flags[sys::mjtRndFlag::mjRND_SKYBOX as usize] = f.skybox as u8;
        flags[sys::mjtRndFlag::mjRND_HAZE as usize] = f.haze as u8;
        flags[sys::mjtRndFlag::mjRND_FOG as usize] = f.fog as u8;
        flags[sys::mjtRndFlag::mjRND_CULL_FACE as usize] = f.cull_faces as u8;
    }

    /// Puts the model in pose `qpos` (nq values) and computes its
    /// kinematics: this is the state the next `update_scene` draws.
    pub fn set_qpos(&mut self, qpos: &[f64]) -> MjResult<()> {
        let nq = self.model.nq();
        if qpos.len() != nq {
            return Err(MjError::Length { what: "Offscreen::set_qpos", expected: nq, got: qpos.len() });
        }
        if let Some(i) = qpos.iter().position(|v| !v.is_finite()) {
            return Err(MjError::Engine(format!("qpos[{i}] is not finite ({})", qpos[i])));
        }
        // SAFETY: data was made for this model, so its qpos holds nq values.
        unsafe {
            std::ptr::copy_nonoverlapping(qpos.as_ptr(), (*self.data).qpos, nq);
            sys::mj_kinematics(self.model.as_ptr(), self.data);
            sys::mj_camlight(self.model.as_ptr(), self.data);
        }
        Ok(())
    }

    /// Builds the scene of the current pose from camera `cam` (clears every
    /// geom added since the last call).
    pub fn update_scene(&mut self, cam: &FreeCamera) -> MjResult<()> {
        self.cam.type_ = sys::mjtCamera::mjCAMERA_FREE as i32;
        self.cam.lookat = cam.lookat_m;
        self.cam.distance = cam.distance_m;
        self.cam.azimuth = cam.azimuth_deg;
        self.cam.elevation = cam.elevation_deg;
        // SAFETY: all pointers are owned by self and were made for this model.
        unsafe {
            sys::mjv_updateScene(
                self.model.as_ptr(),
                self.data,
                &self.opt,
                std::ptr::null(),
                &mut self.cam,
                sys::mjtCatBit::mjCAT_ALL as i32,
                self.scene.as_mut(),
            )
        };
        Ok(())
    }

    /// The camera position the current scene is seen from (after
    /// `update_scene`), world frame, m.
    pub fn camera_position_m(&self) -> [f64; 3] {
        let c = &self.scene.camera;
        let p = |i: usize| 0.5 * (c[0].pos[i] as f64 + c[1].pos[i] as f64);
        [p(0), p(1), p(2)]
    }

    /// Room left for added geoms.
    pub fn free_geoms(&self) -> usize {
        (self.scene.maxgeom - self.scene.ngeom).max(0) as usize
    }

    /// Geoms that did not fit since the last call.
    pub fn take_dropped(&mut self) -> usize {
        std::mem::take(&mut self.dropped)
    }

    fn next_geom(&mut self) -> Option<*mut sys::mjvGeom> {
        if self.scene.ngeom >= self.scene.maxgeom {
            self.dropped += 1;
            return None;
        }
        // SAFETY: ngeom < maxgeom and geoms holds maxgeom entries.
        let g = unsafe { self.scene.geoms.add(self.scene.ngeom as usize) };
        Some(g)
    }

    fn finish_geom(&mut self, g: *mut sys::mjvGeom, look: &Look) {
        let cam = self.camera_position_m();
        // SAFETY: g points into the scene's geom buffer (from next_geom).
        unsafe {
            let geom = &mut *g;
            geom.category = sys::mjtCatBit::mjCAT_DECOR as i32;
            geom.emission = look.emission;
            geom.specular = 0.0;
            geom.shininess = 0.0;
            geom.reflectance = 0.0;
            geom.transparent = (look.rgba[3] < 1.0) as u8;
            let d: f64 = (0..3).map(|i| (geom.pos[i] as f64 - cam[i]).powi(2)).sum();
            // mjr_render sorts transparent geoms by this distance.
            geom.camdist = d.sqrt() as f32;
        }
        self.scene.ngeom += 1;
    }

    /// Adds a shape at `pos_m` with rotation `mat` (row-major, body ->
    /// world; None = identity). Sizes follow MJCF (radii / half-lengths).
    /// Returns false when the scene is full (counted in `take_dropped`).
    pub fn add_geom(
        &mut self,
        shape: Shape,
        size_m: [f64; 3],
        pos_m: [f64; 3],
        mat: Option<[f64; 9]>,
        look: Look,
    ) -> bool {
        if matches!(shape, Shape::Arrow | Shape::Line) {
            return false;
        }
        let Some(g) = self.next_geom() else { return false };
        let mat = mat.unwrap_or([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
        // SAFETY: g is a slot of the geom buffer; the arrays are 3, 3, 9, 4 long.
        unsafe { sys::mjv_initGeom(g, shape.raw(), size_m.as_ptr(), pos_m.as_ptr(), mat.as_ptr(), look.rgba.as_ptr()) };
        self.finish_geom(g, &look);
        true
    }

    /// Adds a capsule, cylinder, arrow or line from `from_m` to `to_m`;
    /// `width` is a radius in m (a line's width in pixels).
    pub fn add_connector(&mut self, shape: Shape, width: f64, from_m: [f64; 3], to_m: [f64; 3], look: Look) -> bool {
        if !matches!(shape, Shape::Capsule | Shape::Cylinder | Shape::Arrow | Shape::Line) {
            return false;
        }
        let d2: f64 = (0..3).map(|i| (to_m[i] - from_m[i]).powi(2)).sum();
        if d2 < 1e-12 {
            return false;
        }
        let Some(g) = self.next_geom() else { return false };
        // SAFETY: g is a slot of the geom buffer.
        unsafe {
            sys::mjv_initGeom(g, shape.raw(), std::ptr::null(), std::ptr::null(), std::ptr::null(), look.rgba.as_ptr());
            sys::mjv_makeConnector(g, shape.raw(), width, from_m[0], from_m[1], from_m[2], to_m[0], to_m[1], to_m[2]);
        }
        self.finish_geom(g, &look);
        true
    }

    /// Renders the scene into the off-screen buffer.
    pub fn render(&mut self) -> MjResult<()> {
        self.gl.make_current()?;
        // SAFETY: the context is current and was made for this scene's model.
        unsafe { sys::mjr_render(self.viewport, self.scene.as_mut(), self.con.as_ref()) };
        Ok(())
    }

    /// Draws text in the top-left corner over what was rendered: `labels`
    /// left-aligned and `values` in a second column (lines split by '\n').
    pub fn overlay(&mut self, labels: &str, values: &str) -> MjResult<()> {
        self.gl.make_current()?;
        let a = CString::new(labels.replace('\0', " ")).expect("NULs removed");
        let b = CString::new(values.replace('\0', " ")).expect("NULs removed");
        // SAFETY: the context is current; both strings are NUL-terminated.
        unsafe {
            sys::mjr_overlay(
                sys::mjtFont::mjFONT_NORMAL as i32,
                sys::mjtGridPos::mjGRID_TOPLEFT as i32,
                self.viewport,
                a.as_ptr(),
                b.as_ptr(),
                self.con.as_ref(),
            )
        };
        Ok(())
    }

    /// Reads the frame back as RGB bytes, rows top to bottom.
    pub fn read_rgb(&mut self) -> MjResult<&[u8]> {
        self.gl.make_current()?;
        // SAFETY: rgb holds width * height * 3 bytes, what readPixels writes
        // for this viewport; no depth is requested.
        unsafe { sys::mjr_readPixels(self.rgb.as_mut_ptr(), std::ptr::null_mut(), self.viewport, self.con.as_ref()) };
        // OpenGL rows are bottom-up.
        let row = self.viewport.width as usize * 3;
        let h = self.viewport.height as usize;
        for y in 0..h / 2 {
            let (top, bottom) = self.rgb.split_at_mut((h - 1 - y) * row);
            top[y * row..(y + 1) * row].swap_with_slice(&mut bottom[..row]);
        }
        Ok(&self.rgb)
    }
}

impl Drop for Offscreen {
    fn drop(&mut self) {
        // GL objects are freed in their own context, before it is destroyed
        // (OsMesa drops after this body, as a field).
        let _ = self.gl.make_current();
        // SAFETY: each was made once above (or is still all-zero / default,
        // which the free functions accept), and is freed once.
        unsafe {
            sys::mjr_freeContext(self.con.as_mut());
            sys::mjv_freeScene(self.scene.as_mut());
            sys::mj_deleteData(self.data);
        }
    }
}

impl std::fmt::Debug for Offscreen {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Offscreen({}x{}, maxgeom {})", self.width(), self.height(), self.scene.maxgeom)
    }
}
