//! The MCP2515's instructions, register map and bit names (DS20001801, Tables 11-1 and
//! 12-1, Registers 3-1 to 10-2), and which register bits the MCU may write.

use hilbench_core::Id;

/// SPI instructions (DS Table 12-1).
pub mod op {
    /// RESET: registers to their reset values, configuration mode.
    pub const RESET: u8 = 0xC0;
    /// READ: address, then data out with auto-increment.
    pub const READ: u8 = 0x03;
    /// WRITE: address, then data in with auto-increment.
    pub const WRITE: u8 = 0x02;
    /// READ RX BUFFER `0b1001_0nm0`: n = buffer, m = from D0 instead of SIDH.
    pub const READ_RX: u8 = 0x90;
    /// LOAD TX BUFFER `0b0100_0abc`: abc = 2·buffer + (from D0).
    pub const LOAD_TX: u8 = 0x40;
    /// RTS `0b1000_0nnn`: request to send TXBn for each bit n set.
    pub const RTS: u8 = 0x80;
    /// READ STATUS.
    pub const READ_STATUS: u8 = 0xA0;
    /// RX STATUS.
    pub const RX_STATUS: u8 = 0xB0;
    /// BIT MODIFY: address, mask, data.
    pub const BIT_MODIFY: u8 = 0x05;
}

/// Register addresses (DS Table 11-1).
pub mod reg {
    /// Filter 0 (then 1, 2 at +4, +8; 3, 4, 5 at 0x10, 0x14, 0x18): SIDH, SIDL, EID8, EID0.
    pub const RXF0SIDH: u8 = 0x00;
    /// Filter 3.
    pub const RXF3SIDH: u8 = 0x10;
    /// RX0BF/RX1BF pin control.
    pub const BFPCTRL: u8 = 0x0C;
    /// TXnRTS pin control.
    pub const TXRTSCTRL: u8 = 0x0D;
    /// Status (mirrored at every 0xXE).
    pub const CANSTAT: u8 = 0x0E;
    /// Control (mirrored at every 0xXF).
    pub const CANCTRL: u8 = 0x0F;
    /// Transmit error counter.
    pub const TEC: u8 = 0x1C;
    /// Receive error counter.
    pub const REC: u8 = 0x1D;
    /// Mask 0 (mask 1 at 0x24).
    pub const RXM0SIDH: u8 = 0x20;
    /// Mask 1.
    pub const RXM1SIDH: u8 = 0x24;
    /// PHSEG2, WAKFIL, SOF.
    pub const CNF3: u8 = 0x28;
    /// PRSEG, PHSEG1, SAM, BTLMODE.
    pub const CNF2: u8 = 0x29;
    /// BRP, SJW.
    pub const CNF1: u8 = 0x2A;
    /// Interrupt enables.
    pub const CANINTE: u8 = 0x2B;
    /// Interrupt flags.
    pub const CANINTF: u8 = 0x2C;
    /// Error flags.
    pub const EFLG: u8 = 0x2D;
    /// Transmit buffer 0 control (1 at 0x40, 2 at 0x50); SIDH at +1 … D7 at +13.
    pub const TXB0CTRL: u8 = 0x30;
    /// Receive buffer 0 control (1 at 0x70); SIDH at +1 … D7 at +13.
    pub const RXB0CTRL: u8 = 0x60;
    /// Receive buffer 1 control.
    pub const RXB1CTRL: u8 = 0x70;
}

/// CANINTF / CANINTE bits.
pub mod int {
    /// RXB0 full.
    pub const RX0: u8 = 1 << 0;
    /// RXB1 full.
    pub const RX1: u8 = 1 << 1;
    /// TXB0 sent.
    pub const TX0: u8 = 1 << 2;
    /// TXB1 sent.
    pub const TX1: u8 = 1 << 3;
    /// TXB2 sent.
    pub const TX2: u8 = 1 << 4;
    /// An EFLG condition set.
    pub const ERR: u8 = 1 << 5;
    /// Bus activity woke the device.
    pub const WAK: u8 = 1 << 6;
    /// A message error during a transmission or reception.
    pub const MERR: u8 = 1 << 7;
}

/// EFLG bits.
pub mod eflg {
    /// TEC or REC ≥ 96.
    pub const EWARN: u8 = 1 << 0;
    /// REC ≥ 96.
    pub const RXWAR: u8 = 1 << 1;
    /// TEC ≥ 96.
    pub const TXWAR: u8 = 1 << 2;
    /// REC ≥ 128: receive error-passive.
    pub const RXEP: u8 = 1 << 3;
    /// TEC ≥ 128: transmit error-passive.
    pub const TXEP: u8 = 1 << 4;
    /// TEC > 255: bus-off.
    pub const TXBO: u8 = 1 << 5;
    /// A message arrived for RXB0 while it was full.
    pub const RX0OVR: u8 = 1 << 6;
    /// A message arrived for RXB1 while it was full.
    pub const RX1OVR: u8 = 1 << 7;
}

/// TXBnCTRL bits.
pub mod txctrl {
    /// Aborted by ABAT.
    pub const ABTF: u8 = 1 << 6;
    /// Lost arbitration.
    pub const MLOA: u8 = 1 << 5;
    /// A bus error during the transmission.
    pub const TXERR: u8 = 1 << 4;
    /// Transmission requested.
    pub const TXREQ: u8 = 1 << 3;
}

/// Operating modes (CANCTRL.REQOP / CANSTAT.OPMOD, bits 7:5).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Mode {
    /// 000.
    Normal,
    /// 001.
    Sleep,
    /// 010.
    Loopback,
    /// 011.
    ListenOnly,
    /// 100 (and the reserved 101–111, which the DS says not to use).
    Configuration,
}

impl Mode {
    pub(super) fn from_bits(b: u8) -> Mode {
        match b >> 5 {
            0 => Mode::Normal,
            1 => Mode::Sleep,
            2 => Mode::Loopback,
            3 => Mode::ListenOnly,
            _ => Mode::Configuration,
        }
    }

    pub(super) fn bits(self) -> u8 {
        (match self {
            Mode::Normal => 0,
            Mode::Sleep => 1,
            Mode::Loopback => 2,
            Mode::ListenOnly => 3,
            Mode::Configuration => 4,
        }) << 5
    }
}

/// Registers that BIT MODIFY can change bit by bit (DS Table 11-1, shaded); on the others the
/// mask is 0xFF.
pub(super) fn bit_modifiable(a: u8) -> bool {
    matches!(
        a,
        reg::BFPCTRL
            | reg::TXRTSCTRL
            | reg::CNF3
            | reg::CNF2
            | reg::CNF1
            | reg::CANINTE
            | reg::CANINTF
            | reg::EFLG
            | 0x30
            | 0x40
            | 0x50
            | reg::RXB0CTRL
            | reg::RXB1CTRL
    ) || a & 0x0F == 0x0F
}

/// Registers writable only in configuration mode (DS 10.1): CNF1–3, TXRTSCTRL, filters, masks.
pub(super) fn config_only(a: u8) -> bool {
    matches!(a, 0x00..=0x0B | 0x10..=0x1B | 0x20..=0x27)
        || matches!(a, reg::CNF3 | reg::CNF2 | reg::CNF1 | reg::TXRTSCTRL)
}

/// The bits of register `a` the MCU can write (the rest are read-only or unimplemented).
pub(super) fn writable_bits(a: u8) -> u8 {
    match a {
        _ if a & 0x0F == 0x0E => 0x00, // CANSTAT
        reg::TEC | reg::REC => 0x00,
        reg::EFLG => eflg::RX0OVR | eflg::RX1OVR,
        reg::TXRTSCTRL => 0x07,
        reg::BFPCTRL => 0x3F,
        reg::CNF3 => 0xC7,
        0x30 | 0x40 | 0x50 => txctrl::TXREQ | 0x03,
        // TXBnSIDL: bit 4 and bit 2 unimplemented; TXBnDLC: RTR and DLC.
        0x32 | 0x42 | 0x52 => 0xEB,
        0x35 | 0x45 | 0x55 => 0x4F,
        reg::RXB0CTRL => 0x64,
        reg::RXB1CTRL => 0x60,
        // Receive buffers are read-only.
        0x61..=0x6D | 0x71..=0x7D => 0x00,
        // Filter and mask SIDL: bit 4 (and bit 2) unimplemented; bit 3 EXIDE only in filters.
        0x01 | 0x05 | 0x09 | 0x11 | 0x15 | 0x19 => 0xEB,
        0x21 | 0x25 => 0xE3,
        _ => 0xFF,
    }
}

/// The standard/extended id in the SIDH, SIDL, EID8, EID0 layout (TX buffers and filters).
pub(super) fn id_regs(id: Id) -> [u8; 4] {
    match id {
        Id::Standard(s) => {
            let r = s.as_raw();
            [(r >> 3) as u8, ((r & 7) << 5) as u8, 0, 0]
        }
        Id::Extended(e) => {
            let r = e.as_raw();
            let sid = r >> 18;
            [
                (sid >> 3) as u8,
                (((sid & 7) << 5) as u8) | 0x08 | ((r >> 16) & 3) as u8,
                (r >> 8) as u8,
                r as u8,
            ]
        }
    }
}

/// The 11-bit SID and 18-bit EID in SIDH, SIDL, EID8, EID0.
pub(super) fn sid_eid(r: &[u8]) -> (u32, u32) {
    let sid = (u32::from(r[0]) << 3) | u32::from(r[1] >> 5);
    let eid = (u32::from(r[1] & 3) << 16) | (u32::from(r[2]) << 8) | u32::from(r[3]);
    (sid, eid)
}
