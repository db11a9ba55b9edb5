//! The controller's ODE states ([`StateLayout`]) and its intermediate signals by name
//! ([`Signals`], [`SIGNALS`]).

#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use std::ops::{Deref, Range};

use crate::layout::Layout;

/// The controller's ODE states, in this order: θλ-PID integrals (n_θ), θ-PID integrals (n_θ),
/// τ-PID integrals (one per torque-controlled DoF), τ derivative filters (one per
/// torque-controlled DoF with d_τ ≠ 0). Each integral state is the integral contribution
/// I ∫ e dt in the PID output's unit ([`pid`](super::pid)).
///
/// The ranges are the blocks of a [`Layout`] (its methods through `Deref`), whose names are
/// `int_theta_lambda.<DoF>`, `int_theta.<DoF>`, `int_tau.<DoF>`, `filter_tau.<DoF>`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StateLayout {
    /// θλ-PID integrals, per DoF (block `int_theta_lambda`).
    pub theta_lambda: Range<usize>,
    /// θ-PID integrals, per DoF (block `int_theta`).
    pub theta: Range<usize>,
    /// τ-PID integrals, per torque-controlled DoF ([`Controller::torque_dofs`](super::Controller::torque_dofs))
    /// (block `int_tau`).
    pub tau: Range<usize>,
    /// τ derivative filter states (block `filter_tau`).
    pub tau_filter: Range<usize>,
    layout: Layout,
}

impl StateLayout {
    /// The states for the DoF names, the torque-controlled DoFs (ascending) and, per
    /// torque-controlled DoF, whether it has a derivative filter.
    pub(super) fn new(dof_names: &[String], torque_dofs: &[usize], filtered: &[bool]) -> Self {
        let mut layout = Layout::new();
        let theta_lambda = layout.push_block("int_theta_lambda", dof_names);
        let theta = layout.push_block("int_theta", dof_names);
        let tau = layout.push_block("int_tau", torque_dofs.iter().map(|&d| &dof_names[d]));
        let tau_filter = layout.push_block(
            "filter_tau",
            torque_dofs
                .iter()
                .zip(filtered)
                .filter(|&(_, &f)| f)
                .map(|(&d, _)| &dof_names[d]),
        );
        Self {
            theta_lambda,
            theta,
            tau,
            tau_filter,
            layout,
        }
    }
}

impl Deref for StateLayout {
    type Target = Layout;

    fn deref(&self) -> &Layout {
        &self.layout
    }
}

/// Whether a recorded signal runs over DoFs or MTUs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SignalDomain {
    /// One value per muscle-actuated DoF.
    Dof,
    /// One value per MTU.
    Mtu,
}

/// The names of the recordable vector signals and their domains, as
/// [`Signals::get`] knows them. DoF signals are 0 where undefined (τ signals off the
/// torque-controlled DoFs).
pub const SIGNALS: [(&str, SignalDomain); 14] = [
    ("tau_des", SignalDomain::Dof),
    ("tau_err", SignalDomain::Dof),
    ("tau_pid", SignalDomain::Dof),
    ("theta_des", SignalDomain::Dof),
    ("theta_err", SignalDomain::Dof),
    ("theta_pid_theta_lambda", SignalDomain::Dof),
    ("theta_pid_theta", SignalDomain::Dof),
    ("lambda_theta", SignalDomain::Mtu),
    ("u_theta_lambda", SignalDomain::Mtu),
    ("u_theta", SignalDomain::Mtu),
    ("u_ref_coc", SignalDomain::Mtu),
    ("u_theta_coc", SignalDomain::Mtu),
    ("u_unclipped", SignalDomain::Mtu),
    ("u", SignalDomain::Mtu),
];

/// Every intermediate signal of the last evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct Signals {
    /// τ^des \[N m\] (37), per DoF.
    pub tau_des: Vec<f64>,
    /// τ^err \[N m\] (38).
    pub tau_err: Vec<f64>,
    /// τ^PID \[N m\] (39).
    pub tau_pid: Vec<f64>,
    /// θ^des \[rad\] (42 or the trajectory, 0 elsewhere).
    pub theta_des: Vec<f64>,
    /// θ^err \[rad\] (15).
    pub theta_err: Vec<f64>,
    /// θ^PID_θλ \[rad\] (16).
    pub theta_pid_theta_lambda: Vec<f64>,
    /// θ^PID_θ \[rad\] (24).
    pub theta_pid_theta: Vec<f64>,
    /// λ^θ \[m\] (21).
    pub lambda_theta: Vec<f64>,
    /// u^θλ (23).
    pub u_theta_lambda: Vec<f64>,
    /// u^θ (30).
    pub u_theta: Vec<f64>,
    /// u_ref^coc (33).
    pub u_ref_coc: Vec<f64>,
    /// u_θ^coc (36).
    pub u_theta_coc: Vec<f64>,
    /// The sum (14) before clipping.
    pub u_unclipped: Vec<f64>,
    /// u (14), clipped to [0, 1].
    pub u: Vec<f64>,
    /// J^λθ \[m/rad\] (18) in the layout's pattern (n_MTU × n_θ).
    pub j_lambda_theta: Vec<f64>,
    /// J^uλ [1/m] (27), its diagonal.
    pub j_u_lambda: Vec<f64>,
    /// J^uθ [1/rad] (25) in the pattern.
    pub j_u_theta: Vec<f64>,
    /// K_θ \[N m/rad\] (85 or 86) on the torque-controlled DoFs, c × c row-major.
    pub k_theta: Vec<f64>,
    /// J^θτ [rad/(N m)] (41) on the torque-controlled DoFs, c × c row-major.
    pub j_theta_tau: Vec<f64>,
}

impl Signals {
    pub(super) fn new(n: usize, m: usize, nnz: usize, c: usize) -> Self {
        let d = || vec![0.0; n];
        let u = || vec![0.0; m];
        Self {
            tau_des: d(),
            tau_err: d(),
            tau_pid: d(),
            theta_des: d(),
            theta_err: d(),
            theta_pid_theta_lambda: d(),
            theta_pid_theta: d(),
            lambda_theta: u(),
            u_theta_lambda: u(),
            u_theta: u(),
            u_ref_coc: u(),
            u_theta_coc: u(),
            u_unclipped: u(),
            u: u(),
            j_lambda_theta: vec![0.0; nnz],
            j_u_lambda: u(),
            j_u_theta: vec![0.0; nnz],
            k_theta: vec![0.0; c * c],
            j_theta_tau: vec![0.0; c * c],
        }
    }

    /// A vector signal by its name in [`SIGNALS`].
    #[must_use]
    pub fn get(&self, name: &str) -> Option<&[f64]> {
        SIGNALS
            .iter()
            .position(|(n, _)| *n == name)
            .and_then(|slot| self.get_at(slot))
    }

    /// A vector signal by its position in [`SIGNALS`] (what a recorder resolves a name to once,
    /// instead of comparing names at every sample).
    #[must_use]
    pub fn get_at(&self, slot: usize) -> Option<&[f64]> {
        Some(match slot {
            0 => &self.tau_des,
            1 => &self.tau_err,
            2 => &self.tau_pid,
            3 => &self.theta_des,
            4 => &self.theta_err,
            5 => &self.theta_pid_theta_lambda,
            6 => &self.theta_pid_theta,
            7 => &self.lambda_theta,
            8 => &self.u_theta_lambda,
            9 => &self.u_theta,
            10 => &self.u_ref_coc,
            11 => &self.u_theta_coc,
            12 => &self.u_unclipped,
            13 => &self.u,
            _ => return None,
        })
    }
}
