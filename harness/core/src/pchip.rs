//! Monotone piecewise cubic Hermite interpolation (PCHIP), as MATLAB's `pchip` and SciPy's
//! `PchipInterpolator` compute it: Fritsch–Butland weighted harmonic-mean slopes at interior
//! knots (zero where the data turn), and the three-point end slopes limited so they keep the
//! data's shape. One implementation for the CPM plant's linkage and its controller's copy of
//! the same table (002 Appendix A).

/// The interpolant's cubics and end slopes.
#[derive(Clone, Debug, PartialEq)]
pub struct Pchip {
    /// Per segment `i` (knots `i`, `i + 1`): `[c0, c1, c2, c3]` of
    /// `c0 + c1·t + c2·t² + c3·t³`, `t` measured from knot `i`.
    pub c: Vec<[f64; 4]>,
    /// The slope at the first knot.
    pub slope_lo: f64,
    /// The slope at the last knot.
    pub slope_hi: f64,
}

/// Fritsch–Carlson end slope: the three-point formula, limited so it keeps the data's shape.
fn end_slope(h0: f64, h1: f64, d0: f64, d1: f64) -> f64 {
    let m = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
    if m.signum() != d0.signum() {
        0.0
    } else if d0.signum() != d1.signum() && m.abs() > 3.0 * d0.abs() {
        3.0 * d0
    } else {
        m
    }
}

/// PCHIP through knots `s` (strictly ascending, at least 3) and values `v` (as many). Callers
/// pass fixed tables; lengths that differ or are under 3 give an empty interpolant.
pub fn pchip(s: &[f64], v: &[f64]) -> Pchip {
    let n = s.len();
    if n < 3 || v.len() != n {
        return Pchip {
            c: Vec::new(),
            slope_lo: 0.0,
            slope_hi: 0.0,
        };
    }
    let h: Vec<f64> = (0..n - 1).map(|i| s[i + 1] - s[i]).collect();
    let d: Vec<f64> = (0..n - 1).map(|i| (v[i + 1] - v[i]) / h[i]).collect();
    let mut m = vec![0.0; n];
    for i in 1..n - 1 {
        m[i] = if d[i - 1] * d[i] <= 0.0 {
            0.0
        } else {
            let w1 = 2.0 * h[i] + h[i - 1];
            let w2 = h[i] + 2.0 * h[i - 1];
            (w1 + w2) / (w1 / d[i - 1] + w2 / d[i])
        };
    }
    m[0] = end_slope(h[0], h[1], d[0], d[1]);
    m[n - 1] = end_slope(h[n - 2], h[n - 3], d[n - 2], d[n - 3]);
    let c = (0..n - 1)
        .map(|i| {
            let (hi, di) = (h[i], d[i]);
            [
                v[i],
                m[i],
                (3.0 * di - 2.0 * m[i] - m[i + 1]) / hi,
                (m[i] + m[i + 1] - 2.0 * di) / (hi * hi),
            ]
        })
        .collect();
    Pchip {
        c,
        slope_lo: m[0],
        slope_hi: m[n - 1],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cubic of segment `i` at `x`.
    fn at(p: &Pchip, s: &[f64], x: f64) -> f64 {
        let i = (0..p.c.len()).rev().find(|&i| x >= s[i]).unwrap_or(0);
        let [c0, c1, c2, c3] = p.c[i];
        let t = x - s[i];
        c0 + t * (c1 + t * (c2 + t * c3))
    }

    #[test]
    fn passes_through_the_knots_is_monotone_and_flat_at_a_turn() {
        let s = [0.0, 1.0, 2.5, 3.0, 5.0];
        let v = [0.0, 1.0, 1.2, 3.0, 3.0];
        let p = pchip(&s, &v);
        for i in 0..s.len() - 1 {
            assert!((at(&p, &s, s[i]) - v[i]).abs() < 1e-12);
            let [c0, c1, c2, c3] = p.c[i];
            let h = s[i + 1] - s[i];
            assert!((c0 + h * (c1 + h * (c2 + h * c3)) - v[i + 1]).abs() < 1e-12);
        }
        let mut last = f64::NEG_INFINITY;
        for k in 0..=500 {
            let y = at(&p, &s, 5.0 * f64::from(k) / 500.0);
            assert!(y >= last - 1e-12, "not monotone at {k}");
            last = y;
        }
        // The data stop rising at the last segment: the slope there is 0.
        assert_eq!(p.slope_hi, 0.0);
    }

    #[test]
    fn matches_scipy_pchip_interior_slopes() {
        // scipy.interpolate.PchipInterpolator([0, 1, 3], [0, 2, 3]).derivative()(1) = 0.857142…:
        // w1 = 2·2 + 1 = 5, w2 = 2 + 2 = 4, d = 2 and 0.5: 9 / (5/2 + 4/0.5) = 9 / 10.5.
        let p = pchip(&[0.0, 1.0, 3.0], &[0.0, 2.0, 3.0]);
        assert!((p.c[1][1] - 9.0 / 10.5).abs() < 1e-15, "{}", p.c[1][1]);
    }
}
