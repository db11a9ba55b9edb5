//! Event location: sign changes of the system's event functions inside an accepted step,
//! located on the step's dense output by a bracketing Illinois root finder.
//!
//! After every accepted step `[t0, t1]` the event functions are evaluated at the step's end
//! (on the accepted state) and compared with their values at the start (kept from the previous
//! step, or evaluated at the last restart). With [`OdeOptions::event_samples`] `= m > 1` they
//! are also evaluated on the interpolant at `m − 1` interior points, so that two crossings of
//! one function inside a step are not missed as long as they are in different sub-intervals;
//! the first sub-interval with a crossing is searched.
//!
//! The search is a joint Illinois iteration for all functions at once (the idea of Hiebert &
//! Shampine's ROOTS used in LSODAR): the bracket `[t_lo, t_hi]` always contains a crossing of
//! at least one function and none of any function in `[t0, t_lo]`; each iteration takes the
//! earliest secant estimate over the functions crossing in the bracket, evaluates all functions
//! there on the interpolant, and keeps the half with the earliest crossing. The retained
//! endpoint's values are halved when the same side is kept twice (Illinois), the trial point is
//! kept at least `tol/4` inside the bracket, and a bisection is forced when four iterations did
//! not halve the bracket, so every five evaluations at least halve it and the iteration ends
//! after at most about `5·log2((t1 − t0)/tol)` evaluations (≈ 120 for a 1 ms step and the
//! default 1e-10 s; typically 3–6, as the secant converges superlinearly), and in any case
//! after [`OdeOptions::max_root_iterations`](super::OdeOptions::max_root_iterations). The event time is the bracket's late end `t_hi`
//! (within `tol` after the true root): there the sign has already changed, so the restarted
//! integration does not see the same crossing again. All functions that cross inside the final
//! bracket are reported as simultaneous.
//!
//! [`OdeOptions::event_samples`]: super::OdeOptions::event_samples

use super::{Direction, OdeError, OdeOptions, OdeSystem, Stats};

/// Preallocated state of the event search.
#[derive(Debug)]
pub(crate) struct EventLocator {
    n: usize,
    tol: f64,
    samples: usize,
    max_iter: usize,
    dirs: Vec<Direction>,
    /// Values at the start of the current step.
    g_left: Vec<f64>,
    g_a: Vec<f64>,
    g_b: Vec<f64>,
    g_m: Vec<f64>,
    y_tmp: Vec<f64>,
    /// Functions that cross inside the final bracket of the last search.
    pub(crate) triggered: Vec<bool>,
}

impl EventLocator {
    pub(crate) fn new(dim: usize, opts: &OdeOptions) -> Self {
        EventLocator {
            n: 0,
            tol: opts.event_tol,
            samples: opts.event_samples,
            max_iter: opts.max_root_iterations,
            dirs: Vec::new(),
            g_left: Vec::new(),
            g_a: Vec::new(),
            g_b: Vec::new(),
            g_m: Vec::new(),
            y_tmp: vec![0.0; dim],
            triggered: Vec::new(),
        }
    }

    /// Size the buffers for `n` event functions (allocates; called from `init` only).
    pub(crate) fn configure(&mut self, n: usize) {
        self.n = n;
        for v in [
            &mut self.g_left,
            &mut self.g_a,
            &mut self.g_b,
            &mut self.g_m,
        ] {
            v.clear();
            v.resize(n, 0.0);
        }
        self.dirs.clear();
        self.dirs.resize(n, Direction::Both);
        self.triggered.clear();
        self.triggered.resize(n, false);
    }

    /// Number of event functions.
    pub(crate) fn len(&self) -> usize {
        self.n
    }

    /// Evaluate the event functions and their directions at a (re)start point.
    pub(crate) fn reset<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &[f64],
        stats: &mut Stats,
    ) -> Result<(), OdeError> {
        if self.n == 0 {
            return Ok(());
        }
        for (i, d) in self.dirs.iter_mut().enumerate() {
            *d = sys.event_direction(i);
        }
        self.triggered.fill(false);
        eval_g(sys, t, y, &mut self.g_left, stats)
    }

    /// Search the accepted step `[t0, t1]` (state `y1` at `t1`, dense output `interp`) for the
    /// earliest crossing. Returns its time, with [`triggered`](Self::triggered) set, or `None`,
    /// in which case the values at `t1` become the left values of the next step.
    pub(crate) fn locate<S, F>(
        &mut self,
        sys: &mut S,
        t0: f64,
        t1: f64,
        y1: &[f64],
        interp: F,
        stats: &mut Stats,
    ) -> Result<Option<f64>, OdeError>
    where
        S: OdeSystem + ?Sized,
        F: Fn(f64, &mut [f64]),
    {
        if self.n == 0 {
            return Ok(None);
        }
        self.g_a.copy_from_slice(&self.g_left);
        let mut ta = t0;
        for j in 1..=self.samples {
            let tb = if j == self.samples {
                eval_g(sys, t1, y1, &mut self.g_b, stats)?;
                t1
            } else {
                let tb = t0 + (t1 - t0) * (j as f64 / self.samples as f64);
                interp(tb, &mut self.y_tmp);
                eval_g(sys, tb, &self.y_tmp, &mut self.g_b, stats)?;
                tb
            };
            if any_crossing(&self.dirs, &self.g_a, &self.g_b) {
                let te = self.refine(sys, ta, tb, &interp, stats)?;
                return Ok(Some(te));
            }
            std::mem::swap(&mut self.g_a, &mut self.g_b);
            ta = tb;
        }
        // g_a now holds the values at t1.
        std::mem::swap(&mut self.g_left, &mut self.g_a);
        Ok(None)
    }

    /// Joint Illinois iteration on `[t_lo, t_hi]` with values in `g_a` (lo) and `g_b` (hi).
    fn refine<S, F>(
        &mut self,
        sys: &mut S,
        mut t_lo: f64,
        mut t_hi: f64,
        interp: &F,
        stats: &mut Stats,
    ) -> Result<f64, OdeError>
    where
        S: OdeSystem + ?Sized,
        F: Fn(f64, &mut [f64]),
    {
        #[derive(PartialEq, Clone, Copy)]
        enum Side {
            None,
            Lo,
            Hi,
        }
        let tol = self.tol;
        // Illinois weights of the retained endpoints.
        let (mut s_lo, mut s_hi) = (1.0f64, 1.0f64);
        let mut last = Side::None;
        let mut width_ref = t_hi - t_lo;
        let mut bisect = false;
        let mut iter = 0usize;
        while t_hi - t_lo > tol && iter < self.max_iter {
            iter += 1;
            let w = t_hi - t_lo;
            let mut tm = if bisect {
                0.5 * (t_lo + t_hi)
            } else {
                // Earliest secant estimate among the functions crossing in the bracket.
                let mut best = t_hi;
                for i in 0..self.n {
                    if self.dirs[i].crosses(self.g_a[i], self.g_b[i]) {
                        let a = s_lo * self.g_a[i];
                        let b = s_hi * self.g_b[i];
                        let d = a - b;
                        let frac = if d != 0.0 { a / d } else { 0.5 };
                        let est = t_lo + w * frac.clamp(0.0, 1.0);
                        if est < best {
                            best = est;
                        }
                    }
                }
                best
            };
            // Keep the trial point inside: at least tol/4 (or w/4 if smaller) from either end, so
            // that both ends move and the bracket shrinks below tol.
            let margin = (0.25 * tol).min(0.25 * w);
            tm = tm.clamp(t_lo + margin, t_hi - margin);
            interp(tm, &mut self.y_tmp);
            eval_g(sys, tm, &self.y_tmp, &mut self.g_m, stats)?;
            if any_crossing(&self.dirs, &self.g_a, &self.g_m) {
                t_hi = tm;
                std::mem::swap(&mut self.g_b, &mut self.g_m);
                if last == Side::Hi {
                    s_lo *= 0.5;
                } else {
                    s_lo = 1.0;
                    s_hi = 1.0;
                }
                last = Side::Hi;
            } else {
                t_lo = tm;
                std::mem::swap(&mut self.g_a, &mut self.g_m);
                if last == Side::Lo {
                    s_hi *= 0.5;
                } else {
                    s_lo = 1.0;
                    s_hi = 1.0;
                }
                last = Side::Lo;
            }
            bisect = false;
            if iter.is_multiple_of(4) {
                if t_hi - t_lo > 0.5 * width_ref {
                    bisect = true;
                }
                width_ref = t_hi - t_lo;
            }
        }
        for i in 0..self.n {
            self.triggered[i] = self.dirs[i].crosses(self.g_a[i], self.g_b[i]);
        }
        Ok(t_hi)
    }
}

#[inline]
fn any_crossing(dirs: &[Direction], a: &[f64], b: &[f64]) -> bool {
    dirs.iter()
        .zip(a.iter().zip(b))
        .any(|(d, (&x, &y))| d.crosses(x, y))
}

fn eval_g<S: OdeSystem + ?Sized>(
    sys: &mut S,
    t: f64,
    y: &[f64],
    g: &mut [f64],
    stats: &mut Stats,
) -> Result<(), OdeError> {
    sys.events(t, y, g);
    stats.g_evals += 1;
    match g.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(OdeError::NonFiniteEvent { t, index }),
        None => Ok(()),
    }
}
