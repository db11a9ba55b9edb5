//! Building a [`Plant`] from a model file: names resolved to indices, the file's
//! neutral-posture path coordinates turned into body-frame coordinates, the passive constants
//! given to the DoFs that have limits or bushings, the initial posture. The plant owns its
//! parameter types and knows no file format; this is where the two meet.

use nalgebra::Vector3;

use super::ModelFile;
use crate::plant::assembly::{Plant, PlantError, topology};
use crate::plant::kinematics::{body_pose_at, forward_kinematics};
use crate::plant::muscle::MuscleSet;
use crate::plant::passive::{DofLimits, PassiveParams};
use crate::plant::routing::{PathPoint, RingAxes, Routing};
use crate::plant::skeleton::{Data, DofRole, JointKind};

impl Plant {
    /// Builds the plant of a model file (which [`ModelFile::load`] has validated).
    ///
    /// # Errors
    /// A [`PlantError`] if the file is inconsistent in a way validation does not catch.
    pub fn from_model(file: &ModelFile) -> Result<Self, PlantError> {
        let skeleton = file.skeleton()?;
        let muscles = MuscleSet::from_specs(&file.muscle_model, &file.mtu)?;
        let mut data = Data::new(&skeleton);

        // Neutral posture: body frames and path points in world coordinates.
        let q0 = vec![0.0; skeleton.nv()];
        forward_kinematics(&skeleton, &mut data, &q0)?;
        let mut paths = Vec::with_capacity(file.mtu.len());
        for m in &file.mtu {
            let mut path = Vec::with_capacity(m.path.len());
            for p in &m.path {
                let body = skeleton.body_by_name(&p.body)?;
                let pose = body_pose_at(&skeleton, &data, body);
                let at = Vector3::from(p.at);
                path.push(PathPoint {
                    body,
                    local: pose.rot.transpose() * (at - pose.pos),
                    ring: p.ellipse.map(|e| RingAxes {
                        a: pose.rot.transpose() * Vector3::from(e.a),
                        b: pose.rot.transpose() * Vector3::from(e.b),
                    }),
                });
            }
            paths.push(path);
        }
        let routing = Routing::new(&paths, &topology(&skeleton))?;

        let passive = match &file.passive {
            Some(spec) => {
                let dofs: Vec<DofLimits<'_>> = skeleton
                    .joints()
                    .iter()
                    .enumerate()
                    .filter(|(_, j)| j.role != DofRole::Base)
                    .map(|(i, j)| DofLimits {
                        name: &j.name,
                        q_index: i,
                        lower: j.limits[0].is_finite().then_some(j.limits[0]),
                        upper: j.limits[1].is_finite().then_some(j.limits[1]),
                        bushing: j.kind == JointKind::Revolute,
                    })
                    .collect();
                PassiveParams::new(spec, &dofs)
            }
            None => PassiveParams::default(),
        };

        let mut q_initial = q0;
        for (name, deg) in &file.initial_posture {
            let i = skeleton.dof(name)?;
            q_initial[i] = match skeleton.joints()[i].kind {
                JointKind::Revolute => deg.to_radians(),
                JointKind::Prismatic => *deg,
            };
        }
        Ok(Self {
            contacts: file.contacts(&skeleton),
            contact_params: file.contact_model,
            skeleton,
            muscles,
            routing,
            passive,
            q_initial,
        })
    }
}
