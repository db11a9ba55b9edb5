//! Tests of the spatial algebra against Plücker matrices and Rodrigues' formula.

use super::*;
use approx::assert_relative_eq;
use nalgebra::Unit;

fn pose() -> Pose {
    let axis = Unit::new_normalize(Vector3::new(0.3, -1.0, 0.5));
    Pose::new(rotation_about(&axis, 0.7), Vector3::new(0.1, -0.4, 0.9))
}

#[test]
fn motion_and_force_transforms_match_plucker_matrices() {
    let x = pose();
    let m = Motion::new(Vector3::new(1.0, 2.0, 3.0), Vector3::new(-1.0, 0.5, 0.2));
    let f = Force::new(Vector3::new(0.3, -2.0, 1.0), Vector3::new(4.0, 1.0, -3.0));
    let xm = x.to_motion_matrix();
    assert_relative_eq!(
        x.act_motion(&m).to_vector(),
        xm * m.to_vector(),
        epsilon = 1e-14
    );
    // The force transform is X* = X⁻ᵀ.
    let xf = xm.try_inverse().expect("invertible").transpose();
    assert_relative_eq!(
        x.act_force(&f).to_vector(),
        xf * f.to_vector(),
        epsilon = 1e-13
    );
    assert_relative_eq!(
        x.inv_act_motion(&x.act_motion(&m)).to_vector(),
        m.to_vector(),
        epsilon = 1e-14
    );
    assert_relative_eq!(
        x.inv_act_force(&x.act_force(&f)).to_vector(),
        f.to_vector(),
        epsilon = 1e-14
    );
    // Power is invariant.
    assert_relative_eq!(
        x.act_motion(&m).dot(&x.act_force(&f)),
        m.dot(&f),
        epsilon = 1e-13
    );
}

#[test]
fn inertia_matrix_and_transform_agree() {
    let i = Inertia::new(
        2.0,
        Vector3::new(0.1, 0.2, -0.3),
        Matrix3::new(0.5, 0.01, 0.0, 0.01, 0.4, 0.02, 0.0, 0.02, 0.3),
    );
    let m = Motion::new(Vector3::new(1.0, -2.0, 0.5), Vector3::new(0.3, 0.1, -1.0));
    assert_relative_eq!(
        i.mul_motion(&m).to_vector(),
        i.to_matrix() * m.to_vector(),
        epsilon = 1e-13
    );
    let x = pose();
    let it = i.transformed(&x);
    // I_A = X* I_B X⁻¹.
    let xm = x.to_motion_matrix();
    let xinv = xm.try_inverse().expect("invertible");
    assert_relative_eq!(
        it.to_matrix(),
        xinv.transpose() * i.to_matrix() * xinv,
        epsilon = 1e-12
    );
    let both = i.combined(&it);
    assert_relative_eq!(
        both.to_matrix(),
        i.to_matrix() + it.to_matrix(),
        epsilon = 1e-12
    );
}

#[test]
fn cross_products_are_dual() {
    let a = Motion::new(Vector3::new(1.0, 2.0, 3.0), Vector3::new(-1.0, 0.5, 0.2));
    let b = Motion::new(Vector3::new(0.2, -0.1, 0.7), Vector3::new(0.4, 0.8, -0.6));
    let f = Force::new(Vector3::new(0.3, -2.0, 1.0), Vector3::new(4.0, 1.0, -3.0));
    // (a × b)·f = −b·(a ×* f)
    assert_relative_eq!(
        a.cross_motion(&b).dot(&f),
        -b.dot(&a.cross_force(&f)),
        epsilon = 1e-13
    );
}

#[test]
fn rotation_log_inverts_rodrigues() {
    let axis = Unit::new_normalize(Vector3::new(0.3, -1.0, 0.5));
    let r = rotation_about(&axis, 1.1);
    assert_relative_eq!(rotation_log(&r), axis.into_inner() * 1.1, epsilon = 1e-12);
    assert_relative_eq!(r * r.transpose(), Matrix3::identity(), epsilon = 1e-14);
    // Tiny angles keep their relative accuracy; half turns find their axis.
    let tiny = rotation_about(&axis, 2e-6);
    assert_relative_eq!(
        rotation_log(&tiny),
        axis.into_inner() * 2e-6,
        max_relative = 1e-9
    );
    let wide = rotation_about(&axis, 2.5);
    assert_relative_eq!(
        rotation_log(&wide),
        axis.into_inner() * 2.5,
        epsilon = 1e-12
    );
    let half = rotation_about(&axis, std::f64::consts::PI);
    let log = rotation_log(&half);
    assert_relative_eq!(log.norm(), std::f64::consts::PI, epsilon = 1e-12);
    assert_relative_eq!(log.cross(&axis).norm(), 0.0, epsilon = 1e-7);
}
