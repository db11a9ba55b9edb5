//! One step of DE/STEP: the step limits and weights of DE, blocks 0 (round-off, first step),
//! 2 (predict, evaluate, error estimates), 3 (failed step) and 4 (correct, differences, order
//! and step size), and DE's stiffness test. Block 1 is in `coefficients.rs`.

use super::{AdamsCore, FOURU, MAX_FAILURES, STIFF_STEPS, TWOU};
use crate::ode::history::History;
use crate::ode::{
    MAX_ORDER, OdeError, OdeSystem, Stats, StepInfo, component_name, eval_rhs, first_non_finite,
};

/// The error estimates of STEP's block 2 for one attempted step.
#[derive(Clone, Copy, Debug)]
struct Estimates {
    /// |h| of the attempted step.
    absh: f64,
    /// Estimated local error of the order-k corrector (tested against eps).
    err: f64,
    /// Error estimate at order k as if the step had been constant.
    erk: f64,
    /// Error estimate at order k−1 (0 for k = 1).
    erkm1: f64,
    /// Order for the next step as decided by the lowering test.
    knew: usize,
}

/// One step of DE/STEP, block by block (the order of S&G's code; each helper does one block or
/// one part of a block).
impl AdamsCore {
    /// One step of DE/STEP towards `t_limit`: blocks 0–4, retried with a smaller step or
    /// order after each failure.
    pub(super) fn take_step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        hist: &History,
        t_limit: f64,
        stats: &mut Stats,
    ) -> Result<(), OdeError> {
        let dist = t_limit - self.x;

        // DE: limit the step, set the weights.
        let (capped, mut clipped) = self.limit_step(dist);
        self.set_weights();

        // ***  Block 0: step size and tolerance against round-off; first-step initialisation.
        let (p5eps, round) = self.roundoff_test(sys)?;
        self.g[1] = 1.0;
        self.g[2] = 0.5;
        self.sig[1] = 1.0;
        if self.start {
            self.first_step(sys, hist, stats, p5eps, round)?;
        }
        clipped = clipped && self.h == dist;

        let mut ifail = 0u32;
        let est = loop {
            // ***  Block 1: coefficients.
            self.coefficients();
            let h = self.h;

            // ***  Block 2: predict, evaluate, estimate errors at orders k, k−1, k−2.
            self.predict(h);
            let absh = self.evaluate_prediction(sys, hist, stats, h)?;
            let est = self.estimate_errors(absh);
            if est.err <= self.eps {
                self.last = StepInfo {
                    t_start: self.xold,
                    t_end: self.x,
                    order: self.k,
                    error_estimate: est.err / self.eps,
                };
                break est;
            }

            // ***  Block 3: the step failed.
            stats.rejected += 1;
            ifail += 1;
            self.failed_step(h, &est, p5eps, ifail);
            // The shortened step no longer ends on the limit.
            clipped = false;
            if self.h.abs() < FOURU * self.x.abs() || ifail >= MAX_FAILURES {
                return Err(self.underflow(sys));
            }
        };

        // ***  Block 4: the step succeeded. Correct, evaluate, update the differences, choose the
        // order and step size for the next step.
        let k = self.k;
        self.kold = k;
        self.hold = self.h;
        let h = self.h;
        self.correct(h * self.g[k + 1]);
        if clipped {
            // The step was cut to end on the limit (hard stop, time event): land on it exactly.
            self.x = t_limit;
        }
        if let Some(i) = first_non_finite(&self.yy) {
            return Err(OdeError::NonFiniteState {
                t: self.x,
                component: i,
                name: component_name(sys, i),
                value: self.yy[i],
            });
        }
        {
            let (yy, yp) = (&self.yy, &mut self.yp);
            eval_rhs(sys, self.x, yy, yp, hist, stats)?;
        }
        self.update_differences(k);
        let erk = self.select_order(k, &est);
        self.h = self.next_step_size(h, est.absh, erk, p5eps);

        // DE: stiffness test.
        self.stiffness_test(capped, stats);
        stats.steps += 1;
        stats.order_histogram[self.kold - 1] += 1;
        self.stepped = true;
        Ok(())
    }

    /// DE: limits the step to `h_max` and to the distance `dist` to the limit (the initial
    /// step on a start); returns whether the step was held at `h_max` and whether it was cut
    /// to end on the limit.
    fn limit_step(&mut self, dist: f64) -> (bool, bool) {
        if self.start {
            self.h = self.h_init.unwrap_or(dist);
        }
        let capped = self.h >= self.h_max;
        self.h = self.h.min(self.h_max).min(dist);
        let clipped = self.h == dist;
        (capped, clipped)
    }

    /// DE: the error weights `wt = rtol·|y| + atol` and their reciprocals.
    fn set_weights(&mut self) {
        for (((w, iw), y), (r, a)) in self
            .wt
            .iter_mut()
            .zip(self.inv_wt.iter_mut())
            .zip(&self.yy)
            .zip(self.rtol.iter().zip(&self.atol))
        {
            *w = r * y.abs() + a;
            *iw = 1.0 / *w;
        }
    }

    /// Block 0: fails if the step size or the tolerance is below round-off; returns `eps/2`
    /// and the round-off level of `y`.
    fn roundoff_test<S: OdeSystem + ?Sized>(&self, sys: &S) -> Result<(f64, f64), OdeError> {
        if self.h < FOURU * self.x.abs() {
            return Err(self.underflow(sys));
        }
        let p5eps = 0.5 * self.eps;
        // |y|/wt < 1/rtol: this test only guards against a tolerance below round-off, so it
        // takes the reciprocals the error sums use (no second division per component).
        let round = {
            let s: f64 = self
                .yy
                .iter()
                .zip(&self.inv_wt)
                .map(|(y, iw)| {
                    let r = y * iw;
                    r * r
                })
                .sum();
            TWOU * (self.nscale * s).sqrt()
        };
        if p5eps < round {
            let needed = 2.0 * round * (1.0 + FOURU);
            return Err(OdeError::ToleranceTooSmall {
                t: self.x,
                factor: needed / self.eps,
            });
        }
        Ok((p5eps, round))
    }

    /// Block 0, first step: evaluates the derivative, initialises the differences, order one,
    /// the starting step from the norm of the derivative, and the round-off control.
    fn first_step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        hist: &History,
        stats: &mut Stats,
        p5eps: f64,
        round: f64,
    ) -> Result<(), OdeError> {
        let (yy, yp) = (&self.yy, &mut self.yp);
        eval_rhs(sys, self.x, yy, yp, hist, stats)?;
        let c1 = self.col(1);
        let c2 = self.col(2);
        self.phi[c1].copy_from_slice(&self.yp);
        self.phi[c2].fill(0.0);
        let sum = self.wnorm(&self.yp);
        let mut absh = self.h;
        if self.eps < 16.0 * sum * self.h * self.h {
            absh = 0.25 * (self.eps / sum).sqrt();
        }
        self.h = absh.max(FOURU * self.x.abs());
        self.hold = 0.0;
        self.k = 1;
        self.kold = 0;
        self.start = false;
        self.phase1 = true;
        self.nornd = true;
        if p5eps <= 100.0 * round {
            self.nornd = false;
            let c15 = self.col(15);
            self.phi[c15].fill(0.0);
        }
        Ok(())
    }

    /// Block 2: changes phi to phi star and predicts the solution `p` and the differences.
    fn predict(&mut self, h: f64) {
        let n = self.n;
        let k = self.k;
        let kp1 = k + 1;
        let kp2 = k + 2;
        let nsp1 = self.ns + 1;
        // Change phi to phi star.
        for i in nsp1..=k {
            let b = self.beta[i];
            for v in &mut self.phi[i * n..(i + 1) * n] {
                *v *= b;
            }
        }
        // Predict solution and differences. (Element-wise loops over slices, so that they
        // vectorise; no reduction is reordered.)
        self.phi.copy_within(kp1 * n..(kp1 + 1) * n, kp2 * n);
        self.phi[kp1 * n..(kp1 + 1) * n].fill(0.0);
        self.p.fill(0.0);
        for j in 1..=k {
            let i = kp1 - j;
            let gi = self.g[i];
            let (lo, hi) = self.phi.split_at_mut((i + 1) * n);
            let phi_i = &mut lo[i * n..];
            let phi_ip1 = &hi[..n];
            for ((p, ph), pn) in self.p.iter_mut().zip(phi_i.iter_mut()).zip(phi_ip1) {
                *p += gi * *ph;
                *ph += pn;
            }
        }
        if self.nornd {
            for (p, y) in self.p.iter_mut().zip(&self.yy) {
                *p = y + h * *p;
            }
        } else {
            let (lo, hi) = self.phi.split_at_mut(16 * n);
            let phi15 = &lo[15 * n..];
            let phi16 = &mut hi[..n];
            for (((p, y), c15), c16) in self
                .p
                .iter_mut()
                .zip(&self.yy)
                .zip(phi15)
                .zip(phi16.iter_mut())
            {
                let tau = h * *p - c15;
                *p = y + tau;
                *c16 = (*p - y) - tau;
            }
        }
    }

    /// Block 2: advances x by `h` and evaluates the derivative at the prediction (x is put
    /// back if the evaluation fails); returns |h|.
    fn evaluate_prediction<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        hist: &History,
        stats: &mut Stats,
        h: f64,
    ) -> Result<f64, OdeError> {
        self.xold = self.x;
        self.x += h;
        let absh = h.abs();
        let (p, yp) = (&self.p, &mut self.yp);
        if let Err(e) = eval_rhs(sys, self.x, p, yp, hist, stats) {
            self.x = self.xold;
            return Err(e);
        }
        Ok(absh)
    }

    /// Block 2: the errors at orders k, k−1, k−2 and the test whether the order should be
    /// lowered; records the component with the largest error.
    fn estimate_errors(&mut self, absh: f64) -> Estimates {
        let n = self.n;
        let k = self.k;
        let kp1 = k + 1;
        // Errors at orders k, k−1, k−2.
        let (mut s_km2, mut s_km1, mut s_k) = (0.0f64, 0.0f64, 0.0f64);
        let mut worst = (0.0f64, 0usize);
        {
            // The same sums in the same order as one indexed loop, without bounds checks.
            let phi1 = &self.phi[n..2 * n];
            let phi_km1 = &self.phi[(k - 1) * n..k * n];
            let phi_k = &self.phi[k * n..(k + 1) * n];
            for (l, ((((&temp3, yp), c1), ckm1), ck)) in self
                .inv_wt
                .iter()
                .zip(&self.yp)
                .zip(phi1)
                .zip(phi_km1)
                .zip(phi_k)
                .enumerate()
            {
                let temp4 = yp - c1;
                if k >= 3 {
                    let e = (ckm1 + temp4) * temp3;
                    s_km2 += e * e;
                }
                if k >= 2 {
                    let e = (ck + temp4) * temp3;
                    s_km1 += e * e;
                }
                let e = temp4 * temp3;
                let e2 = e * e;
                s_k += e2;
                if e2 > worst.0 {
                    worst = (e2, l);
                }
            }
        }
        self.worst = worst.1;
        let sc = self.nscale;
        let mut erkm2 = 0.0;
        let mut erkm1 = 0.0;
        if k >= 3 {
            erkm2 = absh * self.sig[k - 1] * self.gstr[k - 2] * (sc * s_km2).sqrt();
        }
        if k >= 2 {
            erkm1 = absh * self.sig[k] * self.gstr[k - 1] * (sc * s_km1).sqrt();
        }
        let temp5 = absh * (sc * s_k).sqrt();
        let err = temp5 * (self.g[k] - self.g[kp1]);
        let erk = temp5 * self.sig[kp1] * self.gstr[k];
        let mut knew = k;
        // Test if the order should be lowered.
        if k >= 3 {
            if erkm1.max(erkm2) <= erk {
                knew = k - 1;
            }
        } else if k == 2 && erkm1 <= 0.5 * erk {
            knew = 1;
        }
        Estimates {
            absh,
            err,
            erk,
            erkm1,
            knew,
        }
    }

    /// Block 3: the step of size `h` failed (the `ifail`-th time). Restores x, phi, psi; on
    /// the third failure uses order one, thereafter the optimal step size.
    fn failed_step(&mut self, h: f64, est: &Estimates, p5eps: f64, ifail: u32) {
        let n = self.n;
        let k = self.k;
        let erk = est.erk;
        let mut knew = est.knew;
        self.phase1 = false;
        self.x = self.xold;
        for i in 1..=k {
            let temp1 = 1.0 / self.beta[i];
            let (lo, hi) = self.phi.split_at_mut((i + 1) * n);
            let phi_i = &mut lo[i * n..];
            let phi_ip1 = &hi[..n];
            for l in 0..n {
                phi_i[l] = temp1 * (phi_i[l] - phi_ip1[l]);
            }
        }
        for i in 2..=k {
            self.psi[i - 1] = self.psi[i] - h;
        }
        let mut temp2 = 0.5;
        if ifail > 3 && p5eps < 0.25 * erk {
            temp2 = (p5eps / erk).sqrt();
        }
        if ifail >= 3 {
            knew = 1;
        }
        self.h = temp2 * h;
        self.k = knew;
    }

    /// Block 4: corrects the prediction, `y = p + temp1 · (y' − phi(·, 1))` (with the
    /// round-off correction when it is on).
    fn correct(&mut self, temp1: f64) {
        let n = self.n;
        if self.nornd {
            let phi1 = &self.phi[n..2 * n];
            for (((y, p), yp), c1) in self.yy.iter_mut().zip(&self.p).zip(&self.yp).zip(phi1) {
                *y = p + temp1 * (yp - c1);
            }
        } else {
            let (lo, hi) = self.phi.split_at_mut(15 * n);
            let phi1 = &lo[n..2 * n];
            let (phi15, rest) = hi.split_at_mut(n);
            let phi16 = &rest[..n];
            for (((((y, p), yp), c1), c15), c16) in self
                .yy
                .iter_mut()
                .zip(&self.p)
                .zip(&self.yp)
                .zip(phi1)
                .zip(phi15.iter_mut())
                .zip(phi16)
            {
                let rho = temp1 * (yp - c1) - c16;
                *y = p + rho;
                *c15 = (*y - p) - rho;
            }
        }
    }

    /// Block 4: updates the differences phi for the next step from the corrected derivative.
    fn update_differences(&mut self, k: usize) {
        let n = self.n;
        let kp1 = k + 1;
        {
            let (lo, hi) = self.phi.split_at_mut(kp1 * n);
            let phi1 = &lo[n..2 * n];
            let (phi_kp1, rest) = hi.split_at_mut(n);
            let phi_kp2 = &mut rest[..n];
            for (((yp, c1), ckp1), ckp2) in self
                .yp
                .iter()
                .zip(phi1)
                .zip(phi_kp1.iter_mut())
                .zip(phi_kp2.iter_mut())
            {
                let d = yp - c1;
                *ckp1 = d;
                *ckp2 = d - *ckp2;
            }
        }
        for i in 1..=k {
            let (lo, hi) = self.phi.split_at_mut(kp1 * n);
            let phi_i = &mut lo[i * n..(i + 1) * n];
            let phi_kp1 = &hi[..n];
            for (a, b) in phi_i.iter_mut().zip(phi_kp1) {
                *a += b;
            }
        }
    }

    /// Block 4: the order for the next step (raise, lower or keep the step's order `k`);
    /// returns the error estimate at the new order.
    fn select_order(&mut self, k: usize, est: &Estimates) -> f64 {
        let kp1 = k + 1;
        let kp2 = k + 2;
        let (absh, mut erk, erkm1, knew) = (est.absh, est.erk, est.erkm1, est.knew);
        // Estimate the error at order k+1 unless in phase 1 (always raise), already decided to
        // lower, or the step size was not constant for k+1 steps (estimate unreliable).
        if knew == k - 1 || k == MAX_ORDER {
            self.phase1 = false;
        }
        enum Choice {
            Raise(f64),
            Lower,
            Keep,
        }
        let choice = if self.phase1 {
            Choice::Raise(0.0)
        } else if knew == k - 1 {
            Choice::Lower
        } else if kp1 > self.ns {
            Choice::Keep
        } else {
            let c = self.col(kp2);
            let erkp1 = absh * self.gstr[kp1] * self.wnorm(&self.phi[c]);
            if k == 1 {
                if erkp1 >= 0.5 * erk {
                    Choice::Keep
                } else {
                    Choice::Raise(erkp1)
                }
            } else if erkm1 <= erk.min(erkp1) {
                Choice::Lower
            } else if erkp1 >= erk || k == MAX_ORDER {
                Choice::Keep
            } else {
                Choice::Raise(erkp1)
            }
        };
        match choice {
            Choice::Raise(e) => {
                self.k = kp1;
                erk = e;
            }
            Choice::Lower => {
                self.k = k - 1;
                erk = erkm1;
            }
            Choice::Keep => {}
        }
        erk
    }

    /// Block 4: step size for the next step: double if the error at the new order allows
    /// (erk · 2^(k+1) ≤ eps/2), keep if erk ≤ eps/2, else reduce by (eps/2/erk)^(1/(k+1))
    /// within [0.5, 0.9].
    fn next_step_size(&self, h: f64, absh: f64, erk: f64, p5eps: f64) -> f64 {
        let mut hnew = h + h;
        if !self.phase1 && p5eps < erk * 2f64.powi(self.k as i32 + 1) {
            hnew = h;
            if p5eps < erk {
                let r = (p5eps / erk).powf(1.0 / (self.k + 1) as f64);
                hnew = absh * r.clamp(0.5, 0.9);
                hnew = hnew.max(FOURU * self.x.abs());
            }
        }
        hnew
    }

    /// DE: stiffness test. Steps held at h_max are not counted: their order is low because
    /// the step is smaller than accuracy requires, not because stability limits it (DE has
    /// no maximum step; with the paper's 1 ms the test would fire on any smooth problem).
    fn stiffness_test(&mut self, capped: bool, stats: &mut Stats) {
        if !capped {
            self.kle4 += 1;
        }
        if self.kold > 4 {
            self.kle4 = 0;
        }
        if self.kle4 >= STIFF_STEPS {
            stats.stiffness_warnings += 1;
            self.kle4 = 0;
        }
    }
}
