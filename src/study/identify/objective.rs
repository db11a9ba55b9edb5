//! The objective: a candidate's overrides (with the strength data refitted for the data
//! parameters), its training runs, and J term by term.

use super::*;

/// Why a candidate's strength data cannot be refitted ([`Evaluator::strength_fits`]): the data
/// parameter it is about, or the fit's error as the source.
#[derive(Debug, Clone, thiserror::Error)]
pub enum RefitError {
    /// The overrides do not give a model (a malformed `key=value`, a key or a value the model
    /// refuses).
    #[error("the overrides do not apply to the built-in model")]
    Model(#[source] SimError),
    /// The model has no `[strength]` section to refit.
    #[error("the model has no [strength] section to refit")]
    NoStrength,
    /// A data parameter's joint is not one of the model's `[strength]` section.
    #[error("`{param}`: the model's [strength] section has no joint `{joint}`")]
    NoJoint {
        /// The parameter (`anderson.<joint>.<direction>.<coefficient>`).
        param: String,
        /// Its joint.
        joint: String,
    },
    /// A data parameter moves a row of another subject than the model's `[strength]` one.
    #[error("`{param}` moves the row {row} but the model's [strength] subject is {subject}")]
    OtherSubject {
        /// The parameter.
        param: String,
        /// The row's sex and age group, `sex,age`.
        row: String,
        /// The model's, `sex,age`.
        subject: String,
    },
    /// The data table has no row that a data parameter moves.
    #[error("`{0}`: no such data row")]
    NoRow(String),
    /// A data parameter's coefficient is none of the row's.
    #[error("`{0}`: no such coefficient")]
    NoCoefficient(String),
    /// The fit itself (the model's subject or plant, the data, a joint).
    #[error(transparent)]
    Fit(#[from] FitError),
}

/// One candidate's objective, term by term.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// J.
    #[serde(with = "json::num")]
    pub objective: f64,
    /// The contributions to J by name (`stand.<scenario>`, the term's metric, `prior`).
    #[serde(with = "json::named")]
    pub terms: Vec<(String, f64)>,
    /// The metrics the training runs gave (`figN.<key>`).
    #[serde(with = "json::named")]
    pub metrics: Vec<(String, f64)>,
    /// The scenarios that were run, in order (the training list, nothing else).
    pub ran: Vec<String>,
}

/// The objective of a config: runs the training scenarios, and only them.
#[derive(Debug, Clone)]
pub struct Evaluator<'a> {
    cfg: &'a Config,
}

impl<'a> Evaluator<'a> {
    /// The evaluator of `cfg`.
    #[must_use]
    pub fn new(cfg: &'a Config) -> Self {
        Self { cfg }
    }

    /// The overrides of every run at parameter values `p`: the config's fixed ones, then the
    /// parameters' keys, then (with Anderson parameters) the refitted joints' MTU values on
    /// every side ([`strength_fits`](Self::strength_fits)).
    ///
    /// # Errors
    /// A [`RefitError`]: a refit that cannot be set up (the model, its `[strength]` section, a
    /// data row) or that fails.
    pub fn sets(&self, p: &[f64]) -> Result<Vec<String>, RefitError> {
        self.prepare(p).map(|(s, _)| s)
    }

    /// [`sets`](Self::sets) with the refit they came from.
    pub(super) fn prepare(&self, p: &[f64]) -> Result<(Vec<String>, Refit), RefitError> {
        let refit = self.strength_fits(p)?;
        let mut s = self.key_sets(p);
        s.extend(fit_sets(&refit));
        Ok((s, refit))
    }

    fn key_sets(&self, p: &[f64]) -> Vec<String> {
        let mut s = self.cfg.sets.clone();
        s.extend(param_sets(&self.cfg.params, p));
        s
    }

    fn means(&self) -> Vec<f64> {
        self.cfg.params.iter().map(|q| q.mean).collect()
    }

    fn model(&self, sets: &[String]) -> Result<ModelFile, RefitError> {
        let model_sets: Vec<(String, toml::Value)> = sets
            .iter()
            .map(|s| split_set(s))
            .collect::<Result<Vec<_>, _>>()
            .map_err(RefitError::Model)?
            .into_iter()
            .filter(|(k, _)| !is_scenario_key(k))
            .collect();
        apply_model_overrides(&ModelFile::default_source(), &model_sets).map_err(RefitError::Model)
    }

    /// The joints whose data rows the Anderson parameters move, refitted to the data with the
    /// candidate's coefficients (`fit-muscles`' least squares, from the fit to the means), in
    /// the order of the model's `[strength]` section; empty without Anderson parameters.
    ///
    /// # Errors
    /// As [`sets`](Self::sets).
    pub fn strength_fits(&self, p: &[f64]) -> Result<Refit, RefitError> {
        let coefs: Vec<(&AndersonCoefficient, f64)> = self
            .cfg
            .params
            .iter()
            .zip(p)
            .filter_map(|(q, &v)| q.anderson.as_ref().map(|a| (a, v)))
            .collect();
        if coefs.is_empty() {
            return Ok(Refit::default());
        }
        let model = self.model(&self.key_sets(p))?;
        let spec = model.strength.as_ref().ok_or(RefitError::NoStrength)?;
        let touched: Vec<&StrengthJointSpec> = spec
            .joint
            .iter()
            .filter(|j| coefs.iter().any(|(a, _)| a.joint == j.joint))
            .collect();
        for (a, _) in &coefs {
            if !touched.iter().any(|j| j.joint == a.joint) {
                return Err(RefitError::NoJoint {
                    param: a.name(),
                    joint: a.joint.clone(),
                });
            }
            if (a.sex.as_str(), a.age.as_str()) != (spec.sex.as_str(), spec.age.as_str()) {
                return Err(RefitError::OtherSubject {
                    param: a.name(),
                    row: format!("{},{}", a.sex, a.age),
                    subject: format!("{},{}", spec.sex, spec.age),
                });
            }
        }
        let subject = spec.subject(&model)?;
        let side = spec.sides.first().ok_or(FitError::NoSides)?;
        let plant = Plant::from_model(&model).map_err(FitError::from)?;
        let mean = AndersonTable::mean().map_err(FitError::from)?;
        // Every candidate's refit starts at the fit to the means, made once per process on
        // the model with the fixed overrides and the other parameters at their means.
        let base_sets = self.key_sets(&self.means());
        let nominal = nominal_fits(&base_sets, &touched, side, || {
            let base = self.model(&base_sets)?;
            let bspec = base.strength.as_ref().ok_or(RefitError::NoStrength)?;
            let bplant = Plant::from_model(&base).map_err(FitError::from)?;
            let bsubject = bspec.subject(&base)?;
            touched
                .iter()
                .map(|j| fit_joint(&bplant, bspec, bsubject, &mean, j, side))
                .collect::<Result<_, _>>()
                .map_err(RefitError::from)
        })?;
        let mut table = mean.clone();
        for (a, v) in &coefs {
            let row = table
                .rows
                .iter_mut()
                .find(|r| {
                    r.joint == a.joint
                        && r.direction == a.direction
                        && r.sex == a.sex
                        && r.age == a.age
                })
                .ok_or_else(|| RefitError::NoRow(a.name()))?;
            *row.coefficient_mut(&a.coefficient)
                .ok_or_else(|| RefitError::NoCoefficient(a.name()))? = *v;
        }
        touched
            .iter()
            .zip(nominal.iter())
            .map(|(j, from)| {
                let opts = LmOptions {
                    max_iter: self.cfg.refit_max_iter,
                    ..LmOptions::default()
                };
                fit_joint_from(&plant, spec, subject, &table, j, from, opts)
            })
            .collect::<Result<_, _>>()
            .map(|fits| Refit {
                fits,
                sides: spec.sides.clone(),
            })
            .map_err(RefitError::from)
    }

    /// J at parameter values `p` (never fails: a run that cannot start stood 0 s and gives no
    /// metrics; a panic inside a run is caught as such a run).
    #[must_use]
    pub fn evaluate(&self, p: &[f64]) -> Evaluation {
        let cfg = self.cfg;
        let mut terms = Vec::new();
        let mut metrics: Vec<(String, f64)> = Vec::new();
        let mut ran = Vec::new();
        // A candidate whose data cannot be refitted runs nothing: every term is missing.
        let prepared = self.prepare(p);
        let runnable = prepared.is_ok();
        let (sets, refit) = prepared.unwrap_or_default();
        for f in &refit.fits {
            metrics.extend(fit_metrics(f));
        }
        for name in cfg.training.iter().filter(|_| runnable) {
            // The split is enforced by the config; this keeps it true for any `Config` value.
            if cfg.held_out.contains(name) {
                continue;
            }
            ran.push(name.clone());
            let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                run_scenario(name, &sets, cfg.duration, &mut |_| {})
            }))
            .unwrap_or_else(|_| Err(SimError::Panicked("a training run".into())));
            let duration = match &run {
                Ok(r) => r.scenario.run.duration,
                Err(_) => cfg.duration.unwrap_or(0.0),
            };
            let stood = run.as_ref().map_or(0.0, stood);
            terms.push((
                format!("stand.{name}"),
                cfg.stand_weight * (duration - stood).max(0.0),
            ));
            if let Ok(r) = &run {
                metrics.extend(figure_metrics(name, r));
            }
        }
        for t in &cfg.terms {
            let m = metrics
                .iter()
                .find(|(k, _)| *k == t.metric)
                .map_or(f64::NAN, |(_, v)| *v);
            let c = t.weight * ((m - t.target) / t.scale).powi(2);
            terms.push((
                t.metric.clone(),
                if c.is_finite() {
                    c
                } else {
                    cfg.missing_penalty
                },
            ));
        }
        let prior: f64 = cfg
            .params
            .iter()
            .zip(p)
            .map(|(q, &v)| ((v - q.mean) / q.sd).powi(2))
            .sum();
        terms.push(("prior".into(), cfg.prior_weight * prior));
        Evaluation {
            objective: terms.iter().map(|(_, c)| c).sum(),
            terms,
            metrics,
            ran,
        }
    }
}

/// The fits to the data means, made once per process for each base model and set of joints
/// (the search, its setup check, the validation and the written model share them).
pub(super) fn nominal_fits(
    base_sets: &[String],
    joints: &[&StrengthJointSpec],
    side: &str,
    fit: impl FnOnce() -> Result<Vec<JointFit>, RefitError>,
) -> Result<Vec<JointFit>, RefitError> {
    type Cache = std::sync::Mutex<Vec<(String, Result<Vec<JointFit>, RefitError>)>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let key = format!(
        "{}|{}|{side}",
        base_sets.join("\n"),
        joints
            .iter()
            .map(|j| j.joint.as_str())
            .collect::<Vec<_>>()
            .join(",")
    );
    let cache = CACHE.get_or_init(Cache::default);
    if let Ok(c) = cache.lock()
        && let Some((_, r)) = c.iter().find(|(k, _)| *k == key)
    {
        return r.clone();
    }
    let r = fit();
    if let Ok(mut c) = cache.lock() {
        c.push((key, r.clone()));
    }
    r
}

/// Joints refitted to a candidate's strength data, and the sides of the model's `[strength]`
/// section their values go to (empty without data parameters).
#[derive(Debug, Clone, Default)]
pub struct Refit {
    /// One fit per touched joint, on the first side.
    pub fits: Vec<JointFit>,
    /// Every side the fits are written to (by symmetry, as `fit-muscles`).
    pub sides: Vec<String>,
}

impl Refit {
    /// Each refitted MTU on every side: its `[[mtu]]` name, its values, its direction's score
    /// and the joint's fit.
    fn mtus(&self) -> impl Iterator<Item = (String, MtuValues, DirectionScore, &JointFit)> {
        self.fits.iter().flat_map(move |f| {
            [
                (&f.extensor, f.extensor_values, f.extension),
                (&f.flexor, f.flexor_values, f.flexion),
            ]
            .into_iter()
            .flat_map(move |(name, v, score)| {
                let base = name.strip_suffix(&format!("_{}", f.side)).unwrap_or(name);
                self.sides
                    .iter()
                    .map(move |side| (format!("{base}_{side}"), v, score, f))
            })
        })
    }
}

/// The `key=value` overrides that put refitted joints' MTU values into a model, on every
/// side of the `[strength]` section (the first side's fit, by symmetry, as `fit-muscles`).
#[must_use]
pub fn fit_sets(refit: &Refit) -> Vec<String> {
    refit
        .mtus()
        .flat_map(|(name, v, _, _)| {
            v.fields()
                .map(|(k, x)| format!("mtu[{name}].{k}={}", toml::Value::Float(x)))
        })
        .collect()
}

/// Where refitted MTU values come from: the mean table with the candidate's coefficients.
#[must_use]
pub fn anderson_origin(cfg: &Config, p: &[f64]) -> String {
    let moved: Vec<String> = cfg
        .params
        .iter()
        .zip(p)
        .filter_map(|(q, &v)| {
            q.anderson
                .as_ref()
                .map(|a| format!("{} = {}", a.name(), toml::Value::Float(v)))
        })
        .collect();
    format!(
        "{} with {} (synmove identify {})",
        crate::model::strength::ANDERSON_MEAN_ORIGIN,
        moved.join(", "),
        cfg.origin
    )
}

/// The `identified` provenance of refitted MTUs (as `fit-muscles --write` writes it), as
/// overrides.
pub(super) fn fit_provenance_sets(refit: &Refit, origin: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (name, _, score, f) in refit.mtus() {
        let k = format!("mtu[{name}].identified");
        out.push(format!(
            "{k}.data={}",
            toml::Value::String(origin.to_string())
        ));
        out.push(format!(
            "{k}.rows=[{}]",
            f.rows
                .iter()
                .map(|r| toml::Value::String(r.clone()).to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ));
        out.push(format!("{k}.objective={}", toml::Value::Float(f.objective)));
        out.push(format!("{k}.rms_rel={}", toml::Value::Float(score.rms_rel)));
        out.push(format!(
            "{k}.passive_err_rel={}",
            toml::Value::Float(f.passive_err_rel)
        ));
        out.push(format!(
            "{k}.peak_angle_deg=[{}, {}]",
            toml::Value::Float(score.peak_angle_deg_model),
            toml::Value::Float(score.peak_angle_deg_data)
        ));
    }
    out
}

/// A refit's residual scores, as metrics `strength.<joint>.…` (reported, not in the
/// objective unless a term names them).
pub(super) fn fit_metrics(f: &JointFit) -> Vec<(String, f64)> {
    let j = &f.joint;
    vec![
        (format!("strength.{j}.objective"), f.objective),
        (
            format!("strength.{j}.rms_rel_extension"),
            f.extension.rms_rel,
        ),
        (format!("strength.{j}.rms_rel_flexion"), f.flexion.rms_rel),
        (
            format!("strength.{j}.peak_err_deg_extension"),
            f.extension.peak_angle_deg_model - f.extension.peak_angle_deg_data,
        ),
        (
            format!("strength.{j}.peak_err_deg_flexion"),
            f.flexion.peak_angle_deg_model - f.flexion.peak_angle_deg_data,
        ),
        (format!("strength.{j}.passive_err_rel"), f.passive_err_rel),
    ]
}

/// The figure metrics a training run gives alone, as `figN.<key>`.
pub(super) fn figure_metrics(name: &str, r: &ScenarioRun) -> Vec<(String, f64)> {
    let Some((fig, suffix)) = training_figure(name) else {
        return Vec::new();
    };
    let m = match fig {
        "fig5" => fig5(r).metrics,
        _ => match controller_names(r) {
            // Fig. 8 from the slow squat in both places; only its `_slow` metrics are kept.
            Ok((dofs, mtus)) => fig8(r, r, &dofs, &mtus).metrics,
            Err(_) => return Vec::new(),
        },
    };
    m.0.into_iter()
        .filter(|(k, _)| suffix.is_empty() || k.ends_with(suffix))
        .filter(|(k, _)| !k.starts_with("j_lambda_theta"))
        .map(|(k, v)| (format!("{fig}.{k}"), v))
        .collect()
}
