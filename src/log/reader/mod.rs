//! [`read_log`]: reads a run log back, telling a truncated file (a killed
//! writer) from a damaged one.
//!
//! - **Truncated**: the file ends inside a record (a killed writer leaves a
//!   chunk whose length is still the placeholder) or before its footer, and
//!   nothing after that point is readable. Every complete chunk is read and
//!   the log comes back with `truncated = true`.
//! - **Damaged**: a chunk fails its CRC or decompression, a record is
//!   malformed, a length field points past the end of a complete file, or
//!   the data-section or summary CRC does not match. The damaged chunk is
//!   skipped and named (offset and reason) in [`RunLog::damage`], and the
//!   reading goes on with the intact chunks after it.
//!
//! The outer record framing is parsed here by hand, because the `mcap`
//! crate's readers stop at the first bad record. Each chunk is then checked
//! and opened by the crate's `sans_io::LinearReader` (CRC, decompression,
//! inner records), and single records are parsed with `mcap::parse_record`.
//!
//! The walk:
//! 1. record by record from the start magic, as long as every record checks out;
//! 2. after a failure the next record boundary is not trusted: the reader
//!    searches forward byte by byte for the next chunk that passes its CRC
//!    (or the metadata record, the data-end record, the footer), so one bad
//!    length field cannot make it jump over intact chunks;
//! 3. after any damage or a cut, the bytes outside the chunks read are
//!    searched for every chunk that passes its CRC: a damaged record
//!    between chunks (none of them carries a check) can frame its way past
//!    an intact chunk, and each intact chunk must be read;
//! 4. the summary section, when its CRC holds (found through the footer, or
//!    right after the data-end record when inserted or deleted bytes moved
//!    it), supplies the channel definitions (the chunk holding them may be
//!    the damaged one) and its chunk index: an indexed chunk the walk missed
//!    is read at its indexed offset or reported as skipped.
//!
//! Never panics on any input: every offset is checked and every length bounded.
//!
//! Stages: `scan` walks the bytes (framing, chunks, damage, summary),
//! `decode` puts the intact messages back together into steps, and
//! [`read_log_bytes`] here checks the steps' continuity and builds the [`RunLog`].

mod decode;
mod scan;

use super::schema;
use super::types::{Damage, RunLog, StepRange, StepRecord};
use super::{LogError, METADATA_NAME};
use decode::Collector;
use scan::{Inner, Unit, Walk, MCAP_MAGIC};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// Reads the log at `path`.
///
/// A file that ends early (a killed run) is read up to its last complete
/// chunk and comes back with `truncated = true`. A damaged file (CRC
/// mismatch, bad compression, malformed records) comes back with the
/// intact chunks and the damage named in [`RunLog::damage`]. Everything
/// else that is not a blimpsim log (missing or empty file, not MCAP, no or
/// bad `blimpsim.run` metadata, malformed messages in a chunk that passed
/// its CRC) is an error. Never panics on any input.
pub fn read_log(path: impl AsRef<Path>) -> Result<RunLog, LogError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| LogError::Io { path: path.to_path_buf(), source })?;
    read_log_bytes(&bytes).map_err(|e| e.with_path(path))
}

/// [`read_log`] on bytes already in memory.
pub fn read_log_bytes(bytes: &[u8]) -> Result<RunLog, LogError> {
    if bytes.is_empty() {
        return Err(LogError::Empty);
    }
    if bytes.len() < MCAP_MAGIC.len() || &bytes[..MCAP_MAGIC.len()] != MCAP_MAGIC {
        return Err(LogError::NotMcap);
    }

    let mut walk = Walk::new(bytes);
    walk.run();
    // Our writer puts every message and channel in a chunk: records at the
    // top level of a chunked file can only be damage framed as records.
    let chunked = walk.units.values().any(|u| matches!(u, Unit::Chunk(_) | Unit::Lost));
    let loose = walk.units.values().filter(|u| matches!(u, Unit::Loose(_))).count();
    if chunked && loose > 0 {
        walk.units.retain(|_, u| !matches!(u, Unit::Loose(_)));
        walk.other.push(format!("{loose} record(s) outside any chunk (damage framed as records) ignored"));
    }
    if walk.truncated || !walk.skipped.is_empty() || !walk.other.is_empty() || walk.data_crc_note.is_some() {
        walk.rescan();
    }
    if let Some(note) = walk.data_crc_note.take() {
        if walk.skipped.is_empty() && walk.other.is_empty() {
            walk.other.push(note);
        }
    }
    let summary_channels = walk.summary();
    let truncated = walk.truncated;
    let mut damage = Damage { skipped_chunks: walk.skipped, other: walk.other, missing_steps: Vec::new() };
    let damaged = damage.is_damaged();

    let mut c = Collector {
        channels: HashMap::new(),
        steps: BTreeMap::new(),
        events: Vec::new(),
        metadata: None,
        lost_chunks: 0,
    };
    for (name, map) in &walk.metadata {
        c.metadata(name, map);
    }
    for def in &summary_channels {
        c.channel(def)?;
    }
    for unit in walk.units.values() {
        let items: &[Inner] = match unit {
            Unit::Chunk(items) => items,
            Unit::Loose(i) => std::slice::from_ref(i),
            Unit::Lost => &[],
        };
        for i in items {
            if let Inner::Channel(def) = i {
                c.channel(def)?;
            }
        }
    }
    let any_data = !walk.units.is_empty();
    for unit in walk.units.into_values() {
        let items = match unit {
            Unit::Chunk(items) => items,
            Unit::Loose(i) => vec![i],
            Unit::Lost => {
                c.lost_chunks += 1;
                continue;
            }
        };
        for i in items {
            if let Inner::Message { channel_id, sequence, data } = i {
                c.message(channel_id, sequence, &data, damaged)?;
            }
        }
    }

    let metadata = match c.metadata {
        Some(Ok(m)) => m,
        Some(Err(detail)) => return Err(LogError::BadMetadata(detail)),
        None if damaged && any_data => {
            return Err(LogError::Corrupt(format!("no readable {METADATA_NAME:?} metadata record ({damage})")))
        }
        None if truncated && c.channels.is_empty() => return Err(LogError::TruncatedBeforeMetadata),
        None => return Err(LogError::MissingMetadata),
    };

    let mut steps = Vec::with_capacity(c.steps.len());
    let mut waypoints: Option<(Vec<[f64; 3]>, usize)> = None;
    let mut expected_next: Option<u64> = None;
    let mut unknown_waypoints = 0usize;
    let n_partial = c.steps.len();
    for (i, (k, p)) in c.steps.into_iter().enumerate() {
        let p = match p.complete() {
            Ok(p) => p,
            // Chunks end on step boundaries, so only a damaged file has a
            // partial step; after a truncation, drop the partial tail.
            Err(_) if truncated && i + 1 == n_partial => break,
            Err(channel) if damaged => {
                damage.other.push(format!("step {k} has no message on {channel}; dropped"));
                continue;
            }
            Err(channel) => return Err(LogError::Inconsistent(format!("step {k} has no message on {channel}"))),
        };
        if let Some(e) = expected_next {
            if k != e {
                if !damaged {
                    return Err(LogError::Inconsistent(format!("steps jump from {} to {k}", e - 1)));
                }
                damage.missing_steps.push(StepRange { first: e, last: Some(k - 1) });
            }
        }
        expected_next = Some(k + 1);
        if let Some(w) = p.waypoints {
            waypoints = Some((w, p.lost_before));
        }
        let wps = match &waypoints {
            // A list from before a skipped chunk may have changed inside it.
            Some((w, lost)) if *lost == p.lost_before => w.clone(),
            _ if damaged => {
                unknown_waypoints += 1;
                Vec::new()
            }
            _ => {
                return Err(LogError::Inconsistent(format!("step {k} comes before any {} message", schema::WAYPOINTS)))
            }
        };
        let st = p.state;
        steps.push(StepRecord {
            step: k,
            time_s: st.time_s,
            position_m: p.tf.0,
            quat_wxyz: p.tf.1,
            velocity_world_mps: st.velocity_world_mps,
            observation: p.observation,
            action: p.action,
            base_command: p.base_command,
            q: p.q,
            mixed: p.mixed,
            reward: p.reward,
            wind_world_mps: p.wind,
            buoyancy_level: p.buoyancy,
            active_waypoint: st.active_waypoint,
            active_waypoint_m: st.active_waypoint_m,
            distance_to_waypoint_m: st.distance_to_waypoint_m,
            waypoints_m: wps,
            servo_angles: p.servos,
        });
    }
    if unknown_waypoints > 0 {
        damage.other.push(format!(
            "{unknown_waypoints} step(s) read with an empty waypoint list: their {} message was in a skipped chunk",
            schema::WAYPOINTS
        ));
    }
    if !damage.skipped_chunks.is_empty() && steps.first().is_some_and(|s| s.step > 0) {
        let first = steps[0].step;
        damage.missing_steps.insert(0, StepRange { first: 0, last: Some(first - 1) });
    }

    let mut events = c.events;
    if truncated {
        // Events written just before the step that opened the lost chunk
        // belong to a step that is gone.
        let end = steps.last().map(|s| s.step + 1).unwrap_or(0);
        events.retain(|e| e.step < end);
    }
    Ok(RunLog { metadata, steps, events, truncated, damage })
}
