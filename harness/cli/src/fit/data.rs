//! The data a fit reads: summary tables and recordings.

use hilbench_core::can::id_from_raw;
use hilbench_core::result::Comparison;
use hilbench_core::Frame as _;

/// A data file's contents.
#[derive(Clone, Debug)]
pub enum Data {
    /// Published or measured summary figures, mean ± SD per case (`p1,…,metric,mean,sd`).
    Summary(Comparison),
    /// A recording of a rig: commands and measurements over time.
    Recording(Recording),
}

impl Data {
    /// A recording when the first column of the header is `t_s`, otherwise a summary table.
    pub fn parse(text: &str) -> Result<Data, String> {
        let header = hilbench_core::files::csv_reader(text)
            .into_records()
            .find_map(|r| r.ok().filter(|r| !r.iter().all(str::is_empty)))
            .ok_or("empty: no header line")?;
        if header.get(0) == Some("t_s") {
            Recording::parse(text).map(Data::Recording)
        } else {
            Comparison::parse_csv("", text).map(Data::Summary)
        }
    }
}

/// A rig's recording as CSV: `t_s`, then one column per plant input (the command it received
/// at that time, e.g. `servo_write`; an empty cell: no new command) and one per plant probe
/// (what the rig measured at that time, e.g. `shaft_angle_deg`; an empty cell: not measured).
/// Lines starting with `#` are comments. Times increase strictly.
#[derive(Clone, Debug, PartialEq)]
pub struct Recording {
    /// The column names after `t_s`.
    pub columns: Vec<String>,
    /// Sample times, s.
    pub t_s: Vec<f64>,
    /// `values[column][row]`, NaN where the cell is empty.
    pub values: Vec<Vec<f64>>,
}

/// Rows a recording may have (about 2.8 h at 200 Hz).
const MAX_ROWS: usize = 2_000_000;

impl Recording {
    /// Parses the CSV; errors name the line and column.
    pub fn parse(text: &str) -> Result<Recording, String> {
        let mut rd = csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let header = rd.headers().map_err(|e| e.to_string())?.clone();
        if header.get(0) != Some("t_s") {
            return Err("the first column must be `t_s`".into());
        }
        let columns: Vec<String> = header.iter().skip(1).map(str::to_string).collect();
        if columns.is_empty() {
            return Err("no column after `t_s`".into());
        }
        for (i, c) in columns.iter().enumerate() {
            if columns[..i].contains(c) {
                return Err(format!("column `{c}` appears twice"));
            }
        }
        let mut t_s = Vec::new();
        let mut values = vec![Vec::new(); columns.len()];
        for rec in rd.records() {
            let rec = rec.map_err(|e| e.to_string())?;
            let line = rec.position().map_or(0, |p| p.line());
            if t_s.len() >= MAX_ROWS {
                return Err(format!("more than {MAX_ROWS} rows"));
            }
            let t: f64 = rec
                .get(0)
                .unwrap_or("")
                .parse()
                .map_err(|_| format!("line {line}: `t_s` is not a number"))?;
            if !t.is_finite() || t < 0.0 || t_s.last().is_some_and(|&p| t <= p) {
                return Err(format!(
                    "line {line}: t_s = {t}: times must be finite, non-negative and increasing"
                ));
            }
            t_s.push(t);
            for (k, col) in values.iter_mut().enumerate() {
                let cell = rec.get(k + 1).unwrap_or("");
                let x = if cell.is_empty() {
                    f64::NAN
                } else {
                    let x: f64 = cell.parse().map_err(|_| {
                        format!(
                            "line {line}, column `{}`: `{cell}` is not a number",
                            columns[k]
                        )
                    })?;
                    if !x.is_finite() {
                        return Err(format!(
                            "line {line}, column `{}`: {x} is not finite",
                            columns[k]
                        ));
                    }
                    x
                };
                col.push(x);
            }
        }
        if t_s.len() < 2 {
            return Err("fewer than two rows".into());
        }
        Ok(Recording {
            columns,
            t_s,
            values,
        })
    }

    /// The recording as CSV text, in the format [`Recording::parse`] reads.
    pub fn to_csv(&self) -> String {
        let mut out = String::from("t_s");
        for c in &self.columns {
            out.push(',');
            out.push_str(c);
        }
        out.push('\n');
        for (i, t) in self.t_s.iter().enumerate() {
            out.push_str(&format!("{t}"));
            for col in &self.values {
                out.push(',');
                if col[i].is_finite() {
                    out.push_str(&format!("{}", col[i]));
                }
            }
            out.push('\n');
        }
        out
    }
}

/// Timestamps above one day are wall-clock (epoch) times: such a log is made relative to its
/// first frame. Below that they are a run's virtual time (hilbench's own logs) and kept.
const EPOCH_FROM_S: f64 = 86_400.0;

/// The frames of a candump `-L` log (`(SECONDS) IFACE ID#DATA`), of its first interface only:
/// a log of hilbench's holds one interface per trial (`c<case>t<trial>`). Remote frames and
/// CAN FD frames (`##`) are skipped. Errors name the line.
pub fn parse_candump(text: &str) -> Result<Vec<(f64, hilbench_core::CanFrame)>, String> {
    let mut out = Vec::new();
    let mut first_iface: Option<String> = None;
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let bad = |what: &str| format!("line {}: {what}: `{line}`", n + 1);
        let mut parts = line.split_whitespace();
        let (Some(ts), Some(iface), Some(frame)) = (parts.next(), parts.next(), parts.next())
        else {
            return Err(bad("not `(SECONDS) IFACE ID#DATA`"));
        };
        let t: f64 = ts
            .strip_prefix('(')
            .and_then(|s| s.strip_suffix(')'))
            .and_then(|s| s.parse().ok())
            .filter(|t: &f64| t.is_finite() && *t >= 0.0)
            .ok_or_else(|| bad("the timestamp is not `(SECONDS.MICROS)`"))?;
        match &first_iface {
            None => first_iface = Some(iface.to_string()),
            Some(f) if f != iface => continue,
            Some(_) => {}
        }
        let (id_text, data) = frame
            .split_once('#')
            .ok_or_else(|| bad("no `#` between id and data"))?;
        if data.starts_with('#') || data.starts_with('R') {
            continue;
        }
        let raw = u32::from_str_radix(id_text, 16).map_err(|_| bad("the id is not hex"))?;
        let extended = id_text.len() != 3;
        let id = id_from_raw(raw, extended).map_err(|_| {
            bad(if extended {
                "an extended id above 0x1FFFFFFF"
            } else {
                "a standard id above 0x7FF"
            })
        })?;
        // Byte slicing below needs ASCII (a multi-byte character would split mid-char).
        if !data.is_ascii() || data.len() % 2 != 0 || data.len() > 16 {
            return Err(bad("the data is not 0-8 bytes of hex"));
        }
        let bytes = (0..data.len() / 2)
            .map(|i| u8::from_str_radix(&data[2 * i..2 * i + 2], 16))
            .collect::<Result<Vec<u8>, _>>()
            .map_err(|_| bad("the data is not hex"))?;
        let frame = hilbench_core::CanFrame::new(id, &bytes).ok_or_else(|| bad("not a frame"))?;
        out.push((t, frame));
    }
    if let Some(&(t0, _)) = out.first() {
        if t0 > EPOCH_FROM_S {
            out.iter_mut().for_each(|(t, _)| *t -= t0);
        }
    }
    Ok(out)
}

impl Recording {
    /// A recording of the bus: each frame of a message the DBC knows decoded, and each of its
    /// signals whose name `keep` accepts (a plant input or output) made a column; one row per
    /// frame, at the frame's time (frames at the same time share a row).
    pub fn from_frames(
        frames: &[(f64, hilbench_core::CanFrame)],
        dbc: &hilbench_core::dbc::Dbc,
        keep: &dyn Fn(&str) -> bool,
    ) -> Result<Recording, String> {
        let mut columns: Vec<String> = Vec::new();
        let mut t_s: Vec<f64> = Vec::new();
        let mut cells: Vec<Vec<(usize, f64)>> = Vec::new();
        let mut values = Vec::new();
        for (t, frame) in frames {
            let Some(m) = dbc.message_by_id(frame.id()) else {
                continue;
            };
            values.resize(m.signals.len(), 0.0);
            if m.decode(frame, &mut values).is_err() {
                continue;
            }
            let mut row = Vec::new();
            for (s, v) in m.signals.iter().zip(&values) {
                if !keep(&s.name) {
                    continue;
                }
                let k = match columns.iter().position(|c| *c == s.name) {
                    Some(k) => k,
                    None => {
                        columns.push(s.name.clone());
                        columns.len() - 1
                    }
                };
                row.push((k, *v));
            }
            if row.is_empty() {
                continue;
            }
            if t_s.last().is_some_and(|last| *t < *last) {
                return Err(format!("frames out of time order at t = {t} s"));
            }
            if t_s.last() == Some(t) {
                if let Some(last) = cells.last_mut() {
                    last.extend(row);
                }
            } else {
                t_s.push(*t);
                cells.push(row);
            }
            if t_s.len() > MAX_ROWS {
                return Err(format!("more than {MAX_ROWS} frames"));
            }
        }
        if t_s.len() < 2 || columns.is_empty() {
            return Err(
                "fewer than two frames of the plant's messages: does the DBC match the log?".into(),
            );
        }
        let mut out = vec![vec![f64::NAN; t_s.len()]; columns.len()];
        for (row, cs) in cells.iter().enumerate() {
            for (k, v) in cs {
                out[*k][row] = *v;
            }
        }
        Ok(Recording {
            columns,
            t_s,
            values: out,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_recording_round_trips_and_keeps_empty_cells() {
        let text = "# a rig\nt_s,servo_write,shaft_angle_deg\n0,1.5,0\n0.005,,0.25\n0.01,-2,\n";
        let Data::Recording(r) = Data::parse(text).expect("parses") else {
            panic!("not a recording")
        };
        assert_eq!(r.columns, ["servo_write", "shaft_angle_deg"]);
        assert_eq!(r.t_s, [0.0, 0.005, 0.01]);
        assert!(r.values[0][1].is_nan() && r.values[1][2].is_nan());
        assert_eq!(r.values[0][2], -2.0);
        let again = Recording::parse(&r.to_csv()).expect("round trip");
        assert_eq!(again.t_s, r.t_s);
        assert_eq!(again.values[0][0], 1.5);
        assert!(again.values[0][1].is_nan());
    }

    #[test]
    fn bad_recordings_name_the_line_and_column() {
        let e = Recording::parse("t_s,a\n0,1\n0,2\n").expect_err("time not increasing");
        assert!(e.contains("line 3") && e.contains("increasing"), "{e}");
        let e = Recording::parse("t_s,a\n0,1\n1,x\n").expect_err("not a number");
        assert!(e.contains("line 3") && e.contains("`a`"), "{e}");
        let e = Recording::parse("t_s,a,a\n0,1,1\n1,1,1\n").expect_err("duplicate");
        assert!(e.contains("twice"), "{e}");
        let e = Recording::parse("t_s\n0\n1\n").expect_err("no column");
        assert!(e.contains("no column"), "{e}");
    }

    #[test]
    fn candump_lines_that_are_not_hex_are_errors_not_panics() {
        for line in ["(0.1) can0 123#aéb", "(0.1) can0 123#é", "(0.1) can0 1é#00"] {
            let e = parse_candump(line).expect_err(line);
            assert!(e.contains("line 1"), "{e}");
        }
        let f = parse_candump("(0000000000.000100) can0 123#0102\n").expect("parses");
        assert_eq!(f.len(), 1);
        assert!((f[0].0 - 0.0001).abs() < 1e-12);
    }

    #[test]
    fn a_summary_table_is_told_apart_from_a_recording() {
        let Data::Summary(c) =
            Data::parse("kp,ki,metric,mean,sd\n2,0.5,rise_time_s,0.047,0.004\n").expect("parses")
        else {
            panic!("not a summary")
        };
        assert_eq!(c.rows.len(), 1);
        assert_eq!(c.rows[0].metric, "rise_time_s");
    }
}
