//! The scenario schema: TOML in, a validated [`Scenario`] out.
//!
//! Parsing follows "parse, don't validate": [`RawScenario`] mirrors the file with
//! `deny_unknown_fields`, and [`Scenario::from_toml`] turns it into a [`Scenario`] whose existence
//! proves the ranges hold. Every error names the file and the field, and gives the allowed range.
//! Plant- and controller-specific tables (`[plant_params]`, `[[dut.gains]]`, `[dut.params]`) are
//! kept as TOML tables here and parsed by the plant and adapter crates, which report errors the
//! same way; so are the top-level sections that belong to a rig or a report
//! ([`Scenario::sections`]).
//!
//! ```toml
//! name = "servo-step"
//! plant = "servo"
//! duration_s = 15.0
//! trials = 10
//! seed = 2014
//!
//! [reference]
//! kind = "step"
//! t_s = 1.0
//! from = 0.0
//! to = 90.0
//!
//! [[dut.gains]]
//! kp = 2.0
//! ki = 0.5
//! ```

mod build;
mod grading;
mod raw;
mod validate;

use build::parse_raw;
pub use build::{TOP_LEVEL_FIELDS, TOP_LEVEL_TABLES};
pub use grading::*;
pub use raw::*;
pub use validate::valid_signal_name;
pub use validate::Files;
use validate::Validator;

use crate::reference::{parse_trace_csv, Reference};
use crate::time::SimTime;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Why a scenario was refused.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file (or a file it names) could not be read.
    #[error("{file}: cannot read: {source}")]
    Read {
        /// The file.
        file: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The TOML does not match the schema (toml's message names the line and the field).
    #[error("{file}: {message}")]
    Parse {
        /// The file.
        file: String,
        /// What the parser said.
        message: String,
    },
    /// A field is out of its allowed range.
    #[error("{file}: field `{field}` = {value}: allowed {allowed}")]
    Invalid {
        /// The file.
        file: String,
        /// Dotted path of the field, e.g. `grading.band_pct`.
        field: String,
        /// The value given.
        value: String,
        /// The allowed range or set.
        allowed: String,
    },
}

/// A validated scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Name.
    pub name: String,
    /// Description.
    pub description: String,
    /// The file it came from (for messages), or `<embedded>`.
    pub file: String,
    /// Plant name.
    pub plant: String,
    /// Trial length (single-reference scenarios).
    pub duration: SimTime,
    /// Trials per gain set.
    pub trials: u32,
    /// Base seed.
    pub seed: u64,
    /// Reference plan.
    pub reference: ReferencePlan,
    /// DUT kind.
    pub dut_kind: String,
    /// Gain sets (empty: the controller's defaults).
    pub gains: Vec<toml::Table>,
    /// Other DUT parameters.
    pub dut_params: toml::Table,
    /// `[dut.avr]`, for the AVR adapter.
    pub dut_avr: Option<toml::Table>,
    /// Bus bit rate, bit/s.
    pub bitrate: u32,
    /// Bus description.
    pub dbc: DbcSource,
    /// Controller loop period.
    pub loop_period: SimTime,
    /// First wake-up offset.
    pub loop_phase: SimTime,
    /// Wake-up latency.
    pub jitter: Option<Jitter>,
    /// Variation of each pass's length, accumulating (000 Figure 46).
    pub pass_variation: Option<PassVariation>,
    /// Plant overrides: the file's `[plant_params]` over its calibration's.
    pub plant_params: toml::Table,
    /// The calibration file the plant parameters came from (as the scenario's file reader
    /// resolved it).
    pub calibration: Option<PathBuf>,
    /// Grading.
    pub grading: Grading,
    /// Trace period.
    pub trace_period: SimTime,
    /// Published figures to print beside the run's.
    pub compare: Option<crate::result::Comparison>,
    /// Command watchdog timeout (`None`: off).
    pub watchdog: Option<SimTime>,
    /// Real time: the harness's own lateness past which a trial ends as a harness overrun.
    pub max_harness_stall: SimTime,
    /// Bus faults to inject, validated (ids and nodes are resolved against the DBC when run).
    pub faults: Vec<crate::faults::FaultSpec>,
    /// The DBC signal that carries the reference.
    pub reference_signal: String,
    /// Named harness signals in a fixed order: the `[references]`, then what the rig's own
    /// sections add (the CPM's front-panel inputs, when the rig sets the scenario up).
    pub harness_signals: Vec<(String, Reference)>,
    /// The file's top-level tables that core does not define, by name, for their owners: a
    /// rig's (the CPM's `[panel]`) or a report's (`hilbench tables`' `[table]`). Core does not
    /// check them; `hilbench_cli::compose` refuses a section that nobody owns.
    pub sections: std::collections::BTreeMap<String, toml::Table>,
    /// The file's text, kept for recordings and reproducers.
    pub source_text: String,
    /// The directory the file's relative paths resolve against (its own, or the one its
    /// loader gave), for the owners of [`Scenario::sections`] that name files; `None` for a
    /// scenario whose files its loader serves ([`Scenario::from_toml_with`]: an embedded one).
    pub dir: Option<PathBuf>,
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        Scenario::load_with(path, &crate::files::read_text)
    }

    /// [`Scenario::load`], reading the files the scenario names (DBC, calibration, trace,
    /// comparison), each by its resolved path, through `read` (the scenario file itself is
    /// read as `load` reads it). `hilbench fit` serves its own output as an empty calibration
    /// this way.
    pub fn load_with(
        path: &Path,
        read: &dyn Fn(&Path) -> std::io::Result<String>,
    ) -> Result<Scenario, ScenarioError> {
        let file = path.display().to_string();
        let text = crate::files::read_text(path).map_err(|source| ScenarioError::Read {
            file: file.clone(),
            source,
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let files = |rel: &str| {
            let path = dir.join(rel);
            let text = read(&path);
            (path, text)
        };
        let mut sc = Scenario::from_toml_with(&text, &file, &files)?;
        sc.dir = Some(dir.to_path_buf());
        Ok(sc)
    }

    /// Validates scenario text; `file` names it in errors and `dir` resolves relative paths.
    pub fn from_toml(text: &str, file: &str, dir: &Path) -> Result<Scenario, ScenarioError> {
        let read = |rel: &str| {
            let path = dir.join(rel);
            // Regular files of bounded size only: `bus.dbc = "/dev/zero"` or a FIFO is refused.
            let text = crate::files::read_text(&path);
            (path, text)
        };
        let mut sc = Scenario::from_toml_with(text, file, &read)?;
        sc.dir = Some(dir.to_path_buf());
        Ok(sc)
    }

    /// Validates scenario text, reading the files it names (DBC, trace, comparison) through
    /// `files`, which maps a path as written to the path it stands for and its contents. An
    /// embedded scenario serves its files from the binary this way.
    ///
    /// Top-level tables core does not define are kept, unchecked, in [`Scenario::sections`] for
    /// their owners (a rig's `[panel]`, the tables report's `[table]`); any other unknown key is
    /// refused here.
    pub fn from_toml_with(
        text: &str,
        file: &str,
        files: &Files<'_>,
    ) -> Result<Scenario, ScenarioError> {
        let (raw, sections) = parse_raw(text, file)?;
        let v = Validator { file, files };
        let trials = v.in_range("trials", raw.trials, 1..=100_000)? as u32;
        let primary = raw.reference.is_some() && raw.grading.primary.unwrap_or(true);
        let reference = match raw.reference {
            Some(r) => v.reference(r)?,
            None if raw.grading.channels.is_empty() => {
                return Err(v.invalid(
                    "reference",
                    "missing",
                    "a [reference], or [[grading.channels]] to grade instead",
                ))
            }
            None => ReferencePlan::Single(Reference::Constant { value: 0.0 }),
        };
        let duration_s = match (&reference, raw.duration_s) {
            (ReferencePlan::Sweep { .. }, d) => d.unwrap_or(1.0),
            (_, Some(d)) => d,
            (_, None) => {
                return Err(v.invalid("duration_s", "missing", "a duration in 0.01..=86400 s"))
            }
        };
        let duration = v.secs_in("duration_s", duration_s, 0.01..=86_400.0)?;
        let bitrate = raw.bus.bitrate.unwrap_or(500_000);
        if !(10_000..=1_000_000).contains(&bitrate) {
            return Err(v.invalid("bus.bitrate", bitrate, "10000..=1000000 bit/s"));
        }
        for (i, f) in raw.bus.faults.iter().enumerate() {
            f.validate().map_err(|(field, allowed)| {
                v.invalid(&format!("bus.faults[{i}].{field}"), "given", &allowed)
            })?;
        }
        let mut plant_params = raw.plant_params;
        let mut raw_loop = raw.loop_period;
        let calibration = match &raw.calibration {
            None => None,
            Some(rel) => Some(v.calibration(rel, &mut plant_params, &mut raw_loop)?),
        };
        let dbc = match raw.bus.dbc {
            None => DbcSource::Default,
            Some(p) => {
                let (path, text) = v.read(&p, "bus.dbc")?;
                DbcSource::File { path, text }
            }
        };
        let timing = v.timing(&raw_loop, raw.trace_period_s)?;
        let mut grading = v.grading(&raw.grading, primary)?;
        let harness_signals = v.harness_signals(raw.references, &reference, duration)?;
        let reference_signal = raw
            .reference_signal
            .unwrap_or_else(|| "setpoint_deg".to_string());
        if !valid_signal_name(&reference_signal)
            || harness_signals.iter().any(|(n, _)| *n == reference_signal)
        {
            return Err(v.invalid(
                "reference_signal",
                format!("\"{reference_signal}\""),
                "a DBC signal name (letters, digits, _) not also in [references]",
            ));
        }
        grading.channels = v.channels(raw.grading.channels)?;
        if raw.dut.kind != "reference" {
            return Err(v.invalid(
                "dut.kind",
                format!("\"{}\"", raw.dut.kind),
                "\"reference\" (the plant's in-process reference controller)",
            ));
        }
        let compare = match raw.compare {
            None => None,
            Some(c) => {
                let (path, text) = v.read(&c.file, "compare.file")?;
                let shown = format!("{} (compare.file in {file})", path.display());
                let cmp =
                    crate::result::Comparison::parse_csv(&c.label, &text).map_err(|message| {
                        ScenarioError::Parse {
                            file: shown,
                            message,
                        }
                    })?;
                Some(cmp)
            }
        };
        let watchdog_s = v.in_range(
            "watchdog.timeout_s",
            raw.watchdog.timeout_s.unwrap_or(0.1),
            0.0..=3600.0,
        )?;
        let watchdog = SimTime::from_secs_f64(watchdog_s).filter(|t| *t > SimTime::ZERO);
        // Half the watchdog's timeout: a stall that long is caught before the watchdog could
        // see "no command" for it. 50 ms (half the default timeout) with the watchdog off.
        let default_stall = watchdog.map_or(0.05, |w| w.as_secs_f64() / 2.0);
        let stall_s = v.in_range(
            "realtime.max_harness_stall_s",
            raw.realtime.max_harness_stall_s.unwrap_or(default_stall),
            1e-4..=10.0,
        )?;
        let max_harness_stall = SimTime::from_secs_f64(stall_s).unwrap_or(SimTime::ZERO);
        Ok(Scenario {
            name: raw.name,
            description: raw.description,
            file: file.into(),
            plant: raw.plant,
            duration,
            trials,
            seed: raw.seed,
            reference,
            dut_kind: raw.dut.kind,
            gains: raw.dut.gains,
            dut_params: raw.dut.params,
            dut_avr: raw.dut.avr,
            bitrate,
            dbc,
            loop_period: timing.loop_period,
            loop_phase: timing.loop_phase,
            jitter: raw_loop.jitter,
            pass_variation: raw_loop.pass_variation,
            plant_params,
            calibration,
            grading,
            trace_period: timing.trace_period,
            compare,
            watchdog,
            max_harness_stall,
            faults: raw.bus.faults,
            reference_signal,
            harness_signals,
            sections,
            source_text: text.into(),
            dir: None,
        })
    }

    /// Trial length for sweep point `f_hz` (lead-in plus settle and measured cycles).
    pub fn sweep_duration(t0_s: f64, settle: u32, measure: u32, f_hz: f64) -> SimTime {
        SimTime::from_secs_f64(t0_s + f64::from(settle + measure) / f_hz).unwrap_or(SimTime::MAX)
    }
}

#[cfg(test)]
mod tests;
