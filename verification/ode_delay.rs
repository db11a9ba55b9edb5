//! Delayed reads y(t − δ) from the integrators' history of past steps.

use synmove::ode::{
    Adams, DormandPrince, History, Integrator, OdeError, OdeOptions, OdeSystem, OutputMode,
};

/// Rotation (cos 2πt, −sin 2πt) whose right-hand side reads the delayed state y(t − δ) for
/// several δ (as controller sensors would) and records the largest deviation from the exact
/// solution, for the vector read and the component read.
struct Sensed {
    delays: [f64; 3],
    buf: Vec<f64>,
    worst_vec: f64,
    worst_comp: f64,
}

fn exact(t: f64) -> [f64; 2] {
    // Constant initial function before t = 0.
    let t = t.max(0.0);
    let w = 2.0 * std::f64::consts::PI;
    [(w * t).cos(), -(w * t).sin()]
}

impl OdeSystem for Sensed {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64], h: &History) {
        let w = 2.0 * std::f64::consts::PI;
        d[0] = w * y[1];
        d[1] = -w * y[0];
        for &delay in &self.delays {
            let td = t - delay;
            h.eval(td, &mut self.buf);
            let ex = exact(td);
            for (b, e) in self.buf.iter().zip(ex) {
                self.worst_vec = self.worst_vec.max((b - e).abs());
            }
            let c = h.eval_component(td, 1);
            self.worst_comp = self.worst_comp.max((c - ex[1]).abs());
        }
    }
}

fn sensed<I: Integrator>(mut ode: I, name: &str, tol: f64) {
    let mut s = Sensed {
        delays: [0.005, 0.03, 0.1],
        buf: vec![0.0; 2],
        worst_vec: 0.0,
        worst_comp: 0.0,
    };
    ode.init(&mut s, 0.0, &[1.0, 0.0]).expect("init");
    let mut y = [0.0; 2];
    // The global error of the solution itself, for comparison.
    let mut worst_y = 0.0f64;
    for k in 1..=200 {
        let t = 0.01 * k as f64;
        let _ = ode
            .advance(&mut s, t, OutputMode::Interpolate, &mut y)
            .expect("history is long enough");
        let ex = exact(t);
        worst_y = worst_y.max((y[0] - ex[0]).abs().max((y[1] - ex[1]).abs()));
    }
    println!(
        "{name}: delayed-read error {:.2e} (vector) {:.2e} (component), solution error {worst_y:.2e}, {} steps in history",
        s.worst_vec,
        s.worst_comp,
        ode.history().len()
    );
    // A delayed read is the dense output of a past step, so its error is the global error at
    // that time plus the interpolation error, both of the order of the tolerance times the
    // error growth over two periods (≤ 30·tol observed for the solution itself; see the
    // accuracy tests). 100·tol bounds both; an off-by-one-step lookup would be off by
    // ~h·2π ≈ 1e-2.
    assert!(s.worst_vec < 100.0 * tol, "{name}: {}", s.worst_vec);
    assert!(s.worst_comp < 100.0 * tol, "{name}: {}", s.worst_comp);
    assert!(worst_y < 100.0 * tol);
}

fn options(tol: f64) -> OdeOptions {
    // The maximum step equals the shortest delay (5 ms): a read at t − δ then always lies in
    // an accepted step. With longer steps a read inside the step being taken is extrapolated
    // from the last accepted step, which is accurate for Adams (its polynomial spans several
    // steps) but not for the one-step continuous extension of DP5 (observed 5e-2 at tol 1e-6
    // with 50 ms steps) — the rule documented at `History`.
    OdeOptions {
        history_steps: 400,
        h_max: 0.005,
        ..OdeOptions::with_tol(tol, tol)
    }
}

#[test]
fn delayed_reads_match_the_analytic_solution() {
    for tol in [1e-6, 1e-9] {
        sensed(Adams::new(2, options(tol)).expect("valid"), "Adams", tol);
        sensed(
            DormandPrince::new(2, options(tol)).expect("valid"),
            "DP5",
            tol,
        );
    }
}

/// y'(t) = −y(t − 1), y = 1 for t ≤ 0: the method of steps gives polynomials,
/// y = 1 − t on [0, 1], y = 3/2 − 2t + t²/2 on [1, 2], and with u = t − 1 on [2, 3]
/// y = 1/6 + u² − u³/6 − 3u/2. The derivative of order j jumps at t = j − 1; time events at
/// t = 1 and 2 restart the integrator there (discontinuity tracking).
struct Dde {
    restart_at_jumps: bool,
}

impl OdeSystem for Dde {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, _y: &[f64], d: &mut [f64], h: &History) {
        d[0] = -h.eval_component(t - 1.0, 0);
    }
    fn next_time_event(&self, t: f64) -> Option<f64> {
        if !self.restart_at_jumps {
            return None;
        }
        [1.0, 2.0].into_iter().find(|&j| j > t)
    }
}

fn dde_exact(t: f64) -> f64 {
    if t <= 1.0 {
        1.0 - t
    } else if t <= 2.0 {
        1.5 - 2.0 * t + t * t / 2.0
    } else {
        let u = t - 1.0;
        1.0 / 6.0 + u * u - u * u * u / 6.0 - 1.5 * u
    }
}

#[test]
fn delay_differential_equation_by_the_method_of_steps() {
    let tol = 1e-9;
    for restart in [false, true] {
        for name in ["Adams", "DP5"] {
            let opts = OdeOptions {
                history_steps: 2000,
                ..OdeOptions::with_tol(tol, tol)
            };
            let mut s = Dde {
                restart_at_jumps: restart,
            };
            let mut y = [0.0];
            let mut worst = 0.0f64;
            let mut run = |ode: &mut dyn FnMut(f64, &mut [f64])| {
                for k in 1..=30 {
                    let t = 0.1 * k as f64;
                    ode(t, &mut y);
                    worst = worst.max((y[0] - dde_exact(t)).abs());
                }
            };
            if name == "Adams" {
                let mut ode = Adams::new(1, opts).expect("valid");
                ode.init(&mut s, 0.0, &[1.0]).expect("init");
                run(&mut |t, y| {
                    let _ = ode
                        .advance(&mut s, t, OutputMode::Interpolate, y)
                        .expect("advance");
                });
            } else {
                let mut ode = DormandPrince::new(1, opts).expect("valid");
                ode.init(&mut s, 0.0, &[1.0]).expect("init");
                run(&mut |t, y| {
                    let _ = ode
                        .advance(&mut s, t, OutputMode::Interpolate, y)
                        .expect("advance");
                });
            }
            println!("DDE {name}, restart at jumps {restart}: max error {worst:.2e}");
            // Without restarts the derivative jumps are crossed by the error control (local
            // error per unit step ≤ tol still holds, the step just shrinks there); with
            // restarts each piece is a polynomial of degree ≤ 3 integrated almost exactly.
            // The y values are O(1), so 100·tol is the global bound used throughout.
            assert!(worst < 100.0 * tol, "{name} {restart}: {worst}");
        }
    }
}

#[test]
fn reading_beyond_the_history_is_an_error() {
    // 20 steps of at most 1 ms cannot serve a 0.1 s delay.
    let opts = OdeOptions {
        history_steps: 20,
        h_max: 1e-3,
        ..OdeOptions::with_tol(1e-8, 1e-8)
    };
    let mut s = Sensed {
        delays: [0.1, 0.1, 0.1],
        buf: vec![0.0; 2],
        worst_vec: 0.0,
        worst_comp: 0.0,
    };
    let mut ode = Adams::new(2, opts).expect("valid");
    ode.init(&mut s, 0.0, &[1.0, 0.0]).expect("init");
    let mut y = [0.0; 2];
    let err = ode
        .advance(&mut s, 1.0, OutputMode::Interpolate, &mut y)
        .expect_err("history too short");
    let OdeError::HistoryUnderrun {
        t,
        requested,
        oldest,
    } = err
    else {
        panic!("{err:?}")
    };
    assert!(
        requested < oldest && (t - requested - 0.1).abs() < 2e-3,
        "{err}"
    );
    // Without a history any delayed read after the start is an error, too.
    let mut ode = Adams::new(2, OdeOptions::default()).expect("valid");
    ode.init(&mut s, 0.0, &[1.0, 0.0]).expect("init");
    let err = ode
        .advance(&mut s, 1.0, OutputMode::Interpolate, &mut y)
        .expect_err("no history");
    assert!(matches!(err, OdeError::HistoryUnderrun { .. }), "{err:?}");
}
