//! One grading model: every graded channel of a run, the primary grade among them.
//!
//! A run grades a list of [`GradedChannel`]s, in a fixed order: the primary grade first (when the
//! scenario has a `[reference]` and does not turn it off), then each `[[grading.channels]]`
//! entry. Every channel is graded the same two ways:
//!
//! - per trial, on the trial's trace: its metrics, the checks of its trial-level limits and
//!   what it keeps for its case ([`TrialGrade`]);
//! - per case, on what its trials kept: its case-level metrics and checks (the sweep's −3 dB
//!   bandwidth for the primary grade, the precision across trials for a tracking channel).
//!
//! The two kinds differ only in what they compute:
//!
//! - [`PrimaryChannel`]: the reference against the plant's graded probe, with 003's step,
//!   tracking or sweep-point metrics ([`crate::grade`]), the stability verdict on the ground
//!   truth, and the `[grading.pass]` limits;
//! - [`ResolvedChannel`]: a controlled variable against its own reference, with 000 section
//!   4.1's metrics ([`crate::channels`]).

use crate::channels::ResolvedChannel;
use crate::grade::{checks, grade, TrialKind};
use crate::metrics::sine::bandwidth_3db;
use crate::trace::Trace;
use hilbench_core::reference::Reference;
use hilbench_core::result::{metric, Check, Metric, Stability};
use hilbench_core::scenario::Grading;

/// What one trial is graded against: its reference and the kind of grade it gets (a sweep's
/// trials differ in both).
#[derive(Clone, Debug, PartialEq)]
pub struct TrialPlan {
    /// The reference the harness sent.
    pub reference: Reference,
    /// Step, tracking or one point of a sweep.
    pub kind: TrialKind,
}

/// The primary grade as a channel: the scenario's reference against the plant's graded probe.
#[derive(Clone, Debug, PartialEq)]
pub struct PrimaryChannel {
    /// The scenario's grading settings (band, windows, oscillation threshold, `[grading.pass]`;
    /// without the tracking channels, which are channels of their own).
    pub grading: Grading,
    /// Probe index of the graded signal (the rig's sensor, or the truth).
    pub graded: usize,
    /// Probe index of the ground truth (the stability verdict's).
    pub truth: usize,
}

/// One graded channel of a run.
#[derive(Clone, Debug, PartialEq)]
pub enum GradedChannel {
    /// The primary grade.
    Primary(PrimaryChannel),
    /// A `[[grading.channels]]` entry.
    Tracking(ResolvedChannel),
}

/// What a channel keeps from each trial for its case-level grade.
#[derive(Clone, Debug, PartialEq)]
pub enum CaseData {
    /// Nothing (a step or tracking trial of the primary grade).
    None,
    /// A sweep point's frequency (Hz) and gain, for the case's bandwidth.
    SweepPoint(f64, f64),
    /// A tracking channel's measurement over its graded window, for the case's precision.
    Measured(Vec<f64>),
}

/// One channel's grade of one trial.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialGrade {
    /// Its metrics, in a fixed order.
    pub metrics: Vec<Metric>,
    /// Its trial-level checks.
    pub checks: Vec<Check>,
    /// The stability verdict (the primary grade's; `None` from a channel that gives none).
    pub stability: Option<Stability>,
    /// What the case-level grade needs of this trial.
    pub case_data: CaseData,
}

impl GradedChannel {
    /// The channel for a case with these parameters (a tracking channel's `target_param`
    /// becomes the case's value); errors name the channel and the case's parameters.
    pub fn for_case(&self, params: &[Metric]) -> Result<GradedChannel, String> {
        match self {
            GradedChannel::Primary(p) => Ok(GradedChannel::Primary(p.clone())),
            GradedChannel::Tracking(c) => c.for_case(params).map(GradedChannel::Tracking),
        }
    }

    /// Grades one trial's trace under `plan`.
    pub fn grade_trial(&self, trace: &Trace, plan: &TrialPlan) -> TrialGrade {
        match self {
            GradedChannel::Primary(p) => {
                let (metrics, stability) = grade(
                    trace,
                    &plan.reference,
                    plan.kind,
                    &p.grading,
                    p.graded,
                    p.truth,
                );
                let checks = checks(&metrics, &stability, &p.grading.pass);
                let case_data = match plan.kind {
                    TrialKind::SweepPoint { freq_hz, .. } => metric(&metrics, "gain")
                        .map_or(CaseData::None, |g| CaseData::SweepPoint(freq_hz, g)),
                    _ => CaseData::None,
                };
                TrialGrade {
                    metrics,
                    checks,
                    stability: Some(stability),
                    case_data,
                }
            }
            GradedChannel::Tracking(c) => {
                let (metrics, checks, measured) = c.grade_and_measure(trace);
                TrialGrade {
                    metrics,
                    checks,
                    stability: None,
                    case_data: CaseData::Measured(measured),
                }
            }
        }
    }

    /// Grades a case from what its trials kept (`data`, in trial order; trials that could not
    /// start kept nothing): the case-level metrics and checks. `sweep` says whether the
    /// scenario is a sweep (its primary grade then gives the bandwidth, even of no points).
    pub fn grade_case(&self, data: &[&CaseData], sweep: bool) -> (Vec<Metric>, Vec<Check>) {
        match self {
            GradedChannel::Primary(p) => {
                if !sweep {
                    return (Vec::new(), Vec::new());
                }
                let points: Vec<(f64, f64)> = data
                    .iter()
                    .filter_map(|d| match d {
                        CaseData::SweepPoint(f, g) => Some((*f, *g)),
                        _ => None,
                    })
                    .collect();
                let bw = bandwidth_3db(&points);
                let checks = p
                    .grading
                    .pass
                    .min_bandwidth_hz
                    .map(|limit| Check {
                        metric: "bandwidth_3db_hz".into(),
                        value: bw,
                        op: ">=".into(),
                        limit,
                        passed: bw.is_some_and(|b| b >= limit),
                    })
                    .into_iter()
                    .collect();
                (vec![Metric::new("bandwidth_3db_hz", bw)], checks)
            }
            GradedChannel::Tracking(c) => {
                let measured: Vec<&[f64]> = data
                    .iter()
                    .filter_map(|d| match d {
                        CaseData::Measured(x) => Some(x.as_slice()),
                        _ => None,
                    })
                    .collect();
                let (m, check) = c.precision(&measured);
                (vec![m], check.into_iter().collect())
            }
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // a test fails loudly on a missing metric
mod tests {
    use super::*;
    use hilbench_core::scenario::{GradedSignal, Thresholds};

    fn primary(pass: Thresholds) -> GradedChannel {
        GradedChannel::Primary(PrimaryChannel {
            grading: Grading {
                signal: GradedSignal::Truth,
                band_frac: 0.05,
                steady_window_s: 1.0,
                stability_window_s: 3.0,
                oscillation_threshold: 2.0,
                pass,
                channels: Vec::new(),
                primary: true,
            },
            graded: 0,
            truth: 0,
        })
    }

    /// A sweep point's gain: the response `g · sin` to a unit sine at `f` Hz.
    fn sweep_trace(f: f64, g: f64) -> Trace {
        let dt = 0.001;
        let mut tr = Trace::with_capacity(1, 4000);
        for i in 0..4000 {
            let t = f64::from(i) * dt;
            let r = (2.0 * std::f64::consts::PI * f * t).sin();
            tr.push(t, r, &[g * r]);
        }
        tr
    }

    #[test]
    fn the_primary_grade_keeps_each_sweep_points_gain_and_grades_the_case_bandwidth() {
        let ch = primary(Thresholds {
            min_bandwidth_hz: Some(3.0),
            ..Default::default()
        });
        // Gains 1, 1 and 0.5 at 1, 2 and 4 Hz: the response crosses −3 dB (0.7079) between 2
        // and 4 Hz, so the bandwidth lies strictly between them.
        let mut kept = Vec::new();
        for (f, g) in [(1.0, 1.0), (2.0, 1.0), (4.0, 0.5)] {
            let plan = TrialPlan {
                reference: Reference::Constant { value: 0.0 },
                kind: TrialKind::SweepPoint {
                    freq_hz: f,
                    measure_from_s: 1.0,
                },
            };
            let g_trial = ch.grade_trial(&sweep_trace(f, g), &plan);
            assert_eq!(g_trial.stability, Some(Stability::NotAssessed));
            match &g_trial.case_data {
                CaseData::SweepPoint(ff, gg) => {
                    assert_eq!(*ff, f);
                    assert!((gg - g).abs() < 1e-3, "gain {gg} against {g}");
                }
                other => panic!("a sweep point keeps its gain, not {other:?}"),
            }
            kept.push(g_trial.case_data);
        }
        let data: Vec<&CaseData> = kept.iter().collect();
        let (m, c) = ch.grade_case(&data, true);
        let bw = m[0].value.unwrap();
        assert_eq!(m[0].name, "bandwidth_3db_hz");
        assert!(bw > 2.0 && bw < 4.0, "bandwidth {bw}");
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].passed, bw >= 3.0);
        // Not a sweep: the primary grade has nothing to say about the case.
        assert_eq!(ch.grade_case(&data, false), (Vec::new(), Vec::new()));
    }

    #[test]
    fn the_primary_grades_a_step_with_its_thresholds_and_the_stability_check() {
        let ch = primary(Thresholds {
            max_overshoot_pct: Some(1.0),
            ..Default::default()
        });
        // A first-order response to a 0 → 10 step at 1 s (no overshoot), 5 s long.
        let mut tr = Trace::with_capacity(1, 5000);
        for i in 0..5000 {
            let t = f64::from(i) * 0.001;
            let r = if t < 1.0 { 0.0 } else { 10.0 };
            let y = if t < 1.0 {
                0.0
            } else {
                10.0 * (1.0 - (-(t - 1.0) / 0.05).exp())
            };
            tr.push(t, r, &[y]);
        }
        let plan = TrialPlan {
            reference: Reference::Step {
                t_s: 1.0,
                from: 0.0,
                to: 10.0,
            },
            kind: TrialKind::Step,
        };
        let g = ch.grade_trial(&tr, &plan);
        assert_eq!(g.metrics[0].name, "rise_time_s");
        // 10 → 90 % of a first-order lag: τ ln 9.
        let rise = g.metrics[0].value.unwrap();
        assert!((rise - 0.05 * 9f64.ln()).abs() < 2e-3, "rise {rise}");
        let names: Vec<&str> = g.checks.iter().map(|c| c.metric.as_str()).collect();
        assert_eq!(names, ["overshoot_pct", "stability"]);
        assert!(g.checks.iter().all(|c| c.passed));
        assert_eq!(g.stability, Some(Stability::Stable));
        assert_eq!(g.case_data, CaseData::None);
    }
}
