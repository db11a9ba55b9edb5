//! Verification of the Haeufle et al. (2014) MTU and the Hatze activation dynamics
//! (`synmove::plant::muscle`, `synmove::plant::activation`).
//!
//! # How derivatives are checked
//!
//! Every analytic derivative is compared with a central finite difference
//! D(h) = (f(x + h) − f(x − h))/(2h), h = 1e-6 × the natural length scale (l_CEopt, l_SEE0, 1
//! for γ). The tolerance is not tuned: it is the sum of
//!
//! - the truncation error of D(h), estimated by Richardson as |D(2h) − D(h)| (D(2h)'s error is
//!   4× D(h)'s for a smooth f, so this over-estimates D(h)'s error by 3×; near a kink of a C¹
//!   function — l_CEopt with ν_des = 1.5, l_PEE0, l_SEE0, l_SEEnll — it grows accordingly);
//! - the rounding error of D(h), bounded by 4 ε max|f| / h;
//! - a floor of 1e-9 × the derivative's natural scale (F_max/l_CEopt, …).
//!
//! The deterministic sweep `derivative_error_summary` prints the worst errors relative to the
//! natural scale (`cargo test --release --test muscle -- --nocapture`).

use proptest::prelude::*;
use synmove::plant::activation::{ActivationParams, j_u_lambda};
use synmove::plant::muscle::{
    Branch, MtuError, MtuParams, MuscleParameterSet, SdeHill, l_see0_for_length,
};

const F_MAX: f64 = 3000.0;
const L_OPT: f64 = 0.05;
const L_SEE0: f64 = 0.34;

fn sets() -> [MuscleParameterSet; 3] {
    [
        MuscleParameterSet::STANDARD,
        MuscleParameterSet::HAEUFLE2014,
        MuscleParameterSet {
            sde_hill: SdeHill::Current,
            ..MuscleParameterSet::STANDARD
        },
    ]
}

fn mtu(set: MuscleParameterSet) -> MtuParams {
    MtuParams::new(set, F_MAX, L_OPT, L_SEE0).expect("valid parameters")
}

/// Result of one finite-difference check.
#[derive(Debug, Clone, Copy)]
struct Check {
    analytic: f64,
    fd: f64,
    tol: f64,
    scale: f64,
}

impl Check {
    fn ok(&self) -> bool {
        (self.analytic - self.fd).abs() <= self.tol
    }
    fn rel_err(&self) -> f64 {
        (self.analytic - self.fd).abs() / self.scale
    }
}

fn fd_check(f: impl Fn(f64) -> f64, x: f64, h: f64, analytic: f64, scale: f64) -> Check {
    let (p1, m1, p2, m2) = (f(x + h), f(x - h), f(x + 2.0 * h), f(x - 2.0 * h));
    let d1 = (p1 - m1) / (2.0 * h);
    let d2 = (p2 - m2) / (4.0 * h);
    let fmax = p1.abs().max(m1.abs()).max(p2.abs()).max(m2.abs());
    let tol = (d2 - d1).abs() + 4.0 * f64::EPSILON * fmax / h + 1e-9 * scale;
    Check {
        analytic,
        fd: d1,
        tol,
        scale,
    }
}

fn assert_check(c: Check, what: &str) -> Result<(), TestCaseError> {
    prop_assert!(
        c.ok(),
        "{what}: analytic {} vs finite difference {} (tol {})",
        c.analytic,
        c.fd,
        c.tol
    );
    Ok(())
}

/// The SEE length at which F_SEE = `force` (inverse of (53) in closed form).
fn see_length_for_force(m: &MtuParams, force: f64) -> f64 {
    let s = m.set();
    let ratio = force / m.delta_f_see0();
    let eps = if ratio <= 0.0 {
        0.0
    } else if ratio < 1.0 {
        s.delta_u_see_nll * ratio.powf(1.0 / s.nu_see())
    } else {
        s.delta_u_see_nll + s.delta_u_see_l * (ratio - 1.0)
    };
    m.l_see0() * (1.0 + eps)
}

proptest! {
    #[test]
    fn isometric_force_derivative_matches_finite_difference(
        x in 0.5f64..1.6, set in 0usize..2,
    ) {
        let m = mtu(sets()[set]);
        let l = x * L_OPT;
        let (_, d) = m.isometric(l);
        let c = fd_check(|l| m.isometric(l).0, l, 1e-6 * L_OPT, d, 1.0 / L_OPT);
        assert_check(c, "dF_isom/dl_CE (50)")?;
    }

    #[test]
    fn pee_force_derivative_matches_finite_difference(x in 0.5f64..1.6, set in 0usize..2) {
        let m = mtu(sets()[set]);
        let l = x * L_OPT;
        let (_, d) = m.pee(l);
        let c = fd_check(|l| m.pee(l).0, l, 1e-6 * L_OPT, d, F_MAX / L_OPT);
        assert_check(c, "dF_PEE/dl_CE (52)")?;
    }

    #[test]
    fn see_force_derivative_matches_finite_difference(strain in -0.02f64..0.1, set in 0usize..2) {
        let m = mtu(sets()[set]);
        let l = L_SEE0 * (1.0 + strain);
        let (_, d) = m.see(l);
        let c = fd_check(|l| m.see(l).0, l, 1e-6 * L_SEE0, d, F_MAX / L_SEE0);
        assert_check(c, "dF_SEE/dl_SEE (54)")?;
    }

    #[test]
    fn activity_derivatives_match_finite_differences(
        x in 0.5f64..1.6, gamma in 0.001f64..1.0, varpi in 3.0f64..8.0, nu in 1.5f64..4.0,
    ) {
        let act = ActivationParams { varpi_opt: varpi, nu, ..ActivationParams::default() };
        let l = x * L_OPT;
        let r = act.activity(gamma, l, L_OPT);
        let c = fd_check(|l| act.activity(gamma, l, L_OPT).a, l, 1e-6 * L_OPT, r.da_dl_ce,
            1.0 / L_OPT);
        assert_check(c, "da/dl_CE (58, 59)")?;
        let h = 1e-6 * gamma;
        let c = fd_check(|g| act.activity(g, l, L_OPT).a, gamma, h, r.da_dgamma, 1.0);
        assert_check(c, "da/dgamma (60)")?;
    }

    #[test]
    fn quasi_static_mtu_stiffness_matches_finite_difference(
        x in 0.5f64..1.6, gamma in 0.0f64..1.0, set in 0usize..3,
    ) {
        let m = mtu(sets()[set]);
        let act = ActivationParams::default();
        let l = x * L_OPT;
        let l_mtu = l + 1.03 * L_SEE0;
        let f_qs = |l: f64| {
            let a = act.activity(gamma, l, L_OPT).a;
            F_MAX * a * m.isometric(l).0 + m.pee(l).0
        };
        let ev = m.evaluate(&act, l, l_mtu, 0.0, gamma).expect("valid state");
        let c = fd_check(f_qs, l, 1e-6 * L_OPT, ev.quasi_static.df_mtu_dl_ce, F_MAX / L_OPT);
        assert_check(c, "dF_MTU/dl_CE quasi-static")?;
    }

    /// (74) is the slope of the static equilibrium: vary l_MTU at fixed γ, re-solve for l_CE,
    /// and compare Δl_SEE/Δl_CE with the analytic ratio (the implicit function theorem on
    /// F_SEE(l_MTU − l_CE) = F_CE + F_PEE).
    #[test]
    fn see_ce_length_ratio_matches_the_static_equilibrium(
        x in 0.5f64..1.6, gamma in 0.01f64..1.0, set in 0usize..2,
    ) {
        let m = mtu(sets()[set]);
        let act = ActivationParams::default();
        let l = x * L_OPT;
        let a = act.activity(gamma, l, L_OPT);
        let force = F_MAX * a.a * m.isometric(l).0 + m.pee(l).0;
        let l_mtu = l + see_length_for_force(&m, force);
        let e = m.elements(l, l_mtu, a.a).expect("valid");
        let qs = m.quasi_static(&e, a.a, a.da_dl_ce);
        // Only a stable equilibrium is the one the solver returns.
        prop_assume!(qs.df_see_dl_see + qs.df_mtu_dl_ce > 0.0);
        let solved = m.static_equilibrium(&act, l_mtu, gamma).expect("equilibrium");
        prop_assume!((solved - l).abs() < 1e-9 * L_OPT);
        let h = 1e-6 * L_OPT;
        let eq = |lm: f64| m.static_equilibrium(&act, lm, gamma).expect("equilibrium");
        let dl_ce_dl_mtu = qs.dl_ce_dl_mtu().expect("regular");
        let c = fd_check(eq, l_mtu, h, dl_ce_dl_mtu, 1.0);
        assert_check(c, "dl_CE/dl_MTU at static equilibrium")?;
        let ratio = qs.dl_see_dl_ce().expect("taut tendon");
        prop_assert!((1.0 / (1.0 + ratio) - dl_ce_dl_mtu).abs() <= 1e-12 * (1.0 + ratio.abs()));
        let corrected = qs.dl_see_dl_ce_sde_corrected().expect("taut tendon");
        prop_assert!((corrected - (1.0 - m.set().d_sde) * ratio).abs() <= 1e-15 * ratio.abs());
    }

    #[test]
    fn ce_force_velocity_slope_matches_finite_difference(
        x in 0.5f64..1.6, a in 0.005f64..1.0, v_rel in -9.0f64..9.0, set in 0usize..2,
    ) {
        let m = mtu(sets()[set]);
        let l = x * L_OPT;
        let v = v_rel * L_OPT;
        let h = 1e-6 * L_OPT;
        // F_CE(v) has a kink at v = 0 (slope ratio S_ecc): keep the stencil on one side, and
        // stay clear of the concentric pole where F_CE runs to −A_rel F_max.
        prop_assume!(v.abs() > 4.0 * h);
        let r = m.ce_force(l, v, a).expect("valid");
        let c = fd_check(|v| m.ce_force(l, v, a).expect("valid").f_ce, v, h, r.df_ce_dv,
            F_MAX / L_OPT);
        assert_check(c, "dF_CE/dl̇_CE")?;
    }

    /// At the computed l̇_CE, (4) holds: |F_SEE + F_SDE − F_CE − F_PEE| ≤ 1e-9 F_max, with
    /// F_CE recomputed from (48) at that velocity and F_SDE from (55).
    #[test]
    fn force_equilibrium_holds_at_the_computed_velocity(
        x in 0.5f64..1.6, strain in -0.02f64..0.1, w_rel in -10.0f64..10.0,
        gamma in 0.0f64..1.0, set in 0usize..3,
    ) {
        let m = mtu(sets()[set]);
        let act = ActivationParams::default();
        let l = x * L_OPT;
        let l_mtu = l + L_SEE0 * (1.0 + strain);
        let w = w_rel * L_OPT;
        let ev = m.evaluate(&act, l, l_mtu, w, gamma).expect("a root exists in this range");
        let c = ev.contraction;
        let a = ev.activity.a;
        let f_ce = m.ce_force(l, c.l_ce_dot, a).expect("valid").f_ce;
        let (f_pee, _) = m.pee(l);
        let (f_see, _) = m.see(l_mtu - l);
        let s = m.set();
        let f_sde = c.elements.d_max * ((1.0 - s.r_sde) * (f_ce + f_pee) / F_MAX + s.r_sde)
            * (w - c.l_ce_dot);
        let residual = f_see + f_sde - f_ce - f_pee;
        prop_assert!(residual.abs() <= 1e-9 * F_MAX, "residual {residual} N, branch {:?}",
            c.branch);
        prop_assert!((c.f_ce - f_ce).abs() <= 1e-9 * F_MAX);
        match c.branch {
            Branch::Concentric => prop_assert!(c.l_ce_dot <= 0.0),
            _ => prop_assert!(c.l_ce_dot >= 0.0),
        }
    }

    /// F_MTU·l̇_MTU = (F_CE + F_PEE)·l̇_CE + dE_SEE/dt + P_SDE, each term on its own: dE_SEE/dt by
    /// a central difference in time of the analytic strain energy along l_SEE(t).
    #[test]
    fn power_balance_holds_at_random_states(
        x in 0.5f64..1.6, strain in 0.001f64..0.1, w_rel in -8.0f64..8.0,
        gamma in 0.0f64..1.0, set in 0usize..3,
    ) {
        let m = mtu(sets()[set]);
        let act = ActivationParams::default();
        let l = x * L_OPT;
        let l_see = L_SEE0 * (1.0 + strain);
        let l_mtu = l + l_see;
        let w = w_rel * L_OPT;
        let ev = m.evaluate(&act, l, l_mtu, w, gamma).expect("valid");
        let c = ev.contraction;
        let v = c.l_ce_dot;
        let p_mtu = c.f_mtu * w;
        let p_ce_pee = (c.f_ce + c.elements.f_pee) * v;
        let dt = 1e-6 * L_SEE0 / (w - v).abs().max(1e-3);
        let e_dot = (m.see_energy(l_see + (w - v) * dt) - m.see_energy(l_see - (w - v) * dt))
            / (2.0 * dt);
        let p_sde = c.f_sde * (w - v);
        let scale = F_MAX * (w.abs() + v.abs() + L_OPT);
        let imbalance = p_mtu - p_ce_pee - e_dot - p_sde;
        prop_assert!(imbalance.abs() <= 1e-7 * scale, "imbalance {imbalance} W (scale {scale})");
    }

    /// Far outside the working range every state either fails with an error or returns
    /// finite values that satisfy (4): no silently wrong number.
    #[test]
    fn extreme_states_give_an_error_or_a_true_root(
        x in 0.01f64..4.0, strain in -0.5f64..0.5, w_rel in -200.0f64..200.0,
        gamma in -0.1f64..1.2, set in 0usize..3,
    ) {
        let m = mtu(sets()[set]);
        let act = ActivationParams::default();
        let l = x * L_OPT;
        let l_mtu = l + L_SEE0 * (1.0 + strain);
        let w = w_rel * L_OPT;
        if let Ok(ev) = m.evaluate(&act, l, l_mtu, w, gamma) {
            let c = ev.contraction;
            prop_assert!(c.l_ce_dot.is_finite() && c.f_mtu.is_finite() && c.f_ce.is_finite());
            let scale = F_MAX + c.elements.f_see.abs() + c.elements.f_pee.abs() + c.f_sde.abs()
                + c.f_ce.abs();
            let residual = c.elements.f_see + c.f_sde - c.f_ce - c.elements.f_pee;
            prop_assert!(residual.abs() <= 1e-9 * scale, "residual {residual} ({:?})", c.branch);
            let f_ce = m.ce_force(l, c.l_ce_dot, ev.activity.a).expect("valid").f_ce;
            prop_assert!((f_ce - c.f_ce).abs() <= 1e-9 * scale);
        }
    }

    /// The static solver and the velocity solver agree: at the static equilibrium with
    /// l̇_MTU = 0 the CE does not move.
    #[test]
    fn ce_is_at_rest_at_the_static_equilibrium(
        strain in 0.0f64..0.12, x_off in 0.5f64..1.6, gamma in 0.0f64..1.0, set in 0usize..3,
    ) {
        let m = mtu(sets()[set]);
        let act = ActivationParams::default();
        let l_mtu = L_SEE0 * (1.0 + strain) + x_off * L_OPT;
        let l = m.static_equilibrium(&act, l_mtu, gamma).expect("equilibrium exists");
        let v = m.evaluate(&act, l, l_mtu, 0.0, gamma).expect("valid").contraction.l_ce_dot;
        prop_assert!(v.abs() <= 1e-9 * L_OPT, "l̇_CE = {v} m/s at the static equilibrium");
    }

    #[test]
    fn static_equilibrium_residual_is_below_1e_minus_9_f_max(
        strain in 0.0f64..0.12, x_off in 0.3f64..1.7, gamma in 0.0f64..1.0, set in 0usize..2,
    ) {
        let m = mtu(sets()[set]);
        let act = ActivationParams::default();
        let l_mtu = L_SEE0 * (1.0 + strain) + x_off * L_OPT;
        let l = m.static_equilibrium(&act, l_mtu, gamma).expect("equilibrium exists");
        let r = m.static_residual(&act, l, l_mtu, gamma).expect("valid");
        prop_assert!(r.abs() <= 1e-9 * F_MAX, "residual {r} N at l_CE {l}");
    }

    /// j^uλ = −u/l_CE (81) equals −(∂a/∂l_CE)/(∂a/∂γ) at γ = u, and the slope of the
    /// iso-activity line u(l_CE) obtained by inverting a_ss.
    #[test]
    fn j_u_lambda_is_the_iso_activity_slope(
        x in 0.5f64..1.6, u in 0.01f64..0.5, varpi in 3.0f64..8.0,
    ) {
        let act = ActivationParams { varpi_opt: varpi, ..ActivationParams::default() };
        let l = x * L_OPT;
        let ss = act.steady_state(u, l, L_OPT);
        let j = j_u_lambda(u, l);
        let ratio = -ss.da_dl_ce / ss.da_dgamma;
        prop_assert!((ratio - j).abs() <= 1e-12 * j.abs(), "{ratio} vs {j}");
        let h = 1e-6 * L_OPT;
        let u_of_l = |lc: f64| act.stimulation_for_activity(ss.a, lc, L_OPT);
        prop_assume!(u_of_l(l + 2.0 * h).is_some() && u_of_l(l - 2.0 * h).is_some());
        let c = fd_check(|lc| u_of_l(lc).unwrap_or(f64::NAN), l, h, j, 1.0 / L_OPT);
        assert_check(c, "j^uλ")?;
    }
}

#[test]
fn ce_force_is_f_max_at_full_activity_optimal_length_and_rest() {
    for set in sets() {
        let m = mtu(set);
        let r = m.ce_force(L_OPT, 0.0, 1.0).expect("valid");
        assert!((r.f_ce - F_MAX).abs() <= 1e-12 * F_MAX, "{}", r.f_ce);
    }
}

#[test]
fn eccentric_to_concentric_slope_ratio_at_zero_velocity_is_s_ecc() {
    for set in sets() {
        let m = mtu(set);
        for &x in &[0.7, 1.0, 1.3] {
            for &a in &[0.05, 0.5, 1.0] {
                let l = x * L_OPT;
                let conc = m.ce_force(l, 0.0, a).expect("valid").df_ce_dv;
                let ecc = m.ce_force(l, f64::MIN_POSITIVE, a).expect("valid");
                assert_eq!(ecc.branch, Branch::Eccentric);
                let ratio = ecc.df_ce_dv / conc;
                assert!((ratio - set.s_ecc).abs() <= 1e-12, "ratio {ratio}");
                // One-sided finite differences agree with the two slopes.
                let h = 1e-7 * L_OPT;
                let f0 = m.ce_force(l, 0.0, a).expect("valid").f_ce;
                let fd_e = (m.ce_force(l, h, a).expect("valid").f_ce - f0) / h;
                let fd_c = (f0 - m.ce_force(l, -h, a).expect("valid").f_ce) / h;
                assert!((fd_e / fd_c - set.s_ecc).abs() < 1e-4, "{}", fd_e / fd_c);
            }
        }
    }
}

#[test]
fn eccentric_force_tends_to_f_ecc_times_isometric() {
    for set in sets() {
        let m = mtu(set);
        for &x in &[0.7, 1.0, 1.3] {
            for &a in &[0.05, 0.5, 1.0] {
                let l = x * L_OPT;
                let limit = set.f_ecc * a * m.isometric(l).0 * F_MAX;
                let mut last_gap = f64::INFINITY;
                for &v_rel in &[1.0, 10.0, 1e3, 1e6] {
                    let f = m.ce_force(l, v_rel * L_OPT, a).expect("valid").f_ce;
                    let gap = limit - f;
                    assert!(gap > 0.0 && gap < last_gap, "not approaching from below");
                    last_gap = gap;
                }
                assert!(last_gap <= 1e-5 * limit, "gap {last_gap} of {limit}");
            }
        }
    }
}

#[test]
fn see_force_is_c1_at_the_nonlinear_linear_transition() {
    for set in sets() {
        let m = mtu(set);
        let l = m.l_see_nll();
        for &d in &[1e-4, 1e-6, 1e-8] {
            let dl = d * L_SEE0;
            let (f_l, k_l) = m.see(l - dl);
            let (f_r, k_r) = m.see(l + dl);
            let k = m.k_see_l();
            // Value jump O(k dl), slope jump O(k'' dl): both vanish linearly with dl.
            assert!((f_r - f_l).abs() <= 2.5 * k * dl, "value jump at d = {d}");
            assert!(
                (k_r - k_l).abs() <= 2.0 * k * d / set.delta_u_see_nll,
                "slope jump {d}"
            );
        }
        assert!((m.see(l).0 - m.delta_f_see0()).abs() < 1e-9);
    }
}

/// States (l_CE/l_CEopt, tendon strain, γ) at which the tests below find l̇_CE = 0: on the
/// plateau, the ascending and the descending limb.
const KINK_STATES: [(f64, f64, f64); 3] = [(1.0, 0.03, 0.3), (0.7, 0.01, 0.9), (1.4, 0.06, 0.05)];

/// The l̇_MTU in [−5, 5] m/s at which `v(l̇_MTU)` = l̇_CE changes sign, by bisection (to the
/// last bits).
fn zero_ce_velocity_rate(v: impl Fn(f64) -> f64) -> f64 {
    let (mut lo, mut hi) = (-5.0, 5.0);
    assert!(v(lo) < 0.0 && v(hi) > 0.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if v(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

/// A forced force–velocity branch (`evaluate_on`, what `synmove stability` differentiates)
/// continues that branch's root smoothly through l̇_CE = 0, where the model switches. At
/// l̇_MTU* (l̇_CE = 0, by bisection): (1) each forced branch agrees with the model on its own
/// side, bit for bit; (2) its slope dl̇_CE/dl̇_MTU from a central quotient across the kink
/// equals the model's second-order one-sided quotient on that side (to 1e-5 relative: both
/// quotients' O(h²) truncation and ε/h rounding at h = 1e-6); (3) the two branches' slopes
/// differ (the kink exists: the model's central quotient across it is neither).
#[test]
fn a_forced_branch_is_smooth_through_zero_ce_velocity() {
    let act = ActivationParams::default();
    for set in sets() {
        let m = mtu(set);
        for &(x, strain, gamma) in &KINK_STATES {
            let (l, l_mtu) = (x * L_OPT, x * L_OPT + L_SEE0 * (1.0 + strain));
            let v = |w: f64, b: Option<Branch>| {
                m.evaluate_on(&act, l, l_mtu, w, gamma, b)
                    .expect("a root")
                    .contraction
                    .l_ce_dot
            };
            let w0 = zero_ce_velocity_rate(|w| v(w, None));
            let h = 1e-6;
            for (b, side) in [(Branch::Concentric, -1.0), (Branch::Eccentric, 1.0)] {
                let w = w0 + side * 10.0 * h;
                assert_eq!(v(w, Some(b)).to_bits(), v(w, None).to_bits(), "{b:?}");
                let central = (v(w0 + h, Some(b)) - v(w0 - h, Some(b))) / (2.0 * h);
                // Second-order one-sided quotient on the model's own side of the kink.
                let one_sided = side
                    * (-3.0 * v(w0, None) + 4.0 * v(w0 + side * h, None)
                        - v(w0 + side * 2.0 * h, None))
                    / (2.0 * h);
                assert!(
                    (central - one_sided).abs() <= 1e-5 * one_sided.abs(),
                    "{b:?}: {central} vs {one_sided}"
                );
            }
            let slope = |b| (v(w0 + h, Some(b)) - v(w0 - h, Some(b))) / (2.0 * h);
            let (c, e) = (slope(Branch::Concentric), slope(Branch::Eccentric));
            assert!(
                (c - e).abs() > 1e-2 * c.abs(),
                "slopes {c} and {e} at the kink"
            );
        }
    }
}

/// l̇_CE is continuous where it changes sign: find l̇_MTU* with l̇_CE = 0 by bisection, then
/// l̇_CE(l̇_MTU* ± δ) → 0 linearly in δ, and a fine sweep through it has no jump.
#[test]
fn ce_velocity_is_continuous_across_zero_as_mtu_velocity_varies() {
    let act = ActivationParams::default();
    for set in sets() {
        let m = mtu(set);
        for &(x, strain, gamma) in &KINK_STATES {
            let (l, l_mtu) = (x * L_OPT, x * L_OPT + L_SEE0 * (1.0 + strain));
            let v = |w: f64| {
                m.evaluate(&act, l, l_mtu, w, gamma)
                    .expect("valid")
                    .contraction
            };
            let w0 = zero_ce_velocity_rate(|w| v(w).l_ce_dot);
            for &d in &[1e-3, 1e-6, 1e-9] {
                let (a, b) = (v(w0 - d), v(w0 + d));
                assert_eq!(a.branch, Branch::Concentric);
                assert_eq!(b.branch, Branch::Eccentric);
                assert!(a.l_ce_dot.abs() <= 2.0 * d && b.l_ce_dot.abs() <= 2.0 * d);
            }
            // Fine sweep: the largest step in l̇_CE is of the order of the step in l̇_MTU.
            let n = 2001;
            let mut prev = v(w0 - 1e-3).l_ce_dot;
            for i in 1..n {
                let w = w0 - 1e-3 + 2e-3 * i as f64 / (n - 1) as f64;
                let cur = v(w).l_ce_dot;
                assert!(
                    (cur - prev).abs() <= 2.0 * 2e-3 / (n - 1) as f64,
                    "jump at {w}"
                );
                prev = cur;
            }
        }
    }
}

#[test]
fn steady_state_activity_matches_the_published_values() {
    let stuttgart = ActivationParams {
        varpi_opt: 7.22,
        nu: 3.0,
        ..ActivationParams::default()
    };
    for &(u, expect) in &[(0.1, 0.277), (0.2, 0.752), (0.5, 0.979)] {
        let a = stuttgart.steady_state(u, L_OPT, L_OPT).a;
        println!("varpi_opt = 7.22: u = {u} -> a_ss = {a:.6}");
        assert!((a - expect).abs() <= 1e-3, "u = {u}: {a}");
    }
    let a = ActivationParams::default()
        .steady_state(0.1, L_OPT, L_OPT)
        .a;
    println!("varpi_opt = 4.45: u = 0.1 -> a_ss = {a:.6}");
    assert!((a - 0.086).abs() <= 1e-3, "{a}");
}

#[test]
fn static_equilibrium_rejects_an_mtu_shorter_than_its_tendon() {
    let m = mtu(MuscleParameterSet::STANDARD);
    let act = ActivationParams::default();
    let err = m
        .static_equilibrium(&act, 0.9 * L_SEE0, 0.1)
        .expect_err("too short");
    assert!(matches!(err, MtuError::MtuShorterThanSlack { .. }), "{err}");
    // Barely longer than the slack length: the SEE cannot balance even the CE's residual
    // force at l_CE → 0 (a0 F_isom(0) F_max ≈ 2.6e-4 N against F_SEE ≈ 3e-9 N).
    let err = m
        .static_equilibrium(&act, L_SEE0 * (1.0 + 1e-6), 0.1)
        .expect_err("no equilibrium");
    assert!(matches!(err, MtuError::NoStaticEquilibrium { .. }), "{err}");
    // Without activity (a0 = 0, γ = 0) the CE at the tendon's slack length is an equilibrium.
    let passive = ActivationParams {
        a0: 0.0,
        ..ActivationParams::default()
    };
    let l = m
        .static_equilibrium(&passive, L_SEE0 + 0.5 * L_OPT, 0.0)
        .expect("slack equilibrium");
    assert!((l - 0.5 * L_OPT).abs() < 1e-15);
}

#[test]
fn l_see0_rule_puts_the_ce_at_its_optimal_length() {
    let act = ActivationParams::default();
    for set in sets() {
        for &l_mtu in &[0.1, 0.2, 0.4, 0.6] {
            for &u in &[0.05, 0.1, 0.5, 1.0] {
                let l0 = l_see0_for_length(&set, &act, F_MAX, L_OPT, l_mtu, u, 1.0)
                    .expect("rule applies");
                let m = MtuParams::new(set, F_MAX, L_OPT, l0).expect("valid");
                let l = m.static_equilibrium(&act, l_mtu, u).expect("equilibrium");
                assert!(
                    (l - L_OPT).abs() <= 1e-9 * L_OPT,
                    "l_MTU {l_mtu}, u {u}: l_CE {l}"
                );
            }
        }
    }
    let err = l_see0_for_length(
        &MuscleParameterSet::STANDARD,
        &act,
        F_MAX,
        L_OPT,
        0.9 * L_OPT,
        0.1,
        1.0,
    )
    .expect_err("shorter than l_CEopt");
    assert!(matches!(err, MtuError::MtuShorterThanOptimalCe { .. }));
}

/// The generalised rule (`fit_l_ce_rel`) against the equilibrium solver: its closed form puts
/// the CE at the asked fraction of l_CEopt, on both limbs of the force–length relation, to the
/// solver's precision; a non-positive fraction or a path too short for the asked CE are
/// errors.
#[test]
fn l_see0_rule_puts_the_ce_at_the_asked_length() {
    let act = ActivationParams::default();
    for set in sets() {
        for &l_mtu in &[0.2, 0.4, 0.6] {
            for &u in &[0.05, 0.1, 0.5] {
                for &r in &[0.9, 0.95, 0.99, 1.01, 1.05, 1.1] {
                    let l0 = l_see0_for_length(&set, &act, F_MAX, L_OPT, l_mtu, u, r)
                        .expect("rule applies");
                    let m = MtuParams::new(set, F_MAX, L_OPT, l0).expect("valid");
                    let l = m.static_equilibrium(&act, l_mtu, u).expect("equilibrium");
                    assert!(
                        (l - r * L_OPT).abs() <= 1e-9 * L_OPT,
                        "l_MTU {l_mtu}, u {u}, rel {r}: l_CE {l}"
                    );
                }
            }
        }
    }
    let set = MuscleParameterSet::STANDARD;
    for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let err = l_see0_for_length(&set, &act, F_MAX, L_OPT, 0.4, 0.1, r).expect_err("bad rel");
        assert!(
            matches!(
                err,
                MtuError::InvalidParameter {
                    name: "fit_l_ce_rel"
                }
            ),
            "{err}"
        );
    }
    let err = l_see0_for_length(&set, &act, F_MAX, L_OPT, 1.05 * L_OPT, 0.1, 1.1)
        .expect_err("path shorter than the asked CE");
    assert!(matches!(err, MtuError::MtuShorterThanOptimalCe { .. }));
}

#[test]
fn degenerate_states_are_errors_or_documented_values() {
    let m = mtu(MuscleParameterSet::STANDARD);
    let act = ActivationParams::default();
    assert!(matches!(
        m.contraction(0.0, 0.4, 0.0, 0.5),
        Err(MtuError::NonPositiveCeLength { .. })
    ));
    assert!(matches!(
        m.contraction(-0.01, 0.4, 0.0, 0.5),
        Err(MtuError::NonPositiveCeLength { .. })
    ));
    assert!(matches!(
        m.contraction(f64::NAN, 0.4, 0.0, 0.5),
        Err(MtuError::NonPositiveCeLength { .. })
    ));
    assert!(matches!(
        m.contraction(0.05, 0.4, f64::INFINITY, 0.5),
        Err(MtuError::NonFinite { .. })
    ));
    assert!(matches!(
        m.contraction(0.05, 0.4, 0.0, 1.5),
        Err(MtuError::ActivityOutOfRange { .. })
    ));
    assert!(matches!(
        m.contraction(0.5, 0.4, 0.0, 0.5),
        Err(MtuError::CeLongerThanMtu { .. })
    ));
    // Slack tendon: the SDE keeps l̇_CE finite; F_MTU = F_SDE; (4) holds.
    let l_mtu = L_OPT + 0.98 * L_SEE0;
    let c = m.contraction(L_OPT, l_mtu, 0.0, 0.5).expect("finite");
    assert_eq!(c.elements.f_see, 0.0);
    assert!(c.l_ce_dot < 0.0 && c.l_ce_dot.is_finite());
    assert!((c.f_mtu - c.f_sde).abs() < 1e-12);
    assert!((c.f_sde - c.f_ce - c.elements.f_pee).abs() <= 1e-9 * F_MAX);
    let qs = m
        .evaluate(&act, L_OPT, l_mtu, 0.0, 0.5)
        .expect("valid")
        .quasi_static;
    assert_eq!(qs.dl_see_dl_ce(), Err(MtuError::SlackTendon));
    assert_eq!(qs.dl_ce_dl_mtu(), Ok(0.0));
    // Zero activity and zero isometric force with a lengthening MTU: the passive branch.
    let c = m
        .contraction(0.9 * L_OPT, 0.9 * L_OPT + 1.01 * L_SEE0, 0.0, 0.0)
        .expect("passive");
    assert_eq!(c.branch, Branch::Passive);
    assert_eq!(c.f_ce, 0.0);
    assert!((c.elements.f_see + c.f_sde - c.elements.f_pee).abs() <= 1e-9 * F_MAX);
    // Without damping a slack tendon and a stretched PEE cannot balance.
    let undamped = MtuParams::new(
        MuscleParameterSet {
            d_sde: 0.0,
            ..MuscleParameterSet::STANDARD
        },
        F_MAX,
        L_OPT,
        L_SEE0,
    )
    .expect("valid");
    assert!(matches!(
        undamped.contraction(1.5 * L_OPT, 1.5 * L_OPT + 0.9 * L_SEE0, 0.0, 0.01),
        Err(MtuError::NoVelocityRoot { .. })
    ));
    // ... but with a taut tendon it reduces to the classic Hill model (linear in l̇_CE).
    let c = undamped
        .contraction(L_OPT, L_OPT + 1.02 * L_SEE0, 0.0, 0.5)
        .expect("root");
    assert_eq!(c.f_sde, 0.0);
    assert!((c.elements.f_see - c.f_ce - c.elements.f_pee).abs() <= 1e-9 * F_MAX);
}

/// A deterministic sweep over the working range that prints the worst relative errors of
/// every derivative (relative to its natural scale) and asserts the documented tolerance.
#[test]
fn derivative_error_summary() {
    let act = ActivationParams::default();
    let mut worst = [0.0f64; 6];
    let names = [
        "dF_isom/dl_CE (50)   [1/l_CEopt]",
        "dF_PEE/dl_CE (52)    [F_max/l_CEopt]",
        "dF_SEE/dl_SEE (54)   [F_max/l_SEE0]",
        "da/dl_CE (58, 59)    [1/l_CEopt]",
        "da/dgamma (60)       [1]",
        "dF_MTU/dl_CE q.s.    [F_max/l_CEopt]",
    ];
    let m = mtu(MuscleParameterSet::STANDARD);
    let n = 400;
    for i in 0..=n {
        let x = 0.5 + 1.1 * (i as f64 + 0.37) / n as f64;
        let l = x * L_OPT;
        let h = 1e-6 * L_OPT;
        let mut checks = Vec::new();
        checks.push((
            0,
            fd_check(|l| m.isometric(l).0, l, h, m.isometric(l).1, 1.0 / L_OPT),
        ));
        checks.push((1, fd_check(|l| m.pee(l).0, l, h, m.pee(l).1, F_MAX / L_OPT)));
        let ls = L_SEE0 * (0.98 + 0.12 * (i as f64 + 0.37) / n as f64);
        checks.push((
            2,
            fd_check(
                |l| m.see(l).0,
                ls,
                1e-6 * L_SEE0,
                m.see(ls).1,
                F_MAX / L_SEE0,
            ),
        ));
        for &gamma in &[0.02, 0.1, 0.5, 1.0] {
            let r = act.activity(gamma, l, L_OPT);
            checks.push((
                3,
                fd_check(
                    |l| act.activity(gamma, l, L_OPT).a,
                    l,
                    h,
                    r.da_dl_ce,
                    1.0 / L_OPT,
                ),
            ));
            checks.push((
                4,
                fd_check(
                    |g| act.activity(g, l, L_OPT).a,
                    gamma,
                    1e-6 * gamma,
                    r.da_dgamma,
                    1.0,
                ),
            ));
            let ev = m
                .evaluate(&act, l, l + 1.03 * L_SEE0, 0.0, gamma)
                .expect("valid");
            let f_qs =
                |l: f64| F_MAX * act.activity(gamma, l, L_OPT).a * m.isometric(l).0 + m.pee(l).0;
            checks.push((
                5,
                fd_check(f_qs, l, h, ev.quasi_static.df_mtu_dl_ce, F_MAX / L_OPT),
            ));
        }
        for (k, c) in checks {
            assert!(c.ok(), "{}: {c:?} at x = {x}", names[k]);
            worst[k] = worst[k].max(c.rel_err());
        }
    }
    for (name, w) in names.iter().zip(worst) {
        println!("worst |analytic − FD| / scale, {name}: {w:.2e}");
    }
}
