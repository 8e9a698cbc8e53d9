//! `blimpsim info`: what MuJoCo is linked and what a model contains.

use crate::mujoco::{Model, ObjType};
use serde::Serialize;

#[derive(Debug, Serialize)]
pub struct ModelSummary {
    pub mujoco_version: String,
    pub model: String,
    pub bodies: Vec<String>,
    pub joints: Vec<String>,
    pub actuators: Vec<String>,
    pub sites: usize,
    pub nq: usize,
    pub nv: usize,
    pub total_mass_kg: f64,
    pub timestep_s: f64,
}

pub fn summarize(model: &Model) -> ModelSummary {
    ModelSummary {
        mujoco_version: crate::mujoco::version_string(),
        model: model.source().display().to_string(),
        bodies: model.names(ObjType::Body),
        joints: model.names(ObjType::Joint),
        actuators: model.names(ObjType::Actuator),
        sites: model.nsite(),
        nq: model.nq(),
        nv: model.nv(),
        total_mass_kg: model.total_mass_kg(),
        timestep_s: model.timestep_s(),
    }
}

impl std::fmt::Display for ModelSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let list = |v: &[String]| if v.is_empty() { "-".to_string() } else { v.join(", ") };
        writeln!(f, "MuJoCo      {}", self.mujoco_version)?;
        writeln!(f, "model       {}", self.model)?;
        writeln!(f, "bodies      {} ({})", self.bodies.len(), list(&self.bodies))?;
        writeln!(f, "joints      {} ({})", self.joints.len(), list(&self.joints))?;
        writeln!(f, "actuators   {} ({})", self.actuators.len(), list(&self.actuators))?;
        writeln!(f, "sites       {}", self.sites)?;
        writeln!(f, "nq / nv     {} / {}", self.nq, self.nv)?;
        writeln!(f, "total mass  {:.3} kg", self.total_mass_kg)?;
        write!(f, "timestep    {} s", self.timestep_s)
    }
}

/// The BLAS library libtorch runs on, found without loading libtorch:
/// Debian's libtorch links `libblas.so.3`, which the dynamic linker finds
/// in `LD_LIBRARY_PATH` or the system directories and which the
/// alternatives system points at the reference BLAS or OpenBLAS (6-7x
/// faster for the paper's networks). Returns the resolved path, or None.
pub fn blas_library() -> Option<String> {
    let multiarch = format!("{}-linux-gnu", std::env::consts::ARCH);
    let mut dirs: Vec<std::path::PathBuf> =
        std::env::var_os("LD_LIBRARY_PATH").map(|p| std::env::split_paths(&p).collect()).unwrap_or_default();
    for d in ["/usr/lib", "/lib"] {
        dirs.push(std::path::Path::new(d).join(&multiarch));
    }
    dirs.extend(["/usr/lib64", "/usr/lib"].map(std::path::PathBuf::from));
    dirs.iter()
        .map(|d| d.join("libblas.so.3"))
        .find(|p| p.exists())
        .map(|p| std::fs::canonicalize(&p).unwrap_or(p).display().to_string())
}

/// A short name for a BLAS path: "OpenBLAS (pthread)", "reference BLAS", ...
pub fn describe_blas(path: &str) -> String {
    if path.contains("openblas") {
        if path.contains("pthread") {
            "OpenBLAS (pthread)".into()
        } else if path.contains("openmp") {
            "OpenBLAS (OpenMP)".into()
        } else {
            "OpenBLAS".into()
        }
    } else if path.contains("mkl") {
        "MKL".into()
    } else {
        "reference BLAS (slow: install libopenblas0-pthread)".into()
    }
}
