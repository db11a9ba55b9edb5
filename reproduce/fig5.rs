//! Fig. 5 of Walter et al. (2021): quiet upright stance, 10–30 s.

#[path = "common.rs"]
mod common;

fn main() -> anyhow::Result<()> {
    common::main("fig5")
}
