//! What can be wrong with a scenario, an override or the run options a scenario gives: each
//! problem a variant with the place (the file and its line, or `--set`), the field or key, the
//! value where it matters, and the TOML error beneath as its source.

use std::fmt;

/// What is wrong with a scenario file, an override (`--set`, `[set]`) or the run options.
///
/// A TOML error or an allocation failure beneath is the [`source`](std::error::Error::source);
/// [`ScenarioError::one_line`] is the message with it (what [`SimError::Scenario`] shows).
///
/// [`SimError::Scenario`]: crate::sim::SimError::Scenario
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// Neither a built-in scenario's name nor a file.
    #[error(
        "no scenario `{name}`: not a file, and the built-in ones are {}",
        super::built_in_names().join(", ")
    )]
    Unknown {
        /// The name or path given.
        name: String,
    },
    /// The scenario's TOML tree, with the overrides of its keys, is not a scenario.
    #[error("{file}")]
    File {
        /// The scenario file (path or `<built-in NAME>`).
        file: String,
        /// What the deserialiser says.
        #[source]
        source: toml::de::Error,
    },
    /// An override that is not `key=value`.
    #[error("--set `{set}`: expected key=value")]
    SetWithoutValue {
        /// The override as given.
        set: String,
    },
    /// An override of a scenario key whose path cannot be set in the scenario's tree.
    #[error("--set {set}: {problem}")]
    SetPath {
        /// The override as given (`key=value`).
        set: String,
        /// What is wrong with its key.
        problem: KeyError,
    },
    /// An override of a scenario key that the scenario does not take: an unknown field, a
    /// wrong type.
    #[error("--set {set}")]
    SetValue {
        /// The override as given (`key=value`).
        set: String,
        /// What the deserialiser says of the scenario with it.
        #[source]
        source: toml::de::Error,
    },
    /// A scenario value that is out of range, not finite or ambiguous.
    #[error("{at}: {problem}")]
    Value {
        /// The field and where its value was given.
        at: FieldAt,
        /// What is wrong with it.
        problem: ValueProblem,
    },
    /// A model file that is not TOML, read to apply overrides to.
    #[error("{file}")]
    ModelText {
        /// The model file (path or embedded name).
        file: String,
        /// The parser's error.
        #[source]
        source: toml::de::Error,
    },
    /// A model override whose path the model's tree does not have.
    #[error("model override `{key}`: {problem}")]
    ModelOverride {
        /// The override's key.
        key: String,
        /// What is wrong with it.
        problem: KeyError,
    },
    /// The model's tree with the overrides cannot be written as TOML again.
    #[error("model overrides")]
    ModelOverridesText {
        /// The serialiser's error.
        #[source]
        source: toml::ser::Error,
    },
    /// A run option out of range (the options given directly, not by a scenario file).
    #[error("{what} {problem}")]
    RunOption {
        /// Which option (`output rate`, `duration`).
        what: &'static str,
        /// What is wrong with it.
        problem: ValueProblem,
    },
    /// A record pattern that matches no channel.
    #[error(
        "record pattern `{pattern}` matches no channel (e.g. `q.Hp_FE_l`, `f_mtu.*`, `com_err`)"
    )]
    NoChannel {
        /// The pattern.
        pattern: String,
    },
    /// A trace larger than `[output] max_trace_mib` allows.
    #[error(
        "the trace would take {mib:.0} MiB ({samples:.0} samples at {rate_hz} Hz × {channels} \
         channels), more than the limit of {limit_mib} MiB: lower the output rate, record fewer \
         channels ([output] record) or raise [output] max_trace_mib"
    )]
    TraceTooLarge {
        /// Its size \[MiB\].
        mib: f64,
        /// Its samples (rows).
        samples: f64,
        /// The output rate \[Hz\].
        rate_hz: f64,
        /// Its columns, time included.
        channels: usize,
        /// The limit \[MiB\].
        limit_mib: f64,
    },
    /// A trace within the limit that cannot be allocated.
    #[error(
        "the trace of {samples:.0} samples × {channels} channels ({mib:.0} MiB) cannot be \
         allocated (lower the duration, the output rate or [output] max_trace_mib)"
    )]
    TraceAllocation {
        /// Its samples (rows).
        samples: f64,
        /// Its columns, time included.
        channels: usize,
        /// Its size \[MiB\].
        mib: f64,
        /// The allocator's error.
        #[source]
        source: std::collections::TryReserveError,
    },
}

impl ScenarioError {
    /// The message followed by its causes, joined by ": ", on one line (a TOML error's
    /// snippet lines joined by spaces): what [`SimError::Scenario`] shows.
    ///
    /// [`SimError::Scenario`]: crate::sim::SimError::Scenario
    #[must_use]
    pub fn one_line(&self) -> String {
        crate::sim::chain_message(self)
    }
}

/// A scenario field and where its value was given.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldAt {
    /// The field's dotted key (`noise.period`).
    pub field: String,
    /// Where its value comes from.
    pub given: Given,
}

/// Where a scenario value was given.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Given {
    /// On the command line, `--set FIELD=VALUE`.
    Set,
    /// In the scenario file.
    File {
        /// The file (path or `<built-in NAME>`).
        file: String,
        /// 1-based line of the field, where it could be located.
        line: Option<usize>,
        /// 1-based column, where it could be located.
        column: Option<usize>,
    },
}

impl fmt::Display for FieldAt {
    /// `--set FIELD`, or `FILE:LINE:COLUMN: field `FIELD`` (the line and the column where
    /// known).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let field = &self.field;
        match &self.given {
            Given::Set => write!(f, "--set {field}"),
            Given::File { file, line, column } => {
                f.write_str(file)?;
                if let Some(l) = line {
                    write!(f, ":{l}")?;
                    if let Some(c) = column {
                        write!(f, ":{c}")?;
                    }
                }
                write!(f, ": field `{field}`")
            }
        }
    }
}

/// What is wrong with a scenario value or a run option, with the value.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ValueProblem {
    /// Not in [0, 1).
    #[error("must lie in [0, 1) (got {0})")]
    NotInUnitInterval(f64),
    /// Not > 0 (NaN included).
    #[error("must be > 0 (got {0})")]
    NotPositive(f64),
    /// Not finite or not > 0.
    #[error("must be finite and > 0 (got {0})")]
    NotFiniteAndPositive(f64),
    /// Not finite or < 0.
    #[error("must be finite and ≥ 0 (got {0})")]
    NotFiniteAndNonNegative(f64),
    /// A count of zero where at least one is needed.
    #[error("must be ≥ 1 (got 0)")]
    Zero,
    /// `[noise]` gives both `period` and `every_steps` without `redraw` to choose.
    #[error(
        "both `period` and `every_steps` are given; say which one counts with \
         `redraw = \"period\"` or \"steps\""
    )]
    TwoRedraws,
}

/// What is wrong with an override's key: its syntax, or its path in the tree it is set in.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum KeyError {
    /// An empty segment (`a..b`, `.a`, `a.`).
    #[error("empty segment in `{key}`")]
    EmptySegment {
        /// The key.
        key: String,
    },
    /// A `[` without its `]`.
    #[error("unclosed `[` in `{key}`")]
    Unclosed {
        /// The key.
        key: String,
    },
    /// Text after a `]` that is neither `.` nor `[`.
    #[error("unexpected `{rest}` in `{key}`")]
    Unexpected {
        /// The key.
        key: String,
        /// The text after the `]`.
        rest: String,
    },
    /// A selector (`[i]`, `[Label]`) in a scenario key.
    #[error("`{path}`: the scenario's keys are tables and fields, not arrays")]
    ScenarioArray {
        /// The key up to the selector.
        path: String,
    },
    /// A path through a value that is not a table.
    #[error("`{path}` is not a table")]
    NotATable {
        /// The path to the value.
        path: String,
    },
    /// A selector on a value that is not an array.
    #[error("`{path}` is not an array")]
    NotAnArray {
        /// The path to the value.
        path: String,
    },
    /// A key the table does not have (only the last one may be new).
    #[error("no key `{path}`")]
    NoKey {
        /// The path to the key.
        path: String,
    },
    /// An index past the array's end.
    #[error("`{path}`: index out of range (length {len})")]
    IndexOutOfRange {
        /// The path with the index.
        path: String,
        /// The array's length.
        len: usize,
    },
    /// A `[Label]` no element of the array is named by.
    #[error("`{path}`: no element named `{label}`")]
    NoElementNamed {
        /// The path with the selector.
        path: String,
        /// The label.
        label: String,
    },
}

impl From<KeyError> for String {
    /// The message, for a validator that collects messages by field (a sweep grid's or an
    /// identification config's keys).
    fn from(e: KeyError) -> Self {
        e.to_string()
    }
}
