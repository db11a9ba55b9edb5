//! Fig. 7 of Walter et al. (2021): joint co-contraction ζ^θ = −0.05, 0, 0.2.

#[path = "common.rs"]
mod common;

fn main() -> anyhow::Result<()> {
    common::main("fig7")
}
