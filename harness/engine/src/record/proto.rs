//! The protobuf form of the recording's per-trial messages: their descriptors (what an MCAP
//! `protobuf` schema holds: a serialized `google.protobuf.FileDescriptorSet`), the encoders the
//! writer uses and the decoders the readers use.
//!
//! The messages are proto3, encoded as protoc's generated code encodes them: fields in number
//! order, a field whose value is its default (0, `false`, empty, a `+0.0` double) left out, so a
//! message re-encoded by any protobuf library gives back the same bytes.
//!
//! ```proto
//! syntax = "proto3";
//! package hilbench;
//! message CanFrame {
//!   uint64 t_ns = 1;     // virtual time, ns
//!   uint32 id = 2;       // raw 11-bit (standard) or 29-bit (extended) identifier
//!   bool extended = 3;
//!   bool remote = 4;
//!   uint32 dlc = 5;
//!   bytes data = 6;      // empty for a remote frame
//!   string sender = 7;   // PLANT, HARNESS, DUT
//! }
//! message Event {
//!   uint64 t_ns = 1;
//!   string kind = 2;     // fault, end_stop, watchdog, end, …
//!   string detail = 3;
//! }
//! ```
//!
//! A values channel `{channel}` with value names `n1 … nk` is the message
//! `hilbench.values.{channel}` (in its own file `hilbench/values/{channel}.proto`) with
//! `uint64 t_ns = 1` and `double n1 = 2` … `double nk = k + 1`. Every field's `json_name` is the
//! name as given; the field name is that name with each character outside `[A-Za-z0-9_]`
//! replaced by `_` (a leading `_` added before a digit, `_2`, `_3`, … appended when two come
//! out the same), and so is the message name, so that any descriptor pool accepts them. Readers
//! take the names from `json_name`. A double carries NaN and ±infinity natively: a non-finite
//! value is written as it is.

use prost::encoding::WireType;
use prost::Message;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};

/// The package of the fixed messages.
pub const PACKAGE: &str = "hilbench";
/// The package of the values messages.
pub const VALUES_PACKAGE: &str = "hilbench.values";

fn field(name: &str, json_name: &str, number: i32, ty: Type) -> FieldDescriptorProto {
    FieldDescriptorProto {
        name: Some(name.to_string()),
        number: Some(number),
        label: Some(Label::Optional as i32),
        r#type: Some(ty as i32),
        json_name: Some(json_name.to_string()),
        ..Default::default()
    }
}

fn file_set(
    file: &str,
    package: &str,
    message: &str,
    fields: Vec<FieldDescriptorProto>,
) -> Vec<u8> {
    FileDescriptorSet {
        file: vec![FileDescriptorProto {
            name: Some(file.to_string()),
            package: Some(package.to_string()),
            message_type: vec![DescriptorProto {
                name: Some(message.to_string()),
                field: fields,
                ..Default::default()
            }],
            syntax: Some("proto3".to_string()),
            ..Default::default()
        }],
    }
    .encode_to_vec()
}

/// The serialized `FileDescriptorSet` of `hilbench.CanFrame`.
pub fn can_descriptor() -> Vec<u8> {
    let f = |name: &str, n, ty| field(name, name, n, ty);
    file_set(
        "hilbench/CanFrame.proto",
        PACKAGE,
        "CanFrame",
        vec![
            f("t_ns", 1, Type::Uint64),
            f("id", 2, Type::Uint32),
            f("extended", 3, Type::Bool),
            f("remote", 4, Type::Bool),
            f("dlc", 5, Type::Uint32),
            f("data", 6, Type::Bytes),
            f("sender", 7, Type::String),
        ],
    )
}

/// The serialized `FileDescriptorSet` of `hilbench.Event`.
pub fn event_descriptor() -> Vec<u8> {
    let f = |name: &str, n, ty| field(name, name, n, ty);
    file_set(
        "hilbench/Event.proto",
        PACKAGE,
        "Event",
        vec![
            f("t_ns", 1, Type::Uint64),
            f("kind", 2, Type::String),
            f("detail", 3, Type::String),
        ],
    )
}

/// `name` as a protobuf identifier: each character outside `[A-Za-z0-9_]` replaced by `_`, and
/// `_` put before a leading digit (or standing for an empty name).
pub fn identifier(name: &str) -> String {
    let mut out: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if out.is_empty() || out.starts_with(|c: char| c.is_ascii_digit()) {
        out.insert(0, '_');
    }
    out
}

/// The message name of values channel `channel` (its schema name: `hilbench.values.{it}`).
pub fn values_message_name(channel: &str) -> String {
    format!("{VALUES_PACKAGE}.{}", identifier(channel))
}

/// The serialized `FileDescriptorSet` of values channel `channel` with value names `names`
/// (which must differ from each other and from `t_ns`).
pub fn values_descriptor(channel: &str, names: &[&str]) -> Vec<u8> {
    let message = identifier(channel);
    let mut taken = vec!["t_ns".to_string()];
    let mut fields = vec![field("t_ns", "t_ns", 1, Type::Uint64)];
    for (k, name) in names.iter().enumerate() {
        let base = identifier(name);
        let mut ident = base.clone();
        let mut n = 2u32;
        while taken.contains(&ident) {
            ident = format!("{base}_{n}");
            n += 1;
        }
        let number = i32::try_from(k + 2).unwrap_or(i32::MAX);
        fields.push(field(&ident, name, number, Type::Double));
        taken.push(ident);
    }
    file_set(
        &format!("hilbench/values/{message}.proto"),
        VALUES_PACKAGE,
        &message,
        fields,
    )
}

/// The value names of a values schema (`schema_name`, e.g. `hilbench.values.truth`, and its
/// `FileDescriptorSet` bytes), in field-number order, `t_ns` (field 1) left out: each field's
/// `json_name` (its name where it has none). Every value field must be a double numbered from 2
/// on without gaps, as the writer makes them.
pub fn values_names(schema_name: &str, data: &[u8]) -> Result<Vec<String>, String> {
    let set = FileDescriptorSet::decode(data)
        .map_err(|e| format!("schema `{schema_name}` is not a FileDescriptorSet: {e}"))?;
    let message = set
        .file
        .iter()
        .flat_map(|f| {
            f.message_type.iter().map(move |m| {
                let full = match f.package() {
                    "" => m.name().to_string(),
                    p => format!("{p}.{}", m.name()),
                };
                (full, m)
            })
        })
        .find(|(full, _)| full == schema_name)
        .map(|(_, m)| m)
        .ok_or_else(|| {
            format!("schema `{schema_name}` does not describe a message of that name")
        })?;
    let mut fields: Vec<&FieldDescriptorProto> = message.field.iter().collect();
    fields.sort_by_key(|f| f.number());
    let mut names = Vec::with_capacity(fields.len());
    for (k, f) in fields.iter().enumerate() {
        let want = i32::try_from(k + 1).unwrap_or(i32::MAX);
        let ty = if k == 0 { Type::Uint64 } else { Type::Double };
        if f.number() != want || f.r#type() != ty {
            return Err(format!(
                "schema `{schema_name}`: field `{}` is number {} of type {:?}; a values message \
                 has t_ns = 1 (uint64), then doubles numbered 2, 3, …",
                f.name(),
                f.number(),
                f.r#type()
            ));
        }
        if k > 0 {
            let name = f.json_name.as_deref().unwrap_or(f.name());
            names.push(name.to_string());
        }
    }
    if fields.is_empty() {
        return Err(format!("schema `{schema_name}` has no t_ns field"));
    }
    Ok(names)
}

// ---- Encoding ----

// Varints and keys are prost's own (`prost::encoding`); only the message layouts are ours.
const VARINT: u8 = WireType::Varint as u8;
const FIXED64: u8 = WireType::SixtyFourBit as u8;
const LEN: u8 = WireType::LengthDelimited as u8;
const FIXED32: u8 = WireType::ThirtyTwoBit as u8;

#[inline]
fn put_key(buf: &mut Vec<u8>, number: u32, wire_type: WireType) {
    prost::encoding::encode_key(number, wire_type, buf);
}

#[inline]
fn put_bytes(buf: &mut Vec<u8>, number: u32, bytes: &[u8]) {
    if !bytes.is_empty() {
        put_key(buf, number, WireType::LengthDelimited);
        prost::encoding::encode_varint(bytes.len() as u64, buf);
        buf.extend_from_slice(bytes);
    }
}

#[inline]
fn put_uint(buf: &mut Vec<u8>, number: u32, v: u64) {
    if v != 0 {
        put_key(buf, number, WireType::Varint);
        prost::encoding::encode_varint(v, buf);
    }
}

/// A `hilbench.CanFrame`, appended to `buf`.
#[allow(clippy::too_many_arguments)]
pub fn encode_can(
    buf: &mut Vec<u8>,
    t_ns: u64,
    id: u32,
    extended: bool,
    remote: bool,
    dlc: u32,
    data: &[u8],
    sender: &str,
) {
    put_uint(buf, 1, t_ns);
    put_uint(buf, 2, u64::from(id));
    put_uint(buf, 3, u64::from(extended));
    put_uint(buf, 4, u64::from(remote));
    put_uint(buf, 5, u64::from(dlc));
    put_bytes(buf, 6, data);
    put_bytes(buf, 7, sender.as_bytes());
}

/// A `hilbench.Event`, appended to `buf`.
pub fn encode_event(buf: &mut Vec<u8>, t_ns: u64, kind: &str, detail: &str) {
    put_uint(buf, 1, t_ns);
    put_bytes(buf, 2, kind.as_bytes());
    put_bytes(buf, 3, detail.as_bytes());
}

/// The keys of a values message's doubles (fields 2, 3, …), encoded once per channel.
#[derive(Debug, Clone)]
pub struct ValuesKeys {
    /// The keys, back to back.
    bytes: Vec<u8>,
    /// Where each value's key ends in `bytes`.
    ends: Vec<usize>,
}

impl ValuesKeys {
    /// The keys of `n` doubles.
    pub fn new(n: usize) -> ValuesKeys {
        let mut bytes = Vec::with_capacity(n);
        let mut ends = Vec::with_capacity(n);
        for k in 0..n {
            let number = u32::try_from(k + 2).unwrap_or(u32::MAX >> 3);
            put_key(&mut bytes, number, WireType::SixtyFourBit);
            ends.push(bytes.len());
        }
        ValuesKeys { bytes, ends }
    }

    /// A values message (`t_ns`, then one double per key), appended to `buf`. `values` must
    /// have one value per key.
    #[inline]
    pub fn encode(&self, buf: &mut Vec<u8>, t_ns: u64, values: &[f64]) {
        put_uint(buf, 1, t_ns);
        let mut start = 0;
        for (&end, v) in self.ends.iter().zip(values) {
            let bits = v.to_bits();
            if bits != 0 {
                buf.extend_from_slice(&self.bytes[start..end]);
                buf.extend_from_slice(&bits.to_le_bytes());
            }
            start = end;
        }
    }
}

// ---- Decoding ----

/// A decoded `hilbench.CanFrame`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct CanFrameMessage {
    /// Virtual time, ns.
    #[prost(uint64, tag = "1")]
    pub t_ns: u64,
    /// The raw identifier.
    #[prost(uint32, tag = "2")]
    pub id: u32,
    /// An extended (29-bit) identifier.
    #[prost(bool, tag = "3")]
    pub extended: bool,
    /// A remote frame.
    #[prost(bool, tag = "4")]
    pub remote: bool,
    /// The data length code.
    #[prost(uint32, tag = "5")]
    pub dlc: u32,
    /// The data bytes.
    #[prost(bytes = "vec", tag = "6")]
    pub data: Vec<u8>,
    /// The sending node.
    #[prost(string, tag = "7")]
    pub sender: String,
}

/// A decoded `hilbench.Event`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct EventMessage {
    /// Virtual time, ns.
    #[prost(uint64, tag = "1")]
    pub t_ns: u64,
    /// What happened, machine-readable.
    #[prost(string, tag = "2")]
    pub kind: String,
    /// For people.
    #[prost(string, tag = "3")]
    pub detail: String,
}

fn get_varint(buf: &mut &[u8]) -> Result<u64, String> {
    prost::encoding::decode_varint(buf).map_err(|e| e.to_string())
}

fn take<'a>(buf: &mut &'a [u8], n: u64) -> Result<&'a [u8], String> {
    let n = usize::try_from(n).map_err(|_| "a field longer than memory")?;
    if n > buf.len() {
        return Err(format!("a field of {n} bytes but {} left", buf.len()));
    }
    let (head, rest) = buf.split_at(n);
    *buf = rest;
    Ok(head)
}

/// Decodes a values message with `n` values: its `t_ns` and the values (a value absent from
/// the message is its default, 0). Unknown fields are skipped.
pub fn decode_values(mut buf: &[u8], n: usize) -> Result<(u64, Vec<f64>), String> {
    let mut t_ns = 0;
    let mut values = vec![0.0; n];
    while !buf.is_empty() {
        let key = get_varint(&mut buf)?;
        let number = key >> 3;
        match (number, (key & 7) as u8) {
            (0, _) => return Err("field number 0".into()),
            (1, VARINT) => t_ns = get_varint(&mut buf)?,
            (1, wt) => return Err(format!("t_ns (field 1) has wire type {wt}, not varint")),
            (k, FIXED64) => {
                let bytes = take(&mut buf, 8)?;
                let mut b = [0u8; 8];
                b.copy_from_slice(bytes);
                // k >= 2 here; a field beyond the schema's is skipped.
                if let Some(slot) = usize::try_from(k - 2).ok().and_then(|i| values.get_mut(i)) {
                    *slot = f64::from_le_bytes(b);
                }
            }
            (_, VARINT) => {
                get_varint(&mut buf)?;
            }
            (_, LEN) => {
                let len = get_varint(&mut buf)?;
                take(&mut buf, len)?;
            }
            (_, FIXED32) => {
                take(&mut buf, 4)?;
            }
            (k, wt) => return Err(format!("field {k}: unsupported wire type {wt}")),
        }
    }
    Ok((t_ns, values))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_can_frame_encodes_as_protoc_would() {
        // t_ns 5 ms = 5_000_000 = 0x4C4B40 → varint C0 96 B1 02; id 0x123 → A3 02; dlc 2;
        // data [0x00, 0x02]; sender "DUT".
        let mut buf = Vec::new();
        encode_can(
            &mut buf,
            5_000_000,
            0x123,
            false,
            false,
            2,
            &[0x00, 0x02],
            "DUT",
        );
        assert_eq!(
            buf,
            [
                0x08, 0xC0, 0x96, 0xB1, 0x02, // 1: t_ns
                0x10, 0xA3, 0x02, // 2: id
                // 3, 4: false, left out
                0x28, 0x02, // 5: dlc
                0x32, 0x02, 0x00, 0x02, // 6: data
                0x3A, 0x03, b'D', b'U', b'T', // 7: sender
            ]
        );
        let back = CanFrameMessage::decode(&buf[..]).expect("decodes");
        assert_eq!(
            back,
            CanFrameMessage {
                t_ns: 5_000_000,
                id: 0x123,
                extended: false,
                remote: false,
                dlc: 2,
                data: vec![0, 2],
                sender: "DUT".into(),
            }
        );
        // An extended remote frame at t = 0: t_ns and data left out, both flags set.
        buf.clear();
        encode_can(&mut buf, 0, 0x1234_5678, true, true, 4, &[], "HARNESS");
        assert_eq!(
            buf,
            [
                0x10, 0xF8, 0xAC, 0xD1, 0x91, 0x01, // 2: id 0x12345678
                0x18, 0x01, 0x20, 0x01, // 3, 4: true
                0x28, 0x04, // 5: dlc
                0x3A, 0x07, b'H', b'A', b'R', b'N', b'E', b'S', b'S',
            ]
        );
    }

    #[test]
    fn values_encode_with_non_finite_values_as_they_are() {
        let keys = ValuesKeys::new(4);
        let mut buf = Vec::new();
        keys.encode(&mut buf, 1, &[1.0, 0.0, f64::NAN, -0.0]);
        let mut want = vec![0x08, 0x01, 0x11];
        want.extend_from_slice(&1.0f64.to_le_bytes());
        // 0.0 (field 3) left out; NaN (field 4) and -0.0 (field 5) written.
        want.push(0x21);
        want.extend_from_slice(&f64::NAN.to_bits().to_le_bytes());
        want.push(0x29);
        want.extend_from_slice(&(-0.0f64).to_bits().to_le_bytes());
        assert_eq!(buf, want);
        let (t, v) = decode_values(&buf, 4).expect("decodes");
        assert_eq!(t, 1);
        assert_eq!(v[0], 1.0);
        assert_eq!(v[1].to_bits(), 0);
        assert!(v[2].is_nan());
        assert_eq!(v[3].to_bits(), (-0.0f64).to_bits());
        // Field 16 and on have two-byte keys.
        let keys = ValuesKeys::new(15);
        buf.clear();
        let mut vals = [0.0; 15];
        vals[14] = f64::INFINITY;
        keys.encode(&mut buf, 0, &vals);
        let mut want = vec![0x81, 0x01];
        want.extend_from_slice(&f64::INFINITY.to_le_bytes());
        assert_eq!(buf, want, "field 16, fixed64: key (16 << 3) | 1 = 129");
        assert_eq!(
            decode_values(&buf, 15).expect("decodes").1[14],
            f64::INFINITY
        );
    }

    #[test]
    fn malformed_values_are_errors() {
        assert!(decode_values(&[0x08], 1).is_err(), "truncated varint");
        assert!(decode_values(&[0x11, 0, 0], 1).is_err(), "truncated double");
        assert!(
            decode_values(&[0x09, 0, 0, 0, 0, 0, 0, 0, 0], 1).is_err(),
            "t_ns fixed64"
        );
        assert!(decode_values(&[0x03], 1).is_err(), "group");
        let (_, v) = decode_values(&[0x18, 0x05, 0x22, 0x01, 0xff], 1).expect("unknown skipped");
        assert_eq!(v, [0.0]);
    }

    #[test]
    fn values_descriptors_name_their_fields() {
        let data = values_descriptor("truth", &["angle_deg", "rate dps", "rate_dps", "2x"]);
        let set = FileDescriptorSet::decode(&data[..]).expect("decodes");
        let file = &set.file[0];
        assert_eq!(file.package(), "hilbench.values");
        assert_eq!(file.syntax(), "proto3");
        let m = &file.message_type[0];
        assert_eq!(m.name(), "truth");
        let fields: Vec<(&str, &str, i32)> = m
            .field
            .iter()
            .map(|f| (f.name(), f.json_name(), f.number()))
            .collect();
        assert_eq!(
            fields,
            [
                ("t_ns", "t_ns", 1),
                ("angle_deg", "angle_deg", 2),
                ("rate_dps", "rate dps", 3),
                ("rate_dps_2", "rate_dps", 4),
                ("_2x", "2x", 5),
            ]
        );
        assert_eq!(
            values_names("hilbench.values.truth", &data).expect("names"),
            ["angle_deg", "rate dps", "rate_dps", "2x"]
        );
        assert!(values_names("hilbench.values.other", &data).is_err());
        assert!(values_names("hilbench.values.truth", b"\xff\xff").is_err());
        assert_eq!(values_message_name("a.b-c"), "hilbench.values.a_b_c");
        assert_eq!(identifier(""), "_");
    }
}
