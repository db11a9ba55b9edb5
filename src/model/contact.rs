//! The `[[contact]]` section: named contact points fixed on bodies.
//!
//! For now a contact is only a point (`name`, `body`, `point` in the body's frame \[m\]); the
//! contact model's parameters (stiffness, damping, friction) join this section later.

use std::collections::HashMap;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::skeleton::BodySection;
use super::{FieldPath, Validator};
use crate::plant::Skeleton;

/// One `[[contact]]`: a point on a body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSection {
    /// Unique name, e.g. `heel_med_l`.
    pub name: String,
    /// The body carrying the point.
    pub body: String,
    /// The point in the body's frame \[m\].
    pub point: [f64; 3],
}

/// A contact point resolved against a skeleton (the plant's type).
pub use crate::plant::contact::ContactPoint;

/// Checks names (unique), bodies (known) and coordinates (finite).
pub fn validate_contacts(contacts: &[ContactSection], bodies: &[BodySection], v: &mut Validator) {
    let root = FieldPath::root().key("contact");
    let mut names: HashMap<&str, usize> = HashMap::new();
    for (i, c) in contacts.iter().enumerate() {
        let p = root.index(i);
        if let Some(&first) = names.get(c.name.as_str()) {
            v.error(
                p.key("name"),
                format!(
                    "duplicate contact name `{}` (also contact[{first}])",
                    c.name
                ),
            );
        } else {
            names.insert(&c.name, i);
        }
        v.check(
            bodies.iter().any(|b| b.name == c.body),
            p.key("body"),
            || format!("unknown body `{}`", c.body),
        );
        v.check(
            c.point.iter().all(|x| x.is_finite()),
            p.key("point"),
            || format!("point must have finite coordinates (got {:?})", c.point),
        );
    }
}

/// The contact points resolved against `skel`; points on unknown bodies are skipped (they
/// cannot occur in a validated file).
#[must_use]
pub fn resolve_contacts(contacts: &[ContactSection], skel: &Skeleton) -> Vec<ContactPoint> {
    contacts
        .iter()
        .filter_map(|c| {
            skel.body_index(&c.body).map(|body| ContactPoint {
                name: c.name.clone(),
                body,
                point: Vector3::from(c.point),
            })
        })
        .collect()
}
