//! Building a skeleton joint by joint and body by body, and recognising the standard free
//! base.

use nalgebra::{Matrix3, Unit, Vector3};

use super::{
    Body, BodyDef, DofRole, FreeBase, Joint, JointDef, JointKind, Skeleton, SkeletonError,
};
use crate::plant::spatial::Inertia;

/// Builds a [`Skeleton`] joint by joint and body by body.
#[derive(Debug, Clone)]
pub struct SkeletonBuilder {
    gravity: Vector3<f64>,
    joints: Vec<Joint>,
    bodies: Vec<Body>,
}

impl SkeletonBuilder {
    /// An empty tree in a field of gravitational acceleration `gravity` [m/s²] (world frame,
    /// e.g. `(0, 0, −9.81)`).
    #[must_use]
    pub fn new(gravity: Vector3<f64>) -> Self {
        Self {
            gravity,
            joints: Vec::new(),
            bodies: Vec::new(),
        }
    }

    /// Adds a joint and returns its index (= its DoF index).
    ///
    /// # Errors
    /// A duplicate name, a parent that is not an earlier joint, or a zero axis.
    pub fn add_joint(&mut self, def: JointDef) -> Result<usize, SkeletonError> {
        let index = self.joints.len();
        if self.joints.iter().any(|j| j.name == def.name) {
            return Err(SkeletonError::DuplicateName {
                what: "joint",
                name: def.name,
            });
        }
        if let Some(p) = def.parent
            && p >= index
        {
            return Err(SkeletonError::NotTopological {
                name: def.name,
                parent: p,
            });
        }
        let n = def.axis.norm();
        if !n.is_finite() || n < 1e-12 {
            return Err(SkeletonError::BadAxis { name: def.name });
        }
        let placement_is_translation = def.placement.rot == Matrix3::identity();
        let axis = Unit::new_normalize(def.axis);
        let axis_index = (0..3).find(|&k| axis.as_ref() == &Vector3::ith(k, 1.0));
        self.joints.push(Joint {
            placement_is_translation,
            axis_index,
            name: def.name,
            parent: def.parent,
            placement: def.placement,
            kind: def.kind,
            axis,
            role: def.role,
            limits: def.limits,
            inertia: Inertia::ZERO,
            body: None,
        });
        Ok(index)
    }

    /// Attaches a body to a joint and returns the body's index.
    ///
    /// # Errors
    /// A duplicate name, or a joint that does not exist or already carries a body.
    pub fn add_body(&mut self, def: BodyDef) -> Result<usize, SkeletonError> {
        if self.bodies.iter().any(|b| b.name == def.name) {
            return Err(SkeletonError::DuplicateName {
                what: "body",
                name: def.name,
            });
        }
        let index = self.bodies.len();
        let Some(joint) = self.joints.get_mut(def.joint).filter(|j| j.body.is_none()) else {
            return Err(SkeletonError::BadBodyJoint {
                name: def.name,
                joint: def.joint,
            });
        };
        joint.body = Some(index);
        joint.inertia = def.inertia.transformed(&def.placement);
        self.bodies.push(Body {
            name: def.name,
            joint: def.joint,
            placement_is_translation: def.placement.rot == Matrix3::identity(),
            placement: def.placement,
            inertia: def.inertia,
        });
        Ok(index)
    }

    /// The finished, immutable tree.
    #[must_use]
    pub fn build(self) -> Skeleton {
        let nv = self.joints.len();
        let mut support: Vec<Vec<usize>> = Vec::with_capacity(nv);
        let mut children = vec![Vec::new(); nv];
        for (i, j) in self.joints.iter().enumerate() {
            let mut s: Vec<usize> = match j.parent {
                Some(p) => {
                    children[p].push(i);
                    support[p].clone()
                }
                None => Vec::new(),
            };
            s.push(i);
            support.push(s);
        }
        let dof_index = self
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| (j.name.clone(), i))
            .collect();
        let body_index = self
            .bodies
            .iter()
            .enumerate()
            .map(|(i, b)| (b.name.clone(), i))
            .collect();
        let by_role =
            |r: DofRole| -> Vec<usize> { (0..nv).filter(|&i| self.joints[i].role == r).collect() };
        let base = by_role(DofRole::Base);
        let actuated = by_role(DofRole::Actuated);
        let passive = by_role(DofRole::Passive);
        let mut skel = Skeleton {
            gravity: self.gravity,
            joints: self.joints,
            bodies: self.bodies,
            support,
            children,
            dof_index,
            body_index,
            base,
            actuated,
            passive,
            free_base: None,
        };
        skel.free_base = detect_free_base(&skel);
        skel
    }
}

fn detect_free_base(s: &Skeleton) -> Option<FreeBase> {
    use JointKind::{Prismatic, Revolute};
    if s.joints.len() < 6 {
        return None;
    }
    let expected = [
        (Prismatic, Vector3::x()),
        (Prismatic, Vector3::y()),
        (Prismatic, Vector3::z()),
        (Revolute, Vector3::z()),
        (Revolute, Vector3::y()),
        (Revolute, Vector3::x()),
    ];
    for (i, (kind, axis)) in expected.iter().enumerate() {
        let j = &s.joints[i];
        let parent_ok = if i == 0 {
            j.parent.is_none()
        } else {
            j.parent == Some(i - 1)
        };
        let placement_ok = (j.placement.rot - Matrix3::identity()).norm() < 1e-12
            && (i == 0 || j.placement.pos.norm() < 1e-12);
        let massless_ok = i == 5 || j.inertia.is_massless();
        if !(parent_ok
            && placement_ok
            && massless_ok
            && j.kind == *kind
            && (j.axis.as_ref() - axis).norm() < 1e-12)
        {
            return None;
        }
    }
    Some(FreeBase {
        dofs: [0, 1, 2, 3, 4, 5],
        origin: s.joints[0].placement.pos,
    })
}
