//! The Shampine–Gordon variable-order, variable-step Adams method (S&G 1975, *Computer
//! Solution of Ordinary Differential Equations*, chapters 5–7; netlib `ode`: DE, STEP, INTRP).
//!
//! This module owns the method: one step of STEP with its four blocks, the driver-side parts of
//! DE that belong to a step (error weights, step limits, the stiffness counter), and INTRP.
//! This file holds the integrator, its state and INTRP; `coefficients.rs` holds block 1 and
//! the coefficient tables, `step.rs` the other blocks of a step.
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

mod coefficients;
mod step;

use coefficients::gstr_table;
pub(crate) use coefficients::intrp_coefficients;

use super::driver::{Method, impl_integrator};
use super::history::{History, SegmentKind};
use super::{MAX_ORDER, OdeError, OdeOptions, OdeSystem, Stats, StepInfo, component_name};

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
        self.take_step(sys, hist, t_limit, stats)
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
