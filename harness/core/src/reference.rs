//! Reference signals: what the controller under test is asked to follow.
//!
//! The harness publishes the reference to the controller over the bus (a setpoint message), so an
//! external controller is graded on exactly the trajectory an in-process one sees. Every reference
//! is a pure function of time.

use serde::{Deserialize, Serialize};

/// A reference trajectory, in the plant's graded unit (degrees for every shipped plant).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Reference {
    /// A constant value.
    Constant {
        /// The value.
        value: f64,
    },
    /// `from` before `t_s`, `to` from `t_s` on (003 section 6.2: 0° before 1 s, 90° after).
    Step {
        /// Step instant, s.
        t_s: f64,
        /// Value before the step.
        from: f64,
        /// Value from the step on.
        to: f64,
    },
    /// Ramps between `low` and `high` (003 section 4.2.3): `low` until `t0_s`, then `cycles`
    /// repetitions of a rise over `rise_s` and a fall over `fall_s`, then `low`.
    Triangle {
        /// Start of the first rise, s.
        t0_s: f64,
        /// Lower turning value.
        low: f64,
        /// Upper turning value.
        high: f64,
        /// Duration of each rise, s.
        rise_s: f64,
        /// Duration of each fall, s.
        fall_s: f64,
        /// Number of rise-fall cycles.
        cycles: u32,
    },
    /// `offset + amplitude·sin(2π·freq_hz·(t − t0_s) + phase)` from `t0_s` on, for `cycles`
    /// periods when given; before `t0_s` and after the last cycle it holds its starting value
    /// `offset + amplitude·sin(phase)` (so it is continuous). 000's P/S reference
    /// `−90 + 60·(1 − cos ωt)` is offset −30, amplitude 60, phase −90°.
    Sine {
        /// Mean value.
        offset: f64,
        /// Amplitude.
        amplitude: f64,
        /// Frequency, Hz.
        freq_hz: f64,
        /// Start, s.
        t0_s: f64,
        /// Phase at `t0_s`, degrees.
        #[serde(default)]
        phase_deg: f64,
        /// Periods to run (`None`: for ever).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        cycles: Option<f64>,
    },
    /// A recorded or synthetic trace, linearly interpolated; held at its first value before its
    /// first point and at its last value after its last point.
    Trace {
        /// Sample times, s, strictly increasing.
        t_s: Vec<f64>,
        /// Values at those times.
        value: Vec<f64>,
    },
}

impl Reference {
    /// When the reference first changes, s, with the field that sets it (`None`: it never
    /// changes).
    pub fn start_s(&self) -> Option<(&'static str, f64)> {
        match self {
            Reference::Constant { .. } => None,
            Reference::Step { t_s, from, to } => (from != to).then_some(("t_s", *t_s)),
            Reference::Triangle {
                t0_s, low, high, ..
            } => (low != high).then_some(("t0_s", *t0_s)),
            Reference::Sine {
                amplitude, t0_s, ..
            } => (*amplitude != 0.0).then_some(("t0_s", *t0_s)),
            Reference::Trace { t_s, value } => {
                let first = *value.first()?;
                let k = value.iter().position(|v| *v != first)?;
                Some(("t_s", t_s[k.saturating_sub(1)]))
            }
        }
    }

    /// The reference at time `t_s`.
    pub fn value(&self, t_s: f64) -> f64 {
        match self {
            Reference::Constant { value } => *value,
            Reference::Step { t_s: ts, from, to } => {
                if t_s < *ts {
                    *from
                } else {
                    *to
                }
            }
            Reference::Triangle {
                t0_s,
                low,
                high,
                rise_s,
                fall_s,
                cycles,
            } => {
                let period = rise_s + fall_s;
                let tau = t_s - t0_s;
                if tau <= 0.0 || tau >= period * f64::from(*cycles) {
                    return *low;
                }
                let phase = tau % period;
                if phase < *rise_s {
                    low + (high - low) * phase / rise_s
                } else {
                    high - (high - low) * (phase - rise_s) / fall_s
                }
            }
            Reference::Sine {
                offset,
                amplitude,
                freq_hz,
                t0_s,
                phase_deg,
                cycles,
            } => {
                let phase = phase_deg.to_radians();
                let over = cycles.is_some_and(|c| (t_s - t0_s) * freq_hz >= c);
                if t_s < *t0_s || over {
                    offset + amplitude * phase.sin()
                } else {
                    offset
                        + amplitude
                            * (2.0 * std::f64::consts::PI * freq_hz * (t_s - t0_s) + phase).sin()
                }
            }
            Reference::Trace { t_s: ts, value } => interpolate(ts, value, t_s),
        }
    }

    /// Checks the parameters; `Err((field, allowed))` names the first bad one.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        let finite = |x: f64| x.is_finite();
        match self {
            Reference::Constant { value } if !finite(*value) => {
                Err(("value", "a finite number".into()))
            }
            Reference::Step { t_s, from, to } => {
                if !(t_s.is_finite() && *t_s >= 0.0) {
                    Err(("t_s", "a finite time >= 0".into()))
                } else if !(finite(*from) && finite(*to)) {
                    Err(("from/to", "finite numbers".into()))
                } else {
                    Ok(())
                }
            }
            Reference::Triangle {
                t0_s,
                low,
                high,
                rise_s,
                fall_s,
                cycles,
            } => {
                if !(t0_s.is_finite() && *t0_s >= 0.0) {
                    Err(("t0_s", "a finite time >= 0".into()))
                } else if !(finite(*low) && finite(*high)) {
                    Err(("low/high", "finite numbers".into()))
                } else if !(rise_s.is_finite() && *rise_s > 0.0) {
                    Err(("rise_s", "a duration > 0".into()))
                } else if !(fall_s.is_finite() && *fall_s > 0.0) {
                    Err(("fall_s", "a duration > 0".into()))
                } else if *cycles == 0 {
                    Err(("cycles", "1 or more".into()))
                } else {
                    Ok(())
                }
            }
            Reference::Sine {
                offset,
                amplitude,
                freq_hz,
                t0_s,
                phase_deg,
                cycles,
            } => {
                if !phase_deg.is_finite() {
                    Err(("phase_deg", "a finite angle".into()))
                } else if cycles.is_some_and(|c| !(c.is_finite() && c > 0.0)) {
                    Err(("cycles", "a number of periods > 0".into()))
                } else if !(finite(*offset) && finite(*amplitude)) {
                    Err(("offset/amplitude", "finite numbers".into()))
                } else if !(freq_hz.is_finite() && *freq_hz > 0.0) {
                    Err(("freq_hz", "a frequency > 0".into()))
                } else if !(t0_s.is_finite() && *t0_s >= 0.0) {
                    Err(("t0_s", "a finite time >= 0".into()))
                } else {
                    Ok(())
                }
            }
            Reference::Trace { t_s, value } => check_trace(t_s, value),
            Reference::Constant { .. } => Ok(()),
        }
    }
}

fn check_trace(t_s: &[f64], value: &[f64]) -> Result<(), (&'static str, String)> {
    if t_s.is_empty() || t_s.len() != value.len() {
        return Err((
            "t_s/value",
            format!(
                "two columns of equal, non-zero length (got {} times, {} values)",
                t_s.len(),
                value.len()
            ),
        ));
    }
    if let Some(i) = t_s
        .windows(2)
        .position(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
    {
        return Err((
            "t_s",
            format!(
                "strictly increasing times (row {} is not after row {})",
                i + 2,
                i + 1
            ),
        ));
    }
    if let Some(i) = t_s.iter().chain(value).position(|x| !x.is_finite()) {
        return Err((
            "t_s/value",
            format!("finite numbers (entry {} is not)", i + 1),
        ));
    }
    Ok(())
}

/// Linear interpolation in a sorted table, clamped at both ends.
fn interpolate(ts: &[f64], vs: &[f64], t: f64) -> f64 {
    match ts.len() {
        0 => f64::NAN,
        _ if t <= ts[0] => vs[0],
        n if t >= ts[n - 1] => vs[n - 1],
        _ => {
            let i = ts.partition_point(|&x| x <= t);
            let (t0, t1, v0, v1) = (ts[i - 1], ts[i], vs[i - 1], vs[i]);
            v0 + (v1 - v0) * (t - t0) / (t1 - t0)
        }
    }
}

/// Parses a two-column CSV (`t_s,value`, an optional header line, `#` comments, quoting as
/// RFC 4180) into a trace. Errors name the line.
pub fn parse_trace_csv(text: &str) -> Result<Reference, String> {
    let (mut t_s, mut value) = (Vec::new(), Vec::new());
    let mut rd = crate::files::csv_reader(text);
    for record in rd.records() {
        let record = record.map_err(|e| crate::files::csv_error(&e))?;
        let n = record.position().map_or(0, |p| p.line());
        if record.iter().all(str::is_empty) {
            continue; // a line of blanks
        }
        let (a, b) = (record.get(0).unwrap_or(""), record.get(1).unwrap_or(""));
        match (a.parse::<f64>(), b.parse::<f64>()) {
            (Ok(t), Ok(v)) => {
                t_s.push(t);
                value.push(v);
            }
            _ if t_s.is_empty() && n == 1 => continue, // a header line
            _ => {
                return Err(format!(
                    "line {n}: expected two numbers `t_s,value`, got `{}`",
                    record.iter().collect::<Vec<_>>().join(",")
                ))
            }
        }
    }
    let r = Reference::Trace { t_s, value };
    r.check()
        .map_err(|(f, allowed)| format!("{f}: expected {allowed}"))?;
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_trace_csv_reads_quoted_numbers_comments_and_a_header() {
        let r = parse_trace_csv("t_s,value\n# a comment\n\"0\",\"1.5\"\n1, 2.5\n").expect("parses");
        assert_eq!(
            r,
            Reference::Trace {
                t_s: vec![0.0, 1.0],
                value: vec![1.5, 2.5]
            }
        );
        let e = parse_trace_csv("0,1\n1,x\n").expect_err("not a number");
        assert!(e.starts_with("line 2: expected two numbers"), "{e}");
    }

    #[test]
    fn step_switches_at_its_instant() {
        let r = Reference::Step {
            t_s: 1.0,
            from: 0.0,
            to: 90.0,
        };
        assert_eq!(r.value(0.999_999), 0.0);
        assert_eq!(r.value(1.0), 90.0);
    }

    #[test]
    fn triangle_turns_and_ends_low() {
        let r = Reference::Triangle {
            t0_s: 1.0,
            low: 0.0,
            high: 90.0,
            rise_s: 2.0,
            fall_s: 2.0,
            cycles: 2,
        };
        assert_eq!(r.value(0.5), 0.0);
        assert!((r.value(2.0) - 45.0).abs() < 1e-12);
        assert!((r.value(3.0) - 90.0).abs() < 1e-12);
        assert!((r.value(4.0) - 45.0).abs() < 1e-12);
        assert!((r.value(7.0) - 90.0).abs() < 1e-12);
        assert_eq!(r.value(9.5), 0.0);
    }

    #[test]
    fn trace_interpolates_and_clamps() {
        let r = parse_trace_csv("t_s,angle_deg\n0,0\n1,10\n# note\n3,30\n").expect("parses");
        assert_eq!(r.value(-1.0), 0.0);
        assert!((r.value(0.5) - 5.0).abs() < 1e-12);
        assert!((r.value(2.0) - 20.0).abs() < 1e-12);
        assert_eq!(r.value(9.0), 30.0);
    }

    #[test]
    fn trace_errors_name_the_line() {
        let e = parse_trace_csv("0,0\n1,x\n").expect_err("bad value");
        assert!(e.contains("line 2"), "{e}");
        let e = parse_trace_csv("0,0\n0,1\n").expect_err("not increasing");
        assert!(e.contains("strictly increasing"), "{e}");
    }

    #[test]
    fn check_rejects_nan_and_zero_cycles() {
        let r = Reference::Sine {
            offset: 0.0,
            amplitude: 1.0,
            freq_hz: f64::NAN,
            t0_s: 0.0,
            phase_deg: 0.0,
            cycles: None,
        };
        assert_eq!(r.check().map_err(|e| e.0), Err("freq_hz"));
        // 000's P/S reference: -90 + 60 (1 - cos wt) for two 10 s periods from 5 s, -90 around.
        let ps = Reference::Sine {
            offset: -30.0,
            amplitude: 60.0,
            freq_hz: 0.1,
            t0_s: 5.0,
            phase_deg: -90.0,
            cycles: Some(2.0),
        };
        let closed = |t: f64| -90.0 + 60.0 * (1.0 - (2.0 * std::f64::consts::PI * 0.1 * t).cos());
        for t in [5.0, 7.5, 10.0, 12.5, 24.9] {
            assert!((ps.value(t) - closed(t - 5.0)).abs() < 1e-9, "t = {t}");
        }
        for t in [0.0, 4.99, 25.0, 40.0] {
            assert!((ps.value(t) + 90.0).abs() < 1e-9, "t = {t}");
        }
        let bad = Reference::Sine {
            offset: -30.0,
            amplitude: 60.0,
            freq_hz: 0.1,
            t0_s: 5.0,
            phase_deg: -90.0,
            cycles: Some(0.0),
        };
        assert_eq!(bad.check().map_err(|e| e.0), Err("cycles"));
        let r = Reference::Triangle {
            t0_s: 0.0,
            low: 0.0,
            high: 1.0,
            rise_s: 1.0,
            fall_s: 1.0,
            cycles: 0,
        };
        assert_eq!(r.check().map_err(|e| e.0), Err("cycles"));
    }
}
