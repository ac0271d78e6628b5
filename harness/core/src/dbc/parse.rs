//! From can-dbc's syntax tree to [`MessageDef`]s: id and DLC checks, signal layouts, the checks
//! for what the codec does not support, and `GenMsgCycleTime`.

use can_dbc::{
    AttributeValue, MessageId, MultiplexIndicator, NumericValue, SignalExtendedValueType, ValueType,
};

use super::error::DbcError;
use super::message::MessageDef;
use super::signal::{ByteOrder, SignalDef};
use crate::can::{ExtendedId, Id, StandardId};
use crate::time::SimTime;

/// The pseudo-message Vector tools use to hold signals not assigned to any message; skipped.
const INDEPENDENT_SIGNALS: &str = "VECTOR__INDEPENDENT_SIG_MSG";
const EXTENDED_FLAG: u64 = 1 << 31;

/// Parses the text with can-dbc and converts every message.
pub(super) fn parse(text: &str) -> Result<(Vec<MessageDef>, Vec<String>), DbcError> {
    let ast = can_dbc::Dbc::try_from(text).map_err(|e| DbcError::Parse(e.to_string()))?;
    let written = scan_message_ids(text);
    let mut unmatched = written.as_slice();
    let mut messages = Vec::with_capacity(ast.messages.len());
    for m in &ast.messages {
        // can-dbc keeps file order, so the next `BO_` line with this name is this message's.
        let mut as_written = None;
        if let Some(i) = unmatched.iter().position(|&(name, _)| name == m.name) {
            if let Some((&(_, id), tail)) = unmatched.get(i..).and_then(<[_]>::split_first) {
                as_written = Some(id);
                unmatched = tail;
            }
        }
        if m.name == INDEPENDENT_SIGNALS {
            continue;
        }
        messages.push(convert_message(&ast, m, as_written)?);
    }
    let nodes = ast.nodes.iter().map(|n| n.0.clone()).collect();
    Ok((messages, nodes))
}

/// The name and id of each `BO_ <id> <name>:` line as written, in file order.
///
/// can-dbc truncates a standard id to 16 bits and drops bits 29-30 of an extended one, so a bad
/// id could otherwise turn silently into a different, valid one.
fn scan_message_ids(text: &str) -> Vec<(&str, u64)> {
    let mut ids = Vec::new();
    for line in text.lines() {
        let mut tokens = line.split_whitespace();
        if tokens.next() != Some("BO_") {
            continue;
        }
        let (Some(id), Some(name)) = (tokens.next(), tokens.next()) else {
            continue;
        };
        let name = name.split(':').next().unwrap_or(name);
        if let Ok(id) = id.parse::<u64>() {
            ids.push((name, id));
        }
    }
    ids
}

fn convert_id(name: &str, parsed: MessageId, as_written: Option<u64>) -> Result<Id, DbcError> {
    let raw = as_written.unwrap_or_else(|| u64::from(parsed.raw()));
    let bad = |why: String| DbcError::InvalidMessage {
        message: name.to_string(),
        why,
    };
    if raw & EXTENDED_FLAG != 0 {
        let ext = raw & !EXTENDED_FLAG;
        u32::try_from(ext)
            .ok()
            .and_then(ExtendedId::new)
            .map(Id::Extended)
            .ok_or_else(|| {
                bad(format!(
                    "id {raw} marks an extended id but {ext:#x} exceeds 29 bits"
                ))
            })
    } else {
        u16::try_from(raw)
            .ok()
            .and_then(StandardId::new)
            .map(Id::Standard)
            .ok_or_else(|| {
                bad(format!(
                    "id {raw} ({raw:#x}) exceeds 11 bits and does not set bit 31 (extended)"
                ))
            })
    }
}

fn numeric(v: NumericValue) -> f64 {
    match v {
        NumericValue::Uint(u) => u as f64,
        NumericValue::Int(i) => i as f64,
        NumericValue::Double(d) => d,
    }
}

fn convert_message(
    ast: &can_dbc::Dbc,
    m: &can_dbc::Message,
    as_written: Option<u64>,
) -> Result<MessageDef, DbcError> {
    let id = convert_id(&m.name, m.id, as_written)?;
    let dlc = u8::try_from(m.size)
        .ok()
        .filter(|&d| d <= 8)
        .ok_or_else(|| DbcError::InvalidMessage {
            message: m.name.clone(),
            why: format!("DLC {} is over 8 (CAN FD is not supported)", m.size),
        })?;
    let mut signals = Vec::with_capacity(m.signals.len());
    for s in &m.signals {
        signals.push(convert_signal(ast, m, s)?);
    }
    let cycle_time = cycle_time(ast, m)?;
    let sender = m.transmitter.clone().unwrap_or_default();
    Ok(MessageDef::new(m.name.clone(), id, dlc, sender, signals)?.with_cycle_time(cycle_time))
}

fn convert_signal(
    ast: &can_dbc::Dbc,
    m: &can_dbc::Message,
    s: &can_dbc::Signal,
) -> Result<SignalDef, DbcError> {
    let unsupported = |why: String| DbcError::Unsupported {
        message: m.name.clone(),
        signal: s.name.clone(),
        why,
    };
    if s.multiplexer_indicator != MultiplexIndicator::Plain {
        return Err(unsupported(format!(
            "multiplexed messages are not supported ({:?})",
            s.multiplexer_indicator
        )));
    }
    match ast.extended_value_type_for_signal(m.id, &s.name) {
        None | Some(SignalExtendedValueType::SignedOrUnsignedInteger) => {}
        Some(float) => {
            return Err(unsupported(format!(
                "float signals (SIG_VALTYPE_ {float:?}) are not supported"
            )))
        }
    }
    let start_bit = u16::try_from(s.start_bit)
        .map_err(|_| unsupported(format!("start bit {} is outside 8 bytes", s.start_bit)))?;
    let size = u8::try_from(s.size)
        .map_err(|_| unsupported(format!("{} bits wide; at most 64 are supported", s.size)))?;
    let byte_order = match s.byte_order {
        can_dbc::ByteOrder::LittleEndian => ByteOrder::LittleEndian,
        can_dbc::ByteOrder::BigEndian => ByteOrder::BigEndian,
    };
    let signed = s.value_type == ValueType::Signed;
    let signal = SignalDef::new(s.name.clone(), start_bit, size, byte_order, signed)
        .and_then(|sig| sig.with_scaling(s.factor, s.offset))
        .map_err(|e| unsupported(e.to_string()))?;
    let names = ast
        .value_descriptions_for_signal(m.id, &s.name)
        .map(|d| d.iter().map(|v| (v.id, v.description.clone())).collect())
        .unwrap_or_default();
    Ok(signal
        .with_range(numeric(s.min), numeric(s.max))
        .with_unit(s.unit.clone())
        .with_receivers(s.receivers.clone())
        .with_value_names(names))
}

/// `GenMsgCycleTime` in ms, as cantools reads it: the message's value, else the attribute's
/// default; 0 means none.
fn cycle_time(ast: &can_dbc::Dbc, m: &can_dbc::Message) -> Result<Option<SimTime>, DbcError> {
    let Some(value) = ast.resolved_message_attribute(m.id, "GenMsgCycleTime") else {
        return Ok(None);
    };
    let bad = |v: &dyn std::fmt::Debug| DbcError::InvalidMessage {
        message: m.name.clone(),
        why: format!("GenMsgCycleTime {v:?} is not a non-negative number of milliseconds"),
    };
    let t = match value {
        AttributeValue::Uint(ms) => ms
            .checked_mul(1_000_000)
            .map(SimTime::from_nanos)
            .ok_or_else(|| bad(ms))?,
        AttributeValue::Int(ms) => u64::try_from(*ms)
            .ok()
            .and_then(|ms| ms.checked_mul(1_000_000))
            .map(SimTime::from_nanos)
            .ok_or_else(|| bad(ms))?,
        AttributeValue::Double(ms) => SimTime::from_secs_f64(ms / 1000.0).ok_or_else(|| bad(ms))?,
        AttributeValue::String(s) => return Err(bad(s)),
    };
    Ok((t != SimTime::ZERO).then_some(t))
}
