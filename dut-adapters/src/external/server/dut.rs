//! The controller the engine steps: the DUT client at the other end of the server.

use super::*;

/// The socketcand DUT as a [`Controller`], for one trial.
///
/// In lockstep, dropping it sends one last `HarnessSync` with [`FLAG_TRIAL_OVER`] (tick = the
/// number of steps taken), which the DUT must not answer.
#[derive(Debug)]
pub struct SocketcandDut {
    pub(super) shared: Arc<Shared>,
    pub(super) mode: Mode,
    pub(super) trial: u32,
    pub(super) sync: SyncIds,
    pub(super) tick: u32,
    pub(super) last_now: SimTime,
    pub(super) to_dut: Vec<Out>,
    pub(super) from_dut: Vec<Out>,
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
        tx: &mut Outbox,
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
        self.from_dut.extend(
            tx.sent()[start..]
                .iter()
                .map(|(f, _)| Out::Frame(*f, stamp)),
        );
        self.from_dut.push(Out::Frame(
            crate::external::ack_frame(self.sync.ack, k),
            Stamp::from_sim(now),
        ));
        shared.broadcast(&self.from_dut);
        Ok(())
    }

    /// Real time: each frame is stamped with the time it was read off the socket, before the
    /// step that collects it.
    fn realtime(
        &mut self,
        now: SimTime,
        rx: &[TimedFrame],
        tx: &mut Outbox,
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
        loop {
            match link.events.try_recv() {
                Ok(DutEvent::Frame(f, read)) => {
                    let age = SimTime::from_duration(called.saturating_duration_since(read));
                    tx.push_sent(f, now.saturating_sub(age));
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
        self.from_dut.extend(
            tx.sent()[start..]
                .iter()
                .map(|(f, _)| Out::Frame(*f, stamp)),
        );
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
        tx: &mut Outbox,
    ) -> Result<Step, ControllerError> {
        self.last_now = now;
        match self.mode {
            Mode::Lockstep { timeout } => self.lockstep(timeout, now, rx, tx)?,
            Mode::Realtime => self.realtime(now, rx, tx)?,
        }
        Ok(Step::ON_TIME)
    }

    /// In real time the client runs on its own clock, polled every
    /// [`REALTIME_POLL`](crate::external::REALTIME_POLL).
    fn capabilities(&self) -> Capabilities {
        Capabilities {
            own_clock: match self.mode {
                Mode::Lockstep { .. } => None,
                Mode::Realtime => Some(crate::external::REALTIME_POLL),
            },
            ..crate::external::capabilities::SOCKETCAND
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
