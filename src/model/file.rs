//! The top-level model file: one field per section, each section in its own module.
//!
//! ```toml
//! \[model\]      # name and description           (this file)
//! \[world\]      # gravity                        (skeleton.rs)
//! [\[body\]]     # segments, joints, DoFs         (skeleton.rs)
//! [\[contact\]]  # contact points on bodies       (contact.rs)
//! \[contact_model\]  # contact force law, Table 2  (contacts.rs)
//! \[passive\]    # joint limits and bushings      (passive.rs)
//! \[muscle_model\]   # shared MTU parameters       (muscles.rs)
//! [\[mtu\]]      # MTUs with their paths          (muscles.rs, paths.rs)
//! \[initial_posture\]  # DoF angles \[deg\] of the initial posture
//! ```
//!
//! [`ModelFile::load`] parses (unknown keys, missing fields, wrong types and syntax errors are
//! reported with line and field by [`ModelSource::parse`]) and then validates every section,
//! collecting all problems into one [`ModelError`].

use std::path::Path;

use serde::{Deserialize, Serialize};

use std::collections::BTreeMap;

use super::contact::{ContactPoint, ContactSection, resolve_contacts, validate_contacts};
use super::contacts::ContactModelSpec;
use super::muscles::{MtuSpec, MuscleModelSpec, validate_mtus};
use super::passive::PassiveSpec;
use super::paths::validate_path;
use super::skeleton::{BodySection, WorldSection, build_skeleton, validate_bodies, validate_world};
use super::{FieldPath, ModelError, ModelSource, Validator};
use crate::plant::{Skeleton, SkeletonError};

/// The default digital human model (docs/model.md §1), embedded in the binary.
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
    /// `[identification]`: in a model written by `synmove identify`, what it was identified
    /// on. Every figure, comparison and metrics file made with such a model says so
    /// ([`Identification::label`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub identification: Option<Identification>,
    /// `[world]`.
    pub world: WorldSection,
    /// `[\[body\]]`.
    pub body: Vec<BodySection>,
    /// `[\[contact\]]`.
    #[serde(default)]
    pub contact: Vec<ContactSection>,
    /// `[contact_model]`: required when there are contacts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact_model: Option<ContactModelSpec>,
    /// `[passive]`: joint-limit and bushing constants (none: no passive joint torques).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub passive: Option<PassiveSpec>,
    /// `[muscle_model]`: the shared MTU parameter set and activation dynamics.
    #[serde(default)]
    pub muscle_model: MuscleModelSpec,
    /// `[\[mtu\]]`: the muscle–tendon units, each with its path.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mtu: Vec<MtuSpec>,
    /// `[controller]`: the hierarchical controller (Table 1); absent for a plant-only model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<super::controller::ControllerSpec>,
    /// `[initial_posture]`: DoF name → angle \[deg\] (metres for prismatic DoFs); DoFs not
    /// listed start at 0. The posture at which tendon slack lengths are fitted and simulations
    /// start.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub initial_posture: BTreeMap<String, f64>,
    /// `[strength]`: the human strength data the leg MTUs are identified from
    /// (`synmove model fit-muscles`, `synmove model strength`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strength: Option<super::strength::StrengthSpec>,
}

/// The `[identification]` section: the provenance of a model whose values were identified by
/// `synmove identify` on training scenarios (docs/identify.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Identification {
    /// The identification config, as it was named on the command line.
    pub config: String,
    /// Its seed.
    pub seed: u64,
    /// The generations the search ran.
    pub generations: u64,
    /// Why it stopped.
    pub stopped: String,
    /// The best objective.
    pub objective: f64,
    /// The scenarios the objective ran: the model is fitted to these.
    pub training: Vec<String>,
    /// The scenarios it never saw.
    #[serde(default)]
    pub held_out: Vec<String>,
}

impl Identification {
    /// One line for a figure's title or a file's head: `IDENTIFIED model (…; trained on …)`.
    #[must_use]
    pub fn label(&self) -> String {
        format!(
            "IDENTIFIED model (synmove identify {}, seed {}; trained on {}; held out: {})",
            self.config,
            self.seed,
            self.training.join(", "),
            if self.held_out.is_empty() {
                "none".to_string()
            } else {
                self.held_out.join(", ")
            }
        )
    }

    /// The label without the scenario lists, for a figure's subtitle:
    /// `IDENTIFIED model (synmove identify CONFIG, seed N)`.
    #[must_use]
    pub fn short_label(&self) -> String {
        format!(
            "IDENTIFIED model (synmove identify {}, seed {})",
            self.config, self.seed
        )
    }

    /// Whether a scenario was among the training scenarios (its claims are not a validation).
    #[must_use]
    pub fn trained_on(&self, scenario: &str) -> bool {
        self.training.iter().any(|s| s == scenario)
    }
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
        let before = v.problems().len();
        validate_bodies(&self.body, v);
        // Paths are checked against the body tree only when the tree itself is sound;
        // otherwise every path would repeat the tree's problem.
        let tree_ok = v.problems().len() == before;
        validate_contacts(&self.contact, &self.body, v);
        match &self.contact_model {
            Some(c) => c.validate(&FieldPath::root().key("contact_model"), v),
            None if !self.contact.is_empty() => v.error(
                FieldPath::root().key("contact"),
                "contacts need a [contact_model] section with the force-law parameters",
            ),
            None => {}
        }
        let dof_names: Vec<&str> = self
            .body
            .iter()
            .flat_map(|b| b.dof.iter().map(|d| d.name.as_str()))
            .collect();
        if let Some(st) = &self.strength {
            st.validate(&FieldPath::root().key("strength"), v);
        }
        if let Some(c) = &self.controller {
            c.validate(&FieldPath::root().key("controller"), v);
        }
        if let Some(p) = &self.passive {
            p.validate(&FieldPath::root().key("passive"), &dof_names, v);
        }
        for (name, value) in &self.initial_posture {
            let path = FieldPath::root().key("initial_posture").key(name);
            if !dof_names.contains(&name.as_str()) {
                v.error(path, format!("unknown DoF `{name}`"));
            } else {
                v.finite(*value, path, "the initial angle");
            }
        }
        if !self.mtu.is_empty() {
            self.muscle_model
                .validate(&FieldPath::root().key("muscle_model"), v);
            let base = FieldPath::root().key("mtu");
            validate_mtus(&self.mtu, self.muscle_model.resolved_set(), &base, v);
            let body_names: Vec<&str> = self.body.iter().map(|b| b.name.as_str()).collect();
            let body_parent: Vec<Option<usize>> = self
                .body
                .iter()
                .map(|b| body_names.iter().position(|n| *n == b.parent))
                .collect();
            for (k, m) in self.mtu.iter().enumerate().filter(|_| tree_ok) {
                validate_path(
                    &m.path,
                    &base.index(k).key("path"),
                    &body_names,
                    &body_parent,
                    v,
                );
            }
        }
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
