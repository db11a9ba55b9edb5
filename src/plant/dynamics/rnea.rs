//! The recursive Newton–Euler algorithm (Featherstone 2008, Table 5.1), in the world frame.

use nalgebra::DVector;

use super::check_fext;
use crate::plant::kinematics::position_pass;
use crate::plant::skeleton::{Data, Skeleton, SkeletonError};
use crate::plant::spatial::{Force, Motion};

/// Inverse dynamics: the generalised forces τ that produce q̈ at (q, q̇) under gravity and the
/// external forces, `τ = M(q) q̈ + c(q, q̇) − Σ Jᵀ f_ext`. Result in `data.tau` (returned).
///
/// - `q`, `qd`, `qdd`: coordinates, velocities and accelerations (each dim `skel.nv()`);
/// - `fext`: optional external spatial forces (world frame), one per joint (dim `skel.nv()`).
///
/// Also leaves the position and velocity kinematics in `data`.
///
/// # Errors
/// [`SkeletonError::Dimension`] when a slice has the wrong length.
pub fn rnea<'a>(
    skel: &Skeleton,
    data: &'a mut Data,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    fext: Option<&[Force]>,
) -> Result<&'a DVector<f64>, SkeletonError> {
    skel.check_nv("q", q.len())?;
    skel.check_nv("qd", qd.len())?;
    skel.check_nv("qdd", qdd.len())?;
    check_fext(skel, fext)?;
    rnea_unchecked(skel, data, q, qd, Some(qdd), fext);
    Ok(&data.tau)
}

/// The bias forces c(q, q̇) of Eq. (1) minus the external forces' generalised forces: RNEA
/// with q̈ = 0. Result in `data.tau` (returned).
///
/// # Errors
/// [`SkeletonError::Dimension`] when a slice has the wrong length.
pub fn bias_forces<'a>(
    skel: &Skeleton,
    data: &'a mut Data,
    q: &[f64],
    qd: &[f64],
    fext: Option<&[Force]>,
) -> Result<&'a DVector<f64>, SkeletonError> {
    skel.check_nv("q", q.len())?;
    skel.check_nv("qd", qd.len())?;
    check_fext(skel, fext)?;
    rnea_unchecked(skel, data, q, qd, None, fext);
    Ok(&data.tau)
}

pub(crate) fn rnea_unchecked(
    skel: &Skeleton,
    data: &mut Data,
    q: &[f64],
    qd: &[f64],
    qdd: Option<&[f64]>,
    fext: Option<&[Force]>,
) {
    position_pass(skel, data, q);
    let a0 = Motion::new(nalgebra::Vector3::zeros(), -skel.gravity());
    for (i, j) in skel.joints().iter().enumerate() {
        let s = data.s[i];
        let vj = s * qd[i];
        let (vp, ap) = match j.parent {
            Some(p) => (data.v[p], data.a[p]),
            None => (Motion::ZERO, a0),
        };
        let v = vp + vj;
        let mut a = ap + v.cross_motion(&vj);
        if let Some(qdd) = qdd {
            a += s * qdd[i];
        }
        data.v[i] = v;
        data.a[i] = a;
        let inertia = &data.o_inertia[i];
        let mut f = if inertia.is_massless() {
            Force::ZERO
        } else {
            inertia.mul_motion(&a) + v.cross_force(&inertia.mul_motion(&v))
        };
        if let Some(fe) = fext {
            f -= fe[i];
        }
        data.f[i] = f;
    }
    for i in (0..skel.nv()).rev() {
        let f = data.f[i];
        data.tau[i] = data.s[i].dot(&f);
        if let Some(p) = skel.joint(i).parent {
            data.f[p] += f;
        }
    }
}
