//! From a validated scenario to a runnable set-up: the DBC, the cases and the factory.

use crate::rigs::cases::case_of;
use crate::rigs::{Files, Registry, RigKind, RigSetup};
use hilbench_controllers::DutError;
use hilbench_core::dbc::{Dbc, DbcError};
use hilbench_core::record::RecordSink;
use hilbench_core::scenario::{DbcSource, Scenario, ScenarioError};
use hilbench_core::{Controller, Plant};
use hilbench_engine::budget::{self, MemoryEstimate, OverBudget};
use hilbench_engine::trial::Pacing;
use hilbench_engine::{run_scenario, run_scenario_parallel, CaseSpec, Rig, RunError, RunOutput};
use hilbench_plants::ParamError;
use std::sync::atomic::AtomicBool;

pub use crate::rigs::{default_scenario, DEFAULT_SCENARIO, DEFAULT_SCENARIO_PATH};

/// Why a scenario cannot be set up.
#[derive(Debug, thiserror::Error)]
pub enum ComposeError {
    /// The scenario file itself.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// An unknown plant.
    #[error("{file}: field `plant` = \"{plant}\": allowed {allowed}")]
    UnknownPlant {
        /// File.
        file: String,
        /// Given.
        plant: String,
        /// Known plants.
        allowed: String,
    },
    /// Plant parameters.
    #[error("{file}: {source}")]
    Plant {
        /// File.
        file: String,
        /// Cause.
        #[source]
        source: ParamError,
    },
    /// Controller parameters.
    #[error("{file}: {source}")]
    Dut {
        /// File.
        file: String,
        /// Cause.
        #[source]
        source: DutError,
    },
    /// The DBC.
    #[error("{file}: {source}")]
    Dbc {
        /// The DBC file.
        file: String,
        /// Cause.
        #[source]
        source: DbcError,
    },
    /// What the run would refuse before its first step ([`hilbench_engine::run::preflight`]).
    #[error("{message}")]
    Preflight {
        /// The scenario file.
        file: String,
        /// What (naming the file already where the engine's error does).
        message: String,
    },
    /// A value of one `[[dut.gains]]` entry (a case) is wrong: the message names the entry,
    /// `dut.gains[2].plant.…` or `dut.gains[2].…`, not the table it overrides.
    #[error("{file}: {message}")]
    InCase {
        /// The scenario file.
        file: String,
        /// What, naming the entry.
        message: String,
    },
    /// The run would need more memory than the budget allows.
    #[error(transparent)]
    OverBudget(#[from] Box<OverBudget>),
}

/// A scenario ready to run.
#[derive(Debug)]
pub struct Composed {
    /// The scenario.
    pub scenario: Scenario,
    /// Its bus description.
    pub dbc: Dbc,
    /// Its cases (gain sets).
    pub cases: Vec<CaseSpec>,
    /// The scenario's rig.
    rig: &'static dyn RigKind,
    /// Its per-case set-ups.
    setup: Box<dyn RigSetup>,
    /// Virtual time (the default) or paced by the wall clock.
    pub pacing: Pacing,
    /// The controller under test: the plant's reference controller (the default) or an
    /// external one.
    pub dut_choice: DutChoice,
    /// The scenario's `[table]` (`hilbench tables`), validated.
    pub table: Option<crate::table_section::TableSpec>,
}

/// Builds an external controller for case `case` and a trial seeded `seed`, one per trial, in
/// trial order.
pub type ExternalFactory = dyn Fn(usize, u64) -> Result<Box<dyn Controller>, String> + Send + Sync;

/// Which controller runs.
#[derive(Default)]
pub enum DutChoice {
    /// The plant's in-process reference controller with the scenario's gains.
    #[default]
    Reference,
    /// An external controller (child process, shared library, socketcand client, SocketCAN),
    /// built per trial.
    External(Box<ExternalFactory>),
}

impl std::fmt::Debug for DutChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DutChoice::Reference => f.write_str("Reference"),
            DutChoice::External(_) => f.write_str("External(..)"),
        }
    }
}

/// Checks everything a run needs: plant, parameters, gains, DBC; the plant one of the built-in
/// rigs ([`crate::rigs::BUILTIN`]).
pub fn compose(scenario: Scenario) -> Result<Composed, ComposeError> {
    compose_in(&Registry::builtin(), scenario)
}

/// [`compose`] with the rigs of `registry`.
pub fn compose_in(registry: &Registry, scenario: Scenario) -> Result<Composed, ComposeError> {
    let file = scenario.file.clone();
    let rig = registry.find(&scenario.plant);
    // A misspelt event would never occur, so forbidding it would pass a run in which the real
    // event happened: every name must be one the plant or the engine reports.
    let plant_events: &[&str] = rig.map_or(&[], |r| r.spec().events);
    for (i, kind) in scenario.grading.pass.forbid_events.iter().enumerate() {
        let known: Vec<&str> = plant_events
            .iter()
            .chain(hilbench_engine::EVENTS)
            .copied()
            .collect();
        if rig.is_none() || known.contains(&kind.as_str()) {
            continue;
        }
        let hint = hilbench_core::suggest::did_you_mean(kind, known.iter().copied());
        return Err(ComposeError::Scenario(ScenarioError::Invalid {
            file: file.clone(),
            field: format!("grading.pass.forbid_events[{i}]"),
            value: format!("\"{kind}\"{hint}"),
            allowed: format!(
                "the events plant `{}` or the engine reports: {}",
                scenario.plant,
                known.join(", ")
            ),
        }));
    }
    let Some(rig) = rig else {
        return Err(ComposeError::UnknownPlant {
            file,
            plant: scenario.plant.clone(),
            allowed: registry
                .names()
                .map(|p| format!("\"{p}\""))
                .collect::<Vec<_>>()
                .join(", "),
        });
    };
    let mut scenario = scenario;
    check_sections(&scenario, rig)?;
    rig.apply_sections(&mut scenario)?;
    let table = crate::table_section::parse(&scenario)?;
    let spec = rig.spec();
    let (dbc_file, dbc_text) = match &scenario.dbc {
        DbcSource::Default => (
            format!("{} (shipped)", spec.dbc_file),
            spec.dbc_text.to_string(),
        ),
        DbcSource::File { path, text } => (path.display().to_string(), text.clone()),
    };
    let at = Files {
        scenario: &file,
        dbc: &dbc_file,
    };
    let dbc = Dbc::parse(&dbc_text).map_err(|source| at.dbc_text(source))?;
    let (setup, cases) = rig.setup(&scenario, &dbc, &at)?;
    let composed = Composed {
        scenario,
        dbc,
        cases,
        rig,
        setup,
        pacing: Pacing::Virtual,
        dut_choice: DutChoice::Reference,
        table,
    };
    // Before anything runs, and so in `validate` too: a scenario whose traces would not fit
    // in memory is refused here rather than aborting on an allocation.
    composed.check_memory(false)?;
    // The rig's factory builds a plant from the set-up (else the first trial would fail).
    composed
        .plant(0, composed.scenario.seed)
        .map_err(|message| ComposeError::Preflight {
            message: format!("{file}: {message}"),
            file: file.clone(),
        })?;
    // What the run would refuse before its first step, refused now (so `validate` does too),
    // checked against the rig's plant kind.
    hilbench_engine::run::preflight(
        &composed.scenario,
        &composed.dbc,
        &composed.cases,
        composed.rig.spec().plant,
    )
    .map_err(|e| {
        let message = e.to_string();
        ComposeError::Preflight {
            message: if message.starts_with(&file) {
                message
            } else {
                format!("{file}: {message}")
            },
            file: file.clone(),
        }
    })?;
    Ok(composed)
}

/// Every top-level section the scenario gives beyond core's tables must be its rig's or a
/// report's: a misspelt `[gradng]` or a `[panel]` on a rig that has none is refused, naming
/// what is allowed.
fn check_sections(scenario: &Scenario, rig: &dyn RigKind) -> Result<(), ComposeError> {
    let owned: Vec<&str> = rig
        .sections()
        .iter()
        .copied()
        .chain([crate::table_section::SECTION])
        .collect();
    let Some(name) = scenario
        .sections
        .keys()
        .find(|k| !owned.contains(&k.as_str()))
    else {
        return Ok(());
    };
    let known: Vec<&str> = hilbench_core::scenario::TOP_LEVEL_TABLES
        .iter()
        .copied()
        .chain(owned.iter().copied())
        .collect();
    Err(ComposeError::Scenario(ScenarioError::Invalid {
        file: scenario.file.clone(),
        field: name.clone(),
        value: format!(
            "[{name}]{}",
            hilbench_core::suggest::did_you_mean(name, known.iter().copied())
        ),
        allowed: format!(
            "the tables {} (plant `{}` has {})",
            known.join(", "),
            scenario.plant,
            match rig.sections() {
                [] => "no sections of its own".to_string(),
                s => format!("its own {}", s.join(", ")),
            }
        ),
    }))
}

impl Composed {
    /// Runs every case and trial, without recording.
    pub fn run(
        &self,
        keep_traces: bool,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<RunOutput, RunError> {
        self.run_recorded(keep_traces, progress, &mut (), &AtomicBool::new(false))
    }

    /// The memory the run will need for its traces and latency samples, or the error naming
    /// the scenario's fields when that is over [`hilbench_engine::budget::MEMORY_BUDGET_BYTES`].
    /// `keep_traces` (`--trace`, `--html`) counts every trial's trace as kept to the end.
    pub fn check_memory(&self, keep_traces: bool) -> Result<MemoryEstimate, Box<OverBudget>> {
        // Every case's plant has the rig's probes.
        let n_probes = self.rig.spec().plant.probes.len();
        budget::check(
            &self.scenario,
            n_probes,
            budget::report_columns(&self.dbc),
            self.cases.len(),
            keep_traces,
        )
    }

    /// Runs every case and trial into `rec`, stopping early when `stop` is set. Refuses a run
    /// over the memory budget (see [`Composed::check_memory`]) before it starts.
    pub fn run_recorded<R: RecordSink + ?Sized>(
        &self,
        keep_traces: bool,
        progress: &mut dyn FnMut(usize, usize),
        rec: &mut R,
        stop: &AtomicBool,
    ) -> Result<RunOutput, RunError> {
        self.check_memory(keep_traces)?;
        let mut build = |case: usize, seed: u64| -> Result<Rig, String> {
            let dut = match &self.dut_choice {
                DutChoice::Reference => self.reference(case)?,
                DutChoice::External(make) => make(case, seed)?,
            };
            Ok((self.plant(case, seed)?, dut))
        };
        run_scenario(
            &self.scenario,
            &self.dbc,
            self.rig.spec().plant,
            &self.cases,
            &mut build,
            &self.pacing,
            keep_traces,
            progress,
            rec,
            stop,
        )
    }

    /// Runs every case and trial on `jobs` threads, without recording, when the controller is
    /// the in-process reference in virtual time (its trials share nothing); otherwise one at a
    /// time, as [`Composed::run_recorded`] with nothing recorded. The result is the same, byte
    /// for byte, whatever `jobs`.
    pub fn run_parallel(
        &self,
        keep_traces: bool,
        jobs: usize,
        progress: &mut dyn FnMut(usize, usize),
        stop: &AtomicBool,
    ) -> Result<RunOutput, RunError> {
        if jobs <= 1 || !self.runs_in_parallel() {
            return self.run_recorded(keep_traces, progress, &mut (), stop);
        }
        self.check_memory(keep_traces)?;
        let build = |case: usize, seed: u64| -> Result<Rig, String> {
            Ok((self.plant(case, seed)?, self.reference(case)?))
        };
        run_scenario_parallel(
            &self.scenario,
            &self.dbc,
            self.rig.spec().plant,
            &self.cases,
            &build,
            jobs,
            &self.pacing,
            keep_traces,
            progress,
            stop,
        )
    }

    /// Whether [`Composed::run_parallel`] can run trials at once: the reference controller, in
    /// virtual time. An external controller is one process, library or connection, and the
    /// wall clock is one clock.
    pub fn runs_in_parallel(&self) -> bool {
        matches!(self.dut_choice, DutChoice::Reference) && matches!(self.pacing, Pacing::Virtual)
    }

    /// The plant's reference controller with the gains of case `case`.
    pub fn reference(&self, case: usize) -> Result<Box<dyn Controller>, String> {
        self.setup.reference(&self.dbc, case)
    }

    /// A fresh plant of case `case` (an index into [`Composed::cases`]) for a trial seeded
    /// `seed`, with no controller: for driving the plant open-loop (`hilbench fit` replays a
    /// recording's commands through it).
    pub fn plant(&self, case: usize, seed: u64) -> Result<Box<dyn Plant>, String> {
        self.setup.plant(case, seed)
    }

    /// The reference controller of case `case` (an index into [`Composed::cases`]) with its
    /// `kp` and/or `ki` replaced when given, and the label of the gains it runs with
    /// (`Kp=3 Ki=0.5`, as the case labels are written); a rig whose controller has no such
    /// gains refuses them. With neither given, the case's own reference controller and label.
    pub fn controller(
        &self,
        case: usize,
        kp: Option<f64>,
        ki: Option<f64>,
    ) -> Result<(Box<dyn Controller>, String), String> {
        if kp.is_none() && ki.is_none() {
            let label = self
                .cases
                .get(case)
                .map(|c| c.label.clone())
                .ok_or_else(|| crate::rigs::cases::missing(case, self.cases.len()))?;
            return Ok((self.reference(case)?, label));
        }
        self.setup.with_gains(&self.dbc, case, kp, ki)
    }

    /// Relabels every case for a controller that is not handed the cases' gains (`exec`,
    /// `socketcand`, `socketcan`): only each case's `plant` part applies, so the label and the
    /// parameters keep that part and say the gains are the controller's own. A report then
    /// never claims gains that were not used, nor sets a published row of those gains beside
    /// it.
    pub fn without_controller_gains(&mut self) {
        for i in 0..self.cases.len() {
            self.cases[i] = self.own_gains_case(i);
        }
    }

    /// Case `i` as [`Composed::without_controller_gains`] relabels it: its `plant` part only,
    /// the gains the controller's own.
    pub fn own_gains_case(&self, i: usize) -> CaseSpec {
        let mut t = toml::Table::new();
        if let Some(plant) = self
            .scenario
            .gains
            .get(i)
            .and_then(|g| g.get("plant"))
            .and_then(toml::Value::as_table)
        {
            t.insert("plant".into(), toml::Value::Table(plant.clone()));
        }
        let c = case_of(&t);
        CaseSpec {
            label: if c.params.is_empty() && t.is_empty() {
                "the controller's own gains".into()
            } else {
                format!("{} (the controller's own gains)", c.label)
            },
            params: c.params,
        }
    }

    /// Keeps only case `index` (an external controller that cannot be given a case's gains
    /// runs one case).
    pub fn keep_only_case(&mut self, index: usize) -> Result<(), String> {
        if index >= self.cases.len() {
            return Err(format!(
                "no case {index}: the scenario has {} (0..={})",
                self.cases.len(),
                self.cases.len().saturating_sub(1)
            ));
        }
        let case = self.cases.swap_remove(index);
        self.cases = vec![case];
        self.setup.keep_only_case(index);
        self.scenario.gains = match self.scenario.gains.get(index) {
            Some(g) => vec![g.clone()],
            None => Vec::new(),
        };
        Ok(())
    }

    /// The plant's default graded probes (ground truth, as the rig measures it), e.g. for plots.
    pub fn graded_probes(&self) -> (&'static str, &'static str) {
        self.rig.spec().plant.graded_probes
    }

    /// The scenario's rig.
    pub fn rig(&self) -> &'static dyn RigKind {
        self.rig
    }

    /// Trials the run will have in all (every case × its trials).
    pub fn total_trials(&self) -> usize {
        self.cases.len() * hilbench_engine::run::trials_per_case(&self.scenario) as usize
    }
}
