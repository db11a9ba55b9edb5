//! Joint co-contraction (Sect. 2.2.2d): the pseudo-inverse J^uθ† (35), a basis {e_j} of its
//! kernel (34) with one vector per muscle-actuated DoF, and u_θ^coc = Σ ζ^θ_j e_j (36).
//!
//! # Structure used
//! J^uθ (n_MTU × n_θ) has R's sparsity. Its DoFs fall into *components*: two DoFs are in one
//! component when an MTU spans both or is assigned to one and spans the other (for the DHM,
//! the components are the joints: {Hp AA, Hp FE}, {Kn}, …). JᵀJ is block diagonal over the
//! components, so (35) and the kernel are computed per component on small dense blocks
//! (m MTUs × n DoFs, at most 4 × 2 for the DHM), never on the 36 × 18 whole. Nothing assumes
//! mono-articular MTUs: a bi-articular MTU merges the components it connects.
//!
//! # Method
//! Per component: G = J_cᵀ J_c by Cholesky with a rank check (a pivot below `tol` times the
//! largest diagonal entry of G is an error naming the DoF), so that J† = G⁻¹ J_cᵀ exists (35).
//! ker(J†) = ker(Jᵀ), of dimension n_MTU − n_θ. Its projector is P = I − J G⁻¹ Jᵀ.
//!
//! # The rule for e_j
//! Let 1_j be the indicator of DoF j's MTUs (those whose `mtu_dof` is j: its flexor and
//! extensor). Then v_j = P 1_j is the kernel vector closest to "stimulate DoF j's MTUs
//! equally": the least-squares correction of 1_j that produces no joint-angle change. For a
//! one-DoF joint with two mono-articular MTUs of moment arms a < 0 < b it is
//! (b(b − a), a(a − b))/(a² + b²): both entries positive, so ζ^θ_j > 0 means more
//! co-contraction at joint j. The set {v_j} of a component is orthonormalised symmetrically
//! (Löwdin): E = V (VᵀV)^(−1/2). Among all orthonormal sets it minimises Σ‖e_j − v_j/…‖, keeps
//! every e_j closest to its own v_j, and, unlike Gram–Schmidt, does not depend on the DoF order.
//! For disjoint one-DoF joints the v_j are already orthogonal and E is just V normalised.
//! Where an MTU of DoF j also has an arm at DoF i of the same joint (FE MTUs at the hip get a
//! small AA arm off neutral), co-contracting DoF j's MTUs also changes the torque at i, and e_j
//! then carries small compensating entries on DoF i's MTUs.
//!
//! Only components with a nonzero ζ^θ_j are computed in a controller evaluation (none with the
//! paper's default ζ^θ = 0); [`CoContraction::compute_all`] computes all for diagnostics.
//! Buffers are allocated once; evaluation allocates nothing.
//!
//! # Cost, and large components
//! A component of n DoFs and m MTUs costs O(m n²) for JᵀJ, the projections and the products
//! with V, and O(n³) for the Cholesky factor and the eigen-decomposition of VᵀV: cubic in the
//! component's size, linear in their number. Mono-articular MTUs keep the components at the
//! joints (n ≤ 2), so the whole basis is linear in the model; bi-articular MTUs over
//! consecutive joints merge a whole serial chain into one component, and the cost grows with
//! the cube of the chain length. Components of more than [`LARGE_COMPONENT`] DoFs are
//! therefore computed with faer's dense kernels (blocked products, a Householder
//! tridiagonalisation for the symmetric eigen-decomposition instead of cyclic Jacobi sweeps)
//! on buffers and a workspace allocated at construction; the small ones (all of the DHM's)
//! keep the plain loops below, so their results are unchanged to the bit.

use nalgebra::DMatrix;

use super::{ControlError, SparsePattern};

mod dense;
#[cfg(test)]
mod tests;

use dense::Dense;

/// Components with more DoFs than this are computed by faer's dense kernels.
pub const LARGE_COMPONENT: usize = 6;

#[derive(Debug, Clone)]
struct Component {
    dofs: Vec<usize>,
    mtus: Vec<usize>,
    /// (local MTU row, local DoF column, pattern entry).
    entries: Vec<(usize, usize, usize)>,
    /// m × n, row-major: 1 where MTU row belongs to DoF column.
    indicator: Vec<f64>,
    j: Vec<f64>,
    l: Vec<f64>,
    v: Vec<f64>,
    s: Vec<f64>,
    q: Vec<f64>,
    lam: Vec<f64>,
    t: Vec<f64>,
    e: Vec<f64>,
    y: Vec<f64>,
    w: Vec<f64>,
    /// Per local MTU row, the local DoF column it is assigned to (`usize::MAX`: none).
    ind_col: Vec<usize>,
    /// The faer path's buffers, for components of more than [`LARGE_COMPONENT`] DoFs.
    dense: Option<Box<Dense>>,
}

impl Component {
    fn m(&self) -> usize {
        self.mtus.len()
    }
    fn n(&self) -> usize {
        self.dofs.len()
    }
}

/// The co-contraction workspace: the component structure of J^uθ and its per-component
/// factors and kernel bases.
#[derive(Debug, Clone)]
pub struct CoContraction {
    comps: Vec<Component>,
    n_dof: usize,
    n_mtu: usize,
    tol: f64,
}

fn find(parent: &mut [usize], mut x: usize) -> usize {
    while parent[x] != x {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    x
}

impl CoContraction {
    /// Builds the components from the sparsity and each MTU's DoF; `tol` is the relative rank
    /// tolerance of the Cholesky pivots and of the basis Gram matrix.
    #[must_use]
    pub fn new(pattern: &SparsePattern, mtu_dof: &[usize], tol: f64) -> Self {
        let n_dof = pattern.n_dof();
        let n_mtu = pattern.n_mtu();
        let mut parent: Vec<usize> = (0..n_dof).collect();
        for m in 0..n_mtu {
            let a = find(&mut parent, mtu_dof[m]);
            for e in pattern.range(m) {
                let b = find(&mut parent, pattern.dof(e));
                if a != b {
                    parent[b] = a;
                }
            }
        }
        let mut root_comp = vec![usize::MAX; n_dof];
        let mut comps: Vec<Component> = Vec::new();
        for d in 0..n_dof {
            let r = find(&mut parent, d);
            if root_comp[r] == usize::MAX {
                root_comp[r] = comps.len();
                comps.push(Component {
                    dofs: Vec::new(),
                    mtus: Vec::new(),
                    entries: Vec::new(),
                    indicator: Vec::new(),
                    j: Vec::new(),
                    l: Vec::new(),
                    v: Vec::new(),
                    s: Vec::new(),
                    q: Vec::new(),
                    lam: Vec::new(),
                    t: Vec::new(),
                    e: Vec::new(),
                    y: Vec::new(),
                    w: Vec::new(),
                    ind_col: Vec::new(),
                    dense: None,
                });
            }
            comps[root_comp[r]].dofs.push(d);
        }
        for m in 0..n_mtu {
            let c = root_comp[find(&mut parent, mtu_dof[m])];
            comps[c].mtus.push(m);
        }
        for c in &mut comps {
            let (m, n) = (c.m(), c.n());
            for (row, &mtu) in c.mtus.iter().enumerate() {
                for e in pattern.range(mtu) {
                    let col = c.dofs.iter().position(|&d| d == pattern.dof(e));
                    if let Some(col) = col {
                        c.entries.push((row, col, e));
                    }
                }
            }
            c.indicator = vec![0.0; m * n];
            c.ind_col = vec![usize::MAX; m];
            for (row, &mtu) in c.mtus.iter().enumerate() {
                if let Some(col) = c.dofs.iter().position(|&d| d == mtu_dof[mtu]) {
                    c.indicator[row * n + col] = 1.0;
                    c.ind_col[row] = col;
                }
            }
            if n > LARGE_COMPONENT {
                c.dense = Some(Box::new(Dense::new(m, n)));
            }
            c.j = vec![0.0; m * n];
            c.l = vec![0.0; n * n];
            c.v = vec![0.0; m * n];
            c.s = vec![0.0; n * n];
            c.q = vec![0.0; n * n];
            c.lam = vec![0.0; n];
            c.t = vec![0.0; n * n];
            c.e = vec![0.0; m * n];
            c.y = vec![0.0; n];
            c.w = vec![0.0; n];
        }
        Self {
            comps,
            n_dof,
            n_mtu,
            tol,
        }
    }

    /// The components as (DoFs, MTUs), for documentation and tests.
    pub fn components(&self) -> impl Iterator<Item = (&[usize], &[usize])> {
        self.comps
            .iter()
            .map(|c| (c.dofs.as_slice(), c.mtus.as_slice()))
    }

    /// Adds u_θ^coc = Σ ζ^θ_j e_j (36) to `u_coc`, computing the kernel basis of every
    /// component that has a nonzero ζ^θ_j. `j_ut` is J^uθ in the pattern's order.
    ///
    /// # Errors
    /// As [`compute_all`](Self::compute_all), for the components computed.
    pub fn add_contribution(
        &mut self,
        j_ut: &[f64],
        zeta_theta: &[f64],
        dof_names: &[String],
        u_coc: &mut [f64],
    ) -> Result<(), ControlError> {
        let tol = self.tol;
        for c in &mut self.comps {
            if c.dofs.iter().all(|&d| zeta_theta[d] == 0.0) {
                continue;
            }
            Self::basis(c, j_ut, tol, dof_names)?;
            let n = c.n();
            for (row, &mtu) in c.mtus.iter().enumerate() {
                let mut s = 0.0;
                for (col, &d) in c.dofs.iter().enumerate() {
                    s += c.e[row * n + col] * zeta_theta[d];
                }
                u_coc[mtu] += s;
            }
        }
        Ok(())
    }

    /// Factors every component of J^uθ and computes its kernel basis, whatever ζ^θ.
    ///
    /// # Errors
    /// [`ControlError::RankDeficient`] when J^uθ lacks full column rank at a DoF,
    /// [`ControlError::NoCoContraction`] when DoF j's indicator lies in the range of J^uθ (its
    /// MTUs cannot co-contract without moving a joint), and
    /// [`ControlError::DependentCoContraction`] when a component's kernel has fewer dimensions
    /// than DoFs.
    pub fn compute_all(&mut self, j_ut: &[f64], dof_names: &[String]) -> Result<(), ControlError> {
        let tol = self.tol;
        for c in &mut self.comps {
            Self::basis(c, j_ut, tol, dof_names)?;
        }
        Ok(())
    }

    /// The basis as a dense n_MTU × n_θ matrix, column j = e_j (after
    /// [`compute_all`](Self::compute_all)). Allocates: for diagnostics and tests.
    #[must_use]
    pub fn basis_dense(&self) -> DMatrix<f64> {
        let mut b = DMatrix::zeros(self.n_mtu, self.n_dof);
        for c in &self.comps {
            let n = c.n();
            for (row, &mtu) in c.mtus.iter().enumerate() {
                for (col, &d) in c.dofs.iter().enumerate() {
                    b[(mtu, d)] = c.e[row * n + col];
                }
            }
        }
        b
    }

    /// The pseudo-inverse J^uθ† = (JᵀJ)⁻¹Jᵀ (35) as a dense n_θ × n_MTU matrix (after
    /// [`compute_all`](Self::compute_all)). Allocates: for diagnostics and tests.
    #[must_use]
    pub fn pseudo_inverse_dense(&self) -> DMatrix<f64> {
        let mut p = DMatrix::zeros(self.n_dof, self.n_mtu);
        let mut rhs = Vec::new();
        for c in &self.comps {
            let (m, n) = (c.m(), c.n());
            rhs.resize(n, 0.0);
            for row in 0..m {
                rhs.copy_from_slice(&c.j[row * n..row * n + n]);
                chol_solve(&c.l, n, &mut rhs);
                for (col, &d) in c.dofs.iter().enumerate() {
                    p[(d, c.mtus[row])] = rhs[col];
                }
            }
        }
        p
    }

    fn basis(
        c: &mut Component,
        j_ut: &[f64],
        tol: f64,
        names: &[String],
    ) -> Result<(), ControlError> {
        if c.dense.is_some() {
            return Self::basis_large(c, j_ut, tol, names);
        }
        let (m, n) = (c.m(), c.n());
        c.j.fill(0.0);
        for &(row, col, e) in &c.entries {
            c.j[row * n + col] = j_ut[e];
        }
        // G = JᵀJ (lower triangle into l), then Cholesky in place.
        for a in 0..n {
            for b in 0..=a {
                let mut s = 0.0;
                for row in 0..m {
                    s += c.j[row * n + a] * c.j[row * n + b];
                }
                c.l[a * n + b] = s;
            }
        }
        Self::cholesky(c, tol, names)?;
        // v_a = P 1_a = 1_a − J G⁻¹ Jᵀ 1_a.
        for a in 0..n {
            for b in 0..n {
                let mut s = 0.0;
                for row in 0..m {
                    s += c.j[row * n + b] * c.indicator[row * n + a];
                }
                c.y[b] = s;
            }
            chol_solve(&c.l, n, &mut c.y);
            let mut norm2 = 0.0;
            let mut ind2 = 0.0;
            for row in 0..m {
                let mut s = 0.0;
                for b in 0..n {
                    s += c.j[row * n + b] * c.y[b];
                }
                let ind = c.indicator[row * n + a];
                let v = ind - s;
                c.v[row * n + a] = v;
                norm2 += v * v;
                ind2 += ind * ind;
            }
            if !(norm2 > tol * ind2) {
                return Err(ControlError::NoCoContraction {
                    dof: names[c.dofs[a]].clone(),
                });
            }
        }
        // Löwdin: E = V (VᵀV)^(−1/2).
        for a in 0..n {
            for b in 0..n {
                let mut s = 0.0;
                for row in 0..m {
                    s += c.v[row * n + a] * c.v[row * n + b];
                }
                c.s[a * n + b] = s;
            }
        }
        jacobi_eigen(n, &mut c.s, &mut c.q, &mut c.lam);
        let lmax = c.lam.iter().fold(0.0_f64, |x, &l| x.max(l));
        let lmin = c.lam.iter().fold(f64::INFINITY, |x, &l| x.min(l));
        if !(lmin > tol * lmax) {
            let dofs: Vec<&str> = c.dofs.iter().map(|&d| names[d].as_str()).collect();
            return Err(ControlError::DependentCoContraction {
                dofs: dofs.join(", "),
            });
        }
        for a in 0..n {
            for b in 0..n {
                let mut s = 0.0;
                for k in 0..n {
                    s += c.q[a * n + k] * c.q[b * n + k] / c.lam[k].sqrt();
                }
                c.t[a * n + b] = s;
            }
        }
        for row in 0..m {
            for b in 0..n {
                let mut s = 0.0;
                for a in 0..n {
                    s += c.v[row * n + a] * c.t[a * n + b];
                }
                c.w[b] = s;
            }
            c.e[row * n..row * n + n].copy_from_slice(&c.w);
        }
        Ok(())
    }

    /// Cholesky of G = JᵀJ in place in `c.l` (its lower triangle, row-major), with the rank
    /// check: a pivot below `tol` times G's largest diagonal entry is an error naming the DoF.
    fn cholesky(c: &mut Component, tol: f64, names: &[String]) -> Result<(), ControlError> {
        let n = c.n();
        let max_diag = (0..n).fold(0.0_f64, |x, a| x.max(c.l[a * n + a]));
        for a in 0..n {
            let mut d = c.l[a * n + a];
            for k in 0..a {
                d -= c.l[a * n + k] * c.l[a * n + k];
            }
            if !(d > tol * max_diag) {
                return Err(ControlError::RankDeficient {
                    dof: names[c.dofs[a]].clone(),
                    pivot: if max_diag > 0.0 { d / max_diag } else { 0.0 },
                });
            }
            let ld = d.sqrt();
            c.l[a * n + a] = ld;
            for i in a + 1..n {
                let mut s = c.l[i * n + a];
                for k in 0..a {
                    s -= c.l[i * n + k] * c.l[a * n + k];
                }
                c.l[i * n + a] = s / ld;
            }
        }
        Ok(())
    }
}

/// Solves L Lᵀ x = b in place (L lower triangular, row-major n × n).
fn chol_solve(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

/// Eigen-decomposition of the symmetric n × n matrix `a` (destroyed) by cyclic Jacobi
/// rotations: `q` gets the eigenvectors as columns (row-major), `lam` the eigenvalues. For the
/// small Gram matrices here (n ≤ a few) this converges in a handful of sweeps.
fn jacobi_eigen(n: usize, a: &mut [f64], q: &mut [f64], lam: &mut [f64]) {
    q.fill(0.0);
    for i in 0..n {
        q[i * n + i] = 1.0;
    }
    for _sweep in 0..50 {
        let mut off = 0.0;
        let mut diag = 0.0;
        for i in 0..n {
            diag += a[i * n + i] * a[i * n + i];
            for j in i + 1..n {
                off += a[i * n + j] * a[i * n + j];
            }
        }
        if off <= 1e-32 * diag {
            break;
        }
        for p in 0..n {
            for r in p + 1..n {
                let apr = a[p * n + r];
                if apr == 0.0 {
                    continue;
                }
                let theta = (a[r * n + r] - a[p * n + p]) / (2.0 * apr);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let cs = 1.0 / (t * t + 1.0).sqrt();
                let sn = t * cs;
                for k in 0..n {
                    let akp = a[k * n + p];
                    let akr = a[k * n + r];
                    a[k * n + p] = cs * akp - sn * akr;
                    a[k * n + r] = sn * akp + cs * akr;
                }
                for k in 0..n {
                    let apk = a[p * n + k];
                    let ark = a[r * n + k];
                    a[p * n + k] = cs * apk - sn * ark;
                    a[r * n + k] = sn * apk + cs * ark;
                }
                for k in 0..n {
                    let qkp = q[k * n + p];
                    let qkr = q[k * n + r];
                    q[k * n + p] = cs * qkp - sn * qkr;
                    q[k * n + r] = sn * qkp + cs * qkr;
                }
            }
        }
    }
    for i in 0..n {
        lam[i] = a[i * n + i];
    }
}
