//! Via-ellipses (Hammer et al. 2019): elliptic rings, each fixed to a body, that a muscle path
//! runs through.
//!
//! A ring is E(φ) = c + a cos φ + b sin φ in its body (centre c, semi-axis vectors a, b; not
//! parallel), and the disc it bounds lies in the plane through c spanned by a and b. Between
//! its neighbours on the path (the nearest plain points or deflected rings before and after
//! it) the path runs straight when the line through the neighbours crosses the ring's plane
//! inside the disc; otherwise the path is *deflected*: it bends through the rim point E(φ*)
//! that makes the path shortest, and the via point slides along the rim as the joints move.
//! A line parallel to the plane counts as outside. Consecutive rings are solved together: the
//! active set (which rings deflect the path) is found by adding violated rings and releasing
//! rings whose neighbours' line passes inside them, and the rim angles of the active rings by
//! a damped Newton iteration on the path length, always started from the crossing points of
//! the neighbours' line (so the result is a function of the configuration alone, not of an
//! earlier evaluation).
//!
//! # Derivatives
//! With φ* a minimiser of L(q, φ), the envelope theorem gives the moment arms at fixed φ:
//! R = ∂L/∂q, the rim points moving with their rings' bodies, so the segment formulas of the
//! module above apply unchanged. The Hessian needs how φ* moves: with H the Hessian of L over
//! (θ, φ),
//!
//! ∂R/∂θ = H_θθ − H_θφ H_φφ⁻¹ H_φθ,
//!
//! each block summed over the segments of the deflected path from
//! ∂²ℓ/∂u∂v = (∂s_u·∂s_v − (e·∂s_u)(e·∂s_v))/ℓ + e·∂²s_uv, with ∂X/∂φ = t = −a sin φ + b cos φ,
//! ∂²X/∂φ² = −(X − c) and ∂²X/∂q_j∂φ = a_j × t for a joint j above the ring's body. Where a ring
//! starts or stops deflecting the path, l_MTU and R are continuous (the rim point lies on the
//! straight line there) and ∂R/∂θ jumps.

use nalgebra::{Matrix2, Matrix4, Vector2, Vector3, Vector4};

/// Most rings one path may hold (the Newton system is solved in a 4 × 4 block).
pub const MAX_RINGS: usize = 4;

/// The two semi-axis vectors of a ring in its body's frame \[m\]; the centre is the path
/// point's `local`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingAxes {
    /// First semi-axis vector a (E(0) = c + a).
    pub a: Vector3<f64>,
    /// Second semi-axis vector b (E(π/2) = c + b).
    pub b: Vector3<f64>,
}

/// A ring in the world: centre, semi-axes.
#[derive(Debug, Clone, Copy)]
pub(super) struct WorldRing {
    pub c: Vector3<f64>,
    pub a: Vector3<f64>,
    pub b: Vector3<f64>,
}

impl WorldRing {
    /// The rim point at `phi`.
    #[inline]
    pub fn point(&self, phi: f64) -> Vector3<f64> {
        let (s, c) = phi.sin_cos();
        self.c + self.a * c + self.b * s
    }

    /// The rim tangent ∂E/∂φ at `phi`.
    #[inline]
    pub fn tangent(&self, phi: f64) -> Vector3<f64> {
        let (s, c) = phi.sin_cos();
        self.b * c - self.a * s
    }

    /// The disc coordinates (α, β) of the point where the line through `p` and `q` meets the
    /// ring's plane (c + α a + β b), or `None` when the line is parallel to the plane.
    pub fn crossing(&self, p: &Vector3<f64>, q: &Vector3<f64>) -> Option<(f64, f64)> {
        let n = self.a.cross(&self.b);
        let d = q - p;
        let den = n.dot(&d);
        let scale = n.norm() * d.norm();
        // Also true for a NaN direction.
        if den.abs().partial_cmp(&(1e-12 * scale)) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        let x = p + d * (n.dot(&(self.c - p)) / den) - self.c;
        // Least squares in the plane: the Gram system of (a, b).
        let g = Matrix2::new(
            self.a.dot(&self.a),
            self.a.dot(&self.b),
            self.a.dot(&self.b),
            self.b.dot(&self.b),
        );
        let rhs = Vector2::new(self.a.dot(&x), self.b.dot(&x));
        let sol = g.try_inverse()? * rhs;
        Some((sol[0], sol[1]))
    }

    /// Whether the line through `p` and `q` passes inside the disc (its rim included).
    pub fn passes_inside(&self, p: &Vector3<f64>, q: &Vector3<f64>) -> bool {
        self.crossing(p, q)
            .is_some_and(|(al, be)| al * al + be * be <= 1.0)
    }

    /// The rim angle nearest, in disc coordinates, to where the line through `p` and `q`
    /// meets the plane (the Newton iteration's start); 0 for a line parallel to the plane.
    pub fn start_angle(&self, p: &Vector3<f64>, q: &Vector3<f64>) -> f64 {
        self.crossing(p, q).map_or(0.0, |(al, be)| be.atan2(al))
    }
}

/// One node of a ring path in the world: a plain point, or a ring with its current state.
#[derive(Debug, Clone, Copy)]
pub(super) struct Node {
    /// The point on the path: the plain point, or an active ring's rim point.
    pub x: Vector3<f64>,
    /// `Some` for a ring.
    pub ring: Option<WorldRing>,
    /// Rim angle (active rings).
    pub phi: f64,
    /// Whether this ring deflects the path (plain points: always true, they are on it).
    pub active: bool,
}

/// The nodes on the current path (plain points and active rings), in order, as indices into
/// `nodes`; written into `out`, returns how many.
pub(super) fn path_nodes(nodes: &[Node], out: &mut [usize]) -> usize {
    let mut k = 0;
    for (i, n) in nodes.iter().enumerate() {
        if n.active {
            out[k] = i;
            k += 1;
        }
    }
    k
}

/// The length of the path through the nodes on it.
fn path_length(nodes: &[Node]) -> f64 {
    let mut l = 0.0;
    let mut prev: Option<Vector3<f64>> = None;
    for n in nodes.iter().filter(|n| n.active) {
        if let Some(p) = prev {
            l += (n.x - p).norm();
        }
        prev = Some(n.x);
    }
    l
}

/// The neighbours of node `i` on the current path: the nearest active nodes before and after.
fn neighbours(nodes: &[Node], i: usize) -> (usize, usize) {
    let before = (0..i).rev().find(|&j| nodes[j].active).unwrap_or(0);
    let after = (i + 1..nodes.len())
        .find(|&j| nodes[j].active)
        .unwrap_or(nodes.len() - 1);
    (before, after)
}

/// Solves one path: which rings deflect it and where on their rims. `nodes[0]` and the last
/// node are plain points; every ring starts inactive. Allocates nothing.
pub(super) fn solve(nodes: &mut [Node]) {
    let n = nodes.len();
    for node in nodes.iter_mut() {
        node.active = node.ring.is_none();
    }
    // Each pass changes one ring; the bound only guards against cycling.
    for _ in 0..4 * n + 4 {
        let mut changed = false;
        // Release a deflecting ring whose neighbours' line passes inside it.
        for i in 1..n - 1 {
            if let (true, Some(ring)) = (nodes[i].active, nodes[i].ring) {
                let (p, q) = neighbours(nodes, i);
                if ring.passes_inside(&nodes[p].x, &nodes[q].x) {
                    nodes[i].active = false;
                    changed = true;
                    break;
                }
            }
        }
        if !changed {
            // Engage the first ring the path misses.
            for i in 1..n - 1 {
                if let (false, Some(ring)) = (nodes[i].active, nodes[i].ring) {
                    let (p, q) = neighbours(nodes, i);
                    if !ring.passes_inside(&nodes[p].x, &nodes[q].x) {
                        nodes[i].active = true;
                        nodes[i].phi = ring.start_angle(&nodes[p].x, &nodes[q].x);
                        nodes[i].x = ring.point(nodes[i].phi);
                        changed = true;
                        break;
                    }
                }
            }
        }
        if !changed {
            break;
        }
        newton(nodes);
    }
    // Inactive rings: the point where the straight path crosses the plane (for drawing).
    for i in 1..n - 1 {
        if let (false, Some(ring)) = (nodes[i].active, nodes[i].ring) {
            let (p, q) = neighbours(nodes, i);
            let (a, b) = (nodes[p].x, nodes[q].x);
            nodes[i].x = ring
                .crossing(&a, &b)
                .map_or(ring.c, |(al, be)| ring.c + ring.a * al + ring.b * be);
        }
    }
}

/// The gradient and Hessian of the path length over the active rings' angles, in path order
/// (`idx`: the active rings' node indices; at most [`MAX_RINGS`]).
fn phi_derivatives(nodes: &[Node], idx: &[usize]) -> (Vector4<f64>, Matrix4<f64>) {
    let mut g = Vector4::zeros();
    let mut h = Matrix4::identity();
    for (r, &i) in idx.iter().enumerate() {
        h[(r, r)] = 0.0;
        let Some(ring) = nodes[i].ring else { continue };
        let (p, q) = neighbours(nodes, i);
        let x = nodes[i].x;
        let t = ring.tangent(nodes[i].phi);
        let xpp = -(x - ring.c);
        let (sin, sout) = (x - nodes[p].x, nodes[q].x - x);
        let (lin, lout) = (sin.norm(), sout.norm());
        let ein = if lin > 0.0 { sin / lin } else { sin };
        let eout = if lout > 0.0 { sout / lout } else { sout };
        g[r] = (ein - eout).dot(&t);
        let tt = t.dot(&t);
        let mut hrr = (ein - eout).dot(&xpp);
        if lin > 0.0 {
            hrr += (tt - ein.dot(&t).powi(2)) / lin;
        }
        if lout > 0.0 {
            hrr += (tt - eout.dot(&t).powi(2)) / lout;
        }
        h[(r, r)] = hrr;
        // Coupling with the next active ring through their common segment.
        if r + 1 < idx.len()
            && idx[r + 1] == q
            && lout > 0.0
            && let Some(next) = nodes[q].ring
        {
            {
                let tn = next.tangent(nodes[q].phi);
                let hc = (-t.dot(&tn) + eout.dot(&t) * eout.dot(&tn)) / lout;
                h[(r, r + 1)] = hc;
                h[(r + 1, r)] = hc;
            }
        }
    }
    (g, h)
}

/// The active rings' node indices in path order; returns how many.
fn active_rings(nodes: &[Node], idx: &mut [usize; MAX_RINGS]) -> usize {
    let mut k = 0;
    for (i, n) in nodes.iter().enumerate() {
        if n.active && n.ring.is_some() && k < MAX_RINGS {
            idx[k] = i;
            k += 1;
        }
    }
    k
}

/// Damped Newton on the active rings' angles: a step of (H + μI)⁻¹g with μ raised until H + μI
/// is positive definite, shortened to at most 0.5 rad, halved until the length decreases (steps below 1e-5 rad are taken
/// whole); stops when the largest step is below 1e-15 rad, the gradient vanishes, or after 60
/// steps.
fn newton(nodes: &mut [Node]) {
    let mut idx = [0usize; MAX_RINGS];
    let k = active_rings(nodes, &mut idx);
    if k == 0 {
        return;
    }
    let idx = &idx[..k];
    for _ in 0..60 {
        let (g, h) = phi_derivatives(nodes, idx);
        let gmax = g.iter().take(k).fold(0.0_f64, |m, x| m.max(x.abs()));
        if gmax == 0.0 {
            return;
        }
        let scale = (0..k)
            .fold(0.0_f64, |m, r| m.max(h[(r, r)].abs()))
            .max(1e-12);
        let mut mu = 0.0;
        let step = loop {
            let mut hm = h;
            for r in 0..k {
                hm[(r, r)] += mu;
            }
            if let Some(ch) = hm.cholesky() {
                break -ch.solve(&g);
            }
            mu = if mu == 0.0 { 1e-6 * scale } else { 10.0 * mu };
        };
        // A trust region of 0.5 rad: far from the minimum an almost singular H would send
        // the angles around the rim, to another local minimum.
        let big = (0..k).fold(0.0_f64, |m, r| m.max(step[r].abs()));
        let step = if big > 0.5 { step * (0.5 / big) } else { step };
        let l0 = path_length(nodes);
        let saved: [f64; MAX_RINGS] =
            std::array::from_fn(|r| if r < k { nodes[idx[r]].phi } else { 0.0 });
        // Near the minimum the length is flat to rounding (a step δ changes it by ~H δ²), so
        // a short Newton step is taken as it is: the quadratic convergence needs no search.
        let smax0 = (0..k).fold(0.0_f64, |m, r| m.max(step[r].abs()));
        let mut alpha = 1.0;
        let mut accepted = smax0 < 1e-5;
        if accepted {
            for (r, &i) in idx.iter().enumerate() {
                if let Some(ring) = nodes[i].ring {
                    nodes[i].phi = saved[r] + step[r];
                    nodes[i].x = ring.point(nodes[i].phi);
                }
            }
        }
        for _ in 0..40 {
            if accepted {
                break;
            }
            for (r, &i) in idx.iter().enumerate() {
                if let Some(ring) = nodes[i].ring {
                    nodes[i].phi = saved[r] + alpha * step[r];
                    nodes[i].x = ring.point(nodes[i].phi);
                }
            }
            if path_length(nodes) <= l0 {
                accepted = true;
                break;
            }
            alpha *= 0.5;
        }
        let smax = (0..k).fold(0.0_f64, |m, r| m.max((alpha * step[r]).abs()));
        if !accepted {
            for (r, &i) in idx.iter().enumerate() {
                if let Some(ring) = nodes[i].ring {
                    nodes[i].phi = saved[r];
                    nodes[i].x = ring.point(saved[r]);
                }
            }
            return;
        }
        if smax < 1e-15 {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plain(x: f64, y: f64, z: f64) -> Node {
        Node {
            x: Vector3::new(x, y, z),
            ring: None,
            phi: 0.0,
            active: true,
        }
    }

    fn ring(c: [f64; 3], a: [f64; 3], b: [f64; 3]) -> Node {
        let ring = WorldRing {
            c: Vector3::from(c),
            a: Vector3::from(a),
            b: Vector3::from(b),
        };
        Node {
            x: ring.c,
            ring: Some(ring),
            phi: 0.0,
            active: false,
        }
    }

    #[test]
    fn a_line_through_the_disc_stays_straight() {
        let mut nodes = [
            plain(0.0, 0.0, 1.0),
            ring([0.0, 0.0, 0.5], [0.1, 0.0, 0.0], [0.0, 0.05, 0.0]),
            plain(0.05, 0.0, 0.0),
        ];
        solve(&mut nodes);
        assert!(!nodes[1].active);
        assert!((path_length(&nodes) - (0.05f64.powi(2) + 1.0).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn a_line_outside_bends_through_the_shortest_rim_point() {
        // A circle of radius 0.1 about (0, 0, 0.5) in the plane z = 0.5; the straight line from
        // (0.3, 0, 1) to (0.3, 0, 0) passes at x = 0.3, outside. By symmetry the path bends
        // through the rim point nearest in the xz plane, (0.1, 0, 0.5).
        let mut nodes = [
            plain(0.3, 0.0, 1.0),
            ring([0.0, 0.0, 0.5], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]),
            plain(0.3, 0.0, 0.0),
        ];
        solve(&mut nodes);
        assert!(nodes[1].active);
        assert!((nodes[1].x - Vector3::new(0.1, 0.0, 0.5)).norm() < 1e-12);
        // And it is the shortest over the rim (a dense scan).
        let r = nodes[1].ring.expect("ring");
        let (p, q) = (nodes[0].x, nodes[2].x);
        let best = (0..100_000)
            .map(|i| {
                let e = r.point(f64::from(i) * std::f64::consts::TAU / 100_000.0);
                (e - p).norm() + (q - e).norm()
            })
            .fold(f64::INFINITY, f64::min);
        assert!(path_length(&nodes) <= best + 1e-12);
    }
}
