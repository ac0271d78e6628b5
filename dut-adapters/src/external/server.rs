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
    CanFrame, Capabilities, Controller, ControllerError, DutInfo, Frame, SimTime, TimedFrame,
};
use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TryRecvError};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, OnceLock};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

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

/// One item of a client's outgoing queue.
#[derive(Clone, Debug)]
enum Out {
    Frame(CanFrame, Stamp),
    Text(String),
}

/// A client's bounded outgoing queue.
#[derive(Debug)]
struct OutQueue {
    inner: Mutex<QueueInner>,
    ready: Condvar,
    cap: usize,
}

#[derive(Debug, Default)]
struct QueueInner {
    items: VecDeque<Out>,
    closed: bool,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panicking client thread cannot leave these structures inconsistent (each update is one
    // push or pop), so a poisoned lock is still usable.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl OutQueue {
    fn new(cap: usize) -> Self {
        OutQueue {
            inner: Mutex::new(QueueInner::default()),
            ready: Condvar::new(),
            cap: cap.max(1),
        }
    }

    /// Queues `items`, dropping the oldest when full; returns how many were dropped.
    fn push_lossy(&self, items: &[Out]) -> u64 {
        let mut q = lock(&self.inner);
        let mut dropped = 0;
        for it in items {
            if q.items.len() >= self.cap {
                q.items.pop_front();
                dropped += 1;
            }
            q.items.push_back(it.clone());
        }
        drop(q);
        self.ready.notify_one();
        dropped
    }

    /// Queues all of `items` or none; `Err(queued)` when they do not fit.
    fn push_all(&self, items: &[Out]) -> Result<(), usize> {
        let mut q = lock(&self.inner);
        if q.items.len() + items.len() > self.cap {
            return Err(q.items.len());
        }
        q.items.extend(items.iter().cloned());
        drop(q);
        self.ready.notify_one();
        Ok(())
    }

    fn close(&self) {
        lock(&self.inner).closed = true;
        self.ready.notify_all();
    }

    /// Waits for items and moves them all into `into`; `false` once closed and empty.
    fn pop_all(&self, into: &mut Vec<Out>) -> bool {
        let mut q = lock(&self.inner);
        loop {
            if !q.items.is_empty() {
                into.extend(q.items.drain(..));
                return true;
            }
            if q.closed {
                return false;
            }
            q = self.ready.wait(q).unwrap_or_else(|p| p.into_inner());
        }
    }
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
            tx_ages: Vec::new(),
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
        for (_, s) in lock(&self.shared.streams).drain(..) {
            let _ = s.shutdown(Shutdown::Both);
        }
        // Dropping the DUT's receiver unblocks its reader.
        if let Some(link) = lock(&self.shared.dut).take() {
            link.queue.close();
        }
        for (_, q) in lock(&self.shared.observers).drain(..) {
            q.close();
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

/// Releases a client's slot however its thread ends.
struct ClientGuard {
    shared: Arc<Shared>,
    id: u64,
}

impl Drop for ClientGuard {
    fn drop(&mut self) {
        lock(&self.shared.streams).retain(|(i, _)| *i != self.id);
        lock(&self.shared.observers).retain(|(i, _)| *i != self.id);
        self.shared.active.fetch_sub(1, Ordering::AcqRel);
    }
}

/// Where a client is in the handshake.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
enum Phase {
    NoBus,
    Bus,
}

/// The wait after a client's `< rawmode >` → `< ok >` before its first frame, so that the
/// `< ok >` arrives alone (python-can compares that read with `< ok >` exactly).
const SETTLE: Duration = Duration::from_millis(20);

fn send_error(shared: &Shared, stream: &mut TcpStream, text: &str) -> io::Result<()> {
    shared.counters.errors_sent.fetch_add(1, Ordering::Relaxed);
    stream.write_all(error_element(text).as_bytes())
}

fn serve_client(shared: &Arc<Shared>, mut stream: TcpStream, id: u64) {
    let Ok(peer) = stream.peer_addr() else {
        return;
    };
    if stream.write_all(HI.as_bytes()).is_err() {
        return;
    }
    let mut framer = Framer::new(shared.cfg.max_line);
    let mut chunks: Vec<Chunk> = Vec::new();
    let mut buf = [0u8; 4096];
    let deadline = Instant::now() + shared.cfg.handshake_timeout;
    let mut phase = Phase::NoBus;
    // The handshake: everything up to `< rawmode >`.
    let pending = 'handshake: loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() || stream.set_read_timeout(Some(left)).is_err() {
            shared
                .counters
                .handshake_timeouts
                .fetch_add(1, Ordering::Relaxed);
            let _ = send_error(
                shared,
                &mut stream,
                &format!(
                    "handshake timeout: no rawmode within {:.1} s",
                    shared.cfg.handshake_timeout.as_secs_f64()
                ),
            );
            return;
        }
        let n = match stream.read(&mut buf) {
            Ok(0) => return,
            Ok(n) => {
                quickack(&stream);
                n
            }
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) =>
            {
                continue
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(_) => return,
        };
        framer.push(&buf[..n], &mut chunks);
        let mut batch = std::mem::take(&mut chunks).into_iter();
        while let Some(chunk) = batch.next() {
            let reply: Result<(), io::Error> = match &chunk {
                Chunk::Bad(m) => send_error(shared, &mut stream, m),
                Chunk::Element(e) => match parse_command(e) {
                    Err(err) => send_error(
                        shared,
                        &mut stream,
                        &format!("{err} in `{}`", truncate(e, 60)),
                    ),
                    Ok(Command::Open(ch)) if phase == Phase::NoBus => {
                        if ch == shared.cfg.channel {
                            phase = Phase::Bus;
                            stream.write_all(OK.as_bytes())
                        } else {
                            // As the daemon: refuse and close.
                            let _ = send_error(
                                shared,
                                &mut stream,
                                &format!(
                                    "could not open bus `{}` (this server has `{}`)",
                                    truncate(&ch, 32),
                                    shared.cfg.channel
                                ),
                            );
                            return;
                        }
                    }
                    Ok(Command::Open(_)) => send_error(shared, &mut stream, "bus already open"),
                    Ok(Command::RawMode) if phase == Phase::Bus => {
                        if stream.write_all(OK.as_bytes()).is_err() {
                            return;
                        }
                        break 'handshake batch.collect::<Vec<_>>();
                    }
                    Ok(Command::RawMode) => {
                        send_error(shared, &mut stream, "open a bus first (open CHANNEL)")
                    }
                    Ok(Command::OtherMode(m)) => send_error(
                        shared,
                        &mut stream,
                        &format!("{m} is not supported: this server offers rawmode only"),
                    ),
                    Ok(Command::Echo) => stream.write_all(ECHO.as_bytes()),
                    Ok(Command::Send(_)) => send_error(
                        shared,
                        &mut stream,
                        "send before rawmode: open a bus and enter raw mode first",
                    ),
                    Ok(Command::Unknown(v)) => {
                        send_error(shared, &mut stream, &format!("unknown command `{v}`"))
                    }
                },
            };
            if reply.is_err() {
                return;
            }
        }
    };
    if stream.set_read_timeout(None).is_err() {
        return;
    }
    raw_mode(shared, stream, id, peer, framer, pending);
}

/// The client's role once in raw mode.
enum Role {
    Dut {
        events: SyncSender<DutEvent>,
        alive: Arc<AtomicBool>,
    },
    Observer,
}

fn raw_mode(
    shared: &Arc<Shared>,
    mut stream: TcpStream,
    id: u64,
    peer: SocketAddr,
    mut framer: Framer,
    mut chunks: Vec<Chunk>,
) {
    let queue = Arc::new(OutQueue::new(shared.cfg.queue_frames));
    let role = {
        let mut dut = lock(&shared.dut);
        let free = dut
            .as_ref()
            .is_none_or(|l| !l.alive.load(Ordering::Acquire));
        if free {
            let (tx, rx) = mpsc::sync_channel(shared.cfg.queue_frames.max(1));
            let alive = Arc::new(AtomicBool::new(true));
            *dut = Some(DutLink {
                peer,
                events: rx,
                queue: Arc::clone(&queue),
                alive: Arc::clone(&alive),
            });
            shared.dut_ready.notify_all();
            Role::Dut { events: tx, alive }
        } else {
            lock(&shared.observers).push((id, Arc::clone(&queue)));
            Role::Observer
        }
    };
    let writer = match stream.try_clone() {
        Ok(w) => {
            let q = Arc::clone(&queue);
            thread::Builder::new()
                .name(format!("socketcand-writer-{id}"))
                .spawn(move || write_loop(w, &q))
                .ok()
        }
        Err(_) => None,
    };
    if writer.is_some() {
        let mut buf = [0u8; 4096];
        'read: loop {
            for chunk in chunks.drain(..) {
                if !handle_raw(shared, &role, &queue, chunk) {
                    break 'read;
                }
            }
            match stream.read(&mut buf) {
                Ok(0) => break,
                Ok(n) => {
                    quickack(&stream);
                    framer.push(&buf[..n], &mut chunks)
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(_) => break,
            }
        }
    }
    if let Role::Dut { alive, .. } = &role {
        alive.store(false, Ordering::Release);
    }
    // The sender is dropped here too: the engine sees the channel disconnect.
    drop(role);
    queue.close();
    let _ = stream.shutdown(Shutdown::Both);
    if let Some(w) = writer {
        let _ = w.join();
    }
}

/// One element in raw mode; `false` when the client must be dropped (the engine is gone).
fn handle_raw(shared: &Shared, role: &Role, queue: &OutQueue, chunk: Chunk) -> bool {
    let error = |text: String| {
        shared.counters.errors_sent.fetch_add(1, Ordering::Relaxed);
        queue.push_lossy(&[Out::Text(error_element(&text))]);
        text
    };
    let bad = match chunk {
        Chunk::Bad(m) => Some(error(m)),
        Chunk::Element(e) => match parse_command(&e) {
            Err(err) => Some(error(format!("{err} in `{}`", truncate(&e, 60)))),
            Ok(Command::Send(frame)) => match role {
                Role::Dut { events, .. } => {
                    return events.send(DutEvent::Frame(frame, Instant::now())).is_ok();
                }
                Role::Observer => {
                    error(
                        "read-only observer: the first client in raw mode is the DUT; frames \
                         from others are not sent"
                            .into(),
                    );
                    None
                }
            },
            Ok(Command::Echo) => {
                queue.push_lossy(&[Out::Text(ECHO.into())]);
                None
            }
            Ok(Command::RawMode) => {
                queue.push_lossy(&[Out::Text(OK.into())]);
                None
            }
            Ok(Command::Open(_)) => Some(error("bus already open".into())),
            Ok(Command::OtherMode(m)) => Some(error(format!(
                "{m} is not supported: this server offers rawmode only"
            ))),
            Ok(Command::Unknown(v)) => Some(error(format!("unknown command `{v}`"))),
        },
    };
    match (bad, role) {
        (Some(text), Role::Dut { events, .. }) => events.send(DutEvent::Bad(text)).is_ok(),
        _ => true,
    }
}

/// Acknowledges at once rather than after the delayed-ACK timeout, as the socketcand daemon
/// does after every read and write: a client that writes several small elements without
/// `TCP_NODELAY` (python-can's default) would otherwise wait ~40 ms per element (Nagle). Not
/// sticky in Linux, so it is set again after each read.
fn quickack(stream: &TcpStream) {
    #[cfg(target_os = "linux")]
    {
        let _ = socket2::SockRef::from(stream).set_tcp_quickack(true);
    }
    #[cfg(not(target_os = "linux"))]
    let _ = stream;
}

fn write_loop(mut stream: TcpStream, queue: &OutQueue) {
    thread::sleep(SETTLE);
    let mut batch = Vec::new();
    let mut text = String::with_capacity(4096);
    while queue.pop_all(&mut batch) {
        text.clear();
        for item in batch.drain(..) {
            match item {
                Out::Frame(f, stamp) => format_frame(&f, stamp, &mut text),
                Out::Text(t) => text.push_str(&t),
            }
        }
        if stream.write_all(text.as_bytes()).is_err() {
            break;
        }
        quickack(&stream);
    }
    let _ = stream.shutdown(Shutdown::Both);
}

/// The socketcand DUT as a [`Controller`], for one trial.
///
/// In lockstep, dropping it sends one last `HarnessSync` with [`FLAG_TRIAL_OVER`] (tick = the
/// number of steps taken), which the DUT must not answer.
#[derive(Debug)]
pub struct SocketcandDut {
    shared: Arc<Shared>,
    mode: Mode,
    trial: u32,
    sync: SyncIds,
    tick: u32,
    last_now: SimTime,
    to_dut: Vec<Out>,
    from_dut: Vec<Out>,
    /// Real time: how long before the last step each of its frames was read off the socket.
    tx_ages: Vec<SimTime>,
}

fn no_dut() -> ControllerError {
    ControllerError::Crashed(
        "no socketcand client is connected as the DUT (the CLI waits for one before trial 0)"
            .into(),
    )
}

fn disconnected() -> ControllerError {
    ControllerError::Crashed("socketcand client disconnected".into())
}

impl SocketcandDut {
    /// Steps taken so far in this trial (the next tick number).
    pub fn tick(&self) -> u32 {
        self.tick
    }

    fn lockstep(
        &mut self,
        timeout: Duration,
        now: SimTime,
        rx: &[TimedFrame],
        tx: &mut Vec<CanFrame>,
    ) -> Result<(), ControllerError> {
        let shared = Arc::clone(&self.shared);
        let mut guard = lock(&shared.dut);
        let Some(link) = guard.as_mut() else {
            return Err(no_dut());
        };
        let k = self.tick;
        if k == 0 {
            // Whatever the DUT sent after the previous trial's last ack belongs to no tick.
            // Bounded: a client that keeps flooding cannot hold the harness here.
            for _ in 0..=shared.cfg.queue_frames {
                match link.events.try_recv() {
                    Ok(DutEvent::Frame(..)) => {}
                    Ok(DutEvent::Bad(m)) => return Err(ControllerError::Protocol(m)),
                    Err(TryRecvError::Empty) => break,
                    Err(TryRecvError::Disconnected) => {
                        *guard = None;
                        return Err(disconnected());
                    }
                }
            }
        }
        self.to_dut.clear();
        self.to_dut
            .extend(rx.iter().map(|f| Out::Frame(f.frame, Stamp::from_sim(f.t))));
        let flags = if k == 0 { FLAG_FIRST_TICK } else { 0 };
        self.to_dut.push(Out::Frame(
            sync_frame(self.sync.sync, k, self.trial, flags),
            Stamp::from_sim(now),
        ));
        if let Err(queued) = link.queue.push_all(&self.to_dut) {
            return Err(ControllerError::Protocol(format!(
                "the DUT's socketcand queue is full at tick {k} ({queued} frames unread, {} to \
                 send, capacity {}): it answered earlier ticks without reading their frames",
                self.to_dut.len(),
                link.queue.cap
            )));
        }
        shared.broadcast(&self.to_dut);
        let start = tx.len();
        let deadline = Instant::now() + timeout;
        let mut other_ack = None;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if shared.stopped() {
                tx.truncate(start);
                return Err(ControllerError::Interrupted(format!(
                    "waiting for the DutSyncAck for tick {k} of trial {}",
                    self.trial
                )));
            }
            match link.events.recv_timeout(left.min(STOP_POLL)) {
                Err(RecvTimeoutError::Timeout) if !left.is_zero() => {}
                Ok(DutEvent::Frame(f, _)) if f.id() == self.sync.ack => {
                    match received_ack_tick(&f, k)? {
                        t if t == k => break,
                        // A stale ack (or one for another tick) is ignored.
                        t => other_ack = Some(t),
                    }
                }
                Ok(DutEvent::Frame(_, _)) if tx.len() - start >= MAX_FRAMES_PER_STEP => {
                    tx.truncate(start);
                    return Err(ControllerError::Flood(format!(
                        "the socketcand client sent more than {MAX_FRAMES_PER_STEP} frames at \
                         tick {k} of trial {} without its DutSyncAck (the limit per step)",
                        self.trial
                    )));
                }
                Ok(DutEvent::Frame(f, _)) => tx.push(f),
                Ok(DutEvent::Bad(m)) => return Err(ControllerError::Protocol(m)),
                Err(RecvTimeoutError::Timeout) => {
                    let seen = other_ack
                        .map(|t| format!(" (the last DutSyncAck seen was for tick {t})"))
                        .unwrap_or_default();
                    return Err(ControllerError::TimedOut(format!(
                        "no DutSyncAck for tick {k} of trial {} within {} ms{seen}",
                        self.trial,
                        timeout.as_millis()
                    )));
                }
                Err(RecvTimeoutError::Disconnected) => {
                    *guard = None;
                    return Err(disconnected());
                }
            }
        }
        drop(guard);
        self.tick = self.tick.wrapping_add(1);
        self.from_dut.clear();
        let stamp = Stamp::from_sim(now);
        self.from_dut
            .extend(tx[start..].iter().map(|f| Out::Frame(*f, stamp)));
        self.from_dut.push(Out::Frame(
            super::ack_frame(self.sync.ack, k),
            Stamp::from_sim(now),
        ));
        shared.broadcast(&self.from_dut);
        Ok(())
    }

    fn realtime(
        &mut self,
        rx: &[TimedFrame],
        tx: &mut Vec<CanFrame>,
    ) -> Result<(), ControllerError> {
        let shared = Arc::clone(&self.shared);
        let mut guard = lock(&shared.dut);
        let Some(link) = guard.as_mut() else {
            return Err(no_dut());
        };
        let stamp = Stamp::now();
        self.to_dut.clear();
        self.to_dut
            .extend(rx.iter().map(|f| Out::Frame(f.frame, stamp)));
        let dropped = link.queue.push_lossy(&self.to_dut);
        if dropped > 0 {
            shared
                .counters
                .dut_drops
                .fetch_add(dropped, Ordering::Relaxed);
        }
        let start = tx.len();
        let called = Instant::now();
        self.tx_ages.clear();
        loop {
            match link.events.try_recv() {
                Ok(DutEvent::Frame(f, read)) => {
                    tx.push(f);
                    self.tx_ages.push(SimTime::from_duration(
                        called.saturating_duration_since(read),
                    ));
                }
                Ok(DutEvent::Bad(m)) => return Err(ControllerError::Protocol(m)),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    *guard = None;
                    return Err(disconnected());
                }
            }
        }
        drop(guard);
        self.tick = self.tick.wrapping_add(1);
        shared.broadcast(&self.to_dut);
        self.from_dut.clear();
        self.from_dut
            .extend(tx[start..].iter().map(|f| Out::Frame(*f, stamp)));
        shared.broadcast(&self.from_dut);
        Ok(())
    }
}

impl Controller for SocketcandDut {
    fn info(&self) -> DutInfo {
        let peer = lock(&self.shared.dut).as_ref().map(|l| l.peer);
        DutInfo {
            name: match peer {
                Some(p) => format!("socketcand client {p}"),
                None => "socketcand client (not connected)".into(),
            },
            transport: match self.mode {
                Mode::Lockstep { .. } => "socketcand (lockstep)",
                Mode::Realtime => "socketcand (real time)",
            }
            .into(),
            version: None,
        }
    }

    fn step(
        &mut self,
        now: SimTime,
        rx: &[TimedFrame],
        tx: &mut Vec<CanFrame>,
    ) -> Result<(), ControllerError> {
        self.last_now = now;
        match self.mode {
            Mode::Lockstep { timeout } => self.lockstep(timeout, now, rx, tx),
            Mode::Realtime => self.realtime(rx, tx),
        }
    }

    fn capabilities(&self) -> Capabilities {
        Capabilities {
            lockstep: true,
            realtime: true,
            bus_faults: true,
        }
    }

    fn tx_age(&self, k: usize) -> SimTime {
        self.tx_ages.get(k).copied().unwrap_or(SimTime::ZERO)
    }

    fn poll_period(&self) -> Option<SimTime> {
        match self.mode {
            Mode::Lockstep { .. } => None,
            Mode::Realtime => Some(super::REALTIME_POLL),
        }
    }
}

impl Drop for SocketcandDut {
    fn drop(&mut self) {
        if !matches!(self.mode, Mode::Lockstep { .. }) {
            return;
        }
        let end = [Out::Frame(
            sync_frame(self.sync.sync, self.tick, self.trial, FLAG_TRIAL_OVER),
            Stamp::from_sim(self.last_now),
        )];
        if let Some(link) = lock(&self.shared.dut).as_ref() {
            link.queue.push_lossy(&end);
        }
        self.shared.broadcast(&end);
    }
}
