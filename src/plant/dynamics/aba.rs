//! The articulated body algorithm (Featherstone 2008, Table 7.1), in the world frame (as
//! Pinocchio's `aba`): articulated inertias are accumulated without frame transforms.

use nalgebra::{DVector, Vector6};

use super::check_fext;
use crate::plant::kinematics::{position_pass, velocity_pass};
use crate::plant::skeleton::{Data, Skeleton, SkeletonError};
use crate::plant::spatial::{ArticulatedInertia, Force, Motion};

/// Forward dynamics of Eq. (1): `q̈ = M(q)⁻¹ (τ − c(q, q̇) + Σ Jᵀ f_ext)` in O(n). Result in
/// `data.ddq` (returned).
///
/// - `q`, `qd`: coordinates and velocities (each dim `skel.nv()`);
/// - `tau`: generalised forces T (dim `skel.nv()`), [N m] or \[N\];
/// - `fext`: optional external spatial forces (world frame), one per joint.
///
/// Also leaves the position and velocity kinematics and the accelerations in `data`.
///
/// # Errors
/// [`SkeletonError::Dimension`] when a slice has the wrong length.
pub fn aba<'a>(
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
    position_pass(skel, data, q);
    velocity_pass(skel, data, qd);
    Ok(passes(skel, data, qd, tau, fext))
}

/// [`aba`] from the kinematics already in `data`: `(data.{o_m_i, s, o_inertia, v}, q̇, τ) =>
/// data.ddq` (returned). `data` must hold the position and velocity kinematics of the
/// [`forward_kinematics_velocity`](crate::plant::kinematics::forward_kinematics_velocity) at
/// the same (q, q̇) — as a right-hand side that needed them for its paths and contacts has
/// already computed — so only the three ABA passes run. Bit for bit the same result as
/// [`aba`].
///
/// # Errors
/// [`SkeletonError::Dimension`] when a slice has the wrong length.
pub fn aba_at<'a>(
    skel: &Skeleton,
    data: &'a mut Data,
    qd: &[f64],
    tau: &[f64],
    fext: Option<&[Force]>,
) -> Result<&'a DVector<f64>, SkeletonError> {
    skel.check_nv("qd", qd.len())?;
    skel.check_nv("tau", tau.len())?;
    check_fext(skel, fext)?;
    Ok(passes(skel, data, qd, tau, fext))
}

/// The three ABA passes after the kinematics; the slices have been checked. Every per-joint
/// array is cut to n = nv first, so that the loops over 0..n index without bounds checks.
fn passes<'a>(
    skel: &Skeleton,
    data: &'a mut Data,
    qd: &[f64],
    tau: &[f64],
    fext: Option<&[Force]>,
) -> &'a DVector<f64> {
    let n = skel.nv();
    let joints = &skel.joints()[..n];
    let (qd, tau) = (&qd[..n], &tau[..n]);
    let Data {
        s,
        v,
        a: acc,
        c,
        f,
        o_inertia,
        ia,
        u_aba,
        d_aba,
        inv_d_aba,
        uu_aba,
        ddq,
        ..
    } = data;
    let (s, v, o_inertia) = (&s[..n], &v[..n], &o_inertia[..n]);
    let (acc, c, f, ia) = (&mut acc[..n], &mut c[..n], &mut f[..n], &mut ia[..n]);
    let (u_aba, d_aba) = (&mut u_aba[..n], &mut d_aba[..n]);
    let (inv_d_aba, uu_aba) = (&mut inv_d_aba[..n], &mut uu_aba[..n]);
    let fext = fext.map(|fe| &fe[..n]);
    // Pass 1: velocity-product accelerations, rigid inertias and bias forces.
    for i in 0..n {
        let vj = s[i] * qd[i];
        let vi = v[i];
        c[i] = vi.cross_motion(&vj);
        let inertia = &o_inertia[i];
        if inertia.is_massless() {
            ia[i] = ArticulatedInertia::default();
            f[i] = Force::ZERO;
        } else {
            ia[i] = ArticulatedInertia::from_inertia(inertia);
            f[i] = vi.cross_force(&inertia.mul_motion(&vi));
        }
        if let Some(fe) = fext {
            f[i] -= fe[i];
        }
    }
    // Pass 2: articulated inertias and bias forces, leaves to root.
    for i in (0..n).rev() {
        let si = s[i].to_vector();
        let u = ia[i].0 * si;
        let d = si.dot(&u);
        // One reciprocal of D per joint, for u/D here and q̈ in pass 3.
        let inv_d = 1.0 / d;
        let uu = tau[i] - s[i].dot(&f[i]);
        u_aba[i] = u;
        d_aba[i] = d;
        inv_d_aba[i] = inv_d;
        uu_aba[i] = uu;
        if let Some(p) = joints[i].parent {
            // Iᴬ_i − u uᵀ/d, its product with c_i and its sum into the parent in one sweep over
            // the columns, without a temporary matrix: the same products and sums, in the same
            // order, as `sub_rank_one`, `mul_motion` and `+=` on a copy.
            let ui = u * inv_d;
            let ci = c[i].to_vector();
            let (head, tail) = ia.split_at_mut(i);
            let (ia_i, ia_p) = (&tail[0].0, &mut head[p].0);
            let mut y = Vector6::zeros();
            for col in 0..6 {
                let (uc, cc) = (u[col], ci[col]);
                for r in 0..6 {
                    let x = ia_i[(r, col)] - ui[r] * uc;
                    ia_p[(r, col)] += x;
                    y[r] = if col == 0 { x * cc } else { y[r] + x * cc };
                }
            }
            let pa = f[i] + Force::from_vector(&y) + Force::from_vector(&(ui * uu));
            f[p] += pa;
        }
    }
    // Pass 3: accelerations, root to leaves.
    let a0 = Motion::new(nalgebra::Vector3::zeros(), -skel.gravity());
    let ddq_s = &mut ddq.as_mut_slice()[..n];
    for (i, j) in joints.iter().enumerate() {
        let ap = match j.parent {
            Some(p) => acc[p],
            None => a0,
        };
        let ai = ap + c[i];
        let qdd = (uu_aba[i] - u_aba[i].dot(&ai.to_vector())) * inv_d_aba[i];
        ddq_s[i] = qdd;
        acc[i] = ai + s[i] * qdd;
    }
    ddq
}
