//! Replaying a recorded trial against a controller and comparing what it sends with what the
//! recording has (see the [module documentation](super)).

use super::{RecordedFrame, ReplayError, Sender};
use crate::binding::DUT_HEARTBEAT_SIGNALS;
use crate::bus::bits::{bits_to_time, max_bits_bound};
use crate::bus::{frame_duration, INTERFRAME_BITS};
use crate::loop_period::LoopPeriod;
use crate::sched::WakeSchedule;
use hilbench_core::dbc::Dbc;
use hilbench_core::{CanFrame, Controller, Frame, Id, Outbox, SimTime, TimedFrame};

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
    /// Replayed frames: (when the controller sent them, its [`Outbox`] stamp; frame).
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
/// - `loop_period`: the run's loop period, built as the run built it:
///   `LoopPeriod::new(sc.loop_period, sc.loop_phase, sc.jitter, trial_seed)
///   .with_pass_variation(sc.pass_variation)`. A controller on its own clock
///   ([`Capabilities::own_clock`](hilbench_core::Capabilities::own_clock)) is polled on it
///   instead, as the trial loop polls it ([`WakeSchedule`]).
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
    loop_period: LoopPeriod,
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
    let mut wakes = WakeSchedule::new(loop_period, dut.capabilities().own_clock);
    let mut next = 0;
    let mut inbox: Vec<TimedFrame> = Vec::new();
    let mut tx = Outbox::new();
    let mut wakeups = 0u64;
    let mut now = wakes.first();
    while now <= end {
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
        // Stamped as the controller sent them: a polled controller's frame may predate the
        // poll that collected it.
        for &(f, sent) in tx.sent() {
            stream(&mut streams, f.id()).replayed.push((sent, f));
        }
        now = wakes.next(now, step);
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
