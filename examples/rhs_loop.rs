//! Evaluates the closed-loop right-hand side of the default model at its initial state many
//! times: a small driver for profilers (`perf record`, `valgrind --tool=callgrind`). A second
//! argument T evaluates it instead at the state quiet stance reaches at T seconds (the angles
//! no longer zero, as inside a run). Further arguments `key=value` override the model as
//! `--set` does (e.g. `controller.delay_lambda=0.005` for the delayed signals' plant stage).
//!
//! ```sh
//! cargo run --release --example rhs_loop -- 100000
//! cargo run --release --example rhs_loop -- 100000 15
//! valgrind --tool=callgrind target/release/examples/rhs_loop 20000
//! cargo run --release --example rhs_loop -- 100000 0 controller.delay_lambda=0.005
//! ```

use std::hint::black_box;
use std::time::Instant;

use synmove::model::ModelFile;
use synmove::ode::{Adams, Integrator, OdeOptions, OutputMode};
use synmove::sim::scenario::{apply_model_overrides, split_set};
use synmove::sim::system::ClosedLoop;

/// This thread's CPU time \[s\].
fn thread_cpu_time() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_THREAD_CPUTIME_ID is always available
    // on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = match std::env::args().nth(1) {
        Some(s) => s.parse()?,
        None => 100_000,
    };
    let sets = std::env::args()
        .skip(3)
        .map(|s| split_set(&s))
        .collect::<Result<Vec<_>, _>>()?;
    let model = apply_model_overrides(&ModelFile::default_source(), &sets)?;
    let (mut sys, y0) = ClosedLoop::new(&model, None)?;
    let at: f64 = match std::env::args().nth(2) {
        Some(s) => s.parse()?,
        None => 0.0,
    };
    let mut ode = Adams::new(y0.len(), OdeOptions::paper())?;
    ode.init(&mut sys, 0.0, &y0)?;
    let y0 = if at > 0.0 {
        let mut y = vec![0.0; y0.len()];
        let _reached = ode.advance(&mut sys, at, OutputMode::Interpolate, &mut y)?;
        y
    } else {
        y0
    };
    let mut dydt = vec![0.0; y0.len()];
    // Twenty batches, timed by this thread's CPU time (not wall time, which counts the time
    // other work on the machine holds the core); the fastest batch is the least disturbed.
    let batch = (n / 20).max(1);
    let (mut best, mut total, mut wall) = (f64::INFINITY, 0.0, 0.0);
    for _ in 0..20 {
        let (start, start_wall) = (thread_cpu_time(), Instant::now());
        for _ in 0..batch {
            sys.derivative(at, black_box(&y0), &mut dydt, ode.history())?;
            black_box(&dydt);
        }
        let dt = thread_cpu_time() - start;
        wall += start_wall.elapsed().as_secs_f64();
        best = best.min(dt);
        total += dt;
    }
    let per = |t: f64| t / batch as f64 * 1e6;
    println!(
        "{} evaluations: fastest batch {:.3} µs each (CPU time), mean {:.3} µs, wall {:.3} µs",
        20 * batch,
        per(best),
        per(total / 20.0),
        per(wall / 20.0)
    );
    Ok(())
}
