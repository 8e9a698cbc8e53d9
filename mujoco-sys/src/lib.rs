//! Raw bindings to MuJoCo 2.2.2 as packaged by Debian bookworm, plus the
//! few OSMesa entry points used for off-screen rendering.
//!
//! Everything here is `unsafe`; the safe API lives in `blimpsim::mujoco`.
#![allow(non_upper_case_globals, non_camel_case_types, non_snake_case, dead_code)]
#![allow(clippy::all)]

include!(concat!(env!("OUT_DIR"), "/bindings.rs"));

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
