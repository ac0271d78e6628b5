//! Appendix A's parameters (`[dut.params]`) and the F/E sine's sample table.

use super::*;

/// Controller parameters (`[dut.params]`); every field optional, every default Appendix A's
/// final controller (`SVn` names the code's variable).
#[derive(Copy, Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HybridParams {
    /// F/E displacement Kp, in/s per degree. Default 0.04 (SV7).
    pub fe_kp: f64,
    /// F/E displacement Ki. Default 0 (SV8).
    pub fe_ki: f64,
    /// F/E displacement Kd. Default 0.01 (SV9).
    pub fe_kd: f64,
    /// Triceps reference load, lbf. Default 8 (SV10); Appendix B varies it over 8/12/16.
    pub triceps_load_lbf: f64,
    /// Triceps load Kp, in/s per lbf. Default 0.8 (SV16).
    pub triceps_kp: f64,
    /// Triceps load Ki. Default 0.07 (SV17).
    pub triceps_ki: f64,
    /// Triceps load Kd. Default 0 (SV18).
    pub triceps_kd: f64,
    /// Brachialis minimum load, lbf: below it the F/E roles switch. Default 1.5 (SV19).
    pub brachialis_min_lbf: f64,
    /// Brachialis load Kp. Default 0.1 (SV25).
    pub brachialis_kp: f64,
    /// Brachialis load Ki. Default 0.0005 (SV26).
    pub brachialis_ki: f64,
    /// Brachialis load Kd. Default 0 (SV27).
    pub brachialis_kd: f64,
    /// P/S displacement Kp, lbf per degree. Default 0.4 (SV34).
    pub ps_kp: f64,
    /// P/S displacement Ki. Default 0.008 (SV35).
    pub ps_ki: f64,
    /// P/S displacement Kd. Default 0.006 (SV36).
    pub ps_kd: f64,
    /// Biceps minimum load, lbf. Default 0.75 (SV37); Appendix B varies 0.75/1/1.25.
    pub biceps_min_lbf: f64,
    /// Biceps load Kp. Default 0.3 (SV43).
    pub biceps_kp: f64,
    /// Biceps load Ki. Default 0.06 (SV44).
    pub biceps_ki: f64,
    /// Biceps load Kd. Default 0.002 (SV45).
    pub biceps_kd: f64,
    /// Pronator teres minimum load, lbf. Default 0.75 (SV46).
    pub pronator_teres_min_lbf: f64,
    /// Pronator teres load Kp. Default 0.3 (SV52).
    pub pronator_teres_kp: f64,
    /// Pronator teres load Ki. Default 0.06 (SV53).
    pub pronator_teres_ki: f64,
    /// Pronator teres load Kd. Default 0.002 (SV54).
    pub pronator_teres_kd: f64,
    /// Iterations before the code leaves its loop and stops every axis. Default 499
    /// (`While (SV0 < 500)` from `SV0 = 1`).
    pub samples: u32,
    /// The pause at the end of each iteration, s. Default 0.02 (`DWL 0.02`).
    pub dwell_s: f64,
    /// Extra time of branch 1 (triceps displacement, brachialis load) beyond the loop period,
    /// s. Default 0.0067: design value making an iteration 66.7 ms with a 0.04 s loop period
    /// (see the module docs); Figure 46 shows the length varies but gives no per-branch figures.
    pub branch1_extra_s: f64,
    /// Extra time of branches 2 and 3 (brachialis displacement, triceps load), s. Default
    /// 0.0067: design value, as `branch1_extra_s`.
    pub branch23_extra_s: f64,
    /// The code's own F/E reference generator (`SV1`), indexed by the sample counter; `None`
    /// (the default): `fe_setpoint_deg` from the bus.
    pub fe_sine: Option<SampleSine>,
    /// The code's own P/S reference generator (`SV28`); `None`: `ps_setpoint_deg`.
    pub ps_sine: Option<SampleSine>,
}

/// A reference indexed by the loop's sample counter `SV0` (Appendix A's `SV1` and `SV28`):
/// `offset + amplitude·sin(360°·(SV0 − start)/period + phase)` for `start < SV0 ≤ start +
/// cycles·period`, and its value at the start before and after. Appendix A's F/E reference is
/// `{ offset_deg = 90, amplitude_deg = 45, start_sample = 100, period_samples = 150, cycles = 2 }`
/// in anatomical degrees (its `45*SIN(360*(SV0-100)/150)` about 90°); its P/S one, `-90 +
/// 60*(1 - cos)`, is `{ offset_deg = -30, amplitude_deg = 60, phase_deg = -90, ... }`.
#[derive(Copy, Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampleSine {
    /// Middle value, deg.
    pub offset_deg: f64,
    /// Amplitude, deg.
    pub amplitude_deg: f64,
    /// Phase at the start, deg (default 0).
    #[serde(default)]
    pub phase_deg: f64,
    /// The value of `SV0` at which the sine starts.
    pub start_sample: u32,
    /// Samples per cycle.
    pub period_samples: u32,
    /// Whole cycles.
    pub cycles: u32,
}

/// The full names of an `fe_sine` generator's checked fields under `dut.params` (offset,
/// amplitude, phase, period), for both of 000's controllers.
pub(crate) const FE_SINE_FIELDS: [&str; 4] = [
    "fe_sine.offset_deg",
    "fe_sine.amplitude_deg",
    "fe_sine.phase_deg",
    "fe_sine.period_samples",
];

impl SampleSine {
    /// The reference at sample counter `sv0`.
    pub fn at(&self, sv0: u32) -> f64 {
        let end =
            u64::from(self.start_sample) + u64::from(self.period_samples) * u64::from(self.cycles);
        let turns = if sv0 <= self.start_sample || u64::from(sv0) > end {
            0.0
        } else {
            f64::from(sv0 - self.start_sample) / f64::from(self.period_samples)
        };
        self.offset_deg
            + self.amplitude_deg
                * (std::f64::consts::TAU * turns + self.phase_deg.to_radians()).sin()
    }

    /// Checks the fields; `names` are their full names under `dut.params` (offset, amplitude,
    /// phase, period).
    pub(crate) fn validate(&self, names: [&'static str; 4]) -> Result<(), DutError> {
        check(names[0], self.offset_deg, -360.0..=360.0, "-360..=360 deg")?;
        check(
            names[1],
            self.amplitude_deg,
            -360.0..=360.0,
            "-360..=360 deg",
        )?;
        check(names[2], self.phase_deg, -360.0..=360.0, "-360..=360 deg")?;
        check(
            names[3],
            f64::from(self.period_samples),
            1.0..=1e7,
            "1..=10000000",
        )
    }
}

impl Default for HybridParams {
    fn default() -> Self {
        HybridParams {
            fe_kp: 0.04,
            fe_ki: 0.0,
            fe_kd: 0.01,
            triceps_load_lbf: 8.0,
            triceps_kp: 0.8,
            triceps_ki: 0.07,
            triceps_kd: 0.0,
            brachialis_min_lbf: 1.5,
            brachialis_kp: 0.1,
            brachialis_ki: 0.0005,
            brachialis_kd: 0.0,
            ps_kp: 0.4,
            ps_ki: 0.008,
            ps_kd: 0.006,
            biceps_min_lbf: 0.75,
            biceps_kp: 0.3,
            biceps_ki: 0.06,
            biceps_kd: 0.002,
            pronator_teres_min_lbf: 0.75,
            pronator_teres_kp: 0.3,
            pronator_teres_ki: 0.06,
            pronator_teres_kd: 0.002,
            samples: 499,
            dwell_s: 0.02,
            branch1_extra_s: 0.0067,
            branch23_extra_s: 0.0067,
            fe_sine: None,
            ps_sine: None,
        }
    }
}

/// Parses `[dut.params]` into `T` over its defaults.
pub(crate) fn parse_table<T: serde::de::DeserializeOwned>(
    table: &toml::Table,
) -> Result<T, DutError> {
    T::deserialize(toml::Value::Table(table.clone())).map_err(|e| DutError::Schema {
        table: "dut.params".into(),
        message: e.to_string().trim_end().into(),
    })
}

/// `Ok` when `range` contains `v` (NaN fails), else the error naming `dut.params.<field>`.
pub(crate) fn check(
    field: &'static str,
    v: f64,
    range: std::ops::RangeInclusive<f64>,
    allowed: &'static str,
) -> Result<(), DutError> {
    if range.contains(&v) {
        Ok(())
    } else {
        Err(DutError::OutOfRange {
            table: "dut.params".into(),
            field,
            value: v,
            allowed,
        })
    }
}

impl HybridParams {
    /// Parses and checks `[dut.params]`.
    pub fn from_table(table: &toml::Table) -> Result<Self, DutError> {
        let p: HybridParams = parse_table(table)?;
        p.validate()?;
        Ok(p)
    }

    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), DutError> {
        let gains = [
            ("fe_kp", self.fe_kp),
            ("fe_ki", self.fe_ki),
            ("fe_kd", self.fe_kd),
            ("triceps_kp", self.triceps_kp),
            ("triceps_ki", self.triceps_ki),
            ("triceps_kd", self.triceps_kd),
            ("brachialis_kp", self.brachialis_kp),
            ("brachialis_ki", self.brachialis_ki),
            ("brachialis_kd", self.brachialis_kd),
            ("ps_kp", self.ps_kp),
            ("ps_ki", self.ps_ki),
            ("ps_kd", self.ps_kd),
            ("biceps_kp", self.biceps_kp),
            ("biceps_ki", self.biceps_ki),
            ("biceps_kd", self.biceps_kd),
            ("pronator_teres_kp", self.pronator_teres_kp),
            ("pronator_teres_ki", self.pronator_teres_ki),
            ("pronator_teres_kd", self.pronator_teres_kd),
        ];
        for (f, v) in gains {
            check(f, v, 0.0..=100.0, "0..=100")?;
        }
        for (f, v) in [
            ("triceps_load_lbf", self.triceps_load_lbf),
            ("brachialis_min_lbf", self.brachialis_min_lbf),
            ("biceps_min_lbf", self.biceps_min_lbf),
            ("pronator_teres_min_lbf", self.pronator_teres_min_lbf),
        ] {
            check(f, v, 0.0..=50.0, "0..=50 lbf")?;
        }
        check(
            "samples",
            f64::from(self.samples),
            1.0..=1e7,
            "1..=10000000",
        )?;
        for (f, v) in [
            ("dwell_s", self.dwell_s),
            ("branch1_extra_s", self.branch1_extra_s),
            ("branch23_extra_s", self.branch23_extra_s),
        ] {
            check(f, v, 0.0..=10.0, "0..=10 s")?;
        }
        if let Some(g) = &self.fe_sine {
            g.validate(FE_SINE_FIELDS)?;
        }
        if let Some(g) = &self.ps_sine {
            g.validate([
                "ps_sine.offset_deg",
                "ps_sine.amplitude_deg",
                "ps_sine.phase_deg",
                "ps_sine.period_samples",
            ])?;
        }
        Ok(())
    }
}
