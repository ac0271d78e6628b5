//! What a fit writes: the calibration file (a `[plant_params]` overlay with its provenance) and
//! the report on the terminal.

use super::objective::Outcome;
use super::spec::{FitSpec, PASS_VARIATION};
use super::{FitReport, SetReport, Verdict};
use std::fmt::Write;

/// A float as TOML writes it (always with a decimal point or exponent).
fn toml_float(x: f64) -> String {
    toml::Value::Float(x).to_string()
}

/// A string as a TOML basic string.
/// A TOML key: bare where it can be, else quoted (`"loop_period.pass_variation_max_s"`).
fn toml_key(k: &str) -> String {
    if !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        k.to_string()
    } else {
        toml_str(k)
    }
}

fn toml_str(s: &str) -> String {
    toml::Value::String(s.into()).to_string()
}

/// Cells within / near / off of a summary outcome.
pub fn verdict_counts(o: &Outcome) -> Option<[usize; 3]> {
    let Outcome::Summary(cells) = o else {
        return None;
    };
    Some(Verdict::tally(cells.iter().map(|c| {
        Verdict::of(c.model, c.published, c.sd, c.decimals)
    })))
}

fn set_lines(out: &mut String, table: &str, sets: &[SetReport]) {
    for s in sets {
        let _ = writeln!(out, "\n[[{table}]]");
        let _ = writeln!(out, "label = {}", toml_str(&s.label));
        let _ = writeln!(out, "file = {}", toml_str(&s.file));
        if !s.seeds.is_empty() {
            let seeds: Vec<String> = s.seeds.iter().map(u64::to_string).collect();
            let _ = writeln!(out, "seeds = [{}]", seeds.join(", "));
        }
        let _ = writeln!(out, "cost_before = {}", toml_float(s.before.cost()));
        let _ = writeln!(out, "cost_after = {}", toml_float(s.after.cost()));
        if let Some([w, n, o]) = verdict_counts(&s.after) {
            let _ = writeln!(out, "cells_within = {w}\ncells_near = {n}\ncells_off = {o}");
        }
        if let Outcome::Recording(chs) = &s.after {
            for c in chs {
                let _ = writeln!(
                    out,
                    "{}_nrmse = {}\n{}_vaf = {}",
                    c.name,
                    toml_float(c.nrmse()),
                    c.name,
                    toml_float(c.vaf())
                );
            }
        }
    }
}

/// The calibration file's text. `fit_file` is the fit file as the calibration names it: relative
/// to the calibration's own directory where it can be (`hilbench tables` follows it to tell
/// which published figures were fitted and which held out).
pub fn calibration_file(
    spec: &FitSpec,
    report: &FitReport,
    command: &str,
    fit_file: &str,
) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# Written by `{command}`. Do not edit the values by hand: change the fit file and run it\n\
         # again. A scenario takes these values with `calibration = \"<this file>\"`; its own\n\
         # [plant_params] win over them."
    );
    if !spec.description.is_empty() {
        let _ = writeln!(out, "#\n# {}", spec.description);
    }
    let _ = writeln!(out, "\n[plant_params]");
    for (f, x) in spec.free.iter().zip(&report.values) {
        if f.name != PASS_VARIATION {
            let _ = writeln!(out, "{} = {}", f.name, toml_float(*x));
        }
    }
    for (f, x) in spec.free.iter().zip(&report.values) {
        if f.name == PASS_VARIATION {
            let _ = writeln!(
                out,
                "\n# The controller's loop (000 Figure 46); a scenario's own [loop_period]\n\
                 # pass_variation wins over it.\n[loop_period]\n\
                 pass_variation = {{ kind = \"uniform\", max_s = {} }}",
                toml_float(*x)
            );
        }
    }
    let _ = writeln!(out, "\n# The bounds searched, [min, max].\n[bounds]");
    for f in &spec.free {
        let _ = writeln!(
            out,
            "{} = [{}, {}]",
            toml_key(&f.name),
            toml_float(f.min),
            toml_float(f.max)
        );
    }
    let _ = writeln!(
        out,
        "\n# One standard deviation of each estimate, in the parameter's unit, from the residuals'\n\
         # Jacobian at the fitted values (inf: the data do not determine it), and why not where so.\n\
         [confidence]"
    );
    let warnings = report.warnings(spec);
    for (f, s) in spec.free.iter().zip(&report.sensitivity) {
        let sd = s.sd_unit * (f.max - f.min);
        let _ = writeln!(
            out,
            "{} = {}",
            toml_key(&format!("{}_sd", f.name)),
            toml_float(sd)
        );
    }
    for (name, w) in &warnings {
        let _ = writeln!(
            out,
            "{} = {}",
            toml_key(&format!("{name}_warning")),
            toml_str(w)
        );
    }
    let (cb, ca) = report.fit_cost();
    let (vb, va) = report.validation_cost();
    let _ = writeln!(out, "\n[calibration]");
    let _ = writeln!(out, "fit_file = {}", toml_str(fit_file));
    let _ = writeln!(
        out,
        "start = [{}]",
        spec.free
            .iter()
            .map(|f| toml_float(f.start))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(out, "evaluations = {}", report.evaluations);
    let _ = writeln!(
        out,
        "sensitivity_evaluations = {}",
        report.sensitivity_evaluations
    );
    let _ = writeln!(out, "fit_cost_before = {}", toml_float(cb));
    let _ = writeln!(out, "fit_cost_after = {}", toml_float(ca));
    let _ = writeln!(out, "validation_cost_before = {}", toml_float(vb));
    let _ = writeln!(out, "validation_cost_after = {}", toml_float(va));
    let _ = writeln!(
        out,
        "\n# The data fitted on (scenario, file) and held out, with each one's cost (sum of squared\n\
         # residuals in units of the data's spread) and, for summary tables, how many published\n\
         # cells the fitted model is within one SD of (with no SD: the same figure at the table's\n\
         # printed precision), within 2 SD (or a factor of 2), or off."
    );
    set_lines(&mut out, "fitted_on", &report.fit);
    set_lines(&mut out, "validated_on", &report.validate);
    out
}

fn fmt(x: Option<f64>) -> String {
    match x {
        Some(v) if v.is_finite() => format!("{v:.4}"),
        _ => "n/a".into(),
    }
}

fn set_report(out: &mut String, role: &str, s: &SetReport, verbose: bool) {
    let seeds = match s.seeds.len() {
        0 => String::new(),
        n => format!(", each figure the mean over {n} seeds"),
    };
    let _ = writeln!(
        out,
        "  {role}: {} ({}{seeds}): cost {:.3} -> {:.3}",
        s.label,
        s.file,
        s.before.cost(),
        s.after.cost()
    );
    match (&s.before, &s.after) {
        (Outcome::Summary(b), Outcome::Summary(a)) => {
            if let Some(c) = a.iter().find(|c| c.failed.is_some()) {
                let n = a.iter().filter(|c| c.failed.is_some()).count();
                let _ = writeln!(
                    out,
                    "    {n} figure(s) missing: at the fitted values case `{}` does not run: {}",
                    c.case,
                    c.failed.as_deref().unwrap_or("")
                );
            }
            if let (Some([bw, bn, bo]), Some([w, n, o])) =
                (verdict_counts(&s.before), verdict_counts(&s.after))
            {
                let _ = writeln!(
                    out,
                    "    cells within/near/off: {bw}/{bn}/{bo} -> {w}/{n}/{o}"
                );
            }
            if verbose {
                let _ = writeln!(
                    out,
                    "    {:<22} {:<26} {:>18} {:>10} {:>10}  verdict",
                    "case", "metric", "published", "before", "after"
                );
                for (cb, ca) in b.iter().zip(a) {
                    let publ = match ca.sd {
                        Some(sd) => format!("{:.4}±{:.4}", ca.published, sd),
                        None => format!("{:.4}", ca.published),
                    };
                    let _ = writeln!(
                        out,
                        "    {:<22} {:<26} {:>18} {:>10} {:>10}  {}",
                        ca.case,
                        ca.metric,
                        publ,
                        fmt(cb.model),
                        fmt(ca.model),
                        Verdict::of(ca.model, ca.published, ca.sd, ca.decimals).as_str()
                    );
                }
            }
        }
        (Outcome::Recording(b), Outcome::Recording(a)) => {
            for (cb, ca) in b.iter().zip(a) {
                let _ = writeln!(
                    out,
                    "    {}: NRMSE {:.4} -> {:.4}, VAF {:.2} % -> {:.2} %",
                    ca.name,
                    cb.nrmse(),
                    ca.nrmse(),
                    100.0 * cb.vaf(),
                    100.0 * ca.vaf()
                );
            }
        }
        _ => {}
    }
}

/// The terminal report.
pub fn text_report(spec: &FitSpec, report: &FitReport, verbose: bool) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "fit: {}", spec.file);
    if !spec.description.is_empty() {
        let _ = writeln!(out, "  {}", spec.description);
    }
    let w = spec
        .free
        .iter()
        .map(|f| f.name.chars().count())
        .max()
        .unwrap_or(0)
        .max(22);
    let _ = writeln!(
        out,
        "\n  {:<w$} {:>14} {:>12} {:>12} {:>12}",
        "parameter", "bounds", "start", "fitted", "±1 SD"
    );
    for (f, (x, s)) in spec
        .free
        .iter()
        .zip(report.values.iter().zip(&report.sensitivity))
    {
        let sd = s.sd_unit * (f.max - f.min);
        let _ = writeln!(
            out,
            "  {:<w$} {:>14} {:>12.5} {:>12.5} {:>12}",
            f.name,
            format!("[{}, {}]", f.min, f.max),
            f.start,
            x,
            if sd.is_finite() {
                format!("{sd:.4}")
            } else {
                "inf".into()
            }
        );
    }
    let (cb, ca) = report.fit_cost();
    let (vb, va) = report.validation_cost();
    let _ = writeln!(
        out,
        "\n  {} simulations of the fit data in the search, {} for the sensitivities",
        report.evaluations, report.sensitivity_evaluations
    );
    let _ = writeln!(
        out,
        "  fit cost {cb:.3} -> {ca:.3}; validation cost {vb:.3} -> {va:.3}\n"
    );
    for s in &report.fit {
        set_report(&mut out, "fitted on", s, verbose);
    }
    for s in &report.validate {
        set_report(&mut out, "validated on", s, verbose);
    }
    let warnings = report.warnings(spec);
    if !warnings.is_empty() {
        let _ = writeln!(out);
        for (name, w) in warnings {
            let _ = writeln!(out, "warning: {name}: {w}");
        }
    }
    out
}

/// The `--html` page.
pub fn html_page(spec: &FitSpec, report: &FitReport) -> String {
    use hilbench_reports::fit_page::{self, Param, Set};
    let params: Vec<Param> = spec
        .free
        .iter()
        .zip(report.values.iter().zip(&report.sensitivity))
        .map(|(f, (x, s))| Param {
            name: f.name.clone(),
            bounds: (f.min, f.max),
            start: f.start,
            fitted: *x,
            sd: s.sd_unit * (f.max - f.min),
        })
        .collect();
    let warnings: Vec<String> = report
        .warnings(spec)
        .into_iter()
        .map(|(n, w)| format!("{n}: {w}"))
        .collect();
    fn set<'a>(s: &'a SetReport, role: &'static str) -> hilbench_reports::fit_page::Set<'a> {
        use hilbench_reports::fit_page::{Cell, Channel, Set};
        let mut cells = Vec::new();
        let mut channels = Vec::new();
        match (&s.before, &s.after) {
            (Outcome::Summary(b), Outcome::Summary(a)) => {
                for (cb, ca) in b.iter().zip(a) {
                    cells.push(Cell {
                        case: ca.case.clone(),
                        metric: ca.metric.clone(),
                        published: (ca.published, ca.sd),
                        before: cb.model,
                        after: ca.model,
                        verdict: Verdict::of(ca.model, ca.published, ca.sd, ca.decimals).as_str(),
                    });
                }
            }
            (Outcome::Recording(b), Outcome::Recording(a)) => {
                for (cb, ca) in b.iter().zip(a) {
                    channels.push(Channel {
                        name: &ca.name,
                        t_s: &ca.t_s,
                        measured: &ca.measured,
                        before: &cb.simulated,
                        after: &ca.simulated,
                    });
                }
            }
            _ => {}
        }
        Set {
            label: format!("{} ({})", s.label, s.file),
            role,
            cost: (s.before.cost(), s.after.cost()),
            cells,
            channels,
        }
    }
    let sets: Vec<Set<'_>> = report
        .fit
        .iter()
        .map(|s| set(s, "fitted on"))
        .chain(report.validate.iter().map(|s| set(s, "held out")))
        .collect();
    fit_page::render(
        &format!("hilbench fit: {}", spec.file),
        &params,
        &warnings,
        &sets,
    )
}
