//! The coefficients of the variable-step Adams formulas: STEP's block 1 (psi, alpha, beta,
//! sigma, g), the error constants gstr and INTRP's coefficients.

use super::AdamsCore;
use crate::ode::MAX_ORDER;

/// |γ*_i|, the error constants of the Adams–Moulton formulas (S&G's `gstr`, there given to
/// three digits): γ*_0 = 1, Σ_{i=0..j} γ*_i / (j + 1 − i) = 0 for j ≥ 1. Index 1..=13.
pub(super) fn gstr_table() -> [f64; MAX_ORDER + 2] {
    let mut gs = [0.0f64; MAX_ORDER + 2];
    gs[0] = 1.0;
    for j in 1..=MAX_ORDER + 1 {
        let mut s = 0.0;
        for (i, gi) in gs.iter().enumerate().take(j) {
            s += gi / (j + 1 - i) as f64;
        }
        gs[j] = -s;
    }
    gs.map(f64::abs)
}

/// INTRP's coefficients for `hi = xout − x`: fills `g(1..=ki)` and returns `ki = kold + 1`;
/// then `y(xout) = y(x) + hi · Σ_{i=1..ki} g(i) phi(·, i)`.
pub(crate) fn intrp_coefficients(
    hi: f64,
    kold: usize,
    psi: &[f64; MAX_ORDER + 1],
    g: &mut [f64; MAX_ORDER + 2],
) -> usize {
    let ki = kold + 1;
    let mut w = [0.0f64; MAX_ORDER + 3];
    for (i, wi) in w.iter_mut().enumerate().take(ki + 1).skip(1) {
        *wi = 1.0 / i as f64;
    }
    g[1] = 1.0;
    let mut term = 0.0;
    for j in 2..=ki {
        let psijm1 = psi[j - 1];
        let gamma = (hi + term) / psijm1;
        let eta = hi / psijm1;
        for i in 1..=ki + 1 - j {
            w[i] = gamma * w[i] - eta * w[i + 1];
        }
        g[j] = w[1];
        term = psijm1;
    }
    ki
}
impl AdamsCore {
    /// STEP block 1: coefficients for the current `k`, `h`.
    pub(super) fn coefficients(&mut self) {
        let k = self.k;
        let kp1 = k + 1;
        let kp2 = k + 2;
        let h = self.h;
        // ns: number of steps taken with size h, including the current one (≤ kold + 1).
        if h != self.hold {
            self.ns = 0;
        }
        if self.ns <= self.kold {
            self.ns += 1;
        }
        let ns = self.ns;
        let nsp1 = ns + 1;
        if k < ns {
            // Constant step for more than k steps: no coefficient changes.
            return;
        }
        self.beta[ns] = 1.0;
        self.alpha[ns] = 1.0 / ns as f64;
        let mut temp1 = h * ns as f64;
        self.sig[nsp1] = 1.0;
        for i in nsp1..=k {
            let temp2 = self.psi[i - 1];
            self.psi[i - 1] = temp1;
            self.beta[i] = self.beta[i - 1] * self.psi[i - 1] / temp2;
            temp1 = temp2 + h;
            self.alpha[i] = h / temp1;
            self.sig[i + 1] = i as f64 * self.alpha[i] * self.sig[i];
        }
        self.psi[k] = temp1;
        // g(*) via v(*) and w(*); g(1) = 1, g(2) = 1/2 are fixed.
        if ns <= 1 {
            for iq in 1..=k {
                self.v[iq] = 1.0 / (iq * (iq + 1)) as f64;
                self.w[iq] = self.v[iq];
            }
        } else {
            if k > self.kold {
                // Order raised: update the diagonal part of v(*).
                self.v[k] = 1.0 / (k * kp1) as f64;
                for j in 1..=ns - 2 {
                    let i = k - j;
                    self.v[i] -= self.alpha[j + 1] * self.v[i + 1];
                }
            }
            let temp5 = self.alpha[ns];
            for iq in 1..=kp1 - ns {
                self.v[iq] -= temp5 * self.v[iq + 1];
                self.w[iq] = self.v[iq];
            }
            self.g[nsp1] = self.w[1];
        }
        for i in ns + 2..=kp1 {
            let temp6 = self.alpha[i - 1];
            for iq in 1..=kp2 - i {
                self.w[iq] -= temp6 * self.w[iq + 1];
            }
            self.g[i] = self.w[1];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gstr_matches_shampine_gordon_table() {
        // S&G STEP, data statement gstr (three significant digits).
        let sg = [
            0.500, 0.0833, 0.0417, 0.0264, 0.0188, 0.0143, 0.0114, 0.00936, 0.00789, 0.00679,
            0.00592, 0.00524, 0.00468,
        ];
        let gs = gstr_table();
        for (i, v) in sg.iter().enumerate() {
            assert!(
                ((gs[i + 1] - v) / v).abs() < 3e-3,
                "gstr({}) = {}",
                i + 1,
                gs[i + 1]
            );
        }
    }

    #[test]
    fn intrp_constant_step_reproduces_polynomial() {
        // Order 1 data of y' = 2t at x = 1 with step 1: phi(1) = f(1) = 2, phi(2) = f(1)-f(0) = 2.
        let mut psi = [0.0; MAX_ORDER + 1];
        psi[1] = 1.0;
        let mut g = [0.0; MAX_ORDER + 2];
        let ki = intrp_coefficients(-0.5, 1, &psi, &mut g);
        assert_eq!(ki, 2);
        // y(0.5) = y(1) - 0.5 (g1·2 + g2·2) must equal 0.25 when y(1) = 1.
        let y = 1.0 + -0.5 * (g[1] * 2.0 + g[2] * 2.0);
        assert!((y - 0.25).abs() < 1e-15, "{y}");
    }
}

#[cfg(test)]
mod coeff_tests {
    use super::*;
    use crate::ode::OdeOptions;

    /// With a constant step the variable-step recurrences of block 1 must reduce to the
    /// Adams–Bashforth coefficients γ_i (S&G 1975, ch. 5).
    #[test]
    fn constant_step_g_are_adams_bashforth_coefficients() {
        let opts = OdeOptions::default();
        let mut c = AdamsCore::new(1, vec![1.0], vec![1.0], &opts);
        // g(1), g(2) are set in block 0.
        c.g[1] = 1.0;
        c.g[2] = 0.5;
        let h = 0.1;
        c.h = h;
        c.hold = 0.0;
        c.k = 1;
        c.kold = 0;
        c.ns = 0;
        for step in 0..20 {
            c.coefficients();
            c.kold = c.k;
            c.hold = c.h;
            // Raise the order every other step, as phase 1 would with a constant step.
            if c.k < 6 && step % 2 == 1 {
                c.k += 1;
            }
        }
        let gam = [
            1.0,
            0.5,
            5.0 / 12.0,
            3.0 / 8.0,
            251.0 / 720.0,
            95.0 / 288.0,
            19087.0 / 60480.0,
        ];
        for i in 1..=c.k + 1 {
            assert!((c.g[i] - gam[i - 1]).abs() < 1e-12, "g({i}) = {}", c.g[i]);
        }
    }
}
