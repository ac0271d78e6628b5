//! The recording's formats and the JSON schemas of its messages.

use super::{CAN_SCHEMA_NAME, EVENT_SCHEMA_NAME, JSON, PROTOBUF};
use serde_json::{json, Value};

/// How the per-trial `can`, values and `events` messages are encoded (results are JSON either
/// way); see the [module documentation](self).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RecordFormat {
    /// Protobuf messages, each channel's schema a `FileDescriptorSet` (the default, and the
    /// faster to write).
    #[default]
    Protobuf,
    /// JSON messages with `jsonschema` schemas (the format before protobuf; still read).
    Json,
}

impl RecordFormat {
    /// The name `--record-format` takes: `protobuf` or `json`.
    pub fn name(self) -> &'static str {
        match self {
            RecordFormat::Protobuf => "protobuf",
            RecordFormat::Json => "json",
        }
    }

    /// The channels' `message_encoding`.
    pub(super) fn message_encoding(self) -> &'static str {
        match self {
            RecordFormat::Protobuf => PROTOBUF,
            RecordFormat::Json => JSON,
        }
    }
}

/// The JSON schema of a `can` message.
pub fn can_schema() -> Value {
    json!({
        "title": CAN_SCHEMA_NAME,
        "description": "A CAN frame that completed on the simulated bus",
        "type": "object",
        "properties": {
            "t_ns": {"type": "integer", "minimum": 0, "description": "virtual time, ns"},
            "id": {"type": "integer", "minimum": 0, "maximum": 0x1FFF_FFFF,
                   "description": "raw 11-bit (standard) or 29-bit (extended) identifier"},
            "extended": {"type": "boolean"},
            "remote": {"type": "boolean"},
            "dlc": {"type": "integer", "minimum": 0, "maximum": 8},
            "data": {"type": "array", "maxItems": 8,
                     "items": {"type": "integer", "minimum": 0, "maximum": 255}},
            "sender": {"type": "string", "description": "sending node (PLANT, HARNESS, DUT)"}
        },
        "required": ["t_ns", "id", "extended", "remote", "dlc", "data", "sender"],
        "additionalProperties": false
    })
}

/// The JSON schema of an `events` message.
pub fn event_schema() -> Value {
    json!({
        "title": EVENT_SCHEMA_NAME,
        "type": "object",
        "properties": {
            "t_ns": {"type": "integer", "minimum": 0, "description": "virtual time, ns"},
            "kind": {"type": "string", "description": "machine-readable: fault, end_stop, watchdog, end, …"},
            "detail": {"type": "string"}
        },
        "required": ["t_ns", "kind", "detail"],
        "additionalProperties": false
    })
}

/// The JSON schema of a result message: any object.
pub fn result_schema() -> Value {
    json!({"type": "object"})
}

/// The JSON schema of values channel `channel` with value names `names`.
pub fn values_schema(channel: &str, names: &[&str]) -> Value {
    let mut properties = serde_json::Map::new();
    properties.insert(
        "t_ns".into(),
        json!({"type": "integer", "minimum": 0, "description": "virtual time, ns"}),
    );
    for name in names {
        properties.insert(
            (*name).to_string(),
            json!({"type": ["number", "null"], "description": "null when not finite"}),
        );
    }
    let required: Vec<&str> = std::iter::once("t_ns")
        .chain(names.iter().copied())
        .collect();
    json!({
        "title": format!("hilbench.values.{channel}"),
        "type": "object",
        "properties": properties,
        "required": required,
        "additionalProperties": false
    })
}

/// `label` with every character outside `[A-Za-z0-9_.=-]` replaced by `_`; `_` if empty.
pub fn sanitize(label: &str) -> String {
    if label.is_empty() {
        return "_".to_string();
    }
    label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '=' | '-') {
                c
            } else {
                '_'
            }
        })
        .collect()
}
