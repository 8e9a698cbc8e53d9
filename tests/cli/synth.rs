//! `blimpsim synth` end to end.

use std::process::Command;

#[test]
fn synth_json_and_table() {
    let out = Command::new(env!("CARGO_BIN_EXE_blimpsim")).args(["synth", "--json"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("valid JSON");
    let c = v["controllers"].as_array().unwrap();
    assert_eq!(c.len(), 5);
    for x in c {
        assert!(x["achieved_norm"].as_f64().unwrap() < 1.3);
        assert!(x["closed_loop_poles"].as_array().unwrap().iter().all(|p| p[0].as_f64().unwrap() < 0.0));
    }
    assert_eq!(c[2]["pade_order"], 2);
    let out = Command::new(env!("CARGO_BIN_EXE_blimpsim")).arg("synth").output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in ["gamma_opt", "achieved_norm", "ascend", "33.34", "1.84", "0.08"] {
        assert!(text.contains(needle), "table lacks {needle}:\n{text}");
    }
    let bad = Command::new(env!("CARGO_BIN_EXE_blimpsim")).args(["synth", "--bogus"]).output().unwrap();
    assert!(!bad.status.success());
}
