//! [`AvrDut`]: the [`Controller`] that runs firmware on a simulated MCU (see the module docs).

use super::config::AvrConfig;
use super::elf::{self, ElfError};
use super::mcp2515::{eflg, reg, Mcp2515, Mode, Sent};
use super::pulse::{PulseDecoder, PulseFault};
use super::sim::{Edge, Sim, Stop};
use super::{cycles_at, millivolts, time_of_cycle, UartLog, AVR_POLL, UART_EVENT_LINES};
use hilbench_core::dbc::{Dbc, MessageDef};
use hilbench_core::{
    CanFrame, Capabilities, Controller, ControllerError, DutInfo, Frame, Outbox, PlantEvent,
    SimTime, Step, TimedFrame,
};
use std::path::{Path, PathBuf};

/// Why firmware cannot be put on the MCU.
#[derive(Debug, thiserror::Error)]
pub enum AvrError {
    /// The firmware file cannot be read.
    #[error("{path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Not AVR firmware for this MCU.
    #[error("{path}: {source}")]
    Elf {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: ElfError,
    },
    /// simavr refused it.
    #[error("{path}: {message}")]
    Simavr {
        /// The file.
        path: PathBuf,
        /// What simavr said.
        message: String,
    },
    /// The pin map names a DBC message or signal the scenario's DBC lacks, or a pin simavr's
    /// model of the MCU lacks.
    #[error("dut.avr{field}: {message}")]
    Wiring {
        /// The field.
        field: String,
        /// What is wrong.
        message: String,
    },
}

#[derive(Clone, Debug)]
struct Input {
    message: MessageDef,
    signal: usize,
    channel: u8,
    mv_per_unit: f64,
}

/// A `[[dut.avr.digital_in]]`, resolved against the DBC.
#[derive(Clone, Debug)]
struct DigitalIn {
    message: MessageDef,
    signal: usize,
    pin: (char, u8),
    threshold: f64,
    active_low: bool,
    /// The level last driven (low before the first frame of its signal).
    level: Option<bool>,
}

/// A `[[dut.avr.digital_out]]`, resolved against the DBC: `message` indexes `out_messages`.
#[derive(Clone, Debug)]
struct DigitalOut {
    message: usize,
    signal: usize,
    high: f64,
    low: f64,
    /// The level last seen (pins start low, as inputs, at reset).
    level: bool,
}

/// Firmware on a simulated AVR, wired to the DBC by `[dut.avr]`. One per trial: the MCU starts
/// from reset at the trial's t = 0.
#[derive(Debug)]
pub struct AvrDut {
    sim: Sim,
    cfg: AvrConfig,
    path: PathBuf,
    version: String,
    inputs: Vec<Input>,
    /// The pulse's DBC message and signal, and its decoder (with `[dut.avr.pwm]`).
    command: Option<(MessageDef, usize)>,
    digital_in: Vec<DigitalIn>,
    digital_out: Vec<DigitalOut>,
    /// The messages the digital outputs are sent in, each with its signals' current values.
    out_messages: Vec<(MessageDef, Vec<f64>)>,
    decoder: Option<PulseDecoder>,
    /// Frames the MCP2515 put on the bus (with `[dut.avr.mcp2515]`).
    sent: Vec<Sent>,
    frames_sent: u64,
    last_sent: SimTime,
    uart: UartLog,
    /// UART lines and other reports not yet drained by the engine.
    events: Vec<PlantEvent>,
    uart_new: Vec<String>,
    /// The event saying later UART lines are not reported has been emitted.
    uart_capped: bool,
    edges: Vec<Edge>,
    uart_bytes: Vec<u8>,
    scratch: Vec<f64>,
    failed: Option<String>,
}

/// FNV-1a, 64 bits: a stable fingerprint of the firmware for the run result.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

impl AvrDut {
    /// Checks `firmware` and loads it onto the MCU `cfg` names, wired to `dbc`, with its
    /// MCP2515 (if any) on a bus of `bitrate_bps`.
    pub fn load(
        firmware: &Path,
        cfg: &AvrConfig,
        dbc: &Dbc,
        bitrate_bps: u32,
    ) -> Result<AvrDut, AvrError> {
        let bytes = std::fs::read(firmware).map_err(|source| AvrError::Read {
            path: firmware.into(),
            source,
        })?;
        elf::check(&bytes, cfg.mcu.name, cfg.mcu.elf_arch).map_err(|source| AvrError::Elf {
            path: firmware.into(),
            source,
        })?;
        let wiring = |field: String, message: String| AvrError::Wiring { field, message };
        let find = |field: String, m: &str, s: &str| -> Result<(MessageDef, usize), AvrError> {
            let msg = dbc.message(m).ok_or_else(|| {
                wiring(
                    field.clone(),
                    format!("the scenario's DBC has no message {m}"),
                )
            })?;
            let i = msg
                .signal_index(s)
                .ok_or_else(|| wiring(field.clone(), format!("message {m} has no signal {s}")))?;
            Ok((msg.clone(), i))
        };
        let mut inputs = Vec::with_capacity(cfg.adc.len());
        for (k, a) in cfg.adc.iter().enumerate() {
            let (message, signal) = find(format!(".adc[{k}].signal"), &a.message, &a.signal)?;
            inputs.push(Input {
                message,
                signal,
                channel: a.channel,
                mv_per_unit: a.mv_per_unit,
            });
        }
        let command = match &cfg.pwm {
            Some(p) => Some(find(".pwm.signal".into(), &p.message, &p.signal)?),
            None => None,
        };
        let mut digital_in = Vec::with_capacity(cfg.digital_in.len());
        for (k, d) in cfg.digital_in.iter().enumerate() {
            let (message, signal) =
                find(format!(".digital_in[{k}].signal"), &d.message, &d.signal)?;
            digital_in.push(DigitalIn {
                message,
                signal,
                pin: d.pin,
                threshold: d.threshold,
                active_low: d.active_low,
                level: Some(false),
            });
        }
        let mut digital_out = Vec::with_capacity(cfg.digital_out.len());
        let mut out_messages: Vec<(MessageDef, Vec<f64>)> = Vec::new();
        for (k, d) in cfg.digital_out.iter().enumerate() {
            let field = format!(".digital_out[{k}].signal");
            let (message, signal) = find(field.clone(), &d.message, &d.signal)?;
            if command.as_ref().is_some_and(|(m, _)| m.id == message.id) {
                return Err(wiring(
                    field,
                    format!(
                        "message {} carries the servo pulse's signal: give the digital \
                         outputs a message of their own",
                        message.name
                    ),
                ));
            }
            let i = match out_messages.iter().position(|(m, _)| m.id == message.id) {
                Some(i) => i,
                None => {
                    // Every signal of the message starts at its value for a low pin, or 0.
                    let n = message.signals.len();
                    out_messages.push((message, vec![0.0; n]));
                    out_messages.len() - 1
                }
            };
            out_messages[i].1[signal] = d.low;
            digital_out.push(DigitalOut {
                message: i,
                signal,
                high: d.high,
                low: d.low,
                level: false,
            });
        }
        let simavr = |message: String| AvrError::Simavr {
            path: firmware.into(),
            message,
        };
        let mut sim = Sim::new(
            firmware,
            cfg.mcu.name,
            cfg.f_cpu_hz,
            cfg.pwm.as_ref().map(|p| (p.port, p.bit)),
            cfg.uart,
            cfg.vcc_mv,
        )
        .map_err(simavr)?;
        if let Some(m) = &cfg.mcp2515 {
            let chip = Mcp2515::new(m.osc_hz, bitrate_bps);
            sim.attach_mcp2515(chip, cfg.f_cpu_hz, m.cs, m.int)
                .map_err(|message| wiring(".mcp2515".into(), message))?;
        }
        for (k, d) in cfg.digital_in.iter().enumerate() {
            // Low until the first frame of its signal arrives, as a pulled-down input.
            if !sim.set_pin(d.pin, false) {
                return Err(wiring(
                    format!(".digital_in[{k}].pin"),
                    format!("simavr's {} has no port {}", cfg.mcu.name, d.pin.0),
                ));
            }
        }
        for (k, d) in cfg.digital_out.iter().enumerate() {
            sim.watch_pin(d.pin, k as u32 + 1)
                .map_err(|message| wiring(format!(".digital_out[{k}].pin"), message))?;
        }
        for (k, a) in cfg.adc.iter().enumerate() {
            if !sim.has_adc(a.channel) {
                return Err(wiring(
                    format!(".adc[{k}].channel"),
                    format!("simavr's {} has no ADC{}", cfg.mcu.name, a.channel),
                ));
            }
        }
        let width = dbc.widest_message();
        Ok(AvrDut {
            sim,
            decoder: cfg
                .pwm
                .as_ref()
                .map(|p| PulseDecoder::new(cfg.f_cpu_hz, p.min_us, p.max_us, p.max_gap_s)),
            sent: Vec::new(),
            frames_sent: 0,
            last_sent: SimTime::ZERO,
            cfg: cfg.clone(),
            path: firmware.into(),
            version: format!("fnv1a:{:016x}", fnv1a(&bytes)),
            inputs,
            command,
            digital_in,
            digital_out,
            out_messages,
            uart: UartLog::default(),
            events: Vec::new(),
            uart_new: Vec::new(),
            uart_capped: false,
            edges: Vec::new(),
            uart_bytes: Vec::new(),
            scratch: vec![0.0; width],
            failed: None,
        })
    }

    /// The UART's last lines.
    pub fn uart(&self) -> &UartLog {
        &self.uart
    }

    /// Pulses measured so far.
    pub fn pulses(&self) -> u64 {
        self.decoder.as_ref().map_or(0, PulseDecoder::pulses)
    }

    /// Frames the MCP2515 put on the bus so far.
    pub fn frames_sent(&self) -> u64 {
        self.frames_sent
    }

    /// `; MCP2515: normal mode, …`: its state for a failure reason (empty without one).
    fn mcp_state(&mut self) -> String {
        let sent = self.frames_sent;
        let Some(m) = self.sim.mcp2515() else {
            return String::new();
        };
        let mode = match m.mode() {
            Mode::Configuration if m.spi_bytes() == 0 => {
                "configuration mode (never initialised: no SPI traffic)".to_string()
            }
            Mode::Configuration => "still in configuration mode".to_string(),
            Mode::Normal => "normal mode".to_string(),
            Mode::Sleep => "sleep mode".to_string(),
            Mode::Loopback => "loopback mode (nothing reaches the bus)".to_string(),
            Mode::ListenOnly => "listen-only mode (it never transmits)".to_string(),
        };
        let timing = m.bit_timing();
        let rate = if m.matches_bus() {
            format!("{} (the bus's)", timing.describe())
        } else {
            let broken = timing.violations();
            let broken = if broken.is_empty() {
                String::new()
            } else {
                format!("; breaks DS 5.3: {}", broken.join(", "))
            };
            format!(
                "{} on a {} bit/s bus{broken}",
                timing.describe(),
                m.bus_bitrate()
            )
        };
        format!(
            "; MCP2515: {mode}, {rate}, TEC {} REC {} EFLG 0x{:02x}, {} SPI bytes, {sent} \
             frames sent, {} error frames, {} unreadable frames",
            m.tec(),
            m.rec(),
            m.read_register(reg::EFLG),
            m.spi_bytes(),
            m.error_frames(),
            m.unreadable()
        )
    }

    /// `at t = …s, PC 0x…, cycle …; UART…`: the MCU's state for a failure reason.
    fn state(&mut self) -> String {
        let cycle = self.sim.cycle();
        let log = self.sim.take_log();
        let log = if log.is_empty() {
            String::new()
        } else {
            format!("; simavr: {}", log.replace('\n', " / "))
        };
        let pulses = if self.decoder.is_some() {
            format!(", {} pulses", self.pulses())
        } else {
            String::new()
        };
        let mcp = self.mcp_state();
        format!(
            "at t = {:.6} s: PC 0x{:05x}, cycle {cycle}, interrupts {}{pulses}{mcp}{log}{}",
            time_of_cycle(cycle, self.cfg.f_cpu_hz).as_secs_f64(),
            self.sim.pc(),
            if self.sim.interrupts_on() {
                "on"
            } else {
                "off"
            },
            self.uart.summary(self.cfg.uart)
        )
    }

    /// Runs the MCU to cycle `target`, turning every completed pulse into a command in `tx`.
    fn run_to(&mut self, target: u64, tx: &mut Outbox) -> Result<(), ControllerError> {
        let stop = self.sim.run_until(target);
        self.uart_bytes.clear();
        let lost = self.sim.take_uart(&mut self.uart_bytes);
        self.uart.push(&self.uart_bytes);
        self.uart.lost(lost);
        self.report_uart();
        self.edges.clear();
        let lost = self.sim.take_edges(&mut self.edges);
        if let (Some(pwm), true) = (&self.cfg.pwm, lost > 0) {
            let pin = format!("P{}{}", pwm.port, pwm.bit);
            let s = self.state();
            return Err(ControllerError::Protocol(format!(
                "pin {pin} toggled faster than any servo pulse ({lost} edges in under {} µs) {s}",
                AVR_POLL.as_nanos() / 1000
            )));
        }
        let mut k = 0;
        while k < self.edges.len() {
            let e = self.edges[k];
            k += 1;
            if e.pin != 0 {
                self.digital_edge(e, tx)?;
                continue;
            }
            let (Some(decoder), Some(pwm), Some((command, signal))) =
                (&mut self.decoder, &self.cfg.pwm, &self.command)
            else {
                break;
            };
            match decoder.edge(e.cycle, e.high) {
                Ok(None) => {}
                Ok(Some(p)) => {
                    let value = (p.width_us - pwm.center_us) / pwm.us_per_unit;
                    let n = command.signals.len();
                    self.scratch[..n].iter_mut().for_each(|v| *v = 0.0);
                    self.scratch[*signal] = value;
                    let frame = command.encode(&self.scratch[..n]).map_err(|e| {
                        ControllerError::Protocol(format!(
                            "a {:.1} µs pulse is {value:.2} {}: {e}",
                            p.width_us, command.signals[*signal].name
                        ))
                    })?;
                    tx.push_sent(frame, time_of_cycle(p.fall_cycle, self.cfg.f_cpu_hz));
                }
                Err(f) => return Err(self.pulse_error(f)),
            }
        }
        self.take_can(tx)?;
        match stop {
            Stop::Reached => Ok(()),
            Stop::Done => Err(ControllerError::Crashed(format!(
                "simavr stopped the MCU {}",
                self.state()
            ))),
            Stop::Crashed => Err(ControllerError::Crashed(format!(
                "the MCU crashed (simavr: a bad jump, opcode or stack) {}",
                self.state()
            ))),
            Stop::SleepNoWake => Err(ControllerError::Crashed(format!(
                "the MCU went to sleep with interrupts off: nothing can wake it {}",
                self.state()
            ))),
            Stop::Reset => Err(ControllerError::Crashed(format!(
                "the MCU reset itself (watchdog or reset) {}",
                self.state()
            ))),
            Stop::BadPc => Err(ControllerError::Crashed(format!(
                "the PC left the program (a bad jump, call or return address) {}",
                self.state()
            ))),
            Stop::NullJump => Err(ControllerError::Crashed(format!(
                "the PC jumped to the reset vector without a reset (a null function pointer) {}",
                self.state()
            ))),
            Stop::Hang => Err(ControllerError::Crashed(format!(
                "the firmware hangs: a jump to itself with interrupts off (main returned, or a \
                 dead loop) {}",
                self.state()
            ))),
        }
    }

    /// An edge of digital output `e.pin`: a change of level sends its message, stamped with
    /// the edge's time.
    fn digital_edge(&mut self, e: Edge, tx: &mut Outbox) -> Result<(), ControllerError> {
        let Some(d) = self.digital_out.get_mut(e.pin as usize - 1) else {
            return Ok(());
        };
        if d.level == e.high {
            return Ok(());
        }
        d.level = e.high;
        let (message, values) = &mut self.out_messages[d.message];
        values[d.signal] = if e.high { d.high } else { d.low };
        let frame = message.encode(values).map_err(|err| {
            ControllerError::Protocol(format!(
                "digital output {} = {}: {err}",
                message.signals[d.signal].name, values[d.signal]
            ))
        })?;
        tx.push_sent(frame, time_of_cycle(e.cycle, self.cfg.f_cpu_hz));
        Ok(())
    }

    /// Drives the digital inputs wired to the signals of `frame`.
    fn drive_inputs(&mut self, frame: &CanFrame) {
        let id = frame.id();
        for d in &mut self.digital_in {
            let n = d.message.signals.len();
            // A frame that fails to decode leaves the pin as it was.
            if d.message.id != id || d.message.decode(frame, &mut self.scratch[..n]).is_err() {
                continue;
            }
            let level = (self.scratch[d.signal] >= d.threshold) != d.active_low;
            if d.level != Some(level) {
                d.level = Some(level);
                // The pin exists: load drove it once already.
                self.sim.set_pin(d.pin, level);
            }
        }
    }

    /// Turns the UART lines completed so far into `uart` events at the MCU's current time.
    fn report_uart(&mut self) {
        self.uart.take_new(&mut self.uart_new);
        if self.uart_new.is_empty() && (self.uart_capped || self.uart.unreported() == 0) {
            return;
        }
        let t = time_of_cycle(self.sim.cycle(), self.cfg.f_cpu_hz);
        let uart = self.cfg.uart;
        for line in self.uart_new.drain(..) {
            self.events.push(PlantEvent {
                t,
                kind: "uart",
                detail: format!("UART{uart}: {line}"),
            });
        }
        if !self.uart_capped && self.uart.unreported() > 0 {
            self.uart_capped = true;
            self.events.push(PlantEvent {
                t,
                kind: "uart",
                detail: format!(
                    "UART{uart}: {UART_EVENT_LINES} lines reported; later lines are not \
                     (the last {} are quoted if the trial fails)",
                    super::UART_LINES
                ),
            });
        }
    }

    /// Moves the frames the MCP2515 put on the bus into `tx`, each stamped with the time its
    /// transmission started; ends the trial when the controller is error-passive or bus-off.
    fn take_can(&mut self, tx: &mut Outbox) -> Result<(), ControllerError> {
        if self.sim.mcp2515_poisoned() {
            let s = self.state();
            return Err(ControllerError::Crashed(format!(
                "the MCP2515 model failed (a harness bug, not the firmware's) {s}"
            )));
        }
        let Some(m) = self.sim.mcp2515() else {
            return Ok(());
        };
        m.take_sent(&mut self.sent);
        let flags = m.read_register(reg::EFLG);
        for s in self.sent.drain(..) {
            tx.push_sent(s.frame, s.t);
            self.frames_sent += 1;
            self.last_sent = self.last_sent.max(s.t);
        }
        if flags & (eflg::TXEP | eflg::TXBO) != 0 {
            let what = if flags & eflg::TXBO != 0 {
                "bus-off"
            } else {
                "error-passive"
            };
            let s = self.state();
            return Err(ControllerError::Protocol(format!(
                "the MCP2515 went {what}: its transmissions end in error frames {s}"
            )));
        }
        Ok(())
    }

    /// No frame from the MCP2515 for its `max_gap_s`.
    fn check_can_gap(&mut self, now: SimTime) -> Result<(), ControllerError> {
        let Some(m) = &self.cfg.mcp2515 else {
            return Ok(());
        };
        let max_gap_s = m.max_gap_s;
        let gap = now.saturating_sub(self.last_sent);
        if gap.as_secs_f64() <= max_gap_s {
            return Ok(());
        }
        let what = if self.frames_sent == 0 {
            "no frame from the MCP2515 on the bus from the start".to_string()
        } else {
            format!(
                "the MCP2515's frames stopped: none since {:.6} s",
                self.last_sent.as_secs_f64()
            )
        };
        let s = self.state();
        Err(ControllerError::TimedOut(format!(
            "{what} (longer than max_gap_s = {max_gap_s} s) {s}"
        )))
    }

    fn pulse_error(&mut self, f: PulseFault) -> ControllerError {
        let Some(pwm) = &self.cfg.pwm else {
            return ControllerError::Protocol(format!("{f:?}"));
        };
        let pin = format!("P{}{}", pwm.port, pwm.bit);
        let f_cpu = self.cfg.f_cpu_hz;
        let (min_us, max_us, max_gap_s) = (pwm.min_us, pwm.max_us, pwm.max_gap_s);
        match f {
            PulseFault::OutOfRange {
                width_us,
                fall_cycle,
            } => ControllerError::Protocol(format!(
                "a {width_us:.1} µs pulse on {pin} ending at {:.6} s, outside the servo's \
                 {min_us}..={max_us} µs {}",
                time_of_cycle(fall_cycle, f_cpu).as_secs_f64(),
                self.state()
            )),
            PulseFault::Gap {
                last_edge_cycle,
                ever_pulsed,
            } => {
                let what = if ever_pulsed {
                    format!(
                        "the pulses on {pin} stopped: no edge since {:.6} s",
                        time_of_cycle(last_edge_cycle, f_cpu).as_secs_f64()
                    )
                } else if last_edge_cycle == 0 {
                    format!("no servo pulse on {pin} from the start")
                } else {
                    format!(
                        "no complete servo pulse on {pin}: no edge since {:.6} s",
                        time_of_cycle(last_edge_cycle, f_cpu).as_secs_f64()
                    )
                };
                ControllerError::TimedOut(format!(
                    "{what} (longer than max_gap_s = {max_gap_s} s) {}",
                    self.state()
                ))
            }
        }
    }
}

impl Controller for AvrDut {
    fn info(&self) -> DutInfo {
        DutInfo {
            name: self
                .path
                .file_name()
                .map_or("firmware".into(), |n| n.to_string_lossy().into_owned()),
            transport: format!(
                "avr ({} @ {} MHz on simavr, {})",
                self.cfg.mcu.name,
                f64::from(self.cfg.f_cpu_hz) / 1e6,
                self.path.display()
            ),
            version: Some(self.version.clone()),
        }
    }

    fn step(
        &mut self,
        now: SimTime,
        rx: &[TimedFrame],
        tx: &mut Outbox,
    ) -> Result<Step, ControllerError> {
        if let Some(reason) = &self.failed {
            return Err(ControllerError::Crashed(reason.clone()));
        }
        let f_cpu = self.cfg.f_cpu_hz;
        let result = (|| {
            for f in rx {
                // Each input changes at the cycle its frame came off the wire.
                self.run_to(cycles_at(f.t.min(now), f_cpu), tx)?;
                let id = f.frame.id();
                for k in 0..self.inputs.len() {
                    let input = &self.inputs[k];
                    let n = input.message.signals.len();
                    // A frame that fails to decode is ignored, as firmware drops a bad frame.
                    if input.message.id != id
                        || input
                            .message
                            .decode(&f.frame, &mut self.scratch[..n])
                            .is_err()
                    {
                        continue;
                    }
                    let mv = millivolts(
                        self.scratch[input.signal],
                        input.mv_per_unit,
                        self.cfg.vcc_mv,
                    );
                    let channel = input.channel;
                    self.sim.set_adc_mv(channel, mv);
                }
                self.drive_inputs(&f.frame);
                if let Some(m) = self.sim.mcp2515() {
                    // A frame the MCP2515's filters reject, or that overflows its buffers, is
                    // its business: the firmware sees EFLG.
                    m.receive(&f.frame, f.t.min(now));
                    self.sim.sync_mcp2515();
                }
            }
            self.run_to(cycles_at(now, f_cpu), tx)?;
            if let Some(d) = &self.decoder {
                let cycle = self.sim.cycle();
                d.check_gap(cycle).map_err(|f| self.pulse_error(f))?;
            }
            self.check_can_gap(now)
        })();
        if let Err(e) = &result {
            self.failed = Some(e.to_string());
        }
        result.map(|()| Step::ON_TIME)
    }

    /// Lockstep only: simavr runs at its own pace, so the MCU cannot be paced by the wall
    /// clock. Bus faults: the firmware's commands (its pulses as measured, or its MCP2515's
    /// frames) and the frames it receives cross the simulated bus, so `drop`, `corrupt`,
    /// `delay` and `duplicate` reach it as on a wire; a `bus_off` of node DUT drops its frames
    /// on the bus, but the emulated MCP2515's TEC and EFLG do not show it. The MCU runs on its
    /// own clock (its cycle count): the engine collects its frames every [`AVR_POLL`].
    fn capabilities(&self) -> Capabilities {
        Capabilities {
            own_clock: Some(AVR_POLL),
            ..crate::external::capabilities::AVR
        }
    }

    /// The MCP2515's failed attempts: a controller at another bit rate than the bus's puts
    /// error frames on the wire and never a frame.
    fn error_frames(&self) -> u64 {
        self.sim.mcp2515_ref().map_or(0, Mcp2515::error_frames)
    }

    /// The UART's lines, as events of kind `uart` (the first [`UART_EVENT_LINES`] of the
    /// trial, then one saying the rest are not reported).
    fn drain_events(&mut self, out: &mut Vec<PlantEvent>) {
        out.append(&mut self.events);
    }
}

#[cfg(test)]
mod tests;
