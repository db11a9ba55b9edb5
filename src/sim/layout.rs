//! The closed loop's named state layout: x = [q, q̇, l_CE, γ, controller states].
//!
//! Every continuous state has a name (`q.Hp_FE_l`, `qd.Hp_FE_l`, `l_ce.An_Ex_l`,
//! `gamma.An_Ex_l`, `ctrl.int_tau.Hp_FE_l`, …), used by error messages
//! ([`crate::ode::OdeSystem::state_name`]) and by the recorder. The names and their lookup
//! are a [`Layout`]'s; the controller's states are its block `ctrl`, the controller's own
//! layout nested there.

use std::ops::{Deref, Range};

use crate::layout::Layout;

/// The ranges of the closed loop's state vector, the blocks of a [`Layout`] (its names and
/// lookups through `Deref`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SimLayout {
    /// Generalised coordinates q (n_q) \[m, rad\] (block `q`).
    pub q: Range<usize>,
    /// Generalised velocities q̇ (n_q) [m/s, rad/s] (block `qd`).
    pub qd: Range<usize>,
    /// CE lengths l_CE (n_MTU) \[m\] (block `l_ce`).
    pub l_ce: Range<usize>,
    /// Ion concentrations γ (n_MTU) \[–\] (56) (block `gamma`).
    pub gamma: Range<usize>,
    /// The controller's ODE states (PID integrals, derivative filters) (block `ctrl`, the
    /// controller's layout).
    pub ctrl: Range<usize>,
    layout: Layout,
}

impl SimLayout {
    /// The layout for DoF names, MTU names and the controller's state layout.
    #[must_use]
    pub fn new(dofs: &[String], mtus: &[String], ctrl: &Layout) -> Self {
        let mut layout = Layout::new();
        let q = layout.push_block("q", dofs);
        let qd = layout.push_block("qd", dofs);
        let l_ce = layout.push_block("l_ce", mtus);
        let gamma = layout.push_block("gamma", mtus);
        let ctrl = layout.push_nested("ctrl", ctrl.clone());
        Self {
            q,
            qd,
            l_ce,
            gamma,
            ctrl,
            layout,
        }
    }
}

impl Deref for SimLayout {
    type Target = Layout;

    fn deref(&self) -> &Layout {
        &self.layout
    }
}
