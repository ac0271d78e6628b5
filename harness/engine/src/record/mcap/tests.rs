//! The MCAP sink's tests: files read back with the `mcap` crate.

use super::*;
use ::mcap::records::Record;
use ::mcap::{MessageStream, Summary};
use hilbench_core::{ExtendedId, StandardId};
use serde_json::json;
use std::io::Cursor;

const SCENARIO: &str = "name = \"step\"\nseed = 7\n";
const TRUTH: [&str; 2] = ["angle_deg", "rate_dps"];

fn ms(n: u64) -> SimTime {
    SimTime::from_millis(n)
}

fn new_sink(file: &mut Cursor<Vec<u8>>) -> McapSink<&mut Cursor<Vec<u8>>> {
    new_sink_as(file, RecordFormat::Protobuf)
}

pub(super) fn new_sink_as(
    file: &mut Cursor<Vec<u8>>,
    format: RecordFormat,
) -> McapSink<&mut Cursor<Vec<u8>>> {
    McapSink::new_with_format(
        file,
        format,
        "step.toml",
        SCENARIO,
        &[("seed", "7"), ("version", "0.1.0")],
    )
    .expect("start mcap")
}

/// Two trials of "Kp=2 Ki=0.5" and one of "Kp=4", then the run result. Per trial: 3 frames
/// (standard, extended, remote), `k + 2` truth records, 1 event, 1 result.
pub(super) fn record(sink: &mut impl RecordSink) {
    let std_frame = CanFrame::standard(0x100, &[0x00, 0x02]).expect("frame");
    let ext = ExtendedId::new(0x1234_5678).expect("id");
    let ext_frame = CanFrame::new(ext, &[0xde, 0xad, 0xbe, 0xef]).expect("frame");
    let sid = StandardId::new(0x7ff).expect("id");
    let remote = CanFrame::new_remote(sid, 4).expect("frame");
    for (case, trial) in [("Kp=2 Ki=0.5", 0), ("Kp=2 Ki=0.5", 1), ("Kp=4", 0)] {
        sink.begin_trial(case, trial).expect("begin");
        sink.frame(ms(1), "PLANT", &std_frame).expect("frame");
        for i in 0..u64::from(trial) + 2 {
            let v = if i == 1 { f64::NAN } else { 0.5 * i as f64 };
            sink.values(ms(2 + i), "truth", &TRUTH, &[v, f64::INFINITY])
                .expect("values");
        }
        sink.frame(ms(5), "DUT", &ext_frame).expect("frame");
        sink.frame(ms(6), "HARNESS", &remote).expect("frame");
        sink.event(ms(7), "end", "trial \"done\"").expect("event");
        sink.trial_result(ms(8), r#"{"passed":true}"#)
            .expect("trial result");
    }
    sink.run_result(r#"{"cases":2}"#).expect("run result");
}

#[derive(Debug, Default)]
struct Topic {
    schema_name: String,
    schema_encoding: String,
    message_encoding: String,
    /// The JSON schema; `Null` for a protobuf one.
    schema: Value,
    /// The protobuf schema's bytes.
    descriptor: Vec<u8>,
    metadata: BTreeMap<String, String>,
    /// (log_time, publish_time, sequence, message); a protobuf message as the same JSON
    /// (a non-finite double as `null`).
    messages: Vec<(u64, u64, u32, Value)>,
    /// A protobuf values message's doubles, exactly.
    doubles: Vec<Vec<f64>>,
}

/// A protobuf message of `schema_name` (described by `descriptor`) as JSON.
fn proto_to_json(schema_name: &str, descriptor: &[u8], data: &[u8]) -> (Value, Vec<f64>) {
    use prost::Message;
    match schema_name {
        CAN_SCHEMA_NAME => {
            let m = proto::CanFrameMessage::decode(data).expect("a CanFrame");
            let v = json!({"t_ns": m.t_ns, "id": m.id, "extended": m.extended,
                "remote": m.remote, "dlc": m.dlc, "data": m.data, "sender": m.sender});
            (v, vec![])
        }
        EVENT_SCHEMA_NAME => {
            let m = proto::EventMessage::decode(data).expect("an Event");
            let v = json!({"t_ns": m.t_ns, "kind": m.kind, "detail": m.detail});
            (v, vec![])
        }
        _ => {
            let names = proto::values_names(schema_name, descriptor).expect("values schema");
            let (t_ns, values) = proto::decode_values(data, names.len()).expect("values");
            let mut obj = serde_json::Map::new();
            obj.insert("t_ns".into(), json!(t_ns));
            for (n, v) in names.iter().zip(&values) {
                obj.insert(n.clone(), json!(v));
            }
            (Value::Object(obj), values)
        }
    }
}

fn read_back(bytes: &[u8]) -> BTreeMap<String, Topic> {
    let mut topics: BTreeMap<String, Topic> = BTreeMap::new();
    for m in MessageStream::new(bytes).expect("mcap opens") {
        let m = m.expect("message reads");
        let topic = topics.entry(m.channel.topic.clone()).or_default();
        let schema = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        topic.schema_name = schema.name.clone();
        topic.schema_encoding = schema.encoding.clone();
        topic.message_encoding = m.channel.message_encoding.clone();
        topic.metadata = m.channel.metadata.clone();
        let msg: Value = if schema.encoding == "protobuf" {
            topic.descriptor = schema.data.to_vec();
            let (msg, doubles) = proto_to_json(&schema.name, &schema.data, &m.data);
            topic.doubles.push(doubles);
            msg
        } else {
            topic.schema = serde_json::from_slice(&schema.data).expect("schema is JSON");
            serde_json::from_slice(&m.data).expect("message is JSON")
        };
        topic
            .messages
            .push((m.log_time, m.publish_time, m.sequence, msg));
    }
    topics
}

/// The keys of `msg` are exactly the schema's required keys, with the schema's types.
fn conforms(schema: &Value, msg: &Value) -> bool {
    let Some(obj) = msg.as_object() else {
        return false;
    };
    let Some(props) = schema["properties"].as_object() else {
        return schema["type"] == "object";
    };
    let required: Vec<&str> = schema["required"]
        .as_array()
        .map(|r| r.iter().filter_map(Value::as_str).collect())
        .unwrap_or_default();
    let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
    let mut req = required.clone();
    keys.sort_unstable();
    req.sort_unstable();
    keys == req
        && obj.iter().all(|(k, v)| {
            let types: Vec<&str> = match &props[k]["type"] {
                Value::String(s) => vec![s.as_str()],
                Value::Array(a) => a.iter().filter_map(Value::as_str).collect(),
                _ => vec![],
            };
            types.iter().any(|t| match *t {
                "integer" => v.is_u64() || v.is_i64(),
                "number" => v.is_number(),
                "null" => v.is_null(),
                "boolean" => v.is_boolean(),
                "string" => v.is_string(),
                "array" => v.is_array(),
                "object" => v.is_object(),
                _ => false,
            })
        })
}

#[test]
fn a_synthetic_run_reads_back_as_protobuf() {
    let topics = synthetic_run(RecordFormat::Protobuf);
    for (name, topic) in &topics {
        let results = name.ends_with("/result");
        let (enc, schema_enc) = if results {
            ("json", "jsonschema")
        } else {
            ("protobuf", "protobuf")
        };
        assert_eq!(topic.message_encoding, enc, "{name}");
        assert_eq!(topic.schema_encoding, schema_enc, "{name}");
    }
    let can = &topics["/Kp=2_Ki=0.5/trial0/can"];
    assert_eq!(can.descriptor, proto::can_descriptor());
    let events = &topics["/Kp=4/trial0/events"];
    assert_eq!(events.descriptor, proto::event_descriptor());
    // NaN and infinity as they are, not null.
    let truth = &topics["/Kp=2_Ki=0.5/trial1/truth"];
    assert_eq!(truth.descriptor, proto::values_descriptor("truth", &TRUTH));
    let bits: Vec<Vec<u64>> = truth
        .doubles
        .iter()
        .map(|v| v.iter().map(|x| x.to_bits()).collect())
        .collect();
    let inf = f64::INFINITY.to_bits();
    assert_eq!(
        bits,
        [
            vec![0.0f64.to_bits(), inf],
            vec![f64::NAN.to_bits(), inf],
            vec![1.0f64.to_bits(), inf],
        ]
    );
}

#[test]
fn a_synthetic_run_reads_back_as_json() {
    let topics = synthetic_run(RecordFormat::Json);
    for (name, topic) in &topics {
        assert_eq!(topic.message_encoding, "json", "{name}");
        assert_eq!(topic.schema_encoding, "jsonschema", "{name}");
        for (_, _, _, msg) in &topic.messages {
            assert!(
                conforms(&topic.schema, msg),
                "{name}: {msg} vs {}",
                topic.schema
            );
        }
    }
    assert_eq!(topics["/Kp=2_Ki=0.5/trial0/can"].schema, can_schema());
    assert_eq!(
        topics["/Kp=2_Ki=0.5/trial1/truth"].schema,
        values_schema("truth", &TRUTH)
    );
    assert_eq!(
        topics["/Kp=4/trial0/result"].schema,
        json!({"type": "object"})
    );
}

/// The checks both formats pass (messages compared as JSON), and the topics.
fn synthetic_run(format: RecordFormat) -> BTreeMap<String, Topic> {
    let mut file = Cursor::new(Vec::new());
    {
        let mut sink = new_sink_as(&mut file, format);
        record(&mut sink);
        sink.finish().expect("finish");
    }
    let bytes = file.into_inner();
    let topics = read_back(&bytes);

    let counts: Vec<(&str, usize)> = topics
        .iter()
        .map(|(k, t)| (k.as_str(), t.messages.len()))
        .collect();
    assert_eq!(
        counts,
        [
            ("/Kp=2_Ki=0.5/trial0/can", 3),
            ("/Kp=2_Ki=0.5/trial0/events", 1),
            ("/Kp=2_Ki=0.5/trial0/result", 1),
            ("/Kp=2_Ki=0.5/trial0/truth", 2),
            ("/Kp=2_Ki=0.5/trial1/can", 3),
            ("/Kp=2_Ki=0.5/trial1/events", 1),
            ("/Kp=2_Ki=0.5/trial1/result", 1),
            ("/Kp=2_Ki=0.5/trial1/truth", 3),
            ("/Kp=4/trial0/can", 3),
            ("/Kp=4/trial0/events", 1),
            ("/Kp=4/trial0/result", 1),
            ("/Kp=4/trial0/truth", 2),
            ("/run/result", 1),
        ]
    );

    for (name, topic) in &topics {
        for (i, (log, publish, seq, msg)) in topic.messages.iter().enumerate() {
            assert_eq!(log, publish, "{name}: publish_time is log_time");
            assert_eq!(*seq as usize, i, "{name}: sequence counts per channel");
            if let Some(t_ns) = msg.get("t_ns") {
                assert_eq!(t_ns.as_u64(), Some(*log), "{name}: log_time is t_ns");
            }
        }
        if name != RUN_RESULT_TOPIC {
            let trial = if name.contains("trial1") { "1" } else { "0" };
            let case = if name.starts_with("/Kp=4") {
                "Kp=4"
            } else {
                "Kp=2 Ki=0.5"
            };
            assert_eq!(topic.metadata.get("case").map(String::as_str), Some(case));
            assert_eq!(topic.metadata.get("trial").map(String::as_str), Some(trial));
        }
    }

    let can = &topics["/Kp=2_Ki=0.5/trial0/can"];
    assert_eq!(can.schema_name, CAN_SCHEMA_NAME);
    let can_msgs: Vec<&Value> = can.messages.iter().map(|m| &m.3).collect();
    assert_eq!(
        can_msgs,
        [
            &json!({"t_ns": 1_000_000, "id": 256, "extended": false, "remote": false,
                    "dlc": 2, "data": [0, 2], "sender": "PLANT"}),
            &json!({"t_ns": 5_000_000, "id": 0x1234_5678, "extended": true, "remote": false,
                    "dlc": 4, "data": [0xde, 0xad, 0xbe, 0xef], "sender": "DUT"}),
            &json!({"t_ns": 6_000_000, "id": 0x7ff, "extended": false, "remote": true,
                    "dlc": 4, "data": [], "sender": "HARNESS"}),
        ]
    );
    let times: Vec<u64> = can.messages.iter().map(|m| m.0).collect();
    assert_eq!(times, [1_000_000, 5_000_000, 6_000_000]);

    let truth = &topics["/Kp=2_Ki=0.5/trial1/truth"];
    assert_eq!(truth.schema_name, "hilbench.values.truth");
    let truth_msgs: Vec<&Value> = truth.messages.iter().map(|m| &m.3).collect();
    assert_eq!(
        truth_msgs,
        [
            &json!({"t_ns": 2_000_000, "angle_deg": 0.0, "rate_dps": null}),
            &json!({"t_ns": 3_000_000, "angle_deg": null, "rate_dps": null}),
            &json!({"t_ns": 4_000_000, "angle_deg": 1.0, "rate_dps": null}),
        ]
    );

    let events = &topics["/Kp=4/trial0/events"];
    assert_eq!(events.schema_name, EVENT_SCHEMA_NAME);
    assert_eq!(
        events.messages[0].3,
        json!({"t_ns": 7_000_000, "kind": "end", "detail": "trial \"done\""})
    );
    let result = &topics["/Kp=4/trial0/result"];
    assert_eq!(result.schema, json!({"type": "object"}));
    assert_eq!(result.schema_name, RESULT_SCHEMA_NAME);
    assert_eq!(result.messages[0].3, json!({"passed": true}));
    assert_eq!(
        topics[RUN_RESULT_TOPIC].messages[0].3,
        json!({"cases": 2}),
        "the run's result is on its own channel"
    );
    assert!(topics[RUN_RESULT_TOPIC].metadata.is_empty());

    // Header, attachment, metadata, compression.
    let first = ::mcap::read::LinearReader::new(&bytes)
        .expect("linear reader")
        .next()
        .expect("a first record")
        .expect("header reads");
    match first {
        Record::Header(h) => {
            assert_eq!(h.profile, "");
            assert_eq!(h.library, format!("hilbench {}", env!("CARGO_PKG_VERSION")));
        }
        other => panic!("first record is {other:?}"),
    }
    let summary = Summary::read(&bytes)
        .expect("summary reads")
        .expect("a summary section");
    let stats = summary.stats.as_ref().expect("statistics");
    assert_eq!(stats.message_count, 23);
    assert_eq!(stats.attachment_count, 1);
    assert_eq!(stats.metadata_count, 1);
    assert!(summary
        .chunk_indexes
        .iter()
        .all(|c| c.compression == "zstd"));
    assert_eq!(summary.attachment_indexes.len(), 1);
    let att =
        ::mcap::read::attachment(&bytes, &summary.attachment_indexes[0]).expect("attachment reads");
    assert_eq!(att.name, "step.toml");
    assert_eq!(att.media_type, "application/toml");
    assert_eq!(&att.data[..], SCENARIO.as_bytes());
    assert_eq!(summary.metadata_indexes.len(), 1);
    let meta =
        ::mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).expect("metadata reads");
    assert_eq!(meta.name, "hilbench");
    assert_eq!(
        meta.metadata,
        BTreeMap::from([
            ("seed".to_string(), "7".to_string()),
            ("version".to_string(), "0.1.0".to_string())
        ])
    );
    topics
}

#[test]
fn the_same_run_gives_the_same_bytes() {
    let once = |format| {
        let mut file = Cursor::new(Vec::new());
        let mut sink = new_sink_as(&mut file, format);
        record(&mut sink);
        sink.finish().expect("finish");
        drop(sink);
        file.into_inner()
    };
    for format in [RecordFormat::Protobuf, RecordFormat::Json] {
        assert_eq!(once(format), once(format), "{format:?}");
    }
    assert_ne!(once(RecordFormat::Protobuf), once(RecordFormat::Json));
}

#[test]
fn dropping_without_finish_leaves_a_readable_file() {
    let mut file = Cursor::new(Vec::new());
    {
        let mut sink = new_sink(&mut file);
        sink.begin_trial("a", 0).expect("begin");
        let f = CanFrame::standard(0x100, &[1]).expect("frame");
        sink.frame(ms(1), "PLANT", &f).expect("frame");
        // An early return or a panic: no finish.
    }
    let bytes = file.into_inner();
    assert!(bytes.ends_with(::mcap::MAGIC), "footer magic written");
    let topics = read_back(&bytes);
    assert_eq!(topics["/a/trial0/can"].messages.len(), 1);
    let summary = Summary::read(&bytes).expect("summary reads");
    assert!(summary.is_some());

    // A panic in the middle of a run.
    let mut file = Cursor::new(Vec::new());
    let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut sink = new_sink(&mut file);
        sink.begin_trial("a", 0).expect("begin");
        sink.event(ms(1), "fault", "about to panic").expect("event");
        panic!("controller crashed");
    }));
    assert!(caught.is_err());
    let topics = read_back(file.get_ref());
    assert_eq!(topics["/a/trial0/events"].messages.len(), 1);
}

#[test]
fn refused_calls_leave_the_file_valid() {
    let mut file = Cursor::new(Vec::new());
    {
        let mut sink = new_sink(&mut file);
        let f = CanFrame::standard(0x100, &[1]).expect("frame");
        let refused = |r: Result<(), RecordError>| matches!(r, Err(RecordError::Format(_)));
        assert!(
            refused(sink.frame(ms(0), "PLANT", &f)),
            "frame before a trial"
        );
        assert!(refused(sink.values(ms(0), "truth", &["a"], &[1.0])));
        assert!(refused(sink.event(ms(0), "end", "")));
        sink.begin_trial("a", 0).expect("begin");
        assert!(refused(sink.begin_trial("a", 0)), "the same trial twice");
        sink.values(ms(1), "truth", &["a", "b"], &[1.0, 2.0])
            .expect("values");
        assert!(
            refused(sink.values(ms(2), "truth", &["a"], &[1.0, 2.0])),
            "lengths"
        );
        assert!(
            refused(sink.values(ms(2), "truth", &["a", "c"], &[1.0, 2.0])),
            "names changed"
        );
        assert!(
            refused(sink.values(ms(2), "other", &["a", "a"], &[1.0, 2.0])),
            "duplicates"
        );
        assert!(
            refused(sink.values(ms(2), "other", &["t_ns"], &[1.0])),
            "reserved name"
        );
        assert!(
            refused(sink.values(ms(2), "can", &["x"], &[1.0])),
            "reserved channel"
        );
        assert!(
            refused(sink.values(ms(2), "a/b", &["x"], &[1.0])),
            "bad channel name"
        );
        assert!(refused(sink.trial_result(ms(3), "not json")));
        assert!(refused(sink.run_result("[1, 2]")), "not an object");
        sink.frame(ms(4), "PLANT", &f).expect("frame");
        sink.finish().expect("finish");
        sink.finish().expect("a second finish does nothing");
        assert!(refused(sink.frame(ms(5), "PLANT", &f)), "after finish");
        assert!(refused(sink.begin_trial("b", 0)), "after finish");
        assert!(refused(sink.run_result("{}")), "after finish");
    }
    let topics = read_back(file.get_ref());
    let counts: Vec<(&str, usize)> = topics
        .iter()
        .map(|(k, t)| (k.as_str(), t.messages.len()))
        .collect();
    assert_eq!(counts, [("/a/trial0/can", 1), ("/a/trial0/truth", 1)]);
}

#[test]
fn case_labels_are_sanitised_and_kept_apart() {
    assert_eq!(sanitize("Kp=2 Ki=0.5"), "Kp=2_Ki=0.5");
    assert_eq!(sanitize("a/b\\c:d\u{e9}-x.y_z"), "a_b_c_d_-x.y_z");
    assert_eq!(sanitize(""), "_");
    let mut file = Cursor::new(Vec::new());
    {
        let mut sink = new_sink(&mut file);
        let f = CanFrame::standard(0x1, &[]).expect("frame");
        for (case, trial) in [("a b", 0), ("a_b", 0), ("a/b", 0), ("a b", 1), ("", 0)] {
            sink.begin_trial(case, trial).expect("begin");
            sink.frame(ms(1), "PLANT", &f).expect("frame");
        }
        sink.finish().expect("finish");
    }
    let topics = read_back(file.get_ref());
    let names: Vec<(&str, &str)> = topics
        .iter()
        .map(|(k, t)| (k.as_str(), t.metadata["case"].as_str()))
        .collect();
    assert_eq!(
        names,
        [
            ("/_/trial0/can", ""),
            ("/a_b/trial0/can", "a b"),
            ("/a_b/trial1/can", "a b"),
            ("/a_b_2/trial0/can", "a_b"),
            ("/a_b_3/trial0/can", "a/b"),
        ]
    );
}

#[test]
fn into_inner_returns_a_finished_file() {
    let sink = McapSink::new(Cursor::new(Vec::new()), "s.toml", "", &[]).expect("start");
    let bytes = sink.into_inner().expect("finish").into_inner();
    assert!(bytes.starts_with(::mcap::MAGIC) && bytes.ends_with(::mcap::MAGIC));
    assert!(read_back(&bytes).is_empty());
    assert!(
        McapSink::new(
            Cursor::new(Vec::new()),
            "s.toml",
            "",
            &[("k", "1"), ("k", "2")]
        )
        .is_err(),
        "a metadata key twice"
    );
}
