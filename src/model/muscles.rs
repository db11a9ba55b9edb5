//! The muscle sections of a model file: the shared table `[muscle_model]` and the array of
//! tables `[[mtu]]`, their validation, and their resolution into a runtime
//! [`MuscleSet`].
//!
//! ```toml
//! [muscle_model]
//! parameter_set = "standard"   # or "haeufle2014"; any parameter below overrides the set
//! # delta_w_asc, delta_w_des, nu_asc, nu_des, a_rel0, b_rel0, s_ecc, f_ecc,
//! # l_pee0, nu_pee, f_pee, delta_u_see_nll, delta_u_see_l, delta_f_see0, d_sde, r_sde
//! sde_hill_parameters = "base" # A_rel0/B_rel0 in D_max (reference code) or "current"
//! m_h = 11.3                   # activation (56, 57); these four have defaults
//! a0 = 0.005
//! nu = 3.0
//! varpi_opt = 4.45
//! fit_l_ce_rel = 1.0           # l_CE/l_CEopt of the l_SEE0 rule (docs/model.md: 1), optional
//!
//! [[mtu]]
//! name = "An_Ex_l"
//! f_max = 3000.0               # N
//! l_ce_opt = 0.05              # m
//! l_see0 = 0.342               # m
//! # fit_l_ce_rel = 1.02        # this MTU's own, optional
//! ```
//!
//! Relative parameters keep the units of `docs/model.md` §2: `l_pee0` in l_CEopt, `f_pee` and
//! `delta_f_see0` in F_max, `b_rel0` in 1/s. This module owns only these two sections; the
//! top-level model file embeds them. [`MuscleSections`] reads just these sections from any
//! file (other tables are left to their own sections).

use serde::{Deserialize, Serialize};

use crate::model::{FieldPath, ModelError, ModelSource, Validator};
use crate::plant::activation::ActivationParams;
use crate::plant::muscle::{
    InvalidParameter, Mtu, MtuParams, MuscleParameterSet, MuscleSet, SdeHill,
};

/// The name of a built-in MTU parameter set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ParameterSetName {
    /// [`MuscleParameterSet::STANDARD`], the default.
    #[default]
    Standard,
    /// [`MuscleParameterSet::HAEUFLE2014`].
    Haeufle2014,
}

impl ParameterSetName {
    /// The set this name stands for.
    #[must_use]
    pub fn set(self) -> MuscleParameterSet {
        match self {
            Self::Standard => MuscleParameterSet::STANDARD,
            Self::Haeufle2014 => MuscleParameterSet::HAEUFLE2014,
        }
    }
}

fn default_m_h() -> f64 {
    ActivationParams::default().m_h
}
fn default_a0() -> f64 {
    ActivationParams::default().a0
}
fn default_nu() -> f64 {
    ActivationParams::default().nu
}
fn default_varpi_opt() -> f64 {
    ActivationParams::default().varpi_opt
}

/// The table `[muscle_model]`: the shared MTU parameter set (by name, with optional
/// per-parameter overrides) and the activation parameters.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MuscleModelSpec {
    /// The built-in set the parameters start from.
    #[serde(default)]
    pub parameter_set: ParameterSetName,
    /// Override of ΔW_asc [–].
    pub delta_w_asc: Option<f64>,
    /// Override of ΔW_des [–].
    pub delta_w_des: Option<f64>,
    /// Override of ν_asc [–].
    pub nu_asc: Option<f64>,
    /// Override of ν_des [–].
    pub nu_des: Option<f64>,
    /// Override of A_rel0 [–].
    pub a_rel0: Option<f64>,
    /// Override of B_rel0 [1/s].
    pub b_rel0: Option<f64>,
    /// Override of S_ecc [–].
    pub s_ecc: Option<f64>,
    /// Override of F_ecc [–].
    pub f_ecc: Option<f64>,
    /// Override of L_PEE0 \[l_CEopt\].
    pub l_pee0: Option<f64>,
    /// Override of ν_PEE [–].
    pub nu_pee: Option<f64>,
    /// Override of F_PEE \[F_max\].
    pub f_pee: Option<f64>,
    /// Override of ΔU_SEEnll [–].
    pub delta_u_see_nll: Option<f64>,
    /// Override of ΔU_SEEl [–].
    pub delta_u_see_l: Option<f64>,
    /// Override of ΔF_SEE0 \[F_max\].
    pub delta_f_see0: Option<f64>,
    /// Override of D_SDE [–].
    pub d_sde: Option<f64>,
    /// Override of R_SDE [–].
    pub r_sde: Option<f64>,
    /// Which A_rel, B_rel enter D_max (default: the base constants).
    pub sde_hill_parameters: Option<SdeHill>,
    /// M_H [1/s] of (56).
    #[serde(default = "default_m_h")]
    pub m_h: f64,
    /// a0 [–] of (57).
    #[serde(default = "default_a0")]
    pub a0: f64,
    /// ν [–] of (57).
    #[serde(default = "default_nu")]
    pub nu: f64,
    /// ϖ_opt [–] of (57).
    #[serde(default = "default_varpi_opt")]
    pub varpi_opt: f64,
    /// l_CE / l_CEopt at which the l_SEE0 rule (docs/model.md §2) puts every CE in the initial
    /// posture, unless an `[[mtu]]` table sets its own; docs/model.md's rule is 1 (the default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit_l_ce_rel: Option<f64>,
}

impl Default for MuscleModelSpec {
    fn default() -> Self {
        Self {
            parameter_set: ParameterSetName::Standard,
            delta_w_asc: None,
            delta_w_des: None,
            nu_asc: None,
            nu_des: None,
            a_rel0: None,
            b_rel0: None,
            s_ecc: None,
            f_ecc: None,
            l_pee0: None,
            nu_pee: None,
            f_pee: None,
            delta_u_see_nll: None,
            delta_u_see_l: None,
            delta_f_see0: None,
            d_sde: None,
            r_sde: None,
            sde_hill_parameters: None,
            m_h: default_m_h(),
            a0: default_a0(),
            nu: default_nu(),
            varpi_opt: default_varpi_opt(),
            fit_l_ce_rel: None,
        }
    }
}

impl MuscleModelSpec {
    /// The overrides as (model-file key, value), in a fixed order.
    fn overrides(&self) -> [(&'static str, Option<f64>); 16] {
        [
            ("delta_w_asc", self.delta_w_asc),
            ("delta_w_des", self.delta_w_des),
            ("nu_asc", self.nu_asc),
            ("nu_des", self.nu_des),
            ("a_rel0", self.a_rel0),
            ("b_rel0", self.b_rel0),
            ("s_ecc", self.s_ecc),
            ("f_ecc", self.f_ecc),
            ("l_pee0", self.l_pee0),
            ("nu_pee", self.nu_pee),
            ("f_pee", self.f_pee),
            ("delta_u_see_nll", self.delta_u_see_nll),
            ("delta_u_see_l", self.delta_u_see_l),
            ("delta_f_see0", self.delta_f_see0),
            ("d_sde", self.d_sde),
            ("r_sde", self.r_sde),
        ]
    }

    /// The shared MTU parameter set: the named set with the overrides applied.
    #[must_use]
    pub fn resolved_set(&self) -> MuscleParameterSet {
        let mut s = self.parameter_set.set();
        let or = |o: Option<f64>, d: f64| o.unwrap_or(d);
        s.delta_w_asc = or(self.delta_w_asc, s.delta_w_asc);
        s.delta_w_des = or(self.delta_w_des, s.delta_w_des);
        s.nu_asc = or(self.nu_asc, s.nu_asc);
        s.nu_des = or(self.nu_des, s.nu_des);
        s.a_rel0 = or(self.a_rel0, s.a_rel0);
        s.b_rel0 = or(self.b_rel0, s.b_rel0);
        s.s_ecc = or(self.s_ecc, s.s_ecc);
        s.f_ecc = or(self.f_ecc, s.f_ecc);
        s.l_pee0_rel = or(self.l_pee0, s.l_pee0_rel);
        s.nu_pee = or(self.nu_pee, s.nu_pee);
        s.f_pee_rel = or(self.f_pee, s.f_pee_rel);
        s.delta_u_see_nll = or(self.delta_u_see_nll, s.delta_u_see_nll);
        s.delta_u_see_l = or(self.delta_u_see_l, s.delta_u_see_l);
        s.delta_f_see0_rel = or(self.delta_f_see0, s.delta_f_see0_rel);
        s.d_sde = or(self.d_sde, s.d_sde);
        s.r_sde = or(self.r_sde, s.r_sde);
        s.sde_hill = self.sde_hill_parameters.unwrap_or(s.sde_hill);
        s
    }

    /// The activation parameters.
    #[must_use]
    pub fn activation(&self) -> ActivationParams {
        ActivationParams {
            m_h: self.m_h,
            a0: self.a0,
            nu: self.nu,
            varpi_opt: self.varpi_opt,
        }
    }

    /// Records every non-physical value; `base` is the path of this table
    /// (`FieldPath::root().key("muscle_model")`). A problem of the resolved set is reported at
    /// the override that caused it, or at `parameter_set` when no override is involved.
    pub fn validate(&self, base: &FieldPath, v: &mut Validator) {
        let overrides = self.overrides();
        let is_overridden = |name: &str| {
            overrides
                .iter()
                .any(|(key, value)| *key == name && value.is_some())
        };
        for (name, message) in self.resolved_set().problems() {
            let culprit = std::iter::once(name)
                .chain(MuscleParameterSet::related_parameters(name).iter().copied())
                .find(|n| is_overridden(n));
            let path = culprit.map_or_else(|| base.key("parameter_set"), |n| base.key(n));
            v.error(path, message);
        }
        v.positive(self.m_h, base.key("m_h"), "m_h");
        v.check(
            self.a0.is_finite() && (0.0..1.0).contains(&self.a0),
            base.key("a0"),
            || format!("a0 must be in [0, 1) (got {})", self.a0),
        );
        v.positive(self.nu, base.key("nu"), "nu");
        v.positive(self.varpi_opt, base.key("varpi_opt"), "varpi_opt");
        if let Some(r) = self.fit_l_ce_rel {
            v.positive(r, base.key("fit_l_ce_rel"), "fit_l_ce_rel");
        }
    }
}

/// One table of the array `[[mtu]]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MtuSpec {
    /// The MTU's name, e.g. `An_Ex_l` (unique in the model).
    pub name: String,
    /// F_max \[N\].
    pub f_max: f64,
    /// l_CEopt \[m\].
    pub l_ce_opt: f64,
    /// l_SEE0 \[m\], the tendon slack length.
    pub l_see0: f64,
    /// The path origin → via points → insertion (checked against the skeleton by the
    /// top-level model file; a muscles-only file may leave it out).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub path: Vec<crate::model::paths::PathPointSpec>,
    /// l_CE / l_CEopt at which the l_SEE0 rule puts this CE in the initial posture (default:
    /// `[muscle_model] fit_l_ce_rel`, else 1 as in docs/model.md). Used only when the tendon slack
    /// lengths are fitted (`synmove model fit-tendons`, scenarios with `fit_tendons`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit_l_ce_rel: Option<f64>,
    /// This MTU's own L_PEE0 \[l_CEopt\] (default: the shared set's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub l_pee0: Option<f64>,
    /// This MTU's own F_PEE \[F_max\] (default: the shared set's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f_pee: Option<f64>,
    /// This MTU's own ν_PEE [–] (default: the shared set's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nu_pee: Option<f64>,
    /// Where F_max, l_CEopt, l_SEE0 and the PEE values come from when they were identified
    /// from human strength data (`synmove model fit-muscles`); such an MTU is left alone by
    /// the l_SEE0 rule (`fit-tendons`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub identified: Option<IdentifiedFrom>,
}

/// The provenance of an MTU identified from strength data (written by `fit-muscles`).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct IdentifiedFrom {
    /// The data file.
    pub data: String,
    /// The rows of the data file the fit used (`joint,direction,sex,age`).
    pub rows: Vec<String>,
    /// The fit's objective (sum of squared weighted residuals of the joint's pair).
    pub objective: f64,
    /// RMS of the active torque error over the fitted range, relative to the data's peak.
    pub rms_rel: f64,
    /// Largest passive torque error relative to its tolerance max(2 N m, 20 %) (≤ 1: inside).
    pub passive_err_rel: f64,
    /// The model's and the data's peak angle of the active torque \[deg\], Anderson's
    /// convention.
    pub peak_angle_deg: [f64; 2],
}

impl MtuSpec {
    /// Whether the l_SEE0 rule (`fit-tendons`, scenarios with `fit_tendons`) sets this MTU's
    /// tendon: every MTU but those identified from strength data.
    #[must_use]
    pub fn follows_tendon_rule(&self) -> bool {
        self.identified.is_none()
    }

    /// The shared set with this MTU's own PEE values applied.
    #[must_use]
    pub fn own_set(&self, shared: MuscleParameterSet) -> MuscleParameterSet {
        let mut s = shared;
        if let Some(x) = self.l_pee0 {
            s.l_pee0_rel = x;
        }
        if let Some(x) = self.f_pee {
            s.f_pee_rel = x;
        }
        if let Some(x) = self.nu_pee {
            s.nu_pee = x;
        }
        s
    }

    /// Records every non-physical value; `base` is the path of this table
    /// (`FieldPath::root().key("mtu").index(k)`).
    pub fn validate(&self, base: &FieldPath, v: &mut Validator) {
        v.check(!self.name.trim().is_empty(), base.key("name"), || {
            "an MTU needs a non-empty name".to_string()
        });
        v.positive(self.f_max, base.key("f_max"), "f_max");
        v.positive(self.l_ce_opt, base.key("l_ce_opt"), "l_ce_opt");
        v.positive(self.l_see0, base.key("l_see0"), "l_see0");
        if let Some(r) = self.fit_l_ce_rel {
            v.positive(r, base.key("fit_l_ce_rel"), "fit_l_ce_rel");
        }
    }

    /// Records the problems of this MTU's own PEE values against the shared set `shared`.
    pub fn validate_own_set(
        &self,
        shared: MuscleParameterSet,
        base: &FieldPath,
        v: &mut Validator,
    ) {
        for (name, message) in self.own_set(shared).problems() {
            let own = match name {
                "l_pee0" => self.l_pee0.is_some(),
                "f_pee" => self.f_pee.is_some(),
                "nu_pee" => self.nu_pee.is_some(),
                _ => false,
            };
            if own {
                v.error(base.key(name), message);
            }
        }
    }
}

/// Validates every MTU (its own PEE values against the shared set `shared`) and the
/// uniqueness of their names; `base` is the path of the array
/// (`FieldPath::root().key("mtu")`).
pub fn validate_mtus(
    mtus: &[MtuSpec],
    shared: MuscleParameterSet,
    base: &FieldPath,
    v: &mut Validator,
) {
    for (k, m) in mtus.iter().enumerate() {
        m.validate(&base.index(k), v);
        m.validate_own_set(shared, &base.index(k), v);
        if let Some(first) = mtus[..k].iter().position(|o| o.name == m.name) {
            v.error(
                base.index(k).key("name"),
                format!("MTU name `{}` is already used by mtu[{first}]", m.name),
            );
        }
    }
}

impl MuscleSet {
    /// Resolves validated specs into the runtime set (MTUs in the given order).
    ///
    /// # Errors
    /// The first non-physical parameter (only possible when the specs were not validated);
    /// the message names the MTU.
    pub fn from_specs(model: &MuscleModelSpec, mtus: &[MtuSpec]) -> Result<Self, InvalidParameter> {
        let set = model.resolved_set();
        let mtus = mtus
            .iter()
            .map(|m| {
                MtuParams::new(m.own_set(set), m.f_max, m.l_ce_opt, m.l_see0)
                    .map(|params| Mtu {
                        name: m.name.clone(),
                        params,
                        fit_l_ce_rel: m.fit_l_ce_rel.or(model.fit_l_ce_rel).unwrap_or(1.0),
                    })
                    .map_err(|e| InvalidParameter {
                        name: e.name,
                        message: format!("{} (MTU `{}`)", e.message, m.name),
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            activation: model.activation(),
            set,
            mtus,
        })
    }
}

/// The muscle sections of a model file, read on their own: `[muscle_model]` and `[[mtu]]`.
/// Other top-level tables are ignored here (they belong to other sections).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
pub struct MuscleSections {
    /// The table `[muscle_model]`.
    #[serde(default)]
    pub muscle_model: MuscleModelSpec,
    /// The array of tables `[[mtu]]`.
    pub mtu: Vec<MtuSpec>,
}

impl MuscleSections {
    /// Records every problem of both sections.
    pub fn validate(&self, v: &mut Validator) {
        self.muscle_model
            .validate(&FieldPath::root().key("muscle_model"), v);
        validate_mtus(
            &self.mtu,
            self.muscle_model.resolved_set(),
            &FieldPath::root().key("mtu"),
            v,
        );
    }

    /// Parses, validates and resolves the muscle sections of `src`.
    ///
    /// # Errors
    /// A [`ModelError`] with the file, line and field of every problem.
    pub fn load(src: &ModelSource) -> Result<MuscleSet, ModelError> {
        let sections: Self = src.parse()?;
        let mut v = Validator::new();
        sections.validate(&mut v);
        src.finish(v)?;
        MuscleSet::from_specs(&sections.muscle_model, &sections.mtu)
            .map_err(|e| ModelError::single(src.origin.clone(), None, String::new(), e.to_string()))
    }

    /// The default model's muscles (from [`crate::model::DEFAULT_DHM`]).
    ///
    /// # Errors
    /// Only if the embedded fragment is broken (a test guards against that).
    pub fn load_default() -> Result<MuscleSet, ModelError> {
        Self::load(&crate::model::ModelFile::default_source())
    }
}
