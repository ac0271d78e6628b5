//! The memory a run needs for what grows with trial length, estimated before it starts and held
//! to one stated budget, [`MEMORY_BUDGET_BYTES`].
//!
//! Everything else a run holds is either bounded (bus queues, the controller's inbox) or
//! streamed (recordings). What grows with a trial's length is its trace (one row per trace
//! period, a column per probe, harness signal and report), its latency samples (per controller
//! wake-up) and, kept across a case's trials, each graded channel's measured column; with
//! `keep_traces` (`run --trace`, `--html`) every trial's trace is kept to the end of the run. A
//! scenario whose estimate exceeds the budget is refused before anything runs, naming the fields
//! that set it: `validate` and `run` say the same.
//!
//! ```
//! use hilbench_engine::budget::{estimate, Shape, MEMORY_BUDGET_BYTES};
//! // 15 s at a 5 ms trace and loop period, 10 columns, 12 cases of 10 trials: under a megabyte
//! // a trial.
//! let shape = Shape {
//!     trial_durations_s: vec![15.0; 10],
//!     trace_period_s: 0.005,
//!     loop_period_s: 0.005,
//!     columns: 10,
//!     channels: 0,
//!     cases: 12,
//! };
//! let e = estimate(&shape, false);
//! assert!(e.bytes < 1e6 && e.bytes < MEMORY_BUDGET_BYTES as f64);
//! ```

use crate::binding::REPORT_PREFIX;
use crate::run::trials_per_case;
use hilbench_core::dbc::Dbc;
use hilbench_core::scenario::{ReferencePlan, Scenario};

/// The memory a run may plan to use for its traces and latency samples: 2 GiB, a twelfth of the
/// project's 24 GiB machines, so that `suite -j 2` with a run at the limit on each job leaves
/// room for everything else.
pub const MEMORY_BUDGET_BYTES: u64 = 2 << 30;

/// Controller frames counted per wake-up when sizing the latency samples: a command and a
/// heartbeat or report (the engine's own assumption when it used to pre-allocate them).
const FRAMES_PER_WAKEUP: f64 = 2.0;

/// Latency samples per controller frame: its command latency and its command-to-motion latency
/// (each wake-up's lateness in real time is one more sample per wake-up).
const LATENCY_SAMPLES_PER_FRAME: f64 = 2.0;

/// What sizes a run's memory.
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    /// Each trial's length in a case, s (a sweep's trials differ).
    pub trial_durations_s: Vec<f64>,
    /// `trace_period_s`.
    pub trace_period_s: f64,
    /// `loop_period.period_s`.
    pub loop_period_s: f64,
    /// Trace columns: time, reference, the plant's probes, harness signals, reports, bus load.
    pub columns: usize,
    /// Graded channels (each keeps its measured column for every trial of a case).
    pub channels: usize,
    /// Cases (gain sets).
    pub cases: usize,
}

impl Shape {
    /// The shape of `sc` for a plant with `n_probes` probes and a controller with up to
    /// `n_reports` report signals, over `cases` cases.
    pub fn of(sc: &Scenario, n_probes: usize, n_reports: usize, cases: usize) -> Shape {
        let trials = trials_per_case(sc);
        let trial_durations_s = match &sc.reference {
            ReferencePlan::Single(_) => vec![sc.duration.as_secs_f64(); trials as usize],
            // In f64, not SimTime: a 0.001 Hz point of many cycles saturates SimTime.
            ReferencePlan::Sweep {
                frequencies_hz,
                settle_cycles,
                measure_cycles,
                t0_s,
                ..
            } => frequencies_hz
                .iter()
                .map(|f| t0_s + f64::from(settle_cycles + measure_cycles) / f)
                .collect(),
        };
        Shape {
            trial_durations_s,
            trace_period_s: sc.trace_period.as_secs_f64(),
            loop_period_s: sc.loop_period.as_secs_f64(),
            columns: 3 + n_probes + sc.harness_signals.len() + n_reports,
            channels: sc.grading.channels.len(),
            cases,
        }
    }
}

/// The report columns a controller on `dbc` can fill at most: the distinct `report_*` signals
/// of the messages it sends.
pub fn report_columns(dbc: &Dbc) -> usize {
    let mut names: Vec<&str> = dbc
        .messages()
        .iter()
        .filter(|m| m.sender.eq_ignore_ascii_case("DUT"))
        .flat_map(|m| &m.signals)
        .map(|s| s.name.as_str())
        .filter(|n| n.starts_with(REPORT_PREFIX))
        .collect();
    names.sort_unstable();
    names.dedup();
    names.len()
}

/// The estimate and what it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct MemoryEstimate {
    /// Bytes, at the run's peak.
    pub bytes: f64,
    /// The longest trial, s.
    pub longest_trial_s: f64,
    /// Its trace rows.
    pub rows: f64,
    /// Trace columns.
    pub columns: usize,
    /// Its controller wake-ups.
    pub wakeups: f64,
    /// Trial traces kept to the end of the run (0 without `keep_traces`).
    pub traces_kept: usize,
}

/// The peak memory of a run of `shape`: the longest trial's trace and latency samples, the
/// channels' measured columns of a case, and with `keep_traces` every trial's trace.
pub fn estimate(shape: &Shape, keep_traces: bool) -> MemoryEstimate {
    let rows = |d: f64| d / shape.trace_period_s + 2.0;
    let longest_trial_s = shape.trial_durations_s.iter().copied().fold(0.0, f64::max);
    let wakeups = longest_trial_s / shape.loop_period_s + 1.0;
    let columns = shape.columns as f64;
    let case_rows: f64 = shape.trial_durations_s.iter().map(|d| rows(*d)).sum();
    let trial = rows(longest_trial_s) * columns * 8.0
        + wakeups * FRAMES_PER_WAKEUP * LATENCY_SAMPLES_PER_FRAME * 8.0
        + wakeups * 8.0;
    let channels = shape.channels as f64 * case_rows * 8.0;
    let traces_kept = if keep_traces {
        shape.cases * shape.trial_durations_s.len()
    } else {
        0
    };
    let kept = if keep_traces {
        shape.cases as f64 * case_rows * columns * 8.0
    } else {
        0.0
    };
    MemoryEstimate {
        bytes: trial + channels + kept,
        longest_trial_s,
        rows: rows(longest_trial_s),
        columns: shape.columns,
        wakeups,
        traces_kept,
    }
}

/// A run over [`MEMORY_BUDGET_BYTES`].
#[derive(Debug, thiserror::Error)]
#[error(
    "{file}: the run would need about {} for its traces and latency samples, over the {} \
     memory budget: the longest trial is {longest_s} s ({length_fields}) at trace_period_s = \
     {trace_period_s} ({rows:.0} samples × {columns} columns) and loop_period.period_s = \
     {loop_period_s} ({wakeups:.0} controller wake-ups){kept}; shorten the trial or lengthen \
     the periods",
    gib(*bytes),
    gib(*limit as f64)
)]
pub struct OverBudget {
    /// Scenario file.
    pub file: String,
    /// The estimate, bytes.
    pub bytes: f64,
    /// The budget, bytes.
    pub limit: u64,
    /// The longest trial, s.
    pub longest_s: f64,
    /// The fields that set a trial's length.
    pub length_fields: String,
    /// `trace_period_s`.
    pub trace_period_s: f64,
    /// Trace rows of the longest trial.
    pub rows: f64,
    /// Trace columns.
    pub columns: usize,
    /// `loop_period.period_s`.
    pub loop_period_s: f64,
    /// Controller wake-ups of the longest trial.
    pub wakeups: f64,
    /// `, with N traces kept (--trace, --html)` or empty.
    pub kept: String,
}

/// `2.00 GiB`.
fn gib(bytes: f64) -> String {
    if bytes >= f64::from(1u32 << 30) {
        format!("{:.2} GiB", bytes / f64::from(1u32 << 30))
    } else {
        format!("{:.1} MiB", bytes / f64::from(1u32 << 20))
    }
}

/// The estimate of a run of `sc` (see [`Shape::of`]), or the error naming the fields when it
/// exceeds [`MEMORY_BUDGET_BYTES`].
pub fn check(
    sc: &Scenario,
    n_probes: usize,
    n_reports: usize,
    cases: usize,
    keep_traces: bool,
) -> Result<MemoryEstimate, Box<OverBudget>> {
    let shape = Shape::of(sc, n_probes, n_reports, cases);
    let e = estimate(&shape, keep_traces);
    // Positively: a NaN estimate fails too.
    if e.bytes <= MEMORY_BUDGET_BYTES as f64 {
        return Ok(e);
    }
    let length_fields = match &sc.reference {
        ReferencePlan::Single(_) => format!("duration_s = {}", sc.duration.as_secs_f64()),
        ReferencePlan::Sweep { .. } => "reference.t0_s + (reference.settle_cycles + \
             reference.measure_cycles) / the lowest of reference.frequencies_hz"
            .into(),
    };
    Err(Box::new(OverBudget {
        file: sc.file.clone(),
        bytes: e.bytes,
        limit: MEMORY_BUDGET_BYTES,
        longest_s: e.longest_trial_s,
        length_fields,
        trace_period_s: shape.trace_period_s,
        rows: e.rows,
        columns: e.columns,
        loop_period_s: shape.loop_period_s,
        wakeups: e.wakeups,
        kept: if keep_traces {
            format!(
                ", with {} trial traces kept to the end (--trace, --html)",
                e.traces_kept
            )
        } else {
            String::new()
        },
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape(d: f64, trace: f64, period: f64) -> Shape {
        Shape {
            trial_durations_s: vec![d; 10],
            trace_period_s: trace,
            loop_period_s: period,
            columns: 10,
            channels: 1,
            cases: 12,
        }
    }

    #[test]
    fn a_day_at_ten_microseconds_is_over_budget() {
        let e = estimate(&shape(86_400.0, 1e-5, 0.005), false);
        // 8.64e9 rows × 10 columns × 8 bytes.
        assert!(e.bytes > 6.9e11, "{e:?}");
        let e = estimate(&shape(86_400.0, 0.005, 1e-5), false);
        // 8.64e9 wake-ups × 5 samples × 8 bytes.
        assert!(e.bytes > 3.4e11, "{e:?}");
    }

    #[test]
    fn kept_traces_count_every_trial() {
        let s = shape(15.0, 0.005, 0.005);
        let (lean, kept) = (estimate(&s, false), estimate(&s, true));
        // 120 traces of 3002 rows × 10 columns × 8 bytes kept.
        let traces = 120.0 * 3002.0 * 10.0 * 8.0;
        assert!(
            (kept.bytes - lean.bytes - traces).abs() < 1.0,
            "{lean:?} {kept:?}"
        );
        assert_eq!(kept.traces_kept, 120);
    }
}
