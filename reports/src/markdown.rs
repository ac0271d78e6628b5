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
