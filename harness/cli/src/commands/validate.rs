//! `hilbench validate`: load and compose scenario files without running them.

use crate::cli::ValidateArgs;
use crate::Outcome;
use hilbench_cli::compose::compose;
use hilbench_core::scenario::Scenario;
use std::path::{Path, PathBuf};

fn collect(path: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    if path.is_dir() {
        let mut entries: Vec<_> = std::fs::read_dir(path)?.collect::<Result<_, _>>()?;
        entries.sort_by_key(|e| e.path());
        for e in entries {
            let p = e.path();
            // `*.fit.toml` (fit files) and `*.cal.toml` (calibrations) live beside the
            // scenarios they serve but are not scenarios.
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            if name.ends_with(".fit.toml") || name.ends_with(".cal.toml") {
                continue;
            }
            if p.is_dir() || p.extension().is_some_and(|x| x == "toml") {
                collect(&p, out)?;
            }
        }
    } else {
        out.push(path.to_path_buf());
    }
    Ok(())
}

/// Prints `ok FILE` or the error for each file; fails if any file is invalid.
pub fn run(args: ValidateArgs) -> anyhow::Result<Outcome> {
    let mut files = Vec::new();
    for p in &args.paths {
        collect(p, &mut files).map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", p.display()))?;
    }
    let mut bad = 0;
    for f in &files {
        match Scenario::load(f)
            .map_err(anyhow::Error::from)
            .and_then(|s| compose(s).map_err(anyhow::Error::from))
        {
            Ok(c) => outln!(
                "ok      {} ({}, {} case(s))",
                f.display(),
                c.scenario.name,
                c.cases.len()
            ),
            Err(e) => {
                bad += 1;
                outln!("invalid {e}");
            }
        }
    }
    if bad > 0 {
        anyhow::bail!("{bad} of {} scenario file(s) invalid", files.len());
    }
    Ok(Outcome::Pass)
}
