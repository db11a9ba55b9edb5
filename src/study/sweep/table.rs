//! A sweep's CSV: the header, one record per run (the point's values, the run's summary or
//! the figure's claims), and reading the rows a resumed sweep has finished already.

use super::*;

impl Grid {
    /// The claim keys of a figure sweep's CSV columns, in the figure's order (none for a
    /// scenario sweep).
    #[must_use]
    pub fn claim_keys(&self) -> Vec<String> {
        match (&self.figure, Limits::paper()) {
            (Some(fig), Ok(lim)) => claims_of(fig, &Metrics::default(), &lim)
                .into_iter()
                .map(|c| c.key)
                .collect(),
            _ => Vec::new(),
        }
    }

    /// The CSV header's fields: `run`, the parameter names, then the summary's columns
    /// ([`CSV_COLUMNS`]) or a figure sweep's claim columns.
    #[must_use]
    pub fn csv_header(&self) -> Vec<String> {
        let mut header = vec!["run".to_string()];
        header.extend(self.params.iter().map(Param::name));
        match &self.figure {
            None => header.extend(CSV_COLUMNS.iter().map(|c| (*c).to_string())),
            Some(_) => {
                header.extend(["claims_held".to_string(), "claims_total".to_string()]);
                header.extend(self.claim_keys());
                header.extend(["runs", "error", "wall_s"].map(String::from));
            }
        }
        header
    }

    /// The fields of `row`'s CSV record, in [`csv_header`](Self::csv_header)'s order.
    #[must_use]
    pub fn csv_fields(&self, row: &SweepRow) -> Vec<String> {
        let mut rec = vec![row.run.to_string()];
        rec.extend(self.point_fields(&row.values));
        match &row.outcome {
            Outcome::Run(s) => rec.extend(summary_fields(s)),
            Outcome::Figure(f) => rec.extend(figure_fields(f, &self.claim_keys())),
        }
        rec
    }

    /// The parameter values as the CSV writes them: a string bare, any other value in TOML
    /// notation.
    pub(super) fn point_fields(&self, values: &[Value]) -> Vec<String> {
        values
            .iter()
            .map(|v| match v {
                Value::String(s) => s.clone(),
                other => other.to_string(),
            })
            .collect()
    }

    /// The CSV of `rows` (module docs): header `run`, the parameter keys, then the summary's
    /// columns ([`CSV_COLUMNS`]); a NaN is an empty field, a string value is written bare, any
    /// other value in TOML notation. Equal, byte for byte, to [`csv_record`] of the header
    /// followed by that of each row.
    ///
    /// # Errors
    /// A CSV writer error (not expected for in-memory output).
    pub fn to_csv(&self, rows: &[SweepRow]) -> Result<String, csv::Error> {
        let mut out = csv_record(&self.csv_header())?;
        for r in rows {
            out.push_str(&csv_record(&self.csv_fields(r))?);
        }
        Ok(out)
    }

    /// The rows a sweep wrote before it was stopped, for `--resume`: the CSV `text` (of this
    /// grid, its header equal to [`csv_header`](Self::csv_header)) read back as (run number,
    /// record as written), keeping the runs in `runs` whose parameter values are this grid's
    /// point. A run kept is not run again; its record is written back byte for byte.
    ///
    /// # Errors
    /// A message naming `origin` and the line: a header that is not this grid's, a record that
    /// does not parse, a run number that is not a number or appears twice, or parameter values
    /// that are not the grid's for that run.
    pub fn finished_rows(
        &self,
        origin: &str,
        text: &str,
        runs: &Range<usize>,
    ) -> Result<std::collections::BTreeMap<usize, String>, String> {
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_reader(text.as_bytes());
        let mut out = std::collections::BTreeMap::new();
        let mut records = reader.records();
        let header = self.csv_header();
        match records.next() {
            None => return Ok(out),
            Some(Err(e)) => return Err(format!("{origin}: the header does not parse: {e}")),
            Some(Ok(h)) if h.iter().ne(header.iter().map(String::as_str)) => {
                return Err(format!(
                    "{origin}:1: the header is not this grid's (expected `{}`): resume only the \
                     CSV the same grid wrote",
                    header.join(",")
                ));
            }
            Some(Ok(_)) => {}
        }
        for rec in records {
            let rec = rec.map_err(|e| format!("{origin}: a record does not parse: {e}"))?;
            let line = rec.position().map_or(0, csv::Position::line);
            let fields: Vec<String> = rec.iter().map(str::to_string).collect();
            if fields.len() != header.len() {
                return Err(format!(
                    "{origin}:{line}: {} fields, the header has {}",
                    fields.len(),
                    header.len()
                ));
            }
            let run: usize = fields[0]
                .parse()
                .map_err(|_| format!("{origin}:{line}: `{}` is not a run number", fields[0]))?;
            if !runs.contains(&run) {
                continue;
            }
            let want = self.point_fields(&self.point(run));
            if fields[1..=want.len()] != want[..] {
                return Err(format!(
                    "{origin}:{line}: run {run} has the parameter values {:?}, the grid's are \
                     {want:?}",
                    &fields[1..=want.len()]
                ));
            }
            let record = csv_record(&fields).map_err(|e| format!("{origin}:{line}: {e}"))?;
            if out.insert(run, record).is_some() {
                return Err(format!("{origin}:{line}: run {run} appears twice"));
            }
        }
        Ok(out)
    }
}

/// One CSV record (with its line terminator) as the sweep's CSV writes it.
///
/// # Errors
/// A CSV writer error (not expected for in-memory output).
pub fn csv_record(fields: &[String]) -> Result<String, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(fields)?;
    let bytes = w.into_inner().map_err(|e| e.into_error())?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

/// The summary columns of a sweep CSV, after `run` and the parameters; the wall-clock ones
/// (`wall_s`, `realtime_factor`) last.
pub const CSV_COLUMNS: [&str; 23] = [
    "completed",
    "end",
    "stood_s",
    "simulated_s",
    "duration_s",
    "com_err_max_m",
    "pelvis_drift_max_m",
    "sway_hp_deg",
    "sway_kn_deg",
    "sway_an_deg",
    "steps",
    "rejected_steps",
    "f_evals",
    "f_evals_per_s",
    "events",
    "contact_events",
    "contact_transitions",
    "joint_limit_events",
    "noise_events",
    "restarts",
    "reason",
    "wall_s",
    "realtime_factor",
];

/// A figure point's fields after the parameters: claims held and in all, each claim (`true`,
/// `false`, empty when the figure was not built), the runs' endings, the error, the wall time.
pub(super) fn figure_fields(f: &FigureOutcome, keys: &[String]) -> Vec<String> {
    let built = f.error.is_none();
    let mut out = if built {
        vec![f.held().to_string(), f.claims.len().to_string()]
    } else {
        vec![String::new(), String::new()]
    };
    out.extend(keys.iter().map(|k| {
        f.claims
            .iter()
            .find(|c| &c.key == k)
            .map_or_else(String::new, |c| c.holds.to_string())
    }));
    out.push(f.endings.join("; "));
    out.push(f.error.clone().unwrap_or_default());
    out.push(if f.wall_s.is_finite() {
        format!("{}", f.wall_s)
    } else {
        String::new()
    });
    out
}

pub(super) fn summary_fields(s: &RunSummary) -> Vec<String> {
    let f = |x: f64| {
        if x.is_finite() {
            format!("{x}")
        } else {
            String::new()
        }
    };
    vec![
        s.completed.to_string(),
        s.end.as_str().to_string(),
        f(s.stood_s),
        f(s.simulated_s),
        f(s.duration_s),
        f(s.com_err_max_m),
        f(s.pelvis_drift_max_m),
        f(s.sway_hp_deg),
        f(s.sway_kn_deg),
        f(s.sway_an_deg),
        s.steps.to_string(),
        s.rejected_steps.to_string(),
        s.f_evals.to_string(),
        f(s.f_evals_per_s),
        s.events.to_string(),
        s.contact_events.to_string(),
        s.contact_transitions.to_string(),
        s.joint_limit_events.to_string(),
        s.noise_events.to_string(),
        s.restarts.to_string(),
        s.reason.clone(),
        f(s.wall_s),
        f(s.realtime_factor),
    ]
}
