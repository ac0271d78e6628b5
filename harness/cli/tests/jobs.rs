//! `--jobs`: `run`, `search` and `tables` give the same output, byte for byte, on one thread and
//! on several (issue 16), and bad values are refused.
//!
//! Each pair is run back to back with the same arguments except `--jobs`; the outputs compared
//! are the files and the stdout a user keeps (no wall time is in them).

mod common;
use common::*;

use std::process::Output;

fn report(o: &Output) -> String {
    format!(
        "stdout:\n{}\nstderr:\n{}",
        stdout(o),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `hilbench run SCENARIO --jobs J --json FILE` plus `extra`: (exit code, JSON, stdout).
fn run_json(
    scenario: &str,
    jobs: &str,
    extra: &[&str],
    name: &str,
) -> (Option<i32>, String, String) {
    let dir = scratch(name);
    let json = dir.join("run.json");
    let mut args = vec!["run", scenario, "-q", "--jobs", jobs, "--json", s(&json)];
    args.extend_from_slice(extra);
    let o = hilbench(&args);
    assert!(
        matches!(o.status.code(), Some(0 | 3)),
        "run {scenario} --jobs {jobs}: {}",
        report(&o)
    );
    let text = std::fs::read_to_string(&json).expect("the JSON result was written");
    (o.status.code(), text, stdout(&o))
}

#[test]
fn run_gives_the_same_result_on_one_thread_and_on_several() {
    // One scenario of each rig, with several cases and trials each (so trials of different
    // cases interleave on the threads), a sweep (one trial per frequency, a case-level
    // bandwidth) and a scenario with graded channels and their precision across trials.
    for (i, (scenario, extra)) in [
        ("scenarios/servo/step.toml", &["--trials", "3"][..]),
        ("scenarios/servo/sweep.toml", &[][..]),
        (
            "scenarios/elbow/table4_min_loads.toml",
            &["--trials", "2"][..],
        ),
        ("scenarios/cpm/table4_autotune.toml", &["--trials", "2"][..]),
    ]
    .into_iter()
    .enumerate()
    {
        let one = run_json(scenario, "1", extra, &format!("one{i}"));
        let three = run_json(scenario, "3", extra, &format!("three{i}"));
        assert_eq!(one.0, three.0, "{scenario}: exit codes differ");
        assert!(one.1 == three.1, "{scenario}: the JSON results differ");
        assert!(one.2 == three.2, "{scenario}: the terminal reports differ");
        // Not vacuous: the run graded every case it has, with every trial.
        let v: serde_json::Value = serde_json::from_str(&one.1).expect("JSON");
        let cases = v["cases"].as_array().expect("cases");
        assert!(cases.len() >= 2 || scenario.contains("sweep"), "{scenario}");
        let trials = v["trials"].as_u64().expect("trials") as usize;
        assert!(trials >= 2, "{scenario}");
        for c in cases {
            assert_eq!(
                c["trials"].as_array().map(Vec::len),
                Some(trials),
                "{scenario}"
            );
        }
    }
}

#[test]
fn html_and_traces_are_the_same_on_one_thread_and_on_several() {
    let mut pages = Vec::new();
    for jobs in ["1", "2"] {
        let dir = scratch(&format!("html{jobs}"));
        let html = dir.join("run.html");
        let trace = dir.join("trace");
        let o = hilbench(&[
            "run",
            "scenarios/servo/step.toml",
            "-q",
            "--trials",
            "2",
            "--jobs",
            jobs,
            "--html",
            s(&html),
            "--trace",
            s(&trace),
        ]);
        assert!(matches!(o.status.code(), Some(0 | 3)), "{}", report(&o));
        let mut files: Vec<_> = std::fs::read_dir(&trace)
            .expect("trace dir")
            .map(|e| e.expect("entry").path())
            .collect();
        files.sort();
        // 12 cases × 2 trials.
        assert_eq!(files.len(), 24);
        let traces: Vec<(String, Vec<u8>)> = files
            .iter()
            .map(|p| {
                (
                    p.file_name().expect("name").to_string_lossy().into_owned(),
                    std::fs::read(p).expect("trace"),
                )
            })
            .collect();
        pages.push((std::fs::read(&html).expect("html"), traces));
    }
    assert!(pages[0].0 == pages[1].0, "the HTML pages differ");
    assert!(pages[0].1 == pages[1].1, "the traces differ");
}

/// `text` with every wall time `(12.3 s` written as `(T s`.
fn without_wall_times(text: &str) -> String {
    let mut out = String::new();
    for (i, part) in text.split('(').enumerate() {
        if i > 0 {
            out.push('(');
        }
        let number = part
            .find(" s")
            .map(|end| &part[..end])
            .filter(|n| !n.is_empty() && n.parse::<f64>().is_ok());
        match number {
            Some(n) => {
                out.push('T');
                out.push_str(&part[n.len()..]);
            }
            None => out.push_str(part),
        }
    }
    out
}

#[test]
fn search_gives_the_same_search_and_reproducer_on_one_thread_and_on_several() {
    let mut seen = Vec::new();
    for jobs in ["1", "2"] {
        let out = scratch(&format!("search{jobs}"));
        let o = hilbench(&[
            "search",
            "scenarios/servo/broken_no_clamp.toml",
            "--seed",
            "1",
            "--jobs",
            jobs,
            "-q",
            "--out",
            s(&out),
        ]);
        assert_eq!(o.status.code(), Some(3), "{}", report(&o));
        let repro = std::fs::read(out.join("servo-broken-no-clamp-repro-1.toml"))
            .expect("the reproducer was written");
        // The output names the output directory, which differs, and the search's wall time:
        // compare without them.
        let text = without_wall_times(&stdout(&o).replace(s(&out), "OUT"));
        seen.push((text, repro));
    }
    assert!(seen[0].0 == seen[1].0, "the search reports differ");
    assert!(seen[0].1 == seen[1].1, "the reproducers differ");
}

#[test]
fn tables_are_the_same_on_one_thread_and_on_several() {
    let mut seen = Vec::new();
    for jobs in ["1", "2"] {
        let out = scratch(&format!("tables{jobs}"));
        let o = hilbench(&[
            "tables",
            "scenarios/elbow/table5_ps_m90.toml",
            "scenarios/elbow/table4_min_loads.toml",
            "scenarios/servo/step.toml",
            "--jobs",
            jobs,
            "-q",
            "--trials",
            "2",
            "--out",
            s(&out),
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", report(&o));
        let mut files: Vec<_> = std::fs::read_dir(&out)
            .expect("tables dir")
            .map(|e| e.expect("entry").path())
            .collect();
        files.sort();
        assert!(!files.is_empty());
        let contents: Vec<(String, Vec<u8>)> = files
            .iter()
            .map(|p| {
                (
                    p.file_name().expect("name").to_string_lossy().into_owned(),
                    std::fs::read(p).expect("table file"),
                )
            })
            .collect();
        seen.push((stdout(&o).replace(s(&out), "OUT"), contents));
    }
    assert!(seen[0].0 == seen[1].0, "the Markdown on stdout differs");
    assert!(seen[0].1 == seen[1].1, "the table files differ");
}

#[test]
fn jobs_outside_its_range_is_refused_naming_the_flag() {
    for cmd in ["run", "search", "tables", "suite", "fit"] {
        let o = hilbench(&[cmd, "scenarios/servo/step.toml", "--jobs", "0"]);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {}", report(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("--jobs"), "{cmd}: {err}");
        assert!(
            err.contains("1..=1024") || err.contains("not in 1..=1024"),
            "{cmd}: {err}"
        );
    }
}
