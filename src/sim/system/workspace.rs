//! The closed loop's per-evaluation buffers, one group per stage's outputs ([`Work`]), and the
//! second plant workspace for the delayed signals ([`DelayWork`]); all sized at construction.

use crate::control::Delays;
use crate::plant::assembly::{Plant, PlantData};
use crate::plant::contact::ContactOutput;
use crate::plant::muscle::Branch;
use crate::sim::SimLayout;

/// Per-evaluation buffers, one group per stage's outputs, all sized at construction.
#[derive(Debug, Clone)]
pub(super) struct Work {
    /// Muscles => per MTU.
    pub(super) mtu: MtuOut,
    /// Generalised forces => τ_MTU on all q (n_q).
    pub(super) tau_mtu_q: Vec<f64>,
    /// Generalised forces => τ_MTU on the controlled DoFs (n_θ).
    pub(super) tau_mtu: Vec<f64>,
    /// Passive and contact => the generalised forces T (n_q).
    pub(super) tau_q: Vec<f64>,
    /// Passive and contact => the force of each contact.
    pub(super) contact_out: Vec<ContactOutput>,
    /// Sensors => the controller's inputs.
    pub(super) sensed: Sensed,
    /// Controller => the stimulation u (one per MTU).
    pub(super) u: Vec<f64>,
    /// Controller => the controller's state rates ż.
    pub(super) ctrl_dot: Vec<f64>,
    /// Rates => u^noise = (1 + p) u (44).
    pub(super) u_noise: Vec<f64>,
}

/// What the muscle stage writes per MTU: l̇_CE and f_MTU, and at the current state the
/// quasi-static stiffnesses, the activity and the force–velocity branch.
#[derive(Debug, Clone)]
pub(super) struct MtuOut {
    pub(super) l_ce_dot: Vec<f64>,
    pub(super) f_mtu: Vec<f64>,
    /// ∂f_MTU/∂l_CE (72) \[N/m\].
    pub(super) df_mtu: Vec<f64>,
    /// ∂f_SEE/∂l_SEE \[N/m\].
    pub(super) df_see: Vec<f64>,
    pub(super) activity: Vec<f64>,
    pub(super) branch: Vec<Branch>,
}

/// What the sensor stage writes: the signals the controller reads, each at its delay. Without
/// delays only θ, θ̇ and the whole-body positions are written; the controller then reads l_CE,
/// l̇_CE and τ_MTU in place ([`stages::control_inputs`]).
#[derive(Debug, Clone)]
pub(super) struct Sensed {
    /// θ(t − δ_θ) and θ̇(t − δ_θ) per controlled DoF.
    pub(super) theta: Vec<f64>,
    pub(super) theta_dot: Vec<f64>,
    /// θ(t − δ_τ), the angle (42) adds the torque's angle change to.
    pub(super) theta_tau: Vec<f64>,
    /// l_CE(t − δ_λ) and l̇_CE(t − δ_λ) per MTU.
    pub(super) l_ce: Vec<f64>,
    pub(super) l_ce_dot: Vec<f64>,
    /// l_CE(t − δ_θ) of the MTU's DoF (the CE lengths (28) maps the angle error with).
    pub(super) l_ce_theta: Vec<f64>,
    /// τ_MTU(t − δ_τ) per controlled DoF.
    pub(super) tau_mtu: Vec<f64>,
    /// The whole-body centre of mass \[m\] and the ankles' x \[m\] (undelayed).
    pub(super) x_com: [f64; 3],
    pub(super) x_ankle: [f64; 2],
}

/// The workspace for signals read at a delayed time: the delayed state and a second plant
/// workspace, on which the paths, muscle and generalised-force stages evaluate l̇_CE and τ_MTU
/// there.
#[derive(Debug, Clone)]
pub(super) struct DelayWork {
    pub(super) y: Vec<f64>,
    pub(super) data: PlantData,
    pub(super) l_ce_dot: Vec<f64>,
    pub(super) f_mtu: Vec<f64>,
    pub(super) tau_mtu_q: Vec<f64>,
    /// The distinct non-zero delays of l̇_CE (δ_λ) and τ_MTU (δ_τ).
    pub(super) distinct: Vec<f64>,
}

impl Work {
    /// The buffers for `plant` with `n_theta` controlled DoFs and `n_ctrl` controller states.
    pub(super) fn new(plant: &Plant, n_theta: usize, n_ctrl: usize) -> Self {
        let (m, nq) = (plant.muscles.mtus.len(), plant.skeleton.nv());
        Self {
            mtu: MtuOut {
                l_ce_dot: vec![0.0; m],
                f_mtu: vec![0.0; m],
                df_mtu: vec![0.0; m],
                df_see: vec![0.0; m],
                activity: vec![0.0; m],
                branch: vec![Branch::Concentric; m],
            },
            tau_mtu_q: vec![0.0; nq],
            tau_mtu: vec![0.0; n_theta],
            tau_q: vec![0.0; nq],
            contact_out: vec![ContactOutput::default(); plant.contacts.len()],
            sensed: Sensed {
                theta: vec![0.0; n_theta],
                theta_dot: vec![0.0; n_theta],
                theta_tau: vec![0.0; n_theta],
                l_ce: vec![0.0; m],
                l_ce_dot: vec![0.0; m],
                l_ce_theta: vec![0.0; m],
                tau_mtu: vec![0.0; n_theta],
                x_com: [0.0; 3],
                x_ankle: [0.0; 2],
            },
            u: vec![0.0; m],
            ctrl_dot: vec![0.0; n_ctrl],
            u_noise: vec![0.0; m],
        }
    }
}

impl DelayWork {
    /// The delayed workspace for `plant`'s state `layout` and the controller's `delays`.
    pub(super) fn new(plant: &Plant, layout: &SimLayout, delays: &Delays) -> Self {
        let (m, nq) = (plant.muscles.mtus.len(), plant.skeleton.nv());
        let mut distinct: Vec<f64> = Vec::new();
        for &d in delays.lambda.iter().chain(&delays.tau) {
            if d > 0.0 && !distinct.contains(&d) {
                distinct.push(d);
            }
        }
        Self {
            y: vec![0.0; layout.len()],
            data: plant.data(),
            l_ce_dot: vec![0.0; m],
            f_mtu: vec![0.0; m],
            tau_mtu_q: vec![0.0; nq],
            distinct,
        }
    }
}
