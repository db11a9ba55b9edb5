//! The numbers the figures report, computed from recorded traces.
//!
//! Definitions (all on the left leg, angles in degrees, over a time window):
//!
//! - *sway* of an angle: the largest deviation from its mean, max |θ − θ̄|;
//! - *peak-to-peak*: max − min;
//! - *main frequency*: the frequency of the largest amplitude of the discrete Fourier transform
//!   of the detrended signal (its least-squares straight line removed, so that a slow drift of
//!   the posture does not pose as the lowest frequency) between max(0.05 Hz, 2/T) and 5 Hz, T
//!   the window's length — an oscillation needs two periods in the window to count as one — (a
//!   direct DFT on a 0.005 Hz grid, so the resolution does not depend on the window length);
//! - *correlation*: Pearson's coefficient of the two mean-free signals (+1 in phase, −1 in
//!   anti-phase);
//! - *RMS difference*: √(mean (a − b)²) over the common samples.
//!
//! A window without samples (the run ended before it) gives NaN, written as `null` in JSON.

use super::trace::Trace;

/// The samples of column `name` with time in `[t0, t1]`, with their times.
#[must_use]
pub fn window(trace: &Trace, name: &str, t0: f64, t1: f64) -> (Vec<f64>, Vec<f64>) {
    let Some(col) = trace.column(name) else {
        return (Vec::new(), Vec::new());
    };
    trace
        .time
        .iter()
        .zip(col)
        .filter(|(t, _)| **t >= t0 - 1e-9 && **t <= t1 + 1e-9)
        .map(|(t, v)| (*t, v))
        .unzip()
}

/// Mean (NaN for no samples).
#[must_use]
pub fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// max − min (NaN for no samples).
#[must_use]
pub fn peak_to_peak(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    hi - lo
}

/// max |x| (NaN for no samples).
#[must_use]
pub fn max_abs(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.iter().fold(0.0, |a: f64, &x| a.max(x.abs()))
}

/// √(mean x²) (NaN for no samples).
#[must_use]
pub fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// max |x − x̄| (NaN for no samples).
#[must_use]
pub fn sway(v: &[f64]) -> f64 {
    let m = mean(v);
    if v.is_empty() {
        return f64::NAN;
    }
    v.iter().fold(0.0, |a: f64, &x| a.max((x - m).abs()))
}

/// RMS of a − b over the common length (NaN for no samples).
#[must_use]
pub fn rms_difference(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let d: Vec<f64> = a[..n].iter().zip(&b[..n]).map(|(x, y)| x - y).collect();
    rms(&d)
}

/// Pearson correlation (NaN for fewer than 3 samples or a constant signal).
#[must_use]
pub fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n < 3 {
        return f64::NAN;
    }
    let (ma, mb) = (mean(&a[..n]), mean(&b[..n]));
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (x, y) = (a[i] - ma, b[i] - mb);
        sab += x * y;
        saa += x * x;
        sbb += y * y;
    }
    if saa > 0.0 && sbb > 0.0 {
        sab / (saa * sbb).sqrt()
    } else {
        f64::NAN
    }
}

/// The main frequency \[Hz\] of `v` sampled at times `t` (module docs).
#[must_use]
pub fn main_frequency(t: &[f64], v: &[f64]) -> f64 {
    let n = t.len().min(v.len());
    if n < 8 {
        return f64::NAN;
    }
    // Least-squares line v ≈ m + b (t − t̄).
    let m = mean(&v[..n]);
    let tm = mean(&t[..n]);
    let (mut stt, mut stv) = (0.0, 0.0);
    for i in 0..n {
        stt += (t[i] - tm) * (t[i] - tm);
        stv += (t[i] - tm) * (v[i] - m);
    }
    let b = if stt > 0.0 { stv / stt } else { 0.0 };
    let (mut best, mut best_f) = (0.0, f64::NAN);
    let span = t[n - 1] - t[0];
    let mut f = if span > 0.0 {
        (2.0 / span).max(0.05)
    } else {
        0.05
    };
    while f <= 5.0 + 1e-12 {
        let w = 2.0 * std::f64::consts::PI * f;
        let (mut c, mut s) = (0.0, 0.0);
        for i in 0..n {
            let x = v[i] - m - b * (t[i] - tm);
            c += x * (w * t[i]).cos();
            s += x * (w * t[i]).sin();
        }
        let a = c * c + s * s;
        if a > best {
            best = a;
            best_f = f;
        }
        f += 0.005;
    }
    best_f
}

/// A flat, ordered set of named metrics.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Metrics(pub Vec<(String, f64)>);

impl Metrics {
    /// Adds a metric.
    pub fn put(&mut self, name: impl Into<String>, value: f64) {
        self.0.push((name.into(), value));
    }

    /// A metric by name.
    #[must_use]
    pub fn get(&self, name: &str) -> Option<f64> {
        self.0.iter().find(|(n, _)| n == name).map(|(_, v)| *v)
    }

    /// The JSON object (NaN and infinities as `null`), keys in insertion order, two-space
    /// indent, numbers in Rust's shortest round-trip decimal form (`30`, `0.0481…`, never an
    /// exponent), a final newline.
    #[must_use]
    pub fn to_json(&self) -> String {
        if self.0.is_empty() {
            // serde_json's pretty form of an empty object is `{}`; the files have always held
            // `{` and `}` on two lines.
            return "{\n}\n".into();
        }
        let mut out = Vec::new();
        let mut ser = serde_json::Serializer::with_formatter(&mut out, DecimalFloats::default());
        serde::Serialize::serialize(self, &mut ser)
            .expect("a map of string keys and numbers serialises into memory");
        out.push(b'\n');
        String::from_utf8(out).expect("serde_json writes UTF-8")
    }

    /// As [`to_json`](Self::to_json), with a first entry `key: "text"`: what a reader of the
    /// file must know about the numbers (an identified model's label, under `identification`,
    /// one of [`NOTE_KEYS`]). [`from_json`](Self::from_json) skips it.
    #[must_use]
    pub fn to_json_with_note(&self, key: &str, text: &str) -> String {
        struct Noted<'a>(&'a Metrics, &'a str, &'a str);
        impl serde::Serialize for Noted<'_> {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                use serde::ser::SerializeMap as _;
                let mut map = s.serialize_map(Some(self.0.0.len() + 1))?;
                map.serialize_entry(self.1, self.2)?;
                for (k, v) in &self.0.0 {
                    map.serialize_entry(k, v)?;
                }
                map.end()
            }
        }
        let mut out = Vec::new();
        let mut ser = serde_json::Serializer::with_formatter(&mut out, DecimalFloats::default());
        serde::Serialize::serialize(&Noted(self, key, text), &mut ser)
            .expect("a map of string keys, a string and numbers serialises into memory");
        out.push(b'\n');
        String::from_utf8(out).expect("serde_json writes UTF-8")
    }

    /// Parses the form written by [`to_json`](Self::to_json) (`null` becomes NaN), keeping the
    /// file's key order; a note ([`to_json_with_note`](Self::to_json_with_note), under one of
    /// [`NOTE_KEYS`]) is skipped, other text refused.
    ///
    /// # Errors
    /// A [`MetricsJsonError`] when the text is not a flat JSON object of numbers and nulls.
    pub fn from_json(text: &str) -> Result<Self, MetricsJsonError> {
        serde_json::from_str(text).map_err(|source| MetricsJsonError {
            line: source.line(),
            column: source.column(),
            source,
        })
    }
}

/// Why a text is not a metrics file ([`Metrics::from_json`]): where serde_json stopped, its
/// error (which names the key of a text entry that is not a note) as the source.
#[derive(Debug, thiserror::Error)]
#[error("not a metrics file (a flat JSON object of numbers, nulls and notes)")]
pub struct MetricsJsonError {
    /// The 1-based line where the text stops being one (0: at its end).
    pub line: usize,
    /// The 1-based column.
    pub column: usize,
    /// serde_json's error.
    #[source]
    pub source: serde_json::Error,
}

impl serde::Serialize for Metrics {
    /// A map in insertion order; non-finite values become `null` (serde_json's rule for f64).
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap as _;
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

/// The keys a metrics file may hold text under ([`Metrics::to_json_with_note`]): notes for its
/// reader, skipped by [`Metrics::from_json`]; any other text is an error.
pub const NOTE_KEYS: [&str; 1] = ["identification"];

impl<'de> serde::Deserialize<'de> for Metrics {
    /// A flat map of numbers and nulls (NaN), in the document's order.
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = Metrics;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a flat JSON object of numbers and nulls (and text notes)")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut a: A,
            ) -> Result<Metrics, A::Error> {
                #[derive(serde::Deserialize)]
                #[serde(untagged)]
                enum Entry {
                    Number(Option<f64>),
                    Text(#[allow(dead_code)] String),
                }
                let mut m = Metrics::default();
                while let Some((k, v)) = a.next_entry::<String, Entry>()? {
                    match v {
                        Entry::Number(v) => m.put(k, v.unwrap_or(f64::NAN)),
                        Entry::Text(_) if NOTE_KEYS.contains(&k.as_str()) => {}
                        Entry::Text(_) => {
                            return Err(serde::de::Error::custom(format!(
                                "`{k}` holds text: only {} may",
                                NOTE_KEYS.join(", ")
                            )));
                        }
                    }
                }
                Ok(m)
            }
        }
        d.deserialize_map(Visitor)
    }
}

/// serde_json's pretty layout with floats in Rust's `Display` form (`30`, not `30.0`; no
/// exponent), the form the golden metrics and every earlier `figN-metrics.json` are written in.
#[derive(Default)]
struct DecimalFloats(serde_json::ser::PrettyFormatter<'static>);

impl serde_json::ser::Formatter for DecimalFloats {
    fn write_f64<W: ?Sized + std::io::Write>(&mut self, w: &mut W, v: f64) -> std::io::Result<()> {
        write!(w, "{v}")
    }
    fn begin_array<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.0.begin_array(w)
    }
    fn end_array<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.0.end_array(w)
    }
    fn begin_array_value<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        self.0.begin_array_value(w, first)
    }
    fn end_array_value<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.0.end_array_value(w)
    }
    fn begin_object<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.0.begin_object(w)
    }
    fn end_object<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.0.end_object(w)
    }
    fn begin_object_key<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        self.0.begin_object_key(w, first)
    }
    fn begin_object_value<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.0.begin_object_value(w)
    }
    fn end_object_value<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.0.end_object_value(w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn main_frequency_of_a_sine() {
        let t: Vec<f64> = (0..2000).map(|i| f64::from(i) * 0.01).collect();
        let v: Vec<f64> = t
            .iter()
            .map(|t| (2.0 * std::f64::consts::PI * 0.38 * t).sin() + 0.3)
            .collect();
        assert!((main_frequency(&t, &v) - 0.38).abs() < 0.006);
    }

    #[test]
    fn main_frequency_ignores_a_linear_drift() {
        // A drift of 4 units over 20 s dwarfs the 0.1-amplitude sway in a plain DFT.
        let t: Vec<f64> = (0..2000).map(|i| f64::from(i) * 0.01).collect();
        let v: Vec<f64> = t
            .iter()
            .map(|&x| 0.2 * x + 0.1 * (2.0 * std::f64::consts::PI * 0.38 * x).sin())
            .collect();
        assert!((main_frequency(&t, &v) - 0.38).abs() < 0.006);
    }

    #[test]
    fn correlation_signs() {
        let a: Vec<f64> = (0..100).map(|i| (f64::from(i) * 0.1).sin()).collect();
        let b: Vec<f64> = a.iter().map(|x| -2.0 * x + 1.0).collect();
        assert!((correlation(&a, &a) - 1.0).abs() < 1e-12);
        assert!((correlation(&a, &b) + 1.0).abs() < 1e-12);
    }

    #[test]
    fn json_round_trip_keeps_values_and_nan() {
        let mut m = Metrics::default();
        m.put("b", 1.5);
        m.put("a", f64::NAN);
        m.put("c \"q\"", 30.0);
        m.put("d", 1e-20);
        let text = m.to_json();
        assert_eq!(
            text,
            "{\n  \"b\": 1.5,\n  \"a\": null,\n  \"c \\\"q\\\"\": 30,\n  \"d\": 0.00000000000000000001\n}\n"
        );
        let back = Metrics::from_json(&text).expect("parse");
        assert_eq!(back.get("b"), Some(1.5));
        assert!(back.get("a").is_some_and(f64::is_nan));
        // The file's order, not sorted.
        let keys: Vec<&str> = back.0.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(keys, ["b", "a", "c \"q\"", "d"]);
        assert_eq!(back.get("d"), Some(1e-20));
        assert_eq!(Metrics::default().to_json(), "{\n}\n");
        assert!(Metrics::from_json("{\"a\": \"x\"}").is_err());
    }

    /// The hand-written JSON of the metrics before serde_json wrote them, kept to pin the
    /// bytes: every `figN-metrics.json` and the goldens were written so.
    fn hand_written(m: &Metrics) -> String {
        let mut s = String::from("{\n");
        for (i, (k, v)) in m.0.iter().enumerate() {
            let val = if v.is_finite() {
                format!("{v}")
            } else {
                "null".into()
            };
            s.push_str(&format!(
                "  {}: {val}{}\n",
                serde_json::Value::String(k.clone()),
                if i + 1 < m.0.len() { "," } else { "" }
            ));
        }
        s.push_str("}\n");
        s
    }

    #[test]
    fn a_note_is_written_first_and_skipped_on_reading() {
        let mut m = Metrics::default();
        m.put("stood_s", 30.0);
        m.put("x", f64::NAN);
        let text = m.to_json_with_note("identification", "IDENTIFIED model (a \"test\")");
        assert!(
            text.starts_with("{\n  \"identification\": \"IDENTIFIED model (a \\\"test\\\")\",\n")
        );
        let back = Metrics::from_json(&text).unwrap();
        assert_eq!(back.0.len(), 2);
        assert_eq!(back.get("stood_s"), Some(30.0));
        let e = Metrics::from_json("{\"other\": \"x\"}").expect_err("text that is no note");
        assert_eq!((e.line, e.column), (1, 14), "{e}");
        assert!(
            crate::sim::chain_message(&e)
                .ends_with(": `other` holds text: only identification may at line 1 column 14"),
            "{e}"
        );
    }

    #[test]
    fn json_bytes_are_those_of_the_hand_written_form() {
        let values = [
            0.0,
            -0.0,
            1.0,
            30.0,
            -7.0,
            0.1,
            1.0 / 3.0,
            0.115_000_000_000_000_02,
            1e-20,
            -2.5e17,
            1e300,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        let keys = [
            "a",
            "stood_s",
            "ü λθ",
            "tab\t",
            "q\"",
            "back\\slash",
            "\u{1}",
            "",
            "/",
        ];
        let mut m = Metrics::default();
        for (i, v) in values.iter().enumerate() {
            m.put(format!("{}{i}", keys[i % keys.len()]), *v);
        }
        assert_eq!(m.to_json(), hand_written(&m));
        let mut one = Metrics::default();
        one.put("x", 2.0);
        assert_eq!(one.to_json(), hand_written(&one));
        assert_eq!(
            Metrics::default().to_json(),
            hand_written(&Metrics::default())
        );
    }

    /// The golden metrics (written by the hand-written form) come back byte for byte. The
    /// values are read with Rust's exact parser, not serde_json's, so that the test is about
    /// the writing.
    #[test]
    fn golden_metrics_files_are_rewritten_byte_for_byte() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("golden");
        for fig in ["fig5", "fig6", "fig7", "fig8"] {
            let path = dir.join(format!("{fig}-metrics.json"));
            let text = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let mut m = Metrics::default();
            let lines: Vec<&str> = text.lines().collect();
            for line in &lines[1..lines.len() - 1] {
                let (k, v) = line
                    .trim()
                    .trim_end_matches(',')
                    .rsplit_once(": ")
                    .unwrap_or_else(|| panic!("{fig}: `{line}`"));
                let k: String = serde_json::from_str(k).expect("a JSON string key");
                let v = if v == "null" {
                    f64::NAN
                } else {
                    v.parse().expect("a number")
                };
                m.put(k, v);
            }
            assert!(m.0.len() > 3, "{fig}: {} metrics", m.0.len());
            assert!(
                m.to_json() == text,
                "{fig}-metrics.json is not rewritten as it is"
            );
            let back = Metrics::from_json(&text).expect("parse");
            let keys = |m: &Metrics| m.0.iter().map(|(k, _)| k.clone()).collect::<Vec<_>>();
            assert_eq!(keys(&back), keys(&m), "{fig}: the file's order");
        }
    }
}
