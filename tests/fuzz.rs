//! issue 14: proptest-driven fuzz targets for every parser of outside input: the scenario
//! parser, the DBC parser and codec, the socketcand element splitter and parser, the stdio
//! protocol parser and the MCAP reader `replay` uses.
//!
//! Each target runs its seeds (`tests/fuzz_corpus/<target>/`) as they are, then mutants of them
//! (bit flips, byte edits, insertions, deletions, truncations, splices of tokens that parsers
//! trip on), from a fixed seed so a failure reproduces. Required: no panic (proptest reports a
//! panicking input, shrunk), and every error says something. Bounded for CI: `CASES` mutants a
//! target (`HILBENCH_FUZZ_CASES=N` for a longer local run); each prints its executions and time.
//!
//! proptest rather than cargo-fuzz: it runs on stable inside `cargo test`, so CI runs the
//! targets on every change without a nightly toolchain or a separate fuzz project.

use hilbench_core::dbc::Dbc;
use hilbench_core::scenario::Scenario;
use hilbench_core::{CanFrame, Id};
use hilbench_dut::external::socketcand::{parse_command, parse_frame, Chunk, Framer};
use hilbench_dut::external::stdio::parse_answer;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::cell::Cell;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Mutants per target in CI.
const CASES: u32 = 4000;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The seeds of `target`, with the given extension, sorted by name.
fn seeds(target: &str, ext: &str) -> Vec<Vec<u8>> {
    let dir = repo().join("tests/fuzz_corpus").join(target);
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == ext))
        .collect();
    paths.sort();
    assert!(!paths.is_empty(), "no seeds in {}", dir.display());
    paths
        .iter()
        .map(|p| std::fs::read(p).expect("seed"))
        .collect()
}

/// Tokens parsers of text trip on, spliced in by the mutator.
const TOKENS: &[&[u8]] = &[
    b"nan",
    b"inf",
    b"-inf",
    b"1e308",
    b"-1",
    b"0",
    b"4294967296",
    b"\"",
    b"'",
    b"[",
    b"]",
    b"[[",
    b"{",
    b"}",
    b"=",
    b"\n",
    b" ",
    b"<",
    b">",
    b"< ",
    b" >",
    b"\0",
    b"\xff",
    b"-",
    b"frame",
    b"done",
    b"send",
    b"0x",
    b"7FF",
    b"1FFFFFFF",
    b"@1+",
    b"@0-",
    b"|",
    b":",
];

/// One edit: (kind, position, byte).
type Edit = (u8, u32, u8);

fn mutate(seed: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut v = seed.to_vec();
    for &(kind, pos, byte) in edits {
        let at = if v.is_empty() {
            0
        } else {
            pos as usize % (v.len() + 1)
        };
        match kind % 7 {
            0 if at < v.len() => v[at] ^= 1 << (byte % 8),
            1 if at < v.len() => v[at] = byte,
            2 => v.insert(at, byte),
            3 => {
                let end = (at + 1 + usize::from(byte % 32)).min(v.len());
                if at < end {
                    v.drain(at..end);
                }
            }
            4 => v.truncate(at),
            5 => {
                let t = TOKENS[usize::from(byte) % TOKENS.len()];
                v.splice(at..at, t.iter().copied());
            }
            _ => {
                // Duplicate a slice (repeated sections, doubled chunks).
                let end = (at + 1 + usize::from(byte)).min(v.len());
                if at < end {
                    let dup: Vec<u8> = v[at..end].to_vec();
                    v.splice(at..at, dup);
                }
            }
        }
    }
    v
}

/// Runs `check` on every seed, then on `CASES` mutants; prints the executions and the time.
fn fuzz(target: &str, seeds: &[Vec<u8>], check: impl Fn(&[u8])) {
    let cases = std::env::var("HILBENCH_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(CASES);
    let t0 = Instant::now();
    for s in seeds {
        check(s);
    }
    let runs = Cell::new(seeds.len());
    let config = Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    };
    let mut runner =
        TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha));
    let strategy = (
        0..seeds.len(),
        prop::collection::vec((any::<u8>(), any::<u32>(), any::<u8>()), 1..12),
    );
    let outcome = runner.run(&strategy, |(i, edits)| {
        let input = mutate(&seeds[i], &edits);
        check(&input);
        runs.set(runs.get() + 1);
        Ok(())
    });
    eprintln!(
        "fuzz {target}: {} executions ({} seeds) in {:.2} s",
        runs.get(),
        seeds.len(),
        t0.elapsed().as_secs_f64()
    );
    if let Err(e) = outcome {
        panic!("fuzz {target}: {e}");
    }
}

/// An error's message is not empty.
fn says_something(target: &str, e: &dyn std::fmt::Display) {
    assert!(
        !e.to_string().trim().is_empty(),
        "{target}: an error without a message"
    );
}

/// A scenario's files (DBC, calibration, traces) from the shipped rigs' folders; anything else
/// is not found.
fn rig_files(rel: &str) -> (PathBuf, std::io::Result<String>) {
    for rig in ["servo", "elbow", "cpm"] {
        let p = repo().join("scenarios").join(rig).join(rel);
        if p.is_file() {
            let text = hilbench_core::files::read_text(&p);
            return (p, text);
        }
    }
    let p = PathBuf::from(rel);
    (
        p,
        Err(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            "not in the fuzz corpus",
        )),
    )
}

#[test]
fn fuzz_scenario_parser() {
    fuzz("scenario", &seeds("scenario", "toml"), |bytes| {
        let text = String::from_utf8_lossy(bytes);
        if let Err(e) = Scenario::from_toml_with(&text, "fuzz.toml", &rig_files) {
            says_something("scenario", &e);
        }
    });
}

#[test]
fn fuzz_dbc_parser_and_codec() {
    fuzz("dbc", &seeds("dbc", "dbc"), |bytes| {
        let text = String::from_utf8_lossy(bytes);
        let dbc = match Dbc::parse(&text) {
            Ok(d) => d,
            Err(e) => return says_something("dbc", &e),
        };
        // Every message: encode values that are in range, out of range and not finite, and
        // decode frames of every length, derived from the input so each mutant differs.
        let salt = bytes
            .iter()
            .fold(0u64, |h, &b| h.rotate_left(5) ^ u64::from(b));
        for (mi, m) in dbc.messages().iter().enumerate() {
            let n = m.signals.len();
            for values in [
                vec![0.0; n],
                vec![1e308; n],
                vec![-1e308; n],
                vec![f64::NAN; n],
                (0..n)
                    .map(|i| (salt.wrapping_add(i as u64) % 2001) as f64 - 1000.0)
                    .collect(),
                vec![0.0; n + 1],
            ] {
                if let Err(e) = m.encode(&values) {
                    says_something("dbc encode", &e);
                }
            }
            let mut out = vec![0.0; n];
            for len in 0..=8u8 {
                let data = (salt ^ mi as u64)
                    .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                    .to_le_bytes();
                let Some(f) = CanFrame::from_parts(m.id, data, len) else {
                    continue;
                };
                if let Err(e) = m.decode(&f, &mut out) {
                    says_something("dbc decode", &e);
                }
                let other =
                    CanFrame::from_parts(Id::Standard(hilbench_core::StandardId::ZERO), data, len);
                if let Some(o) = other {
                    if let Err(e) = m.decode(&o, &mut out) {
                        says_something("dbc decode", &e);
                    }
                }
            }
            let mut short = vec![0.0; n.saturating_sub(1)];
            if let Some(f) = CanFrame::from_parts(m.id, [0; 8], m.dlc.min(8)) {
                if let Err(e) = m.decode(&f, &mut short) {
                    says_something("dbc decode", &e);
                }
            }
        }
    });
}

#[test]
fn fuzz_socketcand_parser() {
    fuzz("socketcand", &seeds("socketcand", "txt"), |bytes| {
        let mut framer = Framer::new(256);
        let mut chunks = Vec::new();
        // However the bytes arrive: in pieces whose sizes come from the input.
        let mut rest = bytes;
        while !rest.is_empty() {
            let n = (usize::from(rest[0]) % 17 + 1).min(rest.len());
            framer.push(&rest[..n], &mut chunks);
            rest = &rest[n..];
        }
        for c in chunks {
            match c {
                Chunk::Element(e) => {
                    if let Err(err) = parse_command(&e) {
                        says_something("socketcand command", &err);
                    }
                    if let Err(err) = parse_frame(&e) {
                        says_something("socketcand frame", &err);
                    }
                }
                Chunk::Bad(m) => says_something("socketcand framer", &m),
            }
        }
    });
}

#[test]
fn fuzz_stdio_protocol_parser() {
    fuzz("stdio", &seeds("stdio", "txt"), |bytes| {
        let text = String::from_utf8_lossy(bytes);
        for (k, line) in text.lines().enumerate() {
            for tick in [0, k as u32, 3, u32::MAX] {
                if let Err(e) = parse_answer(line, tick) {
                    says_something("stdio", &e);
                }
            }
        }
    });
}

#[test]
fn fuzz_mcap_reader_of_replay() {
    let path = Path::new("fuzz.mcap");
    fuzz("mcap", &seeds("mcap", "mcap"), |bytes| {
        if let Err(e) = hilbench_engine::replay::parse_recording(bytes, path) {
            says_something("mcap", &e);
        }
    });
}
