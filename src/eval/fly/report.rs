//! The summary of one flight, as `--json` prints it and as a table.

use super::options::Protocol;
use crate::text::value as fmt_value;
use serde::{Deserialize, Serialize};

/// The summary of one flight (`--json` prints exactly this).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlyReport {
    pub env: String,
    /// Blimp: the plant flown (what its model declares).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant: Option<String>,
    /// Blimp: buoyancy minus weight at the start, N (up positive): what the
    /// buoyancy level applied under the protocol's rule.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub net_vertical_force_n: Option<f64>,
    pub controller: String,
    pub q: f64,
    pub wind_mps: f64,
    pub buoyancy: f64,
    pub seed: u64,
    pub success: bool,
    pub fail_reason: Option<String>,
    /// Blimp: waypoint hits.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hits: Option<usize>,
    /// Turtle: goals reached (of `goals_of`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goals: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goals_of: Option<usize>,
    #[serde(rename = "T_steps")]
    pub t_steps: u64,
    /// L and E over the measured window; None (JSON null) when the window
    /// is empty (fewer hits than it starts at), as `replay` reports them.
    #[serde(rename = "L_m")]
    pub l_m: Option<f64>,
    #[serde(rename = "E")]
    pub e: Option<f64>,
    pub sim_time_s: f64,
    /// Blimp: the protocol, the mean wind actually applied (drawn under the
    /// paper protocol), and figures of the flown path over the whole run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub protocol: Option<Protocol>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wind_mean_mps: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_ground_speed_mps: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub altitude_min_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub altitude_max_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub waypoints: Option<Vec<[f64; 3]>>,
}

impl std::fmt::Display for FlyReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let outcome = if self.success {
            "success".to_string()
        } else {
            format!("FAILED: {}", self.fail_reason.as_deref().unwrap_or("unknown"))
        };
        writeln!(f, "{} / {} (q = {}), seed {}", self.env, self.controller, self.q, self.seed)?;
        if self.env == "blimp" {
            let protocol = self.protocol.map(Protocol::as_str).unwrap_or("?");
            writeln!(f, "plant        {}", self.plant.as_deref().unwrap_or("?"))?;
            writeln!(f, "conditions   wind {} m/s, buoyancy {}, protocol {protocol}", self.wind_mps, self.buoyancy)?;
            if let Some(n) = self.net_vertical_force_n {
                writeln!(f, "net lift     {n:+.2} N (buoyancy - weight at the start)")?;
            }
            if let Some(w) = self.wind_mean_mps {
                writeln!(f, "mean wind    ({:.3}, {:.3}, {:.3}) m/s", w[0], w[1], w[2])?;
            }
        }
        writeln!(f, "outcome      {outcome}")?;
        if let Some(h) = self.hits {
            writeln!(f, "hits         {h}")?;
        }
        if let (Some(g), Some(of)) = (self.goals, self.goals_of) {
            writeln!(f, "goals        {g} of {of}")?;
        }
        writeln!(f, "T            {} control steps", self.t_steps)?;
        let unit = if self.l_m.is_some() { " m" } else { "" };
        writeln!(f, "L            {}{unit}", fmt_value(self.l_m, 2))?;
        writeln!(f, "E            {}", fmt_value(self.e, 4))?;
        if let Some(v) = self.mean_ground_speed_mps {
            writeln!(f, "ground speed {v:.2} m/s (mean)")?;
        }
        if let (Some(lo), Some(hi)) = (self.altitude_min_m, self.altitude_max_m) {
            writeln!(f, "altitude     {lo:.1} .. {hi:.1} m")?;
        }
        write!(f, "sim time     {:.1} s", self.sim_time_s)
    }
}
