//! Additive disturbances of a sensor signal: [`GaussianNoise`], impulsive [`Spikes`] and
//! [`MainsHum`].
//!
//! The random blocks own a [`ComponentRng`] and draw in a fixed, documented pattern, so a seed
//! reproduces their output bit for bit. [`Block::reset`] leaves the stream position where it is:
//! a reset run continues the stream instead of repeating it.

use super::{require, require_finite, require_ordered, Block, BlockError};
use crate::rng::ComponentRng;
use crate::time::SimTime;
use std::f64::consts::TAU;

/// `y = x + sd * N(0, 1)`: white Gaussian noise, one independent draw per sample. Stateless
/// apart from the generator.
///
/// Draws exactly one [`ComponentRng::normal`] per call, whatever `sd` is, so changing `sd` never
/// shifts the stream.
#[derive(Clone, Debug)]
pub struct GaussianNoise {
    /// Standard deviation, in signal units (e.g. V). Finite, `>= 0`; 0 makes the block the
    /// identity.
    pub sd: f64,
    /// This block's generator.
    pub rng: ComponentRng,
}

impl GaussianNoise {
    const NAME: &'static str = "GaussianNoise";

    /// Noise of standard deviation `sd` (finite, `>= 0`) drawn from `rng`.
    pub fn new(sd: f64, rng: ComponentRng) -> Result<Self, BlockError> {
        require(
            (0.0..=f64::MAX).contains(&sd),
            Self::NAME,
            "sd",
            sd,
            "finite, >= 0",
        )?;
        Ok(GaussianNoise { sd, rng })
    }
}

impl Block for GaussianNoise {
    #[inline]
    fn step(&mut self, _t: SimTime, x: f64) -> f64 {
        x + self.sd * self.rng.normal()
    }
}

/// Impulsive one-sample spikes (a loose wiper, EMI from a motor driver): with probability
/// `probability` per sample, `y = x ± A` with `A` uniform in `[min_amplitude, max_amplitude)` and
/// a random sign (each sign with probability 1/2); otherwise `y = x`.
///
/// A spike lasts exactly one sample: the block keeps no state, so the next sample is clean unless
/// it draws a spike of its own.
///
/// Draw pattern per call: one [`ComponentRng::uniform`] `u` for the decision (a spike iff
/// `u < probability`), then, only on a spike, one `uniform_in(min_amplitude, max_amplitude)` for
/// the amplitude and one `uniform` for the sign (negative iff it is `< 0.5`).
#[derive(Clone, Debug)]
pub struct Spikes {
    /// Probability of a spike on each sample, in `[0, 1]`.
    pub probability: f64,
    /// Smallest spike magnitude, in signal units. Finite, `>= 0`.
    pub min_amplitude: f64,
    /// Largest spike magnitude, in signal units. Finite, `>= min_amplitude`.
    pub max_amplitude: f64,
    /// This block's generator.
    pub rng: ComponentRng,
}

impl Spikes {
    const NAME: &'static str = "Spikes";

    /// Spikes with per-sample `probability` in `[0, 1]` and magnitudes in
    /// `[min_amplitude, max_amplitude]` (`0 <= min_amplitude <= max_amplitude`, finite).
    pub fn new(
        probability: f64,
        min_amplitude: f64,
        max_amplitude: f64,
        rng: ComponentRng,
    ) -> Result<Self, BlockError> {
        require(
            (0.0..=1.0).contains(&probability),
            Self::NAME,
            "probability",
            probability,
            "0 <= probability <= 1",
        )?;
        require(
            (0.0..=f64::MAX).contains(&min_amplitude),
            Self::NAME,
            "min_amplitude",
            min_amplitude,
            "finite, >= 0",
        )?;
        require_finite(Self::NAME, "max_amplitude", max_amplitude)?;
        require_ordered(
            Self::NAME,
            ("min_amplitude", min_amplitude),
            ("max_amplitude", max_amplitude),
            false,
        )?;
        Ok(Spikes {
            probability,
            min_amplitude,
            max_amplitude,
            rng,
        })
    }
}

impl Block for Spikes {
    #[inline]
    fn step(&mut self, _t: SimTime, x: f64) -> f64 {
        if self.rng.uniform() < self.probability {
            let a = self.rng.uniform_in(self.min_amplitude, self.max_amplitude);
            if self.rng.uniform() < 0.5 {
                x - a
            } else {
                x + a
            }
        } else {
            x
        }
    }
}

/// `y = x + amplitude * sin(2π * frequency_hz * t + phase_rad)`, with `t` the sample's
/// [`SimTime`] in seconds: interference from the mains picked up by sensor wiring. Stateless; the
/// phase follows virtual time, not the number of samples.
#[derive(Clone, Debug, PartialEq)]
pub struct MainsHum {
    /// Peak amplitude, in signal units (e.g. V). Finite, `>= 0`.
    pub amplitude: f64,
    /// Frequency, in Hz (50 or 60 for mains; 100/120 for rectified hum). Finite, `>= 0`.
    pub frequency_hz: f64,
    /// Phase at `t = 0`, in radians. Finite.
    pub phase_rad: f64,
}

impl MainsHum {
    const NAME: &'static str = "MainsHum";

    /// Hum of peak `amplitude` (finite, `>= 0`) at `frequency_hz` (finite, `>= 0`) with phase
    /// `phase_rad` (finite) at `t = 0`.
    pub fn new(amplitude: f64, frequency_hz: f64, phase_rad: f64) -> Result<Self, BlockError> {
        require(
            (0.0..=f64::MAX).contains(&amplitude),
            Self::NAME,
            "amplitude",
            amplitude,
            "finite, >= 0",
        )?;
        require(
            (0.0..=f64::MAX).contains(&frequency_hz),
            Self::NAME,
            "frequency_hz",
            frequency_hz,
            "finite, >= 0",
        )?;
        require_finite(Self::NAME, "phase_rad", phase_rad)?;
        Ok(MainsHum {
            amplitude,
            frequency_hz,
            phase_rad,
        })
    }
}

impl Block for MainsHum {
    #[inline]
    fn step(&mut self, t: SimTime, x: f64) -> f64 {
        let cycles = self.frequency_hz * t.as_secs_f64();
        x + self.amplitude * (TAU * cycles + self.phase_rad).sin()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    const T: SimTime = SimTime::ZERO;

    fn mean_sd(v: &[f64]) -> (f64, f64) {
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / (n - 1.0);
        (mean, var.sqrt())
    }

    #[test]
    fn blocks_noise_moments_match_sd() {
        let mut b = GaussianNoise::new(2.0, ComponentRng::new(11, "noise")).expect("valid");
        let n = 20_000;
        let y: Vec<f64> = (0..n).map(|_| b.step(T, 1.0)).collect();
        let (mean, sd) = mean_sd(&y);
        // Standard errors: 2/sqrt(n) = 0.014 for the mean, 2/sqrt(2n) = 0.010 for the SD; allow 4.
        assert!((mean - 1.0).abs() < 0.057, "mean {mean}");
        assert!((sd - 2.0).abs() < 0.04, "sd {sd}");
    }

    #[test]
    fn blocks_noise_sd_zero_is_identity() {
        let mut b = GaussianNoise::new(0.0, ComponentRng::new(11, "noise")).expect("valid");
        for i in 0..1000 {
            let x = f64::from(i) * 0.37 - 100.0;
            assert_eq!(b.step(T, x), x);
        }
    }

    #[test]
    fn blocks_noise_same_seed_same_output_and_reset_keeps_stream() {
        let mk = || GaussianNoise::new(0.5, ComponentRng::new(3, "knee.noise")).expect("valid");
        let (mut a, mut b) = (mk(), mk());
        let ya: Vec<u64> = (0..500).map(|_| a.step(T, 1.0).to_bits()).collect();
        let yb: Vec<u64> = (0..500).map(|_| b.step(T, 1.0).to_bits()).collect();
        assert_eq!(ya, yb);
        let mut other = GaussianNoise::new(0.5, ComponentRng::new(3, "hip.noise")).expect("ok");
        assert_ne!(other.step(T, 1.0).to_bits(), ya[0]);
        // Reset keeps the stream position: the next value continues, not repeats.
        let mut c = mk();
        c.step(T, 1.0);
        c.reset();
        assert_eq!(c.step(T, 1.0).to_bits(), ya[1]);
    }

    #[test]
    fn blocks_noise_refuses_bad_sd() {
        for sd in [-0.1, f64::NAN, f64::INFINITY] {
            assert!(
                GaussianNoise::new(sd, ComponentRng::new(0, "n")).is_err(),
                "{sd}"
            );
        }
    }

    fn spikes(p: f64, seed: u64) -> Spikes {
        Spikes::new(p, 1.0, 3.0, ComponentRng::new(seed, "spikes")).expect("valid")
    }

    #[test]
    fn blocks_spikes_p0_is_identity() {
        let mut b = spikes(0.0, 1);
        for i in 0..10_000 {
            let x = f64::from(i) * 0.01;
            assert_eq!(b.step(T, x), x);
        }
    }

    #[test]
    fn blocks_spikes_p1_displaces_every_sample_both_ways() {
        let mut b = spikes(1.0, 2);
        let (mut up, mut down) = (0, 0);
        for _ in 0..10_000 {
            let d = b.step(T, 10.0) - 10.0;
            assert!((1.0..=3.0).contains(&d.abs()), "displacement {d}");
            if d > 0.0 {
                up += 1;
            } else {
                down += 1;
            }
        }
        // Binomial(10000, 1/2): SD 50.
        assert!((4_800..=5_200).contains(&up), "up {up} down {down}");
    }

    #[test]
    fn blocks_spikes_rate_matches_probability() {
        let mut b = spikes(0.01, 3);
        let n = 100_000;
        let count = (0..n).filter(|_| b.step(T, 0.0) != 0.0).count();
        // Binomial(1e5, 0.01): mean 1000, SD 31.5; allow about 5 SD.
        assert!((840..=1_160).contains(&count), "count {count}");
    }

    #[test]
    fn blocks_spikes_last_one_sample_and_follow_the_draw_pattern() {
        // Replay the documented draw pattern on a twin generator: every sample the pattern calls
        // clean must be exactly x, including the sample right after a spike.
        let mut b = spikes(0.3, 4);
        let mut twin = ComponentRng::new(4, "spikes");
        let mut after_spike_clean = 0;
        let mut prev_spiked = false;
        for i in 0..20_000 {
            let x = f64::from(i).sin();
            let y = b.step(T, x);
            if twin.uniform() < 0.3 {
                let a = twin.uniform_in(1.0, 3.0);
                let expect = if twin.uniform() < 0.5 { x - a } else { x + a };
                assert_eq!(y.to_bits(), expect.to_bits());
                prev_spiked = true;
            } else {
                assert_eq!(y.to_bits(), x.to_bits(), "sample {i} not clean");
                after_spike_clean += usize::from(prev_spiked);
                prev_spiked = false;
            }
        }
        assert!(after_spike_clean > 1_000);
    }

    #[test]
    fn blocks_spikes_refuse_bad_parameters() {
        let r = || ComponentRng::new(0, "s");
        assert!(Spikes::new(1.5, 0.0, 1.0, r()).is_err());
        assert!(Spikes::new(f64::NAN, 0.0, 1.0, r()).is_err());
        assert!(Spikes::new(0.1, -1.0, 1.0, r()).is_err());
        assert!(matches!(
            Spikes::new(0.1, 2.0, 1.0, r()),
            Err(BlockError::InvertedBounds { .. })
        ));
        assert!(Spikes::new(0.1, 1.0, 1.0, r()).is_ok());
    }

    #[test]
    fn blocks_hum_peaks_at_a_quarter_period() {
        let mut b = MainsHum::new(0.3, 50.0, 0.0).expect("valid");
        // 1 / (4 * 50 Hz) = 5 ms.
        assert_abs_diff_eq!(b.step(SimTime::from_millis(5), 0.0), 0.3, epsilon = 1e-12);
        assert_abs_diff_eq!(b.step(SimTime::from_millis(10), 1.0), 1.0, epsilon = 1e-12);
        assert_abs_diff_eq!(b.step(SimTime::from_millis(15), 0.0), -0.3, epsilon = 1e-12);
        // After a whole hour the phase is still right (t comes from SimTime, not a counter).
        let t = SimTime::from_secs(3600) + SimTime::from_millis(5);
        assert_abs_diff_eq!(b.step(t, 0.0), 0.3, epsilon = 1e-9);
        let mut c = MainsHum::new(2.0, 60.0, std::f64::consts::FRAC_PI_2).expect("valid");
        assert_abs_diff_eq!(c.step(SimTime::ZERO, 0.0), 2.0, epsilon = 1e-12);
        assert!(MainsHum::new(-1.0, 50.0, 0.0).is_err());
        assert!(MainsHum::new(1.0, f64::NAN, 0.0).is_err());
    }
}
