//! `blimpsim info` as a user runs it.

use crate::common::blimpsim;

#[test]
fn info_reports_mujoco_2_2_2_and_the_model() {
    let out = blimpsim().args(["info", "--json"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["mujoco_version"], "2.2.2");
    assert!(v["total_mass_kg"].as_f64().unwrap() > 1.0);
    assert!(v["bodies"].as_array().unwrap().len() >= 2);
}

#[test]
fn info_on_broken_model_fails_cleanly() {
    let dir = std::env::temp_dir().join(format!("blimpsim-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let broken = dir.join("broken.xml");
    std::fs::write(&broken, "<mujoco><worldbody><body><geom size='x'/></worldbody>").unwrap();
    for path in [broken.to_str().unwrap(), "/no/such/model.xml"] {
        let out = blimpsim().args(["info", "--model", path]).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert!(stderr.contains(path), "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}

#[test]
fn version_flag() {
    let out = blimpsim().arg("--version").output().unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("blimpsim "));
}
