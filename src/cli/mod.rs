//! Subcommand implementations of the `synmove` binary.

pub mod bench;
pub mod identify;
pub mod muscles;
pub mod scaling;
pub mod stability;
pub mod strength;
pub mod sweep;
pub mod view;
