//! Building the closed loop from a model file: the plant, the controller and its concepts,
//! the state layout, the initial state with the body placed on the ground.

use super::*;

impl ClosedLoop {
    /// Builds the closed loop of a (validated) model file and returns it with its initial state
    /// (docs/model.md §4): q from `[initial_posture]` with the base placed so that the left foot is
    /// flat at its neutral pose, then lowered until the contacts' normal springs carry the
    /// weight (m g shared by all contacts: each at penetration m g / (n κ⊥), exact at rest with
    /// flat feet); every contact sticking at its initial point; γ = u_ref = ζ^u; l_CE at each
    /// MTU's static equilibrium at its initial l_MTU; velocities zero; controller states from
    /// [`Controller::initial_states`].
    ///
    /// # Errors
    /// A [`SimError`] naming what is missing or inconsistent (no `[controller]`, a DoF the
    /// controller does not know, an MTU without static equilibrium, …).
    pub fn new(model: &ModelFile, noise: Option<NoiseSpec>) -> Result<(Self, Vec<f64>), SimError> {
        Self::with_concepts(model, noise, |_| Ok(Vec::new()))
    }

    /// [`ClosedLoop::new`] with movement concepts of one's own beside those the model file
    /// names (`[controller] concepts`). `extra` receives the controller's DoF and MTU layout
    /// (find a DoF's index with [`ControlLayout::dof_index`]) and returns the concepts; they
    /// follow the file's concepts, and every DoF may have one owner only (a DoF a file's
    /// concept already owns is an error naming both). To let a concept of one's own take DoFs
    /// a built-in one would own, leave that one out of the file's list
    /// (`--set 'controller.concepts=["tip"]'`).
    ///
    /// # Errors
    /// As [`ClosedLoop::new`], and the error `extra` returns, as a [`SimError::Setup`].
    pub fn with_concepts<F>(
        model: &ModelFile,
        noise: Option<NoiseSpec>,
        extra: F,
    ) -> Result<(Self, Vec<f64>), SimError>
    where
        F: FnOnce(&ControlLayout) -> Result<Vec<Box<dyn MovementConcept>>, ControlError>,
    {
        let plant = Plant::from_model(model).map_err(SetupError::from)?;
        let spec = model.controller.as_ref().ok_or(SetupError::NoController)?;
        let skel = &plant.skeleton;
        let actuated: Vec<usize> = skel.actuated_dofs().to_vec();
        let dof_names: Vec<String> = skel.joints().iter().map(|j| j.name.clone()).collect();
        let clayout = control_layout(&plant, &actuated, &dof_names)?;
        let l_ce_opt: Vec<f64> = plant
            .muscles
            .mtus
            .iter()
            .map(|m| m.params.l_ce_opt())
            .collect();
        let d_sde = vec![plant.muscles.set.d_sde; clayout.mtu_names.len()];
        let cfg = spec
            .resolve(&clayout, &l_ce_opt, &d_sde)
            .map_err(SetupError::from)?;

        // Initial posture, base placed on the ground.
        let mut data = plant.data();
        let mut q = plant.q_initial.clone();
        place_on_ground(&plant, &mut data.skel, &mut q)?;
        let ankles = match (skel.dof_index(ANKLES[0]), skel.dof_index(ANKLES[1])) {
            (Some(l), Some(r)) => Some([l, r]),
            _ => None,
        };
        let x_com0 = com_ahead_of_ankles(&data.skel, ankles);
        // The COM offset ahead of the mean ankle position with some DoFs moved from the initial
        // posture (the base as placed there): for the squat's set-point, which follows its
        // nominal posture.
        let mut scratch = plant.data();
        let mut q_moved = q.clone();
        let mut com_offset = |moved: &[(usize, f64)]| -> f64 {
            q_moved.copy_from_slice(&q);
            for &(d, angle) in moved {
                q_moved[actuated[d]] = angle;
            }
            crate::plant::kinematics::position_pass(skel, &mut scratch.skel, &q_moved);
            com_ahead_of_ankles(&scratch.skel, ankles)
        };
        // Without ankle joints there is no model value of x_COM,0 (a stance concept then needs
        // it in the file and says so).
        let mut concepts = spec
            .concepts(
                &clayout,
                ankles.map(|_| x_com0),
                ankles.map(|_| &mut com_offset as &mut crate::model::controller::ComOffsetFn<'_>),
            )
            .map_err(SetupError::from)?;
        concepts.extend(extra(&clayout).map_err(SetupError::OwnConcepts)?);
        let full_stiffness = cfg.joint_stiffness == JointStiffness::Full;
        let controller = Controller::new(&cfg, &clayout, concepts).map_err(SetupError::from)?;
        let ideal_torques = ideal_torque_dofs(spec, &controller, &clayout.dof_names)?;

        let zeros = vec![0.0; skel.nv()];
        forward_kinematics_velocity(skel, &mut data.skel, &q, &zeros).map_err(SetupError::from)?;
        let contacts = plant.initial_contact_states(&data);
        plant
            .update_paths(&mut data, &q, false)
            .map_err(SetupError::from)?;
        let (l_ce, gamma) = initial_muscle_state(&plant, &data, &cfg.zeta_u)?;

        let layout = SimLayout::new(&dof_names, &clayout.mtu_names, controller.state_layout());
        let ws = Work::new(&plant, actuated.len(), layout.ctrl.len());
        let delayed =
            (!cfg.delays.all_zero()).then(|| DelayWork::new(&plant, &layout, &cfg.delays));
        let mut noise = noise.map(Noise::new);
        let mut noise_p = vec![0.0; l_ce.len()];
        if let Some(n) = noise.as_mut() {
            n.draw(&mut noise_p);
        }
        let n_kin = layout.q.len() + layout.qd.len();
        let mut sys = Self {
            n_contact_events: plant.contacts.len() * EVENTS_PER_CONTACT,
            plant,
            controller,
            actuated,
            ankles,
            contacts,
            noise,
            noise_p,
            data,
            ws,
            delayed,
            full_stiffness,
            ideal_torques,
            fault: None,
            x_com0,
            events: EventCounts::default(),
            scratch: vec![0.0; layout.len()],
            kin_at: vec![0.0; n_kin],
            kin_valid: false,
            forced_branches: None,
            phases: None,
            layout,
        };
        let mut x0 = vec![0.0; sys.layout.len()];
        x0[sys.layout.q.clone()].copy_from_slice(&q);
        x0[sys.layout.l_ce.clone()].copy_from_slice(&l_ce);
        x0[sys.layout.gamma.clone()].copy_from_slice(&gamma);
        sys.initial_controller_states(&mut x0)?;
        Ok((sys, x0))
    }

    /// The controller states of the initial state `x0` (their part of `x0` is written): the
    /// stages before the controller at `x0`, then the controller starts its filters at the
    /// current errors (integrals at 0).
    fn initial_controller_states(&mut self, x0: &mut [f64]) -> Result<(), SimError> {
        let mut history = History::new(x0.len(), 0, 1);
        history.reset(0.0, x0);
        self.plant_stages(0.0, x0, &history, &mut stages::Untimed)?;
        let ctrl = self.layout.ctrl.clone();
        let mut xc = vec![0.0; ctrl.len()];
        let inputs = control_inputs(
            &self.ws,
            &self.data,
            &self.layout,
            self.delayed.is_none(),
            self.full_stiffness,
            0.0,
            x0,
        );
        self.controller
            .initial_states(&inputs, &mut xc)
            .map_err(SetupError::from)?;
        x0[ctrl].copy_from_slice(&xc);
        Ok(())
    }
}

/// The controller's layout of the plant: the controlled DoFs' names and the MTUs' spans mapped
/// from q to θ indices (routing order kept, so the routing's r_vals / dr_vals are passed
/// verbatim).
///
/// # Errors
/// An MTU without a controlled primary DoF, or spanning a DoF that is not controlled.
fn control_layout(
    plant: &Plant,
    actuated: &[usize],
    dof_names: &[String],
) -> Result<ControlLayout, SimError> {
    let theta_of = |qi: usize| actuated.iter().position(|&a| a == qi);
    let mtu_names: Vec<String> = plant.muscles.mtus.iter().map(|m| m.name.clone()).collect();
    let primary = plant.mtu_primary_dofs();
    let mut mtu_dof = Vec::with_capacity(mtu_names.len());
    let mut spans = Vec::with_capacity(mtu_names.len());
    for (k, name) in mtu_names.iter().enumerate() {
        let p = primary[k]
            .and_then(theta_of)
            .ok_or_else(|| SetupError::MtuWithoutDof(name.clone()))?;
        mtu_dof.push(p);
        let s = plant
            .routing
            .spanned_dofs(k)
            .iter()
            .map(|&qi| {
                theta_of(qi).ok_or_else(|| {
                    SimError::from(SetupError::MtuOnUnactuatedDof {
                        mtu: name.clone(),
                        dof: dof_names[qi].clone(),
                    })
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        spans.push(s);
    }
    Ok(ControlLayout {
        dof_names: actuated.iter().map(|&i| dof_names[i].clone()).collect(),
        mtu_names,
        mtu_dof,
        mtu_spans: spans,
    })
}

/// x_COM − mean ankle x \[m\] of the kinematics in `data` (the COM's x without ankles).
fn com_ahead_of_ankles(data: &Data, ankles: Option<[usize; 2]>) -> f64 {
    let com = com_of(data);
    let x_ankle = ankles.map_or(0.0, |[l, r]| {
        0.5 * (data.o_m_i[l].pos.x + data.o_m_i[r].pos.x)
    });
    com[0] - x_ankle
}

/// The controlled DoFs whose generalised force carries τ^des with `actuation =
/// "ideal-torques"`: all the torque concepts' DoFs, or the named ones; empty with the muscles.
///
/// # Errors
/// `ideal_torque_dofs` without ideal torques, or a name that is not a torque concept's DoF.
fn ideal_torque_dofs(
    spec: &crate::model::controller::ControllerSpec,
    controller: &Controller,
    theta_names: &[String],
) -> Result<Vec<usize>, SimError> {
    let owned = controller.torque_dofs();
    match (spec.actuation, &spec.ideal_torque_dofs) {
        (ActuationSpec::Muscles, None) => Ok(Vec::new()),
        (ActuationSpec::Muscles, Some(_)) => {
            Err(SetupError::IdealTorqueDofsWithoutIdealTorques.into())
        }
        (ActuationSpec::IdealTorques, None) => Ok(owned.to_vec()),
        (ActuationSpec::IdealTorques, Some(names)) => {
            let mut dofs = Vec::with_capacity(names.len());
            for n in names {
                let d = theta_names
                    .iter()
                    .position(|t| t == n)
                    .filter(|d| owned.contains(d))
                    .ok_or_else(|| {
                        let owned: Vec<&str> =
                            owned.iter().map(|&d| theta_names[d].as_str()).collect();
                        SimError::from(SetupError::NotATorqueDof {
                            dof: n.clone(),
                            owned: owned.join(", "),
                        })
                    })?;
                if !dofs.contains(&d) {
                    dofs.push(d);
                }
            }
            Ok(dofs)
        }
    }
}

/// The MTUs' initial state (l_CE, γ): γ = u_ref = ζ^u (clamped to [0, 1]) and l_CE at the
/// static equilibrium at the initial l_MTU in `data.routing`.
///
/// # Errors
/// An MTU without a static equilibrium.
fn initial_muscle_state(
    plant: &Plant,
    data: &PlantData,
    zeta_u: &[f64],
) -> Result<(Vec<f64>, Vec<f64>), SimError> {
    let m = plant.muscles.mtus.len();
    let mut l_ce = vec![0.0; m];
    let mut gamma = vec![0.0; m];
    for (k, mtu) in plant.muscles.mtus.iter().enumerate() {
        let g = zeta_u[k].clamp(0.0, 1.0);
        gamma[k] = g;
        l_ce[k] = mtu
            .params
            .static_equilibrium(&plant.muscles.activation, data.routing.l_mtu[k], g)
            .map_err(|error| SetupError::Equilibrium {
                mtu: mtu.name.clone(),
                error,
            })?;
    }
    Ok((l_ce, gamma))
}

/// Places the base so that the reference foot is flat at its neutral pose, then lowers it by
/// the static penetration m g / (n κ⊥) below the lowest contact point.
pub(super) fn place_on_ground(
    plant: &Plant,
    data: &mut Data,
    q: &mut [f64],
) -> Result<(), SimError> {
    let skel = &plant.skeleton;
    let Some(base) = skel.free_base() else {
        return Ok(());
    };
    let setup = |e: crate::plant::SkeletonError| SimError::from(SetupError::from(e));
    if let Ok(foot) = skel.body_by_name(FOOT_REFERENCE) {
        let zero = vec![0.0; skel.nv()];
        crate::plant::kinematics::forward_kinematics(skel, data, &zero).map_err(setup)?;
        let neutral = body_pose_at(skel, data, foot);
        place_base(skel, data, q, foot, &neutral).map_err(setup)?;
    } else {
        // No reference foot: the base stays as given; the contacts are lowered from there.
        crate::plant::kinematics::forward_kinematics(skel, data, q).map_err(setup)?;
    }
    let Some(params) = plant.contact_params else {
        return Ok(());
    };
    if plant.contacts.is_empty() {
        return Ok(());
    }
    let z_min = plant
        .contacts
        .iter()
        .map(|c| body_pose_at(skel, data, c.body).act_point(&c.point).z)
        .fold(f64::INFINITY, f64::min);
    let weight = skel.total_mass() * skel.gravity().norm();
    let penetration = weight / (plant.contacts.len() as f64 * params.kappa_n);
    q[base.dofs[2]] -= z_min + penetration;
    crate::plant::kinematics::forward_kinematics(skel, data, q).map_err(setup)?;
    Ok(())
}
