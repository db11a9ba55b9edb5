//! Sensor delays in the closed loop: with δ_θ ≠ 0 on a DoF, the angle the controller senses is
//! the integrator's history of that angle δ_θ earlier (Eq. 15), not the current one.

use synmove::model::ModelFile;
use synmove::ode::{Adams, Integrator, OdeOptions, OutputMode};
use synmove::sim::scenario::{apply_model_overrides, split_set};
use synmove::sim::system::ClosedLoop;

#[test]
fn delayed_angles_are_read_from_the_history() {
    let delay = 0.01;
    // δ_θ = 10 ms on the left ankle's controller entry, through the `--set` mechanism.
    let file = apply_model_overrides(
        &ModelFile::default_source(),
        &[split_set(&format!("controller.dof[An_FE_l].delay_theta={delay}")).expect("key=value")],
    )
    .expect("valid");
    let (mut sys, y0) = ClosedLoop::new(&file, None).expect("closed loop");
    let opts = OdeOptions {
        history_steps: sys.history_steps_needed(1e-3),
        ..OdeOptions::paper()
    };
    assert!(opts.history_steps > 0, "a delay needs a history");
    let mut ode = Adams::new(y0.len(), opts).expect("options");
    ode.init(&mut sys, 0.0, &y0).expect("init");
    let mut y = y0.clone();
    let t = 0.1;
    let _ = ode
        .advance(&mut sys, t, OutputMode::Interpolate, &mut y)
        .expect("integrates 0.1 s");
    let j = sys
        .actuated()
        .iter()
        .position(|&q| sys.plant.skeleton.joint(q).name == "An_FE_l")
        .expect("controlled");
    let q_index = sys.actuated()[j];
    let y_index = sys.layout().q.start + q_index;
    sys.observe(t, &y, ode.history()).expect("evaluates");
    let sig = sys.controller.signals();
    let sensed = sig.theta_err[j] + sig.theta_des[j];
    let delayed = ode.history().eval_component(t - delay, y_index);
    let now = y[y_index];
    // The angle moves by several mrad in 10 ms here, so reading the current angle would be
    // off by far more than the dense output's error (≪ 1e-6 rad at rtol = 1e-6).
    assert!(
        (now - delayed).abs() > 1e-5,
        "the angle should move within the delay"
    );
    assert!(
        (sensed - delayed).abs() < 1e-9,
        "sensed {sensed}, θ(t − δ) {delayed}, θ(t) {now}"
    );
}
