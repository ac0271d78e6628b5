//! The HTML report on a hand-built result with synthetic traces. No snapshot (the SVG is large
//! and plotters owns its layout): the tests check the page's structure instead: well-formed
//! tags, every inserted string escaped, no external resource, the tables' numbers, the verdict,
//! and the plots; and that downsampling keeps a one-sample spike.

use hilbench_core::plot::{Level, PlotLine, PlotSpec, RigPlots, Style, Window};
use hilbench_core::result::*;
use hilbench_core::scenario::{GradedSignal, Thresholds};
use hilbench_core::DutInfo;
use hilbench_reports::html::{downsample, escape, Series, TrialPlot, MAX_POINTS};

/// The page with the test rig's plots.
fn render(run: &RunResult, plots: &[TrialPlot]) -> String {
    hilbench_reports::html::render(run, plots, &RIG)
}

const REF: PlotLine = PlotLine {
    column: "reference",
    label: "reference",
    style: Style::Reference,
    minus: None,
};
const MEAS: PlotLine = PlotLine {
    column: "measured_angle_deg",
    label: "measured",
    style: Style::Measured,
    minus: None,
};
const TRUTH: PlotLine = PlotLine {
    column: "shaft_angle_deg",
    label: "ground truth",
    style: Style::Truth,
    minus: None,
};

/// A rig described as the servo is: a zoomed step, the whole trial, the command and the drive
/// (the command with limit lines, one of them far beyond its data), a plot of a column no trial
/// records, and every case's measured angle overlaid.
const RIG: RigPlots = RigPlots {
    plots: &[
        PlotSpec {
            id: "step",
            title: "Step response (the transient)",
            y_label: "Angle (deg)",
            lines: &[REF, MEAS, TRUTH],
            levels: &[],
            window: Window::Step,
            panel: false,
        },
        PlotSpec {
            id: "angle",
            title: "Whole trial",
            y_label: "Angle (deg)",
            lines: &[REF, MEAS, TRUTH],
            levels: &[],
            window: Window::Whole,
            panel: false,
        },
        PlotSpec {
            id: "command",
            title: "Command sent by the controller (servo_write)",
            y_label: "Command (servo-write)",
            lines: &[PlotLine {
                column: "servo_write",
                label: "servo_write",
                style: Style::Other,
                minus: None,
            }],
            levels: &[
                Level {
                    value: 40.0,
                    label: "clamp +40",
                },
                Level {
                    value: -9000.0,
                    label: "far away",
                },
            ],
            window: Window::Whole,
            panel: true,
        },
        PlotSpec {
            id: "drive",
            title: "Motor drive applied by the amplifier (drive)",
            y_label: "Drive (duty)",
            lines: &[PlotLine {
                column: "drive",
                label: "drive",
                style: Style::Other,
                minus: None,
            }],
            levels: &[],
            window: Window::Whole,
            panel: true,
        },
        PlotSpec {
            id: "absent",
            title: "A column nobody records",
            y_label: "x",
            lines: &[PlotLine {
                column: "no_such_column",
                label: "x",
                style: Style::Other,
                minus: None,
            }],
            levels: &[],
            window: Window::Whole,
            panel: false,
        },
    ],
    overlay: Some(PlotSpec {
        id: "cases",
        title: "Every case's measured angle",
        y_label: "Angle (deg)",
        lines: &[MEAS, REF],
        levels: &[],
        window: Window::Step,
        panel: false,
    }),
};

/// A label with every character HTML gives a meaning to.
const NASTY: &str = "Kp=2 <blink>Ki</blink> & \"q\" 'x'";

fn trial(k: u32, overshoot: f64, events: Vec<EventRecord>) -> TrialResult {
    let passed = overshoot <= 5.0;
    TrialResult {
        trial: k,
        seed: 100 + u64::from(k),
        metrics: vec![
            Metric::new("rise_time_s", Some(0.2)),
            Metric::new("overshoot_pct", Some(overshoot)),
            Metric::new("settling_time_s", Some(0.4)),
        ],
        stability: Stability::Stable,
        checks: vec![Check {
            metric: "overshoot_pct".into(),
            value: Some(overshoot),
            op: "<=".into(),
            limit: 5.0,
            passed,
        }],
        passed,
        end: EndReason::Finished,
        bus: BusSummary {
            frames: 3100,
            load: 0.0822,
            error_frames: if k == 0 { 3 } else { 0 },
            ..BusSummary::default()
        },
        dut_wakeups: 1000,
        events,
        realtime: None,
    }
}

fn case(label: &str, kp: f64, trials: Vec<TrialResult>, summary: [(f64, f64); 2]) -> CaseResult {
    let passed = trials.iter().all(|t| t.passed);
    CaseResult {
        label: label.into(),
        params: vec![Metric::new("kp", Some(kp)), Metric::new("ki", Some(0.5))],
        summary: ["rise_time_s", "overshoot_pct"]
            .iter()
            .zip(summary)
            .map(|(n, (m, sd))| MetricSummary {
                name: (*n).into(),
                mean: Some(m),
                sd: Some(sd),
                n: trials.len() as u32,
                missing: 0,
            })
            .collect(),
        trials,
        case_metrics: vec![],
        case_checks: vec![],
        passed,
    }
}

fn run() -> RunResult {
    let events = vec![
        EventRecord {
            t_s: 1.23456,
            kind: "bus_fault".into(),
            detail: "corrupt <id 0x100> & retransmitted".into(),
        },
        EventRecord {
            t_s: 2.5,
            kind: "end_stop".into(),
            detail: "shaft at the 270° stop".into(),
        },
    ];
    let cases = vec![
        case(
            NASTY,
            2.0,
            vec![trial(0, 3.1, events), trial(1, 3.5, vec![])],
            [(0.205, 0.005), (3.3, 0.2)],
        ),
        case(
            "Kp=6 Ki=0.5",
            6.0,
            vec![trial(0, 6.4, vec![]), trial(1, 7.0, vec![])],
            [(0.2, 0.0), (6.7, 0.3)],
        ),
    ];
    // Only the first case's plotted trial counted bus faults.
    let mut cases = cases;
    cases[1].trials[0].bus.error_frames = 0;
    RunResult {
        hilbench_version: "0.1.0".into(),
        scenario: "servo <step> & \"co\"".into(),
        file: "scenarios/servo/step.toml".into(),
        plant: "servo".into(),
        dut: DutInfo {
            name: "servo-pi <003>".into(),
            transport: "in-process".into(),
            version: None,
        },
        seed: 2014,
        trials: 2,
        graded_signal: GradedSignal::Measured,
        band_pct: 5.0,
        thresholds: Thresholds {
            max_overshoot_pct: Some(5.0),
            ..Thresholds::default()
        },
        passed: cases.iter().all(|c| c.passed),
        cases,
        comparison: Some(Comparison {
            label: "003 Table 8".into(),
            rows: vec![ComparisonRow {
                params: vec![Metric::new("kp", Some(2.0)), Metric::new("ki", Some(0.5))],
                metric: "overshoot_pct".into(),
                mean: 3.722,
                sd: Some(0.771),
                mean_decimals: Some(3),
            }],
        }),
        interrupted: false,
        value_names: Vec::new(),
    }
}

/// Synthetic columns of one trial: a step at 1 s, a first-order response, a sensor reading
/// with a one-sample spike, a command and a drive.
struct Columns {
    t: Vec<f64>,
    reference: Vec<f64>,
    truth: Vec<f64>,
    measured: Vec<f64>,
    command: Vec<f64>,
    drive: Vec<f64>,
    bus_load: Vec<f64>,
}

fn columns(n: usize) -> Columns {
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.001).collect();
    let reference: Vec<f64> = t
        .iter()
        .map(|&t| if t < 1.0 { 0.0 } else { 90.0 })
        .collect();
    let truth: Vec<f64> = t
        .iter()
        .map(|&t| {
            if t < 1.0 {
                0.0
            } else {
                90.0 * (1.0 - (-(t - 1.0) / 0.1).exp())
            }
        })
        .collect();
    let mut measured: Vec<f64> = truth
        .iter()
        .enumerate()
        .map(|(i, v)| v + 0.3 * ((i * 7919 % 13) as f64 / 13.0 - 0.5))
        .collect();
    measured[n / 2 + 1] = 250.0;
    let command = reference
        .iter()
        .zip(&truth)
        .map(|(r, y)| 0.5 * (r - y))
        .collect();
    let drive = reference
        .iter()
        .zip(&truth)
        .map(|(r, y)| ((r - y) / 10.0).clamp(-1.0, 1.0))
        .collect();
    let bus_load = t.iter().map(|t| 8.0 + (t * 3.0).sin()).collect();
    Columns {
        t,
        reference,
        truth,
        measured,
        command,
        drive,
        bus_load,
    }
}

fn plots<'a>(run: &'a RunResult, c: &'a Columns) -> Vec<TrialPlot<'a>> {
    let col = |name, values: &'a [f64]| Series { name, values };
    run.cases
        .iter()
        .map(|case| TrialPlot {
            case: &case.label,
            trial: 0,
            t_s: &c.t,
            columns: vec![
                col("reference", &c.reference),
                col("measured_angle_deg", &c.measured),
                col("shaft_angle_deg", &c.truth),
                col("servo_write", &c.command),
                col("drive", &c.drive),
                col("bus_load_pct", &c.bus_load),
            ],
        })
        .collect()
}

/// Checks the page's markup: every `<` opens a tag, comment or doctype (so no inserted text
/// carries a raw `<`), elements nest and close properly, and `<svg>` elements balance.
/// Returns the number of `<svg>` elements.
fn check_markup(html: &str) -> usize {
    const VOID: &[&str] = &["meta", "br", "hr", "img", "input", "link", "wbr"];
    let mut stack: Vec<String> = Vec::new();
    let mut svgs = 0;
    let mut rest = html;
    while let Some(open) = rest.find('<') {
        rest = &rest[open..];
        if let Some(body) = rest.strip_prefix("<!") {
            let end = body.find('>').expect("an unclosed <!");
            rest = &body[end + 1..];
            continue;
        }
        let end = rest.find('>').expect("an unclosed tag");
        let tag = &rest[1..end];
        rest = &rest[end + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            let top = stack.pop().unwrap_or_default();
            assert_eq!(top, name.trim(), "</{name}> closes <{top}>");
            continue;
        }
        let name: String = tag
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '-')
            .collect();
        assert!(
            !name.is_empty() && name.starts_with(|c: char| c.is_ascii_alphabetic()),
            "a raw `<` in text: <{}",
            &tag[..tag.len().min(40)]
        );
        if name == "svg" {
            svgs += 1;
        }
        if tag.ends_with('/') || VOID.contains(&name.as_str()) {
            continue;
        }
        if name == "style" {
            // CSS is not markup: skip to its end.
            let end = rest.find("</style>").expect("an unclosed <style>");
            rest = &rest[end + "</style>".len()..];
            continue;
        }
        stack.push(name);
    }
    assert!(stack.is_empty(), "unclosed elements: {stack:?}");
    svgs
}

#[test]
fn page_is_well_formed_and_self_contained() {
    let r = run();
    let c = columns(5000);
    let html = render(&r, &plots(&r, &c));
    assert!(html.starts_with("<!DOCTYPE html>\n<html lang=\"en\">"));
    assert!(html.trim_end().ends_with("</html>"));
    // The overlay, then two cases, each with the step, the whole trial, the command, the drive
    // and the bus load (the plot of a column no trial records is left out).
    assert_eq!(check_markup(&html), 1 + 2 * 5);
    assert_eq!(html.matches("<svg").count(), html.matches("</svg>").count());
    // Nothing to fetch, nothing to run: the only URL is the SVG namespace.
    for banned in ["<script", "<link", " src=", "url(", "@import", "<iframe"] {
        assert!(!html.contains(banned), "{banned}");
    }
    assert_eq!(
        html.matches("http").count(),
        html.matches("xmlns=\"http://www.w3.org/2000/svg\"").count()
    );
    // Axes labelled with units.
    // (plotters writes each text on a line of its own.)
    assert_eq!(html.matches(">\nTime (s)\n</text>").count(), 11);
    assert_eq!(html.matches(">\nAngle (deg)\n</text>").count(), 5);
    assert_eq!(html.matches(">\nBus load (%)\n</text>").count(), 2);
    assert!(!html.contains("A column nobody records"));
}

#[test]
fn every_inserted_string_is_escaped() {
    let r = run();
    let c = columns(500);
    let html = render(&r, &plots(&r, &c));
    check_markup(&html);
    for raw in [
        NASTY,
        "<blink>",
        "servo <step>",
        "servo-pi <003>",
        "<id 0x100>",
    ] {
        assert!(!html.contains(raw), "unescaped {raw:?}");
    }
    assert!(html.contains(&escape(NASTY)));
    assert!(
        html.contains("<title>servo &lt;step&gt; &amp; &quot;co&quot; — FAIL — hilbench</title>")
    );
    assert!(html.contains("servo-pi &lt;003&gt; [in-process]"));
    assert!(html.contains("corrupt &lt;id 0x100&gt; &amp; retransmitted"));
}

#[test]
fn tables_carry_the_reports_numbers_and_the_verdict() {
    let r = run();
    let c = columns(500);
    let html = render(&r, &plots(&r, &c));
    // The same cells as the terminal and Markdown tables, comparison row included.
    for (_, _, cells) in hilbench_reports::table::rows(&r, &r.cases) {
        for cell in cells {
            assert!(html.contains(&format!(">{}</td>", escape(&cell))), "{cell}");
        }
    }
    for s in [
        "3.300±0.200",
        "6.700±0.300",
        "3.722±0.771",
        "0/2",
        "2/2 stable",
    ] {
        assert!(html.contains(s), "{s}");
    }
    assert!(html.contains("<tr class=\"cmp\"><th scope=\"row\">003 Table 8</th>"));
    // The verdict, in colour, and the text report's verdict lines.
    assert!(html.contains("<span class=\"badge fail\">FAIL</span>"));
    assert!(html.contains("FAIL: 1 of 2 case(s) failed"));
    assert!(html.contains("overshoot_pct &lt;= 5 violated in 2/2 trials (worst 7.0000)"));
    assert!(html.contains("<td class=\"bad\">0/2</td>"));

    let mut ok = run();
    ok.cases.truncate(1);
    ok.passed = true;
    let html = render(&ok, &[]);
    check_markup(&html);
    assert!(html.contains("<span class=\"badge pass\">PASS</span>"));
    assert!(html.contains("No time series were recorded"));
}

#[test]
fn cases_show_trial_zero_its_bus_and_its_events() {
    let r = run();
    let c = columns(500);
    let html = render(&r, &plots(&r, &c));
    assert!(html.contains("One trial per case is plotted (the first, trial 0)"));
    assert!(html.contains("<section class=\"case\" id=\"case-0\">"));
    assert!(html.contains("<section class=\"case\" id=\"case-1\">"));
    assert!(html.contains("href=\"#case-1\""));
    // Bus figures of the plotted trial and of all trials.
    assert!(html.contains("load 8.22 %, 3100 frames, 1000 controller wake-ups"));
    assert!(html.contains("error frames (corrupt) 3</span>; the others zero"));
    assert!(html.contains("mean load 8.22 %, 6200 frames"));
    assert!(html.contains("<span class=\"ok\">all zero</span>"));
    // Events with their times.
    assert!(html.contains("<tr><td>1.2346</td><td>bus_fault</td>"));
    assert!(
        html.contains("<tr><td>2.5000</td><td>end_stop</td><td>shaft at the 270° stop</td></tr>")
    );
    assert!(html.contains("Events of trial 0 (0)"));
    // The rig's other plots, as it describes them.
    assert!(html.contains("Command sent by the controller (servo_write"));
    assert!(html.contains("Motor drive applied by the amplifier (drive"));
}

#[test]
fn downsampling_keeps_a_one_sample_spike() {
    let n = 200_000;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-4).collect();
    let mut v: Vec<f64> = (0..n).map(|i| (i as f64 * 1e-3).sin()).collect();
    v[123_457] = 1000.0;
    v[54_321] = -500.0;
    v[99] = f64::NAN;
    let d = downsample(&t, &v, MAX_POINTS);
    assert!(d.len() <= MAX_POINTS, "{}", d.len());
    assert!(d.len() > MAX_POINTS / 2);
    assert!(d.contains(&(t[123_457], 1000.0)));
    assert!(d.contains(&(t[54_321], -500.0)));
    assert_eq!(d.first(), Some(&(t[0], v[0])));
    assert_eq!(d.last(), Some(&(t[n - 1], v[n - 1])));
    assert!(d.windows(2).all(|w| w[0].0 < w[1].0), "in time order");
    assert!(d.iter().all(|p| p.1.is_finite()));
    // Every bucket's extremes: the envelope of the sine survives.
    let max = d
        .iter()
        .map(|p| p.1)
        .filter(|v| *v < 2.0)
        .fold(f64::MIN, f64::max);
    assert!(max > 0.9999, "{max}");

    // Short series are kept as they are, less their non-finite samples.
    let d = downsample(&t[..10], &v[..10], MAX_POINTS);
    assert_eq!(d.len(), 10);
    let d = downsample(&[0.0, 1.0, 2.0], &[1.0, f64::INFINITY, 3.0], MAX_POINTS);
    assert_eq!(d, vec![(0.0, 1.0), (2.0, 3.0)]);

    // And the page's plots of a long series still reach the spike (250 deg; nothing else in
    // the synthetic trial exceeds 100): an axis is labelled 200 or more.
    let r = run();
    let c = columns(50_000);
    let html = render(&r, &plots(&r, &c));
    let top = html
        .split("</text>")
        .filter_map(|t| t.rsplit('>').next())
        .filter_map(|t| t.trim().replace('\u{2212}', "-").parse::<f64>().ok())
        .fold(f64::MIN, f64::max);
    assert!(top >= 200.0, "{top}");
}

#[test]
#[should_panic(expected = "a raw `<` in text")]
fn the_markup_check_catches_a_raw_lt() {
    check_markup("<p>Kp < 2</p>");
}

#[test]
#[should_panic(expected = "closes")]
fn the_markup_check_catches_misnested_tags() {
    check_markup("<div><svg></div></svg>");
}

/// The `<figure>`s of plot `id`, in page order.
fn figures<'a>(html: &'a str, id: &str) -> Vec<&'a str> {
    let open = format!("<figure data-plot=\"{id}\">");
    html.match_indices(&open)
        .map(|(i, _)| {
            let rest = &html[i..];
            &rest[..rest.find("</figure>").expect("a closed figure")]
        })
        .collect()
}

/// The numbers written as text in an SVG (its tick labels among them).
fn svg_numbers(figure: &str) -> Vec<f64> {
    figure
        .split("</text>")
        .filter_map(|t| t.rsplit('>').next())
        .filter_map(|t| t.trim().replace('\u{2212}', "-").parse::<f64>().ok())
        .collect()
}

/// The time axis's tick labels of an SVG plot (plotters centres them under their ticks; the
/// y axis's are right-aligned).
fn time_ticks(figure: &str) -> Vec<f64> {
    figure
        .split("</text>")
        .filter_map(|t| t.rsplit_once("<text ").map(|(_, el)| el))
        .filter(|el| el.contains("text-anchor=\"middle\""))
        .filter_map(|el| el.rsplit('>').next())
        .filter_map(|t| t.trim().replace('\u{2212}', "-").parse::<f64>().ok())
        .collect()
}

#[test]
fn the_step_plot_is_zoomed_with_its_band_limits_and_marks() {
    let r = run();
    let c = columns(5000);
    let html = render(&r, &plots(&r, &c));
    let steps = figures(&html, "step");
    assert_eq!(steps.len(), 2, "one per case");
    let step = steps[0];
    // The band and the scenario's overshoot limit as labelled lines, the rise marks where the
    // measured line crosses 10 % and 90 %, the settling mark from the trial's metric.
    for label in [
        "+5 % band",
        "−5 % band",
        "overshoot limit 5 %",
        "10 %",
        "90 %",
        "settled 0.4 s",
    ] {
        assert!(step.contains(label), "{label}");
    }
    assert!(step.contains("Rise time (10 % → 90 %) 0.2 s."));
    assert!(step.contains("Overshoot 3.1 % (limit 5 %)."));
    // Zoomed: the time axis spans the transient (4 × the settling time after the 1 s step),
    // not the 5 s trial, which the whole-trial plot still shows.
    let ticks = time_ticks(step);
    assert!(!ticks.is_empty());
    assert!(ticks.iter().all(|t| (0.8..2.7).contains(t)), "{ticks:?}");
    let whole = time_ticks(figures(&html, "angle")[0]);
    assert!(whole.iter().any(|t| *t >= 4.0), "{whole:?}");
}

#[test]
fn events_are_marked_on_the_time_axis_of_their_trial_only() {
    let r = run();
    let c = columns(5000);
    let html = render(&r, &plots(&r, &c));
    let [first, second] = figures(&html, "angle")[..] else {
        panic!("one whole-trial plot per case");
    };
    // Case 0's trial 0 had a bus fault at 1.235 s and an end stop at 2.5 s.
    assert!(
        first.contains(">\n bus_fault\n</text>"),
        "labelled on the plot"
    );
    assert!(first.contains(">\n end_stop\n</text>"));
    assert!(first.contains("Events marked: bus_fault at 1.235 s, end_stop at 2.5 s."));
    // Case 1's had none.
    assert!(!second.contains("bus_fault") && !second.contains("Events marked"));
    // The bus load plot of every trial carries them too.
    let bus = figures(&html, "bus_load");
    assert_eq!(bus.len(), 2);
    assert!(bus[0].contains("Events marked: bus_fault"));
}

#[test]
fn limit_lines_are_drawn_or_named_when_beyond_the_axis() {
    let r = run();
    let c = columns(5000);
    let html = render(&r, &plots(&r, &c));
    let cmd = figures(&html, "command")[0];
    assert!(
        cmd.contains(">\n clamp +40 \n</text>"),
        "drawn and labelled"
    );
    assert!(!cmd.contains(">\n far away \n</text>"), "not drawn");
    assert!(cmd.contains("Beyond the axis"), "{cmd}");
    assert!(cmd.contains(": far away."));
    // The far line does not squash the axis: no tick below -1000.
    assert!(svg_numbers(cmd).iter().all(|v| *v > -1000.0));
}

#[test]
fn every_case_is_overlaid_in_one_plot() {
    let r = run();
    let c = columns(5000);
    let html = render(&r, &plots(&r, &c));
    let [overlay] = figures(&html, "cases")[..] else {
        panic!("one overlay");
    };
    let legend = &overlay[..overlay.find("</figcaption>").expect("a caption")];
    assert!(legend.contains(&escape(NASTY)) && legend.contains("Kp=6 Ki=0.5"));
    assert!(legend.contains(">reference</span>"));
    // One case alone has nothing to overlay.
    let mut one = run();
    one.cases.truncate(1);
    let html = render(&one, &plots(&one, &c));
    assert!(figures(&html, "cases").is_empty());
}

#[test]
fn a_reference_that_is_not_a_step_gets_no_step_plots() {
    // A triangle-like ramp: the step and settle windows have nothing to zoom on.
    let r = run();
    let mut c = columns(5000);
    c.reference = c.t.iter().map(|t| 20.0 * t).collect();
    let html = render(&r, &plots(&r, &c));
    assert!(figures(&html, "step").is_empty());
    assert_eq!(figures(&html, "angle").len(), 2, "the whole trial still");
    // The overlay falls back to the whole trial.
    let ticks = time_ticks(figures(&html, "cases")[0]);
    assert!(ticks.iter().any(|t| *t >= 4.0), "{ticks:?}");
}
