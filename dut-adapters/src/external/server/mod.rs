//! The socketcand-compatible TCP server and the controller it gives the engine.
//!
//! [`SocketcandServer::bind`] listens (127.0.0.1:29536 by default) and serves each client on
//! its own thread: `< hi >`, `< open CHANNEL >` → `< ok >`, `< rawmode >` → `< ok >`, then raw
//! frames. The **first** client to reach raw mode is the DUT: its `< send … >` frames go to
//! the engine through [`SocketcandDut`], and it receives the rig's frames. Later clients are
//! observers: they receive every frame, both directions, and their `< send … >` is refused with
//! `< error … >`. When the DUT disconnects, the next client to reach raw mode becomes the DUT.
//!
//! Bounds, so that no client can hurt the run: at most `max_clients` connections (the excess is
//! greeted with `< error … >` and closed); elements of at most `max_line` bytes; a handshake
//! that does not reach raw mode within `handshake_timeout` is dropped; each client's outgoing
//! queue holds `queue_frames` frames, and a slow observer loses its oldest frames (counted in
//! [`ServerStats::observer_drops`]) instead of stalling the plant. Every malformed element is
//! answered with `< error … >`; one from the DUT also ends the run with
//! [`ControllerError::Protocol`] naming it.
//!
//! Threads: one acceptor, and per client a reader (handshake, then parsing) and a writer
//! (draining its queue into the socket). The engine's thread only locks, pushes and waits.

use super::socketcand::{
    error_element, format_frame, parse_command, truncate, Chunk, Command, Framer, Stamp,
    DEFAULT_PORT, ECHO, HI, OK,
};
use super::{
    received_ack_tick, sync_frame, SyncIds, FLAG_FIRST_TICK, FLAG_TRIAL_OVER, MAX_FRAMES_PER_STEP,
    STOP_POLL,
};
use hilbench_core::{
    CanFrame, Capabilities, Controller, ControllerError, DutInfo, Frame, Outbox, SimTime, Step,
    TimedFrame,
};
use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TryRecvError};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, OnceLock};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

mod client;
mod dut;
mod queue;

use client::serve_client;
use client::ClientGuard;
pub use dut::SocketcandDut;
use queue::{lock, Out, OutQueue};

/// How the server is set up.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ServerConfig {
    /// Where to listen. Default `127.0.0.1:29536` (socketcand's port, loopback only: another
    /// address only when asked).
    pub addr: SocketAddr,
    /// The one channel clients may open. Default `vcan0`.
    pub channel: String,
    /// Most simultaneous connections, handshakes included. Default 16.
    pub max_clients: usize,
    /// Longest `< … >` element accepted, bytes. Default 256 (python-can's longest classic
    /// `< send … >` is 46).
    pub max_line: usize,
    /// Capacity of each client's outgoing queue, and of the DUT's incoming one, frames.
    /// Default 4096.
    pub queue_frames: usize,
    /// How long a client may take from connecting to `< rawmode >`. Default 5 s.
    pub handshake_timeout: Duration,
}

impl Default for ServerConfig {
    fn default() -> Self {
        ServerConfig {
            addr: SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), DEFAULT_PORT),
            channel: "vcan0".into(),
            max_clients: 16,
            max_line: 256,
            queue_frames: 4096,
            handshake_timeout: Duration::from_secs(5),
        }
    }
}

/// How the DUT runs against the engine.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Each step sends tick k's frames and `HarnessSync`, then waits up to `timeout` (wall
    /// clock) for `DutSyncAck` of tick k: deterministic in virtual time.
    Lockstep {
        /// Longest wait for one tick's answer.
        timeout: Duration,
    },
    /// Each step sends its frames (wall-clock timestamps) and takes whatever the DUT sent since
    /// the previous step; never blocks.
    Realtime,
}

/// What the server has seen, for tests and the run report.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct ServerStats {
    /// Connections accepted (refused ones not included).
    pub accepted: u64,
    /// Connections refused because `max_clients` were connected.
    pub refused: u64,
    /// Clients dropped for not reaching raw mode within the handshake timeout.
    pub handshake_timeouts: u64,
    /// Malformed or refused elements answered with `< error … >`.
    pub errors_sent: u64,
    /// Frames observers lost because their queue was full.
    pub observer_drops: u64,
    /// Frames the DUT lost in real-time mode because its queue was full.
    pub dut_drops: u64,
    /// Connections now open.
    pub clients: usize,
    /// Observers now in raw mode.
    pub observers: usize,
    /// Whether a DUT is connected.
    pub dut_connected: bool,
}

/// What the DUT's reader thread hands the engine.
#[derive(Debug)]
enum DutEvent {
    /// A frame, with the moment its line was read off the socket.
    Frame(CanFrame, Instant),
    Bad(String),
}

/// The connected DUT, as the engine's side sees it.
#[derive(Debug)]
struct DutLink {
    peer: SocketAddr,
    events: Receiver<DutEvent>,
    queue: Arc<OutQueue>,
    alive: Arc<AtomicBool>,
}

#[derive(Debug, Default)]
struct Counters {
    accepted: AtomicU64,
    refused: AtomicU64,
    handshake_timeouts: AtomicU64,
    errors_sent: AtomicU64,
    observer_drops: AtomicU64,
    dut_drops: AtomicU64,
}

#[derive(Debug)]
struct Shared {
    cfg: ServerConfig,
    local: SocketAddr,
    shutdown: AtomicBool,
    active: AtomicUsize,
    next_id: AtomicU64,
    counters: Counters,
    dut: Mutex<Option<DutLink>>,
    dut_ready: Condvar,
    observers: Mutex<Vec<(u64, Arc<OutQueue>)>>,
    /// A handle on every open connection, to shut them down with the server.
    streams: Mutex<Vec<(u64, TcpStream)>>,
    /// The run's stop flag, polled by every wait on the DUT ([`SocketcandServer::stop_on`]).
    stop: OnceLock<Arc<AtomicBool>>,
}

impl Shared {
    fn stopped(&self) -> bool {
        self.stop.get().is_some_and(|s| s.load(Ordering::Relaxed))
    }
}

impl Shared {
    fn broadcast(&self, items: &[Out]) {
        if items.is_empty() {
            return;
        }
        let obs = lock(&self.observers);
        for (_, q) in obs.iter() {
            let n = q.push_lossy(items);
            if n > 0 {
                self.counters.observer_drops.fetch_add(n, Ordering::Relaxed);
            }
        }
    }
}

/// The socketcand-compatible server. Dropping it closes every connection.
#[derive(Debug)]
pub struct SocketcandServer {
    shared: Arc<Shared>,
    acceptor: Option<JoinHandle<()>>,
}

impl SocketcandServer {
    /// Binds `cfg.addr` and starts accepting clients.
    pub fn bind(cfg: ServerConfig) -> io::Result<SocketcandServer> {
        let listener = TcpListener::bind(cfg.addr)?;
        let local = listener.local_addr()?;
        let shared = Arc::new(Shared {
            cfg,
            local,
            shutdown: AtomicBool::new(false),
            active: AtomicUsize::new(0),
            next_id: AtomicU64::new(1),
            counters: Counters::default(),
            dut: Mutex::new(None),
            dut_ready: Condvar::new(),
            observers: Mutex::new(Vec::new()),
            streams: Mutex::new(Vec::new()),
            stop: OnceLock::new(),
        });
        let s = Arc::clone(&shared);
        let acceptor = thread::Builder::new()
            .name("socketcand-accept".into())
            .spawn(move || accept_loop(&s, &listener))?;
        Ok(SocketcandServer {
            shared,
            acceptor: Some(acceptor),
        })
    }

    /// The address it listens on (the port chosen when `addr` had port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.shared.local
    }

    /// The configuration it runs with.
    pub fn config(&self) -> &ServerConfig {
        &self.shared.cfg
    }

    /// Makes every wait on the DUT (for its connection, for each lockstep ack) end within
    /// [`STOP_POLL`] of `stop` being set, with [`ControllerError::Interrupted`]. Set once; a
    /// second call is ignored.
    pub fn stop_on(&self, stop: Arc<AtomicBool>) {
        let _ = self.shared.stop.set(stop);
    }

    /// Blocks until a client has completed `< open CHANNEL >` and `< rawmode >` (the DUT), or
    /// `timeout` passes ([`ControllerError::TimedOut`]).
    pub fn wait_for_dut(&self, timeout: Duration) -> Result<(), ControllerError> {
        let deadline = Instant::now() + timeout;
        let mut dut = lock(&self.shared.dut);
        loop {
            if dut
                .as_ref()
                .is_some_and(|l| l.alive.load(Ordering::Acquire))
            {
                return Ok(());
            }
            if self.shared.stopped() {
                return Err(ControllerError::Interrupted(format!(
                    "waiting for a socketcand client on {}",
                    self.shared.local
                )));
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(ControllerError::TimedOut(format!(
                    "no socketcand client opened `{}` in raw mode on {} within {:.1} s",
                    self.shared.cfg.channel,
                    self.shared.local,
                    timeout.as_secs_f64()
                )));
            }
            dut = self
                .shared
                .dut_ready
                .wait_timeout(dut, left.min(STOP_POLL))
                .map(|(g, _)| g)
                .unwrap_or_else(|p| p.into_inner().0);
        }
    }

    /// The controller for trial `trial` (the engine makes one per trial, in order).
    pub fn controller(&self, mode: Mode, trial: u32, sync: SyncIds) -> SocketcandDut {
        SocketcandDut {
            shared: Arc::clone(&self.shared),
            mode,
            trial,
            sync,
            tick: 0,
            last_now: SimTime::ZERO,
            to_dut: Vec::new(),
            from_dut: Vec::new(),
        }
    }

    /// Counters and the current connections.
    pub fn stats(&self) -> ServerStats {
        let c = &self.shared.counters;
        ServerStats {
            accepted: c.accepted.load(Ordering::Relaxed),
            refused: c.refused.load(Ordering::Relaxed),
            handshake_timeouts: c.handshake_timeouts.load(Ordering::Relaxed),
            errors_sent: c.errors_sent.load(Ordering::Relaxed),
            observer_drops: c.observer_drops.load(Ordering::Relaxed),
            dut_drops: c.dut_drops.load(Ordering::Relaxed),
            clients: self.shared.active.load(Ordering::Acquire),
            observers: lock(&self.shared.observers).len(),
            dut_connected: lock(&self.shared.dut)
                .as_ref()
                .is_some_and(|l| l.alive.load(Ordering::Acquire)),
        }
    }
}

/// How long a dropped server waits for its clients' writers to write what is queued.
const FLUSH_ON_DROP: Duration = Duration::from_millis(500);

impl Drop for SocketcandServer {
    fn drop(&mut self) {
        self.shared.shutdown.store(true, Ordering::Release);
        // Wake the acceptor with a connection of our own.
        let mut wake = self.shared.local;
        if wake.ip().is_unspecified() {
            wake.set_ip(if wake.is_ipv6() {
                IpAddr::V6(Ipv6Addr::LOCALHOST)
            } else {
                IpAddr::V4(Ipv4Addr::LOCALHOST)
            });
        }
        let _ = TcpStream::connect_timeout(&wake, Duration::from_millis(200));
        if let Some(h) = self.acceptor.take() {
            let _ = h.join();
        }
        // What is queued still goes out (the trial-over sync a dropped controller queued last,
        // an observer's last frames): each writer writes its queue and leaves, within
        // FLUSH_ON_DROP for all of them, before the connections are shut.
        let mut queues = Vec::new();
        // Dropping the DUT's receiver unblocks its reader.
        if let Some(link) = lock(&self.shared.dut).take() {
            link.queue.close();
            queues.push(link.queue);
        }
        for (_, q) in lock(&self.shared.observers).drain(..) {
            q.close();
            queues.push(q);
        }
        let deadline = Instant::now() + FLUSH_ON_DROP;
        for q in &queues {
            q.wait_written(deadline);
        }
        for (_, s) in lock(&self.shared.streams).drain(..) {
            let _ = s.shutdown(Shutdown::Both);
        }
    }
}

fn accept_loop(shared: &Arc<Shared>, listener: &TcpListener) {
    for conn in listener.incoming() {
        if shared.shutdown.load(Ordering::Acquire) {
            return;
        }
        let Ok(mut stream) = conn else {
            // EMFILE and friends: back off a little rather than spin.
            thread::sleep(Duration::from_millis(10));
            continue;
        };
        let _ = stream.set_nodelay(true);
        let n = shared.active.fetch_add(1, Ordering::AcqRel);
        if n >= shared.cfg.max_clients {
            shared.active.fetch_sub(1, Ordering::AcqRel);
            shared.counters.refused.fetch_add(1, Ordering::Relaxed);
            let _ = stream.set_write_timeout(Some(Duration::from_millis(100)));
            let _ = stream.write_all(
                error_element(&format!(
                    "too many clients ({} connected, the limit)",
                    shared.cfg.max_clients
                ))
                .as_bytes(),
            );
            let _ = stream.shutdown(Shutdown::Both);
            continue;
        }
        shared.counters.accepted.fetch_add(1, Ordering::Relaxed);
        let id = shared.next_id.fetch_add(1, Ordering::Relaxed);
        if let Ok(clone) = stream.try_clone() {
            lock(&shared.streams).push((id, clone));
        }
        let s = Arc::clone(shared);
        let spawned = thread::Builder::new()
            .name(format!("socketcand-client-{id}"))
            .spawn(move || {
                let _guard = ClientGuard {
                    shared: Arc::clone(&s),
                    id,
                };
                serve_client(&s, stream, id);
            });
        if spawned.is_err() {
            shared.active.fetch_sub(1, Ordering::AcqRel);
            lock(&shared.streams).retain(|(i, _)| *i != id);
        }
    }
}
