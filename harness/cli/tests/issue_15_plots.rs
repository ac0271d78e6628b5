//! Issue 15 item 1: each rig's HTML page draws the plots its own module describes (every line of
//! them recorded, its limit lines and its events marked), `--trace` carries every graded
//! signal, and `hilbench plot` draws the same page after the fact or refuses bad input with an
//! error naming the file.

mod common;
use common::*;

use hilbench_core::plot::RigPlots;
use std::path::Path;
use std::process::Output;

fn report(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        stdout(o),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `hilbench run` with `args`, which must write its outputs (pass or graded failure).
fn run_ok(args: &[&str]) {
    let o = hilbench(args);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", report(&o));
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

/// Every plot `rig` describes is on the page, once per plotted case, with every one of its
/// lines (so every column it names was recorded) and the labels of its limit lines that are in
/// the axis's range; and the bus load is plotted for every case.
fn check_rig_page(html: &str, rig: &RigPlots, cases: usize, what: &str) {
    for spec in rig.plots {
        let figs = figures(html, spec.id);
        assert_eq!(figs.len(), cases, "{what}: plot {}", spec.id);
        for fig in figs {
            let title = hilbench_reports::html::escape(spec.title);
            assert!(fig.contains(&title), "{what}: {title}");
            for line in spec.lines {
                assert!(
                    fig.contains(&format!("data-series=\"{}\"", line.column)),
                    "{what}: plot {} lacks its line {}",
                    spec.id,
                    line.column
                );
            }
            for level in spec.levels {
                let drawn = fig.contains(&format!(">\n {} \n</text>", level.label));
                let named = fig.contains("Beyond the axis") && fig.contains(level.label);
                assert!(drawn || named, "{what}: {} limit {}", spec.id, level.label);
            }
        }
    }
    assert_eq!(figures(html, "bus_load").len(), cases, "{what}: bus load");
    assert_eq!(
        figures(html, "cases").len(),
        usize::from(cases > 1 && rig.overlay.is_some()),
        "{what}: overlay"
    );
}

#[test]
fn each_rigs_page_carries_its_own_plots() {
    let dir = scratch("rigs");
    // The servo: 12 cases, the step zoomed with its band and marks.
    let servo = dir.join("servo.html");
    run_ok(&[
        "run",
        "scenarios/servo/step.toml",
        "--trials",
        "1",
        "-q",
        "--html",
        s(&servo),
    ]);
    let html = std::fs::read_to_string(&servo).expect("servo page");
    check_rig_page(&html, &hilbench_plants::servo::PLOTS, 12, "servo");
    let step = figures(&html, "step")[0];
    for mark in [
        "+5 % band",
        "overshoot limit 5 %",
        "10 %",
        "90 %",
        "settled ",
    ] {
        assert!(step.contains(mark), "servo step: {mark}");
    }

    // The CPM: the knee against the commanded trajectory (not a flat 0), the following error
    // and the motor current with the drive's limits.
    let cpm = dir.join("cpm.html");
    run_ok(&[
        "run",
        "scenarios/cpm/tuned_750.toml",
        "-q",
        "--html",
        s(&cpm),
    ]);
    let html = std::fs::read_to_string(&cpm).expect("cpm page");
    check_rig_page(&html, &hilbench_plants::cpm::PLOTS, 5, "cpm");
    let current = figures(&html, "motor_current")[0];
    assert!(current.contains(">\n continuous 5 A \n</text>"), "drawn");
    let ferr = figures(&html, "following_error")[0];
    assert!(
        ferr.contains("trip +32767"),
        "the trip limit, drawn or named"
    );
}

#[test]
fn the_elbow_page_marks_its_cable_slack_on_the_time_axis() {
    let dir = scratch("elbow");
    let page = dir.join("elbow.html");
    let json = dir.join("elbow.json");
    run_ok(&[
        "run",
        "scenarios/elbow/table5_ps_m60.toml",
        "--trials",
        "1",
        "-q",
        "--html",
        s(&page),
        "--json",
        s(&json),
    ]);
    let html = std::fs::read_to_string(&page).expect("elbow page");
    check_rig_page(&html, &hilbench_plants::elbow::PLOTS, 1, "elbow");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("json");
    let slack: Vec<f64> = r["cases"][0]["trials"][0]["events"]
        .as_array()
        .expect("events")
        .iter()
        .filter(|e| e["kind"] == "cable_slack")
        .map(|e| e["t_s"].as_f64().expect("t_s"))
        .collect();
    assert!(!slack.is_empty(), "this scenario's trial has a cable_slack");
    let first = format!("{:.3}", slack[0]);
    let first = first.trim_end_matches('0').trim_end_matches('.');
    for id in ["fe", "ps", "load_biceps", "positioners", "bus_load"] {
        let fig = figures(&html, id)[0];
        assert!(
            fig.contains(">\n cable_slack\n</text>"),
            "{id}: labelled mark"
        );
        assert!(
            fig.contains(&format!(
                "cable_slack ×{} (first at {first} s)",
                slack.len()
            )) || fig.contains(&format!("cable_slack at {first} s")),
            "{id}: {fig:.0}"
        );
    }
}

#[test]
fn trace_csvs_carry_the_reports_and_the_secondary_references() {
    let dir = scratch("trace");
    let traces = dir.join("traces");
    run_ok(&[
        "run",
        "scenarios/elbow/table5_ps_m60.toml",
        "--trials",
        "1",
        "-q",
        "--trace",
        s(&traces),
    ]);
    let file = std::fs::read_dir(&traces)
        .expect("trace dir")
        .next()
        .expect("a trace")
        .expect("entry")
        .path();
    let text = std::fs::read_to_string(file).expect("csv");
    let header: Vec<&str> = text.lines().next().expect("header").split(',').collect();
    for col in [
        "t_s",
        "reference",
        "fe_sensor_deg",
        "ps_setpoint_deg",
        "report_fe_ref_deg",
        "report_ps_ref_deg",
        "report_biceps_ref_lbf",
        "bus_load_pct",
    ] {
        assert!(header.contains(&col), "{col} in {header:?}");
    }
    // Every row has every column, and the P/S reference the controller reports is the held
    // -60 deg once it runs.
    let ps = header
        .iter()
        .position(|c| *c == "report_ps_ref_deg")
        .expect("column");
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert!(rows.iter().all(|r| r.len() == header.len()));
    let last: f64 = rows.last().expect("rows")[ps].parse().expect("a number");
    assert!((last + 60.0).abs() < 0.01, "{last}");
    let load = header
        .iter()
        .position(|c| *c == "bus_load_pct")
        .expect("bus");
    let loads: Vec<f64> = rows
        .iter()
        .map(|r| r[load].parse().expect("load"))
        .collect();
    assert!(loads.iter().all(|l| (0.0..=100.0).contains(l)));
    assert!(loads.iter().any(|l| *l > 0.0), "the bus carries frames");
}

#[test]
fn plot_of_a_recording_is_the_run_html_of_that_run() {
    let dir = scratch("same");
    let (mcap, html, json) = (dir.join("r.mcap"), dir.join("run.html"), dir.join("r.json"));
    run_ok(&[
        "run",
        "scenarios/elbow/table5_ps_m60.toml",
        "--trials",
        "1",
        "-q",
        "--record",
        s(&mcap),
        "--html",
        s(&html),
        "--json",
        s(&json),
    ]);
    let plotted = dir.join("plotted.html");
    let o = hilbench(&["plot", s(&mcap), "-o", s(&plotted)]);
    assert_eq!(o.status.code(), Some(0), "{}", report(&o));
    let a = std::fs::read_to_string(&html).expect("run page");
    let b = std::fs::read_to_string(&plotted).expect("plot page");
    assert!(a.contains("data-plot=\"load_triceps\""));
    assert!(
        a == b,
        "plot RUN.mcap differs from run --html of the same run"
    );
    // The same from a JSON recording (`--record-format json`, and recordings made before
    // protobuf): its values channels carry `null` where the protobuf ones carry NaN.
    let json_mcap = dir.join("r_json.mcap");
    run_ok(&[
        "run",
        "scenarios/elbow/table5_ps_m60.toml",
        "--trials",
        "1",
        "-q",
        "--record",
        s(&json_mcap),
        "--record-format",
        "json",
    ]);
    let plotted_json = dir.join("plotted_json.html");
    let o = hilbench(&["plot", s(&json_mcap), "-o", s(&plotted_json)]);
    assert_eq!(o.status.code(), Some(0), "{}", report(&o));
    let b_json = std::fs::read_to_string(&plotted_json).expect("plot page");
    assert!(
        a == b_json,
        "plot RUN.mcap of a JSON recording differs from run --html of the same run"
    );

    // From the JSON result: the same tables and events, no plots, and the page says why.
    let from_json = dir.join("json.html");
    let o = hilbench(&["plot", s(&json), "-o", s(&from_json)]);
    assert_eq!(o.status.code(), Some(0), "{}", report(&o));
    let c = std::fs::read_to_string(&from_json).expect("json page");
    let tables = |p: &str| {
        p[p.find("<section id=\"tables\">").expect("tables")..][..p
            .find("<section id=\"plots\">")
            .expect("plots")
            - p.find("<section id=\"tables\">").expect("tables")]
            .to_string()
    };
    assert_eq!(tables(&a), tables(&c));
    assert!(c.contains("No time series were recorded") && !c.contains("<svg"));
}

/// `plot` on `input`: exit 1, the file named, no panic.
fn refused(input: &Path, out: &Path, names: &str, says: &str) {
    let o = hilbench(&["plot", s(input), "-o", s(out)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{}", report(&o));
    assert!(err.contains(names) && err.contains(says), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists(), "no page for bad input");
}

#[test]
fn plot_refuses_bad_input_naming_the_file() {
    let dir = scratch("bad");
    let (mcap, json) = (dir.join("r.mcap"), dir.join("r.json"));
    run_ok(&[
        "run",
        "scenarios/servo/triangle.toml",
        "--trials",
        "1",
        "-q",
        "--record",
        s(&mcap),
        "--json",
        s(&json),
    ]);
    let out = dir.join("page.html");
    // A recording cut short.
    let bytes = std::fs::read(&mcap).expect("mcap");
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).expect("write");
    refused(&cut, &out, "cut.mcap", "truncated");
    // A JSON result of another version, and JSON of another shape.
    let text = std::fs::read_to_string(&json).expect("json");
    let version = format!("\"hilbench_version\": \"{}\"", env!("CARGO_PKG_VERSION"));
    assert!(text.contains(&version), "{text:.200}");
    let old = dir.join("old.json");
    std::fs::write(
        &old,
        text.replace(&version, "\"hilbench_version\": \"0.0.1\""),
    )
    .expect("w");
    refused(&old, &out, "old.json", "written by hilbench 0.0.1");
    let shape = dir.join("shape.json");
    std::fs::write(
        &shape,
        format!(
            "{{\"hilbench_version\": \"{}\", \"cases\": 3}}",
            env!("CARGO_PKG_VERSION")
        ),
    )
    .expect("w");
    refused(&shape, &out, "shape.json", "not a hilbench run result");
    let list = dir.join("list.json");
    std::fs::write(&list, "[1, 2, 3]").expect("w");
    refused(&list, &out, "list.json", "not a hilbench run result");
    refused(
        &dir.join("missing.mcap"),
        &out,
        "missing.mcap",
        "cannot read",
    );
    // An output that cannot be written.
    let o = hilbench(&[
        "plot",
        s(&mcap),
        "-o",
        s(&dir.join("no/such/dir/page.html")),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{}", report(&o));
    assert!(
        err.contains("no/such/dir") && !err.contains("panicked"),
        "{err}"
    );
}
