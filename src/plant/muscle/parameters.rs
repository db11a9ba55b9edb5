//! The MTU parameter sets shared by all MTUs of a model: the "standard" set of the authors'
//! reference code and the set of Haeufle et al. (2014), with the checks that keep them
//! physical. Per-MTU values (F_max, l_CEopt, l_SEE0) and derived constants live in
//! [`MtuParams`](super::MtuParams).

// `!(x > 0.0)` is deliberate throughout: unlike `x <= 0.0` it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

/// Which Hill parameters enter D_max = D_SDE F A_rel/(L B_rel) of the SDE (55).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SdeHill {
    /// The base constants A_rel0, B_rel0 (the reference code; D_max constant per MTU).
    #[default]
    Base,
    /// The concentric A_rel(l_CE, a), B_rel(a) of the current state (the paper's notation).
    Current,
}

/// The MTU parameters shared by all MTUs of a model (dimensionless, relative to each MTU's
/// F_max, l_CEopt and l_SEE0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MuscleParameterSet {
    /// ΔW_asc [–], width of the ascending limb of (49).
    pub delta_w_asc: f64,
    /// ΔW_des [–], width of the descending limb of (49).
    pub delta_w_des: f64,
    /// ν_asc [–], exponent of the ascending limb.
    pub nu_asc: f64,
    /// ν_des [–], exponent of the descending limb.
    pub nu_des: f64,
    /// A_rel0 [–], the Hill constant A_rel at a = 1, l_CE ≤ l_CEopt.
    pub a_rel0: f64,
    /// B_rel0 [1/s], the Hill constant B_rel at a = 1.
    pub b_rel0: f64,
    /// S_ecc [–], ratio of the eccentric to the concentric slope of F_CE(l̇_CE) at 0.
    pub s_ecc: f64,
    /// F_ecc [–], the eccentric force asymptote relative to a F_isom F_max.
    pub f_ecc: f64,
    /// L_PEE0 [–], the PEE slack length relative to l_CEopt.
    pub l_pee0_rel: f64,
    /// ν_PEE [–], exponent of (51).
    pub nu_pee: f64,
    /// F_PEE [–], the PEE force at l_CE = (1 + ΔW_des) l_CEopt relative to F_max.
    pub f_pee_rel: f64,
    /// ΔU_SEEnll [–], SEE strain at the nonlinear–linear transition.
    pub delta_u_see_nll: f64,
    /// ΔU_SEEl [–], additional strain of the linear part that adds ΔF_SEE0.
    pub delta_u_see_l: f64,
    /// ΔF_SEE0 [–], SEE force at the transition relative to F_max.
    pub delta_f_see0_rel: f64,
    /// D_SDE [–], the dimensionless SDE damping.
    pub d_sde: f64,
    /// R_SDE [–], the minimum SDE damping relative to D_max.
    pub r_sde: f64,
    /// Which A_rel, B_rel enter D_max.
    pub sde_hill: SdeHill,
}

impl MuscleParameterSet {
    /// The "standard" set of the authors' reference code (`docs/model.md` §2), consistent with the
    /// paper's A_rel = 0.2, B_rel = 2 1/s. The default.
    pub const STANDARD: Self = Self {
        delta_w_asc: 0.45,
        delta_w_des: 0.45,
        nu_asc: 3.0,
        nu_des: 1.5,
        a_rel0: 0.2,
        b_rel0: 2.0,
        s_ecc: 2.0,
        f_ecc: 1.5,
        l_pee0_rel: 0.95,
        nu_pee: 2.5,
        f_pee_rel: 2.0,
        delta_u_see_nll: 0.0425,
        delta_u_see_l: 0.017,
        delta_f_see0_rel: 0.4,
        d_sde: 0.3,
        r_sde: 0.01,
        sde_hill: SdeHill::Base,
    };

    /// The set of Haeufle et al. (2014) (their supplementary parameter file): ΔW = 0.35,
    /// A_rel0 = 0.25, B_rel0 = 2.25 1/s, L_PEE0 = 0.9; ΔF_SEE0 = 568 N for F_max = 1420 N,
    /// i.e. 0.4 F_max; the rest as in [`STANDARD`](Self::STANDARD).
    pub const HAEUFLE2014: Self = Self {
        delta_w_asc: 0.35,
        delta_w_des: 0.35,
        nu_asc: 3.0,
        nu_des: 1.5,
        a_rel0: 0.25,
        b_rel0: 2.25,
        s_ecc: 2.0,
        f_ecc: 1.5,
        l_pee0_rel: 0.9,
        nu_pee: 2.5,
        f_pee_rel: 2.0,
        delta_u_see_nll: 0.0425,
        delta_u_see_l: 0.017,
        delta_f_see0_rel: 0.4,
        d_sde: 0.3,
        r_sde: 0.01,
        sde_hill: SdeHill::Base,
    };

    /// The set of a given name: `"standard"` or `"haeufle2014"`.
    #[must_use]
    pub fn by_name(name: &str) -> Option<Self> {
        match name {
            "standard" => Some(Self::STANDARD),
            "haeufle2014" => Some(Self::HAEUFLE2014),
            _ => None,
        }
    }

    /// ν_SEE = ΔU_SEEnll / ΔU_SEEl, which makes F_SEE C¹ at l_SEEnll.
    #[must_use]
    pub fn nu_see(&self) -> f64 {
        self.delta_u_see_nll / self.delta_u_see_l
    }

    /// Every non-physical value, as (parameter name, message naming it). Empty when the set is
    /// usable. A problem that involves two parameters is listed under one of them; see
    /// [`related_parameters`](Self::related_parameters).
    #[must_use]
    pub fn problems(&self) -> Vec<(&'static str, String)> {
        let mut p = Vec::new();
        let mut positive = |name: &'static str, v: f64| {
            if !(v.is_finite() && v > 0.0) {
                p.push((name, format!("{name} must be finite and > 0 (got {v})")));
            }
        };
        positive("delta_w_asc", self.delta_w_asc);
        positive("delta_w_des", self.delta_w_des);
        positive("nu_asc", self.nu_asc);
        positive("nu_des", self.nu_des);
        positive("a_rel0", self.a_rel0);
        positive("b_rel0", self.b_rel0);
        positive("s_ecc", self.s_ecc);
        positive("l_pee0", self.l_pee0_rel);
        positive("delta_u_see_nll", self.delta_u_see_nll);
        positive("delta_u_see_l", self.delta_u_see_l);
        positive("delta_f_see0", self.delta_f_see0_rel);
        if !(self.f_ecc.is_finite() && self.f_ecc > 1.0) {
            p.push((
                "f_ecc",
                format!(
                    "f_ecc must be finite and > 1 (the eccentric force exceeds the isometric one; got {})",
                    self.f_ecc
                ),
            ));
        }
        if !(self.nu_pee.is_finite() && self.nu_pee >= 1.0) {
            p.push((
                "nu_pee",
                format!(
                    "nu_pee must be finite and >= 1 (finite PEE stiffness at slack; got {})",
                    self.nu_pee
                ),
            ));
        }
        if !(self.f_pee_rel.is_finite() && self.f_pee_rel >= 0.0) {
            p.push((
                "f_pee",
                format!("f_pee must be finite and >= 0 (got {})", self.f_pee_rel),
            ));
        }
        if self.l_pee0_rel.is_finite()
            && self.delta_w_des.is_finite()
            && self.l_pee0_rel >= 1.0 + self.delta_w_des
        {
            p.push((
                "l_pee0",
                format!(
                    "l_pee0 must be < 1 + delta_w_des = {} (K_PEE is defined by the force at that length; got {})",
                    1.0 + self.delta_w_des,
                    self.l_pee0_rel
                ),
            ));
        }
        let nu_see = self.nu_see();
        if self.delta_u_see_nll > 0.0 && self.delta_u_see_l > 0.0 && !(nu_see >= 1.0) {
            p.push((
                "delta_u_see_nll",
                format!(
                    "delta_u_see_nll / delta_u_see_l = nu_SEE must be >= 1 (finite SEE stiffness at slack; got {nu_see})"
                ),
            ));
        }
        if !(self.d_sde.is_finite() && self.d_sde >= 0.0) {
            p.push((
                "d_sde",
                format!("d_sde must be finite and >= 0 (got {})", self.d_sde),
            ));
        }
        if !(self.r_sde.is_finite() && (0.0..=1.0).contains(&self.r_sde)) {
            p.push((
                "r_sde",
                format!("r_sde must be in [0, 1] (got {})", self.r_sde),
            ));
        }
        p
    }
}

impl MuscleParameterSet {
    /// The parameters that a problem listed under `name` also depends on.
    #[must_use]
    pub fn related_parameters(name: &str) -> &'static [&'static str] {
        match name {
            "l_pee0" => &["delta_w_des"],
            "delta_u_see_nll" => &["delta_u_see_l"],
            _ => &[],
        }
    }
}

impl Default for MuscleParameterSet {
    fn default() -> Self {
        Self::STANDARD
    }
}

/// A parameter value that makes an MTU non-physical.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid MTU parameter: {message}")]
pub struct InvalidParameter {
    /// The parameter's model-file name.
    pub name: &'static str,
    /// What is wrong (naming the parameter).
    pub message: String,
}
