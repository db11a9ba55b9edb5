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
        let nq = skel.nv();
        let actuated: Vec<usize> = skel.actuated_dofs().to_vec();
        let dof_names: Vec<String> = skel.joints().iter().map(|j| j.name.clone()).collect();
        let theta_names: Vec<String> = actuated.iter().map(|&i| dof_names[i].clone()).collect();
        let mtu_names: Vec<String> = plant.muscles.mtus.iter().map(|m| m.name.clone()).collect();
        let theta_of = |qi: usize| actuated.iter().position(|&a| a == qi);

        // Control layout: the MTUs' spans mapped from q to θ indices (routing order kept, so
        // the routing's r_vals / dr_vals are passed verbatim).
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
        let clayout = ControlLayout {
            dof_names: theta_names.clone(),
            mtu_names: mtu_names.clone(),
            mtu_dof,
            mtu_spans: spans,
        };
        let l_ce_opt: Vec<f64> = plant
            .muscles
            .mtus
            .iter()
            .map(|m| m.params.l_ce_opt())
            .collect();
        let d_sde = vec![plant.muscles.set.d_sde; mtu_names.len()];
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
        let com = com_of(&data.skel);
        let x_ankle = ankles.map_or(0.0, |[l, r]| {
            0.5 * (data.skel.o_m_i[l].pos.x + data.skel.o_m_i[r].pos.x)
        });
        let x_com0 = com[0] - x_ankle;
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
            let c = com_of(&scratch.skel);
            let x_a = ankles.map_or(0.0, |[l, r]| {
                0.5 * (scratch.skel.o_m_i[l].pos.x + scratch.skel.o_m_i[r].pos.x)
            });
            c[0] - x_a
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
        let delays_zero = cfg.delays.all_zero();
        let mut distinct: Vec<f64> = Vec::new();
        for &d in cfg.delays.lambda.iter().chain(&cfg.delays.tau) {
            if d > 0.0 && !distinct.contains(&d) {
                distinct.push(d);
            }
        }
        let controller = Controller::new(&cfg, &clayout, concepts).map_err(SetupError::from)?;
        let ideal_torques = match (spec.actuation, &spec.ideal_torque_dofs) {
            (ActuationSpec::Muscles, None) => Vec::new(),
            (ActuationSpec::Muscles, Some(_)) => {
                return Err(SetupError::IdealTorqueDofsWithoutIdealTorques.into());
            }
            (ActuationSpec::IdealTorques, None) => controller.torque_dofs().to_vec(),
            (ActuationSpec::IdealTorques, Some(names)) => {
                let mut dofs = Vec::with_capacity(names.len());
                for n in names {
                    let d = theta_names
                        .iter()
                        .position(|t| t == n)
                        .filter(|d| controller.torque_dofs().contains(d))
                        .ok_or_else(|| {
                            let owned: Vec<&str> = controller
                                .torque_dofs()
                                .iter()
                                .map(|&d| theta_names[d].as_str())
                                .collect();
                            SimError::from(SetupError::NotATorqueDof {
                                dof: n.clone(),
                                owned: owned.join(", "),
                            })
                        })?;
                    if !dofs.contains(&d) {
                        dofs.push(d);
                    }
                }
                dofs
            }
        };

        let zeros = vec![0.0; nq];
        forward_kinematics_velocity(skel, &mut data.skel, &q, &zeros).map_err(SetupError::from)?;
        let contacts = plant.initial_contact_states(&data);
        plant
            .update_paths(&mut data, &q, false)
            .map_err(SetupError::from)?;
        let m = mtu_names.len();
        let mut l_ce = vec![0.0; m];
        let mut gamma = vec![0.0; m];
        for k in 0..m {
            let g = cfg.zeta_u[k].clamp(0.0, 1.0);
            gamma[k] = g;
            l_ce[k] = plant.muscles.mtus[k]
                .params
                .static_equilibrium(&plant.muscles.activation, data.routing.l_mtu[k], g)
                .map_err(|e| SetupError::Equilibrium {
                    mtu: mtu_names[k].clone(),
                    message: e.to_string(),
                })?;
        }

        let n_ctrl = controller.state_layout().len();
        let ctrl_names: Vec<String> = controller.state_layout().names().to_vec();
        let layout = SimLayout::new(&dof_names, &mtu_names, &ctrl_names);
        let n_kin = layout.q.len() + layout.qd.len();
        let n_theta = actuated.len();
        let nc = plant.contacts.len();
        let ws = Work {
            l_ce_dot: vec![0.0; m],
            f_mtu: vec![0.0; m],
            df_mtu: vec![0.0; m],
            df_see: vec![0.0; m],
            activity: vec![0.0; m],
            branch: vec![Branch::Concentric; m],
            tau_q: vec![0.0; nq],
            tau_mtu_q: vec![0.0; nq],
            tau_mtu: vec![0.0; n_theta],
            theta: vec![0.0; n_theta],
            theta_dot: vec![0.0; n_theta],
            theta_tau: vec![0.0; n_theta],
            l_ce_s: vec![0.0; m],
            l_ce_dot_s: vec![0.0; m],
            l_ce_theta: vec![0.0; m],
            tau_mtu_s: vec![0.0; n_theta],
            u: vec![0.0; m],
            u_noise: vec![0.0; m],
            ctrl_dot: vec![0.0; n_ctrl],
            contact_out: vec![ContactOutput::default(); nc],
            x_com: [0.0; 3],
            x_ankle: [0.0; 2],
        };
        let delayed = (!delays_zero).then(|| DelayWork {
            y: vec![0.0; layout.len()],
            data: plant.data(),
            l_ce_dot: vec![0.0; m],
            tau_q: vec![0.0; nq],
            f: vec![0.0; m],
            distinct,
        });
        let mut noise = noise.map(Noise::new);
        let mut noise_p = vec![0.0; m];
        if let Some(n) = noise.as_mut() {
            n.draw(&mut noise_p);
        }
        let mut sys = Self {
            n_contact_events: nc * EVENTS_PER_CONTACT,
            plant,
            controller,
            layout,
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
            scratch: Vec::new(),
            kin_at: vec![0.0; n_kin],
            kin_valid: false,
            forced_branches: None,
            phases: None,
        };
        sys.scratch = vec![0.0; sys.layout.len()];
        let mut x0 = vec![0.0; sys.layout.len()];
        x0[sys.layout.q.clone()].copy_from_slice(&q);
        x0[sys.layout.l_ce.clone()].copy_from_slice(&l_ce);
        x0[sys.layout.gamma.clone()].copy_from_slice(&gamma);
        // Controller states: sense at the initial state, then let the controller start its
        // filters at the current errors (integrals at 0).
        let mut history = History::new(x0.len(), 0, 1);
        history.reset(0.0, &x0);
        sys.sense(0.0, &x0, &history)?;
        let ctrl = sys.layout.ctrl.clone();
        let mut xc = vec![0.0; ctrl.len()];
        let inputs = control_inputs(
            &sys.ws,
            &sys.data,
            &sys.layout,
            sys.delayed.is_none(),
            full_stiffness,
            0.0,
            &x0,
        );
        sys.controller
            .initial_states(&inputs, &mut xc)
            .map_err(SetupError::from)?;
        x0[ctrl].copy_from_slice(&xc);
        Ok((sys, x0))
    }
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
