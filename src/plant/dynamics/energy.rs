//! Kinetic and potential energy, and spatial momentum.

use crate::plant::kinematics::{forward_kinematics, forward_kinematics_velocity};
use crate::plant::skeleton::{Data, Skeleton, SkeletonError};
use crate::plant::spatial::Force;

/// The kinetic energy T = ½ q̇ᵀ M(q) q̇ \[J\], summed body by body as ½ vᵀ I v.
///
/// - `q`, `qd`: coordinates and velocities (each dim `skel.nv()`).
///
/// # Errors
/// [`SkeletonError::Dimension`] when a slice has the wrong length.
pub fn kinetic_energy(
    skel: &Skeleton,
    data: &mut Data,
    q: &[f64],
    qd: &[f64],
) -> Result<f64, SkeletonError> {
    forward_kinematics_velocity(skel, data, q, qd)?;
    Ok(data
        .o_inertia
        .iter()
        .zip(&data.v)
        .filter(|(i, _)| !i.is_massless())
        .map(|(i, v)| i.kinetic_energy(v))
        .sum())
}

/// The gravitational potential energy V = −Σ m g·c \[J\], zero at the world origin's height.
///
/// # Errors
/// [`SkeletonError::Dimension`] when `q` has the wrong length.
pub fn potential_energy(skel: &Skeleton, data: &mut Data, q: &[f64]) -> Result<f64, SkeletonError> {
    forward_kinematics(skel, data, q)?;
    let g = skel.gravity();
    Ok(data.o_inertia.iter().map(|i| -i.mass * g.dot(&i.com)).sum())
}

/// The whole-body spatial momentum in the world frame: linear momentum [kg m/s] in `f`,
/// angular momentum about the world origin [kg m²/s] in `n`.
///
/// # Errors
/// [`SkeletonError::Dimension`] when a slice has the wrong length.
pub fn momentum(
    skel: &Skeleton,
    data: &mut Data,
    q: &[f64],
    qd: &[f64],
) -> Result<Force, SkeletonError> {
    forward_kinematics_velocity(skel, data, q, qd)?;
    let mut h = Force::ZERO;
    for (i, v) in data.o_inertia.iter().zip(&data.v) {
        if !i.is_massless() {
            h += i.mul_motion(v);
        }
    }
    Ok(h)
}
