//! JSON schemas of every channel, built from small parts.
//!
//! `/tf` and `/scene` use the structure of Foxglove's published JSON schemas
//! for `foxglove.FrameTransform` and `foxglove.SceneUpdate` (field names,
//! types, required lists), so Foxglove's 3-D panel recognises them by schema
//! name. Optional newer Foxglove fields we never write (`message_id`,
//! `lineage`) are left out. Our own channels get strict schemas (every field
//! required, no extra fields) so that a test can catch any drift between the
//! writer and what it declares.
//!
//! Over 500 lines because it is mostly data: one schema per channel, built
//! from shared parts.

use serde_json::{json, Value};

/// MCAP schema encoding of every schema here.
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// MCAP message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";

/// One channel of a run log.
#[derive(Debug, Clone, Copy)]
pub struct ChannelSpec {
    pub topic: &'static str,
    pub schema_name: &'static str,
    pub schema: fn() -> Value,
}

pub const TF: &str = "/tf";
pub const SCENE: &str = "/scene";
pub const STATE: &str = "/blimpsim/state";
pub const OBSERVATION: &str = "/blimpsim/observation";
pub const ACTION: &str = "/blimpsim/action";
pub const BASE_COMMAND: &str = "/blimpsim/base_command";
pub const Q: &str = "/blimpsim/q";
pub const MIXED: &str = "/blimpsim/mixed";
pub const REWARD: &str = "/blimpsim/reward";
pub const WIND: &str = "/blimpsim/wind";
pub const BUOYANCY: &str = "/blimpsim/buoyancy";
pub const WAYPOINTS: &str = "/blimpsim/waypoints";
pub const EVENTS: &str = "/blimpsim/events";
pub const SERVOS: &str = "/blimpsim/servos";

/// Every channel, in the order the writer registers them.
pub const CHANNELS: [ChannelSpec; 14] = [
    ChannelSpec { topic: TF, schema_name: "foxglove.FrameTransform", schema: frame_transform },
    ChannelSpec { topic: SCENE, schema_name: "foxglove.SceneUpdate", schema: scene_update },
    ChannelSpec { topic: STATE, schema_name: "blimpsim.VehicleState", schema: vehicle_state },
    ChannelSpec { topic: OBSERVATION, schema_name: "blimpsim.Observation", schema: observation },
    ChannelSpec { topic: ACTION, schema_name: "blimpsim.AgentAction", schema: agent_action },
    ChannelSpec { topic: BASE_COMMAND, schema_name: "blimpsim.BaseCommand", schema: base_command },
    ChannelSpec { topic: Q, schema_name: "blimpsim.MixingFactor", schema: mixing_factor },
    ChannelSpec { topic: MIXED, schema_name: "blimpsim.MixedCommand", schema: mixed_command },
    ChannelSpec { topic: REWARD, schema_name: "blimpsim.Reward", schema: reward },
    ChannelSpec { topic: WIND, schema_name: "blimpsim.Wind", schema: wind },
    ChannelSpec { topic: BUOYANCY, schema_name: "blimpsim.Buoyancy", schema: buoyancy },
    ChannelSpec { topic: WAYPOINTS, schema_name: "blimpsim.Waypoints", schema: waypoints },
    ChannelSpec { topic: EVENTS, schema_name: "blimpsim.Event", schema: event },
    ChannelSpec { topic: SERVOS, schema_name: "blimpsim.ServoAngles", schema: servos },
];

/// The spec of `topic`, if it is one of ours.
pub fn channel(topic: &str) -> Option<&'static ChannelSpec> {
    CHANNELS.iter().find(|c| c.topic == topic)
}

// ---- Foxglove building blocks -------------------------------------------

fn time(description: &str) -> Value {
    json!({
        "type": "object",
        "title": "time",
        "properties": {
            "sec": { "type": "integer", "minimum": 0 },
            "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999 }
        },
        "description": description
    })
}

fn duration(description: &str) -> Value {
    json!({
        "type": "object",
        "title": "duration",
        "properties": {
            "sec": { "type": "integer" },
            "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999 }
        },
        "description": description
    })
}

fn xyz(title: &str, description: &str, what: &str) -> Value {
    let field = |axis: &str| json!({ "type": "number", "description": format!("{axis} coordinate {what}") });
    json!({
        "title": title,
        "description": description,
        "type": "object",
        "properties": { "x": field("x"), "y": field("y"), "z": field("z") },
        "required": ["x", "y", "z"]
    })
}

fn vector3(description: &str) -> Value {
    xyz("foxglove.Vector3", description, "length")
}

fn point3() -> Value {
    xyz("foxglove.Point3", "A point representing a position in 3D space", "position")
}

fn quaternion(description: &str) -> Value {
    let field = |c: &str| json!({ "type": "number", "description": format!("{c} value") });
    json!({
        "title": "foxglove.Quaternion",
        "description": description,
        "type": "object",
        "properties": { "x": field("x"), "y": field("y"), "z": field("z"), "w": field("w") },
        "required": ["x", "y", "z", "w"]
    })
}

fn color(description: &str) -> Value {
    let field = |c: &str| json!({ "type": "number", "description": format!("{c} value between 0 and 1") });
    json!({
        "title": "foxglove.Color",
        "description": description,
        "type": "object",
        "properties": { "r": field("Red"), "g": field("Green"), "b": field("Blue"), "a": field("Alpha") },
        "required": ["r", "g", "b", "a"]
    })
}

fn pose(description: &str) -> Value {
    json!({
        "title": "foxglove.Pose",
        "description": description,
        "type": "object",
        "properties": {
            "position": vector3("Point denoting position in 3D space"),
            "orientation": quaternion("Quaternion denoting orientation in 3D space")
        },
        "required": ["position", "orientation"]
    })
}

fn array_of(items: Value, description: &str) -> Value {
    json!({ "type": "array", "items": items, "description": description })
}

fn indices() -> Value {
    array_of(json!({ "type": "integer", "minimum": 0 }), "Indices into the `points` and `colors` attribute arrays")
}

fn primitive(title: &str, description: &str, properties: Value, required: &[&str]) -> Value {
    json!({
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
        "required": required
    })
}

fn arrow_primitive() -> Value {
    primitive(
        "foxglove.ArrowPrimitive",
        "A primitive representing an arrow",
        json!({
            "pose": pose("Position of the arrow's tail and orientation of the arrow"),
            "shaft_length": { "type": "number", "description": "Length of the arrow shaft" },
            "shaft_diameter": { "type": "number", "description": "Diameter of the arrow shaft" },
            "head_length": { "type": "number", "description": "Length of the arrow head" },
            "head_diameter": { "type": "number", "description": "Diameter of the arrow head" },
            "color": color("Color of the arrow")
        }),
        &["pose", "shaft_length", "shaft_diameter", "head_length", "head_diameter", "color"],
    )
}

fn cube_primitive() -> Value {
    primitive(
        "foxglove.CubePrimitive",
        "A primitive representing a cube or rectangular prism",
        json!({
            "pose": pose("Position of the center of the cube and orientation of the cube"),
            "size": vector3("Size of the cube along each axis"),
            "color": color("Color of the cube")
        }),
        &["pose", "size", "color"],
    )
}

fn sphere_primitive() -> Value {
    primitive(
        "foxglove.SpherePrimitive",
        "A primitive representing a sphere or ellipsoid",
        json!({
            "pose": pose("Position of the center of the sphere and orientation of the sphere"),
            "size": vector3("Size (diameter) of the sphere along each axis"),
            "color": color("Color of the sphere")
        }),
        &["pose", "size", "color"],
    )
}

fn cylinder_primitive() -> Value {
    primitive(
        "foxglove.CylinderPrimitive",
        "A primitive representing a cylinder, elliptic cylinder, or truncated cone",
        json!({
            "pose": pose("Position of the center of the cylinder and orientation of the cylinder"),
            "size": vector3("Size of the cylinder's bounding box"),
            "bottom_scale": { "type": "number", "description": "0-1, ratio of the bottom face diameter to the bounding box" },
            "top_scale": { "type": "number", "description": "0-1, ratio of the top face diameter to the bounding box" },
            "color": color("Color of the cylinder")
        }),
        &["pose", "size", "bottom_scale", "top_scale", "color"],
    )
}

fn line_primitive() -> Value {
    primitive(
        "foxglove.LinePrimitive",
        "A primitive representing a series of points connected by lines",
        json!({
            "type": {
                "title": "foxglove.LineType",
                "description": "Drawing primitive to use for lines",
                "oneOf": [
                    { "title": "LINE_STRIP", "const": 0, "description": "Connected line segments: 0-1, 1-2, ..., (n-1)-n" },
                    { "title": "LINE_LOOP", "const": 1, "description": "Closed polygon: 0-1, 1-2, ..., (n-1)-n, n-0" },
                    { "title": "LINE_LIST", "const": 2, "description": "Individual line segments: 0-1, 2-3, 4-5, ..." }
                ]
            },
            "pose": pose("Origin of lines relative to reference frame"),
            "thickness": { "type": "number", "description": "Line thickness" },
            "scale_invariant": { "type": "boolean", "description": "Whether `thickness` is in screen pixels (true) or world units (false)" },
            "points": array_of(point3(), "Points along the line"),
            "color": color("Solid color to use for the whole line. Ignored if `colors` is non-empty."),
            "colors": array_of(color("A color in RGBA format"), "Per-point colors"),
            "indices": indices()
        }),
        &["type", "pose", "thickness", "scale_invariant", "points", "color", "colors", "indices"],
    )
}

fn triangle_list_primitive() -> Value {
    primitive(
        "foxglove.TriangleListPrimitive",
        "A primitive representing a set of triangles or a surface tiled by triangles",
        json!({
            "pose": pose("Origin of triangles relative to reference frame"),
            "points": array_of(point3(), "Vertices to use for triangles, interpreted as a list of triples"),
            "color": color("Solid color to use for the whole shape. Ignored if `colors` is non-empty."),
            "colors": array_of(color("A color in RGBA format"), "Per-vertex colors"),
            "indices": indices()
        }),
        &["pose", "points", "color", "colors", "indices"],
    )
}

fn text_primitive() -> Value {
    primitive(
        "foxglove.TextPrimitive",
        "A primitive representing a text label",
        json!({
            "pose": pose("Position of the center of the text box and orientation of the text"),
            "billboard": { "type": "boolean", "description": "Whether the text always faces the camera (true)" },
            "font_size": { "type": "number", "description": "Font size (height of one line of text)" },
            "scale_invariant": { "type": "boolean", "description": "Whether `font_size` is in screen pixels (true) or world units (false)" },
            "color": color("Color of the text"),
            "text": { "type": "string", "description": "Text" }
        }),
        &["pose", "billboard", "font_size", "scale_invariant", "color", "text"],
    )
}

fn model_primitive() -> Value {
    primitive(
        "foxglove.ModelPrimitive",
        "A primitive representing a 3D model file loaded from an external URL or embedded data",
        json!({
            "pose": pose("Origin of model relative to reference frame"),
            "scale": vector3("Scale factor to apply to the model along each axis"),
            "color": color("Solid color to use for the whole model if `override_color` is true."),
            "override_color": { "type": "boolean", "description": "Whether to use `color` instead of the model's materials" },
            "url": { "type": "string", "description": "URL pointing to model file" },
            "media_type": { "type": "string", "description": "Media type of embedded model" },
            "data": { "type": "string", "contentEncoding": "base64", "description": "Embedded model" }
        }),
        &["pose", "scale", "color", "override_color", "url", "media_type", "data"],
    )
}

fn key_value_pair() -> Value {
    primitive(
        "foxglove.KeyValuePair",
        "A key with its associated value",
        json!({
            "key": { "type": "string", "description": "Key" },
            "value": { "type": "string", "description": "Value" }
        }),
        &["key", "value"],
    )
}

fn scene_entity() -> Value {
    primitive(
        "foxglove.SceneEntity",
        "A visual element in a 3D scene. An entity may be composed of multiple primitives which all share the same frame of reference.",
        json!({
            "timestamp": time("Timestamp of the entity"),
            "frame_id": { "type": "string", "description": "Frame of reference" },
            "id": { "type": "string", "description": "Identifier for the entity. A entity will replace any prior entity on the same topic with the same `id`." },
            "lifetime": duration("Length of time (relative to `timestamp`) after which the entity should be automatically removed. Zero value indicates the entity should remain visible until it is replaced or deleted."),
            "frame_locked": { "type": "boolean", "description": "Whether the entity follows the frame `frame_id` as it moves (true)" },
            "metadata": array_of(key_value_pair(), "Additional user-provided metadata associated with the entity. Keys must be unique."),
            "arrows": array_of(arrow_primitive(), "Arrow primitives"),
            "cubes": array_of(cube_primitive(), "Cube primitives"),
            "spheres": array_of(sphere_primitive(), "Sphere primitives"),
            "cylinders": array_of(cylinder_primitive(), "Cylinder primitives"),
            "lines": array_of(line_primitive(), "Line primitives"),
            "triangles": array_of(triangle_list_primitive(), "Triangle list primitives"),
            "texts": array_of(text_primitive(), "Text primitives"),
            "models": array_of(model_primitive(), "Model primitives")
        }),
        &[
            "timestamp", "frame_id", "id", "lifetime", "frame_locked", "metadata", "arrows", "cubes",
            "spheres", "cylinders", "lines", "triangles", "texts", "models",
        ],
    )
}

fn scene_entity_deletion() -> Value {
    primitive(
        "foxglove.SceneEntityDeletion",
        "Command to remove previously published entities",
        json!({
            "timestamp": time("Timestamp of the deletion. Only matching entities earlier than this timestamp will be deleted."),
            "type": {
                "title": "foxglove.SceneEntityDeletionType",
                "description": "Type of deletion action to perform",
                "oneOf": [
                    { "title": "MATCHING_ID", "const": 0, "description": "Delete the existing entity on the same topic that has the provided `id`" },
                    { "title": "ALL", "const": 1, "description": "Delete all existing entities on the same topic" }
                ]
            },
            "id": { "type": "string", "description": "Identifier which must match if `type` is `MATCHING_ID`." }
        }),
        &["timestamp", "type", "id"],
    )
}

/// `foxglove.FrameTransform`.
pub fn frame_transform() -> Value {
    json!({
        "title": "foxglove.FrameTransform",
        "description": "A transform between two reference frames in 3D space",
        "type": "object",
        "properties": {
            "timestamp": time("Timestamp of transform"),
            "parent_frame_id": { "type": "string", "description": "Name of the parent frame" },
            "child_frame_id": { "type": "string", "description": "Name of the child frame" },
            "translation": vector3("Translation component of the transform"),
            "rotation": quaternion("Rotation component of the transform")
        },
        "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"]
    })
}

/// `foxglove.SceneUpdate`.
pub fn scene_update() -> Value {
    json!({
        "title": "foxglove.SceneUpdate",
        "description": "An update to the entities displayed in a 3D scene",
        "type": "object",
        "properties": {
            "deletions": array_of(scene_entity_deletion(), "Scene entities to delete"),
            "entities": array_of(scene_entity(), "Scene entities to add or replace")
        },
        "required": ["deletions", "entities"]
    })
}

// ---- our own channels ------------------------------------------------------

fn own(title: &str, description: &str, fields: Value) -> Value {
    let mut properties = json!({
        "step": { "type": "integer", "minimum": 0, "description": "Control step index" },
        "time_s": { "type": "number", "minimum": 0, "description": "Simulation time since the start of the run, s" }
    });
    let extra = fields.as_object().expect("fields is an object").clone();
    let props = properties.as_object_mut().expect("object");
    let mut required: Vec<String> = vec!["step".into(), "time_s".into()];
    for (k, v) in extra {
        required.push(k.clone());
        props.insert(k, v);
    }
    json!({
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
        "required": required,
        "additionalProperties": false
    })
}

fn numbers(description: &str) -> Value {
    json!({ "type": "array", "items": { "type": "number" }, "description": description })
}

fn triple(description: &str) -> Value {
    json!({ "type": "array", "items": { "type": "number" }, "minItems": 3, "maxItems": 3, "description": description })
}

fn number(description: &str) -> Value {
    json!({ "type": "number", "description": description })
}

pub fn vehicle_state() -> Value {
    own(
        "blimpsim.VehicleState",
        "Vehicle velocity and waypoint tracking at a control step (the pose is on /tf)",
        json!({
            "velocity_world_mps": triple("Velocity, world frame, m/s"),
            "active_waypoint": { "type": "integer", "minimum": 0, "description": "Index of the active waypoint" },
            "active_waypoint_m": triple("Active waypoint position, world frame, m"),
            "distance_to_waypoint_m": { "type": "number", "minimum": 0, "description": "Distance to the active waypoint, m" }
        }),
    )
}

pub fn observation() -> Value {
    own("blimpsim.Observation", "The agent's observation", json!({ "values": numbers("Observation vector") }))
}

pub fn agent_action() -> Value {
    own("blimpsim.AgentAction", "The agent action a, normalised to [-1, 1]", json!({ "values": numbers("Action a") }))
}

pub fn base_command() -> Value {
    own(
        "blimpsim.BaseCommand",
        "The base-controller command u, normalised to [-1, 1]",
        json!({ "values": numbers("Command u") }),
    )
}

pub fn mixing_factor() -> Value {
    own(
        "blimpsim.MixingFactor",
        "The mixing factor q: mixed = q u + (1 - q) a",
        json!({ "q": { "type": "number", "minimum": 0, "maximum": 1, "description": "Mixing factor" } }),
    )
}

pub fn mixed_command() -> Value {
    own(
        "blimpsim.MixedCommand",
        "The mixed command sent to the vehicle, normalised to [-1, 1]",
        json!({ "values": numbers("Mixed command") }),
    )
}

pub fn reward() -> Value {
    own(
        "blimpsim.Reward",
        "Reward terms of the step",
        json!({
            "success": number("Success term"),
            "track": number("Tracking term"),
            "penalty": number("Action penalty term"),
            "total": number("Weighted total reward")
        }),
    )
}

pub fn wind() -> Value {
    own("blimpsim.Wind", "Wind at the vehicle", json!({ "wind_world_mps": triple("Wind velocity, world frame, m/s") }))
}

pub fn buoyancy() -> Value {
    own(
        "blimpsim.Buoyancy",
        "Buoyancy level",
        json!({ "level": { "type": "number", "minimum": 0, "description": "Buoyancy as a fraction of nominal lift" } }),
    )
}

pub fn waypoints() -> Value {
    own(
        "blimpsim.Waypoints",
        "All waypoints of the task; published when the list changes",
        json!({
            "waypoints_m": {
                "type": "array",
                "items": triple("Waypoint position, world frame, m"),
                "description": "Waypoints in order"
            }
        }),
    )
}

pub fn servos() -> Value {
    own(
        "blimpsim.ServoAngles",
        "Measured flap and thrust-vector stick angles (blimp)",
        json!({
            "flap_angles_rad": {
                "type": "array", "items": { "type": "number" }, "minItems": 4, "maxItems": 4,
                "description": "Flaps [top, bottom, left, right], rad: rudder flaps positive trailing edge to starboard, elevator flaps positive trailing edge up"
            },
            "stick_angle_rad": number("Thrust-vector stick tilt, rad, positive = thrust tilted backward (0 = up)")
        }),
    )
}

pub fn event() -> Value {
    let head = json!({
        "step": { "type": "integer", "minimum": 0, "description": "Control step index" },
        "time_s": { "type": "number", "minimum": 0, "description": "Simulation time since the start of the run, s" }
    });
    let variant = |kind: &str, extra: Value| {
        let mut props = head.as_object().expect("object").clone();
        props.insert("kind".into(), json!({ "const": kind }));
        let mut required = vec!["step".to_string(), "time_s".into(), "kind".into()];
        for (k, v) in extra.as_object().expect("object") {
            props.insert(k.clone(), v.clone());
            required.push(k.clone());
        }
        json!({ "type": "object", "properties": props, "required": required, "additionalProperties": false })
    };
    json!({
        "title": "blimpsim.Event",
        "description": "An episode event: waypoint hit, goal reached or timed out, success, failure with its reason, episode start/end",
        "oneOf": [
            variant("episode_start", json!({})),
            variant("episode_end", json!({})),
            variant("waypoint_hit", json!({
                "index": { "type": "integer", "minimum": 0, "description": "Index of the waypoint hit" },
                "hit_count": { "type": "integer", "minimum": 1, "description": "Waypoint hits so far in the run, this one included" }
            })),
            variant("goal_reached", json!({
                "index": { "type": "integer", "minimum": 0, "description": "Index of the goal (goals drawn so far, from 0)" },
                "hit_count": { "type": "integer", "minimum": 1, "description": "Goals reached so far in the run, this one included" }
            })),
            variant("goal_timed_out", json!({
                "index": { "type": "integer", "minimum": 0, "description": "Index of the goal that was not reached in time" }
            })),
            variant("success", json!({})),
            variant("failure", json!({ "reason": { "type": "string", "description": "Why the run failed" } }))
        ]
    })
}
