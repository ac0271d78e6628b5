//! Graded channels: each controlled variable of a multi-variable rig against its own reference,
//! with 000 section 4.1's metrics.
//!
//! Per trial, on the samples from the channel's `from_s` on:
//!
//! - `lag_s`: the shift that maximises the cross-correlation of reference and measurement
//!   (positive when the measurement lags), when `remove_lag` is set and the reference varies;
//!   0 otherwise;
//! - `mean_error`, `error_sd`, `max_abs_error`: of `e = y − reference` after removing the lag;
//! - `final_error`: `e` at the last sample (cycles completed minus cycles asked), when limited;
//! - `first_over_limit_s`: when `|e|` first exceeded its `max_abs_error` limit (a trip's time),
//!   when limited; absent when it never did;
//!
//! and per case, `precision`: the per-sample standard deviation of the measurement across the
//! case's trials, averaged over the samples (000: "the standard deviation as determined at each
//! sample point between the three trials ... was then averaged across the single vector").

use crate::binding::Bindings;
use crate::metrics::tracking::{lag_by_xcorr, precision_across_trials, tracking_after_lag};
use crate::trace::Trace;
use hilbench_core::plant::{signal_index, SignalSpec};
use hilbench_core::result::{Check, Metric};
use hilbench_core::scenario::{Channel, ChannelReference};
use hilbench_core::suggest::did_you_mean;

/// Where a channel's reference comes from in a trace.
#[derive(Clone, Debug, PartialEq)]
enum RefColumn {
    Primary,
    Harness(usize),
    Report(usize),
    Constant(f64),
    /// A case parameter: its value is set per case by [`ResolvedChannel::for_case`].
    CaseParam(String),
}

/// A channel resolved against a plant's probes and the bound DBC.
#[derive(Clone, Debug, PartialEq)]
pub struct ResolvedChannel {
    /// The scenario's channel.
    pub channel: Channel,
    reference: RefColumn,
    measured: Column,
}

/// Where a channel's measurement comes from.
#[derive(Copy, Clone, Debug, PartialEq)]
enum Column {
    Probe(usize),
    Report(usize),
}

/// Resolves `channels` (the scenario's `[[grading.channels]]`), naming the field and the
/// accepted names on failure.
pub fn resolve(
    channels: &[Channel],
    probes: &[SignalSpec],
    primary: &str,
    harness: &[(String, hilbench_core::reference::Reference)],
    bindings: &Bindings,
) -> Result<Vec<ResolvedChannel>, String> {
    channels
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let measured = match signal_index(probes, &c.probe) {
                Some(k) => Column::Probe(k),
                None => match bindings.reports.iter().position(|r| *r == c.probe) {
                    Some(k) => Column::Report(k),
                    None => {
                        let hint = did_you_mean(
                            &c.probe,
                            probes
                                .iter()
                                .map(|p| p.name)
                                .chain(bindings.reports.iter().map(String::as_str)),
                        );
                        return Err(format!(
                            "grading.channels[{i}].probe = \"{}\"{hint}: the plant's probes are {}{}",
                            c.probe,
                            probes.iter().map(|p| p.name).collect::<Vec<_>>().join(", "),
                            if bindings.reports.is_empty() {
                                String::new()
                            } else {
                                format!("; the controller reports {}", bindings.reports.join(", "))
                            }
                        ))
                    }
                },
            };
            let reference = match &c.reference {
                ChannelReference::Target(v) => RefColumn::Constant(*v),
                ChannelReference::CaseParam(p) => RefColumn::CaseParam(p.clone()),
                ChannelReference::Harness(n) if n == primary => RefColumn::Primary,
                ChannelReference::Harness(n) => harness
                    .iter()
                    .position(|(h, _)| h == n)
                    .map(RefColumn::Harness)
                    .ok_or_else(|| {
                        format!(
                            "grading.channels[{i}].reference = \"{n}\"{}: no such harness \
                             signal (the harness sends {})",
                            did_you_mean(
                                n,
                                std::iter::once(primary).chain(harness.iter().map(|(h, _)| h.as_str()))
                            ),
                            std::iter::once(primary)
                                .chain(harness.iter().map(|(h, _)| h.as_str()))
                                .collect::<Vec<_>>()
                                .join(", ")
                        )
                    })?,
                ChannelReference::Report(n) => bindings
                    .reports
                    .iter()
                    .position(|r| r == n)
                    .map(RefColumn::Report)
                    .ok_or_else(|| {
                        format!(
                            "grading.channels[{i}].reference = \"{n}\"{}: the DBC's controller \
                             messages report {}",
                            did_you_mean(n, bindings.reports.iter().map(String::as_str)),
                            if bindings.reports.is_empty() {
                                "nothing".to_string()
                            } else {
                                bindings.reports.join(", ")
                            }
                        )
                    })?,
            };
            Ok(ResolvedChannel {
                channel: c.clone(),
                reference,
                measured,
            })
        })
        .collect()
}

impl ResolvedChannel {
    /// The channel for a case with these parameters: a case-parameter target becomes that
    /// case's constant.
    pub fn for_case(&self, params: &[Metric]) -> Result<ResolvedChannel, String> {
        let mut c = self.clone();
        if let RefColumn::CaseParam(p) = &self.reference {
            let v = hilbench_core::result::metric(params, p).ok_or_else(|| {
                format!(
                    "grading channel `{}`: target_param = \"{p}\"{}, but the case's parameters \
                     are {}",
                    self.channel.name,
                    did_you_mean(p, params.iter().map(|m| m.name.as_str())),
                    params
                        .iter()
                        .map(|m| m.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            })?;
            c.reference = RefColumn::Constant(v);
        }
        Ok(c)
    }

    /// The graded window of the trace: (reference, measurement), from `from_s` on.
    pub fn window(&self, trace: &Trace) -> (Vec<f64>, Vec<f64>) {
        let from = trace.t_s.partition_point(|&t| t < self.channel.from_s);
        let y = self.column(trace)[from..].to_vec();
        let r = match &self.reference {
            RefColumn::Primary => trace.reference[from..].to_vec(),
            RefColumn::Harness(k) => trace.harness[*k][from..].to_vec(),
            RefColumn::Report(k) => trace.reports[*k][from..].to_vec(),
            RefColumn::Constant(v) => vec![*v; y.len()],
            // Resolved per case before grading; unresolved, there is nothing to compare.
            RefColumn::CaseParam(_) => vec![f64::NAN; y.len()],
        };
        if self.channel.derivative {
            let dt = match trace.t_s.as_slice() {
                [a, b, ..] => b - a,
                _ => 1.0,
            };
            (derivative(&r, dt), derivative(&y, dt))
        } else {
            (r, y)
        }
    }

    fn column<'t>(&self, trace: &'t Trace) -> &'t [f64] {
        match self.measured {
            Column::Probe(k) => &trace.probes[k],
            Column::Report(k) => &trace.reports[k],
        }
    }

    /// The channel's per-trial metrics and the checks of its trial-level limits.
    pub fn grade(&self, trace: &Trace) -> (Vec<Metric>, Vec<Check>) {
        let (r, y) = self.window(trace);
        self.grade_window(trace, &r, &y)
    }

    /// [`ResolvedChannel::grade`], and the measurement column of the graded window (for the
    /// case's precision), from one pass over the trace.
    pub fn grade_and_measure(&self, trace: &Trace) -> (Vec<Metric>, Vec<Check>, Vec<f64>) {
        let (r, y) = self.window(trace);
        let (m, c) = self.grade_window(trace, &r, &y);
        (m, c, y)
    }

    fn grade_window(&self, trace: &Trace, r: &[f64], y: &[f64]) -> (Vec<Metric>, Vec<Check>) {
        let name = &self.channel.name;
        let dt = match trace.t_s.as_slice() {
            [a, b, ..] => b - a,
            _ => 0.0,
        };
        // A report is NaN until the controller first sends it: grade from the first sample
        // where both exist on.
        let start = r
            .iter()
            .zip(y)
            .position(|(a, b)| a.is_finite() && b.is_finite())
            .unwrap_or(r.len());
        let (r, y) = (&r[start..], &y[start..]);
        let lag = if self.channel.remove_lag && dt > 0.0 {
            lag_by_xcorr(r, y, dt, (self.channel.max_lag_s / dt).round() as usize)
        } else {
            None
        };
        let lag_samples = lag.map_or(0, |l| l.lag_samples);
        let m = tracking_after_lag(r, y, lag_samples).ok();
        let final_error = match (r.last(), y.last()) {
            (Some(a), Some(b)) if (b - a).is_finite() => Some(b - a),
            _ => None,
        };
        let mut metrics = Vec::with_capacity(5);
        if self.channel.remove_lag {
            metrics.push(Metric::new(
                &format!("{name}.lag_s"),
                Some(lag.map_or(0.0, |l| l.lag_s)),
            ));
        }
        metrics.extend([
            Metric::new(&format!("{name}.mean_error"), m.map(|m| m.mean_error)),
            Metric::new(&format!("{name}.error_sd"), m.map(|m| m.sd_error)),
            Metric::new(&format!("{name}.max_abs_error"), m.map(|m| m.max_abs_error)),
        ]);
        if self.channel.pass.max_abs_final_error.is_some() {
            metrics.push(Metric::new(&format!("{name}.final_error"), final_error));
        }
        // When the error first went past its limit (a trip's time), if it did.
        if let Some(lim) = self.channel.pass.max_abs_error {
            let from = trace.t_s.partition_point(|&t| t < self.channel.from_s) + start;
            let first = r
                .iter()
                .zip(y)
                .position(|(a, b)| (b - a).abs() > lim)
                .and_then(|i| trace.t_s.get(from + i).copied());
            metrics.push(Metric::new(&format!("{name}.first_over_limit_s"), first));
        }
        let p = &self.channel.pass;
        let mut checks = Vec::new();
        let mut limit = |metric: &str, value: Option<f64>, max: Option<f64>| {
            if let Some(max) = max {
                checks.push(Check {
                    metric: format!("{name}.{metric}"),
                    value,
                    op: "<=".into(),
                    limit: max,
                    passed: value.is_some_and(|v| v <= max),
                });
            }
        };
        limit(
            "abs_mean_error",
            m.map(|m| m.mean_error.abs()),
            p.max_abs_mean_error,
        );
        limit("error_sd", m.map(|m| m.sd_error), p.max_error_sd);
        limit("max_abs_error", m.map(|m| m.max_abs_error), p.max_abs_error);
        limit("lag_s", lag.map(|l| l.lag_s), p.max_lag_s);
        limit(
            "abs_final_error",
            final_error.map(f64::abs),
            p.max_abs_final_error,
        );
        (metrics, checks)
    }

    /// The case-level precision over the trials' measurements, and its check.
    pub fn precision(&self, measured: &[&[f64]]) -> (Metric, Option<Check>) {
        let name = &self.channel.name;
        let n = measured.iter().map(|m| m.len()).min().unwrap_or(0);
        let cols: Vec<&[f64]> = measured.iter().map(|m| &m[..n]).collect();
        let value = if cols.len() >= 2 {
            precision_across_trials(&cols).ok()
        } else {
            None
        };
        let check = self.channel.pass.max_precision.map(|max| Check {
            metric: format!("{name}.precision"),
            value,
            op: "<=".into(),
            limit: max,
            passed: value.is_some_and(|v| v <= max),
        });
        (Metric::new(&format!("{name}.precision"), value), check)
    }
}

/// Central differences (one-sided at the ends), per second.
fn derivative(x: &[f64], dt: f64) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|i| match (i.checked_sub(1), (i + 1 < n).then_some(i + 1)) {
            (Some(a), Some(b)) => (x[b] - x[a]) / (2.0 * dt),
            (None, Some(b)) => (x[b] - x[i]) / dt,
            (Some(a), None) => (x[i] - x[a]) / dt,
            (None, None) => 0.0,
        })
        .collect()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // a test fails loudly on a missing metric
mod tests {
    use super::*;
    use hilbench_core::scenario::ChannelThresholds;

    fn trace_of(t: &[f64], r: &[f64], y: &[f64]) -> Trace {
        let mut tr = Trace::with_capacity(1, t.len());
        for i in 0..t.len() {
            tr.push(t[i], r[i], &[y[i]]);
        }
        tr
    }

    fn channel(reference: RefColumn, remove_lag: bool, pass: ChannelThresholds) -> ResolvedChannel {
        ResolvedChannel {
            channel: Channel {
                name: "fe".into(),
                reference: ChannelReference::Harness("setpoint_deg".into()),
                probe: "y".into(),
                derivative: false,
                remove_lag,
                max_lag_s: 2.0,
                table: None,
                from_s: 0.0,
                pass,
            },
            reference,
            measured: Column::Probe(0),
        }
    }

    #[test]
    fn a_delayed_sine_grades_its_lag_and_no_error_after_removing_it() {
        let dt = 0.01;
        let t: Vec<f64> = (0..2000).map(|i| i as f64 * dt).collect();
        let w = 2.0 * std::f64::consts::PI * 0.1; // two periods in 20 s, longer than the lag window
        let r: Vec<f64> = t.iter().map(|t| 30.0 * (w * t).sin()).collect();
        // The measurement lags by 25 samples (0.25 s) and sits 0.5 above.
        let y: Vec<f64> = t
            .iter()
            .map(|t| 30.0 * (w * (t - 0.25)).sin() + 0.5)
            .collect();
        let tr = trace_of(&t, &r, &y);
        let (m, checks) = channel(
            RefColumn::Primary,
            true,
            ChannelThresholds {
                max_abs_mean_error: Some(0.4),
                ..Default::default()
            },
        )
        .grade(&tr);
        let get = |n: &str| m.iter().find(|x| x.name == n).and_then(|x| x.value);
        let lag = get("fe.lag_s").unwrap();
        assert!((lag - 0.25).abs() < 1e-9, "lag {lag}");
        assert!((get("fe.mean_error").unwrap() - 0.5).abs() < 1e-9);
        assert!(get("fe.error_sd").unwrap() < 1e-9);
        assert!((get("fe.max_abs_error").unwrap() - 0.5).abs() < 1e-9);
        // |mean| 0.5 > 0.4: the check fails and says so.
        assert_eq!(checks.len(), 1);
        assert!(!checks[0].passed);
        assert_eq!(checks[0].metric, "fe.abs_mean_error");
    }

    #[test]
    fn a_derivative_channel_grades_velocity_and_the_final_error_is_the_last_sample() {
        // A ramp at 12.5 deg/s (750 deg/min) against a measurement at 12.0 deg/s.
        let t: Vec<f64> = (0..101).map(|i| f64::from(i) * 0.01).collect();
        let r: Vec<f64> = t.iter().map(|t| 12.5 * t).collect();
        let y: Vec<f64> = t.iter().map(|t| 12.0 * t).collect();
        let tr = trace_of(&t, &r, &y);
        let mut ch = channel(RefColumn::Primary, false, ChannelThresholds::default());
        ch.channel.derivative = true;
        let (m, _) = ch.grade(&tr);
        let get = |n: &str| {
            m.iter()
                .find(|x| x.name == n)
                .and_then(|x| x.value)
                .unwrap()
        };
        assert!((get("fe.mean_error") + 0.5).abs() < 1e-9);
        assert!(get("fe.error_sd") < 1e-9);
        ch.channel.derivative = false;
        ch.channel.pass.max_abs_final_error = Some(0.1);
        let (m, checks) = ch.grade(&tr);
        assert!(!checks[0].passed, "|final error| 0.5 > 0.1");
        let fin = m
            .iter()
            .find(|x| x.name == "fe.final_error")
            .and_then(|x| x.value);
        assert!((fin.unwrap() + 0.5).abs() < 1e-9, "{fin:?}");
    }

    /// A controller's reference report is absent (NaN in the trace) until its trajectory starts
    /// (002's CPM commands no knee angle while idle or homing): the channel is graded from the
    /// first commanded sample on, and a real error after that still fails.
    #[test]
    fn a_reference_reported_only_once_its_trajectory_starts_is_graded_from_there() {
        let t: Vec<f64> = (1..=400).map(|i| f64::from(i) * 0.01).collect();
        // Idle at 60 deg for the first second with nothing commanded, then a command that the
        // measurement follows 0.5 off until 3 s, and 5 off after.
        let cmd: Vec<f64> = t
            .iter()
            .map(|&t| if t < 1.0 { f64::NAN } else { 60.0 + t })
            .collect();
        let y: Vec<f64> = t
            .iter()
            .zip(&cmd)
            .map(|(&t, c)| match t {
                t if t < 1.0 => 60.0,
                t if t < 3.0 => c + 0.5,
                _ => c + 5.0,
            })
            .collect();
        let mut tr = Trace::with_capacity(1, t.len()).with_extra_columns(0, 1, t.len());
        for i in 0..t.len() {
            tr.push(t[i], 0.0, &[y[i]]);
            tr.push_extra(&[], &[cmd[i]]);
        }
        let pass = ChannelThresholds {
            max_abs_error: Some(3.0),
            ..Default::default()
        };
        let ch = channel(RefColumn::Report(0), false, pass);
        let get = |m: &[Metric], n: &str| m.iter().find(|x| x.name == n).and_then(|x| x.value);
        let (m, checks) = ch.grade(&tr);
        // The real error after 3 s fails, and its time is where it began, not the idle start.
        assert!((get(&m, "fe.first_over_limit_s").unwrap() - 3.0).abs() < 1e-9);
        assert!((get(&m, "fe.max_abs_error").unwrap() - 5.0).abs() < 1e-9);
        assert!(!checks[0].passed);
        // Within 3 s the same run passes: the idle second was never compared with anything.
        let short = |tr: &Trace, n: usize| {
            let mut s = Trace::with_capacity(1, n).with_extra_columns(0, 1, n);
            for i in 0..n {
                s.push(tr.t_s[i], 0.0, &[tr.probes[0][i]]);
                s.push_extra(&[], &[tr.reports[0][i]]);
            }
            s
        };
        let (m, checks) = ch.grade(&short(&tr, 290));
        assert_eq!(get(&m, "fe.first_over_limit_s"), None);
        assert!((get(&m, "fe.max_abs_error").unwrap() - 0.5).abs() < 1e-9);
        assert!(checks[0].passed);
        // Nothing ever commanded: no metric, and the limit's check fails rather than passing.
        let (m, checks) = ch.grade(&short(&tr, 90));
        assert_eq!(get(&m, "fe.max_abs_error"), None);
        assert!(!checks[0].passed);
    }

    #[test]
    fn a_held_constant_grades_without_lag_and_precision_is_the_spread_across_trials() {
        let t: Vec<f64> = (0..4).map(|i| f64::from(i) * 0.1).collect();
        let y = [1.0, -1.0, 1.0, -1.0];
        let tr = trace_of(&t, &[0.0; 4], &y);
        let ch = channel(
            RefColumn::Constant(-90.0),
            true,
            ChannelThresholds {
                max_precision: Some(0.5),
                ..Default::default()
            },
        );
        let (m, _) = ch.grade(&tr);
        let get = |n: &str| m.iter().find(|x| x.name == n).and_then(|x| x.value);
        // Constant references have no lag to find.
        assert_eq!(get("fe.lag_s"), Some(0.0));
        assert_eq!(get("fe.mean_error"), Some(90.0));
        assert_eq!(get("fe.max_abs_error"), Some(91.0));
        // Two trials that differ by 2 everywhere: per-sample sample SD = sqrt(2).
        let (p, check) = ch.precision(&[&[0.0; 4], &[2.0; 4]]);
        assert!((p.value.unwrap() - 2f64.sqrt()).abs() < 1e-12);
        assert!(!check.unwrap().passed);
        // One trial: no precision, and the check fails rather than passing vacuously.
        let (p, check) = ch.precision(&[&[0.0; 4]]);
        assert_eq!(p.value, None);
        assert!(!check.unwrap().passed);
    }
}
