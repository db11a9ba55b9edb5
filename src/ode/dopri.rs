//! Dormand–Prince 5(4) (Dormand & Prince 1980; Hairer, Nørsett & Wanner, *Solving Ordinary
//! Differential Equations I*, 2nd ed., Sect. II.4–II.6 and the code DOPRI5), the independent
//! reference for the Adams integrator.
//!
//! This file owns the method: the 7-stage FSAL tableau, the error estimate of the embedded
//! order-4 solution (local extrapolation: the order-5 solution is kept), Hairer's PI step-size
//! control (β = 0.04, safety 0.9, step ratio in [0.2, 10]), Hairer's starting-step heuristic
//! (HINIT), and the order-4 continuous extension (CONTD5) used for dense output, events and the
//! history. Events, time events and restarts are the driver's; after a restart the FSAL stage is
//! discarded and f is evaluated afresh, because the derivative may jump at an event.

use super::driver::{Driver, Method, impl_integrator, slack};
use super::history::{History, SegmentKind};
use super::{
    OdeError, OdeOptions, OdeSystem, Stats, StepInfo, component_name, eval_rhs, first_non_finite,
};

// Butcher tableau (Dormand & Prince 1980; HNW I, Table 5.2).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error coefficients b5 − b4.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output (Hairer's CONTD5).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

// Step-size control (DOPRI5 defaults).
const BETA: f64 = 0.04;
const EXPO1: f64 = 0.2 - BETA * 0.75;
const SAFE: f64 = 0.9;
/// 1/fac1 and 1/fac2 with fac1 = 0.2, fac2 = 10: the new step lies in [0.2 h, 10 h].
const FACC1: f64 = 5.0;
const FACC2: f64 = 0.1;
/// Rejections of one step after which it is given up (each shrinks h by ≥ 1/FACC1·SAFE...).
const MAX_FAILURES: u32 = 200;

/// Weights of `rcont1..rcont5` at `theta = (t − t0)/h`:
/// `y = r1 + θ(r2 + θ'(r3 + θ(r4 + θ' r5)))`, `θ' = 1 − θ`.
#[inline]
pub(crate) fn contd5_weights(theta: f64) -> [f64; 5] {
    let t1 = 1.0 - theta;
    let tt = theta * t1;
    [1.0, theta, tt, theta * tt, tt * tt]
}

/// Dormand–Prince 5(4) with dense output and the same events, time events, hard stops and
/// history as [`Adams`](super::Adams).
#[derive(Debug)]
pub struct DormandPrince {
    d: Driver<DopriCore>,
}

impl DormandPrince {
    /// An integrator for systems of dimension `dim`.
    pub fn new(dim: usize, options: OdeOptions) -> Result<Self, OdeError> {
        let (rtol, atol) = options.validate(dim)?;
        let core = DopriCore::new(dim, rtol, atol, &options);
        Ok(DormandPrince {
            d: Driver::new(core, &options),
        })
    }
}

impl_integrator!(DormandPrince);

#[derive(Debug)]
pub(crate) struct DopriCore {
    n: usize,
    rtol: Vec<f64>,
    atol: Vec<f64>,
    nscale: f64,
    h_max: f64,
    h_init: Option<f64>,
    x: f64,
    xold: f64,
    h: f64,
    hlast: f64,
    y: Vec<f64>,
    y1: Vec<f64>,
    ysti: Vec<f64>,
    k: [Vec<f64>; 7],
    rcont: Vec<f64>,
    facold: f64,
    reject: bool,
    start: bool,
    stepped: bool,
    last: StepInfo,
    worst: usize,
}

impl DopriCore {
    fn new(n: usize, rtol: Vec<f64>, atol: Vec<f64>, opts: &OdeOptions) -> Self {
        DopriCore {
            n,
            rtol,
            atol,
            nscale: opts.norm.sum_scale(n),
            h_max: opts.h_max,
            h_init: opts.h_init,
            x: 0.0,
            xold: 0.0,
            h: 0.0,
            hlast: 0.0,
            y: vec![0.0; n],
            y1: vec![0.0; n],
            ysti: vec![0.0; n],
            k: std::array::from_fn(|_| vec![0.0; n]),
            rcont: vec![0.0; 5 * n],
            facold: 1e-4,
            reject: false,
            start: true,
            stepped: false,
            last: StepInfo::default(),
            worst: 0,
        }
    }

    /// Hairer's HINIT for order 5 (one extra f-evaluation).
    fn hinit<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        hist: &History,
        dist: f64,
        stats: &mut Stats,
    ) -> Result<f64, OdeError> {
        let n = self.n;
        let (mut dnf, mut dny) = (0.0, 0.0);
        for l in 0..n {
            let sk = self.atol[l] + self.rtol[l] * self.y[l].abs();
            dnf += (self.k[0][l] / sk).powi(2);
            dny += (self.y[l] / sk).powi(2);
        }
        dnf *= self.nscale;
        dny *= self.nscale;
        let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
            1e-6
        } else {
            (dny / dnf).sqrt() * 0.01
        };
        h = h.min(self.h_max).min(dist);
        for l in 0..n {
            self.ysti[l] = self.y[l] + h * self.k[0][l];
        }
        let [k1, k2, ..] = &mut self.k;
        eval_rhs(sys, self.x + h, &self.ysti, k2, hist, stats)?;
        let mut der2 = 0.0;
        for l in 0..n {
            let sk = self.atol[l] + self.rtol[l] * self.y[l].abs();
            der2 += ((k2[l] - k1[l]) / sk).powi(2);
        }
        let der2 = (self.nscale * der2).sqrt() / h;
        let der12 = der2.max(dnf.sqrt());
        let h1 = if der12 <= 1e-15 {
            (h * 1e-3).max(1e-6)
        } else {
            (0.01 / der12).powf(0.2)
        };
        Ok((100.0 * h).min(h1).min(self.h_max).min(dist))
    }
}

/// One step of Dormand–Prince 5(4), part by part.
impl DopriCore {
    /// The first step after a (re)start: f at the start point, the initial step size (given,
    /// or Hairer's HINIT) and the step-size controller's memory.
    fn first_step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        hist: &History,
        dist: f64,
        stats: &mut Stats,
    ) -> Result<(), OdeError> {
        let [k1, ..] = &mut self.k;
        eval_rhs(sys, self.x, &self.y, k1, hist, stats)?;
        self.h = match self.h_init {
            Some(h) => h,
            None => self.hinit(sys, hist, dist, stats)?,
        };
        self.facold = 1e-4;
        self.reject = false;
        self.start = false;
        Ok(())
    }

    /// Stages 2–7 of a step of size `h` ending at `xph`: k2..k6, the fifth-order solution
    /// `y1` (checked to be finite), and k7 = f(xph, y1).
    fn stages<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        hist: &History,
        stats: &mut Stats,
        h: f64,
        xph: f64,
    ) -> Result<(), OdeError> {
        let n = self.n;
        let x = self.x;
        let [k1, k2, k3, k4, k5, k6, k7] = &mut self.k;
        let (y, ys) = (&self.y, &mut self.ysti);
        for l in 0..n {
            ys[l] = y[l] + h * A21 * k1[l];
        }
        eval_rhs(sys, x + C2 * h, ys, k2, hist, stats)?;
        for l in 0..n {
            ys[l] = y[l] + h * (A31 * k1[l] + A32 * k2[l]);
        }
        eval_rhs(sys, x + C3 * h, ys, k3, hist, stats)?;
        for l in 0..n {
            ys[l] = y[l] + h * (A41 * k1[l] + A42 * k2[l] + A43 * k3[l]);
        }
        eval_rhs(sys, x + C4 * h, ys, k4, hist, stats)?;
        for l in 0..n {
            ys[l] = y[l] + h * (A51 * k1[l] + A52 * k2[l] + A53 * k3[l] + A54 * k4[l]);
        }
        eval_rhs(sys, x + C5 * h, ys, k5, hist, stats)?;
        for l in 0..n {
            ys[l] =
                y[l] + h * (A61 * k1[l] + A62 * k2[l] + A63 * k3[l] + A64 * k4[l] + A65 * k5[l]);
        }
        eval_rhs(sys, xph, ys, k6, hist, stats)?;
        let y1 = &mut self.y1;
        for l in 0..n {
            y1[l] =
                y[l] + h * (A71 * k1[l] + A73 * k3[l] + A74 * k4[l] + A75 * k5[l] + A76 * k6[l]);
        }
        if let Some(i) = first_non_finite(y1) {
            return Err(OdeError::NonFiniteState {
                t: xph,
                component: i,
                name: component_name(sys, i),
                value: y1[i],
            });
        }
        eval_rhs(sys, xph, y1, k7, hist, stats)?;
        Ok(())
    }

    /// The scaled norm of the embedded error estimate of a step of size `h`; records the
    /// component with the largest error.
    fn error_norm(&mut self, h: f64) -> f64 {
        let n = self.n;
        let [k1, _, k3, k4, k5, k6, k7] = &self.k;
        let (y, y1) = (&self.y, &self.y1);
        let mut s = 0.0;
        let mut worst = (0.0f64, 0usize);
        for l in 0..n {
            let e =
                h * (E1 * k1[l] + E3 * k3[l] + E4 * k4[l] + E5 * k5[l] + E6 * k6[l] + E7 * k7[l]);
            let sk = self.atol[l] + self.rtol[l] * y[l].abs().max(y1[l].abs());
            let r = (e / sk).powi(2);
            s += r;
            if r > worst.0 {
                worst = (r, l);
            }
        }
        self.worst = worst.1;
        (self.nscale * s).sqrt()
    }

    /// Accepts the step from `x` to `xph` of size `h` with error `err` (`fac11 = err^EXPO1`):
    /// Lund stabilisation (PI control) of the next step size, the dense output, FSAL.
    fn accept(&mut self, h: f64, x: f64, xph: f64, err: f64, fac11: f64, stats: &mut Stats) {
        let n = self.n;
        let fac = (fac11 / self.facold.powf(BETA) / SAFE).clamp(FACC2, FACC1);
        let mut hnew = h / fac;
        self.facold = err.max(1e-4);
        let [k1, _, k3, k4, k5, k6, k7] = &mut self.k;
        let (y, y1) = (&self.y, &self.y1);
        let (r1, rest) = self.rcont.split_at_mut(n);
        let (r2, rest) = rest.split_at_mut(n);
        let (r3, rest) = rest.split_at_mut(n);
        let (r4, r5) = rest.split_at_mut(n);
        for l in 0..n {
            let ydiff = y1[l] - y[l];
            let bspl = h * k1[l] - ydiff;
            r1[l] = y[l];
            r2[l] = ydiff;
            r3[l] = bspl;
            r4[l] = ydiff - h * k7[l] - bspl;
            r5[l] =
                h * (D1 * k1[l] + D3 * k3[l] + D4 * k4[l] + D5 * k5[l] + D6 * k6[l] + D7 * k7[l]);
        }
        std::mem::swap(k1, k7);
        std::mem::swap(&mut self.y, &mut self.y1);
        self.xold = x;
        self.x = xph;
        self.hlast = h;
        if self.reject {
            hnew = hnew.min(h);
        }
        self.reject = false;
        self.h = hnew.min(self.h_max);
        self.last = StepInfo {
            t_start: x,
            t_end: xph,
            order: 5,
            error_estimate: err,
        };
        stats.steps += 1;
        stats.order_histogram[4] += 1;
        self.stepped = true;
    }
}

impl Method for DopriCore {
    const HISTORY_COLUMNS: usize = 5;

    fn dim(&self) -> usize {
        self.n
    }

    fn restart(&mut self, t: f64, y: &[f64]) {
        self.x = t;
        self.xold = t;
        self.y.copy_from_slice(y);
        self.start = true;
        self.stepped = false;
    }

    fn rhs_changed<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        hist: &History,
        stats: &mut Stats,
    ) -> Result<(), OdeError> {
        // k1 holds f at the step's end from before the change (first same as last).
        if !self.start {
            let [k1, ..] = &mut self.k;
            eval_rhs(sys, self.x, &self.y, k1, hist, stats)?;
        }
        Ok(())
    }

    fn step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        hist: &History,
        t_limit: f64,
        stats: &mut Stats,
    ) -> Result<(), OdeError> {
        let dist = t_limit - self.x;
        if self.start {
            self.first_step(sys, hist, dist, stats)?;
        }
        let mut fails = 0u32;
        loop {
            let h = self.h.min(self.h_max).min(dist);
            let clipped = h == dist;
            if h < slack(self.x) || fails >= MAX_FAILURES {
                return Err(OdeError::StepSizeUnderflow {
                    t: self.x,
                    h,
                    component: self.worst,
                    name: component_name(sys, self.worst),
                });
            }
            let x = self.x;
            let xph = if clipped { t_limit } else { x + h };
            self.stages(sys, hist, stats, h, xph)?;
            let err = self.error_norm(h);
            let fac11 = err.powf(EXPO1);
            if err <= 1.0 {
                self.accept(h, x, xph, err, fac11, stats);
                return Ok(());
            }
            // Rejected.
            self.h = h / FACC1.min(fac11 / SAFE);
            self.reject = true;
            stats.rejected += 1;
            fails += 1;
        }
    }

    fn t(&self) -> f64 {
        self.x
    }

    fn t_prev(&self) -> f64 {
        if self.stepped { self.xold } else { self.x }
    }

    fn y(&self) -> &[f64] {
        &self.y
    }

    fn interpolate(&self, t: f64, out: &mut [f64]) {
        if !self.stepped {
            out.copy_from_slice(&self.y);
            return;
        }
        let n = self.n;
        let w = contd5_weights((t - self.xold) / self.hlast);
        let r = &self.rcont;
        for (l, o) in out.iter_mut().enumerate() {
            *o = r[l]
                + w[1] * r[n + l]
                + w[2] * r[2 * n + l]
                + w[3] * r[3 * n + l]
                + w[4] * r[4 * n + l];
        }
    }

    fn last_step(&self) -> StepInfo {
        self.last
    }

    fn store(&self, hist: &mut History) {
        let kind = SegmentKind::Dopri {
            t0: self.xold,
            h: self.hlast,
        };
        if let Some(block) = hist.push(self.xold, self.x, kind) {
            block.copy_from_slice(&self.rcont);
        }
    }

    fn worst_component(&self) -> usize {
        self.worst
    }
}
