//! Exact length of a classic CAN frame on the wire, stuff bits included.
//!
//! [`stuffed_bit_count`] is the hot path (one call per simulated frame). It never allocates and
//! never walks the frame bit by bit:
//!
//! 1. the frame from SOF to the end of the data field is packed into a `u128`, first wire bit
//!    most significant (at most 103 bits);
//! 2. the CRC-15 is computed a byte at a time from a 256-entry table. The CRC starts from zero,
//!    so leading zero bits do not change it, and the packed value is simply read as whole bytes
//!    with zero padding in front;
//! 3. the CRC is appended, and the stuff bits of SOF..CRC are counted a byte at a time by a
//!    state machine whose state is (last bit, length of the current run of that bit, 1..=4),
//!    tabulated for every (state, byte) pair. The region is not a whole number of bytes, so a
//!    short prefix (`01` repeated) is placed in front of SOF: it contains no stuffing and leaves
//!    the machine in state (last = 1, run = 1), which is exactly "nothing sent yet" for SOF, a 0.
//!
//! [`wire_bits`] is a plain bit-by-bit reference encoder (different code, same answer) that also
//! returns the bit sequence itself; tests compare the two.
//!
//! A stuff bit is inserted after the last CRC bit too when that bit closes a run of five (the
//! stuffing region ends with the CRC sequence); [`max_bits_bound`] counts the same way.

use hilbench_core::{CanFrame, Frame, Id, SimTime};

/// Bus idle time between two frames (the intermission), in bit times.
pub const INTERFRAME_BITS: u32 = 3;

/// CRC-15/CAN generator polynomial x^15 + x^14 + x^10 + x^8 + x^7 + x^4 + x^3 + 1.
pub const CRC15_POLY: u16 = 0x4599;

/// Fixed-form bits after the CRC: CRC delimiter, ACK slot, ACK delimiter, 7 EOF bits.
pub const TAIL_BITS: u32 = 10;

/// Longest possible frame (extended, 8 data bytes, worst-case stuffing), in bits.
pub const MAX_FRAME_BITS: usize = 157;

/// Bitwise CRC-15/CAN of `bits` (first transmitted bit first), initial value 0, as in ISO 11898-1.
pub fn crc15(bits: &[bool]) -> u16 {
    bits.iter().fold(0u16, |reg, &bit| crc15_step(reg, bit))
}

/// Feeds one bit into a CRC-15 register (for callers producing bits one at a time).
pub const fn crc15_step(reg: u16, bit: bool) -> u16 {
    let feedback = bit ^ (reg & 0x4000 != 0);
    let reg = (reg << 1) & 0x7FFF;
    if feedback {
        reg ^ CRC15_POLY
    } else {
        reg
    }
}

/// `CRC_TABLE[i]`: the register after feeding byte `i` (MSB first) into a zero register.
const CRC_TABLE: [u16; 256] = {
    let mut table = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        let mut reg = 0u16;
        let mut k = 0;
        while k < 8 {
            reg = crc15_step(reg, (i >> (7 - k)) & 1 == 1);
            k += 1;
        }
        table[i] = reg;
        i += 1;
    }
    table
};

/// Stuffing state: `last << 2 | (run - 1)`, run in 1..=4 (a run of 5 is always broken at once).
/// `STUFF_TABLE[state][byte]` = `stuff_bits_inserted << 3 | next_state` (at most 2 per byte).
const STUFF_TABLE: [[u8; 256]; 8] = {
    let mut table = [[0u8; 256]; 8];
    let mut state = 0;
    while state < 8 {
        let mut byte = 0;
        while byte < 256 {
            let mut last = state >> 2;
            let mut run = (state & 3) + 1;
            let mut stuffed = 0;
            let mut k = 0;
            while k < 8 {
                let bit = (byte >> (7 - k)) & 1;
                if bit == last {
                    run += 1;
                } else {
                    last = bit;
                    run = 1;
                }
                if run == 5 {
                    stuffed += 1;
                    last ^= 1;
                    run = 1;
                }
                k += 1;
            }
            table[state][byte] = ((stuffed << 3) | (last << 2) | (run - 1)) as u8;
            byte += 1;
        }
        state += 1;
    }
    table
};

/// State (last = 1, run = 1): what the bus looks like to the stuffing rule just before SOF.
const STUFF_START: u8 = 0b100;

/// Number of bits SOF..CRC would have without stuffing, and the packed value of those bits.
#[inline]
fn packed_sof_to_crc(frame: &CanFrame) -> (u128, u32) {
    let dlc = frame.dlc() as u32; // CanFrame guarantees <= 8
    let rtr = u128::from(frame.is_remote_frame());
    let (header, header_len) = match frame.id() {
        // SOF(0) id[10:0] RTR IDE(0) r0(0) DLC[3:0]
        Id::Standard(id) => (
            u128::from(id.as_raw()) << 7 | rtr << 6 | u128::from(dlc),
            19,
        ),
        // SOF(0) base[10:0] SRR(1) IDE(1) ext[17:0] RTR r1(0) r0(0) DLC[3:0]
        Id::Extended(id) => {
            let raw = u128::from(id.as_raw());
            (
                (raw >> 18) << 27 | 0b11 << 25 | (raw & 0x3_FFFF) << 7 | rtr << 6 | u128::from(dlc),
                39,
            )
        }
    };
    let data_bits = if frame.is_remote_frame() { 0 } else { 8 * dlc };
    let data = u128::from(u64::from_be_bytes(*frame.raw_data())) >> (64 - data_bits);
    let message = header << data_bits | data;
    let message_len = header_len + data_bits;

    // CRC over whole bytes; the zero padding in front of SOF leaves a zero register unchanged.
    // The bytes are read from one big-endian copy (a shift of a u128 per byte costs more).
    let bytes = message.to_be_bytes();
    let mut crc = 0u16;
    for &b in &bytes[16 - message_len.div_ceil(8) as usize..] {
        crc = ((crc << 8) ^ CRC_TABLE[usize::from(((crc >> 7) as u8) ^ b)]) & 0x7FFF;
    }
    (message << 15 | u128::from(crc), message_len + 15)
}

/// Bits from SOF through EOF for a classic data or remote frame, stuff bits included.
///
/// See the module docs for the method; no allocation, about 20 table look-ups. Always inlined:
/// it is the bus's per-frame cost, and left to the inliner its call site in
/// [`BitCountCache::get`] went out of line when the engine crate grew (the bus bench 30 %
/// slower with no change to the bus).
#[inline(always)]
pub fn stuffed_bit_count(frame: &CanFrame) -> u32 {
    let (bits, len) = packed_sof_to_crc(frame);
    // `len` is 34 + 8k (standard) or 54 + 8k (extended): pad to a byte boundary with 0101...01.
    let pad = (8 - len % 8) % 8;
    let total = len + pad;
    let bits = bits | (0x55 & ((1u128 << pad) - 1)) << len;
    let mut state = STUFF_START;
    let mut stuffed = 0u32;
    for &b in &bits.to_be_bytes()[16 - (total / 8) as usize..] {
        let entry = STUFF_TABLE[usize::from(state)][usize::from(b)];
        stuffed += u32::from(entry >> 3);
        state = entry & 7;
    }
    len + stuffed + TAIL_BITS
}

/// Bits from SOF through EOF before stuffing: 44 + 8·n (standard) or 64 + 8·n (extended), with n
/// the number of data bytes (0 for a remote frame).
pub fn unstuffed_bit_count(frame: &CanFrame) -> u32 {
    packed_sof_to_crc(frame).1 + TAIL_BITS
}

/// Worst case of [`stuffed_bit_count`] over every frame with `data_len` data bytes (use 0 for a
/// remote frame): 8n + 44 + ⌊(34 + 8n − 1)/4⌋ standard, 8n + 64 + ⌊(54 + 8n − 1)/4⌋ extended.
/// The first stuff bit can come after 5 bits, each later one after 4 more (a stuff bit starts
/// the next run), hence one per 4 bits of the `34 + 8n` (`54 + 8n`) bit stuffing region.
pub const fn max_bits_bound(data_len: usize, extended: bool) -> u32 {
    let n = data_len as u32 * 8;
    if extended {
        n + 64 + (54 + n - 1) / 4
    } else {
        n + 44 + (34 + n - 1) / 4
    }
}

/// Nanoseconds for `bits` bit times at `bitrate_bps`: `bits · 10⁹ / bitrate`, rounded to the
/// nearest ns (halves up). [`SimTime::MAX`] for a zero bitrate.
pub const fn bits_to_time(bits: u64, bitrate_bps: u32) -> SimTime {
    let rate = bitrate_bps as u64;
    if rate == 0 {
        return SimTime::MAX;
    }
    // The same rounding in u64 whenever it cannot overflow (every real frame: the division by a
    // run-time u128 is a slow library call, and this runs twice per frame); u128 keeps even
    // absurd inputs exact.
    if bits <= (u64::MAX - u32::MAX as u64) / 1_000_000_000 {
        return SimTime::from_nanos((bits * 1_000_000_000 + rate / 2) / rate);
    }
    let ns = (bits as u128 * 1_000_000_000 + rate as u128 / 2) / rate as u128;
    SimTime::from_nanos(if ns > u64::MAX as u128 {
        u64::MAX
    } else {
        ns as u64
    })
}

/// Time from the start of SOF to the end of EOF: [`stuffed_bit_count`] bit times, rounded to
/// the nearest ns as in [`bits_to_time`].
#[inline]
pub fn frame_duration(frame: &CanFrame, bitrate_bps: u32) -> SimTime {
    bits_to_time(u64::from(stuffed_bit_count(frame)), bitrate_bps)
}

/// A frame's complete bit sequence on the wire, SOF through EOF (`false` = dominant 0).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct WireBits {
    bits: [bool; MAX_FRAME_BITS],
    len: usize,
    stuffed_region: usize,
}

impl WireBits {
    /// Every bit, SOF through EOF.
    pub fn as_slice(&self) -> &[bool] {
        &self.bits[..self.len]
    }
    /// SOF through the CRC sequence (and the stuff bit after it, if any): the stuffed region.
    pub fn stuffed_region(&self) -> &[bool] {
        &self.bits[..self.stuffed_region]
    }
}

/// Encodes `frame` bit by bit, the slow and obvious way: a reference for [`stuffed_bit_count`]
/// and a source of real bit sequences for tests and trace viewers.
pub fn wire_bits(frame: &CanFrame) -> WireBits {
    let mut raw = [false; 128];
    let mut n = 0;
    let mut push = |value: u32, width: u32| {
        for i in (0..width).rev() {
            raw[n] = (value >> i) & 1 == 1;
            n += 1;
        }
        n
    };
    push(0, 1); // SOF
    let rtr = u32::from(frame.is_remote_frame());
    match frame.id() {
        Id::Standard(id) => {
            push(u32::from(id.as_raw()), 11);
            push(rtr, 1);
            push(0, 2); // IDE, r0
        }
        Id::Extended(id) => {
            push(id.as_raw() >> 18, 11);
            push(1, 1); // SRR
            push(1, 1); // IDE
            push(id.as_raw() & 0x3_FFFF, 18);
            push(rtr, 1);
            push(0, 2); // r1, r0
        }
    }
    let mut message_len = push(frame.dlc() as u32, 4);
    for &byte in Frame::data(frame) {
        message_len = push(u32::from(byte), 8);
    }
    let crc = crc15(&raw[..message_len]);
    for (i, bit) in raw[message_len..message_len + 15].iter_mut().enumerate() {
        *bit = (crc >> (14 - i)) & 1 == 1;
    }
    let n = message_len + 15;

    let mut out = WireBits {
        bits: [true; MAX_FRAME_BITS],
        len: 0,
        stuffed_region: 0,
    };
    let (mut last, mut run) = (true, 0);
    for &bit in &raw[..n] {
        for b in std::iter::once(bit).chain((run == 4 && bit == last).then_some(!bit)) {
            out.bits[out.len] = b;
            out.len += 1;
            if b == last {
                run += 1;
            } else {
                (last, run) = (b, 1);
            }
        }
    }
    out.stuffed_region = out.len;
    out.len += TAIL_BITS as usize; // recessive tail, already `true`
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use hilbench_core::{ExtendedId, StandardId};
    use proptest::prelude::*;

    fn std_frame(id: u16, data: &[u8]) -> CanFrame {
        CanFrame::standard(id, data).expect("valid frame")
    }
    fn ext_frame(id: u32, data: &[u8]) -> CanFrame {
        CanFrame::new(ExtendedId::new(id).expect("29-bit id"), data).expect("valid frame")
    }
    fn remote(id: Id, dlc: usize) -> CanFrame {
        <CanFrame as Frame>::new_remote(id, dlc).expect("valid remote frame")
    }
    fn bits_of(s: &str) -> Vec<bool> {
        s.chars()
            .filter(|c| !c.is_whitespace())
            .map(|c| c == '1')
            .collect()
    }

    /// Worked by hand: standard id 0x000, DLC 0, data frame.
    /// Unstuffed SOF..data is 19 zeros: SOF 0 | id 00000000000 | RTR 0 IDE 0 r0 0 | DLC 0000.
    /// CRC-15 with a zero register over zeros never feeds back, so CRC = 0x0000 (15 zeros) and
    /// SOF..CRC is 34 zeros. The first five zeros (bits 0-4) take a stuff bit 1 at stuffed
    /// position 5; the stuff bit starts a new run, so every following five zeros take another:
    /// stuffed positions 5, 11, 17, 23, 29, 35 (after raw bits 5, 10, 15, 20, 25, 30); the last
    /// four raw zeros are a run of 4, no stuff bit. Wire: 00000 1 00000 1 00000 1 00000 1 00000 1
    /// 00000 1 0000, then 1 1 1 and 1111111: 34 + 6 + 10 = 50 bits (44 before stuffing).
    #[test]
    fn zero_frame_by_hand() {
        let f = std_frame(0x000, &[]);
        assert_eq!(unstuffed_bit_count(&f), 44);
        assert_eq!(stuffed_bit_count(&f), 50);
        let wire = wire_bits(&f);
        let expected = bits_of("00000 1 00000 1 00000 1 00000 1 00000 1 00000 1 0000 111 1111111");
        assert_eq!(wire.as_slice(), &expected[..]);
        assert_eq!(frame_duration(&f, 500_000), SimTime::from_nanos(50 * 2000));
    }

    /// Minimum lengths, checked through frames that need no stuff bit at all (found by search with
    /// an independent model; the first is laid out below: no run is longer than 4). A DLC-0 *data* frame
    /// always has RTR IDE r0 DLC = 0000000 and so always a stuff bit: the 44-bit standard
    /// minimum is reached by a remote frame, whose DLC can be non-zero without data.
    #[test]
    fn minimum_lengths_without_stuffing() {
        // 0 10101010101 1 0 0 0010 | CRC 0x5A22 = 101101000100010
        let r = remote(StandardId::new(0x555).expect("id").into(), 2);
        assert_eq!((unstuffed_bit_count(&r), stuffed_bit_count(&r)), (44, 44));
        let d = std_frame(0x555, &[0x5A; 8]); // CRC 0x6C3D
        assert_eq!((unstuffed_bit_count(&d), stuffed_bit_count(&d)), (108, 108));
        let r = remote(ExtendedId::new(0x1555_5555).expect("id").into(), 3); // CRC 0x4961
        assert_eq!((unstuffed_bit_count(&r), stuffed_bit_count(&r)), (64, 64));
        let d = ext_frame(0x1555_5555, &[0x55; 8]); // CRC 0x4F1C
        assert_eq!((unstuffed_bit_count(&d), stuffed_bit_count(&d)), (128, 128));
        // The same minimum lengths before stuffing for the all-zero DLC 0 / DLC 8 frames.
        assert_eq!(unstuffed_bit_count(&std_frame(0, &[0; 8])), 108);
        assert_eq!(unstuffed_bit_count(&ext_frame(0, &[])), 64);
        assert_eq!(unstuffed_bit_count(&ext_frame(0, &[0; 8])), 128);
    }

    /// id 0x7FF, 8 × 0xFF. Raw: 0 11111111111 000 1000 (64 ones) CRC 0x4C89 = 100110010001001.
    /// Stuff bits: after SOF + 5 ones (pos 6), 5 more (pos 12); the 11th one and 000 1 000 are
    /// clean (a stuff 0 and the 1 after it break the runs), then the 64
    /// ones plus the CRC's leading 1 are 65 ones: the first takes a stuff 0 after 5, then one per
    /// 5 ones more: 13 stuff bits (65 = 13 × 5); the CRC then runs 00 11 00 1 000 1 00 1 cleanly.
    /// 98 + 15 + 10 = 123.
    #[test]
    fn all_ones_frame() {
        let f = std_frame(0x7FF, &[0xFF; 8]);
        let raw = format!("0 11111111111 000 1000 {}", "1".repeat(64));
        assert_eq!(crc15(&bits_of(&raw)), 0x4C89);
        assert_eq!(unstuffed_bit_count(&f), 108);
        assert_eq!(stuffed_bit_count(&f), 123);
        assert_eq!(stuffed_bit_count(&ext_frame(0x1FFF_FFFF, &[0xFF; 8])), 146);
        assert_eq!(stuffed_bit_count(&std_frame(0, &[0; 8])), 124);
    }

    /// CRC-15/CAN catalogue check value: "123456789" (MSB first) gives 0x059E. Computed here by
    /// polynomial long division over a big integer, not the shift register of `crc15`.
    #[test]
    fn crc15_known_answer() {
        let msg: Vec<bool> = b"123456789"
            .iter()
            .flat_map(|b| (0..8).rev().map(move |i| b >> i & 1 == 1))
            .collect();
        assert_eq!(crc15(&msg), 0x059E);
        // Long division: remainder of msg(x) · x^15 mod g(x), g = 0x4599 | 1 << 15.
        let mut rem: u128 = 0;
        for &b in msg.iter().chain([false; 15].iter()) {
            rem = rem << 1 | u128::from(b);
            if rem >> 15 & 1 == 1 {
                rem ^= 0xC599;
            }
        }
        assert_eq!(rem, 0x059E);
        assert_eq!(crc15(&[]), 0);
    }

    #[test]
    fn bounds_and_durations() {
        assert_eq!(max_bits_bound(0, false), 44 + 8);
        assert_eq!(max_bits_bound(8, false), 108 + 24);
        assert_eq!(max_bits_bound(8, true), 128 + 29);
        assert_eq!(max_bits_bound(8, true) as usize, MAX_FRAME_BITS);
        assert_eq!(bits_to_time(3, 0), SimTime::MAX);
        assert_eq!(bits_to_time(1, 300_000), SimTime::from_nanos(3333));
        assert_eq!(bits_to_time(2, 300_000), SimTime::from_nanos(6667));
        let f = std_frame(0x123, &[1, 2, 3]);
        assert_eq!(
            frame_duration(&f, 125_000).as_nanos(),
            u64::from(stuffed_bit_count(&f)) * 8000
        );
    }

    fn arb_frame() -> impl Strategy<Value = CanFrame> {
        let id = prop_oneof![
            (0u16..=0x7FF).prop_map(|r| Id::from(StandardId::new(r).expect("11 bits"))),
            (0u32..=0x1FFF_FFFF).prop_map(|r| Id::from(ExtendedId::new(r).expect("29 bits"))),
        ];
        // Bias the data towards long runs, where stuffing happens.
        let byte = prop_oneof![Just(0u8), Just(0xFF), any::<u8>()];
        (
            id,
            proptest::collection::vec(byte, 0..=8),
            any::<bool>(),
            0usize..=8,
        )
            .prop_map(|(id, data, is_remote, dlc)| {
                if is_remote {
                    remote(id, dlc)
                } else {
                    CanFrame::new(id, &data).expect("<= 8 bytes")
                }
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        #[test]
        fn count_between_unstuffed_and_bound(f in arb_frame()) {
            let n = stuffed_bit_count(&f);
            let data_len = Frame::data(&f).len();
            let base = if f.is_extended() { 64 } else { 44 } + 8 * data_len as u32;
            prop_assert_eq!(unstuffed_bit_count(&f), base);
            prop_assert!(base <= n && n <= max_bits_bound(data_len, f.is_extended()));
            prop_assert_eq!(n as usize, wire_bits(&f).as_slice().len());
        }

        /// Independent destuffer: no six equal bits in the stuffed region; removing the bit after
        /// every run of five gives back fields that decode to the frame and a matching CRC.
        #[test]
        fn destuff_round_trip(f in arb_frame()) {
            let wire = wire_bits(&f);
            let region = wire.stuffed_region();
            let mut raw = Vec::new();
            let (mut prev, mut run, mut stuff_next) = (None, 0, false);
            for &b in region {
                if stuff_next {
                    prop_assert_ne!(Some(b), prev, "stuff bit must be complementary");
                    (prev, run, stuff_next) = (Some(b), 1, false);
                    continue;
                }
                raw.push(b);
                if Some(b) == prev { run += 1 } else { (prev, run) = (Some(b), 1) }
                stuff_next = run == 5;
            }
            prop_assert!(!stuff_next, "region ends with a run of 5 and no stuff bit");
            prop_assert!(region.windows(6).all(|w| w.iter().any(|&b| b != w[0])));
            let field = |from: usize, width: usize| {
                raw[from..from + width].iter().fold(0u32, |acc, &b| acc << 1 | u32::from(b))
            };
            let (id, ctrl) = if f.is_extended() {
                prop_assert_eq!(field(12, 2), 0b11);
                (field(1, 11) << 18 | field(14, 18), 32)
            } else {
                (field(1, 11), 12)
            };
            prop_assert_eq!(id, f.raw_id());
            prop_assert_eq!(field(ctrl, 1) == 1, f.is_remote_frame());
            prop_assert_eq!(field(ctrl + 3, 4) as usize, f.dlc());
            let data_end = ctrl + 7 + 8 * Frame::data(&f).len();
            let data: Vec<u8> = (ctrl + 7..data_end).step_by(8).map(|p| field(p, 8) as u8).collect();
            prop_assert_eq!(&data[..], Frame::data(&f));
            prop_assert_eq!(raw.len(), data_end + 15);
            prop_assert_eq!(field(data_end, 15) as u16, crc15(&raw[..data_end]));
            prop_assert!(wire.as_slice()[region.len()..].iter().all(|&b| b));
        }
    }
}

/// A small direct-mapped cache of [`stuffed_bit_count`], keyed by everything that determines it
/// (id, id format, remote flag, DLC, data). Rig traffic repeats itself (a constant setpoint, a
/// settled sensor code, cycling heartbeat counters), so most lookups hit; a hit returns exactly
/// what the computation would, so the cache changes speed only, never a result.
#[derive(Clone, Debug)]
pub struct BitCountCache {
    entries: Box<[(u128, u32); BitCountCache::SIZE]>,
}

impl Default for BitCountCache {
    fn default() -> Self {
        // u128::MAX is no frame's key (bits 104.. of a key are always zero).
        BitCountCache {
            entries: Box::new([(u128::MAX, 0); BitCountCache::SIZE]),
        }
    }
}

impl BitCountCache {
    const SIZE: usize = 64;

    /// The key of `frame`: raw id (29 bits), extended flag, remote flag, DLC, data bytes.
    #[inline]
    fn key(frame: &CanFrame) -> u128 {
        // The full 8-byte buffer is zero past the DLC (and for remote frames), so it keys the
        // data without a copy.
        u128::from(frame.raw_id())
            | u128::from(frame.is_extended()) << 29
            | u128::from(frame.is_remote_frame()) << 30
            | (frame.dlc() as u128) << 32
            | u128::from(u64::from_le_bytes(*frame.raw_data())) << 40
    }

    /// [`stuffed_bit_count`] of `frame`, from the cache when it holds it.
    #[inline]
    pub fn get(&mut self, frame: &CanFrame) -> u32 {
        let key = Self::key(frame);
        let h = ((key as u64) ^ ((key >> 64) as u64)).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        let slot = &mut self.entries[(h >> 58) as usize];
        if slot.0 != key {
            *slot = (key, stuffed_bit_count(frame));
        }
        slot.1
    }
}

#[cfg(test)]
mod cache_tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The cache returns exactly the computed count, for repeated and colliding frames.
        #[test]
        fn cache_equals_the_computation(frames in proptest::collection::vec((0u16..0x800, proptest::collection::vec(any::<u8>(), 0..=8)), 1..200)) {
            let mut cache = BitCountCache::default();
            for _ in 0..2 {
                for (id, data) in &frames {
                    let f = CanFrame::standard(*id, data).expect("valid frame");
                    prop_assert_eq!(cache.get(&f), stuffed_bit_count(&f));
                }
            }
        }
    }

    #[test]
    fn remote_and_extended_frames_do_not_collide_with_data_frames() {
        let mut cache = BitCountCache::default();
        let data = CanFrame::standard(0x123, &[]).expect("frame");
        let remote =
            <CanFrame as Frame>::new_remote(hilbench_core::StandardId::new(0x123).expect("id"), 0)
                .expect("frame");
        let ext =
            CanFrame::new(hilbench_core::ExtendedId::new(0x123).expect("id"), &[]).expect("frame");
        for f in [data, remote, ext, data, remote, ext] {
            assert_eq!(cache.get(&f), stuffed_bit_count(&f));
        }
    }
}
