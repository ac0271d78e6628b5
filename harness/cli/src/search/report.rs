//! A search in words: the space searched, what failed in a case, and the reproducer's header
//! comment.

use super::perturbation::tidy;
use super::{Search, Violation};
use hilbench_core::phrase;
use hilbench_core::result::{CaseResult, Stability};
use std::fmt::Write as _;

impl Search {
    /// The ranges searched, one line per dimension.
    pub fn describe_space(&self) -> Vec<String> {
        let s = &self.options.space;
        let b = &self.base;
        let k = &b.knobs;
        let angle = if s.vary_initial_angle {
            format!("{}..={} deg", b.angle_range.0, b.angle_range.1)
        } else {
            "fixed".to_string()
        };
        let jitter = if b.jitter_is_normal {
            "fixed (the scenario's half-normal jitter)".to_string()
        } else {
            format!("uniform max_s 0..={} s", s.max_jitter_s)
        };
        vec![
            match k.delay {
                Some(n) => format!("{n} 0..={} s", s.max_delay_s),
                None => "actuation delay: none in this plant".to_string(),
            },
            format!("loop_period.jitter {jitter}"),
            format!("{} x 0..={}", k.noise, s.max_noise_scale),
            match k.spikes {
                Some(n) => format!("{n} 0..={}", s.max_spike_probability),
                None => "spikes: none in this plant".to_string(),
            },
            format!(
                "{} x {}..={}",
                k.spread.join(", "),
                tidy(1.0 - s.plant_spread),
                tidy(1.0 + s.plant_spread)
            ),
            if s.max_drop_probability > 0.0 {
                format!(
                    "bus fault: none, or drop of the command id {:#x} with probability 0..={}",
                    self.command.0, s.max_drop_probability
                )
            } else {
                "bus fault: none".to_string()
            },
            format!("{} {angle}", k.angle),
        ]
    }

    /// The reproducer's header comment: how it was found, what failed, and the perturbation.
    pub(super) fn header(&self, v: &Violation) -> String {
        let o = &self.options;
        let mut h = String::new();
        let _ = writeln!(
            h,
            "# Reproducer written by `hilbench search` (hilbench {}): `hilbench run` on this file",
            env!("CARGO_PKG_VERSION")
        );
        let _ = writeln!(h, "# fails its contract and exits 3.");
        let _ = writeln!(h, "#");
        let _ = writeln!(
            h,
            "# Searched: {} (scenario \"{}\"), case \"{}\", --seed {} --cases {}.",
            self.shown, self.scenario.name, self.label, o.seed, o.cases
        );
        let _ = writeln!(
            h,
            "# The first failing perturbation was case {} of {}; shrinking ran {} trial(s).",
            v.found_at_case, o.cases, v.shrink_steps
        );
        let _ = writeln!(h, "# Space searched:");
        for line in self.describe_space() {
            let _ = writeln!(h, "#   {line}");
        }
        let _ = writeln!(h, "#");
        let _ = writeln!(h, "# What failed:");
        for line in failures(&v.result) {
            let _ = writeln!(h, "#   {line}");
        }
        let _ = writeln!(h, "#");
        let _ = writeln!(
            h,
            "# Minimal perturbation (shrunk), against the scenario as written:"
        );
        for line in or_none(v.minimal.describe(&self.base)) {
            let _ = writeln!(h, "#   {line}");
        }
        let _ = writeln!(h, "# First failing perturbation, before shrinking:");
        for line in or_none(v.original.describe(&self.base)) {
            let _ = writeln!(h, "#   {line}");
        }
        let _ = writeln!(h, "#");
        let _ = writeln!(
            h,
            "# Below: the scenario as run, with the perturbation applied, trials = 1, its seed, and"
        );
        let _ = writeln!(h, "# only this case's gain set.");
        h.push('\n');
        h
    }
}

fn or_none(lines: Vec<String>) -> Vec<String> {
    if lines.is_empty() {
        vec!["none: the scenario as written fails".to_string()]
    } else {
        lines
    }
}

/// What failed in `case`: each failing check as [`phrase::check`] words it (value to four places),
/// and an end other than "finished", trial by trial.
pub fn failures(case: &CaseResult) -> Vec<String> {
    let mut out = Vec::new();
    let many = case.trials.len() > 1;
    for t in &case.trials {
        let at = if many {
            format!("trial {}: ", t.trial)
        } else {
            String::new()
        };
        for c in t.checks.iter().filter(|c| !c.passed) {
            out.push(format!("{at}{:.4}", phrase::check(c, &t.stability)));
        }
        if let Some(why) = hilbench_reports::text::end_phrase(&t.end) {
            out.push(format!("{at}end: {why}"));
        }
    }
    for c in case.case_checks.iter().filter(|c| !c.passed) {
        out.push(format!("{:.4}", phrase::check(c, &Stability::Stable)));
    }
    if out.is_empty() {
        out.push("the case did not pass".to_string());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use hilbench_core::result::{BusSummary, Check, EndReason, TrialResult};

    fn trial(n: u32, stability: Stability, checks: Vec<Check>) -> TrialResult {
        TrialResult {
            trial: n,
            seed: u64::from(n),
            metrics: vec![],
            stability,
            passed: checks.iter().all(|c| c.passed),
            checks,
            end: EndReason::Finished,
            bus: BusSummary::default(),
            dut_wakeups: 0,
            events: vec![],
            realtime: None,
        }
    }

    fn check(metric: &str, value: Option<f64>, passed: bool) -> Check {
        Check {
            metric: metric.into(),
            value,
            op: "<=".into(),
            limit: 5.0,
            passed,
        }
    }

    #[test]
    fn failures_phrase_each_failed_check_trial_by_trial() {
        let unstable = Stability::SustainedOscillation {
            amplitude_deg: 5.8,
            frequency_hz: 12.4,
        };
        let case = CaseResult {
            label: "Kp=6".into(),
            params: vec![],
            trials: vec![
                trial(
                    0,
                    unstable,
                    vec![
                        check("overshoot_pct", Some(7.0), false),
                        check("rise_time_s", Some(0.1), true),
                        check("stability", None, false),
                    ],
                ),
                trial(
                    1,
                    Stability::Stable,
                    vec![check("settling_time_s", None, false)],
                ),
            ],
            summary: vec![],
            case_metrics: vec![],
            case_checks: vec![],
            passed: false,
        };
        assert_eq!(
            failures(&case),
            [
                "trial 0: overshoot_pct <= 5 violated: 7.0000",
                "trial 0: stability: sustained oscillation of ±5.8° at 12.4 Hz; the scenario \
                 requires a stable loop",
                "trial 1: settling_time_s <= 5 violated: not reached",
            ]
        );
    }
}
