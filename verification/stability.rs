//! The linear-stability tool against a system whose eigenvalues are known: the finite-difference
//! Jacobian reproduces the matrix, and the modes come out fastest-growing first with the right
//! eigenvalues and dominant components. And on the closed loop at rest, where the CE's
//! force–velocity kink is within a difference quotient's step: each held branch is smooth.

mod common;

use synmove::ode::{Adams, History, Integrator, OdeOptions, OdeSystem};
use synmove::sim::stability::{linearise, modes};

/// y' = A y + 0.1·sin(y₀)·e₅ (a nonlinearity whose derivative at y = 0 adds 0.1 to A[4][0]):
/// a damped oscillator (eigenvalues −0.1 ± i·√3.99), an unstable state (+1), a fast stable one
/// (−3) and the coupled last one (−0.5).
struct Known;

const A: [[f64; 5]; 5] = [
    [0.0, 1.0, 0.0, 0.0, 0.0],
    [-4.0, -0.2, 0.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, -3.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, -0.5],
];

impl OdeSystem for Known {
    fn dim(&self) -> usize {
        5
    }
    fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64], _h: &History) {
        for (r, row) in A.iter().enumerate() {
            d[r] = row.iter().zip(y).map(|(a, x)| a * x).sum();
        }
        d[4] += 0.1 * y[0].sin();
    }
}

#[test]
fn jacobian_and_modes_of_a_known_system() {
    let mut sys = Known;
    let y = [0.0; 5];
    let mut ode = Adams::new(5, OdeOptions::paper()).expect("options");
    ode.init(&mut sys, 0.0, &y).expect("init");
    let j = linearise(&mut sys, 0.0, &y, ode.history(), 1e-7).expect("finite");
    for r in 0..5 {
        for c in 0..5 {
            let want = A[r][c] + if (r, c) == (4, 0) { 0.1 } else { 0.0 };
            // Central differences of a linear map are exact up to rounding (ε·|f|/h ≈ 1e-9).
            assert!(
                (j[(r, c)] - want).abs() < 1e-8,
                "J[{r},{c}] = {}",
                j[(r, c)]
            );
        }
    }
    let m = modes(&j, 2).expect("eigen");
    // Complex pairs once: 4 modes for 5 eigenvalues.
    assert_eq!(m.len(), 4);
    assert!((m[0].growth_rate - 1.0).abs() < 1e-10 && m[0].angular_frequency.abs() < 1e-10);
    assert_eq!(m[0].dominant[0].0, 2, "the unstable mode lives on state 2");
    let osc = &m[1];
    assert!((osc.growth_rate + 0.1).abs() < 1e-10);
    assert!((osc.angular_frequency - 3.99f64.sqrt()).abs() < 1e-10);
    assert!((m[2].growth_rate + 0.5).abs() < 1e-10);
    assert!((m[3].growth_rate + 3.0).abs() < 1e-10);
}

/// The closed loop in quiet stance at 25 s, where every CE is nearly at rest (|l̇_CE| down to
/// 1e-16 m/s) and the force–velocity relation's kink at l̇_CE = 0 lies within a difference
/// quotient's ±h of the state. Two computations of each held branch's Jacobian, with steps
/// h = 1e-6 and 1e-7 (relative), must agree: a branch is smooth, so they differ by the
/// quotients' error only. That is rounding, ε·|f|/h amplified by the cancellation in the CE
/// velocity's root (forces of 10²–10³ N known to ~1e-10 relative), and it grows with the
/// stiffest tendon, F_max/l_SEE0: measured 2.2e-4 · (1 + |J|) at worst with the placeholder leg
/// muscles (l_SEE0 ≥ 0.1 m), 8.8e-3 with the identified ones (the hip flexor's l_SEE0 is 5 mm,
/// about 20× stiffer), against a bound of 2e-2. Unheld, the two steps disagree by 0.29 · (1 + |J|) at
/// this state, and h = 1e-7 shows a 2 Hz mode growing at σ = +1.4 1/s. No hold may show a
/// growing mode, as the simulated sway decays (Fig. 5's golden trace, and
/// `the_linearised_stance_sways_at_the_simulated_frequency`).
#[test]
fn the_closed_loop_at_rest_linearises_on_one_force_velocity_branch() {
    use synmove::sim::stability::{BranchHold, linearise_closed_loop};
    let (mut sys, ode, y) = common::stance_loop_at(2500);
    let mut f = vec![0.0; y.len()];
    sys.rhs(25.0, &y, &mut f, ode.history());
    let f_before = f.clone();
    let slowest = sys
        .l_ce_dot()
        .iter()
        .fold(f64::INFINITY, |m, v| m.min(v.abs()));
    assert!(slowest < 1e-8, "a CE at rest: smallest |l̇_CE| = {slowest}");
    for hold in BranchHold::ALL {
        let (j6, held) =
            linearise_closed_loop(&mut sys, 25.0, &y, ode.history(), 1e-6, hold).expect("J");
        let (j7, _) =
            linearise_closed_loop(&mut sys, 25.0, &y, ode.history(), 1e-7, hold).expect("J");
        assert_eq!(held.len(), 36);
        let worst = (0..j6.nrows())
            .flat_map(|r| (0..j6.ncols()).map(move |c| (r, c)))
            .map(|(r, c)| (j6[(r, c)] - j7[(r, c)]).abs() / (1.0 + j6[(r, c)].abs()))
            .fold(0.0, f64::max);
        assert!(worst < 2e-2, "{}: steps disagree by {worst:e}", hold.name());
        let top = modes(&j6, 1).expect("modes")[0].growth_rate;
        assert!(top < 1e-6, "{}: σ = {top} 1/s at rest", hold.name());
        // The loop is left as a simulation evaluates it.
        sys.rhs(25.0, &y, &mut f, ode.history());
        assert_eq!(f, f_before, "{}", hold.name());
    }
}
