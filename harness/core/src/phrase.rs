//! How a check reads: the one phrasing of a threshold check — its metric, its value or the
//! absence of one, its operator and limit — and of the stability verdict, which every writer
//! uses (the terminal verdict, `run -v`, the suite's worst failure, JUnit, `search`).
//!
//! A phrase is a value that formats itself. The formatter's precision is the value's decimal
//! places (`{:.4}` in the terminal reports); without one the value is written in full (the
//! shortest text that reads back as the same `f64`, for JUnit). The stability verdict's figures
//! always have one decimal.
//!
//! ```
//! use hilbench_core::phrase;
//! use hilbench_core::result::{Check, Stability};
//! let c = Check {
//!     metric: "knee_deg.max_abs_error".into(),
//!     value: Some(41.220_71),
//!     op: "<=".into(),
//!     limit: 3.0,
//!     passed: false,
//! };
//! let s = Stability::Stable;
//! assert_eq!(
//!     format!("{:.4}", phrase::check(&c, &s)),
//!     "knee_deg.max_abs_error <= 3 violated: 41.2207"
//! );
//! assert_eq!(
//!     format!("{:.4}", phrase::over_trials(&[(&c, &s)], "1/1")),
//!     "knee_deg.max_abs_error <= 3 violated in 1/1 trials (worst 41.2207)"
//! );
//! ```

use crate::result::{Check, Stability};
use std::fmt;

/// The name a stability verdict's check has in a result ([`Check::metric`]).
pub const STABILITY: &str = "stability";

/// What a failed stability check adds to the verdict.
const REQUIRES_STABLE: &str = "the scenario requires a stable loop";

/// What is written for a metric that has no value (it was never reached: no rise, no settling, no
/// −3 dB point in the sweep), which fails its check.
pub const NOT_REACHED: &str = "not reached";

/// A stability verdict in words, e.g. `sustained oscillation of ±5.8° at 12.4 Hz`.
pub fn stability(stability: &Stability) -> String {
    match stability {
        Stability::SustainedOscillation {
            amplitude_deg,
            frequency_hz,
        } => format!("sustained oscillation of ±{amplitude_deg:.1}° at {frequency_hz:.1} Hz"),
        Stability::Diverging { growth_ratio } => {
            format!("diverging (amplitude ×{growth_ratio:.1} over the window)")
        }
        Stability::Stable => "stable".into(),
        Stability::NotAssessed => "not judged".into(),
    }
}

/// One check of one trial (or one case-level check), as [`check`] phrases it.
#[derive(Clone, Copy, Debug)]
pub struct CheckPhrase<'a> {
    check: &'a Check,
    stability: &'a Stability,
}

/// `check` in words; `stability` is the verdict of the trial it belongs to, which a stability
/// check reports (pass [`Stability::Stable`] for a case-level check):
///
/// - failed, with a value: `overshoot_pct <= 5 violated: 7.0000`;
/// - failed, without one: `overshoot_pct <= 5 violated: not reached`;
/// - failed stability: `stability: sustained oscillation of ±5.8° at 12.4 Hz; the scenario
///   requires a stable loop`;
/// - passed: `overshoot_pct <= 5 met: 3.1000`, `stability: stable`.
pub fn check<'a>(check: &'a Check, stability: &'a Stability) -> CheckPhrase<'a> {
    CheckPhrase { check, stability }
}

impl fmt::Display for CheckPhrase<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let c = self.check;
        if c.metric == STABILITY {
            write!(f, "{STABILITY}: {}", stability(self.stability))?;
            if !c.passed {
                write!(f, "; {REQUIRES_STABLE}")?;
            }
            return Ok(());
        }
        let verb = if c.passed { "met" } else { "violated" };
        write!(f, "{} {} {} {verb}: ", c.metric, c.op, c.limit)?;
        value(f, c.value)
    }
}

/// One check that failed in several trials of a case, as [`over_trials`] phrases it.
#[derive(Clone, Copy, Debug)]
pub struct TrialsPhrase<'a> {
    failing: &'a [(&'a Check, &'a Stability)],
    trials: &'a str,
}

/// One check failed in several trials: `failing` holds each failing trial's check (the same
/// metric, operator and limit in each) with that trial's stability, `trials` how many failed
/// of how many (`2/3`):
///
/// - `overshoot_pct <= 5 violated in 2/3 trials (worst 7.0000)`, the worst value being the
///   largest (the smallest for `>=`); `; not reached in 1` follows when trials had no value;
/// - `stability (2/3 trials): sustained oscillation of ±5.8° at 12.4 Hz; the scenario requires
///   a stable loop`, with the first failing trial's verdict.
///
/// Nothing is written for an empty `failing`.
pub fn over_trials<'a>(
    failing: &'a [(&'a Check, &'a Stability)],
    trials: &'a str,
) -> TrialsPhrase<'a> {
    TrialsPhrase { failing, trials }
}

impl fmt::Display for TrialsPhrase<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let Some(&(first, first_stability)) = self.failing.first() else {
            return Ok(());
        };
        let n = self.trials;
        if first.metric == STABILITY {
            return write!(
                f,
                "{STABILITY} ({n} trials): {}; {REQUIRES_STABLE}",
                stability(first_stability)
            );
        }
        write!(
            f,
            "{} {} {} violated in {n} trials",
            first.metric, first.op, first.limit
        )?;
        let mut values = self.failing.iter().filter_map(|(c, _)| c.value).peekable();
        let worst = match (values.peek().is_some(), first.op == ">=") {
            (false, _) => None,
            (true, true) => Some(values.fold(f64::INFINITY, f64::min)),
            (true, false) => Some(values.fold(f64::NEG_INFINITY, f64::max)),
        };
        if let Some(w) = worst {
            f.write_str(" (worst ")?;
            value(f, Some(w))?;
            f.write_str(")")?;
        }
        let missing = self
            .failing
            .iter()
            .filter(|(c, _)| c.value.is_none())
            .count();
        if missing > 0 {
            write!(f, "; {NOT_REACHED} in {missing}")?;
        }
        Ok(())
    }
}

/// `v` to the formatter's precision (in full without one), or [`NOT_REACHED`].
fn value(f: &mut fmt::Formatter<'_>, v: Option<f64>) -> fmt::Result {
    match (v, f.precision()) {
        (None, _) => f.write_str(NOT_REACHED),
        (Some(v), Some(places)) => write!(f, "{v:.places$}"),
        (Some(v), None) => write!(f, "{v}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn failed(metric: &str, op: &str, limit: f64, value: Option<f64>) -> Check {
        Check {
            metric: metric.into(),
            value,
            op: op.into(),
            limit,
            passed: false,
        }
    }

    const OSCILLATING: Stability = Stability::SustainedOscillation {
        amplitude_deg: 5.8123,
        frequency_hz: 12.4189,
    };

    #[test]
    fn a_failed_check_with_a_value_names_metric_limit_and_value() {
        let c = failed("knee_deg.max_abs_error", "<=", 3.0, Some(41.220_71));
        let p = check(&c, &Stability::Stable);
        assert_eq!(
            format!("{p:.4}"),
            "knee_deg.max_abs_error <= 3 violated: 41.2207"
        );
        // Without a precision the value is written in full.
        assert_eq!(
            p.to_string(),
            "knee_deg.max_abs_error <= 3 violated: 41.22071"
        );
        let c = failed("bandwidth_3db_hz", ">=", 2.5, Some(1.0));
        assert_eq!(
            format!("{:.4}", check(&c, &Stability::Stable)),
            "bandwidth_3db_hz >= 2.5 violated: 1.0000"
        );
    }

    #[test]
    fn a_failed_check_without_a_value_is_not_reached() {
        let c = failed("settling_time_s", "<=", 0.5, None);
        assert_eq!(
            format!("{:.4}", check(&c, &Stability::Stable)),
            "settling_time_s <= 0.5 violated: not reached"
        );
        assert_eq!(
            check(&c, &Stability::Stable).to_string(),
            "settling_time_s <= 0.5 violated: not reached"
        );
    }

    #[test]
    fn a_failed_stability_check_gives_the_verdict_and_the_requirement() {
        let c = failed(STABILITY, "is", 0.0, None);
        let want = "stability: sustained oscillation of ±5.8° at 12.4 Hz; the scenario requires \
                    a stable loop";
        assert_eq!(format!("{:.4}", check(&c, &OSCILLATING)), want);
        assert_eq!(check(&c, &OSCILLATING).to_string(), want);
        let diverging = Stability::Diverging { growth_ratio: 3.04 };
        assert_eq!(
            check(&c, &diverging).to_string(),
            "stability: diverging (amplitude ×3.0 over the window); the scenario requires a \
             stable loop"
        );
    }

    #[test]
    fn a_passed_check_says_met() {
        let c = Check {
            passed: true,
            ..failed("overshoot_pct", "<=", 5.0, Some(3.1))
        };
        assert_eq!(
            format!("{:.4}", check(&c, &Stability::Stable)),
            "overshoot_pct <= 5 met: 3.1000"
        );
        let s = Check {
            passed: true,
            ..failed(STABILITY, "is", 0.0, None)
        };
        assert_eq!(
            check(&s, &Stability::Stable).to_string(),
            "stability: stable"
        );
    }

    #[test]
    fn over_trials_gives_the_worst_value_and_the_trials_without_one() {
        let s = Stability::Stable;
        let (a, b, none) = (
            failed("overshoot_pct", "<=", 5.0, Some(6.4)),
            failed("overshoot_pct", "<=", 5.0, Some(7.0)),
            failed("overshoot_pct", "<=", 5.0, None),
        );
        assert_eq!(
            format!("{:.4}", over_trials(&[(&a, &s), (&b, &s)], "2/2")),
            "overshoot_pct <= 5 violated in 2/2 trials (worst 7.0000)"
        );
        assert_eq!(
            format!("{:.4}", over_trials(&[(&a, &s), (&none, &s)], "2/3")),
            "overshoot_pct <= 5 violated in 2/3 trials (worst 6.4000); not reached in 1"
        );
        assert_eq!(
            format!("{:.4}", over_trials(&[(&none, &s)], "1/1")),
            "overshoot_pct <= 5 violated in 1/1 trials; not reached in 1"
        );
        // For `>=` the worst is the smallest.
        let (lo, hi) = (
            failed("bandwidth_3db_hz", ">=", 5.0, Some(1.5)),
            failed("bandwidth_3db_hz", ">=", 5.0, Some(4.0)),
        );
        assert_eq!(
            format!("{:.4}", over_trials(&[(&hi, &s), (&lo, &s)], "2/2")),
            "bandwidth_3db_hz >= 5 violated in 2/2 trials (worst 1.5000)"
        );
        let st = failed(STABILITY, "is", 0.0, None);
        assert_eq!(
            format!("{:.4}", over_trials(&[(&st, &OSCILLATING)], "1/1")),
            "stability (1/1 trials): sustained oscillation of ±5.8° at 12.4 Hz; the scenario \
             requires a stable loop"
        );
        assert_eq!(over_trials(&[], "0/1").to_string(), "");
    }
}
