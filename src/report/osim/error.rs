//! [`OsimError`]: why a model, a motion or an MTU storage cannot be exported.

use crate::plant::assembly::PlantError;
use crate::plant::skeleton::SkeletonError;

/// Why an export failed: the model that does not assemble or has a joint chain OpenSim's
/// `CustomJoint` cannot hold, or a trace without a column the export needs.
#[derive(Debug, thiserror::Error)]
pub enum OsimError {
    /// The model does not assemble into a plant.
    #[error("the model does not assemble into a plant")]
    Plant(#[source] PlantError),
    /// The MTU paths cannot be placed in the neutral posture (where the via-ellipses become
    /// path points).
    #[error("the MTU paths cannot be placed in the neutral posture")]
    Neutral(#[source] SkeletonError),
    /// A body without a joint above it.
    #[error("body `{body}` has no joint")]
    NoJoint {
        /// The body.
        body: String,
    },
    /// A joint below the first of a body's chain has a placement of its own.
    #[error(
        "body `{body}`: joint `{joint}` has a placement inside its chain, which one OpenSim \
         CustomJoint cannot hold"
    )]
    PlacementInChain {
        /// The body.
        body: String,
        /// The joint with the placement.
        joint: String,
    },
    /// A prismatic joint below a revolute one in a body's chain.
    #[error("body `{body}`: translation `{joint}` after a rotation in its chain")]
    TranslationAfterRotation {
        /// The body.
        body: String,
        /// The prismatic joint.
        joint: String,
    },
    /// More rotations or translations in a body's chain than a `CustomJoint`'s three.
    #[error(
        "body `{body}`: {rotations} rotations and {translations} translations in its chain, \
         more than three of either"
    )]
    TooManyAxes {
        /// The body.
        body: String,
        /// The revolute joints of its chain.
        rotations: usize,
        /// The prismatic joints of its chain.
        translations: usize,
    },
    /// The trace lacks a coordinate the motion needs.
    #[error("no column `{column}` (a motion needs every coordinate: record `q.*`)")]
    MissingCoordinate {
        /// The column, `q.<DoF>`.
        column: String,
    },
    /// The trace lacks an MTU's activation or force.
    #[error("no column `{column}` (record `a.*` and `f_mtu.*`)")]
    MissingMtuColumn {
        /// The column, `a.<MTU>` or `f_mtu.<MTU>`.
        column: String,
    },
}
