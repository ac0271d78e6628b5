//! The run-time DBC codec: physical signal values <-> classic CAN frames.
//!
//! [`Dbc::parse`] reads DBC text with the `can-dbc` crate and turns each message into a
//! [`MessageDef`] whose [`SignalDef`]s carry a precomputed bit layout; [`MessageDef::encode`] and
//! [`MessageDef::decode`] then pack and unpack all signals of a frame with shifts and masks on
//! one `u64`, without allocating. The packing is checked byte for byte against cantools
//! (`tests/dbc_cantools.rs`).
//!
//! # Bit numbering
//!
//! A DBC numbers the 64 bits of the 8 data bytes as `byte * 8 + bit_in_byte`, where bit 0 is a
//! byte's least significant bit:
//!
//! ```text
//!   bit_in_byte:  7  6  5  4  3  2  1  0
//!   byte 0:       7  6  5  4  3  2  1  0
//!   byte 1:      15 14 13 12 11 10  9  8
//!   byte 2:      23 22 21 20 19 18 17 16
//!   …
//!   byte 7:      63 62 61 60 59 58 57 56
//! ```
//!
//! * **Intel** (`@1`): `start_bit` is the signal's least significant bit; more significant bits
//!   follow at increasing numbers (right to left within a row above, then to the next row's
//!   right end). An 8-bit signal at start bit 4 has its low nibble in bits 4-7 of byte 0 and its
//!   high nibble in bits 0-3 of byte 1.
//! * **Motorola** (`@0`): `start_bit` is the signal's *most* significant bit; less significant
//!   bits follow at decreasing numbers within the byte (left to right in a row), and after bit 0
//!   of a byte continue at bit 7 of the *next* byte (the next row's left end): the "sawtooth". An
//!   8-bit signal at start bit 3 has its high nibble in bits 3-0 of byte 0 and its low nibble in
//!   bits 7-4 of byte 1.
//!
//! This is the convention of Vector's tools and of cantools. How each becomes one shift and mask
//! is in the [`signal`] module docs.
//!
//! # Scaling and ranges
//!
//! physical = raw * factor + offset, with raw sign-extended when the signal is signed (`-`).
//! Encoding computes raw = round((value - offset) / factor) (ties to even, as cantools) and
//! rejects a value outside the DBC `[min|max]` when min < max, or a raw value the bit width cannot
//! hold.
//!
//! # Not supported (rejected by [`Dbc::parse`] with [`DbcError::Unsupported`])
//!
//! Multiplexed signals, float signals (`SIG_VALTYPE_`), signals wider than 64 bits or outside
//! the message's DLC, overlapping signals, and DLCs over 8 (CAN FD).
//!
//! ```
//! use hilbench_core::dbc::Dbc;
//! let dbc = Dbc::parse(r#"
//! VERSION ""
//! BU_: ECU
//! BO_ 256 Status: 2 ECU
//!  SG_ Speed : 0|12@1+ (0.5,0) [0|2000] "km/h" Vector__XXX
//! "#).unwrap();
//! let msg = dbc.message("Status").unwrap();
//! let frame = msg.encode(&[100.0]).unwrap(); // raw 200 = 0x0C8
//! assert_eq!(frame.bytes(), &[0xC8, 0x00]);
//! let mut out = [0.0];
//! msg.decode(&frame, &mut out).unwrap();
//! assert_eq!(out, [100.0]);
//! ```

mod error;
mod message;
mod parse;
pub mod signal;

#[cfg(test)]
mod proptests;
#[cfg(test)]
mod tests;

pub use error::{DbcError, DecodeError, EncodeError, LayoutError};
pub use message::{dbc_raw_id, MessageDef};
pub use signal::{ByteOrder, SignalDef};

use crate::can::Id;

/// A loaded DBC: its messages (with their codecs) and nodes.
#[derive(Clone, Debug, PartialEq)]
pub struct Dbc {
    messages: Vec<MessageDef>,
    nodes: Vec<String>,
    /// `(dbc_raw_id, index into messages)`, sorted by id, for [`Dbc::message_index_by_id`].
    by_id: Vec<(u32, usize)>,
}

impl Dbc {
    /// Parses DBC text.
    ///
    /// Fails with [`DbcError::Parse`] on malformed text, [`DbcError::Unsupported`] on a signal
    /// the codec cannot handle, and [`DbcError::InvalidMessage`] on a bad id, a DLC over 8, a bad
    /// `GenMsgCycleTime`, or a message name or id used twice.
    pub fn parse(text: &str) -> Result<Dbc, DbcError> {
        let (messages, nodes) = parse::parse(text)?;
        Dbc::from_messages(messages, nodes)
    }

    /// A DBC from messages built in code. Fails if two messages share a name or an id.
    pub fn from_messages(messages: Vec<MessageDef>, nodes: Vec<String>) -> Result<Dbc, DbcError> {
        let mut by_id: Vec<(u32, usize)> = messages
            .iter()
            .enumerate()
            .map(|(i, m)| (m.dbc_raw_id(), i))
            .collect();
        by_id.sort_unstable();
        for pair in by_id.windows(2) {
            if let [(a, first), (b, second)] = *pair {
                if a == b {
                    return Err(duplicate(&messages, first, second, format!("id {a:#x}")));
                }
            }
        }
        for (i, m) in messages.iter().enumerate() {
            if let Some(j) = messages[..i].iter().position(|e| e.name == m.name) {
                return Err(duplicate(&messages, j, i, "name".to_string()));
            }
        }
        Ok(Dbc {
            messages,
            nodes,
            by_id,
        })
    }

    /// All messages, in DBC order.
    pub fn messages(&self) -> &[MessageDef] {
        &self.messages
    }

    /// The most signals any one message has: the size of a scratch buffer that decodes or
    /// encodes every message of this DBC.
    pub fn widest_message(&self) -> usize {
        self.messages
            .iter()
            .map(|m| m.signals.len())
            .max()
            .unwrap_or(0)
    }

    /// The message called `name`.
    pub fn message(&self, name: &str) -> Option<&MessageDef> {
        self.messages.iter().find(|m| m.name == name)
    }

    /// Index into [`Dbc::messages`] of the message with this id (standard and extended ids are
    /// distinct). A binary search; meant for every received frame.
    #[inline]
    pub fn message_index_by_id(&self, id: Id) -> Option<usize> {
        let key = dbc_raw_id(id);
        self.by_id
            .binary_search_by_key(&key, |&(k, _)| k)
            .ok()
            .and_then(|pos| self.by_id.get(pos))
            .map(|&(_, i)| i)
    }

    /// The message with this id.
    #[inline]
    pub fn message_by_id(&self, id: Id) -> Option<&MessageDef> {
        self.message_index_by_id(id)
            .and_then(|i| self.messages.get(i))
    }

    /// The nodes of the `BU_` line.
    pub fn nodes(&self) -> &[String] {
        &self.nodes
    }
}

#[cold]
fn duplicate(messages: &[MessageDef], first: usize, second: usize, what: String) -> DbcError {
    let name = |i: usize| messages.get(i).map_or("", |m| m.name.as_str()).to_string();
    DbcError::InvalidMessage {
        message: name(second),
        why: format!("{what} already used by message {}", name(first)),
    }
}
