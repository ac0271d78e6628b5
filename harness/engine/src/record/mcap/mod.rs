//! A run recorded as MCAP, for Foxglove and the `mcap` tools.
//!
//! ## The file
//!
//! The magic and a header (profile `""`, library `"hilbench <version>"`); then, outside chunks,
//! the scenario file as an attachment (`application/toml`, log and create time 0, with its CRC)
//! and one metadata record named `"hilbench"` holding the pairs given to [`McapSink::new`];
//! then zstd chunks (level 1, about 128 KiB of records each) holding the messages, each channel's
//! record in the chunk where the channel is first used (its schema's there too, the first time),
//! each chunk followed by one message index per channel in it; the data end record with the
//! data section's CRC. The summary section repeats every schema and channel, and holds the
//! statistics, the chunk indexes (with their message index offsets), the attachment and
//! metadata indexes and the summary offsets; the footer carries the summary's CRC. So indexed
//! readers (Foxglove, `mcap` with a summary) seek by time and streaming ones read it front to
//! back.
//!
//! We write this container ourselves (`writer.rs`); the `mcap` crate only reads it (replay,
//! tests). Its writer streamed every message into zstd as about seven small writes, each a
//! compression call and two CRC updates, which made a recorded trial cost over 3x the
//! unrecorded one (issue 16); ours appends records to a buffer and compresses a full chunk in
//! one zstd call (single-threaded, so one run's file is byte for byte the same on every
//! machine) with one CRC of it.
//!
//! ## Topics
//!
//! Trials restart virtual time at zero, so they overlap in time and are separated by topic;
//! `{case}` is the case label with every character outside `[A-Za-z0-9_.=-]` replaced by `_`
//! (`"Kp=2 Ki=0.5"` → `Kp=2_Ki=0.5`; an empty label is `_`; when two labels come out the same,
//! the later one gets `_2`, `_3`, … appended), and `{k}` is the trial index given to
//! [`RecordSink::begin_trial`]. Per-trial channels carry the metadata `case` (the label as
//! given) and `trial`.
//!
//! The per-trial `can`, values and `events` messages are protobuf by default
//! ([`RecordFormat::Protobuf`]: `message_encoding = "protobuf"`, each schema of encoding
//! `protobuf` holding a serialized `google.protobuf.FileDescriptorSet` of its message, which
//! Foxglove and the `mcap` protobuf decoders read without the `.proto` files), or JSON
//! ([`RecordFormat::Json`]: `message_encoding = "json"` with `jsonschema` schemas, the format
//! before protobuf). The results, a few per run, are JSON with a `jsonschema` schema in both.
//! Foxglove decodes and plots either without plugins.
//!
//! | topic | schema name | message (protobuf: [`proto`](super::proto); JSON) |
//! |---|---|---|
//! | `/{case}/trial{k}/can` | `hilbench.CanFrame` | `t_ns, id, extended, remote, dlc, data, sender`; JSON `{"t_ns":5000000,"id":256,"extended":false,"remote":false,"dlc":2,"data":[0,2],"sender":"PLANT"}` |
//! | `/{case}/trial{k}/{channel}` | `hilbench.values.{channel}` | `t_ns` then one double per name; JSON `{"t_ns":5000000,"angle_deg":12.5,"rate_dps":null}` |
//! | `/{case}/trial{k}/events` | `hilbench.Event` | `t_ns, kind, detail`; JSON `{"t_ns":…,"kind":"end_stop","detail":"…"}` |
//! | `/{case}/trial{k}/result` | `hilbench.Result` | the trial's result JSON, as given |
//! | `/run/result` | `hilbench.Result` | the run's result JSON, as given |
//!
//! - `can`: `id` is the raw 11- or 29-bit identifier; `data` the data bytes (empty for a remote
//!   frame, whose requested length is `dlc`); `sender` the sending node.
//! - Values: one number per name given for that channel, plus `t_ns`. In protobuf the values
//!   are doubles numbered 2, 3, … in the order of the names, and a non-finite value is written
//!   as it is (a double carries NaN and ±infinity); the message name is the channel name with
//!   characters outside `[A-Za-z0-9_]` replaced by `_`, each field's `json_name` the value name
//!   as given (see [`proto`](super::proto)). In JSON a non-finite value is written as `null`
//!   (JSON has neither NaN nor infinity) and the schema types every value `["number", "null"]`.
//!   A channel's schema is built at its first call, from its names; a channel name must itself
//!   be in `[A-Za-z0-9_.=-]` and not `can`, `events` or `result`.
//! - Results: [`RecordSink::trial_result`] writes the trial's (`/{case}/trial{k}/result`, at
//!   most one per trial), [`RecordSink::run_result`] the run's (`/run/result`, at time zero). The text must be a JSON object; the schema is
//!   `{"type":"object"}`.
//!
//! Message `log_time` and `publish_time` are the virtual time in nanoseconds; `sequence` counts
//! from 0 per channel. The exact schemas are [`can_schema`], [`values_schema`],
//! [`event_schema`] and [`result_schema`] (JSON) and [`proto::can_descriptor`](super::proto::can_descriptor),
//! [`proto::values_descriptor`](super::proto::values_descriptor) and
//! [`proto::event_descriptor`](super::proto::event_descriptor) (protobuf).
//!
//! ## Always readable
//!
//! A call that breaks the contract (a frame before any trial, a values channel whose names
//! changed, a result that is not a JSON object, any call after `finish`) is refused with
//! [`RecordError::Format`] before anything is written, so the file stays valid. `finish` writes
//! the summary and footer; dropping an unfinished sink finishes it, ignoring errors, so an early
//! return or a panic still leaves a file every MCAP reader opens — call
//! [`RecordSink::finish`] (or [`McapSink::into_inner`]) to see the errors. Only a failure of the
//! underlying writer itself (disk full) can leave a truncated file; after one, every call
//! fails and nothing more is written. Messages reach the underlying writer a chunk at a time,
//! so a process killed outright (not a panic) loses the open chunk and the summary.
//!
//! The code: `schema.rs` holds the formats and the JSON schemas, `writer.rs` the MCAP
//! container, `tests.rs` the tests of what the sink records and `indexed_tests.rs` those of the
//! container (indexes, CRCs, statistics, many chunks).

mod schema;
mod writer;
pub use schema::{can_schema, event_schema, result_schema, sanitize, values_schema, RecordFormat};

use std::collections::{BTreeMap, HashMap, HashSet};
use std::fmt;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use super::proto;
use hilbench_core::record::{RecordError, RecordSink};
use hilbench_core::{CanFrame, Frame, SimTime};
use serde::Serialize;
use serde_json::Value;
use writer::McapWriter;

/// The header's library field.
pub const LIBRARY: &str = concat!("hilbench ", env!("CARGO_PKG_VERSION"));
/// The topic of the whole run's result.
pub const RUN_RESULT_TOPIC: &str = "/run/result";
/// The name of the metadata record holding the pairs given to [`McapSink::new`].
pub const METADATA_NAME: &str = "hilbench";
/// The media type of the scenario attachment.
pub const SCENARIO_MEDIA_TYPE: &str = "application/toml";
/// Schema name of the `can` topics.
pub const CAN_SCHEMA_NAME: &str = "hilbench.CanFrame";
/// Schema name of the `events` topics.
pub const EVENT_SCHEMA_NAME: &str = "hilbench.Event";
/// Schema name of the result topics.
pub const RESULT_SCHEMA_NAME: &str = "hilbench.Result";

const JSON: &str = "json";
const JSON_SCHEMA: &str = "jsonschema";
const PROTOBUF: &str = "protobuf";
/// Per-trial topic names that a values channel may not take.
const RESERVED_CHANNELS: [&str; 3] = ["can", "events", "result"];

fn format_error(msg: impl Into<String>) -> RecordError {
    RecordError::Format(format!("mcap: {}", msg.into()))
}

/// A channel written to: its id and next sequence number.
#[derive(Debug, Clone, Copy)]
struct Chan {
    id: u16,
    seq: u32,
}

/// A values channel as fixed at its first call.
#[derive(Debug)]
struct ValuesDef {
    /// The channel name.
    name: String,
    schema_id: u16,
    names: Vec<String>,
    encoder: ValuesEncoder,
}

/// What a values message is written with.
#[derive(Debug)]
enum ValuesEncoder {
    /// `,"name":` for each name, JSON-escaped.
    Json(Vec<Vec<u8>>),
    /// The doubles' field keys.
    Protobuf(proto::ValuesKeys),
}

/// The trial being recorded.
#[derive(Debug)]
struct Trial {
    case: String,
    trial: u32,
    /// `/{case}/trial{k}`.
    prefix: String,
    can: Option<Chan>,
    events: Option<Chan>,
    result: Option<Chan>,
    /// Per values channel (by its index in `McapSink::values`), its channel in this trial.
    values: Vec<Option<Chan>>,
}

#[derive(Serialize)]
struct CanMessage<'a> {
    t_ns: u64,
    id: u32,
    extended: bool,
    remote: bool,
    dlc: usize,
    data: &'a [u8],
    sender: &'a str,
}

#[derive(Serialize)]
struct EventMessage<'a> {
    t_ns: u64,
    kind: &'a str,
    detail: &'a str,
}

/// Records a run as MCAP; see the [module documentation](self).
pub struct McapSink<W: Write + Seek> {
    /// `None` once finished.
    writer: Option<McapWriter<W>>,
    format: RecordFormat,
    /// The underlying writer after `finish`, for [`McapSink::into_inner`].
    inner: Option<W>,
    can_schema: u16,
    event_schema: u16,
    result_schema: u16,
    /// The values channels in the order of their first calls (a handful: a linear search,
    /// starting where the last call's channel ends, beats hashing the name).
    values: Vec<ValuesDef>,
    /// Where the next values call's channel probably is (the calls repeat in one order).
    values_hint: usize,
    /// Case label → topic segment.
    segments: HashMap<String, String>,
    used_segments: HashSet<String>,
    begun: HashSet<(String, u32)>,
    trial: Option<Trial>,
    run_result: Option<Chan>,
    /// The message being written, reused.
    buf: Vec<u8>,
}

impl<W: Write + Seek> fmt::Debug for McapSink<W> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("McapSink")
            .field("finished", &self.writer.is_none())
            .field("format", &self.format)
            .field("trial", &self.trial)
            .field(
                "values_channels",
                &self.values.iter().map(|d| &d.name).collect::<Vec<_>>(),
            )
            .finish_non_exhaustive()
    }
}

impl McapSink<BufWriter<File>> {
    /// Creates (or truncates) the MCAP file at `path`; see [`McapSink::new`].
    pub fn create(
        path: impl AsRef<Path>,
        scenario_name: &str,
        scenario_text: &str,
        metadata: &[(&str, &str)],
    ) -> Result<Self, RecordError> {
        Self::create_with_format(
            path,
            RecordFormat::Protobuf,
            scenario_name,
            scenario_text,
            metadata,
        )
    }

    /// [`McapSink::create`] with the messages in `format`.
    pub fn create_with_format(
        path: impl AsRef<Path>,
        format: RecordFormat,
        scenario_name: &str,
        scenario_text: &str,
        metadata: &[(&str, &str)],
    ) -> Result<Self, RecordError> {
        let file = File::create(path)?;
        Self::new_with_format(
            BufWriter::new(file),
            format,
            scenario_name,
            scenario_text,
            metadata,
        )
    }
}

impl<W: Write + Seek> McapSink<W> {
    /// Starts an MCAP file on `writer`: the header, the scenario file as an attachment named
    /// `scenario_name` (its file name, e.g. `step.toml`) holding `scenario_text`, and the
    /// metadata record `"hilbench"` with `metadata` (e.g. `seed`, `version`; keys must differ).
    /// The messages are protobuf ([`RecordFormat::Protobuf`]).
    pub fn new(
        writer: W,
        scenario_name: &str,
        scenario_text: &str,
        metadata: &[(&str, &str)],
    ) -> Result<Self, RecordError> {
        Self::new_with_format(
            writer,
            RecordFormat::Protobuf,
            scenario_name,
            scenario_text,
            metadata,
        )
    }

    /// [`McapSink::new`] with the messages in `format`.
    pub fn new_with_format(
        mut writer: W,
        format: RecordFormat,
        scenario_name: &str,
        scenario_text: &str,
        metadata: &[(&str, &str)],
    ) -> Result<Self, RecordError> {
        let mut pairs = BTreeMap::new();
        for (k, v) in metadata {
            if pairs.insert((*k).to_string(), (*v).to_string()).is_some() {
                return Err(format_error(format!("metadata key {k:?} given twice")));
            }
        }
        // Offsets in the file count from where `writer` is now (0 for a new file).
        let start = writer.stream_position()?;
        let mut w = McapWriter::new(writer, start, "", LIBRARY)?;
        w.attachment(
            0,
            0,
            scenario_name,
            SCENARIO_MEDIA_TYPE,
            scenario_text.as_bytes(),
        )?;
        let pairs: Vec<(&str, &str)> = pairs.iter().map(|(k, v)| (&**k, &**v)).collect();
        w.metadata(METADATA_NAME, &pairs)?;
        let mut json_schema = |name: &str, value: Value| -> Result<u16, RecordError> {
            let bytes = serde_json::to_vec(&value).map_err(|e| format_error(e.to_string()))?;
            w.add_schema(name, JSON_SCHEMA, &bytes)
        };
        let (can_schema, event_schema) = match format {
            RecordFormat::Json => (
                json_schema(CAN_SCHEMA_NAME, can_schema())?,
                json_schema(EVENT_SCHEMA_NAME, event_schema())?,
            ),
            RecordFormat::Protobuf => (
                w.add_schema(CAN_SCHEMA_NAME, PROTOBUF, &proto::can_descriptor())?,
                w.add_schema(EVENT_SCHEMA_NAME, PROTOBUF, &proto::event_descriptor())?,
            ),
        };
        let result_schema = {
            let bytes =
                serde_json::to_vec(&result_schema()).map_err(|e| format_error(e.to_string()))?;
            w.add_schema(RESULT_SCHEMA_NAME, JSON_SCHEMA, &bytes)?
        };
        Ok(McapSink {
            writer: Some(w),
            format,
            inner: None,
            can_schema,
            event_schema,
            result_schema,
            values: Vec::new(),
            values_hint: 0,
            segments: HashMap::new(),
            used_segments: HashSet::new(),
            begun: HashSet::new(),
            trial: None,
            run_result: None,
            buf: Vec::with_capacity(256),
        })
    }

    /// Finishes the file (if not yet finished) and returns the underlying writer.
    pub fn into_inner(mut self) -> Result<W, RecordError> {
        self.finish()?;
        self.inner
            .take()
            .ok_or_else(|| format_error("the writer was lost when finishing failed"))
    }

    fn open_writer(writer: &mut Option<McapWriter<W>>) -> Result<&mut McapWriter<W>, RecordError> {
        writer
            .as_mut()
            .ok_or_else(|| format_error("the recording is already finished"))
    }
}

/// The channel in `slot`, added on first use; a per-trial channel (`trial` given) carries the
/// metadata `case` and `trial`.
fn channel<W: Write>(
    w: &mut McapWriter<W>,
    slot: &mut Option<Chan>,
    schema_id: u16,
    topic: impl FnOnce() -> String,
    message_encoding: &str,
    trial: Option<(&str, u32)>,
) -> Result<Chan, RecordError> {
    if let Some(c) = slot {
        return Ok(*c);
    }
    // The topic is built only here, once per channel, not at every message.
    let topic = topic();
    let id = match trial {
        Some((case, trial)) => {
            let k = trial.to_string();
            let meta = [("case", case), ("trial", k.as_str())];
            w.add_channel(schema_id, &topic, message_encoding, &meta)?
        }
        None => w.add_channel(schema_id, &topic, message_encoding, &[])?,
    };
    let c = Chan { id, seq: 0 };
    *slot = Some(c);
    Ok(c)
}

/// Writes `data` on `chan` at `t` and advances its sequence number.
fn put<W: Write>(
    w: &mut McapWriter<W>,
    chan: &mut Chan,
    t: SimTime,
    data: &[u8],
) -> Result<(), RecordError> {
    w.message(chan.id, chan.seq, t.as_nanos(), data)?;
    chan.seq = chan.seq.wrapping_add(1);
    Ok(())
}

fn no_trial(what: &str) -> RecordError {
    format_error(format!("{what} before any trial began"))
}

/// A result must be a JSON object.
fn check_result(json: &str) -> Result<(), RecordError> {
    match serde_json::from_str::<Value>(json) {
        Ok(Value::Object(_)) => Ok(()),
        Ok(_) => Err(format_error("a result must be a JSON object")),
        Err(e) => Err(format_error(format!("a result is not JSON: {e}"))),
    }
}

/// Checks a new values channel's name and value names.
fn check_values_channel(channel: &str, names: &[&str]) -> Result<(), RecordError> {
    if channel.is_empty() || sanitize(channel) != channel {
        return Err(format_error(format!(
            "values channel name {channel:?} must be non-empty and in [A-Za-z0-9_.=-]"
        )));
    }
    if RESERVED_CHANNELS.contains(&channel) {
        return Err(format_error(format!(
            "values channel name {channel:?} is taken by another topic"
        )));
    }
    let mut seen = HashSet::new();
    for name in names {
        if *name == "t_ns" {
            return Err(format_error(format!(
                "values channel {channel:?}: the name \"t_ns\" is reserved for the time"
            )));
        }
        if !seen.insert(*name) {
            return Err(format_error(format!(
                "values channel {channel:?}: the name {name:?} is given twice"
            )));
        }
    }
    Ok(())
}

fn same_names(fixed: &[String], names: &[&str]) -> bool {
    fixed.len() == names.len() && fixed.iter().zip(names).all(|(a, b)| a == b)
}

impl<W: Write + Seek> RecordSink for McapSink<W> {
    fn begin_trial(&mut self, case: &str, trial: u32) -> Result<(), RecordError> {
        Self::open_writer(&mut self.writer)?;
        if !self.begun.insert((case.to_string(), trial)) {
            return Err(format_error(format!(
                "trial {trial} of case {case:?} was already recorded"
            )));
        }
        let segment = match self.segments.get(case) {
            Some(s) => s.clone(),
            None => {
                let base = sanitize(case);
                let mut segment = base.clone();
                let mut n = 2u32;
                while self.used_segments.contains(&segment) {
                    segment = format!("{base}_{n}");
                    n += 1;
                }
                self.used_segments.insert(segment.clone());
                self.segments.insert(case.to_string(), segment.clone());
                segment
            }
        };
        self.trial = Some(Trial {
            case: case.to_string(),
            trial,
            prefix: format!("/{segment}/trial{trial}"),
            can: None,
            events: None,
            result: None,
            values: Vec::new(),
        });
        Ok(())
    }

    fn frame(&mut self, t: SimTime, sender: &str, frame: &CanFrame) -> Result<(), RecordError> {
        let w = Self::open_writer(&mut self.writer)?;
        let trial = self.trial.as_mut().ok_or_else(|| no_trial("a frame"))?;
        let mut chan = channel(
            w,
            &mut trial.can,
            self.can_schema,
            || format!("{}/can", trial.prefix),
            self.format.message_encoding(),
            Some((trial.case.as_str(), trial.trial)),
        )?;
        self.buf.clear();
        match self.format {
            RecordFormat::Protobuf => proto::encode_can(
                &mut self.buf,
                t.as_nanos(),
                frame.raw_id(),
                frame.is_extended(),
                frame.is_remote_frame(),
                // At most 8 (a CanFrame's dlc).
                frame.dlc() as u32,
                Frame::data(frame),
                sender,
            ),
            RecordFormat::Json => serde_json::to_writer(
                &mut self.buf,
                &CanMessage {
                    t_ns: t.as_nanos(),
                    id: frame.raw_id(),
                    extended: frame.is_extended(),
                    remote: frame.is_remote_frame(),
                    dlc: frame.dlc(),
                    data: Frame::data(frame),
                    sender,
                },
            )
            .map_err(|e| format_error(e.to_string()))?,
        }
        put(w, &mut chan, t, &self.buf)?;
        trial.can = Some(chan);
        Ok(())
    }

    fn values(
        &mut self,
        t: SimTime,
        channel_name: &str,
        names: &[&str],
        values: &[f64],
    ) -> Result<(), RecordError> {
        let w = Self::open_writer(&mut self.writer)?;
        let trial = self
            .trial
            .as_mut()
            .ok_or_else(|| no_trial("a values record"))?;
        if names.len() != values.len() {
            return Err(format_error(format!(
                "values channel {channel_name:?}: {} names but {} values",
                names.len(),
                values.len()
            )));
        }
        let hint = self.values_hint;
        let found = match self.values.get(hint) {
            Some(d) if d.name == channel_name => Some(hint),
            _ => self.values.iter().position(|d| d.name == channel_name),
        };
        let (index, def) = match found.map(|i| (i, &self.values[i])) {
            Some((index, def)) => {
                if !same_names(&def.names, names) {
                    return Err(format_error(format!(
                        "values channel {channel_name:?}: names {names:?} differ from the first \
                         call's {:?}",
                        def.names
                    )));
                }
                (index, def)
            }
            None => {
                check_values_channel(channel_name, names)?;
                let (schema_id, encoder) = match self.format {
                    RecordFormat::Json => {
                        let schema = serde_json::to_vec(&values_schema(channel_name, names))
                            .map_err(|e| format_error(e.to_string()))?;
                        let schema_id = w.add_schema(
                            &format!("hilbench.values.{channel_name}"),
                            JSON_SCHEMA,
                            &schema,
                        )?;
                        let mut keys = Vec::with_capacity(names.len());
                        for name in names {
                            let mut key = b",".to_vec();
                            serde_json::to_writer(&mut key, name)
                                .map_err(|e| format_error(e.to_string()))?;
                            key.push(b':');
                            keys.push(key);
                        }
                        (schema_id, ValuesEncoder::Json(keys))
                    }
                    RecordFormat::Protobuf => {
                        let schema_id = w.add_schema(
                            &proto::values_message_name(channel_name),
                            PROTOBUF,
                            &proto::values_descriptor(channel_name, names),
                        )?;
                        let keys = proto::ValuesKeys::new(names.len());
                        (schema_id, ValuesEncoder::Protobuf(keys))
                    }
                };
                self.values.push(ValuesDef {
                    name: channel_name.to_string(),
                    schema_id,
                    names: names.iter().map(|n| (*n).to_string()).collect(),
                    encoder,
                });
                let index = self.values.len() - 1;
                (index, &self.values[index])
            }
        };
        self.values_hint = if index + 1 == self.values.len() {
            0
        } else {
            index + 1
        };
        if trial.values.len() <= index {
            trial.values.resize(index + 1, None);
        }
        let slot = &mut trial.values[index];
        let mut chan = channel(
            w,
            slot,
            def.schema_id,
            || format!("{}/{channel_name}", trial.prefix),
            self.format.message_encoding(),
            Some((trial.case.as_str(), trial.trial)),
        )?;
        self.buf.clear();
        match &def.encoder {
            ValuesEncoder::Protobuf(keys) => keys.encode(&mut self.buf, t.as_nanos(), values),
            ValuesEncoder::Json(keys) => {
                self.buf.extend_from_slice(b"{\"t_ns\":");
                self.buf
                    .extend_from_slice(t.as_nanos().to_string().as_bytes());
                for (key, v) in keys.iter().zip(values) {
                    self.buf.extend_from_slice(key);
                    if v.is_finite() {
                        serde_json::to_writer(&mut self.buf, v)
                            .map_err(|e| format_error(e.to_string()))?;
                    } else {
                        self.buf.extend_from_slice(b"null");
                    }
                }
                self.buf.push(b'}');
            }
        }
        put(w, &mut chan, t, &self.buf)?;
        *slot = Some(chan);
        Ok(())
    }

    fn event(&mut self, t: SimTime, kind: &str, detail: &str) -> Result<(), RecordError> {
        let w = Self::open_writer(&mut self.writer)?;
        let trial = self.trial.as_mut().ok_or_else(|| no_trial("an event"))?;
        let mut chan = channel(
            w,
            &mut trial.events,
            self.event_schema,
            || format!("{}/events", trial.prefix),
            self.format.message_encoding(),
            Some((trial.case.as_str(), trial.trial)),
        )?;
        self.buf.clear();
        match self.format {
            RecordFormat::Protobuf => {
                proto::encode_event(&mut self.buf, t.as_nanos(), kind, detail)
            }
            RecordFormat::Json => serde_json::to_writer(
                &mut self.buf,
                &EventMessage {
                    t_ns: t.as_nanos(),
                    kind,
                    detail,
                },
            )
            .map_err(|e| format_error(e.to_string()))?,
        }
        put(w, &mut chan, t, &self.buf)?;
        trial.events = Some(chan);
        Ok(())
    }

    /// On the trial's `<prefix>/result` channel; a second result for one trial is refused.
    fn trial_result(&mut self, t: SimTime, json: &str) -> Result<(), RecordError> {
        let w = Self::open_writer(&mut self.writer)?;
        check_result(json)?;
        let trial = self
            .trial
            .as_mut()
            .ok_or_else(|| no_trial("a trial result"))?;
        if trial.result.is_some() {
            return Err(format_error(format!(
                "{}: a second trial result (one per trial)",
                trial.prefix
            )));
        }
        let mut chan = channel(
            w,
            &mut trial.result,
            self.result_schema,
            || format!("{}/result", trial.prefix),
            JSON,
            Some((trial.case.as_str(), trial.trial)),
        )?;
        put(w, &mut chan, t, json.as_bytes())?;
        trial.result = Some(chan);
        Ok(())
    }

    /// On [`RUN_RESULT_TOPIC`], at time zero.
    fn run_result(&mut self, json: &str) -> Result<(), RecordError> {
        let w = Self::open_writer(&mut self.writer)?;
        check_result(json)?;
        let mut chan = channel(
            w,
            &mut self.run_result,
            self.result_schema,
            || RUN_RESULT_TOPIC.to_string(),
            JSON,
            None,
        )?;
        put(w, &mut chan, SimTime::ZERO, json.as_bytes())?;
        self.run_result = Some(chan);
        Ok(())
    }

    /// Writes the summary and footer and flushes the writer. A second call does nothing.
    fn finish(&mut self) -> Result<(), RecordError> {
        let Some(mut w) = self.writer.take() else {
            return Ok(());
        };
        // The writer flushes after the footer.
        let finished = w.finish();
        self.inner = Some(w.into_inner());
        finished
    }
}

impl<W: Write + Seek> Drop for McapSink<W> {
    /// Finishes the file if [`RecordSink::finish`] was not called, ignoring errors.
    fn drop(&mut self) {
        let _ = self.finish();
    }
}

#[cfg(test)]
mod indexed_tests;
#[cfg(test)]
mod tests;
