//! The closed loop: plant + controller as one ODE system ([`ClosedLoop`]), with its initial state
//! and its events.
//!
//! One right-hand-side evaluation (`stages.rs`) runs eight named stages ([`Stage`]), each one
//! function that reads the state and earlier stages' fields and writes its own:
//!
//! ```text
//! kinematics           (q, q̇)                       => body poses and velocities
//! paths                (poses, q̇)                   => l_MTU, R (, ∂R/∂θ), l̇_MTU = R q̇      (8)
//! muscles              (l_CE, l_MTU, l̇_MTU, γ)      => a, l̇_CE, f_MTU, ∂f/∂l_CE, k_SEE      (57), (5), (4)
//! generalised forces   (R, f_MTU)                   => τ_MTU = −Rᵀ f                         (9)
//! passive and contact  (q, q̇, poses, contacts)      => T = τ_MTU + τ_lmt + τ_bsh + Σ Jᵀf     (61–67)
//! sensors              (y, history; delays)         => θ, θ̇, l_CE, l̇_CE, τ_MTU at t − δ, x_COM  (15)
//! controller           sensed signals, z            => u, ż                                  (14)
//! rates                (u, p^rnd, γ, l̇_CE, q̇, T, ż) => u^noise (44), γ̇ (56), q̈ by ABA (1), ż
//! ```
//!
//! The sensors run the paths, muscle and generalised-force stages again at each delayed state
//! y(t − δ) on a second plant workspace. Timing ([`PhaseTimes`]) wraps the stages.
//!
//! The state is x = [q, q̇, l_CE, γ, z] ([`SimLayout`]); the discrete state (contact phases and
//! stick anchors, the current noise sample) lives in [`ClosedLoop`] and changes only in
//! [`OdeSystem::on_event`]. Events: per contact its three transition functions (falling), per
//! limited DoF its two limit functions (both ways; they only restart the integrator, as the
//! limit torque's stiffness switches on there), and the noise redraw as a time event every
//! period. Nothing is allocated after construction.

use std::borrow::Cow;
use std::time::Instant;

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
use crate::plant::kinematics::{
    body_pose_at, forward_kinematics, forward_kinematics_velocity, place_base,
};
use crate::plant::muscle::Branch;
use crate::plant::skeleton::Data;

mod build;
mod noise;
mod ode;
mod stages;
mod workspace;

use noise::Noise;
pub use noise::{NoiseRedraw, NoiseSpec};
use stages::{com_of, control_inputs};
use workspace::{DelayWork, Work};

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
/// A timed evaluation runs the same stage functions as an untimed one, through a timer that
/// reads the clock before and after each stage (two reads of tens of ns per stage), so a timed
/// run is a little slower than an untimed one; it computes the same trace bit for bit.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PhaseTimes {
    /// Right-hand sides the integrator asked for.
    pub rhs_calls: u64,
    /// Their wall time per stage \[s\], indexed by [`Stage::index`] (all of it:
    /// [`PhaseTimes::rhs_s`]).
    pub stage_s: [f64; Stage::ALL.len()],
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

impl PhaseTimes {
    /// The right-hand sides' wall time \[s\], all stages.
    #[must_use]
    pub fn rhs_s(&self) -> f64 {
        self.stage_s.iter().sum()
    }

    /// The wall time \[s\] of one stage.
    #[must_use]
    pub fn stage(&self, stage: Stage) -> f64 {
        self.stage_s[stage.index()]
    }
}

impl EventCounts {
    /// Every event handled: state events (contact and joint-limit) and noise redraws.
    #[must_use]
    pub fn total(&self) -> u64 {
        self.contact + self.joint_limit + self.noise
    }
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
            l_ce_dot: &self.ws.mtu.l_ce_dot,
            f_mtu: &self.ws.mtu.f_mtu,
            activity: &self.ws.mtu.activity,
            u: &self.ws.u,
            u_noise: &self.ws.u_noise,
            df_mtu_dl_ce: &self.ws.mtu.df_mtu,
            df_see_dl_see: &self.ws.mtu.df_see,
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
        &self.ws.mtu.l_ce_dot
    }

    /// The last evaluation's τ_MTU on the controlled DoFs \[N m\] (undelayed).
    #[must_use]
    pub fn tau_mtu(&self) -> &[f64] {
        &self.ws.tau_mtu
    }

    /// The last evaluation's centre of mass \[m\] and ankle x positions \[m\].
    #[must_use]
    pub fn com(&self) -> ([f64; 3], [f64; 2]) {
        (self.ws.sensed.x_com, self.ws.sensed.x_ankle)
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
        &self.ws.mtu.branch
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
            && b.len() != self.ws.mtu.branch.len()
        {
            return Err(SetupError::Length {
                what: "forced branches, one per MTU",
                got: b.len(),
                want: self.ws.mtu.branch.len(),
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
