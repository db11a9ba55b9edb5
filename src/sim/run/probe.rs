//! The run's fixed geometry: what the recorder reads of the pelvis, the hips and the
//! contacts, the fall detector, and the state reported with an integration failure.

use super::super::SimError;
use super::super::system::ClosedLoop;
use super::channels::{Sample, Source};
use super::{FallCause, StateAtFailure};
use crate::ode::{Integrator, OdeError};

/// Fixed geometry the recorder and the fall detector need.
pub(super) struct Probe {
    pub(super) pelvis_joint: usize,
    pub(super) hip_joints: Vec<usize>,
    pub(super) contact_start: Vec<nalgebra::Vector2<f64>>,
    /// Per non-foot body: the joints whose centres bound it (own and children's), and its
    /// joint (for the COM).
    bodies: Vec<(String, usize, Vec<usize>)>,
    z0_pelvis: f64,
}

impl Probe {
    /// The geometry of `sys` at its initial state.
    pub(super) fn new(sys: &ClosedLoop) -> Self {
        let skel = &sys.plant.skeleton;
        let data = &sys.plant_data().skel;
        let base = skel.free_base();
        let pelvis_joint = base.map_or(0, |b| b.dofs[5]);
        let hip_joints = ["Hp_FE_l", "Hp_FE_r"]
            .iter()
            .filter_map(|n| skel.dof_index(n))
            .collect();
        let contact_start = (0..sys.plant.contacts.len())
            .map(|c| sys.plant.contact_kinematics(sys.plant_data(), c).p.xy())
            .collect();
        let feet: Vec<usize> = sys.plant.contacts.iter().map(|c| c.body).collect();
        let bodies = skel
            .bodies()
            .iter()
            .enumerate()
            .filter(|(b, _)| !feet.contains(b))
            .map(|(_, body)| {
                let mut joints = vec![body.joint];
                joints.extend_from_slice(skel.children(body.joint));
                (body.name.clone(), body.joint, joints)
            })
            .collect();
        Self {
            pelvis_joint,
            hip_joints,
            contact_start,
            bodies,
            z0_pelvis: data.o_m_i[pelvis_joint].pos.z,
        }
    }

    /// The integrator's error `e`, with where the body was at the last step it accepted:
    /// the pelvis's drop and the COM's antero-posterior error, and the contact transitions
    /// since the last output sample (`since`: its time and the count then) — a run that stalls
    /// on a cascade of contact events says so (the run has ended, so the buffer allocated here
    /// costs nothing that matters).
    pub(super) fn at_failure<I: Integrator>(
        &self,
        sys: &mut ClosedLoop,
        integ: &I,
        e: OdeError,
        since: (f64, u64),
    ) -> SimError {
        let mut y = vec![0.0; integ.dim()];
        let Ok(t) = integ.last_accepted(&mut y) else {
            return SimError::Ode(e);
        };
        if sys.observe(t, &y, integ.history()).is_err() {
            return SimError::Ode(e);
        }
        let z = sys.plant_data().skel.o_m_i[self.pelvis_joint].pos.z;
        let com_err = Sample::new(sys, self, t, &y, &[]).value(Source::ComErr);
        let (t_out, before) = since;
        let all = sys.contact_transitions();
        let state = StateAtFailure {
            pelvis_drop: self.z0_pelvis - z,
            com_err,
            transitions: (all > before).then_some((all - before, t_out, all)),
        };
        SimError::OdeDuringRun { t, error: e, state }
    }

    /// What fell, if anything: the pelvis more than `drop` below its start, or a body
    /// without a contact point at or below the ground.
    pub(super) fn fall(&self, sys: &ClosedLoop, drop: f64) -> Option<FallCause> {
        let data = &sys.plant_data().skel;
        let z = data.o_m_i[self.pelvis_joint].pos.z;
        if z < self.z0_pelvis - drop {
            return Some(FallCause::PelvisDrop {
                drop: self.z0_pelvis - z,
                limit: drop,
            });
        }
        for (name, joint, joints) in &self.bodies {
            let com_z = data.o_inertia[*joint].com.z;
            let low = joints
                .iter()
                .map(|&j| data.o_m_i[j].pos.z)
                .fold(com_z, f64::min);
            if low <= 0.0 {
                return Some(FallCause::BodyOnGround {
                    body: name.clone(),
                    z: low,
                });
            }
        }
        None
    }
}
