//! Identification of model parameters within declared bounds on training scenarios, validated
//! on held-out ones.
//!
//! - [`cmaes`]: the optimiser, CMA-ES with an ask/tell interface and a serialisable state.

pub mod cmaes;
