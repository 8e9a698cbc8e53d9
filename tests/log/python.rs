//! Logs read back with an independent MCAP reader: the Python `mcap`
//! package, installed by scripts/setup.sh into .venv. A missing reader is a
//! failure, not a skip.

use crate::common::log::{synthetic_log, write_synthetic};
use blimpsim::log::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    crate::common::tmp_in("blimpsim-log-python", name)
}

fn python() -> PathBuf {
    let p = std::env::var_os("BLIMPSIM_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"));
    assert!(
        p.exists(),
        "the independent MCAP reader is missing: {} not found; run scripts/setup.sh (it installs the Python mcap package into .venv)",
        p.display()
    );
    p
}

const READER: &str = r#"
import json, sys
from collections import Counter
from mcap.reader import make_reader
path = sys.argv[1]
out = {"counts": Counter(), "schemas": {}, "encodings": {}, "mixed_hex": [], "tf_hex": [], "events": []}
with open(path, "rb") as f:
    r = make_reader(f)
    out["profile"] = r.get_header().profile
    out["metadata"] = [{"name": m.name, "metadata": dict(m.metadata)} for m in r.iter_metadata()]
    s = r.get_summary()
    out["message_count"] = s.statistics.message_count
    out["chunk_compression"] = sorted({c.compression for c in s.chunk_indexes})
    out["chunks"] = len(s.chunk_indexes)
    for schema, channel, message in r.iter_messages(log_time_order=False):
        t = channel.topic
        out["counts"][t] += 1
        out["schemas"][t] = [schema.name, schema.encoding]
        out["encodings"][t] = channel.message_encoding
        d = json.loads(message.data)
        if t == "/blimpsim/mixed":
            out["mixed_hex"].append([message.sequence, message.log_time] + [float(v).hex() for v in d["values"]])
        elif t == "/tf":
            tr, q = d["translation"], d["rotation"]
            out["tf_hex"].append([float(v).hex() for v in (tr["x"], tr["y"], tr["z"], q["w"], q["x"], q["y"], q["z"])])
        elif t == "/blimpsim/events":
            out["events"].append(d)
print(json.dumps(out))
"#;

fn hex(x: f64) -> String {
    // Python's float.hex() format: [-]0x1.<13 hex digits>p<exp>, 0x0.0p+0 for zero.
    // (The comparison below fails if this differs from Python's.)
    if x == 0.0 {
        return if x.is_sign_negative() { "-0x0.0p+0".into() } else { "0x0.0p+0".into() };
    }
    let bits = x.to_bits();
    let sign = if bits >> 63 == 1 { "-" } else { "" };
    let exp = ((bits >> 52) & 0x7ff) as i64;
    let mant = bits & ((1u64 << 52) - 1);
    let (lead, e) = if exp == 0 { (0, -1022) } else { (1, exp - 1023) };
    format!("{sign}0x{lead}.{mant:013x}p{}{}", if e >= 0 { "+" } else { "-" }, e.abs())
}

#[test]
fn python_mcap_reads_our_logs_bit_exactly() {
    let py = python();
    let (env, seed, steps) = (EnvKind::Blimp, 8, 1500u64);
    let path = tmp("py.mcap");
    write_synthetic(&path, env, seed, Some(steps), LogOptions::default(), 0, |_| true).unwrap();
    let expected = synthetic_log(env, seed, steps);

    let out = Command::new(&py).arg("-c").arg(READER).arg(&path).output().unwrap();
    assert!(out.status.success(), "python mcap reader failed: {}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();

    assert_eq!(v["profile"], "blimpsim");
    assert_eq!(v["chunk_compression"], serde_json::json!(["zstd"]));
    let metas = v["metadata"].as_array().unwrap();
    assert_eq!(metas.len(), 1);
    assert_eq!(metas[0]["name"], METADATA_NAME);
    assert_eq!(metas[0]["metadata"]["seed"], "8");
    assert_eq!(metas[0]["metadata"][FORMAT_KEY], FORMAT_VERSION);

    let n = steps as i64;
    for t in [
        schema::TF,
        schema::STATE,
        schema::OBSERVATION,
        schema::ACTION,
        schema::BASE_COMMAND,
        schema::Q,
        schema::MIXED,
        schema::REWARD,
        schema::WIND,
        schema::BUOYANCY,
    ] {
        assert_eq!(v["counts"][t].as_i64(), Some(n), "{t}");
    }
    // The list is repeated at the start of every chunk with steps (all but the channel definitions' chunk).
    let chunks = v["chunks"].as_i64().unwrap();
    assert!(chunks > 10, "{chunks} chunks");
    assert_eq!(v["counts"][schema::WAYPOINTS].as_i64(), Some(chunks - 1));
    assert_eq!(v["counts"][schema::EVENTS].as_i64(), Some(expected.events.len() as i64));
    assert!(v["counts"][schema::SCENE].as_i64().unwrap() >= 150);
    let total: i64 = v["counts"].as_object().unwrap().values().map(|c| c.as_i64().unwrap()).sum();
    assert_eq!(v["message_count"].as_i64(), Some(total));

    for spec in schema::CHANNELS.iter() {
        assert_eq!(v["schemas"][spec.topic], serde_json::json!([spec.schema_name, "jsonschema"]), "{}", spec.topic);
        assert_eq!(v["encodings"][spec.topic], "json");
    }

    let mixed = v["mixed_hex"].as_array().unwrap();
    let tf = v["tf_hex"].as_array().unwrap();
    for (i, s) in expected.steps.iter().enumerate() {
        let row = mixed[i].as_array().unwrap();
        assert_eq!(row[0].as_u64(), Some(s.step));
        assert_eq!(row[1].as_u64(), Some((s.time_s * 1e9).round() as u64), "log time is sim time");
        let got: Vec<&str> = row[2..].iter().map(|x| x.as_str().unwrap()).collect();
        let want: Vec<String> = s.mixed.iter().map(|x| hex(*x)).collect();
        assert_eq!(got, want, "mixed at step {i}");
        let got: Vec<&str> = tf[i].as_array().unwrap().iter().map(|x| x.as_str().unwrap()).collect();
        let want: Vec<String> = s.position_m.iter().chain(&s.quat_wxyz).map(|x| hex(*x)).collect();
        assert_eq!(got, want, "tf at step {i}");
    }
    let events: Vec<EventRecord> =
        v["events"].as_array().unwrap().iter().map(|e| serde_json::from_value(e.clone()).unwrap()).collect();
    assert_eq!(events, expected.events);
}
