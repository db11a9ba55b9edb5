//! Fig. 7 of Walter et al. (2021): joint co-contraction ζ^θ = −0.05, 0, 0.2.

#[path = "common.rs"]
mod common;

use synmove::report::paper::{COCONTRACTION, fig7};

fn main() -> anyhow::Result<()> {
    let a = common::args()?;
    let runs = COCONTRACTION
        .iter()
        .map(|(name, _, _)| common::run(name, &a))
        .collect::<anyhow::Result<Vec<_>>>()?;
    common::finish(&fig7(&[&runs[0], &runs[1], &runs[2]]), &a)
}
