//! A single simulated classic CAN bus in virtual time, with bit-exact frame lengths.
//!
//! Every node has a bounded transmit queue. At an arbitration point each node with pending
//! frames presents its highest-priority one (lowest [`Id`] by `Id`'s `Ord`, FIFO among equal
//! ids, so frames of one id from one node are never reordered); the lowest presented id wins.
//! Two nodes presenting the same id (a bus conflict on real hardware) are resolved in favour of
//! the frame submitted first. A remote frame and a data frame of the same id are treated as
//! equal, as `Id`'s `Ord` is.
//!
//! The winner occupies the bus for [`frame_duration`](super::frame_duration); it is delivered at
//! the end of EOF (`t_end`), and the bus then stays busy for [`INTERFRAME_BITS`] more bit times.
//! A frame's whole occupancy `round((bits + 3) · 10⁹ / bitrate)` ns is rounded once, so busy
//! time never drifts; the interframe gap is therefore 3 bit times to within 1 ns.
//!
//! The simulator is driven by its caller's event loop: [`SimBus::submit`] and
//! [`SimBus::complete`] return the `t_end` of any transmission they start, and the caller calls
//! `complete` at that time. Arbitration is resolved when the bus commits to a transmission:
//!
//! * a submit on an idle bus starts at once, as a real controller begins SOF at once. Use
//!   [`SimBus::submit_batch`] to enqueue several frames of the same instant before arbitrating;
//! * [`SimBus::complete`] commits to the next transmission (start `t_end + 3` bits) among the
//!   frames pending at `t_end`;
//! * a submit during the interframe space after the last frame, with nothing queued, commits to
//!   a transmission starting when the bus becomes free.
//!
//! Frames submitted after such a commit but before its SOF wait for the next arbitration (a real
//! bus would let them join if they arrive before the end of the intermission). A frame leaves its
//! node's queue when it wins arbitration; the queue bound counts waiting frames only.
//!
//! # Faults
//!
//! A bus built with [`SimBus::with_faults`] ([`super::faults`]) has time-driven work of its own
//! (delayed frames, error frames, bus-off, recovery). Drive it with [`SimBus::next_event`] and
//! [`SimBus::advance`], not the return values of `submit`/`complete`: after every `submit*` or
//! `advance`, schedule the bus at `next_event()`; then call `advance(now, &mut delivered)` and
//! hand each delivered frame that is not [`Delivered::dropped`] to its receivers. `advance` drives
//! a bus without faults too (it is then `complete`). Without faults every method behaves as
//! before, at the cost of one `is_none` check.

use super::bits::{bits_to_time, BitCountCache, INTERFRAME_BITS, MAX_FRAME_BITS};
use super::faults::Faults;
use hilbench_core::{CanFrame, Frame, Id, SimTime};

/// Index of a node on the bus, `0..nodes`.
pub type NodeId = usize;

/// Default bound of each node's transmit queue.
pub const DEFAULT_MAX_QUEUE: usize = 64;

/// Bitrates [`SimBus::new`] accepts, in bit/s.
pub const BITRATE_RANGE: std::ops::RangeInclusive<u32> = 10_000..=1_000_000;

/// Errors of [`SimBus`]; none of them changes the bus state.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum BusError {
    /// The node index is not below the node count.
    #[error("unknown node {node} (the bus has {nodes} nodes)")]
    UnknownNode { node: NodeId, nodes: usize },
    /// `complete` was called with no frame in flight (or, with faults, while the transmission in
    /// flight is being destroyed by an error frame: use [`SimBus::advance`]).
    #[error("complete at {} ns with no frame in flight", .now.as_nanos())]
    NotInFlight { now: SimTime },
    /// `complete` was called at another time than the in-flight frame's `t_end`.
    #[error("complete at {} ns, but the frame in flight ends at {} ns", .got.as_nanos(), .expected.as_nanos())]
    WrongCompletionTime { expected: SimTime, got: SimTime },
    /// The node's transmit queue holds `max_queue` frames already; the frame was not queued.
    #[error("transmit queue of node {node} is full")]
    QueueFull { node: NodeId },
    /// The node is bus-off (an injected fault): its controller refuses to transmit.
    #[error("node {node} is bus-off")]
    BusOff { node: NodeId },
    /// The bitrate is outside `allowed`.
    #[error("bitrate {bitrate} bit/s outside {allowed}")]
    BadBitrate { bitrate: u32, allowed: &'static str },
    /// A bus needs at least one node.
    #[error("a bus needs at least one node")]
    NoNodes,
    /// A transmit queue must hold at least one frame.
    #[error("max_queue must be at least 1")]
    ZeroQueue,
}

/// A frame that completed on the wire.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Delivered {
    /// The transmitting node.
    pub from: NodeId,
    /// The frame.
    pub frame: CanFrame,
    /// Start of SOF.
    pub t_start: SimTime,
    /// End of EOF: when receivers have the frame.
    pub t_end: SimTime,
    /// A `drop` fault hit it: it used the bus, but receivers discard it (do not deliver it).
    pub dropped: bool,
    /// The retransmitted copy of a `duplicate` fault (receivers get the frame a second time).
    pub duplicate: bool,
}

/// Counters of a [`SimBus`].
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BusStats {
    /// Frames that completed on the wire (dropped ones and duplicate copies included).
    pub frames: u64,
    /// Occupied time of completed frames and error frames, interframe space included (added at
    /// completion, so it may run up to 3 bit times ahead of the completion time).
    pub busy: SimTime,
    /// Longest any node's transmit queue has been (waiting frames only).
    pub max_queue_depth: usize,
    /// Frames that completed on the wire, per node.
    pub per_node_frames: Vec<u64>,
    /// Completed frames receivers discarded (`drop` faults).
    pub dropped: u64,
    /// Transmissions destroyed by an error frame (`corrupt` faults).
    pub error_frames: u64,
    /// Duplicate copies queued (`duplicate` faults).
    pub duplicates: u64,
    /// Frames held back by `delay` faults.
    pub delayed: u64,
    /// Times a node went bus-off.
    pub bus_off: u64,
    /// Submitted frames discarded when their node went bus-off (waiting, delayed or being
    /// retransmitted; duplicate copies not counted), per node.
    pub flushed: Vec<u64>,
}

impl BusStats {
    /// `busy / elapsed`, clamped to `[0, 1]`; 0 for a zero `elapsed`.
    pub fn load(&self, elapsed: SimTime) -> f64 {
        if elapsed == SimTime::ZERO {
            return 0.0;
        }
        (self.busy.as_nanos() as f64 / elapsed.as_nanos() as f64).clamp(0.0, 1.0)
    }
}

/// A waiting frame. `key` orders like the frame's `Id`; `seq` is the global submission order.
#[derive(Copy, Clone, Debug)]
pub(super) struct Queued {
    pub(super) key: u32,
    pub(super) seq: u64,
    pub(super) frame: CanFrame,
    /// The copy of a `duplicate` fault (never duplicated again).
    pub(super) copy: bool,
}

/// The transmission the bus has committed to (possibly starting in the future).
#[derive(Copy, Clone, Debug)]
pub(super) struct InFlight {
    pub(super) delivered: Delivered,
    /// End of the interframe space: the next arbitration point.
    pub(super) t_free: SimTime,
    /// When the bus needs attention: `t_end`, or the end of the error delimiter if corrupted.
    pub(super) event: SimTime,
    pub(super) queued: Queued,
    /// Bit position of an injected bit error.
    pub(super) corrupt: Option<u32>,
    /// A `duplicate` fault hit it.
    pub(super) dup: bool,
}

/// The simulated bus; see the module docs.
#[derive(Clone, Debug)]
pub struct SimBus {
    pub(super) bitrate: u32,
    pub(super) max_queue: usize,
    /// Per node, sorted by descending `(key, seq)`: the frame it presents is last.
    pub(super) queues: Vec<Vec<Queued>>,
    next_seq: u64,
    /// Waiting frames: queued, plus (with faults) delayed and awaiting retransmission.
    pub(super) pending: usize,
    pub(super) in_flight: Option<InFlight>,
    /// When the bus is free after the last transmission.
    pub(super) free_at: SimTime,
    pub(super) stats: BusStats,
    /// `None` without faults: the fast path.
    pub(super) faults: Option<Box<Faults>>,
    /// Stuffed lengths of recently seen frames.
    bit_counts: BitCountCache,
    /// `wire_times[bits]`: the wire time of a frame of `bits` bits and its occupancy with the
    /// interframe space, [`bits_to_time`] at this bitrate for every possible length (two
    /// divisions per frame saved).
    wire_times: Box<[(SimTime, SimTime)]>,
}

/// Arbitration key, ordered exactly like `Id`'s `Ord`: (base id, IDE, id extension).
#[inline]
pub fn arbitration_key(id: Id) -> u32 {
    match id {
        Id::Standard(id) => u32::from(id.as_raw()) << 19,
        Id::Extended(id) => {
            let raw = id.as_raw();
            (raw >> 18) << 19 | 1 << 18 | (raw & 0x3_FFFF)
        }
    }
}

impl SimBus {
    /// A bus at `bitrate_bps` (10 kbit/s to 1 Mbit/s) with `nodes` nodes, each with a transmit
    /// queue of [`DEFAULT_MAX_QUEUE`] frames.
    pub fn new(bitrate_bps: u32, nodes: usize) -> Result<Self, BusError> {
        Self::with_max_queue(bitrate_bps, nodes, DEFAULT_MAX_QUEUE)
    }

    /// As [`SimBus::new`], with transmit queues of `max_queue` frames (at least 1).
    pub fn with_max_queue(
        bitrate_bps: u32,
        nodes: usize,
        max_queue: usize,
    ) -> Result<Self, BusError> {
        if !BITRATE_RANGE.contains(&bitrate_bps) {
            return Err(BusError::BadBitrate {
                bitrate: bitrate_bps,
                allowed: "10000..=1000000",
            });
        }
        if nodes == 0 {
            return Err(BusError::NoNodes);
        }
        if max_queue == 0 {
            return Err(BusError::ZeroQueue);
        }
        Ok(SimBus {
            bitrate: bitrate_bps,
            max_queue,
            queues: (0..nodes).map(|_| Vec::with_capacity(max_queue)).collect(),
            next_seq: 0,
            pending: 0,
            in_flight: None,
            free_at: SimTime::ZERO,
            stats: BusStats {
                per_node_frames: vec![0; nodes],
                flushed: vec![0; nodes],
                ..BusStats::default()
            },
            faults: None,
            bit_counts: BitCountCache::default(),
            wire_times: (0..=MAX_FRAME_BITS as u64)
                .map(|bits| {
                    (
                        bits_to_time(bits, bitrate_bps),
                        bits_to_time(bits + u64::from(INTERFRAME_BITS), bitrate_bps),
                    )
                })
                .collect(),
        })
    }

    /// The bitrate in bit/s.
    pub fn bitrate(&self) -> u32 {
        self.bitrate
    }

    /// Queues `frame` for transmission by `node` at `now`. If nothing is in flight, arbitration
    /// runs at once and a transmission starts at `now` (or when the interframe space after the
    /// last frame ends); its `t_end` is returned and the caller must call [`SimBus::complete`]
    /// then. Otherwise `None`: the frame waits. With faults, `BusOff` if the node is bus-off,
    /// and schedule with [`SimBus::next_event`] instead (a started transmission may be corrupted
    /// and a frame may be held back).
    pub fn submit(
        &mut self,
        now: SimTime,
        node: NodeId,
        frame: CanFrame,
    ) -> Result<Option<SimTime>, BusError> {
        self.check_node(node)?;
        if self.faults.is_some() {
            self.submit_faulty(now, &[(node, frame)])?;
        } else {
            let depth = self.enqueue(node, frame)?;
            self.stats.max_queue_depth = self.stats.max_queue_depth.max(depth);
        }
        Ok(self.start_if_free(now))
    }

    /// Queues all `frames` at the same instant `now`, then arbitrates once, so the lowest id
    /// among them (and anything already waiting) wins. All or nothing: on an error nothing is
    /// queued (with faults, `BusOff` if any frame's node is bus-off: see
    /// [`SimBus::is_bus_off`] to leave those out).
    pub fn submit_batch(
        &mut self,
        now: SimTime,
        frames: &[(NodeId, CanFrame)],
    ) -> Result<Option<SimTime>, BusError> {
        for &(node, _) in frames {
            self.check_node(node)?;
        }
        if self.faults.is_some() {
            self.submit_faulty(now, frames)?;
            return Ok(self.start_if_free(now));
        }
        let first_seq = self.next_seq;
        for &(node, frame) in frames {
            if let Err(e) = self.enqueue(node, frame) {
                for queue in &mut self.queues {
                    queue.retain(|q| q.seq < first_seq);
                }
                self.pending = self.queues.iter().map(Vec::len).sum();
                return Err(e);
            }
        }
        for &(node, _) in frames {
            let depth = self.queues[node].len();
            self.stats.max_queue_depth = self.stats.max_queue_depth.max(depth);
        }
        Ok(self.start_if_free(now))
    }

    /// The frame in flight completes at `now`, which must be the `t_end` returned when it started.
    /// Returns it, and if frames are waiting, starts the next arbitration at the end of the
    /// interframe space and returns that transmission's `t_end`. With faults, prefer
    /// [`SimBus::advance`]: `complete` does not run the bus's other time-driven work, and refuses
    /// (`NotInFlight`) a transmission being destroyed by an error frame.
    pub fn complete(&mut self, now: SimTime) -> Result<(Delivered, Option<SimTime>), BusError> {
        let flight = self.in_flight.ok_or(BusError::NotInFlight { now })?;
        if flight.corrupt.is_some() {
            return Err(BusError::NotInFlight { now });
        }
        let done = flight.delivered;
        if now != done.t_end {
            return Err(BusError::WrongCompletionTime {
                expected: done.t_end,
                got: now,
            });
        }
        self.in_flight = None;
        self.free_at = flight.t_free;
        self.stats.frames += 1;
        self.stats.busy += flight.t_free - done.t_start;
        self.stats.per_node_frames[done.from] += 1;
        if self.faults.is_some() {
            self.after_delivery(&flight, now);
        }
        Ok((done, self.start_if_free(now)))
    }

    /// The next time the bus needs [`SimBus::advance`]: the end of the transmission in flight
    /// (`t_end`, or the end of the error delimiter of a corrupted one), the release of a delayed
    /// frame, a bus-off or a recovery. `None` when nothing is scheduled.
    pub fn next_event(&self) -> Option<SimTime> {
        let flight = self.in_flight.map(|f| f.event);
        match &self.faults {
            None => flight,
            Some(f) => [flight, f.next_event()].into_iter().flatten().min(),
        }
    }

    /// Runs everything due at or before `now`, in time order, appending completed frames to
    /// `out` (dropped ones too, marked [`Delivered::dropped`]); returns [`SimBus::next_event`].
    /// At one instant: recoveries, then scheduled bus-offs, then delayed frames entering their
    /// queues, then the transmission in flight (whose arbitration sees all of those). Call it at
    /// each `next_event()`: submitting frames between a due event and the `advance` that runs it
    /// would let them join an arbitration that was already over.
    pub fn advance(&mut self, now: SimTime, out: &mut Vec<Delivered>) -> Option<SimTime> {
        while let Some(t) = self.next_event().filter(|&t| t <= now) {
            if self.faults.is_some() && self.fault_step(t) {
                continue;
            }
            let Some(flight) = self.in_flight else { break };
            if flight.corrupt.is_some() {
                self.in_flight = None;
                self.after_error(&flight, t);
                self.start_if_free(t);
            } else {
                match self.complete(t) {
                    Ok((d, _)) => out.push(d),
                    Err(_) => break, // unreachable: `t` is the flight's `t_end`
                }
            }
        }
        self.next_event()
    }

    /// The counters.
    pub fn stats(&self) -> &BusStats {
        &self.stats
    }

    /// Frames waiting to be sent (the one in flight not included): queued and, with faults,
    /// delayed or awaiting retransmission.
    pub fn pending(&self) -> usize {
        self.pending
    }

    /// True when nothing is in flight and nothing is waiting (with faults, a bus-off or
    /// recovery may still be scheduled: see [`SimBus::next_event`]).
    pub fn idle(&self) -> bool {
        self.in_flight.is_none() && self.pending == 0
    }

    /// Inserts into `node`'s queue (already checked) without arbitrating; returns its new length.
    fn enqueue(&mut self, node: NodeId, frame: CanFrame) -> Result<usize, BusError> {
        if self.queues[node].len() >= self.max_queue {
            return Err(BusError::QueueFull { node });
        }
        Ok(self.insert(node, frame))
    }

    /// Inserts into `node`'s queue, bound not checked; returns its new length.
    pub(super) fn insert(&mut self, node: NodeId, frame: CanFrame) -> usize {
        let queue = &mut self.queues[node];
        let key = arbitration_key(frame.id());
        // Descending order; an equal key sorts before the older frames of that key (FIFO).
        let at = queue.partition_point(|q| q.key > key);
        let seq = self.next_seq;
        let queued = Queued {
            key,
            seq,
            frame,
            copy: false,
        };
        queue.insert(at, queued);
        self.next_seq += 1;
        self.pending += 1;
        queue.len()
    }

    fn check_node(&self, node: NodeId) -> Result<(), BusError> {
        if node < self.queues.len() {
            Ok(())
        } else {
            Err(BusError::UnknownNode {
                node,
                nodes: self.queues.len(),
            })
        }
    }

    /// If nothing is in flight and frames wait, arbitrates and commits to the winner, starting at
    /// `max(now, free_at)`; returns its event time (`t_end` unless corrupted).
    pub(super) fn start_if_free(&mut self, now: SimTime) -> Option<SimTime> {
        if self.in_flight.is_some() || self.pending == 0 {
            return None;
        }
        let (node, q) = match self.faults.as_deref_mut() {
            Some(f) => f.arbitrate(&mut self.queues)?,
            None => {
                let mut best: Option<(NodeId, (u32, u64))> = None;
                for (node, queue) in self.queues.iter().enumerate() {
                    if let Some(q) = queue.last() {
                        if best.is_none_or(|(_, b)| (q.key, q.seq) < b) {
                            best = Some((node, (q.key, q.seq)));
                        }
                    }
                }
                let (node, _) = best?;
                (node, self.queues[node].pop()?)
            }
        };
        self.pending -= 1;
        let bits = self.bit_counts.get(&q.frame);
        let t_start = now.max(self.free_at);
        let (wire, occupied) = match self.wire_times.get(bits as usize) {
            Some(&times) => times,
            None => (
                bits_to_time(u64::from(bits), self.bitrate),
                bits_to_time(u64::from(bits + INTERFRAME_BITS), self.bitrate),
            ),
        };
        let t_end = t_start + wire;
        let t_free = t_start + occupied;
        let mut flight = InFlight {
            delivered: Delivered {
                from: node,
                frame: q.frame,
                t_start,
                t_end,
                dropped: false,
                duplicate: q.copy,
            },
            t_free,
            event: t_end,
            queued: q,
            corrupt: None,
            dup: false,
        };
        if let Some(f) = self.faults.as_deref_mut() {
            f.decide(&mut flight, bits, self.bitrate);
        }
        self.in_flight = Some(flight);
        Some(flight.event)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bus::bits::frame_duration;
    use hilbench_core::{ExtendedId, StandardId};

    fn f(id: u16, data: &[u8]) -> CanFrame {
        CanFrame::standard(id, data).expect("valid frame")
    }
    fn ns(t: u64) -> SimTime {
        SimTime::from_nanos(t)
    }
    fn bus(nodes: usize) -> SimBus {
        SimBus::new(500_000, nodes).expect("valid bus")
    }

    #[test]
    fn rejects_bad_configuration() {
        for bitrate in [0, 9_999, 1_000_001, u32::MAX] {
            let e = SimBus::new(bitrate, 1).expect_err("bad bitrate");
            assert!(matches!(e, BusError::BadBitrate { bitrate: b, .. } if b == bitrate));
        }
        assert!(SimBus::new(10_000, 1).is_ok() && SimBus::new(1_000_000, 1).is_ok());
        assert_eq!(
            SimBus::new(500_000, 0).expect_err("no nodes"),
            BusError::NoNodes
        );
        let e = SimBus::with_max_queue(500_000, 1, 0).expect_err("zero queue");
        assert_eq!(e, BusError::ZeroQueue);
    }

    #[test]
    fn idle_submit_starts_at_once_but_a_batch_arbitrates() {
        let mut b = bus(2);
        let t0 = ns(1_000);
        let end = b.submit(t0, 0, f(0x200, &[])).expect("ok").expect("starts");
        assert_eq!(b.submit(t0, 1, f(0x100, &[])).expect("ok"), None);
        let (d, next) = b.complete(end).expect("in flight");
        assert_eq!((d.from, d.frame.raw_id(), d.t_start), (0, 0x200, t0));
        let (d, _) = b.complete(next.expect("0x100 waits")).expect("in flight");
        assert_eq!(d.frame.raw_id(), 0x100);

        let mut b = bus(3);
        let batch = [(0, f(0x200, &[])), (1, f(0x100, &[])), (2, f(0x101, &[]))];
        let end = b.submit_batch(t0, &batch).expect("ok").expect("starts");
        let (d, _) = b.complete(end).expect("in flight");
        assert_eq!((d.from, d.frame.raw_id(), d.t_start), (1, 0x100, t0));
    }

    #[test]
    fn back_to_back_timing_and_stats() {
        let mut b = bus(2);
        let zero8 = f(0x000, &[0; 8]); // 124 stuffed bits (see bits.rs)
        let end = b.submit(ns(0), 0, zero8).expect("ok").expect("starts");
        assert_eq!(end, ns(124 * 2_000));
        assert_eq!(frame_duration(&zero8, 500_000), ns(124 * 2_000));
        assert_eq!(b.submit(ns(10), 1, f(0x7FF, &[0xFF; 8])).expect("ok"), None);
        assert_eq!((b.pending(), b.idle()), (1, false));
        let (d, next) = b.complete(end).expect("in flight");
        assert_eq!((d.t_start, d.t_end), (ns(0), end));
        let next = next.expect("second frame");
        let (d2, none) = b.complete(next).expect("in flight");
        assert_eq!(none, None);
        assert_eq!(d2.t_start, end + ns(3 * 2_000));
        assert_eq!(d2.t_end, d2.t_start + ns(123 * 2_000));
        assert!(b.idle());
        let s = b.stats();
        assert_eq!((s.frames, s.per_node_frames.clone()), (2, vec![1, 1]));
        assert_eq!(s.busy, ns((124 + 3 + 123 + 3) * 2_000));
        assert_eq!(s.load(s.busy + s.busy), 0.5);
        assert_eq!((s.load(ns(1)), s.load(SimTime::ZERO)), (1.0, 0.0));
        // A submit during the interframe space waits for it, then starts by itself.
        let end = b.submit(next, 0, zero8).expect("ok").expect("starts");
        assert_eq!(end, next + ns(3 * 2_000 + 124 * 2_000));
    }

    #[test]
    fn fifo_within_an_id_and_priority_across_ids() {
        let mut b = bus(1);
        let mut next = b.submit(ns(0), 0, f(0x300, &[])).expect("ok");
        for (i, id) in [(1u8, 0x100), (2, 0x100), (3, 0x050), (4, 0x100)] {
            assert_eq!(b.submit(ns(5), 0, f(id, &[i])).expect("ok"), None);
        }
        let mut order = Vec::new();
        while let Some(t) = next {
            let (d, n) = b.complete(t).expect("in flight");
            order.push((d.frame.raw_id(), Frame::data(&d.frame).to_vec()));
            next = n;
        }
        let want = [(0x300, vec![]), (0x050, vec![3]), (0x100, vec![1])];
        assert_eq!(&order[..3], &want);
        assert_eq!(&order[3..], &[(0x100, vec![2]), (0x100, vec![4])]);
    }

    #[test]
    fn errors_leave_the_bus_unchanged() {
        let mut b = SimBus::with_max_queue(500_000, 2, 2).expect("valid bus");
        assert_eq!(b.complete(ns(7)), Err(BusError::NotInFlight { now: ns(7) }));
        let e = b.submit(ns(0), 2, f(1, &[])).expect_err("node 2");
        assert_eq!(e, BusError::UnknownNode { node: 2, nodes: 2 });
        let end = b.submit(ns(0), 0, f(1, &[])).expect("ok").expect("starts");
        let e = b.complete(end + ns(1)).expect_err("late");
        assert_eq!(
            e,
            BusError::WrongCompletionTime {
                expected: end,
                got: end + ns(1)
            }
        );
        for _ in 0..2 {
            b.submit(ns(1), 1, f(2, &[])).expect("fits");
        }
        assert_eq!(
            b.submit(ns(1), 1, f(2, &[])),
            Err(BusError::QueueFull { node: 1 })
        );
        let batch = [(0, f(3, &[])), (1, f(3, &[]))];
        assert_eq!(
            b.submit_batch(ns(1), &batch),
            Err(BusError::QueueFull { node: 1 })
        );
        assert_eq!((b.pending(), b.stats().max_queue_depth), (2, 2));
        assert_eq!(b.complete(end).expect("in flight").0.frame.raw_id(), 1);
    }

    #[test]
    fn arbitration_key_orders_like_id() {
        let ids: Vec<Id> = [0u32, 0x100, 0x7FF]
            .iter()
            .map(|&r| Id::from(StandardId::new(r as u16).expect("id")))
            .chain(
                [0, 0x100 << 18, (0x100 << 18) - 1, 0x1FFF_FFFF]
                    .iter()
                    .map(|&r| Id::from(ExtendedId::new(r).expect("id"))),
            )
            .collect();
        for a in &ids {
            for b in &ids {
                assert_eq!(a.cmp(b), arbitration_key(*a).cmp(&arbitration_key(*b)));
            }
        }
    }
}
