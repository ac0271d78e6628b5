//! `[dut.avr]`: which MCU, its clock, and how its pins are wired to the scenario's DBC signals.
//!
//! ```toml
//! [dut.avr]
//! mcu = "atmega2560"        # atmega2560 | atmega328p
//! f_cpu_hz = 16000000       # the board's crystal
//! vcc_mv = 5000             # Vcc = AVcc = AREF
//! uart = 0                  # UART whose output goes to the run's log
//!
//! [[dut.avr.adc]]           # an analog input, refreshed from a DBC signal as it arrives
//! channel = 0
//! signal = "ServoFeedback.pot_adc_counts"
//! mv_per_unit = 4.887585532746823   # 5000 mV / 1023 counts
//!
//! [dut.avr.pwm]             # a servo pulse output, read from the pin's edges
//! pin = "PB5"
//! signal = "ServoCommand.servo_write"
//! center_us = 1500.0        # the pulse width of signal value 0
//! us_per_unit = 10.0
//! min_us = 500.0            # a shorter or longer pulse ends the trial
//! max_us = 2500.0
//! max_gap_s = 0.040         # no edge for longer than this ends the trial
//!
//! [dut.avr.mcp2515]         # or (and): an MCP2515 CAN controller on the SPI bus
//! cs = "PB0"                # its chip select, driven by the firmware
//! int = "PE4"               # its INT output (active low), an input of the MCU
//! osc_hz = 16000000         # the shield's crystal (16 MHz: Seeed, SparkFun; 8 MHz: many modules)
//! max_gap_s = 0.040         # no frame from it on the bus for longer than this ends the trial
//!
//! [[dut.avr.digital_in]]    # a digital input, set from a DBC signal as it arrives
//! pin = "PD2"
//! signal = "CpmFeedback.limit_fwd"
//! threshold = 0.5           # the pin is high while the signal is >= threshold
//! active_low = false        # true: low while >= threshold (a switch to ground)
//!
//! [[dut.avr.digital_out]]   # a digital output, read from the pin's edges
//! pin = "PD3"
//! signal = "CpmCommand.drive_enable"
//! high = 1.0                # the signal's value while the pin is high
//! low = 0.0                 # and while it is low
//! ```
//!
//! At least one of `pwm`, `mcp2515` and `digital_out` is needed: it is how commands leave the
//! firmware. The SPI bus itself (SCK, MOSI, MISO) is the MCU's own and not named. (The signals
//! above mix the servo's and the CPM's DBCs, to show each kind of pin.)
//!
//! Parsed into [`AvrConfig`], whose existence proves every pin exists on the MCU and every
//! range holds.

use serde::Deserialize;

/// An MCU the adapter knows: its simavr name, the ELF architecture its code is built for
/// (`EF_AVR_MACH`), its ports, ADC channels and UARTs.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Mcu {
    /// simavr's and avr-gcc's name, e.g. `atmega2560`.
    pub name: &'static str,
    /// The avr-gcc architecture (`-mmcu` family) its ELF files carry in `e_flags`: 5 for
    /// `avr5` (ATmega328P), 6 for `avr6` (ATmega2560).
    pub elf_arch: u32,
    /// Its I/O ports (letters).
    pub ports: &'static str,
    /// Its single-ended ADC inputs.
    pub adc_channels: u8,
    /// Its USARTs.
    pub uarts: u8,
}

/// The MCUs the adapter has been checked with.
pub const MCUS: &[Mcu] = &[
    // ATmega2560 datasheet (DS2549), sections 1 and 26: ports A-L (no I), ADC0-ADC15, USART0-3.
    Mcu {
        name: "atmega2560",
        elf_arch: 6,
        ports: "ABCDEFGHJKL",
        adc_channels: 16,
        uarts: 4,
    },
    // ATmega328P datasheet (DS40002061), sections 1 and 24: ports B-D, ADC0-ADC7, USART0.
    Mcu {
        name: "atmega328p",
        elf_arch: 5,
        ports: "BCD",
        adc_channels: 8,
        uarts: 1,
    },
];

/// A `[[dut.avr.adc]]` input.
#[derive(Clone, Debug, PartialEq)]
pub struct AdcInput {
    /// ADC channel.
    pub channel: u8,
    /// DBC message name.
    pub message: String,
    /// DBC signal name.
    pub signal: String,
    /// Millivolts per unit of the signal.
    pub mv_per_unit: f64,
}

/// `[dut.avr.pwm]`: a servo pulse output.
#[derive(Clone, Debug, PartialEq)]
pub struct PwmOutput {
    /// Port letter.
    pub port: char,
    /// Bit 0..=7.
    pub bit: u8,
    /// DBC message name.
    pub message: String,
    /// DBC signal name.
    pub signal: String,
    /// Pulse width of signal value 0, µs.
    pub center_us: f64,
    /// µs of pulse per unit of the signal.
    pub us_per_unit: f64,
    /// Shortest accepted pulse, µs.
    pub min_us: f64,
    /// Longest accepted pulse, µs.
    pub max_us: f64,
    /// Longest accepted time without an edge, s.
    pub max_gap_s: f64,
}

/// A `[[dut.avr.digital_in]]` input.
#[derive(Clone, Debug, PartialEq)]
pub struct DigitalInput {
    /// (port, bit).
    pub pin: (char, u8),
    /// DBC message name.
    pub message: String,
    /// DBC signal name.
    pub signal: String,
    /// The pin is high while the signal is at least this (low, if `active_low`).
    pub threshold: f64,
    /// Low while at or above the threshold.
    pub active_low: bool,
}

/// A `[[dut.avr.digital_out]]` output.
#[derive(Clone, Debug, PartialEq)]
pub struct DigitalOutput {
    /// (port, bit).
    pub pin: (char, u8),
    /// DBC message name.
    pub message: String,
    /// DBC signal name.
    pub signal: String,
    /// The signal's value while the pin is high.
    pub high: f64,
    /// The signal's value while the pin is low.
    pub low: f64,
}

/// A checked `[dut.avr]`.
#[derive(Clone, Debug, PartialEq)]
pub struct AvrConfig {
    /// The MCU.
    pub mcu: Mcu,
    /// Clock, Hz.
    pub f_cpu_hz: u32,
    /// Supply and ADC reference, mV.
    pub vcc_mv: u32,
    /// UART captured into the log.
    pub uart: u8,
    /// Analog inputs.
    pub adc: Vec<AdcInput>,
    /// The servo output.
    pub pwm: Option<PwmOutput>,
    /// The CAN controller.
    pub mcp2515: Option<Mcp2515Wiring>,
    /// Digital inputs.
    pub digital_in: Vec<DigitalInput>,
    /// Digital outputs.
    pub digital_out: Vec<DigitalOutput>,
}

/// `[dut.avr.mcp2515]`: an MCP2515 on the SPI bus, bridged to the simulated CAN bus.
#[derive(Clone, Debug, PartialEq)]
pub struct Mcp2515Wiring {
    /// Chip select (port, bit), an output of the MCU.
    pub cs: (char, u8),
    /// INT (port, bit), an input of the MCU.
    pub int: (char, u8),
    /// The MCP2515's crystal, Hz.
    pub osc_hz: u32,
    /// Longest accepted time without a frame from it on the bus, s.
    pub max_gap_s: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAvr {
    #[serde(default = "default_mcu")]
    mcu: String,
    #[serde(default = "default_f_cpu")]
    f_cpu_hz: u32,
    #[serde(default = "default_vcc")]
    vcc_mv: u32,
    #[serde(default)]
    uart: u8,
    #[serde(default)]
    adc: Vec<RawAdc>,
    pwm: Option<RawPwm>,
    mcp2515: Option<RawMcp2515>,
    #[serde(default)]
    digital_in: Vec<RawDigitalIn>,
    #[serde(default)]
    digital_out: Vec<RawDigitalOut>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDigitalIn {
    pin: String,
    signal: String,
    #[serde(default = "default_threshold")]
    threshold: f64,
    #[serde(default)]
    active_low: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDigitalOut {
    pin: String,
    signal: String,
    #[serde(default = "default_high")]
    high: f64,
    #[serde(default)]
    low: f64,
}

fn default_threshold() -> f64 {
    0.5
}
fn default_high() -> f64 {
    1.0
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMcp2515 {
    cs: String,
    int: String,
    #[serde(default = "default_osc")]
    osc_hz: u32,
    #[serde(default = "default_max_gap")]
    max_gap_s: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAdc {
    channel: u8,
    signal: String,
    mv_per_unit: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPwm {
    pin: String,
    signal: String,
    #[serde(default = "default_center")]
    center_us: f64,
    #[serde(default = "default_us_per_unit")]
    us_per_unit: f64,
    #[serde(default = "default_min_us")]
    min_us: f64,
    #[serde(default = "default_max_us")]
    max_us: f64,
    #[serde(default = "default_max_gap")]
    max_gap_s: f64,
}

fn default_mcu() -> String {
    "atmega2560".into()
}
fn default_f_cpu() -> u32 {
    16_000_000
}
fn default_vcc() -> u32 {
    5000
}
fn default_osc() -> u32 {
    16_000_000
}
fn default_center() -> f64 {
    1500.0
}
fn default_us_per_unit() -> f64 {
    10.0
}
fn default_min_us() -> f64 {
    500.0
}
fn default_max_us() -> f64 {
    2500.0
}
fn default_max_gap() -> f64 {
    0.040
}

/// Why a `[dut.avr]` table is refused; each names the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("dut.avr{field}: {message}")]
pub struct ConfigError {
    /// The field, e.g. `.pwm.pin` (empty for the whole table).
    pub field: String,
    /// What is wrong.
    pub message: String,
}

fn err(field: impl Into<String>, message: impl Into<String>) -> ConfigError {
    ConfigError {
        field: field.into(),
        message: message.into(),
    }
}

/// `MESSAGE.SIGNAL` split in two.
fn split_signal(field: &str, s: &str) -> Result<(String, String), ConfigError> {
    match s.split_once('.') {
        Some((m, sig)) if !m.is_empty() && !sig.is_empty() => Ok((m.into(), sig.into())),
        _ => Err(err(
            field,
            format!("\"{s}\": expected MESSAGE.SIGNAL, e.g. \"ServoCommand.servo_write\""),
        )),
    }
}

impl AvrConfig {
    /// Parses and checks `[dut.avr]` (`None`: the table is missing).
    pub fn from_table(table: Option<&toml::Table>) -> Result<AvrConfig, ConfigError> {
        let table = table.ok_or_else(|| {
            err(
                "",
                "missing: --dut avr: needs the MCU's pin map in the scenario \
                 (see scenarios/servo/step_avr.toml)",
            )
        })?;
        let raw = RawAvr::deserialize(toml::Value::Table(table.clone()))
            .map_err(|e| err("", e.to_string().trim_end().to_string()))?;
        let mcu = *MCUS.iter().find(|m| m.name == raw.mcu).ok_or_else(|| {
            let known: Vec<&str> = MCUS.iter().map(|m| m.name).collect();
            err(
                ".mcu",
                format!("\"{}\": allowed {}", raw.mcu, known.join(", ")),
            )
        })?;
        if !(1_000_000..=32_000_000).contains(&raw.f_cpu_hz) {
            return Err(err(
                ".f_cpu_hz",
                format!("{}: allowed 1000000..=32000000", raw.f_cpu_hz),
            ));
        }
        if !(1800..=5500).contains(&raw.vcc_mv) {
            return Err(err(
                ".vcc_mv",
                format!("{}: allowed 1800..=5500", raw.vcc_mv),
            ));
        }
        if raw.uart >= mcu.uarts {
            return Err(err(
                ".uart",
                format!(
                    "{}: the {} has UART 0..={}",
                    raw.uart,
                    mcu.name,
                    mcu.uarts - 1
                ),
            ));
        }
        let mut adc = Vec::with_capacity(raw.adc.len());
        for (i, a) in raw.adc.iter().enumerate() {
            let f = |name: &str| format!(".adc[{i}].{name}");
            if a.channel >= mcu.adc_channels {
                return Err(err(
                    f("channel"),
                    format!(
                        "ADC{}: the {} has ADC0..=ADC{}",
                        a.channel,
                        mcu.name,
                        mcu.adc_channels - 1
                    ),
                ));
            }
            if adc.iter().any(|b: &AdcInput| b.channel == a.channel) {
                return Err(err(
                    f("channel"),
                    format!("ADC{} is wired twice", a.channel),
                ));
            }
            if !(1e-6..=1e6).contains(&a.mv_per_unit.abs()) {
                return Err(err(
                    f("mv_per_unit"),
                    format!("{}: allowed ±1e-6..=1e6", a.mv_per_unit),
                ));
            }
            let (message, signal) = split_signal(&f("signal"), &a.signal)?;
            adc.push(AdcInput {
                channel: a.channel,
                message,
                signal,
                mv_per_unit: a.mv_per_unit,
            });
        }
        let pwm = match &raw.pwm {
            Some(p) => Some(pwm_output(p, &mcu)?),
            None => None,
        };
        let mcp2515 = match &raw.mcp2515 {
            Some(m) => Some(mcp2515_wiring(m, &mcu, pwm.as_ref())?),
            None => None,
        };
        // Every pin the map names so far, with its field, so no pin is wired twice.
        let mut used: Vec<((char, u8), String)> = Vec::new();
        if let Some(p) = &pwm {
            used.push(((p.port, p.bit), ".pwm.pin".into()));
        }
        if let Some(m) = &mcp2515 {
            used.push((m.cs, ".mcp2515.cs".into()));
            used.push((m.int, ".mcp2515.int".into()));
        }
        let mut claim = |pin: (char, u8), field: String| -> Result<(), ConfigError> {
            if let Some((_, other)) = used.iter().find(|(p, _)| *p == pin) {
                return Err(err(
                    field,
                    format!("P{}{} is wired as dut.avr{other} already", pin.0, pin.1),
                ));
            }
            used.push((pin, field));
            Ok(())
        };
        let mut digital_in = Vec::with_capacity(raw.digital_in.len());
        for (i, d) in raw.digital_in.iter().enumerate() {
            let f = |name: &str| format!(".digital_in[{i}].{name}");
            let pin = parse_pin(&f("pin"), &d.pin, &mcu)?;
            claim(pin, f("pin"))?;
            let (message, signal) = split_signal(&f("signal"), &d.signal)?;
            if !d.threshold.is_finite() {
                return Err(err(
                    f("threshold"),
                    format!("{}: not a number", d.threshold),
                ));
            }
            digital_in.push(DigitalInput {
                pin,
                message,
                signal,
                threshold: d.threshold,
                active_low: d.active_low,
            });
        }
        let mut digital_out = Vec::with_capacity(raw.digital_out.len());
        for (i, d) in raw.digital_out.iter().enumerate() {
            let f = |name: &str| format!(".digital_out[{i}].{name}");
            let pin = parse_pin(&f("pin"), &d.pin, &mcu)?;
            claim(pin, f("pin"))?;
            let (message, signal) = split_signal(&f("signal"), &d.signal)?;
            for (name, v) in [("high", d.high), ("low", d.low)] {
                if !v.is_finite() {
                    return Err(err(f(name), format!("{v}: not a number")));
                }
            }
            digital_out.push(DigitalOutput {
                pin,
                message,
                signal,
                high: d.high,
                low: d.low,
            });
        }
        if digital_out.len() > MAX_DIGITAL_OUT {
            return Err(err(
                ".digital_out",
                format!("{} outputs: at most {MAX_DIGITAL_OUT}", digital_out.len()),
            ));
        }
        if pwm.is_none() && mcp2515.is_none() && digital_out.is_empty() {
            return Err(err(
                "",
                "needs [dut.avr.pwm] (a servo pulse pin), [dut.avr.mcp2515] (a CAN \
                 controller) or [[dut.avr.digital_out]] (output pins): how the firmware's \
                 commands leave it",
            ));
        }
        Ok(AvrConfig {
            mcu,
            f_cpu_hz: raw.f_cpu_hz,
            vcc_mv: raw.vcc_mv,
            uart: raw.uart,
            adc,
            pwm,
            mcp2515,
            digital_in,
            digital_out,
        })
    }
}

/// Most `[[dut.avr.digital_out]]` pins (the shim watches at most 16 pins, the pulse's one).
pub const MAX_DIGITAL_OUT: usize = 15;

fn pwm_output(p: &RawPwm, mcu: &Mcu) -> Result<PwmOutput, ConfigError> {
    let (port, bit) = parse_pin(".pwm.pin", &p.pin, mcu)?;
    let (message, signal) = split_signal(".pwm.signal", &p.signal)?;
    let checks: [(&str, f64, std::ops::RangeInclusive<f64>); 5] = [
        ("center_us", p.center_us, 100.0..=20_000.0),
        ("us_per_unit", p.us_per_unit, 1e-3..=1e4),
        ("min_us", p.min_us, 0.0..=20_000.0),
        ("max_us", p.max_us, 1.0..=20_000.0),
        ("max_gap_s", p.max_gap_s, 1e-3..=10.0),
    ];
    for (name, v, r) in checks {
        if !r.contains(&v) {
            return Err(err(
                format!(".pwm.{name}"),
                format!("{v}: allowed {}..={}", r.start(), r.end()),
            ));
        }
    }
    if p.min_us >= p.max_us {
        return Err(err(
            ".pwm.min_us",
            format!("{} is not below max_us = {}", p.min_us, p.max_us),
        ));
    }
    Ok(PwmOutput {
        port,
        bit,
        message,
        signal,
        center_us: p.center_us,
        us_per_unit: p.us_per_unit,
        min_us: p.min_us,
        max_us: p.max_us,
        max_gap_s: p.max_gap_s,
    })
}

fn mcp2515_wiring(
    m: &RawMcp2515,
    mcu: &Mcu,
    pwm: Option<&PwmOutput>,
) -> Result<Mcp2515Wiring, ConfigError> {
    let cs = parse_pin(".mcp2515.cs", &m.cs, mcu)?;
    let int = parse_pin(".mcp2515.int", &m.int, mcu)?;
    if cs == int {
        return Err(err(
            ".mcp2515.int",
            format!("\"{}\" is the chip select too", m.int),
        ));
    }
    if let Some(p) = pwm {
        for (field, pin, name) in [(".mcp2515.cs", cs, &m.cs), (".mcp2515.int", int, &m.int)] {
            if pin == (p.port, p.bit) {
                return Err(err(field, format!("\"{name}\" is the servo pulse pin too")));
            }
        }
    }
    // The MCP2515 runs from 1 to 25 MHz (DS20001801, Table 13-5: F_OSC).
    if !(1_000_000..=25_000_000).contains(&m.osc_hz) {
        return Err(err(
            ".mcp2515.osc_hz",
            format!("{}: allowed 1000000..=25000000", m.osc_hz),
        ));
    }
    if !(1e-3..=10.0).contains(&m.max_gap_s) {
        return Err(err(
            ".mcp2515.max_gap_s",
            format!("{}: allowed 0.001..=10", m.max_gap_s),
        ));
    }
    Ok(Mcp2515Wiring {
        cs,
        int,
        osc_hz: m.osc_hz,
        max_gap_s: m.max_gap_s,
    })
}

/// `PB5` → (`B`, 5), checked against the MCU's ports.
fn parse_pin(field: &str, pin: &str, mcu: &Mcu) -> Result<(char, u8), ConfigError> {
    let bad = |why: String| err(field, format!("\"{pin}\": {why}"));
    let mut chars = pin.chars();
    let (Some('P'), Some(port), Some(bit), None) =
        (chars.next(), chars.next(), chars.next(), chars.next())
    else {
        return Err(bad("expected a port pin such as \"PB5\"".into()));
    };
    let port = port.to_ascii_uppercase();
    if !mcu.ports.contains(port) {
        return Err(bad(format!(
            "the {} has no port {port} (ports {})",
            mcu.name, mcu.ports
        )));
    }
    match bit.to_digit(10) {
        Some(b) if b <= 7 => Ok((port, b as u8)),
        _ => Err(bad("the bit must be 0..=7".into())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(s: &str) -> toml::Table {
        toml::from_str(s).expect("toml")
    }

    const OK: &str = r#"
        [[adc]]
        channel = 0
        signal = "ServoFeedback.pot_adc_counts"
        mv_per_unit = 4.887585532746823
        [pwm]
        pin = "PB5"
        signal = "ServoCommand.servo_write"
    "#;

    #[test]
    fn defaults_are_the_mega_2560() {
        let c = AvrConfig::from_table(Some(&table(OK))).expect("config");
        assert_eq!(c.mcu.name, "atmega2560");
        assert_eq!((c.f_cpu_hz, c.vcc_mv), (16_000_000, 5000));
        let pwm = c.pwm.expect("pwm");
        assert_eq!((pwm.port, pwm.bit), ('B', 5));
        assert_eq!(pwm.message, "ServoCommand");
        assert_eq!(c.mcp2515, None);
        assert_eq!(c.adc[0].signal, "pot_adc_counts");
    }

    #[test]
    fn a_pin_or_channel_the_mcu_lacks_names_the_field() {
        let on_328p = |body: &str| {
            AvrConfig::from_table(Some(&table(&format!("mcu = \"atmega328p\"\n{body}"))))
        };
        // The 328P has PB5 and ADC0: the default map fits it.
        assert!(on_328p(OK).is_ok());
        let e = on_328p(&OK.replace("PB5", "PL3")).expect_err("no port L");
        assert_eq!(e.field, ".pwm.pin");
        assert!(e.message.contains("no port L"), "{e}");
        let e = on_328p(&OK.replace("channel = 0", "channel = 9")).expect_err("no ADC9");
        assert_eq!(e.field, ".adc[0].channel");
        assert!(e.to_string().contains("ADC0..=ADC7"), "{e}");
        let e = AvrConfig::from_table(Some(&table(&OK.replace("PB5", "PB9")))).expect_err("bit");
        assert_eq!(e.field, ".pwm.pin");
        let e = AvrConfig::from_table(Some(&table(&format!("uart = 4\n{OK}")))).expect_err("uart");
        assert_eq!(e.field, ".uart");
    }

    const CAN: &str = r#"
        [mcp2515]
        cs = "PB0"
        int = "PE4"
    "#;

    #[test]
    fn an_mcp2515_is_wired_by_two_pins_and_its_crystal() {
        let c = AvrConfig::from_table(Some(&table(CAN))).expect("config");
        let m = c.mcp2515.expect("mcp2515");
        assert_eq!((m.cs, m.int, m.osc_hz), (('B', 0), ('E', 4), 16_000_000));
        assert_eq!(c.pwm, None);
        let c =
            AvrConfig::from_table(Some(&table(&format!("{CAN}osc_hz = 8000000")))).expect("8 MHz");
        assert_eq!(c.mcp2515.map(|m| m.osc_hz), Some(8_000_000));
        // The 328P has no port E: the INT pin is refused, naming the field.
        let e = AvrConfig::from_table(Some(&table(&format!("mcu = \"atmega328p\"\n{CAN}"))))
            .expect_err("no PE4");
        assert_eq!(e.field, ".mcp2515.int");
        assert!(e.message.contains("no port E"), "{e}");
        let e = AvrConfig::from_table(Some(&table(&CAN.replace("PB0", "PJ9")))).expect_err("bit");
        assert_eq!(e.field, ".mcp2515.cs");
        let e =
            AvrConfig::from_table(Some(&table(&CAN.replace("PE4", "PB0")))).expect_err("same pin");
        assert!(e.message.contains("chip select"), "{e}");
        let both = format!("{OK}\n{}", CAN.replace("PB0", "PB5"));
        let e = AvrConfig::from_table(Some(&table(&both))).expect_err("pulse pin");
        assert!(e.message.contains("servo pulse pin"), "{e}");
        let e = AvrConfig::from_table(Some(&table(&format!("{CAN}osc_hz = 40000000"))))
            .expect_err("crystal");
        assert_eq!(e.field, ".mcp2515.osc_hz");
        let e = AvrConfig::from_table(Some(&table("uart = 0"))).expect_err("no output");
        assert!(e.to_string().contains("[dut.avr.mcp2515]"), "{e}");
    }

    const DIGITAL: &str = r#"
        [[digital_in]]
        pin = "PD2"
        signal = "CpmFeedback.limit_fwd"
        [[digital_out]]
        pin = "PD3"
        signal = "CpmCommand.drive_enable"
        low = 0.0
    "#;

    #[test]
    fn digital_pins_are_checked_against_the_mcu_and_each_other() {
        let c = AvrConfig::from_table(Some(&table(DIGITAL))).expect("config");
        assert_eq!(c.digital_in[0].pin, ('D', 2));
        assert_eq!(
            (c.digital_in[0].threshold, c.digital_in[0].active_low),
            (0.5, false)
        );
        assert_eq!(c.digital_out[0].pin, ('D', 3));
        assert_eq!(c.digital_out[0].signal, "drive_enable");
        assert_eq!((c.digital_out[0].high, c.digital_out[0].low), (1.0, 0.0));
        // Digital outputs alone are a way out of the firmware.
        assert_eq!(c.pwm, None);
        let on_l = DIGITAL.replace("PD3", "PL3");
        assert!(
            AvrConfig::from_table(Some(&table(&on_l))).is_ok(),
            "the 2560 has PL3"
        );
        let e = AvrConfig::from_table(Some(&table(&format!("mcu = \"atmega328p\"\n{on_l}"))))
            .expect_err("no port L on the 328P");
        assert_eq!(e.field, ".digital_out[0].pin");
        assert!(e.message.contains("no port L"), "{e}");
        let e =
            AvrConfig::from_table(Some(&table(&DIGITAL.replace("PD2", "PD9")))).expect_err("bit");
        assert_eq!(e.field, ".digital_in[0].pin");
        let e =
            AvrConfig::from_table(Some(&table(&DIGITAL.replace("PD3", "PD2")))).expect_err("twice");
        assert_eq!(e.field, ".digital_out[0].pin");
        assert!(
            e.message.contains("dut.avr.digital_in[0].pin already"),
            "{e}"
        );
        let e = AvrConfig::from_table(Some(&table(&format!(
            "{OK}\n{}",
            DIGITAL.replace("PD2", "PB5")
        ))))
        .expect_err("the pulse pin");
        assert_eq!(e.field, ".digital_in[0].pin");
        assert!(e.message.contains(".pwm.pin"), "{e}");
        let e = AvrConfig::from_table(Some(&table(&DIGITAL.replace("low = 0.0", "low = nan"))))
            .expect_err("nan");
        assert_eq!(e.field, ".digital_out[0].low");
    }

    #[test]
    fn bad_tables_are_refused_with_a_reason() {
        let e = AvrConfig::from_table(None).expect_err("missing");
        assert!(e.to_string().contains("pin map"), "{e}");
        let e = AvrConfig::from_table(Some(&table(&format!("mcu = \"attiny85\"\n{OK}"))))
            .expect_err("mcu");
        assert!(e.to_string().contains("atmega328p"), "{e}");
        let e = AvrConfig::from_table(Some(&table(&format!("clock = 1\n{OK}"))))
            .expect_err("unknown field");
        assert!(e.to_string().contains("clock"), "{e}");
        let e = AvrConfig::from_table(Some(&table(&OK.replace("ServoCommand.servo_write", "x"))))
            .expect_err("signal");
        assert_eq!(e.field, ".pwm.signal");
        let e = AvrConfig::from_table(Some(&table(&format!("{OK}\nmax_gap_s = nan"))))
            .expect_err("nan");
        assert_eq!(e.field, ".pwm.max_gap_s");
    }
}
