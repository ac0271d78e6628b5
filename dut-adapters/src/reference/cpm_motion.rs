//! The knee CPM's motion controller of Parsons 2010 (002): a National Instruments PCI-7340 running
//! its PID servo loop on the motor encoder, a reference move that finds the reverse limit switch
//! and zeroes the encoder there, and position-velocity-time (PVT) contour moves computed from the
//! LabVIEW front panel's inputs so that the knee turns at a constant angular velocity.
//!
//! # The NI PID, in NI's units (so Tables 4 and 5 mean what they meant)
//!
//! Per PID sample n (period T_s), with the trajectory position r and the encoder position x in
//! counts and e = r − x (NI-Motion help, "PID Loop Descriptions"; NI 7350 user manual, App. A):
//!
//! ```text
//! P  = Kp · e(n)                                    DAC LSB per count of error
//! Σ  = Σ + e(n), clamped to ±256·Ilim               "scaled by dividing by 256 prior to being
//! I  = Ki · Σ / 256                                  multiplied by Ki"; Ilim bounds Σ/256
//! every Td samples: D = Kd · (e(n) − e(n−Td))       "the derivative of position error every
//!                   V = Kv · (x(n) − x(n−Td))        derivative sample period"; Kv: "similar to
//!                   (held in between)                Kd except that it scales the velocity
//!                                                    estimated from encoder resources only"
//! F  = Vff · Δr + Aff · Δ²r                          feedforwards (0 in the thesis's tables)
//! DAC = clamp(P + I + D − V + F, ±32767)             16-bit DAC, ±10 V: 10/32768 V per LSB
//! ```
//!
//! The gains are integers 0..=32767 and Td 0..=63 samples (NI-Motion `flex_load_pid_parameters`
//! and "Load Single PID Parameter": defaults Kp 100, Ki 0, Ilim 1000, Kd 1000, Td 2, Kv 0). The
//! MID-7654 turns the command into current (1 A/V in the plant), so one count of error at Kp = 1
//! is 3.05e-4 A, 8.0e-6 N·m of motor torque. In continuous terms that is a stiffness of
//! 2.55e-3·Kp N·m/rad, a damping of 2.55e-3·(Kd + Kv)·Td·T_s N·m·s/rad and an integral gain of
//! 2.55e-3·Ki/(256·T_s) N·m/(rad·s): Ki and Kd scale with the sample period, Kp does not.
//!
//! **Sample period.** T_s = 250 µs ([`MotionParams::pid_period_s`]), the PCI-7340's four-axis
//! update rate (62.5 µs per axis; the 7350 manual quotes its acceleration limits "at a PID update
//! rate of 250 µs"). The thesis does not give its setting. With 250 µs, the rigid-body stability
//! limit of Table 5's gains (J·Ki_c < D_c·Kp_c for the continuous equivalents) lies at
//! 5.7e-5 kg·m² for condition 1, with its high Kv = 2907, but at 4.3e-5 … 2.5e-5 kg·m² for
//! conditions 2-5, whose Kv of about 1000 halves the damping: the bare rotor (1.1e-5) is inside
//! and the rotor with the leadscrew (plant, 5.7e-5 and more) is outside, which is the pattern of
//! section 4.1.2. Table 4's Ki = 19,725 with Kd ≈ 210 puts the limit at 3e-6 kg·m², below the
//! bare rotor: unstable in every condition, as section 4.1.1 found.
//!
//! **Integration limit.** Tables 4 and 5 do not list Ilim or Td. [`NiGains`] defaults Td to NI's
//! 2 and Ilim to its maximum, 32,767: with NI's default Ilim = 1000 the integral term is capped at
//! Ki·1000 DAC counts and Table 4's oscillation settles into a limit cycle of about ±13,000 counts
//! in condition 1 instead of running away to the 32,767-count trip within 5 s that section 4.1.1
//! reports. A scenario can set `il` per gain set.
//!
//! **A gain set that works.** `kp = 800, ki = 400, kd = 2500, kv = 500` (Td 2, T_s 250 µs),
//! tuned on the plant: the rigid-body margin is about 4 for the heaviest configuration
//! (condition 5 near 0°, about 1e-4 kg·m² at the motor), and Kd + Kv stays at 3000 so as not to
//! excite the rotor's ~250 Hz resonance against the leadscrew through the flexible coupler (Kd =
//! 6000 drives it into ±10 A bursts). It tracks 750 °/min over 0-120° within 0.03° under every
//! loading condition (`tests/cpm_closed_loop.rs`).
//!
//! # Wake-up period
//!
//! The engine should wake the controller every `pid_period_s` (250 µs), and the plant's
//! `CpmFeedback` frame (encoder and switches) has the same cycle time; at 1 Mbit/s the feedback
//! and command frames take about 70 % of the bus. If the controller is woken less often, it runs
//! `round(elapsed / pid_period_s)` PID samples per wake-up on the latest feedback (the trajectory
//! and the integrator keep time) and sends the last command: the loop then acts on stale
//! feedback, so the tables' gains no longer mean what they meant on the NI board.
//!
//! # Motion
//!
//! 1. **Idle**: the servo loop holds the power-up position until the panel's run button is
//!    pressed. The panel's inputs are then validated as the LabVIEW front panel validates them
//!    ([`UserInputs::validate`]); bad input is refused before anything moves (state `refused`).
//! 2. **Reference move** (section 3.2): reverse (flexion) at `homing_speed_counts_s` until the
//!    reverse limit switch closes, stop, then forward at `homing_final_counts_s` until it opens;
//!    the encoder count there is the zero. The reverse switch marks maximum flexion (section 2.6;
//!    the thesis's 120° reference, section 3.2), `home_offset_in` beyond the 120° row of
//!    Appendix A (the plant's switch placement; a lab measures it once).
//! 3. **Contour moves**: an approach from the reference to the range's maximum angle, then the
//!    cycles, extension first (section 3.3: "if the user specifies two cycles, the device will
//!    drive extension and then flexion back to the original starting position"). Each move is a
//!    PVT contour: points every `pvt_interval_s` of a knee-angle profile with constant angular
//!    velocity (the panel's speed) and short acceleration ramps, each point's position the
//!    encoder count of its angle through Appendix A and its velocity the profile's angular
//!    velocity times dcounts/dθ; positions between points are cubic Hermite in time, as NI's
//!    PVT contouring interpolates.
//!    With `motion = "static_steps"` ([`MotionMode::StaticSteps`]) each cycle is the static
//!    trial of section 4.2 instead: increments of `static_step_deg` (15°) at the panel's speed,
//!    resting `static_hold_s` (5 s; the thesis: "4 to 6 seconds") at the start angle and after
//!    each increment, the servo holding the increment's count; `report_commanded_deg` follows
//!    the steps. A [`MotionParams`] setting, not a panel input: the DBC's panel frame is full and
//!    every CPM scenario would have to publish new panel signals (see the scenario docs).
//!    With `motion = "test_move"` ([`MotionMode::TestMove`]) there is no reference move and no
//!    contour: the run button starts section 4.1.1's actuator test, a straight-line move of the
//!    slider by `test_move_in` (1 in) at `test_move_speed_in_s` (0.04 in/s) from where the axis
//!    stands, forward and then back (each leg counts as a cycle: odd legs forward, even legs
//!    back; the panel's speed and range are validated and not used). No knee angle is
//!    commanded, so none is reported.
//!
//!    The knee angle commanded is reported (`report_commanded_deg`, in its own message
//!    `CpmCommandReport`) only from the first contour move on: while idle, refused or in the
//!    reference move the encoder has no zero and no knee angle is commanded, so nothing is sent
//!    and the harness grades the knee against nothing until the first report arrives.
//! 4. **Trips**: a following error beyond `following_error_limit` (32,767 counts, section 4.1.1)
//!    turns the motor off and ends the move ("Motion Assistant forces the motor off and
//!    terminates the move"); so does a limit switch pressed in the direction of motion. The
//!    report says so (`report_following_error_trip`, `report_fault_code`), whatever the sign of
//!    the error: the error itself (`report_following_error_counts`, 32 bits) is the value at
//!    the trip, so a grader never has to infer a trip from a number at the limit.

use super::{message, signal, Heartbeat};
use crate::DutError;
use hilbench_core::dbc::{Dbc, MessageDef};
use hilbench_core::{CanFrame, Controller, ControllerError, DutInfo, Frame, SimTime, TimedFrame};
use serde::Deserialize;

pub use super::cpm_filters::{PotFilter, PotFilterKind};

// ---------------------------------------------------------------------------------------------
// Parameters
// ---------------------------------------------------------------------------------------------

/// One NI gain set (`[[dut.gains]]`), in NI-Motion's integer units (see the module docs).
#[derive(Copy, Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NiGains {
    /// Proportional gain, DAC LSB per count. 0..=32767.
    pub kp: f64,
    /// Integral gain, DAC LSB per (count·sample)/256. 0..=32767. Default 0 (NI's default).
    #[serde(default)]
    pub ki: f64,
    /// Integration limit, on Σe/256. 0..=32767. Default 32767 (see the module docs; NI's own
    /// default is 1000).
    #[serde(default = "default_il")]
    pub il: f64,
    /// Derivative gain, DAC LSB per count of error change over Td samples. 0..=32767. Default 0.
    #[serde(default)]
    pub kd: f64,
    /// Derivative sample period, PID samples. 0..=63 (0 behaves as 1). Default 2 (NI's default).
    #[serde(default = "default_td")]
    pub td: f64,
    /// Velocity feedback gain, DAC LSB per count of encoder change over Td samples. 0..=32767.
    /// Default 0.
    #[serde(default)]
    pub kv: f64,
    /// Velocity feedforward, DAC LSB per count/sample of trajectory velocity. 0..=32767.
    /// Default 0.
    #[serde(default)]
    pub vff: f64,
    /// Acceleration feedforward, DAC LSB per count/sample² of trajectory acceleration.
    /// 0..=32767. Default 0.
    #[serde(default)]
    pub aff: f64,
}

fn default_il() -> f64 {
    32767.0
}

fn default_td() -> f64 {
    2.0
}

impl NiGains {
    /// Parses and checks `[[dut.gains]]` entry `table` (named `name` in errors, e.g.
    /// `dut.gains[0]`).
    pub fn from_table(table: &toml::Table, name: &str) -> Result<Self, DutError> {
        let g: NiGains = NiGains::deserialize(toml::Value::Table(table.clone())).map_err(|e| {
            DutError::Schema {
                table: name.into(),
                message: e.to_string().trim_end().into(),
            }
        })?;
        g.validate(name)?;
        Ok(g)
    }

    /// Checks every field is an NI integer in its range.
    pub fn validate(&self, name: &str) -> Result<(), DutError> {
        let fields = [
            ("kp", self.kp, 32767.0, "0..=32767 (an NI integer)"),
            ("ki", self.ki, 32767.0, "0..=32767 (an NI integer)"),
            ("il", self.il, 32767.0, "0..=32767 (an NI integer)"),
            ("kd", self.kd, 32767.0, "0..=32767 (an NI integer)"),
            ("td", self.td, 63.0, "0..=63 samples (an NI integer)"),
            ("kv", self.kv, 32767.0, "0..=32767 (an NI integer)"),
            ("vff", self.vff, 32767.0, "0..=32767 (an NI integer)"),
            ("aff", self.aff, 32767.0, "0..=32767 (an NI integer)"),
        ];
        for (field, v, max, allowed) in fields {
            if !((0.0..=max).contains(&v) && v.fract() == 0.0) {
                return Err(DutError::OutOfRange {
                    table: name.into(),
                    field,
                    value: v,
                    allowed,
                });
            }
        }
        Ok(())
    }
}

/// Controller parameters (`[dut.params]`); every field optional.
#[derive(Copy, Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotionParams {
    /// PID sample period, s. Default 2.5e-4 (see the module docs). Allowed 6.25e-5..=5e-3 (the
    /// NI range, 62.5 µs to 5 ms).
    pub pid_period_s: f64,
    /// Following-error limit, counts. Default 32767: 002 section 4.1.1. Allowed 1..=32767.
    pub following_error_limit: f64,
    /// Encoder counts per motor revolution. Default 2000: 002 sections 2.4, 3.1.
    pub counts_per_rev: f64,
    /// Leadscrew lead, in/rev. Default 0.2: 002 section 2.4.
    pub lead_in_per_rev: f64,
    /// Reference move's seek speed, counts/s. Default 10,000 (1 in/s of slider, about a third
    /// of the 750 °/min motor speed): design value; section 3.1 slows to 20 % of the user's
    /// speed near a switch, which at slow panel speeds would take minutes to home.
    pub homing_speed_counts_s: f64,
    /// Reference move's final approach speed (off the switch), counts/s. Default 1000 (0.1 in/s):
    /// design value; a 250 µs sample then resolves the switch edge to a quarter count.
    pub homing_final_counts_s: f64,
    /// Longest travel of the reference move before it gives up, counts. Default 300,000 (30 in,
    /// more than the whole slider): design value.
    pub homing_max_travel_counts: f64,
    /// Distance from the reverse switch's edge to Appendix A's 120° row, in (the switch closes
    /// this far past 120°). Default 0.05: the plant's default switch placement.
    pub home_offset_in: f64,
    /// Trajectory acceleration for the reference move, counts/s². Default 200,000: design value.
    pub accel_counts_s2: f64,
    /// Knee angular acceleration at the start and end of each contour move, deg/s². Default 100:
    /// design value (a 0.125 s ramp at 750 °/min). Near 120° a degree is about 2300 counts, so
    /// the ramp asks about 230,000 counts/s² of the screw there.
    pub knee_accel_deg_s2: f64,
    /// Spacing of the PVT contour points, s. Default 0.01: design value.
    pub pvt_interval_s: f64,
    /// Potentiometer software filter (section 4.2): `none` (default), `butterworth`,
    /// `chebyshev`, `inverse_chebyshev`, `bessel`, `elliptic`.
    pub pot_filter: PotFilterKind,
    /// Filter cutoff, Hz. Default 10: 002 section 4.2.
    pub pot_filter_cutoff_hz: f64,
    /// Rate the potentiometer frames arrive at, Hz (the filter's sample rate). Default 1000:
    /// LabVIEW's 1 kHz acquisition, 002 section 3.3.
    pub pot_sample_hz: f64,
    /// The controller's potentiometer scale: degrees of travel per ADC count. Default
    /// 340/4096 (a 340° potentiometer on 5 V read by a 12-bit 0-5 V ADC).
    pub pot_deg_per_count: f64,
    /// Potentiometer travel at 0° of knee flexion, deg. Default 110 (the plant's mounting).
    pub pot_offset_deg: f64,
    /// Period of the `CpmReport` frames, s. Default 0.01.
    pub report_period_s: f64,
    /// How each cycle runs: `cycles` (default; one continuous contour per cycle, 002 section
    /// 3.3), `static_steps` (the static trial of 002 section 4.2: the cycle in
    /// `static_step_deg` increments at the panel's speed, stopping `static_hold_s` at the start
    /// angle and after every increment) or `test_move` (the actuator test of 002 section 4.1.1:
    /// each cycle one leg of `test_move_in` at `test_move_speed_in_s`, forward then back, with
    /// no reference move).
    pub motion: MotionMode,
    /// Increment of a static trial, deg. Default 15: 002 section 4.2 ("I moved the CPM in 15°
    /// increments"; Appendix B's script reads the rests at 120, 105, … 0°). Allowed 0.5..=120.
    pub static_step_deg: f64,
    /// Rest at each increment of a static trial, s. Default 5: 002 section 4.2 ("I stopped for
    /// 4 to 6 seconds at each angle increment"), the middle of the range. Allowed 0..=600.
    pub static_hold_s: f64,
    /// Length of each leg of the actuator test move, in. Default 1: 002 section 4.1.1 ("a desired
    /// relative slider position of 1 inch, forward and backward"). Allowed 0.001..=24 (the
    /// slider's 11-35 in between the limit switches, section 2.6).
    pub test_move_in: f64,
    /// Slider speed of the actuator test move, in/s. Default 0.04: 002 section 4.1.1 ("a constant
    /// slider velocity of 0.04 inches per second"). Allowed 1e-4..=14 (the motor's 4,230 rpm
    /// no-load speed, Table 3, on the 0.2 in/rev lead).
    pub test_move_speed_in_s: f64,
}

/// How the contour program runs each cycle (`[dut.params] motion`).
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MotionMode {
    /// One continuous PVT contour per cycle (002 section 3.3).
    #[default]
    Cycles,
    /// The static trial of 002 section 4.2: increments with rests between them.
    StaticSteps,
    /// The actuator test of 002 section 4.1.1: a straight-line slider move forward and back, no
    /// reference move, no knee angle commanded.
    TestMove,
}

impl Default for MotionParams {
    fn default() -> Self {
        MotionParams {
            pid_period_s: 2.5e-4,
            following_error_limit: 32767.0,
            counts_per_rev: 2000.0,
            lead_in_per_rev: 0.2,
            homing_speed_counts_s: 10_000.0,
            homing_final_counts_s: 1000.0,
            homing_max_travel_counts: 300_000.0,
            home_offset_in: 0.05,
            accel_counts_s2: 200_000.0,
            knee_accel_deg_s2: 100.0,
            pvt_interval_s: 0.01,
            pot_filter: PotFilterKind::None,
            pot_filter_cutoff_hz: 10.0,
            pot_sample_hz: 1000.0,
            pot_deg_per_count: 340.0 / 4096.0,
            pot_offset_deg: 110.0,
            report_period_s: 0.01,
            motion: MotionMode::Cycles,
            static_step_deg: 15.0,
            static_hold_s: 5.0,
            test_move_in: 1.0,
            test_move_speed_in_s: 0.04,
        }
    }
}

impl MotionParams {
    /// Parses and checks `[dut.params]`.
    pub fn from_table(table: &toml::Table) -> Result<Self, DutError> {
        let p: MotionParams = MotionParams::deserialize(toml::Value::Table(table.clone()))
            .map_err(|e| DutError::Schema {
                table: "dut.params".into(),
                message: e.to_string().trim_end().into(),
            })?;
        p.validate()?;
        Ok(p)
    }

    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), DutError> {
        type Check = (
            &'static str,
            f64,
            std::ops::RangeInclusive<f64>,
            &'static str,
        );
        let checks: [Check; 19] = [
            (
                "pid_period_s",
                self.pid_period_s,
                6.25e-5..=5e-3,
                "6.25e-5..=5e-3 s",
            ),
            (
                "following_error_limit",
                self.following_error_limit,
                1.0..=32767.0,
                "1..=32767 counts",
            ),
            ("counts_per_rev", self.counts_per_rev, 1.0..=1e7, "1..=1e7"),
            (
                "lead_in_per_rev",
                self.lead_in_per_rev,
                1e-3..=10.0,
                "1e-3..=10 in",
            ),
            (
                "homing_speed_counts_s",
                self.homing_speed_counts_s,
                1.0..=1e6,
                "1..=1e6 counts/s",
            ),
            (
                "homing_final_counts_s",
                self.homing_final_counts_s,
                1.0..=1e6,
                "1..=1e6 counts/s",
            ),
            (
                "homing_max_travel_counts",
                self.homing_max_travel_counts,
                1.0..=1e9,
                "1..=1e9 counts",
            ),
            (
                "home_offset_in",
                self.home_offset_in,
                -5.0..=5.0,
                "-5..=5 in",
            ),
            (
                "accel_counts_s2",
                self.accel_counts_s2,
                1.0..=1e9,
                "1..=1e9 counts/s²",
            ),
            (
                "knee_accel_deg_s2",
                self.knee_accel_deg_s2,
                0.1..=1e5,
                "0.1..=1e5 °/s²",
            ),
            (
                "pvt_interval_s",
                self.pvt_interval_s,
                1e-3..=1.0,
                "1e-3..=1 s",
            ),
            (
                "pot_filter_cutoff_hz",
                self.pot_filter_cutoff_hz,
                0.01..=1e4,
                "0.01..=1e4 Hz",
            ),
            ("pot_sample_hz", self.pot_sample_hz, 1.0..=1e6, "1..=1e6 Hz"),
            (
                "pot_deg_per_count",
                self.pot_deg_per_count,
                1e-6..=100.0,
                "1e-6..=100",
            ),
            (
                "report_period_s",
                self.report_period_s,
                1e-4..=10.0,
                "1e-4..=10 s",
            ),
            (
                "static_step_deg",
                self.static_step_deg,
                0.5..=120.0,
                "0.5..=120° (002 section 4.2: 15° increments)",
            ),
            (
                "static_hold_s",
                self.static_hold_s,
                0.0..=600.0,
                "0..=600 s (002 section 4.2: 4 to 6 s)",
            ),
            (
                "test_move_in",
                self.test_move_in,
                1e-3..=24.0,
                "0.001..=24 in (002 section 4.1.1: 1 in; section 2.6: 24 in of travel)",
            ),
            (
                "test_move_speed_in_s",
                self.test_move_speed_in_s,
                1e-4..=14.0,
                "1e-4..=14 in/s (002 section 4.1.1: 0.04 in/s; Table 3: 4,230 rpm no-load)",
            ),
        ];
        for (field, v, r, allowed) in checks {
            if !r.contains(&v) {
                return Err(DutError::OutOfRange {
                    table: "dut.params".into(),
                    field,
                    value: v,
                    allowed,
                });
            }
        }
        if self.pot_filter != PotFilterKind::None
            && self.pot_filter_cutoff_hz >= 0.5 * self.pot_sample_hz
        {
            return Err(DutError::OutOfRange {
                table: "dut.params".into(),
                field: "pot_filter_cutoff_hz",
                value: self.pot_filter_cutoff_hz,
                allowed: "below half of pot_sample_hz (Nyquist)",
            });
        }
        Ok(())
    }

    /// Encoder counts per inch of slider (10,000 for the thesis's 2000 counts and 0.2 in).
    pub fn counts_per_in(&self) -> f64 {
        self.counts_per_rev / self.lead_in_per_rev
    }
}

/// The LabVIEW front panel's inputs (002 section 3.3).
#[derive(Copy, Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UserInputs {
    /// Knee angular velocity, °/min: 30..=750.
    pub speed_deg_per_min: f64,
    /// Minimum knee angle, deg: 0..=120, below `max_deg`.
    pub min_deg: f64,
    /// Maximum knee angle, deg: 0..=120, above `min_deg`.
    pub max_deg: f64,
    /// Number of cycles (one flexion or one extension each): a whole number, 1..=65535.
    pub cycles: f64,
}

impl UserInputs {
    /// Checks the inputs as the LabVIEW front panel does (002 section 3.3): speed 30-750 °/min,
    /// angles within 0-120° with min < max, a positive whole number of cycles (at most 65,535,
    /// what the panel frame carries). The error names the field and the range.
    pub fn validate(&self) -> Result<(), DutError> {
        let bad = |field, value, allowed| {
            Err(DutError::OutOfRange {
                table: "panel".into(),
                field,
                value,
                allowed,
            })
        };
        if !(30.0..=750.0).contains(&self.speed_deg_per_min) {
            return bad(
                "speed_deg_per_min",
                self.speed_deg_per_min,
                "30..=750 °/min (002 section 3.3)",
            );
        }
        if !(0.0..=120.0).contains(&self.min_deg) {
            return bad("min_deg", self.min_deg, "0..=120° (002 section 3.3)");
        }
        if !(0.0..=120.0).contains(&self.max_deg) {
            return bad("max_deg", self.max_deg, "0..=120° (002 section 3.3)");
        }
        if self.min_deg >= self.max_deg {
            return bad("min_deg", self.min_deg, "below max_deg");
        }
        if !((1.0..=65535.0).contains(&self.cycles) && self.cycles.fract() == 0.0) {
            return bad(
                "cycles",
                self.cycles,
                "a whole number 1..=65535 (one flexion or one extension each)",
            );
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// The NI PID
// ---------------------------------------------------------------------------------------------

/// Volts per DAC LSB: ±10 V on a 16-bit DAC.
pub const VOLTS_PER_LSB: f64 = 10.0 / 32768.0;

/// The PCI-7340's PID loop in NI units (see the module docs). Pure arithmetic, no I/O.
#[derive(Clone, Debug, PartialEq)]
pub struct NiPid {
    /// Gains.
    pub gains: NiGains,
    sum: f64,
    n: u64,
    e_td: f64,
    x_td: f64,
    d_term: f64,
    v_term: f64,
    r_prev: Option<f64>,
    dr_prev: f64,
}

impl NiPid {
    /// A loop at rest.
    pub fn new(gains: NiGains) -> Self {
        NiPid {
            gains,
            sum: 0.0,
            n: 0,
            e_td: 0.0,
            x_td: 0.0,
            d_term: 0.0,
            v_term: 0.0,
            r_prev: None,
            dr_prev: 0.0,
        }
    }

    /// Starts the derivative and velocity history at position `x` with no error (the board
    /// enabling the loop where the axis stands).
    pub fn reset_at(&mut self, x: f64) {
        *self = NiPid::new(self.gains);
        self.x_td = x;
    }

    /// Moves the position origin by `zero` counts (the encoder reset of the reference move):
    /// the error, the integral and the derivative terms are unchanged.
    pub fn rezero(&mut self, zero: f64) {
        self.x_td -= zero;
        self.r_prev = self.r_prev.map(|r| r - zero);
    }

    /// The integration sum Σe (counts·samples).
    pub fn integral_sum(&self) -> f64 {
        self.sum
    }

    /// One PID sample: trajectory position `r`, feedback `x` (counts). Returns the DAC value,
    /// −32767..=32767.
    pub fn update(&mut self, r: f64, x: f64) -> f64 {
        let g = &self.gains;
        let e = r - x;
        let lim = 256.0 * g.il;
        self.sum = (self.sum + e).clamp(-lim, lim);
        let td = (g.td as u64).max(1);
        if self.n % td == 0 {
            self.d_term = g.kd * (e - self.e_td);
            self.v_term = g.kv * (x - self.x_td);
            self.e_td = e;
            self.x_td = x;
        }
        self.n += 1;
        let dr = self.r_prev.map_or(0.0, |p| r - p);
        let ddr = dr - self.dr_prev;
        self.r_prev = Some(r);
        self.dr_prev = dr;
        let out = g.kp * e + g.ki * self.sum / 256.0 + self.d_term - self.v_term
            + g.vff * dr
            + g.aff * ddr;
        if out.is_nan() {
            0.0
        } else {
            out.clamp(-32767.0, 32767.0)
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The controller's copy of Appendix A
// ---------------------------------------------------------------------------------------------

/// Appendix A of 002 as the LabVIEW program's spreadsheet held it: knee angle (deg) at slider
/// positions (in), interpolated with the same monotone cubic (PCHIP) the plant uses. The
/// controller keeps its own copy, as the rig's software did; a scenario that perturbs the
/// plant's linkage therefore shows as a calibration error, as it would on the rig.
#[derive(Clone, Debug, PartialEq)]
pub struct KneeTable {
    s: [f64; 9],
    c: [[f64; 4]; 8],
    m_lo: f64,
    m_hi: f64,
    th_lo: f64,
    th_hi: f64,
}

impl Default for KneeTable {
    fn default() -> Self {
        KneeTable::appendix_a()
    }
}

impl KneeTable {
    /// Slider positions of Appendix A (0°, 15°, … 120°), inches.
    pub const SLIDER_IN: [f64; 9] = [
        29.531, 28.57, 27.211, 25.428, 23.236, 20.669, 17.78, 14.637, 11.329,
    ];

    /// The table.
    pub fn appendix_a() -> Self {
        let mut s = [0.0; 9];
        let mut th = [0.0; 9];
        for i in 0..9 {
            s[i] = Self::SLIDER_IN[8 - i];
            th[i] = 15.0 * (8 - i) as f64;
        }
        let p = hilbench_core::pchip::pchip(&s, &th);
        let mut c = [[0.0; 4]; 8];
        c.copy_from_slice(&p.c);
        KneeTable {
            s,
            c,
            m_lo: p.slope_lo,
            m_hi: p.slope_hi,
            th_lo: th[0],
            th_hi: th[8],
        }
    }

    /// Knee angle (deg) and dθ/ds (deg/in) at slider position `s_in`.
    pub fn knee(&self, s_in: f64) -> (f64, f64) {
        if s_in <= self.s[0] {
            return (self.th_lo + self.m_lo * (s_in - self.s[0]), self.m_lo);
        }
        if s_in >= self.s[8] {
            return (self.th_hi + self.m_hi * (s_in - self.s[8]), self.m_hi);
        }
        let i = (0..8).rev().find(|&i| s_in >= self.s[i]).unwrap_or(0);
        let [c0, c1, c2, c3] = self.c[i];
        let t = s_in - self.s[i];
        (
            c0 + t * (c1 + t * (c2 + t * c3)),
            c1 + t * (2.0 * c2 + t * 3.0 * c3),
        )
    }

    /// Slider position (in) at knee angle `deg` (bisection on the monotone map).
    pub fn slider(&self, deg: f64) -> f64 {
        let (mut lo, mut hi) = (self.s[0] - 20.0, self.s[8] + 20.0);
        for _ in 0..64 {
            let mid = 0.5 * (lo + hi);
            if self.knee(mid).0 > deg {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}

// ---------------------------------------------------------------------------------------------
// Trajectories
// ---------------------------------------------------------------------------------------------

/// A PVT contour: (time, position, velocity) points, cubic Hermite in time between them.
#[derive(Clone, Debug, PartialEq)]
pub struct Pvt {
    /// Point spacing, s.
    dt: f64,
    /// (counts, counts/s) at t = k·dt.
    points: Vec<(f64, f64)>,
    /// Knee angle of each point, deg (what the contour commands).
    knee: Vec<f64>,
}

impl Pvt {
    /// The contour of a knee move from `from_deg` to `to_deg` at `speed_deg_s` with ramps of
    /// `accel_deg_s2`, points every `dt` s; `counts_of` maps a knee angle to encoder counts and
    /// `dcounts_ddeg` gives its derivative.
    pub fn knee_move(
        from_deg: f64,
        to_deg: f64,
        speed_deg_s: f64,
        accel_deg_s2: f64,
        dt: f64,
        counts_of: impl Fn(f64) -> (f64, f64),
    ) -> Self {
        let dist = (to_deg - from_deg).abs();
        let dir = if to_deg >= from_deg { 1.0 } else { -1.0 };
        // Trapezoid (or triangle when the move is short).
        let (v, t_acc) = if speed_deg_s * speed_deg_s / accel_deg_s2 <= dist {
            (speed_deg_s, speed_deg_s / accel_deg_s2)
        } else {
            let v = (dist * accel_deg_s2).sqrt();
            (v, v / accel_deg_s2)
        };
        let d_acc = 0.5 * v * t_acc;
        let t_cruise = if v > 0.0 {
            (dist - 2.0 * d_acc) / v
        } else {
            0.0
        };
        let total = 2.0 * t_acc + t_cruise;
        let profile = |t: f64| -> (f64, f64) {
            let t = t.clamp(0.0, total);
            let (x, w) = if t < t_acc {
                (0.5 * accel_deg_s2 * t * t, accel_deg_s2 * t)
            } else if t < t_acc + t_cruise {
                (d_acc + v * (t - t_acc), v)
            } else {
                let td = total - t;
                (dist - 0.5 * accel_deg_s2 * td * td, accel_deg_s2 * td)
            };
            (from_deg + dir * x, dir * w)
        };
        let n = (total / dt).ceil() as usize + 1;
        let mut points = Vec::with_capacity(n);
        let mut knee = Vec::with_capacity(n);
        for k in 0..n {
            let (deg, w) = profile(k as f64 * dt);
            let (c, dc) = counts_of(deg);
            points.push((c, dc * w));
            knee.push(deg);
        }
        Pvt { dt, points, knee }
    }

    /// A straight-line move of `from` to `to` counts at `speed` counts/s with ramps of `accel`
    /// counts/s², points every `dt` s (a Motion Assistant straight-line move; [`Pvt::at`] then
    /// gives counts twice).
    pub fn line(from: f64, to: f64, speed: f64, accel: f64, dt: f64) -> Self {
        Pvt::knee_move(from, to, speed, accel, dt, |c| (c, 1.0))
    }

    /// Duration, s.
    pub fn duration(&self) -> f64 {
        self.dt * (self.points.len().saturating_sub(1)) as f64
    }

    /// Commanded (counts, knee deg) at `t` s into the move (holding the end after it).
    pub fn at(&self, t: f64) -> (f64, f64) {
        let last = self.points.len() - 1;
        if t >= self.duration() {
            return (self.points[last].0, self.knee[last]);
        }
        let t = t.max(0.0);
        let k = ((t / self.dt) as usize).min(last - 1);
        let u = (t - k as f64 * self.dt) / self.dt;
        let (p0, v0) = self.points[k];
        let (p1, v1) = self.points[k + 1];
        let h = self.dt;
        let (u2, u3) = (u * u, u * u * u);
        let pos = (2.0 * u3 - 3.0 * u2 + 1.0) * p0
            + (u3 - 2.0 * u2 + u) * h * v0
            + (-2.0 * u3 + 3.0 * u2) * p1
            + (u3 - u2) * h * v1;
        let knee = self.knee[k] + u * (self.knee[k + 1] - self.knee[k]);
        (pos, knee)
    }

    /// Direction of the move: +1 forward (counts rising), −1 reverse.
    pub fn direction(&self) -> f64 {
        let last = self.points.len() - 1;
        (self.points[last].0 - self.points[0].0).signum()
    }
}

/// A velocity move of the trajectory generator (the reference move): ramps to `v` and holds it
/// until told to stop, then ramps down.
#[derive(Clone, Debug, PartialEq)]
struct Jog {
    pos: f64,
    vel: f64,
    target_vel: f64,
    accel: f64,
}

impl Jog {
    fn step(&mut self, dt: f64) {
        let dv = self.target_vel - self.vel;
        let max = self.accel * dt;
        self.vel += dv.clamp(-max, max);
        self.pos += self.vel * dt;
    }
}

// ---------------------------------------------------------------------------------------------
// The controller
// ---------------------------------------------------------------------------------------------

/// `report_state` codes (documented in `scenarios/cpm/cpm.dbc`).
pub mod state {
    /// Holding the power-up position, waiting for the run button.
    pub const IDLE: u8 = 0;
    /// Reference move.
    pub const HOMING: u8 = 1;
    /// Contour moves.
    pub const MOVING: u8 = 2;
    /// All cycles done; holding the last position.
    pub const DONE: u8 = 3;
    /// Motor off after a following-error or limit trip.
    pub const TRIPPED: u8 = 4;
    /// The panel's inputs were refused; nothing moved.
    pub const REFUSED: u8 = 5;
}

/// `report_fault_code` codes.
pub mod fault {
    /// None.
    pub const NONE: u8 = 0;
    /// Following error beyond the limit.
    pub const FOLLOWING_ERROR: u8 = 1;
    /// Forward limit switch pressed while moving forward.
    pub const LIMIT_FWD: u8 = 2;
    /// Reverse limit switch pressed while moving in reverse (outside the reference move).
    pub const LIMIT_REV: u8 = 3;
    /// The reference move found no switch within its travel.
    pub const HOMING_FAILED: u8 = 4;
    /// Speed out of range.
    pub const BAD_SPEED: u8 = 5;
    /// An angle out of range or min >= max.
    pub const BAD_RANGE: u8 = 6;
    /// Cycles not a positive whole number.
    pub const BAD_CYCLES: u8 = 7;
}

#[derive(Clone, Debug, PartialEq)]
enum Phase {
    Idle,
    Refused,
    HomeSeek(Jog),
    HomeStop(Jog),
    HomeFinal(Jog),
    /// A contour move of cycle `cycle` (0: the approach), toward the cycle's end `to_deg`.
    Move {
        pvt: Pvt,
        start: f64,
        cycle: u32,
        to_deg: f64,
    },
    /// Leg `leg` (1-based) of the actuator test move (counts from power-up: no zero).
    Line {
        pvt: Pvt,
        start: f64,
        leg: u32,
    },
    /// A static trial's rest at `deg` (encoder target `counts`) until `until` s.
    Hold {
        counts: f64,
        deg: f64,
        until: f64,
        cycle: u32,
        to_deg: f64,
    },
    Done {
        counts: f64,
    },
    Tripped,
}

#[derive(Clone, Debug)]
struct Wiring {
    feedback: MessageDef,
    f_counts: usize,
    f_fwd: usize,
    f_rev: usize,
    pot: Option<(MessageDef, usize)>,
    panel: MessageDef,
    p_speed: usize,
    p_min: usize,
    p_max: usize,
    p_cycles: usize,
    p_run: usize,
    command: MessageDef,
    c_volts: usize,
    c_enable: usize,
    report: MessageDef,
    r_ferr: usize,
    r_cycles: usize,
    r_state: usize,
    r_fault: Option<usize>,
    r_fe_trip: Option<usize>,
    cmd_report: MessageDef,
    r_cmd: usize,
    pot_report: Option<(MessageDef, usize)>,
}

/// The CPM motion controller as a controller under test, speaking the CPM DBC.
#[derive(Clone, Debug)]
pub struct CpmMotion {
    params: MotionParams,
    pid: NiPid,
    table: KneeTable,
    wiring: Wiring,
    heartbeat: Option<Heartbeat>,
    filter: Option<PotFilter>,
    scratch: Vec<f64>,
    // Inputs.
    encoder: Option<f64>,
    limit_fwd: bool,
    limit_rev: bool,
    panel: Option<(UserInputs, bool)>,
    pot_deg: f64,
    // State.
    phase: Phase,
    fault: u8,
    target: f64,
    zero: Option<f64>,
    home_start: f64,
    inputs: Option<UserInputs>,
    cycles_done: u32,
    /// The knee angle the contour commands; `None` until the first contour move (idle, refused
    /// and homing command no knee angle: the encoder has no zero yet).
    commanded_deg: Option<f64>,
    following_error: f64,
    dac: f64,
    enabled: bool,
    last_wake: Option<SimTime>,
    next_report: SimTime,
}

/// How errors name this controller.
const WHO: &str = "CPM motion";

impl CpmMotion {
    /// Plant feedback message (encoder and switches).
    pub const FEEDBACK: &'static str = "CpmFeedback";
    /// Potentiometer message (optional in the DBC).
    pub const POT: &'static str = "CpmPot";
    /// Front panel message.
    pub const PANEL: &'static str = "CpmPanel";
    /// Drive command message.
    pub const COMMAND: &'static str = "CpmCommand";
    /// Report message.
    pub const REPORT: &'static str = "CpmReport";
    /// Commanded-angle report message: sent only once a contour commands a knee angle.
    pub const COMMAND_REPORT: &'static str = "CpmCommandReport";
    /// Potentiometer report message (optional in the DBC).
    pub const POT_REPORT: &'static str = "CpmPotReport";
    /// Heartbeat message and counter (optional).
    pub const HEARTBEAT: (&'static str, &'static str) = super::HEARTBEAT;

    /// A controller speaking `dbc` with parameters `params` and gain set `gains`.
    pub fn new(dbc: &Dbc, params: &MotionParams, gains: &NiGains) -> Result<Self, DutError> {
        params.validate()?;
        gains.validate("dut.gains")?;
        let feedback = message(dbc, Self::FEEDBACK, WHO)?.clone();
        let panel = message(dbc, Self::PANEL, WHO)?.clone();
        let command = message(dbc, Self::COMMAND, WHO)?.clone();
        let report = message(dbc, Self::REPORT, WHO)?.clone();
        let cmd_report = message(dbc, Self::COMMAND_REPORT, WHO)?.clone();
        let pot = match dbc.message(Self::POT) {
            Some(m) => Some((m.clone(), signal(m, "pot_adc_counts", WHO)?)),
            None => None,
        };
        let wiring = Wiring {
            f_counts: signal(&feedback, "encoder_counts", WHO)?,
            f_fwd: signal(&feedback, "limit_fwd", WHO)?,
            f_rev: signal(&feedback, "limit_rev", WHO)?,
            p_speed: signal(&panel, "panel_speed_deg_per_min", WHO)?,
            p_min: signal(&panel, "panel_min_deg", WHO)?,
            p_max: signal(&panel, "panel_max_deg", WHO)?,
            p_cycles: signal(&panel, "panel_cycles", WHO)?,
            p_run: signal(&panel, "panel_run", WHO)?,
            c_volts: signal(&command, "drive_command_v", WHO)?,
            c_enable: signal(&command, "drive_enable", WHO)?,
            r_ferr: signal(&report, "report_following_error_counts", WHO)?,
            r_cycles: signal(&report, "report_cycles_done", WHO)?,
            r_state: signal(&report, "report_state", WHO)?,
            r_fault: report.signal_index("report_fault_code"),
            r_fe_trip: report.signal_index("report_following_error_trip"),
            r_cmd: signal(&cmd_report, "report_commanded_deg", WHO)?,
            pot_report: match dbc.message(Self::POT_REPORT) {
                Some(m) => Some((m.clone(), signal(m, "report_pot_deg", WHO)?)),
                None => None,
            },
            feedback,
            pot,
            panel,
            command,
            report,
            cmd_report,
        };
        let width = dbc.widest_message();
        let heartbeat = Heartbeat::from_dbc(dbc, WHO)?;
        let filter = PotFilter::design(
            params.pot_filter,
            params.pot_filter_cutoff_hz,
            params.pot_sample_hz,
        );
        Ok(CpmMotion {
            params: *params,
            pid: NiPid::new(*gains),
            table: KneeTable::appendix_a(),
            wiring,
            heartbeat,
            filter,
            scratch: vec![0.0; width.max(1)],
            encoder: None,
            limit_fwd: false,
            limit_rev: false,
            panel: None,
            pot_deg: f64::NAN,
            phase: Phase::Idle,
            fault: fault::NONE,
            target: 0.0,
            zero: None,
            home_start: 0.0,
            inputs: None,
            cycles_done: 0,
            commanded_deg: None,
            following_error: 0.0,
            dac: 0.0,
            enabled: true,
            last_wake: None,
            next_report: SimTime::ZERO,
        })
    }

    /// The `report_state` code now.
    pub fn state(&self) -> u8 {
        match self.phase {
            Phase::Idle => state::IDLE,
            Phase::Refused => state::REFUSED,
            Phase::HomeSeek(_) | Phase::HomeStop(_) | Phase::HomeFinal(_) => state::HOMING,
            Phase::Move { .. } | Phase::Hold { .. } | Phase::Line { .. } => state::MOVING,
            Phase::Done { .. } => state::DONE,
            Phase::Tripped => state::TRIPPED,
        }
    }

    /// The `report_fault_code` now.
    pub fn fault(&self) -> u8 {
        self.fault
    }

    /// Cycles completed.
    pub fn cycles_done(&self) -> u32 {
        self.cycles_done
    }

    /// The knee angle the contour commands now, deg; `None` before the first contour move
    /// (while idle, refused or in the reference move there is no commanded knee angle). After a
    /// trip, the angle at which the move was terminated.
    pub fn commanded_deg(&self) -> Option<f64> {
        self.commanded_deg
    }

    /// The last following error, counts (after a trip, the error at the trip).
    pub fn following_error(&self) -> f64 {
        self.following_error
    }

    /// Whether the controller has tripped on its following-error limit (either sign).
    pub fn following_error_tripped(&self) -> bool {
        self.phase == Phase::Tripped && self.fault == fault::FOLLOWING_ERROR
    }

    /// The encoder count of the reference (the zero), once found.
    pub fn zero(&self) -> Option<f64> {
        self.zero
    }

    /// The last (filtered) potentiometer angle, deg.
    pub fn pot_deg(&self) -> f64 {
        self.pot_deg
    }

    /// Encoder counts from the zero at knee angle `deg`, and dcounts/ddeg.
    fn counts_of(table: &KneeTable, p: &MotionParams, deg: f64) -> (f64, f64) {
        let s_zero = KneeTable::SLIDER_IN[8] - p.home_offset_in;
        let s = table.slider(deg);
        let (_, slope) = table.knee(s);
        let cpi = p.counts_per_in();
        ((s - s_zero) * cpi, cpi / slope)
    }

    /// Knee angle of `counts` from the zero.
    fn knee_of(&self, counts: f64) -> f64 {
        let s_zero = KneeTable::SLIDER_IN[8] - self.params.home_offset_in;
        self.table
            .knee(s_zero + counts / self.params.counts_per_in())
            .0
    }

    fn trip(&mut self, code: u8) {
        self.phase = Phase::Tripped;
        self.fault = code;
        self.enabled = false;
        self.dac = 0.0;
    }

    /// The contour from `from_deg` to `to_deg`, part of cycle `cycle` whose end is `cycle_to`.
    fn plan_move(
        &self,
        from_deg: f64,
        to_deg: f64,
        now_s: f64,
        cycle: u32,
        cycle_to: f64,
    ) -> Phase {
        let Some(inputs) = self.inputs else {
            return Phase::Idle;
        };
        let (table, p) = (&self.table, &self.params);
        let pvt = Pvt::knee_move(
            from_deg,
            to_deg,
            inputs.speed_deg_per_min / 60.0,
            p.knee_accel_deg_s2,
            p.pvt_interval_s,
            |deg| Self::counts_of(table, p, deg),
        );
        Phase::Move {
            pvt,
            start: now_s,
            cycle,
            to_deg: cycle_to,
        }
    }

    /// Where the next move from `from_deg` toward `to_deg` ends: `to_deg` itself, or one
    /// increment of a static trial (the last one shorter when the range is no multiple).
    fn next_stop(&self, from_deg: f64, to_deg: f64) -> f64 {
        let d = to_deg - from_deg;
        let step = self.params.static_step_deg;
        if self.params.motion == MotionMode::Cycles || d.abs() <= step + 1e-9 {
            to_deg
        } else {
            from_deg + step.copysign(d)
        }
    }

    /// After a move (or a rest) of cycle `cycle` ended at `deg` (`counts`) at `t`: the next
    /// increment toward `to_deg`, else the next cycle, else done.
    fn after_segment(&self, cycle: u32, to_deg: f64, deg: f64, counts: f64, t: f64) -> Phase {
        if (deg - to_deg).abs() > 1e-9 {
            return self.plan_move(deg, self.next_stop(deg, to_deg), t, cycle, to_deg);
        }
        match self.inputs {
            Some(i) if f64::from(cycle) < i.cycles => {
                let (from, to) = Self::cycle_span(&i, cycle + 1);
                self.plan_move(from, self.next_stop(from, to), t, cycle + 1, to)
            }
            _ => Phase::Done { counts },
        }
    }

    /// Start angle and end angle of cycle `k` (1-based): odd cycles extend (max → min).
    fn cycle_span(inputs: &UserInputs, k: u32) -> (f64, f64) {
        if k % 2 == 1 {
            (inputs.max_deg, inputs.min_deg)
        } else {
            (inputs.min_deg, inputs.max_deg)
        }
    }

    /// Leg `leg` (1-based) of the actuator test move, from `from` counts at `now_s`: odd legs
    /// forward (extension), even legs back.
    fn plan_leg(&self, from: f64, now_s: f64, leg: u32) -> Phase {
        let p = &self.params;
        let dist = p.test_move_in * p.counts_per_in();
        let to = if leg % 2 == 1 {
            from + dist
        } else {
            from - dist
        };
        Phase::Line {
            pvt: Pvt::line(
                from,
                to,
                p.test_move_speed_in_s * p.counts_per_in(),
                p.accel_counts_s2,
                p.pvt_interval_s,
            ),
            start: now_s,
            leg,
        }
    }

    /// One PID sample at time `t` (s) with raw encoder feedback `x`.
    fn sample(&mut self, t: f64, x: f64) {
        let dt = self.params.pid_period_s;
        match &mut self.phase {
            Phase::Idle | Phase::Refused | Phase::Tripped => {}
            Phase::HomeSeek(jog) => {
                jog.step(dt);
                self.target = jog.pos;
                if self.limit_rev {
                    let mut stop = jog.clone();
                    stop.target_vel = 0.0;
                    self.phase = Phase::HomeStop(stop);
                } else if (self.home_start - jog.pos).abs() > self.params.homing_max_travel_counts {
                    self.trip(fault::HOMING_FAILED);
                }
            }
            Phase::HomeStop(jog) => {
                jog.step(dt);
                self.target = jog.pos;
                if jog.vel == 0.0 {
                    let mut back = jog.clone();
                    back.target_vel = self.params.homing_final_counts_s;
                    self.phase = Phase::HomeFinal(back);
                }
            }
            Phase::HomeFinal(jog) => {
                jog.step(dt);
                self.target = jog.pos;
                if !self.limit_rev {
                    // The switch's edge is the zero: the encoder is reset there (section 3.2).
                    self.zero = Some(x);
                    self.target -= x;
                    self.pid.rezero(x);
                    // Approach the range's maximum angle from where the axis is.
                    let here = self.knee_of(self.target);
                    let to = self.inputs.map_or(here, |i| i.max_deg);
                    self.phase = self.plan_move(here, to, t, 0, to);
                    // From here on a knee angle is commanded: the approach starts where the
                    // axis is.
                    self.commanded_deg = Some(here);
                    return self.sample_pid(t, x);
                }
            }
            Phase::Move {
                pvt,
                start,
                cycle,
                to_deg,
            } => {
                let (c, deg) = pvt.at(t - *start);
                self.target = c;
                self.commanded_deg = Some(deg);
                let dir = pvt.direction();
                if (dir > 0.0 && self.limit_fwd) || (dir < 0.0 && self.limit_rev) {
                    self.trip(if dir > 0.0 {
                        fault::LIMIT_FWD
                    } else {
                        fault::LIMIT_REV
                    });
                } else if t - *start >= pvt.duration() {
                    let (cycle, to_deg) = (*cycle, *to_deg);
                    self.phase = if self.params.motion == MotionMode::StaticSteps {
                        Phase::Hold {
                            counts: c,
                            deg,
                            until: t + self.params.static_hold_s,
                            cycle,
                            to_deg,
                        }
                    } else {
                        self.after_segment(cycle, to_deg, deg, c, t)
                    };
                    if cycle > 0 && (deg - to_deg).abs() <= 1e-9 {
                        // The cycle's last contour has arrived (a static trial's last rest
                        // still follows it).
                        self.cycles_done = cycle;
                    }
                }
            }
            Phase::Line { pvt, start, leg } => {
                let (c, _) = pvt.at(t - *start);
                self.target = c;
                let dir = pvt.direction();
                if (dir > 0.0 && self.limit_fwd) || (dir < 0.0 && self.limit_rev) {
                    self.trip(if dir > 0.0 {
                        fault::LIMIT_FWD
                    } else {
                        fault::LIMIT_REV
                    });
                } else if t - *start >= pvt.duration() {
                    let leg = *leg;
                    self.cycles_done = leg;
                    self.phase = match self.inputs {
                        Some(i) if f64::from(leg) < i.cycles => self.plan_leg(c, t, leg + 1),
                        _ => Phase::Done { counts: c },
                    };
                }
            }
            Phase::Hold {
                counts,
                deg,
                until,
                cycle,
                to_deg,
            } => {
                // The servo holds the increment's encoder count; no move, so no switch check
                // (a switch pressed while holding stops the next move that heads into it).
                self.target = *counts;
                self.commanded_deg = Some(*deg);
                if t >= *until {
                    let (cycle, to_deg, deg, counts) = (*cycle, *to_deg, *deg, *counts);
                    self.phase = self.after_segment(cycle, to_deg, deg, counts, t);
                }
            }
            Phase::Done { counts } => self.target = *counts,
        }
        self.sample_pid(t, x);
    }

    /// The PID part of a sample: following-error check, then the loop.
    fn sample_pid(&mut self, _t: f64, x: f64) {
        if self.phase == Phase::Tripped {
            self.enabled = false;
            self.dac = 0.0;
            return;
        }
        let xr = x - self.zero.unwrap_or(0.0);
        let e = self.target - xr;
        self.following_error = e;
        if e.abs() > self.params.following_error_limit {
            self.trip(fault::FOLLOWING_ERROR);
            return;
        }
        self.dac = self.pid.update(self.target, xr);
    }

    /// The front panel's inputs and run button, read before the samples of a wake-up whose first
    /// sample is at `t_s`.
    fn on_panel(&mut self, inputs: UserInputs, run: bool, t_s: f64) {
        if !run || self.phase != Phase::Idle || self.zero.is_some() {
            return;
        }
        if let Err(e) = inputs.validate() {
            self.phase = Phase::Refused;
            self.fault = match e {
                DutError::OutOfRange {
                    field: "speed_deg_per_min",
                    ..
                } => fault::BAD_SPEED,
                DutError::OutOfRange {
                    field: "cycles", ..
                } => fault::BAD_CYCLES,
                _ => fault::BAD_RANGE,
            };
            return;
        }
        self.inputs = Some(inputs);
        if self.params.motion == MotionMode::TestMove {
            // A straight-line move needs no reference: it is relative to where the axis stands.
            self.phase = self.plan_leg(self.target, t_s, 1);
            return;
        }
        self.home_start = self.target;
        self.phase = Phase::HomeSeek(Jog {
            pos: self.target,
            vel: 0.0,
            target_vel: -self.params.homing_speed_counts_s,
            accel: self.params.accel_counts_s2,
        });
    }

    fn decode(&mut self, rx: &[TimedFrame]) {
        let w = &self.wiring;
        for f in rx {
            let id = f.frame.id();
            // Frames that fail to decode are dropped, as firmware drops a bad frame.
            if id == w.feedback.id {
                if w.feedback
                    .decode(&f.frame, &mut self.scratch[..w.feedback.signals.len()])
                    .is_ok()
                {
                    self.encoder = Some(self.scratch[w.f_counts]);
                    self.limit_fwd = self.scratch[w.f_fwd] >= 0.5;
                    self.limit_rev = self.scratch[w.f_rev] >= 0.5;
                }
            } else if id == w.panel.id {
                if w.panel
                    .decode(&f.frame, &mut self.scratch[..w.panel.signals.len()])
                    .is_ok()
                {
                    let s = &self.scratch;
                    self.panel = Some((
                        UserInputs {
                            speed_deg_per_min: s[w.p_speed],
                            min_deg: s[w.p_min],
                            max_deg: s[w.p_max],
                            cycles: s[w.p_cycles],
                        },
                        s[w.p_run] >= 0.5,
                    ));
                }
            } else if let Some((m, i)) = &w.pot {
                if id == m.id
                    && m.decode(&f.frame, &mut self.scratch[..m.signals.len()])
                        .is_ok()
                {
                    let deg = self.scratch[*i] * self.params.pot_deg_per_count
                        - self.params.pot_offset_deg;
                    self.pot_deg = match &mut self.filter {
                        Some(flt) => flt.step(deg),
                        None => deg,
                    };
                }
            }
        }
    }

    fn encode(&mut self, now: SimTime, tx: &mut Vec<CanFrame>) -> Result<(), ControllerError> {
        let w = &self.wiring;
        let n = w.command.signals.len();
        self.scratch[..n].iter_mut().for_each(|v| *v = 0.0);
        self.scratch[w.c_volts] = self.dac * VOLTS_PER_LSB;
        self.scratch[w.c_enable] = f64::from(u8::from(self.enabled));
        tx.push(
            w.command.encode(&self.scratch[..n]).map_err(|e| {
                ControllerError::Protocol(format!("cannot encode the command: {e}"))
            })?,
        );
        if now >= self.next_report {
            let clamp = |x: f64, m: &MessageDef, i: usize| {
                let (lo, hi) = m.signals[i].physical_range();
                if x.is_nan() {
                    0.0
                } else {
                    x.clamp(lo, hi)
                }
            };
            // The commanded angle only once one exists (see `CpmCommandReport` in the DBC):
            // before the first contour there is nothing to grade the knee against.
            if let Some(deg) = self.commanded_deg {
                let n = w.cmd_report.signals.len();
                self.scratch[..n].iter_mut().for_each(|v| *v = 0.0);
                self.scratch[w.r_cmd] = clamp(deg, &w.cmd_report, w.r_cmd);
                tx.push(w.cmd_report.encode(&self.scratch[..n]).map_err(|e| {
                    ControllerError::Protocol(format!("cannot encode the command report: {e}"))
                })?);
            }
            let n = w.report.signals.len();
            self.scratch[..n].iter_mut().for_each(|v| *v = 0.0);
            self.scratch[w.r_ferr] = clamp(self.following_error.round(), &w.report, w.r_ferr);
            self.scratch[w.r_cycles] = clamp(f64::from(self.cycles_done), &w.report, w.r_cycles);
            self.scratch[w.r_state] = f64::from(self.state());
            if let Some(i) = w.r_fault {
                self.scratch[i] = f64::from(self.fault);
            }
            if let Some(i) = w.r_fe_trip {
                self.scratch[i] = f64::from(u8::from(self.following_error_tripped()));
            }
            tx.push(w.report.encode(&self.scratch[..n]).map_err(|e| {
                ControllerError::Protocol(format!("cannot encode the report: {e}"))
            })?);
            if let Some((m, i)) = &w.pot_report {
                let n = m.signals.len();
                self.scratch[..n].iter_mut().for_each(|v| *v = 0.0);
                self.scratch[*i] = clamp(self.pot_deg, m, *i);
                tx.push(m.encode(&self.scratch[..n]).map_err(|e| {
                    ControllerError::Protocol(format!("cannot encode the pot report: {e}"))
                })?);
            }
            let period = SimTime::from_secs_f64(self.params.report_period_s)
                .unwrap_or(SimTime::from_millis(10));
            while self.next_report <= now {
                self.next_report += period;
            }
        }
        if let Some(hb) = &mut self.heartbeat {
            hb.send_due(now, tx)?;
        }
        Ok(())
    }
}

impl Controller for CpmMotion {
    fn info(&self) -> DutInfo {
        DutInfo {
            name: "cpm-motion (002 reference: NI PCI-7340 PID + PVT contours)".into(),
            transport: "in-process".into(),
            version: Some(env!("CARGO_PKG_VERSION").into()),
        }
    }

    fn step(
        &mut self,
        now: SimTime,
        rx: &[TimedFrame],
        tx: &mut Vec<CanFrame>,
    ) -> Result<(), ControllerError> {
        self.decode(rx);
        let ts = self.params.pid_period_s;
        let samples = match self.last_wake {
            None => 1,
            Some(prev) => {
                let el = now.saturating_sub(prev).as_secs_f64();
                ((el / ts).round() as u64).clamp(1, 1000)
            }
        };
        self.last_wake = Some(now);
        if let Some(x) = self.encoder {
            if self.pid.n == 0 && self.phase == Phase::Idle && self.zero.is_none() {
                // The board enables the loop where the axis stands.
                self.pid.reset_at(x);
                self.target = x;
            }
            let t_end = now.as_secs_f64();
            if let Some((inputs, run)) = self.panel {
                self.on_panel(inputs, run, t_end - (samples - 1) as f64 * ts);
            }
            for k in (0..samples).rev() {
                self.sample(t_end - k as f64 * ts, x);
            }
        }
        self.encode(now, tx)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gains(kp: f64, ki: f64, kd: f64, kv: f64) -> NiGains {
        NiGains {
            kp,
            ki,
            il: 32767.0,
            kd,
            td: 2.0,
            kv,
            vff: 0.0,
            aff: 0.0,
        }
    }

    #[test]
    fn proportional_term_is_dac_lsb_per_count() {
        let mut pid = NiPid::new(gains(814.0, 0.0, 0.0, 0.0));
        assert_eq!(pid.update(10.0, 0.0), 8140.0);
        // Clamped to the 16-bit DAC.
        assert_eq!(pid.update(100.0, 0.0), 32767.0);
        assert_eq!(pid.update(-100.0, 0.0), -32767.0);
        assert!((8140.0 * VOLTS_PER_LSB - 2.484).abs() < 1e-3);
    }

    #[test]
    fn integral_sums_the_error_and_divides_by_256() {
        let mut pid = NiPid::new(gains(0.0, 256.0, 0.0, 0.0));
        // Σe after n samples of e = 3 is 3n; I = Ki·Σ/256 = 3n.
        for n in 1..=10 {
            assert_eq!(pid.update(3.0, 0.0), 3.0 * f64::from(n));
        }
        // Ilim bounds Σ/256: with Ilim = 2 the term saturates at Ki·2 = 512.
        let mut pid = NiPid::new(NiGains {
            il: 2.0,
            ..gains(0.0, 256.0, 0.0, 0.0)
        });
        for _ in 0..1000 {
            pid.update(3.0, 0.0);
        }
        assert_eq!(pid.update(3.0, 0.0), 512.0);
        assert_eq!(pid.integral_sum(), 512.0);
    }

    #[test]
    fn derivative_and_velocity_are_taken_every_td_samples_and_held() {
        // Kd = 10, Td = 2: D is recomputed on samples 0, 2, 4 … from the error change over Td.
        let mut pid = NiPid::new(gains(0.0, 0.0, 10.0, 0.0));
        let outs: Vec<f64> = [1.0, 2.0, 3.0, 4.0, 5.0]
            .iter()
            .map(|&e| pid.update(e, 0.0))
            .collect();
        assert_eq!(outs, [10.0, 10.0, 20.0, 20.0, 20.0]);
        // Kv opposes the encoder's motion: x rising 1 count per sample moves 2 counts per Td,
        // so from sample 2 on the term is −Kv·2 (no error: the trajectory follows the encoder).
        let mut pid = NiPid::new(gains(0.0, 0.0, 0.0, 5.0));
        pid.reset_at(0.0);
        let outs: Vec<f64> = (0..5)
            .map(|x| pid.update(f64::from(x), f64::from(x)))
            .collect();
        assert_eq!(outs, [0.0, 0.0, -10.0, -10.0, -10.0]);
    }

    #[test]
    fn rezero_keeps_the_loop_output() {
        let g = gains(100.0, 50.0, 300.0, 200.0);
        let (mut a, mut b) = (NiPid::new(g), NiPid::new(g));
        for k in 0..20 {
            let (r, x) = (f64::from(k) * 3.0, f64::from(k) * 2.9);
            a.update(r, x);
            b.update(r, x);
        }
        b.rezero(12_345.0);
        for k in 20..40 {
            let (r, x) = (f64::from(k) * 3.0, f64::from(k) * 2.9);
            let (ya, yb) = (a.update(r, x), b.update(r - 12_345.0, x - 12_345.0));
            assert!((ya - yb).abs() < 1e-6, "{ya} vs {yb}");
        }
    }

    /// The report after the encoder jumps `jump` counts away from where an idle loop holds it
    /// (following error +`jump`): following error, state, fault and trip bit.
    fn report_after_a_jump(jump: f64) -> (f64, f64, f64, f64) {
        let dbc = Dbc::parse(include_str!("../../../scenarios/cpm/cpm.dbc")).expect("cpm.dbc");
        let g = gains(800.0, 400.0, 2500.0, 500.0);
        let mut c = CpmMotion::new(&dbc, &MotionParams::default(), &g).expect("controller");
        let fb = dbc.message(CpmMotion::FEEDBACK).expect("feedback").clone();
        let rep = dbc.message(CpmMotion::REPORT).expect("report").clone();
        let at = |t: SimTime, counts: f64| TimedFrame {
            t,
            frame: fb.encode(&[counts, 0.0, 0.0]).expect("feedback encodes"),
        };
        let mut tx = Vec::new();
        c.step(SimTime::ZERO, &[at(SimTime::ZERO, 0.0)], &mut tx)
            .expect("step");
        tx.clear();
        let t = SimTime::from_millis(10);
        c.step(t, &[at(t, -jump)], &mut tx).expect("step");
        let f = tx.iter().find(|f| f.id() == rep.id).expect("a report");
        let mut v = vec![0.0; rep.signals.len()];
        rep.decode(f, &mut v).expect("report decodes");
        let get = |name: &str| v[rep.signal_index(name).expect(name)];
        (
            get("report_following_error_counts"),
            get("report_state"),
            get("report_fault_code"),
            get("report_following_error_trip"),
        )
    }

    /// Section 4.1.1's trip, of either sign: the report names the trip and carries the error at
    /// it, not a value clamped to the limit (a positive trip used to read exactly +32767, the
    /// limit itself, and pass a `|e| <= 32767` check).
    #[test]
    fn a_following_error_trip_of_either_sign_is_reported_as_a_trip_with_its_error() {
        for jump in [32_768.0, 40_000.0, -32_768.0, -40_000.0] {
            let (e, st, f, trip) = report_after_a_jump(jump);
            assert_eq!(e, jump, "the error at the trip, unclamped");
            assert_eq!(st, f64::from(state::TRIPPED), "{jump}");
            assert_eq!(f, f64::from(fault::FOLLOWING_ERROR), "{jump}");
            assert_eq!(trip, 1.0, "{jump}");
        }
        // At the limit (|e| = 32,767, not beyond it) the loop runs on: no trip.
        for jump in [32_767.0, -32_767.0] {
            let (e, st, f, trip) = report_after_a_jump(jump);
            assert_eq!((e, st, f, trip), (jump, f64::from(state::IDLE), 0.0, 0.0));
        }
    }

    #[test]
    fn gains_must_be_ni_integers_in_range() {
        let t: toml::Table =
            toml::from_str("kp = 814\nkd = 4477\nki = 8605\nkv = 2907").expect("toml");
        let g = NiGains::from_table(&t, "dut.gains[0]").expect("table 5");
        assert_eq!((g.td, g.il), (2.0, 32767.0));
        for (text, field) in [
            ("kp = 40000", "kp"),
            ("kp = 1\nki = 0.5", "ki"),
            ("kp = 1\ntd = 64", "td"),
            ("kp = nan", "kp"),
        ] {
            let t: toml::Table = toml::from_str(text).expect("toml");
            let e = NiGains::from_table(&t, "dut.gains[2]").expect_err(text);
            assert!(
                e.to_string().contains(&format!("dut.gains[2].{field}")),
                "{e}"
            );
        }
        let t: toml::Table = toml::from_str("kp = 1\nkf = 2").expect("toml");
        let e = NiGains::from_table(&t, "dut.gains[0]").expect_err("unknown");
        assert!(e.to_string().contains("kf"), "{e}");
    }

    #[test]
    fn params_are_checked() {
        let t: toml::Table = toml::from_str("pid_period_s = 0.01").expect("toml");
        let e = MotionParams::from_table(&t).expect_err("too slow");
        assert!(
            e.to_string().contains("pid_period_s") && e.to_string().contains("5e-3"),
            "{e}"
        );
        let t: toml::Table =
            toml::from_str("pot_filter = \"bessel\"\npot_filter_cutoff_hz = 600.0").expect("toml");
        let e = MotionParams::from_table(&t).expect_err("over Nyquist");
        assert!(e.to_string().contains("Nyquist"), "{e}");
        for text in ["test_move_in = 30.0", "test_move_speed_in_s = 0.0"] {
            let t: toml::Table = toml::from_str(text).expect("toml");
            let e = MotionParams::from_table(&t).expect_err(text);
            assert!(e.to_string().contains("section 4.1.1"), "{e}");
        }
        let t: toml::Table = toml::from_str("motion = \"test_move\"").expect("toml");
        let p = MotionParams::from_table(&t).expect("valid");
        assert_eq!(
            (p.motion, p.test_move_in, p.test_move_speed_in_s),
            (MotionMode::TestMove, 1.0, 0.04)
        );
        let t: toml::Table = toml::from_str("pot_filter = \"inverse_chebyshev\"").expect("toml");
        let p = MotionParams::from_table(&t).expect("valid");
        assert_eq!(p.pot_filter, PotFilterKind::InverseChebyshev);
        assert_eq!(p.counts_per_in(), 10_000.0);
    }

    #[test]
    fn knee_table_passes_through_appendix_a() {
        let t = KneeTable::appendix_a();
        for (i, s) in KneeTable::SLIDER_IN.iter().enumerate() {
            let deg = 15.0 * i as f64;
            assert!((t.knee(*s).0 - deg).abs() < 1e-9);
            assert!((t.slider(deg) - s).abs() < 1e-9);
            assert!(t.knee(*s).1 < 0.0);
        }
    }

    #[test]
    fn pvt_contour_turns_the_knee_at_constant_angular_velocity() {
        let (table, p) = (KneeTable::appendix_a(), MotionParams::default());
        let speed = 750.0 / 60.0;
        let pvt = Pvt::knee_move(
            120.0,
            0.0,
            speed,
            p.knee_accel_deg_s2,
            p.pvt_interval_s,
            |d| CpmMotion::counts_of(&table, &p, d),
        );
        // 120° at 12.5 °/s plus one ramp time (speed/accel).
        let expected = 120.0 / speed + speed / p.knee_accel_deg_s2;
        assert!((pvt.duration() - expected).abs() < p.pvt_interval_s + 1e-9);
        assert_eq!(pvt.direction(), 1.0, "extension is forward");
        // In the cruise, the knee angle of the interpolated counts moves 12.5 °/s.
        let s_zero = KneeTable::SLIDER_IN[8] - p.home_offset_in;
        let knee_at = |t: f64| table.knee(s_zero + pvt.at(t).0 / p.counts_per_in()).0;
        let mut t = 0.5;
        while t < pvt.duration() - 0.5 {
            let w = (knee_at(t + 0.001) - knee_at(t)) / 0.001;
            assert!((w + speed).abs() < 0.01 * speed, "at {t}: {w} °/s");
            t += 0.0371;
        }
        // The ends are the angles asked for.
        assert!((knee_at(0.0) - 120.0).abs() < 1e-6 && knee_at(pvt.duration()).abs() < 1e-6);
    }
}
