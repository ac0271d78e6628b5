//! A register-level model of the Microchip MCP2515 stand-alone CAN controller (datasheet
//! DS20001801, here "DS"), the controller of the common Arduino CAN shields, as firmware sees it
//! over SPI. Pure Rust and sans-I/O: the simulated MCU feeds it chip-select edges and SPI bytes
//! (each answered with the byte shifted out at the same time), the adapter feeds it the frames
//! that came off the simulated bus and collects the frames it puts on the bus. Time is the
//! caller's ([`SimTime`]); nothing here reads a clock.
//!
//! What is modelled, by DS section:
//!
//! - **SPI instructions** (12): RESET, READ, WRITE, READ RX BUFFER, LOAD TX BUFFER, RTS, READ
//!   STATUS, RX STATUS, BIT MODIFY, byte by byte between CS falling and rising. READ and WRITE
//!   auto-increment the address (past 0x7F, the last register, it wraps to 0x00: the DS
//!   says only that any number of consecutive registers can be read, so this is a choice); READ RX BUFFER clears its buffer's
//!   RXnIF when CS rises; READ STATUS and RX STATUS repeat their byte while CS stays low; BIT
//!   MODIFY on a register that is not bit-modifiable is a byte write (mask forced to 0xFF).
//! - **Modes** (10): configuration after reset (CANSTAT = 0x80, CANCTRL = 0x87); normal,
//!   sleep, loopback, listen-only by CANCTRL.REQOP, entered when no frame is on the wire.
//!   CNF1–3, TXRTSCTRL, filters and masks are writable in configuration mode only.
//! - **Bit timing** (5): TQ = 2·(BRP+1)/F_osc; bit = SyncSeg + PropSeg + PS1 + PS2 TQ; PS2
//!   from CNF3 when CNF2.BTLMODE is set, else max(PS1, IPT = 2 TQ); the rules of 5.3
//!   (PropSeg + PS1 ≥ PS2, PropSeg + PS1 ≥ T_DELAY = 2 TQ, PS2 > SJW) checked.
//! - **Transmit** (3): three buffers, TXREQ by RTS or by writing TXBnCTRL, priority TXP then the
//!   higher buffer number, TXnIF on success, one-shot mode, ABAT.
//! - **Receive** (4): acceptance through masks RXM0/1 and filters RXF0–5 for standard ids (the
//!   EID bits then filter the first two data bytes, 4.5) and extended ids, RXB0 before RXB1,
//!   rollover (BUKT), RXnIF, overflow (EFLG.RX0OVR/RX1OVR, ERRIF), RXM = 11 (filters off).
//! - **Errors** (6): TEC and REC, EFLG's warning, error-passive and bus-off bits, ERRIF when
//!   one sets, MERRF and TXBnCTRL.TXERR on a failed attempt.
//! - **Interrupts** (7): the INT pin is low while CANINTE & CANINTF ≠ 0; CANSTAT.ICOD.
//!
//! Simplifications (each a choice about time, not about what the registers hold):
//!
//! - A frame goes on the wire when its request is made, as if the bus were idle; it completes
//!   (TXREQ clears, TXnIF sets) one unstuffed frame length later at the controller's bit rate.
//!   The simulated bus then arbitrates and times the same frame again on its own wire, so what
//!   the plant sees is the bus's timing; only the controller's view of "sent" ignores the
//!   others' traffic. Nothing is ever lost in arbitration (MLOA stays clear).
//! - A controller whose bit rate differs from the bus's by more than the 1.7 % node-to-node
//!   oscillator variation of DS 5.4 cannot talk to it: each attempt is destroyed after its
//!   arbitration field (13 bits) by the others' error frame (14 bits) and 3 bits of
//!   intermission, TEC += 8, then retransmitted until bus-off (TEC > 255). Bus-off lasts until
//!   a RESET (the DS's recovery after 128 × 11 recessive bits would only fail again). Frames
//!   from the bus are then not received (REC += 1 each). The adapter reports the failed
//!   attempts as error frames (`Controller::error_frames`, counted in the trial's bus
//!   summary), but they take no time on the simulated bus; that the mismatched node's own error
//!   flags would also destroy the others' frames is not modelled.
//! - Wake-up from sleep: a frame from the bus sets WAKIF and the controller enters listen-only
//!   mode (DS 10.2); the frame that woke it is lost.
//! - Standard-id data-byte filtering ignores the mask bits of bytes the frame does not have.
//! - RXM = 01 and 10 (reserved in DS20001801, "standard only" / "extended only" in older
//!   revisions) act as 00.

mod regs;
mod timing;

use regs::{bit_modifiable, config_only, id_regs, sid_eid, writable_bits};
pub use regs::{eflg, int, op, reg, txctrl, Mode};
pub use timing::{BitTiming, FAILED_ATTEMPT_BITS, MAX_BITRATE_MISMATCH};

use hilbench_core::can::id_from_raw;
use hilbench_core::{CanFrame, Frame, SimTime};

/// A frame the controller put on the bus.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Sent {
    /// The frame.
    pub frame: CanFrame,
    /// When its transmission started (its request, or the end of the previous frame).
    pub t: SimTime,
    /// Its transmit buffer, 0..=2.
    pub buffer: u8,
}

/// What became of a frame from the bus.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Received {
    /// Stored in RXB0 or RXB1.
    Buffer(u8),
    /// Accepted for a buffer that was full: EFLG.RXnOVR set, the frame lost.
    Overflow(u8),
    /// No filter accepted it.
    Filtered,
    /// Not receiving: configuration mode, loopback, or asleep (then it woke the device).
    NotListening,
    /// The controller's bit rate does not match the bus's: it saw only errors.
    BitRateMismatch,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq)]
enum Spi {
    /// CS high.
    Deselected,
    /// CS low, waiting for the instruction.
    Instruction,
    ReadAddr,
    Read(u8),
    WriteAddr,
    Write(u8),
    /// LOAD TX BUFFER: like WRITE, within TXB registers.
    Load(u8),
    /// READ RX BUFFER from address, of buffer n (its RXnIF clears at CS high).
    ReadRx(u8, u8),
    Status,
    RxStatus,
    ModifyAddr,
    ModifyMask(u8),
    ModifyData(u8, u8),
    /// The rest of the bytes until CS high are ignored.
    Ignore,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq)]
struct Flight {
    buffer: u8,
    end: SimTime,
    /// The attempt fails (bit-rate mismatch).
    fails: bool,
}

/// One MCP2515.
#[derive(Clone, Debug)]
pub struct Mcp2515 {
    regs: [u8; 128],
    osc_hz: u32,
    bus_bitrate: u32,
    spi: Spi,
    /// CS currently low.
    selected: bool,
    tec: u16,
    rec: u16,
    /// The filter that accepted each buffer's message (RX STATUS bits 2:0).
    filter_hit: [u8; 2],
    flight: Option<Flight>,
    sent: Vec<Sent>,
    loopback: Vec<CanFrame>,
    /// Failed attempts (error frames on the wire) since reset.
    error_frames: u64,
    /// Frames from the bus it could not receive for a bit-rate mismatch.
    unreadable: u64,
    /// SPI bytes exchanged while selected.
    spi_bytes: u64,
}

impl Mcp2515 {
    /// A controller just out of reset, on a crystal of `osc_hz`, wired to a bus of
    /// `bus_bitrate` bit/s.
    pub fn new(osc_hz: u32, bus_bitrate: u32) -> Mcp2515 {
        let mut m = Mcp2515 {
            regs: [0; 128],
            osc_hz,
            bus_bitrate,
            spi: Spi::Deselected,
            selected: false,
            tec: 0,
            rec: 0,
            filter_hit: [0; 2],
            flight: None,
            sent: Vec::new(),
            loopback: Vec::new(),
            error_frames: 0,
            unreadable: 0,
            spi_bytes: 0,
        };
        m.reset();
        m
    }

    /// The RESET instruction (and power-on): every register to its reset value.
    pub fn reset(&mut self) {
        self.regs = [0; 128];
        self.regs[usize::from(reg::CANCTRL)] = 0x87; // REQOP = configuration, CLKEN, CLKPRE = 8
        self.tec = 0;
        self.rec = 0;
        self.filter_hit = [0; 2];
        self.flight = None;
        self.loopback.clear();
        self.set_opmod(Mode::Configuration);
    }

    fn r(&self, a: u8) -> u8 {
        let a = a & 0x7F;
        match a & 0x0F {
            0x0E => self.regs[usize::from(reg::CANSTAT)],
            0x0F => self.regs[usize::from(reg::CANCTRL)],
            _ => match a {
                reg::TEC => self.tec.min(255) as u8,
                reg::REC => self.rec.min(255) as u8,
                _ => self.regs[usize::from(a)],
            },
        }
    }

    /// Register `a` as a READ would return it.
    pub fn read_register(&self, a: u8) -> u8 {
        self.r(a)
    }

    /// The operating mode (CANSTAT.OPMOD).
    pub fn mode(&self) -> Mode {
        Mode::from_bits(self.r(reg::CANSTAT))
    }

    fn set_opmod(&mut self, m: Mode) {
        let s = &mut self.regs[usize::from(reg::CANSTAT)];
        *s = (*s & 0x1F) | m.bits();
        self.update_icod();
    }

    /// The INT pin: low (true here) while an enabled interrupt flag is set.
    pub fn int_low(&self) -> bool {
        self.r(reg::CANINTE) & self.r(reg::CANINTF) != 0
    }

    fn update_icod(&mut self) {
        let pending = self.regs[usize::from(reg::CANINTE)] & self.regs[usize::from(reg::CANINTF)];
        // DS Register 10-2: error, wake-up, TXB0, TXB1, TXB2, RXB0, RXB1, in that priority.
        let order = [
            (int::ERR, 1),
            (int::WAK, 2),
            (int::TX0, 3),
            (int::TX1, 4),
            (int::TX2, 5),
            (int::RX0, 6),
            (int::RX1, 7),
        ];
        let code = order
            .iter()
            .find(|(bit, _)| pending & bit != 0)
            .map_or(0, |(_, c)| *c);
        let s = &mut self.regs[usize::from(reg::CANSTAT)];
        *s = (*s & 0xE0) | (code << 1);
    }

    fn set_flags(&mut self, bits: u8) {
        self.regs[usize::from(reg::CANINTF)] |= bits;
        self.update_icod();
    }

    /// The bit timing CNF1–3 give.
    pub fn bit_timing(&self) -> BitTiming {
        BitTiming::from_cnf(
            self.osc_hz,
            self.r(reg::CNF1),
            self.r(reg::CNF2),
            self.r(reg::CNF3),
        )
    }

    /// Whether the controller's bit timing lets it talk to the bus.
    pub fn matches_bus(&self) -> bool {
        let t = self.bit_timing();
        let rel = (t.bitrate_bps() / f64::from(self.bus_bitrate) - 1.0).abs();
        rel <= MAX_BITRATE_MISMATCH && t.violations().is_empty()
    }

    /// The bus's bit rate.
    pub fn bus_bitrate(&self) -> u32 {
        self.bus_bitrate
    }

    /// Transmit error counter (not capped at 255 as the register is).
    pub fn tec(&self) -> u16 {
        self.tec
    }

    /// Receive error counter.
    pub fn rec(&self) -> u16 {
        self.rec
    }

    /// Failed transmit attempts since power-on, each an error frame on the wire.
    pub fn error_frames(&self) -> u64 {
        self.error_frames
    }

    /// Frames from the bus it could not read (bit-rate mismatch).
    pub fn unreadable(&self) -> u64 {
        self.unreadable
    }

    /// SPI bytes exchanged with CS low.
    pub fn spi_bytes(&self) -> u64 {
        self.spi_bytes
    }

    /// Moves the frames put on the bus since the last call to `out`.
    pub fn take_sent(&mut self, out: &mut Vec<Sent>) {
        out.append(&mut self.sent);
    }

    /// The chip-select pin: `low` selects the device (an instruction follows), high ends the
    /// instruction.
    pub fn chip_select(&mut self, low: bool, t: SimTime) {
        self.advance(t);
        if low == self.selected {
            return;
        }
        self.selected = low;
        if low {
            self.spi = Spi::Instruction;
        } else {
            if let Spi::ReadRx(_, n) = self.spi {
                self.regs[usize::from(reg::CANINTF)] &= !(1 << n);
                self.update_icod();
            }
            self.spi = Spi::Deselected;
        }
    }

    /// One SPI byte at `t`: `mosi` from the MCU; returns the byte shifted out at the same time
    /// (0xFF while deselected: MISO floats, read as a pulled-up line).
    pub fn transfer(&mut self, mosi: u8, t: SimTime) -> u8 {
        self.advance(t);
        if !self.selected {
            return 0xFF;
        }
        self.spi_bytes += 1;
        let (miso, next) = match self.spi {
            Spi::Deselected => (0xFF, Spi::Deselected),
            Spi::Instruction => (0xFF, self.instruction(mosi, t)),
            Spi::ReadAddr => (0xFF, Spi::Read(mosi & 0x7F)),
            Spi::Read(a) => (self.r(a), Spi::Read((a + 1) & 0x7F)),
            Spi::WriteAddr => (0xFF, Spi::Write(mosi & 0x7F)),
            Spi::Write(a) => {
                self.write(a, mosi, 0xFF, t);
                (0xFF, Spi::Write((a + 1) & 0x7F))
            }
            Spi::Load(a) => {
                // LOAD TX BUFFER stays within the TX buffers' SIDH..D7 registers.
                if matches!(a & 0x0F, 0x01..=0x0D) && (0x30..=0x5F).contains(&a) {
                    self.write(a, mosi, 0xFF, t);
                }
                (0xFF, Spi::Load((a + 1) & 0x7F))
            }
            Spi::ReadRx(a, n) => (self.r(a), Spi::ReadRx((a + 1) & 0x7F, n)),
            Spi::Status => (self.read_status(), Spi::Status),
            Spi::RxStatus => (self.rx_status(), Spi::RxStatus),
            Spi::ModifyAddr => (0xFF, Spi::ModifyMask(mosi & 0x7F)),
            Spi::ModifyMask(a) => (0xFF, Spi::ModifyData(a, mosi)),
            Spi::ModifyData(a, mask) => {
                let mask = if bit_modifiable(a) { mask } else { 0xFF };
                self.write(a, mosi, mask, t);
                (0xFF, Spi::Ignore)
            }
            Spi::Ignore => (0xFF, Spi::Ignore),
        };
        self.spi = next;
        miso
    }

    fn instruction(&mut self, b: u8, t: SimTime) -> Spi {
        match b {
            op::RESET => {
                self.reset();
                Spi::Ignore
            }
            op::READ => Spi::ReadAddr,
            op::WRITE => Spi::WriteAddr,
            op::BIT_MODIFY => Spi::ModifyAddr,
            op::READ_STATUS => Spi::Status,
            op::RX_STATUS => Spi::RxStatus,
            _ if b & 0xF9 == op::READ_RX => {
                let n = (b >> 2) & 1;
                let from_data = b & 2 != 0;
                let base = if n == 0 { 0x61 } else { 0x71 };
                Spi::ReadRx(base + if from_data { 5 } else { 0 }, n)
            }
            _ if b & 0xF8 == op::LOAD_TX && b & 7 <= 5 => {
                let n = (b >> 1) & 3;
                Spi::Load(0x31 + 0x10 * n + if b & 1 != 0 { 5 } else { 0 })
            }
            _ if b & 0xF8 == op::RTS => {
                // All the requests first, then one arbitration among them.
                for n in 0..3u8 {
                    if b & (1 << n) != 0 {
                        self.request(n);
                    }
                }
                self.start_next(t);
                Spi::Ignore
            }
            _ => Spi::Ignore,
        }
    }

    /// READ STATUS (DS Figure 12-8): RX0IF, RX1IF, TXB0 TXREQ, TX0IF, TXB1 TXREQ, TX1IF, TXB2
    /// TXREQ, TX2IF, from bit 0 up.
    pub fn read_status(&self) -> u8 {
        let f = self.r(reg::CANINTF);
        let txreq = |n: u8| (self.r(0x30 + 0x10 * n) >> 3) & 1;
        (f & 1)
            | ((f >> 1) & 1) << 1
            | txreq(0) << 2
            | ((f >> 2) & 1) << 3
            | txreq(1) << 4
            | ((f >> 3) & 1) << 5
            | txreq(2) << 6
            | ((f >> 4) & 1) << 7
    }

    /// RX STATUS (DS Figure 12-9): bits 7:6 which buffers hold a message (bit 6 RXB0, bit 7
    /// RXB1), bits 4:3 its type (extended, remote), bits 2:0 the filter that matched (6, 7:
    /// RXF0, RXF1 rolled over into RXB1); for RXB0's message when both are full.
    pub fn rx_status(&self) -> u8 {
        let f = self.r(reg::CANINTF);
        let full = f & 3;
        let n: u8 = match full {
            0 => return 0,
            2 => 1,
            _ => 0,
        };
        let base = if n == 0 { 0x61u8 } else { 0x71 };
        let sidl = self.r(base + 1);
        let ext = sidl & 0x08 != 0;
        let remote = if ext {
            self.r(base + 4) & 0x40 != 0
        } else {
            sidl & 0x10 != 0
        };
        full << 6 | u8::from(ext) << 4 | u8::from(remote) << 3 | self.filter_hit[usize::from(n)]
    }

    /// A register write from the MCU (WRITE, LOAD TX BUFFER, BIT MODIFY with `mask`).
    fn write(&mut self, a: u8, v: u8, mask: u8, t: SimTime) {
        let a = a & 0x7F;
        if config_only(a) && self.mode() != Mode::Configuration {
            return;
        }
        // The mirrors of CANCTRL at every 0xXF are the same register.
        let at = if a & 0x0F == 0x0F { reg::CANCTRL } else { a };
        let mask = mask & writable_bits(at);
        let slot = &mut self.regs[usize::from(at)];
        let old = *slot;
        *slot = (old & !mask) | (v & mask);
        let new = *slot;
        match at {
            reg::CANCTRL => {
                if new & 0x10 != 0 {
                    self.abort_all();
                }
                self.try_mode_change(t);
            }
            reg::CANINTE | reg::CANINTF => self.update_icod(),
            // BUKT1 is a read-only copy of BUKT.
            reg::RXB0CTRL => {
                let bukt = (new >> 2) & 1;
                self.regs[usize::from(at)] = (new & !0x02) | bukt << 1;
            }
            0x30 | 0x40 | 0x50 => {
                let n = (at >> 4) - 3;
                if old & txctrl::TXREQ == 0 && new & txctrl::TXREQ != 0 {
                    // A new request clears the previous outcome's flags.
                    self.regs[usize::from(at)] &= !(txctrl::ABTF | txctrl::MLOA | txctrl::TXERR);
                    self.start_next(t);
                } else if old & txctrl::TXREQ != 0 && new & txctrl::TXREQ == 0 {
                    // An abort: a frame already on the wire finishes anyway.
                    if self.flight.is_some_and(|f| f.buffer == n) {
                        self.regs[usize::from(at)] |= txctrl::TXREQ;
                    } else {
                        self.regs[usize::from(at)] |= txctrl::ABTF;
                    }
                }
            }
            _ => {}
        }
    }

    /// CANCTRL.ABAT: every pending request not on the wire is aborted (ABTF).
    fn abort_all(&mut self) {
        for n in 0..3u8 {
            let c = usize::from(0x30 + 0x10 * n);
            let flying = self.flight.is_some_and(|f| f.buffer == n);
            if self.regs[c] & txctrl::TXREQ != 0 && !flying {
                self.regs[c] = (self.regs[c] & !txctrl::TXREQ) | txctrl::ABTF;
            }
        }
    }

    fn try_mode_change(&mut self, t: SimTime) {
        let want = Mode::from_bits(self.regs[usize::from(reg::CANCTRL)]);
        if want != self.mode() && self.flight.is_none() {
            self.set_opmod(want);
            self.start_next(t);
        }
    }

    fn request(&mut self, n: u8) {
        let c = usize::from(0x30 + 0x10 * n);
        if self.regs[c] & txctrl::TXREQ == 0 {
            self.regs[c] =
                (self.regs[c] & !(txctrl::ABTF | txctrl::MLOA | txctrl::TXERR)) | txctrl::TXREQ;
        }
    }

    /// The frame in transmit buffer `n` (a DLC above 8 sends 8 bytes, DS Register 3-7). Always
    /// `Some`: an 11-bit SID, a 29-bit id and at most 8 bytes are valid by construction.
    fn tx_frame(&self, n: u8) -> Option<CanFrame> {
        let b = usize::from(0x31 + 0x10 * n);
        let r = &self.regs[b..b + 13];
        let (sid, eid) = sid_eid(&r[0..4]);
        let id = if r[1] & 0x08 != 0 {
            id_from_raw((sid << 18) | eid, true).ok()?
        } else {
            id_from_raw(sid, false).ok()?
        };
        let len = usize::from(r[4] & 0x0F).min(8);
        if r[4] & 0x40 != 0 {
            CanFrame::new_remote(id, len)
        } else {
            CanFrame::new(id, &r[5..5 + len])
        }
    }

    /// Unstuffed length of a frame with its intermission: 44 + 8·n bits standard, 64 + 8·n
    /// extended (SOF to EOF), + 3.
    fn frame_bits(f: &CanFrame) -> u64 {
        let data = if f.is_remote_frame() {
            0
        } else {
            8 * f.dlc() as u64
        };
        (if f.is_extended() { 64 } else { 44 }) + data + 3
    }

    fn bits_time(&self, bits: u64) -> SimTime {
        let bps = self.bit_timing().bitrate_bps();
        SimTime::from_nanos((bits as f64 * 1e9 / bps).ceil() as u64)
    }

    /// Starts the highest-priority pending buffer if the wire is free and the mode transmits.
    fn start_next(&mut self, t: SimTime) {
        if self.flight.is_some()
            || !matches!(self.mode(), Mode::Normal | Mode::Loopback)
            || self.r(reg::EFLG) & eflg::TXBO != 0
        {
            return;
        }
        // Highest TXP first; among equals the higher buffer number (DS 3.2).
        let mut best: Option<(u8, u8)> = None;
        for n in 0..3u8 {
            let c = self.regs[usize::from(0x30 + 0x10 * n)];
            if c & txctrl::TXREQ != 0 && best.is_none_or(|(p, _)| c & 3 >= p) {
                best = Some((c & 3, n));
            }
        }
        let Some((_, n)) = best else {
            return;
        };
        let Some(frame) = self.tx_frame(n) else {
            return;
        };
        let loopback = self.mode() == Mode::Loopback;
        let fails = !loopback && !self.matches_bus();
        let end = t + if fails {
            self.bits_time(FAILED_ATTEMPT_BITS)
        } else {
            self.bits_time(Self::frame_bits(&frame))
        };
        self.flight = Some(Flight {
            buffer: n,
            end,
            fails,
        });
        if loopback {
            self.loopback.push(frame);
        } else if !fails {
            self.sent.push(Sent {
                frame,
                t,
                buffer: n,
            });
        }
    }

    /// When the frame on the wire completes (the caller wakes the model then).
    pub fn next_event(&self) -> Option<SimTime> {
        self.flight.map(|f| f.end)
    }

    /// Brings the model to `t`: completes the transmissions that ended by then.
    pub fn advance(&mut self, t: SimTime) {
        while let Some(f) = self.flight {
            if f.end > t {
                return;
            }
            self.flight = None;
            let c = usize::from(0x30 + 0x10 * f.buffer);
            if f.fails {
                self.error_frames += 1;
                self.regs[c] |= txctrl::TXERR;
                self.set_flags(int::MERR);
                self.tec += 8;
                let one_shot = self.regs[usize::from(reg::CANCTRL)] & 0x08 != 0;
                if one_shot {
                    self.regs[c] &= !txctrl::TXREQ;
                }
                self.update_error_flags();
                if self.tec > 255 {
                    // Bus-off: every request is dropped.
                    for n in 0..3u8 {
                        self.regs[usize::from(0x30 + 0x10 * n)] &= !txctrl::TXREQ;
                    }
                }
            } else {
                self.regs[c] &= !txctrl::TXREQ;
                self.tec = self.tec.saturating_sub(1);
                self.update_error_flags();
                self.set_flags(int::TX0 << f.buffer);
                for frame in std::mem::take(&mut self.loopback) {
                    self.accept(&frame);
                }
            }
            let end = f.end;
            self.try_mode_change(end);
            self.start_next(end);
        }
    }

    fn update_error_flags(&mut self) {
        let e = &mut self.regs[usize::from(reg::EFLG)];
        let old = *e;
        let (tec, rec) = (self.tec, self.rec);
        let mut v = old & (eflg::RX0OVR | eflg::RX1OVR);
        if tec >= 96 || rec >= 96 {
            v |= eflg::EWARN;
        }
        if rec >= 96 {
            v |= eflg::RXWAR;
        }
        if tec >= 96 {
            v |= eflg::TXWAR;
        }
        if rec >= 128 {
            v |= eflg::RXEP;
        }
        if tec >= 128 {
            v |= eflg::TXEP;
        }
        if tec > 255 {
            v |= eflg::TXBO;
        }
        *e = v;
        if v & !old != 0 {
            self.set_flags(int::ERR);
        }
    }

    /// A frame that came off the bus at `t`.
    pub fn receive(&mut self, frame: &CanFrame, t: SimTime) -> Received {
        self.advance(t);
        match self.mode() {
            Mode::Normal | Mode::ListenOnly => {}
            Mode::Sleep => {
                self.set_flags(int::WAK);
                self.set_opmod(Mode::ListenOnly);
                return Received::NotListening;
            }
            Mode::Loopback | Mode::Configuration => return Received::NotListening,
        }
        if !self.matches_bus() {
            self.unreadable += 1;
            self.rec = (self.rec + 1).min(255);
            self.update_error_flags();
            return Received::BitRateMismatch;
        }
        self.accept(frame)
    }

    /// Does filter `f` (address of its SIDH) under mask `m` accept `frame`? (DS 4.5.)
    fn filter_accepts(&self, f: u8, m: u8, frame: &CanFrame) -> bool {
        let fr = [self.r(f), self.r(f + 1), self.r(f + 2), self.r(f + 3)];
        let mr = [self.r(m), self.r(m + 1), self.r(m + 2), self.r(m + 3)];
        let ext = frame.is_extended();
        if (fr[1] & 0x08 != 0) != ext {
            return false;
        }
        let (fsid, feid) = sid_eid(&fr);
        let (msid, meid) = sid_eid(&mr);
        let id = id_regs(frame.id());
        let (sid, eid) = sid_eid(&id);
        if (sid ^ fsid) & msid != 0 {
            return false;
        }
        if ext {
            return (eid ^ feid) & meid == 0;
        }
        // Standard frames: EID15..8 and EID7..0 filter data bytes 0 and 1.
        let data = frame.data();
        [(fr[2], mr[2]), (fr[3], mr[3])]
            .iter()
            .zip(data.iter())
            .all(|((fb, mb), d)| (d ^ fb) & mb == 0)
    }

    /// Which filter of buffer `n` accepts `frame` (its number), if any.
    fn match_buffer(&self, n: u8, frame: &CanFrame) -> Option<u8> {
        let ctrl = self.r(if n == 0 { reg::RXB0CTRL } else { reg::RXB1CTRL });
        if (ctrl >> 5) & 3 == 3 {
            // Filters off: any message (FILHIT reports filter 0 / 2... DS leaves it; 0 here).
            return Some(if n == 0 { 0 } else { 2 });
        }
        let (mask, filters): (u8, &[u8]) = if n == 0 {
            (reg::RXM0SIDH, &[0, 1])
        } else {
            (reg::RXM1SIDH, &[2, 3, 4, 5])
        };
        filters.iter().copied().find(|&k| {
            let addr = if k < 3 {
                4 * k
            } else {
                reg::RXF3SIDH + 4 * (k - 3)
            };
            self.filter_accepts(addr, mask, frame)
        })
    }

    /// Acceptance and storage (DS Figure 4-2): RXB0's filters first, then rollover or RXB1's.
    fn accept(&mut self, frame: &CanFrame) -> Received {
        let flags = self.r(reg::CANINTF);
        if let Some(k) = self.match_buffer(0, frame) {
            if flags & int::RX0 == 0 {
                self.store(0, k, frame);
                return Received::Buffer(0);
            }
            if self.r(reg::RXB0CTRL) & 0x04 == 0 {
                return self.overflow(0);
            }
            // Rollover: RXF0/RXF1 reported as 6/7 in RX STATUS, FILHIT 0/1 in RXB1CTRL.
            if flags & int::RX1 == 0 {
                self.store(1, k, frame);
                return Received::Buffer(1);
            }
            return self.overflow(1);
        }
        if let Some(k) = self.match_buffer(1, frame) {
            if flags & int::RX1 == 0 {
                self.store(1, k, frame);
                return Received::Buffer(1);
            }
            return self.overflow(1);
        }
        Received::Filtered
    }

    fn overflow(&mut self, n: u8) -> Received {
        self.regs[usize::from(reg::EFLG)] |= if n == 0 { eflg::RX0OVR } else { eflg::RX1OVR };
        self.set_flags(int::ERR);
        Received::Overflow(n)
    }

    fn store(&mut self, n: u8, filter: u8, frame: &CanFrame) {
        let base = if n == 0 { 0x60usize } else { 0x70 };
        let id = id_regs(frame.id());
        let remote = frame.is_remote_frame();
        let ext = frame.is_extended();
        self.regs[base + 1] = id[0];
        // SIDL: SID2..0, SRR (a standard remote frame), IDE, EID17..16.
        self.regs[base + 2] = id[1] | if remote && !ext { 0x10 } else { 0 };
        self.regs[base + 3] = id[2];
        self.regs[base + 4] = id[3];
        self.regs[base + 5] = (frame.dlc() as u8 & 0x0F) | if remote && ext { 0x40 } else { 0 };
        let data = frame.data();
        for k in 0..8 {
            self.regs[base + 6 + k] = data.get(k).copied().unwrap_or(0);
        }
        let ctrl = &mut self.regs[base];
        if n == 0 {
            // RXRTR, BUKT1 (a read-only copy of BUKT), FILHIT0.
            let bukt = (*ctrl >> 2) & 1;
            *ctrl = (*ctrl & 0x64) | u8::from(remote) << 3 | bukt << 1 | (filter & 1);
            self.filter_hit[0] = filter;
        } else {
            *ctrl = (*ctrl & 0x60) | u8::from(remote) << 3 | (filter & 7);
            self.filter_hit[1] = if filter < 2 { 6 + filter } else { filter };
        }
        self.set_flags(if n == 0 { int::RX0 } else { int::RX1 });
    }
}

#[cfg(test)]
mod tests;
