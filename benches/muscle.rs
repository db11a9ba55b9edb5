//! One MTU's evaluation (activity, forces, l̇_CE, quasi-static derivatives) and all 36 MTUs of
//! the default model: the per-right-hand-side cost of the muscles.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use synmove::model::muscles::MuscleSections;

fn bench_muscle(c: &mut Criterion) {
    let set = MuscleSections::load_default().expect("default muscles");
    let act = set.activation;
    let m = set.get("An_Ex_l").expect("listed").params;
    let l_ce = 1.05 * m.l_ce_opt();
    let l_mtu = l_ce + 1.02 * m.l_see0();

    c.bench_function("one MTU: contraction (forces, l̇_CE) at given a", |b| {
        b.iter(|| {
            m.contraction(
                black_box(l_ce),
                black_box(l_mtu),
                black_box(0.01),
                black_box(0.3),
            )
        });
    });
    c.bench_function(
        "one MTU: evaluate (activity, forces, l̇_CE, derivatives)",
        |b| {
            b.iter(|| {
                let e = m
                    .evaluate(
                        &act,
                        black_box(l_ce),
                        black_box(l_mtu),
                        black_box(0.01),
                        0.2,
                    )
                    .expect("valid");
                (e, e.quasi_static.dl_ce_dl_mtu())
            });
        },
    );

    // 36 MTUs at spread states, eccentric and concentric.
    let states: Vec<(f64, f64, f64, f64)> = set
        .mtus
        .iter()
        .enumerate()
        .map(|(k, mtu)| {
            let p = &mtu.params;
            let x = 0.8 + 0.4 * (k as f64 / 35.0);
            let l = x * p.l_ce_opt();
            let w = if k % 2 == 0 { 0.02 } else { -0.02 };
            (l, l + 1.01 * p.l_see0(), w, 0.05 + 0.9 * (k as f64 / 35.0))
        })
        .collect();
    let mut out = vec![0.0; set.len()];
    c.bench_function("36 MTUs: evaluate", |b| {
        b.iter(|| {
            for ((mtu, &(l, lm, w, g)), o) in set.mtus.iter().zip(&states).zip(out.iter_mut()) {
                let e = mtu
                    .params
                    .evaluate(
                        &act,
                        black_box(l),
                        black_box(lm),
                        black_box(w),
                        black_box(g),
                    )
                    .expect("valid");
                *o = e.contraction.l_ce_dot + e.quasi_static.df_mtu_dl_ce;
            }
            black_box(&out);
        });
    });
}

criterion_group!(benches, bench_muscle);
criterion_main!(benches);
