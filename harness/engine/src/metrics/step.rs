//! Step-response characteristics: rise time, overshoot, settling time, steady-state error.
//!
//! 003 section 3.2 quotes National Instruments: "Rise Time is the amount of time the system takes
//! to go from 10% to 90% of the steady-state, or final, value. Percent Overshoot is the amount
//! that the process variable overshoots the final value, expressed as a percentage of the final
//! value. Settling time is the time required for the process variable to settle to within a
//! certain percentage (commonly 5%) of the final value. Steady-State Error is the final difference
//! between the process variable and set point". Section 6.2 applies them to a 0° → 90° step at
//! t = 1 s sampled every 5 ms, and Table 7 shows the percentages are of the 90° step (4.1° →
//! 4.556 %, 0.030° → 0.033 %).
//!
//! Decisions, so that the definitions are exact on sampled data:
//! - every level is relative to the commanded step `target − initial` (not to the measured final
//!   value, which would move the 10 %/90 % levels with the steady-state error), and every
//!   quantity is measured in the step's direction, so a downward step works the same way;
//! - only samples at or after `t_step_s` count; crossing instants are linearly interpolated
//!   between the two samples that bracket the level;
//! - settling uses the band `±band_frac · |step|` around the target (003: 5 %);
//! - the peak is the largest sample in the step direction (no sub-sample interpolation; 003
//!   read its values off the samples), and its time is reported only when it overshoots;
//! - the steady-state value is the mean over the last `steady_window_s` of the record (0 means
//!   the last sample), which is what Table 7's "Average 90,03" row is.

use serde::{Deserialize, Serialize};

use super::{check_finite, check_pair, check_param, check_time, MetricsError};

/// What was commanded, and how to grade it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepSpec {
    /// Instant of the step, s (003: 1 s).
    pub t_step_s: f64,
    /// Set point before the step, degrees (003: 0°).
    pub initial: f64,
    /// Set point after the step, degrees (003: 90°). Must differ from `initial`.
    pub target: f64,
    /// Settling band as a fraction of `|target − initial|` (003: 0.05).
    pub band_frac: f64,
    /// Length of the averaging window at the end of the record for the steady-state value, s.
    pub steady_window_s: f64,
}

impl StepSpec {
    /// The step of 003 section 6.2: 0° → 90° at t = 1 s, 5 % band, last second averaged.
    pub const THESIS_003: StepSpec = StepSpec {
        t_step_s: 1.0,
        initial: 0.0,
        target: 90.0,
        band_frac: 0.05,
        steady_window_s: 1.0,
    };
}

/// The characteristics of one step response (one row of 003 Table 7).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepMetrics {
    /// Time from the first crossing of 10 % of the step to the first crossing of 90 %, s; `None`
    /// if 90 % is never reached.
    pub rise_time_s: Option<f64>,
    /// How far the largest sample goes beyond the target in the step direction, degrees; ≥ 0.
    pub overshoot_deg: f64,
    /// `overshoot_deg / |target − initial| · 100`; ≥ 0.
    pub overshoot_pct: f64,
    /// Time from the step to the largest sample, s; `None` when there is no overshoot.
    pub peak_time_s: Option<f64>,
    /// Time from the step until the response stays inside the band to the end of the record, s;
    /// `None` if the last sample is outside the band.
    pub settling_time_s: Option<f64>,
    /// Mean of the response over the steady window, degrees.
    pub steady_state_value_deg: f64,
    /// `|steady_state_value_deg − target|`, degrees.
    pub steady_state_error_deg: f64,
    /// `steady_state_error_deg / |target − initial| · 100`.
    pub steady_state_error_pct: f64,
}

/// Grades the step response `y(t)` against `spec`.
///
/// Errors: empty or mismatched slices, non-finite samples, decreasing time stamps, a non-finite
/// spec field, `target == initial`, `band_frac <= 0`, `steady_window_s < 0`, or no sample at or
/// after `t_step_s`.
pub fn step_metrics(t: &[f64], y: &[f64], spec: &StepSpec) -> Result<StepMetrics, MetricsError> {
    check_pair("t", t, "y", y)?;
    check_time(t)?;
    check_finite("y", y)?;
    check_param("t_step_s", spec.t_step_s, false)?;
    check_param("initial", spec.initial, false)?;
    check_param("target", spec.target, false)?;
    check_param("band_frac", spec.band_frac, true)?;
    check_param("steady_window_s", spec.steady_window_s, false)?;
    if spec.steady_window_s < 0.0 {
        return Err(MetricsError::InvalidParameter {
            what: "steady_window_s",
            reason: "must not be negative",
        });
    }
    let delta = spec.target - spec.initial;
    let step = delta.abs();
    if !(step > 0.0 && step.is_finite()) {
        return Err(MetricsError::InvalidParameter {
            what: "target",
            reason: "must differ from initial by a finite amount",
        });
    }
    let dir = delta.signum();
    // Progress along the step: 0 before, `step` at the target, whatever the direction.
    let z = |i: usize| dir * (y[i] - spec.initial);

    let Some(i0) = t.iter().position(|&ti| ti >= spec.t_step_s) else {
        return Err(MetricsError::InvalidParameter {
            what: "t_step_s",
            reason: "after the last sample",
        });
    };
    let n = t.len();

    // Rise time: first crossings of 10 % and 90 % after the step.
    let t10 = first_crossing(t, &z, i0, 0.1 * step);
    let t90 = first_crossing(t, &z, i0, 0.9 * step);
    let rise_time_s = match (t10, t90) {
        (Some(a), Some(b)) => Some((b - a).max(0.0)),
        _ => None,
    };

    // Peak in the step direction (first of equal maxima).
    let mut i_peak = i0;
    for i in i0 + 1..n {
        if z(i) > z(i_peak) {
            i_peak = i;
        }
    }
    let overshoot_deg = (z(i_peak) - step).max(0.0);
    let overshoot_pct = overshoot_deg / step * 100.0;
    let peak_time_s = (overshoot_deg > 0.0).then(|| t[i_peak] - spec.t_step_s);

    // Settling: instant of the last exit from the band, interpolated.
    let band = spec.band_frac * step;
    let outside = |i: usize| (z(i) - step).abs() > band;
    let settling_time_s = match (i0..n).rev().find(|&i| outside(i)) {
        None => Some(t[i0] - spec.t_step_s),
        Some(j) if j + 1 == n => None,
        Some(j) => {
            let (za, zb) = (z(j), z(j + 1));
            let edge = if za > step { step + band } else { step - band };
            let frac = if zb != za {
                ((edge - za) / (zb - za)).clamp(0.0, 1.0)
            } else {
                1.0
            };
            Some(t[j] + frac * (t[j + 1] - t[j]) - spec.t_step_s)
        }
    };

    // Steady state: mean over the last window.
    let t_end = t[n - 1];
    let w0 = t.partition_point(|&ti| ti < t_end - spec.steady_window_s);
    let w0 = w0.min(n - 1);
    let window = &y[w0..];
    let steady_state_value_deg = window.iter().sum::<f64>() / window.len() as f64;
    let steady_state_error_deg = (steady_state_value_deg - spec.target).abs();

    Ok(StepMetrics {
        rise_time_s,
        overshoot_deg,
        overshoot_pct,
        peak_time_s,
        settling_time_s,
        steady_state_value_deg,
        steady_state_error_deg,
        steady_state_error_pct: steady_state_error_deg / step * 100.0,
    })
}

/// Interpolated instant at which `z` first reaches `level`, looking from sample `i0` on. If `z`
/// is already at or past the level at `i0`, the instant is `t[i0]`.
fn first_crossing(t: &[f64], z: &impl Fn(usize) -> f64, i0: usize, level: f64) -> Option<f64> {
    let i = (i0..t.len()).find(|&i| z(i) >= level)?;
    if i == i0 {
        return Some(t[i0]);
    }
    let (za, zb) = (z(i - 1), z(i));
    // za < level <= zb, so zb > za.
    let frac = ((level - za) / (zb - za)).clamp(0.0, 1.0);
    Some(t[i - 1] + frac * (t[i] - t[i - 1]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const FS: f64 = 200.0; // 003: Ts = 5 ms

    fn spec(initial: f64, target: f64) -> StepSpec {
        StepSpec {
            initial,
            target,
            ..StepSpec::THESIS_003
        }
    }

    /// Samples `f(t − 1)` (zero before the step) at 200 Hz over 0..5 s.
    fn sampled(f: impl Fn(f64) -> f64) -> (Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..=1000).map(|i| i as f64 / FS).collect();
        let y = t
            .iter()
            .map(|&ti| if ti < 1.0 { 0.0 } else { f(ti - 1.0) })
            .collect();
        (t, y)
    }

    fn grade(t: &[f64], y: &[f64], s: &StepSpec) -> StepMetrics {
        step_metrics(t, y, s).expect("valid step input")
    }

    #[test]
    fn metrics_step_first_order_closed_form() {
        let tau = 0.1;
        let (t, y) = sampled(|s| 90.0 * (1.0 - (-s / tau).exp()));
        let m = grade(&t, &y, &spec(0.0, 90.0));
        let rise = m.rise_time_s.expect("reaches 90 %");
        assert!((rise - tau * 9f64.ln()).abs() < 1e-3, "{rise}");
        let settle = m.settling_time_s.expect("settles");
        assert!((settle - tau * 20f64.ln()).abs() < 1e-3, "{settle}");
        assert_eq!(m.overshoot_deg, 0.0);
        assert_eq!(m.overshoot_pct, 0.0);
        assert_eq!(m.peak_time_s, None);
        assert!(m.steady_state_error_deg < 1e-9);
    }

    fn second_order(zeta: f64, wn: f64) -> impl Fn(f64) -> f64 {
        move |s| {
            let wd = wn * (1.0 - zeta * zeta).sqrt();
            let phi = (1.0 - zeta * zeta).sqrt().atan2(zeta);
            let k = 1.0 / (1.0 - zeta * zeta).sqrt();
            1.0 - k * (-zeta * wn * s).exp() * (wd * s + phi).sin()
        }
    }

    #[test]
    fn metrics_step_underdamped_closed_form() {
        let (zeta, wn) = (0.5, 20.0);
        let r = second_order(zeta, wn);
        let (t, y) = sampled(|s| 90.0 * r(s));
        let m = grade(&t, &y, &spec(0.0, 90.0));
        let os = 100.0 * (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        assert!((os - 16.303).abs() < 1e-3);
        assert!((m.overshoot_pct - os).abs() < 0.05, "{m:?}");
        assert!((m.overshoot_deg - 0.9 * os).abs() < 0.05, "{m:?}");
        let tp = std::f64::consts::PI / (wn * (1.0 - zeta * zeta).sqrt());
        let peak = m.peak_time_s.expect("overshoots");
        assert!((peak - tp).abs() <= 0.5 / FS + 1e-9, "{peak} vs {tp}");
        // Rise before peak before settling.
        let (rise, settle) = (
            m.rise_time_s.expect("rise"),
            m.settling_time_s.expect("settle"),
        );
        assert!(rise < peak && peak < settle, "{m:?}");
        // The envelope bound: 5 % band reached by about ln(20 k)/(zeta wn) s.
        assert!(settle < (20.0 / (1.0 - zeta * zeta).sqrt()).ln() / (zeta * wn));
    }

    #[test]
    fn metrics_step_downward_mirrors_upward() {
        let r = second_order(0.5, 20.0);
        let (t, up) = sampled(|s| 10.0 + 60.0 * r(s));
        let down: Vec<f64> = up.iter().map(|v| 20.0 - v).collect(); // 10 → -50
        let a = grade(&t, &up, &spec(10.0, 70.0));
        let b = grade(&t, &down, &spec(10.0, -50.0));
        assert!(a.overshoot_pct > 16.0);
        let close = |x: Option<f64>, y: Option<f64>| match (x, y) {
            (Some(x), Some(y)) => (x - y).abs() < 1e-9,
            _ => false,
        };
        assert!(close(a.rise_time_s, b.rise_time_s), "{a:?} {b:?}");
        assert!(close(a.settling_time_s, b.settling_time_s), "{a:?} {b:?}");
        assert!(close(a.peak_time_s, b.peak_time_s), "{a:?} {b:?}");
        assert!((a.overshoot_deg - b.overshoot_deg).abs() < 1e-9);
        assert!((a.overshoot_pct - b.overshoot_pct).abs() < 1e-9);
    }

    #[test]
    fn metrics_step_never_reaching_90_percent() {
        let (t, y) = sampled(|s| 80.0 * (1.0 - (-s / 0.1).exp()));
        let m = grade(&t, &y, &spec(0.0, 90.0));
        assert_eq!(m.rise_time_s, None);
        assert_eq!(m.settling_time_s, None);
        assert_eq!(m.overshoot_deg, 0.0);
        assert!((m.steady_state_error_deg - 10.0).abs() < 1e-6);
    }

    #[test]
    fn metrics_step_steady_state_error_table7_style() {
        // Settles at 89.7°: 0.3° and 0.333 % of the 90° step (003 Table 8, P = 1.2 I = 0.5).
        let (t, y) = sampled(|s| 89.7 * (1.0 - (-s / 0.05).exp()));
        let m = grade(&t, &y, &spec(0.0, 90.0));
        assert!((m.steady_state_error_deg - 0.3).abs() < 1e-9, "{m:?}");
        assert!((m.steady_state_error_pct - 0.3 / 0.9).abs() < 1e-9, "{m:?}");
        assert!((m.steady_state_value_deg - 89.7).abs() < 1e-9);
    }

    #[test]
    fn metrics_step_settling_counts_late_excursions() {
        let (t, mut y) = sampled(|s| 90.0 * (1.0 - (-s / 0.1).exp()));
        // A disturbance at t = 3 s (sample 600) leaves the band; settling is the exit after it.
        y[600] = 80.0;
        let m = grade(&t, &y, &spec(0.0, 90.0));
        let s = m.settling_time_s.expect("back in band");
        assert!(s > 2.0 && s < 2.0 + 1.0 / FS, "{s}");
        // Outside at the very end: not settled.
        let last = y.len() - 1;
        y[last] = 0.0;
        assert_eq!(grade(&t, &y, &spec(0.0, 90.0)).settling_time_s, None);
    }

    #[test]
    fn metrics_step_rejects_bad_input() {
        let t = [0.0, 1.0, 2.0];
        let s = spec(0.0, 90.0);
        assert!(step_metrics(&[], &[], &s).is_err());
        assert!(step_metrics(&t, &[0.0, 1.0], &s).is_err());
        assert!(step_metrics(&t, &[0.0, f64::NAN, 1.0], &s).is_err());
        assert!(step_metrics(&[0.0, 2.0, 1.0], &[0.0; 3], &s).is_err());
        assert!(step_metrics(&t, &[0.0; 3], &spec(5.0, 5.0)).is_err());
        let late = StepSpec { t_step_s: 3.0, ..s };
        assert!(step_metrics(&t, &[0.0; 3], &late).is_err());
        let bad_band = StepSpec {
            band_frac: f64::NAN,
            ..s
        };
        assert!(step_metrics(&t, &[0.0; 3], &bad_band).is_err());
    }

    proptest! {
        #[test]
        fn metrics_step_overshoot_is_never_negative(
            ys in proptest::collection::vec(-1e3f64..1e3, 1..200),
            initial in -100.0f64..100.0,
            delta in prop_oneof![-200.0f64..-0.1, 0.1f64..200.0],
        ) {
            let t: Vec<f64> = (0..ys.len()).map(|i| i as f64 * 0.005).collect();
            let s = StepSpec { t_step_s: 0.1, initial, target: initial + delta,
                band_frac: 0.05, steady_window_s: 0.1 };
            if let Ok(m) = step_metrics(&t, &ys, &s) {
                prop_assert!(m.overshoot_pct >= 0.0 && m.overshoot_deg >= 0.0);
            }
        }

        #[test]
        fn metrics_step_monotone_rise_not_after_settling(
            incs in proptest::collection::vec(0.0f64..1.0, 2..300),
            final_frac in 0.5f64..1.5,
            band_frac in 0.01f64..=0.1,
            down in any::<bool>(),
        ) {
            let step = if down { -90.0 } else { 90.0 };
            let total: f64 = incs.iter().sum();
            prop_assume!(total > 0.0);
            let mut acc = 0.0;
            let mut t = vec![0.0];
            let mut y = vec![0.0];
            for (i, d) in incs.iter().enumerate() {
                acc += d;
                t.push(1.0 + i as f64 * 0.005);
                y.push(step * final_frac * acc / total);
            }
            let s = StepSpec { t_step_s: 1.0, initial: 0.0, target: step, band_frac,
                steady_window_s: 0.0 };
            let m = step_metrics(&t, &y, &s).expect("valid");
            if let (Some(r), Some(st)) = (m.rise_time_s, m.settling_time_s) {
                prop_assert!(r <= st + 1e-9, "rise {r} settle {st}");
            }
        }
    }
}
