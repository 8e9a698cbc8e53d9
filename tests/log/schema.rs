//! Every logged message validates against the JSON schema its channel
//! declares (checked by the independent `jsonschema` validator), and the
//! Foxglove messages carry exactly the fields Foxglove's documentation
//! lists for `foxglove.FrameTransform` and `foxglove.SceneUpdate`.

use crate::common::log::write_synthetic;
use blimpsim::log::*;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    crate::common::tmp_in("blimpsim-log-schema", name)
}

/// Every message of a log as (topic, schema name, schema encoding, schema, message encoding, message).
fn messages(path: &PathBuf) -> Vec<(String, String, String, Value, String, Value)> {
    let bytes = std::fs::read(path).unwrap();
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let schema = m.channel.schema.as_ref().expect("every channel has a schema");
        out.push((
            m.channel.topic.clone(),
            schema.name.clone(),
            schema.encoding.clone(),
            serde_json::from_slice(&schema.data).unwrap(),
            m.channel.message_encoding.clone(),
            serde_json::from_slice(&m.data).unwrap(),
        ));
    }
    out
}

fn keys(v: &Value) -> BTreeSet<String> {
    v.as_object().unwrap().keys().cloned().collect()
}

fn set(names: &[&str]) -> BTreeSet<String> {
    names.iter().map(|s| s.to_string()).collect()
}

#[test]
fn every_message_validates_against_its_declared_schema() {
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    for (env, seed, steps) in [(EnvKind::Blimp, 1, 1200), (EnvKind::Turtle, 2, 1200)] {
        let path = tmp(&format!("{}.mcap", env.as_str()));
        write_synthetic(&path, env, seed, Some(steps), LogOptions::default(), 0, |_| true).unwrap();
        let mut validators: BTreeMap<String, jsonschema::Validator> = BTreeMap::new();
        for (topic, name, schema_enc, schema, msg_enc, msg) in messages(&path) {
            assert_eq!(schema_enc, "jsonschema", "{topic}");
            assert_eq!(msg_enc, "json", "{topic}");
            let v = validators.entry(topic.clone()).or_insert_with(|| {
                assert!(jsonschema::meta::is_valid(&schema), "schema of {topic} is not a valid JSON schema");
                jsonschema::validator_for(&schema).unwrap()
            });
            let errors: Vec<String> = v.iter_errors(&msg).map(|e| format!("{} at {}", e, e.instance_path)).collect();
            assert!(errors.is_empty(), "{topic} ({name}) message {msg} fails its schema: {errors:?}");
            *seen.entry(topic).or_default() += 1;
        }
    }
    for spec in schema::CHANNELS.iter() {
        assert!(seen.get(spec.topic).copied().unwrap_or(0) > 0, "no message on {} was checked", spec.topic);
    }
}

#[test]
fn the_validator_rejects_broken_messages() {
    // Guards the test above against a validator (or schema) that accepts anything.
    let path = tmp("broken.mcap");
    write_synthetic(&path, EnvKind::Blimp, 3, Some(30), LogOptions::default(), 0, |_| true).unwrap();
    let msgs = messages(&path);
    let find = |t: &str| msgs.iter().find(|m| m.0 == t).unwrap().clone();

    let (_, _, _, tf_schema, _, mut tf) = find(schema::TF);
    tf.as_object_mut().unwrap().remove("rotation");
    assert!(!jsonschema::is_valid(&tf_schema, &tf));

    let (_, _, _, scene_schema, _, mut scene) = find(schema::SCENE);
    scene["entities"][0]["spheres"][0]["color"]["r"] = Value::String("red".into());
    assert!(!jsonschema::is_valid(&scene_schema, &scene));

    let (_, _, _, mixed_schema, _, mut mixed) = find(schema::MIXED);
    mixed["extra"] = Value::Bool(true);
    assert!(!jsonschema::is_valid(&mixed_schema, &mixed));

    let (_, _, _, ev_schema, _, mut ev) = find(schema::EVENTS);
    ev["kind"] = Value::String("exploded".into());
    assert!(!jsonschema::is_valid(&ev_schema, &ev));
    let failure = serde_json::json!({"step": 3, "time_s": 0.3, "kind": "failure"});
    assert!(!jsonschema::is_valid(&ev_schema, &failure), "failure needs its reason");
}

#[test]
fn foxglove_messages_have_the_documented_fields() {
    // Field lists from Foxglove's schema reference (FrameTransform, SceneUpdate,
    // SceneEntity, SpherePrimitive, LinePrimitive, TextPrimitive, Pose, Color).
    let path = tmp("fields.mcap");
    write_synthetic(&path, EnvKind::Blimp, 4, Some(300), LogOptions::default(), 0, |_| true).unwrap();
    let msgs = messages(&path);
    let tf_msgs: Vec<&Value> = msgs.iter().filter(|m| m.0 == schema::TF).map(|m| &m.5).collect();
    assert_eq!(tf_msgs.len(), 300);
    for (m, name) in msgs.iter().filter(|m| m.0 == schema::TF).map(|m| (&m.5, &m.1)) {
        assert_eq!(name, "foxglove.FrameTransform");
        assert_eq!(keys(m), set(&["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"]));
        assert_eq!(keys(&m["timestamp"]), set(&["sec", "nsec"]));
        assert_eq!(keys(&m["translation"]), set(&["x", "y", "z"]));
        assert_eq!(keys(&m["rotation"]), set(&["x", "y", "z", "w"]));
        assert_eq!(m["parent_frame_id"], "world");
        assert_eq!(m["child_frame_id"], "blimp");
        let q = &m["rotation"];
        let n: f64 = ["x", "y", "z", "w"].iter().map(|c| q[c].as_f64().unwrap().powi(2)).sum();
        assert!((n - 1.0).abs() < 1e-9, "unit quaternion");
    }
    // Timestamps are sim time: step k at 0.1 k s.
    assert_eq!(tf_msgs[123]["timestamp"], serde_json::json!({"sec": 12, "nsec": 300_000_000}));

    let scenes: Vec<&Value> = msgs.iter().filter(|m| m.0 == schema::SCENE).map(|m| &m.5).collect();
    assert!(scenes.len() >= 30, "one scene per simulated second at least");
    let entity_fields = set(&[
        "timestamp",
        "frame_id",
        "id",
        "lifetime",
        "frame_locked",
        "metadata",
        "arrows",
        "cubes",
        "spheres",
        "cylinders",
        "lines",
        "triangles",
        "texts",
        "models",
    ]);
    for s in &scenes {
        assert_eq!(keys(s), set(&["deletions", "entities"]));
        let ids: Vec<&str> = s["entities"].as_array().unwrap().iter().map(|e| e["id"].as_str().unwrap()).collect();
        assert_eq!(ids, ["waypoints", "path", "vehicle"]);
        for e in s["entities"].as_array().unwrap() {
            assert_eq!(keys(e), entity_fields);
            for sp in e["spheres"].as_array().unwrap() {
                assert_eq!(keys(sp), set(&["pose", "size", "color"]));
                assert_eq!(keys(&sp["pose"]), set(&["position", "orientation"]));
                assert_eq!(keys(&sp["color"]), set(&["r", "g", "b", "a"]));
            }
            for l in e["lines"].as_array().unwrap() {
                assert_eq!(
                    keys(l),
                    set(&["type", "pose", "thickness", "scale_invariant", "points", "color", "colors", "indices"])
                );
            }
            for t in e["texts"].as_array().unwrap() {
                assert_eq!(keys(t), set(&["pose", "billboard", "font_size", "scale_invariant", "color", "text"]));
            }
        }
    }
    // The scene shows the 15 coil waypoints, one of them active (red), and a path ending at the vehicle.
    let last = scenes.last().unwrap();
    let wps = last["entities"][0]["spheres"].as_array().unwrap();
    assert_eq!(wps.len(), 15);
    let red = wps
        .iter()
        .filter(|s| s["color"]["r"].as_f64().unwrap() > 0.8 && s["color"]["g"].as_f64().unwrap() < 0.2)
        .count();
    assert_eq!(red, 1);
    let path_pts = last["entities"][1]["lines"][0]["points"].as_array().unwrap();
    assert!(path_pts.len() >= 2);
    assert_eq!(last["entities"][2]["frame_id"], "blimp");
    assert_eq!(last["entities"][2]["frame_locked"], true);
}

#[test]
fn metadata_record_holds_the_run_configuration() {
    let path = tmp("meta.mcap");
    write_synthetic(&path, EnvKind::Blimp, 5, Some(10), LogOptions::default(), 0, |_| true).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let idx: Vec<_> = summary.metadata_indexes.iter().filter(|i| i.name == METADATA_NAME).collect();
    assert_eq!(idx.len(), 1);
    let meta = mcap::read::metadata(&bytes, idx[0]).unwrap();
    let m = &meta.metadata;
    assert_eq!(m[FORMAT_KEY], FORMAT_VERSION);
    for key in [
        "command_line",
        "seed",
        "env",
        "controller",
        "q",
        "wind_mean_mps",
        "buoyancy_level",
        "trajectory",
        "model",
        "policy",
        "blimpsim_version",
        "config",
    ] {
        let v: Value = serde_json::from_str(&m[key]).unwrap_or_else(|e| panic!("{key} is not JSON: {e}"));
        let _ = v;
    }
    assert_eq!(m["seed"], "5");
    assert_eq!(m["env"], "\"blimp\"");
    assert_eq!(m["blimpsim_version"], format!("\"{}\"", env!("CARGO_PKG_VERSION")));
    // zstd chunks.
    assert!(!summary.chunk_indexes.is_empty());
    assert!(summary.chunk_indexes.iter().all(|c| c.compression == "zstd"));
}
