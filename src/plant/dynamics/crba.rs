//! The composite rigid body algorithm (Featherstone 2008, Table 6.2) in the world frame, and
//! forward dynamics by a Cholesky solve of its matrix.

use nalgebra::DVector;

use super::check_fext;
use super::rnea::rnea_unchecked;
use crate::plant::kinematics::position_pass;
use crate::plant::skeleton::{Data, Skeleton, SkeletonError};
use crate::plant::spatial::{ArticulatedInertia, Force};

/// The joint-space mass matrix M(q) of Eq. (1) [kg m², kg m, kg]: `q => data.m` (nv × nv,
/// symmetric, both triangles filled). Also leaves the position kinematics in `data`.
///
/// - `q`: generalised coordinates (dim `skel.nv()`).
///
/// In the world frame the composite inertia of each subtree needs no transform: entry (i, j),
/// j an ancestor of i, is `S_jᵀ I^c_i S_i`.
///
/// # Errors
/// [`SkeletonError::Dimension`] when `q` has the wrong length.
pub fn crba<'a>(
    skel: &Skeleton,
    data: &'a mut Data,
    q: &[f64],
) -> Result<&'a nalgebra::DMatrix<f64>, SkeletonError> {
    skel.check_nv("q", q.len())?;
    crba_unchecked(skel, data, q);
    Ok(&data.m)
}

fn crba_unchecked(skel: &Skeleton, data: &mut Data, q: &[f64]) {
    position_pass(skel, data, q);
    let n = skel.nv();
    // Entries of DoFs on different branches stay zero.
    data.m.fill(0.0);
    for i in 0..n {
        data.ia[i] = if data.o_inertia[i].is_massless() {
            ArticulatedInertia::default()
        } else {
            ArticulatedInertia::from_inertia(&data.o_inertia[i])
        };
    }
    for i in (0..n).rev() {
        let f = data.ia[i].mul_motion(&data.s[i]);
        for &j in skel.support(i) {
            let mij = data.s[j].dot(&f);
            data.m[(i, j)] = mij;
            data.m[(j, i)] = mij;
        }
        if let Some(p) = skel.joint(i).parent {
            let child = data.ia[i].0;
            data.ia[p].0 += child;
        }
    }
}

/// Forward dynamics by the mass matrix: solves `M(q) q̈ = τ − c(q, q̇) + Σ Jᵀ f_ext` with an
/// in-place Cholesky factorisation of the CRBA matrix. Result in `data.ddq` (returned); M in
/// `data.m`, its factor in `data.chol`, the bias `c − Σ Jᵀ f_ext` in `data.bias`.
///
/// - `q`, `qd`, `tau`: coordinates, velocities and generalised forces (each dim `skel.nv()`);
/// - `fext`: optional external spatial forces (world frame), one per joint.
///
/// The independent twin of [`super::aba`], O(n³) instead of O(n).
///
/// # Errors
/// Dimension errors, or [`SkeletonError::NotPositiveDefinite`] for a degenerate tree or a
/// non-finite state.
pub fn forward_dynamics_crba<'a>(
    skel: &Skeleton,
    data: &'a mut Data,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    fext: Option<&[Force]>,
) -> Result<&'a DVector<f64>, SkeletonError> {
    skel.check_nv("q", q.len())?;
    skel.check_nv("qd", qd.len())?;
    skel.check_nv("tau", tau.len())?;
    check_fext(skel, fext)?;
    rnea_unchecked(skel, data, q, qd, None, fext);
    data.bias.copy_from(&data.tau);
    crba_unchecked(skel, data, q);
    let n = skel.nv();
    // Cholesky M = L Lᵀ into the lower triangle of `chol`.
    data.chol.copy_from(&data.m);
    let l = &mut data.chol;
    for j in 0..n {
        let mut d = l[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if !(d > 0.0 && d.is_finite()) {
            return Err(SkeletonError::NotPositiveDefinite {
                dof: skel.joint(j).name.clone(),
            });
        }
        let d = d.sqrt();
        l[(j, j)] = d;
        for i in (j + 1)..n {
            let mut s = l[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / d;
        }
    }
    // Forward substitution L y = τ − c, then back substitution Lᵀ q̈ = y.
    let x = &mut data.ddq;
    for i in 0..n {
        let mut s = tau[i] - data.bias[i];
        for k in 0..i {
            s -= l[(i, k)] * x[k];
        }
        x[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in (i + 1)..n {
            s -= l[(k, i)] * x[k];
        }
        x[i] = s / l[(i, i)];
    }
    Ok(&data.ddq)
}
