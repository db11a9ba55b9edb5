//! Evaluating the paths: lengths l_MTU and moment arms R (plain and via-ellipse paths), the
//! length rates l̇_MTU, and the placing of all points for drawing.

use nalgebra::Vector3;

use super::ring::{self, Node, WorldRing};
use super::{Routing, RoutingData, TreeFrames};

impl Routing {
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
    pub(super) fn evaluate_rings(&self, m: usize, frames: &TreeFrames<'_>, data: &mut RoutingData) {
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
