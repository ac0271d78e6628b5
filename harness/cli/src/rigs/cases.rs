//! What the rigs share in reading a scenario's cases: a case's label from its `[[dut.gains]]`
//! table, the tables with their `plant` sub-tables split off and merged over
//! `[plant_params]`, and an error named after the entry that caused it.

use super::Files;
use crate::compose::ComposeError;
use hilbench_controllers::DutError;
use hilbench_core::result::Metric;
use hilbench_core::scenario::Scenario;
use hilbench_engine::CaseSpec;
use hilbench_plants::ParamError;

/// The error of case `i`'s merged table (`base` with the entry's `over` on top), named after the
/// entry when the entry is what made it fail: `base` alone parses, or the message names one of
/// `over`'s keys. `base_name` (`plant_params`, `dut.params`) is replaced in the text by
/// `entry` (`dut.gains[i].plant`, `dut.gains[i]`); `None` when the base table is at fault.
pub fn entry_error(
    text: &str,
    over: &toml::Table,
    base_alone_ok: bool,
    base_name: &str,
    entry: &str,
) -> Option<String> {
    let names_a_key = over
        .keys()
        .any(|k| text.contains(&format!("`{k}`")) || text.contains(&format!("{base_name}.{k} ")));
    if over.is_empty() || !(base_alone_ok || names_a_key) {
        return None;
    }
    Some(match text.strip_prefix(base_name) {
        Some(rest) => format!("{entry}{rest}"),
        None => format!("{entry}: {text}"),
    })
}

/// A case's label and parameters from its `[[dut.gains]]` table: `key=value` of every number
/// in it (a `plant` sub-table's too), in the table's order.
pub fn case_of(table: &toml::Table) -> CaseSpec {
    let mut params = Vec::new();
    let mut label = Vec::new();
    let mut visit = |k: &str, v: &toml::Value| {
        let x = match v {
            toml::Value::Integer(i) => Some(*i as f64),
            toml::Value::Float(f) => Some(*f),
            _ => None,
        };
        if let Some(x) = x {
            params.push(Metric::new(k, Some(x)));
            label.push(format!("{k}={x}"));
        } else if let toml::Value::Boolean(b) = v {
            label.push(format!("{k}={b}"));
        }
    };
    for (k, v) in table {
        match v {
            toml::Value::Table(t) if k == "plant" => {
                for (k, v) in t {
                    visit(k, v);
                }
            }
            v => visit(k, v),
        }
    }
    CaseSpec {
        label: if label.is_empty() {
            "defaults".into()
        } else {
            label.join(" ")
        },
        params,
    }
}

/// `base` with `over`'s keys replacing its own.
pub fn merged(base: &toml::Table, over: &toml::Table) -> toml::Table {
    let mut t = base.clone();
    for (k, v) in over {
        t.insert(k.clone(), v.clone());
    }
    t
}

/// One case of a scenario whose `[[dut.gains]]` tables are whole cases (the elbow, the CPM).
#[derive(Debug)]
pub struct CaseTable {
    /// The table as written (for the case's label and parameters).
    pub written: toml::Table,
    /// `[plant_params]` with the table's `plant` sub-table over them.
    pub plant: toml::Table,
    /// The table without its `plant` sub-table: the controller's part.
    pub controller: toml::Table,
}

impl CaseTable {
    /// The entry's `plant` sub-table as written.
    pub fn plant_over(&self) -> toml::Table {
        match self.written.get("plant") {
            Some(toml::Value::Table(t)) => t.clone(),
            _ => toml::Table::new(),
        }
    }

    /// Case `i`'s plant parameters, parsed by `parse` from [`CaseTable::plant`]. An error the
    /// case's own `plant` entry causes is named after it, `dut.gains[i].plant`
    /// ([`entry_error`]); one of `[plant_params]` (`scenario_params`, which `parse` is tried
    /// on alone) is the plant's.
    pub fn plant_params<P>(
        &self,
        i: usize,
        scenario_params: &toml::Table,
        at: &Files<'_>,
        parse: impl Fn(&toml::Table) -> Result<P, ParamError>,
    ) -> Result<P, ComposeError> {
        parse(&self.plant).map_err(|e| {
            let base_ok = parse(scenario_params).is_ok();
            match entry_error(
                &e.to_string(),
                &self.plant_over(),
                base_ok,
                "plant_params",
                &format!("dut.gains[{i}].plant"),
            ) {
                Some(message) => at.in_case(message),
                None => at.plant(e),
            }
        })
    }
}

/// The cases of `sc`, one empty case when it has no `[[dut.gains]]`.
pub fn case_tables(sc: &Scenario) -> Result<Vec<CaseTable>, DutError> {
    let tables: Vec<toml::Table> = if sc.gains.is_empty() {
        vec![toml::Table::new()]
    } else {
        sc.gains.clone()
    };
    tables
        .into_iter()
        .enumerate()
        .map(|(i, written)| {
            let mut t = written.clone();
            let plant_over = match t.remove("plant") {
                None => toml::Table::new(),
                Some(toml::Value::Table(p)) => p,
                Some(_) => {
                    return Err(DutError::Schema {
                        table: format!("dut.gains[{i}].plant"),
                        message: "must be a table of plant parameters".into(),
                    })
                }
            };
            Ok(CaseTable {
                plant: merged(&sc.plant_params, &plant_over),
                controller: t,
                written,
            })
        })
        .collect()
}

/// Keeps only element `i` of `v` (`i` in range).
pub fn keep<T>(v: &mut Vec<T>, i: usize) {
    let x = v.swap_remove(i);
    *v = vec![x];
}

/// `no case 3: the scenario has 2`.
pub fn missing(case: usize, cases: usize) -> String {
    format!("no case {case}: the scenario has {cases}")
}
