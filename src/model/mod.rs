//! Model and scenario files: TOML parsing, validation with errors that name the file, the line
//! and the field, and the embedded default digital human model.
//!
//! This module owns the plumbing shared by every section of a model file:
//!
//! - [`ModelSource`]: the text of a file together with the name used in messages;
//! - [`FieldPath`]: a path into the TOML document (`body[3].mass`, `muscle_model.nu`);
//! - [`Validator`]: collects every problem found while checking a parsed file;
//! - [`ModelError`]: the error a user sees, one line per problem,
//!   `file:line:column: field `path`: message`.
//!
//! Each section (skeleton, muscles, paths, contacts, controller, …) defines its own serde types
//! and a `validate(&self, &mut Validator)` method; the line numbers are looked up here from the
//! field paths, so validation code never deals with byte offsets.
//!
//! The plant owns its parameter types (muscle, passive and contact parameters, contact points);
//! the sections that are such a type read into it as it is and are validated here. Building a
//! plant from a file is the model's: [`Plant::from_model`](crate::plant::assembly::Plant::from_model)
//! lives in `build.rs`.

mod build;
pub mod contact;
pub mod contacts;
pub mod controller;
pub mod file;
pub mod generate;
pub mod muscles;
pub mod passive;
pub mod paths;
pub mod skeleton;
pub mod strength;

pub use file::{DEFAULT_DHM, Identification, ModelFile};

use std::fmt;
use std::path::Path;

use serde::de::DeserializeOwned;
use toml::de::{DeTable, DeValue};

/// The text of a model or scenario file and the name it is reported under.
#[derive(Debug, Clone)]
pub struct ModelSource {
    /// File path, or a name such as `<embedded dhm.toml>` for built-in files.
    pub origin: String,
    /// The whole TOML text.
    pub text: String,
}

impl ModelSource {
    /// Wraps a text under a given name (for embedded files and tests).
    pub fn new(origin: impl Into<String>, text: impl Into<String>) -> Self {
        Self {
            origin: origin.into(),
            text: text.into(),
        }
    }

    /// Reads a file from disk.
    ///
    /// # Errors
    /// A [`ModelError`] naming the file when it cannot be read or is not UTF-8.
    pub fn read(path: &Path) -> Result<Self, ModelError> {
        let origin = path.display().to_string();
        match std::fs::read(path) {
            Ok(bytes) => Self::from_bytes(origin, &bytes),
            Err(e) => Err(ModelError::single(
                origin,
                None,
                String::new(),
                format!("cannot read the file: {e}"),
            )),
        }
    }

    /// Wraps the bytes of a file under a given name.
    ///
    /// # Errors
    /// A [`ModelError`] naming the file, the line and the column of the first byte that is not
    /// UTF-8.
    pub fn from_bytes(origin: impl Into<String>, bytes: &[u8]) -> Result<Self, ModelError> {
        let origin = origin.into();
        match std::str::from_utf8(bytes) {
            Ok(text) => Ok(Self {
                origin,
                text: text.to_string(),
            }),
            Err(e) => {
                let good = e.valid_up_to();
                // The valid prefix is UTF-8 by definition of `valid_up_to`.
                let before = std::str::from_utf8(&bytes[..good]).unwrap_or_default();
                let pos = line_col(before, good);
                Err(ModelError::single(
                    origin,
                    Some(pos),
                    String::new(),
                    format!(
                        "the file is not UTF-8 text: byte 0x{:02x} at offset {good} does not \
                         belong to a UTF-8 character",
                        bytes.get(good).copied().unwrap_or(0)
                    ),
                ))
            }
        }
    }

    /// Deserialises the whole file into `T`, turning TOML syntax errors, unknown keys, missing
    /// fields and wrong types into a [`ModelError`] with the line and the field.
    ///
    /// # Errors
    /// The first problem the TOML deserialiser reports.
    pub fn parse<T: DeserializeOwned>(&self) -> Result<T, ModelError> {
        toml::from_str::<T>(&self.text).map_err(|e| self.convert_toml_error(&e))
    }

    /// Turns the problems collected by a [`Validator`] into a [`ModelError`] (or `Ok` if there
    /// were none), looking up the line of each field path in this file.
    ///
    /// # Errors
    /// Every problem the validator collected.
    pub fn finish(&self, validator: Validator) -> Result<(), ModelError> {
        if validator.problems.is_empty() {
            return Ok(());
        }
        let problems = validator
            .problems
            .into_iter()
            .map(|(path, message)| {
                let pos = locate(&self.text, &path);
                Problem {
                    line: pos.map(|p| p.0),
                    column: pos.map(|p| p.1),
                    field: path.to_string(),
                    message,
                }
            })
            .collect();
        Err(ModelError {
            file: self.origin.clone(),
            problems,
        })
    }

    fn convert_toml_error(&self, e: &toml::de::Error) -> ModelError {
        let (line, column, field) = match e.span() {
            Some(span) => {
                let (l, c) = line_col(&self.text, span.start);
                let path =
                    table_with_span(&self.text, &span).or_else(|| path_at(&self.text, span.start));
                (
                    Some(l),
                    Some(c),
                    path.map(|p| p.to_string()).unwrap_or_default(),
                )
            }
            None => (None, None, String::new()),
        };
        ModelError::single(
            self.origin.clone(),
            line.zip(column),
            field,
            e.message().to_string(),
        )
        .with_column(column)
    }
}

/// One segment of a [`FieldPath`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PathSeg {
    /// A table key.
    Key(String),
    /// An index into an array (of tables).
    Index(usize),
}

/// A path into a TOML document, e.g. `body[3].inertia` or `muscle_model.nu`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct FieldPath(pub Vec<PathSeg>);

impl FieldPath {
    /// The empty path (the document root).
    #[must_use]
    pub fn root() -> Self {
        Self(Vec::new())
    }

    /// This path extended by a key.
    #[must_use]
    pub fn key(&self, k: &str) -> Self {
        let mut p = self.clone();
        p.0.push(PathSeg::Key(k.to_string()));
        p
    }

    /// This path extended by an array index.
    #[must_use]
    pub fn index(&self, i: usize) -> Self {
        let mut p = self.clone();
        p.0.push(PathSeg::Index(i));
        p
    }
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut first = true;
        for seg in &self.0 {
            match seg {
                PathSeg::Key(k) => {
                    if !first {
                        f.write_str(".")?;
                    }
                    f.write_str(k)?;
                }
                PathSeg::Index(i) => write!(f, "[{i}]")?,
            }
            first = false;
        }
        Ok(())
    }
}

/// Collects the problems found while validating a parsed file. Validation goes on after the
/// first problem so that a user sees all of them at once.
#[derive(Debug, Default)]
pub struct Validator {
    problems: Vec<(FieldPath, String)>,
}

impl Validator {
    /// An empty validator.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Records a problem with the field at `path`.
    pub fn error(&mut self, path: FieldPath, message: impl Into<String>) {
        self.problems.push((path, message.into()));
    }

    /// Records a problem unless `ok` holds; returns `ok`.
    pub fn check(&mut self, ok: bool, path: FieldPath, message: impl FnOnce() -> String) -> bool {
        if !ok {
            self.error(path, message());
        }
        ok
    }

    /// Checks that a number is finite and strictly positive.
    pub fn positive(&mut self, value: f64, path: FieldPath, what: &str) -> bool {
        self.check(value.is_finite() && value > 0.0, path, || {
            format!("{what} must be finite and > 0 (got {value})")
        })
    }

    /// Checks that a number is finite and not negative.
    pub fn non_negative(&mut self, value: f64, path: FieldPath, what: &str) -> bool {
        self.check(value.is_finite() && value >= 0.0, path, || {
            format!("{what} must be finite and >= 0 (got {value})")
        })
    }

    /// Checks that a number is finite.
    pub fn finite(&mut self, value: f64, path: FieldPath, what: &str) -> bool {
        self.check(value.is_finite(), path, || {
            format!("{what} must be finite (got {value})")
        })
    }

    /// Whether no problem has been recorded.
    #[must_use]
    pub fn is_ok(&self) -> bool {
        self.problems.is_empty()
    }

    /// The problems recorded so far, as (path, message).
    #[must_use]
    pub fn problems(&self) -> &[(FieldPath, String)] {
        &self.problems
    }
}

/// One problem in a model file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    /// 1-based line, where it could be located.
    pub line: Option<usize>,
    /// 1-based column, where it could be located.
    pub column: Option<usize>,
    /// The field path (`body[3].mass`); empty when the problem is not tied to a field.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

/// A model or scenario file that could not be read, parsed or validated.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelError {
    /// The file (path or embedded name).
    pub file: String,
    /// Every problem found; never empty.
    pub problems: Vec<Problem>,
}

impl ModelError {
    /// An error with one problem.
    #[must_use]
    pub fn single(
        file: String,
        line_col: Option<(usize, usize)>,
        field: String,
        message: String,
    ) -> Self {
        Self {
            file,
            problems: vec![Problem {
                line: line_col.map(|p| p.0),
                column: line_col.map(|p| p.1),
                field,
                message,
            }],
        }
    }

    fn with_column(mut self, column: Option<usize>) -> Self {
        if let Some(p) = self.problems.first_mut() {
            p.column = column;
        }
        self
    }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, p) in self.problems.iter().enumerate() {
            if i > 0 {
                f.write_str("\n")?;
            }
            f.write_str(&self.file)?;
            if let Some(l) = p.line {
                write!(f, ":{l}")?;
                if let Some(c) = p.column {
                    write!(f, ":{c}")?;
                }
            }
            f.write_str(": ")?;
            if !p.field.is_empty() {
                write!(f, "field `{}`: ", p.field)?;
            }
            f.write_str(&p.message)?;
        }
        Ok(())
    }
}

impl std::error::Error for ModelError {}

/// 1-based (line, column) of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..text.floor_char_boundary(offset)];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |s| s.chars().count()) + 1;
    (line, col)
}

/// The (line, column) where the field at `path` is written, or where the deepest existing
/// prefix of the path is written when the field itself is missing. `None` when even the first
/// segment does not exist or the text does not parse.
#[must_use]
pub fn locate(text: &str, path: &FieldPath) -> Option<(usize, usize)> {
    let doc = DeTable::parse(text).ok()?;
    let mut span: Option<std::ops::Range<usize>> = None;
    let mut table: Option<&DeTable<'_>> = Some(doc.get_ref());
    let mut value: Option<&DeValue<'_>> = None;
    for seg in &path.0 {
        match seg {
            PathSeg::Key(k) => {
                let t = match (table, value) {
                    (Some(t), None) => t,
                    (_, Some(DeValue::Table(t))) => t,
                    _ => break,
                };
                let Some((key, v)) = t.iter().find(|(key, _)| key.get_ref().as_ref() == k) else {
                    break;
                };
                // Point at the key: that is where a reader looks for the field.
                span = Some(key.span());
                table = None;
                value = Some(v.get_ref());
            }
            PathSeg::Index(i) => {
                let Some(DeValue::Array(a)) = value else {
                    break;
                };
                let Some(item) = a.get(*i) else { break };
                span = Some(item.span());
                value = Some(item.get_ref());
            }
        }
    }
    span.map(|s| line_col(text, s.start))
}

/// The path of the (array-of-)table whose span is exactly `span`: serde reports a missing
/// field with the span of the table that lacks it (for the root: none matches, and the error
/// names no field).
fn table_with_span(text: &str, span: &std::ops::Range<usize>) -> Option<FieldPath> {
    fn walk(
        v: &toml::Spanned<DeValue<'_>>,
        span: &std::ops::Range<usize>,
        path: &mut FieldPath,
    ) -> bool {
        match v.get_ref() {
            DeValue::Table(t) => {
                if v.span() == *span {
                    return true;
                }
                for (k, item) in t.iter() {
                    path.0.push(PathSeg::Key(k.get_ref().to_string()));
                    if walk(item, span, path) {
                        return true;
                    }
                    path.0.pop();
                }
                false
            }
            DeValue::Array(a) => {
                for (i, item) in a.iter().enumerate() {
                    path.0.push(PathSeg::Index(i));
                    if walk(item, span, path) {
                        return true;
                    }
                    path.0.pop();
                }
                false
            }
            _ => false,
        }
    }
    let doc = DeTable::parse(text).ok()?;
    let mut path = FieldPath::root();
    for (k, item) in doc.get_ref().iter() {
        path.0.push(PathSeg::Key(k.get_ref().to_string()));
        if walk(item, span, &mut path) {
            return Some(path);
        }
        path.0.pop();
    }
    None
}

/// The deepest field path whose key or value contains the byte offset.
fn path_at(text: &str, offset: usize) -> Option<FieldPath> {
    let doc = DeTable::parse(text).ok()?;
    let mut path = FieldPath::root();
    if find_in_table(doc.get_ref(), offset, &mut path) {
        Some(path)
    } else {
        None
    }
}

// Spans of tables cover only their headers, so the search descends into every entry and keeps
// the path to the key or leaf value that contains the offset.
fn find_in_table(t: &DeTable<'_>, offset: usize, path: &mut FieldPath) -> bool {
    for (k, v) in t.iter() {
        path.0.push(PathSeg::Key(k.get_ref().to_string()));
        if k.span().contains(&offset) || find_in_value(v, offset, path) {
            return true;
        }
        path.0.pop();
    }
    false
}

fn find_in_value(v: &toml::Spanned<DeValue<'_>>, offset: usize, path: &mut FieldPath) -> bool {
    match v.get_ref() {
        DeValue::Table(t) => find_in_table(t, offset, path),
        DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                path.0.push(PathSeg::Index(i));
                if find_in_value(item, offset, path) {
                    return true;
                }
                path.0.pop();
            }
            // Between the items (the brackets, a wrong type reported at the array): the array.
            v.span().contains(&offset)
        }
        _ => {
            let s = v.span();
            s.start <= offset && offset <= s.end
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Doc {
        model: Meta,
        body: Vec<Body>,
    }
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Meta {
        name: String,
    }
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Body {
        name: String,
        mass: f64,
    }

    const TEXT: &str = "[model]\nname = \"x\"\n\n[[body]]\nname = \"a\"\nmass = 1.0\n\n[[body]]\nname = \"b\"\nmass = -2.0\n";

    #[test]
    fn locate_finds_keys_in_arrays_of_tables() {
        let p = FieldPath::root().key("body").index(1).key("mass");
        assert_eq!(locate(TEXT, &p), Some((10, 1)));
        let p = FieldPath::root().key("model").key("name");
        assert_eq!(locate(TEXT, &p), Some((2, 1)));
        // A missing field points at its table's header.
        let p = FieldPath::root().key("body").index(0).key("inertia");
        assert_eq!(locate(TEXT, &p).map(|p| p.0), Some(4));
    }

    #[test]
    fn validator_problems_carry_lines() {
        let src = ModelSource::new("test.toml", TEXT);
        let doc: Doc = src.parse().expect("valid");
        let mut v = Validator::new();
        for (i, b) in doc.body.iter().enumerate() {
            v.positive(
                b.mass,
                FieldPath::root().key("body").index(i).key("mass"),
                "mass",
            );
        }
        let err = src.finish(v).expect_err("negative mass");
        let msg = err.to_string();
        assert!(
            msg.starts_with("test.toml:10:1: field `body[1].mass`"),
            "{msg}"
        );
    }

    #[test]
    fn unknown_key_is_named_with_its_line() {
        let text = TEXT.replace("mass = 1.0", "mass = 1.0\nmas = 3.0");
        let err = ModelSource::new("t.toml", text)
            .parse::<Doc>()
            .expect_err("unknown");
        let msg = err.to_string();
        assert!(msg.contains("t.toml:7"), "{msg}");
        assert!(msg.contains("mas"), "{msg}");
    }

    #[test]
    fn wrong_type_names_the_field() {
        let text = TEXT.replace("mass = 1.0", "mass = \"heavy\"");
        let err = ModelSource::new("t.toml", text)
            .parse::<Doc>()
            .expect_err("type");
        let p = &err.problems[0];
        assert_eq!(p.line, Some(6));
        assert_eq!(p.field, "body[0].mass", "{err}");
    }

    #[test]
    fn an_array_of_the_wrong_type_names_its_field() {
        let text = TEXT.replace("mass = 1.0", "mass = [1, 2]");
        let err = ModelSource::new("t.toml", text)
            .parse::<Doc>()
            .expect_err("type");
        assert_eq!(err.problems[0].field, "body[0].mass", "{err}");
    }

    #[test]
    fn syntax_error_has_a_line() {
        let text = TEXT.replace("mass = 1.0", "mass = = 1.0");
        let err = ModelSource::new("t.toml", text)
            .parse::<Doc>()
            .expect_err("syntax");
        assert_eq!(err.problems[0].line, Some(6), "{err}");
    }
}
