//! `synmove stability`: the closed loop linearised at its initial state.

use std::path::Path;

use anyhow::{Context, Result};
use synmove::ode::{Adams, Integrator, OdeOptions, OdeSystem};
use synmove::sim::stability::{linearise, modes};
use synmove::sim::{ClosedLoop, Scenario};

/// Prints the `count` fastest-growing modes of the scenario's closed loop at t = 0 (contacts in
/// their initial phases), each with its growth rate, frequency and dominant states.
pub fn stability(
    scenario: &str,
    sets: &[String],
    model: Option<&Path>,
    count: usize,
) -> Result<()> {
    let sc = Scenario::load(scenario, sets, model)
        .with_context(|| format!("cannot load scenario {scenario}"))?;
    let (mut sys, y0) =
        ClosedLoop::new(&sc.model, None).context("cannot set up the closed loop")?;
    // An integrator only for its (empty) history: delays read the initial state.
    let mut ode = Adams::new(y0.len(), OdeOptions::paper())?;
    ode.init(&mut sys, 0.0, &y0)
        .context("evaluating the initial state")?;
    let j = linearise(&mut sys, 0.0, &y0, ode.history(), 1e-7)?;
    let m = modes(&j, 4)?;
    let unstable = m.iter().filter(|x| x.growth_rate > 0.0).count();
    println!(
        "{}: {} states, {unstable} unstable mode(s) at t = 0 (growth rate σ: the mode grows as e^(σt))",
        sc.name,
        y0.len()
    );
    println!(
        "{:>10} {:>10} {:>9}  dominant states (relative weight)",
        "σ [1/s]", "ω [rad/s]", "f [Hz]"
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
    Ok(())
}
