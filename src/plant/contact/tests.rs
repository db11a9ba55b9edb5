//! Tests of the force law and the stick–slip state machine (Table 2 parameters).

use super::*;
use nalgebra::Rotation3;

/// Table 2 of the paper (test data; the model file is the source of these numbers).
fn table2() -> ContactParams {
    ContactParams {
        kappa_n: 1e5,
        rho_n01: 100.0,
        rho_n11: 1e5,
        sigma: 0.0,
        mu: 0.7,
        mu_phi: 0.0,
        v_c: 0.001,
        omega_c: 99.0,
        kappa_t: 5e4,
        rho_t: 50.0,
        mu_c: 0.8,
        kappa_phi: 200.0,
        rho_phi: 20.0,
        mu_c_phi: 99.0,
        stick_margin: 0.5,
        touchdown_depth: 1e-9,
    }
}

fn kin(p: [f64; 3], v: [f64; 3]) -> ContactKinematics {
    ContactKinematics {
        p: Vector3::from(p),
        v: Vector3::from(v),
        rotation: Matrix3::identity(),
        omega: Vector3::zeros(),
    }
}

#[test]
fn torsion_angle_is_phi_plus_psi() {
    for &(phi, theta, psi) in &[(0.3, 0.2, -0.1), (-1.0, 0.7, 0.4), (2.0, 0.0, 0.5)] {
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), phi)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), theta)
            * Rotation3::from_axis_angle(&Vector3::z_axis(), psi);
        let xi = torsion_angle(r.matrix());
        assert!(
            (wrap(xi - (phi + psi))).abs() < 1e-12,
            "{xi} vs {}",
            phi + psi
        );
    }
}

#[test]
fn normal_force_is_never_negative() {
    let p = table2();
    assert_eq!(normal_force(&p, 0.01, -1.0), 0.0);
    // Fast separation: the spring is compressed but the damping would pull.
    assert_eq!(normal_force(&p, -0.001, 5.0), 0.0);
    let n = normal_force(&p, -0.002, 0.0);
    assert!((n - 200.0).abs() < 1e-9);
}

#[test]
fn slow_touch_down_sticks_at_the_touch_down_point() {
    let p = table2();
    let mut s = ContactState::free();
    // Touch-down is located ε below the plane, where the approach speed already loads
    // the contact (N = κ⊥ ε + ρ⊥⁰¹ ḋ ≈ 10 N), so a fresh anchor holds.
    let k = kin([0.1, 0.2, -p.touchdown_depth], [0.0005, 0.0, -0.1]);
    assert!(s.transition(&p, &k, 0));
    assert_eq!(s.phase, ContactPhase::Stick);
    assert_eq!(s.anchor, Vector2::new(0.1, 0.2));
}

#[test]
fn fast_touch_down_slips_and_friction_opposes_motion() {
    let p = table2();
    let mut s = ContactState::free();
    let k = kin([0.1, 0.2, 0.0], [0.3, -0.4, -0.1]);
    assert!(s.transition(&p, &k, 0));
    assert_eq!(s.phase, ContactPhase::Slip);
    let k = kin([0.1, 0.2, -0.001], [0.3, -0.4, 0.0]);
    let out = s.output(&p, &k);
    let ft = out.force.xy();
    assert!((ft.norm() - p.mu * out.normal).abs() < 1e-9 * out.normal);
    assert!(ft.dot(&k.v.xy()) < 0.0);
}

#[test]
fn event_slots_change_sign_at_their_transitions() {
    let p = table2();
    let mut g = [0.0; EVENTS_PER_CONTACT];
    // Free: slot 0 is the height.
    ContactState::free().event_values(&p, &kin([0.0, 0.0, 1e-4], [0.0; 3]), &mut g);
    assert!(g[0] > 0.0);
    ContactState::free().event_values(&p, &kin([0.0, 0.0, -1e-4], [0.0; 3]), &mut g);
    assert!(g[0] < 0.0);
    // Stick: slot 1 crosses zero where the stick force equals μ_c N.
    let s = ContactState {
        phase: ContactPhase::Stick,
        anchor: Vector2::zeros(),
        xi_anchor: 0.0,
    };
    let n = p.kappa_n * 0.002;
    let x_lim = p.mu_c * n / p.kappa_t;
    s.event_values(&p, &kin([0.99 * x_lim, 0.0, -0.002], [0.0; 3]), &mut g);
    assert!(g[1] > 0.0);
    s.event_values(&p, &kin([1.01 * x_lim, 0.0, -0.002], [0.0; 3]), &mut g);
    assert!(g[1] < 0.0);
    // Slip: slot 1 crosses zero at v_c.
    let s = ContactState {
        phase: ContactPhase::Slip,
        ..s
    };
    s.event_values(
        &p,
        &kin([0.0, 0.0, -0.002], [1.01 * p.v_c, 0.0, 0.0]),
        &mut g,
    );
    assert!(g[1] > 0.0);
    s.event_values(
        &p,
        &kin([0.0, 0.0, -0.002], [0.99 * p.v_c, 0.0, 0.0]),
        &mut g,
    );
    assert!(g[1] < 0.0);
}

#[test]
fn torsion_and_lift_off_slots_change_sign_at_their_transitions() {
    let p = table2();
    let mut g = [0.0; EVENTS_PER_CONTACT];
    let s = ContactState::stick_at(&kin([0.0, 0.0, -0.002], [0.0; 3]));
    // Lift-off: slot 0 is −z.
    s.event_values(&p, &kin([0.0, 0.0, -1e-5], [0.0; 3]), &mut g);
    assert!(g[0] > 0.0);
    s.event_values(&p, &kin([0.0, 0.0, 1e-5], [0.0; 3]), &mut g);
    assert!(g[0] < 0.0);
    // Torsional stick limit: with a small μ_cφ the torsion spring reaches it at
    // Δξ = μ_cφ·N/κ_φ.
    let p2 = ContactParams {
        mu_c_phi: 0.01,
        ..p
    };
    let n = p.kappa_n * 0.002;
    let xi_lim = p2.mu_c_phi * n / p2.kappa_phi;
    let turned = |xi: f64| ContactKinematics {
        rotation: *nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), xi).matrix(),
        ..kin([0.0, 0.0, -0.002], [0.0; 3])
    };
    s.event_values(&p2, &turned(0.99 * xi_lim), &mut g);
    assert!(g[2] > 0.0);
    s.event_values(&p2, &turned(1.01 * xi_lim), &mut g);
    assert!(g[2] < 0.0);
    // Slip → stick on the angular velocity: the slip phase's one stick function (slot 1)
    // crosses zero at ω_c when the point does not slide; slot 2 is idle in slip.
    let slip = ContactState {
        phase: ContactPhase::Slip,
        ..s
    };
    let spinning = |w: f64| ContactKinematics {
        omega: Vector3::new(0.0, 0.0, w),
        ..kin([0.0, 0.0, -0.002], [0.0; 3])
    };
    slip.event_values(&p, &spinning(1.01 * p.omega_c), &mut g);
    assert!(g[1] > 0.0);
    assert!(g[2] > 0.0);
    slip.event_values(&p, &spinning(0.99 * p.omega_c), &mut g);
    assert!(g[1] < 0.0);
    assert!(g[2] > 0.0);
}

#[test]
fn slow_stick_to_slip_reseats_the_anchor() {
    let p = table2();
    let mut s = ContactState {
        phase: ContactPhase::Stick,
        anchor: Vector2::zeros(),
        xi_anchor: 0.0,
    };
    let k = kin([0.004, 0.0, -0.002], [0.0002, 0.0, 0.0]);
    assert!(s.transition(&p, &k, 1));
    assert_eq!(s.phase, ContactPhase::Stick);
    assert_eq!(s.anchor, Vector2::new(0.004, 0.0));
    assert!(s.output(&p, &k).force.xy().norm() < p.mu_c * p.kappa_n * 0.002);
}

#[test]
fn a_nearly_unloaded_contact_slips_instead_of_reseating() {
    // N = κ⊥ d with d = 1e-7 m: 0.01 N, static limit μ_c N = 0.008 N; a fresh anchor keeps
    // the damping force ρ∥ v = 0.005 N at v = 1e-4 m/s, more than (1 − η) μ_c N = 0.004 N.
    let p = table2();
    let k = kin([0.004, 0.0, -1e-7], [1e-4, 0.0, 0.0]);
    let stuck = ContactState {
        phase: ContactPhase::Stick,
        anchor: Vector2::zeros(),
        xi_anchor: 0.0,
    };
    let mut s = stuck;
    assert!(s.transition(&p, &k, 1));
    assert_eq!(s.phase, ContactPhase::Slip);
    // It sticks again only once a fresh anchor holds with the margin: here after the normal
    // force has grown (d = 1e-6 m: (1 − η) μ_c N = 0.04 N > 0.005 N).
    let mut g = [0.0; EVENTS_PER_CONTACT];
    s.event_values(&p, &k, &mut g);
    assert!(g[1] > 0.0);
    let loaded = kin([0.004, 0.0, -1e-6], [1e-4, 0.0, 0.0]);
    s.event_values(&p, &loaded, &mut g);
    assert!(g[1] < 0.0);
    assert!(s.transition(&p, &loaded, 1));
    assert_eq!(s.phase, ContactPhase::Stick);
    // With η = 0 (Fig. 10 as printed) the same unloaded contact re-seats.
    let p0 = ContactParams {
        stick_margin: 0.0,
        ..p
    };
    let mut s0 = stuck;
    assert!(s0.transition(&p0, &k, 1));
    assert_eq!(s0.phase, ContactPhase::Stick);
}

/// Transitions of a stick that re-seats whenever its slot-1 function crosses zero, over
/// `span` seconds of a point that slides at `v` while its normal force stays at `n`: the
/// state a heel reached as it hovered at the edge of lift-off (N ≈ 0.006 N, v ≈ 9e-5 m/s).
/// Crossings are found by bisection to 1e-15 s; at most `cap` are counted.
fn reseats_while_hovering(p: &ContactParams, n: f64, v: f64, span: f64, cap: usize) -> usize {
    let d = n / p.kappa_n;
    let at = |t: f64| kin([v * t, 0.0, -d], [v, 0.0, 0.0]);
    let g1 = |s: &ContactState, t: f64| {
        let mut g = [0.0; EVENTS_PER_CONTACT];
        s.event_values(p, &at(t), &mut g);
        g[1]
    };
    let mut s = ContactState::stick_at(&at(0.0));
    let (mut t, mut count) = (0.0, 0);
    while count < cap {
        // The stick spring loads linearly, so g1 falls monotonically: bisect for its zero.
        let (mut lo, mut hi) = (t, span);
        if g1(&s, hi) > 0.0 {
            break;
        }
        while hi - lo > 1e-15 {
            let mid = 0.5 * (lo + hi);
            if g1(&s, mid) > 0.0 {
                lo = mid
            } else {
                hi = mid
            }
        }
        t = hi;
        s.transition(p, &at(t), 1);
        count += 1;
        if s.phase != ContactPhase::Stick {
            break;
        }
    }
    count
}

#[test]
fn a_hovering_contact_does_not_reseat_without_end() {
    let p = table2();
    let v = 9e-5;
    // μ_c N exceeds the fresh anchor's damping force ρ∥ v by 1e-8 N.
    let n = (p.rho_t * v + 1e-8) / p.mu_c;
    // Fig. 10 as printed: a re-seat every (μ_c N − ρ∥ v)/(κ∥ v) ≈ 2 ns, 500 in a microsecond.
    let p0 = ContactParams {
        stick_margin: 0.0,
        ..p
    };
    assert!(reseats_while_hovering(&p0, n, v, 1e-6, 10_000) > 400);
    // With the margin the first stick → slip does not re-seat: one transition.
    assert_eq!(reseats_while_hovering(&p, n, v, 1e-6, 10_000), 1);
}

#[test]
fn touch_down_waits_for_the_depth_band_and_lift_off_does_not() {
    let p = table2();
    let eps = p.touchdown_depth;
    let mut g = [0.0; EVENTS_PER_CONTACT];
    let free = ContactState::free();
    free.event_values(&p, &kin([0.0, 0.0, -0.5 * eps], [0.0; 3]), &mut g);
    assert!(g[0] > 0.0);
    free.event_values(&p, &kin([0.0, 0.0, -2.0 * eps], [0.0; 3]), &mut g);
    assert!(g[0] < 0.0);
    let stick = ContactState::stick_at(&kin([0.0, 0.0, -0.5 * eps], [0.0; 3]));
    stick.event_values(&p, &kin([0.0, 0.0, -0.5 * eps], [0.0; 3]), &mut g);
    assert!(g[0] > 0.0);
    stick.event_values(&p, &kin([0.0, 0.0, 0.5 * eps], [0.0; 3]), &mut g);
    assert!(g[0] < 0.0);
}

#[test]
fn lift_off_resets_to_free() {
    let p = table2();
    let mut s = ContactState::stick_at(&kin([0.0, 0.0, -0.001], [0.0; 3]));
    assert!(s.transition(&p, &kin([0.0, 0.0, 0.0], [0.0, 0.0, 0.1]), 0));
    assert_eq!(s, ContactState::free());
}
