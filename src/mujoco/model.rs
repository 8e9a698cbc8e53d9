//! `Model`: an immutable compiled MJCF model.

use super::error::{install_handlers, MjError, MjResult};
use mujoco_sys as sys;
use std::ffi::{CStr, CString};
use std::os::raw::c_char;
use std::path::{Path, PathBuf};

/// Kinds of named objects that can be looked up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObjType {
    Body,
    Joint,
    Geom,
    Site,
    Actuator,
    Sensor,
    Numeric,
    Text,
}

impl ObjType {
    fn raw(self) -> sys::mjtObj {
        match self {
            ObjType::Body => sys::mjtObj::mjOBJ_BODY,
            ObjType::Joint => sys::mjtObj::mjOBJ_JOINT,
            ObjType::Geom => sys::mjtObj::mjOBJ_GEOM,
            ObjType::Site => sys::mjtObj::mjOBJ_SITE,
            ObjType::Actuator => sys::mjtObj::mjOBJ_ACTUATOR,
            ObjType::Sensor => sys::mjtObj::mjOBJ_SENSOR,
            ObjType::Numeric => sys::mjtObj::mjOBJ_NUMERIC,
            ObjType::Text => sys::mjtObj::mjOBJ_TEXT,
        }
    }
    fn label(self) -> &'static str {
        match self {
            ObjType::Body => "body",
            ObjType::Joint => "joint",
            ObjType::Geom => "geom",
            ObjType::Site => "site",
            ObjType::Actuator => "actuator",
            ObjType::Sensor => "sensor",
            ObjType::Numeric => "numeric",
            ObjType::Text => "text",
        }
    }
}

/// A compiled MuJoCo model. Read-only once built, hence `Send + Sync`.
pub struct Model {
    ptr: *mut sys::mjModel,
    source: PathBuf,
}

// SAFETY: MuJoCo never writes to an mjModel during simulation; the only
// mutators here take `&mut self`, which Rust keeps exclusive.
unsafe impl Send for Model {}
unsafe impl Sync for Model {}

const ERR_LEN: usize = 1000;

impl Model {
    /// Loads and compiles an MJCF file. The error names the file and carries
    /// MuJoCo's own message (which includes the line for XML errors).
    pub fn from_xml_path(path: impl AsRef<Path>) -> MjResult<Model> {
        install_handlers();
        let path = path.as_ref();
        let fail = |message: String| MjError::Load { path: path.to_path_buf(), message };
        if !path.is_file() {
            return Err(fail("file not found".into()));
        }
        let cpath =
            CString::new(path.to_string_lossy().as_bytes()).map_err(|_| fail("path contains a NUL byte".into()))?;
        let mut err = [0 as c_char; ERR_LEN];
        let ptr = unsafe { sys::mj_loadXML(cpath.as_ptr(), std::ptr::null(), err.as_mut_ptr(), ERR_LEN as i32) };
        Self::finish_load(ptr, &err, path.to_path_buf())
    }

    /// Compiles an MJCF document held in memory. `name` labels it in errors.
    pub fn from_xml_str(xml: &str, name: &str) -> MjResult<Model> {
        install_handlers();
        let fail = |message: String| MjError::Load { path: PathBuf::from(name), message };
        let file_name = "blimpsim_inline.xml";
        let cname = CString::new(file_name).unwrap();
        let bytes = xml.as_bytes();
        // mjVFS is ~2 MB: keep it off the stack.
        let mut vfs: Box<std::mem::MaybeUninit<sys::mjVFS>> = Box::new_uninit();
        let ptr = unsafe {
            let vfs_ptr = vfs.as_mut_ptr();
            sys::mj_defaultVFS(vfs_ptr);
            let rc = sys::mj_makeEmptyFileVFS(vfs_ptr, cname.as_ptr(), bytes.len() as i32);
            if rc != 0 {
                sys::mj_deleteVFS(vfs_ptr);
                return Err(fail(format!("cannot create in-memory file (code {rc})")));
            }
            let n = (*vfs_ptr).nfile as usize - 1;
            std::ptr::copy_nonoverlapping(bytes.as_ptr(), (*vfs_ptr).filedata[n] as *mut u8, bytes.len());
            let mut err = [0 as c_char; ERR_LEN];
            let m = sys::mj_loadXML(cname.as_ptr(), vfs_ptr, err.as_mut_ptr(), ERR_LEN as i32);
            sys::mj_deleteVFS(vfs_ptr);
            if m.is_null() {
                let msg = CStr::from_ptr(err.as_ptr()).to_string_lossy().into_owned();
                return Err(fail(nonempty(msg)));
            }
            m
        };
        Self::finish_load(ptr, &[0], PathBuf::from(name))
    }

    fn finish_load(ptr: *mut sys::mjModel, err: &[c_char], source: PathBuf) -> MjResult<Model> {
        if ptr.is_null() {
            let msg = unsafe { CStr::from_ptr(err.as_ptr()) }.to_string_lossy().into_owned();
            return Err(MjError::Load { path: source, message: nonempty(msg) });
        }
        Ok(Model { ptr, source })
    }

    /// A deep copy (mj_copyModel) with another time step: the way to change
    /// the step of a model that is already shared.
    pub fn with_timestep(&self, dt_s: f64) -> MjResult<Model> {
        install_handlers();
        let ptr = unsafe { sys::mj_copyModel(std::ptr::null_mut(), self.ptr) };
        if ptr.is_null() {
            return Err(MjError::Engine("mj_copyModel returned NULL (out of memory?)".into()));
        }
        let mut copy = Model { ptr, source: self.source.clone() };
        copy.set_timestep_s(dt_s);
        Ok(copy)
    }

    pub(crate) fn raw(&self) -> &sys::mjModel {
        unsafe { &*self.ptr }
    }
    pub(crate) fn as_ptr(&self) -> *const sys::mjModel {
        self.ptr
    }

    /// Where the model came from (file path or the in-memory label).
    pub fn source(&self) -> &Path {
        &self.source
    }

    pub fn nq(&self) -> usize {
        self.raw().nq as usize
    }
    pub fn nv(&self) -> usize {
        self.raw().nv as usize
    }
    pub fn nu(&self) -> usize {
        self.raw().nu as usize
    }
    pub fn na(&self) -> usize {
        self.raw().na as usize
    }
    pub fn nbody(&self) -> usize {
        self.raw().nbody as usize
    }
    pub fn njnt(&self) -> usize {
        self.raw().njnt as usize
    }
    pub fn ngeom(&self) -> usize {
        self.raw().ngeom as usize
    }
    pub fn nsite(&self) -> usize {
        self.raw().nsite as usize
    }
    pub fn nsensordata(&self) -> usize {
        self.raw().nsensordata as usize
    }

    /// Physics time step, seconds.
    pub fn timestep_s(&self) -> f64 {
        self.raw().opt.timestep
    }
    /// Changes the time step; only possible before the model is shared.
    pub fn set_timestep_s(&mut self, dt_s: f64) {
        unsafe { (*self.ptr).opt.timestep = dt_s };
    }
    pub fn gravity(&self) -> [f64; 3] {
        self.raw().opt.gravity
    }
    /// Air density from `<option density>`, kg/m^3.
    pub fn density(&self) -> f64 {
        self.raw().opt.density
    }
    /// `<option viscosity>`, Pa s.
    pub fn viscosity(&self) -> f64 {
        self.raw().opt.viscosity
    }
    /// `<option wind>`, m/s (world frame).
    pub fn wind(&self) -> [f64; 3] {
        self.raw().opt.wind
    }

    /// Sum of all body masses, kg.
    pub fn total_mass_kg(&self) -> f64 {
        unsafe { sys::mj_getTotalmass(self.ptr) }
    }

    /// Id of a named object, or an error naming what was missing.
    pub fn id(&self, kind: ObjType, name: &str) -> MjResult<usize> {
        self.try_id(kind, name).ok_or_else(|| MjError::UnknownName { kind: kind.label(), name: name.to_string() })
    }

    pub fn try_id(&self, kind: ObjType, name: &str) -> Option<usize> {
        let cname = CString::new(name).ok()?;
        let id = unsafe { sys::mj_name2id(self.ptr, kind.raw() as i32, cname.as_ptr()) };
        (id >= 0).then_some(id as usize)
    }

    /// Name of object `id`, or None when unnamed or out of range.
    pub fn name(&self, kind: ObjType, id: usize) -> Option<String> {
        if id >= self.count(kind) {
            return None;
        }
        let p = unsafe { sys::mj_id2name(self.ptr, kind.raw() as i32, id as i32) };
        if p.is_null() {
            None
        } else {
            Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
        }
    }

    fn count(&self, kind: ObjType) -> usize {
        let m = self.raw();
        (match kind {
            ObjType::Body => m.nbody,
            ObjType::Joint => m.njnt,
            ObjType::Geom => m.ngeom,
            ObjType::Site => m.nsite,
            ObjType::Actuator => m.nu,
            ObjType::Sensor => m.nsensor,
            ObjType::Numeric => m.nnumeric,
            ObjType::Text => m.ntext,
        }) as usize
    }

    /// Names of all objects of a kind (unnamed ones as "").
    pub fn names(&self, kind: ObjType) -> Vec<String> {
        (0..self.count(kind)).map(|i| self.name(kind, i).unwrap_or_default()).collect()
    }

    pub fn body_mass_kg(&self, body: usize) -> f64 {
        self.slice(self.raw().body_mass, self.nbody(), 1)[body]
    }
    /// Principal inertia of a body about its centre of mass, kg m^2.
    pub fn body_inertia(&self, body: usize) -> [f64; 3] {
        triple(self.slice(self.raw().body_inertia, self.nbody(), 3), body)
    }
    /// Body frame origin relative to its parent frame, m.
    pub fn body_pos(&self, body: usize) -> [f64; 3] {
        triple(self.slice(self.raw().body_pos, self.nbody(), 3), body)
    }
    /// Centre of mass in the body frame, m.
    pub fn body_ipos(&self, body: usize) -> [f64; 3] {
        triple(self.slice(self.raw().body_ipos, self.nbody(), 3), body)
    }
    pub fn body_parent(&self, body: usize) -> usize {
        self.slice(self.raw().body_parentid, self.nbody(), 1)[body] as usize
    }
    /// Site position in its body frame, m.
    pub fn site_pos(&self, site: usize) -> [f64; 3] {
        triple(self.slice(self.raw().site_pos, self.nsite(), 3), site)
    }
    pub fn site_body(&self, site: usize) -> usize {
        self.slice(self.raw().site_bodyid, self.nsite(), 1)[site] as usize
    }
    pub fn geom_size(&self, geom: usize) -> [f64; 3] {
        triple(self.slice(self.raw().geom_size, self.ngeom(), 3), geom)
    }
    pub fn jnt_qposadr(&self, joint: usize) -> usize {
        self.slice(self.raw().jnt_qposadr, self.njnt(), 1)[joint] as usize
    }
    pub fn jnt_dofadr(&self, joint: usize) -> usize {
        self.slice(self.raw().jnt_dofadr, self.njnt(), 1)[joint] as usize
    }
    /// Body a joint belongs to.
    pub fn joint_body(&self, joint: usize) -> usize {
        self.slice(self.raw().jnt_bodyid, self.njnt(), 1)[joint] as usize
    }
    pub fn joint_is_free(&self, joint: usize) -> bool {
        self.slice(self.raw().jnt_type, self.njnt(), 1)[joint] == sys::mjtJoint::mjJNT_FREE as i32
    }
    pub fn geom_body(&self, geom: usize) -> usize {
        self.slice(self.raw().geom_bodyid, self.ngeom(), 1)[geom] as usize
    }
    /// The joint an actuator drives, when its transmission is a joint.
    pub fn actuator_joint(&self, act: usize) -> Option<usize> {
        let kind = self.slice(self.raw().actuator_trntype, self.nu(), 1)[act];
        let id = self.slice(self.raw().actuator_trnid, self.nu(), 2)[2 * act];
        (kind == sys::mjtTrn::mjTRN_JOINT as i32 && id >= 0).then_some(id as usize)
    }
    /// Control range of an actuator (only meaningful when ctrllimited).
    pub fn actuator_ctrlrange(&self, act: usize) -> [f64; 2] {
        let s = self.slice(self.raw().actuator_ctrlrange, self.nu(), 2);
        [s[2 * act], s[2 * act + 1]]
    }

    /// A `<custom><numeric>` field by name: the way the MJCF carries
    /// documented tunable coefficients next to the geometry.
    pub fn numeric(&self, name: &str) -> MjResult<&[f64]> {
        let id = self.id(ObjType::Numeric, name)?;
        let m = self.raw();
        let n = m.nnumeric as usize;
        let adr = self.slice(m.numeric_adr, n, 1)[id] as usize;
        let size = self.slice(m.numeric_size, n, 1)[id] as usize;
        let total = m.nnumericdata as usize;
        Ok(&self.slice(m.numeric_data, total, 1)[adr..adr + size])
    }

    /// A `<custom><text>` field by name (its data, without the terminating
    /// NUL): how a model file selects the plugin's terms.
    pub fn text(&self, name: &str) -> MjResult<String> {
        let id = self.id(ObjType::Text, name)?;
        let m = self.raw();
        let n = m.ntext as usize;
        let adr = self.slice(m.text_adr, n, 1)[id] as usize;
        let size = self.slice(m.text_size, n, 1)[id] as usize;
        let total = m.ntextdata as usize;
        let bytes = &self.slice(m.text_data, total, 1)[adr..adr + size];
        let end = bytes.iter().position(|&c| c == 0).unwrap_or(bytes.len());
        Ok(bytes[..end].iter().map(|&c| c as u8 as char).collect())
    }

    /// Joint damping per dof (`dof_damping`).
    pub fn dof_damping(&self) -> &[f64] {
        self.slice(self.raw().dof_damping, self.nv(), 1)
    }
    /// Dry friction per dof (`dof_frictionloss`).
    pub fn dof_frictionloss(&self) -> &[f64] {
        self.slice(self.raw().dof_frictionloss, self.nv(), 1)
    }
    /// True for MuJoCo's semi-implicit Euler integrator (`<option integrator="Euler">`).
    pub fn integrator_is_euler(&self) -> bool {
        self.raw().opt.integrator == sys::mjtIntegrator_::mjINT_EULER as i32
    }
    /// Number of equality constraints.
    pub fn neq(&self) -> usize {
        self.raw().neq as usize
    }
    /// True when contacts cannot arise: the contact flag is disabled, or no
    /// two geoms can collide (every contype & conaffinity pair is zero).
    pub fn contacts_impossible(&self) -> bool {
        let m = self.raw();
        if m.opt.disableflags & sys::mjtDisableBit_::mjDSBL_CONTACT as i32 != 0 {
            return true;
        }
        let n = self.ngeom();
        let contype = self.slice(m.geom_contype, n, 1);
        let conaffinity = self.slice(m.geom_conaffinity, n, 1);
        contype.iter().all(|&t| conaffinity.iter().all(|&a| t & a == 0))
    }

    fn slice<T>(&self, p: *const T, n: usize, width: usize) -> &[T] {
        if n * width == 0 || p.is_null() {
            return &[];
        }
        unsafe { std::slice::from_raw_parts(p, n * width) }
    }
}

fn triple(s: &[f64], i: usize) -> [f64; 3] {
    [s[3 * i], s[3 * i + 1], s[3 * i + 2]]
}

fn nonempty(msg: String) -> String {
    match msg.trim() {
        "" => "MuJoCo gave no message".to_string(),
        m => m.to_string(),
    }
}

impl Drop for Model {
    fn drop(&mut self) {
        unsafe { sys::mj_deleteModel(self.ptr) };
    }
}

impl std::fmt::Debug for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "Model({}, nbody={}, nq={}, nv={}, nu={})",
            self.source.display(),
            self.nbody(),
            self.nq(),
            self.nv(),
            self.nu()
        )
    }
}
