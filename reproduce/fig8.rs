//! Fig. 8 of Walter et al. (2021): slow and fast squat, J^λθ of the left leg.

#[path = "common.rs"]
mod common;

fn main() -> anyhow::Result<()> {
    let a = common::args()?;
    let slow = common::run("squat-slow", &a)?;
    let fast = common::run("squat-fast", &a)?;
    let (dofs, mtus) = synmove::report::paper::controller_names(&slow)?;
    common::finish(
        &synmove::report::paper::fig8(&slow, &fast, &dofs, &mtus),
        &a,
    )
}
