//! `hilbench suite` and `hilbench merge` as CI uses them: the committed baseline holds on the
//! unchanged tree and catches a changed controller; `--jobs` and `--shard` + `merge` give the
//! same JSON byte for byte as one serial run; overlapping shards are refused.

mod common;
use common::*;

use std::path::Path;
use std::process::Output;

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("create copy");
    for e in std::fs::read_dir(from).expect("read dir") {
        let e = e.expect("entry");
        let target = to.join(e.file_name());
        if e.path().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), &target).expect("copy file");
        }
    }
}

/// Every `*.toml` under `scenarios/`, as the suite names them, in path order.
fn scenario_files() -> Vec<String> {
    fn walk(dir: &Path, rel: &str, out: &mut Vec<String>) {
        let mut entries: Vec<_> = std::fs::read_dir(dir)
            .expect("read dir")
            .map(|e| e.expect("entry").path())
            .collect();
        entries.sort();
        for p in entries {
            let name = p.file_name().expect("name").to_string_lossy().into_owned();
            if p.is_dir() {
                walk(&p, &format!("{rel}/{name}"), out);
            } else if name.ends_with(".toml")
                && !name.ends_with(".fit.toml")
                && !name.ends_with(".cal.toml")
            {
                // Fit files and calibrations live beside the scenarios; the suite skips them.
                out.push(format!("{rel}/{name}"));
            }
        }
    }
    let mut out = Vec::new();
    walk(&repo().join("scenarios"), "scenarios", &mut out);
    out
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn the_unchanged_tree_matches_the_committed_baseline() {
    let o = hilbench(&[
        "suite",
        "scenarios",
        "--baseline",
        "scenarios/baseline.json",
        "--jobs",
        "2",
        "-q",
    ]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{out}\n{}", stderr(&o));
    assert!(
        out.contains("baseline scenarios/baseline.json: no changes"),
        "{out}"
    );
    assert!(
        out.contains("PASS: no regression (") && out.contains("known failures) against"),
        "{out}"
    );
    // The scenarios that fail their thresholds by design are still shown failing.
    assert!(out.contains("FAIL  servo-unstable-kp6"), "{out}");
    for word in ["WORSE", "BETTER", "CHANGED", "MISSING", "NEW"] {
        assert!(!out.contains(word), "{word} in {out}");
    }
}

#[test]
fn a_changed_controller_parameter_regresses_and_names_what_moved() {
    let dir = scratch("changed");
    let copy = dir.join("scenarios");
    copy_dir(&repo().join("scenarios"), &copy);
    // The PI's output offset, not a gain, so the case labels stay those of the baseline.
    let step = copy.join("servo/step.toml");
    let mut text = std::fs::read_to_string(&step).expect("step.toml");
    assert!(!text.contains("[dut.params]"));
    text.push_str("\n[dut.params]\nnull_offset = -7.0\n");
    std::fs::write(&step, text).expect("write step.toml");

    let md = dir.join("summary.md");
    let o = hilbench(&[
        "suite",
        s(&copy),
        "--baseline",
        "scenarios/baseline.json",
        "--markdown",
        s(&md),
        "--jobs",
        "2",
        "-q",
    ]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(3), "{out}\n{}", stderr(&o));
    assert!(out.contains("REGRESSION:"), "{out}");
    let changes: Vec<&str> = out
        .lines()
        .filter(|l| l.ends_with(" WORSE") || l.ends_with(" BETTER"))
        .collect();
    assert!(
        changes.iter().any(|l| l.ends_with(" WORSE")),
        "no WORSE line: {out}"
    );
    for l in &changes {
        // `servo-step / Kp=2 Ki=0.5 / overshoot_pct: 6.076 -> 6.400 (+0.324, tolerance ...) WORSE`
        assert!(l.trim_start().starts_with("servo-step / Kp="), "{l}");
        assert!(l.contains(" -> ") && l.contains("tolerance"), "{l}");
    }
    // Only the changed scenario moved.
    assert!(
        !out.contains("servo-muscle /") && !out.contains("servo-triangle /"),
        "{out}"
    );
    let md = std::fs::read_to_string(&md).expect("markdown");
    assert!(
        md.contains("| servo-step | Kp=") && md.contains("WORSE"),
        "{md}"
    );
}

#[test]
fn jobs_2_writes_the_same_json_as_jobs_1() {
    let dir = scratch("jobs");
    let (one, two) = (dir.join("one.json"), dir.join("two.json"));
    let junit = dir.join("suite.xml");
    let a = hilbench(&["suite", "--trials", "1", "--json", s(&one), "-q"]);
    let b = hilbench(&[
        "suite",
        "--trials",
        "1",
        "--jobs",
        "2",
        "--json",
        s(&two),
        "--junit",
        s(&junit),
        "-q",
    ]);
    // unstable_kp6 and the step fail their thresholds: exit 3 without a baseline.
    assert_eq!(a.status.code(), Some(3), "{}", stderr(&a));
    assert_eq!(b.status.code(), Some(3), "{}", stderr(&b));
    assert!(
        read(&one) == read(&two),
        "--jobs 2 JSON differs from --jobs 1"
    );
    assert_eq!(stdout(&a).lines().count(), stdout(&b).lines().count());
    let json: serde_json::Value = serde_json::from_slice(&read(&one)).expect("JSON");
    let runs = json["runs"].as_array().expect("runs");
    let files: Vec<&str> = runs.iter().filter_map(|r| r["file"].as_str()).collect();
    let expected = scenario_files();
    assert!(expected.len() >= 5, "{expected:?}");
    assert_eq!(files, expected);
    assert!(json["shard"].is_null());
    // No wall-clock figure can sneak into the JSON.
    assert!(!String::from_utf8_lossy(&read(&one)).contains("wall"));
    let xml = std::fs::read_to_string(&junit).expect("junit");
    assert_eq!(xml.matches("<testsuite ").count(), expected.len(), "{xml}");
}

#[test]
fn shards_merged_equal_the_unsharded_run_and_overlaps_are_refused() {
    let dir = scratch("shards");
    let all = dir.join("all.json");
    let (s1, s2, merged) = (dir.join("1.json"), dir.join("2.json"), dir.join("m.json"));
    hilbench(&["suite", "--trials", "1", "--json", s(&all), "-q"]);
    let o1 = hilbench(&[
        "suite",
        "--trials",
        "1",
        "--shard",
        "1/2",
        "--json",
        s(&s1),
        "-q",
    ]);
    let o2 = hilbench(&[
        "suite",
        "--trials",
        "1",
        "--shard",
        "2/2",
        "--json",
        s(&s2),
        "-q",
    ]);
    // Shard 1/2 holds the even indices of the sorted scenarios, shard 2/2 the odd ones.
    let json: serde_json::Value = serde_json::from_slice(&read(&all)).expect("JSON");
    let names: Vec<&str> = json["runs"]
        .as_array()
        .expect("runs")
        .iter()
        .filter_map(|r| r["scenario"].as_str())
        .collect();
    assert_eq!(names.len(), scenario_files().len());
    for (o, k) in [(&o1, 0), (&o2, 1)] {
        let out = stdout(o);
        let ran: Vec<&str> = out
            .lines()
            .filter(|l| l.starts_with("PASS  ") || l.starts_with("FAIL  "))
            .filter_map(|l| l.split_whitespace().nth(1))
            .collect();
        let expected: Vec<&str> = names.iter().copied().skip(k).step_by(2).collect();
        assert_eq!(ran, expected, "{out}");
    }
    let m = hilbench(&["merge", s(&merged), s(&s2), s(&s1)]);
    assert_eq!(m.status.code(), Some(3), "{}", stderr(&m));
    assert!(
        read(&merged) == read(&all),
        "merged shards differ from the unsharded run"
    );
    // OUT may be stdout (the report then on stderr), and merge writes a page like suite's.
    let page = dir.join("merged.html");
    let m = hilbench(&["merge", "-", s(&s2), s(&s1), "--html", s(&page)]);
    assert_eq!(m.status.code(), Some(3), "{}", stderr(&m));
    assert!(
        m.stdout == read(&all),
        "merge - writes the merged result to stdout"
    );
    assert!(stderr(&m).contains("FAIL"), "the report went to stderr");
    let html = String::from_utf8(read(&page)).expect("UTF-8 page");
    for name in &names {
        assert!(html.contains(name), "{name} on the merged page");
    }

    // The same shard twice, or a shard with the whole suite, overlaps.
    let bad = dir.join("bad.json");
    for inputs in [[&s1, &s1], [&s2, &all]] {
        let o = hilbench(&["merge", s(&bad), s(inputs[0]), s(inputs[1])]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains("overlap"), "{err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(!bad.exists(), "nothing is written on an overlap");
    }
    let o = hilbench(&["merge", s(&s1), s(&s1), s(&s2)]);
    assert_eq!(o.status.code(), Some(1), "OUT is an input: {}", stderr(&o));
    // A missing shard fails the merge instead of reporting PASS on half the suite, and a
    // shard claiming K > N is refused (issues 14 and 15).
    let o = hilbench(&["merge", s(&bad), s(&s1)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("2/2 not given"), "{}", stderr(&o));
    assert!(!bad.exists(), "nothing is written without every shard");
    let text = String::from_utf8(read(&s2)).expect("utf-8");
    let claimed = dir.join("5of2.json");
    let forged = text.replacen("\"shard\": [\n    2,", "\"shard\": [\n    5,", 1);
    assert_ne!(
        forged,
        text,
        "the shard field is where the test expects it: {}",
        &text[..200.min(text.len())]
    );
    std::fs::write(&claimed, forged).expect("write");
    let o = hilbench(&["merge", s(&bad), s(&s1), s(&claimed)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("5/2"), "{}", stderr(&o));
}

#[test]
fn without_a_baseline_a_failing_case_exits_3_and_update_keeps_the_tolerances() {
    let o = hilbench(&["suite", "scenarios/servo/unstable_kp6.toml", "-q"]);
    assert_eq!(o.status.code(), Some(3), "{}", stdout(&o));
    assert!(stdout(&o).contains("stability"), "{}", stdout(&o));

    let dir = scratch("update");
    let base = dir.join("baseline.json");
    std::fs::write(
        &base,
        r#"{ "tolerance": { "default": { "abs": 1e-9 }, "max_abs_error_deg": { "abs": 0.5 } }, "scenarios": {} }"#,
    )
    .expect("write baseline");
    let muscle = "scenarios/servo/muscle.toml";
    let args = [
        "suite",
        muscle,
        "--trials",
        "1",
        "--baseline",
        s(&base),
        "-q",
    ];
    // A case the baseline lacks is new; it passes its thresholds, so no failure.
    let o = hilbench(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    assert!(stdout(&o).contains("new case NEW"), "{}", stdout(&o));
    let mut update = args.to_vec();
    update.push("--update-baseline");
    let o = hilbench(&update);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let written: serde_json::Value = serde_json::from_slice(&read(&base)).expect("baseline");
    assert_eq!(written["tolerance"]["max_abs_error_deg"]["abs"], 0.5);
    assert!(written["scenarios"]["servo-muscle"]["Kp=1.2 Ki=0.2"]["mean_abs_error_deg"].is_f64());
    let o = hilbench(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    assert!(stdout(&o).contains("no changes"), "{}", stdout(&o));
    // Three trials move the means: a regression (exit 3) against the one-trial baseline.
    let o = hilbench(&["suite", muscle, "--baseline", s(&base), "-q"]);
    assert_eq!(o.status.code(), Some(3), "{}", stdout(&o));
    // The metric's own tolerance applies, the default to the others.
    assert!(stdout(&o).contains("max_abs_error_deg: "), "{}", stdout(&o));
    assert!(
        stdout(&o).contains("tolerance 0.5) WORSE"),
        "{}",
        stdout(&o)
    );
    assert!(
        stdout(&o).contains("tolerance 1e-9) WORSE"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn bad_flags_are_usage_errors() {
    for args in [
        &["suite", "--shard", "3/2"][..],
        &["suite", "--shard", "0/2"],
        &["suite", "--shard", "two"],
        &["suite", "--jobs", "0"],
        &["suite", "--update-baseline"],
        &[
            "suite",
            "--shard",
            "1/2",
            "--baseline",
            "b.json",
            "--update-baseline",
        ],
        &["merge", "out.json"],
    ] {
        let o = hilbench(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    }
    let o = hilbench(&["suite", "no/such/dir"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("no/such/dir"), "{}", stderr(&o));
}

/// `suite --html` writes one page for the whole suite: a linked summary line per scenario with
/// its verdict, then each scenario's section with its tables and an SVG plot per case.
#[test]
fn the_suite_html_page_has_every_scenario_with_its_verdict_and_plots() {
    let dir = scratch("suite-html");
    let page = dir.join("suite.html");
    let o = hilbench(&[
        "suite",
        "scenarios/servo/step.toml",
        "scenarios/servo/triangle.toml",
        "--trials",
        "1",
        "--html",
        s(&page),
        "-q",
    ]);
    // On the calibrated servo the step fails 003's overshoot goal at P = 2, I = 0.8 and the
    // triangle Table 10's error goal (see README): exit 3.
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let html = std::fs::read_to_string(&page).expect("page");
    assert!(html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"));
    assert_eq!(html.matches("<!DOCTYPE html>").count(), 1, "one document");
    assert!(
        html.contains("2 scenario(s), 2 with a failing case."),
        "summary"
    );
    for (i, name) in ["servo-step", "servo-triangle"].iter().enumerate() {
        assert!(
            html.contains(&format!("<a href=\"#run{i}\">{name}</a>")),
            "{name} linked"
        );
        assert!(
            html.contains(&format!("<section id=\"run{i}\">")),
            "{name} section"
        );
    }
    // One plot per case at least: the step has 12 cases, the triangle its own.
    assert!(html.matches("<svg").count() >= 13, "plots");
}

/// One gain of one case changed (Kp 2 → 2.2 in the step test's first case): the label changes
/// with it, and the suite compares the case with the one it replaced, naming what moved.
#[test]
fn a_changed_gain_regresses_and_names_the_metrics_that_moved() {
    let dir = scratch("changed-gain");
    let copy = dir.join("scenarios");
    copy_dir(&repo().join("scenarios"), &copy);
    let step = copy.join("servo/step.toml");
    let text = std::fs::read_to_string(&step).expect("step.toml");
    let first = "[[dut.gains]]\nkp = 2.0\nki = 0.5\n";
    assert!(text.contains(first), "the step test's first case moved");
    let changed = text.replacen(first, "[[dut.gains]]\nkp = 2.2\nki = 0.5\n", 1);
    std::fs::write(&step, changed).expect("write step.toml");
    let o = hilbench(&[
        "suite",
        s(&copy.join("servo")),
        "--baseline",
        "scenarios/baseline.json",
        "-q",
    ]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(3), "{out}\n{}", stderr(&o));
    let case = "servo-step / Kp=2 Ki=0.5 → Kp=2.2 Ki=0.5";
    assert!(
        out.contains(&format!("{case}: its gains or parameters changed")),
        "{out}"
    );
    let moved: Vec<&str> = out
        .lines()
        .filter(|l| l.trim_start().starts_with(&format!("{case} / ")))
        .collect();
    assert!(moved.iter().any(|l| l.ends_with(" WORSE")), "{out}");
    assert!(!out.contains("MISSING") && !out.contains("NEW"), "{out}");
}

/// issue 15, "one verdict everywhere": against a baseline, a failure it records is a known
/// failure, and the exit code, the last line, JUnit, HTML and Markdown all say the same; a
/// regression of a case that still passes its thresholds fails every one of them.
#[test]
fn exit_code_terminal_junit_html_and_markdown_state_one_verdict() {
    let dir = scratch("one-verdict");
    let outputs = |tag: &str| {
        (
            dir.join(format!("{tag}.xml")),
            dir.join(format!("{tag}.html")),
            dir.join(format!("{tag}.md")),
        )
    };
    let run = |baseline: &Path, tag: &str| {
        let (j, h, m) = outputs(tag);
        let o = hilbench(&[
            "suite",
            "scenarios/servo",
            "--baseline",
            s(baseline),
            "--junit",
            s(&j),
            "--html",
            s(&h),
            "--markdown",
            s(&m),
            "-q",
        ]);
        let read = |p: &Path| std::fs::read_to_string(p).expect("written");
        (o, read(&j), read(&h), read(&m))
    };
    // The committed baseline records the servo's failing cases (the step's P = 2, I = 0.8,
    // the datasheet servo, the triangle, the unstable loop): no regression.
    let committed = repo().join("scenarios/baseline.json");
    let (o, junit, html, md) = run(&committed, "known");
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{out}\n{}", stderr(&o));
    let last = out.lines().last().unwrap_or_default().to_string();
    let start = last.find("no regression (").expect("the headline");
    let headline = &last[start
        ..last[start..]
            .find(')')
            .map_or(last.len(), |e| start + e + 1)];
    assert!(headline.contains("known failures"), "{last}");
    assert!(junit.contains(" failures=\"0\""), "no failure in JUnit");
    assert!(junit.contains("<skipped message=\"known failure (recorded in the baseline): "));
    assert!(!junit.contains("<failure "), "{junit}");
    assert!(
        html.contains(&format!("<span class=\"badge pass\">{headline}</span>")),
        "{headline}"
    );
    assert!(md.contains(&format!("**Verdict: {headline}**")), "{md}");
    // Every test case carries a time.
    assert!(junit.contains("<testcase "), "{junit}");
    assert_eq!(
        junit
            .lines()
            .filter(|l| l.trim_start().starts_with("<testcase ") && !l.contains(" time=\""))
            .count(),
        0,
        "{junit}"
    );

    // A passing case's rise time halved in the baseline (so it is now twice as slow): a
    // regression, though every threshold the case has still holds.
    let mut b: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&committed).expect("baseline"))
            .expect("json");
    let cell = &mut b["scenarios"]["servo-step"]["Kp=1 Ki=0.2"]["rise_time_s"];
    let v = cell.as_f64().expect("a recorded rise time");
    *cell = serde_json::json!(v * 0.5);
    let moved = dir.join("moved.json");
    std::fs::write(&moved, serde_json::to_string(&b).expect("json")).expect("write");
    let (o, junit, html, md) = run(&moved, "regressed");
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(3), "{out}");
    assert!(
        out.lines()
            .last()
            .unwrap_or_default()
            .starts_with("REGRESSION: 1 "),
        "{out}"
    );
    assert!(junit.contains("<testsuite name=\"baseline "), "{junit}");
    assert_eq!(junit.matches("type=\"regression\"").count(), 1, "{junit}");
    assert!(
        junit.contains("servo-step / Kp=1 Ki=0.2 / rise_time_s"),
        "{junit}"
    );
    assert!(html.contains("<span class=\"badge fail\">REGRESSION (1)</span>"));
    assert!(md.contains("**Verdict: REGRESSION (1)**"), "{md}");
}

/// `suite` with these environment variables set (and the shard variables of this test's own
/// environment cleared, so a CI runner's do not leak in).
fn suite_env(args: &[&str], vars: &[(&str, &str)]) -> std::process::Output {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_hilbench"));
    c.arg("suite").args(args).current_dir(repo());
    for v in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_COUNT",
        "SLURM_ARRAY_TASK_MIN",
        "SLURM_ARRAY_TASK_MAX",
        "JOB_COMPLETION_INDEX",
        "HILBENCH_SHARD_INDEX",
        "HILBENCH_SHARD_COUNT",
    ] {
        c.env_remove(v);
    }
    c.envs(vars.iter().copied());
    c.output().expect("the hilbench binary runs")
}

#[test]
fn shard_auto_takes_the_shard_from_a_slurm_array_kubernetes_or_a_ci_matrix() {
    let dir = scratch("shard-auto");
    let given = dir.join("given.json");
    let o = suite_env(
        &[
            "scenarios/servo",
            "--trials",
            "1",
            "--shard",
            "2/3",
            "--json",
            s(&given),
            "-q",
        ],
        &[],
    );
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    let slurm = [
        ("SLURM_ARRAY_TASK_ID", "11"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
        ("SLURM_ARRAY_TASK_MIN", "10"),
        ("SLURM_ARRAY_TASK_MAX", "12"),
    ];
    let k8s = [("JOB_COMPLETION_INDEX", "1")];
    let matrix = [("HILBENCH_SHARD_INDEX", "1"), ("HILBENCH_SHARD_COUNT", "3")];
    for (name, shard, vars) in [
        ("slurm", "auto", &slurm[..]),
        ("k8s", "auto/3", &k8s[..]),
        ("matrix", "auto", &matrix[..]),
    ] {
        let out = dir.join(format!("{name}.json"));
        let o = suite_env(
            &[
                "scenarios/servo",
                "--trials",
                "1",
                "--shard",
                shard,
                "--json",
                s(&out),
                "-q",
            ],
            vars,
        );
        assert!(
            matches!(o.status.code(), Some(0 | 3)),
            "{name}: {}",
            stderr(&o)
        );
        assert!(
            stderr(&o).starts_with("shard 2/3 ("),
            "{name}: {}",
            stderr(&o)
        );
        assert!(
            read(&out) == read(&given),
            "{name}: not the result of --shard 2/3"
        );
    }
    // Bad environments: exit 1 before anything runs, naming the variable.
    for (vars, shard, needle) in [
        (&[][..], "auto", "no scheduler's shard index"),
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "5"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_MAX", "4"),
            ][..],
            "auto",
            "beyond the count",
        ),
        (
            &[("JOB_COMPLETION_INDEX", "0")][..],
            "auto",
            "--shard auto/N",
        ),
        (
            &[
                ("HILBENCH_SHARD_INDEX", "one"),
                ("HILBENCH_SHARD_COUNT", "2"),
            ][..],
            "auto",
            "HILBENCH_SHARD_INDEX = `one`",
        ),
    ] {
        let out = dir.join("refused.json");
        let o = suite_env(
            &["scenarios/servo", "--shard", shard, "--json", s(&out)],
            vars,
        );
        assert_eq!(o.status.code(), Some(1), "{vars:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{vars:?}: {}", stderr(&o));
        assert!(!out.exists(), "{vars:?}: nothing is written");
    }
}
