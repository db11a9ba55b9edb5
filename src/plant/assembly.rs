//! The assembled plant: skeleton, muscles, their paths, passive joint torques and contacts, with
//! a workspace for evaluating them.
//!
//! This module owns the glue between the subsystems: it derives the tree topology the routing
//! needs and feeds the routing and the contacts from forward kinematics. The physics of each
//! part stays in its own module. A [`Plant`] is built from a model file by the `model` layer
//! (`Plant::from_model`, which resolves names to indices and turns the file's neutral-posture
//! path coordinates into body-frame coordinates); the plant knows no file format.

use nalgebra::{Matrix3, Vector3};

use super::contact::{
    ContactKinematics, ContactOutput, ContactParams, ContactPoint, ContactState, EVENTS_PER_CONTACT,
};
use super::kinematics::{body_pose_at, forward_kinematics, point_position_at};
use super::muscle::{InvalidParameter, MtuError, MuscleSet, l_see0_for_length};
use super::passive::PassiveParams;
use super::routing::{Routing, RoutingData, RoutingError, RoutingTopology, TreeFrames};
use super::skeleton::{Data, DofRole, JointKind, Skeleton, SkeletonError};
use super::spatial::{Force, Pose};

/// What can go wrong assembling a plant from a (validated) model file.
#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    /// The skeleton could not be built or evaluated.
    #[error(transparent)]
    Skeleton(#[from] SkeletonError),
    /// A muscle parameter is out of range.
    #[error(transparent)]
    Muscle(#[from] InvalidParameter),
    /// A path could not be set up.
    #[error(transparent)]
    Routing(#[from] RoutingError),
    /// An MTU computation failed.
    #[error("MTU `{mtu}`: {source}")]
    Mtu {
        /// The MTU's name.
        mtu: String,
        /// What failed.
        source: MtuError,
    },
}

/// The musculo-skeletal model, immutable.
#[derive(Debug, Clone)]
pub struct Plant {
    /// The rigid-body tree.
    pub skeleton: Skeleton,
    /// The MTUs (index k everywhere: model-file order).
    pub muscles: MuscleSet,
    /// The MTU paths, in the same order.
    pub routing: Routing,
    /// Joint limits and bushings.
    pub passive: PassiveParams,
    /// The foot–ground contact points.
    pub contacts: Vec<ContactPoint>,
    /// The contact force law (present whenever there are contacts).
    pub contact_params: Option<ContactParams>,
    /// The initial posture as generalised coordinates (base coordinates zero) [rad, m].
    pub q_initial: Vec<f64>,
}

/// The workspace of a [`Plant`]: every buffer its evaluations need, allocated once.
#[derive(Debug, Clone)]
pub struct PlantData {
    /// Rigid-body workspace.
    pub skel: Data,
    /// Routing workspace and results (l_MTU, R, l̇_MTU, ∂R/∂θ).
    pub routing: RoutingData,
    body_rot: Vec<Matrix3<f64>>,
    body_pos: Vec<Vector3<f64>>,
    joint_axis: Vec<Vector3<f64>>,
    joint_origin: Vec<Vector3<f64>>,
}

impl Plant {
    /// A workspace for this plant.
    #[must_use]
    pub fn data(&self) -> PlantData {
        let nb = self.skeleton.bodies().len();
        let nv = self.skeleton.nv();
        PlantData {
            skel: Data::new(&self.skeleton),
            routing: self.routing.data(),
            body_rot: vec![Matrix3::identity(); nb],
            body_pos: vec![Vector3::zeros(); nb],
            joint_axis: vec![Vector3::zeros(); nv],
            joint_origin: vec![Vector3::zeros(); nv],
        }
    }

    /// Forward kinematics and the MTU paths at `q`: `(q) => data.{skel poses, routing.{l_mtu,
    /// r_vals}}`; with `with_derivatives`, also ∂R/∂θ. Allocates nothing.
    ///
    /// # Errors
    /// A dimension error for a `q` of the wrong length.
    pub fn update_paths(
        &self,
        data: &mut PlantData,
        q: &[f64],
        with_derivatives: bool,
    ) -> Result<(), SkeletonError> {
        forward_kinematics(&self.skeleton, &mut data.skel, q)?;
        self.update_paths_at(data, with_derivatives);
        Ok(())
    }

    /// Every MTU's path points in the world at `q` (for drawing): `(q) =>
    /// data.routing.points_world`, the points of the segments within one body included (which
    /// [`Plant::update_paths`] leaves unplaced, their lengths being constants).
    ///
    /// # Errors
    /// [`SkeletonError::Dimension`] when `q` has the wrong length.
    pub fn place_path_points(&self, data: &mut PlantData, q: &[f64]) -> Result<(), SkeletonError> {
        forward_kinematics(&self.skeleton, &mut data.skel, q)?;
        self.refresh_frames(data);
        let (frames, routing) = frames_and_routing(data);
        self.routing.place_all_points(&frames, routing);
        Ok(())
    }

    /// The MTU paths from the kinematics of the last forward kinematics in `data.skel` (with or
    /// without velocities): `(data.skel poses) => data.routing.{l_mtu, r_vals[, dr_vals]}`. Lets
    /// a caller that needs the velocities as well run one kinematics pass for both. Allocates
    /// nothing.
    pub fn update_paths_at(&self, data: &mut PlantData, with_derivatives: bool) {
        self.refresh_frames(data);
        let (frames, routing) = frames_and_routing(data);
        self.routing.evaluate(&frames, routing);
        if with_derivatives {
            self.routing.moment_arm_derivatives(&frames, routing);
        }
    }

    /// Copies body poses and joint axes from the last forward kinematics into the routing's
    /// frame buffers.
    fn refresh_frames(&self, data: &mut PlantData) {
        for (b, (rot, pos)) in data
            .body_rot
            .iter_mut()
            .zip(data.body_pos.iter_mut())
            .enumerate()
        {
            let pose = body_pose_at(&self.skeleton, &data.skel, b);
            *rot = pose.rot;
            *pos = pose.pos;
        }
        let frames = data
            .joint_axis
            .iter_mut()
            .zip(data.joint_origin.iter_mut())
            .zip(data.skel.o_m_i.iter().zip(&data.skel.s));
        for (j, ((axis, origin), (pose, s))) in self.skeleton.joints().iter().zip(frames) {
            // A revolute joint's world axis is the angular part of its world motion subspace
            // (the same product o_R_i · axis).
            *axis = match j.kind {
                JointKind::Revolute => s.w,
                JointKind::Prismatic => pose.rot * j.axis.into_inner(),
            };
            *origin = pose.pos;
        }
    }

    /// docs/model.md's tendon-slack-length rule for every MTU: the l_SEE0 at which, at the initial
    /// posture with stimulation `u_ref` in steady state, the static force equilibrium puts l_CE at
    /// l_CEopt (at `fit_l_ce_rel` · l_CEopt where the model sets that). Returns one value per
    /// MTU, in MTU order \[m\].
    ///
    /// # Errors
    /// An MTU whose path is too short for the rule (not longer than the CE length it asks for).
    pub fn fit_tendon_slack_lengths(&self, u_ref: f64) -> Result<Vec<f64>, PlantError> {
        self.fit_tendon_slack_lengths_of(u_ref, |_| true)
            .map(|v| v.into_iter().flatten().collect())
    }

    /// [`Plant::fit_tendon_slack_lengths`] for the MTUs `which` selects (by index); `None`
    /// for the others, which the rule is not asked about (MTUs identified from strength data).
    ///
    /// # Errors
    /// A selected MTU whose path is too short for the rule.
    pub fn fit_tendon_slack_lengths_of(
        &self,
        u_ref: f64,
        which: impl Fn(usize) -> bool,
    ) -> Result<Vec<Option<f64>>, PlantError> {
        let mut data = self.data();
        self.update_paths(&mut data, &self.q_initial, false)?;
        self.muscles
            .mtus
            .iter()
            .zip(&data.routing.l_mtu)
            .enumerate()
            .map(|(k, (m, &l_mtu))| {
                if !which(k) {
                    return Ok(None);
                }
                l_see0_for_length(
                    &self.muscles.set,
                    &self.muscles.activation,
                    m.params.f_max(),
                    m.params.l_ce_opt(),
                    l_mtu,
                    u_ref,
                    m.fit_l_ce_rel,
                )
                .map(Some)
                .map_err(|source| PlantError::Mtu {
                    mtu: m.name.clone(),
                    source,
                })
            })
            .collect()
    }

    /// The DoF each MTU belongs to: the one with its largest moment arm magnitude at neutral
    /// (for the DHM's mono-articular MTUs, the DoF it was routed over). `None` for an MTU
    /// that spans no DoF.
    #[must_use]
    pub fn mtu_primary_dofs(&self) -> Vec<Option<usize>> {
        let mut data = self.data();
        let q0 = vec![0.0; self.skeleton.nv()];
        if self.update_paths(&mut data, &q0, false).is_err() {
            return vec![None; self.routing.n_mtu()];
        }
        (0..self.routing.n_mtu())
            .map(|m| {
                let dofs = self.routing.spanned_dofs(m);
                let r = &data.routing.r_vals[self.routing.r_range(m)];
                dofs.iter()
                    .zip(r)
                    .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
                    .map(|(d, _)| *d)
            })
            .collect()
    }
}

impl Plant {
    /// The world kinematics of contact `i` from the last forward kinematics *with velocities*
    /// in `data.skel`.
    #[must_use]
    pub fn contact_kinematics(&self, data: &PlantData, i: usize) -> ContactKinematics {
        let pose = body_pose_at(&self.skeleton, &data.skel, self.contacts[i].body);
        self.contact_kinematics_in(data, i, &pose)
    }

    /// [`Plant::contact_kinematics`] with the world pose of the contact's body given (the same
    /// `body_pose_at`, computed once for the contacts that share a body).
    fn contact_kinematics_in(&self, data: &PlantData, i: usize, pose: &Pose) -> ContactKinematics {
        let c = &self.contacts[i];
        let p = pose.act_point(&c.point);
        let v_body = data.skel.v[self.skeleton.body(c.body).joint];
        ContactKinematics {
            p,
            v: v_body.point_velocity(&p),
            rotation: pose.rot,
            omega: v_body.w,
        }
    }

    /// Contact forces and their generalised forces: for every contact, its force and torque on
    /// the body (stored in `out`, one per contact) and Jᵀ·[τ; f] added to `tau` (dim n_q). Needs
    /// forward kinematics with velocities in `data.skel`. Allocates nothing.
    ///
    /// `(states, kinematics) => (out, tau += Σ Jᵀ f)`.
    ///
    /// # Panics
    /// Never for a plant with contacts built by [`Plant::from_model`] (which requires the
    /// contact law whenever there are contacts); a plant without contacts returns at once.
    pub fn add_contact_forces(
        &self,
        data: &PlantData,
        states: &[ContactState],
        out: &mut [ContactOutput],
        tau: &mut [f64],
    ) {
        let Some(params) = &self.contact_params else {
            return;
        };
        let mut pose = BodyPoses::default();
        // The contacts of one body (listed together) add their spatial forces first, and the
        // sum is projected on the body's supporting DoFs once: Jᵀ is linear in the wrench.
        let mut acc: Option<(usize, Force)> = None;
        let project = |(body, w): (usize, Force), tau: &mut [f64]| {
            for &j in self.skeleton.support(self.skeleton.body(body).joint) {
                tau[j] += data.skel.s[j].dot(&w);
            }
        };
        for (i, (state, o)) in states.iter().zip(out.iter_mut()).enumerate() {
            let kin = self.contact_kinematics_in(data, i, pose.of(self, data, i));
            *o = state.output(params, &kin);
            if !state.in_contact() {
                continue;
            }
            // The force acts at the point, the torsional torque is a couple: together the
            // spatial force (n = p × f + τ, f) in world coordinates.
            let w = Force::new(kin.p.cross(&o.force) + o.torque, o.force);
            let body = self.contacts[i].body;
            match &mut acc {
                Some((b, sum)) if *b == body => *sum += w,
                _ => {
                    if let Some(done) = acc.take() {
                        project(done, tau);
                    }
                    acc = Some((body, w));
                }
            }
        }
        if let Some(done) = acc {
            project(done, tau);
        }
    }

    /// The contacts' event functions, [`EVENTS_PER_CONTACT`] per contact in contact order
    /// (see [`ContactState::event_values`]). Needs forward kinematics with velocities.
    pub fn contact_event_values(&self, data: &PlantData, states: &[ContactState], g: &mut [f64]) {
        let Some(params) = &self.contact_params else {
            return;
        };
        let mut pose = BodyPoses::default();
        for (i, state) in states.iter().enumerate() {
            let kin = self.contact_kinematics_in(data, i, pose.of(self, data, i));
            let slot = &mut g[i * EVENTS_PER_CONTACT..(i + 1) * EVENTS_PER_CONTACT];
            state.event_values(params, &kin, slot);
        }
    }

    /// Initial contact states at the configuration in `data.skel` (forward kinematics done):
    /// stick at the current point for every contact at or below the ground, free otherwise.
    #[must_use]
    pub fn initial_contact_states(&self, data: &PlantData) -> Vec<ContactState> {
        (0..self.contacts.len())
            .map(|i| {
                let c = &self.contacts[i];
                let p = point_position_at(&self.skeleton, &data.skel, c.body, &c.point);
                if p.z <= 0.0 {
                    ContactState::stick_at(&self.contact_kinematics(data, i))
                } else {
                    ContactState::free()
                }
            })
            .collect()
    }
}

/// The frames [`Plant::refresh_frames`] left in `data`, beside the routing workspace they are
/// read into (disjoint fields of one `PlantData`).
fn frames_and_routing(data: &mut PlantData) -> (TreeFrames<'_>, &mut RoutingData) {
    (
        TreeFrames {
            body_rotation: &data.body_rot,
            body_origin: &data.body_pos,
            joint_axis: &data.joint_axis,
            joint_origin: &data.joint_origin,
        },
        &mut data.routing,
    )
}

/// The world pose of the last contact's body, so that the contacts of one body (listed
/// together, four per foot in the DHM) compose it once.
#[derive(Default)]
struct BodyPoses(Option<(usize, Pose)>);

impl BodyPoses {
    fn of(&mut self, plant: &Plant, data: &PlantData, contact: usize) -> &Pose {
        let body = plant.contacts[contact].body;
        if self.0.as_ref().is_some_and(|(b, _)| *b != body) {
            self.0 = None;
        }
        &self
            .0
            .get_or_insert_with(|| (body, body_pose_at(&plant.skeleton, &data.skel, body)))
            .1
    }
}

/// The range of one MTU's moment arm about its primary DoF over a sweep of that DoF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MomentArmRange {
    /// MTU index.
    pub mtu: usize,
    /// The DoF swept (q index): the MTU's primary DoF.
    pub dof: usize,
    /// |R| at neutral \[m\].
    pub neutral: f64,
    /// Smallest moment arm over the sweep in the sense it has at neutral, R·sign(R_neutral)
    /// \[m\]: negative where the path turns over and the MTU pulls the other way.
    pub min: f64,
    /// Largest R·sign(R_neutral) over the sweep \[m\].
    pub max: f64,
}

impl Plant {
    /// Each MTU's moment arm about its primary DoF ([`Plant::mtu_primary_dofs`]) at neutral and
    /// its range while that DoF sweeps ±`half_range` \[rad\] (`samples` points, ends included)
    /// with every other coordinate at zero, in MTU order. The sweep's values keep the sign of
    /// the neutral moment arm (R·sign(R_neutral)), so that a path which turns over (a segment
    /// shrinking through zero length, the MTU then pulling the other way) shows a negative
    /// minimum instead of hiding behind |R|.
    ///
    /// # Errors
    /// Only a dimension error, which a plant built from a model cannot produce.
    pub fn moment_arm_ranges(
        &self,
        half_range: f64,
        samples: usize,
    ) -> Result<Vec<MomentArmRange>, PlantError> {
        let mut data = self.data();
        let mut q = vec![0.0; self.skeleton.nv()];
        let primary = self.mtu_primary_dofs();
        let mut out = Vec::with_capacity(primary.len());
        let arm = |data: &PlantData, m: usize, dof: usize| {
            self.routing
                .spanned_dofs(m)
                .iter()
                .position(|&d| d == dof)
                .map_or(0.0, |k| {
                    data.routing.r_vals[self.routing.r_range(m).start + k]
                })
        };
        for (m, dof) in primary.iter().enumerate() {
            let Some(dof) = *dof else { continue };
            q.fill(0.0);
            self.update_paths(&mut data, &q, false)?;
            let signed = arm(&data, m, dof);
            let sense = if signed < 0.0 { -1.0 } else { 1.0 };
            let neutral = signed.abs();
            let (mut min, mut max) = (neutral, neutral);
            let n = samples.max(2);
            for i in 0..n {
                q[dof] = -half_range + 2.0 * half_range * i as f64 / (n - 1) as f64;
                self.update_paths(&mut data, &q, false)?;
                let r = sense * arm(&data, m, dof);
                min = min.min(r);
                max = max.max(r);
            }
            out.push(MomentArmRange {
                mtu: m,
                dof,
                neutral,
                min,
                max,
            });
        }
        Ok(out)
    }
}

/// The tree topology for routing: per body, the rotational non-base DoFs from the root down.
#[must_use]
pub fn topology(skel: &Skeleton) -> RoutingTopology {
    let joints = skel.joints();
    let ancestors = skel
        .bodies()
        .iter()
        .map(|b| {
            let mut list = Vec::new();
            let mut j = Some(b.joint);
            while let Some(i) = j {
                if joints[i].role != DofRole::Base && joints[i].kind == JointKind::Revolute {
                    list.push(i);
                }
                j = joints[i].parent;
            }
            list.reverse();
            list
        })
        .collect();
    RoutingTopology {
        ancestors,
        n_q: skel.nv(),
    }
}
