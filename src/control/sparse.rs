//! The sparsity of the moment-arm matrix ([`SparsePattern`]) and the controller's index
//! layout over DoFs and MTUs ([`ControlLayout`]).

#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use std::ops::Range;

use super::*;

/// The sparsity of R (and so of J^λθ, J^uθ): per MTU, the muscle-actuated DoFs it spans.
///
/// Values of a matrix with this pattern are a flat slice, MTU by MTU, each MTU's entries in the
/// order of its span list; ∂R/∂θ is a flat slice of per-MTU square blocks (its spanned DoFs
/// squared, row-major). For the DHM these are exactly the routing's `r_vals` and `dr_vals`
/// when the spans are given in the routing's order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SparsePattern {
    n_dof: usize,
    start: Vec<usize>,
    dof: Vec<usize>,
    /// The MTU of each entry (entries are grouped by MTU, in MTU order).
    mtu: Vec<usize>,
    dr_start: Vec<usize>,
}

impl SparsePattern {
    /// The pattern of `spans\[k\]` = the DoFs MTU k spans.
    ///
    /// # Errors
    /// [`ControlError::DofIndex`] for a DoF index ≥ `n_dof`, [`ControlError::SpanTwice`] for a
    /// DoF listed twice for one MTU.
    pub fn new(n_dof: usize, spans: &[Vec<usize>]) -> Result<Self, ControlError> {
        let mut start = vec![0];
        let mut dr_start = vec![0];
        let mut dof = Vec::new();
        let mut mtu = Vec::new();
        for (k, s) in spans.iter().enumerate() {
            for (i, &d) in s.iter().enumerate() {
                if d >= n_dof {
                    return Err(ControlError::DofIndex {
                        of: IndexOf::Span(k),
                        dof: d,
                        n_dof,
                    });
                }
                if s[..i].contains(&d) {
                    return Err(ControlError::SpanTwice { mtu: k, dof: d });
                }
            }
            dof.extend_from_slice(s);
            mtu.resize(dof.len(), k);
            start.push(dof.len());
            dr_start.push(dr_start[k] + s.len() * s.len());
        }
        Ok(Self {
            n_dof,
            start,
            dof,
            mtu,
            dr_start,
        })
    }

    /// n_θ.
    #[must_use]
    pub fn n_dof(&self) -> usize {
        self.n_dof
    }
    /// n_MTU.
    #[must_use]
    pub fn n_mtu(&self) -> usize {
        self.start.len() - 1
    }
    /// The number of structural entries.
    #[must_use]
    pub fn nnz(&self) -> usize {
        self.dof.len()
    }
    /// The total length of the ∂R/∂θ blocks.
    #[must_use]
    pub fn dr_len(&self) -> usize {
        self.dr_start[self.n_mtu()]
    }
    /// MTU k's entries.
    #[must_use]
    #[inline]
    pub fn range(&self, k: usize) -> Range<usize> {
        self.start[k]..self.start[k + 1]
    }
    /// MTU k's ∂R/∂θ block.
    #[must_use]
    #[inline]
    pub fn dr_range(&self, k: usize) -> Range<usize> {
        self.dr_start[k]..self.dr_start[k + 1]
    }
    /// The DoF of entry e.
    #[must_use]
    #[inline]
    pub fn dof(&self, e: usize) -> usize {
        self.dof[e]
    }
    /// Every entry's (MTU, DoF), in entry order (grouped by MTU, in MTU order).
    #[inline]
    pub fn entries(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.mtu.iter().copied().zip(self.dof.iter().copied())
    }
    /// MTU k's spanned DoFs.
    #[must_use]
    pub fn spans(&self, k: usize) -> &[usize] {
        &self.dof[self.range(k)]
    }

    /// An n_MTU × n_θ dense matrix (J^λθ's shape) from values in this pattern. Allocates.
    #[must_use]
    pub fn to_dense(&self, vals: &[f64]) -> nalgebra::DMatrix<f64> {
        let mut m = nalgebra::DMatrix::zeros(self.n_mtu(), self.n_dof);
        for k in 0..self.n_mtu() {
            for e in self.range(k) {
                m[(k, self.dof[e])] = vals[e];
            }
        }
        m
    }

    /// Values in this pattern from a dense n_θ × n_MTU moment-arm matrix R (the paper's shape,
    /// (8)); entries outside the pattern are ignored.
    #[must_use]
    pub fn from_dense_moment_arms(&self, r: &nalgebra::DMatrix<f64>) -> Vec<f64> {
        (0..self.n_mtu())
            .flat_map(|k| self.range(k).map(move |e| (k, e)))
            .map(|(k, e)| r[(self.dof[e], k)])
            .collect()
    }
}

/// The DoFs and MTUs the controller works on, in the caller's order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ControlLayout {
    /// The n_θ muscle-actuated DoFs, e.g. `Hp_FE_l`.
    pub dof_names: Vec<String>,
    /// The n_MTU MTUs, e.g. `An_Ex_l`.
    pub mtu_names: Vec<String>,
    /// Per MTU, the DoF whose flexor or extensor it is (its "DoF j" of the co-contraction
    /// basis, [`nullspace`]).
    pub mtu_dof: Vec<usize>,
    /// Per MTU, the DoFs it spans: the sparsity of R, in the order the moment arms are passed.
    pub mtu_spans: Vec<Vec<usize>>,
}

impl ControlLayout {
    /// n_θ.
    #[must_use]
    pub fn n_dof(&self) -> usize {
        self.dof_names.len()
    }
    /// n_MTU.
    #[must_use]
    pub fn n_mtu(&self) -> usize {
        self.mtu_names.len()
    }
    /// The index of a DoF by name.
    #[must_use]
    pub fn dof_index(&self, name: &str) -> Option<usize> {
        self.dof_names.iter().position(|n| n == name)
    }
    /// The index of an MTU by name.
    #[must_use]
    pub fn mtu_index(&self, name: &str) -> Option<usize> {
        self.mtu_names.iter().position(|n| n == name)
    }

    /// Checks the lengths, indices and name uniqueness, and returns R's pattern.
    ///
    /// # Errors
    /// [`ControlError::Length`], [`ControlError::Duplicate`], [`ControlError::DofIndex`] or
    /// [`ControlError::SpanTwice`] naming the first problem.
    pub fn pattern(&self) -> Result<SparsePattern, ControlError> {
        let (n, m) = (self.n_dof(), self.n_mtu());
        Per::Mtu.check(
            &[
                ("layout.mtu_dof", self.mtu_dof.len()),
                ("layout.mtu_spans", self.mtu_spans.len()),
            ],
            m,
        )?;
        let twice = |kind, name: &String| ControlError::Duplicate {
            kind,
            name: name.clone(),
        };
        for (i, name) in self.dof_names.iter().enumerate() {
            if self.dof_names[..i].contains(name) {
                return Err(twice(Per::Dof, name));
            }
        }
        for (i, name) in self.mtu_names.iter().enumerate() {
            if self.mtu_names[..i].contains(name) {
                return Err(twice(Per::Mtu, name));
            }
            if self.mtu_dof[i] >= n {
                return Err(ControlError::DofIndex {
                    of: IndexOf::Mtu(name.clone()),
                    dof: self.mtu_dof[i],
                    n_dof: n,
                });
            }
        }
        SparsePattern::new(n, &self.mtu_spans)
    }
}
