//! The [`Controller`] trait: the controller under test (the DUT), seen only through CAN frames.
//!
//! # Contract
//!
//! The engine wakes the controller at the times its loop-period model gives. At each wake-up the
//! controller receives, in arrival order, every frame that completed on the bus since its previous
//! wake-up (each with the time it came off the wire), and pushes the frames it wants to send into
//! `tx`; the engine queues them on the bus at the wake-up time. In-process controllers decode and
//! encode through the same DBC codec a firmware would, so they see exactly what firmware sees.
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
}

impl Capabilities {
    /// An in-process controller: lockstep, real time and every bus fault.
    pub const ALL: Capabilities = Capabilities {
        lockstep: true,
        realtime: true,
        bus_faults: true,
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

/// The controller under test.
pub trait Controller {
    /// Who this is, for the run result.
    fn info(&self) -> DutInfo;
    /// One wake-up at `now` with the frames `rx` received since the previous one.
    fn step(
        &mut self,
        now: SimTime,
        rx: &[TimedFrame],
        tx: &mut Vec<CanFrame>,
    ) -> Result<(), ControllerError>;
    /// What this controller honours. The default is an in-process controller's: everything.
    fn capabilities(&self) -> Capabilities {
        Capabilities::ALL
    }
    /// How much longer than its loop period the code path of the last step took; the engine
    /// delays the next wake-up by it (a branch-dependent loop period, 000 Figure 46). Default
    /// zero.
    fn overrun(&self) -> SimTime {
        SimTime::ZERO
    }
    /// `Some(p)` for a controller that runs on its own clock (a socketcand client or a
    /// SocketCAN node in real time; an emulated MCU counting its own cycles, in virtual time):
    /// the scenario's loop period, jitter and overruns are its own business, and the engine
    /// collects what it sent every `p` instead, so a frame waits at most `p` for the harness to
    /// put it on the simulated bus. Default `None`: the engine wakes the controller on its
    /// loop period.
    fn poll_period(&self) -> Option<SimTime> {
        None
    }
    /// For a polled controller: how long before the last [`Controller::step`] was called the
    /// `k`-th frame it pushed into `tx` reached the harness's end of the link. The engine counts
    /// the frame as sent then, so its latencies include the wait for the poll. Default zero
    /// (the frame was sent at the step).
    fn tx_age(&self, _k: usize) -> SimTime {
        SimTime::ZERO
    }
    /// Error frames the controller's own CAN controller has caused on the wire since the trial
    /// began that the simulated bus never carried as frames: an emulated CAN controller whose
    /// bit rate differs from the bus's (its every attempt is destroyed before a frame exists).
    /// The engine adds them to the trial's [`crate::result::BusSummary::error_frames`].
    /// Default zero.
    fn error_frames(&self) -> u64 {
        0
    }
    /// What the controller reported since the last call, oldest first, each stamped with its
    /// virtual time: an emulated MCU's UART lines (kind `uart`). The engine calls it after
    /// every [`Controller::step`], failed ones included, and puts them among the trial's events
    /// (its result and recording). A controller bounds how many it reports. Default none.
    fn drain_events(&mut self, _out: &mut Vec<PlantEvent>) {}
}
