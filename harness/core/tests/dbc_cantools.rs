//! Interop check of the DBC codec against cantools (Python), both ways.
//!
//! 1. We parse `tests/data/codec_check.dbc`, encode a fixed set of values (range ends, zero,
//!    off-step values, exact ties) and seeded random ones, and write the frames as hex.
//! 2. `tests/data/cantools_check.py` checks with cantools that our message ids, DLCs and cycle
//!    times match its, that it decodes our bytes to our values (within factor/2) and that it
//!    encodes our values to our bytes; and it writes frames of its own.
//! 3. We decode cantools' frames, compare with what cantools decodes, and re-encode them.
//!
//! Needs `python3` with cantools (`pip install cantools`); the test fails without it unless
//! `HILBENCH_SKIP_PYTHON=1`. `HILBENCH_PYTHON` names another interpreter.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use hilbench_core::dbc::{Dbc, MessageDef, SignalDef};
use hilbench_core::CanFrame;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

const SEED: u64 = 0x00C0_DEC5;
const RANDOM_PER_MESSAGE: usize = 200;

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("data")
}

fn load() -> Dbc {
    let path = data_dir().join("codec_check.dbc");
    let text = std::fs::read_to_string(&path).expect("read codec_check.dbc");
    Dbc::parse(&text).expect("codec_check.dbc parses")
}

/// The raw integers a signal may carry: its bit width, narrowed by the DBC `[min|max]` when
/// `min < max`.
fn raw_bounds(sig: &SignalDef) -> (i128, i128) {
    let n = u32::from(sig.size);
    let (mut lo, mut hi) = if sig.signed {
        (-(1i128 << (n - 1)), (1i128 << (n - 1)) - 1)
    } else {
        (0, (1i128 << n) - 1)
    };
    if sig.min < sig.max {
        let r1 = (sig.min - sig.offset) / sig.factor;
        let r2 = (sig.max - sig.offset) / sig.factor;
        lo = lo.max((r1.min(r2) - 1e-9).ceil() as i128);
        hi = hi.min((r1.max(r2) + 1e-9).floor() as i128);
    }
    (lo, hi)
}

/// Keeps a raw value exact in an `f64` (at most 53 significant bits).
fn f64_exact(sig: &SignalDef, raw: i128) -> i128 {
    let low = u32::from(sig.size).saturating_sub(53);
    (raw >> low) << low
}

fn physical(sig: &SignalDef, raw: i128) -> f64 {
    raw as f64 * sig.factor + sig.offset
}

/// Hand-picked values: range ends, raw 0, the middle, values between steps, and exact ties
/// (which both sides must round half to even).
fn fixed_cases(m: &MessageDef) -> Vec<Vec<f64>> {
    let pick = |f: &dyn Fn(&SignalDef, i128, i128) -> f64| -> Vec<f64> {
        m.signals
            .iter()
            .map(|s| {
                let (lo, hi) = raw_bounds(s);
                f(s, lo, hi)
            })
            .collect()
    };
    vec![
        pick(&|s, lo, _| physical(s, lo)),
        pick(&|s, _, hi| physical(s, f64_exact(s, hi))),
        pick(&|s, lo, hi| physical(s, 0.clamp(lo, hi))),
        pick(&|s, lo, hi| physical(s, f64_exact(s, lo + (hi - lo) / 2))),
        // 0.3 of a step below raw lo+1: rounds to lo+1.
        pick(&|s, lo, _| physical(s, lo + 1) - 0.3 * s.factor),
        // 0.2 of a step above the middle: rounds down to it.
        pick(&|s, lo, hi| physical(s, lo + (hi - lo) / 2) + 0.2 * s.factor),
        // Exactly half a step above the middle: a tie.
        pick(&|s, lo, hi| physical(s, lo + (hi - lo) / 2) + 0.5 * s.factor),
        pick(&|s, lo, _| physical(s, lo) + 0.5 * s.factor),
    ]
}

fn random_case(m: &MessageDef, rng: &mut Xoshiro256PlusPlus) -> Vec<f64> {
    m.signals
        .iter()
        .map(|s| {
            let (lo, hi) = raw_bounds(s);
            physical(s, f64_exact(s, rng.random_range(lo..=hi)))
        })
        .collect()
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().fold(String::new(), |mut out, b| {
        let _ = write!(out, "{b:02x}");
        out
    })
}

fn unhex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).expect("hex byte"))
        .collect()
}

/// Encodes every case with our codec, checks our own decode gives the values back (within
/// factor/2), and returns the records for the Python script.
fn our_records(dbc: &Dbc) -> (String, usize) {
    let mut out = String::new();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(SEED);
    let mut count = 0;
    for m in dbc.messages() {
        let cycle = m
            .cycle_time
            .map_or("-".to_string(), |t| (t.as_nanos() / 1_000_000).to_string());
        let _ = writeln!(out, "MSG {} {} {} {cycle}", m.name, m.dbc_raw_id(), m.dlc);
        let mut cases = fixed_cases(m);
        cases.extend((0..RANDOM_PER_MESSAGE).map(|_| random_case(m, &mut rng)));
        for values in cases {
            let frame = m
                .encode(&values)
                .unwrap_or_else(|e| panic!("{}: encode {values:?}: {e}", m.name));
            let mut back = vec![0.0; values.len()];
            m.decode(&frame, &mut back).expect("decode our own frame");
            for ((s, v), b) in m.signals.iter().zip(&values).zip(&back) {
                assert!(
                    (v - b).abs() <= s.factor.abs() / 2.0 * (1.0 + 1e-9),
                    "{}.{}: encoded {v}, decoded {b}",
                    m.name,
                    s.name
                );
            }
            let _ = write!(out, "CASE {} {}", m.name, hex(frame.bytes()));
            for (s, v) in m.signals.iter().zip(&values) {
                let _ = write!(out, " {}={v:?}", s.name);
            }
            out.push('\n');
            count += 1;
        }
    }
    (out, count)
}

/// Decodes cantools' frames with our codec and re-encodes them.
fn check_their_records(dbc: &Dbc, text: &str) -> usize {
    let mut count = 0;
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        let fields: Vec<&str> = line.split_whitespace().collect();
        assert!(
            fields.len() >= 3 && fields[0] == "CASE",
            "bad line from cantools: {line}"
        );
        let m = dbc
            .message(fields[1])
            .expect("cantools message exists here");
        let data = unhex(fields[2]);
        let frame = CanFrame::new(m.id, &data).expect("frame of at most 8 bytes");
        let mut ours = vec![f64::NAN; m.signals.len()];
        m.decode(&frame, &mut ours)
            .unwrap_or_else(|e| panic!("decode cantools frame {line}: {e}"));
        for kv in &fields[3..] {
            let (name, value) = kv.split_once('=').expect("name=value");
            let theirs: f64 = value.parse().expect("cantools value is a number");
            let i = m.signal_index(name).expect("cantools signal exists here");
            let tol = 1e-9 * theirs.abs().max(1.0);
            assert!(
                (ours[i] - theirs).abs() <= tol,
                "{} {}: we decode {name}={}, cantools {theirs}",
                m.name,
                fields[2],
                ours[i]
            );
        }
        let again = m
            .encode(&ours)
            .unwrap_or_else(|e| panic!("re-encode {line}: {e}"));
        assert_eq!(again.bytes(), &data[..], "re-encoding {line}");
        count += 1;
    }
    count
}

#[test]
fn codec_matches_cantools() {
    let dbc = load();
    assert_eq!(dbc.messages().len(), 8, "codec_check.dbc has 8 messages");
    let (records, ours) = our_records(&dbc);

    let python = std::env::var("HILBENCH_PYTHON").unwrap_or_else(|_| "python3".to_string());
    let probe = Command::new(&python)
        .args(["-c", "import cantools"])
        .output();
    if !probe.as_ref().is_ok_and(|o| o.status.success()) {
        if std::env::var("HILBENCH_SKIP_PYTHON").as_deref() == Ok("1") {
            println!("SKIP dbc_cantools: `{python} -c \"import cantools\"` failed; HILBENCH_SKIP_PYTHON=1");
            return;
        }
        let why = match &probe {
            Ok(o) => String::from_utf8_lossy(&o.stderr).into_owned(),
            Err(e) => e.to_string(),
        };
        panic!(
            "cantools is needed for this test: run `pip install cantools` \
             (or set HILBENCH_SKIP_PYTHON=1 to skip it). `{python} -c \"import cantools\"` said: {why}"
        );
    }

    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let ours_path = dir.join("dbc_cantools_ours.txt");
    let theirs_path = dir.join("dbc_cantools_theirs.txt");
    std::fs::write(&ours_path, records).expect("write our frames");
    let _ = std::fs::remove_file(&theirs_path);
    let output = Command::new(&python)
        .arg(data_dir().join("cantools_check.py"))
        .arg(data_dir().join("codec_check.dbc"))
        .arg(&ours_path)
        .arg(&theirs_path)
        .arg(SEED.to_string())
        .output()
        .expect("run cantools_check.py");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    println!("{stdout}");
    assert!(
        output.status.success(),
        "cantools disagrees with our codec ({}):\n{stdout}\n{stderr}",
        output.status
    );
    assert!(
        stdout.contains(&format!("{ours} of our frames checked")),
        "{stdout}"
    );

    let theirs = std::fs::read_to_string(&theirs_path).expect("read cantools frames");
    let checked = check_their_records(&dbc, &theirs);
    assert_eq!(
        checked,
        dbc.messages().len() * 200,
        "cantools frames decoded"
    );
    println!("decoded and re-encoded {checked} cantools frames");
}
