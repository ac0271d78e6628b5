//! Grading one trial: the metrics of its reference kind, the stability verdict, the thresholds.
//!
//! - Step references: 003's step metrics (rise 10→90 %, overshoot in degrees and % of the step,
//!   settling time within the scenario's band, steady-state error in degrees and %).
//! - Other references: 003's tracking metrics (Tables 10-11: mean, maximum and SD of the absolute
//!   error), plus the RMS and the signed mean error.
//! - Sweep points: gain and phase of the response at the point's frequency.
//!
//! Metrics are computed on the scenario's graded signal (the rig's sensor by default, as the
//! theses measured); the stability verdict always on the ground-truth error, so sensor spikes
//! cannot fake an oscillation.

use crate::metrics::sine::frequency_response;
use crate::metrics::stability::{stability_verdict, StabilitySpec, Verdict};
use crate::metrics::step::{step_metrics, StepSpec};
use crate::metrics::tracking::tracking_metrics;
use crate::trace::Trace;
use hilbench_core::reference::Reference;
use hilbench_core::result::{Check, Metric, Stability};
use hilbench_core::scenario::{Grading, Thresholds};

/// What a trial is graded as.
#[derive(Copy, Clone, Debug, PartialEq)]
pub enum TrialKind {
    /// A step (the reference must be [`Reference::Step`]).
    Step,
    /// Tracking of any reference.
    Tracking,
    /// One point of a sweep: frequency, and the time from which the response is measured.
    SweepPoint {
        /// Frequency, Hz.
        freq_hz: f64,
        /// Start of the measured cycles, s.
        measure_from_s: f64,
    },
}

/// Metrics and stability of a trial.
pub fn grade(
    trace: &Trace,
    reference: &Reference,
    kind: TrialKind,
    grading: &Grading,
    graded: usize,
    truth: usize,
) -> (Vec<Metric>, Stability) {
    let y = &trace.probes[graded];
    let t = &trace.t_s;
    let metrics = match (kind, reference) {
        (TrialKind::Step, Reference::Step { t_s, from, to }) => {
            let spec = StepSpec {
                t_step_s: *t_s,
                initial: *from,
                target: *to,
                band_frac: grading.band_frac,
                steady_window_s: grading.steady_window_s,
            };
            match step_metrics(t, y, &spec) {
                Ok(m) => vec![
                    Metric::new("rise_time_s", m.rise_time_s),
                    Metric::new("overshoot_deg", Some(m.overshoot_deg)),
                    Metric::new("overshoot_pct", Some(m.overshoot_pct)),
                    Metric::new("settling_time_s", m.settling_time_s),
                    Metric::new("steady_state_error_deg", Some(m.steady_state_error_deg)),
                    Metric::new("steady_state_error_pct", Some(m.steady_state_error_pct)),
                ],
                Err(_) => [
                    "rise_time_s",
                    "overshoot_deg",
                    "overshoot_pct",
                    "settling_time_s",
                    "steady_state_error_deg",
                    "steady_state_error_pct",
                ]
                .iter()
                .map(|n| Metric::new(n, None))
                .collect(),
            }
        }
        (
            TrialKind::SweepPoint {
                freq_hz,
                measure_from_s,
            },
            _,
        ) => {
            let from = t.partition_point(|&x| x < measure_from_s);
            let fr = frequency_response(&t[from..], &trace.reference[from..], &y[from..], freq_hz);
            vec![
                Metric::new("frequency_hz", Some(freq_hz)),
                Metric::new("gain", fr.map(|g| g.0)),
                Metric::new("gain_db", fr.map(|g| 20.0 * g.0.log10())),
                Metric::new("phase_deg", fr.map(|g| g.1.to_degrees())),
            ]
        }
        _ => {
            let m = tracking_metrics(&trace.reference, y, None).ok();
            vec![
                Metric::new("mean_abs_error_deg", m.map(|m| m.mean_abs_error)),
                Metric::new("max_abs_error_deg", m.map(|m| m.max_abs_error)),
                Metric::new("sd_abs_error_deg", m.map(|m| m.sd_abs_error)),
                Metric::new("rms_error_deg", m.map(|m| m.rms_error)),
                Metric::new("mean_error_deg", m.map(|m| m.mean_error)),
            ]
        }
    };
    let stability = match kind {
        TrialKind::SweepPoint { .. } => Stability::NotAssessed,
        _ => {
            let e: Vec<f64> = trace.probes[truth]
                .iter()
                .zip(&trace.reference)
                .map(|(y, r)| y - r)
                .collect();
            let spec = StabilitySpec {
                window_s: grading
                    .stability_window_s
                    .min(t.last().copied().unwrap_or(0.0)),
                amplitude_threshold: grading.oscillation_threshold,
            };
            match stability_verdict(t, &e, &spec) {
                Ok(Verdict::Stable) => Stability::Stable,
                Ok(Verdict::SustainedOscillation {
                    amplitude,
                    frequency_hz,
                }) => Stability::SustainedOscillation {
                    amplitude_deg: amplitude,
                    frequency_hz,
                },
                Ok(Verdict::Diverging { growth_ratio }) => Stability::Diverging { growth_ratio },
                Err(_) => Stability::Diverging {
                    growth_ratio: f64::NAN,
                },
            }
        }
    };
    (metrics, stability)
}

/// The trial-level thresholds and the metric each applies to.
pub fn threshold_metrics(t: &Thresholds) -> Vec<(&'static str, &'static str, f64)> {
    let mut out = Vec::new();
    let mut max = |name, v: Option<f64>| {
        if let Some(v) = v {
            out.push((name, "<=", v));
        }
    };
    max("overshoot_pct", t.max_overshoot_pct);
    max("rise_time_s", t.max_rise_time_s);
    max("settling_time_s", t.max_settling_time_s);
    max("steady_state_error_deg", t.max_steady_state_error_deg);
    max("mean_abs_error_deg", t.max_mean_abs_error_deg);
    max("max_abs_error_deg", t.max_max_abs_error_deg);
    out
}

/// Applies the thresholds to a trial's metrics and stability.
pub fn checks(metrics: &[Metric], stability: &Stability, t: &Thresholds) -> Vec<Check> {
    let mut out: Vec<Check> = threshold_metrics(t)
        .into_iter()
        .map(|(name, op, limit)| {
            let value = hilbench_core::result::metric(metrics, name);
            let passed = value.is_some_and(|v| if op == "<=" { v <= limit } else { v >= limit });
            Check {
                metric: name.into(),
                value,
                op: op.into(),
                limit,
                passed,
            }
        })
        .collect();
    if t.require_stable.unwrap_or(true) && !matches!(stability, Stability::NotAssessed) {
        out.push(Check {
            metric: "stability".into(),
            value: None,
            op: "is".into(),
            limit: 0.0,
            passed: stability.is_stable(),
        });
    }
    out
}
