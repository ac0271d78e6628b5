//! One signal: its DBC description, its precomputed bit layout, and the raw <-> physical and
//! raw <-> bytes conversions.
//!
//! # How a layout becomes a shift and a mask
//!
//! Both byte orders number the bits of the 8 data bytes the same way: bit `n` is bit
//! `n % 8` (0 = least significant) of byte `n / 8`. They differ in which bit `start_bit` names and
//! in which direction the signal runs from there.
//!
//! * **Intel** (`@1`, little endian): `start_bit` is the signal's least significant bit and the
//!   signal runs up through bit numbers `start_bit, start_bit + 1, …`. Reading the 8 bytes as one
//!   little-endian `u64`, bit `n` is exactly bit `n` of that word, so the signal is
//!   `(word >> start_bit) & mask`.
//! * **Motorola** (`@0`, big endian): `start_bit` is the signal's most significant bit; the next
//!   less significant bits go *down* within the byte, and after bit 0 of byte `k` continue at bit
//!   7 of byte `k + 1` (the "sawtooth"). Reading the 8 bytes as one big-endian `u64` (byte 0 is the
//!   top byte), bit `n` sits at word position `p(n) = (7 - n / 8) * 8 + n % 8`, and each sawtooth
//!   step is exactly one position down in that word. So the signal is a contiguous run of bits
//!   whose most significant bit is at `p(start_bit)`: `(word >> (p(start_bit) - size + 1)) & mask`.
//!
//! A private `Layout` holds the resulting shift, mask and word choice, computed once when the signal is
//! built; [`SignalDef::insert`] and [`SignalDef::extract`] are then a byte swap (at most), a shift
//! and a mask, with no branches on the layout beyond the word choice and no allocation.

use super::error::{EncodeError, LayoutError};

/// The bit order of a signal, as the DBC `@1` / `@0` marker says.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum ByteOrder {
    /// Intel, `@1`: `start_bit` is the least significant bit.
    LittleEndian,
    /// Motorola, `@0`: `start_bit` is the most significant bit, in sawtooth numbering.
    BigEndian,
}

/// `x.round_ties_even()` without a libm call.
///
/// The x86-64 baseline has no rounding instruction (SSE4.1 `roundsd` is not assumed: no
/// `target-cpu=native`), so `f64::round_ties_even` is a function call that dominated encoding.
/// Adding and subtracting 2^52 rounds instead: the sum's unit in the last place is 1, so the
/// hardware's default round-half-to-even does the work, exactly. Values of magnitude 2^52 or more
/// are integers already, and NaN and infinities pass through unchanged.
#[inline]
pub(super) fn round_ties_even(x: f64) -> f64 {
    const TWO_52: f64 = 4_503_599_627_370_496.0;
    if x.abs() < TWO_52 {
        let c = TWO_52.copysign(x);
        // copysign keeps the sign of a result that rounds to zero (-0.4 -> -0.0), as
        // round_ties_even does.
        ((x + c) - c).copysign(x)
    } else {
        x
    }
}

/// The precomputed packing of one signal. See the module docs for the derivation.
#[derive(Copy, Clone, Debug, PartialEq)]
struct Layout {
    /// Read the data as a big-endian word (Motorola) rather than a little-endian one (Intel).
    big_endian: bool,
    /// Position of the signal's least significant bit in that word.
    shift: u32,
    /// `size` low bits set.
    mask: u64,
    /// The bits the signal occupies, in the *little-endian* word, whatever its byte order; used to
    /// check overlaps and the DLC.
    occupied_le: u64,
    /// Smallest raw integer the bit width allows (0 or `-2^(size-1)`), as `f64`.
    raw_lo: f64,
    /// One past the largest raw integer the bit width allows (`2^size` or `2^(size-1)`), as `f64`
    /// (a power of two, so exact even for 64 bits).
    raw_end: f64,
    /// `64 - size` when signed, else 0: shifting a masked raw value left then arithmetic-right
    /// by this sign-extends it (or, unsigned, leaves it alone) as an `i64`.
    sign_shift: u32,
    /// Unsigned and 64 bits wide: the one case whose raw values do not all fit an `i64`. Every
    /// other case converts through `i64`, which is one instruction on x86-64 where `u64 <-> f64`
    /// is several.
    wide_unsigned: bool,
}

impl Layout {
    fn new(
        start_bit: u16,
        size: u8,
        byte_order: ByteOrder,
        signed: bool,
    ) -> Result<Self, LayoutError> {
        let outside = || LayoutError::OutsideFrame {
            start_bit,
            size,
            byte_order,
        };
        if size == 0 {
            return Err(LayoutError::ZeroSize);
        }
        if size > 64 {
            return Err(LayoutError::TooWide { size });
        }
        if start_bit >= 64 {
            return Err(outside());
        }
        let size32 = u32::from(size);
        let start = u32::from(start_bit);
        let mask = if size == 64 {
            u64::MAX
        } else {
            (1u64 << size32) - 1
        };
        let (big_endian, shift) = match byte_order {
            ByteOrder::LittleEndian => {
                if start + size32 > 64 {
                    return Err(outside());
                }
                (false, start)
            }
            ByteOrder::BigEndian => {
                let msb = (7 - start / 8) * 8 + start % 8;
                // The least significant bit is size-1 positions below the most significant one.
                let lsb = (msb + 1).checked_sub(size32).ok_or_else(outside)?;
                (true, lsb)
            }
        };
        let in_word = mask << shift;
        let occupied_le = if big_endian {
            in_word.swap_bytes()
        } else {
            in_word
        };
        let (raw_lo, raw_end) = if signed {
            let half = 2f64.powi(i32::from(size) - 1);
            (-half, half)
        } else {
            (0.0, 2f64.powi(i32::from(size)))
        };
        Ok(Layout {
            big_endian,
            shift,
            mask,
            occupied_le,
            raw_lo,
            raw_end,
            sign_shift: if signed { 64 - size32 } else { 0 },
            wide_unsigned: !signed && size == 64,
        })
    }
}

/// A signal of a message, as the DBC `SG_` line describes it, plus its precomputed packing.
///
/// The public fields describe the signal; the packing is computed from them when the signal is
/// built ([`SignalDef::new`], [`SignalDef::with_scaling`]) and is what [`SignalDef::insert`] and
/// friends use. Treat the fields as read-only: changing `start_bit`, `size`, `byte_order`,
/// `signed`, `factor` or `offset` afterwards does not re-layout the signal (build a new one).
#[derive(Clone, Debug, PartialEq)]
pub struct SignalDef {
    /// Signal name, unique within its message.
    pub name: String,
    /// DBC start bit: the least significant bit (Intel) or the most significant bit in sawtooth
    /// numbering (Motorola).
    pub start_bit: u16,
    /// Width in bits, 1..=64.
    pub size: u8,
    /// Intel or Motorola.
    pub byte_order: ByteOrder,
    /// Two's complement raw value (`-` in the DBC) rather than unsigned (`+`).
    pub signed: bool,
    /// physical = raw * factor + offset. Finite and non-zero.
    pub factor: f64,
    /// physical = raw * factor + offset. Finite.
    pub offset: f64,
    /// DBC minimum (physical). Enforced on encode only when `min < max`.
    pub min: f64,
    /// DBC maximum (physical). Enforced on encode only when `min < max`.
    pub max: f64,
    /// Unit, possibly empty.
    pub unit: String,
    /// Receiving nodes (the `Vector__XXX` placeholder is dropped).
    pub receivers: Vec<String>,
    /// The names of raw values (`VAL_` in the DBC, e.g. `1 "following_error"`), in file order;
    /// empty when the DBC names none.
    pub value_names: Vec<(i64, String)>,
    layout: Layout,
}

impl SignalDef {
    /// A signal with factor 1, offset 0, no physical range (`[0|0]`), no unit and no receivers.
    ///
    /// Fails if `size` is not 1..=64 or the bits do not fit in 8 bytes.
    pub fn new(
        name: impl Into<String>,
        start_bit: u16,
        size: u8,
        byte_order: ByteOrder,
        signed: bool,
    ) -> Result<Self, LayoutError> {
        Ok(SignalDef {
            name: name.into(),
            start_bit,
            size,
            byte_order,
            signed,
            factor: 1.0,
            offset: 0.0,
            min: 0.0,
            max: 0.0,
            unit: String::new(),
            receivers: Vec::new(),
            value_names: Vec::new(),
            layout: Layout::new(start_bit, size, byte_order, signed)?,
        })
    }

    /// Sets factor and offset; fails unless both are finite and the factor is not zero.
    pub fn with_scaling(mut self, factor: f64, offset: f64) -> Result<Self, LayoutError> {
        if !factor.is_finite() || factor == 0.0 {
            return Err(LayoutError::BadFactor { factor });
        }
        if !offset.is_finite() {
            return Err(LayoutError::BadOffset { offset });
        }
        self.factor = factor;
        self.offset = offset;
        Ok(self)
    }

    /// Sets the DBC physical range `[min|max]` (enforced on encode only when `min < max`).
    pub fn with_range(mut self, min: f64, max: f64) -> Self {
        self.min = min;
        self.max = max;
        self
    }

    /// Sets the unit.
    pub fn with_unit(mut self, unit: impl Into<String>) -> Self {
        self.unit = unit.into();
        self
    }

    /// Sets the receiving nodes.
    pub fn with_receivers(mut self, receivers: Vec<String>) -> Self {
        self.receivers = receivers;
        self
    }

    /// Sets the names of raw values (`VAL_`).
    pub fn with_value_names(mut self, names: Vec<(i64, String)>) -> Self {
        self.value_names = names;
        self
    }

    /// The DBC's name for a physical value, if it is a named raw value: `value` is turned back
    /// into its raw integer (`(value − offset) / factor`), which must be whole.
    pub fn value_name(&self, value: f64) -> Option<&str> {
        let raw = (value - self.offset) / self.factor;
        if !raw.is_finite() || raw.fract() != 0.0 {
            return None;
        }
        self.value_names
            .iter()
            .find(|(r, _)| *r as f64 == raw)
            .map(|(_, n)| n.as_str())
    }

    /// The bits this signal occupies in the little-endian reading of the 8 data bytes (bit `n` of
    /// the result is bit `n % 8` of byte `n / 8`).
    pub fn occupied_bits(&self) -> u64 {
        self.layout.occupied_le
    }

    /// Number of data bytes needed to hold this signal (1..=8).
    pub fn bytes_needed(&self) -> u8 {
        // occupied_le is never 0 (size >= 1); the highest set bit gives the last byte used.
        let top_bit = 63 - self.layout.occupied_le.leading_zeros();
        (top_bit / 8 + 1) as u8
    }

    /// The physical range [`SignalDef::encode_raw`] accepts: the DBC `[min|max]` when
    /// `min < max`, else what the bit width allows after scaling. (When the DBC range is used,
    /// the value must also fit the bit width.)
    pub fn physical_range(&self) -> (f64, f64) {
        if self.min < self.max {
            (self.min, self.max)
        } else {
            self.width_range()
        }
    }

    /// Physical values of the smallest and largest raw integers the bit width allows.
    fn width_range(&self) -> (f64, f64) {
        let a = self.layout.raw_lo * self.factor + self.offset;
        let b = (self.layout.raw_end - 1.0) * self.factor + self.offset;
        if a <= b {
            (a, b)
        } else {
            (b, a)
        }
    }

    /// Physical value to raw bits: `round((value - offset) / factor)` (ties to even, as
    /// cantools/Python do), as two's complement in `size` bits when signed.
    ///
    /// Fails on NaN or infinity, on a value outside the DBC `[min|max]` when `min < max` (with a
    /// tolerance of `|factor| * 1e-6`, as cantools, so that a decoded value always re-encodes), and
    /// on a raw value the bit width cannot hold.
    #[inline]
    pub fn encode_raw(&self, value: f64) -> Result<u64, EncodeError> {
        if !value.is_finite() {
            return Err(EncodeError::NotFinite {
                signal: self.name.clone(),
            });
        }
        if self.min < self.max {
            let tol = self.factor.abs() * 1e-6;
            if value < self.min - tol || value > self.max + tol {
                return Err(self.out_of_range(value, self.min, self.max));
            }
        }
        let raw = round_ties_even((value - self.offset) / self.factor);
        // Written so that NaN (from an overflowing division) fails too.
        if !(raw >= self.layout.raw_lo && raw < self.layout.raw_end) {
            let (min, max) = self.width_range();
            return Err(self.out_of_range(value, min, max));
        }
        // In range, so the conversion is exact; a negative value becomes its two's complement
        // bits, cut to `size`.
        Ok(if self.layout.wide_unsigned {
            raw as u64
        } else {
            ((raw as i64) as u64) & self.layout.mask
        })
    }

    #[cold]
    fn out_of_range(&self, value: f64, min: f64, max: f64) -> EncodeError {
        EncodeError::OutOfRange {
            signal: self.name.clone(),
            value,
            min,
            max,
        }
    }

    /// Raw bits to physical value: `raw * factor + offset`, with `raw` sign-extended from `size`
    /// bits when signed. Bits of `raw` above `size` are ignored.
    #[inline]
    pub fn decode_raw(&self, raw: u64) -> f64 {
        let l = &self.layout;
        let raw = raw & l.mask;
        let n = if l.wide_unsigned {
            raw as f64
        } else {
            (((raw << l.sign_shift) as i64) >> l.sign_shift) as f64
        };
        n * self.factor + self.offset
    }

    /// Writes the low `size` bits of `raw` into the signal's bits of `data`, leaving every other
    /// bit unchanged.
    #[inline]
    pub fn insert(&self, raw: u64, data: &mut [u8; 8]) {
        let l = &self.layout;
        let field = l.mask << l.shift;
        let bits = (raw & l.mask) << l.shift;
        if l.big_endian {
            let word = u64::from_be_bytes(*data);
            *data = ((word & !field) | bits).to_be_bytes();
        } else {
            let word = u64::from_le_bytes(*data);
            *data = ((word & !field) | bits).to_le_bytes();
        }
    }

    /// Reads the signal's raw bits out of `data` (unsigned, in the low `size` bits).
    #[inline]
    pub fn extract(&self, data: &[u8; 8]) -> u64 {
        let l = &self.layout;
        let word = if l.big_endian {
            u64::from_be_bytes(*data)
        } else {
            u64::from_le_bytes(*data)
        };
        (word >> l.shift) & l.mask
    }

    /// `raw` positioned in the little-endian word (for a Motorola signal, in the big-endian word).
    /// The message codec ORs these together, then combines the two words once per frame.
    #[inline]
    pub(super) fn place(&self, raw: u64) -> (bool, u64) {
        let l = &self.layout;
        (l.big_endian, (raw & l.mask) << l.shift)
    }

    /// Reads the raw bits given both readings of the data (little-endian and big-endian words).
    #[inline]
    pub(super) fn extract_words(&self, le: u64, be: u64) -> u64 {
        let l = &self.layout;
        let word = if l.big_endian { be } else { le };
        (word >> l.shift) & l.mask
    }
}
