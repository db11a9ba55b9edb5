//! Event location, restarts, time events and hard stops, for both integrators.

use synmove::ode::{
    Adams, Direction, DormandPrince, Event, EventAction, History, Integrator, OdeOptions,
    OdeSystem, Outcome, OutputMode, StepAction,
};

fn adams(dim: usize, tol: f64) -> Adams {
    Adams::new(dim, OdeOptions::with_tol(tol, tol)).expect("valid options")
}

fn dopri(dim: usize, tol: f64) -> DormandPrince {
    DormandPrince::new(dim, OdeOptions::with_tol(tol, tol)).expect("valid options")
}

// ---------------------------------------------------------------------------------------------
// Bouncing ball.

const G: f64 = 9.81;
const E: f64 = 0.9;
const H0: f64 = 1.0;

/// Ball dropped from H0 at rest, restitution E; the event is the falling zero of the height.
struct Ball {
    bounces: Vec<f64>,
}

impl OdeSystem for Ball {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64], _h: &History) {
        d[0] = y[1];
        d[1] = -G;
    }
    fn n_events(&self) -> usize {
        1
    }
    fn events(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = y[0];
    }
    fn event_direction(&self, _i: usize) -> Direction {
        Direction::Falling
    }
    fn on_event(&mut self, t: f64, y: &mut [f64], _e: Event) -> EventAction {
        self.bounces.push(t);
        y[1] *= -E;
        EventAction::Continue
    }
}

/// Analytic bounce times: t1 = √(2 H0 / G), then flights of 2 Eᵏ v1 / G with v1 = G t1.
fn bounce_times(n: usize) -> Vec<f64> {
    let t1 = (2.0 * H0 / G).sqrt();
    let v1 = G * t1;
    let mut t = vec![t1];
    for k in 1..n {
        let last = t[k - 1];
        t.push(last + 2.0 * E.powi(k as i32) * v1 / G);
    }
    t
}

fn bouncing_ball<I: Integrator>(mut ode: I, name: &str) {
    let mut ball = Ball {
        bounces: Vec::new(),
    };
    ode.init(&mut ball, 0.0, &[H0, 0.0]).expect("init");
    let exact = bounce_times(10);
    let t_end = exact[9] + 0.01;
    // A 100 Hz recorder through the bounces: the recorded height never goes below the ground
    // by more than the event time tolerance times the impact speed (≤ 4.5e-10 m).
    let mut y = [0.0; 2];
    let mut k = 1;
    loop {
        let t = 0.01 * k as f64;
        if t > t_end {
            break;
        }
        let out = ode
            .advance(&mut ball, t, OutputMode::Interpolate, &mut y)
            .expect("advance");
        assert_eq!(out, Outcome::Reached { t });
        assert!(y[0] > -1e-9, "{name}: height {} at {t}", y[0]);
        k += 1;
    }
    assert_eq!(ball.bounces.len(), 10, "{name}: {:?}", ball.bounces);
    let worst = ball
        .bounces
        .iter()
        .zip(&exact)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    println!(
        "{name}: 10 bounces, max |t − t_exact| = {worst:.2e} s; stats {:?}",
        ode.stats()
    );
    // The trajectory between bounces is a parabola, integrated and interpolated exactly by both
    // methods (Adams at order ≥ 1 integrates a linear derivative exactly, INTRP of degree ≥ 2
    // reproduces the parabola; DP5 and its order-4 extension likewise), so the bounce times
    // are limited by the root finder: each event lies within the time tolerance 1e-10 after its
    // root, and the delay carries into the later bounces. 1e-9 over ten bounces is the
    // required accuracy; observed ≤ 1.9e-10 (Adams and DP5).
    assert!(worst < 1e-9, "{name}: {worst}");
    assert_eq!(ode.stats().events, 10);
    // Held at the 1 ms maximum step, low orders are not a sign of stiffness.
    assert_eq!(ode.stats().stiffness_warnings, 0, "{name}");
}

#[test]
fn bouncing_ball_reproduces_analytic_bounce_times() {
    bouncing_ball(adams(2, 1e-8), "Adams");
    bouncing_ball(dopri(2, 1e-8), "DP5");
    // The paper's settings: the max step 1 ms changes the steps but not the result.
    bouncing_ball(
        Adams::new(2, OdeOptions::paper()).expect("valid"),
        "Adams, paper settings",
    );
}

#[test]
fn integration_restarts_at_order_one_after_an_event() {
    let mut ball = Ball {
        bounces: Vec::new(),
    };
    let mut ode = adams(2, 1e-8);
    ode.init(&mut ball, 0.0, &[H0, 0.0]).expect("init");
    let t1 = bounce_times(1)[0];
    let mut orders_before = Vec::new();
    loop {
        let out = ode.step(&mut ball, 2.0).expect("step");
        if !ball.bounces.is_empty() {
            // This step ended at the (cut) event.
            assert!((out.t() - t1).abs() < 1e-10, "{out:?}");
            break;
        }
        orders_before.push(ode.last_step().order);
    }
    assert!(
        *orders_before.iter().max().expect("steps") >= 2,
        "{orders_before:?}"
    );
    let _ = ode.step(&mut ball, 2.0).expect("step");
    assert_eq!(ode.last_step().order, 1, "fresh start after the event");
    assert_eq!(ode.last_step().t_start, ball.bounces[0]);
    assert_eq!(ode.stats().restarts, 2, "initial start + one event");
}

// ---------------------------------------------------------------------------------------------
// Direction filters.

/// Rotation (sin 2πt, cos 2πt); event g = y0 = sin 2πt with a configurable direction.
struct Sine {
    dir: Direction,
    hits: Vec<f64>,
}

impl OdeSystem for Sine {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64], _h: &History) {
        let w = 2.0 * std::f64::consts::PI;
        d[0] = w * y[1];
        d[1] = -w * y[0];
    }
    fn n_events(&self) -> usize {
        1
    }
    fn events(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = y[0];
    }
    fn event_direction(&self, _i: usize) -> Direction {
        self.dir
    }
    fn on_event(&mut self, t: f64, _y: &mut [f64], _e: Event) -> EventAction {
        self.hits.push(t);
        EventAction::Continue
    }
}

fn sine_hits<I: Integrator>(mut ode: I, dir: Direction) -> Vec<f64> {
    let mut s = Sine {
        dir,
        hits: Vec::new(),
    };
    // Start at t = 0.1 (g > 0) so that no root lies at the start.
    let w = 2.0 * std::f64::consts::PI;
    ode.init(&mut s, 0.1, &[(0.1 * w).sin(), (0.1 * w).cos()])
        .expect("init");
    let mut y = [0.0; 2];
    let _ = ode
        .advance(&mut s, 3.2, OutputMode::Interpolate, &mut y)
        .expect("advance");
    s.hits
}

#[test]
fn direction_filters_select_rising_falling_or_both() {
    let rising = [1.0, 2.0, 3.0];
    let falling = [0.5, 1.5, 2.5];
    let both = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0];
    for (dir, want) in [
        (Direction::Rising, &rising[..]),
        (Direction::Falling, &falling[..]),
        (Direction::Both, &both[..]),
    ] {
        for (name, hits) in [
            ("Adams", sine_hits(adams(2, 1e-10), dir)),
            ("DP5", sine_hits(dopri(2, 1e-10), dir)),
        ] {
            assert_eq!(hits.len(), want.len(), "{name} {dir:?}: {hits:?}");
            for (h, w) in hits.iter().zip(want) {
                // The root of the computed sine is off by its global error (≤ ~1e-9 at
                // tol 1e-10 over three periods) divided by the slope 2π, plus the 1e-10 time
                // tolerance: 1e-8 is a safe bound that still catches a wrong root.
                assert!((h - w).abs() < 1e-8, "{name} {dir:?}: {hits:?}");
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Several events in one step, simultaneous events, stop events.

/// y' = rate (a discrete state, initially 1); events y − 0.5 and y − (0.5 + 1e-4) (rising),
/// and optionally a duplicate of the first. The first event doubles the rate, which moves the
/// second root from 0.5001 to 0.50005: it must be re-evaluated after the restart.
struct Ramp {
    rate: f64,
    with_events: bool,
    duplicate: bool,
    log: Vec<(usize, f64)>,
}

impl OdeSystem for Ramp {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, _y: &[f64], d: &mut [f64], _h: &History) {
        d[0] = self.rate;
    }
    fn n_events(&self) -> usize {
        match (self.with_events, self.duplicate) {
            (false, _) => 0,
            (true, false) => 2,
            (true, true) => 3,
        }
    }
    fn events(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = y[0] - 0.5;
        g[1] = y[0] - 0.5001;
        if self.duplicate {
            g[2] = y[0] - 0.5;
        }
    }
    fn event_direction(&self, _i: usize) -> Direction {
        Direction::Rising
    }
    fn on_event(&mut self, t: f64, _y: &mut [f64], e: Event) -> EventAction {
        let Event::State(i) = e else {
            unreachable!("no time events")
        };
        self.log.push((i, t));
        if i == 0 {
            self.rate = 2.0;
        }
        EventAction::Continue
    }
}

/// Step spans of a run to t = 1, one step at a time.
fn spans<I: Integrator>(mut ode: I, sys: &mut Ramp) -> Vec<(f64, f64)> {
    ode.init(sys, 0.0, &[0.0]).expect("init");
    let mut spans = Vec::new();
    while ode.t() < 1.0 {
        let _ = ode.step(sys, 1.0).expect("step");
        let i = ode.last_step();
        spans.push((i.t_start, i.t_end));
    }
    spans
}

fn two_events<I: Integrator>(make: impl Fn() -> I, name: &str) {
    // Without events: one step covers both roots (0.5 and 0.5001), so the scenario is real.
    let mut plain = Ramp {
        rate: 1.0,
        with_events: false,
        duplicate: false,
        log: Vec::new(),
    };
    let s = spans(make(), &mut plain);
    assert!(
        s.iter().any(|&(a, b)| a < 0.5 && b > 0.5001),
        "{name}: {s:?}"
    );
    // With events the steps are the same up to the first root (same algorithm, same data),
    // so both roots fall into one step. They come in time order, and the second is located
    // on the restarted solution with the doubled rate.
    let mut ramp = Ramp {
        rate: 1.0,
        with_events: true,
        duplicate: false,
        log: Vec::new(),
    };
    let _ = spans(make(), &mut ramp);
    println!("{name}: {:?}", ramp.log);
    assert_eq!(ramp.log.len(), 2, "{name}: {:?}", ramp.log);
    assert_eq!(ramp.log[0].0, 0);
    assert_eq!(ramp.log[1].0, 1);
    // y = t is integrated exactly, so only the 1e-10 time tolerance separates the located
    // event from the root (and the first event's delay shifts the second by ≤ 1e-10).
    assert!(
        (ramp.log[0].1 - 0.5).abs() <= 1e-10,
        "{name}: {:?}",
        ramp.log
    );
    assert!(
        (ramp.log[1].1 - 0.50005).abs() <= 2e-10,
        "{name}: {:?}",
        ramp.log
    );
}

#[test]
fn two_events_in_one_step_are_handled_in_time_order() {
    two_events(|| adams(1, 1e-8), "Adams");
    two_events(|| dopri(1, 1e-8), "DP5");
}

#[test]
fn simultaneous_events_are_all_handled_in_index_order() {
    let mut ramp = Ramp {
        rate: 1.0,
        with_events: true,
        duplicate: true,
        log: Vec::new(),
    };
    let mut ode = adams(1, 1e-8);
    ode.init(&mut ramp, 0.0, &[0.0]).expect("init");
    let mut y = [0.0];
    let _ = ode
        .advance(&mut ramp, 1.0, OutputMode::Interpolate, &mut y)
        .expect("advance");
    let ids: Vec<usize> = ramp.log.iter().map(|e| e.0).collect();
    assert_eq!(ids, vec![0, 2, 1], "{:?}", ramp.log);
    assert_eq!(ramp.log[0].1, ramp.log[1].1, "same located time");
    assert_eq!(ode.stats().events, 3);
}

/// y' = 1 with a stop event at y = 0.3.
struct StopAt;

impl OdeSystem for StopAt {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, _y: &[f64], d: &mut [f64], _h: &History) {
        d[0] = 1.0;
    }
    fn n_events(&self) -> usize {
        1
    }
    fn events(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = y[0] - 0.3;
    }
    fn on_event(&mut self, _t: f64, _y: &mut [f64], _e: Event) -> EventAction {
        EventAction::Stop
    }
}

fn stop_event<I: Integrator>(mut ode: I, name: &str) {
    let mut s = StopAt;
    ode.init(&mut s, 0.0, &[0.0]).expect("init");
    let mut y = [0.0];
    let out = ode
        .advance(&mut s, 1.0, OutputMode::Interpolate, &mut y)
        .expect("advance");
    let Outcome::Stopped { t, event } = out else {
        panic!("{name}: {out:?}")
    };
    assert_eq!(event, Event::State(0));
    // At the root to the time tolerance (the event is placed at the late end of the final
    // bracket, within 1e-10 after the root), and the state is the interpolated state there.
    assert!((0.0..=1e-10).contains(&(t - 0.3)), "{name}: {t}");
    assert!((y[0] - t).abs() < 1e-14, "{name}: y = {} at {t}", y[0]);
    assert_eq!(ode.t(), t);
    // Continuing reaches the output time; the crossing is not found again.
    let out = ode
        .advance(&mut s, 1.0, OutputMode::Interpolate, &mut y)
        .expect("advance");
    assert_eq!(out, Outcome::Reached { t: 1.0 });
    assert!((y[0] - 1.0).abs() < 1e-12);
}

#[test]
fn stop_event_halts_exactly_at_the_root() {
    stop_event(adams(1, 1e-8), "Adams");
    stop_event(dopri(1, 1e-8), "DP5");
}

// ---------------------------------------------------------------------------------------------
// Scheduled time events and hard stops.

/// y' = u_k on [k·10 ms, (k+1)·10 ms) with u_k = sin(k) redrawn at the time events (a noise
/// signal); records whether f was ever evaluated with the wrong sample.
struct Noise {
    k: usize,
    misuse: usize,
    max_t: f64,
}

const DT: f64 = 0.01;

impl OdeSystem for Noise {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, _y: &[f64], d: &mut [f64], _h: &History) {
        let (lo, hi) = (self.k as f64 * DT, (self.k + 1) as f64 * DT);
        if t < lo - 1e-15 || t > hi + 1e-15 {
            self.misuse += 1;
        }
        self.max_t = self.max_t.max(t);
        d[0] = (self.k as f64).sin();
    }
    fn next_time_event(&self, t: f64) -> Option<f64> {
        // Next multiple of DT strictly after t (robust to t being a rounded multiple).
        let n = (t / DT + 1e-9).floor() as usize + 1;
        Some(n as f64 * DT)
    }
    fn on_event(&mut self, t: f64, _y: &mut [f64], e: Event) -> EventAction {
        assert_eq!(e, Event::Time);
        self.k = (t / DT).round() as usize;
        EventAction::Continue
    }
}

fn noise_run<I: Integrator>(mut ode: I, name: &str) {
    let mut s = Noise {
        k: 0,
        misuse: 0,
        max_t: 0.0,
    };
    ode.init(&mut s, 0.0, &[0.0]).expect("init");
    let mut y = [0.0];
    // Output at 30 ms steps, not aligned with every time event.
    let mut t = 0.0;
    for _ in 0..33 {
        t += 0.03;
        let _ = ode
            .advance(&mut s, t, OutputMode::Interpolate, &mut y)
            .expect("advance");
    }
    let exact: f64 = {
        let full = (t / DT).floor() as usize;
        let mut acc: f64 = (0..full).map(|k| (k as f64).sin() * DT).sum();
        acc += (full as f64).sin() * (t - full as f64 * DT);
        acc
    };
    println!("{name}: y({t}) = {} vs {exact}, {:?}", y[0], ode.stats());
    assert_eq!(s.misuse, 0, "{name}: f evaluated across a time event");
    // y is piecewise linear and integrated exactly piece by piece: only round-off remains.
    assert!((y[0] - exact).abs() < 1e-12, "{name}");
    assert_eq!(
        ode.stats().time_events,
        99,
        "{name}: events at 10, 20, …, 990 ms"
    );
}

#[test]
fn scheduled_time_events_are_hit_exactly() {
    noise_run(adams(1, 1e-8), "Adams");
    noise_run(dopri(1, 1e-8), "DP5");
}

/// y' = 1 + sin(k), k counting the changes made after every `every`-th accepted step
/// ([`OdeSystem::after_step`]), with or without a restart; the change times are recorded, so
/// the exact solution Σ (1 + sin k)·(t_{k+1} − t_k) is known.
struct StepNoise {
    every: usize,
    restart: bool,
    steps: usize,
    k: usize,
    switches: Vec<f64>,
}

impl OdeSystem for StepNoise {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, _y: &[f64], d: &mut [f64], _h: &History) {
        d[0] = 1.0 + (self.k as f64).sin();
    }
    fn after_step(&mut self, t: f64) -> StepAction {
        self.steps += 1;
        if self.steps < self.every {
            return StepAction::Unchanged;
        }
        self.steps = 0;
        self.k += 1;
        self.switches.push(t);
        if self.restart {
            StepAction::Restart
        } else {
            StepAction::Continue
        }
    }
}

/// The options of the paper's runs at a tolerance of 1e-8: h_max = 1 ms keeps the steps short
/// on the piecewise-constant slopes.
fn capped(tol: f64) -> OdeOptions {
    OdeOptions {
        h_max: 1e-3,
        ..OdeOptions::with_tol(tol, tol)
    }
}

/// Runs [`StepNoise`] and returns the error against the exact solution and the changes per
/// second of simulated time.
fn step_noise_run<I: Integrator>(mut ode: I, restart: bool, name: &str) -> (f64, f64) {
    let mut s = StepNoise {
        every: 10,
        restart,
        steps: 0,
        k: 0,
        switches: Vec::new(),
    };
    ode.init(&mut s, 0.0, &[0.0]).expect("init");
    let mut y = [0.0];
    let t_end = if restart { 0.5 } else { 0.05 };
    let _ = ode
        .advance(&mut s, t_end, OutputMode::HardStop, &mut y)
        .expect("advance");
    let mut exact = 0.0;
    let mut from = 0.0;
    for (k, &t) in s.switches.iter().enumerate() {
        exact += (1.0 + (k as f64).sin()) * (t - from);
        from = t;
    }
    exact += (1.0 + (s.switches.len() as f64).sin()) * (t_end - from);
    let st = ode.stats();
    println!(
        "{name}, restart {restart}: {} changes, y = {} vs {exact}, {st:?}",
        s.switches.len(),
        y[0]
    );
    assert_eq!(st.step_events, s.switches.len() as u64, "{name}");
    let restarts = if restart {
        1 + s.switches.len() as u64
    } else {
        1
    };
    assert_eq!(st.restarts, restarts, "{name}");
    // Every change comes after `every` accepted steps (the last stretch may be shorter).
    assert_eq!(st.steps as usize / s.every, s.switches.len(), "{name}");
    assert!(
        s.switches.len() >= 5,
        "{name}: {} changes",
        s.switches.len()
    );
    ((y[0] - exact).abs(), s.switches.len() as f64 / t_end)
}

/// The exact solution of [`StepNoise`] at `t` from its recorded change times.
fn step_noise_exact(switches: &[f64], t: f64) -> f64 {
    let mut y = 0.0;
    let mut from = 0.0;
    for (k, &ts) in switches.iter().enumerate() {
        if ts >= t {
            return y + (1.0 + (k as f64).sin()) * (t - from);
        }
        y += (1.0 + (k as f64).sin()) * (ts - from);
        from = ts;
    }
    y + (1.0 + (switches.len() as f64).sin()) * (t - from)
}

/// Outputs that fall inside the step after which the system changes are read from that step
/// (the right-hand side it was taken with), not from the restarted method.
#[test]
fn outputs_inside_a_step_come_before_the_change_at_its_end() {
    for restart in [true, false] {
        let mut s = StepNoise {
            every: 3,
            restart,
            steps: 0,
            k: 0,
            switches: Vec::new(),
        };
        let mut ode = Adams::new(1, capped(1e-8)).expect("valid options");
        ode.init(&mut s, 0.0, &[0.0]).expect("init");
        let mut y = [0.0];
        let mut worst = 0.0f64;
        // Outputs every 0.37 ms, not aligned with the steps.
        let outputs: Vec<f64> = (1..=40).map(|i| f64::from(i) * 3.7e-4).collect();
        let mut got = Vec::new();
        for &t in &outputs {
            let _ = ode
                .advance(&mut s, t, OutputMode::Interpolate, &mut y)
                .expect("advance");
            got.push(y[0]);
        }
        // The changes are known only now; every output must match the pieces they bound.
        for (&t, &v) in outputs.iter().zip(&got) {
            worst = worst.max((v - step_noise_exact(&s.switches, t)).abs());
        }
        assert!(s.switches.len() >= 5, "{} changes", s.switches.len());
        let tol = if restart { 1e-12 } else { 1e-6 };
        assert!(worst < tol, "restart {restart}: worst output error {worst}");
    }
}

#[test]
fn changes_after_accepted_steps_are_integrated_piece_by_piece() {
    let adams = || Adams::new(1, capped(1e-8)).expect("valid options");
    let dopri = || DormandPrince::new(1, capped(1e-8)).expect("valid options");
    // With a restart, y is piecewise linear and each piece is integrated exactly: round-off.
    let (e, rate_restarted) = step_noise_run(adams(), true, "Adams");
    assert!(e < 1e-12, "Adams with restarts: error {e}");
    let (e, _) = step_noise_run(dopri(), true, "DP5");
    assert!(e < 1e-12, "DP5 with restarts: error {e}");
    // Without one, Adams carries its differences across each jump; the error control rejects
    // and shortens the steps until the local error is within the tolerance again, so the
    // global error stays of the order of the tolerance (1e-8) times the number of jumps — but
    // the steps after a jump are so short that the next change, ten steps later, comes much
    // sooner: the changes feed on themselves.
    let (e, rate_carried) = step_noise_run(adams(), false, "Adams");
    assert!(e < 1e-6, "Adams without restarts: error {e}");
    // Dormand–Prince carries nothing but its first stage, which it evaluates afresh after the
    // change: each piece exact again.
    let (e, _) = step_noise_run(dopri(), false, "DP5");
    assert!(e < 1e-12, "DP5 without restarts: error {e}");
    assert!(
        rate_carried > 10.0 * rate_restarted,
        "changes per second: {rate_carried} carried on, {rate_restarted} restarted"
    );
}

#[test]
fn hard_stop_never_passes_the_output_time() {
    // No time events: make them far away.
    struct Free(f64);
    impl OdeSystem for Free {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64], _h: &History) {
            self.0 = self.0.max(t);
            d[0] = -y[0];
        }
    }
    let mut s = Free(0.0);
    let mut ode = adams(1, 1e-8);
    ode.init(&mut s, 0.0, &[1.0]).expect("init");
    let mut y = [0.0];
    let _ = ode
        .advance(&mut s, 0.37, OutputMode::HardStop, &mut y)
        .expect("advance");
    assert!(s.0 <= 0.37, "f evaluated at {}", s.0);
    assert_eq!(ode.t(), 0.37, "the last step ends on the stop");
    assert!((y[0] - (-0.37f64).exp()).abs() < 1e-8);
    // The interpolating mode steps past the output time.
    let _ = ode
        .advance(&mut s, 0.74, OutputMode::Interpolate, &mut y)
        .expect("advance");
    assert!(ode.t() > 0.74, "{}", ode.t());
    assert!((y[0] - (-0.74f64).exp()).abs() < 1e-8);
}
