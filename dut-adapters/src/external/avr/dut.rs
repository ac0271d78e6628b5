//! [`AvrDut`]: the [`Controller`] that runs firmware on a simulated MCU (see the module docs).

use super::config::AvrConfig;
use super::elf::{self, ElfError};
use super::pulse::{PulseDecoder, PulseFault};
use super::sim::{Edge, Sim, Stop};
use super::{cycles_at, millivolts, time_of_cycle, UartLog, AVR_POLL};
use hilbench_core::dbc::{Dbc, MessageDef};
use hilbench_core::{
    CanFrame, Capabilities, Controller, ControllerError, DutInfo, Frame, SimTime, TimedFrame,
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

/// Firmware on a simulated AVR, wired to the DBC by `[dut.avr]`. One per trial: the MCU starts
/// from reset at the trial's t = 0.
#[derive(Debug)]
pub struct AvrDut {
    sim: Sim,
    cfg: AvrConfig,
    path: PathBuf,
    version: String,
    inputs: Vec<Input>,
    command: MessageDef,
    command_signal: usize,
    decoder: PulseDecoder,
    uart: UartLog,
    edges: Vec<Edge>,
    uart_bytes: Vec<u8>,
    scratch: Vec<f64>,
    tx_ages: Vec<SimTime>,
    failed: Option<String>,
}

/// FNV-1a, 64 bits: a stable fingerprint of the firmware for the run result.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

impl AvrDut {
    /// Checks `firmware` and loads it onto the MCU `cfg` names, wired to `dbc`.
    pub fn load(firmware: &Path, cfg: &AvrConfig, dbc: &Dbc) -> Result<AvrDut, AvrError> {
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
        let (command, command_signal) =
            find(".pwm.signal".into(), &cfg.pwm.message, &cfg.pwm.signal)?;
        let sim = Sim::new(
            firmware,
            cfg.mcu.name,
            cfg.f_cpu_hz,
            cfg.pwm.port,
            cfg.pwm.bit,
            cfg.uart,
            cfg.vcc_mv,
        )
        .map_err(|message| AvrError::Simavr {
            path: firmware.into(),
            message,
        })?;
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
            decoder: PulseDecoder::new(
                cfg.f_cpu_hz,
                cfg.pwm.min_us,
                cfg.pwm.max_us,
                cfg.pwm.max_gap_s,
            ),
            cfg: cfg.clone(),
            path: firmware.into(),
            version: format!("fnv1a:{:016x}", fnv1a(&bytes)),
            inputs,
            command,
            command_signal,
            uart: UartLog::default(),
            edges: Vec::new(),
            uart_bytes: Vec::new(),
            scratch: vec![0.0; width],
            tx_ages: Vec::new(),
            failed: None,
        })
    }

    /// The UART's last lines.
    pub fn uart(&self) -> &UartLog {
        &self.uart
    }

    /// Pulses measured so far.
    pub fn pulses(&self) -> u64 {
        self.decoder.pulses()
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
        format!(
            "at t = {:.6} s: PC 0x{:05x}, cycle {cycle}, interrupts {}, {} pulses{log}{}",
            time_of_cycle(cycle, self.cfg.f_cpu_hz).as_secs_f64(),
            self.sim.pc(),
            if self.sim.interrupts_on() {
                "on"
            } else {
                "off"
            },
            self.decoder.pulses(),
            self.uart.summary(self.cfg.uart)
        )
    }

    /// Runs the MCU to cycle `target`, turning every completed pulse into a command in `tx`.
    fn run_to(
        &mut self,
        target: u64,
        now: SimTime,
        tx: &mut Vec<CanFrame>,
    ) -> Result<(), ControllerError> {
        let stop = self.sim.run_until(target);
        self.uart_bytes.clear();
        let lost = self.sim.take_uart(&mut self.uart_bytes);
        self.uart.push(&self.uart_bytes);
        self.uart.lost(lost);
        self.edges.clear();
        let lost = self.sim.take_edges(&mut self.edges);
        if lost > 0 {
            let s = self.state();
            return Err(ControllerError::Protocol(format!(
                "pin P{}{} toggled faster than any servo pulse ({lost} edges in under {} µs) {s}",
                self.cfg.pwm.port,
                self.cfg.pwm.bit,
                AVR_POLL.as_nanos() / 1000
            )));
        }
        let mut k = 0;
        while k < self.edges.len() {
            let e = self.edges[k];
            k += 1;
            match self.decoder.edge(e.cycle, e.high) {
                Ok(None) => {}
                Ok(Some(p)) => {
                    let pwm = &self.cfg.pwm;
                    let value = (p.width_us - pwm.center_us) / pwm.us_per_unit;
                    let n = self.command.signals.len();
                    self.scratch[..n].iter_mut().for_each(|v| *v = 0.0);
                    self.scratch[self.command_signal] = value;
                    let frame = self.command.encode(&self.scratch[..n]).map_err(|e| {
                        ControllerError::Protocol(format!(
                            "a {:.1} µs pulse is {value:.2} {}: {e}",
                            p.width_us, self.command.signals[self.command_signal].name
                        ))
                    })?;
                    tx.push(frame);
                    let at = time_of_cycle(p.fall_cycle, self.cfg.f_cpu_hz);
                    self.tx_ages.push(now.saturating_sub(at));
                }
                Err(f) => return Err(self.pulse_error(f)),
            }
        }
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

    fn pulse_error(&mut self, f: PulseFault) -> ControllerError {
        let pin = format!("P{}{}", self.cfg.pwm.port, self.cfg.pwm.bit);
        let f_cpu = self.cfg.f_cpu_hz;
        let (min_us, max_us, max_gap_s) = (
            self.cfg.pwm.min_us,
            self.cfg.pwm.max_us,
            self.cfg.pwm.max_gap_s,
        );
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
        tx: &mut Vec<CanFrame>,
    ) -> Result<(), ControllerError> {
        if let Some(reason) = &self.failed {
            return Err(ControllerError::Crashed(reason.clone()));
        }
        self.tx_ages.clear();
        let f_cpu = self.cfg.f_cpu_hz;
        let result = (|| {
            for f in rx {
                // Each input changes at the cycle its frame came off the wire.
                self.run_to(cycles_at(f.t.min(now), f_cpu), now, tx)?;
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
            }
            self.run_to(cycles_at(now, f_cpu), now, tx)?;
            self.decoder
                .check_gap(self.sim.cycle())
                .map_err(|f| self.pulse_error(f))
        })();
        if let Err(e) = &result {
            self.failed = Some(e.to_string());
        }
        result
    }

    fn capabilities(&self) -> Capabilities {
        Capabilities {
            lockstep: true,
            realtime: false,
            bus_faults: true,
        }
    }

    fn poll_period(&self) -> Option<SimTime> {
        Some(AVR_POLL)
    }

    fn tx_age(&self, k: usize) -> SimTime {
        self.tx_ages.get(k).copied().unwrap_or(SimTime::ZERO)
    }
}
