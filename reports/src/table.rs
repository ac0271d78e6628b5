//! The table model: cases as columns, metrics as rows.

use hilbench_core::result::{CaseResult, RunResult, Stability};

/// A metric's row label and the unit beside it in a table's row: the metric catalogue's
/// ([`hilbench_core::metric`]). A channel's figure is labelled by its name, and its unit goes
/// in the files' unit column ([`unit_of`]) rather than the label.
pub fn display_name(metric: &str) -> (&str, &'static str) {
    let d = hilbench_core::metric::describe(metric);
    if metric.contains('.') {
        (d.label, "")
    } else {
        (d.label, d.unit)
    }
}

/// A metric's unit in words for files (`s`, `°`, `%`, `lbf`), `""` for a count or a code: the
/// metric catalogue's, a channel's figure (`knee_deg.mean_error`) in the unit its channel's
/// name ends in (`_deg`, `_deg_s`, `_lbf`, `_counts`), seconds for its lag and trip time.
pub fn unit_of(metric: &str) -> &'static str {
    hilbench_core::metric::describe(metric).unit
}

/// Decimal places for a metric (003 prints three; gains in dB and phases two).
fn places(metric: &str) -> usize {
    hilbench_core::metric::describe(metric).places
}

/// `mean±sd` with the metric's precision (the value alone from one trial: an SD of one is no
/// figure), `—` when absent, and the count of trials that lack it.
pub fn cell(metric: &str, case: &CaseResult) -> String {
    let p = places(metric);
    match case.summary.iter().find(|s| s.name == metric) {
        Some(s) => match (s.mean, s.sd) {
            (Some(m), _) if s.n == 1 && s.missing == 0 => format!("{m:.p$}"),
            (Some(m), _) if s.n == 1 => format!("{m:.p$} ({} n/a)", s.missing),
            (Some(m), Some(sd)) if s.missing == 0 => format!("{m:.p$}±{sd:.p$}"),
            (Some(m), Some(sd)) => format!("{m:.p$}±{sd:.p$} ({} n/a)", s.missing),
            _ => format!("— ({} n/a)", s.missing),
        },
        None => "—".into(),
    }
}

/// The metric names of a run's tables, in the order trials report them (sweep points excluded:
/// they get their own table).
pub fn metric_rows(run: &RunResult) -> Vec<String> {
    let first = run.cases.first().and_then(|c| c.trials.first());
    first
        .map(|t| {
            t.metrics
                .iter()
                .map(|m| m.name.clone())
                // A sweep's points differ in frequency: their mean over the trials means
                // nothing, and the per-frequency table shows them.
                .filter(|n| {
                    !matches!(
                        n.as_str(),
                        "frequency_hz" | "gain" | "gain_db" | "phase_deg"
                    )
                })
                .collect()
        })
        .unwrap_or_default()
}

/// True for a frequency sweep.
pub fn is_sweep(run: &RunResult) -> bool {
    run.cases
        .iter()
        .any(|c| c.case_metrics.iter().any(|m| m.name == "bandwidth_3db_hz"))
}

/// A graded channel's metric (`knee_deg.error_sd`) as a row label and unit: the channel's
/// name, then what it is.
pub fn channel_label(metric: &str) -> Option<(String, &'static str)> {
    let (channel, what) = metric.split_once('.')?;
    let (what, unit) = match what {
        "lag_s" => ("lag", "s"),
        "mean_error" => ("mean error", ""),
        "error_sd" => ("error SD", ""),
        "max_abs_error" => ("max |error|", ""),
        "final_error" => ("final error", ""),
        "first_over_limit_s" => ("first over its limit", "s"),
        "precision" => ("precision", ""),
        _ => return None,
    };
    Some((format!("{channel}: {what}"), unit))
}

/// A case's stability over its trials, e.g. `10/10 stable` or `10/10 oscillating (14.2°, 3.1 Hz)`.
pub fn stability_cell(case: &CaseResult) -> String {
    let n = case.trials.len();
    let judged: Vec<&Stability> = case
        .trials
        .iter()
        .map(|t| &t.stability)
        .filter(|s| !matches!(s, Stability::NotAssessed))
        .collect();
    if judged.is_empty() {
        return "not judged".into();
    }
    let stable = judged.iter().filter(|s| s.is_stable()).count();
    if stable == judged.len() {
        return format!("{stable}/{n} stable");
    }
    let osc: Vec<(f64, f64)> = judged
        .iter()
        .filter_map(|s| match s {
            Stability::SustainedOscillation {
                amplitude_deg,
                frequency_hz,
            } => Some((*amplitude_deg, *frequency_hz)),
            _ => None,
        })
        .collect();
    let div = judged
        .iter()
        .filter(|s| matches!(s, Stability::Diverging { .. }))
        .count();
    let mut parts = Vec::new();
    if !osc.is_empty() {
        let a = osc.iter().map(|o| o.0).sum::<f64>() / osc.len() as f64;
        let f = osc.iter().map(|o| o.1).sum::<f64>() / osc.len() as f64;
        parts.push(format!(
            "{}/{n} oscillating ({a:.1}°, {f:.1} Hz)",
            osc.len()
        ));
    }
    if div > 0 {
        parts.push(format!("{div}/{n} diverging"));
    }
    if stable > 0 {
        parts.push(format!("{stable}/{n} stable"));
    }
    parts.join(", ")
}

/// `passed/total` trials of a case.
pub fn passed_cell(case: &CaseResult) -> String {
    let p = case.trials.iter().filter(|t| t.passed).count();
    format!("{p}/{}", case.trials.len())
}

/// A parameter value as the thesis writes gains (no trailing zeros).
pub fn param_value(v: Option<f64>) -> String {
    match v {
        Some(x) => {
            let s = format!("{x:.4}");
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        }
        None => "—".into(),
    }
}

/// The parameter names of a run's cases, in order.
pub fn param_names(run: &RunResult) -> Vec<String> {
    run.cases
        .first()
        .map(|c| c.params.iter().map(|p| p.name.clone()).collect())
        .unwrap_or_default()
}

/// Rows of a table block: (label, unit, cells).
pub type Rows = Vec<(String, String, Vec<String>)>;

/// The rows of the table for `cases`: parameters, metrics, stability, trials passed.
pub fn rows(run: &RunResult, cases: &[CaseResult]) -> Rows {
    let mut out: Rows = Vec::new();
    for p in param_names(run) {
        let cells = cases
            .iter()
            .map(|c| param_value(c.params.iter().find(|x| x.name == p).and_then(|x| x.value)))
            .collect();
        out.push((gain_label(&p), String::new(), cells));
    }
    let mut last_label = String::new();
    for m in metric_rows(run) {
        if let Some(named) = named_value_row(run, cases, &m) {
            out.extend(named);
            continue;
        }
        if let Some((label, _)) = channel_label(&m) {
            // The channel's own unit (from its name: `knee_deg` is in degrees), or seconds.
            let unit = match unit_of(&m) {
                "" => String::new(),
                u => format!("({u})"),
            };
            out.push((label, unit, cases.iter().map(|c| cell(&m, c)).collect()));
            continue;
        }
        let (label, unit) = display_name(&m);
        // Consecutive rows of one quantity in two units share the label, as in 003 Table 8.
        let shown = if label == last_label {
            String::new()
        } else {
            label.to_string()
        };
        last_label = label.to_string();
        out.push((
            shown,
            format!("({unit})"),
            cases.iter().map(|c| cell(&m, c)).collect(),
        ));
        if let Some(row) = comparison_row(run, cases, &m) {
            out.push(row);
        }
    }
    // Case-level channel metrics (precision across the trials).
    let mut case_names: Vec<&str> = Vec::new();
    for c in cases {
        for m in &c.case_metrics {
            if m.name != "bandwidth_3db_hz"
                && m.value.is_some()
                && !case_names.contains(&m.name.as_str())
            {
                case_names.push(&m.name);
            }
        }
    }
    for name in case_names {
        let label = channel_label(name).map_or_else(|| name.to_string(), |(l, _)| l);
        out.push((
            label,
            String::new(),
            cases
                .iter()
                .map(|c| {
                    hilbench_core::result::metric(&c.case_metrics, name)
                        .map_or("—".into(), |v| format!("{v:.3}"))
                })
                .collect(),
        ));
    }
    if is_sweep(run) {
        out.push((
            "-3 dB bandwidth".into(),
            "(Hz)".into(),
            cases
                .iter()
                .map(|c| {
                    let bw = c
                        .case_metrics
                        .iter()
                        .find(|m| m.name == "bandwidth_3db_hz")
                        .and_then(|m| m.value);
                    bw.map_or("above the sweep".into(), |b| format!("{b:.2}"))
                })
                .collect(),
        ));
    }
    out.push((
        "Stability".into(),
        String::new(),
        cases.iter().map(stability_cell).collect(),
    ));
    out.push((
        "Trials passed".into(),
        String::new(),
        cases.iter().map(passed_cell).collect(),
    ));
    out
}

/// The row of a channel metric whose values the DBC names (`fault_code`: `1
/// "following_error"`), or no row (an empty list) where it means nothing for named values:
/// `max |error|` from a target becomes the worst value by name and `final error` the final
/// value by name, trial by trial (`following_error ×7, none ×3` when they differ); a mean or SD
/// of codes is left out of the table (it stays in the JSON and CSV). `None` when the channel
/// has no named values or the metric is another (its usual row).
fn named_value_row(
    run: &RunResult,
    cases: &[CaseResult],
    metric: &str,
) -> Option<Vec<(String, String, Vec<String>)>> {
    let (channel, what) = metric.split_once('.')?;
    let names = run.value_names.iter().find(|v| v.channel == channel)?;
    let (label, signed) = match what {
        "mean_error" | "error_sd" => return Some(Vec::new()),
        "max_abs_error" => ("worst value", false),
        "final_error" => ("final value", true),
        _ => return None,
    };
    let cells = cases
        .iter()
        .map(|c| {
            let mut seen: Vec<(String, usize)> = Vec::new();
            for t in &c.trials {
                let Some(e) = hilbench_core::result::metric(&t.metrics, metric) else {
                    continue;
                };
                // |error| loses the sign: the value is the one of ±|e| the DBC names.
                let name = names
                    .name_of_error(e)
                    .or_else(|| (!signed).then(|| names.name_of_error(-e)).flatten())
                    .map_or_else(|| format!("{:.3}", names.target + e), str::to_string);
                match seen.iter_mut().find(|(n, _)| *n == name) {
                    Some((_, k)) => *k += 1,
                    None => seen.push((name, 1)),
                }
            }
            match seen.as_slice() {
                [] => "—".to_string(),
                [(name, _)] => name.clone(),
                many => many
                    .iter()
                    .map(|(n, k)| format!("{n} ×{k}"))
                    .collect::<Vec<_>>()
                    .join(", "),
            }
        })
        .collect();
    Some(vec![(format!("{channel}: {label}"), String::new(), cells)])
}

/// A case parameter's row label: the gains by name, others in words (`triceps_load_lbf` →
/// `triceps load (lbf)`).
fn gain_label(p: &str) -> String {
    match p {
        "kp" => "P gain".into(),
        "ki" => "I gain".into(),
        "kd" => "D gain".into(),
        "kv" => "velocity feedback gain".into(),
        other => crate::thesis_table::words(other),
    }
}

/// The published figures for `metric` under the run's own, when the scenario names a
/// comparison and it has a figure for at least one of `cases`.
fn comparison_row(
    run: &RunResult,
    cases: &[CaseResult],
    metric: &str,
) -> Option<(String, String, Vec<String>)> {
    let cmp = run.comparison.as_ref()?;
    let p = places(metric);
    let cells: Vec<String> = cases
        .iter()
        .map(|c| match cmp.find(&c.params, metric) {
            Some(r) => match r.sd {
                Some(sd) => format!("{:.p$}±{sd:.p$}", r.mean),
                None => format!("{:.p$}", r.mean),
            },
            None => "—".into(),
        })
        .collect();
    cells
        .iter()
        .any(|c| c != "—")
        .then(|| (format!("  {}", cmp.label), String::new(), cells))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baseline::tests::case;
    use hilbench_core::result::MetricSummary;

    #[test]
    fn units_come_from_the_catalogue_or_the_channel_name() {
        assert_eq!(unit_of("overshoot_pct"), "%");
        assert_eq!(unit_of("rise_time_s"), "s");
        assert_eq!(unit_of("knee_deg.mean_error"), "°");
        assert_eq!(unit_of("knee_velocity_deg_s.error_sd"), "°/s");
        assert_eq!(unit_of("knee_deg.lag_s"), "s");
        assert_eq!(unit_of("following_error_counts.max_abs_error"), "counts");
        assert_eq!(unit_of("fault_code.max_abs_error"), "");
        assert_eq!(unit_of("cycles.final_error"), "");
        assert_eq!(unit_of("tension_triceps_lbf.mean_error"), "lbf");
    }

    #[test]
    fn named_values_show_by_name_and_their_mean_and_sd_are_left_out() {
        use crate::baseline::tests::run;
        use hilbench_core::result::{ChannelValueNames, Metric};
        let mut c = case("x", &[], false);
        let first = c.trials[0].clone();
        let trial = |worst: f64, last: f64| {
            let mut t = first.clone();
            t.metrics = vec![
                Metric::new("fault_code.mean_error", Some(0.9)),
                Metric::new("fault_code.max_abs_error", Some(worst)),
                Metric::new("fault_code.final_error", Some(last)),
                Metric::new("fault_code.first_over_limit_s", Some(0.7)),
            ];
            t
        };
        c.trials = vec![
            trial(1.0, 1.0),
            trial(1.0, 1.0),
            trial(0.0, 0.0),
            trial(3.0, -1.0),
        ];
        c.summary = [
            "mean_error",
            "max_abs_error",
            "final_error",
            "first_over_limit_s",
        ]
        .iter()
        .map(|m| hilbench_core::result::MetricSummary {
            name: format!("fault_code.{m}"),
            mean: Some(1.0),
            sd: Some(0.0),
            n: 4,
            missing: 0,
        })
        .collect();
        let mut r = run("cpm", vec![c.clone()]);
        let names = |target| ChannelValueNames {
            channel: "fault_code".into(),
            target,
            names: vec![(0.0, "none".into()), (1.0, "following_error".into())],
        };
        r.value_names = vec![names(0.0)];
        let rows = rows(&r, &r.cases);
        let find = |label: &str| {
            rows.iter()
                .find(|(l, _, _)| l == label)
                .map(|(_, _, c)| c.clone())
        };
        assert_eq!(
            find("fault_code: worst value"),
            Some(vec!["following_error ×2, none ×1, 3.000 ×1".to_string()])
        );
        assert_eq!(
            find("fault_code: final value"),
            Some(vec!["following_error ×2, none ×1, -1.000 ×1".to_string()])
        );
        assert_eq!(
            find("fault_code: mean error"),
            None,
            "a mean of codes is left out"
        );
        assert!(find("fault_code: first over its limit").is_some());
        // A target of 1: an error of −1 is the value 0.
        r.value_names = vec![names(1.0)];
        r.cases[0].trials = vec![trial(1.0, -1.0)];
        let rows = super::rows(&r, &r.cases);
        let final_row = rows.iter().find(|(l, _, _)| l == "fault_code: final value");
        assert_eq!(final_row.map(|(_, _, c)| c[0].as_str()), Some("none"));
        // Without names the usual rows.
        r.value_names.clear();
        let rows = super::rows(&r, &r.cases);
        assert!(rows.iter().any(|(l, _, _)| l == "fault_code: mean error"));
    }

    #[test]
    fn one_trial_shows_its_value_without_an_sd_and_parameters_read_in_words() {
        let mut c = case("x", &[("rise_time_s", Some(0.25))], true);
        let summary = |n, missing, sd| MetricSummary {
            name: "rise_time_s".into(),
            mean: Some(0.25),
            sd: Some(sd),
            n,
            missing,
        };
        c.summary = vec![summary(1, 0, 0.0)];
        assert_eq!(cell("rise_time_s", &c), "0.250");
        c.summary = vec![summary(1, 2, 0.0)];
        assert_eq!(cell("rise_time_s", &c), "0.250 (2 n/a)");
        c.summary = vec![summary(3, 0, 0.01)];
        assert_eq!(cell("rise_time_s", &c), "0.250±0.010");
        assert_eq!(gain_label("kd"), "D gain");
        assert_eq!(gain_label("triceps_load_lbf"), "triceps load (lbf)");
        assert_eq!(gain_label("loading_condition"), "loading condition");
    }
}
