//! The rigid-body algorithms allocate nothing: a counting global allocator watches forward
//! kinematics, RNEA, CRBA, ABA, forward dynamics by CRBA, Jacobians, centre of mass and
//! energies after their workspace has been built.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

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

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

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

    let before = ALLOCATIONS.load(Ordering::SeqCst);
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
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(sink.is_finite());
    assert_eq!(
        after - before,
        0,
        "allocations in the rigid-body algorithms"
    );
}
