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

    /// The CSV text: a header `t [s],name [unit],…` and one line per sample.
    #[must_use]
    pub fn to_csv(&self) -> String {
        let mut s = String::from("t [s]");
        for c in &self.columns {
            let _ = write!(s, ",{} [{}]", c.name, c.unit);
        }
        s.push('\n');
        let n = self.columns.len();
        for (r, t) in self.time.iter().enumerate() {
            let _ = write!(s, "{t}");
            for v in &self.values[r * n..(r + 1) * n] {
                let _ = write!(s, ",{v}");
            }
            s.push('\n');
        }
        s
    }

    /// Parses the CSV form written by [`to_csv`](Self::to_csv).
    ///
    /// # Errors
    /// A message naming the line of the first malformed entry.
    pub fn from_csv(text: &str) -> Result<Self, String> {
        let mut lines = text.lines();
        let header = lines.next().ok_or("empty CSV")?;
        let mut cols = header.split(',');
        match cols.next() {
            Some(h) if h.starts_with('t') => {}
            _ => return Err("the first column must be the time `t [s]`".into()),
        }
        let columns: Vec<Column> = cols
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
        for (i, line) in lines.enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            row.clear();
            let mut it = line.split(',');
            let t: f64 = it
                .next()
                .and_then(|x| x.trim().parse().ok())
                .ok_or_else(|| format!("line {}: bad time", i + 2))?;
            for x in it {
                row.push(
                    x.trim()
                        .parse()
                        .map_err(|_| format!("line {}: bad number `{x}`", i + 2))?,
                );
            }
            if row.len() != n {
                return Err(format!(
                    "line {}: {} values for {n} columns",
                    i + 2,
                    row.len()
                ));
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
        let back = Trace::from_csv(&t.to_csv()).expect("parse");
        assert_eq!(back, t);
    }
}
