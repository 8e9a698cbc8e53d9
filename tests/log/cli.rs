//! `blimpsim replay` from the command line: summary, JSON, CSV, --verify
//! refused for logs that are no fly run, clear errors on bad files.

use crate::common::log::write_synthetic;
use blimpsim::log::*;
use std::path::PathBuf;
use std::process::{Command, Output};

fn tmp(name: &str) -> PathBuf {
    crate::common::tmp_in("blimpsim-log-cli", name)
}

fn replay(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_blimpsim")).arg("replay").args(args).output().unwrap()
}

fn good_log(name: &str) -> PathBuf {
    let path = tmp(name);
    write_synthetic(&path, EnvKind::Blimp, 12, Some(1500), LogOptions::default(), 0, |_| true).unwrap();
    path
}

#[test]
fn replay_prints_the_recomputed_summary() {
    let path = good_log("summary.mcap");
    let out = replay(&[path.as_os_str()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let expected = summarize(&read_log(&path).unwrap());
    assert!(text.contains(&format!("T (control steps)      {}", expected.t_steps)), "{text}");
    assert!(text.contains("logged steps           1500"), "{text}");
    assert!(text.contains(&format!("{:.4}", expected.energy.unwrap())), "{text}");
    assert!(text.contains(&format!("hits                   {}", expected.hits)), "{text}");
    assert!(text.contains("complete"), "{text}");

    let out = replay(&[path.as_os_str(), "--json".as_ref()]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["summary"]["steps"], 1500);
    assert_eq!(v["summary"]["hits"], expected.hits);
    assert_eq!(v["summary"]["energy"].as_f64(), expected.energy);
}

#[test]
fn verify_of_a_log_that_is_no_fly_run_fails_clearly() {
    // Synthetic logs carry no `fly` configuration: nothing to re-run.
    let path = good_log("verify.mcap");
    let out = replay(&[path.as_os_str(), "--verify".as_ref()]);
    assert!(!out.status.success(), "--verify must not pass silently");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not a blimpsim fly run"), "{err}");
    assert!(!err.contains("panicked"));
}

#[test]
fn bad_files_exit_nonzero_with_a_message_and_no_panic() {
    let junk = tmp("junk.mcap");
    std::fs::write(&junk, (0..4096u32).map(|i| (i.wrapping_mul(2654435761) >> 13) as u8).collect::<Vec<_>>()).unwrap();
    let empty = tmp("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    let text = tmp("readme.mcap");
    std::fs::write(&text, "not a log\n").unwrap();
    let missing = tmp("missing.mcap");
    for (file, needle) in
        [(&junk, "not an MCAP file"), (&empty, "empty"), (&text, "not an MCAP file"), (&missing, "missing.mcap")]
    {
        let out = replay(&[file.as_os_str()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{}: {err}", file.display());
        assert!(err.contains(needle), "{}: {err}", file.display());
        assert!(!err.contains("panicked"), "{err}");
    }
    // An unwritable CSV path names the path.
    let path = good_log("csv.mcap");
    let csv = tmp("no-such-dir/out.csv");
    let out = replay(&[path.as_os_str(), "--csv".as_ref(), csv.as_os_str()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no-such-dir"));
}
