//! Result tables laid out as a thesis prints them: 000 Appendix B's "Performance of … with
//! various …" tables, one block per controlled variable, one column per condition, rows
//! Avg Error, Error SD, Avg Precision, Max Error, Avg Lag — regenerated from runs, beside the
//! published figures.
//!
//! From a run's case (one condition) and one graded channel (one controlled variable):
//!
//! - Avg Error: the mean over the trials of each trial's mean error (lag removed);
//! - Error SD: the mean over the trials of each trial's error SD;
//! - Avg Precision: the case's precision (per-sample SD across the trials, averaged);
//! - Max Error: the largest of the trials' maximum absolute errors;
//! - Avg Lag: the mean over the trials of the cross-correlation lag, s — only for channels whose
//!   reference moves (000 section 4.1: "Lags and precision were calculated for signals whose
//!   references were sinusoidal").

use crate::score::Verdict;
use hilbench_core::result::{metric, CaseResult};
use std::fmt::Write as _;

/// One row of the CSV, as `000_appendix_b.csv` spells it.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Table number, e.g. `3`.
    pub table: String,
    /// Controlled variable (the channel's name), e.g. `fe_displacement_deg`.
    pub variable: String,
    /// What the columns vary, e.g. `triceps_load_lb`.
    pub condition: String,
    /// This column's value, e.g. `8` or `20s_period`.
    pub value: String,
    /// Avg Error.
    pub avg_error: Option<f64>,
    /// Error SD.
    pub error_sd: Option<f64>,
    /// Avg Precision.
    pub avg_precision: Option<f64>,
    /// Max Error.
    pub max_error: Option<f64>,
    /// Avg Lag, s (moving references only).
    pub avg_lag_s: Option<f64>,
    /// For a published row, its table's precision: the most decimals any figure of the file
    /// is printed with ([`hilbench_core::files::decimals`]). 000 Appendix B's is two, so its
    /// figures are known to ±0.005; table-wide, because the thesis drops trailing zeros (its
    /// Table 2 prints 0.00 as `0` and 0.10 as `0.1`). `None` for the model's rows.
    pub decimals: Option<u32>,
}

/// The CSV header, the same as `000_appendix_b.csv`'s.
pub const HEADER: &str = "table,controlled_variable,condition_name,condition_value,avg_error,\
                          error_sd,avg_precision,max_error,avg_lag_s";

/// The row of `variable` (a graded channel) in case `case`.
pub fn row(
    case: &CaseResult,
    table: &str,
    variable: &str,
    condition: &str,
    value: &str,
    with_lag: bool,
) -> Row {
    let per_trial = |m: &str| -> Vec<f64> {
        case.trials
            .iter()
            .filter_map(|t| metric(&t.metrics, &format!("{variable}.{m}")))
            .collect()
    };
    let mean = |v: Vec<f64>| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    Row {
        table: table.into(),
        variable: variable.into(),
        condition: condition.into(),
        value: value.into(),
        avg_error: mean(per_trial("mean_error")),
        error_sd: mean(per_trial("error_sd")),
        avg_precision: metric(&case.case_metrics, &format!("{variable}.precision")),
        max_error: per_trial("max_abs_error").into_iter().reduce(f64::max),
        avg_lag_s: if with_lag {
            mean(per_trial("lag_s"))
        } else {
            None
        },
        decimals: None,
    }
}

fn cell(v: Option<f64>) -> String {
    v.map_or(String::new(), |v| format!("{v:.2}"))
}

/// The rows as CSV, in `000_appendix_b.csv`'s format.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(HEADER);
    s.push('\n');
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{}",
            crate::csv::quote(&r.table),
            crate::csv::quote(&r.variable),
            crate::csv::quote(&r.condition),
            crate::csv::quote(&r.value),
            cell(r.avg_error),
            cell(r.error_sd),
            cell(r.avg_precision),
            cell(r.max_error),
            cell(r.avg_lag_s)
        );
    }
    s
}

/// Parses a CSV in [`HEADER`]'s format (the published figures).
pub fn parse_csv(text: &str) -> Result<Vec<Row>, String> {
    let mut records = hilbench_core::files::csv_reader(text).into_records();
    match records.next() {
        Some(Ok(h)) if h.iter().collect::<Vec<_>>().join(",") == HEADER => {}
        Some(Err(e)) => return Err(hilbench_core::files::csv_error(&e)),
        other => {
            return Err(format!(
                "expected the header `{HEADER}`, found `{}`",
                other
                    .and_then(Result::ok)
                    .map(|h| h.iter().collect::<Vec<_>>().join(","))
                    .unwrap_or_default()
            ))
        }
    }
    let num = |s: &str, line: u64, col: &str| -> Result<Option<f64>, String> {
        if s.is_empty() {
            return Ok(None);
        }
        s.parse::<f64>()
            .map(Some)
            .map_err(|_| format!("line {line}: column {col}: `{s}` is not a number"))
    };
    let mut rows = Vec::new();
    for record in records {
        let f = record.map_err(|e| hilbench_core::files::csv_error(&e))?;
        let line = f.position().map_or(0, |p| p.line());
        if f.iter().all(str::is_empty) {
            continue; // a line of blanks
        }
        if f.len() != 9 {
            return Err(format!("line {line}: {} columns, expected 9", f.len()));
        }
        rows.push(Row {
            table: f[0].into(),
            variable: f[1].into(),
            condition: f[2].into(),
            value: f[3].into(),
            avg_error: num(&f[4], line, "avg_error")?,
            error_sd: num(&f[5], line, "error_sd")?,
            avg_precision: num(&f[6], line, "avg_precision")?,
            max_error: num(&f[7], line, "max_error")?,
            avg_lag_s: num(&f[8], line, "avg_lag_s")?,
            decimals: (4..9)
                .filter_map(|i| hilbench_core::files::decimals(&f[i]))
                .max(),
        });
    }
    let table_decimals = rows.iter().filter_map(|r| r.decimals).max();
    for r in &mut rows {
        r.decimals = table_decimals;
    }
    Ok(rows)
}

/// Numerically equal condition values match (`1` and `1.0`), other values as text.
fn same_value(a: &str, b: &str) -> bool {
    match (a.parse::<f64>(), b.parse::<f64>()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// Markdown: per table, per controlled variable, a block with one column per condition value
/// and each cell `model (thesis)` when the published figure exists. `titles` gives each table's
/// heading (e.g. `("3", "Performance of F/E controller as triceps loads are varied")`).
pub fn markdown(
    rows: &[Row],
    published: &[Row],
    source: &str,
    titles: &[(String, String)],
) -> String {
    let mut tables: Vec<&str> = Vec::new();
    for r in rows {
        if !tables.contains(&r.table.as_str()) {
            tables.push(&r.table);
        }
    }
    let mut s = String::new();
    for t in tables {
        let title = titles
            .iter()
            .find(|(id, _)| id == t)
            .map_or(String::new(), |(_, title)| format!(": {title}"));
        let _ = writeln!(s, "### Table {t}{title}\n");
        let mut verdicts: Vec<Verdict> = Vec::new();
        let in_table: Vec<&Row> = rows.iter().filter(|r| r.table == t).collect();
        let mut variables: Vec<&str> = Vec::new();
        for r in &in_table {
            if !variables.contains(&r.variable.as_str()) {
                variables.push(&r.variable);
            }
        }
        for v in variables {
            let cols: Vec<&&Row> = in_table.iter().filter(|r| r.variable == v).collect();
            let condition = cols.first().map_or("", |r| r.condition.as_str());
            let _ = write!(s, "| {} — {} |", words(v), words(condition));
            for c in &cols {
                let _ = write!(s, " {} |", c.value);
            }
            let _ = writeln!(s);
            let _ = writeln!(s, "|---|{}", "---:|".repeat(cols.len()));
            type Get = fn(&Row) -> Option<f64>;
            let metrics: [(&str, Get); 5] = [
                ("Avg Error", |r| r.avg_error),
                ("Error SD", |r| r.error_sd),
                ("Avg Precision", |r| r.avg_precision),
                ("Max Error", |r| r.max_error),
                ("Avg Lag (s)", |r| r.avg_lag_s),
            ];
            for (name, get) in metrics {
                if cols.iter().all(|c| get(c).is_none())
                    && !published
                        .iter()
                        .any(|p| p.table == t && p.variable == v && get(p).is_some())
                {
                    continue;
                }
                let _ = write!(s, "| {name} |");
                for c in &cols {
                    let thesis = published
                        .iter()
                        .find(|p| p.table == t && p.variable == v && same_value(&p.value, &c.value))
                        .and_then(|p| get(p).map(|x| (x, p.decimals)));
                    let model = get(c).map_or("—".to_string(), |x| format!("{x:.2}"));
                    match thesis {
                        Some((x, decimals)) => {
                            // The thesis prints one figure per cell, no SD: equal at its
                            // printed precision is within, a factor of 2 near (crate::score).
                            let v = Verdict::of(get(c), x, None, decimals);
                            verdicts.push(v);
                            let mark = match v {
                                Verdict::Within => "✓",
                                Verdict::Near => "~",
                                Verdict::Off => "✗",
                            };
                            let _ = write!(s, " {model} ({x:.2}) {mark} |");
                        }
                        None => {
                            let _ = write!(s, " {model} |");
                        }
                    }
                }
                let _ = writeln!(s);
            }
            let _ = writeln!(s);
        }
        if !verdicts.is_empty() {
            let [w, n, o] = Verdict::tally(verdicts);
            let _ = writeln!(
                s,
                "**Table {t}: {w} within, {n} near, {o} off** (of the cells the thesis gives)\n"
            );
        }
    }
    if !published.is_empty() {
        let _ = writeln!(
            s,
            "Each cell: this model (published figure in {source}) and its verdict: ✓ equal at the \
             published figure's precision, ~ near (within a factor of 2: the thesis gives no SD), \
             ✗ off. Errors and lags in the \
             variable's unit (deg, lb) and seconds."
        );
    }
    s
}

/// A variable or condition of 000's tables in words, as the thesis heads its columns:
/// `fe_displacement_deg` → `F/E displacement (deg)`, `pt_load_lb` → `pronator teres load (lb)`.
pub fn words(name: &str) -> String {
    let (stem, unit) = [
        ("_deg", "deg"),
        ("_lb", "lb"),
        ("_lbf", "lbf"),
        ("_s", "s"),
        ("_nm", "N·m"),
    ]
    .iter()
    .find_map(|(suffix, unit)| name.strip_suffix(suffix).map(|stem| (stem, Some(*unit))))
    .unwrap_or((name, None));
    let stem = match stem {
        "fe_displacement" => "F/E displacement".to_string(),
        "ps_displacement" => "P/S displacement".to_string(),
        "ps_angle" => "P/S angle".to_string(),
        "fe_angle" => "F/E angle".to_string(),
        "pt_load" => "pronator teres load".to_string(),
        "min_biceps_pt_load" => "biceps and pronator teres minimum load".to_string(),
        "concurrent" => "concurrent motion".to_string(),
        other => other.replace('_', " "),
    };
    match unit {
        Some(u) => format!("{stem} ({u})"),
        None => stem,
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // a failed parse fails the test
mod tests {
    use super::*;
    use hilbench_core::result::{Metric, Stability, TrialResult};

    #[test]
    fn a_condition_with_a_comma_survives_the_csv_round_trip() {
        let r = Row {
            table: "Table 5".into(),
            variable: "ps_deg".into(),
            condition: "held angle, pronated".into(),
            value: "-90".into(),
            avg_error: Some(0.25),
            error_sd: None,
            avg_precision: Some(1.5),
            max_error: Some(2.0),
            avg_lag_s: None,
            decimals: None,
        };
        let text = csv(std::slice::from_ref(&r));
        assert!(text.contains("\"held angle, pronated\""), "{text}");
        // Read back, it is a published table, printed to two decimals as `csv` writes it.
        let printed = Row {
            decimals: Some(2),
            ..r
        };
        assert_eq!(parse_csv(&text).expect("parses back"), vec![printed]);
        assert!(parse_csv(&format!("{HEADER}\n   \n"))
            .expect("blank line")
            .is_empty());
    }

    fn trial(mean: f64, sd: f64, max: f64, lag: f64) -> TrialResult {
        TrialResult {
            trial: 0,
            seed: 0,
            metrics: vec![
                Metric::new("fe.mean_error", Some(mean)),
                Metric::new("fe.error_sd", Some(sd)),
                Metric::new("fe.max_abs_error", Some(max)),
                Metric::new("fe.lag_s", Some(lag)),
            ],
            stability: Stability::Stable,
            checks: vec![],
            passed: true,
            end: hilbench_core::result::EndReason::Finished,
            bus: Default::default(),
            dut_wakeups: 0,
            events: vec![],
            realtime: None,
        }
    }

    #[test]
    fn a_row_averages_errors_and_lags_and_takes_the_largest_maximum() {
        let case = CaseResult {
            label: "x".into(),
            params: vec![],
            trials: vec![trial(0.1, 1.0, 4.0, 0.3), trial(0.3, 2.0, 5.0, 0.5)],
            summary: vec![],
            case_metrics: vec![Metric::new("fe.precision", Some(0.7))],
            case_checks: vec![],
            passed: true,
        };
        let r = row(&case, "3", "fe", "triceps_load_lb", "8", true);
        assert!((r.avg_error.unwrap() - 0.2).abs() < 1e-12);
        assert!((r.error_sd.unwrap() - 1.5).abs() < 1e-12);
        assert_eq!(r.max_error, Some(5.0));
        assert!((r.avg_lag_s.unwrap() - 0.4).abs() < 1e-12);
        assert_eq!(r.avg_precision, Some(0.7));
        let no_lag = row(&case, "3", "fe", "triceps_load_lb", "8", false);
        assert_eq!(no_lag.avg_lag_s, None);
        // The CSV round-trips at the printed precision.
        let back = parse_csv(&csv(std::slice::from_ref(&r))).unwrap();
        assert_eq!(back[0].avg_error, Some(0.2));
        assert_eq!(back[0].value, "8");
    }

    #[test]
    fn markdown_puts_the_published_figure_beside_the_model_by_condition_value() {
        let published = parse_csv(&format!(
            "{HEADER}\n3,fe,triceps_load_lb,8,0.07,1.07,0.76,4.53,0.50\n"
        ))
        .unwrap();
        let rows = vec![Row {
            table: "3".into(),
            variable: "fe".into(),
            condition: "triceps_load_lb".into(),
            value: "8.0".into(),
            avg_error: Some(0.1),
            error_sd: Some(1.2),
            avg_precision: None,
            max_error: Some(3.0),
            avg_lag_s: Some(0.4),
            decimals: None,
        }];
        let md = markdown(&rows, &published, "000 Appendix B", &[]);
        // Each published cell carries its verdict: 0.10 is within a factor of 2 of 0.07 (near;
        // the thesis gives no SD), a missing figure is off, and the table is summed up.
        assert!(md.contains("| Avg Error | 0.10 (0.07) ~ |"), "{md}");
        assert!(md.contains("| Avg Precision | — (0.76) ✗ |"), "{md}");
        assert!(md.contains("| Avg Lag (s) | 0.40 (0.50) ~ |"), "{md}");
        assert!(md.contains("**Table 3: 0 within, 4 near, 1 off**"), "{md}");
    }

    #[test]
    fn a_model_figure_that_prints_as_the_published_one_is_within() {
        // The table is printed to two decimals (1.07), trailing zeros dropped as the thesis
        // does: `0` is 0.00, any mean error under 0.005 in size. The model's -0.004 is that
        // figure (✓), its 0.006 prints as 0.01 (✗: 0.00 has no factor of 2); 4.5 is 4.50, so
        // 4.504 is it and 4.46 is near.
        let published =
            parse_csv(&format!("{HEADER}\n3,fe,triceps_load_lb,8,0,1.07,0,4.5,\n")).unwrap();
        assert_eq!(published[0].decimals, Some(2));
        let model = |avg_error, error_sd, avg_precision, max_error| Row {
            table: "3".into(),
            variable: "fe".into(),
            condition: "triceps_load_lb".into(),
            value: "8".into(),
            avg_error: Some(avg_error),
            error_sd: Some(error_sd),
            avg_precision: Some(avg_precision),
            max_error: Some(max_error),
            avg_lag_s: None,
            decimals: None,
        };
        let md = markdown(
            &[model(-0.004, 1.074, 0.006, 4.504)],
            &published,
            "000",
            &[],
        );
        assert!(md.contains("| Avg Error | -0.00 (0.00) ✓ |"), "{md}");
        assert!(md.contains("| Error SD | 1.07 (1.07) ✓ |"), "{md}");
        assert!(md.contains("| Avg Precision | 0.01 (0.00) ✗ |"), "{md}");
        assert!(md.contains("| Max Error | 4.50 (4.50) ✓ |"), "{md}");
        assert!(md.contains("**Table 3: 3 within, 0 near, 1 off**"), "{md}");
        let md = markdown(&[model(-0.03, 1.08, 0.0, 4.46)], &published, "000", &[]);
        assert!(md.contains("| Avg Error | -0.03 (0.00) ✗ |"), "{md}");
        assert!(md.contains("| Error SD | 1.08 (1.07) ~ |"), "{md}");
        assert!(md.contains("| Max Error | 4.46 (4.50) ~ |"), "{md}");
        assert!(md.contains("**Table 3: 1 within, 2 near, 1 off**"), "{md}");
    }

    #[test]
    fn a_malformed_published_table_names_the_line_and_column() {
        let e = parse_csv(&format!("{HEADER}\n3,fe,t,8,x,1,1,1,\n")).unwrap_err();
        assert!(e.contains("line 2") && e.contains("avg_error"), "{e}");
        assert!(parse_csv("a,b\n")
            .unwrap_err()
            .contains("expected the header"));
    }

    #[test]
    fn headers_read_in_words() {
        assert_eq!(words("fe_displacement_deg"), "F/E displacement (deg)");
        assert_eq!(words("pt_load_lb"), "pronator teres load (lb)");
        assert_eq!(
            words("min_biceps_pt_load_lb"),
            "biceps and pronator teres minimum load (lb)"
        );
        assert_eq!(words("triceps_load_lb"), "triceps load (lb)");
        assert_eq!(words("concurrent"), "concurrent motion");
    }
}
