//! Servo and drive-train nonlinearities: [`Deadband`] (a servo's null offset and deadband) and
//! [`Backlash`] (gear play).

use super::{require, require_finite, Block, BlockError};
use crate::time::SimTime;

/// A servo input's null offset and deadband. **The output is measured from the null**: with
/// `d = x - center`,
///
/// ```text
/// y = 0                               if |d| <= half_width
/// y = d - sign(d) * half_width        otherwise
/// ```
///
/// so `y` is the effective drive command: zero in the band around the null, then continuous
/// and of slope 1 outside it. A servo whose null sits at -7.2 on its command scale, with a
/// ±0.5 deadband, is `Deadband::new(-7.2, 0.5)`: a command of -7.2 does not move it, and a
/// command of 0 drives it at 6.7. Stateless; NaN stays NaN. Inside the band the result may be
/// `-0.0` (equal to `0.0`).
#[derive(Clone, Debug, PartialEq)]
pub struct Deadband {
    /// The null: the input at which the drive is zero, in command units. Finite.
    pub center: f64,
    /// Half the width of the dead zone around `center`, in command units. Finite, `>= 0`.
    pub half_width: f64,
}

impl Deadband {
    const NAME: &'static str = "Deadband";

    /// A deadband of `±half_width` (finite, `>= 0`) around the null `center` (finite).
    pub fn new(center: f64, half_width: f64) -> Result<Self, BlockError> {
        require_finite(Self::NAME, "center", center)?;
        require(
            (0.0..=f64::MAX).contains(&half_width),
            Self::NAME,
            "half_width",
            half_width,
            "finite, >= 0",
        )?;
        Ok(Deadband { center, half_width })
    }
}

impl Block for Deadband {
    #[inline]
    fn step(&mut self, _t: SimTime, x: f64) -> f64 {
        let d = x - self.center;
        let excess = d.abs() - self.half_width;
        // `excess < 0` is false for NaN, so NaN passes through; otherwise a select, no branch.
        let magnitude = if excess < 0.0 { 0.0 } else { excess };
        magnitude.copysign(d)
    }
}

/// Gear play (backlash, a hysteresis of total width `width`): the driven side stays put until
/// the driving side `x` has taken up the play, then follows it at a distance of `width / 2`:
///
/// ```text
/// if x > position + width/2 { position = x - width/2 }
/// if x < position - width/2 { position = x + width/2 }
/// y = position
/// ```
///
/// After a reversal the output therefore stays unchanged while the input travels `width`. After
/// every call `|x - y| <= width / 2` (up to rounding). A NaN input leaves the position unchanged
/// and gives a NaN output.
#[derive(Clone, Debug, PartialEq)]
pub struct Backlash {
    /// Total play, in input units (e.g. deg at the output shaft). Finite, `>= 0`; 0 is the
    /// identity.
    pub width: f64,
    /// Position of the driven side at construction and after [`Block::reset`], in input units.
    /// Finite.
    pub initial_position: f64,
    /// Current position of the driven side.
    position: f64,
}

impl Backlash {
    const NAME: &'static str = "Backlash";

    /// Play of total `width` (finite, `>= 0`) with the driven side starting at `position`
    /// (finite).
    pub fn new(width: f64, position: f64) -> Result<Self, BlockError> {
        require(
            (0.0..=f64::MAX).contains(&width),
            Self::NAME,
            "width",
            width,
            "finite, >= 0",
        )?;
        require_finite(Self::NAME, "position", position)?;
        Ok(Backlash {
            width,
            initial_position: position,
            position,
        })
    }

    /// The driven side's current position (the last output).
    pub fn position(&self) -> f64 {
        self.position
    }
}

impl Block for Backlash {
    #[inline]
    fn step(&mut self, _t: SimTime, x: f64) -> f64 {
        let half = 0.5 * self.width;
        if x > self.position + half {
            self.position = x - half;
        } else if x < self.position - half {
            self.position = x + half;
        }
        // NaN compares false both ways, so the position is kept; the fault still shows.
        if x.is_nan() {
            x
        } else {
            self.position
        }
    }

    fn reset(&mut self) {
        self.position = self.initial_position;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;
    use proptest::prelude::*;

    const T: SimTime = SimTime::ZERO;

    #[test]
    fn blocks_deadband_zero_inside_shifted_outside() {
        let mut d = Deadband::new(0.0, 1.0).expect("valid");
        for (x, y) in [
            (0.0, 0.0),
            (0.75, 0.0),
            (-1.0, 0.0),
            (1.0, 0.0),
            (3.0, 2.0),
            (-3.5, -2.5),
        ] {
            assert_eq!(d.step(T, x), y, "x {x}");
        }
        assert!(d.step(T, f64::NAN).is_nan());
        let mut none = Deadband::new(2.0, 0.0).expect("valid");
        assert_eq!(none.step(T, 5.0), 3.0);
        assert_eq!(none.step(T, -1.0), -3.0);
    }

    #[test]
    fn blocks_deadband_subtracts_the_null() {
        let mut d = Deadband::new(-7.2, 0.5).expect("valid");
        assert_eq!(d.step(T, -7.2), 0.0);
        assert_eq!(d.step(T, -6.8), 0.0); // 0.4 above the null: in the band
        assert_eq!(d.step(T, -7.6), 0.0);
        assert_abs_diff_eq!(d.step(T, -6.0), 0.7, epsilon = 1e-12);
        assert_abs_diff_eq!(d.step(T, -8.0), -0.3, epsilon = 1e-12);
        assert_abs_diff_eq!(d.step(T, 0.0), 6.7, epsilon = 1e-12);
        assert_abs_diff_eq!(d.step(T, 10.0), 16.7, epsilon = 1e-12);
        assert!(Deadband::new(f64::NAN, 0.5).is_err());
        assert!(Deadband::new(0.0, -0.5).is_err());
    }

    #[test]
    fn blocks_backlash_reversal_travels_the_width_before_following() {
        let mut b = Backlash::new(2.0, 0.0).expect("valid");
        // Within the play of the start position: nothing moves.
        assert_eq!(b.step(T, 1.0), 0.0);
        assert_eq!(b.step(T, -1.0), 0.0);
        // Driving up: follows at width/2 behind.
        assert_eq!(b.step(T, 4.0), 3.0);
        assert_eq!(b.step(T, 10.0), 9.0);
        // Reversal: unchanged over a travel of `width` (10 -> 8).
        for x in [9.5, 9.0, 8.5, 8.0] {
            assert_eq!(b.step(T, x), 9.0, "x {x}");
        }
        // Then follows at width/2 ahead.
        assert_eq!(b.step(T, 7.5), 8.5);
        assert_eq!(b.step(T, 0.0), 1.0);
        // Reversing again: another full width of travel before it moves up.
        assert_eq!(b.step(T, 2.0), 1.0);
        assert_eq!(b.step(T, 2.5), 1.5);
        assert!(b.step(T, f64::NAN).is_nan());
        assert_eq!(b.position(), 1.5);
        b.reset();
        assert_eq!(b.position(), 0.0);
        let mut none = Backlash::new(0.0, 0.0).expect("valid");
        assert_eq!(none.step(T, -3.25), -3.25);
        assert!(Backlash::new(-1.0, 0.0).is_err());
        assert!(Backlash::new(1.0, f64::NAN).is_err());
    }

    proptest! {
        #[test]
        fn blocks_prop_backlash_output_within_half_width(
            width in 0.0f64..10.0,
            start in -10.0f64..10.0,
            xs in proptest::collection::vec(-100.0f64..100.0, 1..300),
        ) {
            let mut b = Backlash::new(width, start).expect("valid");
            let half = width / 2.0;
            let tol = 1e-12;
            let mut prev = start;
            for x in xs {
                let y = b.step(T, x);
                // Stronger than "after the play is first taken up": until then the input has
                // stayed within the play of `start`, so the bound holds from the first call.
                prop_assert!((x - y).abs() <= half + tol, "x {x} y {y} half {half}");
                // The output only moves when the play is taken up, and then sits at the edge.
                if y != prev {
                    prop_assert!(((x - y).abs() - half).abs() <= tol);
                }
                prev = y;
            }
        }
    }
}
