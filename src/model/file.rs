//! The top-level model file: one field per section, each section in its own module.
//!
//! ```toml
//! [model]      # name and description           (this file)
//! [world]      # gravity                        (skeleton.rs)
//! [[body]]     # segments, joints, DoFs         (skeleton.rs)
//! [[contact]]  # contact points on bodies       (contact.rs)
//! ```
//!
//! [`ModelFile::load`] parses (unknown keys, missing fields, wrong types and syntax errors are
//! reported with line and field by [`ModelSource::parse`]) and then validates every section,
//! collecting all problems into one [`ModelError`].

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::contact::{ContactPoint, ContactSection, resolve_contacts, validate_contacts};
use super::skeleton::{BodySection, WorldSection, build_skeleton, validate_bodies, validate_world};
use super::{FieldPath, ModelError, ModelSource, Validator};
use crate::plant::{Skeleton, SkeletonError};

/// The default digital human model (MODEL.md §1), embedded in the binary.
pub const DEFAULT_DHM: &str = include_str!("dhm.toml");

/// The name the embedded default model is reported under.
pub const DEFAULT_DHM_ORIGIN: &str = "<embedded dhm.toml>";

/// `[model]`: what the file describes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelInfo {
    /// Short name.
    pub name: String,
    /// One-line description.
    #[serde(default)]
    pub description: String,
}

/// A whole model file. Add a section by adding a field (and its module).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    /// `[model]`.
    pub model: ModelInfo,
    /// `[world]`.
    pub world: WorldSection,
    /// `[[body]]`.
    pub body: Vec<BodySection>,
    /// `[[contact]]`.
    #[serde(default)]
    pub contact: Vec<ContactSection>,
}

impl ModelFile {
    /// The source of the embedded default model.
    #[must_use]
    pub fn default_source() -> ModelSource {
        ModelSource::new(DEFAULT_DHM_ORIGIN, DEFAULT_DHM)
    }

    /// Parses and validates a model file.
    ///
    /// # Errors
    /// A [`ModelError`] listing every problem with file, line and field.
    pub fn load(source: &ModelSource) -> Result<Self, ModelError> {
        let file: ModelFile = source.parse()?;
        let mut v = Validator::new();
        file.validate(&mut v);
        source.finish(v)?;
        // A validated file always builds; a failure here is reported like a validation error.
        if let Err(e) = file.skeleton() {
            let mut v = Validator::new();
            v.error(FieldPath::root().key("body"), e.to_string());
            source.finish(v)?;
        }
        Ok(file)
    }

    /// Reads, parses and validates the file at `path`.
    ///
    /// # Errors
    /// A [`ModelError`] naming the file.
    pub fn from_path(path: &Path) -> Result<Self, ModelError> {
        Self::load(&ModelSource::read(path)?)
    }

    /// The embedded default model.
    ///
    /// # Errors
    /// Only if the embedded file were broken (a test guards against it).
    pub fn default_dhm() -> Result<Self, ModelError> {
        Self::load(&Self::default_source())
    }

    /// The default model when `path` is `None`, else the file at `path`.
    ///
    /// # Errors
    /// A [`ModelError`] naming the file.
    pub fn from_optional_path(path: Option<&Path>) -> Result<Self, ModelError> {
        match path {
            Some(p) => Self::from_path(p),
            None => Self::default_dhm(),
        }
    }

    /// Checks every section, recording all problems in `v`.
    pub fn validate(&self, v: &mut Validator) {
        validate_world(&self.world, v);
        validate_bodies(&self.body, v);
        validate_contacts(&self.contact, &self.body, v);
    }

    /// The rigid-body tree.
    ///
    /// # Errors
    /// A [`SkeletonError`] when the file was not validated and is inconsistent.
    pub fn skeleton(&self) -> Result<Skeleton, SkeletonError> {
        build_skeleton(&self.world, &self.body)
    }

    /// The contact points, resolved against `skel` (built from this file).
    #[must_use]
    pub fn contacts(&self, skel: &Skeleton) -> Vec<ContactPoint> {
        resolve_contacts(&self.contact, skel)
    }
}
