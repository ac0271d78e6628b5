//! Timing: a pure transport delay ([`DelayLine`]) and a frame-synchronous zero-order hold
//! ([`SampleHold`]).

use super::{Block, BlockError};
use crate::time::SimTime;
use std::collections::VecDeque;

/// A pure transport delay (cable, bus, driver latency): the output at `t` is the input whose
/// sample time `ts` is the latest with `ts <= t - delay`; while no sample is that old (in
/// particular while `t < delay`), the output is `initial`.
///
/// Samples wait in a ring of `(time, value)` pairs; one is dropped as soon as a later sample is
/// old enough to be output, so memory is bounded by `delay / sample period + 1` entries and, once
/// the ring has grown to that size, a step allocates nothing. A zero `delay` passes the input
/// through. Irregular sampling is fine: the output is a step function of time, the input held
/// since its latest sample, shifted by `delay`.
#[derive(Clone, Debug)]
pub struct DelayLine {
    /// Transport delay. Any value; zero passes through.
    pub delay: SimTime,
    /// Output before the first sample has aged by `delay`, and again after [`Block::reset`], in
    /// signal units.
    pub initial: f64,
    /// Samples not yet output, oldest first, all with `ts > t_last - delay`.
    pending: VecDeque<(SimTime, f64)>,
    /// The current output.
    current: f64,
}

impl DelayLine {
    /// A delay of `delay` with output `initial` until the first sample comes out. Every value is
    /// accepted (the `Result` keeps the constructors uniform).
    pub fn new(delay: SimTime, initial: f64) -> Result<Self, BlockError> {
        Ok(DelayLine {
            delay,
            initial,
            pending: VecDeque::new(),
            current: initial,
        })
    }

    /// How many samples are waiting to come out.
    pub fn buffered(&self) -> usize {
        self.pending.len()
    }
}

impl Block for DelayLine {
    #[inline]
    fn step(&mut self, t: SimTime, x: f64) -> f64 {
        self.pending.push_back((t, x));
        if let Some(cutoff) = t.as_nanos().checked_sub(self.delay.as_nanos()) {
            while let Some(&(ts, v)) = self.pending.front() {
                if ts.as_nanos() > cutoff {
                    break;
                }
                self.current = v;
                self.pending.pop_front();
            }
        }
        self.current
    }

    fn reset(&mut self) {
        self.pending.clear();
        self.current = self.initial;
    }
}

/// A zero-order hold synchronous to a frame clock: a hobby servo's 20 ms PWM frame, where a new
/// servo-write value takes effect only at the next pulse.
///
/// Frame boundaries are at `b_k = phase + k * period`, `k = 0, 1, 2, …`. The output at `t` is the
/// input value current at the latest boundary `b <= t`, where the value current at `b` is the `x`
/// of the last call whose time is `<= b`:
///
/// * a call exactly at a boundary takes its own `x` (the value is current at `b`), and so does
///   every further call at that same time: the last value given at `b` wins, whatever order the
///   caller issues same-time calls in;
/// * if a boundary falls strictly between two calls, the earlier call's `x` is taken, and the
///   later call's `x` waits for the next boundary;
/// * if several boundaries pass between two calls, the earlier call's `x` is taken at all of them;
/// * before the first boundary (`t < phase`), or at a boundary that precedes every call, the
///   value is `initial`.
///
/// So with `period = 20 ms`, `phase = 0` and 1 ms calls, an input change at 25 ms appears at
/// 40 ms, not before. Each step is O(1) however long the gap since the last call.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleHold {
    /// Frame period. `> 0`.
    pub period: SimTime,
    /// Time of the first frame boundary.
    pub phase: SimTime,
    /// Output before the first boundary that has an input, and again after [`Block::reset`], in
    /// signal units.
    pub initial: f64,
    /// The output.
    held: f64,
    /// The previous call's input (`initial` before any call).
    last_input: f64,
    /// The first boundary not yet processed.
    next_boundary: SimTime,
    /// The latest boundary processed, if any.
    last_boundary: Option<SimTime>,
}

impl SampleHold {
    /// A hold with frames every `period` (`> 0`) starting at `phase`, outputting `initial` until
    /// the first boundary that has an input.
    pub fn new(period: SimTime, phase: SimTime, initial: f64) -> Result<Self, BlockError> {
        if period == SimTime::ZERO {
            return Err(BlockError::TimeOutOfRange {
                block: "SampleHold",
                field: "period",
                value: period,
                allowed: "> 0",
            });
        }
        Ok(SampleHold {
            period,
            phase,
            initial,
            held: initial,
            last_input: initial,
            next_boundary: phase,
            last_boundary: None,
        })
    }

    /// The next frame boundary the hold will take a value at.
    pub fn next_boundary(&self) -> SimTime {
        self.next_boundary
    }
}

impl Block for SampleHold {
    #[inline]
    fn step(&mut self, t: SimTime, x: f64) -> f64 {
        if t >= self.next_boundary {
            // The `max` keeps a period set to zero after `new` from dividing by zero.
            let p = self.period.as_nanos().max(1);
            let frames = (t - self.next_boundary).as_nanos() / p;
            let latest = self.next_boundary + SimTime::from_nanos(frames * p);
            self.held = if latest == t { x } else { self.last_input };
            self.next_boundary = latest + self.period;
            self.last_boundary = Some(latest);
        } else if self.last_boundary == Some(t) {
            // Another call at the boundary just taken: its value is the current one at `b`.
            self.held = x;
        }
        self.last_input = x;
        self.held
    }

    fn reset(&mut self) {
        self.held = self.initial;
        self.last_input = self.initial;
        self.next_boundary = self.phase;
        self.last_boundary = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(v: u64) -> SimTime {
        SimTime::from_millis(v)
    }

    #[test]
    fn blocks_delay_step_appears_exactly_after_the_delay() {
        let mut d = DelayLine::new(ms(70), -1.0).expect("valid");
        for k in 0..2_000 {
            let t = ms(k);
            let x = if t >= SimTime::from_secs(1) { 1.0 } else { 0.0 };
            let expect = match k {
                0..=69 => -1.0,
                70..=1_069 => 0.0,
                _ => 1.0,
            };
            assert_eq!(d.step(t, x), expect, "t {t}");
        }
    }

    #[test]
    fn blocks_delay_memory_stays_bounded_and_output_is_the_old_input() {
        let mut d = DelayLine::new(ms(70), 0.0).expect("valid");
        let input = |k: u64| ((k * 7_919) % 1_000) as f64;
        for k in 0..100_000u64 {
            let y = d.step(ms(k), input(k));
            if k >= 70 {
                assert_eq!(y, input(k - 70));
            }
            assert!(d.buffered() <= 70, "{} buffered at k {k}", d.buffered());
        }
        assert_eq!(d.buffered(), 70);
    }

    #[test]
    fn blocks_delay_zero_passes_irregular_sampling_holds_and_reset_forgets() {
        let mut z = DelayLine::new(SimTime::ZERO, 5.0).expect("valid");
        assert_eq!(z.step(ms(0), 1.5), 1.5);
        assert_eq!(z.step(ms(3), -2.0), -2.0);
        assert_eq!(z.buffered(), 0);

        let mut d = DelayLine::new(ms(10), 9.0).expect("valid");
        assert_eq!(d.step(ms(0), 0.0), 9.0);
        assert_eq!(d.step(ms(3), 3.0), 9.0);
        assert_eq!(d.step(ms(7), 7.0), 9.0);
        assert_eq!(d.step(ms(15), 15.0), 3.0); // latest ts <= 5 ms
        assert_eq!(d.step(ms(16), 16.0), 3.0); // latest ts <= 6 ms
        assert_eq!(d.step(ms(17), 17.0), 7.0);
        assert_eq!(d.step(ms(26), 26.0), 16.0); // latest ts <= 16 ms; 15 ms dropped
        assert_eq!(d.step(ms(30), 30.0), 17.0); // latest ts <= 20 ms
        assert_eq!(d.buffered(), 2); // 26 ms and 30 ms
        d.reset();
        assert_eq!(d.buffered(), 0);
        assert_eq!(d.step(ms(31), 31.0), 9.0);
    }

    #[test]
    fn blocks_delay_first_sample_at_zero_waits_for_the_delay() {
        // t - delay must not saturate to zero and release the t = 0 sample early.
        let mut d = DelayLine::new(ms(70), -1.0).expect("valid");
        assert_eq!(d.step(SimTime::ZERO, 4.0), -1.0);
        assert_eq!(d.step(ms(69), 4.0), -1.0);
        assert_eq!(d.step(ms(70), 4.0), 4.0);
    }

    /// The documented semantics, by brute force over the whole call history.
    fn reference(period: u64, phase: u64, initial: f64, calls: &[(u64, f64)]) -> f64 {
        let &(t, _) = calls.last().expect("a call");
        if t < phase {
            return initial;
        }
        let b = phase + (t - phase) / period * period;
        calls
            .iter()
            .rev()
            .find(|&&(ts, _)| ts <= b)
            .map_or(initial, |&(_, x)| x)
    }

    #[test]
    fn blocks_sample_hold_change_at_25ms_appears_at_40ms() {
        let mut h = SampleHold::new(ms(20), SimTime::ZERO, -1.0).expect("valid");
        for k in 0..=60 {
            let x = if k >= 25 { 1.0 } else { 0.0 };
            let y = h.step(ms(k), x);
            let expect = if k >= 40 { 1.0 } else { 0.0 };
            assert_eq!(y, expect, "t {k} ms");
        }
    }

    #[test]
    fn blocks_sample_hold_boundary_between_calls_takes_the_earlier_input() {
        let mut h = SampleHold::new(ms(20), SimTime::ZERO, -1.0).expect("valid");
        let mut calls = Vec::new();
        // Calls every 3 ms; the input is the call time in ms.
        for k in (0..=99).step_by(3) {
            let x = k as f64;
            calls.push((k * 1_000_000, x));
            let y = h.step(ms(k), x);
            assert_eq!(y, reference(20_000_000, 0, -1.0, &calls), "t {k} ms");
            match k {
                0..=18 => assert_eq!(y, 0.0),   // boundary 0 ms, call at 0 ms
                21..=39 => assert_eq!(y, 18.0), // boundary 20 ms, between 18 and 21
                42..=57 => assert_eq!(y, 39.0), // 42 ms's own input waits for 60 ms
                60..=78 => assert_eq!(y, 60.0), // a call exactly on the boundary
                _ => {}
            }
        }
    }

    #[test]
    fn blocks_sample_hold_phase_gaps_and_reset() {
        let mut h = SampleHold::new(ms(20), ms(5), 7.0).expect("valid");
        assert_eq!(h.step(ms(0), 1.0), 7.0);
        assert_eq!(h.step(ms(4), 2.0), 7.0);
        assert_eq!(h.step(ms(5), 3.0), 3.0);
        assert_eq!(h.step(ms(24), 4.0), 3.0);
        // A long gap: boundaries 25..=985 all take 4.0; the call at 985 is exactly on one.
        assert_eq!(h.step(ms(985), 5.0), 5.0);
        assert_eq!(h.next_boundary(), ms(1005));
        assert_eq!(h.step(ms(1_004), 6.0), 5.0);
        assert_eq!(h.step(ms(1_010), 8.0), 6.0);
        h.reset();
        assert_eq!(h.next_boundary(), ms(5));
        assert_eq!(h.step(ms(2), 1.0), 7.0);
        // Several calls at one boundary instant: the last value given there wins.
        let mut same = SampleHold::new(ms(20), SimTime::ZERO, 0.0).expect("valid");
        assert_eq!(same.step(ms(20), 1.0), 1.0);
        assert_eq!(same.step(ms(20), 2.0), 2.0);
        assert_eq!(same.step(ms(21), 3.0), 2.0);
        assert_eq!(same.step(ms(21), 4.0), 2.0);
        // A first call after the first boundary: that boundary had no input yet.
        let mut late = SampleHold::new(ms(20), SimTime::ZERO, 7.0).expect("valid");
        assert_eq!(late.step(ms(10), 1.0), 7.0);
        assert_eq!(late.step(ms(20), 2.0), 2.0);
        assert_eq!(
            SampleHold::new(SimTime::ZERO, SimTime::ZERO, 0.0),
            Err(BlockError::TimeOutOfRange {
                block: "SampleHold",
                field: "period",
                value: SimTime::ZERO,
                allowed: "> 0",
            })
        );
    }

    #[test]
    fn blocks_sample_hold_matches_the_reference_on_irregular_calls() {
        let (period, phase) = (7_000_000u64, 3_000_000u64);
        let mut h = SampleHold::new(
            SimTime::from_nanos(period),
            SimTime::from_nanos(phase),
            -5.0,
        )
        .expect("valid");
        let mut calls = Vec::new();
        let mut t = 0u64;
        for i in 0..2_000u64 {
            // Gaps of 0 to 16 ms (pseudo-random, including repeats at the same time and calls
            // exactly on boundaries).
            t += (i * 2_654_435_761 % 17) * 1_000_000;
            let x = i as f64;
            calls.push((t, x));
            let y = h.step(SimTime::from_nanos(t), x);
            assert_eq!(
                y,
                reference(period, phase, -5.0, &calls),
                "call {i} at {t} ns"
            );
        }
    }
}
