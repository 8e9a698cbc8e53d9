//! The two binaries: `blimpsim` links no libtorch (only `blimpsim-train`
//! does), and `blimpsim train` runs `blimpsim-train` with its command line,
//! or says how to build it when it is missing.

use std::path::Path;
use std::process::Command;

/// The shared libraries an executable needs (its DT_NEEDED entries, via
/// `readelf`), or None where binutils is missing.
fn needed(exe: &Path) -> Option<Vec<String>> {
    let out = Command::new("readelf").arg("-d").arg(exe).output().ok()?;
    assert!(out.status.success(), "readelf -d {}", exe.display());
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    Some(
        text.lines()
            .filter(|l| l.contains("(NEEDED)"))
            .filter_map(|l| l.split('[').nth(1).map(|s| s.trim_end_matches(']').to_string()))
            .collect(),
    )
}

fn links_libtorch(libs: &[String]) -> bool {
    libs.iter().any(|l| l.starts_with("libtorch") || l.starts_with("libc10"))
}

#[test]
fn blimpsim_links_no_libtorch() {
    let Some(libs) = needed(Path::new(env!("CARGO_BIN_EXE_blimpsim"))) else {
        eprintln!("skipped: no readelf (binutils) to read the executable's dynamic section");
        return;
    };
    assert!(libs.iter().any(|l| l.starts_with("libmujoco")), "{libs:?}");
    assert!(!links_libtorch(&libs), "blimpsim must start without libtorch: {libs:?}");
    // Cargo names the training binary's path even in a build without `rl`,
    // where its `required-features` keep it from being built.
    #[cfg(feature = "rl")]
    {
        let libs = needed(Path::new(env!("CARGO_BIN_EXE_blimpsim-train"))).unwrap();
        assert!(links_libtorch(&libs), "blimpsim-train trains on libtorch: {libs:?}");
    }
}

/// `blimpsim train` hands its arguments to the training binary: a value
/// only the trainer checks comes back as the trainer's error, and a tiny
/// run writes a policy that `fly` then flies.
#[cfg(feature = "rl")]
#[test]
fn train_runs_the_training_binary() {
    let dir = crate::common::fresh_dir("blimpsim-cli", "train-launch");
    let out = dir.join("run");
    let args = |q: &str| {
        let mut a: Vec<String> =
            ["train", "--env", "turtle", "--base", "none", "--q-dist", q].map(String::from).to_vec();
        a.extend(["--envs", "2", "--steps-per-env", "64", "--config"].map(String::from));
        a.push(dir.join("small.toml").display().to_string());
        a.push("--out".into());
        a.push(out.display().to_string());
        a
    };
    std::fs::write(dir.join("small.toml"), "epoch_steps = 64\nupdate_epochs = 1\nminibatch_size = 32\n").unwrap();
    let bad = crate::common::blimpsim().args(args("sideways:1")).output().unwrap();
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(bad.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("--q-dist") && !stderr.contains("panicked"), "{stderr}");
    // An unknown preset is clap's usage error, naming the three.
    let odd = crate::common::blimpsim().args(args("const:0")).args(["--preset", "fancy"]).output().unwrap();
    let stderr = String::from_utf8_lossy(&odd.stderr);
    assert_eq!(odd.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("original") && stderr.contains("paper") && stderr.contains("default"), "{stderr}");
    let ok = crate::common::blimpsim().args(args("const:0")).args(["--preset", "paper"]).output().unwrap();
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&ok.stdout).unwrap();
    assert_eq!((summary["steps_total"].as_u64(), summary["preset"].as_str()), (Some(128), Some("paper")));
    // One BLAS and one OpenMP thread unless the caller chose (launch::command).
    let threads = |var: &str| std::env::var(var).unwrap_or_else(|_| "1".into());
    assert_eq!(summary["blas_threads"], threads("OPENBLAS_NUM_THREADS").as_str(), "{summary}");
    assert_eq!(summary["omp_threads"], threads("OMP_NUM_THREADS").as_str(), "{summary}");
    let fly = crate::common::blimpsim()
        .args(["fly", "--env", "turtle", "--controller", "none", "--json", "--policy"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(fly.status.success(), "{}", String::from_utf8_lossy(&fly.stderr));
}

/// Without the training binary next to it, `train` fails with a message
/// saying what to build; every other command is unaffected.
#[test]
fn a_missing_training_binary_is_a_clear_error() {
    let dir = crate::common::fresh_dir("blimpsim-cli", "lonely");
    let exe = dir.join("blimpsim");
    std::fs::copy(env!("CARGO_BIN_EXE_blimpsim"), &exe).unwrap();
    let run = |args: &[&str]| {
        // A process another test forks while the copy's write descriptor is
        // open holds it until that child execs: exec then fails with
        // ETXTBSY (26) for a moment (seen in CI), so wait it out.
        for _ in 0..100 {
            match Command::new(&exe)
                .args(args)
                .current_dir(env!("CARGO_MANIFEST_DIR"))
                .env_remove("BLIMPSIM_TRAIN")
                .env_remove("CARGO")
                .output()
            {
                Err(e) if e.raw_os_error() == Some(26) => std::thread::sleep(std::time::Duration::from_millis(20)),
                other => return other.unwrap(),
            }
        }
        panic!("{} stayed busy for 2 s", exe.display());
    };
    let out = run(&["train", "--env", "turtle", "--base", "none", "--q-dist", "const:0", "--out", "/tmp/x"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("blimpsim-train") && stderr.contains("cargo build --release --bin blimpsim-train"),
        "{stderr}"
    );
    assert!(stderr.contains(&exe.display().to_string()), "{stderr}");
    let out = run(&["fly", "--controller", "hinf-ppo", "--env", "turtle", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}
