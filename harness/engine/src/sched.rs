//! The discrete-event scheduler.
//!
//! A run has a small, fixed set of event sources — each periodic publication, the controller's
//! wake-up, the bus's next frame completion, the trace sampler, the end of the trial — and each
//! source has at most one pending event. So the calendar is one slot per source holding its next
//! time, and the next event is the earliest slot; ties go to the lower slot, whose order is fixed
//! by the engine (bus completions first, so a frame that completes at the instant a controller
//! wakes is in its inbox). A scan of a handful of slots beats a heap here and is deterministic by
//! construction.
//!
//! [`WakeSchedule`] is the one answer to "when does the controller wake next?": the trial loop,
//! replay and the closed-loop tests all ask it.

use crate::loop_period::LoopPeriod;
use hilbench_core::{SimTime, Step};

/// When the controller under test wakes, for one trial: on the scenario's loop period (its
/// [`LoopPeriod`]: phase, jitter, pass variation, and each step's overrun pushing the later
/// wake-ups out), or, for a controller on its own clock
/// ([`Capabilities::own_clock`](hilbench_core::Capabilities::own_clock)), every poll period
/// from time zero, whatever it reports.
///
/// ```
/// use hilbench_core::{SimTime, Step};
/// use hilbench_engine::loop_period::LoopPeriod;
/// use hilbench_engine::sched::WakeSchedule;
///
/// let ms = SimTime::from_millis;
/// let mut w = WakeSchedule::new(LoopPeriod::new(ms(5), ms(1), None, 1), None);
/// assert_eq!(w.first(), ms(1));
/// assert_eq!(w.next(ms(1), Step { overrun: ms(2) }), ms(8));
/// let mut polled = WakeSchedule::new(LoopPeriod::new(ms(5), ms(1), None, 1), Some(ms(1)));
/// assert_eq!(polled.first(), SimTime::ZERO);
/// assert_eq!(polled.next(SimTime::ZERO, Step { overrun: ms(2) }), ms(1));
/// ```
#[derive(Clone, Debug)]
pub struct WakeSchedule {
    loop_period: LoopPeriod,
    /// The poll period of a controller on its own clock (never zero).
    poll: Option<SimTime>,
}

impl WakeSchedule {
    /// The wake-ups of a controller on `loop_period`, or, when `own_clock` is a (non-zero) poll
    /// period, polled on it instead.
    pub fn new(loop_period: LoopPeriod, own_clock: Option<SimTime>) -> Self {
        WakeSchedule {
            loop_period,
            poll: own_clock.filter(|p| *p > SimTime::ZERO),
        }
    }

    /// The first wake-up.
    #[inline]
    pub fn first(&mut self) -> SimTime {
        match self.poll {
            Some(_) => SimTime::ZERO,
            None => self.loop_period.next_wake(),
        }
    }

    /// The wake-up after the one at `now`, whose step reported `step`: a slow code path pushes
    /// this and every later wake-up out by its overrun (000 Figure 46); a polled controller's
    /// overrun is its own business.
    #[inline]
    pub fn next(&mut self, now: SimTime, step: Step) -> SimTime {
        match self.poll {
            Some(p) => now + p,
            None => {
                self.loop_period.delay(step.overrun);
                self.loop_period.next_wake()
            }
        }
    }

    /// The poll period of a controller on its own clock; `None` on the loop period.
    pub fn poll_period(&self) -> Option<SimTime> {
        self.poll
    }

    /// The nominal time between wake-ups: the poll period, or the loop period.
    pub fn period(&self) -> SimTime {
        self.poll.unwrap_or(self.loop_period.period())
    }
}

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

    #[test]
    fn overruns_push_the_loop_out_and_a_polled_controller_keeps_its_clock() {
        let ms = SimTime::from_millis;
        let late = Step { overrun: ms(3) };
        let mut w = WakeSchedule::new(LoopPeriod::new(ms(10), ms(2), None, 7), None);
        assert_eq!((w.period(), w.poll_period()), (ms(10), None));
        let mut t = w.first();
        let mut wakes = vec![t];
        for step in [Step::ON_TIME, late, Step::ON_TIME, late] {
            t = w.next(t, step);
            wakes.push(t);
        }
        assert_eq!(wakes, [2, 12, 25, 35, 48].map(ms));
        // A zero poll period is no own clock.
        let mut zero = WakeSchedule::new(LoopPeriod::new(ms(10), ms(2), None, 7), Some(ms(0)));
        assert_eq!((zero.first(), zero.poll_period()), (ms(2), None));
        let mut p = WakeSchedule::new(LoopPeriod::new(ms(10), ms(2), None, 7), Some(ms(1)));
        assert_eq!((p.period(), p.poll_period()), (ms(1), Some(ms(1))));
        let mut t = p.first();
        let mut polls = vec![t];
        for _ in 0..3 {
            t = p.next(t, late);
            polls.push(t);
        }
        assert_eq!(polls, [0, 1, 2, 3].map(ms));
    }
}
