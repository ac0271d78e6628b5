//! One case's result from its trials: the metric summaries, and each channel's case-level
//! metrics and checks.

use super::CaseSpec;
use crate::graders::{CaseData, GradedChannel};
use crate::metrics::stats::summarize;
use hilbench_core::result::{metric, CaseResult, MetricSummary, TrialResult};

/// The case's result: `trials` in trial order, and per trial that ran, what each of
/// `channels` kept of it (`case_data[t][c]`).
pub(super) fn case_result(
    case: &CaseSpec,
    trials: Vec<TrialResult>,
    channels: &[GradedChannel],
    case_data: &[Vec<CaseData>],
    sweep: bool,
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
    for (c, ch) in channels.iter().enumerate() {
        let data: Vec<&CaseData> = case_data.iter().filter_map(|t| t.get(c)).collect();
        let (m, checks) = ch.grade_case(&data, sweep);
        case_metrics.extend(m);
        case_checks.extend(checks);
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
