//! Servo pulses from a pin's edges, as a servo's input stage measures them: the width of each
//! high pulse in CPU cycles, checked against the accepted range, and the time since the last
//! edge checked against the longest gap a drive tolerates. Pure: edges in, pulses out.

/// A completed pulse.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Pulse {
    /// The cycle of its falling edge (when a servo acts on it).
    pub fall_cycle: u64,
    /// Its width, µs.
    pub width_us: f64,
}

/// Why the pulse train is not one a servo accepts.
#[derive(Copy, Clone, Debug, PartialEq)]
pub enum PulseFault {
    /// A pulse outside the accepted range.
    OutOfRange {
        /// Its width, µs.
        width_us: f64,
        /// Its falling edge.
        fall_cycle: u64,
    },
    /// No edge for longer than the gap allowed.
    Gap {
        /// The last edge (0: none since the start).
        last_edge_cycle: u64,
        /// Whether any pulse ever completed.
        ever_pulsed: bool,
    },
}

/// The decoder's state.
#[derive(Clone, Debug)]
pub struct PulseDecoder {
    f_cpu_hz: u32,
    min_us: f64,
    max_us: f64,
    max_gap_cycles: u64,
    level: bool,
    rise: Option<u64>,
    last_edge: u64,
    pulses: u64,
}

impl PulseDecoder {
    /// A decoder for a clock of `f_cpu_hz`, accepting pulses of `min_us..=max_us` and gaps up to
    /// `max_gap_s`; the pin starts low at cycle 0.
    pub fn new(f_cpu_hz: u32, min_us: f64, max_us: f64, max_gap_s: f64) -> Self {
        PulseDecoder {
            f_cpu_hz,
            min_us,
            max_us,
            max_gap_cycles: (max_gap_s * f64::from(f_cpu_hz)).round() as u64,
            level: false,
            rise: None,
            last_edge: 0,
            pulses: 0,
        }
    }

    /// Pulses completed so far.
    pub fn pulses(&self) -> u64 {
        self.pulses
    }

    /// The pin went to `high` at `cycle` (a repeat of the current level is no edge).
    pub fn edge(&mut self, cycle: u64, high: bool) -> Result<Option<Pulse>, PulseFault> {
        if high == self.level {
            return Ok(None);
        }
        self.level = high;
        self.last_edge = cycle;
        if high {
            self.rise = Some(cycle);
            return Ok(None);
        }
        // A fall without a rise seen (the pin started high): no pulse to measure yet.
        let Some(rise) = self.rise.take() else {
            return Ok(None);
        };
        let width_us = (cycle - rise) as f64 * 1e6 / f64::from(self.f_cpu_hz);
        if !(self.min_us..=self.max_us).contains(&width_us) {
            return Err(PulseFault::OutOfRange {
                width_us,
                fall_cycle: cycle,
            });
        }
        self.pulses += 1;
        Ok(Some(Pulse {
            fall_cycle: cycle,
            width_us,
        }))
    }

    /// Checks the time since the last edge at `now_cycle`.
    pub fn check_gap(&self, now_cycle: u64) -> Result<(), PulseFault> {
        if now_cycle.saturating_sub(self.last_edge) > self.max_gap_cycles {
            return Err(PulseFault::Gap {
                last_edge_cycle: self.last_edge,
                ever_pulsed: self.pulses > 0,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn widths_are_measured_in_cycles() {
        let mut d = PulseDecoder::new(16_000_000, 500.0, 2500.0, 0.04);
        assert_eq!(d.edge(100, true), Ok(None));
        let p = d
            .edge(100 + 24_000, false)
            .expect("in range")
            .expect("a pulse");
        assert_eq!(p.fall_cycle, 24_100);
        assert!((p.width_us - 1500.0).abs() < 1e-9);
        // A repeated level is no edge and does not reset the gap.
        assert_eq!(d.edge(30_000, false), Ok(None));
        assert_eq!(d.pulses(), 1);
        assert!(d.check_gap(24_100 + 640_000).is_ok());
        assert_eq!(
            d.check_gap(24_100 + 640_001),
            Err(PulseFault::Gap {
                last_edge_cycle: 24_100,
                ever_pulsed: true
            })
        );
    }

    #[test]
    fn out_of_range_pulses_are_faults() {
        let mut d = PulseDecoder::new(16_000_000, 500.0, 2500.0, 0.04);
        d.edge(0, true).expect("rise");
        // 3000 µs.
        assert!(matches!(
            d.edge(48_000, false),
            Err(PulseFault::OutOfRange { .. })
        ));
        // A pin that is never driven: a gap from the start, no pulse ever.
        let d = PulseDecoder::new(16_000_000, 500.0, 2500.0, 0.04);
        assert_eq!(
            d.check_gap(700_000),
            Err(PulseFault::Gap {
                last_edge_cycle: 0,
                ever_pulsed: false
            })
        );
    }
}
