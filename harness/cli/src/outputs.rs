//! Output paths checked before anything runs (issue 14): each in a directory that exists and
//! can be written, none the same file as another output or as an input. A run that would
//! overwrite its own scenario, or write two outputs to one file, or find only after an hour
//! that its `--json` directory is missing, is refused at the start instead, naming the flags.

use std::path::{Path, PathBuf};

/// What a path names, for comparison: its directory canonicalised, and its file name (the file
/// itself need not exist).
fn identity(p: &Path) -> Option<PathBuf> {
    if let Ok(c) = p.canonicalize() {
        return Some(c);
    }
    let name = p.file_name()?;
    let dir = match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Some(dir.canonicalize().ok()?.join(name))
}

/// Checks `outputs` (flag, path; `-` is stdout and is skipped) against each other and
/// `inputs` (what, path), and that each output's directory exists and is writable.
pub fn check(outputs: &[(&str, &Path)], inputs: &[(&str, &Path)]) -> anyhow::Result<()> {
    let outputs: Vec<(&str, &Path)> = outputs
        .iter()
        .copied()
        .filter(|(_, p)| p.as_os_str() != "-")
        .collect();
    for (flag, p) in &outputs {
        let dir = match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        if !dir.is_dir() {
            anyhow::bail!(
                "{flag} {}: the directory {} does not exist (nothing was run)",
                p.display(),
                dir.display()
            );
        }
        // Writable: a probe file, created and removed at once.
        let probe = dir.join(format!(".hilbench-write-check-{}", std::process::id()));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&probe)
        {
            Ok(_) => {
                let _ = std::fs::remove_file(&probe);
            }
            Err(e) => anyhow::bail!(
                "{flag} {}: cannot write in {}: {e} (nothing was run)",
                p.display(),
                dir.display()
            ),
        }
    }
    let ids: Vec<Option<PathBuf>> = outputs.iter().map(|(_, p)| identity(p)).collect();
    for i in 0..outputs.len() {
        let Some(a) = &ids[i] else { continue };
        for j in i + 1..outputs.len() {
            if ids[j].as_ref() == Some(a) {
                anyhow::bail!(
                    "{} and {} name the same file, {}: one would overwrite the other (nothing was run)",
                    outputs[i].0,
                    outputs[j].0,
                    outputs[i].1.display()
                );
            }
        }
        for (what, input) in inputs {
            if identity(input).as_ref() == Some(a) {
                anyhow::bail!(
                    "{} {} is the {what}: it would be overwritten (nothing was run)",
                    outputs[i].0,
                    outputs[i].1.display()
                );
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_files_missing_directories_and_inputs_are_refused_and_stdout_is_not_a_file() {
        let dir = std::env::temp_dir().join(format!("hilbench-outputs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let scenario = dir.join("s.toml");
        std::fs::write(&scenario, "x").expect("write");
        let a = dir.join("a.json");
        let b = dir.join("./a.json");
        let e = check(&[("--json", &a), ("--csv", &b)], &[]).expect_err("same file");
        assert!(e.to_string().contains("--json and --csv"), "{e}");
        let e = check(&[("--json", &scenario)], &[("scenario", &scenario)]).expect_err("input");
        assert!(e.to_string().contains("is the scenario"), "{e}");
        let missing = dir.join("no/such/x.json");
        let e = check(&[("--json", &missing)], &[]).expect_err("no dir");
        assert!(e.to_string().contains("does not exist"), "{e}");
        let dash = Path::new("-");
        check(
            &[("--json", dash), ("--markdown", dash), ("--csv", &a)],
            &[],
        )
        .expect("fine");
        assert!(!a.exists(), "nothing written by the check");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
