//! The linear-stability tool against a system whose eigenvalues are known: the finite-difference
//! Jacobian reproduces the matrix, and the modes come out fastest-growing first with the right
//! eigenvalues and dominant components.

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
