//! One self-contained HTML page per run: the report's tables and SVG plots of the time series,
//! so a person can look rather than read.
//!
//! The page has no external resources and no script: CSS and SVG are inline, so it can be
//! mailed, attached to a CI job or opened from a USB stick. The tables are built from
//! [`crate::table::rows`], so every number matches the terminal and Markdown reports. For each
//! case the caller passes the traces of one trial (the engine's traces as plain slices, since
//! this crate depends on core only); the page plots
//!
//! - (a) reference, measured and ground truth against time,
//! - (b) the errors (measured − reference, truth − reference),
//! - (c) each extra series (e.g. the command and the motor drive) in its own panel,
//!
//! and lists under them the bus figures and the trial's events with their times.
//!
//! Long series are reduced to at most [`MAX_POINTS`] points by [`downsample`], which keeps each
//! bucket's minimum and maximum, so a one-sample spike stays visible.
//!
//! ```
//! use hilbench_reports::html::escape;
//! assert_eq!(escape("Kp<2 & \"x\""), "Kp&lt;2 &amp; &quot;x&quot;");
//! ```

use crate::table::{is_sweep, rows};
use crate::text::{sweep_table, verdict, BLOCK};
use hilbench_core::phrase;
use hilbench_core::plot::RigPlots;
use hilbench_core::result::{BusSummary, CaseResult, RunResult, TrialResult};
use hilbench_core::scenario::GradedSignal;
use plotters::prelude::RGBColor;
use std::fmt::Write;

/// Most points drawn per series.
pub const MAX_POINTS: usize = 2000;

/// Events listed per case; the JSON result has them all.
const MAX_EVENTS: usize = 100;

/// A named time series sampled at a [`TrialPlot`]'s `t_s`.
#[derive(Clone, Copy, Debug)]
pub struct Series<'a> {
    /// Its name: the trace column's (`reference`, a probe such as `knee_deg`, a harness
    /// signal, a `report_*` signal, `bus_load_pct`), as the rig's [`RigPlots`] names it.
    pub name: &'a str,
    /// One value per sample time.
    pub values: &'a [f64],
}

/// The time series of one trial of one case, as plain slices.
#[derive(Clone, Debug)]
pub struct TrialPlot<'a> {
    /// The case's label, as in [`CaseResult::label`].
    pub case: &'a str,
    /// The trial index.
    pub trial: u32,
    /// Sample times, s.
    pub t_s: &'a [f64],
    /// The trace's columns by name; the rig's plots pick theirs from these.
    pub columns: Vec<Series<'a>>,
}

impl<'a> TrialPlot<'a> {
    /// The column named `name`, if the trial recorded it.
    pub fn column(&self, name: &str) -> Option<&'a [f64]> {
        self.columns
            .iter()
            .find(|c| c.name == name)
            .map(|c| c.values)
    }
}

/// `s` with `&`, `<`, `>`, `"` and `'` replaced by entities, safe in text and attribute values
/// of HTML and XML alike (JUnit's writer uses it too). The control characters XML 1.0 forbids
/// even as entities (all below U+0020 but tab, newline and carriage return), which HTML does
/// not allow in text either, become `?`.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c if (c as u32) < 0x20 && !matches!(c, '\t' | '\n' | '\r') => out.push('?'),
            c => out.push(c),
        }
    }
    out
}

/// `(t, v)` pairs of the finite samples, reduced to at most `max_points` (at least 4): the first
/// and last samples, and for each of `(max_points − 2) / 2` equal buckets of samples its minimum
/// and maximum in time order. One bucket spans about one pixel of a plot, so the line still
/// reaches every extreme: a one-sample spike survives.
pub fn downsample(t: &[f64], v: &[f64], max_points: usize) -> Vec<(f64, f64)> {
    let n = t.len().min(v.len());
    let finite = |i: usize| t[i].is_finite() && v[i].is_finite();
    let max_points = max_points.max(4);
    if n <= max_points {
        return (0..n)
            .filter(|&i| finite(i))
            .map(|i| (t[i], v[i]))
            .collect();
    }
    let buckets = (max_points - 2) / 2;
    let mut out = Vec::with_capacity(max_points);
    let push = |i: usize, out: &mut Vec<(f64, f64)>| {
        if out.last() != Some(&(t[i], v[i])) {
            out.push((t[i], v[i]));
        }
    };
    if let Some(first) = (0..n).find(|&i| finite(i)) {
        push(first, &mut out);
    }
    for b in 0..buckets {
        let (lo, hi) = (b * n / buckets, (b + 1) * n / buckets);
        let mut min: Option<usize> = None;
        let mut max: Option<usize> = None;
        for i in (lo..hi).filter(|&i| finite(i)) {
            if min.is_none_or(|m| v[i] < v[m]) {
                min = Some(i);
            }
            if max.is_none_or(|m| v[i] > v[m]) {
                max = Some(i);
            }
        }
        if let (Some(a), Some(b)) = (min, max) {
            push(a.min(b), &mut out);
            push(a.max(b), &mut out);
        }
    }
    if let Some(last) = (0..n).rev().find(|&i| finite(i)) {
        push(last, &mut out);
    }
    out
}

/// The whole page.
pub fn render(run: &RunResult, plots: &[TrialPlot], rig: &RigPlots) -> String {
    let (_, word) = badge(run);
    page(
        &format!("{} — {word} — hilbench", escape(&run.scenario)),
        &section(run, plots, rig),
        &format!(
            "Written by hilbench {}. The run is in virtual time: the same scenario and seed give \
             the same figures.",
            escape(&run.hilbench_version)
        ),
    )
}

/// One run's part of a suite's page: its header, tables and plots, without the document around
/// them.
pub fn section(run: &RunResult, plots: &[TrialPlot], rig: &RigPlots) -> String {
    let mut s = String::new();
    let (badge_class, badge) = badge(run);
    header(&mut s, run, badge_class, badge);
    tables(&mut s, run);
    crate::html_plots::plots_section(&mut s, run, plots, rig);
    s
}

/// A suite's page: its verdict (the suite's one verdict, as the exit code and every other
/// output state it), then a summary of every run, linked to its section (from [`section`], in
/// the same order as `runs`).
pub fn render_suite(
    runs: &[&RunResult],
    sections: &[String],
    verdict: &crate::baseline::SuiteVerdict,
) -> String {
    let mut s = String::new();
    let failed = runs.iter().filter(|r| !r.passed).count();
    let headline = verdict.headline();
    let (class, word) = if verdict.passed() {
        ("pass", headline.as_str())
    } else {
        ("fail", headline.as_str())
    };
    let _ = writeln!(
        s,
        "<header>\n<h1>Suite <span class=\"badge {class}\">{word}</span></h1>\n\
         <p>{} scenario(s), {failed} with a failing case.</p>\n</header>\n<ul>",
        runs.len()
    );
    for (i, run) in runs.iter().enumerate() {
        let (c, w) = badge(run);
        let _ = writeln!(
            s,
            "<li><a href=\"#run{i}\">{}</a> <span class=\"badge {c}\">{w}</span> ({})</li>",
            escape(&run.scenario),
            escape(&run.file)
        );
    }
    s.push_str("</ul>\n");
    for (i, body) in sections.iter().enumerate() {
        let _ = writeln!(s, "<section id=\"run{i}\">\n{body}</section>");
    }
    let version = runs.first().map_or("", |r| r.hilbench_version.as_str());
    page(
        &format!("suite — {word} — hilbench"),
        &s,
        &format!(
            "Written by hilbench {}. The runs are in virtual time: the same scenarios and seeds \
             give the same figures.",
            escape(version)
        ),
    )
}

/// The self-contained document around `body`: the style sheet, the title and the footer.
pub(crate) fn page(title: &str, body: &str, footer: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{title}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<main>"
    );
    s.push_str(body);
    let _ = writeln!(s, "<footer>{footer}</footer>\n</main>\n</body>\n</html>");
    s
}

/// The run's overall state: CSS class and word.
fn badge(run: &RunResult) -> (&'static str, &'static str) {
    if run.interrupted {
        ("warn", "INTERRUPTED")
    } else if run.passed {
        ("pass", "PASS")
    } else {
        ("fail", "FAIL")
    }
}

fn header(s: &mut String, run: &RunResult, class: &str, word: &str) {
    let _ = writeln!(
        s,
        "<header>\n<h1>{} <span class=\"badge {class}\">{word}</span></h1>",
        escape(&run.scenario)
    );
    let graded = match run.graded_signal {
        GradedSignal::Measured => "the rig's sensor (as the thesis measured)",
        GradedSignal::Truth => "ground truth",
    };
    let mut dut = run.dut.name.clone();
    if let Some(v) = &run.dut.version {
        dut.push_str(&format!(" {v}"));
    }
    dut.push_str(&format!(" [{}]", run.dut.transport));
    let mut facts: Vec<(&str, String)> = vec![
        ("Scenario file", run.file.clone()),
        ("Plant", run.plant.clone()),
        ("DUT", dut),
        ("Seed", run.seed.to_string()),
        ("Trials per case", run.trials.to_string()),
        ("Cases", run.cases.len().to_string()),
        ("Graded on", graded.to_string()),
    ];
    if crate::table::metric_rows(run)
        .iter()
        .any(|m| m == "settling_time_s")
    {
        facts.push(("Settling band", format!("{}% of the step", run.band_pct)));
    }
    s.push_str("<dl class=\"facts\">\n");
    for (k, v) in facts {
        // Paths and the DUT's name are long: they get two columns.
        let wide = if v.chars().count() > 24 {
            " class=\"wide\""
        } else {
            ""
        };
        let _ = writeln!(
            s,
            "<div{wide}><dt>{}</dt><dd>{}</dd></div>",
            escape(k),
            escape(&v)
        );
    }
    s.push_str("</dl>\n");
    let _ = writeln!(
        s,
        "<pre class=\"verdict {class}\">{}</pre>\n</header>",
        escape(verdict(run).trim_end())
    );
}

fn tables(s: &mut String, run: &RunResult) {
    s.push_str(
        "<section id=\"tables\">\n<h2>Results</h2>\n<p class=\"note\">Each cell is the mean ± \
         population SD over the case's trials, as the thesis prints them.",
    );
    if let Some(cmp) = &run.comparison {
        let _ = write!(
            s,
            " Rows in italics are the published figures the scenario compares against ({}).",
            escape(&cmp.label)
        );
    }
    s.push_str("</p>\n");
    for block in run.cases.chunks(BLOCK) {
        s.push_str(
            "<div class=\"scroll\"><table class=\"results\">\n<thead><tr><th></th><th></th>",
        );
        for c in block {
            let class = if c.passed { "pass" } else { "fail" };
            let _ = write!(s, "<th class=\"{class}\">{}</th>", escape(&c.label));
        }
        s.push_str("</tr></thead>\n<tbody>\n");
        for (label, unit, cells) in rows(run, block) {
            let cmp = label.starts_with("  ");
            let _ = write!(
                s,
                "<tr{}><th scope=\"row\">{}</th><td class=\"unit\">{}</td>",
                if cmp { " class=\"cmp\"" } else { "" },
                escape(label.trim_start()),
                escape(&unit)
            );
            for (cell, case) in cells.iter().zip(block) {
                let bad = label == "Trials passed" && !case.passed;
                let _ = write!(
                    s,
                    "<td{}>{}</td>",
                    if bad { " class=\"bad\"" } else { "" },
                    escape(cell)
                );
            }
            s.push_str("</tr>\n");
        }
        s.push_str("</tbody>\n</table></div>\n");
    }
    if is_sweep(run) {
        let _ = writeln!(
            s,
            "<h3>Frequency response (one trial per frequency)</h3>\n<pre class=\"grid\">{}</pre>",
            escape(&sweep_table(run))
        );
    }
    s.push_str("</section>\n");
}

/// Colours (Okabe–Ito, distinguishable with the common colour-vision deficiencies).
pub(crate) const REFERENCE: RGBColor = RGBColor(0xB0, 0xB0, 0xB0);
pub(crate) const MEASURED: RGBColor = RGBColor(0x00, 0x72, 0xB2);
pub(crate) const TRUTH: RGBColor = RGBColor(0xD5, 0x5E, 0x00);
pub(crate) const EXTRA: [RGBColor; 4] = [
    RGBColor(0x00, 0x9E, 0x73),
    RGBColor(0xCC, 0x79, 0xA7),
    RGBColor(0x56, 0xB4, 0xE9),
    RGBColor(0xE6, 0x9F, 0x00),
];

/// One line of a plot.
pub(crate) struct Line {
    /// The trace column it draws (the legend's `data-series`); the label when not a column.
    pub(crate) column: String,
    pub(crate) label: String,
    pub(crate) colour: RGBColor,
    pub(crate) width: u32,
    pub(crate) points: Vec<(f64, f64)>,
}

impl Line {
    pub(crate) fn new(label: &str, colour: RGBColor, width: u32, t: &[f64], v: &[f64]) -> Line {
        Line {
            column: label.into(),
            label: label.into(),
            colour,
            width,
            points: downsample(t, v, MAX_POINTS),
        }
    }

    /// The points drawn.
    pub(crate) fn points(&self) -> &[(f64, f64)] {
        &self.points
    }

    /// Redrawn in `colour` at `width`.
    pub(crate) fn set_colour(&mut self, colour: RGBColor, width: u32) {
        self.colour = colour;
        self.width = width;
    }
}

/// `passed · stable · ended …` for the plotted trial.
pub(crate) fn trial_summary(tr: &TrialResult) -> String {
    let mut parts = vec![
        format!(
            "Trial {}: {}",
            tr.trial,
            if tr.passed { "passed" } else { "failed" }
        ),
        format!("seed {}", tr.seed),
        phrase::stability(&tr.stability),
    ];
    parts.push(crate::text::end_phrase(&tr.end).unwrap_or_else(|| "ran its full length".into()));
    let failed: Vec<&str> = tr
        .checks
        .iter()
        .filter(|c| !c.passed)
        .map(|c| c.metric.as_str())
        .collect();
    if !failed.is_empty() {
        parts.push(format!("failed checks: {}", failed.join(", ")));
    }
    parts.join(" · ")
}

/// The bus figures in words: load, frames and every fault counter (named when not zero).
pub(crate) fn bus_summary(s: &mut String, c: &CaseResult, tr: &TrialResult) {
    /// A counter's name and how to read it.
    type Counter = (&'static str, fn(&BusSummary) -> u64);
    const COUNTERS: [Counter; 10] = [
        ("error frames (corrupt)", |b| b.error_frames),
        ("dropped", |b| b.dropped),
        ("duplicated", |b| b.duplicates),
        ("delayed", |b| b.delayed),
        ("bus-off", |b| b.bus_off),
        ("refused while bus-off", |b| b.refused_bus_off),
        ("queue overflows", |b| b.queue_overflows),
        ("unknown ids from the DUT", |b| b.unknown_frames),
        ("undecodable frames", |b| b.bad_frames),
        ("out-of-range commands", |b| b.out_of_range_commands),
    ];
    let faults = |count: &dyn Fn(fn(&BusSummary) -> u64) -> u64| -> String {
        let hit: Vec<String> = COUNTERS
            .iter()
            .filter_map(|(name, f)| {
                let n = count(*f);
                (n > 0).then(|| format!("{name} {n}"))
            })
            .collect();
        if hit.is_empty() {
            "<span class=\"ok\">all zero</span>".into()
        } else {
            format!(
                "<span class=\"hit\">{}</span>; the others zero",
                escape(&hit.join(", "))
            )
        }
    };
    let latency = |what: &str, l: &Option<hilbench_core::result::Latency>| match l {
        Some(l) => format!(
            "<br>{what}: p50 {:.2} ms, p95 {:.2} ms, p99 {:.2} ms, max {:.2} ms ({} commands)",
            l.p50_us / 1e3,
            l.p95_us / 1e3,
            l.p99_us / 1e3,
            l.max_us / 1e3,
            l.n
        ),
        None => String::new(),
    };
    let _ = writeln!(
        s,
        "<div class=\"box\"><h4>Bus</h4>\n<p><b>Trial {}:</b> load {:.2} %, {} frames, {} \
         controller wake-ups.<br>Fault counters: {}.{}{}</p>",
        tr.trial,
        tr.bus.load * 100.0,
        tr.bus.frames,
        tr.dut_wakeups,
        faults(&|f| f(&tr.bus)),
        latency("Command over the bus", &tr.bus.command_latency),
        latency("Command to motion", &tr.bus.command_to_motion),
    );
    let n = c.trials.len();
    if n > 1 {
        let load = c.trials.iter().map(|t| t.bus.load).sum::<f64>() / n as f64;
        let frames: u64 = c.trials.iter().map(|t| t.bus.frames).sum();
        let _ = writeln!(
            s,
            "<p><b>All {n} trials:</b> mean load {:.2} %, {frames} frames.<br>Fault counters \
             (summed): {}.</p>",
            load * 100.0,
            faults(&|f| c.trials.iter().map(|t| f(&t.bus)).sum())
        );
    }
    let _ = writeln!(
        s,
        "<p class=\"none\">Counted: {}.</p>\n</div>",
        COUNTERS.map(|c| c.0).join(", ")
    );
}

pub(crate) fn events(s: &mut String, tr: &TrialResult) {
    let _ = writeln!(
        s,
        "<div class=\"box\"><h4>Events of trial {} ({})</h4>",
        tr.trial,
        tr.events.len()
    );
    if tr.events.is_empty() {
        s.push_str(
            "<p class=\"none\">None: no watchdog, bus fault, lost heartbeat or end stop.</p>\n",
        );
    } else {
        s.push_str(
            "<table class=\"events\">\n<thead><tr><th>t (s)</th><th>kind</th><th>detail</th>\
             </tr></thead>\n<tbody>\n",
        );
        for e in tr.events.iter().take(MAX_EVENTS) {
            let _ = writeln!(
                s,
                "<tr><td>{:.4}</td><td>{}</td><td>{}</td></tr>",
                e.t_s,
                escape(&e.kind),
                escape(&e.detail)
            );
        }
        s.push_str("</tbody>\n</table>\n");
        if tr.events.len() > MAX_EVENTS {
            let _ = writeln!(
                s,
                "<p class=\"none\">… and {} more (all of them are in the JSON result).</p>",
                tr.events.len() - MAX_EVENTS
            );
        }
    }
    s.push_str("</div>\n");
}

/// A `<figure>`: caption, legend (HTML, so it never hides data) and the SVG plot.
pub(crate) fn figure(s: &mut String, title: &str, y_desc: &str, size: (u32, u32), lines: &[Line]) {
    figure_with(s, title, y_desc, size, lines, &Decor::default());
}

/// A horizontal limit line or a vertical mark on a plot: where, its label, its colour.
#[derive(Clone, Debug)]
pub(crate) struct Mark {
    pub at: f64,
    pub label: String,
    pub colour: RGBColor,
}

/// What a figure draws besides its lines.
#[derive(Clone, Debug, Default)]
pub(crate) struct Decor {
    /// `data-plot` of the figure (the rig's plot id), for tests and scripts.
    pub id: Option<String>,
    /// Horizontal limit lines (dashed, labelled at the right).
    pub levels: Vec<Mark>,
    /// Vertical marks at times (dashed, labelled at the top; an empty label draws the line
    /// alone).
    pub marks: Vec<Mark>,
    /// The time axis's range, when not the lines' own.
    pub x_range: Option<(f64, f64)>,
    /// The y axis's range, when not the lines' and levels' own; values beyond it are drawn at
    /// its edge.
    pub y_range: Option<(f64, f64)>,
    /// A sentence under the plot (what was marked, what lies beyond the axis).
    pub note: Option<String>,
}

/// [`figure`] with limit lines, marks, a time window and a note.
pub(crate) fn figure_with(
    s: &mut String,
    title: &str,
    y_desc: &str,
    size: (u32, u32),
    lines: &[Line],
    decor: &Decor,
) {
    match &decor.id {
        Some(id) => {
            let _ = writeln!(s, "<figure data-plot=\"{}\">", escape(id));
        }
        None => s.push_str("<figure>\n"),
    }
    let _ = write!(s, "<figcaption>{}", escape(title));
    if !lines.is_empty() {
        s.push_str("<span class=\"legend\">");
        for l in lines {
            let RGBColor(r, g, b) = l.colour;
            let _ = write!(
                s,
                "<span data-series=\"{}\"><i style=\"background:#{r:02x}{g:02x}{b:02x};height:{}px\"></i>{}</span>",
                escape(&l.column),
                l.width.max(2) + 1,
                escape(&l.label)
            );
        }
        s.push_str("</span>");
    }
    s.push_str("</figcaption>\n");
    match crate::svg::svg(y_desc, size, lines, decor) {
        Ok(svg) => s.push_str(&svg),
        Err(e) => {
            let _ = write!(s, "<p class=\"none\">The plot failed: {}</p>", escape(&e));
        }
    }
    if let Some(note) = &decor.note {
        let _ = write!(s, "\n<p class=\"marks\">{}</p>", escape(note));
    }
    s.push_str("\n</figure>\n");
}

const CSS: &str = r#"
:root { color-scheme: light; --fg: #1f2328; --muted: #59636e; --line: #d1d9e0; --bg2: #f6f8fa;
  --pass: #1a7f37; --fail: #cf222e; --warn: #9a6700; }
* { box-sizing: border-box; }
body { margin: 0; background: #fff; color: var(--fg);
  font: 16px/1.5 system-ui, -apple-system, "Segoe UI", "Noto Sans", "DejaVu Sans", sans-serif; }
main { max-width: 1180px; margin: 0 auto; padding: 28px 32px 48px; }
h1 { font-size: 28px; margin: 0 0 12px; }
h2 { font-size: 22px; margin: 40px 0 12px; padding-bottom: 6px; border-bottom: 2px solid var(--line); }
h3 { font-size: 19px; margin: 0 0 6px; }
h4 { font-size: 15px; margin: 0 0 8px; text-transform: uppercase; letter-spacing: .04em; color: var(--muted); }
.badge { display: inline-block; vertical-align: middle; font-size: 15px; font-weight: 700;
  letter-spacing: .06em; padding: 3px 12px; border-radius: 999px; color: #fff; }
.badge.small { font-size: 12px; padding: 2px 9px; }
.badge.pass { background: var(--pass); } .badge.fail { background: var(--fail); }
.badge.warn { background: var(--warn); }
.trial { font-size: 15px; font-weight: 400; color: var(--muted); margin-left: 6px; }
.facts { display: grid; grid-template-columns: repeat(auto-fill, minmax(250px, 1fr));
  grid-auto-flow: dense; gap: 8px 24px; margin: 0 0 16px; }
.facts div { border-left: 3px solid var(--line); padding-left: 10px; min-width: 0; }
.facts div.wide { grid-column: span 2; }
.facts dt { font-size: 13px; color: var(--muted); }
.facts dd { margin: 0; font-weight: 600; overflow-wrap: anywhere; }
pre { font: 14px/1.45 ui-monospace, "DejaVu Sans Mono", Menlo, Consolas, monospace; margin: 0; }
pre.verdict { padding: 12px 16px; border-radius: 6px; border-left: 6px solid; background: var(--bg2);
  white-space: pre-wrap; }
pre.verdict.pass { border-color: var(--pass); } pre.verdict.fail { border-color: var(--fail); }
pre.verdict.warn { border-color: var(--warn); }
pre.grid { padding: 12px 16px; background: var(--bg2); border-radius: 6px; overflow-x: auto; }
.note { color: var(--muted); font-size: 15px; margin: 0 0 14px; }
.scroll { overflow-x: auto; margin: 0 0 20px; }
table { border-collapse: collapse; font-variant-numeric: tabular-nums; }
table.results { min-width: 60%; font-size: 15px; }
table.results th, table.results td { padding: 5px 14px; border-bottom: 1px solid var(--line); }
table.results thead th { text-align: right; background: var(--bg2); border-bottom: 2px solid var(--line);
  white-space: nowrap; }
table.results thead th.fail { color: var(--fail); } table.results thead th.pass { color: var(--pass); }
table.results tbody th { text-align: left; font-weight: 600; white-space: nowrap; }
table.results td { text-align: right; white-space: nowrap; }
table.results td.unit { text-align: left; color: var(--muted); }
table.results tr.cmp th, table.results tr.cmp td { font-style: italic; color: var(--muted);
  font-weight: 400; border-bottom-style: dashed; }
table.results td.bad { color: var(--fail); font-weight: 700; }
nav { margin: 0 0 8px; font-size: 15px; } nav span { color: var(--muted); }
nav a { display: inline-block; margin: 2px 4px; padding: 1px 10px; border: 1px solid var(--line);
  border-radius: 999px; text-decoration: none; color: var(--fg); }
nav a.fail { border-color: var(--fail); }
section.case { margin: 28px 0 0; padding: 20px 22px; border: 1px solid var(--line); border-radius: 8px; }
.summary { margin: 0 0 12px; color: var(--muted); font-size: 15px; }
figure { margin: 14px 0 0; }
figcaption { font-weight: 600; font-size: 15px; margin: 0 0 4px; display: flex; flex-wrap: wrap;
  align-items: center; gap: 4px 22px; }
.legend { display: inline-flex; flex-wrap: wrap; gap: 4px 18px; font-weight: 400; font-size: 14px; }
.legend span { display: inline-flex; align-items: center; gap: 7px; }
.legend i { display: inline-block; width: 26px; border-radius: 2px; }
figure svg { display: block; width: 100%; height: auto; border: 1px solid #eaeef2; border-radius: 4px; }
.panels { display: grid; grid-template-columns: repeat(auto-fill, minmax(420px, 1fr)); gap: 0 18px; }
.details { display: grid; grid-template-columns: minmax(320px, 1fr) minmax(320px, 1.6fr); gap: 18px;
  margin-top: 18px; align-items: start; }
.box { background: var(--bg2); border-radius: 6px; padding: 12px 16px; }
.box p { margin: 0 0 8px; font-size: 15px; }
.ok { color: var(--pass); font-weight: 600; } .hit { color: var(--fail); font-weight: 700; }
table.events { width: 100%; font-size: 14px; }
table.events th, table.events td { padding: 3px 8px; text-align: right;
  border-bottom: 1px solid var(--line); }
table.events td:nth-child(2), table.events td:nth-child(3), table.events th:nth-child(2),
table.events th:nth-child(3) { text-align: left; }
table.events td:nth-child(2) { font-family: ui-monospace, "DejaVu Sans Mono", monospace; }
.none { color: var(--muted); margin: 0; font-size: 14px; }
.marks { color: var(--muted); margin: 4px 0 0; font-size: 14px; }
h3.overlay { margin-top: 24px; }
footer { margin-top: 40px; color: var(--muted); font-size: 13px; }
"#;
