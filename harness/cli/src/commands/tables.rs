//! `hilbench tables`: regenerate published result tables (000 Appendix B) from the scenarios
//! that declare a `[table]`, and write them as Markdown and CSV beside the published figures;
//! and score the scenarios with a `[compare]` file (003 Tables 8, 10, 11) cell by cell.

use super::scorecard;
use super::suite::{collect, run_all};
use crate::cli::TablesArgs;
use crate::signals::Stop;
use crate::Outcome;
use anyhow::Context;
use hilbench_cli::compose::{compose, Composed};
use hilbench_core::result::metric;
use hilbench_core::scenario::Scenario;
use hilbench_reports::thesis_table::{self, Row};
use std::io::{IsTerminal, Write};
use std::path::PathBuf;

/// A condition value as a table prints it: `8`, `1.25`, `-90`.
fn value_text(x: f64) -> String {
    if x.fract() == 0.0 && x.abs() < 1e15 {
        format!("{}", x as i64)
    } else {
        format!("{x}")
    }
}

/// Runs every scenario with a `[table]` under the given paths and writes the tables.
pub fn run(args: TablesArgs) -> anyhow::Result<Outcome> {
    let mut files: Vec<PathBuf> = Vec::new();
    for p in &args.paths {
        collect(p, &mut files, true).with_context(|| format!("{}: cannot read", p.display()))?;
    }
    let mut composed: Vec<Composed> = Vec::new();
    for f in &files {
        let mut sc = Scenario::load(f)?;
        let has_table = sc
            .sections
            .contains_key(hilbench_cli::table_section::SECTION);
        if !has_table && sc.compare.is_none() {
            continue;
        }
        if let Some(t) = args.trials {
            sc.trials = t;
        }
        composed.push(compose(sc)?);
    }
    if composed.is_empty() {
        anyhow::bail!(
            "no scenario with a [table] or a [compare] under {}",
            args.paths
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let stop = Stop::install();
    let show = !args.quiet && std::io::stderr().is_terminal();
    let total: usize = composed.iter().map(Composed::total_trials).sum();
    let n = composed.len();
    let t_start = std::time::Instant::now();
    let mut redraw = |trials: usize, finished: usize| {
        if show {
            let eta = crate::progress::eta(t_start.elapsed(), trials, total);
            eprint!("\r\x1b[Ktables: {finished}/{n} scenarios, {trials}/{total} trials{eta}");
            let _ = std::io::stderr().flush();
        }
    };
    let mut done = |_: usize, _: &anyhow::Result<_>, _: std::time::Duration| {};
    let t0 = std::time::Instant::now();
    let results = run_all(
        &composed,
        args.jobs.map_or_else(crate::every_core, |j| j as usize),
        false,
        stop.flag(),
        &mut redraw,
        &mut done,
    );
    if show {
        eprint!("\r\x1b[K");
    }
    if stop.requested() {
        // A table of some trials would misstate the published one: none is written.
        eprintln!("interrupted: no table written");
        return Ok(Outcome::Interrupted {
            signal: stop.signal(),
        });
    }
    let mut rows: Vec<Row> = Vec::new();
    let mut published: Vec<Row> = Vec::new();
    let mut seen_published: Vec<String> = Vec::new();
    let mut titles: Vec<(String, String)> = Vec::new();
    let mut source = String::new();
    let mut sections: Vec<scorecard::Section> = Vec::new();
    for (c, (r, _, _)) in composed.iter().zip(results) {
        let result = r?;
        let Some(spec) = &c.table else {
            if let Some(cmp) = &c.scenario.compare {
                sections.push(scorecard::section(&c.scenario, cmp, &result)?);
            }
            continue;
        };
        source.clone_from(&spec.source);
        if !titles.iter().any(|(id, _)| *id == spec.id) {
            titles.push((spec.id.clone(), spec.title.clone()));
        }
        for (id, title) in &spec.titles {
            if !titles.iter().any(|(i, _)| i == id) {
                titles.push((id.clone(), title.clone()));
            }
        }
        if let Some((path, text)) = &spec.published {
            if !seen_published.contains(path) {
                seen_published.push(path.clone());
                published.extend(
                    thesis_table::parse_csv(text)
                        .map_err(|e| anyhow::anyhow!("{path} (table.published): {e}"))?,
                );
            }
        }
        for case in &result.cases {
            let value = match &spec.value {
                Some(v) => v.clone(),
                None => metric(&case.params, &spec.param)
                    .map(value_text)
                    .ok_or_else(|| {
                        anyhow::anyhow!(
                            "{}: [table] has no `value`, and case `{}` has no parameter `{}`",
                            c.scenario.file,
                            case.label,
                            spec.param
                        )
                    })?,
            };
            for ch in &c.scenario.grading.channels {
                rows.push(thesis_table::row(
                    case,
                    ch.table.as_deref().unwrap_or(&spec.id),
                    &ch.name,
                    &spec.condition,
                    &value,
                    ch.remove_lag,
                ));
            }
        }
    }
    // Tables in numeric order where they are numbers; within a table, variables in the order
    // they first appear and each variable's columns by condition value (numbers ascending, as
    // the thesis prints them; text in scenario order).
    let key = |id: &str| id.parse::<f64>().unwrap_or(f64::INFINITY);
    let first_seen = |r: &Row| {
        rows.iter()
            .position(|x| x.table == r.table && x.variable == r.variable)
            .unwrap_or(0)
    };
    let mut order: Vec<usize> = (0..rows.len()).collect();
    order.sort_by(|&a, &b| {
        let (ra, rb) = (&rows[a], &rows[b]);
        key(&ra.table)
            .total_cmp(&key(&rb.table))
            .then(first_seen(ra).cmp(&first_seen(rb)))
            .then(key(&ra.value).total_cmp(&key(&rb.value)))
    });
    let rows: Vec<Row> = order.into_iter().map(|i| rows[i].clone()).collect();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut md = String::new();
    let mut written: Vec<String> = Vec::new();
    if !rows.is_empty() {
        let mut appendix = format!(
            "# {source}, regenerated by hilbench {}\n\n{}",
            env!("CARGO_PKG_VERSION"),
            thesis_table::markdown(&rows, &published, &source, &titles)
        );
        // Each table's role in the calibration its scenarios run on (a table is one or more
        // scenarios; a table whose scenarios differ says so).
        let mut roles: Vec<(String, Vec<String>)> = Vec::new();
        let mut fit_files: Vec<String> = Vec::new();
        for c in composed.iter() {
            let Some(spec) = &c.table else { continue };
            // The scenario's tables: its own, and any a channel names (Tables 1 and 2 are one
            // scenario's two channels), each with its channels.
            let mut tables: Vec<(String, Vec<&str>)> = Vec::new();
            for ch in &c.scenario.grading.channels {
                let id = ch.table.clone().unwrap_or_else(|| spec.id.clone());
                match tables.iter_mut().find(|(t, _)| *t == id) {
                    Some((_, chs)) => chs.push(&ch.name),
                    None => tables.push((id, vec![&ch.name])),
                }
            }
            for (id, channels) in tables {
                let role = match super::scorecard::scenario_role(&c.scenario, &channels)? {
                    None => "no calibration".to_string(),
                    Some((r, fit)) => {
                        if !fit_files.contains(&fit) {
                            fit_files.push(fit);
                        }
                        r
                    }
                };
                match roles.iter_mut().find(|(t, _)| *t == id) {
                    Some((_, rs)) if !rs.contains(&role) => rs.push(role),
                    Some(_) => {}
                    None => roles.push((id, vec![role])),
                }
            }
        }
        roles.sort_by(|a, b| key(&a.0).total_cmp(&key(&b.0)));
        let listed: Vec<String> = roles
            .iter()
            .map(|(t, rs)| format!("Table {t} {}", rs.join(" / ")))
            .collect();
        appendix.push_str(&format!("\nRole: {}.", listed.join("; ")));
        if fit_files.is_empty() {
            appendix.push_str(" No cell was fitted.\n");
        } else {
            appendix.push_str(&format!(
                " Calibration by `hilbench fit {}`.\n",
                fit_files.join("`, `hilbench fit ")
            ));
        }
        let slug: String = source
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() {
                    c.to_ascii_lowercase()
                } else {
                    '_'
                }
            })
            .collect();
        let md_path = args.out.join(format!("{slug}.md"));
        let csv_path = args.out.join(format!("{slug}.csv"));
        std::fs::write(&md_path, &appendix)
            .with_context(|| format!("cannot write {}", md_path.display()))?;
        std::fs::write(&csv_path, thesis_table::csv(&rows))
            .with_context(|| format!("cannot write {}", csv_path.display()))?;
        written.extend([
            md_path.display().to_string(),
            csv_path.display().to_string(),
        ]);
        if args.latex {
            written.push(write_latex(&args.out, &slug, &appendix)?);
        }
        md.push_str(&appendix);
    }
    if !sections.is_empty() {
        let scored = format!(
            "# Published tables scored, by hilbench {}\n\n{}",
            env!("CARGO_PKG_VERSION"),
            scorecard::markdown(&sections)
        );
        let md_path = args.out.join("scorecard.md");
        let csv_path = args.out.join("scorecard.csv");
        std::fs::write(&md_path, &scored)
            .with_context(|| format!("cannot write {}", md_path.display()))?;
        std::fs::write(&csv_path, scorecard::csv(&sections))
            .with_context(|| format!("cannot write {}", csv_path.display()))?;
        written.extend([
            md_path.display().to_string(),
            csv_path.display().to_string(),
        ]);
        if args.latex {
            written.push(write_latex(&args.out, "scorecard", &scored)?);
        }
        if !md.is_empty() {
            md.push('\n');
        }
        md.push_str(&scored);
    }
    out!("{md}");
    if !args.quiet {
        eprintln!(
            "{n} scenarios, {total} trials in {:.1} s; wrote {}",
            t0.elapsed().as_secs_f64(),
            written.join(", ")
        );
    }
    Ok(Outcome::Pass)
}

/// Writes `DIR/NAME.tex`, the Markdown page's tables as LaTeX; returns its path for the list
/// of files written.
fn write_latex(dir: &std::path::Path, name: &str, markdown: &str) -> anyhow::Result<String> {
    let path = dir.join(format!("{name}.tex"));
    std::fs::write(&path, hilbench_reports::latex::from_markdown(markdown))
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(path.display().to_string())
}
