//! The codec's errors: one enum per concern (loading a DBC, laying out a signal, encoding,
//! decoding).
//!
//! Message ids in errors are `u32`s in the DBC convention: the 11- or 29-bit id, with bit 31 set
//! for an extended id, so a standard and an extended id with the same number stay distinct.

use super::signal::ByteOrder;

/// Loading a DBC failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DbcError {
    /// The text is not valid DBC (the message carries can-dbc's line and column when it has
    /// them).
    #[error("DBC parse error: {0}")]
    Parse(String),
    /// A signal uses something this codec does not support (multiplexing, float values, more
    /// than 64 bits, bits past the message's DLC, overlapping another signal …). Rejected rather
    /// than decoded wrong.
    #[error("message {message}, signal {signal}: unsupported: {why}")]
    Unsupported {
        /// Message name.
        message: String,
        /// Signal name.
        signal: String,
        /// What is wrong.
        why: String,
    },
    /// A message cannot be used as defined (bad id, DLC over 8, bad cycle time, duplicate name or
    /// id …).
    #[error("message {message}: {why}")]
    InvalidMessage {
        /// Message name.
        message: String,
        /// What is wrong.
        why: String,
    },
}

/// A signal's bit layout or scaling is impossible.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LayoutError {
    /// Zero-width signal.
    #[error("signal has 0 bits")]
    ZeroSize,
    /// Wider than the 64 bits the codec handles (and a classic CAN frame has).
    #[error("signal is {size} bits wide; at most 64 are supported")]
    TooWide {
        /// The width.
        size: u8,
    },
    /// The bits run outside the 8 data bytes.
    #[error("{size} bits from start bit {start_bit} ({byte_order:?}) do not fit in 8 bytes")]
    OutsideFrame {
        /// DBC start bit.
        start_bit: u16,
        /// Width in bits.
        size: u8,
        /// Byte order.
        byte_order: ByteOrder,
    },
    /// Factor zero or not finite (encoding divides by it).
    #[error("factor {factor} must be finite and non-zero")]
    BadFactor {
        /// The factor.
        factor: f64,
    },
    /// Offset not finite.
    #[error("offset {offset} must be finite")]
    BadOffset {
        /// The offset.
        offset: f64,
    },
}

/// Encoding physical values into a frame failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EncodeError {
    /// NaN or infinite value.
    #[error("signal {signal}: value is not finite")]
    NotFinite {
        /// Signal name.
        signal: String,
    },
    /// The value is outside the DBC range or what the bit width can hold.
    #[error("signal {signal}: value {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// Signal name.
        signal: String,
        /// The value given.
        value: f64,
        /// Smallest accepted value.
        min: f64,
        /// Largest accepted value.
        max: f64,
    },
    /// `values` does not have one entry per signal.
    #[error("message {message}: {got} values given for {expected} signals")]
    WrongValueCount {
        /// Message name.
        message: String,
        /// Number of signals.
        expected: usize,
        /// Number of values given.
        got: usize,
    },
    /// The message's DLC cannot make a classic CAN frame (only if the `dlc` field was changed).
    #[error("message {message}: DLC {dlc} is over 8")]
    BadDlc {
        /// Message name.
        message: String,
        /// The DLC.
        dlc: u8,
    },
}

/// Decoding a frame failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DecodeError {
    /// The frame is not this message (ids in the DBC convention, bit 31 = extended).
    #[error("frame id {got:#x} is not message id {expected:#x}")]
    WrongId {
        /// The message's id.
        expected: u32,
        /// The frame's id.
        got: u32,
    },
    /// The frame's length is not the message's DLC.
    #[error("message {message}: frame has {got} bytes, DLC is {expected}")]
    WrongDlc {
        /// Message name.
        message: String,
        /// The message's DLC.
        expected: u8,
        /// The frame's length.
        got: u8,
    },
    /// A remote frame carries no data.
    #[error("message {message}: remote frame has no data to decode")]
    RemoteFrame {
        /// Message name.
        message: String,
    },
    /// `out` does not have one slot per signal.
    #[error("message {message}: output has {got} slots for {expected} signals")]
    WrongOutputLen {
        /// Message name.
        message: String,
        /// Number of signals.
        expected: usize,
        /// Slots given.
        got: usize,
    },
}
