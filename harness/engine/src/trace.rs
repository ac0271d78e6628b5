//! The recorded time series of a trial: time, reference, every plant probe, every harness signal,
//! every `report_*` signal of the controller and the bus load, column-wise.

/// The name of the bus-load column ([`Trace::bus_load`]), as `--trace` CSVs and plots name it.
pub const BUS_LOAD_COLUMN: &str = "bus_load_pct";

/// The names of a run's trace columns after `t_s` and `reference`, in column order; the same for
/// every trial of the run.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct TraceColumns {
    /// The plant's probes ([`Trace::probes`]).
    pub probes: Vec<&'static str>,
    /// The scenario's named harness signals ([`Trace::harness`]).
    pub harness: Vec<String>,
    /// The controller's `report_*` signals ([`Trace::reports`]).
    pub reports: Vec<String>,
}

/// Columns of samples taken at the trace period.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// Sample times, s.
    pub t_s: Vec<f64>,
    /// Reference at each sample.
    pub reference: Vec<f64>,
    /// One column per plant probe, in the plant's probe order.
    pub probes: Vec<Vec<f64>>,
    /// One column per named harness signal (second references, front-panel inputs), in the
    /// scenario's order.
    pub harness: Vec<Vec<f64>>,
    /// One column per `report_*` signal of the controller: the last value it reported (NaN
    /// before its first report), in [`crate::binding::Bindings::reports`] order.
    pub reports: Vec<Vec<f64>>,
    /// The bus load at each sample, % of the bus's capacity: the bit time of the frames that
    /// completed in the last [`crate::trial::BUS_LOAD_WINDOW`] (100 ms; less at the start) over
    /// its length, 0 at the first sample. Computed from the simulated bus, so as deterministic
    /// as the rest.
    pub bus_load: Vec<f64>,
}

impl Trace {
    /// An empty trace for `n_probes` probes, with room for `n` samples.
    pub fn with_capacity(n_probes: usize, n: usize) -> Self {
        Trace {
            t_s: Vec::with_capacity(n),
            reference: Vec::with_capacity(n),
            probes: (0..n_probes).map(|_| Vec::with_capacity(n)).collect(),
            harness: Vec::new(),
            reports: Vec::new(),
            bus_load: Vec::with_capacity(n),
        }
    }

    /// Adds `n_harness` harness-signal and `n_reports` report columns, with room for `n` samples.
    pub fn with_extra_columns(mut self, n_harness: usize, n_reports: usize, n: usize) -> Self {
        self.harness = (0..n_harness).map(|_| Vec::with_capacity(n)).collect();
        self.reports = (0..n_reports).map(|_| Vec::with_capacity(n)).collect();
        self
    }

    /// Appends one sample of the harness-signal and report columns.
    pub fn push_extra(&mut self, harness: &[f64], reports: &[f64]) {
        for (col, v) in self.harness.iter_mut().zip(harness) {
            col.push(*v);
        }
        for (col, v) in self.reports.iter_mut().zip(reports) {
            col.push(*v);
        }
    }

    /// Appends one sample of the bus-load column ([`Trace::bus_load`]), %.
    pub fn push_bus_load(&mut self, load_pct: f64) {
        self.bus_load.push(load_pct);
    }

    /// Appends one sample.
    pub fn push(&mut self, t_s: f64, reference: f64, probes: &[f64]) {
        self.t_s.push(t_s);
        self.reference.push(reference);
        for (col, v) in self.probes.iter_mut().zip(probes) {
            col.push(*v);
        }
    }

    /// Samples recorded.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// No samples.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Every column after `t_s` by name, in column order: `reference`, the probes, the
    /// harness signals, the reports, then [`BUS_LOAD_COLUMN`]. A column the trace lacks (fewer
    /// columns than names) is left out.
    pub fn columns<'a>(&'a self, names: &'a TraceColumns) -> Vec<(&'a str, &'a [f64])> {
        let mut out: Vec<(&str, &[f64])> = vec![("reference", &self.reference)];
        out.extend(
            names
                .probes
                .iter()
                .copied()
                .zip(self.probes.iter().map(Vec::as_slice)),
        );
        out.extend(
            names
                .harness
                .iter()
                .map(String::as_str)
                .zip(self.harness.iter().map(Vec::as_slice)),
        );
        out.extend(
            names
                .reports
                .iter()
                .map(String::as_str)
                .zip(self.reports.iter().map(Vec::as_slice)),
        );
        if self.bus_load.len() == self.len() {
            out.push((BUS_LOAD_COLUMN, &self.bus_load));
        }
        out
    }

    /// Writes the trace as CSV: a header of `t_s` and the names of [`Trace::columns`], then one
    /// row per sample. A value not yet known (a report before the controller's first) is `NaN`.
    pub fn write_csv<W: std::io::Write>(
        &self,
        mut w: W,
        names: &TraceColumns,
    ) -> std::io::Result<()> {
        let columns = self.columns(names);
        write!(w, "t_s")?;
        for (n, _) in &columns {
            write!(w, ",{n}")?;
        }
        writeln!(w)?;
        for i in 0..self.len() {
            write!(w, "{}", self.t_s[i])?;
            for (_, col) in &columns {
                match col.get(i) {
                    Some(v) => write!(w, ",{v}")?,
                    None => write!(w, ",")?,
                }
            }
            writeln!(w)?;
        }
        Ok(())
    }
}
