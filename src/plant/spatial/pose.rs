//! [`Pose`], the rigid transform acting on points, motions and forces, and the rotation
//! matrix about an axis and its logarithm.

use nalgebra::{Matrix3, Matrix6, Unit, Vector3};

use super::{Force, Motion, skew};

/// A rigid transform: the pose of a frame B in a frame A, with `rot` the rotation matrix whose
/// columns are B's axes in A's coordinates and `pos` \[m\] B's origin in A's coordinates.
///
/// Acting on a point, motion or force expressed in B ([`Pose::act_point`],
/// [`Pose::act_motion`], [`Pose::act_force`]) gives it in A; the `inv_act_*` methods go from A
/// to B. These are Featherstone's Plücker transforms `ᴬX_B` and `ᴬX_B*`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rotation from B coordinates to A coordinates.
    pub rot: Matrix3<f64>,
    /// Origin of B in A \[m\].
    pub pos: Vector3<f64>,
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Pose {
    /// The identity transform.
    pub const IDENTITY: Self = Self {
        rot: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        pos: Vector3::new(0.0, 0.0, 0.0),
    };

    /// A transform from a rotation and a translation.
    #[inline]
    #[must_use]
    pub fn new(rot: Matrix3<f64>, pos: Vector3<f64>) -> Self {
        Self { rot, pos }
    }

    /// A pure translation by `pos` \[m\].
    #[inline]
    #[must_use]
    pub fn translation(pos: Vector3<f64>) -> Self {
        Self {
            rot: Matrix3::identity(),
            pos,
        }
    }

    /// A pure rotation by `angle` \[rad\] about the unit `axis` (right-handed).
    #[inline]
    #[must_use]
    pub fn rotation(axis: &Unit<Vector3<f64>>, angle: f64) -> Self {
        Self {
            rot: rotation_about(axis, angle),
            pos: Vector3::zeros(),
        }
    }

    /// The composition `self ∘ other`: if `self` is ᴬT_B and `other` is ᴮT_C, the result is
    /// ᴬT_C.
    #[inline]
    #[must_use]
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose {
            rot: self.rot * other.rot,
            pos: self.pos + self.rot * other.pos,
        }
    }

    /// The inverse transform ᴮT_A.
    #[inline]
    #[must_use]
    pub fn inverse(&self) -> Pose {
        let rt = self.rot.transpose();
        Pose {
            rot: rt,
            pos: -(rt * self.pos),
        }
    }

    /// A point given in B, expressed in A \[m\].
    #[inline]
    #[must_use]
    pub fn act_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rot * p + self.pos
    }

    /// A point given in A, expressed in B \[m\].
    #[inline]
    #[must_use]
    pub fn inv_act_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rot.tr_mul(&(p - self.pos))
    }

    /// A motion given in B (at B's origin), expressed in A (at A's origin).
    #[inline]
    #[must_use]
    pub fn act_motion(&self, m: &Motion) -> Motion {
        let w = self.rot * m.w;
        Motion {
            w,
            v: self.rot * m.v + self.pos.cross(&w),
        }
    }

    /// A motion given in A, expressed in B.
    #[inline]
    #[must_use]
    pub fn inv_act_motion(&self, m: &Motion) -> Motion {
        Motion {
            w: self.rot.tr_mul(&m.w),
            v: self.rot.tr_mul(&(m.v - self.pos.cross(&m.w))),
        }
    }

    /// A force given in B (moment about B's origin), expressed in A (moment about A's origin).
    #[inline]
    #[must_use]
    pub fn act_force(&self, f: &Force) -> Force {
        let lin = self.rot * f.f;
        Force {
            n: self.rot * f.n + self.pos.cross(&lin),
            f: lin,
        }
    }

    /// A force given in A, expressed in B.
    #[inline]
    #[must_use]
    pub fn inv_act_force(&self, f: &Force) -> Force {
        Force {
            n: self.rot.tr_mul(&(f.n - self.pos.cross(&f.f))),
            f: self.rot.tr_mul(&f.f),
        }
    }

    /// The Plücker motion transform ᴬX_B as a 6 × 6 matrix (for tests and exports).
    #[must_use]
    pub fn to_motion_matrix(&self) -> Matrix6<f64> {
        let mut x = Matrix6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rot);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.rot);
        x.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(skew(&self.pos) * self.rot));
        x
    }
}

/// The rotation matrix for `angle` \[rad\] about the unit `axis` (Rodrigues' formula).
#[inline]
#[must_use]
pub fn rotation_about(axis: &Unit<Vector3<f64>>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let (x, y, z) = (axis.x, axis.y, axis.z);
    let t = 1.0 - c;
    // R = c 1 + s [a]× + (1 − c) a aᵀ, entry by entry.
    Matrix3::new(
        c + t * x * x,
        t * x * y - s * z,
        t * x * z + s * y,
        t * x * y + s * z,
        c + t * y * y,
        t * y * z - s * x,
        t * x * z - s * y,
        t * y * z + s * x,
        c + t * z * z,
    )
}

/// The rotation vector (axis × angle, \[rad\]) of a rotation matrix; the inverse of
/// [`rotation_about`] for angles up to π. The angle is atan2(|vee(R − Rᵀ)|/2, (tr R − 1)/2),
/// accurate to the last bits also for tiny angles (an `acos` of the trace would lose half the
/// digits there); beyond a quarter turn the axis comes from the symmetric part of R.
#[must_use]
pub fn rotation_log(r: &Matrix3<f64>) -> Vector3<f64> {
    let vee = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    ) * 0.5;
    let s = vee.norm();
    let c = 0.5 * (r.trace() - 1.0);
    let angle = s.atan2(c);
    if c >= 0.0 {
        if s < 1e-300 {
            return Vector3::zeros();
        }
        return vee * (angle / s);
    }
    // Beyond a quarter turn vee(R − Rᵀ) shrinks towards a half turn; take the axis from the
    // symmetric part instead, (R + Rᵀ)/2 − c·1 = (1 − c) a aᵀ, and its sign from vee.
    let b = (r + r.transpose()) * 0.5 - Matrix3::identity() * c;
    let k = (0..3)
        .max_by(|&i, &j| b[(i, i)].total_cmp(&b[(j, j)]))
        .unwrap_or(0);
    let mut a = b.column(k).normalize();
    if a.dot(&vee) < 0.0 {
        a = -a;
    }
    a * angle
}
