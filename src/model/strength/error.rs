//! [`FitError`]: why a joint's curves, its fit to the strength data or the model file with the
//! fitted values cannot be made; [`DataError`]: why a strength data table cannot be used.

use std::sync::Arc;

use crate::plant::SkeletonError;
use crate::plant::assembly::PlantError;
use crate::plant::muscle::InvalidParameter;

/// What failed in the strength fit (`fit-muscles`, `model strength`, the refits of
/// `synmove identify`): for which joint, direction (its data row) or MTU, with the lower
/// error as the source where there is one.
#[derive(Debug, Clone, thiserror::Error)]
pub enum FitError {
    /// The model has no `[strength]` section.
    #[error("the model has no [strength] section")]
    NoStrength,
    /// `strength.sides` is empty: there is no side to fit.
    #[error("strength.sides is empty")]
    NoSides,
    /// `strength.head_body` is not a body of the model.
    #[error("no body `{0}` (strength.head_body)")]
    NoHeadBody(String),
    /// The model does not assemble into a plant.
    #[error("the model does not assemble into a plant")]
    Plant(#[source] Arc<PlantError>),
    /// A data row of the joint (joint, direction, sex, age) is not in the table, or the table
    /// cannot be read.
    #[error(transparent)]
    Data(#[from] DataError),
    /// The fit or the curves of one joint on one side.
    #[error("joint {joint} (side {side})")]
    Joint {
        /// Anderson's joint name (hip, knee, ankle).
        joint: String,
        /// The side's suffix.
        side: String,
        /// What failed.
        #[source]
        source: Box<FitError>,
    },
    /// No MTU of this name in the model.
    #[error("no MTU `{0}`")]
    NoMtu(String),
    /// A DoF that is not the model's.
    #[error(transparent)]
    Dof(#[from] SkeletonError),
    /// The MTU does not span the joint's DoF.
    #[error("MTU `{mtu}` does not span `{dof}`")]
    NotSpanned {
        /// The MTU.
        mtu: String,
        /// The DoF.
        dof: String,
    },
    /// The MTU's path cannot be evaluated at an angle of the DoF.
    #[error("the path of MTU `{mtu}` at {dof} = {angle_rad} rad")]
    Path {
        /// The MTU.
        mtu: String,
        /// The DoF.
        dof: String,
        /// The model angle \[rad\].
        angle_rad: f64,
        /// What failed.
        #[source]
        source: SkeletonError,
    },
    /// An MTU's fitted values are ones the MTU model rejects.
    #[error("MTU `{mtu}`: the fitted values")]
    Values {
        /// The MTU.
        mtu: String,
        /// What the MTU model says.
        #[source]
        source: InvalidParameter,
    },
    /// A fit asked for from no start at all.
    #[error("no start to fit from")]
    NoStart,
    /// The model file's text is not TOML.
    #[error("the model file is not TOML")]
    Toml(#[source] toml_edit::TomlError),
    /// The model file has no `[[mtu]]` tables to write the values into.
    #[error("no [[mtu]] tables")]
    NoMtuTables,
    /// A fitted MTU that the model file's `[[mtu]]` tables do not have.
    #[error("no [[mtu]] named `{0}`")]
    NoMtuTable(String),
}

impl FitError {
    /// This error, as one of joint `joint`'s on side `side`.
    #[must_use]
    pub fn in_joint(self, joint: &str, side: &str) -> Self {
        Self::Joint {
            joint: joint.to_string(),
            side: side.to_string(),
            source: Box::new(self),
        }
    }
}

impl From<PlantError> for FitError {
    fn from(e: PlantError) -> Self {
        Self::Plant(Arc::new(e))
    }
}

/// A strength data file (Anderson et al.'s Table 3, means or SDs) that cannot be used: the
/// file, and the line of the record or the row that is missing.
#[derive(Debug, Clone, thiserror::Error)]
pub enum DataError {
    /// A record csv cannot read, or one that does not deserialise into a row.
    #[error("{origin}{}: the record cannot be read", line_suffix(*.line))]
    Record {
        /// The file.
        origin: String,
        /// The record's 1-based line, where csv knows it.
        line: Option<u64>,
        /// csv's error.
        #[source]
        source: Arc<csv::Error>,
    },
    /// A record with a coefficient that is not finite.
    #[error("{origin}:{line}: every coefficient must be finite")]
    NotFinite {
        /// The file.
        origin: String,
        /// The record's 1-based line.
        line: u64,
    },
    /// The table has no row of this joint, direction, sex and age group.
    #[error("{origin}: no row {joint},{direction},{sex},{age}")]
    NoRow {
        /// The file.
        origin: String,
        /// Anderson's joint name.
        joint: String,
        /// The direction (extension, flexion).
        direction: String,
        /// The sex.
        sex: String,
        /// The age group.
        age: String,
    },
}

/// `:<line>` after a file's name, or nothing where the line is not known.
fn line_suffix(line: Option<u64>) -> String {
    line.map_or_else(String::new, |l| format!(":{l}"))
}
