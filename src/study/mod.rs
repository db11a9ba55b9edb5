//! What is asked of runs for the paper's sake: the reproductions of Figs. 5–8, the paper's
//! claims on them, and sweeps of runs and of whole figures.
//!
//! - [`paper`]: the figures' scenarios, columns and metrics, the comparison with the paper and
//!   the golden files;
//! - [`claims`]: the paper's qualitative claims evaluated on a figure's metrics;
//! - [`identify`]: CMA-ES over declared parameters on the training scenarios, validated on
//!   held-out ones;
//! - [`sweep`]: parameter grids (of scenarios or of figures) run in parallel, sharded, one CSV
//!   row per run.
//!
//! `study` sits above [`report`](crate::report) and [`sim`](crate::sim): it simulates through
//! `sim` and writes through `report`; neither of them knows it. Its errors are [`StudyError`]:
//! a run's [`SimError`], or what the figures, the claims and the refits ask of the runs.

pub mod claims;
pub mod identify;
pub mod paper;
pub mod sweep;

use crate::sim::SimError;

/// What can go wrong in a study: a run's own error, or what the paper's figures, the claims'
/// bounds and an identification's refits ask of the runs.
#[derive(Debug, Clone, thiserror::Error)]
pub enum StudyError {
    /// A scenario or its model cannot be set up, or a closed loop cannot be built.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Not one of the paper's figures.
    #[error("no figure `{0}` (fig5 … fig8)")]
    NoFigure(String),
    /// A figure built from the wrong number of runs.
    #[error("{fig} takes {want} runs, got {got}")]
    FigureRuns {
        /// The figure.
        fig: String,
        /// Its number of runs.
        want: usize,
        /// The runs given.
        got: usize,
    },
    /// One of a figure's scenarios cannot be set up.
    #[error("scenario {name}")]
    FigureScenario {
        /// The scenario.
        name: String,
        /// Why.
        #[source]
        source: Box<SimError>,
    },
    /// The paper's claim bounds (`golden/paper.toml`, `[claims]`) cannot be read.
    #[error(transparent)]
    Claims(#[from] claims::ClaimsError),
    /// The strength data of an identification's candidate cannot be refitted.
    #[error("the strength data cannot be refitted")]
    Refit(#[from] identify::RefitError),
}
