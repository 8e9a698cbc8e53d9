//! `blimpsim sweep`: b_score tables, shard + merge against one run, resume
//! after a kill, training cache, and bad config / results files.
//!
//! The sweeps here are tiny (random-waypoint blimp episodes of 2400 steps,
//! a few trials) so the whole file runs in seconds.

use crate::common::blimpsim;
use blimpsim::eval::sweep::config::{Shard, Sweep};
use blimpsim::eval::sweep::results::{self, TrialRow};
use blimpsim::eval::sweep::training::{ensure_policies, TrainingSpec};
use blimpsim::eval::sweep::{self, table, SweepError, SweepOptions};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

fn tmp(name: &str) -> PathBuf {
    crate::common::fresh_dir("blimpsim-eval-sweep", name)
}

fn no_trainer(_: &TrainingSpec, _: &Path) -> Result<(), String> {
    panic!("this sweep trains nothing")
}

fn quiet(_: &str) {}

fn opts<'a>(out: &Path, jobs: usize, shard: Option<Shard>) -> SweepOptions<'a> {
    SweepOptions {
        out: out.to_path_buf(),
        jobs,
        shard,
        log_dir: None,
        policy_cache: None,
        train_only: false,
        progress: false,
        trainer: &no_trainer,
        note: &quiet,
    }
}

/// Two base controllers x two winds x `trials`, short random-waypoint flights.
fn small_sweep_text(trials: usize) -> String {
    format!(
        r#"
name = "small"
protocol = "paper"
trajectory = "random"
trials = {trials}
base_seed = 7
wind_mps = [0, 0.5]

[[controllers]]
name = "H-infinity"
kind = "hinf"

[[controllers]]
name = "PID"
kind = "pid"
"#
    )
}

fn write_config(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("sweep.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn row(controller: &str, trial: usize, success: bool, t: u64, l: f64, e: f64) -> TrialRow {
    TrialRow {
        plant: "physical".into(),
        controller: controller.into(),
        q: 1.0,
        wind_mps: 0.0,
        wind_vector_mps: [0.0; 3],
        buoyancy: 1.0,
        trial,
        seed: 0,
        success,
        fail_reason: if success { String::new() } else { "timeout, with a comma".into() },
        t_steps: t,
        l_m: Some(l),
        e: Some(e),
        mean_ground_speed_mps: 1.0,
    }
}

#[test]
fn b_score_matches_a_hand_computed_table() {
    let text = r#"
protocol = "strict"
trials = 2
[[controllers]]
name = "A"
kind = "hinf"
[[controllers]]
name = "B"
kind = "pid"
[[controllers]]
name = "C"
kind = "pid"
q = [0.5]
"#;
    let sweep = Sweep::parse(text, Path::new("."), None).unwrap();
    let mut c = row("C", 0, false, 0, 0.0, 0.0);
    c.q = 0.5;
    let mut c1 = c.clone();
    c1.trial = 1;
    let rows = vec![
        row("A", 0, true, 100, 10.0, 1.0),
        row("A", 1, true, 300, 30.0, 3.0),
        row("B", 0, true, 600, 20.0, 2.0),
        row("B", 1, false, 9999, 99.0, 9.0),
        c,
        c1,
    ];
    let t = table::build(&sweep, &rows);
    assert_eq!(t.len(), 3);
    // By hand: sums over the successful trials of the compared rows,
    // sum T = 100 + 300 + 600 = 1000, sum L = 60, sum E = 6; means A (200, 20, 2), B (600, 20, 2).
    let b_a = 100.0 * (1.0 - 3.0 * 200.0 / 1000.0 - 2.0 / 6.0 - 20.0 / 60.0);
    let b_b = 100.0 * (1.0 - 3.0 * 600.0 / 1000.0 - 2.0 / 6.0 - 20.0 / 60.0);
    assert_eq!((t[0].controller.as_str(), t[0].trials, t[0].fails), ("A", 2, 0));
    assert!((t[0].b_score.unwrap() - b_a).abs() < 1e-9, "{:?}", t[0]);
    assert_eq!(t[0].t_steps, Some(200.0));
    assert_eq!((t[1].controller.as_str(), t[1].trials, t[1].fails), ("B", 2, 1));
    assert!((t[1].b_score.unwrap() - b_b).abs() < 1e-9, "{:?}", t[1]);
    assert_eq!(t[1].t_steps, Some(600.0), "the failed trial is excluded from the means");
    assert_eq!((t[2].fails, t[2].b_score, t[2].t_steps), (2, None, None), "no success: no score");
    let csv = table::to_csv(&t);
    assert_eq!(csv.lines().next().unwrap(), table::CSV_HEADER);
    assert!(csv.lines().nth(3).unwrap().starts_with("physical,all,C,0.5,0,1,2,2,,,,"), "{csv}");

    // Turtle weights ignore L: 100 (1 - T_i / sum T - E_i / sum E).
    let turtle = Sweep::parse(&format!("env = \"turtle\"\n{text}"), Path::new("."), None).unwrap();
    let t = table::build(&turtle, &rows);
    let b_a = 100.0 * (1.0 - 200.0 / 1000.0 - 2.0 / 6.0);
    assert!((t[0].b_score.unwrap() - b_a).abs() < 1e-9, "{:?}", t[0]);

    // b_score_sums = "means": one mean per row in the sums, sum T = 200 + 600, sum E = 2 + 2.
    let means =
        Sweep::parse(&format!("env = \"turtle\"\nb_score_sums = \"means\"\n{text}"), Path::new("."), None).unwrap();
    let t = table::build(&means, &rows);
    let b_a = 100.0 * (1.0 - 200.0 / 800.0 - 2.0 / 4.0);
    let b_b = 100.0 * (1.0 - 600.0 / 800.0 - 2.0 / 4.0);
    assert!((t[0].b_score.unwrap() - b_a).abs() < 1e-9, "{:?}", t[0]);
    assert!((t[1].b_score.unwrap() - b_b).abs() < 1e-9, "{:?}", t[1]);
    assert_eq!((t[1].fails, t[2].b_score), (1, None));
}

#[test]
fn split_groups_compare_within_each_point_and_paper_numbers_sit_beside_ours() {
    let text = r#"
protocol = "paper"
paper_table = "table2"
trials = 1
wind_mps = [0, 1]
[[controllers]]
name = "H-infinity"
kind = "hinf"
[[controllers]]
name = "PID"
kind = "pid"
[[groups]]
name = "q"
wind_mps = [0]
[[groups]]
name = "map"
split = ["wind_mps"]
"#;
    let sweep = Sweep::parse(text, Path::new("."), None).unwrap();
    assert_eq!(sweep.cells().len(), 4, "the nominal cells are shared by both groups");
    let mut rows = Vec::new();
    for (i, (name, w, t)) in
        [("H-infinity", 0.0, 100), ("PID", 0.0, 300), ("H-infinity", 1.0, 1000), ("PID", 1.0, 1000)]
            .into_iter()
            .enumerate()
    {
        let mut r = row(name, 0, true, t, 10.0, 1.0);
        r.wind_mps = w;
        r.seed = i as u64;
        rows.push(r);
    }
    let t = table::build(&sweep, &rows);
    let groups: Vec<&str> = t.iter().map(|r| r.group.as_str()).collect();
    assert_eq!(
        groups,
        ["q", "q", "map wind=0", "map wind=0", "map wind=1", "map wind=1"],
        "rows of a comparison set stay together"
    );
    // At wind 1 both rows are equal: 100 (1 - 3/2 - 1/2 - 1/2).
    let at_1: Vec<f64> = t.iter().filter(|r| r.group == "map wind=1").map(|r| r.b_score.unwrap()).collect();
    assert!(at_1.iter().all(|b| (b + 150.0).abs() < 1e-9), "{at_1:?}");
    let md = table::to_markdown(&sweep, &t, 4, 4);
    let hinf = md.lines().find(|l| l.starts_with("| H-infinity | 1 | 0 | 1 |")).unwrap();
    assert!(hinf.contains("| 3456 | 37.10 | 0.5075 | 86.19 | 0 |"), "paper's Table II q = 1 row beside ours: {hinf}");
    assert!(md.contains("39.73"), "the note on the paper's PID-PPO b = 1.07 entry");
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn shards_merged_equal_one_run() {
    let dir = tmp("shards");
    let config = write_config(&dir, &small_sweep_text(2));
    let sweep = Sweep::load(&config, None).unwrap();
    let one = dir.join("one");
    let s = sweep::run(&sweep, &opts(&one, 2, None)).unwrap();
    assert_eq!((s.trials, s.ran, s.already_done), (8, 8, 0));

    // Shards through the command line, then merge.
    let mut shard_dirs = Vec::new();
    for i in 1..=3 {
        let d = dir.join(format!("shard{i}"));
        let out = blimpsim()
            .args(["sweep", config.to_str().unwrap(), "--out", d.to_str().unwrap(), "--jobs", "1", "--shard"])
            .arg(format!("{i}/3"))
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        shard_dirs.push(d);
    }
    let lens: Vec<usize> = shard_dirs
        .iter()
        .map(|d| String::from_utf8(read(&d.join("results.csv"))).unwrap().lines().count() - 1)
        .collect();
    assert_eq!(lens, [3, 3, 2], "every third trial per shard");
    let merged = dir.join("merged");
    let out = blimpsim().args(["sweep", "merge"]).args(&shard_dirs).arg("--out").arg(&merged).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let files = [
        "results.csv",
        "table.csv",
        "table.md",
        "bars_T_steps.png",
        "trajectories_top.png",
        "trajectories/H-infinity_q1_w0.csv",
        "trajectories/PID_q1_w0.5.csv",
    ];
    for f in files {
        assert!(read(&one.join(f)) == read(&merged.join(f)), "{f} differs between one run and the merge");
    }
    let text = String::from_utf8(read(&one.join("results.csv"))).unwrap();
    let rows: Vec<TrialRow> = text.lines().skip(1).map(|l| TrialRow::parse(l).unwrap()).collect();
    // Paper protocol: a horizontal mean wind drawn per trial within +-w.
    let windy: Vec<&TrialRow> = rows.iter().filter(|r| r.wind_mps == 0.5).collect();
    assert!(windy.iter().all(|r| r.wind_vector_mps[0].abs() <= 0.5 && r.wind_vector_mps[1].abs() <= 0.5));
    assert_ne!(windy[0].wind_vector_mps, windy[1].wind_vector_mps, "a new draw per trial");
    // Common random numbers: both controllers meet the same draw in a trial.
    let same: Vec<&&TrialRow> = windy.iter().filter(|r| r.trial == 0).collect();
    assert_eq!(same[0].wind_vector_mps, same[1].wind_vector_mps);
    assert!(rows.iter().all(|r| r.mean_ground_speed_mps > 0.1 && r.mean_ground_speed_mps < 5.0), "{text}");

    // Merging the same shard twice is refused.
    let err = sweep::merge(&[shard_dirs[0].clone(), shard_dirs[0].clone()], &dir.join("bad"), &quiet).unwrap_err();
    assert!(err.to_string().contains("same shard"), "{err}");
}

fn data_lines(p: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(p).unwrap_or_default();
    text.split_inclusive('\n').skip(1).filter(|l| l.ends_with('\n')).map(str::to_string).collect()
}

#[test]
fn resume_after_a_killed_sweep_loses_no_trial_and_repeats_none() {
    let dir = tmp("resume");
    let config = write_config(&dir, &small_sweep_text(5));
    let sweep = Sweep::load(&config, None).unwrap();
    let reference = dir.join("reference");
    sweep::run(&sweep, &opts(&reference, 2, None)).unwrap();

    let out = dir.join("killed");
    let mut child = blimpsim()
        .args(["sweep", config.to_str().unwrap(), "--out", out.to_str().unwrap(), "--jobs", "1"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let results = out.join("results.csv");
    let start = std::time::Instant::now();
    while data_lines(&results).len() < 3 {
        assert!(start.elapsed().as_secs() < 120, "the sweep wrote no results");
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the sweep ended before it could be killed: {status}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = data_lines(&results);
    assert!(before.len() >= 3 && before.len() < 20, "{} rows at the kill", before.len());
    // And a half-written line, as a kill in mid-write leaves.
    let mut f = std::fs::OpenOptions::new().append(true).open(&results).unwrap();
    std::io::Write::write_all(&mut f, b"PID,1,0.5,0.1").unwrap();
    drop(f);

    let notes = Mutex::new(Vec::<String>::new());
    let note = |m: &str| notes.lock().unwrap().push(m.to_string());
    let mut o = opts(&out, 2, None);
    o.note = &note;
    let s = sweep::run(&sweep, &o).unwrap();
    assert_eq!(s.already_done, before.len(), "every finished trial is kept");
    assert_eq!(s.ran, 20 - before.len(), "no finished trial is flown again");
    let notes = notes.into_inner().unwrap();
    assert!(notes.iter().any(|n| n.contains("incomplete") && n.contains("dropped")), "{notes:?}");
    let after = data_lines(&results);
    for line in &before {
        assert!(after.contains(line), "lost {line}");
    }
    assert!(read(&results) == read(&reference.join("results.csv")), "the resumed sweep equals an uninterrupted one");
    assert!(read(&out.join("table.md")) == read(&reference.join("table.md")));
}

#[test]
fn malformed_configs_name_the_key() {
    let base = small_sweep_text(2);
    let cases: Vec<(String, &str)> = vec![
        (format!("{base}\ntrails = 3\n"), "trails"),
        (base.replace("kind = \"pid\"", "kind = \"pid\"\ngain = 2"), "gain"),
        (base.replace("protocol = \"paper\"", "protocol = \"gazebo\""), "protocol"),
        (base.replace("kind = \"pid\"", "kind = \"lqr\""), "kind"),
        (base.replace("wind_mps = [0, 0.5]", "wind_mps = [0, -1]"), "wind_mps[1]"),
        (base.replace("wind_mps = [0, 0.5]", "q = [0.5, 1.5]"), "q[1]"),
        (base.replace("trials = 2", "trials = 0"), "trials"),
        (base.replace("name = \"PID\"", "name = \"H-infinity\""), "controllers[1].name"),
        (base.replace("kind = \"pid\"", "kind = \"hinf-ppo\"\npolicy = \"p\"\ntrain = \"t\""), "controllers[1]"),
        (format!("plant = \"gazeboo\"\n{base}"), "plant"),
        (format!("plant = \"gazebo\"\nmodel = \"x.xml\"\n{base}"), "plant"),
        (base.replace("kind = \"pid\"", "kind = \"pid-ppo\"\ntrain = \"nope\""), "controllers[1].train"),
        (format!("{base}\n[[groups]]\nname = \"g\"\ncontrollers = [\"LQR\"]\n"), "groups[0].controllers[0]"),
        (
            format!("{base}\n[[groups]]\nname = \"g\"\nbuoyancy = {{ from = 1.1, to = 0.9, step = 0.02 }}\n"),
            "groups[0].buoyancy",
        ),
        (format!("{base}\n[training.t]\nq = \"beta:0,2\"\n"), "beta"),
        (base.replace("protocol = \"paper\"\n", ""), "protocol"),
    ];
    for (text, key) in cases {
        let err = Sweep::parse(&text, Path::new("."), None).map(|_| ()).unwrap_err();
        assert!(matches!(err, SweepError::Config { .. }), "{err:?}");
        let msg = err.to_string();
        assert!(msg.contains(key), "the error for a bad '{key}' does not name it: {msg}");
    }
    // On the command line: exit 1, the file and the key in the message.
    let dir = tmp("bad-config");
    let config = write_config(&dir, &format!("{base}\ntrails = 3\n"));
    let out = blimpsim()
        .args(["sweep", config.to_str().unwrap(), "--out", dir.join("o").to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("sweep.toml") && err.contains("trails"), "{err}");
    assert!(!dir.join("o").exists(), "nothing is written for a bad config");
}

#[test]
fn shipped_sweeps_parse_and_expand() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps");
    let load = |f: &str| Sweep::load(&root.join(format!("{f}.toml")), None).unwrap_or_else(|e| panic!("{f}: {e}"));
    for f in ["table1-turtle", "table3-wind-training", "table4-q-dist"] {
        assert!(!load(f).trials().is_empty(), "{f}: no trials");
    }
    let s = load("robustness-map");
    assert!(!s.trials().is_empty());
    assert_eq!(s.cells().len(), 4 * 7 * 11, "4 controllers x 7 winds x 11 buoyancy levels");
    assert!(s.cells().iter().any(|c| c.buoyancy == 0.94 && c.wind_mps == 1.25));
    let s = load("table2-robustness");
    assert!(!s.trials().is_empty());
    // q block 6 rows (the base controllers at q = 1 only), wind and buoyancy blocks 6 each.
    let sizes: Vec<usize> = s.groups.iter().map(|g| g.cells.len()).collect();
    assert_eq!(sizes, [6, 6, 6, 6, 6]);
    assert_eq!(s.trials, 9);
}

#[test]
fn malformed_results_files_name_the_line() {
    let dir = tmp("bad-results");
    let config = write_config(&dir, &small_sweep_text(1));
    let sweep = Sweep::load(&config, None).unwrap();
    let out = dir.join("o");
    sweep::run(&sweep, &opts(&out, 2, None)).unwrap();
    let results = out.join("results.csv");
    let good = std::fs::read_to_string(&results).unwrap();
    let lines: Vec<&str> = good.lines().collect();
    let corrupt = |edit: &dyn Fn(&mut Vec<String>)| {
        let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
        edit(&mut l);
        std::fs::write(&results, l.join("\n") + "\n").unwrap();
        sweep::run(&sweep, &opts(&out, 1, None)).map(|_| ()).unwrap_err().to_string()
    };
    // Counted from the end: a fail_reason before it may hold quoted commas.
    let header: Vec<&str> = lines[0].split(',').collect();
    let t_from_end = header.len() - header.iter().position(|h| *h == "T_steps").expect("T_steps column");
    let e = corrupt(&|l| {
        let mut cells: Vec<String> = l[2].rsplitn(t_from_end + 1, ',').map(str::to_string).collect();
        cells[t_from_end - 1] = "24x0".into();
        cells.reverse();
        l[2] = cells.join(",");
    });
    assert!(e.contains("results.csv line 3") && e.contains("T_steps"), "{e}");
    let e = corrupt(&|l| l[0] = l[0].replace("seed", "sead"));
    assert!(e.contains("line 1") && e.contains("header"), "{e}");
    let e = corrupt(&|l| l[1] = l[1].replacen("H-infinity", "LQR", 1));
    assert!(e.contains("line 2") && e.contains("not part of this sweep"), "{e}");
    let e = corrupt(&|l| {
        let dup = l[1].clone();
        l.push(dup)
    });
    assert!(e.contains("line 6") && e.contains("repeats the trial of line 2"), "{e}");
    let e = corrupt(&|l| l[4] = l[4].replacen(",true,", ",yes,", 1).replacen(",false,", ",yes,", 1));
    assert!(e.contains("line 5") && e.contains("success"), "{e}");
    // A results directory of another sweep is refused, not mixed.
    std::fs::write(&results, good).unwrap();
    let other = Sweep::parse(&small_sweep_text(1).replace("base_seed = 7", "base_seed = 8"), &dir, None).unwrap();
    let e = sweep::run(&other, &opts(&out, 1, None)).unwrap_err().to_string();
    assert!(e.contains("different sweep"), "{e}");
}

#[test]
fn training_variants_are_cached_by_hash_and_the_missing_trainer_is_named() {
    let dir = tmp("training");
    let text = format!(
        "{}\n[[controllers]]\nname = \"H-infinity-PPO\"\nkind = \"hinf-ppo\"\ntrain = \"u01\"\n\n[training.u01]\nq = \"uniform:0,1\"\n",
        small_sweep_text(1)
    );
    let sweep = Sweep::parse(&text, &dir, None).unwrap();
    let specs: Vec<TrainingSpec> = sweep::training_specs(&sweep).into_iter().map(|(_, s)| s).collect();
    assert_eq!(specs.len(), 1);
    let calls = AtomicUsize::new(0);
    let fake = |spec: &TrainingSpec, out: &Path| -> Result<(), String> {
        calls.fetch_add(1, Ordering::SeqCst);
        std::fs::write(out.join("policy.txt"), spec.q.to_string()).map_err(|e| e.to_string())
    };
    let cache = dir.join("policies");
    let a = ensure_policies(&specs, &cache, &fake, |_, _| {}).unwrap();
    let b = ensure_policies(&specs, &cache, &fake, |_, _| {}).unwrap();
    assert_eq!(calls.load(Ordering::SeqCst), 1, "the second call reuses the cached policy");
    assert_eq!(a, b);
    assert_eq!(a[0], cache.join(specs[0].hash()));
    assert_eq!(std::fs::read_to_string(a[0].join("policy.txt")).unwrap(), "uniform:0,1");
    assert!(a[0].join("sweep-spec.json").exists());
    // The hash follows the content, not the variant's name.
    let mut renamed = specs[0].clone();
    renamed.variant = "other-name".into();
    assert_eq!(renamed.hash(), specs[0].hash());
    let mut changed = specs[0].clone();
    changed.wind = true;
    assert_ne!(changed.hash(), specs[0].hash());
    // A failing trainer leaves nothing that looks like a policy.
    let failing = |_: &TrainingSpec, _: &Path| -> Result<(), String> { Err("diverged".into()) };
    let err = ensure_policies(&[changed.clone()], &cache, &failing, |_, _| {}).unwrap_err().to_string();
    assert!(err.contains("u01") && err.contains("diverged"), "{err}");
    assert_eq!(std::fs::read_dir(&cache).unwrap().count(), 1, "no partial directory left");

    // With the real seam: a PPO override the trainer does not know is a
    // clear error naming the variant and the key, before any trial.
    #[cfg(feature = "rl")]
    {
        let bad = Sweep::parse(
            &text.replace("q = \"uniform:0,1\"\n", "q = \"uniform:0,1\"\nppo = { no_such_knob = 1 }\n"),
            &dir,
            None,
        )
        .unwrap();
        let out = dir.join("o");
        let mut o = opts(&out, 1, None);
        o.trainer = &sweep::training::train_policy;
        let err = sweep::run(&bad, &o).unwrap_err().to_string();
        assert!(err.contains("u01") && err.contains("no_such_knob"), "{err}");
        assert!(!out.join("results.csv").exists(), "no trial flew");
    }
    // A (fake) trained policy that is not a policy: the flight names it.
    let mut o = opts(&dir.join("o2"), 1, None);
    o.trainer = &fake;
    let err = sweep::run(&sweep, &o).unwrap_err().to_string();
    assert!(err.contains("PPO policy"), "{err}");
}

#[test]
fn results_rows_round_trip_byte_for_byte() {
    let mut r = row("q=U(0,0.4) \"x\"", 3, false, 12, 0.1 + 0.2, 1.0 / 3.0);
    r.wind_vector_mps = [-0.25, 1e-17, 0.0];
    let line = r.to_line();
    let back = TrialRow::parse(line.trim_end()).unwrap();
    assert_eq!(back, r);
    assert_eq!(back.to_line(), line);
    let dir = tmp("roundtrip");
    let p = dir.join("results.csv");
    results::write_all(&p, &[r.clone(), back]).unwrap();
    let read = results::read(&p).unwrap();
    assert_eq!(read.rows.len(), 2);
    assert_eq!(read.truncated_line, None);

    // A failure that measured nothing: L and E are empty cells, read back
    // as no value; a success with an empty cell is refused.
    let none = TrialRow { l_m: None, e: None, t_steps: 0, ..r.clone() };
    let line = none.to_line();
    assert!(line.ends_with(",0,,,1\n"), "{line}");
    assert_eq!(TrialRow::parse(line.trim_end()).unwrap(), none);
    let bad = TrialRow { success: true, ..none }.to_line();
    let e = TrialRow::parse(bad.trim_end()).unwrap_err();
    assert!(e.contains("L_m and E"), "{e}");
}

#[test]
fn log_dir_writes_a_run_log_per_trial_without_changing_results() {
    let dir = tmp("logdir");
    let text = small_sweep_text(1).replace("wind_mps = [0, 0.5]", "wind_mps = [0.5]");
    let sweep = Sweep::parse(&text, &dir, None).unwrap();
    let plain = dir.join("plain");
    sweep::run(&sweep, &opts(&plain, 2, None)).unwrap();
    let logged = dir.join("logged");
    let mut o = opts(&logged, 2, None);
    o.log_dir = Some(dir.join("logs"));
    sweep::run(&sweep, &o).unwrap();
    assert!(read(&plain.join("results.csv")) == read(&logged.join("results.csv")), "logging changes no result");
    for name in ["H-infinity_q1_w0.5_b1_t0.mcap", "PID_q1_w0.5_b1_t0.mcap"] {
        let log = blimpsim::log::read_log(dir.join("logs").join(name)).unwrap();
        assert_eq!(log.steps.len(), 2400, "{name}: one record per control step");
    }
}

/// The real trainer seam carries a variant's training conditions and PPO
/// overrides into the trained policy's config (a tiny run: one short epoch).
#[cfg(feature = "rl")]
#[test]
fn training_variants_reach_the_trainer_with_wind_and_overrides() {
    let dir = tmp("train-seam");
    let spec = TrainingSpec::new(
        blimpsim::eval::controllers::EnvKind::Blimp,
        blimpsim::eval::controllers::ControllerKind::HinfPpo,
        "windy",
        &toml::from_str::<sweep::training::TrainingVariant>(
            "q = \"const:0.5\"\nwind = true\ntotal_steps = 448\nppo = { epoch_steps = 64, update_epochs = 1 }\n",
        )
        .unwrap(),
    );
    let out = dir.join("policy");
    std::fs::create_dir_all(&out).unwrap();
    sweep::training::train_policy(&spec, &out).unwrap();
    let config = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(config.contains("randomize_conditions = \"wind\""), "{config}");
    assert!(config.contains("epoch_steps = 64") && config.contains("update_epochs = 1"), "{config}");
    assert!(config.contains("preset = \"default\"") && config.contains("episode_mode = \"cyclic\""), "{config}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("training.json")).unwrap()).unwrap();
    assert_eq!(json["steps_total"], 448);
    assert!(out.join("policy.pt").exists());
}

/// `--controllers` splits on commas outside parentheses: Table IV's labels
/// carry their distribution's parameters ("q=U(0,1)").
#[test]
fn controller_filter_keeps_commas_inside_parentheses() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/table4-q-dist.toml");
    let out = tmp("filter-dry");
    let run = |names: &str| {
        blimpsim()
            .args(["sweep", file, "--out", out.to_str().unwrap(), "--dry-run", "--controllers", names])
            .output()
            .unwrap()
    };
    let ok = run("q=U(0,1), q=U(0,0.4)");
    let text = String::from_utf8_lossy(&ok.stdout);
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    assert!(text.contains("2 controllers") && text.contains("'q=U(0,1)'") && text.contains("'q=U(0,0.4)'"), "{text}");
    let bad = run("q=U(0,1");
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unbalanced '('"));
    assert!(!out.join("results.csv").exists() && !out.join("policies").exists(), "a dry run writes nothing");
}

/// A trial that cannot load its policy names the file and what is wrong
/// with it (the sweep once kept only "loading the PPO policy X").
#[test]
fn a_bad_policy_file_is_named_with_its_cause() {
    let dir = tmp("badpolicy");
    let junk = dir.join("junk.pt");
    std::fs::write(&junk, b"not a policy").unwrap();
    let text = format!(
        "{}\n[[controllers]]\nname = \"H-infinity-PPO\"\nkind = \"hinf-ppo\"\nq = [0.5]\npolicy = \"{}\"\n",
        small_sweep_text(1),
        junk.display()
    );
    let cfg = write_config(&dir, &text);
    let sweep = Sweep::load(&cfg, None).unwrap();
    let e = sweep::run(&sweep, &opts(&dir.join("out"), 1, None)).unwrap_err().to_string();
    assert!(e.contains("junk.pt") && e.contains("not a readable policy file"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
