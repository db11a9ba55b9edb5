//! Recorded signals: a table of named columns with units, sampled at a fixed rate, and its CSV
//! form (`t [s],q.Hp_FE_l [rad],…`, one row per sample, numbers in Rust's shortest round-trip
//! form so that a re-read trace is bit-identical).

use std::fmt::Write as _;

/// One recorded column.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Column {
    /// Its name, e.g. `q.Hp_FE_l`.
    pub name: String,
    /// Its unit, e.g. `rad`.
    pub unit: String,
}

/// Why a text is not a trace in [`Trace::to_csv`]'s form: the first bad entry, by its line
/// (and column), with csv's or the number parser's error as the source.
#[derive(Debug, thiserror::Error)]
pub enum TraceCsvError {
    /// The text has no header line.
    #[error("empty CSV")]
    Empty,
    /// csv cannot read a record (a bad quote, a field that is not UTF-8).
    #[error("line {line}: not a CSV record")]
    Csv {
        /// The 1-based line.
        line: u64,
        /// csv's error.
        #[source]
        source: csv::Error,
    },
    /// The header's first column is not the time.
    #[error("the first column must be the time `t [s]`")]
    NoTime,
    /// A row's time is not a number.
    #[error("line {line}: bad time `{field}`")]
    BadTime {
        /// The 1-based line.
        line: u64,
        /// The field as written.
        field: String,
        /// Why it is not a number.
        #[source]
        source: std::num::ParseFloatError,
    },
    /// A row's value is not a number.
    #[error("line {line}, column {column} (`{name}`): bad number `{field}`")]
    BadNumber {
        /// The 1-based line.
        line: u64,
        /// The 1-based column (the time is column 1).
        column: usize,
        /// The column's channel name.
        name: String,
        /// The field as written.
        field: String,
        /// Why it is not a number.
        #[source]
        source: std::num::ParseFloatError,
    },
    /// A row with another number of values than the header has columns.
    #[error("line {line}: {got} values for {want} columns")]
    Width {
        /// The 1-based line.
        line: u64,
        /// The row's values (the time not counted).
        got: usize,
        /// The header's columns (the time not counted).
        want: usize,
    },
}

/// A table of samples: time plus named columns.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    /// The columns (without time).
    pub columns: Vec<Column>,
    /// Sample times \[s\].
    pub time: Vec<f64>,
    /// Row-major values, `time.len() × columns.len()`.
    pub values: Vec<f64>,
}

impl Trace {
    /// An empty trace with these columns.
    #[must_use]
    pub fn new(columns: Vec<Column>) -> Self {
        Self {
            columns,
            time: Vec::new(),
            values: Vec::new(),
        }
    }

    /// Reserves room for `rows` more samples, so that a run of known length grows its trace
    /// without reallocating.
    pub fn reserve(&mut self, rows: usize) {
        self.time.reserve(rows);
        self.values.reserve(rows.saturating_mul(self.columns.len()));
    }

    /// As [`reserve`](Self::reserve), failing instead of aborting the process when the memory
    /// cannot be had.
    ///
    /// # Errors
    /// The allocator's refusal.
    pub fn try_reserve(&mut self, rows: usize) -> Result<(), std::collections::TryReserveError> {
        self.time.try_reserve(rows)?;
        self.values
            .try_reserve(rows.saturating_mul(self.columns.len()))
    }

    /// Appends one row (`row.len()` must equal the number of columns).
    pub fn push(&mut self, t: f64, row: &[f64]) {
        debug_assert_eq!(row.len(), self.columns.len());
        self.time.push(t);
        self.values.extend_from_slice(row);
    }

    /// The number of samples.
    #[must_use]
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Whether there are no samples.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// The index of a column by name.
    #[must_use]
    pub fn index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c.name == name)
    }

    /// A column's samples by name.
    #[must_use]
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.index(name)?;
        let n = self.columns.len();
        Some(self.values.iter().skip(i).step_by(n).copied().collect())
    }

    /// A column's unit by name.
    #[must_use]
    pub fn unit(&self, name: &str) -> Option<&str> {
        self.columns
            .iter()
            .find(|c| c.name == name)
            .map(|c| c.unit.as_str())
    }

    /// The CSV text: a header `t [s],name [unit],…` and one line per sample, written by
    /// [`csv::Writer`] (fields with a comma, a quote or a line break are quoted; the names and
    /// units of the built-in channels have none, so their traces are plain comma-separated
    /// lines).
    #[must_use]
    pub fn to_csv(&self) -> String {
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut field = String::from("t [s]");
        // Writing into memory cannot fail: csv's only errors here would be the sink's.
        let in_memory = "a CSV record written into memory";
        w.write_field(&field).expect(in_memory);
        for c in &self.columns {
            field.clear();
            let _ = write!(field, "{} [{}]", c.name, c.unit);
            w.write_field(&field).expect(in_memory);
        }
        w.write_record(None::<&[u8]>).expect(in_memory);
        let n = self.columns.len();
        for (r, t) in self.time.iter().enumerate() {
            field.clear();
            let _ = write!(field, "{t}");
            w.write_field(&field).expect(in_memory);
            for v in &self.values[r * n..(r + 1) * n] {
                field.clear();
                let _ = write!(field, "{v}");
                w.write_field(&field).expect(in_memory);
            }
            w.write_record(None::<&[u8]>).expect(in_memory);
        }
        let bytes = w.into_inner().expect(in_memory);
        String::from_utf8(bytes).expect("the fields are UTF-8 strings")
    }

    /// Parses the CSV form written by [`to_csv`](Self::to_csv) (read by [`csv::Reader`], so
    /// quoted fields are understood; blank lines are skipped, values may carry spaces).
    ///
    /// # Errors
    /// A [`TraceCsvError`] naming the line (and column) of the first malformed entry.
    pub fn from_csv(text: &str) -> Result<Self, TraceCsvError> {
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_reader(text.as_bytes());
        let mut records = reader.records();
        let csv_error = |source: csv::Error| TraceCsvError::Csv {
            line: source.position().map_or(0, csv::Position::line),
            source,
        };
        let header = match records.next() {
            None => return Err(TraceCsvError::Empty),
            Some(r) => r.map_err(csv_error)?,
        };
        match header.get(0) {
            Some(h) if h.starts_with('t') => {}
            _ => return Err(TraceCsvError::NoTime),
        }
        let columns: Vec<Column> = header
            .iter()
            .skip(1)
            .map(|c| {
                let (name, unit) = match c.rfind(" [") {
                    Some(i) if c.ends_with(']') => (&c[..i], &c[i + 2..c.len() - 1]),
                    _ => (c, ""),
                };
                Column {
                    name: name.to_string(),
                    unit: unit.to_string(),
                }
            })
            .collect();
        let mut trace = Self::new(columns);
        let n = trace.columns.len();
        let mut row = Vec::with_capacity(n);
        for record in records {
            let record = record.map_err(csv_error)?;
            let line = record.position().map_or(0, csv::Position::line);
            if record.len() == 1 && record[0].trim().is_empty() {
                continue;
            }
            // A record has at least one field, the time.
            let got = record.len().saturating_sub(1);
            if got != n {
                return Err(TraceCsvError::Width { line, got, want: n });
            }
            row.clear();
            let mut it = record.iter();
            let time = it.next().unwrap_or_default();
            let t: f64 = time
                .trim()
                .parse()
                .map_err(|source| TraceCsvError::BadTime {
                    line,
                    field: time.to_string(),
                    source,
                })?;
            for (i, x) in it.enumerate() {
                row.push(
                    x.trim()
                        .parse()
                        .map_err(|source| TraceCsvError::BadNumber {
                            line,
                            column: i + 2,
                            name: trace.columns[i].name.clone(),
                            field: x.to_string(),
                            source,
                        })?,
                );
            }
            trace.push(t, &row);
        }
        Ok(trace)
    }

    /// A trace with only the columns whose names match one of `patterns` ([`glob`]).
    #[must_use]
    pub fn select(&self, patterns: &[&str]) -> Self {
        let keep: Vec<usize> = (0..self.columns.len())
            .filter(|&i| patterns.iter().any(|p| glob(p, &self.columns[i].name)))
            .collect();
        let n = self.columns.len();
        let mut out = Self::new(keep.iter().map(|&i| self.columns[i].clone()).collect());
        let mut row = vec![0.0; keep.len()];
        for (r, &t) in self.time.iter().enumerate() {
            for (o, &i) in row.iter_mut().zip(&keep) {
                *o = self.values[r * n + i];
            }
            out.push(t, &row);
        }
        out
    }
}

/// Whether `name` matches `pattern`, where `*` stands for any (possibly empty) run of
/// characters, e.g. `q.Hp_*_l`, `f_mtu.*`.
///
/// Matched byte by byte, without allocating: a run's catalogue of channels is filtered through
/// every record pattern once per run. On UTF-8 this is the same as matching characters, since a
/// literal run of the pattern starts on a character boundary and UTF-8 never has one
/// character's bytes start inside another's.
#[must_use]
pub fn glob(pattern: &str, name: &str) -> bool {
    let (p, s) = (pattern.as_bytes(), name.as_bytes());
    let (mut pi, mut si) = (0, 0);
    let (mut star, mut mark) = (None, 0);
    while si < s.len() {
        if pi < p.len() && p[pi] != b'*' && p[pi] == s[si] {
            pi += 1;
            si += 1;
        } else if pi < p.len() && p[pi] == b'*' {
            star = Some(pi);
            mark = si;
            pi += 1;
        } else if let Some(st) = star {
            pi = st + 1;
            mark += 1;
            si = mark;
        } else {
            return false;
        }
    }
    while pi < p.len() && p[pi] == b'*' {
        pi += 1;
    }
    pi == p.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glob_matches_stars() {
        assert!(glob("q.*", "q.Hp_FE_l"));
        assert!(glob("*_l", "q.Hp_FE_l"));
        assert!(glob("q.Hp_*_l", "q.Hp_FE_l"));
        assert!(!glob("q.Hp_*_r", "q.Hp_FE_l"));
        assert!(glob("com.x", "com.x"));
        assert!(!glob("com.x", "com.xy"));
        // Non-ASCII names and patterns: the same answers as a match character by character.
        assert!(glob("τ.*", "τ.Kn_FE_l"));
        assert!(glob("*θ*", "λθ.Kn"));
        assert!(!glob("*θ", "θλ"));
        assert!(glob("a*ü", "aüü"));
        assert!(!glob("ü*", "u"));
    }

    #[test]
    fn csv_round_trip_is_exact() {
        let mut t = Trace::new(vec![
            Column {
                name: "a".into(),
                unit: "m".into(),
            },
            Column {
                name: "b.c".into(),
                unit: "N m".into(),
            },
        ]);
        t.push(0.0, &[0.1, -3.5e-17]);
        t.push(0.01, &[1.0 / 3.0, 2.0]);
        let text = t.to_csv();
        assert_eq!(
            text,
            "t [s],a [m],b.c [N m]\n0,0.1,-0.000000000000000035\n0.01,0.3333333333333333,2\n"
        );
        let back = Trace::from_csv(&text).expect("parse");
        assert_eq!(back, t);
    }

    #[test]
    fn csv_quotes_names_that_need_it() {
        let mut t = Trace::new(vec![Column {
            name: "f(a, \"b\")".into(),
            unit: "N".into(),
        }]);
        t.push(0.5, &[1.25]);
        let text = t.to_csv();
        assert_eq!(text, "t [s],\"f(a, \"\"b\"\") [N]\"\n0.5,1.25\n");
        assert_eq!(Trace::from_csv(&text).expect("parse"), t);
        // Blank lines and spaces around values are tolerated; a short row is an error by line.
        let back = Trace::from_csv("t [s],x [m]\n\n 0 , 1 \n").expect("parse");
        assert_eq!(back.column("x"), Some(vec![1.0]));
        let e = Trace::from_csv("t [s],x [m]\n0,1\n1\n").expect_err("short row");
        assert!(e.to_string().starts_with("line 3:"), "{e}");
        // A bad number is named by its line, column and channel, the parser's error its source.
        let e = Trace::from_csv("t [s],x [m],y [N]\n0,1,2\n1,2,x2\n").expect_err("bad number");
        assert_eq!(
            crate::sim::chain_message(&e),
            "line 3, column 3 (`y`): bad number `x2`: invalid float literal"
        );
    }

    /// The hand-written CSV of a trace before csv::Writer wrote it, kept to pin the bytes of
    /// traces whose names need no quoting (every built-in channel's).
    fn hand_written(t: &Trace) -> String {
        let mut s = String::from("t [s]");
        for c in &t.columns {
            let _ = write!(s, ",{} [{}]", c.name, c.unit);
        }
        s.push('\n');
        let n = t.columns.len();
        for (r, time) in t.time.iter().enumerate() {
            let _ = write!(s, "{time}");
            for v in &t.values[r * n..(r + 1) * n] {
                let _ = write!(s, ",{v}");
            }
            s.push('\n');
        }
        s
    }

    #[test]
    fn csv_bytes_are_those_of_the_hand_written_form() {
        let names = [
            "q.Hp_FE_l",
            "λθ.Kn_FE_r",
            "tau_err.An_FE_l",
            "u.An_Ex_l",
            "x y",
        ];
        let units = ["rad", "deg", "N m", "-", "m/s²"];
        let mut t = Trace::new(
            names
                .iter()
                .zip(units)
                .map(|(n, u)| Column {
                    name: (*n).into(),
                    unit: u.into(),
                })
                .collect(),
        );
        t.push(0.0, &[0.0, -0.0, 1.0 / 3.0, 1e-300, f64::MAX]);
        t.push(
            0.01,
            &[f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 5e-324, -2.5e17],
        );
        t.push(1e6, &[30.0, -7.0, 0.1, 1e21, f64::MIN_POSITIVE]);
        assert_eq!(t.to_csv(), hand_written(&t));
        let empty = Trace::new(Vec::new());
        assert_eq!(empty.to_csv(), hand_written(&empty));
        let mut time_only = Trace::new(Vec::new());
        time_only.push(0.5, &[]);
        assert_eq!(time_only.to_csv(), hand_written(&time_only));
    }

    /// The golden traces (written by the hand-written form) come back byte for byte.
    #[test]
    fn golden_traces_are_rewritten_byte_for_byte() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("golden");
        for fig in ["fig5", "fig6", "fig7", "fig8"] {
            let path = dir.join(format!("{fig}.csv"));
            let text = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let t = Trace::from_csv(&text).unwrap_or_else(|e| panic!("{fig}.csv: {e}"));
            assert!(t.time.len() > 10, "{fig}: {} rows", t.time.len());
            assert!(t.to_csv() == text, "{fig}.csv is not rewritten as it is");
        }
    }
}
