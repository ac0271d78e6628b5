//! Where a run's recording goes: the [`RecordSink`] trait.
//!
//! The engine reports everything worth keeping — bus frames, named numeric values (ground truth,
//! sensor readings, commands, the reference), events and graded results — to a `RecordSink`,
//! in virtual time. The file formats live in the engine (`hilbench_engine::record`: MCAP for
//! Foxglove, candump logs for can-utils, python-can and cantools); this module holds only the
//! contract, so that anything can record without depending on the engine.
//!
//! - `()` is "no recording": every method does nothing.
//! - `(A, B)` writes to both sinks (e.g. MCAP and candump); `Option<S>` records only when `Some`;
//!   `&mut S` and `Box<S>` forward, so `dyn RecordSink` works too.
//!
//! ## Call order
//!
//! ```text
//! begin_trial(case, 0)  frame/values/event …  trial_result(t, json)
//! begin_trial(case, 1)  frame/values/event …  trial_result(t, json)
//! …                                           run_result(json)   finish()
//! ```
//!
//! Within a trial, calls come in non-decreasing virtual time; virtual time restarts with each
//! trial, so trials overlap in time and are told apart by their `(case, trial)` label.
//!
//! **Results.** [`RecordSink::trial_result`] is the result of the trial begun last, at most one
//! per trial; [`RecordSink::run_result`] is the whole run's, written once after the last trial.
//! A trial may have no result (the run stopped before grading it).
//!
//! **Non-finite numbers.** JSON has no NaN or infinity: sinks that write JSON record a
//! non-finite value as `null` (and their schemas say `"type": ["number", "null"]`).
//!
//! ```
//! use hilbench_core::record::{RecordError, RecordSink};
//! use hilbench_core::{CanFrame, SimTime};
//!
//! /// Counts frames.
//! #[derive(Debug, Default)]
//! struct Count(usize);
//! impl RecordSink for Count {
//!     fn begin_trial(&mut self, _: &str, _: u32) -> Result<(), RecordError> { Ok(()) }
//!     fn frame(&mut self, _: SimTime, _: &str, _: &CanFrame) -> Result<(), RecordError> {
//!         self.0 += 1;
//!         Ok(())
//!     }
//!     fn values(&mut self, _: SimTime, _: &str, _: &[&str], _: &[f64]) -> Result<(), RecordError> { Ok(()) }
//!     fn event(&mut self, _: SimTime, _: &str, _: &str) -> Result<(), RecordError> { Ok(()) }
//!     fn trial_result(&mut self, _: SimTime, _: &str) -> Result<(), RecordError> { Ok(()) }
//!     fn run_result(&mut self, _: &str) -> Result<(), RecordError> { Ok(()) }
//!     fn finish(&mut self) -> Result<(), RecordError> { Ok(()) }
//! }
//!
//! let mut both = (Count::default(), ());
//! let f = CanFrame::standard(0x100, &[1, 2]).unwrap();
//! both.begin_trial("Kp=2 Ki=0.5", 0).unwrap();
//! both.frame(SimTime::from_millis(5), "PLANT", &f).unwrap();
//! both.finish().unwrap();
//! assert_eq!(both.0 .0, 1);
//! ```

use crate::can::CanFrame;
use crate::time::SimTime;

/// Why a recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file (or other writer) failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// The recording was asked for something its format cannot hold, or the calls broke the
    /// [`RecordSink`] contract (a frame before any trial, a values channel whose names changed,
    /// a call after `finish`, …), or the format library failed.
    #[error("recording: {0}")]
    Format(String),
}

/// Where a run's recording goes. Every method is called in non-decreasing virtual time within a
/// trial. `finish` must be called exactly once on every way a run ends (pass, graded failure,
/// controller failure, Ctrl-C); after it, nothing else is called.
///
/// See the [module documentation](self) for the call order and how non-finite numbers are
/// written.
pub trait RecordSink {
    /// A new trial begins; everything until the next call belongs to it. `case` is a label like
    /// `"Kp=2 Ki=0.5"`, `trial` the trial's index within its case (0-based in the engine).
    fn begin_trial(&mut self, case: &str, trial: u32) -> Result<(), RecordError>;

    /// A frame that completed on the bus at `t`, sent by node `sender` (`"PLANT"`, `"HARNESS"`,
    /// `"DUT"`).
    fn frame(&mut self, t: SimTime, sender: &str, frame: &CanFrame) -> Result<(), RecordError>;

    /// A set of named numeric values on `channel` (`"truth"`, `"sensors"`, `"commands"`,
    /// `"reference"`); `names` is the same slice for every call on a channel within a run, and
    /// `values` is as long as `names`. Non-finite values are allowed (JSON sinks write `null`).
    fn values(
        &mut self,
        t: SimTime,
        channel: &str,
        names: &[&str],
        values: &[f64],
    ) -> Result<(), RecordError>;

    /// An event: `kind` machine-readable (`"fault"`, `"end_stop"`, `"watchdog"`, `"end"`),
    /// `detail` for a person.
    fn event(&mut self, t: SimTime, kind: &str, detail: &str) -> Result<(), RecordError>;

    /// The graded result of the trial begun last, as JSON text (an object), at `t` (its end):
    /// at most once per trial.
    fn trial_result(&mut self, t: SimTime, json: &str) -> Result<(), RecordError>;

    /// The whole run's result (the `RunResult`) as JSON text (an object), once, after the last
    /// trial and before `finish`. It belongs to no trial and to no time within one (sinks that
    /// stamp it write time zero).
    fn run_result(&mut self, json: &str) -> Result<(), RecordError>;

    /// Flush and close the file(s) so outside tools can read them.
    fn finish(&mut self) -> Result<(), RecordError>;

    /// Whether [`RecordSink::values`] keeps anything: the engine skips decoding frames for a
    /// sink that drops values (no recording, a candump log). Default `true`.
    fn records_values(&self) -> bool {
        true
    }
}

/// No recording: every call succeeds and does nothing.
impl RecordSink for () {
    fn begin_trial(&mut self, _case: &str, _trial: u32) -> Result<(), RecordError> {
        Ok(())
    }
    fn frame(&mut self, _t: SimTime, _sender: &str, _frame: &CanFrame) -> Result<(), RecordError> {
        Ok(())
    }
    fn values(
        &mut self,
        _t: SimTime,
        _channel: &str,
        _names: &[&str],
        _values: &[f64],
    ) -> Result<(), RecordError> {
        Ok(())
    }
    fn event(&mut self, _t: SimTime, _kind: &str, _detail: &str) -> Result<(), RecordError> {
        Ok(())
    }
    fn trial_result(&mut self, _t: SimTime, _json: &str) -> Result<(), RecordError> {
        Ok(())
    }
    fn run_result(&mut self, _json: &str) -> Result<(), RecordError> {
        Ok(())
    }
    fn finish(&mut self) -> Result<(), RecordError> {
        Ok(())
    }
    fn records_values(&self) -> bool {
        false
    }
}

/// Both sinks get every call, the second even when the first fails (so one broken file does
/// not stop the other recording, and `finish` always reaches both); the first error is returned.
impl<A: RecordSink, B: RecordSink> RecordSink for (A, B) {
    fn begin_trial(&mut self, case: &str, trial: u32) -> Result<(), RecordError> {
        both(
            self.0.begin_trial(case, trial),
            self.1.begin_trial(case, trial),
        )
    }
    fn frame(&mut self, t: SimTime, sender: &str, frame: &CanFrame) -> Result<(), RecordError> {
        both(
            self.0.frame(t, sender, frame),
            self.1.frame(t, sender, frame),
        )
    }
    fn values(
        &mut self,
        t: SimTime,
        channel: &str,
        names: &[&str],
        values: &[f64],
    ) -> Result<(), RecordError> {
        both(
            self.0.values(t, channel, names, values),
            self.1.values(t, channel, names, values),
        )
    }
    fn event(&mut self, t: SimTime, kind: &str, detail: &str) -> Result<(), RecordError> {
        both(self.0.event(t, kind, detail), self.1.event(t, kind, detail))
    }
    fn trial_result(&mut self, t: SimTime, json: &str) -> Result<(), RecordError> {
        both(self.0.trial_result(t, json), self.1.trial_result(t, json))
    }
    fn run_result(&mut self, json: &str) -> Result<(), RecordError> {
        both(self.0.run_result(json), self.1.run_result(json))
    }
    fn finish(&mut self) -> Result<(), RecordError> {
        both(self.0.finish(), self.1.finish())
    }
    fn records_values(&self) -> bool {
        self.0.records_values() || self.1.records_values()
    }
}

/// The first error of two results, both already evaluated.
fn both(a: Result<(), RecordError>, b: Result<(), RecordError>) -> Result<(), RecordError> {
    a.and(b)
}

/// Records when `Some`; `None` is "no recording".
impl<S: RecordSink> RecordSink for Option<S> {
    fn begin_trial(&mut self, case: &str, trial: u32) -> Result<(), RecordError> {
        self.as_mut().map_or(Ok(()), |s| s.begin_trial(case, trial))
    }
    fn frame(&mut self, t: SimTime, sender: &str, frame: &CanFrame) -> Result<(), RecordError> {
        self.as_mut().map_or(Ok(()), |s| s.frame(t, sender, frame))
    }
    fn values(
        &mut self,
        t: SimTime,
        channel: &str,
        names: &[&str],
        values: &[f64],
    ) -> Result<(), RecordError> {
        self.as_mut()
            .map_or(Ok(()), |s| s.values(t, channel, names, values))
    }
    fn event(&mut self, t: SimTime, kind: &str, detail: &str) -> Result<(), RecordError> {
        self.as_mut().map_or(Ok(()), |s| s.event(t, kind, detail))
    }
    fn trial_result(&mut self, t: SimTime, json: &str) -> Result<(), RecordError> {
        self.as_mut().map_or(Ok(()), |s| s.trial_result(t, json))
    }
    fn run_result(&mut self, json: &str) -> Result<(), RecordError> {
        self.as_mut().map_or(Ok(()), |s| s.run_result(json))
    }
    fn finish(&mut self) -> Result<(), RecordError> {
        self.as_mut().map_or(Ok(()), |s| s.finish())
    }
    fn records_values(&self) -> bool {
        self.as_ref().is_some_and(|s| s.records_values())
    }
}

macro_rules! forward {
    ($($ty:ty),*) => {$(
        impl<S: RecordSink + ?Sized> RecordSink for $ty {
            fn begin_trial(&mut self, case: &str, trial: u32) -> Result<(), RecordError> {
                (**self).begin_trial(case, trial)
            }
            fn frame(&mut self, t: SimTime, sender: &str, frame: &CanFrame) -> Result<(), RecordError> {
                (**self).frame(t, sender, frame)
            }
            fn values(
                &mut self,
                t: SimTime,
                channel: &str,
                names: &[&str],
                values: &[f64],
            ) -> Result<(), RecordError> {
                (**self).values(t, channel, names, values)
            }
            fn event(&mut self, t: SimTime, kind: &str, detail: &str) -> Result<(), RecordError> {
                (**self).event(t, kind, detail)
            }
            fn trial_result(&mut self, t: SimTime, json: &str) -> Result<(), RecordError> {
                (**self).trial_result(t, json)
            }
            fn run_result(&mut self, json: &str) -> Result<(), RecordError> {
                (**self).run_result(json)
            }
            fn finish(&mut self) -> Result<(), RecordError> {
                (**self).finish()
            }
            fn records_values(&self) -> bool {
                (**self).records_values()
            }
        }
    )*};
}

forward!(&mut S, Box<S>);

#[cfg(test)]
mod tests {
    use super::*;

    /// Logs every call as a line; fails the calls named in `fail`.
    #[derive(Debug, Default)]
    struct Log {
        lines: Vec<String>,
        fail: Vec<&'static str>,
    }

    impl Log {
        fn failing(fail: &[&'static str]) -> Self {
            Log {
                lines: Vec::new(),
                fail: fail.to_vec(),
            }
        }
        fn note(&mut self, what: &'static str, line: String) -> Result<(), RecordError> {
            self.lines.push(line);
            if self.fail.contains(&what) {
                Err(RecordError::Format(format!("{what} failed")))
            } else {
                Ok(())
            }
        }
    }

    impl RecordSink for Log {
        fn begin_trial(&mut self, case: &str, trial: u32) -> Result<(), RecordError> {
            self.note("begin_trial", format!("begin {case} {trial}"))
        }
        fn frame(&mut self, t: SimTime, sender: &str, frame: &CanFrame) -> Result<(), RecordError> {
            self.note(
                "frame",
                format!("frame {} {sender} {:X}", t.as_nanos(), frame.raw_id()),
            )
        }
        fn values(
            &mut self,
            t: SimTime,
            channel: &str,
            names: &[&str],
            values: &[f64],
        ) -> Result<(), RecordError> {
            self.note(
                "values",
                format!("values {} {channel} {names:?} {values:?}", t.as_nanos()),
            )
        }
        fn event(&mut self, t: SimTime, kind: &str, detail: &str) -> Result<(), RecordError> {
            self.note("event", format!("event {} {kind} {detail}", t.as_nanos()))
        }
        fn trial_result(&mut self, t: SimTime, json: &str) -> Result<(), RecordError> {
            self.note(
                "trial_result",
                format!("trial result {} {json}", t.as_nanos()),
            )
        }
        fn run_result(&mut self, json: &str) -> Result<(), RecordError> {
            self.note("run_result", format!("run result {json}"))
        }
        fn finish(&mut self) -> Result<(), RecordError> {
            self.note("finish", "finish".to_string())
        }
    }

    fn drive(sink: &mut dyn RecordSink) -> Vec<Result<(), RecordError>> {
        let f = CanFrame::standard(0x100, &[1, 2]).expect("frame");
        let t = SimTime::from_millis(5);
        vec![
            sink.begin_trial("Kp=2", 0),
            sink.frame(t, "PLANT", &f),
            sink.values(t, "truth", &["angle_deg"], &[f64::NAN]),
            sink.event(t, "end", "done"),
            sink.trial_result(t, "{}"),
            sink.run_result("{\"cases\":1}"),
            sink.finish(),
        ]
    }

    const EXPECTED: [&str; 7] = [
        "begin Kp=2 0",
        "frame 5000000 PLANT 100",
        "values 5000000 truth [\"angle_deg\"] [NaN]",
        "event 5000000 end done",
        "trial result 5000000 {}",
        "run result {\"cases\":1}",
        "finish",
    ];

    #[test]
    fn unit_records_nothing_and_succeeds() {
        assert!(drive(&mut ()).iter().all(Result::is_ok));
    }

    #[test]
    fn pair_forwards_every_call_to_both() {
        let mut pair = (Log::default(), Log::default());
        assert!(drive(&mut pair).iter().all(Result::is_ok));
        assert_eq!(pair.0.lines, EXPECTED);
        assert_eq!(pair.1.lines, EXPECTED);
    }

    #[test]
    fn pair_reaches_the_second_sink_when_the_first_fails() {
        let mut pair = (
            Log::failing(&["frame", "finish"]),
            Log::failing(&["event", "finish"]),
        );
        let results = drive(&mut pair);
        assert_eq!(pair.0.lines, EXPECTED, "first sink got every call");
        assert_eq!(pair.1.lines, EXPECTED, "second sink got every call");
        let errors: Vec<String> = results
            .iter()
            .map(|r| r.as_ref().err().map_or(String::new(), ToString::to_string))
            .collect();
        assert_eq!(
            errors,
            [
                "",
                "recording: frame failed",
                "",
                "recording: event failed",
                "",
                "",
                // Both fail: the first sink's error wins.
                "recording: finish failed",
            ]
        );
    }

    #[test]
    fn option_records_only_when_some_and_boxes_forward() {
        let mut none: Option<Log> = None;
        assert!(drive(&mut none).iter().all(Result::is_ok));
        let mut some = Some(Log::default());
        assert!(drive(&mut some).iter().all(Result::is_ok));
        assert_eq!(some.map(|l| l.lines).unwrap_or_default(), EXPECTED);

        let mut boxed: Box<dyn RecordSink> = Box::new(Log::failing(&["run_result"]));
        let results = drive(&mut boxed);
        assert!(results[5].is_err(), "the boxed sink's error comes through");
        assert!(results[4].is_ok(), "a trial result is not a run result");
    }

    #[test]
    fn io_errors_convert_transparently() {
        let e: RecordError = std::io::Error::other("disk full").into();
        assert!(matches!(e, RecordError::Io(_)));
        assert_eq!(e.to_string(), "disk full");
    }
}
