//! The generated chain family and the growth of the right-hand side's work, checked by
//! structure and counts, never by timing: every size loads through the normal model-file path
//! and starts at rest; the sparsity of R, the path points, the contact supports and the
//! co-contraction components grow as the cost model of docs/performance.md ("Scaling") says
//! (linear except the null space of chains joined by bi-articular MTUs, whose component is a
//! whole chain); the right-hand side of a generated body allocates nothing, also on the dense (faer) path of a
//! large co-contraction component; and the two commands work and fail cleanly.

#[path = "alloc_counter.rs"]
mod alloc_counter;

use std::process::{Command, Output};

use synmove::model::ModelFile;
use synmove::model::generate::{ChainBodyParams, generate_and_load};
use synmove::ode::{Adams, Integrator, OdeOptions};
use synmove::sim::ClosedLoop;

#[global_allocator]
static ALLOC: alloc_counter::Counting = alloc_counter::Counting;

const SIZES: [usize; 5] = [1, 2, 4, 8, 16];

fn closed_loop(params: &ChainBodyParams) -> (ClosedLoop, Vec<f64>, Adams) {
    let base = ModelFile::default_dhm().expect("default model");
    let (file, _) = generate_and_load(params, &base, "<generated>").expect("generates and loads");
    let (mut sys, y0) = ClosedLoop::new(&file, None).expect("closed loop");
    let mut ode = Adams::new(y0.len(), OdeOptions::paper()).expect("options");
    ode.init(&mut sys, 0.0, &y0).expect("initial state");
    (sys, y0, ode)
}

#[test]
fn every_size_loads_has_the_predicted_counts_and_starts_at_rest() {
    for n in SIZES {
        let p = ChainBodyParams::with_segments(n);
        let c = p.counts();
        let (mut sys, y0, ode) = closed_loop(&p);
        let skel = &sys.plant.skeleton;
        assert_eq!(skel.bodies().len(), c.bodies, "chain {n}");
        assert_eq!(skel.nv(), c.dofs);
        assert_eq!(skel.actuated_dofs().len(), c.actuated);
        assert_eq!(sys.plant.muscles.len(), c.mtus);
        assert_eq!(sys.plant.contacts.len(), c.contacts);
        assert_eq!(c.mtus, 2 * c.actuated + 2 * p.chains() * (n - 1));
        let mut d = vec![0.0; y0.len()];
        sys.derivative(0.0, &y0, &mut d, ode.history())
            .expect("evaluates");
        // At rest at t = 0: the contacts carry the weight, the symmetric co-contraction holds
        // every joint (|q̈| at rounding level: 1e-9 of g), every CE at static equilibrium.
        let weight = sys.plant.skeleton.total_mass() * 9.81;
        let normal: f64 = sys.contact_outputs().iter().map(|o| o.normal).sum();
        assert!(
            (normal - weight).abs() < 1e-9 * weight,
            "{normal} vs {weight}"
        );
        let l = sys.layout();
        let qdd = d[l.qd.clone()].iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        assert!(qdd < 1e-8, "chain {n}: max |q̈| = {qdd}");
        let ldot = d[l.l_ce.clone()]
            .iter()
            .fold(0.0_f64, |m, x| m.max(x.abs()));
        assert!(ldot < 1e-9, "chain {n}: max |l̇_CE| = {ldot}");
    }
}

#[test]
fn the_work_of_one_right_hand_side_grows_linearly_except_the_chain_null_space() {
    for n in SIZES {
        for bi in [true, false] {
            let p = ChainBodyParams {
                bi_articular: bi,
                ..ChainBodyParams::with_segments(n)
            };
            let c = p.counts();
            let d = p.dofs_per_joint();
            let (sys, _, _) = closed_loop(&p);
            // R's structural entries (paths, J^λθ, J^uθ, K_θ, λ^θ, u^θ all sweep them): a
            // mono-articular MTU spans its joint's d DoFs, a bi-articular one both joints'.
            let nnz = sys.controller.pattern().nnz();
            assert_eq!(nnz, d * c.mono_articular + 2 * d * c.bi_articular);
            // Path points (placed, and the segments between them summed): 4 per mono-, 6 per
            // bi-articular template.
            let points = sys.plant.routing.points().len();
            assert_eq!(points, 4 * c.mono_articular + 6 * c.bi_articular);
            // Contact forces sweep the support of each foot: base + one chain, O(n).
            let skel = &sys.plant.skeleton;
            for contact in &sys.plant.contacts {
                let depth = skel.support(skel.body(contact.body).joint).len();
                assert_eq!(depth, 6 + n * d);
            }
            // ABA, kinematics: one pass per joint over a tree (every joint has one parent).
            assert!(
                skel.joints()
                    .iter()
                    .enumerate()
                    .all(|(i, j)| j.parent.is_none_or(|q| q < i))
            );
            // The co-contraction null space: cubic in its largest component. Mono-articular
            // MTUs keep the components at the joints (d DoFs, independent of n); bi-articular
            // ones join a whole chain (n·d DoFs).
            let largest = sys
                .controller
                .co_contraction()
                .components()
                .map(|(dofs, _)| dofs.len())
                .max()
                .unwrap_or(0);
            assert_eq!(largest, if bi && n > 1 { n * d } else { d });
            // The torque block J^θτ: none with the trajectory concept, at every size.
            assert!(sys.controller.torque_dofs().is_empty());
        }
    }
}

#[test]
fn generated_right_hand_side_allocates_nothing_also_on_the_dense_null_space() {
    for zeta_theta in [0.0, 0.1] {
        // Chain 8: the chain components have 16 DoFs, above the dense-path threshold.
        let p = ChainBodyParams {
            zeta_theta,
            ..ChainBodyParams::with_segments(8)
        };
        let (mut sys, y0, ode) = closed_loop(&p);
        let mut d = vec![0.0; y0.len()];
        sys.derivative(0.0, &y0, &mut d, ode.history())
            .expect("warm-up");
        let ((), count) = alloc_counter::count_allocations(|| {
            for _ in 0..5 {
                sys.derivative(0.0, &y0, &mut d, ode.history())
                    .expect("rhs");
                sys.plant_derivative(0.0, &y0, &mut d, ode.history())
                    .expect("plant rhs");
            }
        });
        assert_eq!(count, 0, "ζ^θ = {zeta_theta}");
    }
}

fn synmove(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_synmove"))
        .args(args)
        .output()
        .expect("the binary runs")
}

#[test]
fn generate_and_bench_scaling_commands_write_loadable_files_and_fail_cleanly() {
    let dir = std::env::temp_dir().join(format!("synmove-scaling-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let model = dir.join("chain3.toml");
    let o = synmove(&[
        "model",
        "generate",
        "--chain",
        "3",
        "--out",
        model.to_str().expect("utf-8 path"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let file = ModelFile::from_path(&model).expect("loads");
    assert_eq!(
        file.mtu.len(),
        ChainBodyParams::with_segments(3).counts().mtus
    );

    let svg = dir.join("scaling.svg");
    let o = synmove(&[
        "bench-scaling",
        "--chains",
        "1,2",
        "--batches",
        "1",
        "--batch-ms",
        "0.5",
        "--out",
        svg.to_str().expect("utf-8 path"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        std::fs::read_to_string(&svg)
            .expect("svg")
            .starts_with("<svg")
    );
    let csv = std::fs::read_to_string(dir.join("scaling.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 3);

    for args in [
        &["model", "generate", "--chain", "0", "--out", "x.toml"][..],
        &["bench-scaling", "--chains", "0"][..],
        &["bench-scaling", "--batch-ms", "-1"][..],
    ] {
        let o = synmove(args);
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && e.contains("error") && !e.contains("panicked"),
            "{e}"
        );
    }
}
