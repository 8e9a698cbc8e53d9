//! Which BLAS libtorch calls: Debian's libtorch links `libblas.so.3`, which
//! the alternatives system points at the reference BLAS or OpenBLAS (6-7x
//! faster for the paper's networks). We run a matmul, then read which BLAS
//! library this process has mapped.

use tch::{Kind, Tensor};

/// The path of the BLAS library mapped into this process after a matmul
/// (resolved through symlinks), or None if none is found.
pub fn live_blas() -> Option<String> {
    let a = Tensor::ones(&[64, 64], (Kind::Float, tch::Device::Cpu));
    let _ = a.matmul(&a).sum(Kind::Float).double_value(&[]);
    let maps = std::fs::read_to_string("/proc/self/maps").ok()?;
    let mut found: Option<String> = None;
    for line in maps.lines() {
        let Some(path) = line.split_whitespace().nth(5) else { continue };
        let name = path.rsplit('/').next().unwrap_or("");
        if name.starts_with("libopenblas") || name.starts_with("libblas") || name.starts_with("libmkl") {
            let real =
                std::fs::canonicalize(path).map(|p| p.display().to_string()).unwrap_or_else(|_| path.to_string());
            // OpenBLAS beats a generic libblas entry (both may be mapped).
            if found.is_none() || real.contains("openblas") {
                found = Some(real);
            }
        }
    }
    found
}

/// A short name for a BLAS path (see [`crate::info::describe_blas`]).
pub fn describe(path: &str) -> String {
    crate::info::describe_blas(path)
}
