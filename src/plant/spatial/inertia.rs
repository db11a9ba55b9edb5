//! [`Inertia`], a rigid body's spatial inertia, and [`ArticulatedInertia`], a symmetric
//! 6 × 6 operator from motions to forces.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use super::{Force, Motion, Pose, skew};

/// The spatial inertia of a rigid body: `mass` \[kg\], centre of mass `com` \[m\] and rotational
/// inertia `inertia_com` [kg m²] about the centre of mass, all in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia {
    /// Mass \[kg\].
    pub mass: f64,
    /// Centre of mass in the frame \[m\].
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, frame axes [kg m²].
    pub inertia_com: Matrix3<f64>,
}

impl Default for Inertia {
    fn default() -> Self {
        Self::ZERO
    }
}

impl Inertia {
    /// The inertia of nothing (a massless frame).
    pub const ZERO: Self = Self {
        mass: 0.0,
        com: Vector3::new(0.0, 0.0, 0.0),
        inertia_com: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// A spatial inertia from mass \[kg\], centre of mass \[m\] and inertia about it [kg m²].
    #[must_use]
    pub fn new(mass: f64, com: Vector3<f64>, inertia_com: Matrix3<f64>) -> Self {
        Self {
            mass,
            com,
            inertia_com,
        }
    }

    /// Whether this is the inertia of a massless frame.
    #[inline]
    #[must_use]
    pub fn is_massless(&self) -> bool {
        self.mass == 0.0
    }

    /// The momentum `I v` [N s, N m s] of the body moving at `v`.
    #[inline]
    #[must_use]
    pub fn mul_motion(&self, v: &Motion) -> Force {
        let lin = (v.v - self.com.cross(&v.w)) * self.mass;
        Force {
            n: self.inertia_com * v.w + self.com.cross(&lin),
            f: lin,
        }
    }

    /// The kinetic energy ½ vᵀ I v \[J\] of the body moving at `v`.
    #[inline]
    #[must_use]
    pub fn kinetic_energy(&self, v: &Motion) -> f64 {
        0.5 * v.dot(&self.mul_motion(v))
    }

    /// This inertia (given in B) expressed in A, for `pose` = ᴬT_B.
    #[inline]
    #[must_use]
    pub fn transformed(&self, pose: &Pose) -> Inertia {
        Inertia {
            mass: self.mass,
            com: pose.act_point(&self.com),
            inertia_com: pose.rot * self.inertia_com * pose.rot.transpose(),
        }
    }

    /// The inertia of the union of two bodies given in the same frame.
    #[must_use]
    pub fn combined(&self, other: &Inertia) -> Inertia {
        let m = self.mass + other.mass;
        if m == 0.0 {
            return Inertia::ZERO;
        }
        let com = (self.com * self.mass + other.com * other.mass) / m;
        let d1 = self.com - com;
        let d2 = other.com - com;
        // Parallel-axis theorem: I_about_c = I_com + m (|d|² 1 − d dᵀ) = I_com − m [d]×².
        let k1 = skew(&d1);
        let k2 = skew(&d2);
        let inertia_com =
            self.inertia_com + other.inertia_com - k1 * k1 * self.mass - k2 * k2 * other.mass;
        Inertia {
            mass: m,
            com,
            inertia_com,
        }
    }

    /// The rotational inertia about the frame origin [kg m²].
    #[inline]
    #[must_use]
    pub fn inertia_origin(&self) -> Matrix3<f64> {
        let k = skew(&self.com);
        self.inertia_com - k * k * self.mass
    }

    /// The 6 × 6 matrix of this inertia, `[[I_o, m[c]×], [m[c]×ᵀ, m 1]]`.
    #[inline]
    #[must_use]
    pub fn to_matrix(&self) -> Matrix6<f64> {
        let k = skew(&self.com) * self.mass;
        let mut x = Matrix6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&self.inertia_origin());
        x.fixed_view_mut::<3, 3>(0, 3).copy_from(&k);
        x.fixed_view_mut::<3, 3>(3, 0).copy_from(&k.transpose());
        x.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(Matrix3::identity() * self.mass));
        x
    }
}

/// A symmetric 6 × 6 operator from motions to forces: an articulated-body inertia (ABA) or a
/// rigid-body inertia in matrix form. Stored as a full [`Matrix6`] in `[ang; lin]` order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArticulatedInertia(pub Matrix6<f64>);

impl Default for ArticulatedInertia {
    fn default() -> Self {
        Self(Matrix6::zeros())
    }
}

impl ArticulatedInertia {
    /// The operator of a rigid body.
    #[inline]
    #[must_use]
    pub fn from_inertia(i: &Inertia) -> Self {
        Self(i.to_matrix())
    }

    /// `self · m`.
    #[inline]
    #[must_use]
    pub fn mul_motion(&self, m: &Motion) -> Force {
        Force::from_vector(&(self.0 * m.to_vector()))
    }

    /// `self −= u uᵀ / d`, the projection step of the ABA backward pass.
    #[inline]
    pub fn sub_rank_one(&mut self, u: &Vector6<f64>, d: f64) {
        let inv = 1.0 / d;
        self.0 -= (u * inv) * u.transpose();
    }
}
