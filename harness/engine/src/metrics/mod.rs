//! Grading metrics: pure functions from recorded samples to the numbers the report tables print.
//!
//! Every definition follows the source documents in `/work/shared/seeds` (see `DESIGN.md`,
//! "Grading"), so a table rendered from these structs lines up with the thesis it reproduces:
//!
//! | module | what | source |
//! |---|---|---|
//! | [`stats`] | mean ± sample SD over trials (Excel `STDEV`, n − 1) | 003 section 6.2, Tables 7 and 8 |
//! | [`step`] | rise time 10 %→90 %, overshoot (° and %), settling time, steady-state error | 003 sections 3.2 and 6.2 |
//! | [`tracking`] | statistics of the absolute error; cross-correlation lag; error after removing the lag; trial-to-trial precision | 003 section 8 (Tables 10, 11); 000 section 4.1 |
//! | [`sine`] | least-squares sine fit, frequency response, −3 dB bandwidth | `DESIGN.md` "Grading" (bandwidth from a sweep) |
//! | [`stability`] | stable / sustained oscillation / diverging verdict | 003 section 6.2 (Figure 39, the unstable P = 6 response) |
//!
//! Conventions shared by all modules:
//! - time is in seconds, angles in degrees, both as plain `f64` slices;
//! - the error is `e = y − reference` (measurement minus reference, as 000 section 4.1 subtracts
//!   the adjusted reference from the actual position);
//! - nothing panics: structurally invalid input (empty slices, mismatched lengths, non-finite
//!   samples, decreasing time stamps, invalid parameters) gives a [`MetricsError`]; a quantity
//!   that is well defined but not attained (a response that never reaches 90 %) is `None`;
//! - nothing allocates except [`sine::bandwidth_3db`], which copies its (few) points to sort them.

pub mod sine;
pub mod stability;
pub mod stats;
pub mod step;
pub mod tracking;

pub use sine::{bandwidth_3db, frequency_response, sine_fit, SineFit};
pub use stability::{stability_verdict, StabilitySpec, Verdict};
pub use stats::{mean_sd, summarize, MeanSd, RunningStats, Summary};
pub use step::{step_metrics, StepMetrics, StepSpec};
pub use tracking::{
    lag_by_xcorr, precision_across_trials, tracking_after_lag, tracking_metrics, LagEstimate,
    TrackingMetrics,
};

/// Why a metric could not be computed from its input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MetricsError {
    /// A slice that must hold samples is empty (or a mask/overlap leaves no sample).
    #[error("no samples in {what}")]
    Empty {
        /// Which input.
        what: &'static str,
    },
    /// Two slices that must pair sample by sample have different lengths.
    #[error("length mismatch: {what} has {got} samples, expected {expected}")]
    LengthMismatch {
        /// Which input has the wrong length.
        what: &'static str,
        /// The length it should have.
        expected: usize,
        /// The length it has.
        got: usize,
    },
    /// A sample that the metric uses is NaN or infinite.
    #[error("non-finite value in {what} at index {index}")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Index of the first offending sample.
        index: usize,
    },
    /// Time stamps must be non-decreasing.
    #[error("time stamps decrease at index {index}")]
    NonMonotonicTime {
        /// Index of the first sample earlier than its predecessor.
        index: usize,
    },
    /// A parameter is out of its domain.
    #[error("invalid parameter {what}: {reason}")]
    InvalidParameter {
        /// Which parameter.
        what: &'static str,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// Too few samples for the metric.
    #[error("not enough samples in {what}: need {needed}, got {got}")]
    TooFewSamples {
        /// Which input.
        what: &'static str,
        /// The minimum.
        needed: usize,
        /// What was given.
        got: usize,
    },
    /// The least-squares normal equations are singular (e.g. zero frequency, or every sample at
    /// the same phase).
    #[error("singular least-squares system")]
    Singular,
}

/// Checks that `x` is non-empty and that `x` and `y` pair up sample by sample.
pub(crate) fn check_pair(
    x_what: &'static str,
    x: &[f64],
    y_what: &'static str,
    y: &[f64],
) -> Result<(), MetricsError> {
    if x.is_empty() {
        return Err(MetricsError::Empty { what: x_what });
    }
    if y.len() != x.len() {
        return Err(MetricsError::LengthMismatch {
            what: y_what,
            expected: x.len(),
            got: y.len(),
        });
    }
    Ok(())
}

/// Checks that every value is finite.
pub(crate) fn check_finite(what: &'static str, xs: &[f64]) -> Result<(), MetricsError> {
    match xs.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(MetricsError::NonFinite { what, index }),
        None => Ok(()),
    }
}

/// Checks that time stamps are finite and non-decreasing.
pub(crate) fn check_time(t: &[f64]) -> Result<(), MetricsError> {
    check_finite("t", t)?;
    match t.windows(2).position(|w| w[1] < w[0]) {
        Some(i) => Err(MetricsError::NonMonotonicTime { index: i + 1 }),
        None => Ok(()),
    }
}

/// Checks that a parameter is finite (and, with `positive`, strictly positive).
pub(crate) fn check_param(what: &'static str, v: f64, positive: bool) -> Result<(), MetricsError> {
    if !v.is_finite() {
        return Err(MetricsError::InvalidParameter {
            what,
            reason: "not finite",
        });
    }
    if positive && v <= 0.0 {
        return Err(MetricsError::InvalidParameter {
            what,
            reason: "must be positive",
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_checks_report_the_first_bad_index() {
        assert_eq!(
            check_time(&[0.0, 1.0, 0.5]),
            Err(MetricsError::NonMonotonicTime { index: 2 })
        );
        assert_eq!(
            check_finite("y", &[0.0, f64::NAN]),
            Err(MetricsError::NonFinite {
                what: "y",
                index: 1
            })
        );
        assert_eq!(
            check_pair("t", &[0.0], "y", &[]),
            Err(MetricsError::LengthMismatch {
                what: "y",
                expected: 1,
                got: 0
            })
        );
        assert!(check_param("w", 0.0, true).is_err());
        assert!(check_param("w", 0.0, false).is_ok());
    }
}
