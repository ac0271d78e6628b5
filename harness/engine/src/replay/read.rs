//! Reading a recording: its scenario, its metadata and per trial its frames and its end.

use super::bounded::BoundedRecords;
use super::ReplayError;
use crate::record::mcap::{CAN_SCHEMA_NAME, EVENT_SCHEMA_NAME, METADATA_NAME, RESULT_SCHEMA_NAME};
use ::mcap::records::Record;
use hilbench_core::result::EndReason;
use hilbench_core::{CanFrame, Frame, SimTime};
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

/// [`read_recording`] on the file's bytes; `path` names it in the result and in errors.
pub fn parse_recording(bytes: &[u8], path: &Path) -> Result<Recording, ReplayError> {
    let malformed = |detail: String| ReplayError::Malformed {
        path: path.to_path_buf(),
        detail,
    };
    let reader = BoundedRecords::open(bytes, path)?;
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
