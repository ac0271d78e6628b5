//! What a run checks and resolves before its first step: the DBC bound to the plant, the
//! graded probes, the faults, each trial's reference, and the thresholds that apply.

use super::{CaseSpec, RunError};
use crate::binding::{bind_with, Bindings, NODE_NAMES};
use crate::bus::{resolve, ResolvedFault};
use crate::channels::resolve as resolve_channels;
use crate::grade::{threshold_metrics, TrialKind};
use crate::graders::{GradedChannel, PrimaryChannel};
use crate::trial::TrialError;
use hilbench_core::dbc::{dbc_raw_id, Dbc};
use hilbench_core::plant::signal_index;
use hilbench_core::record::RecordError;
use hilbench_core::reference::Reference;
use hilbench_core::scenario::{GradedSignal, Grading, ReferencePlan, Scenario};
use hilbench_core::PlantSpec;

/// The DBC bound to the plant kind's, the harness's and the reference's signals, and the
/// scenario's graded channels resolved against them, the primary grade first: done once per
/// run, before any plant is built, and by [`preflight`].
pub(super) fn bind_plant(
    sc: &Scenario,
    dbc: &Dbc,
    plant: &PlantSpec,
) -> Result<(Bindings, Vec<GradedChannel>), RunError> {
    let names: Vec<&str> = sc.harness_signals.iter().map(|(n, _)| n.as_str()).collect();
    let b = bind_with(
        dbc,
        plant.inputs,
        plant.outputs,
        &sc.reference_signal,
        &names,
    )
    .map_err(|e| RunError::Bind {
        file: sc.file.clone(),
        source: Box::new(e),
    })?;
    let channels = resolve_channels(
        &sc.grading.channels,
        plant.probes,
        &sc.reference_signal,
        &sc.harness_signals,
        &b,
    )
    .map_err(|message| RunError::Unsupported {
        file: sc.file.clone(),
        message,
    })?;
    let mut graded = Vec::with_capacity(channels.len() + 1);
    if sc.grading.primary {
        let (truth, measured) = graded_indices(sc, plant)?;
        let g = &sc.grading;
        graded.push(GradedChannel::Primary(PrimaryChannel {
            // Its own settings: the tracking channels follow it in the list, not inside it.
            grading: Grading {
                signal: g.signal,
                band_frac: g.band_frac,
                steady_window_s: g.steady_window_s,
                stability_window_s: g.stability_window_s,
                oscillation_threshold: g.oscillation_threshold,
                pass: g.pass.clone(),
                channels: Vec::new(),
                primary: true,
            },
            graded: measured,
            truth,
        }));
    }
    graded.extend(channels.into_iter().map(GradedChannel::Tracking));
    Ok((b, graded))
}

/// Each case's grading channels: a `target_param` channel takes the case's value, and a
/// parameter the case does not have is refused, naming the channel and the case's parameters.
pub(super) fn case_channels(
    sc: &Scenario,
    channels: &[GradedChannel],
    cases: &[CaseSpec],
) -> Result<Vec<Vec<GradedChannel>>, RunError> {
    cases
        .iter()
        .map(|case| {
            channels
                .iter()
                .map(|ch| ch.for_case(&case.params))
                .collect::<Result<Vec<_>, _>>()
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(|message| RunError::Unsupported {
            file: sc.file.clone(),
            message,
        })
}

/// The probe indices of the plant kind's ground truth and of the signal the scenario grades.
fn graded_indices(sc: &Scenario, plant: &PlantSpec) -> Result<(usize, usize), RunError> {
    let (truth_name, measured_name) = plant.graded_probes;
    let probe = |name: &str| {
        signal_index(plant.probes, name)
            .ok_or_else(|| RunError::Build(format!("plant `{}` has no probe `{name}`", plant.name)))
    };
    let truth = probe(truth_name)?;
    let graded = match sc.grading.signal {
        GradedSignal::Truth => truth,
        GradedSignal::Measured => probe(measured_name)?,
    };
    Ok((truth, graded))
}

/// Everything [`run_scenario`] checks before its first step, without stepping, for the plant
/// kind `plant` (the one the scenario's factory builds): the faults resolve, the DBC binds the plant's, the
/// harness's and the reference's signals, every grading channel resolves, and every reference
/// the harness sends stays encodable over the whole run. `validate` runs it, so it accepts
/// only what `run` then starts.
pub fn preflight(
    sc: &Scenario,
    dbc: &Dbc,
    cases: &[CaseSpec],
    plant: &PlantSpec,
) -> Result<(), RunError> {
    resolve_faults(sc, dbc)?;
    let (_, channels) = bind_plant(sc, dbc, plant)?;
    case_channels(sc, &channels, cases)?;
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
pub(super) fn resolve_faults(sc: &Scenario, dbc: &Dbc) -> Result<Vec<ResolvedFault>, RunError> {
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

pub(super) fn record_error(sc: &Scenario, case: &str, trial: u32, e: RecordError) -> RunError {
    RunError::Trial {
        file: sc.file.clone(),
        case: case.into(),
        trial,
        source: Box::new(TrialError::Record(e)),
    }
}

/// One trial's reference and grading kind.
pub(super) fn trial_plan(
    sc: &Scenario,
    trial: u32,
) -> (Reference, TrialKind, hilbench_core::SimTime) {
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

pub(super) fn check_thresholds(sc: &Scenario) -> Result<(), RunError> {
    let step = matches!(sc.reference, ReferencePlan::Single(Reference::Step { .. }));
    let sweep = matches!(sc.reference, ReferencePlan::Sweep { .. });
    let unsupported = |name: &str, kind: &str| RunError::Unsupported {
        file: sc.file.clone(),
        message: format!("grading.pass: `{name}` does not apply to a {kind} scenario"),
    };
    // The primary grade's limits with no primary grade would grade nothing: refused rather
    // than passed.
    // (Each `<=` limit's field is its metric's name after `max_`.)
    let primary_limits = threshold_metrics(&sc.grading.pass)
        .into_iter()
        .map(|(name, _, _)| format!("max_{name}"))
        .chain(
            sc.grading
                .pass
                .min_bandwidth_hz
                .map(|_| "min_bandwidth_hz".to_string()),
        );
    for field in primary_limits {
        if !sc.grading.primary {
            return Err(RunError::Unsupported {
                file: sc.file.clone(),
                message: format!(
                    "grading.pass.{field} is a limit of the primary grade, which this scenario \
                     does not have (grading.primary = false, or no [reference]): put the limit \
                     on a [[grading.channels]] entry"
                ),
            });
        }
    }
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
