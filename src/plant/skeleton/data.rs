//! [`Data`], the preallocated workspace of the kinematics and dynamics algorithms.

use nalgebra::{DMatrix, DVector, Vector3, Vector6};

use super::Skeleton;
use crate::plant::spatial::{ArticulatedInertia, Force, Inertia, Motion, Pose};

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
