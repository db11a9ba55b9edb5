//! Plant.

pub mod activation;
pub mod contact;
pub mod muscle;
pub mod passive;
pub mod routing;
