//! Test-only helpers shared by the verification binaries: the default model, random states,
//! random kinematic trees, and a fixed-step classical Runge–Kutta integrator.
//!
//! The RK4 integrator lives here, not in the library, because it serves only as a reference
//! for invariants (energy, momentum): the project's integrators are checked against their own
//! references elsewhere.

#![allow(dead_code)]

use nalgebra::{Matrix3, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use synmove::model::ModelFile;
use synmove::plant::dynamics::aba;
use synmove::plant::skeleton::{BodyDef, DofRole, JointDef, JointKind, SkeletonBuilder};
use synmove::plant::spatial::{Inertia, Pose, rotation_about};
use synmove::plant::{Data, Skeleton};

/// The default digital human model's skeleton.
pub fn dhm() -> Skeleton {
    ModelFile::default_dhm()
        .expect("embedded model loads")
        .skeleton()
        .expect("embedded model builds")
}

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

pub fn uniform(r: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    if hi <= lo {
        return lo;
    }
    r.random_range(lo..hi)
}

pub fn random_unit(r: &mut ChaCha8Rng) -> Unit<Vector3<f64>> {
    loop {
        let v = Vector3::new(
            uniform(r, -1.0, 1.0),
            uniform(r, -1.0, 1.0),
            uniform(r, -1.0, 1.0),
        );
        let n = v.norm();
        if n > 0.1 && n <= 1.0 {
            return Unit::new_normalize(v);
        }
    }
}

pub fn random_rotation(r: &mut ChaCha8Rng) -> Matrix3<f64> {
    let axis = random_unit(r);
    rotation_about(&axis, uniform(r, -3.1, 3.1))
}

/// A random state of a skeleton: coordinates within `[-1, 1]` rad (base translations within
/// ±0.5 m, base pitch within ±1.2 rad, away from the Cardan singularity), velocities within
/// ±`vmax`, forces within ±`tmax`.
pub fn random_state(
    skel: &Skeleton,
    r: &mut ChaCha8Rng,
    vmax: f64,
    tmax: f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = skel.nv();
    let mut q: Vec<f64> = (0..n).map(|_| uniform(r, -1.0, 1.0)).collect();
    if let Some(fb) = skel.free_base() {
        for k in 0..3 {
            q[fb.dofs[k]] = uniform(r, -0.5, 0.5);
        }
        q[fb.dofs[3]] = uniform(r, -3.0, 3.0);
        q[fb.dofs[4]] = uniform(r, -1.2, 1.2);
        q[fb.dofs[5]] = uniform(r, -3.0, 3.0);
    }
    let qd = (0..n).map(|_| uniform(r, -vmax, vmax)).collect();
    let tau = (0..n).map(|_| uniform(r, -tmax, tmax)).collect();
    (q, qd, tau)
}

/// A random tree of `n` single-DoF joints: random parents (earlier joints or the world), kinds
/// (one in five prismatic), axes, placements and rigid bodies (0.2–5 kg, inertias with random
/// principal axes obeying the triangle inequality). `gravity` in m/s² along −z.
pub fn random_tree(seed: u64, n: usize, gravity: f64) -> Skeleton {
    let mut r = rng(seed);
    let mut b = SkeletonBuilder::new(Vector3::new(0.0, 0.0, -gravity));
    for i in 0..n {
        let parent = if i == 0 || r.random_bool(0.15) {
            None
        } else {
            Some(r.random_range(0..i))
        };
        let kind = if r.random_bool(0.2) {
            JointKind::Prismatic
        } else {
            JointKind::Revolute
        };
        let placement = Pose::new(
            random_rotation(&mut r),
            Vector3::new(
                uniform(&mut r, -0.5, 0.5),
                uniform(&mut r, -0.5, 0.5),
                uniform(&mut r, -0.5, 0.5),
            ),
        );
        let axis = random_unit(&mut r).into_inner() * uniform(&mut r, 0.5, 2.0);
        let j = b
            .add_joint(JointDef {
                name: format!("j{i}"),
                parent,
                placement,
                kind,
                axis,
                role: DofRole::Actuated,
                limits: [f64::NEG_INFINITY, f64::INFINITY],
            })
            .expect("valid joint");
        let mass = uniform(&mut r, 0.2, 5.0);
        let a = uniform(&mut r, 0.01, 0.3);
        let bb = uniform(&mut r, 0.01, 0.3);
        let c = uniform(&mut r, (a - bb).abs() + 0.005, a + bb);
        let rot = random_rotation(&mut r);
        let inertia = rot * Matrix3::from_diagonal(&Vector3::new(a, bb, c)) * rot.transpose();
        let com = Vector3::new(
            uniform(&mut r, -0.3, 0.3),
            uniform(&mut r, -0.3, 0.3),
            uniform(&mut r, -0.3, 0.3),
        );
        let body_placement = Pose::new(random_rotation(&mut r), Vector3::new(0.1, -0.05, 0.2));
        b.add_body(BodyDef {
            name: format!("b{i}"),
            joint: j,
            placement: body_placement,
            inertia: Inertia::new(mass, com, inertia),
        })
        .expect("valid body");
    }
    b.build()
}

/// max |a − b| / max(1e-300, max |b|): the norm-wise relative difference in the ∞-norm.
pub fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let num = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    let den = b.iter().map(|y| y.abs()).fold(0.0, f64::max).max(1e-300);
    num / den
}

/// One classical RK4 step of q̈ = ABA(q, q̇, τ) with constant τ.
pub fn rk4_step(
    skel: &Skeleton,
    data: &mut Data,
    q: &mut [f64],
    qd: &mut [f64],
    tau: &[f64],
    h: f64,
) {
    let n = q.len();
    let acc = |data: &mut Data, q: &[f64], qd: &[f64]| -> Vec<f64> {
        aba(skel, data, q, qd, tau, None)
            .expect("dimensions")
            .as_slice()
            .to_vec()
    };
    let k1q = qd.to_vec();
    let k1v = acc(data, q, qd);
    let q2: Vec<f64> = (0..n).map(|i| q[i] + 0.5 * h * k1q[i]).collect();
    let v2: Vec<f64> = (0..n).map(|i| qd[i] + 0.5 * h * k1v[i]).collect();
    let k2v = acc(data, &q2, &v2);
    let q3: Vec<f64> = (0..n).map(|i| q[i] + 0.5 * h * v2[i]).collect();
    let v3: Vec<f64> = (0..n).map(|i| qd[i] + 0.5 * h * k2v[i]).collect();
    let k3v = acc(data, &q3, &v3);
    let q4: Vec<f64> = (0..n).map(|i| q[i] + h * v3[i]).collect();
    let v4: Vec<f64> = (0..n).map(|i| qd[i] + h * k3v[i]).collect();
    let k4v = acc(data, &q4, &v4);
    for i in 0..n {
        q[i] += h / 6.0 * (k1q[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
        qd[i] += h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
    }
}

/// The built-in stance scenario's closed loop integrated to `outputs` × 10 ms, output by output
/// as a run advances (its step budget is per output interval): the loop, its integrator (whose
/// history the loop's right-hand side reads) and the state there.
pub fn stance_loop_at(outputs: u32) -> (synmove::sim::ClosedLoop, synmove::ode::Adams, Vec<f64>) {
    use synmove::ode::{Integrator, OutputMode};
    let sc = synmove::sim::Scenario::load("stance", &[], None).expect("scenario");
    let (mut sys, x0) = synmove::sim::ClosedLoop::new(&sc.model, None).expect("loop");
    let mut opts = sc.run.ode.clone();
    opts.history_steps = opts.history_steps.max(sys.history_steps_needed(opts.h_max));
    let mut ode = synmove::ode::Adams::new(x0.len(), opts).expect("integrator");
    ode.init(&mut sys, 0.0, &x0).expect("init");
    let mut y = x0;
    for i in 1..=outputs {
        let _reached = ode
            .advance(
                &mut sys,
                f64::from(i) * 0.01,
                OutputMode::Interpolate,
                &mut y,
            )
            .expect("stance runs");
    }
    (sys, ode, y)
}
