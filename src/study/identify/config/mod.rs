//! The identification config file (`synmove identify <config.toml>`): its schema, parsing and
//! validation. Every problem is reported at once with the file, the line and the field
//! (the model files' [`ModelError`] machinery). The schema is documented in docs/identify.md.

mod file;
mod param;

use std::path::Path;

use toml::Value;

use crate::model::{FieldPath, ModelError, ModelSource, Validator};
use crate::sim::scenario::{BUILT_IN, check_key};
use crate::study::paper::paper_value;
use file::{File, Head, SplitSection, TermSection};
pub use param::{ANDERSON_COEFFICIENTS, AndersonCoefficient, Parameter};
use param::{anderson_param, set_param};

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
    pub fn from_source(src: &ModelSource, stem: &str) -> Result<Self, ModelError> {
        let file: File = src.parse()?;
        let mut v = Validator::new();
        let root = FieldPath::root();
        let (sigma0, refit_max_iter) = check_head(&file.identify, &root.key("identify"), &mut v);
        for (k, _) in &file.set {
            if let Err(m) = check_key(k) {
                v.error(root.key("set").key(k), m);
            }
        }
        let params = params_of(&file, &root, &mut v);
        check_split(&file.training, &root.key("training"), &mut v);
        let terms = terms_of(&file, &root.key("objective"), &mut v);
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

/// Checks the `[identify]` section (at `head`): the search's settings. Returns σ₀ and the
/// refit's iteration limit with their defaults.
fn check_head(identify: &Head, head: &FieldPath, v: &mut Validator) -> (f64, usize) {
    if let Some(p) = identify.population {
        v.check(p >= 2, head.key("population"), || {
            format!("the population must have at least 2 candidates, not {p}")
        });
    }
    let sigma0 = identify.sigma0.unwrap_or(0.25);
    v.check(
        sigma0.is_finite() && sigma0 > 0.0 && sigma0 <= 1.0,
        head.key("sigma0"),
        || format!("sigma0 is a fraction of each parameter's range in (0, 1], not {sigma0}"),
    );
    v.check(
        identify.max_generations >= 1,
        head.key("max_generations"),
        || "at least one generation".into(),
    );
    for (name, t) in [("tol_fun", identify.tol_fun), ("tol_x", identify.tol_x)] {
        if let Some(t) = t {
            v.positive(t, head.key(name), name);
        }
    }
    if let Some(d) = identify.duration {
        v.positive(d, head.key("duration"), "the duration");
    }
    let refit_max_iter = identify.refit_max_iter.unwrap_or(300);
    v.check(refit_max_iter >= 1, head.key("refit_max_iter"), || {
        "at least one iteration".into()
    });
    (sigma0, refit_max_iter)
}

/// The `[[param]]` entries as parameters, each checked by its kind.
fn params_of(file: &File, root: &FieldPath, v: &mut Validator) -> Vec<Parameter> {
    let mut params = Vec::new();
    for (i, p) in file.param.iter().enumerate() {
        let at = root.key("param").index(i);
        match p.kind.as_deref().unwrap_or("set") {
            "set" => {}
            "anderson" => {
                if let Some(q) = anderson_param(p, &at, &params, v) {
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
        let q = set_param(p, &at, &params, &file.set, v);
        params.push(q);
    }
    v.check(!file.param.is_empty(), root.key("param"), || {
        "declare at least one parameter ([[param]])".into()
    });
    params
}

/// Checks the `[training]` section (at `tr`): built-in scenarios, each listed once, none both
/// trained on and held out.
fn check_split(training: &SplitSection, tr: &FieldPath, v: &mut Validator) {
    let names: Vec<&str> = BUILT_IN.iter().map(|(n, _)| *n).collect();
    for (field, list) in [
        ("scenarios", &training.scenarios),
        ("held_out", &training.held_out),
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
    v.check(!training.scenarios.is_empty(), tr.key("scenarios"), || {
        "name at least one training scenario".into()
    });
    for (j, s) in training.scenarios.iter().enumerate() {
        v.check(
            !training.held_out.contains(s),
            tr.key("scenarios").index(j),
            || format!("`{s}` is held out: a held-out scenario must never enter the objective"),
        );
    }
}

/// Checks the `[objective]` section (at `ob`): its weights, and its terms as objective terms.
fn terms_of(file: &File, ob: &FieldPath, v: &mut Validator) -> Vec<Term> {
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
        terms.push(term_of(t, &at, &file.training.scenarios, v));
    }
    terms
}

/// One `[[objective.term]]` (at `at`) as a term: a metric that a training run alone gives,
/// its target (the paper's unless given), scale and weight.
fn term_of(t: &TermSection, at: &FieldPath, training: &[String], v: &mut Validator) -> Term {
    let (fig, key) = t.metric.split_once('.').unwrap_or(("", ""));
    let source = training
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
    Term {
        metric: t.metric.clone(),
        target: target.unwrap_or(f64::NAN),
        scale: t.scale,
        weight: t.weight,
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
