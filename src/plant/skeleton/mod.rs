//! The skeleton: a tree of rigid bodies connected by single-DoF joints (the model), and
//! [`Data`], the preallocated workspace every kinematics and dynamics algorithm writes into.
//!
//! This module owns the tree's structure and its names; the algorithms live in
//! [`super::kinematics`] and [`super::dynamics`] and never change a [`Skeleton`]. This file
//! holds the tree, its bodies and errors; `joint.rs` the joints, `builder.rs`
//! [`SkeletonBuilder`], `data.rs` the workspace [`Data`].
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

use nalgebra::Vector3;
use thiserror::Error;

use super::spatial::{Inertia, Pose};

mod builder;
mod data;
mod joint;

pub use builder::SkeletonBuilder;
pub use data::Data;
pub use joint::{DofRole, Joint, JointDef, JointKind};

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
