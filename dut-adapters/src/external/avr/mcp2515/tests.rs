//! The MCP2515 model against the datasheet (DS20001801): each test names the section or
//! figure whose documented behaviour it checks.

use super::*;
use hilbench_core::{ExtendedId, StandardId};

const T0: SimTime = SimTime::ZERO;

/// One instruction: CS low, the bytes, CS high; the bytes shifted out.
fn spi(m: &mut Mcp2515, bytes: &[u8]) -> Vec<u8> {
    spi_at(m, bytes, T0)
}

fn spi_at(m: &mut Mcp2515, bytes: &[u8], t: SimTime) -> Vec<u8> {
    m.chip_select(true, t);
    let out = bytes.iter().map(|b| m.transfer(*b, t)).collect();
    m.chip_select(false, t);
    out
}

fn read(m: &mut Mcp2515, a: u8) -> u8 {
    spi(m, &[op::READ, a, 0])[2]
}

fn write(m: &mut Mcp2515, a: u8, v: &[u8]) {
    let mut b = vec![op::WRITE, a];
    b.extend_from_slice(v);
    spi(m, &b);
}

fn mode(m: &mut Mcp2515, mode_bits: u8) {
    spi(m, &[op::BIT_MODIFY, reg::CANCTRL, 0xE0, mode_bits]);
}

const NORMAL: u8 = 0x00;
const LOOPBACK: u8 = 0x40;
const LISTEN: u8 = 0x60;
const CONFIG: u8 = 0x80;

/// 16 MHz, 500 kbit/s (CNF1 0x00, CNF2 0xF0, CNF3 0x86: 16 TQ of 125 ns), in normal mode.
fn normal_500k() -> Mcp2515 {
    let mut m = Mcp2515::new(16_000_000, 500_000);
    write(&mut m, reg::CNF3, &[0x86, 0xF0, 0x00]);
    mode(&mut m, NORMAL);
    m
}

fn std_frame(id: u16, data: &[u8]) -> CanFrame {
    CanFrame::standard(id, data).expect("frame")
}

fn ext_frame(id: u32, data: &[u8]) -> CanFrame {
    CanFrame::new(ExtendedId::new(id).expect("id"), data).expect("frame")
}

#[test]
fn reset_puts_it_in_configuration_mode_with_the_documented_values() {
    // DS Table 11-2: CANSTAT 100x 000x (0x80), CANCTRL 1000 0111 (0x87), the rest 0.
    let mut m = Mcp2515::new(16_000_000, 500_000);
    assert_eq!(read(&mut m, reg::CANSTAT), 0x80);
    assert_eq!(read(&mut m, reg::CANCTRL), 0x87);
    assert_eq!(m.mode(), Mode::Configuration);
    for a in [
        reg::CANINTE,
        reg::CANINTF,
        reg::EFLG,
        reg::TEC,
        reg::REC,
        0x30,
        0x60,
        0x70,
    ] {
        assert_eq!(read(&mut m, a), 0, "register 0x{a:02x}");
    }
    // CANSTAT and CANCTRL appear at every 0xXE / 0xXF.
    for hi in 0..8u8 {
        assert_eq!(read(&mut m, hi << 4 | 0x0E), 0x80);
        assert_eq!(read(&mut m, hi << 4 | 0x0F), 0x87);
    }
    // RESET undoes everything written.
    write(&mut m, reg::CNF1, &[0x03]);
    write(&mut m, reg::CANINTE, &[0xFF]);
    mode(&mut m, NORMAL);
    assert_eq!(m.mode(), Mode::Normal);
    spi(&mut m, &[op::RESET]);
    assert_eq!(read(&mut m, reg::CNF1), 0);
    assert_eq!(read(&mut m, reg::CANINTE), 0);
    assert_eq!(read(&mut m, reg::CANSTAT), 0x80);
}

#[test]
fn read_and_write_auto_increment_and_wrap() {
    // DS 12.3/12.5: the address pointer increments after each byte while CS stays low.
    let mut m = Mcp2515::new(16_000_000, 500_000);
    write(&mut m, 0x00, &[0x11, 0x22, 0x33, 0x44, 0x55]);
    let got = spi(&mut m, &[op::READ, 0x00, 0, 0, 0, 0, 0]);
    assert_eq!(&got[2..], &[0x11, 0x22, 0x33, 0x44, 0x55]);
    // The instruction and address bytes shift out nothing (MISO not driven).
    assert_eq!(&got[..2], &[0xFF, 0xFF]);
    // Past 0x7F the pointer wraps to 0x00: RXB1D7 (0x7D), CANSTAT mirror, CANCTRL mirror, then
    // RXF0SIDH.
    let got = spi(&mut m, &[op::READ, 0x7D, 0, 0, 0, 0]);
    assert_eq!(&got[2..], &[0x00, 0x80, 0x87, 0x11]);
    // A write across the wrap lands at 0x00 again.
    write(&mut m, 0x7F, &[0x87, 0xAA]);
    assert_eq!(read(&mut m, 0x00), 0xAA);
    // CS high ends an instruction: the next byte after CS low is a new instruction.
    m.chip_select(true, T0);
    m.transfer(op::READ, T0);
    m.transfer(0x01, T0);
    m.chip_select(false, T0);
    assert_eq!(m.transfer(0x00, T0), 0xFF, "deselected: MISO floats");
    assert_eq!(read(&mut m, 0x01), 0x22);
}

#[test]
fn config_registers_are_write_protected_outside_configuration_mode() {
    // DS 10.1: CNF1-3, TXRTSCTRL, filters and masks only in configuration mode.
    let mut m = normal_500k();
    write(&mut m, reg::CNF1, &[0x3F]);
    write(&mut m, reg::RXF0SIDH, &[0x12]);
    write(&mut m, reg::RXM0SIDH, &[0x34]);
    write(&mut m, reg::TXRTSCTRL, &[0x07]);
    assert_eq!(read(&mut m, reg::CNF1), 0x00);
    assert_eq!(read(&mut m, reg::RXF0SIDH), 0x00);
    assert_eq!(read(&mut m, reg::RXM0SIDH), 0x00);
    assert_eq!(read(&mut m, reg::TXRTSCTRL), 0x00);
    // ...while the interrupt enables and the TX buffers stay writable.
    write(&mut m, reg::CANINTE, &[0x05]);
    write(&mut m, 0x31, &[0x99]);
    assert_eq!(read(&mut m, reg::CANINTE), 0x05);
    assert_eq!(read(&mut m, 0x31), 0x99);
    mode(&mut m, CONFIG);
    write(&mut m, reg::CNF1, &[0x3F]);
    assert_eq!(read(&mut m, reg::CNF1), 0x3F);
    // Read-only registers and bits: CANSTAT, TEC, the receive buffers, TXERR.
    write(&mut m, reg::CANSTAT, &[0x00]);
    write(&mut m, reg::TEC, &[0x55]);
    write(&mut m, 0x61, &[0x55]);
    write(&mut m, 0x30, &[0x70]);
    assert_eq!(read(&mut m, reg::CANSTAT) & 0xE0, 0x80);
    assert_eq!(read(&mut m, reg::TEC), 0);
    assert_eq!(read(&mut m, 0x61), 0);
    assert_eq!(read(&mut m, 0x30), 0);
}

#[test]
fn mode_changes_follow_reqop() {
    let mut m = normal_500k();
    assert_eq!(read(&mut m, reg::CANSTAT) >> 5, 0);
    for (bits, want) in [
        (LOOPBACK, Mode::Loopback),
        (LISTEN, Mode::ListenOnly),
        (0x20, Mode::Sleep),
        (CONFIG, Mode::Configuration),
    ] {
        mode(&mut m, bits);
        assert_eq!(m.mode(), want);
        assert_eq!(read(&mut m, reg::CANSTAT) & 0xE0, bits);
    }
    // Asleep, bus activity sets WAKIF and wakes it into listen-only (DS 10.2).
    mode(&mut m, 0x20);
    assert_eq!(
        m.receive(&std_frame(0x100, &[1]), T0),
        Received::NotListening
    );
    assert_eq!(m.mode(), Mode::ListenOnly);
    assert_eq!(read(&mut m, reg::CANINTF) & int::WAK, int::WAK);
}

#[test]
fn bit_modify_masks_and_is_a_byte_write_elsewhere() {
    // DS 12.10: only the set mask bits change; on a register that is not bit-modifiable the
    // mask is forced to 0xFF.
    let mut m = Mcp2515::new(16_000_000, 500_000);
    write(&mut m, reg::CANINTE, &[0b1010_1010]);
    spi(
        &mut m,
        &[op::BIT_MODIFY, reg::CANINTE, 0b0000_1111, 0b0101_0101],
    );
    assert_eq!(read(&mut m, reg::CANINTE), 0b1010_0101);
    write(&mut m, 0x31, &[0xF0]);
    spi(&mut m, &[op::BIT_MODIFY, 0x31, 0x0F, 0x05]);
    assert_eq!(read(&mut m, 0x31), 0x05, "TXB0SIDH is not bit-modifiable");
}

#[test]
fn bit_rate_from_cnf_follows_the_datasheet_formula() {
    // TQ = 2·(BRP+1)/F_osc; bit = (1 + PropSeg + PS1 + PS2)·TQ (DS 5.1-5.5).
    // 16 MHz, CNF1 0x00, CNF2 0x90 (BTLMODE, PHSEG1 = 2, PRSEG = 0), CNF3 0x02 (PHSEG2 = 2):
    // TQ = 125 ns, 1+1+3+3 = 8 TQ = 1 µs: 1 Mbit/s.
    let t = BitTiming::from_cnf(16_000_000, 0x00, 0x90, 0x02);
    assert_eq!((t.prop, t.ps1, t.ps2, t.tq_per_bit()), (1, 3, 3, 8));
    assert_eq!(t.bitrate_bps(), 1_000_000.0);
    assert!(t.violations().is_empty());
    // The same registers on an 8 MHz crystal: 500 kbit/s.
    assert_eq!(
        BitTiming::from_cnf(8_000_000, 0x00, 0x90, 0x02).bitrate_bps(),
        500_000.0
    );
    // 16 MHz, CNF1 0x00, CNF2 0xF0, CNF3 0x86: 1+1+7+7 = 16 TQ: 500 kbit/s.
    assert_eq!(
        BitTiming::from_cnf(16_000_000, 0x00, 0xF0, 0x86).bitrate_bps(),
        500_000.0
    );
    // DS 5.3's example: 20 MHz, BRP = 4 (TQ 500 ns), 16 TQ: 125 kbit/s; SJW from CNF1 7:6.
    let t = BitTiming::from_cnf(20_000_000, 0x04 | 0x40, 0x80 | (6 << 3) | 1, 5);
    assert_eq!((t.sjw, t.prop, t.ps1, t.ps2), (2, 2, 7, 6));
    assert_eq!(t.bitrate_bps(), 125_000.0);
    // BTLMODE clear: PS2 = max(PS1, 2).
    let t = BitTiming::from_cnf(16_000_000, 0x00, 2 << 3, 0x07);
    assert_eq!(t.ps2, 3);
    // Rules of DS 5.3: PS2 > SJW, PropSeg + PS1 >= PS2.
    let t = BitTiming::from_cnf(16_000_000, 0xC0, 0x80, 0x02);
    assert_eq!(t.violations().len(), 2, "{:?}", t.violations());
}

#[test]
fn read_status_and_rx_status_bit_layouts() {
    let mut m = normal_500k();
    // RXB0 filters off so every frame is accepted.
    write(&mut m, reg::RXB0CTRL, &[0x60]);
    assert_eq!(spi(&mut m, &[op::READ_STATUS, 0, 0])[1..], [0, 0]);
    m.receive(&ext_frame(0x1234_5678, &[1, 2]), T0);
    // READ STATUS bit 0 = RX0IF; RX STATUS 7:6 = 01 (RXB0), 4:3 = 10 (extended data frame).
    assert_eq!(spi(&mut m, &[op::READ_STATUS, 0])[1], 0x01);
    assert_eq!(spi(&mut m, &[op::RX_STATUS, 0])[1], 0b0101_0000);
    // A TX request: bit 2 (TXB0 TXREQ); repeated while CS stays low.
    write(&mut m, 0x31, &[0x20, 0x00, 0, 0, 0]);
    spi(&mut m, &[op::RTS | 1]);
    let s = spi(&mut m, &[op::READ_STATUS, 0, 0]);
    assert_eq!(s[1], 0x05);
    assert_eq!(s[2], 0x05);
    // After the frame's time on the wire: TXREQ clear, TX0IF (bit 3) set.
    let end = m.next_event().expect("in flight");
    m.advance(end);
    assert_eq!(spi(&mut m, &[op::READ_STATUS, 0])[1], 0x09);
    // A standard remote frame with RXB0 full and BUKT set rolls over into RXB1.
    write(&mut m, reg::RXB0CTRL, &[0x64]);
    let rtr = CanFrame::new_remote(StandardId::new(0x10).expect("id"), 0).expect("rtr");
    assert_eq!(m.receive(&rtr, T0), Received::Buffer(1));
    // Both full: 11, and RXB0's message described (extended data, filter 0).
    assert_eq!(spi(&mut m, &[op::RX_STATUS, 0])[1], 0b1101_0000);
    spi(&mut m, &[op::BIT_MODIFY, reg::CANINTF, int::RX0, 0]);
    // Only RXB1: 10, a standard remote frame (01), RXF0 rolled over (110).
    assert_eq!(spi(&mut m, &[op::RX_STATUS, 0])[1], 0b1000_1110);
}

#[test]
fn load_tx_and_rts_send_the_frame_laid_out_as_the_datasheet_says() {
    let mut m = normal_500k();
    // LOAD TX BUFFER 0x42: TXB1 from SIDH. SID 0x123 = SIDH 0x24, SIDL 0x60; DLC 2.
    spi(&mut m, &[0x42, 0x24, 0x60, 0, 0, 2, 0xDE, 0xAD]);
    // LOAD TX BUFFER 0x45: TXB2 from D0 only.
    spi(&mut m, &[0x44, 0x24, 0x60, 0, 0, 1, 0x00]);
    spi(&mut m, &[0x45, 0x77]);
    let t = SimTime::from_micros(10);
    spi_at(&mut m, &[op::RTS | 0b110], t);
    let mut sent = Vec::new();
    m.take_sent(&mut sent);
    // Equal TXP: the higher buffer first; the second starts when the first ends.
    assert_eq!(sent.len(), 1);
    assert_eq!(sent[0].buffer, 2);
    assert_eq!(sent[0].frame, std_frame(0x123, &[0x77]));
    assert_eq!(sent[0].t, t);
    let end = m.next_event().expect("on the wire");
    // 44 + 8 bits + 3 at 500 kbit/s = 110 µs.
    assert_eq!(end, t + SimTime::from_micros(110));
    m.advance(end);
    m.take_sent(&mut sent);
    assert_eq!(sent[1].frame, std_frame(0x123, &[0xDE, 0xAD]));
    assert_eq!(sent[1].t, end);
    // Extended ids: SIDL.EXIDE with EID17..16, EID8, EID0.
    let id = 0x1ABC_DEF1u32;
    let sid = id >> 18;
    let sidl = (((sid & 7) << 5) as u8) | 0x08 | ((id >> 16) & 3) as u8;
    m.advance(SimTime::from_millis(1));
    spi(
        &mut m,
        &[
            0x40,
            (sid >> 3) as u8,
            sidl,
            (id >> 8) as u8,
            id as u8,
            0x40 | 3,
        ],
    );
    spi(&mut m, &[op::RTS | 1]);
    m.take_sent(&mut sent);
    let remote = CanFrame::new_remote(ExtendedId::new(id).expect("id"), 3).expect("rtr");
    assert_eq!(sent[2].frame, remote);
    // Higher TXP wins over the buffer number.
    m.advance(SimTime::from_millis(2));
    write(&mut m, 0x30, &[0x03]);
    spi(&mut m, &[op::RTS | 0b011]);
    m.take_sent(&mut sent);
    assert_eq!(sent[3].buffer, 0);
}

#[test]
fn read_rx_buffer_clears_its_flag_when_cs_rises() {
    let mut m = normal_500k();
    write(&mut m, reg::RXB0CTRL, &[0x60]);
    write(&mut m, reg::CANINTE, &[int::RX0]);
    assert!(!m.int_low());
    m.receive(&std_frame(0x100, &[0xAB, 0xCD]), T0);
    assert!(m.int_low(), "INT falls with RX0IF enabled");
    // ICOD = 110 (RXB0).
    assert_eq!(read(&mut m, reg::CANSTAT) & 0x0E, 6 << 1);
    // 0x90: from RXB0SIDH: SIDH, SIDL, EID8, EID0, DLC, D0, D1.
    m.chip_select(true, T0);
    let got: Vec<u8> = [0x90, 0, 0, 0, 0, 0, 0, 0]
        .iter()
        .map(|b| m.transfer(*b, T0))
        .collect();
    assert_eq!(&got[1..], &[0x20, 0x00, 0, 0, 2, 0xAB, 0xCD]);
    assert!(m.int_low(), "the flag holds until CS rises");
    m.chip_select(false, T0);
    assert!(!m.int_low());
    assert_eq!(read(&mut m, reg::CANINTF), 0);
    // 0x96: RXB1 from D0.
    write(&mut m, reg::RXB1CTRL, &[0x60]);
    write(&mut m, reg::RXB0CTRL, &[0x00]);
    write(&mut m, reg::CANINTE, &[0]);
    // RXB0's filter 0 (standard, id 0) under a full mask rejects 0x200; RXB1 takes it.
    mode(&mut m, CONFIG);
    write(&mut m, reg::RXM0SIDH, &[0xFF, 0xE0]);
    mode(&mut m, NORMAL);
    assert_eq!(
        m.receive(&std_frame(0x200, &[9, 8]), T0),
        Received::Buffer(1)
    );
    assert_eq!(spi(&mut m, &[0x96, 0, 0])[1..], [9, 8]);
    assert_eq!(read(&mut m, reg::CANINTF) & int::RX1, 0);
}

#[test]
fn filters_and_masks_accept_standard_and_extended_ids() {
    let mut m = Mcp2515::new(16_000_000, 500_000);
    write(&mut m, reg::CNF3, &[0x86, 0xF0, 0x00]);
    // Mask 0: all 11 SID bits; filter 0: SID 0x100 standard; filter 1: SID 0x110.
    write(&mut m, reg::RXM0SIDH, &[0xFF, 0xE0, 0x00, 0x00]);
    write(&mut m, 0x00, &[0x20, 0x00, 0, 0]);
    write(&mut m, 0x04, &[0x22, 0x00, 0, 0]);
    // Mask 1: all 29 bits; filter 2: extended 0x18DA_F110; filters 3-5: extended 0.
    let id = 0x18DA_F110u32;
    let sid = id >> 18;
    let f2 = [
        (sid >> 3) as u8,
        (((sid & 7) << 5) as u8) | 0x08 | ((id >> 16) & 3) as u8,
        (id >> 8) as u8,
        id as u8,
    ];
    write(&mut m, reg::RXM1SIDH, &[0xFF, 0xE3, 0xFF, 0xFF]);
    write(&mut m, 0x08, &f2);
    for a in [0x10, 0x14, 0x18] {
        write(&mut m, a, &[0, 0x08, 0, 0]);
    }
    mode(&mut m, NORMAL);
    assert_eq!(m.receive(&std_frame(0x100, &[]), T0), Received::Buffer(0));
    assert_eq!(spi(&mut m, &[op::RX_STATUS, 0])[1] & 7, 0);
    spi(&mut m, &[op::BIT_MODIFY, reg::CANINTF, 0xFF, 0]);
    assert_eq!(m.receive(&std_frame(0x110, &[]), T0), Received::Buffer(0));
    assert_eq!(spi(&mut m, &[op::RX_STATUS, 0])[1] & 7, 1);
    assert_eq!(read(&mut m, reg::RXB0CTRL) & 1, 1, "FILHIT0");
    spi(&mut m, &[op::BIT_MODIFY, reg::CANINTF, 0xFF, 0]);
    // A standard id no filter has; the extended id of filter 2; one bit off it.
    assert_eq!(m.receive(&std_frame(0x101, &[]), T0), Received::Filtered);
    assert_eq!(m.receive(&ext_frame(id, &[1]), T0), Received::Buffer(1));
    assert_eq!(read(&mut m, reg::RXB1CTRL) & 7, 2, "FILHIT = RXF2");
    spi(&mut m, &[op::BIT_MODIFY, reg::CANINTF, 0xFF, 0]);
    assert_eq!(m.receive(&ext_frame(id ^ 1, &[1]), T0), Received::Filtered);
    // A standard frame never matches an extended filter, whatever its SID.
    assert_eq!(
        m.receive(&std_frame(sid as u16, &[]), T0),
        Received::Filtered
    );
    // Mask bit 0 = don't care: mask 0 without its low SID bit takes 0x101 through filter 0.
    mode(&mut m, CONFIG);
    write(&mut m, reg::RXM0SIDH, &[0xFF, 0xC0]);
    mode(&mut m, NORMAL);
    assert_eq!(m.receive(&std_frame(0x101, &[]), T0), Received::Buffer(0));
    spi(&mut m, &[op::BIT_MODIFY, reg::CANINTF, 0xFF, 0]);
    // Standard frames: EID8/EID0 of mask and filter filter data bytes 0 and 1 (DS 4.5).
    mode(&mut m, CONFIG);
    write(&mut m, reg::RXM0SIDH, &[0xFF, 0xE0, 0xFF, 0x00]);
    write(&mut m, 0x00, &[0x20, 0x00, 0x5A, 0x00]);
    mode(&mut m, NORMAL);
    assert_eq!(
        m.receive(&std_frame(0x100, &[0x5A, 1]), T0),
        Received::Buffer(0)
    );
    spi(&mut m, &[op::BIT_MODIFY, reg::CANINTF, 0xFF, 0]);
    assert_eq!(
        m.receive(&std_frame(0x100, &[0x5B, 1]), T0),
        Received::Filtered
    );
}

#[test]
fn rollover_and_overflow() {
    let mut m = normal_500k();
    write(&mut m, reg::CANINTE, &[int::ERR]);
    // RXB0 accepts everything; RXB1's filters (mask 1 = 0, filters 2-5 standard 0) too.
    write(&mut m, reg::RXB0CTRL, &[0x60]);
    let f = std_frame(0x100, &[1]);
    assert_eq!(m.receive(&f, T0), Received::Buffer(0));
    // RXB0 full, BUKT clear: the frame is lost, RX0OVR and ERRIF set, INT falls.
    assert_eq!(m.receive(&f, T0), Received::Overflow(0));
    assert_eq!(read(&mut m, reg::EFLG), eflg::RX0OVR);
    assert!(m.int_low());
    assert_eq!(read(&mut m, reg::CANSTAT) & 0x0E, 1 << 1, "ICOD = error");
    // The MCU clears RX0OVR (writable) and ERRIF.
    spi(&mut m, &[op::BIT_MODIFY, reg::EFLG, 0xFF, 0]);
    spi(&mut m, &[op::BIT_MODIFY, reg::CANINTF, int::ERR, 0]);
    assert_eq!(read(&mut m, reg::EFLG), 0);
    // BUKT set: the next one rolls over into RXB1, reported as RXF0 rolled over (6).
    spi(&mut m, &[op::BIT_MODIFY, reg::RXB0CTRL, 0x04, 0x04]);
    assert_eq!(read(&mut m, reg::RXB0CTRL) & 0x06, 0x06, "BUKT and BUKT1");
    assert_eq!(m.receive(&f, T0), Received::Buffer(1));
    spi(&mut m, &[op::BIT_MODIFY, reg::CANINTF, int::RX0, 0]);
    assert_eq!(spi(&mut m, &[op::RX_STATUS, 0])[1], 0b1000_0110);
    // RXB0 free again takes the next; with both full, RX1OVR.
    assert_eq!(m.receive(&f, T0), Received::Buffer(0));
    assert_eq!(m.receive(&f, T0), Received::Overflow(1));
    assert_eq!(read(&mut m, reg::EFLG), eflg::RX1OVR);
}

#[test]
fn int_pin_follows_enabled_flags_only() {
    let mut m = normal_500k();
    write(&mut m, reg::RXB0CTRL, &[0x60]);
    m.receive(&std_frame(0x1, &[]), T0);
    assert!(!m.int_low(), "RX0IF without RX0IE");
    write(&mut m, reg::CANINTE, &[int::RX1]);
    assert!(!m.int_low());
    write(&mut m, reg::CANINTE, &[int::RX0]);
    assert!(m.int_low());
    // The MCU may set a flag itself.
    spi(&mut m, &[op::BIT_MODIFY, reg::CANINTF, int::RX0, 0]);
    assert!(!m.int_low());
    write(&mut m, reg::CANINTE, &[int::TX2]);
    spi(&mut m, &[op::BIT_MODIFY, reg::CANINTF, int::TX2, int::TX2]);
    assert!(m.int_low());
}

#[test]
fn loopback_receives_its_own_frames_and_sends_nothing() {
    let mut m = normal_500k();
    mode(&mut m, LOOPBACK);
    write(&mut m, reg::RXB0CTRL, &[0x60]);
    spi(&mut m, &[0x40, 0x20, 0x00, 0, 0, 1, 0x42]);
    spi(&mut m, &[op::RTS | 1]);
    let end = m.next_event().expect("in flight");
    m.advance(end);
    let mut sent = Vec::new();
    m.take_sent(&mut sent);
    assert!(sent.is_empty());
    assert_eq!(spi(&mut m, &[0x92, 0])[1], 0x42);
    // Listen-only: a request waits.
    mode(&mut m, LISTEN);
    spi(&mut m, &[op::RTS | 1]);
    assert_eq!(m.next_event(), None);
    assert_eq!(read(&mut m, 0x30) & txctrl::TXREQ, txctrl::TXREQ);
    // ...until normal mode.
    mode(&mut m, NORMAL);
    m.take_sent(&mut sent);
    assert_eq!(sent.len(), 1);
}

#[test]
fn a_bit_rate_other_than_the_bus_ends_in_error_frames_and_bus_off() {
    // 16 MHz with the 8 MHz crystal's 500 kbit/s settings: 1 Mbit/s on a 500 kbit/s bus.
    let mut m = Mcp2515::new(16_000_000, 500_000);
    write(&mut m, reg::CNF3, &[0x02, 0x90, 0x00]);
    write(&mut m, reg::CANINTE, &[int::ERR | int::TX0]);
    mode(&mut m, NORMAL);
    assert!(!m.matches_bus());
    spi(&mut m, &[0x40, 0x20, 0x00, 0, 0, 0]);
    spi(&mut m, &[op::RTS | 1]);
    let mut sent = Vec::new();
    let mut t = T0;
    let mut eflg_seen = Vec::new();
    while let Some(next) = m.next_event() {
        t = next;
        m.advance(t);
        eflg_seen.push(read(&mut m, reg::EFLG));
    }
    m.take_sent(&mut sent);
    assert!(sent.is_empty(), "nothing reaches the bus");
    // TEC += 8 per attempt: 32 attempts reach 256 > 255, bus-off.
    assert_eq!(m.error_frames(), 32);
    assert_eq!(m.tec(), 256);
    assert_eq!(eflg_seen[11], eflg::EWARN | eflg::TXWAR, "TEC 96");
    assert_eq!(eflg_seen[15] & eflg::TXEP, eflg::TXEP, "TEC 128");
    assert_eq!(read(&mut m, reg::EFLG) & eflg::TXBO, eflg::TXBO);
    let ctrl = read(&mut m, 0x30);
    assert_eq!(ctrl & (txctrl::TXERR | txctrl::TXREQ), txctrl::TXERR);
    assert_eq!(
        read(&mut m, reg::CANINTF) & (int::MERR | int::TX0),
        int::MERR
    );
    assert!(m.int_low(), "ERRIF enabled");
    // Each attempt is 30 bit times at its own 1 Mbit/s.
    assert_eq!(t, SimTime::from_micros(32 * 30));
    // Frames from the bus are unreadable; REC counts them.
    assert_eq!(
        m.receive(&std_frame(0x100, &[]), t),
        Received::BitRateMismatch
    );
    assert_eq!(read(&mut m, reg::REC), 1);
    // A mismatch within DS 5.4's 1.7 % is no mismatch: 16 MHz settings on a 16.2 MHz crystal.
    let mut near = Mcp2515::new(16_200_000, 500_000);
    write(&mut near, reg::CNF3, &[0x86, 0xF0, 0x00]);
    assert!(near.matches_bus());
}

#[test]
fn one_shot_mode_tries_once() {
    let mut m = Mcp2515::new(8_000_000, 1_000_000);
    write(&mut m, reg::CNF3, &[0x02, 0x90, 0x00]); // 500 kbit/s on a 1 Mbit/s bus
    spi(&mut m, &[op::WRITE, reg::CANCTRL, 0x08]); // normal, OSM
    spi(&mut m, &[op::RTS | 1]);
    while let Some(t) = m.next_event() {
        m.advance(t);
    }
    assert_eq!(m.error_frames(), 1);
    assert_eq!(
        read(&mut m, 0x30) & (txctrl::TXREQ | txctrl::TXERR),
        txctrl::TXERR
    );
}

#[test]
fn abat_aborts_pending_requests() {
    let mut m = normal_500k();
    mode(&mut m, LISTEN);
    spi(&mut m, &[op::RTS | 0b11]);
    spi(&mut m, &[op::BIT_MODIFY, reg::CANCTRL, 0x10, 0x10]);
    for a in [0x30, 0x40] {
        assert_eq!(
            read(&mut m, a) & (txctrl::ABTF | txctrl::TXREQ),
            txctrl::ABTF
        );
    }
}
