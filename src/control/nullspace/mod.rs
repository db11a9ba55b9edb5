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
//! # Cost
//! A component of n DoFs and m MTUs costs O(m n²) for JᵀJ, the projections and the products
//! with V, and O(n³) for the Cholesky factor and the eigen-decomposition of VᵀV: cubic in the
//! component's size, linear in their number. Mono-articular MTUs keep the components at the
//! joints (n ≤ 2), so the whole basis is linear in the model; bi-articular MTUs over
//! consecutive joints merge a whole serial chain into one component, and the cost grows with
//! the cube of the chain length. Every step is faer's: its products, its Cholesky
//! factor and triangular solves, and its symmetric eigen-decomposition (a Householder
//! tridiagonalisation and implicit QR), on buffers and a workspace allocated at construction
//! (the `dense` module).

use nalgebra::DMatrix;

use super::{ControlError, SparsePattern, clear_upper_vector_state};

mod dense;
#[cfg(test)]
mod tests;

use dense::Dense;

#[derive(Debug, Clone)]
struct Component {
    dofs: Vec<usize>,
    mtus: Vec<usize>,
    /// (local MTU row, local DoF column, pattern entry).
    entries: Vec<(usize, usize, usize)>,
    /// Per local MTU row, the local DoF column it is assigned to (`usize::MAX`: none).
    ind_col: Vec<usize>,
    /// J_c, its factors and the basis E_c, on faer's buffers.
    dense: Dense,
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
        let mut members: Vec<(Vec<usize>, Vec<usize>)> = Vec::new();
        for d in 0..n_dof {
            let r = find(&mut parent, d);
            if root_comp[r] == usize::MAX {
                root_comp[r] = members.len();
                members.push((Vec::new(), Vec::new()));
            }
            members[root_comp[r]].0.push(d);
        }
        for m in 0..n_mtu {
            let c = root_comp[find(&mut parent, mtu_dof[m])];
            members[c].1.push(m);
        }
        let comps = members
            .into_iter()
            .map(|(dofs, mtus)| Component::new(dofs, mtus, pattern, mtu_dof))
            .collect();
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
        let mut result = Ok(());
        for c in &mut self.comps {
            if c.dofs.iter().all(|&d| zeta_theta[d] == 0.0) {
                continue;
            }
            result = c.basis(j_ut, tol, dof_names);
            if result.is_err() {
                break;
            }
            let e = c.dense.basis();
            for (row, &mtu) in c.mtus.iter().enumerate() {
                let mut s = 0.0;
                for (col, &d) in c.dofs.iter().enumerate() {
                    s += e[(row, col)] * zeta_theta[d];
                }
                u_coc[mtu] += s;
            }
        }
        clear_upper_vector_state();
        result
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
        let result = self
            .comps
            .iter_mut()
            .try_for_each(|c| c.basis(j_ut, tol, dof_names));
        clear_upper_vector_state();
        result
    }

    /// The basis as a dense n_MTU × n_θ matrix, column j = e_j (after
    /// [`compute_all`](Self::compute_all)). Allocates: for diagnostics and tests.
    #[must_use]
    pub fn basis_dense(&self) -> DMatrix<f64> {
        let mut b = DMatrix::zeros(self.n_mtu, self.n_dof);
        for c in &self.comps {
            let e = c.dense.basis();
            for (row, &mtu) in c.mtus.iter().enumerate() {
                for (col, &d) in c.dofs.iter().enumerate() {
                    b[(mtu, d)] = e[(row, col)];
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
        for c in &self.comps {
            let pc = c.dense.pseudo_inverse();
            for (row, &mtu) in c.mtus.iter().enumerate() {
                for (col, &d) in c.dofs.iter().enumerate() {
                    p[(d, mtu)] = pc[(col, row)];
                }
            }
        }
        clear_upper_vector_state();
        p
    }
}

impl Component {
    /// The component of `dofs` and `mtus`: its entries of the pattern, its indicator columns
    /// and its buffers.
    fn new(dofs: Vec<usize>, mtus: Vec<usize>, pattern: &SparsePattern, mtu_dof: &[usize]) -> Self {
        let mut entries = Vec::new();
        for (row, &mtu) in mtus.iter().enumerate() {
            for e in pattern.range(mtu) {
                if let Some(col) = dofs.iter().position(|&d| d == pattern.dof(e)) {
                    entries.push((row, col, e));
                }
            }
        }
        let ind_col = mtus
            .iter()
            .map(|&mtu| {
                dofs.iter()
                    .position(|&d| d == mtu_dof[mtu])
                    .unwrap_or(usize::MAX)
            })
            .collect();
        let dense = Dense::new(mtus.len(), dofs.len());
        Self {
            dofs,
            mtus,
            entries,
            ind_col,
            dense,
        }
    }

    /// The component's J†'s factor and kernel basis E from J^uθ (`j_ut`, the pattern's order):
    /// the three steps of the module doc, each with its check.
    fn basis(&mut self, j_ut: &[f64], tol: f64, names: &[String]) -> Result<(), ControlError> {
        let dn = &mut self.dense;
        dn.gather(&self.entries, j_ut);
        if let Err((a, pivot)) = dn.gram_factor(tol) {
            return Err(ControlError::RankDeficient {
                dof: names[self.dofs[a]].clone(),
                pivot,
            });
        }
        if let Err(a) = dn.projections(&self.ind_col, tol) {
            return Err(ControlError::NoCoContraction {
                dof: names[self.dofs[a]].clone(),
            });
        }
        if dn.lowdin(tol).is_err() {
            let dofs: Vec<&str> = self.dofs.iter().map(|&d| names[d].as_str()).collect();
            return Err(ControlError::DependentCoContraction {
                dofs: dofs.join(", "),
            });
        }
        Ok(())
    }
}
