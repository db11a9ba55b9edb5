//! The co-contraction basis of a large component on faer's dense kernels: the buffers and
//! workspace allocated at construction ([`Dense`]) and the same steps and errors as the small
//! components' loops.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{ComputeEigenvectors, self_adjoint_evd, self_adjoint_evd_scratch};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};

use super::super::clear_upper_vector_state;
use super::{CoContraction, Component, ControlError, chol_solve};

/// Column-major faer buffers and workspace of one large component.
pub(super) struct Dense {
    /// J (m × n).
    j: Mat<f64>,
    /// JᵀJ (n × n).
    g: Mat<f64>,
    /// G⁻¹ Jᵀ Ind (n × n).
    y: Mat<f64>,
    /// V (m × n).
    v: Mat<f64>,
    /// VᵀV (n × n).
    s: Mat<f64>,
    /// Its eigenvectors (n × n) and eigenvalues (the diagonal of `lam`).
    q: Mat<f64>,
    lam: Mat<f64>,
    /// Q Λ^(−1/2) and (VᵀV)^(−1/2) (n × n).
    qs: Mat<f64>,
    t: Mat<f64>,
    /// E (m × n).
    e: Mat<f64>,
    /// The eigen-decomposition's workspace.
    stack: MemBuffer,
}

impl std::fmt::Debug for Dense {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Dense({} × {})", self.j.nrows(), self.j.ncols())
    }
}

impl Clone for Dense {
    /// Fresh buffers of the same sizes (they hold no state between evaluations).
    fn clone(&self) -> Self {
        Dense::new(self.j.nrows(), self.j.ncols())
    }
}

impl Dense {
    pub(super) fn new(m: usize, n: usize) -> Self {
        let req = self_adjoint_evd_scratch::<f64>(
            n,
            ComputeEigenvectors::Yes,
            Par::Seq,
            Default::default(),
        );
        Self {
            j: Mat::zeros(m, n),
            g: Mat::zeros(n, n),
            y: Mat::zeros(n, n),
            v: Mat::zeros(m, n),
            s: Mat::zeros(n, n),
            q: Mat::zeros(n, n),
            lam: Mat::zeros(n, n),
            qs: Mat::zeros(n, n),
            t: Mat::zeros(n, n),
            e: Mat::zeros(m, n),
            stack: MemBuffer::new(req),
        }
    }
}

impl CoContraction {
    /// [`basis`](Self::basis) for a large component, on faer's dense kernels: the same steps
    /// (G = JᵀJ and its checked Cholesky factor, V = Ind − J G⁻¹ Jᵀ Ind, E = V (VᵀV)^(−1/2) by
    /// a symmetric eigen-decomposition) and the same errors. Allocation-free.
    pub(super) fn basis_large(
        c: &mut Component,
        j_ut: &[f64],
        tol: f64,
        names: &[String],
    ) -> Result<(), ControlError> {
        let (m, n) = (c.m(), c.n());
        let Some(mut dn) = c.dense.take() else {
            return Ok(());
        };
        let r = Self::basis_dense_kernels(c, &mut dn, j_ut, tol, names, m, n);
        c.dense = Some(dn);
        clear_upper_vector_state();
        r
    }

    /// [`basis_large`](Self::basis_large)'s steps on the component's faer buffers.
    fn basis_dense_kernels(
        c: &mut Component,
        dn: &mut Dense,
        j_ut: &[f64],
        tol: f64,
        names: &[String],
        m: usize,
        n: usize,
    ) -> Result<(), ControlError> {
        Self::dense_gram_factor(c, dn, j_ut, tol, names, n)?;
        Self::dense_projections(c, dn, tol, names, m, n)?;
        Self::dense_lowdin(c, dn, tol, names, m, n)
    }

    /// `J^uθ => J (both layouts), G = JᵀJ` and G's checked Cholesky factor in `c.l`.
    fn dense_gram_factor(
        c: &mut Component,
        dn: &mut Dense,
        j_ut: &[f64],
        tol: f64,
        names: &[String],
        n: usize,
    ) -> Result<(), ControlError> {
        c.j.fill(0.0);
        dn.j.fill(0.0);
        for &(row, col, e) in &c.entries {
            c.j[row * n + col] = j_ut[e];
            dn.j[(row, col)] = j_ut[e];
        }
        matmul(
            dn.g.as_mut(),
            Accum::Replace,
            dn.j.transpose(),
            dn.j.as_ref(),
            1.0,
            Par::Seq,
        );
        for a in 0..n {
            for b in 0..=a {
                c.l[a * n + b] = dn.g[(a, b)];
            }
        }
        Self::cholesky(c, tol, names)?;
        Ok(())
    }

    /// `(J, G's factor) => V = Ind − J G⁻¹ Jᵀ Ind` in `c.v`, each column checked to be
    /// non-zero.
    fn dense_projections(
        c: &mut Component,
        dn: &mut Dense,
        tol: f64,
        names: &[String],
        m: usize,
        n: usize,
    ) -> Result<(), ControlError> {
        // Y = G⁻¹ Jᵀ Ind: column a of Jᵀ Ind is the sum of the rows of J assigned to DoF a.
        dn.y.fill(0.0);
        for (row, &a) in c.ind_col.iter().enumerate() {
            if a != usize::MAX {
                for b in 0..n {
                    dn.y[(b, a)] += dn.j[(row, b)];
                }
            }
        }
        for a in 0..n {
            chol_solve(&c.l, n, dn.y.col_as_slice_mut(a));
        }
        // V = Ind − J Y, and each column's check.
        matmul(
            dn.v.as_mut(),
            Accum::Replace,
            dn.j.as_ref(),
            dn.y.as_ref(),
            -1.0,
            Par::Seq,
        );
        for (row, &a) in c.ind_col.iter().enumerate() {
            if a != usize::MAX {
                dn.v[(row, a)] += 1.0;
            }
        }
        for a in 0..n {
            let ind2 = c.ind_col.iter().filter(|&&x| x == a).count() as f64;
            let norm2: f64 = dn.v.col_as_slice(a).iter().map(|x| x * x).sum();
            if !(norm2 > tol * ind2) {
                return Err(ControlError::NoCoContraction {
                    dof: names[c.dofs[a]].clone(),
                });
            }
        }
        for row in 0..m {
            for a in 0..n {
                c.v[row * n + a] = dn.v[(row, a)];
            }
        }
        Ok(())
    }

    /// Löwdin: `V => E = V (VᵀV)^(−1/2)` in `c.e`, by faer's symmetric eigen-decomposition of
    /// VᵀV, its spectrum checked against `tol`.
    fn dense_lowdin(
        c: &mut Component,
        dn: &mut Dense,
        tol: f64,
        names: &[String],
        m: usize,
        n: usize,
    ) -> Result<(), ControlError> {
        // Löwdin: E = V (VᵀV)^(−1/2).
        matmul(
            dn.s.as_mut(),
            Accum::Replace,
            dn.v.transpose(),
            dn.v.as_ref(),
            1.0,
            Par::Seq,
        );
        let dependent = |c: &Component| ControlError::DependentCoContraction {
            dofs: c
                .dofs
                .iter()
                .map(|&d| names[d].as_str())
                .collect::<Vec<_>>()
                .join(", "),
        };
        if self_adjoint_evd(
            dn.s.as_ref(),
            dn.lam.as_mut().diagonal_mut(),
            Some(dn.q.as_mut()),
            Par::Seq,
            MemStack::new(&mut dn.stack),
            Default::default(),
        )
        .is_err()
        {
            return Err(dependent(c));
        }
        let (mut lmin, mut lmax) = (f64::INFINITY, 0.0_f64);
        for k in 0..n {
            let l = dn.lam[(k, k)];
            c.lam[k] = l;
            lmin = lmin.min(l);
            lmax = lmax.max(l);
        }
        if !(lmin > tol * lmax) {
            return Err(dependent(c));
        }
        for k in 0..n {
            let w = 1.0 / dn.lam[(k, k)].sqrt();
            for a in 0..n {
                dn.qs[(a, k)] = dn.q[(a, k)] * w;
            }
        }
        matmul(
            dn.t.as_mut(),
            Accum::Replace,
            dn.qs.as_ref(),
            dn.q.transpose(),
            1.0,
            Par::Seq,
        );
        matmul(
            dn.e.as_mut(),
            Accum::Replace,
            dn.v.as_ref(),
            dn.t.as_ref(),
            1.0,
            Par::Seq,
        );
        for row in 0..m {
            for b in 0..n {
                c.e[row * n + b] = dn.e[(row, b)];
            }
        }
        Ok(())
    }
}
