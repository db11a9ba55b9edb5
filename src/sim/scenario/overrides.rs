//! Override keys: `key=value` parsing, the dotted `name[i]` / `name[Label]` paths, and
//! setting them in a scenario's or a model's TOML tree.

use toml::{Table, Value};

use crate::model::{ModelFile, ModelSource};
use crate::sim::SimError;

/// The model of `source` with `overrides` applied to its TOML tree, then parsed and validated.
///
/// # Errors
/// A [`SimError::Scenario`] naming the key that does not exist, or the model's own error.
pub fn apply_model_overrides(
    source: &ModelSource,
    overrides: &[(String, Value)],
) -> Result<ModelFile, SimError> {
    if overrides.is_empty() {
        return ModelFile::load(source).map_err(SimError::from);
    }
    let mut tree: Table = toml::from_str(&source.text)
        .map_err(|e| SimError::Scenario(format!("{}: {}", source.origin, toml_message(&e))))?;
    for (k, v) in overrides {
        set_path(&mut tree, k, v.clone())
            .map_err(|m| SimError::Scenario(format!("model override `{k}`: {m}")))?;
    }
    let text =
        toml::to_string(&tree).map_err(|e| SimError::Scenario(format!("model overrides: {e}")))?;
    let src = ModelSource::new(format!("{} (with overrides)", source.origin), text);
    ModelFile::load(&src).map_err(SimError::from)
}

/// A TOML error's message on one line.
pub(super) fn toml_message(e: &toml::de::Error) -> String {
    e.to_string().replace('\n', " ").trim().to_string()
}

/// Splits `key=value`, the value parsed as TOML (a bare word is taken as a string).
///
/// # Errors
/// A [`SimError::Scenario`] when there is no `=`.
pub fn split_set(s: &str) -> Result<(String, Value), SimError> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| SimError::Scenario(format!("--set `{s}`: expected key=value")))?;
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
/// A message saying what is malformed.
pub fn check_key(key: &str) -> Result<(), String> {
    parse_path(key).map(|_| ())
}

enum Seg<'a> {
    Key(&'a str),
    Index(usize),
    Named(&'a str),
}

fn parse_path(key: &str) -> Result<Vec<Seg<'_>>, String> {
    let mut out = Vec::new();
    for part in key.split('.') {
        let (name, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if name.is_empty() {
            return Err(format!("empty segment in `{key}`"));
        }
        out.push(Seg::Key(name));
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .ok_or_else(|| format!("unclosed `[` in `{key}`"))?;
            let inner = &rest[1..close];
            out.push(match inner.parse::<usize>() {
                Ok(i) => Seg::Index(i),
                Err(_) => Seg::Named(inner),
            });
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return Err(format!("unexpected `{rest}` in `{key}`"));
            }
        }
    }
    Ok(out)
}

/// Sets the scenario key `key` (`section.field`, or deeper into a section's tables) in the
/// scenario file's `tree`, creating the tables on the way that the file does not have.
pub(super) fn set_scenario_key(tree: &mut Table, key: &str, value: Value) -> Result<(), String> {
    let segs = parse_path(key)?;
    let mut cur = tree;
    for (i, seg) in segs.iter().enumerate() {
        let Seg::Key(k) = seg else {
            return Err(format!(
                "`{}`: the scenario's keys are tables and fields, not arrays",
                seg_name(&segs[..=i])
            ));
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
        cur = next
            .as_table_mut()
            .ok_or_else(|| format!("`{}` is not a table", seg_name(&segs[..=i])))?;
    }
    Ok(())
}

/// Sets `key` (dotted path, see the `scenario` module docs) in `tree` to `value`. A missing final key of a
/// table is inserted (optional fields); everything before it must exist.
fn set_path(tree: &mut Table, key: &str, value: Value) -> Result<(), String> {
    let segs = parse_path(key)?;
    let mut root = Value::Table(std::mem::take(tree));
    let result = set_in(&mut root, &segs, 0, value);
    if let Value::Table(t) = root {
        *tree = t;
    }
    result
}

fn set_in(cur: &mut Value, segs: &[Seg<'_>], i: usize, value: Value) -> Result<(), String> {
    let last = i + 1 == segs.len();
    let here = seg_name(&segs[..=i]);
    let parent = seg_name(&segs[..i]);
    let next: &mut Value = match &segs[i] {
        Seg::Key(k) => {
            let t = cur
                .as_table_mut()
                .ok_or_else(|| format!("`{parent}` is not a table"))?;
            if last {
                t.insert((*k).to_string(), value);
                return Ok(());
            }
            t.get_mut(*k).ok_or_else(|| format!("no key `{here}`"))?
        }
        Seg::Index(idx) => {
            let a = cur
                .as_array_mut()
                .ok_or_else(|| format!("`{parent}` is not an array"))?;
            let len = a.len();
            a.get_mut(*idx)
                .ok_or_else(|| format!("`{here}`: index out of range (length {len})"))?
        }
        Seg::Named(label) => {
            let a = cur
                .as_array_mut()
                .ok_or_else(|| format!("`{parent}` is not an array"))?;
            a.iter_mut()
                .find(|v| v.get("name").and_then(Value::as_str) == Some(*label))
                .ok_or_else(|| format!("`{here}`: no element named `{label}`"))?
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
