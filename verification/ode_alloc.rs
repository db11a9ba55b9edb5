//! Stepping allocates nothing: a counting global allocator around a loop of `advance` calls
//! with state events, time events and delayed reads, after a warm-up.

use synmove::ode::{
    Adams, Direction, DormandPrince, Event, EventAction, History, Integrator, OdeOptions,
    OdeSystem, OutputMode,
};

#[path = "alloc_counter.rs"]
mod alloc_counter;

#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

/// Ball on a spring-damper "ground" with a contact switch, a delayed velocity feedback and a
/// 10 ms noise sample: the event/time-event/history paths of the closed loop in miniature.
struct Mini {
    contact: bool,
    noise: f64,
    k: u64,
    delayed: f64,
}

impl OdeSystem for Mini {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64], h: &History) {
        self.delayed = h.eval_component(t - 0.02, 1);
        d[0] = y[1];
        let ground = if self.contact {
            -2000.0 * y[0] - 10.0 * y[1]
        } else {
            0.0
        };
        d[1] = -9.81 + ground - 0.1 * self.delayed + self.noise;
    }
    fn n_events(&self) -> usize {
        1
    }
    fn events(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = y[0];
    }
    fn event_direction(&self, _i: usize) -> Direction {
        if self.contact {
            Direction::Rising
        } else {
            Direction::Falling
        }
    }
    fn on_event(&mut self, _t: f64, _y: &mut [f64], e: Event) -> EventAction {
        match e {
            Event::State(_) => self.contact = !self.contact,
            Event::Time => {
                self.k += 1;
                // Deterministic pseudo-noise without allocation.
                self.noise = ((self.k as f64) * 12.9898).sin() * 0.5;
            }
        }
        EventAction::Continue
    }
    fn next_time_event(&self, t: f64) -> Option<f64> {
        Some(((t / 0.01 + 1e-9).floor() + 1.0) * 0.01)
    }
}

fn run<I: Integrator>(mut ode: I, name: &str) {
    let mut s = Mini {
        contact: false,
        noise: 0.0,
        k: 0,
        delayed: 0.0,
    };
    ode.init(&mut s, 0.0, &[0.5, 0.0]).expect("init");
    let mut y = [0.0; 2];
    let mut t = 0.0;
    // Warm-up: fills the history ring once.
    for _ in 0..100 {
        t += 0.01;
        let _ = ode
            .advance(&mut s, t, OutputMode::Interpolate, &mut y)
            .expect("advance");
    }
    let stats_before = ode.stats().clone();
    let ((), allocations) = alloc_counter::count_allocations(|| {
        for _ in 0..300 {
            t += 0.01;
            let _ = ode
                .advance(&mut s, t, OutputMode::Interpolate, &mut y)
                .expect("advance");
        }
    });
    let st = ode.stats();
    let (steps, events, times) = (
        st.steps - stats_before.steps,
        st.events - stats_before.events,
        st.time_events - stats_before.time_events,
    );
    println!(
        "{name}: {steps} steps, {events} events, {times} time events, {} allocations",
        allocations
    );
    assert!(
        steps > 300 && events > 2 && times >= 299,
        "{name}: the loop exercised little"
    );
    assert_eq!(allocations, 0, "{name}: stepping allocated");
}

#[test]
fn stepping_allocates_nothing() {
    let opts = OdeOptions {
        history_steps: 500,
        ..OdeOptions::paper()
    };
    run(Adams::new(2, opts.clone()).expect("valid"), "Adams");
    run(DormandPrince::new(2, opts).expect("valid"), "DP5");
}
