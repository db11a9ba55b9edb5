//! The bounded history of past steps' interpolants, for delayed reads y(t − δ).
//!
//! After every accepted step the integrator copies the data of the step's interpolant into a
//! preallocated ring buffer: for Adams the end point and the modified divided differences used
//! by INTRP (S&G 1975), for Dormand–Prince the five coefficient vectors of Hairer's continuous
//! extension. A read at time `t` finds the step covering `t` by binary search and evaluates its
//! polynomial, so delayed signals have the accuracy of the dense output. Nothing allocates after
//! construction.
//!
//! Conventions:
//! - before the initial time the state is taken as constant, y(t) = y(t0) (constant initial
//!   function, as usual for delay equations);
//! - after the end of the last stored step the last step's polynomial is extrapolated. This
//!   serves delays shorter than the step being taken; it is accurate for Adams (whose
//!   polynomial spans several steps) but poor for Dormand–Prince's one-step extension, so keep
//!   `h_max ≤ δ_min` (the paper's 1 ms does this for delays ≥ 1 ms); for δ = 0 read `y`
//!   directly;
//! - a read older than the oldest retained step returns the oldest value and is reported by
//!   the integrator as [`OdeError::HistoryUnderrun`](super::OdeError::HistoryUnderrun) after the
//!   step.

use std::cell::Cell;

use super::MAX_ORDER;
use super::adams::intrp_coefficients;
use super::dopri::contd5_weights;

/// Polynomial representation of one stored step.
#[derive(Clone, Copy, Debug)]
pub(crate) enum SegmentKind {
    /// S&G INTRP data: expansion point `x`, order `kold`, `psi(1..=kold)`; the data block holds
    /// y(x) in column 0 and `phi(·, 1..=kold+1)` in columns 1..
    Adams {
        x: f64,
        kold: usize,
        psi: [f64; MAX_ORDER + 1],
    },
    /// Dormand–Prince continuous extension on `[t0, t0 + h]`; the data block holds the five
    /// coefficient vectors `rcont1..rcont5`.
    Dopri { t0: f64, h: f64 },
}

#[derive(Clone, Copy, Debug)]
struct Segment {
    t_lo: f64,
    t_hi: f64,
    kind: SegmentKind,
}

/// Read access to the state at past times, owned by the integrator and passed to
/// [`OdeSystem::rhs`](super::OdeSystem::rhs).
#[derive(Debug)]
pub struct History {
    dim: usize,
    stride: usize,
    cap: usize,
    data: Vec<f64>,
    segs: Vec<Segment>,
    /// Ring index of the oldest segment.
    head: usize,
    len: usize,
    t_init: f64,
    y_init: Vec<f64>,
    /// Earliest out-of-range read since the flag was last taken (interior mutability because
    /// reads happen through `&History` inside the right-hand side).
    underrun: Cell<Option<f64>>,
}

impl History {
    /// `cap` steps of `columns` vectors of length `dim` each.
    pub(crate) fn new(dim: usize, cap: usize, columns: usize) -> Self {
        let stride = dim * columns;
        let dummy = Segment {
            t_lo: 0.0,
            t_hi: 0.0,
            kind: SegmentKind::Dopri { t0: 0.0, h: 1.0 },
        };
        History {
            dim,
            stride,
            cap,
            data: vec![0.0; cap * stride],
            segs: vec![dummy; cap],
            head: 0,
            len: 0,
            t_init: 0.0,
            y_init: vec![0.0; dim],
            underrun: Cell::new(None),
        }
    }

    /// Forget all steps and set the initial point.
    pub(crate) fn reset(&mut self, t0: f64, y0: &[f64]) {
        self.head = 0;
        self.len = 0;
        self.t_init = t0;
        self.y_init.copy_from_slice(y0);
        self.underrun.set(None);
    }

    /// Append a step covering `[t_lo, t_hi]` (evicting the oldest when full) and return its data
    /// block for the caller to fill; `None` when the history is disabled.
    pub(crate) fn push(&mut self, t_lo: f64, t_hi: f64, kind: SegmentKind) -> Option<&mut [f64]> {
        if self.cap == 0 {
            return None;
        }
        let slot = if self.len < self.cap {
            self.len += 1;
            (self.head + self.len - 1) % self.cap
        } else {
            let s = self.head;
            self.head = (self.head + 1) % self.cap;
            s
        };
        self.segs[slot] = Segment { t_lo, t_hi, kind };
        Some(&mut self.data[slot * self.stride..(slot + 1) * self.stride])
    }

    /// Shorten the newest step to end at `t_hi` (the step was cut at an event).
    pub(crate) fn cut_last(&mut self, t_hi: f64) {
        if self.len > 0 {
            let slot = (self.head + self.len - 1) % self.cap;
            self.segs[slot].t_hi = t_hi;
        }
    }

    /// Take the underrun flag: the earliest time read that was not covered.
    pub(crate) fn take_underrun(&self) -> Option<f64> {
        self.underrun.take()
    }

    /// Dimension of the stored states.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Capacity in steps (0: history disabled).
    #[must_use]
    pub fn capacity(&self) -> usize {
        self.cap
    }

    /// Number of stored steps.
    #[must_use]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no step is stored.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Initial time of the integration (reads before it return y(t0)).
    #[must_use]
    pub fn t_init(&self) -> f64 {
        self.t_init
    }

    /// Oldest time that can be read exactly: the initial time while nothing was evicted, else
    /// the start of the oldest retained step.
    #[must_use]
    pub fn oldest(&self) -> f64 {
        if self.cap == 0 {
            f64::NAN
        } else if self.len < self.cap {
            self.t_init
        } else {
            self.seg(0).t_lo
        }
    }

    /// End of the newest stored step (the initial time if none).
    #[must_use]
    pub fn newest(&self) -> f64 {
        if self.len == 0 {
            self.t_init
        } else {
            self.seg(self.len - 1).t_hi
        }
    }

    #[inline]
    fn slot(&self, i: usize) -> usize {
        (self.head + i) % self.cap
    }

    #[inline]
    fn seg(&self, i: usize) -> &Segment {
        &self.segs[self.slot(i)]
    }

    /// Logical index of the segment to evaluate at `t`, or `None` for the initial function.
    fn find(&self, t: f64) -> Option<usize> {
        if t <= self.t_init {
            return None;
        }
        if self.cap == 0 {
            // History disabled: only the initial function is known.
            self.flag(t);
            return None;
        }
        if self.len == 0 {
            // First step of the integration: nothing stored yet; hold the initial value.
            return None;
        }
        let first = self.seg(0);
        if t < first.t_lo {
            if self.len == self.cap {
                self.flag(t);
            }
            return Some(0);
        }
        // First segment with t_hi >= t (segments are in time order); past the newest one the
        // newest is extrapolated.
        let (mut lo, mut hi) = (0usize, self.len - 1);
        if self.seg(hi).t_hi < t {
            return Some(hi);
        }
        while lo < hi {
            let mid = (lo + hi) / 2;
            if self.seg(mid).t_hi >= t {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        Some(lo)
    }

    fn flag(&self, t: f64) {
        let old = self.underrun.get();
        if old.is_none_or(|o| t < o) {
            self.underrun.set(Some(t));
        }
    }

    /// y(t) into `out` (length [`dim`](History::dim)).
    ///
    /// # Panics
    /// If `out.len() != self.dim()`.
    pub fn eval(&self, t: f64, out: &mut [f64]) {
        assert_eq!(out.len(), self.dim, "History::eval: output length");
        let Some(i) = self.find(t) else {
            out.copy_from_slice(&self.y_init);
            return;
        };
        let slot = self.slot(i);
        let seg = &self.segs[slot];
        let t = t.max(seg.t_lo);
        let block = &self.data[slot * self.stride..(slot + 1) * self.stride];
        let n = self.dim;
        match seg.kind {
            SegmentKind::Adams { x, kold, ref psi } => {
                let mut g = [0.0; MAX_ORDER + 2];
                let hi = t - x;
                let ki = intrp_coefficients(hi, kold, psi, &mut g);
                out.copy_from_slice(&block[..n]);
                for (l, o) in out.iter_mut().enumerate() {
                    let mut s = 0.0;
                    for j in (1..=ki).rev() {
                        s += g[j] * block[j * n + l];
                    }
                    *o += hi * s;
                }
            }
            SegmentKind::Dopri { t0, h } => {
                let w = contd5_weights((t - t0) / h);
                for (l, o) in out.iter_mut().enumerate() {
                    *o = (0..5).map(|c| w[c] * block[c * n + l]).sum();
                }
            }
        }
    }

    /// Component `i` of y(t); cheaper than [`eval`](History::eval) when few components are read.
    ///
    /// # Panics
    /// If `i >= self.dim()`.
    #[must_use]
    pub fn eval_component(&self, t: f64, i: usize) -> f64 {
        assert!(i < self.dim, "History::eval_component: index out of range");
        let Some(s) = self.find(t) else {
            return self.y_init[i];
        };
        let slot = self.slot(s);
        let seg = &self.segs[slot];
        let t = t.max(seg.t_lo);
        let block = &self.data[slot * self.stride..(slot + 1) * self.stride];
        let n = self.dim;
        match seg.kind {
            SegmentKind::Adams { x, kold, ref psi } => {
                let mut g = [0.0; MAX_ORDER + 2];
                let hi = t - x;
                let ki = intrp_coefficients(hi, kold, psi, &mut g);
                let mut acc = 0.0;
                for j in (1..=ki).rev() {
                    acc += g[j] * block[j * n + i];
                }
                block[i] + hi * acc
            }
            SegmentKind::Dopri { t0, h } => {
                let w = contd5_weights((t - t0) / h);
                (0..5).map(|c| w[c] * block[c * n + i]).sum()
            }
        }
    }
}
