//! A fit file: which `[plant_params]` are free within which bounds, the data they are fitted on,
//! and the data held out to validate them.
//!
//! ```toml
//! [fit]
//! description = "003: the servo's speed, amplifier and friction from Tables 7 and 8"
//! scenario = "step_datasheet.toml"      # the plant, its controller and grading
//! output = "servo_003.cal.toml"        # the [plant_params] overlay written
//! max_evaluations = 400                  # simulations of the data sets, at most
//!
//! [fit.free]                             # parameter = [min, max] or { min, max, start }
//! speed_factor = { min = 1.0, max = 6.0, start = 1.0 }
//! full_drive_us = [10.0, 200.0]
//!
//! [fit.scale]                            # floor of a metric's cost scale (its resolution),
//! rise_time_s = 0.005                    # by name, or by the part after a channel's name
//! error_sd = 0.1                         # (every `<channel>.error_sd`)
//!
//! [[fit.data]]                           # fitted on
//! file = "data/003_table8_i05.csv"
//! label = "003 Table 8, I = 0.5"
//!
//! [[validate]]                           # held out; `scenario` defaults to fit.scenario
//! file = "data/003_table10.csv"
//! scenario = "triangle.toml"
//! seeds = [2014, 1, 2, 3]                # optional: each figure the mean over these base
//!                                        # seeds' runs (a summary table only)
//! ```
//!
//! `seeds` is for figures of few trials whose sampling spread rivals the parameters' effect
//! (000's precision across 3 trials): a fit to one seed fits that seed's draw. Each seed runs
//! the set's cases once; the cost is the set's figures averaged over them.
//!
//! A data file is either a summary table (`p1,…,metric,mean,sd`, the rows matched to the
//! scenario's cases by their parameters, as `[compare]` files are) or a recording: CSV (`t_s`
//! first; see [`super::data::Recording`]), a candump `-L` log (`*.log`) or an MCAP recording
//! (`*.mcap`, its first trial), the last two decoded with the scenario's DBC (every signal named
//! as a plant input is a command, every one named as a plant output a measurement).

use super::data::{Data, Recording};
use hilbench_core::result::Comparison;
use hilbench_core::scenario::Scenario;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What is wrong with a fit file; every message names the file and the field.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    /// Unreadable or not TOML of the right shape.
    #[error("{file}: {message}")]
    Parse {
        /// The fit file (or the data file).
        file: String,
        /// What is wrong.
        message: String,
    },
    /// A field outside its allowed range.
    #[error("{file}: field `{field}` = {value}: allowed {allowed}")]
    Invalid {
        /// The fit file.
        file: String,
        /// The field, e.g. `fit.free.speed_factor`.
        field: String,
        /// The value given.
        value: String,
        /// The allowed range or set.
        allowed: String,
    },
    /// A scenario the fit names.
    #[error("{file}: {field}: {source}")]
    Scenario {
        /// The fit file.
        file: String,
        /// The field that names it.
        field: String,
        /// Cause.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    fit: RawFit,
    #[serde(default)]
    validate: Vec<RawData>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFit {
    #[serde(default)]
    description: String,
    scenario: String,
    output: String,
    max_evaluations: Option<i64>,
    trials: Option<i64>,
    free: BTreeMap<String, RawBound>,
    #[serde(default)]
    scale: BTreeMap<String, f64>,
    data: Vec<RawData>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum RawBound {
    Pair(Vec<f64>),
    Full {
        min: f64,
        max: f64,
        start: Option<f64>,
    },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawData {
    file: String,
    label: Option<String>,
    scenario: Option<String>,
    seeds: Option<Vec<i64>>,
}

/// The one free parameter that is not a `[plant_params]` entry: the largest change of one
/// pass of the controller's loop, `[loop_period] pass_variation = { kind = "uniform", max_s }`
/// (000 Figure 46: a loop with no timer interrupt, whose passes vary in length). It is the
/// rig's, not the plant's, but only the rig's data can give it.
pub const PASS_VARIATION: &str = "loop_period.pass_variation_max_s";

/// Sets the free parameter `name` to `x` in `sc`: the pass variation, or a plant parameter.
pub fn apply(sc: &mut Scenario, name: &str, x: f64) {
    if name == PASS_VARIATION {
        sc.pass_variation = Some(hilbench_core::scenario::PassVariation::Uniform { max_s: x });
    } else {
        sc.plant_params
            .insert(name.to_string(), toml::Value::Float(x));
    }
}

/// A free parameter and its bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct Free {
    /// Its name in `[plant_params]`.
    pub name: String,
    /// Lower bound.
    pub min: f64,
    /// Upper bound.
    pub max: f64,
    /// Where the search starts.
    pub start: f64,
}

impl Free {
    /// The value at `u` of the way from `min` to `max` (`u` clamped to 0..=1).
    pub fn at(&self, u: f64) -> f64 {
        self.min + (self.max - self.min) * u.clamp(0.0, 1.0)
    }

    /// How far `x` is from `min` towards `max`, 0..=1.
    pub fn unit(&self, x: f64) -> f64 {
        ((x - self.min) / (self.max - self.min)).clamp(0.0, 1.0)
    }
}

/// One data set: a file, what it is, and the scenario it is simulated with.
#[derive(Debug)]
pub struct Dataset {
    /// For reports, e.g. `003 Table 8, I = 0.5`.
    pub label: String,
    /// The file as named in the fit file, relative to it.
    pub file: String,
    /// The scenario (plant, controller, grading) it is simulated with.
    pub scenario: Scenario,
    /// The scenario's file as named in the fit file.
    pub scenario_file: String,
    /// The figures or the recording.
    pub data: Data,
    /// Base seeds to run a summary table's cases with, each figure the mean over them
    /// (`seeds = [...]`); empty: the scenario's own seed, once. Figures of a few trials (000's
    /// precision across 3) vary from seed to seed as much as with the parameters, and a fit to
    /// one seed fits that seed's draw.
    pub seeds: Vec<u64>,
}

/// A parsed, checked fit file.
#[derive(Debug)]
pub struct FitSpec {
    /// The fit file.
    pub file: String,
    /// What is fitted and why.
    pub description: String,
    /// The free parameters, in name order.
    pub free: Vec<Free>,
    /// The data fitted on.
    pub fit: Vec<Dataset>,
    /// The data held out.
    pub validate: Vec<Dataset>,
    /// Where the overlay is written.
    pub output: PathBuf,
    /// The output as named in the fit file.
    pub output_name: String,
    /// Evaluations of the whole fit data, at most.
    pub max_evaluations: u32,
    /// Floors of each metric's cost scale.
    pub scale: BTreeMap<String, f64>,
}

/// Loads a scenario as the fit sees it: a calibration it names that is the fit's own output
/// reads as empty (no fitted values), so a fit never depends on what it wrote last time, and
/// runs where that file does not exist yet. The free parameters are set on top in any case.
fn load_scenario(
    path: &Path,
    output: &Path,
) -> Result<Scenario, hilbench_core::scenario::ScenarioError> {
    // The same file: same name in the same (existing) directory; the file itself may not exist.
    let canon_dir = |p: &Path| p.parent().and_then(|d| d.canonicalize().ok());
    let same = |p: &Path| p.file_name() == output.file_name() && canon_dir(p) == canon_dir(output);
    Scenario::load_with(path, &|p| {
        if same(p) {
            Ok("[plant_params]\n".to_string())
        } else {
            hilbench_core::files::read_text(p)
        }
    })
}

/// Reads a regular file of at most [`hilbench_core::files::MAX_INPUT_BYTES`], as every input
/// is read ([`hilbench_core::files::read_text`]).
pub fn read_text(path: &Path) -> Result<String, String> {
    hilbench_core::files::read_text(path).map_err(|e| e.to_string())
}

impl FitSpec {
    /// Reads and checks the fit file at `path`, and every scenario and data file it names.
    pub fn load(path: &Path) -> Result<FitSpec, SpecError> {
        let file = path.display().to_string();
        let text = read_text(path).map_err(|message| SpecError::Parse {
            file: file.clone(),
            message,
        })?;
        let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        Self::parse(&text, &file, &dir)
    }

    /// Parses fit-file text; relative paths are taken from `dir`.
    pub fn parse(text: &str, file: &str, dir: &Path) -> Result<FitSpec, SpecError> {
        let raw: RawSpec = toml::from_str(text).map_err(|e| SpecError::Parse {
            file: file.into(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let invalid = |field: &str, value: String, allowed: &str| SpecError::Invalid {
            file: file.into(),
            field: field.into(),
            value,
            allowed: allowed.into(),
        };
        if raw.fit.free.is_empty() {
            return Err(invalid(
                "fit.free",
                "{}".into(),
                "at least one plant parameter with its bounds, e.g. `friction_frac = [0, 0.2]`",
            ));
        }
        let mut free = Vec::new();
        for (name, b) in raw.fit.free {
            let field = format!("fit.free.{name}");
            let (min, max, start) = match b {
                RawBound::Pair(v) if v.len() == 2 => (v[0], v[1], None),
                RawBound::Pair(v) => {
                    return Err(invalid(
                        &field,
                        format!("{v:?}"),
                        "[min, max] or { min, max, start }",
                    ))
                }
                RawBound::Full { min, max, start } => (min, max, start),
            };
            if !(min.is_finite() && max.is_finite() && min < max) {
                return Err(invalid(
                    &field,
                    format!("[{min}, {max}]"),
                    "finite bounds with min < max",
                ));
            }
            if name.starts_with("loop_period.") && name != PASS_VARIATION {
                return Err(invalid(
                    &field,
                    name.clone(),
                    &format!("`{PASS_VARIATION}`, the one [loop_period] setting a fit can free"),
                ));
            }
            if name == PASS_VARIATION && min < 0.0 {
                return Err(invalid(
                    &field,
                    format!("[{min}, {max}]"),
                    "bounds of 0 s or more (the largest change of one pass)",
                ));
            }
            let start = start.unwrap_or(0.5 * (min + max));
            if !(min..=max).contains(&start) {
                return Err(invalid(
                    &format!("{field}.start"),
                    start.to_string(),
                    &format!("{min}..={max} (the bounds)"),
                ));
            }
            free.push(Free {
                name,
                min,
                max,
                start,
            });
        }
        for (metric, s) in &raw.fit.scale {
            if !(s.is_finite() && *s > 0.0) {
                return Err(invalid(
                    &format!("fit.scale.{metric}"),
                    s.to_string(),
                    "a positive number (the metric's resolution)",
                ));
            }
        }
        let max_evaluations = match raw.fit.max_evaluations {
            None => 400,
            Some(n) if (10..=100_000).contains(&n) => n as u32,
            Some(n) => return Err(invalid("fit.max_evaluations", n.to_string(), "10..=100000")),
        };
        let trials = match raw.fit.trials {
            None => None,
            Some(n) if (1..=100_000).contains(&n) => Some(n as u32),
            Some(n) => return Err(invalid("fit.trials", n.to_string(), "1..=100000")),
        };
        if raw.fit.data.is_empty() {
            return Err(invalid(
                "fit.data",
                "[]".into(),
                "at least one data set to fit on",
            ));
        }
        let output = dir.join(&raw.fit.output);
        let load = |d: RawData, field: String| -> Result<Dataset, SpecError> {
            let scenario_file = d.scenario.unwrap_or_else(|| raw.fit.scenario.clone());
            let mut scenario = load_scenario(&dir.join(&scenario_file), &output).map_err(|e| {
                SpecError::Scenario {
                    file: file.into(),
                    field: format!("{field}.scenario"),
                    source: Box::new(e),
                }
            })?;
            if let Some(t) = trials {
                scenario.trials = t;
            }
            let path = dir.join(&d.file);
            let shown = format!("{} ({field}.file in {file})", path.display());
            let parse_err = |message| SpecError::Parse {
                file: shown.clone(),
                message,
            };
            let data = load_data(&path, &scenario).map_err(parse_err)?;
            if let Data::Recording(r) = &data {
                check_recording(r, &scenario).map_err(|message| SpecError::Parse {
                    file: shown,
                    message,
                })?;
            }
            let seeds = match d.seeds {
                None => Vec::new(),
                Some(seeds) => {
                    let field = format!("{field}.seeds");
                    if matches!(data, Data::Recording(_)) {
                        return Err(invalid(
                            &field,
                            format!("{seeds:?}"),
                            "no seeds for a recording (it is replayed once, open loop)",
                        ));
                    }
                    if seeds.is_empty() || seeds.len() > 64 {
                        return Err(invalid(&field, format!("{seeds:?}"), "1 to 64 seeds"));
                    }
                    let mut out: Vec<u64> = Vec::with_capacity(seeds.len());
                    for &x in &seeds {
                        let Ok(x) = u64::try_from(x) else {
                            return Err(invalid(&field, x.to_string(), "seeds of 0 or more"));
                        };
                        if out.contains(&x) {
                            return Err(invalid(
                                &field,
                                format!("{seeds:?}"),
                                "each seed once (a repeated seed repeats its runs)",
                            ));
                        }
                        out.push(x);
                    }
                    out
                }
            };
            Ok(Dataset {
                label: d.label.unwrap_or_else(|| d.file.clone()),
                file: d.file,
                scenario,
                scenario_file,
                data,
                seeds,
            })
        };
        let fit = raw
            .fit
            .data
            .into_iter()
            .enumerate()
            .map(|(i, d)| load(d, format!("fit.data[{i}]")))
            .collect::<Result<Vec<_>, _>>()?;
        let validate = raw
            .validate
            .into_iter()
            .enumerate()
            .map(|(i, d)| load(d, format!("validate[{i}]")))
            .collect::<Result<Vec<_>, _>>()?;
        // Every free parameter must be one the plant knows, and every start value valid: build
        // each data set's plant once at the start point.
        for (i, d) in fit.iter().chain(&validate).enumerate() {
            let mut sc = d.scenario.clone();
            for f in &free {
                if f.name == PASS_VARIATION && f.max >= sc.loop_period.as_secs_f64() {
                    return Err(invalid(
                        &format!("fit.free.{}", f.name),
                        format!("[{}, {}]", f.min, f.max),
                        &format!(
                            "a max under {}'s loop_period.period_s ({} s)",
                            d.scenario_file,
                            sc.loop_period.as_secs_f64()
                        ),
                    ));
                }
                apply(&mut sc, &f.name, f.start);
            }
            let composed = crate::compose::compose(sc).map_err(|e| SpecError::Scenario {
                file: file.into(),
                field: format!(
                    "fit.free (applied to {}, the scenario of data set {i})",
                    d.scenario_file
                ),
                source: Box::new(e),
            })?;
            if let Data::Summary(table) = &d.data {
                if let Some(message) = unmatched_rows(table, &composed.cases) {
                    return Err(SpecError::Parse {
                        file: format!("{} (data set {i} of {file})", d.file),
                        message,
                    });
                }
            }
        }
        Ok(FitSpec {
            file: file.into(),
            description: raw.fit.description,
            free,
            fit,
            validate,
            output: dir.join(&raw.fit.output),
            output_name: raw.fit.output,
            max_evaluations,
            scale: raw.fit.scale,
        })
    }
}

/// A data file: a bus recording (`*.mcap`, or a candump `-L` log: `*.log`, or text whose first
/// line starts with `(`) decoded with the scenario's DBC, or CSV (a recording or a summary table).
fn load_data(path: &Path, sc: &Scenario) -> Result<Data, String> {
    let is_mcap = path.extension().is_some_and(|x| x == "mcap");
    let text = if is_mcap {
        String::new()
    } else {
        read_text(path)?
    };
    let is_candump =
        path.extension().is_some_and(|x| x == "log") || text.trim_start().starts_with('(');
    if !is_mcap && !is_candump {
        return Data::parse(&text);
    }
    let composed = crate::compose::compose(sc.clone()).map_err(|e| e.to_string())?;
    let plant = composed.plant(0, 0)?;
    let names: Vec<&str> = plant
        .inputs()
        .iter()
        .chain(plant.outputs())
        .map(|s| s.name)
        .collect();
    let frames = if is_mcap {
        let bytes = hilbench_core::files::read_limited(path, hilbench_core::files::MAX_INPUT_BYTES)
            .map_err(|e| e.to_string())?;
        let rec =
            hilbench_engine::replay::parse_recording(&bytes, path).map_err(|e| e.to_string())?;
        let trial = rec.trials.first().ok_or("the recording holds no trial")?;
        trial
            .frames
            .iter()
            .map(|(t, _, f)| (t.as_secs_f64(), *f))
            .collect()
    } else {
        super::data::parse_candump(&text)?
    };
    Recording::from_frames(&frames, &composed.dbc, &|n| names.contains(&n)).map(Data::Recording)
}

/// A recording's columns must be the plant's inputs, outputs and probes.
fn check_recording(r: &Recording, sc: &Scenario) -> Result<(), String> {
    let composed = crate::compose::compose(sc.clone()).map_err(|e| e.to_string())?;
    let plant = composed.plant(0, 0)?;
    let inputs: Vec<&str> = plant.inputs().iter().map(|s| s.name).collect();
    let probes: Vec<&str> = plant
        .probes()
        .iter()
        .chain(plant.outputs())
        .map(|s| s.name)
        .collect();
    let mut commands = 0;
    let mut measured = 0;
    for name in &r.columns {
        if inputs.contains(&name.as_str()) {
            commands += 1;
        } else if probes.contains(&name.as_str()) {
            measured += 1;
        } else {
            return Err(format!(
                "column `{name}` is neither an input of plant `{}` ({}) nor one of its outputs \
                 or probes ({})",
                plant.name(),
                inputs.join(", "),
                probes.join(", ")
            ));
        }
    }
    if commands == 0 || measured == 0 {
        return Err(format!(
            "a recording needs at least one command column (an input of plant `{}`: {}) and one \
             measured column (an output or a probe: {}); it has {commands} and {measured}",
            plant.name(),
            inputs.join(", "),
            probes.join(", ")
        ));
    }
    Ok(())
}

/// A summary table's rows that match no case of `sc`, as a message, or `None`.
pub fn unmatched_rows(table: &Comparison, cases: &[hilbench_engine::CaseSpec]) -> Option<String> {
    let bad: Vec<String> = table
        .rows
        .iter()
        .filter(|row| {
            !cases
                .iter()
                .any(|c| super::objective::matches(&row.params, &c.params))
        })
        .map(|row| {
            row.params
                .iter()
                .map(|m| format!("{}={}", m.name, m.value.unwrap_or(f64::NAN)))
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect();
    if bad.is_empty() {
        None
    } else {
        Some(format!(
            "rows for {} match no case of the scenario (its cases: {})",
            bad.join("; "),
            cases
                .iter()
                .map(|c| c.label.as_str())
                .collect::<Vec<_>>()
                .join("; ")
        ))
    }
}
