//! Tests of the paths against an independent forward kinematics and finite differences.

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
