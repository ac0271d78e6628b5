//! Running a whole scenario: every case (gain set) × every trial, graded and summarised.
//!
//! The composition root (the CLI, or a test) supplies a factory that builds a fresh plant and
//! controller for a case and a trial seed; this module never names a concrete plant. Trial `k`
//! of every case uses the same seed, so gain sets are compared on the same noise realisations
//! (common random numbers), and a scenario plus its seed reproduces every figure bit for bit.
//!
//! A trial depends only on its case, its seed and a fresh rig, so with a factory that can be
//! shared across threads ([`run_scenario_parallel`]) the trials run on several cores and the
//! result is the same, byte for byte, as one at a time ([`run_scenario`]).

mod case;
mod graded;
mod setup;

pub use setup::{preflight, trials_per_case};

use crate::binding::{BindError, Bindings};
use crate::bus::ResolvedFault;
use crate::graders::GradedChannel;
use crate::trace::{Trace, TraceColumns};
use crate::trial::{Pacing, TrialError};
use graded::Outcome;
use hilbench_core::dbc::Dbc;
use hilbench_core::record::{RecordError, RecordSink};
use hilbench_core::result::{Metric, RunResult};
use hilbench_core::rng::trial_seed;
use hilbench_core::scenario::{ReferencePlan, Scenario};
use hilbench_core::{Controller, DutInfo, Plant, PlantSpec};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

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

/// A [`Factory`] that several threads may call at once (each builds its own rig).
pub type SharedFactory<'a> = dyn Fn(usize, u64) -> Result<Rig, String> + Sync + 'a;

/// A run's result and, when asked for, its traces.
#[derive(Clone, Debug)]
pub struct RunOutput {
    /// The graded result.
    pub result: RunResult,
    /// `(case, trial, trace)` when traces were kept.
    pub traces: Vec<(usize, u32, Trace)>,
    /// The plant's probe names (the trace columns after `t_s` and `reference`).
    pub probe_names: Vec<&'static str>,
    /// The names of every trace column after `t_s` and `reference` (the probes, the harness
    /// signals, the controller's reports), for [`Trace::columns`].
    pub columns: TraceColumns,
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

/// What every trial of a run is given.
struct Inputs<'a> {
    sc: &'a Scenario,
    dbc: &'a Dbc,
    cases: &'a [CaseSpec],
    pacing: &'a Pacing,
    keep_traces: bool,
    faults: Vec<ResolvedFault>,
}

/// What every trial of a run shares, known from the plant's kind before any plant is built.
struct Bound {
    bindings: Bindings,
    /// The scenario's graded channels, the primary grade first (for the cases' grades).
    channels: Vec<GradedChannel>,
    /// Per case, the channels with that case's parameters in place.
    case_channels: Vec<Vec<GradedChannel>>,
}

/// A run in progress: its inputs, its binding, and each case's trials so far.
struct Run<'a> {
    inputs: Inputs<'a>,
    trials: u32,
    /// The plant kind the run is bound to; every plant the factory builds must be of it.
    plant: &'a PlantSpec,
    bound: Bound,
    /// A trial has run: the set-up is sound, and a controller that cannot start from now on
    /// fails its own trial instead of the run.
    started: bool,
    /// The controller and the plant's probe names, from the first trial that ran.
    dut: Option<(DutInfo, Vec<&'static str>)>,
    /// Per case, its trials in trial order.
    outcomes: Vec<Vec<Outcome>>,
}

impl<'a> Run<'a> {
    fn new(
        sc: &'a Scenario,
        dbc: &'a Dbc,
        plant: &'a PlantSpec,
        cases: &'a [CaseSpec],
        pacing: &'a Pacing,
        keep_traces: bool,
    ) -> Result<Self, RunError> {
        setup::check_thresholds(sc)?;
        let (bindings, channels) = setup::bind_plant(sc, dbc, plant)?;
        let case_channels = setup::case_channels(sc, &channels, cases)?;
        Ok(Run {
            inputs: Inputs {
                sc,
                dbc,
                cases,
                pacing,
                keep_traces,
                faults: setup::resolve_faults(sc, dbc)?,
            },
            trials: trials_per_case(sc),
            plant,
            bound: Bound {
                bindings,
                channels,
                case_channels,
            },
            started: false,
            dut: None,
            outcomes: cases.iter().map(|_| Vec::new()).collect(),
        })
    }

    fn total(&self) -> usize {
        self.inputs.cases.len() * self.trials as usize
    }

    /// Trial `k` of case `ci`, built by `build` and recorded in `rec`.
    fn step<R: RecordSink + ?Sized>(
        &mut self,
        ci: usize,
        k: u32,
        build: &mut Factory<'_>,
        rec: &mut R,
        stop: &AtomicBool,
    ) -> Result<(), RunError> {
        let sc = self.inputs.sc;
        let label = &self.inputs.cases[ci].label;
        let built = build(ci, trial_seed(sc.seed, k));
        // A signal during the controller's start (a handshake it never finishes): the run stops
        // here as interrupted, with the trials before this one, not as an error; nothing of
        // this trial is recorded.
        if built.is_err() && stop.load(Ordering::Relaxed) {
            return Ok(());
        }
        rec.begin_trial(label, k)
            .map_err(|e| setup::record_error(sc, label, k, e))?;
        let outcome = match built {
            // Once a trial has run (the set-up is sound), a controller that cannot start fails
            // its own trial. Before that, it is the run's set-up error.
            Err(message) if self.started => {
                graded::could_not_start(&self.inputs, ci, k, &message, rec)?
            }
            Err(message) => return Err(RunError::Build(message)),
            Ok((mut plant, mut dut)) => {
                check_kind(self.plant, plant.as_ref())?;
                self.started = true;
                let b = &self.bound;
                let o = graded::trial(
                    &self.inputs,
                    &b.bindings,
                    &b.case_channels[ci],
                    ci,
                    k,
                    plant.as_mut(),
                    dut.as_mut(),
                    rec,
                    stop,
                )?;
                if self.dut.is_none() {
                    let probes = plant.probes().iter().map(|s| s.name).collect();
                    self.dut = Some((dut.info(), probes));
                }
                o
            }
        };
        self.outcomes[ci].push(outcome);
        Ok(())
    }

    /// The run's result from the trials that ran, recorded in `rec`.
    fn finish<R: RecordSink + ?Sized>(
        self,
        rec: &mut R,
        stop: &AtomicBool,
    ) -> Result<RunOutput, RunError> {
        let sc = self.inputs.sc;
        let dbc = self.inputs.dbc;
        let reports = self.bound.bindings.reports.clone();
        let channels = self.bound.channels;
        let mut out_cases = Vec::with_capacity(self.inputs.cases.len());
        let mut traces = Vec::new();
        for (ci, (case, outcomes)) in self.inputs.cases.iter().zip(self.outcomes).enumerate() {
            if outcomes.is_empty() {
                continue;
            }
            let mut trial_results = Vec::with_capacity(outcomes.len());
            let mut case_data = Vec::with_capacity(outcomes.len());
            for o in outcomes {
                case_data.extend(o.case_data);
                if let Some(t) = o.trace {
                    traces.push((ci, o.result.trial, t));
                }
                trial_results.push(o.result);
            }
            let sweep = matches!(sc.reference, ReferencePlan::Sweep { .. });
            let case = case::case_result(case, trial_results, &channels, &case_data, sweep);
            out_cases.push(case);
        }
        let interrupted = stop.load(Ordering::Relaxed);
        let passed = !interrupted && out_cases.iter().all(|c| c.passed);
        let (dut, probe_names) = self.dut.unwrap_or_else(|| {
            (
                DutInfo {
                    name: "none".into(),
                    transport: "none".into(),
                    version: None,
                },
                Vec::new(),
            )
        });
        let result = RunResult {
            hilbench_version: env!("CARGO_PKG_VERSION").into(),
            scenario: sc.name.clone(),
            file: sc.file.clone(),
            plant: sc.plant.clone(),
            dut,
            seed: sc.seed,
            trials: self.trials,
            graded_signal: sc.grading.signal,
            band_pct: sc.grading.band_frac * 100.0,
            thresholds: sc.grading.pass.clone(),
            cases: out_cases,
            comparison: sc.compare.clone(),
            interrupted,
            passed,
            value_names: channel_value_names(sc, dbc),
        };
        let json = serde_json::to_string(&result)
            .map_err(|e| setup::record_error(sc, "run", 0, RecordError::Format(e.to_string())))?;
        rec.run_result(&json)
            .map_err(|e| setup::record_error(sc, "run", 0, e))?;
        let columns = TraceColumns {
            probes: probe_names.clone(),
            harness: sc.harness_signals.iter().map(|(n, _)| n.clone()).collect(),
            reports,
        };
        Ok(RunOutput {
            result,
            traces,
            probe_names,
            columns,
        })
    }
}

/// Runs every case and trial of `sc`, one at a time. `progress(done, total)` is called after
/// each trial.
///
/// Everything each trial does goes to `rec`, then the trial's result, then at the end the run's
/// result; the caller finishes the sink on every way the run ends. When `stop` is set (SIGINT,
/// SIGTERM or SIGHUP), the trial in progress ends as interrupted, no further trial starts, and
/// the result says `interrupted`.
#[allow(clippy::too_many_arguments)] // the run's distinct inputs; bundling them would hide that
pub fn run_scenario<R: RecordSink + ?Sized>(
    sc: &Scenario,
    dbc: &Dbc,
    plant: &PlantSpec,
    cases: &[CaseSpec],
    build: &mut Factory<'_>,
    pacing: &Pacing,
    keep_traces: bool,
    progress: &mut dyn FnMut(usize, usize),
    rec: &mut R,
    stop: &AtomicBool,
) -> Result<RunOutput, RunError> {
    let mut run = Run::new(sc, dbc, plant, cases, pacing, keep_traces)?;
    let total = run.total();
    'cases: for ci in 0..cases.len() {
        for k in 0..run.trials {
            if stop.load(Ordering::Relaxed) {
                break 'cases;
            }
            run.step(ci, k, build, rec, stop)?;
            progress(ci * run.trials as usize + k as usize + 1, total);
        }
    }
    run.finish(rec, stop)
}

/// [`run_scenario`] on `jobs` threads, with nothing recorded: the first trial runs alone (a
/// controller that cannot start is then the run's set-up error, as it is one at a time), then the others
/// `jobs` at a time. The result is the same, byte for byte, whatever `jobs`; on an error, the
/// one of the earliest trial in case and trial order is returned. `progress(done, total)` is
/// called on this thread as trials finish.
#[allow(clippy::too_many_arguments)] // as run_scenario's
pub fn run_scenario_parallel(
    sc: &Scenario,
    dbc: &Dbc,
    plant: &PlantSpec,
    cases: &[CaseSpec],
    build: &SharedFactory<'_>,
    jobs: usize,
    pacing: &Pacing,
    keep_traces: bool,
    progress: &mut dyn FnMut(usize, usize),
    stop: &AtomicBool,
) -> Result<RunOutput, RunError> {
    let mut run = Run::new(sc, dbc, plant, cases, pacing, keep_traces)?;
    let total = run.total();
    if total == 0 || stop.load(Ordering::Relaxed) {
        return run.finish(&mut (), stop);
    }
    run.step(0, 0, &mut |ci, seed| build(ci, seed), &mut (), stop)?;
    progress(1, total);
    let trials = run.trials as usize;
    let rest: Vec<(usize, u32)> = (1..total)
        .map(|i| (i / trials, (i % trials) as u32))
        .collect();
    let bound = &run.bound;
    let kind = run.plant;
    let inputs = &run.inputs;
    let next = AtomicUsize::new(0);
    // Set on the first error: the trials not yet started are not run.
    let failed = AtomicBool::new(false);
    let mut slots: Vec<Option<Result<Outcome, RunError>>> = rest.iter().map(|_| None).collect();
    let (tx, rx) = mpsc::channel::<(usize, Result<Outcome, RunError>)>();
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, rest.len().max(1)) {
            let tx = tx.clone();
            let (rest, next, failed) = (&rest, &next, &failed);
            scope.spawn(move || {
                while let Some(&(ci, k)) = rest.get(next.fetch_add(1, Ordering::Relaxed)) {
                    if stop.load(Ordering::Relaxed) || failed.load(Ordering::Relaxed) {
                        break;
                    }
                    let outcome = match build(ci, trial_seed(sc.seed, k)) {
                        // Stopped by a signal during the controller's start: as run_scenario.
                        Err(_) if stop.load(Ordering::Relaxed) => break,
                        Err(message) => graded::could_not_start(inputs, ci, k, &message, &mut ()),
                        Ok((mut plant, mut dut)) => {
                            check_kind(kind, plant.as_ref()).and_then(|()| {
                                graded::trial(
                                    inputs,
                                    &bound.bindings,
                                    &bound.case_channels[ci],
                                    ci,
                                    k,
                                    plant.as_mut(),
                                    dut.as_mut(),
                                    &mut (),
                                    stop,
                                )
                            })
                        }
                    };
                    if outcome.is_err() {
                        failed.store(true, Ordering::Relaxed);
                    }
                    let i = ci * trials + k as usize - 1;
                    if tx.send((i, outcome)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        let mut done = 1;
        for (i, outcome) in rx {
            slots[i] = Some(outcome);
            done += 1;
            progress(done, total);
        }
    });
    for (&(ci, _), slot) in rest.iter().zip(slots) {
        match slot {
            Some(Ok(o)) => run.outcomes[ci].push(o),
            Some(Err(e)) => return Err(e),
            None => {}
        }
    }
    run.finish(&mut (), stop)
}

/// A plant the factory built must be of the kind the run was bound to (a factory bug otherwise:
/// its signals would be read at the bound one's indices).
fn check_kind(kind: &PlantSpec, plant: &dyn Plant) -> Result<(), RunError> {
    if plant.spec() == kind {
        Ok(())
    } else {
        Err(RunError::Build(format!(
            "the factory built a `{}` plant for a run bound to `{}`",
            plant.name(),
            kind.name
        )))
    }
}

/// The graded channels graded against a constant whose probe is a DBC signal with named values
/// (the first message carrying a signal of that name with `VAL_` names), for the reports.
fn channel_value_names(sc: &Scenario, dbc: &Dbc) -> Vec<hilbench_core::result::ChannelValueNames> {
    use hilbench_core::scenario::ChannelReference;
    sc.grading
        .channels
        .iter()
        .filter_map(|c| {
            let ChannelReference::Target(target) = c.reference else {
                return None;
            };
            let signal = dbc
                .messages()
                .iter()
                .flat_map(|m| m.signals.iter())
                .find(|s| s.name == c.probe && !s.value_names.is_empty())?;
            Some(hilbench_core::result::ChannelValueNames {
                channel: c.name.clone(),
                target,
                names: signal
                    .value_names
                    .iter()
                    .map(|(raw, name)| (*raw as f64 * signal.factor + signal.offset, name.clone()))
                    .collect(),
            })
        })
        .collect()
}
