//! The bit timing CNF1–3 give (DS20001801 section 5).

/// The bit timing CNF1–3 give at an oscillator frequency (DS section 5).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct BitTiming {
    /// Baud rate prescaler BRP + 1.
    pub brp: u32,
    /// Synchronisation jump width, TQ.
    pub sjw: u32,
    /// Propagation segment, TQ.
    pub prop: u32,
    /// Phase segment 1, TQ.
    pub ps1: u32,
    /// Phase segment 2, TQ.
    pub ps2: u32,
    /// Oscillator, Hz.
    pub osc_hz: u32,
}

impl BitTiming {
    /// From the three registers: TQ = 2·(BRP+1)/F_osc (DS Equation 5-1).
    pub fn from_cnf(osc_hz: u32, cnf1: u8, cnf2: u8, cnf3: u8) -> BitTiming {
        let ps1 = u32::from((cnf2 >> 3) & 7) + 1;
        let ps2 = if cnf2 & 0x80 != 0 {
            u32::from(cnf3 & 7) + 1
        } else {
            // BTLMODE = 0: PS2 is the greater of PS1 and the information processing time.
            ps1.max(2)
        };
        BitTiming {
            brp: u32::from(cnf1 & 0x3F) + 1,
            sjw: u32::from(cnf1 >> 6) + 1,
            prop: u32::from(cnf2 & 7) + 1,
            ps1,
            ps2,
            osc_hz,
        }
    }

    /// Time quanta per bit: SyncSeg (1) + PropSeg + PS1 + PS2.
    pub fn tq_per_bit(&self) -> u32 {
        1 + self.prop + self.ps1 + self.ps2
    }

    /// The bit rate, bit/s.
    pub fn bitrate_bps(&self) -> f64 {
        f64::from(self.osc_hz) / (2.0 * f64::from(self.brp) * f64::from(self.tq_per_bit()))
    }

    /// The rules of DS 5.3 that the settings break, in words (empty: none).
    pub fn violations(&self) -> Vec<String> {
        let mut v = Vec::new();
        if self.prop + self.ps1 < self.ps2 {
            v.push(format!(
                "PropSeg + PS1 = {} TQ < PS2 = {} TQ",
                self.prop + self.ps1,
                self.ps2
            ));
        }
        if self.prop + self.ps1 < 2 {
            v.push("PropSeg + PS1 < T_DELAY (2 TQ)".into());
        }
        if self.ps2 <= self.sjw {
            v.push(format!(
                "PS2 = {} TQ is not above SJW = {} TQ",
                self.ps2, self.sjw
            ));
        }
        v
    }

    /// `500000 bit/s (BRP 1, 16 TQ: 1+1+7+7, SJW 1, 16 MHz)`.
    pub fn describe(&self) -> String {
        format!(
            "{:.0} bit/s (BRP {}, {} TQ: 1+{}+{}+{}, SJW {}, {} MHz crystal)",
            self.bitrate_bps(),
            self.brp,
            self.tq_per_bit(),
            self.prop,
            self.ps1,
            self.ps2,
            self.sjw,
            f64::from(self.osc_hz) / 1e6
        )
    }
}

/// The most two nodes' bit rates may differ and still communicate: DS 5.4's maximum
/// node-to-node oscillator variation.
pub const MAX_BITRATE_MISMATCH: f64 = 0.017;

/// Bits of a failed attempt on a mismatched bus: SOF, 11-bit id and RTR (13), the error frame
/// (14: 6-bit flag and 8-bit delimiter), intermission (3). See the module's simplifications.
pub const FAILED_ATTEMPT_BITS: u64 = 13 + 14 + 3;
