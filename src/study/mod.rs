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
//! `sim` and writes through `report`; neither of them knows it.

pub mod claims;
pub mod identify;
pub mod paper;
pub mod sweep;
