//! Muscle–tendon paths: lengths l_MTU(q), rates l̇_MTU, moment arms R = ∂l_MTU/∂θ (8) and their
//! derivatives ∂R/∂θ, all in closed form from the tree's joint axes.
//!
//! Each MTU is a polyline origin → via points → insertion, every point fixed to a body. Its
//! length is the sum of the segment lengths L = ‖p_b − p_a‖.
//!
//! # Closed forms
//! For a revolute joint j with world axis a_j through o_j, a point p on a body below j moves as
//! ∂p/∂q_j = c_j(p) = a_j × (p − o_j); points not below j do not move. For a segment s = p_b − p_a
//! with unit vector e:
//!
//! - ∂L/∂q_j = e·∂s_j with ∂s_j = [j ⊒ b]·c_j(p_b) − [j ⊒ a]·c_j(p_a), where [j ⊒ x] says that
//!   joint j is an ancestor of x's body;
//! - ∂²L/∂q_j∂q_k = (∂s_j·∂s_k − (e·∂s_j)(e·∂s_k))/L + e·∂²s_jk, with
//!   ∂²p/∂q_j∂q_k = a_m × (a_n × (p − o_n)) for m the joint nearer the root and n the other
//!   (rotating about m carries a_n, o_n and p rigidly; the Jacobi identity folds the terms).
//!
//! A joint above both of a segment's bodies moves the segment rigidly and changes no length, to
//! any order, so only the joints on the tree path between consecutive bodies enter; the base
//! DoFs are therefore never involved, and the base columns of R are zero (as in the paper).
//! Summing over segments gives R's row for the MTU and its Hessian ∂R/∂θ. The sparsity is
//! precomputed: a mono-articular MTU touches one or two DoFs, a bi-articular one more; nothing
//! in the code assumes mono-articular paths.
//!
//! `(body poses, joint axes) => (l_MTU, R, ∂R/∂θ)`; `(…, q̇) => l̇_MTU`. Evaluation allocates
//! nothing; the workspace is [`RoutingData`].
//!
//! This file holds the types and their accessors; `build.rs` the checks and precomputed tables
//! of [`Routing::new`], `evaluate.rs` lengths, moment arms and rates, `derivatives.rs` ∂R/∂θ,
//! `ring.rs` the via-ellipses.

use nalgebra::{DMatrix, Matrix3, Vector3};

mod build;
mod derivatives;
mod evaluate;
pub mod ring;
#[cfg(test)]
mod tests;

use ring::Node;
pub use ring::{MAX_RINGS, RingAxes};

/// One path point: a body index and the point's coordinates in that body's frame; or, with
/// `ring`, a via-ellipse fixed to that body, centred at `local` ([`ring`] module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    /// Index of the body the point is fixed to.
    pub body: usize,
    /// Coordinates in the body frame \[m\] (a ring's centre).
    pub local: Vector3<f64>,
    /// The ring's semi-axes in the body frame, for a via-ellipse; `None` for a plain point.
    pub ring: Option<RingAxes>,
}

impl PathPoint {
    /// A plain point fixed to `body` at `local` (body frame) \[m\].
    #[must_use]
    pub fn fixed(body: usize, local: Vector3<f64>) -> Self {
        Self {
            body,
            local,
            ring: None,
        }
    }
}

/// The tree structure routing needs: for each body, the q indices of the revolute joints from
/// the root down to it, in root-to-leaf order. Base (floating) DoFs may be listed; they cancel
/// and are skipped.
#[derive(Debug, Clone)]
pub struct RoutingTopology {
    /// Per body, the rotational joint DoFs on its root path, root first.
    pub ancestors: Vec<Vec<usize>>,
    /// Number of generalised coordinates n_q.
    pub n_q: usize,
}

/// The kinematic state routing reads, for one configuration (world coordinates).
#[derive(Debug, Clone, Copy)]
pub struct TreeFrames<'a> {
    /// Per body: rotation body → world.
    pub body_rotation: &'a [Matrix3<f64>],
    /// Per body: the body frame's origin in the world \[m\].
    pub body_origin: &'a [Vector3<f64>],
    /// Per DoF (q index): the joint axis in the world (unit); read only for revolute DoFs on a
    /// path.
    pub joint_axis: &'a [Vector3<f64>],
    /// Per DoF (q index): a point on the joint axis in the world \[m\].
    pub joint_origin: &'a [Vector3<f64>],
}

/// Per segment and DoF: which end the DoF moves (+1: the segment's end point b, −1: its start a).
#[derive(Debug, Clone, Copy)]
struct SegTerm {
    dof_local: usize,
    dof: usize,
    /// +1: joint above b only, −1: above a only.
    side: f64,
    /// Whether this is the MTU's first term of this DoF (its moment arm starts here).
    first: bool,
}

#[derive(Debug, Clone, Copy)]
struct Segment {
    a: usize, // index into the flat point list
    b: usize,
    terms: (usize, usize), // range in `terms`
    /// Both ends on one body: the length is a constant of the body, `fixed_len`, and the
    /// segment neither moves its points' world positions into use nor carries terms.
    rigid: bool,
    /// ‖b − a‖ in the body frame \[m\] for a rigid segment (0 otherwise).
    fixed_len: f64,
}

/// All MTU paths of a model with their precomputed sparsity.
#[derive(Debug, Clone)]
pub struct Routing {
    points: Vec<PathPoint>,
    /// The points of the segments that are not rigid, ascending: the only ones
    /// [`Routing::evaluate`] places in the world.
    moving_points: Vec<usize>,
    segments: Vec<Segment>,
    terms: Vec<SegTerm>,
    /// Per MTU: range in `segments`.
    mtu_segments: Vec<(usize, usize)>,
    /// Per MTU: range in `dofs` (the DoFs it spans, ascending).
    mtu_dofs: Vec<(usize, usize)>,
    dofs: Vec<usize>,
    n_q: usize,
    /// Per MTU: for each pair of its spanned DoFs (row-major), which one is nearer the root.
    /// Derived from the ancestor lists; stored as a flat list of booleans per MTU block.
    ancestor_of: Vec<Vec<usize>>,
    /// Per MTU: whether its path holds a via-ellipse (then it is solved per evaluation by
    /// [`ring`], and its static segments serve only [`Routing::point_range`]).
    has_rings: Vec<bool>,
    /// Per path point of an MTU with rings: bit k set when the MTU's k-th spanned DoF is an
    /// ancestor of the point's body (0 for the points of other MTUs).
    point_mask: Vec<u64>,
}

/// Workspace and results of one routing evaluation.
#[derive(Debug, Clone)]
pub struct RoutingData {
    /// World positions of all path points (flat, in path order).
    pub points_world: Vec<Vector3<f64>>,
    /// MTU lengths l_MTU \[m\].
    pub l_mtu: Vec<f64>,
    /// MTU length rates l̇_MTU [m/s] (after [`Routing::rates`]).
    pub ld_mtu: Vec<f64>,
    /// Nonzero moment arms: `r_vals\[k\]` belongs to MTU m and DoF `dofs\[k\]` for k in the MTU's
    /// range (see [`Routing::spanned_dofs`]) \[m\].
    pub r_vals: Vec<f64>,
    /// Nonzero ∂R/∂θ blocks: per MTU, its spanned DoFs squared, row-major [m/rad].
    pub dr_vals: Vec<f64>,
    dr_offsets: Vec<usize>,
    ds: Vec<Vector3<f64>>,
    unit: Vec<Vector3<f64>>,
    len: Vec<f64>,
    /// Ring paths: the nodes (per path point, flat) with their solved state.
    nodes: Vec<Node>,
    /// Ring paths: the nodes on the solved path, as indices into the MTU's nodes.
    path_idx: Vec<usize>,
    /// Ring paths: the Hessian over (spanned DoFs, active rim angles), row-major.
    hess: Vec<f64>,
    /// Ring paths: one segment's first-derivative terms.
    ring_terms: Vec<RingTerm>,
}

/// One first-derivative term of a ring path's segment: ∂s/∂v for variable `var` (a spanned
/// DoF's local index, or n + r for the r-th active ring's angle).
#[derive(Debug, Clone, Copy)]
struct RingTerm {
    var: usize,
    ds: Vector3<f64>,
    /// +1: the variable moves the segment's end b, −1: its start a.
    side: f64,
    /// The global DoF index (DoF terms) or `usize::MAX` (ring angles).
    dof: usize,
}

/// Errors in building paths.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RoutingError {
    /// A path needs at least two points.
    #[error("MTU {mtu}: a path needs at least an origin and an insertion")]
    TooFewPoints {
        /// MTU index.
        mtu: usize,
    },
    /// A via-ellipse at a path's origin or insertion, or more than [`MAX_RINGS`] in one path.
    #[error("MTU {mtu}: {what}")]
    Ring {
        /// MTU index.
        mtu: usize,
        /// What is wrong.
        what: String,
    },
    /// A path point refers to a body that does not exist.
    #[error("MTU {mtu}, point {point}: body index {body} does not exist")]
    UnknownBody {
        /// MTU index.
        mtu: usize,
        /// Point index within the path.
        point: usize,
        /// The body index.
        body: usize,
    },
}

impl Routing {
    /// Whether MTU `m`'s path holds a via-ellipse.
    #[must_use]
    pub fn has_rings(&self, m: usize) -> bool {
        self.has_rings[m]
    }

    /// Number of MTUs.
    #[must_use]
    pub fn n_mtu(&self) -> usize {
        self.mtu_segments.len()
    }

    /// The DoFs (q indices, ascending) that MTU `m` spans; its nonzero moment arms are
    /// `data.r_vals\[range\]` in the same order, with `range` from [`Routing::r_range`].
    #[must_use]
    pub fn spanned_dofs(&self, m: usize) -> &[usize] {
        let (a, b) = self.mtu_dofs[m];
        &self.dofs[a..b]
    }

    /// The range of MTU `m`'s entries in [`RoutingData::r_vals`].
    #[must_use]
    pub fn r_range(&self, m: usize) -> std::ops::Range<usize> {
        let (a, b) = self.mtu_dofs[m];
        a..b
    }

    /// MTU m's ∂R/∂θ block (spanned DoFs squared, row-major, symmetric).
    #[must_use]
    pub fn dr_block<'d>(&self, data: &'d RoutingData, m: usize) -> &'d [f64] {
        let (a, b) = (data.dr_offsets[m], data.dr_offsets[m + 1]);
        &data.dr_vals[a..b]
    }

    /// The dense moment-arm matrix R ∈ ℝ^{n_q × n_MTU} (8), base rows zero.
    #[must_use]
    pub fn dense_moment_arms(&self, data: &RoutingData) -> DMatrix<f64> {
        let mut r = DMatrix::zeros(self.n_q, self.n_mtu());
        for m in 0..self.n_mtu() {
            for k in self.r_range(m) {
                r[(self.dofs[k], m)] = data.r_vals[k];
            }
        }
        r
    }

    /// Adds the MTU generalised forces τ_MTU = −Rᵀ·f_MTU (9) to `tau` (length n_q).
    pub fn add_generalised_forces(&self, data: &RoutingData, f_mtu: &[f64], tau: &mut [f64]) {
        for (&f, &(d0, d1)) in f_mtu.iter().zip(&self.mtu_dofs) {
            for (r, &d) in data.r_vals[d0..d1].iter().zip(&self.dofs[d0..d1]) {
                tau[d] -= r * f;
            }
        }
    }

    /// The path points (flat, all MTUs in order) and, per MTU, its range in that list.
    #[must_use]
    pub fn points(&self) -> &[PathPoint] {
        &self.points
    }

    /// The range of MTU `m`'s points in [`Routing::points`] and
    /// [`RoutingData::points_world`].
    #[must_use]
    pub fn point_range(&self, m: usize) -> std::ops::Range<usize> {
        let (s0, s1) = self.mtu_segments[m];
        self.segments[s0].a..self.segments[s1 - 1].b + 1
    }
}
