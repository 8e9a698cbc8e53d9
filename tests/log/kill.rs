//! A `blimpsim fly --log` run killed with SIGKILL midway leaves a log whose
//! complete chunks replay: the recovered steps are exactly the first steps
//! of the same flight flown again, and `replay` says TRUNCATED and exits 0.

use blimpsim::eval::logged::rerun;
use blimpsim::log::replay::{self, Verification};
use blimpsim::log::summary::prefix;
use blimpsim::log::*;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn tmp(name: &str) -> PathBuf {
    crate::common::tmp_in("blimpsim-log-kill", name)
}

/// A random-waypoint flight far longer than the test waits for.
const FLIGHT_STEPS: u64 = 60_000;

/// Starts a long `fly --log`, waits until the file holds `after` complete
/// steps (read back while it is written), kills the process with SIGKILL
/// and returns the log file.
fn kill_midway(seed: u64, after: usize) -> PathBuf {
    let path = tmp(&format!("killed-{seed}.mcap"));
    let _ = std::fs::remove_file(&path);
    let steps = FLIGHT_STEPS.to_string();
    let mut child = Command::new(env!("CARGO_BIN_EXE_blimpsim"))
        .args(["fly", "--trajectory", "random", "--steps", &steps, "--wind", "0.5", "--seed", &seed.to_string()])
        .arg("--log")
        .arg(&path)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        if let Ok(log) = read_log(&path) {
            if log.steps.len() >= after {
                break;
            }
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!("fly ended ({status}) before {after} steps were on disk");
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("fly wrote fewer than {after} steps in 120 s");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    // Child::kill sends SIGKILL on Unix: no destructor, no footer.
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert!(!status.success(), "the child was killed, not finished");
    path
}

#[test]
fn a_killed_fly_run_replays_up_to_its_last_complete_chunk() {
    let path = kill_midway(7, 1000);
    let log = read_log(&path).unwrap();
    assert_eq!(log.integrity(), Integrity::Truncated, "{:?}", log.damage);
    let n = log.steps.len();
    // Those steps were read from the file before the kill.
    assert!(n >= 1000, "only {n} steps recovered");
    assert!((n as u64) < FLIGHT_STEPS, "the flight was killed midway");

    // The recovered steps are exactly the first steps of the same flight flown again.
    let again = rerun(&log.metadata).unwrap();
    assert_eq!(again.steps.len() as u64, FLIGHT_STEPS);
    let expected = prefix(&again, n);
    assert_eq!(first_difference(&log, &expected), None);
    assert_eq!(log.events, expected.events);

    // --verify on a truncated log compares it with the same prefix of the re-run.
    let rerun_fn = |m: &RunMetadata| rerun(m).map_err(Into::into);
    let report = replay::run(&path, None, true, Some(&rerun_fn)).unwrap();
    assert_eq!(
        report.verification,
        Some(Verification::Identical {
            steps: n,
            events: log.events.len(),
            prefix_of_rerun: true,
            not_checked: vec![]
        })
    );

    let s = summarize(&log);
    assert!(s.truncated);
    assert_eq!(s.steps, n as u64);

    // The CLI replays it, says it is truncated, exits 0.
    let csv = tmp("killed.csv");
    let out =
        Command::new(env!("CARGO_BIN_EXE_blimpsim")).arg("replay").arg(&path).arg("--csv").arg(&csv).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("TRUNCATED"), "{text}");
    assert!(text.contains(&format!("logged steps           {n}")), "{text}");
    assert!(text.contains(&format!("T (control steps)      {}", s.t_steps)), "{text}");
    assert_eq!(std::fs::read_to_string(&csv).unwrap().lines().count(), n + 1);
}
