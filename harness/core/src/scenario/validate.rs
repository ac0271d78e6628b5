//! Range checks with messages naming the file and the field, and calibration files.

use super::*;

/// Whether `s` can name a DBC signal: letters, digits and `_`, not starting with a digit.
pub fn valid_signal_name(s: &str) -> bool {
    !s.is_empty()
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !s.starts_with(|c: char| c.is_ascii_digit())
}

/// Maps a path as a scenario writes it to the path it stands for and that file's contents.
pub type Files<'a> = dyn Fn(&str) -> (PathBuf, std::io::Result<String>) + 'a;

pub(super) struct Validator<'a> {
    pub(super) file: &'a str,
    pub(super) files: &'a Files<'a>,
}

impl Validator<'_> {
    pub(super) fn invalid(
        &self,
        field: &str,
        value: impl ToString,
        allowed: &str,
    ) -> ScenarioError {
        ScenarioError::Invalid {
            file: self.file.into(),
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }

    /// `Ok(x)` when `r` contains `x` (so NaN fails), else the error naming `field` and `r`.
    pub(super) fn in_range<T: PartialOrd + std::fmt::Display + Copy>(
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

    pub(super) fn secs_in(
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
    pub(super) fn read(&self, rel: &str, field: &str) -> Result<(PathBuf, String), ScenarioError> {
        let (path, text) = (self.files)(rel);
        let text = text.map_err(|source| ScenarioError::Read {
            file: format!("{} ({field} in {})", path.display(), self.file),
            source,
        })?;
        Ok((path, text))
    }

    pub(super) fn reference(&self, raw: RawReference) -> Result<ReferencePlan, ScenarioError> {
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

    pub(super) fn thresholds(&self, t: Thresholds) -> Result<Thresholds, ScenarioError> {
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
pub(super) fn calibration_params(
    text: &str,
) -> Result<(toml::Table, Option<PassVariation>), String> {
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
