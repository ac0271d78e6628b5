//! Shared sensor and actuator signal blocks.
//!
//! A sensor chain turns a physical quantity into what the controller under test reads (gain and
//! offset, noise, spikes, mains hum, an ADC); an actuator chain turns the controller's command into
//! what the rig's motor does (transport delay, the servo's PWM frame, a slew-rate limit, deadband,
//! gear backlash, saturation). Every stage is a [`Block`]: one scalar in, one scalar out, at a
//! virtual time.
//!
//! # Composition
//!
//! Blocks are plain structs, and a pair `(A, B)` is itself a block (A, then B), so a chain is a
//! nested tuple with a static type and no boxing or dynamic dispatch on the per-sample path:
//!
//! ```
//! use hilbench_core::blocks::{Adc, Block, GainOffset, GaussianNoise};
//! use hilbench_core::rng::ComponentRng;
//! use hilbench_core::SimTime;
//!
//! // A potentiometer: 0..270 deg onto 0..5 V, 2 mV of noise, a 10-bit ADC with a 5 V reference.
//! let mut pot = (
//!     GainOffset::new(5.0 / 270.0, 0.0)?,
//!     (
//!         GaussianNoise::new(0.002, ComponentRng::new(1, "pot.noise"))?,
//!         Adc::new(10, 0.0, 5.0)?,
//!     ),
//! );
//! let counts = pot.step(SimTime::from_millis(1), 135.0);
//! assert!((508.0..=516.0).contains(&counts)); // 2.5 V is code 512; the noise is 0.4 LSB RMS
//! # Ok::<(), hilbench_core::blocks::BlockError>(())
//! ```
//!
//! # Conventions
//!
//! * Parameters are `pub` fields and are validated by each block's `new`; a field changed later
//!   is not re-checked (no step panics on it, but its output is then unspecified).
//! * A NaN input stays NaN through every block (a sensor or harness fault must stay visible);
//!   stateful blocks document what a NaN does to their state.
//! * Random blocks own their [`ComponentRng`](crate::rng::ComponentRng); their draw pattern is
//!   documented so a seed reproduces a run bit for bit.

use crate::time::SimTime;

mod gain;
mod limit;
mod noise;
mod nonlinear;
mod quantize;
mod timing;

pub use gain::GainOffset;
pub use limit::{Clip, RateLimit, Saturation};
pub use noise::{GaussianNoise, MainsHum, Spikes};
pub use nonlinear::{Backlash, Deadband};
pub use quantize::{Adc, Quantize};
pub use timing::{DelayLine, SampleHold};

/// One scalar signal-processing stage of a sensor or actuator chain.
pub trait Block {
    /// Process the sample `x` taken at virtual time `t`. Calls come with non-decreasing `t`.
    fn step(&mut self, t: SimTime, x: f64) -> f64;
    /// Forget all state (history, last output); parameters and the RNG stream position are kept.
    fn reset(&mut self) {}
}

/// A chain: `A`, then `B`, at the same time `t`. Nest pairs for longer chains.
impl<A: Block, B: Block> Block for (A, B) {
    #[inline]
    fn step(&mut self, t: SimTime, x: f64) -> f64 {
        let y = self.0.step(t, x);
        self.1.step(t, y)
    }

    fn reset(&mut self) {
        self.0.reset();
        self.1.reset();
    }
}

/// A block parameter that `new` refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BlockError {
    /// A scalar parameter is outside its allowed range (NaN is always outside).
    #[error("{block}: {field} = {value} is out of range (allowed: {allowed})")]
    OutOfRange {
        /// The block type, e.g. `Spikes`.
        block: &'static str,
        /// The parameter, e.g. `probability`.
        field: &'static str,
        /// The refused value.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// A lower bound lies above its upper bound.
    #[error(
        "{block}: {min_field} = {min} and {max_field} = {max} are inverted (allowed: {allowed})"
    )]
    InvertedBounds {
        /// The block type, e.g. `Saturation`.
        block: &'static str,
        /// The lower bound's parameter name.
        min_field: &'static str,
        /// The lower bound.
        min: f64,
        /// The upper bound's parameter name.
        max_field: &'static str,
        /// The upper bound.
        max: f64,
        /// The required relation, e.g. `min <= max`.
        allowed: &'static str,
    },
    /// A time parameter is outside its allowed range.
    #[error("{block}: {field} = {value} is out of range (allowed: {allowed})")]
    TimeOutOfRange {
        /// The block type, e.g. `SampleHold`.
        block: &'static str,
        /// The parameter, e.g. `period`.
        field: &'static str,
        /// The refused value.
        value: SimTime,
        /// The allowed range, in words.
        allowed: &'static str,
    },
}

/// `Ok` when `ok` holds, else [`BlockError::OutOfRange`]. Callers pass a positive condition
/// (e.g. `(0.0..=1.0).contains(&p)`) so that NaN fails it.
#[inline]
fn require(
    ok: bool,
    block: &'static str,
    field: &'static str,
    value: f64,
    allowed: &'static str,
) -> Result<(), BlockError> {
    if ok {
        Ok(())
    } else {
        Err(BlockError::OutOfRange {
            block,
            field,
            value,
            allowed,
        })
    }
}

/// `Ok` when `value` is finite, else [`BlockError::OutOfRange`].
#[inline]
fn require_finite(block: &'static str, field: &'static str, value: f64) -> Result<(), BlockError> {
    require(value.is_finite(), block, field, value, "finite")
}

/// `Ok` when `min <= max` (or `min < max` if `strict`), else [`BlockError::InvertedBounds`].
fn require_ordered(
    block: &'static str,
    (min_field, min): (&'static str, f64),
    (max_field, max): (&'static str, f64),
    strict: bool,
) -> Result<(), BlockError> {
    let ok = if strict { min < max } else { min <= max };
    if ok {
        Ok(())
    } else {
        Err(BlockError::InvertedBounds {
            block,
            min_field,
            min,
            max_field,
            max,
            allowed: if strict { "min < max" } else { "min <= max" },
        })
    }
}

/// `x` limited to `[min, max]`; NaN passes through as NaN, and inverted bounds never panic
/// (unlike [`f64::clamp`]), so a field changed after `new` cannot crash a run.
#[inline]
fn clamp_keep_nan(x: f64, min: f64, max: f64) -> f64 {
    if x < min {
        min
    } else if x > max {
        max
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Records the times it saw and adds one.
    #[derive(Debug, Default)]
    struct AddOne {
        seen: Vec<SimTime>,
    }

    impl Block for AddOne {
        fn step(&mut self, t: SimTime, x: f64) -> f64 {
            self.seen.push(t);
            x + 1.0
        }
        fn reset(&mut self) {
            self.seen.clear();
        }
    }

    #[test]
    fn blocks_chain_runs_a_then_b_at_the_same_time() {
        let mut chain = (
            GainOffset::new(2.0, 0.0).expect("valid"),
            GainOffset::new(1.0, 3.0).expect("valid"),
        );
        // (5 * 2) + 3, not (5 + 3) * 2.
        assert_eq!(chain.step(SimTime::ZERO, 5.0), 13.0);

        let mut nested = (AddOne::default(), (AddOne::default(), AddOne::default()));
        let t = SimTime::from_millis(7);
        assert_eq!(nested.step(t, 0.0), 3.0);
        assert_eq!(nested.0.seen, [t]);
        assert_eq!(nested.1 .1.seen, [t]);
        nested.reset();
        assert!(nested.0.seen.is_empty() && nested.1 .0.seen.is_empty());
        assert!(nested.1 .1.seen.is_empty());
    }

    #[test]
    fn blocks_clamp_keeps_nan_and_never_panics() {
        assert_eq!(clamp_keep_nan(5.0, 0.0, 1.0), 1.0);
        assert_eq!(clamp_keep_nan(-5.0, 0.0, 1.0), 0.0);
        assert_eq!(clamp_keep_nan(0.25, 0.0, 1.0), 0.25);
        assert!(clamp_keep_nan(f64::NAN, 0.0, 1.0).is_nan());
        // Inverted bounds: no panic.
        let _ = clamp_keep_nan(0.5, 1.0, 0.0);
    }

    #[test]
    fn blocks_errors_are_structured_and_readable() {
        let e =
            require_ordered("Saturation", ("min", 2.0), ("max", 1.0), false).expect_err("inverted");
        assert_eq!(
            e,
            BlockError::InvertedBounds {
                block: "Saturation",
                min_field: "min",
                min: 2.0,
                max_field: "max",
                max: 1.0,
                allowed: "min <= max",
            }
        );
        assert!(require_ordered("Adc", ("v_min", 1.0), ("v_max", 1.0), true).is_err());
        assert!(require_ordered("Clip", ("min", 1.0), ("max", 1.0), false).is_ok());
        let e = require_finite("GainOffset", "gain", f64::NAN).expect_err("NaN");
        assert!(e.to_string().contains("GainOffset: gain = NaN"), "{e}");
    }
}
