//! `blimpsim physics-check` and `blimpsim bench` as a user runs them.

use crate::common::blimpsim;

#[test]
fn physics_check_json_has_the_documented_shape() {
    let out = blimpsim().args(["physics-check", "--json"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in ["mass_kg", "hull_length_m", "hull_diameter_m", "hull_volume_m3", "air_density", "cg_below_cb_m"] {
        assert!(v["model"][key].is_number(), "model.{key} in {}", v["model"]);
    }
    let scenarios = v["scenarios"].as_array().unwrap();
    assert!(scenarios.len() >= 9);
    for s in scenarios {
        for key in ["name", "measured", "expected", "unit", "tolerance", "pass"] {
            assert!(!s[key].is_null(), "{key} in {s}");
        }
        assert_eq!(s["pass"], true, "{s}");
    }
}

#[test]
fn physics_check_table_and_linearisation() {
    let out = blimpsim().args(["physics-check", "--linearised"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    for needle in
        ["scenario", "measured", "expected", "tolerance", "hover_drift", "wind_drift", "ascend trim", "yaw step"]
    {
        assert!(text.contains(needle), "'{needle}' missing in\n{text}");
    }
}

#[test]
fn physics_check_fails_cleanly_on_a_model_that_is_not_a_blimp() {
    let dir = std::env::temp_dir().join(format!("blimpsim-physics-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let ball = dir.join("ball.xml");
    std::fs::write(
        &ball,
        "<mujoco><worldbody><body name='hull'><freejoint/><geom size='1'/></body></worldbody></mujoco>",
    )
    .unwrap();
    let out = blimpsim().args(["physics-check", "--model", ball.to_str().unwrap()]).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("not a usable blimp"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn bench_json_reports_the_physics_figures() {
    let out = blimpsim().args(["bench", "--json", "--rounds", "1"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in ["raw_mj_step_per_s", "plugin_step_per_s", "control_step_per_s", "realtime_factor"] {
        assert!(v[key].as_f64().unwrap() > 0.0, "{key} in {v}");
    }
    let ratio = v["ratios"]["plugin_over_raw"].as_f64().unwrap();
    let expected = v["plugin_step_per_s"].as_f64().unwrap() / v["raw_mj_step_per_s"].as_f64().unwrap();
    assert!((ratio - expected).abs() < 1e-12);
    // One control step is ten physics steps plus bookkeeping, and the
    // real-time factor is control steps x 0.1 s.
    let rtf = v["realtime_factor"].as_f64().unwrap();
    assert!((rtf - 0.1 * v["control_step_per_s"].as_f64().unwrap()).abs() < 1e-9);
    // Start-up and the policy's forward pass in Rust; with `rl` the libtorch
    // figures from blimpsim-train and the speed-up (tch time / Rust time).
    assert!(v["startup_s"].as_f64().unwrap() > 0.0, "{v}");
    let rust = v["policy_forward_rust_us"].as_f64().unwrap();
    assert!(rust > 0.0, "{v}");
    if cfg!(feature = "rl") {
        let tch = v["policy_forward_tch_us"].as_f64().unwrap();
        let speedup = v["ratios"]["policy_forward_rust_speedup_over_tch"].as_f64().unwrap();
        assert!((speedup - tch / rust).abs() < 1e-9 * speedup, "{v}");
        assert!(v["ppo_update_samples_per_s"].as_f64().unwrap() > 0.0, "{v}");
    }
    let out = blimpsim().args(["bench", "--rounds", "0"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
}
