//! The grid file as written: its sections, and the checks of its head and its parameters.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::{Table, Value};

use crate::model::{FieldPath, Validator};
use crate::sim::scenario::{BUILT_IN, check_key};
use crate::study::paper::{FIGURE_SCENARIOS, figure_scenarios};

/// A grid file: its sections.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct GridFile {
    pub(super) sweep: Head,
    #[serde(default)]
    pub(super) set: Table,
    #[serde(default)]
    pub(super) param: Vec<ParamSection>,
}

/// The `[sweep]` section.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Head {
    #[serde(default)]
    pub(super) scenario: Option<String>,
    #[serde(default)]
    pub(super) figure: Option<String>,
    #[serde(default)]
    pub(super) duration: Option<f64>,
    #[serde(default)]
    pub(super) model: Option<PathBuf>,
}

/// One `[[param]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ParamSection {
    #[serde(default)]
    pub(super) key: Option<String>,
    #[serde(default)]
    pub(super) keys: Option<Vec<String>>,
    pub(super) values: Vec<Value>,
}

impl ParamSection {
    /// The keys it sets: `key`, or `keys`; none when it gives both or neither.
    pub(super) fn keys(&self) -> Vec<&str> {
        match (&self.key, &self.keys) {
            (Some(k), None) => vec![k.as_str()],
            (None, Some(ks)) => ks.iter().map(String::as_str).collect(),
            _ => Vec::new(),
        }
    }
}

/// Checks the `[sweep]` section (at `head`): a scenario or a figure, not both, and a
/// non-negative duration.
pub(super) fn check_head(sweep: &Head, head: &FieldPath, v: &mut Validator) {
    match (&sweep.scenario, &sweep.figure) {
        (Some(_), Some(_)) => v.error(
            head.key("figure"),
            "give `scenario` (one run per point) or `figure` (a figure's runs per point), \
             not both",
        ),
        (None, None) => v.error(
            head.key("scenario"),
            "name a built-in scenario or a scenario file (or a figure: `figure = \"fig7\"`)",
        ),
        (Some(sc), None) => {
            v.check(!sc.trim().is_empty(), head.key("scenario"), || {
                "name a built-in scenario or a scenario file".into()
            });
        }
        (None, Some(f)) => {
            v.check(figure_scenarios(f).is_some(), head.key("figure"), || {
                let names: Vec<&str> = FIGURE_SCENARIOS.iter().map(|(n, _)| *n).collect();
                format!("`{f}` is not a figure ({})", names.join(", "))
            });
            v.check(sweep.model.is_none(), head.key("model"), || {
                "a figure sweep runs the built-in scenarios: give model changes as `[set]` \
                 keys or parameters"
                    .into()
            });
        }
    }
    if let Some(d) = sweep.duration {
        v.non_negative(d, head.key("duration"), "the duration");
    }
}

/// Checks the `[[param]]` entries: `key` or `keys`, each key well-formed and swept once, and
/// at least one value.
pub(super) fn check_params(param: &[ParamSection], v: &mut Validator) {
    for (i, p) in param.iter().enumerate() {
        let at = FieldPath::root().key("param").index(i);
        let field = if p.keys.is_some() { "keys" } else { "key" };
        match (&p.key, &p.keys) {
            (Some(_), Some(_)) => v.error(
                at.key("keys"),
                "give `key` or `keys` (several keys set to the same value), not both",
            ),
            (None, None) => v.error(at.key("key"), "missing field `key` (or `keys`)"),
            (None, Some(ks)) if ks.is_empty() => {
                v.error(at.key("keys"), "list at least one key");
            }
            _ => {}
        }
        let keys = p.keys();
        for (n, &key) in keys.iter().enumerate() {
            let earlier = param[..i]
                .iter()
                .position(|q| q.keys().contains(&key))
                .or_else(|| keys[..n].contains(&key).then_some(i));
            if key.trim().is_empty() {
                v.error(at.key(field), "the key must not be empty");
            } else if let Err(m) = check_key(key) {
                v.error(at.key(field), m);
            } else if let Some(j) = earlier {
                v.error(
                    at.key(field),
                    format!("`{key}` is swept already by param[{j}]"),
                );
            }
        }
        v.check(!p.values.is_empty(), at.key("values"), || {
            "list at least one value".into()
        });
    }
}

/// The scenario the grid runs (a built-in name, a figure, or a file resolved against `dir`)
/// and its model file (resolved likewise), each checked to exist.
pub(super) fn scenario_and_model(
    sweep: &Head,
    dir: Option<&Path>,
    head: &FieldPath,
    v: &mut Validator,
) -> (String, Option<PathBuf>) {
    let resolve = |p: &Path| match dir {
        Some(d) if p.is_relative() => d.join(p),
        _ => p.to_path_buf(),
    };
    let s = sweep
        .scenario
        .clone()
        .or_else(|| sweep.figure.clone())
        .unwrap_or_default();
    let s = &s;
    let scenario = if sweep.figure.is_some() || BUILT_IN.iter().any(|(n, _)| n == s) {
        s.clone()
    } else {
        let p = resolve(Path::new(s));
        if !s.trim().is_empty() && !p.is_file() {
            let names: Vec<&str> = BUILT_IN.iter().map(|(n, _)| *n).collect();
            v.error(
                head.key("scenario"),
                format!(
                    "`{s}` is neither a built-in scenario ({}) nor a file ({} does not exist)",
                    names.join(", "),
                    p.display()
                ),
            );
        }
        p.display().to_string()
    };
    let model = sweep.model.as_deref().map(resolve);
    if let Some(m) = &model {
        v.check(m.is_file(), head.key("model"), || {
            format!("the model file {} does not exist", m.display())
        });
    }
    (scenario, model)
}
