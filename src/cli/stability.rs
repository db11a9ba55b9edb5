//! `synmove stability`: the closed loop linearised at its initial state or at a time of its run.

use std::path::Path;

use anyhow::{Context, Result, bail};
use nalgebra::DMatrix;
use synmove::ode::{Adams, History, Integrator, OdeSystem, OutputMode};
use synmove::plant::muscle::Branch;
use synmove::sim::stability::{BranchHold, Mode, linearise_closed_loop, modes, modes_scaled};
use synmove::sim::{ClosedLoop, Scenario};

/// Prints the `count` fastest-growing modes of the scenario's closed loop at t = 0 (contacts in
/// their initial phases), or at `at` after integrating the loop there (contacts in the phases
/// they have then), each with its growth rate, frequency and dominant states.
pub fn stability(
    scenario: &str,
    sets: &[String],
    model: Option<&Path>,
    count: usize,
    at: Option<f64>,
    raw: bool,
    hold: BranchHold,
) -> Result<()> {
    let sc = Scenario::load(scenario, sets, model)
        .with_context(|| format!("cannot load scenario {scenario}"))?;
    let noise = sc.noise;
    let (mut sys, y0) =
        ClosedLoop::new(&sc.model, noise).context("cannot set up the closed loop")?;
    let t = at.unwrap_or(0.0);
    if !(t >= 0.0 && t.is_finite()) {
        bail!("--at must be a finite time ≥ 0 (got {t})");
    }
    let (ode, y) = integrate_to(&sc, &mut sys, &y0, t)?;
    sys.observe(t, &y, ode.history())
        .context("evaluating the state at --at")?;
    let (at_zero, at_one) = clipped_stimulations(&sys);
    // The torque concepts' demand against what the muscles can make at this state (read
    // before the linearisation evaluates the loop at perturbed states).
    let reach_table = reach_table(&sys, &y)?;
    let (sigma_max, j, held) = linearise_held(&mut sys, t, &y, ode.history(), hold)?;
    let v_min = sys
        .l_ce_dot()
        .iter()
        .fold(f64::INFINITY, |m, v| m.min(v.abs()));
    let scale: Vec<f64> = (0..y.len())
        .map(|i| sys.state_name(i).map_or(1.0, |n| typical_magnitude(&n)))
        .collect();
    let m = modes_scaled(&j, 4, if raw { None } else { Some(&scale) })?;
    // Integral states without feedback give eigenvalues 0 up to the difference quotient's
    // error (about 1e-9 1/s): count a mode as unstable from σ > 1e-6 1/s.
    let unstable = m.iter().filter(|x| x.growth_rate > 1e-6).count();
    println!(
        "{}: {} states, {unstable} unstable mode(s) at t = {t} s (growth rate σ: the mode grows as e^(σt))",
        sc.name,
        y0.len()
    );
    print_clipped(&at_zero, &at_one);
    print!("{reach_table}");
    let eccentric = held.iter().filter(|b| **b == Branch::Eccentric).count();
    println!(
        "force–velocity branches held ({}): {} concentric, {eccentric} eccentric (smallest |l̇_CE| \
         {v_min:.1e} m/s); fastest growth σ by hold: {}",
        hold.name(),
        held.len() - eccentric,
        sigma_max
            .iter()
            .map(|(h, s)| format!("{} {s:.3}", h.name()))
            .collect::<Vec<_>>()
            .join(", ")
    );
    print_modes(&sys, &m, count, raw);
    Ok(())
}

/// The loop's integrator started at `y0`, and the state at `t` (`y0` for t = 0), reached
/// output interval by output interval as a run advances.
fn integrate_to(
    sc: &Scenario,
    sys: &mut ClosedLoop,
    y0: &[f64],
    t: f64,
) -> Result<(Adams, Vec<f64>)> {
    let mut opts = sc.run.ode.clone();
    opts.history_steps = opts.history_steps.max(sys.history_steps_needed(opts.h_max));
    let mut ode = Adams::new(y0.len(), opts)?;
    ode.init(sys, 0.0, y0)
        .context("evaluating the initial state")?;
    let mut y = y0.to_vec();
    if t > 0.0 {
        // Output interval by output interval, as a run advances: the step budget `max_steps`
        // is per call, and the scenario's is sized for one output interval.
        let rate = sc.run.rate_hz;
        if !(rate > 0.0 && rate.is_finite()) {
            bail!("output.rate_hz must be finite and > 0 (got {rate})");
        }
        let dt = 1.0 / rate;
        let n = (t / dt).ceil().max(1.0) as u64;
        for i in 1..=n {
            let ti = if i == n { t } else { i as f64 * dt };
            if let Err(e) = ode.advance(sys, ti, OutputMode::Interpolate, &mut y) {
                let err = sys
                    .take_fault()
                    .map_or_else(|| e.to_string(), |f| f.to_string());
                bail!("the run did not reach t = {t} s: {err}");
            }
        }
    }
    Ok((ode, y))
}

/// The MTUs whose stimulation the controller drives past [0, 1] (at 0, at 1): clipped, they
/// pass no feedback at this state, so the linearised loop runs without them.
fn clipped_stimulations(sys: &ClosedLoop) -> (Vec<String>, Vec<String>) {
    let (mut at_zero, mut at_one) = (Vec::new(), Vec::new());
    for (k, &u) in sys.controller.signals().u_unclipped.iter().enumerate() {
        let name = sys
            .plant
            .muscles
            .mtus
            .get(k)
            .map_or("?", |m| m.name.as_str());
        if u <= 0.0 {
            at_zero.push(name.to_string());
        } else if u >= 1.0 {
            at_one.push(name.to_string());
        }
    }
    (at_zero, at_one)
}

/// The fastest growth rate σ of the loop under each branch hold.
type SigmaByHold = Vec<(BranchHold, f64)>;

/// The loop linearised with each MTU held on one force–velocity branch ([`BranchHold`]):
/// l̇_CE is not differentiable where it changes sign, and near rest a difference quotient
/// straddling that kink shows modes neither branch has. The fastest growth under each hold
/// tells whether the verdict depends on the branch; returned with the Jacobian under `hold`
/// and the branches it held.
fn linearise_held(
    sys: &mut ClosedLoop,
    t: f64,
    y: &[f64],
    history: &History,
    hold: BranchHold,
) -> Result<(SigmaByHold, DMatrix<f64>, Vec<Branch>)> {
    let mut sigma_max = Vec::new();
    let mut chosen = None;
    for h in BranchHold::ALL {
        let (jh, held) = linearise_closed_loop(sys, t, y, history, 1e-7, h)?;
        let top = modes(&jh, 1)?.first().map_or(f64::NAN, |m| m.growth_rate);
        sigma_max.push((h, top));
        if h == hold {
            chosen = Some((jh, held));
        }
    }
    let Some((j, held)) = chosen else {
        bail!("no linearisation for the branch hold {}", hold.name());
    };
    Ok((sigma_max, j, held))
}

/// The line naming the MTUs whose stimulation is clipped, or that none is.
fn print_clipped(at_zero: &[String], at_one: &[String]) {
    if at_zero.is_empty() && at_one.is_empty() {
        println!("no stimulation clipped at this state");
    } else {
        let list = |v: &[String], limit: &str| {
            if v.is_empty() {
                String::new()
            } else {
                format!(" at {limit}: {}", v.join(", "))
            }
        };
        println!(
            "stimulation clipped (no feedback through these MTUs in the linearisation){}{}",
            list(at_zero, "u = 0"),
            list(at_one, "u = 1")
        );
    }
}

/// The table of the first `count` modes: growth rate, frequency and dominant states.
fn print_modes(sys: &ClosedLoop, m: &[Mode], count: usize, raw: bool) {
    println!(
        "{:>10} {:>10} {:>9}  dominant states (relative weight{})",
        "σ [1/s]",
        "ω [rad/s]",
        "f [Hz]",
        if raw {
            ", raw units"
        } else {
            ", each state over its typical magnitude"
        }
    );
    for mode in m.iter().take(count) {
        let names: Vec<String> = mode
            .dominant
            .iter()
            .map(|(i, w)| {
                let name = sys
                    .state_name(*i)
                    .map_or_else(|| i.to_string(), |c| c.to_string());
                format!("{name} {w:.2}")
            })
            .collect();
        println!(
            "{:>10.3} {:>10.3} {:>9.3}  {}",
            mode.growth_rate,
            mode.angular_frequency,
            mode.angular_frequency / std::f64::consts::TAU,
            names.join(", ")
        );
    }
}

/// The torque-controlled DoFs' τ^des and τ_MTU against the muscles' isometric reach
/// ([`ClosedLoop::torque_reach`]) at the state `y` the loop last evaluated, as printed lines.
fn reach_table(sys: &ClosedLoop, y: &[f64]) -> Result<String> {
    let torque_dofs = sys.controller.torque_dofs();
    if torque_dofs.is_empty() {
        return Ok(String::new());
    }
    let mut reach = vec![(0.0, 0.0); sys.actuated().len()];
    sys.torque_reach(y, &mut reach)?;
    let sig = sys.controller.signals();
    let names = &sys.controller.layout().dof_names;
    let mut out = String::from(
        "torque demand against the muscles' isometric reach (CE lengths held, each MTU at u = 0 \
         or 1), N m:\n",
    );
    out.push_str(&format!(
        "{:>10} {:>9} {:>9}  {:>20}\n",
        "DoF", "τ^des", "τ_MTU", "reach"
    ));
    for &d in torque_dofs {
        let (lo, hi) = reach[d];
        let want = sig.tau_des[d];
        let flag = if want < lo || want > hi {
            "  τ^des out of reach"
        } else {
            ""
        };
        out.push_str(&format!(
            "{:>10} {:>9.2} {:>9.2}  [{:>8.2}, {:>8.2}]{flag}\n",
            names[d],
            want,
            sys.tau_mtu()[d],
            lo,
            hi
        ));
    }
    Ok(out)
}

/// A typical magnitude of a closed-loop state, by its name (`SimLayout` and the controller's
/// state names), for comparing a mode's components across units: 0.1 rad (1 cm) of a position,
/// 1 rad/s (0.1 m/s) of a velocity, 1 % of 10 cm of CE length, 0.1 of γ, 1 N m of a
/// torque-PID state, 0.01 rad of an angle-PID integral.
fn typical_magnitude(name: &str) -> f64 {
    let base =
        |n: &str| n.starts_with("base_x") || n.starts_with("base_y") || n.starts_with("base_z");
    if let Some(n) = name.strip_prefix("q.") {
        if base(n) { 0.01 } else { 0.1 }
    } else if let Some(n) = name.strip_prefix("qd.") {
        if base(n) { 0.1 } else { 1.0 }
    } else if name.starts_with("l_ce.") {
        1e-3
    } else if name.starts_with("gamma.") {
        0.1
    } else if name.starts_with("ctrl.int_tau.") || name.starts_with("ctrl.filter_tau.") {
        1.0
    } else if name.starts_with("ctrl.") {
        0.01
    } else {
        1.0
    }
}
