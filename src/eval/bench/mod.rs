//! `blimpsim bench`: named performance figures with units, printed as a
//! table or (`--json`) as an object of name -> value with a "ratios"
//! section. Each part of the simulator adds its own figures to a
//! [`BenchReport`]: [`physics_figures`] (MuJoCo and the plugin) and
//! [`env_figures`] (environments, synthesis, logging), [`policy_figures`]
//! (the bundled actor's forward pass in plain Rust), [`startup_s`] (the
//! binary's start-up) and, with the `rl` feature, [`ppo_figures`] (the PPO
//! networks on libtorch).
//!
//! Timing on a shared machine is noisy, so every figure is the best of
//! several interleaved rounds (the least-disturbed one); ratios are taken
//! between such bests.

mod env;
mod physics;

#[cfg(feature = "rl")]
pub use env::ppo_figures;
pub use env::{figures as env_figures, BenchError};
pub use physics::physics_figures;

use serde_json::{Map, Value};
use std::time::Instant;

#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Figure {
    pub name: String,
    pub value: f64,
    pub unit: String,
}

/// Serialised whole (figures with units) when `blimpsim-train` hands its
/// libtorch figures to `blimpsim bench`.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BenchReport {
    pub figures: Vec<Figure>,
    /// Dimensionless ratios (e.g. plugin rate / raw rate).
    pub ratios: Vec<Figure>,
}

impl BenchReport {
    pub fn add(&mut self, name: &str, value: f64, unit: &str) {
        self.figures.push(Figure { name: name.into(), value, unit: unit.into() });
    }
    pub fn add_ratio(&mut self, name: &str, value: f64) {
        self.ratios.push(Figure { name: name.into(), value, unit: "1".into() });
    }
    pub fn get(&self, name: &str) -> Option<f64> {
        self.figures.iter().chain(&self.ratios).find(|f| f.name == name).map(|f| f.value)
    }
    /// {"name": value, ..., "ratios": {"name": value, ...}}
    pub fn to_json(&self) -> Value {
        let mut top = Map::new();
        for f in &self.figures {
            top.insert(f.name.clone(), Value::from(f.value));
        }
        let ratios: Map<String, Value> = self.ratios.iter().map(|f| (f.name.clone(), Value::from(f.value))).collect();
        top.insert("ratios".into(), Value::Object(ratios));
        Value::Object(top)
    }
}

impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let width = self.figures.iter().chain(&self.ratios).map(|x| x.name.len()).max().unwrap_or(0).max(28);
        writeln!(f, "{:<width$} {:>14}  unit", "figure", "value")?;
        for x in &self.figures {
            let precision = if x.value.abs() >= 100.0 { 1 } else { 4 };
            writeln!(f, "{:<width$} {:>14.*}  {}", x.name, precision, x.value, x.unit)?;
        }
        write!(f, "ratios")?;
        for x in &self.ratios {
            write!(f, "\n  {:<w$} {:>14.3}", x.name, x.value, w = width - 2)?;
        }
        Ok(())
    }
}

/// How long to measure.
#[derive(Clone, Copy, Debug)]
pub struct BenchOptions {
    /// Rounds per figure (the best counts).
    pub rounds: usize,
    /// Wall time per figure per round, s.
    pub seconds_per_round: f64,
}

impl Default for BenchOptions {
    fn default() -> Self {
        BenchOptions { rounds: 5, seconds_per_round: 0.3 }
    }
}

/// Adds `policy_forward_rust_us`: the bundled blimp actor's forward pass
/// for one batched step of 7 environments in plain Rust, best of `rounds`.
pub fn policy_figures(report: &mut BenchReport, rounds: usize) -> Result<(), BenchError> {
    let policy = crate::policy::bench::bundled()?;
    report.add("policy_forward_rust_us", crate::policy::bench::rust_forward_us(&policy, rounds), "us/step");
    Ok(())
}

/// Wall time from spawning `exe --version` to its exit, the median of
/// `runs` (after one unmeasured run that warms the page cache).
pub fn startup_s(exe: &std::path::Path, runs: usize) -> std::io::Result<f64> {
    let run = || -> std::io::Result<f64> {
        let t = Instant::now();
        let status = std::process::Command::new(exe)
            .arg("--version")
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .status()?;
        if !status.success() {
            return Err(std::io::Error::other(format!("{} --version exited with {status}", exe.display())));
        }
        Ok(t.elapsed().as_secs_f64())
    };
    run()?;
    let mut times = (0..runs.max(1)).map(|_| run()).collect::<std::io::Result<Vec<f64>>>()?;
    times.sort_by(f64::total_cmp);
    Ok(times[times.len() / 2])
}

/// Calls `f` in batches until `seconds` of wall time pass; returns calls/s.
pub(crate) fn rate<E>(seconds: f64, batch: usize, mut f: impl FnMut() -> Result<(), E>) -> Result<f64, E> {
    let start = Instant::now();
    let mut calls = 0usize;
    loop {
        for _ in 0..batch {
            f()?;
        }
        calls += batch;
        let t = start.elapsed().as_secs_f64();
        if t >= seconds {
            return Ok(calls as f64 / t);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_is_name_to_value_with_ratios() {
        let mut r = BenchReport::default();
        r.add("a_per_s", 10.0, "1/s");
        r.add_ratio("a_over_b", 0.5);
        let j = r.to_json();
        assert_eq!(j["a_per_s"], 10.0);
        assert_eq!(j["ratios"]["a_over_b"], 0.5);
        assert_eq!(r.get("a_over_b"), Some(0.5));
        let text = r.to_string();
        assert!(text.contains("a_per_s") && text.contains("ratios") && text.contains("0.500"), "{text}");
    }
}
