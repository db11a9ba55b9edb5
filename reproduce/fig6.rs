//! Fig. 6 of Walter et al. (2021): stance with stimulation noise, redrawn after every tenth
//! integration step as the paper says (`--set noise.redraw=period` for every 10 ms).
//!
//! `--set noise.…` overrides apply to the noise run only; every other override to both runs
//! (the unperturbed stance is the comparison).

#[path = "common.rs"]
mod common;

fn main() -> anyhow::Result<()> {
    let a = common::args()?;
    let noise = common::run("noise", &a)?;
    let mut plain = a.clone();
    plain.sets.retain(|s| !s.trim_start().starts_with("noise."));
    let stance = common::run("stance", &plain)?;
    common::finish(&synmove::report::paper::fig6(&noise, &stance), &a)
}
