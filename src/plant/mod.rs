//! Plant.
pub mod contact;
pub mod passive;
