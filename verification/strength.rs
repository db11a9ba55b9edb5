//! The leg muscles identified from human strength data (Anderson et al. 2007): the angle and
//! torque conventions mapped onto the DHM's, one test per joint; the knee extensors'
//! via-ellipse moment arm; the fit reproducing the built-in model's values bit for bit; and
//! the identified curves against the targets.

use synmove::model::ModelFile;
use synmove::model::strength::fit::{apply_fits, fit_all, joint_curves};
use synmove::model::strength::{AndersonTable, StrengthJointSpec, StrengthSpec, path_samples};
use synmove::plant::assembly::Plant;
use synmove::plant::kinematics::forward_kinematics;

fn dhm() -> (ModelFile, Plant, StrengthSpec) {
    let file = ModelFile::default_dhm().expect("default model");
    let plant = Plant::from_model(&file).expect("assembles");
    let spec = file
        .strength
        .clone()
        .expect("the DHM has a [strength] section");
    (file, plant, spec)
}

fn joint<'a>(spec: &'a StrengthSpec, name: &str) -> &'a StrengthJointSpec {
    spec.joint
        .iter()
        .find(|j| j.joint == name)
        .expect("joint in [strength]")
}

/// The world position of a body's origin with one DoF at `model_deg`, all else neutral.
fn body_origin(plant: &Plant, dof: &str, model_deg: f64, body: &str) -> nalgebra::Vector3<f64> {
    let mut data = synmove::plant::Data::new(&plant.skeleton);
    let mut q = vec![0.0; plant.skeleton.nv()];
    q[plant.skeleton.dof(dof).expect("dof")] = model_deg.to_radians();
    forward_kinematics(&plant.skeleton, &mut data, &q).expect("fk");
    let b = plant.skeleton.body_by_name(body).expect("body");
    synmove::plant::kinematics::body_pose_at(&plant.skeleton, &data, b).pos
}

/// The extension-direction torque of an MTU at full stimulation minus at none, at the Anderson
/// angle `deg` (must be > 0 for the extensor, < 0 for the flexor).
fn active_extension_torque(plant: &Plant, j: &StrengthJointSpec, mtu: &str, deg: f64) -> f64 {
    let dof = format!("{}_l", j.dof);
    let paths = path_samples(plant, mtu, &dof, &[j.angle_sign * deg.to_radians()]).expect("paths");
    let p = plant.muscles.get(mtu).expect("mtu").params;
    let act = plant.muscles.activation;
    let t = |u| synmove::model::strength::mtu_torques(&p, &act, &paths, u)[0];
    j.extension_torque_sign * (t(1.0) - t(0.0))
}

/// Hip: Anderson's +30° (flexion) is DHM Hp_FE = −30°, which carries the knee forward; the
/// hip extensor pulls in Anderson's extension direction, the flexor against it.
#[test]
fn hip_convention_flexion_carries_the_knee_forward_and_the_extensor_extends() {
    let (_, plant, spec) = dhm();
    let j = joint(&spec, "hip");
    let knee = body_origin(&plant, "Hp_FE_l", j.angle_sign * 30.0, "shank_l");
    assert!(knee.x > 0.15, "knee x {} at 30° of hip flexion", knee.x);
    assert!(active_extension_torque(&plant, j, "Hp_Ex_l", 30.0) > 0.0);
    assert!(active_extension_torque(&plant, j, "Hp_Fx_l", 30.0) < 0.0);
}

/// Knee: Anderson's +30° (flexion) is DHM Kn_FE = +30°, which carries the ankle backward.
#[test]
fn knee_convention_flexion_carries_the_ankle_backward_and_the_extensor_extends() {
    let (_, plant, spec) = dhm();
    let j = joint(&spec, "knee");
    let ankle = body_origin(&plant, "Kn_FE_l", j.angle_sign * 30.0, "foot_l");
    assert!(
        ankle.x < -0.15,
        "ankle x {} at 30° of knee flexion",
        ankle.x
    );
    assert!(active_extension_torque(&plant, j, "Kn_Ex_l", 30.0) > 0.0);
    assert!(active_extension_torque(&plant, j, "Kn_Fx_l", 30.0) < 0.0);
    // The paper's initial posture, 5° of knee flexion, is Anderson's +5°.
    assert_eq!(j.angle_sign * 5.0, 5.0);
}

/// Ankle: Anderson's +10° (dorsiflexion) is DHM An_FE = −10° (the paper's −5° is 5° of
/// dorsiflexion), which lifts the toes; the plantarflexor is Anderson's "extension".
#[test]
fn ankle_convention_dorsiflexion_lifts_the_toes_and_the_plantarflexor_extends() {
    let (_, plant, spec) = dhm();
    let j = joint(&spec, "ankle");
    assert_eq!(j.angle_sign * 5.0, -5.0);
    let neutral = body_origin(&plant, "An_FE_l", 0.0, "foot_l");
    let dorsi = body_origin(&plant, "An_FE_l", j.angle_sign * 10.0, "foot_l");
    // The foot frame's origin (its COM) lies 6.5 cm ahead of the ankle: it rises.
    assert!(
        dorsi.z > neutral.z + 0.005,
        "foot COM z {} vs {}",
        dorsi.z,
        neutral.z
    );
    assert!(active_extension_torque(&plant, j, "An_Ex_l", 10.0) > 0.0);
    assert!(active_extension_torque(&plant, j, "An_Fx_l", 10.0) < 0.0);
}

/// The knee extensor over its via-ellipses: the moment arm rises from full extension to a
/// maximum between 20° and 30° of flexion and stays above 80 % of it to 90°, 4–5 cm (patellar
/// tendon data); every leg FE MTU keeps the sign of its moment arm over the fitted range.
#[test]
fn knee_extensor_moment_arm_rises_to_a_maximum_and_every_leg_path_keeps_its_sign() {
    let (_, plant, spec) = dhm();
    let _ = joint(&spec, "knee");
    let deg: Vec<f64> = (0..=90).map(f64::from).collect();
    let rad: Vec<f64> = deg.iter().map(|d| d.to_radians()).collect();
    let r = path_samples(&plant, "Kn_Ex_l", "Kn_FE_l", &rad)
        .expect("paths")
        .r;
    let (imax, rmax) = r
        .iter()
        .enumerate()
        .fold((0, 0.0_f64), |(i0, v0), (i, &v)| {
            if v.abs() > v0 { (i, v.abs()) } else { (i0, v0) }
        });
    assert!((20.0..=30.0).contains(&deg[imax]), "peak at {}°", deg[imax]);
    assert!(r[0].abs() < rmax, "R(0) {} not below the peak {rmax}", r[0]);
    assert!((0.04..=0.05).contains(&rmax), "peak {rmax} m");
    let min_after = r[imax..]
        .iter()
        .map(|v| v.abs())
        .fold(f64::INFINITY, f64::min);
    assert!(min_after >= 0.8 * rmax, "falls to {min_after} of {rmax}");
    for jj in &spec.joint {
        let lo = jj.active_range_deg[0].min(jj.passive_range_deg[0]);
        let hi = jj.active_range_deg[1].max(jj.passive_range_deg[1]);
        let grid: Vec<f64> = (0..=100)
            .map(|i| jj.angle_sign * (lo + (hi - lo) * f64::from(i) / 100.0).to_radians())
            .collect();
        for mtu in [&jj.extensor, &jj.flexor] {
            let name = format!("{mtu}_l");
            let r = path_samples(&plant, &name, &format!("{}_l", jj.dof), &grid)
                .expect("paths")
                .r;
            let s0 = r[0].signum();
            assert!(
                r.iter().all(|v| v.signum() == s0 && v.abs() > 0.01),
                "{name}: the moment arm changes sign or vanishes over {lo}..{hi}°"
            );
        }
    }
}

/// `synmove model fit-muscles` on the built-in model gives back the model file itself: the
/// values in `dhm.toml` are the fit's, bit for bit (the fit starts from the data, not from the
/// file, so this also shows it idempotent).
#[test]
fn the_built_in_leg_muscles_are_the_fit_bit_for_bit() {
    let (file, _, spec) = dhm();
    let table = AndersonTable::mean().expect("data");
    let fits = fit_all(&file, &table).expect("fit");
    let text = apply_fits(synmove::model::DEFAULT_DHM, &spec, &fits, &table.origin).expect("apply");
    assert!(
        text == synmove::model::DEFAULT_DHM,
        "dhm.toml differs from the fit's output: run `synmove model fit-muscles --write src/model/dhm.toml`"
    );
    for f in &fits {
        for side in &spec.sides {
            for (base, v) in [
                (&f.extensor, f.extensor_values),
                (&f.flexor, f.flexor_values),
            ] {
                let name = base.replacen(&format!("_{}", f.side), &format!("_{side}"), 1);
                let m = file.mtu.iter().find(|m| m.name == name).expect("mtu");
                assert_eq!(m.f_max.to_bits(), v.f_max.to_bits(), "{name} f_max");
                assert_eq!(
                    m.l_ce_opt.to_bits(),
                    v.l_ce_opt.to_bits(),
                    "{name} l_ce_opt"
                );
                assert_eq!(m.l_see0.to_bits(), v.l_see0.to_bits(), "{name} l_see0");
                assert!(m.identified.is_some(), "{name} carries its provenance");
            }
        }
    }
}

/// The identified curves against the targets (peak angle within 5°, RMS ≤ 10 % of the peak,
/// passive within max(2 N m, 20 %)): every leg direction on both sides meets them.
#[test]
fn every_leg_direction_is_inside_the_targets() {
    let (file, plant, spec) = dhm();
    let table = AndersonTable::mean().expect("data");
    let subject = spec.subject(&file).expect("subject");
    assert!((subject.mass_kg - 86.0).abs() < 0.01, "{}", subject.mass_kg);
    assert!(
        (subject.height_m - 1.786).abs() < 0.001,
        "{}",
        subject.height_m
    );
    for side in &spec.sides {
        for j in &spec.joint {
            let (_, ext, flex, perr) =
                joint_curves(&plant, &spec, subject, &table, j, side).expect("curves");
            for (dir, s) in [("extension", ext), ("flexion", flex)] {
                let ok = (s.peak_angle_deg_model - s.peak_angle_deg_data).abs() <= 5.0
                    && s.rms_rel <= 0.10
                    && perr <= 1.0;
                assert!(ok, "{} {dir} {side}: {s:?}, passive {perr}", j.joint);
            }
        }
    }
}

/// The refit `synmove identify` makes of every candidate's data (`fit_joint_from`, one start at
/// the fit to the means) against two independent facts: on the mean table it stays at the
/// three-start fit's minimum, and with the knee extension's peak torque c1 raised by one SD
/// the knee extensor's F_max rises in proportion (the active curve is scaled, the passive one
/// and the paths are not, so the minimum moves along F_max).
#[test]
fn a_refit_from_the_means_fit_stays_at_its_minimum_and_follows_a_strength_change() {
    use synmove::model::strength::fit::{fit_joint, fit_joint_from};
    use synmove::model::strength::lm::LmOptions;
    let opts = LmOptions {
        max_iter: 300,
        ..LmOptions::default()
    };
    let (file, plant, spec) = dhm();
    let subject = spec.subject(&file).expect("subject");
    let mean = AndersonTable::mean().expect("data");
    let knee = joint(&spec, "knee");
    let side = &spec.sides[0];
    let base = fit_joint(&plant, &spec, subject, &mean, knee, side).expect("fit");
    let refit = |table: &AndersonTable, what: &str| {
        let t0 = std::time::Instant::now();
        let f = fit_joint_from(&plant, &spec, subject, table, knee, &base, opts).expect("refit");
        eprintln!(
            "refit {what}: {} iterations, {:.2} s",
            f.iterations,
            t0.elapsed().as_secs_f64()
        );
        f
    };
    let again = refit(&mean, "on the means");
    assert!(again.objective <= base.objective * (1.0 + 1e-9));
    for (a, b) in [
        (again.extensor_values.f_max, base.extensor_values.f_max),
        (again.flexor_values.f_max, base.flexor_values.f_max),
        (
            again.extensor_values.l_ce_opt,
            base.extensor_values.l_ce_opt,
        ),
    ] {
        // The knee's minimum is a flat valley (fit_joint_from's docs): 1 % along it.
        assert!((a / b - 1.0).abs() < 1e-2, "refit moved {b} to {a}");
    }
    let sd = AndersonTable::sd().expect("sd");
    let row = |t: &AndersonTable| {
        t.row("knee", "extension", &spec.sex, &spec.age)
            .expect("row")
            .c1
    };
    let mut strong = mean.clone();
    let c1 = row(&mean);
    let c1_hi = c1 + row(&sd);
    for r in &mut strong.rows {
        if r.joint == "knee" && r.direction == "extension" && r.sex == spec.sex && r.age == spec.age
        {
            r.c1 = c1_hi;
        }
    }
    let up = refit(&strong, "at c1 + 1 SD");
    let ratio = up.extensor_values.f_max / base.extensor_values.f_max;
    assert!(
        (ratio / (c1_hi / c1) - 1.0).abs() < 0.05,
        "F_max ratio {ratio} against the c1 ratio {}",
        c1_hi / c1
    );
    assert!(up.extension.rms_rel < 0.10, "{:?}", up.extension);
}
