//! What the grader is told: the validated grading, reference and DBC choices.

use super::*;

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
