//! External controllers under test: programs outside the harness's process, reached over a
//! socketcand-compatible TCP server, a child process's stdio, a C ABI shared library, or a
//! Linux SocketCAN interface. Protocols: `docs/dut-protocols.md`, `docs/c-abi.md`.
//!
//! - [`socketcand`]: the socketcand raw-mode protocol as pure functions (parse and format).
//! - [`server`]: [`SocketcandServer`], the TCP listener python-can's `socketcand` interface
//!   connects to, and [`SocketcandDut`], the [`hilbench_core::Controller`] it gives the engine,
//!   in [`Mode::Lockstep`] (the harness waits for the DUT's answer to each tick, PX4-style) or
//!   [`Mode::Realtime`].
//! - [`stdio`]: [`StdioDut`], a child process per trial speaking a line protocol on its
//!   stdin/stdout, lockstep by construction.
//! - [`cabi`]: a shared library behind `dut-adapters/c/hilbench_dut.h`, loaded per trial.
//! - [`cabi_host`]: the same library in a child process ([`cabi_host::CabiChild`]), so that a
//!   crash, `exit()`, loop or `sleep` inside it ends its trial, not the harness.
//! - [`avr`]: AVR firmware (an `.elf`) on simavr, wired to the DBC through its pins (ADC
//!   inputs, a servo pulse output, the UART), in lockstep virtual time (feature `avr`).
//! - `socketcan` (feature `socketcan`): a CAN interface as the DUT, and a runner that puts any
//!   in-process [`hilbench_core::Controller`] on a CAN interface in real time.
//!
//! Lockstep over socketcand uses two frames the DBC names `HarnessSync` and `DutSyncAck` (ids
//! 0x7F0 and 0x7F1 in the shipped DBC); their byte layout is fixed here, whatever the DBC says
//! about their signals:
//!
//! ```text
//! HarnessSync (7 bytes)   0-3 tick k (u32 LE)   4-5 trial (u16 LE)   6 flags
//!                         flags bit 0: first tick of the trial (reset), bit 1: trial over
//! DutSyncAck  (4 bytes)   0-3 tick k (u32 LE)
//! ```
//!
//! ```
//! use hilbench_dut::external::{sync_frame, ack_tick, SyncIds, FLAG_FIRST_TICK};
//! let ids = SyncIds::default();
//! let f = sync_frame(ids.sync, 3, 1, FLAG_FIRST_TICK);
//! assert_eq!(f.bytes(), &[3, 0, 0, 0, 1, 0, 1]);
//! assert_eq!(ack_tick(&f), Some(3));
//! ```

pub mod avr;
pub mod cabi;
pub mod cabi_host;
pub mod server;
#[cfg(feature = "socketcan")]
pub mod socketcan;
pub mod socketcand;
pub mod stdio;

pub use server::{Mode, ServerConfig, ServerStats, SocketcandDut, SocketcandServer};
pub use stdio::StdioDut;

use hilbench_core::dbc::Dbc;
use hilbench_core::{CanFrame, ControllerError, Frame, Id, SimTime, StandardId};

/// What each adapter honours: the one source its [`Controller::capabilities`] returns and the
/// CLI checks before anything runs (an adapter is built per trial, after the checks; these are
/// compiled with or without the adapters' features, so the CLI can refuse a mode in any build).
/// Whether it runs on its own clock depends on the mode it is built in, so these leave
/// `own_clock` at `None` and the adapter's `capabilities` fills it in.
///
/// [`Controller::capabilities`]: hilbench_core::Controller::capabilities
pub mod capabilities {
    use hilbench_core::Capabilities;

    /// A child process over stdio (`exec:`): each step waits for the child's answer, so it is
    /// lockstep by construction and cannot be paced by the wall clock.
    pub const STDIO: Capabilities = Capabilities {
        lockstep: true,
        realtime: false,
        bus_faults: true,
        own_clock: None,
    };
    /// A C library loaded in process (`cabi-inproc:`): stepped as an in-process controller.
    pub const CABI_IN_PROCESS: Capabilities = Capabilities::ALL;
    /// A C library in its host process (`cabi:`): each step is one round trip answered at once,
    /// so it honours real time as well as lockstep, and sees every bus fault.
    pub const CABI_HOST: Capabilities = Capabilities::ALL;
    /// A socketcand client (python-can): lockstep through its sync frames, or real time.
    pub const SOCKETCAND: Capabilities = Capabilities::ALL;
    /// A SocketCAN node: drops and delays act on the simulated leg before the adapter, but
    /// error frames, retransmissions and bus-off cannot be put on a real wire from here.
    pub const SOCKETCAN: Capabilities = Capabilities {
        lockstep: true,
        realtime: true,
        bus_faults: false,
        own_clock: None,
    };
    /// AVR firmware on simavr: stepped on its own cycle count in virtual time only.
    pub const AVR: Capabilities = Capabilities {
        lockstep: true,
        realtime: false,
        bus_faults: true,
        own_clock: None,
    };
}

/// How often the harness collects what a controller on its own clock (socketcand or SocketCAN,
/// in real time) has sent: a frame waits at most this long before it goes on the simulated bus.
/// A quarter of a 1 ms control period, about one frame's wire time at 500 kbit/s; shorter polls
/// keep the pacer spinning for good on a small machine.
pub const REALTIME_POLL: SimTime = SimTime::from_micros(250);

/// How often a wait on an external controller (its handshake, its answer to a tick, its
/// connection) looks at the run's stop flag: a signal is honoured within this, plus the time to
/// kill the controller, whatever the controller is doing.
pub const STOP_POLL: std::time::Duration = std::time::Duration::from_millis(20);

/// The most frames an external controller may send in one lockstep step before finishing it
/// (`done K` on stdio, `DutSyncAck` on socketcand). A controller sends a handful per step; one
/// that sends more is flooding, and its trial ends with [`ControllerError::Flood`] rather than
/// the harness buffering without bound (about 100 bytes a frame: 400 KiB at the limit).
pub const MAX_FRAMES_PER_STEP: usize = 4096;

/// `HarnessSync` flag: the first tick of a trial; the controller resets its state.
pub const FLAG_FIRST_TICK: u8 = 1;
/// `HarnessSync` flag: the trial is over (sent once when the adapter is dropped; not answered).
pub const FLAG_TRIAL_OVER: u8 = 2;

/// The ids of the lockstep sync frame and of the controller's answer.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct SyncIds {
    /// `HarnessSync`, harness → controller.
    pub sync: Id,
    /// `DutSyncAck`, controller → harness.
    pub ack: Id,
}

impl SyncIds {
    /// Name of the sync message in the DBC.
    pub const SYNC_MESSAGE: &'static str = "HarnessSync";
    /// Name of the answer in the DBC.
    pub const ACK_MESSAGE: &'static str = "DutSyncAck";

    /// The ids of the DBC's `HarnessSync` and `DutSyncAck`, each falling back to the shipped
    /// DBC's (0x7F0, 0x7F1) when the DBC lacks it.
    pub fn from_dbc(dbc: &Dbc) -> Self {
        let d = SyncIds::default();
        SyncIds {
            sync: dbc.message(Self::SYNC_MESSAGE).map_or(d.sync, |m| m.id),
            ack: dbc.message(Self::ACK_MESSAGE).map_or(d.ack, |m| m.id),
        }
    }
}

impl Default for SyncIds {
    /// 0x7F0 and 0x7F1, as `scenarios/servo/servo.dbc`.
    fn default() -> Self {
        // Both are below 0x7FF.
        let id = |raw| Id::Standard(StandardId::new(raw).unwrap_or(StandardId::MAX));
        SyncIds {
            sync: id(0x7F0),
            ack: id(0x7F1),
        }
    }
}

/// The `HarnessSync` frame for tick `tick` of trial `trial` (its low 16 bits) with `flags`.
pub fn sync_frame(id: Id, tick: u32, trial: u32, flags: u8) -> CanFrame {
    let mut data = [0u8; 8];
    data[..4].copy_from_slice(&tick.to_le_bytes());
    data[4..6].copy_from_slice(&(trial as u16).to_le_bytes());
    data[6] = flags;
    // 7 ≤ 8 bytes: always a valid frame.
    CanFrame::from_parts(id, data, 7).unwrap_or_else(|| unreachable_frame(id))
}

/// The tick a `DutSyncAck` (or `HarnessSync`) frame carries; `None` if it has fewer than 4
/// bytes.
pub fn ack_tick(frame: &CanFrame) -> Option<u32> {
    let b = frame.bytes();
    (b.len() >= 4).then(|| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// The tick of a `DutSyncAck` the harness received while waiting for tick `k`'s: a protocol
/// error, naming the tick, when the frame is too short to carry one.
pub fn received_ack_tick(frame: &CanFrame, k: u32) -> Result<u32, ControllerError> {
    ack_tick(frame).ok_or_else(|| {
        ControllerError::Protocol(format!(
            "DutSyncAck with {} data bytes at tick {k}: it needs 4 (the tick, u32 little-endian)",
            frame.dlc()
        ))
    })
}

/// The `DutSyncAck` frame for `tick`.
pub fn ack_frame(id: Id, tick: u32) -> CanFrame {
    let mut data = [0u8; 8];
    data[..4].copy_from_slice(&tick.to_le_bytes());
    CanFrame::from_parts(id, data, 4).unwrap_or_else(|| unreachable_frame(id))
}

#[cold]
fn unreachable_frame(id: Id) -> CanFrame {
    // from_parts fails only for a length above 8, which the callers never pass.
    CanFrame::from_parts(id, [0; 8], 0).unwrap_or_else(|| unreachable!("len 0 is valid"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sync_layout_is_little_endian() {
        let ids = SyncIds::default();
        let f = sync_frame(ids.sync, 0x0102_0304, 0x1_0506, FLAG_TRIAL_OVER);
        assert_eq!(f.raw_id(), 0x7F0);
        // The trial is cut to its low 16 bits.
        assert_eq!(f.bytes(), &[4, 3, 2, 1, 6, 5, 2]);
        let a = ack_frame(ids.ack, 0xA0B0_C0D0);
        assert_eq!(a.raw_id(), 0x7F1);
        assert_eq!(a.bytes(), &[0xD0, 0xC0, 0xB0, 0xA0]);
        assert_eq!(ack_tick(&a), Some(0xA0B0_C0D0));
        let short = CanFrame::standard(0x7F1, &[1, 2, 3]).expect("frame");
        assert_eq!(ack_tick(&short), None);
    }

    #[test]
    fn ids_come_from_the_dbc() {
        let dbc = Dbc::parse(include_str!("../../../scenarios/servo/servo.dbc")).expect("dbc");
        assert_eq!(SyncIds::from_dbc(&dbc), SyncIds::default());
        let alt = Dbc::parse(include_str!(
            "../../../tests/data/servo_motorola_extended.dbc"
        ))
        .expect("dbc");
        let ids = SyncIds::from_dbc(&alt);
        match (alt.message("HarnessSync"), alt.message("DutSyncAck")) {
            (Some(s), Some(a)) => assert_eq!((ids.sync, ids.ack), (s.id, a.id)),
            _ => assert_eq!(ids, SyncIds::default()),
        }
    }
}
