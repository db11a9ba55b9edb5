//! A family of generated model files of growing size, for scaling measurements: a floating-base
//! body whose trunk, legs and arms are serial chains of `segments` segments each, every joint
//! spanned by an agonist–antagonist pair of mono-articular MTUs per DoF and, optionally, by
//! bi-articular MTUs over each pair of consecutive joints, with four contact points under each
//! leg's last segment and a `[controller]` section (θλ- and θ-PID per DoF, the trajectory
//! concept holding the neutral posture).
//!
//! Every number of a generated body comes from [`ChainBodyParams`] (documented there, with the
//! defaults of [`ChainBodyParams::with_segments`]); the shared laws (gravity, the contact
//! law, the passive joint constants, the MTU parameter set and activation dynamics, the
//! controller's global settings) are those of the default model. Tendon slack lengths are
//! fitted to the paths by docs/model.md's rule, so every generated body starts with l_CE = l_CEopt
//! in static equilibrium. The result is a [`ModelFile`]; [`to_toml`] writes it as a model file
//! that loads through [`ModelFile::load`] like any other.
//!
//! # Geometry (world coordinates at neutral; x anterior, y left, z up)
//!
//! - Pelvis: the floating base, its centre of mass `pelvis_height` above the hips.
//! - Legs: `leg_pairs` pairs, pair p (0-based) with hips at x = −p·`pair_spacing`,
//!   y = ±`hip_half_width`, z = `leg_length`; each leg a vertical chain of `segments` equal
//!   segments down to the sole at z = 0. The last segment carries four contact points at
//!   (±`foot_half_length`, ±`foot_half_width`) around the sole.
//! - Trunk (if `trunk`): a vertical chain of `segments` segments of total `trunk_length`
//!   upwards from the top of the pelvis (2·`pelvis_height` above the hips).
//! - Arms: `arm_pairs` pairs hanging from the top of the trunk (from the pelvis without a
//!   trunk) at y = ±`shoulder_half_width`, pair p at x = −p·`pair_spacing`, each a chain of
//!   `segments` segments of total `arm_length`.
//! - Segments: slender cylinders of radius `segment_radius`, the limb's mass split evenly,
//!   centre of mass at mid-length.
//! - Joints: at the top (legs, arms) or bottom (trunk) of each segment; AA (about +x) then FE
//!   (about +y) with `two_dof_joints`, else FE only; limits ±`fe_limit_deg`, ±`aa_limit_deg`.
//!
//! # MTUs
//!
//! Per DoF a pair on opposite sides (±x for FE: `<DoF>_front`, `<DoF>_back`; ±y for AA:
//! `<DoF>_left`, `<DoF>_right`), each over the template of the default model at joint centre
//! J with moment arm r = `moment_arm`: origin J + a·L·u_p + r n on the parent, via points
//! J + d·u_p + r n (parent) and J + d·u_c + r n (child), insertion J + a·L·u_c + r n on the
//! child (L the segment length, a = `attachment_fraction`, d = `via_offset` but at most half of
//! a·L, u_p and u_c the unit vectors from J along the parent and the child). With
//! `bi_articular`, per pair of consecutive joints k, k + 1 of a chain two MTUs at
//! ±`bi_articular_moment_arm`·x from the parent of k over segment k to segment k + 1
//! (`<limb>_<k>_<k+1>_front`, `_back`). l_CEopt = `ce_fraction` × the path's neutral length,
//! F_max = `f_max`.
//!
//! These are the default model's first path template, kept for what the family is for (timing
//! and growth of the right-hand side near neutral): its via-to-via chord spans 2·atan(d/r)
//! around the joint axis (22.6° with the defaults), and a joint turned that far into an MTU's
//! shortening direction turns the path over (R changes sign). The default model's paths no
//! longer do (ARCHITECTURE.md, "The DHM's 36 paths"); do not use generated bodies for large
//! joint excursions without moving their via points.

mod chains;

use std::collections::BTreeMap;

use super::controller::{ConceptName, ControllerSpec, DofControlSpec, PidSpec, TrajectorySpec};
use super::file::{ModelFile, ModelInfo};
use super::skeleton::{BodySection, DofSection, WORLD};
use super::{ModelError, ModelSource};
use crate::plant::assembly::{Plant, PlantError};
use crate::plant::skeleton::JointKind;
use chains::Parts;

/// What can go wrong generating a body.
#[derive(Debug, thiserror::Error)]
pub enum GenerateError {
    /// A parameter is out of range.
    #[error("generator parameter `{name}`: {message}")]
    Parameter {
        /// The parameter.
        name: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The default model (the source of the shared laws) or the generated file is invalid.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The generated plant could not be built or its tendons fitted.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// The model could not be written as TOML.
    #[error("cannot write the model `{model}` as TOML")]
    Toml {
        /// The model's name.
        model: String,
        /// The serialiser's error.
        #[source]
        source: toml::ser::Error,
    },
}

/// The parameters of a generated chain body (see the module documentation for the geometry).
/// Lengths in metres, masses in kilograms, angles in degrees.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainBodyParams {
    /// Segments per chain (trunk, each leg, each arm), ≥ 1: the size parameter of the family.
    pub segments: usize,
    /// Pairs of legs (left and right), ≥ 1. Default 1.
    pub leg_pairs: usize,
    /// Pairs of arms. Default 1.
    pub arm_pairs: usize,
    /// Whether a trunk chain carries the arms (else they hang from the pelvis). Default true.
    pub trunk: bool,
    /// Two DoFs (AA, FE) per joint instead of FE only. Default true.
    pub two_dof_joints: bool,
    /// Bi-articular MTUs over consecutive joints. Default true.
    pub bi_articular: bool,
    /// Hip joint to sole \[m\]. Default 0.9.
    pub leg_length: f64,
    /// Shoulder joint to the end of the arm \[m\]. Default 0.6.
    pub arm_length: f64,
    /// Length of the trunk chain \[m\]. Default 0.5.
    pub trunk_length: f64,
    /// Lateral distance of each hip from the midline \[m\]. Default 0.085.
    pub hip_half_width: f64,
    /// Lateral distance of each shoulder from the midline \[m\]. Default 0.18.
    pub shoulder_half_width: f64,
    /// Distance along −x between consecutive leg (and arm) pairs \[m\]. Default 0.35.
    pub pair_spacing: f64,
    /// Height of the pelvis' centre of mass above the hips \[m\]. Default 0.06.
    pub pelvis_height: f64,
    /// Pelvis mass \[kg\]. Default 9.6.
    pub pelvis_mass: f64,
    /// Pelvis principal moments I_xx, I_yy, I_zz [kg m²]. Default [0.078, 0.063, 0.071].
    pub pelvis_inertia: [f64; 3],
    /// Mass of one leg \[kg\]. Default 17.
    pub leg_mass: f64,
    /// Mass of one arm \[kg\]. Default 4.2.
    pub arm_mass: f64,
    /// Mass of the trunk chain \[kg\]. Default 33.7.
    pub trunk_mass: f64,
    /// Radius of the cylinders the segment inertias are taken from \[m\]. Default 0.05.
    pub segment_radius: f64,
    /// Half the length (along x) of the contact rectangle under each foot \[m\]. Default 0.09.
    pub foot_half_length: f64,
    /// Half the width (along y) of the contact rectangle under each foot \[m\]. Default 0.04.
    pub foot_half_width: f64,
    /// Lower and upper limit of every FE DoF \[deg\]. Default ±90.
    pub fe_limit_deg: f64,
    /// Lower and upper limit of every AA DoF \[deg\]. Default ±45.
    pub aa_limit_deg: f64,
    /// Moment arm r of the mono-articular MTUs \[m\]. Default 0.04.
    pub moment_arm: f64,
    /// Moment arm of the bi-articular MTUs at each of their joints \[m\]. Default 0.05.
    pub bi_articular_moment_arm: f64,
    /// Distance of origin and insertion from the joint, as a fraction of the segment length
    /// [–]. Default 0.4.
    pub attachment_fraction: f64,
    /// Distance of the via points from the joint centre \[m\] (at most half the attachment
    /// distance). Default 0.008.
    pub via_offset: f64,
    /// F_max of every MTU \[N\]. Default 1000.
    pub f_max: f64,
    /// l_CEopt as a fraction of the path's neutral length [–]. Default 0.4.
    pub ce_fraction: f64,
    /// The steady-state stimulation of the tendon rule and the controller's ζ^u [–]. Default
    /// 0.1.
    pub u_ref: f64,
    /// θλ-PID gains of every DoF (16). Default p 0.01, I 0.01, d 0.001.
    pub theta_lambda: PidSpec,
    /// θ-PID gains of every DoF (24). Default p 0.1, I 0.1, d 0.01.
    pub theta: PidSpec,
    /// ζ^θ of every DoF (36). Default 0 (no co-contraction null space, as the paper's stance).
    pub zeta_theta: f64,
}

impl ChainBodyParams {
    /// The defaults listed field by field, with `segments` per chain.
    #[must_use]
    pub fn with_segments(segments: usize) -> Self {
        Self {
            segments,
            leg_pairs: 1,
            arm_pairs: 1,
            trunk: true,
            two_dof_joints: true,
            bi_articular: true,
            leg_length: 0.9,
            arm_length: 0.6,
            trunk_length: 0.5,
            hip_half_width: 0.085,
            shoulder_half_width: 0.18,
            pair_spacing: 0.35,
            pelvis_height: 0.06,
            pelvis_mass: 9.6,
            pelvis_inertia: [0.078, 0.063, 0.071],
            leg_mass: 17.0,
            arm_mass: 4.2,
            trunk_mass: 33.7,
            segment_radius: 0.05,
            foot_half_length: 0.09,
            foot_half_width: 0.04,
            fe_limit_deg: 90.0,
            aa_limit_deg: 45.0,
            moment_arm: 0.04,
            bi_articular_moment_arm: 0.05,
            attachment_fraction: 0.4,
            via_offset: 0.008,
            f_max: 1000.0,
            ce_fraction: 0.4,
            u_ref: 0.1,
            theta_lambda: PidSpec {
                p: 0.01,
                i: 0.01,
                d: 0.001,
                integral_limit: None,
            },
            theta: PidSpec {
                p: 0.1,
                i: 0.1,
                d: 0.01,
                integral_limit: None,
            },
            zeta_theta: 0.0,
        }
    }

    /// The number of chains: the trunk (if any), the legs and the arms.
    #[must_use]
    pub fn chains(&self) -> usize {
        usize::from(self.trunk) + 2 * (self.leg_pairs + self.arm_pairs)
    }

    /// DoFs per joint (2 with AA and FE, else 1).
    #[must_use]
    pub fn dofs_per_joint(&self) -> usize {
        if self.two_dof_joints { 2 } else { 1 }
    }

    /// The sizes a body with these parameters has (what [`generate`] produces).
    #[must_use]
    pub fn counts(&self) -> ChainBodyCounts {
        let (c, n, d) = (self.chains(), self.segments, self.dofs_per_joint());
        let actuated = c * n * d;
        let mono = 2 * actuated;
        let bi = if self.bi_articular {
            2 * c * n.saturating_sub(1)
        } else {
            0
        };
        ChainBodyCounts {
            bodies: 1 + c * n,
            dofs: 6 + actuated,
            actuated,
            mtus: mono + bi,
            mono_articular: mono,
            bi_articular: bi,
            contacts: 4 * 2 * self.leg_pairs,
        }
    }

    fn check(&self) -> Result<(), GenerateError> {
        let bad = |name: &'static str, message: &str| {
            Err(GenerateError::Parameter {
                name,
                message: message.to_string(),
            })
        };
        if self.segments == 0 {
            return bad("segments", "needs at least one segment per chain");
        }
        if self.leg_pairs == 0 {
            return bad("leg_pairs", "needs at least one pair of legs to stand on");
        }
        for (name, v) in [
            ("leg_length", self.leg_length),
            ("arm_length", self.arm_length),
            ("trunk_length", self.trunk_length),
            ("pelvis_height", self.pelvis_height),
            ("pelvis_mass", self.pelvis_mass),
            ("leg_mass", self.leg_mass),
            ("arm_mass", self.arm_mass),
            ("trunk_mass", self.trunk_mass),
            ("segment_radius", self.segment_radius),
            ("foot_half_length", self.foot_half_length),
            ("foot_half_width", self.foot_half_width),
            ("fe_limit_deg", self.fe_limit_deg),
            ("aa_limit_deg", self.aa_limit_deg),
            ("moment_arm", self.moment_arm),
            ("bi_articular_moment_arm", self.bi_articular_moment_arm),
            ("via_offset", self.via_offset),
            ("f_max", self.f_max),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return bad(name, &format!("must be finite and > 0 (got {v})"));
            }
        }
        for (name, v) in [
            ("hip_half_width", self.hip_half_width),
            ("shoulder_half_width", self.shoulder_half_width),
            ("pair_spacing", self.pair_spacing),
            ("zeta_theta", self.zeta_theta),
        ] {
            if !v.is_finite() {
                return bad(name, &format!("must be finite (got {v})"));
            }
        }
        for (name, v) in [
            ("attachment_fraction", self.attachment_fraction),
            ("ce_fraction", self.ce_fraction),
            ("u_ref", self.u_ref),
        ] {
            if !(v > 0.0 && v < 1.0) {
                return bad(name, &format!("must lie in (0, 1) (got {v})"));
            }
        }
        Ok(())
    }
}

/// The sizes of a generated body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct ChainBodyCounts {
    /// Rigid bodies, the pelvis included.
    pub bodies: usize,
    /// Generalised coordinates n_q (base 6 + actuated).
    pub dofs: usize,
    /// Muscle-actuated DoFs n_θ.
    pub actuated: usize,
    /// MTUs n_MTU.
    pub mtus: usize,
    /// Mono-articular MTUs (two per actuated DoF).
    pub mono_articular: usize,
    /// Bi-articular MTUs (two per pair of consecutive joints of a chain).
    pub bi_articular: usize,
    /// Contact points.
    pub contacts: usize,
}

/// Generates the body of `params`, with the shared laws taken from `base` (normally the default
/// model, [`ModelFile::default_dhm`]), its tendon slack lengths fitted.
///
/// # Errors
/// A parameter out of range, a `base` without `[contact_model]`, `[passive]` or
/// `[controller]`, or a plant that cannot be built (a path too short for the tendon rule).
pub fn generate(params: &ChainBodyParams, base: &ModelFile) -> Result<ModelFile, GenerateError> {
    params.check()?;
    let missing = |what: &str| GenerateError::Parameter {
        name: "base",
        message: format!("the base model has no {what} section to take the shared laws from"),
    };
    let contact_model = base
        .contact_model
        .ok_or_else(|| missing("[contact_model]"))?;
    let mut passive = base.passive.clone().ok_or_else(|| missing("[passive]"))?;
    passive.overrides.clear();
    let base_ctrl = base
        .controller
        .as_ref()
        .ok_or_else(|| missing("[controller]"))?;
    let p = params;
    let n = p.segments;
    let z_hip = p.leg_length;
    let pelvis_com = [0.0, 0.0, z_hip + p.pelvis_height];
    let pelvis_top = [0.0, 0.0, z_hip + 2.0 * p.pelvis_height];

    let chains = chains::lay_out(p, pelvis_top);
    let mut parts = Parts {
        bodies: vec![pelvis(p, pelvis_com)],
        ..Parts::default()
    };
    for ch in &chains {
        chains::add_chain(ch, p, &mut parts);
    }
    let Parts {
        bodies,
        contacts,
        mtus,
        dof_names,
    } = parts;
    let controller = controller_of(base_ctrl, p, dof_names);

    let counts = p.counts();
    let mut file = ModelFile {
        model: ModelInfo {
            name: format!("chain-{n}"),
            description: format!(
                "generated chain body: {} chains of {n} segments, {} DoFs ({} actuated), {} MTUs \
                 ({} bi-articular)",
                p.chains(),
                counts.dofs,
                counts.actuated,
                counts.mtus,
                counts.bi_articular
            ),
        },
        identification: None,
        world: base.world.clone(),
        body: bodies,
        contact: contacts,
        contact_model: Some(contact_model),
        passive: Some(passive),
        muscle_model: base.muscle_model.clone(),
        mtu: mtus,
        controller: Some(controller),
        initial_posture: BTreeMap::new(),
        strength: None,
    };
    // docs/model.md's tendon rule at the (neutral) initial posture.
    let fitted = Plant::from_model(&file)?.fit_tendon_slack_lengths(p.u_ref)?;
    for (m, l_see0) in file.mtu.iter_mut().zip(fitted) {
        m.l_see0 = l_see0;
    }
    Ok(file)
}

/// The pelvis: the floating base (three translations, then rotations about z, y, x), its
/// centre of mass at `pelvis_com`.
fn pelvis(p: &ChainBodyParams, pelvis_com: [f64; 3]) -> BodySection {
    let base_dofs = [
        ("base_x", JointKind::Prismatic, [1.0, 0.0, 0.0]),
        ("base_y", JointKind::Prismatic, [0.0, 1.0, 0.0]),
        ("base_z", JointKind::Prismatic, [0.0, 0.0, 1.0]),
        ("base_rz", JointKind::Revolute, [0.0, 0.0, 1.0]),
        ("base_ry", JointKind::Revolute, [0.0, 1.0, 0.0]),
        ("base_rx", JointKind::Revolute, [1.0, 0.0, 0.0]),
    ]
    .map(|(name, kind, axis)| DofSection {
        name: name.into(),
        kind,
        axis,
        actuated: None,
        limit_lower: None,
        limit_upper: None,
    });
    BodySection {
        name: "pelvis".into(),
        parent: WORLD.into(),
        joint_centre: pelvis_com,
        origin: None,
        mass: p.pelvis_mass,
        com: pelvis_com,
        inertia: p.pelvis_inertia,
        inertia_products: None,
        dof: base_dofs.to_vec(),
    }
}

/// The generated body's `[controller]`: `base`'s global settings, the trajectory concept
/// holding every DoF of `dof_names` at neutral, θλ- and θ-PID of `p` per DoF.
fn controller_of(
    base: &ControllerSpec,
    p: &ChainBodyParams,
    dof_names: Vec<String>,
) -> ControllerSpec {
    let mut controller = base.clone();
    controller.zeta_u = p.u_ref;
    controller.concepts = vec![ConceptName::Trajectory];
    controller.mtu.clear();
    controller.tip = None;
    controller.squat = None;
    controller.dof = dof_names
        .iter()
        .map(|name| DofControlSpec {
            name: name.clone(),
            theta_lambda: p.theta_lambda,
            theta: p.theta,
            tau: None,
            zeta_theta: p.zeta_theta,
            delay_theta: 0.0,
            delay_tau: 0.0,
        })
        .collect();
    controller.trajectory = Some(TrajectorySpec {
        angles_deg: vec![vec![0.0; dof_names.len()]],
        dofs: dof_names,
        times: vec![0.0],
    });
    controller
}

/// The model file as TOML text, with a comment saying how it was made.
///
/// # Errors
/// [`GenerateError::Toml`] if serialisation fails.
pub fn to_toml(file: &ModelFile, how: &str) -> Result<String, GenerateError> {
    let body = toml::to_string(file).map_err(|source| GenerateError::Toml {
        model: file.model.name.clone(),
        source,
    })?;
    Ok(format!(
        "# {}\n# Generated by {how}; positions are world coordinates at neutral [m], angles [deg].\n\n{body}",
        file.model.description
    ))
}

/// Generates, writes as TOML and reloads through [`ModelFile::load`]: the file exactly as a
/// user would load it. `origin` names it in error messages.
///
/// # Errors
/// As [`generate`], or the reloaded file failing validation.
pub fn generate_and_load(
    params: &ChainBodyParams,
    base: &ModelFile,
    origin: &str,
) -> Result<(ModelFile, String), GenerateError> {
    let text = to_toml(&generate(params, base)?, "synmove::model::generate")?;
    let file = ModelFile::load(&ModelSource::new(origin, text.clone()))?;
    Ok((file, text))
}
