//! The scenario as TOML: the table written back in a scenario file's usual order, its relative
//! file references rebased to the reproducer's directory, and a name safe for a file.

use super::SearchError;
use std::path::{Component, Path, PathBuf};

/// The table at top-level key `key`, created if absent (replaced if not a table).
pub(super) fn table_at<'a>(t: &'a mut toml::Table, key: &str) -> &'a mut toml::Table {
    let v = t
        .entry(key)
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if !v.is_table() {
        *v = toml::Value::Table(toml::Table::new());
    }
    match v {
        toml::Value::Table(t) => t,
        _ => unreachable!("just made a table"),
    }
}

/// Top-level keys in the order a scenario file is usually written; others follow, sorted.
const ORDER: &[&str] = &[
    "name",
    "description",
    "plant",
    "calibration",
    "duration_s",
    "trials",
    "seed",
    "trace_period_s",
    "reference",
    "dut",
    "plant_params",
    "loop_period",
    "bus",
    "watchdog",
    "grading",
    "compare",
];

/// The scenario table as TOML: plain keys first, then tables, each group in [`ORDER`].
pub(super) fn render(t: &toml::Table) -> Result<String, SearchError> {
    let is_section = |v: &toml::Value| match v {
        toml::Value::Table(_) => true,
        toml::Value::Array(a) => !a.is_empty() && a.iter().all(toml::Value::is_table),
        _ => false,
    };
    let mut keys: Vec<&String> = t.keys().collect();
    let rank = |k: &str| ORDER.iter().position(|o| *o == k).unwrap_or(ORDER.len());
    keys.sort_by(|a, b| rank(a).cmp(&rank(b)).then(a.cmp(b)));
    let mut plain = toml::Table::new();
    let mut out = String::new();
    // A Table serialises its plain keys in its (sorted) order; emit them one by one instead.
    for k in keys.iter().filter(|k| !is_section(&t[k.as_str()])) {
        plain.clear();
        plain.insert((*k).clone(), t[k.as_str()].clone());
        out.push_str(&ser(&plain)?);
    }
    for k in keys.iter().filter(|k| is_section(&t[k.as_str()])) {
        plain.clear();
        plain.insert((*k).clone(), t[k.as_str()].clone());
        out.push('\n');
        out.push_str(&ser(&plain)?);
    }
    Ok(out)
}

fn ser(t: &toml::Table) -> Result<String, SearchError> {
    toml::to_string(t).map_err(|e| SearchError::Invalid(format!("cannot write TOML: {e}")))
}

/// Rewrites the scenario's relative file references (`bus.dbc`, a trace reference's `file`,
/// the `[references]`' trace files too, `compare.file`, `calibration`, `table.published`) from
/// `from` (the scenario's directory) to `to` (the reproducer's).
pub(super) fn rebase_paths(t: &mut toml::Table, from: &Path, to: &Path) {
    let fix = |v: Option<&mut toml::Value>| {
        if let Some(toml::Value::String(s)) = v {
            *s = rebase(s, from, to);
        }
    };
    let is_trace = |r: &toml::Table| r.get("kind").and_then(toml::Value::as_str) == Some("trace");
    if let Some(toml::Value::Table(r)) = t.get_mut("reference") {
        if is_trace(r) {
            fix(r.get_mut("file"));
        }
    }
    if let Some(toml::Value::Table(refs)) = t.get_mut("references") {
        for (_, r) in refs.iter_mut() {
            if let toml::Value::Table(r) = r {
                if is_trace(r) {
                    fix(r.get_mut("file"));
                }
            }
        }
    }
    for (table, key) in [("bus", "dbc"), ("compare", "file"), ("table", "published")] {
        if let Some(toml::Value::Table(x)) = t.get_mut(table) {
            fix(x.get_mut(key));
        }
    }
    fix(t.get_mut("calibration"));
}

/// `rel` (relative to `from`) as a path relative to `to`; unchanged if absolute, or if either
/// directory cannot be resolved (validation then names the file).
fn rebase(rel: &str, from: &Path, to: &Path) -> String {
    if Path::new(rel).is_absolute() {
        return rel.to_string();
    }
    let (Ok(target), Ok(base)) = (from.join(rel).canonicalize(), to.canonicalize()) else {
        return rel.to_string();
    };
    let t: Vec<Component> = target.components().collect();
    let b: Vec<Component> = base.components().collect();
    let common = t.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let mut out = PathBuf::new();
    for _ in common..b.len() {
        out.push("..");
    }
    for c in &t[common..] {
        out.push(c.as_os_str());
    }
    out.to_string_lossy().into_owned()
}

/// `name` with everything but ASCII letters, digits, `-`, `_` and `.` replaced by `_`: a file
/// name that cannot leave its directory (no `/`, no `\\`).
pub fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rebase_walks_up_and_down() {
        let tmp = std::env::temp_dir().join(format!("hilbench-rebase-{}", std::process::id()));
        let a = tmp.join("a");
        let b = tmp.join("b").join("c");
        std::fs::create_dir_all(&a).expect("dir");
        std::fs::create_dir_all(&b).expect("dir");
        std::fs::write(a.join("x.dbc"), "").expect("file");
        assert_eq!(rebase("x.dbc", &a, &b), "../../a/x.dbc");
        assert_eq!(rebase("x.dbc", &a, &a), "x.dbc");
        assert_eq!(rebase("/abs/x.dbc", &a, &b), "/abs/x.dbc");
        let _ = std::fs::remove_dir_all(&tmp);
    }

    /// Every file a scenario names follows it into the reproducer's directory: a
    /// `[table].published` or a named reference's trace left relative to the old one would
    /// make the reproducer fail to load.
    #[test]
    fn rebase_paths_rewrites_every_file_a_scenario_names() {
        let tmp = std::env::temp_dir().join(format!("hilbench-rebase-all-{}", std::process::id()));
        let a = tmp.join("a");
        let b = tmp.join("b");
        std::fs::create_dir_all(&a).expect("dir");
        std::fs::create_dir_all(&b).expect("dir");
        for f in ["x.dbc", "r.csv", "n.csv", "c.csv", "p.csv", "k.toml"] {
            std::fs::write(a.join(f), "").expect("file");
        }
        let mut t: toml::Table = toml::from_str(
            "calibration = \"k.toml\"\n[bus]\ndbc = \"x.dbc\"\n\
             [reference]\nkind = \"trace\"\nfile = \"r.csv\"\n\
             [references.aux]\nkind = \"trace\"\nfile = \"n.csv\"\n\
             [compare]\nfile = \"c.csv\"\n[table]\npublished = \"p.csv\"\n",
        )
        .expect("toml");
        rebase_paths(&mut t, &a, &b);
        let at = |path: &[&str]| {
            let mut v = t.get(path[0]).expect("key");
            for k in &path[1..] {
                v = v.get(k).expect("key");
            }
            v.as_str().expect("a string").to_string()
        };
        assert_eq!(at(&["calibration"]), "../a/k.toml");
        assert_eq!(at(&["bus", "dbc"]), "../a/x.dbc");
        assert_eq!(at(&["reference", "file"]), "../a/r.csv");
        assert_eq!(at(&["references", "aux", "file"]), "../a/n.csv");
        assert_eq!(at(&["compare", "file"]), "../a/c.csv");
        assert_eq!(at(&["table", "published"]), "../a/p.csv");
        let _ = std::fs::remove_dir_all(&tmp);
    }

    #[test]
    fn render_puts_plain_keys_first_in_file_order() {
        let t: toml::Table = toml::from_str(
            "seed = 1\nname = \"n\"\nplant = \"servo\"\n[reference]\nkind = \"step\"\n[[dut.gains]]\nkp = 1.0\n",
        )
        .expect("toml");
        let text = render(&t).expect("render");
        let name = text.find("name =").expect("name");
        let seed = text.find("seed =").expect("seed");
        let reference = text.find("[reference]").expect("reference");
        assert!(name < seed && seed < reference, "{text}");
        let back: toml::Table = toml::from_str(&text).expect("round trip");
        assert_eq!(back, t);
    }
}
