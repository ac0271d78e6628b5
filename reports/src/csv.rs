//! CSV: one row per case and metric with mean, SD, counts, unit and the published figure
//! (`summary`), and one row per trial
//! and metric (`trials`), for spreadsheets and plotting.

use hilbench_core::result::RunResult;
use std::fmt::Write;

fn params(case: &hilbench_core::result::CaseResult) -> String {
    case.params
        .iter()
        .map(|p| {
            format!(
                "{}={}",
                p.name,
                p.value.map_or(String::new(), |v| v.to_string())
            )
        })
        .collect::<Vec<_>>()
        .join(" ")
}

fn num(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| x.to_string())
}

/// `s` as one CSV field: quoted (RFC 4180) when it holds a comma, a quote or a newline.
pub(crate) fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A suite's summary: [`summary`]'s rows for every run, under one header.
pub fn suite_summary(runs: &[RunResult]) -> String {
    let mut s = String::new();
    for (k, run) in runs.iter().enumerate() {
        let one = summary(run);
        let rows = if k == 0 {
            one.as_str()
        } else {
            one.split_once('\n').map_or("", |(_, rows)| rows)
        };
        s.push_str(rows);
    }
    if s.is_empty() {
        s = summary_header().to_string();
    }
    s
}

fn summary_header() -> &'static str {
    "scenario,case,params,metric,mean,sd,n,missing,unit,published_mean,published_sd,published\n"
}

/// `unit,published_mean,published_sd,published`: the metric's unit and the figure the
/// scenario's comparison prints for this case (empty where it has none).
fn unit_and_published(
    run: &RunResult,
    c: &hilbench_core::result::CaseResult,
    metric: &str,
) -> String {
    let unit = crate::table::unit_of(metric);
    match run.comparison.as_ref().and_then(|cmp| {
        cmp.find(&c.params, metric)
            .map(|r| (r.mean, r.sd, cmp.label.as_str()))
    }) {
        Some((mean, sd, label)) => format!("{unit},{mean},{},{}", num(sd), quote(label)),
        None => format!("{unit},,,"),
    }
}

/// `scenario,case,params,metric,mean,sd,n,missing`, then case-level metrics with empty SD.
pub fn summary(run: &RunResult) -> String {
    let mut s = String::from(summary_header());
    for c in &run.cases {
        for m in &c.summary {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{}",
                quote(&run.scenario),
                quote(&c.label),
                quote(&params(c)),
                m.name,
                num(m.mean),
                num(m.sd),
                m.n,
                m.missing,
                unit_and_published(run, c, &m.name)
            );
        }
        for m in &c.case_metrics {
            let _ = writeln!(
                s,
                "{},{},{},{},{},,1,0,{}",
                quote(&run.scenario),
                quote(&c.label),
                quote(&params(c)),
                m.name,
                num(m.value),
                unit_and_published(run, c, &m.name)
            );
        }
    }
    s
}

/// `scenario,case,trial,seed,metric,value,passed`.
pub fn trials(run: &RunResult) -> String {
    let mut s = String::from("scenario,case,trial,seed,metric,value,passed\n");
    for c in &run.cases {
        for t in &c.trials {
            for m in &t.metrics {
                let _ = writeln!(
                    s,
                    "{},{},{},{},{},{},{}",
                    quote(&run.scenario),
                    quote(&c.label),
                    t.trial,
                    t.seed,
                    m.name,
                    num(m.value),
                    t.passed
                );
            }
        }
    }
    s
}
