//! The scenario schema: TOML in, a validated [`Scenario`] out.
//!
//! Parsing follows "parse, don't validate": [`RawScenario`] mirrors the file with
//! `deny_unknown_fields`, and [`Scenario::from_toml`] turns it into a [`Scenario`] whose existence
//! proves the ranges hold. Every error names the file and the field, and gives the allowed range.
//! Plant- and controller-specific tables (`[plant_params]`, `[[dut.gains]]`, `[dut.params]`) are
//! kept as TOML tables here and parsed by the plant and adapter crates, which report errors the
//! same way.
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

mod grading;
mod raw;
mod validate;

pub use grading::*;
pub use raw::*;
pub use validate::Files;
use validate::{calibration_params, valid_signal_name, Validator};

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
    /// Named harness signals (further references, front-panel inputs) in a fixed order.
    pub harness_signals: Vec<(String, Reference)>,
    /// The published table this scenario regenerates a part of.
    pub table: Option<TableSpec>,
    /// The file's text, kept for recordings and reproducers.
    pub source_text: String,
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
        Scenario::from_toml_with(&text, &file, &files)
    }

    /// Validates scenario text; `file` names it in errors and `dir` resolves relative paths.
    pub fn from_toml(text: &str, file: &str, dir: &Path) -> Result<Scenario, ScenarioError> {
        let read = |rel: &str| {
            let path = dir.join(rel);
            // Regular files of bounded size only: `bus.dbc = "/dev/zero"` or a FIFO is refused.
            let text = crate::files::read_text(&path);
            (path, text)
        };
        Scenario::from_toml_with(text, file, &read)
    }

    /// Validates scenario text, reading the files it names (DBC, trace, comparison) through
    /// `files`, which maps a path as written to the path it stands for and its contents. An
    /// embedded scenario serves its files from the binary this way.
    pub fn from_toml_with(
        text: &str,
        file: &str,
        files: &Files<'_>,
    ) -> Result<Scenario, ScenarioError> {
        let raw: RawScenario = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            file: file.into(),
            message: e.to_string().trim_end().to_string(),
        })?;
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
            Some(rel) => {
                let (path, text) = v.read(rel, "calibration")?;
                let shown = format!("{} (calibration in {file})", path.display());
                let (fitted, pass_variation) =
                    calibration_params(&text).map_err(|message| ScenarioError::Parse {
                        file: shown.clone(),
                        message,
                    })?;
                for (k, x) in fitted {
                    plant_params.entry(k).or_insert(x);
                }
                if raw_loop.pass_variation.is_none() {
                    raw_loop.pass_variation = pass_variation;
                }
                Some(path)
            }
        };
        let dbc = match raw.bus.dbc {
            None => DbcSource::Default,
            Some(p) => {
                let (path, text) = v.read(&p, "bus.dbc")?;
                DbcSource::File { path, text }
            }
        };
        let loop_period = v.secs_in(
            "loop_period.period_s",
            raw_loop.period_s.unwrap_or(0.005),
            0.000_01..=10.0,
        )?;
        let loop_phase = v.secs_in(
            "loop_period.phase_s",
            raw_loop.phase_s.unwrap_or(0.001),
            0.0..=10.0,
        )?;
        match raw_loop.jitter {
            Some(Jitter::Uniform { max_s }) if !(0.0..=1.0).contains(&max_s) => {
                return Err(v.invalid("loop_period.jitter.max_s", max_s, "0..=1 s"))
            }
            Some(Jitter::Normal { sd_s }) if !(0.0..=1.0).contains(&sd_s) => {
                return Err(v.invalid("loop_period.jitter.sd_s", sd_s, "0..=1 s"))
            }
            _ => {}
        }
        if let Some(pv) = raw_loop.pass_variation {
            let (field, value) = match pv {
                PassVariation::Uniform { max_s } => ("loop_period.pass_variation.max_s", max_s),
                PassVariation::Normal { sd_s } => ("loop_period.pass_variation.sd_s", sd_s),
            };
            // Positively: NaN fails.
            if !(value >= 0.0 && pv.bound_s() < loop_period.as_secs_f64()) {
                return Err(v.invalid(
                    field,
                    value,
                    "0 up to (not including) loop_period.period_s (3 sd_s for normal)",
                ));
            }
        }
        let trace_period = v.secs_in(
            "trace_period_s",
            raw.trace_period_s.unwrap_or(loop_period.as_secs_f64()),
            0.000_01..=10.0,
        )?;
        let g = raw.grading;
        let signal = match g.signal.as_deref() {
            None | Some("measured") => GradedSignal::Measured,
            Some("truth") => GradedSignal::Truth,
            Some(other) => {
                return Err(v.invalid(
                    "grading.signal",
                    format!("\"{other}\""),
                    "\"measured\" or \"truth\"",
                ))
            }
        };
        let mut grading = Grading {
            signal,
            band_frac: v.in_range("grading.band_pct", g.band_pct.unwrap_or(5.0), 0.01..=100.0)?
                / 100.0,
            steady_window_s: v.in_range(
                "grading.steady_window_s",
                g.steady_window_s.unwrap_or(1.0),
                0.001..=86_400.0,
            )?,
            stability_window_s: v.in_range(
                "grading.stability_window_s",
                g.stability_window_s.unwrap_or(3.0),
                0.01..=86_400.0,
            )?,
            oscillation_threshold: v.in_range(
                "grading.oscillation_threshold",
                g.oscillation_threshold.unwrap_or(2.0),
                0.0..=1e6,
            )?,
            pass: v.thresholds(g.pass)?,
            channels: Vec::new(),
            primary,
        };
        let mut harness_signals = Vec::new();
        for (name, r) in raw.references {
            let field = format!("references.{name}");
            if !valid_signal_name(&name) {
                return Err(v.invalid(
                    &field,
                    format!("\"{name}\""),
                    "a DBC signal name (letters, digits, _)",
                ));
            }
            match v.reference(r) {
                Ok(ReferencePlan::Single(r)) => harness_signals.push((name, r)),
                Ok(ReferencePlan::Sweep { .. }) => {
                    return Err(v.invalid(&field, "sweep", "a single reference (not a sweep)"))
                }
                Err(ScenarioError::Invalid {
                    file,
                    field: f,
                    value,
                    allowed,
                }) => {
                    return Err(ScenarioError::Invalid {
                        file,
                        field: f.replacen("reference", &field, 1),
                        value,
                        allowed,
                    })
                }
                Err(e) => return Err(e),
            }
        }
        // A reference that starts changing only after the run ends grades nothing (a table of
        // n/a): refused, naming the field.
        let starts =
            std::iter::once(("reference".to_string(), &reference)).filter_map(|(f, p)| match p {
                ReferencePlan::Single(r) => Some((f, r)),
                ReferencePlan::Sweep { .. } => None,
            });
        let named = harness_signals
            .iter()
            .map(|(n, r)| (format!("references.{n}"), r));
        for (field, r) in starts.chain(named) {
            if let Some((key, t)) = r.start_s() {
                if t >= duration.as_secs_f64() {
                    return Err(v.invalid(
                        &format!("{field}.{key}"),
                        t,
                        &format!(
                            "before duration_s ({duration_s} s): the reference would change only after the run"
                        ),
                    ));
                }
            }
        }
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
        let mut run_s = None;
        for (key, value) in raw.panel {
            let field = format!("panel.{key}");
            if !value.is_finite() {
                return Err(v.invalid(&field, value, "a finite number"));
            }
            if key == "run_s" {
                run_s = Some(v.in_range(&field, value, 0.0..=86_400.0)?);
            } else if !valid_signal_name(&key) || key == "run" {
                return Err(v.invalid(
                    &field,
                    "given",
                    "a signal name (letters, digits, _), not `run`",
                ));
            } else {
                harness_signals.push((format!("panel_{key}"), Reference::Constant { value }));
            }
        }
        if run_s.is_some() || harness_signals.iter().any(|(n, _)| n.starts_with("panel_")) {
            let r = match run_s {
                Some(t) => Reference::Step {
                    t_s: t,
                    from: 0.0,
                    to: 1.0,
                },
                None => Reference::Constant { value: 1.0 },
            };
            harness_signals.push(("panel_run".into(), r));
        }
        for (i, c) in g.channels.into_iter().enumerate() {
            let field = |f: &str| format!("grading.channels[{i}].{f}");
            let reference = match (c.reference, c.target, c.target_param) {
                (None, None, Some(p)) => ChannelReference::CaseParam(p),
                (Some(r), None, None) if r.starts_with("report_") => ChannelReference::Report(r),
                (Some(r), None, None) => {
                    if r != reference_signal && !harness_signals.iter().any(|(n, _)| *n == r) {
                        let mut known = vec![reference_signal.clone()];
                        known.extend(harness_signals.iter().map(|(n, _)| n.clone()));
                        return Err(v.invalid(
                            &field("reference"),
                            format!("\"{r}\""),
                            &format!("{} or a report_* signal", known.join(", ")),
                        ));
                    }
                    ChannelReference::Harness(r)
                }
                (None, Some(t), None) if t.is_finite() => ChannelReference::Target(t),
                _ => {
                    return Err(v.invalid(
                        &field("reference"),
                        "given",
                        "exactly one of `reference` (a signal name), `target` (a number) or \
                         `target_param` (a case parameter)",
                    ))
                }
            };
            let from_s = v.in_range(&field("from_s"), c.from_s.unwrap_or(0.0), 0.0..=86_400.0)?;
            let max_lag_s =
                v.in_range(&field("max_lag_s"), c.max_lag_s.unwrap_or(2.0), 0.0..=600.0)?;
            // Every limit a number in range: NaN would compare false and never fail.
            let p = &c.pass;
            for (name, value) in [
                ("max_abs_mean_error", p.max_abs_mean_error),
                ("max_error_sd", p.max_error_sd),
                ("max_abs_error", p.max_abs_error),
                ("max_precision", p.max_precision),
                ("max_lag_s", p.max_lag_s),
                ("max_abs_final_error", p.max_abs_final_error),
            ] {
                if let Some(x) = value {
                    v.in_range(&field(&format!("pass.{name}")), x, 0.0..=1e9)?;
                }
            }
            grading.channels.push(Channel {
                name: c.name,
                reference,
                probe: c.probe,
                derivative: c.derivative,
                remove_lag: c.remove_lag,
                max_lag_s,
                from_s,
                pass: c.pass,
                table: c.table,
            });
        }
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
        let as_text = |field: &str, x: toml::Value| match x {
            toml::Value::String(s) => Ok(s),
            toml::Value::Integer(i) => Ok(i.to_string()),
            toml::Value::Float(f) => Ok(f.to_string()),
            _ => Err(v.invalid(field, "given", "a number or a string")),
        };
        let table = match raw.table {
            None => None,
            Some(t) => Some(TableSpec {
                source: t.source,
                id: as_text("table.id", t.id)?,
                title: t.title,
                param: t.param.unwrap_or_else(|| t.condition.clone()),
                titles: t.titles.into_iter().collect(),
                condition: t.condition,
                value: t.value.map(|x| as_text("table.value", x)).transpose()?,
                published: match t.published {
                    None => None,
                    Some(p) => {
                        let (path, text) = v.read(&p, "table.published")?;
                        Some((path.display().to_string(), text))
                    }
                },
            }),
        };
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
            loop_period,
            loop_phase,
            jitter: raw_loop.jitter,
            pass_variation: raw_loop.pass_variation,
            plant_params,
            calibration,
            grading,
            trace_period,
            compare,
            watchdog,
            max_harness_stall,
            faults: raw.bus.faults,
            reference_signal,
            harness_signals,
            table,
            source_text: text.into(),
        })
    }

    /// Trial length for sweep point `f_hz` (lead-in plus settle and measured cycles).
    pub fn sweep_duration(t0_s: f64, settle: u32, measure: u32, f_hz: f64) -> SimTime {
        SimTime::from_secs_f64(t0_s + f64::from(settle + measure) / f_hz).unwrap_or(SimTime::MAX)
    }
}

#[cfg(test)]
mod tests;
