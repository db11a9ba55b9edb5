//! Linear stability of an ODE system at a state: the Jacobian ∂f/∂y by central differences and
//! its eigenvalues, each with the state components that dominate its eigenvector.
//!
//! `(system, t, y) => (J = ∂f/∂y, modes sorted by growth rate)`. Used on the closed loop at its
//! initial state, this says which loop makes a posture unstable and how fast (an eigenvalue
//! with real part σ > 0 grows as e^{σt}), before any simulation: the tool for deciding what in
//! a model or a gain set is wrong. The discrete state (contact phases) is held fixed, so the
//! result describes the dynamics between events.
//!
//! # The force–velocity kink
//! The CE's force–velocity relation (48) and its eccentric counterpart meet at l̇_CE = 0 with
//! slopes in the ratio S_ecc (2), so the closed loop's right-hand side is continuous but not
//! differentiable where an MTU's l̇_CE changes sign. At a posture near rest every l̇_CE is
//! small, and a central difference whose ±h straddles a sign change returns a blend of the two
//! branches that neither branch has: in quiet stance at 25 s (l̇_CE of 1e-9–1e-5 m/s) the
//! quotient with h = 1e-7 or 1e-6 shows a "growing" 2 Hz mode of the knee and ankle τ-loops
//! (σ = +1.4 1/s) that the simulation does not have, while h = 1e-8 and 1e-5 show none.
//! [`linearise_closed_loop`] therefore holds every MTU on one branch while it differentiates
//! ([`BranchHold`]): each branch is smooth, and the Jacobian no longer depends on h.

use nalgebra::DMatrix;

use super::ClosedLoop;
use crate::ode::{History, OdeSystem};
use crate::plant::muscle::Branch;

/// One eigenvalue of the linearised system and the components that carry its mode.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    /// Real part: growth rate \[1/s\] (> 0: unstable).
    pub growth_rate: f64,
    /// Imaginary part: angular frequency \[rad/s\] (≥ 0 listed once per complex pair).
    pub angular_frequency: f64,
    /// The largest eigenvector components, as (state index, magnitude relative to the largest).
    pub dominant: Vec<(usize, f64)>,
}

/// What can go wrong.
#[derive(Debug, thiserror::Error)]
pub enum StabilityError {
    /// The eigenvalue solver failed on the Jacobian (faer's error, which is no
    /// `std::error::Error` and so is kept as a field).
    #[error(
        "the eigenvalue decomposition of the {size}×{size} Jacobian failed: {}",
        evd_reason(*.error)
    )]
    Eigen {
        /// The Jacobian's rows (and columns).
        size: usize,
        /// faer's error.
        error: faer::linalg::evd::EvdError,
    },
    /// The Jacobian has a non-finite entry (the right-hand side is not finite near `y`).
    #[error("the Jacobian has a non-finite entry in column {column}")]
    NonFinite {
        /// The state component whose perturbation gave it.
        column: usize,
    },
    /// The system could not be set up for the linearisation, or failed at the state itself.
    #[error(transparent)]
    Sim(#[from] super::SimError),
}

/// What faer's eigendecomposition error means, in words.
fn evd_reason(e: faer::linalg::evd::EvdError) -> &'static str {
    match e {
        faer::linalg::evd::EvdError::NoConvergence => "the iteration did not converge",
    }
}

/// ∂f/∂y at `(t, y)` by central differences with steps `rel_step·(1 + |y_i|)`: truncation
/// O(h²·f'''), rounding O(ε·|f|/h); `rel_step` ≈ 1e-7 balances them for f of moderate size.
///
/// # Errors
/// [`StabilityError::NonFinite`] when a perturbed evaluation is not finite.
pub fn linearise<S: OdeSystem + ?Sized>(
    sys: &mut S,
    t: f64,
    y: &[f64],
    history: &History,
    rel_step: f64,
) -> Result<DMatrix<f64>, StabilityError> {
    let n = y.len();
    let mut j = DMatrix::zeros(n, n);
    let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
    let mut yy = y.to_vec();
    for c in 0..n {
        let h = rel_step * (1.0 + y[c].abs());
        yy[c] = y[c] + h;
        sys.rhs(t, &yy, &mut fp, history);
        yy[c] = y[c] - h;
        sys.rhs(t, &yy, &mut fm, history);
        yy[c] = y[c];
        for r in 0..n {
            let d = (fp[r] - fm[r]) / (2.0 * h);
            if !d.is_finite() {
                return Err(StabilityError::NonFinite { column: c });
            }
            j[(r, c)] = d;
        }
    }
    // Leave the system evaluated at y itself.
    sys.rhs(t, y, &mut fp, history);
    Ok(j)
}

/// Which force–velocity branch each MTU is held on while [`linearise_closed_loop`]
/// differentiates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BranchHold {
    /// The branch each MTU is on at the state (by the sign of its l̇_CE): the linearisation of
    /// the motion the state is in.
    AtState,
    /// Every MTU on the concentric branch (48), continued across l̇_CE = 0.
    Concentric,
    /// Every MTU on the eccentric branch, continued across l̇_CE = 0.
    Eccentric,
}

impl BranchHold {
    /// The three holds, in the order `synmove stability` reports them.
    pub const ALL: [BranchHold; 3] = [
        BranchHold::AtState,
        BranchHold::Concentric,
        BranchHold::Eccentric,
    ];

    /// Its name on the command line and in reports.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            BranchHold::AtState => "at-state",
            BranchHold::Concentric => "concentric",
            BranchHold::Eccentric => "eccentric",
        }
    }
}

/// [`linearise`] for the closed loop with every MTU held on one force–velocity branch (module
/// docs, "The force–velocity kink"). Returns the Jacobian and the branches held. The loop is
/// left evaluated at `y` on its own branches, as a simulation evaluates it.
///
/// # Errors
/// [`StabilityError::NonFinite`] when a perturbed evaluation is not finite (a held branch whose
/// velocity root does not exist there, say).
pub fn linearise_closed_loop(
    sys: &mut ClosedLoop,
    t: f64,
    y: &[f64],
    history: &History,
    rel_step: f64,
    hold: BranchHold,
) -> Result<(DMatrix<f64>, Vec<Branch>), StabilityError> {
    let mut f = vec![0.0; y.len()];
    // Free branches first: the ones the state itself is on.
    sys.force_branches(None)?;
    sys.rhs(t, y, &mut f, history);
    let n = sys.branches().len();
    let held = match hold {
        BranchHold::AtState => sys.branches().to_vec(),
        BranchHold::Concentric => vec![Branch::Concentric; n],
        BranchHold::Eccentric => vec![Branch::Eccentric; n],
    };
    sys.force_branches(Some(held.clone()))?;
    let j = linearise(sys, t, y, history, rel_step);
    sys.force_branches(None)?;
    let j = j?;
    sys.rhs(t, y, &mut f, history);
    // A perturbed evaluation that failed has already made the Jacobian non-finite; a fault
    // now is the state's own.
    if let Some(e) = sys.take_fault() {
        return Err(e.into());
    }
    Ok((j, held))
}

/// The eigenvalues of `j`, fastest-growing first, complex pairs listed once (with ω ≥ 0); for
/// each the `top` largest eigenvector components.
///
/// # Errors
/// [`StabilityError::Eigen`] when the decomposition fails.
pub fn modes(j: &DMatrix<f64>, top: usize) -> Result<Vec<Mode>, StabilityError> {
    modes_scaled(j, top, None)
}

/// [`modes`], with each eigenvector component divided by `scale[i]` before the dominant ones
/// are picked (a typical magnitude per state, so that states of different units compare: a
/// mode's 0.1 rad of a joint angle against its 1 N m of a torque integral). `None`: raw units.
///
/// # Errors
/// [`StabilityError::Eigen`] when the decomposition fails.
pub fn modes_scaled(
    j: &DMatrix<f64>,
    top: usize,
    scale: Option<&[f64]>,
) -> Result<Vec<Mode>, StabilityError> {
    let n = j.nrows();
    let m = faer::Mat::<f64>::from_fn(n, n, |r, c| j[(r, c)]);
    let eig = m
        .eigen()
        .map_err(|error| StabilityError::Eigen { size: n, error })?;
    let (s, u) = (eig.S(), eig.U());
    let mut out: Vec<Mode> = (0..n)
        .filter(|&i| s[i].im >= 0.0)
        .map(|i| {
            let mut comp: Vec<(usize, f64)> = (0..n)
                .map(|r| {
                    let w = scale.map_or(1.0, |sc| 1.0 / sc[r]);
                    (r, w * (u[(r, i)].re.powi(2) + u[(r, i)].im.powi(2)).sqrt())
                })
                .collect();
            comp.sort_by(|a, b| b.1.total_cmp(&a.1));
            let largest = comp.first().map_or(1.0, |c| c.1.max(f64::MIN_POSITIVE));
            comp.truncate(top);
            for c in &mut comp {
                c.1 /= largest;
            }
            Mode {
                growth_rate: s[i].re,
                angular_frequency: s[i].im,
                dominant: comp,
            }
        })
        .collect();
    out.sort_by(|a, b| b.growth_rate.total_cmp(&a.growth_rate));
    Ok(out)
}
