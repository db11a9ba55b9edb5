//! The `[world]` and `[[body]]` sections of a model file: the rigid-body tree, checked and
//! turned into a [`Skeleton`].
//!
//! # Conventions at the file edge
//!
//! - Positions (`joint_centre`, `com`, `origin`) are **world coordinates at the neutral
//!   posture** (q = 0: all joint angles zero, base at its reference pose) in metres, x
//!   anterior, y left, z up, as in the tables of the model's documentation. Every body frame is
//!   parallel to the world axes at neutral; its origin is `origin` (default: the joint centre).
//! - Inertia is about the body's centre of mass, in body (= world at neutral) axes, kg m².
//! - `[[body.dof]]` lists the body's DoFs relative to its parent in order; each DoF after the
//!   first acts in the massless frame the previous one leaves (AA then FE for two-DoF joints),
//!   all about the joint centre. `axis` is given in that frame (= parent axes at neutral).
//! - Limits are in **degrees** for revolute DoFs (metres for prismatic ones); inside the
//!   program they are radians.
//! - The body with `parent = "world"` is the floating base: its DoFs are q1..q6 and carry no
//!   `actuated` flag; every other DoF says `actuated = true` (muscle-driven, θ) or `false`
//!   (passive, θ̃).

use std::collections::HashMap;

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

use super::{FieldPath, Validator};
use crate::plant::SkeletonError;
use crate::plant::skeleton::{BodyDef, DofRole, JointDef, JointKind, Skeleton, SkeletonBuilder};
use crate::plant::spatial::{Inertia, Pose};

/// The name a root body gives as its parent.
pub const WORLD: &str = "world";

/// `[world]`: the environment of the body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldSection {
    /// Magnitude of the gravitational acceleration [m/s²]; it acts along −z.
    pub gravity: f64,
}

/// One `[[body]]`: a rigid segment and the joint that connects it to its parent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySection {
    /// Unique name, e.g. `thigh_l`.
    pub name: String,
    /// The parent body's name, or `"world"` for the floating base.
    pub parent: String,
    /// Joint centre, world coordinates at neutral \[m\]. For the root: where its frame sits at
    /// q = 0.
    pub joint_centre: [f64; 3],
    /// Origin of the body's frame, world coordinates at neutral \[m\]; default the joint centre.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<[f64; 3]>,
    /// Mass \[kg\], > 0.
    pub mass: f64,
    /// Centre of mass, world coordinates at neutral \[m\].
    pub com: [f64; 3],
    /// Principal moments I_xx, I_yy, I_zz about the centre of mass [kg m²].
    pub inertia: [f64; 3],
    /// Products of inertia I_xy, I_xz, I_yz (tensor entries) [kg m²]; default zero.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia_products: Option<[f64; 3]>,
    /// The DoFs of the joint to the parent, in order.
    #[serde(default)]
    pub dof: Vec<DofSection>,
}

/// One `[[body.dof]]`: a single-DoF joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DofSection {
    /// Unique name, e.g. `Hp_FE_l`.
    pub name: String,
    /// `"revolute"` or `"prismatic"`.
    #[serde(rename = "type")]
    pub kind: JointKind,
    /// Axis in the joint's frame (= parent axes at neutral); normalised on load.
    pub axis: [f64; 3],
    /// Muscle-actuated (`true`) or passive (`false`); absent for the floating base.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actuated: Option<bool>,
    /// Lower limit \[deg\] (revolute) or \[m\] (prismatic); absent: unlimited.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit_lower: Option<f64>,
    /// Upper limit \[deg\] (revolute) or \[m\] (prismatic); absent: unlimited.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit_upper: Option<f64>,
}

impl BodySection {
    fn inertia_matrix(&self) -> Matrix3<f64> {
        let [xx, yy, zz] = self.inertia;
        let [xy, xz, yz] = self.inertia_products.unwrap_or([0.0; 3]);
        Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
    }

    fn origin(&self) -> Vector3<f64> {
        Vector3::from(self.origin.unwrap_or(self.joint_centre))
    }
}

/// Checks the `[world]` section.
pub fn validate_world(world: &WorldSection, v: &mut Validator) {
    v.non_negative(
        world.gravity,
        FieldPath::root().key("world").key("gravity"),
        "gravity",
    );
}

fn check_vec3(v: &mut Validator, x: &[f64; 3], path: FieldPath, what: &str) {
    v.check(x.iter().all(|c| c.is_finite()), path, || {
        format!("{what} must have finite coordinates (got {x:?})")
    });
}

/// Checks the `[[body]]` array: names, parents (unknown, cyclic, not exactly one root),
/// physical values (mass, inertia, axes, limits), DoF names and flags.
pub fn validate_bodies(bodies: &[BodySection], v: &mut Validator) {
    let root = FieldPath::root().key("body");
    if bodies.is_empty() {
        v.error(root.clone(), "the model needs at least one [[body]]");
        return;
    }
    let mut names: HashMap<&str, usize> = HashMap::new();
    let mut dof_names: HashMap<&str, (usize, usize)> = HashMap::new();
    for (i, b) in bodies.iter().enumerate() {
        let p = root.index(i);
        if b.name == WORLD {
            v.error(
                p.key("name"),
                format!("`{WORLD}` is reserved for the parent of the root"),
            );
        } else if let Some(&first) = names.get(b.name.as_str()) {
            v.error(
                p.key("name"),
                format!("duplicate body name `{}` (also body[{first}])", b.name),
            );
        } else {
            names.insert(&b.name, i);
        }
        v.positive(b.mass, p.key("mass"), "mass");
        check_vec3(v, &b.joint_centre, p.key("joint_centre"), "joint_centre");
        check_vec3(v, &b.com, p.key("com"), "com");
        if let Some(o) = &b.origin {
            check_vec3(v, o, p.key("origin"), "origin");
        }
        check_inertia(b, &p, v);
        if b.dof.is_empty() {
            v.error(
                p.key("dof"),
                format!("body `{}` needs at least one [[body.dof]]", b.name),
            );
        }
        let is_root = b.parent == WORLD;
        for (k, d) in b.dof.iter().enumerate() {
            let dp = p.key("dof").index(k);
            if let Some(&(bi, ki)) = dof_names.get(d.name.as_str()) {
                v.error(
                    dp.key("name"),
                    format!(
                        "duplicate DoF name `{}` (also body[{bi}].dof[{ki}])",
                        d.name
                    ),
                );
            } else {
                dof_names.insert(&d.name, (i, k));
            }
            let n = d.axis.iter().map(|c| c * c).sum::<f64>().sqrt();
            v.check(n.is_finite() && n > 1e-9, dp.key("axis"), || {
                format!("axis must be finite and non-zero (got {:?})", d.axis)
            });
            match (is_root, d.actuated) {
                (true, Some(_)) => v.error(
                    dp.key("actuated"),
                    "DoFs of the floating base (parent = \"world\") carry no `actuated` flag",
                ),
                (false, None) => v.error(
                    dp.key("actuated"),
                    "missing field `actuated` (true: muscle-driven, false: passive)",
                ),
                _ => {}
            }
            check_limits(d, &dp, v);
        }
    }
    check_parents(bodies, &names, v);
}

/// The largest radius of gyration sqrt(I_max / m) a body may have \[m\]: several times any human
/// segment's length, so only a mass absurdly small for its inertia is refused.
pub const MAX_RADIUS_OF_GYRATION: f64 = 5.0;

fn check_inertia(b: &BodySection, p: &FieldPath, v: &mut Validator) {
    let all = b
        .inertia
        .iter()
        .chain(b.inertia_products.iter().flatten())
        .all(|x| x.is_finite());
    if !v.check(all, p.key("inertia"), || {
        "inertia must be finite".to_string()
    }) {
        return;
    }
    let eig = SymmetricEigen::new(b.inertia_matrix()).eigenvalues;
    let (min, max) = (eig.min(), eig.max());
    let scale = max.abs().max(1e-300);
    if !(min > 1e-12 * scale && min > 0.0) {
        v.error(
            p.key("inertia"),
            format!(
                "inertia is not positive definite (principal moments {:.6}, {:.6}, {:.6} kg m²)",
                eig[0], eig[1], eig[2]
            ),
        );
        return;
    }
    // A body's largest moment is m k² with k its radius of gyration, no larger than the body:
    // a k of metres is a mass far too small for its inertia (1e-9 kg with a limb's inertia),
    // which would make the body's accelerations, and the integrator's steps, absurd.
    let gyration = (max / b.mass).sqrt();
    if b.mass > 0.0 && (gyration.is_nan() || gyration > MAX_RADIUS_OF_GYRATION) {
        v.error(
            p.key("mass"),
            format!(
                "mass {} kg with principal moments up to {max:.6} kg m² gives a radius of \
                 gyration sqrt(I/m) of {gyration:.3e} m, more than {MAX_RADIUS_OF_GYRATION} m: \
                 the mass is too small for the inertia (or the inertia too large)",
                b.mass
            ),
        );
    }
    // A rigid body's principal moments obey the triangle inequality I_a ≤ I_b + I_c.
    let sum = eig.sum();
    let slack = 1e-9 * sum;
    if eig.iter().any(|&e| e > sum - e + slack) {
        v.error(
            p.key("inertia"),
            format!(
                "inertia violates the triangle inequality of a rigid body (principal moments {:.6}, {:.6}, {:.6} kg m²)",
                eig[0], eig[1], eig[2]
            ),
        );
    }
}

fn check_limits(d: &DofSection, dp: &FieldPath, v: &mut Validator) {
    match (d.limit_lower, d.limit_upper) {
        (Some(lo), Some(hi)) => {
            let ok_lo = v.finite(lo, dp.key("limit_lower"), "limit_lower");
            let ok_hi = v.finite(hi, dp.key("limit_upper"), "limit_upper");
            if ok_lo && ok_hi {
                v.check(lo < hi, dp.key("limit_upper"), || {
                    format!("limit_upper ({hi}) must be greater than limit_lower ({lo})")
                });
            }
        }
        (None, None) => {}
        (Some(_), None) => v.error(
            dp.key("limit_upper"),
            "missing field `limit_upper` (give both limits or neither)",
        ),
        (None, Some(_)) => v.error(
            dp.key("limit_lower"),
            "missing field `limit_lower` (give both limits or neither)",
        ),
    }
}

fn check_parents(bodies: &[BodySection], names: &HashMap<&str, usize>, v: &mut Validator) {
    let root = FieldPath::root().key("body");
    let mut roots = Vec::new();
    for (i, b) in bodies.iter().enumerate() {
        if b.parent == WORLD {
            roots.push(i);
        } else if b.parent == b.name {
            v.error(
                root.index(i).key("parent"),
                format!("body `{}` cannot be its own parent", b.name),
            );
        } else if !names.contains_key(b.parent.as_str()) {
            v.error(
                root.index(i).key("parent"),
                format!("unknown parent `{}` (a body name or \"{WORLD}\")", b.parent),
            );
        }
    }
    match roots.as_slice() {
        [] => v.error(
            root.clone(),
            format!("no body has parent = \"{WORLD}\" (the floating base)"),
        ),
        [_] => {}
        [first, rest @ ..] => {
            for &r in rest {
                v.error(
                    root.index(r).key("parent"),
                    format!("a second root: body[{first}] already has parent = \"{WORLD}\""),
                );
            }
        }
    }
    // Cycles: follow the parents from every body; report each cycle once, at its first body.
    let mut reported = vec![false; bodies.len()];
    for start in 0..bodies.len() {
        let mut chain = vec![start];
        let mut cur = start;
        while let Some(&p) = names.get(bodies[cur].parent.as_str()) {
            if p == cur {
                break;
            }
            if let Some(pos) = chain.iter().position(|&c| c == p) {
                let cycle = &chain[pos..];
                if cycle.iter().all(|&c| !reported[c]) {
                    let first = *cycle.iter().min().unwrap_or(&p);
                    let mut names_in: Vec<&str> =
                        cycle.iter().map(|&c| bodies[c].name.as_str()).collect();
                    names_in.push(bodies[p].name.as_str());
                    v.error(
                        root.index(first).key("parent"),
                        format!("cyclic parents: {}", names_in.join(" → ")),
                    );
                }
                for &c in cycle {
                    reported[c] = true;
                }
                break;
            }
            chain.push(p);
            cur = p;
        }
    }
}

/// The bodies in an order where every parent comes before its children (file order kept where
/// possible), or `None` when the parents do not form a tree under `"world"`.
fn topological_order(bodies: &[BodySection]) -> Option<Vec<usize>> {
    let mut done = vec![false; bodies.len()];
    let mut order = Vec::with_capacity(bodies.len());
    let index: HashMap<&str, usize> = bodies
        .iter()
        .enumerate()
        .map(|(i, b)| (b.name.as_str(), i))
        .collect();
    while order.len() < bodies.len() {
        let before = order.len();
        for (i, b) in bodies.iter().enumerate() {
            if done[i] {
                continue;
            }
            let ready = b.parent == WORLD || index.get(b.parent.as_str()).is_some_and(|&p| done[p]);
            if ready {
                done[i] = true;
                order.push(i);
            }
        }
        if order.len() == before {
            return None;
        }
    }
    Some(order)
}

/// Builds the skeleton of a validated `[[body]]` array in a gravity field of magnitude
/// `gravity` [m/s²] along −z. Degrees become radians here.
///
/// # Errors
/// A [`SkeletonError`] when the sections were not validated and are inconsistent.
pub fn build_skeleton(
    world: &WorldSection,
    bodies: &[BodySection],
) -> Result<Skeleton, SkeletonError> {
    let order = topological_order(bodies).ok_or_else(|| SkeletonError::UnknownName {
        what: "parent chain to \"world\" for a body",
        name: bodies.first().map(|b| b.name.clone()).unwrap_or_default(),
    })?;
    let mut builder = SkeletonBuilder::new(Vector3::new(0.0, 0.0, -world.gravity));
    // For every body already built: (its last joint, its joint centre in world at neutral).
    let mut built: HashMap<&str, (usize, Vector3<f64>)> = HashMap::new();
    for &bi in &order {
        let b = &bodies[bi];
        let centre = Vector3::from(b.joint_centre);
        let (mut parent, parent_centre) = match built.get(b.parent.as_str()) {
            Some(&(j, c)) => (Some(j), c),
            None => (None, Vector3::zeros()),
        };
        let is_root = b.parent == WORLD;
        for (k, d) in b.dof.iter().enumerate() {
            let placement = if k == 0 {
                Pose::translation(centre - parent_centre)
            } else {
                Pose::IDENTITY
            };
            let role = match (is_root, d.actuated) {
                (true, _) => DofRole::Base,
                (false, Some(true)) => DofRole::Actuated,
                (false, _) => DofRole::Passive,
            };
            let to_internal = |x: f64| match d.kind {
                JointKind::Revolute => x.to_radians(),
                JointKind::Prismatic => x,
            };
            let limits = [
                d.limit_lower.map_or(f64::NEG_INFINITY, to_internal),
                d.limit_upper.map_or(f64::INFINITY, to_internal),
            ];
            let j = builder.add_joint(JointDef {
                name: d.name.clone(),
                parent,
                placement,
                kind: d.kind,
                axis: Vector3::from(d.axis),
                role,
                limits,
            })?;
            parent = Some(j);
        }
        let Some(last) = parent.filter(|_| !b.dof.is_empty()) else {
            return Err(SkeletonError::UnknownName {
                what: "DoF of body",
                name: b.name.clone(),
            });
        };
        let origin = b.origin();
        builder.add_body(BodyDef {
            name: b.name.clone(),
            joint: last,
            placement: Pose::translation(origin - centre),
            inertia: Inertia::new(b.mass, Vector3::from(b.com) - origin, b.inertia_matrix()),
        })?;
        built.insert(&b.name, (last, centre));
    }
    Ok(builder.build())
}
