//! Replaying a recorded run against a controller: does it still send what it sent?
//!
//! [`read_recording`] reads an MCAP file written by [`McapSink`](crate::record::McapSink): the
//! attached scenario, the `hilbench` metadata, and per trial (channel metadata `case` and
//! `trial`) every CAN frame that completed on the bus, with its sender, plus the trial's end.
//! Its messages may be protobuf or JSON (each channel says which: recordings made before
//! protobuf, or with `--record-format json`, are JSON).
//!
//! [`replay_trial`] feeds the recorded rig traffic (every frame not sent by `DUT`) to a
//! controller on the wake-up schedule the run used, exactly as [`run_trial`](crate::trial::run_trial)
//! does: at each wake-up the controller gets every rig frame whose completion time is at or
//! before the wake time and after the previous wake-up's, in completion order. The plant is not
//! simulated: the sensor stream is the recorded one, so the replay answers "given the same
//! inputs, does the controller produce the same commands?", not "would the closed loop behave the
//! same?".
//!
//! The k-th frame the controller sends with a given id is compared with the k-th frame of that
//! id the recording has from `DUT`. Both are decoded with the DBC and compared signal by signal.
//! A difference beyond the tolerance (by default half the signal's scaling factor, i.e. any
//! different raw value) is a divergence; the report keeps the earliest (by the recorded frame's
//! time), the largest difference per signal, and the counts of recorded frames the controller
//! did not reproduce (`missing`) and of frames it sent beyond the recorded ones (`extra`).
//!
//! The recording ends at the trial's end, so the frames the controller sent in the last moments
//! may have been still on the wire (or waiting for it) then: such a frame is counted as
//! `in_flight`, not `extra`, when it could not have completed by the end even in the worst case
//! (every later recorded frame won arbitration over it, and one more maximal frame was on the wire
//! at the end).

use crate::binding::DUT_HEARTBEAT_SIGNALS;
use crate::bus::bits::{bits_to_time, max_bits_bound};
use crate::bus::{frame_duration, INTERFRAME_BITS};
use crate::loop_period::LoopPeriod;
use crate::record::mcap::{CAN_SCHEMA_NAME, EVENT_SCHEMA_NAME, METADATA_NAME, RESULT_SCHEMA_NAME};
use ::mcap::records::Record;
use hilbench_core::dbc::Dbc;
use hilbench_core::result::EndReason;
use hilbench_core::{
    CanFrame, Controller, ControllerError, Frame, Id, Outbox, SimTime, TimedFrame,
};
use serde::Deserialize;
use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::path::{Path, PathBuf};

/// The node that sent a recorded frame.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Sender {
    /// The rig's sensors.
    Plant,
    /// The test supervisor (the reference, its heartbeat).
    Harness,
    /// The controller under test.
    Dut,
    /// Any other node name (delivered to the controller like the rig's frames).
    Other(String),
}

impl Sender {
    /// The sender named as the recording spells it (`PLANT`, `HARNESS`, `DUT`).
    pub fn from_name(name: &str) -> Sender {
        match name {
            "PLANT" => Sender::Plant,
            "HARNESS" => Sender::Harness,
            "DUT" => Sender::Dut,
            other => Sender::Other(other.to_string()),
        }
    }

    /// The name as the recording spells it.
    pub fn name(&self) -> &str {
        match self {
            Sender::Plant => "PLANT",
            Sender::Harness => "HARNESS",
            Sender::Dut => "DUT",
            Sender::Other(s) => s,
        }
    }
}

impl fmt::Display for Sender {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A recorded frame: when it completed on the bus, who sent it, the frame.
pub type RecordedFrame = (SimTime, Sender, CanFrame);

/// The scenario attached to a recording.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AttachedScenario {
    /// The attachment's name (the scenario's file name, e.g. `step.toml`).
    pub name: String,
    /// The scenario file's text.
    pub text: String,
}

/// One recorded trial.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedTrial {
    /// The case label (channel metadata `case`), e.g. `Kp=2 Ki=0.5`.
    pub case: String,
    /// The trial index (channel metadata `trial`).
    pub trial: u32,
    /// Every frame that completed on the bus, in completion order.
    pub frames: Vec<RecordedFrame>,
    /// The trial's seed, from its recorded result (`None` without one).
    pub seed: Option<u64>,
    /// Why the trial ended, from its recorded result (`None` without one).
    pub end_reason: Option<EndReason>,
    /// When the recording of the trial ends: for a trial that ran its full length, the time of
    /// its result (its duration); otherwise the last recorded frame or event.
    pub end: SimTime,
}

/// A recorded run.
#[derive(Clone, Debug, PartialEq)]
pub struct Recording {
    /// The file it was read from.
    pub path: PathBuf,
    /// The attached scenario (the first attachment, `None` if the file has none).
    pub scenario: Option<AttachedScenario>,
    /// The `hilbench` metadata record's pairs (e.g. `seed`, `scenario_file`); empty without one.
    pub metadata: BTreeMap<String, String>,
    /// The trials, in the order their first channel appears in the file.
    pub trials: Vec<RecordedTrial>,
}

impl Recording {
    /// The case labels, in order of first appearance.
    pub fn cases(&self) -> Vec<&str> {
        let mut cases: Vec<&str> = Vec::new();
        for t in &self.trials {
            if !cases.contains(&t.case.as_str()) {
                cases.push(&t.case);
            }
        }
        cases
    }

    /// The trials of case `case` (every case if `None`) with index `trial` (every trial if
    /// `None`), in recording order; an error listing what the recording has when none match.
    pub fn select(
        &self,
        case: Option<&str>,
        trial: Option<u32>,
    ) -> Result<Vec<&RecordedTrial>, ReplayError> {
        let picked: Vec<&RecordedTrial> = self
            .trials
            .iter()
            .filter(|t| case.is_none_or(|c| t.case == c) && trial.is_none_or(|k| t.trial == k))
            .collect();
        if picked.is_empty() {
            return Err(ReplayError::NotFound {
                path: self.path.clone(),
                case: case.map(str::to_string),
                trial,
                available: self.available(),
            });
        }
        Ok(picked)
    }

    /// What the recording has, for messages: `"Kp=2 Ki=0.5" (trials 0, 1), "Kp=4" (trial 0)`.
    pub fn available(&self) -> String {
        self.cases()
            .iter()
            .map(|c| {
                let trials: Vec<String> = self
                    .trials
                    .iter()
                    .filter(|t| t.case == *c)
                    .map(|t| t.trial.to_string())
                    .collect();
                let word = if trials.len() == 1 { "trial" } else { "trials" };
                format!("\"{c}\" ({word} {})", trials.join(", "))
            })
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Why a recording cannot be read or replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The file cannot be read.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The file is not an MCAP file (no MCAP magic at its start).
    #[error("{}: not an MCAP file (no MCAP magic at its start)", path.display())]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
    /// The file is MCAP but corrupt or truncated, or a hilbench record in it is malformed.
    #[error("{}: malformed recording: {detail}", path.display())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong, and where.
        detail: String,
    },
    /// The file is MCAP but has no per-trial hilbench channels.
    #[error(
        "{}: no hilbench channels (no channel with `case` and `trial` metadata): not a \
         `hilbench run --record` file",
        path.display()
    )]
    NoChannels {
        /// The file.
        path: PathBuf,
    },
    /// The case or trial asked for is not in the recording.
    #[error(
        "{}: no {} in the recording; it has {available}",
        path.display(),
        describe(case.as_deref(), *trial)
    )]
    NotFound {
        /// The file.
        path: PathBuf,
        /// The case asked for.
        case: Option<String>,
        /// The trial asked for.
        trial: Option<u32>,
        /// What the recording has (see [`Recording::available`]).
        available: String,
    },
    /// A recorded frame of the controller cannot be decoded with the DBC.
    #[error(
        "t = {t}: the recorded DUT frame with id {id} cannot be decoded with the DBC: {reason}"
    )]
    Decode {
        /// When the frame completed.
        t: SimTime,
        /// Its id, as `0x020` (standard) or `0x12345678 (extended)`.
        id: String,
        /// Why (no such message, wrong length, remote frame).
        reason: String,
    },
    /// The controller failed at a wake-up.
    #[error("t = {t}: the controller failed: {source}")]
    Controller {
        /// The wake-up.
        t: SimTime,
        /// Why.
        #[source]
        source: ControllerError,
    },
}

fn describe(case: Option<&str>, trial: Option<u32>) -> String {
    match (case, trial) {
        (Some(c), Some(k)) => format!("trial {k} of case \"{c}\""),
        (Some(c), None) => format!("case \"{c}\""),
        (None, Some(k)) => format!("trial {k}"),
        (None, None) => "trial".to_string(),
    }
}

/// A `can` message as [`McapSink`](crate::record::McapSink) writes it.
#[derive(Deserialize)]
struct CanMessage {
    t_ns: u64,
    id: u32,
    extended: bool,
    remote: bool,
    dlc: usize,
    data: Vec<u8>,
    sender: String,
}

/// What a trial's result message carries that the replay uses.
#[derive(Deserialize)]
struct TrialResultHead {
    #[serde(default, with = "hilbench_core::result::seed_string::option")]
    seed: Option<u64>,
    end: Option<EndReason>,
}

impl CanMessage {
    /// A `hilbench.CanFrame` protobuf message.
    fn from_protobuf(data: &[u8]) -> Result<CanMessage, String> {
        use prost::Message;
        let m = crate::record::proto::CanFrameMessage::decode(data)
            .map_err(|e| format!("not a protobuf hilbench.CanFrame: {e}"))?;
        Ok(CanMessage {
            t_ns: m.t_ns,
            id: m.id,
            extended: m.extended,
            remote: m.remote,
            dlc: usize::try_from(m.dlc).map_err(|_| format!("dlc {}", m.dlc))?,
            data: m.data,
            sender: m.sender,
        })
    }

    fn frame(&self) -> Result<CanFrame, String> {
        let id =
            hilbench_core::can::id_from_raw(self.id, self.extended).map_err(|e| e.to_string())?;
        if self.remote {
            CanFrame::new_remote(id, self.dlc).ok_or_else(|| format!("dlc {} > 8", self.dlc))
        } else if self.data.len() != self.dlc {
            Err(format!(
                "dlc {} but {} data bytes",
                self.dlc,
                self.data.len()
            ))
        } else {
            CanFrame::new(id, &self.data).ok_or_else(|| format!("{} data bytes > 8", self.dlc))
        }
    }
}

/// A trial being read: its frames with their sequence numbers, its result, its last event.
#[derive(Default)]
struct TrialAcc {
    frames: Vec<(u32, RecordedFrame)>,
    result: Option<(SimTime, TrialResultHead)>,
    last_event: Option<SimTime>,
    /// Whether the trial has its CAN channel (a recording without it has lost its frames).
    has_can: bool,
}

/// What a channel is, for the reader.
#[derive(Clone, Copy)]
enum Kind {
    /// `true`: protobuf messages (otherwise JSON).
    Can(bool),
    Result,
    Event,
    Other,
}

/// Reads a recording written by `hilbench run --record`; see the [module documentation](self).
pub fn read_recording(path: &Path) -> Result<Recording, ReplayError> {
    let bytes = hilbench_core::files::read_limited(path, hilbench_core::files::MAX_INPUT_BYTES)
        .map_err(|source| ReplayError::Read {
            path: path.to_path_buf(),
            source,
        })?;
    parse_recording(&bytes, path)
}

/// The most a recording's chunks may decompress to, in all: 4 GiB, 16 times the largest input
/// file read ([`hilbench_core::files::MAX_INPUT_BYTES`]); hilbench's own chunks compress
/// about 5:1.
pub const MAX_DECOMPRESSED_BYTES: u64 = 16 * hilbench_core::files::MAX_INPUT_BYTES;

/// Every chunk's header checked before anything is decompressed: the `mcap` crate sizes its
/// buffer from the header's `uncompressed_size`, so one flipped byte there asked for 3.4e18
/// bytes and aborted the process (issue 14). A chunk must name a compression this build reads
/// ("" or "zstd"), an uncompressed chunk must be as long as it says, and the chunks together
/// may decompress to at most [`MAX_DECOMPRESSED_BYTES`].
pub(crate) fn check_chunks(bytes: &[u8]) -> Result<(), String> {
    let mut total = 0u64;
    for (i, record) in BoundedRecords::chunks(bytes).enumerate() {
        let record = record.map_err(|e| format!("corrupt or truncated MCAP: {e}"))?;
        let ::mcap::records::Record::Chunk { header, data } = record else {
            continue;
        };
        let size = header.uncompressed_size;
        match header.compression.as_str() {
            "zstd" => {}
            "" if size == data.len() as u64 => {}
            "" => {
                return Err(format!(
                    "record {i}: an uncompressed chunk of {} bytes claims {size}",
                    data.len()
                ))
            }
            other => {
                return Err(format!(
                    "record {i}: chunk compression `{other}` (this build reads zstd and none)"
                ))
            }
        }
        total = total.saturating_add(size);
        if total > MAX_DECOMPRESSED_BYTES {
            return Err(format!(
                "record {i}: the chunks decompress to more than {MAX_DECOMPRESSED_BYTES} bytes \
                 (this one claims {size}): corrupt, or not a hilbench recording"
            ));
        }
    }
    Ok(())
}

/// The longest record a recording may hold, in or out of a chunk: hilbench's are a few hundred
/// bytes (the attached scenario a few kB).
pub const MAX_RECORD_BYTES: usize = 64 << 20;

/// A recording's records, chunks unpacked, as the `mcap` crate's `ChunkFlattener` reads them
/// but bounded: every record's length is checked against [`MAX_RECORD_BYTES`] before a buffer
/// is sized for it (a corrupted length inside a chunk made `ChunkFlattener` ask for 6.9e18
/// bytes), and each chunk's CRC is checked. After an error it yields nothing more (the crate's
/// reader may repeat its error forever).
pub(crate) struct BoundedRecords<'a> {
    buf: &'a [u8],
    reader: ::mcap::sans_io::LinearReader,
    failed: bool,
}

impl<'a> BoundedRecords<'a> {
    pub(crate) fn new(buf: &'a [u8]) -> Self {
        Self::with_options(
            buf,
            ::mcap::sans_io::LinearReaderOptions::default().with_validate_chunk_crcs(true),
        )
    }

    /// The records with each chunk as it is, not decompressed.
    pub(crate) fn chunks(buf: &'a [u8]) -> Self {
        Self::with_options(
            buf,
            ::mcap::sans_io::LinearReaderOptions::default().with_emit_chunks(true),
        )
    }

    fn with_options(buf: &'a [u8], options: ::mcap::sans_io::LinearReaderOptions) -> Self {
        BoundedRecords {
            buf,
            reader: ::mcap::sans_io::LinearReader::new_with_options(
                options.with_record_length_limit(MAX_RECORD_BYTES),
            ),
            failed: false,
        }
    }
}

/// An attachment record's body too short for its own header and CRC, which `mcap::parse_record`
/// slices without checking (a panic: `body.len() - 4` past the header).
fn check_attachment(opcode: u8, body: &[u8]) -> Result<(), ::mcap::McapError> {
    if opcode != ::mcap::records::op::ATTACHMENT {
        return Ok(());
    }
    let short = || ::mcap::McapError::BadAttachmentLength {
        header: 0,
        available: body.len() as u64,
    };
    let u32_at = |at: usize| -> Option<usize> {
        let b = body.get(at..at.checked_add(4)?)?;
        usize::try_from(u32::from_le_bytes(b.try_into().ok()?)).ok()
    };
    // log_time, create_time (u64 each), name and media_type (u32 length + bytes), data_len
    // (u64), the data, the CRC (u32).
    let name_end = u32_at(16)
        .and_then(|n| n.checked_add(20))
        .ok_or_else(short)?;
    let media_end = u32_at(name_end)
        .and_then(|n| n.checked_add(name_end + 4))
        .ok_or_else(short)?;
    let header_len = media_end.checked_add(8).ok_or_else(short)?;
    if body.len() < header_len.saturating_add(4) {
        return Err(short());
    }
    Ok(())
}

impl Iterator for BoundedRecords<'_> {
    type Item = Result<Record<'static>, ::mcap::McapError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        while let Some(event) = self.reader.next_event() {
            let out = match event {
                Ok(::mcap::sans_io::LinearReadEvent::ReadRequest(need)) => {
                    let len = need.min(self.buf.len());
                    self.reader.insert(len).copy_from_slice(&self.buf[..len]);
                    self.reader.notify_read(len);
                    self.buf = &self.buf[len..];
                    continue;
                }
                Ok(::mcap::sans_io::LinearReadEvent::Record { data, opcode }) => {
                    check_attachment(opcode, data)
                        .and_then(|()| ::mcap::parse_record(opcode, data).map(Record::into_owned))
                }
                Err(e) => Err(e),
            };
            self.failed = out.is_err();
            return Some(out);
        }
        None
    }
}

/// [`read_recording`] on the file's bytes; `path` names it in the result and in errors.
pub fn parse_recording(bytes: &[u8], path: &Path) -> Result<Recording, ReplayError> {
    let malformed = |detail: String| ReplayError::Malformed {
        path: path.to_path_buf(),
        detail,
    };
    if !bytes.starts_with(::mcap::MAGIC) {
        return Err(ReplayError::NotMcap {
            path: path.to_path_buf(),
        });
    }
    check_chunks(bytes).map_err(malformed)?;
    let reader = BoundedRecords::new(bytes);
    let mut schemas: HashMap<u16, String> = HashMap::new();
    // Channel id → (kind, index into `order`).
    let mut channels: HashMap<u16, (Kind, Option<usize>)> = HashMap::new();
    let mut order: Vec<(String, u32)> = Vec::new();
    let mut index: HashMap<(String, u32), usize> = HashMap::new();
    let mut accs: Vec<TrialAcc> = Vec::new();
    let mut scenario = None;
    let mut metadata = BTreeMap::new();
    for record in reader {
        let record = record.map_err(|e| malformed(format!("corrupt or truncated MCAP: {e}")))?;
        match record {
            Record::Schema { header, .. } => {
                schemas.insert(header.id, header.name);
            }
            Record::Channel(c) => {
                if channels.contains_key(&c.id) {
                    continue; // the summary section repeats the channels
                }
                let schema = schemas.get(&c.schema_id).map(String::as_str);
                let kind = match schema {
                    Some(CAN_SCHEMA_NAME) => match c.message_encoding.as_str() {
                        "protobuf" => Kind::Can(true),
                        "json" => Kind::Can(false),
                        other => {
                            return Err(malformed(format!(
                                "channel `{}`: message encoding `{other}` (this build reads \
                                 protobuf and json)",
                                c.topic
                            )))
                        }
                    },
                    Some(RESULT_SCHEMA_NAME) => Kind::Result,
                    Some(EVENT_SCHEMA_NAME) => Kind::Event,
                    _ => Kind::Other,
                };
                let trial = match (c.metadata.get("case"), c.metadata.get("trial")) {
                    (Some(case), Some(trial)) => {
                        let trial: u32 = trial.parse().map_err(|_| {
                            malformed(format!(
                                "channel `{}`: metadata trial = {trial:?} is not a trial index",
                                c.topic
                            ))
                        })?;
                        let key = (case.clone(), trial);
                        let i = *index.entry(key.clone()).or_insert_with(|| {
                            order.push(key);
                            accs.push(TrialAcc::default());
                            accs.len() - 1
                        });
                        Some(i)
                    }
                    _ => None,
                };
                if let (Kind::Can(_), Some(i)) = (kind, trial) {
                    accs[i].has_can = true;
                }
                channels.insert(c.id, (kind, trial));
            }
            Record::Message { header, data } => {
                let Some(&(kind, Some(i))) = channels.get(&header.channel_id) else {
                    continue;
                };
                let t = SimTime::from_nanos(header.log_time);
                let (case, trial) = &order[i];
                let here = || format!("case \"{case}\" trial {trial}, t = {t}");
                match kind {
                    Kind::Can(protobuf) => {
                        let m = if protobuf {
                            CanMessage::from_protobuf(&data)
                        } else {
                            serde_json::from_slice(&data).map_err(|e| e.to_string())
                        }
                        .map_err(|e| malformed(format!("{}: CAN message: {e}", here())))?;
                        let frame = m
                            .frame()
                            .map_err(|e| malformed(format!("{}: CAN message: {e}", here())))?;
                        let rec = (
                            SimTime::from_nanos(m.t_ns),
                            Sender::from_name(&m.sender),
                            frame,
                        );
                        accs[i].frames.push((header.sequence, rec));
                    }
                    Kind::Result => {
                        let head: TrialResultHead = serde_json::from_slice(&data)
                            .map_err(|e| malformed(format!("{}: trial result: {e}", here())))?;
                        accs[i].result.get_or_insert((t, head));
                    }
                    Kind::Event => {
                        let last = accs[i].last_event.get_or_insert(t);
                        *last = (*last).max(t);
                    }
                    Kind::Other => {}
                }
            }
            // The first attachment is the scenario.
            Record::Attachment { header, data, .. } if scenario.is_none() => {
                let text = String::from_utf8(data.into_owned()).map_err(|_| {
                    malformed(format!("attachment `{}` is not UTF-8 text", header.name))
                })?;
                scenario = Some(AttachedScenario {
                    name: header.name,
                    text,
                });
            }
            Record::Metadata(m) if m.name == METADATA_NAME => metadata = m.metadata,
            _ => {}
        }
    }
    if order.is_empty() {
        return Err(ReplayError::NoChannels {
            path: path.to_path_buf(),
        });
    }
    // Without its frames a trial would replay as "every command extra", a divergence (exit 3)
    // that is really a damaged file (issue 14).
    if let Some(((case, trial), _)) = order.iter().zip(&accs).find(|(_, a)| !a.has_can) {
        return Err(malformed(format!(
            "case \"{case}\" trial {trial} has no CAN channel (schema `{CAN_SCHEMA_NAME}`): the \
             recording has lost its frames, so there is nothing to replay"
        )));
    }
    let trials = order
        .into_iter()
        .zip(accs)
        .map(|((case, trial), mut acc)| {
            // Sequence numbers count the channel's messages in the order they were written,
            // which is the order the frames completed.
            acc.frames.sort_by_key(|(seq, _)| *seq);
            let frames: Vec<RecordedFrame> = acc.frames.into_iter().map(|(_, f)| f).collect();
            let (seed, end_reason, result_t) = match acc.result {
                Some((t, head)) => (head.seed, head.end, Some(t)),
                None => (None, None, None),
            };
            let end = match (&end_reason, result_t) {
                (Some(EndReason::Finished), Some(t)) => t,
                _ => {
                    let last_frame = frames.iter().map(|f| f.0).max();
                    last_frame.max(acc.last_event).unwrap_or(SimTime::ZERO)
                }
            };
            RecordedTrial {
                case,
                trial,
                frames,
                seed,
                end_reason,
                end,
            }
        })
        .collect();
    Ok(Recording {
        path: path.to_path_buf(),
        scenario,
        metadata,
        trials,
    })
}

/// Where the replayed controller first departed from the recording.
#[derive(Clone, Debug, PartialEq)]
pub struct Divergence {
    /// The recorded frame's time (when it completed on the bus).
    pub t: SimTime,
    /// Its DBC message.
    pub message: String,
    /// The signal that differs (the first in DBC order at that frame).
    pub signal: String,
    /// The recorded value.
    pub recorded: f64,
    /// The replayed value; NaN when the replayed frame does not decode with the DBC (wrong
    /// length, a remote frame).
    pub replayed: f64,
}

/// Frames compared for one DUT message.
#[derive(Clone, Debug, PartialEq)]
pub struct Compared {
    /// DBC message name (`0x123` for an id the DBC does not know).
    pub message: String,
    /// Pairs compared (recorded k-th against replayed k-th).
    pub frames: usize,
    /// The message is the controller's heartbeat (all its signals are heartbeat counters), not a
    /// command to the plant.
    pub heartbeat: bool,
}

/// What a replay found.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayReport {
    /// Per DUT message (DBC order; ids the DBC does not know after), the pairs compared.
    pub compared: Vec<Compared>,
    /// The earliest divergence beyond the tolerance, by recorded time.
    pub first_divergence: Option<Divergence>,
    /// Per compared signal, `Message.signal`, the largest |replayed − recorded| (infinite when a
    /// replayed frame did not decode).
    pub max_abs_diff: Vec<(String, f64)>,
    /// Recorded DUT frames the controller did not reproduce (it sent fewer of that id).
    pub missing: usize,
    /// Frames the controller sent beyond the recorded ones of their id.
    pub extra: usize,
    /// Frames beyond the recorded ones sent so late that they could still have been on (or
    /// waiting for) the wire when the recording ended; not counted as `extra`.
    pub in_flight: usize,
    /// Controller wake-ups replayed.
    pub wakeups: u64,
}

impl ReplayReport {
    /// Whether the controller reproduced the recording: no divergence, nothing missing or extra.
    pub fn identical(&self) -> bool {
        self.first_divergence.is_none() && self.missing == 0 && self.extra == 0
    }

    /// Command frames (messages to the plant, heartbeats excluded) compared.
    pub fn commands_compared(&self) -> usize {
        self.compared
            .iter()
            .filter(|c| !c.heartbeat)
            .map(|c| c.frames)
            .sum()
    }

    /// The largest difference over every signal: `(Message.signal, value)`.
    pub fn max_difference(&self) -> Option<(&str, f64)> {
        self.max_abs_diff
            .iter()
            .fold(None, |best: Option<(&str, f64)>, (name, d)| match best {
                Some((_, b)) if b >= *d => best,
                _ => Some((name.as_str(), *d)),
            })
    }
}

/// One id's frames on both sides.
struct Stream {
    id: Id,
    /// Recorded DUT frames: (completion time, frame).
    recorded: Vec<(SimTime, CanFrame)>,
    /// Replayed frames: (wake-up they were sent at, frame).
    replayed: Vec<(SimTime, CanFrame)>,
}

fn id_text(id: Id) -> String {
    match id {
        Id::Standard(s) => format!("{:#05x}", s.as_raw()),
        Id::Extended(e) => format!("{:#010x} (extended)", e.as_raw()),
    }
}

/// Feeds the recorded rig frames to `dut` and compares what it sends with the recorded DUT
/// frames; see the [module documentation](self).
///
/// - `frames`: the trial's recorded frames in completion order ([`RecordedTrial::frames`]).
/// - `loop_period`: the run's wake-up schedule, built as the run built it:
///   `LoopPeriod::new(sc.loop_period, sc.loop_phase, sc.jitter, trial_seed)
///   .with_pass_variation(sc.pass_variation)`.
/// - `end`: when the recording ends ([`RecordedTrial::end`]); wake-ups after it are not replayed.
/// - `bitrate`: the bus bit rate, bit/s, to tell frames still on the wire at the end.
/// - `tolerance`: the largest |replayed − recorded| that is not a divergence, for every signal;
///   `None`: half of each signal's DBC factor (any different raw value diverges).
///
/// Errors: a recorded DUT frame the DBC cannot decode; a controller that fails.
pub fn replay_trial<C: Controller + ?Sized>(
    frames: &[RecordedFrame],
    dut: &mut C,
    dbc: &Dbc,
    mut loop_period: LoopPeriod,
    end: SimTime,
    bitrate: u32,
    tolerance: Option<f64>,
) -> Result<ReplayReport, ReplayError> {
    let mut streams: Vec<Stream> = Vec::new();
    fn stream(streams: &mut Vec<Stream>, id: Id) -> &mut Stream {
        let i = match streams.iter().position(|s| s.id == id) {
            Some(i) => i,
            None => {
                streams.push(Stream {
                    id,
                    recorded: Vec::new(),
                    replayed: Vec::new(),
                });
                streams.len() - 1
            }
        };
        &mut streams[i]
    }
    let mut rig: Vec<TimedFrame> = Vec::new();
    for (t, sender, frame) in frames {
        if *sender == Sender::Dut {
            stream(&mut streams, frame.id()).recorded.push((*t, *frame));
        } else {
            rig.push(TimedFrame {
                t: *t,
                frame: *frame,
            });
        }
    }

    // The wake-ups, as the trial loop does them.
    let mut next = 0;
    let mut inbox: Vec<TimedFrame> = Vec::new();
    let mut tx = Outbox::new();
    let mut wakeups = 0u64;
    loop {
        let now = loop_period.next_wake();
        if now > end {
            break;
        }
        wakeups += 1;
        let from = next;
        while next < rig.len() && rig[next].t <= now {
            next += 1;
        }
        inbox.clear();
        inbox.extend_from_slice(&rig[from..next]);
        tx.begin(now);
        let step = dut
            .step(now, &inbox, &mut tx)
            .map_err(|source| ReplayError::Controller { t: now, source })?;
        for f in tx.frames() {
            stream(&mut streams, f.id()).replayed.push((now, *f));
        }
        // A slow code path pushes the next wake-ups out, as in the trial loop (000 Figure 46).
        loop_period.delay(step.overrun);
    }

    // DBC order first, ids the DBC does not know after (in order of first appearance).
    let position = |s: &Stream| dbc.message_index_by_id(s.id).unwrap_or(usize::MAX);
    streams.sort_by_key(|s| position(s));

    let widest = dbc.widest_message();
    let mut rec_v = vec![0.0; widest];
    let mut rep_v = vec![0.0; widest];
    let mut report = ReplayReport {
        compared: Vec::new(),
        first_divergence: None,
        max_abs_diff: Vec::new(),
        missing: 0,
        extra: 0,
        in_flight: 0,
        wakeups,
    };
    let mut recorded_all: Vec<(SimTime, CanFrame)> = frames.iter().map(|f| (f.0, f.2)).collect();
    recorded_all.sort_by_key(|f| f.0);
    for s in &streams {
        let n = s.recorded.len().min(s.replayed.len());
        report.missing += s.recorded.len() - n;
        for &(w, f) in &s.replayed[n..] {
            if could_be_in_flight(w, &f, &recorded_all, end, bitrate) {
                report.in_flight += 1;
            } else {
                report.extra += 1;
            }
        }
        let Some(m) = dbc.message_by_id(s.id) else {
            if let Some(&(t, _)) = s.recorded.first() {
                return Err(ReplayError::Decode {
                    t,
                    id: id_text(s.id),
                    reason: "the DBC has no message with this id".into(),
                });
            }
            continue; // sent only by the replayed controller: extra frames, counted above
        };
        let k = m.signals.len();
        // Every recorded frame must decode, compared or not.
        for &(t, rec) in &s.recorded[n..] {
            m.decode(&rec, &mut rec_v[..k])
                .map_err(|e| ReplayError::Decode {
                    t,
                    id: id_text(s.id),
                    reason: e.to_string(),
                })?;
        }
        let mut max = vec![0.0f64; k];
        for (&(t, rec), &(_, rep)) in s.recorded.iter().zip(&s.replayed) {
            m.decode(&rec, &mut rec_v[..k])
                .map_err(|e| ReplayError::Decode {
                    t,
                    id: id_text(s.id),
                    reason: e.to_string(),
                })?;
            let decoded = m.decode(&rep, &mut rep_v[..k]).is_ok();
            for (j, sig) in m.signals.iter().enumerate() {
                let (diff, replayed) = if decoded {
                    ((rep_v[j] - rec_v[j]).abs(), rep_v[j])
                } else {
                    (f64::INFINITY, f64::NAN)
                };
                max[j] = max[j].max(diff);
                let limit = tolerance.unwrap_or(sig.factor.abs() / 2.0);
                let earlier = report.first_divergence.as_ref().is_none_or(|d| t < d.t);
                if diff > limit && earlier {
                    report.first_divergence = Some(Divergence {
                        t,
                        message: m.name.clone(),
                        signal: sig.name.clone(),
                        recorded: rec_v[j],
                        replayed,
                    });
                }
            }
        }
        report.compared.push(Compared {
            message: m.name.clone(),
            frames: n,
            heartbeat: !m.signals.is_empty()
                && m.signals
                    .iter()
                    .all(|s| DUT_HEARTBEAT_SIGNALS.contains(&s.name.as_str())),
        });
        for (sig, d) in m.signals.iter().zip(max) {
            report
                .max_abs_diff
                .push((format!("{}.{}", m.name, sig.name), d));
        }
    }
    Ok(report)
}

/// Whether a frame queued at `sent` could have been still on (or waiting for) the wire at `end`:
/// in the worst case it lost arbitration to every frame recorded after `sent`, and one more
/// frame of the longest kind was on the wire at the end.
fn could_be_in_flight(
    sent: SimTime,
    frame: &CanFrame,
    recorded: &[(SimTime, CanFrame)],
    end: SimTime,
    bitrate: u32,
) -> bool {
    let space = bits_to_time(u64::from(INTERFRAME_BITS), bitrate);
    let first_after = recorded.partition_point(|(t, _)| *t <= sent);
    let busy = recorded[first_after..]
        .iter()
        .filter(|(t, _)| *t <= end)
        .fold(SimTime::ZERO, |acc, (_, f)| {
            acc + frame_duration(f, bitrate) + space
        });
    let longest = bits_to_time(
        u64::from(max_bits_bound(8, true) + INTERFRAME_BITS),
        bitrate,
    );
    sent + busy + frame_duration(frame, bitrate) + longest > end
}

#[cfg(test)]
mod tests;

mod traces;
pub use traces::{read_traces, RecordedRun, RecordedTraces};
