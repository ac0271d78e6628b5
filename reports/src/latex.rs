//! LaTeX tables (booktabs), for papers: `run --latex`, `suite --latex` and `tables --latex`.
//!
//! Each report is its Markdown rendering ([`crate::markdown`], or `tables`' Appendix B and
//! scorecard pages) read back by a CommonMark parser with GitHub's tables extension and
//! written as LaTeX, so the two formats cannot disagree on a cell: headings become
//! `\paragraph`s, paragraphs stay paragraphs, a table becomes a `tabular` with `\toprule`,
//! `\midrule` and `\bottomrule`, and a fenced block (the verdict) fixed-width lines. The output is a
//! fragment for `\input`, not a whole document; it needs `\usepackage{booktabs}` and nothing
//! else (degrees, ± and the minus sign are written with LaTeX's own commands).

use pulldown_cmark::{Alignment, Event, HeadingLevel, Options, Parser, Tag, TagEnd};
use std::fmt::Write;

/// The first lines of every LaTeX report: what it needs.
const PREAMBLE: &str = "% Written by hilbench. Needs \\usepackage{booktabs}.\n";

/// A Markdown document (headings, paragraphs, GitHub tables, fenced blocks) as LaTeX.
pub fn from_markdown(md: &str) -> String {
    let mut out = String::from(PREAMBLE);
    let mut text = String::new();
    let mut table: Option<Table> = None;
    let mut in_code = false;
    for event in Parser::new_ext(md, Options::ENABLE_TABLES) {
        match event {
            Event::Start(Tag::Heading { .. }) | Event::Start(Tag::Paragraph) => text.clear(),
            Event::End(TagEnd::Heading(level)) => {
                let command = if level <= HeadingLevel::H3 {
                    "paragraph"
                } else {
                    "subparagraph"
                };
                let _ = writeln!(out, "\n\\{command}{{{}}}", text.trim());
                text.clear();
            }
            Event::End(TagEnd::Paragraph) => {
                let _ = writeln!(out, "\n{}", text.trim());
                text.clear();
            }
            Event::Start(Tag::Table(align)) => table = Some(Table::new(align)),
            Event::Start(Tag::TableCell) => text.clear(),
            Event::End(TagEnd::TableCell) => {
                if let Some(t) = table.as_mut() {
                    t.row.push(std::mem::take(&mut text).trim().to_string());
                }
            }
            Event::End(TagEnd::TableHead) => {
                if let Some(t) = table.as_mut() {
                    t.head = std::mem::take(&mut t.row);
                }
            }
            Event::End(TagEnd::TableRow) => {
                if let Some(t) = table.as_mut() {
                    let row = std::mem::take(&mut t.row);
                    t.rows.push(row);
                }
            }
            Event::End(TagEnd::Table) => {
                if let Some(t) = table.take() {
                    t.write(&mut out);
                }
            }
            Event::Start(Tag::CodeBlock(_)) => {
                in_code = true;
                text.clear();
            }
            Event::End(TagEnd::CodeBlock) => {
                in_code = false;
                let lines: Vec<String> = text.lines().map(monospace_line).collect();
                let _ = writeln!(
                    out,
                    "\n\\begin{{flushleft}}\\ttfamily\\small\n{}\n\\end{{flushleft}}",
                    lines.join(" \\\\\n")
                );
                text.clear();
            }
            Event::Text(t) if in_code => text.push_str(&t),
            Event::Text(t) => text.push_str(&escape(&t)),
            Event::Code(t) => {
                let _ = write!(text, "\\texttt{{{}}}", escape(&t));
            }
            Event::Start(Tag::Strong) => text.push_str("\\textbf{"),
            Event::End(TagEnd::Strong) => text.push('}'),
            Event::Start(Tag::Emphasis) => text.push_str("\\emph{"),
            Event::End(TagEnd::Emphasis) => text.push('}'),
            Event::SoftBreak => text.push(if in_code { '\n' } else { ' ' }),
            Event::HardBreak => text.push_str(" \\\\\n"),
            _ => {}
        }
    }
    out
}

/// A line of a fixed-width block (the verdict): escaped like any text (so its ±, ≤ and ° print
/// in any font, which `verbatim` would not do), its indentation kept as unbreakable spaces.
fn monospace_line(line: &str) -> String {
    let body = line.trim_start_matches(' ');
    let indent = line.len() - body.len();
    format!("{}{}", "~".repeat(indent), escape(body))
}

/// One table being read.
struct Table {
    align: Vec<Alignment>,
    head: Vec<String>,
    rows: Vec<Vec<String>>,
    row: Vec<String>,
}

impl Table {
    fn new(align: Vec<Alignment>) -> Self {
        Table {
            align,
            head: Vec::new(),
            rows: Vec::new(),
            row: Vec::new(),
        }
    }

    /// The table as a booktabs `tabular`; short rows are padded to the header's width.
    fn write(self, out: &mut String) {
        let spec: String = self
            .align
            .iter()
            .map(|a| match a {
                Alignment::Right => 'r',
                Alignment::Center => 'c',
                Alignment::Left | Alignment::None => 'l',
            })
            .collect();
        let width = self.align.len();
        let line = |cells: &[String]| {
            let mut cells = cells.to_vec();
            cells.resize(width, String::new());
            format!("{} \\\\\n", cells.join(" & "))
        };
        let _ = write!(
            out,
            "\n\\begin{{tabular}}{{{spec}}}\n\\toprule\n{}\\midrule\n",
            line(&self.head)
        );
        for row in &self.rows {
            out.push_str(&line(row));
        }
        let _ = writeln!(out, "\\bottomrule\n\\end{{tabular}}");
    }
}

/// Text made safe for LaTeX: its ten special characters escaped, and the report's Unicode
/// (±, −, °, µ, —, –, ≤, ≥, ×, →, ↔, ≈, ·, …, ✓, ✗) as LaTeX commands that need no package.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '\\' => out.push_str("\\textbackslash{}"),
            '&' | '%' | '$' | '#' | '_' | '{' | '}' => {
                out.push('\\');
                out.push(c);
            }
            '~' => out.push_str("\\textasciitilde{}"),
            '^' => out.push_str("\\textasciicircum{}"),
            '|' => out.push_str("\\textbar{}"),
            '<' => out.push_str("\\textless{}"),
            '>' => out.push_str("\\textgreater{}"),
            '±' => out.push_str("\\ensuremath{\\pm}"),
            '−' => out.push_str("\\ensuremath{-}"),
            '°' => out.push_str("\\ensuremath{^\\circ}"),
            'µ' | 'μ' => out.push_str("\\ensuremath{\\mu}"),
            '—' => out.push_str("---"),
            '–' => out.push_str("--"),
            '≤' => out.push_str("\\ensuremath{\\le}"),
            '≥' => out.push_str("\\ensuremath{\\ge}"),
            '×' => out.push_str("\\ensuremath{\\times}"),
            '→' => out.push_str("\\ensuremath{\\to}"),
            '↔' => out.push_str("\\ensuremath{\\leftrightarrow}"),
            '≈' => out.push_str("\\ensuremath{\\approx}"),
            '·' => out.push_str("\\ensuremath{\\cdot}"),
            '…' => out.push_str("\\ldots{}"),
            // The scorecard's marks, in base LaTeX's symbols.
            '✓' => out.push_str("\\ensuremath{\\surd}"),
            '✗' => out.push_str("\\ensuremath{\\times}"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_special_character_is_escaped_and_unicode_becomes_commands() {
        assert_eq!(
            escape(r"a_b 5% #1 $x {y} ~ ^ \ & |e| <3 >2"),
            r"a\_b 5\% \#1 \$x \{y\} \textasciitilde{} \textasciicircum{} \textbackslash{} \& \textbar{}e\textbar{} \textless{}3 \textgreater{}2"
        );
        assert_eq!(
            escape("0.25±0.01 −3° µs — ≤"),
            r"0.25\ensuremath{\pm}0.01 \ensuremath{-}3\ensuremath{^\circ} \ensuremath{\mu}s --- \ensuremath{\le}"
        );
        assert_eq!(
            escape("✓ ✗ …"),
            r"\ensuremath{\surd} \ensuremath{\times} \ldots{}"
        );
    }

    #[test]
    fn a_markdown_table_becomes_a_booktabs_tabular_of_the_same_shape() {
        let md = "### servo_step\n\nseed 7  \n\n| metric | unit | Kp=1 |\n|---|---|---:|\n| max \\|error\\| | (°) | 0.25±0.01 |\n| Stability | | stable |\n\n```\nFAIL: 1 of 1\n```\n";
        let tex = from_markdown(md);
        assert!(tex.starts_with(PREAMBLE), "{tex}");
        assert!(tex.contains("\\paragraph{servo\\_step}"), "{tex}");
        let tabular = "\\begin{tabular}{llr}\n\\toprule\nmetric & unit & Kp=1 \\\\\n\\midrule\nmax \\textbar{}error\\textbar{} & (\\ensuremath{^\\circ}) & 0.25\\ensuremath{\\pm}0.01 \\\\\nStability &  & stable \\\\\n\\bottomrule\n\\end{tabular}\n";
        assert!(tex.contains(tabular), "{tex}");
        // The verdict keeps its lines and indentation, escaped.
        let md = "```\nFAIL: 1 of 2\n  a: x <= 1 violated\n```\n";
        assert!(
            from_markdown(md).contains(
                "\\begin{flushleft}\\ttfamily\\small\nFAIL: 1 of 2 \\\\\n~~a: x \\textless{}= 1 violated\n\\end{flushleft}"
            ),
            "{}",
            from_markdown(md)
        );
    }
}
