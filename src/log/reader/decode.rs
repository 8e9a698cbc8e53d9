//! Decoding: the messages of the intact chunks put back together into steps,
//! channel by channel, and the run metadata record parsed.

use super::super::messages::{self, FrameTransform};
use super::super::schema::{self, MESSAGE_ENCODING};
use super::super::types::{EventRecord, RewardTerms, RunMetadata, ServoAngles};
use super::super::{LogError, FORMAT_KEY, FORMAT_VERSION, METADATA_NAME};
use super::scan::ChannelDef;
use serde::Deserialize;
use std::collections::{BTreeMap, HashMap};

/// The parts of one step, filled channel by channel.
#[derive(Default)]
pub(super) struct Partial {
    pub(super) tf: Option<([f64; 3], [f64; 4])>,
    pub(super) state: Option<messages::VehicleState>,
    pub(super) observation: Option<Vec<f64>>,
    pub(super) action: Option<Vec<f64>>,
    pub(super) base_command: Option<Vec<f64>>,
    pub(super) q: Option<f64>,
    pub(super) mixed: Option<Vec<f64>>,
    pub(super) reward: Option<RewardTerms>,
    pub(super) wind: Option<[f64; 3]>,
    pub(super) buoyancy: Option<f64>,
    pub(super) waypoints: Option<Vec<[f64; 3]>>,
    pub(super) servos: Option<ServoAngles>,
    /// How many chunks had been skipped before this step's chunk: a waypoint
    /// list carried over a skipped chunk may be stale.
    pub(super) lost_before: usize,
}

/// A step with every required channel present.
pub(super) struct Complete {
    pub(super) tf: ([f64; 3], [f64; 4]),
    pub(super) state: messages::VehicleState,
    pub(super) observation: Vec<f64>,
    pub(super) action: Vec<f64>,
    pub(super) base_command: Vec<f64>,
    pub(super) q: f64,
    pub(super) mixed: Vec<f64>,
    pub(super) reward: RewardTerms,
    pub(super) wind: [f64; 3],
    pub(super) buoyancy: Option<f64>,
    pub(super) waypoints: Option<Vec<[f64; 3]>>,
    pub(super) servos: Option<ServoAngles>,
    pub(super) lost_before: usize,
}

impl Partial {
    /// The step, or the first required channel it has no message on.
    pub(super) fn complete(self) -> Result<Complete, &'static str> {
        Ok(Complete {
            tf: self.tf.ok_or(schema::TF)?,
            state: self.state.ok_or(schema::STATE)?,
            observation: self.observation.ok_or(schema::OBSERVATION)?,
            action: self.action.ok_or(schema::ACTION)?,
            base_command: self.base_command.ok_or(schema::BASE_COMMAND)?,
            q: self.q.ok_or(schema::Q)?,
            mixed: self.mixed.ok_or(schema::MIXED)?,
            reward: self.reward.ok_or(schema::REWARD)?,
            wind: self.wind.ok_or(schema::WIND)?,
            buoyancy: self.buoyancy,
            waypoints: self.waypoints,
            servos: self.servos,
            lost_before: self.lost_before,
        })
    }
}

pub(super) struct Collector {
    pub(super) channels: HashMap<u16, String>,
    pub(super) steps: BTreeMap<u64, Partial>,
    pub(super) events: Vec<EventRecord>,
    pub(super) metadata: Option<Result<RunMetadata, String>>,
    pub(super) lost_chunks: usize,
}

pub(super) fn parse<'a, T: Deserialize<'a>>(topic: &str, sequence: u32, data: &'a [u8]) -> Result<T, LogError> {
    serde_json::from_slice(data).map_err(|e| LogError::BadMessage {
        channel: topic.to_string(),
        step: sequence as u64,
        detail: e.to_string(),
    })
}

pub(super) fn check_step(topic: &str, sequence: u32, step: u64) -> Result<(), LogError> {
    if step != sequence as u64 {
        return Err(LogError::BadMessage {
            channel: topic.to_string(),
            step,
            detail: format!("step field {step} differs from the message sequence {sequence}"),
        });
    }
    Ok(())
}

impl Collector {
    fn step(&mut self, step: u64) -> &mut Partial {
        let lost = self.lost_chunks;
        self.steps.entry(step).or_insert_with(|| Partial { lost_before: lost, ..Partial::default() })
    }

    pub(super) fn message(
        &mut self,
        channel_id: u16,
        sequence: u32,
        data: &[u8],
        damaged: bool,
    ) -> Result<(), LogError> {
        let Some(topic) = self.channels.get(&channel_id) else {
            return Err(LogError::Corrupt(if damaged {
                format!(
                    "messages on channel id {channel_id}, whose definition was in a damaged part of the file \
                     (and the summary section, which repeats it, is unusable): nothing can be decoded"
                )
            } else {
                format!("message on undeclared channel id {channel_id}")
            }));
        };
        let topic = topic.clone();
        let topic = topic.as_str();
        let step = sequence as u64;
        match topic {
            schema::TF => {
                let m: FrameTransform = parse(topic, sequence, data)?;
                let t = m.translation;
                self.step(step).tf = Some(([t.x, t.y, t.z], m.rotation.to_wxyz()));
            }
            schema::STATE => {
                let m: messages::VehicleState = parse(topic, sequence, data)?;
                check_step(topic, sequence, m.step)?;
                self.step(step).state = Some(m);
            }
            schema::OBSERVATION | schema::ACTION | schema::BASE_COMMAND | schema::MIXED => {
                let m: messages::VectorMsg = parse(topic, sequence, data)?;
                check_step(topic, sequence, m.step)?;
                let p = self.step(step);
                let slot = match topic {
                    schema::OBSERVATION => &mut p.observation,
                    schema::ACTION => &mut p.action,
                    schema::BASE_COMMAND => &mut p.base_command,
                    _ => &mut p.mixed,
                };
                *slot = Some(m.values.into_owned());
            }
            schema::Q => {
                let m: messages::QMsg = parse(topic, sequence, data)?;
                check_step(topic, sequence, m.step)?;
                self.step(step).q = Some(m.q);
            }
            schema::REWARD => {
                let m: messages::RewardMsg = parse(topic, sequence, data)?;
                check_step(topic, sequence, m.step)?;
                self.step(step).reward =
                    Some(RewardTerms { success: m.success, track: m.track, penalty: m.penalty, total: m.total });
            }
            schema::WIND => {
                let m: messages::WindMsg = parse(topic, sequence, data)?;
                check_step(topic, sequence, m.step)?;
                self.step(step).wind = Some(m.wind_world_mps);
            }
            schema::BUOYANCY => {
                let m: messages::BuoyancyMsg = parse(topic, sequence, data)?;
                check_step(topic, sequence, m.step)?;
                self.step(step).buoyancy = Some(m.level);
            }
            schema::SERVOS => {
                let m: messages::ServosMsg = parse(topic, sequence, data)?;
                check_step(topic, sequence, m.step)?;
                self.step(step).servos =
                    Some(ServoAngles { flap_angles_rad: m.flap_angles_rad, stick_angle_rad: m.stick_angle_rad });
            }
            schema::WAYPOINTS => {
                let m: messages::WaypointsMsg = parse(topic, sequence, data)?;
                check_step(topic, sequence, m.step)?;
                self.step(step).waypoints = Some(m.waypoints_m.into_owned());
            }
            schema::EVENTS => {
                let e: EventRecord = parse(topic, sequence, data)?;
                check_step(topic, sequence, e.step)?;
                self.events.push(e);
            }
            // The scene is derived from the steps; other topics are not ours.
            _ => {}
        }
        Ok(())
    }

    pub(super) fn metadata(&mut self, name: &str, map: &BTreeMap<String, String>) {
        if name != METADATA_NAME || self.metadata.is_some() {
            return;
        }
        self.metadata = Some(parse_metadata(map));
    }

    pub(super) fn channel(&mut self, c: &ChannelDef) -> Result<(), LogError> {
        if c.encoding != MESSAGE_ENCODING && schema::channel(&c.topic).is_some() {
            return Err(LogError::Corrupt(format!(
                "channel {} has message encoding {:?}, expected {MESSAGE_ENCODING:?}",
                c.topic, c.encoding
            )));
        }
        // The first definition wins: it comes from a CRC-checked chunk or summary.
        self.channels.entry(c.id).or_insert_with(|| c.topic.clone());
        Ok(())
    }
}

pub(super) fn parse_metadata(map: &BTreeMap<String, String>) -> Result<RunMetadata, String> {
    match map.get(FORMAT_KEY) {
        Some(v) if v == FORMAT_VERSION => {}
        Some(v) => return Err(format!("unsupported log format {v:?} (this build reads {FORMAT_VERSION:?})")),
        None => return Err(format!("no {FORMAT_KEY:?} key")),
    }
    let mut obj = serde_json::Map::new();
    for (k, v) in map {
        if k == FORMAT_KEY {
            continue;
        }
        let value: serde_json::Value = serde_json::from_str(v).map_err(|e| format!("field {k:?} is not JSON: {e}"))?;
        obj.insert(k.clone(), value);
    }
    serde_json::from_value(serde_json::Value::Object(obj)).map_err(|e| e.to_string())
}
