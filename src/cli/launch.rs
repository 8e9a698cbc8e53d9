//! Running `blimpsim-train`, the one binary that links libtorch, from
//! `blimpsim`: `train` hands it the command line, a sweep's training
//! variants and the libtorch figures of `bench` run it as a child. So no
//! other command pays libtorch's start-up.
//!
//! Where it is: `$BLIMPSIM_TRAIN` if set, else next to this executable.
//! Under `cargo run` (which builds only the binary it runs) it is first
//! built by the same cargo, with the same profile, so `cargo run --release
//! -- train ...` works on a fresh clone and never runs a stale trainer.

use anyhow::{bail, Context, Result};
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

pub const TRAIN_BIN: &str = "blimpsim-train";
/// Overrides where the training binary is.
pub const TRAIN_BIN_ENV: &str = "BLIMPSIM_TRAIN";

/// The training binary's path.
pub fn trainer() -> Result<PathBuf> {
    if let Some(p) = std::env::var_os(TRAIN_BIN_ENV) {
        let p = PathBuf::from(p);
        if !p.is_file() {
            bail!("{TRAIN_BIN_ENV}={} is not a file", p.display());
        }
        return Ok(p);
    }
    let exe = std::env::current_exe().context("locating the blimpsim executable")?;
    let dir = exe.parent().map(Path::to_path_buf).unwrap_or_default();
    let path = dir.join(TRAIN_BIN);
    if let Some(cargo) = std::env::var_os("CARGO") {
        build_with_cargo(&cargo, &dir)?;
    }
    if !path.is_file() {
        bail!(
            "training runs in {TRAIN_BIN}, which is not next to {} (build it with `cargo build --release --bin \
             {TRAIN_BIN}`: it needs the default feature `rl` and libtorch; or set {TRAIN_BIN_ENV}=PATH)",
            exe.display()
        );
    }
    Ok(path)
}

/// `cargo run` built only `blimpsim`: build the trainer into the same
/// directory (`target/<profile>`), which is a no-op when it is current.
fn build_with_cargo(cargo: &std::ffi::OsStr, exe_dir: &Path) -> Result<()> {
    let (Some(profile_dir), Some(target_dir)) = (exe_dir.file_name(), exe_dir.parent()) else { return Ok(()) };
    let profile = if profile_dir == "debug" { "dev".into() } else { profile_dir.to_string_lossy().into_owned() };
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml");
    eprintln!("building {TRAIN_BIN} (cargo build --profile {profile} --bin {TRAIN_BIN})");
    let status = Command::new(cargo)
        .args(["build", "--quiet", "--profile", &profile, "--bin", TRAIN_BIN, "--manifest-path"])
        .arg(&manifest)
        .arg("--target-dir")
        .arg(target_dir)
        .status()
        .with_context(|| format!("running {} to build {TRAIN_BIN}", Path::new(cargo).display()))?;
    if !status.success() {
        bail!("building {TRAIN_BIN} failed ({status})");
    }
    Ok(())
}

/// A command running the trainer with `args`. OpenBLAS gets one thread
/// unless the user chose: it starts its pool when libtorch loads it, and on
/// the paper's small matrices extra threads only spin (a training epoch
/// spent 40 % of its time in the kernel).
pub fn command<I: IntoIterator<Item = OsString>>(args: I) -> Result<Command> {
    let mut c = Command::new(trainer()?);
    c.args(args);
    if std::env::var_os("OPENBLAS_NUM_THREADS").is_none() {
        c.env("OPENBLAS_NUM_THREADS", "1");
    }
    // OpenMP's team size, read once per thread: see blimpsim-train's `pin_blas_threads`.
    if std::env::var_os("OMP_NUM_THREADS").is_none() {
        c.env("OMP_NUM_THREADS", "1");
    }
    Ok(c)
}

/// Replaces this process by the trainer run with `args`.
pub fn exec<I: IntoIterator<Item = OsString>>(args: I) -> Result<()> {
    use std::os::unix::process::CommandExt;
    let mut c = command(args)?;
    let err = c.exec();
    Err(err).with_context(|| format!("running {}", c.get_program().to_string_lossy()))
}
