//! The muscle paths of the human model: moment arms against finite differences of the path
//! lengths, their derivatives against differences of the moment arms, rates, virtual work, the
//! design bounds of docs/model.md §2, a bi-articular path added through the model file, the fitted
//! tendon slack lengths, and the path section's validation.

#[path = "alloc_counter.rs"]
mod alloc_counter;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use synmove::model::{ModelFile, ModelSource};
use synmove::plant::assembly::{Plant, PlantData};
use synmove::plant::kinematics::{forward_kinematics_velocity, point_velocity_at};
use synmove::plant::muscle::MtuParams;
use synmove::plant::skeleton::DofRole;

#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

fn dhm() -> Plant {
    Plant::from_model(&ModelFile::default_dhm().expect("default model")).expect("assembles")
}

/// The MTUs identified from strength data (docs/model.md, "Leg muscles"): their paths are built
/// to the data's ranges, not to the template's ±30° rule, and are checked in
/// `verification/strength.rs` (sign over the fitted range, the knee extensors' patella curve).
fn identified(name: &str) -> bool {
    ModelFile::default_dhm()
        .expect("default model")
        .mtu
        .iter()
        .any(|m| m.name == name && m.identified.is_some())
}

/// A random posture: every joint angle within ±40° (inside or near the anatomical ranges),
/// the base displaced arbitrarily (it must not matter).
fn random_q(plant: &Plant, rng: &mut ChaCha8Rng) -> Vec<f64> {
    plant
        .skeleton
        .joints()
        .iter()
        .map(|j| match j.role {
            DofRole::Base => rng.random_range(-0.5..0.5),
            _ => rng.random_range(-0.7..0.7),
        })
        .collect()
}

fn lengths(plant: &Plant, data: &mut PlantData, q: &[f64]) -> Vec<f64> {
    plant.update_paths(data, q, false).expect("dims");
    data.routing.l_mtu.clone()
}

/// R = ∂l_MTU/∂q against central differences at 20 random postures, every MTU and every DoF
/// (base DoFs included: their column must be zero). h = 1e-6 rad: truncation h²·|l'''|/6 ≈
/// 1e-13 m, rounding ε·l/h ≈ 1e-10 m/rad; the tolerance 1e-8 m/rad keeps two orders of margin
/// and is four below the smallest arm (≥ 2e-2 m).
#[test]
fn moment_arms_match_finite_differences() {
    let plant = dhm();
    let mut data = plant.data();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let nv = plant.skeleton.nv();
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    for _ in 0..20 {
        let q = random_q(&plant, &mut rng);
        plant.update_paths(&mut data, &q, false).expect("dims");
        let r = plant.routing.dense_moment_arms(&data.routing);
        for j in 0..nv {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[j] += h;
            qm[j] -= h;
            let (lp, lm) = (
                lengths(&plant, &mut data, &qp),
                lengths(&plant, &mut data, &qm),
            );
            for m in 0..plant.routing.n_mtu() {
                let fd = (lp[m] - lm[m]) / (2.0 * h);
                let err = (fd - r[(j, m)]).abs();
                worst = worst.max(err);
                assert!(err < 1e-8, "R[{j},{m}] = {} vs fd {fd}", r[(j, m)]);
            }
        }
    }
    println!("worst |R − fd| = {worst:.2e} m/rad");
}

/// ∂R/∂θ (closed form) against central differences of R, for every MTU's spanned DoFs.
/// Tolerance 1e-7 m/rad²: the difference of R has rounding ε·|R|/h ≈ 1e-11 and truncation
/// h²·|R'''| ≈ 1e-13; the margin also covers the factor-of-ten larger second derivatives.
#[test]
fn moment_arm_derivatives_match_finite_differences() {
    let plant = dhm();
    let mut data = plant.data();
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let h = 1e-6;
    for _ in 0..10 {
        let q = random_q(&plant, &mut rng);
        plant.update_paths(&mut data, &q, true).expect("dims");
        let dr = data.routing.dr_vals.clone();
        for m in 0..plant.routing.n_mtu() {
            let dofs = plant.routing.spanned_dofs(m).to_vec();
            let n = dofs.len();
            let block: Vec<f64> = {
                // The block of MTU m within the flat storage.
                let mut off = 0;
                for k in 0..m {
                    let s = plant.routing.spanned_dofs(k).len();
                    off += s * s;
                }
                dr[off..off + n * n].to_vec()
            };
            for (jl, &j) in dofs.iter().enumerate() {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[j] += h;
                qm[j] -= h;
                plant.update_paths(&mut data, &qp, false).expect("dims");
                let rp = data.routing.r_vals[plant.routing.r_range(m)].to_vec();
                plant.update_paths(&mut data, &qm, false).expect("dims");
                let rm = data.routing.r_vals[plant.routing.r_range(m)].to_vec();
                for kl in 0..n {
                    let fd = (rp[kl] - rm[kl]) / (2.0 * h);
                    let an = block[kl * n + jl];
                    assert!(
                        (fd - an).abs() < 1e-7,
                        "∂R/∂θ[{m}][{kl},{jl}]: {an} vs {fd}"
                    );
                }
            }
        }
    }
}

/// l̇_MTU from the path points' velocities (forward kinematics with q̇) equals R·q̇, and the
/// virtual work of the MTU forces balances: q̇ᵀ·τ_MTU = −Σ f·l̇_MTU (9).
#[test]
fn rates_equal_moment_arms_times_velocities_and_virtual_work_balances() {
    let plant = dhm();
    let mut data = plant.data();
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let nv = plant.skeleton.nv();
    for _ in 0..10 {
        let q = random_q(&plant, &mut rng);
        let qd: Vec<f64> = (0..nv).map(|_| rng.random_range(-2.0..2.0)).collect();
        plant.update_paths(&mut data, &q, false).expect("dims");
        forward_kinematics_velocity(&plant.skeleton, &mut data.skel, &q, &qd).expect("dims");
        let skel = &plant.skeleton;
        let skel_data = data.skel.clone();
        // Point velocities of the world point p moving with body b.
        plant.routing.rates(&mut data.routing, |b, p| {
            let pose = synmove::plant::kinematics::body_pose_at(skel, &skel_data, b);
            let local = pose.rot.transpose() * (p - pose.pos);
            point_velocity_at(skel, &skel_data, b, &local)
        });
        let from_points = data.routing.ld_mtu.clone();
        plant.routing.rates_from_moment_arms(&qd, &mut data.routing);
        for (m, (a, b)) in from_points.iter().zip(&data.routing.ld_mtu).enumerate() {
            assert!((a - b).abs() < 1e-12, "MTU {m}: {a} vs {b}");
        }
        let f: Vec<f64> = (0..plant.routing.n_mtu())
            .map(|_| rng.random_range(0.0..3000.0))
            .collect();
        let mut tau = vec![0.0; nv];
        plant
            .routing
            .add_generalised_forces(&data.routing, &f, &mut tau);
        let power: f64 = tau.iter().zip(&qd).map(|(t, v)| t * v).sum();
        let muscles: f64 = f.iter().zip(&data.routing.ld_mtu).map(|(f, l)| f * l).sum();
        assert!((power + muscles).abs() < 1e-9 * muscles.abs().max(1.0));
    }
}

/// docs/model.md §2's moment arms at neutral (Fx, Ex per DoF kind) [m].
const MODEL_MD_ARMS: [(&str, f64, f64); 11] = [
    ("An_FE", 0.068, 0.060),
    ("Kn_FE", 0.035, 0.045),
    ("Hp_FE", 0.050, 0.060),
    ("Hp_AA", 0.050, 0.050),
    ("Lu_FE", 0.050, 0.050),
    ("Lu_AA", 0.070, 0.070),
    ("Ce_FE", 0.030, 0.030),
    ("Ce_AA", 0.030, 0.030),
    ("Sh_FE", 0.035, 0.035),
    ("Sh_AA", 0.035, 0.035),
    ("Eb_FE", 0.035, 0.025),
];

/// Each MTU's moment arm about its DoF matches docs/model.md §2 within 5 % at neutral and stays
/// within ±25 % of that over ±30° of the DoF.
#[test]
fn dhm_moment_arms_meet_their_design_bounds() {
    let plant = dhm();
    let ranges = plant
        .moment_arm_ranges(30f64.to_radians(), 61)
        .expect("sweep");
    assert_eq!(ranges.len(), 36, "every MTU spans a DoF");
    for r in &ranges {
        let name = &plant.muscles.mtus[r.mtu].name;
        if identified(name) {
            continue;
        }
        let dof = &plant.skeleton.joint(r.dof).name;
        let kind = dof.trim_end_matches("_l").trim_end_matches("_r");
        let (_, fx, ex) = MODEL_MD_ARMS
            .iter()
            .find(|(k, _, _)| *k == kind)
            .unwrap_or_else(|| panic!("{name}: DoF {dof} not in docs/model.md's table"));
        let want = if name.contains("_Fx") { *fx } else { *ex };
        assert!(
            (r.neutral - want).abs() <= 0.05 * want,
            "{name}: {} m at neutral, docs/model.md {want} m",
            r.neutral
        );
        assert!(
            r.min >= 0.75 * want && r.max <= 1.25 * want,
            "{name}: {}..{} m over ±30°, docs/model.md {want} m",
            r.min,
            r.max
        );
    }
}

/// No DHM path turns over (its moment arm about its own DoF changing sign, a via-to-via chord
/// shrinking through zero length) within ±60° of that DoF: beyond the ±30° of docs/model.md's rule
/// and the squats' knee flexion of about 40°. The sweep keeps R's sign at neutral, so a
/// turn-over shows as a negative minimum; the earlier template (via points at J ± 0.2 r u)
/// turned over at 22.6° and fails this.
#[test]
fn no_dhm_path_turns_over_within_60_degrees() {
    let plant = dhm();
    let ranges = plant
        .moment_arm_ranges(60f64.to_radians(), 121)
        .expect("sweep");
    for r in &ranges {
        let name = &plant.muscles.mtus[r.mtu].name;
        if identified(name) {
            continue;
        }
        // R ≈ r cos θ, 0.5 r at 60° where the far via point is far; where it is close (2.2 r
        // for the hip flexor, on a 0.12 m stretch of thigh) R falls faster, to 0.15 r. A
        // turned-over path would reach about −r.
        assert!(
            r.min > 0.1 * r.neutral,
            "{name}: moment arm {}..{} m over ±60° (neutral {} m)",
            r.min,
            r.max,
            r.neutral
        );
    }
}

/// The torque signs of the anatomy: an MTU that pulls towards positive θ has R < 0
/// (τ = −R·f > 0). Positive FE is plantarflexion at the ankle, flexion at knee and lumbar
/// spine, extension at hip, neck, shoulder and elbow backward; positive AA is the +x rotation.
#[test]
fn dhm_moment_arm_signs_follow_the_anatomy() {
    let plant = dhm();
    let mut data = plant.data();
    plant
        .update_paths(&mut data, &vec![0.0; plant.skeleton.nv()], false)
        .expect("dims");
    let primary = plant.mtu_primary_dofs();
    for (m, mtu) in plant.muscles.mtus.iter().enumerate() {
        let dof = primary[m].expect("spans a DoF");
        let k = plant
            .routing
            .spanned_dofs(m)
            .iter()
            .position(|&d| d == dof)
            .expect("spanned");
        let r = data.routing.r_vals[plant.routing.r_range(m).start + k];
        let n = &mtu.name;
        let positive = if n.contains("_AA_") {
            n.contains("_Fx")
        } else {
            [
                "An_Ex", "Kn_Fx", "Hp_Ex", "Sh_Ex", "Eb_Ex", "Lu_Fx", "Ce_Fx",
            ]
            .iter()
            .any(|p| n.starts_with(p))
        };
        assert_eq!(
            r < 0.0,
            positive,
            "{n}: R = {r} m about {}",
            plant.skeleton.joint(dof).name
        );
    }
}

/// A bi-articular MTU (a gastrocnemius from the thigh over knee and ankle to the heel) added
/// through the model file spans both DoFs, and its moment arms and their derivatives pass the
/// same finite-difference checks: nothing in the code assumes mono-articular paths.
#[test]
fn a_bi_articular_path_from_the_model_file_works() {
    let text = format!(
        "{}\n[[mtu]]\nname = \"Gas_l\"\nf_max = 1500.0\nl_ce_opt = 0.05\nl_see0 = 0.38\npath = [\n  {{ body = \"thigh_l\", at = [-0.02, 0.085, 0.56] }},\n  {{ body = \"shank_l\", at = [-0.05, 0.085, 0.45] }},\n  {{ body = \"shank_l\", at = [-0.06, 0.085, 0.09] }},\n  {{ body = \"foot_l\", at = [-0.06, 0.085, 0.04] }},\n]\n",
        synmove::model::DEFAULT_DHM
    );
    let file = ModelFile::load(&ModelSource::new("gas.toml", text)).expect("valid");
    let plant = Plant::from_model(&file).expect("assembles");
    let m = plant.routing.n_mtu() - 1;
    let kn = plant.skeleton.dof("Kn_FE_l").expect("dof");
    let an = plant.skeleton.dof("An_FE_l").expect("dof");
    assert_eq!(plant.routing.spanned_dofs(m), &[kn, an]);
    let mut data = plant.data();
    let q = plant.q_initial.clone();
    plant.update_paths(&mut data, &q, true).expect("dims");
    let r0 = data.routing.r_vals[plant.routing.r_range(m)].to_vec();
    let h = 1e-6;
    for (jl, &j) in [kn, an].iter().enumerate() {
        let (mut qp, mut qm) = (q.clone(), q.clone());
        qp[j] += h;
        qm[j] -= h;
        let lp = lengths(&plant, &mut data, &qp)[m];
        let lm = lengths(&plant, &mut data, &qm)[m];
        assert!(((lp - lm) / (2.0 * h) - r0[jl]).abs() < 1e-8);
    }
    // Posterior at both joints: a knee flexor (positive Kn FE) and a plantarflexor (positive
    // An FE), so both arms are negative (τ = −R·f > 0).
    assert!(
        r0[0] < 0.0 && r0[1] < 0.0,
        "knee-flexor and plantarflexor: {r0:?}"
    );
}

/// The plant of `file`, its tendon slack lengths fitted by the rule at u = 0.1, and each MTU's
/// length at the initial posture.
fn fitted_at_initial_posture(file: &ModelFile) -> (Plant, Vec<f64>, Vec<f64>) {
    let plant = Plant::from_model(file).expect("assembles");
    // The rule for the MTUs it applies to; the identified ones keep their own l_SEE0.
    let fitted: Vec<f64> = plant
        .fit_tendon_slack_lengths_of(0.1, |k| file.mtu[k].follows_tendon_rule())
        .expect("fits")
        .into_iter()
        .zip(&file.mtu)
        .map(|(l, m)| l.unwrap_or(m.l_see0))
        .collect();
    let mut data = plant.data();
    plant
        .update_paths(&mut data, &plant.q_initial, false)
        .expect("dims");
    let l_mtu = data.routing.l_mtu.clone();
    (plant, fitted, l_mtu)
}

/// `fit_l_ce_rel` from the model file, model-wide and per MTU (the MTU's own wins): the plant's
/// fitted tendons put each CE at its fraction of l_CEopt in static equilibrium at the initial
/// posture (the rule's closed form against the equilibrium solver, on the DHM's paths); the
/// MTUs without a value of their own keep the model-wide one; a bad value is named by its key.
#[test]
fn fitted_tendons_put_each_ce_at_its_asked_length() {
    let mut file = ModelFile::default_dhm().expect("default model");
    file.muscle_model.fit_l_ce_rel = Some(1.03);
    let own = file
        .mtu
        .iter()
        .position(|m| m.name == "Hp_AA_Fx_l")
        .expect("Hp_AA_Fx_l");
    file.mtu[own].fit_l_ce_rel = Some(0.96);
    let (plant, fitted, l_mtus) = fitted_at_initial_posture(&file);
    for (k, (mtu, (l_see0, l_mtu))) in plant
        .muscles
        .mtus
        .iter()
        .zip(fitted.iter().zip(&l_mtus))
        .enumerate()
    {
        if file.mtu[k].identified.is_some() {
            // Identified from strength data: the rule leaves its l_SEE0 alone.
            continue;
        }
        let want = if k == own { 0.96 } else { 1.03 };
        assert_eq!(mtu.fit_l_ce_rel, want, "{}", mtu.name);
        let p = MtuParams::new(
            plant.muscles.set,
            mtu.params.f_max(),
            mtu.params.l_ce_opt(),
            *l_see0,
        )
        .expect("valid");
        let l_ce = p
            .static_equilibrium(&plant.muscles.activation, *l_mtu, 0.1)
            .expect("equilibrium");
        let rel = l_ce / mtu.params.l_ce_opt();
        assert!(
            (rel - want).abs() <= 1e-9,
            "{}: l_CE = {rel} l_CEopt",
            mtu.name
        );
    }
    let text = ModelFile::default_source().text.replacen(
        "fit_l_ce_rel = 1.0\n",
        "fit_l_ce_rel = -0.5\n",
        1,
    );
    assert!(
        text.contains("fit_l_ce_rel = -0.5"),
        "the default model sets the key"
    );
    let src = ModelSource {
        origin: "bad.toml".into(),
        text,
    };
    let err = ModelFile::load(&src)
        .expect_err("negative fraction")
        .to_string();
    assert!(
        err.contains("bad.toml") && err.contains("muscle_model.fit_l_ce_rel"),
        "{err}"
    );
}

/// The default model's tendon slack lengths are the fitted ones (6 decimals, as written by
/// `synmove model fit-tendons`), and with them every CE sits at l_CEopt within docs/model.md's ±1 %
/// in static equilibrium at the initial posture with u = 0.1.
#[test]
fn default_tendon_slack_lengths_are_fitted_to_the_paths() {
    let file = ModelFile::default_dhm().expect("default model");
    let (plant, fitted, l_mtus) = fitted_at_initial_posture(&file);
    for ((spec, mtu), (l_see0, l_mtu)) in file
        .mtu
        .iter()
        .zip(&plant.muscles.mtus)
        .zip(fitted.iter().zip(&l_mtus))
    {
        if spec.identified.is_some() {
            // Identified from strength data: not the rule's (verification/strength.rs).
            continue;
        }
        assert!(
            (spec.l_see0 - l_see0).abs() <= 5e-7,
            "{}: file {} vs fitted {l_see0}; run `synmove model fit-tendons --write`",
            spec.name,
            spec.l_see0
        );
        let l_ce = mtu
            .params
            .static_equilibrium(&plant.muscles.activation, *l_mtu, 0.1)
            .expect("equilibrium");
        let rel = l_ce / mtu.params.l_ce_opt();
        assert!(
            (rel - 1.0).abs() <= 0.01,
            "{}: l_CE = {rel} l_CEopt",
            spec.name
        );
    }
}

/// Evaluating the paths (forward kinematics, lengths, moment arms and their derivatives)
/// allocates nothing.
#[test]
fn path_evaluation_does_not_allocate() {
    let plant = dhm();
    let mut data = plant.data();
    let q = plant.q_initial.clone();
    plant.update_paths(&mut data, &q, true).expect("warm-up");
    let (sum, n) = alloc_counter::count_allocations(|| {
        let mut s = 0.0;
        for _ in 0..20 {
            plant.update_paths(&mut data, &q, true).expect("dims");
            plant.routing.rates_from_moment_arms(&q, &mut data.routing);
            s += data.routing.l_mtu[0] + data.routing.dr_vals[0];
        }
        s
    });
    assert!(sum.is_finite());
    assert_eq!(n, 0, "allocations in the path evaluation");
}

fn first_problem(text: &str) -> String {
    match ModelFile::load(&ModelSource::new("paths.toml", text)) {
        Ok(_) => panic!("the edited model was accepted"),
        Err(e) => e.to_string(),
    }
}

/// Each rejection class of the path section names the file, the line and the field.
#[test]
fn bad_paths_are_rejected_with_line_and_field() {
    let base = synmove::model::DEFAULT_DHM;
    // The first MTU's first two path points.
    let first = "{ body = \"shank_l\", at = [0.0680, 0.0850, 0.3181] }";
    let second = "{ body = \"shank_l\", at = [0.0680, 0.0850, 0.2931] }";
    assert!(base.contains(first) && base.contains(second));
    let line = base[..base.find(first).expect("present")]
        .matches('\n')
        .count()
        + 1;
    for (target, replacement, field, what) in [
        (
            first,
            "{ body = \"shin_l\", at = [0.0680, 0.0850, 0.3181] }",
            "mtu[0].path[0].body",
            "unknown body",
        ),
        (
            second,
            "{ body = \"upper_arm_l\", at = [0.0680, 0.0850, 0.2931] }",
            "mtu[0].path[1].body",
            "not on the tree path",
        ),
        (
            second,
            "{ body = \"shank_l\", at = [0.0680, 0.0850, 0.3181] }",
            "mtu[0].path[1].at",
            "zero-length segment",
        ),
    ] {
        let msg = first_problem(&base.replacen(target, replacement, 1));
        assert!(msg.contains(&format!("field `{field}`")), "{what}: {msg}");
        assert!(msg.contains(what), "{msg}");
        assert!(msg.starts_with("paths.toml:"), "{msg}");
        if field.ends_with("path[0].body") {
            assert!(msg.starts_with(&format!("paths.toml:{line}:")), "{msg}");
        }
    }
    // Negative stiffness and friction in the contact law and the passive section.
    for (from, to, field) in [
        (
            "kappa_n = 1.0e5",
            "kappa_n = -1.0e5",
            "contact_model.kappa_n",
        ),
        ("mu_c = 0.8 ", "mu_c = -0.8 ", "contact_model.mu_c"),
        (
            "limit_stiffness = 500.0",
            "limit_stiffness = -5.0",
            "passive.limit_stiffness",
        ),
        (
            "name = \"Wr_FE_l\"",
            "name = \"Wr_XX_l\"",
            "passive.dof[0].name",
        ),
    ] {
        let text = base.replacen(from, to, 1);
        assert_ne!(text, base, "{from}");
        let msg = first_problem(&text);
        assert!(msg.contains(&format!("field `{field}`")), "{to}: {msg}");
    }
}
