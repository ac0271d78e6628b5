//! The bus as a can-utils `candump -L` log.
//!
//! One line per frame, in the order the frames completed:
//!
//! ```text
//! (0000000000.005000) can0 100#0200
//! (0000000000.005120) can0 12345678#DEADBEEF
//! (0000000000.010000) can0 110#
//! (0000000000.010000) can0 7FF#R
//! (0000000000.010000) can0 7FF#R4
//! ```
//!
//! - Timestamp: the frame's virtual time in seconds, ten digits zero-padded and six decimals, as
//!   can-utils writes `(%010lu.%06lu)`; zero-based (each trial starts at
//!   `(0000000000.000000)`), truncated to the microsecond like the kernel's `tv_usec`.
//! - Interface: `can0` when the run has one trial in total; otherwise `c{case}t{trial}`, where
//!   `case` numbers the distinct case labels given to [`RecordSink::begin_trial`] from 0 in order
//!   of first appearance and `trial` is the trial index given there — e.g. `c0t0`, `c0t1`,
//!   `c1t0`. Such names fit Linux's 15-character interface names, so `canplayer` can map them
//!   (`canplayer vcan0=c1t2 …`), and each trial's frames can be picked out by interface.
//! - Id: three upper-case hex digits for a standard id, eight for an extended one (candump's
//!   rule: readers tell them apart by length).
//! - Data: contiguous upper-case hex, nothing for an empty frame (`110#`); a remote frame is `R`,
//!   followed by its DLC when that is not zero (`7FF#R4`), as can-utils writes it.
//!
//! Values, events and results are not bus traffic and are ignored. Writes go through a
//! [`BufWriter`]; [`RecordSink::finish`] flushes it (and so does dropping the sink, ignoring
//! errors).

use std::collections::HashSet;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use hilbench_core::record::{RecordError, RecordSink};
use hilbench_core::{CanFrame, Frame, SimTime};

/// Writes the bus of a run as a `candump -L` log; see the [module documentation](self).
#[derive(Debug)]
pub struct CandumpSink<W: Write> {
    out: BufWriter<W>,
    /// The run has exactly one trial: its interface is `can0`.
    single: bool,
    /// Case labels in order of first appearance.
    cases: Vec<String>,
    /// `(case index, trial)` of every trial begun.
    begun: HashSet<(usize, u32)>,
    /// The current trial's interface name; `None` before the first trial.
    iface: Option<String>,
    /// The line being written, reused.
    line: Vec<u8>,
    finished: bool,
}

impl CandumpSink<File> {
    /// Creates (or truncates) the log file at `path`; see [`CandumpSink::new`].
    pub fn create(path: impl AsRef<Path>, total_trials: usize) -> Result<Self, RecordError> {
        Ok(Self::new(File::create(path)?, total_trials))
    }
}

impl<W: Write> CandumpSink<W> {
    /// A sink writing to `writer` (buffered here). `total_trials` is the number of trials the
    /// run records, all cases together: `1` names the interface `can0`, anything else
    /// `c{case}t{trial}`.
    pub fn new(writer: W, total_trials: usize) -> Self {
        CandumpSink {
            out: BufWriter::new(writer),
            single: total_trials == 1,
            cases: Vec::new(),
            begun: HashSet::new(),
            iface: None,
            line: Vec::with_capacity(64),
            finished: false,
        }
    }

    /// Flushes and returns the writer.
    pub fn into_inner(self) -> Result<W, RecordError> {
        self.out
            .into_inner()
            .map_err(|e| RecordError::Io(e.into_error()))
    }

    fn check_open(&self) -> Result<(), RecordError> {
        if self.finished {
            Err(RecordError::Format(
                "candump: the recording is already finished".into(),
            ))
        } else {
            Ok(())
        }
    }
}

/// Appends `(SECONDS.MICROS) IFACE ID#DATA` (no newline) to `line`, the seconds zero-padded
/// to ten digits as can-utils' candump writes them (`%010lu.%06lu`).
pub fn write_line(line: &mut Vec<u8>, t: SimTime, iface: &str, frame: &CanFrame) {
    const HEX: &[u8; 16] = b"0123456789ABCDEF";
    let ns = t.as_nanos();
    let id = frame.raw_id();
    // Writing to a Vec cannot fail.
    let _ = if frame.is_extended() {
        write!(
            line,
            "({:010}.{:06}) {iface} {id:08X}#",
            ns / 1_000_000_000,
            ns % 1_000_000_000 / 1_000
        )
    } else {
        write!(
            line,
            "({:010}.{:06}) {iface} {id:03X}#",
            ns / 1_000_000_000,
            ns % 1_000_000_000 / 1_000
        )
    };
    if frame.is_remote_frame() {
        line.push(b'R');
        if frame.dlc() > 0 {
            line.push(HEX[frame.dlc() & 0xF]);
        }
    } else {
        for b in frame.data() {
            line.push(HEX[usize::from(b >> 4)]);
            line.push(HEX[usize::from(b & 0xF)]);
        }
    }
}

/// One candump `-L` line for `frame` at `t` on `iface`, without the newline.
pub fn format_line(t: SimTime, iface: &str, frame: &CanFrame) -> String {
    let mut line = Vec::with_capacity(48);
    write_line(&mut line, t, iface, frame);
    String::from_utf8_lossy(&line).into_owned()
}

impl<W: Write> RecordSink for CandumpSink<W> {
    fn begin_trial(&mut self, case: &str, trial: u32) -> Result<(), RecordError> {
        self.check_open()?;
        let index = match self.cases.iter().position(|c| c == case) {
            Some(i) => i,
            None => {
                self.cases.push(case.to_string());
                self.cases.len() - 1
            }
        };
        if !self.begun.insert((index, trial)) {
            return Err(RecordError::Format(format!(
                "candump: trial {trial} of case {case:?} was already recorded"
            )));
        }
        if self.single && self.begun.len() > 1 {
            return Err(RecordError::Format(format!(
                "candump: the run was declared to have one trial, but trial {trial} of case \
                 {case:?} is another"
            )));
        }
        self.iface = Some(if self.single {
            "can0".to_string()
        } else {
            format!("c{index}t{trial}")
        });
        Ok(())
    }

    fn frame(&mut self, t: SimTime, _sender: &str, frame: &CanFrame) -> Result<(), RecordError> {
        self.check_open()?;
        let Some(iface) = &self.iface else {
            return Err(RecordError::Format(
                "candump: a frame before any trial began".into(),
            ));
        };
        self.line.clear();
        write_line(&mut self.line, t, iface, frame);
        self.line.push(b'\n');
        self.out.write_all(&self.line)?;
        Ok(())
    }

    fn values(
        &mut self,
        _t: SimTime,
        _channel: &str,
        _names: &[&str],
        _values: &[f64],
    ) -> Result<(), RecordError> {
        self.check_open()
    }

    fn records_values(&self) -> bool {
        false
    }

    fn event(&mut self, _t: SimTime, _kind: &str, _detail: &str) -> Result<(), RecordError> {
        self.check_open()
    }

    fn trial_result(&mut self, _t: SimTime, _json: &str) -> Result<(), RecordError> {
        self.check_open()
    }

    fn run_result(&mut self, _json: &str) -> Result<(), RecordError> {
        self.check_open()
    }

    /// Flushes the log. A second call does nothing.
    fn finish(&mut self) -> Result<(), RecordError> {
        if self.finished {
            return Ok(());
        }
        self.finished = true;
        self.out.flush()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hilbench_core::{ExtendedId, StandardId};

    fn std_frame(id: u16, data: &[u8]) -> CanFrame {
        CanFrame::standard(id, data).expect("valid standard frame")
    }

    fn log_of(total_trials: usize, drive: impl FnOnce(&mut CandumpSink<&mut Vec<u8>>)) -> String {
        let mut out = Vec::new();
        let mut sink = CandumpSink::new(&mut out, total_trials);
        drive(&mut sink);
        sink.finish().expect("finish");
        drop(sink);
        String::from_utf8(out).expect("candump log is ASCII")
    }

    #[test]
    fn line_formats_match_candump_dash_l() {
        let t = SimTime::from_millis(5);
        assert_eq!(
            format_line(t, "can0", &std_frame(0x100, &[0x02, 0x00])),
            "(0000000000.005000) can0 100#0200"
        );
        assert_eq!(
            format_line(t, "can0", &std_frame(0x20, &[0xde, 0xad, 0xbe, 0xef])),
            "(0000000000.005000) can0 020#DEADBEEF"
        );
        let ext = ExtendedId::new(0x1234_5678).expect("29-bit id");
        assert_eq!(
            format_line(
                SimTime::from_nanos(12_345_678_999),
                "c1t2",
                &CanFrame::new(ext, &[0xab, 0x01, 0, 0xff, 1, 2, 3, 4]).expect("frame")
            ),
            "(0000000012.345678) c1t2 12345678#AB0100FF01020304"
        );
        let small_ext = ExtendedId::new(0x5).expect("29-bit id");
        assert_eq!(
            format_line(
                SimTime::ZERO,
                "can0",
                &CanFrame::new(small_ext, &[]).expect("frame")
            ),
            "(0000000000.000000) can0 00000005#"
        );
        assert_eq!(
            format_line(SimTime::from_secs(3), "can0", &std_frame(0x123, &[])),
            "(0000000003.000000) can0 123#"
        );
        let sid = StandardId::new(0x123).expect("id");
        assert_eq!(
            format_line(
                SimTime::from_micros(1),
                "can0",
                &CanFrame::new_remote(sid, 0).expect("remote frame")
            ),
            "(0000000000.000001) can0 123#R"
        );
        assert_eq!(
            format_line(
                SimTime::from_micros(1),
                "can0",
                &CanFrame::new_remote(sid, 4).expect("remote frame")
            ),
            "(0000000000.000001) can0 123#R4"
        );
        assert_eq!(
            format_line(
                SimTime::from_micros(1),
                "can0",
                &CanFrame::new_remote(ext, 8).expect("remote frame")
            ),
            "(0000000000.000001) can0 12345678#R8"
        );
    }

    #[test]
    fn timestamps_truncate_to_the_microsecond() {
        let f = std_frame(0x7ff, &[0]);
        assert_eq!(
            format_line(SimTime::from_nanos(999_999), "can0", &f),
            "(0000000000.000999) can0 7FF#00"
        );
        assert_eq!(
            format_line(SimTime::from_nanos(1_999_999_999_999), "can0", &f),
            "(0000001999.999999) can0 7FF#00"
        );
    }

    #[test]
    fn one_trial_is_can0() {
        let log = log_of(1, |s| {
            s.begin_trial("Kp=2 Ki=0.5", 0).expect("begin");
            s.frame(SimTime::from_millis(5), "PLANT", &std_frame(0x100, &[1, 2]))
                .expect("frame");
            s.values(SimTime::from_millis(5), "truth", &["a"], &[1.0])
                .expect("values are ignored");
            s.event(SimTime::from_millis(6), "end", "done")
                .expect("events are ignored");
            s.trial_result(SimTime::from_millis(6), "{}")
                .expect("results are ignored");
            s.run_result("{}").expect("results are ignored");
        });
        assert_eq!(log, "(0000000000.005000) can0 100#0102\n");
    }

    #[test]
    fn several_trials_are_named_by_case_order_and_trial() {
        let f = std_frame(0x110, &[0xff]);
        let t = SimTime::from_millis(1);
        let log = log_of(4, |s| {
            s.begin_trial("Kp=2", 0).expect("begin");
            s.frame(t, "HARNESS", &f).expect("frame");
            s.begin_trial("Kp=2", 1).expect("begin");
            s.frame(t, "HARNESS", &f).expect("frame");
            s.begin_trial("Kp=4", 0).expect("begin");
            s.frame(t, "HARNESS", &f).expect("frame");
            // Case labels are numbered by first appearance, even when they come back.
            s.begin_trial("Kp=1", 7).expect("begin");
            s.frame(t, "HARNESS", &f).expect("frame");
        });
        assert_eq!(
            log,
            "(0000000000.001000) c0t0 110#FF\n\
             (0000000000.001000) c0t1 110#FF\n\
             (0000000000.001000) c1t0 110#FF\n\
             (0000000000.001000) c2t7 110#FF\n"
        );
    }

    #[test]
    fn contract_breaches_are_errors() {
        let mut out = Vec::new();
        let mut s = CandumpSink::new(&mut out, 1);
        let f = std_frame(0x100, &[]);
        assert!(matches!(
            s.frame(SimTime::ZERO, "PLANT", &f),
            Err(RecordError::Format(_))
        ));
        s.begin_trial("a", 0).expect("begin");
        assert!(
            s.begin_trial("a", 1).is_err(),
            "a second trial in a one-trial run"
        );
        s.finish().expect("finish");
        s.finish().expect("a second finish does nothing");
        assert!(s.frame(SimTime::ZERO, "PLANT", &f).is_err());
        assert!(s.event(SimTime::ZERO, "end", "").is_err());

        let mut out = Vec::new();
        let mut s = CandumpSink::new(&mut out, 3);
        s.begin_trial("a", 0).expect("begin");
        assert!(s.begin_trial("a", 0).is_err(), "the same trial twice");
    }

    #[test]
    fn finish_flushes_and_drop_flushes_too() {
        let dir = std::env::temp_dir().join(format!("hilbench-candump-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("drop.log");
        {
            let mut s = CandumpSink::create(&path, 1).expect("create");
            s.begin_trial("a", 0).expect("begin");
            s.frame(SimTime::ZERO, "PLANT", &std_frame(0x1, &[0xa5]))
                .expect("frame");
            // Dropped without finish.
        }
        let text = std::fs::read_to_string(&path).expect("read log");
        assert_eq!(text, "(0000000000.000000) can0 001#A5\n");

        let mut s = CandumpSink::new(Vec::new(), 1);
        s.begin_trial("a", 0).expect("begin");
        s.frame(SimTime::ZERO, "PLANT", &std_frame(0x2, &[]))
            .expect("frame");
        let bytes = s.into_inner().expect("into_inner flushes");
        assert_eq!(bytes, b"(0000000000.000000) can0 002#\n");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
