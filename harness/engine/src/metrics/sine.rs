//! Frequency response from sine tests, and the closed-loop −3 dB bandwidth of a sweep.
//!
//! `DESIGN.md` "Grading": "Bandwidth: closed-loop -3 dB frequency from a sweep". The seeds do not
//! define a procedure (003 section 9 estimates transfer functions with a system-identification
//! tool), so this module uses the standard one: at each test frequency fit
//! `x(t) = A sin(2πft + φ) + c` to the reference and to the response by linear least squares on
//! the basis `[sin 2πft, cos 2πft, 1]`, take the gain `A_y / A_r` and the phase `φ_y − φ_r`, then
//! find where the gain, normalised by its value at the lowest frequency (the DC gain estimate),
//! first falls below −3 dB.
//!
//! Decisions: the amplitude is reported ≥ 0 and the phase in (−π, π]; a frequency response phase
//! is wrapped into (−π, π] too (unwrap across a sweep if needed). The normal equations are
//! solved by Gaussian elimination with partial pivoting, so no linear-algebra dependency.

use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

use super::{check_finite, check_pair, check_param, MetricsError};

/// `x(t) ≈ amplitude · sin(2π f t + phase_rad) + offset`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SineFit {
    /// Amplitude, ≥ 0, in the unit of the samples.
    pub amplitude: f64,
    /// Phase at t = 0, rad, in (−π, π].
    pub phase_rad: f64,
    /// Constant offset.
    pub offset: f64,
    /// Root mean square of the residual `x − fit` (a fit-quality check: a response that is not
    /// a sine at the test frequency shows up here).
    pub residual_rms: f64,
}

/// Least-squares fit of a sine of the known frequency `freq_hz` to `x(t)`.
///
/// Errors: empty or mismatched slices, non-finite samples, a frequency that is not positive and
/// finite, fewer than 3 samples, or a singular system (all samples at one phase).
pub fn sine_fit(t: &[f64], x: &[f64], freq_hz: f64) -> Result<SineFit, MetricsError> {
    check_pair("t", t, "x", x)?;
    check_finite("t", t)?;
    check_finite("x", x)?;
    check_param("freq_hz", freq_hz, true)?;
    if t.len() < 3 {
        return Err(MetricsError::TooFewSamples {
            what: "x",
            needed: 3,
            got: t.len(),
        });
    }
    let w = TAU * freq_hz;
    let basis = |ti: f64| {
        let (s, c) = (w * ti).sin_cos();
        [s, c, 1.0]
    };
    let mut a = [[0.0; 3]; 3];
    let mut b = [0.0; 3];
    for (&ti, &xi) in t.iter().zip(x) {
        let phi = basis(ti);
        for r in 0..3 {
            for c in 0..3 {
                a[r][c] += phi[r] * phi[c];
            }
            b[r] += phi[r] * xi;
        }
    }
    let [ks, kc, offset] = solve3(a, b).ok_or(MetricsError::Singular)?;
    // ks sin + kc cos = A sin(wt + φ) with A cos φ = ks, A sin φ = kc.
    let amplitude = ks.hypot(kc);
    let phase_rad = wrap(kc.atan2(ks));
    let ss: f64 = t
        .iter()
        .zip(x)
        .map(|(&ti, &xi)| {
            let phi = basis(ti);
            let e = xi - (ks * phi[0] + kc * phi[1] + offset);
            e * e
        })
        .sum();
    Ok(SineFit {
        amplitude,
        phase_rad,
        offset,
        residual_rms: (ss / t.len() as f64).sqrt(),
    })
}

/// Gain `A_y / A_reference` and phase `φ_y − φ_reference` (rad, in (−π, π]; negative when `y`
/// lags) at `freq_hz`. `None` if either fit fails or the reference has no amplitude.
pub fn frequency_response(
    t: &[f64],
    reference: &[f64],
    y: &[f64],
    freq_hz: f64,
) -> Option<(f64, f64)> {
    let fr = sine_fit(t, reference, freq_hz).ok()?;
    let fy = sine_fit(t, y, freq_hz).ok()?;
    let gain = fy.amplitude / fr.amplitude;
    (fr.amplitude > 0.0 && gain.is_finite()).then(|| (gain, wrap(fy.phase_rad - fr.phase_rad)))
}

/// The −3 dB bandwidth of a sweep of `(frequency_hz, gain)` points, Hz.
///
/// The points are sorted by frequency here; points with a non-finite or non-positive frequency
/// or a non-finite or negative gain are skipped (e.g. a failed fit). Gains are normalised by the
/// gain at the lowest frequency; the bandwidth is the first frequency where the normalised gain
/// falls below `10^(−3/20)`, interpolated linearly in `(log10 f, dB)` between the bracketing
/// points. `None` with fewer than two usable points, a zero gain at the lowest frequency, or a
/// gain that never falls below −3 dB.
pub fn bandwidth_3db(points: &[(f64, f64)]) -> Option<f64> {
    let mut pts: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|&(f, g)| f.is_finite() && f > 0.0 && g.is_finite() && g >= 0.0)
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let &(_, g0) = pts.first()?;
    if g0 <= 0.0 {
        return None;
    }
    let threshold = 10f64.powf(-3.0 / 20.0);
    let i = pts.iter().position(|&(_, g)| g / g0 < threshold)?;
    // i ≥ 1: the first point's normalised gain is 1.
    let (fa, ga) = pts[i - 1];
    let (fb, gb) = pts[i];
    let (la, lb) = (fa.log10(), fb.log10());
    let db = |g: f64| 20.0 * (g / g0).max(f64::MIN_POSITIVE).log10();
    let (da, dbb) = (db(ga), db(gb));
    let frac = if dbb < da {
        ((-3.0 - da) / (dbb - da)).clamp(0.0, 1.0)
    } else {
        1.0
    };
    Some(10f64.powf(la + frac * (lb - la)))
}

/// Wraps an angle into (−π, π].
fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(TAU); // [0, 2π)
    if w > PI {
        w - TAU
    } else {
        w
    }
}

/// Solves the 3×3 system `a · x = b` by Gaussian elimination with partial pivoting; `None` if a
/// pivot is negligible relative to the matrix scale.
fn solve3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> Option<[f64; 3]> {
    let scale = a.iter().flatten().fold(0.0_f64, |m, v| m.max(v.abs()));
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    let tol = scale * 1e-12;
    for col in 0..3 {
        let p = (col..3)
            .max_by(|&r, &s| a[r][col].abs().total_cmp(&a[s][col].abs()))
            .unwrap_or(col);
        if a[p][col].abs() <= tol {
            return None;
        }
        a.swap(col, p);
        b.swap(col, p);
        let pivot_row = a[col];
        for r in col + 1..3 {
            let f = a[r][col] / pivot_row[col];
            for (v, p) in a[r].iter_mut().zip(pivot_row).skip(col) {
                *v -= f * p;
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = [0.0; 3];
    for r in (0..3).rev() {
        let s: f64 = (r + 1..3).map(|c| a[r][c] * x[c]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(fs: f64, seconds: f64) -> Vec<f64> {
        (0..(fs * seconds) as usize)
            .map(|i| i as f64 / fs)
            .collect()
    }

    #[test]
    fn metrics_sine_fit_recovers_parameters() {
        let t = grid(1000.0, 2.0);
        for &(amp, phase, offset, f) in &[
            (3.0, 0.7, 1.5, 2.0),
            (12.5, 2.5, -40.0, 0.75), // phase beyond π/2, not whole periods
            (0.2, -2.9, 0.0, 13.0),
        ] {
            let x: Vec<f64> = t
                .iter()
                .map(|&ti| amp * (TAU * f * ti + phase).sin() + offset)
                .collect();
            let fit = sine_fit(&t, &x, f).expect("well posed");
            assert!((fit.amplitude - amp).abs() < 1e-9, "{fit:?}");
            assert!((fit.phase_rad - phase).abs() < 1e-9, "{fit:?}");
            assert!((fit.offset - offset).abs() < 1e-9, "{fit:?}");
            assert!(fit.residual_rms < 1e-9);
        }
    }

    #[test]
    fn metrics_sine_fit_rejects_degenerate_input() {
        let t = grid(10.0, 1.0);
        let x = vec![1.0; t.len()];
        assert!(sine_fit(&t, &x, 0.0).is_err());
        assert!(sine_fit(&t, &x, f64::NAN).is_err());
        // Sampling exactly at the zeros of a 5 Hz sine at 10 Hz: sin column is all zero.
        assert_eq!(sine_fit(&t, &x, 5.0), Err(MetricsError::Singular));
        assert!(sine_fit(&t[..2], &x[..2], 1.0).is_err());
        assert!(sine_fit(&t, &x[..3], 1.0).is_err());
    }

    #[test]
    fn metrics_frequency_response_of_a_delay_and_gain() {
        let t = grid(1000.0, 4.0);
        let f = 1.5;
        let delay = 0.05;
        let r: Vec<f64> = t
            .iter()
            .map(|&ti| 20.0 * (TAU * f * ti).sin() + 90.0)
            .collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&ti| 14.0 * (TAU * f * (ti - delay)).sin() + 88.0)
            .collect();
        let (gain, phase) = frequency_response(&t, &r, &y, f).expect("fits");
        assert!((gain - 0.7).abs() < 1e-9);
        assert!((phase + TAU * f * delay).abs() < 1e-9, "{phase}");
        let flat = vec![1.0; t.len()];
        assert_eq!(frequency_response(&t, &flat, &y, f), None);
    }

    #[test]
    fn metrics_bandwidth_of_first_order_low_pass() {
        let fc = 3.0;
        // 0.1 Hz .. 31.6 Hz, 10 points per decade, given in descending order.
        let mut pts: Vec<(f64, f64)> = (0..=25)
            .map(|k| {
                let f = 10f64.powf(-1.0 + 0.1 * k as f64);
                (f, 0.8 / (1.0 + (f / fc).powi(2)).sqrt())
            })
            .collect();
        pts.reverse();
        let bw = bandwidth_3db(&pts).expect("rolls off");
        assert!((bw / fc - 1.0).abs() < 0.02, "{bw}");
        // A failed fit in the sweep is skipped.
        pts.push((5.0, f64::NAN));
        assert_eq!(bandwidth_3db(&pts), Some(bw));
    }

    #[test]
    fn metrics_bandwidth_edge_cases() {
        assert_eq!(bandwidth_3db(&[]), None);
        assert_eq!(bandwidth_3db(&[(1.0, 1.0)]), None);
        assert_eq!(bandwidth_3db(&[(1.0, 1.0), (10.0, 0.9)]), None);
        assert_eq!(bandwidth_3db(&[(1.0, 0.0), (10.0, 0.0)]), None);
        // Exactly at the −3 dB gain is not "below"; a drop to zero lands at the last point above.
        let g3 = 10f64.powf(-3.0 / 20.0);
        assert_eq!(bandwidth_3db(&[(1.0, 1.0), (10.0, g3)]), None);
        let bw = bandwidth_3db(&[(1.0, 1.0), (10.0, 0.0)]).expect("drops");
        assert!((1.0..1.01).contains(&bw), "{bw}");
        // −6 dB one decade up: −3 dB half a decade up.
        let half = bandwidth_3db(&[(1.0, 2.0), (10.0, 2.0 * 10f64.powf(-6.0 / 20.0))]);
        assert!((half.expect("drops") - 10f64.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn metrics_wrap_is_half_open() {
        assert!((wrap(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap(-PI) - PI).abs() < 1e-12);
        assert!((wrap(-0.5) + 0.5).abs() < 1e-15);
    }
}
