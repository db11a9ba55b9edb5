//! The Shampine–Gordon variable-order, variable-step Adams method (S&G 1975, *Computer
//! Solution of Ordinary Differential Equations*, chapters 5–7; netlib `ode`: DE, STEP, INTRP).
//!
//! This file owns the method: one step of STEP with its four blocks, the driver-side parts of
//! DE that belong to a step (error weights, step limits, the stiffness counter), and INTRP.
//! Arrays are indexed from 1 as in S&G so that the recurrences can be checked against the book:
//! `phi(l, i)` is `phi[i*n + l]`, `psi(i)` is `psi[i]`.
//!
//! The formulas:
//! - *modified divided differences* `phi(·, i)`, `i = 1..=k+1`, of the derivative at the past
//!   points `x_n, x_{n−1}, …` with spacings `psi(i) = x_{n+1} − x_{n+1−i}`;
//! - *coefficients* `alpha, beta, sigma, g` of the variable-step Adams formulas from the
//!   recurrences of STEP, block 1, recomputed only for the components that change when the
//!   step was held constant for `ns` steps;
//! - *PECE with local extrapolation*: predictor of order k, corrector of order k+1; the error
//!   is estimated for the order-k corrector, but the order-k+1 value is kept (block 2 and 4);
//! - *error per unit step in a generalised sense*: the test `err ≤ eps` bounds the estimated
//!   local error of the order-k formula, which is h times the error per unit step of the value
//!   that is kept;
//! - *order selection* from the estimates `erkm2, erkm1, erk, erkp1` of the errors at orders
//!   k−2..k+1 as if the step had been constant (block 2 and 4), *step doubling* when the
//!   error at the new order allows it and halving on failure (block 3 and 4), and the *phase 1*
//!   start that raises the order by one and doubles the step after every step until the first
//!   failure or the first lowering;
//! - *starting step* from the norm of the derivative (block 0);
//! - INTRP: the interpolating polynomial of the last step, valid on `[x − h, x]`.

use super::driver::{Method, impl_integrator};
use super::history::{History, SegmentKind};
use super::{
    MAX_ORDER, OdeError, OdeOptions, OdeSystem, Stats, StepInfo, component_name, eval_rhs,
    first_non_finite,
};

/// Consecutive failed attempts of one step after which the step is given up (S&G STEP has no
/// cap; it stops only when h underflows, which from h = 1 takes ~55 halvings at |x| ≈ 1, but
/// thousands at x = 0 where the underflow bound 4·eps·|x| vanishes).
const MAX_FAILURES: u32 = 200;

/// Consecutive steps at order ≤ 4 after which DE declares the problem possibly stiff.
const STIFF_STEPS: u32 = 50;

/// S&G's unit round-off `u` (half the machine epsilon), `2u` and `4u`.
const U: f64 = f64::EPSILON / 2.0;
const TWOU: f64 = 2.0 * U;
const FOURU: f64 = 2.0 * TWOU;

/// The Shampine–Gordon Adams integrator (orders 1–12, PECE with local extrapolation, dense
/// output by INTRP), with events, time events, hard stops and a history of past steps.
///
/// The workspace is allocated in [`new`](Adams::new) (and the event buffers in
/// [`init`](super::Integrator::init)); stepping allocates nothing.
#[derive(Debug)]
pub struct Adams {
    d: super::driver::Driver<AdamsCore>,
}

impl Adams {
    /// An integrator for systems of dimension `dim`.
    pub fn new(dim: usize, options: OdeOptions) -> Result<Self, OdeError> {
        let (rtol, atol) = options.validate(dim)?;
        let core = AdamsCore::new(dim, rtol, atol, &options);
        Ok(Adams {
            d: super::driver::Driver::new(core, &options),
        })
    }

    /// Order that will be tried in the next step.
    #[must_use]
    pub fn next_order(&self) -> usize {
        self.d.m.k
    }

    /// Step size that will be tried in the next step (before limits).
    #[must_use]
    pub fn next_step_size(&self) -> f64 {
        self.d.m.h
    }
}

impl_integrator!(Adams);

/// |γ*_i|, the error constants of the Adams–Moulton formulas (S&G's `gstr`, there given to
/// three digits): γ*_0 = 1, Σ_{i=0..j} γ*_i / (j + 1 − i) = 0 for j ≥ 1. Index 1..=13.
fn gstr_table() -> [f64; MAX_ORDER + 2] {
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

/// State of STEP and the per-step part of DE.
#[derive(Debug)]
pub(crate) struct AdamsCore {
    n: usize,
    rtol: Vec<f64>,
    atol: Vec<f64>,
    /// 1 (Euclidean, S&G) or 1/n (RMS), applied to sums of squares.
    nscale: f64,
    h_max: f64,
    h_init: Option<f64>,

    /// End of the last step (S&G `x`), its state (`yy`, DE's work copy of y) and derivative.
    x: f64,
    xold: f64,
    yy: Vec<f64>,
    yp: Vec<f64>,
    p: Vec<f64>,
    wt: Vec<f64>,
    /// 1/wt, formed once per step for the error sums and the round-off test.
    inv_wt: Vec<f64>,
    /// phi(l, i) at `i*n + l`, i = 1..=16 (15 and 16 hold the round-off corrections).
    phi: Vec<f64>,
    /// Step size for the next attempt and of the last successful step.
    h: f64,
    hold: f64,
    /// Error tolerance of STEP; the weights carry rtol/atol, so this is 1 unless raised.
    eps: f64,
    k: usize,
    kold: usize,
    ns: usize,
    start: bool,
    phase1: bool,
    nornd: bool,
    psi: [f64; MAX_ORDER + 1],
    alpha: [f64; MAX_ORDER + 1],
    beta: [f64; MAX_ORDER + 1],
    sig: [f64; MAX_ORDER + 2],
    v: [f64; MAX_ORDER + 2],
    w: [f64; MAX_ORDER + 2],
    g: [f64; MAX_ORDER + 2],
    gstr: [f64; MAX_ORDER + 2],
    /// DE's counter of consecutive steps at order ≤ 4.
    kle4: u32,
    /// Whether a step was taken since the last restart (INTRP data valid).
    stepped: bool,
    last: StepInfo,
    worst: usize,
}

impl AdamsCore {
    fn new(n: usize, rtol: Vec<f64>, atol: Vec<f64>, opts: &OdeOptions) -> Self {
        AdamsCore {
            n,
            rtol,
            atol,
            nscale: opts.norm.sum_scale(n),
            h_max: opts.h_max,
            h_init: opts.h_init,
            x: 0.0,
            xold: 0.0,
            yy: vec![0.0; n],
            yp: vec![0.0; n],
            p: vec![0.0; n],
            wt: vec![1.0; n],
            inv_wt: vec![1.0; n],
            phi: vec![0.0; 17 * n],
            h: 0.0,
            hold: 0.0,
            eps: 1.0,
            k: 1,
            kold: 0,
            ns: 0,
            start: true,
            phase1: true,
            nornd: true,
            psi: [0.0; MAX_ORDER + 1],
            alpha: [0.0; MAX_ORDER + 1],
            beta: [0.0; MAX_ORDER + 1],
            sig: [0.0; MAX_ORDER + 2],
            v: [0.0; MAX_ORDER + 2],
            w: [0.0; MAX_ORDER + 2],
            g: [0.0; MAX_ORDER + 2],
            gstr: gstr_table(),
            kle4: 0,
            stepped: false,
            last: StepInfo::default(),
            worst: 0,
        }
    }

    #[inline]
    fn col(&self, i: usize) -> std::ops::Range<usize> {
        i * self.n..(i + 1) * self.n
    }

    /// STEP block 1: coefficients for the current `k`, `h`.
    fn coefficients(&mut self) {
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

    /// Weighted norm: sqrt(nscale · Σ (v_l / wt_l)²).
    #[inline]
    fn wnorm(&self, v: &[f64]) -> f64 {
        let s: f64 = v
            .iter()
            .zip(&self.wt)
            .map(|(x, w)| {
                let r = x / w;
                r * r
            })
            .sum();
        (self.nscale * s).sqrt()
    }
}

impl Method for AdamsCore {
    const HISTORY_COLUMNS: usize = MAX_ORDER + 2;

    fn dim(&self) -> usize {
        self.n
    }

    fn restart(&mut self, t: f64, y: &[f64]) {
        self.x = t;
        self.xold = t;
        self.yy.copy_from_slice(y);
        self.start = true;
        self.stepped = false;
        self.kle4 = 0;
        self.k = 1;
        self.kold = 0;
    }

    fn step<S: OdeSystem + ?Sized>(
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

    fn t(&self) -> f64 {
        self.x
    }

    fn t_prev(&self) -> f64 {
        if self.stepped { self.xold } else { self.x }
    }

    fn y(&self) -> &[f64] {
        &self.yy
    }

    fn interpolate(&self, t: f64, out: &mut [f64]) {
        if !self.stepped {
            out.copy_from_slice(&self.yy);
            return;
        }
        // INTRP.
        let n = self.n;
        let hi = t - self.x;
        let mut g = [0.0; MAX_ORDER + 2];
        let ki = intrp_coefficients(hi, self.kold, &self.psi, &mut g);
        out.fill(0.0);
        for j in (1..=ki).rev() {
            let gj = g[j];
            for (o, &ph) in out.iter_mut().zip(&self.phi[j * n..(j + 1) * n]) {
                *o += gj * ph;
            }
        }
        for (o, &y) in out.iter_mut().zip(&self.yy) {
            *o = y + hi * *o;
        }
    }

    fn last_step(&self) -> StepInfo {
        self.last
    }

    fn store(&self, hist: &mut History) {
        let n = self.n;
        let kind = SegmentKind::Adams {
            x: self.x,
            kold: self.kold,
            psi: self.psi,
        };
        if let Some(block) = hist.push(self.xold, self.x, kind) {
            block[..n].copy_from_slice(&self.yy);
            let cols = self.kold + 1;
            block[n..(cols + 1) * n].copy_from_slice(&self.phi[n..(cols + 1) * n]);
        }
    }

    fn worst_component(&self) -> usize {
        self.worst
    }
}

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

/// One step of STEP, block by block (the order of S&G's code; each helper does one block or
/// one part of a block).
impl AdamsCore {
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

impl AdamsCore {
    fn underflow<S: OdeSystem + ?Sized>(&self, sys: &S) -> OdeError {
        OdeError::StepSizeUnderflow {
            t: self.x,
            h: self.h,
            component: self.worst,
            name: component_name(sys, self.worst),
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
