//! Shards: a slice of a sweep's runs, so that several machines can share one grid.

use super::*;

/// A slice of a sweep: shard `index` of `count`, both counted from 1 (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which shard, 1 … `count`.
    pub index: usize,
    /// How many shards.
    pub count: usize,
}

impl Shard {
    /// The whole grid as one shard.
    #[must_use]
    pub fn whole() -> Self {
        Self { index: 1, count: 1 }
    }

    /// The run numbers of this shard of a grid of `n` runs: ⌊(i−1)n/c⌋+1 … ⌊in/c⌋ as a
    /// half-open range (possibly empty when there are more shards than runs).
    #[must_use]
    pub fn runs(&self, n: usize) -> Range<usize> {
        let c = self.count.max(1) as u128;
        let at = |k: usize| (k as u128 * n as u128 / c) as usize;
        at(self.index.saturating_sub(1)) + 1..at(self.index) + 1
    }
}

impl FromStr for Shard {
    type Err = String;

    /// Parses `i/n` with 1 ≤ i ≤ n.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let form = || format!("`{s}` is not of the form i/n (e.g. 1/2: the first of two shards)");
        let (i, n) = s.split_once('/').ok_or_else(form)?;
        let i: usize = i.trim().parse().map_err(|_| form())?;
        let n: usize = n.trim().parse().map_err(|_| form())?;
        if n == 0 {
            return Err(format!("`{s}`: the number of shards n must be at least 1"));
        }
        if i == 0 || i > n {
            return Err(format!(
                "`{s}`: shards are numbered 1 … n, so i must lie in 1 … {n} (got {i})"
            ));
        }
        Ok(Self { index: i, count: n })
    }
}
