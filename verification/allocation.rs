//! The rigid-body algorithms allocate nothing: a counting global allocator watches forward
//! kinematics, RNEA, CRBA, ABA, forward dynamics by CRBA, Jacobians, centre of mass and
//! energies after their workspace has been built; and so does K_θ⁻¹ by faer's LU on its
//! workspace.

#[path = "alloc_counter.rs"]
mod alloc_counter;
mod common;

use nalgebra::Vector3;
use synmove::plant::Data;
use synmove::plant::dynamics::{
    aba, crba, forward_dynamics_crba, kinetic_energy, momentum, potential_energy, rnea,
};
use synmove::plant::kinematics::{
    JacobianFrame, add_point_force_at, body_jacobian_at, body_jacobian_buffer,
    center_of_mass_velocity, com_jacobian, forward_kinematics, forward_kinematics_velocity,
    point_jacobian_at, point_jacobian_buffer, point_velocity_at,
};
use synmove::plant::spatial::Force;

#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

#[test]
fn rigid_body_algorithms_do_not_allocate() {
    let skel = common::dhm();
    let mut data = Data::new(&skel);
    let mut r = common::rng(1);
    let (q, qd, tau) = common::random_state(&skel, &mut r, 1.0, 10.0);
    let fext =
        vec![Force::new(Vector3::new(1.0, 2.0, 3.0), Vector3::new(0.0, 0.0, 50.0)); skel.nv()];
    let mut j3 = point_jacobian_buffer(&skel);
    let mut j6 = body_jacobian_buffer(&skel);
    let mut out = vec![0.0; skel.nv()];
    let foot = skel.body_by_name("foot_l").expect("foot");
    let p = Vector3::new(0.0678, 0.0391, -0.0361);

    let (sink, allocations) = alloc_counter::count_allocations(|| {
        let mut sink = 0.0;
        for _ in 0..10 {
            forward_kinematics(&skel, &mut data, &q).expect("dims");
            forward_kinematics_velocity(&skel, &mut data, &q, &qd).expect("dims");
            sink += point_velocity_at(&skel, &data, foot, &p).x;
            point_jacobian_at(&skel, &data, foot, &p, &mut j3).expect("dims");
            body_jacobian_at(&skel, &data, foot, JacobianFrame::Local, &mut j6).expect("dims");
            add_point_force_at(
                &skel,
                &data,
                foot,
                &p,
                &Vector3::new(0.0, 0.0, 400.0),
                &mut out,
            )
            .expect("dims");
            sink += rnea(&skel, &mut data, &q, &qd, &tau, Some(&fext)).expect("dims")[0];
            sink += crba(&skel, &mut data, &q).expect("dims")[(7, 7)];
            sink += aba(&skel, &mut data, &q, &qd, &tau, Some(&fext)).expect("dims")[0];
            sink += forward_dynamics_crba(&skel, &mut data, &q, &qd, &tau, None).expect("PD")[0];
            com_jacobian(&skel, &mut data, &q, &mut j3).expect("dims");
            sink += center_of_mass_velocity(&skel, &mut data, &q, &qd)
                .expect("dims")
                .1
                .x;
            sink += kinetic_energy(&skel, &mut data, &q, &qd).expect("dims");
            sink += potential_energy(&skel, &mut data, &q).expect("dims");
            sink += momentum(&skel, &mut data, &q, &qd).expect("dims").f.x;
        }
        sink
    });
    assert!(sink.is_finite());
    assert_eq!(allocations, 0, "allocations in the rigid-body algorithms");
}

/// K_θ⁻¹ by faer's LU (the τ-controller's path when K_θ is not diagonal by structure) works on
/// its workspace alone, as the right-hand side it runs in.
#[test]
fn the_stiffness_inverse_does_not_allocate() {
    use synmove::control::conceptional::StiffnessInverse;
    let n = 8;
    // A negative-definite, non-diagonal K (a servo stiffness's sign), off-diagonal coupling.
    let k: Vec<f64> = (0..n * n)
        .map(|e| {
            let (i, j) = (e / n, e % n);
            if i == j {
                -400.0 - 10.0 * i as f64
            } else {
                15.0 / (1.0 + (i as f64 - j as f64).abs())
            }
        })
        .collect();
    let mut inv = vec![0.0; n * n];
    let mut w = StiffnessInverse::new(n);
    w.invert(&k, &mut inv, 1e-10).expect("regular");
    let (sink, allocations) = alloc_counter::count_allocations(|| {
        let mut sink = 0.0;
        for _ in 0..10 {
            w.invert(&k, &mut inv, 1e-10).expect("regular");
            sink += inv[0];
        }
        sink
    });
    assert!(sink.is_finite());
    assert_eq!(allocations, 0);
    // And it is the inverse.
    for i in 0..n {
        for j in 0..n {
            let p: f64 = (0..n).map(|m| k[i * n + m] * inv[m * n + j]).sum();
            assert!(
                (p - f64::from(u8::from(i == j))).abs() < 1e-12,
                "({i}, {j}): {p}"
            );
        }
    }
}
