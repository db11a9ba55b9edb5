//! The musculo-skeletal model of the paper's Sect. 2.1 (the plant).
//!
//! - [`spatial`]: 6-D spatial algebra (motions, forces, transforms, inertias);
//! - [`skeleton`]: the rigid-body tree (model) and its workspace ([`Data`]);
//! - [`kinematics`]: forward kinematics, Jacobians, centre of mass;
//! - [`dynamics`]: RNEA, CRBA, ABA, energies — Eq. (1);
//! - [`muscle`], [`activation`]: the Haeufle et al. (2014) MTU and Hatze's activation dynamics;
//! - [`routing`]: MTU paths, lengths and moment arms (8, 9);
//! - [`passive`]: joint limits (61) and bushings (62);
//! - [`contact`]: stick–slip foot–ground contacts (63–67).
//!
//! Models are immutable; every algorithm takes `(&model, &mut workspace, …)` and allocates
//! nothing.

pub mod activation;
pub mod contact;
pub mod dynamics;
pub mod kinematics;
pub mod muscle;
pub mod passive;
pub mod routing;
pub mod skeleton;
pub mod spatial;

pub use skeleton::{Data, DofRole, JointKind, Skeleton, SkeletonError};
