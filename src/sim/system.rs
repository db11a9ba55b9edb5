//! The closed loop: plant + controller as one ODE system ([`ClosedLoop`]), with its initial state
//! and its events.
//!
//! One right-hand-side evaluation reads top to bottom like the data flow of the design
//! (`(t, x) => ẋ`), each stage one call:
//!
//! ```text
//! (q, q̇)                      => body poses and velocities, l_MTU, R (, ∂R/∂θ)     kinematics, (8)
//! (R, q̇)                      => l̇_MTU = R q̇
//! (l_CE, l_MTU, l̇_MTU, γ)     => a, l̇_CE, f_MTU, ∂f/∂l_CE, k_SEE                  (57), (5), (4)
//! (R, f_MTU)                  => τ_MTU = −Rᵀ f                                     (9)
//! (q, q̇, contact states)      => τ_lmt + τ_bsh, contact forces Jᵀf                 (61–67)
//! (θ, θ̇, l_CE, l̇_CE, τ_MTU, x_COM; delays) => u, ż                              (14)
//! (u, p^rnd)                  => u^noise = (1 + p) u                               (44)
//! (u^noise, γ)                => γ̇ = M_H (u^noise − γ)                             (56)
//! (q, q̇, T)                   => q̈ (ABA)                                           (1)
//! ```
//!
//! The state is x = [q, q̇, l_CE, γ, z] ([`SimLayout`]); the discrete state (contact phases and
//! stick anchors, the current noise sample) lives in [`ClosedLoop`] and changes only in
//! [`OdeSystem::on_event`]. Events: per contact its three transition functions (falling), per
//! limited DoF its two limit functions (both ways; they only restart the integrator, as the
//! limit torque's stiffness switches on there), and the noise redraw as a time event every
//! period. Nothing is allocated after construction.

use std::borrow::Cow;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::layout::SimLayout;
use super::{SetupError, SimError, Stage};
use crate::control::concepts::MovementConcept;
use crate::control::{ControlError, ControlInputs, ControlLayout, Controller, JointStiffness};
use crate::model::ModelFile;
use crate::model::controller::ActuationSpec;
use crate::ode::{Direction, Event, EventAction, History, OdeSystem, StepAction};
use crate::plant::assembly::{Plant, PlantData};
use crate::plant::contact::{ContactOutput, ContactState, EVENTS_PER_CONTACT};
use crate::plant::dynamics::aba_at;
use crate::plant::kinematics::{body_pose_at, forward_kinematics_velocity, place_base};
use crate::plant::muscle::Branch;
use crate::plant::skeleton::Data;

/// The stimulation noise of Sect. 3.3, (44): u^noise = (1 + p_k) u, p_k uniform in
/// (−amplitude, amplitude], redrawn by `redraw` from a seeded ChaCha8 stream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseSpec {
    /// Half-width of the uniform distribution (0.5 in the paper).
    pub amplitude: f64,
    /// When the factors are redrawn.
    pub redraw: NoiseRedraw,
    /// Seed of the random stream.
    pub seed: u64,
}

/// When the noise factors of (44) are redrawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NoiseRedraw {
    /// Every `period` seconds of simulated time, as time events: the integrator ends a step on
    /// each redraw and restarts there (docs/model.md §4's reading of the paper's "100 Hz": 10 ms).
    Period(f64),
    /// After every `every`-th accepted integration step: the paper's own rule ("at every tenth
    /// full integration time-step", Sect. 3.3). With `restart` the integrator starts afresh at
    /// each redraw, as at every other jump in the right-hand side; a restarted Adams method
    /// begins with short steps, so ten steps span less than ten times h_max and the redraws
    /// come faster than the 100 Hz the paper equates them with. Without `restart` the method
    /// carries its difference table across the jump and its error control shortens the steps
    /// so far that the next redraw comes sooner still: the redraws feed on themselves. Either
    /// way the rate depends on the solver and its tolerances.
    Steps {
        /// Accepted steps between two redraws.
        every: u32,
        /// Whether the integrator restarts at each redraw.
        restart: bool,
    },
}

/// The power of each force element on the multibody system \[W\]
/// ([`ClosedLoop::element_powers`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ElementPowers {
    /// The muscles' τ_MTU (or the ideal torques that replace it): q̇ᵀ τ_act.
    pub actuation: f64,
    /// The joint limits and bushings: q̇ᵀ (τ_lmt + τ_bsh).
    pub passive: f64,
    /// The contacts: q̇ᵀ Σ Jᵀ f.
    pub contact: f64,
}

/// What the events of a run were, counted by the closed loop as it handles them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EventCounts {
    /// Contact events: a contact's transition function crossed zero (touch-down, lift-off,
    /// stick → slip, slip → stick).
    pub contact: u64,
    /// Joint-limit events: a DoF entered or left its limit range (restarts only).
    pub joint_limit: u64,
    /// Noise redraws of (44): time events ([`NoiseRedraw::Period`]) or step events
    /// ([`NoiseRedraw::Steps`]).
    pub noise: u64,
    /// Contact events that changed a contact's phase or anchor (a subset of `contact`).
    pub contact_transitions: u64,
}

/// Where the wall time of a run went, measured by the closed loop when asked to
/// ([`ClosedLoop::time_phases`]; `synmove bench --phases`). The integrator's own work (its
/// step, interpolation and event location, less the event functions) is the run's wall time
/// less these parts.
///
/// Each timed call reads the clock two to four times (tens of ns each), so a timed run is a
/// little slower than an untimed one; it computes the same trace bit for bit.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PhaseTimes {
    /// Right-hand sides the integrator asked for.
    pub rhs_calls: u64,
    /// Their wall time \[s\], all three stages.
    pub rhs_s: f64,
    /// Of `rhs_s`: the plant's forces (kinematics, paths, MTU laws, contacts) \[s\].
    pub plant_forces_s: f64,
    /// Of `rhs_s`: the controller \[s\].
    pub controller_s: f64,
    /// Of `rhs_s`: the plant's rates (activation, ABA) \[s\].
    pub plant_rates_s: f64,
    /// Evaluations of the event functions.
    pub event_calls: u64,
    /// Their wall time \[s\].
    pub events_s: f64,
    /// Output samples: the recorder's evaluation at each output time and the reading of its
    /// channels.
    pub recorder_calls: u64,
    /// Their wall time \[s\].
    pub recorder_s: f64,
}

impl EventCounts {
    /// Every event handled: state events (contact and joint-limit) and noise redraws.
    #[must_use]
    pub fn total(&self) -> u64 {
        self.contact + self.joint_limit + self.noise
    }
}

#[derive(Debug, Clone)]
struct Noise {
    spec: NoiseSpec,
    rng: ChaCha8Rng,
    /// Index of the current sample (with a period: the sample drawn at t = index · period).
    index: u64,
    /// Accepted steps since the last redraw ([`NoiseRedraw::Steps`]).
    steps: u32,
}

impl Noise {
    fn new(spec: NoiseSpec) -> Self {
        Self {
            spec,
            rng: ChaCha8Rng::seed_from_u64(spec.seed),
            index: 0,
            steps: 0,
        }
    }
    fn draw(&mut self, p: &mut [f64]) {
        for x in p.iter_mut() {
            // random() is in [0, 1), so a − 2a·r is in (−a, a].
            let r: f64 = self.rng.random();
            *x = self.spec.amplitude * (1.0 - 2.0 * r);
        }
    }
}

/// Per-evaluation buffers, all sized at construction.
#[derive(Debug, Clone)]
struct Work {
    l_ce_dot: Vec<f64>,
    f_mtu: Vec<f64>,
    df_mtu: Vec<f64>,
    df_see: Vec<f64>,
    activity: Vec<f64>,
    /// Each MTU's force–velocity branch in the last evaluation.
    branch: Vec<Branch>,
    /// Generalised forces T (n_q).
    tau_q: Vec<f64>,
    /// τ_MTU on all q (n_q).
    tau_mtu_q: Vec<f64>,
    /// τ_MTU on the controlled DoFs (n_θ).
    tau_mtu: Vec<f64>,
    theta: Vec<f64>,
    theta_dot: Vec<f64>,
    theta_tau: Vec<f64>,
    l_ce_s: Vec<f64>,
    l_ce_dot_s: Vec<f64>,
    l_ce_theta: Vec<f64>,
    tau_mtu_s: Vec<f64>,
    u: Vec<f64>,
    u_noise: Vec<f64>,
    ctrl_dot: Vec<f64>,
    contact_out: Vec<ContactOutput>,
    x_com: [f64; 3],
    x_ankle: [f64; 2],
}

/// The workspace for signals read at a delayed time: the delayed state and a second plant
/// workspace to evaluate l̇_CE and τ_MTU there.
#[derive(Debug, Clone)]
struct DelayWork {
    y: Vec<f64>,
    data: PlantData,
    l_ce_dot: Vec<f64>,
    tau_q: Vec<f64>,
    f: Vec<f64>,
    /// The distinct non-zero delays of l̇_CE (δ_λ) and τ_MTU (δ_τ).
    distinct: Vec<f64>,
}

/// The closed loop of plant, controller and stimulation noise as an [`OdeSystem`].
#[derive(Debug)]
pub struct ClosedLoop {
    /// The musculo-skeletal model.
    pub plant: Plant,
    /// The hierarchical controller.
    pub controller: Controller,
    layout: SimLayout,
    /// q index of controlled DoF j.
    actuated: Vec<usize>,
    /// q indices of the left and right ankle FE joints (their joint centres give x_An), when
    /// the model has them (the stance concepts need them; generated bodies may not).
    ankles: Option<[usize; 2]>,
    contacts: Vec<ContactState>,
    noise: Option<Noise>,
    noise_p: Vec<f64>,
    data: PlantData,
    ws: Work,
    delayed: Option<DelayWork>,
    full_stiffness: bool,
    /// `[controller] actuation = "ideal-torques"`: the controlled DoFs (torque-concept DoFs)
    /// whose generalised force carries τ^des in place of τ_MTU; empty with the muscles.
    ideal_torques: Vec<usize>,
    n_contact_events: usize,
    fault: Option<SimError>,
    x_com0: f64,
    events: EventCounts,
    scratch: Vec<f64>,
    /// The (q, q̇) whose forward kinematics `data.skel` holds, when `kin_valid`: the event
    /// functions of a step are evaluated at the state of its last right-hand side (DE's final
    /// evaluation of the corrected y), so they reuse its kinematics instead of recomputing
    /// them. Only [`ClosedLoop::kinematics`] writes poses and velocities into `data.skel`;
    /// ABA leaves them untouched.
    kin_at: Vec<f64>,
    kin_valid: bool,
    /// Per MTU, the force–velocity branch every evaluation uses instead of the one the sign of
    /// l̇_CE picks ([`ClosedLoop::force_branches`]); `None` in every simulation.
    forced_branches: Option<Vec<Branch>>,
    /// Where the wall time goes, when asked for ([`ClosedLoop::time_phases`]).
    phases: Option<PhaseTimes>,
}

/// Names the closed loop needs in the model.
const ANKLES: [&str; 2] = ["An_FE_l", "An_FE_r"];
const FOOT_REFERENCE: &str = "foot_l";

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

    /// The named state layout.
    #[must_use]
    pub fn layout(&self) -> &SimLayout {
        &self.layout
    }

    /// The plant workspace of the last evaluation (kinematics, paths).
    #[must_use]
    pub fn plant_data(&self) -> &PlantData {
        &self.data
    }

    /// The power of each force element on the multibody system at the last evaluation
    /// ([`observe`](Self::observe) or the integrator's), at the state `y` it was made at: the
    /// actuation (τ_MTU, or τ^des on the DoFs ideal torques replace), the joint limits and
    /// bushings, and the contacts (Σ Jᵀf, the rest of the generalised force T). Gravity is
    /// left out: its work is the change of the potential energy. With the kinetic and
    /// potential energy ([`mechanical_energy`](Self::mechanical_energy)) this closes the
    /// energy balance d(T + V)/dt = q̇ᵀ T of Eq. (1). Allocates nothing.
    #[must_use]
    pub fn element_powers(&self, y: &[f64]) -> ElementPowers {
        let l = &self.layout;
        let (q, qd) = (&y[l.q.clone()], &y[l.qd.clone()]);
        let ws = &self.ws;
        let dot = |a: &[f64]| a.iter().zip(qd).map(|(t, v)| t * v).sum::<f64>();
        let mut actuation = dot(&ws.tau_mtu_q);
        if !self.ideal_torques.is_empty() {
            let tau_des = &self.controller.signals().tau_des;
            for &d in &self.ideal_torques {
                let qi = self.actuated[d];
                actuation += (tau_des[d] - ws.tau_mtu_q[qi]) * qd[qi];
            }
        }
        let passive = self.plant.passive.power(q, qd);
        ElementPowers {
            actuation,
            passive,
            contact: dot(&ws.tau_q) - actuation - passive,
        }
    }

    /// The kinetic and the gravitational potential energy (T, V) \[J\] of the kinematics of
    /// the last evaluation (V = −Σ m g·c, zero at the ground's height). Allocates nothing.
    #[must_use]
    pub fn mechanical_energy(&self) -> (f64, f64) {
        let data = &self.data.skel;
        let g = self.plant.skeleton.gravity();
        let kinetic = data
            .o_inertia
            .iter()
            .zip(&data.v)
            .filter(|(i, _)| !i.is_massless())
            .map(|(i, v)| i.kinetic_energy(v))
            .sum();
        let potential = data.o_inertia.iter().map(|i| -i.mass * g.dot(&i.com)).sum();
        (kinetic, potential)
    }

    /// The q indices of the controlled DoFs, in the controller's order.
    #[must_use]
    pub fn actuated(&self) -> &[usize] {
        &self.actuated
    }

    /// The contact states.
    #[must_use]
    pub fn contacts(&self) -> &[ContactState] {
        &self.contacts
    }

    /// The contact forces of the last evaluation, one per contact.
    #[must_use]
    pub fn contact_outputs(&self) -> &[ContactOutput] {
        &self.ws.contact_out
    }

    /// The number of contact transitions handled so far.
    #[must_use]
    pub fn contact_transitions(&self) -> u64 {
        self.events.contact_transitions
    }

    /// The events handled so far, by kind.
    #[must_use]
    pub fn event_counts(&self) -> EventCounts {
        self.events
    }

    /// x_COM,0 \[m\]: the model's COM offset ahead of the mean ankle x at the initial posture
    /// (ahead of x = 0 for a model without the ankle joints `An_FE_l`, `An_FE_r`).
    #[must_use]
    pub fn x_com0(&self) -> f64 {
        self.x_com0
    }

    /// The offset x_COM,0 \[m\] of the COM set-point ahead of the mean ankle position at time
    /// t that the controller's concepts use (the squat's follows its nominal posture; a file's
    /// `[controller.tip] x_com0` overrides the model's), else the model's [`x_com0`](Self::x_com0).
    #[must_use]
    pub fn x_com_offset(&self, t: f64) -> f64 {
        self.controller.x_com_offset(t).unwrap_or(self.x_com0)
    }

    /// The last evaluation's per-MTU values: l̇_CE \[m/s\], f_MTU \[N\], activity a, u before
    /// and after the noise (44), and the quasi-static stiffnesses of the CE side and the tendon.
    #[must_use]
    pub fn mtu_values(&self) -> MtuValues<'_> {
        MtuValues {
            l_ce_dot: &self.ws.l_ce_dot,
            f_mtu: &self.ws.f_mtu,
            activity: &self.ws.activity,
            u: &self.ws.u,
            u_noise: &self.ws.u_noise,
            df_mtu_dl_ce: &self.ws.df_mtu,
            df_see_dl_see: &self.ws.df_see,
        }
    }

    /// The muscles' isometric torque reach on each controlled DoF at the state `y`: with every
    /// CE held at its length in `y`, the least and the greatest τ_MTU = −Rᵀ f \[N m\] the MTUs
    /// spanning the DoF can make, each MTU at the steady-state activity of u = 0 or of u = 1,
    /// whichever bounds it, f = a F_max F_isom(l_CE) + F_PEE(l_CE). It tells whether a
    /// concept's τ^des is within the muscles' reach there (a τ^des outside it cannot be met
    /// by any stimulation; the τ-integral then winds up). Moment arms are those of the last
    /// evaluation (call [`observe`](Self::observe) at `y` first); `out` gets one (least,
    /// greatest) pair per controlled DoF. The SDE, the CE's velocity and the activation's lag
    /// are left out: it is a static bound, not a prediction.
    ///
    /// # Errors
    /// [`SimError::Setup`] when `y` or `out` has the wrong length.
    pub fn torque_reach(&self, y: &[f64], out: &mut [(f64, f64)]) -> Result<(), SimError> {
        let l = &self.layout;
        if y.len() != l.len() || out.len() != self.actuated.len() {
            let (what, got, want) = if y.len() == l.len() {
                ("torque reach: DoFs", out.len(), self.actuated.len())
            } else {
                ("torque reach: state", y.len(), l.len())
            };
            return Err(SetupError::Length { what, got, want }.into());
        }
        out.fill((0.0, 0.0));
        let act = &self.plant.muscles.activation;
        let routing = &self.plant.routing;
        let r_vals = &self.data.routing.r_vals;
        for (k, m) in self.plant.muscles.mtus.iter().enumerate() {
            let p = &m.params;
            let l_ce = y[l.l_ce.start + k];
            let (f_isom, _) = p.isometric(l_ce);
            let (f_pee, _) = p.pee(l_ce);
            let force = |u: f64| {
                let a = act.steady_state(u, l_ce, p.l_ce_opt()).a;
                a * p.f_max() * f_isom + f_pee
            };
            let (f_lo, f_hi) = (force(0.0), force(1.0));
            for (&qi, r) in routing
                .spanned_dofs(k)
                .iter()
                .zip(&r_vals[routing.r_range(k)])
            {
                if let Some(j) = self.actuated.iter().position(|&a| a == qi) {
                    let (x, z) = (-r * f_lo, -r * f_hi);
                    out[j].0 += x.min(z);
                    out[j].1 += x.max(z);
                }
            }
        }
        Ok(())
    }

    /// The last evaluation's CE velocities l̇_CE per MTU \[m/s\].
    #[must_use]
    pub fn l_ce_dot(&self) -> &[f64] {
        &self.ws.l_ce_dot
    }

    /// The last evaluation's τ_MTU on the controlled DoFs \[N m\] (undelayed).
    #[must_use]
    pub fn tau_mtu(&self) -> &[f64] {
        &self.ws.tau_mtu
    }

    /// The last evaluation's centre of mass \[m\] and ankle x positions \[m\].
    #[must_use]
    pub fn com(&self) -> ([f64; 3], [f64; 2]) {
        (self.ws.x_com, self.ws.x_ankle)
    }

    /// The current noise factors p_k (zero without noise).
    #[must_use]
    pub fn noise_factors(&self) -> &[f64] {
        &self.noise_p
    }

    /// Each MTU's force–velocity branch at the last evaluation of the right-hand side (or of
    /// [`ClosedLoop::observe`]).
    #[must_use]
    pub fn branches(&self) -> &[Branch] {
        &self.ws.branch
    }

    /// Makes every later evaluation use these force–velocity branches, one per MTU, instead of
    /// the branch the sign of l̇_CE picks (`None` restores the model). For linearisations only:
    /// l̇_CE is not differentiable where (48) meets its eccentric counterpart, at l̇_CE = 0, and
    /// a difference quotient across that kink is a blend of the two branches that neither
    /// describes (`synmove stability` differentiates each branch on its own).
    ///
    /// # Errors
    /// A [`SimError::Setup`] when the list does not have one entry per MTU.
    pub fn force_branches(&mut self, branches: Option<Vec<Branch>>) -> Result<(), SimError> {
        if let Some(b) = &branches
            && b.len() != self.ws.branch.len()
        {
            return Err(SetupError::Length {
                what: "forced branches, one per MTU",
                got: b.len(),
                want: self.ws.branch.len(),
            }
            .into());
        }
        self.forced_branches = branches;
        Ok(())
    }

    /// Takes the fault recorded by the last failing evaluation, if any.
    pub fn take_fault(&mut self) -> Option<SimError> {
        self.fault.take()
    }

    /// Forward kinematics with velocities of (q, q̇) into `data.skel`. With `reuse`, skipped
    /// when `data.skel` already holds exactly this state (the event functions, evaluated at
    /// the state of the step's last right-hand side).
    fn kinematics(
        &mut self,
        q: &[f64],
        qd: &[f64],
        reuse: bool,
    ) -> Result<(), crate::plant::SkeletonError> {
        let (aq, aqd) = self.kin_at.split_at_mut(q.len());
        let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        if reuse && self.kin_valid && same(aq, q) && same(aqd, qd) {
            return Ok(());
        }
        self.kin_valid = false;
        forward_kinematics_velocity(&self.plant.skeleton, &mut self.data.skel, q, qd)?;
        aq.copy_from_slice(q);
        aqd.copy_from_slice(qd);
        self.kin_valid = true;
        Ok(())
    }

    /// The plant stage at `(t, y)` up to the controller's inputs (kinematics, paths, MTUs,
    /// generalised forces without the controller, sensed and delayed signals).
    fn sense(&mut self, t: f64, y: &[f64], history: &History) -> Result<(), SimError> {
        // (q, q̇) => poses, velocities (one kinematics pass, read again by the contacts and
        // ABA), then l_MTU, R (, ∂R/∂θ); l̇_MTU = R q̇.
        let (q, qd) = (&y[self.layout.q.clone()], &y[self.layout.qd.clone()]);
        self.kinematics(q, qd, false)
            .map_err(|source| SimError::Runtime {
                t,
                stage: Stage::Kinematics,
                source,
            })?;
        let l = &self.layout;
        let (l_ce, gamma) = (&y[l.l_ce.clone()], &y[l.gamma.clone()]);
        let plant = &self.plant;
        let ws = &mut self.ws;
        plant.update_paths_at(&mut self.data, self.full_stiffness);
        plant
            .routing
            .rates_from_moment_arms(qd, &mut self.data.routing);

        // (l_CE, l_MTU, l̇_MTU, γ) => a, l̇_CE, f_MTU, quasi-static stiffnesses.
        mtu_stage(
            plant,
            &self.data,
            l_ce,
            gamma,
            &mut ws.l_ce_dot,
            &mut ws.f_mtu,
            Some(QuasiOut {
                df: &mut ws.df_mtu,
                dsee: &mut ws.df_see,
                a: &mut ws.activity,
                branch: &mut ws.branch,
            }),
            self.forced_branches.as_deref(),
        )
        .map_err(|(k, e)| SimError::Mtu {
            t,
            mtu: plant.muscles.mtus[k].name.clone(),
            message: e,
        })?;

        // τ_MTU = −Rᵀ f; on the controlled DoFs for the controller.
        ws.tau_mtu_q.fill(0.0);
        plant
            .routing
            .add_generalised_forces(&self.data.routing, &ws.f_mtu, &mut ws.tau_mtu_q);
        for (j, &qi) in self.actuated.iter().enumerate() {
            ws.tau_mtu[j] = ws.tau_mtu_q[qi];
        }

        // Whole-body quantities for the concepts.
        ws.x_com = com_of(&self.data.skel);
        ws.x_ankle = self.ankles.map_or([0.0; 2], |[l, r]| {
            [self.data.skel.o_m_i[l].pos.x, self.data.skel.o_m_i[r].pos.x]
        });

        // Sensed signals, delayed as the controller prescribes.
        let delays = self.controller.delays();
        match self.delayed.as_mut() {
            None => {
                // Undelayed: θ and θ̇ gathered; l_CE, l̇_CE and τ_MTU are read in place by
                // `run_controller`.
                for (j, &qi) in self.actuated.iter().enumerate() {
                    ws.theta[j] = q[qi];
                    ws.theta_dot[j] = qd[qi];
                }
            }
            Some(dw) => {
                let read = |d: f64, i: usize, now: f64| {
                    if d > 0.0 {
                        history.eval_component(t - d, i)
                    } else {
                        now
                    }
                };
                for (j, &qi) in self.actuated.iter().enumerate() {
                    ws.theta[j] = read(delays.theta[j], l.q.start + qi, q[qi]);
                    ws.theta_dot[j] = read(delays.theta[j], l.qd.start + qi, qd[qi]);
                    ws.theta_tau[j] = read(delays.tau[j], l.q.start + qi, q[qi]);
                    ws.tau_mtu_s[j] = ws.tau_mtu[j];
                }
                let mtu_dof = &self.controller.layout().mtu_dof;
                for k in 0..l_ce.len() {
                    ws.l_ce_s[k] = read(delays.lambda[k], l.l_ce.start + k, l_ce[k]);
                    ws.l_ce_theta[k] = read(delays.theta[mtu_dof[k]], l.l_ce.start + k, l_ce[k]);
                    ws.l_ce_dot_s[k] = ws.l_ce_dot[k];
                }
                // l̇_CE and τ_MTU are not states: evaluate the plant at each distinct delayed
                // state y(t − δ) and take the entries with that delay.
                for &d in &dw.distinct {
                    history.eval(t - d, &mut dw.y);
                    let (qq, qqd) = (&dw.y[l.q.clone()], &dw.y[l.qd.clone()]);
                    plant
                        .update_paths(&mut dw.data, qq, false)
                        .map_err(|source| SimError::Runtime {
                            t: t - d,
                            stage: Stage::DelayedPaths,
                            source,
                        })?;
                    plant
                        .routing
                        .rates_from_moment_arms(qqd, &mut dw.data.routing);
                    mtu_stage(
                        plant,
                        &dw.data,
                        &dw.y[l.l_ce.clone()],
                        &dw.y[l.gamma.clone()],
                        &mut dw.l_ce_dot,
                        &mut dw.f,
                        None,
                        self.forced_branches.as_deref(),
                    )
                    .map_err(|(k, e)| SimError::Mtu {
                        t: t - d,
                        mtu: plant.muscles.mtus[k].name.clone(),
                        message: e,
                    })?;
                    dw.tau_q.fill(0.0);
                    plant
                        .routing
                        .add_generalised_forces(&dw.data.routing, &dw.f, &mut dw.tau_q);
                    for k in 0..l_ce.len() {
                        if delays.lambda[k] == d {
                            ws.l_ce_dot_s[k] = dw.l_ce_dot[k];
                        }
                    }
                    for (j, &qi) in self.actuated.iter().enumerate() {
                        if delays.tau[j] == d {
                            ws.tau_mtu_s[j] = dw.tau_q[qi];
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// How many past steps the integrator's history must keep for the controller's sensor
    /// delays, at maximum step `h_max` \[s\]: the longest delay covered at a mean step of a
    /// quarter of `h_max`, plus 256 steps for the short steps after event restarts; 0 without
    /// delays. Should the steps still be shorter, the read is reported as an underrun error
    /// with its time, never answered silently.
    #[must_use]
    pub fn history_steps_needed(&self, h_max: f64) -> usize {
        let d = self.controller.delays().max();
        if d <= 0.0 || !h_max.is_finite() || h_max <= 0.0 {
            return 0;
        }
        (4.0 * d / h_max).ceil() as usize + 256
    }

    /// The controller stage alone: `(sensed signals of the last plant stage, controller states
    /// in y) => (u, ż)`. [`ClosedLoop::observe`] (or a right-hand-side evaluation) must have run
    /// the plant stage at the same `(t, y)` first. Public for benchmarks of the controller on the
    /// human model.
    ///
    /// # Errors
    /// The controller's error, with the time.
    pub fn run_controller(&mut self, t: f64, y: &[f64]) -> Result<(), SimError> {
        // The outputs are moved out of the workspace for the call (no allocation), so that the
        // inputs can borrow the rest of it.
        let (mut u, mut state_dot) = (
            std::mem::take(&mut self.ws.u),
            std::mem::take(&mut self.ws.ctrl_dot),
        );
        let inputs = control_inputs(
            &self.ws,
            &self.data,
            &self.layout,
            self.delayed.is_none(),
            self.full_stiffness,
            t,
            y,
        );
        let r = self.controller.evaluate(&inputs, &mut u, &mut state_dot);
        self.ws.u = u;
        self.ws.ctrl_dot = state_dot;
        r.map_err(|e| SimError::Control {
            t,
            message: e.to_string(),
        })
    }

    /// The whole right-hand side `(t, y) => dydt`; errors as values.
    fn evaluate(
        &mut self,
        t: f64,
        y: &[f64],
        dydt: &mut [f64],
        history: &History,
    ) -> Result<(), SimError> {
        self.plant_forces(t, y, history)?;
        // Controller: sensed signals => u, ż (14).
        self.run_controller(t, y)?;
        self.plant_rates(t, y, dydt, true)
    }

    /// [`Self::evaluate`] with each stage's wall time added to `times`: the same calls in the
    /// same order, so the same result bit for bit.
    fn evaluate_timed(
        &mut self,
        t: f64,
        y: &[f64],
        dydt: &mut [f64],
        history: &History,
        times: &mut PhaseTimes,
    ) -> Result<(), SimError> {
        let t0 = Instant::now();
        let r = self.plant_forces(t, y, history);
        let t1 = Instant::now();
        times.plant_forces_s += (t1 - t0).as_secs_f64();
        r?;
        let r = self.run_controller(t, y);
        let t2 = Instant::now();
        times.controller_s += (t2 - t1).as_secs_f64();
        r?;
        let r = self.plant_rates(t, y, dydt, true);
        let t3 = Instant::now();
        times.plant_rates_s += (t3 - t2).as_secs_f64();
        times.rhs_s += (t3 - t0).as_secs_f64();
        times.rhs_calls += 1;
        r
    }

    /// Measures from now on where the wall time goes ([`PhaseTimes`], read by
    /// [`Self::phase_times`]); `false` stops measuring and forgets the times.
    pub fn time_phases(&mut self, on: bool) {
        self.phases = on.then(PhaseTimes::default);
    }

    /// The times measured since [`Self::time_phases`], if it was asked for.
    #[must_use]
    pub fn phase_times(&self) -> Option<PhaseTimes> {
        self.phases
    }

    /// Adds an output sample's wall time \[s\] to the recorder's (when times are measured).
    pub fn add_recorder_time(&mut self, seconds: f64) {
        if let Some(p) = self.phases.as_mut() {
            p.recorder_calls += 1;
            p.recorder_s += seconds;
        }
    }

    /// The plant's forces: `(t, y, contact states) => τ_MTU, sensed (and delayed) signals,
    /// T = τ_MTU + τ_lmt + τ_bsh + Σ Jᵀ f_contact` (everything of the right-hand side before the
    /// controller).
    fn plant_forces(&mut self, t: f64, y: &[f64], history: &History) -> Result<(), SimError> {
        self.sense(t, y, history)?;
        let l = &self.layout;
        let (q, qd) = (&y[l.q.clone()], &y[l.qd.clone()]);
        let plant = &self.plant;
        let ws = &mut self.ws;
        ws.tau_q.copy_from_slice(&ws.tau_mtu_q);
        plant.passive.add_torques(q, qd, &mut ws.tau_q);
        plant.add_contact_forces(
            &self.data,
            &self.contacts,
            &mut ws.contact_out,
            &mut ws.tau_q,
        );
        Ok(())
    }

    /// The plant's rates: `(u, p^rnd, γ, l̇_CE, q̇, T, ż) => dydt`: the noise (44), the
    /// activation dynamics (56), q̈ by the articulated body algorithm (1), and the controller
    /// state rates ż of the last controller evaluation copied through. With ideal torques, T
    /// carries the last evaluation's τ^des instead of τ_MTU on the torque concepts' DoFs.
    ///
    /// Without `accelerations` the ABA is skipped and `dydt`'s q̈ part is left as it was (for
    /// [`observe`](Self::observe), whose signals need no q̈).
    fn plant_rates(
        &mut self,
        t: f64,
        y: &[f64],
        dydt: &mut [f64],
        accelerations: bool,
    ) -> Result<(), SimError> {
        let l = &self.layout;
        let qd = &y[l.qd.clone()];
        let plant = &self.plant;
        let ws = &mut self.ws;
        if !self.ideal_torques.is_empty() {
            // The torque concepts' τ^des (of the last controller evaluation) in place of τ_MTU
            // on the chosen DoFs they own.
            let tau_des = &self.controller.signals().tau_des;
            for &d in &self.ideal_torques {
                let qi = self.actuated[d];
                ws.tau_q[qi] += tau_des[d] - ws.tau_mtu_q[qi];
            }
        }
        let act = &plant.muscles.activation;
        let gamma = &y[l.gamma.clone()];
        for k in 0..ws.u.len() {
            ws.u_noise[k] = (1.0 + self.noise_p[k]) * ws.u[k];
            dydt[l.gamma.start + k] = act.gamma_dot(ws.u_noise[k], gamma[k]);
        }
        dydt[l.l_ce.clone()].copy_from_slice(&ws.l_ce_dot);
        dydt[l.q.clone()].copy_from_slice(qd);
        if accelerations {
            // Eq. (1): q̈ by the articulated body algorithm, on the kinematics of `sense`.
            let ddq = aba_at(&plant.skeleton, &mut self.data.skel, qd, &ws.tau_q, None).map_err(
                |source| SimError::Runtime {
                    t,
                    stage: Stage::Dynamics,
                    source,
                },
            )?;
            dydt[l.qd.clone()].copy_from_slice(ddq.as_slice());
        }
        dydt[l.ctrl.clone()].copy_from_slice(&ws.ctrl_dot);
        Ok(())
    }

    /// The right-hand side of the plant alone, with the controller's last output held: the
    /// kinematics, the 36 paths, the MTUs, the passive torques, the contacts, the sensed signals
    /// and the activation dynamics and ABA driven by the stimulation u (and ż) of the last
    /// evaluation — i.e. [`derivative`](Self::derivative) without the controller. For
    /// benchmarks of the plant stage; after a full evaluation at the same `(t, y)` it writes the
    /// same `dydt`.
    ///
    /// # Errors
    /// The [`SimError`] of the plant stage (an MTU that cannot be evaluated, a bad state).
    pub fn plant_derivative(
        &mut self,
        t: f64,
        y: &[f64],
        dydt: &mut [f64],
        history: &History,
    ) -> Result<(), SimError> {
        self.plant_forces(t, y, history)?;
        self.plant_rates(t, y, dydt, true)
    }

    /// Evaluates the right-hand side at `(t, y)` outside the integrator (for recorders and
    /// checks), leaving every signal of that evaluation readable: the kinematics, paths, MTU
    /// values, contact forces, the controller's signals and the noisy stimulation. It skips
    /// the articulated body algorithm, as no recorded signal needs q̈ (the accelerations in
    /// [`plant_data`](Self::plant_data) stay those of the last full evaluation); use
    /// [`derivative`](Self::derivative) for the rates.
    ///
    /// # Errors
    /// The [`SimError`] of the evaluation.
    pub fn observe(&mut self, t: f64, y: &[f64], history: &History) -> Result<(), SimError> {
        let mut dydt = std::mem::take(&mut self.scratch);
        let r = self
            .plant_forces(t, y, history)
            .and_then(|()| self.run_controller(t, y))
            .and_then(|()| self.plant_rates(t, y, &mut dydt, false));
        self.scratch = dydt;
        r
    }

    /// The right-hand side into `dydt`, for tests and diagnostics.
    ///
    /// # Errors
    /// The [`SimError`] of the evaluation.
    pub fn derivative(
        &mut self,
        t: f64,
        y: &[f64],
        dydt: &mut [f64],
        history: &History,
    ) -> Result<(), SimError> {
        self.evaluate(t, y, dydt, history)
    }

    /// The event functions at `y` into `g`: the contacts' transition functions, then the joint
    /// limits'.
    fn event_values(&mut self, y: &[f64], g: &mut [f64]) {
        let l = &self.layout;
        let (q, qd) = (&y[l.q.clone()], &y[l.qd.clone()]);
        if self.kinematics(q, qd, true).is_err() {
            g.fill(f64::NAN);
            return;
        }
        let (gc, gl) = g.split_at_mut(self.n_contact_events);
        self.plant
            .contact_event_values(&self.data, &self.contacts, gc);
        self.plant.passive.limit_event_values(q, gl);
    }

    /// The component of the state the fault most concerns, for the integrator's NaN message.
    fn fault_component(&self, e: &SimError) -> usize {
        match e {
            SimError::Mtu { mtu, .. } => self
                .layout
                .index(&format!("l_ce.{mtu}"))
                .unwrap_or(self.layout.l_ce.start),
            SimError::Control { .. } => self.layout.gamma.start,
            _ => 0,
        }
    }
}

/// Per-MTU values of the last evaluation.
#[derive(Debug, Clone, Copy)]
pub struct MtuValues<'a> {
    /// l̇_CE [m/s].
    pub l_ce_dot: &'a [f64],
    /// f_MTU \[N\].
    pub f_mtu: &'a [f64],
    /// The activity a \[–\].
    pub activity: &'a [f64],
    /// The controller's stimulation u \[–\].
    pub u: &'a [f64],
    /// The stimulation after the noise (44) \[–\].
    pub u_noise: &'a [f64],
    /// The quasi-static CE-side stiffness ∂f_MTU/∂l_CE (72) \[N/m\].
    pub df_mtu_dl_ce: &'a [f64],
    /// The tendon stiffness ∂f_SEE/∂l_SEE \[N/m\].
    pub df_see_dl_see: &'a [f64],
}

/// Where [`mtu_stage`] writes, per MTU, what the controller and the reports read besides l̇_CE
/// and f_MTU: ∂f_MTU/∂l_CE, ∂f_SEE/∂l_SEE, the activity and the force–velocity branch.
struct QuasiOut<'a> {
    df: &'a mut [f64],
    dsee: &'a mut [f64],
    a: &'a mut [f64],
    branch: &'a mut [Branch],
}

/// The MTU stage for all MTUs: `(l_CE, l_MTU, l̇_MTU, γ) => (l̇_CE, f_MTU[, ∂f/∂l_CE, k_SEE, a,
/// branch])`, each MTU on the force–velocity branch `branches` holds it to, if given
/// ([`ClosedLoop::force_branches`]). Returns the failing MTU's index and message.
#[allow(clippy::too_many_arguments)]
fn mtu_stage(
    plant: &Plant,
    data: &PlantData,
    l_ce: &[f64],
    gamma: &[f64],
    l_ce_dot: &mut [f64],
    f_mtu: &mut [f64],
    mut quasi: Option<QuasiOut<'_>>,
    branches: Option<&[Branch]>,
) -> Result<(), (usize, String)> {
    let act = &plant.muscles.activation;
    let pw = act.powers();
    let mtus = &plant.muscles.mtus[..];
    let n = mtus.len();
    let (l_ce, gamma) = (&l_ce[..n], &gamma[..n]);
    let (l_mtu, ld_mtu) = (&data.routing.l_mtu[..n], &data.routing.ld_mtu[..n]);
    let (l_ce_dot, f_mtu) = (&mut l_ce_dot[..n], &mut f_mtu[..n]);
    let branches = branches.map(|b| &b[..n]);
    for (k, m) in mtus.iter().enumerate() {
        let forced = branches.map(|b| b[k]);
        let e = m
            .params
            .evaluate_pow(act, pw, l_ce[k], l_mtu[k], ld_mtu[k], gamma[k], forced)
            .map_err(|e| (k, e.to_string()))?;
        l_ce_dot[k] = e.contraction.l_ce_dot;
        f_mtu[k] = e.contraction.f_mtu;
        if let Some(o) = quasi.as_mut() {
            o.df[k] = e.quasi_static.df_mtu_dl_ce;
            o.dsee[k] = e.quasi_static.df_see_dl_see;
            o.a[k] = e.activity.a;
            o.branch[k] = e.contraction.branch;
        }
    }
    Ok(())
}

/// The controller's inputs from the signals of the last plant stage (`sense`) at `(t, y)`.
/// Without delays every sensed signal is the current one and is read in place (l_CE from `y`,
/// l̇_CE and τ_MTU from the plant stage); with delays, the values `sense` read from the
/// history.
fn control_inputs<'a>(
    ws: &'a Work,
    data: &'a PlantData,
    layout: &SimLayout,
    undelayed: bool,
    full_stiffness: bool,
    t: f64,
    y: &'a [f64],
) -> ControlInputs<'a> {
    let (theta_tau, l_ce, l_ce_dot, l_ce_theta, tau_mtu) = if undelayed {
        let l_ce = &y[layout.l_ce.clone()];
        (&ws.theta[..], l_ce, &ws.l_ce_dot[..], l_ce, &ws.tau_mtu[..])
    } else {
        (
            &ws.theta_tau[..],
            &ws.l_ce_s[..],
            &ws.l_ce_dot_s[..],
            &ws.l_ce_theta[..],
            &ws.tau_mtu_s[..],
        )
    };
    ControlInputs {
        t,
        states: &y[layout.ctrl.clone()],
        theta: &ws.theta,
        theta_dot: &ws.theta_dot,
        theta_tau,
        l_ce,
        l_ce_dot,
        l_ce_theta,
        tau_mtu,
        moment_arms: &data.routing.r_vals,
        moment_arm_derivatives: full_stiffness.then_some(&data.routing.dr_vals[..]),
        f_mtu: &ws.f_mtu,
        df_mtu_dl_ce: &ws.df_mtu,
        df_see_dl_see: &ws.df_see,
        x_com: ws.x_com[0],
        x_ankle_l: ws.x_ankle[0],
        x_ankle_r: ws.x_ankle[1],
    }
}

/// The whole-body centre of mass from the world inertias of the last kinematics pass.
fn com_of(data: &Data) -> [f64; 3] {
    let c = crate::plant::kinematics::com_from(data);
    [c.x, c.y, c.z]
}

/// Places the base so that the reference foot is flat at its neutral pose, then lowers it by
/// the static penetration m g / (n κ⊥) below the lowest contact point.
fn place_on_ground(plant: &Plant, data: &mut Data, q: &mut [f64]) -> Result<(), SimError> {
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

impl OdeSystem for ClosedLoop {
    fn dim(&self) -> usize {
        self.layout.len()
    }

    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64], history: &History) {
        let r = match self.phases.take() {
            None => self.evaluate(t, y, dydt, history),
            Some(mut times) => {
                let r = self.evaluate_timed(t, y, dydt, history, &mut times);
                self.phases = Some(times);
                r
            }
        };
        if let Err(e) = r {
            // The integrator stops at a non-finite derivative and names the component; the
            // fault keeps the full message for the caller.
            let i = self.fault_component(&e);
            dydt[i] = f64::NAN;
            if self.fault.is_none() {
                self.fault = Some(e);
            }
        }
    }

    fn n_events(&self) -> usize {
        self.n_contact_events + self.plant.passive.n_limit_events()
    }

    fn events(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        let Some(mut times) = self.phases.take() else {
            self.event_values(y, g);
            return;
        };
        let start = Instant::now();
        self.event_values(y, g);
        times.events_s += start.elapsed().as_secs_f64();
        times.event_calls += 1;
        self.phases = Some(times);
    }

    fn event_direction(&self, index: usize) -> Direction {
        if index < self.n_contact_events {
            Direction::Falling
        } else {
            Direction::Both
        }
    }

    fn on_event(&mut self, _t: f64, y: &mut [f64], event: Event) -> EventAction {
        match event {
            Event::State(i) if i < self.n_contact_events => {
                self.events.contact += 1;
                let l = &self.layout;
                let (q, qd) = (&y[l.q.clone()], &y[l.qd.clone()]);
                if self.kinematics(q, qd, true).is_ok()
                    && let Some(params) = &self.plant.contact_params
                {
                    let c = i / EVENTS_PER_CONTACT;
                    let kin = self.plant.contact_kinematics(&self.data, c);
                    if self.contacts[c].transition(params, &kin, i % EVENTS_PER_CONTACT) {
                        self.events.contact_transitions += 1;
                    }
                }
            }
            Event::State(_) => self.events.joint_limit += 1,
            Event::Time => {
                self.events.noise += 1;
                if let Some(n) = self.noise.as_mut() {
                    n.index += 1;
                    n.draw(&mut self.noise_p);
                }
            }
        }
        EventAction::Continue
    }

    fn after_step(&mut self, _t: f64) -> StepAction {
        let Some(n) = self.noise.as_mut() else {
            return StepAction::Unchanged;
        };
        let NoiseRedraw::Steps { every, restart } = n.spec.redraw else {
            return StepAction::Unchanged;
        };
        n.steps += 1;
        if n.steps < every {
            return StepAction::Unchanged;
        }
        n.steps = 0;
        n.index += 1;
        n.draw(&mut self.noise_p);
        self.events.noise += 1;
        if restart {
            StepAction::Restart
        } else {
            StepAction::Continue
        }
    }

    fn next_time_event(&self, t: f64) -> Option<f64> {
        let n = self.noise.as_ref()?;
        let NoiseRedraw::Period(p) = n.spec.redraw else {
            return None;
        };
        // The next redraw after the current sample, strictly ahead of t.
        let mut next = (n.index + 1) as f64 * p;
        if next <= t {
            next = ((t / p).floor() + 1.0) * p;
        }
        Some(next)
    }

    fn state_name(&self, index: usize) -> Option<Cow<'_, str>> {
        self.layout.name(index).map(Cow::Borrowed)
    }
}
