//! Run results: what a run found, as plain serialisable data.
//!
//! Metrics are named values with the unit in the name (`overshoot_pct`, `rise_time_s`), so
//! reports, baselines and CI outputs handle every plant's metrics alike. A metric that could not
//! be computed (a step that never reached 90 %) is `None`, never a made-up number.

use crate::controller::DutInfo;
use crate::scenario::{GradedSignal, Thresholds};
use serde::{Deserialize, Serialize};

/// Seeds as JSON strings (issue 15): a `u64` above 2^53 does not survive a JSON number in
/// JavaScript (Foxglove, a browser) or in any reader that parses numbers as doubles, so results
/// write `"seed": "2014"`. Reading accepts a string or a number, so results and baselines
/// written before stay readable.
pub mod seed_string {
    use serde::{de, Deserializer, Serializer};
    use std::fmt;

    /// Writes the seed as a decimal string.
    pub fn serialize<S: Serializer>(seed: &u64, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(seed)
    }

    /// Reads a seed written as a decimal string or as a non-negative integer.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
        d.deserialize_any(SeedVisitor)
    }

    /// [`deserialize`] and [`serialize`] for an optional seed.
    pub mod option {
        use serde::{Deserialize, Deserializer, Serializer};

        /// Writes `Some` as a decimal string, `None` as null.
        pub fn serialize<S: Serializer>(seed: &Option<u64>, s: S) -> Result<S::Ok, S::Error> {
            match seed {
                Some(v) => s.collect_str(v),
                None => s.serialize_none(),
            }
        }

        /// Reads null, a decimal string or a non-negative integer.
        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<u64>, D::Error> {
            #[derive(Deserialize)]
            struct Wrap(#[serde(with = "super")] u64);
            Ok(Option::<Wrap>::deserialize(d)?.map(|Wrap(v)| v))
        }
    }

    struct SeedVisitor;

    impl de::Visitor<'_> for SeedVisitor {
        type Value = u64;

        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("a seed: a decimal string or a non-negative integer below 2^64")
        }

        fn visit_u64<E: de::Error>(self, v: u64) -> Result<u64, E> {
            Ok(v)
        }

        fn visit_i64<E: de::Error>(self, v: i64) -> Result<u64, E> {
            u64::try_from(v).map_err(|_| E::custom(format!("seed {v} is negative")))
        }

        fn visit_str<E: de::Error>(self, v: &str) -> Result<u64, E> {
            v.parse()
                .map_err(|_| E::custom(format!("seed {v:?} is not a whole number in 0..2^64")))
        }
    }
}

/// A named metric value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metric {
    /// Name with unit, e.g. `settling_time_s`.
    pub name: String,
    /// The value; `None` when it does not exist for this trial.
    pub value: Option<f64>,
}

impl Metric {
    /// A metric.
    pub fn new(name: &str, value: Option<f64>) -> Self {
        Metric {
            name: name.into(),
            value,
        }
    }
}

/// Looks a metric up by name.
pub fn metric(metrics: &[Metric], name: &str) -> Option<f64> {
    metrics
        .iter()
        .find(|m| m.name == name)
        .and_then(|m| m.value)
}

/// Whether the controlled loop ended stable, judged on the ground-truth error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Stability {
    /// Error within the oscillation threshold over the end window.
    Stable,
    /// A bounded oscillation that does not decay.
    SustainedOscillation {
        /// Half peak-to-peak of the error, deg.
        amplitude_deg: f64,
        /// Estimated frequency, Hz.
        frequency_hz: f64,
    },
    /// A growing error (or a non-finite one).
    Diverging {
        /// Amplitude of the second half of the window over the first.
        growth_ratio: f64,
    },
    /// Not judged: the error oscillates by design (a sine sweep).
    NotAssessed,
}

impl Stability {
    /// True for [`Stability::Stable`].
    pub fn is_stable(&self) -> bool {
        matches!(self, Stability::Stable)
    }
}

/// Why a trial ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EndReason {
    /// It ran its full length.
    Finished,
    /// Stopped by the user (SIGINT, SIGTERM or SIGHUP) before its end.
    Interrupted,
    /// The controller failed; the message says how.
    ControllerFailed {
        /// What happened.
        message: String,
    },
    /// The controller's process exited during the trial.
    DutExited {
        /// Exit status, e.g. `exit status: 3` or `signal: 9 (SIGKILL)`.
        status: String,
        /// The last lines it wrote to stderr.
        stderr_tail: String,
        /// When, s.
        t_s: f64,
    },
    /// The controller did not answer a lockstep tick within its timeout.
    DutTimedOut {
        /// What it did not answer.
        message: String,
        /// When, s.
        t_s: f64,
    },
    /// The controller sent more frames in one step than the harness buffers (a flood without
    /// its `done` or `DutSyncAck`); the message names the limit.
    ControllerFlood {
        /// What it sent and the limit.
        message: String,
        /// When, s.
        t_s: f64,
    },
    /// No valid command for longer than the watchdog timeout: the harness stopped the actuators
    /// (as a drive would) and ended the trial.
    WatchdogExpired {
        /// When the last valid command arrived, s (0 if none ever did).
        last_command_s: f64,
        /// The timeout, s.
        timeout_s: f64,
    },
    /// Real time only: the harness itself fell behind the wall clock by more than the scenario
    /// tolerates (`[realtime] max_harness_stall_s`), so what followed would grade the host, not
    /// the controller. The trial ends here with the plant's actuators stopped, and the run is
    /// an environment error (exit 1), not a graded failure.
    HarnessOverrun {
        /// The virtual time of the event the harness reached late, s.
        t_s: f64,
        /// How late it reached it, s.
        late_s: f64,
        /// The tolerance, s.
        tolerance_s: f64,
    },
}

impl EndReason {
    /// Whether the trial ended for a reason of the host running the harness, not of the
    /// controller or the plant: its result grades neither.
    pub fn is_environment_error(&self) -> bool {
        matches!(self, EndReason::HarnessOverrun { .. })
    }
}

/// Something that happened during a trial: a safety event of the plant, the watchdog, a lost
/// heartbeat, a bus fault.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EventRecord {
    /// When, s.
    pub t_s: f64,
    /// Machine-readable kind, e.g. `end_stop`, `watchdog`, `dut_heartbeat_lost`.
    pub kind: String,
    /// For a person.
    pub detail: String,
}

/// One threshold applied to one trial.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Check {
    /// Metric name, or `stability`.
    pub metric: String,
    /// The trial's value (`None`: the metric does not exist, which fails the check).
    pub value: Option<f64>,
    /// `<=` or `>=`.
    pub op: String,
    /// The threshold.
    pub limit: f64,
    /// Whether it held.
    pub passed: bool,
}

/// Bus figures for one trial.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BusSummary {
    /// Frames that completed on the wire.
    pub frames: u64,
    /// Fraction of the trial the bus was occupied, 0..1.
    pub load: f64,
    /// Frames refused because a node's transmit queue was full.
    pub queue_overflows: u64,
    /// Frames from the controller with an id the DBC does not define.
    pub unknown_frames: u64,
    /// Frames from the controller the DBC could not decode (wrong length).
    pub bad_frames: u64,
    /// Command frames with a value outside its DBC range (not applied).
    #[serde(default)]
    pub out_of_range_commands: u64,
    /// Frames the receivers discarded (injected `drop` faults).
    #[serde(default)]
    pub dropped: u64,
    /// Error frames on the wire: injected `corrupt` faults (each retransmitted), and those of a
    /// controller at another bit rate than the bus's (`Controller::error_frames`).
    #[serde(default)]
    pub error_frames: u64,
    /// Duplicate deliveries (injected `duplicate` faults).
    #[serde(default)]
    pub duplicates: u64,
    /// Frames held back before arbitration (injected `delay` faults).
    #[serde(default)]
    pub delayed: u64,
    /// Times a node went bus-off.
    #[serde(default)]
    pub bus_off: u64,
    /// Frames refused because their node was bus-off.
    #[serde(default)]
    pub refused_bus_off: u64,
    /// Command latency through the bus: from the controller's send to the frame's delivery to
    /// the plant (queueing, arbitration and wire time). The plant's own actuation latency (the
    /// servo's 20 ms PWM frame, a transport delay) comes after it and shows in the traces.
    #[serde(default)]
    pub command_latency: Option<Latency>,
    /// Command-to-motion latency: from the controller's send to the moment the command acted
    /// on the physics, through the bus and the plant's actuator chain (a transport delay, the
    /// servo's PWM frame, the elbow's 70 ms drive delay). A command the chain skipped (a newer
    /// one was latched first) counts as acting with that newer one. For an external controller
    /// in real time, "send" is its frame's arrival at the harness's end of the backend. `None`
    /// when the plant does not report actuations or no command acted.
    #[serde(default)]
    pub command_to_motion: Option<Latency>,
}

/// Percentiles of a latency distribution, µs (nearest rank).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Latency {
    /// Samples.
    pub n: u64,
    /// Median, µs.
    pub p50_us: f64,
    /// 95th percentile, µs.
    pub p95_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// Largest, µs.
    pub max_us: f64,
}

impl Latency {
    /// The percentiles of `samples_ns` (sorted in place); `None` when empty.
    pub fn of(samples_ns: &mut [u64]) -> Option<Latency> {
        if samples_ns.is_empty() {
            return None;
        }
        samples_ns.sort_unstable();
        let n = samples_ns.len();
        let rank = |p: f64| {
            let k = ((p / 100.0) * n as f64).ceil() as usize;
            samples_ns[k.clamp(1, n) - 1] as f64 / 1000.0
        };
        Some(Latency {
            n: n as u64,
            p50_us: rank(50.0),
            p95_us: rank(95.0),
            p99_us: rank(99.0),
            max_us: samples_ns[n - 1] as f64 / 1000.0,
        })
    }
}

/// One trial of one case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialResult {
    /// Trial index from 0 (for sweeps: the frequency index).
    pub trial: u32,
    /// The seed this trial ran with (a string in JSON: [`seed_string`]).
    #[serde(with = "seed_string")]
    pub seed: u64,
    /// Metrics on the graded signal.
    pub metrics: Vec<Metric>,
    /// Stability verdict.
    pub stability: Stability,
    /// Thresholds applied.
    pub checks: Vec<Check>,
    /// All checks held and the trial finished.
    pub passed: bool,
    /// Why it ended.
    pub end: EndReason,
    /// Bus figures.
    pub bus: BusSummary,
    /// Controller wake-ups.
    pub dut_wakeups: u64,
    /// What happened, in time order.
    #[serde(default)]
    pub events: Vec<EventRecord>,
    /// How well the wall clock kept pace, for a run in real time (`None` in virtual time).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub realtime: Option<RealtimeStats>,
}

/// The pacing of a real-time trial: how late each controller wake-up came against its
/// scheduled wall-clock time (the period error, as cyclictest measures a timer's latency), and
/// the wake-ups that came a whole loop period or more late (overruns).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RealtimeStats {
    /// Lateness of the controller's wake-ups (or of the link polls, see `poll_us`), µs.
    pub period_error: Latency,
    /// Wake-ups late by at least one loop period (or one poll period).
    pub overruns: u64,
    /// The pacer: `sleep` or `sleep+spin` (sleeps to within a margin, then spins).
    pub pacer: String,
    /// For a controller on its own clock across a link: how often the harness collected its
    /// frames, µs (`None`: the harness woke the controller on its loop period).
    #[serde(default)]
    pub poll_us: Option<f64>,
    /// How the pacer's thread was scheduled: `SCHED_FIFO priority N, memory locked` with
    /// `--rt-priority N`, else the normal scheduler (`None` in results of older builds).
    #[serde(default)]
    pub scheduling: Option<String>,
}

/// Mean and sample SD of one metric over a case's trials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricSummary {
    /// Metric name.
    pub name: String,
    /// Mean over the trials that have it.
    pub mean: Option<f64>,
    /// Population SD over the trials (divisor n), 0 for one trial: 003 Table 7's "Standard
    /// Deviation" row is the population SD of its ten trials (recomputed from its rows: only the
    /// divisor n reproduces 0.239, 1.175 and 0.871), so the tables line up with the thesis.
    pub sd: Option<f64>,
    /// Trials that have it.
    pub n: u32,
    /// Trials that lack it.
    pub missing: u32,
}

/// One case: a gain set (or the controller's defaults) with all its trials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseResult {
    /// Label, e.g. `Kp=2 Ki=0.5`.
    pub label: String,
    /// The case's parameters (gains).
    pub params: Vec<Metric>,
    /// Every trial.
    pub trials: Vec<TrialResult>,
    /// Mean ± SD of each metric.
    pub summary: Vec<MetricSummary>,
    /// Metrics of the case as a whole (sweeps: `bandwidth_3db_hz`).
    pub case_metrics: Vec<Metric>,
    /// Case-level checks (sweeps: the bandwidth threshold).
    pub case_checks: Vec<Check>,
    /// Every trial and case check passed.
    pub passed: bool,
}

/// A whole run of a scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// hilbench version that produced it.
    pub hilbench_version: String,
    /// Scenario name.
    pub scenario: String,
    /// Scenario file.
    pub file: String,
    /// Plant.
    pub plant: String,
    /// The controller under test.
    pub dut: DutInfo,
    /// Base seed (a string in JSON: [`seed_string`]).
    #[serde(with = "seed_string")]
    pub seed: u64,
    /// Trials per case.
    pub trials: u32,
    /// Signal graded.
    pub graded_signal: GradedSignal,
    /// Settling band, % of the step.
    pub band_pct: f64,
    /// Thresholds applied.
    pub thresholds: Thresholds,
    /// Cases.
    pub cases: Vec<CaseResult>,
    /// Published figures the scenario compares against.
    pub comparison: Option<Comparison>,
    /// The run was stopped (SIGINT, SIGTERM or SIGHUP) before every trial ran; the cases hold what did.
    #[serde(default)]
    pub interrupted: bool,
    /// Every case passed.
    pub passed: bool,
    /// The graded channels whose signal the DBC names the values of (`VAL_`), graded against
    /// a constant: reports show their worst and final values by name. Absent when none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub value_names: Vec<ChannelValueNames>,
}

/// A graded channel whose values the DBC names, e.g. `fault_code`: `0 "none" 1
/// "following_error"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChannelValueNames {
    /// The channel's name.
    pub channel: String,
    /// The constant it is graded against: a value is `target + error`.
    pub target: f64,
    /// Each named value, as a physical value, and its name.
    pub names: Vec<(f64, String)>,
}

impl ChannelValueNames {
    /// The name of the channel's value whose error from the target is `error`.
    pub fn name_of_error(&self, error: f64) -> Option<&str> {
        let v = self.target + error;
        self.names
            .iter()
            .find(|(x, _)| *x == v)
            .map(|(_, n)| n.as_str())
    }
}

/// Published figures to print beside a run's (e.g. the thesis table the scenario reproduces).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Row label in reports, e.g. `003 Table 8`.
    pub label: String,
    /// The figures.
    pub rows: Vec<ComparisonRow>,
}

/// One published figure: a metric of the case with these parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ComparisonRow {
    /// Parameters identifying the case (e.g. `kp`, `ki`).
    pub params: Vec<Metric>,
    /// Metric name, as the run names it.
    pub metric: String,
    /// Published mean (or single value).
    pub mean: f64,
    /// Published SD, when given.
    pub sd: Option<f64>,
    /// The published table's precision: the most decimals any of its means is printed with
    /// ([`crate::files::decimals`]; 3 for 003 Table 8). A figure is known to that precision,
    /// so a model's figure that rounds to it is the same figure. Table-wide, because tables
    /// exported from a spreadsheet drop trailing zeros (000 Appendix B prints 0.00 as `0` and
    /// 0.10 as `0.1`), so one figure's own text can understate it. `None` when no mean is a
    /// plain decimal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_decimals: Option<u32>,
}

impl Comparison {
    /// Parses CSV `p1,p2,…,metric,mean,sd` (`#` comments, quoting as RFC 4180; the columns
    /// before `metric` are parameters; `sd` may be empty). Errors name the line.
    pub fn parse_csv(label: &str, text: &str) -> Result<Comparison, String> {
        let mut records = crate::files::csv_reader(text).into_records();
        let header = records
            .next()
            .ok_or("no header line")?
            .map_err(|e| crate::files::csv_error(&e))?;
        let cols: Vec<&str> = header.iter().collect();
        let m = cols
            .iter()
            .position(|c| *c == "metric")
            .ok_or("the header has no `metric` column")?;
        if cols.get(m + 1) != Some(&"mean") || cols.len() > m + 3 {
            return Err("the header must end `metric,mean` or `metric,mean,sd`".into());
        }
        let mut rows = Vec::new();
        for record in records {
            let f = record.map_err(|e| crate::files::csv_error(&e))?;
            let n = f.position().map_or(0, |p| p.line());
            if f.iter().all(str::is_empty) {
                continue; // a line of blanks
            }
            let num = |i: usize| -> Result<f64, String> {
                f.get(i)
                    .and_then(|v| v.parse::<f64>().ok())
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| format!("line {n}: column {} is not a number", i + 1))
            };
            let params = (0..m)
                .map(|i| num(i).map(|v| Metric::new(cols[i], Some(v))))
                .collect::<Result<_, _>>()?;
            let sd = match f.get(m + 2) {
                None | Some("") => None,
                Some(_) => Some(num(m + 2)?),
            };
            rows.push(ComparisonRow {
                params,
                metric: f.get(m).unwrap_or_default().to_string(),
                mean: num(m + 1)?,
                sd,
                mean_decimals: f.get(m + 1).and_then(crate::files::decimals),
            });
        }
        let table_decimals = rows.iter().filter_map(|r| r.mean_decimals).max();
        for r in &mut rows {
            r.mean_decimals = table_decimals;
        }
        Ok(Comparison {
            label: label.into(),
            rows,
        })
    }

    /// The published figure for `metric` of the case with parameters `params`, if any.
    pub fn find(&self, params: &[Metric], metric: &str) -> Option<&ComparisonRow> {
        self.rows.iter().find(|r| {
            r.metric == metric
                && r.params.len() == params.len()
                && r.params.iter().all(|p| {
                    params.iter().any(|q| {
                    q.name == p.name
                        && matches!((q.value, p.value), (Some(a), Some(b)) if (a - b).abs() < 1e-9)
                })
                })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Seeded {
        #[serde(with = "seed_string")]
        seed: u64,
        #[serde(default, with = "seed_string::option")]
        maybe: Option<u64>,
    }

    #[test]
    fn seeds_are_json_strings_exact_above_2_pow_53_and_numbers_still_read() {
        // 2^53 + 1 is the first integer a double cannot hold: as a JSON number, JavaScript
        // and Python's float parsing would read 9007199254740992.
        let big = Seeded {
            seed: (1 << 53) + 1,
            maybe: Some(u64::MAX),
        };
        let text = serde_json::to_string(&big).expect("serialise");
        assert_eq!(
            text,
            r#"{"seed":"9007199254740993","maybe":"18446744073709551615"}"#
        );
        assert_eq!(serde_json::from_str::<Seeded>(&text).expect("read"), big);
        // Results written before seeds were strings.
        let old: Seeded = serde_json::from_str(r#"{"seed":2014,"maybe":null}"#).expect("old");
        assert_eq!((old.seed, old.maybe), (2014, None));
        let absent: Seeded = serde_json::from_str(r#"{"seed":"7"}"#).expect("absent");
        assert_eq!(absent.maybe, None);
        for (bad, why) in [
            (r#"{"seed":-1}"#, "negative"),
            (r#"{"seed":"12a"}"#, "not a whole number"),
            (r#"{"seed":"18446744073709551616"}"#, "not a whole number"),
            (r#"{"seed":1.5}"#, "a seed"),
        ] {
            let e = serde_json::from_str::<Seeded>(bad)
                .expect_err(bad)
                .to_string();
            assert!(e.contains(why), "{bad}: {e}");
        }
    }

    const CSV: &str = "# a comment\nkp,ki,metric,mean,sd\n2,0.5,overshoot_pct,3.722,0.771\n1.2,0.2,mean_abs_error_deg,0.8424,\n";

    #[test]
    fn comparison_csv_parses_params_metric_mean_and_optional_sd() {
        let c = Comparison::parse_csv("003 Table 8", CSV).expect("parses");
        assert_eq!(c.rows.len(), 2);
        let p = [Metric::new("kp", Some(2.0)), Metric::new("ki", Some(0.5))];
        let r = c.find(&p, "overshoot_pct").expect("found");
        assert_eq!((r.mean, r.sd), (3.722, Some(0.771)));
        let q = [Metric::new("ki", Some(0.2)), Metric::new("kp", Some(1.2))];
        assert_eq!(c.find(&q, "mean_abs_error_deg").map(|r| r.sd), Some(None));
        // Another gain set, or another metric, has no figure.
        assert!(c
            .find(
                &[Metric::new("kp", Some(2.0)), Metric::new("ki", Some(0.8))],
                "overshoot_pct"
            )
            .is_none());
        assert!(c.find(&p, "rise_time_s").is_none());
    }

    #[test]
    fn latency_percentiles_are_nearest_rank() {
        let mut v: Vec<u64> = (1..=100).rev().map(|k| k * 1000).collect();
        let l = Latency::of(&mut v).expect("samples");
        assert_eq!(
            (l.n, l.p50_us, l.p95_us, l.p99_us, l.max_us),
            (100, 50.0, 95.0, 99.0, 100.0)
        );
        let l = Latency::of(&mut [7_000]).expect("one sample");
        assert_eq!((l.p50_us, l.p99_us), (7.0, 7.0));
        assert!(Latency::of(&mut []).is_none());
    }

    #[test]
    fn comparison_csv_reads_a_quoted_field_as_one_field() {
        // A hand split at every comma would cut `"a, b"` in two and read ` b"` as the mean.
        let c = Comparison::parse_csv("t", "kp,metric,mean,sd\n\"2\",\"a, b\",\"1.5\",\n")
            .expect("quoted fields parse");
        assert_eq!(c.rows.len(), 1);
        assert_eq!(c.rows[0].metric, "a, b");
        assert_eq!(c.rows[0].mean, 1.5);
        assert_eq!(c.rows[0].sd, None);
        assert_eq!(c.rows[0].params[0].value, Some(2.0));
    }

    #[test]
    fn comparison_csv_keeps_the_table_wide_printed_precision() {
        // A spreadsheet's `0` beside `1.07` is 0.00: every row gets the table's two decimals.
        let c = Comparison::parse_csv(
            "t",
            "kp,metric,mean,sd
1,a,0,
2,a,1.07,0.5
3,a,1e-3,
",
        )
        .expect("parses");
        assert!(c.rows.iter().all(|r| r.mean_decimals == Some(2)), "{c:?}");
        let c = Comparison::parse_csv(
            "t",
            "kp,metric,mean
1,a,1e-3
",
        )
        .expect("parses");
        assert_eq!(c.rows[0].mean_decimals, None);
    }

    #[test]
    fn comparison_csv_errors_name_the_line() {
        let e = Comparison::parse_csv("x", "kp,metric,mean\n2,a,zz\n").expect_err("bad mean");
        assert!(e.contains("line 2"), "{e}");
        let e = Comparison::parse_csv("x", "kp,mean\n").expect_err("no metric column");
        assert!(e.contains("metric"), "{e}");
    }
}
