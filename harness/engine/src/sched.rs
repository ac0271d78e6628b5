//! The discrete-event scheduler.
//!
//! A run has a small, fixed set of event sources — each periodic publication, the controller's
//! wake-up, the bus's next frame completion, the trace sampler, the end of the trial — and each
//! source has at most one pending event. So the calendar is one slot per source holding its next
//! time, and the next event is the earliest slot; ties go to the lower slot, whose order is fixed
//! by the engine (bus completions first, so a frame that completes at the instant a controller
//! wakes is in its inbox). A scan of a handful of slots beats a heap here and is deterministic by
//! construction.

use hilbench_core::SimTime;

/// One pending time per event source; [`SimTime::MAX`] means none.
#[derive(Clone, Debug)]
pub struct Calendar {
    next: Vec<SimTime>,
}

impl Calendar {
    /// A calendar with `slots` sources, none pending.
    pub fn new(slots: usize) -> Self {
        Calendar {
            next: vec![SimTime::MAX; slots],
        }
    }

    /// Sets (or replaces) the pending event of `slot`.
    #[inline]
    pub fn set(&mut self, slot: usize, t: SimTime) {
        self.next[slot] = t;
    }

    /// Clears the pending event of `slot`.
    #[inline]
    pub fn clear(&mut self, slot: usize) {
        self.next[slot] = SimTime::MAX;
    }

    /// The pending time of `slot`, if any.
    pub fn get(&self, slot: usize) -> Option<SimTime> {
        let t = self.next[slot];
        (t != SimTime::MAX).then_some(t)
    }

    /// The earliest pending event (lowest slot on ties), without removing it.
    #[inline]
    pub fn peek(&self) -> Option<(usize, SimTime)> {
        // A plain min-scan: strictly earlier wins, so ties keep the lowest slot; SimTime::MAX
        // (no event) never wins.
        let (mut best, mut best_t) = (usize::MAX, SimTime::MAX);
        for (slot, &t) in self.next.iter().enumerate() {
            if t < best_t {
                best = slot;
                best_t = t;
            }
        }
        (best != usize::MAX).then_some((best, best_t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn earliest_first_and_lowest_slot_on_ties() {
        let mut c = Calendar::new(4);
        assert_eq!(c.peek(), None);
        c.set(2, SimTime::from_millis(5));
        c.set(3, SimTime::from_millis(1));
        c.set(1, SimTime::from_millis(5));
        assert_eq!(c.peek(), Some((3, SimTime::from_millis(1))));
        c.clear(3);
        assert_eq!(c.peek(), Some((1, SimTime::from_millis(5))));
        c.clear(1);
        assert_eq!(c.peek(), Some((2, SimTime::from_millis(5))));
        assert_eq!(c.get(0), None);
    }
}
