//! The potentiometer's software low-pass filters of 002 section 4.2: the five LabVIEW filter
//! types the thesis compared (Bessel, Butterworth, Chebyshev, inverse Chebyshev, elliptic), each
//! 4th order at a 10 Hz cutoff by default, run at the 1 kHz acquisition rate.
//!
//! No well-kept Rust crate designs all five (`iir_filters`, the closest, re-implements SciPy's
//! `butter` only), so each is designed here from its analog prototype in closed form, as two
//! second-order sections, and discretised with the bilinear transform prewarped at the cutoff
//! (so the analog prototype's gain at its cutoff is the digital filter's gain at `cutoff_hz`,
//! exactly):
//!
//! - **Butterworth**: poles e^{jπ(2k+n−1)/2n}, −3.01 dB at the cutoff.
//! - **Chebyshev** (type I, 0.1 dB ripple, LabVIEW's default): with ε = √(10^{rp/10} − 1) and
//!   μ = asinh(1/ε)/n the poles are −sinh μ·sin θ_k ± j·cosh μ·cos θ_k, θ_k = (2k−1)π/2n; the
//!   cutoff is the ripple band's edge (−0.1 dB), the DC gain of an even order −rp dB.
//! - **Inverse Chebyshev** (type II, 60 dB stopband, LabVIEW's default): the reciprocals of the
//!   type-I poles for ε = 1/√(10^{rs/10} − 1), zeros at ±j/cos θ_k; the cutoff is the stopband
//!   edge (−60 dB), the DC gain 1.
//! - **Bessel**: the roots of the reverse Bessel polynomial θ₄(s) = s⁴ + 10s³ + 45s² + 105s + 105
//!   (maximally flat delay), scaled so the magnitude is −3.01 dB at the cutoff (SciPy's
//!   `norm='mag'`).
//! - **Elliptic** (0.1 dB ripple, 60 dB stopband): Jacobi elliptic functions computed by Landen
//!   transformations (Orfanidis, "Lecture notes on elliptic filter design", 2006): zeros at
//!   j/(k·cd(u_i K, k)), poles at j·cd((u_i − j v₀)K, k), with the selectivity k from the degree
//!   equation; the cutoff is the ripple band's edge (−0.1 dB).

use serde::Deserialize;

/// Which filter (`[dut.params] pot_filter`).
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PotFilterKind {
    /// No filter (default).
    #[default]
    None,
    /// 4th-order Butterworth.
    Butterworth,
    /// 4th-order Chebyshev type I, 0.1 dB ripple.
    Chebyshev,
    /// 4th-order inverse Chebyshev (type II), 60 dB stopband.
    InverseChebyshev,
    /// 4th-order Bessel, magnitude-normalised.
    Bessel,
    /// 4th-order elliptic, 0.1 dB ripple, 60 dB stopband.
    Elliptic,
}

/// Passband ripple of the Chebyshev and elliptic designs, dB (LabVIEW's default).
pub const RIPPLE_DB: f64 = 0.1;
/// Stopband attenuation of the inverse Chebyshev and elliptic designs, dB (LabVIEW's default).
pub const STOPBAND_DB: f64 = 60.0;
const ORDER: usize = 4;

/// One second-order section, z-domain: (b0 + b1 z⁻¹ + b2 z⁻²)/(1 + a1 z⁻¹ + a2 z⁻²).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Biquad {
    /// Numerator.
    pub b: [f64; 3],
    /// Denominator (a0 = 1 omitted).
    pub a: [f64; 2],
    s1: f64,
    s2: f64,
}

impl Biquad {
    /// Discretises the analog section (n2 s² + n1 s + n0)/(s² + d1 s + d0), normalised to a
    /// 1 rad/s cutoff, at `cutoff_hz` and `fs_hz` (bilinear, prewarped).
    fn from_analog(n: [f64; 3], d: [f64; 2], cutoff_hz: f64, fs_hz: f64) -> Biquad {
        let c = 1.0 / (std::f64::consts::PI * cutoff_hz / fs_hz).tan();
        let c2 = c * c;
        let [n2, n1, n0] = n;
        let [d1, d0] = d;
        let a0 = c2 + d1 * c + d0;
        Biquad {
            b: [
                (n2 * c2 + n1 * c + n0) / a0,
                (2.0 * n0 - 2.0 * n2 * c2) / a0,
                (n2 * c2 - n1 * c + n0) / a0,
            ],
            a: [(2.0 * d0 - 2.0 * c2) / a0, (c2 - d1 * c + d0) / a0],
            s1: 0.0,
            s2: 0.0,
        }
    }

    /// Direct form II transposed.
    #[inline]
    fn step(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.s1;
        self.s1 = self.b[1] * x - self.a[0] * y + self.s2;
        self.s2 = self.b[2] * x - self.a[1] * y;
        y
    }

    /// |H(e^{jω})| at `f_hz` for sample rate `fs_hz`.
    fn gain(&self, f_hz: f64, fs_hz: f64) -> f64 {
        let w = std::f64::consts::TAU * f_hz / fs_hz;
        let (c1, s1) = (w.cos(), -w.sin());
        let (c2, s2) = ((2.0 * w).cos(), -(2.0 * w).sin());
        let num = C::new(
            self.b[0] + self.b[1] * c1 + self.b[2] * c2,
            self.b[1] * s1 + self.b[2] * s2,
        );
        let den = C::new(
            1.0 + self.a[0] * c1 + self.a[1] * c2,
            self.a[0] * s1 + self.a[1] * s2,
        );
        num.abs() / den.abs()
    }
}

/// A designed filter: a cascade of biquads.
#[derive(Clone, Debug, PartialEq)]
pub struct PotFilter {
    /// The sections.
    pub sections: Vec<Biquad>,
    fs_hz: f64,
    primed: bool,
}

impl PotFilter {
    /// Designs `kind` at `cutoff_hz` for samples at `fs_hz`; `None` for [`PotFilterKind::None`].
    /// The caller checks `0 < cutoff_hz < fs_hz / 2`.
    pub fn design(kind: PotFilterKind, cutoff_hz: f64, fs_hz: f64) -> Option<PotFilter> {
        let sections: Vec<([f64; 3], [f64; 2])> = match kind {
            PotFilterKind::None => return None,
            PotFilterKind::Butterworth => (1..=ORDER / 2)
                .map(|k| {
                    let th = (2 * k - 1) as f64 * std::f64::consts::PI / (2 * ORDER) as f64;
                    all_pole(C::new(-th.sin(), th.cos()))
                })
                .collect(),
            PotFilterKind::Chebyshev => {
                let eps = (10f64.powf(RIPPLE_DB / 10.0) - 1.0).sqrt();
                let mut s: Vec<_> = cheby1_poles(eps).into_iter().map(all_pole).collect();
                // Even order: the DC gain sits at the bottom of the ripple.
                let g = 10f64.powf(-RIPPLE_DB / 20.0);
                s[0].0.iter_mut().for_each(|v| *v *= g);
                s
            }
            PotFilterKind::InverseChebyshev => {
                let eps = 1.0 / (10f64.powf(STOPBAND_DB / 10.0) - 1.0).sqrt();
                cheby1_poles(eps)
                    .into_iter()
                    .enumerate()
                    .map(|(i, p)| {
                        let pole = C::new(1.0, 0.0).div(p);
                        let th = (2 * i + 1) as f64 * std::f64::consts::PI / (2 * ORDER) as f64;
                        let z = 1.0 / th.cos();
                        with_zero(pole, z)
                    })
                    .collect()
            }
            PotFilterKind::Bessel => {
                // Roots of s⁴ + 10s³ + 45s² + 105s + 105 (unit delay), then scaled to −3 dB at 1.
                let roots = [
                    C::new(-2.103_789_397_179_628, 2.657_418_041_856_753),
                    C::new(-2.896_210_602_820_372, 0.867_234_128_934_504),
                ];
                let w3 = bessel_3db(&roots);
                roots
                    .iter()
                    .map(|r| all_pole(C::new(r.re / w3, r.im / w3)))
                    .collect()
            }
            PotFilterKind::Elliptic => elliptic_sections(RIPPLE_DB, STOPBAND_DB),
        };
        Some(PotFilter {
            sections: sections
                .into_iter()
                .map(|(n, d)| Biquad::from_analog(n, d, cutoff_hz, fs_hz))
                .collect(),
            fs_hz,
            primed: false,
        })
    }

    /// Filters one sample. The first sample primes the state to its steady state (a filter
    /// switched on at a reading, not at zero).
    pub fn step(&mut self, x: f64) -> f64 {
        if !x.is_finite() {
            return x;
        }
        if !self.primed {
            self.primed = true;
            let mut v = x;
            for s in &mut self.sections {
                // Steady state of DF2T for constant input v with DC gain g: output g·v.
                let g = (s.b[0] + s.b[1] + s.b[2]) / (1.0 + s.a[0] + s.a[1]);
                let y = g * v;
                s.s2 = s.b[2] * v - s.a[1] * y;
                s.s1 = s.b[1] * v - s.a[0] * y + s.s2;
                v = y;
            }
        }
        self.sections.iter_mut().fold(x, |v, s| s.step(v))
    }

    /// |H| at `f_hz`.
    pub fn gain(&self, f_hz: f64) -> f64 {
        self.sections
            .iter()
            .map(|s| s.gain(f_hz, self.fs_hz))
            .product()
    }
}

/// The all-pole section of a conjugate pole pair, unit DC gain.
fn all_pole(p: C) -> ([f64; 3], [f64; 2]) {
    let d0 = p.re * p.re + p.im * p.im;
    ([0.0, 0.0, d0], [-2.0 * p.re, d0])
}

/// A section with poles p, p* and zeros ±j·z, unit DC gain.
fn with_zero(p: C, z: f64) -> ([f64; 3], [f64; 2]) {
    let d0 = p.re * p.re + p.im * p.im;
    let k = d0 / (z * z);
    ([k, 0.0, k * z * z], [-2.0 * p.re, d0])
}

/// The upper-half-plane Chebyshev-I poles for ripple factor `eps`.
fn cheby1_poles(eps: f64) -> Vec<C> {
    let mu = (1.0 / eps).asinh() / ORDER as f64;
    (1..=ORDER / 2)
        .map(|k| {
            let th = (2 * k - 1) as f64 * std::f64::consts::PI / (2 * ORDER) as f64;
            C::new(-mu.sinh() * th.sin(), mu.cosh() * th.cos())
        })
        .collect()
}

/// The −3 dB frequency of the all-pole filter with upper-half-plane poles `roots` and unit DC
/// gain (bisection: the magnitude falls monotonically).
fn bessel_3db(roots: &[C]) -> f64 {
    let gain = |w: f64| -> f64 {
        roots
            .iter()
            .map(|p| {
                let d0 = p.re * p.re + p.im * p.im;
                let re = d0 - w * w;
                let im = -2.0 * p.re * w;
                d0 / (re * re + im * im).sqrt()
            })
            .product()
    };
    let target = std::f64::consts::FRAC_1_SQRT_2;
    let (mut lo, mut hi) = (0.0, 100.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if gain(mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

// ---- Elliptic design (Orfanidis 2006) ----

/// Descending Landen moduli of `k` until they vanish.
fn landen(k: f64) -> Vec<f64> {
    let mut v = Vec::new();
    let mut k = k;
    for _ in 0..10 {
        if k <= 1e-16 {
            break;
        }
        let kp = (1.0 - k * k).sqrt();
        k = (k / (1.0 + kp)).powi(2);
        v.push(k);
    }
    v
}

/// Complete elliptic integral K(k) and K'(k) = K(√(1−k²)).
fn ellipk(k: f64) -> (f64, f64) {
    let kk =
        |k: f64| std::f64::consts::FRAC_PI_2 * landen(k).iter().map(|v| 1.0 + v).product::<f64>();
    (kk(k), kk((1.0 - k * k).sqrt()))
}

/// cd(u·K, k) for complex u (ascending Landen on cos(uπ/2)).
fn cde(u: C, k: f64) -> C {
    let v = landen(k);
    let mut w = u.scale(std::f64::consts::FRAC_PI_2).cos();
    for &vn in v.iter().rev() {
        // w ← (1 + v_n)·w / (1 + v_n·w²)
        w = w
            .scale(1.0 + vn)
            .div(C::new(1.0, 0.0).add(w.mul(w).scale(vn)));
    }
    w
}

/// Normalised inverse sn: u such that sn(u·K, k) = w (descending Landen).
fn asne(w: C, k: f64) -> C {
    let v = landen(k);
    let mut w = w;
    let mut kprev = k;
    for &vn in &v {
        // w ← 2w / ((1 + v_n)(1 + √(1 − k_{n−1}² w²)))
        let root = C::new(1.0, 0.0).sub(w.mul(w).scale(kprev * kprev)).sqrt();
        w = w.scale(2.0).div(C::new(1.0, 0.0).add(root).scale(1.0 + vn));
        kprev = vn;
    }
    // u = (2/π)·asin(w) = 1 − (2/π)·acos(w)
    w.asin().scale(2.0 / std::f64::consts::PI)
}

/// The degree equation: the selectivity k of an order-N elliptic filter with k1 = ε_p/ε_s.
fn ellipdeg(n: usize, k1: f64) -> f64 {
    let (kk1, kk1p) = ellipk(k1);
    let q1 = (-std::f64::consts::PI * kk1p / kk1).exp();
    let q = q1.powf(1.0 / n as f64);
    let (mut num, mut den) = (0.0, 0.0);
    for m in 1..=7 {
        let m = m as f64;
        num += q.powf(m * (m + 1.0));
        den += q.powf(m * m);
    }
    // Jacobi's theta-series for the modulus of nome q (Orfanidis eq. 64).
    4.0 * q.sqrt() * ((1.0 + num) / (1.0 + 2.0 * den)).powi(2)
}

fn elliptic_sections(rp: f64, rs: f64) -> Vec<([f64; 3], [f64; 2])> {
    let ep = (10f64.powf(rp / 10.0) - 1.0).sqrt();
    let es = (10f64.powf(rs / 10.0) - 1.0).sqrt();
    let k1 = ep / es;
    let k = ellipdeg(ORDER, k1);
    let v0 = asne(C::new(0.0, 1.0 / ep), k1)
        .mul(C::new(0.0, -1.0))
        .scale(1.0 / ORDER as f64);
    let mut out = Vec::new();
    for i in 1..=ORDER / 2 {
        let ui = (2 * i - 1) as f64 / ORDER as f64;
        let zeta = cde(C::new(ui, 0.0), k).re;
        let z = 1.0 / (k * zeta);
        let p = cde(C::new(ui, 0.0).sub(C::new(0.0, 1.0).mul(v0)), k).mul(C::new(0.0, 1.0));
        out.push(with_zero(p, z));
    }
    // Even order: the DC gain sits at the bottom of the ripple.
    let g = 10f64.powf(-rp / 20.0);
    out[0].0.iter_mut().for_each(|v| *v *= g);
    out
}

/// A minimal complex number for the designs.
#[derive(Copy, Clone, Debug, PartialEq)]
struct C {
    re: f64,
    im: f64,
}

impl C {
    const fn new(re: f64, im: f64) -> C {
        C { re, im }
    }
    fn add(self, o: C) -> C {
        C::new(self.re + o.re, self.im + o.im)
    }
    fn sub(self, o: C) -> C {
        C::new(self.re - o.re, self.im - o.im)
    }
    fn mul(self, o: C) -> C {
        C::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
    fn scale(self, s: f64) -> C {
        C::new(self.re * s, self.im * s)
    }
    fn div(self, o: C) -> C {
        let d = o.re * o.re + o.im * o.im;
        C::new(
            (self.re * o.re + self.im * o.im) / d,
            (self.im * o.re - self.re * o.im) / d,
        )
    }
    fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }
    fn sqrt(self) -> C {
        let r = self.abs();
        let re = ((r + self.re) / 2.0).max(0.0).sqrt();
        let im = ((r - self.re) / 2.0).max(0.0).sqrt();
        C::new(re, if self.im < 0.0 { -im } else { im })
    }
    fn cos(self) -> C {
        C::new(
            self.re.cos() * self.im.cosh(),
            -self.re.sin() * self.im.sinh(),
        )
    }
    fn ln(self) -> C {
        C::new(self.abs().ln(), self.im.atan2(self.re))
    }
    /// asin(w) = −j·ln(j·w + √(1 − w²)).
    fn asin(self) -> C {
        let j = C::new(0.0, 1.0);
        let inner = j.mul(self).add(C::new(1.0, 0.0).sub(self.mul(self)).sqrt());
        C::new(0.0, -1.0).mul(inner.ln())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FS: f64 = 1000.0;
    const FC: f64 = 10.0;

    fn db(g: f64) -> f64 {
        20.0 * g.log10()
    }

    fn design(kind: PotFilterKind) -> PotFilter {
        PotFilter::design(kind, FC, FS).expect("a filter")
    }

    #[test]
    fn butterworth_and_bessel_are_3db_down_at_the_cutoff() {
        for kind in [PotFilterKind::Butterworth, PotFilterKind::Bessel] {
            let f = design(kind);
            assert!(
                (db(f.gain(FC)) + 3.0103).abs() < 0.01,
                "{kind:?}: {}",
                db(f.gain(FC))
            );
            assert!((f.gain(1e-6) - 1.0).abs() < 1e-9, "{kind:?} DC");
        }
        // 4th-order Butterworth: −80 dB/decade; at 100 Hz (prewarped) about −80 dB.
        let b = design(PotFilterKind::Butterworth);
        assert!(db(b.gain(100.0)) < -75.0, "{}", db(b.gain(100.0)));
    }

    /// Group delay of `f` at `f_hz`, in samples: Σ over sections of the delays of numerator
    /// and denominator, τ_c(ω) = Re(Σ k c_k e^{−jωk} / Σ c_k e^{−jωk}).
    fn group_delay_samples(f: &PotFilter, f_hz: f64) -> f64 {
        let w = std::f64::consts::TAU * f_hz / FS;
        let tau = |c: &[f64]| {
            let (mut num, mut den) = (C::new(0.0, 0.0), C::new(0.0, 0.0));
            for (k, &ck) in c.iter().enumerate() {
                let e = C::new((w * k as f64).cos(), -(w * k as f64).sin()).scale(ck);
                num = num.add(e.scale(k as f64));
                den = den.add(e);
            }
            num.div(den).re
        };
        f.sections
            .iter()
            .map(|s| tau(&s.b) - tau(&[1.0, s.a[0], s.a[1]]))
            .sum()
    }

    /// What tells a Bessel from a Butterworth: its group delay, predicted here from the design
    /// equations alone. The reverse Bessel polynomial θ₄(s) = Σ a_k s^k with
    /// a_k = (2n−k)!/(2^{n−k} k! (n−k)!) (n = 4: 105, 105, 45, 10, 1) has unit delay at DC;
    /// normalised to −3 dB at 1 rad/s it is P(s) = θ₄(w₃·s), w₃ found here by bisection on
    /// |θ₄(jω)|, with analog delay τ_a(Ω) = Re(P′(jΩ)/P(jΩ)). The bilinear transform prewarped
    /// at the cutoff maps ω (rad/sample) to Ω = c·tan(ω/2), c = 1/tan(π·fc/fs), exactly, so the
    /// digital filter's delay is τ_a(Ω)·(c/2)·sec²(ω/2) samples. A Butterworth is 14 % slower
    /// at fc/2 than at DC; this Bessel is flat there to 0.02 %.
    #[test]
    fn bessel_has_the_group_delay_of_the_bessel_polynomial_and_butterworth_does_not() {
        let n = 4u32;
        let fact = |m: u32| (1..=m).map(f64::from).product::<f64>();
        let theta: Vec<f64> = (0..=n)
            .map(|k| fact(2 * n - k) / (2f64.powi((n - k) as i32) * fact(k) * fact(n - k)))
            .collect();
        assert_eq!(theta, [105.0, 105.0, 45.0, 10.0, 1.0]);
        let at = |coef: &[f64], s: C| {
            coef.iter()
                .rev()
                .fold(C::new(0.0, 0.0), |acc, &a| acc.mul(s).add(C::new(a, 0.0)))
        };
        let (mut lo, mut hi) = (0.0, 10.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if at(&theta, C::new(0.0, mid)).abs() < std::f64::consts::SQRT_2 * theta[0] {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let w3 = 0.5 * (lo + hi);
        // P(s) = θ₄(w₃ s) and P′.
        let p: Vec<f64> = theta
            .iter()
            .enumerate()
            .map(|(k, a)| a * w3.powi(k as i32))
            .collect();
        let dp: Vec<f64> = p
            .iter()
            .enumerate()
            .skip(1)
            .map(|(k, a)| a * k as f64)
            .collect();
        let c = 1.0 / (std::f64::consts::PI * FC / FS).tan();
        let predicted = |f_hz: f64| {
            let w = std::f64::consts::TAU * f_hz / FS;
            let s = C::new(0.0, c * (w / 2.0).tan());
            at(&dp, s).div(at(&p, s)).re * c / 2.0 / (w / 2.0).cos().powi(2)
        };
        let bessel = design(PotFilterKind::Bessel);
        let butterworth = design(PotFilterKind::Butterworth);
        for f_hz in [0.0, FC / 4.0, FC / 2.0, FC, 2.0 * FC] {
            let (want, got) = (predicted(f_hz), group_delay_samples(&bessel, f_hz));
            assert!(
                (got - want).abs() <= 1e-9 * want,
                "Bessel at {f_hz} Hz: {got} samples, θ₄ predicts {want}"
            );
        }
        // Flat delay where a Butterworth's rises.
        let ratio = |f: &PotFilter| group_delay_samples(f, FC / 2.0) / group_delay_samples(f, 0.0);
        assert!((ratio(&bessel) - 1.0).abs() < 1e-3, "{}", ratio(&bessel));
        assert!(ratio(&butterworth) > 1.1, "{}", ratio(&butterworth));
        let (want, got) = (
            predicted(FC / 2.0),
            group_delay_samples(&butterworth, FC / 2.0),
        );
        assert!(
            (got - want).abs() > 0.1 * want,
            "a Butterworth must not pass for a Bessel: {got} vs {want}"
        );
    }

    #[test]
    fn chebyshev_ripple_edge_and_inverse_chebyshev_stopband_edge() {
        let c = design(PotFilterKind::Chebyshev);
        assert!(
            (db(c.gain(FC)) + RIPPLE_DB).abs() < 1e-3,
            "{}",
            db(c.gain(FC))
        );
        // Within the passband the gain never leaves the ripple band.
        for k in 1..100 {
            let g = db(c.gain(FC * f64::from(k) / 100.0));
            assert!((-RIPPLE_DB - 1e-6..=1e-6).contains(&g), "{k}: {g}");
        }
        let i = design(PotFilterKind::InverseChebyshev);
        assert!(
            (db(i.gain(FC)) + STOPBAND_DB).abs() < 0.01,
            "{}",
            db(i.gain(FC))
        );
        assert!((i.gain(1e-6) - 1.0).abs() < 1e-9);
        // Beyond the edge it stays at least 60 dB down.
        for k in 11..400 {
            let g = db(i.gain(f64::from(k)));
            assert!(g <= -STOPBAND_DB + 1e-6, "{k} Hz: {g}");
        }
    }

    #[test]
    fn elliptic_meets_its_ripple_and_stopband() {
        let e = design(PotFilterKind::Elliptic);
        assert!(
            (db(e.gain(FC)) + RIPPLE_DB).abs() < 0.01,
            "edge {}",
            db(e.gain(FC))
        );
        for k in 1..100 {
            let g = db(e.gain(FC * f64::from(k) / 100.0));
            assert!((-RIPPLE_DB - 0.01..=0.01).contains(&g), "{k}: {g}");
        }
        // The stopband (from about 3.3·fc for these specs) stays 60 dB down.
        for k in 40..400 {
            let g = db(e.gain(f64::from(k)));
            assert!(g <= -STOPBAND_DB + 0.01, "{k} Hz: {g}");
        }
    }

    #[test]
    fn filters_remove_the_100_hz_hum_and_hold_a_steady_reading() {
        for kind in [
            PotFilterKind::Butterworth,
            PotFilterKind::Chebyshev,
            PotFilterKind::InverseChebyshev,
            PotFilterKind::Bessel,
            PotFilterKind::Elliptic,
        ] {
            let mut f = design(kind);
            let steady = 60.0 * f.gain(1e-9);
            let mut worst: f64 = 0.0;
            for n in 0..3000 {
                let t = f64::from(n) / FS;
                let x = 60.0 + 5.0 * (std::f64::consts::TAU * 100.0 * t).sin();
                let y = f.step(x);
                if n > 1000 {
                    worst = worst.max((y - steady).abs());
                }
            }
            assert!(worst < 0.05, "{kind:?}: {worst}");
        }
    }
}
