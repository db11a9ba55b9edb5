//! Forward kinematics and Jacobians: the DHM's neutral geometry against docs/model.md §1, the sign
//! conventions, and every Jacobian against central finite differences.
//!
//! Finite-difference tolerance: a central difference with step h has truncation error
//! h²/6·|f'''| and rounding error about ε|f|/h. Positions here are ~1 m and their third
//! derivatives in q ~1 m (lever arms up to 1.7 m), so with h = 1e-6 the truncation is ~1e-13
//! and the rounding ~1e-16 × 2 m / 1e-6 ≈ 2e-10. The tolerance 1e-8 (m/rad, or rad/rad,
//! absolute, with columns of size ~1) is 50 times the rounding bound and far below any wrong
//! column (an error of one lever arm is ~0.1).

mod common;

use approx::assert_relative_eq;
use common::{dhm, random_state, random_tree, rng};
use nalgebra::{Matrix3, Matrix3xX, Vector3};
use synmove::plant::dynamics::rnea;
use synmove::plant::kinematics::{
    JacobianFrame, add_point_force_at, body_jacobian_at, body_jacobian_buffer, body_pose_at,
    body_velocity_at, center_of_mass, center_of_mass_velocity, com_jacobian, forward_kinematics,
    forward_kinematics_velocity, place_base, point_jacobian_at, point_jacobian_buffer,
    point_position_at, point_velocity_at,
};
use synmove::plant::spatial::{Force, Pose, rotation_about, rotation_log};
use synmove::plant::{Data, Skeleton};

const H: f64 = 1e-6;
const TOL: f64 = 1e-8;

fn joint_centre(skel: &Skeleton, data: &Data, dof: &str) -> Vector3<f64> {
    data.o_m_i[skel.dof(dof).expect("known DoF")].pos
}

#[test]
fn neutral_geometry_matches_model_md() {
    let skel = dhm();
    let mut data = Data::new(&skel);
    forward_kinematics(&skel, &mut data, &vec![0.0; skel.nv()]).expect("dims");
    let expect = [
        ("An_FE_l", [0.0, 0.085, 0.0681]),
        ("Kn_FE_l", [0.0, 0.085, 0.5107]),
        ("Hp_FE_l", [0.0, 0.085, 0.9351]),
        ("Hp_AA_r", [0.0, -0.085, 0.9351]),
        ("base_rx", [0.0, 0.0, 0.9920]),
        ("Lu_FE", [0.0, 0.0, 1.0816]),
        ("Ce_FE", [0.0, 0.0, 1.5416]),
        ("Sh_FE_l", [0.0, 0.18, 1.4716]),
        ("Eb_FE_l", [0.0, 0.18, 1.1884]),
        ("Wr_FE_r", [0.0, -0.18, 0.9181]),
    ];
    for (dof, p) in expect {
        assert_relative_eq!(
            joint_centre(&skel, &data, dof),
            Vector3::from(p),
            epsilon = 1e-12
        );
    }
    let foot = skel.body_by_name("foot_l").expect("foot");
    assert_relative_eq!(
        body_pose_at(&skel, &data, foot).pos,
        Vector3::new(0.065, 0.085, 0.0361),
        epsilon = 1e-12
    );
    // The foot's contact points lie on the ground at neutral.
    let heel = point_position_at(&skel, &data, foot, &Vector3::new(-0.1085, 0.0391, -0.0361));
    assert!(heel.z.abs() < 1e-12, "{heel:?}");
}

/// q with the given angles [deg], standing on the left foot (its neutral pose kept).
fn standing(skel: &Skeleton, data: &mut Data, angles: &[(&str, f64)]) -> Vec<f64> {
    let mut q = vec![0.0; skel.nv()];
    for (name, deg) in angles {
        q[skel.dof(name).expect("known DoF")] = deg.to_radians();
    }
    let foot = skel.body_by_name("foot_l").expect("foot");
    forward_kinematics(skel, data, &vec![0.0; skel.nv()]).expect("dims");
    let target = body_pose_at(skel, data, foot);
    place_base(skel, data, &mut q, foot, &target).expect("free base");
    assert_relative_eq!(
        body_pose_at(skel, data, foot).rot,
        target.rot,
        epsilon = 1e-12
    );
    assert_relative_eq!(
        body_pose_at(skel, data, foot).pos,
        target.pos,
        epsilon = 1e-12
    );
    q
}

#[test]
fn sign_conventions_match_the_paper() {
    let skel = dhm();
    let mut data = Data::new(&skel);
    // An −5° is dorsiflexion: standing on the foot, the shank leans forward (knee ahead).
    standing(&skel, &mut data, &[("An_FE_l", -5.0)]);
    let knee = joint_centre(&skel, &data, "Kn_FE_l");
    assert_relative_eq!(knee.x, 0.4426 * 5f64.to_radians().sin(), epsilon = 1e-9);
    // Kn +5° is flexion: with the foot down and the ankle at 0, the thigh leans back.
    standing(&skel, &mut data, &[("Kn_FE_l", 5.0)]);
    assert!(joint_centre(&skel, &data, "Hp_FE_l").x < -0.03);
    // The paper's initial posture (An −5°, Kn +5°): pelvis upright, COM ahead of the ankles.
    let q = standing(
        &skel,
        &mut data,
        &[
            ("An_FE_l", -5.0),
            ("Kn_FE_l", 5.0),
            ("An_FE_r", -5.0),
            ("Kn_FE_r", 5.0),
        ],
    );
    let pelvis = skel.body_by_name("pelvis").expect("pelvis");
    assert_relative_eq!(
        body_pose_at(&skel, &data, pelvis).rot,
        Matrix3::identity(),
        epsilon = 1e-12
    );
    let com = center_of_mass(&skel, &mut data, &q).expect("dims");
    let ankle_x = joint_centre(&skel, &data, "An_FE_l").x;
    assert!(
        com.x - ankle_x > 0.03,
        "COM {:.4} m ahead of the ankles",
        com.x - ankle_x
    );
    // θ_Hp + θ_Kn + θ_An = 0 keeps the pelvis upright (Eq. 47).
    standing(
        &skel,
        &mut data,
        &[("An_FE_l", -12.0), ("Kn_FE_l", 30.0), ("Hp_FE_l", -18.0)],
    );
    assert_relative_eq!(
        body_pose_at(&skel, &data, pelvis).rot,
        Matrix3::identity(),
        epsilon = 1e-12
    );
    // Positive hip FE is extension: with the pelvis fixed the knee swings backward.
    let mut q = vec![0.0; skel.nv()];
    q[skel.dof("Hp_FE_l").expect("dof")] = 0.3;
    forward_kinematics(&skel, &mut data, &q).expect("dims");
    assert!(joint_centre(&skel, &data, "Kn_FE_l").x < -0.1);
    // Positive AA (about +x) moves the left knee outward (+y) and the right knee inward.
    let mut q = vec![0.0; skel.nv()];
    q[skel.dof("Hp_AA_l").expect("dof")] = 0.2;
    q[skel.dof("Hp_AA_r").expect("dof")] = 0.2;
    forward_kinematics(&skel, &mut data, &q).expect("dims");
    assert!(joint_centre(&skel, &data, "Kn_FE_l").y > 0.085 + 0.05);
    assert!(joint_centre(&skel, &data, "Kn_FE_r").y > -0.085 + 0.05);
    // Positive lumbar FE is flexion: the trunk bends forward.
    let mut q = vec![0.0; skel.nv()];
    q[skel.dof("Lu_FE").expect("dof")] = 0.3;
    forward_kinematics(&skel, &mut data, &q).expect("dims");
    assert!(joint_centre(&skel, &data, "Ce_FE").x > 0.1);
}

#[test]
fn base_angles_are_intrinsic_zyx_cardan() {
    let skel = dhm();
    let mut data = Data::new(&skel);
    let mut q = vec![0.0; skel.nv()];
    q[..6].copy_from_slice(&[0.1, -0.2, 0.3, 0.4, -0.5, 0.6]);
    forward_kinematics(&skel, &mut data, &q).expect("dims");
    let pelvis = body_pose_at(&skel, &data, skel.body_by_name("pelvis").expect("pelvis"));
    let r = rotation_about(&Vector3::z_axis(), 0.4)
        * rotation_about(&Vector3::y_axis(), -0.5)
        * rotation_about(&Vector3::x_axis(), 0.6);
    assert_relative_eq!(pelvis.rot, r, epsilon = 1e-14);
    assert_relative_eq!(
        pelvis.pos,
        Vector3::new(0.1, -0.2, 0.992 + 0.3),
        epsilon = 1e-14
    );
}

fn perturbed(q: &[f64], k: usize, h: f64) -> Vec<f64> {
    let mut x = q.to_vec();
    x[k] += h;
    x
}

fn check_point_jacobian(skel: &Skeleton, seed: u64) {
    let mut data = Data::new(skel);
    let mut r = rng(seed);
    let mut j = point_jacobian_buffer(skel);
    for _ in 0..10 {
        let (q, qd, _) = random_state(skel, &mut r, 1.0, 0.0);
        for body in 0..skel.bodies().len() {
            let p = Vector3::new(0.05, -0.03, 0.1);
            forward_kinematics_velocity(skel, &mut data, &q, &qd).expect("dims");
            point_jacobian_at(skel, &data, body, &p, &mut j).expect("dims");
            let v = point_velocity_at(skel, &data, body, &p);
            assert_relative_eq!(
                v,
                &j * nalgebra::DVector::from_column_slice(&qd),
                epsilon = 1e-12
            );
            for k in 0..skel.nv() {
                let mut pos = |h: f64| {
                    forward_kinematics(skel, &mut data, &perturbed(&q, k, h)).expect("dims");
                    point_position_at(skel, &data, body, &p)
                };
                let fd = (pos(H) - pos(-H)) / (2.0 * H);
                assert!(
                    (fd - j.column(k)).amax() < TOL,
                    "body {body}, DoF {k}: {fd:?} vs {:?}",
                    j.column(k)
                );
            }
        }
    }
}

#[test]
fn point_jacobian_matches_finite_differences_on_the_dhm() {
    check_point_jacobian(&dhm(), 10);
}

#[test]
fn point_jacobian_matches_finite_differences_on_random_trees() {
    for seed in 0..5 {
        check_point_jacobian(&random_tree(seed, 9, 9.81), seed);
    }
}

fn check_body_jacobian(skel: &Skeleton, seed: u64) {
    let mut data = Data::new(skel);
    let mut r = rng(seed);
    let mut j = body_jacobian_buffer(skel);
    for _ in 0..5 {
        let (q, qd, _) = random_state(skel, &mut r, 1.0, 0.0);
        for body in 0..skel.bodies().len() {
            forward_kinematics(skel, &mut data, &q).expect("dims");
            let pose = body_pose_at(skel, &data, body);
            for frame in [
                JacobianFrame::World,
                JacobianFrame::LocalWorldAligned,
                JacobianFrame::Local,
            ] {
                forward_kinematics_velocity(skel, &mut data, &q, &qd).expect("dims");
                body_jacobian_at(skel, &data, body, frame, &mut j).expect("dims");
                let v = body_velocity_at(skel, &data, body, frame).to_vector();
                assert_relative_eq!(
                    v,
                    &j * nalgebra::DVector::from_column_slice(&qd),
                    epsilon = 1e-12
                );
                for k in 0..skel.nv() {
                    let mut at = |h: f64| -> Pose {
                        forward_kinematics(skel, &mut data, &perturbed(&q, k, h)).expect("dims");
                        body_pose_at(skel, &data, body)
                    };
                    let (plus, minus) = (at(H), at(-H));
                    // World-axes angular velocity and origin velocity by central differences.
                    let w = rotation_log(&(plus.rot * minus.rot.transpose())) / (2.0 * H);
                    let vo = (plus.pos - minus.pos) / (2.0 * H);
                    let (w, v) = match frame {
                        JacobianFrame::World => (w, vo - w.cross(&pose.pos)),
                        JacobianFrame::LocalWorldAligned => (w, vo),
                        JacobianFrame::Local => {
                            (pose.rot.transpose() * w, pose.rot.transpose() * vo)
                        }
                    };
                    let col = j.column(k);
                    let err = (col.fixed_rows::<3>(0) - w)
                        .amax()
                        .max((col.fixed_rows::<3>(3) - v).amax());
                    assert!(err < TOL, "body {body}, {frame:?}, DoF {k}: error {err:e}");
                }
            }
        }
    }
}

#[test]
fn body_jacobians_match_finite_differences_on_the_dhm() {
    check_body_jacobian(&dhm(), 11);
}

#[test]
fn body_jacobians_match_finite_differences_on_random_trees() {
    for seed in 0..5 {
        check_body_jacobian(&random_tree(50 + seed, 9, 9.81), seed);
    }
}

#[test]
fn com_jacobian_and_velocity_match_finite_differences() {
    for skel in [dhm(), random_tree(7, 12, 9.81)] {
        let mut data = Data::new(&skel);
        let mut r = rng(12);
        let mut j = Matrix3xX::zeros(skel.nv());
        for _ in 0..10 {
            let (q, qd, _) = random_state(&skel, &mut r, 1.0, 0.0);
            com_jacobian(&skel, &mut data, &q, &mut j).expect("dims");
            let (_, vcom) = center_of_mass_velocity(&skel, &mut data, &q, &qd).expect("dims");
            assert_relative_eq!(
                vcom,
                &j * nalgebra::DVector::from_column_slice(&qd),
                epsilon = 1e-12
            );
            for k in 0..skel.nv() {
                let mut c =
                    |h: f64| center_of_mass(&skel, &mut data, &perturbed(&q, k, h)).expect("dims");
                let fd = (c(H) - c(-H)) / (2.0 * H);
                assert!((fd - j.column(k)).amax() < TOL, "DoF {k}");
            }
        }
    }
}

/// The generalised force of a point force, Jᵀ f, three ways: from the point Jacobian, from the
/// tree walk of `add_point_force_at`, and as the change of RNEA's τ under the external force
/// (τ = … − Jᵀ f_ext).
#[test]
fn point_force_generalised_force_is_jacobian_transpose() {
    let skel = dhm();
    let mut data = Data::new(&skel);
    let mut r = rng(13);
    let mut j = point_jacobian_buffer(&skel);
    let n = skel.nv();
    for _ in 0..20 {
        let (q, qd, qdd) = random_state(&skel, &mut r, 1.0, 1.0);
        let body = skel.body_by_name("foot_r").expect("foot");
        let p = Vector3::new(0.0678, -0.0391, -0.0361);
        let f = Vector3::new(30.0, -10.0, 700.0);
        forward_kinematics(&skel, &mut data, &q).expect("dims");
        point_jacobian_at(&skel, &data, body, &p, &mut j).expect("dims");
        let jt_f = j.transpose() * f;
        let mut tau = vec![0.0; n];
        add_point_force_at(&skel, &data, body, &p, &f, &mut tau).expect("dims");
        let x = point_position_at(&skel, &data, body, &p);
        let mut fext = vec![Force::ZERO; n];
        fext[skel.body(body).joint] = Force::at_point(&x, &f);
        let with = rnea(&skel, &mut data, &q, &qd, &qdd, Some(&fext))
            .expect("dims")
            .clone();
        let without = rnea(&skel, &mut data, &q, &qd, &qdd, None)
            .expect("dims")
            .clone();
        let scale = jt_f.amax();
        for i in 0..n {
            assert!((tau[i] - jt_f[i]).abs() < 1e-12 * scale, "DoF {i}");
            assert!(
                (without[i] - with[i] - jt_f[i]).abs() < 1e-10 * scale,
                "DoF {i}"
            );
        }
    }
}
