//! Override keys: `key=value` parsing, the dotted `name[i]` / `name[Label]` paths, and
//! setting them in a scenario's or a model's TOML tree.

use toml::{Table, Value};

use super::error::{KeyError, ScenarioError};
use crate::model::{ModelFile, ModelSource};
use crate::sim::SimError;

/// The model of `source` with `overrides` applied to its TOML tree, then parsed and validated.
///
/// # Errors
/// A [`SimError::Scenario`] naming the key that does not exist
/// ([`ScenarioError::ModelOverride`]), or the model's own error.
pub fn apply_model_overrides(
    source: &ModelSource,
    overrides: &[(String, Value)],
) -> Result<ModelFile, SimError> {
    if overrides.is_empty() {
        return ModelFile::load(source).map_err(SimError::from);
    }
    let mut tree: Table =
        toml::from_str(&source.text).map_err(|source_error| ScenarioError::ModelText {
            file: source.origin.clone(),
            source: source_error,
        })?;
    for (k, v) in overrides {
        set_path(&mut tree, k, v.clone()).map_err(|problem| ScenarioError::ModelOverride {
            key: k.clone(),
            problem,
        })?;
    }
    let text =
        toml::to_string(&tree).map_err(|source| ScenarioError::ModelOverridesText { source })?;
    let src = ModelSource::new(format!("{} (with overrides)", source.origin), text);
    ModelFile::load(&src).map_err(SimError::from)
}

/// Splits `key=value`, the value parsed as TOML (a bare word is taken as a string).
///
/// # Errors
/// A [`SimError::Scenario`] ([`ScenarioError::SetWithoutValue`]) when there is no `=`.
pub fn split_set(s: &str) -> Result<(String, Value), SimError> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| ScenarioError::SetWithoutValue { set: s.to_string() })?;
    let k = k.trim().to_string();
    let v = v.trim();
    let value = toml::from_str::<Table>(&format!("v = {v}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| Value::String(v.to_string()));
    Ok((k, value))
}

/// Checks the syntax of an override key (dotted segments, `[i]` / `[Label]` selectors) without
/// looking it up.
///
/// # Errors
/// A [`KeyError`] saying what is malformed.
pub fn check_key(key: &str) -> Result<(), KeyError> {
    parse_path(key).map(|_| ())
}

enum Seg<'a> {
    Key(&'a str),
    Index(usize),
    Named(&'a str),
}

fn parse_path(key: &str) -> Result<Vec<Seg<'_>>, KeyError> {
    let mut out = Vec::new();
    for part in key.split('.') {
        let (name, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if name.is_empty() {
            return Err(KeyError::EmptySegment {
                key: key.to_string(),
            });
        }
        out.push(Seg::Key(name));
        while !rest.is_empty() {
            let close = rest.find(']').ok_or_else(|| KeyError::Unclosed {
                key: key.to_string(),
            })?;
            let inner = &rest[1..close];
            out.push(match inner.parse::<usize>() {
                Ok(i) => Seg::Index(i),
                Err(_) => Seg::Named(inner),
            });
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return Err(KeyError::Unexpected {
                    key: key.to_string(),
                    rest: rest.to_string(),
                });
            }
        }
    }
    Ok(out)
}

/// Sets the scenario key `key` (`section.field`, or deeper into a section's tables) in the
/// scenario file's `tree`, creating the tables on the way that the file does not have.
///
/// # Errors
/// A [`KeyError`] for a malformed key, a selector or a path through a value that is not a
/// table.
pub(super) fn set_scenario_key(tree: &mut Table, key: &str, value: Value) -> Result<(), KeyError> {
    let segs = parse_path(key)?;
    let mut cur = tree;
    for (i, seg) in segs.iter().enumerate() {
        let Seg::Key(k) = seg else {
            return Err(KeyError::ScenarioArray {
                path: seg_name(&segs[..=i]),
            });
        };
        if i + 1 == segs.len() {
            cur.insert((*k).to_string(), value);
            return Ok(());
        }
        let next = cur.entry((*k).to_string()).or_insert_with(|| {
            let mut t = Table::new();
            if i == 0 && *k == "noise" {
                // A [noise] section switches noise on; one made for an override starts as the
                // absent section behaves, so that only `noise.enabled = true` switches it on.
                t.insert("enabled".to_string(), Value::Boolean(false));
            }
            Value::Table(t)
        });
        cur = next.as_table_mut().ok_or_else(|| KeyError::NotATable {
            path: seg_name(&segs[..=i]),
        })?;
    }
    Ok(())
}

/// Sets `key` (dotted path, see the `scenario` module docs) in `tree` to `value`. A missing final key of a
/// table is inserted (optional fields); everything before it must exist.
///
/// # Errors
/// A [`KeyError`] for a malformed key or a path the tree does not have.
fn set_path(tree: &mut Table, key: &str, value: Value) -> Result<(), KeyError> {
    let segs = parse_path(key)?;
    let mut root = Value::Table(std::mem::take(tree));
    let result = set_in(&mut root, &segs, 0, value);
    if let Value::Table(t) = root {
        *tree = t;
    }
    result
}

fn set_in(cur: &mut Value, segs: &[Seg<'_>], i: usize, value: Value) -> Result<(), KeyError> {
    let last = i + 1 == segs.len();
    let here = seg_name(&segs[..=i]);
    let parent = seg_name(&segs[..i]);
    let next: &mut Value = match &segs[i] {
        Seg::Key(k) => {
            let t = cur
                .as_table_mut()
                .ok_or(KeyError::NotATable { path: parent })?;
            if last {
                t.insert((*k).to_string(), value);
                return Ok(());
            }
            t.get_mut(*k).ok_or(KeyError::NoKey { path: here })?
        }
        Seg::Index(idx) => {
            let a = cur
                .as_array_mut()
                .ok_or(KeyError::NotAnArray { path: parent })?;
            let len = a.len();
            a.get_mut(*idx)
                .ok_or(KeyError::IndexOutOfRange { path: here, len })?
        }
        Seg::Named(label) => {
            let a = cur
                .as_array_mut()
                .ok_or(KeyError::NotAnArray { path: parent })?;
            a.iter_mut()
                .find(|v| v.get("name").and_then(Value::as_str) == Some(*label))
                .ok_or_else(|| KeyError::NoElementNamed {
                    path: here,
                    label: (*label).to_string(),
                })?
        }
    };
    if last {
        *next = value;
        return Ok(());
    }
    set_in(next, segs, i + 1, value)
}

fn seg_name(segs: &[Seg<'_>]) -> String {
    let mut s = String::new();
    for seg in segs {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
            Seg::Named(n) => s.push_str(&format!("[{n}]")),
        }
    }
    s
}
