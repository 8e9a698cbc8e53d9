//! Raw bindings to MuJoCo 2.2.2 as packaged by Debian bookworm, plus the
//! few OSMesa entry points used for off-screen rendering.
//!
//! Everything here is `unsafe`; the safe API lives in `blimpsim::mujoco`.
#![allow(non_upper_case_globals, non_camel_case_types, non_snake_case, dead_code)]
#![allow(clippy::all)]

include!(concat!(env!("OUT_DIR"), "/bindings.rs"));

// guard.c: engine calls under a setjmp, so that `mju_error` comes back as a
// return code instead of exiting or aborting the process.
extern "C" {
    /// Installs guard.c's `mju_user_error`; errors outside a guarded call go
    /// to `fallback` (which must not return).
    pub fn blimpsim_install_error_handler(fallback: Option<unsafe extern "C" fn(msg: *const std::os::raw::c_char)>);
    /// Runs `f(m, d)`; 0, or 1 with MuJoCo's message in `msg` (NUL-terminated,
    /// at most `cap` bytes) after an engine error, which leaves `d` to be reset.
    pub fn blimpsim_guarded(
        f: Option<unsafe extern "C" fn(m: *const mjModel, d: *mut mjData)>,
        m: *const mjModel,
        d: *mut mjData,
        msg: *mut std::os::raw::c_char,
        cap: std::os::raw::c_int,
    ) -> std::os::raw::c_int;
    /// `mj_makeData(m)` under the guard: NULL with the message after an engine error.
    pub fn blimpsim_guarded_make_data(
        m: *const mjModel,
        msg: *mut std::os::raw::c_char,
        cap: std::os::raw::c_int,
    ) -> *mut mjData;
}

/// The MuJoCo version these bindings were generated for (`mj_version()`).
pub const EXPECTED_MJ_VERSION: i32 = 222;

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::size_of;

    // Reference sizes from shared/reference/facts.md §2: a mismatch means
    // the headers are not those of the 2.2.2 library we link.
    #[test]
    fn struct_sizes_match_mujoco_2_2_2() {
        assert_eq!(size_of::<mjModel>(), 3280, "mjModel");
        assert_eq!(size_of::<mjData>(), 41176, "mjData");
        assert_eq!(size_of::<mjrContext>(), 2304, "mjrContext");
        assert_eq!(size_of::<mjvScene>(), 8656, "mjvScene");
    }

    #[test]
    fn linked_library_is_2_2_2() {
        assert_eq!(unsafe { mj_version() }, EXPECTED_MJ_VERSION);
    }

    #[test]
    fn mjtnum_is_double() {
        assert_eq!(size_of::<mjtNum>(), 8);
    }
}
