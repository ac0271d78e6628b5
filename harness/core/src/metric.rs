//! What every metric means: its label, unit, precision and which way is better, in one
//! catalogue that every report, baseline and JUnit writer reads.
//!
//! A metric is named as the grader names it in a result: a primary figure of the step, sweep or
//! tracking grade (`overshoot_pct`, `bandwidth_3db_hz`, a sweep point's `gain_db`), a harness
//! count (`bad_frames_from_dut`), or a graded channel's figure `<channel>.<what>`
//! (`knee_deg.max_abs_error`), whose unit is the channel's, read from the suffix of its name
//! (`_deg`, `_deg_s`, `_lbf`, `_counts`, `_in`, `_pct`).
//!
//! ```
//! use hilbench_core::metric::{describe, Better};
//! let m = describe("overshoot_pct");
//! assert_eq!((m.label, m.unit, m.better), ("Overshoot", "%", Better::Smaller));
//! let c = describe("knee_velocity_deg_s.mean_error");
//! assert_eq!((c.unit, c.better), ("°/s", Better::SmallerMagnitude));
//! ```

/// Which way a metric's value is better.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Better {
    /// Smaller is better (errors, times, counts of bad things).
    Smaller,
    /// Larger is better (bandwidth).
    Larger,
    /// Nearer zero is better (a signed mean error).
    SmallerMagnitude,
    /// Neither: a figure that describes rather than judges (a sweep point's gain or phase, its
    /// frequency), so any change is a change.
    Neither,
}

/// One kind of metric.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MetricKind {
    /// The name as results spell it (for a channel's figure, the part after the `.`).
    pub name: &'static str,
    /// The row label in reports; empty where the name itself is the label.
    pub label: &'static str,
    /// The unit; [`CHANNEL_UNIT`] for a channel's figure in the channel's unit.
    pub unit: &'static str,
    /// Decimal places in tables.
    pub places: usize,
    /// Which way is better.
    pub better: Better,
}

/// A channel figure's unit placeholder: the channel's own unit, from its name.
pub const CHANNEL_UNIT: &str = "<channel>";

const fn kind(
    name: &'static str,
    label: &'static str,
    unit: &'static str,
    places: usize,
    better: Better,
) -> MetricKind {
    MetricKind {
        name,
        label,
        unit,
        places,
        better,
    }
}

use Better::{Larger, Neither, Smaller, SmallerMagnitude};

/// The primary grade's figures (step, tracking and sweep) and the harness's counts.
pub const PRIMARY: &[MetricKind] = &[
    kind("rise_time_s", "Rise time", "s", 3, Smaller),
    kind("overshoot_deg", "Overshoot", "°", 3, Smaller),
    kind("overshoot_pct", "Overshoot", "%", 3, Smaller),
    kind("settling_time_s", "Settling time", "s", 3, Smaller),
    kind(
        "steady_state_error_deg",
        "Steady-state error",
        "°",
        3,
        Smaller,
    ),
    kind(
        "steady_state_error_pct",
        "Steady-state error",
        "%",
        3,
        Smaller,
    ),
    kind("mean_abs_error_deg", "Mean error value", "°", 3, Smaller),
    kind("max_abs_error_deg", "Maximum error value", "°", 3, Smaller),
    kind(
        "sd_abs_error_deg",
        "SD of the error values",
        "°",
        3,
        Smaller,
    ),
    kind("rms_error_deg", "RMS error", "°", 3, Smaller),
    kind(
        "mean_error_deg",
        "Mean signed error",
        "°",
        3,
        SmallerMagnitude,
    ),
    kind("gain_db", "Gain", "dB", 2, Neither),
    kind("gain", "", "", 3, Neither),
    kind("phase_deg", "Phase", "°", 2, Neither),
    kind("frequency_hz", "", "Hz", 3, Neither),
    kind("bandwidth_3db_hz", "-3 dB bandwidth", "Hz", 3, Larger),
    kind("bad_frames_from_dut", "", "", 3, Smaller),
    kind("unknown_frames_from_dut", "", "", 3, Smaller),
    kind("out_of_range_commands", "", "", 3, Smaller),
    kind("dut_heartbeat_lapses", "", "", 3, Smaller),
];

/// A graded channel's figures (`<channel>.<name>`).
pub const CHANNEL: &[MetricKind] = &[
    kind("mean_error", "", CHANNEL_UNIT, 3, SmallerMagnitude),
    kind("abs_mean_error", "", CHANNEL_UNIT, 3, Smaller),
    kind("error_sd", "", CHANNEL_UNIT, 3, Smaller),
    kind("max_abs_error", "", CHANNEL_UNIT, 3, Smaller),
    kind("final_error", "", CHANNEL_UNIT, 3, SmallerMagnitude),
    kind("abs_final_error", "", CHANNEL_UNIT, 3, Smaller),
    kind("precision", "", CHANNEL_UNIT, 3, Smaller),
    kind("lag_s", "", "s", 3, SmallerMagnitude),
    kind("first_over_limit_s", "", "s", 3, Neither),
];

/// A metric as a report shows it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Described<'a> {
    /// The row label (the name itself where the catalogue has none).
    pub label: &'a str,
    /// The unit, `""` for a count, a code or a metric the catalogue does not know.
    pub unit: &'static str,
    /// Decimal places.
    pub places: usize,
    /// Which way is better; [`Better::Neither`] for a metric the catalogue does not know, so
    /// that any change to it counts.
    pub better: Better,
    /// Whether the catalogue knows it.
    pub known: bool,
}

/// The unit a channel's name ends in, `""` for a count or a code.
pub fn channel_unit(channel: &str) -> &'static str {
    for (suffix, unit) in [
        ("_deg_s", "°/s"),
        ("_deg", "°"),
        ("_lbf", "lbf"),
        ("_counts", "counts"),
        ("_in", "in"),
        ("_pct", "%"),
    ] {
        if channel.ends_with(suffix) {
            return unit;
        }
    }
    ""
}

/// The prefix of the counts of a trial's events by kind (`events.cable_slack`), as the grader
/// names them.
pub const EVENT_COUNTS: &str = "events";

/// What `metric` means. A channel's figure is `<channel>.<what>`: `<what>` from [`CHANNEL`]
/// in the channel's unit. `events.<kind>` counts the trial's events of that kind, of which fewer
/// is better. Anything else is unknown.
pub fn describe(metric: &str) -> Described<'_> {
    let of = |k: &MetricKind, unit: &'static str| Described {
        label: if k.label.is_empty() { metric } else { k.label },
        unit,
        places: k.places,
        better: k.better,
        known: true,
    };
    if let Some(k) = PRIMARY.iter().find(|k| k.name == metric) {
        return of(k, k.unit);
    }
    if let Some((channel, what)) = metric.split_once('.') {
        if let Some(k) = CHANNEL.iter().find(|k| k.name == what) {
            let unit = if k.unit == CHANNEL_UNIT {
                channel_unit(channel)
            } else {
                k.unit
            };
            return of(k, unit);
        }
        if channel == EVENT_COUNTS && !what.is_empty() {
            return Described {
                label: metric,
                unit: "",
                places: 3,
                better: Smaller,
                known: true,
            };
        }
    }
    Described {
        label: metric,
        unit: "",
        places: 3,
        better: Neither,
        known: false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_metric_the_shipped_baseline_holds_is_in_the_catalogue() {
        let text = include_str!("../../../scenarios/baseline.json");
        let doc: serde_json::Value = serde_json::from_str(text).expect("baseline.json");
        let mut n = 0;
        for scenario in doc["scenarios"].as_object().expect("scenarios").values() {
            for case in scenario.as_object().expect("cases").values() {
                for metric in case.as_object().expect("metrics").keys() {
                    assert!(describe(metric).known, "{metric} is not in the catalogue");
                    n += 1;
                }
            }
        }
        assert!(n > 1000, "{n} metrics read");
    }

    #[test]
    fn names_are_unique_and_directions_say_what_better_means() {
        for table in [PRIMARY, CHANNEL] {
            for (i, k) in table.iter().enumerate() {
                assert!(
                    table[..i].iter().all(|o| o.name != k.name),
                    "{} twice",
                    k.name
                );
            }
        }
        let better = |m: &str| describe(m).better;
        assert_eq!(better("bandwidth_3db_hz"), Better::Larger);
        assert_eq!(better("mean_error_deg"), Better::SmallerMagnitude);
        assert_eq!(better("knee_deg.mean_error"), Better::SmallerMagnitude);
        assert_eq!(better("knee_deg.max_abs_error"), Better::Smaller);
        assert_eq!(better("events.cable_slack"), Better::Smaller);
        assert_eq!(better("gain_db"), Better::Neither);
        // Unknown: any move counts.
        assert_eq!(better("something_new"), Better::Neither);
        assert!(!describe("something_new").known);
        assert!(!describe("knee_deg.Odd-Name").known);
    }

    #[test]
    fn a_channel_figure_takes_its_channel_s_unit_and_a_time_is_seconds() {
        let unit = |m: &str| describe(m).unit;
        assert_eq!(unit("knee_velocity_deg_s.error_sd"), "°/s");
        assert_eq!(unit("knee_deg.precision"), "°");
        assert_eq!(unit("tension_triceps_lbf.mean_error"), "lbf");
        assert_eq!(unit("following_error_counts.max_abs_error"), "counts");
        assert_eq!(unit("knee_deg.lag_s"), "s");
        assert_eq!(unit("knee_deg.first_over_limit_s"), "s");
        assert_eq!(unit("fault_code.max_abs_error"), "");
        assert_eq!(describe("knee_deg.mean_error").label, "knee_deg.mean_error");
        assert_eq!(describe("phase_deg").places, 2);
        assert_eq!(describe("rise_time_s").places, 3);
    }
}
