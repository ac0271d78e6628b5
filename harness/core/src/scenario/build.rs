//! The steps of [`Scenario::from_toml_with`]: the file parsed with its foreign sections set
//! apart, then each group of fields (calibration, timing, grading, harness signals, channels)
//! validated on its own.

use super::*;
use std::collections::BTreeMap;

/// Timing fields, validated.
pub(super) struct Timing {
    pub(super) loop_period: SimTime,
    pub(super) loop_phase: SimTime,
    pub(super) trace_period: SimTime,
}

/// The file as core reads it, and its top-level tables core does not define (for their owners).
/// Every other unknown key is an error naming it; errors inside core's tables keep the toml
/// deserializer's line and column.
pub(super) fn parse_raw(
    text: &str,
    file: &str,
) -> Result<(RawScenario, BTreeMap<String, toml::Table>), ScenarioError> {
    let parse = |message: String| ScenarioError::Parse {
        file: file.into(),
        message: message.trim_end().to_string(),
    };
    let de = toml::Deserializer::parse(text).map_err(|e| parse(e.to_string()))?;
    let mut unknown: Vec<String> = Vec::new();
    let raw: RawScenario = serde_ignored::deserialize(de, |path| match path {
        serde_ignored::Path::Map {
            parent: serde_ignored::Path::Root,
            key,
        } => unknown.push(key),
        // Core's nested tables deny unknown fields, so nothing below the top level is ignored
        // (kept for safety: named in full).
        other => unknown.push(other.to_string()),
    })
    .map_err(|e| parse(e.to_string()))?;
    let mut sections = BTreeMap::new();
    if unknown.is_empty() {
        return Ok((raw, sections));
    }
    let mut doc: toml::Table = toml::from_str(text).map_err(|e| parse(e.to_string()))?;
    for key in unknown {
        match doc.remove(&key) {
            Some(toml::Value::Table(t)) => {
                sections.insert(key, t);
            }
            _ => {
                return Err(parse(format!(
                    "{}unknown field `{key}`{}: a scenario's top level holds {} and the tables \
                     {} (and its rig's own)",
                    line_of(text, &key).map_or(String::new(), |l| format!("line {l}: ")),
                    crate::suggest::did_you_mean(&key, TOP_LEVEL_FIELDS.iter().copied()),
                    TOP_LEVEL_FIELDS.join(", "),
                    TOP_LEVEL_TABLES.join(", ")
                )))
            }
        }
    }
    Ok((raw, sections))
}

/// The line (from 1) on which top-level key `key` is written, if the text parses.
fn line_of(text: &str, key: &str) -> Option<usize> {
    let doc = toml::de::DeTable::parse(text).ok()?;
    let start = doc
        .get_ref()
        .keys()
        .find(|k| k.get_ref().as_ref() == key)?
        .span()
        .start;
    Some(text.get(..start)?.matches('\n').count() + 1)
}

/// The plain (non-table) keys of a scenario's top level, for messages about an unknown one.
pub const TOP_LEVEL_FIELDS: &[&str] = &[
    "name",
    "description",
    "plant",
    "duration_s",
    "trials",
    "seed",
    "reference_signal",
    "calibration",
    "trace_period_s",
];

/// The tables of a scenario's top level that core defines, for messages about a section nobody
/// owns (a misspelt `[gradng]` is such a section).
pub const TOP_LEVEL_TABLES: &[&str] = &[
    "reference",
    "references",
    "dut",
    "bus",
    "loop_period",
    "plant_params",
    "grading",
    "compare",
    "watchdog",
    "realtime",
];

impl Validator<'_> {
    /// Reads calibration file `rel`: its `[plant_params]` go under the scenario's own (a key
    /// the scenario gives wins), its pass variation applies where the scenario sets none.
    /// Returns the calibration's path as resolved.
    pub(super) fn calibration(
        &self,
        rel: &str,
        plant_params: &mut toml::Table,
        raw_loop: &mut RawLoop,
    ) -> Result<PathBuf, ScenarioError> {
        let (path, text) = self.read(rel, "calibration")?;
        let shown = format!("{} (calibration in {})", path.display(), self.file);
        let (fitted, pass_variation) =
            validate::calibration_params(&text).map_err(|message| ScenarioError::Parse {
                file: shown.clone(),
                message,
            })?;
        for (k, x) in fitted {
            plant_params.entry(k).or_insert(x);
        }
        if raw_loop.pass_variation.is_none() {
            raw_loop.pass_variation = pass_variation;
        }
        Ok(path)
    }

    /// The loop period, its first wake-up, its jitter and pass variation, and the trace period.
    pub(super) fn timing(
        &self,
        raw_loop: &RawLoop,
        trace_period_s: Option<f64>,
    ) -> Result<Timing, ScenarioError> {
        let loop_period = self.secs_in(
            "loop_period.period_s",
            raw_loop.period_s.unwrap_or(0.005),
            0.000_01..=10.0,
        )?;
        let loop_phase = self.secs_in(
            "loop_period.phase_s",
            raw_loop.phase_s.unwrap_or(0.001),
            0.0..=10.0,
        )?;
        match raw_loop.jitter {
            Some(Jitter::Uniform { max_s }) if !(0.0..=1.0).contains(&max_s) => {
                return Err(self.invalid("loop_period.jitter.max_s", max_s, "0..=1 s"))
            }
            Some(Jitter::Normal { sd_s }) if !(0.0..=1.0).contains(&sd_s) => {
                return Err(self.invalid("loop_period.jitter.sd_s", sd_s, "0..=1 s"))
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
                return Err(self.invalid(
                    field,
                    value,
                    "0 up to (not including) loop_period.period_s (3 sd_s for normal)",
                ));
            }
        }
        let trace_period = self.secs_in(
            "trace_period_s",
            trace_period_s.unwrap_or(loop_period.as_secs_f64()),
            0.000_01..=10.0,
        )?;
        Ok(Timing {
            loop_period,
            loop_phase,
            trace_period,
        })
    }

    /// `[grading]` without its channels (see [`Validator::channels`]).
    pub(super) fn grading(&self, g: &RawGrading, primary: bool) -> Result<Grading, ScenarioError> {
        let signal = match g.signal.as_deref() {
            None | Some("measured") => GradedSignal::Measured,
            Some("truth") => GradedSignal::Truth,
            Some(other) => {
                return Err(self.invalid(
                    "grading.signal",
                    format!("\"{other}\""),
                    "\"measured\" or \"truth\"",
                ))
            }
        };
        Ok(Grading {
            signal,
            band_frac: self.in_range(
                "grading.band_pct",
                g.band_pct.unwrap_or(5.0),
                0.01..=100.0,
            )? / 100.0,
            steady_window_s: self.in_range(
                "grading.steady_window_s",
                g.steady_window_s.unwrap_or(1.0),
                0.001..=86_400.0,
            )?,
            stability_window_s: self.in_range(
                "grading.stability_window_s",
                g.stability_window_s.unwrap_or(3.0),
                0.01..=86_400.0,
            )?,
            oscillation_threshold: self.in_range(
                "grading.oscillation_threshold",
                g.oscillation_threshold.unwrap_or(2.0),
                0.0..=1e6,
            )?,
            pass: self.thresholds(g.pass.clone())?,
            channels: Vec::new(),
            primary,
        })
    }

    /// The `[references.<name>]` as named harness signals, in name order. A reference (the
    /// primary one or a named one) that starts changing only after the run ends would grade
    /// nothing (a table of n/a): refused, naming the field.
    pub(super) fn harness_signals(
        &self,
        references: BTreeMap<String, RawReference>,
        reference: &ReferencePlan,
        duration: SimTime,
    ) -> Result<Vec<(String, Reference)>, ScenarioError> {
        let mut harness_signals = Vec::new();
        for (name, r) in references {
            let field = format!("references.{name}");
            if !valid_signal_name(&name) {
                return Err(self.invalid(
                    &field,
                    format!("\"{name}\""),
                    "a DBC signal name (letters, digits, _)",
                ));
            }
            match self.reference(r) {
                Ok(ReferencePlan::Single(r)) => harness_signals.push((name, r)),
                Ok(ReferencePlan::Sweep { .. }) => {
                    return Err(self.invalid(&field, "sweep", "a single reference (not a sweep)"))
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
        let starts =
            std::iter::once(("reference".to_string(), reference)).filter_map(|(f, p)| match p {
                ReferencePlan::Single(r) => Some((f, r)),
                ReferencePlan::Sweep { .. } => None,
            });
        let named = harness_signals
            .iter()
            .map(|(n, r)| (format!("references.{n}"), r));
        let duration_s = duration.as_secs_f64();
        for (field, r) in starts.chain(named) {
            if let Some((key, t)) = r.start_s() {
                if t >= duration_s {
                    return Err(self.invalid(
                        &format!("{field}.{key}"),
                        t,
                        &format!(
                            "before duration_s ({duration_s} s): the reference would change only after the run"
                        ),
                    ));
                }
            }
        }
        Ok(harness_signals)
    }

    /// `[[grading.channels]]`, each with exactly one reference and its limits in range. A
    /// reference naming a harness signal is resolved when the run binds its DBC (the rig's own
    /// sections may add signals core does not know), and refused there if nothing sends it.
    pub(super) fn channels(&self, raw: Vec<RawChannel>) -> Result<Vec<Channel>, ScenarioError> {
        raw.into_iter()
            .enumerate()
            .map(|(i, c)| {
                let field = |f: &str| format!("grading.channels[{i}].{f}");
                let reference = match (c.reference, c.target, c.target_param) {
                    (None, None, Some(p)) => ChannelReference::CaseParam(p),
                    (Some(r), None, None) if r.starts_with("report_") => {
                        ChannelReference::Report(r)
                    }
                    (Some(r), None, None) if valid_signal_name(&r) => ChannelReference::Harness(r),
                    (Some(r), None, None) => {
                        return Err(self.invalid(
                            &field("reference"),
                            format!("\"{r}\""),
                            "a DBC signal name (letters, digits, _): the primary reference's, \
                             a [references] name, a rig section's signal or a report_* signal",
                        ))
                    }
                    (None, Some(t), None) if t.is_finite() => ChannelReference::Target(t),
                    _ => {
                        return Err(self.invalid(
                            &field("reference"),
                            "given",
                            "exactly one of `reference` (a signal name), `target` (a number) \
                             or `target_param` (a case parameter)",
                        ))
                    }
                };
                let from_s =
                    self.in_range(&field("from_s"), c.from_s.unwrap_or(0.0), 0.0..=86_400.0)?;
                let max_lag_s =
                    self.in_range(&field("max_lag_s"), c.max_lag_s.unwrap_or(2.0), 0.0..=600.0)?;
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
                        self.in_range(&field(&format!("pass.{name}")), x, 0.0..=1e9)?;
                    }
                }
                Ok(Channel {
                    name: c.name,
                    reference,
                    probe: c.probe,
                    derivative: c.derivative,
                    remove_lag: c.remove_lag,
                    max_lag_s,
                    from_s,
                    pass: c.pass,
                    table: c.table,
                })
            })
            .collect()
    }
}
