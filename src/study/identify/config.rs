//! The identification config file (`synmove identify <config.toml>`): its schema, parsing and
//! validation. Every problem is reported at once with the file, the line and the field
//! (the model files' [`ModelError`] machinery). The schema is documented in docs/identify.md.

use std::path::Path;

use serde::Deserialize;
use toml::{Table, Value};

use crate::model::{FieldPath, ModelError, ModelSource, Validator};
use crate::sim::scenario::{BUILT_IN, check_key};
use crate::study::paper::paper_value;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    identify: Head,
    #[serde(default)]
    set: Table,
    #[serde(default)]
    param: Vec<ParamSection>,
    training: SplitSection,
    objective: ObjectiveSection,
    #[serde(default)]
    validation: Option<ValidationSection>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Head {
    #[serde(default)]
    name: Option<String>,
    seed: u64,
    #[serde(default)]
    population: Option<usize>,
    #[serde(default)]
    sigma0: Option<f64>,
    max_generations: u64,
    #[serde(default)]
    tol_fun: Option<f64>,
    #[serde(default)]
    tol_x: Option<f64>,
    #[serde(default)]
    duration: Option<f64>,
    #[serde(default)]
    refit_max_iter: Option<usize>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ParamSection {
    #[serde(default)]
    kind: Option<String>,
    #[serde(default)]
    key: Option<String>,
    #[serde(default)]
    keys: Option<Vec<String>>,
    #[serde(default)]
    direction: Option<String>,
    #[serde(default)]
    coefficient: Option<String>,
    #[serde(default)]
    lower: Option<f64>,
    #[serde(default)]
    upper: Option<f64>,
    #[serde(default)]
    mean: Option<f64>,
    #[serde(default)]
    sd: Option<f64>,
    #[serde(default)]
    why: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SplitSection {
    scenarios: Vec<String>,
    #[serde(default)]
    held_out: Vec<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectiveSection {
    #[serde(default = "default_stand_weight")]
    stand_weight: f64,
    #[serde(default = "default_one")]
    prior_weight: f64,
    #[serde(default = "default_missing")]
    missing_penalty: f64,
    #[serde(default)]
    term: Vec<TermSection>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TermSection {
    metric: String,
    #[serde(default)]
    target: Option<f64>,
    scale: f64,
    #[serde(default = "default_one")]
    weight: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ValidationSection {
    #[serde(default = "default_true")]
    run: bool,
    #[serde(default)]
    duration: Option<f64>,
}

fn default_stand_weight() -> f64 {
    1000.0
}
fn default_one() -> f64 {
    1.0
}
fn default_missing() -> f64 {
    1.0e4
}
fn default_true() -> bool {
    true
}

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
    /// MTU values come from refitting the joint, [`super::Evaluator::sets`]).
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

/// The built-in model's strength subject (sex, age), whose rows the data parameters move
/// (read once: the built-in model does not change while the program runs).
fn strength_subject() -> Result<(String, String), String> {
    static SUBJECT: std::sync::OnceLock<Result<(String, String), String>> =
        std::sync::OnceLock::new();
    SUBJECT
        .get_or_init(|| {
            let file = crate::model::ModelFile::load(&crate::model::ModelFile::default_source())
                .map_err(|e| e.to_string())?;
            let s = file
                .strength
                .as_ref()
                .ok_or("the built-in model has no [strength] section")?;
            Ok((s.sex.clone(), s.age.clone()))
        })
        .clone()
}

/// A parameter of kind "anderson" (docs/identify.md): its bounds are the data's mean ± 1 SD
/// and its prior the data's mean and SD, read from the embedded tables, never written in the
/// config.
fn anderson_param(
    p: &ParamSection,
    at: &FieldPath,
    params: &[Parameter],
    v: &mut Validator,
) -> Option<Parameter> {
    use crate::model::strength::AndersonTable;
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
    let why = p.why.clone().unwrap_or_default();
    v.check(why.trim().len() >= 10, at.key("why"), || {
        "justify why this coefficient is identified (`why = \"…\"`)".into()
    });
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
    let (sex, age) = match strength_subject() {
        Ok(s) => s,
        Err(m) => {
            v.error(at.key("direction"), m);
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
    let value = |t: Result<AndersonTable, crate::model::strength::DataError>| {
        let t = t.map_err(|e| e.to_string())?;
        let r = t
            .row(joint, direction, &coef.sex, &coef.age)
            .map_err(|e| e.to_string())?;
        r.coefficient(c)
            .ok_or_else(|| format!("no coefficient `{c}`"))
    };
    let (mean, sd) = match (value(AndersonTable::mean()), value(AndersonTable::sd())) {
        (Ok(m), Ok(s)) => (m, s),
        (Err(e), _) | (_, Err(e)) => {
            v.error(at.key("direction"), e);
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

/// One weighted term of the objective: weight × ((metric − target)/scale)².
#[derive(Debug, Clone, PartialEq)]
pub struct Term {
    /// `figN.<metric key>`, e.g. `fig5.com_err_max_m` or `fig8.angle_rms_err_kn_deg_slow`.
    pub metric: String,
    /// The target (the paper's value unless the config gives one).
    pub target: f64,
    /// The scale: a deviation of one scale costs `weight`.
    pub scale: f64,
    /// The weight.
    pub weight: f64,
}

/// A validated identification config.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// Where it was read from.
    pub origin: String,
    /// Its text (a checkpoint refuses to resume under another).
    pub text: String,
    /// Its name (default: the file's stem).
    pub name: String,
    /// The seed of the CMA-ES streams.
    pub seed: u64,
    /// λ (`None`: the CMA-ES default for the dimension).
    pub population: Option<usize>,
    /// The initial step size in the normalised box (each parameter's range is 1).
    pub sigma0: f64,
    /// The largest number of generations.
    pub max_generations: u64,
    /// Stop when the best objectives of the last 10 generations and the current generation's
    /// objectives span less than this.
    pub tol_fun: Option<f64>,
    /// Stop when the search's widest coordinate spread (normalised) falls below this.
    pub tol_x: Option<f64>,
    /// A duration that replaces every training scenario's \[s\].
    pub duration: Option<f64>,
    /// The iteration limit of each candidate's refit of the strength data (Anderson
    /// parameters; `fit_joint_from`).
    pub refit_max_iter: usize,
    /// Fixed overrides of every run (`key=value`).
    pub sets: Vec<String>,
    /// The parameters.
    pub params: Vec<Parameter>,
    /// The training scenarios (the objective runs these and only these).
    pub training: Vec<String>,
    /// The held-out scenarios (validated once after the search, never in the objective).
    pub held_out: Vec<String>,
    /// The weight on (duration − time stood), per training scenario \[1/s\].
    pub stand_weight: f64,
    /// The weight of the prior term Σ((p − mean)/sd)².
    pub prior_weight: f64,
    /// What a term costs when its metric is missing (a run that did not start, a NaN).
    pub missing_penalty: f64,
    /// The metric terms.
    pub terms: Vec<Term>,
    /// Whether to validate on the held-out scenarios after the search.
    pub validate: bool,
    /// A duration that replaces the held-out runs' \[s\] (default: the scenarios' own).
    pub validation_duration: Option<f64>,
}

/// The figure whose metrics a training scenario yields, and the suffix its metric keys carry
/// (the objective reads only metrics that the training runs alone determine).
#[must_use]
pub fn training_figure(scenario: &str) -> Option<(&'static str, &'static str)> {
    match scenario {
        "stance" => Some(("fig5", "")),
        "squat-slow" => Some(("fig8", "_slow")),
        _ => None,
    }
}

/// The metric keys of Fig. 5 that a stance run alone gives (`study::paper::fig5`).
pub const FIG5_METRICS: [&str; 17] = [
    "stood_s",
    "pelvis_drift_max_m",
    "contact_slide_max_m",
    "com_err_max_m",
    "sway_hp_fe_deg",
    "sway_kn_fe_deg",
    "sway_an_fe_deg",
    "freq_main_hz",
    "tau_err_max_hp_nm",
    "tau_err_max_kn_nm",
    "tau_err_max_an_nm",
    "an_ex_force_mean_n",
    "an_ex_force_p2p_n",
    "an_fx_force_mean_n",
    "an_fx_force_p2p_n",
    "corr_kn_an",
    "corr_hp_an",
];

/// The metric keys of Fig. 8 that the slow squat alone gives (`study::paper::fig8`, the
/// `_slow` ones).
pub const FIG8_SLOW_METRICS: [&str; 8] = [
    "angle_rms_err_hp_deg_slow",
    "angle_rms_err_kn_deg_slow",
    "angle_rms_err_an_deg_slow",
    "hip_x_drift_max_m_slow",
    "stood_s_slow",
    "pelvis_drift_max_m_slow",
    "contact_slide_max_m_slow",
    "pelvis_drift_x_max_m_slow",
];

/// The claim-key prefix of a built-in scenario's claims (`study::claims`).
#[must_use]
pub fn claim_prefix(scenario: &str) -> Option<&'static str> {
    Some(match scenario {
        "stance" => "fig5.stance.",
        "noise" => "fig6.noise.",
        "cocontraction-m005" => "fig7.zeta_m005.",
        "cocontraction-0" => "fig7.zeta_0.",
        "cocontraction-p02" => "fig7.zeta_p02.",
        "squat-slow" => "fig8.squat_slow.",
        "squat-fast" => "fig8.squat_fast.",
        _ => return None,
    })
}

/// The figure whose claims cover a built-in scenario.
#[must_use]
pub fn claim_figure(scenario: &str) -> Option<&'static str> {
    claim_prefix(scenario).and_then(|p| p.split('.').next())
}

impl Config {
    /// Reads and validates a config file.
    ///
    /// # Errors
    /// A [`ModelError`] naming the file, the line and the field of every problem.
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let src = ModelSource::read(path)?;
        let stem = path.file_stem().map_or_else(
            || "identify".to_string(),
            |s| s.to_string_lossy().into_owned(),
        );
        Self::from_source(&src, &stem)
    }

    /// As [`load`](Self::load), from a file's text; `stem` names the run when the file does not.
    ///
    /// # Errors
    /// As [`load`](Self::load).
    #[allow(clippy::too_many_lines)]
    pub fn from_source(src: &ModelSource, stem: &str) -> Result<Self, ModelError> {
        let file: File = src.parse()?;
        let mut v = Validator::new();
        let root = FieldPath::root();
        let head = root.key("identify");
        if let Some(p) = file.identify.population {
            v.check(p >= 2, head.key("population"), || {
                format!("the population must have at least 2 candidates, not {p}")
            });
        }
        let sigma0 = file.identify.sigma0.unwrap_or(0.25);
        v.check(
            sigma0.is_finite() && sigma0 > 0.0 && sigma0 <= 1.0,
            head.key("sigma0"),
            || format!("sigma0 is a fraction of each parameter's range in (0, 1], not {sigma0}"),
        );
        v.check(
            file.identify.max_generations >= 1,
            head.key("max_generations"),
            || "at least one generation".into(),
        );
        for (name, t) in [
            ("tol_fun", file.identify.tol_fun),
            ("tol_x", file.identify.tol_x),
        ] {
            if let Some(t) = t {
                v.positive(t, head.key(name), name);
            }
        }
        if let Some(d) = file.identify.duration {
            v.positive(d, head.key("duration"), "the duration");
        }
        let refit_max_iter = file.identify.refit_max_iter.unwrap_or(300);
        v.check(refit_max_iter >= 1, head.key("refit_max_iter"), || {
            "at least one iteration".into()
        });
        for (k, _) in &file.set {
            if let Err(m) = check_key(k) {
                v.error(root.key("set").key(k), m);
            }
        }

        let mut params = Vec::new();
        for (i, p) in file.param.iter().enumerate() {
            let at = root.key("param").index(i);
            match p.kind.as_deref().unwrap_or("set") {
                "set" => {}
                "anderson" => {
                    if let Some(q) = anderson_param(p, &at, &params, &mut v) {
                        params.push(q);
                    }
                    continue;
                }
                other => {
                    v.error(
                        at.key("kind"),
                        format!("`{other}` is not a kind of parameter (\"set\" or \"anderson\")"),
                    );
                    continue;
                }
            }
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
                } else if params.iter().any(|q: &Parameter| q.keys.contains(k))
                    || file.set.contains_key(k)
                {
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
            params.push(Parameter {
                keys,
                lower,
                upper,
                mean,
                sd,
                why,
                anderson: None,
            });
        }
        v.check(!file.param.is_empty(), root.key("param"), || {
            "declare at least one parameter ([[param]])".into()
        });

        let tr = root.key("training");
        let names: Vec<&str> = BUILT_IN.iter().map(|(n, _)| *n).collect();
        for (field, list) in [
            ("scenarios", &file.training.scenarios),
            ("held_out", &file.training.held_out),
        ] {
            for (j, s) in list.iter().enumerate() {
                v.check(names.contains(&s.as_str()), tr.key(field).index(j), || {
                    format!("`{s}` is not a built-in scenario ({})", names.join(", "))
                });
                v.check(!list[..j].contains(s), tr.key(field).index(j), || {
                    format!("`{s}` is listed twice")
                });
            }
        }
        v.check(
            !file.training.scenarios.is_empty(),
            tr.key("scenarios"),
            || "name at least one training scenario".into(),
        );
        for (j, s) in file.training.scenarios.iter().enumerate() {
            v.check(
                !file.training.held_out.contains(s),
                tr.key("scenarios").index(j),
                || format!("`{s}` is held out: a held-out scenario must never enter the objective"),
            );
        }

        let ob = root.key("objective");
        for (name, w) in [
            ("stand_weight", file.objective.stand_weight),
            ("prior_weight", file.objective.prior_weight),
            ("missing_penalty", file.objective.missing_penalty),
        ] {
            v.non_negative(w, ob.key(name), name);
        }
        let mut terms = Vec::new();
        for (i, t) in file.objective.term.iter().enumerate() {
            let at = ob.key("term").index(i);
            let (fig, key) = t.metric.split_once('.').unwrap_or(("", ""));
            let source = file
                .training
                .scenarios
                .iter()
                .find(|s| training_figure(s).is_some_and(|(f, _)| f == fig));
            let known = match fig {
                "fig5" => FIG5_METRICS.contains(&key),
                "fig8" => FIG8_SLOW_METRICS.contains(&key),
                _ => false,
            };
            if !known {
                v.error(
                    at.key("metric"),
                    format!(
                        "`{}` is not a metric of a training run: `fig5.<key>` (stance: {}) or \
                         `fig8.<key>` (the slow squat: {})",
                        t.metric,
                        FIG5_METRICS.join(", "),
                        FIG8_SLOW_METRICS.join(", ")
                    ),
                );
            } else if source.is_none() {
                v.error(
                    at.key("metric"),
                    format!(
                        "`{}` comes from the {} run, which is not a training scenario",
                        t.metric,
                        if fig == "fig5" {
                            "stance"
                        } else {
                            "squat-slow"
                        }
                    ),
                );
            }
            let target = t.target.or_else(|| paper_value(fig, key));
            if known && target.is_none() {
                v.error(
                    at.key("target"),
                    format!("the paper reports no `{}`: give a target", t.metric),
                );
            }
            v.positive(t.scale, at.key("scale"), "the scale");
            v.non_negative(t.weight, at.key("weight"), "the weight");
            terms.push(Term {
                metric: t.metric.clone(),
                target: target.unwrap_or(f64::NAN),
                scale: t.scale,
                weight: t.weight,
            });
        }
        let (validate, validation_duration) = file
            .validation
            .as_ref()
            .map_or((true, None), |s| (s.run, s.duration));
        if let Some(d) = validation_duration {
            v.positive(d, root.key("validation").key("duration"), "the duration");
        }
        src.finish(v)?;

        Ok(Self {
            origin: src.origin.clone(),
            text: src.text.clone(),
            name: file.identify.name.unwrap_or_else(|| stem.to_string()),
            seed: file.identify.seed,
            population: file.identify.population,
            sigma0,
            max_generations: file.identify.max_generations,
            tol_fun: file.identify.tol_fun,
            tol_x: file.identify.tol_x,
            duration: file.identify.duration,
            refit_max_iter,
            sets: file
                .set
                .iter()
                .map(|(k, v): (&String, &Value)| format!("{k}={v}"))
                .collect(),
            params,
            training: file.training.scenarios,
            held_out: file.training.held_out,
            stand_weight: file.objective.stand_weight,
            prior_weight: file.objective.prior_weight,
            missing_penalty: file.objective.missing_penalty,
            terms,
            validate,
            validation_duration,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::metrics::Metrics;
    use crate::study::claims::{Limits, claims_of};

    /// Every built-in scenario's prefix names claims that `study::claims` makes, so that the
    /// held-out validation finds each held-out scenario's claims (a prefix that matched none
    /// would file them as "not held out").
    #[test]
    fn every_scenario_prefix_names_claims_of_its_figure() {
        let lim = Limits::paper().expect("paper.toml");
        for sc in [
            "stance",
            "noise",
            "cocontraction-m005",
            "cocontraction-0",
            "cocontraction-p02",
            "squat-slow",
            "squat-fast",
        ] {
            let (prefix, fig) = (claim_prefix(sc).expect(sc), claim_figure(sc).expect(sc));
            let keys: Vec<String> = claims_of(fig, &Metrics::default(), &lim)
                .into_iter()
                .map(|c| c.key)
                .collect();
            assert!(
                keys.iter().any(|k| k.starts_with(prefix)),
                "{sc}: no claim of {fig} starts with {prefix}: {keys:?}"
            );
        }
        assert_eq!(claim_prefix("my_scenario.toml"), None);
    }
}
