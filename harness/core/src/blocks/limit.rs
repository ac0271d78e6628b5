//! Limits: [`Clip`] (a sensor's output rails), [`Saturation`] (an actuator's command or travel
//! limits) and [`RateLimit`] (an actuator's slew rate).

use super::{clamp_keep_nan, require, require_ordered, Block, BlockError};
use crate::time::SimTime;

/// Checks the bounds of [`Clip`] and [`Saturation`]: not NaN (infinite means unbounded), and
/// `min <= max`.
fn check_bounds(block: &'static str, min: f64, max: f64) -> Result<(), BlockError> {
    require(!min.is_nan(), block, "min", min, "not NaN")?;
    require(!max.is_nan(), block, "max", max, "not NaN")?;
    require_ordered(block, ("min", min), ("max", max), false)
}

/// `y = x` limited to `[min, max]`: the output rails of a sensor or conditioning amplifier. NaN
/// stays NaN. Stateless. (Same law as [`Saturation`]; two names so chains read as the hardware.)
#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    /// Lower rail, in signal units. Not NaN; `-inf` for none.
    pub min: f64,
    /// Upper rail, in signal units. Not NaN, `>= min`; `+inf` for none.
    pub max: f64,
}

impl Clip {
    /// Rails `min <= max` (either may be infinite, neither NaN).
    pub fn new(min: f64, max: f64) -> Result<Self, BlockError> {
        check_bounds("Clip", min, max)?;
        Ok(Clip { min, max })
    }
}

impl Block for Clip {
    #[inline]
    fn step(&mut self, _t: SimTime, x: f64) -> f64 {
        clamp_keep_nan(x, self.min, self.max)
    }
}

/// `y = x` limited to `[min, max]`: an actuator's command range or travel stops. NaN stays NaN.
/// Stateless.
#[derive(Clone, Debug, PartialEq)]
pub struct Saturation {
    /// Lower limit, in command units. Not NaN; `-inf` for none.
    pub min: f64,
    /// Upper limit, in command units. Not NaN, `>= min`; `+inf` for none.
    pub max: f64,
}

impl Saturation {
    /// Limits `min <= max` (either may be infinite, neither NaN).
    pub fn new(min: f64, max: f64) -> Result<Self, BlockError> {
        check_bounds("Saturation", min, max)?;
        Ok(Saturation { min, max })
    }
}

impl Block for Saturation {
    #[inline]
    fn step(&mut self, _t: SimTime, x: f64) -> f64 {
        clamp_keep_nan(x, self.min, self.max)
    }
}

/// A slew-rate limit: the output moves toward the input by at most
/// `max_rate_per_s * (t - t_prev)` per call, where `t_prev` is the previous call's time. The first
/// call (and the first after [`Block::reset`]) passes its input through.
///
/// Two calls at the same time move the output by nothing. A NaN input makes the output NaN and
/// leaves the limiter at NaN until it is reset (a fault stays visible).
#[derive(Clone, Debug, PartialEq)]
pub struct RateLimit {
    /// Largest rate of change of the output, in signal units per second. Finite, `>= 0`.
    pub max_rate_per_s: f64,
    /// The previous call's time and output.
    last: Option<(SimTime, f64)>,
}

impl RateLimit {
    /// A limit of `max_rate_per_s` (finite, `>= 0`) units per second.
    pub fn new(max_rate_per_s: f64) -> Result<Self, BlockError> {
        require(
            (0.0..=f64::MAX).contains(&max_rate_per_s),
            "RateLimit",
            "max_rate_per_s",
            max_rate_per_s,
            "finite, >= 0",
        )?;
        Ok(RateLimit {
            max_rate_per_s,
            last: None,
        })
    }

    /// The previous output, if there has been a call since construction or reset.
    pub fn output(&self) -> Option<f64> {
        self.last.map(|(_, y)| y)
    }
}

impl Block for RateLimit {
    #[inline]
    fn step(&mut self, t: SimTime, x: f64) -> f64 {
        let y = match self.last {
            None => x,
            Some((t_prev, y_prev)) => {
                let max_step = self.max_rate_per_s * (t - t_prev).as_secs_f64();
                y_prev + clamp_keep_nan(x - y_prev, -max_step, max_step)
            }
        };
        self.last = Some((t, y));
        y
    }

    fn reset(&mut self) {
        self.last = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const T: SimTime = SimTime::ZERO;

    #[test]
    fn blocks_clip_and_saturation_limit() {
        let mut c = Clip::new(-1.0, 2.0).expect("valid");
        let mut s = Saturation::new(-1.0, 2.0).expect("valid");
        for (x, y) in [
            (-5.0, -1.0),
            (-1.0, -1.0),
            (0.5, 0.5),
            (2.0, 2.0),
            (9.0, 2.0),
        ] {
            assert_eq!(c.step(T, x), y);
            assert_eq!(s.step(T, x), y);
        }
        assert!(c.step(T, f64::NAN).is_nan());
        assert!(s.step(T, f64::NAN).is_nan());
        let mut one_sided = Saturation::new(f64::NEG_INFINITY, 0.0).expect("valid");
        assert_eq!(one_sided.step(T, -1e300), -1e300);
        assert_eq!(one_sided.step(T, 1.0), 0.0);
        let mut point = Clip::new(3.0, 3.0).expect("valid");
        assert_eq!(point.step(T, -7.0), 3.0);
        assert!(matches!(
            Saturation::new(1.0, 0.0),
            Err(BlockError::InvertedBounds { .. })
        ));
        assert!(Clip::new(f64::NAN, 0.0).is_err());
        assert!(Clip::new(0.0, f64::NAN).is_err());
    }

    #[test]
    fn blocks_rate_limit_ramps_at_exactly_the_rate() {
        // 2 units/s, sampled every 1 ms, step from 0 to 1 at t = 0 after a first sample of 0.
        let mut r = RateLimit::new(2.0).expect("valid");
        assert_eq!(r.step(T, 0.0), 0.0);
        for k in 1..=1000u32 {
            let t = SimTime::from_millis(u64::from(k));
            let y = r.step(t, 1.0);
            let expect = (2.0 * t.as_secs_f64()).min(1.0);
            assert!((y - expect).abs() < 1e-12, "t {t}: {y} vs {expect}");
        }
        assert_eq!(r.output(), Some(1.0));
        // Downward the same, and a ramp input at exactly the rate is followed with no lag.
        let mut d = RateLimit::new(2.0).expect("valid");
        for k in 0..=500u32 {
            let t = SimTime::from_millis(u64::from(k));
            let x = -2.0 * t.as_secs_f64();
            assert!((d.step(t, x) - x).abs() < 1e-12);
        }
    }

    #[test]
    fn blocks_rate_limit_first_call_passes_and_reset_forgets() {
        let mut r = RateLimit::new(1.0).expect("valid");
        assert_eq!(r.output(), None);
        assert_eq!(r.step(SimTime::from_secs(5), 100.0), 100.0);
        assert_eq!(r.step(SimTime::from_secs(5), -100.0), 100.0); // no time, no movement
        assert_eq!(r.step(SimTime::from_secs(6), -100.0), 99.0);
        r.reset();
        assert_eq!(r.step(SimTime::from_secs(7), -100.0), -100.0);
        assert!(RateLimit::new(-1.0).is_err());
        assert!(RateLimit::new(f64::INFINITY).is_err());
        assert!(RateLimit::new(f64::NAN).is_err());
    }

    proptest! {
        #[test]
        fn blocks_prop_saturation_stays_within_bounds(
            a in -1e6f64..1e6,
            b in -1e6f64..1e6,
            xs in proptest::collection::vec(-1e9f64..1e9, 1..200),
        ) {
            let (min, max) = if a <= b { (a, b) } else { (b, a) };
            let mut s = Saturation::new(min, max).expect("valid");
            for x in xs {
                let y = s.step(T, x);
                prop_assert!((min..=max).contains(&y), "{y} outside [{min}, {max}]");
                if (min..=max).contains(&x) {
                    prop_assert_eq!(y, x);
                }
            }
        }

        #[test]
        fn blocks_prop_rate_limit_never_exceeds_the_rate(
            rate in 0.0f64..1e3,
            steps in proptest::collection::vec((0u64..50_000_000, -1e3f64..1e3), 1..200),
        ) {
            let mut r = RateLimit::new(rate).expect("valid");
            let mut t = SimTime::ZERO;
            let mut prev = r.step(t, 0.0);
            for (dt_ns, x) in steps {
                let dt = SimTime::from_nanos(dt_ns);
                t += dt;
                let y = r.step(t, x);
                let allowed = rate * dt.as_secs_f64();
                let moved = (y - prev).abs();
                prop_assert!(moved <= allowed * (1.0 + 1e-12) + 1e-12, "{moved} > {allowed}");
                // It moves as far as allowed, or reaches the input.
                prop_assert!(moved >= allowed * (1.0 - 1e-12) - 1e-12 || (y - x).abs() < 1e-9);
                prev = y;
            }
        }
    }
}
