//! The identified parameters: override keys of the model (kind "set") and coefficients of
//! the strength data (kind "anderson"), each checked where the config declares it.

use toml::Table;

use super::file::ParamSection;
use crate::model::{FieldPath, Validator};
use crate::sim::scenario::check_key;

/// One identified parameter: `--set` keys that take its value together, its box and its prior.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// The override keys (all set to the parameter's value).
    pub keys: Vec<String>,
    /// The lower bound.
    pub lower: f64,
    /// The upper bound.
    pub upper: f64,
    /// The prior mean (also the search's start).
    pub mean: f64,
    /// The prior standard deviation.
    pub sd: f64,
    /// Why the bounds and the prior are what they are.
    pub why: String,
    /// A parameter of kind "anderson": the data coefficient it is (its `keys` are empty; its
    /// MTU values come from refitting the joint,
    /// [`super::Evaluator::sets`](crate::study::identify::Evaluator::sets)).
    pub anderson: Option<AndersonCoefficient>,
}

impl Parameter {
    /// The parameter's name: its keys joined by ` & `, or `anderson.<joint>.<direction>.<c>`.
    #[must_use]
    pub fn name(&self) -> String {
        match &self.anderson {
            Some(a) => a.name(),
            None => self.keys.join(" & "),
        }
    }
}

/// One coefficient of one row of Anderson et al. (2007), Table 3 (`data/`), as a parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct AndersonCoefficient {
    /// hip, knee or ankle.
    pub joint: String,
    /// extension or flexion.
    pub direction: String,
    /// The row's sex (the built-in model's `[strength]` subject).
    pub sex: String,
    /// The row's age group.
    pub age: String,
    /// c1, c2, c3 (active), b1, k1, b2, k2 (passive, extension rows only).
    pub coefficient: String,
}

impl AndersonCoefficient {
    /// `anderson.<joint>.<direction>.<coefficient>`.
    #[must_use]
    pub fn name(&self) -> String {
        format!(
            "anderson.{}.{}.{}",
            self.joint, self.direction, self.coefficient
        )
    }
}

/// The coefficients a parameter of kind "anderson" may move: those `fit-muscles` reads.
pub const ANDERSON_COEFFICIENTS: [&str; 7] = ["c1", "c2", "c3", "b1", "k1", "b2", "k2"];

/// Why a data parameter's prior cannot be read: the built-in model's strength subject or the
/// data tables (reported at the parameter's `direction`).
#[derive(Debug, Clone, thiserror::Error)]
enum PriorError {
    /// The built-in model does not load.
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// The built-in model has no strength subject.
    #[error("the built-in model has no [strength] section")]
    NoStrength,
    /// The data tables lack the row.
    #[error(transparent)]
    Data(#[from] crate::model::strength::DataError),
    /// The row lacks the coefficient.
    #[error("no coefficient `{0}`")]
    NoCoefficient(String),
}

/// The built-in model's strength subject (sex, age), whose rows the data parameters move
/// (read once: the built-in model does not change while the program runs).
fn strength_subject() -> Result<(String, String), PriorError> {
    static SUBJECT: std::sync::OnceLock<Result<(String, String), PriorError>> =
        std::sync::OnceLock::new();
    SUBJECT
        .get_or_init(|| {
            let file = crate::model::ModelFile::load(&crate::model::ModelFile::default_source())?;
            let s = file.strength.as_ref().ok_or(PriorError::NoStrength)?;
            Ok((s.sex.clone(), s.age.clone()))
        })
        .clone()
}

/// A parameter of kind "anderson" (docs/identify.md): its bounds are the data's mean ± 1 SD
/// and its prior the data's mean and SD, read from the embedded tables, never written in the
/// config.
pub(super) fn anderson_param(
    p: &ParamSection,
    at: &FieldPath,
    params: &[Parameter],
    v: &mut Validator,
) -> Option<Parameter> {
    reject_set_fields(p, at, v);
    let why = p.why.clone().unwrap_or_default();
    v.check(why.trim().len() >= 10, at.key("why"), || {
        "justify why this coefficient is identified (`why = \"…\"`)".into()
    });
    let (joint, direction, c) = leg_coefficient(p, at, v)?;
    let (sex, age) = match strength_subject() {
        Ok(s) => s,
        Err(e) => {
            v.error(at.key("direction"), e.to_string());
            return None;
        }
    };
    let coef = AndersonCoefficient {
        joint: joint.to_string(),
        direction: direction.to_string(),
        sex,
        age,
        coefficient: c.to_string(),
    };
    if params.iter().any(|q| q.anderson.as_ref() == Some(&coef)) {
        v.error(
            at.key("coefficient"),
            format!("`{}` is declared twice", coef.name()),
        );
        return None;
    }
    let (mean, sd) = data_prior(&coef, at, v)?;
    Some(Parameter {
        keys: Vec::new(),
        lower: mean - sd,
        upper: mean + sd,
        mean,
        sd,
        why,
        anderson: Some(coef),
    })
}

/// Reports the fields of a parameter of kind "set" (keys, bounds, prior) on one of kind
/// "anderson", which takes them from the data.
fn reject_set_fields(p: &ParamSection, at: &FieldPath, v: &mut Validator) {
    for (field, present) in [
        ("key", p.key.is_some()),
        ("keys", p.keys.is_some()),
        ("lower", p.lower.is_some()),
        ("upper", p.upper.is_some()),
        ("mean", p.mean.is_some()),
        ("sd", p.sd.is_some()),
    ] {
        v.check(!present, at.key(field), || {
            if field.starts_with("key") {
                format!(
                    "a parameter of kind \"anderson\" sets no key: fit-muscles turns its value \
                     into the joint's MTU parameters (remove `{field}`)"
                )
            } else {
                format!(
                    "a parameter of kind \"anderson\" takes its bounds (mean ± 1 SD) and its \
                     prior (mean, SD) from the data tables (remove `{field}`)"
                )
            }
        });
    }
}

/// The joint, the direction and the coefficient an "anderson" parameter names, or `None`
/// (reported) when one is missing or is not one that fit-muscles reads from that row.
fn leg_coefficient<'p>(
    p: &'p ParamSection,
    at: &FieldPath,
    v: &mut Validator,
) -> Option<(&'p str, &'p str, &'p str)> {
    let Some(dir) = p.direction.as_deref() else {
        v.error(
            at.key("direction"),
            "missing field `direction` (`<joint>.<direction>`, e.g. \"knee.extension\")",
        );
        return None;
    };
    let Some((joint, direction)) = dir.split_once('.').filter(|(j, d)| {
        ["hip", "knee", "ankle"].contains(j) && ["extension", "flexion"].contains(d)
    }) else {
        v.error(
            at.key("direction"),
            format!(
                "`{dir}` is not a leg direction: hip, knee or ankle, then extension or flexion \
                 (e.g. \"knee.extension\")"
            ),
        );
        return None;
    };
    let Some(c) = p.coefficient.as_deref() else {
        v.error(at.key("coefficient"), "missing field `coefficient`");
        return None;
    };
    if !ANDERSON_COEFFICIENTS.contains(&c) {
        v.error(
            at.key("coefficient"),
            format!(
                "`{c}` is not a coefficient fit-muscles reads ({}; c4–c6 describe the \
                 velocity dependence, which it does not use)",
                ANDERSON_COEFFICIENTS.join(", ")
            ),
        );
        return None;
    }
    if direction == "flexion" && c.starts_with(['b', 'k']) {
        v.error(
            at.key("coefficient"),
            format!(
                "the passive torque is fitted to the extension row only (the flexion row \
                 describes the same torque): use direction = \"{joint}.extension\" for `{c}`"
            ),
        );
        return None;
    }
    Some((joint, direction, c))
}

/// The data's mean and SD of `coef`, or `None` (reported) when the tables lack it or it has no
/// spread.
fn data_prior(coef: &AndersonCoefficient, at: &FieldPath, v: &mut Validator) -> Option<(f64, f64)> {
    use crate::model::strength::AndersonTable;
    let (joint, direction, c) = (
        coef.joint.as_str(),
        coef.direction.as_str(),
        coef.coefficient.as_str(),
    );
    let value =
        |t: Result<AndersonTable, crate::model::strength::DataError>| -> Result<f64, PriorError> {
            let t = t?;
            let r = t.row(joint, direction, &coef.sex, &coef.age)?;
            r.coefficient(c)
                .ok_or_else(|| PriorError::NoCoefficient(c.to_string()))
        };
    let (mean, sd) = match (value(AndersonTable::mean()), value(AndersonTable::sd())) {
        (Ok(m), Ok(s)) => (m, s),
        (Err(e), _) | (_, Err(e)) => {
            v.error(at.key("direction"), e.to_string());
            return None;
        }
    };
    if sd.is_nan() || sd <= 0.0 {
        v.error(
            at.key("coefficient"),
            format!("`{}` has no spread in the data (SD {sd})", coef.name()),
        );
        return None;
    }
    Some((mean, sd))
}

/// A parameter of kind "set": its override keys (each a model key, set once), its bounds and
/// its prior, as the config writes them.
pub(super) fn set_param(
    p: &ParamSection,
    at: &FieldPath,
    params: &[Parameter],
    set: &Table,
    v: &mut Validator,
) -> Parameter {
    for (field, present) in [
        ("direction", p.direction.is_some()),
        ("coefficient", p.coefficient.is_some()),
    ] {
        v.check(!present, at.key(field), || {
            format!("`{field}` belongs to parameters of kind \"anderson\"")
        });
    }
    let keys: Vec<String> = match (&p.key, &p.keys) {
        (Some(k), None) => vec![k.clone()],
        (None, Some(ks)) if !ks.is_empty() => ks.clone(),
        (Some(_), Some(_)) => {
            v.error(at.key("keys"), "give `key` or `keys`, not both");
            Vec::new()
        }
        _ => {
            v.error(at.key("key"), "missing field `key` (or `keys`)");
            Vec::new()
        }
    };
    for k in &keys {
        if let Err(m) = check_key(k) {
            v.error(at.key("key"), m);
        } else if crate::sim::scenario::is_scenario_key(k) {
            v.error(
                at.key("key"),
                format!("`{k}` is a scenario key: identify model values only"),
            );
        } else if params.iter().any(|q: &Parameter| q.keys.contains(k)) || set.contains_key(k) {
            v.error(at.key("key"), format!("`{k}` is set twice"));
        }
    }
    let mut num = |field: &str, x: Option<f64>| match x {
        Some(x) if x.is_finite() => x,
        Some(x) => {
            v.error(at.key(field), format!("must be finite, not {x}"));
            f64::NAN
        }
        None => {
            v.error(at.key(field), format!("missing field `{field}`"));
            f64::NAN
        }
    };
    let lower = num("lower", p.lower);
    let upper = num("upper", p.upper);
    let mean = num("mean", p.mean);
    let sd = num("sd", p.sd);
    if lower.is_finite() && upper.is_finite() {
        v.check(lower < upper, at.key("upper"), || {
            format!("the upper bound {upper} must exceed the lower bound {lower}")
        });
        if mean.is_finite() {
            v.check((lower..=upper).contains(&mean), at.key("mean"), || {
                format!("the prior mean {mean} lies outside [{lower}, {upper}]")
            });
        }
    }
    if sd.is_finite() {
        v.positive(sd, at.key("sd"), "the prior's sd");
    }
    let why = p.why.clone().unwrap_or_default();
    v.check(why.trim().len() >= 10, at.key("why"), || {
        "justify the bounds and the prior in words (`why = \"…\"`)".into()
    });
    Parameter {
        keys,
        lower,
        upper,
        mean,
        sd,
        why,
        anderson: None,
    }
}
