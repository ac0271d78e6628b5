//! Hand-computed layouts and error cases. Each expected byte string is worked out in a comment
//! from the DBC bit numbering (see the module docs), not from the code under test.

use super::*;
use crate::can::{CanFrame, ExtendedId, Frame, StandardId};
use crate::time::SimTime;

type R = Result<(), Box<dyn std::error::Error>>;

fn sid(raw: u16) -> Id {
    StandardId::new(raw).map_or(Id::Standard(StandardId::ZERO), Id::Standard)
}

/// One-signal message with id 0x100 and DLC 8 around `sig`.
fn one(sig: SignalDef) -> Result<MessageDef, DbcError> {
    MessageDef::new("M", sid(0x100), 8, "", vec![sig])
}

fn intel(start: u16, size: u8, signed: bool) -> Result<SignalDef, LayoutError> {
    SignalDef::new("S", start, size, ByteOrder::LittleEndian, signed)
}

fn motorola(start: u16, size: u8, signed: bool) -> Result<SignalDef, LayoutError> {
    SignalDef::new("S", start, size, ByteOrder::BigEndian, signed)
}

fn encode1(sig: SignalDef, value: f64) -> Result<[u8; 8], Box<dyn std::error::Error>> {
    Ok(*one(sig)?.encode(&[value])?.raw_data())
}

fn decode1(sig: SignalDef, data: [u8; 8]) -> Result<f64, Box<dyn std::error::Error>> {
    let m = one(sig)?;
    let frame = CanFrame::from_parts(m.id, data, 8).ok_or("frame")?;
    let mut out = [f64::NAN];
    m.decode(&frame, &mut out)?;
    Ok(out[0])
}

#[test]
fn intel_unsigned_10_bits_at_bit_0() -> R {
    // raw 0x2A5 = 10_1010_0101: bits 0-7 = 0xA5 in byte 0, bits 8-9 = 0b10 in byte 1.
    assert_eq!(
        encode1(intel(0, 10, false)?, 677.0)?,
        [0xA5, 0x02, 0, 0, 0, 0, 0, 0]
    );
    // All ones: 0xFF, 0x03.
    assert_eq!(
        encode1(intel(0, 10, false)?, 1023.0)?,
        [0xFF, 0x03, 0, 0, 0, 0, 0, 0]
    );
    assert_eq!(
        decode1(intel(0, 10, false)?, [0xA5, 0x02, 0xFF, 0, 0, 0, 0, 0])?,
        677.0
    );
    Ok(())
}

#[test]
fn intel_crossing_bytes_at_odd_start_bit() -> R {
    // 9 bits from bit 3: raw 0x1A5 = 1_1010_0101. Bits 3-7 of byte 0 take the low five bits
    // 0_0101 -> byte 0 = 0b0010_1000 = 0x28; bits 0-3 of byte 1 take the high four 1101 -> 0x0D.
    assert_eq!(
        encode1(intel(3, 9, false)?, 421.0)?,
        [0x28, 0x0D, 0, 0, 0, 0, 0, 0]
    );
    // Other bits set in the frame must not leak into the value: bits 0-2 and 12-15 all ones.
    assert_eq!(
        decode1(intel(3, 9, false)?, [0x2F, 0xFD, 0, 0, 0, 0, 0, 0])?,
        421.0
    );
    Ok(())
}

#[test]
fn intel_signed_16_bits_factor_0_01_negative() -> R {
    // -12.34 / 0.01 = -1234 -> two's complement 65536 - 1234 = 64302 = 0xFB2E, LSB first from
    // bit 8: byte 1 = 0x2E, byte 2 = 0xFB.
    let sig = || -> Result<SignalDef, LayoutError> { intel(8, 16, true)?.with_scaling(0.01, 0.0) };
    assert_eq!(encode1(sig()?, -12.34)?, [0, 0x2E, 0xFB, 0, 0, 0, 0, 0]);
    let back = decode1(sig()?, [0, 0x2E, 0xFB, 0, 0, 0, 0, 0])?;
    assert!((back + 12.34).abs() < 1e-9, "{back}");
    // The most negative value, -32768 = 0x8000.
    assert_eq!(encode1(sig()?, -327.68)?, [0, 0x00, 0x80, 0, 0, 0, 0, 0]);
    Ok(())
}

#[test]
fn motorola_12_bits_starting_mid_byte() -> R {
    // Start bit 5 = byte 0, bit 5 is the MSB. Sawtooth: byte 0 bits 5..0 (6 bits), then byte 1
    // bits 7..2 (6 bits). raw 0xABC = 1010_1011_1100:
    //   high six bits 101010 -> byte 0 bits 5..0 -> 0b0010_1010 = 0x2A
    //   low six bits  111100 -> byte 1 bits 7..2 -> 0b1111_0000 = 0xF0
    assert_eq!(
        encode1(motorola(5, 12, false)?, 2748.0)?,
        [0x2A, 0xF0, 0, 0, 0, 0, 0, 0]
    );
    // Surrounding bits set (byte 0 bits 7-6, byte 1 bits 1-0) are not part of the value.
    assert_eq!(
        decode1(motorola(5, 12, false)?, [0xEA, 0xF3, 0, 0, 0, 0, 0, 0])?,
        2748.0
    );
    Ok(())
}

#[test]
fn motorola_signed() -> R {
    // 10 bits, MSB at start bit 11 = byte 1 bit 3. -100 -> 1024 - 100 = 924 = 0x39C =
    // 11_1001_1100: high four bits 1110 -> byte 1 bits 3..0 = 0x0E; low six 011100 -> byte 2
    // bits 7..2 = 0b0111_0000 = 0x70.
    assert_eq!(
        encode1(motorola(11, 10, true)?, -100.0)?,
        [0, 0x0E, 0x70, 0, 0, 0, 0, 0]
    );
    assert_eq!(
        decode1(motorola(11, 10, true)?, [0, 0x0E, 0x70, 0, 0, 0, 0, 0])?,
        -100.0
    );
    // 16 bits from start bit 7 (the classic big-endian u16 in bytes 0-1): -2 = 0xFFFE.
    assert_eq!(
        encode1(motorola(7, 16, true)?, -2.0)?,
        [0xFF, 0xFE, 0, 0, 0, 0, 0, 0]
    );
    // 4 bits in the low nibble of byte 0 (start bit 3): -3 = 0b1101.
    assert_eq!(
        encode1(motorola(3, 4, true)?, -3.0)?,
        [0x0D, 0, 0, 0, 0, 0, 0, 0]
    );
    Ok(())
}

#[test]
fn factor_and_offset() -> R {
    // physical = raw * 0.5 - 40: 25 degC -> raw (25 + 40) / 0.5 = 130 = 0x82, in byte 2.
    let sig = || -> Result<SignalDef, LayoutError> {
        Ok(intel(16, 8, false)?
            .with_scaling(0.5, -40.0)?
            .with_range(-40.0, 87.5))
    };
    assert_eq!(encode1(sig()?, 25.0)?, [0, 0, 0x82, 0, 0, 0, 0, 0]);
    assert_eq!(decode1(sig()?, [0, 0, 0x82, 0, 0, 0, 0, 0])?, 25.0);
    // Rounding to the nearest raw step: 25.2 -> 130.4 -> 130.
    assert_eq!(encode1(sig()?, 25.2)?, [0, 0, 0x82, 0, 0, 0, 0, 0]);
    // Ties go to even, as in cantools: 25.25 -> 130.5 -> 130; 25.75 -> 131.5 -> 132.
    assert_eq!(sig()?.encode_raw(25.25)?, 130);
    assert_eq!(sig()?.encode_raw(25.75)?, 132);
    // A negative factor flips the direction.
    let neg = intel(0, 8, false)?.with_scaling(-2.0, 100.0)?;
    assert_eq!(neg.encode_raw(90.0)?, 5);
    assert_eq!(neg.decode_raw(5), 90.0);
    Ok(())
}

#[test]
fn sixty_four_bit_signals() -> R {
    let raw = 0x0123_4567_89AB_CDEF_u64;
    let mut data = [0u8; 8];
    // Intel, start bit 0: the little-endian u64.
    let le = intel(0, 64, false)?;
    le.insert(raw, &mut data);
    assert_eq!(data, [0xEF, 0xCD, 0xAB, 0x89, 0x67, 0x45, 0x23, 0x01]);
    assert_eq!(le.extract(&data), raw);
    // Motorola, MSB at start bit 7 (byte 0 bit 7): the big-endian u64.
    let be = motorola(7, 64, false)?;
    be.insert(raw, &mut data);
    assert_eq!(data, [0x01, 0x23, 0x45, 0x67, 0x89, 0xAB, 0xCD, 0xEF]);
    assert_eq!(be.extract(&data), raw);
    // Physical values: the extremes of signed and unsigned 64 bits encode (both are powers of two,
    // exact in f64) and the next step up is out of range.
    let s = intel(0, 64, true)?;
    assert_eq!(s.encode_raw(-(2f64.powi(63)))?, 1 << 63);
    assert_eq!(s.decode_raw(1 << 63), -(2f64.powi(63)));
    assert_eq!(s.decode_raw(u64::MAX), -1.0);
    assert!(s.encode_raw(2f64.powi(63)).is_err());
    let u = intel(0, 64, false)?;
    assert_eq!(u.encode_raw(2f64.powi(63))?, 1 << 63);
    assert!(u.encode_raw(2f64.powi(64)).is_err());
    assert!(u.encode_raw(-1.0).is_err());
    Ok(())
}

#[test]
fn out_of_range_and_not_finite() -> R {
    // No DBC range ([0|0]): the bit width decides. 8 bits unsigned with factor 0.5: [0, 127.5].
    let sig = intel(0, 8, false)?.with_scaling(0.5, 0.0)?;
    assert_eq!(sig.encode_raw(127.5)?, 255);
    assert_eq!(
        sig.encode_raw(128.0),
        Err(EncodeError::OutOfRange {
            signal: "S".into(),
            value: 128.0,
            min: 0.0,
            max: 127.5
        })
    );
    assert!(matches!(
        sig.encode_raw(-0.5),
        Err(EncodeError::OutOfRange { .. })
    ));
    // -0.2 rounds to raw 0, which fits.
    assert_eq!(sig.encode_raw(-0.2)?, 0);
    for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(
            sig.encode_raw(v),
            Err(EncodeError::NotFinite { signal: "S".into() })
        );
    }
    // A DBC range [0|100] narrower than the width: 100 is fine, 101 is not, and the error
    // reports the DBC range.
    let ranged = sig.clone().with_range(0.0, 100.0);
    assert_eq!(ranged.encode_raw(100.0)?, 200);
    assert_eq!(
        ranged.encode_raw(101.0),
        Err(EncodeError::OutOfRange {
            signal: "S".into(),
            value: 101.0,
            min: 0.0,
            max: 100.0
        })
    );
    // A DBC range wider than the width: the width still rules.
    let wide = sig.with_range(0.0, 1000.0);
    assert!(matches!(
        wide.encode_raw(500.0),
        Err(EncodeError::OutOfRange { max, .. }) if max == 127.5
    ));
    // Signed 4 bits: [-8, 7].
    let s4 = intel(0, 4, true)?;
    assert_eq!(s4.encode_raw(-8.0)?, 0b1000);
    assert_eq!(s4.encode_raw(7.0)?, 0b0111);
    assert!(s4.encode_raw(8.0).is_err());
    assert!(s4.encode_raw(-9.0).is_err());
    // Errors propagate out of MessageDef::encode.
    let m = one(s4)?;
    assert!(matches!(
        m.encode(&[f64::NAN]),
        Err(EncodeError::NotFinite { .. })
    ));
    assert!(matches!(
        m.encode(&[1.0, 2.0]),
        Err(EncodeError::WrongValueCount {
            expected: 1,
            got: 2,
            ..
        })
    ));
    Ok(())
}

#[test]
fn decode_checks_id_dlc_and_output() -> R {
    let m = MessageDef::new("M", sid(0x100), 2, "", vec![intel(0, 16, false)?])?;
    let mut out = [0.0];
    let wrong_id = CanFrame::standard(0x101, &[1, 2]).ok_or("frame")?;
    assert_eq!(
        m.decode(&wrong_id, &mut out),
        Err(DecodeError::WrongId {
            expected: 0x100,
            got: 0x101
        })
    );
    // Same number, extended: a different id (bit 31 set in the error).
    let ext = CanFrame::new(ExtendedId::new(0x100).ok_or("id")?, &[1, 2]).ok_or("frame")?;
    assert_eq!(
        m.decode(&ext, &mut out),
        Err(DecodeError::WrongId {
            expected: 0x100,
            got: 0x8000_0100
        })
    );
    for len in [0usize, 1, 3, 8] {
        let f = CanFrame::standard(0x100, &[0; 8][..len]).ok_or("frame")?;
        assert_eq!(
            m.decode(&f, &mut out),
            Err(DecodeError::WrongDlc {
                message: "M".into(),
                expected: 2,
                got: len as u8
            })
        );
    }
    let remote = CanFrame::new_remote(sid(0x100), 2).ok_or("frame")?;
    assert!(matches!(
        m.decode(&remote, &mut out),
        Err(DecodeError::RemoteFrame { .. })
    ));
    let good = CanFrame::standard(0x100, &[0x34, 0x12]).ok_or("frame")?;
    assert!(matches!(
        m.decode(&good, &mut [0.0; 2]),
        Err(DecodeError::WrongOutputLen {
            expected: 1,
            got: 2,
            ..
        })
    ));
    m.decode(&good, &mut out)?;
    assert_eq!(out, [4660.0]);
    Ok(())
}

const SAMPLE: &str = r#"
VERSION "1.0"

NS_ :
    BA_
    BA_DEF_
    BA_DEF_DEF_

BS_:

BU_: Ecu Tester

BO_ 256 Status: 4 Ecu
 SG_ Counter : 0|4@1+ (1,0) [0|15] "" Tester
 SG_ Temp : 8|8@1- (0.5,-10) [-50|50] "degC" Tester
 SG_ Flag : 23|1@0+ (1,0) [0|0] "" Vector__XXX

BO_ 2566844672 J1939Like: 8 Tester
 SG_ Rpm : 24|16@1+ (0.125,0) [0|8031.875] "rpm" Ecu

BO_ 1000 NoCycle: 1 Vector__XXX
 SG_ Bit : 0|1@1+ (1,0) [0|1] "" Ecu

BA_DEF_ BO_ "GenMsgCycleTime" INT 0 10000;
BA_DEF_DEF_ "GenMsgCycleTime" 0;
BA_ "GenMsgCycleTime" BO_ 256 20;
BA_ "GenMsgCycleTime" BO_ 2566844672 100;
"#;

#[test]
fn parses_messages_nodes_ids_and_cycle_times() -> R {
    let dbc = Dbc::parse(SAMPLE)?;
    assert_eq!(dbc.nodes(), ["Ecu", "Tester"]);
    assert_eq!(dbc.messages().len(), 3);
    let status = dbc.message("Status").ok_or("Status")?;
    assert_eq!(status.id, sid(0x100));
    assert_eq!(status.dlc, 4);
    assert_eq!(status.sender, "Ecu");
    assert_eq!(status.cycle_time, Some(SimTime::from_millis(20)));
    assert_eq!(status.signal_index("Temp"), Some(1));
    assert_eq!(status.signal_index("Nope"), None);
    let temp = &status.signals[1];
    assert_eq!((temp.start_bit, temp.size, temp.signed), (8, 8, true));
    assert_eq!(
        (temp.factor, temp.offset, temp.min, temp.max),
        (0.5, -10.0, -50.0, 50.0)
    );
    assert_eq!(temp.unit, "degC");
    assert_eq!(temp.receivers, ["Tester"]);
    assert_eq!(status.signals[2].byte_order, ByteOrder::BigEndian);
    assert!(status.signals[2].receivers.is_empty());

    // 2566844672 = 0x98FE_F100: bit 31 set -> extended id 0x18FE_F100.
    let j = dbc.message("J1939Like").ok_or("J1939Like")?;
    assert_eq!(
        j.id,
        Id::Extended(ExtendedId::new(0x18FE_F100).ok_or("id")?)
    );
    assert_eq!(j.dbc_raw_id(), 0x98FE_F100);
    assert_eq!(j.cycle_time, Some(SimTime::from_millis(100)));
    // Default 0 -> event-driven.
    assert_eq!(dbc.message("NoCycle").ok_or("NoCycle")?.cycle_time, None);
    assert_eq!(dbc.message("NoCycle").ok_or("NoCycle")?.sender, "");

    assert_eq!(dbc.message_index_by_id(sid(0x100)), Some(0));
    assert_eq!(dbc.message_index_by_id(j.id), Some(1));
    assert_eq!(dbc.message_index_by_id(sid(1000)), Some(2));
    assert_eq!(dbc.message_index_by_id(sid(0x101)), None);
    // The standard id with the extended one's low bits is not it.
    let ext_256 = Id::Extended(ExtendedId::new(256).ok_or("id")?);
    assert_eq!(dbc.message_index_by_id(ext_256), None);
    Ok(())
}

#[test]
fn extended_id_message_round_trip() -> R {
    let dbc = Dbc::parse(SAMPLE)?;
    let j = dbc.message("J1939Like").ok_or("J1939Like")?;
    // 1500 rpm / 0.125 = 12000 = 0x2EE0, Intel from bit 24: byte 3 = 0xE0, byte 4 = 0x2E.
    let f = j.encode(&[1500.0])?;
    assert!(f.is_extended());
    assert_eq!(f.raw_id(), 0x18FE_F100);
    assert_eq!(f.bytes(), [0, 0, 0, 0xE0, 0x2E, 0, 0, 0]);
    let mut out = [0.0];
    j.decode(&f, &mut out)?;
    assert_eq!(out, [1500.0]);

    // The whole Status message: Counter 9 -> byte 0 low nibble 0x9; Temp 20.5 -> (20.5+10)/0.5
    // = 61 = 0x3D in byte 1; Flag 1 at Motorola bit 23 = byte 2 bit 7 -> 0x80. Byte 3 unused.
    let s = dbc.message("Status").ok_or("Status")?;
    let f = s.encode(&[9.0, 20.5, 1.0])?;
    assert_eq!(f.bytes(), [0x09, 0x3D, 0x80, 0x00]);
    let mut out = [0.0; 3];
    s.decode(&f, &mut out)?;
    assert_eq!(out, [9.0, 20.5, 1.0]);
    Ok(())
}

fn rejects(text: &str, what: &str, why: &str) {
    match Dbc::parse(text) {
        Ok(_) => panic!("accepted {what}"),
        Err(e) => assert!(e.to_string().contains(why), "{what}: {e}"),
    }
}

fn with_message(body: &str) -> String {
    format!("VERSION \"\"\n\nNS_ :\n\nBS_:\n\nBU_: A\n\n{body}\n")
}

#[test]
fn rejects_what_it_cannot_decode() {
    let cases = [
        ("BO_ 1 M: 8 A\n SG_ Mux M : 0|8@1+ (1,0) [0|0] \"\" A\n SG_ X m1 : 8|8@1+ (1,0) [0|0] \"\" A", "multiplexing", "multiplexed"),
        ("BO_ 1 M: 8 A\n SG_ X : 0|32@1- (1,0) [0|0] \"\" A\n\nSIG_VALTYPE_ 1 X : 1;", "float", "float signals"),
        ("BO_ 1 M: 8 A\n SG_ X : 0|65@1+ (1,0) [0|0] \"\" A", "65 bits", "65 bits wide"),
        ("BO_ 1 M: 2 A\n SG_ X : 8|16@1+ (1,0) [0|0] \"\" A", "past DLC (Intel)", "past the message's DLC 2"),
        ("BO_ 1 M: 2 A\n SG_ X : 15|16@0+ (1,0) [0|0] \"\" A", "past DLC (Motorola)", "past the message's DLC 2"),
        ("BO_ 1 M: 8 A\n SG_ X : 60|8@1+ (1,0) [0|0] \"\" A", "past 8 bytes (Intel)", "do not fit in 8 bytes"),
        ("BO_ 1 M: 8 A\n SG_ X : 59|8@0+ (1,0) [0|0] \"\" A", "past 8 bytes (Motorola)", "do not fit in 8 bytes"),
        ("BO_ 1 M: 8 A\n SG_ X : 0|0@1+ (1,0) [0|0] \"\" A", "0 bits", "0 bits"),
        ("BO_ 1 M: 8 A\n SG_ X : 0|8@1+ (0,0) [0|0] \"\" A", "factor 0", "non-zero"),
        ("BO_ 1 M: 8 A\n SG_ X : 0|8@1+ (1,0) [0|0] \"\" A\n SG_ Y : 4|8@1+ (1,0) [0|0] \"\" A", "overlap", "overlaps signal X"),
        ("BO_ 1 M: 8 A\n SG_ X : 0|8@1+ (1,0) [0|0] \"\" A\n SG_ X : 8|8@1+ (1,0) [0|0] \"\" A", "same signal twice", "signal X is defined twice"),
        ("BO_ 1 M: 12 A\n SG_ X : 0|8@1+ (1,0) [0|0] \"\" A", "DLC 12", "DLC 12 is over 8"),
        ("BO_ 2048 M: 8 A", "standard id over 11 bits", "exceeds 11 bits"),
        ("BO_ 65792 M: 8 A", "id truncated by can-dbc to 0x100", "exceeds 11 bits"),
        ("BO_ 3221225728 M: 8 A", "extended id with bit 30 set", "exceeds 29 bits"),
        ("BO_ 1 M: 8 A\n\nBO_ 1 N: 8 A", "duplicate id", "id 0x1 already used by message M"),
        ("BO_ 1 M: 8 A\n\nBO_ 2 M: 8 A", "duplicate name", "name already used by message M"),
        ("BO_ 1 M: 8 A\n\nBA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 0;\nBA_ \"GenMsgCycleTime\" BO_ 1 -5;", "negative cycle time", "GenMsgCycleTime -5"),
    ];
    for (body, what, why) in cases {
        rejects(&with_message(body), what, why);
    }
}

#[test]
fn unsupported_errors_name_message_and_signal() {
    let text = with_message("BO_ 7 Msg: 8 A\n SG_ Sig M : 0|8@1+ (1,0) [0|0] \"\" A");
    match Dbc::parse(&text) {
        Err(DbcError::Unsupported {
            message,
            signal,
            why,
        }) => {
            assert_eq!((message.as_str(), signal.as_str()), ("Msg", "Sig"));
            assert!(why.contains("multiplex"), "{why}");
        }
        other => panic!("expected Unsupported, got {other:?}"),
    }
}

#[test]
fn parse_errors_carry_the_line() {
    let text = "VERSION \"\"\n\nBU_: A\n\nBO_ 1 M: 8 A\n SG_ X : 0|8@1+ (1,0) [0|0 \"\" A\n";
    match Dbc::parse(text) {
        Err(DbcError::Parse(msg)) => assert!(msg.contains("6:"), "no line 6 in: {msg}"),
        other => panic!("expected a parse error, got {other:?}"),
    }
}

#[test]
fn independent_signal_pseudo_message_is_skipped() -> R {
    let text = with_message(
        "BO_ 3221225472 VECTOR__INDEPENDENT_SIG_MSG: 0 Vector__XXX\n SG_ Loose : 0|8@1+ (1,0) [0|0] \"\" A\n\nBO_ 5 Real: 1 A",
    );
    let dbc = Dbc::parse(&text)?;
    assert_eq!(dbc.messages().len(), 1);
    assert_eq!(dbc.messages()[0].name, "Real");
    Ok(())
}

#[test]
fn fractional_cycle_time() -> R {
    let text = with_message(
        "BO_ 1 M: 8 A\n\nBA_DEF_ BO_ \"GenMsgCycleTime\" FLOAT 0 100;\nBA_ \"GenMsgCycleTime\" BO_ 1 2.5;",
    );
    let dbc = Dbc::parse(&text)?;
    assert_eq!(
        dbc.messages()[0].cycle_time,
        Some(SimTime::from_micros(2_500))
    );
    Ok(())
}

#[test]
fn layout_errors() {
    assert_eq!(intel(0, 0, false), Err(LayoutError::ZeroSize));
    assert_eq!(intel(0, 65, false), Err(LayoutError::TooWide { size: 65 }));
    assert!(matches!(
        intel(57, 8, false),
        Err(LayoutError::OutsideFrame { .. })
    ));
    assert!(intel(56, 8, false).is_ok());
    // Motorola 8 bits from byte 7 bit 7 (start 63) fits; from byte 7 bit 6 (62) it would need a
    // ninth byte.
    assert!(motorola(63, 8, false).is_ok());
    assert!(matches!(
        motorola(62, 8, false),
        Err(LayoutError::OutsideFrame { .. })
    ));
    assert!(matches!(
        motorola(64, 1, false),
        Err(LayoutError::OutsideFrame { .. })
    ));
    assert!(matches!(
        intel(0, 8, false).and_then(|s| s.with_scaling(f64::NAN, 0.0)),
        Err(LayoutError::BadFactor { .. })
    ));
}

#[test]
fn value_names_are_read_per_signal_and_looked_up_through_the_scaling() -> R {
    let dbc = Dbc::parse(
        r#"
VERSION ""
BU_: DUT HARNESS
BO_ 48 Report: 2 DUT
 SG_ fault : 0|8@1+ (1,0) [0|7] "" HARNESS
 SG_ state : 8|4@1+ (2,-1) [0|0] "" HARNESS
BO_ 49 Other: 1 DUT
 SG_ fault : 0|8@1+ (1,0) [0|7] "" HARNESS
VAL_ 48 fault 0 "none" 1 "following_error" 7 "bad_cycles" ;
VAL_ 48 state 3 "tripped" ;
"#,
    )?;
    let report = dbc.message("Report").ok_or("Report")?;
    let fault = &report.signals[0];
    assert_eq!(
        fault.value_names,
        [
            (0, "none".to_string()),
            (1, "following_error".to_string()),
            (7, "bad_cycles".to_string())
        ]
    );
    assert_eq!(fault.value_name(1.0), Some("following_error"));
    assert_eq!(fault.value_name(2.0), None, "an unnamed code");
    assert_eq!(fault.value_name(0.5), None, "not a whole raw value");
    // physical 5 = raw 3 × 2 − 1.
    assert_eq!(report.signals[1].value_name(5.0), Some("tripped"));
    assert_eq!(report.signals[1].value_name(3.0), None);
    // The same signal name in another message has no names of its own.
    let other = dbc.message("Other").ok_or("Other")?;
    assert!(other.signals[0].value_names.is_empty());
    Ok(())
}
