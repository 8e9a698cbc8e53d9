//! The reader on truncated and foreign files: never a panic, clear errors,
//! and a truncated log yields the steps of its complete chunks (damaged
//! files: tests/log/damage.rs).

use crate::common::log::{synthetic_log, write_synthetic};
use blimpsim::log::*;
use rand::{Rng, SeedableRng};
use std::collections::BTreeMap;
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    crate::common::tmp_in("blimpsim-log-trunc", name)
}

fn full_log(name: &str, steps: u64) -> (Vec<u8>, RunLog) {
    let path = tmp(name);
    write_synthetic(&path, EnvKind::Blimp, 21, Some(steps), LogOptions::default(), 0, |_| true).unwrap();
    (std::fs::read(&path).unwrap(), synthetic_log(EnvKind::Blimp, 21, steps))
}

/// Checks one truncated read; returns the number of steps recovered.
fn check_cut(bytes: &[u8], cut: usize, expected: &RunLog) -> Option<usize> {
    let read =
        std::panic::catch_unwind(|| read_log_bytes(&bytes[..cut])).unwrap_or_else(|_| panic!("panic at cut {cut}"));
    match read {
        Ok(log) => {
            assert!(log.truncated || cut == bytes.len(), "cut at {cut} of {} not reported as truncated", bytes.len());
            assert!(!log.damage.is_damaged(), "cut at {cut}: a cut is not damage: {:?}", log.damage);
            assert_eq!(log.metadata, expected.metadata, "cut {cut}");
            let n = log.steps.len();
            let want = summary::prefix(expected, n);
            assert_eq!(first_difference(&log, &want), None, "cut {cut}: recovered steps differ from the written ones");
            assert_eq!(log.events, want.events, "cut {cut}");
            Some(n)
        }
        Err(e) => {
            // Only a cut before the metadata record may fail.
            assert!(
                matches!(e.kind(), LogError::TruncatedBeforeMetadata | LogError::NotMcap | LogError::Empty),
                "cut {cut}: unexpected error {e}"
            );
            None
        }
    }
}

#[test]
fn truncation_at_many_offsets_recovers_a_growing_prefix() {
    let (bytes, expected) = full_log("full.mcap", 400);
    let full = read_log_bytes(&bytes).unwrap();
    assert!(!full.truncated);
    assert_eq!(full.steps.len(), 400);

    let mut cuts: Vec<usize> = (0..bytes.len()).step_by(641).collect();
    // Dense around the start (magic, header, metadata, schemas) and the end (summary, footer, magic).
    cuts.extend(0..400.min(bytes.len()));
    cuts.extend(bytes.len().saturating_sub(400)..=bytes.len());
    cuts.sort_unstable();
    cuts.dedup();

    let mut recovered: BTreeMap<usize, usize> = BTreeMap::new();
    let mut first_ok = None;
    for &cut in &cuts {
        if let Some(n) = check_cut(&bytes, cut, &expected) {
            first_ok.get_or_insert(cut);
            recovered.insert(cut, n);
        } else {
            assert!(first_ok.is_none(), "cut {cut} fails after a shorter cut succeeded");
        }
    }
    // Monotone: a longer prefix never yields fewer steps.
    let counts: Vec<usize> = recovered.values().copied().collect();
    assert!(counts.windows(2).all(|w| w[0] <= w[1]), "recovered steps not monotone: {counts:?}");
    // Flushing every simulated second: steps come back in whole seconds (10 steps) until the end.
    assert!(counts.iter().all(|&n| n % 10 == 0 || n == 400), "{counts:?}");
    assert!(counts.iter().filter(|&&n| n > 0 && n < 400).count() > 10, "few intermediate prefixes: {counts:?}");
    assert_eq!(*recovered.get(&bytes.len()).unwrap(), 400);
    // Cutting only the footer/summary loses no step.
    let data_end = bytes.len() - 400;
    assert_eq!(recovered[&data_end], 400, "the summary section holds no steps");
}

#[test]
fn foreign_and_broken_files_give_clear_errors() {
    let missing = tmp("does-not-exist.mcap");
    let e = read_log(&missing).unwrap_err();
    assert!(matches!(e.kind(), LogError::Io { .. }));
    assert!(e.to_string().contains("does-not-exist.mcap"), "{e}");

    let empty = tmp("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    let e = read_log(&empty).unwrap_err();
    assert!(matches!(e.kind(), LogError::Empty), "{e}");
    assert!(e.to_string().contains("empty.mcap"), "{e}");

    let text = tmp("notes.mcap");
    std::fs::write(&text, "step,time\n0,0.0\n").unwrap();
    assert!(matches!(read_log(&text).unwrap_err().kind(), LogError::NotMcap));

    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for len in [1usize, 7, 8, 9, 100, 10_000] {
        let junk: Vec<u8> = (0..len).map(|_| rng.random()).collect();
        assert!(matches!(read_log_bytes(&junk).unwrap_err(), LogError::NotMcap), "len {len}");
    }
    // The magic followed by junk: an MCAP file that ends at once.
    let mut magic_junk = b"\x89MCAP0\r\n".to_vec();
    magic_junk.extend((0..5000).map(|_| rng.random::<u8>()));
    let e = read_log_bytes(&magic_junk).unwrap_err();
    assert!(matches!(e, LogError::TruncatedBeforeMetadata | LogError::MissingMetadata), "{e}");
}

fn plain_mcap(metadata: Option<(&str, BTreeMap<String, String>)>) -> Vec<u8> {
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut w = mcap::Writer::new(&mut buf).unwrap();
        if let Some((name, map)) = metadata {
            w.write_metadata(&mcap::records::Metadata { name: name.into(), metadata: map }).unwrap();
        }
        let ch = w.add_channel(0, "/chatter", "json", &BTreeMap::new()).unwrap();
        w.write_to_known_channel(
            &mcap::records::MessageHeader { channel_id: ch, sequence: 0, log_time: 0, publish_time: 0 },
            b"{}",
        )
        .unwrap();
        w.finish().unwrap();
    }
    buf.into_inner()
}

#[test]
fn wrong_or_missing_metadata_is_named() {
    let none = plain_mcap(None);
    assert!(matches!(read_log_bytes(&none).unwrap_err(), LogError::MissingMetadata));

    let other = plain_mcap(Some(("rosbag2", BTreeMap::from([("a".to_string(), "b".to_string())]))));
    assert!(matches!(read_log_bytes(&other).unwrap_err(), LogError::MissingMetadata));

    let no_format = plain_mcap(Some((METADATA_NAME, BTreeMap::from([("seed".to_string(), "1".to_string())]))));
    let e = read_log_bytes(&no_format).unwrap_err();
    assert!(matches!(e, LogError::BadMetadata(_)) && e.to_string().contains(FORMAT_KEY), "{e}");

    let future = plain_mcap(Some((METADATA_NAME, BTreeMap::from([(FORMAT_KEY.to_string(), "99".to_string())]))));
    let e = read_log_bytes(&future).unwrap_err();
    assert!(e.to_string().contains("unsupported log format"), "{e}");

    let mut fields = BTreeMap::from([(FORMAT_KEY.to_string(), FORMAT_VERSION.to_string())]);
    fields.insert("seed".into(), "not json".into());
    let e = read_log_bytes(&plain_mcap(Some((METADATA_NAME, fields.clone())))).unwrap_err();
    assert!(e.to_string().contains("\"seed\" is not JSON"), "{e}");

    fields.insert("seed".into(), "1".into());
    let e = read_log_bytes(&plain_mcap(Some((METADATA_NAME, fields)))).unwrap_err();
    assert!(matches!(e, LogError::BadMetadata(_)) && e.to_string().contains("missing field"), "{e}");
}

#[test]
fn a_malformed_message_on_our_channel_is_an_error() {
    let meta = synthetic_log(EnvKind::Blimp, 1, 0).metadata;
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut w = mcap::Writer::new(&mut buf).unwrap();
        let map: BTreeMap<String, String> = {
            // Same record the writer makes.
            let mut m = BTreeMap::from([(FORMAT_KEY.to_string(), FORMAT_VERSION.to_string())]);
            let v = serde_json::to_value(&meta).unwrap();
            for (k, x) in v.as_object().unwrap() {
                m.insert(k.clone(), x.to_string());
            }
            m
        };
        w.write_metadata(&mcap::records::Metadata { name: METADATA_NAME.into(), metadata: map }).unwrap();
        let ch = w.add_channel(0, schema::MIXED, "json", &BTreeMap::new()).unwrap();
        w.write_to_known_channel(
            &mcap::records::MessageHeader { channel_id: ch, sequence: 4, log_time: 0, publish_time: 0 },
            br#"{"step":4,"time_s":0.4,"values":"oops"}"#,
        )
        .unwrap();
        w.finish().unwrap();
    }
    let e = read_log_bytes(&buf.into_inner()).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("/blimpsim/mixed") && msg.contains("step 4"), "{msg}");
}
