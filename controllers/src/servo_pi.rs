//! The servo controller of Accarino 2014 (003 sections 3.2, 4.2): a discrete PI on the
//! "speed-scale" error with its output clamped to the servo-write range (anti-windup by clamping,
//! section 3.2.2), plus the null offset.
//!
//! Per wake-up, with the latest reading `D` (ADC code) and setpoint `r` (deg):
//!
//! ```text
//! δ  = a · d · D                    measured angle, deg      (a = 280/5 °/V, d = 5/1023 V)
//! e  = b · (r − δ)                  error on the speed scale (b = 90/280 1/°)
//! u  = Kp·e + I                     I: the integrator state
//! I ← I + Ki·Ts·e                   forward Euler, Ts = 5 ms (Simulink's discrete PID default)
//!                                   unless u is saturated and e pushes it further (clamping)
//! servo_write = clamp(sat(u) + null_offset, −90, 90)
//! ```
//!
//! Simulink's discrete PID block integrates with forward Euler and, with "clamping" anti-windup,
//! stops integrating while the output is saturated and the error has the same sign as the
//! output; 003 section 3.2.2 describes exactly that ("switch off the integral gain when the output
//! … reaches the saturation region"). With `anti_windup = false` the integrator runs on, which
//! the harness uses as a deliberately broken controller.

use super::{message, signal, Heartbeat};
use crate::DutError;
use hilbench_core::dbc::{Dbc, MessageDef};
use hilbench_core::{
    Controller, ControllerError, DutInfo, Frame, Outbox, SimTime, Step, TimedFrame,
};
use serde::Deserialize;

/// One gain set (`[[dut.gains]]`).
#[derive(Copy, Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    /// Proportional gain, on the servo-write scale per speed-scale unit (003 Table 8: 1..2).
    pub kp: f64,
    /// Integral gain, per second (003 Table 8: 0.2..0.8).
    #[serde(default)]
    pub ki: f64,
}

/// Controller parameters (`[dut.params]`); every field optional.
#[derive(Copy, Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// Discrete PI sample time, s. Default 0.005: 003 section 6.2 ("Sampling time Ts = 0,005 s").
    pub ts_s: f64,
    /// Conversion from volts to degrees, °/V. Default 280/5: 003 eq. (8).
    pub a: f64,
    /// Conversion from degrees to the speed scale, 1/°. Default 90/280: 003 eq. (10).
    pub b: f64,
    /// Conversion from ADC code to volts, V. Default 5/1023: 003 eq. (12).
    pub d: f64,
    /// Offset added after the PI to restore the servo's null. Default -7.2: 003 section 4.2.
    pub null_offset: f64,
    /// PI output limit, servo-write units. Default 90: the continuous-servo-write range (3.2.2).
    pub output_limit: f64,
    /// Clamping anti-windup. Default true (003 section 3.2.2).
    pub anti_windup: bool,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            ts_s: 0.005,
            a: 280.0 / 5.0,
            b: 90.0 / 280.0,
            d: 5.0 / 1023.0,
            null_offset: -7.2,
            output_limit: 90.0,
            anti_windup: true,
        }
    }
}

impl Gains {
    /// Parses and checks `[[dut.gains]]` entry `table` (named `name` in errors).
    pub fn from_table(table: &toml::Table, name: &str) -> Result<Self, DutError> {
        let g: Gains = Gains::deserialize(toml::Value::Table(table.clone())).map_err(|e| {
            DutError::Schema {
                table: name.into(),
                message: e.to_string().trim_end().into(),
            }
        })?;
        for (field, v) in [("kp", g.kp), ("ki", g.ki)] {
            if !(0.0..=1000.0).contains(&v) {
                return Err(DutError::OutOfRange {
                    table: name.into(),
                    field,
                    value: v,
                    allowed: "0..=1000",
                });
            }
        }
        Ok(g)
    }
}

impl Params {
    /// Parses and checks `[dut.params]`.
    pub fn from_table(table: &toml::Table) -> Result<Self, DutError> {
        let p: Params = Params::deserialize(toml::Value::Table(table.clone())).map_err(|e| {
            DutError::Schema {
                table: "dut.params".into(),
                message: e.to_string().trim_end().into(),
            }
        })?;
        let checks: [(
            &'static str,
            f64,
            std::ops::RangeInclusive<f64>,
            &'static str,
        ); 6] = [
            ("ts_s", p.ts_s, 1e-5..=10.0, "1e-5..=10 s"),
            ("a", p.a, 1e-6..=1e6, "1e-6..=1e6"),
            ("b", p.b, 1e-6..=1e6, "1e-6..=1e6"),
            ("d", p.d, 1e-9..=1e3, "1e-9..=1e3"),
            ("null_offset", p.null_offset, -90.0..=90.0, "-90..=90"),
            ("output_limit", p.output_limit, 0.0..=90.0, "0..=90"),
        ];
        for (field, v, r, allowed) in checks {
            if !r.contains(&v) {
                return Err(DutError::OutOfRange {
                    table: "dut.params".into(),
                    field,
                    value: v,
                    allowed,
                });
            }
        }
        Ok(p)
    }
}

/// The discrete PI state, without any I/O: the arithmetic of 003 section 4.2.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Pi {
    /// Gains.
    pub gains: Gains,
    /// Parameters.
    pub params: Params,
    /// Integrator state, servo-write units.
    pub integral: f64,
}

impl Pi {
    /// A PI at rest.
    pub fn new(gains: Gains, params: Params) -> Self {
        Pi {
            gains,
            params,
            integral: 0.0,
        }
    }

    /// One sample: reading `adc_counts`, setpoint `setpoint_deg`; returns the servo-write value.
    pub fn update(&mut self, adc_counts: f64, setpoint_deg: f64) -> f64 {
        let p = &self.params;
        let measured_deg = p.a * p.d * adc_counts;
        let e = p.b * (setpoint_deg - measured_deg);
        let u = self.gains.kp * e + self.integral;
        let lim = p.output_limit;
        let sat = u.clamp(-lim, lim);
        let saturated = sat != u;
        // Clamping: hold the integrator while the output is saturated and e would push it
        // further into saturation.
        if !(p.anti_windup && saturated && e.signum() == u.signum()) {
            self.integral += self.gains.ki * p.ts_s * e;
        }
        (sat + p.null_offset).clamp(-90.0, 90.0)
    }
}

/// Indices resolved once from the DBC.
#[derive(Clone, Debug)]
struct Wiring {
    feedback: MessageDef,
    feedback_counts: usize,
    setpoint: MessageDef,
    setpoint_deg: usize,
    command: MessageDef,
    command_write: usize,
}

/// The 003 PI as a controller under test, speaking the servo DBC.
#[derive(Clone, Debug)]
pub struct ServoPi {
    pi: Pi,
    wiring: Wiring,
    heartbeat: Option<Heartbeat>,
    counts: Option<f64>,
    setpoint: Option<f64>,
    scratch: Vec<f64>,
}

/// How errors name this controller.
const WHO: &str = "servo PI";

impl ServoPi {
    /// Message and signal names the controller uses.
    pub const FEEDBACK: (&'static str, &'static str) = ("ServoFeedback", "pot_adc_counts");
    /// Setpoint message and signal.
    pub const SETPOINT: (&'static str, &'static str) = ("ServoSetpoint", "setpoint_deg");
    /// Command message and signal.
    pub const COMMAND: (&'static str, &'static str) = ("ServoCommand", "servo_write");
    /// Heartbeat message and its alive counter (optional in the DBC).
    pub const HEARTBEAT: (&'static str, &'static str) = super::HEARTBEAT;

    /// A controller speaking `dbc`.
    pub fn new(dbc: &Dbc, gains: Gains, params: Params) -> Result<Self, DutError> {
        let feedback = message(dbc, Self::FEEDBACK.0, WHO)?.clone();
        let setpoint = message(dbc, Self::SETPOINT.0, WHO)?.clone();
        let command = message(dbc, Self::COMMAND.0, WHO)?.clone();
        let wiring = Wiring {
            feedback_counts: signal(&feedback, Self::FEEDBACK.1, WHO)?,
            setpoint_deg: signal(&setpoint, Self::SETPOINT.1, WHO)?,
            command_write: signal(&command, Self::COMMAND.1, WHO)?,
            feedback,
            setpoint,
            command,
        };
        let width = [&wiring.feedback, &wiring.setpoint, &wiring.command]
            .iter()
            .map(|m| m.signals.len())
            .max()
            .unwrap_or(0);
        let heartbeat = Heartbeat::from_dbc(dbc, WHO)?;
        Ok(ServoPi {
            pi: Pi::new(gains, params),
            wiring,
            heartbeat,
            counts: None,
            setpoint: None,
            scratch: vec![0.0; width],
        })
    }

    /// The PI state.
    pub fn pi(&self) -> &Pi {
        &self.pi
    }
}

impl Controller for ServoPi {
    fn info(&self) -> DutInfo {
        DutInfo {
            name: "servo-pi (003 reference)".into(),
            transport: "in-process".into(),
            version: Some(env!("CARGO_PKG_VERSION").into()),
        }
    }

    fn step(
        &mut self,
        now: SimTime,
        rx: &[TimedFrame],
        tx: &mut Outbox,
    ) -> Result<Step, ControllerError> {
        let w = &self.wiring;
        for f in rx {
            let id = f.frame.id();
            // Frames that fail to decode are ignored, as firmware drops a bad frame.
            if id == w.feedback.id && w.feedback.decode(&f.frame, &mut self.scratch).is_ok() {
                self.counts = Some(self.scratch[w.feedback_counts]);
            } else if id == w.setpoint.id && w.setpoint.decode(&f.frame, &mut self.scratch).is_ok()
            {
                self.setpoint = Some(self.scratch[w.setpoint_deg]);
            }
        }
        // Until both a reading and a setpoint have arrived, hold the servo at its null.
        let write = match (self.counts, self.setpoint) {
            (Some(c), Some(r)) => self.pi.update(c, r),
            _ => self.pi.params.null_offset,
        };
        self.scratch.iter_mut().for_each(|v| *v = 0.0);
        self.scratch[w.command_write] = write;
        let n = w.command.signals.len();
        let frame = w
            .command
            .encode(&self.scratch[..n])
            .map_err(|e| ControllerError::Protocol(format!("cannot encode the command: {e}")))?;
        tx.push(frame);
        if let Some(hb) = &mut self.heartbeat {
            hb.send_due(now, tx)?;
        }
        Ok(Step::ON_TIME)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pi(kp: f64, ki: f64) -> Pi {
        Pi::new(Gains { kp, ki }, Params::default())
    }

    #[test]
    fn proportional_action_on_the_speed_scale() {
        // Reading 0, setpoint 28°: e = 90/280·28 = 9; u = 2·9 = 18; write = 18 − 7.2.
        let mut c = pi(2.0, 0.0);
        let w = c.update(0.0, 28.0);
        assert!((w - (18.0 - 7.2)).abs() < 1e-12, "{w}");
    }

    #[test]
    fn integrator_is_forward_euler() {
        // e = 9 constant: after one sample I = Ki·Ts·e, so the second output is Kp·e + Ki·Ts·e.
        let mut c = pi(1.0, 0.8);
        let first = c.update(0.0, 28.0);
        let second = c.update(0.0, 28.0);
        assert!((first - (9.0 - 7.2)).abs() < 1e-12);
        assert!((second - (9.0 + 0.8 * 0.005 * 9.0 - 7.2)).abs() < 1e-12);
    }

    #[test]
    fn clamping_stops_windup_while_saturated() {
        // A 90° error at Kp = 2 gives u = 57.9 (not saturated); at Kp = 6, u = 173.6: saturated.
        let mut clamped = pi(6.0, 0.8);
        let mut free = Pi::new(
            Gains { kp: 6.0, ki: 0.8 },
            Params {
                anti_windup: false,
                ..Params::default()
            },
        );
        for _ in 0..200 {
            assert_eq!(clamped.update(0.0, 90.0), 90.0 - 7.2);
            free.update(0.0, 90.0);
        }
        assert_eq!(clamped.integral, 0.0);
        assert!((free.integral - 200.0 * 0.8 * 0.005 * (90.0 * 90.0 / 280.0)).abs() < 1e-9);
    }

    #[test]
    fn measured_angle_uses_the_thesis_conversions() {
        // 1023 counts is 280°: with setpoint 280 the error is zero and the output is the null.
        let mut c = pi(2.0, 0.5);
        assert!((c.update(1023.0, 280.0) - (-7.2)).abs() < 1e-12);
    }

    #[test]
    fn gains_tables_are_checked() {
        let t: toml::Table = toml::from_str("kp = nan").expect("toml");
        let e = Gains::from_table(&t, "dut.gains[0]").expect_err("nan");
        assert!(e.to_string().contains("dut.gains[0].kp"), "{e}");
        let t: toml::Table = toml::from_str("kp = 1.0\nkd = 2.0").expect("toml");
        let e = Gains::from_table(&t, "dut.gains[1]").expect_err("unknown");
        assert!(e.to_string().contains("kd"), "{e}");
    }
}
