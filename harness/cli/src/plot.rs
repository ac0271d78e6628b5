//! The HTML page of a run drawn after the fact (`hilbench plot`), and the plots of a run's page.
//!
//! What each input gives:
//!
//! - **a recording** (`hilbench run --record RUN.mcap`): the same page as `run --html` of that
//!   run, byte for byte — the tables and verdict from the recorded result, and the plots of
//!   each case's first recorded trial from the recorded trace channels (every trace sample of
//!   every trial is recorded, so nothing is missing);
//! - **a JSON result** (`hilbench run --json RESULT.json`): the tables, the verdict, the bus
//!   figures and the events in words, but no plots: the JSON holds no time series (it would be
//!   megabytes), and the page says so.
//!
//! Either must be from this version of hilbench: a result of another version may read
//! differently, so it is refused with the version it names.

use hilbench_core::result::RunResult;
use hilbench_engine::replay::{read_traces, RecordedTraces, ReplayError};
use hilbench_engine::trace::{Trace, TraceColumns};
use hilbench_reports::html::{Series, TrialPlot};
use std::path::{Path, PathBuf};

/// Why `plot` cannot draw a page.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The recording cannot be read (missing, truncated, corrupt, not MCAP).
    #[error(transparent)]
    Recording(#[from] ReplayError),
    /// The file cannot be read.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The JSON is not a run result.
    #[error(
        "{}: not a hilbench run result (as `hilbench run --json` writes): {detail}",
        path.display()
    )]
    NotAResult {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        detail: String,
    },
    /// The result is of another version.
    #[error(
        "{}: written by hilbench {found}; this is hilbench {}: rerun the scenario with this \
         version to plot it",
        path.display(),
        env!("CARGO_PKG_VERSION")
    )]
    OtherVersion {
        /// The file.
        path: PathBuf,
        /// The version it names.
        found: String,
    },
    /// The recording holds no run result (a run that never finished writing it).
    #[error(
        "{}: the recording has no run result (/run/result): the run did not finish writing it",
        path.display()
    )]
    NoResult {
        /// The file.
        path: PathBuf,
    },
}

/// A run to plot: its result and, from a recording, its traces.
#[derive(Debug)]
pub struct Loaded {
    /// The run's result.
    pub result: RunResult,
    /// Every recorded trial's trace (empty for a JSON result).
    pub traces: Vec<RecordedTraces>,
}

/// The run result in `text` (from `path`), checked to be of this version.
fn parse_result(text: &str, path: &Path) -> Result<RunResult, PlotError> {
    let not = |detail: String| PlotError::NotAResult {
        path: path.to_path_buf(),
        detail,
    };
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|e| not(format!("not JSON: {e}")))?;
    let Some(found) = value.get("hilbench_version") else {
        return Err(not("it has no `hilbench_version`".into()));
    };
    let found = found
        .as_str()
        .map_or_else(|| found.to_string(), str::to_string);
    if found != env!("CARGO_PKG_VERSION") {
        return Err(PlotError::OtherVersion {
            path: path.to_path_buf(),
            found,
        });
    }
    serde_json::from_str(text).map_err(|e| not(e.to_string()))
}

/// Reads a recording (a file starting with the MCAP magic) or a JSON result.
pub fn load(path: &Path) -> Result<Loaded, PlotError> {
    let bytes = hilbench_core::files::read_limited(path, hilbench_core::files::MAX_INPUT_BYTES)
        .map_err(|source| PlotError::Read {
            path: path.to_path_buf(),
            source,
        })?;
    if bytes.starts_with(b"\x89MCAP") {
        let run = read_traces(path)?;
        let json = run
            .result_json
            .as_deref()
            .ok_or_else(|| PlotError::NoResult {
                path: path.to_path_buf(),
            })?;
        let result = parse_result(json, path)?;
        return Ok(Loaded {
            result,
            traces: run.trials,
        });
    }
    let text = String::from_utf8(bytes).map_err(|_| PlotError::NotAResult {
        path: path.to_path_buf(),
        detail: "neither an MCAP recording nor UTF-8 JSON".into(),
    })?;
    Ok(Loaded {
        result: parse_result(&text, path)?,
        traces: Vec::new(),
    })
}

/// The plots of a run's page from its kept traces: each case's first trace (trial 0 unless
/// the run was interrupted), every column by name. `labels` are the cases' labels by index.
pub fn trial_plots<'a>(
    labels: &[&'a str],
    traces: &'a [(usize, u32, Trace)],
    columns: &'a TraceColumns,
) -> Vec<TrialPlot<'a>> {
    let mut plots = Vec::new();
    for (case, label) in labels.iter().enumerate() {
        let Some((_, trial, trace)) = traces
            .iter()
            .filter(|(c, _, _)| *c == case)
            .min_by_key(|(_, t, _)| *t)
        else {
            continue;
        };
        plots.push(TrialPlot {
            case: label,
            trial: *trial,
            t_s: &trace.t_s,
            columns: trace
                .columns(columns)
                .into_iter()
                .map(|(name, values)| Series { name, values })
                .collect(),
        });
    }
    plots
}

/// The plots of a loaded run: as [`trial_plots`], from the recorded traces, in the result's
/// case order.
pub fn recorded_plots<'a>(loaded: &'a Loaded) -> Vec<TrialPlot<'a>> {
    let mut plots = Vec::new();
    for case in &loaded.result.cases {
        let Some(tr) = loaded
            .traces
            .iter()
            .filter(|t| t.case == case.label)
            .min_by_key(|t| t.trial)
        else {
            continue;
        };
        // The run's column order: the reference first, as `Trace::columns` has it.
        let mut columns: Vec<Series> = tr
            .columns
            .iter()
            .map(|(name, values)| Series {
                name,
                values: values.as_slice(),
            })
            .collect();
        columns.sort_by_key(|c| c.name != "reference");
        plots.push(TrialPlot {
            case: &case.label,
            trial: tr.trial,
            t_s: &tr.t_s,
            columns,
        });
    }
    plots
}

/// The page of a loaded run.
pub fn page(loaded: &Loaded) -> String {
    hilbench_reports::html::render(
        &loaded.result,
        &recorded_plots(loaded),
        crate::rigs::plots(&loaded.result.plant),
    )
}
