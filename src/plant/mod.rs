//! Plant.

pub mod activation;
pub mod muscle;
