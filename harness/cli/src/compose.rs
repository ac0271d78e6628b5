//! From a validated scenario to a runnable set-up: the DBC, the cases and the factory.

use hilbench_core::dbc::{Dbc, DbcError};
use hilbench_core::record::RecordSink;
use hilbench_core::result::Metric;
use hilbench_core::scenario::{DbcSource, Scenario, ScenarioError};
use hilbench_core::{Controller, Plant};
use hilbench_dut::reference::cpm_motion::{CpmMotion, MotionParams, NiGains, UserInputs};
use hilbench_dut::reference::elbow_fe::{ElbowFe, FeParams};
use hilbench_dut::reference::elbow_hybrid::{ElbowHybrid, HybridParams};
use hilbench_dut::reference::servo_pi::{Gains, Params, ServoPi};
use hilbench_dut::DutError;
use hilbench_engine::budget::{self, MemoryEstimate, OverBudget};
use hilbench_engine::trial::Pacing;
use hilbench_engine::{run_scenario, run_scenario_parallel, CaseSpec, Rig, RunError, RunOutput};
use hilbench_plants::cpm::{Cpm, CpmParams};
use hilbench_plants::elbow::{Elbow, ElbowParams};
use hilbench_plants::servo::{Servo, ServoParams};
use hilbench_plants::ParamError;
use std::path::Path;
use std::sync::atomic::AtomicBool;

/// The scenario `hilbench run` runs with no argument: 003's step test (Table 8).
pub const DEFAULT_SCENARIO: &str = include_str!("../../../scenarios/servo/step.toml");
/// Where the default scenario lives in the repository, for messages.
pub const DEFAULT_SCENARIO_PATH: &str = "scenarios/servo/step.toml";
/// The servo's shipped DBC.
pub const SERVO_DBC: &str = include_str!("../../../scenarios/servo/servo.dbc");

/// Plants this build knows.
pub const PLANTS: &[&str] = &["servo", "elbow", "cpm"];

/// The plots of plant `plant`'s HTML page, as its module describes them
/// ([`hilbench_core::plot`]); none for a plant this build does not know.
pub fn rig_plots(plant: &str) -> &'static hilbench_core::plot::RigPlots {
    match plant {
        "servo" => &hilbench_plants::servo::PLOTS,
        "elbow" => &hilbench_plants::elbow::PLOTS,
        "cpm" => &hilbench_plants::cpm::PLOTS,
        _ => &hilbench_core::plot::RigPlots::NONE,
    }
}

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

/// The error of case `i`'s merged table (`base` with the entry's `over` on top), named after the
/// entry when the entry is what made it fail: `base` alone parses, or the message names one of
/// `over`'s keys. `base_name` (`plant_params`, `dut.params`) is replaced in the text by
/// `entry` (`dut.gains[i].plant`, `dut.gains[i]`); `None` when the base table is at fault.
fn entry_error(
    text: &str,
    over: &toml::Table,
    base_alone_ok: bool,
    base_name: &str,
    entry: &str,
) -> Option<String> {
    let names_a_key = over
        .keys()
        .any(|k| text.contains(&format!("`{k}`")) || text.contains(&format!("{base_name}.{k} ")));
    if over.is_empty() || !(base_alone_ok || names_a_key) {
        return None;
    }
    Some(match text.strip_prefix(base_name) {
        Some(rest) => format!("{entry}{rest}"),
        None => format!("{entry}: {text}"),
    })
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
    setup: Setup,
    /// Virtual time (the default) or paced by the wall clock.
    pub pacing: Pacing,
    /// The controller under test: the plant's reference controller (the default) or an
    /// external one.
    pub dut_choice: DutChoice,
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

/// Files the default scenario names, embedded so `hilbench run` works from any directory.
const DEFAULT_FILES: &[(&str, &str)] = &[
    (
        "data/003_table8.csv",
        include_str!("../../../scenarios/servo/data/003_table8.csv"),
    ),
    (
        "servo_003.cal.toml",
        include_str!("../../../scenarios/servo/servo_003.cal.toml"),
    ),
];

/// The embedded default scenario; it reads nothing from the filesystem.
pub fn default_scenario() -> Result<Scenario, ScenarioError> {
    let files = |rel: &str| {
        let path = Path::new("scenarios/servo").join(rel);
        let text = DEFAULT_FILES
            .iter()
            .find(|(name, _)| *name == rel)
            .map(|(_, text)| (*text).to_string())
            .ok_or_else(|| {
                std::io::Error::new(std::io::ErrorKind::NotFound, "not embedded in the binary")
            });
        (path, text)
    };
    Scenario::from_toml_with(DEFAULT_SCENARIO, DEFAULT_SCENARIO_PATH, &files)
}

/// The CPM machine's shipped DBC.
pub const CPM_DBC: &str = include_str!("../../../scenarios/cpm/cpm.dbc");
/// The elbow's shipped DBC.
pub const ELBOW_DBC: &str = include_str!("../../../scenarios/elbow/elbow.dbc");

/// A plant and its reference controller, parsed and checked.
#[derive(Debug)]
enum Setup {
    /// 003's servo and PI: one gain set per case.
    Servo {
        plant: Box<ServoParams>,
        gains: Vec<Gains>,
        dut: Params,
    },
    /// 000's elbow: per case, the plant parameters and the controller's.
    Elbow {
        plants: Vec<ElbowParams>,
        controller: ElbowController,
    },
    /// 002's CPM machine: per case, the plant parameters and the NI gains.
    Cpm {
        plants: Vec<CpmParams>,
        gains: Vec<NiGains>,
        motion: Box<MotionParams>,
    },
}

/// 002's front-panel inputs from the scenario's `[panel]`, checked as the LabVIEW panel checks
/// them, before anything moves.
fn cpm_panel(sc: &Scenario) -> Result<UserInputs, DutError> {
    let get = |key: &str| {
        let name = format!("panel_{key}");
        sc.harness_signals
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, r)| r.value(0.0))
            .ok_or_else(|| DutError::Schema {
                table: "panel".into(),
                message: format!(
                    "missing `{key}`: a cpm scenario gives speed_deg_per_min (30..=750), \
                     min_deg and max_deg (0..=120, min < max) and cycles (a positive whole \
                     number)"
                ),
            })
    };
    let inputs = UserInputs {
        speed_deg_per_min: get("speed_deg_per_min")?,
        min_deg: get("min_deg")?,
        max_deg: get("max_deg")?,
        cycles: get("cycles")?,
    };
    inputs.validate()?;
    Ok(inputs)
}

/// Which of 000's controllers, with each case's parameters.
#[derive(Debug)]
enum ElbowController {
    /// Appendix A's final hybrid controller.
    Hybrid(Vec<HybridParams>),
    /// Section 3.3.2's F/E-only controller.
    FeOnly(Vec<FeParams>),
}

/// A case's label and parameters from its `[[dut.gains]]` table: `key=value` of every number
/// in it (a `plant` sub-table's too), in the table's order.
fn case_of(table: &toml::Table) -> CaseSpec {
    let mut params = Vec::new();
    let mut label = Vec::new();
    let mut visit = |k: &str, v: &toml::Value| {
        let x = match v {
            toml::Value::Integer(i) => Some(*i as f64),
            toml::Value::Float(f) => Some(*f),
            _ => None,
        };
        if let Some(x) = x {
            params.push(Metric::new(k, Some(x)));
            label.push(format!("{k}={x}"));
        } else if let toml::Value::Boolean(b) = v {
            label.push(format!("{k}={b}"));
        }
    };
    for (k, v) in table {
        match v {
            toml::Value::Table(t) if k == "plant" => {
                for (k, v) in t {
                    visit(k, v);
                }
            }
            v => visit(k, v),
        }
    }
    CaseSpec {
        label: if label.is_empty() {
            "defaults".into()
        } else {
            label.join(" ")
        },
        params,
    }
}

/// `base` with `over`'s keys replacing its own.
fn merged(base: &toml::Table, over: &toml::Table) -> toml::Table {
    let mut t = base.clone();
    for (k, v) in over {
        t.insert(k.clone(), v.clone());
    }
    t
}

/// One case of a scenario whose `[[dut.gains]]` tables are whole cases (the elbow, the CPM).
struct CaseTable {
    /// The table as written (for the case's label and parameters).
    written: toml::Table,
    /// `[plant_params]` with the table's `plant` sub-table over them.
    plant: toml::Table,
    /// The table without its `plant` sub-table: the controller's part.
    controller: toml::Table,
}

impl CaseTable {
    /// The entry's `plant` sub-table as written.
    fn plant_over(&self) -> toml::Table {
        match self.written.get("plant") {
            Some(toml::Value::Table(t)) => t.clone(),
            _ => toml::Table::new(),
        }
    }
}

/// The cases of `sc`, one empty case when it has no `[[dut.gains]]`.
fn case_tables(sc: &Scenario) -> Result<Vec<CaseTable>, DutError> {
    let tables: Vec<toml::Table> = if sc.gains.is_empty() {
        vec![toml::Table::new()]
    } else {
        sc.gains.clone()
    };
    tables
        .into_iter()
        .enumerate()
        .map(|(i, written)| {
            let mut t = written.clone();
            let plant_over = match t.remove("plant") {
                None => toml::Table::new(),
                Some(toml::Value::Table(p)) => p,
                Some(_) => {
                    return Err(DutError::Schema {
                        table: format!("dut.gains[{i}].plant"),
                        message: "must be a table of plant parameters".into(),
                    })
                }
            };
            Ok(CaseTable {
                plant: merged(&sc.plant_params, &plant_over),
                controller: t,
                written,
            })
        })
        .collect()
}

/// Checks everything a run needs: plant, parameters, gains, DBC.
pub fn compose(scenario: Scenario) -> Result<Composed, ComposeError> {
    let file = scenario.file.clone();
    let plant_err = |source: ParamError| ComposeError::Plant {
        file: file.clone(),
        source,
    };
    let dut_err = |source: DutError| ComposeError::Dut {
        file: file.clone(),
        source,
    };
    // A misspelt event would never occur, so forbidding it would pass a run in which the real
    // event happened: every name must be one the plant or the engine reports.
    let plant_events: &[&str] = match scenario.plant.as_str() {
        "servo" => hilbench_plants::servo::EVENTS,
        "elbow" => hilbench_plants::elbow::EVENTS,
        "cpm" => hilbench_plants::cpm::EVENTS,
        _ => &[],
    };
    for (i, kind) in scenario.grading.pass.forbid_events.iter().enumerate() {
        let known: Vec<&str> = plant_events
            .iter()
            .chain(hilbench_engine::EVENTS)
            .copied()
            .collect();
        if !PLANTS.contains(&scenario.plant.as_str()) || known.contains(&kind.as_str()) {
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
    let (shipped_name, shipped_text) = match scenario.plant.as_str() {
        "servo" => ("scenarios/servo/servo.dbc (shipped)", SERVO_DBC),
        "elbow" => ("scenarios/elbow/elbow.dbc (shipped)", ELBOW_DBC),
        "cpm" => ("scenarios/cpm/cpm.dbc (shipped)", CPM_DBC),
        _ => {
            return Err(ComposeError::UnknownPlant {
                file,
                plant: scenario.plant.clone(),
                allowed: PLANTS
                    .iter()
                    .map(|p| format!("\"{p}\""))
                    .collect::<Vec<_>>()
                    .join(", "),
            })
        }
    };
    let (dbc_file, dbc_text) = match &scenario.dbc {
        DbcSource::Default => (shipped_name.to_string(), shipped_text.to_string()),
        DbcSource::File { path, text } => (path.display().to_string(), text.clone()),
    };
    let dbc = Dbc::parse(&dbc_text).map_err(|source| ComposeError::Dbc {
        file: dbc_file.clone(),
        source,
    })?;
    let dbc_err = |source: DutError| ComposeError::Dut {
        file: dbc_file.clone(),
        source,
    };
    let (setup, cases) = match scenario.plant.as_str() {
        "servo" => {
            let plant = ServoParams::from_table(&scenario.plant_params).map_err(plant_err)?;
            let dut = Params::from_table(&scenario.dut_params).map_err(dut_err)?;
            let gains: Vec<Gains> = if scenario.gains.is_empty() {
                vec![Gains { kp: 2.0, ki: 0.8 }]
            } else {
                scenario
                    .gains
                    .iter()
                    .enumerate()
                    .map(|(i, t)| Gains::from_table(t, &format!("dut.gains[{i}]")))
                    .collect::<Result<_, _>>()
                    .map_err(dut_err)?
            };
            // Build one controller now so a DBC that lacks its messages fails before anything
            // runs.
            ServoPi::new(&dbc, gains[0], dut).map_err(dbc_err)?;
            let cases = gains
                .iter()
                .map(|g| CaseSpec {
                    label: format!("Kp={} Ki={}", g.kp, g.ki),
                    params: vec![Metric::new("kp", Some(g.kp)), Metric::new("ki", Some(g.ki))],
                })
                .collect();
            let plant = Box::new(plant);
            (Setup::Servo { plant, gains, dut }, cases)
        }
        "cpm" => {
            cpm_panel(&scenario).map_err(dut_err)?;
            let motion = MotionParams::from_table(&scenario.dut_params).map_err(dut_err)?;
            let tables = case_tables(&scenario).map_err(dut_err)?;
            let mut plants = Vec::with_capacity(tables.len());
            let mut gains = Vec::with_capacity(tables.len());
            for (i, c) in tables.iter().enumerate() {
                plants.push(CpmParams::from_table(&c.plant).map_err(|e| {
                    let base_ok = CpmParams::from_table(&scenario.plant_params).is_ok();
                    let over = c.plant_over();
                    match entry_error(
                        &e.to_string(),
                        &over,
                        base_ok,
                        "plant_params",
                        &format!("dut.gains[{i}].plant"),
                    ) {
                        Some(message) => ComposeError::InCase {
                            file: file.clone(),
                            message,
                        },
                        None => plant_err(e),
                    }
                })?);
                let g = NiGains::from_table(&c.controller, &format!("dut.gains[{i}]"))
                    .map_err(dut_err)?;
                g.validate(&format!("dut.gains[{i}]")).map_err(dut_err)?;
                gains.push(g);
            }
            CpmMotion::new(&dbc, &motion, &gains[0]).map_err(dbc_err)?;
            let cases = tables.iter().map(|c| case_of(&c.written)).collect();
            let motion = Box::new(motion);
            (
                Setup::Cpm {
                    plants,
                    gains,
                    motion,
                },
                cases,
            )
        }
        _ => {
            // Each `[[dut.gains]]` table is a case: its keys override `[dut.params]`, and its
            // `plant` sub-table overrides `[plant_params]`.
            let mut dut_params = scenario.dut_params.clone();
            let which = match dut_params.remove("controller") {
                None => "hybrid".to_string(),
                Some(toml::Value::String(s)) => s,
                Some(other) => other.to_string(),
            };
            let tables = case_tables(&scenario).map_err(dut_err)?;
            let mut plants = Vec::with_capacity(tables.len());
            let mut dut_tables = Vec::with_capacity(tables.len());
            for (i, c) in tables.iter().enumerate() {
                plants.push(ElbowParams::from_table(&c.plant).map_err(|e| {
                    let base_ok = ElbowParams::from_table(&scenario.plant_params).is_ok();
                    match entry_error(
                        &e.to_string(),
                        &c.plant_over(),
                        base_ok,
                        "plant_params",
                        &format!("dut.gains[{i}].plant"),
                    ) {
                        Some(message) => ComposeError::InCase {
                            file: file.clone(),
                            message,
                        },
                        None => plant_err(e),
                    }
                })?);
                dut_tables.push(merged(&dut_params, &c.controller));
            }
            // A controller table that fails only with a case's keys over `[dut.params]` is that
            // case's error.
            let case_err = |i: usize, e: DutError, base_ok: bool| match entry_error(
                &e.to_string(),
                &tables[i].controller,
                base_ok,
                "dut.params",
                &format!("dut.gains[{i}]"),
            ) {
                Some(message) => ComposeError::InCase {
                    file: file.clone(),
                    message,
                },
                None => dut_err(e),
            };
            let controller = match which.as_str() {
                "hybrid" => {
                    let base_ok = HybridParams::from_table(&dut_params).is_ok();
                    let ps = dut_tables
                        .iter()
                        .enumerate()
                        .map(|(i, t)| {
                            HybridParams::from_table(t).map_err(|e| case_err(i, e, base_ok))
                        })
                        .collect::<Result<Vec<_>, _>>()?;
                    ElbowHybrid::new(&dbc, &ps[0]).map_err(dbc_err)?;
                    ElbowController::Hybrid(ps)
                }
                "fe_only" => {
                    let base_ok = FeParams::from_table(&dut_params).is_ok();
                    let ps = dut_tables
                        .iter()
                        .enumerate()
                        .map(|(i, t)| FeParams::from_table(t).map_err(|e| case_err(i, e, base_ok)))
                        .collect::<Result<Vec<_>, _>>()?;
                    ElbowFe::new(&dbc, &ps[0]).map_err(dbc_err)?;
                    ElbowController::FeOnly(ps)
                }
                other => {
                    return Err(dut_err(DutError::Schema {
                        table: "dut.params.controller".into(),
                        message: format!(
                            "\"{other}\": allowed \"hybrid\" (Appendix A) or \"fe_only\" \
                             (section 3.3.2)"
                        ),
                    }))
                }
            };
            let cases = tables.iter().map(|c| case_of(&c.written)).collect();
            (Setup::Elbow { plants, controller }, cases)
        }
    };
    let composed = Composed {
        scenario,
        dbc,
        cases,
        setup,
        pacing: Pacing::Virtual,
        dut_choice: DutChoice::Reference,
    };
    // Before anything runs, and so in `validate` too: a scenario whose traces would not fit
    // in memory is refused here rather than aborting on an allocation.
    composed.check_memory(false)?;
    // What the run would refuse before its first step, refused now (so `validate` does too).
    let plant = composed
        .plant(0, composed.scenario.seed)
        .map_err(|message| ComposeError::Preflight {
            message: format!("{file}: {message}"),
            file: file.clone(),
        })?;
    hilbench_engine::run::preflight(
        &composed.scenario,
        &composed.dbc,
        &composed.cases,
        plant.as_ref(),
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
        // Every case's plant has the same probes. One that cannot be built fails the run
        // before its first trial; counting it as having none only makes the estimate smaller.
        let n_probes = self
            .plant(0, self.scenario.seed)
            .map_or(0, |p| p.probes().len());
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
    fn reference(&self, case: usize) -> Result<Box<dyn Controller>, String> {
        let e = |e: &dyn std::fmt::Display| e.to_string();
        let missing = || format!("no case {case}: the scenario has {}", self.cases.len());
        Ok(match &self.setup {
            Setup::Servo { gains, dut, .. } => {
                let g = *gains.get(case).ok_or_else(missing)?;
                Box::new(ServoPi::new(&self.dbc, g, *dut).map_err(|x| e(&x))?)
            }
            Setup::Elbow { controller, .. } => match controller {
                ElbowController::Hybrid(ps) => Box::new(
                    ElbowHybrid::new(&self.dbc, ps.get(case).ok_or_else(missing)?)
                        .map_err(|x| e(&x))?,
                ),
                ElbowController::FeOnly(ps) => Box::new(
                    ElbowFe::new(&self.dbc, ps.get(case).ok_or_else(missing)?)
                        .map_err(|x| e(&x))?,
                ),
            },
            Setup::Cpm { gains, motion, .. } => Box::new(
                CpmMotion::new(&self.dbc, motion, gains.get(case).ok_or_else(missing)?)
                    .map_err(|x| e(&x))?,
            ),
        })
    }

    /// A fresh plant of case `case` (an index into [`Composed::cases`]) for a trial seeded
    /// `seed`, with no controller: for driving the plant open-loop (`hilbench fit` replays a
    /// recording's commands through it).
    pub fn plant(&self, case: usize, seed: u64) -> Result<Box<dyn Plant>, String> {
        let e = |e: &dyn std::fmt::Display| e.to_string();
        let missing = || format!("no case {case}: the scenario has {}", self.cases.len());
        Ok(match &self.setup {
            Setup::Servo { plant, .. } => Box::new(Servo::new(plant, seed).map_err(|x| e(&x))?),
            Setup::Elbow { plants, .. } => Box::new(
                Elbow::new(plants.get(case).ok_or_else(missing)?, seed).map_err(|x| e(&x))?,
            ),
            Setup::Cpm { plants, .. } => {
                Box::new(Cpm::new(plants.get(case).ok_or_else(missing)?, seed).map_err(|x| e(&x))?)
            }
        })
    }

    /// The reference controller of case `case` (an index into [`Composed::cases`]) with its
    /// `kp` and/or `ki` replaced when given, and the label of the gains it runs with
    /// (`Kp=3 Ki=0.5`, as the case labels are written).
    pub fn controller(
        &self,
        case: usize,
        kp: Option<f64>,
        ki: Option<f64>,
    ) -> Result<(Box<dyn Controller>, String), String> {
        let Setup::Servo { gains, dut, .. } = &self.setup else {
            return Err(format!(
                "replacing gains is supported for the servo's PI only, not plant `{}`",
                self.scenario.plant
            ));
        };
        let g = gains
            .get(case)
            .ok_or_else(|| format!("no case {case}: the scenario has {}", gains.len()))?;
        let g = Gains {
            kp: kp.unwrap_or(g.kp),
            ki: ki.unwrap_or(g.ki),
        };
        let dut = ServoPi::new(&self.dbc, g, *dut).map_err(|e| e.to_string())?;
        Ok((Box::new(dut), format!("Kp={} Ki={}", g.kp, g.ki)))
    }

    /// Relabels every case for a controller that is not handed the cases' gains (`exec`,
    /// `socketcand`, `socketcan`): only each case's `plant` part applies, so the label and the
    /// parameters keep that part and say the gains are the controller's own. A report then
    /// never claims gains that were not used, nor sets a published row of those gains beside
    /// it.
    pub fn without_controller_gains(&mut self) {
        for (i, case) in self.cases.iter_mut().enumerate() {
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
            case.label = if c.params.is_empty() && t.is_empty() {
                "the controller's own gains".into()
            } else {
                format!("{} (the controller's own gains)", c.label)
            };
            case.params = c.params;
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
        fn keep<T>(v: &mut Vec<T>, i: usize) {
            let x = v.swap_remove(i);
            *v = vec![x];
        }
        match &mut self.setup {
            Setup::Servo { gains, .. } => keep(gains, index),
            Setup::Cpm { plants, gains, .. } => {
                keep(plants, index);
                keep(gains, index);
            }
            Setup::Elbow { plants, controller } => {
                keep(plants, index);
                match controller {
                    ElbowController::Hybrid(p) => keep(p, index),
                    ElbowController::FeOnly(p) => keep(p, index),
                }
            }
        }
        self.scenario.gains = match self.scenario.gains.get(index) {
            Some(g) => vec![g.clone()],
            None => Vec::new(),
        };
        Ok(())
    }

    /// The plant's default graded probes (ground truth, as the rig measures it), e.g. for plots.
    pub fn graded_probes(&self) -> (&'static str, &'static str) {
        self.plant(0, 0)
            .map(|p| p.graded_probes())
            .unwrap_or(("", ""))
    }

    /// Trials the run will have in all (every case × its trials).
    pub fn total_trials(&self) -> usize {
        self.cases.len() * hilbench_engine::run::trials_per_case(&self.scenario) as usize
    }
}
