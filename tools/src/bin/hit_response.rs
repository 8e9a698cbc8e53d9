//! The timing of the turn after each waypoint hit of a coil flight, from
//! its 10 Hz positions and rudder: how many rows after the hit the course
//! rate of the measured point dips deepest (the tail swings out before the
//! vehicle turns) and when the dip first reaches half that depth, averaged
//! over the hits after the first. Compares a logged flight with a simulated
//! one (`dump_flight` writes the logs' columns); the gazebo plant's
//! `actuator_latency_s` was identified by this (docs/physics.md).
//!
//! cargo run --release -p blimpsim-tools --bin hit_response -- FLIGHT.csv...

use anyhow::{bail, Result};
use blimpsim::eval::identify::{read_gazebo_csv, Sample};

/// Rows after a hit searched for the dip.
const WINDOW_ROWS: usize = 12;

/// (rows to the deepest dip, rows to half its depth) of each hit.
fn dips(s: &[Sample]) -> Vec<(usize, usize)> {
    let hits: Vec<usize> = (1..s.len()).filter(|&i| s[i].goal_m != s[i - 1].goal_m).collect();
    let mut out = Vec::new();
    for &h in hits.iter().skip(1) {
        if h + WINDOW_ROWS + 3 >= s.len() {
            continue;
        }
        let sign = s[h..h + 10].iter().map(|x| x.command[0]).sum::<f64>().signum();
        if sign == 0.0 {
            continue;
        }
        // Course at rows h-1 ..= h+WINDOW from central differences, unwrapped.
        let mut course: Vec<f64> = Vec::new();
        for i in h - 1..=h + WINDOW_ROWS {
            let (a, b) = (s[i - 1].position_m, s[i + 1].position_m);
            let mut c = (b[1] - a[1]).atan2(b[0] - a[0]);
            if let Some(&prev) = course.last() {
                c -= std::f64::consts::TAU * ((c - prev) / std::f64::consts::TAU).round();
            }
            course.push(c);
        }
        let n = course.len();
        // Course rate, deg per row, the way the rudder turns.
        let rate: Vec<f64> = (0..n)
            .map(|i| {
                let d = match i {
                    0 => course[1] - course[0],
                    i if i == n - 1 => course[n - 1] - course[n - 2],
                    i => (course[i + 1] - course[i - 1]) / 2.0,
                };
                sign * d.to_degrees()
            })
            .collect();
        let k = (1..n).fold(1, |k, i| if rate[i] < rate[k] { i } else { k });
        let onset = (1..n).find(|&i| rate[i] < 0.5 * rate[k]).unwrap_or(1);
        out.push((k - 1, onset - 1));
    }
    out
}

fn main() -> Result<()> {
    let paths: Vec<String> = std::env::args().skip(1).collect();
    if paths.is_empty() {
        bail!("usage: hit_response FLIGHT.csv...");
    }
    println!("{:<40} {:>5} {:>14} {:>16}", "flight", "hits", "deepest, rows", "half depth, rows");
    for p in &paths {
        let d = dips(&read_gazebo_csv(std::path::Path::new(p))?);
        if d.is_empty() {
            bail!("{p}: no waypoint hit with {WINDOW_ROWS} rows after it");
        }
        let mean = |f: fn(&(usize, usize)) -> usize| d.iter().map(f).sum::<usize>() as f64 / d.len() as f64;
        println!("{:<40} {:>5} {:>14.2} {:>16.2}", p, d.len(), mean(|x| x.0), mean(|x| x.1));
    }
    Ok(())
}
