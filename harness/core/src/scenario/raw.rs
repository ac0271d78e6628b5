//! The file as written: serde mirrors of every table core defines, with `deny_unknown_fields`
//! (the top level's unknown keys are sorted out by [`super::Scenario::from_toml_with`]: a table
//! there is a section for its owner, anything else an error).

use super::*;

/// The file as written, without the sections core does not define. See the module docs for an
/// example.
#[derive(Debug, Deserialize)]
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
