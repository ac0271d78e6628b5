//! `hilbench tables`: 000 Appendix B regenerated from the scenarios that declare a [table], as
//! Markdown beside the published figures and as CSV in the published CSV's own format.

mod common;

use common::{hilbench, s, scratch, stdout};

#[test]
fn tables_writes_markdown_beside_the_thesis_and_csv_in_its_format() {
    let dir = scratch("tables");
    let out = hilbench(&[
        "tables",
        "scenarios/elbow/table3_triceps.toml",
        "scenarios/elbow/table9_concurrent.toml",
        "--trials",
        "2",
        "-q",
        "--out",
        s(&dir),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = stdout(&out);
    assert!(md.contains("### Table 3: Performance of F/E controller as triceps loads are varied"));
    assert!(
        md.contains("| F/E displacement (deg) — triceps load (lb) | 8 | 12 | 16 |"),
        "{md}"
    );
    // Each cell carries the thesis's figure in parentheses: Table 3, 8 lb, Avg Lag 0.50 s.
    let lag_row = md
        .lines()
        .find(|l| l.starts_with("| Avg Lag (s) |"))
        .expect("a lag row");
    assert!(lag_row.contains("(0.50)"), "{lag_row}");
    let csv = std::fs::read_to_string(dir.join("000_appendix_b.csv")).expect("csv");
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some(
            "table,controlled_variable,condition_name,condition_value,avg_error,error_sd,\
             avg_precision,max_error,avg_lag_s"
        )
    );
    let rows: Vec<&str> = lines.collect();
    // Table 3: three variables × three triceps loads; Table 9: two variables × one column.
    assert_eq!(rows.len(), 9 + 2, "{csv}");
    assert!(rows
        .iter()
        .any(|r| r.starts_with("9,ps_displacement_deg,concurrent,20s_period,")));
    assert!(std::fs::read_to_string(dir.join("000_appendix_b.md")).expect("md") == md);
}

#[test]
fn tables_without_table_scenarios_says_so() {
    let out = hilbench(&["tables", "scenarios/cpm", "-q"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("no scenario with a [table] or a [compare]")
    );
}

#[test]
fn tables_scores_the_servo_s_published_figures_with_their_roles_in_its_calibration() {
    let dir = scratch("scorecard");
    let out = hilbench(&[
        "tables",
        "scenarios/servo/step.toml",
        "--trials",
        "2",
        "-q",
        "--out",
        s(&dir),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = stdout(&out);
    assert!(
        md.contains("### 003 Table 8 (scenarios/servo/step.toml)"),
        "{md}"
    );
    assert!(md.contains("Calibrated by `hilbench fit"), "{md}");
    // Table 8's 72 figures: the I = 0.5 block (24) was fitted, the other two (48) held out.
    let csv = std::fs::read_to_string(dir.join("scorecard.csv")).expect("csv");
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 72, "{csv}");
    let fitted = rows.iter().filter(|r| r.ends_with(",fitted")).count();
    let held = rows.iter().filter(|r| r.ends_with(",held out")).count();
    assert_eq!((fitted, held), (24, 48), "{csv}");
    assert!(rows.iter().all(|r| [",within,", ",near,", ",off,"]
        .iter()
        .any(|v| r.contains(v))));
    // The summary line counts every cell once.
    let summary = md
        .lines()
        .find(|l| l.starts_with("**003 Table 8:"))
        .expect("summary");
    // `**003 Table 8: W within, N near, O off; fitted: …`
    let counts = summary
        .split_once(": ")
        .and_then(|(_, rest)| rest.split(';').next())
        .expect("counts");
    let n: usize = counts
        .split(", ")
        .filter_map(|p| p.split(' ').next()?.parse::<usize>().ok())
        .sum();
    assert_eq!(n, 72, "{summary}");
}

#[test]
fn a_scenario_of_two_tables_gives_each_its_own_role() {
    // tables1_2_fe_only.toml grades Table 1 (F/E) and Table 2 (the triceps channel); its fit
    // (fe_only_000.fit.toml) fits on Table 1's figures and holds out Table 2's.
    let dir = scratch("tables-roles");
    let out = hilbench(&[
        "tables",
        "scenarios/elbow/tables1_2_fe_only.toml",
        "--trials",
        "2",
        "-q",
        "--out",
        s(&dir),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = stdout(&out);
    let role = md
        .lines()
        .find(|l| l.starts_with("Role: "))
        .expect("a role line");
    assert!(
        role.starts_with("Role: Table 1 fitted; Table 2 held out."),
        "{role}"
    );
    assert!(role.contains("fe_only_000.fit.toml"), "{role}");
}
