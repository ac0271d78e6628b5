//! Unmodified AVR firmware as the controller under test, on simavr, in lockstep virtual time
//! (feature `avr` for [`AvrDut`]; the pin map, ELF checks and pulse decoder build without it).
//!
//! The firmware is wired to the scenario's DBC through its pins, as it would be to the rig:
//!
//! - **analog inputs** (`[[dut.avr.adc]]`): each named DBC signal, as it arrives on the bus,
//!   becomes the voltage on an ADC input (value × `mv_per_unit`, rounded up to the next whole
//!   millivolt, simavr's unit: a code-valued input such as `pot_adc_counts` then reads back as
//!   the same code). The value is applied at the cycle the frame came off the wire.
//! - **a servo output** (`[dut.avr.pwm]`): the pin's edges, stamped with the CPU cycle, give
//!   each pulse's width; at each falling edge the adapter sends the DBC's command signal
//!   `(width − center_us) / us_per_unit`, its send stamp (in the
//!   [`Outbox`](hilbench_core::Outbox)) the time of that edge, which is when a servo acts on a pulse. A pulse outside
//!   `min_us..=max_us`, or no edge for `max_gap_s`, ends the trial.
//! - **a CAN controller** (`[dut.avr.mcp2515]`): an [`mcp2515::Mcp2515`] on the MCU's SPI bus,
//!   selected by its CS pin, driving its INT pin. Each frame it transmits goes to the bus
//!   stamped (in the [`Outbox`](hilbench_core::Outbox)) with the time its transmission started; each
//!   frame from the bus reaches it at the cycle it came off the wire. A controller that sends
//!   nothing for `max_gap_s`, or goes error-passive (a bit rate other than the bus's), ends the
//!   trial with its state.
//! - **digital inputs** (`[[dut.avr.digital_in]]`): each named DBC signal, as it arrives,
//!   drives an input pin high while it is at least `threshold` (low, with `active_low`), at
//!   the cycle its frame came off the wire (a limit switch or a Hall sensor the plant reports);
//!   low until the first frame.
//! - **digital outputs** (`[[dut.avr.digital_out]]`): each change of an output pin's level
//!   sends its DBC message with the signal at `high` or `low`, stamped (in the
//!   [`Outbox`](hilbench_core::Outbox)) with the time of the edge, as the pulse's command is (a
//!   direction bit or an enable). The message must not be the pulse's.
//! - **the UART**'s output is kept as lines, each cut at [`UART_LINE_BYTES`]: the trial's
//!   first [`UART_EVENT_LINES`] become events of kind `uart` (in the trial's result and on the
//!   recording's `/<case>/trial<k>/events` channel), stamped with the time the harness took
//!   them from the MCU, at most one [`AVR_POLL`] after the newline left the UART; the last
//!   [`UART_LINES`] are quoted in every failure reason.
//!
//! Lockstep: each [`Controller::step`] at `now` runs the MCU until its cycle count reaches
//! `now × f_cpu`, so a run is as deterministic as an in-process one. The engine polls the
//! adapter every [`AVR_POLL`] (its
//! [`Capabilities::own_clock`](hilbench_core::Capabilities::own_clock)): the firmware's own loop
//! period is its business, not the scenario's.
//!
//! Failures end the trial with the MCU's state (PC, cycle, last UART lines): a firmware that
//! stops pulsing or never starts ([`ControllerError::TimedOut`]), an out-of-range pulse
//! ([`ControllerError::Protocol`]), a crash, a reset, an end of the program or a sleep with
//! interrupts off ([`ControllerError::Crashed`]).

pub mod config;
pub mod elf;
pub mod mcp2515;
pub mod pulse;
#[cfg(feature = "avr")]
pub mod sim;

pub use config::{AvrConfig, ConfigError, Mcu, MCUS};

use hilbench_core::SimTime;

/// How often the engine steps the MCU: each command frame leaves at most this long after the
/// pulse's falling edge (its recorded send time is the edge itself).
pub const AVR_POLL: SimTime = SimTime::from_micros(500);

/// UART lines kept for the report.
pub const UART_LINES: usize = 8;
/// Longest UART line kept, bytes (the rest of a longer line is dropped).
pub const UART_LINE_BYTES: usize = 160;

/// UART lines a trial reports as events (its result and recording); later ones are counted.
pub const UART_EVENT_LINES: usize = 256;

/// The lines a firmware wrote to its UART: the last [`UART_LINES`] for a failure reason, and
/// the first [`UART_EVENT_LINES`] of the trial, as they complete, for its events. Each line is
/// cut at [`UART_LINE_BYTES`].
#[derive(Clone, Debug, Default)]
pub struct UartLog {
    lines: std::collections::VecDeque<String>,
    partial: Vec<u8>,
    bytes: u64,
    lost: u64,
    /// Lines completed since the last [`UartLog::take_new`], within the trial's budget.
    fresh: Vec<String>,
    /// Lines handed out (or waiting in `fresh`) so far.
    reported: usize,
    /// Lines completed past the budget.
    unreported: u64,
}

impl UartLog {
    /// Takes bytes as the UART sent them.
    pub fn push(&mut self, bytes: &[u8]) {
        self.bytes += bytes.len() as u64;
        for &b in bytes {
            match b {
                b'\n' => self.finish_line(),
                b'\r' => {}
                _ if self.partial.len() < UART_LINE_BYTES => self.partial.push(b),
                _ => {}
            }
        }
    }

    /// Counts bytes the UART sent that were not captured.
    pub fn lost(&mut self, n: u64) {
        self.lost += n;
    }

    fn finish_line(&mut self) {
        let line = String::from_utf8_lossy(&self.partial).into_owned();
        self.partial.clear();
        if self.reported < UART_EVENT_LINES {
            self.reported += 1;
            self.fresh.push(line.clone());
        } else {
            self.unreported += 1;
        }
        if self.lines.len() == UART_LINES {
            self.lines.pop_front();
        }
        self.lines.push_back(line);
    }

    /// The lines kept, oldest first, with the unfinished one last.
    pub fn lines(&self) -> Vec<String> {
        let mut v: Vec<String> = self.lines.iter().cloned().collect();
        if !self.partial.is_empty() {
            v.push(String::from_utf8_lossy(&self.partial).into_owned());
        }
        v
    }

    /// Moves the lines completed since the last call (within the trial's budget of
    /// [`UART_EVENT_LINES`]) to `out`, oldest first.
    pub fn take_new(&mut self, out: &mut Vec<String>) {
        out.append(&mut self.fresh);
    }

    /// Lines completed past the budget of [`UART_EVENT_LINES`].
    pub fn unreported(&self) -> u64 {
        self.unreported
    }

    /// Bytes sent in all.
    pub fn bytes(&self) -> u64 {
        self.bytes
    }

    /// For a failure reason: `; UART0 (N bytes): "a" | "b"` or `; UART0 silent`.
    pub fn summary(&self, uart: u8) -> String {
        let lines = self.lines();
        if lines.is_empty() {
            return format!("; UART{uart} silent");
        }
        let quoted: Vec<String> = lines.iter().map(|l| format!("{l:?}")).collect();
        let lost = if self.lost > 0 {
            format!(", {} lost", self.lost)
        } else {
            String::new()
        };
        format!(
            "; UART{uart} ({} bytes{lost}), last lines: {}",
            self.bytes,
            quoted.join(" | ")
        )
    }
}

/// `t × f` in cycles, exactly (t in ns).
pub fn cycles_at(t: SimTime, f_cpu_hz: u32) -> u64 {
    (u128::from(t.as_nanos()) * u128::from(f_cpu_hz) / 1_000_000_000) as u64
}

/// The first cycle at or after time `t` (t in ns).
pub fn cycles_ceil(t: SimTime, f_cpu_hz: u32) -> u64 {
    (u128::from(t.as_nanos()) * u128::from(f_cpu_hz)).div_ceil(1_000_000_000) as u64
}

/// The time of cycle `c`, rounded down to the ns.
pub fn time_of_cycle(c: u64, f_cpu_hz: u32) -> SimTime {
    SimTime::from_nanos((u128::from(c) * 1_000_000_000 / u128::from(f_cpu_hz.max(1))) as u64)
}

/// A signal value as an ADC input voltage: rounded up to the next whole millivolt and clipped
/// to `0..=vcc_mv` (a voltage outside the rails reads as the rail).
pub fn millivolts(value: f64, mv_per_unit: f64, vcc_mv: u32) -> u32 {
    let mv = (value * mv_per_unit).ceil();
    if mv.is_nan() || mv <= 0.0 {
        0
    } else {
        mv.min(f64::from(vcc_mv)) as u32
    }
}

#[cfg(feature = "avr")]
mod dut;
#[cfg(feature = "avr")]
pub use dut::{AvrDut, AvrError};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uart_lines_are_bounded() {
        let mut u = UartLog::default();
        for i in 0..20 {
            u.push(format!("line {i}\r\n").as_bytes());
        }
        u.push(&[b'x'; 1000]);
        let lines = u.lines();
        assert_eq!(lines.len(), UART_LINES + 1);
        assert_eq!(lines[0], "line 12");
        assert_eq!(lines[UART_LINES].len(), UART_LINE_BYTES);
        assert!(u.summary(0).contains("line 19"));
        assert_eq!(UartLog::default().summary(0), "; UART0 silent");
    }

    #[test]
    fn uart_events_stop_at_their_budget() {
        let mut u = UartLog::default();
        let mut out = Vec::new();
        u.push(b"ready\npart");
        u.take_new(&mut out);
        assert_eq!(out, ["ready"], "an unfinished line waits for its newline");
        u.push(b"ial\n");
        u.take_new(&mut out);
        assert_eq!(out, ["ready", "partial"]);
        for i in 0..UART_EVENT_LINES + 5 {
            u.push(format!("{i}\n").as_bytes());
        }
        out.clear();
        u.take_new(&mut out);
        assert_eq!(out.len(), UART_EVENT_LINES - 2);
        assert_eq!(u.unreported(), 7);
        // The failure reason still quotes the last lines.
        assert!(u.summary(0).contains(&format!("{}", UART_EVENT_LINES + 4)));
    }

    #[test]
    fn codes_survive_the_millivolt_rounding() {
        // simavr's ADC reads floor(mV · 1023 / Vref) (avr_adc.c); every code 0..=1023 must come
        // back as itself after counts → mV.
        let per = 5000.0 / 1023.0;
        for c in 0..=1023u32 {
            let mv = millivolts(f64::from(c), per, 5000);
            assert_eq!(mv * 1023 / 5000, c, "code {c} → {mv} mV");
        }
        assert_eq!(millivolts(-3.0, per, 5000), 0);
        assert_eq!(millivolts(f64::NAN, per, 5000), 0);
        assert_eq!(millivolts(2000.0, per, 5000), 5000);
    }

    #[test]
    fn cycles_and_times_convert_exactly() {
        assert_eq!(cycles_at(SimTime::from_millis(20), 16_000_000), 320_000);
        assert_eq!(time_of_cycle(320_000, 16_000_000), SimTime::from_millis(20));
        assert_eq!(time_of_cycle(1, 16_000_000), SimTime::from_nanos(62));
    }
}
