//! The integrators' options: tolerances, the error norm, step limits, history length and
//! step budget, and their validation.

use super::OdeError;

/// A tolerance: one value for all components or one per component.
#[derive(Clone, Debug, PartialEq)]
pub enum Tolerance {
    /// The same value for every component.
    Scalar(f64),
    /// One value per component (length = dimension).
    PerComponent(Vec<f64>),
}

impl Tolerance {
    fn expand(&self, dim: usize, what: &'static str) -> Result<Vec<f64>, OdeError> {
        let v = match self {
            Tolerance::Scalar(x) => vec![*x; dim],
            Tolerance::PerComponent(v) => {
                if v.len() != dim {
                    return Err(OdeError::InvalidOptions(what));
                }
                v.clone()
            }
        };
        if v.iter().any(|x| !x.is_finite() || *x < 0.0) {
            return Err(OdeError::InvalidOptions(what));
        }
        Ok(v)
    }
}

/// Norm in which the weighted local error estimate is measured.
///
/// Each component's error is divided by its weight `rtol_i·|y_i| + atol_i` and the step is
/// accepted when the norm of these ratios is at most 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ErrorNorm {
    /// Euclidean norm, as in S&G's STEP (and therefore as in the paper's integration). Strict for
    /// large systems: a uniform error ε in all n components measures √n·ε.
    #[default]
    Euclidean,
    /// Root mean square (Euclidean / √n), as in Hairer's codes; independent of the dimension.
    Rms,
}

impl ErrorNorm {
    /// Factor applied to the sum of squares before the square root.
    pub(crate) fn sum_scale(self, dim: usize) -> f64 {
        match self {
            ErrorNorm::Euclidean => 1.0,
            ErrorNorm::Rms => 1.0 / dim as f64,
        }
    }
}

/// Integrator options. The defaults are the paper's settings except for the maximum step.
#[derive(Clone, Debug, PartialEq)]
pub struct OdeOptions {
    /// Relative tolerance (default 1e-6).
    pub rtol: Tolerance,
    /// Absolute tolerance (default 1e-6); must be positive in every component.
    pub atol: Tolerance,
    /// Maximum step size (default ∞; the paper uses 1 ms).
    pub h_max: f64,
    /// Initial step size; `None` lets the method choose (S&G: from the norm of the derivative).
    pub h_init: Option<f64>,
    /// Maximum number of steps per call of [`Integrator::advance`](super::Integrator::advance) (default 100 000).
    pub max_steps: u64,
    /// Time tolerance of event location in s (default 1e-10): the bracket around a root is
    /// shrunk below this width; the event is placed at its late end.
    pub event_tol: f64,
    /// Number of sub-intervals of every step on which event functions are sampled (default 1:
    /// only the step's endpoints). Values > 1 catch pairs of crossings inside one step.
    pub event_samples: usize,
    /// Iteration cap of the root finder (default 200; bisection guarantees convergence well
    /// before that for any step/tolerance ratio up to 2^50).
    pub max_root_iterations: usize,
    /// Capacity of the history of past steps, in steps (default 0 = no history). Delayed reads
    /// need `history_steps ≥ δ_max / h_min`; memory is `history_steps · dim · 14` floats for
    /// Adams, `· 5` for Dormand–Prince.
    pub history_steps: usize,
    /// Norm of the weighted error estimate (default Euclidean, as in S&G).
    pub norm: ErrorNorm,
}

impl Default for OdeOptions {
    fn default() -> Self {
        OdeOptions {
            rtol: Tolerance::Scalar(1e-6),
            atol: Tolerance::Scalar(1e-6),
            h_max: f64::INFINITY,
            h_init: None,
            max_steps: 100_000,
            event_tol: 1e-10,
            event_samples: 1,
            max_root_iterations: 200,
            history_steps: 0,
            norm: ErrorNorm::Euclidean,
        }
    }
}

impl OdeOptions {
    /// Defaults with scalar tolerances.
    #[must_use]
    pub fn with_tol(rtol: f64, atol: f64) -> Self {
        OdeOptions {
            rtol: Tolerance::Scalar(rtol),
            atol: Tolerance::Scalar(atol),
            ..OdeOptions::default()
        }
    }

    /// The paper's settings: rtol = atol = 1e-6, maximum step 1 ms.
    #[must_use]
    pub fn paper() -> Self {
        OdeOptions {
            h_max: 1e-3,
            ..OdeOptions::with_tol(1e-6, 1e-6)
        }
    }

    /// Check the options and expand the tolerances to `dim` components.
    pub(crate) fn validate(&self, dim: usize) -> Result<(Vec<f64>, Vec<f64>), OdeError> {
        if dim == 0 {
            return Err(OdeError::InvalidOptions("dimension must be positive"));
        }
        let rtol = self
            .rtol
            .expand(dim, "rtol must be finite, >= 0, one per component")?;
        let atol = self
            .atol
            .expand(dim, "atol must be finite, >= 0, one per component")?;
        if atol.iter().any(|a| *a <= 0.0) {
            return Err(OdeError::InvalidOptions(
                "atol must be positive in every component",
            ));
        }
        if self.h_max.is_nan() || self.h_max <= 0.0 {
            return Err(OdeError::InvalidOptions("h_max must be positive"));
        }
        if let Some(h) = self.h_init
            && !(h > 0.0 && h.is_finite())
        {
            return Err(OdeError::InvalidOptions(
                "h_init must be positive and finite",
            ));
        }
        if !(self.event_tol > 0.0 && self.event_tol.is_finite()) {
            return Err(OdeError::InvalidOptions(
                "event_tol must be positive and finite",
            ));
        }
        if self.event_samples == 0 || self.max_root_iterations == 0 || self.max_steps == 0 {
            return Err(OdeError::InvalidOptions(
                "event_samples, max_root_iterations and max_steps must be positive",
            ));
        }
        Ok((rtol, atol))
    }
}
