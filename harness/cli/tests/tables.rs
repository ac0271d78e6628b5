//! `hilbench tables`: 000 Appendix B regenerated from the scenarios that declare a [table], as
//! Markdown beside the published figures and as CSV in the published CSV's own format.

mod common;

use common::{hilbench, repo, s, scratch, stdout};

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

/// The role line of `hilbench tables` for `scenario`.
fn role_line(scenario: &str, dir: &std::path::Path) -> String {
    let out = hilbench(&["tables", scenario, "--trials", "2", "-q", "--out", s(dir)]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout(&out)
        .lines()
        .find(|l| l.starts_with("Role: "))
        .expect("a role line")
        .to_string()
}

#[test]
fn a_scenario_of_two_tables_gives_each_its_own_role() {
    // tables1_2_fe_only.toml grades Table 1 (F/E) and Table 2 (the triceps channel). Its copy
    // here runs on a calibration whose fit file fits on one table's figures and holds out the
    // other's, or holds out some cases of one.
    let dir = scratch("tables-roles");
    let root = repo();
    let scenario = std::fs::read_to_string(root.join("scenarios/elbow/tables1_2_fe_only.toml"))
        .expect("scenario")
        .replace(
            "calibration = \"fe_only_000.cal.toml\"",
            "calibration = \"cal.toml\"",
        )
        .replace(
            "published = \"data/000_appendix_b.csv\"",
            &format!(
                "published = {:?}",
                root.join("scenarios/elbow/data/000_appendix_b.csv")
            ),
        );
    let write = |name: &str, text: &str| std::fs::write(dir.join(name), text).expect(name);
    write("sc.toml", &scenario);
    write(
        "cal.toml",
        "[plant_params]\n[calibration]\nfit_file = \"fit.toml\"\n",
    );
    let header = "triceps_load_lbf,metric,mean,sd\n";
    write(
        "table1.csv",
        &format!("{header}4,fe_displacement_deg.error_sd,1.13,\n"),
    );
    write(
        "table2.csv",
        &format!("{header}4,triceps_load_lb.error_sd,0.55,\n"),
    );
    write(
        "table2_6lb.csv",
        &format!("{header}6,triceps_load_lb.error_sd,0.55,\n"),
    );
    let fit = |fitted: &str, held_out: &str| {
        format!(
            "[fit]\nscenario = \"sc.toml\"\noutput = \"out.cal.toml\"\n\
             [fit.free]\n\"loop_period.pass_variation_max_s\" = \
             {{ min = 0.0, max = 0.015, start = 0.002 }}\n\
             {fitted}[[validate]]\nfile = \"{held_out}\"\n"
        )
    };
    let sc = dir.join("sc.toml");
    write(
        "fit.toml",
        &fit("[[fit.data]]\nfile = \"table1.csv\"\n", "table2.csv"),
    );
    let role = role_line(s(&sc), &dir);
    assert!(
        role.starts_with("Role: Table 1 fitted; Table 2 held out."),
        "{role}"
    );
    assert!(role.contains("fit.toml"), "{role}");
    // Table 2 fitted at 4 lb, its 6 lb case held out.
    write(
        "fit.toml",
        &fit(
            "[[fit.data]]\nfile = \"table1.csv\"\n[[fit.data]]\nfile = \"table2.csv\"\n",
            "table2_6lb.csv",
        ),
    );
    let role = role_line(s(&sc), &dir);
    assert!(
        role.starts_with("Role: Table 1 fitted; Table 2 fitted, triceps_load_lbf 6 held out."),
        "{role}"
    );
}
