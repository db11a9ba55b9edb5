//! The `[passive]` section: joint-limit (61) and bushing (62) parameters. The limit angles
//! themselves belong to each DoF in the skeleton section; this section holds the spring and
//! damper constants, model-wide, with per-DoF overrides. The section's types are the plant's
//! own parameter types ([`PassiveSpec`], [`PassiveOverride`] of `plant::passive`); this module
//! validates them.

pub use crate::plant::passive::{PassiveOverride, PassiveSpec};

use super::{FieldPath, Validator};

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
