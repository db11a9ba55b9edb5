//! Forward kinematics, point and body Jacobians, and the whole-body centre of mass.
//!
//! Contract as data flow: `(q [, q̇]) => data.{li_m_i, o_m_i, s, o_inertia [, v]}`, then
//! queries that read those fields: body poses, point positions and velocities, Jacobians, the
//! centre of mass. Every spatial quantity is in the world frame at the world origin (as in
//! Pinocchio's world-frame algorithms), so a Jacobian column is simply the world-frame motion
//! subspace of the DoF. Nothing here allocates.
//!
//! Functions named `*_at` read the kinematics left in [`Data`] by the last
//! [`forward_kinematics`] (or by any algorithm that runs it: RNEA, CRBA, ABA); their
//! documentation says so.

use nalgebra::{Dyn, Matrix3, Matrix3xX, Matrix6xX, OMatrix, U6, Vector3};

use super::skeleton::{Data, Skeleton, SkeletonError};
use super::spatial::{Force, Inertia, Motion, Pose};

/// Forward kinematics of positions: `q => data.{li_m_i, o_m_i, s, o_inertia}`.
///
/// - `q`: generalised coordinates (dim `skel.nv()`), \[rad\] for revolute and \[m\] for prismatic
///   DoFs.
///
/// # Errors
/// [`SkeletonError::Dimension`] when `q` has the wrong length.
pub fn forward_kinematics(
    skel: &Skeleton,
    data: &mut Data,
    q: &[f64],
) -> Result<(), SkeletonError> {
    skel.check_nv("q", q.len())?;
    position_pass(skel, data, q);
    Ok(())
}

/// Forward kinematics of positions and velocities: `(q, q̇) => data.{…, v}`.
///
/// - `q`: generalised coordinates (dim `skel.nv()`);
/// - `qd`: generalised velocities q̇ (dim `skel.nv()`), [rad/s] or [m/s].
///
/// # Errors
/// [`SkeletonError::Dimension`] when a vector has the wrong length.
pub fn forward_kinematics_velocity(
    skel: &Skeleton,
    data: &mut Data,
    q: &[f64],
    qd: &[f64],
) -> Result<(), SkeletonError> {
    skel.check_nv("q", q.len())?;
    skel.check_nv("qd", qd.len())?;
    position_pass(skel, data, q);
    velocity_pass(skel, data, qd);
    Ok(())
}

/// The velocity pass after [`position_pass`]: `(data.s, q̇) => data.v`; `qd` has been checked.
#[inline]
pub(crate) fn velocity_pass(skel: &Skeleton, data: &mut Data, qd: &[f64]) {
    let joints = skel.joints();
    let n = joints.len();
    let (s, v, qd) = (&data.s[..n], &mut data.v[..n], &qd[..n]);
    for (i, j) in joints.iter().enumerate() {
        let vj = s[i] * qd[i];
        v[i] = match j.parent {
            Some(p) => v[p] + vj,
            None => vj,
        };
    }
}

/// The position pass shared by all algorithms; `q` has been checked.
#[inline]
pub(crate) fn position_pass(skel: &Skeleton, data: &mut Data, q: &[f64]) {
    let joints = skel.joints();
    let n = joints.len();
    let (li_m_i, o_m_i) = (&mut data.li_m_i[..n], &mut data.o_m_i[..n]);
    let (s, o_inertia, q) = (&mut data.s[..n], &mut data.o_inertia[..n], &q[..n]);
    for (i, j) in joints.iter().enumerate() {
        let (li, oi) = j.world_pose(j.parent.map(|p| &o_m_i[p]), q[i]);
        li_m_i[i] = li;
        o_m_i[i] = oi;
        s[i] = j.subspace_world(&oi);
        o_inertia[i] = if j.inertia.is_massless() {
            Inertia::ZERO
        } else {
            j.inertia.transformed(&oi)
        };
    }
}

/// The world pose of body `body`'s frame, from the last [`forward_kinematics`].
#[inline]
#[must_use]
pub fn body_pose_at(skel: &Skeleton, data: &Data, body: usize) -> Pose {
    let b = skel.body(body);
    let o = &data.o_m_i[b.joint];
    if b.placement_is_translation {
        // o ∘ (1, t): the rotation unchanged (its product with 1 is exact).
        Pose::new(o.rot, o.pos + o.rot * b.placement.pos)
    } else {
        o.compose(&b.placement)
    }
}

/// The world position \[m\] of the point `p` \[m\] given in body `body`'s frame, from the last
/// [`forward_kinematics`].
#[inline]
#[must_use]
pub fn point_position_at(
    skel: &Skeleton,
    data: &Data,
    body: usize,
    p: &Vector3<f64>,
) -> Vector3<f64> {
    body_pose_at(skel, data, body).act_point(p)
}

/// The world velocity [m/s] of the body-fixed point `p` (body frame, \[m\]), from the last
/// [`forward_kinematics_velocity`].
#[inline]
#[must_use]
pub fn point_velocity_at(
    skel: &Skeleton,
    data: &Data,
    body: usize,
    p: &Vector3<f64>,
) -> Vector3<f64> {
    let x = point_position_at(skel, data, body, p);
    data.v[skel.body(body).joint].point_velocity(&x)
}

/// The spatial velocity of a body, from the last [`forward_kinematics_velocity`], expressed as
/// selected by `frame`.
#[inline]
#[must_use]
pub fn body_velocity_at(skel: &Skeleton, data: &Data, body: usize, frame: JacobianFrame) -> Motion {
    let v = data.v[skel.body(body).joint];
    express(&v, &body_pose_at(skel, data, body), frame)
}

/// How the columns of a body Jacobian (and a body velocity) are expressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JacobianFrame {
    /// World axes, linear part at the world origin (Featherstone's spatial velocity).
    World,
    /// World axes, linear part = velocity of the body frame's origin ("mixed").
    LocalWorldAligned,
    /// The body's own axes, linear part = velocity of its origin (body velocity).
    Local,
}

#[inline]
fn express(m: &Motion, body: &Pose, frame: JacobianFrame) -> Motion {
    match frame {
        JacobianFrame::World => *m,
        JacobianFrame::LocalWorldAligned => Motion::new(m.w, m.point_velocity(&body.pos)),
        JacobianFrame::Local => body.inv_act_motion(m),
    }
}

/// The 3 × nv Jacobian of the world position of a body-fixed point: `J q̇` is the point's
/// velocity [m/s]. From the last [`forward_kinematics`].
///
/// - `body`, `p`: the body and the point in its frame \[m\];
/// - `out`: 3 × `skel.nv()`, overwritten (columns of DoFs that do not move the body are zero).
///
/// # Errors
/// [`SkeletonError::Dimension`] when `out` has the wrong number of columns.
pub fn point_jacobian_at(
    skel: &Skeleton,
    data: &Data,
    body: usize,
    p: &Vector3<f64>,
    out: &mut Matrix3xX<f64>,
) -> Result<(), SkeletonError> {
    skel.check_nv("point Jacobian columns", out.ncols())?;
    let x = point_position_at(skel, data, body, p);
    out.fill(0.0);
    for &j in skel.support(skel.body(body).joint) {
        out.set_column(j, &data.s[j].point_velocity(&x));
    }
    Ok(())
}

/// The 6 × nv Jacobian of a body's spatial velocity, rows `[ω; v]`, expressed as selected by
/// `frame`. From the last [`forward_kinematics`].
///
/// # Errors
/// [`SkeletonError::Dimension`] when `out` has the wrong number of columns.
pub fn body_jacobian_at(
    skel: &Skeleton,
    data: &Data,
    body: usize,
    frame: JacobianFrame,
    out: &mut Matrix6xX<f64>,
) -> Result<(), SkeletonError> {
    skel.check_nv("body Jacobian columns", out.ncols())?;
    let pose = body_pose_at(skel, data, body);
    out.fill(0.0);
    for &j in skel.support(skel.body(body).joint) {
        out.set_column(j, &express(&data.s[j], &pose, frame).to_vector());
    }
    Ok(())
}

/// Adds the generalised force `Jᵀ f` [N m, N] of a force `f` \[N\] (world frame) applied at the
/// body-fixed point `p` (body frame, \[m\]) to `tau` (dim `skel.nv()`). Computed without forming
/// J: each supporting DoF receives `Sᵀ [x × f; f]`. From the last [`forward_kinematics`].
///
/// # Errors
/// [`SkeletonError::Dimension`] when `tau` has the wrong length.
pub fn add_point_force_at(
    skel: &Skeleton,
    data: &Data,
    body: usize,
    p: &Vector3<f64>,
    f: &Vector3<f64>,
    tau: &mut [f64],
) -> Result<(), SkeletonError> {
    skel.check_nv("tau", tau.len())?;
    let x = point_position_at(skel, data, body, p);
    let w = Force::at_point(&x, f);
    for &j in skel.support(skel.body(body).joint) {
        tau[j] += data.s[j].dot(&w);
    }
    Ok(())
}

/// The whole-body centre of mass: `q => data.com` \[m\] (runs the position pass).
///
/// # Errors
/// [`SkeletonError::Dimension`] when `q` has the wrong length.
pub fn center_of_mass(
    skel: &Skeleton,
    data: &mut Data,
    q: &[f64],
) -> Result<Vector3<f64>, SkeletonError> {
    forward_kinematics(skel, data, q)?;
    data.com = com_from(data);
    Ok(data.com)
}

/// The whole-body centre of mass and its velocity: `(q, q̇) => data.{com, vcom}` [m, m/s].
///
/// # Errors
/// [`SkeletonError::Dimension`] when a vector has the wrong length.
pub fn center_of_mass_velocity(
    skel: &Skeleton,
    data: &mut Data,
    q: &[f64],
    qd: &[f64],
) -> Result<(Vector3<f64>, Vector3<f64>), SkeletonError> {
    forward_kinematics_velocity(skel, data, q, qd)?;
    data.com = com_from(data);
    let mut m = 0.0;
    let mut mv = Vector3::zeros();
    for (i, inertia) in data.o_inertia.iter().enumerate() {
        m += inertia.mass;
        mv += data.v[i].point_velocity(&inertia.com) * inertia.mass;
    }
    data.vcom = if m > 0.0 { mv / m } else { Vector3::zeros() };
    Ok((data.com, data.vcom))
}

/// The whole-body centre of mass from the world inertias of the last kinematics pass:
/// `data.o_inertia => c` \[m\] (zero for a massless body). The one COM sum every caller uses.
#[must_use]
pub fn com_from(data: &Data) -> Vector3<f64> {
    let mut m = 0.0;
    let mut mc = Vector3::zeros();
    for inertia in &data.o_inertia {
        m += inertia.mass;
        mc += inertia.com * inertia.mass;
    }
    if m > 0.0 { mc / m } else { Vector3::zeros() }
}

/// The 3 × nv Jacobian of the whole-body centre of mass, `J_com q̇ = ċ_com` [m/s per unit of
/// q̇]: `q => out` (runs the position pass; also sets `data.com`). Column j is
/// `(m_j S_j,lin + S_j,ang × Σ_j m c) / M` over the subtree of j.
///
/// # Errors
/// [`SkeletonError::Dimension`] when `q` or `out` has the wrong size.
pub fn com_jacobian(
    skel: &Skeleton,
    data: &mut Data,
    q: &[f64],
    out: &mut Matrix3xX<f64>,
) -> Result<(), SkeletonError> {
    skel.check_nv("COM Jacobian columns", out.ncols())?;
    forward_kinematics(skel, data, q)?;
    let n = skel.nv();
    for i in 0..n {
        let inertia = &data.o_inertia[i];
        data.subtree_mass[i] = inertia.mass;
        data.subtree_mc[i] = inertia.com * inertia.mass;
    }
    for i in (0..n).rev() {
        if let Some(p) = skel.joint(i).parent {
            let (m, mc) = (data.subtree_mass[i], data.subtree_mc[i]);
            data.subtree_mass[p] += m;
            data.subtree_mc[p] += mc;
        }
    }
    let total: f64 = data.o_inertia.iter().map(|x| x.mass).sum();
    if total <= 0.0 {
        out.fill(0.0);
        data.com = Vector3::zeros();
        return Ok(());
    }
    for i in 0..n {
        let s = &data.s[i];
        let col = (s.v * data.subtree_mass[i] + s.w.cross(&data.subtree_mc[i])) / total;
        out.set_column(i, &col);
    }
    data.com = com_from(data);
    Ok(())
}

/// The critical stiffness `k = m g h` of a set of joints taken together (e.g. both ankles):
/// `m` \[kg\] is the mass above them (everything outside their subtrees), `h` \[m\] the height of
/// that mass's centre of mass above the mean position of the joint centres, along −g.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CriticalStiffness {
    /// Mass above the joints \[kg\].
    pub mass: f64,
    /// Height of its centre of mass above the joint centres \[m\].
    pub height: f64,
    /// `m |g| h` [N m/rad].
    pub stiffness: f64,
}

/// The critical stiffness of the joints `dofs` at posture `q` (Günther & Wagner 2016, used for
/// the paper's Table 1): `q => CriticalStiffness` (runs the position pass).
///
/// # Errors
/// [`SkeletonError::Dimension`] when `q` has the wrong length.
pub fn critical_stiffness(
    skel: &Skeleton,
    data: &mut Data,
    q: &[f64],
    dofs: &[usize],
) -> Result<CriticalStiffness, SkeletonError> {
    forward_kinematics(skel, data, q)?;
    let mut m = 0.0;
    let mut mc = Vector3::zeros();
    for (i, inertia) in data.o_inertia.iter().enumerate() {
        if dofs.iter().any(|&d| skel.in_subtree(i, d)) {
            continue;
        }
        m += inertia.mass;
        mc += inertia.com * inertia.mass;
    }
    let centre = dofs
        .iter()
        .map(|&d| data.o_m_i[d].pos)
        .sum::<Vector3<f64>>()
        / dofs.len().max(1) as f64;
    let g = skel.gravity();
    let up = if g.norm() > 0.0 {
        -g.normalize()
    } else {
        Vector3::z()
    };
    let height = if m > 0.0 {
        (mc / m - centre).dot(&up)
    } else {
        0.0
    };
    Ok(CriticalStiffness {
        mass: m,
        height,
        stiffness: m * g.norm() * height,
    })
}

/// Sets the base coordinates q1..q6 in `q` so that body `body` takes the world pose `target`,
/// keeping every other coordinate: `(q, body, target) => q[base]`. Used to stand the model on a
/// foot. Runs the position pass (leaving the new kinematics in `data`).
///
/// # Errors
/// [`SkeletonError::NoFreeBase`] without the standard free base; dimension errors.
pub fn place_base(
    skel: &Skeleton,
    data: &mut Data,
    q: &mut [f64],
    body: usize,
    target: &Pose,
) -> Result<(), SkeletonError> {
    let base = skel.free_base().ok_or(SkeletonError::NoFreeBase)?;
    skel.check_nv("q", q.len())?;
    for &d in &base.dofs {
        q[d] = 0.0;
    }
    position_pass(skel, data, q);
    let root = data.o_m_i[base.dofs[5]];
    let rel = root.inverse().compose(&body_pose_at(skel, data, body));
    let want = target.compose(&rel.inverse());
    let [rz, ry, rx] = cardan_zyx(&want.rot);
    let t = want.pos - base.origin;
    let values = [t.x, t.y, t.z, rz, ry, rx];
    for (&d, v) in base.dofs.iter().zip(values) {
        q[d] = v;
    }
    position_pass(skel, data, q);
    Ok(())
}

/// The intrinsic z–y–x Cardan angles `[a, b, c]` \[rad\] of a rotation R = Rz(a)·Ry(b)·Rx(c),
/// with b ∈ [−π/2, π/2] (singular at b = ±π/2).
#[must_use]
pub fn cardan_zyx(r: &Matrix3<f64>) -> [f64; 3] {
    let b = (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
    let a = r[(1, 0)].atan2(r[(0, 0)]);
    let c = r[(2, 1)].atan2(r[(2, 2)]);
    [a, b, c]
}

/// A 6 × nv matrix, for callers that hold a body Jacobian buffer.
#[must_use]
pub fn body_jacobian_buffer(skel: &Skeleton) -> Matrix6xX<f64> {
    OMatrix::<f64, U6, Dyn>::zeros(skel.nv())
}

/// A 3 × nv matrix, for callers that hold a point or COM Jacobian buffer.
#[must_use]
pub fn point_jacobian_buffer(skel: &Skeleton) -> Matrix3xX<f64> {
    Matrix3xX::zeros(skel.nv())
}
