//! The time-series part of the HTML page, drawn from the rig's own description of its plots
//! ([`RigPlots`], beside each plant): this module never asks which rig it draws.
//!
//! For the run: one plot with every case's plotted trial overlaid (the rig's `overlay`), when
//! more than one case has a trace. For each case's plotted trial: the rig's plots, in order,
//! then the bus load over time (the trace's `bus_load_pct`, every rig), then the bus figures and
//! the events in words. Every plot of a trial marks that trial's events on its time axis (a
//! dashed red line per event, the first of each kind labelled) and says under it what it marked.
//! A [`Window::Step`] plot is zoomed on the step of the `reference` column and carries the
//! settling band, the scenario's overshoot and settling-time limits, and the trial's rise (10 %
//! and 90 % crossings) and settling marks.

use crate::html::{
    bus_summary, escape, events, figure_with, trial_summary, Decor, Line, Mark, TrialPlot, EXTRA,
    MEASURED, REFERENCE, TRUTH,
};
use crate::svg::short;
use hilbench_core::plot::{PlotSpec, RigPlots, Style, Window};
use hilbench_core::result::{CaseResult, RunResult, TrialResult};
use hilbench_core::scenario::GradedSignal;
use plotters::style::RGBColor;
use std::fmt::Write;

/// Event marks drawn per plot; the events table lists them all.
const MAX_MARKS: usize = 60;

/// The bus-load column every rig's trace has.
const BUS_LOAD: &str = "bus_load_pct";

/// Events on the time axis.
const EVENT: RGBColor = RGBColor(0xCF, 0x22, 0x2E);
/// Limit lines.
const LIMIT: RGBColor = RGBColor(0x9A, 0x67, 0x00);
/// Rise and settling marks.
const STEP_MARK: RGBColor = RGBColor(0x44, 0x44, 0x44);

/// One colour per case in the overlay (Okabe–Ito, then darker variants).
const CASES: [RGBColor; 12] = [
    RGBColor(0x00, 0x72, 0xB2),
    RGBColor(0xD5, 0x5E, 0x00),
    RGBColor(0x00, 0x9E, 0x73),
    RGBColor(0xCC, 0x79, 0xA7),
    RGBColor(0x56, 0xB4, 0xE9),
    RGBColor(0xE6, 0x9F, 0x00),
    RGBColor(0x00, 0x00, 0x00),
    RGBColor(0x88, 0x22, 0x55),
    RGBColor(0x11, 0x77, 0x33),
    RGBColor(0x33, 0x22, 0x88),
    RGBColor(0x99, 0x99, 0x33),
    RGBColor(0x66, 0x66, 0x66),
];

const WIDE: (u32, u32) = (1100, 420);
const HALF: (u32, u32) = (545, 320);

/// The "Time series" section.
pub(crate) fn plots_section(s: &mut String, run: &RunResult, plots: &[TrialPlot], rig: &RigPlots) {
    s.push_str("<section id=\"plots\">\n<h2>Time series</h2>\n");
    let first_only = plots.iter().all(|p| p.trial == 0);
    let which = match (run.trials, first_only) {
        (1, _) => "Each case ran one trial, plotted below.".to_string(),
        (n, true) => format!(
            "One trial per case is plotted (the first, trial 0): plotting all {n} would make \
             the page too big. The tables above cover every trial."
        ),
        (_, false) => "The plotted trial is named in each case's heading; the tables above \
                       cover every trial."
            .to_string(),
    };
    let _ = writeln!(
        s,
        "<p class=\"note\">{which} Series longer than {} points are drawn from each pixel's \
         minimum and maximum, so single-sample spikes stay visible. Dashed red lines mark the \
         trial's events; dashed amber lines are limits.</p>",
        crate::html::MAX_POINTS
    );
    if plots.is_empty() {
        s.push_str("<p>No time series were recorded for this run.</p>\n");
    }
    let shown: Vec<(usize, &CaseResult)> = run
        .cases
        .iter()
        .enumerate()
        .filter(|(_, c)| plots.iter().any(|p| p.case == c.label))
        .collect();
    if shown.len() > 1 {
        s.push_str("<nav><span>Cases:</span>");
        for (k, c) in &shown {
            let class = if c.passed { "pass" } else { "fail" };
            let _ = write!(
                s,
                " <a class=\"{class}\" href=\"#case-{k}\">{}</a>",
                escape(&c.label)
            );
        }
        s.push_str("</nav>\n");
    }
    if let Some(spec) = &rig.overlay {
        overlay(s, run, plots, spec);
    }
    for (k, c) in &shown {
        for (i, p) in plots.iter().filter(|p| p.case == c.label).enumerate() {
            // The first plot of a case is the navigation's target; any further one is its own.
            let id = match i {
                0 => format!("case-{k}"),
                _ => format!("case-{k}-trial-{}-{i}", p.trial),
            };
            case_plots(s, run, &id, Some(c), p, rig);
        }
    }
    // Plots of a case the result does not name are still shown, without its figures.
    for (i, p) in plots
        .iter()
        .enumerate()
        .filter(|(_, p)| !run.cases.iter().any(|c| c.label == p.case))
    {
        case_plots(s, run, &format!("plot-{i}"), None, p, rig);
    }
    s.push_str("</section>\n");
}

/// Every case's plotted trial in one plot: the spec's first line per case, its reference
/// lines once (from the first case).
fn overlay(s: &mut String, run: &RunResult, plots: &[TrialPlot], spec: &PlotSpec) {
    let Some(main) = spec.lines.first() else {
        return;
    };
    // One trial per case: the first plotted.
    let mut per_case: Vec<&TrialPlot> = Vec::new();
    for p in plots {
        if !per_case.iter().any(|q| q.case == p.case) && p.column(main.column).is_some() {
            per_case.push(p);
        }
    }
    if per_case.len() < 2 {
        return;
    }
    let first = per_case[0];
    // The window of the slowest case's trial, so that every case's transient is in it.
    let trial_of = |p: &TrialPlot| {
        run.cases
            .iter()
            .find(|c| c.label == p.case)
            .and_then(|c| c.trials.iter().find(|t| t.trial == p.trial))
    };
    let slowest = per_case
        .iter()
        .map(|p| trial_of(p))
        .max_by(|a, b| {
            let settle =
                |t: &Option<&TrialResult>| metric(*t, "settling_time_s").unwrap_or(f64::INFINITY);
            settle(a).total_cmp(&settle(b))
        })
        .flatten();
    let window = window_of(run, first, spec, slowest);
    let mut lines = Vec::new();
    for l in spec.lines.iter().skip(1) {
        if l.style == Style::Reference {
            if let Some(v) = first.column(l.column) {
                lines.push(line(
                    first.t_s,
                    v,
                    window.range,
                    l.label,
                    l.column,
                    l.style,
                    0,
                ));
            }
        }
    }
    for (i, p) in per_case.iter().enumerate() {
        if let Some(v) = p.column(main.column) {
            let mut ln = line(p.t_s, v, window.range, p.case, main.column, main.style, 0);
            ln.set_colour(CASES[i % CASES.len()], 2);
            lines.push(ln);
        }
    }
    let decor = Decor {
        id: Some(spec.id.to_string()),
        levels: window.levels.clone(),
        marks: Vec::new(),
        x_range: window.range,
        y_range: window.y_range,
        note: window
            .note
            .as_ref()
            .map(|_| "Zoomed on the step; the band and the limits are the scenario's.".to_string()),
    };
    s.push_str("<h3 class=\"overlay\">All cases</h3>\n");
    figure_with(s, spec.title, spec.y_label, WIDE, &lines, &decor);
}

/// One case's plotted trial: heading, the rig's plots, the bus load, the details.
fn case_plots(
    s: &mut String,
    run: &RunResult,
    id: &str,
    case: Option<&CaseResult>,
    p: &TrialPlot,
    rig: &RigPlots,
) {
    let trial = case.and_then(|c| c.trials.iter().find(|t| t.trial == p.trial));
    let _ = write!(s, "<section class=\"case\" id=\"{}\">\n<h3>", escape(id));
    let _ = write!(s, "{}", escape(p.case));
    if let Some(c) = case {
        let (class, word) = if c.passed {
            ("pass", "PASS")
        } else {
            ("fail", "FAIL")
        };
        let _ = write!(s, " <span class=\"badge small {class}\">{word}</span>");
    }
    let _ = writeln!(s, " <span class=\"trial\">trial {}</span></h3>", p.trial);
    if let Some(tr) = trial {
        let _ = writeln!(s, "<p class=\"summary\">{}</p>", escape(&trial_summary(tr)));
    }
    let mut in_panels = false;
    let mut panel = |s: &mut String, on: bool| {
        if on && !in_panels {
            s.push_str("<div class=\"panels\">\n");
        } else if !on && in_panels {
            s.push_str("</div>\n");
        }
        in_panels = on;
    };
    for spec in rig.plots {
        let Some((lines, decor)) = rig_plot(run, p, trial, spec) else {
            continue;
        };
        panel(s, spec.panel);
        let size = if spec.panel { HALF } else { WIDE };
        figure_with(s, spec.title, spec.y_label, size, &lines, &decor);
    }
    if let Some(v) = p.column(BUS_LOAD) {
        panel(s, true);
        let lines = vec![line(p.t_s, v, None, "bus load", BUS_LOAD, Style::Other, 2)];
        let mut decor = Decor {
            id: Some("bus_load".into()),
            ..Decor::default()
        };
        mark_events(&mut decor, trial, None);
        figure_with(
            s,
            "Bus load (frames completed in the last 100 ms)",
            "Bus load (%)",
            HALF,
            &lines,
            &decor,
        );
    }
    panel(s, false);
    if let (Some(c), Some(tr)) = (case, trial) {
        s.push_str("<div class=\"details\">\n");
        bus_summary(s, c, tr);
        events(s, tr);
        s.push_str("</div>\n");
    }
    s.push_str("</section>\n");
}

/// The lines and decorations of one of the rig's plots for trial `p`, or `None` when the trial
/// recorded none of its columns.
fn rig_plot(
    run: &RunResult,
    p: &TrialPlot,
    trial: Option<&TrialResult>,
    spec: &PlotSpec,
) -> Option<(Vec<Line>, Decor)> {
    let window = window_of(run, p, spec, trial);
    // A step's plots without a step (a triangle, a sweep) would repeat the whole-trial plot.
    if spec.window != Window::Whole && window.range.is_none() {
        return None;
    }
    let mut lines = Vec::new();
    let mut others = 0;
    for l in spec.lines {
        let Some(v) = p.column(l.column) else {
            continue;
        };
        let difference: Vec<f64>;
        let v = match l.minus {
            None => v,
            Some(r) => {
                let Some(r) = p.column(r) else {
                    continue;
                };
                difference = v.iter().zip(r).map(|(a, b)| a - b).collect();
                &difference
            }
        };
        let k = if l.style == Style::Other {
            others += 1;
            others - 1
        } else {
            0
        };
        lines.push(line(p.t_s, v, window.range, l.label, l.column, l.style, k));
    }
    if lines.is_empty() {
        return None;
    }
    // Every whole-trial plot spans the whole trace, even a line that starts late (a reference
    // the controller reports only once it moves), so the time axes line up.
    let whole = match (p.t_s.first(), p.t_s.last()) {
        (Some(&a), Some(&b)) if a.is_finite() && b > a => Some((a, b)),
        _ => None,
    };
    let mut decor = Decor {
        id: Some(spec.id.to_string()),
        levels: window.levels,
        marks: window.marks,
        x_range: window.range.or(whole),
        y_range: window.y_range,
        note: window.note,
    };
    // A limit line more than the data's own span away would squash the data flat: it is
    // named under the plot instead.
    let (lo, hi) = lines
        .iter()
        .flat_map(|l| l.points().iter().map(|q| q.1))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(y), b.max(y))
        });
    let span = (hi - lo).max(1e-9 * lo.abs().max(hi.abs()).max(1.0));
    let mut beyond = Vec::new();
    for lv in spec.levels {
        if lo.is_finite() && (lv.value < lo - span || lv.value > hi + span) {
            beyond.push(lv.label);
        } else {
            decor.levels.push(Mark {
                at: lv.value,
                label: lv.label.to_string(),
                colour: LIMIT,
            });
        }
    }
    if !beyond.is_empty() && lo.is_finite() {
        let text = format!(
            "Beyond the axis (the trace stays within {} … {}): {}.",
            short(lo),
            short(hi),
            beyond.join(", ")
        );
        decor.note = Some(match decor.note.take() {
            Some(n) => format!("{n} {text}"),
            None => text,
        });
    }
    mark_events(&mut decor, trial, window.range);
    Some((lines, decor))
}

/// A trace column as a line of `style`, cut to `range` (so a zoomed window keeps its detail)
/// and downsampled; `k` picks the colour of an `Other` line.
fn line(
    t: &[f64],
    v: &[f64],
    range: Option<(f64, f64)>,
    label: &str,
    column: &str,
    style: Style,
    k: usize,
) -> Line {
    let n = t.len().min(v.len());
    let (a, b) = match range {
        Some((x0, x1)) => (
            t[..n].partition_point(|&x| x < x0),
            t[..n].partition_point(|&x| x <= x1),
        ),
        None => (0, n),
    };
    let (colour, width) = match style {
        Style::Reference => (REFERENCE, 4),
        Style::Measured => (MEASURED, 1),
        Style::Truth => (TRUTH, 2),
        Style::Other => (EXTRA[k % EXTRA.len()], 2),
    };
    let mut l = Line::new(label, colour, width, &t[a..b], &v[a..b]);
    l.column = column.to_string();
    l
}

/// What a window adds to a plot.
#[derive(Default)]
struct WindowDecor {
    range: Option<(f64, f64)>,
    y_range: Option<(f64, f64)>,
    levels: Vec<Mark>,
    marks: Vec<Mark>,
    note: Option<String>,
}

/// A step in a reference column: when, from what, to what.
struct Step {
    t_s: f64,
    initial: f64,
    target: f64,
}

/// The step of `reference`: the first sample that differs from the first, and the last sample's
/// value; `None` unless the reference holds one value, jumps once and holds the other to the end.
fn find_step(t: &[f64], reference: &[f64]) -> Option<Step> {
    let n = t.len().min(reference.len());
    let initial = *reference.first()?;
    let target = *reference[..n].last()?;
    let tol = 1e-9 * initial.abs().max(target.abs()).max(1.0);
    let i = reference[..n]
        .iter()
        .position(|r| (r - initial).abs() > tol)?;
    // One jump and nothing else: a ramp, a triangle or a trace is not a step.
    let held = reference[i..n].iter().all(|r| (r - target).abs() <= tol);
    (held && (target - initial).abs() > tol && initial.is_finite() && target.is_finite()).then(
        || Step {
            t_s: t[i],
            initial,
            target,
        },
    )
}

fn metric(tr: Option<&TrialResult>, name: &str) -> Option<f64> {
    tr?.metrics
        .iter()
        .find(|m| m.name == name)
        .and_then(|m| m.value)
        .filter(|v| v.is_finite())
}

/// The window of a plot: the whole trial, or the step's transient with its band, limits and
/// marks.
fn window_of(
    run: &RunResult,
    p: &TrialPlot,
    spec: &PlotSpec,
    trial: Option<&TrialResult>,
) -> WindowDecor {
    if spec.window == Window::Whole {
        return WindowDecor::default();
    }
    let zoom_y = spec.window == Window::Settle;
    let Some(step) = p.column("reference").and_then(|r| find_step(p.t_s, r)) else {
        return WindowDecor::default();
    };
    let size = (step.target - step.initial).abs();
    let dir = (step.target - step.initial).signum();
    let settling = metric(trial, "settling_time_s");
    let rise = metric(trial, "rise_time_s");
    let limits = &run.thresholds;
    // Long enough to show the response settle, short enough that the transient is wide.
    let span = match (settling, rise) {
        (Some(st), r) => (4.0 * st).max(4.0 * r.unwrap_or(0.0)).max(0.25),
        (None, Some(r)) => (10.0 * r).max(1.0),
        (None, None) => 3.0,
    };
    let t_end = p.t_s.last().copied().unwrap_or(step.t_s);
    let range = (step.t_s - 0.1 * span, (step.t_s + span).min(t_end));
    let mut d = WindowDecor {
        range: Some(range),
        ..WindowDecor::default()
    };
    let band = run.band_pct / 100.0 * size;
    if band > 0.0 {
        for (at, sign) in [(step.target + band, "+"), (step.target - band, "−")] {
            d.levels.push(Mark {
                at,
                label: format!("{sign}{} % band", short(run.band_pct)),
                colour: STEP_MARK,
            });
        }
    }
    let overshoot_limit = limits.max_overshoot_pct.map(|pct| pct / 100.0 * size);
    if let Some(o) = overshoot_limit {
        d.levels.push(Mark {
            at: step.target + dir * o,
            label: format!(
                "overshoot limit {} %",
                short(limits.max_overshoot_pct.unwrap_or(0.0))
            ),
            colour: LIMIT,
        });
    }
    if zoom_y {
        let above = (3.0 * band)
            .max(1.5 * overshoot_limit.unwrap_or(0.0))
            .max(1e-9);
        let below = (3.0 * band).max(1e-9);
        let (a, b) = (step.target - dir * below, step.target + dir * above);
        d.y_range = Some((a.min(b), a.max(b)));
    }
    // The rise marks on the graded signal's line: where it first crosses 10 % and 90 %.
    let graded = match run.graded_signal {
        GradedSignal::Measured => "measured",
        GradedSignal::Truth => "truth",
    };
    let mut said = vec![format!(
        "Step {} → {} at {} s, graded on the {graded} signal.",
        short(step.initial),
        short(step.target),
        short(step.t_s)
    )];
    let graded_style = match run.graded_signal {
        GradedSignal::Measured => Style::Measured,
        GradedSignal::Truth => Style::Truth,
    };
    let graded_col = spec
        .lines
        .iter()
        .find(|l| l.style == graded_style)
        .and_then(|l| p.column(l.column));
    if let (Some(y), false) = (graded_col, zoom_y) {
        let cross = |frac: f64| {
            let level = frac * size;
            p.t_s
                .iter()
                .zip(y)
                .skip_while(|(t, _)| **t < step.t_s)
                .find(|(_, v)| dir * (**v - step.initial) >= level)
                .map(|(t, _)| *t)
        };
        if let (Some(t10), Some(t90)) = (cross(0.1), cross(0.9)) {
            d.marks.push(Mark {
                at: t10,
                label: "10 %".into(),
                colour: STEP_MARK,
            });
            d.marks.push(Mark {
                at: t90,
                label: "90 %".into(),
                colour: STEP_MARK,
            });
        }
    }
    if let Some(r) = rise {
        said.push(format!("Rise time (10 % → 90 %) {} s.", short(r)));
    }
    if let Some(o) = metric(trial, "overshoot_pct") {
        said.push(format!(
            "Overshoot {} %{}.",
            short(o),
            limits
                .max_overshoot_pct
                .map_or(String::new(), |l| format!(" (limit {} %)", short(l)))
        ));
    }
    match settling {
        Some(st) => {
            d.marks.push(Mark {
                at: step.t_s + st,
                label: format!("settled {} s", short(st)),
                colour: STEP_MARK,
            });
            said.push(format!(
                "Settling time {} s into the ±{} % band.",
                short(st),
                short(run.band_pct)
            ));
        }
        None => said.push("It never settled into the band.".into()),
    }
    if let Some(lim) = limits.max_settling_time_s {
        let at = step.t_s + lim;
        if at <= range.1 {
            d.marks.push(Mark {
                at,
                label: format!("settling limit {} s", short(lim)),
                colour: LIMIT,
            });
        } else {
            said.push(format!(
                "The settling-time limit ({} s) is beyond the window.",
                short(lim)
            ));
        }
    }
    d.marks.sort_by(|a, b| a.at.total_cmp(&b.at));
    d.note = Some(said.join(" "));
    d
}

/// Marks the trial's events inside `range` (every event when `None`) on the plot and says which
/// under it.
fn mark_events(decor: &mut Decor, trial: Option<&TrialResult>, range: Option<(f64, f64)>) {
    let Some(tr) = trial else {
        return;
    };
    let inside: Vec<_> = tr
        .events
        .iter()
        .filter(|e| e.t_s.is_finite() && range.is_none_or(|(a, b)| (a..=b).contains(&e.t_s)))
        .collect();
    if inside.is_empty() {
        return;
    }
    let mut kinds: Vec<(&str, usize, f64)> = Vec::new();
    for e in &inside {
        match kinds.iter_mut().find(|k| k.0 == e.kind) {
            Some(k) => k.1 += 1,
            None => kinds.push((&e.kind, 1, e.t_s)),
        }
    }
    let mut labelled: Vec<&str> = Vec::new();
    for e in inside.iter().take(MAX_MARKS) {
        let first = !labelled.contains(&e.kind.as_str());
        if first {
            labelled.push(&e.kind);
        }
        decor.marks.push(Mark {
            at: e.t_s,
            label: if first { e.kind.clone() } else { String::new() },
            colour: EVENT,
        });
    }
    let list: Vec<String> = kinds
        .iter()
        .map(|(k, n, t)| match n {
            1 => format!("{k} at {} s", short(*t)),
            n => format!("{k} ×{n} (first at {} s)", short(*t)),
        })
        .collect();
    let more = if inside.len() > MAX_MARKS {
        format!(" (the first {MAX_MARKS} drawn)")
    } else {
        String::new()
    };
    let text = format!("Events marked{more}: {}.", list.join(", "));
    decor.note = Some(match decor.note.take() {
        Some(n) => format!("{n} {text}"),
        None => text,
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_is_found_where_the_reference_first_moves() {
        let t: Vec<f64> = (0..10).map(|i| f64::from(i) * 0.5).collect();
        let r: Vec<f64> = t
            .iter()
            .map(|&t| if t < 1.0 { 0.0 } else { 90.0 })
            .collect();
        let s = find_step(&t, &r).expect("a step");
        assert_eq!((s.t_s, s.initial, s.target), (1.0, 0.0, 90.0));
        assert!(find_step(&t, &[3.0; 10]).is_none());
        // A pulse that ends where it began is no step, nor is a ramp that ends elsewhere.
        let pulse: Vec<f64> = (0..10).map(|i| if i == 4 { 1.0 } else { 0.0 }).collect();
        assert!(find_step(&t, &pulse).is_none());
        let ramp: Vec<f64> = (0..10).map(f64::from).collect();
        assert!(find_step(&t, &ramp).is_none());
    }
}
