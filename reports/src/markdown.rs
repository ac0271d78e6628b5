//! Markdown tables (GitHub-flavoured), for papers' drafts, CI job summaries and PR comments.

use crate::table::{is_sweep, rows};
use crate::text::{heading, verdict, BLOCK};
use hilbench_core::result::RunResult;
use std::fmt::Write;

/// The whole report as Markdown.
pub fn render(run: &RunResult) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "### {}\n", run.scenario);
    for line in heading(run).lines() {
        let _ = writeln!(s, "{line}  ");
    }
    for block in run.cases.chunks(BLOCK) {
        let rows = rows(run, block);
        let _ = writeln!(s);
        let ncol = block.len();
        // The header names the columns: the cases (GitHub renders a table with an empty
        // header row as a blank band).
        let heads: Vec<String> = block.iter().map(|c| cell(&c.label)).collect();
        let _ = writeln!(s, "| metric | unit | {} |", heads.join(" | "));
        let _ = writeln!(s, "|---|---|{}", "---:|".repeat(ncol));
        for (label, unit, cells) in rows {
            let cells: Vec<String> = cells.iter().map(|c| cell(c)).collect();
            let _ = writeln!(
                s,
                "| {} | {} | {} |",
                cell(&label),
                cell(&unit),
                cells.join(" | ")
            );
        }
    }
    if is_sweep(run) {
        let _ = writeln!(s, "\n```\n{}```", crate::text::sweep_table(run));
    }
    if let Some(line) = crate::text::bus_events_line(run) {
        let _ = writeln!(s, "\n{}", line.replace('|', "\\|"));
    }
    let _ = writeln!(s, "\n```\n{}```", verdict(run));
    s
}

/// Escapes a table cell.
fn cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// A suite as Markdown, for a CI job summary or a PR comment: one row per scenario (cases
/// passed, the worst failing check), then, when a baseline was compared (its name and the
/// changes), what moved.
pub fn render_suite(
    suite: &crate::baseline::SuiteResult,
    baseline: Option<(&str, &[crate::baseline::Change])>,
    verdict: &crate::baseline::SuiteVerdict,
) -> String {
    let mut s = String::from("### hilbench suite");
    if let Some((k, n)) = suite.shard {
        let _ = write!(s, " (shard {k}/{n})");
    }
    let _ = writeln!(s, "\n");
    let _ = writeln!(s, "**Verdict: {}**\n", verdict.headline());
    let _ = writeln!(s, "| scenario | cases passed | worst failing check |");
    let _ = writeln!(s, "|---|---:|---|");
    for run in &suite.runs {
        let passed = run.cases.iter().filter(|c| c.passed).count();
        let worst = crate::text::worst_failure(run).unwrap_or_else(|| "—".into());
        let _ = writeln!(
            s,
            "| {} | {passed}/{} | {} |",
            cell(&run.scenario),
            run.cases.len(),
            cell(&worst)
        );
    }
    let failed = suite.runs.iter().filter(|r| !r.passed).count();
    let _ = writeln!(
        s,
        "\n{failed} of {} scenario(s) fail their thresholds.",
        suite.runs.len()
    );
    let Some((name, changes)) = baseline else {
        return s;
    };
    let _ = writeln!(s, "\n#### Against the baseline `{name}`\n");
    if changes.is_empty() {
        let _ = writeln!(s, "No changes.");
        return s;
    }
    let regressions = changes.iter().filter(|c| c.kind.is_regression()).count();
    let _ = writeln!(
        s,
        "**{regressions} regression(s)**, {} other change(s).\n",
        changes.len() - regressions
    );
    let _ = writeln!(
        s,
        "| scenario | case | metric | baseline | now | change | tolerance | |"
    );
    let _ = writeln!(s, "|---|---|---|---:|---:|---:|---:|---|");
    for c in changes {
        let (b, n, delta) = c.values();
        let tolerance = if delta.is_empty() {
            String::new()
        } else {
            c.tolerance()
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {b} | {n} | {delta} | {tolerance} | {} |",
            cell(&c.scenario),
            cell(&c.case),
            c.metric.as_deref().map_or("(whole case)".into(), cell),
            c.kind.word()
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baseline::tests::{case, run};
    use pulldown_cmark::{Event, Options, Parser, Tag, TagEnd};

    /// The rows of every table in `md`, each a list of its cells' text, as GitHub's Markdown
    /// (a CommonMark parser with the tables extension) reads them.
    fn tables(md: &str) -> Vec<Vec<Vec<String>>> {
        let mut out: Vec<Vec<Vec<String>>> = Vec::new();
        let (mut row, mut text) = (Vec::new(), String::new());
        for e in Parser::new_ext(md, Options::ENABLE_TABLES) {
            match e {
                Event::Start(Tag::Table(_)) => out.push(Vec::new()),
                Event::Start(Tag::TableCell) => text.clear(),
                Event::Text(t) | Event::Code(t) => text.push_str(&t),
                Event::End(TagEnd::TableCell) => row.push(std::mem::take(&mut text)),
                Event::End(TagEnd::TableHead) | Event::End(TagEnd::TableRow) => {
                    if let Some(t) = out.last_mut() {
                        t.push(std::mem::take(&mut row));
                    }
                }
                _ => {}
            }
        }
        out
    }

    #[test]
    fn the_run_table_parses_back_with_a_named_header_and_whole_cells() {
        let cases = vec![
            case(
                "Kp=1 Ki=0",
                &[
                    ("rise_time_s", Some(0.2)),
                    ("knee_deg.max_abs_error", Some(1.5)),
                ],
                true,
            ),
            case(
                "Kp=2 Ki=0",
                &[
                    ("rise_time_s", Some(0.1)),
                    ("knee_deg.max_abs_error", Some(2.5)),
                ],
                false,
            ),
        ];
        let md = render(&run("servo-step", cases));
        let t = tables(&md);
        assert_eq!(t.len(), 1, "{md}");
        let t = &t[0];
        assert_eq!(t[0], ["metric", "unit", "Kp=1 Ki=0", "Kp=2 Ki=0"], "{md}");
        // Every row has the header's shape: `max |error|` does not split a cell.
        assert!(t.iter().all(|r| r.len() == 4), "{t:?}");
        let row = t
            .iter()
            .find(|r| r[0].contains("max |error|"))
            .unwrap_or_else(|| panic!("a max |error| row: {t:?}"));
        assert_eq!(row[2..], ["1.500", "2.500"], "{row:?}");
    }
}
