//! Running a whole scenario: every case (gain set) × every trial, graded and summarised.
//!
//! The composition root (the CLI, or a test) supplies a factory that builds a fresh plant and
//! controller for a case and a trial seed; this module never names a concrete plant. Trial `k`
//! of every case uses the same seed, so gain sets are compared on the same noise realisations
//! (common random numbers), and a scenario plus its seed reproduces every figure bit for bit.

use crate::binding::{bind_with, BindError, Bindings, NODE_NAMES};
use crate::bus::{resolve, ResolvedFault};
use crate::channels::{resolve as resolve_channels, ResolvedChannel};
use crate::grade::{checks, grade, threshold_metrics, TrialKind};
use crate::metrics::sine::bandwidth_3db;
use crate::metrics::stats::summarize;
use crate::trace::Trace;
use crate::trial::{run_trial, Pacing, TrialConfig, TrialError};
use hilbench_core::dbc::{dbc_raw_id, Dbc};
use hilbench_core::plant::signal_index;
use hilbench_core::record::{RecordError, RecordSink};
use hilbench_core::reference::Reference;
use hilbench_core::result::{
    metric, CaseResult, Check, EndReason, EventRecord, Metric, MetricSummary, RunResult,
    TrialResult,
};
use hilbench_core::rng::trial_seed;
use hilbench_core::scenario::{GradedSignal, ReferencePlan, Scenario};
use hilbench_core::{Controller, Plant, SimTime};
use std::sync::atomic::{AtomicBool, Ordering};

/// A case of a run: a label and the parameters that distinguish it.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseSpec {
    /// e.g. `Kp=2 Ki=0.5`.
    pub label: String,
    /// e.g. `kp = 2`, `ki = 0.5`.
    pub params: Vec<Metric>,
}

/// A freshly built plant and controller for one trial.
pub type Rig = (Box<dyn Plant>, Box<dyn Controller>);

/// Builds the plant and controller of case `case` for a trial seeded `seed`.
pub type Factory<'a> = dyn FnMut(usize, u64) -> Result<Rig, String> + 'a;

/// A run's result and, when asked for, its traces.
#[derive(Clone, Debug)]
pub struct RunOutput {
    /// The graded result.
    pub result: RunResult,
    /// `(case, trial, trace)` when traces were kept.
    pub traces: Vec<(usize, u32, Trace)>,
    /// The plant's probe names (the trace columns after `t_s` and `reference`).
    pub probe_names: Vec<&'static str>,
}

/// Why a run could not be carried out (bad set-up, not a graded failure).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The factory failed.
    #[error("{0}")]
    Build(String),
    /// The DBC does not fit the plant.
    #[error("{file}: bus description: {source}")]
    Bind {
        /// Scenario file.
        file: String,
        /// Cause (boxed: it carries the accepted names).
        #[source]
        source: Box<BindError>,
    },
    /// A trial hit a harness fault.
    #[error("{file}: case {case}, trial {trial}: {source}")]
    Trial {
        /// Scenario file.
        file: String,
        /// Case label.
        case: String,
        /// Trial.
        trial: u32,
        /// Cause (boxed: it carries an encode error).
        #[source]
        source: Box<TrialError>,
    },
    /// The scenario asks for something this run cannot grade.
    #[error("{file}: {message}")]
    Unsupported {
        /// Scenario file.
        file: String,
        /// What.
        message: String,
    },
    /// The run would need more memory than [`crate::budget::MEMORY_BUDGET_BYTES`].
    #[error(transparent)]
    OverBudget(#[from] Box<crate::budget::OverBudget>),
}

/// The DBC bound to `plant`'s, the harness's and the reference's signals, and the scenario's
/// grading channels resolved against them: done once per run (every plant the factory builds
/// has the same static signal tables), and by [`preflight`].
fn bind_plant(
    sc: &Scenario,
    dbc: &Dbc,
    plant: &dyn Plant,
) -> Result<(Bindings, Vec<ResolvedChannel>), RunError> {
    let names: Vec<&str> = sc.harness_signals.iter().map(|(n, _)| n.as_str()).collect();
    let b = bind_with(
        dbc,
        plant.inputs(),
        plant.outputs(),
        &sc.reference_signal,
        &names,
    )
    .map_err(|e| RunError::Bind {
        file: sc.file.clone(),
        source: Box::new(e),
    })?;
    let channels = resolve_channels(
        &sc.grading.channels,
        plant.probes(),
        &sc.reference_signal,
        &sc.harness_signals,
        &b,
    )
    .map_err(|message| RunError::Unsupported {
        file: sc.file.clone(),
        message,
    })?;
    Ok((b, channels))
}

/// The probe indices of `plant`'s ground truth and of the signal the scenario grades.
fn graded_indices(sc: &Scenario, plant: &dyn Plant) -> Result<(usize, usize), RunError> {
    let (truth_name, measured_name) = plant.graded_probes();
    let probe = |name: &str| {
        signal_index(plant.probes(), name).ok_or_else(|| {
            RunError::Build(format!("plant `{}` has no probe `{name}`", plant.name()))
        })
    };
    let truth = probe(truth_name)?;
    let graded = match sc.grading.signal {
        GradedSignal::Truth => truth,
        GradedSignal::Measured => probe(measured_name)?,
    };
    Ok((truth, graded))
}

/// Everything [`run_scenario`] checks before its first step, without stepping, for `plant` (one
/// the scenario's factory built): the faults resolve, the DBC binds the plant's, the
/// harness's and the reference's signals, every grading channel resolves, and every reference
/// the harness sends stays encodable over the whole run. `validate` runs it, so it accepts
/// only what `run` then starts.
pub fn preflight(sc: &Scenario, dbc: &Dbc, plant: &dyn Plant) -> Result<(), RunError> {
    resolve_faults(sc, dbc)?;
    bind_plant(sc, dbc, plant)?;
    graded_indices(sc, plant)?;
    // The references: each sampled every millisecond over the run (at most a million
    // samples) and at its end, through its DBC signal's encoder.
    let duration = sc.duration.as_secs_f64();
    let n = ((duration / 1e-3).ceil() as usize).clamp(1, 1_000_000);
    let mut refs: Vec<(&str, String, Vec<f64>)> = Vec::new();
    match &sc.reference {
        ReferencePlan::Single(r) => refs.push((
            &sc.reference_signal,
            "reference".into(),
            sample(r, duration, n),
        )),
        ReferencePlan::Sweep {
            offset, amplitude, ..
        } => refs.push((
            &sc.reference_signal,
            "reference".into(),
            vec![offset - amplitude.abs(), offset + amplitude.abs()],
        )),
    }
    for (name, r) in &sc.harness_signals {
        refs.push((name, format!("references.{name}"), sample(r, duration, n)));
    }
    for (name, field, values) in refs {
        let Some(sig) = dbc
            .messages()
            .iter()
            .flat_map(|m| m.signals.iter())
            .find(|s| s.name == name)
        else {
            continue;
        };
        for (k, v) in values.iter().enumerate() {
            if let Err(e) = sig.encode_raw(*v) {
                let t = (k as f64 * duration / n as f64).min(duration);
                return Err(RunError::Unsupported {
                    file: sc.file.clone(),
                    message: format!(
                        "{field}: {v} at about t = {t:.3} s cannot be sent as DBC signal `{name}`: {e}"
                    ),
                });
            }
        }
    }
    Ok(())
}

/// `r` at `n + 1` evenly spaced times from 0 to `duration` s (a trace: at its own points too).
fn sample(r: &Reference, duration: f64, n: usize) -> Vec<f64> {
    let mut v: Vec<f64> = (0..=n)
        .map(|k| r.value(duration * k as f64 / n as f64))
        .collect();
    if let Reference::Trace { t_s, value } = r {
        v.extend(
            t_s.iter()
                .zip(value)
                .filter(|(t, _)| **t <= duration)
                .map(|(_, x)| *x),
        );
    }
    v
}

/// Resolves the scenario's faults: node names to bus nodes, and every frame fault's id to a
/// message of the DBC (a fault on an id nothing sends would silently never fire).
fn resolve_faults(sc: &Scenario, dbc: &Dbc) -> Result<Vec<ResolvedFault>, RunError> {
    let unsupported = |i: usize, message: String| RunError::Unsupported {
        file: sc.file.clone(),
        message: format!("bus.faults[{i}]: {message}"),
    };
    sc.faults
        .iter()
        .enumerate()
        .map(|(i, spec)| {
            let f = resolve(spec, |name| NODE_NAMES.iter().position(|n| *n == name))
                .map_err(|m| unsupported(i, m))?;
            let id = match &f {
                ResolvedFault::Drop { id, .. }
                | ResolvedFault::Corrupt { id, .. }
                | ResolvedFault::Duplicate { id, .. }
                | ResolvedFault::Delay { id, .. } => Some(*id),
                ResolvedFault::BusOff { .. } => None,
            };
            if let Some(id) = id {
                if dbc.message_index_by_id(id).is_none() {
                    return Err(unsupported(
                        i,
                        format!("id {:#x} is not a message of the DBC", dbc_raw_id(id)),
                    ));
                }
            }
            Ok(f)
        })
        .collect()
}

fn record_error(sc: &Scenario, case: &str, trial: u32, e: RecordError) -> RunError {
    RunError::Trial {
        file: sc.file.clone(),
        case: case.into(),
        trial,
        source: Box::new(TrialError::Record(e)),
    }
}

/// One trial's reference and grading kind.
fn trial_plan(sc: &Scenario, trial: u32) -> (Reference, TrialKind, hilbench_core::SimTime) {
    match &sc.reference {
        ReferencePlan::Single(r) => {
            let kind = if matches!(r, Reference::Step { .. }) {
                TrialKind::Step
            } else {
                TrialKind::Tracking
            };
            (r.clone(), kind, sc.duration)
        }
        ReferencePlan::Sweep {
            offset,
            amplitude,
            frequencies_hz,
            settle_cycles,
            measure_cycles,
            t0_s,
        } => {
            let f = frequencies_hz[trial as usize];
            let r = Reference::Sine {
                offset: *offset,
                amplitude: *amplitude,
                freq_hz: f,
                t0_s: *t0_s,
                phase_deg: 0.0,
                cycles: None,
            };
            let kind = TrialKind::SweepPoint {
                freq_hz: f,
                measure_from_s: t0_s + f64::from(*settle_cycles) / f,
            };
            (
                r,
                kind,
                Scenario::sweep_duration(*t0_s, *settle_cycles, *measure_cycles, f),
            )
        }
    }
}

/// Trials per case: the scenario's count, or one per frequency for a sweep.
pub fn trials_per_case(sc: &Scenario) -> u32 {
    match &sc.reference {
        ReferencePlan::Single(_) => sc.trials,
        ReferencePlan::Sweep { frequencies_hz, .. } => frequencies_hz.len() as u32,
    }
}

fn check_thresholds(sc: &Scenario) -> Result<(), RunError> {
    let step = matches!(sc.reference, ReferencePlan::Single(Reference::Step { .. }));
    let sweep = matches!(sc.reference, ReferencePlan::Sweep { .. });
    let unsupported = |name: &str, kind: &str| RunError::Unsupported {
        file: sc.file.clone(),
        message: format!("grading.pass: `{name}` does not apply to a {kind} scenario"),
    };
    for (name, _, _) in threshold_metrics(&sc.grading.pass) {
        let step_metric = matches!(
            name,
            "overshoot_pct" | "rise_time_s" | "settling_time_s" | "steady_state_error_deg"
        );
        if sweep {
            return Err(unsupported(name, "sweep"));
        }
        if step_metric && !step {
            return Err(unsupported(name, "tracking"));
        }
        if !step_metric && step {
            return Err(unsupported(name, "step"));
        }
    }
    if sc.grading.pass.min_bandwidth_hz.is_some() && !sweep {
        return Err(unsupported(
            "min_bandwidth_hz",
            if step { "step" } else { "tracking" },
        ));
    }
    Ok(())
}

/// Runs every case and trial of `sc`. `progress(done, total)` is called after each trial.
///
/// Everything each trial does goes to `rec`, then the trial's result, then at the end the run's
/// result; the caller finishes the sink on every way the run ends. When `stop` is set
/// (SIGINT, SIGTERM or SIGHUP), the trial in progress ends as interrupted, no further trial starts, and the result
/// says `interrupted`.
#[allow(clippy::too_many_arguments)] // the run's distinct inputs; bundling them would hide that
pub fn run_scenario<R: RecordSink + ?Sized>(
    sc: &Scenario,
    dbc: &Dbc,
    cases: &[CaseSpec],
    build: &mut Factory<'_>,
    pacing: &Pacing,
    keep_traces: bool,
    progress: &mut dyn FnMut(usize, usize),
    rec: &mut R,
    stop: &AtomicBool,
) -> Result<RunOutput, RunError> {
    check_thresholds(sc)?;
    let faults = resolve_faults(sc, dbc)?;
    let trials = trials_per_case(sc);
    let total = cases.len() * trials as usize;
    let mut out_cases = Vec::with_capacity(cases.len());
    let mut traces = Vec::new();
    let mut dut_info = None;
    let mut probe_names = Vec::new();
    let mut bound = None;
    let mut channels: Vec<ResolvedChannel> = Vec::new();
    for (ci, case) in cases.iter().enumerate() {
        let mut trial_results = Vec::with_capacity(trials as usize);
        let mut sweep_points = Vec::new();
        // Per graded channel, each trial's measurement (for the case's precision).
        let mut channel_runs: Vec<Vec<Vec<f64>>> = vec![Vec::new(); channels.len()];
        // The channels with this case's parameters in place (a case-parameter target).
        let mut case_channels: Vec<ResolvedChannel> = Vec::new();
        for k in 0..trials {
            if stop.load(Ordering::Relaxed) {
                break;
            }
            rec.begin_trial(&case.label, k)
                .map_err(|e| record_error(sc, &case.label, k, e))?;
            let seed = trial_seed(sc.seed, k);
            let (mut plant, mut dut) = match build(ci, seed) {
                Ok(rig) => rig,
                // Once a trial has run (the set-up is sound), a controller that cannot start
                // fails its own trial, and the run goes on: the trials before and after it are
                // kept and reported (issue 14). Before that, it is the run's set-up error.
                Err(message) if bound.is_some() => {
                    let t = TrialResult {
                        trial: k,
                        seed,
                        passed: false,
                        metrics: Vec::new(),
                        stability: hilbench_core::result::Stability::NotAssessed,
                        checks: Vec::new(),
                        end: EndReason::ControllerFailed {
                            message: format!("the trial could not start: {message}"),
                        },
                        bus: Default::default(),
                        dut_wakeups: 0,
                        events: Vec::new(),
                        realtime: None,
                    };
                    let json = serde_json::to_string(&t).map_err(|e| {
                        record_error(sc, &case.label, k, RecordError::Format(e.to_string()))
                    })?;
                    rec.result(SimTime::ZERO, &json)
                        .map_err(|e| record_error(sc, &case.label, k, e))?;
                    trial_results.push(t);
                    progress(ci * trials as usize + k as usize + 1, total);
                    continue;
                }
                Err(message) => return Err(RunError::Build(message)),
            };
            // Every plant the factory builds has the same static signal tables: bind once.
            if bound.is_none() {
                let (b, resolved) = bind_plant(sc, dbc, plant.as_ref())?;
                channels = resolved;
                channel_runs = vec![Vec::new(); channels.len()];
                bound = Some(b);
            }
            let Some(bindings) = &bound else { continue };
            let (truth, graded) = graded_indices(sc, plant.as_ref())?;
            let (reference, kind, duration) = trial_plan(sc, k);
            let cfg = TrialConfig {
                duration,
                bitrate: sc.bitrate,
                loop_period: sc.loop_period,
                loop_phase: sc.loop_phase,
                jitter: sc.jitter,
                pass_variation: sc.pass_variation,
                trace_period: sc.trace_period,
                seed,
                watchdog: sc.watchdog,
                faults: faults.clone(),
                harness_signals: sc.harness_signals.clone(),
                pacing: pacing.clone(),
            };
            let out = run_trial(
                plant.as_mut(),
                dut.as_mut(),
                dbc,
                bindings,
                &reference,
                &cfg,
                rec,
                stop,
            )
            .map_err(|source| RunError::Trial {
                file: sc.file.clone(),
                case: case.label.clone(),
                trial: k,
                source: Box::new(source),
            })?;
            let (metrics, stability) = if sc.grading.primary {
                grade(&out.trace, &reference, kind, &sc.grading, graded, truth)
            } else {
                (Vec::new(), hilbench_core::result::Stability::NotAssessed)
            };
            let mut metrics = metrics;
            let mut checks = checks(&metrics, &stability, &sc.grading.pass);
            if case_channels.len() != channels.len() {
                case_channels = channels
                    .iter()
                    .map(|ch| ch.for_case(&case.params))
                    .collect::<Result<_, _>>()
                    .map_err(|message| RunError::Unsupported {
                        file: sc.file.clone(),
                        message,
                    })?;
            }
            for (ch, runs) in case_channels.iter().zip(channel_runs.iter_mut()) {
                let (m, c, measured) = ch.grade_and_measure(&out.trace);
                metrics.extend(m);
                checks.extend(c);
                runs.push(measured);
            }
            // What the controller put on the bus that the rig could not use: a real drive rejects
            // such frames, so a controller that sends them fails the trial, naming them.
            for (name, n) in [
                ("unknown_frames_from_dut", out.bus.unknown_frames),
                ("bad_frames_from_dut", out.bus.bad_frames),
                ("out_of_range_commands", out.bus.out_of_range_commands),
            ] {
                checks.push(Check {
                    metric: name.into(),
                    value: Some(n as f64),
                    op: "<=".into(),
                    limit: 0.0,
                    passed: n == 0,
                });
            }
            for kind in &sc.grading.pass.forbid_events {
                let n = out
                    .events
                    .iter()
                    .filter(|e| e.kind == kind.as_str())
                    .count();
                checks.push(Check {
                    metric: format!("events.{kind}"),
                    value: Some(n as f64),
                    op: "<=".into(),
                    limit: 0.0,
                    passed: n == 0,
                });
            }
            if out.heartbeat_monitored {
                let lapses = out.heartbeat_lapses as f64;
                checks.push(Check {
                    metric: "dut_heartbeat_lapses".into(),
                    value: Some(lapses),
                    op: "<=".into(),
                    limit: 0.0,
                    passed: out.heartbeat_lapses == 0,
                });
            }
            let finished = out.end == EndReason::Finished;
            if let TrialKind::SweepPoint { freq_hz, .. } = kind {
                if let Some(g) = metric(&metrics, "gain") {
                    sweep_points.push((freq_hz, g));
                }
            }
            trial_results.push(TrialResult {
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
            });
            if let Some(t) = trial_results.last() {
                let json = serde_json::to_string(t).map_err(|e| {
                    record_error(sc, &case.label, k, RecordError::Format(e.to_string()))
                })?;
                rec.result(duration, &json)
                    .map_err(|e| record_error(sc, &case.label, k, e))?;
            }
            if dut_info.is_none() {
                dut_info = Some(dut.info());
                probe_names = plant.probes().iter().map(|s| s.name).collect();
            }
            if keep_traces {
                traces.push((ci, k, out.trace));
            }
            progress(ci * trials as usize + k as usize + 1, total);
        }
        if !trial_results.is_empty() {
            let mut extra_metrics = Vec::new();
            let mut extra_checks = Vec::new();
            for (ch, runs) in channels.iter().zip(&channel_runs) {
                let (m, c) = ch.precision(runs);
                extra_metrics.push(m);
                extra_checks.extend(c);
            }
            let mut case = case_result(case, trial_results, &sweep_points, sc);
            case.case_metrics.extend(extra_metrics);
            case.passed &= extra_checks.iter().all(|c| c.passed);
            case.case_checks.extend(extra_checks);
            out_cases.push(case);
        }
    }
    let interrupted = stop.load(Ordering::Relaxed);
    let passed = !interrupted && out_cases.iter().all(|c| c.passed);
    let result = RunResult {
        hilbench_version: env!("CARGO_PKG_VERSION").into(),
        scenario: sc.name.clone(),
        file: sc.file.clone(),
        plant: sc.plant.clone(),
        dut: dut_info.unwrap_or(hilbench_core::DutInfo {
            name: "none".into(),
            transport: "none".into(),
            version: None,
        }),
        seed: sc.seed,
        trials,
        graded_signal: sc.grading.signal,
        band_pct: sc.grading.band_frac * 100.0,
        thresholds: sc.grading.pass.clone(),
        cases: out_cases,
        comparison: sc.compare.clone(),
        interrupted,
        passed,
    };
    let json = serde_json::to_string(&result)
        .map_err(|e| record_error(sc, "run", 0, RecordError::Format(e.to_string())))?;
    rec.result(SimTime::ZERO, &json)
        .map_err(|e| record_error(sc, "run", 0, e))?;
    Ok(RunOutput {
        result,
        traces,
        probe_names,
    })
}

fn case_result(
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
