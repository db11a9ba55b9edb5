//! The identification of a joint's flexion–extension MTU pair from Anderson et al. (2007)
//! (`synmove model fit-muscles`).
//!
//! Per joint the ten parameters (F_max, l_CEopt, l_SEE0, L_PEE0, F_PEE of the extensor and of
//! the flexor) are fitted together by least squares ([`super::lm`]) to
//!
//! - the extensor's active torque (u = 1 minus u = 0) against the extension row's T_act over
//!   the joint's active range, each residual divided by the row's peak torque;
//! - the flexor's active torque against the flexion row's T_act, likewise;
//! - the pair's passive torque (u = 0) against the extension row's T_pas over the passive
//!   range, each residual divided by its tolerance max(2 N m, 0.2 |T_pas|) and weighted by
//!   `passive_weight`;
//! - a weak prior (`prior_weight`, `prior_sd`) pulling each MTU's L_PEE0 and ln F_PEE towards
//!   the shared set's: one joint's passive curve cannot separate the two MTUs' PEEs, and where
//!   the data ask for no passive force at all any slack PEE would do.
//!
//! The objective holds the data and the model's anatomy (paths, MTU laws) only: no simulation
//! outcome. The paths enter as they are (via points and via-ellipses); ν_PEE keeps the shared
//! set's value. The start is computed from the data alone (F_max from the peak torque over the
//! moment arm there, l_CEopt from the curve's width, l_SEE0 from docs/model.md's closed form at the
//! peak), never from the model file's current values, so a fit run twice gives the same
//! numbers. Parameters are fitted in logarithms (L_PEE0 linearly), within fixed bounds.

mod problem;

use serde::Serialize;

use super::lm::{LmOptions, minimise};
use super::{AndersonTable, FitError, StrengthJointSpec, StrengthSpec, Subject, peak};
use crate::model::ModelFile;
use crate::plant::assembly::Plant;
use crate::plant::muscle::{InvalidParameter, MtuParams, MuscleParameterSet};
use problem::JointProblem;

/// The identified parameters of one MTU.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MtuValues {
    /// F_max \[N\].
    pub f_max: f64,
    /// l_CEopt \[m\].
    pub l_ce_opt: f64,
    /// l_SEE0 \[m\].
    pub l_see0: f64,
    /// L_PEE0 \[l_CEopt\].
    pub l_pee0: f64,
    /// F_PEE \[F_max\].
    pub f_pee: f64,
}

impl MtuValues {
    /// The values by their `[[mtu]]` field names, in the order the model file writes them.
    #[must_use]
    pub fn fields(&self) -> [(&'static str, f64); 5] {
        [
            ("f_max", self.f_max),
            ("l_ce_opt", self.l_ce_opt),
            ("l_see0", self.l_see0),
            ("l_pee0", self.l_pee0),
            ("f_pee", self.f_pee),
        ]
    }

    /// The runtime parameters with these values on the shared set.
    ///
    /// # Errors
    /// A value the MTU model rejects.
    pub fn params(&self, shared: MuscleParameterSet) -> Result<MtuParams, InvalidParameter> {
        let mut set = shared;
        set.l_pee0_rel = self.l_pee0;
        set.f_pee_rel = self.f_pee;
        MtuParams::new(set, self.f_max, self.l_ce_opt, self.l_see0)
    }
}

/// A joint's curves, model and data, on one grid of Anderson angles.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointCurves {
    /// Anderson angles \[deg\].
    pub angles_deg: Vec<f64>,
    /// The extensor's active torque, extension positive \[N m\].
    pub model_active_ext: Vec<f64>,
    /// The flexor's active torque, flexion positive \[N m\].
    pub model_active_flex: Vec<f64>,
    /// The pair's passive torque, extension positive \[N m\].
    pub model_passive: Vec<f64>,
    /// The data's active extension torque \[N m\].
    pub data_active_ext: Vec<f64>,
    /// The data's active flexion torque \[N m\].
    pub data_active_flex: Vec<f64>,
    /// The data's passive torque, extension positive \[N m\].
    pub data_passive: Vec<f64>,
}

/// How a joint's curves compare with the data (the targets in brackets).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DirectionScore {
    /// Peak angle, model \[deg\].
    pub peak_angle_deg_model: f64,
    /// Peak angle, data \[deg\].
    pub peak_angle_deg_data: f64,
    /// RMS of (model − data) over the active range over the data's peak.
    pub rms_rel: f64,
}

/// One joint side's fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointFit {
    /// Anderson's joint name.
    pub joint: String,
    /// The fitted side's suffix.
    pub side: String,
    /// The extensor's name (with side).
    pub extensor: String,
    /// The flexor's name (with side).
    pub flexor: String,
    /// The extensor's values.
    pub extensor_values: MtuValues,
    /// The flexor's values.
    pub flexor_values: MtuValues,
    /// The extension and flexion rows' keys.
    pub rows: [String; 2],
    /// The objective at the optimum.
    pub objective: f64,
    /// LM iterations.
    pub iterations: usize,
    /// Extension direction.
    pub extension: DirectionScore,
    /// Flexion direction.
    pub flexion: DirectionScore,
    /// Largest passive error over its tolerance max(2 N m, 20 %) within the passive range.
    pub passive_err_rel: f64,
}

/// The passive tolerance of the targets: max(2 N m, 20 % of |T_pas|).
#[must_use]
pub fn passive_tolerance(t_pas: f64) -> f64 {
    (0.2 * t_pas.abs()).max(2.0)
}

fn rms_rel(model: &[f64], data: &[f64], peak: f64) -> f64 {
    let n = model.len().max(1) as f64;
    (model
        .iter()
        .zip(data)
        .map(|(m, d)| (m - d).powi(2))
        .sum::<f64>()
        / n)
        .sqrt()
        / peak
}

fn score(angles: &[f64], model: &[f64], data: &[f64], peak_data: f64) -> DirectionScore {
    DirectionScore {
        peak_angle_deg_model: peak(angles, model).0,
        peak_angle_deg_data: peak(angles, data).0,
        rms_rel: rms_rel(model, data, peak_data),
    }
}

fn passive_err(model: &[f64], data: &[f64]) -> f64 {
    model
        .iter()
        .zip(data)
        .map(|(m, d)| ((m - d) / passive_tolerance(*d)).abs())
        .fold(0.0, f64::max)
}

/// Fits one joint of the `[strength]` section on `side` (module docs).
///
/// # Errors
/// A [`FitError::Joint`] naming the joint and the side: a missing data row, DoF or MTU, or
/// fitted values the MTU model rejects.
pub fn fit_joint(
    plant: &Plant,
    spec: &StrengthSpec,
    subject: Subject,
    table: &AndersonTable,
    joint: &StrengthJointSpec,
    side: &str,
) -> Result<JointFit, FitError> {
    let in_joint = |e: FitError| e.in_joint(&joint.joint, side);
    let prob = JointProblem::new(plant, spec, subject, table, joint, side).map_err(in_joint)?;
    let mut x0 = Vec::with_capacity(10);
    x0.extend(prob.start(&prob.ext_row, &prob.ext_active));
    x0.extend(prob.start(&prob.flex_row, &prob.flex_active));
    // Starts: the data-derived one, and with both CEs shorter and longer by 1.5 (the width
    // the curve asks for is the least certain part of the start).
    let starts: Vec<Vec<f64>> = [1.0, 1.0 / 1.5, 1.5]
        .iter()
        .map(|&scale| {
            let mut xs = x0.clone();
            for o in [0, 5] {
                let (lopt, lsee) = (xs[o + 1].exp(), xs[o + 2].exp());
                let l_mtu = lopt + lsee;
                let lopt2 = (lopt * scale).min(0.8 * l_mtu);
                xs[o + 1] = lopt2.ln();
                xs[o + 2] = (l_mtu - lopt2).max(0.01).ln();
            }
            xs
        })
        .collect();
    fit_from_starts(&prob, spec, joint, side, &starts, LmOptions::default()).map_err(in_joint)
}

/// Fits one joint side as [`fit_joint`] does, from one start: the values of an earlier fit
/// `from` of the same joint on its side (to other data, for example the mean table's), with solver
/// settings `opts`. This is a continuation: for data close to `from`'s it lands in the minimum
/// nearest to `from`'s, where [`fit_joint`]'s three data-derived starts search more widely at
/// three times the cost (`synmove identify` refits every candidate's Anderson coefficients
/// this way, from the fit to the means, with an iteration limit: the knee's and the hip's
/// minima lie in valleys so flat that 2000 iterations from the minimum still creep along them,
/// by 0.3 % in F_max, at no visible change of the objective).
///
/// # Errors
/// As [`fit_joint`].
pub fn fit_joint_from(
    plant: &Plant,
    spec: &StrengthSpec,
    subject: Subject,
    table: &AndersonTable,
    joint: &StrengthJointSpec,
    from: &JointFit,
    opts: LmOptions,
) -> Result<JointFit, FitError> {
    let side = from.side.as_str();
    let in_joint = |e: FitError| e.in_joint(&joint.joint, side);
    let prob = JointProblem::new(plant, spec, subject, table, joint, side).map_err(in_joint)?;
    let x = |v: &MtuValues| {
        [
            v.f_max.ln(),
            v.l_ce_opt.ln(),
            v.l_see0.ln(),
            v.l_pee0,
            v.f_pee.ln(),
        ]
    };
    let mut start = Vec::with_capacity(10);
    start.extend(x(&from.extensor_values));
    start.extend(x(&from.flexor_values));
    fit_from_starts(&prob, spec, joint, side, &[start], opts).map_err(in_joint)
}

/// The least-squares fit from each start, the best kept.
fn fit_from_starts(
    prob: &JointProblem<'_>,
    spec: &StrengthSpec,
    joint: &StrengthJointSpec,
    side: &str,
    starts: &[Vec<f64>],
    opts: LmOptions,
) -> Result<JointFit, FitError> {
    let subject = prob.subject;
    let one = |lpee: [f64; 2]| {
        [
            (10f64.ln(), 2e4f64.ln()),
            (0.01f64.ln(), 0.5f64.ln()),
            (0.005f64.ln(), 1f64.ln()),
            (lpee[0], lpee[1]),
            (1e-4f64.ln(), 20f64.ln()),
        ]
    };
    let b = one(spec.l_pee0_bounds);
    let lower: Vec<f64> = b.iter().chain(&b).map(|p| p.0).collect();
    let upper: Vec<f64> = b.iter().chain(&b).map(|p| p.1).collect();
    let m = prob.n_residuals();
    let mut best: Option<super::lm::LmResult> = None;
    for xs in starts {
        let res = minimise(|x, out| prob.residuals(x, out), xs, &lower, &upper, m, opts);
        if best.as_ref().is_none_or(|b| res.cost < b.cost) {
            best = Some(res);
        }
    }
    let res = best.ok_or(FitError::NoStart)?;
    let (ve, vf) = JointProblem::values(&res.x);
    let extensor = format!("{}_{side}", joint.extensor);
    let flexor = format!("{}_{side}", joint.flexor);
    let values = |v: &MtuValues, mtu: &str| {
        v.params(prob.set).map_err(|source| FitError::Values {
            mtu: mtu.to_string(),
            source,
        })
    };
    let (ex, fx) = (values(&ve, &extensor)?, values(&vf, &flexor)?);
    let (me, mf, mp) = prob.model(&ex, &fx);
    let (de, df, dp) = prob.data.clone();
    Ok(JointFit {
        joint: joint.joint.clone(),
        side: side.to_string(),
        extensor,
        flexor,
        extensor_values: ve,
        flexor_values: vf,
        rows: [prob.ext_row.key(), prob.flex_row.key()],
        objective: res.cost,
        iterations: res.iterations,
        extension: score(&prob.active_deg, &me, &de, prob.ext_row.peak(&subject)),
        flexion: score(&prob.active_deg, &mf, &df, prob.flex_row.peak(&subject)),
        passive_err_rel: passive_err(&mp, &dp),
    })
}

/// A model's curves against the data for one joint side, on the union of its active and
/// passive grids (Anderson angles), with the model's own MTU parameters.
///
/// # Errors
/// A [`FitError::Joint`] naming the joint and the side: a missing data row, DoF or MTU.
pub fn joint_curves(
    plant: &Plant,
    spec: &StrengthSpec,
    subject: Subject,
    table: &AndersonTable,
    joint: &StrengthJointSpec,
    side: &str,
) -> Result<(JointCurves, DirectionScore, DirectionScore, f64), FitError> {
    let in_joint = |e: FitError| e.in_joint(&joint.joint, side);
    let lo = joint.active_range_deg[0].min(joint.passive_range_deg[0]);
    let hi = joint.active_range_deg[1].max(joint.passive_range_deg[1]);
    let mut wide = joint.clone();
    wide.active_range_deg = [lo, hi];
    wide.passive_range_deg = [lo, hi];
    let prob = JointProblem::new(plant, spec, subject, table, &wide, side).map_err(in_joint)?;
    let params = |name: &str| {
        let mtu = format!("{name}_{side}");
        plant
            .muscles
            .get(&mtu)
            .map(|m| m.params)
            .ok_or_else(|| in_joint(FitError::NoMtu(mtu)))
    };
    let (ex, fx) = (params(&joint.extensor)?, params(&joint.flexor)?);
    let (me, mf, mp) = prob.model(&ex, &fx);
    let (de, df, dp) = prob.data.clone();
    // Scores within the fitted ranges.
    let within = |r: [f64; 2]| -> Vec<usize> {
        prob.active_deg
            .iter()
            .enumerate()
            .filter(|(_, a)| **a >= r[0] - 1e-9 && **a <= r[1] + 1e-9)
            .map(|(i, _)| i)
            .collect()
    };
    let pick = |v: &[f64], idx: &[usize]| idx.iter().map(|&i| v[i]).collect::<Vec<f64>>();
    let ia = within(joint.active_range_deg);
    let ip = within(joint.passive_range_deg);
    let angles_a = pick(&prob.active_deg, &ia);
    let ext = score(
        &angles_a,
        &pick(&me, &ia),
        &pick(&de, &ia),
        prob.ext_row.peak(&subject),
    );
    let flex = score(
        &angles_a,
        &pick(&mf, &ia),
        &pick(&df, &ia),
        prob.flex_row.peak(&subject),
    );
    let perr = passive_err(&pick(&mp, &ip), &pick(&dp, &ip));
    Ok((
        JointCurves {
            angles_deg: prob.active_deg.clone(),
            model_active_ext: me,
            model_active_flex: mf,
            model_passive: mp,
            data_active_ext: de,
            data_active_flex: df,
            data_passive: dp,
        },
        ext,
        flex,
        perr,
    ))
}

/// Every joint of a model's `[strength]` section, fitted on its first side.
///
/// # Errors
/// A model without a `[strength]` section or sides, one that does not assemble, or a fit that
/// cannot be set up.
pub fn fit_all(file: &ModelFile, table: &AndersonTable) -> Result<Vec<JointFit>, FitError> {
    let spec = file.strength.as_ref().ok_or(FitError::NoStrength)?;
    let plant = Plant::from_model(file)?;
    let subject = spec.subject(file)?;
    let side = spec.sides.first().ok_or(FitError::NoSides)?;
    spec.joint
        .iter()
        .map(|j| fit_joint(&plant, spec, subject, table, j, side))
        .collect()
}

/// The model file text with the fitted values written into the `[[mtu]]` tables of every
/// side (`spec.sides`; the first side's values, by symmetry): f_max, l_ce_opt, l_see0, l_pee0,
/// f_pee and the provenance table `identified`. Comments and layout are kept; every value is
/// written in full (shortest round-trip) precision, so reading the file back gives the fit's
/// bits.
///
/// # Errors
/// A text that is not TOML, or a fitted MTU the file does not have.
pub fn apply_fits(
    text: &str,
    spec: &StrengthSpec,
    fits: &[JointFit],
    data_origin: &str,
) -> Result<String, FitError> {
    let mut doc: toml_edit::DocumentMut = text.parse().map_err(FitError::Toml)?;
    let mtus = doc
        .get_mut("mtu")
        .and_then(toml_edit::Item::as_array_of_tables_mut)
        .ok_or(FitError::NoMtuTables)?;
    let strip = |name: &str, side: &str| {
        name.strip_suffix(&format!("_{side}"))
            .unwrap_or(name)
            .to_string()
    };
    for fit in fits {
        for (base, values, score) in [
            (
                strip(&fit.extensor, &fit.side),
                fit.extensor_values,
                fit.extension,
            ),
            (
                strip(&fit.flexor, &fit.side),
                fit.flexor_values,
                fit.flexion,
            ),
        ] {
            for side in &spec.sides {
                let name = format!("{base}_{side}");
                let table = mtus
                    .iter_mut()
                    .find(|t| t.get("name").and_then(|n| n.as_str()) == Some(name.as_str()))
                    .ok_or_else(|| FitError::NoMtuTable(name.clone()))?;
                let comment = if side == &fit.side {
                    "  # identified: synmove model fit-muscles".to_string()
                } else {
                    format!("  # identified on side {} (symmetry)", fit.side)
                };
                for (key, v) in values.fields() {
                    let mut value = toml_edit::Value::from(v);
                    value.decor_mut().set_suffix(comment.clone());
                    table[key] = toml_edit::Item::Value(value);
                }
                let mut prov = toml_edit::InlineTable::new();
                prov.insert("data", data_origin.into());
                let mut rows = toml_edit::Array::new();
                for r in &fit.rows {
                    rows.push(r.as_str());
                }
                prov.insert("rows", toml_edit::Value::Array(rows));
                prov.insert("objective", fit.objective.into());
                prov.insert("rms_rel", score.rms_rel.into());
                prov.insert("passive_err_rel", fit.passive_err_rel.into());
                let mut pk = toml_edit::Array::new();
                pk.push(score.peak_angle_deg_model);
                pk.push(score.peak_angle_deg_data);
                prov.insert("peak_angle_deg", toml_edit::Value::Array(pk));
                table["identified"] = toml_edit::Item::Value(toml_edit::Value::InlineTable(prov));
            }
        }
    }
    Ok(doc.to_string())
}
