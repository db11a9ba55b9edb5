//! # synmove
//!
//! A muscle-driven, three-dimensional human body under the hierarchical control architecture of
//! Walter, Günther, Haeufle & Schmitt (2021), *A geometry- and muscle-based control architecture
//! for synthesising biological movement*, Biol Cybern 115:7–37.
//!
//! The crate is organised after the paper:
//!
//! - [`plant`]: the musculo-skeletal model of Sect. 2.1 (rigid bodies, MTUs, activation,
//!   routing, passive joint torques, foot–ground contacts).
//! - [`control`]: the hierarchical control architecture of Sect. 2.2 (Fig. 4): conceptional,
//!   transformational and structural layers, movement concepts.
//! - [`ode`]: the integrators (Shampine–Gordon variable-order Adams, Dormand–Prince 5(4)) with
//!   dense output and event location.
//! - [`model`]: model files (TOML), their validation, and the embedded default model.
//! - [`sim`]: the closed loop of plant, controller and integrator: scenarios, runs, traces.
//! - [`report`]: figures, traces and metrics, written atomically.
//! - [`study`]: the paper's figures and claims, and sweeps over scenarios and figures.
//! - [`layout`]: named state vectors (the controller's states, the closed loop's state), for
//!   every layer.
//!
//! SI units and radians are used throughout; degrees appear only at file and plot edges.

#![deny(missing_docs)]

pub mod control;
pub mod layout;
pub mod model;
pub mod ode;
pub mod plant;
pub mod report;
pub mod sim;
pub mod study;
