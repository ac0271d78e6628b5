//! The NI PCI-7340 PID loop in NI units.

use super::*;

// ---------------------------------------------------------------------------------------------
// The NI PID
// ---------------------------------------------------------------------------------------------

/// Volts per DAC LSB: ±10 V on a 16-bit DAC.
pub const VOLTS_PER_LSB: f64 = 10.0 / 32768.0;

/// The PCI-7340's PID loop in NI units (see the module docs). Pure arithmetic, no I/O.
#[derive(Clone, Debug, PartialEq)]
pub struct NiPid {
    /// Gains.
    pub gains: NiGains,
    sum: f64,
    pub(super) n: u64,
    e_td: f64,
    x_td: f64,
    d_term: f64,
    v_term: f64,
    r_prev: Option<f64>,
    dr_prev: f64,
}

impl NiPid {
    /// A loop at rest.
    pub fn new(gains: NiGains) -> Self {
        NiPid {
            gains,
            sum: 0.0,
            n: 0,
            e_td: 0.0,
            x_td: 0.0,
            d_term: 0.0,
            v_term: 0.0,
            r_prev: None,
            dr_prev: 0.0,
        }
    }

    /// Starts the derivative and velocity history at position `x` with no error (the board
    /// enabling the loop where the axis stands).
    pub fn reset_at(&mut self, x: f64) {
        *self = NiPid::new(self.gains);
        self.x_td = x;
    }

    /// Moves the position origin by `zero` counts (the encoder reset of the reference move):
    /// the error, the integral and the derivative terms are unchanged.
    pub fn rezero(&mut self, zero: f64) {
        self.x_td -= zero;
        self.r_prev = self.r_prev.map(|r| r - zero);
    }

    /// The integration sum Σe (counts·samples).
    pub fn integral_sum(&self) -> f64 {
        self.sum
    }

    /// One PID sample: trajectory position `r`, feedback `x` (counts). Returns the DAC value,
    /// −32767..=32767.
    #[inline]
    pub fn update(&mut self, r: f64, x: f64) -> f64 {
        let g = &self.gains;
        let e = r - x;
        let lim = 256.0 * g.il;
        self.sum = (self.sum + e).clamp(-lim, lim);
        let td = (g.td as u64).max(1);
        if self.n % td == 0 {
            self.d_term = g.kd * (e - self.e_td);
            self.v_term = g.kv * (x - self.x_td);
            self.e_td = e;
            self.x_td = x;
        }
        self.n += 1;
        let dr = self.r_prev.map_or(0.0, |p| r - p);
        let ddr = dr - self.dr_prev;
        self.r_prev = Some(r);
        self.dr_prev = dr;
        let out = g.kp * e + g.ki * self.sum / 256.0 + self.d_term - self.v_term
            + g.vff * dr
            + g.aff * ddr;
        if out.is_nan() {
            0.0
        } else {
            out.clamp(-32767.0, 32767.0)
        }
    }
}
