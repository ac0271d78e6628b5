//! `hilbench plot`: a run's HTML page from its recording or its JSON result (see
//! [`hilbench_cli::plot`] for what each gives).

use crate::cli::PlotArgs;
use crate::Outcome;
use std::path::Path;

/// Draws the page; exit 1 (an error naming the file) on an input it cannot read or an output
/// it cannot write.
pub fn run(args: PlotArgs) -> anyhow::Result<Outcome> {
    hilbench_cli::outputs::check(
        &[("--out", &args.out)],
        &[("input", Path::new(&args.input))],
    )?;
    super::take_stdout(&[("--out", Some(args.out.as_path()))], &[])?;
    let loaded = hilbench_cli::plot::load(&args.input)?;
    let page = hilbench_cli::plot::page(&loaded);
    super::write_output(&args.out, "HTML page", &page)?;
    if !super::is_stdout(&args.out) {
        let what = if loaded.traces.is_empty() {
            "no plots: a JSON result holds no time series; plot a recording (run --record) for them"
                .to_string()
        } else {
            format!("plots from {} recorded trial(s)", loaded.traces.len())
        };
        eprintln!("wrote {} ({what})", args.out.display());
    }
    Ok(Outcome::Pass)
}
