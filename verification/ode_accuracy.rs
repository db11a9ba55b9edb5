//! Accuracy of the integrators on problems with known solutions: tolerance proportionality
//! (global error against rtol = atol over 1e-4..1e-10), Adams against Dormand–Prince against
//! the analytic solution, economy in f-evaluations, and dense output against the step's error
//! estimate.

#[path = "ode_common.rs"]
mod common;

use common::{Problem, global_error, slope};
use synmove::ode::{
    Adams, DormandPrince, ErrorNorm, Integrator, OdeOptions, OdeSystem, Outcome, Stats,
};

const TOLS: [f64; 7] = [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10];

fn adams(p: &Problem, tol: f64) -> Adams {
    Adams::new(p.dim(), OdeOptions::with_tol(tol, tol)).expect("valid options")
}

fn dopri(p: &Problem, tol: f64) -> DormandPrince {
    DormandPrince::new(p.dim(), OdeOptions::with_tol(tol, tol)).expect("valid options")
}

struct Sweep {
    errs: Vec<f64>,
    stats: Vec<Stats>,
}

fn sweep<I: Integrator>(p: &Problem, make: impl Fn(&Problem, f64) -> I) -> Sweep {
    let mut errs = Vec::new();
    let mut stats = Vec::new();
    for &tol in &TOLS {
        let mut ode = make(p, tol);
        let (e, s) = global_error(&mut ode, p);
        errs.push(e);
        stats.push(s);
    }
    Sweep { errs, stats }
}

fn print(name: &str, method: &str, s: &Sweep) {
    println!("{name} / {method}: slope {:.3}", slope(&TOLS, &s.errs));
    for (i, tol) in TOLS.iter().enumerate() {
        let st = &s.stats[i];
        println!(
            "  tol {tol:.0e}: err {:.3e} (err/tol {:8.2})  steps {:6} rejected {:4} f-evals {:7}",
            s.errs[i],
            s.errs[i] / tol,
            st.steps,
            st.rejected,
            st.f_evals
        );
    }
}

/// Tolerance proportionality and agreement of the two independent methods with the analytic
/// solution.
///
/// A method that controls the local error per unit step (Adams with local extrapolation, S&G)
/// or per step with local extrapolation (DP5) has a global error that grows like the
/// tolerance, so the fitted slope of log(err) against log(tol) over 1e-4..1e-10 should be 1.
/// Observed (this machine; `--nocapture` prints the table):
///
/// | problem             | Adams | DP5   |
/// |---------------------|-------|-------|
/// | exponential decay   | 1.094 | 0.939 |
/// | harmonic oscillator | 1.003 | 1.159 |
/// | Kepler e = 0.5      | 0.946 | 1.183 |
/// | Kepler e = 0.9      | 0.844 | 0.988 |
/// | linear 4×4          | 1.041 | 0.987 |
///
/// Single points scatter by up to a factor 10 around the line (order switches of Adams, error
/// cancellation on oscillatory problems), which moves a seven-point slope by up to ~0.15; for
/// Kepler e = 0.9 the errors at 1e-4..1e-6 are O(1) (the phase of the orbit is lost and the
/// error saturates at the orbit size), which flattens the Adams slope to 0.84. The band
/// [0.8, 1.2] allows this but fails for a method whose error does not follow the tolerance
/// (an error floor gives ~0, a low-order method without extrapolation ≤ 0.7).
///
/// The size of the error depends on the problem's conditioning: ≤ 200·tol is asserted for the
/// well-conditioned problems (decay, oscillator, linear; observed ≤ 135·tol: the oscillator with
/// ω = 2π accumulates phase error over ten periods), while the Kepler orbits amplify local
/// errors by 10³–10⁶ over ten periods (DP5 at 1e-13 still has 3.6e-10 for e = 0.5). There the
/// two independent methods must agree with each other in error size: within a factor 30 at
/// every tolerance ≤ 1e-7 (observed ratios Adams/DP5 0.3–16).
#[test]
fn global_error_is_proportional_to_tolerance() {
    let mut failures = Vec::new();
    for p in Problem::all() {
        let a = sweep(&p, adams);
        let d = sweep(&p, dopri);
        print(p.name, "Adams", &a);
        print(p.name, "DP5", &d);
        let sa = slope(&TOLS, &a.errs);
        let sd = slope(&TOLS, &d.errs);
        if !(0.8..=1.2).contains(&sa) {
            failures.push(format!("{}: Adams slope {sa}", p.name));
        }
        if !(0.8..=1.2).contains(&sd) {
            failures.push(format!("{}: DP5 slope {sd}", p.name));
        }
        let well_conditioned = !matches!(p.kind, common::Kind::Kepler(_));
        for (i, &tol) in TOLS.iter().enumerate() {
            let (ea, ed) = (a.errs[i], d.errs[i]);
            if well_conditioned && (ea > 200.0 * tol || ed > 200.0 * tol) {
                failures.push(format!("{} tol {tol}: Adams {ea}, DP5 {ed}", p.name));
            }
            if tol <= 1e-7 && !(1.0 / 30.0..=30.0).contains(&(ea / ed)) {
                failures.push(format!("{} tol {tol}: Adams {ea} vs DP5 {ed}", p.name));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// log-log interpolation of the f-evaluations a sweep needs to reach the error `target`.
fn work_for_error(s: &Sweep, target: f64) -> f64 {
    // Walk from loose to tight; the first bracket whose errors straddle the target.
    for i in 0..s.errs.len() - 1 {
        let (e0, e1) = (s.errs[i], s.errs[i + 1]);
        if e0 >= target && e1 <= target {
            let (w0, w1) = (s.stats[i].f_evals as f64, s.stats[i + 1].f_evals as f64);
            let f = (target.ln() - e0.ln()) / (e1.ln() - e0.ln());
            return (w0.ln() + f * (w1.ln() - w0.ln())).exp();
        }
    }
    if target < *s.errs.last().expect("non-empty sweep") {
        f64::INFINITY
    } else {
        s.stats[0].f_evals as f64
    }
}

/// Economy: at tight tolerances a high-order multistep method needs fewer f-evaluations than a
/// one-step method of order 5 (about two per step against six). Checked at 1e-8 and 1e-10 on
/// the smooth problems in two ways: at the same tolerance, and at the same achieved accuracy
/// (DP5's work-precision curve over tolerances 1e-4..1e-13, interpolated at Adams' error), so
/// that the saving is not bought with a larger error.
#[test]
fn adams_needs_fewer_f_evaluations_at_tight_tolerances() {
    for p in [
        Problem::oscillator(),
        Problem::kepler(0.5),
        Problem::kepler(0.9),
        Problem::linear(),
    ] {
        let mut d = Sweep {
            errs: Vec::new(),
            stats: Vec::new(),
        };
        for e in 4..=13 {
            let (err, s) = global_error(&mut dopri(&p, 10f64.powi(-e)), &p);
            d.errs.push(err);
            d.stats.push(s);
        }
        for tol in [1e-8, 1e-10] {
            let (ea, sa) = global_error(&mut adams(&p, tol), &p);
            let (ed, sd) = global_error(&mut dopri(&p, tol), &p);
            let matched = work_for_error(&d, ea);
            println!(
                "{} tol {tol:.0e}: Adams {} f-evals (err {ea:.2e}), DP5 {} f-evals (err {ed:.2e}); \
                 DP5 needs {matched:.0} for Adams' error",
                p.name, sa.f_evals, sd.f_evals,
            );
            assert!(sa.f_evals < sd.f_evals, "{} tol {tol}", p.name);
            assert!(
                (sa.f_evals as f64) < matched,
                "{} tol {tol}: matched",
                p.name
            );
        }
    }
}

/// Oscillator in scaled coordinates (x, v/ω): y' = ω (y1, −y0), a rotation with rate ω = 2π.
struct Rotation;

impl OdeSystem for Rotation {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64], _h: &synmove::ode::History) {
        let w = 2.0 * std::f64::consts::PI;
        d[0] = w * y[1];
        d[1] = -w * y[0];
    }
}

/// Largest ratio of the dense output's local error to the step's error estimate. For a
/// rotation the local solution through the step's initial value is known exactly
/// (u(t) = R(ω(t − t_n)) y_n), so the interpolant's local error can be measured at interior
/// points and compared with the step's estimated local error, both in the weighted norm.
fn dense_check<I: Integrator>(mut ode: I, tol: f64, name: &str) -> f64 {
    let mut sys = Rotation;
    let t_end = 5.0;
    ode.init(&mut sys, 0.0, &[1.0, 0.0]).expect("init");
    let w = 2.0 * std::f64::consts::PI;
    let mut y_n = vec![1.0, 0.0];
    let mut t_n = 0.0;
    let mut y = vec![0.0; 2];
    let mut worst_ratio = 0.0f64;
    let mut steps = 0;
    while t_n < t_end {
        let out = ode.step(&mut sys, t_end).expect("step");
        let Outcome::Step { t } = out else {
            panic!("unexpected {out:?}")
        };
        let info = ode.last_step();
        assert_eq!(info.t_start, t_n);
        steps += 1;
        // Skip the start phase (first ten steps: orders 1–5 with step doubling), whose
        // low-order estimates are pessimistic by orders of magnitude.
        if steps > 10 {
            let mut worst = 0.0f64;
            for j in 1..10 {
                let s = t_n + (t - t_n) * j as f64 / 10.0;
                ode.dense_output(s, &mut y).expect("inside the step");
                let (sn, cs) = (w * (s - t_n)).sin_cos();
                let u = [cs * y_n[0] + sn * y_n[1], -sn * y_n[0] + cs * y_n[1]];
                let mut e2 = 0.0;
                for i in 0..2 {
                    let wt = tol * y_n[i].abs() + tol;
                    e2 += ((y[i] - u[i]) / wt).powi(2);
                }
                worst = worst.max(e2.sqrt());
            }
            // An estimate near zero (a very accurate step) is floored at 1e-2 of the tolerance
            // so that round-off does not dominate the ratio.
            worst_ratio = worst_ratio.max(worst / info.error_estimate.max(1e-2));
        }
        ode.dense_output(t, &mut y_n).expect("end of step");
        t_n = t;
    }
    println!("{name}: {steps} steps, max dense error / step estimate = {worst_ratio:.3}");
    worst_ratio
}

/// Dense output error within a small multiple of the step's error estimate.
#[test]
fn dense_output_error_is_bounded_by_the_step_estimate() {
    for tol in [1e-6, 1e-9] {
        let ra = dense_check(
            Adams::new(2, OdeOptions::with_tol(tol, tol)).expect("valid"),
            tol,
            &format!("Adams {tol:.0e}"),
        );
        let rd = dense_check(
            DormandPrince::new(2, OdeOptions::with_tol(tol, tol)).expect("valid"),
            tol,
            &format!("DP5 {tol:.0e}"),
        );
        assert!(ra < DENSE_FACTOR, "Adams dense/estimate {ra}");
        assert!(rd < DENSE_FACTOR, "DP5 dense/estimate {rd}");
    }
}

/// Observed maxima: Adams 6.4 (1e-6) and 4.3 (1e-9), DP5 0.47 and 0.40. DP5's extension is
/// of the order of the embedded estimate, so its error stays below the estimate. Adams' INTRP
/// polynomial has the order of the kept (extrapolated) value, but S&G's estimate is that of
/// the PECE corrector *as if* iterated to convergence: with one correction the predictor
/// error enters through h·L·g(k+1) (here h·ω ≈ 0.2 and g(k+1)/(g(k) − g(k+1)) ≈ 17), which
/// makes the true local error, at the step end as inside, a few times the estimate. A factor
/// 10 allows that but catches an interpolant of too low an order (which is 10–1000 times
/// worse at these tolerances) or one evaluated on the wrong step.
const DENSE_FACTOR: f64 = 10.0;

/// The order histogram shows that the Adams code actually uses high orders on smooth problems
/// at tight tolerances (a fixed low-order stand-in would fail this), and RMS vs Euclidean norm
/// changes the work in the expected direction.
#[test]
fn adams_uses_high_orders_and_norm_choice_matters() {
    let p = Problem::kepler(0.5);
    let (_, s) = global_error(&mut adams(&p, 1e-10), &p);
    println!("order histogram at 1e-10: {:?}", s.order_histogram);
    let high: u64 = s.order_histogram[7..].iter().sum();
    assert!(
        high * 2 > s.steps,
        "most steps should use order ≥ 8: {:?}",
        s.order_histogram
    );
    let mut rms = Adams::new(
        p.dim(),
        OdeOptions {
            norm: ErrorNorm::Rms,
            ..OdeOptions::with_tol(1e-10, 1e-10)
        },
    )
    .expect("valid options");
    let (_, sr) = global_error(&mut rms, &p);
    // RMS is √4 = 2 times more lenient in 4 dimensions: fewer (or equal) steps.
    assert!(sr.steps <= s.steps, "{} vs {}", sr.steps, s.steps);
}

/// Per-component tolerances: loosening the tolerance of the oscillator components (while the
/// decaying component keeps a tight one) makes the oscillator less accurate and the run
/// cheaper; the error of each run follows its own tolerance.
#[test]
fn per_component_tolerances() {
    use synmove::ode::Tolerance;
    // y0' = −y0 (decay), (y1, y2): oscillator with ω = 2π.
    struct Mixed;
    impl OdeSystem for Mixed {
        fn dim(&self) -> usize {
            3
        }
        fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64], _h: &synmove::ode::History) {
            let w = 2.0 * std::f64::consts::PI;
            d[0] = -y[0];
            d[1] = y[2];
            d[2] = -w * w * y[1];
        }
    }
    let run = |tols: Vec<f64>| {
        let tol = Tolerance::PerComponent(tols);
        let opts = OdeOptions {
            rtol: tol.clone(),
            atol: tol,
            ..OdeOptions::default()
        };
        let mut ode = Adams::new(3, opts).expect("valid options");
        let mut sys = Mixed;
        ode.init(&mut sys, 0.0, &[1.0, 1.0, 0.0]).expect("init");
        let mut y = [0.0; 3];
        let _ = ode
            .advance(&mut sys, 3.0, Default::default(), &mut y)
            .expect("advance");
        let e_decay = (y[0] - (-3.0f64).exp()).abs();
        let e_osc = (y[1] - 1.0).abs(); // three full periods
        (e_decay, e_osc, ode.stats().f_evals)
    };
    let tight = run(vec![1e-10; 3]);
    let loose = run(vec![1e-10, 1e-5, 1e-5]);
    println!("per-component: all 1e-10 {tight:?}; oscillator 1e-5 {loose:?}");
    // The oscillator error follows its tolerance: < 100·tol in both runs, and the loose run is
    // at least 100 times less accurate (five decades of tolerance apart) and cheaper.
    assert!(tight.1 < 1e-8, "{tight:?}");
    assert!(loose.1 < 1e-3 && loose.1 > 100.0 * tight.1, "{loose:?}");
    assert!(loose.2 < tight.2, "{loose:?} vs {tight:?}");
    // The decay keeps its tight tolerance in both runs.
    assert!(tight.0 < 1e-8 && loose.0 < 1e-8, "{tight:?} {loose:?}");
}

/// Near round-off (rtol = atol = 1e-14, where DE switches on its propagated round-off control:
/// `p5eps ≤ 100 · round`), Adams still completes and stays near the limiting precision, on the
/// decay and the oscillator (the compensated predictor and corrector sums of that mode).
#[test]
fn adams_near_round_off_uses_compensated_sums() {
    for p in [Problem::decay(), Problem::oscillator()] {
        let (e, s) = global_error(&mut adams(&p, 1e-14), &p);
        println!("{}: error {e:e} at 1e-14, {} steps", p.name, s.steps);
        assert!(e < 1e-11, "{}: error {e:e}", p.name);
    }
}
