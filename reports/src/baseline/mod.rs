//! Regression baselines: a suite's results ([`SuiteResult`]), the figures a baseline records for
//! each scenario and case ([`Baseline`]), and the comparison of a run with them ([`diff`]).
//!
//! A baseline is JSON:
//!
//! ```json
//! {
//!   "tolerance": { "default": { "abs": 1e-9, "rel": 0.0 }, "overshoot_pct": { "abs": 0.01 } },
//!   "scenarios": { "servo-step": { "Kp=2 Ki=0.5": { "overshoot_pct": 6.076 } } }
//! }
//! ```
//!
//! The figures of a case are the mean of each metric over its trials, its case-level metrics
//! (a sweep's `bandwidth_3db_hz`) and the mean over its trials of each protocol check that is
//! not a metric (`unknown_frames_from_dut`, `dut_heartbeat_lapses`, …). A figure moves when it
//! changes by more than `max(abs, rel·|baseline|)`, in the [`Direction`] the metric catalogue
//! gives it.
//!
//! ```
//! use hilbench_reports::baseline::{direction, Direction};
//! assert_eq!(direction("overshoot_pct"), Direction::LargerIsWorse);
//! assert_eq!(direction("bandwidth_3db_hz"), Direction::SmallerIsWorse);
//! ```

use hilbench_core::result::{CaseResult, RunResult};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;

/// What `hilbench suite --json` writes and `hilbench merge` reads and writes: the runs of a
/// suite, or of one shard of it, in scenario-file order. It holds no wall-clock figures, so the
/// same scenarios give the same file byte for byte however they were scheduled.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SuiteResult {
    /// hilbench version that produced the runs.
    pub hilbench_version: String,
    /// `(k, n)`: the runs are shard k of n (scenarios whose sorted index i has i % n == k - 1);
    /// `None` for a whole suite or a merged one.
    pub shard: Option<(u32, u32)>,
    /// `suite --trials N`: every scenario ran N trials (`None`: each its own). `merge` refuses
    /// shards that disagree.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trials: Option<u32>,
    /// The suite's scenario tree: a fingerprint of every scenario file it was given (before
    /// sharding), their paths and texts, so the seeds, trials and everything else they set.
    /// Shards of one suite on one tree share it; `merge` refuses shards that disagree.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tree: Option<String>,
    /// One run per scenario.
    pub runs: Vec<RunResult>,
}

/// [`SuiteResult::tree`] for `files` (path and text each): FNV-1a 64 over them in order, as 16
/// hex digits. Stable across builds and platforms, unlike std's hasher.
pub fn tree_fingerprint<'a>(files: impl IntoIterator<Item = (&'a str, &'a [u8])>) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for (path, text) in files {
        eat(path.as_bytes());
        eat(&[0]);
        eat(&(text.len() as u64).to_le_bytes());
        eat(text);
    }
    format!("{h:016x}")
}

/// How far a figure may move before it counts: `max(abs, rel·|baseline|)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerance {
    /// Absolute tolerance, in the metric's unit (default 0).
    #[serde(default)]
    pub abs: f64,
    /// Relative tolerance, a fraction of the baseline value (default 0).
    #[serde(default)]
    pub rel: f64,
}

impl Tolerance {
    /// Used when the baseline gives none: results are deterministic, so only rounding is
    /// forgiven.
    pub const DEFAULT: Tolerance = Tolerance {
        abs: 1e-9,
        rel: 0.0,
    };

    /// The largest move from `baseline` that does not count.
    pub fn allowed(&self, baseline: f64) -> f64 {
        self.abs.max(self.rel * baseline.abs())
    }
}

/// Figures of one case: metric name → value (`None`: the metric did not exist in any trial).
pub type CaseFigures = BTreeMap<String, Option<f64>>;

/// The recorded state of a suite.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Baseline {
    /// Tolerance per metric name; the key `default` applies to every other metric.
    #[serde(default)]
    pub tolerance: BTreeMap<String, Tolerance>,
    /// Scenario name → case label → figures.
    pub scenarios: BTreeMap<String, BTreeMap<String, CaseFigures>>,
}

impl Baseline {
    /// A baseline recording `runs`, with these tolerances (none given: `default` =
    /// [`Tolerance::DEFAULT`]).
    pub fn from_runs(runs: &[RunResult], tolerance: Option<BTreeMap<String, Tolerance>>) -> Self {
        let tolerance = tolerance
            .unwrap_or_else(|| BTreeMap::from([("default".to_string(), Tolerance::DEFAULT)]));
        let scenarios = runs
            .iter()
            .map(|r| {
                let cases = r
                    .cases
                    .iter()
                    .map(|c| (c.label.clone(), case_figures(c).into_iter().collect()))
                    .collect();
                (r.scenario.clone(), cases)
            })
            .collect();
        Baseline {
            tolerance,
            scenarios,
        }
    }

    /// Whether the baseline records case `label` of `scenario`.
    pub fn records(&self, scenario: &str, label: &str) -> bool {
        self.scenarios
            .get(scenario)
            .is_some_and(|s| s.contains_key(label))
    }

    /// Refuses a tolerance whose key is not `default` and names no metric the baseline records
    /// (a misspelt key would otherwise be ignored, and its metric compared with the default;
    /// not checked while the baseline records nothing),
    /// and a negative or non-finite tolerance. The message lists the recorded names.
    pub fn check(&self) -> Result<(), String> {
        let known: std::collections::BTreeSet<&str> = self
            .scenarios
            .values()
            .flat_map(|cases| cases.values())
            .flat_map(|figures| figures.keys())
            .map(String::as_str)
            .collect();
        for (key, t) in &self.tolerance {
            // An empty baseline (before its first --update-baseline) has nothing to check against.
            if key != "default" && !known.is_empty() && !known.contains(key.as_str()) {
                return Err(format!(
                    "tolerance.{key}{}: no metric the baseline records has this name; allowed \
                     `default` or one of {}",
                    hilbench_core::suggest::did_you_mean(key, known.iter().copied()),
                    known.iter().copied().collect::<Vec<_>>().join(", ")
                ));
            }
            for (what, v) in [("abs", t.abs), ("rel", t.rel)] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(format!(
                        "tolerance.{key}.{what} = {v}: allowed a finite value >= 0"
                    ));
                }
            }
        }
        Ok(())
    }

    /// The tolerance for `metric`: its own, else `default`, else [`Tolerance::DEFAULT`].
    pub fn tolerance_for(&self, metric: &str) -> Tolerance {
        self.tolerance
            .get(metric)
            .or_else(|| self.tolerance.get("default"))
            .copied()
            .unwrap_or(Tolerance::DEFAULT)
    }
}

/// The figures a baseline records for a case, in the run's order: each metric's mean over the
/// trials, then the case-level metrics, then the mean of each check that is not a metric (the
/// protocol counts the engine checks on every trial). `stability` has no value and is left out;
/// a change of stability moves the metrics.
pub fn case_figures(case: &CaseResult) -> Vec<(String, Option<f64>)> {
    let mut out: Vec<(String, Option<f64>)> = Vec::new();
    let mut push = |name: &str, value: Option<f64>| {
        if !out.iter().any(|(n, _)| n == name) {
            out.push((name.to_string(), value));
        }
    };
    for m in &case.summary {
        push(&m.name, m.mean);
    }
    for m in &case.case_metrics {
        push(&m.name, m.value);
    }
    let check_names: Vec<&str> = case
        .trials
        .first()
        .map(|t| t.checks.iter().map(|c| c.metric.as_str()).collect())
        .unwrap_or_default();
    for name in check_names.into_iter().filter(|n| *n != "stability") {
        let values: Vec<f64> = case
            .trials
            .iter()
            .filter_map(|t| t.checks.iter().find(|c| c.metric == name))
            .filter_map(|c| c.value)
            .collect();
        let mean = (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64);
        push(name, mean);
    }
    out
}

/// Which way a metric gets worse.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// Errors, times, overshoot, counts.
    LargerIsWorse,
    /// The bandwidth.
    SmallerIsWorse,
    /// A signed error (`mean_error_deg`, a bias): a larger magnitude is worse.
    LargerMagnitudeIsWorse,
    /// No better or worse (a gain, a phase): any move counts as a change.
    Either,
}

/// The direction of a metric, as the metric catalogue ([`hilbench_core::metric`]) gives it; a
/// metric the catalogue does not know moves either way (any change beyond tolerance counts).
pub fn direction(metric: &str) -> Direction {
    use hilbench_core::metric::Better;
    match hilbench_core::metric::describe(metric).better {
        Better::Smaller => Direction::LargerIsWorse,
        Better::Larger => Direction::SmallerIsWorse,
        Better::SmallerMagnitude => Direction::LargerMagnitudeIsWorse,
        Better::Neither => Direction::Either,
    }
}

/// How a figure differs from the baseline.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ChangeKind {
    /// Moved in its worse direction beyond tolerance: a regression.
    Worse,
    /// Moved in its better direction beyond tolerance.
    Better,
    /// Moved beyond tolerance with no better direction, or appeared or vanished as a value
    /// (`null` ↔ a number): a regression.
    Changed,
    /// In the baseline, not in the run: a regression.
    Missing,
    /// In the run, not in the baseline.
    New,
}

impl ChangeKind {
    /// Worse, changed and missing figures are regressions.
    pub fn is_regression(self) -> bool {
        matches!(
            self,
            ChangeKind::Worse | ChangeKind::Changed | ChangeKind::Missing
        )
    }

    /// `WORSE`, `BETTER`, ….
    pub fn word(self) -> &'static str {
        match self {
            ChangeKind::Worse => "WORSE",
            ChangeKind::Better => "BETTER",
            ChangeKind::Changed => "CHANGED",
            ChangeKind::Missing => "MISSING",
            ChangeKind::New => "NEW",
        }
    }
}

/// One figure (or one whole case, `metric: None`) that differs from the baseline.
#[derive(Clone, Debug, PartialEq)]
pub struct Change {
    /// Scenario name.
    pub scenario: String,
    /// Case label.
    pub case: String,
    /// Metric name; `None` when the whole case is missing or new.
    pub metric: Option<String>,
    /// The baseline's value (`None`: absent, or recorded as `null`).
    pub baseline: Option<f64>,
    /// The run's value (`None`: absent, or `null`).
    pub now: Option<f64>,
    /// The tolerance that applied, `max(abs, rel·|baseline|)`.
    pub allowed: f64,
    /// What kind of difference.
    pub kind: ChangeKind,
}

/// Enough decimals to show a move of `delta`: at least 3, two significant digits of the move.
fn decimals(delta: f64) -> usize {
    if delta == 0.0 || !delta.is_finite() {
        return 3;
    }
    let d = (-delta.abs().log10()).ceil() + 1.0;
    d.clamp(3.0, 15.0) as usize
}

/// A tolerance as written in a baseline: `0.01`, `1e-9`.
fn tolerance_text(x: f64) -> String {
    if x != 0.0 && x.abs() < 1e-3 {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

fn value(v: Option<f64>, dec: usize) -> String {
    v.map_or("null".into(), |v| format!("{v:.dec$}"))
}

impl Change {
    /// The tolerance that applied, as printed: `0.01`, `1e-9`.
    pub fn tolerance(&self) -> String {
        tolerance_text(self.allowed)
    }

    /// The baseline value, the run's value and the move, as printed: `6.076`, `6.400`,
    /// `+0.324`, with enough decimals to show the move; `missing`, `new` or `null` where there
    /// is no number, and an empty move.
    pub fn values(&self) -> (String, String, String) {
        match (self.kind, self.baseline, self.now) {
            (ChangeKind::Missing, b, _) => (value(b, 3), "missing".into(), String::new()),
            (ChangeKind::New, _, n) => ("new".into(), value(n, 3), String::new()),
            (_, Some(b), Some(n)) => {
                let dec = decimals(n - b);
                (
                    format!("{b:.dec$}"),
                    format!("{n:.dec$}"),
                    format!("{:+.dec$}", n - b),
                )
            }
            (_, b, n) => (value(b, 3), value(n, 3), String::new()),
        }
    }
}

impl fmt::Display for Change {
    /// `servo-step / Kp=2 Ki=0.5 / overshoot_pct: 6.076 -> 6.400 (+0.324, tolerance 0.01) WORSE`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} / {}", self.scenario, self.case)?;
        let word = self.kind.word();
        let Some(metric) = &self.metric else {
            return match self.kind {
                ChangeKind::New => write!(f, ": new case {word}"),
                ChangeKind::Changed => write!(
                    f,
                    ": its gains or parameters changed, and with them its label; compared \
                     with the baseline's case (update the baseline if the change is meant) {word}"
                ),
                _ => write!(f, ": case missing from the run {word}"),
            };
        };
        write!(f, " / {metric}: ")?;
        let (b, n, delta) = self.values();
        match self.kind {
            ChangeKind::Missing => write!(f, "{b} -> missing {word}"),
            ChangeKind::New => write!(f, "new, {n} {word}"),
            _ if delta.is_empty() => write!(f, "{b} -> {n} {word}"),
            _ => write!(
                f,
                "{b} -> {n} ({delta}, tolerance {}) {word}",
                self.tolerance()
            ),
        }
    }
}

/// How `now` differs from `base` for `metric`, if beyond `allowed`.
fn classify(metric: &str, base: Option<f64>, now: Option<f64>, allowed: f64) -> Option<ChangeKind> {
    let (b, n) = match (base, now) {
        (None, None) => return None,
        (Some(b), Some(n)) => (b, n),
        _ => return Some(ChangeKind::Changed),
    };
    let (worse_by, better_by) = match direction(metric) {
        Direction::LargerIsWorse => (n - b, b - n),
        Direction::SmallerIsWorse => (b - n, n - b),
        Direction::LargerMagnitudeIsWorse => (n.abs() - b.abs(), b.abs() - n.abs()),
        Direction::Either => {
            // A NaN on either side counts as a change.
            let within = (n - b).abs() <= allowed;
            return (!within).then_some(ChangeKind::Changed);
        }
    };
    if worse_by > allowed {
        Some(ChangeKind::Worse)
    } else if better_by > allowed {
        Some(ChangeKind::Better)
    } else if (n - b).abs() <= allowed {
        None
    } else {
        // A signed metric that crossed zero without its magnitude moving beyond tolerance,
        // or a NaN.
        Some(ChangeKind::Changed)
    }
}

/// Every difference between `runs` and `baseline`, in the runs' order (scenario, case, then
/// metric), each case's missing figures after its present ones. Scenarios of the baseline that
/// are not among `runs` are not compared (a shard or a chosen set of files runs a subset); see
/// [`not_run`].
pub fn diff(baseline: &Baseline, runs: &[RunResult]) -> Vec<Change> {
    let mut out = Vec::new();
    for run in runs {
        let recorded = baseline.scenarios.get(&run.scenario);
        // One case of the run not in the baseline and one of the baseline not in the run: the
        // same case with a changed gain or parameter (its label is made of them). It is compared
        // with the baseline's, so the regression names the metrics that moved.
        let unmatched_base: Vec<&String> = recorded.map_or(Vec::new(), |rec| {
            rec.keys()
                .filter(|l| !run.cases.iter().any(|c| &c.label == *l))
                .collect()
        });
        let unmatched_run: Vec<usize> = (0..run.cases.len())
            .filter(|&i| recorded.is_some_and(|rec| !rec.contains_key(&run.cases[i].label)))
            .collect();
        let relabelled = match (unmatched_base.as_slice(), unmatched_run.as_slice()) {
            ([old], [i]) => Some((*old, *i)),
            _ => None,
        };
        for (i, case) in run.cases.iter().enumerate() {
            let renamed = relabelled.filter(|(_, k)| *k == i).map(|(old, _)| old);
            let label = match renamed {
                Some(old) => format!("{old} → {}", case.label),
                None => case.label.clone(),
            };
            let change = |metric: Option<&str>, b, n, allowed, kind| Change {
                scenario: run.scenario.clone(),
                case: label.clone(),
                metric: metric.map(str::to_string),
                baseline: b,
                now: n,
                allowed,
                kind,
            };
            let Some(base) = recorded.and_then(|s| s.get(renamed.unwrap_or(&case.label))) else {
                out.push(change(None, None, None, 0.0, ChangeKind::New));
                continue;
            };
            if renamed.is_some() {
                out.push(change(None, None, None, 0.0, ChangeKind::Changed));
            }
            let figures = case_figures(case);
            for (name, now) in &figures {
                let allowed_for =
                    |b: Option<f64>| baseline.tolerance_for(name).allowed(b.unwrap_or(0.0));
                match base.get(name) {
                    None => out.push(change(Some(name), None, *now, 0.0, ChangeKind::New)),
                    Some(b) => {
                        let allowed = allowed_for(*b);
                        if let Some(kind) = classify(name, *b, *now, allowed) {
                            out.push(change(Some(name), *b, *now, allowed, kind));
                        }
                    }
                }
            }
            for (name, b) in base {
                if !figures.iter().any(|(n, _)| n == name) {
                    out.push(change(Some(name), *b, None, 0.0, ChangeKind::Missing));
                }
            }
        }
        // The baseline's cases the run lacks, except one compared under its new label.
        for label in unmatched_base {
            if relabelled.is_none_or(|(old, _)| old != label) {
                out.push(Change {
                    scenario: run.scenario.clone(),
                    case: label.clone(),
                    metric: None,
                    baseline: None,
                    now: None,
                    allowed: 0.0,
                    kind: ChangeKind::Missing,
                });
            }
        }
    }
    out
}

/// Scenarios the baseline records that are not among `runs`, in name order.
pub fn not_run<'a>(baseline: &'a Baseline, runs: &[RunResult]) -> Vec<&'a str> {
    baseline
        .scenarios
        .keys()
        .filter(|name| !runs.iter().any(|r| &r.scenario == *name))
        .map(String::as_str)
        .collect()
}

/// The one verdict of a suite, which the exit code, the terminal, JUnit, HTML and Markdown all
/// state ([`suite_verdict`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SuiteVerdict {
    /// No baseline, and every scenario passed.
    Pass,
    /// No baseline, and this many scenarios have a failing case.
    Fail {
        /// Scenarios with a failing case.
        failed: usize,
    },
    /// Against a baseline: no figure regressed, and every failing case is one the baseline
    /// records (a known failure).
    NoRegression {
        /// Failing cases the baseline records.
        known: usize,
    },
    /// Against a baseline: this many figures regressed.
    Regression {
        /// Worse, changed or missing figures.
        regressions: usize,
    },
    /// Against a baseline: no figure regressed, but these failing cases (`scenario / case`) are
    /// not in it, so there is no known state to match.
    Unrecorded {
        /// The cases.
        cases: Vec<String>,
    },
}

impl SuiteVerdict {
    /// The suite passes: exit 0.
    pub fn passed(&self) -> bool {
        matches!(self, SuiteVerdict::Pass | SuiteVerdict::NoRegression { .. })
    }

    /// The verdict in a few words: `PASS`, `FAIL`, `no regression (22 known failures)`, ….
    pub fn headline(&self) -> String {
        match self {
            SuiteVerdict::Pass => "PASS".into(),
            SuiteVerdict::Fail { .. } => "FAIL".into(),
            SuiteVerdict::NoRegression { known: 0 } => "no regression".into(),
            SuiteVerdict::NoRegression { known: 1 } => "no regression (1 known failure)".into(),
            SuiteVerdict::NoRegression { known } => {
                format!("no regression ({known} known failures)")
            }
            SuiteVerdict::Regression { regressions } => format!("REGRESSION ({regressions})"),
            SuiteVerdict::Unrecorded { cases } => {
                format!("FAIL ({} failing case(s) not in the baseline)", cases.len())
            }
        }
    }
}

/// Failing cases that a baseline records with no regression in them, as (scenario, case):
/// known failures. `changes` is [`diff`] of the same runs against `baseline`.
pub fn known_failures(
    baseline: &Baseline,
    runs: &[RunResult],
    changes: &[Change],
) -> std::collections::BTreeSet<(String, String)> {
    runs.iter()
        .flat_map(|r| {
            r.cases
                .iter()
                .filter(|c| !c.passed)
                .filter(|c| baseline.records(&r.scenario, &c.label))
                .filter(|c| {
                    !changes.iter().any(|ch| {
                        ch.kind.is_regression() && ch.scenario == r.scenario && ch.case == c.label
                    })
                })
                .map(|c| (r.scenario.clone(), c.label.clone()))
        })
        .collect()
}

/// The suite's verdict: without a baseline, pass when every scenario passed; with one (and
/// its [`diff`]), pass when no figure regressed and every failing case is recorded in it.
pub fn suite_verdict(runs: &[RunResult], baseline: Option<(&Baseline, &[Change])>) -> SuiteVerdict {
    let Some((b, changes)) = baseline else {
        let failed = runs.iter().filter(|r| !r.passed).count();
        return if failed == 0 {
            SuiteVerdict::Pass
        } else {
            SuiteVerdict::Fail { failed }
        };
    };
    let regressions = changes.iter().filter(|c| c.kind.is_regression()).count();
    if regressions > 0 {
        return SuiteVerdict::Regression { regressions };
    }
    let unrecorded: Vec<String> = runs
        .iter()
        .flat_map(|r| {
            r.cases
                .iter()
                .filter(|c| !c.passed)
                .filter(|c| !b.records(&r.scenario, &c.label))
                .map(|c| format!("{} / {}", r.scenario, c.label))
        })
        .collect();
    if !unrecorded.is_empty() {
        return SuiteVerdict::Unrecorded { cases: unrecorded };
    }
    SuiteVerdict::NoRegression {
        known: known_failures(b, runs, changes).len(),
    }
}

#[cfg(test)]
pub(crate) mod tests;
