//! [`GainOffset`]: the linear transfer of a transducer or a signal-conditioning stage.

use super::{require_finite, Block, BlockError};
use crate::time::SimTime;

/// `y = gain * x + offset`: a transducer's sensitivity and zero offset (or any affine change of
/// units). Stateless.
///
/// The product and the sum are rounded separately (no fused multiply-add), the same on every
/// machine.
#[derive(Clone, Debug, PartialEq)]
pub struct GainOffset {
    /// Output units per input unit (e.g. V/deg for a potentiometer). Finite.
    pub gain: f64,
    /// Output at zero input, in output units (e.g. V). Finite.
    pub offset: f64,
}

impl GainOffset {
    const NAME: &'static str = "GainOffset";

    /// A gain and offset; both must be finite.
    pub fn new(gain: f64, offset: f64) -> Result<Self, BlockError> {
        require_finite(Self::NAME, "gain", gain)?;
        require_finite(Self::NAME, "offset", offset)?;
        Ok(GainOffset { gain, offset })
    }
}

impl Block for GainOffset {
    #[inline]
    fn step(&mut self, _t: SimTime, x: f64) -> f64 {
        self.gain * x + self.offset
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_gain_offset_is_exact() {
        let mut b = GainOffset::new(0.5, -2.0).expect("valid");
        let t = SimTime::ZERO;
        assert_eq!(b.step(t, 0.0), -2.0);
        assert_eq!(b.step(t, 4.0), 0.0);
        assert_eq!(b.step(t, -6.0), -5.0);
        assert_eq!(b.step(t, 1e6), 499_998.0);
        assert!(b.step(t, f64::NAN).is_nan());
        let mut id = GainOffset::new(1.0, 0.0).expect("valid");
        assert_eq!(id.step(t, 0.1).to_bits(), 0.1f64.to_bits());
    }

    #[test]
    fn blocks_gain_offset_refuses_non_finite() {
        assert!(matches!(
            GainOffset::new(f64::NAN, 0.0),
            Err(BlockError::OutOfRange { field: "gain", .. })
        ));
        assert!(matches!(
            GainOffset::new(1.0, f64::INFINITY),
            Err(BlockError::OutOfRange {
                field: "offset",
                ..
            })
        ));
    }
}
