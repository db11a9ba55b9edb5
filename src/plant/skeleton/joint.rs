//! The single-DoF joints: their kinds and roles, the definition given to the builder, and a
//! built joint with its motion subspace and pose.

use nalgebra::{Matrix3, Unit, Vector3};

use crate::plant::spatial::{Inertia, Motion, Pose};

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

/// The definition of one single-DoF joint, as given to
/// [`SkeletonBuilder::add_joint`](super::SkeletonBuilder::add_joint).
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

/// One single-DoF joint of a built [`Skeleton`](super::Skeleton).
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
                crate::plant::spatial::rotation_about(&self.axis, q),
                self.placement.pos,
            ),
            JointKind::Revolute => Pose::new(
                self.placement.rot * crate::plant::spatial::rotation_about(&self.axis, q),
                self.placement.pos,
            ),
            JointKind::Prismatic => Pose::new(
                self.placement.rot,
                self.placement.pos + self.placement.rot * (self.axis.as_ref() * q),
            ),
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
                        crate::plant::spatial::rotation_about(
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
