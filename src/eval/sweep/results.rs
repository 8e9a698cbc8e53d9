//! `results.csv`: one row per finished trial, appended and flushed as each
//! trial ends, read back to resume a sweep or to merge shards.

use super::SweepError;
use std::io::Write;
use std::path::Path;

pub const HEADER: &str = "plant,controller,q,wind_mps,wind_x_mps,wind_y_mps,wind_z_mps,buoyancy,trial,seed,success,\
fail_reason,T_steps,L_m,E,mean_ground_speed_mps";

/// One finished trial.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialRow {
    /// The plant flown (what its model declares).
    pub plant: String,
    pub controller: String,
    pub q: f64,
    pub wind_mps: f64,
    /// The mean wind actually applied, world frame, m/s.
    pub wind_vector_mps: [f64; 3],
    pub buoyancy: f64,
    pub trial: usize,
    pub seed: u64,
    pub success: bool,
    pub fail_reason: String,
    pub t_steps: u64,
    /// L and E, None when nothing was measured (an empty cell in the file).
    pub l_m: Option<f64>,
    pub e: Option<f64>,
    pub mean_ground_speed_mps: f64,
}

/// A trial's identity within a sweep.
pub type TrialKey = (String, u64, u64, u64, usize);

/// Floats enter keys by their bits: values are read back exactly as written.
pub fn key(controller: &str, q: f64, wind_mps: f64, buoyancy: f64, trial: usize) -> TrialKey {
    (controller.to_string(), q.to_bits(), wind_mps.to_bits(), buoyancy.to_bits(), trial)
}

impl TrialRow {
    pub fn key(&self) -> TrialKey {
        key(&self.controller, self.q, self.wind_mps, self.buoyancy, self.trial)
    }

    /// The CSV line, with its newline. f64 Display is the shortest text
    /// that parses back to the same value, so a row survives a round trip
    /// byte for byte. L and E without a value are empty cells (what CSV
    /// readers such as pandas and R take for missing).
    pub fn to_line(&self) -> String {
        let w = self.wind_vector_mps;
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            quote(&self.plant),
            quote(&self.controller),
            self.q,
            self.wind_mps,
            w[0],
            w[1],
            w[2],
            self.buoyancy,
            self.trial,
            self.seed,
            self.success,
            quote(&self.fail_reason),
            self.t_steps,
            cell(self.l_m),
            cell(self.e),
            self.mean_ground_speed_mps
        )
    }

    pub fn parse(line: &str) -> Result<Self, String> {
        let all = split(line)?;
        if all.len() != 16 {
            return Err(format!("expected 16 fields, found {}", all.len()));
        }
        let plant = all[0].clone();
        let f = &all[1..];
        let num = |i: usize, name: &str| -> Result<f64, String> {
            f[i].parse::<f64>().map_err(|_| format!("{name} '{}' is not a number", f[i]))
        };
        let maybe = |i: usize, name: &str| -> Result<Option<f64>, String> {
            if f[i].is_empty() {
                Ok(None)
            } else {
                num(i, name).map(Some)
            }
        };
        let int = |i: usize, name: &str| -> Result<u64, String> {
            f[i].parse::<u64>().map_err(|_| format!("{name} '{}' is not a non-negative integer", f[i]))
        };
        let success = match f[9].as_str() {
            "true" => true,
            "false" => false,
            other => return Err(format!("success '{other}' is not true or false")),
        };
        let (l_m, e) = (maybe(12, "L_m")?, maybe(13, "E")?);
        if success && (l_m.is_none() || e.is_none()) {
            return Err("a successful trial has L_m and E (only a failed one may leave them empty)".into());
        }
        Ok(TrialRow {
            plant,
            controller: f[0].clone(),
            q: num(1, "q")?,
            wind_mps: num(2, "wind_mps")?,
            wind_vector_mps: [num(3, "wind_x_mps")?, num(4, "wind_y_mps")?, num(5, "wind_z_mps")?],
            buoyancy: num(6, "buoyancy")?,
            trial: int(7, "trial")? as usize,
            seed: int(8, "seed")?,
            success,
            fail_reason: f[10].clone(),
            t_steps: int(11, "T_steps")?,
            l_m,
            e,
            mean_ground_speed_mps: num(14, "mean_ground_speed_mps")?,
        })
    }
}

/// A figure's cell: its shortest round-trip text, empty without a value.
fn cell(x: Option<f64>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}

fn quote(s: &str) -> String {
    let s = s.replace(['\n', '\r'], " ");
    if s.contains([',', '"']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s
    }
}

/// Splits one CSV line (RFC 4180 quoting, no newlines inside fields).
fn split(line: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut field = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    let mut at_start = true;
    while let Some(c) = chars.next() {
        if quoted {
            if c == '"' {
                if chars.peek() == Some(&'"') {
                    field.push('"');
                    chars.next();
                } else {
                    quoted = false;
                    if !matches!(chars.peek(), None | Some(',')) {
                        return Err("text after a closing quote".into());
                    }
                }
            } else {
                field.push(c);
            }
        } else if c == ',' {
            out.push(std::mem::take(&mut field));
            at_start = true;
            continue;
        } else if c == '"' && at_start {
            quoted = true;
        } else {
            field.push(c);
        }
        at_start = false;
    }
    if quoted {
        return Err("unterminated quote".into());
    }
    out.push(field);
    Ok(out)
}

/// What a results file held.
#[derive(Debug, Default)]
pub struct ReadResults {
    pub rows: Vec<(usize, TrialRow)>,
    /// A last line without its newline (a sweep killed mid-write), dropped.
    pub truncated_line: Option<usize>,
    /// Byte length of the complete lines (where appending may resume).
    pub good_len: u64,
}

/// Reads a results file. A last line without a newline is reported as
/// truncated and dropped; any other bad line is an error naming it.
pub fn read(path: &Path) -> Result<ReadResults, SweepError> {
    let text = std::fs::read(path).map_err(|e| SweepError::io(path, e))?;
    let text = String::from_utf8(text).map_err(|e| SweepError::Results {
        file: path.display().to_string(),
        line: 0,
        message: format!("not UTF-8 text ({e})"),
    })?;
    let bad = |line: usize, message: String| SweepError::Results { file: path.display().to_string(), line, message };
    let mut out = ReadResults::default();
    let complete_len = text.rfind('\n').map(|i| i + 1).unwrap_or(0);
    out.good_len = complete_len as u64;
    let (complete, rest) = text.split_at(complete_len);
    let mut lines = complete.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h == HEADER => {}
        Some((_, h)) => {
            return Err(bad(1, format!("the header is '{h}', expected '{HEADER}'")));
        }
        None => {
            if !rest.is_empty() {
                out.truncated_line = Some(1);
            }
            return Ok(out);
        }
    }
    for (i, line) in lines {
        let row = TrialRow::parse(line).map_err(|m| bad(i + 1, m))?;
        out.rows.push((i + 1, row));
    }
    if !rest.is_empty() {
        out.truncated_line = Some(complete.lines().count() + 1);
    }
    Ok(out)
}

/// Writes a whole results file (header + rows) atomically: a temporary
/// file renamed over the old one, so a crash leaves one or the other.
pub fn write_all(path: &Path, rows: &[TrialRow]) -> Result<(), SweepError> {
    let mut text = String::with_capacity(HEADER.len() + 1 + rows.len() * 120);
    text.push_str(HEADER);
    text.push('\n');
    for r in rows {
        text.push_str(&r.to_line());
    }
    write_atomic(path, text.as_bytes())
}

pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SweepError> {
    let tmp = path.with_extension(format!("tmp-{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(|e| SweepError::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| SweepError::io(path, e))
}

/// The append-only results file of a running sweep.
pub struct Appender {
    file: std::fs::File,
    path: std::path::PathBuf,
}

impl Appender {
    /// Opens `path` for appending at `good_len` (dropping a truncated tail),
    /// writing the header first when the file is new or empty.
    pub fn open(path: &Path, good_len: Option<u64>) -> Result<Self, SweepError> {
        let io = |e| SweepError::io(path, e);
        let mut file = std::fs::OpenOptions::new().create(true).append(true).open(path).map_err(io)?;
        let len = file.metadata().map_err(io)?.len();
        let keep = good_len.unwrap_or(0);
        if keep < len {
            file.set_len(keep).map_err(io)?;
        }
        if keep == 0 {
            file.write_all(format!("{HEADER}\n").as_bytes()).map_err(io)?;
            file.flush().map_err(io)?;
        }
        Ok(Self { file, path: path.to_path_buf() })
    }

    /// Appends one row in a single write and flushes it to the OS.
    pub fn append(&mut self, row: &TrialRow) -> Result<(), SweepError> {
        let io = |e| SweepError::io(&self.path, e);
        self.file.write_all(row.to_line().as_bytes()).map_err(io)?;
        self.file.flush().map_err(io)
    }
}
