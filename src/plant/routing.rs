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

use nalgebra::{DMatrix, Matrix3, Matrix4, Vector3};

pub mod ring;

pub use ring::{MAX_RINGS, RingAxes};
use ring::{Node, WorldRing};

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
    /// Precomputes the paths' sparsity from the tree topology.
    ///
    /// # Errors
    /// A path with fewer than two points or a point on an unknown body.
    pub fn new(paths: &[Vec<PathPoint>], topo: &RoutingTopology) -> Result<Self, RoutingError> {
        let mut points = Vec::new();
        let mut segments = Vec::new();
        let mut terms = Vec::new();
        let mut mtu_segments = Vec::new();
        let mut mtu_dofs = Vec::new();
        let mut dofs = Vec::new();
        let mut ancestor_of = Vec::new();
        let mut has_rings = Vec::new();
        let mut point_mask = Vec::new();
        for (m, path) in paths.iter().enumerate() {
            let n_rings = check_path(m, path, topo)?;
            let spanned = spanned_dofs(m, path, topo, n_rings)?;
            for p in path {
                point_mask.push(ring_point_mask(p, &spanned, n_rings, topo));
            }
            has_rings.push(n_rings > 0);
            let seg_start = segments.len();
            let p0 = points.len();
            points.extend_from_slice(path);
            push_segments(path, p0, &spanned, topo, &mut segments, &mut terms);
            mtu_segments.push((seg_start, segments.len()));
            ancestor_of.push(nearer_root_table(&spanned, topo));
            let d0 = dofs.len();
            dofs.extend_from_slice(&spanned);
            mtu_dofs.push((d0, dofs.len()));
        }
        let moving_points = moving_points(&mtu_segments, &has_rings, &segments);
        Ok(Self {
            points,
            moving_points,
            segments,
            terms,
            mtu_segments,
            mtu_dofs,
            dofs,
            n_q: topo.n_q,
            ancestor_of,
            has_rings,
            point_mask,
        })
    }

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

    /// A workspace sized for these paths.
    #[must_use]
    pub fn data(&self) -> RoutingData {
        let mut dr_offsets = Vec::with_capacity(self.n_mtu() + 1);
        let mut off = 0;
        for &(a, b) in &self.mtu_dofs {
            dr_offsets.push(off);
            off += (b - a) * (b - a);
        }
        dr_offsets.push(off);
        let max_terms = self
            .segments
            .iter()
            .map(|s| s.terms.1 - s.terms.0)
            .max()
            .unwrap_or(0);
        let ring_mtus = || (0..self.n_mtu()).filter(|&m| self.has_rings[m]);
        let max_nodes = ring_mtus()
            .map(|m| self.point_range(m).len())
            .max()
            .unwrap_or(0);
        let max_vars = ring_mtus()
            .map(|m| self.r_range(m).len() + MAX_RINGS)
            .max()
            .unwrap_or(0);
        RoutingData {
            points_world: vec![Vector3::zeros(); self.points.len()],
            l_mtu: vec![0.0; self.n_mtu()],
            ld_mtu: vec![0.0; self.n_mtu()],
            r_vals: vec![0.0; self.dofs.len()],
            dr_vals: vec![0.0; off],
            dr_offsets,
            ds: vec![Vector3::zeros(); max_terms.max(1)],
            unit: vec![Vector3::zeros(); self.segments.len()],
            // Rigid segments keep their constant length; the others are set by `evaluate`.
            len: self.segments.iter().map(|s| s.fixed_len).collect(),
            nodes: self
                .points
                .iter()
                .map(|_| Node {
                    x: Vector3::zeros(),
                    ring: None,
                    phi: 0.0,
                    active: true,
                })
                .collect(),
            path_idx: vec![0; max_nodes.max(1)],
            hess: vec![0.0; max_vars * max_vars],
            ring_terms: Vec::with_capacity(max_vars + 2),
        }
    }

    /// Lengths l_MTU and moment arms R (8) at the configuration `frames`.
    ///
    /// `(frames) => data.{points_world, l_mtu, r_vals}`.
    ///
    /// A segment with both ends on one body (rigid) contributes its constant length, computed
    /// once from the body-frame coordinates; only the points of the other segments are placed
    /// in the world (`data.points_world` of a rigid segment's own points is left as it was: use
    /// [`Routing::place_all_points`] to draw a path). Every spanned DoF has at least one term,
    /// so each moment arm is started by its first term (as `0.0 + …`, the value a zeroed
    /// accumulator would give) instead of being zeroed first. Unit vectors are formed only for
    /// segments that carry terms; [`RoutingData`] keeps them for ∂R/∂θ.
    pub fn evaluate(&self, frames: &TreeFrames<'_>, data: &mut RoutingData) {
        for &i in &self.moving_points {
            let p = &self.points[i];
            data.points_world[i] =
                frames.body_rotation[p.body] * p.local + frames.body_origin[p.body];
        }
        let n = self.mtu_segments.len();
        let (mtu_segments, mtu_dofs) = (&self.mtu_segments[..n], &self.mtu_dofs[..n]);
        let ns = self.segments.len();
        let (segments, seg_len, seg_unit) = (
            &self.segments[..ns],
            &mut data.len[..ns],
            &mut data.unit[..ns],
        );
        let points_world = &data.points_world[..];
        let (axis, origin) = (frames.joint_axis, frames.joint_origin);
        for m in 0..n {
            if self.has_rings[m] {
                continue;
            }
            let (s0, s1) = mtu_segments[m];
            let (d0, d1) = mtu_dofs[m];
            let r_m = &mut data.r_vals[d0..d1];
            let mut l = 0.0;
            for si in s0..s1 {
                let seg = &segments[si];
                if seg.rigid {
                    l += seg.fixed_len;
                    continue;
                }
                let (pa, pb) = (points_world[seg.a], points_world[seg.b]);
                let s = pb - pa;
                let len = s.norm();
                seg_len[si] = len;
                l += len;
                let terms = &self.terms[seg.terms.0..seg.terms.1];
                if terms.is_empty() {
                    continue;
                }
                // e = s/|s| for ∂R/∂θ; the moment arms as (s·c)/|s|, so that the products
                // do not wait for the square root and the reciprocal.
                let inv_len = if len > 0.0 { 1.0 / len } else { 0.0 };
                seg_unit[si] = s * inv_len;
                for t in terms {
                    let p = if t.side > 0.0 { pb } else { pa };
                    let c = axis[t.dof].cross(&(p - origin[t.dof]));
                    let r = t.side * s.dot(&c) * inv_len;
                    let slot = &mut r_m[t.dof_local];
                    *slot = if t.first { 0.0 + r } else { *slot + r };
                }
            }
            data.l_mtu[m] = l;
        }
        for m in 0..n {
            if self.has_rings[m] {
                self.evaluate_rings(m, frames, data);
            }
        }
    }

    /// One path with via-ellipses: places its nodes, solves which rings deflect it and where
    /// ([`ring`]), and sums l_MTU and R over the deflected path with the rim points moving with
    /// their rings' bodies (the envelope theorem, [`ring`] module docs).
    /// `(frames) => data.{nodes, points_world, l_mtu, r_vals}` for MTU `m`.
    fn evaluate_rings(&self, m: usize, frames: &TreeFrames<'_>, data: &mut RoutingData) {
        let range = self.point_range(m);
        let p0 = range.start;
        for i in range.clone() {
            let p = &self.points[i];
            let (rot, org) = (frames.body_rotation[p.body], frames.body_origin[p.body]);
            let x = rot * p.local + org;
            data.nodes[i] = match p.ring {
                None => Node {
                    x,
                    ring: None,
                    phi: 0.0,
                    active: true,
                },
                Some(ax) => Node {
                    x,
                    ring: Some(WorldRing {
                        c: x,
                        a: rot * ax.a,
                        b: rot * ax.b,
                    }),
                    phi: 0.0,
                    active: false,
                },
            };
        }
        ring::solve(&mut data.nodes[range.clone()]);
        for i in range.clone() {
            data.points_world[i] = data.nodes[i].x;
        }
        let k = ring::path_nodes(&data.nodes[range], &mut data.path_idx);
        let (d0, d1) = self.mtu_dofs[m];
        let dofs = &self.dofs[d0..d1];
        let r_m = &mut data.r_vals[d0..d1];
        r_m.fill(0.0);
        let mut l = 0.0;
        for w in data.path_idx[..k].windows(2) {
            let (a, b) = (p0 + w[0], p0 + w[1]);
            let (xa, xb) = (data.nodes[a].x, data.nodes[b].x);
            let s = xb - xa;
            let len = s.norm();
            l += len;
            if len <= 0.0 {
                continue;
            }
            let e = s / len;
            let (ma, mb) = (self.point_mask[a], self.point_mask[b]);
            for (dl, &d) in dofs.iter().enumerate() {
                let (ina, inb) = ((ma >> dl) & 1 == 1, (mb >> dl) & 1 == 1);
                if ina != inb {
                    let (x, side) = if inb { (xb, 1.0) } else { (xa, -1.0) };
                    r_m[dl] +=
                        side * e.dot(&frames.joint_axis[d].cross(&(x - frames.joint_origin[d])));
                }
            }
        }
        data.l_mtu[m] = l;
    }

    /// ∂R/∂θ of one path with via-ellipses (needs [`Routing::evaluate`] first): the Hessian of
    /// the deflected path's length over the spanned DoFs and the active rings' angles, reduced
    /// by its Schur complement ([`ring`] module docs). `(frames, data.nodes) => data.dr_vals`
    /// for MTU `m`.
    fn ring_derivatives(&self, m: usize, frames: &TreeFrames<'_>, data: &mut RoutingData) {
        let range = self.point_range(m);
        let p0 = range.start;
        let k = ring::path_nodes(&data.nodes[range], &mut data.path_idx);
        let (d0, d1) = self.mtu_dofs[m];
        let n = d1 - d0;
        let dofs = &self.dofs[d0..d1];
        // The active rings' angles are variables n, n + 1, … in their order along the path.
        let nr = data.path_idx[..k]
            .iter()
            .filter(|&&i| data.nodes[p0 + i].ring.is_some())
            .count();
        let nv = n + nr;
        let mut rings_before = 0;
        let h = &mut data.hess[..nv * nv];
        h.fill(0.0);
        let anc = &self.ancestor_of[m];
        for pos in 0..k.saturating_sub(1) {
            let (a, b) = (p0 + data.path_idx[pos], p0 + data.path_idx[pos + 1]);
            let (na, nb) = (data.nodes[a], data.nodes[b]);
            let s = nb.x - na.x;
            let len = s.norm();
            if len <= 0.0 {
                continue;
            }
            let e = s / len;
            let seg = RingSegment { na, nb, e, len };
            let terms = &mut data.ring_terms;
            let masks = (self.point_mask[a], self.point_mask[b]);
            ring_segment_terms(terms, &seg, dofs, masks, frames, &mut rings_before);
            for tu in terms.iter() {
                for tv in terms.iter() {
                    let hv = ring_hessian_term(tu, tv, &seg, anc, n, frames);
                    h[tu.var * nv + tv.var] += hv;
                }
            }
        }
        let off = data.dr_offsets[m];
        schur_complement(h, n, nr, &mut data.dr_vals[off..off + n * n]);
    }

    /// Length rates l̇_MTU from the world velocities of the path points' bodies: needs
    /// [`Routing::evaluate`] first. `point_velocity(body, p_world)` returns the velocity of the
    /// world point `p_world` moving with `body`.
    ///
    /// `(data.{points_world, len}, v) => data.ld_mtu`.
    pub fn rates(
        &self,
        data: &mut RoutingData,
        mut point_velocity: impl FnMut(usize, &Vector3<f64>) -> Vector3<f64>,
    ) {
        for (m, &(s0, s1)) in self.mtu_segments.iter().enumerate() {
            let mut ld = 0.0;
            if self.has_rings[m] {
                // Along the deflected path, rim points moving with their rings' bodies.
                let range = self.point_range(m);
                let p0 = range.start;
                let k = ring::path_nodes(&data.nodes[range], &mut data.path_idx);
                for w in data.path_idx[..k].windows(2) {
                    let (a, b) = (p0 + w[0], p0 + w[1]);
                    let (pa, pb) = (data.nodes[a].x, data.nodes[b].x);
                    let s = pb - pa;
                    let e = unit(&s, s.norm());
                    let va = point_velocity(self.points[a].body, &pa);
                    let vb = point_velocity(self.points[b].body, &pb);
                    ld += e.dot(&(vb - va));
                }
                data.ld_mtu[m] = ld;
                continue;
            }
            for si in s0..s1 {
                let seg = self.segments[si];
                if seg.rigid {
                    // Both ends move with one body: the length does not change.
                    continue;
                }
                let (pa, pb) = (data.points_world[seg.a], data.points_world[seg.b]);
                let e = unit(&(pb - pa), data.len[si]);
                let va = point_velocity(self.points[seg.a].body, &pa);
                let vb = point_velocity(self.points[seg.b].body, &pb);
                ld += e.dot(&(vb - va));
            }
            data.ld_mtu[m] = ld;
        }
    }

    /// Length rates as l̇_MTU = R·q̇ (needs [`Routing::evaluate`] first). Equal to
    /// [`Routing::rates`] for revolute paths; cheaper, as R is already known.
    pub fn rates_from_moment_arms(&self, qd: &[f64], data: &mut RoutingData) {
        for (ld, &(d0, d1)) in data.ld_mtu.iter_mut().zip(&self.mtu_dofs) {
            let (r, dofs) = (&data.r_vals[d0..d1], &self.dofs[d0..d1]);
            *ld = r.iter().zip(dofs).map(|(r, &d)| r * qd[d]).sum();
        }
    }

    /// The Hessians ∂R/∂θ of all MTUs (closed form, module docs); needs
    /// [`Routing::evaluate`] first. The block of MTU m is `dr_block(data, m)`.
    pub fn moment_arm_derivatives(&self, frames: &TreeFrames<'_>, data: &mut RoutingData) {
        for (m, &(s0, s1)) in self.mtu_segments.iter().enumerate() {
            if self.has_rings[m] {
                self.ring_derivatives(m, frames, data);
                continue;
            }
            let (d0, d1) = self.mtu_dofs[m];
            let n = d1 - d0;
            let off = data.dr_offsets[m];
            data.dr_vals[off..off + n * n].fill(0.0);
            let anc = &self.ancestor_of[m];
            for si in s0..s1 {
                let seg = self.segments[si];
                let (pa, pb) = (data.points_world[seg.a], data.points_world[seg.b]);
                let (e, len) = (data.unit[si], data.len[si]);
                if len <= 0.0 {
                    continue;
                }
                let inv_len = 1.0 / len;
                let terms = &self.terms[seg.terms.0..seg.terms.1];
                for (ti, t) in terms.iter().enumerate() {
                    let p = if t.side > 0.0 { pb } else { pa };
                    data.ds[ti] =
                        frames.joint_axis[t.dof].cross(&(p - frames.joint_origin[t.dof])) * t.side;
                }
                for (ti, tj) in terms.iter().enumerate() {
                    for (tk_i, tk) in terms.iter().enumerate() {
                        let (dj, dk) = (data.ds[ti], data.ds[tk_i]);
                        let mut h = (dj.dot(&dk) - e.dot(&dj) * e.dot(&dk)) * inv_len;
                        if tj.side == tk.side {
                            let p = if tj.side > 0.0 { pb } else { pa };
                            let root = anc[tj.dof_local * n + tk.dof_local];
                            if root != usize::MAX {
                                let (mj, nj) = if root == tj.dof {
                                    (tj.dof, tk.dof)
                                } else {
                                    (tk.dof, tj.dof)
                                };
                                let inner =
                                    frames.joint_axis[nj].cross(&(p - frames.joint_origin[nj]));
                                h += tj.side * e.dot(&frames.joint_axis[mj].cross(&inner));
                            }
                        }
                        data.dr_vals[off + tj.dof_local * n + tk.dof_local] += h;
                    }
                }
            }
        }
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

    /// Places every path point in the world, the rigid segments' too (what a drawing of the
    /// paths needs; [`Routing::evaluate`] places only the points whose positions enter a
    /// length that changes). `(frames) => data.points_world`.
    /// A via-ellipse's point is where the path passes it: its rim point when it deflects the
    /// path, else where the straight path crosses its plane.
    pub fn place_all_points(&self, frames: &TreeFrames<'_>, data: &mut RoutingData) {
        for (w, p) in data.points_world.iter_mut().zip(&self.points) {
            *w = frames.body_rotation[p.body] * p.local + frames.body_origin[p.body];
        }
        for m in 0..self.n_mtu() {
            if self.has_rings[m] {
                self.evaluate_rings(m, frames, data);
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

/// The unit vector of a segment `s` of length `len` (zero for a degenerate segment), by one
/// reciprocal instead of three divisions.
#[inline]
fn unit(s: &Vector3<f64>, len: f64) -> Vector3<f64> {
    if len > 0.0 {
        s * (1.0 / len)
    } else {
        Vector3::zeros()
    }
}

/// Checks MTU `m`'s path: at least two points, plain points at both ends, at most
/// [`MAX_RINGS`] via-ellipses, every body known. Returns the number of via-ellipses.
fn check_path(m: usize, path: &[PathPoint], topo: &RoutingTopology) -> Result<usize, RoutingError> {
    if path.len() < 2 {
        return Err(RoutingError::TooFewPoints { mtu: m });
    }
    let n_rings = path.iter().filter(|p| p.ring.is_some()).count();
    if path[0].ring.is_some() || path[path.len() - 1].ring.is_some() {
        return Err(RoutingError::Ring {
            mtu: m,
            what: "a path must start and end at a plain point, not a via-ellipse".into(),
        });
    }
    if n_rings > MAX_RINGS {
        return Err(RoutingError::Ring {
            mtu: m,
            what: format!("{n_rings} via-ellipses in one path (at most {MAX_RINGS})"),
        });
    }
    for (i, p) in path.iter().enumerate() {
        if p.body >= topo.ancestors.len() {
            return Err(RoutingError::UnknownBody {
                mtu: m,
                point: i,
                body: p.body,
            });
        }
    }
    Ok(n_rings)
}

/// The DoFs MTU `m` spans, ascending: those on the tree path between consecutive bodies (at
/// most 64 for a path with via-ellipses, whose point masks are 64-bit).
fn spanned_dofs(
    m: usize,
    path: &[PathPoint],
    topo: &RoutingTopology,
    n_rings: usize,
) -> Result<Vec<usize>, RoutingError> {
    let mut spanned: Vec<usize> = Vec::new();
    for w in path.windows(2) {
        let (aa, ab) = (&topo.ancestors[w[0].body], &topo.ancestors[w[1].body]);
        for d in aa.iter().filter(|d| !ab.contains(d)) {
            spanned.push(*d);
        }
        for d in ab.iter().filter(|d| !aa.contains(d)) {
            spanned.push(*d);
        }
    }
    spanned.sort_unstable();
    spanned.dedup();
    if n_rings > 0 && spanned.len() > 64 {
        return Err(RoutingError::Ring {
            mtu: m,
            what: format!(
                "a path with via-ellipses spans {} DoFs (at most 64)",
                spanned.len()
            ),
        });
    }
    Ok(spanned)
}

/// The point mask of `p` on a path with via-ellipses: bit k set when the k-th spanned DoF is
/// an ancestor of the point's body (0 on a path without rings).
fn ring_point_mask(
    p: &PathPoint,
    spanned: &[usize],
    n_rings: usize,
    topo: &RoutingTopology,
) -> u64 {
    if n_rings > 0 {
        spanned
            .iter()
            .enumerate()
            .filter(|(_, d)| topo.ancestors[p.body].contains(d))
            .fold(0u64, |acc, (k, _)| acc | (1u64 << k))
    } else {
        0
    }
}

/// Appends the segments of a path whose first point is `p0` in the flat point list, with
/// their terms: per segment, the spanned DoFs that move one end only.
fn push_segments(
    path: &[PathPoint],
    p0: usize,
    spanned: &[usize],
    topo: &RoutingTopology,
    segments: &mut Vec<Segment>,
    terms: &mut Vec<SegTerm>,
) {
    let mut touched = vec![false; spanned.len()];
    for (i, w) in path.windows(2).enumerate() {
        let (aa, ab) = (&topo.ancestors[w[0].body], &topo.ancestors[w[1].body]);
        let t0 = terms.len();
        for (dl, &d) in spanned.iter().enumerate() {
            let in_a = aa.contains(&d);
            let in_b = ab.contains(&d);
            if in_a != in_b {
                terms.push(SegTerm {
                    dof_local: dl,
                    dof: d,
                    side: if in_b { 1.0 } else { -1.0 },
                    first: !touched[dl],
                });
                touched[dl] = true;
            }
        }
        let rigid = w[0].body == w[1].body;
        segments.push(Segment {
            a: p0 + i,
            b: p0 + i + 1,
            terms: (t0, terms.len()),
            rigid,
            fixed_len: if rigid {
                (w[1].local - w[0].local).norm()
            } else {
                0.0
            },
        });
    }
}

/// For the Hessian: for each pair (j, k) of the spanned DoFs (row-major), the one nearer the
/// root, or `usize::MAX` when they are not on one root path. For a pair on one root path, the
/// one nearer the root appears earlier in any ancestor list that holds both.
fn nearer_root_table(spanned: &[usize], topo: &RoutingTopology) -> Vec<usize> {
    let n = spanned.len();
    let mut anc = vec![usize::MAX; n * n];
    for (x, &j) in spanned.iter().enumerate() {
        for (y, &k) in spanned.iter().enumerate() {
            if let Some(list) = topo
                .ancestors
                .iter()
                .find(|l| l.contains(&j) && l.contains(&k))
            {
                let pj = list.iter().position(|&d| d == j).unwrap_or(0);
                let pk = list.iter().position(|&d| d == k).unwrap_or(0);
                anc[x * n + y] = if pj <= pk { j } else { k };
            }
        }
    }
    anc
}

/// The points of the segments that are not rigid on paths without via-ellipses, ascending
/// (ring paths place their own points).
fn moving_points(
    mtu_segments: &[(usize, usize)],
    has_rings: &[bool],
    segments: &[Segment],
) -> Vec<usize> {
    let mut moving_points: Vec<usize> = mtu_segments
        .iter()
        .zip(has_rings)
        .filter(|(_, r)| !**r)
        .flat_map(|(&(s0, s1), _)| segments[s0..s1].iter())
        .filter(|s| !s.rigid)
        .flat_map(|s| [s.a, s.b])
        .collect();
    moving_points.sort_unstable();
    moving_points.dedup();
    moving_points
}

/// One segment of a deflected path: its end nodes, unit vector e and length.
#[derive(Debug, Clone, Copy)]
struct RingSegment {
    na: Node,
    nb: Node,
    e: Vector3<f64>,
    len: f64,
}

/// The first-derivative terms ∂s/∂v of one segment of a deflected path, into `terms`: the
/// spanned DoFs `dofs` that move one end only (by the point masks `(ma, mb)` of its ends),
/// then the angles of the rings at its ends. `rings_before` counts the active rings passed
/// along the path (the start's ring is counted here).
fn ring_segment_terms(
    terms: &mut Vec<RingTerm>,
    seg: &RingSegment,
    dofs: &[usize],
    (ma, mb): (u64, u64),
    frames: &TreeFrames<'_>,
    rings_before: &mut usize,
) {
    let (axis, origin) = (frames.joint_axis, frames.joint_origin);
    let n = dofs.len();
    let (na, nb) = (seg.na, seg.nb);
    terms.clear();
    for (dl, &d) in dofs.iter().enumerate() {
        let (ina, inb) = ((ma >> dl) & 1 == 1, (mb >> dl) & 1 == 1);
        if ina != inb {
            let (x, side) = if inb { (nb.x, 1.0) } else { (na.x, -1.0) };
            terms.push(RingTerm {
                var: dl,
                ds: axis[d].cross(&(x - origin[d])) * side,
                side,
                dof: d,
            });
        }
    }
    let var_a = n + *rings_before;
    if na.ring.is_some() {
        *rings_before += 1;
    }
    let var_b = n + *rings_before;
    for (node, side, var) in [(na, -1.0, var_a), (nb, 1.0, var_b)] {
        if let Some(r) = node.ring {
            terms.push(RingTerm {
                var,
                ds: r.tangent(node.phi) * side,
                side,
                dof: usize::MAX,
            });
        }
    }
}

/// One entry ∂²L/∂u∂v of a deflected path's segment for its terms `tu`, `tv`: the
/// first-order part (ds_u·ds_v − (e·ds_u)(e·ds_v))/L and, when both move the same end, e·∂²s
/// (joint–joint, joint–angle or angle–angle). `anc` is the MTU's nearer-root table over its
/// `n` spanned DoFs.
fn ring_hessian_term(
    tu: &RingTerm,
    tv: &RingTerm,
    seg: &RingSegment,
    anc: &[usize],
    n: usize,
    frames: &TreeFrames<'_>,
) -> f64 {
    let (axis, origin) = (frames.joint_axis, frames.joint_origin);
    let (na, nb, e, len) = (seg.na, seg.nb, seg.e, seg.len);
    let mut hv = (tu.ds.dot(&tv.ds) - e.dot(&tu.ds) * e.dot(&tv.ds)) / len;
    if tu.side == tv.side {
        let node = if tu.side > 0.0 { nb } else { na };
        match (tu.dof != usize::MAX, tv.dof != usize::MAX) {
            (true, true) => {
                let root = anc[tu.var * n + tv.var];
                if root != usize::MAX {
                    let (mj, nj) = if root == tu.dof {
                        (tu.dof, tv.dof)
                    } else {
                        (tv.dof, tu.dof)
                    };
                    let inner = axis[nj].cross(&(node.x - origin[nj]));
                    hv += tu.side * e.dot(&axis[mj].cross(&inner));
                }
            }
            (true, false) | (false, true) => {
                let j = if tu.dof != usize::MAX { tu.dof } else { tv.dof };
                if let Some(r) = node.ring {
                    hv += tu.side * e.dot(&axis[j].cross(&r.tangent(node.phi)));
                }
            }
            (false, false) => {
                if let Some(r) = node.ring {
                    hv -= tu.side * e.dot(&(node.x - r.c));
                }
            }
        }
    }
    hv
}

/// ∂R/∂θ = H_θθ − H_θφ H_φφ⁻¹ H_φθ from the Hessian `h` over `n` DoFs and `nr` ring angles
/// (row-major, `n + nr` square), into `out` (`n` square, row-major).
fn schur_complement(h: &[f64], n: usize, nr: usize, out: &mut [f64]) {
    let nv = n + nr;
    let mut hpp = Matrix4::identity();
    for r in 0..nr {
        for c in 0..nr {
            hpp[(r, c)] = h[(n + r) * nv + n + c];
        }
    }
    let inv = if nr > 0 {
        hpp.cholesky()
            .map(|c| c.inverse())
            .or_else(|| hpp.try_inverse())
    } else {
        None
    };
    for x in 0..n {
        for y in 0..n {
            let mut v = h[x * nv + y];
            if let Some(inv) = inv {
                for r in 0..nr {
                    for c in 0..nr {
                        v -= h[x * nv + n + r] * inv[(r, c)] * h[(n + c) * nv + y];
                    }
                }
            }
            out[x * n + y] = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Unit};

    /// A small test tree: a chain root → 1 → 2 → 3 plus a branch 1 → 4, each joint revolute with
    /// its own (non-parallel) axis. Forward kinematics written out here so that routing is
    /// checked against an independent computation.
    /// Body rotations, body origins, joint axes and joint origins, all in the world.
    type Frames = (
        Vec<Matrix3<f64>>,
        Vec<Vector3<f64>>,
        Vec<Vector3<f64>>,
        Vec<Vector3<f64>>,
    );

    struct Chain {
        parent: Vec<Option<usize>>,
        axis: Vec<Vector3<f64>>,
        offset: Vec<Vector3<f64>>,
    }

    impl Chain {
        fn new() -> Self {
            Self {
                parent: vec![None, Some(0), Some(1), Some(2), Some(1)],
                axis: vec![
                    Vector3::zeros(),
                    Vector3::new(0.0, 1.0, 0.0),
                    Vector3::new(0.3, 1.0, 0.1).normalize(),
                    Vector3::new(1.0, 0.0, 0.2).normalize(),
                    Vector3::new(0.0, 0.2, 1.0).normalize(),
                ],
                offset: vec![
                    Vector3::zeros(),
                    Vector3::new(0.0, 0.1, -0.1),
                    Vector3::new(0.02, 0.0, -0.4),
                    Vector3::new(0.0, 0.01, -0.42),
                    Vector3::new(0.0, -0.2, 0.0),
                ],
            }
        }

        /// q\[b\] is the angle of body b's joint (q[0] unused: the root is fixed).
        fn fk(&self, q: &[f64]) -> Frames {
            let n = self.parent.len();
            let mut rot = vec![Matrix3::identity(); n];
            let mut org = vec![Vector3::zeros(); n];
            let mut ax = vec![Vector3::zeros(); n];
            let mut jo = vec![Vector3::zeros(); n];
            for b in 1..n {
                let p = self.parent[b].expect("non-root");
                let a = rot[p] * self.axis[b];
                org[b] = org[p] + rot[p] * self.offset[b];
                let r = Rotation3::from_axis_angle(&Unit::new_normalize(self.axis[b]), q[b]);
                rot[b] = rot[p] * r.matrix();
                ax[b] = a;
                jo[b] = org[b];
            }
            (rot, org, ax, jo)
        }

        fn topology(&self) -> RoutingTopology {
            let n = self.parent.len();
            let ancestors = (0..n)
                .map(|b| {
                    let mut list = Vec::new();
                    let mut x = b;
                    while let Some(p) = self.parent[x] {
                        list.push(x);
                        x = p;
                    }
                    list.reverse();
                    list
                })
                .collect();
            RoutingTopology { ancestors, n_q: n }
        }
    }

    fn paths() -> Vec<Vec<PathPoint>> {
        let pt = |body, x: f64, y: f64, z: f64| PathPoint::fixed(body, Vector3::new(x, y, z));
        vec![
            // Mono-articular over joint 2, with a via point on each side.
            vec![
                pt(1, 0.05, 0.0, -0.1),
                pt(1, 0.04, 0.0, -0.38),
                pt(2, 0.04, 0.0, -0.03),
                pt(2, 0.03, 0.01, -0.2),
            ],
            // Bi-articular over joints 2 and 3.
            vec![
                pt(1, -0.05, 0.0, -0.2),
                pt(2, -0.04, 0.0, -0.3),
                pt(3, -0.05, 0.02, -0.1),
            ],
            // Across the branch: from body 4 over joint 4 and joint 2 (via the common parent).
            vec![
                pt(4, 0.0, 0.05, 0.0),
                pt(1, 0.0, 0.0, -0.2),
                pt(2, 0.0, 0.05, -0.2),
            ],
        ]
    }

    fn eval(chain: &Chain, routing: &Routing, q: &[f64]) -> RoutingData {
        let (rot, org, ax, jo) = chain.fk(q);
        let frames = TreeFrames {
            body_rotation: &rot,
            body_origin: &org,
            joint_axis: &ax,
            joint_origin: &jo,
        };
        let mut data = routing.data();
        routing.evaluate(&frames, &mut data);
        routing.moment_arm_derivatives(&frames, &mut data);
        data
    }

    #[test]
    fn sparsity_follows_the_tree() {
        let chain = Chain::new();
        let routing = Routing::new(&paths(), &chain.topology()).expect("valid paths");
        assert_eq!(routing.spanned_dofs(0), &[2]);
        assert_eq!(routing.spanned_dofs(1), &[2, 3]);
        assert_eq!(routing.spanned_dofs(2), &[2, 4]);
    }

    #[test]
    fn moment_arms_and_their_derivatives_match_finite_differences() {
        let chain = Chain::new();
        let routing = Routing::new(&paths(), &chain.topology()).expect("valid paths");
        // Central differences with h = 1e-6: truncation ~h²·|l'''| ≈ 1e-13 m, rounding
        // ~eps·l/h ≈ 1e-10 m/rad; 1e-8 leaves two orders of margin and would catch any
        // missing term (those are ≥ 1e-3).
        let h = 1e-6;
        for q in [
            [0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.3, -0.5, 0.4, 0.2],
            [0.0, -0.7, 1.1, -0.9, -0.6],
        ] {
            let d = eval(&chain, &routing, &q);
            for m in 0..routing.n_mtu() {
                let dofs = routing.spanned_dofs(m).to_vec();
                let n = dofs.len();
                for j in 0..5 {
                    let mut qp = q;
                    let mut qm = q;
                    qp[j] += h;
                    qm[j] -= h;
                    let (dp, dm) = (eval(&chain, &routing, &qp), eval(&chain, &routing, &qm));
                    let fd = (dp.l_mtu[m] - dm.l_mtu[m]) / (2.0 * h);
                    let an = dofs
                        .iter()
                        .position(|&x| x == j)
                        .map_or(0.0, |k| d.r_vals[routing.r_range(m).start + k]);
                    assert!((fd - an).abs() < 1e-8, "R[{m},{j}]: {an} vs fd {fd}");
                    // ∂R/∂q_j for every spanned DoF k, against a difference of R.
                    if let Some(jl) = dofs.iter().position(|&x| x == j) {
                        for kl in 0..n {
                            let r0 = routing.r_range(m).start + kl;
                            let fd2 = (dp.r_vals[r0] - dm.r_vals[r0]) / (2.0 * h);
                            let an2 = routing.dr_block(&d, m)[kl * n + jl];
                            assert!(
                                (fd2 - an2).abs() < 1e-7,
                                "dR[{m}][{kl},{jl}]: {an2} vs {fd2}"
                            );
                        }
                    }
                }
            }
        }
    }

    /// l̇_MTU from the points' velocities against R·q̇, and the virtual work q̇ᵀτ_MTU = −Σ f l̇ (9),
    /// for `paths` (three MTUs) at the state `q` of the test chain.
    fn assert_rates_match_moment_arms(paths: &[Vec<PathPoint>], q: [f64; 5]) {
        let chain = Chain::new();
        let routing = Routing::new(paths, &chain.topology()).expect("valid paths");
        let qd = [0.0, 0.7, -1.3, 0.4, 0.9];
        let (rot, org, ax, jo) = chain.fk(&q);
        let frames = TreeFrames {
            body_rotation: &rot,
            body_origin: &org,
            joint_axis: &ax,
            joint_origin: &jo,
        };
        let mut data = routing.data();
        routing.evaluate(&frames, &mut data);
        // Point velocities from the chain's own kinematics: v = Σ_{j ⊒ body} q̇_j a_j × (p − o_j).
        let topo = chain.topology();
        routing.rates(&mut data, |body, p| {
            topo.ancestors[body]
                .iter()
                .map(|&j| ax[j].cross(&(p - jo[j])) * qd[j])
                .sum()
        });
        let from_points = data.ld_mtu.clone();
        routing.rates_from_moment_arms(&qd, &mut data);
        for (a, b) in from_points.iter().zip(&data.ld_mtu) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
        // Virtual work: q̇ᵀ τ_MTU = −Σ f l̇ (9).
        let f = [300.0, 150.0, 80.0];
        let mut tau = [0.0; 5];
        routing.add_generalised_forces(&data, &f, &mut tau);
        let power: f64 = tau.iter().zip(&qd).map(|(t, v)| t * v).sum();
        let muscle: f64 = f.iter().zip(&data.ld_mtu).map(|(f, l)| f * l).sum();
        assert!((power + muscle).abs() < 1e-9 * muscle.abs().max(1.0));
    }

    #[test]
    fn rates_equal_moment_arms_times_velocities_and_work_balances() {
        assert_rates_match_moment_arms(&paths(), [0.0, 0.2, -0.4, 0.3, 0.5]);
    }

    /// Paths with via-ellipses on the test chain: one ring over joint 2, two consecutive rings
    /// over joints 2 and 3, and a ring on a branch; rings tilted out of every coordinate plane.
    fn ring_paths() -> Vec<Vec<PathPoint>> {
        let pt = |body, x: f64, y: f64, z: f64| PathPoint::fixed(body, Vector3::new(x, y, z));
        let ring = |body, c: [f64; 3], a: [f64; 3], b: [f64; 3]| PathPoint {
            body,
            local: Vector3::from(c),
            ring: Some(RingAxes {
                a: Vector3::from(a),
                b: Vector3::from(b),
            }),
        };
        vec![
            vec![
                pt(1, 0.06, 0.0, -0.1),
                ring(
                    1,
                    [0.05, 0.01, -0.38],
                    [0.0, 0.0, 0.015],
                    [0.004, 0.02, 0.0],
                ),
                pt(2, 0.05, 0.0, -0.08),
            ],
            vec![
                pt(1, 0.07, 0.0, -0.15),
                ring(
                    1,
                    [0.04, 0.0, -0.39],
                    [0.012, 0.0, 0.01],
                    [0.0, 0.02, 0.002],
                ),
                ring(
                    2,
                    [0.045, 0.005, -0.02],
                    [0.01, 0.0, -0.008],
                    [0.0, 0.025, 0.0],
                ),
                pt(3, 0.04, 0.01, -0.12),
            ],
            vec![
                pt(4, 0.0, 0.05, 0.03),
                ring(1, [0.01, 0.0, -0.05], [0.0, 0.02, 0.0], [0.015, 0.0, 0.01]),
                pt(2, 0.0, 0.05, -0.2),
            ],
        ]
    }

    /// How many rings deflect each path.
    fn deflecting(routing: &Routing, data: &RoutingData, m: usize) -> usize {
        routing
            .point_range(m)
            .filter(|&i| data.nodes[i].ring.is_some() && data.nodes[i].active)
            .count()
    }

    #[test]
    fn ring_paths_moment_arms_and_their_derivatives_match_finite_differences() {
        let chain = Chain::new();
        let routing = Routing::new(&ring_paths(), &chain.topology()).expect("valid paths");
        // Central differences with h = 1e-6 as above; the ring solution is converged to
        // ~1e-13 rad, which moves l by far less (dl/dφ = 0 at the optimum). A configuration
        // whose ±h straddles a switch between straight and deflected is skipped for ∂R/∂θ
        // (∂R/∂θ jumps there) but not for R (continuous).
        let h = 1e-6;
        let mut deflected = [0usize; 3];
        let mut checked = 0;
        for i in 0..60 {
            let f = f64::from(i);
            let q = [
                0.0,
                0.9 * (0.37 * f).sin(),
                1.3 * (0.23 * f + 0.5).sin(),
                1.1 * (0.31 * f + 1.0).cos(),
                0.8 * (0.17 * f).sin(),
            ];
            let d = eval(&chain, &routing, &q);
            for (m, count) in deflected.iter_mut().enumerate() {
                *count += deflecting(&routing, &d, m);
                let dofs = routing.spanned_dofs(m).to_vec();
                let n = dofs.len();
                for j in 0..5 {
                    let (mut qp, mut qm) = (q, q);
                    qp[j] += h;
                    qm[j] -= h;
                    let (dp, dm) = (eval(&chain, &routing, &qp), eval(&chain, &routing, &qm));
                    let fd = (dp.l_mtu[m] - dm.l_mtu[m]) / (2.0 * h);
                    let an = dofs
                        .iter()
                        .position(|&x| x == j)
                        .map_or(0.0, |k| d.r_vals[routing.r_range(m).start + k]);
                    assert!(
                        (fd - an).abs() < 1e-8,
                        "R[{m},{j}] at {q:?}: {an} vs fd {fd}"
                    );
                    let same_set = routing.point_range(m).all(|i| {
                        dp.nodes[i].active == d.nodes[i].active
                            && dm.nodes[i].active == d.nodes[i].active
                    });
                    if let (Some(jl), true) = (dofs.iter().position(|&x| x == j), same_set) {
                        for kl in 0..n {
                            let r0 = routing.r_range(m).start + kl;
                            let fd2 = (dp.r_vals[r0] - dm.r_vals[r0]) / (2.0 * h);
                            let an2 = routing.dr_block(&d, m)[kl * n + jl];
                            assert!(
                                (fd2 - an2).abs() < 1e-6,
                                "dR[{m}][{kl},{jl}] at {q:?}: {an2} vs {fd2}"
                            );
                            checked += 1;
                        }
                    }
                }
            }
        }
        // The test is only worth something if the rings did deflect the paths, and two at once.
        assert!(
            deflected.iter().all(|&c| c > 5),
            "deflections {deflected:?}"
        );
        assert!(checked > 200);
    }

    #[test]
    fn ring_path_is_continuous_where_a_ring_starts_to_deflect_it() {
        let chain = Chain::new();
        let routing = Routing::new(&ring_paths(), &chain.topology()).expect("valid paths");
        // Sweep joint 2 finely; wherever the active set changes between neighbouring samples,
        // l and R must not jump (steps of 1e-5 rad move R by at most ~|∂R/∂θ| 1e-5).
        let mut switches = 0;
        let dq = 1e-5;
        let mut prev: Option<RoutingData> = None;
        for i in 0..=300_000 {
            let q = [0.0, 0.1, -1.5 + dq * f64::from(i), 0.2, 0.0];
            let d = eval(&chain, &routing, &q);
            if let Some(p) = &prev {
                let m = 0;
                let changed = routing
                    .point_range(m)
                    .any(|i| p.nodes[i].active != d.nodes[i].active);
                if changed {
                    switches += 1;
                    let r = routing.r_range(m).start;
                    assert!((d.l_mtu[m] - p.l_mtu[m]).abs() < 1e-6, "l jumps");
                    assert!((d.r_vals[r] - p.r_vals[r]).abs() < 1e-6, "R jumps");
                }
            }
            prev = Some(d);
        }
        assert!(switches >= 1, "the sweep never switched");
    }

    #[test]
    fn ring_path_rates_equal_moment_arms_times_velocities() {
        assert_rates_match_moment_arms(&ring_paths(), [0.0, 0.2, 0.9, -0.6, 0.5]);
    }
}
