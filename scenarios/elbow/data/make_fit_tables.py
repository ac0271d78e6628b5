#!/usr/bin/env python3
"""Writes data/fit/*.csv: 000 Appendix B (data/000_appendix_b.csv) split per scenario in the
summary-table format `hilbench fit` reads (case parameters, metric, mean, sd), keeping only the
variables each scenario grades. Run from scenarios/elbow: python3 data/make_fit_tables.py

Appendix B's columns map to the grader's metrics: avg_error -> <var>.mean_error, error_sd ->
<var>.error_sd, avg_precision -> <var>.precision, max_error -> <var>.max_abs_error, avg_lag_s ->
<var>.lag_s. The thesis prints one figure per cell (the mean of its 3 trials) and no SD.
"""
import csv
import glob
import tomllib

COLUMNS = {
    "avg_error": "mean_error",
    "error_sd": "error_sd",
    "avg_precision": "precision",
    "max_error": "max_abs_error",
    "avg_lag_s": "lag_s",
}

rows = list(csv.DictReader(open("data/000_appendix_b.csv")))

# Scenarios whose fit holds out columns (cases) rather than a whole table: every graded table's
# rows of these cases go to <scenario>.held_out.csv, the rest to <scenario>.fit.csv.
# tables1_2_fe_only: Tables 1 and 2 are two channels of the same 21 trials; the fit needs both
# (the pass variation shows in Table 1's F/E precision, the triceps spring in Table 2's triceps
# error), so the trials at 6, 10 and 14 lb are held out instead: runs the fit did not see.
HELD_OUT_CASES = {"tables1_2_fe_only": {"6", "10", "14"}}


def match(text, value):
    """The CSV's condition value is the scenario's `[table] value` (a number or a name)."""
    try:
        return float(text) == float(value)
    except ValueError:
        return text == str(value)


def write(name, tables, path, params, out):
    """Writes data/fit/<name>.csv; `tables` names what it holds ("Table 3")."""
    with open(f"data/fit/{name}.csv", "w", newline="") as f:
        f.write(f"# 000 Appendix B {tables} for {path}: written by data/make_fit_tables.py\n")
        f.write("# from data/000_appendix_b.csv. One figure per cell (mean of 3 trials), no SD.\n")
        w = csv.writer(f, lineterminator="\n")
        w.writerow(params + ["metric", "mean", "sd"])
        w.writerows(out)


for path in sorted(glob.glob("table*.toml")):
    sc = tomllib.load(open(path, "rb"))
    table = sc.get("table")
    if not table:
        continue
    # A channel with its own `table` id (tables1_2_fe_only: the triceps channel is Table 2) is
    # written to its own file, <scenario>.table<id>.csv, so that a fit can hold it out.
    graded = {}
    for c in sc.get("grading", {}).get("channels", []):
        graded[c["name"]] = str(c.get("table", table["id"]))
    param = table.get("param")
    name = path.removesuffix(".toml")
    held_out = HELD_OUT_CASES.get(name)
    split = {"fit": [], "held_out": []}
    for table_id in sorted(set(graded.values())):
        mine = [r for r in rows if r["table"] == table_id]
        if "value" in table:
            # One case: the scenario's condition value selects the column.
            v = table["value"]
            mine = [r for r in mine if match(r["condition_value"], v)]
            params = []
        else:
            params = [param]
        out = []
        for r in mine:
            if graded.get(r["controlled_variable"]) != table_id:
                continue
            for col, metric in COLUMNS.items():
                if r.get(col, "") == "":
                    continue
                case = [r["condition_value"]] if params else []
                out.append(case + [f"{r['controlled_variable']}.{metric}", r[col], ""])
        if not out:
            continue
        if held_out is not None:
            for row in out:
                split["held_out" if row[0] in held_out else "fit"].append(row)
            continue
        own = table_id != str(table["id"])
        write(f"{name}.table{table_id}" if own else name, f"Table {table_id}", path, params, out)
    if held_out is not None:
        ids = " and ".join(sorted(set(graded.values())))
        cases = ", ".join(sorted(held_out, key=float))
        for part, out in split.items():
            which = f"without the cases {cases}" if part == "fit" else f"the cases {cases}"
            write(f"{name}.{part}", f"Tables {ids} ({which})", path, [param], out)
