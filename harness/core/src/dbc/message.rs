//! One message: its id, DLC and signals, and the frame-level encode/decode.
//!
//! Encoding ORs each signal's positioned raw bits into one of two words — the little-endian
//! reading of the data for Intel signals, the big-endian reading for Motorola ones — and combines
//! them with a single byte swap at the end. Decoding reads the data once as both words. Signals are
//! checked not to overlap when the message is built, so OR-ing is exact and bits no signal owns
//! stay zero.

use super::error::{DbcError, DecodeError, EncodeError};
use super::signal::SignalDef;
use crate::can::{CanFrame, Frame, Id};
use crate::time::SimTime;

/// The DBC convention for an id as one number: the raw id, with bit 31 set if it is extended.
pub fn dbc_raw_id(id: Id) -> u32 {
    match id {
        Id::Standard(s) => u32::from(s.as_raw()),
        Id::Extended(e) => e.as_raw() | (1 << 31),
    }
}

/// A message (`BO_`) and its signals.
///
/// Built by [`Dbc::parse`](super::Dbc::parse) or [`MessageDef::new`], which check that every
/// signal fits within the DLC and that no two signals share a bit. Treat the fields as read-only
/// (see [`SignalDef`]).
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct MessageDef {
    /// Message name, unique within the DBC.
    pub name: String,
    /// CAN id; extended ids are those the DBC marks with bit 31.
    pub id: Id,
    /// Data length in bytes, 0..=8.
    pub dlc: u8,
    /// Transmitting node; empty when the DBC says `Vector__XXX`.
    pub sender: String,
    /// `GenMsgCycleTime` (ms in the DBC; the message's `BA_` value, else the `BA_DEF_DEF_`
    /// default), `None` when absent or 0 (event-driven).
    pub cycle_time: Option<SimTime>,
    /// The signals, in DBC order; encode and decode take and give values in this order.
    pub signals: Vec<SignalDef>,
}

impl MessageDef {
    /// A message with no cycle time. Fails if `dlc > 8`, a signal runs past `dlc` bytes, two
    /// signals share a bit, or two signals have the same name.
    pub fn new(
        name: impl Into<String>,
        id: impl Into<Id>,
        dlc: u8,
        sender: impl Into<String>,
        signals: Vec<SignalDef>,
    ) -> Result<Self, DbcError> {
        let name = name.into();
        if dlc > 8 {
            return Err(DbcError::InvalidMessage {
                message: name,
                why: format!("DLC {dlc} is over 8 (CAN FD is not supported)"),
            });
        }
        let unsupported = |signal: &SignalDef, why: String| DbcError::Unsupported {
            message: name.clone(),
            signal: signal.name.clone(),
            why,
        };
        for (i, s) in signals.iter().enumerate() {
            if s.bytes_needed() > dlc {
                return Err(unsupported(
                    s,
                    format!(
                        "runs past the message's DLC {dlc}: needs {} bytes",
                        s.bytes_needed()
                    ),
                ));
            }
            for earlier in &signals[..i] {
                if earlier.name == s.name {
                    return Err(DbcError::InvalidMessage {
                        message: name.clone(),
                        why: format!("signal {} is defined twice", s.name),
                    });
                }
                if earlier.occupied_bits() & s.occupied_bits() != 0 {
                    return Err(unsupported(s, format!("overlaps signal {}", earlier.name)));
                }
            }
        }
        Ok(MessageDef {
            name,
            id: id.into(),
            dlc,
            sender: sender.into(),
            cycle_time: None,
            signals,
        })
    }

    /// Sets the cycle time.
    pub fn with_cycle_time(mut self, cycle_time: Option<SimTime>) -> Self {
        self.cycle_time = cycle_time;
        self
    }

    /// The id in the DBC convention (bit 31 set for extended ids).
    pub fn dbc_raw_id(&self) -> u32 {
        dbc_raw_id(self.id)
    }

    /// Index of the signal called `name` in [`MessageDef::signals`].
    pub fn signal_index(&self, name: &str) -> Option<usize> {
        self.signals.iter().position(|s| s.name == name)
    }

    /// Encodes physical values, `values[i]` for `signals[i]`, into a data frame of `dlc` bytes.
    /// Bits no signal owns are 0. Does not allocate unless it fails.
    pub fn encode(&self, values: &[f64]) -> Result<CanFrame, EncodeError> {
        if values.len() != self.signals.len() {
            return Err(EncodeError::WrongValueCount {
                message: self.name.clone(),
                expected: self.signals.len(),
                got: values.len(),
            });
        }
        let mut le = 0u64;
        let mut be = 0u64;
        for (signal, &value) in self.signals.iter().zip(values) {
            let (big_endian, bits) = signal.place(signal.encode_raw(value)?);
            if big_endian {
                be |= bits;
            } else {
                le |= bits;
            }
        }
        // The big-endian word's bytes, read little-endian, are its byte swap.
        let data = (le | be.swap_bytes()).to_le_bytes();
        CanFrame::from_parts(self.id, data, self.dlc).ok_or_else(|| EncodeError::BadDlc {
            message: self.name.clone(),
            dlc: self.dlc,
        })
    }

    /// Decodes a frame of this message into physical values, `out[i]` for `signals[i]`.
    ///
    /// Checks the id (standard/extended included), that it is a data frame, and that its length
    /// equals the DLC. Does not allocate unless it fails.
    pub fn decode(&self, frame: &CanFrame, out: &mut [f64]) -> Result<(), DecodeError> {
        let id = frame.id();
        if id != self.id {
            return Err(DecodeError::WrongId {
                expected: self.dbc_raw_id(),
                got: dbc_raw_id(id),
            });
        }
        if frame.is_remote_frame() {
            return Err(DecodeError::RemoteFrame {
                message: self.name.clone(),
            });
        }
        if frame.dlc() != usize::from(self.dlc) {
            return Err(DecodeError::WrongDlc {
                message: self.name.clone(),
                expected: self.dlc,
                got: u8::try_from(frame.dlc()).unwrap_or(u8::MAX),
            });
        }
        if out.len() != self.signals.len() {
            return Err(DecodeError::WrongOutputLen {
                message: self.name.clone(),
                expected: self.signals.len(),
                got: out.len(),
            });
        }
        // Bytes past the DLC are zero in a CanFrame, and no signal reaches them anyway.
        let le = u64::from_le_bytes(*frame.raw_data());
        let be = le.swap_bytes();
        for (signal, slot) in self.signals.iter().zip(out.iter_mut()) {
            *slot = signal.decode_raw(signal.extract_words(le, be));
        }
        Ok(())
    }
}
