//! The moment-arm derivatives ∂R/∂θ: the closed form for plain paths and, for paths with
//! via-ellipses, the Hessian over DoFs and rim angles reduced by its Schur complement.

use nalgebra::{Matrix4, Vector3};

use super::ring::{self, Node};
use super::{RingTerm, Routing, RoutingData, TreeFrames};

impl Routing {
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

    /// ∂R/∂θ of one path with via-ellipses (needs [`Routing::evaluate`] first): the Hessian of
    /// the deflected path's length over the spanned DoFs and the active rings' angles, reduced
    /// by its Schur complement ([`ring`] module docs). `(frames, data.nodes) => data.dr_vals`
    /// for MTU `m`.
    pub(super) fn ring_derivatives(
        &self,
        m: usize,
        frames: &TreeFrames<'_>,
        data: &mut RoutingData,
    ) {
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
