//! Replaying a recorded run against a controller: does it still send what it sent?
//!
//! [`read_recording`] reads an MCAP file written by [`McapSink`](crate::record::McapSink): the
//! attached scenario, the `hilbench` metadata, and per trial (channel metadata `case` and
//! `trial`) every CAN frame that completed on the bus, with its sender, plus the trial's end.
//! Its messages may be protobuf or JSON (each channel says which: recordings made before
//! protobuf, or with `--record-format json`, are JSON).
//!
//! [`replay_trial`] feeds the recorded rig traffic (every frame not sent by `DUT`) to a
//! controller on the wake-up schedule the run used ([`WakeSchedule`](crate::sched::WakeSchedule),
//! as [`run_trial`](crate::trial::run_trial) uses it: the loop period, or the poll period of a
//! controller on its own clock): at each wake-up the controller gets every rig frame whose completion time is at or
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

//!
//! The code: `read.rs` reads a recording (through the bounded record reader of `bounded.rs`),
//! `compare.rs` replays a trial and compares, `traces.rs` reads a recording's traces back.

mod bounded;
mod compare;
mod read;

pub(crate) use bounded::BoundedRecords;
pub use bounded::{MAX_DECOMPRESSED_BYTES, MAX_RECORD_BYTES};
pub use compare::{replay_trial, Compared, Divergence, ReplayReport};
pub use read::{
    parse_recording, read_recording, AttachedScenario, RecordedFrame, RecordedTrial, Recording,
    Sender,
};

use hilbench_core::{ControllerError, SimTime};
use std::path::PathBuf;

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

#[cfg(test)]
mod tests;

mod traces;
pub use traces::{read_traces, RecordedRun, RecordedTraces};
