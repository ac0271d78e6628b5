//! The simulated CAN bus: exact frame lengths on the wire ([`bits`]) and a virtual-time bus with
//! per-node transmit queues and priority arbitration ([`sim`]).
//!
//! The tests here drive [`SimBus`] with random workloads through an event loop and check every
//! delivery against the frames that were waiting when its transmission was committed.

pub mod bits;
pub mod sim;

pub use bits::{frame_duration, stuffed_bit_count, INTERFRAME_BITS};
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
