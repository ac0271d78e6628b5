//! The CPM potentiometer's five low-pass filters (002 section 4.2, `reference::cpm_filters`)
//! against SciPy's designs of the same filters: `scipy.signal.butter`, `cheby1` (0.1 dB),
//! `cheby2` (60 dB), `bessel` (`norm="mag"`) and `ellip` (0.1 dB, 60 dB), 4th order, designed
//! digital at the 1 kHz acquisition rate (`fs=`), which is SciPy's bilinear transform prewarped
//! at the cutoff, the discretisation cpm_filters.rs documents. The two cascades of biquads are
//! multiplied out and compared with SciPy's transfer function coefficient by coefficient, so a
//! Butterworth where a Bessel should be, a wrong ripple or a wrong prewarp cannot pass.
//!
//! Needs `python3` with scipy (`pip install -r tests/requirements.txt` from the workspace root);
//! fails without it unless `HILBENCH_SKIP_PYTHON=1`.

use std::path::Path;
use std::process::Command;

use hilbench_controllers::cpm_filters::{PotFilter, PotFilterKind};

const FS_HZ: f64 = 1000.0;
/// The default cutoff and one near the top of the band the CPM uses.
const CUTOFFS_HZ: [&str; 2] = ["10", "45"];

/// The filter's transfer function: b and a in z⁻¹, a0 = 1, from its sections' product.
fn transfer_function(f: &PotFilter) -> (Vec<f64>, Vec<f64>) {
    let mul = |p: &[f64], q: &[f64]| {
        let mut r = vec![0.0; p.len() + q.len() - 1];
        for (i, x) in p.iter().enumerate() {
            for (j, y) in q.iter().enumerate() {
                r[i + j] += x * y;
            }
        }
        r
    };
    f.sections.iter().fold((vec![1.0], vec![1.0]), |(b, a), s| {
        (mul(&b, &s.b), mul(&a, &[1.0, s.a[0], s.a[1]]))
    })
}

fn kind(name: &str) -> PotFilterKind {
    match name {
        "butterworth" => PotFilterKind::Butterworth,
        "chebyshev" => PotFilterKind::Chebyshev,
        "inverse_chebyshev" => PotFilterKind::InverseChebyshev,
        "bessel" => PotFilterKind::Bessel,
        "elliptic" => PotFilterKind::Elliptic,
        other => panic!("scipy_filters.py printed an unknown kind {other}"),
    }
}

#[test]
fn the_five_potentiometer_filters_match_scipys_designs() {
    let probe = Command::new("python3")
        .args(["-c", "import scipy"])
        .output();
    if !probe.as_ref().is_ok_and(|o| o.status.success()) {
        if std::env::var("HILBENCH_SKIP_PYTHON").as_deref() == Ok("1") {
            println!("SKIP cpm_filters_scipy: `python3 -c \"import scipy\"` failed; HILBENCH_SKIP_PYTHON=1");
            return;
        }
        let why = match &probe {
            Ok(o) => String::from_utf8_lossy(&o.stderr).into_owned(),
            Err(e) => e.to_string(),
        };
        panic!(
            "scipy is needed for this test: install Python 3, then run `python3 -m pip install \
             -r tests/requirements.txt` from the workspace root, or `scripts/test.sh` (or set \
             HILBENCH_SKIP_PYTHON=1 to skip it). `python3 -c \"import scipy\"` said: {why}"
        );
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/scipy_filters.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(FS_HZ.to_string())
        .args(CUTOFFS_HZ)
        .output()
        .expect("run scipy_filters.py");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "scipy_filters.py failed:\n{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut seen = Vec::new();
    for line in text.lines() {
        let mut f = line.split_whitespace();
        let (name, cutoff) = (f.next().expect("kind"), f.next().expect("cutoff"));
        let theirs: Vec<f64> = f.map(|v| v.parse().expect("a float")).collect();
        assert_eq!(theirs.len(), 10, "{line}");
        let (tb, ta) = theirs.split_at(5);
        let fc: f64 = cutoff.parse().expect("cutoff");
        let ours = PotFilter::design(kind(name), fc, FS_HZ).expect("a filter");
        let (b, a) = transfer_function(&ours);
        // Both sides compute in f64: ours from closed forms, SciPy from its root finders and
        // zpk→tf. The window is relative to each polynomial's largest coefficient: 1e-12 (round
        // off; measured < 1e-14) for the Butterworth, both Chebyshevs and the Bessel. The
        // elliptic's numerator is off by 1.2e-9 (10 Hz) and 1.1e-9 (45 Hz), and ours is the one
        // off (an mpmath design at 40 digits agrees with SciPy to 1.4e-15): a gain error of
        // 1e-8 dB from the truncated Landen and theta series of its Jacobi functions, harmless,
        // so its window is 1e-8. A design difference (another family, ripple, stopband,
        // cutoff or prewarp) moves the coefficients by far more than either.
        let tolerance = if name == "elliptic" { 1e-8 } else { 1e-12 };
        let mut worst = 0.0f64;
        for (what, ours, theirs) in [("b", &b, tb), ("a", &a, ta)] {
            let scale = theirs.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (k, (o, t)) in ours.iter().zip(theirs).enumerate() {
                let diff = (o - t).abs() / scale;
                worst = worst.max(diff);
                assert!(
                    diff <= tolerance,
                    "{name} at {fc} Hz: {what}{k} ours {o:e}, scipy {t:e} (relative {diff:e})\n\
                     ours b {b:?} a {a:?}\nscipy b {tb:?} a {ta:?}"
                );
            }
        }
        println!("{name} at {fc} Hz: worst relative difference from scipy {worst:e}");
        seen.push(format!("{name} {cutoff}"));
    }
    assert_eq!(seen.len(), 5 * CUTOFFS_HZ.len(), "{seen:?}");
}
