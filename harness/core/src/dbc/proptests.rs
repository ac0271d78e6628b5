//! Property tests of the signal codec against a deliberately naive model that walks the DBC bit
//! numbering one bit at a time.

use super::*;
use proptest::prelude::*;

/// The DBC bit numbers a signal occupies, from its most significant bit to its least, walked
/// literally from the definition: Intel goes up from the LSB at `start`; Motorola goes down from
/// the MSB at `start` and jumps from bit 0 of a byte to bit 7 of the next.
fn model_bits(start: u16, size: u8, order: ByteOrder) -> Option<Vec<u16>> {
    let mut bits = Vec::with_capacity(usize::from(size));
    match order {
        ByteOrder::LittleEndian => {
            for i in (0..u16::from(size)).rev() {
                bits.push(start + i);
            }
        }
        ByteOrder::BigEndian => {
            let mut b = start;
            for _ in 0..size {
                bits.push(b);
                b = if b % 8 == 0 { b + 15 } else { b - 1 };
            }
        }
    }
    bits.iter().all(|&b| b < 64).then_some(bits)
}

fn get(data: &[u8; 8], bit: u16) -> bool {
    data[usize::from(bit / 8)] >> (bit % 8) & 1 == 1
}

fn set(data: &mut [u8; 8], bit: u16, v: bool) {
    let byte = &mut data[usize::from(bit / 8)];
    if v {
        *byte |= 1 << (bit % 8);
    } else {
        *byte &= !(1 << (bit % 8));
    }
}

/// A layout that fits in 8 bytes: order, size, and a start bit chosen among the valid ones.
fn layout() -> impl Strategy<Value = (ByteOrder, u8, u16, bool)> {
    layout_up_to(64)
}

/// As [`layout`], at most `max_size` bits wide.
fn layout_up_to(max_size: u8) -> impl Strategy<Value = (ByteOrder, u8, u16, bool)> {
    (
        prop_oneof![Just(ByteOrder::LittleEndian), Just(ByteOrder::BigEndian)],
        1u8..=max_size,
        any::<prop::sample::Index>(),
        any::<bool>(),
    )
        .prop_map(|(order, size, pick, signed)| {
            let valid: Vec<u16> = (0..64u16)
                .filter(|&s| model_bits(s, size, order).is_some())
                .collect();
            (order, size, valid[pick.index(valid.len())], signed)
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// insert/extract agree with the bit-walking model, round-trip, and touch no other bit.
    #[test]
    fn insert_extract_match_model(
        (order, size, start, signed) in layout(),
        raw in any::<u64>(),
        background in any::<[u8; 8]>(),
    ) {
        let sig = SignalDef::new("S", start, size, order, signed).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let bits = model_bits(start, size, order).ok_or_else(|| TestCaseError::fail("model"))?;
        let mask = if size == 64 { u64::MAX } else { (1u64 << size) - 1 };
        let raw = raw & mask;

        let mut data = background;
        sig.insert(raw, &mut data);

        // The model: bit i of the value (from the MSB) is at DBC bit bits[i].
        let mut expected = background;
        for (i, &b) in bits.iter().enumerate() {
            set(&mut expected, b, raw >> (usize::from(size) - 1 - i) & 1 == 1);
        }
        prop_assert_eq!(data, expected, "start {} size {} {:?}", start, size, order);
        // Every bit outside the signal is unchanged.
        for b in 0..64u16 {
            if !bits.contains(&b) {
                prop_assert_eq!(get(&data, b), get(&background, b), "bit {} touched", b);
            }
        }
        prop_assert_eq!(sig.extract(&data), raw);
        // occupied_bits names exactly the model's bits.
        let occ: u64 = bits.iter().fold(0, |acc, &b| acc | 1 << b);
        prop_assert_eq!(sig.occupied_bits(), occ);
        prop_assert_eq!(usize::from(sig.bytes_needed()), usize::from(bits.iter().max().copied().unwrap_or(0) / 8) + 1);
    }

    /// encode_raw -> insert -> extract -> decode_raw gives back the raw value and the physical
    /// value, for values the scaling represents exactly.
    #[test]
    fn physical_round_trip(
        (order, size, start, signed) in layout(),
        raw in any::<u64>(),
        scaling in prop_oneof![Just((1.0, 0.0)), Just((0.5, -100.0)), Just((0.125, 12.5)), Just((4.0, 0.0)), Just((-0.25, 3.0))],
        background in any::<[u8; 8]>(),
    ) {
        let (factor, offset) = if size <= 40 { scaling } else { (1.0, 0.0) };
        let sig = SignalDef::new("S", start, size, order, signed)
            .and_then(|s| s.with_scaling(factor, offset))
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        let mask = if size == 64 { u64::MAX } else { (1u64 << size) - 1 };
        // Keep at most 53 significant bits so that the raw integer is exact in an f64.
        let low_zero = u32::from(size).saturating_sub(53);
        let raw = (raw & mask) >> low_zero << low_zero;
        let value = sig.decode_raw(raw);
        let n = if signed && size < 64 && raw >> (size - 1) & 1 == 1 {
            (raw | !mask) as i64 as f64
        } else if signed {
            raw as i64 as f64
        } else {
            raw as f64
        };
        prop_assert_eq!(value, n * factor + offset);

        let encoded = sig.encode_raw(value).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(encoded, raw);
        let mut data = background;
        sig.insert(encoded, &mut data);
        let back = sig.extract(&data);
        prop_assert_eq!(back, raw);
        prop_assert_eq!(sig.decode_raw(back), value);
    }

}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, max_global_rejects: 100_000, ..ProptestConfig::default() })]

    /// A message of two random non-overlapping signals: encode then decode gives the values back,
    /// and bits owned by neither signal are zero.
    #[test]
    fn message_round_trip(
        a in layout_up_to(24), b in layout_up_to(24), ra in any::<u64>(), rb in any::<u64>(),
    ) {
        let mk = |name: &str, (order, size, start, signed): (ByteOrder, u8, u16, bool)| {
            SignalDef::new(name, start, size, order, signed).map_err(|e| TestCaseError::fail(e.to_string()))
        };
        let (sa, sb) = (mk("A", a)?, mk("B", b)?);
        prop_assume!(sa.occupied_bits() & sb.occupied_bits() == 0);
        let dlc = sa.bytes_needed().max(sb.bytes_needed());
        let id = crate::can::StandardId::new(0x42).ok_or_else(|| TestCaseError::fail("id"))?;
        let m = MessageDef::new("M", id, dlc, "", vec![sa, sb]).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let exact = |s: &SignalDef, r: u64| {
            let mask = if s.size == 64 { u64::MAX } else { (1u64 << s.size) - 1 };
            let low = u32::from(s.size).saturating_sub(53);
            s.decode_raw((r & mask) >> low << low)
        };
        let values = [exact(&m.signals[0], ra), exact(&m.signals[1], rb)];
        let frame = m.encode(&values).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(crate::can::Frame::dlc(&frame), usize::from(dlc));
        let owned = m.signals[0].occupied_bits() | m.signals[1].occupied_bits();
        prop_assert_eq!(u64::from_le_bytes(*frame.raw_data()) & !owned, 0);
        let mut out = [0.0; 2];
        m.decode(&frame, &mut out).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(out, values);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    /// Parsing never panics, whatever is done to a valid DBC.
    #[test]
    fn parse_never_panics(cut in 0usize..400, insert in "[ -~\n]{0,12}") {
        let base = "VERSION \"\"\n\nNS_ :\n\nBS_:\n\nBU_: A B\n\nBO_ 2147484000 M: 8 A\n SG_ X : 7|12@0- (0.5,-3) [-10|10] \"u\" B\n SG_ Y : 20|9@1+ (1,0) [0|0] \"\" B\n\nBA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 1000;\nBA_ \"GenMsgCycleTime\" BO_ 2147484000 50;\n";
        let mut cut = cut.min(base.len());
        while !base.is_char_boundary(cut) {
            cut -= 1;
        }
        let text = format!("{}{}{}", &base[..cut], insert, &base[cut..]);
        let _ = Dbc::parse(&text);
        let _ = Dbc::parse(&base[..cut]);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(20_000))]

    /// The libm-free rounding agrees with the standard library bit for bit.
    #[test]
    fn round_ties_even_matches_std(
        x in prop_oneof![
            any::<f64>(),
            (-1e6f64..1e6),
            (-100i64..100).prop_map(|n| n as f64 + 0.5),
            (-(1i64 << 53)..(1i64 << 53)).prop_map(|n| n as f64 / 2.0),
        ],
    ) {
        let ours = super::signal::round_ties_even(x);
        let std = x.round_ties_even();
        prop_assert!(ours.to_bits() == std.to_bits() || (ours.is_nan() && std.is_nan()), "{} -> {} vs {}", x, ours, std);
    }
}
