//! One component's co-contraction basis on faer's dense kernels: the buffers and workspace
//! allocated at construction ([`Dense`]) and the three steps of the module doc, each with its
//! check. Nothing here allocates after [`Dense::new`] but the diagnostics'
//! [`Dense::pseudo_inverse`].

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::{
    LltRegularization, cholesky_in_place, cholesky_in_place_scratch,
};
use faer::linalg::cholesky::llt::solve::{solve_in_place, solve_in_place_scratch};
use faer::linalg::evd::{ComputeEigenvectors, self_adjoint_evd, self_adjoint_evd_scratch};
use faer::{Mat, MatMut, MatRef, Par};

/// Column-major faer buffers and workspace of one component (m MTUs × n DoFs).
pub(super) struct Dense {
    /// J_c (m × n).
    j: Mat<f64>,
    /// G = J_cᵀ J_c (n × n); after [`gram_factor`](Self::gram_factor) its Cholesky factor L
    /// in the lower triangle.
    l: Mat<f64>,
    /// G⁻¹ J_cᵀ Ind (n × n).
    y: Mat<f64>,
    /// V = Ind − J_c Y (m × n).
    v: Mat<f64>,
    /// VᵀV (n × n).
    s: Mat<f64>,
    /// Its eigenvectors (n × n) and eigenvalues (the diagonal of `lam`).
    q: Mat<f64>,
    lam: Mat<f64>,
    /// Q Λ^(−1/2) and (VᵀV)^(−1/2) (n × n).
    qs: Mat<f64>,
    t: Mat<f64>,
    /// E = V (VᵀV)^(−1/2) (m × n).
    e: Mat<f64>,
    /// The factorisations' workspace.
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
    /// Buffers for m MTUs and n DoFs, and the workspace of the Cholesky factor, its solves and
    /// the eigen-decomposition.
    pub(super) fn new(m: usize, n: usize) -> Self {
        let req = StackReq::any_of(&[
            cholesky_in_place_scratch::<f64>(n, Par::Seq, Default::default()),
            solve_in_place_scratch::<f64>(n, n, Par::Seq),
            self_adjoint_evd_scratch::<f64>(
                n,
                ComputeEigenvectors::Yes,
                Par::Seq,
                Default::default(),
            ),
        ]);
        Self {
            j: Mat::zeros(m, n),
            l: Mat::zeros(n, n),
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

    /// The basis E (m × n), column a = e_a of the component's DoF a.
    pub(super) fn basis(&self) -> MatRef<'_, f64> {
        self.e.as_ref()
    }

    /// `J^uθ => J_c`: the component's entries (local row, local column, pattern entry).
    pub(super) fn gather(&mut self, entries: &[(usize, usize, usize)], j_ut: &[f64]) {
        self.j.fill(0.0);
        for &(row, col, e) in entries {
            self.j[(row, col)] = j_ut[e];
        }
    }

    /// `J_c => G = J_cᵀ J_c => L` (Cholesky, in place), with the rank check: a pivot L_aa²
    /// at or below `tol` times G's largest diagonal entry is `Err((a, pivot / max))` (the
    /// relative pivot is 0 where faer found it not positive).
    pub(super) fn gram_factor(&mut self, tol: f64) -> Result<(), (usize, f64)> {
        let n = self.l.ncols();
        gram(self.l.as_mut(), self.j.as_ref());
        let max_diag = (0..n).fold(0.0_f64, |x, a| x.max(self.l[(a, a)]));
        let factored = cholesky_in_place(
            self.l.as_mut(),
            LltRegularization::default(),
            Par::Seq,
            MemStack::new(&mut self.stack),
            Default::default(),
        );
        let relative = |d: f64| if max_diag > 0.0 { d / max_diag } else { 0.0 };
        match factored {
            Err(faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index }) => {
                Err((index, 0.0))
            }
            Ok(_) => {
                for a in 0..n {
                    let d = self.l[(a, a)] * self.l[(a, a)];
                    if !(d > tol * max_diag) {
                        return Err((a, relative(d)));
                    }
                }
                Ok(())
            }
        }
    }

    /// `(J_c, L) => V = Ind − J_c G⁻¹ J_cᵀ Ind`, each column a checked to keep more than
    /// `tol` of the squared norm of DoF a's indicator (`Err(a)` otherwise). `ind_col` is each
    /// MTU row's DoF column (`usize::MAX`: none).
    pub(super) fn projections(&mut self, ind_col: &[usize], tol: f64) -> Result<(), usize> {
        let n = self.j.ncols();
        // Y = G⁻¹ Jᵀ Ind: column a of Jᵀ Ind is the sum of the rows of J assigned to DoF a.
        self.y.fill(0.0);
        for (row, &a) in ind_col.iter().enumerate() {
            if a != usize::MAX {
                for b in 0..n {
                    self.y[(b, a)] += self.j[(row, b)];
                }
            }
        }
        solve_in_place(
            self.l.as_ref(),
            self.y.as_mut(),
            Par::Seq,
            MemStack::new(&mut self.stack),
        );
        product(self.v.as_mut(), self.j.as_ref(), self.y.as_ref(), -1.0);
        for (row, &a) in ind_col.iter().enumerate() {
            if a != usize::MAX {
                self.v[(row, a)] += 1.0;
            }
        }
        for a in 0..n {
            let ind2 = ind_col.iter().filter(|&&x| x == a).count() as f64;
            let norm2: f64 = self.v.col_as_slice(a).iter().map(|x| x * x).sum();
            if !(norm2 > tol * ind2) {
                return Err(a);
            }
        }
        Ok(())
    }

    /// Löwdin: `V => E = V (VᵀV)^(−1/2)` by faer's symmetric eigen-decomposition of VᵀV;
    /// `Err(())` when it fails or its smallest eigenvalue is at or below `tol` times its
    /// largest (the directions are dependent).
    pub(super) fn lowdin(&mut self, tol: f64) -> Result<(), ()> {
        let n = self.v.ncols();
        gram(self.s.as_mut(), self.v.as_ref());
        self_adjoint_evd(
            self.s.as_ref(),
            self.lam.as_mut().diagonal_mut(),
            Some(self.q.as_mut()),
            Par::Seq,
            MemStack::new(&mut self.stack),
            Default::default(),
        )
        .map_err(|_| ())?;
        let (mut lmin, mut lmax) = (f64::INFINITY, 0.0_f64);
        for k in 0..n {
            let l = self.lam[(k, k)];
            lmin = lmin.min(l);
            lmax = lmax.max(l);
        }
        if !(lmin > tol * lmax) {
            return Err(());
        }
        for k in 0..n {
            let w = 1.0 / self.lam[(k, k)].sqrt();
            for a in 0..n {
                self.qs[(a, k)] = self.q[(a, k)] * w;
            }
        }
        product(self.t.as_mut(), self.qs.as_ref(), self.q.transpose(), 1.0);
        product(self.e.as_mut(), self.v.as_ref(), self.t.as_ref(), 1.0);
        Ok(())
    }

    /// J_c† = G⁻¹ J_cᵀ (n × m) from the factor L (after [`gram_factor`](Self::gram_factor)).
    /// Allocates: for diagnostics.
    pub(super) fn pseudo_inverse(&self) -> Mat<f64> {
        let mut p = self.j.transpose().to_owned();
        let mut stack = MemBuffer::new(solve_in_place_scratch::<f64>(
            p.nrows(),
            p.ncols(),
            Par::Seq,
        ));
        solve_in_place(
            self.l.as_ref(),
            p.as_mut(),
            Par::Seq,
            MemStack::new(&mut stack),
        );
        p
    }
}

/// `out = aᵀ a`, both triangles. A plain loop: faer's `matmul` costs more in dispatch than the
/// product of the components' few rows and columns (measured, docs/performance.md).
fn gram(mut out: MatMut<'_, f64>, a: MatRef<'_, f64>) {
    let n = a.ncols();
    for c in 0..n {
        for r in 0..=c {
            let s: f64 = a
                .col(r)
                .iter()
                .zip(a.col(c).iter())
                .map(|(x, y)| x * y)
                .sum();
            out[(r, c)] = s;
            out[(c, r)] = s;
        }
    }
}

/// `out = alpha · a b`, as [`gram`] a plain loop.
fn product(mut out: MatMut<'_, f64>, a: MatRef<'_, f64>, b: MatRef<'_, f64>, alpha: f64) {
    for c in 0..b.ncols() {
        for r in 0..a.nrows() {
            let mut s = 0.0;
            for k in 0..a.ncols() {
                s += a[(r, k)] * b[(k, c)];
            }
            out[(r, c)] = alpha * s;
        }
    }
}
