//! Plant.
pub mod contact;
pub mod passive;
pub mod routing;
