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

/// The file as written. See the module docs for an example.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScenario {
    /// Scenario name, used in reports.
    pub name: String,
    /// What the scenario exercises and why; cites its source.
    #[serde(default)]
    pub description: String,
    /// Plant name: `servo`.
    pub plant: String,
    /// Length of each trial, s (not used by sweeps, whose length follows from their cycles).
    pub duration_s: Option<f64>,
    /// Trials per gain set (1..=100000). Signed here so a negative count gets a range message.
    #[serde(default = "one")]
    pub trials: i64,
    /// Base seed; trial k of a run uses a seed derived from this and k.
    #[serde(default)]
    pub seed: u64,
    /// What the controller is asked to follow, graded with the plant's default probes. A
    /// scenario graded only on `[[grading.channels]]` (whose controller takes its trajectory
    /// from the front panel, say) may leave it out.
    pub reference: Option<RawReference>,
    /// The DBC signal that carries `[reference]` (default `setpoint_deg`), e.g.
    /// `fe_setpoint_deg` on the elbow.
    pub reference_signal: Option<String>,
    /// Further references the harness publishes, by DBC signal name (a two-axis rig's second
    /// angle, e.g. `[references.ps_setpoint_deg]`). Single references only (no sweeps).
    #[serde(default)]
    pub references: std::collections::BTreeMap<String, RawReference>,
    /// Front-panel inputs the harness publishes as `panel_<key>` signals (constants), e.g.
    /// `speed_deg_per_min = 750`; the key `run_s` makes `panel_run` step from 0 to 1 at that
    /// time (the operator pressing run), otherwise `panel_run` is 1 throughout.
    #[serde(default)]
    pub panel: std::collections::BTreeMap<String, f64>,
    /// The controller under test.
    #[serde(default)]
    pub dut: RawDut,
    /// The simulated bus.
    #[serde(default)]
    pub bus: RawBus,
    /// When the controller wakes.
    #[serde(default)]
    pub loop_period: RawLoop,
    /// Plant parameter overrides, parsed by the plant (see its docs for fields and sources).
    #[serde(default)]
    pub plant_params: toml::Table,
    /// A calibration written by `hilbench fit` (a file whose `[plant_params]` holds fitted
    /// values, beside their bounds and the data they were fitted on). Its values apply under
    /// this file's own `[plant_params]`: a key given here wins.
    pub calibration: Option<String>,
    /// Metrics and pass/fail thresholds.
    #[serde(default)]
    pub grading: RawGrading,
    /// Period of the recorded time series, s (default: the loop period).
    pub trace_period_s: Option<f64>,
    /// Published figures to print beside the run's.
    pub compare: Option<RawCompare>,
    /// The harness's command watchdog.
    #[serde(default)]
    pub watchdog: RawWatchdog,
    /// Real-time runs (`--realtime`): what the harness tolerates of its own lateness.
    #[serde(default)]
    pub realtime: RawRealtime,
    /// The published table this scenario regenerates a part of (`hilbench tables`).
    pub table: Option<RawTable>,
}

/// `[table]` as written: which published table, and which of its columns, this scenario's
/// cases regenerate.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTable {
    /// The document, e.g. `000 Appendix B`.
    pub source: String,
    /// The table's number or name in it, e.g. `3`.
    pub id: toml::Value,
    /// Its heading.
    #[serde(default)]
    pub title: String,
    /// What its columns vary, e.g. `triceps_load_lb`.
    pub condition: String,
    /// This scenario's column when it has one case (`-90`, `"20s_period"`); without it, each
    /// case's parameter named `condition` is its column.
    pub value: Option<toml::Value>,
    /// The published figures (CSV in `000_appendix_b.csv`'s format), relative to the scenario.
    pub published: Option<String>,
    /// The case parameter whose value is each case's column, when not named `condition`
    /// (e.g. `triceps_load_lbf` for the condition `triceps_load_lb`).
    pub param: Option<String>,
    /// Headings of the other tables this scenario's channels fill (`table = "2"`), by id.
    #[serde(default)]
    pub titles: std::collections::BTreeMap<String, String>,
}

/// A validated `[table]`.
#[derive(Clone, Debug, PartialEq)]
pub struct TableSpec {
    /// The document.
    pub source: String,
    /// The table's id, as text.
    pub id: String,
    /// Its heading.
    pub title: String,
    /// What its columns vary.
    pub condition: String,
    /// This scenario's column, as text, when fixed.
    pub value: Option<String>,
    /// The published figures: (path as shown, CSV text).
    pub published: Option<(String, String)>,
    /// The case parameter that gives each case's column.
    pub param: String,
    /// Headings of the other tables its channels fill, by id.
    pub titles: Vec<(String, String)>,
}

/// `[watchdog]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawWatchdog {
    /// Longest time without a valid command from the controller before the harness stops the
    /// actuators and ends the trial, s (default 0.1: twenty 200 Hz loop periods; 0 turns it off).
    pub timeout_s: Option<f64>,
}

/// `[realtime]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRealtime {
    /// In a real-time run, the most the harness may reach an event after its wall-clock time
    /// before the trial ends as a harness overrun (an environment error, exit 1), s. Default:
    /// half the watchdog's timeout (50 ms for the default 0.1 s; 50 ms with the watchdog off),
    /// so a stall of the harness is caught before the watchdog could blame the controller.
    pub max_harness_stall_s: Option<f64>,
}

/// `[compare]` as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCompare {
    /// CSV `params…,metric,mean,sd`, relative to the scenario file.
    pub file: String,
    /// Row label in reports, e.g. `003 Table 8`.
    pub label: String,
}

fn one() -> i64 {
    1
}

/// `[reference]` as written.
#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RawReference {
    /// See [`Reference::Constant`].
    Constant {
        /// The value.
        value: f64,
    },
    /// See [`Reference::Step`].
    Step {
        /// Step instant, s.
        t_s: f64,
        /// Before.
        from: f64,
        /// After.
        to: f64,
    },
    /// See [`Reference::Triangle`].
    Triangle {
        /// Start, s.
        t0_s: f64,
        /// Low value.
        low: f64,
        /// High value.
        high: f64,
        /// Rise duration, s.
        rise_s: f64,
        /// Fall duration, s.
        fall_s: f64,
        /// Cycles.
        cycles: u32,
    },
    /// See [`Reference::Sine`].
    Sine {
        /// Mean.
        offset: f64,
        /// Amplitude.
        amplitude: f64,
        /// Frequency, Hz.
        freq_hz: f64,
        /// Start, s.
        #[serde(default)]
        t0_s: f64,
        /// Phase at the start, degrees (default 0).
        #[serde(default)]
        phase_deg: f64,
        /// Periods to run (default: for ever).
        cycles: Option<f64>,
    },
    /// A two-column CSV `t_s,value` (path relative to the scenario file).
    Trace {
        /// The CSV file.
        file: String,
    },
    /// Stepped sines for the closed-loop frequency response: one trial per frequency.
    Sweep {
        /// Mean, deg.
        offset: f64,
        /// Amplitude, deg (small enough that the actuator does not slew-limit).
        amplitude: f64,
        /// Frequencies, Hz.
        frequencies_hz: Vec<f64>,
        /// Cycles run before measuring (transient).
        settle_cycles: u32,
        /// Cycles measured.
        measure_cycles: u32,
        /// Time at the offset before the sine starts, s.
        #[serde(default)]
        t0_s: f64,
    },
}

/// `[dut]` as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDut {
    /// `reference`: the plant's in-process reference controller.
    #[serde(default = "reference_kind")]
    pub kind: String,
    /// Gain sets; each is run with every trial (parsed by the controller).
    #[serde(default)]
    pub gains: Vec<toml::Table>,
    /// Other controller parameters (parsed by the controller).
    #[serde(default)]
    pub params: toml::Table,
    /// `[dut.avr]`: the MCU and pin map for `--dut avr:FIRMWARE.elf` (parsed by that adapter;
    /// other controllers ignore it).
    #[serde(default)]
    pub avr: Option<toml::Table>,
}

impl Default for RawDut {
    fn default() -> Self {
        RawDut {
            kind: reference_kind(),
            gains: Vec::new(),
            params: toml::Table::new(),
            avr: None,
        }
    }
}

fn reference_kind() -> String {
    "reference".into()
}

/// `[bus]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBus {
    /// Bit rate, bit/s (default 500000).
    pub bitrate: Option<u32>,
    /// DBC file relative to the scenario (default: the plant's shipped DBC).
    pub dbc: Option<String>,
    /// Faults to inject (`[[bus.faults]]`, see [`crate::faults::FaultSpec`]).
    #[serde(default)]
    pub faults: Vec<crate::faults::FaultSpec>,
}

/// `[loop_period]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLoop {
    /// Nominal period, s (default 0.005: the 200 Hz of 003 section 6.2).
    pub period_s: Option<f64>,
    /// Offset of the first wake-up, s (default 0.001).
    pub phase_s: Option<f64>,
    /// Wake-up latency added to each nominal wake-up.
    pub jitter: Option<Jitter>,
    /// Variation of each pass's length that carries over to every later pass (a loop without
    /// a timer interrupt, 000 Figure 46).
    pub pass_variation: Option<PassVariation>,
}

/// Wake-up latency of the controller's loop: added to each nominal wake-up time (it never
/// accumulates, as with a periodic timer; a wake-up is never early).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Jitter {
    /// Latency uniform in `[0, max_s]`.
    Uniform {
        /// Largest latency, s.
        max_s: f64,
    },
    /// Latency `|N(0, sd_s)|` (half-normal).
    Normal {
        /// SD of the underlying normal, s.
        sd_s: f64,
    },
}

/// How much each pass of a controller loop that runs its passes back to back, with no timer
/// interrupt, differs from its nominal length (000 section 4.4, Figure 46: "the time it took for
/// the system to sample the inputs, compute the appropriate control signals, and then output
/// those signals to the actuators varied"). Each pass after the first lasts its nominal length
/// (the period plus the controller's reported overrun) plus a draw from the trial's seed, and
/// the next pass starts when it ends, so the differences accumulate: unlike [`Jitter`], the
/// schedule drifts, and trials with different seeds differ by their loop timing. Draws are
/// bounded (`max_s`, or ±3 `sd_s`) below the period so a pass never has a negative length.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PassVariation {
    /// Each pass longer or shorter by a draw uniform in `[−max_s, max_s]`.
    Uniform {
        /// Largest change of one pass, s (less than the period).
        max_s: f64,
    },
    /// Each pass longer or shorter by a draw `N(0, sd_s)` clipped to ±3 `sd_s`.
    Normal {
        /// SD of one pass's change, s (3 `sd_s` less than the period).
        sd_s: f64,
    },
}

impl PassVariation {
    /// The largest change of one pass, s.
    pub fn bound_s(&self) -> f64 {
        match *self {
            PassVariation::Uniform { max_s } => max_s,
            PassVariation::Normal { sd_s } => 3.0 * sd_s,
        }
    }
}

/// `[grading]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGrading {
    /// `measured` (the rig's own sensor, as the theses graded) or `truth` (default `measured`).
    pub signal: Option<String>,
    /// Settling band, % of the step size (default 5, as 003 section 3.2).
    pub band_pct: Option<f64>,
    /// Steady-state averaging window at the end of a trial, s (default 1).
    pub steady_window_s: Option<f64>,
    /// Window at the end of a trial judged for instability, s (default 3).
    pub stability_window_s: Option<f64>,
    /// Half peak-to-peak of the ground-truth error above which the end window counts as
    /// oscillating, deg (default 2).
    pub oscillation_threshold: Option<f64>,
    /// Pass/fail thresholds, each optional.
    #[serde(default)]
    pub pass: Thresholds,
    /// Further graded channels (000 section 4.1's per-variable metrics), each against its own
    /// reference.
    #[serde(default)]
    pub channels: Vec<RawChannel>,
    /// Grade `[reference]` on the plant's default probes with the step or tracking metrics and
    /// the stability verdict (default true when there is a `[reference]`); false grades the
    /// channels only.
    pub primary: Option<bool>,
}

/// `[[grading.channels]]` as written: one controlled variable graded as 000 section 4.1 does.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawChannel {
    /// Name in reports, e.g. `fe_displacement_deg`.
    pub name: String,
    /// What it should follow: `setpoint_deg`, a `[references]` or `panel_*` name, or a
    /// controller's `report_*` signal. Give this or `target`.
    pub reference: Option<String>,
    /// A constant it should hold (a load setpoint).
    pub target: Option<f64>,
    /// Hold the value of this case parameter (a `[[dut.gains]]` key such as
    /// `triceps_load_lbf`), which differs from case to case.
    pub target_param: Option<String>,
    /// The published table this channel's rows belong to, when not `[table].id`.
    pub table: Option<String>,
    /// What is graded: a plant probe (the rig's sensor reading or the ground truth) or a
    /// controller's `report_*` signal.
    pub probe: String,
    /// Grade the time derivatives of reference and measurement (an angular velocity against
    /// the commanded one), by central differences.
    #[serde(default)]
    pub derivative: bool,
    /// Remove the cross-correlation lag before the error statistics (000 section 4.1).
    #[serde(default)]
    pub remove_lag: bool,
    /// The largest lag searched, s (default 2). Keep it under half the reference's period: a
    /// periodic reference correlates as well one period away.
    pub max_lag_s: Option<f64>,
    /// Graded from this time on, s (default 0).
    pub from_s: Option<f64>,
    /// Pass/fail limits on this channel, each optional.
    #[serde(default)]
    pub pass: ChannelThresholds,
}

/// Limits on one graded channel (000 section 4.1: the goal is mean, SD and precision under 1°
/// for the held degree of freedom).
#[derive(Clone, Debug, Default, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelThresholds {
    /// Largest |mean error|.
    pub max_abs_mean_error: Option<f64>,
    /// Largest error standard deviation.
    pub max_error_sd: Option<f64>,
    /// Largest maximum absolute error.
    pub max_abs_error: Option<f64>,
    /// Largest precision (per-sample SD across the trials, averaged): a case-level check.
    pub max_precision: Option<f64>,
    /// Largest lag, s.
    pub max_lag_s: Option<f64>,
    /// Largest |error| at the last sample (e.g. cycles completed minus cycles asked).
    pub max_abs_final_error: Option<f64>,
}

/// What a graded channel follows.
#[derive(Clone, Debug, PartialEq)]
pub enum ChannelReference {
    /// A published harness signal (`setpoint_deg`, a named reference, a panel input), by name.
    Harness(String),
    /// A controller-reported signal (`report_*`), by name.
    Report(String),
    /// A constant.
    Target(f64),
    /// A case parameter's value, by name.
    CaseParam(String),
}

/// A validated graded channel.
#[derive(Clone, Debug, PartialEq)]
pub struct Channel {
    /// Name in reports.
    pub name: String,
    /// What it follows.
    pub reference: ChannelReference,
    /// The plant probe or controller report graded.
    pub probe: String,
    /// Grade derivatives.
    pub derivative: bool,
    /// Remove the lag first.
    pub remove_lag: bool,
    /// The largest lag searched, s.
    pub max_lag_s: f64,
    /// Graded from, s.
    pub from_s: f64,
    /// Limits.
    pub pass: ChannelThresholds,
    /// The published table its rows belong to, when not the scenario's.
    pub table: Option<String>,
}

/// Pass/fail thresholds; a trial passes when every threshold given holds.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Thresholds {
    /// Largest overshoot, % of the step.
    pub max_overshoot_pct: Option<f64>,
    /// Largest rise time, s.
    pub max_rise_time_s: Option<f64>,
    /// Largest settling time, s.
    pub max_settling_time_s: Option<f64>,
    /// Largest steady-state error, deg.
    pub max_steady_state_error_deg: Option<f64>,
    /// Largest mean absolute tracking error, deg.
    pub max_mean_abs_error_deg: Option<f64>,
    /// Largest maximum absolute tracking error, deg.
    pub max_max_abs_error_deg: Option<f64>,
    /// Smallest closed-loop -3 dB bandwidth, Hz.
    pub min_bandwidth_hz: Option<f64>,
    /// The trial must end stable (default true).
    pub require_stable: Option<bool>,
    /// Plant events that fail a trial (safety: `cable_slack`, `load_overload`,
    /// `load_cell_damage`, `limit_switch`, `plc_latch`…); each is a check `events.<kind> <= 0`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub forbid_events: Vec<String>,
}

/// What the controller follows in each trial.
#[derive(Clone, Debug, PartialEq)]
pub enum ReferencePlan {
    /// One reference for every trial.
    Single(Reference),
    /// One sine per frequency; see [`RawReference::Sweep`].
    Sweep {
        /// Mean, deg.
        offset: f64,
        /// Amplitude, deg.
        amplitude: f64,
        /// Frequencies, Hz, ascending.
        frequencies_hz: Vec<f64>,
        /// Transient cycles.
        settle_cycles: u32,
        /// Measured cycles.
        measure_cycles: u32,
        /// Lead-in, s.
        t0_s: f64,
    },
}

/// Which signal the metrics are computed on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GradedSignal {
    /// The rig's sensor as the controller reads it (spikes, quantisation, backlash included).
    Measured,
    /// Ground truth from the plant.
    Truth,
}

/// Grading settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Grading {
    /// Signal the step and tracking metrics use.
    pub signal: GradedSignal,
    /// Settling band as a fraction of the step.
    pub band_frac: f64,
    /// Steady-state window, s.
    pub steady_window_s: f64,
    /// Instability window, s.
    pub stability_window_s: f64,
    /// Oscillation threshold, deg.
    pub oscillation_threshold: f64,
    /// Thresholds.
    pub pass: Thresholds,
    /// Further graded channels.
    pub channels: Vec<Channel>,
    /// The scenario has a `[reference]`, graded on the plant's default probes with the step or
    /// tracking metrics and the stability verdict (false: channels only).
    pub primary: bool,
}

/// Where the bus description comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum DbcSource {
    /// The plant's shipped DBC.
    Default,
    /// A file the scenario names, with its text.
    File {
        /// Path as resolved.
        path: PathBuf,
        /// Contents.
        text: String,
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

fn valid_signal_name(s: &str) -> bool {
    !s.is_empty()
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !s.starts_with(|c: char| c.is_ascii_digit())
}

/// Maps a path as a scenario writes it to the path it stands for and that file's contents.
pub type Files<'a> = dyn Fn(&str) -> (PathBuf, std::io::Result<String>) + 'a;

struct Validator<'a> {
    file: &'a str,
    files: &'a Files<'a>,
}

impl Validator<'_> {
    fn invalid(&self, field: &str, value: impl ToString, allowed: &str) -> ScenarioError {
        ScenarioError::Invalid {
            file: self.file.into(),
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }

    /// `Ok(x)` when `r` contains `x` (so NaN fails), else the error naming `field` and `r`.
    fn in_range<T: PartialOrd + std::fmt::Display + Copy>(
        &self,
        field: &str,
        x: T,
        r: std::ops::RangeInclusive<T>,
    ) -> Result<T, ScenarioError> {
        if r.contains(&x) {
            Ok(x)
        } else {
            Err(self.invalid(field, x, &format!("{}..={}", r.start(), r.end())))
        }
    }

    fn secs_in(
        &self,
        field: &str,
        x: f64,
        r: std::ops::RangeInclusive<f64>,
    ) -> Result<SimTime, ScenarioError> {
        let s = self.in_range(field, x, r.clone())?;
        SimTime::from_secs_f64(s)
            .ok_or_else(|| self.invalid(field, x, &format!("{}..={} s", r.start(), r.end())))
    }

    /// Reads the file `rel` that field `field` names.
    fn read(&self, rel: &str, field: &str) -> Result<(PathBuf, String), ScenarioError> {
        let (path, text) = (self.files)(rel);
        let text = text.map_err(|source| ScenarioError::Read {
            file: format!("{} ({field} in {})", path.display(), self.file),
            source,
        })?;
        Ok((path, text))
    }

    fn reference(&self, raw: RawReference) -> Result<ReferencePlan, ScenarioError> {
        let single = |r: Reference| -> Result<ReferencePlan, ScenarioError> {
            r.check().map_err(|(f, allowed)| {
                self.invalid(&format!("reference.{f}"), "given", &allowed)
            })?;
            Ok(ReferencePlan::Single(r))
        };
        match raw {
            RawReference::Constant { value } => single(Reference::Constant { value }),
            RawReference::Step { t_s, from, to } => single(Reference::Step { t_s, from, to }),
            RawReference::Triangle {
                t0_s,
                low,
                high,
                rise_s,
                fall_s,
                cycles,
            } => single(Reference::Triangle {
                t0_s,
                low,
                high,
                rise_s,
                fall_s,
                cycles,
            }),
            RawReference::Sine {
                offset,
                amplitude,
                freq_hz,
                t0_s,
                phase_deg,
                cycles,
            } => single(Reference::Sine {
                offset,
                amplitude,
                freq_hz,
                t0_s,
                phase_deg,
                cycles,
            }),
            RawReference::Trace { file } => {
                let (path, text) = self.read(&file, "reference.file")?;
                let r = parse_trace_csv(&text).map_err(|message| ScenarioError::Parse {
                    file: format!("{} (reference.file in {})", path.display(), self.file),
                    message,
                })?;
                Ok(ReferencePlan::Single(r))
            }
            RawReference::Sweep {
                offset,
                amplitude,
                mut frequencies_hz,
                settle_cycles,
                measure_cycles,
                t0_s,
            } => {
                if frequencies_hz.is_empty() {
                    return Err(self.invalid(
                        "reference.frequencies_hz",
                        "[]",
                        "at least one frequency",
                    ));
                }
                for f in &frequencies_hz {
                    self.in_range("reference.frequencies_hz", *f, 0.001..=1000.0)?;
                }
                frequencies_hz.sort_by(f64::total_cmp);
                self.in_range("reference.amplitude", amplitude, 1e-6..=1e6)?;
                self.in_range("reference.offset", offset, -1e6..=1e6)?;
                self.in_range("reference.t0_s", t0_s, 0.0..=3600.0)?;
                self.in_range(
                    "reference.measure_cycles",
                    i64::from(measure_cycles),
                    1..=10_000,
                )?;
                self.in_range(
                    "reference.settle_cycles",
                    i64::from(settle_cycles),
                    0..=10_000,
                )?;
                Ok(ReferencePlan::Sweep {
                    offset,
                    amplitude,
                    frequencies_hz,
                    settle_cycles,
                    measure_cycles,
                    t0_s,
                })
            }
        }
    }

    fn thresholds(&self, t: Thresholds) -> Result<Thresholds, ScenarioError> {
        let fields = [
            ("grading.pass.max_overshoot_pct", t.max_overshoot_pct),
            ("grading.pass.max_rise_time_s", t.max_rise_time_s),
            ("grading.pass.max_settling_time_s", t.max_settling_time_s),
            (
                "grading.pass.max_steady_state_error_deg",
                t.max_steady_state_error_deg,
            ),
            (
                "grading.pass.max_mean_abs_error_deg",
                t.max_mean_abs_error_deg,
            ),
            (
                "grading.pass.max_max_abs_error_deg",
                t.max_max_abs_error_deg,
            ),
            ("grading.pass.min_bandwidth_hz", t.min_bandwidth_hz),
        ];
        for (name, value) in fields {
            if let Some(x) = value {
                self.in_range(name, x, 0.0..=1e9)?;
            }
        }
        Ok(t)
    }
}

/// The `[plant_params]` of a calibration file written by `hilbench fit`; its other tables
/// (`[calibration]`, `[bounds]`, …) are provenance for readers and are not checked here.
fn calibration_params(text: &str) -> Result<(toml::Table, Option<PassVariation>), String> {
    let mut doc: toml::Table =
        toml::from_str(text).map_err(|e| e.to_string().trim_end().to_string())?;
    let pass_variation = match doc.remove("loop_period") {
        None => None,
        Some(v) => {
            // Only what `hilbench fit` can free: the pass variation (000 Figure 46).
            #[derive(Deserialize)]
            #[serde(deny_unknown_fields)]
            struct CalLoop {
                pass_variation: PassVariation,
            }
            let l = CalLoop::deserialize(v).map_err(|e| {
                format!(
                    "[loop_period]: {} (a calibration sets only `pass_variation` there)",
                    e.to_string().trim_end()
                )
            })?;
            Some(l.pass_variation)
        }
    };
    match doc.remove("plant_params") {
        Some(toml::Value::Table(t)) => Ok((t, pass_variation)),
        Some(_) => Err("`plant_params` must be a table".into()),
        None if pass_variation.is_some() => Ok((toml::Table::new(), pass_variation)),
        None => {
            Err("no [plant_params] table: a calibration file holds the fitted values there".into())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STEP: &str = r#"
name = "t"
plant = "servo"
duration_s = 15.0
trials = 3
[reference]
kind = "step"
t_s = 1.0
from = 0.0
to = 90.0
"#;

    fn parse(text: &str) -> Result<Scenario, ScenarioError> {
        Scenario::from_toml(text, "test.toml", Path::new("."))
    }

    #[test]
    fn named_references_and_panel_inputs_become_harness_signals_in_a_fixed_order() {
        let s = parse(&format!(
            "{STEP}\n[references.ps_setpoint_deg]\nkind = \"constant\"\nvalue = -90.0\n\
             [panel]\nspeed_deg_per_min = 750\nrun_s = 2.0\n"
        ))
        .expect("valid");
        let names: Vec<&str> = s.harness_signals.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            ["ps_setpoint_deg", "panel_speed_deg_per_min", "panel_run"]
        );
        assert_eq!(s.harness_signals[0].1.value(5.0), -90.0);
        assert_eq!(s.harness_signals[1].1.value(0.0), 750.0);
        // The operator presses run at 2 s.
        assert_eq!(s.harness_signals[2].1.value(1.99), 0.0);
        assert_eq!(s.harness_signals[2].1.value(2.0), 1.0);
    }

    #[test]
    fn a_bad_named_reference_or_channel_names_its_field() {
        let e = parse(&format!(
            "{STEP}\n[references.ps]\nkind = \"sine\"\noffset = 0.0\namplitude = 1.0\n\
             freq_hz = -1.0\nt0_s = 0.0\n"
        ))
        .expect_err("negative frequency");
        assert!(e.to_string().contains("references.ps.freq_hz"), "{e}");
        let e = parse(&format!(
            "{STEP}\n[[grading.channels]]\nname = \"fe\"\nreference = \"nope\"\nprobe = \"x\"\n"
        ))
        .expect_err("unknown reference");
        let m = e.to_string();
        assert!(
            m.contains("grading.channels[0].reference") && m.contains("setpoint_deg"),
            "{m}"
        );
        let e = parse(&format!(
            "{STEP}\n[[grading.channels]]\nname = \"fe\"\nreference = \"setpoint_deg\"\n\
             target = 1.0\nprobe = \"x\"\n"
        ))
        .expect_err("both");
        assert!(e.to_string().contains("exactly one of"), "{e}");
        let ok = parse(&format!(
            "{STEP}\n[[grading.channels]]\nname = \"triceps_load_lb\"\ntarget = 8.0\n\
             probe = \"x\"\nfrom_s = 5.0\n[grading.channels.pass]\nmax_error_sd = 1.0\n"
        ))
        .expect("valid");
        let c = &ok.grading.channels[0];
        assert_eq!(c.reference, ChannelReference::Target(8.0));
        assert_eq!(c.from_s, 5.0);
        assert_eq!(c.pass.max_error_sd, Some(1.0));
    }

    #[test]
    fn pass_variation_is_parsed_and_bounded_below_the_period() {
        let with = |v: &str| parse(&format!("{STEP}\n[loop_period]\nperiod_s = 0.04\n{v}\n"));
        let s = with("pass_variation = { kind = \"uniform\", max_s = 0.005 }").expect("valid");
        assert_eq!(
            s.pass_variation,
            Some(PassVariation::Uniform { max_s: 0.005 })
        );
        assert_eq!(parse(STEP).expect("valid").pass_variation, None);
        let s =
            with("[loop_period.pass_variation]\nkind = \"normal\"\nsd_s = 0.003").expect("valid");
        assert_eq!(
            s.pass_variation,
            Some(PassVariation::Normal { sd_s: 0.003 })
        );
        for bad in [
            "pass_variation = { kind = \"uniform\", max_s = 0.04 }",
            "pass_variation = { kind = \"uniform\", max_s = -0.001 }",
            "pass_variation = { kind = \"uniform\", max_s = nan }",
            "pass_variation = { kind = \"normal\", sd_s = 0.014 }",
        ] {
            let e = with(bad).expect_err(bad);
            assert!(e.to_string().contains("loop_period.pass_variation."), "{e}");
        }
        let e = with("pass_variation = { kind = \"uniform\", max = 0.001 }").expect_err("unknown");
        assert!(e.to_string().contains("max"), "{e}");
    }

    #[test]
    fn minimal_step_has_defaults() {
        let s = parse(STEP).expect("valid");
        assert_eq!(s.trials, 3);
        assert_eq!(s.bitrate, 500_000);
        assert_eq!(s.loop_period, SimTime::from_millis(5));
        assert_eq!(s.trace_period, SimTime::from_millis(5));
        assert_eq!(s.grading.band_frac, 0.05);
        assert_eq!(s.grading.signal, GradedSignal::Measured);
    }

    #[test]
    fn unknown_field_is_named_with_its_line() {
        let e = parse(&format!("{STEP}\ncolour = 3\n")).expect_err("unknown field");
        let m = e.to_string();
        assert!(m.starts_with("test.toml:"), "{m}");
        assert!(m.contains("colour"), "{m}");
        assert!(m.contains("line"), "{m}");
    }

    #[test]
    fn negative_trials_names_field_and_range() {
        let e = parse(&STEP.replace("trials = 3", "trials = -2")).expect_err("negative");
        let m = e.to_string();
        assert!(m.contains("`trials`") && m.contains("1..=100000"), "{m}");
    }

    #[test]
    fn nan_threshold_and_bad_band_are_refused() {
        let e = parse(&format!("{STEP}\n[grading]\nband_pct = nan\n")).expect_err("nan");
        assert!(e.to_string().contains("grading.band_pct"), "{e}");
        let e = parse(&format!(
            "{STEP}\n[grading.pass]\nmax_overshoot_pct = -1.0\n"
        ))
        .expect_err("neg");
        assert!(
            e.to_string().contains("grading.pass.max_overshoot_pct"),
            "{e}"
        );
    }

    #[test]
    fn missing_trace_file_names_both_files() {
        let text = STEP.replace(
            "kind = \"step\"\nt_s = 1.0\nfrom = 0.0\nto = 90.0",
            "kind = \"trace\"\nfile = \"nope.csv\"",
        );
        let e = parse(&text).expect_err("missing");
        let m = e.to_string();
        assert!(m.contains("nope.csv") && m.contains("test.toml"), "{m}");
    }

    #[test]
    fn sweep_sorts_frequencies_and_needs_no_duration() {
        let text = r#"
name = "sweep"
plant = "servo"
[reference]
kind = "sweep"
offset = 45.0
amplitude = 5.0
frequencies_hz = [4.0, 1.0, 2.0]
settle_cycles = 2
measure_cycles = 4
"#;
        let s = parse(text).expect("valid");
        match s.reference {
            ReferencePlan::Sweep { frequencies_hz, .. } => {
                assert_eq!(frequencies_hz, [1.0, 2.0, 4.0])
            }
            other => panic!("expected a sweep, got {other:?}"),
        }
    }

    #[test]
    fn a_calibration_gives_plant_params_and_the_pass_variation_under_the_scenario_s_own() {
        let cal = "[plant_params]\nspeed_factor = 2.5\n[loop_period]\n\
                   pass_variation = { kind = \"uniform\", max_s = 0.0015 }\n";
        let with = |text: &str, cal: &'static str| {
            let read = move |rel: &str| {
                let p = PathBuf::from(rel);
                if rel == "c.cal.toml" {
                    (p, Ok(cal.to_string()))
                } else {
                    (p, Err(std::io::Error::from(std::io::ErrorKind::NotFound)))
                }
            };
            Scenario::from_toml_with(text, "t.toml", &read)
        };
        let base = format!("calibration = \"c.cal.toml\"\n{STEP}");
        let s = with(&base, cal).expect("valid");
        assert_eq!(s.plant_params["speed_factor"].as_float(), Some(2.5));
        assert_eq!(
            s.pass_variation,
            Some(PassVariation::Uniform { max_s: 0.0015 })
        );
        // The scenario's own settings win over the calibration's.
        let own = format!(
            "{base}[plant_params]\nspeed_factor = 1.0\n[loop_period]\n\
             pass_variation = {{ kind = \"normal\", sd_s = 0.0001 }}\n"
        );
        let s = with(&own, cal).expect("valid");
        assert_eq!(s.plant_params["speed_factor"].as_float(), Some(1.0));
        assert_eq!(
            s.pass_variation,
            Some(PassVariation::Normal { sd_s: 0.0001 })
        );
        // A calibration's [loop_period] holds the pass variation only, and is checked like the
        // scenario's own (here: more than the 5 ms default period).
        let e =
            with(&base, "[plant_params]\n[loop_period]\nperiod_s = 0.01\n").expect_err("period");
        assert!(
            e.to_string().contains("c.cal.toml") && e.to_string().contains("pass_variation"),
            "{e}"
        );
        let e = with(
            &base,
            "[loop_period]\npass_variation = { kind = \"uniform\", max_s = 0.006 }\n",
        )
        .expect_err("too long");
        assert!(
            e.to_string().contains("loop_period.pass_variation.max_s"),
            "{e}"
        );
    }
}
