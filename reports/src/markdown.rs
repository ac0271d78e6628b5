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
        let _ = writeln!(s, "| | |{}", " |".repeat(ncol));
        let _ = writeln!(s, "|---|---|{}", "---:|".repeat(ncol));
        for (label, unit, cells) in rows {
            let _ = writeln!(s, "| {label} | {unit} | {} |", cells.join(" | "));
        }
    }
    if is_sweep(run) {
        let _ = writeln!(s, "\n```\n{}```", crate::text::sweep_table(run));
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
