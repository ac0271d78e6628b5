//! One trial run and graded: its channels (the primary grade among them), the bus, event and
//! heartbeat checks, and the result recorded.

use super::setup::{record_error, trial_plan};
use super::{Inputs, RunError};
use crate::binding::Bindings;
use crate::graders::{CaseData, GradedChannel, TrialPlan};
use crate::trace::Trace;
use crate::trial::{run_trial, TrialConfig};
use hilbench_core::record::{RecordError, RecordSink};
use hilbench_core::result::{Check, EndReason, EventRecord, Stability, TrialResult};
use hilbench_core::{Controller, Plant, SimTime};
use std::sync::atomic::AtomicBool;

/// What one trial gives its case.
pub(super) struct Outcome {
    /// The graded trial.
    pub result: TrialResult,
    /// Per graded channel, what it keeps for its case-level grade; `None` for a trial that
    /// could not start.
    pub case_data: Option<Vec<CaseData>>,
    /// The trace, when the run keeps them.
    pub trace: Option<Trace>,
}

/// Trial `k` of case `ci` on a freshly built plant and controller, graded on the case's
/// channels (`channels`, the primary grade first, with the case's parameters in place), its
/// result recorded in `rec`.
#[allow(clippy::too_many_arguments)] // one trial's distinct inputs
pub(super) fn trial<R: RecordSink + ?Sized>(
    inputs: &Inputs<'_>,
    bindings: &Bindings,
    channels: &[GradedChannel],
    ci: usize,
    k: u32,
    plant: &mut dyn Plant,
    dut: &mut dyn Controller,
    rec: &mut R,
    stop: &AtomicBool,
) -> Result<Outcome, RunError> {
    let sc = inputs.sc;
    let case = &inputs.cases[ci];
    let seed = hilbench_core::rng::trial_seed(sc.seed, k);
    let (reference, kind, duration) = trial_plan(sc, k);
    let cfg = TrialConfig::from_scenario(
        sc,
        duration,
        seed,
        inputs.faults.clone(),
        inputs.pacing.clone(),
    );
    let out = run_trial(
        plant, dut, inputs.dbc, bindings, &reference, &cfg, rec, stop,
    )
    .map_err(|source| RunError::Trial {
        file: sc.file.clone(),
        case: case.label.clone(),
        trial: k,
        source: Box::new(source),
    })?;
    let plan = TrialPlan { reference, kind };
    let mut metrics = Vec::new();
    let mut checks = Vec::new();
    let mut stability = Stability::NotAssessed;
    let mut case_data = Vec::with_capacity(channels.len());
    for ch in channels {
        let g = ch.grade_trial(&out.trace, &plan);
        metrics.extend(g.metrics);
        checks.extend(g.checks);
        if let Some(s) = g.stability {
            stability = s;
        }
        case_data.push(g.case_data);
    }
    // What the controller put on the bus that the rig could not use: a real drive rejects such
    // frames, so a controller that sends them fails the trial, naming them.
    for (name, n) in [
        ("unknown_frames_from_dut", out.bus.unknown_frames),
        ("bad_frames_from_dut", out.bus.bad_frames),
        ("out_of_range_commands", out.bus.out_of_range_commands),
    ] {
        checks.push(at_most_zero(name.into(), n));
    }
    for kind in &sc.grading.pass.forbid_events {
        let n = out
            .events
            .iter()
            .filter(|e| e.kind == kind.as_str())
            .count();
        checks.push(at_most_zero(
            format!("{}.{kind}", hilbench_core::metric::EVENT_COUNTS),
            n as u64,
        ));
    }
    if out.heartbeat_monitored {
        checks.push(at_most_zero(
            "dut_heartbeat_lapses".into(),
            out.heartbeat_lapses,
        ));
    }
    let finished = out.end == EndReason::Finished;
    let result = TrialResult {
        trial: k,
        seed,
        passed: finished && checks.iter().all(|c| c.passed),
        metrics,
        stability,
        checks,
        end: out.end,
        bus: out.bus,
        dut_wakeups: out.dut_wakeups,
        events: out
            .events
            .iter()
            .map(|e| EventRecord {
                t_s: e.t.as_secs_f64(),
                kind: e.kind.into(),
                detail: e.detail.clone(),
            })
            .collect(),
        realtime: out.realtime,
    };
    record(inputs, ci, &result, duration, rec)?;
    Ok(Outcome {
        result,
        case_data: Some(case_data),
        trace: inputs.keep_traces.then_some(out.trace),
    })
}

/// Trial `k` of case `ci` whose controller could not be built, once the run's set-up is known
/// to be sound: it fails on its own, and the run goes on, so the trials before and after it are
/// kept and reported (issue 14).
pub(super) fn could_not_start<R: RecordSink + ?Sized>(
    inputs: &Inputs<'_>,
    ci: usize,
    k: u32,
    message: &str,
    rec: &mut R,
) -> Result<Outcome, RunError> {
    let result = TrialResult {
        trial: k,
        seed: hilbench_core::rng::trial_seed(inputs.sc.seed, k),
        passed: false,
        metrics: Vec::new(),
        stability: Stability::NotAssessed,
        checks: Vec::new(),
        end: EndReason::ControllerFailed {
            message: format!("the trial could not start: {message}"),
        },
        bus: Default::default(),
        dut_wakeups: 0,
        events: Vec::new(),
        realtime: None,
    };
    record(inputs, ci, &result, SimTime::ZERO, rec)?;
    Ok(Outcome {
        result,
        case_data: None,
        trace: None,
    })
}

fn record<R: RecordSink + ?Sized>(
    inputs: &Inputs<'_>,
    ci: usize,
    t: &TrialResult,
    at: SimTime,
    rec: &mut R,
) -> Result<(), RunError> {
    let label = &inputs.cases[ci].label;
    let json = serde_json::to_string(t).map_err(|e| {
        record_error(
            inputs.sc,
            label,
            t.trial,
            RecordError::Format(e.to_string()),
        )
    })?;
    rec.trial_result(at, &json)
        .map_err(|e| record_error(inputs.sc, label, t.trial, e))
}

fn at_most_zero(metric: String, n: u64) -> Check {
    Check {
        metric,
        value: Some(n as f64),
        op: "<=".into(),
        limit: 0.0,
        passed: n == 0,
    }
}
