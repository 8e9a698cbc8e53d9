//! Trained policies as deployable objects, in plain Rust (no libtorch): a
//! policy directory holds `policy.pt` (actor weights, normaliser and run
//! description, no critic or optimiser), written by the trainer (`rl`,
//! behind the `rl` feature) and read here by [`torch_file`]. [`PolicyAgent`]
//! acts on one observation at a time with its own LSTM state;
//! [`Policy::act_batch`] acts for a batch of environments (the trainer's
//! rollouts, vectorised use).
//!
//! The test action is the mean, clamped to [-1, 1]: the original test
//! (`model.py`, `predict`) acted deterministically and kept the LSTM state
//! across waypoint hits; call [`PolicyAgent::reset`] at each new episode.
//!
//! - [`net`] - the recurrent network's forward pass.
//! - [`bench`] - its `blimpsim bench` figure.
//! - [`torch_file`] - the tensors of a libtorch `save_multi` file.

pub mod bench;
pub mod net;
pub mod torch_file;

pub use net::{NetShape, Network, Scratch};

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The file of a policy directory.
pub const POLICY_FILE: &str = "policy.pt";

/// The version of the JSON `meta` entry of policy and checkpoint files.
pub const META_FORMAT: u32 = 1;

#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    #[error("policy {path}: {message}")]
    File { path: String, message: String },
    #[error("reading policy {path}: {source}")]
    Io { path: String, source: std::io::Error },
}

/// What a run is about, beyond the hyperparameters (checked on resume).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    pub env: String,
    pub base: String,
    pub q_dist: String,
    pub seed: u64,
    pub obs_dim: usize,
    pub act_dim: usize,
}

/// Running mean and variance of the observations (Welford/Chan merge).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObsNormalizer {
    pub mean: Vec<f64>,
    pub var: Vec<f64>,
    pub count: f64,
}

impl ObsNormalizer {
    pub fn new(dim: usize) -> Self {
        Self { mean: vec![0.0; dim], var: vec![1.0; dim], count: 1e-4 }
    }
    pub fn update(&mut self, x: &[f64]) {
        let n = self.count + 1.0;
        for ((m, v), xi) in self.mean.iter_mut().zip(&mut self.var).zip(x) {
            let d = xi - *m;
            *m += d / n;
            *v = (*v * self.count + d * d * self.count / n) / n;
        }
        self.count = n;
    }
    pub fn apply(&self, x: &[f64], out: &mut [f32]) {
        for (i, (o, xi)) in out.iter_mut().zip(x).enumerate() {
            *o = ((xi - self.mean[i]) / (self.var[i] + 1e-8).sqrt()).clamp(-10.0, 10.0) as f32;
        }
    }
}

/// Observations as a network sees them: normalised if the run normalised,
/// else cast to f32; `obs` holds rows of `dim` values.
pub fn prepare_obs(normalizer: Option<&ObsNormalizer>, obs: &[f64], dim: usize, out: &mut [f32]) {
    for (o, dst) in obs.chunks_exact(dim).zip(out.chunks_exact_mut(dim)) {
        match normalizer {
            Some(n) => n.apply(o, dst),
            None => dst.iter_mut().zip(o).for_each(|(d, x)| *d = *x as f32),
        }
    }
}

/// The part of a file's `meta` entry a policy needs (a checkpoint's has
/// more: optimiser steps, metrics, timings).
#[derive(Deserialize)]
struct Meta {
    format: u32,
    config_toml: String,
    run: RunInfo,
    normalizer: Option<ObsNormalizer>,
}

/// Default directory of the bundled policy `name` (models/policies/NAME).
pub fn default_policy_dir(name: &str) -> PathBuf {
    let built = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/policies").join(name);
    if built.is_dir() {
        built
    } else {
        PathBuf::from("models/policies").join(name)
    }
}

/// The actor of a trained run.
#[derive(Debug, Clone)]
pub struct Policy {
    pub run: RunInfo,
    /// The trainer's config as it was saved (TOML), for the record.
    pub config_toml: String,
    actor: Network,
    normalizer: Option<ObsNormalizer>,
}

impl Policy {
    /// Loads `dir/policy.pt` (or a training checkpoint file given directly).
    pub fn load(path: &Path) -> Result<Self, PolicyError> {
        let file = if path.is_dir() { path.join(POLICY_FILE) } else { path.to_path_buf() };
        let bad = |message: String| PolicyError::File { path: file.display().to_string(), message };
        if !file.is_file() {
            return Err(bad("no such file".into()));
        }
        let bytes =
            std::fs::read(&file).map_err(|source| PolicyError::Io { path: file.display().to_string(), source })?;
        let tensors = torch_file::read_tensors(&bytes).map_err(|m| bad(format!("not a readable policy file: {m}")))?;
        let get = |name: &str| tensors.iter().find(|(k, _)| k == name).map(|(_, t)| t);
        let meta = get("meta").ok_or_else(|| bad("no 'meta' entry".into()))?;
        let meta = meta
            .as_u8()
            .filter(|_| meta.shape.len() == 1)
            .ok_or_else(|| bad("bad 'meta' entry (not a byte vector)".into()))?;
        let meta: Meta = serde_json::from_slice(meta).map_err(|e| bad(format!("bad metadata: {e}")))?;
        if meta.format != META_FORMAT {
            return Err(bad(format!("format {} (this build reads {META_FORMAT})", meta.format)));
        }
        let shape = actor_shape(&meta.config_toml, &meta.run).map_err(bad)?;
        let t = get("actor").ok_or_else(|| bad("no 'actor' tensor".into()))?;
        let flat = t.to_f32().filter(|_| t.shape.len() == 1).ok_or_else(|| {
            bad(format!("'actor' is a {:?} tensor of {} dims, expected f32 of 1", t.dtype, t.shape.len()))
        })?;
        let actor = Network::from_flat(shape, &flat).map_err(|m| bad(format!("'actor': {m}")))?;
        if let Some(n) = &meta.normalizer {
            if n.mean.len() != meta.run.obs_dim || n.var.len() != meta.run.obs_dim {
                return Err(bad(format!(
                    "the normaliser has {} entries for {} observations",
                    n.mean.len(),
                    meta.run.obs_dim
                )));
            }
        }
        Ok(Self { run: meta.run, config_toml: meta.config_toml, actor, normalizer: meta.normalizer })
    }

    /// A policy from an actor's flat parameters (the trainer's order).
    pub fn from_parts(run: RunInfo, config_toml: String, actor: Network, normalizer: Option<ObsNormalizer>) -> Self {
        Self { run, config_toml, actor, normalizer }
    }

    /// The policy trained seeing the u and q of the step just taken
    /// (`observe_previous_command` in its config): the environment it acts
    /// in must show them so too.
    pub fn observes_previous_command(&self) -> bool {
        let table: Option<toml::Table> = self.config_toml.parse().ok();
        table.and_then(|t| t.get("observe_previous_command").and_then(|v| v.as_bool())).unwrap_or(false)
    }

    pub fn obs_dim(&self) -> usize {
        self.actor.shape().input
    }
    pub fn act_dim(&self) -> usize {
        self.actor.shape().output
    }
    pub fn actor(&self) -> &Network {
        &self.actor
    }
    pub fn normalizer(&self) -> Option<&ObsNormalizer> {
        self.normalizer.as_ref()
    }

    /// The LSTM state of `rows` environments at the start of an episode.
    pub fn zero_state(&self, rows: usize) -> LstmState {
        let n = rows * self.actor.shape().lstm;
        LstmState { h: vec![0.0; n], c: vec![0.0; n] }
    }

    /// The deterministic actions (the means, clamped to [-1, 1]) for a batch
    /// of observations (rows of [`Policy::obs_dim`]); advances `state`.
    /// `actions` receives rows of [`Policy::act_dim`].
    pub fn act_batch(&self, obs: &[f64], state: &mut LstmState, actions: &mut [f64], s: &mut BatchScratch) {
        let d = self.obs_dim();
        s.x.resize(obs.len(), 0.0);
        prepare_obs(self.normalizer.as_ref(), obs, d, &mut s.x);
        s.mean.resize(actions.len(), 0.0);
        self.actor.step(&s.x, &mut state.h, &mut state.c, &mut s.mean, &mut s.net);
        for (a, m) in actions.iter_mut().zip(&s.mean) {
            *a = (*m as f64).clamp(-1.0, 1.0);
        }
    }
}

/// The actor's shape from the saved config (its `actor_lstm` and
/// `actor_hidden`) and the run's dimensions.
fn actor_shape(config_toml: &str, run: &RunInfo) -> Result<NetShape, String> {
    let table: toml::Table = config_toml.parse().map_err(|e| format!("bad saved config: {e}"))?;
    let size = |v: &toml::Value| v.as_integer().filter(|&n| n > 0).map(|n| n as usize);
    let lstm = table.get("actor_lstm").and_then(size).ok_or("the saved config has no positive actor_lstm")?;
    let hidden = table
        .get("actor_hidden")
        .and_then(|v| v.as_array())
        .and_then(|a| a.iter().map(size).collect::<Option<Vec<usize>>>())
        .ok_or("the saved config has no actor_hidden list of positive sizes")?;
    if run.obs_dim == 0 || run.act_dim == 0 {
        return Err(format!("the run has {} observations and {} actions", run.obs_dim, run.act_dim));
    }
    Ok(NetShape { input: run.obs_dim, lstm, hidden, output: run.act_dim, log_sigma: true })
}

/// The recurrent state of a batch of environments, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct LstmState {
    pub h: Vec<f32>,
    pub c: Vec<f32>,
}

impl LstmState {
    /// Zeroes the state of row `e` only (its episode ended).
    pub fn reset_row(&mut self, e: usize, rows: usize) {
        let n = self.h.len() / rows.max(1);
        self.h[e * n..(e + 1) * n].fill(0.0);
        self.c[e * n..(e + 1) * n].fill(0.0);
    }
}

/// Scratch buffers of [`Policy::act_batch`].
#[derive(Debug, Default, Clone)]
pub struct BatchScratch {
    x: Vec<f32>,
    mean: Vec<f32>,
    net: Scratch,
}

/// A policy acting in one episode: its LSTM state and scratch buffers.
pub struct PolicyAgent {
    policy: Arc<Policy>,
    state: LstmState,
    scratch: BatchScratch,
}

impl PolicyAgent {
    pub fn new(policy: Arc<Policy>) -> Self {
        Self { state: policy.zero_state(1), scratch: BatchScratch::default(), policy }
    }

    /// Zeroes the LSTM state (a new episode).
    pub fn reset(&mut self) {
        self.state.reset_row(0, 1);
    }

    pub fn policy(&self) -> &Policy {
        &self.policy
    }

    /// The deterministic action (the mean, clamped to [-1, 1]) for `obs`;
    /// advances the LSTM state.
    pub fn act(&mut self, obs: &[f64]) -> Vec<f64> {
        let mut a = vec![0.0; self.policy.act_dim()];
        self.policy.act_batch(obs, &mut self.state, &mut a, &mut self.scratch);
        a
    }
}

/// Loads the policy in `dir` and returns an agent for it (the entry point
/// for sweeps: one agent per episode, or [`PolicyAgent::reset`] between).
pub fn load_agent(dir: &Path) -> Result<PolicyAgent, PolicyError> {
    Ok(PolicyAgent::new(Arc::new(Policy::load(dir)?)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bundled(name: &str) -> PathBuf {
        default_policy_dir(name).join(POLICY_FILE)
    }

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("blimpsim-policy-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join(POLICY_FILE)
    }

    #[test]
    fn bundled_policies_load_with_their_shapes() {
        for (name, obs, act, lstm) in [("physical-blimp-hinf-ppo", 8, 4, 64), ("turtle-ppo", 5, 2, 24)] {
            let p = Policy::load(&default_policy_dir(name)).unwrap();
            assert_eq!((p.obs_dim(), p.act_dim(), p.actor().shape().lstm), (obs, act, lstm), "{name}");
            let mut agent = PolicyAgent::new(Arc::new(p));
            let a = agent.act(&vec![0.1; obs]);
            assert!(a.iter().all(|v| v.is_finite() && v.abs() <= 1.0), "{name}: {a:?}");
        }
    }

    /// Every cut of a policy file, and every byte flipped at a stride
    /// through it, is an error naming the file or (a flip in bytes the
    /// reader does not use) the same policy: never a panic, never other weights.
    #[test]
    fn damaged_policy_files_are_errors_not_panics() {
        let bytes = std::fs::read(bundled("turtle-ppo")).unwrap();
        let good = Policy::load(&bundled("turtle-ppo")).unwrap();
        let path = scratch("damage");
        let check = |damaged: &[u8], what: &str| {
            std::fs::write(&path, damaged).unwrap();
            match Policy::load(&path) {
                Ok(p) => assert!(p.actor() == good.actor() && p.run == good.run, "{what}: other weights read"),
                Err(e) => assert!(e.to_string().contains(&path.display().to_string()), "{what}: {e}"),
            }
        };
        for cut in (0..bytes.len()).step_by(97).chain([bytes.len() - 1]) {
            check(&bytes[..cut], &format!("cut at {cut}"));
        }
        for at in (0..bytes.len()).step_by(13) {
            let mut b = bytes.clone();
            b[at] ^= 0x5a;
            check(&b, &format!("flip at {at}"));
        }
        // Cuts and flips inside the weights are always caught (CRC-32).
        std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
        let e = Policy::load(&path).unwrap_err().to_string();
        assert!(e.contains("not a readable policy file"), "{e}");
        let mut b = bytes.clone();
        b[2000] ^= 1;
        std::fs::write(&path, &b).unwrap();
        let e = Policy::load(&path).unwrap_err().to_string();
        assert!(e.contains("CRC-32 mismatch") && e.contains("data/0"), "{e}");
        let _ = std::fs::remove_dir_all(path.parent().unwrap());
    }

    #[test]
    fn missing_and_foreign_files_are_named() {
        let e = Policy::load(Path::new("/no/such/dir/policy.pt")).unwrap_err().to_string();
        assert!(e.contains("/no/such/dir/policy.pt") && e.contains("no such file"), "{e}");
        let path = scratch("foreign");
        std::fs::write(&path, b"PK\x03\x04 a local header and nothing after it").unwrap();
        let e = Policy::load(&path).unwrap_err().to_string();
        assert!(e.contains("end-of-central-directory"), "{e}");
        std::fs::write(&path, "a text file").unwrap();
        let e = Policy::load(&path).unwrap_err().to_string();
        assert!(e.contains("not a ZIP archive"), "{e}");
        let _ = std::fs::remove_dir_all(path.parent().unwrap());
    }

    /// The batched forward pass gives each row what the row alone gives.
    #[test]
    fn a_batch_acts_as_its_rows_alone() {
        let policy = Policy::load(&default_policy_dir("physical-blimp-pid-ppo")).unwrap();
        let d = policy.obs_dim();
        let rows = 3;
        let mut batch_state = policy.zero_state(rows);
        let mut singles: Vec<PolicyAgent> = (0..rows).map(|_| PolicyAgent::new(Arc::new(policy.clone()))).collect();
        let mut s = BatchScratch::default();
        for t in 0..20 {
            let obs: Vec<f64> = (0..rows * d).map(|i| ((i * 5 + t * 11) as f64 * 0.23).sin()).collect();
            let mut actions = vec![0.0; rows * policy.act_dim()];
            policy.act_batch(&obs, &mut batch_state, &mut actions, &mut s);
            for (r, agent) in singles.iter_mut().enumerate() {
                let alone = agent.act(&obs[r * d..(r + 1) * d]);
                assert_eq!(alone[..], actions[r * policy.act_dim()..(r + 1) * policy.act_dim()], "row {r} step {t}");
            }
        }
    }
}
