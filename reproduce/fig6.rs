//! Fig. 6 of Walter et al. (2021): stance with stimulation noise, redrawn after every tenth
//! integration step as the paper says (`--set noise.redraw=period` for every 10 ms).
//!
//! `--set noise.…` overrides apply to the noise run only; every other override to both runs
//! (the unperturbed stance is the comparison).

#[path = "common.rs"]
mod common;

fn main() -> anyhow::Result<()> {
    common::main("fig6")
}
