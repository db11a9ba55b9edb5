//! The soak: 600 s of quiet stance at the paper's tolerances (Adams, rtol = atol = 1e-6, h_max
//! = 1 ms). It stands, its COM error stays bounded, its mean posture does not drift, the energy
//! balance of the multibody part closes, and the memory stays flat but for the trace.
//!
//! `cargo test --release --test soak -- --ignored --nocapture` (about two minutes); the
//! duration is `SYNMOVE_SOAK_S` (default 600 s).
//!
//! **Energy balance.** For Eq. (1), d(T + V)/dt = q̇ᵀ T exactly, T the generalised force of the
//! muscles, the joint limits and bushings and the contacts (gravity's work is −ΔV). The run
//! records T, V and the three powers ([`synmove::sim::ClosedLoop::element_powers`]) at 1 kHz;
//! the works are their trapezoid integrals. The residual ΔE − ΣW then has two sources: the
//! integrator's error (a local relative tolerance of 1e-6 on the velocities, whose effect on
//! ΔE is of the order of 1e-6 of the energy exchanged) and the quadrature's, O(h²·P̈/12) per
//! unit time with h = 1 ms, which dominates where the powers change within milliseconds (the
//! contacts' stiff springs and the jumps at contact and limit events). Both are measured
//! against the energy exchanged, ∫ Σ|P_i| dt. At t = 0 the body sits on its contact springs,
//! and their damping takes up the start within the first millisecond, faster than 1 kHz
//! resolves (sampled at 1 kHz, that millisecond leaves a residual of 7 mJ, half the energy it
//! exchanges); so the soak's balance runs from t = 1 s, and the start is balanced apart, its
//! first 0.1 s recorded at 100 kHz. The bounds are the quadrature's: a power varying with a
//! period τ is integrated by the trapezoid rule to (π h/τ)²/12 of it; for the soak's 1 kHz and
//! the stance's slowest contact and sway transients after the start (τ ≥ 100 ms) that is
//! 1e-4, bounded at 1e-3; for the landing's 100 kHz and its sub-millisecond transient
//! (τ ≈ 0.3 ms) about 1e-3, bounded at 1e-2. A residual beyond them is a missing or
//! miscounted force.

use std::time::Instant;

use synmove::sim::Scenario;

/// The resident set size of this process \[bytes\] (Linux `/proc/self/statm`).
fn rss_bytes() -> Option<f64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: f64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096.0)
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len().max(1) as f64
}

/// Trapezoid integral of `y` over uniform samples of spacing `h`, as a running sum (one value
/// per sample, starting at 0).
fn running_integral(y: &[f64], h: f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(y.len());
    let mut acc = 0.0;
    out.push(0.0);
    for w in y.windows(2) {
        acc += 0.5 * h * (w[0] + w[1]);
        out.push(acc);
    }
    out
}

/// The energy balance of the first 0.1 s, recorded at 100 kHz: at t = 0 the body sits on its
/// contact springs at their static deflection, and the first millisecond's transient (the
/// contacts' damping taking up the landing) is faster than the soak's 1 kHz samples resolve.
/// Returns the residual over the energy exchanged, and that energy \[J\].
fn landing_balance() -> (f64, f64) {
    let rate = 100_000.0;
    let mut sc = Scenario::load("stance", &[], None).expect("stance loads");
    sc.run.duration = 0.1;
    sc.run.rate_hz = rate;
    sc.run.record = vec!["power.*".into(), "energy.*".into()];
    let r = sc.simulate(&mut |_| {}).expect("the run starts");
    assert!(r.completed(), "{:?}", r.ending_error());
    let col = |n: &str| r.trace.column(n).unwrap_or_else(|| panic!("{n}"));
    let p: Vec<Vec<f64>> = ["power.actuation", "power.passive", "power.contact"]
        .iter()
        .map(|n| col(n))
        .collect();
    let (ke, pe) = (col("energy.kinetic"), col("energy.potential"));
    let h = 1.0 / rate;
    let n = ke.len() - 1;
    let work: f64 = p.iter().map(|p| running_integral(p, h)[n]).sum();
    let abs: Vec<f64> = (0..=n)
        .map(|i| p.iter().map(|p| p[i].abs()).sum())
        .collect();
    let exchanged = running_integral(&abs, h)[n];
    let de = (ke[n] + pe[n]) - (ke[0] + pe[0]);
    ((de - work).abs() / exchanged, exchanged)
}

/// 600 s of quiet stance (module docs). The bounds, each with its reason:
///
/// - it stands the whole time (no fall, no integration failure);
/// - |COM error| ≤ 5 cm throughout (the first seconds' lean from the initial posture included):
///   `golden/paper.toml`'s standing bound on the pelvis, applied to the COM; the toes are about
///   11 cm ahead of the ankles, so a COM that far ahead of its set-point is still over the feet;
/// - no drift of the mean posture: the means of the leg FE angles over the last minute are
///   within 0.1° of those over the second minute, and the pelvis's and the COM's mean x within
///   2 mm — well below the sway of the first seconds (degrees, centimetres), so a slow creep
///   of the posture (a leaking integrator state, a contact anchor sliding) would show;
/// - the energy balance closes, from t = 1 s on, to 1e-3 of the energy exchanged, and over the
///   landing (the first 0.1 s, sampled at 100 kHz) to 1e-2 (module docs);
/// - the memory grows by the trace alone, to 16 MiB: the loop allocates nothing per step, so
///   anything beyond the trace's samples would be a leak.
#[test]
#[ignore = "600 s of simulated stance, about two minutes: run with --ignored"]
fn six_hundred_seconds_of_stance_stand_without_drift_with_the_energy_balanced() {
    let duration: f64 = std::env::var("SYNMOVE_SOAK_S")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(600.0);
    let rate = 1000.0;
    let mut sc = Scenario::load("stance", &[], None).expect("stance loads");
    sc.run.duration = duration;
    sc.run.rate_hz = rate;
    sc.run.record = [
        "com_err",
        "com.x",
        "pelvis.x",
        "q.Hp_FE_l",
        "q.Kn_FE_l",
        "q.An_FE_l",
        "power.*",
        "energy.*",
    ]
    .iter()
    .map(|s| (*s).to_string())
    .collect();
    let n_cols = 1 + 6 + 3 + 2;
    let mut memory: Vec<(f64, f64)> = Vec::new();
    let mut next = 0.0;
    let wall = Instant::now();
    let result = sc
        .simulate(&mut |t| {
            if t >= next {
                if let Some(r) = rss_bytes() {
                    memory.push((t, r));
                }
                next += 10.0;
            }
        })
        .expect("the run starts");
    let wall = wall.elapsed().as_secs_f64();
    assert!(
        result.completed(),
        "stance must stand {duration} s: {:?}",
        result.ending_error()
    );
    let tr = &result.trace;
    let col = |n: &str| tr.column(n).unwrap_or_else(|| panic!("{n} recorded"));
    let h = 1.0 / rate;

    // The COM error, whole run.
    let com_err_max = col("com_err").iter().fold(0.0f64, |m, x| m.max(x.abs()));

    // The mean posture: second minute against the last.
    let minute = |x: &[f64], from: f64| {
        let a = (from * rate).round() as usize;
        let b = (((from + 60.0) * rate).round() as usize).min(x.len());
        mean(&x[a.min(b)..b])
    };
    let last = (duration - 60.0).max(60.0);
    let mut drift = Vec::new();
    for (n, scale, unit) in [
        ("q.Hp_FE_l", 1f64.to_degrees(), "deg"),
        ("q.Kn_FE_l", 1f64.to_degrees(), "deg"),
        ("q.An_FE_l", 1f64.to_degrees(), "deg"),
        ("pelvis.x", 1000.0, "mm"),
        ("com.x", 1000.0, "mm"),
    ] {
        let x = col(n);
        drift.push((n, (minute(&x, last) - minute(&x, 60.0)) * scale, unit));
    }

    // The energy balance.
    let (p_act, p_pas, p_con) = (
        col("power.actuation"),
        col("power.passive"),
        col("power.contact"),
    );
    let (ke, pe) = (col("energy.kinetic"), col("energy.potential"));
    let w: Vec<Vec<f64>> = [&p_act, &p_pas, &p_con]
        .iter()
        .map(|p| running_integral(p, h))
        .collect();
    let abs_sum: Vec<f64> = (0..p_act.len())
        .map(|i| p_act[i].abs() + p_pas[i].abs() + p_con[i].abs())
        .collect();
    let exchanged = running_integral(&abs_sum, h);
    let n = ke.len() - 1;
    let a = (rate as usize).min(n); // t = 1 s: after the landing (below)
    let de = (ke[n] + pe[n]) - (ke[a] + pe[a]);
    let work = (w[0][n] - w[0][a]) + (w[1][n] - w[1][a]) + (w[2][n] - w[2][a]);
    let exchanged_run = exchanged[n] - exchanged[a];
    let rel = (de - work).abs() / exchanged_run;
    let (rel_land, exchanged_land) = landing_balance();

    // The memory: growth beyond the trace's bytes written so far.
    let trace_bytes = |t: f64| (t * rate + 1.0) * n_cols as f64 * 8.0;
    let (t0, r0) = memory.first().copied().unwrap_or((0.0, 0.0));
    let excess = memory
        .iter()
        .map(|&(t, r)| (r - r0) - (trace_bytes(t) - trace_bytes(t0)))
        .fold(0.0f64, f64::max);
    let (t1, r1) = memory.last().copied().unwrap_or((0.0, 0.0));

    eprintln!(
        "soak: {duration} s of stance in {wall:.1} s wall ({:.1}× real time), {} steps, {} f-evaluations",
        duration / wall,
        result.stats.steps,
        result.stats.f_evals
    );
    eprintln!("  max |COM error| {:.2} mm", com_err_max * 1000.0);
    for (n, d, u) in &drift {
        eprintln!("  mean {n}, last minute − second minute: {d:+.4} {u}");
    }
    eprintln!(
        "  energy, t = 1 s … {duration} s: ΔE = {de:+.4} J; works: actuation {:+.4} J, limits and bushings {:+.4} J, contacts {:+.4} J; exchanged {exchanged_run:.4} J; residual {:+.3e} J, {rel:.2e} of the exchanged",
        w[0][n] - w[0][a],
        w[1][n] - w[1][a],
        w[2][n] - w[2][a],
        de - work,
    );
    eprintln!(
        "  energy, the landing (t = 0 … 0.1 s at 100 kHz): residual {rel_land:.2e} of the {exchanged_land:.4} J exchanged"
    );
    let late = &col("com_err")[(60.0 * rate) as usize..];
    eprintln!(
        "  max |COM error| after the first minute {:.3} mm",
        late.iter().fold(0.0f64, |m, x| m.max(x.abs())) * 1000.0
    );
    eprintln!(
        "  memory: RSS {:.1} MiB at t = {t0} s, {:.1} MiB at t = {t1} s; the trace {:.1} MiB; growth beyond the trace {:.2} MiB",
        r0 / 1048576.0,
        r1 / 1048576.0,
        trace_bytes(t1) / 1048576.0,
        excess / 1048576.0
    );
    assert!(com_err_max <= 0.05, "max |COM error| {com_err_max} m");
    for (n, d, u) in &drift {
        let bound = if *u == "deg" { 0.1 } else { 2.0 };
        assert!(d.abs() <= bound, "{n} drifted {d} {u}");
    }
    assert!(rel <= 1e-3, "energy residual {rel:.3e} of the exchanged");
    assert!(rel_land <= 1e-2, "landing's energy residual {rel_land:.3e}");
    assert!(
        excess <= 16.0 * 1048576.0,
        "memory grew {excess} B beyond the trace"
    );
}
