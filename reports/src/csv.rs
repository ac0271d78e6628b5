//! CSV: one row per case and metric with mean, SD and counts (`summary`), and one row per trial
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

fn quote(s: &str) -> String {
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
    "scenario,case,params,metric,mean,sd,n,missing\n"
}

/// `scenario,case,params,metric,mean,sd,n,missing`, then case-level metrics with empty SD.
pub fn summary(run: &RunResult) -> String {
    let mut s = String::from(summary_header());
    for c in &run.cases {
        for m in &c.summary {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{}",
                quote(&run.scenario),
                quote(&c.label),
                quote(&params(c)),
                m.name,
                num(m.mean),
                num(m.sd),
                m.n,
                m.missing
            );
        }
        for m in &c.case_metrics {
            let _ = writeln!(
                s,
                "{},{},{},{},{},,1,0",
                quote(&run.scenario),
                quote(&c.label),
                quote(&params(c)),
                m.name,
                num(m.value)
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
