//! Test problems with known solutions, shared by the ODE verification binaries (included with
//! `#[path]`; not a test target of its own).

#![allow(dead_code)]

use std::f64::consts::PI;

use nalgebra::{Matrix4, Vector4};
use synmove::ode::{History, Integrator, OdeSystem, OutputMode, Stats};

/// A smooth autonomous test problem with an exact solution.
pub struct Problem {
    pub name: &'static str,
    pub y0: Vec<f64>,
    pub t_end: f64,
    /// Output times (a recorder), ending at `t_end`.
    pub n_out: usize,
    pub kind: Kind,
}

#[derive(Clone, Copy)]
pub enum Kind {
    /// y' = −y.
    Decay,
    /// x'' = −ω² x, ω = 2π.
    Oscillator,
    /// Kepler two-body problem with eccentricity e.
    Kepler(f64),
    /// y' = A y with A = T D T⁻¹ (a damped rotation and two real modes).
    Linear,
}

/// The right-hand side of a [`Problem`] as an [`OdeSystem`].
pub struct Sys {
    pub kind: Kind,
    pub dim: usize,
    pub a: Matrix4<f64>,
}

impl OdeSystem for Sys {
    fn dim(&self) -> usize {
        self.dim
    }
    fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64], _h: &History) {
        match self.kind {
            Kind::Decay => d[0] = -y[0],
            Kind::Oscillator => {
                let w2 = (2.0 * PI).powi(2);
                d[0] = y[1];
                d[1] = -w2 * y[0];
            }
            Kind::Kepler(_) => {
                let r2 = y[0] * y[0] + y[1] * y[1];
                let r3 = r2 * r2.sqrt();
                d[0] = y[2];
                d[1] = y[3];
                d[2] = -y[0] / r3;
                d[3] = -y[1] / r3;
            }
            Kind::Linear => {
                for (i, di) in d.iter_mut().enumerate() {
                    *di = (0..4).map(|j| self.a[(i, j)] * y[j]).sum();
                }
            }
        }
    }
}

fn linear_parts() -> (Matrix4<f64>, Matrix4<f64>) {
    // A well-conditioned, non-orthogonal similarity transform.
    let t = Matrix4::new(
        1.0, 0.5, 0.0, 0.2, //
        0.0, 1.0, 0.3, 0.0, //
        0.4, 0.0, 1.0, 0.1, //
        0.0, 0.2, 0.0, 1.0,
    );
    let ti = t.try_inverse().expect("T is invertible");
    (t, ti)
}

/// exp(D t) for D = diag([[−0.1, 2], [−2, −0.1]], −0.5, −1).
fn exp_d(t: f64) -> Matrix4<f64> {
    let e = (-0.1 * t).exp();
    let (s, c) = (2.0 * t).sin_cos();
    Matrix4::new(
        e * c,
        e * s,
        0.0,
        0.0,
        -e * s,
        e * c,
        0.0,
        0.0,
        0.0,
        0.0,
        (-0.5 * t).exp(),
        0.0,
        0.0,
        0.0,
        0.0,
        (-t).exp(),
    )
}

impl Problem {
    pub fn decay() -> Self {
        Problem {
            name: "exponential decay",
            y0: vec![1.0],
            t_end: 5.0,
            n_out: 50,
            kind: Kind::Decay,
        }
    }
    pub fn oscillator() -> Self {
        // Ten periods of 1 s.
        Problem {
            name: "harmonic oscillator",
            y0: vec![1.0, 0.0],
            t_end: 10.0,
            n_out: 100,
            kind: Kind::Oscillator,
        }
    }
    pub fn kepler(e: f64) -> Self {
        Problem {
            name: if e == 0.5 {
                "Kepler e=0.5"
            } else {
                "Kepler e=0.9"
            },
            y0: vec![1.0 - e, 0.0, 0.0, ((1.0 + e) / (1.0 - e)).sqrt()],
            t_end: 20.0 * PI,
            n_out: 100,
            kind: Kind::Kepler(e),
        }
    }
    pub fn linear() -> Self {
        Problem {
            name: "linear 4x4",
            y0: vec![1.0, 0.0, -0.5, 0.25],
            t_end: 10.0,
            n_out: 100,
            kind: Kind::Linear,
        }
    }
    pub fn all() -> Vec<Problem> {
        vec![
            Problem::decay(),
            Problem::oscillator(),
            Problem::kepler(0.5),
            Problem::kepler(0.9),
            Problem::linear(),
        ]
    }

    pub fn dim(&self) -> usize {
        self.y0.len()
    }

    pub fn sys(&self) -> Sys {
        let a = match self.kind {
            Kind::Linear => {
                let (t, ti) = linear_parts();
                let d = Matrix4::new(
                    -0.1, 2.0, 0.0, 0.0, //
                    -2.0, -0.1, 0.0, 0.0, //
                    0.0, 0.0, -0.5, 0.0, //
                    0.0, 0.0, 0.0, -1.0,
                );
                t * d * ti
            }
            _ => Matrix4::zeros(),
        };
        Sys {
            kind: self.kind,
            dim: self.dim(),
            a,
        }
    }

    /// Exact solution at `t` from `y0` at 0.
    pub fn exact(&self, t: f64) -> Vec<f64> {
        match self.kind {
            Kind::Decay => vec![(-t).exp()],
            Kind::Oscillator => {
                let w = 2.0 * PI;
                vec![(w * t).cos(), -w * (w * t).sin()]
            }
            Kind::Kepler(e) => kepler_exact(e, t),
            Kind::Linear => {
                let (tm, ti) = linear_parts();
                let y0 = Vector4::from_column_slice(&self.y0);
                let y = tm * exp_d(t) * ti * y0;
                y.as_slice().to_vec()
            }
        }
    }
}

/// Kepler orbit with period 2π starting at pericentre (q = (1 − e, 0)): Newton on Kepler's
/// equation E − e sin E = t.
pub fn kepler_exact(e: f64, t: f64) -> Vec<f64> {
    let m = t.rem_euclid(2.0 * PI);
    let mut ea = if e > 0.8 { PI } else { m };
    for _ in 0..100 {
        let d = (ea - e * ea.sin() - m) / (1.0 - e * ea.cos());
        ea -= d;
        if d.abs() < 1e-16 {
            break;
        }
    }
    let (s, c) = ea.sin_cos();
    let b = (1.0 - e * e).sqrt();
    let den = 1.0 - e * c;
    vec![c - e, b * s, -s / den, b * c / den]
}

/// Maximum over the output times and components of |y − y_exact| / (1 + |y_exact|): the mixed
/// error that a tolerance rtol = atol bounds per step.
pub fn global_error<I: Integrator>(ode: &mut I, p: &Problem) -> (f64, Stats) {
    let mut sys = p.sys();
    ode.init(&mut sys, 0.0, &p.y0).expect("init");
    let mut y = vec![0.0; p.dim()];
    let mut err = 0.0f64;
    for j in 1..=p.n_out {
        let t = p.t_end * j as f64 / p.n_out as f64;
        let out = ode
            .advance(&mut sys, t, OutputMode::Interpolate, &mut y)
            .expect("smooth problem integrates");
        assert_eq!(out.t(), t);
        let ex = p.exact(t);
        for (a, b) in y.iter().zip(&ex) {
            err = err.max((a - b).abs() / (1.0 + b.abs()));
        }
    }
    (err, ode.stats().clone())
}

/// Least-squares slope of log10(err) against log10(tol).
pub fn slope(tols: &[f64], errs: &[f64]) -> f64 {
    let xs: Vec<f64> = tols.iter().map(|t| t.log10()).collect();
    let ys: Vec<f64> = errs.iter().map(|e| e.log10()).collect();
    let n = xs.len() as f64;
    let mx = xs.iter().sum::<f64>() / n;
    let my = ys.iter().sum::<f64>() / n;
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    sxy / sxx
}
