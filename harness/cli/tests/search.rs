//! `hilbench search` as a user meets it: the deliberately broken controller of
//! scenarios/servo/broken_no_clamp.toml is caught and written as a reproducer that `hilbench run`
//! fails; the same seed writes the same file byte for byte; the same PI with its anti-windup on
//! survives the same search.
//!
//! The scenarios run at their full 15 s: the broken PI returns slowly from its overshoot, so a
//! shorter trial would fail it unperturbed. One 15 s trial takes about 35 ms in a debug build.

mod common;
use common::*;

use std::path::{Path, PathBuf};
use std::process::Output;

const BROKEN: &str = "scenarios/servo/broken_no_clamp.toml";

fn report(o: &Output) -> String {
    format!(
        "stdout:\n{}\nstderr:\n{}",
        stdout(o),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The broken scenario with its anti-windup switched back on: the reference configuration.
fn reference_copy(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(repo().join(BROKEN)).expect("read the broken scenario");
    assert_eq!(text.matches("\nanti_windup = false\n").count(), 1);
    let path = dir.join("clamped.toml");
    // The copy lives elsewhere: its calibration is named by its absolute path.
    let calibration = repo().join("scenarios/servo/servo_003.cal.toml");
    let text = text
        .replace("\nanti_windup = false\n", "\nanti_windup = true\n")
        .replace(
            "\"servo_003.cal.toml\"",
            &format!("{:?}", calibration.display().to_string()),
        );
    std::fs::write(&path, text).expect("write the reference copy");
    path
}

#[test]
fn the_broken_controller_is_caught_and_its_reproducer_fails() {
    // As written, the broken scenario passes.
    let o = hilbench(&["run", "-q", BROKEN]);
    assert_eq!(o.status.code(), Some(0), "{}", report(&o));

    let out = scratch("caught");
    let o = hilbench(&["search", BROKEN, "--seed", "1", "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(3), "{}", report(&o));
    let text = stdout(&o);
    assert!(text.contains("VIOLATION: case "), "{text}");
    assert!(text.contains("minimal perturbation:"), "{text}");
    let repro = out.join("servo-broken-no-clamp-repro-1.toml");
    assert!(text.contains(s(&repro)), "{text}");

    let file = std::fs::read_to_string(&repro).expect("the reproducer was written");
    for needle in [
        "# Reproducer written by `hilbench search`",
        "# What failed:",
        " violated: ",
        "# Minimal perturbation (shrunk)",
        "--seed 1 --cases 64",
        "\ntrials = 1\n",
        "\nseed = 2014\n",
        "\nanti_windup = false\n",
    ] {
        assert!(
            file.contains(needle),
            "reproducer lacks `{needle}`:\n{file}"
        );
    }
    assert_eq!(file.matches("[[dut.gains]]").count(), 1, "{file}");

    let o = hilbench(&["run", "-q", s(&repro)]);
    assert_eq!(o.status.code(), Some(3), "{}", report(&o));
}

#[test]
fn the_same_seed_writes_the_same_reproducer_byte_for_byte() {
    let (a, b) = (scratch("same-a"), scratch("same-b"));
    for dir in [&a, &b] {
        let o = hilbench(&[
            "search",
            BROKEN,
            "--seed",
            "42",
            "--cases",
            "16",
            "--out",
            s(dir),
        ]);
        assert_eq!(o.status.code(), Some(3), "{}", report(&o));
    }
    let name = "servo-broken-no-clamp-repro-42.toml";
    let first = std::fs::read(a.join(name)).expect("first reproducer");
    let second = std::fs::read(b.join(name)).expect("second reproducer");
    assert!(!first.is_empty());
    assert!(first == second, "the two searches wrote different files");
}

#[test]
fn with_the_delay_held_to_5_ms_only_the_broken_controller_fails() {
    // Any PI of this loop overshoots past 5 % with about 20 ms of actuation delay, so the
    // delay is held to 5 ms; every other dimension keeps its default range.
    let dir = scratch("isolated");
    let flags = ["--seed", "1", "--cases", "64", "--max-delay-s", "0.005"];

    let mut args = vec!["search", BROKEN, "--out", s(&dir)];
    args.extend(flags);
    let o = hilbench(&args);
    assert_eq!(o.status.code(), Some(3), "{}", report(&o));
    let text = stdout(&o);
    // Shrunk to the one dimension that matters: a start far from 0 winds the integrator up.
    let minimal = text
        .split("minimal perturbation:\n")
        .nth(1)
        .and_then(|rest| rest.split("what failed:").next())
        .expect("a minimal perturbation");
    assert_eq!(
        minimal.trim(),
        "plant_params.initial_angle_deg: 0 -> 161 deg",
        "{text}"
    );
    assert!(text.contains("settling_time_s <= 1 violated: "), "{text}");
    let repro = dir.join("servo-broken-no-clamp-repro-1.toml");
    let file = std::fs::read_to_string(&repro).expect("reproducer");
    assert!(file.contains("initial_angle_deg = 161.0\n"), "{file}");

    let reference = reference_copy(&dir);
    let mut args = vec!["search", s(&reference), "--out", s(&dir)];
    args.extend(flags);
    let o = hilbench(&args);
    assert_eq!(o.status.code(), Some(0), "{}", report(&o));
    assert!(
        stdout(&o).contains("PASS: 64 case(s) ran, no violation"),
        "{}",
        report(&o)
    );
}

#[test]
fn bad_options_are_refused_with_what_is_allowed() {
    let o = hilbench(&["search", BROKEN, "--case", "Kp=9 Ki=9"]);
    assert_eq!(o.status.code(), Some(1), "{}", report(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("\"Kp=1 Ki=0.2\""), "{err}");

    let o = hilbench(&["search", BROKEN, "--max-delay-s", "5"]);
    assert_eq!(o.status.code(), Some(1), "{}", report(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--max-delay-s 5: allowed 0..=2"), "{err}");

    let o = hilbench(&["search", BROKEN, "--cases", "0"]);
    assert_eq!(o.status.code(), Some(1), "{}", report(&o));
    assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
}

/// The elbow's specimen is searched too (000; the "mass and moment arms ±30 %"): with
/// only the plant parameters free, a heavier forearm overloads a load cell on the Table 5
/// trajectory, and the written reproducer fails under `run` the same way.
/// `text` with its one occurrence of `from` replaced by `to`; panics when `from` is missing or
/// repeated, so a shipped scenario that changes under the test cannot leave it unmodified.
fn replace_once(text: &str, from: &str, to: &str) -> String {
    assert_eq!(
        text.matches(from).count(),
        1,
        "`{from}` occurs once in the scenario:\n{text}"
    );
    text.replacen(from, to, 1)
}

/// The indented lines under `heading` in the search's stdout, up to the next unindented line.
fn section(text: &str, heading: &str) -> Vec<String> {
    text.lines()
        .skip_while(|l| *l != heading)
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .map(|l| l.trim().to_string())
        .collect()
}

/// The failed checks of the first case of a `--json` result, as `metric (value)` in the search's
/// own phrasing of the metric name.
fn failed_checks(json: &Path) -> Vec<String> {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(json).expect("json")).expect("valid json");
    let case = &v["cases"][0];
    assert_eq!(case["passed"], false, "{case}");
    let mut out: Vec<String> = case["trials"]
        .as_array()
        .expect("trials")
        .iter()
        .flat_map(|t| t["checks"].as_array().expect("checks").iter())
        .chain(case["case_checks"].as_array().into_iter().flatten())
        .filter(|c| c["passed"] == false)
        .map(|c| c["metric"].as_str().expect("metric").to_string())
        .collect();
    out.sort();
    out.dedup();
    out
}

#[test]
fn search_on_the_elbow_varies_the_specimen_and_writes_a_failing_reproducer() {
    let dir = scratch("search-elbow");
    let text = std::fs::read_to_string(common::repo().join("scenarios/elbow/table5_ps_m90.toml"))
        .expect("shipped scenario");
    // Without the published table (its path is relative to scenarios/elbow), shorter, and
    // without the slack check, which the model fails as written: so a failure needs a
    // perturbation. Each edit must find what it edits.
    let start = text.find("\n[table]\n").expect("a [table]");
    let end = start + 1 + text[start + 1..].find("\n\n").expect("end of [table]");
    let text = format!("{}{}", &text[..start], &text[end..]);
    assert!(!text.contains("[table]"), "{text}");
    let text = replace_once(&text, "duration_s = 33.3", "duration_s = 15.0");
    let text = replace_once(&text, "\"cable_slack\", ", "");
    assert!(!text.contains("cable_slack"), "{text}");
    let calibration = common::repo().join("scenarios/elbow/elbow_000.cal.toml");
    let text = replace_once(
        &text,
        "calibration = \"elbow_000.cal.toml\"",
        &format!("calibration = {:?}", s(&calibration)),
    );
    let sc = dir.join("elbow.toml");
    std::fs::write(&sc, text).expect("write scenario");

    // Unperturbed, the edited scenario passes: whatever fails below, the search's perturbation
    // made it fail.
    let as_written = hilbench(&["run", s(&sc), "-q"]);
    assert_eq!(as_written.status.code(), Some(0), "{}", report(&as_written));

    let out = hilbench(&[
        "search",
        s(&sc),
        "--cases",
        "16",
        "--max-delay-s",
        "0",
        "--max-jitter-s",
        "0",
        "--max-noise-scale",
        "1",
        "--max-drop-probability",
        "0",
        "--fixed-initial-angle",
        "--out",
        s(&dir),
        "-q",
    ]);
    let text = stdout(&out);
    assert_eq!(out.status.code(), Some(3), "{}", report(&out));
    assert!(
        text.contains("forearm_mass_scale, moment_arm_scale, passive_stiffness_scale"),
        "the elbow's knobs are listed: {text}"
    );
    // The perturbation is of the specimen (delay, jitter, noise and drops are held off).
    let minimal = section(&text, "minimal perturbation:");
    assert!(!minimal.is_empty(), "{text}");
    assert!(
        minimal.iter().all(|l| !l.starts_with("none")),
        "the scenario as written must not fail: {text}"
    );
    assert!(
        minimal.iter().any(|l| l.contains("_scale")),
        "a specimen knob was moved: {minimal:?}"
    );
    let reason = section(&text, "what failed:");
    assert!(!reason.is_empty(), "{text}");

    let repro = dir.join("elbow-table5-ps-m90-repro-2008.toml");
    let written = std::fs::read_to_string(&repro).expect("reproducer written");
    assert!(written.contains("[plant_params]"), "{written}");
    // The file says why it fails, in the search's words.
    let said: Vec<String> = written
        .lines()
        .skip_while(|l| *l != "# What failed:")
        .skip(1)
        .take_while(|l| l.starts_with("#   "))
        .map(|l| l.trim_start_matches('#').trim().to_string())
        .collect();
    assert_eq!(said, reason, "{written}");

    // And `run` on it fails those same checks, and only those.
    let json = dir.join("repro.json");
    let run = hilbench(&["run", s(&repro), "-q", "--json", s(&json)]);
    assert_eq!(run.status.code(), Some(3), "the reproducer fails under run");
    let failed = failed_checks(&json);
    assert!(!failed.is_empty(), "{}", report(&run));
    let mut found: Vec<String> = reason
        .iter()
        // `[trial N: ]metric <= limit violated: value`, or `[trial N: ]stability: …; the
        // scenario requires a stable loop`.
        .map(|l| {
            let l = match l.strip_prefix("trial ") {
                Some(rest) => rest.split_once(": ").expect("trial N: ").1,
                None => l,
            };
            l.split([' ', ':']).next().expect("a metric").to_string()
        })
        .collect();
    found.sort();
    found.dedup();
    assert_eq!(
        failed, found,
        "the reproducer fails for the search's reason"
    );
}

/// A campaign split in shards (`search --shard K/N --json`): each shard searches its own
/// perturbations, the same shard gives the same finding byte for byte, and `merge` combines
/// the findings, PASS only when no shard found a violation and refusing a missing shard.
#[test]
fn a_sharded_campaign_merges_its_findings() {
    let dir = scratch("campaign");
    let clamped = reference_copy(&dir);
    let shard = |scenario: &Path, k: u32, file: &str| {
        let json = dir.join(file);
        let o = hilbench(&[
            "search",
            s(scenario),
            "--cases",
            "4",
            "--shard",
            &format!("{k}/2"),
            "--json",
            s(&json),
            "-q",
            "--out",
            s(&dir),
            // As above: any PI of this loop overshoots with about 20 ms of delay.
            "--max-delay-s",
            "0.005",
            "--seed",
            "1",
        ]);
        (o, json)
    };
    // The anti-windup PI survives both shards; the merged campaign passes.
    let (o1, f1) = shard(&clamped, 1, "clamped1.json");
    let (o2, f2) = shard(&clamped, 2, "clamped2.json");
    for o in [&o1, &o2] {
        assert_eq!(o.status.code(), Some(0), "{}", report(o));
    }
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&f2).expect("finding")).expect("JSON");
    assert_eq!(v["shard"], serde_json::json!([2, 2]));
    assert_eq!(v["cases"], 2, "shard 2/2 of 4 cases tries 2");
    assert_ne!(
        v["seed"], v["campaign_seed"],
        "shard 2 searches from its own seed"
    );
    let merged = dir.join("clamped.json");
    let m = hilbench(&["merge", s(&merged), s(&f2), s(&f1)]);
    assert_eq!(m.status.code(), Some(0), "{}", report(&m));
    assert!(
        stdout(&m).contains("PASS: 4 perturbation(s) over 2 shard(s)"),
        "{}",
        report(&m)
    );

    // The broken PI: a shard finds its violation, the same shard again finds the same, and the
    // campaign fails.
    let broken = repo().join(BROKEN);
    let (b1, g1) = shard(&broken, 1, "broken1.json");
    assert_eq!(b1.status.code(), Some(3), "{}", report(&b1));
    let first = std::fs::read(&g1).expect("finding");
    let (_, g1) = shard(&broken, 1, "broken1.json");
    assert!(
        std::fs::read(&g1).expect("finding") == first,
        "not reproducible"
    );
    let (_, g2) = shard(&broken, 2, "broken2.json");
    let merged = dir.join("broken.json");
    let m = hilbench(&["merge", s(&merged), s(&g1), s(&g2)]);
    assert_eq!(m.status.code(), Some(3), "{}", report(&m));
    let c: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&merged).expect("campaign")).expect("JSON");
    assert_eq!(c["kind"], "search_campaign");
    assert!(c["violations"].as_u64() >= Some(1), "{c}");
    // A missing shard is refused, and writes nothing.
    let lone = dir.join("lone.json");
    let m = hilbench(&["merge", s(&lone), s(&g1)]);
    assert_eq!(m.status.code(), Some(1), "{}", report(&m));
    assert!(String::from_utf8_lossy(&m.stderr).contains("2/2 not given"));
    assert!(!lone.exists());
}
