//! The simulated CAN bus: exact frame lengths on the wire ([`bits`]) and a virtual-time bus with
//! per-node transmit queues and priority arbitration ([`sim`]), and injected faults ([`faults`]).
//!
//! The tests here drive [`SimBus`] with random workloads through an event loop and check every
//! delivery against the frames that were waiting when its transmission was committed.

pub mod bits;
pub mod faults;
pub mod sim;

pub use bits::{frame_duration, stuffed_bit_count, INTERFRAME_BITS};
pub use faults::{resolve, FaultEvent, ResolvedFault, Trigger};
pub use sim::{BusError, BusStats, Delivered, NodeId, SimBus};

#[cfg(test)]
mod tests {
    use super::bits::bits_to_time;
    use super::sim::arbitration_key;
    use super::*;
    use hilbench_core::{CanFrame, ExtendedId, Frame, Id, SimTime, StandardId};
    use proptest::prelude::*;

    fn ns(t: u64) -> SimTime {
        SimTime::from_nanos(t)
    }

    /// One step of a random workload: wait `dt`, then `count` frames (a batch if > 1).
    type Step = (u64, Vec<(NodeId, Id, usize)>);

    fn arb_steps() -> impl Strategy<Value = Vec<Step>> {
        let id = prop_oneof![
            3 => (0u16..6).prop_map(|r| Id::from(StandardId::new(r).expect("id"))),
            1 => (0u32..3).prop_map(|r| Id::from(ExtendedId::new(r << 17).expect("id"))),
        ];
        let frame = (0usize..4, id, 2usize..=8);
        let dt = prop_oneof![Just(0u64), 0u64..400_000];
        proptest::collection::vec((dt, proptest::collection::vec(frame, 1..4)), 1..80)
    }

    /// Drives a bus like an event loop and checks every delivery against the frames waiting
    /// when that transmission was committed. `waiting`: (key, tag, node, submitted at).
    struct Driver {
        bus: SimBus,
        rate: u32,
        next: Option<SimTime>,
        waiting: Vec<(u32, u16, NodeId, SimTime)>,
        /// Tag of the lowest (key, submission) waiting frame at the last commit, and its time.
        committed: Option<(u16, SimTime)>,
        delivered: Vec<(NodeId, Id, u16)>,
        sum_busy: u64,
        exact_busy: u128,
        last_free: SimTime,
    }

    fn tag_of(frame: &CanFrame) -> u16 {
        u16::from_be_bytes([frame.raw_data()[0], frame.raw_data()[1]])
    }

    impl Driver {
        fn commit(&mut self, at: SimTime) {
            let w = self.waiting.iter().min_by_key(|w| (w.0, w.1));
            self.committed = w.map(|w| (w.1, at));
        }

        fn complete_until(&mut self, until: SimTime) -> Result<(), TestCaseError> {
            while let Some(t) = self.next.filter(|&t| t <= until) {
                let (d, n) = self.bus.complete(t).expect("scheduled");
                let tag = tag_of(&d.frame);
                let (want, committed_at) = self.committed.take().expect("committed");
                // (b) the winner is the lowest (id, submission) among all waiting frames.
                prop_assert_eq!(tag, want);
                let pos = self
                    .waiting
                    .iter()
                    .position(|w| w.1 == tag)
                    .expect("waiting");
                let w = self.waiting.remove(pos);
                prop_assert_eq!(d.from, w.2);
                prop_assert!(d.t_start >= w.3);
                prop_assert_eq!(d.t_start, committed_at.max(self.last_free));
                prop_assert_eq!(d.t_end - d.t_start, frame_duration(&d.frame, self.rate));
                let bits = u64::from(stuffed_bit_count(&d.frame)) + 3;
                let occupied = bits_to_time(bits, self.rate);
                self.last_free = d.t_start + occupied;
                self.sum_busy += occupied.as_nanos();
                self.exact_busy += u128::from(bits) * 1_000_000_000;
                // (c) busy never exceeds the time elapsed up to the end of the interframe.
                prop_assert!(self.bus.stats().busy <= self.last_free);
                prop_assert!((0.0..=1.0).contains(&self.bus.stats().load(d.t_end)));
                self.delivered.push((d.from, d.frame.id(), tag));
                self.next = n;
                if n.is_some() {
                    self.commit(t);
                }
            }
            Ok(())
        }

        fn submit(
            &mut self,
            now: SimTime,
            batch: &[(NodeId, CanFrame)],
        ) -> Result<(), TestCaseError> {
            let result = match batch {
                [(node, frame)] => self.bus.submit(now, *node, *frame),
                _ => self.bus.submit_batch(now, batch),
            };
            match result {
                Err(BusError::QueueFull { .. }) => {}
                Err(e) => prop_assert!(false, "unexpected {}", e),
                Ok(started) => {
                    for (node, frame) in batch {
                        let key = arbitration_key(frame.id());
                        self.waiting.push((key, tag_of(frame), *node, now));
                    }
                    prop_assert_eq!(started.is_some(), self.next.is_none());
                    if started.is_some() {
                        self.next = started;
                        self.commit(now);
                    }
                }
            }
            let in_flight = usize::from(self.next.is_some());
            prop_assert_eq!(self.bus.pending() + in_flight, self.waiting.len());
            Ok(())
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        #[test]
        fn random_workloads(
            steps in arb_steps(),
            rate in prop::sample::select(vec![10_000u32, 83_333, 125_000, 500_000, 1_000_000]),
        ) {
            let mut d = Driver {
                bus: SimBus::with_max_queue(rate, 4, 4).expect("valid bus"),
                rate,
                next: None,
                waiting: Vec::new(),
                committed: None,
                delivered: Vec::new(),
                sum_busy: 0,
                exact_busy: 0,
                last_free: SimTime::ZERO,
            };
            let (mut now, mut tag) = (SimTime::ZERO, 0u16);
            for (dt, frames) in &steps {
                now += ns(*dt);
                d.complete_until(now)?;
                let batch: Vec<(NodeId, CanFrame)> = frames
                    .iter()
                    .map(|&(node, id, len)| {
                        tag += 1;
                        let mut data = [if tag % 2 == 0 { 0 } else { 0xFF }; 8];
                        data[..2].copy_from_slice(&tag.to_be_bytes());
                        (node, CanFrame::from_parts(id, data, len as u8).expect("<= 8"))
                    })
                    .collect();
                d.submit(now, &batch)?;
            }
            d.complete_until(SimTime::MAX)?;
            prop_assert!(d.bus.idle() && d.waiting.is_empty());
            // (a) per (node, id), delivery order is submission (tag) order.
            for (i, x) in d.delivered.iter().enumerate() {
                for y in &d.delivered[i + 1..] {
                    prop_assert!(!(x.0 == y.0 && x.1 == y.1 && x.2 > y.2), "{:?} before {:?}", x, y);
                }
            }
            // (c) busy is the sum of (bits + 3) bit times, each rounded to the nearest ns once.
            let s = d.bus.stats();
            prop_assert_eq!(s.busy.as_nanos(), d.sum_busy);
            prop_assert_eq!(s.frames as usize, d.delivered.len());
            prop_assert_eq!(s.per_node_frames.iter().sum::<u64>(), s.frames);
            let exact = d.exact_busy as f64 / f64::from(rate);
            let err = (s.busy.as_nanos() as f64 - exact).abs();
            prop_assert!(err <= 0.5 * s.frames as f64 + 1e-6);
            prop_assert!(s.busy <= d.last_free && s.load(d.last_free) <= 1.0);
        }
    }
}

/// Faults: unit tests, and random workloads with random faults driven through
/// `next_event`/`advance` as the engine does.
#[cfg(test)]
mod fault_tests {
    use super::bits::bits_to_time;
    use super::*;
    use hilbench_core::{CanFrame, Frame, Id, SimTime, StandardId};
    use proptest::prelude::*;

    // Unit tests of the fault semantics (more in `faults.rs`), and their shared helpers.

    pub(super) const RATE: u32 = 500_000; // 2 µs per bit

    pub(super) fn p(p: f64) -> Trigger {
        Trigger::Probability(p)
    }

    /// A `drop`, `corrupt` or `duplicate` fault on standard id `raw`.
    pub(super) fn rule(kind: &str, raw: u16, trigger: Trigger) -> ResolvedFault {
        let id = sid(raw);
        match kind {
            "drop" => ResolvedFault::Drop { id, trigger },
            "corrupt" => ResolvedFault::Corrupt { id, trigger },
            _ => ResolvedFault::Duplicate { id, trigger },
        }
    }

    pub(super) fn bits(n: u64) -> SimTime {
        bits_to_time(n, RATE)
    }

    pub(super) fn ms(m: u64) -> SimTime {
        SimTime::from_millis(m)
    }

    pub(super) fn us(u: u64) -> SimTime {
        SimTime::from_micros(u)
    }

    pub(super) fn sid(raw: u16) -> Id {
        StandardId::new(raw).expect("id").into()
    }

    pub(super) fn f(raw: u16, tag: u8) -> CanFrame {
        CanFrame::standard(raw, &[tag, 0x55]).expect("frame")
    }

    pub(super) fn at(times: &[SimTime]) -> Trigger {
        Trigger::At(times.to_vec())
    }

    pub(super) fn bus(nodes: usize, faults: Vec<ResolvedFault>) -> SimBus {
        SimBus::with_faults(RATE, nodes, faults, 7).expect("valid bus")
    }

    pub(super) fn force_bit(b: &mut SimBus, bit: u32) {
        b.faults.as_deref_mut().expect("faults").force_bit = Some(bit);
    }

    /// Runs every event due up to `until`, as an engine would.
    pub(super) fn run(b: &mut SimBus, until: SimTime) -> Vec<Delivered> {
        let mut out = Vec::new();
        while let Some(t) = b.next_event().filter(|&t| t <= until) {
            b.advance(t, &mut out);
        }
        out
    }

    pub(super) fn events(b: &mut SimBus) -> Vec<FaultEvent> {
        let mut out = Vec::new();
        b.drain_fault_events(&mut out);
        out
    }

    pub(super) fn kinds(ev: &[FaultEvent]) -> Vec<&'static str> {
        ev.iter().map(|e| e.kind).collect()
    }

    #[test]
    fn drop_marks_the_delivery_and_still_uses_the_bus() {
        let batch = [(0, f(0x100, 1)), (1, f(0x200, 2))];
        let mut plain = SimBus::new(RATE, 2).expect("valid bus");
        plain.submit_batch(us(10), &batch).expect("queued");
        let want = run(&mut plain, SimTime::MAX);
        let fault = rule("drop", 0x100, p(1.0));
        let mut b = bus(2, vec![fault]);
        b.submit_batch(us(10), &batch).expect("queued");
        let got = run(&mut b, SimTime::MAX);
        assert_eq!(got.len(), 2);
        assert!(got[0].dropped && !got[1].dropped);
        for (g, w) in got.iter().zip(&want) {
            assert_eq!((g.frame, g.t_start, g.t_end), (w.frame, w.t_start, w.t_end));
        }
        assert_eq!((b.stats().busy, b.stats().frames), (plain.stats().busy, 2));
        assert_eq!(b.stats().dropped, 1);
        let ev = events(&mut b);
        assert_eq!(
            (kinds(&ev), ev[0].t, ev[0].id),
            (vec!["drop"], got[0].t_end, 0x100)
        );
    }

    #[test]
    fn delay_starts_exactly_later_and_keeps_the_order() {
        let fault = ResolvedFault::Delay {
            id: sid(0x100),
            trigger: at(&[ms(1)]),
            delay: ms(3),
        };
        let mut b = bus(1, vec![fault]);
        b.submit(us(500), 0, f(0x100, 0))
            .expect("before the schedule");
        let mut got = run(&mut b, ms(1));
        assert_eq!(b.submit(ms(1), 0, f(0x100, 1)).expect("held"), None);
        assert_eq!(
            (b.next_event(), b.pending(), b.idle()),
            (Some(ms(4)), 1, false)
        );
        b.submit(ms(2), 0, f(0x100, 2)).expect("waits behind it");
        b.submit(ms(2), 0, f(0x200, 3)).expect("goes at once");
        got.extend(run(&mut b, SimTime::MAX));
        let tags: Vec<u8> = got.iter().map(|d| d.frame.bytes()[0]).collect();
        assert_eq!(tags, [0, 3, 1, 2]);
        assert_eq!(got[1].t_start, ms(2));
        assert_eq!(got[2].t_start, ms(4));
        assert_eq!(got[3].t_start, got[2].t_end + bits(3));
        assert_eq!(b.stats().delayed, 1);
        let ev = events(&mut b);
        assert_eq!((kinds(&ev), ev[0].t), (vec!["delay"], ms(1)));
    }

    #[test]
    fn duplicate_is_received_twice_back_to_back() {
        let fault = rule("duplicate", 0x110, at(&[SimTime::ZERO]));
        let mut b = bus(2, vec![fault]);
        b.submit(us(3), 0, f(0x110, 1)).expect("queued");
        let got = run(&mut b, SimTime::MAX);
        assert_eq!(got.len(), 2);
        assert_eq!((got[0].frame, got[0].duplicate), (got[1].frame, false));
        assert!(got[1].duplicate && !got[1].dropped);
        let n = u64::from(stuffed_bit_count(&got[0].frame));
        assert_eq!(got[1].t_start, us(3) + bits(n + 3));
        assert_eq!(got[1].t_start, got[0].t_end + bits(3));
        assert_eq!((b.stats().duplicates, b.stats().frames), (1, 2));
        b.submit(ms(1), 0, f(0x110, 2)).expect("queued");
        assert_eq!(
            run(&mut b, SimTime::MAX).len(),
            1,
            "the schedule fired once"
        );
        assert_eq!(kinds(&events(&mut b)), ["duplicate"]);
    }

    #[test]
    fn scheduled_bus_off_flushes_refuses_and_recovers() {
        let fault = ResolvedFault::BusOff {
            node: 1,
            at: ms(5),
            recover: Some(ms(2)),
        };
        let mut b = bus(2, vec![fault]);
        let long = CanFrame::standard(0x100, &[0; 8]).expect("frame");
        b.submit(us(4_900), 0, long).expect("starts");
        b.submit_batch(us(4_950), &[(1, f(0x200, 1)), (1, f(0x201, 2))])
            .expect("queued");
        assert_eq!(b.pending(), 2);
        let got = run(&mut b, ms(6));
        assert_eq!(got.len(), 1);
        assert!(b.is_bus_off(1) && b.idle());
        assert_eq!(
            (b.stats().flushed.clone(), b.stats().bus_off),
            (vec![0, 2], 1)
        );
        let batch = [(0, f(0x300, 3)), (1, f(0x301, 4))];
        let refused = b.submit_batch(ms(6), &batch);
        assert_eq!(refused, Err(BusError::BusOff { node: 1 }));
        assert!(b.idle(), "all or nothing");
        assert_eq!(b.next_event(), Some(ms(7)));
        run(&mut b, ms(7));
        b.submit(ms(7), 1, f(0x301, 4)).expect("recovered");
        assert_eq!(run(&mut b, SimTime::MAX)[0].from, 1);
        let ev = events(&mut b);
        assert_eq!(kinds(&ev), ["bus_off", "recover"]);
        assert_eq!((ev[0].t, ev[1].t, ev[0].node), (ms(5), ms(7), 1));
    }

    #[test]
    fn schedule_hits_the_first_frame_at_or_after_each_time_once() {
        let times = [us(2_000), us(2_500), us(2_600), us(4_000)];
        let fault = rule("drop", 0x100, at(&times));
        let mut b = bus(1, vec![fault]);
        let mut got = Vec::new();
        for k in 0..7u8 {
            b.submit(ms(u64::from(k)), 0, f(0x100, k))
                .expect("idle bus");
            b.submit(ms(u64::from(k)) + us(1), 0, f(0x200, k))
                .expect("queued");
            got.extend(run(&mut b, ms(u64::from(k)) + us(900)));
        }
        assert_eq!(got.len(), 14);
        let dropped: Vec<(u32, u8)> = (got.iter().filter(|d| d.dropped))
            .map(|d| (d.frame.raw_id(), d.frame.bytes()[0]))
            .collect();
        // The frames sent at 2 ms, 3 ms (for 2.5 and 2.6 together) and 4 ms; never 0x200.
        assert_eq!(dropped, [(0x100, 2), (0x100, 3), (0x100, 4)]);
        assert_eq!(events(&mut b).len(), 3);
        assert_eq!(b.stats().dropped, 3);
    }

    #[test]
    fn probability_is_honoured_over_many_frames() {
        let fault = rule("drop", 0x100, p(0.3));
        let mut b = bus(1, vec![fault]);
        let mut dropped = 0;
        for k in 0..10_000u64 {
            b.submit(ms(k), 0, f(0x100, k as u8)).expect("idle bus");
            dropped += run(&mut b, ms(k + 1)).iter().filter(|d| d.dropped).count();
        }
        // Binomial(10000, 0.3): SD 45.8; allow 5 SD.
        assert!((2_771..=3_229).contains(&dropped), "{dropped}");
        assert_eq!(b.stats().dropped, dropped as u64);
    }

    #[test]
    fn without_faults_advance_is_complete() {
        let b = SimBus::with_faults(RATE, 2, Vec::new(), 1).expect("valid bus");
        assert!(b.faults.is_none());
        let mut a = SimBus::new(RATE, 2).expect("valid bus");
        let mut c = a.clone();
        let batch = [(0, f(0x100, 1)), (1, f(0x010, 2)), (1, f(0x7FF, 3))];
        let mut next = a.submit_batch(us(5), &batch).expect("queued");
        c.submit_batch(us(5), &batch).expect("queued");
        let mut want = Vec::new();
        while let Some(t) = next {
            let (d, n) = a.complete(t).expect("in flight");
            want.push(d);
            next = n;
        }
        assert_eq!(run(&mut c, SimTime::MAX), want);
        assert_eq!(a.stats(), c.stats());
        assert_eq!(
            (c.tec(0), c.is_bus_off(0), events(&mut c)),
            (0, false, vec![])
        );
    }

    fn ns(t: u64) -> SimTime {
        SimTime::from_nanos(t)
    }

    fn arb_fault() -> impl Strategy<Value = ResolvedFault> {
        let id = (0u16..4).prop_map(|r| Id::from(StandardId::new(r).expect("id")));
        let trigger = prop_oneof![
            (0.0f64..=1.0).prop_map(Trigger::Probability),
            Just(p(1.0)),
            proptest::collection::vec(0u64..30_000_000, 1..4)
                .prop_map(|t| Trigger::At(t.into_iter().map(ns).collect())),
        ];
        let frame =
            (0u8..4, id, trigger, 0u64..3_000_000).prop_map(|(k, id, trigger, d)| match k {
                0 => ResolvedFault::Drop { id, trigger },
                1 => ResolvedFault::Corrupt { id, trigger },
                2 => ResolvedFault::Delay {
                    id,
                    trigger,
                    delay: ns(d),
                },
                _ => ResolvedFault::Duplicate { id, trigger },
            });
        let off = (
            0usize..4,
            0u64..30_000_000,
            proptest::option::of(0u64..5_000_000),
        )
            .prop_map(|(node, at, r)| ResolvedFault::BusOff {
                node,
                at: ns(at),
                recover: r.map(ns),
            });
        prop_oneof![4 => frame, 1 => off]
    }

    /// One step: wait `dt`, then submit a batch of (node, raw id, length).
    type FaultStep = (u64, Vec<(usize, u16, usize)>);

    fn arb_steps() -> impl Strategy<Value = Vec<FaultStep>> {
        let frame = (0usize..4, 0u16..4, 0usize..=8);
        let dt = prop_oneof![Just(0u64), 0u64..400_000];
        proptest::collection::vec((dt, proptest::collection::vec(frame, 1..4)), 1..80)
    }

    struct Run {
        bus: SimBus,
        rate: u32,
        delivered: Vec<Delivered>,
        last_end: Option<SimTime>,
    }

    impl Run {
        /// Runs every event due by `until`, checking timing and occupancy after each.
        fn drive(&mut self, until: SimTime) -> Result<(), TestCaseError> {
            while let Some(t) = self.bus.next_event().filter(|&t| t <= until) {
                let from = self.delivered.len();
                prop_assert_eq!(
                    self.bus.advance(t, &mut self.delivered),
                    self.bus.next_event()
                );
                for d in &self.delivered[from..] {
                    prop_assert_eq!(d.t_end, t);
                    prop_assert_eq!(d.t_end - d.t_start, frame_duration(&d.frame, self.rate));
                    // Transmissions never overlap (the intermission included).
                    if let Some(end) = self.last_end {
                        prop_assert!(d.t_start + ns(1) >= end + bits_to_time(3, self.rate));
                    }
                    self.last_end = Some(d.t_end);
                }
                // Occupancy never runs ahead of time by more than one intermission: load <= 1.
                let s = self.bus.stats();
                prop_assert!(s.busy <= t + bits_to_time(3, self.rate) + ns(1));
            }
            Ok(())
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: 300,
            failure_persistence: None,
            ..ProptestConfig::default()
        })]

        #[test]
        fn random_workloads_with_faults(
            steps in arb_steps(),
            faults in proptest::collection::vec(arb_fault(), 0..5),
            rate in prop::sample::select(vec![10_000u32, 125_000, 500_000, 1_000_000]),
            seed in any::<u64>(),
        ) {
            let bus = SimBus::with_max_queue(rate, 4, 4).expect("valid bus");
            let bus = bus.inject(faults, seed).expect("valid faults");
            let mut r = Run { bus, rate, delivered: Vec::new(), last_end: None };
            let (mut now, mut tag, mut accepted) = (SimTime::ZERO, 0u16, 0usize);
            for (dt, frames) in &steps {
                now += ns(*dt);
                r.drive(now)?;
                let batch: Vec<(NodeId, CanFrame)> = frames
                    .iter()
                    .map(|&(node, raw, len)| {
                        tag += 1;
                        let mut data = [0x5A; 8];
                        data[..2].copy_from_slice(&tag.to_be_bytes());
                        let id = Id::from(StandardId::new(raw).expect("id"));
                        (node, CanFrame::from_parts(id, data, len.max(2) as u8).expect("<= 8"))
                    })
                    .collect();
                match r.bus.submit_batch(now, &batch) {
                    Ok(_) => accepted += batch.len(),
                    Err(BusError::QueueFull { .. } | BusError::BusOff { .. }) => {}
                    Err(e) => prop_assert!(false, "unexpected {}", e),
                }
            }
            r.drive(SimTime::MAX)?;
            prop_assert!(r.bus.idle() && r.bus.next_event().is_none());
            let tag_of = |d: &Delivered| u16::from_be_bytes([d.frame.bytes()[0], d.frame.bytes()[1]]);
            // Conservation: every accepted frame was delivered once (maybe dropped) or flushed.
            let s = r.bus.stats().clone();
            let originals: Vec<&Delivered> = r.delivered.iter().filter(|d| !d.duplicate).collect();
            let mut tags: Vec<u16> = originals.iter().map(|d| tag_of(d)).collect();
            tags.sort_unstable();
            tags.dedup();
            prop_assert_eq!(tags.len(), originals.len());
            prop_assert_eq!(originals.len() as u64 + s.flushed.iter().sum::<u64>(), accepted as u64);
            prop_assert_eq!(s.frames as usize, r.delivered.len());
            let dropped = r.delivered.iter().filter(|d| d.dropped).count();
            prop_assert_eq!(s.dropped as usize, dropped);
            // Per node: a copy directly follows its original; one id is never reordered.
            for node in 0..4 {
                let mine: Vec<&Delivered> = r.delivered.iter().filter(|d| d.from == node).collect();
                for (i, d) in mine.iter().enumerate() {
                    if d.duplicate {
                        prop_assert!(i > 0 && !mine[i - 1].duplicate);
                        prop_assert_eq!(mine[i - 1].frame, d.frame);
                    }
                    for e in &mine[i + 1..] {
                        if e.frame.id() == d.frame.id() {
                            prop_assert!(tag_of(e) >= tag_of(d), "{:?} after {:?}", e, d);
                        }
                    }
                }
            }
            // Busy time is the delivered frames' occupancy plus that of the error frames.
            let frames_busy = (r.delivered.iter())
                .map(|d| bits_to_time(u64::from(stuffed_bit_count(&d.frame)) + 3, rate))
                .fold(SimTime::ZERO, |a, b| a + b);
            prop_assert!(s.busy >= frames_busy);
            prop_assert_eq!(s.busy == frames_busy, s.error_frames == 0);
        }
    }
}
