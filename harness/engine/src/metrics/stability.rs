//! A stability verdict from the end of an error signal.
//!
//! 003 section 6.2: "the system shows to become unstable for values of the proportional gain
//! equal or greater than 6, as shown in Figure 39" (the P = 6, I = 0 step response oscillates
//! instead of settling). The seeds give no numeric criterion, so the harness uses this one
//! (`DESIGN.md` "Grading"), applied to the last `window_s` of the record:
//!
//! 1. any non-finite sample in the window → [`Verdict::Diverging`] with an infinite ratio;
//! 2. amplitude `A = (max − min) / 2` of the window; `A <= amplitude_threshold` → [`Verdict::Stable`];
//! 3. split the window in two halves by time; if the second half's amplitude exceeds 1.5 × the
//!    first half's → [`Verdict::Diverging`] with the ratio;
//! 4. otherwise [`Verdict::SustainedOscillation`] with amplitude `A` and the frequency from the
//!    number of crossings of the window mean: `crossings / 2 / window duration`.
//!
//! Limits of the criterion, worth knowing when reading a verdict: the crossing count is exact
//! to ±1, i.e. the frequency to ±1/(2 · duration); a slow monotone drift larger than the
//! threshold reads as an oscillation of about 1/(2 · duration); a record shorter than
//! `window_s` is judged whole. With `serde_json`, the infinite ratio of rule 1 is written as
//! `null` (which does not read back as a number).

use serde::{Deserialize, Serialize};

use super::{check_pair, check_param, check_time, MetricsError};

/// Parameters of [`stability_verdict`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StabilitySpec {
    /// Length of the judged window at the end of the record, s (> 0).
    pub window_s: f64,
    /// Largest half peak-to-peak amplitude of the error that still counts as stable (≥ 0), in
    /// the unit of the error (degrees).
    pub amplitude_threshold: f64,
}

/// How the end of a run behaves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "verdict", rename_all = "snake_case")]
pub enum Verdict {
    /// The error stays within the threshold.
    Stable,
    /// The error oscillates with a roughly constant (or decaying) amplitude above the threshold.
    SustainedOscillation {
        /// Half peak-to-peak amplitude over the window.
        amplitude: f64,
        /// Mean-crossing frequency, Hz.
        frequency_hz: f64,
    },
    /// The error grows: second-half amplitude / first-half amplitude (> 1.5), or infinity for a
    /// non-finite sample or a first half without spread.
    Diverging {
        /// Amplitude growth between the halves of the window.
        growth_ratio: f64,
    },
}

impl Verdict {
    /// True for [`Verdict::Stable`] only.
    pub fn is_stable(&self) -> bool {
        matches!(self, Verdict::Stable)
    }
}

/// Judges the end of the error signal `e(t)`, see the module docs.
///
/// Errors: empty or mismatched slices, non-finite or decreasing time stamps, `window_s` not
/// positive and finite, `amplitude_threshold` negative or not finite, or a window with fewer
/// than two samples or no duration. Non-finite error samples are a verdict, not an error.
pub fn stability_verdict(
    t: &[f64],
    e: &[f64],
    spec: &StabilitySpec,
) -> Result<Verdict, MetricsError> {
    check_pair("t", t, "e", e)?;
    check_time(t)?;
    check_param("window_s", spec.window_s, true)?;
    check_param("amplitude_threshold", spec.amplitude_threshold, false)?;
    if spec.amplitude_threshold < 0.0 {
        return Err(MetricsError::InvalidParameter {
            what: "amplitude_threshold",
            reason: "must not be negative",
        });
    }
    let n = t.len();
    let t_end = t[n - 1];
    let w0 = t.partition_point(|&ti| ti < t_end - spec.window_s);
    let (tw, ew) = (&t[w0..], &e[w0..]);
    if ew.iter().any(|v| !v.is_finite()) {
        return Ok(Verdict::Diverging {
            growth_ratio: f64::INFINITY,
        });
    }
    let duration = t_end - tw[0];
    if tw.len() < 2 || duration <= 0.0 {
        return Err(MetricsError::TooFewSamples {
            what: "stability window",
            needed: 2,
            got: tw.len(),
        });
    }
    let amplitude = half_range(ew);
    if amplitude <= spec.amplitude_threshold {
        return Ok(Verdict::Stable);
    }
    // tw[0] < t_mid <= t_end, so both halves hold at least one sample.
    let t_mid = tw[0] + duration / 2.0;
    let m = tw.partition_point(|&ti| ti < t_mid);
    let (a1, a2) = (half_range(&ew[..m]), half_range(&ew[m..]));
    if a2 > 1.5 * a1 {
        let growth_ratio = if a1 > 0.0 { a2 / a1 } else { f64::INFINITY };
        return Ok(Verdict::Diverging { growth_ratio });
    }
    // A transient still large at the window's start but dying out (the second half under 2/3 of
    // the first) is a converging loop, not an oscillation.
    if a2 < a1 / 1.5 {
        return Ok(Verdict::Stable);
    }
    let mean = ew.iter().sum::<f64>() / ew.len() as f64;
    let mut crossings = 0usize;
    let mut last_sign = 0.0;
    for v in ew {
        let d = v - mean;
        if d == 0.0 {
            continue; // a sample on the mean neither starts nor ends a crossing
        }
        let s = d.signum();
        if last_sign != 0.0 && s != last_sign {
            crossings += 1;
        }
        last_sign = s;
    }
    Ok(Verdict::SustainedOscillation {
        amplitude,
        frequency_hz: crossings as f64 / 2.0 / duration,
    })
}

/// `(max − min) / 2`, 0 for an empty slice.
fn half_range(xs: &[f64]) -> f64 {
    let (lo, hi) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if hi >= lo {
        (hi - lo) / 2.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    const SPEC: StabilitySpec = StabilitySpec {
        window_s: 2.0,
        amplitude_threshold: 0.5,
    };

    fn signal(f: impl Fn(f64) -> f64) -> (Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..=10_000).map(|i| i as f64 / 1000.0).collect();
        let e = t.iter().map(|&ti| f(ti)).collect();
        (t, e)
    }

    fn judge(t: &[f64], e: &[f64]) -> Verdict {
        stability_verdict(t, e, &SPEC).expect("valid input")
    }

    #[test]
    fn metrics_stability_decaying_oscillation_is_stable() {
        let (t, e) = signal(|t| 5.0 * (-t / 0.5).exp() * (TAU * 3.0 * t).sin());
        let v = judge(&t, &e);
        assert_eq!(v, Verdict::Stable);
        assert!(v.is_stable());
    }

    #[test]
    fn metrics_stability_constant_sine_is_sustained() {
        let (t, e) = signal(|t| 5.0 * (TAU * 3.0 * t + 0.3).sin() + 2.0);
        match judge(&t, &e) {
            Verdict::SustainedOscillation {
                amplitude,
                frequency_hz,
            } => {
                assert!((amplitude - 5.0).abs() < 1e-3, "{amplitude}");
                assert!((frequency_hz - 3.0).abs() <= 0.25 + 1e-9, "{frequency_hz}");
            }
            v => panic!("expected a sustained oscillation, got {v:?}"),
        }
        assert!(!judge(&t, &e).is_stable());
    }

    #[test]
    fn metrics_stability_growing_oscillation_diverges() {
        // Envelope e^t: one second per half, so the ratio is about e.
        let (t, e) = signal(|t| 0.01 * t.exp() * (TAU * 3.0 * t).sin());
        match judge(&t, &e) {
            Verdict::Diverging { growth_ratio } => {
                assert!((growth_ratio - 1f64.exp()).abs() < 0.1, "{growth_ratio}");
            }
            v => panic!("expected divergence, got {v:?}"),
        }
    }

    #[test]
    fn metrics_stability_nan_diverges_only_inside_the_window() {
        let (t, mut e) = signal(|t| 5.0 * (-t / 0.5).exp() * (TAU * 3.0 * t).sin());
        e[100] = f64::NAN; // t = 0.1 s, outside the last 2 s
        assert_eq!(judge(&t, &e), Verdict::Stable);
        e[9_000] = f64::NAN;
        assert_eq!(
            judge(&t, &e),
            Verdict::Diverging {
                growth_ratio: f64::INFINITY
            }
        );
        let last = e.len() - 1;
        e[last] = f64::INFINITY;
        assert!(!judge(&t, &e).is_stable());
    }

    #[test]
    fn metrics_stability_rejects_bad_input() {
        assert!(stability_verdict(&[], &[], &SPEC).is_err());
        assert!(stability_verdict(&[0.0, 1.0], &[0.0], &SPEC).is_err());
        assert!(stability_verdict(&[0.0], &[0.0], &SPEC).is_err());
        assert!(stability_verdict(&[1.0, 0.0], &[0.0, 0.0], &SPEC).is_err());
        let bad = StabilitySpec {
            window_s: 0.0,
            ..SPEC
        };
        assert!(stability_verdict(&[0.0, 1.0], &[0.0, 0.0], &bad).is_err());
        let bad = StabilitySpec {
            amplitude_threshold: -1.0,
            ..SPEC
        };
        assert!(stability_verdict(&[0.0, 1.0], &[0.0, 0.0], &bad).is_err());
    }

    #[test]
    fn metrics_stability_verdict_serialises_with_a_tag() {
        let v = Verdict::SustainedOscillation {
            amplitude: 5.0,
            frequency_hz: 3.0,
        };
        let json = serde_json::to_string(&v).expect("serialises");
        assert_eq!(
            json,
            r#"{"verdict":"sustained_oscillation","amplitude":5.0,"frequency_hz":3.0}"#
        );
        let back: Verdict = serde_json::from_str(&json).expect("reads back");
        assert_eq!(back, v);
        let stable = serde_json::to_string(&Verdict::Stable).expect("serialises");
        assert_eq!(stable, r#"{"verdict":"stable"}"#);
    }
}
