//! Spatial (6-D) algebra after Featherstone, *Rigid Body Dynamics Algorithms* (2008), on
//! nalgebra fixed-size types.
//!
//! This module owns the value types every rigid-body algorithm works with; it holds no model
//! data and allocates nothing. This file holds the motion and force vectors, `pose.rs` the
//! transforms and rotations, `inertia.rs` the inertias.
//!
//! - [`Motion`]: a spatial motion vector (angular part ω [rad/s], linear part v [m/s]), e.g. a
//!   body's spatial velocity or acceleration, or a joint's motion subspace.
//! - [`Force`]: a spatial force vector (moment n [N m], force f \[N\]).
//! - [`Pose`]: a rigid transform (rotation R, translation p), acting on points, motions and
//!   forces as the Plücker transform of Featherstone's Eq. (2.24).
//! - [`Inertia`]: a rigid body's spatial inertia (mass, centre of mass, rotational inertia about
//!   the centre of mass).
//! - [`ArticulatedInertia`]: a symmetric 6 × 6 operator from motions to forces.
//!
//! Six-vectors are ordered angular first: `[ω; v]` and `[n; f]`. The linear part of a motion
//! is the velocity of the body-fixed point that coincides with the origin of the frame the
//! vector is expressed in; the moment of a force is taken about that origin.

use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

use nalgebra::{Matrix3, Vector3, Vector6};

mod inertia;
mod pose;
#[cfg(test)]
mod tests;

pub use inertia::{ArticulatedInertia, Inertia};
pub use pose::{Pose, rotation_about, rotation_log};

/// The skew-symmetric matrix `[a]×` with `[a]× b = a × b`.
#[inline]
#[must_use]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// A spatial motion vector: angular velocity `w` [rad/s] and linear velocity `v` [m/s] of the
/// point at the frame origin (or the accelerations, [rad/s²] and [m/s²]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motion {
    /// Angular part.
    pub w: Vector3<f64>,
    /// Linear part, at the frame origin.
    pub v: Vector3<f64>,
}

/// A spatial force vector: moment `n` [N m] about the frame origin and force `f` \[N\].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Force {
    /// Moment about the frame origin.
    pub n: Vector3<f64>,
    /// Force.
    pub f: Vector3<f64>,
}

impl Motion {
    /// The zero motion.
    pub const ZERO: Self = Self {
        w: Vector3::new(0.0, 0.0, 0.0),
        v: Vector3::new(0.0, 0.0, 0.0),
    };

    /// A motion from its angular and linear parts.
    #[inline]
    #[must_use]
    pub fn new(w: Vector3<f64>, v: Vector3<f64>) -> Self {
        Self { w, v }
    }

    /// The motion as a 6-vector `[ω; v]`.
    #[inline]
    #[must_use]
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(self.w.x, self.w.y, self.w.z, self.v.x, self.v.y, self.v.z)
    }

    /// A motion from a 6-vector `[ω; v]`.
    #[inline]
    #[must_use]
    pub fn from_vector(x: &Vector6<f64>) -> Self {
        Self {
            w: Vector3::new(x[0], x[1], x[2]),
            v: Vector3::new(x[3], x[4], x[5]),
        }
    }

    /// The motion cross product `self × m` (Featherstone's `crm`): the rate of change of `m`
    /// when it is carried along with a frame moving at `self`.
    #[inline]
    #[must_use]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            w: self.w.cross(&m.w),
            v: self.w.cross(&m.v) + self.v.cross(&m.w),
        }
    }

    /// The force cross product `self ×* f` (Featherstone's `crf`).
    #[inline]
    #[must_use]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            n: self.w.cross(&f.n) + self.v.cross(&f.f),
            f: self.w.cross(&f.f),
        }
    }

    /// The scalar product with a force: the power `ω·n + v·f` \[W\].
    #[inline]
    #[must_use]
    pub fn dot(&self, f: &Force) -> f64 {
        self.w.dot(&f.n) + self.v.dot(&f.f)
    }

    /// The velocity [m/s] of the body-fixed point at `p` (in the same frame as this motion).
    #[inline]
    #[must_use]
    pub fn point_velocity(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.v + self.w.cross(p)
    }
}

impl Force {
    /// The zero force.
    pub const ZERO: Self = Self {
        n: Vector3::new(0.0, 0.0, 0.0),
        f: Vector3::new(0.0, 0.0, 0.0),
    };

    /// A force from its moment and linear parts.
    #[inline]
    #[must_use]
    pub fn new(n: Vector3<f64>, f: Vector3<f64>) -> Self {
        Self { n, f }
    }

    /// The spatial force of a pure force `f` \[N\] whose line of action passes through the point
    /// `p` \[m\] (both in the frame the result is expressed in).
    #[inline]
    #[must_use]
    pub fn at_point(p: &Vector3<f64>, f: &Vector3<f64>) -> Self {
        Self {
            n: p.cross(f),
            f: *f,
        }
    }

    /// The force as a 6-vector `[n; f]`.
    #[inline]
    #[must_use]
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(self.n.x, self.n.y, self.n.z, self.f.x, self.f.y, self.f.z)
    }

    /// A force from a 6-vector `[n; f]`.
    #[inline]
    #[must_use]
    pub fn from_vector(x: &Vector6<f64>) -> Self {
        Self {
            n: Vector3::new(x[0], x[1], x[2]),
            f: Vector3::new(x[3], x[4], x[5]),
        }
    }
}

macro_rules! impl_linear_ops {
    ($t:ty, $a:ident, $b:ident) => {
        impl Add for $t {
            type Output = $t;
            #[inline]
            fn add(self, o: $t) -> $t {
                Self {
                    $a: self.$a + o.$a,
                    $b: self.$b + o.$b,
                }
            }
        }
        impl Sub for $t {
            type Output = $t;
            #[inline]
            fn sub(self, o: $t) -> $t {
                Self {
                    $a: self.$a - o.$a,
                    $b: self.$b - o.$b,
                }
            }
        }
        impl Neg for $t {
            type Output = $t;
            #[inline]
            fn neg(self) -> $t {
                Self {
                    $a: -self.$a,
                    $b: -self.$b,
                }
            }
        }
        impl Mul<f64> for $t {
            type Output = $t;
            #[inline]
            fn mul(self, s: f64) -> $t {
                Self {
                    $a: self.$a * s,
                    $b: self.$b * s,
                }
            }
        }
        impl AddAssign for $t {
            #[inline]
            fn add_assign(&mut self, o: $t) {
                self.$a += o.$a;
                self.$b += o.$b;
            }
        }
        impl SubAssign for $t {
            #[inline]
            fn sub_assign(&mut self, o: $t) {
                self.$a -= o.$a;
                self.$b -= o.$b;
            }
        }
    };
}
impl_linear_ops!(Motion, w, v);
impl_linear_ops!(Force, n, f);
