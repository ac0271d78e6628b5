//! The time series and the result of a recorded run, read back for plotting
//! (`hilbench plot RUN.mcap`).
//!
//! Every trace sample of a trial is recorded as one message on each of its values channels
//! (`truth`: the plant's probes; `reference`; `harness`: the named harness signals; `reports`:
//! the controller's `report_*` signals; `bus`: the bus load), all at the sample's time. The
//! messages are protobuf (a non-finite value as it was) or JSON (a `null`, a value that was not
//! finite, reads back as NaN), as each channel says. The other values channels (the
//! decoded frames, one per DBC message) are not read. The columns come back named as the
//! run's [`crate::trace::Trace::columns`] names them, in the order of the channels' schemas.

use super::{BoundedRecords, ReplayError};
use crate::record::mcap::RUN_RESULT_TOPIC;
use ::mcap::records::Record;
use hilbench_core::SimTime;
use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::{Path, PathBuf};

/// The recorded trace of one trial.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedTraces {
    /// The case label (channel metadata `case`).
    pub case: String,
    /// The trial index.
    pub trial: u32,
    /// Sample times, s (as the run's traces have them: `SimTime::as_secs_f64`).
    pub t_s: Vec<f64>,
    /// Every column by name, one value per sample time (NaN where a channel had no message at
    /// that time, or recorded `null`).
    pub columns: Vec<(String, Vec<f64>)>,
}

/// A recorded run, for plotting.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedRun {
    /// The file.
    pub path: PathBuf,
    /// The run's result JSON (`/run/result`), `None` if the recording has none (a run that
    /// never finished writing it).
    pub result_json: Option<String>,
    /// The `hilbench` metadata record's pairs (`hilbench_version`, `seed`, …).
    pub metadata: BTreeMap<String, String>,
    /// Per trial, its trace, in the order the trials' first channels appear.
    pub trials: Vec<RecordedTraces>,
}

/// The values channels the trial loop writes at each trace sample (the others, one per DBC
/// message, are written at each frame's time and are not trace columns).
const TRACE_CHANNELS: &[&str] = &["truth", "reference", "harness", "reports", "bus"];

/// A values channel being read.
struct ValuesChannel {
    trial: usize,
    names: Vec<String>,
    /// Protobuf messages (otherwise JSON).
    protobuf: bool,
}

/// One trial being read: its sample times in the order first seen, each one's index, and per
/// column its values by that index (NaN where missing).
#[derive(Default)]
struct Acc {
    times: Vec<u64>,
    index: HashMap<u64, usize>,
    columns: Vec<(String, Vec<f64>)>,
}

/// Reads the traces and the result of a recording written by `hilbench run --record`. The same
/// bounded reader as [`super::read_recording`]: a truncated or corrupt file is an error naming
/// it, never a panic or an unbounded allocation.
pub fn read_traces(path: &Path) -> Result<RecordedRun, ReplayError> {
    let bytes = hilbench_core::files::read_limited(path, hilbench_core::files::MAX_INPUT_BYTES)
        .map_err(|source| ReplayError::Read {
            path: path.to_path_buf(),
            source,
        })?;
    parse_traces(&bytes, path)
}

/// The value names of a `hilbench.values.*` schema: a protobuf one's double fields in number
/// order, a JSON one's `required` list without `t_ns`.
fn schema_names(name: &str, encoding: &str, data: &[u8]) -> Result<Vec<String>, String> {
    match encoding {
        "protobuf" => crate::record::proto::values_names(name, data),
        "jsonschema" => json_schema_names(data)
            .ok_or_else(|| format!("schema `{name}` has no list of value names")),
        other => Err(format!(
            "schema `{name}` has encoding `{other}` (this build reads protobuf and jsonschema)"
        )),
    }
}

/// The value names of a `hilbench.values.*` JSON schema: its `required` list without `t_ns`.
fn json_schema_names(data: &[u8]) -> Option<Vec<String>> {
    let v: serde_json::Value = serde_json::from_slice(data).ok()?;
    let names = v.get("required")?.as_array()?;
    names
        .iter()
        .map(|n| n.as_str().map(str::to_string))
        .filter(|n| n.as_deref() != Some("t_ns"))
        .collect()
}

/// [`read_traces`] on the file's bytes; `path` names it in errors.
pub fn parse_traces(bytes: &[u8], path: &Path) -> Result<RecordedRun, ReplayError> {
    let malformed = |detail: String| ReplayError::Malformed {
        path: path.to_path_buf(),
        detail,
    };
    let records = BoundedRecords::open(bytes, path)?;
    // Schema id → the value names of a values schema (`None`: another kind).
    let mut schemas: HashMap<u16, Option<Vec<String>>> = HashMap::new();
    let mut values: HashMap<u16, ValuesChannel> = HashMap::new();
    let mut seen_channels: HashSet<u16> = HashSet::new();
    let mut run_result_channel: Option<u16> = None;
    let mut order: Vec<(String, u32)> = Vec::new();
    let mut accs: Vec<Acc> = Vec::new();
    let mut result_json = None;
    let mut metadata = BTreeMap::new();
    for record in records {
        let record = record.map_err(|e| malformed(format!("corrupt or truncated MCAP: {e}")))?;
        match record {
            Record::Schema { header, data } => {
                let trace_channel = header
                    .name
                    .strip_prefix("hilbench.values.")
                    .is_some_and(|c| TRACE_CHANNELS.contains(&c));
                let names = if trace_channel {
                    Some(schema_names(&header.name, &header.encoding, &data).map_err(malformed)?)
                } else {
                    None
                };
                schemas.insert(header.id, names);
            }
            Record::Channel(c) => {
                if !seen_channels.insert(c.id) {
                    continue; // the summary section repeats the channels
                }
                if c.topic == RUN_RESULT_TOPIC {
                    run_result_channel = Some(c.id);
                    continue;
                }
                let Some(Some(names)) = schemas.get(&c.schema_id) else {
                    continue;
                };
                let (Some(case), Some(trial)) = (c.metadata.get("case"), c.metadata.get("trial"))
                else {
                    continue;
                };
                let trial: u32 = trial.parse().map_err(|_| {
                    malformed(format!(
                        "channel `{}`: metadata trial = {trial:?} is not a trial index",
                        c.topic
                    ))
                })?;
                let key = (case.clone(), trial);
                let i = match order.iter().position(|k| *k == key) {
                    Some(i) => i,
                    None => {
                        order.push(key);
                        accs.push(Acc::default());
                        accs.len() - 1
                    }
                };
                let protobuf = match c.message_encoding.as_str() {
                    "protobuf" => true,
                    "json" => false,
                    other => {
                        return Err(malformed(format!(
                            "channel `{}`: message encoding `{other}` (this build reads protobuf \
                             and json)",
                            c.topic
                        )))
                    }
                };
                values.insert(
                    c.id,
                    ValuesChannel {
                        trial: i,
                        names: names.clone(),
                        protobuf,
                    },
                );
            }
            Record::Message { header, data } => {
                if Some(header.channel_id) == run_result_channel {
                    let text = String::from_utf8(data.into_owned())
                        .map_err(|_| malformed("the run's result is not UTF-8".into()))?;
                    result_json = Some(text);
                    continue;
                }
                let Some(ch) = values.get(&header.channel_id) else {
                    continue;
                };
                let bad = |e: String| {
                    malformed(format!(
                        "values message at t = {}: {e}",
                        SimTime::from_nanos(header.log_time)
                    ))
                };
                let row: Vec<f64> = if ch.protobuf {
                    crate::record::proto::decode_values(&data, ch.names.len())
                        .map_err(bad)?
                        .1
                } else {
                    let msg: serde_json::Map<String, serde_json::Value> =
                        serde_json::from_slice(&data).map_err(|e| bad(e.to_string()))?;
                    ch.names
                        .iter()
                        .map(|name| {
                            msg.get(name)
                                .and_then(serde_json::Value::as_f64)
                                .unwrap_or(f64::NAN)
                        })
                        .collect()
                };
                let t = header.log_time;
                let acc = &mut accs[ch.trial];
                let at = match acc.index.get(&t) {
                    Some(&i) => i,
                    None => {
                        acc.times.push(t);
                        acc.index.insert(t, acc.times.len() - 1);
                        acc.times.len() - 1
                    }
                };
                for (name, &v) in ch.names.iter().zip(&row) {
                    let col = match acc.columns.iter().position(|(n, _)| n == name) {
                        Some(k) => k,
                        None => {
                            acc.columns.push((name.clone(), Vec::new()));
                            acc.columns.len() - 1
                        }
                    };
                    let values = &mut acc.columns[col].1;
                    if values.len() <= at {
                        values.resize(at + 1, f64::NAN);
                    }
                    values[at] = v;
                }
            }
            Record::Metadata(m) if m.name == crate::record::mcap::METADATA_NAME => {
                metadata = m.metadata
            }
            _ => {}
        }
    }
    let trials = order
        .into_iter()
        .zip(accs)
        .map(|((case, trial), acc)| {
            // Messages come in time order; sorted anyway, so that the columns are too.
            let mut order: Vec<usize> = (0..acc.times.len()).collect();
            order.sort_by_key(|&i| acc.times[i]);
            let t_s = order
                .iter()
                .map(|&i| SimTime::from_nanos(acc.times[i]).as_secs_f64())
                .collect();
            let columns = acc
                .columns
                .into_iter()
                .map(|(name, v)| {
                    let v = order
                        .iter()
                        .map(|&i| v.get(i).copied().unwrap_or(f64::NAN))
                        .collect();
                    (name, v)
                })
                .collect();
            RecordedTraces {
                case,
                trial,
                t_s,
                columns,
            }
        })
        .collect();
    Ok(RecordedRun {
        path: path.to_path_buf(),
        result_json,
        metadata,
        trials,
    })
}
