//! The scorecard of `hilbench tables` for scenarios with a `[compare]` file (003 Tables 8, 10
//! and 11): every published figure beside the model's, its verdict, and its role in the
//! scenario's calibration (fitted on, held out, or not fitted), found by following the
//! scenario's `calibration` to the fit file named in it.

use hilbench_cli::fit::data::Data;
use hilbench_cli::fit::objective::matches;
use hilbench_cli::fit::spec::{Dataset, FitSpec};
use hilbench_core::result::{CaseResult, Comparison, ComparisonRow, Metric, RunResult};
use hilbench_core::scenario::Scenario;
use hilbench_reports::score::Verdict;
use std::fmt::Write as _;

/// A published figure's role in the calibration the scenario runs on.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Role {
    /// The fit saw it.
    Fitted,
    /// Held out to validate the fit.
    HeldOut,
    /// The scenario runs on no calibration, or the fit did not use this figure.
    NotFitted,
}

impl Role {
    /// As printed: `fitted`, `held out`, `not fitted`.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Fitted => "fitted",
            Role::HeldOut => "held out",
            Role::NotFitted => "not fitted",
        }
    }
}

/// The published figures a calibration's fit used, with their role.
#[derive(Debug, Default)]
pub struct Roles {
    rows: Vec<(Vec<Metric>, String, u64, Role)>,
    /// The fit file, for the heading.
    pub fit_file: Option<String>,
    /// The fit file as loaded.
    spec: Option<FitSpec>,
}

impl Roles {
    /// Follows `sc`'s calibration to its fit file; no calibration, no roles.
    pub fn of(sc: &Scenario) -> anyhow::Result<Roles> {
        let Some(cal) = &sc.calibration else {
            return Ok(Roles::default());
        };
        let text = hilbench_core::files::read_text(cal)
            .map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", cal.display()))?;
        let doc: toml::Table =
            toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", cal.display()))?;
        let Some(fit_file) = doc
            .get("calibration")
            .and_then(|c| c.get("fit_file"))
            .and_then(toml::Value::as_str)
        else {
            return Ok(Roles::default());
        };
        let dir = cal.parent().unwrap_or(std::path::Path::new("."));
        let path = if std::path::Path::new(fit_file).is_absolute() || !dir.join(fit_file).exists() {
            std::path::PathBuf::from(fit_file)
        } else {
            dir.join(fit_file)
        };
        let spec = FitSpec::load(&path).map_err(|e| {
            anyhow::anyhow!("{} (the fit of {}): {e}", path.display(), cal.display())
        })?;
        let mut rows = Vec::new();
        for (sets, role) in [(&spec.fit, Role::Fitted), (&spec.validate, Role::HeldOut)] {
            for d in sets.iter().filter(|d| d.scenario.plant == sc.plant) {
                if let Data::Summary(t) = &d.data {
                    for r in &t.rows {
                        rows.push((r.params.clone(), r.metric.clone(), r.mean.to_bits(), role));
                    }
                }
            }
        }
        Ok(Roles {
            rows,
            fit_file: Some(path.display().to_string()),
            spec: Some(spec),
        })
    }

    fn role(&self, params: &[Metric], metric: &str, mean: f64) -> Role {
        self.rows
            .iter()
            .find(|(p, m, v, _)| m == metric && *v == mean.to_bits() && matches(p, params))
            .map_or(Role::NotFitted, |r| r.3)
    }
}

/// The role of a scenario's `channels` in its calibration's fit (000 Appendix B, where a
/// scenario is one table's columns, or two tables' where a channel names its own), as printed:
/// `fitted` when the fit file lists the scenario under `[[fit.data]]` with figures of one of
/// these channels, `held out` likewise under `[[validate]]`, `fitted, <cases> held out` when
/// it is under both (a fit that holds out some of a table's columns, named by their case
/// parameters: `fitted, triceps_load_lbf 6, 10, 14 held out`), else `not fitted`;
/// `None` when it runs on no calibration. With the fit file. A data set that is not a summary
/// table (a recording) counts for every channel.
pub fn scenario_role(sc: &Scenario, channels: &[&str]) -> anyhow::Result<Option<(String, String)>> {
    let roles = Roles::of(sc)?;
    let (Some(fit_file), Some(spec)) = (roles.fit_file, roles.spec) else {
        return Ok(None);
    };
    let dir = std::path::Path::new(&spec.file)
        .parent()
        .unwrap_or(std::path::Path::new("."))
        .to_path_buf();
    let me = std::path::Path::new(&sc.file).canonicalize().ok();
    let mine = |d: &&Dataset| me.is_some() && dir.join(&d.scenario_file).canonicalize().ok() == me;
    let of_channels = |r: &&ComparisonRow| {
        let channel = r
            .metric
            .split_once('.')
            .map_or(r.metric.as_str(), |(c, _)| c);
        channels.contains(&channel)
    };
    let covers = |d: &Dataset| {
        mine(&d)
            && match &d.data {
                Data::Summary(t) => t.rows.iter().any(|r| of_channels(&r)),
                _ => true,
            }
    };
    let role = match (
        spec.fit.iter().any(covers),
        spec.validate.iter().any(covers),
    ) {
        (true, true) => {
            // The held-out cases, by their parameters (`triceps_load_lbf 6, 10, 14`), in the
            // data's order.
            let rows = spec
                .validate
                .iter()
                .filter(mine)
                .filter_map(|d| match &d.data {
                    Data::Summary(t) => Some(t.rows.iter().filter(of_channels)),
                    _ => None,
                })
                .flatten();
            let mut names: Vec<&str> = Vec::new();
            let mut cases: Vec<String> = Vec::new();
            for r in rows {
                let case: Vec<String> = r
                    .params
                    .iter()
                    .map(|p| p.value.map_or("none".to_string(), |x| format!("{x}")))
                    .collect();
                let case = case.join("/");
                if !cases.contains(&case) {
                    cases.push(case);
                }
                for p in &r.params {
                    if !names.contains(&p.name.as_str()) {
                        names.push(&p.name);
                    }
                }
            }
            if cases.is_empty() || names.is_empty() {
                "fitted, some cases held out".to_string()
            } else {
                format!("fitted, {} {} held out", names.join("/"), cases.join(", "))
            }
        }
        (true, false) => Role::Fitted.as_str().to_string(),
        (false, true) => Role::HeldOut.as_str().to_string(),
        (false, false) => Role::NotFitted.as_str().to_string(),
    };
    Ok(Some((role, fit_file)))
}

/// One published figure beside the model's.
#[derive(Clone, Debug)]
pub struct Cell {
    /// Case label.
    pub case: String,
    /// Metric.
    pub metric: String,
    /// The model's mean over its trials, and SD.
    pub model: (Option<f64>, Option<f64>),
    /// Published mean and SD.
    pub published: (f64, Option<f64>),
    /// The verdict.
    pub verdict: Verdict,
    /// Its role in the calibration.
    pub role: Role,
}

/// A scored `[compare]` scenario.
#[derive(Debug)]
pub struct Section {
    /// The compare file's label, e.g. `003 Table 8`.
    pub label: String,
    /// The scenario file.
    pub file: String,
    /// The calibration's fit file, if any.
    pub fit_file: Option<String>,
    /// The cells.
    pub cells: Vec<Cell>,
}

fn model_of(case: &CaseResult, metric: &str) -> (Option<f64>, Option<f64>) {
    if let Some(s) = case.summary.iter().find(|s| s.name == metric) {
        return (s.mean, s.sd);
    }
    (
        case.case_metrics
            .iter()
            .find(|m| m.name == metric)
            .and_then(|m| m.value),
        None,
    )
}

/// Scores `result` against `compare`.
pub fn section(sc: &Scenario, compare: &Comparison, result: &RunResult) -> anyhow::Result<Section> {
    let roles = Roles::of(sc)?;
    let mut cells = Vec::new();
    for row in &compare.rows {
        let Some(case) = result
            .cases
            .iter()
            .find(|c| matches(&row.params, &c.params))
        else {
            continue;
        };
        let model = model_of(case, &row.metric);
        cells.push(Cell {
            case: case.label.clone(),
            metric: row.metric.clone(),
            model,
            published: (row.mean, row.sd),
            verdict: Verdict::of(model.0, row.mean, row.sd, row.mean_decimals),
            role: roles.role(&row.params, &row.metric, row.mean),
        });
    }
    Ok(Section {
        label: compare.label.clone(),
        file: sc.file.clone(),
        fit_file: roles.fit_file,
        cells,
    })
}

fn figure(mean: Option<f64>, sd: Option<f64>) -> String {
    match (mean, sd) {
        (Some(m), Some(s)) => format!("{m:.3} ± {s:.3}"),
        (Some(m), None) => format!("{m:.3}"),
        (None, _) => "—".into(),
    }
}

/// Counts (within, near, off) of the cells with `role`.
pub fn counts(cells: &[Cell], role: Option<Role>) -> [usize; 3] {
    Verdict::tally(
        cells
            .iter()
            .filter(|c| role.is_none_or(|r| c.role == r))
            .map(|c| c.verdict),
    )
}

/// The summary line of a section: every cell, then by role.
pub fn summary(s: &Section) -> String {
    let [w, n, o] = counts(&s.cells, None);
    let mut line = format!("{}: {w} within, {n} near, {o} off", s.label);
    for role in [Role::Fitted, Role::HeldOut, Role::NotFitted] {
        let [w, n, o] = counts(&s.cells, Some(role));
        if w + n + o > 0 {
            let _ = write!(line, "; {}: {w}/{n}/{o}", role.as_str());
        }
    }
    line
}

/// The sections as Markdown.
pub fn markdown(sections: &[Section]) -> String {
    let mut out = String::new();
    for s in sections {
        let _ = writeln!(out, "### {} ({})\n", s.label, s.file);
        match &s.fit_file {
            Some(f) => {
                let _ = writeln!(out, "Calibrated by `hilbench fit {f}`.\n");
            }
            None => {
                let _ = writeln!(out, "On no calibration.\n");
            }
        }
        let _ = writeln!(
            out,
            "| case | metric | model | published | verdict | role |"
        );
        let _ = writeln!(out, "|---|---|---:|---:|---|---|");
        for c in &s.cells {
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {} |",
                c.case,
                c.metric,
                figure(c.model.0, c.model.1),
                figure(Some(c.published.0), c.published.1),
                c.verdict.as_str(),
                c.role.as_str()
            );
        }
        let _ = writeln!(out, "\n**{}** (within/near/off)\n", summary(s));
    }
    if !sections.is_empty() {
        let _ = writeln!(
            out,
            "Verdicts: within the published SD, or, where no SD (or an SD of 0) is published, \
             the same figure at the table's printed precision; near: within 2 SD, or within a \
             factor of 2 where no SD is published; off: neither.\n"
        );
    }
    out
}

/// The sections as CSV: one row per published figure.
pub fn csv(sections: &[Section]) -> String {
    let mut out = String::from(
        "table,scenario,case,metric,model_mean,model_sd,published_mean,published_sd,verdict,role\n",
    );
    let f = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v}"));
    for s in sections {
        for c in &s.cells {
            let _ = writeln!(
                out,
                "\"{}\",\"{}\",\"{}\",{},{},{},{},{},{},{}",
                s.label,
                s.file,
                c.case,
                c.metric,
                f(c.model.0),
                f(c.model.1),
                c.published.0,
                f(c.published.1),
                c.verdict.as_str(),
                c.role.as_str()
            );
        }
    }
    out
}
