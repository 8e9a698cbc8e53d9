//! `blimpsim sweep`: scripted robustness sweeps and the paper's tables.
//!
//! A sweep file (TOML, [`config`]) names controllers, q values, wind
//! speeds, buoyancy levels, a wind protocol, trials and a base seed. Its
//! trials run on worker threads; each finished trial is appended to
//! `DIR/results.csv` at once, so a killed sweep resumes where it stopped.
//! `--shard I/N` runs every N-th trial and [`merge`] joins shard
//! directories into exactly the outputs of one run. At the end the rows
//! are rewritten in canonical order and `table.csv`, `table.md` and the
//! plots are made from them alone.
//!
//! Policies: [`controller::resolve`] checks a policy row before any trial
//! flies, [`training::train_policy`] trains a variant.
//!
//! Over 500 lines as one concept, the run: plan, resume, shard, train,
//! fly on workers, rewrite in canonical order, tables and plots, merge;
//! each step is a short function the next one calls.

pub mod config;
pub mod controller;
pub mod paper;
pub mod plots;
pub mod results;
pub mod runner;
pub mod table;
pub mod training;

use config::{Cell, Shard, Sweep, TrialSpec};
use results::{TrialKey, TrialRow};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use training::{Trainer, TrainingSpec};

#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A bad sweep file; the message names the key.
    #[error("{}{message}", if file.is_empty() { String::new() } else { format!("{file}: ") })]
    Config { file: String, message: String },
    #[error("{file} line {line}: {message}")]
    Results { file: String, line: usize, message: String },
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{0}")]
    Manifest(String),
    #[error("{0}")]
    Controller(String),
    #[error("training variant '{variant}' for {controller}: {message}")]
    Training { variant: String, controller: String, message: String },
    #[error("trial {trial}: {message}")]
    Trial { trial: String, message: String },
    #[error("plot {file}: {message}")]
    Plot { file: String, message: String },
}

impl SweepError {
    pub fn config(key: &str, message: impl std::fmt::Display) -> Self {
        let message = if key.is_empty() { message.to_string() } else { format!("{key}: {message}") };
        SweepError::Config { file: String::new(), message }
    }

    pub fn io(path: &Path, source: std::io::Error) -> Self {
        SweepError::Io { path: path.display().to_string(), source }
    }

    /// The message without a file prefix (for re-wrapping with one).
    pub fn message(self) -> String {
        match self {
            SweepError::Config { message, .. } => message,
            other => other.to_string(),
        }
    }
}

/// `DIR/sweep.json`: what a results directory holds, checked on resume and merge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: u32,
    pub sweep: Sweep,
    pub shard: Option<Shard>,
}

const MANIFEST_FORMAT: u32 = 1;

/// How to run a sweep (the CLI flags).
pub struct SweepOptions<'a> {
    pub out: PathBuf,
    pub jobs: usize,
    pub shard: Option<Shard>,
    /// Write an MCAP run log per trial here.
    pub log_dir: Option<PathBuf>,
    /// Where trained policies are cached [default: OUT/policies].
    pub policy_cache: Option<PathBuf>,
    /// Train what the sweep needs and stop.
    pub train_only: bool,
    /// Show an indicatif progress bar (hidden anyway when stderr is no terminal).
    pub progress: bool,
    pub trainer: Trainer<'a>,
    /// Messages for the user (warnings, what is being trained).
    pub note: &'a (dyn Fn(&str) + Sync),
}

/// What a run or merge did.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSummary {
    /// Trials of this run (its shard) and of the whole sweep.
    pub trials: usize,
    pub sweep_trials: usize,
    /// Found finished in results.csv at the start.
    pub already_done: usize,
    pub ran: usize,
    pub failed: usize,
    /// Trials of the sweep not in the output (a partial merge).
    pub missing: usize,
    pub elapsed_s: f64,
    pub plots: Vec<PathBuf>,
}

fn manifest_path(dir: &Path) -> PathBuf {
    dir.join("sweep.json")
}

fn read_manifest(dir: &Path) -> Result<Option<Manifest>, SweepError> {
    let path = manifest_path(dir);
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path).map_err(|e| SweepError::io(&path, e))?;
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| SweepError::Manifest(format!("{}: not a sweep manifest ({e})", path.display())))
}

fn write_manifest(dir: &Path, m: &Manifest) -> Result<(), SweepError> {
    let text = serde_json::to_string_pretty(m).expect("a manifest serialises") + "\n";
    results::write_atomic(&manifest_path(dir), text.as_bytes())
}

/// The rows of `path` that belong to `expected` (key -> seed); a row of
/// another sweep, a wrong seed or a duplicate is an error naming its line.
fn load_rows(
    path: &Path,
    expected: &HashMap<TrialKey, u64>,
    note: &(dyn Fn(&str) + Sync),
) -> Result<(Vec<TrialRow>, u64), SweepError> {
    let read = results::read(path)?;
    if let Some(line) = read.truncated_line {
        note(&format!(
            "warning: {} line {line} is incomplete (the sweep was interrupted while writing it); dropped, that trial runs again",
            path.display()
        ));
    }
    let bad = |line: usize, message: String| SweepError::Results { file: path.display().to_string(), line, message };
    let mut seen: HashMap<TrialKey, usize> = HashMap::new();
    let mut rows = Vec::new();
    for (line, row) in read.rows {
        let k = row.key();
        match expected.get(&k) {
            None => {
                return Err(bad(
                    line,
                    format!(
                    "trial {} q={} wind={} buoyancy={} trial={} is not part of this sweep (a results file of another \
                         sweep or shard? use a new --out)",
                    row.controller, row.q, row.wind_mps, row.buoyancy, row.trial
                ),
                ))
            }
            Some(&seed) if seed != row.seed => {
                return Err(bad(
                    line,
                    format!("seed {} should be {seed} for this trial (another base seed?)", row.seed),
                ))
            }
            _ => {}
        }
        if let Some(first) = seen.insert(k, line) {
            return Err(bad(line, format!("repeats the trial of line {first}")));
        }
        rows.push(row);
    }
    Ok((rows, read.good_len))
}

fn expected_keys(sweep: &Sweep, trials: &[TrialSpec]) -> HashMap<TrialKey, u64> {
    trials.iter().map(|t| (trial_key(sweep, t), t.seed)).collect()
}

fn trial_key(sweep: &Sweep, t: &TrialSpec) -> TrialKey {
    let c = &t.cell;
    results::key(&sweep.controllers[c.controller].name, c.q, c.wind_mps, c.buoyancy, t.trial)
}

/// File-name-safe text.
pub fn slug(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '.' || c == '-' { c } else { '_' }).collect()
}

/// Trials whose trajectory is kept for the wind-effect figure: trial 0 of
/// each coil cell at nominal buoyancy and wind 0, 0.5 or 1 m/s.
pub fn keeps_trajectory(sweep: &Sweep, t: &TrialSpec) -> bool {
    sweep.env == crate::eval::controllers::EnvKind::Blimp
        && t.trial == 0
        && t.cell.buoyancy == 1.0
        && [0.0, 0.5, 1.0].contains(&t.cell.wind_mps)
}

pub fn trajectory_file(sweep: &Sweep, c: &Cell) -> String {
    format!("{}_q{}_w{}.csv", slug(&sweep.controllers[c.controller].name), c.q, c.wind_mps)
}

/// The training specs a sweep needs, with the controllers they serve.
pub fn training_specs(sweep: &Sweep) -> Vec<(usize, TrainingSpec)> {
    sweep
        .controllers
        .iter()
        .enumerate()
        .filter_map(|(i, c)| {
            let name = c.train.as_ref()?;
            Some((i, TrainingSpec::new(sweep.env, c.kind, name, &sweep.training[name]).on_plant(&sweep.model)))
        })
        .collect()
}

/// Runs (or resumes) a sweep into `opts.out`.
pub fn run(sweep: &Sweep, opts: &SweepOptions<'_>) -> Result<SweepSummary, SweepError> {
    let start = std::time::Instant::now();
    let out = &opts.out;
    std::fs::create_dir_all(out).map_err(|e| SweepError::io(out, e))?;
    let manifest = Manifest { format: MANIFEST_FORMAT, sweep: sweep.clone(), shard: opts.shard };
    match read_manifest(out)? {
        Some(m) if m != manifest => {
            return Err(SweepError::Manifest(format!(
                "{} holds results of a different sweep or shard ({}); use a new --out, or delete it to start over",
                out.display(),
                manifest_path(out).display()
            )))
        }
        Some(_) => {}
        None => {
            if out.join("results.csv").exists() {
                return Err(SweepError::Manifest(format!(
                    "{} has a results.csv but no sweep.json: not a sweep directory this command wrote",
                    out.display()
                )));
            }
            write_manifest(out, &manifest)?;
        }
    }

    // Policies first: a sweep that cannot train or fly a controller stops
    // here, before any trial.
    let cache = opts.policy_cache.clone().unwrap_or_else(|| out.join("policies"));
    let needs = training_specs(sweep);
    let specs: Vec<TrainingSpec> = needs.iter().map(|(_, s)| s.clone()).collect();
    let dirs = training::ensure_policies(&specs, &cache, opts.trainer, |spec, dir| {
        (opts.note)(&format!("training '{}' for {} into {}", spec.variant, spec.controller.as_str(), dir.display()))
    })?;
    let mut policies: Vec<Option<PathBuf>> = sweep.controllers.iter().map(|c| c.policy.clone()).collect();
    for ((ci, _), dir) in needs.iter().zip(dirs) {
        policies[*ci] = Some(dir);
    }
    if opts.train_only {
        return Ok(SweepSummary {
            trials: 0,
            sweep_trials: sweep.trials().len(),
            already_done: 0,
            ran: 0,
            failed: 0,
            missing: 0,
            elapsed_s: start.elapsed().as_secs_f64(),
            plots: Vec::new(),
        });
    }
    for (c, p) in sweep.controllers.iter().zip(&policies) {
        controller::resolve(&controller::ControllerSpec { kind: c.kind, q: c.kind.default_q(), policy: p.clone() })
            .map_err(|e| SweepError::Controller(format!("controller '{}': {e}", c.name)))?;
    }

    let trials = sweep.shard_trials(opts.shard);
    let expected = expected_keys(sweep, &trials);
    let results_path = out.join("results.csv");
    let (mut rows, good_len) =
        if results_path.exists() { load_rows(&results_path, &expected, opts.note)? } else { (Vec::new(), 0) };
    let already_done = rows.len();
    let done: std::collections::HashSet<TrialKey> = rows.iter().map(|r| r.key()).collect();
    let pending: Vec<TrialSpec> = trials.iter().filter(|t| !done.contains(&trial_key(sweep, t))).cloned().collect();

    let traj_dir = out.join("trajectories");
    if let Some(d) = &opts.log_dir {
        std::fs::create_dir_all(d).map_err(|e| SweepError::io(d, e))?;
    }
    let mut appender = results::Appender::open(&results_path, Some(good_len))?;
    let bar = progress_bar(trials.len() as u64, already_done as u64, opts.progress);
    let mut ran = 0;
    let fly_one = |t: &TrialSpec| {
        let log = opts.log_dir.as_ref().map(|d| {
            let c = &t.cell;
            d.join(format!(
                "{}_q{}_w{}_b{}_t{}.mcap",
                slug(&sweep.controllers[c.controller].name),
                c.q,
                c.wind_mps,
                c.buoyancy,
                t.trial
            ))
        });
        runner::run_trial(sweep, t, policies[t.cell.controller].clone(), log.as_deref(), keeps_trajectory(sweep, t))
    };
    let result = runner::run_pool(&pending, opts.jobs, &fly_one, &mut |t, outcome| {
        if let Some(traj) = &outcome.trajectory {
            std::fs::create_dir_all(&traj_dir).map_err(|e| SweepError::io(&traj_dir, e))?;
            let mut text = String::from("time_s,x_m,y_m,z_m\n");
            for (time, p) in traj {
                text.push_str(&format!("{time},{},{},{}\n", p[0], p[1], p[2]));
            }
            results::write_atomic(&traj_dir.join(trajectory_file(sweep, &t.cell)), text.as_bytes())?;
        }
        appender.append(&outcome.row)?;
        bar.set_message(format!("{} {}", outcome.row.controller, if outcome.row.success { "ok" } else { "FAIL" }));
        bar.inc(1);
        rows.push(outcome.row);
        ran += 1;
        Ok(())
    });
    bar.finish_and_clear();
    drop(appender);
    result?;
    let failed = rows.iter().filter(|r| !r.success).count();
    let plots = finalize(sweep, out, rows, opts.note)?;
    Ok(SweepSummary {
        trials: trials.len(),
        sweep_trials: sweep.trials().len(),
        already_done,
        ran,
        failed,
        missing: 0,
        elapsed_s: start.elapsed().as_secs_f64(),
        plots,
    })
}

fn progress_bar(len: u64, pos: u64, show: bool) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("sweep [{bar:30}] {pos}/{len} trials, {per_sec}, ETA {eta} {msg}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_position(pos);
    bar.reset_eta();
    bar
}

/// Rewrites results.csv in canonical order and makes the tables and plots
/// from the rows alone (so one run and a merge of shards write the same).
fn finalize(
    sweep: &Sweep,
    out: &Path,
    mut rows: Vec<TrialRow>,
    note: &(dyn Fn(&str) + Sync),
) -> Result<Vec<PathBuf>, SweepError> {
    let all = sweep.trials();
    let order: HashMap<TrialKey, usize> = all.iter().enumerate().map(|(i, t)| (trial_key(sweep, t), i)).collect();
    rows.sort_by_key(|r| order.get(&r.key()).copied().unwrap_or(usize::MAX));
    results::write_all(&out.join("results.csv"), &rows)?;
    let table = table::build(sweep, &rows);
    results::write_atomic(&out.join("table.csv"), table::to_csv(&table).as_bytes())?;
    let md = table::to_markdown(sweep, &table, all.len(), rows.len());
    results::write_atomic(&out.join("table.md"), md.as_bytes())?;
    match plots::all(sweep, out, &table) {
        Ok(p) => Ok(p),
        Err(e) => {
            // The tables are written; a plot that cannot be drawn is no reason to lose them.
            note(&format!("warning: {e}"));
            Ok(Vec::new())
        }
    }
}

/// Merges shard directories of one sweep into `out`: the same results.csv,
/// table.csv, table.md, trajectories and plots a single run writes.
pub fn merge(dirs: &[PathBuf], out: &Path, note: &(dyn Fn(&str) + Sync)) -> Result<SweepSummary, SweepError> {
    let start = std::time::Instant::now();
    if dirs.is_empty() {
        return Err(SweepError::Manifest("sweep merge needs at least one shard directory".into()));
    }
    let mut sweep: Option<Sweep> = None;
    let mut shards: Vec<(PathBuf, Option<Shard>)> = Vec::new();
    for d in dirs {
        let m = read_manifest(d)?
            .ok_or_else(|| SweepError::Manifest(format!("{}: no sweep.json, not a sweep directory", d.display())))?;
        if m.format != MANIFEST_FORMAT {
            return Err(SweepError::Manifest(format!(
                "{}: manifest format {} (expected {MANIFEST_FORMAT})",
                d.display(),
                m.format
            )));
        }
        match &sweep {
            None => sweep = Some(m.sweep),
            Some(s) if *s != m.sweep => {
                return Err(SweepError::Manifest(format!(
                    "{} holds a different sweep than {} (config, --trials or --controllers differ)",
                    d.display(),
                    dirs[0].display()
                )))
            }
            Some(_) => {}
        }
        if let Some((other, _)) = shards.iter().find(|(_, s)| m.shard.is_some() && *s == m.shard) {
            return Err(SweepError::Manifest(format!(
                "{} and {} are the same shard {}",
                other.display(),
                d.display(),
                m.shard.map(|s| s.to_string()).unwrap_or_default()
            )));
        }
        shards.push((d.clone(), m.shard));
    }
    let sweep = sweep.expect("at least one directory");
    let all = sweep.trials();
    let expected = expected_keys(&sweep, &all);
    let mut rows: Vec<TrialRow> = Vec::new();
    let mut from: HashMap<TrialKey, PathBuf> = HashMap::new();
    for (d, _) in &shards {
        let path = d.join("results.csv");
        if !path.exists() {
            note(&format!("warning: {} has no results.csv yet", d.display()));
            continue;
        }
        let (part, _) = load_rows(&path, &expected, note)?;
        for r in part {
            if let Some(other) = from.insert(r.key(), d.clone()) {
                return Err(SweepError::Manifest(format!(
                    "trial {} q={} wind={} buoyancy={} trial={} is in both {} and {}",
                    r.controller,
                    r.q,
                    r.wind_mps,
                    r.buoyancy,
                    r.trial,
                    other.display(),
                    d.display()
                )));
            }
            rows.push(r);
        }
    }
    std::fs::create_dir_all(out).map_err(|e| SweepError::io(out, e))?;
    if let Some(m) = read_manifest(out)? {
        if m.sweep != sweep {
            return Err(SweepError::Manifest(format!(
                "{} holds a different sweep; merge into a new directory",
                out.display()
            )));
        }
    }
    write_manifest(out, &Manifest { format: MANIFEST_FORMAT, sweep: sweep.clone(), shard: None })?;
    let traj_out = out.join("trajectories");
    for (d, _) in &shards {
        let dir = d.join("trajectories");
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        std::fs::create_dir_all(&traj_out).map_err(|e| SweepError::io(&traj_out, e))?;
        for e in entries.flatten() {
            let name = e.file_name();
            if name.to_string_lossy().ends_with(".csv") {
                std::fs::copy(e.path(), traj_out.join(&name)).map_err(|err| SweepError::io(&e.path(), err))?;
            }
        }
    }
    let missing = all.len() - rows.len();
    if missing > 0 {
        note(&format!("warning: {missing} of {} trials are in none of the shard directories", all.len()));
    }
    let failed = rows.iter().filter(|r| !r.success).count();
    let n = rows.len();
    let plots = finalize(&sweep, out, rows, note)?;
    Ok(SweepSummary {
        trials: n,
        sweep_trials: all.len(),
        already_done: n,
        ran: 0,
        failed,
        missing,
        elapsed_s: start.elapsed().as_secs_f64(),
        plots,
    })
}

/// Keeps only the named controllers (`--controllers`), and the cells and
/// groups that still have one.
pub fn restrict(sweep: &mut Sweep, names: &[String]) -> Result<(), SweepError> {
    for n in names {
        if !sweep.controllers.iter().any(|c| &c.name == n) {
            let have: Vec<&str> = sweep.controllers.iter().map(|c| c.name.as_str()).collect();
            return Err(SweepError::config(
                "--controllers",
                format!("no controller named '{n}' (have: {})", have.join(", ")),
            ));
        }
    }
    let keep: Vec<usize> =
        (0..sweep.controllers.len()).filter(|&i| names.contains(&sweep.controllers[i].name)).collect();
    let remap: HashMap<usize, usize> = keep.iter().enumerate().map(|(new, &old)| (old, new)).collect();
    sweep.controllers = keep.iter().map(|&i| sweep.controllers[i].clone()).collect();
    for g in &mut sweep.groups {
        g.cells.retain(|c| remap.contains_key(&c.controller));
        for c in &mut g.cells {
            c.controller = remap[&c.controller];
        }
    }
    sweep.groups.retain(|g| !g.cells.is_empty());
    let used: std::collections::BTreeSet<String> = sweep.controllers.iter().filter_map(|c| c.train.clone()).collect();
    sweep.training.retain(|k, _| used.contains(k));
    Ok(())
}

/// What a run would do (`--dry-run`): cells, trials, policies to train.
pub fn describe_plan(sweep: &Sweep, shard: Option<Shard>, policy_cache: &Path) -> String {
    let all = sweep.trials().len();
    let mine = sweep.shard_trials(shard).len();
    let mut s = format!(
        "sweep '{}': {} controllers, {} cells, {} trials per cell, {all} trials",
        sweep.name,
        sweep.controllers.len(),
        sweep.cells().len(),
        sweep.trials
    );
    if let Some(sh) = shard {
        s.push_str(&format!(", shard {sh}: {mine} trials"));
    }
    s.push('\n');
    for (ci, spec) in training_specs(sweep) {
        let dir = policy_cache.join(spec.hash());
        let state = if dir.is_dir() { "cached" } else { "to train" };
        s.push_str(&format!(
            "policy of '{}': training '{}' -> {} ({state})\n",
            sweep.controllers[ci].name,
            spec.variant,
            dir.display()
        ));
    }
    s
}
