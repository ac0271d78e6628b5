//! Loop-period models: when the controller under test wakes.
//!
//! Wake-up k happens at `phase_k + k·period + latency_k`:
//!
//! - **fixed**: `phase_k = phase`, no latency;
//! - **jittered** ([`Jitter`]): the latency models the controller's scheduling jitter: it is
//!   added to the nominal grid and never accumulates (a periodic timer, as a Simulink fixed-step
//!   loop or an RTOS task has), and it is never negative (a wake-up is never early);
//! - **branch-dependent** ([`LoopPeriod::delay`]): a controller that reports an overrun (the
//!   code path it took was longer, 000 Figure 46) pushes this and every later wake-up out;
//! - **varying pass length** ([`PassVariation`]): a loop that runs its passes back to back
//!   with no timer interrupt (000 section 4.4) has each pass a little longer or shorter than
//!   nominal, and the next pass starts when it ends: a seeded draw per pass is added to
//!   `phase`, so the schedule drifts as a random walk and trials differ by their timing.
//!
//! The models combine. Wake-ups stay strictly increasing.

use hilbench_core::rng::ComponentRng;
use hilbench_core::scenario::{Jitter, PassVariation};
use hilbench_core::SimTime;

/// The wake-up schedule of one trial.
#[derive(Clone, Debug)]
pub struct LoopPeriod {
    period: SimTime,
    phase: SimTime,
    jitter: Option<Jitter>,
    rng: ComponentRng,
    variation: Option<PassVariation>,
    /// A stream of its own, so adding a variation leaves a scenario's jitter draws unchanged.
    variation_rng: ComponentRng,
    /// The passes' accumulated changes, ns (either sign).
    drift_ns: i64,
    k: u64,
    last: Option<SimTime>,
}

impl LoopPeriod {
    /// A schedule with nominal `period`, first wake-up at `phase`, optional latency; `seed` seeds
    /// the latency draws.
    pub fn new(period: SimTime, phase: SimTime, jitter: Option<Jitter>, seed: u64) -> Self {
        LoopPeriod {
            period,
            phase,
            jitter,
            rng: ComponentRng::new(seed, "dut.loop_period"),
            variation: None,
            variation_rng: ComponentRng::new(seed, "dut.loop_period.pass_variation"),
            drift_ns: 0,
            k: 0,
            last: None,
        }
    }

    /// The same schedule with each pass's length varied by `variation` (none: unchanged).
    pub fn with_pass_variation(mut self, variation: Option<PassVariation>) -> Self {
        self.variation = variation;
        self
    }

    /// The nominal period.
    pub fn period(&self) -> SimTime {
        self.period
    }

    /// Pushes this and every later wake-up out by `extra`: a sequential loop whose last pass
    /// took a slower code path (000 Figure 46) starts its next pass that much later.
    pub fn delay(&mut self, extra: SimTime) {
        self.phase += extra;
    }

    /// The next wake-up time.
    pub fn next_wake(&mut self) -> SimTime {
        // Without a variation (or a jitter) there is nothing to draw or add: zero is skipped.
        if let (true, Some(variation)) = (self.k > 0, self.variation) {
            // The pass that ends here lasted its nominal length plus this draw.
            let change_s = match variation {
                PassVariation::Uniform { max_s } => self.variation_rng.uniform_in(-max_s, max_s),
                PassVariation::Normal { sd_s } => {
                    (self.variation_rng.normal() * sd_s).clamp(-3.0 * sd_s, 3.0 * sd_s)
                }
            };
            // Bounded by validation below the period (< 10 s), so it fits an i64 of ns.
            self.drift_ns = self
                .drift_ns
                .saturating_add((change_s * 1e9).round() as i64);
        }
        let grid = self.phase + self.period.saturating_mul(self.k);
        let nominal = SimTime::from_nanos(grid.as_nanos().saturating_add_signed(self.drift_ns));
        self.k += 1;
        let latency = match self.jitter {
            None => None,
            Some(Jitter::Uniform { max_s }) => SimTime::from_secs_f64(self.rng.uniform() * max_s),
            Some(Jitter::Normal { sd_s }) => {
                SimTime::from_secs_f64((self.rng.normal() * sd_s).abs())
            }
        };
        let mut t = nominal + latency.unwrap_or(SimTime::ZERO);
        if let Some(last) = self.last {
            if t <= last {
                t = last + SimTime::from_nanos(1);
            }
        }
        self.last = Some(t);
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_period_is_the_grid() {
        let mut l = LoopPeriod::new(SimTime::from_millis(5), SimTime::from_millis(1), None, 0);
        let w: Vec<_> = (0..3).map(|_| l.next_wake()).collect();
        assert_eq!(w, [1, 6, 11].map(SimTime::from_millis));
    }

    #[test]
    fn uniform_latency_is_bounded_late_and_does_not_accumulate() {
        let (p, j) = (SimTime::from_millis(5), 0.002);
        let mut l = LoopPeriod::new(p, SimTime::ZERO, Some(Jitter::Uniform { max_s: j }), 4);
        let mut sum = 0.0;
        for k in 0..10_000u64 {
            let t = l.next_wake();
            let nominal = p.saturating_mul(k);
            assert!(
                t >= nominal && t <= nominal + SimTime::from_millis(2),
                "wake {k} at {t}"
            );
            sum += (t - nominal).as_secs_f64();
        }
        let mean = sum / 10_000.0;
        assert!((mean - j / 2.0).abs() < 5e-5, "mean latency {mean}");
    }

    #[test]
    fn pass_variation_accumulates_is_bounded_per_pass_and_seeded() {
        let p = SimTime::from_millis(40);
        let v = Some(PassVariation::Uniform { max_s: 0.005 });
        let wakes = |seed: u64, v: Option<PassVariation>| -> Vec<SimTime> {
            let mut l =
                LoopPeriod::new(p, SimTime::from_millis(1), None, seed).with_pass_variation(v);
            (0..2000).map(|_| l.next_wake()).collect()
        };
        let a = wakes(3, v);
        assert_eq!(a, wakes(3, v), "same seed, same schedule");
        assert_ne!(a, wakes(4, v), "another trial, another schedule");
        assert_eq!(
            a[0],
            SimTime::from_millis(1),
            "the first pass starts on time"
        );
        // Every pass within ±5 ms of 40 ms.
        for w in a.windows(2) {
            let d = (w[1] - w[0]).as_secs_f64();
            assert!((0.035 - 1e-9..=0.045 + 1e-9).contains(&d), "pass of {d} s");
        }
        // The drift is a random walk: after n passes its SD is max/√3·√n (≈ 0.13 s for 1999
        // passes of ±5 ms); over many seeds the mean drift is near zero and its SD near that.
        let drift: Vec<f64> = (0..200u64)
            .map(|s| {
                let w = wakes(s, v);
                (w[1999] - SimTime::from_millis(1)).as_secs_f64() - 1999.0 * 0.04
            })
            .collect();
        let mean = drift.iter().sum::<f64>() / 200.0;
        let sd = (drift.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / 200.0).sqrt();
        let expect = 0.005 / 3f64.sqrt() * 1999f64.sqrt();
        assert!(mean.abs() < 0.3 * expect, "mean drift {mean}");
        assert!((sd / expect - 1.0).abs() < 0.2, "drift SD {sd} vs {expect}");
        // Normal: clipped to ±3 SD.
        let n = wakes(5, Some(PassVariation::Normal { sd_s: 0.004 }));
        for w in n.windows(2) {
            let d = (w[1] - w[0]).as_secs_f64();
            assert!((0.028 - 1e-9..=0.052 + 1e-9).contains(&d), "pass of {d} s");
        }
        // Adding a variation leaves the jitter's own draws alone: the same latency on the
        // shifted grid.
        let j = Some(Jitter::Uniform { max_s: 0.002 });
        let mut plain = LoopPeriod::new(p, SimTime::from_secs(1), j, 9);
        let mut varied = LoopPeriod::new(p, SimTime::from_secs(1), j, 9).with_pass_variation(v);
        for _ in 0..100 {
            let a = plain.next_wake().as_nanos() as i64;
            let b = varied.next_wake().as_nanos() as i64;
            assert_eq!(b - varied.drift_ns, a);
        }
    }

    #[test]
    fn wakes_strictly_increase_even_with_latency_longer_than_the_period() {
        let mut l = LoopPeriod::new(
            SimTime::from_micros(10),
            SimTime::ZERO,
            Some(Jitter::Normal { sd_s: 1e-3 }),
            1,
        );
        let mut last = None;
        for _ in 0..1000 {
            let t = l.next_wake();
            assert!(last.is_none_or(|l| t > l));
            last = Some(t);
        }
    }
}
