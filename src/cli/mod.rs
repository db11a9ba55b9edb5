//! Subcommand implementations of the `synmove` binary.

pub mod args;
pub mod bench;
pub mod curves;
pub mod draw;
pub mod identify;
pub mod interrupt;
pub mod model;
pub mod muscles;
pub mod run;
pub mod scaling;
pub mod stability;
pub mod strength;
pub mod sweep;
pub mod view;
