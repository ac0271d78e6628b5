//! The controller's parameters: the NI gain sets, the motion settings and the front panel's inputs.

use super::*;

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
