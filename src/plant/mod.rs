//! The musculo-skeletal model of the paper's Sect. 2.1 (the plant).
//!
//! - [`spatial`]: 6-D spatial algebra (motions, forces, transforms, inertias);
//! - [`skeleton`]: the rigid-body tree (model) and its workspace ([`Data`]);
//! - [`kinematics`]: forward kinematics, Jacobians, centre of mass;
//! - [`dynamics`]: RNEA, CRBA, ABA, energies — Eq. (1).
//!
//! Models are immutable; every algorithm takes `(&Skeleton, &mut Data, …)` and allocates
//! nothing.

pub mod dynamics;
pub mod kinematics;
pub mod skeleton;
pub mod spatial;

pub use skeleton::{Data, DofRole, JointKind, Skeleton, SkeletonError};
