//! One client: the handshake, raw mode, and the writer draining its queue into the socket.

use super::*;

/// Releases a client's slot however its thread ends.
pub(super) struct ClientGuard {
    pub(super) shared: Arc<Shared>,
    pub(super) id: u64,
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
pub(super) enum Phase {
    NoBus,
    Bus,
}

/// The wait after a client's `< rawmode >` → `< ok >` before its first frame, so that the
/// `< ok >` arrives alone (python-can compares that read with `< ok >` exactly).
const SETTLE: Duration = Duration::from_millis(20);

pub(super) fn send_error(shared: &Shared, stream: &mut TcpStream, text: &str) -> io::Result<()> {
    shared.counters.errors_sent.fetch_add(1, Ordering::Relaxed);
    stream.write_all(error_element(text).as_bytes())
}

pub(super) fn serve_client(shared: &Arc<Shared>, mut stream: TcpStream, id: u64) {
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
pub(super) enum Role {
    Dut {
        events: SyncSender<DutEvent>,
        alive: Arc<AtomicBool>,
    },
    Observer,
}

pub(super) fn raw_mode(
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
    if writer.is_none() {
        queue.mark_written();
    }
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
pub(super) fn handle_raw(shared: &Shared, role: &Role, queue: &OutQueue, chunk: Chunk) -> bool {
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
pub(super) fn quickack(stream: &TcpStream) {
    #[cfg(target_os = "linux")]
    {
        let _ = socket2::SockRef::from(stream).set_tcp_quickack(true);
    }
    #[cfg(not(target_os = "linux"))]
    let _ = stream;
}

pub(super) fn write_loop(mut stream: TcpStream, queue: &OutQueue) {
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
    queue.mark_written();
}
