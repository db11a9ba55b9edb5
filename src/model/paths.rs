//! Muscle paths in the model file: each `[\[mtu\]]` has a `path`, a list of points from origin
//! over via points to insertion, each fixed to a body and given by its world coordinates in the
//! neutral posture (all joint angles zero). Neutral world coordinates keep the file independent
//! of how body frames are placed; the loader turns them into body-frame coordinates.

use serde::{Deserialize, Serialize};

use super::{FieldPath, Validator};

/// One path point, or with `ellipse` a via-ellipse: an elliptic ring the path runs through,
/// straight where it passes inside, else bent through the rim point that makes it shortest
/// (`plant::routing::ring`).
///
/// ```toml
/// { body = "thigh_l", at = [0.06, 0.085, 0.51], ellipse = { a = [0.0, 0.0, 0.02], b = [0.0, 0.03, 0.0] } }
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathPointSpec {
    /// The body the point (or ring) is fixed to.
    pub body: String,
    /// World coordinates in the neutral posture \[m\]: the point, or the ring's centre.
    pub at: [f64; 3],
    /// The ring's semi-axis vectors, world directions in the neutral posture \[m\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ellipse: Option<EllipseSpec>,
}

/// A via-ellipse's semi-axes: the rim is at + a cos φ + b sin φ (neutral world coordinates).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EllipseSpec {
    /// First semi-axis vector \[m\].
    pub a: [f64; 3],
    /// Second semi-axis vector \[m\], not parallel to `a`.
    pub b: [f64; 3],
}

/// Segments shorter than this are rejected as zero-length \[m\]: a path point placed twice.
pub const MIN_SEGMENT_LENGTH: f64 = 1e-4;

/// Checks one MTU's path against the body tree.
///
/// `body_names\[i\]` is body i's name and `body_parent\[i\]` its parent body (`None` for the root).
/// A path must have at least two points on known bodies, no zero-length segment, and must run
/// along the tree: the bodies of consecutive points may not go back to a body the path has left,
/// and every point must lie on a body of the tree path from the origin's body to the
/// insertion's (a via point elsewhere could never be reached by a string between them).
pub fn validate_path(
    path: &[PathPointSpec],
    base: &FieldPath,
    body_names: &[&str],
    body_parent: &[Option<usize>],
    v: &mut Validator,
) {
    if path.len() < 2 {
        v.error(
            base.clone(),
            format!(
                "a path needs an origin and an insertion (got {} point(s))",
                path.len()
            ),
        );
        return;
    }
    let Some(idx) = point_bodies(path, base, body_names, v) else {
        return;
    };
    check_segments(path, base, v);
    check_route(&idx, base, body_names, body_parent, v);
}

/// The body index of every point of `path`, each point's coordinates and via-ellipse checked
/// on the way; `None` (reported) at the first point on an unknown body.
fn point_bodies(
    path: &[PathPointSpec],
    base: &FieldPath,
    body_names: &[&str],
    v: &mut Validator,
) -> Option<Vec<usize>> {
    let mut idx = Vec::with_capacity(path.len());
    for (i, p) in path.iter().enumerate() {
        let pp = base.index(i);
        match body_names.iter().position(|n| *n == p.body) {
            Some(b) => idx.push(b),
            None => {
                v.error(pp.key("body"), format!("unknown body `{}`", p.body));
                return None;
            }
        }
        if !p.at.iter().all(|x| x.is_finite()) {
            v.error(pp.key("at"), "coordinates must be finite");
        }
        if let Some(e) = &p.ellipse {
            check_ellipse(e, i, path.len(), &pp, v);
        }
    }
    Some(idx)
}

/// Checks the via-ellipse `e` of point `i` (at `pp`) of a path of `n` points: finite,
/// non-parallel semi-axes, and neither the origin nor the insertion.
fn check_ellipse(e: &EllipseSpec, i: usize, n: usize, pp: &FieldPath, v: &mut Validator) {
    let ep = pp.key("ellipse");
    let finite = e.a.iter().chain(&e.b).all(|x| x.is_finite());
    let cross = [
        e.a[1] * e.b[2] - e.a[2] * e.b[1],
        e.a[2] * e.b[0] - e.a[0] * e.b[2],
        e.a[0] * e.b[1] - e.a[1] * e.b[0],
    ];
    let norm = |x: &[f64; 3]| (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
    let area = norm(&cross);
    let scale = norm(&e.a) * norm(&e.b);
    v.check(
        finite && scale >= MIN_SEGMENT_LENGTH.powi(2) && area > 1e-6 * scale,
        ep,
        || {
            "a via-ellipse needs finite, non-zero semi-axes a and b that are not parallel"
                .to_string()
        },
    );
    if i == 0 || i + 1 == n {
        v.error(
            pp.key("ellipse"),
            "a path must start and end at a plain point, not a via-ellipse",
        );
    }
}

/// Checks the number of via-ellipses and every segment's length.
fn check_segments(path: &[PathPointSpec], base: &FieldPath, v: &mut Validator) {
    let n_rings = path.iter().filter(|p| p.ellipse.is_some()).count();
    v.check(
        n_rings <= crate::plant::routing::MAX_RINGS,
        base.clone(),
        || {
            format!(
                "{n_rings} via-ellipses in one path (at most {})",
                crate::plant::routing::MAX_RINGS
            )
        },
    );
    for i in 1..path.len() {
        let (a, b) = (path[i - 1].at, path[i].at);
        let len = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
        v.check(len >= MIN_SEGMENT_LENGTH, base.index(i).key("at"), || {
            format!(
                "zero-length segment: point {i} is {len:.2e} m from point {} (minimum {MIN_SEGMENT_LENGTH} m)",
                i - 1
            )
        });
    }
}

/// Checks that the points' bodies `idx` run along the tree path from the origin's body to the
/// insertion's, never back.
fn check_route(
    idx: &[usize],
    base: &FieldPath,
    body_names: &[&str],
    body_parent: &[Option<usize>],
    v: &mut Validator,
) {
    // The tree path between origin and insertion bodies.
    // Bounded by the number of bodies, so a cyclic tree (reported elsewhere) cannot hang.
    let chain = |mut b: usize| {
        let mut c = vec![b];
        while let Some(p) = body_parent.get(b).copied().flatten() {
            if c.len() > body_parent.len() {
                break;
            }
            c.push(p);
            b = p;
        }
        c
    };
    let (first, last) = (idx[0], idx[idx.len() - 1]);
    let (ca, cb) = (chain(first), chain(last));
    let Some(common) = ca.iter().find(|b| cb.contains(b)).copied() else {
        v.error(
            base.clone(),
            "origin and insertion lie on unconnected bodies",
        );
        return;
    };
    let mut route: Vec<usize> = ca.iter().take_while(|&&b| b != common).copied().collect();
    route.push(common);
    let down: Vec<usize> = cb.iter().take_while(|&&b| b != common).copied().collect();
    route.extend(down.iter().rev());
    let mut last_pos = 0;
    for (i, &b) in idx.iter().enumerate() {
        match route.iter().position(|&r| r == b) {
            None => v.error(
                base.index(i).key("body"),
                format!(
                    "body `{}` is not on the tree path from `{}` to `{}`: the path cannot reach it",
                    body_names[b], body_names[first], body_names[last]
                ),
            ),
            Some(pos) if pos < last_pos => v.error(
                base.index(i).key("body"),
                format!(
                    "body `{}` goes back along the tree path: points must run from origin to insertion",
                    body_names[b]
                ),
            ),
            Some(pos) => last_pos = pos,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NAMES: [&str; 5] = ["pelvis", "thigh", "shank", "foot", "torso"];
    const PARENT: [Option<usize>; 5] = [None, Some(0), Some(1), Some(2), Some(0)];

    fn pt(body: &str, z: f64) -> PathPointSpec {
        PathPointSpec {
            body: body.into(),
            at: [0.0, 0.0, z],
            ellipse: None,
        }
    }

    fn problems(path: &[PathPointSpec]) -> Vec<String> {
        let mut v = Validator::new();
        validate_path(
            path,
            &FieldPath::root().key("path"),
            &NAMES,
            &PARENT,
            &mut v,
        );
        v.problems()
            .iter()
            .map(|(p, m)| format!("{p}: {m}"))
            .collect()
    }

    #[test]
    fn a_path_along_the_tree_is_accepted() {
        assert!(problems(&[pt("thigh", 0.8), pt("shank", 0.4), pt("foot", 0.05)]).is_empty());
        assert!(problems(&[pt("torso", 1.2), pt("pelvis", 1.0), pt("thigh", 0.8)]).is_empty());
    }

    #[test]
    fn rejections_name_the_field() {
        let p = problems(&[pt("thigh", 0.8)]);
        assert!(p[0].starts_with("path: a path needs"), "{p:?}");
        let p = problems(&[pt("thigh", 0.8), pt("shin", 0.4)]);
        assert!(p[0].starts_with("path[1].body: unknown body"), "{p:?}");
        let p = problems(&[pt("thigh", 0.8), pt("shank", 0.8)]);
        assert!(p[0].starts_with("path[1].at: zero-length"), "{p:?}");
        let p = problems(&[pt("thigh", 0.8), pt("torso", 1.2), pt("shank", 0.4)]);
        assert!(
            p[0].starts_with("path[1].body: body `torso` is not on the tree path"),
            "{p:?}"
        );
        let p = problems(&[
            pt("thigh", 0.8),
            pt("shank", 0.4),
            pt("thigh", 0.7),
            pt("foot", 0.1),
        ]);
        assert!(
            p[0].starts_with("path[2].body: body `thigh` goes back"),
            "{p:?}"
        );
    }
}
