//! The controller's own copy of 002 Appendix A (knee angle against slider position).

// ---------------------------------------------------------------------------------------------
// The controller's copy of Appendix A
// ---------------------------------------------------------------------------------------------

/// Appendix A of 002 as the LabVIEW program's spreadsheet held it: knee angle (deg) at slider
/// positions (in), interpolated with the same monotone cubic (PCHIP) the plant uses. The
/// controller keeps its own copy, as the rig's software did; a scenario that perturbs the
/// plant's linkage therefore shows as a calibration error, as it would on the rig.
#[derive(Clone, Debug, PartialEq)]
pub struct KneeTable {
    s: [f64; 9],
    c: [[f64; 4]; 8],
    m_lo: f64,
    m_hi: f64,
    th_lo: f64,
    th_hi: f64,
}

impl Default for KneeTable {
    fn default() -> Self {
        KneeTable::appendix_a()
    }
}

impl KneeTable {
    /// Slider positions of Appendix A (0°, 15°, … 120°), inches.
    pub const SLIDER_IN: [f64; 9] = [
        29.531, 28.57, 27.211, 25.428, 23.236, 20.669, 17.78, 14.637, 11.329,
    ];

    /// The table.
    pub fn appendix_a() -> Self {
        let mut s = [0.0; 9];
        let mut th = [0.0; 9];
        for i in 0..9 {
            s[i] = Self::SLIDER_IN[8 - i];
            th[i] = 15.0 * (8 - i) as f64;
        }
        let p = hilbench_core::pchip::pchip(&s, &th);
        let mut c = [[0.0; 4]; 8];
        c.copy_from_slice(&p.c);
        KneeTable {
            s,
            c,
            m_lo: p.slope_lo,
            m_hi: p.slope_hi,
            th_lo: th[0],
            th_hi: th[8],
        }
    }

    /// Knee angle (deg) and dθ/ds (deg/in) at slider position `s_in`.
    #[inline]
    pub fn knee(&self, s_in: f64) -> (f64, f64) {
        if s_in <= self.s[0] {
            return (self.th_lo + self.m_lo * (s_in - self.s[0]), self.m_lo);
        }
        if s_in >= self.s[8] {
            return (self.th_hi + self.m_hi * (s_in - self.s[8]), self.m_hi);
        }
        let i = (0..8).rev().find(|&i| s_in >= self.s[i]).unwrap_or(0);
        let [c0, c1, c2, c3] = self.c[i];
        let t = s_in - self.s[i];
        (
            c0 + t * (c1 + t * (c2 + t * c3)),
            c1 + t * (2.0 * c2 + t * 3.0 * c3),
        )
    }

    /// Slider position (in) at knee angle `deg` (bisection on the monotone map).
    pub fn slider(&self, deg: f64) -> f64 {
        let (mut lo, mut hi) = (self.s[0] - 20.0, self.s[8] + 20.0);
        for _ in 0..64 {
            let mid = 0.5 * (lo + hi);
            if self.knee(mid).0 > deg {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}
