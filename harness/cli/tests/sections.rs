//! A scenario's sections that core does not define belong to their owners: the CPM rig's
//! `[panel]` and the tables report's `[table]` are parsed where they are used, and a section
//! nobody owns is refused, naming it.

use hilbench_cli::compose::compose;
use hilbench_core::scenario::Scenario;
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The shipped scenario `rel` (under `scenarios/`) with `edit` applied to its text, loaded
/// from its own directory (so its relative files resolve).
fn load_edited(rel: &str, edit: impl Fn(&str) -> String) -> Scenario {
    let path = repo().join("scenarios").join(rel);
    let text = std::fs::read_to_string(&path).expect("shipped scenario");
    let edited = edit(&text);
    let dir = path.parent().expect("in a directory");
    Scenario::from_toml(&edited, &path.display().to_string(), dir).expect("core accepts it")
}

fn compose_error(sc: Scenario) -> String {
    match compose(sc) {
        Ok(_) => panic!("composed"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn the_cpm_panel_becomes_harness_signals_in_name_order_with_run_last() {
    // The keys given out of order, and the operator pressing run at 2 s.
    let sc = load_edited("cpm/tuned_750.toml", |t| {
        let start = t.find("[panel]").expect("a panel");
        let end = start + t[start..].find("\n[").expect("a table after it");
        format!(
            "{}[panel]\ncycles = 10\nspeed_deg_per_min = 750\nmax_deg = 90\nmin_deg = 30\n\
             run_s = 2.0\n{}",
            &t[..start],
            &t[end..]
        )
    });
    // Core keeps the panel as a section and adds no signal of it.
    assert!(sc.sections.contains_key("panel"));
    assert!(sc
        .harness_signals
        .iter()
        .all(|(n, _)| !n.starts_with("panel_")));
    let c = compose(sc).expect("composes");
    let panel: Vec<(&str, f64, f64)> = c
        .scenario
        .harness_signals
        .iter()
        .filter(|(n, _)| n.starts_with("panel_"))
        .map(|(n, r)| (n.as_str(), r.value(1.99), r.value(2.0)))
        .collect();
    assert_eq!(
        panel,
        [
            ("panel_cycles", 10.0, 10.0),
            ("panel_max_deg", 90.0, 90.0),
            ("panel_min_deg", 30.0, 30.0),
            ("panel_speed_deg_per_min", 750.0, 750.0),
            ("panel_run", 0.0, 1.0),
        ]
    );
}

#[test]
fn a_bad_panel_value_is_named_by_its_field() {
    for (value, allowed) in [
        ("\"fast\"", "a number"),
        ("nan", "a finite number"),
        ("[1]", "a number"),
    ] {
        let sc = load_edited("cpm/tuned_750.toml", |t| {
            let line = t
                .lines()
                .find(|l| l.starts_with("speed_deg_per_min"))
                .expect("a speed");
            t.replacen(line, &format!("speed_deg_per_min = {value}"), 1)
        });
        let m = compose_error(sc);
        assert!(
            m.contains("field `panel.speed_deg_per_min`") && m.contains(allowed),
            "{value}: {m}"
        );
    }
    let sc = load_edited("cpm/tuned_750.toml", |t| {
        t.replacen("[panel]", "[panel]\nrun_s = -1", 1)
    });
    let m = compose_error(sc);
    assert!(
        m.contains("field `panel.run_s`") && m.contains("0..=86400"),
        "{m}"
    );
}

#[test]
fn a_section_its_rig_does_not_own_is_refused_with_what_is_allowed() {
    // A servo has no front panel: its `[panel]` used to be accepted and never read.
    let sc = load_edited("servo/step.toml", |t| format!("{t}\n[panel]\nspeed = 1\n"));
    let m = compose_error(sc);
    assert!(
        m.contains("field `panel`") && m.contains("plant `servo` has no sections of its own"),
        "{m}"
    );
    // A misspelt section gets the nearest name.
    let sc = load_edited("cpm/tuned_750.toml", |t| {
        t.replacen("[panel]", "[pannel]", 1)
    });
    let m = compose_error(sc);
    assert!(m.contains("[pannel] (did you mean \"panel\"?)"), "{m}");
    let sc = load_edited("servo/step.toml", |t| t.replacen("[grading", "[gradng", 1));
    let m = compose_error(sc);
    assert!(m.contains("did you mean \"grading\"?"), "{m}");
}

#[test]
fn the_table_section_is_parsed_by_the_report_and_its_errors_name_the_field() {
    let sc = load_edited("elbow/table3_triceps.toml", |t| t.to_string());
    let c = compose(sc).expect("composes");
    let spec = c.table.expect("a [table]");
    assert_eq!(
        (spec.source.as_str(), spec.id.as_str()),
        ("000 Appendix B", "3")
    );
    assert_eq!(spec.param, "triceps_load_lbf");
    let (path, text) = spec.published.expect("published figures");
    assert!(
        path.ends_with("000_appendix_b.csv") && text.starts_with("table,"),
        "{path}"
    );
    for (edit, expect) in [
        (("id = 3", "id = [3]"), "field `table.id`"),
        (("title = ", "titel = "), "[table]: unknown field `titel`"),
        (
            (
                "published = \"data/000_appendix_b.csv\"",
                "published = \"nope.csv\"",
            ),
            "nope.csv (table.published in",
        ),
    ] {
        let sc = load_edited("elbow/table3_triceps.toml", |t| {
            t.replacen(edit.0, edit.1, 1)
        });
        let m = compose_error(sc);
        assert!(m.contains(expect), "{}: {m}", edit.1);
    }
}
