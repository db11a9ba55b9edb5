//! Building the paths: the checks of each path and the tables precomputed from the tree
//! topology (spanned DoFs, segments and their terms, point masks, nearer-root tables), and the
//! workspace sized for them.

use nalgebra::Vector3;

use super::ring::{MAX_RINGS, Node};
use super::{PathPoint, Routing, RoutingData, RoutingError, RoutingTopology, SegTerm, Segment};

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
