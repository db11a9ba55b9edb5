//! Subcommand implementations of the `synmove` binary.

pub mod bench;
pub mod draw;
pub mod identify;
pub mod model;
pub mod muscles;
pub mod run;
pub mod scaling;
pub mod stability;
pub mod strength;
pub mod sweep;
pub mod view;
