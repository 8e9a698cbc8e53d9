//! Generates the MuJoCo 2.2.2 and OSMesa bindings from the system headers.
//! Everything comes from Debian packages; nothing is downloaded.
use std::env;
use std::path::PathBuf;

const MUJOCO_HEADER: &str = "/usr/include/mujoco/mujoco.h";
const OSMESA_HEADER: &str = "/usr/include/GL/osmesa.h";

fn main() {
    for header in [MUJOCO_HEADER, OSMESA_HEADER] {
        if !std::path::Path::new(header).exists() {
            panic!("{header} not found: run scripts/setup.sh (needs libmujoco-dev and libosmesa6-dev)");
        }
        println!("cargo:rerun-if-changed={header}");
    }
    println!("cargo:rerun-if-changed=wrapper.h");
    println!("cargo:rerun-if-changed=guard.c");
    // Only C frames may lie between a setjmp and its longjmp, so the guard is C.
    cc::Build::new().file("guard.c").include("/usr/include").std("c11").warnings(true).compile("blimpsim_guard");
    println!("cargo:rustc-link-lib=dylib=mujoco");
    // MuJoCo's GL loader looks up OSMesaGetProcAddress in the process, so
    // OSMesa must be linked even though libmujoco does not depend on it.
    println!("cargo:rustc-link-lib=dylib=OSMesa");

    let bindings = bindgen::Builder::default()
        .header("wrapper.h")
        .clang_arg("-I/usr/include")
        .allowlist_function("mj_.*")
        .allowlist_function("mju_.*")
        .allowlist_function("mjv_.*")
        .allowlist_function("mjr_.*")
        .allowlist_function("OSMesa.*")
        .allowlist_type("mj.*")
        .allowlist_var("mj.*")
        .allowlist_var("OSMESA_.*")
        .allowlist_var("GL_UNSIGNED_BYTE")
        .allowlist_var("GL_RGBA")
        .default_enum_style(bindgen::EnumVariation::Rust { non_exhaustive: false })
        .derive_default(false)
        .layout_tests(false)
        .generate_comments(false)
        .parse_callbacks(Box::new(bindgen::CargoCallbacks::new()))
        .generate()
        .expect("bindgen failed on the MuJoCo headers");
    let out = PathBuf::from(env::var("OUT_DIR").unwrap()).join("bindings.rs");
    bindings.write_to_file(out).expect("could not write bindings");
}
