//! `hilbench validate`: load and compose scenario files without running them.

use crate::cli::ValidateArgs;
use crate::Outcome;
use hilbench_cli::compose::compose;
use hilbench_core::scenario::Scenario;

/// Prints `ok FILE` or the error for each file; fails if any file is invalid.
pub fn run(args: ValidateArgs) -> anyhow::Result<Outcome> {
    let mut files = Vec::new();
    for p in &args.paths {
        super::suite::collect(p, &mut files, false)
            .map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", p.display()))?;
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
