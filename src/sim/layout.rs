//! The closed loop's named state layout: x = [q, q̇, l_CE, γ, controller states].
//!
//! Every continuous state has a name (`q.Hp_FE_l`, `qd.Hp_FE_l`, `l_ce.An_Ex_l`,
//! `gamma.An_Ex_l`, `ctrl.int_tau.Hp_FE_l`, …) and a unit, used by error messages
//! ([`crate::ode::OdeSystem::state_name`]) and by the recorder.

use std::ops::Range;

/// The ranges of the closed loop's state vector and the names of its components.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SimLayout {
    /// Generalised coordinates q (n_q) \[m, rad\].
    pub q: Range<usize>,
    /// Generalised velocities q̇ (n_q) [m/s, rad/s].
    pub qd: Range<usize>,
    /// CE lengths l_CE (n_MTU) \[m\].
    pub l_ce: Range<usize>,
    /// Ion concentrations γ (n_MTU) \[–\] (56).
    pub gamma: Range<usize>,
    /// The controller's ODE states (PID integrals, derivative filters).
    pub ctrl: Range<usize>,
    names: Vec<String>,
}

impl SimLayout {
    /// The layout for DoF names, MTU names and controller state names.
    #[must_use]
    pub fn new(dofs: &[String], mtus: &[String], ctrl: &[String]) -> Self {
        let (n, m, c) = (dofs.len(), mtus.len(), ctrl.len());
        let mut names = Vec::with_capacity(2 * n + 2 * m + c);
        names.extend(dofs.iter().map(|d| format!("q.{d}")));
        names.extend(dofs.iter().map(|d| format!("qd.{d}")));
        names.extend(mtus.iter().map(|k| format!("l_ce.{k}")));
        names.extend(mtus.iter().map(|k| format!("gamma.{k}")));
        names.extend(ctrl.iter().map(|s| format!("ctrl.{s}")));
        Self {
            q: 0..n,
            qd: n..2 * n,
            l_ce: 2 * n..2 * n + m,
            gamma: 2 * n + m..2 * n + 2 * m,
            ctrl: 2 * n + 2 * m..2 * n + 2 * m + c,
            names,
        }
    }

    /// The dimension of the state.
    #[must_use]
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether the state is empty.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The name of component `i`.
    #[must_use]
    pub fn name(&self, i: usize) -> Option<&str> {
        self.names.get(i).map(String::as_str)
    }

    /// All names, in state order.
    #[must_use]
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The index of a state by name.
    #[must_use]
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
}
