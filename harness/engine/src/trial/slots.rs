//! The trial's calendar slots, by name: a typed front on [`Calendar`].

use crate::sched::Calendar;
use hilbench_core::SimTime;

/// A source of the trial's events. At equal times they are handled in this order: the bus
/// (so a frame that completes at the instant a controller wakes is in its inbox), the
/// publications in their order, the controller's wake-up, the trace, the watchdog, the
/// heartbeat monitor, the end.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub(super) enum Slot {
    /// The frame on the wire completes (or the bus has another event: a fault's release).
    Bus,
    /// The `k`-th periodic publication is due.
    Publication(usize),
    /// The controller wakes up.
    Wakeup,
    /// The trace samples.
    Trace,
    /// The command watchdog expires.
    Watchdog,
    /// The controller's heartbeat lapses.
    Heartbeat,
    /// The trial's end.
    End,
}

/// One pending time per [`Slot`], on a [`Calendar`] whose slot order is the tie order.
#[derive(Clone, Debug)]
pub(super) struct Slots {
    cal: Calendar,
    n_pub: usize,
}

impl Slots {
    /// The slots of a trial with `n_pub` publications, none pending.
    pub(super) fn new(n_pub: usize) -> Slots {
        Slots {
            cal: Calendar::new(n_pub + 6),
            n_pub,
        }
    }

    #[inline]
    fn index(&self, slot: Slot) -> usize {
        let n = self.n_pub;
        match slot {
            Slot::Bus => 0,
            Slot::Publication(k) => 1 + k,
            Slot::Wakeup => 1 + n,
            Slot::Trace => 2 + n,
            Slot::Watchdog => 3 + n,
            Slot::Heartbeat => 4 + n,
            Slot::End => 5 + n,
        }
    }

    #[inline]
    fn slot(&self, index: usize) -> Slot {
        let n = self.n_pub;
        match index {
            0 => Slot::Bus,
            i if i <= n => Slot::Publication(i - 1),
            i => match i - n {
                1 => Slot::Wakeup,
                2 => Slot::Trace,
                3 => Slot::Watchdog,
                4 => Slot::Heartbeat,
                _ => Slot::End,
            },
        }
    }

    /// Sets (or replaces) the pending event of `slot`.
    #[inline]
    pub(super) fn set(&mut self, slot: Slot, t: SimTime) {
        let i = self.index(slot);
        self.cal.set(i, t);
    }

    /// Clears the pending event of `slot`.
    #[inline]
    pub(super) fn clear(&mut self, slot: Slot) {
        let i = self.index(slot);
        self.cal.clear(i);
    }

    /// The earliest pending event (first in the tie order on ties), without removing it.
    #[inline]
    pub(super) fn peek(&self) -> Option<(Slot, SimTime)> {
        self.cal.peek().map(|(i, t)| (self.slot(i), t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ties_go_in_the_documented_order_and_slots_round_trip() {
        let all = |n: usize| {
            let mut v = vec![Slot::Bus];
            v.extend((0..n).map(Slot::Publication));
            v.extend([
                Slot::Wakeup,
                Slot::Trace,
                Slot::Watchdog,
                Slot::Heartbeat,
                Slot::End,
            ]);
            v
        };
        for n in [0, 1, 3] {
            let mut s = Slots::new(n);
            let t = SimTime::from_millis(7);
            for &slot in all(n).iter().rev() {
                s.set(slot, t);
            }
            let mut seen = Vec::new();
            while let Some((slot, at)) = s.peek() {
                assert_eq!(at, t);
                seen.push(slot);
                s.clear(slot);
            }
            assert_eq!(seen, all(n), "{n} publications");
        }
        let mut s = Slots::new(2);
        s.set(Slot::End, SimTime::from_millis(1));
        s.set(Slot::Publication(1), SimTime::from_millis(2));
        assert_eq!(s.peek(), Some((Slot::End, SimTime::from_millis(1))));
    }
}
