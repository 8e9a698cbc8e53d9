//! `table.csv` and `table.md`: one row per cell of each group, means over
//! the successful trials, b_score within each comparison set.

use super::config::{BScoreSums, Cell, SplitAxis, Sweep};
use super::paper;
use super::results::{key, TrialRow};
use crate::env::metrics::{b_scores, BScoreWeights, Trial};
use crate::eval::controllers::EnvKind;
use crate::text::{value as fmt, NO_VALUE};
use std::collections::HashMap;
use std::fmt::Write as _;

#[derive(Debug, Clone, PartialEq)]
pub struct TableRow {
    /// The plant flown (the sweep's).
    pub plant: String,
    /// The group, with the split values when the group is split.
    pub group: String,
    /// The group's name alone (paper lookups).
    pub group_name: String,
    pub controller: String,
    pub q: f64,
    pub wind_mps: f64,
    pub buoyancy: f64,
    pub trials: usize,
    pub fails: usize,
    pub t_steps: Option<f64>,
    pub l_m: Option<f64>,
    pub e: Option<f64>,
    pub b_score: Option<f64>,
    pub mean_ground_speed_mps: Option<f64>,
}

pub const CSV_HEADER: &str = "plant,group,controller,q,wind_mps,buoyancy,trials,fails,T_steps,L_m,E,b_score";

/// The table of a sweep from its finished trials (rows of trials not yet
/// run count as neither successes nor failures).
pub fn build(sweep: &Sweep, rows: &[TrialRow]) -> Vec<TableRow> {
    let by_key: HashMap<_, &TrialRow> = rows.iter().map(|r| (r.key(), r)).collect();
    let weights = match sweep.env {
        EnvKind::Blimp => BScoreWeights::BLIMP,
        EnvKind::Turtle => BScoreWeights::TURTLE,
    };
    let mut out = Vec::new();
    for g in &sweep.groups {
        // Comparison sets in order of first appearance.
        let mut sets: Vec<(String, Vec<&Cell>)> = Vec::new();
        for cell in &g.cells {
            let label = split_label(&g.name, &g.split, cell);
            match sets.iter_mut().find(|(l, _)| *l == label) {
                Some((_, v)) => v.push(cell),
                None => sets.push((label, vec![cell])),
            }
        }
        for (label, cells) in sets {
            let name = |c: &Cell| sweep.controllers[c.controller].name.clone();
            let trials: Vec<Vec<&TrialRow>> = cells
                .iter()
                .map(|c| {
                    (0..sweep.trials)
                        .filter_map(|t| by_key.get(&key(&name(c), c.q, c.wind_mps, c.buoyancy, t)).copied())
                        .collect()
                })
                .collect();
            let scored: Vec<Vec<Trial>> = trials
                .iter()
                .map(|ts| {
                    ts.iter()
                        .map(|r| Trial {
                            success: r.success,
                            t_steps: r.t_steps as f64,
                            // A success always has L and E (env::metrics::run_outcome;
                            // results::TrialRow::parse checks it).
                            l_m: r.l_m.unwrap_or(f64::NAN),
                            energy: r.e.unwrap_or(f64::NAN),
                        })
                        .collect()
                })
                .collect();
            let names: Vec<String> = (0..cells.len()).map(|i| i.to_string()).collect();
            let input: Vec<(&str, &[Trial])> =
                names.iter().zip(&scored).map(|(n, t)| (n.as_str(), t.as_slice())).collect();
            let mut scores = b_scores(&input, weights);
            if sweep.b_score_sums == BScoreSums::Means {
                // Each row enters the sums once, by its means over successes.
                let means: Vec<Vec<Trial>> = scores
                    .iter()
                    .map(|s| match (s.mean_t_steps, s.mean_l_m, s.mean_energy) {
                        (Some(t), Some(l), Some(e)) => vec![Trial { success: true, t_steps: t, l_m: l, energy: e }],
                        _ => Vec::new(),
                    })
                    .collect();
                let input: Vec<(&str, &[Trial])> =
                    names.iter().zip(&means).map(|(n, t)| (n.as_str(), t.as_slice())).collect();
                for (s, m) in scores.iter_mut().zip(b_scores(&input, weights)) {
                    s.b_score = m.b_score;
                }
            }
            for ((cell, s), ts) in cells.iter().zip(scores).zip(&trials) {
                let ok: Vec<&&TrialRow> = ts.iter().filter(|r| r.success).collect();
                let speed =
                    (!ok.is_empty()).then(|| ok.iter().map(|r| r.mean_ground_speed_mps).sum::<f64>() / ok.len() as f64);
                out.push(TableRow {
                    plant: sweep.plant.clone(),
                    group: label.clone(),
                    group_name: g.name.clone(),
                    controller: name(cell),
                    q: cell.q,
                    wind_mps: cell.wind_mps,
                    buoyancy: cell.buoyancy,
                    trials: ts.len(),
                    fails: s.failures,
                    t_steps: s.mean_t_steps,
                    l_m: s.mean_l_m,
                    e: s.mean_energy,
                    b_score: s.b_score,
                    mean_ground_speed_mps: speed,
                });
            }
        }
    }
    out
}

fn split_label(group: &str, split: &[SplitAxis], c: &Cell) -> String {
    let mut s = group.to_string();
    for a in split {
        match a {
            SplitAxis::Q => write!(s, " q={}", c.q),
            SplitAxis::WindMps => write!(s, " wind={}", c.wind_mps),
            SplitAxis::Buoyancy => write!(s, " buoyancy={}", c.buoyancy),
        }
        .expect("writing to a String");
    }
    s
}

fn opt(x: Option<f64>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}

fn quote(s: &str) -> String {
    if s.contains([',', '"']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

pub fn to_csv(rows: &[TableRow]) -> String {
    let mut s = format!("{CSV_HEADER}\n");
    for r in rows {
        writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{}",
            quote(&r.plant),
            quote(&r.group),
            quote(&r.controller),
            r.q,
            r.wind_mps,
            r.buoyancy,
            r.trials,
            r.fails,
            opt(r.t_steps),
            opt(r.l_m),
            opt(r.e),
            opt(r.b_score)
        )
        .expect("writing to a String");
    }
    s
}

/// The markdown tables: one per comparison set; with `paper_table`, the
/// paper's numbers beside ours ("ours / paper").
pub fn to_markdown(sweep: &Sweep, rows: &[TableRow], expected_trials: usize, done_trials: usize) -> String {
    let mut s = String::new();
    let env = super::config::env_str(sweep.env);
    writeln!(s, "# Sweep {}\n", sweep.name).unwrap();
    writeln!(
        s,
        "{env}, plant {}, protocol {}, {} trial(s) per cell, base seed {}; {done_trials} of {expected_trials} trials done. \
         T, L, E are means over the successful trials; fails counts the others.\n",
        sweep.plant,
        sweep.protocol.as_str(),
        sweep.trials,
        sweep.base_seed
    )
    .unwrap();
    let with_paper = sweep.paper_table;
    let turtle = sweep.env == EnvKind::Turtle;
    let mut current = None;
    for (i, r) in rows.iter().enumerate() {
        if current != Some(&r.group) {
            current = Some(&r.group);
            writeln!(s, "## {}\n", r.group).unwrap();
            let mut head = String::from("| controller | q | wind m/s | buoyancy | trials | fails | T | ");
            if !turtle {
                head.push_str("L m | ");
            }
            head.push_str("E | b_score |");
            if with_paper.is_some() {
                head.push_str(" paper T | ");
                if !turtle {
                    head.push_str("paper L | ");
                }
                head.push_str("paper E | paper b | paper fails |");
            }
            let cols = head.matches('|').count() - 1;
            writeln!(s, "{head}\n|{}", "---|".repeat(cols)).unwrap();
        }
        write!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | ",
            r.controller,
            r.q,
            r.wind_mps,
            r.buoyancy,
            r.trials,
            r.fails,
            fmt(r.t_steps, 0)
        )
        .unwrap();
        if !turtle {
            write!(s, "{} | ", fmt(r.l_m, 2)).unwrap();
        }
        write!(s, "{} | {} |", fmt(r.e, 4), fmt(r.b_score, 2)).unwrap();
        if let Some(t) = with_paper {
            match paper::lookup(t, &r.group_name, &r.controller, r.q, r.wind_mps, r.buoyancy) {
                Some(p) => {
                    write!(s, " {} | ", p.t_steps).unwrap();
                    if !turtle {
                        write!(s, "{} | ", fmt(p.l_m, 2)).unwrap();
                    }
                    let fails = p.fails.map(|f| f.to_string()).unwrap_or_else(|| NO_VALUE.into());
                    write!(s, "{} | {:.2} | {fails} |", p.e, p.b_score).unwrap();
                }
                None => {
                    let n = if turtle { 4 } else { 5 };
                    write!(s, "{}", format!(" {NO_VALUE} |").repeat(n)).unwrap();
                }
            }
        }
        s.push('\n');
        if rows.get(i + 1).is_none_or(|n| n.group != r.group) {
            s.push('\n');
        }
    }
    if let Some(t) = with_paper {
        writeln!(s, "Notes:\n").unwrap();
        for n in paper::notes(t) {
            writeln!(s, "- {n}").unwrap();
        }
    }
    s
}
