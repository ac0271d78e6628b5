//! Linux SocketCAN: a CAN interface (vcan0, or a real adapter such as can0) as the controller
//! under test, and the other end — any in-process controller put on an interface in real time.
//!
//! - [`SocketCanDut`]: the harness side. At each wake-up it writes the frames the controller
//!   received on the simulated bus to the interface, and returns as the controller's frames
//!   what it read from the interface:
//!   - in [`Mode::RealTime`] every frame read since the previous wake-up, without blocking: the
//!     firmware on the other side runs on its own clock;
//!   - in [`Mode::Lockstep`] the frames sent before the controller's `DutSyncAck` for this tick:
//!     after the tick's frames it writes `HarnessSync` (layout in [`super`]) and waits, up to a
//!     timeout, for the answer, as over socketcand. The firmware then runs in virtual time.
//! - [`run_controller_on_socketcan`]: the firmware side, for tests and for running a reference
//!   controller against real hardware: reads frames as they arrive (stamped with their arrival
//!   time), steps the controller every period on the wall clock, and writes its frames
//!   (a `socketcan::tokio::CanSocket` on a current-thread tokio runtime).
//!   [`run_controller_on_socketcan_lockstep`] is its lockstep counterpart: one step per
//!   `HarnessSync`, then the controller's frames and `DutSyncAck`.
//!
//! Neither side receives its own frames: the sockets have `CAN_RAW_RECV_OWN_MSGS` off (the
//! kernel default, set explicitly) and loopback on (so other programs on the same host, and the
//! other side of vcan0, see them); an [`EchoFilter`] drops any echo an interface still delivers.
//!
//! This machine's kernel may lack CAN (`CONFIG_CAN`): opening then fails with a clear
//! [`SocketCanError::Open`]. `scripts/vmcan-test.sh` runs both sides in a throw-away VM with vcan.

use super::{
    ack_frame, ack_tick, received_ack_tick, sync_frame, SyncIds, FLAG_FIRST_TICK, FLAG_TRIAL_OVER,
};
use hilbench_core::{
    CanFrame, Capabilities, Controller, ControllerError, DutInfo, Frame, Outbox, SimTime, Step,
    TimedFrame,
};
use socketcan::{EmbeddedFrame, Socket, SocketOptions};
use std::collections::VecDeque;
use std::io;
use std::time::{Duration, Instant};

/// How the adapter is paced.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Mode {
    /// The harness runs paced by the wall clock and the controller on its own clock; frames are
    /// exchanged as they come.
    RealTime,
    /// Each step writes the tick's frames and `HarnessSync`, then waits up to `timeout` (wall
    /// clock) for `DutSyncAck` of that tick: deterministic in virtual time.
    Lockstep {
        /// The longest wait for one tick's answer.
        timeout: Duration,
    },
}

/// Why a SocketCAN interface could not be used.
#[derive(Debug, thiserror::Error)]
pub enum SocketCanError {
    /// The interface could not be opened (no such interface, or no CAN support in the kernel:
    /// errno 97, "address family not supported").
    #[error("SocketCAN interface `{iface}`: cannot open: {source} (is the interface up? for vcan: `ip link add dev {iface} type vcan && ip link set {iface} up`)")]
    Open {
        /// The interface.
        iface: String,
        /// The OS error.
        #[source]
        source: io::Error,
    },
    /// Reading, writing or configuring the socket failed.
    #[error("SocketCAN interface `{iface}`: {op}: {source}")]
    Io {
        /// The interface.
        iface: String,
        /// What was being done.
        op: &'static str,
        /// The OS error.
        #[source]
        source: io::Error,
    },
    /// The controller run by [`run_controller_on_socketcan`] failed.
    #[error("controller on `{iface}`: {source}")]
    Controller {
        /// The interface.
        iface: String,
        /// The controller's error.
        #[source]
        source: ControllerError,
    },
}

/// A frame's identity for echo detection: id word (with the extended and remote flags), DLC and
/// data.
type Key = (u32, bool, bool, u8, [u8; 8]);

fn key(f: &CanFrame) -> Key {
    (
        f.raw_id(),
        f.is_extended(),
        f.is_remote_frame(),
        f.dlc() as u8,
        *f.raw_data(),
    )
}

/// Drops received frames that are this side's own transmissions coming back.
///
/// Remembers the last [`EchoFilter::WINDOW`] frames sent; a received frame identical to one of
/// them (id, flags, DLC, data) is an echo and is consumed. The other side sending exactly a
/// frame this side sent, within the window, would be an identifier collision on the bus, which
/// CAN forbids; so no real traffic is lost.
#[derive(Clone, Debug, Default)]
pub struct EchoFilter {
    sent: VecDeque<Key>,
    dropped: u64,
}

impl EchoFilter {
    /// Frames remembered.
    pub const WINDOW: usize = 256;

    /// Notes a frame this side wrote.
    pub fn sent(&mut self, f: &CanFrame) {
        if self.sent.len() == Self::WINDOW {
            self.sent.pop_front();
        }
        self.sent.push_back(key(f));
    }

    /// Whether a received frame is genuine traffic (`true`) or an echo (`false`, consumed).
    pub fn accept(&mut self, f: &CanFrame) -> bool {
        let k = key(f);
        match self.sent.iter().position(|s| *s == k) {
            Some(i) => {
                self.sent.remove(i);
                self.dropped += 1;
                false
            }
            None => true,
        }
    }

    /// Echoes dropped so far.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

/// Our frame as socketcan's.
pub fn to_socketcan(f: &CanFrame) -> socketcan::CanFrame {
    let frame = if f.is_remote_frame() {
        <socketcan::CanFrame as EmbeddedFrame>::new_remote(f.id(), f.dlc())
    } else {
        <socketcan::CanFrame as EmbeddedFrame>::new(f.id(), f.bytes())
    };
    // Both frame types hold classic CAN frames of 0-8 bytes with embedded-can ids, so this
    // always succeeds; an empty data frame is the (unreachable) fallback.
    frame.unwrap_or_else(|| socketcan::CanFrame::Data(socketcan::CanDataFrame::default()))
}

/// socketcan's frame as ours; `None` for an error frame (bus state, not traffic).
pub fn from_socketcan(f: &socketcan::CanFrame) -> Option<CanFrame> {
    match f {
        socketcan::CanFrame::Data(d) => CanFrame::new(d.id(), d.data()),
        socketcan::CanFrame::Remote(r) => CanFrame::new_remote(r.id(), r.dlc()),
        socketcan::CanFrame::Error(_) => None,
    }
}

/// Opens `iface` as a raw CAN socket: own messages off, loopback on, optionally non-blocking.
fn open_socket(iface: &str, nonblocking: bool) -> Result<socketcan::CanSocket, SocketCanError> {
    let sock = socketcan::CanSocket::open(iface).map_err(|source| SocketCanError::Open {
        iface: iface.into(),
        source,
    })?;
    let io_err = |op| {
        let iface = iface.to_string();
        move |source| SocketCanError::Io { iface, op, source }
    };
    sock.set_recv_own_msgs(false)
        .map_err(io_err("set CAN_RAW_RECV_OWN_MSGS"))?;
    sock.set_loopback(true)
        .map_err(io_err("set CAN_RAW_LOOPBACK"))?;
    if nonblocking {
        sock.set_nonblocking(true)
            .map_err(io_err("set non-blocking"))?;
    }
    Ok(sock)
}

/// Whether an I/O error only means "not now": nothing to read, or the transmit queue is full
/// (SocketCAN reports a full queue as ENOBUFS).
fn would_block(e: &io::Error) -> bool {
    e.kind() == io::ErrorKind::WouldBlock || e.raw_os_error() == Some(105) // ENOBUFS
}

/// Counters of a [`SocketCanDut`].
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct SocketCanStats {
    /// Frames written to the interface.
    pub written: u64,
    /// Frames read from it and handed to the harness.
    pub read: u64,
    /// Own frames that came back and were dropped.
    pub echoes_dropped: u64,
    /// Error frames read (not handed on).
    pub error_frames: u64,
    /// Writes deferred to a later step because the transmit queue was full.
    pub deferred_writes: u64,
}

/// A CAN interface as the controller under test.
#[derive(Debug)]
pub struct SocketCanDut {
    iface: String,
    sock: socketcan::CanSocket,
    echo: EchoFilter,
    /// Frames the kernel queue refused, retried first at the next step.
    pending: VecDeque<CanFrame>,
    stats: SocketCanStats,
    mode: Mode,
    sync: SyncIds,
    trial: u32,
    tick: u32,
}

impl SocketCanDut {
    /// More frames than this waiting for a full transmit queue end the trial: the interface is
    /// not draining (no other node acknowledging, or bus-off).
    pub const MAX_PENDING: usize = 1024;

    /// Opens `iface` (e.g. `vcan0`, `can0`). In lockstep the sync frames use the shipped DBC's
    /// ids and trial 0 unless [`SocketCanDut::with_sync`] says otherwise.
    pub fn open(iface: &str, mode: Mode) -> Result<Self, SocketCanError> {
        let sock = open_socket(iface, true)?;
        // The kernel stamps each received frame, so a frame's wait for the harness's poll
        // counts in its latency.
        sock.set_recv_timestamp(true)
            .map_err(|source| SocketCanError::Io {
                iface: iface.into(),
                op: "set SO_TIMESTAMPNS",
                source,
            })?;
        Ok(SocketCanDut {
            iface: iface.into(),
            sock,
            echo: EchoFilter::default(),
            pending: VecDeque::new(),
            stats: SocketCanStats::default(),
            mode,
            sync: SyncIds::default(),
            trial: 0,
            tick: 0,
        })
    }

    /// The lockstep sync ids (from the scenario's DBC) and the trial number `HarnessSync` carries.
    pub fn with_sync(mut self, sync: SyncIds, trial: u32) -> Self {
        self.sync = sync;
        self.trial = trial;
        self
    }

    /// Writes one frame, retrying while the transmit queue is full, until `deadline`.
    fn write_until(&mut self, f: &CanFrame, deadline: Instant) -> Result<bool, ControllerError> {
        loop {
            match self.sock.write_frame(&to_socketcan(f)) {
                Ok(()) => {
                    self.echo.sent(f);
                    self.stats.written += 1;
                    return Ok(true);
                }
                Err(e) if would_block(&e) => {
                    if Instant::now() >= deadline {
                        return Ok(false);
                    }
                    self.stats.deferred_writes += 1;
                    std::thread::yield_now();
                }
                Err(e) => return Err(self.io_error("write", &e)),
            }
        }
    }

    /// One lockstep tick: the tick's frames, `HarnessSync`, then the controller's frames until
    /// its `DutSyncAck` of this tick.
    fn lockstep(
        &mut self,
        timeout: Duration,
        rx: &[TimedFrame],
        tx: &mut Outbox,
    ) -> Result<(), ControllerError> {
        let k = self.tick;
        let deadline = Instant::now() + timeout;
        let flags = if k == 0 { FLAG_FIRST_TICK } else { 0 };
        let sync = sync_frame(self.sync.sync, k, self.trial, flags);
        for f in rx.iter().map(|f| &f.frame).chain(std::iter::once(&sync)) {
            if !self.write_until(f, deadline)? {
                return Err(ControllerError::TimedOut(format!(
                    "SocketCAN interface `{}`: transmit queue full for {} ms at tick {k} (is another node on the bus?)",
                    self.iface,
                    timeout.as_millis()
                )));
            }
        }
        loop {
            match self.sock.read_frame() {
                Ok(f) => match from_socketcan(&f) {
                    Some(frame) if frame.id() == self.sync.ack => {
                        if received_ack_tick(&frame, k)? == k {
                            break;
                        } // else a stale ack
                    }
                    Some(frame) if self.echo.accept(&frame) => {
                        self.stats.read += 1;
                        tx.push(frame);
                    }
                    Some(_) => {}
                    None => self.stats.error_frames += 1,
                },
                Err(e) if would_block(&e) => {
                    if Instant::now() >= deadline {
                        return Err(ControllerError::TimedOut(format!(
                            "no DutSyncAck for tick {k} within {} ms on SocketCAN interface `{}`",
                            timeout.as_millis(),
                            self.iface
                        )));
                    }
                    std::thread::yield_now();
                }
                Err(e) => return Err(self.io_error("read", &e)),
            }
        }
        self.tick = self.tick.wrapping_add(1);
        Ok(())
    }

    /// Counters so far.
    pub fn stats(&self) -> SocketCanStats {
        SocketCanStats {
            echoes_dropped: self.echo.dropped(),
            ..self.stats
        }
    }

    fn io_error(&self, op: &str, e: &io::Error) -> ControllerError {
        ControllerError::Crashed(format!("SocketCAN interface `{}`: {op}: {e}", self.iface))
    }
}

impl Controller for SocketCanDut {
    fn info(&self) -> DutInfo {
        DutInfo {
            name: format!("socketcan:{}", self.iface),
            transport: format!("SocketCAN ({})", self.iface),
            version: None,
        }
    }

    /// In real time each frame read is stamped with the time the kernel received it
    /// (`SO_TIMESTAMPNS`; the step's time when the kernel gave none), before the poll.
    fn step(
        &mut self,
        now: SimTime,
        rx: &[TimedFrame],
        tx: &mut Outbox,
    ) -> Result<Step, ControllerError> {
        if let Mode::Lockstep { timeout } = self.mode {
            self.lockstep(timeout, rx, tx)?;
            return Ok(Step::ON_TIME);
        }
        self.pending.extend(rx.iter().map(|f| f.frame));
        while let Some(f) = self.pending.front().copied() {
            match self.sock.write_frame(&to_socketcan(&f)) {
                Ok(()) => {
                    self.pending.pop_front();
                    self.echo.sent(&f);
                    self.stats.written += 1;
                }
                Err(e) if would_block(&e) => {
                    self.stats.deferred_writes += 1;
                    break;
                }
                Err(e) => return Err(self.io_error("write", &e)),
            }
        }
        if self.pending.len() > Self::MAX_PENDING {
            return Err(ControllerError::Crashed(format!(
                "SocketCAN interface `{}`: {} frames waiting for a full transmit queue (is another node on the bus? bus-off?)",
                self.iface,
                self.pending.len()
            )));
        }
        let called = std::time::SystemTime::now();
        loop {
            match self.sock.read_frame_with_timestamps() {
                Ok((f, stamps)) => match from_socketcan(&f) {
                    Some(frame) if self.echo.accept(&frame) => {
                        self.stats.read += 1;
                        let age = stamps
                            .socket
                            .and_then(|t| called.duration_since(t).ok())
                            .unwrap_or_default();
                        tx.push_sent(frame, now.saturating_sub(SimTime::from_duration(age)));
                    }
                    Some(_) => {}
                    None => self.stats.error_frames += 1,
                },
                Err(e) if would_block(&e) => break,
                Err(e) => return Err(self.io_error("read", &e)),
            }
        }
        Ok(Step::ON_TIME)
    }

    /// In real time the node runs on its own clock, polled every
    /// [`REALTIME_POLL`](super::REALTIME_POLL).
    fn capabilities(&self) -> Capabilities {
        Capabilities {
            own_clock: match self.mode {
                Mode::RealTime => Some(super::REALTIME_POLL),
                Mode::Lockstep { .. } => None,
            },
            ..super::capabilities::SOCKETCAN
        }
    }
}

/// What [`run_controller_on_socketcan`] did.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct RunnerStats {
    /// Controller steps taken.
    pub steps: u64,
    /// Frames received and handed to the controller.
    pub frames_in: u64,
    /// Frames the controller sent.
    pub frames_out: u64,
    /// Own frames that came back and were dropped.
    pub echoes_dropped: u64,
    /// Steps that started a whole period or more late (skipped periods are not made up).
    pub overruns: u64,
    /// The latest a step started after its scheduled time, s.
    pub max_lateness_s: f64,
}

/// Runs `ctrl` against `iface` for `duration` in real time: every `period` on the wall clock it
/// is stepped with the frames that arrived since its previous step (each stamped with its
/// arrival time since the start), and the frames it sends are written to the interface.
///
/// The controller's clock is the wall clock since the call started. A step that starts a whole
/// period late counts as an overrun and the schedule moves on (no burst of catch-up steps), as a
/// firmware loop does. The tokio timer has a resolution of about 1 ms.
pub fn run_controller_on_socketcan(
    ctrl: &mut dyn Controller,
    iface: &str,
    duration: Duration,
    period: Duration,
) -> Result<RunnerStats, SocketCanError> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_io()
        .enable_time()
        .build()
        .map_err(|source| SocketCanError::Io {
            iface: iface.into(),
            op: "start the tokio runtime",
            source,
        })?;
    rt.block_on(run_async(ctrl, iface, duration, period))
}

async fn run_async(
    ctrl: &mut dyn Controller,
    iface: &str,
    duration: Duration,
    period: Duration,
) -> Result<RunnerStats, SocketCanError> {
    use tokio::time::{sleep_until, Instant};
    let io_err = |op: &'static str| {
        let iface = iface.to_string();
        move |source| SocketCanError::Io { iface, op, source }
    };
    let sock = socketcan::tokio::CanSocket::open(iface).map_err(|source| SocketCanError::Open {
        iface: iface.into(),
        source,
    })?;
    sock.set_recv_own_msgs(false)
        .map_err(io_err("set CAN_RAW_RECV_OWN_MSGS"))?;
    sock.set_loopback(true)
        .map_err(io_err("set CAN_RAW_LOOPBACK"))?;
    let period = period.max(Duration::from_micros(100));
    let start = Instant::now();
    let end = start + duration;
    let mut next = start;
    let mut inbox: Vec<TimedFrame> = Vec::new();
    let mut outbox = Outbox::new();
    let mut echo = EchoFilter::default();
    let mut stats = RunnerStats::default();
    let since_start = |t: Instant| SimTime::from_nanos((t - start).as_nanos() as u64);
    while next < end {
        tokio::select! {
            biased;
            _ = sleep_until(next) => {
                let woke = Instant::now();
                let late = woke - next;
                stats.max_lateness_s = stats.max_lateness_s.max(late.as_secs_f64());
                let t = since_start(woke);
                outbox.begin(t);
                // The controller's overrun is its own business here: the runner is on the
                // wall clock.
                ctrl.step(t, &inbox, &mut outbox)
                    .map_err(|source| SocketCanError::Controller { iface: iface.into(), source })?;
                stats.steps += 1;
                stats.frames_in += inbox.len() as u64;
                inbox.clear();
                for f in outbox.frames() {
                    sock.write_frame(to_socketcan(f)).await.map_err(io_err("write"))?;
                    echo.sent(f);
                    stats.frames_out += 1;
                }
                next += period;
                let now = Instant::now();
                while next + period <= now {
                    next += period;
                    stats.overruns += 1;
                }
            }
            r = sock.read_frame() => {
                let f = r.map_err(io_err("read"))?;
                if let Some(frame) = from_socketcan(&f) {
                    if echo.accept(&frame) {
                        inbox.push(TimedFrame { t: since_start(Instant::now()), frame });
                    }
                }
            }
        }
    }
    stats.echoes_dropped = echo.dropped();
    Ok(stats)
}

impl Drop for SocketCanDut {
    /// In lockstep, tells the controller the trial is over (not answered; best effort).
    fn drop(&mut self) {
        if matches!(self.mode, Mode::Lockstep { .. }) {
            let end = sync_frame(self.sync.sync, self.tick, self.trial, FLAG_TRIAL_OVER);
            let _ = self.write_until(&end, Instant::now() + Duration::from_millis(100));
        }
    }
}

/// Runs `ctrl` against `iface` in lockstep with a harness's [`SocketCanDut`] in
/// [`Mode::Lockstep`], for one trial: the frames before each `HarnessSync` are that tick's
/// inbox; at `HarnessSync` tick k the controller is stepped at `phase + k·period` (over a CAN
/// interface the controller knows virtual time only by counting ticks, so the scenario's loop
/// must have no jitter for it to match the harness's clock), and its frames go out followed by
/// `DutSyncAck` k. Returns at `HarnessSync` with the trial-over flag; an error when nothing at
/// all arrives for `idle`.
pub fn run_controller_on_socketcan_lockstep(
    ctrl: &mut dyn Controller,
    iface: &str,
    period: Duration,
    phase: Duration,
    sync: SyncIds,
    idle: Duration,
) -> Result<RunnerStats, SocketCanError> {
    let sock = open_socket(iface, false)?;
    let io_err = |op: &'static str| {
        let iface = iface.to_string();
        move |source| SocketCanError::Io { iface, op, source }
    };
    sock.set_read_timeout(idle)
        .map_err(io_err("set the read timeout"))?;
    let mut inbox: Vec<TimedFrame> = Vec::new();
    let mut outbox = Outbox::new();
    let mut echo = EchoFilter::default();
    let mut stats = RunnerStats::default();
    let mut now = SimTime::ZERO;
    loop {
        let f = match sock.read_frame() {
            Ok(f) => f,
            Err(e) if would_block(&e) || e.kind() == io::ErrorKind::TimedOut => {
                return Err(SocketCanError::Io {
                    iface: iface.into(),
                    op: "wait for HarnessSync (nothing arrived)",
                    source: e,
                })
            }
            Err(e) => return Err(io_err("read")(e)),
        };
        let Some(frame) = from_socketcan(&f) else {
            continue;
        };
        if frame.id() != sync.sync {
            if echo.accept(&frame) {
                inbox.push(TimedFrame { t: now, frame });
            }
            continue;
        }
        let (Some(k), Some(&flags)) = (ack_tick(&frame), frame.data().get(6)) else {
            continue; // not a HarnessSync this side understands
        };
        if flags & FLAG_TRIAL_OVER != 0 {
            break;
        }
        now = SimTime::from_duration(phase)
            + SimTime::from_duration(period).saturating_mul(u64::from(k));
        outbox.begin(now);
        ctrl.step(now, &inbox, &mut outbox)
            .map_err(|source| SocketCanError::Controller {
                iface: iface.into(),
                source,
            })?;
        stats.steps += 1;
        stats.frames_in += inbox.len() as u64;
        inbox.clear();
        for out in outbox
            .frames()
            .chain(std::iter::once(&ack_frame(sync.ack, k)))
        {
            sock.write_frame_insist(&to_socketcan(out))
                .map_err(io_err("write"))?;
            echo.sent(out);
        }
        stats.frames_out += outbox.len() as u64;
    }
    stats.echoes_dropped = echo.dropped();
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hilbench_core::ExtendedId;

    #[test]
    fn frames_convert_both_ways() {
        let ext = ExtendedId::new(0x1abc_def0).expect("29 bits");
        for f in [
            CanFrame::standard(0x20, &[0x38, 0x04]).expect("frame"),
            CanFrame::standard(0x7ff, &[]).expect("frame"),
            CanFrame::new(ext, &[1, 2, 3, 4, 5, 6, 7, 8]).expect("frame"),
            CanFrame::new_remote(ext, 4).expect("frame"),
        ] {
            let s = to_socketcan(&f);
            assert_eq!(s.is_extended(), f.is_extended());
            assert_eq!(s.is_remote_frame(), f.is_remote_frame());
            assert_eq!(from_socketcan(&s), Some(f));
        }
    }

    #[test]
    fn error_frames_are_not_traffic() {
        let e = socketcan::CanFrame::Error(
            socketcan::CanErrorFrame::new_error(0x004, &[0; 8]).expect("error frame"),
        );
        assert_eq!(from_socketcan(&e), None);
    }

    #[test]
    fn the_echo_filter_drops_own_frames_once_and_keeps_the_rest() {
        let mut echo = EchoFilter::default();
        let a = CanFrame::standard(0x100, &[1, 2]).expect("frame");
        let b = CanFrame::standard(0x100, &[1, 3]).expect("frame");
        let c = CanFrame::standard(0x20, &[1, 2]).expect("frame");
        echo.sent(&a);
        echo.sent(&a);
        assert!(echo.accept(&b), "other data");
        assert!(echo.accept(&c), "other id");
        assert!(!echo.accept(&a));
        assert!(!echo.accept(&a));
        assert!(echo.accept(&a), "each send is echoed at most once");
        assert_eq!(echo.dropped(), 2);
        // The window is bounded: the oldest sends are forgotten.
        for k in 0..EchoFilter::WINDOW as u16 + 1 {
            echo.sent(&CanFrame::standard(0x200, &k.to_le_bytes()).expect("frame"));
        }
        assert!(echo.accept(&CanFrame::standard(0x200, &0u16.to_le_bytes()).expect("frame")));
        assert!(!echo.accept(&CanFrame::standard(0x200, &1u16.to_le_bytes()).expect("frame")));
    }

    /// Without the interface (or, as here, without CAN in the kernel) opening is an error that
    /// names the interface, never a panic.
    #[test]
    fn a_missing_interface_is_a_clear_error() {
        match SocketCanDut::open("hbnosuch0", Mode::RealTime) {
            Err(e @ SocketCanError::Open { .. }) => {
                assert!(e.to_string().contains("hbnosuch0"), "{e}")
            }
            other => panic!("{other:?}"),
        }
    }
}
