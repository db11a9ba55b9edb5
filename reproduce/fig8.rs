//! Fig. 8 of Walter et al. (2021): slow and fast squat, J^λθ of the left leg.

#[path = "common.rs"]
mod common;

fn main() -> anyhow::Result<()> {
    common::main("fig8")
}
