//! The MCAP topics rpl writes, shared by the robot's recordings and the simulator's: JSON messages with
//! JSON schemas, under Foxglove's schema names where one fits (so Foxglove draws them) and `rpl.*` names
//! for the rest. Times are the recording's clock in nanoseconds.
//!
//! | topic | schema | content |
//! |---|---|---|
//! | `/tf` | foxglove.FrameTransform | world → robot (simulator), odom → robot (robot), world → odom (emulated run) |
//! | `/robot/pose` | foxglove.PoseInFrame | the robot's pose in the world frame |
//! | `/laser` | foxglove.LaserScan | the scan in the robot frame; a beam without a return is 0 |
//! | `/scene` | foxglove.SceneUpdate | (simulator) people (cylinders) and the goal (sphere) |
//! | `/map` | foxglove.SceneUpdate | (simulator) the map's walls (lines), once at the start |
//! | `/people` | foxglove.SceneUpdate | (robot) tracked people (blue), the companion (orange), the goal (red sphere) |
//! | `/sim/truth` | foxglove.SceneUpdate | (emulated run) the simulated world's people, companion, goal and the robot's true place |
//! | `/sim/end` | rpl.Stop | (emulated run) why the simulated world ended the episode |
//! | `/observation` | rpl.Observation | the policy's input: Eq. 11's 21 values, with names; a motion-layout policy's 27, with `layout` and `pedestrian_velocities` |
//! | `/action` | rpl.Action | (v_T, v_R) sent to the base; (robot) the policy's own and who set it (`in_charge`) |
//! | `/command` | rpl.KobukiCommand | the Base Control (speed mm/s, radius mm) of each control period |
//! | `/tick` | rpl.Tick | the time of each control period and, once stopped, why |
//! | `/stop` | rpl.Stop | a stop from outside the loop (Ctrl-C, a lost port) and its reason |
//! | `/raw/{laser,base,uwb}/{rx,tx}` | (raw, `application/octet-stream`) | every byte of a port, with its time |
//! | `/timing` | rpl.Timing | (robot) each control period's compute and scan-to-command latency |
//! | `/sim/fault` | rpl.Fault | (soak) a fault the emulators injected |
//!
//! Metadata records (`rpl.setup`, `rpl.episode`, `rpl.timing`) say how a recording was made. A live view
//! ([`live`], rpl-live) streams the same messages, and each metadata record as a message on
//! `/metadata/setup` and so on ([`metadata_topic`], [`METADATA`]); [`latched`] topics are sent again to a viewer that subscribes late.

use mcap::records::MessageHeader;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::io::{Seek, Write};

pub mod live;

/// A message schema: its name and JSON Schema text.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Schema {
    pub name: &'static str,
    pub json: &'static str,
}

const TIME: &str = r#"{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}}"#;

macro_rules! schema {
    ($name:literal, $props:literal) => {
        Schema {
            name: $name,
            json: concat!(
                r#"{"title":""#,
                $name,
                r#"","type":"object","properties":"#,
                $props,
                "}"
            ),
        }
    };
}

pub const FRAME_TRANSFORM: Schema = schema!(
    "foxglove.FrameTransform",
    r#"{"timestamp":{"type":"object"},"parent_frame_id":{"type":"string"},"child_frame_id":{"type":"string"},"translation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},"rotation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}}"#
);
pub const POSE_IN_FRAME: Schema = schema!(
    "foxglove.PoseInFrame",
    r#"{"timestamp":{"type":"object"},"frame_id":{"type":"string"},"pose":{"type":"object","properties":{"position":{"type":"object"},"orientation":{"type":"object"}}}}"#
);
pub const LASER_SCAN: Schema = schema!(
    "foxglove.LaserScan",
    r#"{"timestamp":{"type":"object"},"frame_id":{"type":"string"},"pose":{"type":"object"},"start_angle":{"type":"number"},"end_angle":{"type":"number"},"ranges":{"type":"array","items":{"type":"number"}},"intensities":{"type":"array","items":{"type":"number"}}}"#
);
pub const SCENE_UPDATE: Schema = schema!(
    "foxglove.SceneUpdate",
    r#"{"deletions":{"type":"array"},"entities":{"type":"array","items":{"type":"object","properties":{"timestamp":{"type":"object"},"frame_id":{"type":"string"},"id":{"type":"string"},"lifetime":{"type":"object"},"frame_locked":{"type":"boolean"},"metadata":{"type":"array"},"arrows":{"type":"array"},"cubes":{"type":"array"},"spheres":{"type":"array"},"cylinders":{"type":"array"},"lines":{"type":"array"},"triangles":{"type":"array"},"texts":{"type":"array"},"models":{"type":"array"}}}}}"#
);
pub const OBSERVATION: Schema = schema!(
    "rpl.Observation",
    r#"{"timestamp":{"type":"object"},"values":{"type":"array","items":{"type":"number"},"minItems":21,"maxItems":27},"layout":{"type":"string"},"pedestrian_velocities":{"type":"array"},"goal":{"type":"object"},"action":{"type":"object"},"pedestrians":{"type":"array"},"companion":{"type":"object"},"obstacles":{"type":"object"}}"#
);
/// An action (v_T, v_R); on the robot also the policy's own command before the filters (`policy`) and who set
/// the command (`in_charge`: stopped, aligning, policy, orca, search; `in_charge_level` 0-4 for a plot).
pub const ACTION: Schema = schema!(
    "rpl.Action",
    r#"{"timestamp":{"type":"object"},"v_t":{"type":"number"},"v_r":{"type":"number"},"policy":{"type":["object","null"]},"in_charge":{"type":"string"},"in_charge_level":{"type":"integer"}}"#
);
pub const KOBUKI_COMMAND: Schema = schema!(
    "rpl.KobukiCommand",
    r#"{"timestamp":{"type":"object"},"speed":{"type":"integer"},"radius":{"type":"integer"}}"#
);
pub const STOP: Schema = schema!(
    "rpl.Stop",
    r#"{"timestamp":{"type":"object"},"reason":{"type":"string"}}"#
);
pub const TICK: Schema = schema!(
    "rpl.Tick",
    r#"{"timestamp":{"type":"object"},"t":{"type":"number"},"stopped":{"type":["string","null"]}}"#
);
/// A fault injected by the emulators (the soak), when it took effect: its kind and numbers.
pub const FAULT: Schema = schema!(
    "rpl.Fault",
    r#"{"timestamp":{"type":"object"},"fault":{"type":"string"}}"#
);

/// One control period's timing on the robot (wall clock, microseconds; the scan-to-command latency in ms).
pub const TIMING: Schema = schema!(
    "rpl.Timing",
    r#"{"timestamp":{"type":"object"},"perception_us":{"type":"number"},"policy_us":{"type":"number"},"filters_us":{"type":"number"},"record_us":{"type":"number"},"compute_us":{"type":"number"},"written_after_tick_us":{"type":"number"},"scan_to_command_ms":{"type":["number","null"]}}"#
);

/// Every schema rpl writes.
pub const SCHEMAS: &[Schema] = &[
    FRAME_TRANSFORM,
    POSE_IN_FRAME,
    LASER_SCAN,
    SCENE_UPDATE,
    OBSERVATION,
    ACTION,
    KOBUKI_COMMAND,
    STOP,
    TICK,
    FAULT,
    TIMING,
    METADATA,
];

/// A recording's metadata record as a live message ([`metadata_topic`]): its entries as one JSON object.
pub const METADATA: Schema = schema!("rpl.Metadata", r#"{}"#);

/// Whether a viewer that subscribes to `topic` late gets its last message again: what is written once (the
/// map, the metadata: setup, parameters, the policy's checksum).
pub fn latched(topic: &str) -> bool {
    topic == "/map" || topic.starts_with("/metadata/")
}

/// A topic and its schema (None: raw bytes).
pub type Topic = (&'static str, Option<Schema>);

/// The topics the robot's runtime writes (`rpl-robot run`, and the emulated runs of `rpl-tools sim`).
pub const ROBOT_TOPICS: &[Topic] = &[
    ("/raw/laser/rx", None),
    ("/raw/laser/tx", None),
    ("/raw/base/rx", None),
    ("/raw/base/tx", None),
    ("/raw/uwb/rx", None),
    ("/raw/uwb/tx", None),
    ("/tf", Some(FRAME_TRANSFORM)),
    ("/robot/pose", Some(POSE_IN_FRAME)),
    ("/laser", Some(LASER_SCAN)),
    ("/people", Some(SCENE_UPDATE)),
    ("/observation", Some(OBSERVATION)),
    ("/action", Some(ACTION)),
    ("/command", Some(KOBUKI_COMMAND)),
    ("/tick", Some(TICK)),
    ("/stop", Some(STOP)),
];

/// What an emulated run (`rpl-tools sim`) writes besides [`ROBOT_TOPICS`]: the simulated world's truth.
pub const EMULATED_TOPICS: &[Topic] = &[("/sim/truth", Some(SCENE_UPDATE)), ("/sim/end", Some(STOP))];

/// The topics of the simulator's episodes (`rpl-train sim --record`).
pub const SIMULATOR_TOPICS: &[Topic] = &[
    ("/tf", Some(FRAME_TRANSFORM)),
    ("/robot/pose", Some(POSE_IN_FRAME)),
    ("/laser", Some(LASER_SCAN)),
    ("/map", Some(SCENE_UPDATE)),
    ("/scene", Some(SCENE_UPDATE)),
    ("/observation", Some(OBSERVATION)),
    ("/action", Some(ACTION)),
];

/// The JSON Schema of a Foxglove time, for readers that want it.
pub const TIME_SCHEMA: &str = TIME;

/// The message encoding of raw serial bytes.
pub const RAW_ENCODING: &str = "application/octet-stream";

/// The topic of a port's raw bytes in one direction (`rx`: received by the robot, `tx`: sent).
pub fn raw_topic(port: &str, rx: bool) -> String {
    format!("/raw/{port}/{}", if rx { "rx" } else { "tx" })
}

/// A person-sized cylinder (1.7 m tall) of `radius` at (x, y), for a SceneUpdate.
pub fn cylinder(x: f32, y: f32, radius: f32, color: Value) -> Value {
    json!({ "pose": pose(x, y, 0.0), "size": { "x": 2.0 * radius, "y": 2.0 * radius, "z": 1.7 }, "bottom_scale": 1.0, "top_scale": 1.0, "color": color })
}

/// A sphere of diameter `size` at (x, y), for a SceneUpdate.
pub fn sphere(x: f32, y: f32, size: f32, color: Value) -> Value {
    json!({ "pose": pose(x, y, 0.0), "size": { "x": size, "y": size, "z": size }, "color": color })
}

/// One SceneUpdate entity in `frame` with its cylinders, spheres and lines.
pub fn entity(ns: u64, frame: &str, id: &str, cylinders: Vec<Value>, spheres: Vec<Value>, lines: Vec<Value>) -> Value {
    json!({
        "timestamp": time(ns), "frame_id": frame, "id": id, "lifetime": { "sec": 0, "nsec": 0 },
        "frame_locked": false, "metadata": [], "arrows": [], "cubes": [], "spheres": spheres, "cylinders": cylinders,
        "lines": lines, "triangles": [], "texts": [], "models": [],
    })
}

/// A SceneUpdate message of `entities`.
pub fn scene_update(entities: Vec<Value>) -> Value {
    json!({ "deletions": [], "entities": entities })
}

/// A time in Foxglove's {sec, nsec} form.
pub fn time(ns: u64) -> Value {
    json!({ "sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000 })
}

/// A planar pose (x, y, heading) as a Foxglove pose.
pub fn pose(x: f32, y: f32, phi: f32) -> Value {
    let (s, c) = ((phi / 2.0).sin(), (phi / 2.0).cos());
    json!({ "position": { "x": x, "y": y, "z": 0.0 }, "orientation": { "x": 0.0, "y": 0.0, "z": s, "w": c } })
}

/// An RGBA colour.
pub fn color(r: f32, g: f32, b: f32, a: f32) -> Value {
    json!({ "r": r, "g": g, "b": b, "a": a })
}

/// The rpl.Observation message of an observation in `layout` (its `values` are the layout's 21 or 27).
pub fn observation(ns: u64, o: &rpl_core::Observation, layout: rpl_core::observation::Layout) -> Value {
    let polar = |p: rpl_core::Polar| json!({ "d": p.d, "phi": p.phi });
    let f = o.obstacles();
    let mut v = json!({
        "timestamp": time(ns),
        "values": o.values(layout).to_vec(),
        "goal": polar(o.goal()),
        "action": { "v_t": o.action().v_t, "v_r": o.action().v_r },
        "pedestrians": (0..rpl_core::N_PED).map(|j| polar(o.pedestrian(j))).collect::<Vec<_>>(),
        "companion": polar(o.companion()),
        "obstacles": {
            "front": f.front, "left_near": polar(f.left_near), "right_near": polar(f.right_near),
            "left_far": polar(f.left_far), "right_far": polar(f.right_far),
        },
    });
    // The paper layout's message is what it was before the motion layout existed.
    if layout == rpl_core::observation::Layout::Motion {
        let velocity = |p: rpl_core::Point| json!({ "x": p.x, "y": p.y });
        v["layout"] = json!(layout.name());
        v["pedestrian_velocities"] = json!((0..rpl_core::N_PED)
            .map(|j| velocity(o.pedestrian_velocity(j)))
            .collect::<Vec<_>>());
    }
    v
}

/// An MCAP writer that registers each topic's schema and channel on first use, and (with a [`live::Tap`])
/// hands a copy of every message to a live view.
pub struct Recorder<W: Write + Seek> {
    writer: Option<mcap::Writer<W>>,
    live: Option<live::Tap>,
    channels: BTreeMap<String, u16>,
    sequence: u32,
    /// The latest log time written: a live metadata message's time.
    now_ns: u64,
}

impl<W: Write + Seek> Recorder<W> {
    pub fn new(w: W) -> Result<Self, mcap::McapError> {
        Ok(Self::with(Some(mcap::Writer::new(w)?), None))
    }

    /// A recorder to a file, to a live view, or both; None when neither is given.
    pub fn open(file: Option<W>, live: Option<live::Tap>) -> Result<Option<Self>, mcap::McapError> {
        if file.is_none() && live.is_none() {
            return Ok(None);
        }
        Ok(Some(Self::with(file.map(mcap::Writer::new).transpose()?, live)))
    }

    fn with(writer: Option<mcap::Writer<W>>, live: Option<live::Tap>) -> Self {
        Recorder {
            writer,
            live,
            channels: BTreeMap::new(),
            sequence: 0,
            now_ns: 0,
        }
    }

    /// Writes `message` on `topic` at `log_time_ns`.
    pub fn write(
        &mut self,
        topic: &str,
        schema: &Schema,
        log_time_ns: u64,
        message: &Value,
    ) -> Result<(), mcap::McapError> {
        let data = serde_json::to_vec(message).map_err(|e| mcap::McapError::from(std::io::Error::other(e)))?;
        self.send(topic, Some(schema), log_time_ns, &data)
    }

    /// Writes raw bytes (a serial port's traffic) on `topic`, schemaless, encoding
    /// [`RAW_ENCODING`].
    pub fn write_bytes(&mut self, topic: &str, log_time_ns: u64, data: &[u8]) -> Result<(), mcap::McapError> {
        self.send(topic, None, log_time_ns, data)
    }

    /// Registers `topic` on first use (a JSON channel with `schema`, or a raw one without) and writes `data`.
    fn send(
        &mut self,
        topic: &str,
        schema: Option<&Schema>,
        log_time_ns: u64,
        data: &[u8],
    ) -> Result<(), mcap::McapError> {
        self.now_ns = self.now_ns.max(log_time_ns);
        if let Some(live) = &self.live {
            live.push(live::Message {
                topic: topic.to_owned(),
                schema: schema.copied(),
                log_time: log_time_ns,
                data: data.to_vec(),
            });
        }
        let Some(writer) = self.writer.as_mut() else {
            return Ok(());
        };
        let channel = match self.channels.get(topic) {
            Some(&c) => c,
            None => {
                let c = match schema {
                    Some(s) => {
                        let id = writer.add_schema(s.name, "jsonschema", s.json.as_bytes())?;
                        writer.add_channel(id, topic, "json", &BTreeMap::new())?
                    }
                    None => writer.add_channel(0, topic, RAW_ENCODING, &BTreeMap::new())?,
                };
                self.channels.insert(topic.to_owned(), c);
                c
            }
        };
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        writer.write_to_known_channel(&header, data)
    }

    /// Ends the current chunk and flushes it to the file: a run killed after this reads back to here.
    pub fn flush(&mut self) -> Result<(), mcap::McapError> {
        match self.writer.as_mut() {
            Some(w) => w.flush(),
            None => Ok(()),
        }
    }

    /// Attaches a file (for example the policy the run used). Not streamed live (its checksum is in the
    /// metadata).
    pub fn attach(&mut self, name: &str, data: &[u8]) -> Result<(), mcap::McapError> {
        let Some(writer) = self.writer.as_mut() else {
            return Ok(());
        };
        writer.attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: name.to_owned(),
            media_type: "application/octet-stream".to_owned(),
            data: std::borrow::Cow::Borrowed(data),
        })
    }

    /// Adds a metadata record (for example how a recording was made); live, a latched message on
    /// [`metadata_topic`].
    pub fn metadata(&mut self, name: &str, entries: BTreeMap<String, String>) -> Result<(), mcap::McapError> {
        if let Some(live) = &self.live {
            live.push(live::Message {
                topic: metadata_topic(name),
                schema: Some(METADATA),
                log_time: self.now_ns,
                data: metadata_message(&entries),
            });
        }
        let Some(writer) = self.writer.as_mut() else {
            return Ok(());
        };
        writer.write_metadata(&mcap::records::Metadata {
            name: name.to_owned(),
            metadata: entries,
        })
    }

    /// Writes the summary and flushes; the file is complete after this (the live view's queue stays open:
    /// its owner closes it).
    pub fn finish(self) -> Result<(), mcap::McapError> {
        match self.writer {
            Some(mut w) => w.finish().map(|_| ()),
            None => Ok(()),
        }
    }
}

/// The live topic of metadata record `name`: `rpl.setup` on `/metadata/setup` (no dots: Foxglove's message
/// paths read a dot as a field).
pub fn metadata_topic(name: &str) -> String {
    format!(
        "/metadata/{}",
        name.strip_prefix("rpl.").unwrap_or(name).replace('.', "_")
    )
}

/// The live message of a metadata record: its entries as one JSON object.
pub fn metadata_message(entries: &BTreeMap<String, String>) -> Vec<u8> {
    // A map of strings always serialises.
    serde_json::to_vec(entries).unwrap_or_default()
}

/// The longest record read from a recording (bytes): far above any this project writes (the largest, a policy
/// attachment, is 221 KB; chunks are compressed to well under a MiB), far below what a corrupted length field
/// can ask for.
pub const MAX_RECORD: usize = 64 << 20;

/// One message of a recording.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Recorded {
    pub channel: std::sync::Arc<Channel>,
    pub log_time: u64,
    pub data: Vec<u8>,
}

/// What a recording says of one of its channels.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Channel {
    pub topic: String,
    /// The message encoding ("json", or "" for raw bytes).
    pub encoding: String,
    /// The schema's name ("" when it has none).
    pub schema: String,
}

/// A recording's messages in file order, for files that come from outside. mcap 0.26's `MessageStream`
/// reserves what a chunk's length fields say unchecked: found by the `mcap_replay` fuzz target (tests/fuzz), a
/// corrupted chunk asked for 1 PB and aborted the process. Its sans-IO reader with a record length limit
/// ([`MAX_RECORD`]) refuses such a record with an error instead (tested below).
pub fn messages(recording: &[u8]) -> Messages<'_> {
    Messages {
        reader: mcap::sans_io::LinearReader::new_with_options(
            mcap::sans_io::LinearReaderOptions::default().with_record_length_limit(MAX_RECORD),
        ),
        rest: recording,
        schemas: BTreeMap::new(),
        channels: BTreeMap::new(),
        metadata: Vec::new(),
    }
}

/// Whether a summary's index (`offset`, `length`) lies within a recording of `len` bytes. mcap 0.26's
/// `read::metadata` and `read::attachment` add the two unchecked: found by the `mcap_replay` fuzz target, an
/// index whose sum overflows panics there (or, wrapped, slices backwards).
fn within(offset: u64, length: u64, len: usize) -> bool {
    offset.checked_add(length).is_some_and(|end| end <= len as u64)
}

/// The metadata record a summary's index names, for files that come from outside: an index pointing outside
/// the file is [`mcap::McapError::BadIndex`], not a panic (tested below).
pub fn metadata_at(
    recording: &[u8],
    index: &mcap::records::MetadataIndex,
) -> mcap::McapResult<mcap::records::Metadata> {
    if !within(index.offset, index.length, recording.len()) {
        return Err(mcap::McapError::BadIndex);
    }
    mcap::read::metadata(recording, index)
}

/// The attachment a summary's index names, for files that come from outside (as [`metadata_at`]).
pub fn attachment_at<'a>(
    recording: &'a [u8],
    index: &mcap::records::AttachmentIndex,
) -> mcap::McapResult<mcap::Attachment<'a>> {
    if !within(index.offset, index.length, recording.len()) {
        return Err(mcap::McapError::BadIndex);
    }
    mcap::read::attachment(recording, index)
}

/// A recording's messages in log-time order (file order among equal times), with its metadata records as
/// messages on [`metadata_topic`] at the first message's time: what a live view plays.
pub fn messages_and_metadata(recording: &[u8]) -> Result<Vec<Recorded>, mcap::McapError> {
    let mut it = messages(recording);
    let mut all: Vec<Recorded> = it.by_ref().collect::<Result<_, _>>()?;
    let t0 = all.iter().map(|m| m.log_time).min().unwrap_or(0);
    for (name, entries) in std::mem::take(&mut it.metadata) {
        all.push(Recorded {
            channel: std::sync::Arc::new(Channel {
                topic: metadata_topic(&name),
                encoding: "json".into(),
                schema: METADATA.name.into(),
            }),
            log_time: t0,
            data: metadata_message(&entries),
        });
    }
    all.sort_by_key(|m| m.log_time);
    Ok(all)
}

/// The iterator of [`messages`].
pub struct Messages<'a> {
    reader: mcap::sans_io::LinearReader,
    rest: &'a [u8],
    schemas: BTreeMap<u16, String>,
    channels: BTreeMap<u16, std::sync::Arc<Channel>>,
    /// The metadata records read so far: (name, entries).
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
}

impl Iterator for Messages<'_> {
    type Item = Result<Recorded, mcap::McapError>;

    fn next(&mut self) -> Option<Self::Item> {
        use mcap::records::Record;
        use mcap::sans_io::LinearReadEvent;
        while let Some(event) = self.reader.next_event() {
            match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let n = need.min(self.rest.len());
                    self.reader.insert(n).copy_from_slice(&self.rest[..n]);
                    self.reader.notify_read(n);
                    self.rest = &self.rest[n..];
                }
                Ok(LinearReadEvent::Record { opcode, data }) => match mcap::parse_record(opcode, data) {
                    Ok(Record::Schema { header, .. }) => {
                        self.schemas.insert(header.id, header.name);
                    }
                    Ok(Record::Channel(c)) => {
                        let channel = Channel {
                            schema: self.schemas.get(&c.schema_id).cloned().unwrap_or_default(),
                            topic: c.topic,
                            encoding: c.message_encoding,
                        };
                        self.channels.insert(c.id, std::sync::Arc::new(channel));
                    }
                    Ok(Record::Message { header, data }) => {
                        return Some(match self.channels.get(&header.channel_id) {
                            Some(channel) => Ok(Recorded {
                                channel: channel.clone(),
                                log_time: header.log_time,
                                data: data.into_owned(),
                            }),
                            None => Err(mcap::McapError::UnknownChannel(header.sequence, header.channel_id)),
                        });
                    }
                    Ok(Record::Metadata(m)) => self.metadata.push((m.name, m.metadata)),
                    Ok(_) => {}
                    Err(e) => return Some(Err(e)),
                },
                Err(e) => return Some(Err(e)),
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schemas_are_valid_json_with_their_names() {
        for s in SCHEMAS {
            let v: Value = serde_json::from_str(s.json).unwrap_or_else(|e| panic!("{}: {e}", s.name));
            assert_eq!(v["title"], s.name);
        }
        let _: Value = serde_json::from_str(TIME_SCHEMA).unwrap();
    }

    /// A recording of `n` messages, uncompressed (so that a test can find and damage its records).
    fn small_recording(n: u64) -> Vec<u8> {
        let mut buf = std::io::Cursor::new(Vec::new());
        let mut r = Recorder::new(&mut buf).unwrap();
        for k in 0..n {
            r.write_bytes("/raw/base/rx", k * 100_000_000, &[k as u8; 8]).unwrap();
        }
        r.finish().unwrap();
        buf.into_inner()
    }

    #[test]
    fn messages_read_what_the_recorder_wrote() {
        let bytes = small_recording(4);
        let ours: Vec<Recorded> = messages(&bytes).collect::<Result<_, _>>().unwrap();
        let theirs: Vec<_> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(ours.len(), 4);
        for (a, b) in ours.iter().zip(&theirs) {
            assert_eq!(
                (
                    a.channel.topic.as_str(),
                    a.channel.encoding.as_str(),
                    a.log_time,
                    &a.data[..]
                ),
                (
                    b.channel.topic.as_str(),
                    b.channel.message_encoding.as_str(),
                    b.log_time,
                    &b.data[..]
                )
            );
            assert_eq!(
                a.channel.schema,
                b.channel.schema.as_ref().map_or("", |s| s.name.as_str())
            );
        }
        // Cut anywhere: an error or fewer messages, never a panic.
        for cut in 0..bytes.len() {
            let _ = messages(&bytes[..cut]).take(10).count();
        }
    }

    /// The input the `mcap_replay` fuzz target found, rebuilt small: a zstd chunk whose first record, once
    /// decompressed, claims 2^50 bytes. mcap's `MessageStream` reserves that and aborts the process (so this
    /// test cannot call it); [`messages`] gives an error.
    #[test]
    fn a_record_claiming_a_petabyte_is_an_error_not_an_abort() {
        let mut content = vec![0x05u8]; // a Message record
        content.extend_from_slice(&(1u64 << 50).to_le_bytes());
        content.extend_from_slice(&[0u8; 64]);
        let compressed = zstd::encode_all(&content[..], 3).unwrap();
        let mut chunk = Vec::new();
        chunk.extend_from_slice(&0u64.to_le_bytes()); // message start time
        chunk.extend_from_slice(&0u64.to_le_bytes()); // message end time
        chunk.extend_from_slice(&(content.len() as u64).to_le_bytes()); // uncompressed size
        chunk.extend_from_slice(&0u32.to_le_bytes()); // uncompressed CRC (0: none)
        chunk.extend_from_slice(&4u32.to_le_bytes());
        chunk.extend_from_slice(b"zstd");
        chunk.extend_from_slice(&(compressed.len() as u64).to_le_bytes());
        chunk.extend_from_slice(&compressed);
        let mut file = b"\x89MCAP0\r\n".to_vec();
        let header = [0u32.to_le_bytes(), 0u32.to_le_bytes()].concat(); // empty profile and library
        file.push(0x01);
        file.extend_from_slice(&(header.len() as u64).to_le_bytes());
        file.extend_from_slice(&header);
        file.push(0x06);
        file.extend_from_slice(&(chunk.len() as u64).to_le_bytes());
        file.extend_from_slice(&chunk);
        let read: Vec<_> = messages(&file).take(10).collect();
        assert!(
            matches!(read.last(), Some(Err(mcap::McapError::RecordTooLarge { .. }))),
            "{read:?}"
        );
    }

    #[test]
    fn an_index_pointing_outside_the_file_is_an_error_not_a_panic() {
        let file = small_recording(3);
        let mut buf = std::io::Cursor::new(Vec::new());
        let mut r = Recorder::new(&mut buf).unwrap();
        r.attach("policy.rplw", b"weights").unwrap();
        r.metadata("rpl.setup", BTreeMap::from([("k".to_string(), "v".to_string())]))
            .unwrap();
        r.finish().unwrap();
        let file2 = buf.into_inner();
        let summary = mcap::Summary::read(&file2).unwrap().unwrap();
        assert!(!summary.metadata_indexes.is_empty() && !summary.attachment_indexes.is_empty());
        for bytes in [&file[..], &file2[..]] {
            let summary = mcap::Summary::read(bytes).unwrap().unwrap();
            // Past the end by overflow, by a huge length, and by one byte.
            let outside = [(u64::MAX - 3, 16), (3, u64::MAX), (0, bytes.len() as u64 + 1)];
            for m in &summary.metadata_indexes {
                assert!(metadata_at(bytes, m).is_ok());
                for (offset, length) in outside {
                    let bad = mcap::records::MetadataIndex {
                        offset,
                        length,
                        ..m.clone()
                    };
                    assert!(matches!(metadata_at(bytes, &bad), Err(mcap::McapError::BadIndex)));
                }
            }
            for a in &summary.attachment_indexes {
                assert!(attachment_at(bytes, a).is_ok());
                for (offset, length) in outside {
                    let bad = mcap::records::AttachmentIndex {
                        offset,
                        length,
                        ..a.clone()
                    };
                    assert!(matches!(attachment_at(bytes, &bad), Err(mcap::McapError::BadIndex)));
                }
            }
        }
    }

    #[test]
    fn the_live_tap_gets_what_the_file_gets_and_the_metadata_as_messages() {
        let tap = live::Tap::new(live::CAPACITY);
        let mut buf = std::io::Cursor::new(Vec::new());
        let mut r = Recorder::open(Some(&mut buf), Some(tap.clone())).unwrap().unwrap();
        r.metadata(
            "rpl.setup",
            BTreeMap::from([("filter".to_owned(), "orca-search".to_owned())]),
        )
        .unwrap();
        r.write_bytes("/raw/base/rx", 5, &[0xaa, 0x55]).unwrap();
        r.write(
            "/tick",
            &TICK,
            7,
            &json!({ "timestamp": time(7), "t": 0.0, "stopped": null }),
        )
        .unwrap();
        r.finish().unwrap();
        tap.close();
        let mut live = Vec::new();
        while let live::Popped::Message(m) = tap.pop(std::time::Duration::ZERO) {
            live.push(m);
        }
        assert_eq!(live[0].topic, "/metadata/setup");
        assert!(latched(&live[0].topic));
        assert_eq!(live[0].data, br#"{"filter":"orca-search"}"#);
        let bytes = buf.into_inner();
        let recorded: Vec<Recorded> = messages(&bytes).collect::<Result<_, _>>().unwrap();
        assert_eq!(recorded.len(), 2);
        for (l, f) in live[1..].iter().zip(&recorded) {
            assert_eq!(
                (l.topic.as_str(), l.log_time, &l.data),
                (f.channel.topic.as_str(), f.log_time, &f.data)
            );
            assert_eq!(l.schema.map_or("", |s| s.name), f.channel.schema);
        }
        // Live only: no file, the same messages.
        let tap2 = live::Tap::new(8);
        let mut r = Recorder::<std::io::Cursor<Vec<u8>>>::open(None, Some(tap2.clone()))
            .unwrap()
            .unwrap();
        r.write_bytes("/raw/base/rx", 5, &[0xaa, 0x55]).unwrap();
        r.finish().unwrap();
        assert_eq!(tap2.counts().pushed, 1);
        assert!(Recorder::<std::io::Cursor<Vec<u8>>>::open(None, None)
            .unwrap()
            .is_none());
    }

    #[test]
    fn a_recording_reads_back() {
        let mut buf = std::io::Cursor::new(Vec::new());
        let mut r = Recorder::new(&mut buf).unwrap();
        for k in 0..5u64 {
            r.write(
                "/action",
                &ACTION,
                k * 100_000_000,
                &json!({ "timestamp": time(k * 100_000_000), "v_t": 0.1 * k as f64, "v_r": 0.0 }),
            )
            .unwrap();
        }
        r.finish().unwrap();
        let bytes = buf.into_inner();
        let msgs: Vec<_> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(msgs.len(), 5);
        assert_eq!(msgs[3].channel.topic, "/action");
        assert_eq!(msgs[3].channel.schema.as_ref().unwrap().name, "rpl.Action");
        let v: Value = serde_json::from_slice(&msgs[3].data).unwrap();
        assert!((v["v_t"].as_f64().unwrap() - 0.3).abs() < 1e-9);
    }
}
