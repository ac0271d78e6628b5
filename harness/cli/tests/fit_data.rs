//! The elbow's fit data (`scenarios/elbow/data/fit/*.csv`) are what
//! `scenarios/elbow/data/make_fit_tables.py` writes from 000 Appendix B, and a fit that holds
//! out cases rather than a table splits them without losing or sharing a cell.

mod common;

use common::{repo, scratch};
use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

fn files(dir: &Path) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .expect("read dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect()
}

#[test]
fn the_committed_fit_data_are_what_the_script_writes() {
    let elbow = repo().join("scenarios/elbow");
    let dir = scratch("fit-data");
    std::fs::create_dir_all(dir.join("data/fit")).expect("mkdir");
    for name in files(&elbow) {
        if name.ends_with(".toml") {
            std::fs::copy(elbow.join(&name), dir.join(&name)).expect("copy scenario");
        }
    }
    for name in ["000_appendix_b.csv", "make_fit_tables.py"] {
        std::fs::copy(elbow.join("data").join(name), dir.join("data").join(name)).expect("copy");
    }
    let out = Command::new("python3")
        .arg("data/make_fit_tables.py")
        .current_dir(&dir)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let written = files(&dir.join("data/fit"));
    let committed = files(&elbow.join("data/fit"));
    assert_eq!(written, committed, "files the script writes vs. committed");
    for name in &written {
        let a = std::fs::read_to_string(dir.join("data/fit").join(name)).expect("written");
        let b = std::fs::read_to_string(elbow.join("data/fit").join(name)).expect("committed");
        assert_eq!(a, b, "data/fit/{name} differs from what the script writes");
    }
}

/// The (case, metric) cells of a fit-data CSV, and its rows' count.
fn cells(path: &Path) -> (BTreeSet<(String, String)>, usize) {
    let text = std::fs::read_to_string(path).expect("csv");
    let rows: Vec<(String, String)> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| {
            let mut f = l.split(',');
            let case = f.next().expect("case").to_string();
            let metric = f.next().expect("metric").to_string();
            (case, metric)
        })
        .collect();
    let n = rows.len();
    (rows.into_iter().collect(), n)
}

#[test]
fn tables_1_and_2_are_split_by_trials_without_losing_a_cell() {
    let fit = repo().join("scenarios/elbow/data/fit");
    let (fitted, n_fitted) = cells(&fit.join("tables1_2_fe_only.fit.csv"));
    let (held, n_held) = cells(&fit.join("tables1_2_fe_only.held_out.csv"));
    assert_eq!(fitted.len(), n_fitted, "a repeated cell in the fit file");
    assert_eq!(held.len(), n_held, "a repeated cell in the held-out file");
    // The held-out trials are the 6, 10 and 14 lb ones, both channels; the rest are fitted.
    let held_cases: BTreeSet<&str> = held.iter().map(|(c, _)| c.as_str()).collect();
    let fitted_cases: BTreeSet<&str> = fitted.iter().map(|(c, _)| c.as_str()).collect();
    assert_eq!(held_cases, BTreeSet::from(["10", "14", "6"]));
    assert_eq!(fitted_cases, BTreeSet::from(["12", "16", "4", "8"]));
    for set in [&fitted, &held] {
        for channel in ["fe_displacement_deg.", "triceps_load_lb."] {
            assert!(set.iter().any(|(_, m)| m.starts_with(channel)), "{channel}");
        }
    }
    // Appendix B gives Tables 1 and 2 four figures per column and channel (no lag): 7 columns,
    // 2 channels, 56 cells, each in exactly one of the two files.
    assert_eq!(n_fitted + n_held, 56);
    assert!(fitted.is_disjoint(&held));
}
