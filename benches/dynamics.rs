//! Rigid-body algorithms on the digital human model (26 DoFs): forward kinematics, RNEA, CRBA,
//! ABA and forward dynamics by a Cholesky solve of the CRBA matrix, at one random state.
//!
//! Run briefly: `cargo bench --bench dynamics -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use synmove::model::ModelFile;
use synmove::plant::Data;
use synmove::plant::dynamics::{aba, crba, forward_dynamics_crba, rnea};
use synmove::plant::kinematics::{forward_kinematics, forward_kinematics_velocity};

fn bench(c: &mut Criterion) {
    let Ok(skel) = ModelFile::default_dhm().and_then(|f| {
        f.skeleton().map_err(|e| {
            synmove::model::ModelError::single(String::new(), None, String::new(), e.to_string())
        })
    }) else {
        eprintln!("the embedded model does not load");
        return;
    };
    let mut data = Data::new(&skel);
    let mut r = ChaCha8Rng::seed_from_u64(1);
    let n = skel.nv();
    let mut draw = |s: f64| -> Vec<f64> { (0..n).map(|_| r.random_range(-s..s)).collect() };
    let (q, qd, qdd, tau) = (draw(0.5), draw(1.0), draw(1.0), draw(20.0));
    let mut g = c.benchmark_group("dhm");
    g.bench_function("forward_kinematics", |b| {
        b.iter(|| forward_kinematics(&skel, &mut data, black_box(&q)).is_ok())
    });
    g.bench_function("forward_kinematics_velocity", |b| {
        b.iter(|| {
            forward_kinematics_velocity(&skel, &mut data, black_box(&q), black_box(&qd)).is_ok()
        })
    });
    g.bench_function("rnea", |b| {
        b.iter(|| {
            rnea(
                &skel,
                &mut data,
                black_box(&q),
                black_box(&qd),
                black_box(&qdd),
                None,
            )
            .map(|t| t[0])
        })
    });
    g.bench_function("crba", |b| {
        b.iter(|| crba(&skel, &mut data, black_box(&q)).map(|m| m[(0, 0)]))
    });
    g.bench_function("aba", |b| {
        b.iter(|| {
            aba(
                &skel,
                &mut data,
                black_box(&q),
                black_box(&qd),
                black_box(&tau),
                None,
            )
            .map(|a| a[0])
        })
    });
    g.bench_function("forward_dynamics_crba", |b| {
        b.iter(|| {
            forward_dynamics_crba(
                &skel,
                &mut data,
                black_box(&q),
                black_box(&qd),
                black_box(&tau),
                None,
            )
            .map(|a| a[0])
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
