//! Mean ± standard deviation over trials, as the step-response tables report them.
//!
//! 003 section 6.2: "For each value of these gains 10 trials were made and it was determined both
//! the average value and the standard deviation", "calculated in Excel" (Table 7, its "Average"
//! and "Standard Deviation" rows; Table 8 prints them as `mean±sd`). Excel's `STDEV` is the
//! *sample* standard deviation, with n − 1 in the denominator, so that is what [`MeanSd::sd`] is.
//!
//! **Caveat, checked against the printed numbers:** Table 7's "Standard Deviation" row is the
//! *population* SD (Excel `STDEVP`, n in the denominator), not `STDEV`: its rise times give
//! 0.239 with n and 0.252 with n − 1, its overshoots 1.175 (n) against 1.239 (n − 1), its settling
//! times 0.871 (n) against 0.918 (n − 1); Table 8 repeats these values. [`MeanSd::sd_population`]
//! therefore carries the n form as well, and a report that must reproduce 003's tables digit for
//! digit prints that one (see the `metrics_table7_uses_population_sd` test).
//!
//! NaN conventions (documented rather than errors, because a trial table should still render):
//! - no values: `mean` and `sd` are NaN, `n` is 0;
//! - one value: `sd` is 0 (Table 7's steady-state column shows 0 for identical trials);
//! - a NaN or infinite value propagates into `mean` and `sd`.
//!
//! Note that `serde_json` writes NaN as `null`.

use serde::{Deserialize, Serialize};

/// Mean and sample standard deviation (n − 1) of `n` values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeanSd {
    /// Arithmetic mean; NaN when `n == 0`.
    pub mean: f64,
    /// Sample standard deviation (n − 1, Excel `STDEV`); 0 when `n == 1`, NaN when `n == 0`.
    pub sd: f64,
    /// Population standard deviation (n, Excel `STDEVP`), what 003 Tables 7 and 8 actually
    /// print; 0 when `n == 1`, NaN when `n == 0`.
    pub sd_population: f64,
    /// Number of values.
    pub n: usize,
}

impl MeanSd {
    /// The statistics of no values: NaN mean and SD, `n = 0`.
    pub const EMPTY: MeanSd = MeanSd {
        mean: f64::NAN,
        sd: f64::NAN,
        sd_population: f64::NAN,
        n: 0,
    };

    /// Builds the struct from a count, a mean and the sum of squared deviations.
    fn from_moments(n: usize, mean: f64, ss: f64) -> MeanSd {
        match n {
            0 => MeanSd::EMPTY,
            1 => {
                // One value has no spread; keep NaN/inf visible though.
                let sd = if mean.is_finite() { 0.0 } else { f64::NAN };
                MeanSd {
                    mean,
                    sd,
                    sd_population: sd,
                    n,
                }
            }
            _ => {
                let ss = if ss < 0.0 { 0.0 } else { ss }; // keeps NaN
                MeanSd {
                    mean,
                    sd: (ss / (n as f64 - 1.0)).sqrt(),
                    sd_population: (ss / n as f64).sqrt(),
                    n,
                }
            }
        }
    }
}

/// Mean and sample standard deviation of `xs`, computed in two passes (the mean, then the sum of
/// squared deviations from it), which is exact for the small integer-valued examples and as
/// accurate as Excel for trial tables.
pub fn mean_sd(xs: &[f64]) -> MeanSd {
    let n = xs.len();
    if n == 0 {
        return MeanSd::EMPTY;
    }
    let mean = xs.iter().sum::<f64>() / n as f64;
    let ss: f64 = xs.iter().map(|x| (x - mean) * (x - mean)).sum();
    MeanSd::from_moments(n, mean, ss)
}

/// Streaming mean and sample SD (Welford's update), for values that arrive one at a time: trial
/// results, or long runs where memory must stay flat (`DESIGN.md`, "Performance targets").
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct RunningStats {
    n: usize,
    mean: f64,
    m2: f64,
}

impl RunningStats {
    /// No values yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one value.
    pub fn push(&mut self, x: f64) {
        self.n += 1;
        let delta = x - self.mean;
        self.mean += delta / self.n as f64;
        self.m2 += delta * (x - self.mean);
    }

    /// Number of values so far.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Mean and sample SD of the values so far, with the conventions of [`mean_sd`].
    pub fn finish(&self) -> MeanSd {
        MeanSd::from_moments(self.n, self.mean, self.m2)
    }
}

/// Mean ± SD of the present values plus how many were missing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Statistics of the `Some` values.
    pub stats: MeanSd,
    /// How many values were `None` (e.g. trials whose response never reached 90 %).
    pub missing: usize,
}

/// Summarises per-trial values, skipping `None` (a metric the trial did not attain) and counting
/// it in [`Summary::missing`]. `Some(NaN)` is a value and propagates (see the module docs).
pub fn summarize(values: impl Iterator<Item = Option<f64>>) -> Summary {
    let mut acc = RunningStats::new();
    let mut missing = 0;
    for v in values {
        match v {
            Some(x) => acc.push(x),
            None => missing += 1,
        }
    }
    Summary {
        stats: acc.finish(),
        missing,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn metrics_mean_sd_is_the_sample_sd() {
        let m = mean_sd(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert_eq!(m.n, 8);
        assert_relative_eq!(m.mean, 5.0, max_relative = 1e-15);
        // Population SD would be 2; the sample SD is sqrt(32/7).
        assert_relative_eq!(m.sd, (32.0_f64 / 7.0).sqrt(), max_relative = 1e-15);
        assert_relative_eq!(m.sd_population, 2.0, max_relative = 1e-15);
    }

    #[test]
    fn metrics_mean_sd_edge_cases() {
        let e = mean_sd(&[]);
        assert!(e.mean.is_nan() && e.sd.is_nan() && e.n == 0);
        let one = mean_sd(&[3.5]);
        assert_eq!(
            (one.mean, one.sd, one.sd_population, one.n),
            (3.5, 0.0, 0.0, 1)
        );
        assert!(mean_sd(&[1.0, f64::NAN]).mean.is_nan());
        assert!(mean_sd(&[f64::INFINITY]).sd.is_nan());
    }

    #[test]
    fn metrics_table7_uses_population_sd() {
        // 003 Table 7 columns (10 trials) and their printed "Average" / "Standard Deviation".
        let rise = [
            0.055, 0.060, 0.060, 0.055, 0.055, 0.080, 0.500, 0.140, 0.800, 0.200,
        ];
        let over_deg = [4.1, 1.5, 1.2, 1.2, 0.9, 4.1, 1.5, 1.2, 0.9, 1.2];
        let settling = [2.5, 0.06, 0.06, 0.055, 0.055, 2.15, 0.5, 0.14, 0.8, 0.2];
        for (xs, mean, sd) in [
            (&rise, 0.201, 0.239),
            (&over_deg, 1.78, 1.175),
            (&settling, 0.652, 0.871),
        ] {
            let m = mean_sd(xs);
            assert!((m.mean - mean).abs() <= 5e-4 + 1e-12, "{m:?}");
            assert!((m.sd_population - sd).abs() < 5e-4, "{m:?}");
            // The n - 1 form does not reproduce the printed table.
            assert!((m.sd - sd).abs() > 0.01, "{m:?}");
        }
        let pct: Vec<f64> = over_deg.iter().map(|d| d / 90.0 * 100.0).collect();
        let m = mean_sd(&pct);
        assert!((m.mean - 1.978).abs() < 5e-4 && (m.sd_population - 1.306).abs() < 5e-4);
    }

    #[test]
    fn metrics_summarize_skips_none_and_matches_mean_sd() {
        let xs = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
        let vals = [None, Some(2.0), Some(4.0), Some(4.0), None, Some(4.0)]
            .into_iter()
            .chain(xs[4..].iter().map(|&x| Some(x)));
        let s = summarize(vals);
        assert_eq!(s.missing, 2);
        assert_eq!(s.stats.n, 8);
        let direct = mean_sd(&xs);
        assert_relative_eq!(s.stats.mean, direct.mean, max_relative = 1e-14);
        assert_relative_eq!(s.stats.sd, direct.sd, max_relative = 1e-14);
        assert_relative_eq!(
            s.stats.sd_population,
            direct.sd_population,
            max_relative = 1e-14
        );

        let none = summarize([None, None].into_iter());
        assert_eq!((none.stats.n, none.missing), (0, 2));
        assert!(none.stats.mean.is_nan());
        let one = summarize(std::iter::once(Some(1.25)));
        assert_eq!((one.stats.mean, one.stats.sd), (1.25, 0.0));
    }
}
