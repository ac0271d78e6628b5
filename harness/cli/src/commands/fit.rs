//! `hilbench fit`: estimate plant parameters from data and write a calibration file.

use crate::cli::FitArgs;
use crate::Outcome;
use hilbench_cli::fit::{self, overlay, spec::FitSpec};
use std::io::{IsTerminal, Write};

/// Runs the fit and writes the calibration.
pub fn run(args: FitArgs) -> anyhow::Result<Outcome> {
    let mut spec = FitSpec::load(&args.spec)?;
    if let Some(n) = args.max_evaluations {
        spec.max_evaluations = n;
    }
    let output = args.out.clone().unwrap_or_else(|| spec.output.clone());
    // Refuse an unwritable output before an hour of simulation, not after.
    for out in std::iter::once(&output).chain(args.html.as_ref()) {
        if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
            anyhow::ensure!(
                dir.is_dir(),
                "{}: its directory {} does not exist",
                out.display(),
                dir.display()
            );
        }
    }
    anyhow::ensure!(
        args.html.as_ref() != Some(&output) || super::is_stdout(&output),
        "--html and the calibration would be the same file ({})",
        output.display()
    );
    // `--out -` / `--html -`: that output is stdout, and the report goes to stderr.
    super::take_stdout(
        &[
            ("--out", Some(output.as_path())),
            ("--html", args.html.as_deref()),
        ],
        &[],
    )?;
    let jobs = args.jobs.map_or_else(crate::every_core, |j| j as usize);
    let show = !args.quiet && std::io::stderr().is_terminal();
    let budget = spec.max_evaluations;
    let t0 = std::time::Instant::now();
    let mut progress = |n: u32, best: f64| {
        if show {
            // At most `budget` simulations: the estimate is an upper bound.
            let eta = crate::progress::eta(t0.elapsed(), n as usize, budget as usize);
            eprint!("\r\x1b[Kfit: {n}/{budget} simulations, best cost {best:.4}{eta}");
            let _ = std::io::stderr().flush();
        }
    };
    let report =
        fit::fit(&spec, jobs, &mut progress).map_err(|e| anyhow::anyhow!("{}: {e}", spec.file))?;
    if show {
        eprint!("\r\x1b[K");
    }
    let command = format!("hilbench fit {}", args.spec.display());
    // The fit file as the calibration names it: by its name alone when the two share a
    // directory, otherwise as given on the command line.
    let same_dir = args
        .spec
        .parent()
        .map(std::path::Path::canonicalize)
        .and_then(Result::ok)
        == output
            .parent()
            .map(|d| {
                if d.as_os_str().is_empty() {
                    std::path::Path::new(".")
                } else {
                    d
                }
            })
            .map(std::path::Path::canonicalize)
            .and_then(Result::ok);
    let fit_file = match args.spec.file_name() {
        Some(name) if same_dir => name.to_string_lossy().into_owned(),
        _ => args.spec.display().to_string(),
    };
    let text = overlay::calibration_file(&spec, &report, &command, &fit_file);
    super::write_output(&output, "calibration", &text)?;
    if let Some(page) = &args.html {
        super::write_output(page, "fit page", &overlay::html_page(&spec, &report))?;
    }
    out!("{}", overlay::text_report(&spec, &report, args.verbose));
    let written = if super::is_stdout(&output) {
        "the calibration to standard output".to_string()
    } else {
        output.display().to_string()
    };
    outln!("\nwrote {written} in {:.1} s", t0.elapsed().as_secs_f64());
    Ok(Outcome::Pass)
}
