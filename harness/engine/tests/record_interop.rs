//! Interop checks of the recordings against outside readers (Python).
//!
//! 1. `candump_log_decodes_with_cantools`: frames encoded with the shipped servo DBC are written
//!    by `CandumpSink`, and `python3 -m cantools decode --single-line servo.dbc < log` must echo
//!    every line and decode every signal to the value we encoded (unknown ids — an extended and
//!    a remote frame — must be parsed and reported as unknown).
//! 2. `mcap_recording_reads_with_python_mcap`: a recording with every kind of record is written by
//!    `McapSink`, as protobuf and as JSON, and `tests/data/read_mcap.py` (python `mcap`, and
//!    `mcap-protobuf-support`'s decoder for the protobuf channels) reads every channel, decodes
//!    and checks every message against its schema, checks the attachment is the scenario file and
//!    prints counts per topic, which we compare; it also dumps every decoded message, which must
//!    be exactly what was recorded (every value to the bit, NaN a NaN in protobuf and `null` in
//!    JSON). It reads through the summary's chunk indexes (the indexed path) and checks that
//!    the statistics count every message and that a front-to-back read (chunk CRCs checked)
//!    gives the same messages.
//! 3. `mcap_many_chunks_read_with_python_mcap`: the same for a recording of several chunks.
//!
//! Needs `python3` with the packages in `tests/requirements.txt` (`pip install -r
//! tests/requirements.txt` from the workspace root); each test fails without them unless
//! `HILBENCH_SKIP_PYTHON=1`. `HILBENCH_PYTHON` names another interpreter.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use hilbench_core::dbc::Dbc;
use hilbench_core::record::RecordError;
use hilbench_core::record::RecordSink;
use hilbench_core::{CanFrame, ExtendedId, Frame, SimTime, StandardId};
use hilbench_engine::record::mcap::{sanitize, RecordFormat};
use hilbench_engine::record::{CandumpSink, McapSink};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("..")
        .canonicalize()
        .expect("workspace root exists")
}

fn servo_dbc_path() -> PathBuf {
    workspace()
        .join("scenarios")
        .join("servo")
        .join("servo.dbc")
}

fn servo_dbc() -> Dbc {
    let text = std::fs::read_to_string(servo_dbc_path()).expect("read scenarios/servo/servo.dbc");
    Dbc::parse(&text).expect("servo.dbc parses")
}

/// The interpreter, if `import {module}` works there. `None` (after printing a SKIP line) when it
/// does not and `HILBENCH_SKIP_PYTHON=1`; panics naming the package otherwise.
fn python_with(module: &str, package: &str, test: &str) -> Option<String> {
    let python = std::env::var("HILBENCH_PYTHON").unwrap_or_else(|_| "python3".to_string());
    let probe = Command::new(&python)
        .args(["-c", &format!("import {module}")])
        .output();
    if probe.as_ref().is_ok_and(|o| o.status.success()) {
        return Some(python);
    }
    if std::env::var("HILBENCH_SKIP_PYTHON").as_deref() == Ok("1") {
        println!("SKIP {test}: `{python} -c \"import {module}\"` failed; HILBENCH_SKIP_PYTHON=1");
        return None;
    }
    let why = match &probe {
        Ok(o) => String::from_utf8_lossy(&o.stderr).into_owned(),
        Err(e) => e.to_string(),
    };
    panic!(
        "the python package `{package}` is needed for this test: run `pip install -r \
         tests/requirements.txt` from the workspace root (or set HILBENCH_SKIP_PYTHON=1 to skip \
         it). `{python} -c \"import {module}\"` said: {why}"
    );
}

/// A frame of DBC message `name` carrying `value` in its only signal.
fn encode(dbc: &Dbc, name: &str, value: f64) -> CanFrame {
    let m = dbc.message(name).expect("message in servo.dbc");
    assert_eq!(m.signals.len(), 1, "{name} has one signal");
    m.encode(&[value])
        .unwrap_or_else(|e| panic!("encode {name} {value}: {e}"))
}

/// What we expect cantools to say about one line.
enum Expect {
    /// `Message(signal: value unit)`, with our own decode of the frame and the value encoded.
    Signal {
        message: &'static str,
        signal: String,
        encoded: f64,
        ours: f64,
        factor: f64,
    },
    /// `Unknown frame id N (0x…)`.
    Unknown(u32),
}

/// Parses `Message(sig: value unit, …)` into the name and (signal, value) pairs.
fn parse_decoded(text: &str) -> (String, Vec<(String, f64)>) {
    let (name, rest) = text
        .split_once('(')
        .unwrap_or_else(|| panic!("cantools output without '(': {text}"));
    let body = rest
        .strip_suffix(')')
        .unwrap_or_else(|| panic!("cantools output without ')': {text}"));
    let signals = body
        .split(", ")
        .map(|kv| {
            let (sig, value) = kv
                .split_once(": ")
                .unwrap_or_else(|| panic!("signal without ': ' in {text}"));
            let number = value.split_whitespace().next().unwrap_or_default();
            let v: f64 = number
                .parse()
                .unwrap_or_else(|_| panic!("signal value {value:?} in {text} is not a number"));
            (sig.to_string(), v)
        })
        .collect();
    (name.to_string(), signals)
}

#[test]
fn candump_log_decodes_with_cantools() {
    let Some(python) = python_with("cantools", "cantools", "candump_log_decodes_with_cantools")
    else {
        return;
    };
    let dbc = servo_dbc();
    let cases: [(&'static str, &str, &[f64]); 3] = [
        ("ServoFeedback", "PLANT", &[0.0, 1.0, 512.0, 700.0, 1023.0]),
        (
            "ServoSetpoint",
            "HARNESS",
            &[-327.68, -12.34, 0.0, 0.01, 45.5, 90.0, 327.67],
        ),
        (
            "ServoCommand",
            "DUT",
            &[-90.0, -7.2, -0.01, 0.0, 33.33, 90.0],
        ),
    ];

    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let log_path = dir.join("record_interop_candump.log");
    let mut expected = Vec::new();
    {
        // Two trials, so the interfaces are c0t0 and c0t1.
        let mut sink = CandumpSink::create(&log_path, 2).expect("create candump log");
        let mut t_us = 0u64;
        for trial in 0..2u32 {
            sink.begin_trial("Kp=2 Ki=0.5", trial).expect("begin trial");
            for (message, sender, values) in cases {
                let m = dbc.message(message).expect("message in servo.dbc");
                for &v in values {
                    let frame = encode(&dbc, message, v);
                    let mut ours = [f64::NAN];
                    m.decode(&frame, &mut ours).expect("decode our frame");
                    t_us += 1_250;
                    sink.frame(SimTime::from_micros(t_us), sender, &frame)
                        .expect("write frame");
                    expected.push(Expect::Signal {
                        message,
                        signal: m.signals[0].name.clone(),
                        encoded: v,
                        ours: ours[0],
                        factor: m.signals[0].factor,
                    });
                }
            }
            let ext = ExtendedId::new(0x1234_5678).expect("29-bit id");
            let sid = StandardId::new(0x7ff).expect("11-bit id");
            for frame in [
                CanFrame::new(ext, &[1, 2, 3]).expect("frame"),
                CanFrame::new_remote(sid, 0).expect("remote frame"),
                CanFrame::new_remote(ext, 2).expect("remote frame"),
            ] {
                t_us += 1_250;
                sink.frame(SimTime::from_micros(t_us), "HARNESS", &frame)
                    .expect("write frame");
                expected.push(Expect::Unknown(frame.raw_id()));
            }
        }
        sink.finish().expect("finish candump log");
    }
    let log = std::fs::read_to_string(&log_path).expect("read candump log back");
    let our_lines: Vec<&str> = log.lines().collect();
    assert_eq!(our_lines.len(), expected.len());
    assert!(
        our_lines[0].starts_with("(0000000000.001250) c0t0 100#"),
        "{}",
        our_lines[0]
    );
    assert!(
        our_lines[expected.len() / 2].contains(" c0t1 "),
        "{}",
        our_lines[expected.len() / 2]
    );

    let output = Command::new(&python)
        .args(["-m", "cantools", "decode", "--single-line"])
        .arg(servo_dbc_path())
        .stdin(Stdio::from(File::open(&log_path).expect("open log")))
        .output()
        .expect("run cantools decode");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success(),
        "cantools decode failed ({}):\n{stdout}\n{stderr}",
        output.status
    );
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(
        lines.len(),
        expected.len(),
        "one line out per line in:\n{stdout}"
    );

    for ((line, ours), want) in lines.iter().zip(&our_lines).zip(&expected) {
        let (echo, decoded) = line
            .split_once(" :: ")
            .unwrap_or_else(|| panic!("cantools did not parse our line {ours:?}: {line}"));
        assert_eq!(echo, *ours, "cantools echoes the line it read");
        match want {
            Expect::Unknown(id) => assert!(
                decoded.starts_with(&format!("Unknown frame id {id} ")),
                "{ours}: {decoded}"
            ),
            Expect::Signal {
                message,
                signal,
                encoded,
                ours: our_value,
                factor,
            } => {
                let (name, signals) = parse_decoded(decoded);
                assert_eq!(name, *message, "{ours}: {decoded}");
                assert_eq!(signals.len(), 1, "{ours}: {decoded}");
                let (sig, theirs) = &signals[0];
                assert_eq!(sig, signal, "{ours}: {decoded}");
                assert!(
                    (theirs - our_value).abs() <= 1e-9 * our_value.abs().max(1.0),
                    "{ours}: cantools decodes {theirs}, we decode {our_value}"
                );
                assert!(
                    (theirs - encoded).abs() <= factor.abs() / 2.0 * (1.0 + 1e-9),
                    "{ours}: cantools decodes {theirs}, we encoded {encoded}"
                );
            }
        }
    }
    println!("cantools decoded {} candump lines", lines.len());
}

const TRUTH: [&str; 2] = ["angle_deg", "velocity_dps"];
const SENSORS: [&str; 1] = ["pot_adc_counts"];
const COMMANDS: [&str; 1] = ["servo_write"];
const REFERENCE: [&str; 1] = ["setpoint_deg"];

/// Steps per trial.
const STEPS: u64 = 20;
/// Steps per trial of the long recording, whose three trials (about 2 MB of records) fill
/// many chunks.
const LONG_STEPS: u64 = 2000;

/// One trial's records at 5 ms steps: per step the three servo frames, truth, sensors,
/// commands and reference (the angle ramping over 20 steps, again and again); an extended and
/// a remote frame; an end-stop event and the end event; the trial's result.
fn record_trial(sink: &mut impl RecordSink, dbc: &Dbc, case: &str, trial: u32, steps: u64) {
    sink.begin_trial(case, trial).expect("begin trial");
    for i in 0..steps {
        let t = SimTime::from_millis(5 * i);
        let angle = 4.5 * (i % 20) as f64;
        let counts = (angle / 280.0 * 1023.0).round();
        let command = (90.0 - angle).clamp(-90.0, 90.0);
        let setpoint = 90.0;
        sink.frame(t, "PLANT", &encode(dbc, "ServoFeedback", counts))
            .expect("frame");
        sink.frame(t, "HARNESS", &encode(dbc, "ServoSetpoint", setpoint))
            .expect("frame");
        // A non-finite value: NaN in protobuf, null in JSON.
        let velocity = if i == 3 { f64::NAN } else { 900.0 };
        sink.values(t, "truth", &TRUTH, &[angle, velocity])
            .expect("truth");
        sink.values(t, "sensors", &SENSORS, &[counts])
            .expect("sensors");
        sink.values(t, "reference", &REFERENCE, &[setpoint])
            .expect("reference");
        let t_dut = t + SimTime::from_micros(300);
        sink.values(t_dut, "commands", &COMMANDS, &[command])
            .expect("commands");
        sink.frame(t_dut, "DUT", &encode(dbc, "ServoCommand", command))
            .expect("frame");
    }
    let end = SimTime::from_millis(5 * steps);
    let ext = ExtendedId::new(0x1abc_def0).expect("29-bit id");
    sink.frame(end, "HARNESS", &CanFrame::new(ext, &[0xff]).expect("frame"))
        .expect("frame");
    let sid = StandardId::new(0x7ff).expect("11-bit id");
    sink.frame(
        end,
        "HARNESS",
        &CanFrame::new_remote(sid, 2).expect("frame"),
    )
    .expect("frame");
    sink.event(end, "end_stop", "shaft at the 270\u{b0} stop")
        .expect("event");
    sink.event(end, "end", "duration reached").expect("event");
    sink.trial_result(
        end,
        &format!(r#"{{"case":"{case}","trial":{trial},"passed":true,"metrics":{{"rise_time_s":0.125,"overshoot_pct":null}}}}"#),
    )
    .expect("trial result");
}

/// Every call made to a sink, as the lines `read_mcap.py` dumps for the recording: `topic
/// sequence name=value …` (see the script).
struct Capture {
    format: RecordFormat,
    prefix: String,
    lines: Vec<(String, String)>,
}

impl Capture {
    fn new(format: RecordFormat) -> Capture {
        Capture {
            format,
            prefix: String::new(),
            lines: Vec::new(),
        }
    }

    fn push(&mut self, topic: String, fields: String) {
        self.lines.push((topic, fields));
    }

    /// The lines with their per-topic sequence numbers.
    fn dump(&self) -> Vec<String> {
        let mut seq = std::collections::HashMap::<&str, u32>::new();
        self.lines
            .iter()
            .map(|(topic, fields)| {
                let n = seq.entry(topic).or_insert(0);
                let line = format!("{topic} {n} {fields}");
                *n += 1;
                line
            })
            .collect()
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// A double as the dump writes it: `d:` and its bits.
fn double(v: f64) -> String {
    format!("d:{:016x}", v.to_bits())
}

/// JSON text with sorted keys and no spaces (Python's `sort_keys=True, separators=(",", ":")`).
fn canonical(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Object(m) => {
            let mut keys: Vec<&String> = m.keys().collect();
            keys.sort();
            let body: Vec<String> = keys
                .iter()
                .map(|k| {
                    format!(
                        "{}:{}",
                        serde_json::Value::from(k.as_str()),
                        canonical(&m[*k])
                    )
                })
                .collect();
            format!("{{{}}}", body.join(","))
        }
        serde_json::Value::Array(a) => {
            let body: Vec<String> = a.iter().map(canonical).collect();
            format!("[{}]", body.join(","))
        }
        other => other.to_string(),
    }
}

impl RecordSink for Capture {
    fn begin_trial(&mut self, case: &str, trial: u32) -> Result<(), RecordError> {
        self.prefix = format!("/{}/trial{trial}", sanitize(case));
        Ok(())
    }

    fn frame(&mut self, t: SimTime, sender: &str, frame: &CanFrame) -> Result<(), RecordError> {
        let fields = format!(
            "t_ns={} id={} extended={} remote={} dlc={} data=x:{} sender={}",
            t.as_nanos(),
            frame.raw_id(),
            frame.is_extended(),
            frame.is_remote_frame(),
            frame.dlc(),
            hex(Frame::data(frame)),
            serde_json::Value::from(sender)
        );
        self.push(format!("{}/can", self.prefix), fields);
        Ok(())
    }

    fn values(
        &mut self,
        t: SimTime,
        channel: &str,
        names: &[&str],
        values: &[f64],
    ) -> Result<(), RecordError> {
        let mut fields = format!("t_ns={}", t.as_nanos());
        for (n, v) in names.iter().zip(values) {
            let v = match self.format {
                RecordFormat::Json if !v.is_finite() => "null".to_string(),
                _ => double(*v),
            };
            fields.push_str(&format!(" {n}={v}"));
        }
        self.push(format!("{}/{channel}", self.prefix), fields);
        Ok(())
    }

    fn event(&mut self, t: SimTime, kind: &str, detail: &str) -> Result<(), RecordError> {
        let fields = format!(
            "t_ns={} kind={} detail={}",
            t.as_nanos(),
            serde_json::Value::from(kind),
            serde_json::Value::from(detail)
        );
        self.push(format!("{}/events", self.prefix), fields);
        Ok(())
    }

    fn trial_result(&mut self, _t: SimTime, json: &str) -> Result<(), RecordError> {
        let v: serde_json::Value = serde_json::from_str(json).expect("a result is JSON");
        self.push(
            format!("{}/result", self.prefix),
            format!("json={}", canonical(&v)),
        );
        Ok(())
    }

    fn run_result(&mut self, json: &str) -> Result<(), RecordError> {
        let v: serde_json::Value = serde_json::from_str(json).expect("a result is JSON");
        self.push("/run/result".to_string(), format!("json={}", canonical(&v)));
        Ok(())
    }

    fn finish(&mut self) -> Result<(), RecordError> {
        Ok(())
    }
}

#[test]
fn mcap_recording_reads_with_python_mcap() {
    let test = "mcap_recording_reads_with_python_mcap";
    let Some(python) = python_with("mcap.reader", "mcap", test) else {
        return;
    };
    if python_with("mcap_protobuf.decoder", "mcap-protobuf-support", test).is_none() {
        return;
    }
    for format in [RecordFormat::Protobuf, RecordFormat::Json] {
        let chunks = python_reads(&python, format, STEPS);
        assert_eq!(chunks, 1, "{format:?}");
    }
}

/// A recording of several chunks, read through its chunk indexes by python `mcap`.
#[test]
fn mcap_many_chunks_read_with_python_mcap() {
    let test = "mcap_many_chunks_read_with_python_mcap";
    let Some(python) = python_with("mcap.reader", "mcap", test) else {
        return;
    };
    if python_with("mcap_protobuf.decoder", "mcap-protobuf-support", test).is_none() {
        return;
    }
    let chunks = python_reads(&python, RecordFormat::Protobuf, LONG_STEPS);
    assert!(chunks >= 4, "{chunks} chunks");
}

/// Records the interop run in `format` with `steps` steps per trial and has `read_mcap.py`
/// read it back; the number of chunks it reports.
fn python_reads(python: &str, format: RecordFormat, steps: u64) -> u64 {
    let dbc = servo_dbc();
    let scenario_path = workspace()
        .join("scenarios")
        .join("servo")
        .join("step.toml");
    let scenario = std::fs::read_to_string(&scenario_path).expect("read step.toml");

    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let name = format!("{}_{steps}", format.name());
    let path = dir.join(format!("record_interop_{name}.mcap"));
    let dump = dir.join(format!("record_interop_{name}.txt"));
    let version = env!("CARGO_PKG_VERSION");
    let mut capture = Capture::new(format);
    {
        let mcap = McapSink::create_with_format(
            &path,
            format,
            "step.toml",
            &scenario,
            &[
                ("seed", "2014"),
                ("version", version),
                ("scenario", "servo-step"),
            ],
        )
        .expect("create mcap");
        let mut sink = (mcap, &mut capture);
        let trials = [("Kp=2 Ki=0.5", 0), ("Kp=2 Ki=0.5", 1), ("Kp=1.5 Ki=0.5", 0)];
        for (case, trial) in trials {
            record_trial(&mut sink, &dbc, case, trial, steps);
        }
        sink.run_result(r#"{"scenario":"servo-step","passed":true,"cases":[]}"#)
            .expect("run result");
        sink.finish().expect("finish mcap");
    }

    let output = Command::new(python)
        .arg(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("tests")
                .join("data")
                .join("read_mcap.py"),
        )
        .arg(&path)
        .arg(&scenario_path)
        .arg(&dump)
        .output()
        .expect("run read_mcap.py");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    println!("{stdout}");
    assert!(
        output.status.success(),
        "python mcap rejects our {name} recording ({}):\n{stdout}\n{stderr}",
        output.status
    );
    let dumped = std::fs::read_to_string(&dump).expect("read_mcap.py's dump");
    let want = capture.dump();
    assert_eq!(
        want.len(),
        3 * (7 * steps as usize + 5) + 1,
        "every call captured"
    );
    for (k, (got, want)) in dumped.lines().zip(&want).enumerate() {
        assert_eq!(got, want, "{name}: message {k} as python decodes it");
    }
    assert_eq!(
        dumped.lines().count(),
        want.len(),
        "{name}: messages dumped"
    );

    let steps = steps as usize;
    let mut want = vec![
        format!("HEADER profile='' library='hilbench {version}'"),
        "ATTACHMENT step.toml application/toml matches".to_string(),
        format!("METADATA hilbench scenario=servo-step seed=2014 version={version}"),
    ];
    let mut topics = Vec::new();
    for prefix in [
        "/Kp=1.5_Ki=0.5/trial0",
        "/Kp=2_Ki=0.5/trial0",
        "/Kp=2_Ki=0.5/trial1",
    ] {
        topics.push((format!("{prefix}/can"), 3 * steps + 2));
        topics.push((format!("{prefix}/commands"), steps));
        topics.push((format!("{prefix}/events"), 2));
        topics.push((format!("{prefix}/reference"), steps));
        topics.push((format!("{prefix}/result"), 1));
        topics.push((format!("{prefix}/sensors"), steps));
        topics.push((format!("{prefix}/truth"), steps));
    }
    topics.push(("/run/result".to_string(), 1));
    let total: usize = topics.iter().map(|(_, n)| n).sum();
    want.extend(topics.iter().map(|(t, n)| format!("TOPIC {t} {n}")));
    want.push(format!(
        "CHECKED {total} messages on {} topics",
        topics.len()
    ));
    let mut got: Vec<&str> = stdout.lines().collect();
    // The last line: `SUMMARY n messages in k chunks; …`.
    let indexed = got.pop().unwrap_or_default();
    let chunks = indexed
        .strip_prefix(&format!("SUMMARY {total} messages in "))
        .and_then(|rest| rest.strip_suffix(" chunks; the indexed reads match the stream"))
        .and_then(|k| k.parse::<u64>().ok())
        .unwrap_or_else(|| panic!("read_mcap.py's last line ({name}): {indexed:?}"));
    assert_eq!(got, want, "read_mcap.py summary ({name})");
    chunks
}
