//! The JUnit XML is read correctly by an outside JUnit parser (Python junitparser): the counts
//! of test cases and failures it finds equal the run's own, and failures carry their reasons.

mod common;
use common::*;

use std::path::Path;
use std::process::Command;

#[test]
fn junitparser_reads_what_the_suite_graded() {
    let dir = std::env::temp_dir().join(format!("hilbench-junit-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    let (xml, json) = (dir.join("suite.xml"), dir.join("suite.json"));
    let out = Command::new(env!("CARGO_BIN_EXE_hilbench"))
        .args(["suite", "scenarios", "-q", "--trials", "1", "--junit"])
        .arg(&xml)
        .arg("--json")
        .arg(&json)
        .current_dir(repo())
        .output()
        .expect("runs");
    // The Kp = 6 scenario fails by design, so the suite exits 3.
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    if std::env::var("HILBENCH_SKIP_PYTHON").as_deref() == Ok("1") {
        eprintln!("SKIP: HILBENCH_SKIP_PYTHON=1");
        return;
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/check_junit.py");
    let parsed = Command::new("python3")
        .arg(&script)
        .arg(&xml)
        .output()
        .expect("python3 runs");
    let report = String::from_utf8_lossy(&parsed.stdout);
    assert!(
        parsed.status.success(),
        "junitparser could not read the file (pip install -r tests/requirements.txt):\n{report}{}",
        String::from_utf8_lossy(&parsed.stderr)
    );
    // Expected counts from the suite's own JSON.
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("valid json");
    let runs = v["runs"].as_array().expect("runs");
    assert!(runs.len() >= 5);
    for run in runs {
        let name = run["scenario"].as_str().expect("name");
        let cases = run["cases"].as_array().expect("cases");
        let trials: Vec<&serde_json::Value> = cases
            .iter()
            .flat_map(|c| c["trials"].as_array().expect("trials"))
            .collect();
        let case_checks: Vec<&serde_json::Value> = cases
            .iter()
            .flat_map(|c| c["case_checks"].as_array().expect("checks"))
            .collect();
        let tests = trials.len() + case_checks.len();
        let failures = trials.iter().filter(|t| t["passed"] == false).count()
            + case_checks.iter().filter(|c| c["passed"] == false).count();
        let line = format!("SUITE {name} tests={tests} failures={failures}");
        assert!(
            report.lines().any(|l| l == line),
            "missing `{line}` in:\n{report}"
        );
    }
    assert!(
        report
            .lines()
            .any(|l| l.starts_with("FAIL servo-unstable-kp6 :: Kp=6 Ki=0 / trial 0 ::")),
        "{report}"
    );
}
