//! Damaged logs are told from truncated ones: bytes flipped, deleted and
//! inserted at random positions of real logs (seeded) never panic the
//! reader, always read as damaged (never as complete or merely truncated),
//! and every chunk the damage did not touch comes back message for message.

use crate::common::log::write_synthetic;
use blimpsim::log::*;
use rand::{Rng, SeedableRng};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    crate::common::tmp_in("blimpsim-log-damage", name)
}

/// A chunk of the intact file: its byte range and the steps it holds.
struct ChunkInfo {
    start: usize,
    end: usize,
    steps: BTreeSet<u64>,
}

struct Original {
    bytes: Vec<u8>,
    log: RunLog,
    chunks: Vec<ChunkInfo>,
}

impl Original {
    fn write(name: &str, env: EnvKind, seed: u64, steps: u64) -> Original {
        let path = tmp(name);
        write_synthetic(&path, env, seed, Some(steps), LogOptions::default(), 0, |_| true).unwrap();
        Original::of_file(&path)
    }

    fn of_file(path: &Path) -> Original {
        let bytes = std::fs::read(path).unwrap();
        let log = read_log_bytes(&bytes).unwrap();
        assert_eq!(log.integrity(), Integrity::Complete);
        // The chunk map comes from the mcap crate's own reader, not ours.
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let state_id = summary.channels.values().find(|c| c.topic == schema::STATE).unwrap().id;
        let mut chunks: Vec<ChunkInfo> = summary
            .chunk_indexes
            .iter()
            .map(|ci| {
                let steps = summary
                    .stream_chunk(&bytes, ci)
                    .unwrap()
                    .map(|m| m.unwrap())
                    .filter(|m| m.channel.id == state_id)
                    .map(|m| m.sequence as u64)
                    .collect();
                let start = ci.chunk_start_offset as usize;
                ChunkInfo { start, end: start + ci.chunk_length as usize, steps }
            })
            .collect();
        chunks.sort_by_key(|c| c.start);
        assert!(chunks.len() > 10, "{} chunks", chunks.len());
        Original { bytes, log, chunks }
    }

    fn step(&self, k: u64) -> &StepRecord {
        &self.log.steps[k as usize]
    }
}

#[derive(Debug, Clone, Copy)]
enum Mutation {
    Flip { at: usize, bit: u8 },
    Delete { at: usize, n: usize },
    Insert { at: usize, n: usize },
}

impl Mutation {
    fn apply(self, bytes: &[u8], rng: &mut impl Rng) -> Vec<u8> {
        let mut b = bytes.to_vec();
        match self {
            Mutation::Flip { at, bit } => b[at] ^= 1 << bit,
            Mutation::Delete { at, n } => {
                b.drain(at..(at + n).min(bytes.len()));
            }
            Mutation::Insert { at, n } => {
                let junk: Vec<u8> = (0..n).map(|_| rng.random()).collect();
                b.splice(at..at, junk);
            }
        }
        b
    }

    /// True when the mutation leaves the bytes `start..end` of the original intact.
    fn spares(self, start: usize, end: usize) -> bool {
        match self {
            Mutation::Flip { at, .. } => at < start || at >= end,
            Mutation::Delete { at, n } => at + n <= start || at >= end,
            Mutation::Insert { at, .. } => at <= start || at >= end,
        }
    }

    fn at(self) -> usize {
        match self {
            Mutation::Flip { at, .. } | Mutation::Delete { at, .. } | Mutation::Insert { at, .. } => at,
        }
    }
}

#[derive(Debug, Default)]
struct Tally {
    cases: usize,
    damaged: usize,
    damaged_and_truncated: usize,
    /// Clean errors (damage in the header or metadata record).
    errors: usize,
    chunks_skipped: usize,
    unseen_harmless: usize,
    /// Cases that damaged a chunk's compressed data (each asserted skipped).
    data_hits: usize,
}

/// Opcode, length, start and end time, sizes, CRC and "zstd" of a chunk record.
const CHUNK_HEADER_BYTES: usize = 9 + 8 + 8 + 8 + 4 + (4 + 4) + 8;

/// Reads `mutated` and checks it against `orig`: no panic; damaged (and
/// truncated when `cut` says the original was cut); every chunk the mutation
/// spared (and that lies before the cut) recovered exactly; nothing
/// recovered that was not written.
fn check(orig: &Original, mutated: &[u8], m: Mutation, cut: Option<usize>, tally: &mut Tally) {
    tally.cases += 1;
    let read =
        std::panic::catch_unwind(|| read_log_bytes(mutated)).unwrap_or_else(|_| panic!("{m:?}: the reader panicked"));
    let first_chunk = orig.chunks[0].start;
    let log = match read {
        Ok(log) => log,
        Err(e) => {
            // Only damage to the header or the metadata record (which no
            // chunk CRC covers) may leave nothing to read; in a truncated
            // file (no summary to repeat them) also damage to the chunk
            // holding the channel definitions.
            let fatal_end = if cut.is_some() { orig.chunks[0].end } else { first_chunk };
            assert!(m.at() < fatal_end, "{m:?}: error though the metadata and channels are intact: {e}");
            assert!(
                matches!(e.kind(), LogError::BadMetadata(_) | LogError::Corrupt(_) | LogError::MissingMetadata),
                "{m:?}: {e}"
            );
            tally.errors += 1;
            return;
        }
    };
    let all_back = orig
        .chunks
        .iter()
        .filter(|c| cut.is_none_or(|cut| c.end <= cut))
        .all(|c| c.steps.iter().all(|k| log.steps.iter().any(|s| s.step == *k)));
    if cut.is_some() && all_back && log.integrity() == Integrity::Truncated {
        // A truncated file has no data-section CRC: damage to a field no
        // chunk CRC covers (chunk times, message indexes) that lost nothing
        // goes unseen.
        tally.unseen_harmless += 1;
    } else {
        assert_eq!(log.integrity(), Integrity::Damaged, "{m:?}: damage not reported: {:?}", log.damage);
    }
    assert_eq!(log.truncated, cut.is_some(), "{m:?}: truncated? {:?}", log.damage);
    if m.spares(8, first_chunk) {
        assert_eq!(log.metadata, orig.log.metadata, "{m:?}");
    }
    // Nothing that was not written.
    let got: BTreeMap<u64, &StepRecord> = log.steps.iter().map(|s| (s.step, s)).collect();
    for s in &log.steps {
        assert_eq!(s, orig.step(s.step), "{m:?}: step {} differs from the written one", s.step);
    }
    for e in &log.events {
        assert!(orig.log.events.contains(e), "{m:?}: event {e:?} was never written");
    }
    // Every spared chunk's steps and events are back.
    let mut lost_steps = false;
    for c in &orig.chunks {
        let whole = cut.is_none_or(|cut| c.end <= cut);
        if !whole {
            continue;
        }
        if m.spares(c.start, c.end) {
            for k in &c.steps {
                assert!(
                    got.contains_key(k),
                    "{m:?}: step {k} of the intact chunk at {} lost: {:?}",
                    c.start,
                    log.damage
                );
            }
            for e in orig.log.events.iter().filter(|e| c.steps.contains(&e.step)) {
                assert!(log.events.contains(e), "{m:?}: event {e:?} of an intact chunk lost");
            }
        } else {
            let lost = c.steps.iter().any(|k| !got.contains_key(k));
            // Damage to the compressed data (past the chunk's 61-byte header,
            // whose time fields no CRC covers) always costs the chunk.
            if !m.spares(c.start + CHUNK_HEADER_BYTES, c.end) && !c.steps.is_empty() {
                assert!(lost, "{m:?}: the damaged chunk at {} was not skipped: {:?}", c.start, log.damage);
                tally.data_hits += 1;
            }
            lost_steps |= lost;
        }
    }
    if lost_steps {
        assert!(!log.damage.skipped_chunks.is_empty(), "{m:?}: steps lost but no chunk named: {:?}", log.damage);
        assert!(summarize(&log).partial());
    }
    for s in &log.damage.skipped_chunks {
        assert!(!s.reason.is_empty() && (s.offset as usize) < mutated.len(), "{m:?}: {s:?}");
    }
    tally.chunks_skipped += log.damage.skipped_chunks.len();
    if log.truncated {
        tally.damaged_and_truncated += 1;
    } else {
        tally.damaged += 1;
    }
}

fn random_mutation(rng: &mut impl Rng, len: usize, kind: usize) -> Mutation {
    let at = rng.random_range(8..len);
    match kind % 3 {
        0 => Mutation::Flip { at, bit: rng.random_range(0..8) },
        // Not the last bytes: a file missing its tail is a truncated one.
        1 => Mutation::Delete { at: at.min(len - 12), n: rng.random_range(1..4) },
        _ => Mutation::Insert { at, n: rng.random_range(1..4) },
    }
}

fn fuzz(orig: &Original, seed: u64, cases: usize) -> Tally {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut tally = Tally::default();
    for k in 0..cases {
        let m = random_mutation(&mut rng, orig.bytes.len(), k);
        let mutated = m.apply(&orig.bytes, &mut rng);
        check(orig, &mutated, m, None, &mut tally);
    }
    tally
}

#[test]
fn flipped_deleted_and_inserted_bytes_skip_only_the_damaged_chunk() {
    let blimp = Original::write("blimp.mcap", EnvKind::Blimp, 21, 600);
    let t = fuzz(&blimp, 1, 300);
    eprintln!("blimp: {t:?}");
    assert_eq!(t.cases, 300);
    assert_eq!(t.damaged, 300, "{t:?}");
    // The summary section (schemas repeated) is a good part of the file; a
    // floor that the chunk path is exercised at all.
    assert!(t.data_hits > 100, "{t:?}");

    let turtle = Original::write("turtle.mcap", EnvKind::Turtle, 5, 3000);
    let t = fuzz(&turtle, 2, 150);
    eprintln!("turtle: {t:?}");
    assert_eq!(t.damaged, 150, "{t:?}");
    assert!(t.data_hits > 50, "{t:?}");
}

#[test]
fn damage_in_a_truncated_log_is_still_damage() {
    let orig = Original::write("cut.mcap", EnvKind::Blimp, 22, 600);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut tally = Tally::default();
    for k in 0..100 {
        // A cut in the second half of the chunks (a killed writer), then damage before it.
        let i = rng.random_range(orig.chunks.len() / 2..orig.chunks.len());
        let c = &orig.chunks[i];
        let cut = rng.random_range(c.start + 1..c.end);
        let m = random_mutation(&mut rng, orig.chunks[i - 1].end, k);
        let mut bytes = orig.bytes[..cut].to_vec();
        bytes = m.apply(&bytes, &mut rng);
        check(&orig, &bytes, m, Some(cut), &mut tally);
    }
    eprintln!("truncated + damaged: {tally:?}");
    assert_eq!(tally.cases, 100);
    assert!(tally.damaged_and_truncated > 70 && tally.data_hits > 60, "{tally:?}");
}

#[test]
fn one_flipped_byte_in_the_middle_skips_one_chunk_and_keeps_the_rest() {
    let orig = Original::write("one-flip.mcap", EnvKind::Blimp, 23, 600);
    let c = &orig.chunks[orig.chunks.len() / 2];
    let m = Mutation::Flip { at: (c.start + c.end) / 2, bit: 3 };
    let bytes = m.apply(&orig.bytes, &mut rand_chacha::ChaCha8Rng::seed_from_u64(0));
    let log = read_log_bytes(&bytes).unwrap();
    assert!(!log.truncated);
    assert_eq!(log.damage.skipped_chunks.len(), 1, "{:?}", log.damage);
    assert_eq!(log.damage.skipped_chunks[0].offset as usize, c.start);
    let lost = (*c.steps.first().unwrap(), *c.steps.last().unwrap());
    assert_eq!(log.damage.missing_steps, vec![StepRange { first: lost.0, last: Some(lost.1) }]);
    assert_eq!(log.steps.len(), 600 - c.steps.len());
    assert!(log.steps.iter().any(|s| s.step > lost.1), "the chunks after the damaged one are read");

    // The CLI names the chunk, marks the summary partial and exits 1.
    let path = tmp("one-flip-damaged.mcap");
    std::fs::write(&path, &bytes).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_blimpsim")).arg("replay").arg(&path).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{text}\n{err}");
    assert!(text.contains("DAMAGED") && text.contains("PARTIAL"), "{text}");
    assert!(text.contains(&format!("skipped chunk          offset {}: ", c.start)), "{text}");
    assert!(text.contains(&format!("missing steps          {}-{}", lost.0, lost.1)), "{text}");
    assert!(err.contains("damaged log") && !err.contains("panicked"), "{err}");
    let json = Command::new(env!("CARGO_BIN_EXE_blimpsim")).arg("replay").arg(&path).arg("--json").output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(v["summary"]["integrity"], "damaged");
    assert_eq!(v["summary"]["damage"]["skipped_chunks"][0]["offset"], c.start as u64);

    // A truncated log still exits 0.
    let cut = tmp("one-flip-truncated.mcap");
    std::fs::write(&cut, &orig.bytes[..c.end + 5]).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_blimpsim")).arg("replay").arg(&cut).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("TRUNCATED"));
}

#[test]
fn verify_of_a_damaged_fly_log_checks_what_survived_and_names_the_rest() {
    let path = tmp("fly-turtle.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_blimpsim"))
        .args(["fly", "--env", "turtle", "--controller", "pid", "--log"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let orig = Original::of_file(&path);
    let c = &orig.chunks[orig.chunks.len() / 3];
    let (first, last) = (*c.steps.first().unwrap(), *c.steps.last().unwrap());
    let m = Mutation::Flip { at: c.end - 10, bit: 0 };
    let damaged = tmp("fly-turtle-damaged.mcap");
    std::fs::write(&damaged, m.apply(&orig.bytes, &mut rand_chacha::ChaCha8Rng::seed_from_u64(0))).unwrap();

    let out =
        Command::new(env!("CARGO_BIN_EXE_blimpsim")).arg("replay").arg(&damaged).arg("--verify").output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "a damaged log exits 1 even when what survived verifies: {text}");
    let n = orig.log.steps.len() - c.steps.len();
    assert!(text.contains(&format!("verify: OK, {n} steps")), "{text}");
    assert!(text.contains(&format!("steps {first}-{last} could not be checked")), "{text}");

    // The same through the library: the surviving steps really are compared.
    let log = read_log(&damaged).unwrap();
    let mut other = orig.log.clone();
    other.steps[(last + 1) as usize].q += 1e-12;
    let v = blimpsim::log::replay::verify_log(&log, &|_: &RunMetadata| Ok(other.clone())).unwrap();
    let text = format!("{v:?}");
    assert!(text.contains(&format!("step {}, field q", last + 1)), "{text}");
}

/// A mutation inside the records between two chunks (the message indexes
/// that follow a chunk), chunk `i` and chunk `i + 1` themselves untouched.
fn between_chunks(orig: &Original, rng: &mut impl Rng, kind: usize) -> Option<(usize, Mutation)> {
    let i = rng.random_range(0..orig.chunks.len() - 1);
    let (gap_start, gap_end) = (orig.chunks[i].end, orig.chunks[i + 1].start);
    if gap_end <= gap_start {
        return None;
    }
    let at = rng.random_range(gap_start..gap_end);
    let m = match kind % 3 {
        0 => Mutation::Delete { at, n: rng.random_range(1..=4).min(gap_end - at) },
        1 => Mutation::Insert { at: at.max(gap_start + 1), n: rng.random_range(1..=4) },
        _ => Mutation::Flip { at, bit: rng.random_range(0..8) },
    };
    Some((i, m))
}

/// Every chunk whose own bytes are intact is read, whatever the damage
/// between chunks: bytes deleted, inserted or flipped in the message-index
/// records after a chunk once cost the next, intact chunk (2 of 80 such
/// deletions of a coil log). Seeded, on a real `fly --log` coil flight and
/// a synthetic one; `check` asserts every spared chunk comes back.
#[test]
fn damage_between_chunks_never_costs_an_intact_chunk() {
    let path = tmp("fly-coil.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_blimpsim"))
        .args(["fly", "--controller", "hinf", "--log"])
        .arg(&path)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let coil = Original::of_file(&path);
    let synthetic = Original::write("between.mcap", EnvKind::Blimp, 24, 600);
    for (name, orig, seed, cases) in [("coil", &coil, 5, 240), ("synthetic", &synthetic, 6, 120)] {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut tally = Tally::default();
        let mut k = 0;
        while tally.cases < cases {
            let Some((i, m)) = between_chunks(orig, &mut rng, k) else { continue };
            k += 1;
            let mutated = m.apply(&orig.bytes, &mut rng);
            check(orig, &mutated, m, None, &mut tally);
            // The chunk right after the damage, named for the failure message.
            let next = &orig.chunks[i + 1];
            let log = read_log_bytes(&mutated).unwrap();
            assert!(
                next.steps.iter().all(|s| log.steps.iter().any(|r| r.step == *s)),
                "{name}: {m:?} lost the intact chunk at {}: {:?}",
                next.start,
                log.damage
            );
        }
        eprintln!("{name} between chunks ({} chunks): {tally:?}", orig.chunks.len());
        assert_eq!(tally.cases, cases);
        // No chunk's data was touched, so nothing may be skipped.
        assert_eq!(tally.data_hits, 0, "{tally:?}");
    }
}

/// The records between two chunks carry no CRC, so damage there can frame
/// anything: here the first message-index record after chunk `i` is
/// overwritten with a record frame of each opcode whose length runs 100
/// bytes into the next, intact chunk (an MCAP parser accepts trailing
/// bytes after a fixed-size record body). In a complete file and in a
/// truncated one (no summary, no chunk index to fall back on), the read
/// must not fail and must recover every intact chunk.
#[test]
fn a_record_frame_forged_between_chunks_never_costs_the_next_chunk() {
    let orig = Original::write("forged.mcap", EnvKind::Blimp, 25, 600);
    let i = orig.chunks.len() / 3;
    let (gap_start, next) = (orig.chunks[i].end, &orig.chunks[i + 1]);
    assert!(next.start > gap_start + 9, "no message index after chunk {i}");
    let mut tally = Tally::default();
    for op in 0x01u8..=0x0F {
        let len = (next.start - gap_start - 9 + 100) as u64;
        let mut bytes = orig.bytes.clone();
        bytes[gap_start] = op;
        bytes[gap_start + 1..gap_start + 9].copy_from_slice(&len.to_le_bytes());
        let m = Mutation::Flip { at: gap_start, bit: 0 };
        check(&orig, &bytes, m, None, &mut tally);
        // Killed four chunks later: no summary to fall back on.
        let cut = orig.chunks[i + 4].end + 5;
        check(&orig, &bytes[..cut], m, Some(cut), &mut tally);
    }
    assert_eq!(tally.errors, 0, "{tally:?}");
    assert_eq!(tally.cases, 30);
}
