//! `[table]`: which published table, and which of its columns, a scenario's cases regenerate
//! (`hilbench tables`). A report's section, not core's: [`crate::compose`] parses it, so
//! `validate` and every command that loads a scenario check it.

use hilbench_core::scenario::{Scenario, ScenarioError};
use serde::Deserialize;
use std::path::Path;

/// The section's name.
pub const SECTION: &str = "table";

/// `[table]` as written: which published table, and which of its columns, this scenario's
/// cases regenerate.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTable {
    /// The document, e.g. `000 Appendix B`.
    pub source: String,
    /// The table's number or name in it, e.g. `3`.
    pub id: toml::Value,
    /// Its heading.
    #[serde(default)]
    pub title: String,
    /// What its columns vary, e.g. `triceps_load_lb`.
    pub condition: String,
    /// This scenario's column when it has one case (`-90`, `"20s_period"`); without it, each
    /// case's parameter named `condition` is its column.
    pub value: Option<toml::Value>,
    /// The published figures (CSV in `000_appendix_b.csv`'s format), relative to the scenario.
    pub published: Option<String>,
    /// The case parameter whose value is each case's column, when not named `condition`
    /// (e.g. `triceps_load_lbf` for the condition `triceps_load_lb`).
    pub param: Option<String>,
    /// Headings of the other tables this scenario's channels fill (`table = "2"`), by id.
    #[serde(default)]
    pub titles: std::collections::BTreeMap<String, String>,
}

/// A validated `[table]`.
#[derive(Clone, Debug, PartialEq)]
pub struct TableSpec {
    /// The document.
    pub source: String,
    /// The table's id, as text.
    pub id: String,
    /// Its heading.
    pub title: String,
    /// What its columns vary.
    pub condition: String,
    /// This scenario's column, as text, when fixed.
    pub value: Option<String>,
    /// The published figures: (path as shown, CSV text).
    pub published: Option<(String, String)>,
    /// The case parameter that gives each case's column.
    pub param: String,
    /// Headings of the other tables its channels fill, by id.
    pub titles: Vec<(String, String)>,
}

/// The scenario's `[table]`, validated, with its published figures read (relative to the
/// scenario's directory); `None` without one. Errors name the file and the field.
pub fn parse(sc: &Scenario) -> Result<Option<TableSpec>, ScenarioError> {
    let Some(t) = sc.sections.get(SECTION) else {
        return Ok(None);
    };
    let file = &sc.file;
    let t: RawTable = toml::Value::Table(t.clone())
        .try_into()
        .map_err(|e: toml::de::Error| ScenarioError::Parse {
            file: file.clone(),
            message: format!("[table]: {}", e.message().trim_end()),
        })?;
    let as_text = |field: &str, x: toml::Value| match x {
        toml::Value::String(s) => Ok(s),
        toml::Value::Integer(i) => Ok(i.to_string()),
        toml::Value::Float(f) => Ok(f.to_string()),
        _ => Err(ScenarioError::Invalid {
            file: file.clone(),
            field: field.into(),
            value: "given".into(),
            allowed: "a number or a string".into(),
        }),
    };
    let published = match t.published {
        None => None,
        Some(rel) => {
            // Where the scenario's other files resolve; an embedded scenario has no directory,
            // and its relative path is taken from the working directory.
            let path = match &sc.dir {
                Some(dir) => dir.join(&rel),
                None => Path::new(&rel).to_path_buf(),
            };
            let text =
                hilbench_core::files::read_text(&path).map_err(|source| ScenarioError::Read {
                    file: format!("{} (table.published in {file})", path.display()),
                    source,
                })?;
            Some((path.display().to_string(), text))
        }
    };
    Ok(Some(TableSpec {
        source: t.source,
        id: as_text("table.id", t.id)?,
        title: t.title,
        param: t.param.unwrap_or_else(|| t.condition.clone()),
        titles: t.titles.into_iter().collect(),
        condition: t.condition,
        value: t.value.map(|x| as_text("table.value", x)).transpose()?,
        published,
    }))
}
