//! The sweep file: a TOML description of controllers x q x wind x buoyancy
//! cells, expanded into trials with seeds that depend on nothing but the
//! base seed and the trial's conditions.
//!
//! Over 500 lines because every key is validated here with an error that
//! names it; the raw file types, the resolved types and the expansion stay
//! together so a new key is added in one place.

use super::training::TrainingVariant;
use super::SweepError;
use crate::eval::controllers::{ControllerKind, EnvKind};
use crate::eval::fly::TrajectoryKind;
use crate::physics::plant::PlantSpec;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// How a trial's wind is set up.
/// A sweep's protocol is the fly layer's (`paper` or `strict`).
pub use crate::eval::fly::Protocol;

/// The paper tables a sweep can be laid out as.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PaperTable {
    Table1,
    Table2,
    Table3,
    Table4,
}

/// What the b_score denominators sum over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BScoreSums {
    /// Every successful trial of the rows compared: reproduces the paper's
    /// Table II from its own rows (env::metrics::b_scores).
    #[default]
    Trials,
    /// One mean per row: the only reading under which the paper's Table I
    /// scores (61-71 with 10 seeds a row) are possible.
    Means,
}

/// A list of values: `[0, 0.5, 1]` or `{ from = 0, to = 1.5, step = 0.25 }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Axis {
    List(Vec<f64>),
    Range(AxisRange),
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisRange {
    pub from: f64,
    pub to: f64,
    pub step: f64,
}

impl Axis {
    /// The values, rounded to 1e-9 so that a range's 0.1 + 2 x 0.02 is 0.14
    /// (keys and CSV cells then read as written).
    pub fn values(&self, key: &str) -> Result<Vec<f64>, SweepError> {
        let round = |x: f64| (x * 1e9).round() / 1e9;
        let v = match self {
            Axis::List(v) => v.clone(),
            Axis::Range(r) => {
                if !(r.from.is_finite() && r.to.is_finite() && r.step.is_finite()) || r.step <= 0.0 || r.to < r.from {
                    return Err(SweepError::config(key, "a range needs finite from <= to and step > 0"));
                }
                let n = ((r.to - r.from) / r.step + 1e-9).floor() as usize;
                if n > 10_000 {
                    return Err(SweepError::config(key, format!("the range has {} values (at most 10000)", n + 1)));
                }
                (0..=n).map(|i| round(r.from + i as f64 * r.step)).collect()
            }
        };
        if v.is_empty() {
            return Err(SweepError::config(key, "needs at least one value"));
        }
        let mut out: Vec<f64> = Vec::with_capacity(v.len());
        for (i, x) in v.iter().enumerate() {
            if !x.is_finite() {
                return Err(SweepError::config(&format!("{key}[{i}]"), format!("{x} is not a finite number")));
            }
            let x = round(*x) + 0.0; // + 0.0: -0 prints as 0
            if out.contains(&x) {
                return Err(SweepError::config(&format!("{key}[{i}]"), format!("{x} is listed twice")));
            }
            out.push(x);
        }
        Ok(out)
    }
}

/// One controller of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerEntry {
    /// Label in results and tables [default: the kind].
    pub name: Option<String>,
    pub kind: ControllerKind,
    /// q values for this controller only (overrides the group's).
    pub q: Option<Axis>,
    /// A trained policy directory (PPO kinds).
    pub policy: Option<PathBuf>,
    /// A `[training.NAME]` variant the sweep trains first (PPO kinds).
    pub train: Option<String>,
}

impl ControllerEntry {
    pub fn label(&self) -> String {
        self.name.clone().unwrap_or_else(|| self.kind.as_str().to_string())
    }
}

/// Axes of a b_score comparison split.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SplitAxis {
    Q,
    WindMps,
    Buoyancy,
}

/// A block of cells whose rows are compared with each other (b_score).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroupEntry {
    pub name: String,
    /// Controller names [default: all].
    pub controllers: Option<Vec<String>>,
    pub q: Option<Axis>,
    pub wind_mps: Option<Axis>,
    pub buoyancy: Option<Axis>,
    /// Axes that split the group into separate comparison sets (a grid
    /// compares the controllers at each wind x buoyancy point) [default: none].
    #[serde(default)]
    pub split: Vec<SplitAxis>,
}

/// The sweep file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    pub name: Option<String>,
    #[serde(default = "default_env")]
    pub env: EnvKind,
    pub protocol: Protocol,
    #[serde(default = "default_trajectory")]
    pub trajectory: TrajectoryKind,
    /// Wind direction under `strict`, degrees counter-clockwise from +x.
    #[serde(default)]
    pub wind_dir_deg: f64,
    pub trials: usize,
    #[serde(default)]
    pub base_seed: u64,
    pub paper_table: Option<PaperTable>,
    /// b_score sums over trials (default) or row means.
    #[serde(default)]
    pub b_score_sums: BScoreSums,
    /// The plant: `physical` (default), `gazebo` or an MJCF file
    /// (relative to the sweep file); `model` is the older name of a path.
    pub plant: Option<String>,
    pub model: Option<PathBuf>,
    /// Defaults for groups.
    pub q: Option<Axis>,
    pub wind_mps: Option<Axis>,
    pub buoyancy: Option<Axis>,
    pub controllers: Vec<ControllerEntry>,
    /// Without groups, one group "all" over the top-level axes.
    #[serde(default)]
    pub groups: Vec<GroupEntry>,
    #[serde(default)]
    pub training: BTreeMap<String, TrainingVariant>,
}

fn default_env() -> EnvKind {
    EnvKind::Blimp
}
fn default_trajectory() -> TrajectoryKind {
    TrajectoryKind::Coil
}

/// The conditions of a table cell (a controller at one q, wind, buoyancy).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Index into [`Sweep::controllers`].
    pub controller: usize,
    pub q: f64,
    pub wind_mps: f64,
    pub buoyancy: f64,
}

/// One trial: a cell, a repetition index and its seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialSpec {
    pub cell: Cell,
    pub trial: usize,
    pub seed: u64,
}

/// A resolved controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepController {
    pub name: String,
    pub kind: ControllerKind,
    pub policy: Option<PathBuf>,
    pub train: Option<String>,
}

/// A resolved group: its cells and how they split into comparison sets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Group {
    pub name: String,
    pub cells: Vec<Cell>,
    pub split: Vec<SplitAxis>,
}

/// A validated sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sweep {
    pub name: String,
    pub env: EnvKind,
    pub protocol: Protocol,
    pub trajectory: TrajectoryKind,
    pub wind_dir_deg: f64,
    pub trials: usize,
    pub base_seed: u64,
    pub paper_table: Option<PaperTable>,
    pub b_score_sums: BScoreSums,
    pub model: PathBuf,
    /// The plant the model declares (results and tables name it).
    pub plant: String,
    pub controllers: Vec<SweepController>,
    pub groups: Vec<Group>,
    pub training: BTreeMap<String, TrainingVariant>,
}

impl Sweep {
    /// Reads and validates a sweep file; relative policy and model paths
    /// are taken from the file's directory.
    pub fn load(path: &Path, trials_override: Option<usize>) -> Result<Self, SweepError> {
        Self::load_on(path, trials_override, None)
    }

    /// Like [`Sweep::load`], on `plant` instead of the file's (`sweep
    /// --plant`): the same sweep on another plant, with that plant's
    /// bundled agents where the file names none.
    pub fn load_on(path: &Path, trials_override: Option<usize>, plant: Option<&PlantSpec>) -> Result<Self, SweepError> {
        let text = std::fs::read_to_string(path).map_err(|e| SweepError::io(path, e))?;
        let base = path.parent().unwrap_or(Path::new("."));
        let wrap = |e: SweepError| SweepError::Config { file: path.display().to_string(), message: e.message() };
        let mut file: SweepFile =
            toml::from_str(&text).map_err(|e| wrap(SweepError::config("", e.to_string().trim_end())))?;
        if let Some(p) = plant {
            file.model = None;
            file.plant = Some(match p {
                PlantSpec::Path(path) => {
                    std::path::absolute(path).unwrap_or_else(|_| path.clone()).display().to_string()
                }
                named => named.label(),
            });
        }
        Self::from_file(file, base, trials_override).map_err(wrap)
    }

    /// Parses a sweep from TOML text (`base`: where relative paths start).
    pub fn parse(text: &str, base: &Path, trials_override: Option<usize>) -> Result<Self, SweepError> {
        let file: SweepFile = toml::from_str(text).map_err(|e| SweepError::config("", e.to_string().trim_end()))?;
        Self::from_file(file, base, trials_override)
    }

    fn from_file(f: SweepFile, base: &Path, trials_override: Option<usize>) -> Result<Self, SweepError> {
        let trials = trials_override.unwrap_or(f.trials);
        if trials == 0 || trials > 100_000 {
            let key = if trials_override.is_some() { "--trials" } else { "trials" };
            return Err(SweepError::config(key, format!("must be in 1..=100000, got {trials}")));
        }
        if !f.wind_dir_deg.is_finite() {
            return Err(SweepError::config("wind_dir_deg", "must be a finite angle in degrees"));
        }
        if f.controllers.is_empty() {
            return Err(SweepError::config("controllers", "the sweep needs at least one [[controllers]] entry"));
        }
        let resolve = |p: &PathBuf| if p.is_absolute() { p.clone() } else { base.join(p) };
        let model = match (&f.plant, &f.model) {
            (Some(_), Some(_)) => return Err(SweepError::config("plant", "give plant or model, not both")),
            (Some(p), None) => match p.parse::<PlantSpec>().map_err(|m| SweepError::config("plant", m))? {
                PlantSpec::Path(path) => resolve(&path),
                named => named.model_path(),
            },
            (None, Some(path)) => resolve(path),
            (None, None) => PlantSpec::Physical.model_path(),
        };
        let plant = match f.env {
            EnvKind::Turtle => "none".to_string(),
            EnvKind::Blimp => {
                let m = crate::mujoco::Model::from_xml_path(&model)
                    .map_err(|e| SweepError::config("plant", format!("model {}: {e}", model.display())))?;
                crate::physics::terms::plant_name(&m)
            }
        };
        let mut controllers: Vec<SweepController> = Vec::new();
        for (i, c) in f.controllers.iter().enumerate() {
            let key = format!("controllers[{i}]");
            let name = c.label();
            if name.trim().is_empty() || name.contains(['\n', '\r', '"']) {
                return Err(SweepError::config(
                    &format!("{key}.name"),
                    "must be non-empty, without quotes or newlines",
                ));
            }
            if controllers.iter().any(|o| o.name == name) {
                return Err(SweepError::config(
                    &format!("{key}.name"),
                    format!("'{name}' names two controllers; give each a distinct name"),
                ));
            }
            if c.policy.is_some() && c.train.is_some() {
                return Err(SweepError::config(&key, "give either policy or train, not both"));
            }
            if !c.kind.needs_policy() && (c.policy.is_some() || c.train.is_some()) {
                return Err(SweepError::config(
                    &key,
                    format!(
                        "'{}' is a base controller alone; policy and train go with hinf-ppo, pid-ppo or none",
                        c.kind.as_str()
                    ),
                ));
            }
            if let Some(t) = &c.train {
                if !f.training.contains_key(t) {
                    return Err(SweepError::config(
                        &format!("{key}.train"),
                        format!("no [training.{t}] in this file (have: {})", keys(&f.training)),
                    ));
                }
            }
            if let Some(q) = &c.q {
                check_q(&q.values(&format!("{key}.q"))?, &format!("{key}.q"))?;
            }
            controllers.push(SweepController {
                name,
                kind: c.kind,
                // Neither policy nor train: the bundled agent trained on
                // this sweep's plant.
                policy: c.policy.as_ref().map(resolve).or_else(|| {
                    (c.kind.needs_policy() && c.train.is_none()).then(|| {
                        crate::policy::default_policy_dir(&crate::eval::fly::default_policy_name(f.env, c.kind, &plant))
                    })
                }),
                train: c.train.clone(),
            });
        }
        for (name, t) in &f.training {
            t.validate(&format!("training.{name}"))?;
        }
        let default_group = GroupEntry {
            name: "all".into(),
            controllers: None,
            q: None,
            wind_mps: None,
            buoyancy: None,
            split: Vec::new(),
        };
        let entries = if f.groups.is_empty() { vec![default_group] } else { f.groups.clone() };
        let mut groups = Vec::new();
        for (gi, g) in entries.iter().enumerate() {
            let key = if f.groups.is_empty() { String::new() } else { format!("groups[{gi}]") };
            let sub = |k: &str| if key.is_empty() { k.to_string() } else { format!("{key}.{k}") };
            if g.name.trim().is_empty() || g.name.contains(['\n', '\r', '"']) {
                return Err(SweepError::config(&sub("name"), "must be non-empty, without quotes or newlines"));
            }
            if groups.iter().any(|o: &Group| o.name == g.name) {
                return Err(SweepError::config(&sub("name"), format!("'{}' names two groups", g.name)));
            }
            let axis =
                |own: &Option<Axis>, top: &Option<Axis>, k: &str, default: f64| -> Result<Vec<f64>, SweepError> {
                    match (own, top) {
                        (Some(a), _) => a.values(&sub(k)),
                        (None, Some(a)) => a.values(k),
                        (None, None) => Ok(vec![default]),
                    }
                };
            let q_group = match (&g.q, &f.q) {
                (None, None) => None,
                _ => {
                    let qs = axis(&g.q, &f.q, "q", 1.0)?;
                    check_q(&qs, &if g.q.is_some() { sub("q") } else { "q".to_string() })?;
                    Some(qs)
                }
            };
            let winds = axis(&g.wind_mps, &f.wind_mps, "wind_mps", 0.0)?;
            let buoys = axis(&g.buoyancy, &f.buoyancy, "buoyancy", 1.0)?;
            for (i, w) in winds.iter().enumerate() {
                if *w < 0.0 || *w > 20.0 {
                    return Err(SweepError::config(
                        &format!("{}[{i}]", sub("wind_mps")),
                        format!("a wind speed in [0, 20] m/s, got {}", crate::text::number(*w)),
                    ));
                }
            }
            for (i, b) in buoys.iter().enumerate() {
                if *b <= 0.0 || *b > 2.0 {
                    return Err(SweepError::config(
                        &format!("{}[{i}]", sub("buoyancy")),
                        format!("a buoyancy level in (0, 2], got {}", crate::text::number(*b)),
                    ));
                }
            }
            if f.env == EnvKind::Turtle && (winds != [0.0] || buoys != [1.0]) {
                return Err(SweepError::config(
                    &sub("wind_mps"),
                    "wind and buoyancy apply to the blimp only (turtle: 0 and 1)",
                ));
            }
            let members: Vec<usize> = match &g.controllers {
                None => (0..controllers.len()).collect(),
                Some(names) => {
                    let mut m = Vec::new();
                    for (i, n) in names.iter().enumerate() {
                        match controllers.iter().position(|c| &c.name == n) {
                            Some(ci) if !m.contains(&ci) => m.push(ci),
                            Some(_) => {
                                return Err(SweepError::config(
                                    &format!("{}[{i}]", sub("controllers")),
                                    format!("'{n}' is listed twice"),
                                ))
                            }
                            None => {
                                return Err(SweepError::config(
                                    &format!("{}[{i}]", sub("controllers")),
                                    format!(
                                        "no controller named '{n}' (have: {})",
                                        controllers.iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(", ")
                                    ),
                                ))
                            }
                        }
                    }
                    m
                }
            };
            let mut cells = Vec::new();
            for &ci in &members {
                // Group and top-level q apply to the policy controllers; a
                // base controller flies alone (q = 1) unless its own entry
                // sets q (a zero agent action then weakens it).
                let qs = match (&f.controllers[ci].q, &q_group) {
                    (Some(a), _) => a.values(&format!("controllers[{ci}].q"))?,
                    (None, Some(q)) if controllers[ci].kind.needs_policy() => q.clone(),
                    _ => vec![controllers[ci].kind.default_q()],
                };
                check_q(&qs, &sub("q"))?;
                for &q in &qs {
                    for &wind_mps in &winds {
                        for &buoyancy in &buoys {
                            cells.push(Cell { controller: ci, q, wind_mps, buoyancy });
                        }
                    }
                }
            }
            let mut split = g.split.clone();
            split.sort();
            split.dedup();
            groups.push(Group { name: g.name.clone(), cells, split });
        }
        Ok(Sweep {
            name: f.name.clone().unwrap_or_else(|| "sweep".into()),
            env: f.env,
            protocol: f.protocol,
            trajectory: f.trajectory,
            wind_dir_deg: f.wind_dir_deg,
            trials,
            base_seed: f.base_seed,
            paper_table: f.paper_table,
            b_score_sums: f.b_score_sums,
            model,
            plant,
            controllers,
            groups,
            training: f.training,
        })
    }

    /// Every distinct cell of every group, in canonical order (controller
    /// order of the file, then q, wind, buoyancy ascending). A cell in two
    /// groups is flown once: its trials are the same runs either way.
    pub fn cells(&self) -> Vec<Cell> {
        let mut cells: Vec<Cell> = self.groups.iter().flat_map(|g| g.cells.iter().cloned()).collect();
        cells.sort_by(cell_order);
        cells.dedup();
        cells
    }

    /// All trials in canonical order.
    pub fn trials(&self) -> Vec<TrialSpec> {
        let mut out = Vec::new();
        for cell in self.cells() {
            for trial in 0..self.trials {
                let seed = trial_seed(self.base_seed, self.env, cell.wind_mps, cell.buoyancy, trial);
                out.push(TrialSpec { cell: cell.clone(), trial, seed });
            }
        }
        out
    }

    /// The trials of shard `index` (1-based) of `count`: every count-th
    /// trial of the canonical order, so shards get a mix of cells.
    pub fn shard_trials(&self, shard: Option<Shard>) -> Vec<TrialSpec> {
        let all = self.trials();
        match shard {
            None => all,
            Some(s) => {
                all.into_iter().enumerate().filter(|(i, _)| i % s.count == s.index - 1).map(|(_, t)| t).collect()
            }
        }
    }
}

pub fn cell_order(a: &Cell, b: &Cell) -> std::cmp::Ordering {
    a.controller
        .cmp(&b.controller)
        .then(a.q.total_cmp(&b.q))
        .then(a.wind_mps.total_cmp(&b.wind_mps))
        .then(a.buoyancy.total_cmp(&b.buoyancy))
}

fn check_q(qs: &[f64], key: &str) -> Result<(), SweepError> {
    for (i, q) in qs.iter().enumerate() {
        if !(0.0..=1.0).contains(q) {
            return Err(SweepError::config(
                &format!("{key}[{i}]"),
                format!("q must be in [0, 1], got {}", crate::text::number(*q)),
            ));
        }
    }
    Ok(())
}

fn keys<V>(m: &BTreeMap<String, V>) -> String {
    if m.is_empty() {
        "none".into()
    } else {
        m.keys().cloned().collect::<Vec<_>>().join(", ")
    }
}

/// A trial's seed: a hash of the base seed and the trial's conditions. The
/// controller and q are left out on purpose: every controller of a cell
/// meets the same wind draw and turbulence (common random numbers), which
/// makes the comparison within a row of a table fairer.
pub fn trial_seed(base_seed: u64, env: EnvKind, wind_mps: f64, buoyancy: f64, trial: usize) -> u64 {
    let text = format!("blimpsim-sweep-v1|{base_seed}|{}|{wind_mps}|{buoyancy}|{trial}", env_str(env));
    let digest = Sha256::digest(text.as_bytes());
    u64::from_le_bytes(digest[..8].try_into().expect("8 bytes")) >> 1 // < 2^63: fits every signed reader
}

pub fn env_str(env: EnvKind) -> &'static str {
    match env {
        EnvKind::Blimp => "blimp",
        EnvKind::Turtle => "turtle",
    }
}

/// `--shard I/N`: shard I (1-based) of N.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let err = || format!("--shard takes I/N with 1 <= I <= N (e.g. 2/8), got '{s}'");
        let (i, n) = s.split_once('/').ok_or_else(err)?;
        let index: usize = i.trim().parse().map_err(|_| err())?;
        let count: usize = n.trim().parse().map_err(|_| err())?;
        if count == 0 || index == 0 || index > count {
            return Err(err());
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}
