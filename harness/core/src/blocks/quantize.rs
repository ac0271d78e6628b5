//! Quantisation: an [`Adc`] that turns a voltage into integer counts, and [`Quantize`] (rounding
//! to the nearest multiple of a step) for everything that is not an ADC.

use super::{clamp_keep_nan, require, require_finite, require_ordered, Block, BlockError};
use crate::time::SimTime;

/// An ideal `bits`-bit successive-approximation ADC, as in the ATmega2560 (`ADC = Vin * 1024 /
/// Vref` for its 10 bits): the output is the integer count, as `f64`,
///
/// ```text
/// counts = floor((x - v_min) / (v_max - v_min) * 2^bits), clipped to [0, 2^bits - 1]
/// ```
///
/// so code `k` covers inputs in `[v_min + k * LSB, v_min + (k + 1) * LSB)` with
/// `LSB = (v_max - v_min) / 2^bits`. `v_max` is the reference voltage, one LSB above the input
/// where the top code `2^bits - 1` starts: inputs at or above it (and `+inf`) read the top code,
/// inputs below `v_min` (and `-inf`) read 0. Stateless.
///
/// **A NaN input gives a NaN output**, not a count: a real converter would return some code, but
/// a NaN here is a fault upstream in the harness and must stay visible.
///
/// `(x - v_min) * 2^bits` is exact scaling by a power of two, so the only rounding before the
/// floor is one correctly rounded division: an input exactly on a code edge, such as
/// `v_min + k * LSB` when that is representable, reads `k`.
#[derive(Clone, Debug, PartialEq)]
pub struct Adc {
    /// Resolution in bits, `1..=24`.
    pub bits: u8,
    /// Input voltage (V) at the bottom of code 0 (0 V for a single-ended AVR input). Finite.
    pub v_min: f64,
    /// Reference voltage (V): `v_min + 2^bits * LSB`. Finite, `> v_min`.
    pub v_max: f64,
}

impl Adc {
    const NAME: &'static str = "Adc";

    /// A converter with `bits` (1..=24) bits over `[v_min, v_max)` volts (finite, `v_min < v_max`).
    pub fn new(bits: u8, v_min: f64, v_max: f64) -> Result<Self, BlockError> {
        require(
            (1..=24).contains(&bits),
            Self::NAME,
            "bits",
            f64::from(bits),
            "1..=24",
        )?;
        require_finite(Self::NAME, "v_min", v_min)?;
        require_finite(Self::NAME, "v_max", v_max)?;
        require_ordered(Self::NAME, ("v_min", v_min), ("v_max", v_max), true)?;
        Ok(Adc { bits, v_min, v_max })
    }

    /// The number of codes, `2^bits`, as `f64` (exact for every valid `bits`).
    #[inline]
    pub fn codes(&self) -> f64 {
        // The `min` keeps a field set out of range after `new` from overflowing the shift.
        (1u64 << self.bits.min(63)) as f64
    }

    /// One LSB, in volts.
    pub fn lsb(&self) -> f64 {
        (self.v_max - self.v_min) / self.codes()
    }
}

impl Block for Adc {
    #[inline]
    fn step(&mut self, _t: SimTime, x: f64) -> f64 {
        let codes = self.codes();
        let counts = ((x - self.v_min) * codes / (self.v_max - self.v_min)).floor();
        clamp_keep_nan(counts, 0.0, codes - 1.0)
    }
}

/// `y = round(x / step) * step`: rounding to the nearest multiple of `step` (a display
/// resolution, a fixed-point CAN signal, an encoder's count). Ties round away from zero
/// ([`f64::round`]). Not clipped; NaN stays NaN. Stateless.
///
/// For an ADC (floor, clipped counts) use [`Adc`].
#[derive(Clone, Debug, PartialEq)]
pub struct Quantize {
    /// The quantum, in signal units. Finite, `> 0`.
    pub step: f64,
}

impl Quantize {
    const NAME: &'static str = "Quantize";

    /// Rounding to multiples of `step` (finite, `> 0`).
    pub fn new(step: f64) -> Result<Self, BlockError> {
        require(
            step > 0.0 && step.is_finite(),
            Self::NAME,
            "step",
            step,
            "finite, > 0",
        )?;
        Ok(Quantize { step })
    }
}

impl Block for Quantize {
    #[inline]
    fn step(&mut self, _t: SimTime, x: f64) -> f64 {
        (x / self.step).round() * self.step
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: SimTime = SimTime::ZERO;

    fn avr() -> Adc {
        Adc::new(10, 0.0, 5.0).expect("valid")
    }

    #[test]
    fn blocks_adc_10_bit_closed_form() {
        let mut a = avr();
        let lsb = 5.0 / 1024.0;
        assert_eq!(a.lsb(), lsb);
        assert_eq!(a.step(T, 0.0), 0.0);
        assert_eq!(a.step(T, 5.0), 1023.0); // 1024 clipped to the top code
        assert_eq!(a.step(T, 2.5), 512.0);
        assert_eq!(a.step(T, lsb), 1.0);
        assert_eq!(a.step(T, lsb * (1.0 - 1e-12)), 0.0); // just below one LSB
        assert_eq!(a.step(T, 5.0 - lsb), 1023.0);
        assert_eq!(a.step(T, 5.0 - lsb * 1.000_001), 1022.0);
        assert_eq!(a.step(T, 1.0), 204.0); // 204.8
        assert_eq!(a.step(T, -0.3), 0.0);
        assert_eq!(a.step(T, 7.0), 1023.0);
        assert_eq!(a.step(T, f64::NEG_INFINITY), 0.0);
        assert_eq!(a.step(T, f64::INFINITY), 1023.0);
        assert!(a.step(T, f64::NAN).is_nan());
    }

    #[test]
    fn blocks_adc_every_code_edge_reads_its_code() {
        let mut a = avr();
        for k in 0..1024 {
            let edge = f64::from(k) * 5.0 / 1024.0;
            assert_eq!(a.step(T, edge), f64::from(k), "edge of code {k}");
            if k > 0 {
                let below = edge - 1e-9;
                assert_eq!(a.step(T, below), f64::from(k - 1), "below code {k}");
            }
        }
    }

    #[test]
    fn blocks_adc_offset_range_and_extreme_resolutions() {
        // Bipolar +-10 V, 12 bits: -10 V is code 0, 0 V is mid-scale.
        let mut b = Adc::new(12, -10.0, 10.0).expect("valid");
        assert_eq!(b.step(T, -10.0), 0.0);
        assert_eq!(b.step(T, 0.0), 2048.0);
        assert_eq!(b.step(T, 10.0), 4095.0);
        let mut one = Adc::new(1, 0.0, 5.0).expect("valid");
        assert_eq!(one.step(T, 2.499), 0.0);
        assert_eq!(one.step(T, 2.5), 1.0);
        assert_eq!(one.step(T, 100.0), 1.0);
        let mut wide = Adc::new(24, 0.0, 1.0).expect("valid");
        assert_eq!(wide.step(T, 1.0), 16_777_215.0);
        assert_eq!(wide.step(T, 0.5), 8_388_608.0);
    }

    #[test]
    fn blocks_adc_refuses_bad_parameters() {
        assert!(matches!(
            Adc::new(0, 0.0, 5.0),
            Err(BlockError::OutOfRange { field: "bits", .. })
        ));
        assert!(Adc::new(25, 0.0, 5.0).is_err());
        assert!(Adc::new(24, 0.0, 5.0).is_ok());
        assert!(matches!(
            Adc::new(10, 5.0, 5.0),
            Err(BlockError::InvertedBounds { .. })
        ));
        assert!(Adc::new(10, 5.0, 0.0).is_err());
        assert!(Adc::new(10, f64::NAN, 5.0).is_err());
        assert!(Adc::new(10, 0.0, f64::INFINITY).is_err());
    }

    #[test]
    fn blocks_quantize_rounds_to_nearest_multiple() {
        let mut q = Quantize::new(0.5).expect("valid");
        assert_eq!(q.step(T, 1.2), 1.0);
        assert_eq!(q.step(T, 1.3), 1.5);
        assert_eq!(q.step(T, 1.25), 1.5); // tie: away from zero
        assert_eq!(q.step(T, -1.25), -1.5);
        assert_eq!(q.step(T, -0.2), 0.0);
        assert_eq!(q.step(T, 1e6 + 0.2), 1e6);
        assert!(q.step(T, f64::NAN).is_nan());
        let mut tenth = Quantize::new(0.1).expect("valid");
        assert!((tenth.step(T, 0.349) - 0.3).abs() < 1e-15);
        assert!(Quantize::new(0.0).is_err());
        assert!(Quantize::new(-1.0).is_err());
        assert!(Quantize::new(f64::NAN).is_err());
        assert!(Quantize::new(f64::INFINITY).is_err());
    }
}
