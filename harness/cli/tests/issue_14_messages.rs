//! issue 14, "no silent acceptance" and "messages name the thing": what was still wrong after
//! the first round.
//!
//! - A misspelt `target_param` passed `validate` and failed `run`; it now fails both, with the
//!   same message and a "did you mean". Probe and reference names suggest too.
//! - A value inside `[[dut.gains]]` was reported under `plant_params` or `dut.params`; it is
//!   now `dut.gains[2].plant.…` or `dut.gains[2].…`.
//! - `merge` accepted shards run with different `--trials` or on different scenario files.
//! - A recording that lost its CAN frames replayed as "diverged" (exit 3); it is an error.
//! - A full disk on standard output exited 0 with the results lost.

mod common;

use common::{hilbench, repo, s, scratch};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// Everything the command said: `validate` reports on stdout, errors go to stderr.
fn stderr(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `scenarios/<rig>/<from>` with `old` replaced by `new` (an empty `old` appends `new`), in a
/// scratch copy of the rig's folder (so its relative files resolve, and no other test sees it).
struct Edited(PathBuf);

impl Edited {
    fn new(rig: &str, from: &str, old: &str, new: &str, tag: &str) -> Edited {
        let src = repo().join("scenarios").join(rig);
        let dir = scratch(&format!("{rig}-{tag}"));
        copy_dir(&src, &dir);
        let text = std::fs::read_to_string(src.join(from)).expect("scenario");
        let text = if old.is_empty() {
            format!("{text}\n{new}\n")
        } else {
            assert!(text.contains(old), "{from} lacks {old:?}");
            text.replacen(old, new, 1)
        };
        let path = dir.join(format!("edited_{from}"));
        std::fs::write(&path, text).expect("write");
        Edited(path)
    }
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("dir");
    for e in std::fs::read_dir(from).expect("read dir") {
        let e = e.expect("entry");
        let (src, dst) = (e.path(), to.join(e.file_name()));
        if src.is_dir() {
            copy_dir(&src, &dst);
        } else {
            std::fs::copy(&src, &dst).expect("copy");
        }
    }
}

/// `validate` and `run` both refuse `file` (exit 1), each saying `want`.
fn both_refuse(file: &Path, want: &[&str]) {
    let v = hilbench(&["validate", s(file)]);
    let r = hilbench(&["run", s(file), "--trials", "1", "-q"]);
    for (what, o) in [("validate", &v), ("run", &r)] {
        assert_eq!(o.status.code(), Some(1), "{what}: {}", stderr(o));
        for w in want {
            assert!(stderr(o).contains(w), "{what}: {} lacks {w:?}", stderr(o));
        }
    }
}

#[test]
fn a_misspelt_target_param_is_refused_by_validate_as_by_run() {
    let f = Edited::new(
        "elbow",
        "table3_triceps.toml",
        "target_param = \"triceps_load_lbf\"",
        "target_param = \"tricep_load_lbf\"",
        "target",
    );
    both_refuse(
        &f.0,
        &[
            "target_param = \"tricep_load_lbf\"",
            "did you mean \"triceps_load_lbf\"",
        ],
    );
}

#[test]
fn misspelt_probe_and_reference_names_suggest_the_right_one() {
    let f = Edited::new(
        "elbow",
        "obstacle.toml",
        "probe = \"fe_sensor_deg\"",
        "probe = \"fe_sensr_deg\"",
        "probe",
    );
    both_refuse(
        &f.0,
        &[
            "grading.channels[0].probe",
            "did you mean \"fe_sensor_deg\"",
        ],
    );
    let f = Edited::new(
        "elbow",
        "obstacle.toml",
        "reference = \"report_fe_ref_deg\"",
        "reference = \"report_fe_ref_dg\"",
        "reference",
    );
    both_refuse(
        &f.0,
        &[
            "grading.channels[0].reference",
            "did you mean \"report_fe_ref_deg\"",
        ],
    );
}

#[test]
fn a_bad_value_in_a_gains_entry_names_the_entry() {
    for (old, new, want) in [
        (
            "plant = { triceps_tension0_lbf = 16 }",
            "plant = { triceps_tension0_lbf = -5 }",
            "dut.gains[2].plant.triceps_tension0_lbf = -5",
        ),
        (
            "plant = { triceps_tension0_lbf = 16 }",
            "plant = { tricep_tension0_lbf = 16 }",
            "dut.gains[2].plant: unknown field `tricep_tension0_lbf`",
        ),
        (
            "triceps_load_lbf = 16\n",
            "triceps_load_lbf = 16\nkp_bogus = 3\n",
            "dut.gains[2]: unknown field `kp_bogus`",
        ),
        (
            "triceps_load_lbf = 16\n",
            "triceps_load_lbf = -16\n",
            "dut.gains[2].triceps_load_lbf = -16",
        ),
    ] {
        let f = Edited::new("elbow", "table3_triceps.toml", old, new, "gains");
        let v = hilbench(&["validate", s(&f.0)]);
        assert_eq!(v.status.code(), Some(1), "{new}");
        assert!(stderr(&v).contains(want), "{new}: {}", stderr(&v));
        assert!(!stderr(&v).contains("plant_params"), "{}", stderr(&v));
    }
    // A bad value in the scenario's own table is still named there.
    let f = Edited::new(
        "elbow",
        "table3_triceps.toml",
        "",
        "[plant_params]\nforearm_mass_kg = -1",
        "base",
    );
    let v = hilbench(&["validate", s(&f.0)]);
    assert!(
        stderr(&v).contains("plant_params.forearm_mass_kg"),
        "{}",
        stderr(&v)
    );
}

/// Two short scenarios in `dir`, for a two-shard suite.
fn two_scenarios(dir: &Path) {
    let text = std::fs::read_to_string(repo().join("tests/fuzz_corpus/mcap/short_step.toml"))
        .expect("seed scenario");
    for k in ["a", "b"] {
        let t = text.replace("fuzz-short-step", &format!("short-{k}"));
        std::fs::write(dir.join(format!("{k}.toml")), t).expect("write");
    }
}

fn shard(dir: &Path, k: &str, extra: &[&str]) -> PathBuf {
    let out = dir.join(format!("shard{}.json", k.replace('/', "of")));
    let o = hilbench(
        &[
            &["suite", "-q", s(dir), "--shard", k, "--json", s(&out)][..],
            extra,
        ]
        .concat(),
    );
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    out
}

#[test]
fn merge_refuses_shards_of_different_trials_or_scenario_trees() {
    let dir = scratch("merge");
    let suite = dir.join("suite");
    std::fs::create_dir_all(&suite).expect("dir");
    two_scenarios(&suite);
    let one = shard(&suite, "1/2", &[]);
    let two = shard(&suite, "2/2", &[]);
    let merged = dir.join("merged.json");
    let ok = hilbench(&["merge", s(&merged), s(&one), s(&two)]);
    assert!(matches!(ok.status.code(), Some(0 | 3)), "{}", stderr(&ok));
    // --trials 2 on one shard only.
    let two_trials = shard(&suite, "2/2", &["--trials", "2"]);
    let o = hilbench(&["merge", s(&merged), s(&one), s(&two_trials)]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--trials 2"), "{}", stderr(&o));
    // The other shard run after a scenario's seed changed.
    let a = suite.join("a.toml");
    let text = std::fs::read_to_string(&a).expect("a");
    std::fs::write(&a, text.replace("seed = 14", "seed = 15")).expect("write");
    let edited = shard(&suite, "2/2", &[]);
    let o = hilbench(&["merge", s(&merged), s(&one), s(&edited)]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("scenario tree"), "{}", stderr(&o));
}

#[test]
fn a_recording_that_lost_its_frames_is_an_error_not_a_divergence() {
    let dir = scratch("nocan");
    let seed = repo().join("tests/fuzz_corpus/mcap/short_step.mcap");
    let bytes = std::fs::read(&seed).expect("seed recording");
    // The same recording without its CAN channel.
    let out = dir.join("nocan.mcap");
    {
        let file = std::io::BufWriter::new(std::fs::File::create(&out).expect("create"));
        let mut w = mcap::Writer::new(file).expect("writer");
        let mut kept = 0;
        for m in mcap::MessageStream::new(&bytes).expect("opens") {
            let m = m.expect("reads");
            if !m.channel.topic.ends_with("/can") {
                w.write(&m).expect("write");
                kept += 1;
            }
        }
        assert!(kept > 0);
        w.finish().expect("finish");
    }
    let scenario = repo().join("tests/fuzz_corpus/mcap/short_step.toml");
    let whole = hilbench(&["replay", s(&seed), "--scenario", s(&scenario)]);
    assert_eq!(whole.status.code(), Some(0), "{}", stderr(&whole));
    let o = hilbench(&["replay", s(&out), "--scenario", s(&scenario)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("lost its frames"), "{}", stderr(&o));
}

#[test]
fn a_full_disk_on_standard_output_is_an_error() {
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .expect("/dev/full (Linux)");
    let o = Command::new(env!("CARGO_BIN_EXE_hilbench"))
        .args(["run", "tests/fuzz_corpus/mcap/short_step.toml", "-q"])
        .current_dir(repo())
        .stdout(Stdio::from(full))
        .stderr(Stdio::piped())
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("standard output"), "{}", stderr(&o));
    // A reader that closes early is its choice, not an error (as before).
    let mut child = Command::new(env!("CARGO_BIN_EXE_hilbench"))
        .args(["run", "tests/fuzz_corpus/mcap/short_step.toml", "-q"])
        .current_dir(repo())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("runs");
    drop(child.stdout.take());
    let status = child.wait().expect("exits");
    assert_eq!(status.code(), Some(0));
}
