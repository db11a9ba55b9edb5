//! The skeleton: a tree of rigid bodies connected by single-DoF joints (the model), and
//! [`Data`], the preallocated workspace every kinematics and dynamics algorithm writes into.
//!
//! This file owns the tree's structure and its names; the algorithms live in
//! [`super::kinematics`] and [`super::dynamics`] and never change a [`Skeleton`].
//!
//! # Joints, DoFs and bodies
//!
//! Every joint of the tree has exactly one degree of freedom (revolute or prismatic, about or
//! along a unit axis given in the joint's frame), so *joint index = DoF index* = index into the
//! generalised coordinates q, velocities q̇ and forces τ (dimension [`Skeleton::nv`]). Joints
//! are stored in topological order: a joint's parent always has a smaller index.
//!
//! A joint `i` places its frame relative to its parent joint's frame (or the world) by
//! `placement_i ∘ X_J(q_i)`, where `placement_i` is fixed and `X_J` rotates by `q_i` \[rad\]
//! about, or translates by `q_i` \[m\] along, the axis. Multi-DoF joints are chains of such
//! joints through massless intermediate frames:
//!
//! - the **free base** is prismatic x, y, z along the world axes, then revolute z, y, x
//!   (intrinsic Cardan angles, R = Rz(q4)·Ry(q5)·Rx(q6)), so q1..q6 are true generalised
//!   coordinates and q̇1..q̇6 their time derivatives; the parametrisation is singular at
//!   q5 = ±90° (the pelvis pitched to horizontal), an attitude a standing or squatting body
//!   never reaches;
//! - a **two-DoF joint** is AA (about +x) then FE (about +y of the massless frame AA leaves).
//!
//! A [`Body`] (mass, centre of mass, inertia) is carried by one joint: the last of its chain.
//! The body's own frame is fixed in that joint's frame at [`Body::placement`].
//!
//! # Roles
//!
//! Each DoF has a [`DofRole`]: the six base coordinates q1..q6 of the paper's Eq. (1), the
//! muscle-actuated joint angles θ, or the passive angles θ̃. [`Skeleton::actuated_dofs`] and
//! [`Skeleton::passive_dofs`] give the partition as index lists in topological order.

use std::collections::HashMap;

use nalgebra::{DMatrix, DVector, Matrix3, Unit, Vector3, Vector6};
use thiserror::Error;

use super::spatial::{ArticulatedInertia, Force, Inertia, Motion, Pose};

/// The kind of a single-DoF joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    /// Rotation by q \[rad\] about the axis (right-handed).
    Revolute,
    /// Translation by q \[m\] along the axis.
    Prismatic,
}

/// What drives a DoF, in the paper's partition q = [q1..q6, θ, θ̃].
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DofRole {
    /// One of the floating base's coordinates q1..q6 (unactuated; moved by contacts).
    Base,
    /// A joint angle θ actuated by muscle–tendon units.
    Actuated,
    /// A joint angle θ̃ without muscles (held by passive elements only).
    Passive,
}

/// The definition of one single-DoF joint, as given to [`SkeletonBuilder::add_joint`].
#[derive(Debug, Clone)]
pub struct JointDef {
    /// The DoF's name (unique), e.g. `Hp_FE_l`.
    pub name: String,
    /// Index of the parent joint, `None` for a joint attached to the world.
    pub parent: Option<usize>,
    /// Pose of this joint's frame at q = 0 in the parent joint's frame (or the world).
    pub placement: Pose,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// The axis in this joint's frame; normalised by the builder, must not be zero.
    pub axis: Vector3<f64>,
    /// Base, actuated or passive.
    pub role: DofRole,
    /// Lower and upper limit \[rad\] or \[m\]; `±∞` when unlimited.
    pub limits: [f64; 2],
}

/// One single-DoF joint of a built [`Skeleton`].
#[derive(Debug, Clone)]
pub struct Joint {
    /// The DoF's name.
    pub name: String,
    /// Index of the parent joint, `None` for a joint attached to the world.
    pub parent: Option<usize>,
    /// Pose of this joint's frame at q = 0 in the parent joint's frame (or the world).
    pub placement: Pose,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Unit axis in this joint's frame.
    pub axis: Unit<Vector3<f64>>,
    /// Base, actuated or passive.
    pub role: DofRole,
    /// Lower and upper limit \[rad\] or \[m\].
    pub limits: [f64; 2],
    /// The inertia carried by this joint's frame (zero for massless intermediate frames).
    pub inertia: Inertia,
    /// The body this joint carries, if any.
    pub body: Option<usize>,
    /// Whether `placement` is a pure translation (lets forward kinematics skip a product).
    pub placement_is_translation: bool,
    /// `Some(k)` when the axis is exactly the coordinate axis e_k (k = 0, 1, 2): forward
    /// kinematics then builds the rotation and the world pose with the zero products left out.
    pub axis_index: Option<usize>,
}

impl Joint {
    /// The motion subspace S in the world frame, for this joint's world pose `o_m_i`.
    #[inline]
    #[must_use]
    pub fn subspace_world(&self, o_m_i: &Pose) -> Motion {
        // For a coordinate axis e_k the product is column k exactly (the other terms are
        // products with zero).
        let a = match self.axis_index {
            Some(k) => o_m_i.rot.column(k).into_owned(),
            None => o_m_i.rot * self.axis.as_ref(),
        };
        match self.kind {
            JointKind::Revolute => Motion::new(a, o_m_i.pos.cross(&a)),
            JointKind::Prismatic => Motion::new(Vector3::zeros(), a),
        }
    }

    /// The motion subspace S in the joint's own frame: `[axis; 0]` or `[0; axis]`.
    #[inline]
    #[must_use]
    pub fn subspace_local(&self) -> Motion {
        match self.kind {
            JointKind::Revolute => Motion::new(self.axis.into_inner(), Vector3::zeros()),
            JointKind::Prismatic => Motion::new(Vector3::zeros(), self.axis.into_inner()),
        }
    }

    /// This joint's frame in the world at coordinate `q`, given its parent's world pose
    /// (`None` for a joint on the world): `(parent ∘ pose_in_parent(q), pose_in_parent(q))`.
    ///
    /// For a revolute joint about a coordinate axis with a translation-only placement (every
    /// joint of the DHM but the base's translations) the rotation's zero entries and the
    /// products with them are left out, and so is the product with a zero placement: the same
    /// values as the general composition (which adds those products as exact zeros), from
    /// about a third of the arithmetic. `pose_in_parent` and [`Pose::compose`] remain the
    /// definition; a unit test holds the two to the same numbers.
    #[inline]
    #[must_use]
    pub fn world_pose(&self, parent: Option<&Pose>, q: f64) -> (Pose, Pose) {
        let (JointKind::Revolute, true, Some(k)) =
            (self.kind, self.placement_is_translation, self.axis_index)
        else {
            let li = self.pose_in_parent(q);
            let oi = parent.map_or(li, |p| p.compose(&li));
            return (li, oi);
        };
        let (s, c) = q.sin_cos();
        // Rodrigues' entries for a = e_k: c + (1 − c) on the axis, ±s off it, c on the plane.
        let d = c + (1.0 - c);
        let r = match k {
            0 => Matrix3::new(d, 0.0, 0.0, 0.0, c, -s, 0.0, s, c),
            1 => Matrix3::new(c, 0.0, s, 0.0, d, 0.0, -s, 0.0, c),
            _ => Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, d),
        };
        let t = self.placement.pos;
        let li = Pose::new(r, t);
        let Some(p) = parent else {
            return (li, li);
        };
        let a = &p.rot;
        let col = |m: usize| Vector3::new(a[(0, m)], a[(1, m)], a[(2, m)]);
        // Columns of Rp·R: e_k ↦ Rp_k d, e_i ↦ Rp_i c + Rp_j s, e_j ↦ Rp_j c − Rp_i s, with
        // (k, i, j) cyclic.
        let (i, j) = match k {
            0 => (1, 2),
            1 => (2, 0),
            _ => (0, 1),
        };
        let (pk, pi, pj) = (col(k), col(i), col(j));
        let ck = pk * d;
        let ci = pi * c + pj * s;
        let cj = pi * (-s) + pj * c;
        let rot = match k {
            0 => Matrix3::from_columns(&[ck, ci, cj]),
            1 => Matrix3::from_columns(&[cj, ck, ci]),
            _ => Matrix3::from_columns(&[ci, cj, ck]),
        };
        let pos = if t == Vector3::zeros() {
            p.pos
        } else {
            p.pos + a * t
        };
        (li, Pose::new(rot, pos))
    }

    /// The pose of this joint's frame in its parent's frame at coordinate `q` [rad or m].
    #[inline]
    #[must_use]
    pub fn pose_in_parent(&self, q: f64) -> Pose {
        match self.kind {
            JointKind::Revolute if self.placement_is_translation => Pose::new(
                super::spatial::rotation_about(&self.axis, q),
                self.placement.pos,
            ),
            JointKind::Revolute => Pose::new(
                self.placement.rot * super::spatial::rotation_about(&self.axis, q),
                self.placement.pos,
            ),
            JointKind::Prismatic => Pose::new(
                self.placement.rot,
                self.placement.pos + self.placement.rot * (self.axis.as_ref() * q),
            ),
        }
    }
}

/// The definition of one rigid body, as given to [`SkeletonBuilder::add_body`].
#[derive(Debug, Clone)]
pub struct BodyDef {
    /// The body's name (unique), e.g. `thigh_l`.
    pub name: String,
    /// The joint that carries it.
    pub joint: usize,
    /// Pose of the body's frame in the joint's frame.
    pub placement: Pose,
    /// Mass \[kg\] (> 0), centre of mass \[m\] and inertia about it [kg m²], in the body's frame.
    pub inertia: Inertia,
}

/// One rigid body of a built [`Skeleton`].
#[derive(Debug, Clone)]
pub struct Body {
    /// The body's name.
    pub name: String,
    /// The joint that carries it.
    pub joint: usize,
    /// Pose of the body's frame in the joint's frame.
    pub placement: Pose,
    /// Inertia in the body's frame.
    pub inertia: Inertia,
    /// Whether `placement` is a pure translation (lets a body pose skip a product).
    pub placement_is_translation: bool,
}

/// A problem building a skeleton or calling an algorithm on it.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SkeletonError {
    /// Two joints or two bodies share a name.
    #[error("duplicate {what} name `{name}`")]
    DuplicateName {
        /// "joint" or "body".
        what: &'static str,
        /// The name.
        name: String,
    },
    /// A joint's parent index is not smaller than its own.
    #[error(
        "joint `{name}`: parent {parent} is not an earlier joint (joints must be in topological order)"
    )]
    NotTopological {
        /// The joint.
        name: String,
        /// The offending parent index.
        parent: usize,
    },
    /// A joint axis is zero or not finite.
    #[error("joint `{name}`: the axis must be finite and non-zero")]
    BadAxis {
        /// The joint.
        name: String,
    },
    /// A body refers to a joint that does not exist or already carries a body.
    #[error("body `{name}`: joint {joint} does not exist or already carries a body")]
    BadBodyJoint {
        /// The body.
        name: String,
        /// The joint index.
        joint: usize,
    },
    /// A name was looked up and not found.
    #[error("no {what} named `{name}`")]
    UnknownName {
        /// "DoF" or "body".
        what: &'static str,
        /// The name.
        name: String,
    },
    /// A vector or matrix argument has the wrong size.
    #[error("{what} has dimension {got}, expected {expected}")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// The expected dimension.
        expected: usize,
        /// The given dimension.
        got: usize,
    },
    /// The mass matrix is not positive definite (a degenerate tree or non-finite state).
    #[error("the mass matrix is not positive definite at DoF `{dof}`")]
    NotPositiveDefinite {
        /// The DoF where the Cholesky factorisation failed.
        dof: String,
    },
    /// An operation needs the standard free base (x, y, z, rz, ry, rx) and the tree has none.
    #[error("the skeleton has no free base (prismatic x, y, z then revolute z, y, x at the root)")]
    NoFreeBase,
}

/// The standard free base: the six root joints and where the root frame sits at q = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeBase {
    /// DoF indices of x, y, z, rz, ry, rx.
    pub dofs: [usize; 6],
    /// World position of the root body's joint frame at q = 0 \[m\].
    pub origin: Vector3<f64>,
}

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

/// The immutable kinematic tree: joints (one DoF each, topological order), bodies, names,
/// roles and gravity. Build it with [`SkeletonBuilder`] or from a model file
/// (`synmove::model::ModelFile::skeleton`).
#[derive(Debug, Clone)]
pub struct Skeleton {
    gravity: Vector3<f64>,
    joints: Vec<Joint>,
    bodies: Vec<Body>,
    /// For each joint, the joints from the root to it (inclusive), root first.
    support: Vec<Vec<usize>>,
    children: Vec<Vec<usize>>,
    dof_index: HashMap<String, usize>,
    body_index: HashMap<String, usize>,
    base: Vec<usize>,
    actuated: Vec<usize>,
    passive: Vec<usize>,
    free_base: Option<FreeBase>,
}

impl Skeleton {
    /// Number of DoFs (= joints): the dimension of q, q̇, q̈ and τ.
    #[inline]
    #[must_use]
    pub fn nv(&self) -> usize {
        self.joints.len()
    }

    /// The gravitational acceleration in the world frame [m/s²].
    #[inline]
    #[must_use]
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// All joints in topological order.
    #[inline]
    #[must_use]
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// The joint (DoF) with index `i`.
    #[inline]
    #[must_use]
    pub fn joint(&self, i: usize) -> &Joint {
        &self.joints[i]
    }

    /// All bodies, in the order they were added.
    #[inline]
    #[must_use]
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    /// The body with index `b`.
    #[inline]
    #[must_use]
    pub fn body(&self, b: usize) -> &Body {
        &self.bodies[b]
    }

    /// The joints from the root to joint `i` (inclusive), root first: the DoFs that move `i`.
    #[inline]
    #[must_use]
    pub fn support(&self, i: usize) -> &[usize] {
        &self.support[i]
    }

    /// The child joints of joint `i`.
    #[inline]
    #[must_use]
    pub fn children(&self, i: usize) -> &[usize] {
        &self.children[i]
    }

    /// Whether joint `j` lies in the subtree rooted at joint `root` (`root` included).
    #[inline]
    #[must_use]
    pub fn in_subtree(&self, j: usize, root: usize) -> bool {
        self.support[j].contains(&root)
    }

    /// The index of the DoF called `name`, if any.
    #[must_use]
    pub fn dof_index(&self, name: &str) -> Option<usize> {
        self.dof_index.get(name).copied()
    }

    /// The index of the DoF called `name`.
    ///
    /// # Errors
    /// [`SkeletonError::UnknownName`] when there is none.
    pub fn dof(&self, name: &str) -> Result<usize, SkeletonError> {
        self.dof_index(name)
            .ok_or_else(|| SkeletonError::UnknownName {
                what: "DoF",
                name: name.to_string(),
            })
    }

    /// The index of the body called `name`, if any.
    #[must_use]
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.body_index.get(name).copied()
    }

    /// The index of the body called `name`.
    ///
    /// # Errors
    /// [`SkeletonError::UnknownName`] when there is none.
    pub fn body_by_name(&self, name: &str) -> Result<usize, SkeletonError> {
        self.body_index(name)
            .ok_or_else(|| SkeletonError::UnknownName {
                what: "body",
                name: name.to_string(),
            })
    }

    /// The DoF names in index order.
    pub fn dof_names(&self) -> impl Iterator<Item = &str> {
        self.joints.iter().map(|j| j.name.as_str())
    }

    /// The base DoFs q1..q6 (empty for a fixed-base tree).
    #[inline]
    #[must_use]
    pub fn base_dofs(&self) -> &[usize] {
        &self.base
    }

    /// The muscle-actuated DoFs θ, in index order.
    #[inline]
    #[must_use]
    pub fn actuated_dofs(&self) -> &[usize] {
        &self.actuated
    }

    /// The passive DoFs θ̃, in index order.
    #[inline]
    #[must_use]
    pub fn passive_dofs(&self) -> &[usize] {
        &self.passive
    }

    /// The standard free base, if the root is one (see the module documentation).
    #[inline]
    #[must_use]
    pub fn free_base(&self) -> Option<FreeBase> {
        self.free_base
    }

    /// The total mass \[kg\].
    #[must_use]
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.inertia.mass).sum()
    }

    /// Checks that a vector argument has dimension [`Self::nv`].
    ///
    /// # Errors
    /// [`SkeletonError::Dimension`] otherwise.
    #[inline]
    pub fn check_nv(&self, what: &'static str, len: usize) -> Result<(), SkeletonError> {
        if len == self.nv() {
            Ok(())
        } else {
            Err(SkeletonError::Dimension {
                what,
                expected: self.nv(),
                got: len,
            })
        }
    }
}

/// The workspace of the rigid-body algorithms: every buffer they need, sized for one
/// [`Skeleton`] at construction, so that no algorithm allocates. All spatial quantities are
/// expressed in the world frame at the world origin.
///
/// Fields are public so results can be read without copies; which algorithm fills which field
/// is said on each.
#[derive(Debug, Clone)]
pub struct Data {
    /// Pose of each joint frame in its parent's frame (forward kinematics).
    pub li_m_i: Vec<Pose>,
    /// Pose of each joint frame in the world (forward kinematics).
    pub o_m_i: Vec<Pose>,
    /// Each joint's motion subspace S in the world frame (forward kinematics).
    pub s: Vec<Motion>,
    /// Each joint frame's spatial velocity (velocity pass: forward kinematics with q̇, RNEA, ABA).
    pub v: Vec<Motion>,
    /// Each joint frame's spatial acceleration, gravity included as a fictitious upward
    /// acceleration of the world (RNEA, ABA).
    pub a: Vec<Motion>,
    /// The velocity-product acceleration `v × S q̇` of each joint (ABA).
    pub c: Vec<Motion>,
    /// RNEA: the force each joint transmits to its frame's subtree; ABA: bias forces pᴬ.
    pub f: Vec<Force>,
    /// Each joint's carried inertia in the world frame (forward kinematics).
    pub o_inertia: Vec<Inertia>,
    /// CRBA: composite inertias; ABA: articulated-body inertias Iᴬ.
    pub ia: Vec<ArticulatedInertia>,
    /// ABA: U = Iᴬ S.
    pub u_aba: Vec<Vector6<f64>>,
    /// ABA: D = Sᵀ U.
    pub d_aba: Vec<f64>,
    /// ABA: 1/D.
    pub inv_d_aba: Vec<f64>,
    /// ABA: u = τ − Sᵀ pᴬ.
    pub uu_aba: Vec<f64>,
    /// Subtree masses \[kg\] (COM Jacobian).
    pub subtree_mass: Vec<f64>,
    /// Subtree first moments Σ m c [kg m] (COM Jacobian).
    pub subtree_mc: Vec<Vector3<f64>>,
    /// The joint-space mass matrix M(q) (CRBA), nv × nv, both triangles filled.
    pub m: DMatrix<f64>,
    /// Cholesky factor of M (lower triangle; forward dynamics by CRBA).
    pub chol: DMatrix<f64>,
    /// Generalised accelerations q̈ [rad/s², m/s²] (ABA, forward dynamics by CRBA).
    pub ddq: DVector<f64>,
    /// Generalised forces τ [N m, N] (RNEA).
    pub tau: DVector<f64>,
    /// Bias forces c(q, q̇) of Eq. (1) (forward dynamics by CRBA).
    pub bias: DVector<f64>,
    /// Whole-body centre of mass \[m\] (centre of mass).
    pub com: Vector3<f64>,
    /// Whole-body centre-of-mass velocity [m/s] (centre of mass with q̇).
    pub vcom: Vector3<f64>,
}

impl Data {
    /// A workspace sized for `skel`.
    #[must_use]
    pub fn new(skel: &Skeleton) -> Self {
        let n = skel.nv();
        Self {
            li_m_i: vec![Pose::IDENTITY; n],
            o_m_i: vec![Pose::IDENTITY; n],
            s: vec![Motion::ZERO; n],
            v: vec![Motion::ZERO; n],
            a: vec![Motion::ZERO; n],
            c: vec![Motion::ZERO; n],
            f: vec![Force::ZERO; n],
            o_inertia: vec![Inertia::ZERO; n],
            ia: vec![ArticulatedInertia::default(); n],
            u_aba: vec![Vector6::zeros(); n],
            d_aba: vec![0.0; n],
            inv_d_aba: vec![0.0; n],
            uu_aba: vec![0.0; n],
            subtree_mass: vec![0.0; n],
            subtree_mc: vec![Vector3::zeros(); n],
            m: DMatrix::zeros(n, n),
            chol: DMatrix::zeros(n, n),
            ddq: DVector::zeros(n),
            tau: DVector::zeros(n),
            bias: DVector::zeros(n),
            com: Vector3::zeros(),
            vcom: Vector3::zeros(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exact-zero-free world pose of an axis-aligned revolute joint gives the numbers of the
    /// general composition `parent ∘ (placement ∘ Rodrigues(axis, q))`, the products with zero
    /// included, at random parents, placements and angles (beyond a quarter turn too, where
    /// c + (1 − c) is not exactly 1).
    #[test]
    fn the_axis_aligned_world_pose_equals_the_general_composition() {
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for k in 0..3 {
            for zero_placement in [false, true] {
                for _ in 0..200 {
                    let parent = Pose::new(
                        super::super::spatial::rotation_about(
                            &Unit::new_normalize(Vector3::new(rnd(), rnd(), rnd())),
                            3.0 * rnd(),
                        ),
                        Vector3::new(rnd(), rnd(), rnd()),
                    );
                    let t = if zero_placement {
                        Vector3::zeros()
                    } else {
                        Vector3::new(rnd(), rnd(), rnd())
                    };
                    let joint = Joint {
                        name: "j".into(),
                        parent: Some(0),
                        placement: Pose::translation(t),
                        kind: JointKind::Revolute,
                        axis: Unit::new_normalize(Vector3::ith(k, 1.0)),
                        role: DofRole::Actuated,
                        limits: [f64::NEG_INFINITY, f64::INFINITY],
                        inertia: Inertia::ZERO,
                        body: None,
                        placement_is_translation: true,
                        axis_index: Some(k),
                    };
                    let q = 4.0 * rnd();
                    let (li, oi) = joint.world_pose(Some(&parent), q);
                    let li_ref = joint.pose_in_parent(q);
                    let oi_ref = parent.compose(&li_ref);
                    // `==` on f64: the same value (a zero may differ in its sign only).
                    assert_eq!(li.rot, li_ref.rot, "axis {k}, q = {q}");
                    assert_eq!(li.pos, li_ref.pos);
                    assert_eq!(oi.rot, oi_ref.rot, "axis {k}, q = {q}");
                    assert_eq!(oi.pos, oi_ref.pos, "axis {k}, q = {q}");
                    let a = oi.rot * joint.axis.as_ref();
                    assert_eq!(
                        joint.subspace_world(&oi),
                        Motion::new(a, oi.pos.cross(&a)),
                        "axis {k}"
                    );
                }
            }
        }
    }
}
