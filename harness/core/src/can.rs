//! CAN frames and identifiers.
//!
//! The identifier types are `embedded-can`'s, re-exported, so adapters and firmware code share
//! them. [`CanFrame`] is a classic CAN data or remote frame (0-8 bytes) implementing
//! [`embedded_can::Frame`]; [`TimedFrame`] adds the virtual time it went on (or came off) the wire.

pub use embedded_can::{ExtendedId, Frame, Id, StandardId};

use crate::time::SimTime;

/// A classic CAN frame: standard or extended id, 0-8 data bytes, data or remote.
#[derive(Copy, Clone, PartialEq, Eq, Debug)]
pub struct CanFrame {
    id: Id,
    len: u8,
    remote: bool,
    data: [u8; 8],
}

impl CanFrame {
    /// A data frame; `None` if `data` is longer than 8 bytes.
    pub fn new(id: impl Into<Id>, data: &[u8]) -> Option<Self> {
        if data.len() > 8 {
            return None;
        }
        let mut buf = [0u8; 8];
        buf[..data.len()].copy_from_slice(data);
        Some(CanFrame {
            id: id.into(),
            len: data.len() as u8,
            remote: false,
            data: buf,
        })
    }

    /// A data frame from a full 8-byte buffer of which the first `len` bytes are used; `None` if
    /// `len > 8`. Avoids a copy on the codec's hot path.
    pub fn from_parts(id: Id, data: [u8; 8], len: u8) -> Option<Self> {
        (len <= 8).then_some(CanFrame {
            id,
            len,
            remote: false,
            data,
        })
    }

    /// A standard-id data frame; `None` if `raw` exceeds 11 bits or `data` 8 bytes.
    pub fn standard(raw: u16, data: &[u8]) -> Option<Self> {
        Self::new(StandardId::new(raw)?, data)
    }

    /// The identifier as a number (11 or 29 significant bits).
    pub fn raw_id(&self) -> u32 {
        match self.id {
            Id::Standard(id) => u32::from(id.as_raw()),
            Id::Extended(id) => id.as_raw(),
        }
    }

    /// The data bytes in use.
    pub fn bytes(&self) -> &[u8] {
        &self.data[..usize::from(self.len)]
    }

    /// The full 8-byte buffer, zero past [`Frame::dlc`].
    pub fn raw_data(&self) -> &[u8; 8] {
        &self.data
    }
}

impl Frame for CanFrame {
    fn new(id: impl Into<Id>, data: &[u8]) -> Option<Self> {
        CanFrame::new(id, data)
    }

    fn new_remote(id: impl Into<Id>, dlc: usize) -> Option<Self> {
        (dlc <= 8).then(|| CanFrame {
            id: id.into(),
            len: dlc as u8,
            remote: true,
            data: [0; 8],
        })
    }

    fn is_extended(&self) -> bool {
        matches!(self.id, Id::Extended(_))
    }

    fn is_remote_frame(&self) -> bool {
        self.remote
    }

    fn id(&self) -> Id {
        self.id
    }

    fn dlc(&self) -> usize {
        usize::from(self.len)
    }

    fn data(&self) -> &[u8] {
        if self.remote {
            &[]
        } else {
            self.bytes()
        }
    }
}

/// A frame and the virtual time it completed on the wire (for received frames) or was queued
/// (for frames waiting to be sent).
#[derive(Copy, Clone, PartialEq, Eq, Debug)]
pub struct TimedFrame {
    /// When the frame completed on the wire, or was queued.
    pub t: SimTime,
    /// The frame.
    pub frame: CanFrame,
}

/// The identifier numbered `raw`: an 11-bit standard id, or a 29-bit extended one when
/// `extended`. The one place a raw number and an extended flag become an [`Id`]; the error says
/// which limit `raw` exceeds.
pub fn id_from_raw(raw: u32, extended: bool) -> Result<Id, IdOutOfRange> {
    let id = if extended {
        ExtendedId::new(raw).map(Id::Extended)
    } else {
        u16::try_from(raw)
            .ok()
            .and_then(StandardId::new)
            .map(Id::Standard)
    };
    id.ok_or(IdOutOfRange { raw, extended })
}

/// A raw identifier beyond 11 bits (standard) or 29 bits (extended).
#[derive(Copy, Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{} id {raw:#x} exceeds {} bits", if *.extended { "extended" } else { "standard" }, if *.extended { 29 } else { 11 })]
pub struct IdOutOfRange {
    /// The number given.
    pub raw: u32,
    /// Whether it was to be an extended id.
    pub extended: bool,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_frame_round_trip() {
        let f = CanFrame::standard(0x123, &[0xde, 0xad]).expect("valid frame");
        assert_eq!(f.raw_id(), 0x123);
        assert_eq!(f.dlc(), 2);
        assert_eq!(Frame::data(&f), &[0xde, 0xad]);
        assert!(!f.is_extended());
        assert_eq!(f.raw_data(), &[0xde, 0xad, 0, 0, 0, 0, 0, 0]);
    }

    #[test]
    fn rejects_too_long_and_bad_ids() {
        assert!(CanFrame::standard(0x123, &[0; 9]).is_none());
        assert!(CanFrame::standard(0x800, &[]).is_none());
        let ext = ExtendedId::new(0x1234_5678).expect("29-bit id");
        let f = CanFrame::new(ext, &[1]).expect("valid frame");
        assert!(f.is_extended());
        assert_eq!(f.raw_id(), 0x1234_5678);
    }

    #[test]
    fn id_order_is_bus_priority() {
        // embedded-can orders ids by arbitration priority: lower raw id wins, and a standard id
        // beats an extended id with the same 11 leading bits.
        let a: Id = StandardId::new(0x100).expect("id").into();
        let b: Id = StandardId::new(0x101).expect("id").into();
        let e: Id = ExtendedId::new(0x100 << 18).expect("id").into();
        assert!(a < b);
        assert!(a < e);
    }
    #[test]
    fn raw_ids_become_ids_up_to_their_limits_and_no_further() {
        assert_eq!(id_from_raw(0x7FF, false), Ok(Id::Standard(StandardId::MAX)));
        assert_eq!(
            id_from_raw(0x1FFF_FFFF, true),
            Ok(Id::Extended(ExtendedId::MAX))
        );
        assert_eq!(
            id_from_raw(0x123, true),
            Ok(Id::Extended(ExtendedId::new(0x123).expect("id")))
        );
        let e = id_from_raw(0x800, false).expect_err("12 bits");
        assert_eq!(e.to_string(), "standard id 0x800 exceeds 11 bits");
        let e = id_from_raw(0x2000_0000, true).expect_err("30 bits");
        assert_eq!(e.to_string(), "extended id 0x20000000 exceeds 29 bits");
        assert!(id_from_raw(0x1_0000, false).is_err(), "beyond u16 too");
    }
}
