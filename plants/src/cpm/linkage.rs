//! The four-bar linkage as the thesis measured it: knee flexion angle against slider position,
//! Appendix A of Parsons 2010 (002), interpolated monotonically.
//!
//! Appendix A gives the slider position (inches from the telescoping joint) at every 15° from 0°
//! to 120° of knee flexion (its "Slider Position" column, transcribed in
//! `shared/seeds/tables/002_appendix_a_linkage.csv`). The angle falls monotonically as the slider
//! moves away from the motor (forward, extension; section 3.1: clockwise = forward = extension).
//!
//! The map between the knots is a piecewise cubic Hermite interpolant with Fritsch–Carlson slopes
//! (PCHIP, as MATLAB's `pchip` and SciPy's `PchipInterpolator`): it passes through every knot,
//! has a continuous first derivative, and is monotone wherever the data are, so the angle never
//! turns back between two knots. Beyond the table's ends (the over-travel up to the limit
//! switches and hard stops) the map continues linearly with the end slopes, which keeps it
//! monotone and C¹. The same derivative `dθ/ds` (the linkage's Jacobian) turns slider velocity
//! into knee velocity and the knee's gravity torque into the force on the slider (virtual work),
//! so the two can never disagree.
//!
//! Appendix A's other columns are not used: its "Relative Slider Position" is the difference to
//! the next row, and its encoder counts are those differences at 500 counts per revolution
//! (Table 3's encoder *lines*), a quarter of the 2000 quadrature counts per revolution the
//! controller is configured with (sections 2.4 and 3.1); see `params.rs`.

/// Knee flexion angle of each row of Appendix A, degrees.
pub const TABLE_KNEE_DEG: [f64; 9] = [0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0, 105.0, 120.0];
/// Slider position of each row of Appendix A, inches from the telescoping joint.
pub const TABLE_SLIDER_IN: [f64; 9] = [
    29.531, 28.57, 27.211, 25.428, 23.236, 20.669, 17.78, 14.637, 11.329,
];

const N: usize = TABLE_SLIDER_IN.len();

/// The angle, its first and second derivative with respect to slider position at one point.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct LinkagePoint {
    /// Knee flexion angle, degrees.
    pub knee_deg: f64,
    /// dθ/ds, degrees per inch (negative: flexion pulls the slider toward the motor).
    pub deg_per_in: f64,
    /// d²θ/ds², degrees per inch².
    pub deg_per_in2: f64,
}

/// The monotone interpolant of Appendix A.
#[derive(Clone, Debug, PartialEq)]
pub struct Linkage {
    /// Knot positions, ascending inches.
    s: [f64; N],
    /// Cubic coefficients per segment `i` (from `s[i]`): θ = c0 + c1·t + c2·t² + c3·t³.
    c: [[f64; 4]; N - 1],
    /// End slopes, degrees per inch, for the linear extensions.
    slope_lo: f64,
    slope_hi: f64,
    /// Angles at the ends.
    theta_lo: f64,
    theta_hi: f64,
}

impl Default for Linkage {
    fn default() -> Self {
        Linkage::appendix_a()
    }
}

impl Linkage {
    /// The interpolant of Appendix A's slider positions and angles.
    pub fn appendix_a() -> Self {
        // Ascending slider position: reverse the table (120° first).
        let mut s = [0.0; N];
        let mut th = [0.0; N];
        for i in 0..N {
            s[i] = TABLE_SLIDER_IN[N - 1 - i];
            th[i] = TABLE_KNEE_DEG[N - 1 - i];
        }
        Linkage::pchip(s, th)
    }

    /// PCHIP through knots `s` (strictly ascending) and values `th`.
    fn pchip(s: [f64; N], th: [f64; N]) -> Self {
        let p = hilbench_core::pchip::pchip(&s, &th);
        let mut c = [[0.0; 4]; N - 1];
        c.copy_from_slice(&p.c);
        Linkage {
            s,
            c,
            slope_lo: p.slope_lo,
            slope_hi: p.slope_hi,
            theta_lo: th[0],
            theta_hi: th[N - 1],
        }
    }

    /// Slider position of the table's 0° row (the most extended), inches.
    pub fn slider_at_0deg_in(&self) -> f64 {
        self.s[N - 1]
    }

    /// Slider position of the table's 120° row (the most flexed), inches.
    pub fn slider_at_120deg_in(&self) -> f64 {
        self.s[0]
    }

    /// The segment holding `s`, starting the search at `hint` (the slider moves little per step).
    #[inline]
    fn segment(&self, s: f64, hint: usize) -> usize {
        let mut i = hint.min(N - 2);
        while i > 0 && s < self.s[i] {
            i -= 1;
        }
        while i < N - 2 && s >= self.s[i + 1] {
            i += 1;
        }
        i
    }

    /// The angle and its derivatives at slider position `s_in`; `hint` is a segment index to
    /// start from and is updated (pass the same `&mut usize` each step).
    #[inline]
    pub fn eval(&self, s_in: f64, hint: &mut usize) -> LinkagePoint {
        if s_in <= self.s[0] {
            return LinkagePoint {
                knee_deg: self.theta_lo + self.slope_lo * (s_in - self.s[0]),
                deg_per_in: self.slope_lo,
                deg_per_in2: 0.0,
            };
        }
        if s_in >= self.s[N - 1] {
            return LinkagePoint {
                knee_deg: self.theta_hi + self.slope_hi * (s_in - self.s[N - 1]),
                deg_per_in: self.slope_hi,
                deg_per_in2: 0.0,
            };
        }
        let i = self.segment(s_in, *hint);
        *hint = i;
        let [c0, c1, c2, c3] = self.c[i];
        let t = s_in - self.s[i];
        LinkagePoint {
            knee_deg: c0 + t * (c1 + t * (c2 + t * c3)),
            deg_per_in: c1 + t * (2.0 * c2 + t * 3.0 * c3),
            deg_per_in2: 2.0 * c2 + 6.0 * c3 * t,
        }
    }

    /// The knee angle at `s_in`, degrees.
    pub fn knee_deg(&self, s_in: f64) -> f64 {
        let mut hint = 0;
        self.eval(s_in, &mut hint).knee_deg
    }

    /// The slider position at which the knee is at `knee_deg` (the inverse map, by bisection on
    /// the monotone interpolant; exact to 1e-12 in). Angles beyond the table use the linear
    /// extensions.
    pub fn slider_in(&self, knee_deg: f64) -> f64 {
        // θ falls with s. Bracket generously: the extensions are linear.
        let (mut lo, mut hi) = (self.s[0] - 20.0, self.s[N - 1] + 20.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if self.knee_deg(mid) > knee_deg {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo < 1e-12 {
                break;
            }
        }
        0.5 * (lo + hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn passes_through_every_row_of_appendix_a() {
        let l = Linkage::appendix_a();
        for (s, th) in TABLE_SLIDER_IN.iter().zip(TABLE_KNEE_DEG) {
            assert!(
                (l.knee_deg(*s) - th).abs() < 1e-9,
                "{s} in: {}",
                l.knee_deg(*s)
            );
            assert!((l.slider_in(th) - s).abs() < 1e-9);
        }
        assert_eq!(l.slider_at_0deg_in(), 29.531);
        assert_eq!(l.slider_at_120deg_in(), 11.329);
    }

    #[test]
    fn slope_between_knots_matches_the_secants_on_average() {
        // The integral of dθ/ds over a segment is the secant rise: check by trapezoid sums.
        let l = Linkage::appendix_a();
        for w in TABLE_SLIDER_IN.windows(2) {
            let (a, b) = (w[1], w[0]);
            let n = 2000;
            let mut hint = 0;
            let mut sum = 0.0;
            for k in 0..n {
                let s0 = a + (b - a) * k as f64 / n as f64;
                let s1 = a + (b - a) * (k + 1) as f64 / n as f64;
                let d0 = l.eval(s0, &mut hint).deg_per_in;
                let d1 = l.eval(s1, &mut hint).deg_per_in;
                sum += 0.5 * (d0 + d1) * (s1 - s0);
            }
            assert!((sum + 15.0).abs() < 1e-5, "segment {a}..{b}: {sum}");
        }
    }

    proptest! {
        /// Monotone everywhere (table and extensions) and the derivative is what finite
        /// differences say.
        #[test]
        fn monotone_and_derivative_consistent(s in 5.0..36.0f64, ds in 1e-4..3.0f64) {
            let l = Linkage::appendix_a();
            prop_assert!(l.knee_deg(s + ds) < l.knee_deg(s));
            let mut hint = 3;
            let p = l.eval(s, &mut hint);
            prop_assert!(p.deg_per_in < 0.0);
            let h = 1e-6;
            let fd = (l.knee_deg(s + h) - l.knee_deg(s - h)) / (2.0 * h);
            prop_assert!((fd - p.deg_per_in).abs() < 1e-4 * (1.0 + fd.abs()), "{fd} vs {}", p.deg_per_in);
        }

        /// Any hint gives the same answer.
        #[test]
        fn hint_does_not_change_the_result(s in 11.0..30.0f64, hint in 0usize..12) {
            let l = Linkage::appendix_a();
            let mut h = hint;
            let mut z = 0;
            prop_assert_eq!(l.eval(s, &mut h), l.eval(s, &mut z));
        }

        /// The inverse is the inverse.
        #[test]
        fn inverse_round_trips(th in -5.0..125.0f64) {
            let l = Linkage::appendix_a();
            prop_assert!((l.knee_deg(l.slider_in(th)) - th).abs() < 1e-8);
        }
    }
}
