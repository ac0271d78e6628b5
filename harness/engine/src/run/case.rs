//! One case's result from its trials: the metric summaries and the case-level checks.

use super::CaseSpec;
use crate::metrics::sine::bandwidth_3db;
use crate::metrics::stats::summarize;
use hilbench_core::result::{metric, CaseResult, Check, Metric, MetricSummary, TrialResult};
use hilbench_core::scenario::{ReferencePlan, Scenario};

pub(super) fn case_result(
    case: &CaseSpec,
    trials: Vec<TrialResult>,
    sweep: &[(f64, f64)],
    sc: &Scenario,
) -> CaseResult {
    let names: Vec<String> = trials
        .first()
        .map(|t| t.metrics.iter().map(|m| m.name.clone()).collect())
        .unwrap_or_default();
    let summary = names
        .iter()
        .map(|name| {
            let s = summarize(trials.iter().map(|t| metric(&t.metrics, name)));
            let n = s.stats.n as u32;
            MetricSummary {
                name: name.clone(),
                mean: (n > 0).then_some(s.stats.mean),
                sd: (n > 0).then_some(s.stats.sd_population),
                n,
                missing: s.missing as u32,
            }
        })
        .collect();
    let mut case_metrics = Vec::new();
    let mut case_checks = Vec::new();
    if matches!(sc.reference, ReferencePlan::Sweep { .. }) {
        let bw = bandwidth_3db(sweep);
        case_metrics.push(Metric::new("bandwidth_3db_hz", bw));
        if let Some(limit) = sc.grading.pass.min_bandwidth_hz {
            case_checks.push(Check {
                metric: "bandwidth_3db_hz".into(),
                value: bw,
                op: ">=".into(),
                limit,
                passed: bw.is_some_and(|b| b >= limit),
            });
        }
    }
    let passed = trials.iter().all(|t| t.passed) && case_checks.iter().all(|c| c.passed);
    CaseResult {
        label: case.label.clone(),
        params: case.params.clone(),
        trials,
        summary,
        case_metrics,
        case_checks,
        passed,
    }
}
