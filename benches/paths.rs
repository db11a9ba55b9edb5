//! The paths of the 36 MTUs (lengths, moment arms and rates, after forward kinematics) and the
//! eight foot contacts (forces, generalised forces, event functions): their per-right-hand-side
//! cost on the default model.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use synmove::model::ModelFile;
use synmove::plant::assembly::Plant;
use synmove::plant::contact::{ContactOutput, EVENTS_PER_CONTACT};
use synmove::plant::kinematics::forward_kinematics_velocity;
use synmove::plant::routing::TreeFrames;

fn bench_paths(c: &mut Criterion) {
    let plant = Plant::from_model(&ModelFile::default_dhm().expect("model")).expect("plant");
    let mut data = plant.data();
    let nv = plant.skeleton.nv();
    let q = plant.q_initial.clone();
    let qd: Vec<f64> = (0..nv).map(|i| 0.1 * (i as f64).sin()).collect();

    c.bench_function("FK + 36 paths: l_MTU, R, l̇_MTU", |b| {
        b.iter(|| {
            plant
                .update_paths(&mut data, black_box(&q), false)
                .expect("dims");
            plant
                .routing
                .rates_from_moment_arms(black_box(&qd), &mut data.routing);
            data.routing.ld_mtu[0]
        });
    });
    // The paths alone, from frames already computed (the part routing adds to kinematics).
    plant.update_paths(&mut data, &q, false).expect("dims");
    let nb = plant.skeleton.bodies().len();
    let rot: Vec<_> = (0..nb)
        .map(|b| synmove::plant::kinematics::body_pose_at(&plant.skeleton, &data.skel, b).rot)
        .collect();
    let pos: Vec<_> = (0..nb)
        .map(|b| synmove::plant::kinematics::body_pose_at(&plant.skeleton, &data.skel, b).pos)
        .collect();
    let axis: Vec<_> = plant
        .skeleton
        .joints()
        .iter()
        .enumerate()
        .map(|(i, j)| data.skel.o_m_i[i].rot * j.axis.into_inner())
        .collect();
    let origin: Vec<_> = (0..nv).map(|i| data.skel.o_m_i[i].pos).collect();
    let frames = TreeFrames {
        body_rotation: &rot,
        body_origin: &pos,
        joint_axis: &axis,
        joint_origin: &origin,
    };
    let mut rd = plant.routing.data();
    c.bench_function("36 paths alone: l_MTU, R, l̇_MTU", |b| {
        b.iter(|| {
            plant.routing.evaluate(black_box(&frames), &mut rd);
            plant
                .routing
                .rates_from_moment_arms(black_box(&qd), &mut rd);
            rd.ld_mtu[0]
        });
    });
    c.bench_function("36 paths: ∂R/∂θ", |b| {
        b.iter(|| {
            plant
                .routing
                .moment_arm_derivatives(black_box(&frames), &mut rd);
            rd.dr_vals[0]
        });
    });

    // Contacts at the standing posture, slightly loaded.
    let mut qc = q.clone();
    qc[plant.skeleton.dof("base_z").expect("base")] = -0.0012;
    forward_kinematics_velocity(&plant.skeleton, &mut data.skel, &qc, &qd).expect("dims");
    let states = plant.initial_contact_states(&data);
    let mut out = vec![ContactOutput::default(); states.len()];
    let mut tau = vec![0.0; nv];
    let mut g = vec![0.0; EVENTS_PER_CONTACT * states.len()];
    c.bench_function("8 contacts: forces and Jᵀf", |b| {
        b.iter(|| {
            tau.fill(0.0);
            plant.add_contact_forces(&data, black_box(&states), &mut out, &mut tau);
            tau[2]
        });
    });
    c.bench_function("8 contacts: event functions", |b| {
        b.iter(|| {
            plant.contact_event_values(&data, black_box(&states), &mut g);
            g[0]
        });
    });
}

criterion_group!(benches, bench_paths);
criterion_main!(benches);
