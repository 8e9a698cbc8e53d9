//! `Data`: the simulation state of one model, owned by one thread at a time.

use super::error::{install_handlers, MjError, MjResult};
use super::model::Model;
use mujoco_sys as sys;
use std::sync::Arc;

/// MuJoCo warnings that mean the state was bad and MuJoCo reset it.
const DIVERGENCE_WARNINGS: [(sys::mjtWarning, &str); 4] = [
    (sys::mjtWarning::mjWARN_BADQPOS, "bad qpos (NaN/Inf or huge)"),
    (sys::mjtWarning::mjWARN_BADQVEL, "bad qvel (NaN/Inf or huge)"),
    (sys::mjtWarning::mjWARN_BADQACC, "bad qacc (NaN/Inf or huge)"),
    (sys::mjtWarning::mjWARN_BADCTRL, "bad ctrl (NaN/Inf or huge)"),
];

pub struct Data {
    ptr: *mut sys::mjData,
    model: Arc<Model>,
    warning_counts: [i32; 4],
}

// SAFETY: an mjData is only touched through `&mut self` (or `&self` for
// reads); it is never shared between threads without Rust's borrow rules.
unsafe impl Send for Data {}

macro_rules! view {
    ($get:ident, $get_mut:ident, $field:ident, $len:expr, $doc:literal) => {
        #[doc = $doc]
        pub fn $get(&self) -> &[f64] {
            let n = $len(self.model.as_ref());
            unsafe { raw_slice(self.raw().$field, n) }
        }
        #[doc = $doc]
        pub fn $get_mut(&mut self) -> &mut [f64] {
            let n = $len(self.model.as_ref());
            unsafe { raw_slice_mut(self.raw().$field, n) }
        }
    };
}

macro_rules! read_view {
    ($get:ident, $field:ident, $len:expr, $doc:literal) => {
        #[doc = $doc]
        pub fn $get(&self) -> &[f64] {
            let n = $len(self.model.as_ref());
            unsafe { raw_slice(self.raw().$field, n) }
        }
    };
}

unsafe fn raw_slice<'a>(p: *const f64, n: usize) -> &'a [f64] {
    if n == 0 {
        &[]
    } else {
        std::slice::from_raw_parts(p, n)
    }
}
unsafe fn raw_slice_mut<'a>(p: *mut f64, n: usize) -> &'a mut [f64] {
    if n == 0 {
        &mut []
    } else {
        std::slice::from_raw_parts_mut(p, n)
    }
}

impl Data {
    pub fn new(model: Arc<Model>) -> MjResult<Data> {
        install_handlers();
        let mut msg = [0 as std::os::raw::c_char; 1024];
        let ptr = unsafe { sys::blimpsim_guarded_make_data(model.as_ptr(), msg.as_mut_ptr(), msg.len() as i32) };
        if ptr.is_null() {
            let message = unsafe { std::ffi::CStr::from_ptr(msg.as_ptr()) }.to_string_lossy().into_owned();
            let message =
                if message.is_empty() { "mj_makeData returned NULL (out of memory?)".into() } else { message };
            return Err(MjError::Engine(format!("cannot allocate the simulation data: {message}")));
        }
        Ok(Data { ptr, model, warning_counts: [0; 4] })
    }

    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    fn raw(&self) -> &sys::mjData {
        unsafe { &*self.ptr }
    }

    /// Runs one MuJoCo engine call under guard.c's `setjmp`, then turns a
    /// divergence reset into a Rust error. An engine error (`mju_error`)
    /// comes back as [`MjError::EngineFault`]; the data is reset first, since
    /// the engine left its stack and arrays mid-computation.
    fn guarded(&mut self, f: unsafe extern "C" fn(*const sys::mjModel, *mut sys::mjData)) -> MjResult<()> {
        let mut msg = [0 as std::os::raw::c_char; 1024];
        let time_s = self.time_s();
        let failed = unsafe {
            sys::blimpsim_guarded(Some(f), self.model.as_ptr(), self.ptr, msg.as_mut_ptr(), msg.len() as i32)
        };
        if failed != 0 {
            let message = unsafe { std::ffi::CStr::from_ptr(msg.as_ptr()) }.to_string_lossy().into_owned();
            self.reset();
            let hint = super::error::engine_hint(&message);
            return Err(MjError::EngineFault { time_s, message, hint });
        }
        self.check_divergence()
    }

    /// Panics unless `body` is a body of this model. MuJoCo does not check ids,
    /// so this stands between a wrong id and an out-of-bounds access in C. A
    /// panic rather than an error: ids come from name lookups validated when
    /// the model is wrapped, so a bad one is a caller bug, like a slice index
    /// out of range (which `xpos(body)` already panics on); and the per-step
    /// calls that take ids stay infallible.
    fn check_body(&self, body: usize, what: &str) {
        let n = self.model.nbody();
        assert!(body < n, "Data::{what}: body id {body} out of range (the model has {n} bodies)");
    }

    fn check_divergence(&mut self) -> MjResult<()> {
        let mut result = Ok(());
        for (slot, (kind, label)) in DIVERGENCE_WARNINGS.iter().enumerate() {
            let stat = self.raw().warning[*kind as usize];
            if stat.number != self.warning_counts[slot] {
                self.warning_counts[slot] = stat.number;
                if result.is_ok() {
                    result = Err(MjError::Diverged {
                        time_s: self.time_s(),
                        warning: format!("{label}, dof {}", stat.lastinfo),
                    });
                }
            }
        }
        result
    }

    /// Full step (mj_step).
    pub fn step(&mut self) -> MjResult<()> {
        self.guarded(sys::mj_step)
    }
    /// First half of a step: position and velocity stages (mj_step1).
    pub fn step1(&mut self) -> MjResult<()> {
        self.guarded(sys::mj_step1)
    }
    /// Second half: actuation, acceleration, integration (mj_step2).
    pub fn step2(&mut self) -> MjResult<()> {
        self.guarded(sys::mj_step2)
    }
    pub fn forward(&mut self) -> MjResult<()> {
        self.guarded(sys::mj_forward)
    }
    /// Actuator forces into qfrc_actuator (needs step1/forward kinematics).
    pub fn fwd_actuation(&mut self) -> MjResult<()> {
        self.guarded(sys::mj_fwdActuation)
    }
    /// Smooth acceleration: fills qfrc_smooth and qacc_smooth.
    pub fn fwd_acceleration(&mut self) -> MjResult<()> {
        self.guarded(sys::mj_fwdAcceleration)
    }

    /// Resets to the model's default state (clears divergence counters).
    pub fn reset(&mut self) {
        unsafe { sys::mj_resetData(self.model.as_ptr(), self.ptr) };
        self.warning_counts = [0; 4];
    }

    pub fn time_s(&self) -> f64 {
        self.raw().time
    }
    pub fn set_time_s(&mut self, t: f64) {
        unsafe { (*self.ptr).time = t };
    }

    view!(qpos, qpos_mut, qpos, |m: &Model| m.nq(), "Generalised positions (nq).");
    view!(qvel, qvel_mut, qvel, |m: &Model| m.nv(), "Generalised velocities (nv).");
    view!(ctrl, ctrl_mut, ctrl, |m: &Model| m.nu(), "Actuator controls (nu).");
    view!(act, act_mut, act, |m: &Model| m.na(), "Actuator activations (na).");
    view!(
        qfrc_applied,
        qfrc_applied_mut,
        qfrc_applied,
        |m: &Model| m.nv(),
        "Applied generalised forces (nv). Persists between steps: overwrite every step."
    );
    view!(
        xfrc_applied,
        xfrc_applied_mut,
        xfrc_applied,
        |m: &Model| 6 * m.nbody(),
        "Applied Cartesian force/torque per body (nbody x 6, world frame, at the body CoM). Persists between steps."
    );
    read_view!(qacc, qacc, |m: &Model| m.nv(), "Accelerations (nv).");
    read_view!(qfrc_smooth, qfrc_smooth, |m: &Model| m.nv(), "Net smooth force (nv), after fwd_acceleration.");
    read_view!(qfrc_bias, qfrc_bias, |m: &Model| m.nv(), "Coriolis/centrifugal/gravity force (nv).");
    read_view!(qfrc_passive, qfrc_passive, |m: &Model| m.nv(), "Passive force (nv), including MuJoCo's fluid forces.");
    read_view!(qfrc_actuator, qfrc_actuator, |m: &Model| m.nv(), "Actuator force (nv).");
    read_view!(
        qacc_smooth,
        qacc_smooth,
        |m: &Model| m.nv(),
        "Unconstrained acceleration (nv), after fwd_acceleration."
    );
    read_view!(
        cvel_all,
        cvel,
        |m: &Model| 6 * m.nbody(),
        "Body spatial velocities (nbody x 6, [angular; linear], world orientation, linear part at the subtree CoM of the body's root)."
    );
    read_view!(
        subtree_com_all,
        subtree_com,
        |m: &Model| 3 * m.nbody(),
        "Subtree centres of mass (nbody x 3), world frame."
    );
    read_view!(xaxis_all, xaxis, |m: &Model| 3 * m.njnt(), "Joint axes (njnt x 3), world frame.");
    read_view!(xanchor_all, xanchor, |m: &Model| 3 * m.njnt(), "Joint anchor points (njnt x 3), world frame.");
    read_view!(sensordata, sensordata, |m: &Model| m.nsensordata(), "Sensor readings.");
    read_view!(xpos_all, xpos, |m: &Model| 3 * m.nbody(), "Body frame positions (nbody x 3).");
    read_view!(xquat_all, xquat, |m: &Model| 4 * m.nbody(), "Body orientations (nbody x 4, w x y z).");
    read_view!(xmat_all, xmat, |m: &Model| 9 * m.nbody(), "Body rotation matrices (nbody x 9, row-major).");
    read_view!(xipos_all, xipos, |m: &Model| 3 * m.nbody(), "Body CoM positions (nbody x 3).");
    read_view!(site_xpos_all, site_xpos, |m: &Model| 3 * m.nsite(), "Site positions (nsite x 3).");
    read_view!(site_xmat_all, site_xmat, |m: &Model| 9 * m.nsite(), "Site rotation matrices (nsite x 9).");

    /// Number of active constraint rows after the last position stage.
    pub fn nefc(&self) -> usize {
        self.raw().nefc as usize
    }

    pub fn xpos(&self, body: usize) -> [f64; 3] {
        let s = &self.xpos_all()[3 * body..3 * body + 3];
        [s[0], s[1], s[2]]
    }
    pub fn xipos(&self, body: usize) -> [f64; 3] {
        let s = &self.xipos_all()[3 * body..3 * body + 3];
        [s[0], s[1], s[2]]
    }
    pub fn xquat(&self, body: usize) -> [f64; 4] {
        let s = &self.xquat_all()[4 * body..4 * body + 4];
        [s[0], s[1], s[2], s[3]]
    }
    /// Body rotation matrix (body -> world), row-major.
    pub fn xmat(&self, body: usize) -> nalgebra::Matrix3<f64> {
        nalgebra::Matrix3::from_row_slice(&self.xmat_all()[9 * body..9 * body + 9])
    }
    pub fn site_xpos(&self, site: usize) -> [f64; 3] {
        let s = &self.site_xpos_all()[3 * site..3 * site + 3];
        [s[0], s[1], s[2]]
    }
    /// Site rotation matrix (site -> world).
    pub fn site_xmat(&self, site: usize) -> nalgebra::Matrix3<f64> {
        nalgebra::Matrix3::from_row_slice(&self.site_xmat_all()[9 * site..9 * site + 9])
    }

    /// Dense joint-space inertia matrix (nv x nv, row-major), from the
    /// current qM (needs step1/forward).
    pub fn full_mass_matrix(&self) -> Vec<f64> {
        let nv = self.model.nv();
        let mut dst = vec![0.0; nv * nv];
        unsafe { sys::mj_fullM(self.model.as_ptr(), dst.as_mut_ptr(), self.raw().qM) };
        dst
    }

    /// Solves M x = y for `n` right-hand sides stacked in `y` (n x nv), with
    /// the factorisation of the current joint-space inertia (mj_solveM;
    /// needs step1/forward).
    pub fn solve_mass(&mut self, x: &mut [f64], y: &[f64], n: usize) -> MjResult<()> {
        let nv = self.model.nv();
        for (what, len) in [("solve_mass x", x.len()), ("solve_mass y", y.len())] {
            if len != n * nv {
                return Err(MjError::Length { what, expected: n * nv, got: len });
            }
        }
        if n == 0 {
            return Ok(());
        }
        unsafe { sys::mj_solveM(self.model.as_ptr(), self.ptr, x.as_mut_ptr(), y.as_ptr(), n as i32) };
        Ok(())
    }

    /// Like [`Data::full_mass_matrix`], into a caller's buffer (nv x nv), so
    /// per-step code does not allocate.
    pub fn full_mass_matrix_into(&self, dst: &mut [f64]) -> MjResult<()> {
        let nv = self.model.nv();
        if dst.len() != nv * nv {
            return Err(MjError::Length { what: "full_mass_matrix_into", expected: nv * nv, got: dst.len() });
        }
        unsafe { sys::mj_fullM(self.model.as_ptr(), dst.as_mut_ptr(), self.raw().qM) };
        Ok(())
    }

    /// World-frame translational and rotational Jacobians (3 x nv each,
    /// row-major) of a point attached to `body`.
    pub fn jacobian(&self, point_world: [f64; 3], body: usize) -> (Vec<f64>, Vec<f64>) {
        self.check_body(body, "jacobian");
        let nv = self.model.nv();
        let mut jacp = vec![0.0; 3 * nv];
        let mut jacr = vec![0.0; 3 * nv];
        unsafe {
            sys::mj_jac(
                self.model.as_ptr(),
                self.ptr,
                jacp.as_mut_ptr(),
                jacr.as_mut_ptr(),
                point_world.as_ptr(),
                body as i32,
            )
        };
        (jacp, jacr)
    }

    /// 6-D velocity [angular; linear] of a body's frame; in the body's own
    /// frame when `local`, else in the world frame.
    pub fn body_velocity(&self, body: usize, local: bool) -> [f64; 6] {
        self.check_body(body, "body_velocity");
        let mut res = [0.0; 6];
        unsafe {
            sys::mj_objectVelocity(
                self.model.as_ptr(),
                self.ptr,
                sys::mjtObj::mjOBJ_BODY as i32,
                body as i32,
                res.as_mut_ptr(),
                local as i32,
            )
        };
        res
    }

    /// Adds a world-frame force and torque acting at `point_world` on `body`
    /// into qfrc_applied (needs current kinematics).
    pub fn apply_force_at(&mut self, force_n: [f64; 3], torque_nm: [f64; 3], point_world: [f64; 3], body: usize) {
        self.check_body(body, "apply_force_at");
        let target = self.raw().qfrc_applied;
        unsafe {
            sys::mj_applyFT(
                self.model.as_ptr(),
                self.ptr,
                force_n.as_ptr(),
                torque_nm.as_ptr(),
                point_world.as_ptr(),
                body as i32,
                target,
            )
        };
    }
}

impl Drop for Data {
    fn drop(&mut self) {
        unsafe { sys::mj_deleteData(self.ptr) };
    }
}

impl Clone for Data {
    fn clone(&self) -> Data {
        let ptr = unsafe { sys::mj_copyData(std::ptr::null_mut(), self.model.as_ptr(), self.ptr) };
        assert!(!ptr.is_null(), "mj_copyData failed");
        Data { ptr, model: Arc::clone(&self.model), warning_counts: self.warning_counts }
    }
}
