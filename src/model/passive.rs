//! The `[passive]` section: joint-limit (61) and bushing (62) parameters. The limit angles
//! themselves belong to each DoF in the skeleton section; this section holds the spring and
//! damper constants, model-wide, with per-DoF overrides.

use serde::{Deserialize, Serialize};

use super::{FieldPath, Validator};

/// Spring and damper constants of the joint limits and bushings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PassiveSpec {
    /// Joint-limit stiffness k_lmt [N m/rad], both sides.
    pub limit_stiffness: f64,
    /// Joint-limit damping d_lmt [N m s/rad], both sides.
    pub limit_damping: f64,
    /// Bushing stiffness k_bsh [N m/rad] at every muscle-actuated DoF.
    pub bushing_stiffness: f64,
    /// Bushing damping d_bsh [N m s/rad] at every muscle-actuated DoF.
    pub bushing_damping: f64,
    /// Per-DoF overrides (e.g. the passive wrists' stiffer bushings).
    #[serde(default, rename = "dof", skip_serializing_if = "Vec::is_empty")]
    pub overrides: Vec<PassiveOverride>,
}

/// Overrides of the passive constants at one DoF; absent fields keep the model-wide value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PassiveOverride {
    /// The DoF's name (`Wr_FE_l`).
    pub name: String,
    /// Joint-limit stiffness [N m/rad].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit_stiffness: Option<f64>,
    /// Joint-limit damping [N m s/rad].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit_damping: Option<f64>,
    /// Bushing stiffness [N m/rad].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bushing_stiffness: Option<f64>,
    /// Bushing damping [N m s/rad].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bushing_damping: Option<f64>,
}

impl PassiveSpec {
    /// Checks that every constant is finite and non-negative and that overrides name known DoFs
    /// (`dof_names`), each at most once.
    pub fn validate(&self, base: &FieldPath, dof_names: &[&str], v: &mut Validator) {
        v.non_negative(
            self.limit_stiffness,
            base.key("limit_stiffness"),
            "limit stiffness",
        );
        v.non_negative(
            self.limit_damping,
            base.key("limit_damping"),
            "limit damping",
        );
        v.non_negative(
            self.bushing_stiffness,
            base.key("bushing_stiffness"),
            "bushing stiffness",
        );
        v.non_negative(
            self.bushing_damping,
            base.key("bushing_damping"),
            "bushing damping",
        );
        for (i, o) in self.overrides.iter().enumerate() {
            let p = base.key("dof").index(i);
            v.check(dof_names.contains(&o.name.as_str()), p.key("name"), || {
                format!("unknown DoF `{}`", o.name)
            });
            if self.overrides[..i].iter().any(|e| e.name == o.name) {
                v.error(
                    p.key("name"),
                    format!("DoF `{}` is overridden twice", o.name),
                );
            }
            for (value, key) in [
                (o.limit_stiffness, "limit_stiffness"),
                (o.limit_damping, "limit_damping"),
                (o.bushing_stiffness, "bushing_stiffness"),
                (o.bushing_damping, "bushing_damping"),
            ] {
                if let Some(x) = value {
                    v.non_negative(x, p.key(key), key);
                }
            }
        }
    }
}
