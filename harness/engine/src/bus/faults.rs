//! Injected bus faults ([`hilbench_core::faults`]) applied by [`SimBus`], modelled on what a
//! real classic CAN bus does (ISO 11898-1):
//!
//! * **drop**: the frame uses the bus normally, but receivers discard it (a receive overrun):
//!   it completes with [`Delivered::dropped`] set.
//! * **corrupt**: a bit error at a position uniform over the frame's stuffed length destroys the
//!   transmission. After bit `b` (0-based) the bus carries an active error flag (6 bits), the
//!   error delimiter (8) and the intermission (3): the attempt occupies `b + 1 + 17` bit times,
//!   then the frame, back at the head of its node's queue, arbitrates again. The transmitter's
//!   TEC grows by 8; each successful transmission takes 1 off (not below 0). TEC > 255: the
//!   node goes bus-off. Nothing is delivered for the attempt; the fault log records it.
//!   Simplifications: every error is signalled with an active error flag (error-passive
//!   signalling and suspend transmission are not modelled), receive error counters are not
//!   kept, and the TEC change and any bus-off take effect at the end of the error delimiter.
//! * **delay**: the frame enters its queue (and arbitration) `delay_s` after its submission.
//!   Later frames of the same id from the same node wait behind it, so one node's frames of
//!   one id are never reordered. Held frames count against the node's queue bound.
//! * **duplicate**: after the frame completes, an identical copy goes to the head of the
//!   sender's queue (as after a missed ACK); it arbitrates normally, so with no higher-priority
//!   competitor receivers get it back to back. A copy is never duplicated again.
//! * **bus_off**: the node's queue (waiting, delayed and retransmission frames) is flushed and
//!   counted in [`BusStats::flushed`]; its submissions are refused with [`BusError::BusOff`]
//!   until it recovers: after `recover_s` for a scheduled bus-off (never without it), and after
//!   128 × 11 bit times for one caused by its TEC. (ISO recovery waits for 128 occurrences of 11
//!   recessive bits; on a quiet bus that is this duration, on a busy one each interframe
//!   provides one occurrence, so this is an approximation.) TEC is 0 after recovery. A
//!   transmission the bus had already committed to when a scheduled bus-off falls due finishes.
//!
//! **Triggers.** `at_s` schedules fire on the first matching frame at or after each time, once
//! per time (one frame consumes every time it passes); the frame's time is its submission for
//! `delay` and the start of the transmission attempt otherwise. `probability` draws once per
//! evaluated rule and frame: `uniform() < p`.
//!
//! **Draw order** (one [`ComponentRng`] named `"bus.faults"`): at a submission, per frame in
//! batch order, the `delay` rules matching its id in configuration order until one fires. At each
//! commit to a transmission attempt: the matching `corrupt` rules until one fires, then one draw
//! for the bit position; otherwise the `drop` rules until one fires, then (not for a copy) the
//! `duplicate` rules until one fires. Nothing else draws, so a scenario and seed reproduce the
//! fault sequence bit for bit.

use super::bits::{bits_to_time, INTERFRAME_BITS};
use super::sim::{BusError, InFlight, NodeId, Queued, SimBus};
#[cfg(doc)]
use super::sim::{BusStats, Delivered};
pub use hilbench_core::faults::{resolve, FaultEvent, ResolvedFault, Trigger};
use hilbench_core::rng::ComponentRng;
use hilbench_core::{CanFrame, Frame, Id, SimTime};

/// Active error flag plus error delimiter, bit times.
pub const ERROR_FRAME_BITS: u32 = 6 + 8;

/// Bus time a node needs to recover from a bus-off caused by its TEC: 128 × 11 bit times.
pub const BUS_OFF_RECOVERY_BITS: u64 = 128 * 11;

/// TEC above which a node goes bus-off.
pub const TEC_BUS_OFF: u32 = 255;

#[derive(Copy, Clone, Debug, PartialEq)]
enum Action {
    Drop,
    Corrupt,
    Delay(SimTime),
    Duplicate,
}

/// A frame fault and its progress through an `at_s` schedule.
#[derive(Clone, Debug)]
struct Rule {
    action: Action,
    id: Id,
    trigger: Trigger,
    next: usize,
}

impl Rule {
    fn fires(&mut self, t: SimTime, rng: &mut ComponentRng) -> bool {
        match &self.trigger {
            Trigger::Probability(p) => rng.uniform() < *p,
            Trigger::At(times) => {
                let start = self.next;
                while times.get(self.next).is_some_and(|&at| at <= t) {
                    self.next += 1;
                }
                self.next > start
            }
        }
    }
}

/// Fault-confinement state of one node.
#[derive(Clone, Debug, Default)]
pub(super) struct NodeState {
    pub(super) tec: u32,
    pub(super) off: bool,
    recover_at: Option<SimTime>,
    /// Delayed frames of this node.
    held: usize,
    /// The frame it presents before its queue: a retransmission or a duplicate copy.
    retry: Option<Queued>,
}

#[derive(Copy, Clone, Debug)]
struct Held {
    release: SimTime,
    node: NodeId,
    frame: CanFrame,
}

/// The injector a [`SimBus`] owns when it has faults.
#[derive(Clone, Debug)]
pub(super) struct Faults {
    rng: ComponentRng,
    rules: Vec<Rule>,
    /// Scheduled bus-offs sorted by time (stable), and the next one.
    bus_offs: Vec<(SimTime, NodeId, Option<SimTime>)>,
    next_bus_off: usize,
    pub(super) nodes: Vec<NodeState>,
    /// Delayed frames by release time, FIFO among equal times.
    held: Vec<Held>,
    pub(super) events: Vec<FaultEvent>,
    /// Test hook: the bit position of every corruption.
    #[cfg(test)]
    pub(super) force_bit: Option<u32>,
}

impl Faults {
    pub(super) fn new(
        faults: Vec<ResolvedFault>,
        nodes: usize,
        seed: u64,
    ) -> Result<Option<Faults>, BusError> {
        if faults.is_empty() {
            return Ok(None);
        }
        let mut f = Faults {
            rng: ComponentRng::new(seed, "bus.faults"),
            rules: Vec::new(),
            bus_offs: Vec::new(),
            next_bus_off: 0,
            nodes: vec![NodeState::default(); nodes],
            held: Vec::new(),
            events: Vec::new(),
            #[cfg(test)]
            force_bit: None,
        };
        for fault in faults {
            let (action, id, trigger) = match fault {
                ResolvedFault::Drop { id, trigger } => (Action::Drop, id, trigger),
                ResolvedFault::Corrupt { id, trigger } => (Action::Corrupt, id, trigger),
                ResolvedFault::Delay { id, trigger, delay } => (Action::Delay(delay), id, trigger),
                ResolvedFault::Duplicate { id, trigger } => (Action::Duplicate, id, trigger),
                ResolvedFault::BusOff { node, at, recover } => {
                    if node >= nodes {
                        return Err(BusError::UnknownNode { node, nodes });
                    }
                    f.bus_offs.push((at, node, recover));
                    continue;
                }
            };
            let trigger = match trigger {
                Trigger::At(mut times) => {
                    times.sort_unstable();
                    Trigger::At(times)
                }
                p => p,
            };
            let next = 0;
            f.rules.push(Rule {
                action,
                id,
                trigger,
                next,
            });
        }
        f.bus_offs.sort_by_key(|b| b.0);
        Ok(Some(f))
    }

    /// The action of the first rule of kind `is` matching `id` that fires at `t`; later rules
    /// of that kind are not evaluated.
    fn fire(&mut self, is: impl Fn(Action) -> bool, id: Id, t: SimTime) -> Option<Action> {
        let rng = &mut self.rng;
        (self.rules.iter_mut())
            .find_map(|r| (is(r.action) && r.id == id && r.fires(t, rng)).then_some(r.action))
    }

    /// The earliest recovery, scheduled bus-off or release.
    pub(super) fn next_event(&self) -> Option<SimTime> {
        let recover = self.nodes.iter().filter_map(|n| n.recover_at).min();
        let off = self.bus_offs.get(self.next_bus_off).map(|b| b.0);
        let release = self.held.first().map(|h| h.release);
        [recover, off, release].into_iter().flatten().min()
    }

    /// The frame presented first: each node's retransmission, else its queue's best.
    pub(super) fn arbitrate(&mut self, queues: &mut [Vec<Queued>]) -> Option<(NodeId, Queued)> {
        let mut best: Option<(NodeId, (u32, u64), bool)> = None;
        for (node, queue) in queues.iter().enumerate() {
            let retry = self.nodes[node].retry.as_ref();
            let Some(q) = retry.or(queue.last()) else {
                continue;
            };
            if best.is_none_or(|(_, b, _)| (q.key, q.seq) < b) {
                best = Some((node, (q.key, q.seq), retry.is_some()));
            }
        }
        let (node, _, from_retry) = best?;
        let q = if from_retry {
            self.nodes[node].retry.take()
        } else {
            queues[node].pop()
        };
        Some((node, q?))
    }

    /// The faults of one transmission attempt, decided when the bus commits to it.
    pub(super) fn decide(&mut self, flight: &mut InFlight, bits: u32, bitrate: u32) {
        let (id, t) = (flight.delivered.frame.id(), flight.delivered.t_start);
        if self.fire(|a| a == Action::Corrupt, id, t).is_some() {
            let drawn = (self.rng.uniform() * f64::from(bits)) as u32;
            #[cfg(test)]
            let drawn = self.force_bit.unwrap_or(drawn);
            let bit = drawn.min(bits - 1);
            let error_end = u64::from(bit + 1 + ERROR_FRAME_BITS);
            flight.corrupt = Some(bit);
            flight.event = t + bits_to_time(error_end, bitrate);
            flight.t_free = t + bits_to_time(error_end + u64::from(INTERFRAME_BITS), bitrate);
            return;
        }
        flight.delivered.dropped = self.fire(|a| a == Action::Drop, id, t).is_some();
        flight.dup = !flight.queued.copy && self.fire(|a| a == Action::Duplicate, id, t).is_some();
    }

    fn log(&mut self, t: SimTime, kind: &'static str, node: NodeId, id: u32, detail: String) {
        self.events.push(FaultEvent {
            t,
            kind,
            node,
            id,
            detail,
        });
    }
}

impl SimBus {
    /// As [`SimBus::new`], injecting `faults` (none: exactly [`SimBus::new`]). Every random draw
    /// comes from one generator seeded with `seed` and the name `"bus.faults"`.
    pub fn with_faults(
        bitrate_bps: u32,
        nodes: usize,
        faults: Vec<ResolvedFault>,
        seed: u64,
    ) -> Result<Self, BusError> {
        Self::new(bitrate_bps, nodes)?.inject(faults, seed)
    }

    /// This bus, injecting `faults` from now on (replacing any earlier ones); see
    /// [`SimBus::with_faults`]. `UnknownNode` if a `bus_off` names a node the bus lacks.
    pub fn inject(mut self, faults: Vec<ResolvedFault>, seed: u64) -> Result<Self, BusError> {
        self.faults = Faults::new(faults, self.queues.len(), seed)?.map(Box::new);
        Ok(self)
    }

    /// Moves the fault log (every fault applied, in the order applied) to the end of `out`.
    #[inline]
    pub fn drain_fault_events(&mut self, out: &mut Vec<FaultEvent>) {
        if let Some(f) = &mut self.faults {
            out.append(&mut f.events);
        }
    }

    /// The node's transmit error counter (0 without faults).
    pub fn tec(&self, node: NodeId) -> u32 {
        self.faults
            .as_ref()
            .and_then(|f| f.nodes.get(node))
            .map_or(0, |n| n.tec)
    }

    /// True while `node` is bus-off: its frames are refused with [`BusError::BusOff`].
    pub fn is_bus_off(&self, node: NodeId) -> bool {
        self.faults
            .as_ref()
            .and_then(|f| f.nodes.get(node))
            .is_some_and(|n| n.off)
    }

    /// Queues or holds `frames` (with faults): all or nothing, as [`SimBus::submit_batch`].
    pub(super) fn submit_faulty(
        &mut self,
        now: SimTime,
        frames: &[(NodeId, CanFrame)],
    ) -> Result<(), BusError> {
        let Some(mut f) = self.faults.take() else {
            return Ok(());
        };
        let result = self.submit_with(&mut f, now, frames);
        self.faults = Some(f);
        result
    }

    fn submit_with(
        &mut self,
        f: &mut Faults,
        now: SimTime,
        frames: &[(NodeId, CanFrame)],
    ) -> Result<(), BusError> {
        for (i, &(node, _)) in frames.iter().enumerate() {
            if f.nodes[node].off {
                return Err(BusError::BusOff { node });
            }
            let batch = frames[..=i].iter().filter(|x| x.0 == node).count();
            if self.queues[node].len() + f.nodes[node].held + batch > self.max_queue {
                return Err(BusError::QueueFull { node });
            }
        }
        for &(node, frame) in frames {
            let id = frame.id();
            let behind = (f.held.iter())
                .filter(|h| h.node == node && h.frame.id() == id)
                .map(|h| h.release)
                .max();
            let delayed = match f.fire(|a| matches!(a, Action::Delay(_)), id, now) {
                Some(Action::Delay(d)) => Some(now + d),
                _ => None,
            };
            let release = delayed.max(behind).filter(|&r| r > now || behind.is_some());
            if delayed.is_some() {
                self.stats.delayed += 1;
                let at = release.unwrap_or(now).as_nanos();
                let detail = format!("enters arbitration at {at} ns");
                f.log(now, "delay", node, frame.raw_id(), detail);
            }
            match release {
                Some(release) => {
                    let at = f.held.partition_point(|h| h.release <= release);
                    f.held.insert(
                        at,
                        Held {
                            release,
                            node,
                            frame,
                        },
                    );
                    f.nodes[node].held += 1;
                    self.pending += 1;
                }
                None => {
                    let depth = self.insert(node, frame);
                    self.stats.max_queue_depth = self.stats.max_queue_depth.max(depth);
                }
            }
        }
        Ok(())
    }

    /// Runs one recovery, scheduled bus-off or release batch due at `t`; false if none is.
    pub(super) fn fault_step(&mut self, t: SimTime) -> bool {
        let Some(f) = self.faults.as_deref_mut() else {
            return false;
        };
        if let Some(node) = f.nodes.iter().position(|n| n.recover_at == Some(t)) {
            let n = &mut f.nodes[node];
            (n.off, n.tec, n.recover_at) = (false, 0, None);
            f.log(t, "recover", node, 0, "error active again, TEC 0".into());
            return true;
        }
        if let Some(&(at, node, recover)) = f.bus_offs.get(f.next_bus_off).filter(|b| b.0 == t) {
            f.next_bus_off += 1;
            self.bus_off(node, at, recover.map(|r| at + r), "scheduled", 0);
            return true;
        }
        if f.held.first().is_some_and(|h| h.release == t) {
            let due = f.held.partition_point(|h| h.release <= t);
            let released: Vec<Held> = f.held.drain(..due).collect();
            for h in released {
                if let Some(f) = self.faults.as_deref_mut() {
                    f.nodes[h.node].held -= 1;
                }
                self.pending -= 1;
                let depth = self.insert(h.node, h.frame);
                self.stats.max_queue_depth = self.stats.max_queue_depth.max(depth);
            }
            self.start_if_free(t);
            return true;
        }
        false
    }

    /// Fault bookkeeping after `flight` completed at `t`: TEC, `drop` and `duplicate`.
    pub(super) fn after_delivery(&mut self, flight: &InFlight, t: SimTime) {
        let Some(f) = self.faults.as_deref_mut() else {
            return;
        };
        let (node, raw) = (flight.delivered.from, flight.delivered.frame.raw_id());
        if flight.delivered.dropped {
            self.stats.dropped += 1;
            f.log(t, "drop", node, raw, "receivers discard it".into());
        }
        let state = &mut f.nodes[node];
        if state.off {
            return; // committed before a scheduled bus-off: nothing more from this node
        }
        state.tec = state.tec.saturating_sub(1);
        if flight.dup {
            state.retry = Some(Queued {
                copy: true,
                ..flight.queued
            });
            self.pending += 1;
            self.stats.duplicates += 1;
            f.log(t, "duplicate", node, raw, "ACK missed: sent again".into());
        }
    }

    /// A corrupted attempt's error delimiter ended at `t`: TEC, retransmission or bus-off.
    pub(super) fn after_error(&mut self, flight: &InFlight, t: SimTime) {
        self.free_at = flight.t_free;
        self.stats.busy += flight.t_free - flight.delivered.t_start;
        self.stats.error_frames += 1;
        let Some(f) = self.faults.as_deref_mut() else {
            return;
        };
        let d = &flight.delivered;
        let bit = flight.corrupt.unwrap_or(0);
        let t_error = d.t_start + bits_to_time(u64::from(bit) + 1, self.bitrate);
        let state = &mut f.nodes[d.from];
        let off = state.off;
        if !off {
            state.tec += 8;
        }
        let tec = state.tec;
        let detail = format!("bit error at bit {bit}: error frame, TEC {tec}");
        f.log(t_error, "corrupt", d.from, d.frame.raw_id(), detail);
        let submitted = u64::from(!flight.queued.copy);
        if off {
            self.stats.flushed[d.from] += submitted;
        } else if tec > TEC_BUS_OFF {
            let recover = t + bits_to_time(BUS_OFF_RECOVERY_BITS, self.bitrate);
            let why = format!("TEC {tec} > 255");
            self.bus_off(d.from, t, Some(recover), &why, submitted);
        } else {
            f.nodes[d.from].retry = Some(flight.queued);
            self.pending += 1;
        }
    }

    /// `node` goes bus-off at `t`: flushes its frames (plus `extra` already taken out).
    fn bus_off(
        &mut self,
        node: NodeId,
        t: SimTime,
        recover: Option<SimTime>,
        why: &str,
        extra: u64,
    ) {
        let Some(f) = self.faults.as_deref_mut() else {
            return;
        };
        let state = &mut f.nodes[node];
        let retry = state.retry.take();
        let waiting = self.queues[node].len() + state.held;
        self.queues[node].clear();
        f.held.retain(|h| h.node != node);
        (state.off, state.recover_at, state.held) = (true, recover, 0);
        self.pending -= waiting + usize::from(retry.is_some());
        // A duplicate copy was never submitted: not counted as flushed.
        let flushed = (waiting + usize::from(retry.is_some_and(|q| !q.copy))) as u64 + extra;
        self.stats.flushed[node] += flushed;
        self.stats.bus_off += 1;
        let until = recover.map_or("never recovers".into(), |r| {
            format!("recovers at {} ns", r.as_nanos())
        });
        let detail = format!("{why}: {flushed} frames flushed, {until}");
        f.log(t, "bus_off", node, 0, detail);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bus::bits::stuffed_bit_count;
    use crate::bus::fault_tests::{
        at, bits, bus, events, f, force_bit, kinds, ms, p, rule, run, sid, us, RATE,
    };
    use crate::bus::sim::Delivered;

    #[test]
    fn corrupt_occupies_the_error_frame_then_retransmits() {
        let frame = f(0x100, 1);
        let n = u64::from(stuffed_bit_count(&frame));
        let fault = rule("corrupt", 0x100, at(&[SimTime::ZERO]));
        let mut b = bus(2, vec![fault]);
        force_bit(&mut b, 20);
        b.submit(SimTime::ZERO, 0, frame).expect("queued");
        // A higher-priority frame arriving during the error flag joins the re-arbitration.
        assert_eq!(b.next_event(), Some(bits(21 + 14)));
        b.submit(bits(25), 1, f(0x050, 2)).expect("queued");
        assert_eq!(run(&mut b, bits(21 + 14)), vec![]);
        assert_eq!((b.tec(0), b.pending(), b.stats().error_frames), (8, 1, 1));
        let ev = events(&mut b);
        assert_eq!(
            (kinds(&ev), ev[0].t, ev[0].node),
            (vec!["corrupt"], bits(21), 0)
        );
        let got = run(&mut b, SimTime::MAX);
        let raw: Vec<u32> = got.iter().map(|d| d.frame.raw_id()).collect();
        assert_eq!(raw, [0x050, 0x100]);
        assert_eq!(got[0].t_start, bits(21 + 6 + 8 + 3));
        assert_eq!(got[1].frame, frame);
        assert_eq!(b.tec(0), 7);
        let busy = bits(38) + (got[1].t_start - got[0].t_start) + bits(n + 3);
        assert_eq!(b.stats().busy, busy);

        // Alone on the bus, the retransmission starts right after the intermission.
        let fault = rule("corrupt", 0x100, at(&[SimTime::ZERO]));
        let mut b = bus(1, vec![fault]);
        force_bit(&mut b, 0);
        b.submit(ms(1), 0, frame).expect("queued");
        let got = run(&mut b, SimTime::MAX);
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].t_start, ms(1) + bits(1 + 17));
        assert_eq!(got[0].t_end, got[0].t_start + bits(n));
    }

    #[test]
    fn thirty_two_corruptions_drive_bus_off_then_recovery() {
        let fault = rule("corrupt", 0x100, p(1.0));
        let mut b = bus(2, vec![fault]);
        let batch = [(0, f(0x100, 1)), (0, f(0x101, 2)), (0, f(0x102, 3))];
        b.submit_batch(SimTime::ZERO, &batch).expect("queued");
        let mut tecs = Vec::new();
        let mut out = Vec::new();
        while !b.is_bus_off(0) {
            let t = b.next_event().expect("retransmitting");
            b.advance(t, &mut out);
            tecs.push(b.tec(0));
        }
        assert!(out.is_empty());
        assert_eq!(tecs, (1..=32).map(|k| 8 * k).collect::<Vec<u32>>());
        let ev = events(&mut b);
        assert_eq!(ev.iter().filter(|e| e.kind == "corrupt").count(), 32);
        let off = ev.last().expect("bus-off");
        assert_eq!(off.kind, "bus_off");
        let s = b.stats();
        assert_eq!(
            (s.error_frames, s.bus_off, s.flushed.clone()),
            (32, 1, vec![3, 0])
        );
        assert!(b.idle());
        let e = b.submit(off.t, 0, f(0x103, 4)).expect_err("bus-off");
        assert_eq!(e, BusError::BusOff { node: 0 });
        assert!(
            b.submit(off.t, 1, f(0x300, 5)).is_ok(),
            "other nodes carry on"
        );
        run(&mut b, off.t + bits(1000));
        let recover = off.t + bits(BUS_OFF_RECOVERY_BITS);
        assert_eq!(b.next_event(), Some(recover));
        assert!(b
            .submit(recover - SimTime::from_nanos(1), 0, f(0x103, 4))
            .is_err());
        run(&mut b, recover);
        assert!(!b.is_bus_off(0) && b.tec(0) == 0);
        assert_eq!(kinds(&events(&mut b)), ["recover"]);
        b.submit(recover, 0, f(0x200, 6)).expect("recovered");
        assert_eq!(run(&mut b, SimTime::MAX).len(), 1);
    }

    fn chaos(seed: u64) -> (Vec<Delivered>, Vec<FaultEvent>, u32) {
        let faults = vec![
            rule("corrupt", 0x10, p(0.05)),
            rule("drop", 0x10, p(0.2)),
            rule("duplicate", 0x20, p(0.3)),
            ResolvedFault::Delay {
                id: sid(0x20),
                trigger: p(0.3),
                delay: us(700),
            },
        ];
        let mut b = SimBus::with_faults(RATE, 2, faults, seed).expect("valid bus");
        let mut out = Vec::new();
        for k in 0..400u64 {
            let batch = [(0, f(0x10, k as u8)), (1, f(0x20, k as u8))];
            assert!(!b.is_bus_off(0), "TEC drifts down at p = 0.05");
            b.submit_batch(us(300 * k), &batch).expect("room");
            out.extend(run(&mut b, us(300 * (k + 1))));
        }
        out.extend(run(&mut b, SimTime::MAX));
        (out, events(&mut b), b.tec(0))
    }

    #[test]
    fn same_seed_same_fault_sequence() {
        let a = chaos(7);
        assert_eq!(a, chaos(7));
        assert_ne!(a.1, chaos(8).1);
        for kind in ["corrupt", "drop", "duplicate", "delay"] {
            assert!(a.1.iter().any(|e| e.kind == kind), "{kind}");
        }
    }
}
