//! Integrator benchmarks: Kepler (e = 0.5, rtol = atol = 1e-8, one period), harmonic
//! oscillator (1e-8, one second) and a synthetic stand-in for the closed loop (250 states,
//! 8 contact-like events, 10 ms noise time events, the paper's settings, one second). The
//! full stance model replaces the stand-in once the plant and controller exist. The
//! f-evaluations per simulated second are printed beside the times.

use std::f64::consts::PI;
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use synmove::ode::{
    Adams, Direction, DormandPrince, Event, EventAction, History, Integrator, OdeOptions,
    OdeSystem, OutputMode,
};

struct Kepler;
impl OdeSystem for Kepler {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64], _h: &History) {
        let r2 = y[0] * y[0] + y[1] * y[1];
        let r3 = r2 * r2.sqrt();
        d[0] = y[2];
        d[1] = y[3];
        d[2] = -y[0] / r3;
        d[3] = -y[1] / r3;
    }
}

struct Oscillator;
impl OdeSystem for Oscillator {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64], _h: &History) {
        let w2 = (2.0 * PI).powi(2);
        d[0] = y[1];
        d[1] = -w2 * y[0];
    }
}

/// 125 damped oscillators (250 states) with weak nearest-neighbour coupling; 8 of them have a
/// "foot" whose contact switches at the zero of its position (event), stiffening it; a noise
/// sample drives all of them and is redrawn every 10 ms (time event).
struct StandIn {
    contact: [bool; 8],
    noise: f64,
    k: u64,
}
const N_OSC: usize = 125;
impl OdeSystem for StandIn {
    fn dim(&self) -> usize {
        2 * N_OSC
    }
    fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64], _h: &History) {
        for i in 0..N_OSC {
            let x = y[2 * i];
            let v = y[2 * i + 1];
            let w = 20.0 + i as f64 * 0.5;
            let mut k = w * w;
            if i < 8 && self.contact[i] {
                k *= 4.0;
            }
            let left = if i > 0 { y[2 * i - 2] } else { 0.0 };
            let right = if i + 1 < N_OSC { y[2 * i + 2] } else { 0.0 };
            d[2 * i] = v;
            d[2 * i + 1] = -k * x - 2.0 * v + 10.0 * (left + right - 2.0 * x) + self.noise;
        }
    }
    fn n_events(&self) -> usize {
        8
    }
    fn events(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        for (i, gi) in g.iter_mut().enumerate() {
            *gi = y[2 * i];
        }
    }
    fn event_direction(&self, i: usize) -> Direction {
        if self.contact[i] {
            Direction::Rising
        } else {
            Direction::Falling
        }
    }
    fn on_event(&mut self, _t: f64, _y: &mut [f64], e: Event) -> EventAction {
        match e {
            Event::State(i) => self.contact[i] = !self.contact[i],
            Event::Time => {
                self.k += 1;
                self.noise = ((self.k as f64) * 12.9898).sin() * 50.0;
            }
        }
        EventAction::Continue
    }
    fn next_time_event(&self, t: f64) -> Option<f64> {
        Some(((t / 0.01 + 1e-9).floor() + 1.0) * 0.01)
    }
}

fn stand_in_y0() -> Vec<f64> {
    (0..2 * N_OSC)
        .map(|j| {
            if j % 2 == 0 {
                0.01 * (1.0 + (j as f64 * 0.37).sin())
            } else {
                0.0
            }
        })
        .collect()
}

/// Integrate `sys` over `[0, t_end]` with outputs every `dt`; returns f-evaluations.
fn run<I: Integrator, S: OdeSystem>(
    ode: &mut I,
    sys: &mut S,
    y0: &[f64],
    t_end: f64,
    dt: f64,
) -> u64 {
    ode.init(sys, 0.0, y0).expect("init");
    ode.reset_stats();
    let mut y = vec![0.0; y0.len()];
    let n = (t_end / dt).round() as usize;
    for k in 1..=n {
        let _ = ode
            .advance(sys, k as f64 * dt, OutputMode::Interpolate, &mut y)
            .expect("advance");
    }
    black_box(&y);
    ode.stats().f_evals
}

fn report(name: &str, f_evals: u64, t_end: f64) {
    eprintln!(
        "{name}: {f_evals} f-evaluations, {:.0} per simulated second",
        f_evals as f64 / t_end
    );
}

fn benches(c: &mut Criterion) {
    let e: f64 = 0.5;
    let kepler_y0 = [1.0 - e, 0.0, 0.0, ((1.0 + e) / (1.0 - e)).sqrt()];
    let period = 2.0 * PI;
    let tol = OdeOptions::with_tol(1e-8, 1e-8);

    let mut a = Adams::new(4, tol.clone()).expect("valid");
    let mut d = DormandPrince::new(4, tol.clone()).expect("valid");
    report(
        "Kepler e=0.5 Adams (one period)",
        run(&mut a, &mut Kepler, &kepler_y0, period, period / 100.0),
        period,
    );
    report(
        "Kepler e=0.5 DP5 (one period)",
        run(&mut d, &mut Kepler, &kepler_y0, period, period / 100.0),
        period,
    );
    c.bench_function("kepler_e0.5_rtol1e-8_adams_one_period", |b| {
        b.iter(|| run(&mut a, &mut Kepler, &kepler_y0, period, period / 100.0))
    });
    c.bench_function("kepler_e0.5_rtol1e-8_dopri_one_period", |b| {
        b.iter(|| run(&mut d, &mut Kepler, &kepler_y0, period, period / 100.0))
    });

    let mut a = Adams::new(2, tol.clone()).expect("valid");
    let mut d = DormandPrince::new(2, tol).expect("valid");
    report(
        "oscillator Adams (1 s)",
        run(&mut a, &mut Oscillator, &[1.0, 0.0], 1.0, 0.01),
        1.0,
    );
    report(
        "oscillator DP5 (1 s)",
        run(&mut d, &mut Oscillator, &[1.0, 0.0], 1.0, 0.01),
        1.0,
    );
    c.bench_function("oscillator_rtol1e-8_adams_1s", |b| {
        b.iter(|| run(&mut a, &mut Oscillator, &[1.0, 0.0], 1.0, 0.01))
    });
    c.bench_function("oscillator_rtol1e-8_dopri_1s", |b| {
        b.iter(|| run(&mut d, &mut Oscillator, &[1.0, 0.0], 1.0, 0.01))
    });

    let y0 = stand_in_y0();
    // A fresh system per run: its discrete state (contacts, noise) must start the same.
    let fresh = || StandIn {
        contact: [false; 8],
        noise: 0.0,
        k: 0,
    };
    let mut a = Adams::new(2 * N_OSC, OdeOptions::paper()).expect("valid");
    let mut d = DormandPrince::new(2 * N_OSC, OdeOptions::paper()).expect("valid");
    report(
        "stand-in 250 states Adams (1 s)",
        run(&mut a, &mut fresh(), &y0, 1.0, 0.01),
        1.0,
    );
    eprintln!("  {:?}", a.stats());
    report(
        "stand-in 250 states DP5 (1 s)",
        run(&mut d, &mut fresh(), &y0, 1.0, 0.01),
        1.0,
    );
    eprintln!("  {:?}", d.stats());
    c.bench_function("standin_250_paper_settings_adams_1s", |b| {
        b.iter(|| run(&mut a, &mut fresh(), &y0, 1.0, 0.01))
    });
    c.bench_function("standin_250_paper_settings_dopri_1s", |b| {
        b.iter(|| run(&mut d, &mut fresh(), &y0, 1.0, 0.01))
    });
}

criterion_group!(ode, benches);
criterion_main!(ode);
