//! The [`Controller`] trait: the controller under test (the DUT), seen only through CAN frames.
//!
//! # Contract
//!
//! The engine wakes the controller at the times its loop-period model gives (or, for a
//! controller on its own clock, every poll period: [`Capabilities::own_clock`], read once before
//! the first wake-up). At each wake-up the controller receives, in arrival order, every frame
//! that completed on the bus since its previous wake-up (each with the time it came off the
//! wire), and pushes the frames it wants to send into its [`Outbox`], each with the time it was
//! sent: [`Outbox::push`] stamps it with the wake-up time, [`Outbox::push_sent`] with an earlier
//! time (a polled adapter's frame that reached the harness before the poll). The engine queues
//! them on the bus at the wake-up time and measures their latencies from their stamps.
//! [`Controller::step`] returns a [`Step`]: how much longer than its loop period the step's code
//! path took, which pushes the next wake-ups out. Nothing else is asked of the controller after
//! a step but [`Controller::drain_events`]. In-process controllers decode and encode through the
//! same DBC codec a firmware would, so they see exactly what firmware sees.
//!
//! A controller that fails (an external process that crashed, garbage on its link) returns an
//! error; the engine ends the run with that reason instead of panicking.

use crate::can::{CanFrame, TimedFrame};
use crate::plant::PlantEvent;
use crate::time::SimTime;
use serde::{Deserialize, Serialize};

/// What the run result says about the DUT.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct DutInfo {
    /// Name, e.g. `servo-pi (reference)`.
    pub name: String,
    /// How it was reached, e.g. `in-process`.
    pub transport: String,
    /// Version or hash, when known.
    pub version: Option<String>,
}

/// What an adapter honours; a scenario that needs more fails before it runs.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Capabilities {
    /// It can run in lockstep with virtual time (each step answered before time advances).
    pub lockstep: bool,
    /// It can run paced by the wall clock.
    pub realtime: bool,
    /// Injected bus faults reach it as they would on a wire (all in-process and lockstep
    /// adapters see the simulated bus, so all do).
    pub bus_faults: bool,
    /// `Some(p)` for a controller that runs on its own clock in the mode its adapter was built
    /// in (a socketcand client or a SocketCAN node in real time; an emulated MCU counting its
    /// own cycles, in virtual time): the scenario's loop period, jitter and overruns are its own
    /// business, and the engine collects what it sent every `p` from time zero instead, so a
    /// frame waits at most `p` for the harness to put it on the simulated bus (its send stamp in
    /// the [`Outbox`] says when it really came). `None` (and `Some(0)`): the engine wakes the
    /// controller on its loop period. The engine reads it once, before the first wake-up; the
    /// per-adapter constants the CLI checks modes against leave it `None`.
    pub own_clock: Option<SimTime>,
}

impl Capabilities {
    /// An in-process controller: lockstep, real time and every bus fault.
    pub const ALL: Capabilities = Capabilities {
        lockstep: true,
        realtime: true,
        bus_faults: true,
        own_clock: None,
    };

    /// The poll period of a controller on its own clock, `None` for one woken on its loop
    /// period (a zero period counts as none).
    pub fn poll_period(&self) -> Option<SimTime> {
        self.own_clock.filter(|p| *p > SimTime::ZERO)
    }
}

/// What a controller sends at one wake-up: its frames in the order it sent them, each with the
/// time it was sent.
///
/// The engine reuses one outbox for a whole trial and calls [`Outbox::begin`] before each step;
/// a controller only pushes. A test that steps a controller by hand calls `begin` itself (or
/// reads the frames only, whose stamps then count from zero).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Outbox {
    /// The wake-up being served: what [`Outbox::push`] stamps.
    now: SimTime,
    sent: Vec<(CanFrame, SimTime)>,
}

impl Outbox {
    /// An empty outbox.
    pub fn new() -> Self {
        Outbox::default()
    }

    /// Empties the outbox for the wake-up at `now`.
    #[inline]
    pub fn begin(&mut self, now: SimTime) {
        self.now = now;
        self.sent.clear();
    }

    /// Sends `frame` at the wake-up.
    #[inline]
    pub fn push(&mut self, frame: CanFrame) {
        self.sent.push((frame, self.now));
    }

    /// Sends `frame`, which reached the harness at `sent`: a polled controller's frame that
    /// waited for the poll. A stamp later than the wake-up counts as the wake-up.
    #[inline]
    pub fn push_sent(&mut self, frame: CanFrame, sent: SimTime) {
        self.sent.push((frame, sent.min(self.now)));
    }

    /// The wake-up being served.
    pub fn now(&self) -> SimTime {
        self.now
    }

    /// The frames with their send stamps, in the order they were pushed.
    #[inline]
    pub fn sent(&self) -> &[(CanFrame, SimTime)] {
        &self.sent
    }

    /// The frames, in the order they were pushed.
    pub fn frames(&self) -> impl ExactSizeIterator<Item = &CanFrame> + '_ {
        self.sent.iter().map(|(f, _)| f)
    }

    /// How many frames it holds.
    pub fn len(&self) -> usize {
        self.sent.len()
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.sent.is_empty()
    }

    /// Drops the frames, keeping the wake-up time.
    pub fn clear(&mut self) {
        self.sent.clear();
    }

    /// Keeps the first `len` frames (an adapter taking back what a failed step pushed).
    pub fn truncate(&mut self, len: usize) {
        self.sent.truncate(len);
    }
}

/// The `k`-th frame pushed.
impl std::ops::Index<usize> for Outbox {
    type Output = CanFrame;
    fn index(&self, k: usize) -> &CanFrame {
        &self.sent[k].0
    }
}

/// The same frames in the same order, whatever their stamps.
impl PartialEq<Vec<CanFrame>> for Outbox {
    fn eq(&self, frames: &Vec<CanFrame>) -> bool {
        self.frames().eq(frames.iter())
    }
}

/// Frames sent at the wake-up.
impl Extend<CanFrame> for Outbox {
    fn extend<I: IntoIterator<Item = CanFrame>>(&mut self, frames: I) {
        let now = self.now;
        self.sent.extend(frames.into_iter().map(|f| (f, now)));
    }
}

/// What one [`Controller::step`] cost beyond its frames.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct Step {
    /// How much longer than its loop period the code path of this step took; the engine delays
    /// the next wake-up, and every later one, by it (a branch-dependent loop period, 000 Figure
    /// 46). Ignored for a controller on its own clock.
    pub overrun: SimTime,
}

impl Step {
    /// A step that took its nominal time.
    pub const ON_TIME: Step = Step {
        overrun: SimTime::ZERO,
    };
}

/// Why a controller could not take its step.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// The controller's process or library failed.
    #[error("controller crashed: {0}")]
    Crashed(String),
    /// The controller's process exited during the run.
    #[error("controller exited ({status}); last stderr: {stderr_tail}")]
    Exited {
        /// Exit status as the OS reports it, e.g. `exit status: 3` or `signal: 11 (SIGSEGV)`.
        status: String,
        /// The last lines it wrote to stderr (bounded), empty when none.
        stderr_tail: String,
    },
    /// The controller did not answer a lockstep tick in time.
    #[error("controller timed out: {0}")]
    TimedOut(String),
    /// The controller sent something the harness cannot accept.
    #[error("controller protocol error: {0}")]
    Protocol(String),
    /// The controller sent more than the harness buffers for one step without finishing it
    /// (its `done`, its `DutSyncAck`): the message names the limit.
    #[error("controller flood: {0}")]
    Flood(String),
    /// A signal (SIGINT, SIGTERM, SIGHUP) asked the run to stop while the harness waited on the
    /// controller: the trial ends as interrupted, not as the controller's failure.
    #[error("interrupted while {0}")]
    Interrupted(String),
}

/// The controller under test. See the [module documentation](self) for the contract.
pub trait Controller {
    /// Who this is, for the run result.
    fn info(&self) -> DutInfo;
    /// One wake-up at `now` with the frames `rx` received since the previous one; the frames to
    /// send go into `tx` (which the engine has emptied for this wake-up, [`Outbox::begin`]).
    /// Returns what the step cost ([`Step::ON_TIME`] for a controller whose every pass takes its
    /// loop period).
    fn step(
        &mut self,
        now: SimTime,
        rx: &[TimedFrame],
        tx: &mut Outbox,
    ) -> Result<Step, ControllerError>;
    /// What this controller honours, and whether it runs on its own clock
    /// ([`Capabilities::own_clock`]). The engine asks once per trial, before the first wake-up.
    /// The default is an in-process controller's: everything, on the engine's loop period.
    fn capabilities(&self) -> Capabilities {
        Capabilities::ALL
    }
    /// Error frames the controller's own CAN controller has caused on the wire since the trial
    /// began that the simulated bus never carried as frames: an emulated CAN controller whose
    /// bit rate differs from the bus's (its every attempt is destroyed before a frame exists).
    /// The engine adds them to the trial's [`crate::result::BusSummary::error_frames`] at the
    /// trial's end. Default zero.
    fn error_frames(&self) -> u64 {
        0
    }
    /// What the controller reported since the last call, oldest first, each stamped with its
    /// virtual time: an emulated MCU's UART lines (kind `uart`). The engine calls it after
    /// every [`Controller::step`], failed ones included, and puts them among the trial's events
    /// (its result and recording). A controller bounds how many it reports. Default none.
    fn drain_events(&mut self, _out: &mut Vec<PlantEvent>) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_outbox_stamps_frames_at_the_wake_up_or_earlier_never_later() {
        let f = |id| CanFrame::standard(id, &[1]).expect("frame");
        let ms = SimTime::from_millis;
        let mut tx = Outbox::new();
        tx.begin(ms(10));
        tx.push(f(0x20));
        tx.push_sent(f(0x21), ms(7));
        tx.push_sent(f(0x22), ms(12)); // later than the wake-up: counts as the wake-up
        tx.extend([f(0x23)]);
        assert_eq!(
            tx.sent(),
            [
                (f(0x20), ms(10)),
                (f(0x21), ms(7)),
                (f(0x22), ms(10)),
                (f(0x23), ms(10))
            ]
        );
        assert_eq!(tx, vec![f(0x20), f(0x21), f(0x22), f(0x23)]);
        assert_eq!((tx.len(), tx[1].raw_id()), (4, 0x21));
        tx.truncate(1);
        assert_eq!(tx, vec![f(0x20)]);
        tx.begin(ms(15));
        assert!(tx.is_empty());
        assert_eq!(tx.now(), ms(15));
        assert_eq!(Capabilities::ALL.poll_period(), None);
        let polled = Capabilities {
            own_clock: Some(ms(1)),
            ..Capabilities::ALL
        };
        assert_eq!(polled.poll_period(), Some(ms(1)));
        let zero = Capabilities {
            own_clock: Some(SimTime::ZERO),
            ..Capabilities::ALL
        };
        assert_eq!(zero.poll_period(), None, "a zero period is no own clock");
    }
}
