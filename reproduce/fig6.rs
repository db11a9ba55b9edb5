//! Fig. 6 of Walter et al. (2021): stance with 100 Hz stimulation noise.

#[path = "common.rs"]
mod common;

fn main() -> anyhow::Result<()> {
    let a = common::args()?;
    let noise = common::run("noise", &a)?;
    let stance = common::run("stance", &a)?;
    common::finish(&synmove::report::paper::fig6(&noise, &stance), &a)
}
